"""The :class:`Environment` protocol (DESIGN §7): what an agent's world must offer."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from obsgraph.core.actions import Action, MoveTo, Stop
from obsgraph.core.errors import FormatError, NavigationError
from obsgraph.core.geometry import Intrinsics, Pose
from obsgraph.core.observation import Observation

__all__ = ["Environment", "StepResult", "parse_action"]


@dataclass(frozen=True, slots=True, eq=False)
class StepResult:
    """What one :meth:`Environment.step` returns.

    Attributes:
        observations: the frames taken at the new position (the rig's views, forward last).
        path_length_m: metres walked by this action.
        agent_pose: the rig's base pose after the action (z-up, at floor height).
        done: whether the episode has ended (a :class:`~obsgraph.core.Stop` was received).
    """

    observations: tuple[Observation, ...]
    path_length_m: float
    agent_pose: Pose
    done: bool = False


@runtime_checkable
class Environment(Protocol):
    """A world the agent observes and moves in, in DESIGN §3 conventions.

    What the agent loop and the benchmark runners need of any world (the embedded house,
    habitat-sim): episodes (:meth:`reset`, :meth:`step`), where the agent is, navigability and
    geodesics (for moves and for metrics), the extent of the scene (the occupancy map's bounds)
    and rendering of an arbitrary camera pose (frontier pictures, goal images). Ground truth that
    only a metric may read (objects, rooms, answers) is not part of it: benchmarks get it from
    their suite, never through the agent's environment.
    """

    def reset(self, start: Pose | None = None) -> tuple[Observation, ...]:
        """Start an episode at ``start`` (the default start when None); return the first views."""

    def step(self, action: Action) -> StepResult:
        """Carry out ``action``; bad targets raise a :class:`~obsgraph.core.NavigationError`."""

    @property
    def agent_pose(self) -> Pose:
        """The rig's current base pose."""

    @property
    def path_length_m(self) -> float:
        """Total metres walked since :meth:`reset`."""

    @property
    def scene_bounds_xy(self) -> tuple[float, float, float, float]:
        """The scene's floor extent ``(xmin, ymin, xmax, ymax)`` in world metres (the agent's maps
        cover it)."""

    def render_pose(self, world_T_cam: Pose, intrinsics: Intrinsics | None = None) -> Observation:
        """Render a camera pose (``intrinsics`` None: the rig's) as the next frame of the episode,
        without moving the agent."""

    def is_navigable(self, xy: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether each ``(..., 2)`` world position is navigable."""

    def geodesic_distance(self, start_xy: NDArray[np.float64], goal_xy: NDArray[np.float64]) -> float:
        """Shortest navigable path length in metres (``inf`` when unreachable)."""


def parse_action(action: Action, *, started: bool, done: bool) -> NDArray[np.float64] | None:
    """Check ``action`` against an episode's state: the :class:`MoveTo` goal ``(x, y)``, or None
    for a :class:`Stop`.

    Raises:
        NavigationError: before ``reset()`` or after the episode ended.
        FormatError: an unknown action or a non-finite target.
    """
    if not started:
        raise NavigationError("call reset() before step()")
    if done:
        raise NavigationError("the episode has ended (Stop was received); call reset()")
    if isinstance(action, Stop):
        return None
    if not isinstance(action, MoveTo):
        raise FormatError(f"unknown action {action!r}")
    goal = np.array([action.x, action.y], dtype=np.float64)
    if not np.isfinite(goal).all():
        raise FormatError(f"MoveTo target must be finite, got {goal}")
    return goal
