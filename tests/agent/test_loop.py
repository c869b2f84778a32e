"""Tests of the agent loop (agent/loop.py) and its trace (agent/trace.py): full CPU episodes."""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest

from obsgraph.agent.loop import Agent, AgentConfig, builder_config_for, make_retriever, method_preset
from obsgraph.agent.trace import EpisodeTrace
from obsgraph.bench.embedded_oracle import embedded_perception
from obsgraph.core.actions import MoveTo, Stop
from obsgraph.core.config import config_from_dict
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import HouseConfig, generate_house
from obsgraph.envs.embedded.questions import generate_questions
from obsgraph.envs.embedded.render import RenderConfig
from obsgraph.graph.builder import GraphBuilder, GraphBuilderConfig
from obsgraph.perception.embedders import ColorHistogramEmbedder
from obsgraph.reasoning.llm import Accounting, CallRecord
from obsgraph.reasoning.offline import OfflineReasoner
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


def make_agent(world, method, ledger=None, render=None, wrap=None):
    house, questions = world
    perception = embedded_perception(house, questions)
    reasoner = OfflineReasoner(bag_of_words, perception.visual_answerer)
    if ledger is not None:
        reasoner = LedgerReasoner(reasoner, ledger)
    if wrap is not None:
        reasoner = wrap(reasoner)
    config = method_preset(method, max_steps=STEPS)
    builder_config = config_from_dict(GraphBuilderConfig, {"view_selector": builder_config_for(method).view_selector,
                                                           "objects": {"voxel_size_m": 0.05}})
    builder = GraphBuilder(builder_config, room_classifier=perception.room_classifier,
                           embed_crops=ColorHistogramEmbedder().embed_crops)
    retriever = HierarchicalRetriever(reasoner, config.retrieval) if method != "3dmem" else ThreeDMemRetriever(
        reasoner, config.threedmem_retrieval)
    return Agent(config, reasoner, perception.detector, builder, retriever, perception.segmenter,
                 render_view=render, accounting=ledger)


def run(world, method, question_kind="colour", ledger=None):
    house, questions = world
    env = EmbeddedEnv(house, EmbeddedEnvConfig(rig=RigConfig(width=96, height=72),
                                               render=RenderConfig(backend="numpy")))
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
    assert isinstance(actions[-1], Stop) and actions[-1].answer
    assert all(isinstance(a, MoveTo) for a in actions[:-1])
    assert len(actions) <= STEPS + 1
    assert agent.is_done
    assert all(0.0 <= w <= 1.0 + 1e-6 for w in walked)  # the env walks at most 1 m per step


def test_trace_is_complete_and_consistent(obsgraph_run):
    agent, actions, walked, _ = obsgraph_run
    trace = agent.trace()
    assert [s.step for s in trace.steps] == list(range(len(actions)))
    assert trace.answer == actions[-1].answer and trace.stopped_by in ("termination", "budget", "no_options")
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
    env = EmbeddedEnv(house, EmbeddedEnvConfig(rig=RigConfig(width=64, height=48), render=RenderConfig(backend="numpy")))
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
    with pytest.raises(ConfigError):
        Agent(AgentConfig(method="3dmem"), reasoner, perception.detector, GraphBuilder(),
              make_retriever(AgentConfig(), reasoner))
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

    def choose_snapshot(self, task, snapshots, frontiers, current_view=None, objects=()):
        return SnapshotChoice(snapshots[0].view_id, "snapshot", object_id=self._goal(), reason="found it")


@pytest.mark.parametrize("method", ["obsgraph", "3dmem"])
def test_a_found_search_goal_is_walked_to_before_stopping(world, method):
    house, questions = world
    env = EmbeddedEnv(house, EmbeddedEnvConfig(rig=RigConfig(width=96, height=72), render=RenderConfig(backend="numpy")))
    wrapped = []
    agent = make_agent(world, method, wrap=lambda inner: wrapped.append(GoalReasoner(inner)) or wrapped[0])
    reasoner = wrapped[0]
    reasoner.agent = agent
    agent.reset(Task("goat_object", "anything"), house.bounds_xy, max_steps=30)
    observations = env.reset()
    decision = agent.step(observations, env.agent_pose)
    goal = agent.graph.get_object(reasoner.goal)
    start_gap = float(np.hypot(*np.maximum(np.maximum(goal.bbox_min[:2] - env.agent_pose.translation[:2],
                                                      env.agent_pose.translation[:2] - goal.bbox_max[:2]), 0.0)))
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
