"""Perception protocols: a :class:`Detector` turns a frame into detections, an :class:`Embedder`
turns image crops (and, for image–text models, texts) into L2-normalised vectors.

The object layer only speaks these protocols, so the oracle and the learned backends are
interchangeable. :func:`crop_detection` is the one way a detection becomes an image crop.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from obsgraph.core.errors import FormatError
from obsgraph.core.observation import Detection, Observation

__all__ = ["Detector", "Embedder", "ImageTextEmbedder", "as_rgb_crops", "crop_detection"]


@runtime_checkable
class Detector(Protocol):
    """Finds object instances in one frame."""

    def detect(self, observation: Observation) -> list[Detection]:
        """The detections of ``observation``: full-frame bool masks, boxes (exclusive upper
        corner), lower-case labels and confidences, each with ``frame_index`` of the frame."""


@runtime_checkable
class Embedder(Protocol):
    """Maps image crops to appearance vectors; cosine similarity is their dot product.

    ``has_text`` says whether the embedder also maps texts into the same space, i.e. whether it
    implements :class:`ImageTextEmbedder`.
    """

    @property
    def dim(self) -> int:
        """Length of every embedding."""

    @property
    def has_text(self) -> bool:
        """Whether :meth:`ImageTextEmbedder.embed_texts` is available."""

    def embed_images(self, crops: Sequence[NDArray[np.uint8]]) -> NDArray[np.float32]:
        """Embed ``N`` crops, each ``(H, W, 3)`` uint8 RGB of any size, as ``(N, dim)`` float32
        rows of unit L2 norm."""

    def embed_crops(self, image: NDArray[np.uint8], detections: Sequence[Detection]) -> NDArray[np.float32]:
        """Embed each detection of the full frame ``image`` (``(H, W, 3)`` uint8 RGB), as
        ``(len(detections), dim)`` float32 rows of unit L2 norm."""


@runtime_checkable
class ImageTextEmbedder(Embedder, Protocol):
    """An :class:`Embedder` whose texts and images share one space (CLIP-like)."""

    def embed_texts(self, texts: Sequence[str]) -> NDArray[np.float32]:
        """Embed ``N`` texts as ``(N, dim)`` float32 rows of unit L2 norm."""


def as_rgb_crops(crops: Sequence[NDArray[np.uint8]]) -> list[NDArray[np.uint8]]:
    """``crops`` as a list of arrays, checked to be non-empty ``(H, W, 3)`` uint8 RGB images.

    Raises:
        FormatError: naming the first crop that is not.
    """
    checked = []
    for index, crop in enumerate(crops):
        array = np.asarray(crop)
        if array.ndim != 3 or array.shape[2] != 3 or array.dtype != np.uint8 or array.size == 0:
            raise FormatError(
                f"crop {index} must be a non-empty uint8 (H, W, 3) RGB image, got {array.dtype} {array.shape}"
            )
        checked.append(array)
    return checked


def crop_detection(
    image: NDArray[np.uint8], detection: Detection, padding_px: int = 0
) -> tuple[NDArray[np.uint8], NDArray[np.bool_]]:
    """The box crop of ``detection`` in ``image`` and the detection's mask over that crop.

    Args:
        image: ``(H, W, 3)`` uint8 RGB full frame the detection was made in.
        detection: a detection whose mask is ``(H, W)``.
        padding_px: pixels added on every side of the box, clipped to the image.

    Returns:
        ``(crop, mask)``: ``(h, w, 3)`` uint8 pixels and the ``(h, w)`` bool mask inside them.
    """
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise FormatError(f"image must be uint8 (H, W, 3), got {image.dtype} {image.shape}")
    if image.shape[:2] != detection.mask.shape:
        raise FormatError(f"detection mask {detection.mask.shape} does not match the image {image.shape[:2]}")
    if padding_px < 0:
        raise FormatError(f"padding_px must be non-negative, got {padding_px}")
    height, width = detection.mask.shape
    x0, y0, x1, y1 = detection.box_xyxy
    x0, y0 = max(x0 - padding_px, 0), max(y0 - padding_px, 0)
    x1, y1 = min(x1 + padding_px, width), min(y1 + padding_px, height)
    return image[y0:y1, x0:x1], detection.mask[y0:y1, x0:x1]
