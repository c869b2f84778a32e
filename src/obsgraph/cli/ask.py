"""``obsgraph ask GRAPH_DIR "question"``: retrieve evidence from a saved scene graph and answer.

It loads the graph (:meth:`SceneGraph.load`), runs the
:class:`~obsgraph.retrieval.hierarchical.HierarchicalRetriever` with the chosen reasoner, prints
the answer and the retrieved rooms, views and objects with their labels, and writes the retrieved
view images (``V12.png``) and object crops (``O7.png``) into ``--out`` (default
``GRAPH_DIR/ask/``).

**What the offline answer means.** ``--reasoner offline`` retrieves with MiniLM text similarity
and answers with the embedded visual oracle when it can: that needs a graph built from an
embedded tour (``house.json`` beside the graph, written by ``obsgraph build``) and a question the
oracle's kinds cover. A question the embedded question generator asks about that house is read
from the generator's record; any other is read by the question parser
(:mod:`obsgraph.envs.embedded.question_parser`: paraphrases, US or UK spelling, rooms by type or
by what they hold), and the line ``read as: …`` says how. Either way the oracle answers from what
the question says and the retrieved images only; it never reads the answer. A question outside
the oracle's kinds ("What is the meaning of life?") is answered ``unknown`` with a plain
"outside what I can answer offline" and example questions; without ``house.json`` the offline
reasoner has no eyes at all and answers ``unknown`` — honestly "cannot tell"; the retrieval it
prints is still real. ``--examples`` lists the questions the generator asks about the graph's
house, by kind (paraphrases of them work too). Use ``--reasoner openai`` for anything else.

The reasoner is the :data:`~obsgraph.core.registry.REASONERS` entry ``--reasoner`` names
(:func:`~obsgraph.bench.reasoners.make_reasoner_factory`); one whose factory takes a
``visual_answerer`` (the offline one) is given the embedded visual oracle when it can answer.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from PIL import Image

from obsgraph import __version__
from obsgraph.bench.em_eqa import NoVisualAnswerer
from obsgraph.bench.embedded_oracle import OracleVisualAnswerer
from obsgraph.bench.graph_build import HOUSE_FILE
from obsgraph.bench.reasoners import make_reasoner_factory
from obsgraph.cli.options import (
    REASONER_FLAGS,
    add_config_option,
    add_reasoner_options,
    naming_flags,
    reasoner_settings,
)
from obsgraph.core.config import config_to_dict
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.registry import REASONERS, TEXT_EMBEDDERS
from obsgraph.envs.embedded.house import House
from obsgraph.envs.embedded.question_parser import ParsedQuestion, QuestionParser, questions_by_kind
from obsgraph.envs.embedded.questions import CATEGORY_OF_KIND, generate_questions
from obsgraph.envs.embedded.visual_oracle import VisualOracle
from obsgraph.graph.scene_graph import SceneGraph
from obsgraph.reasoning.reasoner import Task
from obsgraph.retrieval.hierarchical import HierarchicalRetriever, RetrievalConfig

__all__ = ["ANSWER_FILE", "ASK_DIR", "register"]

#: Default output folder of the retrieved images, inside GRAPH_DIR.
ASK_DIR = "ask"
#: What ``ask`` writes beside the images: the question, the answer, what was retrieved and the settings.
ANSWER_FILE = "answer.json"


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``ask``."""
    ask = subparsers.add_parser("ask", help="answer a question from a saved scene graph")
    ask.add_argument("graph", type=Path, metavar="GRAPH_DIR", help="a folder written by obsgraph build")
    ask.add_argument("question", nargs="?", default=None, help="the question (not with --examples)")
    ask.add_argument(
        "--examples",
        action="store_true",
        help="list the questions the offline reasoner answers about the graph's house, by kind",
    )
    ask.add_argument(
        "--text-embedder",
        choices=TEXT_EMBEDDERS.names(),
        default="minilm",
        help="the offline reasoner's text similarity, for retrieval and for reading the question: "
        + TEXT_EMBEDDERS.describe(default="minilm"),
    )
    ask.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="DIR",
        help=f"folder of the retrieved images and {ANSWER_FILE}, the answer and the settings "
        f"(default GRAPH_DIR/{ASK_DIR})",
    )
    ask.add_argument("--no-rooms", action="store_true", help="skip the room layer (ablation R1)")
    ask.add_argument("--no-crops", action="store_true", help="no object crops (ablation R3)")
    add_reasoner_options(ask)
    add_config_option(ask)
    ask.set_defaults(handler=_cmd_ask)


def _answerer(
    graph_dir: Path, question: str, text_embedder: str = "minilm"
) -> tuple[OracleVisualAnswerer | None, ParsedQuestion | None]:
    """The oracle answerer of ``question`` and, when it is no generated question, how the parser
    read it: ``(None, None)`` without ``house.json``; ``(None, refusal)`` outside the oracle's kinds."""
    house_file = graph_dir / HOUSE_FILE
    if not house_file.is_file():
        return None, None
    house = House.load(house_file)
    oracle = VisualOracle.from_house(house)
    known = [q for q in generate_questions(house) if q.text == question]
    if known:
        return OracleVisualAnswerer(oracle, known), None
    parsed = QuestionParser(house, text_embedder).parse(question)
    if parsed.spec is None:
        return None, parsed
    return OracleVisualAnswerer(oracle, specs={parsed.text: parsed.spec}), parsed


def _print_examples(graph_dir: Path) -> int:
    house_file = graph_dir / HOUSE_FILE
    if not house_file.is_file():
        raise FormatError(
            f"{graph_dir} has no {HOUSE_FILE}: --examples needs a graph built from an embedded tour "
            "(obsgraph build writes it)"
        )
    grouped = questions_by_kind(House.load(house_file))
    total = sum(len(texts) for texts in grouped.values())
    print(
        f"{total} questions the offline reasoner answers about this house, by kind (paraphrases of them, US or "
        "UK spelling, rooms named by type or by what they hold, work too):"
    )
    for kind, texts in grouped.items():
        print(f"{kind} ({CATEGORY_OF_KIND[kind]}):")
        for text in texts:
            print(f"  {text}")
    return 0


def _cmd_ask(args: argparse.Namespace) -> int:
    if args.examples:
        if args.question is not None:
            raise ConfigError("ask: give a question or --examples, not both")
        return _print_examples(args.graph)
    if args.question is None:
        raise ConfigError("ask: a question is needed (or --examples to list the questions it answers)")
    graph = SceneGraph.load(args.graph)
    with naming_flags(REASONER_FLAGS):
        make_reasoner, _ledger, description = make_reasoner_factory(**reasoner_settings(args))
    needs_eyes = REASONERS.takes(args.reasoner, "visual_answerer")
    answerer, parsed = _answerer(args.graph, args.question, args.text_embedder) if needs_eyes else (None, None)
    reasoner = make_reasoner(answerer if answerer is not None else NoVisualAnswerer())
    config = RetrievalConfig(use_rooms=not args.no_rooms, include_crops=not args.no_crops)
    task = Task("eqa", args.question)
    retrieval = HierarchicalRetriever(reasoner, config).retrieve(task, graph)
    evidence = retrieval.evidence(graph, include_crops=config.include_crops)
    answer = reasoner.answer(task, evidence)
    print(f"answer: {answer.text}")
    if answer.reason:
        print(f"reason: {answer.reason}")
    if parsed is not None and parsed.spec is not None:
        print(f"read as: {parsed.reason.removeprefix('read as ')}")
    for remark in parsed.notes if parsed is not None else ():
        print(f"note: {remark}")
    if needs_eyes and answerer is None and parsed is not None:
        print(f"note: {parsed.format_refusal()}")
    elif needs_eyes and answerer is None:
        print(
            f"note: the {args.reasoner} reasoner has no visual answerer for this graph (no {HOUSE_FILE} beside it), "
            "so it cannot tell"
        )
    print(f"reasoner: {description}; {retrieval.n_llm_calls + 1} queries")
    for room in evidence.rooms:
        print(f"room {room.room_id}: {room.room_type}")
    for view in evidence.views:
        print(f"view {view.view_id}: {', '.join(view.object_labels) or '(no objects)'}")
    for obj in evidence.objects:
        print(f"object {obj.object_id}: {obj.label}")
    for note in retrieval.notes:
        print(f"note: {note}")
    out = args.out if args.out is not None else args.graph / ASK_DIR
    out.mkdir(parents=True, exist_ok=True)
    written = 0
    for view in evidence.views:
        if view.image is not None:
            Image.fromarray(view.image).save(out / f"{view.view_id}.png")
            written += 1
    for obj in evidence.objects:
        if obj.crop is not None:
            Image.fromarray(obj.crop).save(out / f"{obj.object_id}.png")
            written += 1
    document = {
        "format": "obsgraph-ask",
        "version": 1,
        "created_by": f"obsgraph {__version__}",
        "graph": str(args.graph.resolve()),
        "question": args.question,
        "answer": answer.text,
        "reason": answer.reason,
        "reasoner": description,
        "text_embedder": args.text_embedder,
        "retrieval": config_to_dict(config),
        "rooms": [room.room_id for room in evidence.rooms],
        "views": [view.view_id for view in evidence.views],
        "objects": [obj.object_id for obj in evidence.objects],
    }
    (out / ANSWER_FILE).write_text(json.dumps(document, indent=1, default=str))
    print(f"{written} images written to {out}, with {ANSWER_FILE}")
    return 0
