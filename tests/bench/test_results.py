"""Result files (atomic, resumable, strict), the resolved config, and the summary tables."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from obsgraph.bench.metrics import PairedComparison, paired_comparison
from obsgraph.bench.results import (
    CHECKSUM_KEY,
    QueryRecord,
    QuestionResult,
    ResultStore,
    format_markdown,
    format_table,
    format_vs_reference,
    record_checksum,
    summarise,
    write_summary,
)
from obsgraph.core.errors import ConfigError, FormatError


def result(
    qid: str,
    score: float,
    category: str = "object recognition",
    method: str = "obsgraph",
    images: int = 2,
    scene: str = "1000",
    tokens: int = 0,
) -> QuestionResult:
    return QuestionResult(
        question_id=qid,
        method=method,
        scene=scene,
        question="Is there a sofa?",
        category=category,
        kind="presence",
        answer="yes",
        reference="yes",
        extra_answers=(),
        score=score,
        correct=score == 100.0,
        judge="exact",
        answer_reason="seen in V3",
        rooms=("R1",),
        classes=("sofa",),
        views=("V3",) * 1,
        objects=("O2",),
        retrieved_objects=("O2",),
        images_given=images,
        queries=(
            QueryRecord("select_rooms", "offline", None, None, 0),
            QueryRecord("answer", "offline", None, None, 2),
        ),
        llm_calls=0,
        llm_images=0,
        input_tokens=tokens,
        output_tokens=0,
        latency_s=0.01,
    )


def test_a_result_round_trips_through_its_file(tmp_path: Path) -> None:
    store = ResultStore(tmp_path)
    original = result("1000-000", 100.0)
    assert not store.has("obsgraph", "1000-000")
    path = store.write(original)
    assert path == tmp_path / "obsgraph" / "1000-000.json"
    assert store.has("obsgraph", "1000-000") and store.get("obsgraph", "1000-000") == original
    assert [p.name for p in path.parent.iterdir()] == ["1000-000.json"]  # no temporary file left
    assert store.methods() == ("obsgraph",) and store.results("obsgraph") == (original,)


def test_broken_result_files_and_names_are_format_errors(tmp_path: Path) -> None:
    store = ResultStore(tmp_path)
    (tmp_path / "obsgraph").mkdir()
    (tmp_path / "obsgraph" / "1000-000.json").write_text('{"question_id": "1000-000"}')
    with pytest.raises(FormatError, match="1000-000.json is damaged: it has no sha256 checksum"):
        store.get("obsgraph", "1000-000")
    store.write_record("obsgraph", "1000-001", {"question_id": "1000-001"})  # intact, but not a result
    with pytest.raises(FormatError, match="1000-001.json: malformed question result"):
        store.get("obsgraph", "1000-001")
    with pytest.raises(FormatError, match="cannot name a result file"):
        store.path_of("../escape", "1")
    with pytest.raises(FormatError, match="score"):
        result("1000-000", 120.0)
    with pytest.raises(FormatError, match="no result"):
        store.get("blind", "1000-000")


def test_the_config_is_written_and_a_different_run_refused(tmp_path: Path) -> None:
    store = ResultStore(tmp_path)
    store.write_config({"suite": "embedded", "seed": 1000, "methods": ["obsgraph"]})
    store.write_config({"suite": "embedded", "seed": 1000, "methods": ["blind", "obsgraph"]})
    assert json.loads((tmp_path / "config.json").read_text())["methods"] == ["obsgraph", "blind"]
    with pytest.raises(ConfigError, match="seed: 1000 in the folder, 2000 now"):
        store.write_config({"suite": "embedded", "seed": 2000, "methods": ["obsgraph"]})


def test_summary_scores_categories_and_costs_by_hand() -> None:
    ours = [
        result("1", 100.0, images=2, tokens=30),
        result("2", 0.0, images=4, tokens=0),
        result("3", 100.0, "spatial understanding", images=0, scene="1001", tokens=60),
    ]
    blind = [replace(r, method="blind", score=0.0, correct=False, images_given=0) for r in ours]
    summaries = summarise({"obsgraph": ours, "blind": blind, "R1": []})
    assert [s.method for s in summaries] == ["obsgraph", "blind"]  # methods without results are left out
    s = summaries[0]
    assert s.score == pytest.approx(200 / 3) and s.n_questions == 3 and s.n_scenes == 2
    assert s.find_category("object recognition").score == pytest.approx(50.0)
    assert s.find_category("spatial understanding").n == 1 and s.find_category("world knowledge") is None
    assert s.frames_per_question == pytest.approx(2.0) and s.queries_per_question == pytest.approx(2.0)
    assert s.tokens_per_question == pytest.approx(30.0)
    assert 0.0 <= s.ci_low <= s.score <= s.ci_high <= 100.0
    assert summaries[1].score == 0.0 and (summaries[1].ci_low, summaries[1].ci_high) == (0.0, 0.0)
    # blind scored 0 where obsgraph scored 100, 0, 100: no wins, 2 losses, 1 tie, mean −200/3.
    assert s.vs_reference is None
    vs = summaries[1].vs_reference
    assert vs is not None and (vs.n_pairs, vs.wins, vs.losses, vs.ties) == (3, 0, 2, 1)
    assert vs.mean_difference == pytest.approx(-200 / 3) and vs.ci_low <= vs.mean_difference <= vs.ci_high


def test_the_comparison_with_obsgraph_pairs_the_questions_both_answered() -> None:
    ours = [result("1", 100.0), result("2", 0.0), result("3", 100.0)]
    other = [result("2", 100.0, method="E1"), result("3", 50.0, method="E1"), result("9", 0.0, method="E1")]
    summaries = summarise({"E1": other, "obsgraph": ours}, n_bootstrap=500, seed=7)
    assert [s.method for s in summaries] == ["E1", "obsgraph"]
    assert summaries[0].vs_reference == paired_comparison({"2": 100.0, "3": 50.0}, {"2": 0.0, "3": 100.0}, 500, 7)
    assert summaries[0].vs_reference.n_pairs == 2 and summaries[1].vs_reference is None
    # No reference results (or none shared): nothing to compare with.
    assert all(s.vs_reference is None for s in summarise({"E1": other, "blind": ours}))
    assert all(s.vs_reference is None for s in summarise({"E1": other, "obsgraph": []}))
    assert summarise({"E1": other[2:], "obsgraph": ours})[0].vs_reference is None
    with pytest.raises(FormatError, match="appears twice"):
        summarise({"obsgraph": [result("1", 100.0), result("1", 0.0)]})


def test_the_vs_obsgraph_cell() -> None:
    assert format_vs_reference(None) == "–"
    assert format_vs_reference(PairedComparison(42, 12, 30, 0, -7.5, -12.14, -2.86)) == "12/30 -7.5 [-12.1, -2.9]"
    assert format_vs_reference(PairedComparison(2, 1, 0, 1, 25.0, 0.0, 50.0)) == "1/0 +25.0 [0.0, 50.0]"


def test_the_table_is_aligned_and_the_files_are_written(tmp_path: Path) -> None:
    summaries = summarise({"obsgraph": [result("1", 100.0)], "multiframe": [result("1", 0.0, method="multiframe")]})
    table = format_table(summaries).splitlines()
    assert table[0].split()[:4] == ["method", "n", "score", "95%"]
    assert len({len(line) for line in table[:4]}) == 1  # header, rule and rows line up
    assert table[2].split()[:3] == ["obsgraph", "1", "100.0"] and table[3].split()[2] == "0.0"
    assert table[-1].startswith("categories: object.rec = object recognition")
    vs_column = table[0].index("vs ObsGraph")
    assert table[2][vs_column:].split()[0] == "–" and "0/1 -100.0 [-100.0, -100.0]" in table[3]
    json_path, md_path = write_summary(ResultStore(tmp_path), summaries)
    written = json.loads(json_path.read_text())["methods"]
    assert written[0]["score"] == 100.0 and written[0]["vs_reference"] is None
    assert written[1]["vs_reference"] == {
        "n_pairs": 1,
        "wins": 0,
        "losses": 1,
        "ties": 0,
        "mean_difference": -100.0,
        "ci_low": -100.0,
        "ci_high": -100.0,
    }
    assert "| vs ObsGraph |" in md_path.read_text() and "| 0/1 -100.0 [-100.0, -100.0] |" in md_path.read_text()
    assert md_path.read_text() == format_markdown(summaries) and "| obsgraph | 1 | 100.0 |" in md_path.read_text()
    assert format_table(()) == "no results"


# --- one writer per run folder -------------------------------------------------------------------


def test_a_run_folder_has_one_writer_at_a_time(tmp_path: Path) -> None:
    import os

    from obsgraph.bench.results import LOCK_FILE, ResultStore

    store = ResultStore(tmp_path / "run")
    with store.lock():
        claim = json.loads((tmp_path / "run" / LOCK_FILE).read_text())
        assert claim["pid"] == os.getpid()
        with pytest.raises(ConfigError, match=f"in use by process {os.getpid()}"):
            with ResultStore(tmp_path / "run").lock():
                pass  # a second writer (here: the same live process) is refused
    assert not (tmp_path / "run" / LOCK_FILE).exists()  # released
    with store.lock():  # and can be claimed again
        pass


def test_the_claim_of_a_process_that_is_gone_is_taken_over(tmp_path: Path) -> None:
    import socket
    import subprocess
    import sys

    from obsgraph.bench.results import LOCK_FILE, ResultStore

    gone = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True, check=True
    )
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "config.json").write_text("{}")
    (folder / LOCK_FILE).write_text(
        json.dumps({"pid": int(gone.stdout), "host": socket.gethostname(), "started": "yesterday"})
    )
    with pytest.warns(UserWarning, match="taking over"):
        with ResultStore(folder).lock():
            assert json.loads((folder / LOCK_FILE).read_text())["started"] != "yesterday"


def test_a_folder_that_is_not_a_run_folder_is_refused(tmp_path: Path) -> None:
    from obsgraph.bench.results import ResultStore

    (tmp_path / "summary.md").write_text("the user's own notes")
    with pytest.raises(ConfigError, match="not a run folder"):
        with ResultStore(tmp_path).lock():
            pass
    assert (tmp_path / "summary.md").read_text() == "the user's own notes"
    with ResultStore(tmp_path / "new").lock():  # a new folder is fine
        pass


def test_a_second_benchmark_on_the_same_folder_is_refused(tmp_path: Path) -> None:
    """Two runs on one --out used to duplicate all work and delete each other's tour frames."""
    import os
    import socket

    from obsgraph.bench.active import ActiveSuiteConfig
    from obsgraph.bench.aeqa import AEQAConfig, AEQARunner
    from obsgraph.bench.results import LOCK_FILE

    folder = tmp_path / "run"
    folder.mkdir()
    (folder / LOCK_FILE).write_text(json.dumps({"pid": os.getppid(), "host": socket.gethostname(), "started": "now"}))
    runner = AEQARunner(AEQAConfig(suite=ActiveSuiteConfig(houses=1), progress=False), folder, lambda eyes: None)
    with pytest.raises(ConfigError, match="in use by process"):
        runner.run()
    assert not (folder / "config.json").exists()  # nothing was written


def test_a_damaged_record_is_run_again_not_trusted_or_fatal(tmp_path: Path) -> None:
    from obsgraph.bench.results import ResultStore

    store = ResultStore(tmp_path)
    (tmp_path / "obsgraph").mkdir()
    (tmp_path / "obsgraph" / "1000-000.json").write_text('{"question_id": "1000-0')  # cut off mid-write
    store.write(result("1000-001", 100.0))
    with pytest.warns(UserWarning, match="damaged"):
        assert not store.has("obsgraph", "1000-000")
    assert (tmp_path / "obsgraph" / "1000-000.json.damaged").is_file()
    assert store.has("obsgraph", "1000-001") and not store.has("obsgraph", "1000-002")


# --- records are checksummed: an edited record is not trusted ----------------------------------


def test_a_record_carries_the_checksum_of_its_content(tmp_path: Path) -> None:
    store = ResultStore(tmp_path)
    path = store.write(result("1000-000", 100.0))
    stored = json.loads(path.read_text())
    assert stored[CHECKSUM_KEY] == record_checksum(stored) == record_checksum(result("1000-000", 100.0).to_json_dict())
    assert QuestionResult.from_json_dict(stored) == result("1000-000", 100.0)  # the schema takes the field


def test_an_edited_score_is_detected_moved_aside_and_redone(tmp_path: Path) -> None:
    store = ResultStore(tmp_path)
    path = store.write(result("1000-000", 0.0))
    store.write(result("1000-001", 0.0))
    edited = json.loads(path.read_text())
    edited["score"], edited["correct"] = 100.0, True  # a hand edit, still a valid record
    path.write_text(json.dumps(edited, indent=1))
    with pytest.warns(UserWarning, match=r"1000-000\.json is damaged: its content does not match its sha256"):
        assert not store.has("obsgraph", "1000-000")
    assert not path.exists() and json.loads((tmp_path / "obsgraph" / "1000-000.json.damaged").read_text()) == edited
    store.write(result("1000-000", 0.0))  # the question is answered again
    assert store.has("obsgraph", "1000-000") and [r.score for r in store.results("obsgraph")] == [0.0, 0.0]


def test_an_edited_record_is_left_out_of_the_summary(tmp_path: Path) -> None:
    store = ResultStore(tmp_path)
    path = store.write(result("1000-000", 0.0))
    store.write(result("1000-001", 100.0))
    path.write_text(path.read_text().replace('"score": 0.0', '"score": 100.0'))
    with pytest.warns(UserWarning, match="1000-000.json is damaged"):
        kept = store.results("obsgraph")
    assert [r.question_id for r in kept] == ["1000-001"] and (tmp_path / "obsgraph" / "1000-000.json.damaged").is_file()
    assert summarise({"obsgraph": kept})[0].n_questions == 1
    with pytest.raises(FormatError, match="no result"):
        store.get("obsgraph", "1000-000")


def test_a_record_without_a_checksum_is_redone(tmp_path: Path) -> None:
    store = ResultStore(tmp_path)
    path = store.path_of("obsgraph", "1000-000")
    path.parent.mkdir()
    path.write_text(json.dumps(result("1000-000", 100.0).to_json_dict(), indent=1))  # as written before checksums
    with pytest.warns(UserWarning, match="1000-000.json is damaged: it has no sha256 checksum"):
        assert not store.has("obsgraph", "1000-000")
    assert (tmp_path / "obsgraph" / "1000-000.json.damaged").is_file() and store.results("obsgraph") == ()


def test_an_intact_record_is_kept_whatever_its_layout(tmp_path: Path, recwarn: pytest.WarningsRecorder) -> None:
    store = ResultStore(tmp_path)
    path = store.write(result("1000-000", 100.0))
    stored = json.loads(path.read_text())
    path.write_text(json.dumps(dict(reversed(stored.items()))))  # other key order, no indentation: same content
    assert store.has("obsgraph", "1000-000") and store.get("obsgraph", "1000-000") == result("1000-000", 100.0)
    assert store.results("obsgraph") == (result("1000-000", 100.0),)
    assert path.is_file() and not recwarn.list


def test_a_record_cannot_shadow_the_checksum_field(tmp_path: Path) -> None:
    with pytest.raises(FormatError, match="field named 'sha256'"):
        ResultStore(tmp_path).write_record("obsgraph", "1000-000", {"sha256": "mine"})


def test_a_damaged_config_is_a_format_error_naming_it(tmp_path: Path) -> None:
    """A run folder whose config.json was cut short ended a resume in a JSONDecodeError."""
    store = ResultStore(tmp_path)
    store.write_config({"suite": "embedded", "seed": 1000, "methods": ["obsgraph"]})
    for damaged in (b'{"suite": "emb', b"[1, 2]", b"\xff\xfe{}"):
        (tmp_path / "config.json").write_bytes(damaged)
        with pytest.raises(FormatError, match="config.json"):
            store.write_config({"suite": "embedded", "seed": 1000, "methods": ["obsgraph"]})
