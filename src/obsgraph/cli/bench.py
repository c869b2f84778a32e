"""``obsgraph bench em-eqa|a-eqa|goat|graph``: the EM-EQA benchmark (:mod:`obsgraph.bench.em_eqa`) and the
active A-EQA and GOAT benchmarks (:mod:`obsgraph.bench.active`) from the command line.

It reads the flags into the benchmark's configs, its reasoner factory
(:func:`~obsgraph.bench.reasoners.make_reasoner_factory`; ``--reasoner offline``: the
:class:`~obsgraph.reasoning.offline.OfflineReasoner` on MiniLM text embeddings with the embedded
visual oracle as its eyes; ``--reasoner openai``: an :class:`~obsgraph.reasoning.reasoner.LLMReasoner`
on an OpenAI-compatible server, key from ``OPENAI_API_KEY``) and its scene-graph factory
(:func:`~obsgraph.bench.graph_build.make_graph_factory` with oracle perception, or ``--detector
yolo-world --detector-weights FILE`` for OpenEQA's frames, which have no instance ids), runs every method into
``--out``, prints the summary table and writes ``summary.json`` / ``summary.md`` there. A re-run
with the same ``--out`` skips the questions already answered.

``a-eqa`` and ``goat`` (``--suite embedded``) run the agent methods (``obsgraph``, ``3dmem``,
``E1``, ``E2``; ``--method all``) in generated houses with oracle perception; their offline
reasoner's text similarity is MiniLM, or with ``--text-embedder words`` the model-free
:class:`~obsgraph.perception.text.HashedWordEmbedder`.

``graph`` (``--suite embedded``) scores the scene graphs themselves against the generated houses'
ground truth (:mod:`obsgraph.bench.graph_quality`): object precision, recall, duplicates, rooms
matched by floor IoU, view-room assignment, for both memory kinds built by the same factory.
"""

from __future__ import annotations

import argparse
import importlib.util
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any, Protocol, TypeVar

from obsgraph.agent.loop import AGENT_PRESETS, methods_for
from obsgraph.bench.active import ActiveSuiteConfig, HabitatScenesConfig, write_active_summary
from obsgraph.bench.aeqa import AEQAConfig, AEQARunner, format_aeqa_table, summarise_aeqa
from obsgraph.bench.em_eqa import (
    EMBEDDED_SUITE,
    OPENEQA_SUITE,
    REPORTING_SEED,
    EmbeddedSuiteConfig,
    EMEQAConfig,
    EMEQARunner,
    GraphFactory,
)
from obsgraph.bench.embedded_oracle import ROOM_CLASSIFIER_KINDS
from obsgraph.bench.goat import OFFICIAL_SUCCESS_DISTANCE_M, GOATConfig, GOATRunner, format_goat_table, summarise_goat
from obsgraph.bench.graph_build import BuildConfig, make_graph_factory
from obsgraph.bench.graph_quality import (
    GraphQualityConfig,
    GraphQualityRunner,
    format_graph_quality_table,
    summarise_graph_quality,
)
from obsgraph.bench.methods import MemoryKind, parse_methods
from obsgraph.bench.metrics import GOATMetricsConfig
from obsgraph.bench.parallel import RAY_LOCAL, Workers
from obsgraph.bench.reasoners import make_reasoner_factory
from obsgraph.bench.results import format_table, summarise, write_summary
from obsgraph.cli.options import (
    BUILD_FLAGS,
    REASONER_FLAGS,
    add_config_option,
    add_detector_options,
    add_reasoner_options,
    detector_settings,
    naming_flags,
    reasoner_settings,
)
from obsgraph.core.errors import BackendUnavailable, ConfigError
from obsgraph.core.registry import TEXT_EMBEDDERS
from obsgraph.envs.embedded.house import HouseConfig
from obsgraph.envs.recorded import RecordedEpisode
from obsgraph.graph.scene_graph import SceneGraph


class _Runner(Protocol):
    def run(self, workers: Workers = ..., rebuild: Callable[[], Any] | None = None) -> int: ...


#: A benchmark runner type (any of the four).
R = TypeVar("R", bound=_Runner)

__all__ = [
    "BENCH_FLAGS",
    "aeqa_runner",
    "em_eqa_runner",
    "goat_runner",
    "graph_runner",
    "habitat_scenes",
    "parse_agent_methods",
    "register",
]


def _graph_factory(perception: BuildConfig, progress: bool = False) -> GraphFactory:
    """:func:`~obsgraph.bench.graph_build.make_graph_factory`'s graphs, their build errors naming
    the flags (:data:`~obsgraph.cli.options.BUILD_FLAGS`): a run builds them after parsing."""
    build = make_graph_factory(progress=progress, perception=perception)

    def named(episode: RecordedEpisode, memory: MemoryKind) -> SceneGraph:
        with naming_flags(BUILD_FLAGS):
            return build(episode, memory)

    return named


def parse_agent_methods(text: str) -> tuple[str, ...]:
    """Agent methods from a comma-separated list or ``"all"`` (every registered method that runs
    in the agent, registry order), without repeats, in the order given.

    Raises:
        ConfigError: an unknown name, or an empty list.
    """
    names = [n for n in (part.strip() for part in text.split(",")) if n]
    if not names:
        raise ConfigError("no method given; pass --method NAME[,NAME...] or --method all")
    active = methods_for("active")
    if any(n.lower() == "all" for n in names):
        return active
    by_lower = {m.lower(): m for m in active}
    unknown = [n for n in names if n.lower() not in by_lower]
    if unknown:
        raise ConfigError(
            f"unknown agent method(s) {unknown}; choose from {', '.join(active)} or all (methods "
            "such as blind or R1 are EM-EQA's: obsgraph bench em-eqa)"
        )
    return tuple(dict.fromkeys(by_lower[n.lower()] for n in names))


def _add_look_around_option(parser: argparse.ArgumentParser, default: int) -> None:
    """``--look-around-views N``: the tour's views turning in place in each room (EM-EQA and graph quality)."""
    parser.add_argument(
        "--look-around-views",
        type=int,
        default=default,
        metavar="N",
        help="views the tour takes turning in place in each room (default %(default)s)",
    )


def _add_house_options(
    parser: argparse.ArgumentParser, defaults: ActiveSuiteConfig | EmbeddedSuiteConfig | GraphQualityConfig, camera: str
) -> None:
    """The generated houses and the camera: ``--houses --seed --rooms --object-density --width
    --height --renderer`` with ``defaults``' values (``camera`` names the images in the help)."""
    parser.add_argument(
        "--houses",
        type=int,
        metavar="N",
        default=defaults.houses,
        help="number of generated houses (default %(default)s)",
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=defaults.seed,
        metavar="S",
        help=f"first house seed (default %(default)s: development houses; the README's tables use {REPORTING_SEED})",
    )
    parser.add_argument(
        "--rooms", type=int, default=None, metavar="N", help="rooms per house (default: drawn from each house's seed)"
    )
    parser.add_argument(
        "--object-density",
        type=float,
        metavar="X",
        default=defaults.object_density,
        help="scales the house preset's objects per room (default %(default)s)",
    )
    parser.add_argument(
        "--width",
        type=int,
        default=defaults.rig_width,
        metavar="PX",
        help=f"{camera} image width in pixels (default %(default)s)",
    )
    parser.add_argument(
        "--height",
        type=int,
        default=defaults.rig_height,
        metavar="PX",
        help=f"{camera} image height in pixels (default %(default)s)",
    )
    parser.add_argument(
        "--renderer",
        choices=["auto", "mujoco", "numpy"],
        default=defaults.renderer,
        help="auto: MuJoCo through EGL, else the numpy ray caster; mujoco; numpy (default %(default)s)",
    )


#: The dense embedded suite: houses of the ``hm3d`` preset (8–20 rooms, ~40 objects a room).
HM3D_SUITE = "embedded-hm3d"
#: The embedded suites and the house preset each generates.
EMBEDDED_SUITES: dict[str, str] = {EMBEDDED_SUITE: "default", HM3D_SUITE: "hm3d"}
_HM3D_ROOMS = HouseConfig.hm3d().n_rooms_range
_EMBEDDED_HELP = (
    f"{EMBEDDED_SUITE}: generated houses (default); {HM3D_SUITE}: denser houses as full as HM3D's "
    f"({_HM3D_ROOMS[0]}-{_HM3D_ROOMS[1]} rooms, open plan, ~40 objects a room with small things on and "
    "in furniture)"
)

#: The flags of the benchmark settings, by the config field (or phrase of a message) each sets,
#: for errors (:func:`~obsgraph.cli.options.naming_flags`); the reasoner's and the detector's too.
BENCH_FLAGS: dict[str, str] = {
    "houses": "--houses",
    "seed": "--seed",
    "n_rooms": "--rooms",
    "object_density": "--object-density",
    "rig_width": "--width",
    "rig_height": "--height",
    "RigConfig.width": "--width",
    "RigConfig.height": "--height",
    "questions_per_house": "--questions-per-house",
    "question_seed": "--question-seed",
    "look_around_views": "--look-around-views",
    "max_questions": "--max-questions",
    "max_steps": "--max-steps",
    "start_seed": "--start-seed",
    "subtasks_per_episode": "--subtasks",
    "goal_seed": "--goal-seed",
    "success_distance_m": "--success-distance",
    "min_pixels": "--min-pixels",
    "room_iou": "--room-iou",
    "max_episodes": "--max-episodes",
    "Workers.n": "--workers",
    "Workers.ray": "--ray",
    "Workers.gpus_per_task": "--ray-gpus",
    "local workers (n > 1)": "--workers N",
    "openeqa_root": "--openeqa-root",
    **BUILD_FLAGS,
}
BENCH_FLAGS.update(REASONER_FLAGS)

#: The real suites of ``a-eqa`` and ``goat`` (run in habitat-sim) and what each reads.
AEQA_SUITES: dict[str, str] = {"aeqa184": "184", "aeqa41": "41"}
GOAT_SUITES: tuple[str, ...] = ("goat-val-unseen",)


def _add_active_options(parser: argparse.ArgumentParser, real_suites: tuple[str, ...], budget_of: str) -> None:
    defaults = ActiveSuiteConfig()
    parser.add_argument(
        "--suite",
        choices=[*EMBEDDED_SUITES, *real_suites],
        default=EMBEDDED_SUITE,
        help=f"{_EMBEDDED_HELP}; {', '.join(real_suites)}: the paper's benchmark on HM3D in "
        "habitat-sim (needs --env habitat --scenes --data)",
    )
    parser.add_argument(
        "--env",
        choices=["embedded", "habitat"],
        default=None,
        help="the simulator: embedded (the embedded suite's, default) or habitat (the real suites'; "
        "habitat-sim installed with conda)",
    )
    parser.add_argument(
        "--scenes",
        type=Path,
        default=None,
        metavar="HM3D_DIR",
        help="habitat: the HM3D v0.2 folder (train/, val/, hm3d_annotated_basis.scene_dataset_config.json)",
    )
    parser.add_argument(
        "--data",
        type=Path,
        default=None,
        metavar="DATA_DIR",
        help="habitat: the benchmark files (open-eqa/..., goat-bench/val_unseen/content/; README)",
    )
    parser.add_argument(
        "--scene",
        action="append",
        default=None,
        metavar="SCENE",
        help="habitat: run only this scene (NNNNN-hash; repeatable; default: every scene)",
    )
    parser.add_argument(
        "--max-episodes", type=int, default=None, metavar="N", help="habitat: run at most N episodes (default all)"
    )
    parser.add_argument(
        "--gpu-device-id", type=int, default=0, metavar="N", help="habitat: habitat-sim's GPU (default %(default)s)"
    )
    parser.add_argument(
        "--method",
        default="all",
        metavar="M[,M2...]|all",
        help="agent methods, or all (default %(default)s): "
        + "; ".join(f"{name}: {AGENT_PRESETS[name].description}" for name in methods_for("active")),
    )
    parser.add_argument("--out", type=Path, required=True, metavar="RUN_DIR", help="run folder (resumable)")
    _add_house_options(parser, defaults, "rig")
    parser.add_argument(
        "--max-steps",
        type=int,
        metavar="N",
        default=defaults.max_steps,
        help=f"move budget {budget_of} (default %(default)s)",
    )
    parser.add_argument(
        "--text-embedder",
        choices=TEXT_EMBEDDERS.names(),
        default="minilm",
        help="the offline reasoner's text similarity: " + TEXT_EMBEDDERS.describe(default="minilm"),
    )
    _add_room_classifier_option(parser)
    add_reasoner_options(parser)
    _add_worker_options(parser)
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def habitat_scenes(args: argparse.Namespace) -> HabitatScenesConfig | None:
    """The Habitat scenes of parsed ``bench a-eqa|goat`` arguments, or None for the embedded suite.

    Raises:
        ConfigError: a real suite without ``--env habitat``, ``--scenes`` or ``--data`` (or with a
            folder that does not exist), or habitat options with the embedded suite.
        BackendUnavailable: a real suite and habitat-sim is not installed (how to get it).
    """
    env = args.env or ("embedded" if args.suite in EMBEDDED_SUITES else "habitat")
    if args.suite in EMBEDDED_SUITES:
        if env != "embedded" or args.scenes is not None or args.data is not None or args.scene is not None:
            raise ConfigError(
                "--suite embedded runs in the embedded simulator; --env habitat, --scenes, --data and "
                "--scene are for the real suites (--suite " + " or ".join([*AEQA_SUITES, *GOAT_SUITES]) + ")"
            )
        return None
    if env != "habitat":
        raise ConfigError(f"--suite {args.suite} runs on HM3D scenes in habitat-sim: pass --env habitat")
    for flag, folder, what in (
        (
            "--scenes",
            args.scenes,
            "the HM3D v0.2 scenes folder (https://aihabitat.org/datasets/"
            "hm3d-semantics/, with its scene dataset config)",
        ),
        ("--data", args.data, "the benchmark files folder (README: 'The paper's benchmarks')"),
    ):
        if folder is None:
            raise ConfigError(f"--suite {args.suite} needs {flag} DIR: {what}")
        if not folder.is_dir():
            raise ConfigError(f"{flag} {folder} is not a folder: {what}")
    if importlib.util.find_spec("habitat_sim") is None:
        from obsgraph.envs.habitat import HABITAT_INSTALL_HINT

        raise BackendUnavailable("habitat_sim", "habitat", install=HABITAT_INSTALL_HINT)
    return HabitatScenesConfig(
        str(args.scenes.resolve()),
        str(args.data.resolve()),
        tuple(args.scene or ()),
        args.max_episodes,
        args.gpu_device_id,
    )


def _add_worker_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--workers",
        type=int,
        default=1,
        metavar="N",
        help="run the houses in N local processes (default %(default)s: one after the other); the "
        "records are the same as a sequential run's",
    )
    parser.add_argument(
        "--ray",
        nargs="?",
        const=RAY_LOCAL,
        default=None,
        metavar="ADDRESS",
        help="run each house as a Ray task: on a Ray instance started here (no ADDRESS) or on the "
        "cluster at ADDRESS (e.g. auto); needs pip install 'obsgraph[ray]'",
    )
    parser.add_argument(
        "--ray-gpus",
        type=float,
        default=0.0,
        metavar="G",
        help="GPUs each Ray task asks for, e.g. 1 per Habitat worker (default %(default)s)",
    )


def _run_where_asked(args: argparse.Namespace, make_runner: Callable[[argparse.Namespace], R]) -> tuple[R, int]:
    """The runner of ``args`` and how many records its run made now, its houses run where
    ``--workers`` / ``--ray`` say; each worker rebuilds the runner with ``make_runner``."""
    with naming_flags(BENCH_FLAGS):
        workers = Workers(n=args.workers, ray=args.ray, gpus_per_task=args.ray_gpus)
        runner = make_runner(args)
    return runner, runner.run(workers, partial(make_runner, args))


def _phase_bars(args: argparse.Namespace) -> bool:
    """Whether a run shows a bar for each long phase of a house (its tour, its graphs) below the
    run's bar: with progress shown and the houses run here, one after the other (a parallel run's
    workers show none)."""
    return not args.no_progress and args.workers == 1 and args.ray is None


def _add_room_classifier_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--room-classifier",
        choices=ROOM_CLASSIFIER_KINDS,
        default="minilm",
        help="room types from the detected labels (minilm) or the ground truth (oracle, an ablation) "
        "(default %(default)s)",
    )


def _active_suite(args: argparse.Namespace) -> ActiveSuiteConfig:
    return ActiveSuiteConfig(
        houses=args.houses,
        seed=args.seed,
        n_rooms=args.rooms,
        object_density=args.object_density,
        rig_width=args.width,
        rig_height=args.height,
        renderer=args.renderer,
        max_steps=args.max_steps,
        room_classifier=args.room_classifier,
        house_preset=EMBEDDED_SUITES.get(args.suite, "default"),
    )


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``bench`` with its ``em-eqa``, ``a-eqa``, ``goat`` and ``graph`` sub-commands."""
    bench = subparsers.add_parser("bench", help="run a benchmark")
    tasks = bench.add_subparsers(dest="bench_task", metavar="TASK", required=True)
    em = tasks.add_parser("em-eqa", help="episodic-memory EQA: answer questions from a recorded tour")
    em.add_argument(
        "--suite",
        choices=[*EMBEDDED_SUITES, OPENEQA_SUITE],
        default=EMBEDDED_SUITE,
        help=f"{_EMBEDDED_HELP}, each toured once; {OPENEQA_SUITE}: OpenEQA's recorded histories (--openeqa-root)",
    )
    em.add_argument(
        "--method",
        default="obsgraph",
        metavar="M[,M2...]|all",
        help="methods (default %(default)s), or all: "
        + "; ".join(f"{name}: {AGENT_PRESETS[name].description}" for name in methods_for("em-eqa")),
    )
    em.add_argument("--out", type=Path, required=True, metavar="RUN_DIR", help="run folder (resumable)")
    defaults = EmbeddedSuiteConfig()
    _add_house_options(em, defaults, "embedded: tour")
    em.add_argument(
        "--questions-per-house",
        type=int,
        default=defaults.questions_per_house,
        metavar="N",
        help="questions generated per house (default %(default)s)",
    )
    em.add_argument(
        "--question-seed",
        type=int,
        default=defaults.question_seed,
        metavar="S",
        help="seed of the question draw (default %(default)s)",
    )
    _add_look_around_option(em, defaults.look_around_views)
    em.add_argument(
        "--openeqa-root",
        type=Path,
        default=None,
        metavar="DIR",
        help="openeqa: OpenEQA's data folder (open-eqa-v0.json, frames/)",
    )
    em.add_argument(
        "--max-questions",
        type=int,
        default=None,
        metavar="N",
        help="openeqa: answer at most N questions (default: all)",
    )
    add_detector_options(em)
    _add_room_classifier_option(em)
    em.add_argument(
        "--judge",
        choices=["auto", "exact", "llm-match"],
        default="auto",
        help="auto: LLM-Match with an LLM, else exact answers (embedded) (default %(default)s)",
    )
    add_reasoner_options(em)
    _add_worker_options(em)
    em.add_argument("--no-progress", action="store_true", help="no progress bars")
    add_config_option(em)
    em.set_defaults(handler=_cmd_em_eqa)
    aeqa = tasks.add_parser("a-eqa", help="active EQA: explore a house to answer a question")
    _add_active_options(aeqa, tuple(AEQA_SUITES), "per episode")
    aeqa_defaults = AEQAConfig()
    aeqa.add_argument(
        "--questions-per-house",
        type=int,
        default=aeqa_defaults.questions_per_house,
        metavar="N",
        help="embedded: questions generated per house; those without evidence are dropped (default %(default)s)",
    )
    aeqa.add_argument(
        "--question-seed",
        type=int,
        default=aeqa_defaults.question_seed,
        metavar="S",
        help="embedded: seed of the question draw (default %(default)s)",
    )
    aeqa.add_argument(
        "--start-seed",
        type=int,
        metavar="S",
        default=aeqa_defaults.start_seed,
        help="embedded: seed of the start poses (default %(default)s)",
    )
    aeqa.add_argument(
        "--judge",
        choices=["auto", "exact", "llm-match"],
        default="auto",
        help="auto: LLM-Match with an LLM, else exact answers (default %(default)s)",
    )
    add_config_option(aeqa)
    aeqa.set_defaults(handler=_cmd_a_eqa)
    goat = tasks.add_parser("goat", help="GOAT: find a sequence of goals (category, description, image)")
    _add_active_options(goat, GOAT_SUITES, "per subtask")
    goat_defaults = GOATConfig()
    goat.add_argument(
        "--subtasks",
        type=int,
        metavar="N",
        default=goat_defaults.subtasks_per_episode,
        help="subtasks per episode (default %(default)s)",
    )
    goat.add_argument(
        "--goal-seed",
        type=int,
        metavar="S",
        default=goat_defaults.goal_seed,
        help="embedded: seed of the goal draw (default %(default)s)",
    )
    goat.add_argument(
        "--success-distance",
        type=float,
        metavar="M",
        default=goat_defaults.success_distance_m,
        help=f"success threshold in metres (default %(default)s, as 3D-Mem; every run also reports "
        f"{OFFICIAL_SUCCESS_DISTANCE_M:g} m, GOAT-Bench's)",
    )
    goat.add_argument(
        "--episodes",
        choices=["first", "all"],
        default="first",
        help="goat-val-unseen: each scene's first episode (first: 3D-Mem's 1/10 subset, 36 episodes) "
        "or all 360 (default %(default)s)",
    )
    add_config_option(goat)
    goat.set_defaults(handler=_cmd_goat)
    graph = tasks.add_parser("graph", help="graph quality: score the scene graphs against the house's ground truth")
    graph_defaults = GraphQualityConfig()
    graph.add_argument("--suite", choices=list(EMBEDDED_SUITES), default=EMBEDDED_SUITE, help=_EMBEDDED_HELP)
    graph.add_argument("--out", type=Path, required=True, metavar="RUN_DIR", help="run folder (resumable)")
    _add_house_options(graph, graph_defaults, "tour")
    _add_look_around_option(graph, graph_defaults.look_around_views)
    graph.add_argument(
        "--min-pixels",
        type=int,
        metavar="N",
        default=graph_defaults.min_pixels,
        help="pixels in a tour frame for an object to count as seen (default %(default)s)",
    )
    graph.add_argument(
        "--room-iou",
        type=float,
        metavar="IOU",
        default=graph_defaults.room_iou,
        help="floor IoU for a graph room to match a real room (default %(default)s)",
    )
    _add_room_classifier_option(graph)
    _add_worker_options(graph)
    graph.add_argument("--no-progress", action="store_true", help="no progress bars")
    add_config_option(graph)
    graph.set_defaults(handler=_cmd_graph)


def em_eqa_runner(args: argparse.Namespace) -> EMEQARunner:
    """The EM-EQA runner of parsed ``bench em-eqa`` arguments (also what each parallel worker
    builds: :mod:`obsgraph.bench.parallel`)."""
    methods = parse_methods(args.method)
    suite = EmbeddedSuiteConfig(
        houses=args.houses,
        seed=args.seed,
        questions_per_house=args.questions_per_house,
        question_seed=args.question_seed,
        rig_width=args.width,
        rig_height=args.height,
        renderer=args.renderer,
        look_around_views=args.look_around_views,
        n_rooms=args.rooms,
        object_density=args.object_density,
        house_preset=EMBEDDED_SUITES.get(args.suite, "default"),
    )
    make_reasoner, ledger, description = make_reasoner_factory(**reasoner_settings(args))
    config = EMEQAConfig(
        suite=EMBEDDED_SUITE if args.suite in EMBEDDED_SUITES else args.suite,
        methods=methods,
        embedded=suite,
        openeqa_root=None if args.openeqa_root is None else str(args.openeqa_root.resolve()),
        max_questions=args.max_questions,
        judge=args.judge,
        reasoner=description,
        room_classifier=args.room_classifier,
        progress=not args.no_progress,
    )
    perception = BuildConfig(**detector_settings(args), room_classifier=args.room_classifier)
    factory = _graph_factory(perception, progress=_phase_bars(args))
    return EMEQARunner(config, args.out, make_reasoner, factory, ledger=ledger)


def _cmd_em_eqa(args: argparse.Namespace) -> int:
    runner, answered = _run_where_asked(args, em_eqa_runner)
    suite, description = runner.config.embedded, runner.config.reasoner
    summaries = summarise(runner.results(), seed=suite.seed)
    write_summary(runner.store, summaries)
    scope = (
        f"{args.suite} houses {suite.seed}..{suite.seed + suite.houses - 1}"
        if args.suite in EMBEDDED_SUITES
        else f"OpenEQA at {args.openeqa_root}"
    )
    print(
        f"EM-EQA ({scope}; reasoner {description}; judge {runner.judge}); {answered} answered now, "
        f"results in {args.out}"
    )
    print(format_table(summaries))
    return 0


def aeqa_runner(args: argparse.Namespace) -> AEQARunner:
    """The A-EQA runner of parsed ``bench a-eqa`` arguments (also what each parallel worker builds)."""
    make_reasoner, ledger, description = make_reasoner_factory(**reasoner_settings(args))
    habitat = habitat_scenes(args)
    config = AEQAConfig(
        methods=parse_agent_methods(args.method),  # type: ignore[arg-type]  # agent Method names
        suite=_active_suite(args),
        questions_per_house=args.questions_per_house,
        question_seed=args.question_seed,
        start_seed=args.start_seed,
        judge=args.judge,
        reasoner=description,
        progress=not args.no_progress,
        habitat=habitat,
        subset=AEQA_SUITES.get(args.suite),  # type: ignore[arg-type]  # AEQASubset names
    )
    return AEQARunner(config, args.out, make_reasoner, ledger=ledger)


def _cmd_a_eqa(args: argparse.Namespace) -> int:
    runner, ran = _run_where_asked(args, aeqa_runner)
    config, description = runner.config, runner.config.reasoner
    summaries = summarise_aeqa(runner.results(), seed=config.suite.seed)
    table = format_aeqa_table(summaries)
    write_active_summary(args.out, summaries, table)
    print(
        f"A-EQA ({_scope(args, runner.scenes())}; reasoner {description}; judge {runner.judge}); {ran} episodes "
        f"run now, results in {args.out}"
    )
    print(table)
    return 0


def _scope(args: argparse.Namespace, scenes: tuple[str, ...]) -> str:
    """What a run covered, for its first line: the houses, or the suite's scenes."""
    if args.suite in EMBEDDED_SUITES:
        return f"{args.suite} houses {args.seed}..{args.seed + args.houses - 1}"
    return f"{args.suite}: {len(scenes)} HM3D scene(s) in {args.scenes}"


def goat_runner(args: argparse.Namespace) -> GOATRunner:
    """The GOAT runner of parsed ``bench goat`` arguments (also what each parallel worker builds)."""
    make_reasoner, ledger, description = make_reasoner_factory(**reasoner_settings(args))
    habitat = habitat_scenes(args)
    config = GOATConfig(
        methods=parse_agent_methods(args.method),  # type: ignore[arg-type]  # agent Method names
        suite=_active_suite(args),
        subtasks_per_episode=args.subtasks,
        goal_seed=args.goal_seed,
        success_distance_m=args.success_distance,
        reasoner=description,
        progress=not args.no_progress,
        habitat=habitat,
        split_index=0 if habitat is not None and args.episodes == "first" else None,
    )
    return GOATRunner(config, args.out, make_reasoner, ledger=ledger)


def _cmd_goat(args: argparse.Namespace) -> int:
    runner, ran = _run_where_asked(args, goat_runner)
    config, description = runner.config, runner.config.reasoner
    results = runner.results()
    summaries = summarise_goat(results, GOATMetricsConfig(config.success_distance_m), seed=config.suite.seed)
    table = format_goat_table(summaries)
    if config.success_distance_m != OFFICIAL_SUCCESS_DISTANCE_M:
        official = summarise_goat(results, GOATMetricsConfig(OFFICIAL_SUCCESS_DISTANCE_M), seed=config.suite.seed)
        table += (
            f"\n\nsuccess within {OFFICIAL_SUCCESS_DISTANCE_M:g} m (GOAT-Bench's threshold):\n"
            + format_goat_table(official)
        )
    write_active_summary(args.out, summaries, table)
    print(
        f"GOAT ({_scope(args, runner.scenes())}; reasoner {description}; success within "
        f"{config.success_distance_m:g} m); {ran} subtasks run now, results in {args.out}"
    )
    print(table)
    return 0


def graph_runner(args: argparse.Namespace) -> GraphQualityRunner:
    """The graph-quality runner of parsed ``bench graph`` arguments (also what each parallel
    worker builds)."""
    config = GraphQualityConfig(
        houses=args.houses,
        seed=args.seed,
        rig_width=args.width,
        rig_height=args.height,
        renderer=args.renderer,
        look_around_views=args.look_around_views,
        n_rooms=args.rooms,
        object_density=args.object_density,
        min_pixels=args.min_pixels,
        room_iou=args.room_iou,
        room_classifier=args.room_classifier,
        progress=not args.no_progress,
        house_preset=EMBEDDED_SUITES[args.suite],
    )
    factory = _graph_factory(BuildConfig(room_classifier=args.room_classifier))
    return GraphQualityRunner(config, args.out, factory)


def _cmd_graph(args: argparse.Namespace) -> int:
    runner, made = _run_where_asked(args, graph_runner)
    config = runner.config
    summaries = summarise_graph_quality(runner.results())
    table = format_graph_quality_table(summaries)
    write_active_summary(args.out, summaries, table)
    print(
        f"graph quality (houses {config.seed}..{config.seed + config.houses - 1}; room classifier "
        f"{config.room_classifier}); {made} graphs scored now, results in {args.out}"
    )
    print(table)
    return 0
