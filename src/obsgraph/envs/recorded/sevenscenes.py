"""Microsoft 7-Scenes sequences (``frame-NNNNNN.color.{jpg,png}`` / ``.depth.png`` / ``.pose.txt``).

Layout: the frame files lie in the sequence folder itself (``seq-01/`` of the original dataset)
or in its ``frames/`` subfolder (``../shared/data/real/7scenes-redkitchen``);
``camera-intrinsics.txt`` (3×3 K) and ``gravity-direction.txt`` (a 3-vector) are looked up
next to the frames, then in the folder given.

Conversion to DESIGN §3:

- Depth is ``uint16`` millimetres; 0 and 65535 mean invalid.
- The camera is the *depth* camera: K from ``camera-intrinsics.txt`` (OpenCV pixel convention,
  so cx, cy gain 0.5 px), or 7-Scenes' published fx = fy = 585, (cx, cy) = (320, 240) when the
  file is absent. The colour camera is neither registered nor calibrated to the depth camera;
  the colour image (also 640×480) is returned as it is, so colour lands a few pixels off the
  depth, mostly at edges.
- Poses are camera-to-world with OpenCV camera axes; their rotations are only approximately
  orthonormal and are re-orthonormalised (SVD) once they pass a rigidity check within
  :data:`~obsgraph.envs.recorded.episode.RECORDED_RIGID_TOL` (a scaled, sheared or mirrored
  pose is a :class:`FormatError`).
- World frame: 7-Scenes' world is the tracker's (roughly the first camera, y pointing down),
  not z-up. The whole sequence is rotated by the minimal rotation ``R`` that takes the world's
  gravity direction ``g`` (``gravity-direction.txt``, or :attr:`SevenScenesConfig.gravity_world`)
  to ``(0, 0, −1)``: ``world_T_cam = [R 0; 0 1] · source_T_cam``. The origin stays where it
  was, so the floor is *not* at z = 0. Without a gravity direction the reader refuses
  (:class:`FormatError`) unless ``align_gravity=False``, which keeps the source world as is.
- Times are nominal: ``time_s = frame number / frame_rate_hz`` (Kinect v1: 30 Hz).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from obsgraph.core.checks import check_real
from obsgraph.core.config import config_from_dict
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.geometry import Pose
from obsgraph.core.paths import contained_path
from obsgraph.envs.recorded.episode import (
    DepthEncoding,
    RecordedEpisode,
    RecordedFrame,
    check_frame_selection,
    drop_non_finite_poses,
    intrinsics_from_opencv,
    orthonormalised,
    read_image_size,
    read_matrix,
    read_text_file,
    require_files,
    select_frames,
)

__all__ = [
    "SevenScenesConfig",
    "SEVEN_SCENES_DEPTH_K",
    "frames_folder",
    "world_R_source_from_gravity",
    "read_7scenes_episode",
]

#: 7-Scenes' published depth-camera matrix (OpenCV pixel convention), used without a K file.
SEVEN_SCENES_DEPTH_K = np.array([[585.0, 0.0, 320.0], [0.0, 585.0, 240.0], [0.0, 0.0, 1.0]])
#: Stored depth values that mean "no depth".
_INVALID_DEPTH = (0, 65535)
_POSE_NAME = re.compile(r"^frame-(\d+)\.pose\.txt$")


@dataclass(frozen=True, slots=True)
class SevenScenesConfig:
    """Options for reading a 7-Scenes sequence.

    Attributes:
        stride: keep every ``stride``-th frame, starting with the first.
        max_frames: keep at most this many frames (after ``stride``); None keeps all.
        align_gravity: rotate the world so that gravity points along −z (DESIGN §3).
        gravity_world: the gravity direction in the source world (any length); None reads
            ``gravity-direction.txt``.
        frame_rate_hz: nominal frame rate giving ``time_s = frame number / frame_rate_hz``.
    """

    stride: int = 1
    max_frames: int | None = None
    align_gravity: bool = True
    gravity_world: tuple[float, float, float] | None = None
    frame_rate_hz: float = 30.0

    def __post_init__(self) -> None:
        check_frame_selection("SevenScenesConfig", self.stride, self.max_frames)
        if self.gravity_world is not None and not np.linalg.norm(self.gravity_world) > 1e-9:
            raise ConfigError(f"gravity_world must be a non-zero vector, got {self.gravity_world}")
        check_real("SevenScenesConfig", "frame_rate_hz", self.frame_rate_hz, low=0, low_open=True, finite=False)


def _has_pose_files(folder: Path) -> bool:
    return folder.is_dir() and any(_POSE_NAME.match(p.name) for p in folder.glob("frame-*.pose.txt"))


def frames_folder(root: Path) -> Path | None:
    """The folder holding ``frame-*.pose.txt`` files: ``root`` or ``root/frames``, else None.

    Raises:
        FormatError: ``root`` has no pose files and ``root/frames`` is a symbolic link leading out
            of ``root`` (it is not listed).
    """
    if _has_pose_files(root):
        return root
    frames = contained_path(root, "frames", "7-Scenes frames folder")
    return frames if _has_pose_files(frames) else None


def world_R_source_from_gravity(gravity_source: ArrayLike) -> NDArray[np.float64]:
    """The minimal 3×3 rotation taking the gravity direction ``gravity_source`` to ``(0, 0, −1)``.

    Minimal: the rotation axis is perpendicular to both, so headings change as little as
    possible; gravity already along +z gives a half turn about x.
    """
    g = np.asarray(gravity_source, dtype=np.float64)
    norm = np.linalg.norm(g) if g.shape == (3,) else 0.0
    if not (np.isfinite(norm) and norm > 1e-9):
        raise FormatError(f"a gravity direction is a non-zero 3-vector, got {g}")
    rotation, _ = Rotation.align_vectors([[0.0, 0.0, -1.0]], [g / norm])
    return rotation.as_matrix()


def _find_file(root: Path, name: str, folders: tuple[Path, ...]) -> Path | None:
    for folder in folders:
        candidate = contained_path(root, folder.relative_to(root) / name, "7-Scenes file")
        if candidate.is_file():
            return candidate
    return None


def _read_gravity(path: Path) -> NDArray[np.float64]:
    lines = read_text_file(path).splitlines()
    try:
        values = np.loadtxt(lines, dtype=np.float64).reshape(-1)
    except ValueError as exc:
        raise FormatError(f"{path}: not a numeric vector ({exc})") from exc
    if values.shape != (3,):
        raise FormatError(f"{path}: expected 3 numbers, got {values.size}")
    return values


def read_7scenes_episode(path: str | Path, config: SevenScenesConfig | dict[str, Any] | None = None) -> RecordedEpisode:
    """Open a 7-Scenes sequence folder, rotated to a z-up world (frames are read lazily).

    Raises:
        FormatError: no ``frame-*.pose.txt``, two of them for one frame number, a missing
            colour/depth file (named), a malformed pose or one that is not rigid (scaled, sheared
            or mirrored beyond :data:`~obsgraph.envs.recorded.episode.RECORDED_RIGID_TOL`), a
            file or the ``frames/`` folder that is a symbolic link leading out of the folder, a
            text file that is not UTF-8, or no gravity direction while ``align_gravity`` is True.
    """
    cfg = config if isinstance(config, SevenScenesConfig) else config_from_dict(SevenScenesConfig, config)
    root = Path(path)
    folder = frames_folder(root)
    if folder is None:
        raise FormatError(f"{root}: not a 7-Scenes sequence (no frame-NNNNNN.pose.txt here or in frames/)")
    lookup = (folder, root)
    world_T_source = np.eye(4)
    if cfg.align_gravity:
        if cfg.gravity_world is not None:
            gravity = np.asarray(cfg.gravity_world, dtype=np.float64)
        else:
            gravity_path = _find_file(root, "gravity-direction.txt", lookup)
            if gravity_path is None:
                raise FormatError(
                    f"{root}: no gravity-direction.txt to make the world z-up; pass gravity_world=(gx, gy, gz) "
                    "or align_gravity=False to keep the source world"
                )
            gravity = _read_gravity(gravity_path)
        world_T_source[:3, :3] = world_R_source_from_gravity(gravity)
    prefix = folder.relative_to(root)
    numbered = sorted((int(m.group(1)), p.name) for p in folder.iterdir() if (m := _POSE_NAME.match(p.name)))
    pose_paths = {number: contained_path(root, prefix / name, "7-Scenes pose file") for number, name in numbered}
    if len(pose_paths) != len(numbered):
        twice = next(a for a, b in zip(numbered, numbered[1:]) if a[0] == b[0])
        raise FormatError(f"{folder}: two pose files share frame number {twice[0]} (e.g. frame-0 and frame-000000)")
    candidates = drop_non_finite_poses([(n, read_matrix(p, (4, 4))) for n, p in pose_paths.items()], folder)
    frames: list[RecordedFrame] = []
    for frame_number, matrix in candidates:
        pose_path = pose_paths[frame_number]
        stem = pose_path.with_name(pose_path.name.removesuffix(".pose.txt"))
        rigid = orthonormalised(matrix, pose_path)
        try:
            world_T_cam = Pose(world_T_source @ rigid)
        except FormatError as exc:
            raise FormatError(f"{pose_path}: {exc}") from exc
        jpg = contained_path(root, prefix / f"{stem.name}.color.jpg", f"{pose_path}: colour")
        png = contained_path(root, prefix / f"{stem.name}.color.png", f"{pose_path}: colour")
        frames.append(
            RecordedFrame(
                frame_index=frame_number,
                time_s=frame_number / cfg.frame_rate_hz,
                rgb_path=jpg if jpg.is_file() else png,
                depth_path=contained_path(root, prefix / f"{stem.name}.depth.png", f"{pose_path}: depth"),
                instance_ids_path=None,
                world_T_cam=world_T_cam,
            )
        )
    selected = select_frames(frames, cfg.stride, cfg.max_frames)
    if not selected:
        raise FormatError(f"{folder}: no frame has a finite pose")
    require_files([p for f in selected for p in (f.rgb_path, f.depth_path)])
    width, height = read_image_size(selected[0].depth_path)
    k_path = _find_file(root, "camera-intrinsics.txt", lookup)
    k = SEVEN_SCENES_DEPTH_K if k_path is None else read_matrix(k_path, (3, 3))
    intrinsics = intrinsics_from_opencv(k, width, height)
    return RecordedEpisode(
        name=root.resolve().name,
        source_format="7scenes",
        root=root,
        intrinsics=intrinsics,
        frames=selected,
        depth_encoding=DepthEncoding(metres_per_unit=0.001, invalid_values=_INVALID_DEPTH),
        resize_rgb=False,
    )
