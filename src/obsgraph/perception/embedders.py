"""The offline image embedder (colour histograms over a spatial grid) and :func:`make_embedder`.

:class:`ColorHistogramEmbedder` needs no weights and no extra packages, so the whole loop runs in
CI. Its histogram describes **colour layout, not semantics**: two different objects of the same
colours look alike to it (a red chair and a red sofa), and one object under very different
lighting or seen from a side of another colour looks different. It has no text side
(``has_text`` is False), so image–text retrieval must go through labels and captions instead.
The learned alternative is :class:`~obsgraph.perception.clip.OpenClipEmbedder`.

**The semantic part** (``label_weight``). The object layer matches a detection to an object by
``spatial overlap + visual similarity > 1.2`` and merges overlapping objects whose similarity
exceeds 0.7 (3D-Mem's rules, made for CLIP, whose crops of one object agree across viewpoints
mostly because they show the same kind of thing). Colour histograms of one door seen from two
angles often agree at cosine 0.0–0.3, so the same object was kept as several nodes. With
``label_weight`` ``w > 0`` the vector of a *detection crop* is ``[√w · e(label), √(1 − w) ·
histogram]``, ``e`` a one-hot of the detector's label hashed into ``label_dims`` dimensions: two
crops of one label score ``w + (1 − w) · cos(histograms)`` (≥ 0.75 by default), of different
labels ``(1 − w) · cos(histograms)``, as CLIP separates kinds of things. Plain images
(:meth:`ColorHistogramEmbedder.embed_images`, e.g. whole views) have no label: their label part
is zero, so image-to-image similarity is the histograms' alone.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from PIL import Image

from obsgraph.core.checks import check_choice, check_fraction, check_int
from obsgraph.core.config import config_from_dict
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.observation import Detection
from obsgraph.core.registry import CROP_EMBEDDERS
from obsgraph.perception.base import Embedder, as_rgb_crops, crop_detection

__all__ = ["ColorHistogramConfig", "ColorHistogramEmbedder", "make_embedder", "make_histogram_embedder"]


@dataclass(frozen=True, slots=True)
class ColorHistogramConfig:
    """Layout of :class:`ColorHistogramEmbedder`'s vector.

    Attributes:
        color_space: ``"hsv"`` (hue, saturation, value; robust to shading) or ``"rgb"``.
        bins_per_channel: number of equal-width bins of each channel (all ``>= 1``); the
            histogram is joint over the three channels. In HSV the hue bins are centred on
            red, so red does not straddle the hue wrap-around.
        grid_rows: rows of the spatial grid laid over each crop.
        grid_cols: columns of that grid.
        include_global: whether a whole-crop histogram is appended to the grid cells.
        label_weight: share ``w`` of a detection crop's squared norm on its label (module doc);
            0 gives the colour histogram alone.
        label_dims: dimensions the labels are hashed into (with ``label_weight > 0``).
    """

    color_space: Literal["hsv", "rgb"] = "hsv"
    bins_per_channel: tuple[int, int, int] = (8, 4, 4)
    grid_rows: int = 2
    grid_cols: int = 2
    include_global: bool = True
    label_weight: float = 0.75
    label_dims: int = 64

    def __post_init__(self) -> None:
        check_fraction("ColorHistogramConfig", "label_weight", self.label_weight, high_open=True)
        check_int("ColorHistogramConfig", "label_dims", self.label_dims, at_least=1)
        check_choice("ColorHistogramConfig", "color_space", self.color_space, ("hsv", "rgb"))
        if len(self.bins_per_channel) != 3 or not all(1 <= b <= 256 for b in self.bins_per_channel):
            raise ConfigError(
                f"ColorHistogramConfig.bins_per_channel must be 3 values in [1, 256], got {self.bins_per_channel}"
            )
        for name in ("grid_rows", "grid_cols"):
            check_int("ColorHistogramConfig", name, getattr(self, name), at_least=1)

    @property
    def cell_count(self) -> int:
        """Histograms per vector: the grid cells, plus one when ``include_global``."""
        return self.grid_rows * self.grid_cols + int(self.include_global)

    @property
    def bins_per_cell(self) -> int:
        """Joint colour bins of one histogram."""
        return int(np.prod(self.bins_per_channel))

    @property
    def label_part(self) -> int:
        """Dimensions of the label part: ``label_dims``, or 0 when ``label_weight`` is 0."""
        return self.label_dims if self.label_weight > 0 else 0


class ColorHistogramEmbedder:
    """An :class:`~obsgraph.perception.base.Embedder` of joint colour histograms over a grid.

    The vector of a crop is, for each cell of a ``grid_rows × grid_cols`` grid over the crop (row
    by row) and then for the whole crop, the fraction of its counted pixels in each joint colour
    bin; the concatenation is L2-normalised. With a mask, only mask pixels are counted (a cell
    without any contributes zeros). Deterministic; ``dim = label_part + cell_count ·
    bins_per_cell`` (64 + 640 by default; the label part is filled by :meth:`embed_crops` only).

    >>> embedder = ColorHistogramEmbedder()
    >>> red = np.zeros((8, 8, 3), np.uint8); red[..., 0] = 255
    >>> vectors = embedder.embed_images([red, red])
    >>> vectors.shape, round(float(vectors[0] @ vectors[1]), 6)
    ((2, 704), 1.0)
    """

    def __init__(self, config: ColorHistogramConfig = ColorHistogramConfig()) -> None:
        self.config = config
        bins = np.asarray(config.bins_per_channel, dtype=np.int64)
        strides = np.array([bins[1] * bins[2], bins[2], 1], dtype=np.int64)
        levels = np.arange(256, dtype=np.int64)
        # In HSV the hue circle turns by half a hue bin (PIL hue: 256 = full turn) so that the
        # first hue bin is centred on red.
        hue_offset = 128 // int(bins[0]) if config.color_space == "hsv" else 0
        first = ((levels + hue_offset) % 256) * bins[0] // 256 * strides[0]
        #: (3, 256) contribution of each channel level to the joint bin index
        second, third = levels * bins[1] // 256 * strides[1], levels * bins[2] // 256
        self._bin_lut = np.stack([first, second, third]).astype(np.int32)

    @property
    def dim(self) -> int:
        """Length of every embedding: the label part, then ``cell_count · bins_per_cell``."""
        return self.config.label_part + self._histogram_dim

    @property
    def _histogram_dim(self) -> int:
        return self.config.cell_count * self.config.bins_per_cell

    @property
    def has_text(self) -> bool:
        """Always False: colour histograms have no text side."""
        return False

    def embed_images(
        self, crops: Sequence[NDArray[np.uint8]], masks: Sequence[NDArray[np.bool_]] | None = None
    ) -> NDArray[np.float32]:
        """Embed ``N`` crops as ``(N, dim)`` float32 unit rows.

        Args:
            crops: ``(h, w, 3)`` uint8 RGB images, any sizes.
            masks: optional ``(h, w)`` bool mask per crop; only its pixels are counted.

        Raises:
            FormatError: a crop is not uint8 RGB, a mask does not match its crop, or a mask
                selects no pixel.
        """
        checked = as_rgb_crops(crops)
        if masks is not None and len(masks) != len(checked):
            raise FormatError(f"got {len(masks)} masks for {len(checked)} crops")
        if not checked:
            return np.zeros((0, self.dim), dtype=np.float32)
        histograms = self._histograms(checked, None if masks is None else self._checked_mask_weights(checked, masks))
        labels = np.zeros((len(checked), self.config.label_part), dtype=np.float32)
        return np.concatenate([labels, histograms], axis=1)

    def _histograms(self, checked: list[NDArray[np.uint8]], weights: NDArray[np.float64] | None) -> NDArray[np.float32]:
        """``(N, cell_count · bins_per_cell)`` unit rows of the crops' grid histograms."""
        config = self.config
        grid_cells = config.grid_rows * config.grid_cols
        # All crops' pixels in one row: one colour conversion and one bincount for the batch.
        pixels = np.concatenate([crop.reshape(-1, 3) for crop in checked])
        colour_bin = self._colour_bins(pixels)
        cell = np.concatenate([self._cells(crop.shape[0], crop.shape[1]).ravel() for crop in checked])
        crop_index = np.repeat(np.arange(len(checked)), [crop.shape[0] * crop.shape[1] for crop in checked])
        index = (crop_index * grid_cells + cell) * config.bins_per_cell + colour_bin
        binned = np.bincount(index, weights=weights, minlength=len(checked) * grid_cells * config.bins_per_cell)
        histograms = binned.astype(np.float64).reshape(len(checked), grid_cells, config.bins_per_cell)
        if config.include_global:
            histograms = np.concatenate([histograms, histograms.sum(axis=1, keepdims=True)], axis=1)
        counts = histograms.sum(axis=2, keepdims=True)
        fractions = np.divide(histograms, counts, out=np.zeros_like(histograms), where=counts > 0)
        fractions = fractions.reshape(len(checked), self._histogram_dim)
        return (fractions / np.linalg.norm(fractions, axis=1, keepdims=True)).astype(np.float32)

    def embed_crops(self, image: NDArray[np.uint8], detections: Sequence[Detection]) -> NDArray[np.float32]:
        """Embed each detection's box crop of ``image`` (``(H, W, 3)`` uint8 RGB), counting only its
        mask pixels, with its label as the semantic part (module doc); ``(len(detections), dim)``
        float32 unit rows."""
        pairs = [crop_detection(image, detection) for detection in detections]
        if not pairs:
            return np.zeros((0, self.dim), dtype=np.float32)
        crops = as_rgb_crops([crop for crop, _ in pairs])
        histograms = self._histograms(crops, self._checked_mask_weights(crops, [mask for _, mask in pairs]))
        weight = self.config.label_weight
        labels = np.zeros((len(pairs), self.config.label_part), dtype=np.float32)
        if weight > 0:
            for row, detection in enumerate(detections):
                labels[row, zlib.crc32(detection.label.encode("utf-8")) % self.config.label_dims] = np.sqrt(weight)
        return np.concatenate([labels, np.float32(np.sqrt(1.0 - weight)) * histograms], axis=1)

    @staticmethod
    def _checked_mask_weights(
        crops: list[NDArray[np.uint8]], masks: Sequence[NDArray[np.bool_]]
    ) -> NDArray[np.float64]:
        """The masks of all crops as one float row of pixel weights, after checking each."""
        for index, (crop, mask) in enumerate(zip(crops, masks)):
            mask = np.asarray(mask)
            if mask.shape != crop.shape[:2] or mask.dtype != np.bool_:
                raise FormatError(f"mask {index} must be bool {crop.shape[:2]}, got {mask.dtype} {mask.shape}")
            if not mask.any():
                raise FormatError(f"mask {index} selects no pixel of its crop")
        return np.concatenate([np.asarray(mask).ravel() for mask in masks]).astype(np.float64)

    def _colour_bins(self, pixels: NDArray[np.uint8]) -> NDArray[np.int32]:
        """Joint colour bin of each of ``(P, 3)`` RGB pixels, ``(P,)`` in ``[0, bins_per_cell)``."""
        if self.config.color_space == "hsv":
            pixels = np.asarray(Image.fromarray(pixels[None]).convert("HSV"))[0]
        lut = self._bin_lut
        return lut[0][pixels[:, 0]] + lut[1][pixels[:, 1]] + lut[2][pixels[:, 2]]

    def _cells(self, height: int, width: int) -> NDArray[np.int64]:
        """``(height, width)`` grid-cell index of each pixel, row by row."""
        cell_row = np.arange(height) * self.config.grid_rows // height
        cell_col = np.arange(width) * self.config.grid_cols // width
        return cell_row[:, None] * self.config.grid_cols + cell_col[None, :]


def make_histogram_embedder(**config: Any) -> ColorHistogramEmbedder:
    """The ``"histogram"`` entry of :data:`~obsgraph.core.registry.CROP_EMBEDDERS`: a
    :class:`ColorHistogramEmbedder`, ``config`` being :class:`ColorHistogramConfig`'s fields as
    plain data.

    >>> make_histogram_embedder(grid_rows=1, grid_cols=1, label_weight=0.0).dim
    256

    Raises:
        ConfigError: an unknown option or a bad value.
    """
    return ColorHistogramEmbedder(config_from_dict(ColorHistogramConfig, config))


def make_embedder(name: str, **options: Any) -> Embedder:
    """Build a crop embedder by name, options checked strictly against its config: the entry
    ``name`` of :data:`~obsgraph.core.registry.CROP_EMBEDDERS`.

    ``"histogram"``: :class:`ColorHistogramEmbedder` with :class:`ColorHistogramConfig` options;
    ``"clip"``: :class:`~obsgraph.perception.clip.OpenClipEmbedder` with
    :class:`~obsgraph.perception.clip.OpenClipConfig` options (e.g. ``pretrained=...``).

    >>> make_embedder("histogram", grid_rows=1, grid_cols=1, label_weight=0.0).dim
    256

    Raises:
        ConfigError: unknown name or option, or a bad option value.
        BackendUnavailable: the embedder's extra is not installed.
    """
    embedder: Embedder = CROP_EMBEDDERS.create(name, **options)
    return embedder
