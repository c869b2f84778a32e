"""The obsgraph episode folder (writer + reader), format detection and the common episode record."""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from obsgraph.core import ConfigError, FormatError, Intrinsics, Observation, camera_pose_from_yaw_pitch
from obsgraph.envs.recorded import (
    EpisodeWriter,
    ObsGraphEpisodeConfig,
    RecordedEpisode,
    detect_format,
    open_episode,
    read_obsgraph_episode,
)

W, H = 8, 6
K = Intrinsics(fx=6.1, fy=5.9, cx=4.2, cy=2.8, width=W, height=H)
GROUND_TRUTH = {
    "objects": [{"id": 7, "label": "sofa", "room": "R1", "bbox_m": [0.1, 0.2, 0.3]}],
    "seed": 3,
    "ok": True,
    "none": None,
}
METADATA = {"house_seed": 11, "renderer": "box", "nested": {"list": [1, 2.5, "x"]}}


def _observation(seed: int, frame_index: int, ids: np.ndarray | None) -> Observation:
    rng = np.random.default_rng(seed)
    depth = rng.uniform(0.2, 12.0, (H, W)).astype(np.float32)
    depth[0, 0] = 0.0
    depth[0, 1] = np.nan
    return Observation(
        rgb=rng.integers(0, 256, (H, W, 3), dtype=np.uint8),
        depth=depth,
        world_T_cam=camera_pose_from_yaw_pitch(
            rng.normal(size=3), yaw=float(rng.uniform(-3, 3)), pitch=float(rng.uniform(-1, 1))
        ),
        intrinsics=K,
        time_s=0.1 * frame_index + 1e-7,
        frame_index=frame_index,
        instance_ids=ids,
    )


def _three_observations() -> list[Observation]:
    small_ids = np.arange(H * W, dtype=np.int32).reshape(H, W) * 1000  # up to 47000: a 16-bit PNG
    large_ids = np.full((H, W), 70000, np.int32)  # beyond 16 bits: the .npy path
    large_ids[2, 3] = -2
    return [_observation(0, 0, small_ids), _observation(1, 5, large_ids), _observation(2, 10, None)]


@pytest.fixture
def written(tmp_path: Path) -> tuple[Path, list[Observation]]:
    observations = _three_observations()
    folder = tmp_path / "episode"
    with EpisodeWriter(folder, K, metadata=METADATA, ground_truth=GROUND_TRUTH) as writer:
        for obs in observations:
            writer.add(obs)
    return folder, observations


def test_round_trip_is_exact(written: tuple[Path, list[Observation]]) -> None:
    folder, observations = written
    episode = read_obsgraph_episode(folder)
    assert isinstance(episode, RecordedEpisode) and episode.source_format == "obsgraph-episode"
    assert episode.name == "episode" and len(episode) == 3 and episode.intrinsics == K
    assert episode.frame_indices == (0, 5, 10)
    assert episode.ground_truth == GROUND_TRUTH and episode.metadata == METADATA
    assert not episode.has_instance_ids  # the third frame has none
    for original, loaded in zip(observations, episode):
        assert np.array_equal(loaded.rgb, original.rgb)
        valid = original.valid_depth
        assert np.all(np.abs(loaded.depth[valid] - original.depth[valid]) <= 0.0005 + 1e-6)
        assert np.all(loaded.depth[~valid] == 0.0) and loaded.depth.dtype == np.float32
        assert np.allclose(loaded.world_T_cam.matrix, original.world_T_cam.matrix, rtol=0, atol=1e-9)
        assert loaded.time_s == original.time_s and loaded.frame_index == original.frame_index
        if original.instance_ids is None:
            assert loaded.instance_ids is None
        else:
            assert loaded.instance_ids is not None and np.array_equal(loaded.instance_ids, original.instance_ids)
    document = json.loads((folder / "episode.json").read_text())
    assert document["format"] == "obsgraph-episode" and document["version"] == 1
    assert [f["instance_ids"] for f in document["frames"]] == ["frames/000000-ids.png", "frames/000001-ids.npy", None]
    assert not list(folder.glob("*.tmp"))


def test_depth_is_stored_as_uint16_millimetres(tmp_path: Path) -> None:
    obs = _observation(4, 0, None)
    depth = np.array([[0.0, 0.0004, 0.0006, 1.2344, 1.2346, 65.535, 70.0, np.nan]] * H, np.float32)
    obs = Observation(obs.rgb, depth, obs.world_T_cam, K)
    with pytest.warns(UserWarning, match="65.535"):
        with EpisodeWriter(tmp_path / "ep", K) as writer:
            writer.add(obs)
    stored = np.asarray(Image.open(tmp_path / "ep" / "frames" / "000000-depth.png"))
    assert stored.dtype == np.uint16
    assert stored[0].tolist() == [0, 0, 1, 1234, 1235, 65535, 0, 0]
    loaded = open_episode(tmp_path / "ep").frame(0)
    assert np.allclose(loaded.depth[0], [0, 0, 0.001, 1.234, 1.235, 65.535, 0, 0], atol=1e-6)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(min_value=0.001, max_value=65.535, allow_nan=False), min_size=H * W, max_size=H * W))
def test_depth_round_trip_error_is_at_most_half_a_millimetre(depths_m: list[float]) -> None:
    depth = np.array(depths_m, np.float32).reshape(H, W)
    obs = _observation(0, 0, None)
    with tempfile.TemporaryDirectory() as folder:
        with EpisodeWriter(Path(folder) / "ep", K) as writer:
            writer.add(Observation(obs.rgb, depth, obs.world_T_cam, K))
        loaded = open_episode(Path(folder) / "ep").frame(0).depth
    assert np.all(np.abs(loaded.astype(np.float64) - depth) <= 0.0005 + 1e-5)
    assert np.all(loaded > 0)


def test_all_frames_with_ids_make_has_instance_ids(tmp_path: Path) -> None:
    ids = np.ones((H, W), np.int32)
    with EpisodeWriter(tmp_path / "ep", K) as writer:
        writer.add(_observation(0, 0, ids))
        writer.add(_observation(1, 1, ids * 2))
    episode = open_episode(tmp_path / "ep")
    assert episode.has_instance_ids and episode.frame(1).has_instance_ids


def test_writer_refuses_to_overwrite_unless_asked(written: tuple[Path, list[Observation]]) -> None:
    folder, _ = written
    (folder / "notes.txt").write_text("keep me")
    with pytest.raises(FormatError, match="overwrite=True"):
        EpisodeWriter(folder, K)
    assert len(open_episode(folder)) == 3  # untouched by the refusal
    with EpisodeWriter(folder, K, overwrite=True) as writer:
        writer.add(_observation(9, 42, None))
    episode = open_episode(folder)
    assert episode.frame_indices == (42,) and episode.ground_truth is None and episode.metadata == {}
    assert sorted(p.name for p in (folder / "frames").iterdir()) == ["000000-depth.png", "000000-rgb.png"]
    assert (folder / "notes.txt").read_text() == "keep me"


def test_writer_rejects_bad_frames_and_documents(tmp_path: Path) -> None:
    with pytest.raises(FormatError, match="JSON"):
        EpisodeWriter(tmp_path / "a", K, ground_truth={"x": {1, 2}})
    with pytest.raises(FormatError, match="JSON object"):
        EpisodeWriter(tmp_path / "b", K, metadata=[1, 2])  # type: ignore[arg-type]
    writer = EpisodeWriter(tmp_path / "c", K)
    writer.add(_observation(0, 3, None))
    with pytest.raises(FormatError, match="already added"):
        writer.add(_observation(1, 3, None))
    other = Intrinsics.from_hfov(W, H, 60.0)
    obs = _observation(2, 4, None)
    with pytest.raises(FormatError, match="intrinsics"):
        writer.add(Observation(obs.rgb, obs.depth, obs.world_T_cam, other, frame_index=4))
    with pytest.raises(FormatError, match="time_s"):
        writer.add(Observation(obs.rgb, obs.depth, obs.world_T_cam, K, time_s=float("nan"), frame_index=6))
    assert writer.close() == tmp_path / "c" and writer.close() == tmp_path / "c"
    assert open_episode(tmp_path / "c").frame_indices == (3,)
    with pytest.raises(FormatError, match="closed"):
        writer.add(_observation(3, 5, None))


def test_an_unfinished_writer_leaves_no_episode(tmp_path: Path) -> None:
    writer = EpisodeWriter(tmp_path / "killed", K)
    writer.add(_observation(0, 0, None))  # "killed" before close(): frames but no index
    assert not (tmp_path / "killed" / "episode.json").exists()
    with pytest.raises(FormatError, match="unknown episode layout"):
        open_episode(tmp_path / "killed")
    with pytest.raises(RuntimeError):
        with EpisodeWriter(tmp_path / "failed", K) as failing:
            failing.add(_observation(0, 0, None))
            raise RuntimeError("the recording crashed")
    assert not (tmp_path / "failed" / "episode.json").exists()


def _rewrite(folder: Path, edit) -> None:  # type: ignore[no-untyped-def]
    document = json.loads((folder / "episode.json").read_text())
    edit(document)
    (folder / "episode.json").write_text(json.dumps(document))


def test_truncated_or_malformed_index_is_a_format_error(written: tuple[Path, list[Observation]]) -> None:
    folder, _ = written
    text = (folder / "episode.json").read_text()
    (folder / "episode.json").write_text(text[: len(text) // 2])
    with pytest.raises(FormatError, match="truncated or malformed"):
        open_episode(folder)
    (folder / "episode.json").write_text(text)
    _rewrite(folder, lambda d: d.update(version=2))
    with pytest.raises(FormatError, match="version 2 is not supported"):
        open_episode(folder)
    _rewrite(folder, lambda d: d.update(version=1, format="something-else"))
    with pytest.raises(FormatError, match="not an obsgraph-episode document"):
        open_episode(folder)
    _rewrite(folder, lambda d: (d.update(format="obsgraph-episode"), d["frames"][0].pop("depth")))
    with pytest.raises(FormatError, match="depth"):
        open_episode(folder)
    (folder / "episode.json").write_text(text)
    not_rigid = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]
    _rewrite(folder, lambda d: d["frames"][1].update(world_T_cam=not_rigid))
    with pytest.raises(FormatError, match="frame 5: world_T_cam"):
        open_episode(folder)
    (folder / "episode.json").write_text(text)
    _rewrite(folder, lambda d: d["frames"][1].update(index=0))
    with pytest.raises(FormatError, match="appears twice"):
        open_episode(folder)
    (folder / "episode.json").write_text(text)
    _rewrite(folder, lambda d: d["frames"][0].update(rgb="../../outside.png"))
    with pytest.raises(FormatError, match="leaves the folder"):
        open_episode(folder)


def test_missing_frame_file_is_named(written: tuple[Path, list[Observation]]) -> None:
    folder, _ = written
    (folder / "frames" / "000001-depth.png").unlink()
    with pytest.raises(FormatError, match="000001-depth.png"):
        open_episode(folder)
    assert len(open_episode(folder, max_frames=1)) == 1  # only the selected frames must exist


def test_frames_are_read_on_demand(written: tuple[Path, list[Observation]]) -> None:
    folder, _ = written
    episode = open_episode(folder)
    replacement = np.full((H, W, 3), 77, np.uint8)
    Image.fromarray(replacement).save(folder / "frames" / "000001-rgb.png")
    assert np.array_equal(episode.frame(1).rgb, replacement)
    (folder / "frames" / "000002-rgb.png").write_bytes(b"not a png")
    with pytest.raises(FormatError, match="000002-rgb.png"):
        episode.frame(2)
    with pytest.raises(IndexError):
        episode.frame(3)
    assert episode.find_position(10) == 2 and episode.find_position(11) is None


def test_stride_and_max_frames(written: tuple[Path, list[Observation]]) -> None:
    folder, _ = written
    assert open_episode(folder, stride=2).frame_indices == (0, 10)
    assert open_episode(folder, stride=1, max_frames=2).frame_indices == (0, 5)
    assert read_obsgraph_episode(folder, ObsGraphEpisodeConfig(stride=3)).frame_indices == (0,)
    with pytest.raises(ConfigError, match="stride"):
        open_episode(folder, stride=0)
    with pytest.raises(ConfigError, match="unknown key"):
        open_episode(folder, depth_scale=1000.0)  # a TUM option, not one of ours
    with pytest.raises(ConfigError, match="unknown episode format"):
        open_episode(folder, format="rosbag")  # type: ignore[arg-type]


def test_unknown_layout_lists_the_supported_ones(tmp_path: Path) -> None:
    (tmp_path / "random.txt").write_text("hello")
    with pytest.raises(FormatError) as caught:
        detect_format(tmp_path)
    message = str(caught.value)
    for name in ("obsgraph-episode", "tum-rgbd", "7scenes", "openeqa", "episode.json", "groundtruth.txt"):
        assert name in message
    with pytest.raises(FormatError, match="not a folder"):
        detect_format(tmp_path / "absent")


def test_detection_prefers_our_index(written: tuple[Path, list[Observation]]) -> None:
    folder, _ = written
    assert detect_format(folder) == "obsgraph-episode"
    copy = folder.parent / "copy"
    shutil.copytree(folder, copy)
    (copy / "episode.json").unlink()
    Image.fromarray(np.zeros((H, W, 3), np.uint8)).save(copy / "000000-rgb.png")
    np.savetxt(copy / "000000.txt", np.eye(4))
    assert detect_format(copy) == "openeqa"


def _not_rigid(kind: str) -> list[list[float]]:
    rotation = {
        "scaled": 1.5 * np.eye(3),
        "sheared": np.array([[1.0, 0.3, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
        "mirrored": np.diag([1.0, 1.0, -1.0]),
    }[kind]
    m = np.eye(4)
    m[:3, :3] = rotation
    m[:3, 3] = (0.5, -0.2, 1.3)
    return m.tolist()


@pytest.mark.parametrize(
    ("kind", "words"), [("scaled", "not orthonormal"), ("sheared", "not orthonormal"), ("mirrored", "reflection")]
)
def test_a_pose_that_is_not_rigid_is_refused(written: tuple[Path, list[Observation]], kind: str, words: str) -> None:
    folder, _ = written
    _rewrite(folder, lambda d: d["frames"][1].update(world_T_cam=_not_rigid(kind)))
    with pytest.raises(FormatError, match=f"frame 5: world_T_cam: .*{words}"):
        open_episode(folder)


@pytest.mark.parametrize("field", ["rgb", "depth", "instance_ids"])
def test_frame_files_outside_the_folder_are_refused(
    written: tuple[Path, list[Observation]], tmp_path: Path, field: str
) -> None:
    folder, _ = written
    document = json.loads((folder / "episode.json").read_text())
    name = document["frames"][0][field]
    outside = tmp_path / "outside" / Path(name).name
    outside.parent.mkdir()
    shutil.copyfile(folder / name, outside)
    (folder / name).unlink()
    (folder / name).symlink_to(outside)  # a symbolic link out of the folder
    with pytest.raises(FormatError, match=f"frame 0: {field} entry '{name}' leaves the folder"):
        open_episode(folder)
    (folder / name).unlink()
    _rewrite(folder, lambda d: d["frames"][0].update({field: str(outside)}))  # an absolute name
    with pytest.raises(FormatError, match=f"frame 0: {field} entry .* is an absolute path"):
        open_episode(folder)


def test_a_decompression_bomb_is_a_format_error(tmp_path) -> None:
    """PIL's DecompressionBombError used to escape as a traceback."""
    from PIL import Image

    from obsgraph.envs.recorded.episode import read_image_size

    bomb = tmp_path / "bomb.png"
    Image.new("1", (20_000, 20_000)).save(bomb)  # a few kB on disk, 400 M pixels decoded
    with pytest.raises(FormatError, match="cannot read image"):
        read_image_size(bomb)


@pytest.mark.parametrize("name", ["episode.json", "ground_truth.json"])
def test_an_index_that_is_not_utf8_or_a_folder_or_nested_too_deep_is_a_format_error(
    written: tuple[Path, list[Observation]], name: str
) -> None:
    """Such files ended in UnicodeDecodeError, IsADirectoryError and RecursionError."""
    folder, _ = written
    path = folder / name
    path.write_bytes(b"\xff" + path.read_bytes())
    with pytest.raises(FormatError, match=f"{name}: not UTF-8 text"):
        open_episode(folder)
    path.unlink()
    path.mkdir()
    with pytest.raises(FormatError, match=f"{name} is not a file"):
        open_episode(folder, format="obsgraph-episode")
    path.rmdir()
    path.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(FormatError, match="truncated or malformed JSON"):
        open_episode(folder)
