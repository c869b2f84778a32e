"""One episode: the glue between an :class:`~obsgraph.envs.Environment` and an
:class:`~obsgraph.agent.loop.Agent`.

:func:`run_episode` resets the environment and the agent, then alternates ``agent.step`` (with
the environment's frames, base pose and walked length) and ``env.step`` until the agent stops.
A move the environment refuses (:class:`~obsgraph.core.NavigationError`) is recorded, reported
to the agent (:meth:`~obsgraph.agent.loop.Agent.report_failed_move`) and treated as a move of
0 m: the agent decides again from where it stands, with no new frames. The agent's own budget
ends the episode; as a last guard the loop never runs more than ``max_steps + 2`` agent steps
(the budget's moves, the final decision and one retry), after which it stops the episode with
the agent's last answer, so that a run never hangs and never crashes on navigation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from obsgraph.agent.loop import Agent
from obsgraph.agent.trace import EpisodeTrace, StopReason
from obsgraph.core.actions import MoveTo, Stop
from obsgraph.core.errors import ConfigError, NavigationError
from obsgraph.core.observation import Observation
from obsgraph.envs.base import Environment
from obsgraph.reasoning.reasoner import Task

__all__ = ["EpisodeResult", "MoveFailure", "continue_episode", "run_episode"]


@dataclass(frozen=True, slots=True)
class MoveFailure:
    """A move the environment refused.

    Attributes:
        step: the agent step that asked for it.
        target_xy: the MoveTo target (world metres).
        error: the error's type and message.
    """

    step: int
    target_xy: tuple[float, float]
    error: str


@dataclass(frozen=True, slots=True)
class EpisodeResult:
    """The outcome of :func:`run_episode`.

    Attributes:
        answer: the agent's answer (EQA) or goal object id (search); None when it gave none.
        steps: agent steps taken (decisions, the final one included).
        path_length_m: metres the environment walked.
        trace: the agent's episode trace.
        stopped_by: why the episode ended (the trace's reason).
        move_failures: the moves the environment refused, in order.
        agent_error: the :class:`~obsgraph.core.NavigationError` the agent itself raised, which
            ended the task with no answer; None normally.
    """

    answer: str | None
    steps: int
    path_length_m: float
    trace: EpisodeTrace
    stopped_by: StopReason | None
    move_failures: tuple[MoveFailure, ...] = ()
    agent_error: str | None = None


def run_episode(
    env: Environment,
    agent: Agent,
    task: Task,
    max_steps: int | None = None,
    bounds_xy: tuple[float, float, float, float] | None = None,
) -> EpisodeResult:
    """Run ``agent`` on ``task`` in ``env`` until it stops (module docstring).

    Args:
        env: the environment (reset here).
        agent: the agent (reset here; give it a fresh graph builder per episode).
        task: the question or goal.
        max_steps: the move budget; the agent's configured one when None.
        bounds_xy: the world extent of the occupancy grid; by default the environment's
            ``house.bounds_xy`` (the embedded environment has one).

    Raises:
        ConfigError: no bounds were given and the environment has no house.
    """
    if bounds_xy is None:
        house = getattr(env, "house", None)
        if house is None:
            raise ConfigError("run_episode needs bounds_xy for an environment without a house")
        x0, y0, x1, y1 = (float(v) for v in house.bounds_xy)
        bounds_xy = (x0, y0, x1, y1)
    agent.reset(task, bounds_xy, max_steps)
    budget = agent.config.max_steps if max_steps is None else max_steps
    return continue_episode(env, agent, env.reset(), budget, send_stop=True)


def continue_episode(
    env: Environment, agent: Agent, observations: Sequence[Observation], budget: int, *, send_stop: bool = False
) -> EpisodeResult:
    """Step ``agent`` (already reset, or given its next task) in ``env`` from ``observations``
    until it stops, without resetting either: a GOAT episode goes on where its previous subtask
    ended. At most ``budget + 2`` agent steps. The :class:`Stop` reaches ``env`` only with
    ``send_stop`` (the episode may continue with another task). Path lengths count from the call.
    """
    start_m = env.path_length_m
    frames = tuple(observations)
    failures: list[MoveFailure] = []
    steps = 0
    agent_error = None
    while steps < budget + 2:
        try:
            decision = agent.step(frames, env.agent_pose, path_length_m=env.path_length_m - start_m)
        except NavigationError as exc:
            agent_error = f"{type(exc).__name__}: {exc}"
            break
        steps += 1
        action = decision.action
        if isinstance(action, Stop):
            if send_stop:
                env.step(action)
            break
        try:
            frames = env.step(action).observations
        except NavigationError as exc:
            failures.append(_failure(decision.step_trace.step, action, exc))
            agent.report_failed_move(f"{type(exc).__name__}: {exc}")
            frames = ()
    trace = agent.trace()
    return EpisodeResult(
        trace.answer, steps, env.path_length_m - start_m, trace, trace.stopped_by, tuple(failures), agent_error
    )


def _failure(step: int, action: MoveTo, error: NavigationError) -> MoveFailure:
    return MoveFailure(step, (action.x, action.y), f"{type(error).__name__}: {error}")
