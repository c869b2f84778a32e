"""GOAT on the embedded suite (:mod:`obsgraph.bench.goat`): episode specs, the goal oracle, memory
kept across subtasks, the runner (every method, resumable), summaries and ``obsgraph bench goat``."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from helpers.active_cases import SUITE, TINY_CLI
from helpers.active_cases import offline as _offline

from obsgraph.agent.loop import METHODS
from obsgraph.agent.trace import EpisodeTrace
from obsgraph.bench.active import make_agent
from obsgraph.bench.embedded_oracle import embedded_perception
from obsgraph.bench.episode import continue_episode
from obsgraph.bench.goat import (
    MIN_GOAL_IMAGE_FRACTION,
    GoalOracleAnswerer,
    GOATConfig,
    GOATRunner,
    GOATSubtaskResult,
    format_goat_table,
    goat_episode,
    summarise_goat,
)
from obsgraph.bench.metrics import GOATMetricsConfig, paired_comparison
from obsgraph.cli.main import main
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.envs.embedded.env import EmbeddedEnv
from obsgraph.reasoning.reasoner import Evidence, ObjectCandidate, Task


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
    evidence = Evidence(
        objects=(
            ObjectCandidate("O1", "sofa", crop=crop, crop_instance_ids=few),
            ObjectCandidate("O2", "sofa", crop=crop, crop_instance_ids=mostly_goal),
        )
    )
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
        agent = make_agent(env, "obsgraph", 2, _offline(GoalOracleAnswerer({"sofa": (), "lamp": ()})), perception)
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


@pytest.fixture(scope="module")
def goat_run(tmp_path_factory: pytest.TempPathFactory) -> GOATRunner:
    runner = GOATRunner(
        GOATConfig(suite=SUITE, subtasks_per_episode=3, progress=False), tmp_path_factory.mktemp("goat"), _offline
    )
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
                (goat_run.store.results.root / method / "traces" / f"{s.subtask_id}.json").read_text()
            )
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


def _goat_result(index: int, method: str, success: bool, stopped_by: str | None = "goal_reached") -> GOATSubtaskResult:
    return GOATSubtaskResult(
        subtask_id=f"0-s{index}",
        method=method,
        scene="0",
        episode_id=0,
        subtask_index=index,
        kind=("object", "description", "image")[index % 3],
        goal_text="sofa",
        goal_instance_ids=(7,),
        answer="O1" if success else None,
        found_instance_id=7 if success else None,
        final_xy=(1.0, 1.0),
        final_distance_m=0.5 if success else 3.0,
        shortest_path_length_m=2.0,
        agent_path_length_m=4.0,
        success=success,
        spl=0.5 if success else 0.0,
        steps=5,
        stopped_by=stopped_by,
        move_failures=0,
        agent_error=None,
        n_queries=5,
        n_image_queries=1,
        n_images=2,
        llm_calls=0,
        latency_s=0.1,
    )


def test_goat_summary_compares_success_with_obsgraph_and_counts_budget_outs() -> None:
    ours = [_goat_result(0, "obsgraph", True), _goat_result(1, "obsgraph", True), _goat_result(2, "obsgraph", False)]
    theirs = [
        _goat_result(0, "E2", False, "budget"),
        _goat_result(1, "E2", True),
        _goat_result(2, "E2", True),
        _goat_result(3, "E2", False, "budget"),
        _goat_result(4, "E2", False, "budget"),
    ]
    summaries = summarise_goat({"obsgraph": ours, "E2": theirs}, GOATMetricsConfig(1.0), seed=5)
    us, them = summaries
    assert (us.budget_outs, them.budget_outs) == (0, 3) and us.vs_reference is None
    vs = them.vs_reference  # subtasks 0..2: lost 0, tied 1, won 2 -> mean (−100 + 0 + 100)/3 = 0
    assert (vs.n_pairs, vs.wins, vs.losses, vs.ties) == (3, 1, 1, 1) and vs.mean_difference == pytest.approx(0.0)
    assert vs == paired_comparison({"0-s0": 0, "0-s1": 100, "0-s2": 100}, {"0-s0": 100, "0-s1": 100, "0-s2": 0}, seed=5)
    assert summarise_goat({"obsgraph": ours, "E2": theirs})[1].vs_reference == paired_comparison(
        {"0-s0": 0, "0-s1": 100, "0-s2": 100}, {"0-s0": 100, "0-s1": 100, "0-s2": 0}
    )  # seed 0 by default
    assert summarise_goat({"E2": theirs})[0].vs_reference is None
    lines = format_goat_table(summaries).splitlines()
    header = lines[0]
    assert "budget-outs" in header and "vs ObsGraph" in header
    assert lines[2][header.index("vs ObsGraph") :].split()[0] == "–"
    assert f"1/1 +0.0 [{vs.ci_low:.1f}, {vs.ci_high:.1f}]" in lines[3]
    budget_end = header.index("budget-outs") + len("budget-outs")
    assert [line[:budget_end].split()[-1] for line in lines[2:]] == ["0", "3"]


def test_cli_goat_prints_the_table(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "run"
    assert main(["bench", "goat", *TINY_CLI, "--method", "E2", "--subtasks", "2", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "2 subtasks run now" in printed and "description S/SPL" in printed and "E2" in printed
    assert "success within 0.25 m (GOAT-Bench's threshold)" in printed  # beside 3D-Mem's 1 m
    assert (out / "summary.md").read_text().startswith("```")
    assert main(["bench", "goat", *TINY_CLI, "--method", "blind", "--out", str(out)]) == 2  # a usage error
    assert "unknown agent method(s) ['blind']" in (err := capsys.readouterr().err) and "EM-EQA" in err
