"""View refinement (paper §3.3, DESIGN §6): from a region of a retrieved view to a better viewpoint.

The VLM picks a retrieved view, describes its task-relevant region and a strategy; a
:class:`~obsgraph.perception.segmentation.Segmenter` gives the region's mask; one preset
function per strategy turns mask + view into a navigable target pose (:func:`refinement_target`).
All of it is pure: no state, no randomness.

**The region** (:func:`estimate_region`): the masked pixels with a valid depth are
back-projected and taken to the world; the region centre is the per-axis median of those points
(robust to a mask that bleeds onto the background across a depth edge); its footprint radius is
the 90th percentile of their horizontal distances to the centre, plus half a cell.

**The geometry**, in the floor plane: ``c`` the region centre, ``p`` the view's camera position,
``d0 = |p - c|`` the view distance and ``u`` the unit direction from ``p`` towards ``c`` (the
view's heading when ``d0`` is 0). Each strategy defines an ideal viewpoint and which cells
qualify:

* ``closer`` — ideal ``c - u·d1`` with ``d1 = max(closer_factor·d0, min_distance_m)``, on the
  segment from the camera to the region; fallbacks lie along that segment back towards the
  camera; a qualifying cell is at ``min_distance_m - s/2 .. d0 - s/2`` from ``c`` (``s`` the
  cell size). When ``d0 - s/2 <= min_distance_m`` there is no closer viewpoint
  (:class:`~obsgraph.core.errors.NavigationError`).
* ``wider`` — ideal ``p - u·wider_step_m``: a step back along the view direction; fallbacks lie
  along that step back towards the camera (a wall behind the camera shortens the step); a
  qualifying cell is at least ``d0 + s/2`` from ``c``.
* ``different_angle`` — the camera position rotated about ``c`` by ``+angle_deg`` and by
  ``-angle_deg``, at ``max(d0, min_distance_m)``; a qualifying cell's bearing from ``c`` differs
  from the camera's by at least ``angle_deg / 2`` and it is at least ``min_distance_m`` from ``c``.
  Each side gets its best cell; the side whose cell is nearer its ideal wins (ties:
  counter-clockwise).

A cell is a candidate when it is navigable (the grid's island around its agent), its centre is
within ``snap_radius_m`` of the ideal viewpoint or of its fallback segment, it qualifies, and it
has a line of sight to ``c`` (:func:`~obsgraph.exploration.room_exploration.has_line_of_sight`,
ignoring the region's footprint). The candidate nearest the ideal viewpoint wins (ties:
row-major order); none raises :class:`~obsgraph.core.errors.TargetNotNavigable` saying why. The
target yaw faces ``c``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from obsgraph.core.checks import check_fraction, check_int, check_real
from obsgraph.core.errors import ConfigError, FormatError, NavigationError, TargetNotNavigable
from obsgraph.core.geometry import Intrinsics, Pose, backproject, heading_of
from obsgraph.core.vocabulary import REFINEMENT_STRATEGIES, RefinementStrategy
from obsgraph.exploration.occupancy import OccupancyGrid
from obsgraph.exploration.room_exploration import has_line_of_sight

__all__ = [
    "REFINEMENT_STRATEGIES",
    "RefinementConfig",
    "RefinementStrategy",
    "RefinementTarget",
    "RegionEstimate",
    "estimate_region",
    "refinement_target",
]


#: Percentile of the horizontal point distances that sets a region's footprint radius.
_FOOTPRINT_PERCENTILE = 90.0


@dataclass(frozen=True, slots=True)
class RefinementConfig:
    """Settings of the refinement strategies (module docstring).

    Attributes:
        closer_factor: ``closer`` moves to this fraction of the view distance, in ``(0, 1)``.
        min_distance_m: no viewpoint nearer the region centre than this (``closer`` and
            ``different_angle``).
        wider_step_m: ``wider`` steps back this far along the view direction.
        angle_deg: ``different_angle`` rotates the viewpoint about the region centre by
            ``±angle_deg``, in ``(0, 180)``.
        snap_radius_m: largest distance from the ideal viewpoint (or its fallback segment) to
            the chosen navigable cell centre.
        min_region_pixels: masked pixels with a valid depth needed to locate the region.
    """

    closer_factor: float = 0.5
    min_distance_m: float = 0.6
    wider_step_m: float = 1.0
    angle_deg: float = 45.0
    snap_radius_m: float = 0.5
    min_region_pixels: int = 10

    def __post_init__(self) -> None:
        check_fraction("RefinementConfig", "closer_factor", self.closer_factor, low_open=True, high_open=True)
        check_real("RefinementConfig", "angle_deg", self.angle_deg, low=0, high=180, low_open=True, high_open=True)
        for name in ("wider_step_m", "snap_radius_m"):
            check_real("RefinementConfig", name, getattr(self, name), low=0, low_open=True)
        check_real("RefinementConfig", "min_distance_m", self.min_distance_m, low=0)
        check_int("RefinementConfig", "min_region_pixels", self.min_region_pixels, at_least=1)


@dataclass(frozen=True, slots=True)
class RegionEstimate:
    """Where a masked region of a view lies in the world (z-up frame, metres).

    Attributes:
        centre_world: per-axis median ``(x, y, z)`` of the region's back-projected points.
        footprint_radius_m: horizontal radius of the region around its centre (90th percentile
            of the point distances, plus half a cell when estimated for a grid).
        n_points: masked pixels with a valid depth.
    """

    centre_world: tuple[float, float, float]
    footprint_radius_m: float
    n_points: int


@dataclass(frozen=True, slots=True)
class RefinementTarget:
    """The viewpoint a refinement strategy chose (world frame, metres, radians).

    Attributes:
        target_xy: navigable position to walk to (a cell centre of the grid's island).
        target_yaw: heading to take there: facing the region centre.
        region_centre_world: the region's centre ``(x, y, z)``.
        strategy: ``"closer"``, ``"wider"`` or ``"different_angle"``.
        view_distance_m: horizontal distance from the view's camera to the region centre.
        target_distance_m: horizontal distance from the target to the region centre.
        reason: one sentence on what was done (for logs and traces).
    """

    target_xy: tuple[float, float]
    target_yaw: float
    region_centre_world: tuple[float, float, float]
    strategy: RefinementStrategy
    view_distance_m: float
    target_distance_m: float
    reason: str


def estimate_region(
    mask: ArrayLike,
    depth: NDArray[np.floating],
    world_T_cam: Pose,
    intrinsics: Intrinsics,
    *,
    min_pixels: int = 1,
    margin_m: float = 0.0,
) -> RegionEstimate:
    """Locate the masked region of a view in the world (module docstring, "The region").

    Args:
        mask: ``(H, W)`` bool region mask.
        depth: ``(H, W)`` z-depth in metres (0 or NaN invalid).
        world_T_cam: the view's camera-to-world pose.
        intrinsics: the view's camera (size ``W × H``).
        min_pixels: masked pixels with a valid depth needed.
        margin_m: added to the footprint radius (half a cell for grid queries).

    Raises:
        FormatError: the mask or depth does not match ``intrinsics``.
        NavigationError: fewer than ``min_pixels`` masked pixels have a valid depth.
    """
    region = np.asarray(mask)
    shape = (intrinsics.height, intrinsics.width)
    if region.shape != shape or region.dtype != np.bool_:
        raise FormatError(f"the region mask must be a bool array of shape {shape}, got {region.dtype} {region.shape}")
    depth_m = np.asarray(depth, dtype=np.float32)
    if depth_m.shape != shape:
        raise FormatError(f"depth must have shape {shape}, got {depth_m.shape}")
    points_cam = backproject(depth_m, intrinsics)[region]
    points_cam = points_cam[np.all(np.isfinite(points_cam), axis=1)]
    if len(points_cam) < min_pixels:
        raise NavigationError(
            f"the region has {len(points_cam)} masked pixels with a valid depth, {min_pixels} are needed to locate it"
        )
    points = world_T_cam.transform(points_cam)
    centre = np.median(points, axis=0)
    spread = np.hypot(points[:, 0] - centre[0], points[:, 1] - centre[1])
    return RegionEstimate(
        centre_world=(float(centre[0]), float(centre[1]), float(centre[2])),
        footprint_radius_m=float(np.percentile(spread, _FOOTPRINT_PERCENTILE)) + margin_m,
        n_points=len(points),
    )


def refinement_target(
    mask: ArrayLike,
    depth: NDArray[np.floating],
    world_T_cam: Pose,
    intrinsics: Intrinsics,
    strategy: RefinementStrategy,
    grid: OccupancyGrid,
    config: RefinementConfig | None = None,
) -> RefinementTarget:
    """The navigable viewpoint that observes the masked region of a view better (module docstring).

    Args:
        mask: ``(H, W)`` bool mask of the task-relevant region in the view.
        depth: the view's ``(H, W)`` z-depth in metres.
        world_T_cam: the view's camera-to-world pose.
        intrinsics: the view's camera.
        strategy: ``"closer"``, ``"wider"`` or ``"different_angle"``.
        grid: the occupancy grid; its :attr:`~OccupancyGrid.navigable` island (around its agent)
            holds the candidate cells.
        config: the strategies' settings (defaults when None).

    Raises:
        ConfigError: an unknown strategy.
        FormatError: the mask or depth does not match ``intrinsics``.
        NavigationError: the region cannot be located, or ``closer`` is already at the minimum distance.
        TargetNotNavigable: no navigable cell with a line of sight qualifies near the ideal viewpoint.
    """
    config = RefinementConfig() if config is None else config
    if strategy not in REFINEMENT_STRATEGIES:
        raise ConfigError(f"refinement strategy must be one of {REFINEMENT_STRATEGIES}, got {strategy!r}")
    cell_m = grid.config.cell_size_m
    region = estimate_region(
        mask, depth, world_T_cam, intrinsics, min_pixels=config.min_region_pixels, margin_m=cell_m / 2.0
    )
    centre = np.array(region.centre_world[:2])
    camera = world_T_cam.translation[:2].copy()
    offset = centre - camera
    view_distance = float(np.hypot(*offset))
    if view_distance > 1e-9:
        towards = offset / view_distance
    else:
        yaw = heading_of(world_T_cam)
        towards = np.array([math.cos(yaw), math.sin(yaw)])
    navigable = np.argwhere(grid.navigable)
    cells_xy = grid.cell_to_world(navigable)
    gaps = np.hypot(cells_xy[:, 0] - centre[0], cells_xy[:, 1] - centre[1])
    if strategy == "closer":
        distance = max(config.closer_factor * view_distance, config.min_distance_m)
        if view_distance - cell_m / 2.0 <= config.min_distance_m:
            raise NavigationError(
                f"closer: the view is already {view_distance:.2f} m from the region, within "
                f"min_distance_m {config.min_distance_m} m (plus half a cell)"
            )
        ideal = centre - towards * distance
        qualifies = (gaps >= config.min_distance_m - cell_m / 2.0) & (gaps <= view_distance - cell_m / 2.0)
        chosen = _nearest_candidate(grid, cells_xy, qualifies, ideal, camera, centre, region, config)
    elif strategy == "wider":
        ideal = camera - towards * config.wider_step_m
        qualifies = gaps >= view_distance + cell_m / 2.0
        chosen = _nearest_candidate(grid, cells_xy, qualifies, ideal, camera, centre, region, config)
    else:
        chosen, ideal = _different_angle(grid, cells_xy, gaps, camera, centre, view_distance, region, config)
    if chosen is None:
        raise TargetNotNavigable(
            f"{strategy}: no navigable cell with a line of sight to the region lies within "
            f"{config.snap_radius_m} m of the ideal viewpoint ({ideal[0]:.2f}, {ideal[1]:.2f})"
        )
    target = cells_xy[chosen]
    target_distance = float(gaps[chosen])
    turn_deg = math.degrees(float(_wrap(_bearing(target, centre) - _bearing(camera, centre))))
    return RefinementTarget(
        target_xy=(float(target[0]), float(target[1])),
        target_yaw=math.atan2(centre[1] - target[1], centre[0] - target[0]),
        region_centre_world=region.centre_world,
        strategy=strategy,
        view_distance_m=view_distance,
        target_distance_m=target_distance,
        reason=(
            f"{strategy}: from {view_distance:.2f} m to {target_distance:.2f} m of the region, "
            f"bearing turned {turn_deg:+.0f} deg"
        ),
    )


def _different_angle(
    grid: OccupancyGrid,
    cells_xy: NDArray[np.float64],
    gaps: NDArray[np.float64],
    camera: NDArray[np.float64],
    centre: NDArray[np.float64],
    view_distance: float,
    region: RegionEstimate,
    config: RefinementConfig,
) -> tuple[int | None, NDArray[np.float64]]:
    """The best cell of the better side (module docstring) and the counter-clockwise ideal viewpoint."""
    distance = max(view_distance, config.min_distance_m)
    camera_bearing = _bearing(camera, centre) if view_distance > 1e-9 else 0.0
    angle = math.radians(config.angle_deg)
    turn = np.abs(_wrap(np.arctan2(cells_xy[:, 1] - centre[1], cells_xy[:, 0] - centre[0]) - camera_bearing))
    qualifies = (turn >= angle / 2.0) & (gaps >= config.min_distance_m)
    ideals = [
        centre + distance * np.array([math.cos(camera_bearing + sign * angle), math.sin(camera_bearing + sign * angle)])
        for sign in (1.0, -1.0)
    ]
    best: tuple[float, int] | None = None
    for ideal in ideals:
        chosen = _nearest_candidate(grid, cells_xy, qualifies, ideal, ideal, centre, region, config)
        if chosen is not None:
            miss = float(np.hypot(*(cells_xy[chosen] - ideal)))
            if best is None or miss < best[0]:
                best = (miss, chosen)
    return (None if best is None else best[1]), ideals[0]


def _bearing(point: NDArray[np.float64], centre: NDArray[np.float64]) -> float:
    """Bearing (radians, counter-clockwise from +x) of ``point`` seen from ``centre``."""
    return math.atan2(float(point[1] - centre[1]), float(point[0] - centre[0]))


def _wrap(angles: NDArray[np.float64] | float) -> NDArray[np.float64]:
    """Angles wrapped to ``(-π, π]``."""
    return np.angle(np.exp(1j * np.asarray(angles, dtype=np.float64)))


def _nearest_candidate(
    grid: OccupancyGrid,
    cells_xy: NDArray[np.float64],
    qualifies: NDArray[np.bool_],
    ideal: NDArray[np.float64],
    fallback_end: NDArray[np.float64],
    centre: NDArray[np.float64],
    region: RegionEstimate,
    config: RefinementConfig,
) -> int | None:
    """Index (into ``cells_xy``) of the qualifying cell near the segment ``ideal → fallback_end``
    that sees the region and is nearest ``ideal``; None when there is none."""
    near = qualifies & (_segment_distance(cells_xy, ideal, fallback_end) <= config.snap_radius_m + 1e-9)
    candidates = np.flatnonzero(near)
    if len(candidates) == 0:
        return None
    order = candidates[np.lexsort((candidates, np.hypot(*(cells_xy[candidates] - ideal).T)))]
    visible = has_line_of_sight(grid, cells_xy[order], centre, ignore_within_m=region.footprint_radius_m)
    seen = order[visible]
    return int(seen[0]) if len(seen) else None


def _segment_distance(
    points: NDArray[np.float64], start: NDArray[np.float64], end: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Distance from each ``(N, 2)`` point to the segment ``start → end``."""
    direction = end - start
    length_sq = float(direction @ direction)
    if length_sq == 0.0:
        return np.hypot(points[:, 0] - start[0], points[:, 1] - start[1])
    t = np.clip((points - start) @ direction / length_sq, 0.0, 1.0)
    nearest = start + t[:, None] * direction
    return np.hypot(points[:, 0] - nearest[:, 0], points[:, 1] - nearest[:, 1])
