"""The EM-EQA runner: every method on one tiny house, audit fields, resuming, the oracle adapter."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from sklearn.feature_extraction.text import HashingVectorizer

from obsgraph.bench.em_eqa import (
    EmbeddedSuiteConfig,
    EMEQAConfig,
    EMEQARunner,
    answer_with_method,
    frame_evidence,
)
from obsgraph.bench.embedded_oracle import OracleVisualAnswerer
from obsgraph.bench.graph_build import BuildConfig, build_scene_graph
from obsgraph.bench.methods import em_eqa_methods, parse_methods
from obsgraph.core.errors import ConfigError
from obsgraph.envs.embedded.house import generate_house
from obsgraph.envs.embedded.questions import generate_questions
from obsgraph.envs.embedded.visual_oracle import VisualOracle
from obsgraph.envs.recorded import open_episode
from obsgraph.reasoning.offline import OfflineReasoner
from obsgraph.reasoning.reasoner import Evidence, Task, ViewEvidence

ALL_METHODS = tuple(em_eqa_methods())
METHODS = em_eqa_methods()
SUITE = EmbeddedSuiteConfig(
    houses=1,
    seed=5,
    questions_per_house=3,
    rig_width=64,
    rig_height=48,
    renderer="numpy",
    look_around_views=2,
    n_rooms=2,
    object_density=0.3,
)
_HASHER = HashingVectorizer(n_features=512, analyzer="char_wb", ngram_range=(3, 3), norm="l2")


def hashed_texts(texts):
    """A deterministic stand-in for MiniLM: character-trigram hashing."""
    return _HASHER.transform(list(texts)).toarray()


class Counting:
    """Factories that count their calls."""

    def __init__(self) -> None:
        self.graphs: list[str] = []
        self.reasoners = 0

    def build_graph(self, episode, memory):
        self.graphs.append(memory)
        builder, _ = build_scene_graph(episode, BuildConfig(view_layer=memory), progress=False)
        return builder.graph

    def make_reasoner(self, answerer):
        self.reasoners += 1
        return OfflineReasoner(hashed_texts, visual_answerer=answerer)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, EMEQAConfig, Counting, int]:
    out = tmp_path_factory.mktemp("emeqa")
    config = EMEQAConfig(methods=parse_methods("all"), embedded=SUITE, progress=False)
    counting = Counting()
    answered = EMEQARunner(config, out, counting.make_reasoner, counting.build_graph).run()
    return out, config, counting, answered


def test_every_method_writes_one_audited_file_per_question(run) -> None:
    out, config, counting, answered = run
    questions = generate_questions(generate_house(5, SUITE.house_config), n=3, seed=0)
    assert answered == 3 * len(ALL_METHODS)
    assert sorted(counting.graphs) == ["3dmem", "obsgraph"]  # one graph per memory kind
    assert counting.reasoners == 1  # one reasoner per house, shared by every method
    for method in ALL_METHODS:
        for question in questions:
            data = json.loads((out / method / f"{question.question_id}.json").read_text())
            assert data["question"] == question.text and data["reference"] == question.answer
            assert data["images_given"] == len(data["views"]) + len(data["objects"])
            assert data["queries"][-1]["query"] in ("answer", "choose_snapshot")
            assert data["score"] in (0.0, 100.0) and data["correct"] == (data["score"] == 100.0)
    blind = json.loads((out / "blind" / f"{questions[0].question_id}.json").read_text())
    assert blind["images_given"] == 0 and blind["answer"] == "unknown" and len(blind["queries"]) == 1
    episode = open_episode(out / "houses" / "5" / "tour")
    frames = json.loads((out / "multiframe" / f"{questions[0].question_id}.json").read_text())
    assert frames["images_given"] == min(15, len(episode)) and frames["objects"] == []
    ours = json.loads((out / "obsgraph" / f"{questions[0].question_id}.json").read_text())
    assert ours["rooms"] and all(v.startswith("V") for v in ours["views"])
    assert [q["query"] for q in ours["queries"]][:2] == ["select_rooms", "select_classes"]
    no_rooms = json.loads((out / "R1" / f"{questions[0].question_id}.json").read_text())
    assert no_rooms["rooms"] == [] and "select_rooms" not in [q["query"] for q in no_rooms["queries"]]
    no_crops = [json.loads(p.read_text()) for p in (out / "R3").glob("*.json")]
    assert all(r["objects"] == [] for r in no_crops)
    resolved = json.loads((out / "config.json").read_text())
    assert resolved["methods"] == list(ALL_METHODS) and resolved["judge_resolved"] == "exact"
    assert resolved["method_configs"]["R1"]["retrieval"]["use_rooms"] is False


def test_a_rerun_skips_finished_questions_and_builds_nothing(run) -> None:
    out, config, _, _ = run
    counting = Counting()
    assert EMEQARunner(config, out, counting.make_reasoner, counting.build_graph).run() == 0
    assert counting.graphs == [] and counting.reasoners == 0


def test_a_missing_result_is_redone_from_the_cached_graph(run) -> None:
    out, config, _, _ = run
    (out / "R2" / "5-001.json").unlink()
    counting = Counting()
    assert EMEQARunner(config, out, counting.make_reasoner, counting.build_graph).run() == 1
    assert counting.graphs == [] and counting.reasoners == 1
    assert (out / "R2" / "5-001.json").is_file()


def test_a_run_folder_of_other_settings_is_refused(run) -> None:
    out, config, counting, _ = run
    other = EMEQAConfig(methods=config.methods, embedded=EmbeddedSuiteConfig(houses=2, seed=5), progress=False)
    with pytest.raises(ConfigError, match="other settings") as refused:
        EMEQARunner(other, out, counting.make_reasoner, counting.build_graph).run()
    assert "embedded.houses: 1 in the folder, 2 now" in str(refused.value)


def test_frame_evidence_takes_uniform_frames_with_instance_ids(run) -> None:
    out = run[0]
    episode = open_episode(out / "houses" / "5" / "tour")
    evidence = frame_evidence(episode, 3)
    last = episode.frame(len(episode) - 1).frame_index
    assert [v.view_id for v in evidence.views][::2] == [f"V{episode.frame(0).frame_index}", f"V{last}"]
    assert all(v.instance_ids is not None and v.object_labels == () for v in evidence.views)


def test_the_oracle_adapter_reads_only_the_pixels_it_is_given() -> None:
    house = generate_house(0)
    question = next(q for q in generate_questions(house, seed=0) if q.kind == "colour")
    answerer = OracleVisualAnswerer(VisualOracle.from_house(house), [question])
    task = Task("eqa", question.text)
    ids = np.full((40, 40), question.target_instance_id, np.int32)  # 1600 px of the target
    view = ViewEvidence("V3", np.zeros((40, 40, 3), np.uint8), instance_ids=ids)
    seen = answerer.answer(task, Evidence(views=(view,)))
    assert seen.answer == question.answer and seen.view_id == "V3"
    assert answerer.answer(task, Evidence()).answer is None
    with pytest.raises(ConfigError, match="was not given the question"):
        answerer.answer(Task("eqa", "What is the meaning of life?"), Evidence(views=(view,)))


def test_a_graph_method_without_its_graph_is_a_config_error() -> None:
    reasoner = OfflineReasoner(hashed_texts)
    with pytest.raises(ConfigError, match="needs the obsgraph scene graph"):
        answer_with_method(METHODS["obsgraph"], Task("eqa", "Is there a sofa?"), reasoner, {}, None)
    with pytest.raises(ConfigError, match="recorded episode"):
        answer_with_method(METHODS["multiframe"], Task("eqa", "Is there a sofa?"), reasoner, {}, None)


def test_openeqa_without_a_root_and_exact_judge_are_refused() -> None:
    with pytest.raises(ConfigError, match="openeqa-root"):
        EMEQAConfig(suite="openeqa", methods=parse_methods("blind"))
    with pytest.raises(ConfigError, match="exact judge"):
        EMEQAConfig(suite="openeqa", methods=parse_methods("blind"), openeqa_root="/x", judge="exact")


def test_parse_methods_rejects_unknown_names_and_keeps_order() -> None:
    assert [m.name for m in parse_methods("R3,obsgraph,r3")] == ["R3", "obsgraph"]
    with pytest.raises(ConfigError, match="unknown method 'nope'"):
        parse_methods("obsgraph,nope")
    with pytest.raises(ConfigError, match="no method"):
        parse_methods(" , ")


def test_a_damaged_cached_graph_is_rebuilt_not_fatal(tmp_path) -> None:
    """A truncated arrays.npz in a run's cache was never rebuilt: every resume failed on it."""
    from obsgraph.bench.em_eqa import cached_graph
    from obsgraph.core.vocabulary import DEFAULT_ROOM_TYPES
    from obsgraph.graph.io import ARRAYS_FILE
    from obsgraph.graph.scene_graph import SceneGraph

    builds = []

    def build() -> SceneGraph:
        builds.append(1)
        return SceneGraph(room_types=DEFAULT_ROOM_TYPES)

    folder = tmp_path / "graph-obsgraph"
    first = cached_graph(folder, build)
    assert cached_graph(folder, build) == first and len(builds) == 1  # the cache is used
    arrays = folder / ARRAYS_FILE
    arrays.write_bytes(arrays.read_bytes()[:10])
    with pytest.warns(UserWarning, match="damaged"):
        assert cached_graph(folder, build) == first
    assert len(builds) == 2 and cached_graph(folder, build) == first and len(builds) == 2


def test_an_openeqa_episode_history_linked_out_of_frames_is_refused_unread(tmp_path: Path) -> None:
    """An episode-history folder that is a symbolic link out of ``<root>/frames`` was opened as
    it was, and its frames read."""
    from helpers.opened_files import recording_opens
    from PIL import Image

    from obsgraph.core import camera_pose_from_yaw_pitch
    from obsgraph.core.errors import FormatError

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    for i in range(2):  # a valid ScanNet-style episode history outside the data folder
        Image.fromarray(np.full((6, 8, 3), 40 * i, np.uint8)).save(elsewhere / f"{i:06d}-rgb.png")
        Image.fromarray(np.full((6, 8), 1500, np.uint16)).save(elsewhere / f"{i:06d}-depth.png")
        np.savetxt(elsewhere / f"{i:06d}.txt", camera_pose_from_yaw_pitch((1.0 + i, 2.0, 1.4), 0.3, -0.2).matrix)
    np.savetxt(elsewhere / "intrinsic_depth.txt", [[5.0, 0, 3.5, 0], [0, 5.0, 2.5, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    root = tmp_path / "data"
    (root / "frames" / "scannet-v0").mkdir(parents=True)
    (root / "frames" / "scannet-v0" / "002-scannet-scene0709_00").symlink_to(elsewhere)
    (root / "open-eqa-v0.json").write_text(
        json.dumps(
            [
                {
                    "question": "What colour is the sofa?",
                    "answer": "Grey",
                    "category": "attribute recognition",
                    "question_id": "f2e82760-5c3c-41b1-88b6-85921b9e7b32",
                    "episode_history": "scannet-v0/002-scannet-scene0709_00",
                }
            ]
        )
    )
    config = EMEQAConfig(suite="openeqa", methods=parse_methods("blind"), openeqa_root=str(root), progress=False)
    runner = EMEQARunner(config, tmp_path / "run", Counting().make_reasoner, Counting().build_graph)
    with recording_opens() as opened, pytest.raises(FormatError, match="episode_history entry .* leaves the folder"):
        runner.run()
    assert not [p for p in opened if Path(p).resolve().is_relative_to(elsewhere)]  # nothing there opened or listed
