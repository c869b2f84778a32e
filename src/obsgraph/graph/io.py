"""Persistence of scene graphs (and of whole builders) and the plain JSON export (DESIGN §4).

A saved graph is a directory::

    graph.json    {"format": "obsgraph", "version": 1, "created_by": "obsgraph 0.1.0",
                   "config": {...} | null, "room_types": [...], "segmentation": {...} | null,
                   "frames": [...], "nodes": {"rooms": [...], "views": [...], "objects": [...]},
                   "layers": {...} | null}
    arrays.npz    object points, boxes, embeddings and room posteriors, the visibility matrix as
                  COO arrays (frame index, object index), the room segmentation labels, and the
                  layer states' arrays (``layers.<layer>.<name>``)
    images/       frame_000012.png (.jpg for frames kept as JPEG, written byte for byte) and
                  frame_000012_ids.png (16-bit; .npz when an id is outside [0, 65535]) per
                  stored frame; crop_O7.png and crop_O7_ids.png per object

Numbers in graph.json are written with Python's shortest round-tripping float repr, arrays and
PNGs are lossless, and JPEG frames are written as they are kept in memory, so :func:`load_graph`
returns a graph equal (:meth:`SceneGraph.__eq__`) to the one saved. A builder save
(:func:`save_graph` of a :class:`~obsgraph.graph.builder.GraphBuilder`) also holds the config and
the three layers' states in ``layers``, from which :meth:`GraphBuilder.load` resumes building.

Writes are atomic: everything goes to a temporary sibling directory, graph.json last, which
then replaces the target. Reading checks the header first: another ``format``, or a ``version``
newer than :data:`GRAPH_VERSION`, raises :class:`~obsgraph.core.FormatError` with the reason.

:func:`export_json` gives plain JSON for people: rooms -> views -> objects, with ids as ``"R3"``,
``"V12"``, ``"O7"``, labels, positions and the image file names of the saved layout. Its node
fields (:func:`room_entry`, :func:`view_entry`, :func:`object_entry`) are also those of the
node-link export of :mod:`obsgraph.graph.export`.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import uuid
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Protocol, TypeAlias

import numpy as np
import pydantic
from numpy.typing import NDArray
from PIL import Image

from obsgraph import __version__
from obsgraph.core.checks import is_integer
from obsgraph.core.documents import RecordDocument, record_array, record_document
from obsgraph.core.errors import FormatError
from obsgraph.core.geometry import IntrinsicsDocument, Pose, check_rigid
from obsgraph.core.ids import Layer, NodeId
from obsgraph.core.paths import contained_path
from obsgraph.graph.nodes import (
    ClassVoteDocument,
    CropHeader,
    FrameImage,
    FrameRecord,
    InstanceVoteDocument,
    LayerState,
    ObjectCrop,
    ObjectNode,
    RoomNode,
    SegmentationDocument,
    ViewNode,
    decode_rgb,
    encode_instance_ids,
    encode_rgb,
)
from obsgraph.graph.scene_graph import SceneGraph

__all__ = [
    "ARRAYS_FILE",
    "EXPORT_FORMAT",
    "EXPORT_VERSION",
    "GRAPH_FILE",
    "GRAPH_FORMAT",
    "GRAPH_VERSION",
    "IMAGES_DIR",
    "BuilderLike",
    "GraphBuilderState",
    "StoredLayerState",
    "crop_image_file",
    "export_json",
    "frame_image_file",
    "load_builder_state",
    "load_graph",
    "object_entry",
    "room_entry",
    "save_graph",
    "view_entry",
]

#: The ``format`` field of graph.json.
GRAPH_FORMAT = "obsgraph"
#: The newest graph.json ``version`` this code reads, and the one it writes.
GRAPH_VERSION = 1
#: The ``format`` and ``version`` fields of :func:`export_json` documents.
EXPORT_FORMAT = "obsgraph-export"
EXPORT_VERSION = 1
#: File names of the layout (module docstring).
GRAPH_FILE = "graph.json"
ARRAYS_FILE = "arrays.npz"
IMAGES_DIR = "images"


# ----------------------------------------------------------------------------------- records


#: One layer's state as plain data, as ``ObjectLayer.to_state()`` and the like return it.
StoredLayerState: TypeAlias = LayerState


@dataclass(frozen=True, slots=True, eq=False)
class GraphBuilderState:
    """A whole :class:`~obsgraph.graph.builder.GraphBuilder` as plain data.

    Attributes:
        config: the builder's config as plain data.
        graph: its current graph (frames and their images included).
        object_layer: the object layer's state.
        room_layer: the room layer's state.
        view_selector_kind: ``"obsgraph"`` or ``"3dmem"`` (or a custom selector's import path).
        view_selector: the view selector's state.
    """

    config: dict[str, Any]
    graph: SceneGraph
    object_layer: StoredLayerState
    room_layer: StoredLayerState
    view_selector_kind: str
    view_selector: StoredLayerState


class BuilderLike(Protocol):
    """Anything :func:`save_graph` saves with its state (a ``GraphBuilder``)."""

    def to_state(self) -> GraphBuilderState:
        """The whole builder as plain data."""
        ...


def frame_image_file(frame_index: int, suffix: str = ".png") -> str:
    """Relative path of a frame's image in a saved graph (``images/frame_000012.png``)."""
    return f"{IMAGES_DIR}/frame_{frame_index:06d}{suffix}"


def crop_image_file(node_id: NodeId, suffix: str = ".png") -> str:
    """Relative path of an object's best-crop image in a saved graph (``images/crop_O7.png``)."""
    return f"{IMAGES_DIR}/crop_{node_id}{suffix}"


_RGB_SUFFIX = {"raw": ".png", "zlib": ".png", "jpeg": ".jpg"}
#: zlib level of the PNGs written (1: fast; rendered frames still shrink ~30×).
_PNG_COMPRESS_LEVEL = 1


def _png_bytes(array: NDArray[Any]) -> bytes:
    """A PNG file of an ``(H, W, 3)`` uint8 or ``(H, W)`` uint16 array."""
    buffer = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(array)).save(buffer, format="PNG", compress_level=_PNG_COMPRESS_LEVEL)
    return buffer.getvalue()


def _read_png(payload: bytes, name: str, shape: tuple[int, ...]) -> NDArray[Any]:
    """The array of a PNG written by :func:`_png_bytes`: uint8 RGB for 3-D shapes, else 16-bit ids as int32."""
    try:
        with Image.open(io.BytesIO(payload)) as image:
            if image.format != "PNG" or image.mode != ("RGB" if len(shape) == 3 else "I;16"):
                raise FormatError(
                    f"{name} is not a {'RGB' if len(shape) == 3 else '16-bit'} PNG ({image.format} {image.mode})"
                )
            array = np.asarray(image)
    except (OSError, ValueError, Image.DecompressionBombError) as exc:
        raise FormatError(f"cannot decode {name}: {exc}") from exc
    if array.shape != shape:
        raise FormatError(f"{name} has shape {array.shape}, expected {shape}")
    return array if len(shape) == 3 else array.astype(np.int32)


def _ids_file(instance_ids: NDArray[np.int32]) -> tuple[str, bytes]:
    """``(suffix, file bytes)`` of an instance-id buffer: a 16-bit PNG when the ids fit, else ``.npz``."""
    if not instance_ids.size or (instance_ids.min() >= 0 and instance_ids.max() <= np.iinfo(np.uint16).max):
        return "_ids.png", _png_bytes(instance_ids.astype(np.uint16))
    buffer = io.BytesIO()
    np.savez_compressed(buffer, instance_ids=instance_ids.astype(np.int32))
    return "_ids.npz", buffer.getvalue()


def _read_ids_file(payload: bytes, name: str, shape: tuple[int, int]) -> NDArray[np.int32]:
    if name.endswith("_ids.png"):
        ids = _read_png(payload, name, shape)
    elif name.endswith("_ids.npz"):
        try:
            with np.load(io.BytesIO(payload), allow_pickle=False) as archive:
                ids = np.asarray(archive["instance_ids"], np.int32)
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
            raise FormatError(f"{name} is not an instance-id .npz file: {exc}") from exc
        if ids.shape != shape:
            raise FormatError(f"{name} has shape {ids.shape}, expected {shape}")
    else:
        raise FormatError(f"instance ids are stored as *_ids.png or *_ids.npz, got {name!r}")
    ids.setflags(write=False)
    return ids


# ------------------------------------------------------------------------------ documents


class _Strict(pydantic.BaseModel):
    model_config = pydantic.ConfigDict(extra="forbid")


class _ImageDoc(_Strict):
    rgb: str
    rgb_codec: Literal["raw", "zlib", "jpeg"]
    height: pydantic.PositiveInt
    width: pydantic.PositiveInt
    instance_ids: str | None


class _FrameDoc(_Strict):
    frame_index: pydantic.NonNegativeInt
    time_s: float
    world_T_cam: list[list[float]]
    intrinsics: IntrinsicsDocument
    image: _ImageDoc | None


class _RoomDoc(_Strict):
    id: str
    name: str
    room_type: str | None
    region_label: pydantic.PositiveInt
    area_m2: float
    centroid_xy: tuple[float, float]
    bbox_min_xy: tuple[float, float]
    bbox_max_xy: tuple[float, float]
    type_scores: list[float]
    object_ids: list[str]
    view_ids: list[str]


class _ViewDoc(_Strict):
    id: str
    frame_index: pydantic.NonNegativeInt
    object_ids: list[str]
    represented_object_ids: list[str]
    room_ids: list[str]


@dataclass(frozen=True, slots=True, eq=False)
class _SavedCrop(CropHeader):
    """A best crop in graph.json: its header and the files of its pixels and instance ids."""

    image: str
    instance_ids: str | None


class _ObjectDoc(_Strict):
    id: str
    label: str
    class_votes: list[ClassVoteDocument] = pydantic.Field(min_length=1)
    instance_votes: list[InstanceVoteDocument]
    confidence: float
    n_detections: pydantic.PositiveInt
    has_embedding: bool
    room_id: str | None
    best_crop: Annotated[_SavedCrop, RecordDocument()]


class _NodesDoc(_Strict):
    rooms: list[_RoomDoc]
    views: list[_ViewDoc]
    objects: list[_ObjectDoc]


class _SelectorDoc(_Strict):
    kind: str
    document: dict[str, Any]


class _LayersDoc(_Strict):
    objects: dict[str, Any]
    rooms: dict[str, Any]
    view_selector: _SelectorDoc


class _GraphDoc(_Strict):
    format: str
    version: int
    created_by: str
    config: dict[str, Any] | None
    room_types: list[str]
    segmentation: SegmentationDocument | None
    frames: list[_FrameDoc]
    nodes: _NodesDoc
    layers: _LayersDoc | None


# ----------------------------------------------------------------------------------- saving


def save_graph(source: SceneGraph | BuilderLike, directory: str | Path) -> None:
    """Write a graph, or a builder with its whole state, to ``directory`` (module docstring).

    The directory is created, or its previous save replaced (other files in it are kept).

    Raises:
        FormatError: ``directory`` exists and is neither empty nor an obsgraph save, or a
            builder's view selector cannot be saved.
    """
    if isinstance(source, SceneGraph):
        graph, builder_state = source, None
    elif callable(getattr(source, "to_state", None)):
        builder_state = source.to_state()
        if not isinstance(builder_state, GraphBuilderState):
            raise FormatError(f"{type(source).__name__}.to_state() did not return a GraphBuilderState")
        graph = builder_state.graph
    else:
        raise FormatError(f"save_graph takes a SceneGraph or a GraphBuilder, got {type(source).__name__}")
    _write_atomically(Path(directory), lambda target: _write(graph, builder_state, target))


def _write(graph: SceneGraph, state: GraphBuilderState | None, target: Path) -> None:
    (target / IMAGES_DIR).mkdir()
    arrays = _node_arrays(graph)
    document: dict[str, Any] = {
        "format": GRAPH_FORMAT,
        "version": GRAPH_VERSION,
        "created_by": f"obsgraph {__version__}",
        "config": None if state is None else state.config,
        "room_types": list(graph.room_types),
        "segmentation": None,
        "frames": [_write_frame(record, target) for record in graph.frames.values()],
        "nodes": {
            "rooms": [_room_document(room, graph.room_types) for room in graph.rooms.values()],
            "views": [_view_document(view) for view in graph.views.values()],
            "objects": [_write_object(obj, target) for obj in graph.objects.values()],
        },
        "layers": None,
    }
    segmentation = graph.room_segmentation
    if segmentation is not None:
        document["segmentation"] = SegmentationDocument.of(segmentation).model_dump(mode="json")
        arrays["rooms.segmentation_labels"] = np.asarray(segmentation.labels, np.int32)
    if state is not None:
        layers = {"objects": state.object_layer, "rooms": state.room_layer, "views": state.view_selector}
        for layer, layer_state in layers.items():
            for name, array in layer_state.arrays.items():
                arrays[f"layers.{layer}.{name}"] = np.asarray(array)
        document["layers"] = {
            "objects": state.object_layer.document,
            "rooms": state.room_layer.document,
            "view_selector": {"kind": state.view_selector_kind, "document": state.view_selector.document},
        }
    try:
        text = json.dumps(document, indent=1, allow_nan=False)
    except ValueError as exc:
        raise FormatError(f"the graph holds a non-finite number and cannot be saved: {exc}") from exc
    with open(target / ARRAYS_FILE, "wb") as handle:
        np.savez(handle, **arrays)  # type: ignore[arg-type]  # mypy matches **arrays to allow_pickle: bool
    (target / GRAPH_FILE).write_text(text)


def _write_atomically(directory: Path, write: Callable[[Path], None]) -> None:
    """Run ``write`` on a fresh temporary sibling of ``directory``, then swap it into place,
    keeping the entries of the old ``directory`` that the new save does not write."""
    if directory.exists():
        is_save = directory.is_dir() and (not any(directory.iterdir()) or (directory / GRAPH_FILE).is_file())
        if not is_save:
            raise FormatError(f"{directory} exists and is not an obsgraph save; refusing to replace it")
    directory.parent.mkdir(parents=True, exist_ok=True)
    temporary = directory.parent / f".{directory.name}.{uuid.uuid4().hex}.tmp"
    temporary.mkdir()
    try:
        write(temporary)
        if directory.exists():
            # Files the save does not write (a report, notes, the build record) move over: a
            # save replaces the graph, never what else the folder holds.
            for entry in directory.iterdir():
                if not (temporary / entry.name).exists():
                    os.replace(entry, temporary / entry.name)
            old = directory.parent / f".{directory.name}.{uuid.uuid4().hex}.old"
            os.replace(directory, old)
            os.replace(temporary, directory)
            shutil.rmtree(old)
        else:
            os.replace(temporary, directory)
    except BaseException:
        shutil.rmtree(temporary, ignore_errors=True)
        raise


def _node_arrays(graph: SceneGraph) -> dict[str, NDArray[Any]]:
    objects = list(graph.objects.values())
    dims = {obj.embedding.shape[0] for obj in objects if obj.embedding is not None}
    if len(dims) > 1:
        raise FormatError(f"object embeddings of several lengths {sorted(dims)} cannot be saved together")
    dim = dims.pop() if dims else 0
    embeddings = np.zeros((len(objects), dim), np.float32)
    for row, obj in enumerate(objects):
        if obj.embedding is not None:
            embeddings[row] = obj.embedding
    pairs = [(f, obj.id.index) for obj in objects for f in obj.frame_indices]
    return {
        "objects.points": np.concatenate([o.points for o in objects]) if objects else np.zeros((0, 3), np.float32),
        "objects.point_counts": np.array([len(o.points) for o in objects], np.int64),
        "objects.bbox_min": np.array([o.bbox_min for o in objects], np.float64).reshape(-1, 3),
        "objects.bbox_max": np.array([o.bbox_max for o in objects], np.float64).reshape(-1, 3),
        "objects.embeddings": embeddings,
        "objects.room_posteriors": np.array([list(o.room_posterior.values()) for o in objects], np.float64).reshape(
            len(objects), len(graph.room_types)
        ),
        "visibility.frame_indices": np.array([f for f, _ in pairs], np.int64),
        "visibility.object_indices": np.array([o for _, o in pairs], np.int64),
    }


def _write_frame(record: FrameRecord, target: Path) -> dict[str, Any]:
    image = record.image
    image_document = None
    if image is not None:
        rgb_name = frame_image_file(record.frame_index, _RGB_SUFFIX[image.rgb_codec])
        payload = image.rgb_payload if image.rgb_codec == "jpeg" else _png_bytes(image.rgb)
        (target / rgb_name).write_bytes(payload)
        ids_name = None
        ids = image.instance_ids
        if ids is not None:
            suffix, payload = _ids_file(ids)
            ids_name = frame_image_file(record.frame_index, suffix)
            (target / ids_name).write_bytes(payload)
        image_document = {
            "rgb": rgb_name,
            "rgb_codec": image.rgb_codec,
            "height": image.height,
            "width": image.width,
            "instance_ids": ids_name,
        }
    return {
        "frame_index": record.frame_index,
        "time_s": record.time_s,
        "world_T_cam": record.world_T_cam.to_list(),
        "intrinsics": record.intrinsics.to_dict(),
        "image": image_document,
    }


def _room_document(room: RoomNode, room_types: tuple[str, ...]) -> dict[str, Any]:
    return {
        "id": str(room.id),
        "name": room.name,
        "room_type": room.room_type,
        "region_label": room.region_label,
        "area_m2": room.area_m2,
        "centroid_xy": list(room.centroid_xy),
        "bbox_min_xy": list(room.bbox_min_xy),
        "bbox_max_xy": list(room.bbox_max_xy),
        "type_scores": [room.type_scores[t] for t in room_types],
        "object_ids": [str(o) for o in room.object_ids],
        "view_ids": [str(v) for v in room.view_ids],
    }


def _view_document(view: ViewNode) -> dict[str, Any]:
    return {
        "id": str(view.id),
        "frame_index": view.frame_index,
        "object_ids": [str(o) for o in view.object_ids],
        "represented_object_ids": [str(o) for o in view.represented_object_ids],
        "room_ids": [str(r) for r in view.room_ids],
    }


def _write_object(obj: ObjectNode, target: Path) -> dict[str, Any]:
    crop = obj.best_crop
    crop_name = crop_image_file(obj.id)
    (target / crop_name).write_bytes(_png_bytes(crop.pixels))
    ids_name = None
    if obj.crop_instance_ids is not None:
        suffix, payload = _ids_file(obj.crop_instance_ids)
        ids_name = crop_image_file(obj.id, suffix)
        (target / ids_name).write_bytes(payload)
    return {
        "id": str(obj.id),
        "label": obj.label,
        "class_votes": [record_array(vote) for vote in obj.class_votes],
        "instance_votes": [record_array(vote) for vote in obj.instance_votes],
        "confidence": obj.confidence,
        "n_detections": obj.n_detections,
        "has_embedding": obj.embedding is not None,
        "room_id": None if obj.room_id is None else str(obj.room_id),
        "best_crop": record_document(_SavedCrop(**crop.header(), image=crop_name, instance_ids=ids_name)),
    }


# ---------------------------------------------------------------------------------- loading


def load_graph(directory: str | Path) -> SceneGraph:
    """Read the graph of a save (graph-only or builder).

    Raises:
        FormatError: the save is missing, malformed or of another version, a frame pose is not
            rigid (:func:`~obsgraph.core.geometry.check_rigid`), or a file it names lies outside
            ``directory`` (also through a symbolic link in ``images/``).
    """
    document, arrays = _read(Path(directory))
    return _graph_from(document, arrays, Path(directory))


def load_builder_state(directory: str | Path) -> GraphBuilderState:
    """Read a builder save (:meth:`GraphBuilder.save`); raises :class:`FormatError`, also for a
    graph-only save (it holds no layer states)."""
    root = Path(directory)
    document, arrays = _read(root)
    if document.layers is None or document.config is None:
        raise FormatError(f"{root} holds a graph without builder state; load it with load_graph")

    def layer(name: str, layer_document: dict[str, Any]) -> StoredLayerState:
        prefix = f"layers.{name}."
        return StoredLayerState(
            {k[len(prefix) :]: v for k, v in arrays.items() if k.startswith(prefix)}, layer_document
        )

    return GraphBuilderState(
        config=document.config,
        graph=_graph_from(document, arrays, root),
        object_layer=layer("objects", document.layers.objects),
        room_layer=layer("rooms", document.layers.rooms),
        view_selector_kind=document.layers.view_selector.kind,
        view_selector=layer("views", document.layers.view_selector.document),
    )


def _read(root: Path) -> tuple[_GraphDoc, dict[str, NDArray[Any]]]:
    path = contained_path(root, GRAPH_FILE, "graph document")
    if not path.is_file():
        raise FormatError(f"{root} is not a saved obsgraph graph: {GRAPH_FILE} is missing")
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FormatError(f"{path} is not readable JSON: {exc}") from exc
    if not isinstance(data, dict) or data.get("format") != GRAPH_FORMAT:
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise FormatError(f"{path} is not an obsgraph graph (format {found!r}, expected {GRAPH_FORMAT!r})")
    version = data.get("version")
    if not is_integer(version) or version < 1:
        raise FormatError(f"{path} has no valid version (got {version!r})")
    if version > GRAPH_VERSION:
        raise FormatError(
            f"{path} was written by a newer obsgraph ({data.get('created_by')!r}, format version {version}); "
            f"this one reads up to version {GRAPH_VERSION}: upgrade obsgraph"
        )
    try:
        document = _GraphDoc.model_validate(data)
    except pydantic.ValidationError as exc:  # one line: the CLI prints it as its error
        first = exc.errors()[0]
        where = ".".join(str(part) for part in first["loc"]) or "the document"
        raise FormatError(
            f"{path} is malformed: {where}: {first['msg']}"
            f"{f' (and {exc.error_count() - 1} more)' if exc.error_count() > 1 else ''}"
        ) from exc
    try:
        with np.load(contained_path(root, ARRAYS_FILE, "graph arrays"), allow_pickle=False) as archive:
            arrays = {name: archive[name] for name in archive.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise FormatError(f"{root / ARRAYS_FILE} is missing or unreadable (truncated?): {exc}") from exc
    return document, arrays


def _graph_from(document: _GraphDoc, arrays: Mapping[str, NDArray[Any]], root: Path) -> SceneGraph:
    room_types = tuple(document.room_types)
    frames = [_frame_from(frame, root) for frame in document.frames]
    objects = _objects_from(document.nodes.objects, arrays, room_types, root)
    segmentation = None
    if document.segmentation is not None:
        segmentation = document.segmentation.with_labels(_array(arrays, "rooms.segmentation_labels"))
    records = {frame.frame_index: frame for frame in frames}
    views = [_view_from(view, records) for view in document.nodes.views]
    rooms = [
        RoomNode(
            id=_parse_id(room.id, Layer.ROOM),
            name=room.name,
            room_type=room.room_type,
            region_label=room.region_label,
            area_m2=room.area_m2,
            centroid_xy=room.centroid_xy,
            bbox_min_xy=room.bbox_min_xy,
            bbox_max_xy=room.bbox_max_xy,
            type_scores=dict(zip(room_types, _exact_length(room.type_scores, len(room_types), f"{room.id} scores"))),
            object_ids=tuple(_parse_id(o, Layer.OBJECT) for o in room.object_ids),
            view_ids=tuple(_parse_id(v, Layer.VIEW) for v in room.view_ids),
        )
        for room in document.nodes.rooms
    ]
    return SceneGraph(rooms, views, objects, frames, room_types, segmentation)


def _frame_from(frame: _FrameDoc, root: Path) -> FrameRecord:
    image = None
    if frame.image is not None:
        doc = frame.image
        payload = _read_file(root, doc.rgb)
        if doc.rgb_codec == "jpeg":
            if not doc.rgb.endswith(".jpg"):
                raise FormatError(f"a JPEG frame is stored as .jpg, got {doc.rgb!r}")
            decode_rgb(payload, "jpeg", doc.height, doc.width)
        else:
            payload = encode_rgb(_read_png(payload, doc.rgb, (doc.height, doc.width, 3)), doc.rgb_codec)
        ids_codec, ids_payload = None, None
        if doc.instance_ids is not None:
            ids = _read_ids_file(_read_file(root, doc.instance_ids), doc.instance_ids, (doc.height, doc.width))
            ids_codec, ids_payload = encode_instance_ids(ids)
        image = FrameImage(frame.frame_index, doc.height, doc.width, doc.rgb_codec, payload, ids_codec, ids_payload)
    return FrameRecord(
        frame_index=frame.frame_index,
        time_s=frame.time_s,
        world_T_cam=Pose(check_rigid(frame.world_T_cam, f"{root / GRAPH_FILE}: frame {frame.frame_index} world_T_cam")),
        intrinsics=frame.intrinsics,
        image=image,
    )


def _view_from(view: _ViewDoc, frames: Mapping[int, FrameRecord]) -> ViewNode:
    record = frames.get(view.frame_index)
    if record is None:
        raise FormatError(f"view {view.id} shows frame {view.frame_index}, which the file has no record of")
    return ViewNode(
        id=_parse_id(view.id, Layer.VIEW),
        frame_index=view.frame_index,
        time_s=record.time_s,
        world_T_cam=record.world_T_cam,
        intrinsics=record.intrinsics,
        object_ids=tuple(_parse_id(o, Layer.OBJECT) for o in view.object_ids),
        represented_object_ids=tuple(_parse_id(o, Layer.OBJECT) for o in view.represented_object_ids),
        room_ids=tuple(_parse_id(r, Layer.ROOM) for r in view.room_ids),
        image=record.image,
    )


def _objects_from(
    documents: list[_ObjectDoc], arrays: Mapping[str, NDArray[Any]], room_types: tuple[str, ...], root: Path
) -> list[ObjectNode]:
    n = len(documents)
    counts = _array(arrays, "objects.point_counts", np.int64, (n,))
    points = _array(arrays, "objects.points", np.float32, (int(counts.sum()), 3))
    bbox_min = _array(arrays, "objects.bbox_min", np.float64, (n, 3))
    bbox_max = _array(arrays, "objects.bbox_max", np.float64, (n, 3))
    embeddings = _array(arrays, "objects.embeddings", np.float32)
    posteriors = _array(arrays, "objects.room_posteriors", np.float64, (n, len(room_types)))
    frame_rows = _array(arrays, "visibility.frame_indices", np.int64)
    object_rows = _array(arrays, "visibility.object_indices", np.int64, frame_rows.shape)
    if embeddings.ndim != 2 or embeddings.shape[0] != n:
        raise FormatError(f"array objects.embeddings has shape {embeddings.shape}, expected ({n}, D)")
    order = np.lexsort((frame_rows, object_rows))
    sorted_objects, sorted_frames = object_rows[order], frame_rows[order]
    ends = np.cumsum(counts)
    nodes = []
    for row, doc in enumerate(documents):
        node_id = _parse_id(doc.id, Layer.OBJECT)
        crop_doc = doc.best_crop
        shape = _crop_shape(crop_doc)
        pixels = _read_only(_read_png(_read_file(root, crop_doc.image), crop_doc.image, (*shape, 3)))
        crop_ids = None
        if crop_doc.instance_ids is not None:
            crop_ids = _read_ids_file(_read_file(root, crop_doc.instance_ids), crop_doc.instance_ids, shape)
        start = int(ends[row] - counts[row])
        seen_from, seen_to = np.searchsorted(sorted_objects, [node_id.index, node_id.index + 1])
        nodes.append(
            ObjectNode(
                id=node_id,
                label=doc.label,
                class_votes=tuple(doc.class_votes),
                instance_votes=tuple(doc.instance_votes),
                confidence=doc.confidence,
                bbox_min=_read_only(bbox_min[row].copy()),
                bbox_max=_read_only(bbox_max[row].copy()),
                points=_read_only(points[start : int(ends[row])].copy()),
                embedding=_read_only(embeddings[row].copy()) if doc.has_embedding else None,
                n_detections=doc.n_detections,
                frame_indices=tuple(sorted_frames[seen_from:seen_to].tolist()),
                room_id=None if doc.room_id is None else _parse_id(doc.room_id, Layer.ROOM),
                room_posterior=dict(zip(room_types, posteriors[row].tolist())),
                best_crop=ObjectCrop.of(crop_doc, pixels),
                crop_instance_ids=crop_ids,
            )
        )
    return nodes


def _crop_shape(crop: CropHeader) -> tuple[int, int]:
    x0, y0, x1, y1 = crop.crop_box_xyxy
    if x1 <= x0 or y1 <= y0:
        raise FormatError(f"crop box {crop.crop_box_xyxy} is empty")
    return y1 - y0, x1 - x0


def _read_file(root: Path, name: str) -> bytes:
    parts = Path(name).parts
    if len(parts) != 2 or parts[0] != IMAGES_DIR or parts[1] in ("", ".", ".."):
        raise FormatError(f"image file names must be {IMAGES_DIR}/<name>, got {name!r}")
    path = contained_path(root, name, f"{root / GRAPH_FILE}: image")
    try:
        return path.read_bytes()
    except OSError as exc:
        raise FormatError(f"cannot read {path}: {exc}") from exc


def _array(
    arrays: Mapping[str, NDArray[Any]], name: str, dtype: type | None = None, shape: tuple[int, ...] | None = None
) -> NDArray[Any]:
    if name not in arrays:
        raise FormatError(f"{ARRAYS_FILE} lacks the array {name}")
    array = arrays[name]
    if (dtype is not None and array.dtype != dtype) or (shape is not None and array.shape != shape):
        raise FormatError(
            f"array {name} is {array.dtype} {array.shape}, expected {np.dtype(dtype) if dtype else array.dtype} "
            f"{shape if shape is not None else array.shape}"
        )
    return array


def _parse_id(text: str, layer: Layer) -> NodeId:
    node_id = NodeId.parse(text)
    if node_id.layer is not layer:
        raise FormatError(f"expected a {layer.name.lower()} id, got {text!r}")
    return node_id


def _exact_length(values: list[float], n: int, what: str) -> list[float]:
    if len(values) != n:
        raise FormatError(f"{what}: expected {n} values, got {len(values)}")
    return values


def _read_only(array: NDArray[Any]) -> NDArray[Any]:
    array.setflags(write=False)
    return array


# ----------------------------------------------------------------------------------- export


def room_entry(room: RoomNode) -> dict[str, Any]:
    """A room's own fields in the plain exports (:func:`export_json` and
    :func:`obsgraph.graph.export.node_link_data`), JSON-ready: ``id`` (``"R3"``), ``name``,
    ``type`` (None when untyped), ``area_m2``, and the world-frame ``centroid_xy``, ``bbox_min_xy``
    and ``bbox_max_xy`` of its top-down region (metres)."""
    return {
        "id": str(room.id),
        "name": room.name,
        "type": room.room_type,
        "area_m2": room.area_m2,
        "centroid_xy": list(room.centroid_xy),
        "bbox_min_xy": list(room.bbox_min_xy),
        "bbox_max_xy": list(room.bbox_max_xy),
    }


def view_entry(view: ViewNode) -> dict[str, Any]:
    """A view's own fields in the plain exports, JSON-ready: ``id`` (``"V12"``), ``frame_index``,
    ``time_s``, ``camera_position`` (``[x, y, z]``, world metres) and ``image``, the frame's file in
    :func:`save_graph`'s layout relative to the graph folder (``images/frame_000012.png``), or None
    when the frame store did not keep the image."""
    image = view.image
    return {
        "id": str(view.id),
        "frame_index": view.frame_index,
        "time_s": view.time_s,
        "camera_position": view.camera_position.tolist(),
        "image": None if image is None else frame_image_file(view.frame_index, _RGB_SUFFIX[image.rgb_codec]),
    }


def object_entry(obj: ObjectNode) -> dict[str, Any]:
    """An object's own fields in the plain exports, JSON-ready: ``id`` (``"O7"``), ``label``,
    ``confidence``, ``center``, ``bbox_min`` and ``bbox_max`` (``[x, y, z]``, its world axis-aligned
    box in metres), ``n_detections`` and ``crop``, its best crop's file relative to the graph
    folder (``images/crop_O7.png``)."""
    return {
        "id": str(obj.id),
        "label": obj.label,
        "confidence": obj.confidence,
        "center": obj.center.tolist(),
        "bbox_min": obj.bbox_min.tolist(),
        "bbox_max": obj.bbox_max.tolist(),
        "n_detections": obj.n_detections,
        "crop": crop_image_file(obj.id),
    }


def export_json(graph: SceneGraph) -> dict[str, Any]:
    """Plain JSON of ``graph`` for people: rooms -> views -> objects (module docstring).

    Each node has its :func:`room_entry`, :func:`view_entry` or :func:`object_entry` fields and,
    nested, what it links to: a room its ``object_ids`` and ``views``, a view the ``objects`` it
    sees (id, label, centre), an object its ``room`` and the ``views`` that see it. Image paths
    are those of :func:`save_graph`'s layout (relative to the save directory), None for frames
    whose image was not kept. Views assigned to no room are listed under ``"unassigned_views"``;
    every object, with its box and room, under ``"objects"``.
    """

    def view_with_objects(view: ViewNode) -> dict[str, Any]:
        return {
            **view_entry(view),
            "objects": [
                {"id": str(o), "label": graph.objects[o].label, "center": graph.objects[o].center.tolist()}
                for o in view.object_ids
            ],
        }

    return {
        "format": EXPORT_FORMAT,
        "version": EXPORT_VERSION,
        "summary": {
            "rooms": len(graph.rooms),
            "views": len(graph.views),
            "objects": len(graph.objects),
            "frames_seen": graph.n_frames_seen,
        },
        "rooms": [
            {
                **room_entry(room),
                "object_ids": [str(o) for o in room.object_ids],
                "views": [view_with_objects(graph.views[v]) for v in room.view_ids],
            }
            for room in graph.rooms.values()
        ],
        "unassigned_views": [view_with_objects(view) for view in graph.views.values() if not view.room_ids],
        "objects": [
            {
                **object_entry(obj),
                "room": None if obj.room_id is None else str(obj.room_id),
                "views": [str(v.id) for v in graph.views_of_object(obj.id)],
            }
            for obj in graph.objects.values()
        ],
    }
