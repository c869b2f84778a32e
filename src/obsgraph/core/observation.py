"""Sensor records: one RGB-D frame with its pose (:class:`Observation`) and a 2-D detection."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from obsgraph.core.errors import FormatError
from obsgraph.core.geometry import Intrinsics, Pose

__all__ = ["Observation", "Detection"]


@dataclass(frozen=True, slots=True, eq=False)
class Observation:
    """One posed RGB-D frame in the conventions of DESIGN §3.

    Attributes:
        rgb: ``(H, W, 3)`` uint8.
        depth: ``(H, W)`` float32 z-depth in metres; 0 or NaN = invalid.
        world_T_cam: camera-to-world pose (OpenCV camera axes, z-up world).
        intrinsics: pinhole camera of size ``W × H``.
        time_s: capture time in seconds.
        frame_index: position of the frame in its episode (unique within an episode).
        instance_ids: optional ``(H, W)`` int32 ground-truth instance ids, 0 = none.
    """

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float32]
    world_T_cam: Pose
    intrinsics: Intrinsics
    time_s: float = 0.0
    frame_index: int = 0
    instance_ids: NDArray[np.int32] | None = None

    def __post_init__(self) -> None:
        h, w = self.intrinsics.height, self.intrinsics.width
        if self.rgb.shape != (h, w, 3) or self.rgb.dtype != np.uint8:
            raise FormatError(f"rgb must be uint8 ({h}, {w}, 3), got {self.rgb.dtype} {self.rgb.shape}")
        if self.depth.shape != (h, w):
            raise FormatError(f"depth must be ({h}, {w}), got {self.depth.shape}")
        if self.depth.dtype != np.float32:
            object.__setattr__(self, "depth", self.depth.astype(np.float32))
        if self.instance_ids is not None:
            if self.instance_ids.shape != (h, w):
                raise FormatError(f"instance_ids must be ({h}, {w}), got {self.instance_ids.shape}")
            if self.instance_ids.dtype != np.int32:
                object.__setattr__(self, "instance_ids", self.instance_ids.astype(np.int32))
        if not isinstance(self.world_T_cam, Pose):
            raise FormatError(f"world_T_cam must be a Pose, got {type(self.world_T_cam).__name__}")
        if (
            isinstance(self.time_s, bool)
            or not isinstance(self.time_s, (int, float, np.integer, np.floating))
            or not (math.isfinite(float(self.time_s)))
        ):
            raise FormatError(
                f"frame {self.frame_index}: time_s must be a finite number of seconds, got {self.time_s!r}"
            )

    @property
    def has_instance_ids(self) -> bool:
        """Whether ground-truth instance ids came with the frame."""
        return self.instance_ids is not None

    @property
    def valid_depth(self) -> NDArray[np.bool_]:
        """``(H, W)`` mask of pixels with a usable depth."""
        return np.isfinite(self.depth) & (self.depth > 0)


@dataclass(frozen=True, slots=True, eq=False)
class Detection:
    """One 2-D detection in one frame.

    Attributes:
        frame_index: the :attr:`Observation.frame_index` it was detected in.
        mask: ``(H, W)`` bool instance mask.
        box_xyxy: ``(x0, y0, x1, y1)`` pixel box, exclusive upper corner.
        label: category name (lower case, e.g. ``"sofa"``).
        confidence: detector score in ``[0, 1]``.
        instance_id: ground-truth instance id when the detection came from an oracle, else None.
        embedding: optional L2-normalised appearance embedding of the crop.
    """

    frame_index: int
    mask: NDArray[np.bool_]
    box_xyxy: tuple[int, int, int, int]
    label: str
    confidence: float
    instance_id: int | None = None
    embedding: NDArray[np.float32] | None = None

    def __post_init__(self) -> None:
        if self.mask.ndim != 2 or self.mask.dtype != np.bool_:
            raise FormatError(f"mask must be a 2-D bool array, got {self.mask.dtype} {self.mask.shape}")
        x0, y0, x1, y1 = self.box_xyxy
        if not (0 <= x0 < x1 <= self.mask.shape[1] and 0 <= y0 < y1 <= self.mask.shape[0]):
            raise FormatError(f"box {self.box_xyxy} is empty or outside the image {self.mask.shape[::-1]}")
        if not 0.0 <= self.confidence <= 1.0:
            raise FormatError(f"confidence must be in [0, 1], got {self.confidence}")

    @property
    def area_px(self) -> int:
        """Number of mask pixels."""
        return int(self.mask.sum())

    @property
    def touches_border(self) -> bool:
        """Whether the box touches the image border (the object may be truncated)."""
        x0, y0, x1, y1 = self.box_xyxy
        h, w = self.mask.shape
        return x0 == 0 or y0 == 0 or x1 == w or y1 == h
