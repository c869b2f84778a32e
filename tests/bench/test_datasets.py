"""Benchmark loaders: OpenEQA questions, A-EQA with 3D-Mem start poses, GOAT-Bench episodes.

Parser tests write tiny files in the real layouts; the real-data tests (skipped without
``../shared/data``) check the README totals and spot-check converted poses.
"""

from __future__ import annotations

import collections
import gzip
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from obsgraph.bench.datasets import (
    AEQA_QUESTION_FILES,
    load_aeqa,
    load_goat_episodes,
    load_llm_match_marks,
    load_openeqa_questions,
    world_position_from_habitat,
    world_yaw_from_habitat_quaternion,
)
from obsgraph.core import ConfigError, FormatError, project

SHARED_DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data"

Q_HM3D_A = "f2e82760-5c3c-41b1-88b6-85921b9e7b32"
Q_HM3D_B = "501c3264-ca08-487d-a038-0e83968359f6"
Q_SCANNET = "0a1b2c3d-0000-4000-8000-000000000000"


# -- fixtures in the real layouts -------------------------------------------------------------


def _openeqa_records() -> list[dict[str, Any]]:
    return [
        {
            "question": "What is the white object on the wall above the TV?",
            "answer": "Air conditioning unit",
            "category": "object recognition",
            "question_id": Q_HM3D_A,
            "episode_history": "hm3d-v0/000-hm3d-BFRyYbPCCPE",
        },
        {
            "question": "Where is the mirror?",
            "answer": "Next to the staircase",
            "category": "object localization",
            "question_id": Q_HM3D_B,
            "episode_history": "hm3d-v0/001-hm3d-TPhiubUHKcP",
            "extra_answers": ["By the stairs", "On the wall", "In the hallway", "Near the door"],
        },
        {
            "question": "What colour is the sofa?",
            "answer": "Grey",
            "category": "attribute recognition",
            "question_id": Q_SCANNET,
            "episode_history": "scannet-v0/002-scannet-scene0709_00",
        },
    ]


#: 3D-Mem's first A-EQA record: rotation [w, x, y, z] = a turn of 49.595° about Habitat's +y.
AEQA_ROTATION_WXYZ = [0.9077942371368408, 0.0, 0.4194158613681793, 0.0]


def _aeqa_records() -> list[dict[str, Any]]:
    first, second, _ = _openeqa_records()
    return [
        {
            **first,
            "episode_history": "00826-BFRyYbPCCPE",
            "position": [-3.2461330890655518, 0.17934048175811768, -2.557859182357788],
            "rotation": AEQA_ROTATION_WXYZ,
            "object_id": None,
            "class": None,
        },
        {
            **second,
            "episode_history": "00827-TPhiubUHKcP",
            "position": [1.0, 2.5, 3.0],
            "rotation": [1.0, 0.0, 0.0, 0.0],
            "object_id": None,
            "class": None,
        },
    ]


def _write_json(path: Path, data: Any) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data))
    return path


@pytest.fixture
def data_root(tmp_path: Path) -> Path:
    root = tmp_path / "data"
    _write_json(root / "open-eqa" / "open-eqa-v0.json", _openeqa_records())
    _write_json(root / "open-eqa" / "open-eqa-v0-184-questions.json", [Q_HM3D_A, Q_HM3D_B])
    _write_json(root / AEQA_QUESTION_FILES["184"], _aeqa_records())
    _write_json(root / "open-eqa" / "3d-mem" / "gt_path_length.json", {Q_HM3D_A: 5.5, Q_HM3D_B: 12.25, "other": 3.0})
    return root


SCENE = "4ok3usBNeis"
GLB = f"{SCENE}.basis.glb"
#: A Habitat rotation of +90° about +y, (x, y, z, w).
TURN_LEFT_XYZW = [0.0, math.sin(math.pi / 4), 0.0, math.cos(math.pi / 4)]


def _instance(object_id: str, category: str, position: list[float], **extra: Any) -> dict[str, Any]:
    return {
        "object_category": category,
        "object_id": object_id,
        "position": position,
        "view_points": [
            {
                "agent_state": {"position": [position[0], 0.0, position[2] + 1.0], "rotation": [0.0, 0.0, 0.0, 1.0]},
                "iou": 0.5,
            },
            {
                "agent_state": {"position": [position[0] + 1.0, 0.0, position[2]], "rotation": TURN_LEFT_XYZW},
                "iou": 0.25,
            },
        ],
        "children_object_categories": [],
        **extra,
    }


def _goat_content() -> dict[str, Any]:
    image_goal = {
        "position": [1.0, 1.2, 2.0],
        "rotation": TURN_LEFT_XYZW,
        "frame_coverage": 0.3,
        "object_coverage": 0.9,
        "hfov": 90,
        "image_dimensions": [512, 512],
    }
    return {
        "episodes": [
            {
                "episode_id": 0,
                "start_position": [2.6314, -0.53553, 3.47946],
                "start_rotation": [0, 0.03233, 0, -0.99948],
                "scene_id": f"hm3d/val//00877-{SCENE}/{GLB}",
                "scene_dataset_config": "./data/scene_datasets/hm3d/hm3d_annotated_basis.scene_dataset_config.json",
                "tasks": [["chair", "object", None], ["sofa", "description", "sofa_7"], ["sofa", "image", "sofa_7", 1]],
            },
            {
                "episode_id": 1,
                "start_position": [0.0, 0.0, 0.0],
                "start_rotation": [0, 0, 0, 1],
                "scene_id": f"hm3d/val//00877-{SCENE}/{GLB}",
                "scene_dataset_config": "./data/scene_datasets/hm3d/hm3d_annotated_basis.scene_dataset_config.json",
                "tasks": [["sofa", "object", None]],
            },
        ],
        "goals": {
            f"{GLB}_chair": [
                _instance("chair_1", "chair", [1.0, 0.5, 1.0]),
                _instance("chair_2", "chair", [4.0, 0.5, -2.0]),
            ],
            f"{GLB}_sofa": [
                _instance("sofa_3", "sofa", [0.0, 0.4, 5.0]),
                _instance(
                    "sofa_7",
                    "sofa",
                    [-1.0, 1.2, 2.0],
                    lang_desc="grey sofa under the window",
                    image_goals=[{**image_goal, "hfov": 60}, image_goal],
                ),
            ],
        },
    }


def _write_goat(folder: Path, content: dict[str, Any], scene: str = SCENE, plain: bool = False) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    raw = json.dumps(content).encode()
    if plain:
        (folder / f"{scene}.json").write_bytes(raw)
    else:
        with gzip.open(folder / f"{scene}.json.gz", "wb") as stream:
            stream.write(raw)
    return folder


@pytest.fixture
def goat_dir(tmp_path: Path) -> Path:
    return _write_goat(tmp_path / "val_unseen" / "content", _goat_content())


# -- coordinate conversion ------------------------------------------------------------------


def test_positions_map_habitat_y_up_to_z_up() -> None:
    assert world_position_from_habitat([1.0, 2.0, 3.0]).tolist() == [1.0, -3.0, 2.0]
    assert world_position_from_habitat(np.zeros((4, 2, 3))).shape == (4, 2, 3)
    with pytest.raises(FormatError, match="trailing axis of 3"):
        world_position_from_habitat([1.0, 2.0])


def test_habitat_headings_by_hand() -> None:
    # Identity: the agent looks along Habitat -z = our +y (yaw 90°); a 180° turn about +y looks along -y.
    yaws = world_yaw_from_habitat_quaternion([[0, 0, 0, 1], [0, 1, 0, 0], TURN_LEFT_XYZW])
    assert np.degrees(yaws) == pytest.approx([90.0, -90.0, 180.0])
    # 3D-Mem's [w, x, y, z] = [0.90779, 0, 0.41942, 0]: θ = 2·atan2(0.41942, 0.90779) = 49.595° about +y,
    # forward (-sin θ, 0, -cos θ) = (-0.7615, 0, -0.6481) in Habitat = (-0.7615, 0.6481, 0) here: 139.595°.
    w, x, y, z = AEQA_ROTATION_WXYZ
    assert math.degrees(float(world_yaw_from_habitat_quaternion([x, y, z, w]))) == pytest.approx(139.5954, abs=1e-3)
    with pytest.raises(FormatError, match="quaternions"):
        world_yaw_from_habitat_quaternion([0.0, 0.0, 0.0, 0.0])


# -- OpenEQA ----------------------------------------------------------------------------------


def test_openeqa_questions_parse(data_root: Path) -> None:
    questions = load_openeqa_questions(data_root / "open-eqa" / "open-eqa-v0.json")
    assert [q.question_id for q in questions] == [Q_HM3D_A, Q_HM3D_B, Q_SCANNET]
    first, second, third = questions
    assert first.answer == "Air conditioning unit" and first.extra_answers == ()
    assert second.extra_answers == ("By the stairs", "On the wall", "In the hallway", "Near the door")
    assert [q.source for q in questions] == ["hm3d", "hm3d", "scannet"]
    assert third.episode_history == "scannet-v0/002-scannet-scene0709_00"


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda r: r[1].update(category="trivia"), r"\[1\]\.category"),
        (lambda r: r[2].pop("answer"), r"\[2\]\.answer: Field required"),
        (lambda r: r[0].update(colour="red"), r"\[0\]\.colour: Extra inputs"),
        (lambda r: r[0].update(extra_answers="one answer"), r"\[0\]\.extra_answers"),
        (lambda r: r[2].update(question_id=Q_HM3D_A), "appears twice"),
    ],
)
def test_malformed_openeqa_files_name_the_file_and_field(tmp_path: Path, change: Any, message: str) -> None:
    records = _openeqa_records()
    change(records)
    path = _write_json(tmp_path / "open-eqa-v0.json", records)
    with pytest.raises(FormatError, match=message) as info:
        load_openeqa_questions(path)
    assert str(path) in str(info.value)


def test_openeqa_file_that_is_not_json_or_missing(tmp_path: Path) -> None:
    broken = tmp_path / "broken.json"
    broken.write_text("[{")
    with pytest.raises(FormatError, match="broken.json: .*Invalid JSON"):
        load_openeqa_questions(broken)
    with pytest.raises(FormatError, match="file not found"):
        load_openeqa_questions(tmp_path / "absent.json")


@pytest.mark.parametrize("history", ["../../etc", "/etc", "hm3d-v0/../../x", "C:/frames", "hm3d-v0\\..\\..\\x", ""])
def test_an_episode_history_that_could_leave_the_frames_folder_is_refused(tmp_path: Path, history: str) -> None:
    """Such a name was handed on as it was, and the EM-EQA runner opened ``<root>/frames/<name>``."""
    records = _openeqa_records()
    records[1]["episode_history"] = history
    path = _write_json(tmp_path / "open-eqa-v0.json", records)
    with pytest.raises(FormatError, match=r"\[1\]\.episode_history"):
        load_openeqa_questions(path)


def test_a_damaged_gzip_question_file_is_a_format_error(tmp_path: Path) -> None:
    """A damaged deflate stream ended in zlib.error, which is not an OSError."""
    data = bytearray(gzip.compress(json.dumps(_openeqa_records()).encode(), mtime=0))
    data[12] ^= 0xFF
    path = tmp_path / "open-eqa-v0.json.gz"
    path.write_bytes(bytes(data))
    with pytest.raises(FormatError, match="open-eqa-v0.json.gz: cannot be read"):
        load_openeqa_questions(path)


def test_llm_match_marks(tmp_path: Path) -> None:
    path = _write_json(tmp_path / "open-eqa-184-gpt-4o-1234-metrics.json", {Q_HM3D_A: 1, Q_HM3D_B: 5})
    assert load_llm_match_marks(path) == {Q_HM3D_A: 1, Q_HM3D_B: 5}
    for bad in ({Q_HM3D_A: 6}, {Q_HM3D_A: "3"}, [1, 2]):
        with pytest.raises(FormatError, match="metrics.json"):
            load_llm_match_marks(_write_json(path, bad))


# -- A-EQA ------------------------------------------------------------------------------------


def test_aeqa_joins_questions_start_poses_and_path_lengths(data_root: Path) -> None:
    episodes = load_aeqa(data_root)
    assert [e.question.question_id for e in episodes] == [Q_HM3D_A, Q_HM3D_B]
    first, second = episodes
    # The question record is OpenEQA's (its episode folder), the scene is the HM3D folder.
    assert first.question.episode_history == "hm3d-v0/000-hm3d-BFRyYbPCCPE"
    assert first.scene_id == "00826-BFRyYbPCCPE" and first.scene_hash == "BFRyYbPCCPE"
    # Habitat (x, y, z) = (-3.2461, 0.1793, -2.5579) -> ours (x, -z, y).
    assert first.start_position == pytest.approx((-3.2461331, 2.5578592, 0.1793405))
    assert first.floor_z_m == pytest.approx(0.1793405)
    assert math.degrees(first.start_yaw) == pytest.approx(139.5954, abs=1e-3)
    assert first.reference_path_length_m == 5.5 and second.reference_path_length_m == 12.25
    assert second.question.extra_answers == ("By the stairs", "On the wall", "In the hallway", "Near the door")
    # Identity rotation looks along Habitat -z = our +y; the base pose's x axis is the heading.
    assert math.degrees(second.start_yaw) == pytest.approx(90.0)
    pose = second.start_pose
    assert pose.rotation[:, 0] == pytest.approx([0.0, 1.0, 0.0], abs=1e-12)
    assert pose.rotation[:, 2].tolist() == [0.0, 0.0, 1.0]
    assert pose.translation == pytest.approx([1.0, -3.0, 2.5])


def test_aeqa_explicit_paths_without_data_root(data_root: Path) -> None:
    episodes = load_aeqa(
        questions_path=data_root / AEQA_QUESTION_FILES["184"],
        path_lengths_path=data_root / "open-eqa" / "3d-mem" / "gt_path_length.json",
        openeqa_path=data_root / "open-eqa" / "open-eqa-v0.json",
    )
    assert len(episodes) == 2
    with pytest.raises(ConfigError, match="questions_path"):
        load_aeqa(path_lengths_path=data_root / "x.json", openeqa_path=data_root / "y.json")
    with pytest.raises(ConfigError, match="unknown A-EQA subset"):
        load_aeqa(data_root, subset="557")  # type: ignore[arg-type]


def _corrupt(data_root: Path, relative: str, change: Any) -> None:
    path = data_root / relative
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))


@pytest.mark.parametrize(
    ("relative", "change", "message"),
    [
        (
            AEQA_QUESTION_FILES["184"],
            lambda d: d[0].update(rotation=[1.0, 0.0, 0.0]),
            r"aeqa_questions-184.json: \[0\]\.rotation",
        ),
        (AEQA_QUESTION_FILES["184"], lambda d: d[1].update(episode_history="hm3d-v0/001"), r"\[1\]\.episode_history"),
        (AEQA_QUESTION_FILES["184"], lambda d: d[0].update(answer="A fan"), "field 'answer' differs"),
        (AEQA_QUESTION_FILES["184"], lambda d: d[0].update(episode_history="00826-TPhiubUHKcP"), "is not the scene"),
        ("open-eqa/3d-mem/gt_path_length.json", lambda d: d.pop(Q_HM3D_B), "no path length for question_id"),
        (
            "open-eqa/3d-mem/gt_path_length.json",
            lambda d: d.update({Q_HM3D_A: -1.0}),
            r"gt_path_length.json: .*greater than 0",
        ),
        ("open-eqa/open-eqa-v0-184-questions.json", lambda d: d.append(Q_SCANNET), "not the official 3"),
        ("open-eqa/open-eqa-v0.json", lambda d: d.pop(0), "question_id not in"),
    ],
)
def test_aeqa_inconsistent_files_are_format_errors(data_root: Path, relative: str, change: Any, message: str) -> None:
    _corrupt(data_root, relative, change)
    with pytest.raises(FormatError, match=message):
        load_aeqa(data_root)


# -- GOAT-Bench -------------------------------------------------------------------------------


def test_goat_episodes_resolve_goals_by_kind(goat_dir: Path) -> None:
    episodes = load_goat_episodes(goat_dir)
    assert [(e.scene_id, e.episode_id, len(e.subtasks)) for e in episodes] == [
        ("00877-4ok3usBNeis", 0, 3),
        ("00877-4ok3usBNeis", 1, 1),
    ]
    first = episodes[0]
    assert first.scene_hash == SCENE and first.scene_path == f"hm3d/val//00877-{SCENE}/{GLB}"
    obj, desc, image = first.subtasks
    assert (obj.kind, obj.category, [g.object_id for g in obj.goals]) == ("object", "chair", ["chair_1", "chair_2"])
    assert obj.object_id is None and obj.description is None and obj.image_goal is None
    assert (desc.kind, desc.object_id, desc.description) == ("description", "sofa_7", "grey sofa under the window")
    assert [g.object_id for g in desc.goals] == ["sofa_7"]
    assert (image.kind, image.object_id, image.image_goal_index) == ("image", "sofa_7", 1)
    # All instances of the category for the second episode's object subtask.
    assert [g.object_id for g in episodes[1].subtasks[0].goals] == ["sofa_3", "sofa_7"]


def test_goat_start_goal_and_view_points_are_converted(goat_dir: Path) -> None:
    first = load_goat_episodes(goat_dir)[0]
    # Habitat (2.6314, -0.53553, 3.47946) -> ours (x, -z, y); the height is the floor's (-0.53553).
    assert first.start_position == pytest.approx((2.6314, -3.47946, -0.53553))
    # [x, y, z, w] = [0, 0.03233, 0, -0.99948] = -[0, -0.03233, 0, 0.99948]: θ = 2·atan2(-0.03233, 0.99948)
    # = -3.705° about +y, so yaw = θ + 90° = 86.295°.
    assert math.degrees(first.start_yaw) == pytest.approx(86.295, abs=1e-3)
    assert first.start_pose.translation == pytest.approx([2.6314, -3.47946, -0.53553])
    chair = first.subtasks[0].goals[0]
    assert chair.position == pytest.approx((1.0, -1.0, 0.5))
    # View points at Habitat (1, 0, 2) and (2, 0, 1), identity and +90° about +y.
    assert chair.view_positions.tolist() == [[1.0, -2.0, 0.0], [2.0, -1.0, 0.0]]
    assert np.degrees(chair.view_yaws) == pytest.approx([90.0, 180.0])
    assert chair.view_ious.tolist() == [0.5, 0.25]
    assert not chair.view_positions.flags.writeable
    assert first.subtasks[0].view_positions.shape == (4, 3)


def test_goat_image_goal_camera_sees_its_object(goat_dir: Path) -> None:
    image = load_goat_episodes(goat_dir)[0].subtasks[2]
    goal = image.image_goal
    assert goal is not None and goal.hfov_deg == 90.0 and (goal.width_px, goal.height_px) == (512, 512)
    # Habitat camera at (1, 1.2, 2) turned +90° about +y looks along Habitat -x = our -x; OpenCV y points down.
    assert goal.world_T_cam.translation == pytest.approx([1.0, -2.0, 1.2])
    assert goal.world_T_cam.rotation[:, 2] == pytest.approx([-1.0, 0.0, 0.0], abs=1e-12)
    assert goal.world_T_cam.rotation[:, 1] == pytest.approx([0.0, 0.0, -1.0], abs=1e-12)
    # The goal object 2 m ahead of the camera projects to the image centre.
    object_in_cam = goal.world_T_cam.inverse().transform(np.array(image.goals[0].position))
    uv, in_front = project(object_in_cam, goal.intrinsics)
    assert bool(in_front) and uv == pytest.approx([256.0, 256.0])
    assert goal.intrinsics.fx == pytest.approx(256.0)


def test_goat_split_index_and_scene_filter(goat_dir: Path) -> None:
    assert [e.episode_id for e in load_goat_episodes(goat_dir, split_index=1)] == [1]
    assert [e.episode_id for e in load_goat_episodes(goat_dir, scenes=[SCENE], split_index=0)] == [0]
    with pytest.raises(FormatError, match="no file for scene"):
        load_goat_episodes(goat_dir, scenes=["nope"])
    with pytest.raises(ConfigError, match="split_index 2 but the scene has 2 episodes"):
        load_goat_episodes(goat_dir, split_index=2)
    with pytest.raises(ConfigError, match="non-negative"):
        load_goat_episodes(goat_dir, split_index=-1)


def test_goat_plain_json_and_several_scenes(tmp_path: Path) -> None:
    folder = _write_goat(tmp_path / "content", _goat_content(), plain=True)
    other = json.loads(json.dumps(_goat_content()).replace(SCENE, "BAbdmeyTvMZ").replace("00877", "00827"))
    _write_goat(folder, other, scene="BAbdmeyTvMZ")
    episodes = load_goat_episodes(folder, split_index=0)
    assert [e.scene_id for e in episodes] == ["00877-4ok3usBNeis", "00827-BAbdmeyTvMZ"]  # by scene hash
    _write_goat(folder, _goat_content())
    with pytest.raises(FormatError, match="has two files"):
        load_goat_episodes(folder)


def test_goat_long_descriptions_are_dropped(tmp_path: Path) -> None:
    content = _goat_content()
    content["goals"][f"{GLB}_sofa"][1]["lang_desc"] = " ".join(["word"] * 56)
    folder = _write_goat(tmp_path / "content", content)
    assert [s.kind for s in load_goat_episodes(folder)[0].subtasks] == ["object", "image"]
    assert [s.kind for s in load_goat_episodes(folder, max_description_words=None)[0].subtasks] == [
        "object",
        "description",
        "image",
    ]


def test_goat_children_categories_join_object_goals(tmp_path: Path) -> None:
    content = _goat_content()
    content["goals"][f"{GLB}_chair"][0]["children_object_categories"] = ["sofa"]
    episodes = load_goat_episodes(_write_goat(tmp_path / "content", content))
    assert [g.object_id for g in episodes[0].subtasks[0].goals] == ["chair_1", "chair_2", "sofa_3", "sofa_7"]


def _change_tasks(tasks: list[Any]) -> Any:
    def change(content: dict[str, Any]) -> None:
        content["episodes"][0]["tasks"] = tasks

    return change


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (_change_tasks([["sofa", "image", "sofa_7"]]), r"episodes\[0\]\.tasks\[0\]"),
        (_change_tasks([["sofa", "teleport", None]]), r"episodes\[0\]\.tasks\[0\]"),
        (_change_tasks([["table", "object", None]]), r"task 0: no goals\['4ok3usBNeis.basis.glb_table'\]"),
        (_change_tasks([["sofa", "description", "sofa_9"]]), "has 0 instances 'sofa_9'"),
        (_change_tasks([["sofa", "description", "sofa_3"]]), "has no lang_desc"),
        (_change_tasks([["sofa", "image", "sofa_7", 2]]), "image goal index 2 but sofa_7 has 2 image_goals"),
        (lambda c: c["episodes"][0].update(start_rotation=[0, 0, 1]), r"episodes\[0\]\.start_rotation"),
        (
            lambda c: c["goals"][f"{GLB}_chair"][0].update(view_points=[]),
            r"goals\.4ok3usBNeis.basis.glb_chair\[0\]\.view_points",
        ),
        (lambda c: c["goals"][f"{GLB}_chair"][0].update(object_category="sofa"), "holds a 'sofa' instance"),
        (
            lambda c: c["episodes"][0].update(scene_id="hm3d/val//00827-BAbdmeyTvMZ/BAbdmeyTvMZ.basis.glb"),
            "is not scene",
        ),
    ],
)
def test_malformed_goat_files_name_the_file_and_field(tmp_path: Path, change: Any, message: str) -> None:
    content = _goat_content()
    change(content)
    folder = _write_goat(tmp_path / "content", content)
    with pytest.raises(FormatError, match=message) as info:
        load_goat_episodes(folder)
    assert f"{SCENE}.json.gz" in str(info.value)


def test_goat_folder_errors(tmp_path: Path) -> None:
    with pytest.raises(FormatError, match="not a folder"):
        load_goat_episodes(tmp_path / "absent")
    with pytest.raises(FormatError, match="no <scene>.json.gz"):
        load_goat_episodes(tmp_path)
    (tmp_path / f"{SCENE}.json.gz").write_bytes(b"not gzip")
    with pytest.raises(FormatError, match="cannot be read"):
        load_goat_episodes(tmp_path)


# -- real data (skipped without ../shared/data) ---------------------------------------------------


@pytest.fixture(scope="module")
def shared_data() -> Path:
    if not (SHARED_DATA / "open-eqa").is_dir() or not (SHARED_DATA / "goat-bench").is_dir():
        pytest.skip(f"shared benchmark data not found at {SHARED_DATA}")
    return SHARED_DATA


@pytest.fixture(scope="module")
def goat_val_unseen(shared_data: Path) -> list[Any]:
    return load_goat_episodes(shared_data / "goat-bench" / "val_unseen" / "content")


def test_real_openeqa_counts(shared_data: Path) -> None:
    questions = load_openeqa_questions(shared_data / "open-eqa" / "open-eqa-v0.json")
    assert len(questions) == 1636
    assert collections.Counter(q.source for q in questions) == {"scannet": 1079, "hm3d": 557}
    assert len({q.episode_history for q in questions}) == 152
    with_extra = [q for q in questions if q.extra_answers]
    assert len(with_extra) == 263 and {q.category for q in with_extra} == {"object localization"}
    assert {len(q.extra_answers) for q in with_extra} == {4}
    assert collections.Counter(q.category for q in questions)["spatial understanding"] == 220
    assert len(load_openeqa_questions(shared_data / "open-eqa" / "open-eqa-demo-data.json")) == 3


def test_real_aeqa_184(shared_data: Path) -> None:
    episodes = load_aeqa(shared_data)
    assert len(episodes) == 184 and len({e.scene_id for e in episodes}) == 57
    assert collections.Counter(e.question.category for e in episodes) == {
        "object localization": 35,
        "attribute recognition": 33,
        "world knowledge": 28,
        "object state recognition": 27,
        "object recognition": 25,
        "spatial understanding": 19,
        "functional reasoning": 17,
    }
    assert sum(bool(e.question.extra_answers) for e in episodes) == 35
    assert {e.question.source for e in episodes} == {"hm3d"}
    # One start pose per scene.
    poses = collections.defaultdict(set)
    for e in episodes:
        poses[e.scene_id].add((e.start_position, e.start_yaw))
    assert {len(p) for p in poses.values()} == {1}
    first = episodes[0]
    assert first.question.question_id == Q_HM3D_A and first.scene_id == "00826-BFRyYbPCCPE"
    assert first.start_position == pytest.approx((-3.2461331, 2.5578592, 0.1793405))
    assert math.degrees(first.start_yaw) == pytest.approx(139.5954, abs=1e-3)
    lengths = np.array([e.reference_path_length_m for e in episodes])
    assert 5.0 < lengths.min() and lengths.max() < 28.4 and lengths.mean() == pytest.approx(12.64, abs=0.01)
    blind = load_llm_match_marks(shared_data / "open-eqa" / "3d-mem" / "open-eqa-184-gpt-4o-1234-metrics.json")
    assert set(blind) == {e.question.question_id for e in episodes}


@pytest.mark.parametrize(("subset", "count"), [("41", 41), ("177", 177), ("46", 46)])
def test_real_aeqa_other_subsets(shared_data: Path, subset: str, count: int) -> None:
    assert len(load_aeqa(shared_data, subset)) == count  # type: ignore[arg-type]


def test_real_aeqa_starts_lie_on_a_floor(shared_data: Path, goat_val_unseen: list[Any]) -> None:
    """Observed: z is a floor height, not a camera height. In the 23 scenes both benchmarks share, each
    A-EQA start is within 0.29 m (median 0.05 m) of a GOAT navigation-mesh height (start or view point) of
    that scene; a camera would be 1.2-1.5 m above it."""
    floors: dict[str, np.ndarray] = collections.defaultdict(lambda: np.zeros(0))
    for episode in goat_val_unseen:
        heights = [episode.start_position[2]] + [z for s in episode.subtasks for z in s.view_positions[:, 2]]
        floors[episode.scene_hash] = np.concatenate([floors[episode.scene_hash], heights])
    shared = [e for e in load_aeqa(shared_data) if e.scene_hash in floors]
    assert len({e.scene_hash for e in shared}) == 23
    gaps = [np.abs(floors[e.scene_hash] - e.floor_z_m).min() for e in shared]
    assert max(gaps) < 0.3 and np.median(gaps) < 0.06


def test_real_goat_val_unseen_counts(goat_val_unseen: list[Any]) -> None:
    assert len(goat_val_unseen) == 360 and len({e.scene_id for e in goat_val_unseen}) == 36
    kinds = collections.Counter(s.kind for e in goat_val_unseen for s in e.subtasks)
    assert kinds == {"object": 991, "description": 856, "image": 822}
    assert {len(e.subtasks) for e in goat_val_unseen} <= set(range(5, 11))


def test_real_goat_3dmem_subset_matches_listing(shared_data: Path) -> None:
    subset = load_goat_episodes(shared_data / "goat-bench" / "val_unseen" / "content", split_index=0)
    listing = json.loads((shared_data / "goat-bench" / "val_unseen_3dmem_subset_ep1.json").read_text())
    assert len(subset) == 36 and sum(len(e.subtasks) for e in subset) == 278
    assert collections.Counter(s.kind for e in subset for s in e.subtasks) == {
        "object": 99,
        "description": 91,
        "image": 88,
    }
    expected = sorted((x["scene"], x["episode_id"], x["subtask_types"]) for x in listing["episodes"])
    assert sorted((e.scene_hash, e.episode_id, [s.kind for s in e.subtasks]) for e in subset) == expected


def test_real_goat_spot_check_and_conversions(goat_val_unseen: list[Any]) -> None:
    first = goat_val_unseen[0]
    assert (first.scene_id, first.episode_id) == ("00877-4ok3usBNeis", 0)
    assert first.start_position == pytest.approx((2.6314, -3.47946, -0.53553))
    assert math.degrees(first.start_yaw) == pytest.approx(86.295, abs=1e-3)
    # Starts stand on the floor: the start height is a view-point (navigation-mesh) height of its episode.
    gaps = [
        np.abs(np.concatenate([s.view_positions[:, 2] for s in e.subtasks]) - e.start_position[2]).min()
        for e in goat_val_unseen
    ]
    assert np.median(gaps) < 0.05
    # Every view point faces its object and every goal camera sees its object inside the image.
    goals = {id(g): g for e in goat_val_unseen for s in e.subtasks for g in s.goals}.values()
    worst_deg = 0.0
    for goal in goals:
        to_object = np.asarray(goal.position)[:2] - goal.view_positions[:, :2]
        diff = np.arctan2(to_object[:, 1], to_object[:, 0]) - goal.view_yaws
        worst_deg = max(worst_deg, float(np.degrees(np.abs(np.angle(np.exp(1j * diff)))).max()))
    assert worst_deg < 1.0
    images = [s for e in goat_val_unseen for s in e.subtasks if s.kind == "image"]
    for subtask in images:
        goal = subtask.image_goal
        uv, in_front = project(
            goal.world_T_cam.inverse().transform(np.array(subtask.goals[0].position)), goal.intrinsics
        )
        assert bool(in_front) and 0 <= uv[0] < goal.width_px and 0 <= uv[1] < goal.height_px
