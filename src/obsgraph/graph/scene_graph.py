"""The read-side scene graph: room, view and object node records in one immutable container.

The records themselves (:class:`RoomNode`, :class:`ViewNode`, :class:`ObjectNode`,
:class:`FrameRecord`, :class:`FrameImage`) are defined in :mod:`obsgraph.graph.nodes` and
re-exported here.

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

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any, TypeVar

from obsgraph.core.errors import FormatError, NodeNotFound
from obsgraph.core.ids import Layer, NodeId
from obsgraph.graph.nodes import (
    FrameImage,
    FrameRecord,
    GraphNode,
    GraphSummary,
    ImageCodec,
    InstanceIdCodec,
    ObjectNode,
    RoomNode,
    RoomSegmentation,
    ViewNode,
    decode_instance_ids,
    decode_rgb,
    encode_instance_ids,
    encode_rgb,
)

# The node records and frame codecs live in obsgraph.graph.nodes; they stay importable from here.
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

_NodeT = TypeVar("_NodeT", RoomNode, ViewNode, ObjectNode)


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
        "_rooms",
        "_views",
        "_objects",
        "_frames",
        "_room_types",
        "_segmentation",
        "_views_of_object",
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
            if obj.room_id is not None and (
                obj.room_id not in self._rooms or obj.id not in self._rooms[obj.room_id].object_ids
            ):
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
            Layer.ROOM: self._rooms,
            Layer.VIEW: self._views,
            Layer.OBJECT: self._objects,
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
