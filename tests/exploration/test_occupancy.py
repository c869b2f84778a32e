"""The occupancy grid: free/occupied/unknown from analytic depth, range and height band, explored
cells, inflation, the navigable island, cell conversions, state round trip, config and errors."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from obsgraph.core import (
    ConfigError,
    FormatError,
    Intrinsics,
    Observation,
    Pose,
    camera_pose_from_yaw_pitch,
    config_from_dict,
    config_to_dict,
)
from obsgraph.exploration.occupancy import CellState, OccupancyConfig, OccupancyGrid, OccupancyGridState

CELL_M = 0.1
#: Grid extent: cell (r, c) has its centre at (-0.95 + 0.1 c, -2.95 + 0.1 r).
BOUNDS_XY = (-1.0, -3.0, 5.0, 3.0)
#: The camera stands on a cell centre, 1.5 m high, looking along +x, tilted 30 degrees down.
CAMERA_XY = (0.05, 0.05)
CAMERA_HEIGHT_M = 1.5
TILT_RAD = math.radians(-30.0)
#: The wall plane x = 2.05 runs through the centres of one column of cells.
WALL_X_M = 2.05
INTRINSICS = Intrinsics.from_hfov(320, 240, 90.0)

FLOOR = (np.array([0.0, 0.0, 1.0]), 0.0)
WALL = (np.array([1.0, 0.0, 0.0]), WALL_X_M)


def render_depth(world_T_cam: Pose, intrinsics: Intrinsics, planes: list[tuple[np.ndarray, float]]) -> np.ndarray:
    """z-depth of the nearest of the planes ``n · p = d`` along each pixel's ray (0 where none)."""
    u = (np.arange(intrinsics.width) + 0.5 - intrinsics.cx) / intrinsics.fx
    v = (np.arange(intrinsics.height) + 0.5 - intrinsics.cy) / intrinsics.fy
    rays_cam = np.stack(np.broadcast_arrays(u[None, :], v[:, None], 1.0), axis=-1)
    rays_world = rays_cam @ world_T_cam.rotation.T  # camera z = 1, so the ray parameter is the depth
    depth = np.full(rays_cam.shape[:2], np.inf)
    for normal, offset in planes:
        denominator = rays_world @ normal
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (offset - normal @ world_T_cam.translation) / denominator
        depth = np.where((t > 0) & np.isfinite(t), np.minimum(depth, t), depth)
    return np.where(np.isfinite(depth), depth, 0.0).astype(np.float32)


def make_observation(planes: list[tuple[np.ndarray, float]], camera_height_m: float = CAMERA_HEIGHT_M) -> Observation:
    pose = camera_pose_from_yaw_pitch([CAMERA_XY[0], CAMERA_XY[1], camera_height_m], 0.0, TILT_RAD)
    depth = render_depth(pose, INTRINSICS, planes)
    rgb = np.zeros((INTRINSICS.height, INTRINSICS.width, 3), dtype=np.uint8)
    return Observation(rgb, depth, pose, INTRINSICS)


def cell_of(grid: OccupancyGrid, x: float, y: float) -> tuple[int, int]:
    row, col = grid.world_to_cell([x, y])
    return int(row), int(col)


def column_of_x(grid: OccupancyGrid, x: float) -> int:
    return int(grid.world_to_cell([x, 0.0])[1])


def centres(grid: OccupancyGrid) -> tuple[np.ndarray, np.ndarray]:
    rows, cols = np.indices(grid.shape)
    xy = grid.cell_to_world(np.stack([rows, cols], axis=-1))
    return xy[..., 0], xy[..., 1]


@pytest.fixture(scope="module")
def wall_grid() -> OccupancyGrid:
    grid = OccupancyGrid(BOUNDS_XY)
    grid.integrate(make_observation([FLOOR, WALL]))
    return grid


def test_wall_frame_free_in_front_occupied_at_wall_unknown_behind(wall_grid: OccupancyGrid) -> None:
    state = wall_grid.state
    assert state.dtype == np.uint8 and state.shape == (60, 60)
    row = cell_of(wall_grid, *CAMERA_XY)[0]
    wall_col = column_of_x(wall_grid, WALL_X_M)
    camera_col = column_of_x(wall_grid, CAMERA_XY[0])
    # Straight ahead: every cell from the camera's to the one before the wall is free.
    assert np.all(state[row, camera_col:wall_col] == CellState.FREE)
    # The wall column is occupied where the camera sees it within range (|y| <= 1 m).
    near_rows = slice(*(cell_of(wall_grid, WALL_X_M, y)[0] for y in (-0.95, 1.05)))
    assert np.all(state[near_rows, wall_col] == CellState.OCCUPIED)
    # Nothing behind the wall or behind the camera was seen.
    assert np.all(state[:, wall_col + 1 :] == CellState.UNKNOWN)
    assert np.all(state[:, :camera_col] == CellState.UNKNOWN)
    # Occupied cells are exactly in the wall column.
    assert set(np.nonzero(state == CellState.OCCUPIED)[1]) == {wall_col}


def test_explored_is_seen_free_within_radius_of_camera(wall_grid: OccupancyGrid) -> None:
    x, y = centres(wall_grid)
    distance = np.hypot(x - CAMERA_XY[0], y - CAMERA_XY[1])
    free = wall_grid.state == CellState.FREE
    np.testing.assert_array_equal(wall_grid.explored, free & (distance <= 1.7 + 1e-9))
    row = cell_of(wall_grid, *CAMERA_XY)[0]
    assert wall_grid.explored[row, column_of_x(wall_grid, 1.65)]  # 1.6 m from the camera
    assert free[row, column_of_x(wall_grid, 1.85)] and not wall_grid.explored[row, column_of_x(wall_grid, 1.85)]


@pytest.mark.parametrize(("max_range_m", "last_free_x", "first_unknown_x"), [(3.0, 2.55, 2.75), (2.0, 1.35, 1.55)])
def test_range_limit(max_range_m: float, last_free_x: float, first_unknown_x: float) -> None:
    # Along the floor, a point r metres ahead has depth r·cos30 + 1.5·sin30, so depth <= R
    # reaches r = (R - 0.75) / cos30: 2.598 m for R = 3 and 1.443 m for R = 2.
    grid = OccupancyGrid(BOUNDS_XY, OccupancyConfig(max_range_m=max_range_m))
    grid.integrate(make_observation([FLOOR]))
    row = cell_of(grid, *CAMERA_XY)[0]
    assert grid.state[row, column_of_x(grid, last_free_x)] == CellState.FREE
    assert np.all(grid.state[:, column_of_x(grid, first_unknown_x) :] == CellState.UNKNOWN)


@pytest.mark.parametrize(
    ("plane_height_m", "expected"),
    [
        (0.05, CellState.FREE),  # floor band
        (-0.05, CellState.FREE),  # within floor_tolerance_m below the floor
        (0.5, CellState.OCCUPIED),  # obstacle band [0.1, 1.7]
        (1.8, CellState.UNKNOWN),  # above the band: no evidence
        (-0.5, CellState.UNKNOWN),  # a drop below the floor: no evidence
    ],
)
def test_height_band(plane_height_m: float, expected: CellState) -> None:
    # The camera stays 1.5 m above the horizontal plane, so the plane is seen the same way.
    grid = OccupancyGrid(BOUNDS_XY)
    plane = (np.array([0.0, 0.0, 1.0]), plane_height_m)
    grid.integrate(make_observation([plane], camera_height_m=plane_height_m + CAMERA_HEIGHT_M))
    assert grid.state[cell_of(grid, 1.25, 0.05)] == expected


def test_inflation_keeps_agent_radius_from_occupied_cells(wall_grid: OccupancyGrid) -> None:
    # Clearance = distance to the wall cell's face at x = 2.0: 0.05, 0.15, 0.25 m from centres 1.95, 1.85, 1.75.
    row = cell_of(wall_grid, *CAMERA_XY)[0]
    traversable = wall_grid.traversable
    assert [bool(traversable[row, column_of_x(wall_grid, x)]) for x in (1.95, 1.85, 1.75)] == [False, False, True]
    narrow_state = dataclasses.replace(wall_grid.to_state(), config=OccupancyConfig(agent_radius_m=0.1))
    narrow = OccupancyGrid.from_state(narrow_state)
    assert [bool(narrow.traversable[row, column_of_x(narrow, x)]) for x in (1.95, 1.85, 1.75)] == [False, True, True]


def _two_rooms(**config: float) -> OccupancyGrid:
    """1 m × 3 m, all free, with an occupied column at x in [1.5, 1.6) splitting it in two."""
    free = np.ones((10, 30), dtype=np.int32)
    occupied = np.zeros((10, 30), dtype=np.int32)
    occupied[:, 15] = 2
    explored = np.zeros((10, 30), dtype=bool)
    explored[:, :5] = True
    state = OccupancyGridState(OccupancyConfig(**config), (0.0, 0.0, 3.0, 1.0), free, occupied, explored)
    return OccupancyGrid.from_state(state)


def test_navigable_island_is_the_agents_component() -> None:
    grid = _two_rooms(agent_explored_radius_m=0.0)
    # Clearance to the column's faces at x = 1.5 / 1.6: columns 13 (0.15 m) and 17 (0.15 m) are too close.
    left = grid.navigable_island([0.55, 0.55])
    assert np.all(left[:, :13]) and not np.any(left[:, 13:])
    right = grid.navigable_island([2.55, 0.55])
    assert np.all(right[:, 18:]) and not np.any(right[:, :18])
    # Inside the inflated zone the island grows from the nearest traversable cell (x = 1.25).
    np.testing.assert_array_equal(grid.navigable_island([1.45, 0.55]), left)
    assert not np.any(grid.navigable_island([5.0, 0.5]))  # outside the grid
    assert not np.any(_two_rooms(agent_snap_radius_m=0.1).navigable_island([1.45, 0.55]))
    assert not np.any(grid.navigable)  # no agent position known yet
    grid.mark_agent([0.55, 0.55])
    np.testing.assert_array_equal(grid.navigable, left)
    np.testing.assert_array_equal(grid.unexplored_navigable, left & ~grid.explored)
    assert grid.unexplored_navigable.sum() == 10 * (13 - 5) - 1  # explored: the first 5 columns and the agent cell


def test_island_is_four_connected() -> None:
    free = np.zeros((4, 4), dtype=np.int32)
    free[:2, :2] = 1
    free[2:, 2:] = 1  # touches the first block only diagonally
    state = OccupancyGridState(
        OccupancyConfig(), (0.0, 0.0, 0.4, 0.4), free, np.zeros((4, 4), np.int32), np.zeros((4, 4), bool)
    )
    grid = OccupancyGrid.from_state(state)
    np.testing.assert_array_equal(grid.navigable_island([0.05, 0.05]), free.astype(bool) & (np.indices((4, 4))[0] < 2))


def test_start_disc_is_forced_free_once_and_agent_disc_explored() -> None:
    grid = OccupancyGrid((0.0, 0.0, 4.0, 2.0))
    grid.mark_agent([1.05, 1.05])
    # Cell centres within 0.6 m of a cell centre: lattice points with i² + j² <= 36 (Gauss: 113).
    assert grid.free_hits.sum() == 113
    np.testing.assert_array_equal(grid.explored, grid.state == CellState.FREE)  # 0.7 m disc ⊇ 0.6 m disc
    grid.mark_agent([2.05, 1.05])
    assert grid.free_hits.sum() == 113  # forced only at the start
    assert grid.explored.sum() == 113  # nothing new is free, so nothing new is explored
    np.testing.assert_array_equal(grid.agent_xy, [2.05, 1.05])


def test_integrate_with_agent_marks_agent_and_twice_keeps_the_state() -> None:
    grid = OccupancyGrid(BOUNDS_XY)
    observation = make_observation([FLOOR, WALL])
    grid.integrate(observation, agent_xy=CAMERA_XY)
    row, col = cell_of(grid, *CAMERA_XY)
    assert grid.state[row, col - 5] == CellState.FREE and grid.explored[row, col - 5]  # behind: start disc
    state, hits = grid.state.copy(), grid.occupied_hits.copy()
    grid.integrate(observation, agent_xy=CAMERA_XY)
    np.testing.assert_array_equal(grid.state, state)
    np.testing.assert_array_equal(grid.occupied_hits, 2 * hits)


def test_world_to_cell_rows_follow_y() -> None:
    grid = OccupancyGrid((0.0, 0.0, 2.0, 1.0))
    assert grid.shape == (10, 20)
    assert grid.world_to_cell([0.25, 0.95]).tolist() == [9, 2]
    np.testing.assert_allclose(grid.cell_to_world([9, 2]), [0.25, 0.95])
    assert grid.is_inside([1.99, 0.99]) and not grid.is_inside([2.0, 0.5]) and not grid.is_inside([-0.01, 0.5])
    assert grid.is_inside([[0.5, 0.5], [3.0, 0.5]]).tolist() == [True, False]


@settings(max_examples=50, deadline=None)
@given(
    x=st.floats(-1.0, 4.999, allow_nan=False),
    y=st.floats(-3.0, 2.999, allow_nan=False),
)
def test_cell_conversions_round_trip(x: float, y: float) -> None:
    grid = OccupancyGrid(BOUNDS_XY)
    cell = grid.world_to_cell([x, y])
    assert grid.is_inside([x, y])
    centre = grid.cell_to_world(cell)
    assert np.all(np.abs(centre - [x, y]) <= CELL_M / 2 + 1e-9)
    assert grid.world_to_cell(centre).tolist() == cell.tolist()


def test_state_round_trip_is_exact_and_a_copy(wall_grid: OccupancyGrid) -> None:
    grid = OccupancyGrid(BOUNDS_XY)
    grid.integrate(make_observation([FLOOR, WALL]), agent_xy=CAMERA_XY)
    saved = grid.to_state()
    restored = OccupancyGrid.from_state(saved)
    for name in ("free_hits", "occupied_hits", "explored", "state", "navigable"):
        np.testing.assert_array_equal(getattr(restored, name), getattr(grid, name))
    assert restored.bounds_xy == BOUNDS_XY and saved.agent_xy == saved.start_xy == CAMERA_XY
    grid.integrate(make_observation([FLOOR, WALL]))
    assert not np.array_equal(saved.free_hits, grid.free_hits)  # the state is a copy
    with pytest.raises(ValueError):
        saved.free_hits[0, 0] = 1


def test_state_with_wrong_shapes_is_rejected() -> None:
    zeros, explored = np.zeros((10, 10), np.int32), np.zeros((10, 10), bool)
    with pytest.raises(FormatError, match="shape"):
        OccupancyGridState(OccupancyConfig(), (0.0, 0.0, 1.0, 1.0), np.zeros((5, 5), np.int32), zeros, explored)
    with pytest.raises(FormatError, match="non-negative"):
        OccupancyGridState(OccupancyConfig(), (0.0, 0.0, 1.0, 1.0), zeros - 1, zeros, explored)


def test_arrays_are_read_only(wall_grid: OccupancyGrid) -> None:
    for name in ("state", "explored", "free_hits", "occupied_hits", "traversable"):
        with pytest.raises(ValueError):
            getattr(wall_grid, name)[0, 0] = 1


def test_covering_grows_bounds_by_margin() -> None:
    grid = OccupancyGrid.covering([[0.0, 0.0], [2.0, 1.0]], margin_m=3.0)
    assert grid.bounds_xy == (-3.0, -3.0, 5.0, 4.0)
    assert grid.shape == (70, 80)
    with pytest.raises(FormatError):
        OccupancyGrid.covering(np.zeros((0, 2)), margin_m=1.0)


def test_config_is_strict() -> None:
    config = config_from_dict(OccupancyConfig, {"cell_size_m": 0.05, "point_stride_px": 4})
    assert config.cell_size_m == 0.05 and config_from_dict(OccupancyConfig, config_to_dict(config)) == config
    with pytest.raises(ConfigError, match="unknown"):
        config_from_dict(OccupancyConfig, {"cell_size": 0.1})
    bad_values = (
        {"cell_size_m": 0.0},
        {"obstacle_max_height_m": 0.05},
        {"point_stride_px": 0},
        {"explored_radius_m": -1.0},
    )
    for bad in bad_values:
        with pytest.raises(ConfigError):
            OccupancyConfig(**bad)


def test_bad_inputs_raise_format_errors() -> None:
    grid = OccupancyGrid(BOUNDS_XY)
    with pytest.raises(FormatError, match="Observation"):
        grid.integrate(np.zeros((240, 320)))  # type: ignore[arg-type]
    with pytest.raises(FormatError, match="agent_xy"):
        grid.mark_agent([math.nan, 0.0])
    with pytest.raises(FormatError, match="agent_xy"):
        grid.integrate(make_observation([FLOOR]), agent_xy=[1.0, 2.0, 3.0])
    with pytest.raises(FormatError, match="bounds_xy"):
        OccupancyGrid((0.0, 0.0, -1.0, 1.0))
    with pytest.raises(FormatError, match="cells"):
        grid.cell_to_world([0.5, 1.5])
