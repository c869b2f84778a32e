"""Recorded RGB-D episodes: our own folder format and readers for the formats users have.

Every reader returns a :class:`RecordedEpisode` in DESIGN §3 conventions (metres, OpenCV camera
axes, ``world_T_cam`` poses, z-up world where the source says which way is up) whose frames are
read from disk only when asked for. :func:`open_episode` recognises the layout of a folder:

=====================  =========================================================  ==============================
format                 recognised by                                              module
=====================  =========================================================  ==============================
``obsgraph-episode``   ``episode.json``                                           :mod:`.ours` (also the writer)
``tum-rgbd``           ``rgb.txt``, ``depth.txt`` and ``groundtruth.txt``         :mod:`.tum`
``7scenes``            ``frame-NNNNNN.pose.txt`` in the folder or in ``frames/``  :mod:`.sevenscenes`
``openeqa``            ``<stem>-rgb.png`` with a ``<stem>.txt`` pose              :mod:`.openeqa` (HM3D, ScanNet)
=====================  =========================================================  ==============================

>>> import tempfile
>>> from obsgraph.core import Intrinsics, Observation, Pose
>>> import numpy as np
>>> k = Intrinsics.from_hfov(8, 6, 90.0)
>>> folder = Path(tempfile.mkdtemp()) / "episode"
>>> with EpisodeWriter(folder, k) as writer:
...     writer.add(Observation(np.zeros((6, 8, 3), np.uint8), np.full((6, 8), 1.5, np.float32), Pose.identity(), k))
>>> episode = open_episode(folder)
>>> episode.source_format, len(episode), float(episode.frame(0).depth[0, 0])
('obsgraph-episode', 1, 1.5)
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.envs.recorded.episode import DepthEncoding, RecordedEpisode, RecordedFrame
from obsgraph.envs.recorded.openeqa import OpenEQAConfig, is_openeqa_folder, read_openeqa_episode
from obsgraph.envs.recorded.ours import (
    EPISODE_FILE,
    EpisodeWriter,
    ObsGraphEpisodeConfig,
    read_obsgraph_episode,
)
from obsgraph.envs.recorded.sevenscenes import SevenScenesConfig, frames_folder, read_7scenes_episode
from obsgraph.envs.recorded.tum import TumConfig, is_tum_folder, read_tum_rgbd_episode

__all__ = [
    "EpisodeFormat",
    "SUPPORTED_LAYOUTS",
    "DepthEncoding",
    "RecordedFrame",
    "RecordedEpisode",
    "EpisodeWriter",
    "ObsGraphEpisodeConfig",
    "OpenEQAConfig",
    "SevenScenesConfig",
    "TumConfig",
    "detect_format",
    "open_episode",
    "read_obsgraph_episode",
    "read_openeqa_episode",
    "read_7scenes_episode",
    "read_tum_rgbd_episode",
]

EpisodeFormat = Literal["obsgraph-episode", "tum-rgbd", "7scenes", "openeqa"]
"""The folder layouts :func:`open_episode` reads."""

#: Each layout and what identifies it, in the order :func:`detect_format` tries them.
SUPPORTED_LAYOUTS: tuple[tuple[str, str], ...] = (
    ("obsgraph-episode", f"{EPISODE_FILE} (written by EpisodeWriter)"),
    ("tum-rgbd", "rgb.txt, depth.txt and groundtruth.txt"),
    ("7scenes", "frame-NNNNNN.pose.txt / .depth.png / .color.jpg, in the folder or in frames/"),
    ("openeqa", "<stem>-rgb.png, <stem>-depth.png and <stem>.txt (OpenEQA ScanNet or HM3D episode history)"),
)

_READERS: dict[str, Callable[[Path, dict[str, Any]], RecordedEpisode]] = {
    "obsgraph-episode": read_obsgraph_episode,
    "tum-rgbd": read_tum_rgbd_episode,
    "7scenes": read_7scenes_episode,
    "openeqa": read_openeqa_episode,
}


def detect_format(path: str | Path) -> EpisodeFormat:
    """The layout of the episode folder ``path`` (see :data:`SUPPORTED_LAYOUTS`).

    Raises:
        FormatError: ``path`` is not a folder, or matches no layout (the message lists them).
    """
    root = Path(path)
    if not root.is_dir():
        raise FormatError(f"{root} is not a folder")
    if (root / EPISODE_FILE).is_file():
        return "obsgraph-episode"
    if is_tum_folder(root):
        return "tum-rgbd"
    if frames_folder(root) is not None:
        return "7scenes"
    if is_openeqa_folder(root):
        return "openeqa"
    layouts = "; ".join(f"{name}: {clue}" for name, clue in SUPPORTED_LAYOUTS)
    raise FormatError(f"{root}: unknown episode layout. Supported layouts: {layouts}")


def open_episode(path: str | Path, format: EpisodeFormat | Literal["auto"] = "auto", **options: Any) -> RecordedEpisode:
    """Open a recorded episode folder; frames are read lazily.

    Args:
        path: the episode folder.
        format: one of :data:`EpisodeFormat`, or ``"auto"`` to :func:`detect_format` it.
        **options: fields of that format's config (:class:`ObsGraphEpisodeConfig`,
            :class:`TumConfig`, :class:`SevenScenesConfig`, :class:`OpenEQAConfig`), e.g.
            ``stride=5``, ``max_frames=100``, ``depth_scale=5000.0``, ``source="hm3d"``.

    Raises:
        ConfigError: an unknown format name, or an option the format's config does not have.
        FormatError: the folder matches no layout, or its files break the format.
    """
    if format != "auto" and format not in _READERS:
        raise ConfigError(f"unknown episode format {format!r}; known: {['auto', *_READERS]}")
    chosen = detect_format(path) if format == "auto" else format
    return _READERS[chosen](Path(path), options)
