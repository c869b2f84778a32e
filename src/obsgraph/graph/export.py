"""Exports of a scene graph for other tools: a networkx node-link JSON and a Spark-DSG file.

Both exports hold the same nodes, attributes and edges, made by one walk over the graph
(:func:`node_link_data`); the Spark-DSG file adds typed attribute fields on top of it.

**Nodes.** One per room ``R<i>``, view ``V<k>`` and object ``O<i>``, keyed by that id. Every
node has ``layer`` (``"room"``, ``"view"``, ``"object"``) and ``position``, a world point
``[x, y, z]`` in metres (DESIGN §3: z up): an object's box centre, a view's camera centre, a
room's region centroid at the middle height of what it holds (its objects' boxes and its views'
cameras; the whole graph's when it holds nothing, 0 in an empty graph: the graph keeps rooms
as top-down regions, without heights). Besides, a node has the fields of the plain export
(:func:`~obsgraph.graph.io.room_entry`, :func:`~obsgraph.graph.io.view_entry`,
:func:`~obsgraph.graph.io.object_entry`: names, labels, boxes, image files relative to the graph
folder) and

- a room: ``region_label`` (its label in the graph's room segmentation) and ``type_scores``
  (room type -> accumulated type evidence, the graph's :attr:`~SceneGraph.room_types` order);
- a view: ``world_T_cam`` (4 × 4 camera-to-world, OpenCV camera axes) and ``intrinsics``
  (``fx``, ``fy``, ``cx``, ``cy`` in pixels from the top-left corner, ``width``, ``height``);
- an object: ``class_votes`` (``[label, count, confidence_sum]``, best first),
  ``instance_votes`` (``[instance_id, count]``; empty without an oracle detector),
  ``frame_indices`` (the frames that detected it), ``room_posterior`` (room type -> P),
  ``n_points`` and ``best_crop`` (``frame_index``, ``box_xyxy``, ``crop_box_xyxy`` in pixels,
  ``mask_area_px``, ``confidence``, ``touches_border``).

Points, embeddings and pixels are not in the node-link JSON; they stay in the graph folder
(``arrays.npz``, ``images/``).

**Edges**, parent to child, each with a ``kind`` (:data:`EDGE_KINDS`): ``room-view`` (a room
and the views assigned to it), ``view-object`` (a view and the objects it sees or represents,
with booleans ``sees`` and ``represents``: :attr:`~ViewNode.object_ids` and
:attr:`~ViewNode.represented_object_ids`), ``room-object`` (a room and the objects assigned to
it). A view's room edges follow :attr:`~ViewNode.room_ids` (its camera's room first).

**networkx** (:func:`node_link_data`, :func:`to_networkx`): a directed node-link document with
the edges under ``"edges"``; networkx 3.4 or newer loads it with
``networkx.node_link_graph(json.load(f), edges="edges")`` (``edges="edges"`` is the default
from networkx 3.6), giving a ``DiGraph``. Writing it needs no networkx. Its ``"graph"`` holds
``format`` (:data:`NODE_LINK_FORMAT`), ``version``, ``created_by``, ``room_types`` and
``frames_seen``.

**Spark-DSG** (:func:`to_spark_dsg`; ``pip install 'obsgraph[export]'``): a
``spark_dsg.DynamicSceneGraph`` that ``spark_dsg.DynamicSceneGraph.load(path)`` opens. Objects
are on Spark-DSG's ``DsgLayers.OBJECTS`` layer (layer 2) as ``ObjectNodeAttributes`` and rooms
on ``DsgLayers.ROOMS`` (layer 4) as ``RoomNodeAttributes``; views are on a layer of their own,
:data:`SPARK_DSG_VIEWS_LAYER` (``"VIEWS"``: layer 3, partition ``'v'``, between objects and
rooms, since Spark-DSG takes the higher layer for the parent; the primary partition of layer 3
stays Spark-DSG's empty ``PLACES``), as ``AgentNodeAttributes``, the attributes of a pose in
time. Node symbols are ``NodeSymbol('R', i)``, ``NodeSymbol('V', k)`` and ``NodeSymbol('O', i)``,
so ``symbol.str()`` is the graph's id. Typed fields:

- every node: ``position`` (float64, as above); its ``metadata`` holds the node's node-link
  attributes, all but its id (the symbol): float64 values, files, everything without a typed
  field;
- an object: ``name`` (its label), ``semantic_label`` (the label's index in the ``OBJECTS``
  labelspace: the graph's object labels, sorted), ``bounding_box`` (axis-aligned; Spark-DSG keeps
  it in float32 as dimensions and centre), ``semantic_feature`` (its ``(D, 1)`` fused crop
  embedding; empty without one) and ``last_update_time_ns`` (the time of the last frame that
  detected it);
- a room: ``name``, ``semantic_label`` (its type's index in the ``ROOMS`` labelspace, the
  graph's room types; ``NO_SEMANTIC_LABEL`` when untyped), ``semantic_class_probabilities``
  (its type scores divided by their sum; empty without evidence) and ``bounding_box`` (its
  top-down box, over the height range its ``position`` is the middle of);
- a view: ``world_R_body`` (the camera's rotation, OpenCV axes, as a quaternion),
  ``timestamp`` and ``last_update_time_ns`` (its capture time).

Edges carry ``EdgeAttributes`` whose ``metadata`` is the edge's node-link attributes. The
graph's ``metadata`` holds the node-link ``"graph"`` fields and the labelspaces.
"""

from __future__ import annotations

import datetime
import errno
import importlib
import json
import os
import uuid
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Final, Literal, TypeAlias

import numpy as np

from obsgraph import __version__
from obsgraph.core.errors import BackendUnavailable, ConfigError, FormatError
from obsgraph.core.ids import NodeId
from obsgraph.graph.io import object_entry, room_entry, view_entry
from obsgraph.graph.scene_graph import ObjectNode, SceneGraph, ViewNode

__all__ = [
    "EDGE_KINDS",
    "EXPORT_EXTRA",
    "EXPORT_FORMATS",
    "NODE_LINK_FORMAT",
    "NODE_LINK_VERSION",
    "SPARK_DSG_EXTENSIONS",
    "SPARK_DSG_VIEWS_LAYER",
    "SPARK_DSG_VIEWS_LAYER_ID",
    "SPARK_DSG_VIEWS_PARTITION",
    "ExportFormat",
    "node_link_data",
    "to_networkx",
    "to_spark_dsg",
    "write_export",
]

#: The export formats: ``"networkx"`` (node-link JSON) and ``"spark-dsg"`` (a Spark-DSG file).
ExportFormat: TypeAlias = Literal["networkx", "spark-dsg"]
EXPORT_FORMATS: Final[tuple[ExportFormat, ...]] = ("networkx", "spark-dsg")
#: The pip extra of networkx and spark_dsg.
EXPORT_EXTRA: Final = "export"
#: The ``graph["format"]`` and ``graph["version"]`` of :func:`node_link_data` documents.
NODE_LINK_FORMAT: Final = "obsgraph-node-link"
NODE_LINK_VERSION: Final = 1
#: The edge kinds, parent first.
EDGE_KINDS: Final = ("room-view", "view-object", "room-object")
#: The name of the views' Spark-DSG layer, its layer id and its partition (module docstring).
SPARK_DSG_VIEWS_LAYER: Final = "VIEWS"
SPARK_DSG_VIEWS_LAYER_ID: Final = 3
SPARK_DSG_VIEWS_PARTITION: Final = "v"
#: The file extensions ``spark_dsg`` saves to: its binary format, JSON, and binary JSON.
SPARK_DSG_EXTENSIONS: Final = (".sparkdsg", ".json", ".bson")


# ----------------------------------------------------------------------------------- node-link


def node_link_data(graph: SceneGraph) -> dict[str, Any]:
    """The node-link document of ``graph`` (module docstring): JSON-ready, loaded by
    ``networkx.node_link_graph(document, edges="edges")`` (networkx 3.4 or newer) as a
    ``DiGraph`` whose nodes are ``"R3"``, ``"V12"``, ``"O7"``.

    Returns:
        ``{"directed": True, "multigraph": False, "graph": {...}, "nodes": [...], "edges": [...]}``;
        each node is ``{"id": ..., **attributes}``, each edge ``{"source": ..., "target": ...,
        "kind": ..., **attributes}``; nodes are rooms, views, then objects, each ascending.
    """
    room_z = _room_height_ranges(graph)
    nodes: list[dict[str, Any]] = []
    for room in graph.rooms.values():
        z_min, z_max = room_z[str(room.id)]
        nodes.append(
            {
                **room_entry(room),
                "layer": "room",
                "position": [*room.centroid_xy, (z_min + z_max) / 2.0],
                "region_label": room.region_label,
                "type_scores": {t: room.type_scores[t] for t in graph.room_types},
            }
        )
    for view in graph.views.values():
        nodes.append(
            {
                **view_entry(view),
                "layer": "view",
                "position": view.camera_position.tolist(),
                "world_T_cam": view.world_T_cam.to_list(),
                "intrinsics": view.intrinsics.to_dict(),
            }
        )
    for obj in graph.objects.values():
        crop = obj.best_crop
        nodes.append(
            {
                **object_entry(obj),
                "layer": "object",
                "position": obj.center.tolist(),
                "class_votes": [[v.label, v.count, v.confidence_sum] for v in obj.class_votes],
                "instance_votes": [[v.instance_id, v.count] for v in obj.instance_votes],
                "frame_indices": list(obj.frame_indices),
                "room_posterior": dict(obj.room_posterior),
                "n_points": len(obj.points),
                "best_crop": {
                    "frame_index": crop.frame_index,
                    "box_xyxy": list(crop.box_xyxy),
                    "crop_box_xyxy": list(crop.crop_box_xyxy),
                    "mask_area_px": crop.mask_area_px,
                    "confidence": crop.confidence,
                    "touches_border": crop.touches_border,
                },
            }
        )
    edges: list[dict[str, Any]] = []
    for view in graph.views.values():
        edges += [{"source": str(r), "target": str(view.id), "kind": "room-view"} for r in view.room_ids]
    for view in graph.views.values():
        seen, represented = set(view.object_ids), set(view.represented_object_ids)
        edges += [
            {
                "source": str(view.id),
                "target": str(o),
                "kind": "view-object",
                "sees": o in seen,
                "represents": o in represented,
            }
            for o in sorted(seen | represented)
        ]
    for room in graph.rooms.values():
        edges += [{"source": str(room.id), "target": str(o), "kind": "room-object"} for o in room.object_ids]
    return {
        "directed": True,
        "multigraph": False,
        "graph": {
            "format": NODE_LINK_FORMAT,
            "version": NODE_LINK_VERSION,
            "created_by": f"obsgraph {__version__}",
            "room_types": list(graph.room_types),
            "frames_seen": graph.n_frames_seen,
        },
        "nodes": nodes,
        "edges": edges,
    }


def _room_height_ranges(graph: SceneGraph) -> dict[str, tuple[float, float]]:
    """``room id -> (z_min, z_max)`` of what each room holds (module docstring), in metres."""

    def height_range(objects: Sequence[ObjectNode], views: Sequence[ViewNode]) -> tuple[float, float] | None:
        heights = [h for o in objects for h in (float(o.bbox_min[2]), float(o.bbox_max[2]))]
        heights += [float(v.camera_position[2]) for v in views]
        return (min(heights), max(heights)) if heights else None

    everything = height_range(list(graph.objects.values()), list(graph.views.values())) or (0.0, 0.0)
    return {
        str(room.id): height_range(graph.objects_of_room(room.id), graph.views_of_room(room.id)) or everything
        for room in graph.rooms.values()
    }


def to_networkx(graph: SceneGraph) -> Any:
    """``graph`` as a ``networkx.DiGraph`` of :func:`node_link_data` (nodes ``"R3"``, ``"V12"``,
    ``"O7"`` with their attributes, parent-to-child edges with their ``kind``).

    Raises:
        BackendUnavailable: networkx 3.4 or newer is not installed (``pip install 'obsgraph[export]'``).
    """
    networkx = _import_backend("networkx", "networkx")
    document = node_link_data(graph)
    try:
        return networkx.node_link_graph(document, edges="edges")
    except TypeError as exc:  # networkx before 3.4 has no ``edges`` keyword
        raise BackendUnavailable("networkx 3.4 or newer", EXPORT_EXTRA, str(exc)) from exc


# ----------------------------------------------------------------------------------- Spark-DSG


def to_spark_dsg(graph: SceneGraph) -> Any:
    """``graph`` as a ``spark_dsg.DynamicSceneGraph`` (module docstring: layers, node symbols,
    attribute classes and fields); save it with its ``save(path)``.

    Raises:
        BackendUnavailable: spark_dsg is not installed (``pip install 'obsgraph[export]'``).
        FormatError: the graph holds a non-finite number.
    """
    dsg = _import_backend("spark_dsg", "spark-dsg")
    document = node_link_data(graph)
    _json_text(document)  # metadata is JSON: refuse NaN and infinities here, as the networkx export does
    records = {node["id"]: {k: v for k, v in node.items() if k != "id"} for node in document["nodes"]}
    scene = dsg.DynamicSceneGraph()
    scene.add_layer(SPARK_DSG_VIEWS_LAYER_ID, SPARK_DSG_VIEWS_PARTITION, SPARK_DSG_VIEWS_LAYER)
    scene.metadata.set(document["graph"])  # first: set_labelspace adds the labelspaces to the metadata
    object_labels = sorted({obj.label for obj in graph.objects.values()})
    label_of = {label: index for index, label in enumerate(object_labels)}
    type_of = {room_type: index for index, room_type in enumerate(graph.room_types)}
    scene.set_labelspace(dsg.Labelspace(dict(enumerate(object_labels))), dsg.DsgLayers.OBJECTS)
    scene.set_labelspace(dsg.Labelspace(dict(enumerate(graph.room_types))), dsg.DsgLayers.ROOMS)
    room_z = _room_height_ranges(graph)

    def symbol(node_id: NodeId) -> Any:
        return dsg.NodeSymbol(node_id.layer.value, node_id.index)

    def add(layer: str, node_id: NodeId, attributes: Any) -> None:
        record = records[str(node_id)]
        attributes.position = np.asarray(record["position"], np.float64)
        attributes.metadata.set(record)
        if not scene.add_node(layer, symbol(node_id).value, attributes):
            raise FormatError(f"spark_dsg refused the node {node_id}")

    for room in graph.rooms.values():
        attributes = dsg.RoomNodeAttributes()
        attributes.name = room.name
        if room.room_type is not None:
            attributes.semantic_label = type_of[room.room_type]
        total = sum(room.type_scores.values())
        if total > 0:
            attributes.semantic_class_probabilities = {t: s / total for t, s in room.type_scores.items()}
        z_min, z_max = room_z[str(room.id)]
        attributes.bounding_box = _box(dsg, (*room.bbox_min_xy, z_min), (*room.bbox_max_xy, z_max))
        add(dsg.DsgLayers.ROOMS, room.id, attributes)
    for view in graph.views.values():
        attributes = dsg.AgentNodeAttributes()
        x, y, z, w = view.world_T_cam.quaternion_xyzw().tolist()
        attributes.world_R_body = dsg.Quaternion(w, x, y, z)
        attributes.timestamp = datetime.timedelta(seconds=view.time_s)
        attributes.last_update_time_ns = _nanoseconds(view.time_s)
        add(SPARK_DSG_VIEWS_LAYER, view.id, attributes)
    for obj in graph.objects.values():
        attributes = dsg.ObjectNodeAttributes()
        attributes.name = obj.label
        attributes.semantic_label = label_of[obj.label]
        attributes.bounding_box = _box(dsg, obj.bbox_min, obj.bbox_max)
        if obj.embedding is not None:
            attributes.semantic_feature = np.asarray(obj.embedding, np.float64).reshape(-1, 1)
        attributes.last_update_time_ns = _nanoseconds(max(graph.frames[f].time_s for f in obj.frame_indices))
        add(dsg.DsgLayers.OBJECTS, obj.id, attributes)
    for edge in document["edges"]:
        info = dsg.EdgeAttributes()
        info.metadata.set({k: v for k, v in edge.items() if k not in ("source", "target")})
        source, target = NodeId.parse(edge["source"]), NodeId.parse(edge["target"])
        if not scene.insert_edge(symbol(source), symbol(target), info):
            raise FormatError(f"spark_dsg refused the edge {source} -> {target}")
    return scene


def _box(dsg: Any, box_min: Sequence[float] | np.ndarray, box_max: Sequence[float] | np.ndarray) -> Any:
    """A Spark-DSG axis-aligned box from its world corners (Spark-DSG takes dimensions and centre)."""
    low, high = np.asarray(box_min, np.float64), np.asarray(box_max, np.float64)
    return dsg.BoundingBox((high - low).astype(np.float32), ((low + high) / 2.0).astype(np.float32))


def _nanoseconds(time_s: float) -> int:
    return max(0, round(time_s * 1e9))


# ----------------------------------------------------------------------------------- files


def write_export(graph: SceneGraph, path: str | Path, export_format: ExportFormat) -> Path:
    """Write ``graph`` to ``path`` in ``export_format`` (:data:`EXPORT_FORMATS`), replacing a file
    there; the write is atomic (a temporary sibling file, then a rename).

    ``"networkx"`` writes the :func:`node_link_data` JSON (any file name; networkx is not
    needed). ``"spark-dsg"`` writes :func:`to_spark_dsg`'s graph with ``DynamicSceneGraph.save``,
    whose encoding follows the extension (:data:`SPARK_DSG_EXTENSIONS`: ``.sparkdsg`` binary,
    ``.json``, ``.bson``).

    Returns:
        ``path``.

    Raises:
        ConfigError: an unknown format, or a Spark-DSG path without one of its extensions.
        FormatError: ``path`` is a folder, or the graph holds a non-finite number.
        BackendUnavailable: ``"spark-dsg"`` without spark_dsg installed.
    """
    target = Path(path)
    if export_format not in EXPORT_FORMATS:
        raise ConfigError(f"unknown export format {export_format!r}; known: {', '.join(EXPORT_FORMATS)}")
    if export_format == "spark-dsg" and target.suffix not in SPARK_DSG_EXTENSIONS:
        raise ConfigError(
            f"a Spark-DSG file's name ends in {', '.join(SPARK_DSG_EXTENSIONS)} (spark_dsg picks "
            f"its encoding by the extension), got {target.name!r}"
        )
    if target.is_dir():
        raise FormatError(f"{target} is a folder; an export is written to a file")
    if export_format == "networkx":
        text = _json_text(node_link_data(graph))
        _write_atomically(target, lambda temporary: temporary.write_text(text))
    else:
        scene = to_spark_dsg(graph)

        def save(temporary: Path) -> None:
            try:
                scene.save(str(temporary), include_mesh=False)
            except RuntimeError as exc:  # spark_dsg's C++ errors
                raise FormatError(f"spark_dsg could not write {target}: {exc}") from exc

        _write_atomically(target, save)
    return target


def _write_atomically(target: Path, write: Callable[[Path], object]) -> None:
    """Run ``write`` on a temporary sibling of ``target`` with the same extension, then move it over ``target``."""
    target.parent.mkdir(parents=True, exist_ok=True)
    temporary = target.with_name(f".{target.stem}.{uuid.uuid4().hex}.tmp{target.suffix}")
    try:
        write(temporary)
        if not temporary.is_file():  # spark_dsg's writer does not report a file it could not open
            raise OSError(errno.EIO, "the export was not written", str(target))
        os.replace(temporary, target)
    finally:
        temporary.unlink(missing_ok=True)


def _json_text(document: dict[str, Any]) -> str:
    """``document`` as JSON text; a NaN or an infinity is a :class:`FormatError` (JSON has none)."""
    try:
        return json.dumps(document, indent=1, allow_nan=False)
    except ValueError as exc:
        raise FormatError(f"the graph holds a non-finite number and cannot be exported: {exc}") from exc


def _import_backend(module: str, package: str) -> Any:
    """Import ``module`` of the export extra; a missing one is :class:`BackendUnavailable`."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise BackendUnavailable(module, EXPORT_EXTRA, f"pip package {package}: {exc}") from exc
