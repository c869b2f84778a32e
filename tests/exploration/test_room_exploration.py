"""Room exploration: the disc cover of unexplored cells (bound, partition, minimal counts), the
geodesic field, line of sight, the targets (navigable, observing, nearest), the room mask, the
projection onto a view (in front / behind / occluded) and the top-down map."""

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
    NodeNotFound,
    camera_pose_from_yaw_pitch,
    config_from_dict,
    config_to_dict,
    project,
)
from obsgraph.exploration.occupancy import CellState, OccupancyConfig, OccupancyGrid, OccupancyGridState
from obsgraph.exploration.room_exploration import (
    CLUSTER_COLOURS,
    RoomExplorationConfig,
    RoomExplorationTarget,
    cluster_unexplored,
    draw_room_exploration_map,
    geodesic_distance_field,
    has_line_of_sight,
    project_targets_onto_view,
    room_exploration_targets,
    room_mask_on_grid,
)
from obsgraph.graph.rooms import RoomSegmentation

CELL_M = 0.1


def make_grid(
    bounds_xy: tuple[float, float, float, float],
    occupied: np.ndarray,
    explored: np.ndarray,
    agent_xy: tuple[float, float],
    free: np.ndarray | None = None,
) -> OccupancyGrid:
    """A grid seen free everywhere (or where ``free``), occupied where ``occupied``."""
    free_hits = np.ones(occupied.shape, np.int32) if free is None else free.astype(np.int32)
    state = OccupancyGridState(
        OccupancyConfig(), bounds_xy, free_hits, occupied.astype(np.int32) * 2, explored, agent_xy=agent_xy
    )
    return OccupancyGrid.from_state(state)


def walled(shape: tuple[int, int]) -> np.ndarray:
    occupied = np.zeros(shape, bool)
    occupied[[0, -1], :] = True
    occupied[:, [0, -1]] = True
    return occupied


def cell_centres(rows: range, cols: range) -> np.ndarray:
    r, c = np.meshgrid(np.array(rows), np.array(cols), indexing="ij")
    return np.stack([(c.ravel() + 0.5) * CELL_M, (r.ravel() + 0.5) * CELL_M], axis=-1)


def segment_is_clear(grid: OccupancyGrid, start: np.ndarray, end: np.ndarray) -> bool:
    """Independent dense check: no occupied cell on the segment (1 cm steps)."""
    t = np.linspace(0.0, 1.0, int(np.hypot(*(end - start)) / 0.01) + 2)
    cells = grid.world_to_cell(start + t[:, None] * (end - start))
    return not np.any(grid.state[cells[:, 0], cells[:, 1]] == CellState.OCCUPIED)


# ----------------------------------------------------------------------------- clustering


def test_cluster_example_assigns_first_covering_disc() -> None:
    clusters = cluster_unexplored([[0.0, 0.0], [0.5, 0.0], [3.0, 0.0]], 2.0)
    assert [c.member_indices.tolist() for c in clusters] == [[0, 1], [2]]
    assert clusters[0].centre_xy == (0.25, 0.0) and clusters[1].centre_xy == (3.0, 0.0)  # means within the bound
    assert cluster_unexplored(np.zeros((0, 2)), 2.0) == ()


def test_thin_strip_of_length_2r_needs_exactly_two_clusters() -> None:
    # 4.0 m × 0.6 m of 0.1 m cells, r = 2: the end cells are 3.9 m > r apart (>= 2 clusters),
    # and each 2.0 × 0.6 half fits a disc of diameter 2 centred between cells (0.95² + 0.25² < 1).
    cells = cell_centres(range(6), range(40))
    clusters = cluster_unexplored(cells, 2.0, cell_size_m=CELL_M)
    assert len(clusters) == 2
    assert sorted(len(c.member_indices) for c in clusters) == [120, 120]
    for cluster in clusters:
        assert np.all(np.hypot(*(cells[cluster.member_indices] - cluster.centre_xy).T) <= 1.0 + 1e-9)


def test_rectangle_needs_no_more_discs_than_a_tiling() -> None:
    # 4 m × 2 m: a 3 × 2 tiling of 1.33 m × 1 m tiles fits discs of diameter 2 (0.67² + 0.5² < 1),
    # so 6 clusters suffice; the classic max-coverage greedy alone leaves slivers and takes 8.
    cells = cell_centres(range(20), range(40))
    clusters = cluster_unexplored(cells, 2.0, cell_size_m=CELL_M)
    assert len(clusters) <= 6


def test_one_dimensional_strip_and_compact_blobs() -> None:
    line = cell_centres(range(1), range(40))  # x = 0.05 … 3.95: two discs of diameter 2
    assert len(cluster_unexplored(line, 2.0)) == 2
    disc = cell_centres(range(40), range(40))
    disc = disc[np.hypot(*(disc - [2.0, 2.0]).T) <= 0.9]
    assert len(cluster_unexplored(disc, 2.0, cell_size_m=CELL_M)) == 1
    two_blobs = np.concatenate([disc, disc + [5.0, 0.0]])
    clusters = cluster_unexplored(two_blobs, 2.0, cell_size_m=CELL_M)
    assert len(clusters) == 2 and [len(c.member_indices) for c in clusters] == [len(disc), len(disc)]


@settings(max_examples=40, deadline=None)
@given(
    cells=st.sets(st.tuples(st.integers(0, 30), st.integers(0, 30)), min_size=1, max_size=150),
    r=st.floats(0.2, 3.0),
    with_corners=st.booleans(),
)
def test_cover_bound_partition_and_lower_bound(cells: set[tuple[int, int]], r: float, with_corners: bool) -> None:
    points = np.array(sorted(cells), dtype=np.float64) * CELL_M
    clusters = cluster_unexplored(points, r, cell_size_m=CELL_M if with_corners else None)
    members = np.concatenate([c.member_indices for c in clusters])
    assert sorted(members.tolist()) == list(range(len(points)))  # a partition
    for cluster in clusters:
        assert np.all(np.hypot(*(points[cluster.member_indices] - cluster.centre_xy).T) <= r / 2 + 1e-9)
    assert [len(c.member_indices) for c in clusters] == sorted((len(c.member_indices) for c in clusters), reverse=True)
    # Cells pairwise more than r apart need a cluster each: a greedy packing is a lower bound.
    packing: list[np.ndarray] = []
    for point in points:
        if all(np.hypot(*(point - q)) > r + 1e-9 for q in packing):
            packing.append(point)
    assert len(packing) <= len(clusters) <= len(points)


def test_cluster_input_errors() -> None:
    with pytest.raises(FormatError):
        cluster_unexplored([[0.0, 0.0, 0.0]], 2.0)
    with pytest.raises(FormatError):
        cluster_unexplored([[0.0, np.nan]], 2.0)
    with pytest.raises(FormatError):
        cluster_unexplored([[0.0, 0.0]], 0.0)
    with pytest.raises(FormatError):
        cluster_unexplored([[0.0, 0.0]], 1.0, cell_size_m=-0.1)


# --------------------------------------------------------------------- geodesics and sight


def door_grid() -> OccupancyGrid:
    """6 m × 4 m, outer walls, a wall at x ∈ [3.0, 3.1) with a door at y ∈ [3.0, 3.6)."""
    occupied = walled((40, 60))
    occupied[:, 30] = True
    occupied[30:36, 30] = False
    return make_grid((0.0, 0.0, 6.0, 4.0), occupied, np.zeros((40, 60), bool), (1.05, 0.55))


def test_geodesic_distance_goes_through_the_door() -> None:
    grid = door_grid()
    field = geodesic_distance_field(grid, (1.05, 0.55))
    assert field[5, 10] == pytest.approx(0.0)
    # Straight 4.0 m; through the door's traversable rows (y 3.25 … 3.35) at least 2 × 3.40 m.
    row, col = grid.world_to_cell([5.05, 0.55])
    assert 6.7 <= field[row, col] <= 7.4
    assert np.all(np.isinf(field[~grid.navigable_island((1.05, 0.55))]))
    # Within open space the 8-connected path is at most 8.3 % longer than the straight line.
    row, col = grid.world_to_cell([2.45, 2.55])
    straight = math.hypot(2.45 - 1.05, 2.55 - 0.55)
    assert straight - 1e-9 <= field[row, col] <= 1.083 * straight


def test_line_of_sight_blocked_by_wall_not_by_unknown() -> None:
    grid = door_grid()
    starts = np.array([[1.05, 1.05], [1.05, 3.3], [2.55, 1.05]])
    np.testing.assert_array_equal(has_line_of_sight(grid, starts, (5.05, 3.3)), [False, True, False])
    unknown = make_grid(
        (0.0, 0.0, 2.0, 1.0),
        np.zeros((10, 20), bool),
        np.zeros((10, 20), bool),
        (0.5, 0.5),
        free=np.zeros((10, 20), bool),
    )
    assert has_line_of_sight(unknown, [[0.05, 0.05]], (1.95, 0.95)).tolist() == [True]
    # A blocked end is skipped when it lies within the ignored footprint.
    assert has_line_of_sight(grid, [[2.55, 1.05]], (3.05, 1.05)).tolist() == [False]
    assert has_line_of_sight(grid, [[2.55, 1.05]], (3.05, 1.05), ignore_within_m=0.2).tolist() == [True]
    with pytest.raises(FormatError):
        has_line_of_sight(grid, [[0.0, 0.0]], (1.0, 1.0), ignore_within_m=-1.0)


# --------------------------------------------------------------------------------- targets


def open_room() -> tuple[OccupancyGrid, np.ndarray]:
    """8 m × 4 m walled room; x < 3 m explored; the agent at (1.05, 2.05)."""
    explored = np.zeros((40, 80), bool)
    explored[:, :30] = True
    grid = make_grid((0.0, 0.0, 8.0, 4.0), walled((40, 80)), explored, (1.05, 2.05))
    return grid, np.ones((40, 80), bool)


def test_targets_are_navigable_observing_and_face_their_clusters() -> None:
    grid, room = open_room()
    config = RoomExplorationConfig(
        max_cluster_size_m=2.0, min_cluster_cells=1, observe_distance_m=1.5, min_observe_distance_m=0.5
    )
    targets = room_exploration_targets(grid, room, (1.05, 2.05), config)
    assert [t.cluster_id for t in targets] == [f"E{k}" for k in range(1, len(targets) + 1)]
    island = grid.navigable_island((1.05, 2.05))
    unexplored = island & ~grid.explored
    covered = np.concatenate([t.cells_xy for t in targets])
    # Every unexplored cell is in one cluster (none is dropped: min_cluster_cells=1) and no explored one.
    assert len(covered) == unexplored.sum() == len(np.unique(covered, axis=0))
    for target in targets:
        centre, spot = np.array(target.centre_xy), np.array(target.target_xy)
        assert np.all(np.hypot(*(target.cells_xy - centre).T) <= 1.0 + 1e-9)
        row, col = grid.world_to_cell(spot)
        assert island[row, col]
        assert 0.5 - 1e-9 <= np.hypot(*(spot - centre)) <= 1.5 + 1e-9
        assert segment_is_clear(grid, spot, centre)
        assert target.target_yaw == pytest.approx(math.atan2(*(centre - spot)[::-1]))
        assert target.path_length_m >= np.hypot(*(spot - [1.05, 2.05])) - 1e-9
    # The nearest cluster is observed from the side of the agent, at the observation distance.
    nearest = min(targets, key=lambda t: t.centre_xy[0])
    assert nearest.target_xy[0] < nearest.centre_xy[0]
    assert np.hypot(*(np.array(nearest.target_xy) - nearest.centre_xy)) == pytest.approx(1.5, abs=0.1)


def test_target_steps_around_an_obstacle_in_the_line_of_sight() -> None:
    # A pillar between the agent's side and the only unexplored patch (a disc at (5, 2)).
    occupied = walled((40, 80))
    occupied[17:24, 37:40] = True  # x 3.7 … 4.0, y 1.7 … 2.4
    explored = np.ones((40, 80), bool)
    centres = cell_centres(range(40), range(80)).reshape(40, 80, 2)
    explored[np.hypot(centres[..., 0] - 5.05, centres[..., 1] - 2.05) <= 0.5] = False
    grid = make_grid((0.0, 0.0, 8.0, 4.0), occupied, explored, (1.05, 2.05))
    config = RoomExplorationConfig(observe_distance_m=1.5, min_observe_distance_m=1.0)
    (target,) = room_exploration_targets(grid, np.ones((40, 80), bool), (1.05, 2.05), config)
    assert target.centre_xy == pytest.approx((5.05, 2.05), abs=0.05)  # the mean of a slightly uneven disc
    spot = np.array(target.target_xy)
    assert segment_is_clear(grid, spot, np.array(target.centre_xy))
    # Straight towards the agent the view would cross the pillar: the target is off that line.
    assert abs(spot[1] - 2.05) > 0.3


def test_only_the_rooms_cells_are_clustered_and_small_clusters_dropped() -> None:
    grid = door_grid()
    left = np.zeros((40, 60), bool)
    left[:, :30] = True
    targets = room_exploration_targets(grid, left, (1.05, 0.55))
    assert targets and all(np.all(t.cells_xy[:, 0] < 3.0) for t in targets)
    dropped = room_exploration_targets(grid, left, (1.05, 0.55), RoomExplorationConfig(min_cluster_cells=100_000))
    assert dropped == ()
    with pytest.raises(FormatError):
        room_exploration_targets(grid, left[:, :10], (1.05, 0.55))


def test_room_mask_on_grid_from_a_coarser_segmentation() -> None:
    grid = door_grid()
    labels = np.ones((20, 30), np.int32)
    labels[:, 15:] = 2  # x >= 3.0 on a 0.2 m grid
    segmentation = RoomSegmentation(labels, 0.2, (0.0, 0.0))
    mask = room_mask_on_grid(grid, segmentation, 2)
    expected = np.zeros((40, 60), bool)
    expected[:, 30:] = True
    np.testing.assert_array_equal(mask, expected)
    with pytest.raises(NodeNotFound):
        room_mask_on_grid(grid, segmentation, 7)


# ------------------------------------------------------------------------------- rendering

INTRINSICS = Intrinsics.from_hfov(160, 120, 90.0)
CAMERA = camera_pose_from_yaw_pitch([2.0, 2.0, 1.5], 0.0, math.radians(-30.0))
GREY = 100


def square_target(cluster_id: str, centre: tuple[float, float], target: tuple[float, float]) -> RoomExplorationTarget:
    cells = cell_centres(range(40), range(80))
    cells = cells[np.all(np.abs(cells - centre) < 0.5, axis=1)]
    return RoomExplorationTarget(cluster_id, cells, centre, target, 0.0, 1.0)


def test_projection_marks_the_cluster_in_front_and_not_the_one_behind() -> None:
    grid, _ = open_room()
    ahead = square_target("E1", (4.0, 2.0), (3.05, 2.05))
    behind = square_target("E2", (0.8, 2.0), (1.55, 2.05))
    view = np.full((120, 160, 3), GREY, np.uint8)
    result = project_targets_onto_view(grid, [ahead, behind], view, CAMERA, INTRINSICS)
    assert result.projected_ids == ("E1",) and result.has_projected("E1") and not result.has_projected("E2")
    assert result.pixel_counts[0] > 200
    assert np.array_equal(view, np.full((120, 160, 3), GREY, np.uint8))  # the input is not drawn on
    opacity = RoomExplorationConfig().fill_opacity
    blended = np.rint((1 - opacity) * GREY + opacity * np.array(CLUSTER_COLOURS[0])).astype(np.uint8)

    def pixel(x: float, y: float) -> np.ndarray:
        (u, v), _ = project(CAMERA.inverse().transform([x, y, 0.0]), INTRINSICS)
        return result.image[int(v), int(u)]

    np.testing.assert_array_equal(pixel(3.75, 1.65), blended)  # inside E1, off its label and outline
    np.testing.assert_array_equal(pixel(3.05, 2.05), CLUSTER_COLOURS[0])  # its target dot
    np.testing.assert_array_equal(pixel(3.2, 1.0), [GREY] * 3)  # floor outside the cluster
    assert np.all(result.image[:5] == GREY)  # above the horizon


def test_projection_respects_occlusion_by_depth() -> None:
    grid, _ = open_room()
    ahead = square_target("E1", (4.0, 2.0), (3.05, 2.05))
    view = np.full((120, 160, 3), GREY, np.uint8)
    wall = np.full((120, 160), 1.0, np.float32)  # something 1 m in front of the camera everywhere
    hidden = project_targets_onto_view(grid, [ahead], view, CAMERA, INTRINSICS, depth=wall)
    assert hidden.projected_ids == () and np.array_equal(hidden.image, view)
    far = np.full((120, 160), 50.0, np.float32)
    seen = project_targets_onto_view(grid, [ahead], view, CAMERA, INTRINSICS, depth=far)
    plain = project_targets_onto_view(grid, [ahead], view, CAMERA, INTRINSICS)
    assert seen.projected_ids == ("E1",) and np.array_equal(seen.image, plain.image)
    strict = RoomExplorationConfig(min_projected_pixels=100_000)
    assert project_targets_onto_view(grid, [ahead], view, CAMERA, INTRINSICS, config=strict).projected_ids == ()
    with pytest.raises(FormatError):
        project_targets_onto_view(grid, [ahead], view[:60], CAMERA, INTRINSICS)
    with pytest.raises(FormatError):
        project_targets_onto_view(grid, [ahead], view, CAMERA, INTRINSICS, depth=wall[:60])


def test_map_shows_explored_region_clusters_targets_and_agent() -> None:
    grid, room = open_room()
    targets = room_exploration_targets(grid, room, (1.05, 2.05))
    config = RoomExplorationConfig(map_cell_px=6, map_margin_m=0.5)
    image = np.asarray(draw_room_exploration_map(grid, targets, (1.05, 2.05), 0.0, room, config))
    assert image.shape == (240, 480, 3)  # the whole 40 × 80 grid, 6 px per cell

    def pixel(x: float, y: float) -> np.ndarray:
        return image[int((4.0 - y) / CELL_M * 6), int(x / CELL_M * 6)]

    np.testing.assert_array_equal(pixel(1.2, 2.05), [255, 200, 0])  # the arrow, just ahead of the agent
    np.testing.assert_array_equal(pixel(2.55, 0.95), [170, 220, 170])  # explored free
    np.testing.assert_array_equal(pixel(0.05, 0.05), [20, 40, 160])  # the room outline
    first = targets[0]
    # A cell of E1 away from every label (at the centres) and every target dot.
    marks = np.array([p for t in targets for p in (t.centre_xy, t.target_xy)])
    clearance = np.min(np.hypot(*(first.cells_xy[:, None, :] - marks[None, :, :]).transpose(2, 0, 1)), axis=1)
    corner = first.cells_xy[np.argmax(clearance)]
    expected = np.rint(0.3 * np.array([238, 238, 238]) + 0.7 * np.array(CLUSTER_COLOURS[0])).astype(np.uint8)
    np.testing.assert_array_equal(pixel(*corner), expected)
    np.testing.assert_array_equal(pixel(*first.target_xy), CLUSTER_COLOURS[0])
    # Only part of the room: the window shrinks to the room (and agent, targets) plus the margin.
    part = np.zeros((40, 80), bool)
    part[10:20, 10:20] = True
    small = draw_room_exploration_map(grid, (), (1.55, 1.55), 0.0, part, config)
    assert small.size == (20 * 6, 20 * 6)


def test_config_validation_and_round_trip() -> None:
    config = RoomExplorationConfig(max_cluster_size_m=1.5, map_cell_px=4)
    assert config_from_dict(RoomExplorationConfig, config_to_dict(config)) == config
    for bad in (
        {"max_cluster_size_m": 0.0},
        {"observe_distance_m": 1.0, "min_observe_distance_m": 1.0},
        {"fill_opacity": 1.5},
        {"min_cluster_cells": 0},
        {"map_cell_px": 2.5},
        {"label_height_fraction": 0.9},
    ):
        with pytest.raises(ConfigError):
            config_from_dict(RoomExplorationConfig, {**config_to_dict(config), **bad})
    with pytest.raises(FormatError):
        dataclasses.replace(square_target("E1", (4.0, 2.0), (3.0, 2.0)), cluster_id="F1")
