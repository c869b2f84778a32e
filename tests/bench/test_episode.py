"""Tests of bench/episode.py (run_episode) and bench/embedded_oracle.py (oracle wiring)."""

from __future__ import annotations

import numpy as np
import pytest

from obsgraph.agent.loop import Agent, make_retriever, method_preset
from obsgraph.bench.embedded_oracle import OracleVisualAnswerer, embedded_perception
from obsgraph.bench.episode import run_episode
from obsgraph.core.actions import MoveTo
from obsgraph.core.config import config_from_dict
from obsgraph.core.errors import ConfigError, TargetUnreachable
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import HouseConfig, generate_house
from obsgraph.envs.embedded.questions import generate_questions
from obsgraph.envs.embedded.render import RenderConfig
from obsgraph.envs.embedded.visual_oracle import VisualOracle
from obsgraph.graph.builder import GraphBuilder, GraphBuilderConfig
from obsgraph.perception.text import HashedWordEmbedder
from obsgraph.reasoning.offline import OfflineReasoner
from obsgraph.reasoning.reasoner import Evidence, ObjectCandidate, Task, ViewEvidence


@pytest.fixture(scope="module")
def world():
    house = generate_house(2, HouseConfig(n_rooms=4))
    return house, generate_questions(house, seed=0)


class FlakyEnv(EmbeddedEnv):
    """Refuses every second move with a NavigationError."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.calls = 0

    def step(self, action):
        if isinstance(action, MoveTo):
            self.calls += 1
            if self.calls % 2 == 0:
                raise TargetUnreachable("refused by the test")
        return super().step(action)


def make_agent(world, max_steps):
    house, questions = world
    perception = embedded_perception(house, questions)
    reasoner = OfflineReasoner(HashedWordEmbedder(64), perception.visual_answerer)
    config = method_preset("obsgraph", max_steps)
    builder = GraphBuilder(
        config_from_dict(GraphBuilderConfig, {"objects": {"voxel_size_m": 0.05}}),
        room_classifier=perception.room_classifier,
    )
    return Agent(config, reasoner, perception.detector, builder, make_retriever(config, reasoner), perception.segmenter)


def test_run_episode_survives_navigation_errors(world):
    house, questions = world
    env = FlakyEnv(house, EmbeddedEnvConfig(rig=RigConfig(width=64, height=48), render=RenderConfig(backend="numpy")))
    question = next(q for q in questions if q.kind == "colour")
    result = run_episode(env, make_agent(world, 5), Task("eqa", question.text), max_steps=5)
    assert result.answer is not None and result.stopped_by is not None
    assert len(result.move_failures) >= 1
    assert all("refused by the test" in f.error for f in result.move_failures)
    failed_steps = {f.step for f in result.move_failures}
    noted = [s for s in result.trace.steps if any("previous move failed" in n for n in s.notes)]
    assert {s.step - 1 for s in noted} == failed_steps
    assert all(s.frame_indices == () for s in noted)  # no new frames after a refused move
    assert result.path_length_m == pytest.approx(env.path_length_m)
    assert result.steps == len(result.trace.steps) <= 5 + 2


def test_run_episode_needs_bounds_without_a_house(world):
    class NoHouse:
        pass

    with pytest.raises(ConfigError):
        run_episode(NoHouse(), make_agent(world, 1), Task("eqa", "Is there a bed?"))  # type: ignore[arg-type]


def test_oracle_visual_answerer_reads_the_evidence_images(world):
    house, questions = world
    env = EmbeddedEnv(
        house, EmbeddedEnvConfig(rig=RigConfig(width=160, height=120), render=RenderConfig(backend="numpy"))
    )
    frames = env.reset()
    question = next(q for q in questions if q.kind == "room_of")
    answerer = OracleVisualAnswerer(VisualOracle.from_house(house), questions)
    task = Task("eqa", question.text)
    assert answerer.answer(task, Evidence()).answer is None
    views = tuple(ViewEvidence(f"V{f.frame_index}", f.rgb, instance_ids=f.instance_ids) for f in frames)
    direct = VisualOracle.from_house(house).answer_arrays(question, [(f.rgb, f.instance_ids, "view") for f in frames])
    reply = answerer.answer(task, Evidence(views=views))
    assert reply.answer == direct.answer and reply.limitation == direct.limitation
    if direct.image_indices:
        assert reply.view_id == f"V{frames[direct.image_indices[0]].frame_index}"
    # a crop is shown to the oracle as a crop: the same answer as the oracle's on that crop
    frame = frames[0]
    crop = ObjectCandidate("O1", "thing", crop=frame.rgb[:40, :40], crop_instance_ids=frame.instance_ids[:40, :40])
    direct_crop = VisualOracle.from_house(house).answer_arrays(
        question, [(frame.rgb[:40, :40], frame.instance_ids[:40, :40], "crop")]
    )
    from_crop = answerer.answer(task, Evidence(objects=(crop,)))
    assert (from_crop.answer, from_crop.limitation) == (direct_crop.answer, direct_crop.limitation)
    assert from_crop.view_id is None  # a crop names no view
    with pytest.raises(ConfigError):
        answerer.answer(Task("eqa", "What is not a generated question?"), Evidence(views=views))
    assert answerer.answer(Task("goat_object", "bed"), Evidence(views=views)).answer is None


def test_embedded_perception_wires_the_house(world):
    house, questions = world
    perception = embedded_perception(house, questions)
    table = house.ground_truth()
    obj = table.objects[0]
    assert perception.detector.find_label(obj.instance_id) == obj.category
    ids = np.zeros((8, 8), np.int32)
    ids[1:5, 1:5] = obj.instance_id  # 16 px, above the segmenter's 10 px minimum
    result = perception.segmenter.segment(np.zeros((8, 8, 3), np.uint8), f"the {obj.category}", instance_ids=ids)
    assert result.instance_id == obj.instance_id and int(result.mask.sum()) == 16
