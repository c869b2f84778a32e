"""Images for language-model prompts: validation, content digests and JPEG encoding.

A prompt image is an ``(H, W, 3)`` uint8 RGB array. Before it is sent it is shrunk so that its
longer side is at most ``max_side_px`` (never enlarged, aspect ratio kept, Lanczos filter) and
encoded as a baseline JPEG; :attr:`EncodedImage.data_url` is the ``data:image/jpeg;base64,...``
form that OpenAI-compatible chat APIs accept in an ``image_url`` content part.

>>> import numpy as np
>>> encoded = encode_jpeg(np.zeros((600, 1200, 3), np.uint8), max_side_px=512, quality=85)
>>> (encoded.width_px, encoded.height_px)
(512, 256)
>>> encoded.data_url.startswith("data:image/jpeg;base64,")
True
"""

from __future__ import annotations

import base64
import hashlib
import io
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
from numpy.typing import NDArray
from PIL import Image

from obsgraph.core.errors import ConfigError, FormatError

__all__ = ["IMAGE_DETAILS", "EncodedImage", "ImageDetail", "check_rgb_image", "encode_jpeg", "image_digest"]

#: The ``detail`` of an ``image_url`` part: how many tiles the server spends on an image.
ImageDetail = Literal["low", "high", "auto"]

#: The accepted :data:`ImageDetail` values.
IMAGE_DETAILS: tuple[str, ...] = get_args(ImageDetail)


@dataclass(frozen=True, slots=True)
class EncodedImage:
    """One image encoded for a prompt.

    Attributes:
        jpeg: the JPEG file bytes.
        width_px: width of the encoded image in pixels (after resizing).
        height_px: height of the encoded image in pixels (after resizing).
    """

    jpeg: bytes
    width_px: int
    height_px: int

    @property
    def data_url(self) -> str:
        """The image as a ``data:image/jpeg;base64,...`` URL."""
        return "data:image/jpeg;base64," + base64.b64encode(self.jpeg).decode("ascii")


def check_rgb_image(rgb: object, name: str = "image") -> NDArray[np.uint8]:
    """Return ``rgb`` if it is an ``(H, W, 3)`` uint8 array with H, W > 0; raise :class:`FormatError`."""
    if not isinstance(rgb, np.ndarray):
        raise FormatError(f"{name} must be a numpy array, got {type(rgb).__name__}")
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.shape[0] == 0 or rgb.shape[1] == 0:
        raise FormatError(f"{name} must be a non-empty uint8 (H, W, 3) array, got {rgb.dtype} {rgb.shape}")
    return rgb


def image_digest(rgb: NDArray[np.uint8]) -> str:
    """SHA-256 hex digest of an ``(H, W, 3)`` uint8 image's shape and pixel bytes (its content address)."""
    check_rgb_image(rgb)
    digest = hashlib.sha256(f"{rgb.shape[0]}x{rgb.shape[1]}x3:".encode("ascii"))
    digest.update(np.ascontiguousarray(rgb).tobytes())
    return digest.hexdigest()


def encode_jpeg(rgb: NDArray[np.uint8], max_side_px: int | None = 512, quality: int = 85) -> EncodedImage:
    """Encode an ``(H, W, 3)`` uint8 RGB image as JPEG, shrunk so its longer side is ≤ ``max_side_px``.

    Args:
        rgb: ``(H, W, 3)`` uint8 image.
        max_side_px: the largest allowed width or height in pixels; None keeps the full size.
            Smaller images are never enlarged.
        quality: JPEG quality, 1 (smallest) to 95 (best).

    Returns:
        The JPEG bytes and the encoded size. The same input gives the same bytes.
    """
    check_rgb_image(rgb)
    if max_side_px is not None and max_side_px < 1:
        raise ConfigError(f"max_side_px must be at least 1 or None, got {max_side_px}")
    if not 1 <= quality <= 95:
        raise ConfigError(f"JPEG quality must be in [1, 95], got {quality}")
    image = Image.fromarray(np.ascontiguousarray(rgb))
    if max_side_px is not None and max(image.size) > max_side_px:
        image.thumbnail((max_side_px, max_side_px), Image.Resampling.LANCZOS)
    buffer = io.BytesIO()
    image.save(buffer, format="JPEG", quality=quality)
    return EncodedImage(jpeg=buffer.getvalue(), width_px=image.width, height_px=image.height)
