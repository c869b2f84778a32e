"""Room exploration (paper §3.3, DESIGN §6): the unexplored parts of a room, a target to observe
each from, and the pictures that show them to the VLM.

The option is built for the room the agent is in, when retrieval returned that room.

**Cells.** The room's unexplored cells are the cells of the agent's navigable island
(:meth:`~obsgraph.exploration.occupancy.OccupancyGrid.navigable_island`) that are not explored
and lie in the room's mask on the grid (:func:`room_mask_on_grid` turns a
:class:`~obsgraph.graph.rooms.RoomSegmentation` region into that mask).

**Clusters** (:func:`cluster_unexplored`). The size bound ``r = max_cluster_size_m`` is a
diameter: every cell centre of a cluster lies within ``r / 2`` of the cluster's centre, i.e. the
clusters are a covering of the cells by discs of diameter ``r``. Their number is minimised
greedily, over candidate disc centres at the cells and at the cell corners (a disc between
cells is what an even-sized patch needs). Two greedy set covers run and the one with fewer
discs is kept (ties: the first):

1. the classic greedy: take the disc covering the most uncovered cells, repeat until every
   cell is covered — within a factor ``H(n) <= ln n + 1`` of the fewest discs over the same
   candidates (Chvátal 1979), so the result is too;
2. the anchored greedy: take the uncovered cell with the smallest y (then x) and, among the
   discs containing it, the one covering the most uncovered cells — exact on a 1-D strip, and
   it packs compact patches better than (1), which leaves slivers around its first big discs.

Ties between discs go to the candidate with the smallest y, then x, so the result does not
depend on the order of the cells. A cell belongs to the first disc that covered it. A cluster's
centre is the mean of its cells when they all lie within ``r / 2`` of it (a disc with slack
would otherwise put the centre at its tie-broken edge), else its disc's centre: the bound holds
for it either way. The disc neighbourhoods come from one
:meth:`scipy.spatial.cKDTree.sparse_distance_matrix` and the gains are updated incrementally
(``O(pairs)`` per cover). Clusters with fewer than ``min_cluster_cells`` cells are dropped
(slivers along the explored area).

**Targets.** For each cluster, the candidate viewpoints are the island cells whose centres are at
``min_observe_distance_m .. observe_distance_m`` (horizontally) from the cluster centre and
have a clear line of sight to it (:func:`has_line_of_sight`: no occupied cell on the segment,
unknown cells do not block). The target is the candidate nearest to the agent along the island
(:func:`geodesic_distance_field`: Dijkstra on the 8-connected island, diagonals not cutting
corners); ties go to the candidate nearer the centre, then to row-major order. Its yaw faces the
cluster centre. Clusters without a candidate are dropped. The remaining clusters are named
``E1``, ``E2`` … by decreasing size; names are per step, not stable across steps.

**Pictures.** :func:`project_targets_onto_view` colours, on one of the room's views, every pixel
whose ray meets the floor (``z = floor_z_m`` of the grid) in a cell of a cluster, outlines the
clusters, labels them ``E1`` … and marks their target positions; with the view's depth, pixels
where something stands in front of the floor are left alone (occlusion). A cluster counts as
projected when at least ``min_projected_pixels`` pixels show it.
:func:`draw_room_exploration_map` draws the top-down map around the room: occupancy, the
explored region, the room outline, the clusters with their names and target dots, and the agent
as an arrow.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from PIL import Image, ImageDraw, ImageFont
from scipy import ndimage, sparse
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from obsgraph.core.checks import check_fraction, check_int, check_real
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.geometry import Intrinsics, Pose, project
from obsgraph.exploration.occupancy import CellState, OccupancyGrid
from obsgraph.graph.nodes import RoomSegmentation

__all__ = [
    "CLUSTER_COLOURS",
    "CellCluster",
    "ProjectedTargets",
    "RoomExplorationConfig",
    "RoomExplorationTarget",
    "cluster_unexplored",
    "draw_room_exploration_map",
    "geodesic_distance_field",
    "has_line_of_sight",
    "project_targets_onto_view",
    "room_exploration_targets",
    "room_mask_on_grid",
    "unexplored_room_cells",
]

#: Slack (in metres) of the disc bound, so that cell centres exactly on a rim count in.
_RIM_EPS_M = 1e-9

#: Distinct, saturated colours of the clusters E1, E2, … (cycled); none is the explored green.
CLUSTER_COLOURS: tuple[tuple[int, int, int], ...] = (
    (230, 25, 75),
    (0, 110, 230),
    (245, 130, 48),
    (145, 30, 180),
    (0, 190, 190),
    (240, 50, 230),
    (190, 160, 0),
    (128, 64, 0),
)

#: Map colours: unknown, free, occupied, explored free, outside the room (blended in), room outline.
_MAP_UNKNOWN = np.array([150, 150, 150], dtype=np.float64)
_MAP_FREE = np.array([238, 238, 238], dtype=np.float64)
_MAP_OCCUPIED = np.array([45, 45, 45], dtype=np.float64)
_MAP_EXPLORED = np.array([170, 220, 170], dtype=np.float64)
_MAP_OUTSIDE_ROOM = np.array([110, 110, 110], dtype=np.float64)
_MAP_ROOM_OUTLINE = np.array([20, 40, 160], dtype=np.float64)
_AGENT_COLOUR = (255, 200, 0)
#: Rim of the target dots and fill of the labels.
_RIM = (255, 255, 255)

_CLUSTER_ID = re.compile(r"^E[1-9]\d*$")


@dataclass(frozen=True, slots=True)
class RoomExplorationConfig:
    """Settings of room exploration (see the module docstring for the rules).

    Attributes:
        max_cluster_size_m: ``r``, the diameter of the covering discs: every cell centre of a
            cluster lies within ``r / 2`` of its centre.
        min_cluster_cells: clusters with fewer cells are dropped.
        observe_distance_m: largest horizontal distance from a target to its cluster centre.
        min_observe_distance_m: smallest such distance (the camera looks down and ahead: it
            does not see the floor under its feet).
        min_projected_pixels: pixels of a view that must show a cluster for it to count as
            projected onto that view.
        occlusion_tolerance_m: with a view's depth, a floor point is hidden when the measured
            depth is shorter than its depth by more than this.
        fill_opacity: opacity of a cluster's colour over the view, in ``[0, 1]``.
        label_height_fraction: height of the ``E1`` labels as a fraction of the view height
            (0.07: 25 px on a 360 px view).
        map_cell_px: pixels per grid cell on the top-down map.
        map_margin_m: the map shows the room's bounding box (with the agent and the targets)
            grown by this margin.
        map_label_size_px: font size of the cluster names on the map.
    """

    max_cluster_size_m: float = 2.0
    min_cluster_cells: int = 10
    observe_distance_m: float = 1.5
    min_observe_distance_m: float = 0.5
    min_projected_pixels: int = 30
    occlusion_tolerance_m: float = 0.15
    fill_opacity: float = 0.4
    label_height_fraction: float = 0.07
    map_cell_px: int = 6
    map_margin_m: float = 0.5
    map_label_size_px: int = 16

    def __post_init__(self) -> None:
        for name in ("max_cluster_size_m", "observe_distance_m"):
            check_real("RoomExplorationConfig", name, getattr(self, name), low=0, low_open=True)
        for name in ("min_observe_distance_m", "occlusion_tolerance_m", "map_margin_m"):
            check_real("RoomExplorationConfig", name, getattr(self, name), low=0)
        if self.min_observe_distance_m >= self.observe_distance_m:
            raise ConfigError(
                f"RoomExplorationConfig.min_observe_distance_m ({self.min_observe_distance_m}) must be below "
                f"observe_distance_m ({self.observe_distance_m})"
            )
        check_fraction("RoomExplorationConfig", "fill_opacity", self.fill_opacity)
        check_real(
            "RoomExplorationConfig", "label_height_fraction", self.label_height_fraction, low=0, high=0.5, low_open=True
        )
        for name in ("min_cluster_cells", "min_projected_pixels", "map_cell_px", "map_label_size_px"):
            check_int("RoomExplorationConfig", name, getattr(self, name), at_least=1)


def _is_number(value: object) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


@dataclass(frozen=True, slots=True, eq=False)
class CellCluster:
    """One disc of the covering computed by :func:`cluster_unexplored`.

    Attributes:
        centre_xy: world ``(x, y)`` of the cluster centre in metres: the mean of its cells when
            they all lie within the bound of it, else the centre of its disc.
        member_indices: ``(N,)`` int64 indices into the input cells of the cells assigned to
            this cluster, ascending. Read-only.
    """

    centre_xy: tuple[float, float]
    member_indices: NDArray[np.int64]

    def __post_init__(self) -> None:
        members = np.array(self.member_indices)
        if members.ndim != 1 or len(members) == 0 or not np.issubdtype(members.dtype, np.integer):
            raise FormatError(
                f"member_indices must be a non-empty 1-D integer array, got {members.dtype} {members.shape}"
            )
        members = members.astype(np.int64)
        members.setflags(write=False)
        object.__setattr__(self, "member_indices", members)
        object.__setattr__(self, "centre_xy", _as_xy_tuple(self.centre_xy, "centre_xy"))


@dataclass(frozen=True, slots=True, eq=False)
class RoomExplorationTarget:
    """An unexplored part of a room and where to observe it from (world frame, metres).

    Attributes:
        cluster_id: ``E1``, ``E2`` … (the option id shown to the VLM).
        cells_xy: ``(N, 2)`` float64 world ``(x, y)`` centres of the cluster's grid cells. Read-only.
        centre_xy: the cluster centre; every cell centre lies within ``r / 2`` of it.
        target_xy: the navigable position to walk to (a cell centre of the agent's island).
        target_yaw: heading to take at the target (radians, counter-clockwise from +x): facing
            ``centre_xy``.
        path_length_m: length of the navigable path from the agent to the target.
    """

    cluster_id: str
    cells_xy: NDArray[np.float64]
    centre_xy: tuple[float, float]
    target_xy: tuple[float, float]
    target_yaw: float
    path_length_m: float

    def __post_init__(self) -> None:
        if not isinstance(self.cluster_id, str) or not _CLUSTER_ID.match(self.cluster_id):
            raise FormatError(f"cluster_id must look like E1, got {self.cluster_id!r}")
        cells = _as_points_xy(self.cells_xy, "cells_xy")
        if len(cells) == 0:
            raise FormatError(f"{self.cluster_id}: cells_xy must not be empty")
        cells.setflags(write=False)
        object.__setattr__(self, "cells_xy", cells)
        object.__setattr__(self, "centre_xy", _as_xy_tuple(self.centre_xy, "centre_xy"))
        object.__setattr__(self, "target_xy", _as_xy_tuple(self.target_xy, "target_xy"))
        if not (_is_number(self.target_yaw) and _is_number(self.path_length_m) and self.path_length_m >= 0.0):
            raise FormatError(
                f"{self.cluster_id}: target_yaw must be finite and path_length_m non-negative, got "
                f"{self.target_yaw!r}, {self.path_length_m!r}"
            )

    def __str__(self) -> str:
        return self.cluster_id

    @property
    def n_cells(self) -> int:
        """Number of grid cells in the cluster."""
        return len(self.cells_xy)


@dataclass(frozen=True, slots=True, eq=False)
class ProjectedTargets:
    """A view with the room-exploration clusters drawn on it.

    Attributes:
        image: ``(H, W, 3)`` uint8 annotated copy of the view. Read-only.
        projected_ids: the cluster ids shown (at least ``min_projected_pixels`` pixels), in
            the order of the targets given.
        pixel_counts: pixels showing each projected cluster, aligned with ``projected_ids``.
    """

    image: NDArray[np.uint8]
    projected_ids: tuple[str, ...]
    pixel_counts: tuple[int, ...]

    def __post_init__(self) -> None:
        image = _as_rgb(self.image, "image").copy()
        image.setflags(write=False)
        object.__setattr__(self, "image", image)
        if len(self.projected_ids) != len(self.pixel_counts):
            raise FormatError("projected_ids and pixel_counts must have the same length")

    def has_projected(self, cluster_id: str) -> bool:
        """Whether the cluster ``cluster_id`` is shown on the view."""
        return cluster_id in self.projected_ids


# ------------------------------------------------------------------------------- clustering


def cluster_unexplored(
    cells_xy: ArrayLike, max_cluster_size_m: float, *, cell_size_m: float | None = None
) -> tuple[CellCluster, ...]:
    """Cover ``(N, 2)`` world cell centres by few discs of diameter ``max_cluster_size_m``.

    Greedy set cover (module docstring), a ``ln n + 1`` approximation of the fewest clusters.
    The candidate disc centres are the cells; with ``cell_size_m`` also the corners of the
    cells (so that a disc can sit between cells, as the optimum of an even-sized patch needs).
    Ties go to the candidate with the smallest y, then x. Each cell belongs to exactly one
    cluster, the first disc that covered it, and lies within ``max_cluster_size_m / 2`` of its
    centre (the mean of its cells when that keeps the bound, else the disc's centre).

    Returns:
        The clusters, most cells first (ties: cover order); empty for no cells.

    Raises:
        FormatError: ``cells_xy`` is not a finite ``(N, 2)`` array, or a size is not positive.

    >>> clusters = cluster_unexplored([[0.0, 0.0], [0.5, 0.0], [3.0, 0.0]], 2.0)
    >>> [c.member_indices.tolist() for c in clusters], clusters[0].centre_xy
    ([[0, 1], [2]], (0.25, 0.0))
    """
    points = _as_points_xy(cells_xy, "cells_xy")
    if not _is_number(max_cluster_size_m) or max_cluster_size_m <= 0.0:
        raise FormatError(f"max_cluster_size_m must be a positive number, got {max_cluster_size_m!r}")
    if cell_size_m is not None and (not _is_number(cell_size_m) or cell_size_m <= 0.0):
        raise FormatError(f"cell_size_m must be a positive number or None, got {cell_size_m!r}")
    n = len(points)
    if n == 0:
        return ()
    candidates = _candidate_centres(points, cell_size_m)
    pairs = cKDTree(candidates).sparse_distance_matrix(
        cKDTree(points), max_cluster_size_m / 2.0 + _RIM_EPS_M, output_type="ndarray"
    )
    # The (candidate, cell) pairs are distinct: sorted by candidate, then cell (one int64 key),
    # they are the canonical CSR matrix that building it from coordinates would give.
    keys = np.sort(pairs["i"] * n + pairs["j"])
    indptr = np.zeros(len(candidates) + 1, dtype=np.int64)
    np.cumsum(np.bincount(pairs["i"], minlength=len(candidates)), out=indptr[1:])
    cover = sparse.csr_matrix((np.ones(len(pairs), dtype=np.int32), keys % n, indptr), shape=(len(candidates), n))
    cover_by_cell = cover.tocsc()
    classic = _greedy_cover(cover, cover_by_cell, anchors=None)
    anchored = _greedy_cover(cover, cover_by_cell, anchors=np.lexsort((points[:, 0], points[:, 1])))
    centres, assigned = anchored if len(anchored[0]) < len(classic[0]) else classic
    order = np.argsort(assigned, kind="stable")
    groups = np.split(order, np.cumsum(np.bincount(assigned, minlength=len(centres)))[:-1])
    clusters = [
        CellCluster(
            centre_xy=_cluster_centre(points[group], candidates[c], max_cluster_size_m / 2.0), member_indices=group
        )
        for c, group in zip(centres, groups)
    ]
    clusters.sort(key=lambda cluster: -len(cluster.member_indices))
    return tuple(clusters)


def _greedy_cover(
    cover: sparse.csr_matrix, cover_by_cell: sparse.csc_matrix, anchors: NDArray[np.int64] | None
) -> tuple[list[int], NDArray[np.int64]]:
    """Greedy set cover of the cells (columns) by the candidate discs (rows of ``cover``).

    Without ``anchors``: each step takes the disc covering the most uncovered cells. With
    ``anchors`` (an order of the cells): each step takes the first uncovered cell in that order
    and, among the discs containing it, the one covering the most uncovered cells. Ties go to
    the lowest candidate index. Returns the chosen candidates in order and, per cell, the
    position in that list of the disc that covered it first.
    """
    n_candidates, n = cover.shape
    gain = np.diff(cover.indptr).astype(np.int64)
    assigned = np.full(n, -1, dtype=np.int64)
    centres: list[int] = []
    remaining, position = n, 0
    while remaining:
        if anchors is None:
            centre = int(np.argmax(gain))
        else:
            while assigned[anchors[position]] >= 0:
                position += 1
            cell = anchors[position]
            containing = cover_by_cell.indices[cover_by_cell.indptr[cell] : cover_by_cell.indptr[cell + 1]]
            centre = int(containing[np.argmax(gain[containing])])
        members = cover.indices[cover.indptr[centre] : cover.indptr[centre + 1]]
        newly = members[assigned[members] < 0]
        assigned[newly] = len(centres)
        centres.append(centre)
        remaining -= len(newly)
        gain -= np.bincount(cover_by_cell[:, newly].indices, minlength=n_candidates)
    return centres, assigned


def _cluster_centre(
    members: NDArray[np.float64], disc_centre: NDArray[np.float64], radius_m: float
) -> tuple[float, float]:
    """The mean of the members when they all lie within ``radius_m`` of it, else the disc centre."""
    mean = members.mean(axis=0)
    centre = mean if np.all(np.hypot(*(members - mean).T) <= radius_m + _RIM_EPS_M) else disc_centre
    return float(centre[0]), float(centre[1])


def _candidate_centres(points: NDArray[np.float64], cell_size_m: float | None) -> NDArray[np.float64]:
    """The disc centres the cover may use, sorted by y then x: the cells (and their corners, given a cell size)."""
    if cell_size_m is None:
        candidates = np.unique(points, axis=0)
    else:
        half = cell_size_m / 2.0
        base = points.min(axis=0)
        lattice = np.rint((points - base) / half).astype(np.int64)
        corners = [lattice + [dx, dy] for dx in (-1, 1) for dy in (-1, 1)]
        candidates = base + np.unique(np.concatenate([lattice, *corners]), axis=0) * half
    return candidates[np.lexsort((candidates[:, 0], candidates[:, 1]))]


# --------------------------------------------------------------------------- grid geometry


def room_mask_on_grid(grid: OccupancyGrid, segmentation: RoomSegmentation, label: int) -> NDArray[np.bool_]:
    """``(H, W)`` bool mask of the occupancy-grid cells whose centres lie in region ``label``.

    The segmentation may use another cell size or origin than the grid: each grid cell centre
    is looked up in it (:meth:`~obsgraph.graph.rooms.RoomSegmentation.label_at`).

    Raises:
        NodeNotFound: ``label`` is not a region of ``segmentation``.
    """
    segmentation.get_region(label)
    rows, cols = np.indices(grid.shape)
    centres = grid.cell_to_world(np.stack([rows, cols], axis=-1))
    return segmentation.label_at(centres) == label


def unexplored_room_cells(grid: OccupancyGrid, room_mask: ArrayLike, agent_xy: ArrayLike) -> NDArray[np.int64]:
    """``(N, 2)`` int64 ``(row, col)`` of the room's unexplored cells of the agent's island, row-major.

    Raises:
        FormatError: ``room_mask`` is not a bool array of the grid's shape, or ``agent_xy`` is malformed.
    """
    mask = _as_grid_mask(grid, room_mask, "room_mask")
    island = grid.navigable_island(_as_xy(agent_xy, "agent_xy"))
    return np.argwhere(island & ~grid.explored & mask).astype(np.int64)


def geodesic_distance_field(grid: OccupancyGrid, agent_xy: ArrayLike) -> NDArray[np.float64]:
    """``(H, W)`` path length in metres from ``agent_xy`` to every cell of its navigable island.

    Dijkstra over the island's cell centres, 8-connected (a diagonal step needs both cells beside
    it in the island: no corner cutting), from the island cell nearest the agent, plus the
    straight distance from the agent to that cell's centre. Cells off the island are ``inf``
    (everything when the agent has no island).

    Raises:
        FormatError: ``agent_xy`` is not a finite ``(2,)`` position.
    """
    agent = _as_xy(agent_xy, "agent_xy")
    island = grid.navigable_island(agent)
    field = np.full(grid.shape, np.inf)
    cells = np.argwhere(island)
    if len(cells) == 0:
        return field
    index = np.full(grid.shape, -1, dtype=np.int64)
    index[cells[:, 0], cells[:, 1]] = np.arange(len(cells))
    graph = _island_graph(island, index, grid.config.cell_size_m)
    offsets = grid.cell_to_world(cells) - agent
    gaps = np.hypot(offsets[:, 0], offsets[:, 1])
    source = int(np.argmin(gaps))
    distances = dijkstra(graph, directed=False, indices=source)  # type: ignore[call-overload]  # stubs lack indices: int
    field[cells[:, 0], cells[:, 1]] = distances + gaps[source]
    return field


def _island_graph(island: NDArray[np.bool_], index: NDArray[np.int64], cell_m: float) -> sparse.csr_matrix:
    """Undirected 8-connected graph over the island cells (node = ``index`` of the cell), edge lengths in metres."""
    square = island[:-1, :-1] & island[1:, 1:] & island[1:, :-1] & island[:-1, 1:]
    links = (
        (island[:, :-1] & island[:, 1:], index[:, :-1], index[:, 1:], cell_m),
        (island[:-1, :] & island[1:, :], index[:-1, :], index[1:, :], cell_m),
        (square, index[:-1, :-1], index[1:, 1:], cell_m * math.sqrt(2.0)),
        (square, index[:-1, 1:], index[1:, :-1], cell_m * math.sqrt(2.0)),
    )
    src = np.concatenate([a[m] for m, a, _, _ in links])
    dst = np.concatenate([b[m] for m, _, b, _ in links])
    length = np.concatenate([np.full(int(m.sum()), d) for m, _, _, d in links])
    n = int(index.max()) + 1
    return sparse.csr_matrix((length, (src, dst)), shape=(n, n))


def has_line_of_sight(
    grid: OccupancyGrid, from_xy: ArrayLike, to_xy: ArrayLike, *, ignore_within_m: float = 0.0
) -> NDArray[np.bool_]:
    """Whether the straight segment from each ``(K, 2)`` start to ``to_xy`` crosses no occupied cell.

    The segment is sampled every half cell from the start, plus its end; a sample blocks when
    its cell is :attr:`~obsgraph.exploration.occupancy.CellState.OCCUPIED`. Unknown cells and
    samples outside the grid do not block; samples closer than ``ignore_within_m`` to ``to_xy``
    are skipped (the footprint of the thing looked at, e.g. the furniture under a region).

    Returns:
        ``(K,)`` bool.

    Raises:
        FormatError: malformed positions or a negative ``ignore_within_m``.
    """
    starts = _as_points_xy(from_xy, "from_xy")
    end = _as_xy(to_xy, "to_xy")
    if not _is_number(ignore_within_m) or ignore_within_m < 0.0:
        raise FormatError(f"ignore_within_m must be a non-negative number, got {ignore_within_m!r}")
    if len(starts) == 0:
        return np.zeros(0, dtype=bool)
    offsets = end - starts
    lengths = np.hypot(offsets[:, 0], offsets[:, 1])
    step = grid.config.cell_size_m / 2.0
    # Distances along each segment: 0, step, 2 step, … clamped to its length (so its end is sampled).
    along = np.minimum(np.arange(int(np.ceil(lengths.max() / step)) + 1)[None, :] * step, lengths[:, None])
    fraction = np.divide(along, lengths[:, None], out=np.zeros_like(along), where=lengths[:, None] > 0.0)
    samples = starts[:, None, :] + fraction[..., None] * offsets[:, None, :]
    considered = lengths[:, None] - along >= ignore_within_m
    cells = grid.world_to_cell(samples)
    rows, cols = cells[..., 0], cells[..., 1]
    inside = (rows >= 0) & (rows < grid.shape[0]) & (cols >= 0) & (cols < grid.shape[1])  # faster than all(axis=-1)
    occupied = np.zeros(inside.shape, dtype=bool)
    occupied[inside] = grid.state[rows[inside], cols[inside]] == CellState.OCCUPIED
    return ~np.any(occupied & considered, axis=1)


# ---------------------------------------------------------------------------------- targets


def room_exploration_targets(
    grid: OccupancyGrid,
    room_mask: ArrayLike,
    agent_xy: ArrayLike,
    config: RoomExplorationConfig | None = None,
) -> tuple[RoomExplorationTarget, ...]:
    """The unexplored clusters of a room and a target to observe each from (module docstring).

    Args:
        grid: the occupancy grid.
        room_mask: ``(H, W)`` bool cells of the room on ``grid`` (e.g. :func:`room_mask_on_grid`).
        agent_xy: the agent's ``(x, y)`` in metres.
        config: settings (defaults when None).

    Returns:
        ``E1``, ``E2`` … by decreasing cluster size; empty when the room has no unexplored cells on the
        agent's island, or none of its clusters can be observed.

    Raises:
        FormatError: ``room_mask`` is not a bool array of the grid's shape, or ``agent_xy`` is malformed.
    """
    config = RoomExplorationConfig() if config is None else config
    agent = _as_xy(agent_xy, "agent_xy")
    cells_rc = unexplored_room_cells(grid, room_mask, agent)
    if len(cells_rc) == 0:
        return ()
    cells_xy = grid.cell_to_world(cells_rc)
    clusters = [
        c
        for c in cluster_unexplored(cells_xy, config.max_cluster_size_m, cell_size_m=grid.config.cell_size_m)
        if len(c.member_indices) >= config.min_cluster_cells
    ]
    geodesic = geodesic_distance_field(grid, agent)
    candidates_rc = np.argwhere(np.isfinite(geodesic))
    candidates_xy = grid.cell_to_world(candidates_rc)
    candidates_path_m = geodesic[candidates_rc[:, 0], candidates_rc[:, 1]]
    tree = cKDTree(candidates_xy)
    targets: list[RoomExplorationTarget] = []
    for cluster in clusters:
        centre = np.array(cluster.centre_xy)
        near = np.array(sorted(tree.query_ball_point(centre, config.observe_distance_m + _RIM_EPS_M)), dtype=np.int64)
        gaps = np.hypot(*(candidates_xy[near] - centre).T) if len(near) else np.zeros(0)
        keep = gaps >= config.min_observe_distance_m - _RIM_EPS_M
        keep[keep] = has_line_of_sight(grid, candidates_xy[near[keep]], centre)
        near, gaps = near[keep], gaps[keep]
        if len(near) == 0:
            continue
        best = near[np.lexsort((near, gaps, candidates_path_m[near]))[0]]
        target = candidates_xy[best]
        targets.append(
            RoomExplorationTarget(
                cluster_id=f"E{len(targets) + 1}",
                cells_xy=cells_xy[cluster.member_indices],
                centre_xy=cluster.centre_xy,
                target_xy=(float(target[0]), float(target[1])),
                target_yaw=math.atan2(centre[1] - target[1], centre[0] - target[0]),
                path_length_m=float(candidates_path_m[best]),
            )
        )
    return tuple(targets)


# -------------------------------------------------------------------------------- rendering


def project_targets_onto_view(
    grid: OccupancyGrid,
    targets: Sequence[RoomExplorationTarget],
    view_rgb: NDArray[np.uint8],
    world_T_cam: Pose,
    intrinsics: Intrinsics,
    *,
    depth: NDArray[np.floating] | None = None,
    config: RoomExplorationConfig | None = None,
) -> ProjectedTargets:
    """Draw the clusters (floor cells) and their target positions onto one view of the room.

    Every pixel whose ray meets the floor plane (``grid.config.floor_z_m``) in a cell of a
    cluster takes the cluster's colour at ``fill_opacity``; each cluster gets an outline, its
    ``E<k>`` label at the centroid of its pixels and a dot at its target position (when that
    point is in the image). With ``depth``, pixels whose measured depth is shorter than the
    floor point's by more than ``occlusion_tolerance_m``, or invalid, do not show the floor.

    Args:
        grid: the grid the targets were computed on (cell size, origin, floor height).
        targets: the clusters, e.g. from :func:`room_exploration_targets`; colours follow their order.
        view_rgb: ``(H, W, 3)`` uint8 image of the view.
        world_T_cam: the view's camera-to-world pose.
        intrinsics: the view's camera (size ``W × H``).
        depth: optional ``(H, W)`` z-depth of the view in metres (0 or NaN invalid).
        config: drawing settings (defaults when None).

    Returns:
        The annotated copy and which clusters it shows.

    Raises:
        FormatError: the image or depth does not match ``intrinsics``.
    """
    config = RoomExplorationConfig() if config is None else config
    rgb = _as_rgb(view_rgb, "view_rgb")
    height, width = intrinsics.height, intrinsics.width
    if rgb.shape[:2] != (height, width):
        raise FormatError(f"view_rgb is {rgb.shape[1]}x{rgb.shape[0]} but the intrinsics are {width}x{height}")
    pixel_labels, floor_depth = _floor_cluster_pixels(grid, targets, world_T_cam, intrinsics)
    if depth is not None:
        measured = np.asarray(depth, dtype=np.float64)
        if measured.shape != (height, width):
            raise FormatError(f"depth must be ({height}, {width}), got {measured.shape}")
        valid = np.isfinite(measured) & (measured > 0.0)
        with np.errstate(invalid="ignore"):
            seen = valid & (measured >= floor_depth - config.occlusion_tolerance_m)
        pixel_labels[~seen] = 0
    counts = np.bincount(pixel_labels.ravel(), minlength=len(targets) + 1)
    shown = [k for k in range(len(targets)) if counts[k + 1] >= config.min_projected_pixels]
    keep = np.zeros(len(targets) + 1, dtype=bool)
    keep[[k + 1 for k in shown]] = True
    pixel_labels[~keep[pixel_labels]] = 0

    palette = np.array([(0, 0, 0), *(_colour(k) for k in range(len(targets)))], dtype=np.float64)
    # Only the filled pixels change: they are blended (and rounded) on their own, the rest of the
    # image is copied as it is.
    filled_rows, filled_cols = np.nonzero(pixel_labels)
    filled_labels = pixel_labels[filled_rows, filled_cols]
    pixels = rgb.copy()
    blend = (1.0 - config.fill_opacity) * rgb[filled_rows, filled_cols].astype(np.float64)
    blend += config.fill_opacity * palette[filled_labels]
    pixels[filled_rows, filled_cols] = np.clip(np.rint(blend), 0, 255).astype(np.uint8)
    if len(filled_labels):
        # The 5x5 filters on the filled pixels' bounding box grown by their 2-pixel reach (clipped
        # to the image, where "nearest" pads both alike) give what they give on the whole image there.
        top, left = max(int(filled_rows.min()) - 2, 0), max(int(filled_cols.min()) - 2, 0)
        box = pixel_labels[top : int(filled_rows.max()) + 3, left : int(filled_cols.max()) + 3]
        edge = ndimage.maximum_filter(box, size=5, mode="nearest") != ndimage.minimum_filter(
            box, size=5, mode="nearest"
        )
        on_edge = edge[filled_rows - top, filled_cols - left]
        pixels[filled_rows[on_edge], filled_cols[on_edge]] = palette[filled_labels[on_edge]].astype(np.uint8)
    annotated = Image.fromarray(pixels)
    draw = ImageDraw.Draw(annotated)
    label_px = max(12, round(config.label_height_fraction * height))
    font = ImageFont.load_default(size=label_px)
    dot_px = max(3, round(0.015 * height))
    # Label positions: per cluster, the sums of its pixels' columns and rows (added in raster order).
    mean_col = np.bincount(filled_labels, weights=filled_cols, minlength=len(targets) + 1)
    mean_row = np.bincount(filled_labels, weights=filled_rows, minlength=len(targets) + 1)
    cam_T_world = world_T_cam.inverse()
    floor_z = grid.config.floor_z_m
    for k in shown:
        target = targets[k]
        colour = _colour(k)
        point_cam = cam_T_world.transform([target.target_xy[0], target.target_xy[1], floor_z])
        (u, v), in_front = project(point_cam, intrinsics)
        if (
            bool(in_front)
            and 0.0 <= u < width
            and 0.0 <= v < height
            and _is_visible(depth, int(v), int(u), float(point_cam[2]), config.occlusion_tolerance_m)
        ):
            draw.ellipse((u - dot_px, v - dot_px, u + dot_px, v + dot_px), fill=colour, outline=_RIM, width=2)
        x = min(max(mean_col[k + 1] / counts[k + 1] + 0.5, label_px), width - label_px)
        y = min(max(mean_row[k + 1] / counts[k + 1] + 0.5, label_px / 2), height - label_px / 2)
        draw.text(
            (x, y),
            target.cluster_id,
            fill=(255, 255, 255),
            font=font,
            anchor="mm",
            stroke_width=max(2, label_px // 8),
            stroke_fill=colour,
        )
    return ProjectedTargets(
        image=np.asarray(annotated),
        projected_ids=tuple(targets[k].cluster_id for k in shown),
        pixel_counts=tuple(int(counts[k + 1]) for k in shown),
    )


def _floor_cluster_pixels(
    grid: OccupancyGrid, targets: Sequence[RoomExplorationTarget], world_T_cam: Pose, intrinsics: Intrinsics
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Per pixel: ``k + 1`` when its ray meets the floor in a cell of cluster ``k`` (else 0), and
    the z-depth of that floor point (NaN where the ray does not go down to the floor)."""
    target_cells = [grid.world_to_cell(target.cells_xy) for target in targets]
    target_cells = [cells[np.all((cells >= 0) & (cells < grid.shape), axis=-1)] for cells in target_cells]
    u = (np.arange(intrinsics.width) + 0.5 - intrinsics.cx) / intrinsics.fx
    v = (np.arange(intrinsics.height) + 0.5 - intrinsics.cy) / intrinsics.fy
    rotation = world_T_cam.rotation
    # Camera rays (u, v, 1) in the world; the ray parameter at a point is its camera z-depth.
    ray_x = rotation[0, 0] * u[None, :] + rotation[0, 1] * v[:, None] + rotation[0, 2]
    ray_y = rotation[1, 0] * u[None, :] + rotation[1, 1] * v[:, None] + rotation[1, 2]
    ray_z = rotation[2, 0] * u[None, :] + rotation[2, 1] * v[:, None] + rotation[2, 2]
    camera = world_T_cam.translation
    with np.errstate(divide="ignore", invalid="ignore"):
        floor_depth = (grid.config.floor_z_m - camera[2]) / ray_z
    hits = (ray_z < -1e-12) & (floor_depth > 0.0)
    floor_depth = np.where(hits, floor_depth, np.nan)
    labels = np.zeros(floor_depth.shape, dtype=np.int64)
    present = [cells for cells in target_cells if len(cells)]
    if not present:
        return labels, floor_depth
    # The cluster lookup covers only the clusters' bounding window of the grid, and floor points
    # are computed for the pixels that reach the floor only (flat indices): a pixel whose floor
    # cell is outside the window is 0, as it would be on a whole-grid lookup.
    low = np.min([cells.min(axis=0) for cells in present], axis=0)
    high = np.max([cells.max(axis=0) for cells in present], axis=0) + 1
    window = np.zeros(high - low, dtype=np.int64)
    for k, cells in enumerate(target_cells):  # a later cluster wins a shared cell
        window[cells[:, 0] - low[0], cells[:, 1] - low[1]] = k + 1
    hit = np.flatnonzero(hits)
    depth = floor_depth.ravel()[hit]
    xy = np.stack([camera[0] + depth * ray_x.ravel()[hit], camera[1] + depth * ray_y.ravel()[hit]], axis=-1)
    rows, cols = (grid.world_to_cell(xy) - low).T
    inside = (rows >= 0) & (rows < window.shape[0]) & (cols >= 0) & (cols < window.shape[1])
    labels.ravel()[hit[inside]] = window[rows[inside], cols[inside]]
    return labels, floor_depth


def _is_visible(
    depth: NDArray[np.floating] | None, row: int, col: int, point_depth_m: float, tolerance_m: float
) -> bool:
    """Whether the pixel's measured depth (if any) lets a point at ``point_depth_m`` be seen."""
    if depth is None:
        return True
    measured = float(np.asarray(depth)[row, col])
    return math.isfinite(measured) and measured > 0.0 and measured >= point_depth_m - tolerance_m


def draw_room_exploration_map(
    grid: OccupancyGrid,
    targets: Sequence[RoomExplorationTarget],
    agent_xy: ArrayLike,
    agent_yaw: float,
    room_mask: ArrayLike,
    config: RoomExplorationConfig | None = None,
) -> Image.Image:
    """A top-down map of the room for the VLM (north = +y up, east = +x right).

    Cells are ``map_cell_px`` pixels: unknown grey, free light, occupied dark, explored free
    green; cells outside the room are dimmed and the room is outlined in blue. Clusters are
    filled with their colour (:data:`CLUSTER_COLOURS`, in the order of ``targets``) and named
    next to their centre; targets are dots with a white rim; the agent is a yellow arrow along
    ``agent_yaw``. The map covers the bounding box of the room, the agent and the targets,
    grown by ``map_margin_m`` and clipped to the grid.

    Args:
        grid: the occupancy grid.
        targets: the room's clusters and targets.
        agent_xy: the agent's ``(x, y)`` in metres.
        agent_yaw: the agent's heading in radians (counter-clockwise from +x).
        room_mask: ``(H, W)`` bool cells of the room on ``grid``.
        config: drawing settings (defaults when None).

    Returns:
        An RGB :class:`PIL.Image.Image`.

    Raises:
        FormatError: malformed mask, position or yaw.
    """
    config = RoomExplorationConfig() if config is None else config
    mask = _as_grid_mask(grid, room_mask, "room_mask")
    agent = _as_xy(agent_xy, "agent_xy")
    if not _is_number(agent_yaw):
        raise FormatError(f"agent_yaw must be a finite number of radians, got {agent_yaw!r}")
    rows, cols = _map_window(grid, targets, agent, mask, config.map_margin_m)
    state = grid.state[rows, cols]
    base = np.empty(state.shape + (3,), dtype=np.float64)
    base[state == CellState.UNKNOWN] = _MAP_UNKNOWN
    base[state == CellState.FREE] = _MAP_FREE
    base[state == CellState.OCCUPIED] = _MAP_OCCUPIED
    base[(state == CellState.FREE) & grid.explored[rows, cols]] = _MAP_EXPLORED
    room = mask[rows, cols]
    base[~room] = 0.55 * base[~room] + 0.45 * _MAP_OUTSIDE_ROOM
    for k, target in enumerate(targets):
        cells = grid.world_to_cell(target.cells_xy) - [rows.start, cols.start]
        inside = np.all((cells >= 0) & (cells < state.shape), axis=-1)
        rows_in, cols_in = cells[inside, 0], cells[inside, 1]
        base[rows_in, cols_in] = 0.3 * base[rows_in, cols_in] + 0.7 * np.array(_colour(k))
    outline = room & ~ndimage.binary_erosion(room, border_value=0)
    base[outline] = _MAP_ROOM_OUTLINE
    cell_px = config.map_cell_px
    pixels = np.repeat(np.repeat(np.clip(np.rint(base), 0, 255).astype(np.uint8), cell_px, axis=0), cell_px, axis=1)
    image = Image.fromarray(np.ascontiguousarray(pixels[::-1]))
    draw = ImageDraw.Draw(image)
    s = grid.config.cell_size_m
    x0 = grid.origin_xy[0] + cols.start * s
    y_top = grid.origin_xy[1] + rows.stop * s

    def to_px(x: float, y: float) -> tuple[float, float]:
        return (x - x0) / s * cell_px, (y_top - y) / s * cell_px

    font = ImageFont.load_default(size=config.map_label_size_px)
    dot_px = max(3, round(1.2 * cell_px))
    for k, target in enumerate(targets):
        tx, ty = to_px(*target.target_xy)
        draw.ellipse((tx - dot_px, ty - dot_px, tx + dot_px, ty + dot_px), fill=_colour(k), outline=_RIM, width=2)
        cx, cy = to_px(*target.centre_xy)
        draw.text(
            (cx, cy),
            target.cluster_id,
            fill=(255, 255, 255),
            font=font,
            anchor="mm",
            stroke_width=2,
            stroke_fill=_colour(k),
        )
    ax, ay = to_px(float(agent[0]), float(agent[1]))
    length = max(12.0, 5.0 * cell_px)
    forward = np.array([math.cos(agent_yaw), -math.sin(agent_yaw)])  # image rows grow downwards
    side = np.array([-forward[1], forward[0]])
    tip = np.array([ax, ay]) + 0.6 * length * forward
    back = np.array([ax, ay]) - 0.4 * length * forward
    corners = [tuple(tip), tuple(back + 0.35 * length * side), tuple(back - 0.35 * length * side)]
    draw.polygon(corners, fill=_AGENT_COLOUR, outline=(0, 0, 0), width=2)
    return image


def _map_window(
    grid: OccupancyGrid,
    targets: Sequence[RoomExplorationTarget],
    agent: NDArray[np.float64],
    room: NDArray[np.bool_],
    margin_m: float,
) -> tuple[slice, slice]:
    """Rows and columns of the map: the room, agent and targets' cells, grown by the margin."""
    points = [grid.world_to_cell(agent)[None, :], np.argwhere(room)]
    for target in targets:
        points.append(grid.world_to_cell(np.array([target.target_xy, target.centre_xy])))
    cells = np.clip(np.concatenate(points), 0, np.array(grid.shape) - 1)
    margin = int(math.ceil(margin_m / grid.config.cell_size_m - 1e-9))
    low = np.maximum(cells.min(axis=0) - margin, 0)
    high = np.minimum(cells.max(axis=0) + margin + 1, grid.shape)
    return slice(int(low[0]), int(high[0])), slice(int(low[1]), int(high[1]))


def _colour(k: int) -> tuple[int, int, int]:
    return CLUSTER_COLOURS[k % len(CLUSTER_COLOURS)]


# --------------------------------------------------------------------------------- checking


def _as_xy(xy: ArrayLike, name: str) -> NDArray[np.float64]:
    try:
        point = np.asarray(xy, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise FormatError(f"{name} must be a position (x, y), got {xy!r}") from exc
    if point.shape != (2,) or not np.all(np.isfinite(point)):
        raise FormatError(f"{name} must be one finite position (x, y), got {xy!r}")
    return point


def _as_xy_tuple(xy: ArrayLike, name: str) -> tuple[float, float]:
    point = _as_xy(xy, name)
    return float(point[0]), float(point[1])


def _as_points_xy(points: ArrayLike, name: str) -> NDArray[np.float64]:
    try:
        array = np.array(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise FormatError(f"{name} must be an (N, 2) array of positions, got {points!r}") from exc
    if array.ndim == 1 and array.size == 0:
        array = array.reshape(0, 2)
    if array.ndim != 2 or array.shape[1] != 2 or not np.all(np.isfinite(array)):
        raise FormatError(f"{name} must be a finite (N, 2) array of positions, got shape {array.shape}")
    return array


def _as_grid_mask(grid: OccupancyGrid, mask: ArrayLike, name: str) -> NDArray[np.bool_]:
    array = np.asarray(mask)
    if array.shape != grid.shape or array.dtype != np.bool_:
        raise FormatError(
            f"{name} must be a bool array of the grid's shape {grid.shape}, got {array.dtype} {array.shape}"
        )
    return array


def _as_rgb(image: NDArray[np.uint8], name: str) -> NDArray[np.uint8]:
    array = np.asarray(image)
    if array.ndim != 3 or array.shape[2] != 3 or array.dtype != np.uint8:
        raise FormatError(f"{name} must be a uint8 (H, W, 3) image, got {array.dtype} {array.shape}")
    return array
