"""OpenEQA episode histories (``data/frames/<episode_history>/``): ScanNet and HM3D conventions.

Both sources share the layout ``<stem>-rgb.png``, ``<stem>-depth.png``, ``<stem>.txt`` (4×4
camera-to-world) per frame plus ``intrinsic_color.txt`` / ``intrinsic_depth.txt``; ScanNet stems
have 6 digits, HM3D stems 5. They differ in everything else, and this reader converts each to
DESIGN §3 (``../shared/reference/benchmarks.md`` §3):

ScanNet (``openeqa-scannet``)
    Depth ``uint16`` millimetres (``depth_m = png / 1000``), 640×480; colour 1296×968 is resized
    (bilinear) to the depth size, and the camera is ``intrinsic_depth.txt`` (OpenCV pixel
    convention, so cx, cy gain 0.5 px). Poses are already OpenCV camera-to-world in a z-up
    world and are only re-orthonormalised (after a rigidity check: a scaled, sheared or
    mirrored pose is a :class:`FormatError`, as it is for HM3D). Frames whose pose is not
    finite (ScanNet writes ``-inf`` where tracking failed) are skipped with a warning.

HM3D (``openeqa-hm3d``)
    Depth ``depth_m = png · 10 / 65535``; colour and depth 1920×1080. The camera is computed
    from the horizontal field of view (90°) with square pixels, ``fx = fy = W / (2 tan 45°)``,
    principal point at the image centre: ``intrinsic_color.txt`` is *not* read, because the
    OpenEQA extractor computes its ``fy`` from a linear vfov approximation (fy ≈ 1141.7 instead
    of 960). Poses are Habitat camera-to-world matrices: OpenGL camera axes (x right, y up,
    z backward) in a y-up world. They are converted by
    ``world_T_cam = WORLD_R_HABITAT · habitat_T_glcam · diag(1, −1, −1, 1)``:
    the right factor flips the camera's y and z axes (OpenGL -> OpenCV), the left one is the
    proper rotation :data:`WORLD_R_HABITAT` taking Habitat world coordinates
    ``(x, y, z)`` to ours ``(x, −z, y)`` (a +90° turn about x). Heading: both worlds measure yaw
    counter-clockwise about their up axis, so turning left stays turning left; a Habitat camera
    with yaw θ (looking along ``(−sin θ, 0, −cos θ)``) has ``Pose.yaw == θ + π/2`` here, and a
    horizontal Habitat camera stays horizontal.

The source is taken from the folder name (``hm3d`` / ``scannet`` in it or its parent, as in
``hm3d-v0/000-hm3d-BFRyYbPCCPE``), else from the image sizes (colour larger than depth means
ScanNet), unless :attr:`OpenEQAConfig.source` names it. Times are nominal:
``time_s = stem / frame_rate_hz``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from obsgraph.core.checks import check_real
from obsgraph.core.config import config_from_dict
from obsgraph.core.errors import FormatError
from obsgraph.core.geometry import Intrinsics, Pose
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
    require_files,
    select_frames,
)

__all__ = [
    "OpenEQAConfig",
    "WORLD_R_HABITAT",
    "CV_R_GL",
    "HM3D_METRES_PER_UNIT",
    "SCANNET_METRES_PER_UNIT",
    "world_T_cam_from_habitat",
    "detect_openeqa_source",
    "is_openeqa_folder",
    "read_openeqa_episode",
]

#: Rotation taking Habitat world coordinates (y up) to ours (z up): (x, y, z) -> (x, -z, y).
WORLD_R_HABITAT = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
#: Rotation between OpenGL camera axes (x right, y up, z backward) and OpenCV ones (its own inverse).
CV_R_GL = np.diag([1.0, -1.0, -1.0])
#: HM3D depth PNGs store ``depth_m / 10 · 65535``.
HM3D_METRES_PER_UNIT = 10.0 / 65535.0
#: ScanNet depth PNGs store millimetres.
SCANNET_METRES_PER_UNIT = 0.001

_RGB_SUFFIX = "-rgb.png"


@dataclass(frozen=True, slots=True)
class OpenEQAConfig:
    """Options for reading an OpenEQA episode history.

    Attributes:
        stride: keep every ``stride``-th frame, starting with the first.
        max_frames: keep at most this many frames (after ``stride``); None keeps all.
        source: ``"hm3d"`` or ``"scannet"`` conventions, or ``"auto"`` to tell them apart from
            the folder name, then the image sizes.
        hm3d_hfov_deg: horizontal field of view of the HM3D camera, degrees.
        frame_rate_hz: nominal frame rate giving ``time_s = stem / frame_rate_hz`` (ScanNet
            streams are 30 Hz; HM3D histories carry no clock).
    """

    stride: int = 1
    max_frames: int | None = None
    source: Literal["auto", "hm3d", "scannet"] = "auto"
    hm3d_hfov_deg: float = 90.0
    frame_rate_hz: float = 30.0

    def __post_init__(self) -> None:
        check_frame_selection("OpenEQAConfig", self.stride, self.max_frames)
        check_real("OpenEQAConfig", "hm3d_hfov_deg", self.hm3d_hfov_deg, low=0, high=180, low_open=True, high_open=True)
        check_real("OpenEQAConfig", "frame_rate_hz", self.frame_rate_hz, low=0, low_open=True, finite=False)


def world_T_cam_from_habitat(habitat_T_glcam: NDArray[np.float64]) -> Pose:
    """Convert a Habitat camera-to-world matrix (OpenGL camera, y-up world) to DESIGN §3.

    Returns ``WORLD_R_HABITAT · habitat_T_glcam · diag(CV_R_GL, 1)``.
    """
    world_T_habitat = np.eye(4)
    world_T_habitat[:3, :3] = WORLD_R_HABITAT
    glcam_T_cvcam = np.eye(4)
    glcam_T_cvcam[:3, :3] = CV_R_GL
    return Pose(world_T_habitat @ np.asarray(habitat_T_glcam, dtype=np.float64) @ glcam_T_cvcam)


def _rgb_files(root: Path) -> list[Path]:
    return sorted(p for p in root.glob(f"*{_RGB_SUFFIX}") if p.is_file())


def _stem(rgb_path: Path) -> str:
    return rgb_path.name[: -len(_RGB_SUFFIX)]


def is_openeqa_folder(root: Path) -> bool:
    """Whether ``root`` has ``<stem>-rgb.png`` files with a ``<stem>.txt`` pose next to them."""
    return any((root / f"{_stem(p)}.txt").is_file() for p in _rgb_files(root))


def detect_openeqa_source(root: Path) -> Literal["hm3d", "scannet"]:
    """Tell HM3D from ScanNet: by the folder (or parent) name, else by the first frame's sizes."""
    for name in (root.resolve().name.lower(), root.resolve().parent.name.lower()):
        has_hm3d, has_scannet = "hm3d" in name, "scannet" in name
        if has_hm3d != has_scannet:
            return "hm3d" if has_hm3d else "scannet"
    rgb_files = _rgb_files(root)
    if not rgb_files:
        raise FormatError(f"{root}: no *{_RGB_SUFFIX} frames")
    rgb_path = contained_path(root, rgb_files[0].name, "OpenEQA colour file")
    depth_path = contained_path(root, f"{_stem(rgb_files[0])}-depth.png", "OpenEQA depth file")
    return "scannet" if read_image_size(rgb_path) != read_image_size(depth_path) else "hm3d"


def read_openeqa_episode(path: str | Path, config: OpenEQAConfig | dict[str, Any] | None = None) -> RecordedEpisode:
    """Open an OpenEQA episode-history folder (ScanNet or HM3D; frames are read lazily).

    Raises:
        FormatError: no frames, a non-numeric stem, a missing depth / pose / intrinsics file
            (the message names it), a malformed matrix, a pose that is not rigid (scaled,
            sheared or mirrored beyond :data:`~obsgraph.envs.recorded.episode.RECORDED_RIGID_TOL`),
            or a file that is a symbolic link leading out of the folder.
    """
    cfg = config if isinstance(config, OpenEQAConfig) else config_from_dict(OpenEQAConfig, config)
    root = Path(path)
    rgb_files = _rgb_files(root)
    if not rgb_files:
        raise FormatError(f"{root}: not an OpenEQA episode history (no *{_RGB_SUFFIX} frames)")
    stems = [_stem(p) for p in rgb_files]
    bad = [s for s in stems if not s.isdigit()]
    if bad:
        raise FormatError(f"{root}: frame names must be numbers followed by {_RGB_SUFFIX}, got {bad[0]}{_RGB_SUFFIX}")
    stem_of = {int(s): s for s in stems}
    if len(stem_of) != len(stems):
        raise FormatError(f"{root}: two frame files share a frame number (e.g. 0001 and 001)")
    pose_paths = {n: contained_path(root, f"{s}.txt", "OpenEQA pose file") for n, s in sorted(stem_of.items())}
    require_files(list(pose_paths.values()))
    candidates = drop_non_finite_poses([(n, read_matrix(p, (4, 4))) for n, p in pose_paths.items()], root)
    source = detect_openeqa_source(root) if cfg.source == "auto" else cfg.source
    frames: list[RecordedFrame] = []
    for frame_number, matrix in candidates:
        stem = stem_of[frame_number]
        source_path = pose_paths[frame_number]
        rigid = orthonormalised(matrix, source_path)
        try:
            world_T_cam = world_T_cam_from_habitat(rigid) if source == "hm3d" else Pose(rigid)
        except FormatError as exc:
            raise FormatError(f"{source_path}: {exc}") from exc
        frames.append(
            RecordedFrame(
                frame_index=frame_number,
                time_s=frame_number / cfg.frame_rate_hz,
                rgb_path=contained_path(root, f"{stem}{_RGB_SUFFIX}", "OpenEQA colour file"),
                depth_path=contained_path(root, f"{stem}-depth.png", "OpenEQA depth file"),
                instance_ids_path=None,
                world_T_cam=world_T_cam,
            )
        )
    selected = select_frames(frames, cfg.stride, cfg.max_frames)
    if not selected:
        raise FormatError(f"{root}: no frame has a finite pose")
    require_files([p for f in selected for p in (f.rgb_path, f.depth_path)])
    width, height = read_image_size(selected[0].depth_path)
    if source == "hm3d":
        intrinsics = Intrinsics.from_hfov(width, height, cfg.hm3d_hfov_deg)
        encoding = DepthEncoding(metres_per_unit=HM3D_METRES_PER_UNIT)
    else:
        k_path = contained_path(root, "intrinsic_depth.txt", "OpenEQA intrinsics file")
        intrinsics = intrinsics_from_opencv(read_matrix(k_path, (4, 4)), width, height)
        encoding = DepthEncoding(metres_per_unit=SCANNET_METRES_PER_UNIT)
    return RecordedEpisode(
        name=root.resolve().name,
        source_format=f"openeqa-{source}",
        root=root,
        intrinsics=intrinsics,
        frames=selected,
        depth_encoding=encoding,
        resize_rgb=source == "scannet",
    )
