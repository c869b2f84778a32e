"""The episode trace: per step what the agent saw, retrieved, was offered, chose and why, and what
it cost (paper §3; DESIGN §7 "every LLM call is accounted").

Records are plain frozen dataclasses of strings and numbers, so that a trace is written as JSON
(:meth:`EpisodeTrace.to_json`, :meth:`EpisodeTrace.write`) and read back
(:meth:`EpisodeTrace.from_json`) without the scene graph. Ids are the graph's printed ids
(``R3``, ``V12``, ``O7``) and the option ids (``F2``, ``E1``, ``V12``). Positions are world
metres (z-up frame), headings radians counter-clockwise from +x.

The cost of a step is counted twice, on purpose:

- :attr:`StepTrace.queries`: one :class:`QueryRecord` per reasoner reply of the step (the
  retrieval queries, termination, the exploration choice, the final answer), from the replies'
  :class:`~obsgraph.reasoning.reasoner.QueryTrace`. The offline reasoner makes such replies too,
  so every method is counted the same way (DESIGN §8);
- :attr:`StepTrace.ledger`: the delta of an :class:`~obsgraph.reasoning.llm.Accounting` ledger
  over the step (HTTP calls, images, tokens of a real model); zeros without a ledger.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal, get_args

from obsgraph.core.errors import FormatError
from obsgraph.reasoning.llm import AccountingSummary
from obsgraph.reasoning.reasoner import QueryTrace

__all__ = [
    "ACTION_KINDS",
    "STOP_REASONS",
    "TRACE_FORMAT",
    "TRACE_VERSION",
    "ActionRecord",
    "ChoiceRecord",
    "EpisodeTrace",
    "LedgerDelta",
    "OptionRecord",
    "QueryRecord",
    "RetrievalSummary",
    "StepTrace",
    "StopReason",
    "TerminationRecord",
    "ledger_delta",
]

#: The ``format`` and ``version`` fields of a written trace.
TRACE_FORMAT = "obsgraph-episode-trace"
TRACE_VERSION = 1

#: Why an episode ended: the termination query stopped it, 3D-Mem chose an answering snapshot,
#: the step budget ran out, no option was left to explore, or the search goal was reached.
StopReason = Literal["termination", "snapshot", "budget", "no_options", "goal_reached"]
#: The accepted :data:`StopReason` values.
STOP_REASONS: tuple[str, ...] = get_args(StopReason)

#: What an action is: a move or the end of the episode.
ACTION_KINDS: tuple[str, ...] = ("move_to", "stop")


@dataclass(frozen=True, slots=True)
class QueryRecord:
    """One reasoner reply of a step.

    Attributes:
        query: the reasoner method (``"select_rooms"``, ``"check_termination"``, ...).
        model: the model that answered, or ``"offline"``.
        prompt_name: the prompt file, or None (offline).
        n_images: images the query was given.
        violations: how the reply broke the query's rules.
    """

    query: str
    model: str
    prompt_name: str | None
    n_images: int
    violations: tuple[str, ...] = ()

    @classmethod
    def from_query_trace(cls, trace: QueryTrace) -> QueryRecord:
        """The record of one reply's :class:`QueryTrace`."""
        return cls(trace.query, trace.model, trace.prompt_name, trace.n_images, tuple(trace.violations))


@dataclass(frozen=True, slots=True)
class LedgerDelta:
    """What an :class:`~obsgraph.reasoning.llm.Accounting` ledger recorded during one step.

    Attributes:
        calls: calls recorded.
        failed_calls: of those, calls that failed.
        images: images sent.
        input_tokens: prompt tokens.
        output_tokens: reply tokens.
        latency_s: seconds spent waiting for replies.
    """

    calls: int = 0
    failed_calls: int = 0
    images: int = 0
    input_tokens: int = 0
    output_tokens: int = 0
    latency_s: float = 0.0


def ledger_delta(before: AccountingSummary, after: AccountingSummary) -> LedgerDelta:
    """The difference of two summaries of one ledger (``after`` taken later)."""
    return LedgerDelta(
        calls=after.calls - before.calls,
        failed_calls=after.failed_calls - before.failed_calls,
        images=after.images - before.images,
        input_tokens=after.input_tokens - before.input_tokens,
        output_tokens=after.output_tokens - before.output_tokens,
        latency_s=after.latency_s - before.latency_s,
    )


@dataclass(frozen=True, slots=True)
class RetrievalSummary:
    """What retrieval returned at one step (ids as printed).

    Attributes:
        rooms: retrieved rooms, most relevant first (empty for 3D-Mem).
        classes: task-relevant classes.
        views: retrieved views (3D-Mem: the kept snapshots).
        objects: retrieved objects.
        notes: the retriever's notes (fallbacks, dropped ids).
    """

    rooms: tuple[str, ...] = ()
    classes: tuple[str, ...] = ()
    views: tuple[str, ...] = ()
    objects: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class TerminationRecord:
    """The termination decision of a step.

    Attributes:
        stop: whether the reasoner decided to stop.
        answer: its answer when stopping, else None.
        confidence: its confidence, in ``[0, 1]``.
        reason: why.
    """

    stop: bool
    answer: str | None
    confidence: float
    reason: str


@dataclass(frozen=True, slots=True)
class OptionRecord:
    """One exploration option offered at a step.

    Attributes:
        option_id: ``F2``, ``E1`` or ``V12``.
        kind: ``"frontier"``, ``"room_exploration"`` or ``"view_refinement"``.
        description: what the reasoner was told about it.
        n_images: pictures shown with it (the reasoner gets the first).
        target_xy: its precomputed target (world metres), or None for a refinement candidate.
    """

    option_id: str
    kind: str
    description: str
    n_images: int
    target_xy: tuple[float, float] | None


@dataclass(frozen=True, slots=True)
class ChoiceRecord:
    """The option chosen at a step and where it sends the agent.

    Attributes:
        option_id: the chosen option (or the goal object for a search that found it).
        kind: its kind, or ``"goal"`` when walking to a found search goal.
        reason: the reasoner's reason.
        target_xy: the navigation target (world metres).
        target_yaw: the heading to take there (radians).
        target_reason: how the target was obtained (precomputed, refinement strategy, fallback).
        refinement_strategy: for a view refinement, ``"closer"``, ``"wider"`` or
            ``"different_angle"``; else None.
        refinement_region: for a view refinement, the region described; else None.
        continued: whether it continues the previous step's choice.
    """

    option_id: str
    kind: str
    reason: str
    target_xy: tuple[float, float]
    target_yaw: float
    target_reason: str
    refinement_strategy: str | None = None
    refinement_region: str | None = None
    continued: bool = False


@dataclass(frozen=True, slots=True)
class ActionRecord:
    """The action of a step.

    Attributes:
        kind: ``"move_to"`` or ``"stop"``.
        x: the MoveTo target x (metres), or None for a stop.
        y: the MoveTo target y (metres), or None for a stop.
        yaw: the MoveTo heading (radians), or None.
        answer: the Stop answer, or None.
    """

    kind: str
    x: float | None = None
    y: float | None = None
    yaw: float | None = None
    answer: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in ACTION_KINDS:
            raise FormatError(f"an action kind is one of {ACTION_KINDS}, got {self.kind!r}")


@dataclass(frozen=True, slots=True)
class StepTrace:
    """Everything about one :meth:`~obsgraph.agent.loop.Agent.step`.

    Attributes:
        step: the step index (0 = the first observations).
        agent_xy: the agent's position when deciding (world metres).
        agent_yaw: its heading (radians).
        frame_indices: the frames integrated at this step.
        graph_rooms: rooms in the graph after the update.
        graph_views: views in the graph after the update.
        graph_objects: objects in the graph after the update.
        retrieval: what retrieval returned, or None when it was not asked (3D-Mem walking to its
            chosen snapshot).
        termination: the termination decision, or None when not asked (nothing retrieved, or
            3D-Mem, whose snapshot choice decides termination).
        activated_kinds: the option kinds whose activation rule held.
        options: the options offered.
        choice: the choice and its target, or None when the step stopped.
        action: the action taken.
        queries: the reasoner replies of the step (module docstring).
        ledger: the ledger delta of the step (module docstring).
        path_length_m: metres walked before this step.
        notes: what else happened (a failed previous move, a refinement that could not be
            resolved, a fallback).
        stop_reason: why the episode ended at this step, or None.
    """

    step: int
    agent_xy: tuple[float, float]
    agent_yaw: float
    frame_indices: tuple[int, ...]
    graph_rooms: int
    graph_views: int
    graph_objects: int
    retrieval: RetrievalSummary | None
    termination: TerminationRecord | None
    activated_kinds: tuple[str, ...]
    options: tuple[OptionRecord, ...]
    choice: ChoiceRecord | None
    action: ActionRecord
    queries: tuple[QueryRecord, ...]
    ledger: LedgerDelta
    path_length_m: float
    notes: tuple[str, ...] = ()
    stop_reason: StopReason | None = None

    @property
    def n_queries(self) -> int:
        """Reasoner replies of the step."""
        return len(self.queries)

    @property
    def n_query_images(self) -> int:
        """Images given to the reasoner's queries of the step."""
        return sum(q.n_images for q in self.queries)


@dataclass(frozen=True, slots=True)
class EpisodeTrace:
    """A whole episode: the task, every step, the answer and why it ended.

    Attributes:
        task_kind: the task's kind (``"eqa"``, ``"goat_object"``, ...).
        task_text: the question or goal.
        method: the agent's method (``"obsgraph"``, ``"3dmem"``, ``"E1"``, ``"E2"``).
        steps: the steps, in order.
        answer: the final answer (or goal object id), or None when the episode has not ended.
        stopped_by: why it ended, or None.
        path_length_m: metres walked.
        config: the agent's resolved configuration (plain data).
    """

    task_kind: str
    task_text: str
    method: str
    steps: tuple[StepTrace, ...]
    answer: str | None
    stopped_by: StopReason | None
    path_length_m: float
    config: dict[str, Any]

    @property
    def n_queries(self) -> int:
        """Reasoner replies over the episode."""
        return sum(s.n_queries for s in self.steps)

    @property
    def ledger_calls(self) -> int:
        """Ledger calls over the episode."""
        return sum(s.ledger.calls for s in self.steps)

    def to_json_dict(self) -> dict[str, Any]:
        """The trace as JSON-ready data ``{"format": "obsgraph-episode-trace", "version": 1, ...}``."""
        return {"format": TRACE_FORMAT, "version": TRACE_VERSION, **asdict(self)}

    def to_json(self, indent: int | None = 1) -> str:
        """The trace as JSON text."""
        return json.dumps(self.to_json_dict(), indent=indent)

    def write(self, path: str | Path) -> Path:
        """Write :meth:`to_json` to ``path`` (parent folders are created); returns the path."""
        target = Path(path)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(self.to_json())
        return target

    @classmethod
    def from_json(cls, text: str) -> EpisodeTrace:
        """Parse :meth:`to_json` output; raises :class:`FormatError` on anything else."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise FormatError(f"an episode trace must be JSON: {exc}") from exc
        if not isinstance(data, dict) or data.get("format") != TRACE_FORMAT or data.get("version") != TRACE_VERSION:
            raise FormatError(f"not an episode trace (expected format {TRACE_FORMAT!r}, version {TRACE_VERSION})")
        try:
            steps = tuple(_step_from_dict(s) for s in data["steps"])
            return cls(
                data["task_kind"],
                data["task_text"],
                data["method"],
                steps,
                data["answer"],
                data["stopped_by"],
                float(data["path_length_m"]),
                dict(data["config"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise FormatError(f"malformed episode trace: {exc!r}") from exc


def _xy(value: Any) -> tuple[float, float] | None:
    return None if value is None else (float(value[0]), float(value[1]))


def _step_from_dict(data: dict[str, Any]) -> StepTrace:
    termination = data["termination"]
    choice = data["choice"]
    return StepTrace(
        step=int(data["step"]),
        agent_xy=_xy(data["agent_xy"]),  # type: ignore[arg-type]  # a step's agent_xy is never null
        agent_yaw=float(data["agent_yaw"]),
        frame_indices=tuple(data["frame_indices"]),
        graph_rooms=int(data["graph_rooms"]),
        graph_views=int(data["graph_views"]),
        graph_objects=int(data["graph_objects"]),
        retrieval=None
        if data["retrieval"] is None
        else RetrievalSummary(**{k: tuple(v) for k, v in data["retrieval"].items()}),
        termination=None if termination is None else TerminationRecord(**termination),
        activated_kinds=tuple(data["activated_kinds"]),
        options=tuple(OptionRecord(**{**o, "target_xy": _xy(o["target_xy"])}) for o in data["options"]),
        choice=None if choice is None else ChoiceRecord(**{**choice, "target_xy": _xy(choice["target_xy"])}),
        action=ActionRecord(**data["action"]),
        queries=tuple(QueryRecord(**{**q, "violations": tuple(q["violations"])}) for q in data["queries"]),
        ledger=LedgerDelta(**data["ledger"]),
        path_length_m=float(data["path_length_m"]),
        notes=tuple(data["notes"]),
        stop_reason=data["stop_reason"],
    )
