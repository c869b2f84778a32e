"""Frontier regions on the occupancy grid, their targets and views, and their tracking across steps.

Following 3D-Mem (``../shared/reference/3dmem.md`` §1.5; paper §3.3 "Frontier exploration"):

* **Frontier cells** are the cells of the agent's navigable island
  (:meth:`~obsgraph.exploration.occupancy.OccupancyGrid.navigable_island`) whose 3×3
  neighbourhood (the cell itself included; cells outside the grid count as unexplored) holds at
  least ``min_unexplored_neighbours`` cells that are not explored (3D-Mem: 8). They are the
  navigable space seen from afar but not yet explored, minus a one-cell rim along the explored
  area.
* **Clusters** are the 8-connected components of frontier cells (:func:`scipy.ndimage.label`),
  in row-major order of their first cell; components with fewer than ``min_frontier_cells``
  cells are dropped (3D-Mem: 20 at 0.1 m). A component whose bearings from the agent span more
  than ``max_frontier_angle_range_deg`` (the circle minus its largest bearing gap) is split into
  ``ceil(span / max)`` parts by :class:`sklearn.cluster.KMeans` (seeded) on the unit bearing
  vectors; parts smaller than ``min_frontier_cells`` are dropped.
* **Geometry** of a region: ``centroid_xy`` is the mean cell centre; ``direction_xy`` the unit
  mean of the bearing vectors from the agent (3D-Mem: the mean angle; +x if they cancel);
  ``target_xy`` the centre of the region's cell nearest to the agent among those the direction
  ray from the agent passes through (centre within ``cell_size_m / √2`` of the ray, in front of
  the agent), or of the cell closest to the ray when it misses the region. This is 3D-Mem's
  "closest of the best-aligned edge cells": a frontier cell, hence navigable, on the near edge
  of the region. ``target_yaw`` is the direction's yaw, so that the agent looks into the region
  on arrival.
* **View** of a new frontier (3D-Mem: one image from the agent's position facing the frontier):
  ``view_pose`` is a camera at the agent's position, ``view_height_m`` above the floor, facing
  ``direction_xy`` and tilted by ``view_tilt_deg``. The caller renders it and hands the image
  back (:meth:`FrontierTracker.attach_image`).

Tracking (:class:`FrontierTracker`): the regions of a step are matched one-to-one to the
previous step's frontiers (:func:`match_frontier_regions`). A pair is a candidate when the
regions' cell IoU exceeds ``iou_same_id``, or when their centroids are within
``match_distance_m`` and their directions within ``match_angle_deg`` (the paper's "position and
orientation"). Candidates are taken greedily: those of the previously chosen frontier first,
then by decreasing IoU, increasing centroid distance, region order and id. A matched region
keeps the id and ``first_seen_step``; it keeps the old image and view pose too when the IoU
exceeds ``iou_keep_image``, else its image is None and its view pose is the new one. Unmatched
regions get new ids (never reused). The frontier holding the chosen id is flagged
``matched_previous_choice`` so that the prompt can present it as the frontier the agent was
heading to; when no current region matches the choice, the choice is forgotten.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from obsgraph.core.checks import check_fraction, check_int, check_real, is_integer
from obsgraph.core.errors import FormatError, NodeNotFound
from obsgraph.core.geometry import Pose, camera_pose_from_yaw_pitch
from obsgraph.exploration.occupancy import OccupancyGrid

__all__ = [
    "FrontierConfig",
    "FrontierRegion",
    "Frontier",
    "FrontierMatch",
    "extract_frontier_regions",
    "match_frontier_regions",
    "FrontierTracker",
]

#: Restarts of the seeded KMeans that splits wide frontiers.
_KMEANS_N_INIT = 10


@dataclass(frozen=True, slots=True)
class FrontierConfig:
    """Settings of frontier extraction and tracking (see the module docstring for the rules).

    Attributes:
        min_unexplored_neighbours: unexplored cells (of 9, self included) that make a navigable
            cell a frontier cell (3D-Mem: 8).
        min_frontier_cells: smallest kept region in cells (3D-Mem: 20).
        max_frontier_angle_range_deg: regions spanning more bearings than this, seen from the
            agent, are split (3D-Mem: 150).
        view_height_m: height of the frontier-view camera above the floor (the rig's camera).
        view_tilt_deg: pitch of the frontier-view camera, negative looking down (3D-Mem: -30).
        floor_z_m: world z of the floor under the agent.
        iou_same_id: regions with a larger cell IoU keep the previous id.
        iou_keep_image: regions with a larger cell IoU also keep the previous image.
        match_distance_m: centroids closer than this (and directions within
            ``match_angle_deg``) keep the previous id.
        match_angle_deg: largest direction change for a position match.
        seed: random state of the KMeans split.
    """

    min_unexplored_neighbours: int = 8
    min_frontier_cells: int = 20
    max_frontier_angle_range_deg: float = 150.0
    view_height_m: float = 1.5
    view_tilt_deg: float = -30.0
    floor_z_m: float = 0.0
    iou_same_id: float = 0.3
    iou_keep_image: float = 0.8
    match_distance_m: float = 1.0
    match_angle_deg: float = 45.0
    seed: int = 0

    def __post_init__(self) -> None:
        check_int("FrontierConfig", "min_unexplored_neighbours", self.min_unexplored_neighbours, at_least=1, at_most=9)
        check_int("FrontierConfig", "min_frontier_cells", self.min_frontier_cells, at_least=1)
        check_int("FrontierConfig", "seed", self.seed, at_least=0)
        check_real(
            "FrontierConfig",
            "max_frontier_angle_range_deg",
            self.max_frontier_angle_range_deg,
            low=0,
            high=360,
            low_open=True,
        )
        check_real("FrontierConfig", "view_tilt_deg", self.view_tilt_deg, low=-89, high=89)
        for name in ("iou_same_id", "iou_keep_image"):
            check_fraction("FrontierConfig", name, getattr(self, name))
        check_real("FrontierConfig", "match_angle_deg", self.match_angle_deg, low=0, high=180)
        for name in ("view_height_m", "match_distance_m"):
            check_real("FrontierConfig", name, getattr(self, name), low=0)
        check_real("FrontierConfig", "floor_z_m", self.floor_z_m)


@dataclass(frozen=True, slots=True, eq=False)
class FrontierRegion:
    """The geometry of one frontier region on an occupancy grid (world frame, metres).

    Attributes:
        cells_rc: ``(N, 2)`` int64 grid ``(row, col)`` of the region's cells, row-major order. Read-only.
        centroid_xy: ``(2,)`` mean cell centre. Read-only.
        direction_xy: ``(2,)`` unit vector from the agent towards the region (mean bearing). Read-only.
        target_xy: ``(2,)`` navigable position to walk to, a cell centre of the region. Read-only.
        target_yaw: heading to take at the target (radians, counter-clockwise from +x).
        area_m2: region area (cells × cell area).
    """

    cells_rc: NDArray[np.int64]
    centroid_xy: NDArray[np.float64]
    direction_xy: NDArray[np.float64]
    target_xy: NDArray[np.float64]
    target_yaw: float
    area_m2: float

    def __post_init__(self) -> None:
        cells = np.array(self.cells_rc)
        if cells.ndim != 2 or cells.shape[1] != 2 or len(cells) == 0 or not np.issubdtype(cells.dtype, np.integer):
            raise FormatError(f"cells_rc must be a non-empty integer (N, 2) array, got {cells.dtype} {cells.shape}")
        cells = cells.astype(np.int64)
        cells.setflags(write=False)
        object.__setattr__(self, "cells_rc", cells)
        for name in ("centroid_xy", "direction_xy", "target_xy"):
            value = np.array(getattr(self, name), dtype=np.float64)
            if value.shape != (2,) or not np.all(np.isfinite(value)):
                raise FormatError(f"{name} must be a finite (2,) vector, got {value!r}")
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        if not math.isclose(float(np.hypot(*self.direction_xy)), 1.0, abs_tol=1e-6):
            raise FormatError(f"direction_xy must be a unit vector, got {self.direction_xy.tolist()}")
        if not (math.isfinite(self.target_yaw) and math.isfinite(self.area_m2) and self.area_m2 > 0.0):
            raise FormatError(f"target_yaw must be finite and area_m2 positive, got {self.target_yaw}, {self.area_m2}")

    @property
    def direction_yaw(self) -> float:
        """The yaw of :attr:`direction_xy` (radians, counter-clockwise from +x)."""
        return math.atan2(float(self.direction_xy[1]), float(self.direction_xy[0]))


@dataclass(frozen=True, slots=True, eq=False)
class Frontier:
    """A tracked frontier: a region with a stable id, a view to render and its image.

    Prints as ``F<id>`` (``str(frontier)``), the name used in prompts and logs.

    Attributes:
        id: stable non-negative id across steps.
        region: the region's geometry at the latest step.
        first_seen_step: the step at which the id was created.
        view_pose: ``world_T_cam`` to render the frontier's image from.
        image: ``(H, W, 3)`` uint8 rendered from ``view_pose``, or None until the caller
            attaches it. Read-only (a writeable array is copied).
        image_instance_ids: ``(H, W)`` int32 instance ids of ``image`` when the renderer gives
            them (the embedded simulator, for its visual oracle), else None.
        matched_previous_choice: whether this frontier is the one chosen at the previous step.
    """

    id: int
    region: FrontierRegion
    first_seen_step: int
    view_pose: Pose
    image: NDArray[np.uint8] | None = None
    image_instance_ids: NDArray[np.int32] | None = None
    matched_previous_choice: bool = False

    def __post_init__(self) -> None:
        if not is_integer(self.id) or self.id < 0:
            raise FormatError(f"frontier id must be a non-negative integer, got {self.id!r}")
        if not isinstance(self.region, FrontierRegion):
            raise FormatError(f"region must be a FrontierRegion, got {type(self.region).__name__}")
        if not isinstance(self.view_pose, Pose):
            raise FormatError(f"view_pose must be a Pose, got {type(self.view_pose).__name__}")
        if self.image is not None:
            image = np.asarray(self.image)
            if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
                raise FormatError(f"image must be uint8 (H, W, 3), got {image.dtype} {image.shape}")
            if image.flags.writeable:
                image = image.copy()
                image.setflags(write=False)
            object.__setattr__(self, "image", image)
        if self.image_instance_ids is not None:
            ids = np.asarray(self.image_instance_ids)
            if self.image is None or ids.shape != self.image.shape[:2] or not np.issubdtype(ids.dtype, np.integer):
                raise FormatError(
                    f"image_instance_ids must be integer ids of the image's shape, got {ids.dtype} {ids.shape}"
                )
            ids = ids.astype(np.int32)
            ids.setflags(write=False)
            object.__setattr__(self, "image_instance_ids", ids)

    def __str__(self) -> str:
        return self.name

    @property
    def name(self) -> str:
        """``F<id>``, e.g. ``F3``."""
        return f"F{self.id}"

    @property
    def has_image(self) -> bool:
        """Whether the image has been attached."""
        return self.image is not None

    @property
    def cells_rc(self) -> NDArray[np.int64]:
        """``(N, 2)`` grid cells of the region (see :class:`FrontierRegion`)."""
        return self.region.cells_rc

    @property
    def centroid_xy(self) -> NDArray[np.float64]:
        """``(2,)`` mean cell centre in metres."""
        return self.region.centroid_xy

    @property
    def direction_xy(self) -> NDArray[np.float64]:
        """``(2,)`` unit vector from the agent towards the frontier."""
        return self.region.direction_xy

    @property
    def target_xy(self) -> NDArray[np.float64]:
        """``(2,)`` navigable position to walk to, in metres."""
        return self.region.target_xy

    @property
    def target_yaw(self) -> float:
        """Heading to take at the target (radians)."""
        return self.region.target_yaw

    @property
    def area_m2(self) -> float:
        """Region area in square metres."""
        return self.region.area_m2

    def with_image(self, image: NDArray[np.uint8], instance_ids: NDArray[np.int32] | None = None) -> Frontier:
        """A copy with ``image`` (uint8 ``(H, W, 3)``, rendered from :attr:`view_pose`) and its
        instance ids (or None) attached."""
        return dataclasses.replace(self, image=image, image_instance_ids=instance_ids)


@dataclass(frozen=True, slots=True)
class FrontierMatch:
    """A region's match to a previous frontier: its id and the cell IoU of the two regions."""

    frontier_id: int
    iou: float


def extract_frontier_regions(
    grid: OccupancyGrid, agent_xy: ArrayLike, config: FrontierConfig | None = None
) -> tuple[FrontierRegion, ...]:
    """The frontier regions of ``grid`` seen from the agent at ``agent_xy`` (metres).

    Frontier cells, clustering, angular splits and region geometry follow the module docstring.
    Returns an empty tuple when the agent has no navigable island.

    Raises:
        FormatError: ``agent_xy`` is not a finite ``(2,)`` position.
    """
    config = FrontierConfig() if config is None else config
    agent = _as_xy(agent_xy)
    island = grid.navigable_island(agent)
    unexplored_counts = ndimage.correlate(
        (~grid.explored).astype(np.int16), np.ones((3, 3), dtype=np.int16), mode="constant", cval=1
    )
    labels, count = ndimage.label(island & (unexplored_counts >= config.min_unexplored_neighbours), np.ones((3, 3)))
    if count == 0:
        return ()
    cells = np.argwhere(labels > 0)
    order = np.argsort(labels[cells[:, 0], cells[:, 1]], kind="stable")
    sizes = np.bincount(labels.ravel())[1:]
    components = np.split(cells[order], np.cumsum(sizes)[:-1])
    components.sort(key=lambda part: (int(part[0, 0]), int(part[0, 1])))
    regions = []
    for component in components:
        if len(component) < config.min_frontier_cells:
            continue
        for part in _split_by_bearing(grid, component, agent, config):
            if len(part) >= config.min_frontier_cells:
                regions.append(_region(grid, part, agent))
    return tuple(regions)


def match_frontier_regions(
    previous: Sequence[Frontier],
    regions: Sequence[FrontierRegion],
    config: FrontierConfig | None = None,
    preferred_id: int | None = None,
) -> tuple[FrontierMatch | None, ...]:
    """Match ``regions`` one-to-one to ``previous`` frontiers (rule in the module docstring).

    Args:
        previous: the frontiers of the previous step (ids distinct).
        regions: the regions of this step, on the same grid.
        config: matching thresholds (defaults when None).
        preferred_id: the previously chosen frontier's id, whose candidates are matched first.

    Returns:
        One entry per region: its :class:`FrontierMatch`, or None for a new frontier.
    """
    config = FrontierConfig() if config is None else config
    max_angle = math.radians(config.match_angle_deg)
    keys_prev = [_cell_keys(frontier.cells_rc) for frontier in previous]
    candidates = []
    for i, region in enumerate(regions):
        keys = _cell_keys(region.cells_rc)
        for frontier, keys_old in zip(previous, keys_prev):
            common = len(np.intersect1d(keys, keys_old, assume_unique=True))
            iou = common / (len(keys) + len(keys_old) - common)
            distance = float(np.hypot(*(region.centroid_xy - frontier.centroid_xy)))
            turn = math.acos(float(np.clip(region.direction_xy @ frontier.direction_xy, -1.0, 1.0)))
            if iou > config.iou_same_id or (distance <= config.match_distance_m and turn <= max_angle):
                candidates.append((frontier.id != preferred_id, -iou, distance, i, frontier.id))
    candidates.sort()
    matches: list[FrontierMatch | None] = [None] * len(regions)
    taken: set[int] = set()
    for _, negative_iou, _, i, frontier_id in candidates:
        if matches[i] is None and frontier_id not in taken:
            matches[i] = FrontierMatch(frontier_id=frontier_id, iou=-negative_iou)
            taken.add(frontier_id)
    return tuple(matches)


class FrontierTracker:
    """Frontiers with stable ids across steps and the memory of the chosen one.

    >>> tracker = FrontierTracker()
    >>> tracker.frontiers, tracker.previous_choice_id, tracker.find_previous_choice()
    ((), None, None)
    """

    def __init__(self, config: FrontierConfig | None = None) -> None:
        """An empty tracker; ``config`` defaults to :class:`FrontierConfig` ()."""
        self._config = FrontierConfig() if config is None else config
        if not isinstance(self._config, FrontierConfig):
            raise FormatError(f"config must be a FrontierConfig, got {type(self._config).__name__}")
        self._frontiers: tuple[Frontier, ...] = ()
        self._next_id = 0
        self._choice_id: int | None = None

    @property
    def config(self) -> FrontierConfig:
        """The tracker's settings."""
        return self._config

    @property
    def frontiers(self) -> tuple[Frontier, ...]:
        """The frontiers of the latest :meth:`update`, by increasing id."""
        return self._frontiers

    @property
    def previous_choice_id(self) -> int | None:
        """The id given to :meth:`mark_chosen`, while a current frontier still holds it; else None."""
        return self._choice_id

    def update(self, grid: OccupancyGrid, agent_xy: ArrayLike, step: int) -> list[Frontier]:
        """Extract this step's frontiers, match them to the previous ones and return them by id.

        New frontiers and frontiers whose region changed beyond ``iou_keep_image`` have no image
        and a ``view_pose`` at ``agent_xy``: render those and :meth:`attach_image`.

        Raises:
            FormatError: ``agent_xy`` is not a finite ``(2,)`` position or ``step`` is not an integer.
        """
        if not is_integer(step):
            raise FormatError(f"step must be an integer, got {step!r}")
        agent = _as_xy(agent_xy)
        regions = extract_frontier_regions(grid, agent, self._config)
        matches = match_frontier_regions(self._frontiers, regions, self._config, self._choice_id)
        previous = {frontier.id: frontier for frontier in self._frontiers}
        current = []
        for region, match in zip(regions, matches):
            if match is None:
                frontier_id, first_seen = self._next_id, int(step)
                self._next_id += 1
            else:
                frontier_id, first_seen = match.frontier_id, previous[match.frontier_id].first_seen_step
            old = None if match is None else previous[match.frontier_id]
            if old is not None and match is not None and old.has_image and match.iou > self._config.iou_keep_image:
                view_pose, image, ids = old.view_pose, old.image, old.image_instance_ids
            else:
                view_pose, image, ids = self._view_pose(agent, region), None, None
            current.append(
                Frontier(
                    id=frontier_id,
                    region=region,
                    first_seen_step=first_seen,
                    view_pose=view_pose,
                    image=image,
                    image_instance_ids=ids,
                    matched_previous_choice=frontier_id == self._choice_id,
                )
            )
        current.sort(key=lambda frontier: frontier.id)
        self._frontiers = tuple(current)
        if self.find_frontier(self._choice_id) is None:
            self._choice_id = None
        return current

    def find_frontier(self, frontier_id: int | None) -> Frontier | None:
        """The current frontier with ``frontier_id``, or None."""
        return next((frontier for frontier in self._frontiers if frontier.id == frontier_id), None)

    def get_frontier(self, frontier_id: int) -> Frontier:
        """The current frontier with ``frontier_id``; raises :class:`NodeNotFound`."""
        frontier = self.find_frontier(frontier_id)
        if frontier is None:
            names = ", ".join(str(f) for f in self._frontiers) or "none"
            raise NodeNotFound(f"no frontier F{frontier_id} at the latest step (current: {names})")
        return frontier

    def attach_image(
        self, frontier_id: int, image: NDArray[np.uint8], instance_ids: NDArray[np.int32] | None = None
    ) -> Frontier:
        """Store the image rendered from the frontier's ``view_pose`` (and its instance ids, when
        the renderer gives them); returns the updated record.

        Raises:
            NodeNotFound: no current frontier has ``frontier_id``.
            FormatError: ``image`` is not uint8 ``(H, W, 3)``, or the ids do not fit it.
        """
        updated = self.get_frontier(frontier_id).with_image(image, instance_ids)
        self._frontiers = tuple(updated if f.id == frontier_id else f for f in self._frontiers)
        return updated

    def mark_chosen(self, frontier_id: int) -> None:
        """Remember that the agent is heading to ``frontier_id``; raises :class:`NodeNotFound`."""
        self._choice_id = self.get_frontier(frontier_id).id

    def find_previous_choice(self) -> Frontier | None:
        """The current frontier matching the previously chosen one (``matched_previous_choice``), or None."""
        return next((frontier for frontier in self._frontiers if frontier.matched_previous_choice), None)

    def _view_pose(self, agent: NDArray[np.float64], region: FrontierRegion) -> Pose:
        height = self._config.floor_z_m + self._config.view_height_m
        return camera_pose_from_yaw_pitch(
            [float(agent[0]), float(agent[1]), height],
            region.direction_yaw,
            math.radians(self._config.view_tilt_deg),
        )


def _split_by_bearing(
    grid: OccupancyGrid, cells: NDArray[np.int64], agent: NDArray[np.float64], config: FrontierConfig
) -> list[NDArray[np.int64]]:
    """``cells`` whole, or split by seeded KMeans on bearings when they span too wide an angle."""
    bearings = _bearings(grid.cell_to_world(cells) - agent)
    span_deg = math.degrees(_angular_span(bearings))
    if span_deg <= config.max_frontier_angle_range_deg:
        return [cells]
    # Imported here: sklearn.cluster brings joblib, cloudpickle, narwhals and rich at import time.
    from sklearn.cluster import KMeans

    n_parts = min(math.ceil(span_deg / config.max_frontier_angle_range_deg), len(cells))
    unit = np.stack([np.cos(bearings), np.sin(bearings)], axis=-1)
    labels = KMeans(n_clusters=n_parts, n_init=_KMEANS_N_INIT, random_state=config.seed).fit_predict(unit)
    parts = [cells[labels == k] for k in range(n_parts) if np.any(labels == k)]
    parts.sort(key=lambda part: (int(part[0, 0]), int(part[0, 1])))
    return parts


def _region(grid: OccupancyGrid, cells: NDArray[np.int64], agent: NDArray[np.float64]) -> FrontierRegion:
    """The geometry of one region (module docstring, "Geometry")."""
    centres = grid.cell_to_world(cells)
    centroid = centres.mean(axis=0)
    offsets = centres - agent
    distances = np.hypot(offsets[:, 0], offsets[:, 1])
    bearings = _bearings(offsets)
    away = distances > 0.0
    mean = np.array([np.cos(bearings[away]).sum(), np.sin(bearings[away]).sum()])
    if np.hypot(*mean) < 1e-9:
        mean = np.array([1.0, 0.0])
    direction = mean / np.hypot(*mean)
    yaw = math.atan2(float(direction[1]), float(direction[0]))
    along = offsets @ direction
    across = np.abs(offsets[:, 0] * direction[1] - offsets[:, 1] * direction[0])
    on_ray = np.flatnonzero((across <= grid.config.cell_size_m / math.sqrt(2.0)) & (along > 0.0))
    if len(on_ray):
        target = centres[on_ray[np.argmin(distances[on_ray])]]
    else:
        target = centres[np.lexsort((distances, across))[0]]
    return FrontierRegion(
        cells_rc=cells,
        centroid_xy=centroid,
        direction_xy=direction,
        target_xy=target,
        target_yaw=yaw,
        area_m2=len(cells) * grid.config.cell_size_m**2,
    )


def _bearings(offsets: NDArray[np.float64]) -> NDArray[np.float64]:
    """Bearings (radians, counter-clockwise from +x) of ``(N, 2)`` offsets from the agent."""
    return np.arctan2(offsets[:, 1], offsets[:, 0])


def _angular_span(bearings: NDArray[np.float64]) -> float:
    """The smallest arc (radians) containing all ``bearings``: 2π minus the largest gap."""
    ordered = np.sort(np.mod(bearings, 2.0 * math.pi))
    gaps = np.diff(np.concatenate([ordered, [ordered[0] + 2.0 * math.pi]]))
    return float(2.0 * math.pi - gaps.max())


def _cell_keys(cells_rc: NDArray[np.int64]) -> NDArray[np.int64]:
    """Sorted unique int64 keys of ``(N, 2)`` cells, for set operations."""
    return np.unique((cells_rc[:, 0] << 32) + cells_rc[:, 1])


def _as_xy(xy: ArrayLike) -> NDArray[np.float64]:
    try:
        point = np.asarray(xy, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise FormatError(f"agent_xy must be a position (x, y), got {xy!r}") from exc
    if point.shape != (2,) or not np.all(np.isfinite(point)):
        raise FormatError(f"agent_xy must be one finite position (x, y), got {xy!r}")
    return point
