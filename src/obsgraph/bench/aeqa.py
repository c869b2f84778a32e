"""A-EQA: explore a scene to answer a question, for every agent method, resumably.

The runner takes any :class:`~obsgraph.envs.Environment` (:mod:`obsgraph.bench.active`): the
embedded suite's generated houses, or HM3D scenes in habitat-sim for the paper's A-EQA.

**Embedded suite** (``habitat`` None). The questions of a house are those of
:func:`~obsgraph.envs.embedded.questions.generate_questions` (``questions_per_house``,
``question_seed``) that have evidence (a "no" answer has nowhere to walk to, so it is left out).

- *Start*: a seeded random navigable cell of the largest connected region inside a room that holds
  none of the evidence (so exploration is needed), facing a random heading; the seed is
  ``(start_seed, house seed, question position)``. A house with one room draws from every cell.
- *Reference path length* ``l``: the geodesic (smoothed shortest path) from the start to the
  nearest *evidence point*: a navigable cell of the largest region whose centre lies within
  ``evidence_radius_m`` (1.5 m) of an evidence object's box and inside that object's room (no
  point behind a wall; :func:`~obsgraph.bench.active.object_view_points`), at least one
  navigation cell.

**Habitat suite** (``habitat`` set; ``obsgraph bench a-eqa --suite aeqa184 --env habitat``). The
episodes are :func:`~obsgraph.bench.datasets.load_aeqa`'s (``subset``, default the official
184): OpenEQA's questions with 3D-Mem's start poses (snapped onto the navmesh, as habitat-sim
places an agent) and reference path lengths ``l``, run scene by scene in the file's order.

**Score** (both). ``judge="exact"`` gives LLM-Match mark 5 (an exact answer,
:func:`~obsgraph.envs.embedded.questions.exact_answer_match`) or 1, ``"llm-match"`` the
reasoner's judge mark; ``"auto"`` is LLM-Match with an LLM ledger, else exact. LLM-Match and
LLM-SPL come from :func:`~obsgraph.bench.metrics.aggregate_aeqa`. An episode that ends on its
budget is a *budget-out*, for every method: it is scored, as in 3D-Mem's protocol, with the
blind answer (the reasoner asked with no evidence; offline, the blind prior's answer) and
``p = ∞`` (SPL 0); summaries count budget-outs per method and report, besides the scores,
steps, path length, images per VLM query and reasoner queries and ledger LLM calls per step.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np
from tqdm import tqdm

from obsgraph.agent.loop import METHODS, Method
from obsgraph.bench.active import (
    BUDGET_STOP,
    ActiveRunner,
    ActiveSuiteConfig,
    AgentPerception,
    EpisodeCost,
    HabitatScenesConfig,
    check_methods,
    cost_rates,
    make_agent,
    nearest_goal_distance_m,
    object_view_points,
    open_embedded_house,
    open_habitat_scene,
)
from obsgraph.bench.datasets import AEQA_QUESTION_FILES, AEQASubset, load_aeqa
from obsgraph.bench.em_eqa import ReasonerFactory
from obsgraph.bench.embedded_oracle import embedded_perception
from obsgraph.bench.episode import continue_episode
from obsgraph.bench.metrics import AEQAOutcome, PairedComparison, aggregate_aeqa, bootstrap_ci
from obsgraph.bench.results import (
    JudgeKind,
    aligned_table,
    format_vs_reference,
    paired_against_reference,
    scores_by_id,
)
from obsgraph.core.checks import check_choice, check_int, check_real
from obsgraph.core.errors import ConfigError
from obsgraph.core.geometry import Pose, base_pose
from obsgraph.envs.base import Environment
from obsgraph.envs.embedded.house import House, generate_house
from obsgraph.envs.embedded.navigation import NavGrid
from obsgraph.envs.embedded.questions import (
    EmbeddedQuestion,
    QuestionConfig,
    exact_answer_match,
    generate_questions,
)
from obsgraph.reasoning.llm import Accounting
from obsgraph.reasoning.reasoner import Evidence, Reasoner, Task

__all__ = [
    "AEQAConfig",
    "AEQAEpisodeSpec",
    "AEQAMethodSummary",
    "AEQAResult",
    "AEQARunner",
    "aeqa_episodes",
    "aeqa_questions",
    "format_aeqa_table",
    "habitat_aeqa_episodes",
    "summarise_aeqa",
]

#: The kind of a question that no generator template made (OpenEQA's).
OPENEQA_KIND = "openeqa"


# --- configuration -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class AEQAConfig:
    """An A-EQA run (written resolved to ``<run>/config.json``).

    Attributes:
        methods: agent methods, in table order.
        suite: houses, rig and budget (the rig, budget and room classifier also for Habitat).
        questions_per_house: questions generated per house (those without evidence are dropped).
        question_seed: the question generator's seed.
        start_seed: seed of the start draws.
        evidence_radius_m: evidence points lie within this distance of an evidence object's box.
        judge: ``"auto"``, ``"exact"`` or ``"llm-match"`` (module doc).
        reasoner: the reasoner's identity (``"offline"``, or the model, server and prompts digest of
            :func:`~obsgraph.bench.reasoners.backend_identity`), compared when a run resumes.
        progress: show a progress bar.
        habitat: the HM3D scenes and benchmark files of a Habitat run; None: the embedded suite.
        subset: the A-EQA question list of a Habitat run
            (:data:`~obsgraph.bench.datasets.AEQA_QUESTION_FILES`); None: ``"184"``, the
            official one (None, not ``"184"``, so that embedded run folders of earlier versions,
            which had no such key, still resume).
    """

    methods: tuple[Method, ...] = tuple(METHODS)
    suite: ActiveSuiteConfig = field(default_factory=ActiveSuiteConfig)
    questions_per_house: int = 5
    question_seed: int = 0
    start_seed: int = 0
    evidence_radius_m: float = 1.5
    judge: JudgeKind = "auto"
    reasoner: str = "offline"
    progress: bool = True
    habitat: HabitatScenesConfig | None = None
    subset: AEQASubset | None = None

    def __post_init__(self) -> None:
        check_methods(self.methods)
        if self.subset is not None and self.subset not in AEQA_QUESTION_FILES:
            raise ConfigError(f"unknown A-EQA subset {self.subset!r}; known: {sorted(AEQA_QUESTION_FILES)}")
        check_int("AEQAConfig", "questions_per_house", self.questions_per_house, at_least=1)
        for name in ("question_seed", "start_seed"):
            check_int("AEQAConfig", name, getattr(self, name), at_least=0)
        check_real("AEQAConfig", "evidence_radius_m", self.evidence_radius_m, low=0, low_open=True)
        check_choice("AEQAConfig", "judge", self.judge, get_args(JudgeKind))


# --- episodes ------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, eq=False)
class AEQAEpisodeSpec:
    """One A-EQA episode.

    Attributes:
        question_id: the question's id (``"1003-004"`` embedded, OpenEQA's otherwise).
        scene: the house seed or the HM3D scene (``"00800-TEEsavR23oF"``).
        text: the question.
        category: its OpenEQA category.
        kind: its template (embedded), or ``"openeqa"``.
        answer: the reference answer.
        extra_answers: other accepted answers.
        start_pose: the start, a base pose on the floor (world metres).
        reference_path_length_m: ``l``, the geodesic from the start to the nearest evidence
            point (embedded) or 3D-Mem's ``gt_path_length`` (Habitat).
    """

    question_id: str
    scene: str
    text: str
    category: str
    kind: str
    answer: str
    extra_answers: tuple[str, ...]
    start_pose: Pose
    reference_path_length_m: float

    @property
    def start_xy(self) -> tuple[float, float]:
        """The start on the floor plane (world metres)."""
        x, y = (float(v) for v in self.start_pose.translation[:2])
        return x, y


def aeqa_questions(house: House, config: AEQAConfig) -> tuple[EmbeddedQuestion, ...]:
    """The generated questions of ``house`` under ``config`` (all of them, with or without evidence)."""
    return tuple(
        generate_questions(house, n=config.questions_per_house, seed=config.question_seed, config=QuestionConfig())
    )


def aeqa_episodes(
    house: House, nav: NavGrid, questions: Sequence[EmbeddedQuestion], config: AEQAConfig
) -> tuple[AEQAEpisodeSpec, ...]:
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
        elsewhere = (
            np.any([in_room[r.index] for r in house.rooms if r.index not in rooms], axis=0)
            if len(rooms) < len(house.rooms)
            else np.ones(len(cells), dtype=bool)
        )
        candidates = cells[elsewhere] if np.any(elsewhere) else cells
        rng = np.random.default_rng((config.start_seed, house.seed, position))
        start = candidates[int(rng.integers(len(candidates)))]
        yaw = float(rng.uniform(-math.pi, math.pi))
        points = object_view_points(nav, house, evidence, config.evidence_radius_m)
        length, _ = nearest_goal_distance_m(nav, start, points, smooth=True)
        if not math.isfinite(length):
            continue
        specs.append(
            AEQAEpisodeSpec(
                question.question_id,
                str(house.seed),
                question.text,
                question.category,
                question.kind,
                question.answer,
                tuple(question.extra_answers),
                base_pose(np.array([float(start[0]), float(start[1])]), yaw),
                max(length, nav.cell_size_m),
            )
        )
    return tuple(specs)


def habitat_aeqa_episodes(config: AEQAConfig) -> tuple[AEQAEpisodeSpec, ...]:
    """The episodes of a Habitat run: :func:`~obsgraph.bench.datasets.load_aeqa` of
    ``config.habitat.data_root`` and ``config.subset``, only ``habitat.scenes`` when given, at most
    ``habitat.max_episodes``, in the file's order.

    Raises:
        ConfigError: ``config`` is not a Habitat run, or ``habitat.scenes`` names a scene the
            subset does not have.
        FormatError: a benchmark file is missing or malformed (named).
    """
    if config.habitat is None:
        raise ConfigError("habitat_aeqa_episodes needs AEQAConfig.habitat")
    episodes = load_aeqa(config.habitat.data_root, config.subset or "184")
    wanted = set(config.habitat.scenes)
    unknown = wanted - {e.scene_id for e in episodes}
    if unknown:
        raise ConfigError(f"A-EQA {config.subset} has no scene(s) {sorted(unknown)}")
    chosen = [e for e in episodes if not wanted or e.scene_id in wanted][: config.habitat.max_episodes]
    return tuple(
        AEQAEpisodeSpec(
            e.question.question_id,
            e.scene_id,
            e.question.question,
            e.question.category,
            OPENEQA_KIND,
            e.question.answer,
            tuple(e.question.extra_answers),
            base_pose(np.array(e.start_position), e.start_yaw),
            e.reference_path_length_m,
        )
        for e in chosen
    )


@dataclass(frozen=True, slots=True)
class AEQAResult:
    """One A-EQA episode under one method.

    Attributes:
        question_id: the question's id (``"1003-004"``).
        method: the agent method.
        scene: the house seed or HM3D scene.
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
        return self.stopped_by == BUDGET_STOP

    def outcome(self) -> AEQAOutcome:
        """The metrics record (``p = ∞`` when unanswered or out of budget: SPL 0)."""
        return AEQAOutcome(
            self.question_id,
            self.category,
            self.raw_score,
            self.reference_path_length_m,
            self.agent_path_length_m if self.answered else math.inf,
        )


@dataclass(frozen=True, slots=True)
class _House:
    """An embedded house of a run, its generated questions and its episodes."""

    house: House
    questions: tuple[EmbeddedQuestion, ...]
    episodes: tuple[AEQAEpisodeSpec, ...]


class AEQARunner(ActiveRunner):
    """Runs an :class:`AEQAConfig` into a run folder, resumably (module doc).

    Args:
        config: the run.
        out: the run folder.
        make_reasoner: builds a scene's reasoner from its visual answerer.
        ledger: the LLM ledger when the reasoner calls an LLM.
    """

    progress_desc = "a-eqa"
    progress_unit = "episode"

    def __init__(
        self, config: AEQAConfig, out: str | Path, make_reasoner: ReasonerFactory, ledger: Accounting | None = None
    ) -> None:
        super().__init__(config, out, make_reasoner, ledger)
        self.config: AEQAConfig = config
        self._houses: dict[int, _House] = {}
        self._habitat: dict[str, tuple[AEQAEpisodeSpec, ...]] | None = None

    @property
    def judge(self) -> Literal["exact", "llm-match"]:
        """The judge in use (``"auto"`` resolved)."""
        if self.config.judge != "auto":
            return self.config.judge
        return "llm-match" if self._ledger is not None else "exact"

    def episodes(self, scene: str) -> tuple[AEQAEpisodeSpec, ...]:
        """The episodes of ``scene`` (made once per runner)."""
        if self.config.habitat is None:
            return self._house(int(scene)).episodes
        return self._habitat_episodes()[scene]

    def config_document(self) -> dict[str, Any]:
        """What ``<run>/config.json`` holds: the resolved config and the resolved judge."""
        return {**super().config_document(), "judge_resolved": self.judge}

    def run_house(self, house: str, bar: tqdm | None = None) -> int:
        """Run the episodes of scene ``house`` (a house seed or an HM3D scene) not stored yet (the
        folder must be claimed by this run); returns how many ran."""
        pending = self._pending(house)
        if not pending:
            return 0
        with self._open(house) as (env, perception):
            reasoner = self._make_reasoner(perception.visual_answerer)
            for episode, method in pending:
                self.store.write(method, episode.question_id, self._episode(env, perception, reasoner, episode, method))
                if bar is not None:
                    bar.update(1)
        return len(pending)

    def results(self) -> dict[str, tuple[AEQAResult, ...]]:
        """The stored results by method, in table order."""
        return {m: self.store.read_all(m, AEQAResult) for m in self.config.methods}

    def _habitat_scenes(self) -> tuple[str, ...]:
        """The HM3D scenes in the question file's order."""
        return tuple(self._habitat_episodes())

    def _pending_count(self, scene: str) -> int:
        return len(self._pending(scene))

    def _pending(self, scene: str) -> list[tuple[AEQAEpisodeSpec, Method]]:
        return [
            (s, m) for s in self.episodes(scene) for m in self.config.methods if not self.store.has(m, s.question_id)
        ]

    def _house(self, seed: int) -> _House:
        """A house, its questions and episodes, made once per runner (counting what is pending
        and running the house both need them)."""
        if seed not in self._houses:
            suite = self.config.suite
            house = generate_house(seed, suite.house_config)
            nav = NavGrid.from_footprints(house.obstacle_footprints(), house.bounds_xy, suite.env_config.navigation)
            questions = aeqa_questions(house, self.config)
            self._houses[seed] = _House(house, questions, aeqa_episodes(house, nav, questions, self.config))
        return self._houses[seed]

    def _habitat_episodes(self) -> dict[str, tuple[AEQAEpisodeSpec, ...]]:
        if self._habitat is None:
            by_scene: dict[str, list[AEQAEpisodeSpec]] = {}
            for spec in habitat_aeqa_episodes(self.config):
                by_scene.setdefault(spec.scene, []).append(spec)
            self._habitat = {scene: tuple(specs) for scene, specs in by_scene.items()}
        return self._habitat

    @contextmanager
    def _open(self, scene: str) -> Iterator[tuple[Environment, AgentPerception]]:
        suite = self.config.suite
        if self.config.habitat is not None:
            with open_habitat_scene(self.config.habitat, scene, suite) as opened:
                yield opened
            return
        made = self._house(int(scene))
        with open_embedded_house(made.house, suite) as env:
            yield env, embedded_perception(made.house, made.questions, suite.perception_config)

    def _episode(
        self, env: Environment, perception: AgentPerception, reasoner: Reasoner, spec: AEQAEpisodeSpec, method: Method
    ) -> AEQAResult:
        started = time.perf_counter()
        budget = self.config.suite.max_steps
        frames = env.reset(spec.start_pose)
        agent = make_agent(
            env, method, budget, reasoner, perception, self._ledger, floor_z_m=float(env.agent_pose.translation[2])
        )
        task = Task("eqa", spec.text)
        agent.reset(task, env.scene_bounds_xy, budget)
        outcome = continue_episode(env, agent, frames, budget)
        self.store.write_trace(method, spec.question_id, outcome.trace)
        answer = outcome.trace.answer
        scored = answer
        if outcome.trace.stopped_by == BUDGET_STOP:
            scored = reasoner.answer(task, Evidence()).text
        if self.judge == "exact":
            correct: bool | None = exact_answer_match(scored or None, spec.answer, spec.extra_answers)
            raw = 5 if correct else 1
        else:
            correct = None
            raw = (
                reasoner.judge(spec.text, spec.answer, scored, spec.extra_answers).score
                if scored and scored.strip()
                else 1
            )
        cost = EpisodeCost.of(outcome.trace)
        return AEQAResult(
            question_id=spec.question_id,
            method=method,
            scene=spec.scene,
            question=spec.text,
            category=spec.category,
            kind=spec.kind,
            answer=answer,
            scored_answer=scored,
            reference=spec.answer,
            judge=self.judge,
            raw_score=raw,
            correct=correct,
            reference_path_length_m=spec.reference_path_length_m,
            agent_path_length_m=outcome.path_length_m,
            start_xy=spec.start_xy,
            steps=outcome.steps,
            stopped_by=outcome.trace.stopped_by,
            move_failures=len(outcome.move_failures),
            agent_error=outcome.agent_error,
            n_queries=cost.n_queries,
            n_image_queries=cost.n_image_queries,
            n_images=cost.n_images,
            llm_calls=cost.llm_calls,
            latency_s=time.perf_counter() - started,
        )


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
        seconds_per_episode: mean wall-clock seconds of an episode (the whole agent loop, the
            reasoner's time included).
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
    seconds_per_episode: float
    vs_reference: PairedComparison | None = None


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
    points = {
        method: scores_by_id(
            ((r.question_id, 25.0 * (r.raw_score - 1)) for r in results), f"question id under {method}"
        )
        for method, results in results_by_method.items()
    }
    summaries = []
    for method, results in results_by_method.items():
        if not results:
            continue
        metrics = aggregate_aeqa([r.outcome() for r in results])
        marks = np.array([25.0 * (r.raw_score - 1) for r in results])
        low, high = bootstrap_ci(marks, seed=seed)
        images, queries, calls = cost_rates(results)
        summaries.append(
            AEQAMethodSummary(
                method,
                len(results),
                len({r.scene for r in results}),
                metrics.llm_match,
                float(low),
                float(high),
                metrics.llm_spl,
                metrics.answered_count,
                float(np.mean([r.steps for r in results])),
                float(np.mean([r.agent_path_length_m for r in results])),
                images,
                queries,
                calls,
                budget_outs=sum(r.budget_out for r in results),
                seconds_per_episode=float(np.mean([r.latency_s for r in results])),
                vs_reference=paired_against_reference(method, points, seed=seed),
            )
        )
    return tuple(summaries)


def format_aeqa_table(summaries: Sequence[AEQAMethodSummary]) -> str:
    """The A-EQA summaries as an aligned plain-text table (scores 0–100).

    ``vs ObsGraph`` is the LLM-Match comparison ``W/L +Δ [lo, hi]``
    (:func:`~obsgraph.bench.results.format_vs_reference`), ``budget-outs`` the episodes that ran
    out of steps.
    """
    if not summaries:
        return "no results"
    header = [
        "method",
        "n",
        "LLM-Match",
        "95% CI",
        "vs ObsGraph",
        "LLM-SPL",
        "answered",
        "budget-outs",
        "steps",
        "path m",
        "img/VLM q",
        "queries/step",
        "calls/step",
        "s/episode",
    ]
    rows = [
        [
            s.method,
            str(s.n_questions),
            f"{s.llm_match:.1f}",
            f"[{s.ci_low:.1f}, {s.ci_high:.1f}]",
            format_vs_reference(s.vs_reference),
            f"{s.llm_spl:.1f}",
            str(s.answered),
            str(s.budget_outs),
            f"{s.steps_per_episode:.1f}",
            f"{s.path_length_m_per_episode:.1f}",
            f"{s.images_per_vlm_query:.1f}",
            f"{s.queries_per_step:.2f}",
            f"{s.llm_calls_per_step:.2f}",
            f"{s.seconds_per_episode:.1f}",
        ]
        for s in summaries
    ]
    return aligned_table(header, rows)
