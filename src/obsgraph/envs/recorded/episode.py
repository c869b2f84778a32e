"""The common record of a recorded RGB-D episode, whose frames are read from files on demand.

Every reader of :mod:`obsgraph.envs.recorded` converts its source format at the boundary into a
:class:`RecordedEpisode` in the conventions of DESIGN §3: intrinsics of the depth camera, poses
as ``world_T_cam`` (camera-to-world, OpenCV camera axes, z-up world where the source tells which
way is up) and a :class:`DepthEncoding` that turns the stored integers into metres. Only the
poses and file names are held in memory; :meth:`RecordedEpisode.frame` decodes one frame's
images when it is asked for, so a 600-frame episode costs a few kilobytes until it is read.

Pixel convention: the calibration files of the supported formats use OpenCV's convention (the
centre of pixel ``(u, v)`` is at ``(u, v)``), while :class:`~obsgraph.core.Intrinsics` measures
``(cx, cy)`` from the top-left pixel corner (the centre is at ``(u + 0.5, v + 0.5)``). Readers
therefore add half a pixel to the principal point they read (:func:`intrinsics_from_opencv`).
"""

from __future__ import annotations

import struct
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from PIL import Image

from obsgraph.core.checks import check_int, check_real
from obsgraph.core.errors import FormatError
from obsgraph.core.geometry import Intrinsics, Pose, check_rigid
from obsgraph.core.observation import Observation

__all__ = [
    "DepthEncoding",
    "RecordedFrame",
    "RecordedEpisode",
    "intrinsics_from_opencv",
    "read_matrix",
    "read_text_file",
    "read_image_size",
    "require_files",
    "check_frame_selection",
    "select_frames",
    "orthonormalised",
    "RECORDED_RIGID_TOL",
    "drop_non_finite_poses",
]


#: What Pillow raises for a file it cannot decode: OSError (unknown format, truncated data), and
#: ValueError, SyntaxError, EOFError or struct.error from its parsers on damaged headers and chunks.
_IMAGE_ERRORS = (OSError, ValueError, SyntaxError, EOFError, struct.error, Image.DecompressionBombError)

#: Rigidity tolerance of recorded matrix poses (7-Scenes, OpenEQA) before they are
#: re-orthonormalised: about ten times the drift of real 7-Scenes poses, far below a scale or shear.
RECORDED_RIGID_TOL = 5e-3


@dataclass(frozen=True, slots=True)
class DepthEncoding:
    """How a depth PNG stores metres: ``depth_m = stored * metres_per_unit``.

    Attributes:
        metres_per_unit: metres per stored integer step (0.001 for millimetres).
        invalid_values: stored values that mean "no depth" (decoded as 0).
    """

    metres_per_unit: float
    invalid_values: tuple[int, ...] = (0,)

    def __post_init__(self) -> None:
        check_real("DepthEncoding", "metres_per_unit", self.metres_per_unit, low=0, low_open=True, finite=False)

    def decode(self, stored: NDArray[np.integer]) -> NDArray[np.float32]:
        """``(H, W)`` stored integers -> ``(H, W)`` float32 metres, 0 where invalid."""
        depth_m = (stored.astype(np.float64) * self.metres_per_unit).astype(np.float32)
        depth_m[np.isin(stored, self.invalid_values)] = 0.0
        return depth_m


@dataclass(frozen=True, slots=True, eq=False)
class RecordedFrame:
    """Where one frame's files are and its already converted pose.

    Attributes:
        frame_index: the frame's index in its source (file number, or position in a TUM
            sequence), kept through ``stride``; becomes :attr:`Observation.frame_index`.
        time_s: capture time in seconds.
        rgb_path: colour image file.
        depth_path: 16-bit depth PNG, decoded with the episode's :class:`DepthEncoding`.
        instance_ids_path: instance-id image (16-bit PNG or int32 ``.npy``), or None.
        world_T_cam: camera-to-world pose in DESIGN §3 conventions.
    """

    frame_index: int
    time_s: float
    rgb_path: Path
    depth_path: Path
    instance_ids_path: Path | None
    world_T_cam: Pose


@dataclass(frozen=True, slots=True, eq=False)
class RecordedEpisode:
    """A recorded RGB-D episode in DESIGN §3 conventions; frames are read lazily.

    Attributes:
        name: the episode's name (its folder name).
        source_format: the layout it was read from: ``"obsgraph-episode"``, ``"openeqa-hm3d"``,
            ``"openeqa-scannet"``, ``"7scenes"`` or ``"tum-rgbd"``.
        root: the episode folder.
        intrinsics: the camera of every returned :class:`Observation` (the depth camera).
        frames: the selected frames, in capture order.
        depth_encoding: how the depth PNGs store metres.
        resize_rgb: whether colour images of another size are resized (bilinear) to the
            intrinsics' size; when False such an image is a :class:`FormatError`.
        ground_truth: the parsed ``ground_truth.json`` of an obsgraph episode (raw JSON, not
            interpreted), else None.
        metadata: the free JSON ``metadata`` object of an obsgraph episode, else None.
    """

    name: str
    source_format: str
    root: Path
    intrinsics: Intrinsics
    frames: tuple[RecordedFrame, ...]
    depth_encoding: DepthEncoding
    resize_rgb: bool = False
    ground_truth: Any | None = None
    metadata: dict[str, Any] | None = None

    def __len__(self) -> int:
        """Number of selected frames."""
        return len(self.frames)

    def __iter__(self) -> Iterator[Observation]:
        """The frames in order, each read when reached."""
        for position in range(len(self.frames)):
            yield self.frame(position)

    @property
    def frame_indices(self) -> tuple[int, ...]:
        """The :attr:`RecordedFrame.frame_index` of each selected frame, in order."""
        return tuple(f.frame_index for f in self.frames)

    @property
    def has_instance_ids(self) -> bool:
        """Whether every frame comes with ground-truth instance ids."""
        return bool(self.frames) and all(f.instance_ids_path is not None for f in self.frames)

    def find_position(self, frame_index: int) -> int | None:
        """The position (argument of :meth:`frame`) of the frame with ``frame_index``, or None."""
        for position, recorded in enumerate(self.frames):
            if recorded.frame_index == frame_index:
                return position
        return None

    def frame(self, position: int) -> Observation:
        """Read frame number ``position`` (0 ≤ position < len) from its files.

        Raises:
            IndexError: ``position`` is out of range.
            FormatError: a file is missing, unreadable or of the wrong size or kind.
        """
        if not 0 <= position < len(self.frames):
            raise IndexError(f"frame position {position} is out of range for {len(self.frames)} frames")
        recorded = self.frames[position]
        k = self.intrinsics
        depth_stored = _read_integer_image(recorded.depth_path)
        if depth_stored.shape != (k.height, k.width):
            raise FormatError(
                f"{recorded.depth_path}: depth is {depth_stored.shape[1]}x{depth_stored.shape[0]}, "
                f"the episode's camera is {k.width}x{k.height}"
            )
        instance_ids = None
        if recorded.instance_ids_path is not None:
            instance_ids = _read_instance_ids(recorded.instance_ids_path, (k.height, k.width))
        return Observation(
            rgb=_read_rgb(recorded.rgb_path, (k.width, k.height), self.resize_rgb),
            depth=self.depth_encoding.decode(depth_stored),
            world_T_cam=recorded.world_T_cam,
            intrinsics=k,
            time_s=recorded.time_s,
            frame_index=recorded.frame_index,
            instance_ids=instance_ids,
        )


def _open_image(path: Path) -> Image.Image:
    try:
        image = Image.open(path)
        image.load()
    except FileNotFoundError as exc:
        raise FormatError(f"missing frame file {path}") from exc
    except _IMAGE_ERRORS as exc:
        raise FormatError(f"cannot read image {path}: {exc}") from exc
    return image


def _read_rgb(path: Path, size_wh: tuple[int, int], resize: bool) -> NDArray[np.uint8]:
    image = _open_image(path).convert("RGB")
    if image.size != size_wh:
        if not resize:
            found, wanted = f"{image.size[0]}x{image.size[1]}", f"{size_wh[0]}x{size_wh[1]}"
            raise FormatError(f"{path}: colour image is {found}, expected {wanted}")
        image = image.resize(size_wh, Image.Resampling.BILINEAR)
    return np.asarray(image, dtype=np.uint8)


def _read_integer_image(path: Path) -> NDArray[np.integer]:
    array = np.asarray(_open_image(path))
    if array.ndim != 2 or not np.issubdtype(array.dtype, np.integer):
        raise FormatError(f"{path}: expected a single-channel integer image, got {array.dtype} {array.shape}")
    return array


def _read_instance_ids(path: Path, shape_hw: tuple[int, int]) -> NDArray[np.int32]:
    if path.suffix == ".npy":
        try:
            ids = np.load(path, allow_pickle=False)
        except FileNotFoundError as exc:
            raise FormatError(f"missing frame file {path}") from exc
        except (OSError, ValueError) as exc:
            raise FormatError(f"cannot read instance ids {path}: {exc}") from exc
        if not np.issubdtype(ids.dtype, np.integer):
            raise FormatError(f"{path}: instance ids must be integers, got {ids.dtype}")
    else:
        ids = _read_integer_image(path)
    if ids.shape != shape_hw:
        raise FormatError(f"{path}: instance ids have shape {ids.shape}, expected {shape_hw}")
    return ids.astype(np.int32)


def intrinsics_from_opencv(k: ArrayLike, width: int, height: int) -> Intrinsics:
    """Intrinsics from a 3×3 (or 4×4) OpenCV camera matrix: the principal point gains 0.5 px.

    OpenCV puts pixel centres at integer coordinates; :class:`Intrinsics` at ``+0.5``.
    """
    m = np.asarray(k, dtype=np.float64)
    if m.shape == (4, 4):
        m = m[:3, :3]
    if m.shape != (3, 3):
        raise FormatError(f"a camera matrix is 3x3 or 4x4, got shape {m.shape}")
    half_pixel = np.array([[0.0, 0.0, 0.5], [0.0, 0.0, 0.5], [0.0, 0.0, 0.0]])
    return Intrinsics.from_matrix(m + half_pixel, width, height)


def read_text_file(path: Path) -> str:
    """The text of an index or matrix file of a recorded episode, which must be UTF-8.

    Raises:
        FormatError: the file is missing, is a folder, or is not UTF-8 text (the message names it).
    """
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise FormatError(f"missing file {path}") from exc
    except (IsADirectoryError, NotADirectoryError) as exc:
        raise FormatError(f"{path} is not a file ({exc.strerror})") from exc
    except UnicodeDecodeError as exc:
        raise FormatError(f"{path}: not UTF-8 text ({exc})") from exc


def read_matrix(path: Path, shape: tuple[int, int]) -> NDArray[np.float64]:
    """Read a whitespace-separated text matrix of ``shape`` (``inf``/``nan`` are kept).

    Raises:
        FormatError: the file cannot be read (:func:`read_text_file`), is not numbers, or has
            another shape.
    """
    lines = read_text_file(path).splitlines()
    try:
        matrix = np.loadtxt(lines, dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise FormatError(f"{path}: not a numeric matrix ({exc})") from exc
    if matrix.shape != shape:
        raise FormatError(f"{path}: expected a {shape[0]}x{shape[1]} matrix, got shape {matrix.shape}")
    return matrix


def read_image_size(path: Path) -> tuple[int, int]:
    """``(width, height)`` of an image, from its header only."""
    try:
        with Image.open(path) as image:
            return image.size
    except FileNotFoundError as exc:
        raise FormatError(f"missing frame file {path}") from exc
    except _IMAGE_ERRORS as exc:
        raise FormatError(f"cannot read image {path}: {exc}") from exc


def require_files(paths: Sequence[Path]) -> None:
    """Raise :class:`FormatError` naming the first missing file (and how many are missing)."""
    missing = [p for p in paths if not p.is_file()]
    if missing:
        more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
        raise FormatError(f"missing frame file {missing[0]}{more}")


def check_frame_selection(owner: str, stride: int, max_frames: int | None) -> None:
    """Validate the ``stride`` / ``max_frames`` options every reader config has (``owner``: the
    config's class name, for the message)."""
    check_int(owner, "stride", stride, at_least=1)
    check_int(owner, "max_frames", max_frames, at_least=1, or_none=True)


def select_frames(frames: Sequence[RecordedFrame], stride: int, max_frames: int | None) -> tuple[RecordedFrame, ...]:
    """Every ``stride``-th frame, starting with the first, at most ``max_frames`` of them."""
    chosen = tuple(frames[::stride])
    return chosen if max_frames is None else chosen[:max_frames]


def orthonormalised(matrix: NDArray[np.float64], source: Path) -> NDArray[np.float64]:
    """A 4×4 rigid transform with its rotation block replaced by the nearest rotation (SVD).

    Recorded poses are often only approximately orthonormal (7-Scenes: ``|R Rᵀ − I|`` up to
    4e-4, ``|det R − 1|`` up to 5.4e-4); composing many of them amplifies that. The matrix is
    first checked with :func:`~obsgraph.core.geometry.check_rigid` within
    :data:`RECORDED_RIGID_TOL`, so a scaled, sheared or mirrored pose is refused rather than
    silently replaced by some rotation.

    Raises:
        FormatError: the matrix is not rigid within :data:`RECORDED_RIGID_TOL` (named by ``source``).
    """
    matrix = check_rigid(matrix, str(source), tol=RECORDED_RIGID_TOL)
    u, _, vt = np.linalg.svd(matrix[:3, :3])
    rotation = u @ vt
    result = matrix.copy()
    result[:3, :3] = rotation
    return result


def drop_non_finite_poses(
    candidates: Sequence[tuple[int, NDArray[np.float64]]], source: Path
) -> list[tuple[int, NDArray[np.float64]]]:
    """Keep ``(frame_index, matrix)`` pairs whose matrix is finite; warn about the others.

    ScanNet marks frames without tracking by poses full of ``-inf``.
    """
    kept = [(index, m) for index, m in candidates if np.all(np.isfinite(m))]
    skipped = [index for index, m in candidates if not np.all(np.isfinite(m))]
    if skipped:
        shown = ", ".join(str(i) for i in skipped[:10]) + (", ..." if len(skipped) > 10 else "")
        warnings.warn(f"{source}: skipping {len(skipped)} frame(s) with non-finite poses: {shown}", stacklevel=3)
    return kept
