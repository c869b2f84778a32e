"""View refinement: the region estimate, each strategy's move (closer, wider, different angle) on a
hand-made grid, their failure modes, and the segmenters that give the region's mask (the oracle
on a hand-made instance-id buffer; the SAM backend's missing-weights and missing-package paths)."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from obsgraph.core import (
    BackendUnavailable,
    ConfigError,
    FormatError,
    Intrinsics,
    NavigationError,
    TargetNotNavigable,
    camera_pose_from_yaw_pitch,
    config_from_dict,
    config_to_dict,
)
from obsgraph.exploration.occupancy import OccupancyConfig, OccupancyGrid, OccupancyGridState
from obsgraph.exploration.refinement import RefinementConfig, estimate_region, refinement_target
from obsgraph.perception.segmentation import (
    OracleSegmenter,
    OracleSegmenterConfig,
    SamSegmenter,
    SamSegmenterConfig,
    SegmentationResult,
    Segmenter,
)

#: A 10 m × 6 m walled room of 0.1 m cells (60 rows, 100 columns).
BOUNDS_XY = (0.0, 0.0, 10.0, 6.0)
INTRINSICS = Intrinsics.from_hfov(160, 120, 90.0)
#: The view: a camera at (3, 3), 1.2 m high, looking along +x; the region 3 m ahead, 0.5 m high.
CAMERA = camera_pose_from_yaw_pitch([3.0, 3.0, 1.2], 0.0, 0.0)
REGION_WORLD = np.array([6.0, 3.0, 0.5])


def room_grid(
    agent_xy: tuple[float, float] = (2.05, 3.05),
    extra_occupied: np.ndarray | None = None,
    free: np.ndarray | None = None,
) -> OccupancyGrid:
    """The room with the region's furniture (x 5.9 … 6.1, y 2.9 … 3.1) occupied."""
    occupied = np.zeros((60, 100), bool)
    occupied[[0, -1], :] = True
    occupied[:, [0, -1]] = True
    occupied[29:31, 59:61] = True
    if extra_occupied is not None:
        occupied |= extra_occupied
    free_hits = np.ones((60, 100), np.int32) if free is None else free.astype(np.int32)
    state = OccupancyGridState(
        OccupancyConfig(),
        BOUNDS_XY,
        free_hits,
        occupied.astype(np.int32) * 2,
        np.zeros((60, 100), bool),
        agent_xy=agent_xy,
    )
    return OccupancyGrid.from_state(state)


def region_view() -> tuple[np.ndarray, np.ndarray]:
    """A mask around the region's pixel and a depth of 3 m on it (a fronto-parallel patch)."""
    mask = np.zeros((120, 160), bool)
    mask[75:83, 76:85] = True  # the region point projects to (u, v) = (80, 78.7)
    depth = np.zeros((120, 160), np.float32)
    depth[mask] = 3.0
    return mask, depth


def bearing_deg(point: tuple[float, float], centre: np.ndarray) -> float:
    return math.degrees(math.atan2(point[1] - centre[1], point[0] - centre[0]))


def check_target(grid: OccupancyGrid, target_xy: tuple[float, float], yaw: float) -> None:
    row, col = grid.world_to_cell(np.array(target_xy))
    assert grid.navigable[row, col]
    assert yaw == pytest.approx(math.atan2(3.0 - target_xy[1], 6.0 - target_xy[0]), abs=0.05)


# ------------------------------------------------------------------------------ the region


def test_region_estimate_back_projects_the_masked_depth() -> None:
    mask, depth = region_view()
    region = estimate_region(mask, depth, CAMERA, INTRINSICS)
    np.testing.assert_allclose(region.centre_world, REGION_WORLD, atol=0.05)
    assert region.n_points == mask.sum() and 0.0 < region.footprint_radius_m < 0.2
    depth[mask] = 0.0
    with pytest.raises(NavigationError):
        estimate_region(mask, depth, CAMERA, INTRINSICS)
    with pytest.raises(FormatError):
        estimate_region(mask[:60], depth, CAMERA, INTRINSICS)
    with pytest.raises(FormatError):
        estimate_region(mask.astype(np.uint8), depth, CAMERA, INTRINSICS)


# ------------------------------------------------------------------------------ strategies


def test_closer_halves_the_distance_along_the_view_ray() -> None:
    grid = room_grid()
    mask, depth = region_view()
    target = refinement_target(mask, depth, CAMERA, INTRINSICS, "closer", grid)
    assert target.strategy == "closer" and target.view_distance_m == pytest.approx(3.0, abs=0.05)
    assert target.target_distance_m == pytest.approx(1.5, abs=0.1)
    assert target.target_distance_m < target.view_distance_m
    assert abs(target.target_xy[1] - 3.0) <= 0.1  # on the camera-region line
    check_target(grid, target.target_xy, target.target_yaw)
    # The minimum distance wins over the factor.
    near = refinement_target(
        mask, depth, CAMERA, INTRINSICS, "closer", grid, RefinementConfig(closer_factor=0.1, min_distance_m=1.0)
    )
    assert near.target_distance_m == pytest.approx(1.0, abs=0.1)
    assert "closer" in target.reason and "3.00 m" in target.reason


def test_wider_steps_back_along_the_view_direction() -> None:
    grid = room_grid()
    mask, depth = region_view()
    target = refinement_target(mask, depth, CAMERA, INTRINSICS, "wider", grid)
    assert target.target_distance_m == pytest.approx(4.0, abs=0.1)
    assert target.target_xy[0] < 3.0 and abs(target.target_xy[1] - 3.0) <= 0.1
    check_target(grid, target.target_xy, target.target_yaw)
    step = refinement_target(mask, depth, CAMERA, INTRINSICS, "wider", grid, RefinementConfig(wider_step_m=2.0))
    assert step.target_distance_m == pytest.approx(5.0, abs=0.1)


def test_wider_is_shortened_by_a_wall_behind_the_camera() -> None:
    wall = np.zeros((60, 100), bool)
    wall[:, 25] = True  # x 2.5 … 2.6
    grid = room_grid(agent_xy=(4.05, 3.05), extra_occupied=wall)
    mask, depth = region_view()
    target = refinement_target(mask, depth, CAMERA, INTRINSICS, "wider", grid)
    assert 2.6 + 0.18 < target.target_xy[0] < 3.0  # as far back as the inflated wall allows
    assert 3.0 < target.target_distance_m < 3.5
    check_target(grid, target.target_xy, target.target_yaw)


def test_different_angle_turns_the_bearing_by_the_angle() -> None:
    grid = room_grid()
    mask, depth = region_view()
    target = refinement_target(mask, depth, CAMERA, INTRINSICS, "different_angle", grid)
    centre = np.array(target.region_centre_world[:2])
    turn = (bearing_deg(target.target_xy, centre) - bearing_deg((3.0, 3.0), centre) + 180.0) % 360.0 - 180.0
    assert turn == pytest.approx(45.0, abs=5.0)  # counter-clockwise first (a tie here: the room is symmetric)
    assert target.target_distance_m == pytest.approx(3.0, abs=0.1)
    check_target(grid, target.target_xy, target.target_yaw)
    wide = refinement_target(mask, depth, CAMERA, INTRINSICS, "different_angle", grid, RefinementConfig(angle_deg=90.0))
    turn = (bearing_deg(wide.target_xy, centre) - 180.0 + 180.0) % 360.0 - 180.0
    assert abs(turn) == pytest.approx(90.0, abs=5.0)


def test_different_angle_takes_the_open_side() -> None:
    # Block the counter-clockwise viewpoint (3.88, 0.88): the clockwise one (3.88, 5.12) remains.
    rows, cols = np.indices((60, 100))
    block = np.hypot((cols + 0.5) * 0.1 - 3.88, (rows + 0.5) * 0.1 - 0.88) <= 0.9
    grid = room_grid(extra_occupied=block)
    mask, depth = region_view()
    target = refinement_target(mask, depth, CAMERA, INTRINSICS, "different_angle", grid)
    assert target.target_xy[1] > 4.5
    check_target(grid, target.target_xy, target.target_yaw)


def test_failures_are_typed() -> None:
    mask, depth = region_view()
    # Only x < 3 was ever seen free: no cell nearer the region than the camera is navigable.
    free = np.zeros((60, 100), bool)
    free[:, :30] = True
    with pytest.raises(TargetNotNavigable, match="closer"):
        refinement_target(mask, depth, CAMERA, INTRINSICS, "closer", room_grid(free=free))
    close_camera = camera_pose_from_yaw_pitch([5.5, 3.0, 1.2], 0.0, 0.0)
    close_depth = np.where(mask, 0.5, 0.0).astype(np.float32)
    with pytest.raises(NavigationError, match="already") as error:
        refinement_target(mask, close_depth, close_camera, INTRINSICS, "closer", room_grid())
    assert not isinstance(error.value, TargetNotNavigable)
    with pytest.raises(ConfigError):
        refinement_target(mask, depth, CAMERA, INTRINSICS, "sideways", room_grid())  # type: ignore[arg-type]
    with pytest.raises(NavigationError):
        refinement_target(np.zeros_like(mask), depth, CAMERA, INTRINSICS, "wider", room_grid())


def test_refinement_config_validation_and_round_trip() -> None:
    config = RefinementConfig(closer_factor=0.3, angle_deg=30.0)
    assert config_from_dict(RefinementConfig, config_to_dict(config)) == config
    for bad in (
        {"closer_factor": 1.0},
        {"angle_deg": 180.0},
        {"wider_step_m": 0.0},
        {"min_distance_m": -1.0},
        {"min_region_pixels": 0},
        {"snap_radius_m": math.inf},
    ):
        with pytest.raises(ConfigError):
            config_from_dict(RefinementConfig, bad)


# ---------------------------------------------------------------------------- segmenters


def id_buffer() -> np.ndarray:
    ids = np.zeros((20, 30), np.int32)
    ids[0:2, 0:4] = 3  # lamp, 8 px
    ids[5:9, 0:5] = 4  # lamp, 20 px
    ids[10:16, 0:5] = 5  # bed, 30 px
    ids[0:2, 10:15] = 6  # table lamp, 10 px
    ids[5:8, 10:20] = 9  # table, 30 px
    ids[10:12, 10:15] = 7  # red mug, 10 px
    ids[13:17, 10:15] = 8  # blue mug, 20 px
    ids[19, 29] = 10  # a lamp of 1 px
    return ids


LABELS = {3: "lamp", 4: "lamp", 5: "bed", 6: "Table Lamp", 7: "mug", 8: "mug", 9: "table", 10: "lamp", 11: "sofa"}
ATTRIBUTES = {7: ("red",), 8: ("dark blue",)}
IMAGE = np.zeros((20, 30, 3), np.uint8)


@pytest.mark.parametrize(
    ("description", "label", "instance_id"),
    [
        ("the lamp next to the bed", "lamp", 4),  # the head noun first; the largest lamp
        ("The bed with a lamp on it", "bed", 5),
        ("the table lamp", "table lamp", 6),  # the longer label at the same place
        ("lamps on the table", "lamp", 4),  # plurals
        ("the red mug", "mug", 7),  # an attribute picks the smaller mug
        ("mug, dark blue", "mug", 8),
        ("a mug", "mug", 8),  # no attribute: the largest
    ],
)
def test_oracle_resolves_descriptions(description: str, label: str, instance_id: int) -> None:
    oracle = OracleSegmenter(LABELS, ATTRIBUTES, OracleSegmenterConfig(min_mask_area_px=5))
    result = oracle.segment(IMAGE, description, instance_ids=id_buffer())
    assert (result.label, result.instance_id, result.score) == (label, instance_id, 1.0)
    np.testing.assert_array_equal(result.mask, id_buffer() == instance_id)


def test_oracle_misses_and_errors() -> None:
    oracle = OracleSegmenter(LABELS, ATTRIBUTES, OracleSegmenterConfig(min_mask_area_px=5))
    assert isinstance(oracle, Segmenter)
    miss = oracle.segment(IMAGE, "the sofa", instance_ids=id_buffer())  # labelled, but not in the image
    assert not miss.has_mask and miss.score == 0.0 and miss.label is None
    ids = np.zeros((20, 30), np.int32)
    ids[19, 29] = 10
    assert not oracle.segment(IMAGE, "a lamp", instance_ids=ids).has_mask  # 1 px < min_mask_area_px
    assert OracleSegmenter(LABELS).segment(IMAGE, "a lamp", instance_ids=id_buffer()).instance_id == 4
    with pytest.raises(FormatError, match="instance_ids"):
        oracle.segment(IMAGE, "the lamp")
    with pytest.raises(FormatError):
        oracle.segment(IMAGE, " ,. ", instance_ids=id_buffer())
    with pytest.raises(FormatError):
        oracle.segment(IMAGE, "the lamp", instance_ids=id_buffer()[:10])
    with pytest.raises(FormatError):
        OracleSegmenter({3: ""})
    with pytest.raises(ConfigError):
        OracleSegmenterConfig(min_mask_area_px=0)
    with pytest.raises(FormatError):
        SegmentationResult(mask=np.zeros((2, 2), np.uint8), score=1.0)  # type: ignore[arg-type]


def test_sam_backend_needs_weights_then_the_package(tmp_path, monkeypatch) -> None:
    with pytest.raises(ConfigError, match="sam2.1_b.pt"):
        SamSegmenter()
    sam = tmp_path / "sam2.1_b.pt"
    sam.write_bytes(b"weights")
    with pytest.raises(ConfigError, match="yolov8s-worldv2.pt"):
        SamSegmenter(SamSegmenterConfig(sam_weights_path=str(sam)))
    with pytest.raises(ConfigError, match="no weights file"):
        SamSegmenter(SamSegmenterConfig(sam_weights_path=str(tmp_path / "missing.pt"), detector_weights_path=str(sam)))
    monkeypatch.setitem(sys.modules, "ultralytics", None)  # as if not installed
    with pytest.raises(BackendUnavailable, match=r"obsgraph\[perception\]"):
        SamSegmenter(SamSegmenterConfig(sam_weights_path=str(sam), detector_weights_path=str(sam)))
    with pytest.raises(ConfigError):
        SamSegmenterConfig(min_box_confidence=2.0)
