"""A 2-D occupancy grid from posed depth: free, occupied and unknown cells, and what is explored.

The grid (DESIGN §6; parameters after 3D-Mem, ``../shared/reference/3dmem.md`` §1.5) covers fixed
world bounds chosen at construction: an environment passes its house extent, a recorded episode
its trajectory grown by a margin (:meth:`OccupancyGrid.covering`). Evidence outside the bounds is
dropped.

Coordinates (the same as the embedded :class:`~obsgraph.envs.embedded.navigation.NavGrid`):
world positions are ``(x, y)`` in metres in the z-up world frame; grid indices are
``(row, col)`` with the row along world y and the column along world x. Cell ``(r, c)`` covers
``x ∈ [x0 + c·s, x0 + (c+1)·s)``, ``y ∈ [y0 + r·s, y0 + (r+1)·s)`` with ``(x0, y0)`` the
lower-left corner of the bounds and ``s`` the cell size; its centre is
``(x0 + (c+½)·s, y0 + (r+½)·s)``. Rows grow with y: flip vertically to show y up.

Integrating one frame (:meth:`OccupancyGrid.integrate`):

1. back-project every ``point_stride_px``-th pixel with a valid depth of at most
   ``max_range_m`` (compared with the depth, i.e. the camera-frame z, as 3D-Mem's ``max_dist``)
   to the world frame;
2. classify each point by its height ``h = z - floor_z_m`` above the floor: *floor* when
   ``-floor_tolerance_m <= h < obstacle_min_height_m`` (free evidence for its cell), *obstacle*
   when ``obstacle_min_height_m <= h <= obstacle_max_height_m`` (occupied evidence); points
   below the floor (a drop, stairs down) and above the band (ceiling, high shelves) add no
   evidence;
3. carve free space in 2-D along one ray per distinct cell holding a floor or obstacle point of
   this frame (so the cost grows with the area seen, not with the image size): the segment from
   the camera's x–y position to the cell centre is sampled every half cell, each sample adding
   free evidence to its cell; rays to floor cells reach the cell, rays to obstacle cells stop one
   cell short of its centre;
4. cells that received free evidence in this frame, are not occupied, and whose centres lie
   within ``explored_radius_m`` (horizontally) of the camera become *explored*.

Each cell counts its free and occupied evidence over all frames. The state rule is "occupied
wins": a cell is :attr:`CellState.OCCUPIED` once it has at least ``occupied_min_hits`` obstacle
points, else :attr:`CellState.FREE` when it has any free evidence, else
:attr:`CellState.UNKNOWN`.

The agent (:meth:`OccupancyGrid.mark_agent`, or ``agent_xy`` of ``integrate``): its first known
position gets free evidence in a disc of ``initial_free_radius_m`` (3D-Mem's forced free start),
and free cells within ``agent_explored_radius_m`` of every position become explored.

Navigability: a free cell is *traversable* when the distance from its centre to the nearest
point of any occupied cell's square exceeds ``agent_radius_m`` (unknown cells do not inflate);
the *navigable island* is the 4-connected component of traversable cells containing the agent
(3D-Mem's island), found from the nearest traversable cell within ``agent_snap_radius_m`` when the
agent's own cell is not traversable. *Unexplored navigable* cells are navigable and not explored.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from obsgraph.core.checks import check_int, check_real
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.geometry import Intrinsics, backproject
from obsgraph.core.observation import Observation

__all__ = ["CellState", "OccupancyConfig", "OccupancyGridState", "OccupancyGrid"]

_ScalarT = TypeVar("_ScalarT", bound=np.generic)

#: Tolerance (in cells) when rounding the bounds up to whole cells.
_BOUNDS_EPS_CELLS = 1e-6

#: Tolerance (in cells) of disc membership, so that cell centres exactly on a disc's rim count in.
_DISC_EPS_CELLS = 1e-6

#: 4-connectivity, the island's connectivity (as 3D-Mem's).
_FOUR_CONNECTED = ndimage.generate_binary_structure(2, 1)


class CellState(IntEnum):
    """The uint8 codes of :attr:`OccupancyGrid.state`."""

    UNKNOWN = 0
    FREE = 1
    OCCUPIED = 2


@dataclass(frozen=True, slots=True)
class OccupancyConfig:
    """Settings of an :class:`OccupancyGrid` (see the module docstring for the rules).

    Attributes:
        cell_size_m: edge of a square cell in metres (3D-Mem: 0.1).
        floor_z_m: world z of the floor in metres.
        floor_tolerance_m: points down to this far below the floor still count as floor.
        obstacle_min_height_m: height above the floor where obstacles start; lower points are
            floor (3D-Mem tests occupancy about 0.2 m above the floor).
        obstacle_max_height_m: height above the floor where obstacles end (the agent's height);
            higher points add no evidence.
        max_range_m: points with a depth (camera z) beyond this are ignored (3D-Mem: 3.0).
        point_stride_px: every n-th pixel along rows and columns gives a point.
        occupied_min_hits: obstacle points (over all frames) that make a cell occupied.
        explored_radius_m: free cells seen within this horizontal distance of the camera become
            explored (3D-Mem: 1.7).
        agent_explored_radius_m: free cells within this distance of an agent position become
            explored (3D-Mem: 0.7).
        initial_free_radius_m: radius of the free disc forced around the first agent position
            (3D-Mem: 0.6); 0 disables it.
        agent_radius_m: obstacles are inflated by this radius for navigability.
        agent_snap_radius_m: when the agent's cell is not traversable, the island is grown from
            the nearest traversable cell centre within this distance.
    """

    cell_size_m: float = 0.1
    floor_z_m: float = 0.0
    floor_tolerance_m: float = 0.1
    obstacle_min_height_m: float = 0.1
    obstacle_max_height_m: float = 1.7
    max_range_m: float = 3.0
    point_stride_px: int = 2
    occupied_min_hits: int = 2
    explored_radius_m: float = 1.7
    agent_explored_radius_m: float = 0.7
    initial_free_radius_m: float = 0.6
    agent_radius_m: float = 0.18
    agent_snap_radius_m: float = 0.5

    def __post_init__(self) -> None:
        for name in ("cell_size_m", "obstacle_min_height_m", "obstacle_max_height_m", "max_range_m"):
            check_real("OccupancyConfig", name, getattr(self, name), low=0, low_open=True)
        check_real("OccupancyConfig", "floor_z_m", self.floor_z_m)
        for name in (
            "floor_tolerance_m",
            "explored_radius_m",
            "agent_explored_radius_m",
            "initial_free_radius_m",
            "agent_radius_m",
            "agent_snap_radius_m",
        ):
            check_real("OccupancyConfig", name, getattr(self, name), low=0)
        if self.obstacle_max_height_m <= self.obstacle_min_height_m:
            raise ConfigError(
                f"obstacle_max_height_m ({self.obstacle_max_height_m}) must exceed "
                f"obstacle_min_height_m ({self.obstacle_min_height_m})"
            )
        for name in ("point_stride_px", "occupied_min_hits"):
            check_int("OccupancyConfig", name, getattr(self, name), at_least=1)


@dataclass(frozen=True, slots=True, eq=False)
class OccupancyGridState:
    """Everything an :class:`OccupancyGrid` holds, for :meth:`OccupancyGrid.from_state`.

    Attributes:
        config: the grid's settings.
        bounds_xy: ``(xmin, ymin, xmax, ymax)`` world extent in metres given at construction.
        free_hits: ``(H, W)`` int32 free evidence per cell. Read-only.
        occupied_hits: ``(H, W)`` int32 obstacle points per cell. Read-only.
        explored: ``(H, W)`` bool explored cells. Read-only.
        agent_xy: the latest agent position ``(x, y)`` in metres, or None.
        start_xy: the first agent position (where the free disc was forced), or None.
    """

    config: OccupancyConfig
    bounds_xy: tuple[float, float, float, float]
    free_hits: NDArray[np.int32]
    occupied_hits: NDArray[np.int32]
    explored: NDArray[np.bool_]
    agent_xy: tuple[float, float] | None = None
    start_xy: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.config, OccupancyConfig):
            raise FormatError(f"config must be an OccupancyConfig, got {type(self.config).__name__}")
        shape = _grid_shape(_as_bounds(self.bounds_xy), self.config.cell_size_m)
        arrays = {"free_hits": np.int32, "occupied_hits": np.int32, "explored": np.bool_}
        for name, dtype in arrays.items():
            value = np.array(getattr(self, name))
            if value.shape != shape:
                raise FormatError(f"{name} must have shape {shape} for bounds {self.bounds_xy}, got {value.shape}")
            if dtype is np.int32 and (not np.issubdtype(value.dtype, np.integer) or np.any(value < 0)):
                raise FormatError(f"{name} must hold non-negative integers, got {value.dtype}")
            if dtype is np.bool_ and value.dtype != np.bool_:
                raise FormatError(f"{name} must be a bool array, got {value.dtype}")
            value = value.astype(dtype)
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        for name in ("agent_xy", "start_xy"):
            xy = getattr(self, name)
            if xy is not None:
                point = _as_xy(xy, name)
                object.__setattr__(self, name, (float(point[0]), float(point[1])))


class OccupancyGrid:
    """A 2-D free/occupied/unknown grid with explored cells (see the module docstring).

    >>> grid = OccupancyGrid((0.0, 0.0, 2.0, 1.0))
    >>> grid.shape, grid.world_to_cell([0.25, 0.95]).tolist()
    ((10, 20), [9, 2])
    >>> grid.mark_agent([1.0, 0.5])
    >>> bool(grid.navigable[5, 10]), int(grid.state[5, 10]) == CellState.FREE
    (True, True)
    """

    def __init__(self, bounds_xy: tuple[float, float, float, float], config: OccupancyConfig | None = None) -> None:
        """An empty (all unknown) grid.

        Args:
            bounds_xy: world extent ``(xmin, ymin, xmax, ymax)`` in metres; the grid starts at
                ``(xmin, ymin)`` and is rounded up to whole cells.
            config: settings (defaults when None).

        Raises:
            FormatError: malformed, non-finite or empty bounds.
        """
        self._config = OccupancyConfig() if config is None else config
        if not isinstance(self._config, OccupancyConfig):
            raise FormatError(f"config must be an OccupancyConfig, got {type(self._config).__name__}")
        bounds = _as_bounds(bounds_xy)
        self._bounds = bounds
        self._origin = np.array([bounds[0], bounds[1]])
        self._shape = _grid_shape(bounds, self._config.cell_size_m)
        self._free_hits = np.zeros(self._shape, dtype=np.int32)
        self._occupied_hits = np.zeros(self._shape, dtype=np.int32)
        self._explored = np.zeros(self._shape, dtype=bool)
        self._agent_xy: NDArray[np.float64] | None = None
        self._start_xy: NDArray[np.float64] | None = None
        self._state_cache: NDArray[np.uint8] | None = None
        self._islands_cache: tuple[NDArray[np.bool_], NDArray[np.int32]] | None = None
        self._navigable_cache: NDArray[np.bool_] | None = None

    @classmethod
    def covering(cls, points_xy: ArrayLike, margin_m: float, config: OccupancyConfig | None = None) -> OccupancyGrid:
        """A grid over the bounding box of ``(N, 2)`` world positions grown by ``margin_m``.

        For inputs without a known extent (a recorded trajectory: pass the camera positions and
        a margin of at least ``max_range_m``).

        Raises:
            FormatError: no points, non-finite points or a negative margin.
        """
        points = np.asarray(points_xy, dtype=np.float64)
        if points.ndim != 2 or points.shape[1] != 2 or len(points) == 0 or not np.all(np.isfinite(points)):
            raise FormatError(f"points_xy must be a non-empty finite (N, 2) array, got shape {points.shape}")
        if not (math.isfinite(margin_m) and margin_m >= 0.0):
            raise FormatError(f"margin_m must be non-negative and finite, got {margin_m}")
        config = OccupancyConfig() if config is None else config
        margin = max(float(margin_m), config.cell_size_m)
        low, high = points.min(axis=0) - margin, points.max(axis=0) + margin
        return cls((float(low[0]), float(low[1]), float(high[0]), float(high[1])), config)

    @classmethod
    def from_state(cls, state: OccupancyGridState) -> OccupancyGrid:
        """Rebuild a grid from :meth:`to_state` (or hand-made evidence, e.g. in tests)."""
        if not isinstance(state, OccupancyGridState):
            raise FormatError(f"expected an OccupancyGridState, got {type(state).__name__}")
        grid = cls(state.bounds_xy, state.config)
        grid._free_hits = state.free_hits.copy()
        grid._occupied_hits = state.occupied_hits.copy()
        grid._explored = state.explored.copy()
        grid._agent_xy = None if state.agent_xy is None else np.array(state.agent_xy)
        grid._start_xy = None if state.start_xy is None else np.array(state.start_xy)
        return grid

    def to_state(self) -> OccupancyGridState:
        """A copy of everything the grid holds; :meth:`from_state` restores it exactly."""
        return OccupancyGridState(
            config=self._config,
            bounds_xy=self._bounds,
            free_hits=self._free_hits.copy(),
            occupied_hits=self._occupied_hits.copy(),
            explored=self._explored.copy(),
            agent_xy=None if self._agent_xy is None else (float(self._agent_xy[0]), float(self._agent_xy[1])),
            start_xy=None if self._start_xy is None else (float(self._start_xy[0]), float(self._start_xy[1])),
        )

    @property
    def config(self) -> OccupancyConfig:
        """The grid's settings."""
        return self._config

    @property
    def bounds_xy(self) -> tuple[float, float, float, float]:
        """The world extent ``(xmin, ymin, xmax, ymax)`` in metres given at construction."""
        return self._bounds

    @property
    def origin_xy(self) -> tuple[float, float]:
        """World ``(x, y)`` in metres of the lower-left corner of cell ``(0, 0)``."""
        return (float(self._origin[0]), float(self._origin[1]))

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)``: rows along world y, columns along world x."""
        return self._shape

    @property
    def free_hits(self) -> NDArray[np.int32]:
        """``(H, W)`` free evidence per cell over all frames. Read-only view."""
        return _read_only(self._free_hits)

    @property
    def occupied_hits(self) -> NDArray[np.int32]:
        """``(H, W)`` obstacle points per cell over all frames. Read-only view."""
        return _read_only(self._occupied_hits)

    @property
    def state(self) -> NDArray[np.uint8]:
        """``(H, W)`` uint8 :class:`CellState` codes ("occupied wins"). Read-only."""
        if self._state_cache is None:
            state = np.full(self._shape, CellState.UNKNOWN, dtype=np.uint8)
            state[self._free_hits > 0] = CellState.FREE
            state[self._occupied_hits >= self._config.occupied_min_hits] = CellState.OCCUPIED
            state.setflags(write=False)
            self._state_cache = state
        return self._state_cache

    @property
    def explored(self) -> NDArray[np.bool_]:
        """``(H, W)`` bool: cells seen free near the camera or near an agent position. Read-only view."""
        return _read_only(self._explored)

    @property
    def agent_xy(self) -> NDArray[np.float64] | None:
        """The latest agent position ``(x, y)`` in metres, or None before any is known."""
        return None if self._agent_xy is None else _read_only(self._agent_xy)

    @property
    def traversable(self) -> NDArray[np.bool_]:
        """``(H, W)`` bool: free cells farther than ``agent_radius_m`` from every occupied cell."""
        return self._islands()[0]

    @property
    def navigable(self) -> NDArray[np.bool_]:
        """``(H, W)`` bool: the navigable island around :attr:`agent_xy` (all False without one)."""
        if self._navigable_cache is None:
            if self._agent_xy is None:
                island = np.zeros(self._shape, dtype=bool)
            else:
                island = self.navigable_island(self._agent_xy)
            island.setflags(write=False)
            self._navigable_cache = island
        return self._navigable_cache

    @property
    def unexplored_navigable(self) -> NDArray[np.bool_]:
        """``(H, W)`` bool: navigable cells that are not explored."""
        return self.navigable & ~self._explored

    def navigable_island(self, agent_xy: ArrayLike) -> NDArray[np.bool_]:
        """``(H, W)`` bool: the 4-connected traversable component containing ``agent_xy``.

        When the agent's cell is not traversable, the component of the nearest traversable cell
        centre within ``agent_snap_radius_m`` is taken (ties: the first in row-major order); all
        False when there is none.

        Raises:
            FormatError: ``agent_xy`` is not a finite ``(2,)`` position.
        """
        xy = _as_xy(agent_xy, "agent_xy")
        traversable, labels = self._islands()
        row, col = self.world_to_cell(xy)
        if self.is_inside(xy) and traversable[row, col]:
            return labels == labels[row, col]
        rows, cols, disc = self._disc_window(xy, self._config.agent_snap_radius_m)
        candidates = np.stack(np.nonzero(disc & traversable[rows, cols]), axis=-1) + [rows.start, cols.start]
        if len(candidates) == 0:
            return np.zeros(self._shape, dtype=bool)
        gaps = self.cell_to_world(candidates) - xy
        row, col = candidates[int(np.argmin(np.hypot(gaps[:, 0], gaps[:, 1])))]
        return labels == labels[row, col]

    def world_to_cell(self, xy: ArrayLike) -> NDArray[np.int64]:
        """``(..., 2)`` world ``(x, y)`` in metres → ``(..., 2)`` int64 ``(row, col)`` (may lie outside)."""
        points = _as_points_xy(xy, "xy")
        cols = np.floor((points[..., 0] - self._origin[0]) / self._config.cell_size_m)
        rows = np.floor((points[..., 1] - self._origin[1]) / self._config.cell_size_m)
        return np.stack([rows, cols], axis=-1).astype(np.int64)

    def cell_to_world(self, cells_rc: ArrayLike) -> NDArray[np.float64]:
        """``(..., 2)`` integer ``(row, col)`` → ``(..., 2)`` world ``(x, y)`` of the cell centres in metres."""
        cells = np.asarray(cells_rc)
        if cells.shape[-1:] != (2,) or not np.issubdtype(cells.dtype, np.integer):
            raise FormatError(f"cells must be an integer (..., 2) array of (row, col), got {cells.dtype} {cells.shape}")
        s = self._config.cell_size_m
        x = self._origin[0] + (cells[..., 1] + 0.5) * s
        y = self._origin[1] + (cells[..., 0] + 0.5) * s
        return np.stack([x, y], axis=-1)

    def is_inside(self, xy: ArrayLike) -> NDArray[np.bool_] | bool:
        """Whether each ``(..., 2)`` world position lies in a cell of the grid."""
        cells = self.world_to_cell(xy)
        inside = np.all((cells >= 0) & (cells < self._shape), axis=-1)
        return bool(inside) if inside.ndim == 0 else inside

    def integrate(self, observation: Observation, agent_xy: ArrayLike | None = None) -> None:
        """Add one posed depth frame (steps 1–4 of the module docstring), then :meth:`mark_agent`.

        Args:
            observation: the frame; only its depth, intrinsics and ``world_T_cam`` are used.
            agent_xy: the agent's ``(x, y)`` in metres when known (the rig's base position).

        Raises:
            FormatError: ``observation`` is not an :class:`Observation` or ``agent_xy`` is malformed.
        """
        if not isinstance(observation, Observation):
            raise FormatError(f"expected an Observation, got {type(observation).__name__}")
        agent = None if agent_xy is None else _as_xy(agent_xy, "agent_xy")
        cfg = self._config
        world_T_cam = observation.world_T_cam
        camera_xy = world_T_cam.translation[:2]
        stride = cfg.point_stride_px
        points_cam = backproject(
            observation.depth[::stride, ::stride], _strided_intrinsics(observation.intrinsics, stride)
        ).reshape(-1, 3)
        points_cam = points_cam[points_cam[:, 2] <= cfg.max_range_m]
        floor_xy, obstacle_xy = self._classify(world_T_cam.transform(points_cam))
        floor_cells = self._flat_indices(floor_xy)
        obstacle_cells = self._flat_indices(obstacle_xy)
        carved_cells = self._ray_cells(camera_xy, np.unique(floor_cells), np.unique(obstacle_cells))

        size = self._shape[0] * self._shape[1]
        frame_free = np.bincount(np.concatenate([floor_cells, carved_cells]), minlength=size).reshape(self._shape)
        frame_occupied = np.bincount(obstacle_cells, minlength=size).reshape(self._shape)
        self._free_hits += frame_free.astype(np.int32)
        self._occupied_hits += frame_occupied.astype(np.int32)
        self._invalidate()

        rows, cols, near = self._disc_window(camera_xy, cfg.explored_radius_m)
        seen_free = (frame_free[rows, cols] > 0) & (self.state[rows, cols] == CellState.FREE)
        self._explored[rows, cols] |= near & seen_free
        if agent is not None:
            self.mark_agent(agent)

    def mark_agent(self, agent_xy: ArrayLike) -> None:
        """Record the agent at ``agent_xy`` (metres): force the start disc free once, mark nearby free cells explored.

        Raises:
            FormatError: ``agent_xy`` is not a finite ``(2,)`` position.
        """
        xy = _as_xy(agent_xy, "agent_xy")
        cfg = self._config
        if self._start_xy is None:
            self._start_xy = xy.copy()
            rows, cols, disc = self._disc_window(xy, cfg.initial_free_radius_m)
            self._free_hits[rows, cols] += disc.astype(np.int32)
        self._agent_xy = xy.copy()
        self._invalidate()
        rows, cols, disc = self._disc_window(xy, cfg.agent_explored_radius_m)
        self._explored[rows, cols] |= disc & (self.state[rows, cols] == CellState.FREE)

    def _classify(self, points_world: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Split ``(N, 3)`` world points into floor and obstacle x–y positions by height."""
        cfg = self._config
        height = points_world[:, 2] - cfg.floor_z_m
        floor = (height >= -cfg.floor_tolerance_m) & (height < cfg.obstacle_min_height_m)
        obstacle = (height >= cfg.obstacle_min_height_m) & (height <= cfg.obstacle_max_height_m)
        return points_world[floor, :2], points_world[obstacle, :2]

    def _flat_indices(self, xy: NDArray[np.float64]) -> NDArray[np.int64]:
        """Row-major flat indices of the cells of the ``(N, 2)`` positions that lie inside the grid."""
        s = self._config.cell_size_m
        cols = np.floor((xy[:, 0] - self._origin[0]) / s).astype(np.int64)
        rows = np.floor((xy[:, 1] - self._origin[1]) / s).astype(np.int64)
        height, width = self._shape
        inside = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
        return rows[inside] * width + cols[inside]

    def _ray_cells(
        self, camera_xy: NDArray[np.float64], floor_cells: NDArray[np.int64], obstacle_cells: NDArray[np.int64]
    ) -> NDArray[np.int64]:
        """Flat indices of the cells sampled every half cell along the 2-D rays from the camera.

        One ray per distinct end cell: rays to floor cells reach the cell centre, rays to
        obstacle cells stop one cell short of it. Samples outside the grid are dropped.
        """
        width = self._shape[1]
        ends = np.concatenate([floor_cells, obstacle_cells])
        stop_short = np.concatenate([np.zeros(len(floor_cells)), np.ones(len(obstacle_cells))])
        start = (camera_xy - self._origin) / self._config.cell_size_m
        offsets = np.stack([ends % width + 0.5, ends // width + 0.5], axis=-1) - start
        lengths = np.hypot(offsets[:, 0], offsets[:, 1])
        reach = lengths - stop_short
        keep = reach > 0.0
        if not np.any(keep):
            return np.zeros(0, dtype=np.int64)
        directions = offsets[keep] / lengths[keep, None]
        distances = np.arange(int(np.ceil(reach[keep].max() / 0.5)) + 1) * 0.5
        ray, sample = np.nonzero(distances[None, :] <= reach[keep, None])
        cells = np.floor(start + directions[ray] * distances[sample, None]).astype(np.int64)
        inside = (cells[:, 1] >= 0) & (cells[:, 1] < self._shape[0]) & (cells[:, 0] >= 0) & (cells[:, 0] < width)
        return cells[inside, 1] * width + cells[inside, 0]

    def _disc_window(self, xy: NDArray[np.float64], radius_m: float) -> tuple[slice, slice, NDArray[np.bool_]]:
        """The cells whose centres lie within ``radius_m`` of ``xy``, as a window and a mask in it."""
        s = self._config.cell_size_m
        low = self.world_to_cell(xy - radius_m)
        high = self.world_to_cell(xy + radius_m) + 1
        r0, c0 = (int(v) for v in np.clip(low, 0, self._shape))
        r1, c1 = (int(v) for v in np.clip(high, 0, self._shape))
        rows, cols = slice(r0, r1), slice(c0, c1)
        ys = self._origin[1] + (np.arange(r0, r1) + 0.5) * s
        xs = self._origin[0] + (np.arange(c0, c1) + 0.5) * s
        disc = (xs[None, :] - xy[0]) ** 2 + (ys[:, None] - xy[1]) ** 2 <= (radius_m + _DISC_EPS_CELLS * s) ** 2
        return rows, cols, disc

    def _islands(self) -> tuple[NDArray[np.bool_], NDArray[np.int32]]:
        """The traversable mask and its 4-connected component labels (cached)."""
        if self._islands_cache is None:
            occupied = self.state == CellState.OCCUPIED
            clearance = _clearance_m(occupied, self._config.cell_size_m)
            traversable = (self.state == CellState.FREE) & (clearance > self._config.agent_radius_m)
            labels, _ = ndimage.label(traversable, structure=_FOUR_CONNECTED)
            traversable.setflags(write=False)
            self._islands_cache = (traversable, labels.astype(np.int32))
        return self._islands_cache

    def _invalidate(self) -> None:
        self._state_cache = None
        self._islands_cache = None
        self._navigable_cache = None


def _strided_intrinsics(intrinsics: Intrinsics, stride: int) -> Intrinsics:
    """The camera of the image ``image[::stride, ::stride]``: its pixel ``j`` is pixel ``stride·j``."""
    return Intrinsics(
        fx=intrinsics.fx / stride,
        fy=intrinsics.fy / stride,
        cx=(intrinsics.cx - 0.5) / stride + 0.5,
        cy=(intrinsics.cy - 0.5) / stride + 0.5,
        width=-(-intrinsics.width // stride),
        height=-(-intrinsics.height // stride),
    )


def _clearance_m(occupied: NDArray[np.bool_], cell_size_m: float) -> NDArray[np.float64]:
    """Distance in metres from each cell centre to the nearest point of an occupied cell's square.

    The nearest occupied cell is found by centre distance
    (:func:`scipy.ndimage.distance_transform_edt`); occupied cells get 0 and a grid without
    occupied cells gets ``inf``.
    """
    if not np.any(occupied):
        return np.full(occupied.shape, np.inf)
    _, nearest = ndimage.distance_transform_edt(~occupied, return_indices=True)
    rows, cols = np.indices(occupied.shape)
    gap_rows = np.maximum(np.abs(nearest[0] - rows) - 0.5, 0.0)
    gap_cols = np.maximum(np.abs(nearest[1] - cols) - 0.5, 0.0)
    clearance = np.hypot(gap_rows, gap_cols) * cell_size_m
    clearance[occupied] = 0.0
    return clearance


def _grid_shape(bounds: tuple[float, float, float, float], cell_size_m: float) -> tuple[int, int]:
    width = max(1, math.ceil((bounds[2] - bounds[0]) / cell_size_m - _BOUNDS_EPS_CELLS))
    height = max(1, math.ceil((bounds[3] - bounds[1]) / cell_size_m - _BOUNDS_EPS_CELLS))
    return (height, width)


def _as_bounds(bounds_xy: object) -> tuple[float, float, float, float]:
    try:
        bounds = np.asarray(bounds_xy, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise FormatError(f"bounds_xy must be 4 numbers (xmin, ymin, xmax, ymax), got {bounds_xy!r}") from exc
    if bounds.shape != (4,) or not np.all(np.isfinite(bounds)):
        raise FormatError(f"bounds_xy must be 4 finite numbers (xmin, ymin, xmax, ymax), got {bounds_xy!r}")
    if not (bounds[2] > bounds[0] and bounds[3] > bounds[1]):
        raise FormatError(f"bounds_xy must have xmax > xmin and ymax > ymin, got {bounds.tolist()}")
    return (float(bounds[0]), float(bounds[1]), float(bounds[2]), float(bounds[3]))


def _as_points_xy(xy: object, name: str) -> NDArray[np.float64]:
    try:
        points = np.asarray(xy, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise FormatError(f"{name} must be numeric (..., 2) positions, got {xy!r}") from exc
    if points.shape[-1:] != (2,) or not np.all(np.isfinite(points)):
        raise FormatError(f"{name} must be finite (..., 2) positions (x, y), got shape {points.shape}")
    return points


def _as_xy(xy: object, name: str) -> NDArray[np.float64]:
    point = _as_points_xy(xy, name)
    if point.shape != (2,):
        raise FormatError(f"{name} must be one position (x, y), got shape {point.shape}")
    return point


def _read_only(array: NDArray[_ScalarT]) -> NDArray[_ScalarT]:
    view = array.view()
    view.setflags(write=False)
    return view
