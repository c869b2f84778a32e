"""Tests of the agent loop (agent/loop.py) and its trace (agent/trace.py): full CPU episodes."""

from __future__ import annotations

import json
import math
import zlib

import numpy as np
import pytest

from obsgraph.agent.loop import METHODS, Agent, AgentConfig, builder_config_for, make_retriever, method_preset
from obsgraph.agent.trace import EpisodeTrace
from obsgraph.bench.embedded_oracle import embedded_perception
from obsgraph.bench.episode import run_episode
from obsgraph.core.actions import MoveTo, Stop
from obsgraph.core.config import config_from_dict
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import HouseConfig, generate_house
from obsgraph.envs.embedded.questions import exact_answer_match, exact_match, generate_questions
from obsgraph.envs.embedded.render import RenderConfig
from obsgraph.graph.builder import GraphBuilder, GraphBuilderConfig
from obsgraph.perception.embedders import ColorHistogramEmbedder
from obsgraph.reasoning.llm import Accounting, CallRecord
from obsgraph.reasoning.offline import OfflineReasoner, OfflineReasonerConfig
from obsgraph.reasoning.reasoner import SnapshotChoice, Task, TerminationDecision
from obsgraph.retrieval.baselines import ThreeDMemRetriever
from obsgraph.retrieval.hierarchical import HierarchicalRetriever

STEPS = 4


def bag_of_words(texts):
    """A deterministic fake text embedder: hashed word counts."""
    rows = np.zeros((len(texts), 128))
    rows[:, 0] = 0.1
    for i, text in enumerate(texts):
        for word in text.lower().split():
            rows[i, 1 + zlib.crc32(word.encode()) % 127] += 1.0
    return rows


class LedgerReasoner:
    """The offline reasoner with one ledger record per query, as an LLM client would add."""

    def __init__(self, inner, ledger):
        self._inner, self._ledger = inner, ledger

    def __getattr__(self, name):
        method = getattr(self._inner, name)

        def call(*args, **kwargs):
            reply = method(*args, **kwargs)
            n_images = 0 if getattr(reply, "trace", None) is None else reply.trace.n_images
            self._ledger.add(CallRecord(name, "h", "fake", n_images, 10, 2, 0.0, False, 1, True))
            return reply

        return call


@pytest.fixture(scope="module")
def world():
    house = generate_house(1, HouseConfig(n_rooms=4))
    questions = generate_questions(house, seed=0)
    return house, questions


def make_agent(world, method, ledger=None, render=None, wrap=None, config=None):
    house, questions = world
    perception = embedded_perception(house, questions)
    reasoner = OfflineReasoner(bag_of_words, perception.visual_answerer)
    if ledger is not None:
        reasoner = LedgerReasoner(reasoner, ledger)
    if wrap is not None:
        reasoner = wrap(reasoner)
    config = method_preset(method, max_steps=STEPS) if config is None else config
    builder_config = config_from_dict(
        GraphBuilderConfig,
        {"view_selector": builder_config_for(method).view_selector, "objects": {"voxel_size_m": 0.05}},
    )
    builder = GraphBuilder(
        builder_config, room_classifier=perception.room_classifier, embed_crops=ColorHistogramEmbedder().embed_crops
    )
    retriever = (
        HierarchicalRetriever(reasoner, config.retrieval)
        if method != "3dmem"
        else ThreeDMemRetriever(reasoner, config.threedmem_retrieval)
    )
    return Agent(
        config,
        reasoner,
        perception.detector,
        builder,
        retriever,
        perception.segmenter,
        render_view=render,
        accounting=ledger,
    )


def run(world, method, question_kind="colour", ledger=None):
    house, questions = world
    env = EmbeddedEnv(
        house, EmbeddedEnvConfig(rig=RigConfig(width=96, height=72), render=RenderConfig(backend="numpy"))
    )
    agent = make_agent(world, method, ledger, render=env.render_pose)
    question = next(q for q in questions if q.kind == question_kind)
    agent.reset(Task("eqa", question.text), house.bounds_xy)
    observations = env.reset()
    actions, walked = [], []
    for _ in range(STEPS + 2):
        decision = agent.step(observations, env.agent_pose, path_length_m=env.path_length_m)
        actions.append(decision.action)
        if isinstance(decision.action, Stop):
            break
        before = env.path_length_m
        observations = env.step(decision.action).observations
        walked.append(env.path_length_m - before)
    return agent, actions, walked


@pytest.fixture(scope="module")
def obsgraph_run(world):
    ledger = Accounting()
    agent, actions, walked = run(world, "obsgraph", ledger=ledger)
    return agent, actions, walked, ledger


def test_episode_ends_within_budget_with_moves_then_one_stop(obsgraph_run):
    agent, actions, walked, _ = obsgraph_run
    # the colour of the kitchen's bottle is not readable within 4 steps at 96 × 72: the budget
    # ends the episode and the answer is the reasoner's "cannot tell"
    assert isinstance(actions[-1], Stop) and actions[-1].answer == OfflineReasonerConfig().unknown_answer
    assert all(isinstance(a, MoveTo) for a in actions[:-1])
    assert len(actions) == STEPS + 1 and agent.trace().stopped_by == "budget"
    assert agent.is_done
    assert all(0.0 <= w <= 1.0 + 1e-6 for w in walked)  # the env walks at most 1 m per step


def test_trace_is_complete_and_consistent(obsgraph_run):
    agent, actions, walked, _ = obsgraph_run
    trace = agent.trace()
    assert [s.step for s in trace.steps] == list(range(len(actions)))
    assert trace.answer == actions[-1].answer
    assert trace.steps[0].frame_indices == tuple(range(7))  # 7 views at the first step
    assert all(len(s.frame_indices) == 3 for s in trace.steps[1:])  # 3 afterwards
    for step, action in zip(trace.steps, actions):
        if isinstance(action, MoveTo):
            assert step.choice is not None and step.action.kind == "move_to"
            assert (step.action.x, step.action.y) == pytest.approx(step.choice.target_xy)
            assert step.choice.option_id in {o.option_id for o in step.options}
            assert "frontier" in step.activated_kinds
        else:
            assert step.action.kind == "stop" and step.stop_reason == trace.stopped_by
    assert trace.steps[-1].path_length_m == pytest.approx(sum(walked))
    lengths = [s.path_length_m for s in trace.steps]
    assert lengths == sorted(lengths)


def test_query_counts_match_the_ledger(obsgraph_run):
    agent, _, _, ledger = obsgraph_run
    trace = agent.trace()
    for step in trace.steps:
        assert step.ledger.calls == step.n_queries
        assert step.ledger.input_tokens == 10 * step.n_queries
        assert step.ledger.images == step.n_query_images
        queries = [q.query for q in step.queries]
        assert queries.count("check_termination") <= 1 and queries.count("choose_exploration") <= 1
        if step.action.kind == "move_to":
            assert queries.count("choose_exploration") == 1
    assert trace.ledger_calls == len(ledger) == trace.n_queries


def test_trace_round_trips_through_json(obsgraph_run, tmp_path):
    trace = obsgraph_run[0].trace()
    path = trace.write(tmp_path / "t" / "trace.json")
    again = EpisodeTrace.from_json(path.read_text())
    assert again == trace
    with pytest.raises(FormatError):
        EpisodeTrace.from_json('{"format": "other"}')


@pytest.mark.parametrize("method", ["E1", "E2", "3dmem"])
def test_method_presets_offer_only_their_options(world, method):
    agent, actions, _ = run(world, method)
    trace = agent.trace()
    kinds = {o.kind for s in trace.steps for o in s.options}
    activated = {k for s in trace.steps for k in s.activated_kinds}
    if method == "E1":
        assert "room_exploration" not in kinds | activated
    if method == "E2":
        assert "view_refinement" not in kinds | activated
    if method == "3dmem":
        assert kinds <= {"frontier"} and activated <= {"frontier"}
        assert all(s.termination is None for s in trace.steps)
        assert not any(q.query == "check_termination" for s in trace.steps for q in s.queries)
    assert all(isinstance(a, MoveTo) for a in actions[:-1]) and isinstance(actions[-1], Stop)


def test_obsgraph_offers_room_exploration_and_refinement(obsgraph_run):
    trace = obsgraph_run[0].trace()
    kinds = {o.kind for s in trace.steps for o in s.options}
    assert {"frontier", "view_refinement"} <= kinds


def test_budget_zero_answers_at_once(world):
    house, questions = world
    env = EmbeddedEnv(
        house, EmbeddedEnvConfig(rig=RigConfig(width=64, height=48), render=RenderConfig(backend="numpy"))
    )
    agent = make_agent(world, "obsgraph")
    question = next(q for q in questions if q.kind == "state")
    agent.reset(Task("eqa", question.text), house.bounds_xy, max_steps=0)
    decision = agent.step(env.reset(), env.agent_pose)
    assert isinstance(decision.action, Stop)
    assert decision.step_trace.stop_reason in ("budget", "termination")
    with pytest.raises(FormatError):
        agent.step(env.reset(), env.agent_pose)


def test_configuration_is_strict(world):
    with pytest.raises(ConfigError):
        AgentConfig(method="other")
    with pytest.raises(ConfigError):
        AgentConfig(max_steps=-1)
    with pytest.raises(ConfigError):
        config_from_dict(AgentConfig, {"max_step": 3})
    assert config_from_dict(AgentConfig, {"method": "E1", "max_steps": 3}).offers_room_exploration is False
    assert builder_config_for("3dmem").view_selector == "3dmem"
    agent = make_agent(world, "obsgraph")
    with pytest.raises(FormatError):
        agent.step((), agent_pose=None)  # type: ignore[arg-type]
    house, questions = world
    perception = embedded_perception(house, questions)
    reasoner = OfflineReasoner(bag_of_words, perception.visual_answerer)
    with pytest.raises(ConfigError, match="retrieve"):
        Agent(AgentConfig(method="3dmem"), reasoner, perception.detector, GraphBuilder(), object())  # type: ignore[arg-type]  # not a Retriever
    assert type(make_retriever(AgentConfig(method="3dmem"), reasoner)).__name__ == "ThreeDMemRetriever"
    assert math.isclose(AgentConfig().goal_reach_distance_m, 1.0)


class GoalReasoner:
    """The offline reasoner, except that it has found the search goal: the object of the first
    graph it sees that lies farthest from the start (termination for ObsGraph, the snapshot
    choice for 3D-Mem)."""

    def __init__(self, inner):
        self._inner = inner
        self.agent = None
        self.goal = None

    def __getattr__(self, name):
        return getattr(self._inner, name)

    def _goal(self):
        if self.goal is None:
            graph = self.agent.graph
            self.goal = max(graph.objects.values(), key=lambda o: float(np.hypot(*o.center[:2]))).id
        return str(self.goal)

    def check_termination(self, task, evidence):
        return TerminationDecision(True, self._goal(), 1.0, "found it")

    def choose_snapshot(self, task, snapshots, frontiers, current_view=None, objects=(), previous_option_id=None):
        return SnapshotChoice(snapshots[0].view_id, "snapshot", object_id=self._goal(), reason="found it")


@pytest.mark.parametrize("method", ["obsgraph", "3dmem"])
def test_a_found_search_goal_is_walked_to_before_stopping(world, method):
    house, questions = world
    env = EmbeddedEnv(
        house, EmbeddedEnvConfig(rig=RigConfig(width=96, height=72), render=RenderConfig(backend="numpy"))
    )
    wrapped = []
    agent = make_agent(world, method, wrap=lambda inner: wrapped.append(GoalReasoner(inner)) or wrapped[0])
    reasoner = wrapped[0]
    reasoner.agent = agent
    agent.reset(Task("goat_object", "anything"), house.bounds_xy, max_steps=30)
    observations = env.reset()
    decision = agent.step(observations, env.agent_pose)
    goal = agent.graph.get_object(reasoner.goal)
    start_gap = float(
        np.hypot(
            *np.maximum(
                np.maximum(
                    goal.bbox_min[:2] - env.agent_pose.translation[:2],
                    env.agent_pose.translation[:2] - goal.bbox_max[:2],
                ),
                0.0,
            )
        )
    )
    assert start_gap > agent.config.goal_reach_distance_m  # the goal is not at hand: walk first
    for _ in range(30):
        if isinstance(decision.action, Stop):
            break
        assert decision.step_trace.choice.kind == "goal"
        observations = env.step(decision.action).observations
        decision = agent.step(observations, env.agent_pose)
    assert isinstance(decision.action, Stop) and decision.action.answer == str(goal.id)
    assert agent.trace().stopped_by == "goal_reached"
    xy = env.agent_pose.translation[:2]
    gap = np.hypot(*np.maximum(np.maximum(goal.bbox_min[:2] - xy, xy - goal.bbox_max[:2]), 0.0))
    assert gap <= agent.config.goal_reach_distance_m + 0.15  # within reach (one grid cell of slack)


# --- methods answer, 3D-Mem walks to its snapshot, nobody ping-pongs ------------------------------


@pytest.fixture(scope="module")
def answerable_runs(world):
    """Every method on a question answerable from the start (the living room's TV), 160 × 120."""
    house, questions = world
    question = next(q for q in questions if q.kind == "function_object" and q.answer == "tv")
    env = EmbeddedEnv(
        house, EmbeddedEnvConfig(rig=RigConfig(width=160, height=120), render=RenderConfig(backend="numpy"))
    )
    runs = {}
    for method in METHODS:
        agent = make_agent(world, method, render=env.render_pose)
        runs[method] = (agent, run_episode(env, agent, Task("eqa", question.text), max_steps=12))
    return question, runs


@pytest.mark.parametrize("method", METHODS)
def test_every_method_answers_a_question_it_can_see(answerable_runs, method):
    question, runs = answerable_runs
    _, result = runs[method]
    assert exact_match(result.answer, question), (method, result.answer)
    assert result.trace.stopped_by == ("snapshot" if method == "3dmem" else "termination")


def test_3dmem_walks_to_the_snapshot_it_chose_before_it_stops(answerable_runs):
    _, runs = answerable_runs
    agent, result = runs["3dmem"]
    steps = result.trace.steps
    chosen = next(i for i, s in enumerate(steps) if s.choice is not None and s.choice.kind == "snapshot")
    target = np.array(steps[chosen].choice.target_xy)
    assert chosen < len(steps) - 1  # it walked: the stop came at a later step
    assert float(np.hypot(*(np.array(steps[chosen].agent_xy) - target))) > agent.config.target_reached_m
    assert float(np.hypot(*(np.array(steps[-1].agent_xy) - target))) <= agent.config.target_reached_m
    assert all(not s.queries and s.retrieval is None for s in steps[chosen + 1 :])  # no queries while walking
    assert steps[-1].action.answer == "tv" and steps[-1].stop_reason == "snapshot"  # the answer given at the choice


def test_3dmem_that_cannot_reach_its_snapshot_in_time_is_a_budget_out(world):
    house, questions = world
    question = next(q for q in questions if q.kind == "function_object" and q.answer == "tv")
    env = EmbeddedEnv(
        house, EmbeddedEnvConfig(rig=RigConfig(width=160, height=120), render=RenderConfig(backend="numpy"))
    )
    agent = make_agent(world, "3dmem", render=env.render_pose)
    result = run_episode(env, agent, Task("eqa", question.text), max_steps=0)
    assert result.trace.stopped_by == "budget" and result.answer == "tv"  # answered, but not where 3D-Mem counts it


def _longest_alternation(choices):
    """The longest run of frontier choices alternating between two ids (A B A B ...)."""
    best = run = 1 if choices else 0
    for i in range(2, len(choices)):
        if choices[i] == choices[i - 2] != choices[i - 1]:
            run = run + 1 if run >= 2 else 3
        else:
            run = 2 if choices[i] != choices[i - 1] else 1
        best = max(best, run)
    return best


def test_longest_alternation_hand_examples():
    assert _longest_alternation(["F0", "F2", "F0", "F2", "F0"]) == 5
    assert _longest_alternation(["F0", "F0", "F2", "F2", "F4"]) == 2
    assert _longest_alternation(["F1", "F2", "F3", "F2", "F3", "F5"]) == 4


@pytest.mark.parametrize("method", ["obsgraph", "3dmem"])
def test_no_frontier_ping_pong_where_it_used_to_happen(method):
    """A-EQA house 1000, "Where is the fridge?": 3D-Mem used to alternate between F0 and F2 for 48
    steps. With one persistence rule for every method no choice alternates for more than 3 steps."""
    from obsgraph.bench.active import ActiveSuiteConfig
    from obsgraph.bench.active import make_agent as make_scene_agent
    from obsgraph.bench.aeqa import AEQAConfig, aeqa_episodes, aeqa_questions
    from obsgraph.envs.embedded.navigation import NavGrid
    from obsgraph.perception.text import HashedWordEmbedder

    config = AEQAConfig(suite=ActiveSuiteConfig(houses=1, seed=1000, room_classifier="oracle"))
    house = generate_house(1000, config.suite.house_config)
    nav = NavGrid.from_footprints(house.obstacle_footprints(), house.bounds_xy, config.suite.env_config.navigation)
    questions = aeqa_questions(house, config)
    spec = next(s for s in aeqa_episodes(house, nav, questions, config) if s.text == "Where is the fridge?")
    with EmbeddedEnv(house, config.suite.env_config) as env:
        perception = embedded_perception(house, questions, config.suite.perception_config)
        reasoner = OfflineReasoner(HashedWordEmbedder(), perception.visual_answerer)
        agent = make_scene_agent(env, method, 50, reasoner, perception)
        agent.reset(Task("eqa", spec.text), house.bounds_xy, 50)
        from obsgraph.bench.episode import continue_episode

        result = continue_episode(env, agent, env.reset(spec.start_pose), 50)
    frontiers = [s.choice.option_id for s in result.trace.steps if s.choice is not None and s.choice.kind == "frontier"]
    assert frontiers and _longest_alternation(frontiers) <= 3, frontiers
    assert result.trace.stopped_by != "budget" and exact_answer_match(
        result.trace.answer, spec.answer, spec.extra_answers
    )


def test_3dmem_without_frontiers_still_chooses_among_its_snapshots(world):
    """A GOAT subtask in an explored house has no frontier left: 3D-Mem's loop still asks its
    VLM to choose among the snapshots (it used to stop with "no options" instead)."""
    from dataclasses import replace

    from obsgraph.exploration.frontiers import FrontierConfig

    house, questions = world
    question = next(q for q in questions if q.kind == "function_object" and q.answer == "tv")
    env = EmbeddedEnv(
        house, EmbeddedEnvConfig(rig=RigConfig(width=160, height=120), render=RenderConfig(backend="numpy"))
    )
    no_frontiers = replace(method_preset("3dmem", STEPS), frontiers=FrontierConfig(min_frontier_cells=10**9))
    agent = make_agent(world, "3dmem", render=env.render_pose, config=no_frontiers)
    result = run_episode(env, agent, Task("eqa", question.text), max_steps=12)
    assert all(not s.options for s in result.trace.steps)
    assert result.trace.stopped_by == "snapshot" and exact_match(result.answer, question)


def test_a_new_method_is_one_registry_entry(tmp_path) -> None:
    """Adding a method touches one registry line: here "frontiers", ObsGraph's memory and
    retrieval exploring by frontiers only, runs an A-EQA episode like any built-in method."""
    from obsgraph.agent.loop import AGENT_PRESETS, AgentPreset, register_agent_method
    from obsgraph.bench.active import ActiveSuiteConfig
    from obsgraph.bench.aeqa import AEQAConfig, AEQARunner
    from obsgraph.perception.text import HashedWordEmbedder
    from obsgraph.reasoning.offline import OfflineReasoner

    register_agent_method("frontiers", AgentPreset("frontiers only", room_exploration=False, view_refinement=False))
    try:
        with pytest.raises(ConfigError, match="new"):
            register_agent_method("frontiers", AgentPreset("again"))
        suite = ActiveSuiteConfig(
            houses=1, seed=0, n_rooms=4, rig_width=64, rig_height=48, renderer="numpy", max_steps=3
        )
        embed = HashedWordEmbedder()
        runner = AEQARunner(
            AEQAConfig(methods=("frontiers",), suite=suite, questions_per_house=1, progress=False),
            tmp_path,
            lambda answerer: OfflineReasoner(embed, visual_answerer=answerer),
        )
        assert runner.run() == 1
        (result,) = runner.results()["frontiers"]
        trace = json.loads((tmp_path / "frontiers" / "traces" / f"{result.question_id}.json").read_text())
        offered = {kind for step in trace["steps"] for kind in step["activated_kinds"]}
        assert offered <= {"frontier"}
    finally:
        AGENT_PRESETS.pop("frontiers", None)
    with pytest.raises(ConfigError, match="retrieval must be one of"):
        AgentPreset("unknown retrieval", retrieval="flat")


class _LatestViews:
    """A trivial retrieval method: the three most recent views and their objects, no reasoner query."""

    def retrieve(self, task, graph):  # noqa: ANN001, ANN201 - the Retriever protocol
        from obsgraph.retrieval.hierarchical import Retrieval

        views = tuple(sorted(graph.views, key=lambda v: int(str(v)[1:]))[-3:])
        objects = tuple(dict.fromkeys(o.id for v in views for o in graph.objects_of_view(v)))
        return Retrieval(views=views, objects=objects)


def test_a_new_retrieval_method_is_one_class_and_one_registry_line(tmp_path) -> None:
    """Adding a retrieval method is a Retriever (the class above) and one line in RETRIEVERS; a
    method preset naming it runs an A-EQA episode, and every retrieval of its trace is the
    latest views (no rooms, at most three views)."""
    from obsgraph.agent.loop import AGENT_PRESETS, RETRIEVERS, AgentPreset, register_agent_method
    from obsgraph.bench.active import ActiveSuiteConfig
    from obsgraph.bench.aeqa import AEQAConfig, AEQARunner
    from obsgraph.perception.text import HashedWordEmbedder
    from obsgraph.reasoning.offline import OfflineReasoner

    RETRIEVERS["latest"] = lambda config, reasoner: _LatestViews()
    try:
        register_agent_method("latest", AgentPreset("the latest views", retrieval="latest", tasks=("active",)))
        suite = ActiveSuiteConfig(
            houses=1, seed=0, n_rooms=4, rig_width=64, rig_height=48, renderer="numpy", max_steps=3
        )
        embed = HashedWordEmbedder()
        runner = AEQARunner(
            AEQAConfig(methods=("latest",), suite=suite, questions_per_house=1, progress=False),
            tmp_path,
            lambda answerer: OfflineReasoner(embed, visual_answerer=answerer),
        )
        assert runner.run() == 1
        (result,) = runner.results()["latest"]
        trace = json.loads((tmp_path / "latest" / "traces" / f"{result.question_id}.json").read_text())
        retrievals = [step["retrieval"] for step in trace["steps"] if step["retrieval"] is not None]
        assert retrievals and all(not r["rooms"] and 0 < len(r["views"]) <= 3 for r in retrievals)
    finally:
        AGENT_PRESETS.pop("latest", None)
        RETRIEVERS.pop("latest", None)
