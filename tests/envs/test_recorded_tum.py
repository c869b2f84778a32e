"""TUM RGB-D sequences: list files, timestamp association, depth scale, quaternion poses, cameras."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from obsgraph.core import ConfigError, FormatError
from obsgraph.envs.recorded import TumConfig, detect_format, open_episode, read_tum_rgbd_episode
from obsgraph.envs.recorded.tum import associate_timestamps

W, H = 8, 6
S = np.sqrt(0.5)

RGB_TIMES = ["1305031102.000000", "1305031102.033000", "1305031102.066000"]
DEPTH_TIMES = ["1305031102.005000", "1305031102.040000", "1305031102.300000"]
#: timestamp tx ty tz qx qy qz qw
GROUNDTRUTH = [
    "1305031101.995000 1 2 3 0 0 0.7071067811865476 0.7071067811865476",  # 90 degrees about z
    "1305031102.012000 9 9 9 0 0 0 1",
    "1305031102.030000 -1 0 0.5 0 0 0 1",
    "1305031102.045000 9 9 9 0 0 0 1",
]


def _write_sequence(root: Path) -> Path:
    (root / "rgb").mkdir(parents=True)
    (root / "depth").mkdir()
    header = "# color images\n# file: 'rgbd_dataset.bag'\n# timestamp filename\n"
    (root / "rgb.txt").write_text(header + "".join(f"{t} rgb/{t}.png\n" for t in RGB_TIMES))
    depth_lines = "".join(f"{t} depth/{t}.png\n" for t in DEPTH_TIMES)
    (root / "depth.txt").write_text(header.replace("color", "depth") + depth_lines)
    pose_header = "# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n"
    (root / "groundtruth.txt").write_text(pose_header + "\n".join(GROUNDTRUTH) + "\n")
    for i, t in enumerate(RGB_TIMES):
        Image.fromarray(np.full((H, W, 3), 50 * i, np.uint8)).save(root / "rgb" / f"{t}.png")
    for i, t in enumerate(DEPTH_TIMES):
        depth = np.full((H, W), 5000 * (i + 1), np.uint16)
        depth[0, 0] = 0
        Image.fromarray(depth).save(root / "depth" / f"{t}.png")
    return root


@pytest.fixture
def sequence(tmp_path: Path) -> Path:
    return _write_sequence(tmp_path / "rgbd_dataset_freiburg1_xyz")


def test_association_is_greedy_one_to_one_like_associate_py() -> None:
    # Pairs by difference: (1,0) 0.003, (0,0) 0.007, (1,1) 0.009, (0,1) 0.019 -> (1,0) then (0,1).
    first, second = associate_timestamps([0.0, 0.010], [0.007, 0.019], 0.02)
    assert first.tolist() == [0, 1] and second.tolist() == [1, 0]
    first, second = associate_timestamps([0.0, 1.0], [0.021, 1.019], 0.02)  # strictly closer than 0.02
    assert first.tolist() == [1] and second.tolist() == [1]
    empty = associate_timestamps([], [1.0], 0.02)
    assert empty[0].size == 0 and empty[1].size == 0


def test_reader_associates_converts_depth_and_poses(sequence: Path) -> None:
    assert detect_format(sequence) == "tum-rgbd"
    episode = open_episode(sequence)
    assert episode.source_format == "tum-rgbd"
    # rgb 0 <-> depth 0 (5 ms), rgb 1 <-> depth 1 (7 ms); rgb 2 has no depth within 20 ms.
    assert episode.frame_indices == (0, 1) and len(episode) == 2
    first, second = episode
    assert first.time_s == pytest.approx(1305031102.0) and second.time_s == pytest.approx(1305031102.033)
    assert first.depth[0, 0] == 0.0 and first.depth[1, 1] == pytest.approx(1.0)
    assert second.depth[1, 1] == pytest.approx(2.0)
    assert np.all(second.rgb == 50)
    # rgb 0 <-> pose 0 (5 ms, not the 12 ms one), rgb 1 <-> pose 2 (3 ms).
    expected = np.array([[0, -1, 0, 1], [1, 0, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1.0]])
    assert np.allclose(first.world_T_cam.matrix, expected, atol=1e-12)
    assert np.allclose(second.world_T_cam.matrix, [[1, 0, 0, -1], [0, 1, 0, 0], [0, 0, 1, 0.5], [0, 0, 0, 1]])


def test_depth_scale_stride_and_time_window(sequence: Path) -> None:
    assert open_episode(sequence, depth_scale=1000.0).frame(0).depth[1, 1] == pytest.approx(5.0)
    assert open_episode(sequence, stride=2).frame_indices == (0,)
    assert len(read_tum_rgbd_episode(sequence, TumConfig(max_time_difference_s=0.0065))) == 1  # only the 5 ms pair
    with pytest.raises(ConfigError, match="depth_scale"):
        open_episode(sequence, depth_scale=0.0)
    with pytest.raises(FormatError, match="no frame has colour, depth and pose"):
        open_episode(sequence, max_time_difference_s=0.001)


def test_cameras(sequence: Path, tmp_path: Path) -> None:
    k = open_episode(sequence).intrinsics  # freiburg1 folder: ROS defaults, scaled to 8x6
    assert (k.fx, k.fy, k.cx, k.cy) == pytest.approx((525 / 80, 525 / 80, 320 / 80, 240 / 80))
    k3 = open_episode(_write_sequence(tmp_path / "rgbd_dataset_freiburg3_office")).intrinsics
    assert (k3.fx, k3.fy, k3.cx, k3.cy) == pytest.approx((535.4 / 80, 539.2 / 80, 320.6 / 80, 248.1 / 80))
    k1 = open_episode(sequence, camera="freiburg1").intrinsics
    assert k1.fx == pytest.approx(517.3 / 80)
    explicit = open_episode(sequence, intrinsics_fx_fy_cx_cy=(5.0, 5.5, 3.5, 2.5)).intrinsics
    assert (explicit.fx, explicit.fy, explicit.cx, explicit.cy, explicit.width) == (5.0, 5.5, 4.0, 3.0, W)


def test_malformed_or_missing_files(sequence: Path) -> None:
    (sequence / "depth" / f"{DEPTH_TIMES[1]}.png").unlink()
    with pytest.raises(FormatError, match=DEPTH_TIMES[1].replace(".", r"\.")):
        open_episode(sequence)
    (sequence / "groundtruth.txt").write_text("1305031102.0 1 2 3\n")
    with pytest.raises(FormatError, match="8 columns"):
        open_episode(sequence)
    (sequence / "rgb.txt").write_text("1305031102.0\n")
    with pytest.raises(FormatError, match=r"rgb\.txt:1"):
        open_episode(sequence)
    (sequence / "groundtruth.txt").unlink()
    with pytest.raises(FormatError, match="unknown episode layout"):
        detect_format(sequence)
    with pytest.raises(FormatError, match="groundtruth.txt"):
        open_episode(sequence, format="tum-rgbd")


def _spy_on_opened_images(monkeypatch: pytest.MonkeyPatch) -> list[Path]:
    """Record every image path PIL is asked to open."""
    opened: list[Path] = []
    original = Image.open

    def spy(fp, *args, **kwargs):  # type: ignore[no-untyped-def]
        opened.append(Path(fp).resolve())
        return original(fp, *args, **kwargs)

    monkeypatch.setattr(Image, "open", spy)
    return opened


@pytest.mark.parametrize("list_file", ["rgb.txt", "depth.txt"])
@pytest.mark.parametrize("how", ["parent", "absolute", "symlink"])
def test_listed_files_outside_the_folder_are_refused_unopened(
    sequence: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, list_file: str, how: str
) -> None:
    outside = tmp_path / "outside.png"  # a real, readable image next to the sequence folder
    Image.fromarray(np.zeros((H, W), np.uint16)).save(outside)
    entry = {"parent": "../outside.png", "absolute": str(outside), "symlink": f"{list_file[:-4]}/link.png"}[how]
    if how == "symlink":
        (sequence / entry).symlink_to(outside)
    times = RGB_TIMES if list_file == "rgb.txt" else DEPTH_TIMES
    folder = list_file[:-4]
    (sequence / list_file).write_text(f"{times[0]} {entry}\n" + "".join(f"{t} {folder}/{t}.png\n" for t in times[1:]))
    opened = _spy_on_opened_images(monkeypatch)
    with pytest.raises(FormatError, match=re.escape(f"{list_file}: {folder} entry '{entry}'")):
        episode = open_episode(sequence)
        episode.frame(0)  # (before the fix the file was read here)
    assert outside.resolve() not in opened


def test_a_list_file_linked_from_outside_is_refused(sequence: Path, tmp_path: Path) -> None:
    (tmp_path / "elsewhere.txt").write_text((sequence / "rgb.txt").read_text())
    (sequence / "rgb.txt").unlink()
    (sequence / "rgb.txt").symlink_to(tmp_path / "elsewhere.txt")
    with pytest.raises(FormatError, match="rgb.txt"):
        open_episode(sequence, format="tum-rgbd")


def test_quaternions_are_normalised_within_rounding_and_refused_beyond(sequence: Path) -> None:
    # Shear and reflection cannot be written as a quaternion; a scaled rotation can (norm != 1).
    rows = [line.split() for line in GROUNDTRUTH]
    rows[0][4:8] = ["0", "0", "0.7074", "0.7074"]  # norm 1.00042: rounding, normalised
    (sequence / "groundtruth.txt").write_text("\n".join(" ".join(r) for r in rows) + "\n")
    first = open_episode(sequence).frame(0).world_T_cam
    assert np.allclose(first.rotation, [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    for scaled in (["0", "0", "1.0606601717798214", "1.0606601717798214"], ["0", "0", "0", "0.99"]):
        rows[0][4:8] = scaled  # norm 1.5, then 0.99
        (sequence / "groundtruth.txt").write_text("\n".join(" ".join(r) for r in rows) + "\n")
        with pytest.raises(FormatError, match=r"groundtruth\.txt: pose at 1305031101\.995000: .*norm"):
            open_episode(sequence)


# -- faults the fuzz suite found (tests/fuzz/test_hostile_datasets.py), pinned ---------------------


def test_a_list_file_that_is_not_utf8_is_a_format_error(sequence: Path) -> None:
    """A flipped byte in ``depth.txt`` ended in a UnicodeDecodeError."""
    (sequence / "depth.txt").write_bytes(b"\x80" + (sequence / "depth.txt").read_bytes()[1:])
    with pytest.raises(FormatError, match=r"depth\.txt: not UTF-8 text"):
        open_episode(sequence)
    (sequence / "groundtruth.txt").write_bytes(b"\xff\xfe" + (sequence / "groundtruth.txt").read_bytes())
    (sequence / "depth.txt").write_text("".join(f"{t} depth/{t}.png\n" for t in DEPTH_TIMES))
    with pytest.raises(FormatError, match=r"groundtruth\.txt: not UTF-8 text"):
        open_episode(sequence)


@pytest.mark.parametrize(
    ("list_file", "value"),
    [("rgb.txt", "nan"), ("depth.txt", "inf"), ("groundtruth.txt", "nan"), ("groundtruth.txt", "-inf")],
)
def test_a_timestamp_that_is_not_finite_is_a_format_error(sequence: Path, list_file: str, value: str) -> None:
    """A NaN or infinite timestamp ended in scipy's ValueError ("data must be finite")."""
    lines = (sequence / list_file).read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if not line.startswith("#"))
    lines[first] = " ".join([value, *lines[first].split()[1:]])
    (sequence / list_file).write_text("\n".join(lines) + "\n")
    with pytest.raises(FormatError, match=f"{list_file}.*not a finite number|{list_file}:.*not finite"):
        open_episode(sequence)


def test_timestamps_near_the_float_range_do_not_overflow_the_association(sequence: Path) -> None:
    """A timestamp of 1e308 overflowed scipy's squared distance ("Encountering floating point overflow")."""
    lines = (sequence / "depth.txt").read_text().splitlines()
    lines[-1] = f"1e308 depth/{DEPTH_TIMES[-1]}.png"
    (sequence / "depth.txt").write_text("\n".join(lines) + "\n")
    assert open_episode(sequence).frame_indices == (0, 1)  # that depth frame has no partner, the others read
    first, second = associate_timestamps([1e308, -1e308, 1.0], [-1e308, 1e308, 1.01], 0.02)
    assert first.tolist() == [0, 1, 2] and second.tolist() == [1, 0, 2]
    with pytest.raises(FormatError, match="finite"):
        associate_timestamps([float("nan")], [1.0], 0.02)


def test_an_image_whose_header_pillow_refuses_with_a_value_error_is_a_format_error(sequence: Path) -> None:
    """A PNG with a zero-length IHDR chunk ended in Pillow's ValueError ("Truncated IHDR chunk")."""
    path = sequence / "depth" / f"{DEPTH_TIMES[0]}.png"
    data = path.read_bytes()
    path.write_bytes(data[:11] + b"\x00" + data[12:])  # the IHDR length's last byte
    with pytest.raises(FormatError, match="cannot read image .*Truncated IHDR chunk"):
        open_episode(sequence)
