"""The graph builder: wires the object, view and room layers into a :class:`SceneGraph`.

:meth:`GraphBuilder.update` takes a batch of observations with their detections and

1. per observation, in the given order: fills in missing crop embeddings with the caller's
   ``embed_crops`` (detections that carry an embedding keep it), fuses the detections in the
   object layer (:meth:`ObjectLayer.update`), records the frame (pose, intrinsics, time and, by
   the frame-store policy, its encoded image), keeps the instance ids under each new best crop,
   and forwards the object layer's merges and removals to the room layer;
2. runs the view selector once on the grown visibility matrix (ObsGraph's
   :class:`~obsgraph.graph.views.IncrementalViewLayer` by default, 3D-Mem's
   :class:`~obsgraph.graph.snapshots.SnapshotMemory` with ``view_selector="3dmem"``, or any
   :class:`~obsgraph.graph.views.ViewSelector` given), with per-(frame, object) crop embeddings,
   detection confidences, object centres and the agent position;
3. gives the room layer the object centres and, when a free-space map is given, re-segments the
   rooms; then asks the ``room_classifier`` about every selected view that has no room evidence
   yet (views newly selected, in frame order). Evidence is kept when a view later leaves the view
   layer, so a view that comes back is not asked again; views selected without a classifier can
   get evidence later through :meth:`GraphBuilder.add_room_evidence`;
4. evicts frame images beyond the store's bound and builds the new :class:`SceneGraph`; the
   returned :class:`GraphDelta` lists, per layer, the node ids added, removed and changed
   (a node is changed when its record differs from the previous graph's in any field).

The graph stays free of perception imports: the room classifier is a plain callable
``RoomQuery -> RoomPredictionLike`` (the agent adapts perception's ``RoomClassifier`` to it, e.g.
``lambda q: classifier.classify(q.object_labels, q.rgb, view_index=q.frame_index,
view_instance_ids=q.instance_ids)``), and the crop embedder a callable ``(rgb, detections) ->
(N, D)`` (e.g. an ``Embedder``'s ``embed_crops``).

Frame images: the view layer may select an older frame later, so frames are kept in a store
keyed by frame index (:class:`FrameStoreConfig`): all frames by default, zlib-compressed in
memory (a 320×240 RGB frame is 230 KB raw, so 1000 raw frames would take 230 MB; rendered
embedded frames compress to ~10 KB with their instance ids, in ~3 ms). ``max_frames`` bounds
the store: the oldest frames that are not selected views are evicted first; a view selected
after its frame was evicted has no image.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal, Protocol, TypeAlias, cast, runtime_checkable

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from obsgraph.core.checks import check_choice, check_int
from obsgraph.core.config import config_from_dict, config_to_dict
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.geometry import Intrinsics, Pose
from obsgraph.core.ids import NodeId, object_id, room_id, view_id
from obsgraph.core.observation import Detection, Observation
from obsgraph.graph.io import GraphBuilderState, StoredLayerState, load_builder_state, save_graph
from obsgraph.graph.nodes import FrameImage, FrameRecord, ImageCodec, ObjectNode, RoomNode, ViewNode
from obsgraph.graph.objects import ObjectLayer, ObjectLayerConfig, ObjectUpdate
from obsgraph.graph.rooms import RoomLayer, RoomLayerConfig, RoomPredictionLike, ViewRoomEvidence
from obsgraph.graph.scene_graph import SceneGraph
from obsgraph.graph.snapshots import SnapshotConfig, SnapshotMemory
from obsgraph.graph.views import IncrementalViewLayer, ViewLayerConfig, ViewSelection, ViewSelector

__all__ = [
    "CropEmbedder",
    "FreeSpaceMap",
    "FrameStoreConfig",
    "GraphBuilder",
    "GraphBuilderConfig",
    "GraphDelta",
    "LayerDelta",
    "PersistentViewSelector",
    "RoomClassifierFn",
    "RoomQuery",
]


# ----------------------------------------------------------------------------------- config


@dataclass(frozen=True, slots=True)
class FrameStoreConfig:
    """Which frame images the builder keeps, and how (module docstring).

    Attributes:
        keep: ``"all"`` frames, or only frames ``"with_objects"`` (at least one detection fused;
            only those can ever become views).
        codec: in-memory encoding of the colour images: ``"raw"`` (fastest), ``"zlib"``
            (lossless) or ``"jpeg"`` (lossy, smallest). Instance ids are always lossless (zlib).
        jpeg_quality: JPEG quality in ``[1, 95]`` for ``codec="jpeg"``.
        keep_instance_ids: whether frames' ground-truth instance ids (and the ids under the best
            crops) are kept when the observations carry them.
        max_frames: most frame images kept (0: no bound). Beyond it the oldest frames that are not
            currently selected views are evicted.
    """

    keep: Literal["all", "with_objects"] = "all"
    codec: ImageCodec = "zlib"
    jpeg_quality: int = 90
    keep_instance_ids: bool = True
    max_frames: int = 0

    def __post_init__(self) -> None:
        check_choice("FrameStoreConfig", "keep", self.keep, ("all", "with_objects"))
        check_choice("FrameStoreConfig", "codec", self.codec, ("raw", "zlib", "jpeg"))
        check_int("FrameStoreConfig", "jpeg_quality", self.jpeg_quality, at_least=1, at_most=95)
        check_int("FrameStoreConfig", "max_frames", self.max_frames, at_least=0)


@dataclass(frozen=True, slots=True)
class GraphBuilderConfig:
    """Everything the builder builds from (strict: :func:`~obsgraph.core.config_from_dict`).

    Attributes:
        objects: the object layer (fusion, cleanup, crops).
        view_selector: the default view layer: ``"obsgraph"`` (the incremental co-visibility
            view layer, configured by ``views``) or ``"3dmem"`` (3D-Mem's snapshot memory,
            configured by ``snapshots``; ablation R2). A selector passed to the builder
            overrides it.
        views: the ObsGraph view layer (τ, fixed height).
        snapshots: 3D-Mem's snapshot memory.
        rooms: the room layer (room types, Bayes fusion, segmentation).
        frames: the frame image store.
    """

    objects: ObjectLayerConfig = field(default_factory=ObjectLayerConfig)
    view_selector: Literal["obsgraph", "3dmem"] = "obsgraph"
    views: ViewLayerConfig = field(default_factory=ViewLayerConfig)
    snapshots: SnapshotConfig = field(default_factory=SnapshotConfig)
    rooms: RoomLayerConfig = field(default_factory=RoomLayerConfig)
    frames: FrameStoreConfig = field(default_factory=FrameStoreConfig)

    def __post_init__(self) -> None:
        check_choice("GraphBuilderConfig", "view_selector", self.view_selector, ("obsgraph", "3dmem"))


# ---------------------------------------------------------------------------------- records


@dataclass(frozen=True, slots=True, eq=False)
class FreeSpaceMap:
    """A top-down free-space map for room segmentation (grid convention of
    :mod:`obsgraph.graph.rooms`: rows along world y, origin at the lower-left corner of cell (0, 0)).

    Attributes:
        free_mask: ``(H, W)`` bool, True where the floor is free.
        origin_xy: world ``(x, y)`` of the lower-left corner of cell ``(0, 0)``, metres.
        cell_size_m: cell edge, metres.
    """

    free_mask: NDArray[np.bool_]
    origin_xy: tuple[float, float]
    cell_size_m: float


@dataclass(frozen=True, slots=True, eq=False)
class RoomQuery:
    """What the room classifier is asked about one view.

    Attributes:
        frame_index: the view's frame (``V<frame_index>``); seeds a classifier's randomness.
        camera_xy: world ``(x, y)`` of the camera, metres.
        object_labels: ``(object index, majority label)`` of every object the view sees.
        rgb: the view's ``(H, W, 3)`` uint8 image, or None when the frame store did not keep it.
        instance_ids: ground-truth instance id per object index, for objects fused from oracle
            detections (empty otherwise).
    """

    frame_index: int
    camera_xy: tuple[float, float]
    object_labels: tuple[tuple[int, str], ...]
    rgb: NDArray[np.uint8] | None
    instance_ids: Mapping[int, int]


#: The room classifier the builder calls for each newly selected view: its prediction's
#: ``object_likelihoods`` must be keyed by the query's object indices.
RoomClassifierFn: TypeAlias = Callable[[RoomQuery], RoomPredictionLike]

#: Computes crop embeddings: ``(rgb (H, W, 3) uint8, detections) -> (len(detections), D)``
#: L2-normalised rows (e.g. ``Embedder.embed_crops``).
CropEmbedder: TypeAlias = Callable[[NDArray[np.uint8], Sequence[Detection]], ArrayLike]


@dataclass(frozen=True, slots=True)
class LayerDelta:
    """How one layer's nodes changed: ids added, removed and changed (each ascending)."""

    added: tuple[NodeId, ...] = ()
    removed: tuple[NodeId, ...] = ()
    changed: tuple[NodeId, ...] = ()

    @property
    def is_empty(self) -> bool:
        """Whether nothing changed."""
        return not (self.added or self.removed or self.changed)


@dataclass(frozen=True, slots=True)
class GraphDelta:
    """What one :meth:`GraphBuilder.update` (or :meth:`GraphBuilder.add_room_evidence`) changed.

    Attributes:
        frame_indices: the frames fused, in order.
        rooms: room node changes.
        views: view node changes.
        objects: object node changes.
        classified_views: views that received room evidence (each one room-classifier query
            when it came from the builder's classifier).
    """

    frame_indices: tuple[int, ...]
    rooms: LayerDelta
    views: LayerDelta
    objects: LayerDelta
    classified_views: tuple[NodeId, ...] = ()

    @property
    def is_empty(self) -> bool:
        """Whether no node changed."""
        return self.rooms.is_empty and self.views.is_empty and self.objects.is_empty


@runtime_checkable
class PersistentViewSelector(ViewSelector, Protocol):
    """A :class:`~obsgraph.graph.views.ViewSelector` whose state can be saved and restored
    (what :meth:`GraphBuilder.save` needs from its selector)."""

    def to_state(self) -> Any:
        """The whole selector as an object with ``arrays`` (named arrays) and ``document``
        (JSON-ready data); the selector's ``from_state`` inverts it exactly."""
        ...


class _RestorableSelector(Protocol):
    """A view-selector class as :meth:`GraphBuilder.from_state` uses it: its ``from_state``
    rebuilds an instance from what the instance's ``to_state`` returned."""

    def from_state(self, state: Any, /) -> ViewSelector:
        """The selector that wrote ``state`` (an object with ``arrays`` and ``document``)."""
        ...


#: The selectors a saved builder can be restored with, by the kind written to disk.
_SELECTOR_KINDS: Mapping[str, type] = MappingProxyType({"obsgraph": IncrementalViewLayer, "3dmem": SnapshotMemory})


@dataclass(frozen=True, slots=True)
class _Selected:
    """One selected view, by frame index (the selection the graph is built from, kept in frame order)."""

    frame_index: int
    represented_objects: frozenset[int]


@dataclass(frozen=True, slots=True, eq=False)
class _FrameMeta:
    time_s: float
    world_T_cam: Pose
    intrinsics: Intrinsics


# ---------------------------------------------------------------------------------- builder


class GraphBuilder:
    """Builds the scene graph from posed RGB-D frames and their detections (module docstring).

    Args:
        config: the layers' configuration.
        view_selector: the view layer; None builds the one ``config.view_selector`` names.
        room_classifier: called for each selected view without room evidence; None: views get
            room evidence only through :meth:`add_room_evidence`.
        embed_crops: computes embeddings of detections that have none; None leaves them
            without (geometry-only fusion then needs ``objects.sim_threshold < 1``).

    >>> builder = GraphBuilder()
    >>> builder.graph.summary()
    GraphSummary(rooms=0, views=0, frames_seen=0, objects=0)
    """

    def __init__(
        self,
        config: GraphBuilderConfig | None = None,
        view_selector: ViewSelector | None = None,
        room_classifier: RoomClassifierFn | None = None,
        embed_crops: CropEmbedder | None = None,
    ) -> None:
        self._config = GraphBuilderConfig() if config is None else config
        if not isinstance(self._config, GraphBuilderConfig):
            raise ConfigError(f"expected a GraphBuilderConfig, got {type(self._config).__name__}")
        if view_selector is None:
            if self._config.view_selector == "obsgraph":
                view_selector = IncrementalViewLayer(self._config.views)
            else:
                view_selector = SnapshotMemory(self._config.snapshots)
        elif not isinstance(view_selector, ViewSelector):
            raise ConfigError(
                f"view_selector must implement ViewSelector.select_views, got {type(view_selector).__name__}"
            )
        self._selector = view_selector
        self._room_classifier = room_classifier
        self._embed_crops = embed_crops
        self._objects = ObjectLayer(self._config.objects)
        self._rooms = RoomLayer(self._config.rooms)
        self._frames: dict[int, _FrameMeta] = {}
        self._images: dict[int, FrameImage] = {}
        self._crop_ids: dict[tuple[int, tuple[int, int, int, int]], NDArray[np.int32] | None] = {}
        self._selected: tuple[_Selected, ...] = ()
        self._graph = SceneGraph(room_types=self._config.rooms.room_types)

    # ----------------------------------------------------------------------------- reads

    @property
    def config(self) -> GraphBuilderConfig:
        """The configuration."""
        return self._config

    @property
    def graph(self) -> SceneGraph:
        """The current scene graph (immutable; a new one after every update)."""
        return self._graph

    @property
    def object_layer(self) -> ObjectLayer:
        """The object layer, for inspection (mutating it breaks the builder)."""
        return self._objects

    @property
    def room_layer(self) -> RoomLayer:
        """The room layer, for inspection (mutating it breaks the builder)."""
        return self._rooms

    @property
    def view_selector(self) -> ViewSelector:
        """The view selector, for inspection (mutating it breaks the builder)."""
        return self._selector

    @property
    def views_without_room_evidence(self) -> tuple[NodeId, ...]:
        """Selected views that have no room evidence yet, ascending."""
        known = set(self._rooms.view_indices)
        return tuple(view_id(s.frame_index) for s in self._selected if s.frame_index not in known)

    # ----------------------------------------------------------------------------- updates

    def update(
        self,
        observations: Sequence[Observation],
        detections: Sequence[Sequence[Detection]],
        *,
        free_space: FreeSpaceMap | None = None,
        agent_xy: ArrayLike | None = None,
    ) -> GraphDelta:
        """Fuse a batch of frames and bring all three layers up to date (module docstring).

        Args:
            observations: new frames (frame indices not fused before, distinct).
            detections: per observation, its detections.
            free_space: the current top-down free-space map; re-segments the rooms when given.
            agent_xy: ``(2,)`` agent position (world x–y, metres) for the view selector; by
                default the camera position of the last observation. With no observations the
                view selector does not run.

        Raises:
            FormatError: mismatched inputs, repeated frames or detections of another frame (all
                checked before anything changes); malformed masks or embeddings (the frames
                before the bad one stay fused); a room classifier's prediction about objects the
                view does not see.
        """
        batch = self._checked_batch(observations, detections)
        if free_space is not None and not isinstance(free_space, FreeSpaceMap):
            raise FormatError(f"free_space must be a FreeSpaceMap, got {type(free_space).__name__}")
        processed = []
        for observation, frame_detections in batch:
            update = self._objects.update(observation, self._with_embeddings(observation, frame_detections))
            self._record_frame(observation, update)
            self._forward_object_changes(update)
            processed.append(observation.frame_index)
        if batch:
            last_xy = batch[-1][0].world_T_cam.translation[:2]
            self._select_views(last_xy if agent_xy is None else agent_xy)
        self._rooms.set_object_centers({i: obj.center for i, obj in self._objects.objects.items()})
        if free_space is not None:
            self._rooms.update_segmentation(free_space.free_mask, free_space.origin_xy, free_space.cell_size_m)
        images = {observation.frame_index: observation.rgb for observation, _ in batch}
        classified = self._classify_new_views(images)
        self._evict_frames()
        return self._rebuild(tuple(processed), classified)

    def add_room_evidence(self, evidence: Sequence[ViewRoomEvidence]) -> GraphDelta:
        """Add room evidence for selected views (e.g. from batched VLM queries) and update the graph.

        Raises:
            FormatError: a record is not for a currently selected view, the view already has
                evidence (or two records are for one view), or a record names objects the view
                does not see; nothing is added then.
        """
        records = list(evidence)
        selected = {s.frame_index for s in self._selected}
        known = set(self._rooms.view_indices)
        for record in records:
            if not isinstance(record, ViewRoomEvidence):
                raise FormatError(f"expected ViewRoomEvidence records, got {type(record).__name__}")
            if record.view_index not in selected:
                raise FormatError(f"{view_id(record.view_index)} is not a selected view of the graph")
            if record.view_index in known:
                raise FormatError(f"{view_id(record.view_index)} already has room evidence")
            known.add(record.view_index)
            self._check_evidence_objects(record.view_index, record.object_indices)
        for record in records:
            self._rooms.add_view_evidence(record)
        return self._rebuild((), tuple(sorted(view_id(record.view_index) for record in records)))

    # ----------------------------------------------------------------------------- persistence

    def to_state(self) -> GraphBuilderState:
        """The whole builder as plain data; :meth:`from_state` restores it exactly.

        Raises:
            FormatError: the view selector cannot be saved (it has no ``to_state``).
        """
        selector = self._selector
        if not isinstance(selector, PersistentViewSelector):
            raise FormatError(
                f"the view selector {type(selector).__name__} has no to_state(); the builder cannot be saved"
            )
        kinds = [kind for kind, cls in _SELECTOR_KINDS.items() if type(selector) is cls]
        kind = kinds[0] if kinds else f"{type(selector).__module__}.{type(selector).__qualname__}"
        objects, rooms, views = self._objects.to_state(), self._rooms.to_state(), selector.to_state()
        return GraphBuilderState(
            config=config_to_dict(self._config),
            graph=self._graph,
            object_layer=objects,
            room_layer=rooms,
            view_selector_kind=kind,
            view_selector=StoredLayerState(dict(views.arrays), views.document),  # any selector's state, as data
        )

    @classmethod
    def from_state(
        cls,
        state: GraphBuilderState,
        room_classifier: RoomClassifierFn | None = None,
        embed_crops: CropEmbedder | None = None,
        view_selector_type: type | None = None,
    ) -> GraphBuilder:
        """Restore a builder from :meth:`to_state`; the callables are not part of the state.

        Args:
            state: from :meth:`to_state` or :func:`~obsgraph.graph.io.load_builder_state`.
            room_classifier: as in the constructor.
            embed_crops: as in the constructor.
            view_selector_type: the class of a custom view selector (one with ``to_state`` and a
                ``from_state`` class method); the built-in kinds need none.

        Raises:
            FormatError: a view selector kind that is unknown or does not match
                ``view_selector_type``, malformed layer states, or layers that do not reproduce
                the stored graph.
        """
        config = config_from_dict(GraphBuilderConfig, state.config)
        kind = state.view_selector_kind
        selector_type = _SELECTOR_KINDS.get(kind)
        if view_selector_type is not None:
            given = f"{view_selector_type.__module__}.{view_selector_type.__qualname__}"
            if selector_type not in (None, view_selector_type) or (selector_type is None and given != kind):
                raise FormatError(f"the saved view selector is of kind {kind!r}, not {given!r}")
            selector_type = view_selector_type
        if selector_type is None:
            raise FormatError(
                f"cannot restore a view selector of kind {kind!r}: pass its class as view_selector_type "
                f"(built-in kinds: {sorted(_SELECTOR_KINDS)})"
            )
        restore = cast(_RestorableSelector, selector_type)  # a built-in kind, or a class with from_state (Args)
        selector = restore.from_state(state.view_selector)
        builder = cls(config, selector, room_classifier, embed_crops)
        builder._objects = ObjectLayer.from_state(state.object_layer)
        builder._rooms = RoomLayer.from_state(state.room_layer)
        if builder._objects.config != config.objects or builder._rooms.config != config.rooms:
            raise FormatError("the saved layer states were written with another config than the builder's")
        graph = state.graph
        for record in graph.frames.values():
            builder._frames[record.frame_index] = _FrameMeta(record.time_s, record.world_T_cam, record.intrinsics)
            if record.image is not None:
                builder._images[record.frame_index] = record.image
        for node in graph.objects.values():
            builder._crop_ids[(node.best_crop.frame_index, node.best_crop.crop_box_xyxy)] = node.crop_instance_ids
        builder._selected = tuple(
            _Selected(view.frame_index, frozenset(o.index for o in view.represented_object_ids))
            for view in graph.views.values()
        )
        builder._graph = builder._build_graph()
        if builder._graph != graph:
            raise FormatError("the saved layer states do not reproduce the saved graph (inconsistent files)")
        return builder

    def save(self, directory: str | Path) -> None:
        """Write the graph and the whole builder state to ``directory``
        (:func:`obsgraph.graph.io.save_graph`), so that building can resume after :meth:`load`."""
        save_graph(self, directory)

    @classmethod
    def load(
        cls,
        directory: str | Path,
        room_classifier: RoomClassifierFn | None = None,
        embed_crops: CropEmbedder | None = None,
        view_selector_type: type | None = None,
    ) -> GraphBuilder:
        """Restore a builder written by :meth:`save` (arguments as :meth:`from_state`);
        raises :class:`FormatError`."""
        return cls.from_state(load_builder_state(directory), room_classifier, embed_crops, view_selector_type)

    def __repr__(self) -> str:
        return f"GraphBuilder({self._graph!r})"

    # ----------------------------------------------------------------------------- internals

    def _checked_batch(
        self, observations: Sequence[Observation], detections: Sequence[Sequence[Detection]]
    ) -> list[tuple[Observation, list[Detection]]]:
        observation_list, detection_lists = list(observations), [list(d) for d in detections]
        if len(observation_list) != len(detection_lists):
            raise FormatError(f"got {len(observation_list)} observations but {len(detection_lists)} detection lists")
        seen: set[int] = set()
        for observation, frame_detections in zip(observation_list, detection_lists):
            if not isinstance(observation, Observation):
                raise FormatError(f"expected Observation records, got {type(observation).__name__}")
            index = observation.frame_index
            if index in seen or index in self._frames:
                raise FormatError(f"frame {index} appears twice (frames are fused once)")
            seen.add(index)
            for k, detection in enumerate(frame_detections):
                if not isinstance(detection, Detection):
                    raise FormatError(
                        f"detection {k} of frame {index} is a {type(detection).__name__}, not a Detection"
                    )
                if detection.frame_index != index:
                    raise FormatError(f"detection {k} of frame {index} belongs to frame {detection.frame_index}")
        return list(zip(observation_list, detection_lists))

    def _with_embeddings(self, observation: Observation, detections: list[Detection]) -> list[Detection]:
        """The detections with embeddings from ``embed_crops`` where they had none."""
        missing = [k for k, detection in enumerate(detections) if detection.embedding is None]
        if self._embed_crops is None or not missing:
            return detections
        vectors = np.asarray(self._embed_crops(observation.rgb, [detections[k] for k in missing]), np.float32)
        if vectors.ndim != 2 or vectors.shape[0] != len(missing):
            raise FormatError(f"embed_crops returned shape {vectors.shape} for {len(missing)} detections")
        out = list(detections)
        for row, k in enumerate(missing):
            out[k] = dataclasses.replace(detections[k], embedding=vectors[row].copy())
        return out

    def _record_frame(self, observation: Observation, update: ObjectUpdate) -> None:
        """Keep the frame's metadata, its image (store policy) and the ids under new best crops."""
        store = self._config.frames
        index = observation.frame_index
        self._frames[index] = _FrameMeta(observation.time_s, observation.world_T_cam, observation.intrinsics)
        ids = observation.instance_ids if store.keep_instance_ids else None
        has_objects = any(o is not None for o in update.detection_object_indices)
        if store.keep == "all" or has_objects:
            self._images[index] = FrameImage.encode(index, observation.rgb, ids, store.codec, store.jpeg_quality)
        touched = (*update.created, *update.matched, *(merge.into_index for merge in update.merged))
        for o in touched:
            crop = self._objects.objects[o].best_crop if self._objects.has_object(o) else None
            if crop is None or crop.frame_index != index:
                continue
            key = (index, crop.crop_box_xyxy)
            if key not in self._crop_ids:
                x0, y0, x1, y1 = crop.crop_box_xyxy
                cut = None if ids is None else np.array(ids[y0:y1, x0:x1], np.int32)
                if cut is not None:
                    cut.setflags(write=False)
                self._crop_ids[key] = cut

    def _forward_object_changes(self, update: ObjectUpdate) -> None:
        """Mirror the object layer's cleanup merges and removals in the room layer."""
        known = set(self._rooms.object_indices)
        for merge in update.merged:
            if merge.from_index in known:
                self._rooms.merge_objects(merge.into_index, merge.from_index)
                known = set(self._rooms.object_indices)
        for index in update.removed:
            if index in known:
                self._rooms.remove_object(index)
                known.discard(index)

    def _select_views(self, agent_xy: ArrayLike) -> None:
        """Run the view selector on the current visibility (module docstring, step 2).

        Object centres of removed or merged-away objects (empty columns) are passed as 0.
        """
        layer = self._objects
        frames = layer.frame_indices
        visibility = layer.visibility()
        coo = visibility.tocoo()
        sightings = [layer.find_sighting(frames[r], c) for r, c in zip(coo.row.tolist(), coo.col.tolist())]
        scores = np.array([s.confidence for s in sightings], np.float64)  # type: ignore[union-attr]  # every entry has a sighting
        confidences = sp.csr_matrix((scores, (coo.row, coo.col)), shape=visibility.shape)
        centers = np.zeros((layer.n_object_slots, 2))
        for index, obj in layer.objects.items():
            centers[index] = obj.center[:2]

        def embedding(row: int, obj: int) -> NDArray[np.float32] | None:
            return layer.view_embedding(frames[row], obj)

        selection: ViewSelection = self._selector.select_views(
            visibility,
            confidences=confidences,
            object_centers_xy=centers,
            agent_xy=np.asarray(agent_xy, np.float64),
            embeddings=embedding,
        )
        self._selected = tuple(
            sorted(
                (_Selected(frames[s.view], frozenset(s.represented_objects)) for s in selection.views),
                key=lambda selected: selected.frame_index,
            )
        )

    def _classify_new_views(self, images: Mapping[int, NDArray[np.uint8]]) -> tuple[NodeId, ...]:
        if self._room_classifier is None:
            return ()
        known = set(self._rooms.view_indices)
        classified = []
        for selected in self._selected:
            index = selected.frame_index
            if index in known:
                continue
            seen = self._objects.objects_in_frame(index)
            objects = self._objects.objects
            image = images.get(index)
            if image is None and index in self._images:
                image = self._images[index].rgb
            camera = self._frames[index].world_T_cam.translation
            query = RoomQuery(
                frame_index=index,
                camera_xy=(float(camera[0]), float(camera[1])),
                object_labels=tuple((o, objects[o].label) for o in seen),
                rgb=image,
                instance_ids=MappingProxyType(
                    {o: instance for o in seen if (instance := objects[o].instance_id) is not None}
                ),
            )
            prediction = self._room_classifier(query)
            self._check_evidence_objects(index, tuple(prediction.object_likelihoods))
            self._rooms.add_view_evidence(ViewRoomEvidence.from_prediction(index, query.camera_xy, prediction, seen))
            classified.append(view_id(index))
        return tuple(classified)

    def _check_evidence_objects(self, frame_index: int, object_indices: Sequence[int]) -> None:
        unseen = sorted(set(object_indices) - set(self._objects.objects_in_frame(frame_index)))
        if unseen:
            raise FormatError(
                f"room evidence for {view_id(frame_index)} names objects it does not see: "
                f"{[str(object_id(o)) for o in unseen]}"
            )

    def _evict_frames(self) -> None:
        limit = self._config.frames.max_frames
        if not limit or len(self._images) <= limit:
            return
        protected = {s.frame_index for s in self._selected}
        for index in [i for i in self._images if i not in protected][: len(self._images) - limit]:
            del self._images[index]

    def _rebuild(self, processed: tuple[int, ...], classified: tuple[NodeId, ...]) -> GraphDelta:
        live_keys = {(obj.best_crop.frame_index, obj.best_crop.crop_box_xyxy) for obj in self._objects.objects.values()}
        self._crop_ids = {key: ids for key, ids in self._crop_ids.items() if key in live_keys}
        previous, self._graph = self._graph, self._build_graph()
        return GraphDelta(
            frame_indices=processed,
            rooms=_layer_delta(previous.rooms, self._graph.rooms),
            views=_layer_delta(previous.views, self._graph.views),
            objects=_layer_delta(previous.objects, self._graph.objects),
            classified_views=classified,
        )

    def _build_graph(self) -> SceneGraph:
        """The graph of the layers' current state (module docstring, step 4)."""
        rooms_layer, objects = self._rooms, self._objects.objects
        room_types = self._config.rooms.room_types
        known_views = set(rooms_layer.view_indices)
        room_of_object = {o: rooms_layer.room_of_object(o) for o in objects}
        frames = [
            FrameRecord(index, meta.time_s, meta.world_T_cam, meta.intrinsics, self._images.get(index))
            for index, meta in self._frames.items()
        ]
        views = []
        rooms_of_view: dict[int, tuple[int, ...]] = {}
        for selected in self._selected:
            index = selected.frame_index
            seen = self._objects.objects_in_frame(index)
            if index in known_views:
                rooms = rooms_layer.rooms_of_view(index)
            else:
                rooms = tuple(sorted({r for o in seen if (r := room_of_object[o]) is not None}))
            rooms_of_view[index] = rooms
            meta = self._frames[index]
            views.append(
                ViewNode(
                    id=view_id(index),
                    frame_index=index,
                    time_s=meta.time_s,
                    world_T_cam=meta.world_T_cam,
                    intrinsics=meta.intrinsics,
                    object_ids=tuple(object_id(o) for o in seen),
                    represented_object_ids=tuple(object_id(o) for o in sorted(selected.represented_objects)),
                    room_ids=tuple(room_id(r) for r in rooms),
                    image=self._images.get(index),
                )
            )
        room_nodes = [
            RoomNode(
                id=room_id(room.index),
                name=room.name,
                room_type=room.room_type,
                region_label=room.label,
                area_m2=room.area_m2,
                centroid_xy=room.centroid_xy,
                bbox_min_xy=room.bbox_min_xy,
                bbox_max_xy=room.bbox_max_xy,
                type_scores=dict(zip(room_types, room.type_scores)),
                object_ids=tuple(object_id(o) for o in room.object_indices),
                view_ids=tuple(view_id(v) for v, rs in sorted(rooms_of_view.items()) if room.index in rs),
            )
            for room in rooms_layer.rooms
        ]
        object_nodes = [
            ObjectNode(
                id=object_id(index),
                label=obj.label,
                class_votes=obj.class_votes,
                instance_votes=obj.instance_votes,
                confidence=obj.confidence,
                bbox_min=obj.bbox_min,
                bbox_max=obj.bbox_max,
                points=obj.points,
                embedding=obj.embedding,
                n_detections=obj.n_detections,
                frame_indices=obj.frame_indices,
                room_id=None if (room_index := room_of_object[index]) is None else room_id(room_index),
                room_posterior=rooms_layer.object_room_posterior(index),
                best_crop=obj.best_crop,
                crop_instance_ids=self._crop_ids.get((obj.best_crop.frame_index, obj.best_crop.crop_box_xyxy)),
            )
            for index, obj in objects.items()
        ]
        return SceneGraph(room_nodes, views, object_nodes, frames, room_types, rooms_layer.segmentation)


def _layer_delta(before: Mapping[NodeId, Any], after: Mapping[NodeId, Any]) -> LayerDelta:
    return LayerDelta(
        added=tuple(i for i in after if i not in before),
        removed=tuple(i for i in before if i not in after),
        changed=tuple(i for i in after if i in before and after[i] != before[i]),
    )
