"""Top-down maps of floor plans (an embedded house's, from :func:`~obsgraph.envs.embedded.plan.floor_plan`)."""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

from obsgraph.core import ConfigError, camera_pose_from_yaw_pitch
from obsgraph.core.plan import FloorPlan
from obsgraph.envs.embedded.house import HouseConfig, generate_house
from obsgraph.envs.embedded.plan import floor_plan
from obsgraph.viz.house_map import ROOM_TYPE_COLOURS, draw_house_top_down


@cache
def _house() -> FloorPlan:
    return floor_plan(generate_house(5, HouseConfig(n_rooms=6)))


def _pixel(house: FloorPlan, xy: tuple[float, float], pixels_per_m: float, margin_px: int) -> tuple[int, int]:
    x0, _, _, y1 = house.bounds_xy
    return int(margin_px + (xy[0] - x0) * pixels_per_m), int(margin_px + (y1 - xy[1]) * pixels_per_m)


def test_plan_has_the_documented_size_and_content() -> None:
    house = _house()
    image = draw_house_top_down(house, pixels_per_m=30, margin_px=20)
    x0, y0, x1, y1 = house.bounds_xy
    assert image.mode == "RGB"
    assert image.size == (math.ceil((x1 - x0) * 30) + 40, math.ceil((y1 - y0) * 30) + 40)
    pixels = np.asarray(image)
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 50  # rooms, objects, text: not blank
    # a full-height wall box is drawn dark at its middle
    unlabelled = np.asarray(draw_house_top_down(house, pixels_per_m=30, margin_px=20, show_labels=False))
    full = [p for p in house.walls if p.top_z == 2.7]
    wall = max(full, key=lambda p: max(p.max_xy[0] - p.min_xy[0], p.max_xy[1] - p.min_xy[1]))
    u, v = _pixel(house, ((wall.min_xy[0] + wall.max_xy[0]) / 2, (wall.min_xy[1] + wall.max_xy[1]) / 2), 30, 20)
    assert unlabelled[v, u].max() < 80
    # every room type colour shows somewhere
    for room in house.rooms:
        colour = np.array(ROOM_TYPE_COLOURS[room.room_type])
        assert (np.abs(pixels.astype(int) - colour).sum(axis=-1) == 0).any(), room.room_type
    # the margin stays white except for the scale bar at the bottom
    assert (pixels[:10] == 255).all()


def test_labels_cameras_and_scale() -> None:
    house = _house()
    plain = np.asarray(draw_house_top_down(house, pixels_per_m=30, show_labels=False))
    labelled = np.asarray(draw_house_top_down(house, pixels_per_m=30))
    assert plain.shape == labelled.shape and (plain != labelled).any()
    room = house.rooms[0]
    pose = camera_pose_from_yaw_pitch([*room.centre_xy, 1.2], 0.3)
    with_camera = np.asarray(draw_house_top_down(house, pixels_per_m=30, show_labels=False, camera_poses=[pose]))
    u, v = _pixel(house, room.centre_xy, 30, 40)
    assert _red(with_camera)[v - 1 : v + 2, u - 1 : u + 2].all()  # the arrow starts at the camera
    ahead_u, ahead_v = _pixel(
        house, (room.centre_xy[0] + 0.4 * math.cos(0.3), room.centre_xy[1] + 0.4 * math.sin(0.3)), 30, 40
    )
    assert _red(with_camera)[ahead_v - 1 : ahead_v + 2, ahead_u - 1 : ahead_u + 2].any()  # and points along the yaw
    assert _red(with_camera).sum() > _red(plain).sum() + 20
    x0, _, x1, _ = house.bounds_xy
    assert draw_house_top_down(house, pixels_per_m=60, show_labels=False).size[0] == math.ceil((x1 - x0) * 60) + 80


def _red(pixels: np.ndarray) -> np.ndarray:
    return (pixels[..., 0] > 200) & (pixels[..., 1] < 60) & (pixels[..., 2] < 60)


@pytest.mark.parametrize("kwargs", [{"pixels_per_m": 0.0}, {"margin_px": -1}, {"label_size_px": 0}])
def test_bad_arguments_raise_config_error(kwargs: dict) -> None:
    with pytest.raises(ConfigError):
        draw_house_top_down(_house(), **kwargs)
