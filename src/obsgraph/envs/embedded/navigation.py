"""The navigable grid of the embedded world: where the agent's centre may be, and how it walks.

A :class:`NavGrid` is a 2-D raster over the house floor. Obstacle footprints (walls, furniture,
closed doors) are rasterised into an occupied mask and inflated by the agent radius, so a cell is
*free* when a disc of that radius centred on the cell centre touches no obstacle. On the free
cells the grid answers navigation queries: membership (:meth:`NavGrid.is_navigable`), snapping
of slightly-off targets (:meth:`NavGrid.snap`), shortest paths (:meth:`NavGrid.shortest_path`),
geodesic distances (:meth:`NavGrid.geodesic_distance`, :meth:`NavGrid.distance_field`) and
kinematic moves of bounded length along the shortest path (:meth:`NavGrid.advance`).

Coordinates:
    * world positions are ``(x, y)`` in metres in the z-up world frame;
    * grid indices are ``(row, col)``: the row runs along world y, the column along world x.
      Cell ``(0, 0)`` has its lower-left corner at :attr:`NavGrid.origin_xy`; cell ``(r, c)``
      covers ``x ∈ [x0 + c·s, x0 + (c+1)·s)``, ``y ∈ [y0 + r·s, y0 + (r+1)·s)`` with ``s`` the
      cell size, and its centre is at ``(x0 + (c+½)·s, y0 + (r+½)·s)``. A point belongs to the
      cell that contains it (``floor``). Rows grow with y: to display the grid as a top-down
      image with y up, flip it vertically.

Moves are 8-connected (cost ``s`` straight, ``s·√2`` diagonal; 4-connected when
``allow_diagonal`` is off) without corner cutting: a diagonal step needs both cells beside it to
be free. Two free cells are therefore connected by moves exactly when they are 4-connected, which
is how :attr:`NavGrid.components` is labelled.

Distances: :meth:`NavGrid.distance_field` returns move-graph (staircase) distances between cell
centres, cheap for many starts at once; :meth:`NavGrid.shortest_path`,
:meth:`NavGrid.geodesic_distance` and :meth:`NavGrid.advance` use the smoothed any-angle path,
whose length is the geodesic distance reported.

Errors: non-finite or malformed coordinates raise :class:`~obsgraph.core.errors.FormatError`;
targets farther than ``snap_radius_m`` from the navigable space raise
:class:`~obsgraph.core.errors.TargetNotNavigable`; targets in another connected component than
the start raise :class:`~obsgraph.core.errors.TargetUnreachable`
(:meth:`NavGrid.geodesic_distance` returns ``inf`` instead).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from obsgraph.core.checks import check_int, check_real
from obsgraph.core.errors import ConfigError, FormatError, NavigationError, TargetNotNavigable, TargetUnreachable

__all__ = ["NavGridConfig", "NavGrid", "NavPath", "MoveResult"]

#: Tolerance (in cells) when deciding which cells a footprint edge lying on a cell border covers.
_RASTER_EPS_CELLS = 1e-6

#: How many path vertices the line-of-sight smoothing tests against one anchor per batch.
_SMOOTHING_BATCH = 64

#: Path tightening: candidate positions per refinement round, most passes, and the stopping move.
_TIGHTEN_CANDIDATES = 8
_TIGHTEN_PASSES = 8
_TIGHTEN_TOLERANCE_CELLS = 0.05

#: Move offsets ``(d_row, d_col)`` of the forward half of the neighbourhood (the graph is symmetric).
_STRAIGHT_OFFSETS = ((0, 1), (1, 0))
_DIAGONAL_OFFSETS = ((1, 1), (1, -1))


@dataclass(frozen=True, slots=True)
class NavGridConfig:
    """Settings of a :class:`NavGrid`.

    Attributes:
        cell_size_m: edge length of a square grid cell in metres. 0.05 m resolves 0.7–0.9 m
            doorways to within a few centimetres while keeping a 20 m × 15 m house at
            400 × 300 = 120k cells (one Dijkstra run well under a second).
        agent_radius_m: radius of the agent's footprint disc in metres; obstacles are inflated
            by it, so a doorway narrower than ``2 · agent_radius_m`` is not passable.
        step_length_m: the longest move of one action in metres (used by the environment as
            the default ``max_distance_m`` of :meth:`NavGrid.advance`).
        snap_radius_m: targets within this distance (metres) of a navigable cell centre are
            moved to the nearest one by :meth:`NavGrid.snap`; farther ones raise
            :class:`~obsgraph.core.errors.TargetNotNavigable`.
        allow_diagonal: 8-connected moves (diagonal cost ``cell_size_m · √2``) when True,
            4-connected when False. Diagonals never cut a blocked corner.
        distance_cache_size: how many single-source shortest-path trees (one per goal cell) are
            kept in an LRU cache, so repeated moves towards one goal run Dijkstra once.
    """

    cell_size_m: float = 0.05
    agent_radius_m: float = 0.18
    step_length_m: float = 1.0
    snap_radius_m: float = 0.5
    allow_diagonal: bool = True
    distance_cache_size: int = 8

    def __post_init__(self) -> None:
        for name in ("cell_size_m", "step_length_m"):
            check_real("NavGridConfig", name, getattr(self, name), low=0, low_open=True)
        for name in ("agent_radius_m", "snap_radius_m"):
            check_real("NavGridConfig", name, getattr(self, name), low=0)
        check_int("NavGridConfig", "distance_cache_size", self.distance_cache_size, at_least=1)


@dataclass(frozen=True, slots=True, eq=False)
class NavPath:
    """A navigable polyline in the world x–y plane.

    Attributes:
        points: ``(N, 2)`` float64 world ``(x, y)`` vertices in metres, ``N >= 1``, from the
            (snapped) start to the (snapped) goal; consecutive vertices are distinct and every
            segment lies in free cells. Read-only.
        length_m: the polyline's length in metres.
    """

    points: NDArray[np.float64]
    length_m: float

    def __post_init__(self) -> None:
        points = np.array(self.points, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 2 or len(points) == 0:
            raise FormatError(f"path points must be a non-empty (N, 2) array, got shape {points.shape}")
        points.setflags(write=False)
        object.__setattr__(self, "points", points)


@dataclass(frozen=True, slots=True, eq=False)
class MoveResult:
    """The outcome of :meth:`NavGrid.advance`.

    Attributes:
        position: ``(2,)`` world ``(x, y)`` in metres where the move ended. Read-only.
        path_walked: ``(M, 2)`` vertices actually walked, from the (snapped) start to
            ``position``. Read-only.
        length_m: metres walked (the length of ``path_walked``).
        reached: whether ``position`` is the (snapped) goal.
    """

    position: NDArray[np.float64]
    path_walked: NDArray[np.float64]
    length_m: float
    reached: bool

    def __post_init__(self) -> None:
        position = np.array(self.position, dtype=np.float64)
        walked = np.array(self.path_walked, dtype=np.float64)
        if position.shape != (2,):
            raise FormatError(f"position must have shape (2,), got {position.shape}")
        if walked.ndim != 2 or walked.shape[1] != 2 or len(walked) == 0:
            raise FormatError(f"path_walked must be a non-empty (M, 2) array, got shape {walked.shape}")
        position.setflags(write=False)
        walked.setflags(write=False)
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "path_walked", walked)


class NavGrid:
    """Navigable space of one house on a square grid (see the module docstring for frames).

    Build it with :meth:`from_footprints` (obstacle rectangles, inflated by the agent radius) or
    :meth:`from_mask` (an already-inflated free mask). The move graph is built once; shortest-path
    trees are computed with :func:`scipy.sparse.csgraph.dijkstra` per goal cell and LRU-cached.

    >>> grid = NavGrid.from_footprints([], (0.0, 0.0, 2.0, 1.0), NavGridConfig(cell_size_m=0.1))
    >>> grid.shape, bool(grid.is_navigable([1.0, 0.5])), bool(grid.is_navigable([0.05, 0.5]))
    ((10, 20), True, False)
    >>> round(grid.geodesic_distance([0.5, 0.5], [1.5, 0.5]), 6)
    1.0
    """

    def __init__(self, free_mask: NDArray[np.bool_], origin_xy: tuple[float, float], config: NavGridConfig) -> None:
        """Wrap a free mask; prefer :meth:`from_footprints` or :meth:`from_mask`.

        Args:
            free_mask: ``(H, W)`` bool, True where the agent's centre may be (already inflated).
            origin_xy: world ``(x, y)`` in metres of the lower-left corner of cell ``(0, 0)``.
            config: grid settings; ``config.cell_size_m`` is the size of the mask's cells.
        """
        mask = _as_mask(free_mask)
        origin = _as_finite_xy(origin_xy, "origin_xy")
        self._config = config
        self._free = mask.copy()
        self._free.setflags(write=False)
        self._origin = (float(origin[0]), float(origin[1]))
        structure = ndimage.generate_binary_structure(2, 1)
        labels, count = ndimage.label(self._free, structure=structure)
        self._labels = labels.astype(np.int32)
        self._labels.setflags(write=False)
        self._num_components = int(count)
        sizes = np.bincount(self._labels.ravel(), minlength=count + 1)
        sizes[0] = 0
        self._largest_label = int(np.argmax(sizes)) if count else 0
        self._free_rc = np.argwhere(self._free)
        self._node_of_cell = np.full(self._free.shape, -1, dtype=np.int64)
        self._node_of_cell[self._free] = np.arange(len(self._free_rc))
        self._free_centres_xy = self.cell_to_world(self._free_rc)
        self._centre_tree = cKDTree(self._free_centres_xy)
        self._graph = self._build_graph()
        self._shortest_tree = functools.lru_cache(maxsize=config.distance_cache_size)(self._run_dijkstra)

    @classmethod
    def from_footprints(
        cls,
        footprints: Sequence[tuple[float, float, float, float]] | ArrayLike,
        bounds_xy: tuple[float, float, float, float],
        config: NavGridConfig | None = None,
    ) -> NavGrid:
        """Rasterise obstacle rectangles and inflate them by the agent radius.

        Args:
            footprints: obstacle rectangles ``(xmin, ymin, xmax, ymax)`` in world metres (walls,
                furniture, closed doors), any number; parts outside ``bounds_xy`` are ignored. A
                cell is occupied when its area overlaps a rectangle's interior.
            bounds_xy: the house extent ``(xmin, ymin, xmax, ymax)`` in metres. The grid starts at
                ``(xmin, ymin)`` and covers the bounds (rounded up to whole cells); everything
                outside the bounds counts as an obstacle.
            config: grid settings (defaults when None).

        A cell is free when the distance from its centre to the nearest occupied cell (the
        nearest point of that cell's square), or to the outside of the bounds, exceeds
        ``config.agent_radius_m``.

        Raises:
            FormatError: malformed or non-finite bounds or footprints, or an empty rectangle.
        """
        config = NavGridConfig() if config is None else config
        bounds = _as_float_array(bounds_xy, "bounds_xy")
        if bounds.shape != (4,) or not np.all(np.isfinite(bounds)):
            raise FormatError(f"bounds_xy must be 4 finite numbers (xmin, ymin, xmax, ymax), got {bounds_xy!r}")
        if not (bounds[2] > bounds[0] and bounds[3] > bounds[1]):
            raise FormatError(f"bounds_xy must have xmax > xmin and ymax > ymin, got {bounds.tolist()}")
        rects = _as_float_array(footprints, "footprints")
        if rects.size == 0:
            rects = np.zeros((0, 4))
        if rects.ndim != 2 or rects.shape[1] != 4 or not np.all(np.isfinite(rects)):
            raise FormatError(f"footprints must be finite (xmin, ymin, xmax, ymax) rectangles, got shape {rects.shape}")
        empty = ~((rects[:, 2] > rects[:, 0]) & (rects[:, 3] > rects[:, 1]))
        if np.any(empty):
            raise FormatError(f"footprints need xmax > xmin and ymax > ymin; got {rects[empty][0].tolist()}")
        cell = config.cell_size_m
        width = max(1, math.ceil((bounds[2] - bounds[0]) / cell - _RASTER_EPS_CELLS))
        height = max(1, math.ceil((bounds[3] - bounds[1]) / cell - _RASTER_EPS_CELLS))
        occupied = _rasterise(rects, (float(bounds[0]), float(bounds[1])), cell, (height, width))
        clearance_m = _clearance_m(occupied, cell)
        return cls(clearance_m > config.agent_radius_m, (float(bounds[0]), float(bounds[1])), config)

    @classmethod
    def from_mask(
        cls,
        free_mask: NDArray[np.bool_],
        origin_xy: tuple[float, float],
        cell_size_m: float,
        config: NavGridConfig | None = None,
    ) -> NavGrid:
        """Use a given free mask as the navigable space (no further inflation).

        Args:
            free_mask: ``(H, W)`` bool, rows along y, True where the agent's centre may be.
            origin_xy: world ``(x, y)`` in metres of the lower-left corner of cell ``(0, 0)``.
            cell_size_m: cell edge length in metres.
            config: the other settings (step length, snap radius, connectivity, cache); its
                ``agent_radius_m`` is not used. When None, defaults with ``cell_size_m``.

        Raises:
            FormatError: the mask is not a 2-D bool array, or the origin is not finite.
            ConfigError: ``config.cell_size_m`` disagrees with ``cell_size_m``.
        """
        if config is None:
            config = NavGridConfig(cell_size_m=float(cell_size_m))
        elif not math.isclose(config.cell_size_m, cell_size_m, rel_tol=1e-9):
            raise ConfigError(f"config.cell_size_m={config.cell_size_m} disagrees with cell_size_m={cell_size_m}")
        return cls(free_mask, origin_xy, config)

    @property
    def config(self) -> NavGridConfig:
        """The grid's settings."""
        return self._config

    @property
    def free_mask(self) -> NDArray[np.bool_]:
        """``(H, W)`` read-only bool mask of navigable cells (rows along y, columns along x)."""
        return self._free

    @property
    def origin_xy(self) -> tuple[float, float]:
        """World ``(x, y)`` in metres of the lower-left corner of cell ``(0, 0)``."""
        return self._origin

    @property
    def cell_size_m(self) -> float:
        """Cell edge length in metres."""
        return self._config.cell_size_m

    @property
    def shape(self) -> tuple[int, int]:
        """Grid size ``(H, W)``: rows (along y), columns (along x)."""
        return (int(self._free.shape[0]), int(self._free.shape[1]))

    @property
    def components(self) -> NDArray[np.int32]:
        """``(H, W)`` read-only int32 labels of connected free regions: 0 blocked, 1..K free.

        Two free cells share a label exactly when a path of moves joins them.
        """
        return self._labels

    @property
    def num_components(self) -> int:
        """Number ``K`` of connected free regions."""
        return self._num_components

    @property
    def largest_component_mask(self) -> NDArray[np.bool_]:
        """``(H, W)`` bool mask of the connected free region with the most cells (all False if none)."""
        if self._num_components == 0:
            return np.zeros(self.shape, dtype=bool)
        return self._labels == self._largest_label

    def world_to_cell(self, xy: ArrayLike) -> NDArray[np.int64]:
        """The ``(..., 2)`` int64 ``(row, col)`` of the cells containing ``(..., 2)`` world ``(x, y)``.

        Indices may lie outside the grid for points outside it. Raises FormatError on
        non-finite or malformed input.
        """
        points = _as_points(xy)
        col = np.floor((points[..., 0] - self._origin[0]) / self.cell_size_m)
        row = np.floor((points[..., 1] - self._origin[1]) / self.cell_size_m)
        return np.stack([row, col], axis=-1).astype(np.int64)

    def cell_to_world(self, rc: ArrayLike) -> NDArray[np.float64]:
        """World ``(x, y)`` metres of the centres of ``(..., 2)`` integer ``(row, col)`` cells."""
        cells = np.asarray(rc)
        if cells.ndim == 0 or cells.shape[-1] != 2:
            raise FormatError(f"cells must have a trailing axis of 2 (row, col), got shape {cells.shape}")
        if not np.issubdtype(cells.dtype, np.integer):
            if not (np.all(np.isfinite(cells)) and np.all(cells == np.round(cells))):
                raise FormatError("cell indices must be integers")
        cells = cells.astype(np.float64)
        x = self._origin[0] + (cells[..., 1] + 0.5) * self.cell_size_m
        y = self._origin[1] + (cells[..., 0] + 0.5) * self.cell_size_m
        return np.stack([x, y], axis=-1)

    def is_navigable(self, xy: ArrayLike) -> NDArray[np.bool_]:
        """Whether each ``(..., 2)`` world ``(x, y)`` lies in a free cell; shape ``(...)``.

        Points outside the grid are not navigable. Raises FormatError on non-finite input.
        """
        cells = self.world_to_cell(xy)
        return self._cells_are_free(cells[..., 0], cells[..., 1])

    def snap(self, xy: ArrayLike) -> NDArray[np.float64]:
        """Move ``(..., 2)`` world ``(x, y)`` onto the navigable space.

        A navigable point is returned unchanged; any other point is replaced by the nearest
        free cell centre, provided that lies within ``config.snap_radius_m``.

        Raises:
            FormatError: non-finite or malformed input.
            TargetNotNavigable: some point is farther than ``snap_radius_m`` from every free cell
                centre (the message names the first one and its distance).
        """
        points = _as_points(xy)
        snapped = points.copy()
        off = ~self.is_navigable(points)
        if not np.any(off):
            return snapped
        queries = points[off]
        distance_m, index = self._centre_tree.query(queries, distance_upper_bound=self._config.snap_radius_m)
        too_far = ~np.isfinite(distance_m)
        if np.any(too_far):
            first = queries[np.argmax(too_far)]
            nearest_m = float(self._centre_tree.query(first)[0]) if len(self._free_rc) else math.inf
            raise TargetNotNavigable(
                f"({first[0]:.3f}, {first[1]:.3f}) is {nearest_m:.3f} m from the navigable space, "
                f"beyond snap_radius_m={self._config.snap_radius_m}"
            )
        snapped[off] = self._free_centres_xy[index]
        return snapped

    def snap_to_largest_component(self, xy: ArrayLike) -> NDArray[np.float64]:
        """Move ``(..., 2)`` world ``(x, y)`` into the largest connected region, at any distance.

        A point already in a free cell of the largest component is returned unchanged; any
        other point is replaced by the nearest cell centre of that component, however far (no
        ``snap_radius_m`` limit). Use it to turn a room centre into a reachable target.

        Raises:
            FormatError: non-finite or malformed input.
            NavigationError: the grid has no free cell.
        """
        points = _as_points(xy)
        if self._num_components == 0:
            raise NavigationError("the grid has no navigable cell")
        cells = self.world_to_cell(points)
        inside = self._cells_are_free(cells[..., 0], cells[..., 1])
        inside[inside] = self._labels[cells[inside][:, 0], cells[inside][:, 1]] == self._largest_label
        snapped = points.copy()
        if not np.all(inside):
            _, index = self._largest_centre_tree.query(points[~inside])
            snapped[~inside] = self._largest_centres_xy[index]
        return snapped

    @functools.cached_property
    def _largest_centres_xy(self) -> NDArray[np.float64]:
        return self._free_centres_xy[self._labels[self._free] == self._largest_label]

    @functools.cached_property
    def _largest_centre_tree(self) -> cKDTree:
        return cKDTree(self._largest_centres_xy)

    def distance_field(self, goal_xy: ArrayLike) -> NDArray[np.float64]:
        """Grid geodesic distance in metres from every cell to the goal; ``(H, W)`` float64.

        The goal is snapped (:meth:`snap`); values are shortest move-graph distances (8-connected
        with ``√2`` diagonals, or 4-connected, per the config) from each free cell centre to the
        goal's cell centre, ``inf`` at blocked cells and cells not connected to the goal. These
        staircase distances exceed the true geodesic by up to ~8 % (8-connected); for a single
        start use :meth:`geodesic_distance`, which measures the smoothed path.

        Raises:
            FormatError: non-finite or malformed goal.
            TargetNotNavigable: the goal is beyond the snap radius.
        """
        goal = self.snap(_as_finite_xy(goal_xy, "goal_xy"))
        distance_m, _ = self._shortest_tree(self._node_at(goal))
        field = np.full(self.shape, np.inf)
        field[self._free] = distance_m
        return field

    def shortest_path(self, start_xy: ArrayLike, goal_xy: ArrayLike) -> NavPath:
        """The shortest navigable polyline from ``start_xy`` to ``goal_xy`` (world metres).

        Both ends are snapped (:meth:`snap`). The move-graph shortest path (Dijkstra from the
        goal cell, predecessors followed from the start cell) runs from the snapped start through
        the cell centres to the snapped goal and is then smoothed: string pulling joins each kept
        vertex to the last vertex before the first one out of its line of sight (a straight
        segment that touches only free cells), then the remaining corners slide towards the
        obstacles they wrap around as long as their segments stay free. The result is not
        staircase-shaped; ``length_m`` is the smoothed polyline's length, within about a cell
        per corner of the true shortest path around the inflated obstacles.

        Raises:
            FormatError: non-finite or malformed input.
            TargetNotNavigable: the start or the goal is beyond the snap radius.
            TargetUnreachable: start and goal lie in different connected components.
        """
        start = self.snap(_as_finite_xy(start_xy, "start_xy"))
        goal = self.snap(_as_finite_xy(goal_xy, "goal_xy"))
        start_node, goal_node = self._node_at(start), self._node_at(goal)
        start_rc, goal_rc = self._free_rc[start_node], self._free_rc[goal_node]
        if self._labels[tuple(start_rc)] != self._labels[tuple(goal_rc)]:
            raise TargetUnreachable(
                f"goal ({goal[0]:.3f}, {goal[1]:.3f}) is not connected to start ({start[0]:.3f}, {start[1]:.3f})"
            )
        _, predecessors = self._shortest_tree(goal_node)
        nodes = [start_node]
        while nodes[-1] != goal_node:
            nodes.append(int(predecessors[nodes[-1]]))
        raw = np.vstack([start, self._free_centres_xy[nodes], goal])
        points = self._tighten(_drop_repeats(self._string_pull(raw)))
        return NavPath(points, _polyline_length_m(points))

    def geodesic_distance(self, start_xy: ArrayLike, goal_xy: ArrayLike) -> float:
        """Length in metres of :meth:`shortest_path` between the snapped ends; ``inf`` if unreachable.

        Never raises for reachability.

        Raises:
            FormatError: non-finite or malformed input.
            TargetNotNavigable: the start or the goal is beyond the snap radius.
        """
        try:
            return self.shortest_path(start_xy, goal_xy).length_m
        except TargetUnreachable:
            return math.inf

    def advance(self, start_xy: ArrayLike, goal_xy: ArrayLike, max_distance_m: float | None = None) -> MoveResult:
        """Walk from ``start_xy`` along :meth:`shortest_path` towards ``goal_xy``, at most ``max_distance_m``.

        Args:
            start_xy: the agent's world ``(x, y)`` in metres (snapped first).
            goal_xy: the target world ``(x, y)`` in metres (snapped first).
            max_distance_m: the longest walk in metres; ``config.step_length_m`` when None.

        Returns:
            The end position (the snapped goal when ``reached``, else the point at arc length
            ``max_distance_m`` on the path), the vertices walked and the metres walked.

        Raises:
            FormatError: non-finite input or a negative ``max_distance_m``.
            TargetNotNavigable: the start or the goal is beyond the snap radius.
            TargetUnreachable: the goal is not connected to the start.
        """
        budget_m = self._config.step_length_m if max_distance_m is None else float(max_distance_m)
        if not (math.isfinite(budget_m) and budget_m >= 0.0):
            raise FormatError(f"max_distance_m must be finite and non-negative, got {max_distance_m}")
        path = self.shortest_path(start_xy, goal_xy)
        if path.length_m <= budget_m:
            return MoveResult(path.points[-1], path.points, path.length_m, True)
        segment_m = np.linalg.norm(np.diff(path.points, axis=0), axis=1)
        cumulative_m = np.concatenate([[0.0], np.cumsum(segment_m)])
        k = int(np.searchsorted(cumulative_m, budget_m, side="right")) - 1
        fraction = (budget_m - cumulative_m[k]) / segment_m[k]
        position = path.points[k] + fraction * (path.points[k + 1] - path.points[k])
        walked = _drop_repeats(np.vstack([path.points[: k + 1], position]))
        return MoveResult(position, walked, _polyline_length_m(walked), False)

    def random_navigable_point(
        self, rng: np.random.Generator, largest_component_only: bool = True
    ) -> NDArray[np.float64]:
        """A uniformly drawn free cell centre, world ``(x, y)`` metres, shape ``(2,)``.

        Args:
            rng: the random generator (the only source of randomness).
            largest_component_only: draw from the largest connected region (so any two draws
                are mutually reachable) rather than from all free cells.

        Raises:
            NavigationError: the grid has no free cell.
        """
        if self._num_components == 0:
            raise NavigationError("the grid has no navigable cell")
        centres_xy = self._largest_centres_xy if largest_component_only else self._free_centres_xy
        return centres_xy[int(rng.integers(len(centres_xy)))].copy()

    def _cells_are_free(self, rows: NDArray[np.int64], cols: NDArray[np.int64]) -> NDArray[np.bool_]:
        height, width = self.shape
        inside = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
        free = np.zeros(rows.shape, dtype=bool)
        free[inside] = self._free[rows[inside], cols[inside]]
        return free

    def _node_at(self, xy: NDArray[np.float64]) -> int:
        """The graph node of the free cell containing a navigable ``(2,)`` point."""
        row, col = self.world_to_cell(xy)
        return int(self._node_of_cell[row, col])

    def _build_graph(self) -> csr_matrix:
        """The symmetric sparse move graph over free cells (edge weights in metres)."""
        free = self._free
        height, width = free.shape
        sources, targets, weights = [], [], []
        offsets = _STRAIGHT_OFFSETS + (_DIAGONAL_OFFSETS if self._config.allow_diagonal else ())
        for d_row, d_col in offsets:
            rows, cols = np.nonzero(free)
            to_rows, to_cols = rows + d_row, cols + d_col
            ok = (to_rows < height) & (to_cols >= 0) & (to_cols < width)
            rows, cols, to_rows, to_cols = rows[ok], cols[ok], to_rows[ok], to_cols[ok]
            ok = free[to_rows, to_cols]
            if d_row and d_col:
                ok &= free[to_rows, cols] & free[rows, to_cols]
            sources.append(self._node_of_cell[rows[ok], cols[ok]])
            targets.append(self._node_of_cell[to_rows[ok], to_cols[ok]])
            weights.append(np.full(int(ok.sum()), self.cell_size_m * math.hypot(d_row, d_col)))
        source = np.concatenate(sources + targets)
        target = np.concatenate(targets + sources)
        weight = np.concatenate(weights + weights)
        n = len(self._free_rc)
        return csr_matrix((weight, (source, target)), shape=(n, n))

    def _run_dijkstra(self, source_node: int) -> tuple[NDArray[np.float64], NDArray[np.int32]]:
        """Distances (metres) and predecessors of every free cell from one source node (read-only)."""
        distance_m, predecessors = dijkstra(  # type: ignore[call-overload]  # scipy-stubs lack indices: int
            self._graph, directed=True, indices=source_node, return_predecessors=True
        )
        distance_m.setflags(write=False)
        predecessors.setflags(write=False)
        return distance_m, predecessors

    def _string_pull(self, raw: NDArray[np.float64]) -> NDArray[np.float64]:
        """Keep, from each kept vertex, the last vertex before the first one out of its line of sight.

        ``raw`` is a polyline whose consecutive vertices are adjacent (same or neighbouring
        free cells), so the next vertex is always kept at least.
        """
        kept = [0]
        anchor = 0
        last = len(raw) - 1
        while anchor < last:
            best = anchor + 1
            begin = anchor + 1
            while begin <= last:
                stop = min(last + 1, begin + _SMOOTHING_BATCH)
                visible = self._segments_are_free(raw[anchor], raw[begin:stop])
                if visible.all():
                    best = stop - 1
                    begin = stop
                    continue
                first_blocked = int(np.argmin(visible))
                if first_blocked > 0:
                    best = begin + first_blocked - 1
                break
            kept.append(best)
            anchor = best
        return raw[kept]

    def _tighten(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Slide interior vertices while their two segments stay free, never lengthening the path.

        Vertex ``v`` between neighbours ``a`` and ``b`` may move towards ``a``, towards ``b`` or
        towards its projection on the chord ``ab``; along each of these lines ``|aq| + |qb|``
        does not increase (triangle inequality, or convexity with the minimum on ``ab``). For
        each line the farthest free position among a few candidates (refined once) is found, and
        the shortest of the three is kept; vertices that reach ``a``, ``b`` or the chord are
        dropped. A vertex is revisited in the next pass (at most ``_TIGHTEN_PASSES``) only when it or
        a neighbour moved more than ``_TIGHTEN_TOLERANCE_CELLS`` cells.
        This pulls string-pulled corners onto the obstacles they wrap around.
        """
        points = points.copy()
        fractions = np.arange(_TIGHTEN_CANDIDATES, 0, -1) / _TIGHTEN_CANDIDATES
        tolerance_m = _TIGHTEN_TOLERANCE_CELLS * self.cell_size_m
        active = np.ones(len(points), dtype=bool)
        for _ in range(_TIGHTEN_PASSES):
            if not active[1:-1].any():
                break
            next_active = np.zeros(len(points), dtype=bool)
            i = 1
            while i < len(points) - 1:
                if not active[i]:
                    i += 1
                    continue
                before, vertex, after = points[i - 1], points[i], points[i + 1]
                chord = after - before
                if not chord.any():
                    points, active, next_active = (np.delete(a, i, axis=0) for a in (points, active, next_active))
                    next_active[i - 1 : i + 1] = True
                    continue
                along = float(np.clip((vertex - before) @ chord / (chord @ chord), 0.0, 1.0))
                towards = np.stack([before + along * chord, before, after]) - vertex
                low, span = np.zeros(3), 1.0
                for _ in range(2):
                    steps = low[:, None] + span * fractions[None, :]
                    candidates = (vertex + steps[..., None] * towards[:, None, :]).reshape(-1, 2)
                    ends = np.concatenate([candidates, candidates])
                    starts = np.repeat(np.stack([before, after]), len(candidates), axis=0)
                    free: NDArray[np.bool_] = np.all(self._segments_are_free(starts, ends).reshape(2, 3, -1), axis=0)
                    first_free = np.argmax(free, axis=1)
                    low = np.where(free.any(axis=1), steps[np.arange(3), first_free], low)
                    span /= _TIGHTEN_CANDIDATES
                positions = vertex + low[:, None] * towards
                lengths_m = np.linalg.norm(positions - before, axis=1) + np.linalg.norm(after - positions, axis=1)
                best = int(np.argmin(lengths_m))
                if low[best] >= 1.0:
                    points, active, next_active = (np.delete(a, i, axis=0) for a in (points, active, next_active))
                    next_active[i - 1 : i + 1] = True
                    continue
                if np.linalg.norm(positions[best] - vertex) > tolerance_m:
                    next_active[i - 1 : i + 2] = True
                points[i] = positions[best]
                i += 1
            active = next_active
        return _drop_repeats(points)

    def _segments_are_free(self, starts_xy: NDArray[np.float64], ends_xy: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether each segment from ``starts_xy`` to ``ends_xy`` (both ``(M, 2)`` or ``(2,)``,
        broadcast) touches only free cells; shape ``(M,)``.

        Exact cell traversal: besides both end cells (the cells containing the end points),
        every crossing of a vertical (horizontal) grid line strictly between the ends adds the
        two cells on either side of it, so all cells the segment passes through are tested
        (plus, conservatively, cells it only touches at a corner).
        """
        starts, ends = np.broadcast_arrays(np.atleast_2d(starts_xy), np.atleast_2d(ends_xy))
        origin = np.asarray(self._origin)
        start_uv = (starts - origin) / self.cell_size_m
        end_uv = (ends - origin) / self.cell_size_m
        count = len(start_uv)
        segment_ids = [np.arange(count), np.arange(count)]
        rows = [np.floor(start_uv[:, 1]).astype(np.int64), np.floor(end_uv[:, 1]).astype(np.int64)]
        cols = [np.floor(start_uv[:, 0]).astype(np.int64), np.floor(end_uv[:, 0]).astype(np.int64)]
        for line_axis in (0, 1):
            a0, a1 = start_uv[:, line_axis], end_uv[:, line_axis]
            b0, b1 = start_uv[:, 1 - line_axis], end_uv[:, 1 - line_axis]
            delta = a1 - a0
            low = np.floor(np.minimum(a0, a1)) + 1.0
            crossings = np.maximum(np.ceil(np.maximum(a0, a1)) - low, 0.0).astype(np.int64)
            ids = np.repeat(np.arange(count), crossings)
            offsets = np.arange(len(ids)) - np.repeat(np.cumsum(crossings) - crossings, crossings)
            line = low[ids] + offsets
            across = np.floor(b0[ids] + (line - a0[ids]) / delta[ids] * (b1[ids] - b0[ids])).astype(np.int64)
            line_index = line.astype(np.int64)
            both_sides = (np.concatenate([line_index - 1, line_index]), np.concatenate([across, across]))
            side_cols, side_rows = both_sides if line_axis == 0 else both_sides[::-1]
            segment_ids.append(np.concatenate([ids, ids]))
            rows.append(side_rows)
            cols.append(side_cols)
        ids = np.concatenate(segment_ids)
        free = self._cells_are_free(np.concatenate(rows), np.concatenate(cols))
        return np.bincount(ids[~free], minlength=count) == 0


def _as_float_array(values: ArrayLike, name: str) -> NDArray[np.float64]:
    try:
        return np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise FormatError(f"{name} must be a numeric array: {exc}") from exc


def _as_points(xy: ArrayLike) -> NDArray[np.float64]:
    points = _as_float_array(xy, "positions")
    if points.ndim == 0 or points.shape[-1] != 2:
        raise FormatError(f"positions must have a trailing axis of 2 (x, y), got shape {points.shape}")
    if not np.all(np.isfinite(points)):
        raise FormatError("positions must be finite")
    return points


def _as_finite_xy(xy: ArrayLike, name: str) -> NDArray[np.float64]:
    points = _as_points(xy)
    if points.shape != (2,):
        raise FormatError(f"{name} must be one (x, y) position, got shape {points.shape}")
    return points


def _as_mask(free_mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    mask = np.asarray(free_mask)
    if mask.ndim != 2 or mask.dtype != np.bool_:
        raise FormatError(f"free_mask must be a 2-D bool array, got {mask.dtype} {mask.shape}")
    if mask.size == 0:
        raise FormatError("free_mask must not be empty")
    return mask


def _rasterise(
    rects: NDArray[np.float64], origin_xy: tuple[float, float], cell_size_m: float, shape: tuple[int, int]
) -> NDArray[np.bool_]:
    """``(H, W)`` mask of cells whose area overlaps any ``(xmin, ymin, xmax, ymax)`` rectangle."""
    height, width = shape
    u = (rects[:, [0, 2]] - origin_xy[0]) / cell_size_m
    v = (rects[:, [1, 3]] - origin_xy[1]) / cell_size_m
    col0 = np.floor(u[:, 0] + _RASTER_EPS_CELLS)
    row0 = np.floor(v[:, 0] + _RASTER_EPS_CELLS)
    col1 = np.maximum(np.ceil(u[:, 1] - _RASTER_EPS_CELLS), col0 + 1)
    row1 = np.maximum(np.ceil(v[:, 1] - _RASTER_EPS_CELLS), row0 + 1)
    col0, col1 = np.clip(col0, 0, width).astype(np.int64), np.clip(col1, 0, width).astype(np.int64)
    row0, row1 = np.clip(row0, 0, height).astype(np.int64), np.clip(row1, 0, height).astype(np.int64)
    keep = (col1 > col0) & (row1 > row0)
    col0, col1, row0, row1 = col0[keep], col1[keep], row0[keep], row1[keep]
    corners = np.zeros((height + 1, width + 1), dtype=np.int64)
    np.add.at(corners, (row0, col0), 1)
    np.add.at(corners, (row0, col1), -1)
    np.add.at(corners, (row1, col0), -1)
    np.add.at(corners, (row1, col1), 1)
    return np.cumsum(np.cumsum(corners, axis=0), axis=1)[:height, :width] > 0


def _clearance_m(occupied: NDArray[np.bool_], cell_size_m: float) -> NDArray[np.float64]:
    """Distance in metres from each cell centre to the nearest occupied cell's square.

    The outside of the grid counts as occupied. The nearest occupied cell is found by centre
    distance (:func:`scipy.ndimage.distance_transform_edt`), then the distance to its square is
    taken; occupied cells get 0.
    """
    padded = np.pad(occupied, 1, constant_values=True)
    _, nearest = ndimage.distance_transform_edt(~padded, return_indices=True)
    rows, cols = np.indices(padded.shape)
    gap_rows = np.maximum(np.abs(nearest[0] - rows) - 0.5, 0.0)
    gap_cols = np.maximum(np.abs(nearest[1] - cols) - 0.5, 0.0)
    clearance = np.hypot(gap_rows, gap_cols) * cell_size_m
    clearance[padded] = 0.0
    return clearance[1:-1, 1:-1]


def _drop_repeats(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """The polyline without consecutive duplicate vertices."""
    keep = np.ones(len(points), dtype=bool)
    keep[1:] = np.any(np.diff(points, axis=0) != 0.0, axis=1)
    return points[keep]


def _polyline_length_m(points: NDArray[np.float64]) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
