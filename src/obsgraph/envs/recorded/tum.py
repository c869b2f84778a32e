"""TUM RGB-D sequences (``rgb.txt``, ``depth.txt``, ``groundtruth.txt`` plus ``rgb/``, ``depth/``).

``rgb.txt`` and ``depth.txt`` list ``timestamp filename`` per line, ``groundtruth.txt``
``timestamp tx ty tz qx qy qz qw`` (``#`` starts a comment). The three streams have their own
clocks; they are associated as TUM's ``associate.py`` does: all pairs closer than
``max_time_difference_s`` (default 0.02 s), matched greedily one-to-one in order of increasing
time difference. Colour is matched with depth, then the matched colour times with the poses;
frames without a partner are dropped.

Conversion to DESIGN §3:

- Depth is ``uint16`` with ``depth_scale`` steps per metre (5000 in the TUM sequences), 0 = no
  depth. The depth images are already registered to the colour camera.
- Poses are camera-to-world of the colour camera's optical centre, OpenCV camera axes (x right,
  y down, z forward), so they are used as they are. The world frame is the motion-capture
  system's, **which is not necessarily z-up**; it is left unchanged. Quaternions are normalised
  when their norm is 1 within 1e-3 (rounding in the text file) and refused otherwise.
- File names in ``rgb.txt`` / ``depth.txt`` must be relative and stay inside the sequence folder
  (:func:`~obsgraph.core.paths.contained_path`), and so must the list files themselves.
- Camera: ``camera="auto"`` takes the ``freiburg3`` calibration when the folder name says
  ``freiburg3`` (those images are undistorted) and ROS' default Kinect parameters otherwise,
  which TUM recommends for the pre-registered depth of freiburg1/2 since undistorting it is
  not trivial. The presets are in the OpenCV pixel convention, so cx, cy gain 0.5 px.
- Frame indices count the associated frames from 0 (kept through ``stride``); ``time_s`` is
  the colour timestamp (seconds since 1970).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from obsgraph.core.checks import check_real
from obsgraph.core.config import config_from_dict
from obsgraph.core.errors import FormatError
from obsgraph.core.geometry import Pose, normalised_quaternion
from obsgraph.core.paths import contained_path
from obsgraph.envs.recorded.episode import (
    DepthEncoding,
    RecordedEpisode,
    RecordedFrame,
    check_frame_selection,
    intrinsics_from_opencv,
    read_image_size,
    read_text_file,
    require_files,
    select_frames,
)

__all__ = [
    "TumConfig",
    "TUM_CAMERAS_FX_FY_CX_CY",
    "TUM_LIST_FILES",
    "associate_timestamps",
    "is_tum_folder",
    "read_tum_rgbd_episode",
]

#: Pinhole presets ``(fx, fy, cx, cy)`` in pixels, OpenCV pixel convention, for 640×480 images
#: (from the TUM RGB-D "file formats" page); images of another size get them scaled.
TUM_CAMERAS_FX_FY_CX_CY: dict[str, tuple[float, float, float, float]] = {
    "ros_default": (525.0, 525.0, 319.5, 239.5),
    "freiburg1": (517.3, 516.5, 318.6, 255.3),
    "freiburg2": (520.9, 521.0, 325.1, 249.7),
    "freiburg3": (535.4, 539.2, 320.1, 247.6),
}
#: The image size the presets are calibrated for; other sizes scale them.
_PRESET_SIZE_WH = (640, 480)
#: The three list files that make a folder a TUM RGB-D sequence.
TUM_LIST_FILES = ("rgb.txt", "depth.txt", "groundtruth.txt")


@dataclass(frozen=True, slots=True)
class TumConfig:
    """Options for reading a TUM RGB-D sequence.

    Attributes:
        stride: keep every ``stride``-th associated frame, starting with the first.
        max_frames: keep at most this many frames (after ``stride``); None keeps all.
        depth_scale: stored depth steps per metre (``depth_m = png / depth_scale``).
        max_time_difference_s: the largest time difference of an associated pair, seconds.
        camera: a key of :data:`TUM_CAMERAS_FX_FY_CX_CY`, or ``"auto"`` (see the module notes).
        intrinsics_fx_fy_cx_cy: explicit ``(fx, fy, cx, cy)`` in pixels (OpenCV pixel
            convention), overriding ``camera``.
    """

    stride: int = 1
    max_frames: int | None = None
    depth_scale: float = 5000.0
    max_time_difference_s: float = 0.02
    camera: Literal["auto", "ros_default", "freiburg1", "freiburg2", "freiburg3"] = "auto"
    intrinsics_fx_fy_cx_cy: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        check_frame_selection("TumConfig", self.stride, self.max_frames)
        for name in ("depth_scale", "max_time_difference_s"):
            check_real("TumConfig", name, getattr(self, name), low=0, low_open=True, finite=False)


def _camera_matrix(fx_fy_cx_cy: tuple[float, float, float, float]) -> NDArray[np.float64]:
    fx, fy, cx, cy = fx_fy_cx_cy
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def is_tum_folder(root: Path) -> bool:
    """Whether ``root`` has TUM's ``rgb.txt``, ``depth.txt`` and ``groundtruth.txt``."""
    return all((root / name).is_file() for name in TUM_LIST_FILES)


def associate_timestamps(
    first_s: ArrayLike, second_s: ArrayLike, max_difference_s: float
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Match two timestamp lists one-to-one as TUM's ``associate.py`` does.

    All pairs with ``|first − second| < max_difference_s`` are taken in increasing difference
    (ties by index) and kept when neither timestamp is matched yet.

    Returns:
        ``(first_indices, second_indices)``, equal-length index arrays sorted by the first.

    Raises:
        FormatError: a timestamp is not finite.
    """
    a = np.asarray(first_s, dtype=np.float64).reshape(-1)
    b = np.asarray(second_s, dtype=np.float64).reshape(-1)
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise FormatError("timestamps must be finite numbers")
    if a.size == 0 or b.size == 0:
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    # Candidate pairs from a sorted window (twice the limit wide, so rounding of a ± limit drops
    # none), then the exact test. No squared distances: timestamps near the float range (1e308)
    # cannot overflow.
    b_order = np.argsort(b, kind="stable")
    b_sorted = b[b_order]
    with np.errstate(over="ignore"):
        low = np.searchsorted(b_sorted, a - 2.0 * max_difference_s, side="left")
        high = np.searchsorted(b_sorted, a + 2.0 * max_difference_s, side="right")
    counts = high - low
    i = np.repeat(np.arange(a.size), counts)
    j = b_order[np.repeat(low, counts) + np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)]
    v = np.abs(a[i] - b[j])
    close = v < max_difference_s
    pairs = {"i": i[close], "j": j[close], "v": v[close]}
    order = np.lexsort((pairs["j"], pairs["i"], pairs["v"]))
    used_a = np.zeros(a.size, dtype=bool)
    used_b = np.zeros(b.size, dtype=bool)
    matched: list[tuple[int, int]] = []
    for i, j in zip(pairs["i"][order].tolist(), pairs["j"][order].tolist()):
        if not (used_a[i] or used_b[j]):
            used_a[i] = used_b[j] = True
            matched.append((i, j))
    matched.sort()
    first = np.array([i for i, _ in matched], dtype=np.intp)
    second = np.array([j for _, j in matched], dtype=np.intp)
    return first, second


def _read_list(path: Path) -> tuple[NDArray[np.float64], list[str]]:
    times: list[float] = []
    names: list[str] = []
    for number, line in enumerate(read_text_file(path).splitlines(), start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        fields = text.split()
        try:
            if len(fields) != 2:
                raise ValueError(f"{len(fields)} fields")
            time_s = float(fields[0])
            if not math.isfinite(time_s):
                raise ValueError("the timestamp is not finite")
            times.append(time_s)
        except ValueError as exc:
            raise FormatError(f"{path}:{number}: expected 'timestamp filename', got {text!r} ({exc})") from exc
        names.append(fields[1])
    return np.array(times, dtype=np.float64), names


def _read_groundtruth(path: Path) -> NDArray[np.float64]:
    lines = read_text_file(path).splitlines()
    try:
        table = np.loadtxt(lines, dtype=np.float64, comments="#", ndmin=2)
    except ValueError as exc:
        raise FormatError(f"{path}: expected lines 'timestamp tx ty tz qx qy qz qw' ({exc})") from exc
    if table.size and table.shape[1] != 8:
        raise FormatError(f"{path}: expected 8 columns 'timestamp tx ty tz qx qy qz qw', got {table.shape[1]}")
    table = table.reshape(-1, 8)
    bad = ~np.isfinite(table[:, 0])
    if bad.any():
        raise FormatError(
            f"{path}: the timestamp of pose {int(np.argmax(bad)) + 1} is {table[bad][0, 0]}, not a finite number"
        )
    return table


def read_tum_rgbd_episode(path: str | Path, config: TumConfig | dict[str, Any] | None = None) -> RecordedEpisode:
    """Open a TUM RGB-D sequence folder (frames are read lazily).

    Raises:
        FormatError: a list file is missing, malformed or not UTF-8, a timestamp is not a
            finite number, a listed file name is absolute or leaves the folder (also through a
            symbolic link), a quaternion's norm is not 1 within
            :data:`~obsgraph.core.geometry.QUATERNION_NORM_TOL`, no frame has colour, depth and
            pose within ``max_time_difference_s``, or a listed image is missing (named).
    """
    cfg = config if isinstance(config, TumConfig) else config_from_dict(TumConfig, config)
    root = Path(path)
    list_paths = {name: contained_path(root, name, "TUM list file") for name in TUM_LIST_FILES}
    require_files(list(list_paths.values()))
    rgb_times, rgb_names = _read_list(list_paths["rgb.txt"])
    depth_times, depth_names = _read_list(list_paths["depth.txt"])
    groundtruth = _read_groundtruth(list_paths["groundtruth.txt"])
    rgb_index, depth_index = associate_timestamps(rgb_times, depth_times, cfg.max_time_difference_s)
    matched, pose_index = associate_timestamps(rgb_times[rgb_index], groundtruth[:, 0], cfg.max_time_difference_s)
    rgb_index, depth_index = rgb_index[matched], depth_index[matched]
    if rgb_index.size == 0:
        raise FormatError(f"{root}: no frame has colour, depth and pose within {cfg.max_time_difference_s} s")
    frames: list[RecordedFrame] = []
    for frame_index, (i, j, p) in enumerate(zip(rgb_index.tolist(), depth_index.tolist(), pose_index.tolist())):
        row = groundtruth[p]
        what = f"{list_paths['groundtruth.txt']}: pose at {row[0]:.6f}"
        world_T_cam = Pose.from_quaternion(row[1:4], normalised_quaternion(row[4:8], what))
        frames.append(
            RecordedFrame(
                frame_index=frame_index,
                time_s=float(rgb_times[i]),
                rgb_path=contained_path(root, rgb_names[i], f"{list_paths['rgb.txt']}: rgb"),
                depth_path=contained_path(root, depth_names[j], f"{list_paths['depth.txt']}: depth"),
                instance_ids_path=None,
                world_T_cam=world_T_cam,
            )
        )
    selected = select_frames(frames, cfg.stride, cfg.max_frames)
    require_files([p for f in selected for p in (f.rgb_path, f.depth_path)])
    width, height = read_image_size(selected[0].depth_path)
    if cfg.intrinsics_fx_fy_cx_cy is not None:
        intrinsics = intrinsics_from_opencv(_camera_matrix(cfg.intrinsics_fx_fy_cx_cy), width, height)
    else:
        camera = cfg.camera
        if camera == "auto":
            camera = "freiburg3" if "freiburg3" in root.resolve().name.lower() else "ros_default"
        preset = intrinsics_from_opencv(_camera_matrix(TUM_CAMERAS_FX_FY_CX_CY[camera]), *_PRESET_SIZE_WH)
        intrinsics = preset.scaled(width, height)
    return RecordedEpisode(
        name=root.resolve().name,
        source_format="tum-rgbd",
        root=root,
        intrinsics=intrinsics,
        frames=selected,
        depth_encoding=DepthEncoding(metres_per_unit=1.0 / cfg.depth_scale),
        resize_rgb=False,
    )
