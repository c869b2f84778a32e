"""A-EQA and GOAT on the embedded suite: goal geometry, episode specs, the goal oracle, memory kept
across subtasks, the runners (every method, resumable) and ``obsgraph bench a-eqa|goat``."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from obsgraph.agent.loop import METHODS
from obsgraph.agent.trace import EpisodeTrace
from obsgraph.bench.episode import continue_episode
from obsgraph.bench.active import ActiveSuiteConfig, goal_view_points, make_agent, nearest_goal_distance_m
from obsgraph.bench.aeqa import (
    AEQAConfig,
    AEQAResult,
    AEQARunner,
    aeqa_episodes,
    aeqa_questions,
    format_aeqa_table,
    summarise_aeqa,
)
from obsgraph.bench.goat import (
    MIN_GOAL_IMAGE_FRACTION,
    GOATConfig,
    GOATRunner,
    GOATSubtaskResult,
    GoalOracleAnswerer,
    format_goat_table,
    goat_episode,
    summarise_goat,
)
from obsgraph.bench.embedded_oracle import embedded_perception
from obsgraph.bench.metrics import GOATMetricsConfig, paired_comparison
from obsgraph.perception.text import HashedWordEmbedder
from obsgraph.cli.main import main
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.envs.embedded.env import EmbeddedEnv
from obsgraph.envs.embedded.house import generate_house
from obsgraph.envs.embedded.navigation import NavGrid
from obsgraph.reasoning.offline import OfflineReasoner
from obsgraph.reasoning.reasoner import Evidence, ObjectCandidate, Task

SUITE = ActiveSuiteConfig(houses=1, seed=0, n_rooms=4, rig_width=64, rig_height=48, renderer="numpy", max_steps=3)
_EMBED = HashedWordEmbedder()
TINY_CLI = ["--suite", "embedded", "--houses", "1", "--seed", "0", "--rooms", "4", "--width", "64", "--height", "48",
            "--renderer", "numpy", "--max-steps", "2", "--text-embedder", "words", "--no-progress"]


def _offline(answerer):  # noqa: ANN001, ANN202 - a ReasonerFactory
    return OfflineReasoner(_EMBED, visual_answerer=answerer)


# --- goal geometry ---------------------------------------------------------------------------------


def _corridor() -> NavGrid:
    """A 1 × 10 corridor of 0.5 m cells: centres at x = 0.25 .. 4.75, y = 0.25."""
    return NavGrid.from_mask(np.ones((1, 10), dtype=bool), (0.0, 0.0), 0.5)


def test_view_points_are_the_cells_within_the_radius_of_a_box() -> None:
    nav = _corridor()
    points = goal_view_points(nav, np.array([[3.0, 0.0, 3.2, 0.5]]), radius_m=0.6)
    # centres 2.75 (0.25 m left), 3.25 (0.05 m right), 3.75 (0.55 m) are within 0.6 m; 2.25 (0.75 m) is not
    np.testing.assert_allclose(points[:, 0], [2.75, 3.25, 3.75])
    far = goal_view_points(nav, np.array([[20.0, 0.0, 21.0, 1.0]]), radius_m=0.5)
    np.testing.assert_allclose(far, [[4.75, 0.25]])
    with pytest.raises(FormatError):
        goal_view_points(nav, np.zeros((0, 4)), 1.0)


def test_nearest_goal_distance_is_the_geodesic_to_the_closest_point() -> None:
    nav = _corridor()
    points = np.array([[4.25, 0.25], [2.25, 0.25]])
    distance, point = nearest_goal_distance_m(nav, np.array([0.25, 0.25]), points)
    assert distance == pytest.approx(2.0) and tuple(point) == (2.25, 0.25)
    smooth, _ = nearest_goal_distance_m(nav, np.array([0.25, 0.25]), points, smooth=True)
    assert smooth == pytest.approx(2.0)
    assert nearest_goal_distance_m(nav, np.array([2.25, 0.25]), points)[0] == 0.0


# --- episode specs ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def house():  # noqa: ANN201
    return generate_house(0, SUITE.house_config)


def test_aeqa_starts_away_from_the_evidence_with_a_positive_reference(house) -> None:  # noqa: ANN001
    nav = NavGrid.from_footprints(house.obstacle_footprints(), house.bounds_xy, SUITE.env_config.navigation)
    config = AEQAConfig(suite=SUITE, questions_per_house=4)
    questions = aeqa_questions(house, config)
    specs = aeqa_episodes(house, nav, questions, config)
    again = aeqa_episodes(house, nav, questions, config)
    assert specs and [(s.question_id, s.start_xy, s.reference_path_length_m) for s in specs] == [
        (s.question_id, s.start_xy, s.reference_path_length_m) for s in again]
    by_id = {q.question_id: q for q in questions}
    assert [by_id[s.question_id] for s in specs] == [q for q in questions if q.evidence]
    for spec in specs:
        question = by_id[spec.question_id]
        assert (spec.text, spec.answer, spec.scene) == (question.text, question.answer, str(house.seed))
        start = np.array(spec.start_xy)
        assert nav.is_navigable(start)
        evidence_rooms = {house.get_object(i).room_index for i in question.evidence}
        assert house.room_at(start).index not in evidence_rooms
        boxes = np.array([[*house.get_object(i).bbox_min[:2], *house.get_object(i).bbox_max[:2]]
                          for i in question.evidence])
        points = goal_view_points(nav, boxes, config.evidence_radius_m)
        # a geodesic is never shorter than the straight line to the nearest evidence point
        assert spec.reference_path_length_m >= np.hypot(*(points - start).T).min() - 1e-6 > 0.0


def test_goat_episode_cycles_kinds_over_distinct_ground_truth_goals(house) -> None:  # noqa: ANN001
    with EmbeddedEnv(house, SUITE.env_config) as env:
        episode = goat_episode(house, env, GOATConfig(suite=SUITE, subtasks_per_episode=3))
        again = goat_episode(house, env, GOATConfig(suite=SUITE, subtasks_per_episode=3))
    table = {o.instance_id: o for o in house.ground_truth().objects}
    assert [s.kind for s in episode.subtasks] == ["object", "description", "image"]
    assert [s.text for s in episode.subtasks] == [s.text for s in again.subtasks]
    categories = [table[s.goal_instance_ids[0]].category for s in episode.subtasks]
    assert len(set(categories)) == 3
    by_kind = {s.kind: s for s in episode.subtasks}
    category = by_kind["object"].text
    assert set(by_kind["object"].goal_instance_ids) == {o.instance_id for o in table.values() if o.category == category}
    (target,) = (table[i] for i in by_kind["description"].goal_instance_ids)
    assert by_kind["description"].text == f"the {target.colour} {target.category} in the {target.room_name}"
    image = by_kind["image"]
    assert image.goal_image is not None and image.goal_image.shape == (48, 64, 3)
    assert image.task.kind == "goat_image" and image.task.goal_image is image.goal_image
    assert 0.0 < MIN_GOAL_IMAGE_FRACTION < 1.0 and len(image.goal_instance_ids) == 1
    for spec in episode.subtasks:
        assert spec.view_points_xy.ndim == 2 and len(spec.view_points_xy)


def test_the_goal_oracle_names_the_object_whose_crop_shows_a_goal() -> None:
    oracle = GoalOracleAnswerer({"sofa": (7, 8)})
    crop = np.zeros((6, 6, 3), np.uint8)
    mostly_goal = np.full((6, 6), 8, np.int32)
    few = np.zeros((6, 6), np.int32)
    few[0, :3] = 7
    evidence = Evidence(objects=(ObjectCandidate("O1", "sofa", crop=crop, crop_instance_ids=few),
                                 ObjectCandidate("O2", "sofa", crop=crop, crop_instance_ids=mostly_goal)))
    found = oracle.answer(Task("goat_object", "sofa"), evidence)
    assert (found.answer, found.confidence) == ("O2", 1.0)
    missed = oracle.answer(Task("goat_object", "sofa"), Evidence(objects=evidence.objects[:1]))
    assert missed.answer is None and missed.confidence == 0.0
    # A small goal (id 7, 12 px) on a wall (id 50) in a 10 x 10 crop: 12 % of the crop, but all of
    # its object pixels once the wall is known as background; another object (id 9, 40 px) beside
    # it makes it 12 / 52 < 25 % of the object pixels again.
    big_crop = np.zeros((10, 10, 3), np.uint8)
    on_wall = np.full((10, 10), 50, np.int32)
    on_wall[3:6, 2:6] = 7
    on_wall[0, 0] = 0
    wall = Evidence(objects=(ObjectCandidate("O3", "sofa", crop=big_crop, crop_instance_ids=on_wall),))
    assert oracle.answer(Task("goat_object", "sofa"), wall).answer is None
    knows_walls = GoalOracleAnswerer({"sofa": (7, 8)}, background=[50])
    assert knows_walls.answer(Task("goat_object", "sofa"), wall).answer == "O3"
    on_wall[6:10, :] = 9
    assert knows_walls.answer(Task("goat_object", "sofa"), wall).answer is None
    with pytest.raises(ConfigError):
        oracle.answer(Task("goat_object", "lamp"), evidence)
    assert oracle.answer(Task("eqa", "What colour is the sofa?"), evidence).answer is None


def test_next_task_keeps_the_memory_and_restarts_the_task(house) -> None:  # noqa: ANN001
    perception = embedded_perception(house, ())
    with EmbeddedEnv(house, SUITE.env_config) as env:
        agent = make_agent(env, "obsgraph", 2, _offline(GoalOracleAnswerer({"sofa": (), "lamp": ()})),
                                    perception)
        with pytest.raises(FormatError):
            agent.next_task(Task("goat_object", "lamp"))
        agent.reset(Task("goat_object", "sofa"), tuple(float(v) for v in house.bounds_xy), 2)
        first = continue_episode(env, agent, env.reset(), 2)
        frames_seen = agent.graph.n_frames_seen
        assert first.steps == 3 and first.trace.stopped_by == "budget" and frames_seen > 0
        agent.next_task(Task("goat_object", "lamp"), 1)
        assert agent.steps == () and not agent.is_done and agent.graph.n_frames_seen == frames_seen
        second = continue_episode(env, agent, (), 1)
        assert second.trace.task_text == "lamp" and second.steps == 2
        assert second.path_length_m == pytest.approx(env.path_length_m - first.path_length_m)
        with pytest.raises(ConfigError):
            agent.reset(Task("goat_object", "sofa"), tuple(float(v) for v in house.bounds_xy))
        with pytest.raises(ConfigError):
            agent.next_task(Task("goat_object", "sofa"), -1)


# --- runners ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def aeqa_run(tmp_path_factory: pytest.TempPathFactory) -> AEQARunner:
    runner = AEQARunner(AEQAConfig(suite=SUITE, questions_per_house=1, progress=False),
                        tmp_path_factory.mktemp("aeqa"), _offline)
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
    other = AEQARunner(AEQAConfig(suite=SUITE, questions_per_house=2, progress=False), aeqa_run.store.results.root,
                       _offline)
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


@pytest.fixture(scope="module")
def goat_run(tmp_path_factory: pytest.TempPathFactory) -> GOATRunner:
    runner = GOATRunner(GOATConfig(suite=SUITE, subtasks_per_episode=3, progress=False),
                        tmp_path_factory.mktemp("goat"), _offline)
    assert runner.run() == 3 * len(METHODS)
    return runner


def test_goat_scores_every_subtask_of_every_method(goat_run: GOATRunner) -> None:
    results = goat_run.results()
    assert list(results) == list(METHODS)
    for method, subtasks in results.items():
        assert [s.kind for s in subtasks] == ["object", "description", "image"]
        for s in subtasks:
            assert s.success == (s.final_distance_m < 1.0)
            longest = max(s.shortest_path_length_m, s.agent_path_length_m)
            expected = (1.0 if longest == 0 else s.shortest_path_length_m / longest) if s.success else 0.0
            assert s.spl == pytest.approx(expected)
            assert s.found_instance_id is None or s.answer is not None
            trace = EpisodeTrace.from_json(
                (goat_run.store.results.root / method / "traces" / f"{s.subtask_id}.json").read_text())
            assert trace.task_text == s.goal_text and trace.answer == s.answer
    summaries = summarise_goat(results)
    for summary in summaries:
        assert summary.success_pct == pytest.approx(100 * np.mean([s.success for s in results[summary.method]]))
        assert summary.spl_pct == pytest.approx(100 * np.mean([s.spl for s in results[summary.method]]))
        assert [k for k, _ in summary.success_pct_by_kind] == ["object", "description", "image"]
    assert summaries[0].vs_reference is None and all(s.vs_reference.n_pairs == 3 for s in summaries[1:])
    assert all(s.budget_outs == sum(r.stopped_by == "budget" for r in results[s.method]) for s in summaries)
    table = format_goat_table(summaries)
    assert all(m in table for m in METHODS) and "image S/SPL" in table
    assert "budget-outs" in table and "vs ObsGraph" in table


def test_goat_reruns_an_incomplete_episode_from_its_start(goat_run: GOATRunner) -> None:
    assert goat_run.run() == 0
    before = goat_run.results()["3dmem"]
    (goat_run.store.results.root / "3dmem" / f"{before[1].subtask_id}.json").unlink()
    assert goat_run.run() == 3
    after = goat_run.results()["3dmem"]
    assert [(s.answer, s.final_xy) for s in after] == [(s.answer, s.final_xy) for s in before]


def test_goat_records_are_plain_json(goat_run: GOATRunner) -> None:
    path = next((goat_run.store.results.root / "obsgraph").glob("*.json"))
    data = json.loads(path.read_text())
    assert data["method"] == "obsgraph" and data["kind"] in ("object", "description", "image")
    assert math.isfinite(data["shortest_path_length_m"])


def test_configs_refuse_bad_methods_and_settings() -> None:
    with pytest.raises(ConfigError):
        AEQAConfig(methods=("obsgraph", "blind"))
    with pytest.raises(ConfigError):
        AEQAConfig(methods=())
    with pytest.raises(ConfigError):
        GOATConfig(subtasks_per_episode=0)
    with pytest.raises(ConfigError):
        GOATConfig(success_distance_m=0.0)
    with pytest.raises(ConfigError):
        ActiveSuiteConfig(max_steps=0)


# --- summaries -------------------------------------------------------------------------------------


def _aeqa_result(question_id: str, method: str, raw_score: int, stopped_by: str | None = "termination",
                 steps: int = 4) -> AEQAResult:
    return AEQAResult(
        question_id=question_id, method=method, scene="0", question="What colour is the sofa?",
        category="attribute recognition", kind="colour", answer="red" if raw_score == 5 else "blue",
        scored_answer="red" if raw_score == 5 else "blue", reference="red", judge="exact", raw_score=raw_score,
        correct=raw_score == 5, reference_path_length_m=2.0,
        agent_path_length_m=3.0, start_xy=(1.0, 1.0), steps=steps, stopped_by=stopped_by, move_failures=0,
        agent_error=None, n_queries=steps, n_image_queries=1, n_images=2, llm_calls=0, latency_s=0.1)


def _goat_result(index: int, method: str, success: bool, stopped_by: str | None = "goal_reached") -> GOATSubtaskResult:
    return GOATSubtaskResult(
        subtask_id=f"0-s{index}", method=method, scene="0", episode_id=0, subtask_index=index,
        kind=("object", "description", "image")[index % 3], goal_text="sofa", goal_instance_ids=(7,),
        answer="O1" if success else None, found_instance_id=7 if success else None, final_xy=(1.0, 1.0),
        final_distance_m=0.5 if success else 3.0, shortest_path_length_m=2.0, agent_path_length_m=4.0,
        success=success, spl=0.5 if success else 0.0, steps=5, stopped_by=stopped_by, move_failures=0,
        agent_error=None, n_queries=5, n_image_queries=1, n_images=2, llm_calls=0, latency_s=0.1)


def test_aeqa_summary_compares_with_obsgraph_and_counts_budget_outs() -> None:
    ours = [_aeqa_result("0-000", "obsgraph", 5), _aeqa_result("0-001", "obsgraph", 3, "budget"),
            _aeqa_result("0-002", "obsgraph", 1)]
    theirs = [_aeqa_result("0-000", "3dmem", 1, "budget"), _aeqa_result("0-001", "3dmem", 3, "budget"),
              _aeqa_result("0-002", "3dmem", 2, None), _aeqa_result("0-009", "3dmem", 5)]
    summaries = summarise_aeqa({"3dmem": theirs, "obsgraph": ours, "E1": []}, seed=3)
    assert [s.method for s in summaries] == ["3dmem", "obsgraph"]
    them, us = summaries
    assert (them.budget_outs, us.budget_outs) == (2, 1)  # None (loop guard) and other stops are not budget-outs
    assert us.vs_reference is None
    # Points 25·(s − 1) on the shared questions: 0 vs 100, 50 vs 50, 25 vs 0 -> 1 win, 1 loss, 1 tie, mean −25.
    vs = them.vs_reference
    assert (vs.n_pairs, vs.wins, vs.losses, vs.ties) == (3, 1, 1, 1) and vs.mean_difference == pytest.approx(-25.0)
    assert vs == paired_comparison({"0-000": 0.0, "0-001": 50.0, "0-002": 25.0},
                                   {"0-000": 100.0, "0-001": 50.0, "0-002": 0.0}, seed=3)
    assert summarise_aeqa({"3dmem": theirs})[0].vs_reference is None  # no reference results
    lines = format_aeqa_table(summaries).splitlines()
    header = lines[0]
    assert "budget-outs" in header and "vs ObsGraph" in header
    assert lines[2].startswith("3dmem") and f"1/1 -25.0 [{vs.ci_low:.1f}, {vs.ci_high:.1f}]" in lines[2]
    assert lines[3][header.index("vs ObsGraph"):].split()[0] == "–"
    budget_end = header.index("budget-outs") + len("budget-outs")  # right-aligned: the cell ends where the name does
    assert [line[:budget_end].split()[-1] for line in lines[2:]] == ["2", "1"]


def test_goat_summary_compares_success_with_obsgraph_and_counts_budget_outs() -> None:
    ours = [_goat_result(0, "obsgraph", True), _goat_result(1, "obsgraph", True), _goat_result(2, "obsgraph", False)]
    theirs = [_goat_result(0, "E2", False, "budget"), _goat_result(1, "E2", True), _goat_result(2, "E2", True),
              _goat_result(3, "E2", False, "budget"), _goat_result(4, "E2", False, "budget")]
    summaries = summarise_goat({"obsgraph": ours, "E2": theirs}, GOATMetricsConfig(1.0), seed=5)
    us, them = summaries
    assert (us.budget_outs, them.budget_outs) == (0, 3) and us.vs_reference is None
    vs = them.vs_reference  # subtasks 0..2: lost 0, tied 1, won 2 -> mean (−100 + 0 + 100)/3 = 0
    assert (vs.n_pairs, vs.wins, vs.losses, vs.ties) == (3, 1, 1, 1) and vs.mean_difference == pytest.approx(0.0)
    assert vs == paired_comparison({"0-s0": 0, "0-s1": 100, "0-s2": 100}, {"0-s0": 100, "0-s1": 100, "0-s2": 0},
                                   seed=5)
    assert summarise_goat({"obsgraph": ours, "E2": theirs})[1].vs_reference == paired_comparison(
        {"0-s0": 0, "0-s1": 100, "0-s2": 100}, {"0-s0": 100, "0-s1": 100, "0-s2": 0})  # seed 0 by default
    assert summarise_goat({"E2": theirs})[0].vs_reference is None
    lines = format_goat_table(summaries).splitlines()
    header = lines[0]
    assert "budget-outs" in header and "vs ObsGraph" in header
    assert lines[2][header.index("vs ObsGraph"):].split()[0] == "–"
    assert f"1/1 +0.0 [{vs.ci_low:.1f}, {vs.ci_high:.1f}]" in lines[3]
    budget_end = header.index("budget-outs") + len("budget-outs")
    assert [line[:budget_end].split()[-1] for line in lines[2:]] == ["0", "3"]


# --- CLI -------------------------------------------------------------------------------------------


def test_cli_a_eqa_prints_the_table_and_writes_the_summary(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "run"
    assert main(["bench", "a-eqa", *TINY_CLI, "--method", "obsgraph,3dmem", "--questions-per-house", "1",
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "A-EQA (houses 0..0; reasoner offline; judge exact); 2 episodes run now" in printed
    assert "LLM-Match" in printed and "obsgraph" in printed and "3dmem" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert [m["method"] for m in summary["methods"]] == ["obsgraph", "3dmem"]
    assert summary["methods"][0]["vs_reference"] is None and summary["methods"][1]["vs_reference"]["n_pairs"] == 1
    assert all(isinstance(m["budget_outs"], int) for m in summary["methods"])
    assert main(["bench", "a-eqa", *TINY_CLI, "--method", "obsgraph,3dmem", "--questions-per-house", "1",
                 "--out", str(out)]) == 0
    assert "0 episodes run now" in capsys.readouterr().out


def test_cli_goat_prints_the_table(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "run"
    assert main(["bench", "goat", *TINY_CLI, "--method", "E2", "--subtasks", "2", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "2 subtasks run now" in printed and "description S/SPL" in printed and "E2" in printed
    assert (out / "summary.md").read_text().startswith("```")
    assert main(["bench", "goat", *TINY_CLI, "--method", "blind", "--out", str(out)]) == 2  # a usage error
    assert "unknown method(s) ['blind']" in capsys.readouterr().err
