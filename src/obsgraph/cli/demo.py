"""``obsgraph demo``: one active episode end to end, on a CPU, in seconds.

The command generates a small embedded house (``--rooms``, default
:data:`~obsgraph.bench.demo.DEMO_ROOMS`), generates its questions, picks one that has to be
explored for (:func:`~obsgraph.bench.demo.pick_question`), and runs the ObsGraph loop
(:class:`~obsgraph.agent.loop.Agent`) with oracle perception
(:func:`~obsgraph.bench.embedded_oracle.embedded_perception`) and the offline reasoner. The
reasoner's text similarity is MiniLM (:class:`~obsgraph.perception.text.MiniLMTextEmbedder`,
bundled weights) by default; ``--text-embedder words`` uses
:class:`~obsgraph.perception.text.HashedWordEmbedder` instead, which needs no model (for tests
and machines without torch). The text embedder, the reasoner and the environment are made by
name from :mod:`obsgraph.core.registry` (``--text-embedder`` takes any
:data:`~obsgraph.core.registry.TEXT_EMBEDDERS` name).

It prints each step (the option chosen and why, the path so far), the answer, whether it matches
the reference (:func:`~obsgraph.envs.embedded.questions.exact_match`) and the path length, and
writes to ``--out``: ``report.html`` (:mod:`obsgraph.viz.episode_report`), ``episode_map.png``,
``trace.json`` (:class:`~obsgraph.agent.trace.EpisodeTrace`), ``graph/`` (the builder's save,
readable by ``obsgraph show`` and ``obsgraph ask``, with the house beside it as
``graph/house.json``) and ``demo.json`` (:data:`DEMO_FILE`: the
settings it ran with, the question and the outcome). With ``--rerun FILE.rrd`` it also writes a
Rerun recording of the episode (:func:`~obsgraph.viz.rerun_log.write_episode_recording`: the
steps on a ``step`` timeline, the graph at the end; open it with ``rerun FILE.rrd``).

**One seed, one house?** The demo's house always has ``--rooms`` rooms (5 by default), whereas
``obsgraph sim`` draws the room count from the seed; so ``demo --seed S`` is the house of ``sim
house --seed S --rooms 5``, not of ``sim house --seed S`` (both help texts say so).
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from obsgraph import __version__
from obsgraph.agent.loop import METHODS
from obsgraph.agent.trace import StepTrace
from obsgraph.bench.active import make_agent
from obsgraph.bench.demo import DEMO_ROOMS, pick_question
from obsgraph.bench.embedded_oracle import embedded_perception
from obsgraph.bench.episode import EpisodeResult, run_episode
from obsgraph.bench.graph_build import HOUSE_FILE
from obsgraph.cli.main import add_rerun_option
from obsgraph.cli.options import add_config_option, naming_flags
from obsgraph.core.checks import check_choice, check_int
from obsgraph.core.config import config_from_dict, config_to_dict
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.registry import ENVIRONMENTS, REASONERS, TEXT_EMBEDDERS
from obsgraph.envs.embedded.env import EmbeddedEnv, RigConfig
from obsgraph.envs.embedded.house import House, HouseConfig, generate_house
from obsgraph.envs.embedded.plan import floor_plan
from obsgraph.envs.embedded.questions import EmbeddedQuestion, exact_match, generate_questions
from obsgraph.graph.io import GRAPH_FILE
from obsgraph.reasoning.reasoner import Task
from obsgraph.viz.episode_report import EpisodeOutcome, write_episode_report
from obsgraph.viz.rerun_log import require_rerun, write_episode_recording

__all__ = [
    "DEMO_FILE",
    "DEMO_FLAGS",
    "DemoConfig",
    "register",
    "run_demo",
    "step_line",
]

#: What the demo writes beside its report: the settings it ran with, the question and the outcome.
DEMO_FILE = "demo.json"


@dataclass(frozen=True, slots=True)
class DemoConfig:
    """The options of ``obsgraph demo``.

    Attributes:
        seed: house seed (and question seed).
        n_rooms: rooms of the house.
        question_index: the question (position in the generated list), or None:
            :func:`~obsgraph.bench.demo.pick_question`.
        max_steps: the agent's move budget.
        method: the agent's method.
        width: rig image width in pixels.
        height: rig image height in pixels.
        renderer: ``"auto"`` (MuJoCo, numpy fallback), ``"mujoco"`` or ``"numpy"``.
        text_embedder: a :data:`~obsgraph.core.registry.TEXT_EMBEDDERS` name: ``"minilm"`` or
            ``"words"`` (:class:`~obsgraph.perception.text.HashedWordEmbedder`).
    """

    seed: int = 0
    n_rooms: int = DEMO_ROOMS
    question_index: int | None = None
    max_steps: int = 50
    method: Literal["obsgraph", "3dmem", "E1", "E2"] = "obsgraph"
    width: int = 240
    height: int = 180
    renderer: Literal["auto", "mujoco", "numpy"] = "auto"
    text_embedder: str = "minilm"

    def __post_init__(self) -> None:
        for name in ("seed", "max_steps"):
            check_int("DemoConfig", name, getattr(self, name), at_least=0)
        check_int("DemoConfig", "question_index", self.question_index, at_least=0, or_none=True)
        check_choice("DemoConfig", "method", self.method, METHODS)
        TEXT_EMBEDDERS.get_entry(self.text_embedder)  # an unknown name lists the known ones
        HouseConfig(n_rooms=self.n_rooms)  # checked now, not after the house is made
        RigConfig(width=self.width, height=self.height)


def step_line(step: StepTrace) -> str:
    """One printed line per step: ``step 3: chose F2 (frontier) — reason; path 2.0 m``."""
    if step.choice is not None:
        what = f"chose {step.choice.option_id} ({step.choice.kind})"
        if step.choice.refinement_strategy is not None:
            what += f" {step.choice.refinement_strategy} on {step.choice.refinement_region!r}"
        reason = step.choice.reason
    else:
        what = f"stop ({step.stop_reason})"
        reason = step.termination.reason if step.termination is not None and step.termination.stop else ""
        reason = f"answer {step.action.answer!r}" + (f": {reason}" if reason else "")
    options = " ".join(o.option_id for o in step.options)
    offered = f" [options: {options}]" if options else ""
    return f"step {step.step}: {what} — {reason}{offered}; path {step.path_length_m:.1f} m"


def run_demo(
    config: DemoConfig,
    out: Path | None = None,
    echo=print,  # noqa: ANN001
    rerun: Path | None = None,
) -> tuple[EpisodeResult, EmbeddedQuestion, House]:
    """Run the demo episode (module docstring); ``echo`` receives each printed line.

    Args:
        config: the demo's options.
        out: the folder of the report, the trace, the graph and the house, or None.
        echo: receives each printed line.
        rerun: a ``.rrd`` file for a Rerun recording of the episode, or None.

    Returns:
        The episode result, the question and the house.

    Raises:
        BackendUnavailable: ``rerun`` is given and the Rerun SDK is not installed (before the
            episode runs).
    """
    if rerun is not None:
        require_rerun()
    house = generate_house(config.seed, config_from_dict(HouseConfig, {"n_rooms": config.n_rooms}))
    rig = {"width": config.width, "height": config.height}
    env: EmbeddedEnv = ENVIRONMENTS.create("embedded", house=house, rig=rig, render={"backend": config.renderer})
    try:
        questions = generate_questions(house, seed=config.seed)
        if config.question_index is None:
            question = pick_question(questions, env.reset())
        elif config.question_index < len(questions):
            question = questions[config.question_index]
        else:
            raise ConfigError(
                f"question index {config.question_index} is out of range: the house has {len(questions)} questions"
            )
        echo(
            f"house {config.seed}: {len(house.rooms)} rooms ({', '.join(r.name for r in house.rooms)}), "
            f"{len(house.objects)} objects; renderer {config.renderer}"
        )
        echo(f"question ({question.kind}): {question.text}")
        perception = embedded_perception(house, questions)
        reasoner = REASONERS.create(
            "offline",
            text_embedder=TEXT_EMBEDDERS.create(config.text_embedder),
            visual_answerer=perception.visual_answerer,
        )
        agent = make_agent(env, config.method, config.max_steps, reasoner, perception)
        result = run_episode(env, agent, Task("eqa", question.text), max_steps=config.max_steps)
    finally:
        env.close()
    for step in result.trace.steps:
        echo(step_line(step))
    correct = exact_match(result.answer, question)
    echo(f"answer: {result.answer} (reference: {question.answer}) — {'correct' if correct else 'wrong'}")
    echo(
        f"path length {result.path_length_m:.1f} m in {result.steps} steps, stopped by {result.stopped_by}; "
        f"{result.trace.n_queries} reasoner queries"
    )
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        graph_dir = out / "graph"
        if graph_dir.exists():
            if not (graph_dir / GRAPH_FILE).is_file():
                raise FormatError(f"{graph_dir} exists and is not a graph folder; refusing to replace it")
            shutil.rmtree(graph_dir)
        agent.builder.save(graph_dir)
        house.save(graph_dir / HOUSE_FILE)  # beside the graph, where `obsgraph ask` and `show` read it
        result.trace.write(out / "trace.json")
        document = {
            "format": "obsgraph-demo",
            "version": 1,
            "created_by": f"obsgraph {__version__}",
            "settings": config_to_dict(config),
            "house_rooms": len(house.rooms),
            "question": {"text": question.text, "kind": question.kind, "answer": question.answer},
            "answer": result.answer,
            "correct": correct,
            "steps": result.steps,
            "path_length_m": result.path_length_m,
            "stopped_by": result.stopped_by,
        }
        (out / DEMO_FILE).write_text(json.dumps(document, indent=1))
        page = write_episode_report(
            out,
            result.trace,
            agent.graph,
            floor_plan(house),
            EpisodeOutcome(question.answer, correct),
            title=f"ObsGraph demo: {question.text}",
        )
        echo(f"report: {page}")
    if rerun is not None:
        recording = write_episode_recording(rerun, result.trace, agent.graph, name=f"ObsGraph demo: {question.text}")
        echo(f"rerun recording: {recording} (open it with: rerun {recording})")
    return result, question, house


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``obsgraph demo``."""
    defaults = DemoConfig()
    demo = subparsers.add_parser("demo", help="run one active episode in a generated house and write its report")
    demo.add_argument(
        "--seed", type=int, metavar="S", default=defaults.seed, help="house and question seed (default %(default)s)"
    )
    demo.add_argument(
        "--rooms",
        type=int,
        metavar="N",
        default=defaults.n_rooms,
        help="rooms of the house (default %(default)s for every seed; obsgraph sim draws the number "
        "from the seed instead, so demo --seed S is the house of sim --seed S --rooms %(default)s)",
    )
    demo.add_argument(
        "--question-index",
        type=int,
        default=None,
        metavar="N",
        help="which generated question (default: one whose target is not visible from the start)",
    )
    demo.add_argument(
        "--max-steps",
        type=int,
        metavar="N",
        default=defaults.max_steps,
        help="move budget (default %(default)s, as 3D-Mem)",
    )
    demo.add_argument(
        "--method", choices=list(METHODS), default=defaults.method, help="agent method (default %(default)s)"
    )
    demo.add_argument(
        "--width",
        type=int,
        metavar="PX",
        default=defaults.width,
        help="rig image width in pixels (default %(default)s)",
    )
    demo.add_argument(
        "--height",
        type=int,
        metavar="PX",
        default=defaults.height,
        help="rig image height in pixels (default %(default)s)",
    )
    demo.add_argument(
        "--renderer",
        choices=["auto", "mujoco", "numpy"],
        default=defaults.renderer,
        help="auto: MuJoCo through EGL, else the numpy ray caster; mujoco; numpy (default %(default)s)",
    )
    demo.add_argument(
        "--text-embedder",
        choices=TEXT_EMBEDDERS.names(),
        default=defaults.text_embedder,
        help="the offline reasoner's text similarity: " + TEXT_EMBEDDERS.describe(default="minilm"),
    )
    demo.add_argument(
        "--out",
        type=Path,
        default=Path("obsgraph-demo"),
        metavar="DIR",
        help=f"output folder: the report, the trace, the graph, the house and {DEMO_FILE} (the "
        "settings) (default %(default)s)",
    )
    add_rerun_option(
        demo,
        "the episode (the trajectory and each step's options and choice on a 'step' timeline, the graph at the end)",
    )
    add_config_option(demo)
    demo.set_defaults(handler=_cmd_demo)


#: The flags of :class:`DemoConfig`'s fields (and of the house and rig settings it checks), for errors.
DEMO_FLAGS: dict[str, str] = {
    "seed": "--seed",
    "n_rooms": "--rooms",
    "question_index": "--question-index",
    "max_steps": "--max-steps",
    "method": "--method",
    "RigConfig.width": "--width",
    "RigConfig.height": "--height",
    "text_embedder": "--text-embedder",
    " or None": "",
}


def _cmd_demo(args: argparse.Namespace) -> int:
    with naming_flags(DEMO_FLAGS):
        config = DemoConfig(
            seed=args.seed,
            n_rooms=args.rooms,
            question_index=args.question_index,
            max_steps=args.max_steps,
            method=args.method,
            width=args.width,
            height=args.height,
            renderer=args.renderer,
            text_embedder=args.text_embedder,
        )
    started = time.perf_counter()
    run_demo(config, args.out, rerun=args.rerun)
    print(f"done in {time.perf_counter() - started:.1f} s")
    return 0
