"""The scene graph's records, defined once: nodes, frames, crops, votes, room regions, layer states.

The layers (:mod:`~obsgraph.graph.objects`, :mod:`~obsgraph.graph.rooms`,
:mod:`~obsgraph.graph.views`), the read-side container (:mod:`~obsgraph.graph.scene_graph`) and
persistence (:mod:`~obsgraph.graph.io`) share these records; this module imports none of them
(DESIGN §1.1, §4). Node ids print as ``R3`` / ``V12`` / ``O7`` (:mod:`obsgraph.core.ids`).

A record that files hold is its own schema (:mod:`obsgraph.core.documents`):
:data:`ClassVoteDocument` and :data:`InstanceVoteDocument` read the ``[label, count,
confidence_sum]`` and ``[instance_id, count]`` arrays of saved graphs and object-layer states
into :class:`ClassVote` and :class:`InstanceVote`; a :class:`CropHeader` subclass adds to the
fields of a crop where its pixels are kept (an image file in a saved graph, a shape in the
object-layer state), and :class:`ObjectCrop` adds the pixels themselves.
:class:`SegmentationDocument` is the JSON part of a :class:`RoomSegmentation` (its labels are
an array).

Frame images are kept encoded (:class:`FrameImage`: raw, zlib or JPEG bytes for the colour
image, zlib for the instance ids) and decoded on access, so a graph over a long episode stays
small.
"""

from __future__ import annotations

import dataclasses
import io
import math
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Annotated, Any, Literal, TypeAlias, TypeVar

import numpy as np
import pydantic
from numpy.typing import ArrayLike, NDArray
from PIL import Image
from scipy import ndimage

from obsgraph.core.documents import RecordDocument
from obsgraph.core.errors import FormatError, NodeNotFound
from obsgraph.core.geometry import Intrinsics, Pose
from obsgraph.core.ids import Layer, NodeId

__all__ = [
    "ClassVote",
    "ClassVoteDocument",
    "CropHeader",
    "FrameImage",
    "FrameRecord",
    "GraphNode",
    "GraphSummary",
    "ImageCodec",
    "InstanceIdCodec",
    "InstanceVote",
    "InstanceVoteDocument",
    "LayerState",
    "ObjectCrop",
    "ObjectNode",
    "RoomNode",
    "RoomRegion",
    "RoomSegmentation",
    "SegmentationDocument",
    "StateDocument",
    "ViewNode",
    "decode_instance_ids",
    "decode_rgb",
    "encode_instance_ids",
    "encode_rgb",
    "parse_state",
    "xy_pair",
]

#: How a frame's colour image is kept in memory: raw bytes (fastest; 230 KB per 320×240 frame),
#: zlib-compressed bytes (lossless; ~3 ms and typically 5–30 KB per rendered 320×240 frame) or
#: JPEG (lossy, smallest).
ImageCodec: TypeAlias = Literal["raw", "zlib", "jpeg"]

#: How an instance-id buffer is kept in memory: zlib-compressed uint16 when every id is in
#: ``[0, 65535]``, else zlib-compressed int32 (both lossless).
InstanceIdCodec: TypeAlias = Literal["zlib-u16", "zlib-i32"]

#: zlib level of the in-memory payloads (1: fast, and flat rendered images still shrink ~30×).
_ZLIB_LEVEL = 1

_ID_DTYPES: dict[str, type[np.integer]] = {"zlib-u16": np.uint16, "zlib-i32": np.int32}


# ----------------------------------------------------------------------------------- codecs


def encode_rgb(rgb: NDArray[np.uint8], codec: ImageCodec, jpeg_quality: int = 90) -> bytes:
    """Encode an ``(H, W, 3)`` uint8 RGB image for memory: raw C-order bytes, zlib or JPEG."""
    image = np.ascontiguousarray(rgb)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise FormatError(f"an RGB image is uint8 (H, W, 3), got {image.dtype} {image.shape}")
    if codec == "raw":
        return image.tobytes()
    if codec == "zlib":
        return zlib.compress(image.tobytes(), _ZLIB_LEVEL)
    if codec == "jpeg":
        buffer = io.BytesIO()
        Image.fromarray(image).save(buffer, format="JPEG", quality=jpeg_quality)
        return buffer.getvalue()
    raise FormatError(f"unknown image codec {codec!r}; known: raw, zlib, jpeg")


def decode_rgb(payload: bytes, codec: ImageCodec, height: int, width: int) -> NDArray[np.uint8]:
    """The read-only ``(height, width, 3)`` uint8 image of :func:`encode_rgb` output."""
    if codec == "jpeg":
        try:
            with Image.open(io.BytesIO(payload)) as image:
                array = np.asarray(image.convert("RGB"))
        except (OSError, ValueError, Image.DecompressionBombError) as exc:
            raise FormatError(f"cannot decode the JPEG image: {exc}") from exc
        if array.shape != (height, width, 3):
            raise FormatError(f"expected a {width}x{height} image, got {array.shape[1]}x{array.shape[0]}")
        array.setflags(write=False)
        return array
    if codec not in ("raw", "zlib"):
        raise FormatError(f"unknown image codec {codec!r}; known: raw, zlib, jpeg")
    data = _inflate(payload) if codec == "zlib" else payload
    if len(data) != height * width * 3:
        raise FormatError(f"a {width}x{height} RGB image has {height * width * 3} bytes, got {len(data)}")
    return np.frombuffer(data, np.uint8).reshape(height, width, 3)


def encode_instance_ids(instance_ids: NDArray[np.integer]) -> tuple[InstanceIdCodec, bytes]:
    """Encode an ``(H, W)`` integer instance-id buffer for memory, losslessly (:data:`InstanceIdCodec`)."""
    ids = np.asarray(instance_ids)
    if ids.ndim != 2 or not np.issubdtype(ids.dtype, np.integer):
        raise FormatError(f"instance ids are a 2-D integer array, got {ids.dtype} {ids.shape}")
    if ids.size and (int(ids.min()) < np.iinfo(np.int32).min or int(ids.max()) > np.iinfo(np.int32).max):
        raise FormatError("instance ids must fit in int32")
    fits = not ids.size or (0 <= int(ids.min()) and int(ids.max()) <= np.iinfo(np.uint16).max)
    codec: InstanceIdCodec = "zlib-u16" if fits else "zlib-i32"
    return codec, zlib.compress(np.ascontiguousarray(ids, dtype=_ID_DTYPES[codec]).tobytes(), _ZLIB_LEVEL)


def decode_instance_ids(payload: bytes, codec: InstanceIdCodec, height: int, width: int) -> NDArray[np.int32]:
    """The read-only ``(height, width)`` int32 buffer of :func:`encode_instance_ids` output."""
    dtype = _ID_DTYPES.get(codec)
    if dtype is None:
        raise FormatError(f"unknown instance-id codec {codec!r}; known: {sorted(_ID_DTYPES)}")
    data = _inflate(payload)
    if len(data) != height * width * np.dtype(dtype).itemsize:
        raise FormatError(
            f"{width}x{height} instance ids ({codec}) need {height * width * np.dtype(dtype).itemsize} "
            f"bytes, got {len(data)}"
        )
    ids = np.frombuffer(data, dtype).reshape(height, width).astype(np.int32)
    ids.setflags(write=False)
    return ids


def _inflate(payload: bytes) -> bytes:
    try:
        return zlib.decompress(payload)
    except zlib.error as exc:
        raise FormatError(f"cannot decompress the image payload: {exc}") from exc


# ---------------------------------------------------------------------------------- equality


def _values_equal(a: Any, b: Any) -> bool:
    """Exact equality of record fields: arrays by dtype, shape and value; poses and crops by content."""
    if a is b:
        return True
    kind = type(a)
    if kind is type(b):  # the common fields first: ids, labels, numbers and tuples of them
        if kind in _PLAIN_TYPES:
            return bool(a == b)
        if kind is tuple:
            return len(a) == len(b) and all(_values_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        if not (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)):
            return False
        return a.dtype == b.dtype and a.shape == b.shape and bool(np.array_equal(a, b, equal_nan=a.dtype.kind == "f"))
    if isinstance(a, Pose) or isinstance(b, Pose):
        return isinstance(a, Pose) and isinstance(b, Pose) and bool(np.array_equal(a.matrix, b.matrix))
    if isinstance(a, ObjectCrop) or isinstance(b, ObjectCrop):
        return type(a) is type(b) and _records_equal(a, b)
    if isinstance(a, Mapping) or isinstance(b, Mapping):
        if not (isinstance(a, Mapping) and isinstance(b, Mapping)) or list(a) != list(b):
            return False
        return all(_values_equal(a[k], b[k]) for k in a)
    if isinstance(a, tuple) or isinstance(b, tuple):
        if not (isinstance(a, tuple) and isinstance(b, tuple)) or len(a) != len(b):
            return False
        return all(_values_equal(x, y) for x, y in zip(a, b))
    return bool(a == b)


#: Field types :func:`_values_equal` compares with ``==`` (none is an array, pose, crop, mapping or tuple).
_PLAIN_TYPES = frozenset({NodeId, str, int, float, bool, type(None)})


def _records_equal(a: Any, b: Any) -> bool:
    if type(a) is not type(b):
        return False
    return all(_values_equal(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))


def _read_only(mapping: Mapping[str, float]) -> Mapping[str, float]:
    return MappingProxyType({str(k): float(v) for k, v in mapping.items()})


def _check_layer(node_id: NodeId, layer: Layer, what: str) -> None:
    if not isinstance(node_id, NodeId) or node_id.layer is not layer:
        raise FormatError(f"{what} must be a {layer.name.lower()} id ({layer.value}<index>), got {node_id!r}")


def _check_ids(ids: tuple[NodeId, ...], layer: Layer, what: str) -> None:
    for node_id in ids:
        _check_layer(node_id, layer, what)
    if list(ids) != sorted(set(ids)):
        raise FormatError(f"{what} must be distinct and ascending, got {[str(i) for i in ids]}")


# ------------------------------------------------------------------------------ layer states


@dataclass(frozen=True, slots=True, eq=False)
class LayerState:
    """A layer's state as plain data, for persistence (``to_state`` / ``from_state`` of the object
    and room layers and of the view selectors; :func:`~obsgraph.graph.io.save_graph` stores it).

    Attributes:
        arrays: named arrays, ready for ``numpy.savez``.
        document: JSON-ready data (numbers, strings, lists, dicts) for everything else.
    """

    arrays: Mapping[str, NDArray[Any]]
    document: dict[str, Any]


class StateDocument(pydantic.BaseModel):
    """The head every layer-state document starts with: its layout version and config
    (a layer's document model extends it; :func:`parse_state` reads it)."""

    model_config = pydantic.ConfigDict(extra="forbid")

    version: int
    config: dict[str, Any]


_StateT = TypeVar("_StateT", bound=StateDocument)


def parse_state(model: type[_StateT], state: LayerState, what: str, version: int) -> _StateT:
    """``state.document`` parsed by ``model``, a :class:`StateDocument` of layout ``version``.

    Raises:
        FormatError: ``not <what>: ...`` for a malformed document, ``<what> version ... is not
            supported`` for another version (``what`` names the state, e.g. ``"a room-layer state"``).
    """
    try:
        document = model.model_validate(state.document)
    except pydantic.ValidationError as exc:
        raise FormatError(f"not {what}: {exc}") from exc
    if document.version != version:
        name = what.split(" ", 1)[1]
        raise FormatError(f"{name} version {document.version} is not supported (expected {version})")
    return document


# ----------------------------------------------------------------------------- object records


@dataclass(frozen=True, slots=True)
class ClassVote:
    """The detections of one label that an object received."""

    label: str
    count: pydantic.PositiveInt
    confidence_sum: float


@dataclass(frozen=True, slots=True)
class InstanceVote:
    """How many of an object's detections carried one ground-truth instance id (oracle input)."""

    instance_id: int
    count: pydantic.PositiveInt


#: A :class:`ClassVote` in a file: ``[label, count, confidence_sum]``.
ClassVoteDocument: TypeAlias = Annotated[ClassVote, RecordDocument(array=True)]
#: An :class:`InstanceVote` in a file: ``[instance_id, count]``.
InstanceVoteDocument: TypeAlias = Annotated[InstanceVote, RecordDocument(array=True)]


@dataclass(frozen=True, slots=True, eq=False)
class CropHeader:
    """Every field of an :class:`ObjectCrop` but its pixels: what files hold of a crop.

    Attributes:
        frame_index: the frame the crop was cut from.
        box_xyxy: the detection box ``(x0, y0, x1, y1)`` in pixels, exclusive upper corner.
        crop_box_xyxy: the box grown by ``crop_padding_px`` and clipped to the image.
        mask_area_px: mask pixels of the detection.
        confidence: detector score.
        touches_border: whether the detection box touches the image border.
    """

    frame_index: int
    box_xyxy: tuple[int, int, int, int]
    crop_box_xyxy: tuple[int, int, int, int]
    mask_area_px: int
    confidence: float
    touches_border: bool

    def header(self) -> dict[str, Any]:
        """The :class:`CropHeader` fields by name (a subclass's own fields left out)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(CropHeader)}


@dataclass(frozen=True, slots=True, eq=False)
class ObjectCrop(CropHeader):
    """The image evidence of an object: the padded box of its best detection.

    Attributes:
        pixels: ``(h, w, 3)`` uint8 copy of the crop box region (read-only); the other fields
            are :class:`CropHeader`'s.
    """

    pixels: NDArray[np.uint8]

    @classmethod
    def of(cls, header: CropHeader, pixels: NDArray[np.uint8]) -> ObjectCrop:
        """The crop of ``header``'s fields (a document read from a file) and ``pixels``."""
        return cls(**header.header(), pixels=pixels)

    @property
    def score(self) -> float:
        """``mask_area_px × confidence``, the quantity the best crop maximises."""
        return self.mask_area_px * self.confidence

    def is_better_than(self, other: ObjectCrop) -> bool:
        """Whether this crop beats ``other``: not touching the border first, then a higher score."""
        return (not self.touches_border, self.score) > (not other.touches_border, other.score)


# ------------------------------------------------------------------------------ room regions


@dataclass(frozen=True, slots=True)
class RoomRegion:
    """One labelled region of a :class:`RoomSegmentation` (world metres, z-up frame).

    Attributes:
        label: its label in :attr:`RoomSegmentation.labels` (``>= 1``).
        cell_count: number of cells.
        area_m2: ``cell_count · cell_size_m²``.
        centroid_xy: mean of its cell centres.
        bbox_min_xy: lower-left corner of the cells' bounding box.
        bbox_max_xy: upper-right corner of the cells' bounding box.
    """

    label: int
    cell_count: int
    area_m2: float
    centroid_xy: tuple[float, float]
    bbox_min_xy: tuple[float, float]
    bbox_max_xy: tuple[float, float]


@dataclass(frozen=True, slots=True, eq=False)
class RoomSegmentation:
    """A labelled top-down grid: ``labels[row, col]`` is the region of the cell, 0 for none.

    The grid convention is the module's (rows along y, origin at the lower-left corner of cell
    ``(0, 0)``). :attr:`regions` and the nearest-region lookup are derived from the labels.

    Attributes:
        labels: ``(H, W)`` int32, read-only; 0 = no region.
        cell_size_m: cell edge in metres.
        origin_xy: world ``(x, y)`` of the lower-left corner of cell ``(0, 0)``.
        regions: one record per label present, in label order.
    """

    labels: NDArray[np.int32]
    cell_size_m: float
    origin_xy: tuple[float, float]
    regions: tuple[RoomRegion, ...] = field(init=False)
    _nearest_label: NDArray[np.int32] = field(init=False, repr=False)
    _nearest_distance_m: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        labels = np.asarray(self.labels)
        if labels.ndim != 2 or labels.size == 0 or not np.issubdtype(labels.dtype, np.integer):
            raise FormatError(
                f"segmentation labels must be a non-empty 2-D integer array, got {labels.dtype} {labels.shape}"
            )
        if labels.min() < 0:
            raise FormatError("segmentation labels must be non-negative")
        cell = float(self.cell_size_m)
        if not (math.isfinite(cell) and cell > 0.0):
            raise FormatError(f"cell_size_m must be positive and finite, got {self.cell_size_m}")
        origin = xy_pair(self.origin_xy, "origin_xy")
        labels = labels.astype(np.int32)
        labels.setflags(write=False)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "cell_size_m", cell)
        object.__setattr__(self, "origin_xy", origin)
        object.__setattr__(self, "regions", _regions(labels, cell, origin))
        if labels.any():
            distance, (rows, cols) = ndimage.distance_transform_edt(labels == 0, return_indices=True)
            nearest = labels[rows, cols]
        else:
            distance, nearest = np.full(labels.shape, np.inf), np.zeros_like(labels)
        object.__setattr__(self, "_nearest_label", nearest)
        object.__setattr__(self, "_nearest_distance_m", distance * cell)

    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)`` of the grid."""
        return self.labels.shape

    def has_region(self, label: int) -> bool:
        """Whether ``label`` is a region of this segmentation."""
        return any(region.label == label for region in self.regions)

    def get_region(self, label: int) -> RoomRegion:
        """The region labelled ``label``; raises :class:`NodeNotFound`."""
        for region in self.regions:
            if region.label == label:
                return region
        raise NodeNotFound(f"no region labelled {label} in the segmentation")

    def region_mask(self, label: int) -> NDArray[np.bool_]:
        """``(H, W)`` bool mask of the cells of region ``label``; raises :class:`NodeNotFound`."""
        self.get_region(label)
        mask: NDArray[np.bool_] = self.labels == label
        return mask

    def cell_centers_xy(self, rows: ArrayLike, cols: ArrayLike) -> NDArray[np.float64]:
        """``(N, 2)`` world ``(x, y)`` centres of the cells ``(rows[i], cols[i])``."""
        rows, cols = np.asarray(rows, np.float64), np.asarray(cols, np.float64)
        return np.stack(
            [self.origin_xy[0] + (cols + 0.5) * self.cell_size_m, self.origin_xy[1] + (rows + 0.5) * self.cell_size_m],
            axis=-1,
        )

    def label_at(self, xy: ArrayLike) -> NDArray[np.int32]:
        """Label of the cell containing each ``(..., 2)`` world point; 0 outside the grid or regions."""
        rows, cols, inside = self._cells(xy)
        out = np.zeros(rows.shape, np.int32)
        out[inside] = self.labels[rows[inside], cols[inside]]
        return out

    def locate(self, xy: ArrayLike, max_distance_m: float) -> NDArray[np.int32]:
        """Label of the region containing each ``(..., 2)`` world point, or else of the nearest
        labelled cell within ``max_distance_m`` (between cell centres); 0 when none is (or the
        point is outside the grid)."""
        rows, cols, inside = self._cells(xy)
        out = np.zeros(rows.shape, np.int32)
        r, c = rows[inside], cols[inside]
        near = self._nearest_distance_m[r, c] <= max_distance_m
        out[inside] = np.where(near, self._nearest_label[r, c], 0)
        return out

    def _cells(self, xy: ArrayLike) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.bool_]]:
        points = np.asarray(xy, np.float64)
        if points.shape[-1:] != (2,) or not np.isfinite(points).all():
            raise FormatError(f"world positions must be finite (..., 2) arrays, got shape {points.shape}")
        cols = np.floor((points[..., 0] - self.origin_xy[0]) / self.cell_size_m).astype(np.intp)
        rows = np.floor((points[..., 1] - self.origin_xy[1]) / self.cell_size_m).astype(np.intp)
        inside = (rows >= 0) & (rows < self.shape[0]) & (cols >= 0) & (cols < self.shape[1])
        return rows, cols, inside

    def __repr__(self) -> str:
        h, w = self.shape
        return (
            f"RoomSegmentation({len(self.regions)} regions, {h}x{w} cells of {self.cell_size_m} m, "
            f"origin {self.origin_xy})"
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RoomSegmentation):
            return NotImplemented
        return (
            self.cell_size_m == other.cell_size_m
            and self.origin_xy == other.origin_xy
            and np.array_equal(self.labels, other.labels)
        )

    __hash__ = None  # type: ignore[assignment]  # unhashable; typeshed types object.__hash__ as a method


class SegmentationDocument(pydantic.BaseModel):
    """The JSON part of a :class:`RoomSegmentation` in a file (its labels are an array); the
    room layer's state extends it."""

    model_config = pydantic.ConfigDict(extra="forbid")

    cell_size_m: pydantic.PositiveFloat
    origin_xy: tuple[float, float]

    @classmethod
    def of(cls, segmentation: RoomSegmentation) -> SegmentationDocument:
        """The document of ``segmentation``."""
        return cls(cell_size_m=segmentation.cell_size_m, origin_xy=segmentation.origin_xy)

    def with_labels(self, labels: ArrayLike) -> RoomSegmentation:
        """The segmentation of this document and its ``labels`` array."""
        return RoomSegmentation(np.asarray(labels), self.cell_size_m, self.origin_xy)


def xy_pair(value: ArrayLike, name: str) -> tuple[float, float]:
    """A finite world ``(x, y)`` as two floats; :class:`FormatError` naming ``name`` otherwise."""
    xy = np.asarray(value, np.float64)
    if xy.shape != (2,) or not np.isfinite(xy).all():
        raise FormatError(f"{name} must be a finite (x, y) pair, got {value!r}")
    return float(xy[0]), float(xy[1])


def _regions(labels: NDArray[np.int32], cell: float, origin: tuple[float, float]) -> tuple[RoomRegion, ...]:
    """The :class:`RoomRegion` of every label present in ``labels``."""
    n = int(labels.max())
    if n == 0:
        return ()
    rows, cols = np.indices(labels.shape)
    flat = labels.ravel()
    counts = np.bincount(flat, minlength=n + 1)
    sum_x = np.bincount(flat, weights=(cols.ravel() + 0.5), minlength=n + 1)
    sum_y = np.bincount(flat, weights=(rows.ravel() + 0.5), minlength=n + 1)
    regions = []
    for label, slices in enumerate(ndimage.find_objects(labels), start=1):
        if slices is None:
            continue
        rs, cs = slices
        regions.append(
            RoomRegion(
                label=label,
                cell_count=int(counts[label]),
                area_m2=float(counts[label] * cell * cell),
                centroid_xy=(
                    float(origin[0] + sum_x[label] / counts[label] * cell),
                    float(origin[1] + sum_y[label] / counts[label] * cell),
                ),
                bbox_min_xy=(origin[0] + cs.start * cell, origin[1] + rs.start * cell),
                bbox_max_xy=(origin[0] + cs.stop * cell, origin[1] + rs.stop * cell),
            )
        )
    return tuple(regions)


# --------------------------------------------------------------------------------- records


@dataclass(frozen=True, slots=True, eq=False)
class FrameImage:
    """The encoded pixels of one frame: its colour image and, when present, its instance ids.

    Two frame images are equal when their frame, size and codecs agree and they decode to the
    same pixels and ids (the payload bytes of a lossless codec may differ between zlib builds).

    Attributes:
        frame_index: the frame.
        height: image rows.
        width: image columns.
        rgb_codec: how :attr:`rgb_payload` is encoded (:data:`ImageCodec`).
        rgb_payload: the encoded colour image.
        instance_ids_codec: how :attr:`instance_ids_payload` is encoded, None without ids.
        instance_ids_payload: the encoded ``(H, W)`` ground-truth instance ids, or None.
    """

    frame_index: int
    height: int
    width: int
    rgb_codec: ImageCodec
    rgb_payload: bytes
    instance_ids_codec: InstanceIdCodec | None = None
    instance_ids_payload: bytes | None = None

    def __post_init__(self) -> None:
        if (self.instance_ids_codec is None) != (self.instance_ids_payload is None):
            raise FormatError(f"frame {self.frame_index}: instance-id codec and payload must be given together")

    @classmethod
    def encode(
        cls,
        frame_index: int,
        rgb: NDArray[np.uint8],
        instance_ids: NDArray[np.integer] | None = None,
        codec: ImageCodec = "zlib",
        jpeg_quality: int = 90,
    ) -> FrameImage:
        """Encode a frame's ``(H, W, 3)`` uint8 image and optional ``(H, W)`` instance ids."""
        height, width = int(rgb.shape[0]), int(rgb.shape[1])
        if instance_ids is not None and instance_ids.shape != (height, width):
            raise FormatError(f"frame {frame_index}: instance ids {instance_ids.shape} do not match the image")
        ids_codec, ids_payload = (None, None) if instance_ids is None else encode_instance_ids(instance_ids)
        return cls(frame_index, height, width, codec, encode_rgb(rgb, codec, jpeg_quality), ids_codec, ids_payload)

    @property
    def rgb(self) -> NDArray[np.uint8]:
        """The decoded ``(H, W, 3)`` uint8 image (read-only)."""
        return decode_rgb(self.rgb_payload, self.rgb_codec, self.height, self.width)

    @property
    def has_instance_ids(self) -> bool:
        """Whether the frame came with ground-truth instance ids."""
        return self.instance_ids_payload is not None

    @property
    def instance_ids(self) -> NDArray[np.int32] | None:
        """The decoded ``(H, W)`` int32 instance ids (read-only), or None."""
        if self.instance_ids_payload is None or self.instance_ids_codec is None:
            return None
        return decode_instance_ids(self.instance_ids_payload, self.instance_ids_codec, self.height, self.width)

    @property
    def nbytes(self) -> int:
        """Bytes held in memory by the payloads."""
        return len(self.rgb_payload) + len(self.instance_ids_payload or b"")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, FrameImage):
            return NotImplemented
        header = (self.frame_index, self.height, self.width, self.rgb_codec, self.instance_ids_codec)
        if header != (other.frame_index, other.height, other.width, other.rgb_codec, other.instance_ids_codec):
            return False
        same_rgb = self.rgb_payload == other.rgb_payload or (
            self.rgb_codec != "jpeg" and np.array_equal(self.rgb, other.rgb)
        )
        same_ids = self.instance_ids_payload == other.instance_ids_payload or _values_equal(
            self.instance_ids, other.instance_ids
        )
        return same_rgb and same_ids

    __hash__ = None  # type: ignore[assignment]  # unhashable; typeshed types object.__hash__ as a method


@dataclass(frozen=True, slots=True, eq=False)
class FrameRecord:
    """One fused frame: when and where it was taken, and its image if the frame store kept it.

    Attributes:
        frame_index: the frame's index in the episode.
        time_s: capture time in seconds.
        world_T_cam: camera-to-world pose (OpenCV camera axes, z-up world).
        intrinsics: the camera.
        image: the encoded image, or None when the frame store did not keep it.
    """

    frame_index: int
    time_s: float
    world_T_cam: Pose
    intrinsics: Intrinsics
    image: FrameImage | None

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, FrameRecord):
            return NotImplemented
        return _records_equal(self, other)

    __hash__ = None  # type: ignore[assignment]  # unhashable; typeshed types object.__hash__ as a method


@dataclass(frozen=True, slots=True, eq=False)
class RoomNode:
    """A room instance ``R<i>`` (world metres, z-up frame).

    Attributes:
        id: ``R<i>``.
        name: readable name (``"kitchen"``, ``"bedroom 2"``; ``"room"`` when untyped).
        room_type: the room's type, or None when no evidence is located in it.
        region_label: its region's label in :attr:`SceneGraph.room_segmentation`.
        area_m2: region area.
        centroid_xy: mean of the region's cell centres.
        bbox_min_xy: lower-left corner of the region's bounding box.
        bbox_max_xy: upper-right corner of the region's bounding box.
        type_scores: accumulated type evidence per room type (:attr:`SceneGraph.room_types` order).
        object_ids: objects assigned to the room, ascending.
        view_ids: views assigned to the room, ascending.
    """

    id: NodeId
    name: str
    room_type: str | None
    region_label: int
    area_m2: float
    centroid_xy: tuple[float, float]
    bbox_min_xy: tuple[float, float]
    bbox_max_xy: tuple[float, float]
    type_scores: Mapping[str, float]
    object_ids: tuple[NodeId, ...]
    view_ids: tuple[NodeId, ...]

    def __post_init__(self) -> None:
        _check_layer(self.id, Layer.ROOM, "RoomNode.id")
        _check_ids(self.object_ids, Layer.OBJECT, f"{self.id}.object_ids")
        _check_ids(self.view_ids, Layer.VIEW, f"{self.id}.view_ids")
        object.__setattr__(self, "type_scores", _read_only(self.type_scores))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RoomNode):
            return NotImplemented
        return _records_equal(self, other)

    __hash__ = None  # type: ignore[assignment]  # unhashable; typeshed types object.__hash__ as a method


@dataclass(frozen=True, slots=True, eq=False)
class ViewNode:
    """A selected view ``V<k>``: frame ``k`` of the episode, kept in the view layer.

    Attributes:
        id: ``V<frame_index>``.
        frame_index: the frame it shows.
        time_s: capture time in seconds.
        world_T_cam: camera-to-world pose (OpenCV camera axes, z-up world).
        intrinsics: the camera.
        object_ids: every object detected in the frame (its row of the visibility matrix).
        represented_object_ids: the objects whose co-visibility context the view stands for
            (its cluster of the view layer's hierarchy, of which it sees at least one object per
            child cluster, not necessarily all; 3D-Mem: the snapshot's cluster, all seen).
        room_ids: rooms the view is assigned to; the room its camera stands in first, when it
            stands in one, then the others ascending.
        image: the frame's encoded image, or None when the frame store did not keep it.
    """

    id: NodeId
    frame_index: int
    time_s: float
    world_T_cam: Pose
    intrinsics: Intrinsics
    object_ids: tuple[NodeId, ...]
    represented_object_ids: tuple[NodeId, ...]
    room_ids: tuple[NodeId, ...]
    image: FrameImage | None

    def __post_init__(self) -> None:
        _check_layer(self.id, Layer.VIEW, "ViewNode.id")
        if self.id.index != self.frame_index:
            raise FormatError(f"view {self.id} must show frame {self.id.index}, got frame {self.frame_index}")
        _check_ids(self.object_ids, Layer.OBJECT, f"{self.id}.object_ids")
        _check_ids(self.represented_object_ids, Layer.OBJECT, f"{self.id}.represented_object_ids")
        _check_ids(self.room_ids[1:], Layer.ROOM, f"{self.id}.room_ids after the first")
        if self.room_ids:
            _check_layer(self.room_ids[0], Layer.ROOM, f"{self.id}.room_ids")
            if self.room_ids[0] in self.room_ids[1:]:
                raise FormatError(f"{self.id}.room_ids repeats {self.room_ids[0]}")
        if self.image is not None and self.image.frame_index != self.frame_index:
            raise FormatError(f"view {self.id} carries the image of frame {self.image.frame_index}")

    @property
    def camera_position(self) -> NDArray[np.float64]:
        """``(3,)`` camera centre in the world (metres)."""
        return self.world_T_cam.translation

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ViewNode):
            return NotImplemented
        return _records_equal(self, other)

    __hash__ = None  # type: ignore[assignment]  # unhashable; typeshed types object.__hash__ as a method


@dataclass(frozen=True, slots=True, eq=False)
class ObjectNode:
    """A fused object ``O<i>`` (world metres, z-up frame); arrays are read-only.

    Attributes:
        id: ``O<i>``.
        label: majority label (ties: higher summed confidence, then alphabetical).
        class_votes: the label votes, best first.
        instance_votes: ground-truth instance ids of its detections, most frequent first
            (empty unless the detector was an oracle).
        confidence: its highest detection confidence.
        bbox_min: ``(3,)`` float64 world axis-aligned box corner.
        bbox_max: ``(3,)`` float64 world axis-aligned box corner.
        points: ``(N, 3)`` float32 world points.
        embedding: ``(D,)`` float32 unit fused embedding, or None.
        n_detections: detections fused into it.
        frame_indices: frames that detected it, ascending (its column of the visibility matrix).
        room_id: the room it is assigned to, or None.
        room_posterior: ``P(room type | views)`` per room type (:attr:`SceneGraph.room_types`
            order; the prior while no view gave evidence).
        best_crop: the image evidence that best captures it.
        crop_instance_ids: ``(h, w)`` int32 instance ids under :attr:`best_crop`'s padded box,
            or None when that frame had no instance ids (the visual oracle reads them).
    """

    id: NodeId
    label: str
    class_votes: tuple[ClassVote, ...]
    instance_votes: tuple[InstanceVote, ...]
    confidence: float
    bbox_min: NDArray[np.float64]
    bbox_max: NDArray[np.float64]
    points: NDArray[np.float32]
    embedding: NDArray[np.float32] | None
    n_detections: int
    frame_indices: tuple[int, ...]
    room_id: NodeId | None
    room_posterior: Mapping[str, float]
    best_crop: ObjectCrop
    crop_instance_ids: NDArray[np.int32] | None

    def __post_init__(self) -> None:
        _check_layer(self.id, Layer.OBJECT, "ObjectNode.id")
        if self.points.dtype != np.float32 or self.points.ndim != 2 or self.points.shape[1] != 3:
            raise FormatError(f"{self.id}: points must be float32 (N, 3), got {self.points.dtype} {self.points.shape}")
        for name in ("bbox_min", "bbox_max"):
            corner = getattr(self, name)
            if corner.dtype != np.float64 or corner.shape != (3,):
                raise FormatError(f"{self.id}: {name} must be float64 (3,), got {corner.dtype} {corner.shape}")
        if self.embedding is not None and (self.embedding.dtype != np.float32 or self.embedding.ndim != 1):
            raise FormatError(
                f"{self.id}: an embedding is a float32 vector, got {self.embedding.dtype} {self.embedding.shape}"
            )
        if self.room_id is not None:
            _check_layer(self.room_id, Layer.ROOM, f"{self.id}.room_id")
        if self.best_crop.frame_index not in self.frame_indices:
            raise FormatError(
                f"{self.id}: its best crop comes from frame {self.best_crop.frame_index}, which did not detect it"
            )
        if self.crop_instance_ids is not None and self.crop_instance_ids.shape != self.best_crop.pixels.shape[:2]:
            raise FormatError(
                f"{self.id}: crop instance ids {self.crop_instance_ids.shape} do not match the crop "
                f"{self.best_crop.pixels.shape[:2]}"
            )
        object.__setattr__(self, "room_posterior", _read_only(self.room_posterior))

    @property
    def center(self) -> NDArray[np.float64]:
        """``(3,)`` centre of the world box (metres)."""
        return (self.bbox_min + self.bbox_max) / 2.0

    @property
    def instance_id(self) -> int | None:
        """The most frequent ground-truth instance id, None without oracle input."""
        return self.instance_votes[0].instance_id if self.instance_votes else None

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ObjectNode):
            return NotImplemented
        return _records_equal(self, other)

    __hash__ = None  # type: ignore[assignment]  # unhashable; typeshed types object.__hash__ as a method


#: Any node of the graph.
GraphNode: TypeAlias = "RoomNode | ViewNode | ObjectNode"


@dataclass(frozen=True, slots=True)
class GraphSummary:
    """Node and frame counts of a graph."""

    rooms: int
    views: int
    frames_seen: int
    objects: int
