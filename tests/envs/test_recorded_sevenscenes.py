"""7-Scenes sequences: layout, millimetre depth with 65535 invalid, gravity alignment to z-up, real data."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from helpers.rigid_cases import NOT_RIGID
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image
from scipy.spatial import cKDTree

from obsgraph.core import FormatError, Observation, backproject, project
from obsgraph.envs.recorded import SevenScenesConfig, detect_format, open_episode, read_7scenes_episode
from obsgraph.envs.recorded.sevenscenes import world_R_source_from_gravity

W, H = 8, 6
REAL_DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "real" / "7scenes-redkitchen"

#: Source poses (camera-to-world, 7-Scenes world with gravity along +y).
SOURCE_POSES = {
    0: np.array([[1, 0, 0, 0.1], [0, 1, 0, 0.2], [0, 0, 1, 0.3], [0, 0, 0, 1.0]]),
    4: np.array([[1.0004, 0, 0, 0], [0, 1.0004, 0, 0], [0, 0, 1.0004, 0], [0, 0, 0, 1]]),  # not quite orthonormal
    8: np.array([[0, 0, 1, 1.0], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1.0]]),
}


def _write_sequence(root: Path, *, gravity: bool = True, in_frames: bool = True, colour: str = "jpg") -> Path:
    folder = root / "frames" if in_frames else root
    folder.mkdir(parents=True)
    for number, pose in SOURCE_POSES.items():
        stem = folder / f"frame-{number:06d}"
        image = Image.fromarray(np.full((H, W, 3), (200, 30, 30), np.uint8))
        image.save(f"{stem}.color.{colour}")
        depth = np.full((H, W), 1500 + number, np.uint16)
        depth[0, 0] = 0
        depth[0, 1] = 65535
        Image.fromarray(depth).save(f"{stem}.depth.png")
        np.savetxt(f"{stem}.pose.txt", pose)
    np.savetxt(root / "camera-intrinsics.txt", [[5.0, 0, 4.0], [0, 5.0, 3.0], [0, 0, 1]])
    if gravity:
        np.savetxt(root / "gravity-direction.txt", [0.0, 2.0, 0.0])  # any length
    return root


#: The minimal rotation taking +y (gravity) to -z: a -90 degree turn about x.
WORLD_R_SOURCE = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])


def test_reader_converts_layout_depth_and_intrinsics(tmp_path: Path) -> None:
    root = _write_sequence(tmp_path / "redkitchen")
    assert detect_format(root) == "7scenes"
    episode = open_episode(root)
    assert episode.source_format == "7scenes" and episode.frame_indices == (0, 4, 8)
    k = episode.intrinsics
    assert (k.fx, k.fy, k.cx, k.cy, k.width, k.height) == (5.0, 5.0, 4.5, 3.5, W, H)
    frame = episode.frame(1)
    assert isinstance(frame, Observation) and frame.frame_index == 4 and frame.time_s == pytest.approx(4 / 30)
    assert frame.depth[0, 0] == 0.0 and frame.depth[0, 1] == 0.0  # 0 and 65535 are invalid
    assert frame.depth[2, 2] == pytest.approx(1.504)
    assert frame.rgb.shape == (H, W, 3) and abs(int(frame.rgb[3, 3, 0]) - 200) <= 3  # JPEG
    assert open_episode(root, stride=2).frame_indices == (0, 8)


def test_world_is_rotated_so_that_gravity_is_minus_z(tmp_path: Path) -> None:
    episode = open_episode(_write_sequence(tmp_path / "seq"))
    first = episode.frame(0).world_T_cam
    # Hand-computed: R = [[1,0,0],[0,0,1],[0,-1,0]]; t = R (0.1, 0.2, 0.3) = (0.1, 0.3, -0.2).
    assert np.allclose(first.rotation, WORLD_R_SOURCE, atol=1e-12)
    assert np.allclose(first.translation, [0.1, 0.3, -0.2], atol=1e-12)
    assert np.allclose(first.rotation[:, 1], [0, 0, -1])  # the image's down is the world's down
    assert first.rotation[2, 2] == pytest.approx(0.0, abs=1e-12)  # a level source camera stays level
    scaled = episode.frames[1].world_T_cam.rotation
    assert np.allclose(scaled @ scaled.T, np.eye(3), atol=1e-12)  # re-orthonormalised
    assert np.allclose(scaled, WORLD_R_SOURCE, atol=1e-9)
    third = episode.frames[2].world_T_cam
    assert np.allclose(third.matrix[:3], np.hstack([WORLD_R_SOURCE @ SOURCE_POSES[8][:3, :3], [[1.0], [0.0], [0.0]]]))


def test_gravity_options(tmp_path: Path) -> None:
    root = _write_sequence(tmp_path / "seq-01", gravity=False, in_frames=False, colour="png")
    with pytest.raises(FormatError, match="gravity_world"):
        open_episode(root)
    kept = read_7scenes_episode(root, SevenScenesConfig(align_gravity=False))
    assert np.allclose(kept.frame(0).world_T_cam.matrix, SOURCE_POSES[0])
    given_g = open_episode(root, gravity_world=(0.0, 0.5, 0.0))
    assert np.allclose(given_g.frame(0).world_T_cam.rotation, WORLD_R_SOURCE)
    assert given_g.frame(2).rgb[0, 0].tolist() == [200, 30, 30]  # lossless PNG colour


def test_missing_files_are_named(tmp_path: Path) -> None:
    root = _write_sequence(tmp_path / "seq")
    (root / "frames" / "frame-000004.depth.png").unlink()
    with pytest.raises(FormatError, match="frame-000004.depth.png"):
        open_episode(root)


@settings(max_examples=60, deadline=None)
@given(st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(lambda g: np.linalg.norm(g) > 1e-3))
def test_gravity_rotation_is_the_minimal_one_to_minus_z(gravity: tuple[float, float, float]) -> None:
    r = world_R_source_from_gravity(gravity)
    g = np.array(gravity) / np.linalg.norm(gravity)
    assert np.allclose(r @ g, [0, 0, -1], atol=1e-9)
    assert np.allclose(r @ r.T, np.eye(3), atol=1e-9) and np.linalg.det(r) == pytest.approx(1.0)
    angle = math.acos(np.clip(np.trace(r) * 0.5 - 0.5, -1, 1))
    assert angle == pytest.approx(math.acos(np.clip(-g[2], -1, 1)), abs=1e-6)


@pytest.fixture(scope="module")
def redkitchen() -> Path:
    if not (REAL_DATA / "frames").is_dir():
        pytest.skip(f"real 7-Scenes data not present at {REAL_DATA}")
    return REAL_DATA


def _world_points(obs: Observation) -> np.ndarray:
    points = backproject(obs.depth, obs.intrinsics).reshape(-1, 3)
    return obs.world_T_cam.transform(points[np.isfinite(points[:, 2])])


def test_real_frame_40_fuses_onto_frame_0(redkitchen: Path) -> None:
    episode = open_episode(redkitchen)
    assert episode.source_format == "7scenes" and len(episode) == 250
    first, later = episode.frame(episode.find_position(0)), episode.frame(episode.find_position(40))
    reference, moved = _world_points(first), _world_points(later)
    # Overlap: frame-40 points that project inside frame 0's image onto a pixel with valid depth.
    uv, in_front = project(first.world_T_cam.inverse().transform(moved), first.intrinsics)
    uv = np.where(in_front[:, None], uv, -1.0)
    u, v = np.floor(uv[:, 0]).astype(int), np.floor(uv[:, 1]).astype(int)
    inside = in_front & (u >= 0) & (u < first.intrinsics.width) & (v >= 0) & (v < first.intrinsics.height)
    inside[inside] &= first.valid_depth[v[inside], u[inside]]
    assert inside.mean() > 0.5
    distances, _ = cKDTree(reference).query(moved[inside])
    assert np.median(distances) < 0.03


def test_real_sequence_is_z_up(redkitchen: Path) -> None:
    episode = open_episode(redkitchen, stride=10)
    downs = np.array([f.world_T_cam.rotation[:, 1] for f in episode.frames])
    assert np.all(downs[:, 2] < -0.7)  # a hand-held camera's image-down axis points down
    # The kitchen counter is level: a 3 cm height slab holds a large share of frame 0's points
    # (23 % here; 3 % when the source world is kept, whose "up" is tilted by about 25 degrees).
    heights = _world_points(episode.frame(0))[:, 2]
    counts, _ = np.histogram(heights, bins=np.arange(heights.min(), heights.max() + 0.01, 0.01))
    assert np.convolve(counts, np.ones(3), "valid").max() / heights.size > 0.15


@pytest.mark.parametrize("kind", sorted(NOT_RIGID))
def test_a_pose_that_is_not_rigid_is_refused(tmp_path: Path, kind: str) -> None:
    root = _write_sequence(tmp_path / "seq")
    matrix, words = NOT_RIGID[kind]
    np.savetxt(root / "frames" / "frame-000008.pose.txt", matrix)
    with pytest.raises(FormatError, match=f"frame-000008.pose.txt: .*{words}"):
        open_episode(root)


def test_frame_files_linked_out_of_the_folder_are_refused(tmp_path: Path) -> None:
    root = _write_sequence(tmp_path / "seq")
    for suffix in ("color.jpg", "depth.png", "pose.txt"):
        name = root / "frames" / f"frame-000004.{suffix}"
        outside = tmp_path / f"outside.{suffix}"
        name.rename(outside)
        name.symlink_to(outside)
        with pytest.raises(FormatError, match=f"entry 'frames/frame-000004.{suffix}' leaves the folder"):
            open_episode(root)
        name.unlink()
        outside.rename(name)
    assert open_episode(root).frame_indices == (0, 4, 8)


# -- faults the fuzz suite found (tests/fuzz/test_hostile_datasets.py), pinned ---------------------


def test_a_frames_folder_linked_out_of_the_sequence_is_refused_unlisted(tmp_path: Path) -> None:
    """``frames/`` as a link to a valid sequence elsewhere: the reader listed that outside folder
    before refusing its files."""
    from helpers.opened_files import paths_outside, recording_opens

    elsewhere = _write_sequence(tmp_path / "elsewhere")
    root = tmp_path / "seq"
    root.mkdir()
    (root / "frames").symlink_to(elsewhere / "frames")
    (root / "gravity-direction.txt").write_text("0 1 0\n")
    with recording_opens() as opened, pytest.raises(FormatError, match="folder entry 'frames' leaves the folder"):
        open_episode(root, format="7scenes")
    assert not paths_outside(opened, root, tmp_path)
    with pytest.raises(FormatError, match="leaves the folder"):
        detect_format(root)


def test_a_pose_file_that_is_a_folder_is_a_format_error(tmp_path: Path) -> None:
    """It ended in IsADirectoryError."""
    root = _write_sequence(tmp_path / "seq")
    (root / "frames" / "frame-000004.pose.txt").unlink()
    (root / "frames" / "frame-000004.pose.txt").mkdir()
    with pytest.raises(FormatError, match="frame-000004.pose.txt is not a file"):
        open_episode(root)


@pytest.mark.parametrize("name", ["frames/frame-000004.pose.txt", "gravity-direction.txt", "camera-intrinsics.txt"])
def test_a_text_file_that_is_not_utf8_is_a_format_error(tmp_path: Path, name: str) -> None:
    """Named as such: text files are read as TUM's list files are, where one that was not UTF-8
    ended in UnicodeDecodeError."""
    root = _write_sequence(tmp_path / "seq")
    (root / name).write_bytes(b"\xff 0 0\n")
    with pytest.raises(FormatError, match=f"{name}: not UTF-8 text"):
        open_episode(root)


def test_two_pose_files_for_one_frame_number_are_refused(tmp_path: Path) -> None:
    """``frame-0.pose.txt`` beside ``frame-000000.pose.txt``: one of them was silently dropped."""
    root = _write_sequence(tmp_path / "seq")
    np.savetxt(root / "frames" / "frame-0.pose.txt", np.eye(4))
    with pytest.raises(FormatError, match="two pose files share frame number 0"):
        open_episode(root)
