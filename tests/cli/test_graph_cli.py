"""``obsgraph build`` and ``obsgraph show`` on a small embedded tour, and their refusals.

The tour: a 4-room house (one living room, kitchen, bathroom and bedroom) walked by a 64x48 rig
with the numpy renderer and two look-around views per room, recorded once for the module.
"""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from obsgraph.bench.embedded_oracle import house_free_space
from obsgraph.bench.graph_build import (
    BUILD_FILE,
    HOUSE_FILE,
    NO_INSTANCE_IDS_MESSAGE,
    PLAIN_EXPORT_FILE,
    default_voxel_size_m,
    detector_vocabulary,
)
from obsgraph.cli.main import main
from obsgraph.cli.options import BUILD_FLAGS, flag_message
from obsgraph.core import ConfigError, Intrinsics, Observation, Pose
from obsgraph.envs.embedded.catalog import CATEGORIES
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import House, HouseConfig, generate_house
from obsgraph.envs.embedded.render import RenderConfig
from obsgraph.envs.embedded.tour import TourConfig, record_tour
from obsgraph.envs.recorded import EpisodeWriter, open_episode
from obsgraph.graph.rooms import segment_rooms
from obsgraph.graph.scene_graph import SceneGraph

SUMMARY = re.compile(r"^rooms: (\d+) \((.*)\), views: (\d+) kept of (\d+) frames seen, objects: (\d+)$", re.MULTILINE)


@pytest.fixture(scope="module")
def house() -> House:
    return generate_house(2, HouseConfig(n_rooms=4))


@pytest.fixture(scope="module")
def tour(house: House, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("tour") / "tour"
    config = EmbeddedEnvConfig(rig=RigConfig(width=64, height=48), render=RenderConfig(backend="numpy"))
    with EmbeddedEnv(house, config) as env:
        record_tour(env, out, TourConfig(look_around_views=2, progress=False))
    return out


def test_build_prints_the_summary_and_saves_everything(tour: Path, house: House, tmp_path: Path, capsys) -> None:
    out = tmp_path / "graph"
    assert main(["build", str(tour), "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    match = SUMMARY.search(printed)
    assert match is not None, printed
    graph = SceneGraph.load(out)
    summary = graph.summary()
    assert [int(match.group(k)) for k in (1, 3, 4, 5)] == [
        summary.rooms,
        summary.views,
        summary.frames_seen,
        summary.objects,
    ]
    assert summary.frames_seen == len(open_episode(tour)) and 0 < summary.views < summary.frames_seen
    assert sorted(match.group(2).split(", ")) == sorted(r.room_type for r in house.rooms)
    assert f"saved to {out}" in printed
    # the rooms are the house's: walls-only segmentation, oracle room types
    assert sorted(r.name for r in graph.rooms.values()) == sorted(r.name for r in house.rooms)
    export = json.loads((out / PLAIN_EXPORT_FILE).read_text())
    assert export["format"] == "obsgraph-export" and export["summary"]["objects"] == summary.objects
    assert House.load(out / HOUSE_FILE) == house
    build = json.loads((out / BUILD_FILE).read_text())
    assert build["build"]["voxel_size_m"] == 0.025 and build["build"]["room_classifier"] == "oracle"
    assert build["free_space"] == "house walls" and build["frames"] == summary.frames_seen
    saved_config = json.loads((out / "graph.json").read_text())["config"]
    assert saved_config["objects"]["voxel_size_m"] == 0.025 and saved_config["view_selector"] == "obsgraph"

    assert main(["show", str(out)]) == 0
    index = Path(capsys.readouterr().out.strip())
    assert index == out / "report" / "index.html"
    page = index.read_text(encoding="utf-8")
    for room in house.rooms:
        assert room.name in page
    for node in (*graph.views, *graph.objects):
        assert f"{node}" in page
    for name in ("top_down.png", "hierarchy.png"):
        with Image.open(index.parent / name) as picture:
            assert picture.width > 100 and picture.height > 100
    # the pictures are files beside the page, each one there; the page itself is small
    sources = re.findall(r'<img [^>]*src="([^"]*)"', page)
    assert "data:image" not in page and len(sources) > len(graph.views)
    assert all((index.parent / src).is_file() for src in sources)
    assert len(page.encode()) < 3_000 * (len(graph.views) + len(graph.objects)) + 10_000 < 2_000_000


def test_build_refuses_an_existing_folder_unless_overwrite(tour: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "graph"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    args = ["build", str(tour), "--out", str(out), "--max-frames", "6", "--no-progress"]
    assert main(args) == 1
    assert "pass --overwrite" in capsys.readouterr().err
    assert main([*args, "--overwrite"]) == 1  # not a graph folder: never deleted
    assert "is not an obsgraph graph folder" in capsys.readouterr().err
    assert (out / "notes.txt").read_text() == "mine"
    graph_dir = tmp_path / "built"
    assert main(["build", str(tour), "--out", str(graph_dir), "--max-frames", "6", "--no-progress"]) == 0
    assert main(["build", str(tour), "--out", str(graph_dir), "--max-frames", "9", "--no-progress", "--overwrite"]) == 0
    assert SceneGraph.load(graph_dir).n_frames_seen == 9


def test_build_with_3dmem_snapshots_and_stride(tour: Path, tmp_path: Path) -> None:
    out = tmp_path / "graph"
    args = [
        "build",
        str(tour),
        "--out",
        str(out),
        "--view-layer",
        "3dmem",
        "--stride",
        "2",
        "--max-frames",
        "12",
        "--steps-of",
        "4",
        "--voxel-size-m",
        "0.05",
        "--no-progress",
    ]
    assert main(args) == 0
    graph = SceneGraph.load(out)
    assert graph.frame_indices == tuple(open_episode(tour, stride=2, max_frames=12).frame_indices)
    config = json.loads((out / "graph.json").read_text())["config"]
    assert config["view_selector"] == "3dmem" and config["objects"]["voxel_size_m"] == 0.05


def _copy_episode(tour: Path, out: Path, frames: int, with_ids: bool, ground_truth: bool) -> Path:
    source = open_episode(tour, max_frames=frames)
    with EpisodeWriter(out, source.intrinsics, ground_truth=source.ground_truth if ground_truth else None) as writer:
        for observation in source:
            writer.add(
                observation
                if with_ids
                else Observation(
                    observation.rgb,
                    observation.depth,
                    observation.world_T_cam,
                    observation.intrinsics,
                    observation.time_s,
                    observation.frame_index,
                )
            )
    return out


def test_build_without_a_house_segments_the_occupancy_map(tour: Path, tmp_path: Path, capsys) -> None:
    episode = _copy_episode(tour, tmp_path / "episode", 15, with_ids=True, ground_truth=True)
    out = tmp_path / "graph"
    assert main(["build", str(episode), "--out", str(out), "--no-progress"]) == 0
    assert SUMMARY.search(capsys.readouterr().out) is not None
    graph = SceneGraph.load(out)
    assert graph.n_frames_seen == 15 and graph.objects and graph.room_segmentation is not None
    assert graph.room_segmentation.cell_size_m == 0.1  # the occupancy grid's cell
    build = json.loads((out / BUILD_FILE).read_text())
    assert build["free_space"] == "occupancy from depth" and not (out / HOUSE_FILE).exists()
    assert main(["show", str(out), "--out", str(tmp_path / "report")]) == 0
    assert (tmp_path / "report" / "index.html").is_file()


def test_episode_without_instance_ids_needs_a_detector(tmp_path: Path, capsys, monkeypatch) -> None:
    k = Intrinsics.from_hfov(16, 12, 90.0)
    with EpisodeWriter(tmp_path / "episode", k) as writer:
        for i in range(3):
            writer.add(
                Observation(
                    np.zeros((12, 16, 3), np.uint8),
                    np.full((12, 16), 2.0, np.float32),
                    Pose.from_translation([0.1 * i, 0.0, 1.2]),
                    k,
                    frame_index=i,
                )
            )
    out = tmp_path / "graph"
    assert main(["build", str(tmp_path / "episode"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"obsgraph: error: {flag_message(NO_INSTANCE_IDS_MESSAGE, BUILD_FLAGS)}"
    assert err.strip() == (  # the library's advice in flags
        "obsgraph: error: this episode has no instance ids, which the oracle detector needs; for real RGB-D use the "
        "learned open-vocabulary detector: --detector yolo-world --detector-weights yolov8s-worldv2.pt "
        "[--sam-weights sam2.1_b.pt] [--detector-classes FILE] (pip install 'obsgraph[perception]')"
    )
    assert "Traceback" not in err and not out.exists()
    assert main(["build", str(tmp_path / "episode"), "--out", str(out), "--detector", "yolo-world"]) == 2
    err = capsys.readouterr().err
    assert "yolov8s-worldv2.pt" in err and "Traceback" not in err and not out.exists()
    weights = tmp_path / "yolov8s-worldv2.pt"
    weights.write_bytes(b"weights")
    monkeypatch.setitem(sys.modules, "ultralytics", None)  # as if not installed
    assert (
        main(
            [
                "build",
                str(tmp_path / "episode"),
                "--out",
                str(out),
                "--detector",
                "yolo-world",
                "--detector-weights",
                str(weights),
            ]
        )
        == 1
    )  # an extra that is not installed: a run failure
    err = capsys.readouterr().err
    assert "obsgraph[perception]" in err and "Traceback" not in err and not out.exists()


def test_detector_vocabulary_reads_one_class_per_line(tmp_path: Path) -> None:
    assert "table lamp" in detector_vocabulary(None) and len(detector_vocabulary(None)) == len(CATEGORIES)
    classes = tmp_path / "classes.txt"
    classes.write_text("Chair\n\n  office   chair \nchair\nSofa\n", encoding="utf-8")
    assert detector_vocabulary(str(classes)) == ("chair", "office chair", "sofa")
    classes.write_text("\n  \n", encoding="utf-8")
    with pytest.raises(ConfigError, match="lists no class"):
        detector_vocabulary(str(classes))
    with pytest.raises(ConfigError, match="cannot read"):
        detector_vocabulary(str(tmp_path / "missing.txt"))


def test_instance_ids_without_labels_and_misconfigurations(tour: Path, tmp_path: Path, capsys) -> None:
    episode = _copy_episode(tour, tmp_path / "episode", 3, with_ids=True, ground_truth=False)
    assert main(["build", str(episode), "--out", str(tmp_path / "g")]) == 2
    assert "no label table" in capsys.readouterr().err
    assert main(["build", str(tour), "--out", str(tmp_path / "g"), "--detector-weights", "w.pt"]) == 2
    assert "are for the learned detector" in capsys.readouterr().err
    assert main(["build", str(tour), "--out", str(tmp_path / "g"), "--embedder", "clip"]) == 2
    assert "needs local weights" in capsys.readouterr().err
    assert main(["show", str(tmp_path / "nothing")]) == 1  # no graph there: bad input, a run failure
    err = capsys.readouterr().err
    assert "is not a saved obsgraph graph" in err and "Traceback" not in err


def test_default_voxel_size_and_walls_only_free_space(house: House) -> None:
    assert default_voxel_size_m(64) == default_voxel_size_m(640) == 0.025
    assert default_voxel_size_m(641) == default_voxel_size_m(1280) == 0.01
    free = house_free_space(house)
    x0, y0, x1, y1 = house.bounds_xy
    assert free.free_mask.shape == (
        math.ceil((y1 - y0) / 0.05 - 1e-6),
        math.ceil((x1 - x0) / 0.05 - 1e-6),
    ) and free.origin_xy == (x0, y0)
    rows, cols = np.nonzero(free.free_mask)
    centres = np.stack([x0 + (cols + 0.5) * 0.05, y0 + (rows + 0.5) * 0.05], axis=-1)
    inside = np.zeros(len(centres), bool)
    for room in house.rooms:
        inside |= room.contains(centres)
    assert inside.mean() > 0.97  # free floor lies in the rooms (doorway cells lie on wall lines)
    segmentation = segment_rooms(free.free_mask, free.cell_size_m, free.origin_xy)
    assert len(segmentation.regions) == len(house.rooms)  # split at the doorways: one region per room
    for room in house.rooms:  # each room's centre lies in a region of its own
        assert segmentation.label_at(np.asarray(room.centre_xy)).item() > 0
    assert len({segmentation.label_at(np.asarray(r.centre_xy)).item() for r in house.rooms}) == len(house.rooms)


def test_an_output_that_cannot_be_written_fails_before_any_work(tmp_path, capsys) -> None:
    """A build used to run to its end before its save failed on the output."""
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    # the episode does not exist either: the output is checked first, before the episode is read
    assert main(["build", str(tmp_path / "no-episode"), "--out", str(blocker / "graph")]) == 1
    err = capsys.readouterr().err
    assert "a-file" in err and "not a folder" in err and "no-episode" not in err


def test_an_episode_without_valid_depth_warns_that_the_graph_is_empty(tour: Path, tmp_path: Path, capsys) -> None:
    """All-invalid depth gave an empty graph with exit status 0 and no word about it."""
    source = open_episode(tour, max_frames=3)
    with EpisodeWriter(tmp_path / "episode", source.intrinsics, ground_truth=source.ground_truth) as writer:
        for observation in source:
            writer.add(
                Observation(
                    observation.rgb,
                    np.zeros_like(observation.depth),
                    observation.world_T_cam,
                    observation.intrinsics,
                    observation.time_s,
                    observation.frame_index,
                    observation.instance_ids,
                )
            )
    assert main(["build", str(tmp_path / "episode"), "--out", str(tmp_path / "g"), "--no-progress"]) == 0
    assert "holds no object" in capsys.readouterr().err


def test_an_episode_without_frames_is_refused_as_such(tour: Path, tmp_path: Path, capsys) -> None:
    """An empty episode was reported as one "without instance ids" (exit 2, a usage error)."""
    source = open_episode(tour, max_frames=1)
    with EpisodeWriter(tmp_path / "episode", source.intrinsics, ground_truth=source.ground_truth):
        pass
    assert main(["build", str(tmp_path / "episode"), "--out", str(tmp_path / "g"), "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "has no frames" in err and "instance ids" not in err and not (tmp_path / "g").exists()


def test_a_voxel_below_a_millimetre_is_a_usage_error(tour: Path, tmp_path: Path, capsys) -> None:
    """``build --voxel-size-m 1e-9`` ended in numpy's ``ValueError: invalid dims``."""
    assert main(["build", str(tour), "--voxel-size-m", "1e-9", "--out", str(tmp_path / "g"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert (
        "--voxel-size-m must be a number in [0.001, 0.5], got 1e-09" in err
        and "voxel_size_m" not in err
        and not (tmp_path / "g").exists()
    )


@pytest.fixture(scope="module")
def small_graph(tour: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The graph of the tour's first 12 frames."""
    out = tmp_path_factory.mktemp("small") / "graph"
    assert main(["build", str(tour), "--out", str(out), "--max-frames", "12", "--no-progress"]) == 0
    return out


def test_show_writes_a_rerun_recording_of_the_graph(small_graph: Path, tmp_path: Path, capsys) -> None:
    pytest.importorskip("rerun")
    from helpers.rrd_contents import read_recording

    recording_file = tmp_path / "recordings" / "graph.rrd"  # its folder does not exist yet
    assert main(["show", str(small_graph), "--out", str(tmp_path / "report"), "--rerun", str(recording_file)]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[0] == str(tmp_path / "report" / "index.html") and (tmp_path / "report" / "index.html").is_file()
    assert printed[1] == f"rerun recording: {recording_file} (open it with: rerun {recording_file})"
    graph = SceneGraph.load(small_graph)
    assert graph.objects and graph.views and graph.rooms
    recording = read_recording(recording_file)

    def having(component: str) -> list[str]:
        return sorted(p for p, rows in recording.items() if any(component in r.values for r in rows))

    assert having("Boxes3D:centers") == sorted(f"world/objects/{o}" for o in graph.objects)
    assert sum(len(r.values["Boxes3D:centers"]) for p in having("Boxes3D:centers") for r in recording[p]) == len(
        graph.objects
    )
    assert having("Pinhole:image_from_camera") == sorted(f"world/views/{v}" for v in graph.views)
    assert having("EncodedImage:blob") == sorted(
        f"world/views/{v.id}/image" for v in graph.views.values() if v.image is not None
    )
    assert having("LineStrips3D:strips") == sorted(
        [*(f"world/rooms/{r}" for r in graph.rooms), "world/hierarchy/room_view", "world/hierarchy/view_object"]
    )
    (view_object,) = recording["world/hierarchy/view_object"]
    assert len(view_object.values["LineStrips3D:strips"]) == sum(len(v.object_ids) for v in graph.views.values())
    # the floor of build.json (0 here): every outline lies on it
    assert all(
        point[2] == 0.0
        for r in graph.rooms
        for strip in recording[f"world/rooms/{r}"][0].values["LineStrips3D:strips"]
        for point in strip
    )


def test_a_rerun_file_that_cannot_be_written_fails_before_any_work(small_graph: Path, tmp_path: Path, capsys) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    report = tmp_path / "report"
    assert main(["show", str(small_graph), "--out", str(report), "--rerun", str(blocker / "graph.rrd")]) == 1
    err = capsys.readouterr().err
    assert "a-file" in err and "not a folder" in err and not report.exists()
    (tmp_path / "folder.rrd").mkdir()
    assert main(["show", str(small_graph), "--out", str(report), "--rerun", str(tmp_path / "folder.rrd")]) == 1
    assert "folder.rrd" in capsys.readouterr().err and not report.exists()
    # the check comes first: a graph folder that does not exist is not read
    assert main(["show", str(tmp_path / "no-graph"), "--rerun", str(blocker / "graph.rrd")]) == 1
    err = capsys.readouterr().err
    assert "a-file" in err and "no-graph" not in err
    with pytest.raises(SystemExit) as exited:  # not a .rrd file: a usage error, from argparse
        main(["show", str(small_graph), "--out", str(report), "--rerun", str(tmp_path / "graph.txt")])
    assert exited.value.code == 2 and "is a .rrd file" in capsys.readouterr().err and not report.exists()


def test_show_rerun_without_the_sdk_names_the_extra_before_any_work(tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "rerun", None)  # as if rerun-sdk were not installed
    assert main(["show", str(tmp_path / "no-graph"), "--rerun", str(tmp_path / "graph.rrd")]) == 1
    err = capsys.readouterr().err
    assert "pip install 'obsgraph[viz]'" in err and "no-graph" not in err and "Traceback" not in err
    assert not (tmp_path / "graph.rrd").exists()
