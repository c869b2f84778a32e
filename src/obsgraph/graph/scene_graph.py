"""The read-side scene graph: room, view and object node records in one immutable container.

A :class:`SceneGraph` is what the rest of the system reads (retrieval, exploration, viz, the
agent). :class:`~obsgraph.graph.builder.GraphBuilder` produces a new one after every update; it
never changes afterwards, so callers may keep it while the builder moves on. Node ids print as
``R3`` / ``V12`` / ``O7`` (:mod:`obsgraph.core.ids`):

- ``O<i>``: object ``i`` of the object layer (indices are stable, holes are never reused);
- ``V<k>``: the view taken at frame ``k`` of the episode (:attr:`Observation.frame_index`), so a
  view keeps its id across updates and names the frame it shows;
- ``R<i>``: room instance ``i`` of the room layer (stable across re-segmentations where the
  regions overlap).

Edges: a view sees the objects of its row of the visibility matrix (``object_ids``) and
represents the objects of its co-visibility cluster (``represented_object_ids``); a room holds
the objects assigned to it and the views assigned to it; every edge is stored on both ends and
the container checks that both ends agree (:class:`~obsgraph.core.FormatError` otherwise).

Frame images are kept encoded (:class:`FrameImage`: raw, zlib or JPEG bytes for the colour
image, zlib for the instance ids) and decoded on access, so a graph over a long episode stays
small; which frames have images is the builder's frame-store policy.
"""

from __future__ import annotations

import dataclasses
import io
import zlib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal, TypeAlias, TypeVar

import numpy as np
from numpy.typing import NDArray
from PIL import Image

from obsgraph.core.errors import FormatError, NodeNotFound
from obsgraph.core.geometry import Intrinsics, Pose
from obsgraph.core.ids import Layer, NodeId
from obsgraph.graph.objects import ClassVote, InstanceVote, ObjectCrop
from obsgraph.graph.rooms import RoomSegmentation

__all__ = [
    "FrameImage",
    "FrameRecord",
    "GraphNode",
    "GraphSummary",
    "ImageCodec",
    "InstanceIdCodec",
    "ObjectNode",
    "RoomNode",
    "SceneGraph",
    "ViewNode",
    "decode_instance_ids",
    "decode_rgb",
    "encode_instance_ids",
    "encode_rgb",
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
        raise FormatError(f"{width}x{height} instance ids ({codec}) need {height * width * np.dtype(dtype).itemsize} "
                          f"bytes, got {len(data)}")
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
            raise FormatError(f"{self.id}: an embedding is a float32 vector, got {self.embedding.dtype} {self.embedding.shape}")
        if self.room_id is not None:
            _check_layer(self.room_id, Layer.ROOM, f"{self.id}.room_id")
        if self.best_crop.frame_index not in self.frame_indices:
            raise FormatError(f"{self.id}: its best crop comes from frame {self.best_crop.frame_index}, "
                              f"which did not detect it")
        if self.crop_instance_ids is not None and self.crop_instance_ids.shape != self.best_crop.pixels.shape[:2]:
            raise FormatError(f"{self.id}: crop instance ids {self.crop_instance_ids.shape} do not match the crop "
                              f"{self.best_crop.pixels.shape[:2]}")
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
_NodeT = TypeVar("_NodeT", RoomNode, ViewNode, ObjectNode)


@dataclass(frozen=True, slots=True)
class GraphSummary:
    """Node and frame counts of a graph."""

    rooms: int
    views: int
    frames_seen: int
    objects: int


# ------------------------------------------------------------------------------- container


class SceneGraph:
    """The three-layer observation-centric scene graph, read-only (module docstring).

    Args:
        rooms: room nodes.
        views: view nodes.
        objects: object nodes.
        frames: every fused frame, in fusion order.
        room_types: the room types of the posteriors and type scores, in order.
        room_segmentation: the top-down room segmentation the room regions come from, or None.

    Raises:
        FormatError: repeated ids, dangling references, or edges whose two ends disagree.

    >>> graph = SceneGraph()
    >>> graph.summary()
    GraphSummary(rooms=0, views=0, frames_seen=0, objects=0)
    """

    __slots__ = (
        "_rooms", "_views", "_objects", "_frames", "_room_types", "_segmentation", "_views_of_object",
    )

    def __init__(
        self,
        rooms: Iterable[RoomNode] = (),
        views: Iterable[ViewNode] = (),
        objects: Iterable[ObjectNode] = (),
        frames: Iterable[FrameRecord] = (),
        room_types: Sequence[str] = (),
        room_segmentation: RoomSegmentation | None = None,
    ) -> None:
        self._rooms = _by_id(rooms, RoomNode)
        self._views = _by_id(views, ViewNode)
        self._objects = _by_id(objects, ObjectNode)
        frame_list = list(frames)
        self._frames = MappingProxyType({record.frame_index: record for record in frame_list})
        if len(self._frames) != len(frame_list):
            raise FormatError("a frame appears twice in the graph")
        self._room_types = tuple(room_types)
        self._segmentation = room_segmentation
        self._views_of_object = self._check_links()

    def _check_links(self) -> Mapping[NodeId, tuple[NodeId, ...]]:
        """Raise :class:`FormatError` unless every reference resolves and both ends of each edge agree."""
        types = set(self._room_types)
        seen_by: dict[NodeId, list[NodeId]] = {o: [] for o in self._objects}
        for view in self._views.values():
            frame = self._frames.get(view.frame_index)
            if frame is None:
                raise FormatError(f"{view.id} shows frame {view.frame_index}, which the graph has no record of")
            for what, ids in (("sees", view.object_ids), ("represents", view.represented_object_ids)):
                missing = [str(o) for o in ids if o not in self._objects]
                if missing:
                    raise FormatError(f"{view.id} {what} objects {missing} that are not in the graph")
            for o in view.object_ids:
                seen_by[o].append(view.id)
            for r in view.room_ids:
                room = self._rooms.get(r)
                if room is None or view.id not in room.view_ids:
                    raise FormatError(f"{view.id} is assigned to {r}, which does not list it")
        for room in self._rooms.values():
            for v in room.view_ids:
                if v not in self._views or room.id not in self._views[v].room_ids:
                    raise FormatError(f"{room.id} lists {v}, which is not a view assigned to it")
            for o in room.object_ids:
                if o not in self._objects or self._objects[o].room_id != room.id:
                    raise FormatError(f"{room.id} lists {o}, which is not an object assigned to it")
            if set(room.type_scores) != types or (room.room_type is not None and room.room_type not in types):
                raise FormatError(f"{room.id}: type scores and type must use the graph's room types")
        for obj in self._objects.values():
            if obj.room_id is not None and (obj.room_id not in self._rooms or obj.id not in self._rooms[obj.room_id].object_ids):
                raise FormatError(f"{obj.id} is assigned to {obj.room_id}, which does not list it")
            if list(obj.room_posterior) != list(self._room_types):
                raise FormatError(f"{obj.id}: the room posterior must cover the graph's room types in order")
            missing_frames = [f for f in obj.frame_indices if f not in self._frames]
            if missing_frames:
                raise FormatError(f"{obj.id} was detected in frames {missing_frames} the graph has no record of")
        return MappingProxyType({o: tuple(sorted(vs)) for o, vs in seen_by.items()})

    # ---------------------------------------------------------------------------- layers

    @property
    def rooms(self) -> Mapping[NodeId, RoomNode]:
        """Read-only mapping room id -> node, ascending ids."""
        return self._rooms

    @property
    def views(self) -> Mapping[NodeId, ViewNode]:
        """Read-only mapping view id -> node, ascending ids (i.e. by frame index)."""
        return self._views

    @property
    def objects(self) -> Mapping[NodeId, ObjectNode]:
        """Read-only mapping object id -> node, ascending ids."""
        return self._objects

    @property
    def frames(self) -> Mapping[int, FrameRecord]:
        """Read-only mapping frame index -> record of every fused frame, in fusion order."""
        return self._frames

    @property
    def frame_indices(self) -> tuple[int, ...]:
        """Every fused frame's index, in fusion order (the rows of the visibility matrix)."""
        return tuple(self._frames)

    @property
    def n_frames_seen(self) -> int:
        """Number of frames fused into the graph."""
        return len(self._frames)

    @property
    def room_types(self) -> tuple[str, ...]:
        """The room types of posteriors and type scores, in order."""
        return self._room_types

    @property
    def room_segmentation(self) -> RoomSegmentation | None:
        """The top-down room segmentation (labels grid), or None before the first one."""
        return self._segmentation

    def summary(self) -> GraphSummary:
        """Counts of rooms, views, fused frames and objects."""
        return GraphSummary(len(self._rooms), len(self._views), len(self._frames), len(self._objects))

    # ---------------------------------------------------------------------------- lookups

    def has_node(self, node_id: NodeId | str) -> bool:
        """Whether the node exists; ``node_id`` may be a :class:`NodeId` or text like ``"V12"``."""
        return self.find_node(node_id) is not None

    def find_node(self, node_id: NodeId | str) -> GraphNode | None:
        """The node, or None (text ids that do not parse raise :class:`FormatError`)."""
        node_id = _as_id(node_id)
        table: Mapping[NodeId, Any] = {
            Layer.ROOM: self._rooms, Layer.VIEW: self._views, Layer.OBJECT: self._objects,
        }[node_id.layer]
        return table.get(node_id)

    def get_node(self, node_id: NodeId | str) -> GraphNode:
        """The node; raises :class:`NodeNotFound`."""
        node = self.find_node(node_id)
        if node is None:
            raise NodeNotFound(f"{node_id} is not a node of the graph ({self._describe()})")
        return node

    def get_room(self, room_id: NodeId | str) -> RoomNode:
        """The room node; raises :class:`NodeNotFound` (also for an id of another layer)."""
        return self._get(room_id, Layer.ROOM, self._rooms)

    def get_view(self, view_id: NodeId | str) -> ViewNode:
        """The view node; raises :class:`NodeNotFound` (also for an id of another layer)."""
        return self._get(view_id, Layer.VIEW, self._views)

    def get_object(self, object_id: NodeId | str) -> ObjectNode:
        """The object node; raises :class:`NodeNotFound` (also for an id of another layer)."""
        return self._get(object_id, Layer.OBJECT, self._objects)

    def has_frame_image(self, frame_index: int) -> bool:
        """Whether the frame store kept the image of frame ``frame_index``."""
        return self.find_frame_image(frame_index) is not None

    def find_frame_image(self, frame_index: int) -> FrameImage | None:
        """The encoded image of a fused frame, or None (not fused, or not kept)."""
        record = self._frames.get(frame_index)
        return None if record is None else record.image

    def get_frame_image(self, frame_index: int) -> FrameImage:
        """The encoded image of a fused frame; raises :class:`NodeNotFound` when it is not there."""
        image = self.find_frame_image(frame_index)
        if image is None:
            state = "was not kept by the frame store" if frame_index in self._frames else "was never fused"
            raise NodeNotFound(f"the image of frame {frame_index} {state}")
        return image

    # ---------------------------------------------------------------------------- relations

    def views_of_room(self, room_id: NodeId | str) -> tuple[ViewNode, ...]:
        """The views assigned to a room, ascending."""
        return tuple(self._views[v] for v in self.get_room(room_id).view_ids)

    def objects_of_room(self, room_id: NodeId | str) -> tuple[ObjectNode, ...]:
        """The objects assigned to a room, ascending."""
        return tuple(self._objects[o] for o in self.get_room(room_id).object_ids)

    def objects_of_view(self, view_id: NodeId | str) -> tuple[ObjectNode, ...]:
        """The objects a view sees (its row of the visibility matrix), ascending."""
        return tuple(self._objects[o] for o in self.get_view(view_id).object_ids)

    def rooms_of_view(self, view_id: NodeId | str) -> tuple[RoomNode, ...]:
        """The rooms a view is assigned to, its camera's room first (:attr:`ViewNode.room_ids`)."""
        return tuple(self._rooms[r] for r in self.get_view(view_id).room_ids)

    def views_of_object(self, object_id: NodeId | str) -> tuple[ViewNode, ...]:
        """The selected views that see an object, ascending."""
        return tuple(self._views[v] for v in self._views_of_object[self.get_object(object_id).id])

    def room_of_object(self, object_id: NodeId | str) -> RoomNode | None:
        """The room an object is assigned to, or None."""
        room = self.get_object(object_id).room_id
        return None if room is None else self._rooms[room]

    def classes_of_views(self, view_ids: Iterable[NodeId | str]) -> frozenset[str]:
        """The labels of the objects the given views see."""
        return frozenset(self._objects[o].label for v in view_ids for o in self.get_view(v).object_ids)

    # ---------------------------------------------------------------------------- persistence

    def save(self, directory: str | Path) -> None:
        """Write the graph to ``directory`` (:func:`obsgraph.graph.io.save_graph`)."""
        from obsgraph.graph.io import save_graph

        save_graph(self, directory)

    @classmethod
    def load(cls, directory: str | Path) -> SceneGraph:
        """Read a graph written by :meth:`save` (:func:`obsgraph.graph.io.load_graph`)."""
        from obsgraph.graph.io import load_graph

        return load_graph(directory)

    def to_plain_json(self) -> dict[str, Any]:
        """Plain JSON rooms -> views -> objects (:func:`obsgraph.graph.io.export_json`)."""
        from obsgraph.graph.io import export_json

        return export_json(self)

    # ---------------------------------------------------------------------------- dunder

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SceneGraph):
            return NotImplemented
        if self._room_types != other._room_types or list(self._frames) != list(other._frames):
            return False
        if (self._segmentation is None) != (other._segmentation is None):
            return False
        if self._segmentation is not None and self._segmentation != other._segmentation:
            return False
        tables: tuple[tuple[Mapping[Any, Any], Mapping[Any, Any]], ...] = (
            (self._rooms, other._rooms),
            (self._views, other._views),
            (self._objects, other._objects),
            (self._frames, other._frames),
        )
        return all(list(mine) == list(theirs) and all(mine[k] == theirs[k] for k in mine) for mine, theirs in tables)

    __hash__ = None  # type: ignore[assignment]  # unhashable; typeshed types object.__hash__ as a method

    def __repr__(self) -> str:
        return f"SceneGraph({self._describe()})"

    def _describe(self) -> str:
        s = self.summary()
        return f"{s.rooms} rooms, {s.views} views, {s.objects} objects, {s.frames_seen} frames"

    def _get(self, node_id: NodeId | str, layer: Layer, table: Mapping[NodeId, _NodeT]) -> _NodeT:
        parsed = _as_id(node_id)
        node = table.get(parsed) if parsed.layer is layer else None
        if node is None:
            raise NodeNotFound(f"{parsed} is not a {layer.name.lower()} of the graph ({self._describe()})")
        return node


def _as_id(node_id: NodeId | str) -> NodeId:
    if isinstance(node_id, NodeId):
        return node_id
    if isinstance(node_id, str):
        return NodeId.parse(node_id)
    raise FormatError(f"a node id is a NodeId or text like 'V12', got {node_id!r}")


def _by_id(nodes: Iterable[object], kind: type[_NodeT]) -> Mapping[NodeId, _NodeT]:
    table: dict[NodeId, _NodeT] = {}
    for node in nodes:
        if not isinstance(node, kind):
            raise FormatError(f"expected {kind.__name__} records, got {type(node).__name__}")
        if node.id in table:
            raise FormatError(f"node {node.id} appears twice in the graph")
        table[node.id] = node
    return MappingProxyType(dict(sorted(table.items())))
