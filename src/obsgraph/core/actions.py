"""Actions an agent hands to an :class:`~obsgraph.envs.Environment`."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["MoveTo", "Stop", "Action"]


@dataclass(frozen=True, slots=True)
class MoveTo:
    """Walk towards a world position along the shortest navigable path.

    The environment advances at most its step length (metres) per action and then turns the
    camera rig to ``yaw`` (radians, counter-clockwise from +x), or to the heading of travel when
    ``yaw`` is None.
    """

    x: float
    y: float
    yaw: float | None = None


@dataclass(frozen=True, slots=True)
class Stop:
    """End the episode, with the answer when the task asks a question."""

    answer: str | None = None


Action = MoveTo | Stop
