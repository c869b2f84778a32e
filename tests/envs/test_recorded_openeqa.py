"""OpenEQA episode histories: HM3D (OpenGL poses, y-up world, png·10/65535 depth, fy fix) and ScanNet."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from helpers.rigid_cases import NOT_RIGID
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image
from scipy.spatial.transform import Rotation

from obsgraph.core import ConfigError, FormatError, camera_pose_from_yaw_pitch
from obsgraph.envs.recorded import OpenEQAConfig, detect_format, open_episode, read_openeqa_episode
from obsgraph.envs.recorded.openeqa import WORLD_R_HABITAT, detect_openeqa_source, world_T_cam_from_habitat

W, H = 8, 6


def _habitat_pose(position: tuple[float, float, float], yaw: float, pitch: float = 0.0) -> np.ndarray:
    """A Habitat camera-to-world matrix: yaw about +y (counter-clockwise seen from above), pitch about x."""
    m = np.eye(4)
    m[:3, :3] = Rotation.from_euler("YX", [yaw, pitch]).as_matrix()
    m[:3, 3] = position
    return m


def _write_hm3d(folder: Path, poses: list[np.ndarray], depth_png: np.ndarray) -> None:
    folder.mkdir(parents=True)
    for i, pose in enumerate(poses):
        Image.fromarray(np.full((H, W, 3), 10 * i, np.uint8)).save(folder / f"{i:05d}-rgb.png")
        Image.fromarray(depth_png.astype(np.uint16)).save(folder / f"{i:05d}-depth.png")
        np.savetxt(folder / f"{i:05d}.txt", pose)
    # What OpenEQA's extractor writes: fy from a linear vfov approximation (the bug).
    vfov = math.radians(90.0 * H / W)
    buggy = np.array([[W / 2, 0, W / 2, 0], [0, (H / 2) / math.tan(vfov / 2), H / 2, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    np.savetxt(folder / "intrinsic_color.txt", buggy)
    np.savetxt(folder / "intrinsic_depth.txt", buggy)


HM3D_DEPTH_PNG = np.tile(np.array([0, 6553, 13107, 65535, 1, 32768, 100, 200]), (H, 1))


@pytest.fixture
def hm3d(tmp_path: Path) -> Path:
    folder = tmp_path / "hm3d-v0" / "000-hm3d-BFRyYbPCCPE"
    poses = [
        _habitat_pose((1.0, 1.5, 2.0), 0.0),
        _habitat_pose((1.0, 1.5, 1.0), math.radians(30)),
        _habitat_pose((0.0, 1.5, 0.0), 0.0, -0.4),
    ]
    _write_hm3d(folder, poses, HM3D_DEPTH_PNG)
    return folder


def test_hm3d_intrinsics_ignore_the_fy_bug(hm3d: Path) -> None:
    episode = open_episode(hm3d)
    assert episode.source_format == "openeqa-hm3d" and detect_format(hm3d) == "openeqa"
    k = episode.intrinsics
    assert (k.width, k.height) == (W, H)
    assert k.fx == pytest.approx(W / 2) and k.fy == pytest.approx(W / 2)  # not 4.49 from the file
    assert (k.cx, k.cy) == pytest.approx((W / 2, H / 2))
    assert k.hfov_deg == pytest.approx(90.0)


def test_hm3d_depth_is_png_times_10_over_65535(hm3d: Path) -> None:
    depth = open_episode(hm3d).frame(0).depth
    expected = HM3D_DEPTH_PNG[0] * 10.0 / 65535.0
    assert np.allclose(depth[0], expected, atol=1e-6)
    assert depth[0, 3] == pytest.approx(10.0) and depth[0, 0] == 0.0 and depth.dtype == np.float32


def test_hm3d_pose_is_converted_by_hand(hm3d: Path) -> None:
    world_T_cam = open_episode(hm3d).frame(0).world_T_cam
    # Habitat identity at (1, 1.5, 2): OpenGL camera looking along -z_h with +y_h up.
    # Ours: position (x, -z, y) = (1, -2, 1.5); camera x -> +x, camera y (down) -> -z, forward -> +y.
    expected = np.array([[1, 0, 0, 1.0], [0, 0, 1, -2.0], [0, -1, 0, 1.5], [0, 0, 0, 1]])
    assert np.allclose(world_T_cam.matrix, expected, atol=1e-12)
    assert world_T_cam.yaw == pytest.approx(math.pi / 2)
    assert world_T_cam.is_close(camera_pose_from_yaw_pitch((1.0, -2.0, 1.5), math.pi / 2), atol=1e-12)


def test_horizontal_habitat_camera_stays_horizontal_and_turns_the_same_way(hm3d: Path) -> None:
    episode = open_episode(hm3d)
    straight, turned = episode.frame(0).world_T_cam, episode.frame(1).world_T_cam
    for pose in (straight, turned):
        assert pose.rotation[2, 2] == pytest.approx(0.0, abs=1e-12)  # optical axis horizontal
        assert np.allclose(pose.rotation[:, 1], [0, 0, -1], atol=1e-12)  # image down = world down
    # Turning left by 30 degrees in Habitat turns left by 30 degrees here.
    assert turned.yaw - straight.yaw == pytest.approx(math.radians(30))
    assert np.allclose(turned.translation, [1.0, -1.0, 1.5])
    pitched = episode.frame(2).world_T_cam
    assert pitched.is_close(camera_pose_from_yaw_pitch((0.0, 0.0, 1.5), math.pi / 2, -0.4), atol=1e-9)


@settings(max_examples=50, deadline=None)
@given(
    st.floats(-math.pi, math.pi),
    st.floats(-1.4, 1.4),
    st.tuples(st.floats(-50, 50), st.floats(-5, 5), st.floats(-50, 50)),
)
def test_habitat_conversion_matches_yaw_pitch_cameras(
    yaw: float, pitch: float, position: tuple[float, float, float]
) -> None:
    ours = world_T_cam_from_habitat(_habitat_pose(position, yaw, pitch))
    expected = camera_pose_from_yaw_pitch(WORLD_R_HABITAT @ np.array(position), yaw + math.pi / 2, pitch)
    assert ours.is_close(expected, atol=1e-9)
    assert np.linalg.det(ours.rotation) == pytest.approx(1.0)


def test_frame_order_stride_and_source_override(hm3d: Path) -> None:
    assert open_episode(hm3d).frame_indices == (0, 1, 2)
    assert open_episode(hm3d, stride=2).frame_indices == (0, 2)
    assert [o.frame_index for o in open_episode(hm3d, max_frames=2)] == [0, 1]
    assert open_episode(hm3d).frame(2).time_s == pytest.approx(2 / 30)
    as_scannet = read_openeqa_episode(hm3d, OpenEQAConfig(source="scannet"))
    assert as_scannet.source_format == "openeqa-scannet"
    assert as_scannet.frame(0).depth[0, 1] == pytest.approx(6.553)  # millimetres now
    with pytest.raises(ConfigError):
        open_episode(hm3d, source="matterport")


def _write_scannet(folder: Path, poses: list[np.ndarray], colour_wh: tuple[int, int]) -> None:
    folder.mkdir(parents=True)
    for i, pose in enumerate(poses):
        colour = np.full((colour_wh[1], colour_wh[0], 3), (20 * i, 100, 200), np.uint8)
        Image.fromarray(colour).save(folder / f"{i:06d}-rgb.png")
        depth_mm = np.full((H, W), 1000 + i, np.uint16)
        depth_mm[0, 0] = 0
        depth_mm[1, 2] = 1234
        Image.fromarray(depth_mm).save(folder / f"{i:06d}-depth.png")
        np.savetxt(folder / f"{i:06d}.txt", pose)
    np.savetxt(folder / "intrinsic_depth.txt", [[5.0, 0, 3.5, 0], [0, 5.5, 2.5, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    np.savetxt(folder / "intrinsic_color.txt", [[10.0, 0, 7.5, 0], [0, 11.0, 5.5, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


SCANNET_POSES = [
    camera_pose_from_yaw_pitch((1.0, 2.0, 1.4), 0.3, -0.2).matrix,
    np.full((4, 4), -np.inf),
    camera_pose_from_yaw_pitch((1.5, 2.0, 1.4), 0.5, -0.1).matrix,
]


@pytest.fixture
def scannet(tmp_path: Path) -> Path:
    folder = tmp_path / "scannet-v0" / "002-scannet-scene0709_00"
    _write_scannet(folder, SCANNET_POSES, (2 * W, 2 * H))
    return folder


def test_scannet_reader_converts_and_skips_bad_poses(scannet: Path) -> None:
    with pytest.warns(UserWarning, match="skipping 1 frame"):
        episode = open_episode(scannet)
    assert episode.source_format == "openeqa-scannet"
    assert episode.frame_indices == (0, 2)
    k = episode.intrinsics
    assert (k.fx, k.fy, k.cx, k.cy, k.width, k.height) == pytest.approx((5.0, 5.5, 4.0, 3.0, W, H))  # +0.5 px
    first, last = episode
    assert first.rgb.shape == (H, W, 3) and np.all(first.rgb == (0, 100, 200))  # resized to the depth size
    assert np.all(last.rgb == (40, 100, 200))
    assert first.depth[0, 0] == 0.0 and first.depth[1, 2] == pytest.approx(1.234)
    assert last.depth[3, 3] == pytest.approx(1.002)
    assert first.world_T_cam.is_close(camera_pose_from_yaw_pitch((1.0, 2.0, 1.4), 0.3, -0.2), atol=1e-9)
    assert last.world_T_cam.is_close(camera_pose_from_yaw_pitch((1.5, 2.0, 1.4), 0.5, -0.1), atol=1e-9)


def test_source_is_detected_from_sizes_without_a_telling_name(tmp_path: Path) -> None:
    hm3d_like = tmp_path / "plain" / "episode-a"
    _write_hm3d(hm3d_like, [_habitat_pose((0, 1, 0), 0.0)], HM3D_DEPTH_PNG)
    scannet_like = tmp_path / "plain" / "episode-b"
    _write_scannet(scannet_like, SCANNET_POSES[:1], (2 * W, 2 * H))
    assert detect_openeqa_source(hm3d_like) == "hm3d"
    assert detect_openeqa_source(scannet_like) == "scannet"


def test_missing_depth_or_pose_is_named(hm3d: Path) -> None:
    (hm3d / "00001-depth.png").unlink()
    with pytest.raises(FormatError, match="00001-depth.png"):
        open_episode(hm3d)
    (hm3d / "00002.txt").write_text("1 2 3\n")
    with pytest.raises(FormatError, match="00002.txt"):
        open_episode(hm3d, format="openeqa")


@pytest.mark.parametrize("source", ["hm3d", "scannet"])
@pytest.mark.parametrize("kind", sorted(NOT_RIGID))
def test_a_pose_that_is_not_rigid_is_refused(tmp_path: Path, source: str, kind: str) -> None:
    if source == "hm3d":
        folder = tmp_path / "hm3d-v0" / "000-hm3d-x"
        _write_hm3d(folder, [_habitat_pose((1.0, 1.5, 2.0), 0.0)] * 2, HM3D_DEPTH_PNG)
        pose_file = folder / "00001.txt"
    else:
        folder = tmp_path / "scannet-v0" / "002-scannet-x"
        _write_scannet(folder, [SCANNET_POSES[0], SCANNET_POSES[2]], (2 * W, 2 * H))
        pose_file = folder / "000001.txt"
    assert len(open_episode(folder)) == 2  # valid poses pass
    matrix, words = NOT_RIGID[kind]
    np.savetxt(pose_file, matrix)
    with pytest.raises(FormatError, match=f"{pose_file.name}: .*{words}"):
        open_episode(folder)


@pytest.mark.parametrize("name", ["00001-rgb.png", "00001-depth.png", "00001.txt", "intrinsic_depth.txt"])
def test_files_linked_out_of_the_folder_are_refused(hm3d: Path, tmp_path: Path, name: str) -> None:
    outside = tmp_path / f"outside-{name}"
    (hm3d / name).rename(outside)
    (hm3d / name).symlink_to(outside)
    with pytest.raises(FormatError, match=f"entry '{name}' leaves the folder"):
        open_episode(hm3d, source="scannet")  # the ScanNet conventions read intrinsic_depth.txt
