"""Tests of ``obsgraph demo`` (cli/demo.py) and the episode report it writes (viz/episode_report.py)."""

from __future__ import annotations

import json
import re
import sys

import numpy as np
import pytest
from markupsafe import escape
from PIL import Image

from obsgraph.agent.trace import EpisodeTrace
from obsgraph.bench.demo import pick_question
from obsgraph.cli.main import main
from obsgraph.perception.text import HashedWordEmbedder


def test_demo_runs_prints_steps_and_writes_the_report(tmp_path, capsys):
    out = tmp_path / "demo"
    status = main(
        [
            "demo",
            "--max-steps",
            "5",
            "--out",
            str(out),
            "--renderer",
            "numpy",
            "--text-embedder",
            "words",
            "--rooms",
            "4",
            "--width",
            "96",
            "--height",
            "72",
        ]
    )
    printed = capsys.readouterr().out
    assert status == 0
    assert "step 0: " in printed and "answer: " in printed and "path length" in printed
    page = (out / "report.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and "Top-down map" in page
    trace = EpisodeTrace.from_json((out / "trace.json").read_text())
    assert 1 <= len(trace.steps) <= 6 and trace.answer is not None
    # pictures are files beside the page, sized and lazy; the map is one of them
    tags = re.findall(r"<img [^>]*>", page)
    sources = [re.search(r'src="([^"]*)"', t).group(1) for t in tags]
    assert "data:image" not in page and "episode_map.png" in sources
    assert all((out / src).is_file() for src in sources)
    assert all('loading="lazy"' in t and re.search(r'width="\d+" height="\d+"', t) for t in tags)
    # the steps table: one collapsed <details> per step; each option's text written once
    assert page.count('<details class="step"') == len(trace.steps) and '<details class="step" open' not in page
    texts = {o.description for step in trace.steps for o in step.options}
    assert texts and all(page.count(str(escape(text))) == 1 for text in texts)
    assert "<td></td>" not in page  # no empty cells, hence no empty column
    assert sum(line.startswith("step ") for line in printed.splitlines()) == len(trace.steps)
    assert (out / "graph" / "graph.json").is_file() and json.loads((out / "graph" / "house.json").read_text())[
        "seed"
    ] == 0
    picture = np.asarray(Image.open(out / "episode_map.png").convert("RGB"))
    assert (np.all(picture == (220, 30, 30), axis=-1)).sum() > 0  # the trajectory is drawn


def test_demo_rejects_a_question_out_of_range(tmp_path, capsys):
    status = main(
        [
            "demo",
            "--question-index",
            "999",
            "--out",
            str(tmp_path),
            "--renderer",
            "numpy",
            "--text-embedder",
            "words",
            "--width",
            "64",
            "--height",
            "48",
        ]
    )
    assert status == 2
    assert "out of range" in capsys.readouterr().err


def test_hashed_word_embedder_is_deterministic():
    embedder = HashedWordEmbedder(16)
    a, b = embedder(["the red lamp", "the red lamp"]), embedder(["a sofa"])
    assert np.array_equal(a[0], a[1]) and a.shape == (2, 17)
    assert a[0, :16].sum() == 3 and b[0, :16].sum() == 2


def test_pick_question_prefers_hidden_colour_questions():
    from obsgraph.envs.embedded.house import HouseConfig, generate_house
    from obsgraph.envs.embedded.questions import generate_questions

    house = generate_house(0, HouseConfig(n_rooms=4))
    questions = generate_questions(house, seed=0)
    picked = pick_question(questions, ())
    assert picked.kind == "colour" and picked == next(q for q in questions if q.kind == "colour")


TINY_DEMO = [
    "demo",
    "--max-steps",
    "2",
    "--renderer",
    "numpy",
    "--text-embedder",
    "words",
    "--rooms",
    "4",
    "--width",
    "64",
    "--height",
    "48",
]


def test_demo_writes_a_rerun_recording_of_the_episode(tmp_path, capsys):
    pytest.importorskip("rerun")
    from helpers.rrd_contents import read_recording

    from obsgraph.graph.scene_graph import SceneGraph

    out, recording_file = tmp_path / "demo", tmp_path / "episode.rrd"
    assert main([*TINY_DEMO, "--out", str(out), "--rerun", str(recording_file)]) == 0
    assert f"rerun recording: {recording_file} (open it with: rerun {recording_file})" in capsys.readouterr().out
    trace = EpisodeTrace.from_json((out / "trace.json").read_text())
    graph = SceneGraph.load(out / "graph")
    recording = read_recording(recording_file)
    steps = [s.step for s in trace.steps]
    assert steps and [r.step for r in recording["world/episode/agent"]] == steps
    assert [r.step for r in recording["episode/log"]] == steps
    offered = [
        sum(
            len(r.values["Points3D:positions"])
            for kind in ("frontier", "room_exploration")
            for r in recording[f"world/episode/options/{kind}"]
            if r.step == s.step
        )
        for s in trace.steps
    ]
    assert offered == [sum(o.kind != "view_refinement" for o in s.options) for s in trace.steps]
    boxes = [p for p, rows in recording.items() if any("Boxes3D:centers" in r.values for r in rows)]
    assert sorted(boxes) == sorted(f"world/objects/{o}" for o in graph.objects)
    assert all(r.step == steps[-1] for p in boxes for r in recording[p])  # the graph at the end


def test_demo_rerun_without_the_sdk_fails_before_the_episode(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "rerun", None)  # as if rerun-sdk were not installed
    assert main([*TINY_DEMO, "--out", str(tmp_path / "demo"), "--rerun", str(tmp_path / "episode.rrd")]) == 1
    captured = capsys.readouterr()
    assert "pip install 'obsgraph[viz]'" in captured.err and "step 0" not in captured.out
    assert not (tmp_path / "demo").exists() and not (tmp_path / "episode.rrd").exists()
