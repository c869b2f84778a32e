"""The paper's suites as commands, end to end through :class:`~obsgraph.envs.habitat.HabitatEnv`.

habitat-sim cannot be installed here, so the stand-in ``habitat_sim`` (tests/envs/fake_habitat_sim,
fixture ``fake_habitat_sim``) serves an embedded house in HM3D's file layout; the benchmark files
are tiny ones written in the formats of OpenEQA, 3D-Mem and GOAT-Bench, with starts and view
points on that house's floor.
"""

from __future__ import annotations

import gzip
import json
import math
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from obsgraph.bench.active import HabitatScenesConfig, goal_view_points
from obsgraph.bench.aeqa import AEQAConfig, AEQAResult, habitat_aeqa_episodes
from obsgraph.bench.goat import GOATSubtaskResult
from obsgraph.cli.main import main
from obsgraph.core.config import config_from_dict
from obsgraph.core.errors import ConfigError
from obsgraph.envs.embedded.env import EmbeddedEnvConfig
from obsgraph.envs.embedded.house import House, HouseConfig, generate_house
from obsgraph.envs.embedded.navigation import NavGrid
from obsgraph.envs.habitat import habitat_from_world

SCENE_ID = "00800-TEEsavR23oF"
SCENE_HASH = "TEEsavR23oF"
SEED, N_ROOMS = 3, 3
#: A small rig and budget keep an episode to a few seconds.
RUN = [
    "--width",
    "64",
    "--height",
    "48",
    "--max-steps",
    "3",
    "--text-embedder",
    "words",
    "--no-progress",
    "--method",
    "obsgraph,3dmem",
]


@pytest.fixture(scope="module")
def house() -> House:
    return generate_house(SEED, HouseConfig(n_rooms=N_ROOMS))


@pytest.fixture(scope="module")
def nav(house: House) -> NavGrid:
    return NavGrid.from_footprints(house.obstacle_footprints(), house.bounds_xy, EmbeddedEnvConfig().navigation)


@pytest.fixture
def scenes(fake_habitat_sim: ModuleType, tmp_path: Path) -> Path:
    import habitat_sim.standin

    return habitat_sim.standin.write_embedded_scene(tmp_path / "hm3d", SCENE_ID, SEED, n_rooms=N_ROOMS)


def _habitat_xyz(xy: np.ndarray) -> list[float]:
    return [float(v) for v in habitat_from_world([float(xy[0]), float(xy[1]), 0.0])]


def _habitat_yaw_xyzw(yaw: float) -> list[float]:
    """Habitat's ``[x, y, z, w]`` rotation of an agent with our heading ``yaw`` (a turn of
    ``yaw − π/2`` about Habitat's +y)."""
    return [float(v) for v in Rotation.from_euler("y", yaw - math.pi / 2).as_quat()]


def _starts(nav: NavGrid, n: int) -> list[np.ndarray]:
    cells = nav.cell_to_world(np.argwhere(nav.largest_component_mask))
    return [cells[i] for i in np.linspace(0, len(cells) - 1, n).astype(int)]


def _write_aeqa_data(root: Path, nav: NavGrid) -> list[dict]:
    """OpenEQA's question file and 3D-Mem's A-EQA files for two questions about the scene."""
    questions = [
        ("q-sofa", "What color is the sofa?", "red", "attribute recognition"),
        ("q-sink", "Where is the sink?", "kitchen", "object localization"),
    ]
    records, lengths, openeqa = [], {}, []
    for (qid, text, answer, category), start in zip(questions, _starts(nav, len(questions))):
        x, y, z, w = _habitat_yaw_xyzw(0.4)
        records.append(
            {
                "question": text,
                "answer": answer,
                "category": category,
                "question_id": qid,
                "episode_history": SCENE_ID,
                "position": _habitat_xyz(start),
                "rotation": [w, x, y, z],
            }
        )
        openeqa.append(
            {
                "question": text,
                "answer": answer,
                "category": category,
                "question_id": qid,
                "episode_history": f"hm3d-v0/800-hm3d-{SCENE_HASH}",
            }
        )
        lengths[qid] = 4.5
    folder = root / "open-eqa" / "3d-mem"
    folder.mkdir(parents=True)
    (folder / "aeqa_questions-184.json").write_text(json.dumps(records))
    (folder / "gt_path_length.json").write_text(json.dumps(lengths))
    (root / "open-eqa" / "open-eqa-v0.json").write_text(json.dumps(openeqa))
    return records


def _goal_record(house: House, nav: NavGrid, category: str) -> tuple[dict, int]:
    target = next(o for o in house.ground_truth().objects if o.category == category)
    box = np.array([[*target.bbox_min[:2], *target.bbox_max[:2]]])
    points = goal_view_points(nav, box, 1.0)[:5]
    centre = (np.asarray(target.bbox_min) + np.asarray(target.bbox_max)) / 2.0
    views = [
        {
            "agent_state": {
                "position": _habitat_xyz(p),
                "rotation": _habitat_yaw_xyzw(math.atan2(centre[1] - p[1], centre[0] - p[0])),
            },
            "iou": 0.5,
        }
        for p in points
    ]
    camera = habitat_from_world([*points[0], 1.2])
    record = {
        "object_category": category,
        "object_id": f"{category}_{target.instance_id}",
        "position": [float(v) for v in habitat_from_world(centre)],
        "view_points": views,
        "lang_desc": f"the {target.colour} {category}",
        "image_goals": [
            {
                "position": [float(v) for v in camera],
                "rotation": views[0]["agent_state"]["rotation"],
                "hfov": 90.0,
                "image_dimensions": [64, 48],
                "frame_coverage": 0.2,
                "object_coverage": 0.9,
            }
        ],
    }
    return record, target.instance_id


def _write_goat_data(root: Path, house: House, nav: NavGrid) -> dict[str, int]:
    """A GOAT-Bench scene file with one episode: an object, a description and an image subtask."""
    categories = sorted(
        {
            o.category
            for o in house.ground_truth().objects
            if max(o.bbox_max[0] - o.bbox_min[0], o.bbox_max[1] - o.bbox_min[1]) >= 0.4
        }
    )[:3]
    goals, instances = {}, {}
    for category in categories:
        goals[f"{SCENE_HASH}.basis.glb_{category}"] = [(made := _goal_record(house, nav, category))[0]]
        instances[category] = made[1]
    a, b, c = categories
    episode = {
        "episode_id": 0,
        "start_position": _habitat_xyz(_starts(nav, 1)[0]),
        "start_rotation": _habitat_yaw_xyzw(0.0),
        "scene_id": f"hm3d/val/{SCENE_ID}/{SCENE_HASH}.basis.glb",
        "scene_dataset_config": "./data/scene_datasets/hm3d/hm3d_annotated_basis.scene_dataset_config.json",
        "tasks": [
            [a, "object", None],
            [b, "description", f"{b}_{instances[b]}"],
            [c, "image", f"{c}_{instances[c]}", 0],
        ],
    }
    content = root / "goat-bench" / "val_unseen" / "content"
    content.mkdir(parents=True)
    with gzip.open(content / f"{SCENE_HASH}.json.gz", "wt") as handle:
        json.dump({"episodes": [episode], "goals": goals}, handle)
    return instances


def test_aeqa184_runs_end_to_end_in_habitat_and_resumes(
    scenes: Path, nav: NavGrid, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = tmp_path / "data"
    records = _write_aeqa_data(data, nav)
    out = tmp_path / "run"
    command = [
        "bench",
        "a-eqa",
        "--suite",
        "aeqa184",
        "--env",
        "habitat",
        "--scenes",
        str(scenes),
        "--data",
        str(data),
        "--out",
        str(out),
        *RUN,
    ]
    assert main(command) == 0
    printed = capsys.readouterr().out
    assert "aeqa184: 1 HM3D scene(s)" in printed and "4 episodes run now" in printed
    for method in ("obsgraph", "3dmem"):
        for record in records:
            result = config_from_dict(
                AEQAResult,
                {
                    k: v
                    for k, v in json.loads((out / method / f"{record['question_id']}.json").read_text()).items()
                    if k != "sha256"
                },
            )
            assert (result.scene, result.question, result.reference) == (SCENE_ID, record["question"], record["answer"])
            assert result.reference_path_length_m == 4.5 and result.kind == "openeqa"
            assert 1 <= result.steps <= 4 and result.agent_error is None and result.move_failures == 0
            np.testing.assert_allclose(result.start_xy, [record["position"][0], -record["position"][2]], atol=0.15)
            trace = json.loads((out / method / "traces" / f"{record['question_id']}.json").read_text())
            assert len(trace["steps"]) == result.steps
    assert (out / "summary.md").is_file()
    assert main(command) == 0
    assert "0 episodes run now" in capsys.readouterr().out


def test_goat_val_unseen_runs_end_to_end_in_habitat(
    scenes: Path, house: House, nav: NavGrid, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = tmp_path / "data"
    instances = _write_goat_data(data, house, nav)
    out = tmp_path / "run"
    command = [
        "bench",
        "goat",
        "--suite",
        "goat-val-unseen",
        "--env",
        "habitat",
        "--scenes",
        str(scenes),
        "--data",
        str(data),
        "--out",
        str(out),
        *RUN,
    ]
    assert main(command) == 0
    printed = capsys.readouterr().out
    assert "6 subtasks run now" in printed and "success within 0.25 m (GOAT-Bench's threshold)" in printed
    kinds = []
    for index, category in enumerate(instances):
        document = json.loads((out / "obsgraph" / f"{SCENE_ID}-e0-s{index}.json").read_text())
        result = config_from_dict(GOATSubtaskResult, {k: v for k, v in document.items() if k != "sha256"})
        assert result.goal_instance_ids == (instances[category],) and result.scene == SCENE_ID
        assert math.isfinite(result.final_distance_m) and result.shortest_path_length_m > 0
        kinds.append(result.kind)
    assert kinds == ["object", "description", "image"]
    assert main(command) == 0
    assert "0 subtasks run now" in capsys.readouterr().out


def test_habitat_runs_say_what_is_missing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    out = ["--out", str(tmp_path / "run")]
    assert main(["bench", "a-eqa", "--suite", "aeqa184", *out]) == 2
    assert "--scenes" in capsys.readouterr().err
    assert main(["bench", "goat", "--suite", "goat-val-unseen", "--env", "embedded", *out]) == 2
    assert "--env habitat" in capsys.readouterr().err
    assert main(["bench", "a-eqa", "--env", "habitat", *out]) == 2
    assert "embedded simulator" in capsys.readouterr().err
    folder = tmp_path / "hm3d"
    folder.mkdir()
    monkeypatch.setattr("importlib.util.find_spec", lambda name, *a: None if name == "habitat_sim" else object())
    status = main(
        [
            "bench",
            "a-eqa",
            "--suite",
            "aeqa184",
            "--env",
            "habitat",
            "--scenes",
            str(folder),
            "--data",
            str(folder),
            *out,
        ]
    )
    assert status == 1 and "conda install habitat-sim" in capsys.readouterr().err


def test_habitat_episodes_follow_the_question_file(tmp_path: Path, nav: NavGrid) -> None:
    data = tmp_path / "data"
    records = _write_aeqa_data(data, nav)
    config = AEQAConfig(habitat=HabitatScenesConfig(str(tmp_path), str(data)))
    specs = habitat_aeqa_episodes(config)
    assert [s.question_id for s in specs] == [r["question_id"] for r in records]
    assert all(s.scene == SCENE_ID for s in specs)
    limited = AEQAConfig(habitat=HabitatScenesConfig(str(tmp_path), str(data), max_episodes=1))
    assert len(habitat_aeqa_episodes(limited)) == 1
    with pytest.raises(ConfigError, match="no scene"):
        habitat_aeqa_episodes(AEQAConfig(habitat=HabitatScenesConfig(str(tmp_path), str(data), ("00001-x",))))
