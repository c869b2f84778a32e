"""``obsgraph bench em-eqa``: method parsing, the OpenEQA loader path, a tiny embedded run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from sklearn.feature_extraction.text import HashingVectorizer

import obsgraph.cli.bench as bench_cli
from obsgraph.bench.graph_build import NO_INSTANCE_IDS_MESSAGE
from obsgraph.cli.main import main
from obsgraph.cli.options import BUILD_FLAGS, flag_message
from obsgraph.core import camera_pose_from_yaw_pitch
from obsgraph.reasoning.offline import OfflineReasoner

_HASHER = HashingVectorizer(n_features=512, analyzer="char_wb", ngram_range=(3, 3), norm="l2")
TINY = [
    "--houses",
    "1",
    "--seed",
    "5",
    "--questions-per-house",
    "2",
    "--width",
    "64",
    "--height",
    "48",
    "--renderer",
    "numpy",
    "--rooms",
    "2",
    "--object-density",
    "0.3",
    "--look-around-views",
    "2",
    "--no-progress",
]


@pytest.fixture
def offline_hashing(monkeypatch: pytest.MonkeyPatch) -> None:
    """The offline reasoner on character-trigram hashing instead of MiniLM (fast, deterministic)."""

    def factory(reasoner, **settings):
        return (
            (lambda answerer: OfflineReasoner(lambda t: _HASHER.transform(list(t)).toarray(), answerer)),
            None,
            "offline",
        )

    monkeypatch.setattr(bench_cli, "make_reasoner_factory", factory)


def test_an_unknown_method_exits_2_with_the_known_ones(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "em-eqa", "--method", "obsgraph,telepathy", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "unknown method 'telepathy'" in err and "multiframe" in err and "R3" in err


def _openeqa_root(root: Path) -> Path:
    """OpenEQA's data folder in its real layout: the question file and one ScanNet episode history."""
    history = "scannet-v0/002-scannet-scene0709_00"
    root.mkdir()
    (root / "open-eqa-v0.json").write_text(
        json.dumps(
            [
                {
                    "question": "What colour is the sofa?",
                    "answer": "Grey",
                    "category": "attribute recognition",
                    "question_id": "f2e82760-5c3c-41b1-88b6-85921b9e7b32",
                    "episode_history": history,
                }
            ]
        )
    )
    folder = root / "frames" / history
    folder.mkdir(parents=True)
    for i in range(2):
        Image.fromarray(np.full((6, 8, 3), 40 * i, np.uint8)).save(folder / f"{i:06d}-rgb.png")
        Image.fromarray(np.full((6, 8), 1500, np.uint16)).save(folder / f"{i:06d}-depth.png")
        np.savetxt(folder / f"{i:06d}.txt", camera_pose_from_yaw_pitch((1.0 + i, 2.0, 1.4), 0.3, -0.2).matrix)
    for name in ("intrinsic_color.txt", "intrinsic_depth.txt"):
        np.savetxt(folder / name, [[5.0, 0, 3.5, 0], [0, 5.0, 2.5, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    return root


def test_openeqa_loads_questions_and_episodes_then_asks_for_a_learned_detector(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], offline_hashing: None
) -> None:
    root = _openeqa_root(tmp_path / "data")
    code = main(
        [
            "bench",
            "em-eqa",
            "--suite",
            "openeqa",
            "--openeqa-root",
            str(root),
            "--method",
            "obsgraph",
            "--out",
            str(tmp_path / "run"),
            "--no-progress",
        ]
    )
    assert code == 2 and flag_message(NO_INSTANCE_IDS_MESSAGE, BUILD_FLAGS) in capsys.readouterr().err
    code = main(
        [
            "bench",
            "em-eqa",
            "--suite",
            "openeqa",
            "--openeqa-root",
            str(root),
            "--method",
            "obsgraph",
            "--detector",
            "yolo-world",
            "--out",
            str(tmp_path / "run"),
            "--no-progress",
        ]
    )
    assert code == 2 and "yolov8s-worldv2.pt" in capsys.readouterr().err  # the learned detector needs its weights
    (root / "frames" / "scannet-v0" / "002-scannet-scene0709_00" / "000000-rgb.png").unlink()
    (root / "open-eqa-v0.json").unlink()
    assert (
        main(
            [
                "bench",
                "em-eqa",
                "--suite",
                "openeqa",
                "--openeqa-root",
                str(root),
                "--method",
                "blind",
                "--out",
                str(tmp_path / "run2"),
            ]
        )
        == 1
    )  # the data folder is incomplete: a run failure
    assert "no open-eqa-v0.json" in capsys.readouterr().err


def test_openeqa_blind_runs_without_a_graph(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], offline_hashing: None
) -> None:
    root = _openeqa_root(tmp_path / "data")
    out = tmp_path / "run"
    assert (
        main(
            [
                "bench",
                "em-eqa",
                "--suite",
                "openeqa",
                "--openeqa-root",
                str(root),
                "--method",
                "blind,multiframe",
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    record = json.loads((out / "multiframe" / "f2e82760-5c3c-41b1-88b6-85921b9e7b32.json").read_text())
    assert record["judge"] == "llm-match" and record["images_given"] == 2 and record["score"] == 0.0


def test_a_tiny_embedded_run_prints_the_table_and_resumes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], offline_hashing: None
) -> None:
    out = tmp_path / "run"
    assert main(["bench", "em-eqa", *TINY, "--method", "blind,multiframe", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "4 answered now" in printed and "judge exact" in printed
    lines = printed.splitlines()
    assert lines[1].split()[:3] == ["method", "n", "score"]
    assert lines[3].split()[:2] == ["blind", "2"] and lines[4].split()[:2] == ["multiframe", "2"]
    assert (out / "summary.md").is_file() and (out / "summary.json").is_file()
    assert main(["bench", "em-eqa", *TINY, "--method", "blind", "--out", str(out)]) == 0
    assert "0 answered now" in capsys.readouterr().out
