"""The embedded :class:`~obsgraph.envs.Environment`: a camera rig walking through a generated house.

The rig stands at floor height and carries one camera at ``height_m`` tilted by ``tilt_deg``. At each
step it turns in place and takes ``views_per_step`` views spread ``view_spacing_deg`` apart around its
heading (3 views at −60°/0°/+60° by default; 7 views 40° apart at the first step, as 3D-Mem does), the
forward view last. Moves are kinematic: along the shortest navigable path, at most ``step_length_m``
per action, with the walked length accounted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from obsgraph.core.actions import Action, MoveTo
from obsgraph.core.checks import check_int, check_real
from obsgraph.core.config import config_from_dict
from obsgraph.core.geometry import (
    Intrinsics,
    Pose,
    base_pose,
    camera_pose_from_yaw_pitch,
    heading_of,
)
from obsgraph.core.observation import Observation
from obsgraph.envs.base import StepResult, parse_action
from obsgraph.envs.embedded.house import House
from obsgraph.envs.embedded.navigation import NavGrid, NavGridConfig
from obsgraph.envs.embedded.render import RenderConfig, Renderer, make_renderer

__all__ = ["RigConfig", "EmbeddedEnvConfig", "EmbeddedEnv", "make_embedded_env"]


#: The largest rig image side: 3D-Mem's camera is 1280²; a 4096² frame with depth and ids is
#: already ~190 MB, and larger sizes ran the machine out of memory instead of failing.
MAX_RIG_SIDE_PX = 4096


@dataclass(frozen=True, slots=True)
class RigConfig:
    """The camera rig: image size, field of view, camera height and tilt, views per step.

    :meth:`threedmem` gives 3D-Mem's rig (1280², hfov 120°, 1.5 m, tilt −30°). The default keeps
    its geometry at a CPU-friendly 320×240.
    """

    width: int = 320
    height: int = 240
    hfov_deg: float = 120.0
    height_m: float = 1.5
    tilt_deg: float = -30.0
    views_per_step: int = 3
    view_spacing_deg: float = 60.0
    first_step_views: int = 7
    first_step_spacing_deg: float = 40.0

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            check_int("RigConfig", name, getattr(self, name), at_least=8, at_most=MAX_RIG_SIDE_PX)
        check_real("RigConfig", "hfov_deg", self.hfov_deg, low=10, high=170)
        check_real("RigConfig", "height_m", self.height_m, low=0.1, high=2.5)
        check_real("RigConfig", "tilt_deg", self.tilt_deg, low=-89, high=89)
        for name in ("views_per_step", "first_step_views"):
            check_int("RigConfig", name, getattr(self, name), at_least=1)

    @classmethod
    def threedmem(cls) -> RigConfig:
        """3D-Mem's camera: 1280×1280, hfov 120°, 1.5 m high, tilted 30° down."""
        return cls(width=1280, height=1280, hfov_deg=120.0, height_m=1.5, tilt_deg=-30.0)

    @property
    def intrinsics(self) -> Intrinsics:
        """The rig camera's intrinsics (square pixels, centred principal point)."""
        return Intrinsics.from_hfov(self.width, self.height, self.hfov_deg)

    def view_yaw_offsets(self, first_step: bool) -> NDArray[np.float64]:
        """Yaw offsets (radians) of one step's views around the heading, forward view last."""
        n, spacing = (
            (self.first_step_views, self.first_step_spacing_deg)
            if first_step
            else (self.views_per_step, self.view_spacing_deg)
        )
        offsets = (np.arange(n) - (n - 1) / 2.0) * spacing
        order = np.lexsort((offsets, -np.abs(offsets)))  # widest first (left before right), forward last
        return np.radians(offsets[order])


@dataclass(frozen=True, slots=True)
class EmbeddedEnvConfig:
    """Configuration of :class:`EmbeddedEnv`."""

    rig: RigConfig = field(default_factory=RigConfig)
    navigation: NavGridConfig = field(default_factory=NavGridConfig)
    render: RenderConfig = field(default_factory=RenderConfig)
    step_duration_s: float = 1.0


class EmbeddedEnv:
    """A kinematic agent with a camera rig in a generated :class:`House`.

    >>> from obsgraph.envs.embedded.house import generate_house
    >>> env = EmbeddedEnv(generate_house(0), EmbeddedEnvConfig(render=RenderConfig(backend="numpy")))
    >>> len(env.reset())
    7
    """

    def __init__(self, house: House, config: EmbeddedEnvConfig | None = None, renderer: Renderer | None = None) -> None:
        self.house = house
        self.config = config or EmbeddedEnvConfig()
        self.nav = NavGrid.from_footprints(house.obstacle_footprints(), house.bounds_xy, self.config.navigation)
        self._renderer = renderer if renderer is not None else make_renderer(house.boxes(), self.config.render)
        self._position_xy = np.zeros(2)
        self._yaw = 0.0
        self._path_length_m = 0.0
        self._frame_counter = 0
        self._step_counter = 0
        self._done = False
        self._started = False

    # -- Environment protocol -------------------------------------------------------------
    def reset(self, start: Pose | None = None) -> tuple[Observation, ...]:
        """Place the rig at ``start`` (its x, y and heading; snapped onto navigable space) or at
        :meth:`default_start`, and take the first step's views."""
        start = self.default_start() if start is None else start
        xy = self.nav.snap(np.asarray(start.translation[:2], dtype=np.float64))
        self._position_xy = np.asarray(xy, dtype=np.float64)
        self._yaw = heading_of(start)
        self._path_length_m = 0.0
        self._frame_counter = 0
        self._step_counter = 0
        self._done = False
        self._started = True
        return self.observe(first_step=True)

    def step(self, action: Action) -> StepResult:
        """Carry out ``action``: a :class:`MoveTo` walks at most ``step_length_m`` along the shortest
        path (targets off the navigable space are snapped within ``snap_radius_m``, else
        :class:`~obsgraph.core.TargetNotNavigable`; disconnected targets raise
        :class:`~obsgraph.core.TargetUnreachable`); a :class:`Stop` ends the episode."""
        goal = parse_action(action, started=self._started, done=self._done)
        if goal is None:
            self._done = True
            return StepResult((), 0.0, self.agent_pose, done=True)
        move = self.nav.advance(self._position_xy, goal, self.config.navigation.step_length_m)
        walked = np.asarray(move.position, dtype=np.float64) - self._position_xy
        if isinstance(action, MoveTo) and action.yaw is not None:  # a Stop has returned above
            self._yaw = float(action.yaw)
        elif np.linalg.norm(walked) > 1e-6:
            self._yaw = math.atan2(walked[1], walked[0])
        self._position_xy = np.asarray(move.position, dtype=np.float64)
        self._path_length_m += move.length_m
        self._step_counter += 1
        return StepResult(self.observe(first_step=False), move.length_m, self.agent_pose)

    @property
    def agent_pose(self) -> Pose:
        """The rig's base pose: at floor height, x axis along the heading, z up."""
        return base_pose(self._position_xy, self._yaw)

    @property
    def heading(self) -> float:
        """The rig's heading (radians, counter-clockwise from +x)."""
        return self._yaw

    @property
    def position_xy(self) -> NDArray[np.float64]:
        """The rig's position on the floor (metres)."""
        return self._position_xy.copy()

    @property
    def path_length_m(self) -> float:
        """Metres walked since :meth:`reset`."""
        return self._path_length_m

    @property
    def step_count(self) -> int:
        """Number of :class:`MoveTo` actions carried out since :meth:`reset`."""
        return self._step_counter

    @property
    def scene_bounds_xy(self) -> tuple[float, float, float, float]:
        """The house's outer bounds ``(xmin, ymin, xmax, ymax)`` (metres)."""
        xmin, ymin, xmax, ymax = (float(v) for v in self.house.bounds_xy)
        return xmin, ymin, xmax, ymax

    def is_navigable(self, xy: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether each ``(..., 2)`` world position is navigable."""
        return self.nav.is_navigable(np.asarray(xy, dtype=np.float64))

    def geodesic_distance(self, start_xy: NDArray[np.float64], goal_xy: NDArray[np.float64]) -> float:
        """Shortest navigable path length in metres (``inf`` when unreachable)."""
        return self.nav.geodesic_distance(np.asarray(start_xy, np.float64), np.asarray(goal_xy, np.float64))

    # -- rendering ------------------------------------------------------------------------
    def observe(self, first_step: bool = False) -> tuple[Observation, ...]:
        """Take one step's views at the current position (forward view last)."""
        rig = self.config.rig
        observations = []
        for offset in rig.view_yaw_offsets(first_step):
            observations.append(self.render_view(self._position_xy, self._yaw + float(offset)))
        return tuple(observations)

    def camera_pose(self, xy: NDArray[np.float64], yaw: float, tilt_deg: float | None = None) -> Pose:
        """``world_T_cam`` of the rig camera standing at ``xy`` facing ``yaw`` (radians)."""
        rig = self.config.rig
        tilt = rig.tilt_deg if tilt_deg is None else tilt_deg
        return camera_pose_from_yaw_pitch([float(xy[0]), float(xy[1]), rig.height_m], yaw, math.radians(tilt))

    def render_view(self, xy: NDArray[np.float64], yaw: float, tilt_deg: float | None = None) -> Observation:
        """Render the rig camera at ``xy`` facing ``yaw`` as the next frame of the episode."""
        pose = self.camera_pose(xy, yaw, tilt_deg)
        return self.render_pose(pose)

    def render_pose(self, world_T_cam: Pose, intrinsics: Intrinsics | None = None) -> Observation:
        """Render any camera pose (e.g. a goal image) as the next frame of the episode."""
        k = intrinsics or self.config.rig.intrinsics
        frame = self._renderer.render(world_T_cam, k)
        obs = Observation(
            rgb=frame.rgb,
            depth=frame.depth,
            world_T_cam=world_T_cam,
            intrinsics=k,
            time_s=self._step_counter * self.config.step_duration_s,
            frame_index=self._frame_counter,
            instance_ids=frame.instance_ids,
        )
        self._frame_counter += 1
        return obs

    def default_start(self) -> Pose:
        """A deterministic start: the navigable cell nearest the centre of the first room,
        facing the middle of the house."""
        room = self.house.rooms[0]
        centre = np.asarray(room.interior_point_xy, dtype=np.float64)
        xy = self.nav.snap_to_largest_component(centre)
        xmin, ymin, xmax, ymax = self.house.bounds_xy
        towards = np.array([(xmin + xmax) / 2.0, (ymin + ymax) / 2.0]) - xy
        yaw = math.atan2(towards[1], towards[0]) if np.linalg.norm(towards) > 1e-6 else 0.0
        return base_pose(xy, yaw)

    def close(self) -> None:
        """Release the renderer (its GL context)."""
        self._renderer.close()

    def __enter__(self) -> EmbeddedEnv:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def make_embedded_env(*, house: House, **config: Any) -> EmbeddedEnv:
    """The ``"embedded"`` entry: an :class:`~obsgraph.envs.embedded.env.EmbeddedEnv` in
    ``house``, ``config`` being :class:`~obsgraph.envs.embedded.env.EmbeddedEnvConfig`'s fields
    as plain data (nested mappings override the defaults they name).

    >>> from obsgraph.envs.embedded.house import generate_house
    >>> env = make_embedded_env(house=generate_house(0), rig={"width": 64, "height": 48}, render={"backend": "numpy"})
    >>> env.config.rig.width, env.config.rig.hfov_deg
    (64, 120.0)

    Raises:
        ConfigError: an unknown or bad config value.
    """
    return EmbeddedEnv(house, config_from_dict(EmbeddedEnvConfig, config))
