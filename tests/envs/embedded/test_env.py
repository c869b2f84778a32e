"""The embedded environment: rig views, bounded moves, path accounting, bad actions, the tour."""

from __future__ import annotations

import math

import numpy as np
import pytest

from obsgraph.core import FormatError, MoveTo, NavigationError, Stop, TargetNotNavigable
from obsgraph.envs import Environment
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import generate_house
from obsgraph.envs.embedded.render import RenderConfig
from obsgraph.envs.embedded.tour import TourConfig, record_tour
from obsgraph.envs.recorded import open_episode

SMALL_RIG = RigConfig(width=64, height=48)


@pytest.fixture(scope="module")
def house():
    return generate_house(3)


@pytest.fixture()
def env(house):
    with EmbeddedEnv(house, EmbeddedEnvConfig(rig=SMALL_RIG, render=RenderConfig(backend="numpy"))) as e:
        yield e


def test_rig_view_offsets_follow_3dmem() -> None:
    rig = RigConfig()
    np.testing.assert_allclose(np.degrees(rig.view_yaw_offsets(first_step=False)), [-60.0, 60.0, 0.0])
    first = np.degrees(rig.view_yaw_offsets(first_step=True))
    np.testing.assert_allclose(sorted(first), [-120.0, -80.0, -40.0, 0.0, 40.0, 80.0, 120.0])
    assert first[-1] == 0.0
    preset = RigConfig.threedmem()
    assert (preset.width, preset.hfov_deg, preset.height_m, preset.tilt_deg) == (1280, 120.0, 1.5, -30.0)
    assert preset.intrinsics.fx == pytest.approx(369.5, abs=0.1)


def test_reset_gives_seven_tilted_views_at_camera_height(env) -> None:
    assert isinstance(env, Environment)
    views = env.reset()
    assert len(views) == 7
    assert [v.frame_index for v in views] == list(range(7))
    for v in views:
        assert v.rgb.shape == (48, 64, 3) and v.has_instance_ids
        assert v.world_T_cam.translation[2] == pytest.approx(1.5)
        forward = v.world_T_cam.rotation[:, 2]
        assert math.degrees(math.asin(forward[2])) == pytest.approx(-30.0)
    assert math.atan2(views[-1].world_T_cam.rotation[1, 2], views[-1].world_T_cam.rotation[0, 2]) == pytest.approx(
        env.heading
    )


def test_moves_are_bounded_and_accounted(env, house) -> None:
    env.reset()
    goal = env.nav.snap_to_largest_component(np.asarray(house.rooms[-1].polygon_xy).mean(axis=0))
    start = env.position_xy
    total = 0.0
    for _ in range(60):
        result = env.step(MoveTo(float(goal[0]), float(goal[1])))
        assert len(result.observations) == 3
        assert result.path_length_m <= 1.0 + 1e-6
        total += result.path_length_m
        if np.allclose(env.position_xy, goal):
            break
    assert np.allclose(env.position_xy, goal)
    assert env.path_length_m == pytest.approx(total)
    assert total == pytest.approx(env.geodesic_distance(start, goal), rel=0.05)


def test_bad_actions_get_typed_errors(env) -> None:
    with pytest.raises(NavigationError):
        env.step(MoveTo(0.0, 0.0))  # before reset
    env.reset()
    with pytest.raises(TargetNotNavigable):
        env.step(MoveTo(1e4, 1e4))
    with pytest.raises(FormatError):
        env.step(MoveTo(float("nan"), 0.0))
    assert env.step(Stop("red")).done
    with pytest.raises(NavigationError):
        env.step(MoveTo(0.0, 0.0))


def test_tour_visits_every_room_and_is_readable(tmp_path, env, house) -> None:
    summary = record_tour(env, tmp_path / "tour", TourConfig(look_around_views=2, progress=False))
    assert summary.rooms_visited == len(house.rooms)
    episode = open_episode(tmp_path / "tour")
    assert len(episode) == summary.n_frames and episode.has_instance_ids
    assert episode.metadata["house_seed"] == 3
    assert episode.ground_truth is not None
    last = episode.frame(len(episode) - 1)
    assert last.rgb.shape == (48, 64, 3)
