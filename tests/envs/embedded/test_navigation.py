"""The navigable grid: rasterisation and inflation, shortest paths, snapping, moves, errors."""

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
    NavigationError,
    TargetNotNavigable,
    TargetUnreachable,
    config_from_dict,
    config_to_dict,
)
from obsgraph.envs.embedded.navigation import MoveResult, NavGrid, NavGridConfig, NavPath

CELL_M = 0.05
RADIUS_M = 0.18
WALL_M = 0.1
HOUSE_XY = (0.0, 0.0, 6.0, 4.0)
LEFT_XY = np.array([1.5, 1.0])
RIGHT_XY = np.array([4.5, 1.0])
#: The inner wall between the two rooms spans x in [2.95, 3.05].
INNER_X = (2.95, 3.05)


def _outer_walls() -> list[tuple[float, float, float, float]]:
    xmin, ymin, xmax, ymax = HOUSE_XY
    return [
        (xmin, ymin, xmax, ymin + WALL_M),
        (xmin, ymax - WALL_M, xmax, ymax),
        (xmin, ymin, xmin + WALL_M, ymax),
        (xmax - WALL_M, ymin, xmax, ymax),
    ]


def _two_rooms(door: tuple[float, float] | None) -> list[tuple[float, float, float, float]]:
    """A 6 m x 4 m house split at x = 3 by a wall with a doorway spanning y in ``door``."""
    if door is None:
        return [*_outer_walls(), (INNER_X[0], 0.0, INNER_X[1], 4.0)]
    return [*_outer_walls(), (INNER_X[0], 0.0, INNER_X[1], door[0]), (INNER_X[0], door[1], INNER_X[1], 4.0)]


def _grid(door: tuple[float, float] | None, **overrides: float) -> NavGrid:
    return NavGrid.from_footprints(_two_rooms(door), HOUSE_XY, NavGridConfig(**overrides))


def _dense(points: np.ndarray, step_m: float) -> np.ndarray:
    """Points every ``step_m`` (or closer) along a polyline, vertices included."""
    pieces = [points[:1]]
    for a, b in zip(points[:-1], points[1:]):
        n = max(1, math.ceil(np.linalg.norm(b - a) / step_m))
        t = np.arange(1, n + 1)[:, None] / n
        pieces.append((1.0 - t) * a + t * b)
    return np.vstack(pieces)


def _rect_distance_m(points: np.ndarray, rect: tuple[float, float, float, float]) -> np.ndarray:
    xmin, ymin, xmax, ymax = rect
    dx = np.maximum.reduce([xmin - points[:, 0], np.zeros(len(points)), points[:, 0] - xmax])
    dy = np.maximum.reduce([ymin - points[:, 1], np.zeros(len(points)), points[:, 1] - ymax])
    return np.hypot(dx, dy)


# --- rasterisation and inflation -----------------------------------------------------------------


def test_footprints_rasterise_to_the_cells_they_overlap() -> None:
    config = NavGridConfig(cell_size_m=0.1, agent_radius_m=0.0)
    grid = NavGrid.from_footprints([(0.3, 0.3, 0.5, 0.5)], (0.0, 0.0, 1.0, 1.0), config)
    expected = np.ones((10, 10), dtype=bool)
    expected[3:5, 3:5] = False
    np.testing.assert_array_equal(grid.free_mask, expected)
    unaligned = NavGrid.from_footprints([(0.31, 0.31, 0.49, 0.41)], (0.0, 0.0, 1.0, 1.0), config)
    expected = np.ones((10, 10), dtype=bool)
    expected[3:5, 3:5] = False
    np.testing.assert_array_equal(unaligned.free_mask, expected)


def test_inflation_keeps_cells_farther_than_the_radius_from_obstacles_and_bounds() -> None:
    config = NavGridConfig(cell_size_m=0.1, agent_radius_m=0.12)
    grid = NavGrid.from_footprints([(0.3, 0.3, 0.5, 0.5)], (0.0, 0.0, 1.0, 1.0), config)
    free = grid.free_mask
    assert free[4, 6]  # centre (0.65, 0.45): 0.15 m from the box, 0.35 m from the bounds
    assert not free[5, 5]  # centre (0.55, 0.55): hypot(0.05, 0.05) from the box corner
    assert not free[0, 5]  # centre y = 0.05: 0.05 m from the outside
    assert not free[2, 5]  # centre (0.55, 0.25): 0.07 m from the box corner
    assert free[1, 1]  # centre (0.15, 0.15): 0.15 m from the outside, 0.21 m from the box
    assert not free[1, 0]  # centre x = 0.05
    assert free.shape == grid.shape == (10, 10)


def test_grid_covers_the_bounds_in_whole_cells() -> None:
    grid = NavGrid.from_footprints([], (-1.0, 2.0, 0.03, 2.5), NavGridConfig(cell_size_m=0.1))
    assert grid.shape == (5, 11)
    assert grid.origin_xy == (-1.0, 2.0)
    assert grid.cell_size_m == 0.1


def test_a_doorway_narrower_than_the_agent_is_blocked() -> None:
    narrow = _grid((1.85, 2.15))  # 0.30 m < 2 x 0.18 m
    wide = _grid((1.75, 2.25))  # 0.50 m
    assert narrow.num_components == 2
    assert math.isinf(narrow.geodesic_distance(LEFT_XY, RIGHT_XY))
    assert not narrow.is_navigable([3.0, 2.0])
    assert wide.num_components == 1
    assert wide.is_navigable([3.0, 2.0])
    assert math.isfinite(wide.geodesic_distance(LEFT_XY, RIGHT_XY))
    slim_agent = _grid((1.85, 2.15), agent_radius_m=0.1)
    assert math.isfinite(slim_agent.geodesic_distance(LEFT_XY, RIGHT_XY))


# --- coordinates -------------------------------------------------------------------------------


def test_rows_run_along_y_and_columns_along_x() -> None:
    grid = NavGrid.from_mask(np.ones((6, 8), dtype=bool), (-1.0, 2.0), 0.1)
    np.testing.assert_array_equal(grid.world_to_cell([-0.74, 2.37]), [3, 2])
    np.testing.assert_allclose(grid.cell_to_world([3, 2]), [-0.75, 2.35])
    cells = np.array([[0, 0], [5, 7], [2, 6]])
    np.testing.assert_array_equal(grid.world_to_cell(grid.cell_to_world(cells)), cells)
    inside_outside = grid.is_navigable([[-0.95, 2.05], [-1.01, 2.05], [-0.95, 2.61]])
    np.testing.assert_array_equal(inside_outside, [True, False, False])
    with pytest.raises(FormatError):
        grid.cell_to_world([1.5, 2.0])


# --- distances and paths -----------------------------------------------------------------------


def test_distance_field_uses_eight_connected_moves_without_corner_cutting() -> None:
    open_grid = NavGrid.from_mask(np.ones((5, 5), dtype=bool), (0.0, 0.0), 1.0)
    field = open_grid.distance_field([2.5, 2.5])
    assert field[2, 2] == 0.0
    assert field[0, 2] == pytest.approx(2.0)
    assert field[0, 1] == pytest.approx(1.0 + math.sqrt(2.0))
    assert field[0, 0] == pytest.approx(2.0 * math.sqrt(2.0))
    four_config = NavGridConfig(cell_size_m=1.0, allow_diagonal=False)
    four = NavGrid.from_mask(np.ones((5, 5), dtype=bool), (0.0, 0.0), 1.0, four_config)
    assert four.distance_field([2.5, 2.5])[0, 0] == pytest.approx(4.0)
    checker = NavGrid.from_mask(np.array([[True, False], [False, True]]), (0.0, 0.0), 1.0)
    assert checker.num_components == 2
    assert math.isinf(checker.distance_field([0.5, 0.5])[1, 1])
    assert math.isinf(checker.geodesic_distance([0.5, 0.5], [1.5, 1.5]))


def test_path_in_open_space_is_the_straight_segment() -> None:
    grid = NavGrid.from_footprints([], (0.0, 0.0, 4.0, 3.0), NavGridConfig(cell_size_m=CELL_M))
    path = grid.shortest_path([0.5, 0.5], [3.3, 2.1])
    np.testing.assert_array_equal(path.points, [[0.5, 0.5], [3.3, 2.1]])
    assert path.length_m == pytest.approx(math.hypot(2.8, 1.6))


def test_geodesic_around_a_wall_matches_the_hand_computed_length() -> None:
    grid = _grid((3.0, 3.9))
    # The inflated wall end is a stadium: circles of radius r about (2.95, 3) and (3.05, 3).
    # By symmetry the shortest path is tangent + arc on each side plus the 0.1 m flat top.
    corner = np.array([2.95, 3.0])
    to_start = LEFT_XY - corner
    d = float(np.linalg.norm(to_start))
    start_angle = math.atan2(to_start[1], to_start[0]) % (2.0 * math.pi)
    arc_rad = start_angle - math.acos(RADIUS_M / d) - math.pi / 2.0
    expected_m = 2.0 * (math.sqrt(d * d - RADIUS_M**2) + RADIUS_M * arc_rad) + 0.1
    geodesic_m = grid.geodesic_distance(LEFT_XY, RIGHT_XY)
    assert geodesic_m > np.linalg.norm(RIGHT_XY - LEFT_XY) + 2.0
    assert geodesic_m == pytest.approx(expected_m, rel=0.03)
    staircase_m = grid.distance_field(RIGHT_XY)[tuple(grid.world_to_cell(LEFT_XY))]
    assert geodesic_m <= staircase_m + CELL_M * math.sqrt(2.0)
    assert staircase_m <= 1.09 * expected_m


def test_shortest_path_keeps_the_agent_radius_from_every_obstacle() -> None:
    footprints = _two_rooms((3.0, 3.9))
    grid = NavGrid.from_footprints(footprints, HOUSE_XY, NavGridConfig())
    path = grid.shortest_path(LEFT_XY, RIGHT_XY)
    np.testing.assert_array_equal(path.points[0], LEFT_XY)
    np.testing.assert_array_equal(path.points[-1], RIGHT_XY)
    assert len(path.points) < 12  # smoothed, not a staircase of cell centres
    samples = _dense(path.points, CELL_M / 10.0)
    assert grid.is_navigable(samples).all()
    clearance_m = np.min([_rect_distance_m(samples, rect) for rect in footprints], axis=0)
    assert clearance_m.min() >= RADIUS_M - CELL_M
    assert path.length_m == pytest.approx(np.linalg.norm(np.diff(path.points, axis=0), axis=1).sum())


def test_separate_components_are_unreachable() -> None:
    grid = NavGrid.from_footprints([*_outer_walls(), (1.95, 0.0, 2.05, 4.0)], HOUSE_XY, NavGridConfig())
    assert grid.num_components == 2
    left = grid.components[tuple(grid.world_to_cell(np.array([1.0, 1.0])))]
    right = grid.components[tuple(grid.world_to_cell(RIGHT_XY))]
    assert left != right and left > 0 and right > 0
    assert grid.largest_component_mask[tuple(grid.world_to_cell(RIGHT_XY))]
    assert not grid.largest_component_mask[tuple(grid.world_to_cell(np.array([1.0, 1.0])))]
    with pytest.raises(TargetUnreachable):
        grid.shortest_path([1.0, 1.0], RIGHT_XY)
    with pytest.raises(TargetUnreachable):
        grid.advance([1.0, 1.0], RIGHT_XY, 1.0)
    assert grid.geodesic_distance([1.0, 1.0], RIGHT_XY) == math.inf
    assert math.isinf(grid.distance_field(RIGHT_XY)[tuple(grid.world_to_cell(np.array([1.0, 1.0])))])


def test_from_mask_agrees_with_from_footprints() -> None:
    built = _grid((3.0, 3.9))
    wrapped = NavGrid.from_mask(built.free_mask, built.origin_xy, built.cell_size_m, built.config)
    np.testing.assert_array_equal(wrapped.components, built.components)
    np.testing.assert_array_equal(wrapped.distance_field(RIGHT_XY), built.distance_field(RIGHT_XY))
    np.testing.assert_array_equal(
        wrapped.shortest_path(LEFT_XY, RIGHT_XY).points, built.shortest_path(LEFT_XY, RIGHT_XY).points
    )
    assert NavGrid.from_mask(built.free_mask, built.origin_xy, built.cell_size_m).config.cell_size_m == CELL_M


# --- moves -------------------------------------------------------------------------------------


def test_advance_walks_one_step_along_the_path_and_reaches_the_goal() -> None:
    grid = _grid((3.0, 3.9))
    path = grid.shortest_path(LEFT_XY, RIGHT_XY)
    move = grid.advance(LEFT_XY, RIGHT_XY, 1.0)
    assert not move.reached
    assert move.length_m == pytest.approx(1.0)
    # the first path segment is longer than 1 m, so the move ends 1 m along it
    first = path.points[1] - path.points[0]
    assert np.linalg.norm(first) > 1.0
    np.testing.assert_allclose(move.position, LEFT_XY + first / np.linalg.norm(first))
    np.testing.assert_array_equal(move.path_walked[0], LEFT_XY)
    np.testing.assert_array_equal(move.path_walked[-1], move.position)

    position, walked_m, steps = LEFT_XY, 0.0, 0
    while True:
        move = grid.advance(position, RIGHT_XY, 1.0)
        steps += 1
        walked_m += move.length_m
        position = move.position
        assert move.length_m <= 1.0 + 1e-9
        if move.reached:
            break
        assert move.length_m == pytest.approx(1.0)
    np.testing.assert_array_equal(position, RIGHT_XY)
    assert steps == math.ceil(path.length_m)
    assert walked_m == pytest.approx(path.length_m, abs=CELL_M)


def test_advance_defaults_to_the_configured_step_length() -> None:
    grid = _grid((3.0, 3.9), step_length_m=0.5)
    assert grid.advance(LEFT_XY, RIGHT_XY).length_m == pytest.approx(0.5)
    near = grid.advance(LEFT_XY, LEFT_XY + [0.2, 0.1])
    assert near.reached and near.length_m == pytest.approx(math.hypot(0.2, 0.1))
    stay = grid.advance(LEFT_XY, RIGHT_XY, 0.0)
    np.testing.assert_array_equal(stay.position, LEFT_XY)
    assert stay.length_m == 0.0 and not stay.reached


# --- snapping ----------------------------------------------------------------------------------


def test_snap_moves_a_target_inside_a_wall_to_the_nearest_free_cell_centre() -> None:
    grid = _grid((3.0, 3.9))
    # free cells beside the wall start where the clearance exceeds 0.18 m: centres x = 2.725 | 3.275
    np.testing.assert_allclose(grid.snap([3.01, 1.01]), [3.275, 1.025])
    np.testing.assert_array_equal(grid.snap(LEFT_XY), LEFT_XY)
    both = grid.snap([[3.01, 1.01], [1.5, 1.0]])
    assert both.shape == (2, 2) and grid.is_navigable(both).all()
    path = grid.shortest_path(LEFT_XY, [3.01, 1.01])
    np.testing.assert_allclose(path.points[-1], [3.275, 1.025])


def test_targets_beyond_the_snap_radius_are_not_navigable() -> None:
    tight = _grid((3.0, 3.9), snap_radius_m=0.2)
    with pytest.raises(TargetNotNavigable, match="snap_radius_m=0.2"):
        tight.snap([3.01, 1.01])
    grid = _grid((3.0, 3.9))
    for target in ([10.0, 10.0], [3.0, -2.0]):
        with pytest.raises(TargetNotNavigable):
            grid.snap(target)
        with pytest.raises(TargetNotNavigable):
            grid.shortest_path(LEFT_XY, target)
        with pytest.raises(TargetNotNavigable):
            grid.geodesic_distance(LEFT_XY, target)
        with pytest.raises(TargetNotNavigable):
            grid.advance(LEFT_XY, target, 1.0)
        with pytest.raises(TargetNotNavigable):
            grid.distance_field(target)


def test_snap_to_largest_component_ignores_the_snap_radius() -> None:
    grid = NavGrid.from_footprints([*_outer_walls(), (1.95, 0.0, 2.05, 4.0)], HOUSE_XY, NavGridConfig())
    # the big room's free cells start at x = 2.05 + 0.18 -> first centre 2.275; nearest row to y = 1.01
    np.testing.assert_allclose(grid.snap_to_largest_component([1.0, 1.01]), [2.275, 1.025])
    np.testing.assert_array_equal(grid.snap_to_largest_component(RIGHT_XY), RIGHT_XY)
    np.testing.assert_allclose(grid.snap_to_largest_component([[30.0, 1.01], [4.5, 1.0]]), [[5.675, 1.025], [4.5, 1.0]])
    with pytest.raises(NavigationError):
        NavGrid.from_mask(np.zeros((2, 2), dtype=bool), (0.0, 0.0), 1.0).snap_to_largest_component([0.5, 0.5])


# --- sampling, caching, records, errors --------------------------------------------------------


def test_random_navigable_points_are_seeded_and_in_the_largest_component() -> None:
    grid = NavGrid.from_footprints([*_outer_walls(), (1.95, 0.0, 2.05, 4.0)], HOUSE_XY, NavGridConfig())
    draws = np.array([grid.random_navigable_point(np.random.default_rng(seed)) for seed in range(30)])
    again = np.array([grid.random_navigable_point(np.random.default_rng(seed)) for seed in range(30)])
    np.testing.assert_array_equal(draws, again)
    cells = grid.world_to_cell(draws)
    assert grid.largest_component_mask[cells[:, 0], cells[:, 1]].all()
    anywhere = np.array([grid.random_navigable_point(np.random.default_rng(s), False) for s in range(60)])
    assert grid.is_navigable(anywhere).all() and (anywhere[:, 0] < 2.0).any()
    blocked = NavGrid.from_mask(np.zeros((3, 3), dtype=bool), (0.0, 0.0), 1.0)
    with pytest.raises(NavigationError):
        blocked.random_navigable_point(np.random.default_rng(0))
    with pytest.raises(TargetNotNavigable):
        blocked.snap([1.5, 1.5])
    assert not blocked.largest_component_mask.any()


def test_distance_cache_size_bounds_the_cached_trees() -> None:
    config = NavGridConfig(cell_size_m=1.0, distance_cache_size=2)
    grid = NavGrid.from_mask(np.ones((4, 4), dtype=bool), (0.0, 0.0), 1.0, config)
    for goal in ([0.5, 0.5], [1.5, 0.5], [2.5, 0.5], [2.5, 0.5]):
        grid.distance_field(goal)
    info = grid._shortest_tree.cache_info()
    assert (info.currsize, info.hits, info.misses) == (2, 1, 3)


def test_records_are_frozen_and_read_only() -> None:
    grid = _grid((3.0, 3.9))
    path = grid.shortest_path(LEFT_XY, RIGHT_XY)
    move = grid.advance(LEFT_XY, RIGHT_XY, 1.0)
    assert isinstance(path, NavPath) and isinstance(move, MoveResult)
    with pytest.raises(dataclasses.FrozenInstanceError):
        path.length_m = 0.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        path.points[0, 0] = 1.0
    with pytest.raises(ValueError):
        move.position[0] = 1.0
    with pytest.raises(ValueError):
        grid.free_mask[0, 0] = True
    assert not hasattr(path, "__dict__") and not hasattr(move, "__dict__")
    with pytest.raises(FormatError):
        NavPath(np.zeros((0, 2)), 0.0)


def test_config_is_strict_and_round_trips() -> None:
    config = NavGridConfig(cell_size_m=0.1, step_length_m=0.75)
    assert config_from_dict(NavGridConfig, config_to_dict(config)) == config
    with pytest.raises(ConfigError):
        config_from_dict(NavGridConfig, {"cell_size": 0.1})
    for bad in (
        {"cell_size_m": 0.0},
        {"agent_radius_m": -0.1},
        {"step_length_m": math.inf},
        {"snap_radius_m": -1.0},
        {"distance_cache_size": 0},
    ):
        with pytest.raises(ConfigError):
            config_from_dict(NavGridConfig, bad)
    with pytest.raises(ConfigError):
        NavGrid.from_mask(np.ones((2, 2), dtype=bool), (0.0, 0.0), 0.1, NavGridConfig(cell_size_m=0.05))


@pytest.mark.parametrize("bad", [[math.nan, 1.0], [1.0, math.inf], [1.0, 2.0, 3.0], "here"])
def test_malformed_positions_raise_format_errors(bad: object) -> None:
    grid = _grid((3.0, 3.9))
    calls = [
        lambda: grid.is_navigable(bad),
        lambda: grid.snap(bad),
        lambda: grid.world_to_cell(bad),
        lambda: grid.shortest_path(bad, RIGHT_XY),
        lambda: grid.geodesic_distance(LEFT_XY, bad),
        lambda: grid.advance(bad, RIGHT_XY, 1.0),
        lambda: grid.distance_field(bad),
    ]
    for call in calls:
        with pytest.raises(FormatError):
            call()


def test_malformed_construction_and_moves_raise_format_errors() -> None:
    with pytest.raises(FormatError):
        NavGrid.from_footprints([], (0.0, 0.0, -1.0, 1.0))
    with pytest.raises(FormatError):
        NavGrid.from_footprints([], (0.0, 0.0, math.nan, 1.0))
    with pytest.raises(FormatError):
        NavGrid.from_footprints([(1.0, 1.0, 0.5, 2.0)], (0.0, 0.0, 3.0, 3.0))
    with pytest.raises(FormatError):
        NavGrid.from_footprints([(1.0, 1.0, math.nan, 2.0)], (0.0, 0.0, 3.0, 3.0))
    with pytest.raises(FormatError):
        NavGrid.from_footprints([(1.0, 1.0, 2.0, 2.0), (1.0, 1.0, 2.0)], (0.0, 0.0, 3.0, 3.0))
    with pytest.raises(FormatError):
        NavGrid.from_footprints([1.0, 1.0, 2.0, 2.0], (0.0, 0.0, 3.0, 3.0))
    with pytest.raises(FormatError):
        NavGrid.from_footprints([], ("a", 0.0, 3.0, 3.0))
    with pytest.raises(FormatError):
        NavGrid.from_mask(np.ones((3, 3), dtype=np.uint8), (0.0, 0.0), 0.1)
    with pytest.raises(FormatError):
        NavGrid.from_mask(np.ones((3, 3), dtype=bool), (math.nan, 0.0), 0.1)
    with pytest.raises(FormatError):
        _grid((3.0, 3.9)).advance(LEFT_XY, RIGHT_XY, -1.0)


# --- properties --------------------------------------------------------------------------------

rects = st.tuples(st.integers(0, 17), st.integers(0, 21), st.integers(1, 8), st.integers(1, 8))
#: A position in cell units (column, row): a cell index (some outside the 22 x 18 grid, to be
#: snapped or refused) plus an offset that keeps it off the grid lines.
cell_positions = st.tuples(st.integers(-3, 24), st.floats(0.05, 0.95), st.integers(-3, 20), st.floats(0.05, 0.95))


@settings(max_examples=60, deadline=None)
@given(
    blocked=st.lists(rects, max_size=6),
    origin=st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0)),
    start=cell_positions,
    goal=cell_positions,
)
def test_paths_in_random_fields_are_free_and_no_shorter_than_the_chord(
    blocked: list[tuple[int, int, int, int]],
    origin: tuple[float, float],
    start: tuple[int, float, int, float],
    goal: tuple[int, float, int, float],
) -> None:
    cell_m = 0.1
    mask = np.ones((18, 22), dtype=bool)
    for row, col, height, width in blocked:
        mask[row : row + height, col : col + width] = False
    grid = NavGrid.from_mask(mask, origin, cell_m, NavGridConfig(cell_size_m=cell_m, snap_radius_m=0.3))
    start_xy = np.asarray(origin) + cell_m * np.array([start[0] + start[1], start[2] + start[3]])
    goal_xy = np.asarray(origin) + cell_m * np.array([goal[0] + goal[1], goal[2] + goal[3]])
    try:
        snapped_start, snapped_goal = grid.snap(start_xy), grid.snap(goal_xy)
    except TargetNotNavigable:
        with pytest.raises(TargetNotNavigable):
            grid.shortest_path(start_xy, goal_xy)
        return
    start_cell, goal_cell = tuple(grid.world_to_cell(snapped_start)), tuple(grid.world_to_cell(snapped_goal))
    if grid.components[start_cell] != grid.components[goal_cell]:
        with pytest.raises(TargetUnreachable):
            grid.shortest_path(start_xy, goal_xy)
        assert grid.geodesic_distance(start_xy, goal_xy) == math.inf
        return
    path = grid.shortest_path(start_xy, goal_xy)
    np.testing.assert_array_equal(path.points[0], snapped_start)
    np.testing.assert_array_equal(path.points[-1], snapped_goal)
    chord_m = float(np.linalg.norm(snapped_goal - snapped_start))
    geodesic_m = grid.geodesic_distance(start_xy, goal_xy)
    assert geodesic_m == path.length_m
    assert geodesic_m >= chord_m - cell_m
    assert geodesic_m <= grid.distance_field(goal_xy)[start_cell] + cell_m * math.sqrt(2.0) + 1e-9
    assert grid.is_navigable(_dense(path.points, cell_m / 8.0)).all()


# Dense houses (HouseConfig.hm3d) --------------------------------------------------------------


@pytest.mark.parametrize("seed", [3000, 3001])
def test_dense_houses_stay_navigable_in_every_room(seed: int) -> None:
    """At the generator's agent radius, nearly all free space of every room (open-plan, L-shaped or
    crowded) is one component with the rest of the house."""
    from obsgraph.envs.embedded.house import HouseConfig, generate_house

    house = generate_house(seed, HouseConfig.hm3d())
    grid = NavGrid.from_footprints(
        house.obstacle_footprints(), house.bounds_xy, NavGridConfig(agent_radius_m=house.config.agent_radius_m)
    )
    rows, cols = np.indices(grid.shape)
    xy = grid.cell_to_world(np.stack([rows.ravel(), cols.ravel()], axis=1)).reshape(*grid.shape, 2)
    main = grid.largest_component_mask
    assert main.sum() >= 0.97 * grid.free_mask.sum()
    for room in house.rooms:
        free = room.contains(xy) & grid.free_mask
        assert free.sum() >= 0.1 * room.area_m2 / grid.cell_size_m**2, room.name  # a crowded room is still walkable
        assert (free & main).sum() >= 0.9 * free.sum(), room.name
        centre = grid.snap_to_largest_component(room.interior_point_xy)
        assert bool(room.contains(centre)) or house.room_at(centre) is not None
