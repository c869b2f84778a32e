"""``obsgraph export`` on a saved graph (helpers.tour_graph's): both formats written and opened
with networkx and spark_dsg, ``--overwrite``, and its refusals as one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from helpers.tour_graph import saved_tour_graph

from obsgraph.cli.main import EXIT_FAILURE, EXIT_USAGE, main
from obsgraph.graph.export import SPARK_DSG_VIEWS_LAYER
from obsgraph.graph.scene_graph import SceneGraph


@pytest.fixture(scope="module")
def graph_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return saved_tour_graph(tmp_path_factory.mktemp("export-cli"))


def one_error_line(stderr: str) -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("obsgraph: error: ") and "Traceback" not in stderr, stderr
    return lines[0]


def test_export_networkx_writes_node_link_json(graph_dir: Path, tmp_path: Path, capsys) -> None:
    networkx = pytest.importorskip("networkx")
    out = tmp_path / "graph.json"
    assert main(["export", str(graph_dir), "--format", "networkx", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    summary = SceneGraph.load(graph_dir).summary()
    assert f"exported {summary.rooms} rooms, {summary.views} views and {summary.objects} objects" in printed
    assert 'edges="edges"' in printed
    loaded = networkx.node_link_graph(json.loads(out.read_text()), edges="edges")
    assert loaded.number_of_nodes() == summary.rooms + summary.views + summary.objects
    assert {d["kind"] for _, _, d in loaded.edges(data=True)} == {"room-view", "view-object", "room-object"}


def test_export_spark_dsg_writes_a_file_spark_dsg_loads(graph_dir: Path, tmp_path: Path, capsys) -> None:
    dsg = pytest.importorskip("spark_dsg")
    out = tmp_path / "graph.sparkdsg"
    assert main(["export", str(graph_dir), "--format", "spark-dsg", "--out", str(out)]) == 0
    assert "spark_dsg.DynamicSceneGraph.load" in capsys.readouterr().out
    scene = dsg.DynamicSceneGraph.load(str(out))
    summary = SceneGraph.load(graph_dir).summary()
    counts = [
        scene.get_layer(name).num_nodes()
        for name in (dsg.DsgLayers.ROOMS, SPARK_DSG_VIEWS_LAYER, dsg.DsgLayers.OBJECTS)
    ]
    assert counts == [summary.rooms, summary.views, summary.objects]


def test_an_existing_out_file_is_replaced_only_with_overwrite(graph_dir: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "graph.json"
    out.write_text("mine")
    assert main(["export", str(graph_dir), "--format", "networkx", "--out", str(out)]) == EXIT_FAILURE
    assert "pass --overwrite to replace it" in one_error_line(capsys.readouterr().err)
    assert out.read_text() == "mine"
    assert main(["export", str(graph_dir), "--format", "networkx", "--out", str(out), "--overwrite"]) == 0
    assert json.loads(out.read_text())["graph"]["format"] == "obsgraph-node-link"
    assert [p.name for p in tmp_path.iterdir()] == ["graph.json"]  # no temporary file left


def test_a_folder_that_is_not_a_graph_is_a_one_line_error(tmp_path: Path, capsys) -> None:
    out = tmp_path / "graph.json"
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["export", str(empty), "--format", "networkx", "--out", str(out)]) == EXIT_FAILURE
    assert "is not a saved obsgraph graph" in one_error_line(capsys.readouterr().err)
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "graph.json").write_text('{"format": "obsgraph", "version": 1, "nodes": []}')
    assert main(["export", str(broken), "--format", "networkx", "--out", str(out)]) == EXIT_FAILURE
    assert "is malformed" in one_error_line(capsys.readouterr().err)
    assert main(["export", str(tmp_path / "missing"), "--format", "networkx", "--out", str(out)]) == EXIT_FAILURE
    one_error_line(capsys.readouterr().err)
    assert not out.exists()


def test_bad_outputs_and_flags_are_refused(graph_dir: Path, tmp_path: Path, capsys) -> None:
    assert main(["export", str(graph_dir), "--format", "spark-dsg", "--out", str(tmp_path / "g.dsg")]) == EXIT_USAGE
    assert ".sparkdsg, .json, .bson" in one_error_line(capsys.readouterr().err)
    assert main(["export", str(graph_dir), "--format", "networkx", "--out", str(tmp_path)]) == EXIT_FAILURE
    assert "is a folder" in one_error_line(capsys.readouterr().err)
    for argv in (["--out", str(tmp_path / "g.json")], ["--format", "networkx"], ["--format", "graphml", "--out", "g"]):
        with pytest.raises(SystemExit) as exit_info:
            main(["export", str(graph_dir), *argv])
        assert exit_info.value.code == EXIT_USAGE
    assert not list(tmp_path.iterdir())


def test_export_is_listed_with_its_options(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["export", "--help"])
    text = capsys.readouterr().out
    assert "--format {networkx,spark-dsg}" in text and "--overwrite" in text and "GRAPH_DIR" in text
