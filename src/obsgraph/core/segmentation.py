"""What a segmenter is (the protocol view refinement calls) and what it returns.

The backends (the oracle, SAM grounded by YOLO-World) live in :mod:`obsgraph.perception.segmentation`;
the protocol is here, in ``core``, because exploration calls a segmenter and may import only
``core`` and ``graph`` (DESIGN §2).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from obsgraph.core.checks import is_real
from obsgraph.core.errors import FormatError

__all__ = ["SegmentationResult", "Segmenter"]


@dataclass(frozen=True, slots=True, eq=False)
class SegmentationResult:
    """The mask a :class:`Segmenter` found for a description.

    Attributes:
        mask: ``(H, W)`` bool mask of the region in the image, or None when nothing matched.
            Read-only.
        score: confidence in ``[0, 1]`` (the oracle: 1 with a mask, 0 without).
        label: what the description was resolved to (the oracle's label, the backend's prompt),
            or None.
        instance_id: the ground-truth instance of the mask (oracle only), or None.
    """

    mask: NDArray[np.bool_] | None
    score: float
    label: str | None = None
    instance_id: int | None = None

    def __post_init__(self) -> None:
        if self.mask is not None:
            mask = np.array(self.mask)
            if mask.ndim != 2 or mask.dtype != np.bool_:
                raise FormatError(f"a segmentation mask must be a 2-D bool array, got {mask.dtype} {mask.shape}")
            mask.setflags(write=False)
            object.__setattr__(self, "mask", mask)
        if not is_real(self.score) or not 0.0 <= self.score <= 1.0:
            raise FormatError(f"a segmentation score must be in [0, 1], got {self.score!r}")

    @property
    def has_mask(self) -> bool:
        """Whether a region was found."""
        return self.mask is not None


@runtime_checkable
class Segmenter(Protocol):
    """Turns a description of a region of an image into its mask."""

    def segment(
        self, image_rgb: NDArray[np.uint8], description: str, *, instance_ids: NDArray[np.integer] | None = None
    ) -> SegmentationResult:
        """The mask of the region ``description`` names in the ``(H, W, 3)`` uint8 ``image_rgb``.

        ``instance_ids`` is the image's ``(H, W)`` ground-truth instance-id buffer, when the
        data has one (oracle segmenters need it; model backends ignore it).
        """
        ...
