"""EM-EQA: answer questions from a recorded tour (episodic memory), every method on one code path.

**Task spec.** A :class:`EMEQAQuestion` is a question about one recorded episode. Two suites:

- ``embedded``: for house seeds ``seed .. seed + houses − 1`` the house is generated, its tour
  recorded (:func:`~obsgraph.envs.embedded.tour.record_tour`, cached under
  ``<run>/houses/<seed>/tour``) and its questions generated
  (:func:`~obsgraph.envs.embedded.questions.generate_questions`, ``questions_per_house``). The
  scene graph is built once per house and memory kind (ObsGraph's view layer, 3D-Mem's snapshots)
  by the injected :data:`GraphFactory` and cached (``<run>/houses/<seed>/graph-<memory>``); a
  house whose questions are all answered is not opened again.
- ``openeqa``: OpenEQA's questions (``<root>/open-eqa-v0.json``) over its episode histories
  (``<root>/frames/<episode_history>``, which must stay inside ``frames/`` once symbolic links
  are resolved: :func:`~obsgraph.core.paths.contained_path`). Its frames carry no instance ids,
  so the graph factory needs a learned detector (``obsgraph bench em-eqa --detector
  yolo-world``); the oracle's factory stops with a :class:`~obsgraph.core.errors.ConfigError`
  saying so at the first graph.

**Methods** (:mod:`obsgraph.bench.methods`) differ only in memory and retrieval (DESIGN §8):
``hierarchical`` → :class:`~obsgraph.retrieval.hierarchical.HierarchicalRetriever` and
``reasoner.answer`` over the retrieved views and crops; ``threedmem`` →
:class:`~obsgraph.retrieval.baselines.ThreeDMemRetriever` then the reasoner's
``choose_snapshot`` over the kept snapshots (no frontiers: the tour is all there is; 3D-Mem
shows no crops for questions); ``frames`` → ``n_frames`` uniform frames of the episode
(:func:`~obsgraph.retrieval.baselines.uniform_frames`); ``blind`` → no images. A method whose
retrieval keeps nothing answers from no images, like ``blind``.

**Scoring.** ``judge="exact"``: :func:`~obsgraph.envs.embedded.questions.exact_match` (embedded
questions only), 0 or 100. ``judge="llm-match"``: ``reasoner.judge`` (the LLM-Match prompt when
the reasoner is an LLM), ``100·(s−1)/4``. ``"auto"``: LLM-Match when an LLM ledger is given,
else exact for embedded questions and the reasoner's judge for OpenEQA.

**Visual answerer.** Offline, the reasoner's eyes are the embedded house's
:class:`~obsgraph.envs.embedded.visual_oracle.VisualOracle`, wrapped by
:class:`~obsgraph.bench.embedded_oracle.OracleVisualAnswerer`. It reads the question's :class:`QuestionSpec` by the task text, and only
the pixels of the evidence's images and crops.
"""

from __future__ import annotations

import shutil
import time
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Final, Literal, cast, get_args

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from obsgraph.bench.datasets import EQAQuestion, load_openeqa_questions
from obsgraph.bench.embedded_oracle import OracleVisualAnswerer, RoomClassifierKind, check_room_classifier_kind
from obsgraph.bench.methods import MemoryKind, MethodConfig
from obsgraph.bench.parallel import Workers, run_houses
from obsgraph.bench.results import JudgeKind, QueryRecord, QuestionResult, ResultStore
from obsgraph.core.checks import check_choice, check_int
from obsgraph.core.config import config_to_dict
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.paths import contained_path
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import House, HouseConfig, generate_house
from obsgraph.envs.embedded.questions import EmbeddedQuestion, QuestionConfig, exact_match, generate_questions
from obsgraph.envs.embedded.render import RenderConfig
from obsgraph.envs.embedded.tour import TourConfig, record_tour
from obsgraph.envs.embedded.visual_oracle import VisualOracle
from obsgraph.envs.recorded import RecordedEpisode, open_episode
from obsgraph.graph.io import GRAPH_FILE
from obsgraph.graph.scene_graph import SceneGraph
from obsgraph.reasoning.llm import Accounting
from obsgraph.reasoning.reasoner import (
    Answer,
    Evidence,
    QueryTrace,
    Reasoner,
    Task,
    ThreeDMemReasoner,
    ViewEvidence,
    VisualAnswer,
    VisualAnswerer,
)
from obsgraph.retrieval.baselines import ThreeDMemRetriever, uniform_frames
from obsgraph.retrieval.hierarchical import HierarchicalRetriever

__all__ = [
    "DEVELOPMENT_SEED",
    "EMBEDDED_SUITE",
    "OPENEQA_SUITE",
    "REPORTING_SEED",
    "suite_house_config",
    "EMEQAConfig",
    "EMEQAQuestion",
    "EMEQARunner",
    "EmbeddedSuiteConfig",
    "GraphFactory",
    "MethodOutcome",
    "NoVisualAnswerer",
    "ReasonerFactory",
    "answer_with_method",
    "cached_graph",
    "frame_evidence",
    "tour_opener",
]

EMBEDDED_SUITE: Final = "embedded"
OPENEQA_SUITE: Final = "openeqa"

#: Builds the scene graph of an episode with the given view layer (the composition root's job).
GraphFactory = Callable[[RecordedEpisode, MemoryKind], SceneGraph]
#: Builds the reasoner of one scene from its visual answerer (an LLM reasoner may ignore it).
ReasonerFactory = Callable[[VisualAnswerer], Reasoner]

#: The first house seed of every embedded suite's default run: development houses (3000, 3001,
#: ...), the ones rules and settings are tuned on. Reported tables use :data:`REPORTING_SEED`.
DEVELOPMENT_SEED = 3000
#: The first house seed of the reported embedded tables (1000, 1001, ...), never tuned on.
REPORTING_SEED = 1000


@dataclass(frozen=True, slots=True)
class EmbeddedSuiteConfig:
    """The embedded suite: which houses, how many questions, and the tour's camera.

    Attributes:
        houses: number of houses.
        seed: the first house seed (report seeds disjoint from development seeds).
        questions_per_house: questions generated per house (fewer when a house offers fewer).
        question_seed: seed of the question generator.
        rig_width: tour image width (pixels); 3D-Mem's rig geometry is kept. The default, 640
            × 480, is larger than the 360 px the visual oracle shrinks a view to (the resolution
            an answering model gets), so an object crop, cut from the full frame, shows more
            pixels than the view it came from — what object crops are for (DESIGN §8).
        rig_height: tour image height (pixels).
        renderer: ``"auto"``, ``"mujoco"`` or ``"numpy"``.
        look_around_views: views taken turning in place at each room's centre.
        n_rooms: rooms per house (None: the preset's seeded draw).
        object_density: scales the preset's object density (1.0: the preset's own; about 10
            objects per room in default houses).
        house_preset: the house generator's preset (:data:`~obsgraph.envs.embedded.house.HOUSE_PRESETS`):
            ``"default"``, or ``"hm3d"`` for the ``embedded-hm3d`` suite's houses as full as
            HM3D's (:meth:`~obsgraph.envs.embedded.house.HouseConfig.hm3d`).
    """

    houses: int = 20
    seed: int = DEVELOPMENT_SEED
    questions_per_house: int = 10
    question_seed: int = 0
    rig_width: int = 640
    rig_height: int = 480
    renderer: Literal["auto", "mujoco", "numpy"] = "auto"
    look_around_views: int = 6
    n_rooms: int | None = None
    object_density: float = 1.0
    house_preset: str = "default"

    def __post_init__(self) -> None:
        for name in ("houses", "questions_per_house"):
            check_int("EmbeddedSuiteConfig", name, getattr(self, name), at_least=1)
        for name in ("seed", "question_seed"):
            check_int("EmbeddedSuiteConfig", name, getattr(self, name), at_least=0)
        check_choice("EmbeddedSuiteConfig", "renderer", self.renderer, ("auto", "mujoco", "numpy"))
        RigConfig(width=self.rig_width, height=self.rig_height)
        TourConfig(look_around_views=self.look_around_views)
        self.house_config

    @property
    def house_config(self) -> HouseConfig:
        """The house generator's settings (:func:`suite_house_config`)."""
        return suite_house_config(self.house_preset, self.n_rooms, self.object_density)

    @property
    def house_seeds(self) -> tuple[int, ...]:
        """The house seeds of the suite, ascending."""
        return tuple(range(self.seed, self.seed + self.houses))


@dataclass(frozen=True, slots=True)
class EMEQAConfig:
    """A whole EM-EQA run (written resolved to ``<run>/config.json``).

    Attributes:
        suite: ``"embedded"`` or ``"openeqa"``.
        methods: the method configurations, in table order.
        embedded: the embedded suite's settings.
        openeqa_root: OpenEQA's ``data`` folder (``open-eqa-v0.json``, ``frames/``) for the
            openeqa suite.
        max_questions: answer at most this many questions (openeqa; None: all).
        judge: the judge (module doc).
        reasoner: the reasoner's identity (``"offline"``, or the model, server and prompts digest of
            :func:`~obsgraph.bench.reasoners.backend_identity`), compared when a run resumes.
        room_classifier: where the graph factory's room types come from (``"minilm"``: the
            detected labels; ``"oracle"``: ground truth), recorded with the run.
        progress: show a progress bar.
    """

    suite: Literal["embedded", "openeqa"] = EMBEDDED_SUITE
    methods: tuple[MethodConfig, ...] = ()
    embedded: EmbeddedSuiteConfig = field(default_factory=EmbeddedSuiteConfig)
    openeqa_root: str | None = None
    max_questions: int | None = None
    judge: JudgeKind = "auto"
    reasoner: str = "offline"
    room_classifier: RoomClassifierKind = "minilm"
    progress: bool = True

    def __post_init__(self) -> None:
        check_room_classifier_kind(self.room_classifier, "EMEQAConfig")
        check_choice("EMEQAConfig", "suite", self.suite, (EMBEDDED_SUITE, OPENEQA_SUITE))
        if not self.methods:
            raise ConfigError("an EM-EQA run needs at least one method")
        if self.suite == OPENEQA_SUITE and self.openeqa_root is None:
            raise ConfigError("the openeqa suite needs --openeqa-root DIR (OpenEQA's data folder)")
        check_choice("EMEQAConfig", "judge", self.judge, get_args(JudgeKind))
        if self.suite == OPENEQA_SUITE and self.judge == "exact":
            raise ConfigError("the exact judge needs embedded questions; OpenEQA is scored with LLM-Match")
        check_int("EMEQAConfig", "max_questions", self.max_questions, at_least=1, or_none=True)

    def resolved_dict(self) -> dict[str, Any]:
        """The config as plain JSON data, methods by name and in full."""
        document = config_to_dict(self)
        document["methods"] = [m.name for m in self.methods]
        document["method_configs"] = {m.name: config_to_dict(m) for m in self.methods}
        return document


@dataclass(frozen=True, slots=True)
class EMEQAQuestion:
    """One EM-EQA question, whatever the suite.

    Attributes:
        question_id: unique id (``"1003-004"``, an OpenEQA UUID).
        scene: the house seed or episode folder it is about.
        text: the question.
        answer: the reference answer.
        category: its OpenEQA category.
        kind: the embedded template, or ``""``.
        extra_answers: further accepted answers.
        embedded: the embedded question (exact judge, visual oracle), or None.
    """

    question_id: str
    scene: str
    text: str
    answer: str
    category: str
    kind: str = ""
    extra_answers: tuple[str, ...] = ()
    embedded: EmbeddedQuestion | None = None

    @classmethod
    def from_embedded(cls, question: EmbeddedQuestion) -> EMEQAQuestion:
        """Wrap a generated embedded question."""
        return cls(
            question.question_id,
            str(question.house_seed),
            question.text,
            question.answer,
            question.category,
            question.kind,
            question.extra_answers,
            question,
        )


def suite_house_config(preset: str, n_rooms: int | None, object_density: float) -> HouseConfig:
    """The house generator's settings of a suite: the preset (``"default"`` or ``"hm3d"``),
    ``n_rooms`` rooms (None: the preset's seeded draw) and its object density scaled by
    ``object_density``.

    >>> suite_house_config("hm3d", None, 1.0).n_rooms_range, suite_house_config("default", 5, 2.0).object_density
    ((8, 20), 2.0)

    Raises:
        ConfigError: an unknown preset or a bad setting.
    """
    base = HouseConfig.preset(preset)
    return replace(base, n_rooms=n_rooms, object_density=base.object_density * object_density)


# --- the visual answerer -------------------------------------------------------------------------


class NoVisualAnswerer:
    """A :class:`VisualAnswerer` for data no oracle can see (real episodes offline): it always
    says it cannot tell, so the offline reasoner answers "unknown" instead of guessing."""

    def __repr__(self) -> str:
        return "NoVisualAnswerer()"

    def answer(self, task: Task, evidence: Evidence) -> VisualAnswer:
        """Cannot tell, whatever the evidence."""
        return VisualAnswer(None, 0.0, "cannot tell: no visual answerer for this data (use an LLM reasoner)")

    def describe_goal(self, task: Task) -> str | None:
        """Cannot tell."""
        return None

    def describe_image(self, image: NDArray[np.uint8], instance_ids: NDArray[np.int32] | None) -> tuple[str, ...]:
        """Cannot tell."""
        return ()


# --- one question, one method --------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class MethodOutcome:
    """A method's answer to one question and what it was given.

    Attributes:
        answer: the answer.
        rooms: retrieved room ids.
        classes: task-relevant classes.
        evidence: what the answering model was given.
        retrieved_objects: every object id retrieval named.
        traces: the reasoner queries' traces, in order.
        notes: the retriever's notes.
    """

    answer: Answer
    rooms: tuple[str, ...]
    classes: tuple[str, ...]
    evidence: Evidence
    retrieved_objects: tuple[str, ...]
    traces: tuple[QueryTrace, ...]
    notes: tuple[str, ...] = ()


def frame_evidence(episode: RecordedEpisode, n_frames: int) -> Evidence:
    """``n_frames`` uniformly spaced frames of ``episode`` as views ``V<frame index>`` (images and
    instance ids when the episode has them; no object labels, no crops)."""
    views = []
    for position in uniform_frames(len(episode), n_frames):
        frame = episode.frame(position)
        views.append(ViewEvidence(f"V{frame.frame_index}", frame.rgb, instance_ids=frame.instance_ids))
    return Evidence(views=tuple(views))


def _answered(reasoner: Reasoner, task: Task, evidence: Evidence) -> tuple[Answer, tuple[QueryTrace, ...]]:
    answer = reasoner.answer(task, evidence)
    return answer, (() if answer.trace is None else (answer.trace,))


def answer_with_method(
    method: MethodConfig,
    task: Task,
    reasoner: Reasoner,
    graphs: Mapping[str, SceneGraph],
    episode: RecordedEpisode | None,
) -> MethodOutcome:
    """Gather ``method``'s evidence for ``task`` and answer it (module doc).

    Args:
        method: the method.
        task: the question.
        reasoner: the same reasoner for every method.
        graphs: the scene graphs by memory kind (the method's must be there).
        episode: the recorded tour (``frames`` methods).

    Raises:
        ConfigError: the method's graph or episode is missing.
    """
    if method.strategy == "blind":
        answer, traces = _answered(reasoner, task, Evidence())
        return MethodOutcome(answer, (), (), Evidence(), (), traces)
    if method.strategy == "frames":
        if episode is None:
            raise ConfigError(f"method {method.name} needs the recorded episode")
        evidence = frame_evidence(episode, method.n_frames)
        answer, traces = _answered(reasoner, task, evidence)
        return MethodOutcome(answer, (), (), evidence, (), traces)
    graph = graphs.get(str(method.memory))
    if graph is None:
        raise ConfigError(f"method {method.name} needs the {method.memory} scene graph")
    if method.strategy == "hierarchical":
        retrieval = HierarchicalRetriever(reasoner, method.retrieval).retrieve(task, graph)
        evidence = retrieval.evidence(graph, include_crops=method.retrieval.include_crops)
        if not method.retrieval.include_crops:
            evidence = Evidence(views=evidence.views, rooms=evidence.rooms)
        answer, traces = _answered(reasoner, task, evidence)
        return MethodOutcome(
            answer,
            tuple(map(str, retrieval.rooms)),
            retrieval.classes,
            evidence,
            tuple(map(str, retrieval.objects)),
            retrieval.query_traces + traces,
            retrieval.notes,
        )
    threedmem = cast(ThreeDMemReasoner, reasoner)  # every reasoner backend also asks 3D-Mem's queries
    snapshots = ThreeDMemRetriever(threedmem, method.threedmem).retrieve(task, graph)
    prefilter = tuple(e for e in snapshots.trace if isinstance(e, QueryTrace))
    notes = tuple(e.text for e in snapshots.trace if not isinstance(e, QueryTrace))
    evidence = snapshots.evidence(graph, include_crops=False)
    evidence = Evidence(views=evidence.views)
    if snapshots.is_empty:
        answer, traces = _answered(reasoner, task, evidence)
        return MethodOutcome(answer, (), snapshots.classes, evidence, (), prefilter + traces, notes)
    choice = threedmem.choose_snapshot(task, evidence.views, ())
    answer = Answer(choice.answer or "", choice.reason, choice.trace)
    traces = prefilter + (() if choice.trace is None else (choice.trace,))
    return MethodOutcome(
        answer,
        (),
        snapshots.classes,
        evidence,
        tuple(map(str, snapshots.objects)),
        traces,
        notes + (f"chose snapshot {choice.option_id}",),
    )


# --- the runner ----------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Scene:
    """One house or episode with its questions."""

    scene: str
    questions: tuple[EMEQAQuestion, ...]
    open_episode: Callable[[], RecordedEpisode]
    house: House | None
    graph_dir: Callable[[str], Path | None]


class EMEQARunner:
    """Runs an EM-EQA config into a run folder, resumably (module doc).

    Args:
        config: the run.
        out: the run folder.
        make_reasoner: builds the reasoner of a scene from its visual answerer.
        build_graph: builds a scene graph from an episode (used once per scene and memory kind;
            the graph is cached in the run folder).
        ledger: the LLM ledger, when the reasoner calls an LLM (tokens and calls are its deltas).
    """

    def __init__(
        self,
        config: EMEQAConfig,
        out: str | Path,
        make_reasoner: ReasonerFactory,
        build_graph: GraphFactory,
        ledger: Accounting | None = None,
    ) -> None:
        self.config = config
        self.store = ResultStore(out)
        self._make_reasoner = make_reasoner
        self._build_graph = build_graph
        self._ledger = ledger
        self._scenes: dict[str, _Scene] = {}
        self._questions: list[EQAQuestion] | None = None
        #: Whether a house's tour shows its own bar below the run's (a sequential run with progress).
        self._phase_bars = False

    def __repr__(self) -> str:
        return f"EMEQARunner({self.store.root}, methods={[m.name for m in self.config.methods]})"

    @property
    def judge(self) -> Literal["exact", "llm-match"]:
        """The judge in use (``"auto"`` resolved)."""
        if self.config.judge != "auto":
            return self.config.judge
        return "llm-match" if self._ledger is not None or self.config.suite == OPENEQA_SUITE else "exact"

    def run(self, workers: Workers = Workers(), rebuild: Callable[[], EMEQARunner] | None = None) -> int:
        """Answer every unanswered (question, method) pair; returns how many were answered now.
        Scenes run where ``workers`` says, a parallel run on the runners ``rebuild`` makes
        (:mod:`obsgraph.bench.parallel`).

        Raises:
            ConfigError: another run holds the folder, or it is not a run folder
                (:meth:`ResultStore.lock`), or it holds a run of other settings.
        """
        with self.store.lock():
            self.store.write_config({**self.config.resolved_dict(), "judge_resolved": self.judge})
            self._phase_bars = self.config.progress and workers.sequential
            todo = [(scene, n) for scene in self._scene_ids() if (n := len(self._pending(self._scene(scene))))]
            with tqdm(
                total=sum(n for _, n in todo), desc="em-eqa", unit="answer", disable=not self.config.progress
            ) as bar:
                return run_houses([scene for scene, _ in todo], self, workers, rebuild, bar)

    def run_house(self, house: str, bar: tqdm | None = None) -> int:
        """Answer the scene's unanswered pairs (a house seed as a string, or an OpenEQA episode
        history; the folder must be claimed by this run); returns how many were answered."""
        scene = self._scene(house)
        pending = self._pending(scene)
        if not pending:
            return 0
        for result in self._run_scene(scene, pending, bar):
            self.store.write(result)
            if bar is not None:
                bar.update(1)
        return len(pending)

    def results(self) -> dict[str, tuple[QuestionResult, ...]]:
        """The stored results of the config's methods, by method in table order."""
        return {m.name: self.store.results(m.name) for m in self.config.methods}

    # -- scenes --

    def _pending(self, scene: _Scene) -> list[tuple[EMEQAQuestion, MethodConfig]]:
        return [
            (q, m) for q in scene.questions for m in self.config.methods if not self.store.has(m.name, q.question_id)
        ]

    def _scene_ids(self) -> list[str]:
        if self.config.suite == EMBEDDED_SUITE:
            return [str(seed) for seed in self.config.embedded.house_seeds]
        return list(dict.fromkeys(q.episode_history for q in self._openeqa_questions()))

    def _scene(self, scene_id: str) -> _Scene:
        """A scene, made once per runner (counting what is pending and running it both need it)."""
        if scene_id not in self._scenes:
            self._scenes[scene_id] = self._make_scene(scene_id)
        return self._scenes[scene_id]

    def _make_scene(self, scene_id: str) -> _Scene:
        if self.config.suite == EMBEDDED_SUITE:
            suite = self.config.embedded
            house = generate_house(int(scene_id), suite.house_config)
            generated = generate_questions(
                house, n=suite.questions_per_house, seed=suite.question_seed, config=QuestionConfig()
            )
            folder = self.store.root / "houses" / scene_id
            return _Scene(
                scene_id,
                tuple(EMEQAQuestion.from_embedded(q) for q in generated),
                lambda: tour_opener(house, folder / "tour", suite, progress=self._phase_bars)(),
                house,
                lambda memory: folder / f"graph-{memory}",
            )
        items = tuple(
            EMEQAQuestion(
                q.question_id, q.episode_history, q.question, q.answer, q.category, extra_answers=q.extra_answers
            )
            for q in self._openeqa_questions()
            if q.episode_history == scene_id
        )
        root = Path(str(self.config.openeqa_root))
        folder = contained_path(root / "frames", scene_id, "OpenEQA episode_history")
        if not folder.is_dir():
            raise FormatError(f"episode history {scene_id} is missing: no folder {folder}")
        return _Scene(scene_id, items, lambda: open_episode(folder), None, lambda memory: None)

    def _openeqa_questions(self) -> list[EQAQuestion]:
        """OpenEQA's questions, read once per runner."""
        if self._questions is None:
            questions_file = Path(str(self.config.openeqa_root)) / "open-eqa-v0.json"
            if not questions_file.is_file():
                raise FormatError(f"{questions_file.parent} is not OpenEQA's data folder: no open-eqa-v0.json")
            self._questions = load_openeqa_questions(questions_file)[: self.config.max_questions]
        return self._questions

    # -- one scene --

    def _graph(self, scene: _Scene, memory: MemoryKind, episode: RecordedEpisode) -> SceneGraph:
        folder = scene.graph_dir(memory)
        if folder is None:
            return self._build_graph(episode, memory)
        return cached_graph(folder, lambda: self._build_graph(episode, memory))

    def _run_scene(
        self, scene: _Scene, pending: Sequence[tuple[EMEQAQuestion, MethodConfig]], bar: tqdm | None = None
    ) -> Iterator[QuestionResult]:
        """The results of the scene's pending pairs; before the first, the tour is recorded (or
        opened) and the graphs built (or loaded), each phase named on ``bar``."""

        def phase(text: str) -> None:
            if bar is not None:
                bar.set_postfix_str(f"house {scene.scene}: {text}")

        phase("tour")
        episode = scene.open_episode()
        methods = {m.name: m for _, m in pending}
        graphs: dict[str, SceneGraph] = {}
        for memory in sorted({m.memory for m in methods.values() if m.memory is not None}):
            phase(f"{memory} graph")
            graphs[memory] = self._graph(scene, memory, episode)
        phase("answering")
        answerer: VisualAnswerer = NoVisualAnswerer()
        if scene.house is not None:
            answerer = OracleVisualAnswerer(
                VisualOracle.from_house(scene.house), [q.embedded for q in scene.questions if q.embedded is not None]
            )
        reasoner = self._make_reasoner(answerer)
        for question, method in pending:
            yield self._answer(question, method, reasoner, graphs, episode)

    def _answer(
        self,
        question: EMEQAQuestion,
        method: MethodConfig,
        reasoner: Reasoner,
        graphs: Mapping[str, SceneGraph],
        episode: RecordedEpisode,
    ) -> QuestionResult:
        before = len(self._ledger) if self._ledger is not None else 0
        started = time.perf_counter()
        outcome = answer_with_method(method, Task("eqa", question.text), reasoner, graphs, episode)
        latency_s = time.perf_counter() - started
        calls = self._ledger.records[before:] if self._ledger is not None else ()
        score, correct = self._score(question, outcome.answer.text, reasoner)
        evidence = outcome.evidence
        crops = tuple(o.object_id for o in evidence.objects if o.crop is not None)
        views = tuple(v.view_id for v in evidence.views if v.image is not None)
        return QuestionResult(
            question_id=question.question_id,
            method=method.name,
            scene=question.scene,
            question=question.text,
            category=question.category,
            kind=question.kind,
            answer=outcome.answer.text,
            reference=question.answer,
            extra_answers=question.extra_answers,
            score=score,
            correct=correct,
            judge=self.judge,
            answer_reason=outcome.answer.reason,
            rooms=outcome.rooms,
            classes=outcome.classes,
            views=views,
            objects=crops,
            retrieved_objects=outcome.retrieved_objects,
            images_given=len(views) + len(crops),
            queries=tuple(
                QueryRecord(t.query, t.model, t.prompt_name, t.prompt_hash, t.n_images) for t in outcome.traces
            ),
            llm_calls=len(calls),
            llm_images=sum(c.n_images for c in calls),
            input_tokens=sum(c.input_tokens for c in calls),
            output_tokens=sum(c.output_tokens for c in calls),
            latency_s=latency_s,
            notes=outcome.notes,
        )

    def _score(self, question: EMEQAQuestion, answer: str, reasoner: Reasoner) -> tuple[float, bool | None]:
        if self.judge == "exact":
            if question.embedded is None:
                raise ConfigError("the exact judge needs embedded questions")
            correct = exact_match(answer or None, question.embedded)
            return (100.0 if correct else 0.0), correct
        if not answer.strip():
            return 0.0, None
        mark = reasoner.judge(question.text, question.answer, answer, question.extra_answers)
        return mark.normalised, None


def cached_graph(folder: Path, build: Callable[[], SceneGraph]) -> SceneGraph:
    """The graph saved in ``folder``, or ``build()``'s, saved there. A saved graph that no longer
    loads (a truncated ``arrays.npz``, a damaged ``graph.json``) is rebuilt, with a warning,
    instead of stopping the run."""
    if (folder / GRAPH_FILE).is_file():
        try:
            return SceneGraph.load(folder)
        except FormatError as exc:
            warnings.warn(f"the cached graph in {folder} is damaged ({exc}): building it again", stacklevel=2)
            shutil.rmtree(folder)
    graph = build()
    graph.save(folder)
    return graph


def tour_opener(
    house: House, folder: Path, suite: EmbeddedSuiteConfig, progress: bool = False
) -> Callable[[], RecordedEpisode]:
    """A callable that opens ``house``'s scripted tour in ``folder`` (recorded there with
    ``suite``'s rig the first time, with a progress bar over its rooms when ``progress``; one
    tour per house, shared by every method)."""

    def opened() -> RecordedEpisode:
        if not (folder / "episode.json").is_file():
            rig = RigConfig(width=suite.rig_width, height=suite.rig_height)
            with EmbeddedEnv(house, EmbeddedEnvConfig(rig=rig, render=RenderConfig(backend=suite.renderer))) as env:
                record_tour(
                    env,
                    folder,
                    TourConfig(look_around_views=suite.look_around_views, progress=progress),
                    overwrite=True,
                )
        return open_episode(folder)

    return opened
