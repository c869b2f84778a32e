"""Frontier regions (cells, size filter, angular split, target and view) and their tracking across
steps (stable ids, images, the previous choice)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from obsgraph.core import (
    ConfigError,
    FormatError,
    Intrinsics,
    NodeNotFound,
    Observation,
    Pose,
    camera_pose_from_yaw_pitch,
    config_from_dict,
)
from obsgraph.exploration.frontiers import (
    Frontier,
    FrontierConfig,
    FrontierRegion,
    FrontierTracker,
    extract_frontier_regions,
    match_frontier_regions,
)
from obsgraph.exploration.occupancy import CellState, OccupancyConfig, OccupancyGrid, OccupancyGridState

#: A corridor 6 m × 2 m of 0.1 m cells (20 rows, 60 columns) with walls in rows 0 and 19.
CORRIDOR_XY = (0.0, 0.0, 6.0, 2.0)
AGENT_XY = np.array([1.0, 1.0])
#: Rows a disc of 0.18 m keeps clear of the walls: centres y = 0.35 … 1.65 (rows 3 … 16).
CLEAR_ROWS = 14


def corridor(free_cols: int, explored_cols: int, agent_xy: np.ndarray = AGENT_XY) -> OccupancyGrid:
    """Columns ``< free_cols`` seen free, ``< explored_cols`` explored, the rest unknown."""
    free = np.zeros((20, 60), dtype=np.int32)
    occupied = np.zeros((20, 60), dtype=np.int32)
    explored = np.zeros((20, 60), dtype=bool)
    free[:, :free_cols] = 1
    occupied[[0, 19], :] = 2
    explored[:, :explored_cols] = True
    state = OccupancyGridState(
        OccupancyConfig(), CORRIDOR_XY, free, occupied, explored, agent_xy=(float(agent_xy[0]), float(agent_xy[1]))
    )
    return OccupancyGrid.from_state(state)


def test_corridor_frontier_cells_geometry_and_view() -> None:
    grid = corridor(free_cols=40, explored_cols=20)
    (region,) = extract_frontier_regions(grid, AGENT_XY)
    # Column 20 touches the explored column 19 (6 of 9 unexplored), so columns 21 … 39 remain.
    assert sorted(set(region.cells_rc[:, 1].tolist())) == list(range(21, 40))
    assert len(region.cells_rc) == 19 * CLEAR_ROWS
    assert region.area_m2 == pytest.approx(19 * CLEAR_ROWS * 0.01)
    np.testing.assert_allclose(region.centroid_xy, [3.05, 1.0], atol=1e-9)
    np.testing.assert_allclose(region.direction_xy, [1.0, 0.0], atol=1e-9)
    # Target: the nearest cell on the ray from the agent, on the near edge of the region.
    assert region.target_xy[0] == pytest.approx(2.15) and abs(region.target_xy[1] - 1.0) == pytest.approx(0.05)
    assert region.target_yaw == pytest.approx(0.0, abs=1e-9)
    row, col = grid.world_to_cell(region.target_xy)
    assert grid.navigable_island(AGENT_XY)[row, col]

    frontier = FrontierTracker(FrontierConfig(view_height_m=1.2, view_tilt_deg=-20.0)).update(grid, AGENT_XY, step=4)[0]
    assert str(frontier) == "F0" and frontier.first_seen_step == 4 and not frontier.has_image
    np.testing.assert_allclose(frontier.view_pose.translation, [1.0, 1.0, 1.2])
    forward = frontier.view_pose.rotation[:, 2]
    np.testing.assert_allclose(forward, [math.cos(math.radians(20)), 0.0, -math.sin(math.radians(20))], atol=1e-9)


def test_small_regions_are_dropped() -> None:
    # A 6 × 6 unexplored pocket in an explored room: only its inner 4 × 4 cells have >= 8 unexplored neighbours.
    free = np.ones((20, 20), dtype=np.int32)
    explored = np.ones((20, 20), dtype=bool)
    explored[7:13, 7:13] = False
    state = OccupancyGridState(OccupancyConfig(), (0.0, 0.0, 2.0, 2.0), free, np.zeros((20, 20), np.int32), explored)
    grid = OccupancyGrid.from_state(state)
    assert extract_frontier_regions(grid, [0.25, 0.25]) == ()
    (region,) = extract_frontier_regions(grid, [0.25, 0.25], FrontierConfig(min_frontier_cells=16))
    assert len(region.cells_rc) == 16 and region.cells_rc.min(axis=0).tolist() == [8, 8]
    assert region.cells_rc.max(axis=0).tolist() == [11, 11]


def test_no_island_no_frontiers() -> None:
    grid = corridor(free_cols=40, explored_cols=20)
    assert extract_frontier_regions(grid, [10.0, 1.0]) == ()


def _open_room() -> OccupancyGrid:
    """An 8 m × 8 m room seen free, explored within 1.7 m of the agent at its centre."""
    free = np.ones((80, 80), dtype=np.int32)
    occupied = np.zeros((80, 80), dtype=np.int32)
    occupied[[0, -1], :] = 2
    occupied[:, [0, -1]] = 2
    rows, cols = np.indices((80, 80))
    explored = np.hypot((cols + 0.5) * 0.1 - 4.0, (rows + 0.5) * 0.1 - 4.0) <= 1.7
    state = OccupancyGridState(OccupancyConfig(), (0.0, 0.0, 8.0, 8.0), free, occupied, explored)
    return OccupancyGrid.from_state(state)


def _span_deg(region: FrontierRegion, grid: OccupancyGrid, agent: np.ndarray) -> float:
    offsets = grid.cell_to_world(region.cells_rc) - agent
    bearings = np.sort(np.mod(np.arctan2(offsets[:, 1], offsets[:, 0]), 2 * math.pi))
    gaps = np.diff(np.concatenate([bearings, [bearings[0] + 2 * math.pi]]))
    return math.degrees(2 * math.pi - gaps.max())


def test_wide_frontier_around_the_agent_is_split_deterministically() -> None:
    grid, agent = _open_room(), np.array([4.0, 4.0])
    (ring,) = extract_frontier_regions(grid, agent, FrontierConfig(max_frontier_angle_range_deg=360.0))
    parts = extract_frontier_regions(grid, agent)
    assert len(parts) == 3  # ceil(~360 / 150)
    assert all(_span_deg(part, grid, agent) <= 150.0 for part in parts)
    assert sum(len(part.cells_rc) for part in parts) == len(ring.cells_rc)
    directions = np.array([part.direction_xy for part in parts])
    assert np.all((directions @ directions.T)[~np.eye(3, dtype=bool)] < 0.0)  # pairwise more than 90 degrees apart
    again = extract_frontier_regions(grid, agent)
    assert [p.cells_rc.tolist() for p in again] == [p.cells_rc.tolist() for p in parts]
    for part in parts:  # each target is navigable and faces its part
        row, col = grid.world_to_cell(part.target_xy)
        assert grid.navigable_island(agent)[row, col]
        towards = part.centroid_xy - part.target_xy
        assert math.cos(math.atan2(towards[1], towards[0]) - part.target_yaw) > math.cos(math.radians(45))


def render_depth(world_T_cam: Pose, intrinsics: Intrinsics, planes: list[tuple[np.ndarray, float]]) -> np.ndarray:
    """z-depth of the nearest of the planes ``n · p = d`` along each pixel's ray (0 where none)."""
    u = (np.arange(intrinsics.width) + 0.5 - intrinsics.cx) / intrinsics.fx
    v = (np.arange(intrinsics.height) + 0.5 - intrinsics.cy) / intrinsics.fy
    rays_world = np.stack(np.broadcast_arrays(u[None, :], v[:, None], 1.0), axis=-1) @ world_T_cam.rotation.T
    depth = np.full((intrinsics.height, intrinsics.width), np.inf)
    for normal, offset in planes:
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (offset - normal @ world_T_cam.translation) / (rays_world @ normal)
        depth = np.where((t > 0) & np.isfinite(t), np.minimum(depth, t), depth)
    return np.where(np.isfinite(depth), depth, 0.0).astype(np.float32)


def test_room_with_an_open_side_has_a_frontier_ahead() -> None:
    # Camera at (0.05, 0.05), 1.5 m high, facing +x, tilted 30° down; walls at y = 1.25 and y = -1.15,
    # no wall ahead: the floor is seen up to ~2.6 m ahead (range 3 m) and explored up to 1.7 m.
    intrinsics = Intrinsics.from_hfov(320, 240, 90.0)
    pose = camera_pose_from_yaw_pitch([0.05, 0.05, 1.5], 0.0, math.radians(-30.0))
    planes = [(np.array([0.0, 0.0, 1.0]), 0.0), (np.array([0.0, 1.0, 0.0]), 1.25), (np.array([0.0, 1.0, 0.0]), -1.15)]
    depth = render_depth(pose, intrinsics, planes)
    observation = Observation(np.zeros((240, 320, 3), np.uint8), depth, pose, intrinsics)
    grid = OccupancyGrid((-1.0, -2.0, 5.0, 2.0))
    grid.integrate(observation, agent_xy=[0.05, 0.05])
    agent = np.array([0.05, 0.05])
    (frontier,) = FrontierTracker().update(grid, agent, step=0)
    xy = grid.cell_to_world(frontier.cells_rc)
    cells = tuple(frontier.cells_rc.T)
    assert np.all(grid.state[cells] == CellState.FREE) and not np.any(grid.explored[cells])
    distance = np.hypot(*(xy - agent).T)
    assert distance.min() > 1.7 and distance.max() < 3.0  # beyond the explored radius, within range
    assert xy[:, 1].min() > -1.15 + 0.18 and xy[:, 1].max() < 1.25 - 0.18
    assert abs(math.degrees(math.atan2(frontier.direction_xy[1], frontier.direction_xy[0]))) < 10.0
    row, col = grid.world_to_cell(frontier.target_xy)
    assert grid.navigable[row, col] and 1.7 < frontier.target_xy[0] < 2.0
    assert abs(math.degrees(frontier.target_yaw)) < 10.0
    # Beyond the frontier lies unknown space.
    row, col = grid.world_to_cell([3.0, 0.05])
    assert np.all(grid.state[row, col:] == CellState.UNKNOWN)


def test_same_scene_twice_keeps_ids_and_images() -> None:
    grid = corridor(free_cols=40, explored_cols=20)
    tracker = FrontierTracker()
    (first,) = tracker.update(grid, AGENT_XY, step=0)
    image = np.full((4, 4, 3), 7, dtype=np.uint8)
    attached = tracker.attach_image(first.id, image)
    assert attached.has_image and not first.has_image  # records are immutable
    (second,) = tracker.update(grid, AGENT_XY, step=1)
    assert second.id == first.id and second.first_seen_step == 0
    assert second.image is attached.image and second.view_pose is attached.view_pose


def test_partially_explored_frontier_keeps_id_but_not_image() -> None:
    tracker = FrontierTracker()
    (first,) = tracker.update(corridor(free_cols=40, explored_cols=20), AGENT_XY, step=0)
    tracker.attach_image(first.id, np.zeros((4, 4, 3), dtype=np.uint8))
    moved = np.array([2.5, 1.0])
    (second,) = tracker.update(corridor(free_cols=40, explored_cols=30, agent_xy=moved), moved, step=1)
    # Columns 31 … 39 of 21 … 39: IoU 9/19 = 0.47 keeps the id (> 0.3), not the image (<= 0.8).
    assert second.id == first.id and second.first_seen_step == 0
    assert not second.has_image
    np.testing.assert_allclose(second.view_pose.translation, [2.5, 1.0, 1.5])


@pytest.mark.parametrize(("match_distance_m", "same_id"), [(1.0, True), (0.5, False)])
def test_position_and_orientation_match_without_overlap(match_distance_m: float, same_id: bool) -> None:
    tracker = FrontierTracker(FrontierConfig(match_distance_m=match_distance_m))
    (first,) = tracker.update(corridor(free_cols=30, explored_cols=20), AGENT_XY, step=0)  # columns 21 … 29
    (second,) = tracker.update(corridor(free_cols=39, explored_cols=29), AGENT_XY, step=1)  # columns 30 … 38
    assert not set(map(tuple, first.cells_rc.tolist())) & set(map(tuple, second.cells_rc.tolist()))
    assert np.hypot(*(second.centroid_xy - first.centroid_xy)) == pytest.approx(0.9)
    assert (second.id == first.id) is same_id
    assert second.id == (0 if same_id else 1)


def _two_way_corridor(right_free_cols: int = 60) -> OccupancyGrid:
    """Agent in the middle (x = 3), explored within 1 m, frontiers towards -x and +x."""
    free = np.zeros((20, 60), dtype=np.int32)
    free[:, :right_free_cols] = 1
    occupied = np.zeros((20, 60), dtype=np.int32)
    occupied[[0, 19], :] = 2
    explored = np.zeros((20, 60), dtype=bool)
    explored[:, 20:40] = True
    return OccupancyGrid.from_state(OccupancyGridState(OccupancyConfig(), CORRIDOR_XY, free, occupied, explored))


def test_mark_chosen_and_find_previous_choice() -> None:
    agent = np.array([3.0, 1.0])
    tracker = FrontierTracker()
    left, right = tracker.update(_two_way_corridor(), agent, step=0)
    assert left.direction_xy[0] < 0 < right.direction_xy[0]
    assert tracker.find_previous_choice() is None and tracker.previous_choice_id is None
    tracker.mark_chosen(right.id)
    assert tracker.previous_choice_id == right.id
    frontiers = tracker.update(_two_way_corridor(), agent, step=1)
    assert [f.matched_previous_choice for f in frontiers] == [False, True]
    assert tracker.find_previous_choice().id == right.id
    with pytest.raises(NodeNotFound, match="F7"):
        tracker.mark_chosen(7)
    # The chosen side is now explored up to its end: the choice has no match and is forgotten.
    (only,) = tracker.update(_two_way_corridor(right_free_cols=40), agent, step=2)
    assert only.id == left.id and not only.matched_previous_choice
    assert tracker.find_previous_choice() is None and tracker.previous_choice_id is None


def _frontier(frontier_id: int, cols: range) -> Frontier:
    cells = np.array([[0, c] for c in cols])
    return Frontier(id=frontier_id, region=_region(cells), first_seen_step=0, view_pose=Pose.identity())


def _region(cells: np.ndarray) -> FrontierRegion:
    centre = cells[:, ::-1].mean(axis=0) * 10.0  # far apart: no position matches
    return FrontierRegion(cells, centre, np.array([0.0, 1.0]), centre, math.pi / 2, float(len(cells)))


def test_matching_prefers_the_previous_choice_and_is_one_to_one() -> None:
    previous = [_frontier(0, range(0, 10)), _frontier(1, range(10, 20))]
    merged = _region(np.array([[0, c] for c in range(3, 20)]))  # IoU 7/20 = 0.35 with F0, 10/17 = 0.59 with F1
    (match,) = match_frontier_regions(previous, [merged])
    assert match.frontier_id == 1 and match.iou == pytest.approx(10 / 17)
    (match,) = match_frontier_regions(previous, [merged], preferred_id=0)
    assert match.frontier_id == 0 and match.iou == pytest.approx(7 / 20)
    halves = [_region(np.array([[0, c] for c in range(0, 6)])), _region(np.array([[0, c] for c in range(5, 10)]))]
    # Both overlap F0 only (IoU 0.6 and 0.5): the better one takes it, the other is new.
    assert [None if m is None else m.frontier_id for m in match_frontier_regions(previous[:1], halves)] == [0, None]


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_regions_are_disjoint_navigable_unexplored_and_large_enough(seed: int) -> None:
    rng = np.random.default_rng(seed)
    free = (rng.random((30, 30)) < 0.9).astype(np.int32)
    occupied = (rng.random((30, 30)) < 0.02).astype(np.int32) * 2
    explored = np.zeros((30, 30), dtype=bool)
    explored[rng.integers(0, 30) :, : rng.integers(0, 30)] = True
    state = OccupancyGridState(OccupancyConfig(), (0.0, 0.0, 3.0, 3.0), free, occupied, explored)
    grid = OccupancyGrid.from_state(state)
    agent = rng.uniform(0.0, 3.0, size=2)
    regions = extract_frontier_regions(grid, agent)
    island = grid.navigable_island(agent)
    seen: set[tuple[int, int]] = set()
    for region in regions:
        cells = {tuple(c) for c in region.cells_rc.tolist()}
        assert len(cells) >= 20 and not cells & seen
        seen |= cells
        assert np.all(island[tuple(region.cells_rc.T)]) and not np.any(grid.explored[tuple(region.cells_rc.T)])
        row, col = grid.world_to_cell(region.target_xy)
        assert (row, col) in cells
        assert np.hypot(*region.direction_xy) == pytest.approx(1.0)


def test_frontier_records_validate_and_copy() -> None:
    frontier = _frontier(3, range(0, 5))
    assert frontier.name == "F3" and str(frontier) == "F3"
    with_image = frontier.with_image(np.zeros((2, 2, 3), dtype=np.uint8))
    assert with_image.has_image and not frontier.has_image
    with pytest.raises(FormatError, match="image"):
        frontier.with_image(np.zeros((2, 2), dtype=np.uint8))
    with pytest.raises(FormatError, match="unit"):
        FrontierRegion(np.array([[0, 0]]), np.zeros(2), np.array([2.0, 0.0]), np.zeros(2), 0.0, 0.01)
    with pytest.raises(FormatError, match="agent_xy"):
        FrontierTracker().update(corridor(40, 20), [1.0], step=0)
    with pytest.raises(NodeNotFound):
        FrontierTracker().attach_image(0, np.zeros((2, 2, 3), dtype=np.uint8))


def test_config_is_strict() -> None:
    assert config_from_dict(FrontierConfig, {"min_frontier_cells": 10}).min_frontier_cells == 10
    with pytest.raises(ConfigError, match="unknown"):
        config_from_dict(FrontierConfig, {"min_cells": 10})
    bad_values = (
        {"iou_same_id": 1.5},
        {"min_unexplored_neighbours": 10},
        {"max_frontier_angle_range_deg": 0.0},
        {"seed": -1},
    )
    for bad in bad_values:
        with pytest.raises(ConfigError):
            FrontierConfig(**bad)
