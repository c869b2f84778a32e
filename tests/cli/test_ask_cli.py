"""``obsgraph ask``: answer from a saved graph, print the retrieval, write the retrieved images."""

from __future__ import annotations

from pathlib import Path

import pytest
from sklearn.feature_extraction.text import HashingVectorizer

import obsgraph.cli.bench as bench_cli
from obsgraph.cli.graph import HOUSE_FILE, BuildConfig, build_scene_graph
from obsgraph.cli.main import main
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import HouseConfig, generate_house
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
    def factory(args):
        return (lambda answerer: OfflineReasoner(lambda t: _HASHER.transform(list(t)).toarray(), answerer)), None, "offline"

    monkeypatch.setattr(bench_cli, "make_reasoner_factory", factory)


def test_ask_prints_the_retrieval_and_writes_its_images(graph_dir: Path, tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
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


def test_ask_without_a_visual_answerer_says_it_cannot_tell(graph_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["ask", str(graph_dir), "What is the meaning of the painting?", "--no-crops"]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("answer: unknown") and "has no visual answerer" in printed
    assert (graph_dir / "ask").is_dir() and not any(p.stem.startswith("O") for p in (graph_dir / "ask").glob("*.png"))


def test_ask_on_a_folder_without_a_graph_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["ask", str(tmp_path), "Is there a sofa?"]) == 1  # bad input data: a run failure
    assert "obsgraph: error:" in capsys.readouterr().err
