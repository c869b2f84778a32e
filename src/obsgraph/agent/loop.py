"""The task-aware agent loop (paper §3, DESIGN §6–§7): observations in, one action out.

One :class:`Agent` runs every method; the methods are configurations (DESIGN §1.6,
:data:`METHODS`). Each :meth:`Agent.step`:

1. **Observe.** Integrates the step's frames (3 per step, 7 at the first, as the rig takes them)
   into the :class:`~obsgraph.exploration.occupancy.OccupancyGrid` and marks the agent.
2. **Update the graph.** Detects objects in every frame and calls
   :meth:`~obsgraph.graph.builder.GraphBuilder.update`, with the grid's free cells as the free
   space of the room segmentation and the agent's position for the view selector.
3. **Retrieve** (:class:`~obsgraph.retrieval.hierarchical.HierarchicalRetriever`, or 3D-Mem's
   :class:`~obsgraph.retrieval.baselines.ThreeDMemRetriever`) and turn the result into
   :class:`~obsgraph.reasoning.reasoner.Evidence`.
4. **Terminate?** ``check_termination`` on that evidence (its own query; not asked when nothing
   was retrieved). A stop ends the episode with the reasoner's answer.
5. **Options.** Updates the frontiers (new frontier views are rendered through the optional
   ``render_view`` callback; offline, frontiers without images are fine), computes the room
   exploration targets of the agent's room (the room of the room segmentation at the agent's
   position) when retrieval returned it, and builds the option set
   (:func:`~obsgraph.exploration.options.build_option_set`): frontiers always, room exploration
   when the agent's room was retrieved, view refinement when views were retrieved.
6. **Choose.** ``choose_exploration`` gets the options as reasoning records (one image each: the
   option's first), the previous choice's option id and the evidence; it never outputs
   coordinates. :func:`~obsgraph.exploration.options.resolve_choice` turns the choice into a
   target and the step returns ``MoveTo(x, y, yaw)``; the environment walks at most its step
   length (1 m) towards it.

**Current target.** The previous choice is passed to the reasoner, which keeps going only if it
picks the same option again: a frontier keeps its id across steps (the tracker matches it), so
the offline reasoner's continuation bonus applies; a refinement chosen again reuses the target
computed when it was first chosen (the viewpoint does not move while the agent walks to it).

**Failures never crash the loop.** A refinement that cannot be resolved (the segmenter finds no
region, no navigable viewpoint) falls back to the best-placed option with a precomputed target
(the previous choice, else the first frontier, else the first room exploration); a move the
environment refused (:meth:`Agent.report_failed_move`) excludes that option for the next step.
Both are noted in the step's trace.

**Budget.** After ``max_steps`` moves the agent stops with ``reasoner.answer`` on the last
evidence. With no option left (nothing to explore) it stops the same way; 3D-Mem, with no
frontier left, is still asked to choose among its snapshots (as its authors' loop asks the VLM
with whatever the prompt holds), and stops only when it chooses none.

**Search tasks (GOAT; hook, tested with EQA here).** ``check_termination`` returns the goal's
object id. The agent walks to the navigable point nearest that object's box (choice kind
``"goal"``) and stops once it is within ``goal_reach_distance_m`` of the box.

**Methods are presets.** The loop never compares method names: it reads the knobs of the
method's :class:`AgentPreset` in :data:`AGENT_PRESETS` (memory, retrieval, which options are
offered, the decision policy, which crops the evidence carries). That registry holds every
method of every benchmark: ObsGraph, 3D-Mem, E1 and E2 run here; ObsGraph, 3D-Mem, multi-frame,
blind and R1–R3 in EM-EQA (:attr:`AgentPreset.tasks`); a new method is one more entry
(:func:`register_agent_method`).

**3D-Mem** (``method="3dmem"``: snapshots, prefilter, the snapshot-or-frontier policy, crops
for searches): the builder should use the snapshot memory
(:func:`builder_config_for`), the retriever is 3D-Mem's prefilter, the options are frontiers
only, and when the reasoner implements
:class:`~obsgraph.reasoning.reasoner.ThreeDMemReasoner` its single ``choose_snapshot`` query
decides both (given the previous frontier, so the offline reasoner's persistence rule applies
to it as to ObsGraph's choices): a frontier is walked to; a snapshot chosen with an answer (a
question) or a goal object (a search) is a commitment, as in 3D-Mem's own loop: the agent walks to
the snapshot's observation point (questions) or to the object (searches) without further queries,
and stops there with the answer given at the choice; when the budget ends first, it stops with
that answer as a budget-out (3D-Mem counts an episode only when the snapshot is reached). Its
evidence has object crops for searches only (3D-Mem's GOAT prompt shows each snapshot's objects,
its A-EQA prompt none). **E1** never
activates room exploration; **E2** never activates view refinement.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Literal, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray

from obsgraph.agent.trace import (
    ActionRecord,
    ChoiceRecord,
    EpisodeTrace,
    LedgerDelta,
    OptionRecord,
    QueryRecord,
    RetrievalSummary,
    StepTrace,
    StopReason,
    TerminationRecord,
    ledger_delta,
)
from obsgraph.core.actions import MoveTo, Stop
from obsgraph.core.checks import check_choice, check_int, check_real, is_integer
from obsgraph.core.config import config_to_dict
from obsgraph.core.errors import ConfigError, FormatError, NavigationError, NodeNotFound
from obsgraph.core.geometry import Pose, heading_of
from obsgraph.core.ids import NodeId, room_id
from obsgraph.core.observation import Observation
from obsgraph.core.segmentation import Segmenter
from obsgraph.exploration.frontiers import FrontierConfig, FrontierTracker
from obsgraph.exploration.occupancy import CellState, OccupancyConfig, OccupancyGrid
from obsgraph.exploration.options import (
    ExplorationOption,
    NavigationTarget,
    OptionSet,
    OptionSetConfig,
    RoomContext,
    ViewData,
    build_option_set,
    resolve_choice,
)
from obsgraph.exploration.room_exploration import room_exploration_targets, room_mask_on_grid
from obsgraph.graph.builder import FreeSpaceMap, GraphBuilder, GraphBuilderConfig
from obsgraph.graph.scene_graph import SceneGraph
from obsgraph.perception.base import Detector
from obsgraph.reasoning import reasoner as reasoning
from obsgraph.reasoning.llm import Accounting, AccountingSummary
from obsgraph.reasoning.reasoner import Evidence, QueryTrace, Reasoner, Task, ThreeDMemReasoner
from obsgraph.retrieval.base import RetrievalResult, Retriever
from obsgraph.retrieval.baselines import NO_CROPS, VIEW_LAYER_ONLY, ThreeDMemRetrievalConfig, ThreeDMemRetriever
from obsgraph.retrieval.hierarchical import HierarchicalRetriever, RetrievalConfig

__all__ = [
    "AGENT_PRESETS",
    "RETRIEVERS",
    "METHODS",
    "MULTIFRAME_FRAMES",
    "AgentPreset",
    "Agent",
    "AgentConfig",
    "AgentDecision",
    "Method",
    "builder_config_for",
    "make_retriever",
    "method_preset",
    "methods_for",
    "register_agent_method",
]

#: The methods one agent runs: ObsGraph, the 3D-Mem baseline, and the exploration ablations E1
#: (no room exploration) and E2 (no view refinement).
Method = Literal["obsgraph", "3dmem", "E1", "E2"]
#: The built-in :data:`Method` values, in table order.
METHODS: tuple[Method, ...] = get_args(Method)
#: OpenEQA's multi-frame GPT-4V baseline gives the model 15 uniformly spaced frames.
MULTIFRAME_FRAMES = 15


#: The benchmarks a method runs in: ``"em-eqa"`` (answer from a recorded tour's memory,
#: :mod:`obsgraph.bench.em_eqa`) and ``"active"`` (this agent: A-EQA, GOAT, the demo).
MethodTask = Literal["em-eqa", "active"]


@dataclass(frozen=True, slots=True)
class AgentPreset:
    """What a method is, as knobs (module docstring): one entry of the one method registry,
    :data:`AGENT_PRESETS`, read by this agent and by the EM-EQA benchmark.

    Attributes:
        description: a few words for ``--help`` (the bench commands list every method with it).
        memory: ``"views"`` (ObsGraph's view layer), ``"snapshots"`` (3D-Mem's snapshot
            memory), the builder's view selector (:func:`builder_config_for`), or ``"none"`` for
            a method that reads no scene graph (EM-EQA's multi-frame and blind baselines).
        retrieval: a name in :data:`RETRIEVERS`: ``"hierarchical"`` (rooms → classes → views
            → objects) or ``"prefilter"`` (3D-Mem's class prefilter over snapshots)
            (:func:`make_retriever`).
        retrieval_config: the hierarchical retrieval's settings for this method (an ablation's,
            e.g. :data:`~obsgraph.retrieval.baselines.VIEW_LAYER_ONLY`); None: the defaults.
        evidence: where the answering model's evidence comes from: ``"graph"`` (retrieval over
            the memory), ``"frames"`` (uniform frames of the tour; EM-EQA only) or ``"blind"``
            (nothing; EM-EQA only).
        room_exploration: whether room exploration can be offered.
        view_refinement: whether view refinement can be offered.
        policy: ``"options"`` (a termination check, then a choice among the offered options) or
            ``"snapshot_or_frontier"`` (3D-Mem's one query that answers from a snapshot or picks
            a frontier, with a commitment to the chosen snapshot).
        crops: ``"retrieved"`` (the crops retrieval returns, as its config says) or
            ``"searches"`` (crops for search tasks only, as 3D-Mem's GOAT prompt).
        tasks: the benchmarks the method runs in (:data:`MethodTask`).
    """

    description: str
    memory: Literal["views", "snapshots", "none"] = "views"
    retrieval: str = "hierarchical"
    retrieval_config: RetrievalConfig | None = None
    evidence: Literal["graph", "frames", "blind"] = "graph"
    room_exploration: bool = True
    view_refinement: bool = True
    policy: Literal["options", "snapshot_or_frontier"] = "options"
    crops: Literal["retrieved", "searches"] = "retrieved"
    tasks: tuple[MethodTask, ...] = ("em-eqa", "active")

    def __post_init__(self) -> None:
        allowed = {
            "memory": ("views", "snapshots", "none"),
            "retrieval": tuple(RETRIEVERS),
            "evidence": ("graph", "frames", "blind"),
            "policy": ("options", "snapshot_or_frontier"),
            "crops": ("retrieved", "searches"),
        }
        for name, values in allowed.items():
            check_choice("AgentPreset", name, getattr(self, name), values)
        if not self.tasks or any(t not in get_args(MethodTask) for t in self.tasks):
            raise ConfigError(
                f"AgentPreset.tasks must be a non-empty subset of {get_args(MethodTask)}, got {self.tasks!r}"
            )
        if (self.evidence == "graph") != (self.memory != "none"):
            raise ConfigError(
                "AgentPreset: graph evidence needs a memory, frames and blind evidence take none "
                f"(memory {self.memory!r}, evidence {self.evidence!r})"
            )
        if self.evidence != "graph" and "active" in self.tasks:
            raise ConfigError(
                "AgentPreset: an active agent explores with a scene graph; frames and blind "
                "evidence are EM-EQA methods (tasks=('em-eqa',))"
            )


def _prefilter(config: AgentConfig, reasoner: Reasoner) -> Retriever:
    if not isinstance(reasoner, ThreeDMemReasoner):
        raise ConfigError(f"the {config.method} method needs a reasoner with prefilter_classes and choose_snapshot")
    return ThreeDMemRetriever(reasoner, config.threedmem_retrieval)


#: The retrieval methods, by the name an :class:`AgentPreset` gives: each makes the retriever of
#: an agent's configuration and reasoner. A new retrieval method is a
#: :class:`~obsgraph.retrieval.base.Retriever` and one entry here.
RETRIEVERS: dict[str, Callable[[AgentConfig, Reasoner], Retriever]] = {
    "hierarchical": lambda config, reasoner: HierarchicalRetriever(reasoner, config.retrieval),
    "prefilter": _prefilter,
}


#: The registry of methods: the only place that tells methods apart, for this agent and for the
#: EM-EQA benchmark (:mod:`obsgraph.bench.methods` reads it). Adding a method is one entry here
#: (or :func:`register_agent_method`).
AGENT_PRESETS: dict[str, AgentPreset] = {
    "obsgraph": AgentPreset("rooms, views and crops; frontiers, room exploration, view refinement"),
    "3dmem": AgentPreset(
        "3D-Mem's snapshots, prefilter and snapshot-or-frontier choice",
        memory="snapshots",
        retrieval="prefilter",
        room_exploration=False,
        view_refinement=False,
        policy="snapshot_or_frontier",
        crops="searches",
    ),
    "E1": AgentPreset("ObsGraph without room exploration", room_exploration=False, tasks=("active",)),
    "E2": AgentPreset("ObsGraph without view refinement", view_refinement=False, tasks=("active",)),
    "multiframe": AgentPreset(
        f"{MULTIFRAME_FRAMES} uniform frames of the tour", memory="none", evidence="frames", tasks=("em-eqa",)
    ),
    "blind": AgentPreset("the question alone", memory="none", evidence="blind", tasks=("em-eqa",)),
    "R1": AgentPreset(
        "ablation: view layer only (no room hierarchy)", retrieval_config=VIEW_LAYER_ONLY, tasks=("em-eqa",)
    ),
    "R2": AgentPreset("ablation: 3D-Mem's view selection in ObsGraph", memory="snapshots", tasks=("em-eqa",)),
    "R3": AgentPreset("ablation: no object crops", retrieval_config=NO_CROPS, tasks=("em-eqa",)),
}


def methods_for(task: MethodTask) -> tuple[str, ...]:
    """The registered methods that run in ``task`` (``"em-eqa"`` or ``"active"``), in registry
    order.

    >>> methods_for("active")[:4]
    ('obsgraph', '3dmem', 'E1', 'E2')
    """
    return tuple(name for name, preset in AGENT_PRESETS.items() if task in preset.tasks)


def register_agent_method(name: str, preset: AgentPreset) -> None:
    """Add a method to :data:`AGENT_PRESETS` (a name not taken yet)."""
    if not isinstance(name, str) or not name or name.lower() == "all" or name in AGENT_PRESETS:
        raise ConfigError(f"an agent method needs a new, non-empty name other than 'all', got {name!r}")
    if not isinstance(preset, AgentPreset):
        raise ConfigError(f"an agent method is an AgentPreset, got {type(preset).__name__}")
    AGENT_PRESETS[name] = preset


def _known_method(method: str, what: str) -> AgentPreset:
    preset = AGENT_PRESETS.get(method) if isinstance(method, str) else None
    if preset is None or "active" not in preset.tasks:
        raise ConfigError(f"{what} must be one of {methods_for('active')}, got {method!r}")
    return preset


#: Renders the rig camera at a pose (e.g. a frontier's view pose) for the options' pictures.
RenderView = Callable[[Pose], Observation]


@dataclass(frozen=True, slots=True)
class AgentConfig:
    """Settings of :class:`Agent` (strict: :func:`~obsgraph.core.config_from_dict`).

    Attributes:
        method: which method the loop runs: a name in :data:`AGENT_PRESETS`, whose knobs
            (:attr:`preset`) are all the loop reads of it.
        max_steps: the step budget: moves before the agent must answer.
        retrieval: ObsGraph's hierarchical retrieval (the "hierarchical" retrieval knob).
        threedmem_retrieval: 3D-Mem's prefilter (the "prefilter" retrieval knob).
        occupancy: the occupancy grid.
        frontiers: frontier extraction and tracking.
        options: the option set (room pictures, refinement presets).
        goal_reach_distance_m: a search stops within this distance of its goal's top-down box.
        target_reached_m: a target counts as reached within this distance of the agent.
        min_progress_m: a step that moves the agent less than this towards its target made no
            progress.
        snapshot_observe_distance_m: 3D-Mem walks to a chosen snapshot's observation point this
            far beyond its objects' extent (3D-Mem's A-EQA ``final_observe_distance``, 0.75 m).
    """

    method: str = "obsgraph"
    max_steps: int = 50
    retrieval: RetrievalConfig = field(default_factory=RetrievalConfig)
    threedmem_retrieval: ThreeDMemRetrievalConfig = field(default_factory=ThreeDMemRetrievalConfig)
    occupancy: OccupancyConfig = field(default_factory=OccupancyConfig)
    frontiers: FrontierConfig = field(default_factory=FrontierConfig)
    options: OptionSetConfig = field(default_factory=OptionSetConfig)
    goal_reach_distance_m: float = 1.0
    target_reached_m: float = 0.5
    min_progress_m: float = 0.05
    snapshot_observe_distance_m: float = 0.75

    def __post_init__(self) -> None:
        _known_method(self.method, "AgentConfig.method")
        check_int("AgentConfig", "max_steps", self.max_steps, at_least=0)
        for name in ("goal_reach_distance_m", "target_reached_m", "min_progress_m", "snapshot_observe_distance_m"):
            check_real("AgentConfig", name, getattr(self, name), low=0, low_open=True)

    @property
    def preset(self) -> AgentPreset:
        """The method's knobs (:data:`AGENT_PRESETS`)."""
        return AGENT_PRESETS[self.method]

    @property
    def offers_room_exploration(self) -> bool:
        """Whether room exploration can be activated (not for 3D-Mem and E1)."""
        return self.preset.room_exploration

    @property
    def offers_view_refinement(self) -> bool:
        """Whether view refinement can be activated (not for 3D-Mem and E2)."""
        return self.preset.view_refinement


def method_preset(method: Method, max_steps: int = 50) -> AgentConfig:
    """The default configuration of ``method`` with a step budget of ``max_steps`` (and the
    preset's retrieval settings when it has its own)."""
    preset = _known_method(method, "method")
    retrieval = RetrievalConfig() if preset.retrieval_config is None else preset.retrieval_config
    return AgentConfig(method=method, max_steps=max_steps, retrieval=retrieval)


def builder_config_for(method: Method, base: GraphBuilderConfig | None = None) -> GraphBuilderConfig:
    """The graph builder configuration ``method`` needs: ``base`` (default settings when None)
    with 3D-Mem's snapshot memory as the view selector for a method whose memory is
    ``"snapshots"``, ObsGraph's view layer otherwise."""
    preset = _known_method(method, "method")
    base = GraphBuilderConfig() if base is None else base
    return replace(base, view_selector="3dmem" if preset.memory == "snapshots" else "obsgraph")


def make_retriever(config: AgentConfig, reasoner: Reasoner) -> Retriever:
    """The retriever of ``config.method``'s retrieval knob (:data:`RETRIEVERS`): 3D-Mem's
    prefilter for ``"prefilter"`` (the reasoner must implement ``prefilter_classes``), ObsGraph's
    hierarchical retrieval for ``"hierarchical"``."""
    return RETRIEVERS[config.preset.retrieval](config, reasoner)


@dataclass(frozen=True, slots=True)
class AgentDecision:
    """What one :meth:`Agent.step` returns.

    Attributes:
        action: the action for the environment: :class:`MoveTo` or :class:`Stop`.
        step_trace: what happened at the step.
    """

    action: MoveTo | Stop
    step_trace: StepTrace


@dataclass(frozen=True, slots=True)
class _CurrentTarget:
    """The option being walked to and its resolved target."""

    option_id: str
    target: NavigationTarget


@dataclass(frozen=True, slots=True)
class _Commitment:
    """3D-Mem's chosen snapshot, walked to without further queries.

    Attributes:
        snapshot_id: the chosen snapshot.
        answer: the answer given with the choice (a question) or the goal object (a search).
        reason: the reasoner's reason.
        target_xy: the snapshot's observation point (questions; searches walk to the object).
        target_yaw: the heading there, towards the snapshot's objects.
    """

    snapshot_id: str
    answer: str
    reason: str
    target_xy: tuple[float, float]
    target_yaw: float


class Agent:
    """The task-aware loop (module docstring); components are injected by the composition root.

    Args:
        config: the method and its settings.
        reasoner: answers every query (an LLM reasoner or the offline reasoner).
        detector: finds objects in each frame (e.g. the oracle detector).
        builder: the scene-graph builder (fresh; :meth:`reset` needs one per episode — pass a
            new agent or builder for each).
        retriever: :class:`HierarchicalRetriever` (ObsGraph, E1, E2) or
            :class:`ThreeDMemRetriever` (3D-Mem); see :func:`make_retriever`.
        segmenter: gives the region mask of a view refinement; None disables resolving
            refinements (they fall back, see the module docstring).
        render_view: renders a camera pose (frontier views); None: frontiers have no image.
        accounting: the ledger of the reasoner's LLM client, for the per-step cost; None: zeros.

    Raises:
        ConfigError: the retriever does not match ``config.method``.
    """

    def __init__(
        self,
        config: AgentConfig,
        reasoner: Reasoner,
        detector: Detector,
        builder: GraphBuilder,
        retriever: Retriever,
        segmenter: Segmenter | None = None,
        render_view: RenderView | None = None,
        accounting: Accounting | None = None,
    ) -> None:
        if not isinstance(config, AgentConfig):
            raise ConfigError(f"config must be an AgentConfig, got {type(config).__name__}")
        if not isinstance(retriever, Retriever):
            raise ConfigError(f"retriever must have a retrieve(task, graph) method, got {type(retriever).__name__}")
        self.config = config
        self._reasoner = reasoner
        self._detector = detector
        self._builder = builder
        self._retriever = retriever
        self._segmenter = segmenter
        self._render_view = render_view
        self._accounting = accounting
        self._task: Task | None = None
        self._grid: OccupancyGrid | None = None
        self._tracker = FrontierTracker(config.frontiers)
        self._frames: dict[int, Observation] = {}
        self._steps: list[StepTrace] = []
        self._step = 0
        self._max_steps = config.max_steps
        self._current: _CurrentTarget | None = None
        self._commitment: _Commitment | None = None
        self._excluded: set[str] = set()
        self._spent: set[str] = set()
        self._pending_notes: list[str] = []
        self._last_xy: NDArray[np.float64] | None = None
        self._walked_m = 0.0
        self._answer: str | None = None
        self._stopped_by: StopReason | None = None

    # ----------------------------------------------------------------------------- reads

    @property
    def graph(self) -> SceneGraph:
        """The current scene graph."""
        return self._builder.graph

    @property
    def builder(self) -> GraphBuilder:
        """The graph builder (for saving the graph)."""
        return self._builder

    @property
    def occupancy(self) -> OccupancyGrid:
        """The occupancy grid of the episode; raises :class:`FormatError` before :meth:`reset`."""
        if self._grid is None:
            raise FormatError("the agent has no occupancy grid before reset()")
        return self._grid

    @property
    def steps(self) -> tuple[StepTrace, ...]:
        """The step traces so far."""
        return tuple(self._steps)

    @property
    def is_done(self) -> bool:
        """Whether the agent has stopped."""
        return self._stopped_by is not None

    def find_frame(self, frame_index: int) -> Observation | None:
        """The observation of ``frame_index`` seen in this episode, or None."""
        return self._frames.get(frame_index)

    def trace(self) -> EpisodeTrace:
        """The episode trace so far; raises :class:`FormatError` before :meth:`reset`."""
        task = self._get_task()
        return EpisodeTrace(
            task_kind=task.kind,
            task_text=task.text,
            method=self.config.method,
            steps=tuple(self._steps),
            answer=self._answer,
            stopped_by=self._stopped_by,
            path_length_m=self._walked_m,
            config={**config_to_dict(self.config), "max_steps": self._max_steps},
        )

    # ----------------------------------------------------------------------------- loop

    def reset(self, task: Task, bounds_xy: tuple[float, float, float, float], max_steps: int | None = None) -> None:
        """Start an episode on ``task`` in the world extent ``bounds_xy`` (``(xmin, ymin, xmax,
        ymax)``, metres) with a budget of ``max_steps`` moves (the config's when None).

        Raises:
            FormatError: ``task`` is not a :class:`Task`, or the bounds are malformed.
            ConfigError: a negative budget, or the builder already holds frames.
        """
        _check_task(task, max_steps)
        if self._builder.graph.n_frames_seen:
            raise ConfigError("the graph builder already holds frames: give each episode a fresh builder")
        self._grid = OccupancyGrid(bounds_xy, self.config.occupancy)
        self._tracker = FrontierTracker(self.config.frontiers)
        self._frames = {}
        self._start_task(task, max_steps)

    def next_task(self, task: Task, max_steps: int | None = None) -> None:
        """Start the next task of a multi-task episode (GOAT) with the memory kept: the scene
        graph, the occupancy grid, the frontiers and the frames seen stay; the step count, the
        trace, the current target, the answer and the walked length start afresh (give
        :meth:`step` a ``path_length_m`` counted from this call). The agent need not have
        stopped.

        Raises:
            FormatError: called before :meth:`reset`, or ``task`` is not a :class:`Task`.
            ConfigError: a negative budget.
        """
        self._get_task()
        _check_task(task, max_steps)
        self._start_task(task, max_steps)

    def _start_task(self, task: Task, max_steps: int | None) -> None:
        self._task = task
        self._steps = []
        self._step = 0
        self._max_steps = self.config.max_steps if max_steps is None else max_steps
        self._current = None
        self._commitment = None
        self._excluded = set()
        self._spent = set()
        self._pending_notes = []
        self._last_xy = None
        self._walked_m = 0.0
        self._answer = None
        self._stopped_by = None

    def report_failed_move(self, message: str) -> None:
        """Tell the agent its last MoveTo was refused (a :class:`NavigationError` of the
        environment): the option it was walking to is excluded at the next step."""
        if self._current is not None:
            self._excluded.add(self._current.option_id)
            self._current = None
        self._pending_notes.append(f"the previous move failed: {message}")

    def step(
        self, observations: Sequence[Observation], agent_pose: Pose, path_length_m: float | None = None
    ) -> AgentDecision:
        """One step of the loop (module docstring).

        Args:
            observations: the frames taken at this step (may be empty after a failed move).
            agent_pose: the rig's base pose (or any pose whose heading is the agent's).
            path_length_m: metres walked so far as the environment measured them; by default the
                sum of straight-line moves between the positions the agent was given.

        Raises:
            FormatError: called before :meth:`reset` or after the agent stopped, or malformed
                inputs.
        """
        task = self._get_task()
        if self.is_done:
            raise FormatError("the agent has stopped; call reset() for a new episode")
        if not isinstance(agent_pose, Pose):
            raise FormatError(f"agent_pose must be a Pose, got {type(agent_pose).__name__}")
        agent_xy = np.asarray(agent_pose.translation[:2], dtype=np.float64)
        agent_yaw = heading_of(agent_pose)
        notes = self._pending_notes
        self._pending_notes = []
        self._check_progress(agent_xy, notes)
        self._account_path(agent_xy, path_length_m)
        before = self._accounting.summary() if self._accounting is not None else None
        observations = tuple(observations)
        state = _StepState(observations, agent_xy, agent_yaw, notes, before)
        queries = state.queries
        self._observe(observations, agent_xy)
        graph = self._builder.graph
        if self._commitment is not None:
            return self._walk_to_snapshot(task, graph, agent_xy, state)
        retrieval = self._retriever.retrieve(task, graph)
        queries.extend(e for e in retrieval.trace if isinstance(e, QueryTrace))
        evidence = retrieval.evidence(graph, self._include_crops(task))
        state.summary = _retrieval_summary(retrieval)

        snapshot_policy = self.config.preset.policy == "snapshot_or_frontier"
        if not snapshot_policy and not retrieval.is_empty:
            decision = self._reasoner.check_termination(task, evidence)
            queries.extend(t for t in (decision.trace,) if t is not None)
            state.termination = TerminationRecord(decision.stop, decision.answer, decision.confidence, decision.reason)
            if decision.stop and decision.answer:
                if not task.is_search:
                    return self._finish(Stop(decision.answer), "termination", state)
                goal = self._goal_target(graph, decision.answer, agent_xy, decision.reason)
                if goal is None:
                    return self._finish(Stop(decision.answer), "goal_reached", state)
                return self._move(goal, state)

        if self._step >= self._max_steps:
            return self._answer_and_stop("budget", task, evidence, state)

        option_set = self._option_set(retrieval, graph, agent_xy, agent_yaw, notes)
        usable = tuple(o for o in option_set.options if o.option_id not in self._spent)
        offered = tuple(o for o in usable if o.option_id not in self._excluded) or usable
        self._excluded = set()
        state.activated = tuple(option_set.activated_kinds)
        state.options = tuple(_option_record(o) for o in offered)
        snapshots_only = snapshot_policy and bool(evidence.views)
        if not offered and not snapshots_only:
            return self._answer_and_stop("no_options", task, evidence, state)

        if snapshot_policy and isinstance(self._reasoner, ThreeDMemReasoner):
            snapshot = self._reasoner.choose_snapshot(
                task,
                evidence.views,
                [_reasoning_option(o) for o in offered],
                current_view=observations[-1].rgb if observations else None,
                objects=evidence.objects,
                previous_option_id=self._previous_option_id(offered),
            )
            queries.extend(t for t in (snapshot.trace,) if t is not None)
            if snapshot.kind == "snapshot":
                answer = snapshot.object_id if task.is_search else snapshot.answer
                if answer:
                    self._commitment = self._commit(graph, snapshot.option_id, answer, snapshot.reason, task, agent_xy)
                    return self._walk_to_snapshot(task, graph, agent_xy, state)
                notes.append(f"snapshot {snapshot.option_id} was chosen without an answer: exploring on")
                if not offered:
                    return self._answer_and_stop("no_options", task, evidence, state)
                chosen_id, reason, refinement = offered[0].option_id, "no frontier was chosen", None
            else:
                chosen_id, reason, refinement = snapshot.option_id, snapshot.reason, None
        else:
            previous = self._previous_option_id(offered)
            choice = self._reasoner.choose_exploration(
                task,
                [_reasoning_option(o) for o in offered],
                _context(graph, agent_xy, self._builder),
                previous_option_id=previous,
                evidence=None if retrieval.is_empty else evidence,
            )
            queries.extend(t for t in (choice.trace,) if t is not None)
            chosen_id, reason, refinement = choice.option_id, choice.reason, choice.refinement

        try:
            chosen = self._resolve(option_set, offered, chosen_id, refinement, reason, notes)
        except NavigationError as exc:
            notes.append(f"no offered option can be reached ({exc}): answering now")
            return self._answer_and_stop("no_options", task, evidence, state)
        return self._move(chosen, state)

    # ----------------------------------------------------------------------------- steps

    def _include_crops(self, task: Task) -> bool:
        """Whether evidence carries object crops: ObsGraph's retrieval setting; 3D-Mem's prompt has
        crops for searches only (its GOAT prompt shows each snapshot object; its A-EQA prompt none)."""
        if self.config.preset.crops == "searches":
            return task.is_search
        return self.config.retrieval.include_crops

    def _get_task(self) -> Task:
        if self._task is None:
            raise FormatError("call Agent.reset(task, bounds_xy) before stepping")
        return self._task

    def _check_progress(self, agent_xy: NDArray[np.float64], notes: list[str]) -> None:
        """Retire a refinement whose viewpoint was reached or that made no progress (it is not
        offered again), and skip for one step any other option that made no progress."""
        current = self._current
        if current is None or self._last_xy is None:
            return
        target = np.array([current.target.x, current.target.y])
        reached = float(np.hypot(*(agent_xy - target))) <= self.config.target_reached_m
        stuck = float(np.hypot(*(agent_xy - self._last_xy))) < self.config.min_progress_m
        if current.target.kind == "view_refinement" and (reached or stuck):
            self._spent.add(current.option_id)
            self._current = None
            why = "its viewpoint was reached" if reached else "the agent could not get closer to its viewpoint"
            notes.append(f"refinement {current.option_id} is done: {why}")
        elif stuck:
            self._excluded.add(current.option_id)
            self._current = None
            notes.append(f"no progress towards {current.option_id}: not offered at this step")

    def _account_path(self, agent_xy: NDArray[np.float64], path_length_m: float | None) -> None:
        if path_length_m is not None:
            if not (isinstance(path_length_m, (int, float)) and math.isfinite(path_length_m) and path_length_m >= 0):
                raise FormatError(f"path_length_m must be a non-negative number, got {path_length_m!r}")
            self._walked_m = float(path_length_m)
        elif self._last_xy is not None:
            self._walked_m += float(np.hypot(*(agent_xy - self._last_xy)))
        self._last_xy = agent_xy

    def _observe(self, observations: tuple[Observation, ...], agent_xy: NDArray[np.float64]) -> None:
        grid = self.occupancy
        for observation in observations:
            if not isinstance(observation, Observation):
                raise FormatError(f"observations must be Observation records, got {type(observation).__name__}")
            grid.integrate(observation, agent_xy=agent_xy)
            self._frames[observation.frame_index] = observation
        grid.mark_agent(agent_xy)
        if not observations:
            return
        detections = [self._detector.detect(o) for o in observations]
        free = FreeSpaceMap(np.array(grid.state == CellState.FREE), grid.origin_xy, grid.config.cell_size_m)
        self._builder.update(observations, detections, free_space=free, agent_xy=agent_xy)

    def _view_data(self, graph: SceneGraph, view: NodeId) -> ViewData | None:
        node = graph.get_view(view)
        frame = self._frames.get(node.frame_index)
        if frame is None:
            return None
        labels = tuple(graph.get_object(o).label for o in node.object_ids)
        return ViewData(view, frame, labels)

    def _agent_room(
        self, retrieval: RetrievalResult, graph: SceneGraph, agent_xy: NDArray[np.float64]
    ) -> RoomContext | None:
        segmentation = graph.room_segmentation
        index = self._builder.room_layer.room_at(agent_xy)
        if index is None or segmentation is None or not graph.has_node(room_id(index)):
            return None
        room = graph.get_room(room_id(index))
        if room.id not in retrieval.rooms:
            return None
        mask = room_mask_on_grid(self.occupancy, segmentation, room.region_label)
        targets = room_exploration_targets(self.occupancy, mask, agent_xy, self.config.options.room_exploration)
        views = tuple(v for v in (self._view_data(graph, view.id) for view in graph.views_of_room(room.id)) if v)
        labels = tuple(dict.fromkeys(o.label for o in graph.objects_of_room(room.id)))
        return RoomContext(room.id, room.name, mask, targets, views, labels)

    def _option_set(
        self,
        retrieval: RetrievalResult,
        graph: SceneGraph,
        agent_xy: NDArray[np.float64],
        agent_yaw: float,
        notes: list[str],
    ) -> OptionSet:
        grid = self.occupancy
        frontiers = self._tracker.update(grid, agent_xy, self._step)
        if self._render_view is not None:
            for frontier in frontiers:
                if not frontier.has_image:
                    view = self._render_view(frontier.view_pose)
                    self._tracker.attach_image(frontier.id, view.rgb, view.instance_ids)
        frontiers = list(self._tracker.frontiers)
        rooms: tuple[NodeId, ...] = ()
        agent_room = None
        views: list[ViewData] = []
        if self.config.offers_room_exploration:
            rooms = retrieval.rooms
            agent_room = self._agent_room(retrieval, graph, agent_xy)
        if self.config.offers_view_refinement:
            for view_id in retrieval.views:
                data = self._view_data(graph, view_id)
                if data is None:
                    notes.append(f"{view_id} has no stored frame: not offered for refinement")
                else:
                    views.append(data)
        return build_option_set(frontiers, rooms, agent_room, views, grid, agent_xy, agent_yaw, self.config.options)

    def _previous_option_id(self, offered: Sequence[ExplorationOption]) -> str | None:
        frontier = self._tracker.find_previous_choice()
        if frontier is not None and any(o.option_id == frontier.name for o in offered):
            return frontier.name
        if self._current is not None and any(o.option_id == self._current.option_id for o in offered):
            return self._current.option_id
        return None

    def _resolve(
        self,
        option_set: OptionSet,
        offered: Sequence[ExplorationOption],
        chosen_id: str,
        refinement: reasoning.RefinementRequest | None,
        reason: str,
        notes: list[str],
    ) -> ChoiceRecord:
        """The chosen option's target, or a fallback's when it cannot be resolved."""
        continued = self._current is not None and self._current.option_id == chosen_id
        option = next((o for o in offered if o.option_id == chosen_id), None)
        target: NavigationTarget | None = None
        if option is None:
            notes.append(f"the reasoner chose {chosen_id!r}, which is not an offered option")
        elif continued and option.kind == "view_refinement" and self._current is not None:
            target = self._current.target
        else:
            try:
                target = resolve_choice(
                    option_set, chosen_id, refinement, self._segmenter, self.occupancy, self.config.options
                )
            except (NavigationError, FormatError, ConfigError, NodeNotFound) as exc:
                notes.append(f"{chosen_id} could not be resolved ({exc}): falling back")
        if target is None:
            fallback = self._fallback(offered)
            if fallback is None:
                raise NavigationError(
                    f"no option with a target to fall back on (offered: {[o.option_id for o in offered]})"
                )
            x, y, yaw = fallback.get_target()
            target = NavigationTarget(
                x,
                y,
                yaw,
                fallback.option_id,
                fallback.kind,
                f"fallback to {fallback.option_id}: {chosen_id} could not be resolved",
            )
            continued = self._current is not None and self._current.option_id == fallback.option_id
        self._current = _CurrentTarget(target.option_id, target)
        if target.kind == "frontier":
            self._tracker.mark_chosen(int(target.option_id[1:]))
        return ChoiceRecord(
            option_id=target.option_id,
            kind=target.kind,
            reason=reason,
            target_xy=(target.x, target.y),
            target_yaw=target.yaw,
            target_reason=target.reason,
            refinement_strategy=None if target.refinement is None else target.refinement.strategy,
            refinement_region=None
            if refinement is None or target.kind != "view_refinement"
            else refinement.region_description,
            continued=continued,
        )

    def _fallback(self, offered: Sequence[ExplorationOption]) -> ExplorationOption | None:
        movable = [o for o in offered if o.has_target]
        if self._current is not None:
            same = next((o for o in movable if o.option_id == self._current.option_id), None)
            if same is not None:
                return same
        frontiers = [o for o in movable if o.kind == "frontier"]
        return (frontiers or movable)[0] if frontiers or movable else None

    def _goal_target(
        self, graph: SceneGraph, object_text: str, agent_xy: NDArray[np.float64], reason: str
    ) -> ChoiceRecord | None:
        """For a found search goal: None when the agent is close enough to stop, else where to walk.

        The goal is approached, not just seen: the target is the navigable cell of the agent's
        island nearest the object's top-down box, facing the object, and the agent stops once its
        distance to that box is at most ``goal_reach_distance_m`` (or, when no navigable cell is
        that close, once it stands on the nearest one)."""
        try:
            obj = graph.get_object(reasoning.normalise_id(object_text))
        except (NodeNotFound, FormatError):
            return None
        lo = np.asarray(obj.bbox_min[:2], dtype=np.float64)
        hi = np.asarray(obj.bbox_max[:2], dtype=np.float64)

        def box_distance(xy: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.hypot(*np.maximum(np.maximum(lo - xy, xy - hi), 0.0).T)

        if float(box_distance(agent_xy[None])[0]) <= self.config.goal_reach_distance_m:
            return None
        cells = np.argwhere(self.occupancy.navigable_island(agent_xy))
        if len(cells) == 0:
            return None
        points = self.occupancy.cell_to_world(cells)
        nearest = int(np.argmin(box_distance(points)))
        x, y = (float(c) for c in points[nearest])
        if math.hypot(x - agent_xy[0], y - agent_xy[1]) <= self.config.target_reached_m:
            return None
        centre = (lo + hi) / 2.0
        self._current = None
        return ChoiceRecord(
            object_text,
            "goal",
            reason,
            (x, y),
            math.atan2(centre[1] - y, centre[0] - x),
            f"the navigable point nearest {object_text} ({obj.label})",
        )

    def _commit(
        self, graph: SceneGraph, snapshot_id: str, answer: str, reason: str, task: Task, agent_xy: NDArray[np.float64]
    ) -> _Commitment:
        """3D-Mem's target for a chosen snapshot: for a question, its observation point (3D-Mem's
        ``get_proper_observe_point`` / ``get_proper_snapshot_observation_point``): a navigable
        cell of the agent's island ``snapshot_observe_distance_m`` beyond the cluster's extent from
        the centre of the snapshot's objects, on the side the snapshot was taken from (the
        nearest such cell to where it was taken); where it was taken when no cell fits. For a
        search the object itself is approached (:meth:`_goal_target`)."""
        view = graph.get_view(reasoning.normalise_id(snapshot_id))
        camera_xy = np.asarray(view.world_T_cam.translation[:2], dtype=np.float64)
        members = view.represented_object_ids or view.object_ids
        if task.is_search or not members:
            return _Commitment(snapshot_id, answer, reason, (float(camera_xy[0]), float(camera_xy[1])), 0.0)
        boxes = [graph.get_object(o) for o in members]
        centres = np.array([(np.asarray(b.bbox_min[:2]) + np.asarray(b.bbox_max[:2])) / 2.0 for b in boxes])
        centre = centres.mean(axis=0)
        distance = self.config.snapshot_observe_distance_m + float(np.max(np.hypot(*(centres - centre).T)))
        target = camera_xy
        cells = np.argwhere(self.occupancy.navigable_island(agent_xy))
        if len(cells):
            points = self.occupancy.cell_to_world(cells)
            ring = np.abs(np.hypot(*(points - centre).T) - distance) <= self.occupancy.config.cell_size_m
            if ring.any():
                candidates = points[ring]
                target = candidates[int(np.argmin(np.hypot(*(candidates - camera_xy).T)))]
        yaw = math.atan2(centre[1] - target[1], centre[0] - target[0])
        return _Commitment(snapshot_id, answer, reason, (float(target[0]), float(target[1])), yaw)

    def _walk_to_snapshot(
        self, task: Task, graph: SceneGraph, agent_xy: NDArray[np.float64], state: _StepState
    ) -> AgentDecision:
        """A step towards 3D-Mem's committed snapshot (no queries): stop with its answer on
        arrival, or at the budget (a budget-out: 3D-Mem counts only arrivals)."""
        commitment = self._commitment
        assert commitment is not None
        if task.is_search:
            goal = self._goal_target(graph, commitment.answer, agent_xy, commitment.reason)
            if goal is None:
                return self._finish(Stop(commitment.answer), "goal_reached", state)
        else:
            x, y = commitment.target_xy
            if math.hypot(x - agent_xy[0], y - agent_xy[1]) <= self.config.target_reached_m:
                return self._finish(Stop(commitment.answer), "snapshot", state)
            goal = ChoiceRecord(
                commitment.snapshot_id,
                "snapshot",
                commitment.reason,
                commitment.target_xy,
                commitment.target_yaw,
                f"the observation point of {commitment.snapshot_id}",
                continued=bool(
                    self._steps and self._steps[-1].choice is not None and self._steps[-1].choice.kind == "snapshot"
                ),
            )
        if self._step >= self._max_steps:
            state.notes.append(f"the budget ended before {commitment.snapshot_id} was reached")
            return self._finish(Stop(commitment.answer), "budget", state)
        return self._move(goal, state)

    # ----------------------------------------------------------------------------- endings

    def _answer_and_stop(self, why: StopReason, task: Task, evidence: Evidence, state: _StepState) -> AgentDecision:
        answer = self._reasoner.answer(task, evidence)
        state.queries.extend(t for t in (answer.trace,) if t is not None)
        return self._finish(Stop(answer.text), why, state)

    def _finish(self, action: Stop, why: StopReason, state: _StepState) -> AgentDecision:
        self._answer = action.answer
        self._stopped_by = why
        return self._record(action, ActionRecord("stop", answer=action.answer), why, state, None)

    def _move(self, choice: ChoiceRecord, state: _StepState) -> AgentDecision:
        action = MoveTo(choice.target_xy[0], choice.target_xy[1], choice.target_yaw)
        record = ActionRecord("move_to", action.x, action.y, action.yaw)
        decision = self._record(action, record, None, state, choice)
        self._step += 1
        return decision

    def _record(
        self,
        action: MoveTo | Stop,
        record: ActionRecord,
        why: StopReason | None,
        state: _StepState,
        choice: ChoiceRecord | None,
    ) -> AgentDecision:
        ledger = LedgerDelta()
        if self._accounting is not None and state.before is not None:
            ledger = ledger_delta(state.before, self._accounting.summary())
        graph_summary = self._builder.graph.summary()
        trace = StepTrace(
            step=self._step,
            agent_xy=(float(state.agent_xy[0]), float(state.agent_xy[1])),
            agent_yaw=float(state.agent_yaw),
            frame_indices=tuple(o.frame_index for o in state.observations),
            graph_rooms=graph_summary.rooms,
            graph_views=graph_summary.views,
            graph_objects=graph_summary.objects,
            retrieval=state.summary,
            termination=state.termination,
            activated_kinds=state.activated,
            options=state.options,
            choice=choice,
            action=record,
            queries=tuple(QueryRecord.from_query_trace(q) for q in state.queries),
            ledger=ledger,
            path_length_m=self._walked_m,
            notes=tuple(state.notes),
            stop_reason=why,
        )
        self._steps.append(trace)
        return AgentDecision(action, trace)


@dataclass(slots=True)
class _StepState:
    """What one :meth:`Agent.step` has gathered so far, for the step's trace record."""

    observations: tuple[Observation, ...]
    agent_xy: NDArray[np.float64]
    agent_yaw: float
    notes: list[str]
    before: AccountingSummary | None
    queries: list[QueryTrace] = field(default_factory=list)
    summary: RetrievalSummary | None = None
    termination: TerminationRecord | None = None
    activated: tuple[str, ...] = ()
    options: tuple[OptionRecord, ...] = ()


# --------------------------------------------------------------------------------- helpers


def _check_task(task: object, max_steps: object) -> None:
    if not isinstance(task, Task):
        raise FormatError(f"task must be a Task, got {type(task).__name__}")
    if max_steps is not None and (not is_integer(max_steps) or max_steps < 0):
        raise ConfigError(f"max_steps must be a non-negative integer, got {max_steps!r}")


def _retrieval_summary(retrieval: RetrievalResult) -> RetrievalSummary:
    notes = tuple(e.text for e in retrieval.trace if not isinstance(e, QueryTrace) and hasattr(e, "text"))
    rooms = retrieval.rooms
    return RetrievalSummary(
        rooms=tuple(str(r) for r in rooms),
        classes=tuple(retrieval.classes),
        views=tuple(str(v) for v in retrieval.views),
        objects=tuple(str(o) for o in retrieval.objects),
        notes=notes,
    )


def _option_record(option: ExplorationOption) -> OptionRecord:
    return OptionRecord(option.option_id, option.kind, option.description, len(option.images), option.target_xy)


def _reasoning_option(option: ExplorationOption) -> reasoning.ExplorationOption:
    """The reasoning layer's record of an option: its first picture only (with its instance ids
    when the frames carry them)."""
    image = np.array(option.images[0]) if option.images else None
    ids = option.image_instance_ids[0] if image is not None and option.image_instance_ids else None
    return reasoning.ExplorationOption(
        option.option_id,
        option.kind,
        option.description,
        image,
        option.labels,
        None if ids is None else np.asarray(ids, dtype=np.int32),
    )


def _context(graph: SceneGraph, agent_xy: ArrayLike, builder: GraphBuilder) -> str:
    """What is known so far, in words (no coordinates)."""
    summary = graph.summary()
    index = builder.room_layer.room_at(agent_xy)
    where = ""
    if index is not None and graph.has_node(room_id(index)):
        room = graph.get_room(room_id(index))
        where = f" The agent is in {room.id} ({room.name})."
    return (
        f"Memory holds {summary.rooms} rooms, {summary.views} views and {summary.objects} objects "
        f"from {summary.frames_seen} frames.{where}"
    )
