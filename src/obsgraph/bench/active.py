"""A-EQA and GOAT on the embedded suite: active episodes for every agent method, resumably.

**Suite.** For house seeds ``seed .. seed + houses − 1`` (:class:`ActiveSuiteConfig`) the house is
generated and an :class:`~obsgraph.envs.embedded.env.EmbeddedEnv` opened with the suite's rig. Every
method (:data:`~obsgraph.agent.loop.METHODS`: ``obsgraph``, ``3dmem`` with its snapshot memory,
frontier-only exploration and single-choice prompting, ``E1`` without room exploration, ``E2``
without view refinement) runs the same :class:`~obsgraph.agent.loop.Agent` with the same oracle
perception (:func:`~obsgraph.bench.embedded_oracle.embedded_perception`) and the same reasoner,
composed by :func:`make_embedded_agent` (also used by ``obsgraph demo``).

**A-EQA** (:class:`AEQARunner`). The questions of a house are those of
:func:`~obsgraph.envs.embedded.questions.generate_questions` (``questions_per_house``,
``question_seed``) that have evidence (a "no" answer has nowhere to walk to, so it is left out).

- *Start*: a seeded random navigable cell of the largest connected region inside a room that holds
  none of the evidence (so exploration is needed), facing a random heading; the seed is
  ``(start_seed, house seed, question position)``. A house with one room draws from every cell.
- *Reference path length* ``l``: the geodesic (smoothed shortest path) from the start to the
  nearest *evidence point*: a navigable cell of the largest region whose centre lies within
  ``evidence_radius_m`` (1.5 m) of an evidence object's box (:func:`goal_view_points`), at least
  one navigation cell.
- *Score*: ``judge="exact"`` gives LLM-Match mark 5 (exact answer) or 1, ``"llm-match"`` the
  reasoner's judge mark; ``"auto"`` is LLM-Match with an LLM ledger, else exact. LLM-Match and
  LLM-SPL come from :func:`~obsgraph.bench.metrics.aggregate_aeqa`. An episode that ends on its
  budget is a *budget-out*, for every method: it is scored, as in 3D-Mem's protocol, with the
  blind answer (the reasoner asked with no evidence; offline that is "unknown", so mark 1 until
  the blind answer has priors) and ``p = ∞`` (SPL 0); summaries count budget-outs per method.

**GOAT** (:class:`GOATRunner`). One episode per house of ``subtasks_per_episode`` subtasks, kinds
cycling object → description → image, each on an object of another category, drawn with
``(goal_seed, house seed)`` from objects at least ``min_goal_size_m`` across:

- *object*: the category (``"sofa"``); any instance of it is a goal;
- *description*: ``"the red lamp in the bedroom"`` from the ground truth, only for an object that
  no other object of its category, colour and room matches; that object is the goal;
- *image*: a goal view rendered with :meth:`~obsgraph.envs.embedded.env.EmbeddedEnv.render_view`
  from a view point of the object, facing its centre, kept when the object covers at least
  :data:`MIN_GOAL_IMAGE_FRACTION` of the image (task kind ``goat_image`` with ``goal_image``).

The episode starts at the env's default start; the memory (graph, occupancy, frontiers) is kept
across subtasks (:meth:`~obsgraph.agent.loop.Agent.next_task`), each subtask starting where the
previous ended. *View points* of a goal: :func:`goal_view_points` with ``view_radius_m`` (1 m);
success is a final grid-geodesic distance to the nearest view point of any goal instance below
``success_distance_m`` (1 m, 3D-Mem); SPL uses ``l`` = the geodesic from the subtask's start to the
nearest view point (:func:`~obsgraph.bench.metrics.aggregate_goat`).

Offline, the reasoner's eyes for searches are :class:`GoalOracleAnswerer`: it knows each subtask's
goal instances by the task text and names the graph object whose crop shows one.

**Results** (:class:`AEQAResult`, :class:`GOATSubtaskResult`): one JSON file per question or
subtask and method in ``<run>/<method>/`` (atomic, checksummed writes: a damaged or edited record
is moved aside and run again, see :mod:`obsgraph.bench.results`), the agent's
:class:`~obsgraph.agent.trace.EpisodeTrace` of it (per step: the options, the choice and why, the
queries, images and tokens, the path) in ``<run>/<method>/traces/``, the resolved config in
``<run>/config.json``. A re-run skips what is stored; a GOAT episode is stored subtask by subtask
but, since memory carries over, an episode missing any subtask is run again from its start.
Summaries (:func:`summarise_aeqa`, :func:`summarise_goat`) report, besides the scores, steps, path
length, images per VLM query (images over the reasoner queries that carried any) and reasoner
queries and ledger LLM calls per agent step.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from obsgraph.agent.loop import AGENT_PRESETS, METHODS, Agent, AgentConfig, Method, builder_config_for, make_retriever
from obsgraph.agent.trace import EpisodeTrace
from obsgraph.bench.datasets import GOATKind
from obsgraph.bench.em_eqa import DEVELOPMENT_SEED, ReasonerFactory
from obsgraph.bench.embedded_oracle import (
    EmbeddedPerception,
    EmbeddedPerceptionConfig,
    OracleVisualAnswerer,
    RoomClassifierKind,
    check_room_classifier_kind,
    embedded_perception,
)
from obsgraph.bench.episode import EpisodeResult, continue_episode
from obsgraph.bench.metrics import (
    AEQAOutcome,
    GOATMetricsConfig,
    PairedComparison,
    SubtaskOutcome,
    aggregate_aeqa,
    aggregate_goat,
    bootstrap_ci,
    goat_spl,
    goat_success,
)
from obsgraph.bench.parallel import Workers, run_houses
from obsgraph.bench.results import (
    JudgeKind,
    ResultStore,
    aligned_table,
    atomic_write_text,
    format_vs_reference,
    paired_against_reference,
    scores_by_id,
)
from obsgraph.core.config import config_from_dict, config_to_dict
from obsgraph.core.errors import ConfigError, FormatError, NodeNotFound
from obsgraph.core.geometry import Pose, base_pose
from obsgraph.core.observation import Observation
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import GroundTruthObject, House, HouseConfig, generate_house
from obsgraph.envs.embedded.navigation import NavGrid
from obsgraph.envs.embedded.questions import EmbeddedQuestion, QuestionConfig, exact_match, generate_questions
from obsgraph.envs.embedded.render import RenderConfig
from obsgraph.graph.builder import GraphBuilder
from obsgraph.perception.embedders import ColorHistogramEmbedder
from obsgraph.reasoning.llm import Accounting
from obsgraph.reasoning.reasoner import Evidence, Reasoner, Task, VisualAnswer, normalise_id

__all__ = [
    "MIN_GOAL_IMAGE_FRACTION",
    "OBJECT_VOXEL_SIZE_M",
    "AEQAConfig",
    "AEQAEpisodeSpec",
    "AEQAMethodSummary",
    "AEQAResult",
    "AEQARunner",
    "ActiveSuiteConfig",
    "GOATConfig",
    "GOATEpisodeSpec",
    "GOATMethodSummary",
    "GOATRunner",
    "GOATSubtaskResult",
    "GOATSubtaskSpec",
    "GoalOracleAnswerer",
    "aeqa_episodes",
    "aeqa_questions",
    "format_aeqa_table",
    "format_goat_table",
    "goal_view_points",
    "goat_episode",
    "make_embedded_agent",
    "nearest_goal_distance_m",
    "summarise_aeqa",
    "summarise_goat",
    "write_active_summary",
]

#: Voxel edge of the object layer for small rig frames (as ``obsgraph build``'s default).
OBJECT_VOXEL_SIZE_M = 0.025
#: The share of a goal image the goal object must cover.
MIN_GOAL_IMAGE_FRACTION = 0.05
#: Goal-view candidates tried per image goal.
_GOAL_VIEW_TRIES = 8
#: A crop shows a goal when the goal covers at least this share of its object pixels (those not
#: of walls, floors and other background; a best crop is padded, so around a small object the
#: wall behind it can fill most of the crop) and this many pixels.
_CROP_GOAL_FRACTION = 0.25
_CROP_GOAL_PIXELS = 12

#: The stop reason of an episode or subtask that ran out of steps (a budget-out).
_BUDGET_STOP = "budget"

_GOAT_TASK_KIND: dict[str, str] = {"object": "goat_object", "description": "goat_description", "image": "goat_image"}
_GOAT_CYCLE: tuple[GOATKind, ...] = ("object", "description", "image")


# --- configuration -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ActiveSuiteConfig:
    """The embedded houses, the rig and the budget shared by A-EQA and GOAT.

    Attributes:
        houses: number of houses.
        seed: the first house seed.
        n_rooms: rooms per house (None: the generator's seeded draw).
        object_density: the generator's object density.
        rig_width: rig image width (pixels). The default, 320 × 240, keeps a step (render 3
            views, update the graph, retrieve, decide) near a second on a CPU; views are then
            given at their own size, so object crops add focus but not pixels (the EM-EQA suite,
            which builds one graph per house, uses 640 × 480 for that).
        rig_height: rig image height (pixels).
        renderer: ``"auto"``, ``"mujoco"`` or ``"numpy"``.
        max_steps: the agent's move budget per episode (per subtask for GOAT).
        room_classifier: where the room layer's types come from: ``"minilm"`` (the detected
            labels, as a real system's; the default) or ``"oracle"`` (ground truth, an ablation;
            :mod:`~obsgraph.bench.embedded_oracle`).
    """

    houses: int = 10
    seed: int = DEVELOPMENT_SEED
    n_rooms: int | None = None
    object_density: float = 1.0
    rig_width: int = 320
    rig_height: int = 240
    renderer: Literal["auto", "mujoco", "numpy"] = "auto"
    max_steps: int = 50
    room_classifier: RoomClassifierKind = "minilm"

    def __post_init__(self) -> None:
        check_room_classifier_kind(self.room_classifier, "ActiveSuiteConfig")
        if self.houses < 1 or self.seed < 0 or self.max_steps < 1:
            raise ConfigError(f"houses and max_steps must be >= 1 and seed >= 0, got {self.houses}, "
                              f"{self.max_steps}, {self.seed}")
        if self.renderer not in ("auto", "mujoco", "numpy"):
            raise ConfigError(f"renderer must be 'auto', 'mujoco' or 'numpy', got {self.renderer!r}")
        self.env_config
        self.house_config

    @property
    def house_config(self) -> HouseConfig:
        """The house generator's settings."""
        return HouseConfig(n_rooms=self.n_rooms, object_density=self.object_density)

    @property
    def env_config(self) -> EmbeddedEnvConfig:
        """The environment's settings (rig size and renderer)."""
        return EmbeddedEnvConfig(rig=RigConfig(width=self.rig_width, height=self.rig_height),
                                 render=RenderConfig(backend=self.renderer))

    @property
    def house_seeds(self) -> tuple[int, ...]:
        """The house seeds, ascending."""
        return tuple(range(self.seed, self.seed + self.houses))

    @property
    def perception_config(self) -> EmbeddedPerceptionConfig:
        """The oracle perception's settings (the room classifier)."""
        return EmbeddedPerceptionConfig(room_classifier=self.room_classifier)


def _check_methods(methods: Sequence[str]) -> None:
    if not methods:
        raise ConfigError("a run needs at least one method")
    unknown = [m for m in methods if m not in AGENT_PRESETS]
    if unknown or len(set(methods)) != len(methods):
        raise ConfigError(f"methods must be distinct names among {tuple(AGENT_PRESETS)}, got {tuple(methods)}")


@dataclass(frozen=True, slots=True)
class AEQAConfig:
    """An A-EQA run (written resolved to ``<run>/config.json``).

    Attributes:
        methods: agent methods, in table order.
        suite: houses, rig and budget.
        questions_per_house: questions generated per house (those without evidence are dropped).
        question_seed: the question generator's seed.
        start_seed: seed of the start draws.
        evidence_radius_m: evidence points lie within this distance of an evidence object's box.
        judge: ``"auto"``, ``"exact"`` or ``"llm-match"`` (module doc).
        reasoner: the reasoner's identity (``"offline"``, or the model, server and prompts digest of
            :func:`~obsgraph.cli.bench.backend_identity`), compared when a run resumes.
        progress: show a progress bar.
    """

    methods: tuple[Method, ...] = tuple(METHODS)  # type: ignore[assignment]
    suite: ActiveSuiteConfig = field(default_factory=ActiveSuiteConfig)
    questions_per_house: int = 5
    question_seed: int = 0
    start_seed: int = 0
    evidence_radius_m: float = 1.5
    judge: JudgeKind = "auto"
    reasoner: str = "offline"
    progress: bool = True

    def __post_init__(self) -> None:
        _check_methods(self.methods)
        if self.questions_per_house < 1 or self.question_seed < 0 or self.start_seed < 0:
            raise ConfigError("questions_per_house must be >= 1, question_seed and start_seed >= 0")
        if not (math.isfinite(self.evidence_radius_m) and self.evidence_radius_m > 0):
            raise ConfigError(f"evidence_radius_m must be positive, got {self.evidence_radius_m}")
        if self.judge not in ("auto", "exact", "llm-match"):
            raise ConfigError(f"judge must be 'auto', 'exact' or 'llm-match', got {self.judge!r}")


@dataclass(frozen=True, slots=True)
class GOATConfig:
    """A GOAT run (written resolved to ``<run>/config.json``).

    Attributes:
        methods: agent methods, in table order.
        suite: houses, rig and budget (``max_steps`` per subtask).
        subtasks_per_episode: subtasks of each house's episode (fewer when the house offers fewer).
        goal_seed: seed of the goal draws.
        view_radius_m: view points lie within this distance of a goal object's box.
        success_distance_m: a subtask succeeds below this distance to a view point.
        min_goal_size_m: goal objects are at least this wide or deep.
        reasoner: a description of the reasoner.
        progress: show a progress bar.
    """

    methods: tuple[Method, ...] = tuple(METHODS)  # type: ignore[assignment]
    suite: ActiveSuiteConfig = field(default_factory=ActiveSuiteConfig)
    subtasks_per_episode: int = 3
    goal_seed: int = 0
    view_radius_m: float = 1.0
    success_distance_m: float = 1.0
    min_goal_size_m: float = 0.3
    reasoner: str = "offline"
    progress: bool = True

    def __post_init__(self) -> None:
        _check_methods(self.methods)
        if self.subtasks_per_episode < 1 or self.goal_seed < 0:
            raise ConfigError(f"subtasks_per_episode must be >= 1 and goal_seed >= 0, got "
                              f"{self.subtasks_per_episode}, {self.goal_seed}")
        for name in ("view_radius_m", "min_goal_size_m"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ConfigError(f"{name} must be positive, got {getattr(self, name)}")
        GOATMetricsConfig(self.success_distance_m)


def _resolved(config: AEQAConfig | GOATConfig) -> dict[str, Any]:
    document = config_to_dict(config)
    document["methods"] = list(config.methods)
    document["method_configs"] = {m: config_to_dict(AgentConfig(method=m, max_steps=config.suite.max_steps))
                                  for m in config.methods}
    return document


# --- geometry of goals ---------------------------------------------------------------------------


def goal_view_points(nav: NavGrid, boxes_xy: NDArray[np.float64], radius_m: float) -> NDArray[np.float64]:
    """The cell centres of ``nav``'s largest connected region within ``radius_m`` of any of the
    ``(M, 4)`` boxes ``(xmin, ymin, xmax, ymax)`` (world metres), ``(N, 2)``; when none is that
    close, the one cell of the region nearest the first box's centre.

    Raises:
        FormatError: ``boxes_xy`` is not a non-empty ``(M, 4)`` array.
    """
    boxes = np.asarray(boxes_xy, dtype=np.float64)
    if boxes.ndim != 2 or boxes.shape[1] != 4 or len(boxes) == 0:
        raise FormatError(f"boxes_xy must be a non-empty (M, 4) array, got shape {boxes.shape}")
    centres = nav.cell_to_world(np.argwhere(nav.largest_component_mask))
    x, y = centres[:, None, 0], centres[:, None, 1]
    dx = np.maximum(np.maximum(boxes[None, :, 0] - x, x - boxes[None, :, 2]), 0.0)
    dy = np.maximum(np.maximum(boxes[None, :, 1] - y, y - boxes[None, :, 3]), 0.0)
    near = (np.hypot(dx, dy) <= radius_m).any(axis=1)
    if near.any():
        return centres[near]
    centre = (boxes[0, :2] + boxes[0, 2:]) / 2.0
    return nav.snap_to_largest_component(centre)[None, :]


def nearest_goal_distance_m(
    nav: NavGrid, from_xy: NDArray[np.float64], points_xy: NDArray[np.float64], smooth: bool = False
) -> tuple[float, NDArray[np.float64]]:
    """The geodesic distance from ``from_xy`` to the nearest of ``points_xy`` ``(N, 2)`` and that
    point: grid distances (:meth:`NavGrid.distance_field`, up to ~8 % long), or with ``smooth``
    the smoothed shortest path to the grid-nearest point. ``inf`` when none is reachable."""
    field_m = nav.distance_field(from_xy)
    cells = nav.world_to_cell(points_xy)
    distances = field_m[cells[:, 0], cells[:, 1]]
    nearest = int(np.argmin(distances))
    point = np.asarray(points_xy[nearest], dtype=np.float64)
    if not math.isfinite(float(distances[nearest])):
        return math.inf, point
    return (nav.geodesic_distance(from_xy, point) if smooth else float(distances[nearest])), point


def _bounds(house: House) -> tuple[float, float, float, float]:
    xmin, ymin, xmax, ymax = (float(v) for v in house.bounds_xy)
    return xmin, ymin, xmax, ymax


def _boxes_of(objects: Sequence[GroundTruthObject]) -> NDArray[np.float64]:
    return np.array([[o.bbox_min[0], o.bbox_min[1], o.bbox_max[0], o.bbox_max[1]] for o in objects])


# --- composition ---------------------------------------------------------------------------------


def make_embedded_agent(
    env: EmbeddedEnv,
    method: Method,
    max_steps: int,
    reasoner: Reasoner,
    perception: EmbeddedPerception,
    accounting: Accounting | None = None,
) -> Agent:
    """An :class:`Agent` of ``method`` for ``env``'s house with a fresh graph builder: oracle
    detector, room classifier and segmenter from ``perception``, colour-histogram crop
    embeddings, the object layer at :data:`OBJECT_VOXEL_SIZE_M`, frontier pictures rendered by
    ``env``."""
    agent_config = AgentConfig(method=method, max_steps=max_steps)
    builder_config = builder_config_for(method)
    builder = GraphBuilder(
        config_from_dict(type(builder_config), {"view_selector": builder_config.view_selector,
                                                "objects": {"voxel_size_m": OBJECT_VOXEL_SIZE_M}}),
        room_classifier=perception.room_classifier, embed_crops=ColorHistogramEmbedder().embed_crops,
    )
    return Agent(agent_config, reasoner, perception.detector, builder, make_retriever(agent_config, reasoner),
                 perception.segmenter, render_view=env.render_pose, accounting=accounting)


@dataclass(frozen=True, slots=True)
class _Cost:
    """Reasoner queries, images and ledger calls of a trace."""

    n_queries: int
    n_image_queries: int
    n_images: int
    llm_calls: int

    @classmethod
    def of(cls, trace: EpisodeTrace) -> _Cost:
        queries = [q for s in trace.steps for q in s.queries]
        return cls(len(queries), sum(q.n_images > 0 for q in queries), sum(q.n_images for q in queries),
                   trace.ledger_calls)


# --- A-EQA ---------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class AEQAEpisodeSpec:
    """One A-EQA episode.

    Attributes:
        question: the embedded question (with evidence).
        start_xy: the start position (world metres, navigable).
        start_yaw: the start heading (radians).
        reference_path_length_m: ``l``, the geodesic from the start to the nearest evidence point.
    """

    question: EmbeddedQuestion
    start_xy: tuple[float, float]
    start_yaw: float
    reference_path_length_m: float

    @property
    def start_pose(self) -> Pose:
        """The start as a base pose."""
        return base_pose(np.array(self.start_xy), self.start_yaw)


def aeqa_questions(house: House, config: AEQAConfig) -> tuple[EmbeddedQuestion, ...]:
    """The generated questions of ``house`` under ``config`` (all of them, with or without evidence)."""
    return tuple(generate_questions(house, n=config.questions_per_house, seed=config.question_seed,
                                    config=QuestionConfig()))


def aeqa_episodes(house: House, nav: NavGrid, questions: Sequence[EmbeddedQuestion],
                  config: AEQAConfig) -> tuple[AEQAEpisodeSpec, ...]:
    """The A-EQA episodes of ``house`` (module doc): of ``questions`` (:func:`aeqa_questions`)
    those with evidence, seeded starts in rooms without evidence, reference lengths to the
    nearest evidence point."""
    table = {o.instance_id: o for o in house.ground_truth().objects}
    cells = nav.cell_to_world(np.argwhere(nav.largest_component_mask))
    in_room = [room.contains(cells) for room in house.rooms]
    specs = []
    for position, question in enumerate(questions):
        if not question.evidence:
            continue
        evidence = [table[i] for i in question.evidence]
        rooms = {o.room_index for o in evidence}
        elsewhere = np.any([in_room[r.index] for r in house.rooms if r.index not in rooms], axis=0) if len(
            rooms) < len(house.rooms) else np.ones(len(cells), dtype=bool)
        candidates = cells[elsewhere] if np.any(elsewhere) else cells
        rng = np.random.default_rng((config.start_seed, house.seed, position))
        start = candidates[int(rng.integers(len(candidates)))]
        yaw = float(rng.uniform(-math.pi, math.pi))
        points = goal_view_points(nav, _boxes_of(evidence), config.evidence_radius_m)
        length, _ = nearest_goal_distance_m(nav, start, points, smooth=True)
        if not math.isfinite(length):
            continue
        specs.append(AEQAEpisodeSpec(question, (float(start[0]), float(start[1])), yaw,
                                     max(length, nav.cell_size_m)))
    return tuple(specs)


@dataclass(frozen=True, slots=True)
class AEQAResult:
    """One A-EQA episode under one method.

    Attributes:
        question_id: the question's id (``"1003-004"``).
        method: the agent method.
        scene: the house seed.
        question: the question text.
        category: its OpenEQA category.
        kind: its template.
        answer: the agent's answer, or None when it gave none.
        scored_answer: the answer that was scored: the agent's, or for a budget-out the blind
            answer (the reasoner asked with no evidence, as 3D-Mem's protocol scores an episode
            that ends on its budget).
        reference: the reference answer.
        judge: ``"exact"`` or ``"llm-match"``.
        raw_score: the LLM-Match mark, 1–5.
        correct: the exact judge's verdict, or None under LLM-Match.
        reference_path_length_m: ``l`` (metres).
        agent_path_length_m: metres walked.
        start_xy: the start (world metres).
        steps: agent steps.
        stopped_by: why the episode ended, or None (loop guard).
        move_failures: moves the environment refused.
        agent_error: the error that ended the episode inside the agent, or None.
        n_queries: reasoner queries.
        n_image_queries: queries that carried images.
        n_images: images over all queries.
        llm_calls: ledger LLM calls (0 offline).
        latency_s: wall-clock seconds of the episode.
    """

    question_id: str
    method: str
    scene: str
    question: str
    category: str
    kind: str
    answer: str | None
    scored_answer: str | None
    reference: str
    judge: str
    raw_score: int
    correct: bool | None
    reference_path_length_m: float
    agent_path_length_m: float
    start_xy: tuple[float, float]
    steps: int
    stopped_by: str | None
    move_failures: int
    agent_error: str | None
    n_queries: int
    n_image_queries: int
    n_images: int
    llm_calls: int
    latency_s: float

    @property
    def answered(self) -> bool:
        """Whether the agent gave an answer before its budget ended."""
        return bool(self.answer and self.answer.strip()) and not self.budget_out

    @property
    def budget_out(self) -> bool:
        """Whether the episode ended on the step budget."""
        return self.stopped_by == _BUDGET_STOP

    def outcome(self) -> AEQAOutcome:
        """The metrics record (``p = ∞`` when unanswered or out of budget: SPL 0)."""
        return AEQAOutcome(self.question_id, self.category, self.raw_score, self.reference_path_length_m,
                           self.agent_path_length_m if self.answered else math.inf)


class _Store:
    """Per-episode JSON records of one run folder on top of :class:`ResultStore`'s layout, written
    and read through it (checksummed; a damaged or edited record runs again)."""

    def __init__(self, root: str | Path) -> None:
        self.results = ResultStore(root)

    def has(self, method: str, item_id: str) -> bool:
        return self.results.has(method, item_id)

    def write(self, method: str, item_id: str, record: object) -> Path:
        return self.results.write_record(method, item_id, config_to_dict(record))

    def write_trace(self, method: str, item_id: str, trace: EpisodeTrace) -> Path:
        """Write an episode's trace beside its record, as ``<method>/traces/<item_id>.json``."""
        path = self.results.path_of(method, item_id).parent / "traces" / f"{item_id}.json"
        atomic_write_text(path, trace.to_json())
        return path

    def read_all(self, method: str, cls: type) -> tuple[Any, ...]:
        def parse(data: dict[str, Any]) -> Any:
            try:
                return config_from_dict(cls, data)
            except ConfigError as exc:
                raise FormatError(f"malformed {cls.__name__}: {exc}") from exc

        return self.results.read_records(method, parse)


@dataclass(frozen=True, slots=True)
class _HouseRun:
    """A house's environment, perception and reasoner for one runner."""

    house: House
    env: EmbeddedEnv
    perception: EmbeddedPerception
    reasoner: Reasoner


class AEQARunner:
    """Runs an :class:`AEQAConfig` into a run folder, resumably (module doc).

    Args:
        config: the run.
        out: the run folder.
        make_reasoner: builds a house's reasoner from its visual answerer.
        ledger: the LLM ledger when the reasoner calls an LLM.
    """

    def __init__(self, config: AEQAConfig, out: str | Path, make_reasoner: ReasonerFactory,
                 ledger: Accounting | None = None) -> None:
        self.config = config
        self.store = _Store(out)
        self._make_reasoner = make_reasoner
        self._ledger = ledger
        self._houses: dict[int, tuple[House, tuple[EmbeddedQuestion, ...], tuple[AEQAEpisodeSpec, ...]]] = {}

    def __repr__(self) -> str:
        return f"AEQARunner({self.store.results.root}, methods={list(self.config.methods)})"

    @property
    def judge(self) -> Literal["exact", "llm-match"]:
        """The judge in use (``"auto"`` resolved)."""
        if self.config.judge != "auto":
            return self.config.judge
        return "llm-match" if self._ledger is not None else "exact"

    def run(self, workers: Workers = Workers(), rebuild: Callable[[], AEQARunner] | None = None) -> int:
        """Run every episode not stored yet; returns how many ran now (the folder is claimed
        while it runs: :meth:`~obsgraph.bench.results.ResultStore.lock`). Houses run where
        ``workers`` says, a parallel run on the runners ``rebuild`` makes (:mod:`obsgraph.bench.parallel`)."""
        with self.store.results.lock():
            self.store.results.write_config({**_resolved(self.config), "judge_resolved": self.judge})
            houses = [(str(seed), n) for seed in self.config.suite.house_seeds if (n := len(self._pending(seed)[2]))]
            with tqdm(total=sum(n for _, n in houses), desc="a-eqa", unit="episode",
                      disable=not self.config.progress) as bar:
                return run_houses([h for h, _ in houses], self, workers, rebuild, bar)

    def run_house(self, house: str, bar: tqdm | None = None) -> int:
        """Run the house's episodes not stored yet (the seed as a string; the folder must be
        claimed by this run); returns how many ran."""
        spec, questions, pending = self._pending(int(house))
        if not pending:
            return 0
        suite = self.config.suite
        with EmbeddedEnv(spec, suite.env_config) as env:
            perception = embedded_perception(spec, questions, suite.perception_config)
            reasoner = self._make_reasoner(perception.visual_answerer)
            run = _HouseRun(spec, env, perception, reasoner)
            for episode, method in pending:
                self.store.write(method, episode.question.question_id, self._episode(run, episode, method))
                if bar is not None:
                    bar.update(1)
        return len(pending)

    def _pending(self, seed: int) -> tuple[House, tuple[EmbeddedQuestion, ...], list[tuple[AEQAEpisodeSpec, Method]]]:
        house, questions, specs = self._episodes(seed)
        return house, questions, [(s, m) for s in specs for m in self.config.methods
                                  if not self.store.has(m, s.question.question_id)]

    def _episodes(self, seed: int) -> tuple[House, tuple[EmbeddedQuestion, ...], tuple[AEQAEpisodeSpec, ...]]:
        """A house, its questions and episodes, made once per runner (counting what is pending
        and running the house both need them)."""
        if seed not in self._houses:
            suite = self.config.suite
            house = generate_house(seed, suite.house_config)
            nav = NavGrid.from_footprints(house.obstacle_footprints(), house.bounds_xy, suite.env_config.navigation)
            questions = aeqa_questions(house, self.config)
            self._houses[seed] = (house, questions, tuple(aeqa_episodes(house, nav, questions, self.config)))
        return self._houses[seed]

    def results(self) -> dict[str, tuple[AEQAResult, ...]]:
        """The stored results by method, in table order."""
        return {m: self.store.read_all(m, AEQAResult) for m in self.config.methods}

    def _episode(self, run: _HouseRun, spec: AEQAEpisodeSpec, method: Method) -> AEQAResult:
        started = time.perf_counter()
        budget = self.config.suite.max_steps
        agent = make_embedded_agent(run.env, method, budget, run.reasoner, run.perception, self._ledger)
        question = spec.question
        agent.reset(Task("eqa", question.text), _bounds(run.house), budget)
        outcome = continue_episode(run.env, agent, run.env.reset(spec.start_pose), budget)
        self.store.write_trace(method, question.question_id, outcome.trace)
        answer = outcome.trace.answer
        scored = answer
        if outcome.trace.stopped_by == _BUDGET_STOP:
            scored = run.reasoner.answer(Task("eqa", question.text), Evidence()).text
        if self.judge == "exact":
            correct: bool | None = exact_match(scored or None, question)
            raw = 5 if correct else 1
        else:
            correct = None
            raw = (run.reasoner.judge(question.text, question.answer, scored, question.extra_answers).score
                   if scored and scored.strip() else 1)
        cost = _Cost.of(outcome.trace)
        return AEQAResult(
            question_id=question.question_id, method=method, scene=str(run.house.seed), question=question.text,
            category=question.category, kind=question.kind, answer=answer, scored_answer=scored,
            reference=question.answer,
            judge=self.judge, raw_score=raw, correct=correct,
            reference_path_length_m=spec.reference_path_length_m, agent_path_length_m=outcome.path_length_m,
            start_xy=spec.start_xy, steps=outcome.steps, stopped_by=outcome.trace.stopped_by,
            move_failures=len(outcome.move_failures), agent_error=outcome.agent_error, n_queries=cost.n_queries,
            n_image_queries=cost.n_image_queries,
            n_images=cost.n_images, llm_calls=cost.llm_calls, latency_s=time.perf_counter() - started,
        )


# --- GOAT ----------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, eq=False)
class GOATSubtaskSpec:
    """One GOAT subtask.

    Attributes:
        index: its position in the episode.
        kind: ``"object"``, ``"description"`` or ``"image"``.
        text: the task text (category, description, or what to find in the goal image).
        goal_instance_ids: the instances that count as found.
        view_points_xy: ``(N, 2)`` view points of those instances (world metres).
        goal_image: ``(H, W, 3)`` uint8 goal view (image subtasks), else None.
    """

    index: int
    kind: GOATKind
    text: str
    goal_instance_ids: tuple[int, ...]
    view_points_xy: NDArray[np.float64]
    goal_image: NDArray[np.uint8] | None = None

    @property
    def task(self) -> Task:
        """The agent's task."""
        return Task(_GOAT_TASK_KIND[self.kind], self.text, self.goal_image)  # type: ignore[arg-type]


@dataclass(frozen=True, slots=True)
class GOATEpisodeSpec:
    """A house's GOAT episode: its subtasks, in order, from the env's default start."""

    house_seed: int
    subtasks: tuple[GOATSubtaskSpec, ...]


def _goal_image(env: EmbeddedEnv, target: GroundTruthObject, points: NDArray[np.float64],
                rng: np.random.Generator) -> NDArray[np.uint8] | None:
    centre = (np.asarray(target.bbox_min) + np.asarray(target.bbox_max)) / 2.0
    height_m = env.config.rig.height_m
    for index in rng.permutation(len(points))[:_GOAL_VIEW_TRIES]:
        xy = points[index]
        offset = centre[:2] - xy
        tilt_deg = math.degrees(math.atan2(centre[2] - height_m, max(float(np.hypot(*offset)), 1e-3)))
        view = env.render_view(xy, math.atan2(offset[1], offset[0]), float(np.clip(tilt_deg, -80.0, 80.0)))
        covered = 0.0 if view.instance_ids is None else float(np.mean(view.instance_ids == target.instance_id))
        if covered >= MIN_GOAL_IMAGE_FRACTION:
            return view.rgb
    return None


def goat_episode(house: House, env: EmbeddedEnv, config: GOATConfig) -> GOATEpisodeSpec:
    """The GOAT episode of ``house`` (module doc); goal images are rendered with ``env`` (reset
    the env afterwards). Deterministic in ``(goal_seed, house seed)``."""
    objects = house.ground_truth().objects
    rng = np.random.default_rng((config.goal_seed, house.seed))
    sizes = np.array([max(o.bbox_max[0] - o.bbox_min[0], o.bbox_max[1] - o.bbox_min[1]) for o in objects])
    eligible = [objects[i] for i in rng.permutation(len(objects)) if sizes[i] >= config.min_goal_size_m]
    used: set[str] = set()
    subtasks: list[GOATSubtaskSpec] = []
    for slot in range(config.subtasks_per_episode):
        kind = _GOAT_CYCLE[slot % len(_GOAT_CYCLE)]
        for target in eligible:
            if target.category in used:
                continue
            spec = _subtask(len(subtasks), kind, target, objects, env, config, rng)
            if spec is not None:
                subtasks.append(spec)
                used.add(target.category)
                break
    return GOATEpisodeSpec(house.seed, tuple(subtasks))


def _subtask(index: int, kind: GOATKind, target: GroundTruthObject, objects: Sequence[GroundTruthObject],
             env: EmbeddedEnv, config: GOATConfig, rng: np.random.Generator) -> GOATSubtaskSpec | None:
    if kind == "object":
        goals = [o for o in objects if o.category == target.category]
        points = goal_view_points(env.nav, _boxes_of(goals), config.view_radius_m)
        return GOATSubtaskSpec(index, kind, target.category, tuple(o.instance_id for o in goals), points)
    points = goal_view_points(env.nav, _boxes_of([target]), config.view_radius_m)
    if kind == "description":
        twins = [o for o in objects if (o.category, o.colour, o.room_index)
                 == (target.category, target.colour, target.room_index)]
        if len(twins) > 1:
            return None
        text = f"the {target.colour} {target.category} in the {target.room_name}"
        return GOATSubtaskSpec(index, kind, text, (target.instance_id,), points)
    image = _goal_image(env, target, points, rng)
    if image is None:
        return None
    text = f"the object at the centre of goal image {index + 1}"
    return GOATSubtaskSpec(index, kind, text, (target.instance_id,), points, image)


class GoalOracleAnswerer:
    """The offline reasoner's eyes for GOAT: for a search task it names the first evidence
    object whose crop shows one of the task's goal instances (at least 25 % of the crop's object
    pixels, those not of ``background`` instances, and 12 pixels), with confidence 1; other tasks, and
    what a picture shows (:meth:`describe_image`), go to ``fallback`` (or cannot be told). Asked
    what an image goal shows, it gives the category of the instance at the goal image's centre
    (the goal; the oracle reads the category of an instance visible in an image it is given).

    Args:
        goals: the goal instance ids by task text.
        fallback: the house's oracle answerer (question tasks, pictures), or None.
        goal_words: for image goals, the category of the object the goal image centres on, by
            task text.
        background: the instance ids of walls, floors, ceilings and other non-objects.
    """

    def __init__(self, goals: Mapping[str, Sequence[int]], fallback: OracleVisualAnswerer | None = None,
                 goal_words: Mapping[str, str] | None = None, background: Sequence[int] = ()) -> None:
        self._background = np.array(sorted(set(background)), dtype=np.int64)
        self._goals = {text: frozenset(ids) for text, ids in goals.items()}
        self._fallback = fallback
        self._goal_words = dict(goal_words or {})

    def describe_goal(self, task: Task) -> str | None:
        """The category the goal image of ``task`` centres on, or None (no goal image, unknown)."""
        return self._goal_words.get(task.text) if task.goal_image is not None else None

    def describe_image(self, image: NDArray[np.uint8], instance_ids: NDArray[np.int32] | None) -> tuple[str, ...]:
        """What ``fallback`` recognises in ``image`` (empty without a fallback)."""
        return () if self._fallback is None else self._fallback.describe_image(image, instance_ids)

    def __repr__(self) -> str:
        return f"GoalOracleAnswerer({len(self._goals)} goals)"

    def answer(self, task: Task, evidence: Evidence) -> VisualAnswer:
        """The goal object's id (search) or the fallback's answer."""
        if not task.is_search:
            if self._fallback is None:
                return VisualAnswer(None, 0.0, "this oracle answers searches only")
            return self._fallback.answer(task, evidence)
        goals = self._goals.get(task.text)
        if goals is None:
            raise ConfigError(f"the goal oracle was not given the goal {task.text!r}")
        wanted = np.array(sorted(goals))
        for obj in evidence.objects:
            if obj.crop_instance_ids is None:
                continue
            ids = obj.crop_instance_ids
            shown = int(np.isin(ids, wanted).sum())
            objects = int(np.count_nonzero(~np.isin(ids, self._background) & (ids != 0)))
            if shown >= _CROP_GOAL_PIXELS and shown >= _CROP_GOAL_FRACTION * objects:
                view = next((v.view_id for v in evidence.views if obj.object_id in v.object_ids), None)
                return VisualAnswer(obj.object_id, 1.0, f"the crop of {obj.object_id} shows the goal", view_id=view)
        return VisualAnswer(None, 0.0, "no crop in the evidence shows the goal")


@dataclass(frozen=True, slots=True)
class GOATSubtaskResult:
    """One GOAT subtask under one method.

    Attributes:
        subtask_id: ``"<house seed>-s<index>"``.
        method: the agent method.
        scene: the house seed.
        episode_id: the episode (the house seed).
        subtask_index: its position in the episode.
        kind: ``"object"``, ``"description"`` or ``"image"``.
        goal_text: the task text.
        goal_instance_ids: the goal instances.
        answer: the object id the agent stopped on, or None.
        found_instance_id: that object's ground-truth instance, or None.
        final_xy: where the agent ended (world metres).
        final_distance_m: grid geodesic to the nearest view point (``inf``: unreachable).
        shortest_path_length_m: ``l`` (metres).
        agent_path_length_m: ``p``, metres walked in the subtask.
        success: final distance below the threshold.
        spl: ``success · l / max(l, p)``.
        steps: agent steps.
        stopped_by: why the subtask ended, or None.
        move_failures: moves the environment refused.
        agent_error: the error that ended the episode inside the agent, or None.
        n_queries: reasoner queries.
        n_image_queries: queries that carried images.
        n_images: images over all queries.
        llm_calls: ledger LLM calls.
        latency_s: wall-clock seconds of the subtask.
    """

    subtask_id: str
    method: str
    scene: str
    episode_id: int
    subtask_index: int
    kind: GOATKind
    goal_text: str
    goal_instance_ids: tuple[int, ...]
    answer: str | None
    found_instance_id: int | None
    final_xy: tuple[float, float]
    final_distance_m: float
    shortest_path_length_m: float
    agent_path_length_m: float
    success: bool
    spl: float
    steps: int
    stopped_by: str | None
    move_failures: int
    agent_error: str | None
    n_queries: int
    n_image_queries: int
    n_images: int
    llm_calls: int
    latency_s: float

    def outcome(self) -> SubtaskOutcome:
        """The metrics record."""
        return SubtaskOutcome(self.scene, self.episode_id, self.subtask_index, self.kind, self.final_distance_m,
                              self.shortest_path_length_m, self.agent_path_length_m)


def _subtask_id(house_seed: int, index: int) -> str:
    return f"{house_seed}-s{index}"


class GOATRunner:
    """Runs a :class:`GOATConfig` into a run folder, resumably by episode (module doc).

    Args:
        config: the run.
        out: the run folder.
        make_reasoner: builds a house's reasoner from its visual answerer.
        ledger: the LLM ledger when the reasoner calls an LLM.
    """

    def __init__(self, config: GOATConfig, out: str | Path, make_reasoner: ReasonerFactory,
                 ledger: Accounting | None = None) -> None:
        self.config = config
        self.store = _Store(out)
        self._make_reasoner = make_reasoner
        self._ledger = ledger
        self._metrics = GOATMetricsConfig(config.success_distance_m)

    def __repr__(self) -> str:
        return f"GOATRunner({self.store.results.root}, methods={list(self.config.methods)})"

    def run(self, workers: Workers = Workers(), rebuild: Callable[[], GOATRunner] | None = None) -> int:
        """Run every episode with a subtask not stored yet; returns the subtasks run now (the
        folder is claimed while it runs: :meth:`~obsgraph.bench.results.ResultStore.lock`). Houses
        run where ``workers`` says, a parallel run on the runners ``rebuild`` makes
        (:mod:`obsgraph.bench.parallel`)."""
        with self.store.results.lock():
            self.store.results.write_config(_resolved(self.config))
            houses = [str(seed) for seed in self.config.suite.house_seeds]
            with tqdm(desc="goat", unit="subtask", disable=not self.config.progress) as bar:
                return run_houses(houses, self, workers, rebuild, bar)

    def run_house(self, house: str, bar: tqdm | None = None) -> int:
        """Run the house's episode for every method with a subtask not stored yet (the seed as a
        string; the folder must be claimed by this run); returns the subtasks run."""
        seed, suite, done = int(house), self.config.suite, 0
        spec = generate_house(seed, suite.house_config)
        with EmbeddedEnv(spec, suite.env_config) as env:
            episode = goat_episode(spec, env, self.config)
            ids = [_subtask_id(seed, s.index) for s in episode.subtasks]
            pending = [m for m in self.config.methods if not all(self.store.has(m, i) for i in ids)]
            if not pending or not episode.subtasks:
                return 0
            perception = embedded_perception(spec, (), suite.perception_config)
            table = spec.ground_truth()
            category = {o.instance_id: o.category for o in table.objects}
            reasoner = self._make_reasoner(GoalOracleAnswerer(
                {s.text: s.goal_instance_ids for s in episode.subtasks}, perception.visual_answerer,
                goal_words={s.text: category[s.goal_instance_ids[0]] for s in episode.subtasks if s.kind == "image"},
                background=[b.instance_id for b in table.background]))
            run = _HouseRun(spec, env, perception, reasoner)
            for method in pending:
                for result in self._episode(run, episode, method):
                    self.store.write(method, result.subtask_id, result)
                    done += 1
                    if bar is not None:
                        bar.update(1)
        return done

    def results(self) -> dict[str, tuple[GOATSubtaskResult, ...]]:
        """The stored results by method, in table order."""
        return {m: self.store.read_all(m, GOATSubtaskResult) for m in self.config.methods}

    def _episode(self, run: _HouseRun, episode: GOATEpisodeSpec, method: Method) -> Iterator[GOATSubtaskResult]:
        budget = self.config.suite.max_steps
        agent = make_embedded_agent(run.env, method, budget, run.reasoner, run.perception, self._ledger)
        frames: tuple[Observation, ...] = ()
        for spec in episode.subtasks:
            started = time.perf_counter()
            if spec.index == 0:
                agent.reset(spec.task, _bounds(run.house), budget)
                frames = run.env.reset()
            else:
                agent.next_task(spec.task, budget)
                frames = ()
            start_xy = run.env.position_xy
            outcome = continue_episode(run.env, agent, frames, budget)
            self.store.write_trace(method, _subtask_id(run.house.seed, spec.index), outcome.trace)
            yield self._result(run, agent, spec, method, start_xy, outcome, time.perf_counter() - started)

    def _result(self, run: _HouseRun, agent: Agent, spec: GOATSubtaskSpec, method: Method,
                start_xy: NDArray[np.float64], outcome: EpisodeResult, latency_s: float) -> GOATSubtaskResult:
        nav = run.env.nav
        final_xy = run.env.position_xy
        final_m, _ = nearest_goal_distance_m(nav, final_xy, spec.view_points_xy)
        shortest_m, _ = nearest_goal_distance_m(nav, start_xy, spec.view_points_xy, smooth=True)
        shortest_m = shortest_m if math.isfinite(shortest_m) else 0.0
        answer = outcome.trace.answer
        found = _instance_of(agent, answer)
        seed = run.house.seed
        metrics = SubtaskOutcome(str(seed), seed, spec.index, spec.kind, final_m, shortest_m, outcome.path_length_m)
        cost = _Cost.of(outcome.trace)
        return GOATSubtaskResult(
            subtask_id=_subtask_id(seed, spec.index), method=method, scene=str(seed), episode_id=seed,
            subtask_index=spec.index, kind=spec.kind, goal_text=spec.text, goal_instance_ids=spec.goal_instance_ids,
            answer=answer, found_instance_id=found, final_xy=(float(final_xy[0]), float(final_xy[1])),
            final_distance_m=final_m, shortest_path_length_m=shortest_m, agent_path_length_m=outcome.path_length_m,
            success=goat_success(metrics, self._metrics), spl=goat_spl(metrics, self._metrics), steps=outcome.steps,
            stopped_by=outcome.trace.stopped_by, move_failures=len(outcome.move_failures),
            agent_error=outcome.agent_error, n_queries=cost.n_queries,
            n_image_queries=cost.n_image_queries, n_images=cost.n_images, llm_calls=cost.llm_calls,
            latency_s=latency_s,
        )


def _instance_of(agent: Agent, answer: str | None) -> int | None:
    """The ground-truth instance of the graph object ``answer`` names, or None."""
    if not answer:
        return None
    try:
        node = agent.graph.get_object(normalise_id(answer))
    except (NodeNotFound, FormatError):
        return None
    return node.instance_votes[0].instance_id if node.instance_votes else None


# --- summaries -----------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class AEQAMethodSummary:
    """A method's A-EQA results.

    Attributes:
        method: the method.
        n_questions: episodes.
        n_scenes: houses.
        llm_match: mean LLM-Match, 0–100.
        ci_low: lower end of its bootstrap 95 % interval.
        ci_high: upper end.
        llm_spl: mean LLM-SPL, 0–100.
        answered: episodes the agent answered.
        steps_per_episode: mean agent steps.
        path_length_m_per_episode: mean metres walked.
        images_per_vlm_query: images over the queries that carried any.
        queries_per_step: reasoner queries per agent step.
        llm_calls_per_step: ledger LLM calls per agent step (0 offline).
        budget_outs: episodes that ended because the step budget ran out (``stopped_by == "budget"``).
        vs_reference: the per-episode paired comparison of the LLM-Match points ``25·(s − 1)`` with
            :data:`~obsgraph.bench.results.REFERENCE_METHOD` on the questions both ran
            (:func:`~obsgraph.bench.metrics.paired_comparison`); None for the reference itself, or
            when the reference has no results or none of the same questions.
    """

    method: str
    n_questions: int
    n_scenes: int
    llm_match: float
    ci_low: float
    ci_high: float
    llm_spl: float
    answered: int
    steps_per_episode: float
    path_length_m_per_episode: float
    images_per_vlm_query: float
    queries_per_step: float
    llm_calls_per_step: float
    budget_outs: int
    vs_reference: PairedComparison | None = None


@dataclass(frozen=True, slots=True)
class GOATMethodSummary:
    """A method's GOAT results (percent).

    Attributes:
        method: the method.
        n_subtasks: subtasks.
        n_episodes: episodes.
        success_pct: mean success.
        spl_pct: mean SPL.
        success_pct_by_kind: ``(kind, success)`` per subtask kind present.
        spl_pct_by_kind: ``(kind, SPL)`` per subtask kind present.
        steps_per_subtask: mean agent steps.
        path_length_m_per_subtask: mean metres walked.
        images_per_vlm_query: images over the queries that carried any.
        queries_per_step: reasoner queries per agent step.
        llm_calls_per_step: ledger LLM calls per agent step.
        budget_outs: subtasks that ended because the step budget ran out (``stopped_by == "budget"``).
        vs_reference: the per-subtask paired comparison of success (100 or 0) with
            :data:`~obsgraph.bench.results.REFERENCE_METHOD` on the subtasks both ran
            (:func:`~obsgraph.bench.metrics.paired_comparison`); None for the reference itself, or
            when the reference has no results or none of the same subtasks.
    """

    method: str
    n_subtasks: int
    n_episodes: int
    success_pct: float
    spl_pct: float
    success_pct_by_kind: tuple[tuple[str, float], ...]
    spl_pct_by_kind: tuple[tuple[str, float], ...]
    steps_per_subtask: float
    path_length_m_per_subtask: float
    images_per_vlm_query: float
    queries_per_step: float
    llm_calls_per_step: float
    budget_outs: int
    vs_reference: PairedComparison | None = None


def _budget_outs(results: Sequence[AEQAResult] | Sequence[GOATSubtaskResult]) -> int:
    return sum(r.stopped_by == _BUDGET_STOP for r in results)


def _rates(results: Sequence[AEQAResult] | Sequence[GOATSubtaskResult]) -> tuple[float, float, float]:
    steps = sum(r.steps for r in results)
    image_queries = sum(r.n_image_queries for r in results)
    return (sum(r.n_images for r in results) / image_queries if image_queries else 0.0,
            sum(r.n_queries for r in results) / steps if steps else 0.0,
            sum(r.llm_calls for r in results) / steps if steps else 0.0)


def summarise_aeqa(
    results_by_method: Mapping[str, Sequence[AEQAResult]], seed: int = 0
) -> tuple[AEQAMethodSummary, ...]:
    """One summary per method with results, in the mapping's order.

    ``seed`` seeds the bootstrap of the LLM-Match interval and of the paired comparison with
    :data:`~obsgraph.bench.results.REFERENCE_METHOD` (``vs_reference``, paired on ``question_id``,
    per-episode points ``25·(s − 1)``).

    Raises:
        FormatError: a question id twice among one method's results.
    """
    points = {method: scores_by_id(((r.question_id, 25.0 * (r.raw_score - 1)) for r in results),
                                   f"question id under {method}")
              for method, results in results_by_method.items()}
    summaries = []
    for method, results in results_by_method.items():
        if not results:
            continue
        metrics = aggregate_aeqa([r.outcome() for r in results])
        marks = np.array([25.0 * (r.raw_score - 1) for r in results])
        low, high = bootstrap_ci(marks, seed=seed)
        images, queries, calls = _rates(results)
        summaries.append(AEQAMethodSummary(
            method, len(results), len({r.scene for r in results}), metrics.llm_match, float(low), float(high),
            metrics.llm_spl, metrics.answered_count, float(np.mean([r.steps for r in results])),
            float(np.mean([r.agent_path_length_m for r in results])), images, queries, calls,
            budget_outs=_budget_outs(results), vs_reference=paired_against_reference(method, points, seed=seed)))
    return tuple(summaries)


def summarise_goat(results_by_method: Mapping[str, Sequence[GOATSubtaskResult]],
                   config: GOATMetricsConfig | None = None, *, seed: int = 0) -> tuple[GOATMethodSummary, ...]:
    """One summary per method with results, in the mapping's order.

    ``seed`` seeds the bootstrap of the paired comparison with
    :data:`~obsgraph.bench.results.REFERENCE_METHOD` (``vs_reference``, paired on ``subtask_id``,
    per-subtask success 100 or 0).

    Raises:
        FormatError: a subtask twice among one method's results.
    """
    success = {method: scores_by_id(((r.subtask_id, 100.0 if r.success else 0.0) for r in results),
                                    f"subtask id under {method}")
               for method, results in results_by_method.items()}
    summaries = []
    for method, results in results_by_method.items():
        if not results:
            continue
        metrics = aggregate_goat([r.outcome() for r in results], config)
        images, queries, calls = _rates(results)
        summaries.append(GOATMethodSummary(
            method, metrics.count, len(metrics.per_episode), metrics.success_rate_pct, metrics.spl_pct,
            tuple((k.name, k.success_rate_pct) for k in metrics.per_kind),
            tuple((k.name, k.spl_pct) for k in metrics.per_kind),
            float(np.mean([r.steps for r in results])), float(np.mean([r.agent_path_length_m for r in results])),
            images, queries, calls,
            budget_outs=_budget_outs(results), vs_reference=paired_against_reference(method, success, seed=seed)))
    return tuple(summaries)


def format_aeqa_table(summaries: Sequence[AEQAMethodSummary]) -> str:
    """The A-EQA summaries as an aligned plain-text table (scores 0–100).

    ``vs ObsGraph`` is the LLM-Match comparison ``W/L +Δ [lo, hi]``
    (:func:`~obsgraph.bench.results.format_vs_reference`), ``budget-outs`` the episodes that ran
    out of steps.
    """
    if not summaries:
        return "no results"
    header = ["method", "n", "LLM-Match", "95% CI", "vs ObsGraph", "LLM-SPL", "answered", "budget-outs", "steps",
              "path m", "img/VLM q", "queries/step", "calls/step"]
    rows = [[s.method, str(s.n_questions), f"{s.llm_match:.1f}", f"[{s.ci_low:.1f}, {s.ci_high:.1f}]",
             format_vs_reference(s.vs_reference), f"{s.llm_spl:.1f}", str(s.answered), str(s.budget_outs),
             f"{s.steps_per_episode:.1f}", f"{s.path_length_m_per_episode:.1f}", f"{s.images_per_vlm_query:.1f}",
             f"{s.queries_per_step:.2f}", f"{s.llm_calls_per_step:.2f}"]
            for s in summaries]
    return aligned_table(header, rows)


def format_goat_table(summaries: Sequence[GOATMethodSummary]) -> str:
    """The GOAT summaries as an aligned plain-text table (success / SPL in percent, per kind).

    ``vs ObsGraph`` is the success comparison ``W/L +Δ [lo, hi]``
    (:func:`~obsgraph.bench.results.format_vs_reference`), ``budget-outs`` the subtasks that ran
    out of steps.
    """
    if not summaries:
        return "no results"
    kinds = [k for k in _GOAT_CYCLE if any(k == name for s in summaries for name, _ in s.success_pct_by_kind)]
    header = ["method", "n", "success", "SPL", "vs ObsGraph", *[f"{k} S/SPL" for k in kinds], "budget-outs", "steps",
              "path m", "img/VLM q", "queries/step", "calls/step"]
    rows = []
    for s in summaries:
        success, spl = dict(s.success_pct_by_kind), dict(s.spl_pct_by_kind)
        per_kind = [f"{success[k]:.0f}/{spl[k]:.0f}" if k in success else "-" for k in kinds]
        rows.append([s.method, str(s.n_subtasks), f"{s.success_pct:.1f}", f"{s.spl_pct:.1f}",
                     format_vs_reference(s.vs_reference), *per_kind, str(s.budget_outs),
                     f"{s.steps_per_subtask:.1f}", f"{s.path_length_m_per_subtask:.1f}",
                     f"{s.images_per_vlm_query:.1f}", f"{s.queries_per_step:.2f}", f"{s.llm_calls_per_step:.2f}"])
    return aligned_table(header, rows)


def write_active_summary(root: str | Path, summaries: Sequence[AEQAMethodSummary] | Sequence[GOATMethodSummary],
                         table: str) -> tuple[Path, Path]:
    """Write ``summary.json`` and ``summary.md`` (the table in a code block) into ``root``."""
    folder = Path(root)
    json_path, md_path = folder / "summary.json", folder / "summary.md"
    atomic_write_text(json_path, json.dumps({"methods": [config_to_dict(s) for s in summaries]}, indent=1))
    atomic_write_text(md_path, f"```\n{table}\n```\n")
    return json_path, md_path
