"""A-EQA on the embedded suite (:mod:`obsgraph.bench.aeqa`): episode specs, the runner (every
method, resumable), summaries and ``obsgraph bench a-eqa``."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from helpers.active_cases import SUITE, TINY_CLI
from helpers.active_cases import offline as _offline

from obsgraph.agent.loop import METHODS
from obsgraph.agent.trace import EpisodeTrace
from obsgraph.bench.active import object_view_points
from obsgraph.bench.aeqa import (
    AEQAConfig,
    AEQAResult,
    AEQARunner,
    aeqa_episodes,
    aeqa_questions,
    format_aeqa_table,
    summarise_aeqa,
)
from obsgraph.bench.metrics import paired_comparison
from obsgraph.cli.main import main
from obsgraph.core.errors import ConfigError
from obsgraph.envs.embedded.navigation import NavGrid


def test_aeqa_starts_away_from_the_evidence_with_a_positive_reference(house) -> None:  # noqa: ANN001
    nav = NavGrid.from_footprints(house.obstacle_footprints(), house.bounds_xy, SUITE.env_config.navigation)
    config = AEQAConfig(suite=SUITE, questions_per_house=4)
    questions = aeqa_questions(house, config)
    specs = aeqa_episodes(house, nav, questions, config)
    again = aeqa_episodes(house, nav, questions, config)
    assert specs and [(s.question_id, s.start_xy, s.reference_path_length_m) for s in specs] == [
        (s.question_id, s.start_xy, s.reference_path_length_m) for s in again
    ]
    by_id = {q.question_id: q for q in questions}
    assert [by_id[s.question_id] for s in specs] == [q for q in questions if q.evidence]
    for spec in specs:
        question = by_id[spec.question_id]
        assert (spec.text, spec.answer, spec.scene) == (question.text, question.answer, str(house.seed))
        start = np.array(spec.start_xy)
        assert nav.is_navigable(start)
        evidence_rooms = {house.get_object(i).room_index for i in question.evidence}
        assert house.room_at(start).index not in evidence_rooms
        evidence = [house.get_object(i) for i in question.evidence]
        points = object_view_points(nav, house, evidence, config.evidence_radius_m)
        assert all(any(house.rooms[o.room_index].contains(p) for o in evidence) for p in points)
        # a geodesic is never shorter than the straight line to the nearest evidence point
        assert spec.reference_path_length_m >= np.hypot(*(points - start).T).min() - 1e-6 > 0.0


@pytest.fixture(scope="module")
def aeqa_run(tmp_path_factory: pytest.TempPathFactory) -> AEQARunner:
    runner = AEQARunner(
        AEQAConfig(suite=SUITE, questions_per_house=1, progress=False), tmp_path_factory.mktemp("aeqa"), _offline
    )
    assert runner.run() == len(METHODS)
    return runner


def test_aeqa_writes_one_scored_record_per_method(aeqa_run: AEQARunner) -> None:
    results = aeqa_run.results()
    assert list(results) == list(METHODS) and all(len(r) == 1 for r in results.values())
    for method, (result,) in results.items():
        assert result.method == method and result.judge == "exact"
        assert result.raw_score == (5 if result.correct else 1)
        assert result.reference_path_length_m > 0 and result.steps >= 1 and result.n_queries >= 1
        assert (aeqa_run.store.results.root / method / f"{result.question_id}.json").is_file()
        trace_path = aeqa_run.store.results.root / method / "traces" / f"{result.question_id}.json"
        trace = EpisodeTrace.from_json(trace_path.read_text())
        assert trace.method == method and len(trace.steps) == result.steps
        assert trace.answer == result.answer and trace.stopped_by == result.stopped_by
    summaries = summarise_aeqa(results)
    for summary in summaries:
        (result,) = results[summary.method]
        weight = result.reference_path_length_m / max(result.reference_path_length_m, result.agent_path_length_m)
        assert summary.llm_match == pytest.approx(25.0 * (result.raw_score - 1))
        assert summary.llm_spl == pytest.approx(summary.llm_match * weight)
        assert summary.queries_per_step == pytest.approx(result.n_queries / result.steps)
    assert summaries[0].method == "obsgraph" and summaries[0].vs_reference is None
    assert all(s.vs_reference is not None and s.vs_reference.n_pairs == 1 for s in summaries[1:])
    assert all(s.budget_outs == sum(r.stopped_by == "budget" for r in results[s.method]) for s in summaries)
    table = format_aeqa_table(summaries)
    assert all(m in table for m in METHODS) and "LLM-SPL" in table and "img/VLM q" in table
    assert "budget-outs" in table and "vs ObsGraph" in table


def test_aeqa_resumes_and_refuses_other_settings(aeqa_run: AEQARunner) -> None:
    assert aeqa_run.run() == 0
    (result,) = aeqa_run.results()["E1"]
    (aeqa_run.store.results.root / "E1" / f"{result.question_id}.json").unlink()
    assert aeqa_run.run() == 1
    (redone,) = aeqa_run.results()["E1"]
    assert replace(redone, latency_s=0.0) == replace(result, latency_s=0.0)
    other = AEQARunner(
        AEQAConfig(suite=SUITE, questions_per_house=2, progress=False), aeqa_run.store.results.root, _offline
    )
    with pytest.raises(ConfigError):
        other.run()


def test_an_edited_aeqa_record_is_not_trusted_but_run_again(aeqa_run: AEQARunner) -> None:
    (result,) = aeqa_run.results()["E1"]
    path = aeqa_run.store.results.root / "E1" / f"{result.question_id}.json"
    edited = json.loads(path.read_text())
    edited["raw_score"] = 6 - edited["raw_score"]
    path.write_text(json.dumps(edited, indent=1))
    with pytest.warns(UserWarning, match="does not match its sha256 checksum"):
        assert aeqa_run.results()["E1"] == ()  # left out of summaries, moved aside
    assert path.with_name(path.name + ".damaged").is_file()
    assert aeqa_run.run() == 1
    (redone,) = aeqa_run.results()["E1"]
    assert replace(redone, latency_s=0.0) == replace(result, latency_s=0.0)


def _aeqa_result(
    question_id: str, method: str, raw_score: int, stopped_by: str | None = "termination", steps: int = 4
) -> AEQAResult:
    return AEQAResult(
        question_id=question_id,
        method=method,
        scene="0",
        question="What colour is the sofa?",
        category="attribute recognition",
        kind="colour",
        answer="red" if raw_score == 5 else "blue",
        scored_answer="red" if raw_score == 5 else "blue",
        reference="red",
        judge="exact",
        raw_score=raw_score,
        correct=raw_score == 5,
        reference_path_length_m=2.0,
        agent_path_length_m=3.0,
        start_xy=(1.0, 1.0),
        steps=steps,
        stopped_by=stopped_by,
        move_failures=0,
        agent_error=None,
        n_queries=steps,
        n_image_queries=1,
        n_images=2,
        llm_calls=0,
        latency_s=0.1,
    )


def test_aeqa_summary_compares_with_obsgraph_and_counts_budget_outs() -> None:
    ours = [
        _aeqa_result("0-000", "obsgraph", 5),
        _aeqa_result("0-001", "obsgraph", 3, "budget"),
        _aeqa_result("0-002", "obsgraph", 1),
    ]
    theirs = [
        _aeqa_result("0-000", "3dmem", 1, "budget"),
        _aeqa_result("0-001", "3dmem", 3, "budget"),
        _aeqa_result("0-002", "3dmem", 2, None),
        _aeqa_result("0-009", "3dmem", 5),
    ]
    summaries = summarise_aeqa({"3dmem": theirs, "obsgraph": ours, "E1": []}, seed=3)
    assert [s.method for s in summaries] == ["3dmem", "obsgraph"]
    them, us = summaries
    assert (them.budget_outs, us.budget_outs) == (2, 1)  # None (loop guard) and other stops are not budget-outs
    assert us.vs_reference is None
    # Points 25·(s − 1) on the shared questions: 0 vs 100, 50 vs 50, 25 vs 0 -> 1 win, 1 loss, 1 tie, mean −25.
    vs = them.vs_reference
    assert (vs.n_pairs, vs.wins, vs.losses, vs.ties) == (3, 1, 1, 1) and vs.mean_difference == pytest.approx(-25.0)
    assert vs == paired_comparison(
        {"0-000": 0.0, "0-001": 50.0, "0-002": 25.0}, {"0-000": 100.0, "0-001": 50.0, "0-002": 0.0}, seed=3
    )
    assert summarise_aeqa({"3dmem": theirs})[0].vs_reference is None  # no reference results
    lines = format_aeqa_table(summaries).splitlines()
    header = lines[0]
    assert "budget-outs" in header and "vs ObsGraph" in header
    assert lines[2].startswith("3dmem") and f"1/1 -25.0 [{vs.ci_low:.1f}, {vs.ci_high:.1f}]" in lines[2]
    assert lines[3][header.index("vs ObsGraph") :].split()[0] == "–"
    budget_end = header.index("budget-outs") + len("budget-outs")  # right-aligned: the cell ends where the name does
    assert [line[:budget_end].split()[-1] for line in lines[2:]] == ["2", "1"]


def test_cli_a_eqa_prints_the_table_and_writes_the_summary(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "run"
    assert (
        main(
            ["bench", "a-eqa", *TINY_CLI, "--method", "obsgraph,3dmem", "--questions-per-house", "1", "--out", str(out)]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert "A-EQA (embedded houses 0..0; reasoner offline; judge exact); 2 episodes run now" in printed
    assert "LLM-Match" in printed and "obsgraph" in printed and "3dmem" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert [m["method"] for m in summary["methods"]] == ["obsgraph", "3dmem"]
    assert summary["methods"][0]["vs_reference"] is None and summary["methods"][1]["vs_reference"]["n_pairs"] == 1
    assert all(isinstance(m["budget_outs"], int) for m in summary["methods"])
    assert (
        main(
            ["bench", "a-eqa", *TINY_CLI, "--method", "obsgraph,3dmem", "--questions-per-house", "1", "--out", str(out)]
        )
        == 0
    )
    assert "0 episodes run now" in capsys.readouterr().out
