"""The room layer: room instances with a type and a top-down region, fused from per-view evidence.

DESIGN §4 "Room layer" and paper §3.1. Three pieces, all on plain data (the room classifiers
live in :mod:`obsgraph.perception.rooms`; the agent runs one per view and hands its prediction
over as a :class:`ViewRoomEvidence`):

**Geometric room segmentation** (:func:`segment_rooms`) of a top-down free-space mask into
doorway-separated regions. Grid convention (as :class:`~obsgraph.envs.embedded.navigation.NavGrid`):
cell ``(row, col)`` covers ``x ∈ [x0 + col·s, x0 + (col+1)·s)``, ``y ∈ [y0 + row·s, y0 + (row+1)·s)``
with ``(x0, y0) = origin_xy`` and ``s = cell_size_m``; rows grow with y.

1. The clearance of each free cell is its distance to the nearest non-free cell centre (outside
   the grid counts as non-free) minus half a cell, i.e. its distance to the obstacle boundary,
   so a passage ``n`` cells wide has a largest clearance of ``n·s / 2``.
2. Seeds are the 4-connected components of the cells with clearance ``> door_width_m / 2``:
   every passage at most ``door_width_m`` wide (doorways) is cut.
3. Every free cell joins the seed that is geodesically closest inside the free mask (one
   multi-source Dijkstra over the 8-connected free grid, diagonals not cutting corners; exact
   ties are broken by the Dijkstra's visiting order, deterministically), so regions meet where
   a doorway is split between its two sides — unlike a Euclidean nearest-seed assignment,
   which leaks through walls.
4. Regions smaller than ``min_room_area_m2`` lose their seed and the growth is redone (the
   remaining regions only grow, so this ends after one repeat); free components that no seed
   reached become regions of their own if they are large enough, else stay unlabelled (0).
5. Labels are renumbered ``1..n`` in raster order of their first cell (deterministic).

Limitation: furniture in the mask narrows passages too, so a mask with furniture can split a
room where the gap between two pieces is at most ``door_width_m``. Give it the walls' free space
(e.g. occupancy at door height) or a door width below the narrowest furniture gap to avoid it.
``door_width_m`` is measured in the mask given: for a free mask already inflated by the agent
radius ``r`` use the doorway's clear width minus ``2r`` plus a margin.

**Object room posteriors** by Bayes' rule in log space. A view's likelihood vector for an
object is normalised by its maximum and floored at ``likelihood_floor`` (a likelihood of 0
would veto a type forever; the floor caps one view's evidence against a type at a factor
``1 / likelihood_floor``, and the normalisation keeps likelihoods as small as 1e-300 exact);
then ``log P(r_o = k | views) = log prior_k + Σ_v log L_v(o, k) − logsumexp``. Types missing from
a likelihood mapping count as 0 (floored).

**Rooms and assignments.** Each region of the current segmentation is a room instance
(:class:`Room`, node id ``R<index>``). Views are located by their camera position, objects by
their centre: the region of the cell containing the point, or else of the nearest labelled cell
within ``locate_radius_m`` (object centres usually lie on furniture, which is not free space).

- *Room type* = argmax of the type evidence located in the region: ``view_type_weight ×`` the
  type probabilities of its views plus ``object_type_weight ×`` the posteriors of its objects
  that have evidence (soft votes, so one overconfident object does not decide); None without
  evidence. Names follow the house generator's rule (:func:`obsgraph.core.vocabulary.room_names`):
  ``"bedroom"`` when it is the only bedroom, else ``"bedroom 1"``, ``"bedroom 2"`` … west to east
  by region centroid (``"room"``, ``"room 1"`` … when untyped), so a room that matches the
  house's takes the house's name and an answer that names it means the same room.
- *Object → room*: an object belongs to the room whose region contains its centre iff its
  posterior argmax type (with posterior ``>= min_object_posterior``) equals the room's type.
  When they disagree the object is left unassigned rather than sent to the nearest room of its
  type: the disagreement means noise in the classifier or the segmentation, and a far-away room
  of that type is more often wrong than right (the paper's conservative fusion).
- *View → rooms* (the paper's two sources, and a third): (1) *direct*: the rooms the view can
  see — the room of its camera and the rooms of the objects it shows — whose type has a view
  probability ``>= min_view_prob``; (2) *object cues*: the rooms its objects are assigned to;
  (3) *where it was taken*: the room its camera stands in, always, and first: a view's rooms
  are its camera's room (when the camera stands in one), then the others ascending, so
  ``rooms_of_view(v)[0]`` is the room a person would say the picture was taken in. Departure
  from the paper: a view from a hallway looking through a doorway is mostly of the kitchen, so
  (1) and (2) give only the kitchen, and the hallway lost the view although the view shows its
  floor and the agent stood there (graph-quality benchmark: 0.77 of views were in their
  camera's room).

**Re-segmentation** (:meth:`RoomLayer.set_segmentation`) keeps room indices stable: a new region
takes the index of the previous room whose region overlaps it with IoU ``> match_iou``
(greedily by decreasing IoU; above 0.5 such a partner is unique), measured in world area by
locating the new region's cell centres in the previous segmentation; other regions get new
indices, and indices of rooms that disappear are never reused.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Protocol, TypeAlias

import numpy as np
import pydantic
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage, sparse
from scipy.sparse.csgraph import dijkstra
from scipy.special import softmax

from obsgraph.core.checks import check_fraction, check_real, is_integer
from obsgraph.core.config import config_from_dict, config_to_dict
from obsgraph.core.errors import ConfigError, FormatError, NodeNotFound
from obsgraph.core.ids import NodeId, room_id
from obsgraph.core.vocabulary import DEFAULT_ROOM_TYPES, room_names
from obsgraph.graph.nodes import (
    LayerState,
    RoomRegion,
    RoomSegmentation,
    SegmentationDocument,
    StateDocument,
    parse_state,
    xy_pair,
)

# RoomRegion and RoomSegmentation are records of obsgraph.graph.nodes, re-exported.
__all__ = [
    "DEFAULT_ROOM_TYPES",
    "Room",
    "RoomLayer",
    "RoomLayerConfig",
    "RoomLayerState",
    "RoomPredictionLike",
    "RoomRegion",
    "RoomSegmentation",
    "RoomSegmentationConfig",
    "SegmentationUpdate",
    "ViewRoomEvidence",
    "segment_rooms",
]

#: Version of the plain-data layout written by :meth:`RoomLayer.to_state`.
STATE_VERSION = 1


# ----------------------------------------------------------------------------------- config


@dataclass(frozen=True, slots=True)
class RoomSegmentationConfig:
    """Parameters of :func:`segment_rooms` (the cell size comes with the mask).

    Attributes:
        door_width_m: free passages at most this wide (metres, in the mask given) separate
            rooms; rooms and hallways must be wider to get a region of their own.
        min_room_area_m2: regions smaller than this are absorbed by their neighbours (or left
            unlabelled when they have none).
    """

    door_width_m: float = 1.0
    min_room_area_m2: float = 1.0

    def __post_init__(self) -> None:
        check_real("RoomSegmentationConfig", "door_width_m", self.door_width_m, low=0, low_open=True)
        check_real("RoomSegmentationConfig", "min_room_area_m2", self.min_room_area_m2, low=0)


@dataclass(frozen=True, slots=True)
class RoomLayerConfig:
    """Parameters of the :class:`RoomLayer` (module docstring).

    Attributes:
        room_types: the room types, in a fixed order (default: the embedded world's).
        prior: prior probability of each room type for an object, aligned with ``room_types``
            (positive; normalised); None is uniform.
        min_view_prob: a view is assigned directly to a room it sees when its probability of
            the room's type is at least this.
        min_object_posterior: an object has a room type only when its posterior argmax reaches
            this.
        likelihood_floor: smallest likelihood relative to a view's most likely type, in (0, 1).
        view_type_weight: weight of a view's type probabilities in the type of its camera's room.
        object_type_weight: weight of an object's posterior in the type of its centre's room.
        locate_radius_m: points outside every region are located in the nearest region within
            this distance (between cell centres); farther ones are in no room.
        match_iou: a re-segmented region keeps a previous room's index above this IoU, in (0, 1].
        segmentation: parameters of :func:`segment_rooms` for :meth:`RoomLayer.update_segmentation`.
    """

    room_types: tuple[str, ...] = DEFAULT_ROOM_TYPES
    prior: tuple[float, ...] | None = None
    min_view_prob: float = 0.5
    min_object_posterior: float = 0.5
    likelihood_floor: float = 1e-6
    view_type_weight: float = 1.0
    object_type_weight: float = 1.0
    locate_radius_m: float = 0.75
    match_iou: float = 0.5
    segmentation: RoomSegmentationConfig = RoomSegmentationConfig()

    def __post_init__(self) -> None:
        types = self.room_types
        if not types or len(set(types)) != len(types) or not all(isinstance(t, str) and t for t in types):
            raise ConfigError(f"RoomLayerConfig.room_types must be distinct non-empty strings, got {types}")
        if self.prior is not None:
            if len(self.prior) != len(types):
                raise ConfigError(f"RoomLayerConfig.prior has {len(self.prior)} values for {len(types)} room types")
            if not all(math.isfinite(p) and p > 0.0 for p in self.prior):
                raise ConfigError(f"RoomLayerConfig.prior values must be positive and finite, got {self.prior}")
        for name in ("min_view_prob", "min_object_posterior"):
            check_fraction("RoomLayerConfig", name, getattr(self, name))
        check_fraction("RoomLayerConfig", "likelihood_floor", self.likelihood_floor, low_open=True, high_open=True)
        for name in ("view_type_weight", "object_type_weight", "locate_radius_m"):
            check_real("RoomLayerConfig", name, getattr(self, name), low=0)
        check_fraction("RoomLayerConfig", "match_iou", self.match_iou, low_open=True)

    @property
    def log_prior(self) -> NDArray[np.float64]:
        """``(n_types,)`` normalised log prior."""
        prior = np.ones(len(self.room_types)) if self.prior is None else np.asarray(self.prior, np.float64)
        log_prior: NDArray[np.float64] = np.log(prior / prior.sum())
        return log_prior


# ----------------------------------------------------------------------------- segmentation


def _free_grid_graph(free: NDArray[np.bool_], cell: float) -> sparse.csr_matrix:
    """Undirected 8-connected graph over the cells of ``free`` (node = flat index), edge lengths
    in metres; a diagonal edge needs both cells beside it free (no corner cutting)."""
    h, w = free.shape
    index = np.arange(h * w).reshape(h, w)
    square = free[:-1, :-1] & free[1:, 1:] & free[1:, :-1] & free[:-1, 1:]
    pairs = [
        (free[:, :-1] & free[:, 1:], index[:, :-1], index[:, 1:], cell),
        (free[:-1, :] & free[1:, :], index[:-1, :], index[1:, :], cell),
        (square, index[:-1, :-1], index[1:, 1:], cell * math.sqrt(2.0)),
        (square, index[:-1, 1:], index[1:, :-1], cell * math.sqrt(2.0)),
    ]
    src = np.concatenate([a[m] for m, a, _, _ in pairs])
    dst = np.concatenate([b[m] for m, _, b, _ in pairs])
    length = np.concatenate([np.full(int(m.sum()), d) for m, _, _, d in pairs])
    return sparse.csr_matrix((length, (src, dst)), shape=(h * w, h * w))


def _grow(graph: sparse.csr_matrix, seeds: NDArray[np.int32], active: NDArray[np.bool_]) -> NDArray[np.int32]:
    """Label of the geodesically nearest active seed for every node (0 when unreachable)."""
    seed_labels = seeds.ravel()
    sources = np.flatnonzero(active[seed_labels])
    grown = np.zeros(seed_labels.shape, np.int32)
    if sources.size == 0:
        return grown.reshape(seeds.shape)
    _, _, nearest = dijkstra(graph, directed=False, indices=sources, min_only=True, return_predecessors=True)
    reached = nearest >= 0
    grown[reached] = seed_labels[nearest[reached]]
    return grown.reshape(seeds.shape)


def segment_rooms(
    free_mask: ArrayLike,
    cell_size_m: float,
    origin_xy: ArrayLike,
    config: RoomSegmentationConfig = RoomSegmentationConfig(),
) -> RoomSegmentation:
    """Split a top-down free-space mask into doorway-separated rooms (module docstring, steps 1–5).

    Args:
        free_mask: ``(H, W)`` bool, True where the floor is free (rows along world y).
        cell_size_m: cell edge in metres.
        origin_xy: world ``(x, y)`` of the lower-left corner of cell ``(0, 0)``.
        config: door width and smallest room area.

    Returns:
        The segmentation; every labelled cell is free, labels are ``1..n``.

    Raises:
        FormatError: the mask is not a non-empty 2-D bool array, or the cell size or origin is bad.

    >>> free = np.zeros((10, 21), bool); free[1:9, 1:10] = free[1:9, 11:20] = True; free[4:6, 10] = True
    >>> segmentation = segment_rooms(free, 0.1, (0.0, 0.0), RoomSegmentationConfig(0.3, 0.2))
    >>> [region.area_m2 > 0.7 for region in segmentation.regions], segmentation.labels[5, [2, 18]].tolist()
    ([True, True], [1, 2])
    """
    free = np.asarray(free_mask)
    if free.ndim != 2 or free.size == 0 or free.dtype != np.bool_:
        raise FormatError(f"free_mask must be a non-empty 2-D bool array, got {free.dtype} {free.shape}")
    cell = float(cell_size_m)
    if not (math.isfinite(cell) and cell > 0.0):
        raise FormatError(f"cell_size_m must be positive and finite, got {cell_size_m}")
    origin = xy_pair(origin_xy, "origin_xy")
    if not free.any():
        return RoomSegmentation(np.zeros(free.shape, np.int32), cell, origin)
    clearance_m = ndimage.distance_transform_edt(np.pad(free, 1))[1:-1, 1:-1] * cell - cell / 2.0
    labelled, n_seeds = ndimage.label(free & (clearance_m > config.door_width_m / 2.0))
    seeds = labelled.astype(np.int32)
    graph = _free_grid_graph(free, cell)
    active = np.ones(n_seeds + 1, np.bool_)
    active[0] = False
    cell_area = cell * cell
    while True:
        grown = _grow(graph, seeds, active)
        area = np.bincount(grown.ravel(), minlength=n_seeds + 1) * cell_area
        small = active & (area < config.min_room_area_m2)
        if not small.any():
            break
        active &= ~small
    rest, n_rest = ndimage.label(free & (grown == 0))
    rest_area = np.bincount(rest.ravel(), minlength=n_rest + 1) * cell_area
    keep = rest_area >= config.min_room_area_m2
    keep[0] = False
    rest_labels = np.where(keep, np.arange(n_rest + 1) + n_seeds, 0).astype(np.int32)
    combined = np.where(grown > 0, grown, rest_labels[rest])
    present, first = np.unique(combined.ravel(), return_index=True)
    first, present = first[present > 0], present[present > 0]
    relabel = np.zeros(int(combined.max()) + 1, np.int32)
    relabel[present[np.argsort(first)]] = np.arange(1, len(present) + 1, dtype=np.int32)
    return RoomSegmentation(relabel[combined], cell, origin)


# ---------------------------------------------------------------------------------- evidence


class RoomPredictionLike(Protocol):
    """Anything with a room classifier's prediction attributes
    (:class:`obsgraph.perception.rooms.RoomPrediction` among them)."""

    @property
    def type_probs(self) -> Mapping[str, float]:
        """Probability of each room type for the view."""

    @property
    def object_likelihoods(self) -> Mapping[int, Mapping[str, float]]:
        """Per object index, the likelihood of the view given each room type."""


def _frozen_values(values: Mapping[str, float], what: str) -> Mapping[str, float]:
    out = {}
    for room_type, value in values.items():
        value = float(value)
        if not (math.isfinite(value) and value >= 0.0):
            raise FormatError(f"{what}: {room_type!r} must be finite and non-negative, got {value}")
        out[str(room_type)] = value
    if not any(v > 0.0 for v in out.values()):
        raise FormatError(f"{what} needs a positive value, got {out}")
    return MappingProxyType(out)


def _check_index(value: Any, what: str) -> int:
    if not is_integer(value) or value < 0:
        raise FormatError(f"{what} must be a non-negative integer, got {value!r}")
    return int(value)


@dataclass(frozen=True, slots=True, eq=False)
class ViewRoomEvidence:
    """A room classifier's verdict on one view, with where the view was taken.

    Attributes:
        view_index: the view (frame) index, ``V<view_index>``.
        camera_xy: world ``(x, y)`` of the camera centre in metres.
        type_probs: probability of each room type for the view (types of the layer's config;
            missing ones are 0; renormalised).
        object_likelihoods: per object index, ``P(view | object in room type k)`` (non-negative,
            any scale; missing types are 0).
        object_indices: every object the view shows (sorted; the likelihood keys are added), so
            that objects without likelihoods still tie the view to their rooms.
    """

    view_index: int
    camera_xy: tuple[float, float]
    type_probs: Mapping[str, float]
    object_likelihoods: Mapping[int, Mapping[str, float]]
    object_indices: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "view_index", _check_index(self.view_index, "ViewRoomEvidence.view_index"))
        object.__setattr__(self, "camera_xy", xy_pair(self.camera_xy, "ViewRoomEvidence.camera_xy"))
        object.__setattr__(self, "type_probs", _frozen_values(self.type_probs, f"type_probs of V{self.view_index}"))
        likelihoods = {
            _check_index(key, "an object index"): _frozen_values(values, f"likelihood of O{key} in V{self.view_index}")
            for key, values in self.object_likelihoods.items()
        }
        object.__setattr__(self, "object_likelihoods", MappingProxyType(likelihoods))
        objects = {_check_index(o, "an object index") for o in self.object_indices} | set(likelihoods)
        object.__setattr__(self, "object_indices", tuple(sorted(objects)))

    @classmethod
    def from_prediction(
        cls,
        view_index: int,
        camera_xy: ArrayLike,
        prediction: RoomPredictionLike,
        object_indices: Sequence[int] = (),
    ) -> ViewRoomEvidence:
        """Evidence from a room classifier's prediction keyed by object index."""
        return cls(
            view_index,
            xy_pair(camera_xy, "ViewRoomEvidence.camera_xy"),
            prediction.type_probs,
            prediction.object_likelihoods,
            tuple(object_indices),
        )


# ------------------------------------------------------------------------------------ records


@dataclass(frozen=True, slots=True)
class Room:
    """One room instance of the layer (derived from the current segmentation and evidence).

    Attributes:
        index: stable room index; the node id is ``R<index>``.
        name: readable name (``"kitchen"``, ``"bedroom 2"``; ``"room"`` when untyped).
        room_type: the room's type, or None when no evidence is located in it.
        label: its region's label in :attr:`RoomLayer.segmentation`.
        area_m2: region area.
        centroid_xy: mean of the region's cell centres (world metres).
        bbox_min_xy: lower-left corner of the region's bounding box.
        bbox_max_xy: upper-right corner of the region's bounding box.
        type_scores: accumulated type evidence, aligned with :attr:`RoomLayerConfig.room_types`.
        view_indices: views assigned to the room (sorted).
        object_indices: objects assigned to the room (sorted).
    """

    index: int
    name: str
    room_type: str | None
    label: int
    area_m2: float
    centroid_xy: tuple[float, float]
    bbox_min_xy: tuple[float, float]
    bbox_max_xy: tuple[float, float]
    type_scores: tuple[float, ...]
    view_indices: tuple[int, ...]
    object_indices: tuple[int, ...]

    @property
    def node_id(self) -> NodeId:
        """``R<index>``."""
        return room_id(self.index)


@dataclass(frozen=True, slots=True)
class SegmentationUpdate:
    """How a new segmentation changed the room indices (each tuple sorted)."""

    kept: tuple[int, ...]
    created: tuple[int, ...]
    removed: tuple[int, ...]


#: The whole layer as plain data (:meth:`RoomLayer.to_state`): ``{"segmentation_labels": (H, W)
#: int32}`` (``(0, 0)`` without a segmentation) as arrays, the rest as a JSON-ready document.
RoomLayerState: TypeAlias = LayerState


@dataclass(slots=True, eq=False)
class _View:
    camera_xy: tuple[float, float]
    type_probs: NDArray[np.float64]
    object_log_likelihoods: dict[int, NDArray[np.float64]]
    object_indices: tuple[int, ...]


@dataclass(frozen=True, slots=True, eq=False)
class _Derived:
    rooms: Mapping[int, Room]
    room_of_object: Mapping[int, int | None]
    rooms_of_view: Mapping[int, tuple[int, ...]]


# -------------------------------------------------------------------------------------- layer


class RoomLayer:
    """Room instances, object room posteriors and room–view/object assignments (module docstring).

    The caller feeds it per-view evidence (:meth:`add_view_evidence`), the current object
    centres (:meth:`set_object_centers`) and the top-down free-space map
    (:meth:`update_segmentation`); rooms and assignments are recomputed lazily when read.

    >>> layer = RoomLayer(RoomLayerConfig(room_types=("kitchen", "bedroom")))
    >>> layer.add_view_evidence(ViewRoomEvidence(0, (0.5, 0.5), {"kitchen": 1},
    ...     {7: {"kitchen": 0.8, "bedroom": 0.2}}))
    >>> layer.add_view_evidence(ViewRoomEvidence(1, (0.5, 0.5), {"kitchen": 1},
    ...     {7: {"kitchen": 0.6, "bedroom": 0.4}}))
    >>> round(layer.object_room_posterior(7)["kitchen"], 4), layer.object_room_type(7)
    (0.8571, 'kitchen')
    """

    def __init__(self, config: RoomLayerConfig = RoomLayerConfig()) -> None:
        self._config = config
        self._type_index = {t: k for k, t in enumerate(config.room_types)}
        self._log_prior = config.log_prior
        self._log_floor = math.log(config.likelihood_floor)
        self._views: dict[int, _View] = {}
        self._object_centers: dict[int, tuple[float, float]] = {}
        self._segmentation: RoomSegmentation | None = None
        self._room_of_label: dict[int, int] = {}
        self._next_room_index = 0
        self._log_evidence: dict[int, NDArray[np.float64]] | None = None
        self._posteriors: dict[int, NDArray[np.float64]] = {}  # per object, for the current evidence
        self._derived: _Derived | None = None

    @property
    def config(self) -> RoomLayerConfig:
        """The layer's parameters."""
        return self._config

    @property
    def segmentation(self) -> RoomSegmentation | None:
        """The current room segmentation, or None before the first one."""
        return self._segmentation

    @property
    def view_indices(self) -> tuple[int, ...]:
        """Views with evidence (sorted)."""
        return tuple(sorted(self._views))

    @property
    def object_indices(self) -> tuple[int, ...]:
        """Objects the layer knows: with evidence or a centre (sorted)."""
        return tuple(sorted(set(self._evidence()) | set(self._object_centers)))

    @property
    def rooms(self) -> tuple[Room, ...]:
        """The room instances, by index."""
        return tuple(self._derive().rooms.values())

    # ----------------------------------------------------------------------------- inputs

    def add_view_evidence(self, evidence: ViewRoomEvidence) -> None:
        """Add one view's classification; its object likelihoods update the posteriors.

        Raises:
            FormatError: the view already has evidence, or a room type is not in the config.
        """
        if not isinstance(evidence, ViewRoomEvidence):
            raise FormatError(f"expected a ViewRoomEvidence, got {type(evidence).__name__}")
        if evidence.view_index in self._views:
            raise FormatError(f"V{evidence.view_index} already has room evidence; remove_view it first")
        where = f"V{evidence.view_index}"
        probs = self._type_vector(evidence.type_probs, f"type_probs of {where}")
        probs = probs / probs.sum()
        log_likelihoods = {
            o: self._normalised_log(self._type_vector(values, f"likelihood of O{o} in {where}"))
            for o, values in evidence.object_likelihoods.items()
        }
        self._views[evidence.view_index] = _View(evidence.camera_xy, probs, log_likelihoods, evidence.object_indices)
        self._changed(evidence=True)

    def remove_view(self, view_index: int) -> None:
        """Forget a view's evidence (e.g. when the view layer drops it); raises :class:`NodeNotFound`."""
        self._get_view(view_index)
        del self._views[view_index]
        self._changed(evidence=True)

    def set_object_centers(self, centers: Mapping[int, ArrayLike]) -> None:
        """Replace every object centre: ``{object index: world (x, y) or (x, y, z)}`` (z ignored).

        Raises:
            FormatError: an index is negative or a centre is not finite.
        """
        checked = {}
        for o, center in centers.items():
            xyz = np.asarray(center, np.float64)
            if xyz.shape not in ((2,), (3,)) or not np.isfinite(xyz).all():
                raise FormatError(f"the centre of O{o} must be a finite (x, y) or (x, y, z), got {center!r}")
            checked[_check_index(o, "an object index")] = (float(xyz[0]), float(xyz[1]))
        self._object_centers = checked
        self._changed(evidence=False)

    def merge_objects(self, into_index: int, from_index: int) -> None:
        """Fold object ``from_index`` into ``into_index`` (after an object-layer merge).

        The evidence of both adds up; a view that saw both counts twice for the merged object.
        The centre of ``from_index`` is dropped (set the merged centre with
        :meth:`set_object_centers`). Raises :class:`NodeNotFound` for an unknown object.
        """
        self._get_object(from_index)
        if into_index == from_index:
            raise FormatError(f"cannot merge O{from_index} into itself")
        for view in self._views.values():
            moved = view.object_log_likelihoods.pop(from_index, None)
            if moved is not None:
                kept = view.object_log_likelihoods.get(into_index)
                view.object_log_likelihoods[into_index] = moved if kept is None else self._normalised_sum(kept, moved)
            if from_index in view.object_indices:
                view.object_indices = tuple(sorted((set(view.object_indices) - {from_index}) | {into_index}))
        self._object_centers.pop(from_index, None)
        self._changed(evidence=True)

    def remove_object(self, object_index: int) -> None:
        """Forget an object: its evidence in every view and its centre; raises :class:`NodeNotFound`."""
        self._get_object(object_index)
        for view in self._views.values():
            view.object_log_likelihoods.pop(object_index, None)
            view.object_indices = tuple(o for o in view.object_indices if o != object_index)
        self._object_centers.pop(object_index, None)
        self._changed(evidence=True)

    def update_segmentation(self, free_mask: ArrayLike, origin_xy: ArrayLike, cell_size_m: float) -> SegmentationUpdate:
        """Segment the free-space map with :func:`segment_rooms` and adopt the result
        (:meth:`set_segmentation`)."""
        return self.set_segmentation(segment_rooms(free_mask, cell_size_m, origin_xy, self._config.segmentation))

    def set_segmentation(self, segmentation: RoomSegmentation) -> SegmentationUpdate:
        """Adopt a room segmentation (geometric, or propagated from a segmenter's masks), keeping
        the indices of rooms it overlaps with IoU ``> match_iou`` (module docstring)."""
        if not isinstance(segmentation, RoomSegmentation):
            raise FormatError(f"expected a RoomSegmentation, got {type(segmentation).__name__}")
        previous = self._segmentation
        matched = {} if previous is None else self._match_regions(previous, segmentation)
        room_of_label = {}
        for region in segmentation.regions:
            index = matched.get(region.label)
            if index is None:
                index = self._next_room_index
                self._next_room_index += 1
            room_of_label[region.label] = index
        old, new = set(self._room_of_label.values()), set(room_of_label.values())
        self._segmentation = segmentation
        self._room_of_label = room_of_label
        self._changed(evidence=False)
        return SegmentationUpdate(tuple(sorted(old & new)), tuple(sorted(new - old)), tuple(sorted(old - new)))

    # ----------------------------------------------------------------------------- queries

    def has_room(self, room_index: int) -> bool:
        """Whether ``R<room_index>`` is a room of the current segmentation."""
        return room_index in self._derive().rooms

    def get_room(self, room_index: int) -> Room:
        """The room ``R<room_index>``; raises :class:`NodeNotFound`."""
        room = self._derive().rooms.get(room_index)
        if room is None:
            raise NodeNotFound(f"{room_id(room_index) if room_index >= 0 else room_index} is not a room of the layer")
        return room

    def object_room_posterior(self, object_index: int) -> dict[str, float]:
        """``P(r_o = k | views)`` per room type (the prior when the object has no evidence yet);
        raises :class:`NodeNotFound` for an object the layer does not know."""
        self._get_object(object_index)
        return dict(zip(self._config.room_types, self._posterior(object_index).tolist()))

    def object_room_type(self, object_index: int) -> str | None:
        """The object's posterior argmax type if it has evidence and the posterior reaches
        ``min_object_posterior``, else None; raises :class:`NodeNotFound`."""
        self._get_object(object_index)
        k = self._object_type_index(object_index)
        return None if k is None else self._config.room_types[k]

    def room_of_object(self, object_index: int) -> int | None:
        """The room an object is assigned to, or None; raises :class:`NodeNotFound`."""
        self._get_object(object_index)
        return self._derive().room_of_object.get(object_index)

    def objects_of_room(self, room_index: int) -> tuple[int, ...]:
        """Objects assigned to the room (sorted); raises :class:`NodeNotFound`."""
        return self.get_room(room_index).object_indices

    def rooms_of_view(self, view_index: int) -> tuple[int, ...]:
        """Rooms a view belongs to: its camera's room first, then those of direct prediction or
        object cues, ascending; raises :class:`NodeNotFound` for a view without evidence."""
        self._get_view(view_index)
        return self._derive().rooms_of_view[view_index]

    def views_of_room(self, room_index: int) -> tuple[int, ...]:
        """Views assigned to the room (sorted); raises :class:`NodeNotFound`."""
        return self.get_room(room_index).view_indices

    def room_at(self, xy: ArrayLike) -> int | None:
        """The room at world ``(x, y)`` (or the nearest within ``locate_radius_m``), or None."""
        if self._segmentation is None:
            xy_pair(xy, "xy")
            return None
        label = int(self._segmentation.locate(xy_pair(xy, "xy"), self._config.locate_radius_m))
        return self._room_of_label.get(label)

    # ----------------------------------------------------------------------------- persistence

    def to_state(self) -> RoomLayerState:
        """The whole layer as arrays plus a JSON-ready document; :meth:`from_state` inverts it exactly."""
        seg = self._segmentation
        labels = np.zeros((0, 0), np.int32) if seg is None else np.array(seg.labels, np.int32)
        document: dict[str, Any] = {
            "version": STATE_VERSION,
            "config": config_to_dict(self._config),
            "next_room_index": self._next_room_index,
            "segmentation": None
            if seg is None
            else {
                **SegmentationDocument.of(seg).model_dump(mode="json"),
                "room_of_label": [[label, index] for label, index in sorted(self._room_of_label.items())],
            },
            "views": [
                {
                    "view_index": v,
                    "camera_xy": list(view.camera_xy),
                    "type_probs": view.type_probs.tolist(),
                    "object_indices": list(view.object_indices),
                    "object_log_likelihoods": [
                        [o, ll.tolist()] for o, ll in sorted(view.object_log_likelihoods.items())
                    ],
                }
                for v, view in sorted(self._views.items())
            ],
            "object_centers": [[o, x, y] for o, (x, y) in sorted(self._object_centers.items())],
        }
        return RoomLayerState(arrays={"segmentation_labels": labels}, document=document)

    @classmethod
    def from_state(cls, state: RoomLayerState) -> RoomLayer:
        """Rebuild a layer from :meth:`to_state` output; raises :class:`FormatError` if it is malformed."""
        document = parse_state(_StateDocument, state, "a room-layer state", STATE_VERSION)
        if "segmentation_labels" not in state.arrays:
            raise FormatError("room-layer state lacks the array segmentation_labels")
        layer = cls(config_from_dict(RoomLayerConfig, document.config))
        n_types = len(layer._config.room_types)
        for view in document.views:
            vectors = [view.type_probs] + [ll for _, ll in view.object_log_likelihoods]
            if any(len(vector) != n_types for vector in vectors):
                raise FormatError(f"V{view.view_index}: state vectors must have {n_types} entries")
            if view.view_index in layer._views:
                raise FormatError(f"V{view.view_index} appears twice in the state")
            layer._views[view.view_index] = _View(
                camera_xy=(view.camera_xy[0], view.camera_xy[1]),
                type_probs=np.asarray(view.type_probs, np.float64),
                object_log_likelihoods={o: np.asarray(ll, np.float64) for o, ll in view.object_log_likelihoods},
                object_indices=tuple(view.object_indices),
            )
        layer._object_centers = {o: (x, y) for o, x, y in document.object_centers}
        if document.segmentation is not None:
            seg = document.segmentation.with_labels(state.arrays["segmentation_labels"])
            room_of_label = dict(document.segmentation.room_of_label)
            if set(room_of_label) != {region.label for region in seg.regions}:
                raise FormatError("the state's room_of_label does not match the segmentation's labels")
            if len(set(room_of_label.values())) != len(room_of_label) or any(
                not 0 <= i < document.next_room_index for i in room_of_label.values()
            ):
                raise FormatError("the state's room indices must be distinct and below next_room_index")
            layer._segmentation = seg
            layer._room_of_label = room_of_label
        layer._next_room_index = document.next_room_index
        return layer

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, RoomLayer):
            return NotImplemented
        mine, theirs = self.to_state(), other.to_state()
        return mine.document == theirs.document and np.array_equal(
            mine.arrays["segmentation_labels"], theirs.arrays["segmentation_labels"]
        )

    __hash__ = None  # type: ignore[assignment]  # unhashable; typeshed types object.__hash__ as a method

    def __repr__(self) -> str:
        n_rooms = len(self._room_of_label)
        return f"RoomLayer({n_rooms} rooms, {len(self._views)} views, {len(self.object_indices)} objects)"

    # ----------------------------------------------------------------------------- internals

    def _changed(self, evidence: bool) -> None:
        if evidence:
            self._log_evidence = None
        self._derived = None

    def _get_view(self, view_index: int) -> _View:
        view = self._views.get(view_index)
        if view is None:
            raise NodeNotFound(f"V{view_index} has no room evidence")
        return view

    def _get_object(self, object_index: int) -> None:
        if object_index not in self._evidence() and object_index not in self._object_centers:
            raise NodeNotFound(f"O{object_index} is not known to the room layer")

    def _type_vector(self, values: Mapping[str, float], what: str) -> NDArray[np.float64]:
        vector = np.zeros(len(self._config.room_types))
        for room_type, value in values.items():
            k = self._type_index.get(room_type)
            if k is None:
                raise FormatError(f"{what}: unknown room type {room_type!r}; known: {list(self._config.room_types)}")
            vector[k] = value
        return vector

    def _normalised_log(self, likelihood: NDArray[np.float64]) -> NDArray[np.float64]:
        """``log(l / max l)`` floored at ``log likelihood_floor`` (exact for tiny likelihoods)."""
        with np.errstate(divide="ignore"):
            log_l = np.log(likelihood)
        floored: NDArray[np.float64] = np.maximum(log_l - log_l.max(), self._log_floor)
        return floored

    def _normalised_sum(self, first: NDArray[np.float64], second: NDArray[np.float64]) -> NDArray[np.float64]:
        total = first + second
        floored: NDArray[np.float64] = np.maximum(total - total.max(), self._log_floor)
        return floored

    def _evidence(self) -> dict[int, NDArray[np.float64]]:
        """Summed log-likelihoods per object with evidence (views in index order: deterministic)."""
        if self._log_evidence is None:
            sums: dict[int, NDArray[np.float64]] = {}
            for _, view in sorted(self._views.items()):
                for o, ll in view.object_log_likelihoods.items():
                    sums[o] = sums[o] + ll if o in sums else ll.copy()
            self._log_evidence = sums
            self._posteriors = {}
        return self._log_evidence

    def _posterior(self, object_index: int) -> NDArray[np.float64]:
        """The object's posterior (read-only: one array per object until the evidence changes)."""
        evidence = self._evidence()
        posterior = self._posteriors.get(object_index)
        if posterior is None:
            log_evidence = evidence.get(object_index)
            log_post = self._log_prior if log_evidence is None else self._log_prior + log_evidence
            posterior = softmax(log_post)
            posterior.setflags(write=False)
            self._posteriors[object_index] = posterior
        return posterior

    def _object_type_index(self, object_index: int) -> int | None:
        if object_index not in self._evidence():
            return None
        posterior = self._posterior(object_index)
        k = int(np.argmax(posterior))
        return k if posterior[k] >= self._config.min_object_posterior else None

    def _match_regions(self, previous: RoomSegmentation, new: RoomSegmentation) -> dict[int, int]:
        """``{new label: previous room index}`` for region pairs with IoU above ``match_iou``."""
        if not previous.regions or not new.regions:
            return {}
        rows, cols = np.nonzero(new.labels)
        new_labels = new.labels[rows, cols].astype(np.int64)
        old_labels = previous.label_at(new.cell_centers_xy(rows, cols)).astype(np.int64)
        n_new, n_old = int(new.labels.max()) + 1, int(previous.labels.max()) + 1
        overlap_cells = np.bincount(new_labels * n_old + old_labels, minlength=n_new * n_old).reshape(n_new, n_old)
        overlap = overlap_cells * new.cell_size_m**2
        new_area = np.zeros(n_new)
        old_area = np.zeros(n_old)
        for region in new.regions:
            new_area[region.label] = region.area_m2
        for region in previous.regions:
            old_area[region.label] = region.area_m2
        union = new_area[:, None] + old_area[None, :] - overlap
        iou = np.divide(overlap, union, out=np.zeros_like(overlap), where=union > 0)
        iou[0, :] = iou[:, 0] = 0.0
        candidates = np.argwhere(iou > self._config.match_iou)
        order = sorted(candidates.tolist(), key=lambda pair: (-iou[pair[0], pair[1]], pair[0], pair[1]))
        matched: dict[int, int] = {}
        taken: set[int] = set()
        for new_label, old_label in order:
            if new_label in matched or old_label in taken:
                continue
            matched[new_label] = self._room_of_label[old_label]
            taken.add(old_label)
        return matched

    def _derive(self) -> _Derived:
        if self._derived is None:
            self._derived = self._compute_derived()
        return self._derived

    def _compute_derived(self) -> _Derived:
        config, seg = self._config, self._segmentation
        view_ids = sorted(self._views)
        if seg is None or not seg.regions:
            rooms_of_view: dict[int, tuple[int, ...]] = {v: () for v in view_ids}
            room_of_object: dict[int, int | None] = {o: None for o in self.object_indices}
            return _Derived(MappingProxyType({}), MappingProxyType(room_of_object), MappingProxyType(rooms_of_view))
        evidence = self._evidence()
        n_types = len(config.room_types)
        label_row = {region.label: row for row, region in enumerate(seg.regions)}
        camera_labels = seg.locate(
            np.array([self._views[v].camera_xy for v in view_ids]).reshape(-1, 2), config.locate_radius_m
        )
        center_ids = sorted(self._object_centers)
        center_labels = seg.locate(
            np.array([self._object_centers[o] for o in center_ids]).reshape(-1, 2), config.locate_radius_m
        )
        room_at_camera = {v: self._room_of_label.get(int(label)) for v, label in zip(view_ids, camera_labels)}
        room_at_center = {o: self._room_of_label.get(int(label)) for o, label in zip(center_ids, center_labels)}
        scores = np.zeros((len(seg.regions), n_types))
        for v, label in zip(view_ids, camera_labels):
            if label:
                scores[label_row[int(label)]] += config.view_type_weight * self._views[v].type_probs
        for o, label in zip(center_ids, center_labels):
            if label and o in evidence:
                scores[label_row[int(label)]] += config.object_type_weight * self._posterior(o)
        type_of_room: dict[int, int | None] = {}
        for region, row in zip(seg.regions, scores):
            has_evidence = bool(row.max() > 0.0)
            type_of_room[self._room_of_label[region.label]] = int(np.argmax(row)) if has_evidence else None
        room_of_object = {}
        for o in self.object_indices:
            room = room_at_center.get(o)
            k = self._object_type_index(o)
            room_of_object[o] = room if room is not None and k is not None and type_of_room[room] == k else None
        rooms_of_view = {}
        for v in view_ids:
            view = self._views[v]
            seen = {room_at_camera[v]} | {room_at_center.get(o) for o in view.object_indices}
            direct = {
                r
                for r in seen
                if r is not None
                and type_of_room[r] is not None
                and view.type_probs[type_of_room[r]] >= config.min_view_prob
            }
            cues = {room_of_object[o] for o in view.object_indices if room_of_object.get(o) is not None}
            home = room_at_camera[v]
            others = sorted(r for r in direct | cues if r is not None and r != home)
            rooms_of_view[v] = tuple(others if home is None else [home, *others])
        rooms = self._room_records(seg, scores, type_of_room, room_of_object, rooms_of_view)
        return _Derived(MappingProxyType(rooms), MappingProxyType(room_of_object), MappingProxyType(rooms_of_view))

    def _room_records(
        self,
        seg: RoomSegmentation,
        scores: NDArray[np.float64],
        type_of_room: Mapping[int, int | None],
        room_of_object: Mapping[int, int | None],
        rooms_of_view: Mapping[int, tuple[int, ...]],
    ) -> dict[int, Room]:
        types = self._config.room_types
        by_index = sorted((self._room_of_label[region.label], region, row) for region, row in zip(seg.regions, scores))
        names = room_names(
            [None if (k := type_of_room[i]) is None else types[k] for i, _, _ in by_index],
            [region.centroid_xy for _, region, _ in by_index],
        )
        rooms = {}
        for (index, region, row), name in zip(by_index, names):
            k = type_of_room[index]
            rooms[index] = Room(
                index=index,
                name=name,
                room_type=None if k is None else types[k],
                label=region.label,
                area_m2=region.area_m2,
                centroid_xy=region.centroid_xy,
                bbox_min_xy=region.bbox_min_xy,
                bbox_max_xy=region.bbox_max_xy,
                type_scores=tuple(row.tolist()),
                view_indices=tuple(v for v, rs in sorted(rooms_of_view.items()) if index in rs),
                object_indices=tuple(o for o, r in sorted(room_of_object.items()) if r == index),
            )
        return rooms


class _SegmentationDocument(SegmentationDocument):
    room_of_label: list[tuple[pydantic.PositiveInt, pydantic.NonNegativeInt]]


class _ViewDocument(pydantic.BaseModel):
    model_config = pydantic.ConfigDict(extra="forbid")
    view_index: pydantic.NonNegativeInt
    camera_xy: tuple[float, float]
    type_probs: list[float]
    object_indices: list[pydantic.NonNegativeInt]
    object_log_likelihoods: list[tuple[pydantic.NonNegativeInt, list[float]]]


class _StateDocument(StateDocument):
    next_room_index: pydantic.NonNegativeInt
    segmentation: _SegmentationDocument | None
    views: list[_ViewDocument]
    object_centers: list[tuple[pydantic.NonNegativeInt, float, float]]
