"""``obsgraph ask``: answer from a saved graph, print the retrieval, write the retrieved images."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from sklearn.feature_extraction.text import HashingVectorizer

import obsgraph.cli.ask as ask_cli
from obsgraph.bench.graph_build import HOUSE_FILE, BuildConfig, build_scene_graph
from obsgraph.cli.main import main
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import HouseConfig, generate_house
from obsgraph.envs.embedded.question_parser import example_questions
from obsgraph.envs.embedded.questions import generate_questions
from obsgraph.envs.embedded.render import RenderConfig
from obsgraph.envs.embedded.tour import TourConfig, record_tour
from obsgraph.envs.recorded import open_episode
from obsgraph.reasoning.offline import OfflineReasoner

_HASHER = HashingVectorizer(n_features=512, analyzer="char_wb", ngram_range=(3, 3), norm="l2")


@pytest.fixture(scope="module")
def graph_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("ask")
    house = generate_house(5, HouseConfig(n_rooms=2, object_density=0.3))
    config = EmbeddedEnvConfig(rig=RigConfig(width=96, height=72), render=RenderConfig(backend="numpy"))
    with EmbeddedEnv(house, config) as env:
        record_tour(env, root / "tour", TourConfig(look_around_views=2, progress=False))
    builder, _ = build_scene_graph(open_episode(root / "tour"), BuildConfig(), progress=False)
    builder.save(root / "graph")
    house.save(root / "graph" / HOUSE_FILE)
    return root / "graph"


@pytest.fixture(autouse=True)
def offline_hashing(monkeypatch: pytest.MonkeyPatch) -> None:
    def factory(reasoner, **settings):
        return (
            (lambda answerer: OfflineReasoner(lambda t: _HASHER.transform(list(t)).toarray(), answerer)),
            None,
            "offline",
        )

    monkeypatch.setattr(ask_cli, "make_reasoner_factory", factory)


def test_ask_prints_the_retrieval_and_writes_its_images(
    graph_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    house = generate_house(5, HouseConfig(n_rooms=2, object_density=0.3))
    question = generate_questions(house, n=1, seed=0)[0]
    out = tmp_path / "images"
    assert main(["ask", str(graph_dir), question.text, "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("answer: ")
    views = [line.split()[1].rstrip(":") for line in printed.splitlines() if line.startswith("view V")]
    crops = [line.split()[1].rstrip(":") for line in printed.splitlines() if line.startswith("object O")]
    assert views and "room R" in printed and "cannot tell" not in printed.split("reasoner:")[1]
    assert sorted(p.stem for p in out.glob("*.png")) == sorted(views + crops)
    assert f"{len(views) + len(crops)} images written to {out}" in printed


def test_ask_outside_the_oracles_kinds_says_it_cannot_tell(graph_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(["ask", str(graph_dir), "What is the meaning of the painting?", "--no-crops", "--text-embedder", "words"])
        == 0
    )
    printed = capsys.readouterr().out
    assert printed.startswith("answer: unknown") and "outside what I can answer offline" in printed
    assert (graph_dir / "ask").is_dir() and not any(p.stem.startswith("O") for p in (graph_dir / "ask").glob("*.png"))


def test_ask_reads_a_paraphrase_and_answers_it(graph_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """ "What color is the sofa?" is no generated question (US spelling, no room): the parser reads it
    as the colour of the sofa and the oracle answers from the retrieved images (the sofa is green)."""
    house = generate_house(5, HouseConfig(n_rooms=2, object_density=0.3))
    assert "What color is the sofa?" not in {q.text for q in generate_questions(house)}
    assert main(["ask", str(graph_dir), "What color is the sofa?", "--text-embedder", "words"]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("answer: green\n")
    assert "read as: a question of kind 'colour' about the sofa\n" in printed
    assert "outside what I can answer" not in printed and "no visual answerer" not in printed


def test_ask_out_of_scope_prints_the_plain_message_with_examples(
    graph_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    house = generate_house(5, HouseConfig(n_rooms=2, object_density=0.3))
    assert main(["ask", str(graph_dir), "What is the meaning of life?", "--text-embedder", "words"]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("answer: unknown\n")
    assert (
        "note: this question is outside what I can answer offline: it names no object, use or fact I know." in printed
    )
    examples = example_questions(house, 3)
    assert len(examples) == 3 and all(f"\n  {e}\n" in printed for e in examples)
    assert "read as:" not in printed


def test_ask_examples_lists_the_houses_questions_by_kind(graph_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    house = generate_house(5, HouseConfig(n_rooms=2, object_density=0.3))
    questions = generate_questions(house)
    assert main(["ask", str(graph_dir), "--examples"]) == 0
    printed = capsys.readouterr().out
    lines = printed.splitlines()
    assert lines[0].startswith(f"{len(questions)} questions the offline reasoner answers about this house, by kind")
    listed = [line[2:] for line in lines if line.startswith("  ")]
    assert sorted(listed) == sorted(q.text for q in questions)
    headers = [line for line in lines[1:] if not line.startswith("  ")]
    assert headers[0] == "colour (attribute recognition):" and len(headers) == len({q.kind for q in questions})


def test_ask_examples_and_questions_without_a_house(
    graph_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bare = tmp_path / "graph"
    shutil.copytree(graph_dir, bare, ignore=shutil.ignore_patterns(HOUSE_FILE, "ask"))
    assert main(["ask", str(bare), "--examples"]) == 1
    assert f"has no {HOUSE_FILE}" in capsys.readouterr().err
    assert main(["ask", str(bare), "What color is the sofa?", "--text-embedder", "words"]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("answer: unknown") and "has no visual answerer for this graph" in printed
    assert main(["ask", str(graph_dir)]) == 2
    assert main(["ask", str(graph_dir), "Is there a sofa?", "--examples"]) == 2


def test_ask_on_a_folder_without_a_graph_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["ask", str(tmp_path), "Is there a sofa?"]) == 1  # bad input data: a run failure
    assert "obsgraph: error:" in capsys.readouterr().err
