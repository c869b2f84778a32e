"""Our own episode folder (``"obsgraph-episode"``, version 1): :class:`EpisodeWriter` and reader.

Layout::

    <episode>/
      episode.json              the index, written last and atomically (see below)
      ground_truth.json         optional: any JSON document, stored verbatim, never interpreted
      frames/000000-rgb.png     8-bit RGB, lossless
      frames/000000-depth.png   16-bit depth in millimetres, 0 = invalid
      frames/000000-ids.png     optional 16-bit instance ids (0 = none), or
      frames/000000-ids.npy     int32 instance ids when a frame has an id outside 0..65535

``episode.json`` is ``{"format": "obsgraph-episode", "version": 1, "intrinsics": {"fx", "fy",
"cx", "cy", "width", "height"}, "frames": [{"index", "time_s", "rgb", "depth", "instance_ids",
"world_T_cam"}], "metadata": {...}}`` with paths relative to the folder, ``instance_ids`` null
when a frame has none, ``world_T_cam`` the 4×4 camera-to-world matrix (DESIGN §3: OpenCV camera,
z-up world) and ``metadata`` free JSON. The intrinsics are stored exactly as
:class:`~obsgraph.core.Intrinsics` holds them (principal point from the pixel corner, no
half-pixel shift), in the :data:`~obsgraph.core.geometry.IntrinsicsDocument` that saved graphs
use too. Floats are written with Python's shortest round-trip repr, so poses, times
and intrinsics come back bit for bit.

Depth quantisation: metres are rounded to the nearest millimetre (error ≤ 0.5 mm) and stored
as uint16, so the range is 0.001 m to 65.535 m. Invalid depth (0, NaN, negative) is stored as 0;
depth beyond 65.535 m cannot be stored, is written as 0 (invalid), and the writer warns once.

Instance ids are lossless either way: a frame whose ids all lie in 0..65535 gets a 16-bit PNG;
any other frame gets an int32 ``.npy`` file. The reader picks the decoder by the file suffix.

Crash safety: frames are written as they are added, ``ground_truth.json`` and then
``episode.json`` at :meth:`EpisodeWriter.close`, each to a temporary file that is renamed over
the final name, so a killed writer never leaves a half-written JSON file. A folder without
``episode.json`` is not an episode.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import warnings
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from PIL import Image
from pydantic import BaseModel, ConfigDict, ValidationError

from obsgraph.core.config import config_from_dict
from obsgraph.core.errors import FormatError
from obsgraph.core.geometry import Intrinsics, IntrinsicsDocument, Pose, check_rigid
from obsgraph.core.observation import Observation
from obsgraph.core.paths import contained_path
from obsgraph.envs.recorded.episode import (
    DepthEncoding,
    RecordedEpisode,
    RecordedFrame,
    check_frame_selection,
    read_text_file,
    require_files,
    select_frames,
)

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "EPISODE_FILE",
    "GROUND_TRUTH_FILE",
    "MAX_DEPTH_M",
    "ObsGraphEpisodeConfig",
    "EpisodeWriter",
    "read_obsgraph_episode",
]

#: The ``format`` field of ``episode.json``.
FORMAT_NAME = "obsgraph-episode"
#: The ``version`` this module writes and reads.
FORMAT_VERSION = 1
#: The index file; its presence marks a complete episode.
EPISODE_FILE = "episode.json"
#: The optional ground-truth document.
GROUND_TRUTH_FILE = "ground_truth.json"
#: The folder holding the frame images.
FRAMES_DIR = "frames"
#: Metres per stored depth unit (millimetres).
DEPTH_METRES_PER_UNIT = 0.001
#: The deepest storable depth (uint16 millimetres).
MAX_DEPTH_M = 65.535

_UINT16_MAX = 65535
#: zlib level of the written PNGs: 1 writes about 3x faster than the default 6 for ~7 % more bytes.
_PNG_COMPRESS_LEVEL = 1


@dataclass(frozen=True, slots=True)
class ObsGraphEpisodeConfig:
    """Options for reading an obsgraph episode.

    Attributes:
        stride: keep every ``stride``-th frame, starting with the first.
        max_frames: keep at most this many frames (after ``stride``); None keeps all.
    """

    stride: int = 1
    max_frames: int | None = None

    def __post_init__(self) -> None:
        check_frame_selection("ObsGraphEpisodeConfig", self.stride, self.max_frames)


class _FrameDocument(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)
    index: int
    time_s: float
    rgb: str
    depth: str
    instance_ids: str | None
    world_T_cam: list[list[float]]


class _EpisodeDocument(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)
    format: Literal["obsgraph-episode"]
    version: Literal[1]
    intrinsics: IntrinsicsDocument
    frames: list[_FrameDocument]
    metadata: dict[str, Any]


def _json_text(document: Any, what: str) -> str:
    try:
        return json.dumps(document, indent=1, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise FormatError(f"{what} is not a JSON document: {exc}") from exc


def _atomic_write_text(path: Path, text: str) -> None:
    temporary = path.with_name(path.name + ".tmp")
    with open(temporary, "w", encoding="utf-8") as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(temporary, path)


def _encode_depth_mm(depth_m: NDArray[np.float32]) -> tuple[NDArray[np.uint16], int]:
    """Depth in metres -> uint16 millimetres, and the number of valid pixels beyond range."""
    depth_mm = np.rint(np.asarray(depth_m, dtype=np.float64) / DEPTH_METRES_PER_UNIT)
    valid = np.isfinite(depth_mm) & (depth_mm > 0)
    too_deep = valid & (depth_mm > _UINT16_MAX)
    stored = np.where(valid & ~too_deep, depth_mm, 0.0).astype(np.uint16)
    return stored, int(too_deep.sum())


class EpisodeWriter:
    """Write observations into an obsgraph episode folder, one frame at a time.

    >>> import tempfile
    >>> k = Intrinsics.from_hfov(8, 6, 90.0)
    >>> obs = Observation(np.zeros((6, 8, 3), np.uint8), np.ones((6, 8), np.float32), Pose.identity(), k)
    >>> with EpisodeWriter(Path(tempfile.mkdtemp()) / "ep", k) as writer:
    ...     writer.add(obs)
    >>> len(writer)
    1

    Args:
        path: the episode folder (created, with parents).
        intrinsics: the camera every added observation must have.
        metadata: free JSON object stored in ``episode.json`` (e.g. house seed, renderer).
        ground_truth: any JSON document, stored verbatim as ``ground_truth.json``.
        overwrite: replace an existing episode at ``path`` (its ``episode.json``,
            ``ground_truth.json`` and ``frames/`` are deleted now; other files are kept).

    Raises:
        FormatError: ``path`` already holds an episode and ``overwrite`` is False, or
            ``metadata`` / ``ground_truth`` is not JSON.
    """

    def __init__(
        self,
        path: str | Path,
        intrinsics: Intrinsics,
        *,
        metadata: dict[str, Any] | None = None,
        ground_truth: Any | None = None,
        overwrite: bool = False,
    ) -> None:
        self._root = Path(path)
        if metadata is not None and not isinstance(metadata, dict):
            raise FormatError(f"metadata must be a JSON object (dict), got {type(metadata).__name__}")
        self._metadata: dict[str, Any] = json.loads(_json_text(metadata or {}, "metadata"))
        self._ground_truth_text = None if ground_truth is None else _json_text(ground_truth, "ground_truth")
        ours = [self._root / name for name in (EPISODE_FILE, GROUND_TRUTH_FILE, FRAMES_DIR)]
        existing = [p for p in ours if p.exists()]
        if existing and not overwrite:
            names = ", ".join(p.name for p in existing)
            raise FormatError(f"{self._root} already holds an episode ({names}); pass overwrite=True to replace it")
        for p in existing:
            if p.is_dir():
                shutil.rmtree(p)
            else:
                p.unlink()
        (self._root / FRAMES_DIR).mkdir(parents=True)
        self._intrinsics = intrinsics
        self._frames: list[dict[str, Any]] = []
        self._indices: set[int] = set()
        self._warned_depth_range = False
        self._closed = False

    @property
    def path(self) -> Path:
        """The episode folder."""
        return self._root

    def __len__(self) -> int:
        """Number of frames added so far."""
        return len(self._frames)

    def add(self, observation: Observation) -> None:
        """Write one frame's images now and remember its entry for ``episode.json``.

        Raises:
            FormatError: the writer is closed, the observation's camera differs from the
                episode's, its ``frame_index`` was already added, or its ``time_s`` is not finite.
        """
        if self._closed:
            raise FormatError(f"the writer of {self._root} is closed")
        if observation.intrinsics != self._intrinsics:
            raise FormatError(
                f"frame {observation.frame_index} has intrinsics {observation.intrinsics}, "
                f"the episode has {self._intrinsics}"
            )
        if observation.frame_index in self._indices:
            raise FormatError(f"frame index {observation.frame_index} was already added to {self._root}")
        if not math.isfinite(observation.time_s):
            raise FormatError(f"frame {observation.frame_index}: time_s must be finite, got {observation.time_s}")
        stem = f"{FRAMES_DIR}/{len(self._frames):06d}"
        rgb_name, depth_name = f"{stem}-rgb.png", f"{stem}-depth.png"
        Image.fromarray(observation.rgb).save(self._root / rgb_name, compress_level=_PNG_COMPRESS_LEVEL)
        depth_mm, too_deep = _encode_depth_mm(observation.depth)
        if too_deep and not self._warned_depth_range:
            warnings.warn(
                f"{self._root}: depth beyond {MAX_DEPTH_M} m is stored as invalid "
                f"({too_deep} px in frame {observation.frame_index})",
                stacklevel=2,
            )
            self._warned_depth_range = True
        Image.fromarray(depth_mm).save(self._root / depth_name, compress_level=_PNG_COMPRESS_LEVEL)
        ids_name = None
        if observation.instance_ids is not None:
            ids = observation.instance_ids
            if ids.min() >= 0 and ids.max() <= _UINT16_MAX:
                ids_name = f"{stem}-ids.png"
                Image.fromarray(ids.astype(np.uint16)).save(self._root / ids_name, compress_level=_PNG_COMPRESS_LEVEL)
            else:
                ids_name = f"{stem}-ids.npy"
                np.save(self._root / ids_name, ids.astype(np.int32), allow_pickle=False)
        self._frames.append(
            {
                "index": int(observation.frame_index),
                "time_s": float(observation.time_s),
                "rgb": rgb_name,
                "depth": depth_name,
                "instance_ids": ids_name,
                "world_T_cam": observation.world_T_cam.to_list(),
            }
        )
        self._indices.add(observation.frame_index)

    def close(self) -> Path:
        """Write ``ground_truth.json`` and ``episode.json`` atomically; return the folder.

        Closing twice is harmless.
        """
        if not self._closed:
            if self._ground_truth_text is not None:
                _atomic_write_text(self._root / GROUND_TRUTH_FILE, self._ground_truth_text)
            document = {
                "format": FORMAT_NAME,
                "version": FORMAT_VERSION,
                "intrinsics": self._intrinsics.to_dict(),
                "frames": self._frames,
                "metadata": self._metadata,
            }
            _atomic_write_text(self._root / EPISODE_FILE, _json_text(document, "episode"))
            self._closed = True
        return self._root

    def __enter__(self) -> EpisodeWriter:
        """The writer itself; leaving the block closes it (see :meth:`__exit__`)."""
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, traceback: TracebackType | None
    ) -> None:
        """Close on success; after an exception leave the folder without ``episode.json``."""
        if exc_type is None:
            self.close()
        else:
            self._closed = True


def _parse_document(path: Path) -> _EpisodeDocument:
    if not path.exists():
        raise FormatError(f"{path.parent} is not an obsgraph episode: {EPISODE_FILE} is missing")
    text = read_text_file(path)
    try:
        raw = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:  # RecursionError: nested too deep
        raise FormatError(f"{path}: truncated or malformed JSON ({exc})") from exc
    if not isinstance(raw, dict) or raw.get("format") != FORMAT_NAME:
        found = raw.get("format") if isinstance(raw, dict) else type(raw).__name__
        raise FormatError(f"{path}: not an {FORMAT_NAME} document (format is {found!r})")
    if raw.get("version") != FORMAT_VERSION:
        raise FormatError(
            f"{path}: version {raw.get('version')!r} is not supported (this reader reads version {FORMAT_VERSION})"
        )
    try:
        return _EpisodeDocument.model_validate(raw)
    except ValidationError as exc:
        raise FormatError(f"{path}: invalid {FORMAT_NAME} document: {exc}") from exc


def read_obsgraph_episode(
    path: str | Path, config: ObsGraphEpisodeConfig | dict[str, Any] | None = None
) -> RecordedEpisode:
    """Open an obsgraph episode folder (frames are read lazily).

    Args:
        path: the folder holding ``episode.json``.
        config: an :class:`ObsGraphEpisodeConfig` or its dict form.

    Raises:
        FormatError: ``episode.json`` is missing, truncated or malformed, a pose is not rigid
            (scaled, sheared or mirrored beyond :data:`~obsgraph.core.geometry.RIGID_TOL`), an
            index repeats, a file name is absolute or leaves the folder (also through a
            symbolic link), or a frame file is missing (the message names it).
    """
    cfg = config if isinstance(config, ObsGraphEpisodeConfig) else config_from_dict(ObsGraphEpisodeConfig, config)
    root = Path(path)
    document_path = contained_path(root, EPISODE_FILE, "episode index")
    document = _parse_document(document_path)
    frames: list[RecordedFrame] = []
    seen: set[int] = set()
    for entry in document.frames:
        if entry.index in seen:
            raise FormatError(f"{document_path}: frame index {entry.index} appears twice")
        seen.add(entry.index)
        what = f"{document_path}: frame {entry.index}"
        world_T_cam = Pose(check_rigid(entry.world_T_cam, f"{what}: world_T_cam"))
        ids_path = None
        if entry.instance_ids is not None:
            ids_path = contained_path(root, entry.instance_ids, f"{what}: instance_ids")
        frames.append(
            RecordedFrame(
                frame_index=entry.index,
                time_s=entry.time_s,
                rgb_path=contained_path(root, entry.rgb, f"{what}: rgb"),
                depth_path=contained_path(root, entry.depth, f"{what}: depth"),
                instance_ids_path=ids_path,
                world_T_cam=world_T_cam,
            )
        )
    selected = select_frames(frames, cfg.stride, cfg.max_frames)
    require_files([p for f in selected for p in (f.rgb_path, f.depth_path, f.instance_ids_path) if p is not None])
    ground_truth = None
    ground_truth_path = contained_path(root, GROUND_TRUTH_FILE, "ground truth")
    if ground_truth_path.exists():
        text = read_text_file(ground_truth_path)
        try:
            ground_truth = json.loads(text)
        except (json.JSONDecodeError, RecursionError) as exc:
            raise FormatError(f"{ground_truth_path}: truncated or malformed JSON ({exc})") from exc
    return RecordedEpisode(
        name=root.resolve().name,
        source_format=FORMAT_NAME,
        root=root,
        intrinsics=document.intrinsics,
        frames=selected,
        depth_encoding=DepthEncoding(metres_per_unit=DEPTH_METRES_PER_UNIT),
        resize_rgb=False,
        ground_truth=ground_truth,
        metadata=document.metadata,
    )
