"""The object layer: ConceptGraphs-style fusion of per-frame detections into 3-D objects.

Each frame's detections (mask, box, label, confidence, optional embedding) become world-frame
point clouds, are associated with the objects fused so far and merged into them or become new
objects (DESIGN §4 "Object layer"; the parameters are 3D-Mem's, ``../shared/reference/3dmem.md``
§1.3). Every object keeps its class votes, fused embedding, points and box, the frames that saw
it and its best crop; the layer keeps, per (frame, object), the detection that saw it and the
sparse visibility matrix ``M`` (frames × objects, ``M[i, j]`` iff object ``j`` was detected in
frame row ``i``).

Per detection (:meth:`ObjectLayer.update`):

1. back-project the masked valid depth (``min_depth_m < depth <= max_depth_m``) and drop the
   detection if fewer than ``min_points`` pixels remain; keep every ``ceil(n / max)``-th pixel so
   at most ``max_points_per_detection`` remain; transform to the world frame;
2. voxel-downsample (mean of the points in each ``voxel_size_m`` voxel) and keep the largest
   DBSCAN cluster (:func:`dbscan_labels`). For speed the DBSCAN runs on the voxel centres
   quantised to a ``dbscan_cell_m`` grid, each cell weighted by its number of voxel centres
   (exact DBSCAN of the quantised cloud, with sklearn's ``sample_weight`` semantics); with
   ``dbscan_cell_m = 0`` it runs on the voxel centres themselves, which is exactly 3D-Mem's
   ``init_process_pcd``. A cloud in which DBSCAN finds no cluster is kept whole (as
   ConceptGraphs does);
3. drop the detection if the x–y distance from the camera to its box centre exceeds
   ``max_detection_distance_m``;
4. association against the objects that existed before the frame: candidates are the objects
   whose axis-aligned boxes, both grown by ``box_expand_m``, intersect the detection's;
   ``spatial`` = fraction of the detection's points closer than ``overlap_radius_m`` to a point
   of the object (KD-tree per object, rebuilt when the object changes); ``visual`` = cosine of
   the embeddings, 0 when either is missing; the detection merges into the argmax of
   ``spatial + visual`` if that exceeds ``sim_threshold``, else it becomes a new object. All
   similarities of a frame are computed before any merge, and several detections of one frame
   may merge into the same object (ConceptGraphs' behaviour).

Without embeddings (``Detection.embedding is None``) the aggregate similarity is at most 1, so at
the default ``sim_threshold`` of 1.2 such a detection never matches and always creates an
object, and objects without embeddings are never merged by the cleanup (``merge_visual``):
geometry-only fusion needs ``sim_threshold < 1``.

Merging (detection into object, or object into object) concatenates and voxel-downsamples the
points (no DBSCAN), recomputes the box, averages the embeddings weighted by the number of
embedded detections and renormalises, keeps the maximum confidence, adds the class and instance
votes and the frames, and keeps the better crop. The majority label has the most votes; ties go
to the higher summed confidence, then to the alphabetically first label. The best crop is the
detection with the largest ``mask area × confidence`` among those whose box does not touch the
image border, or among all if every one touches it.

Every ``cleanup_every_frames`` frames (0: never) :meth:`ObjectLayer.cleanup` runs with the
current camera position: DBSCAN-denoise every object; remove objects farther than
``filter_far_distance_m`` (x–y, box centre) with fewer than ``filter_far_min_detections``
detections; then merge duplicates: pairs with point overlap (fraction of one object's points
closer than ``merge_radius_m`` to the other's) above ``merge_overlap`` and embedding cosine
above ``merge_visual``, taken in decreasing overlap, the lower-confidence object into the higher
(equal confidence: the newer into the older). Overlaps are computed once before merging, cosines
when each pair is taken (ConceptGraphs' ``merge_overlap_objects``). After the overlapping pairs
come the *stacked fragments* (``merge_stack_gap_m``: one label, one footprint, a small vertical
gap), in decreasing footprint share, under the same cosine test. Both the wider merge radius and
the stacked rule are departures from 3D-Mem, measured by ``obsgraph bench graph`` (README).

Object indices are stable: a removed or merged-away object leaves a hole and its index is never
reused, so node ids (``O7``) stay valid.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Annotated, Any, TypeAlias

import numpy as np
import pydantic
from numpy.typing import ArrayLike, NDArray
from scipy import sparse
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from obsgraph.core.checks import check_fraction, check_int, check_real
from obsgraph.core.config import config_from_dict, config_to_dict
from obsgraph.core.documents import RecordDocument, record_document
from obsgraph.core.errors import ConfigError, FormatError, NodeNotFound
from obsgraph.core.geometry import backproject
from obsgraph.core.ids import NodeId, object_id
from obsgraph.core.observation import Detection, Observation
from obsgraph.graph.nodes import (
    ClassVote,
    ClassVoteDocument,
    CropHeader,
    InstanceVote,
    InstanceVoteDocument,
    LayerState,
    ObjectCrop,
    StateDocument,
    parse_state,
)

# ClassVote, InstanceVote and ObjectCrop are records of obsgraph.graph.nodes, re-exported.
__all__ = [
    "ObjectLayerConfig",
    "ClassVote",
    "InstanceVote",
    "ObjectCrop",
    "ObjectSighting",
    "FusedObject",
    "ObjectMerge",
    "CleanupResult",
    "ObjectUpdate",
    "ObjectLayerState",
    "ObjectLayer",
    "voxel_downsample",
    "dbscan_labels",
]

#: Version of the plain-data layout written by :meth:`ObjectLayer.to_state`.
STATE_VERSION = 1

#: Tolerance on the norm of an input embedding.
_UNIT_NORM_TOLERANCE = 1e-3


#: Voxels below a millimetre resolve nothing a depth camera measures, and their grid indices
#: overflow; above half a metre an object is a handful of voxels.
MIN_VOXEL_SIZE_M = 0.001
MAX_VOXEL_SIZE_M = 0.5


@dataclass(frozen=True, slots=True)
class ObjectLayerConfig:
    """Parameters of the object layer.

    The defaults are 3D-Mem's (3dmem.md §1.3), except ``dbscan_cell_m`` (ours; 0 gives 3D-Mem's
    behaviour), the cleanup's ``merge_radius_m`` and stacked-fragment rule (ours; ``merge_radius_m =
    overlap_radius_m`` and ``merge_stack_gap_m = 0`` give 3D-Mem's) and the depth range (3D-Mem
    takes Habitat's depth, which its sensor clips at 10 m).

    Attributes:
        voxel_size_m: voxel edge of the stored point clouds (3D-Mem: 0.01 m, for 1280² frames
            at 120° hfov, where a pixel covers ~0.5 cm at 2 m). At 320×240 and 90° hfov a pixel
            covers 1.25 cm at 2 m, so 0.01 m does not thin the clouds at all; 0.025 m keeps about
            3D-Mem's pixels per voxel and makes fusion ~3.5× faster (the embedded preset uses it).
        dbscan_eps_m: DBSCAN neighbourhood radius.
        dbscan_min_points: DBSCAN core-point threshold (number of voxel centres within eps,
            itself included).
        dbscan_cell_m: grid on which DBSCAN runs (voxel centres quantised to their cell's mean,
            cells weighted by their count); 0 runs it on the voxel centres themselves (3D-Mem
            exactly). The default, eps / 2, keeps ~12 cells in a surface neighbourhood instead of
            hundreds of voxels, which makes the denoising ~10× cheaper.
        max_points_per_detection: pixels kept per detection (every k-th, before voxelising).
        min_points: detections with fewer valid depth pixels are dropped.
        min_depth_m: depths at or below this are invalid.
        max_depth_m: depths above this are invalid.
        overlap_radius_m: a point overlaps an object if it is closer than this to one of its
            points (association).
        merge_radius_m: the same radius for the cleanup's duplicate merges. Departure from
            3D-Mem, which uses one radius for both: the two faces of a door or of a wardrobe's
            side, seen from either side or edge-on, lie a panel's thickness (4–8 cm) apart, so at
            one voxel they never overlap and every door seen from both rooms became two nodes.
            Association keeps the tight radius, where a wrong merge cannot be undone.
        sim_threshold: a detection matches the best object if ``spatial + visual`` exceeds it.
        box_expand_m: both boxes are grown by this before the intersection test that selects
            candidate pairs.
        max_detection_distance_m: detections whose box centre is farther (x–y) from the camera
            are dropped.
        cleanup_every_frames: run :meth:`ObjectLayer.cleanup` after every n-th fused frame;
            0 never runs it.
        filter_far_distance_m: cleanup removes objects farther (x–y) from the camera than this...
        filter_far_min_detections: ...that have fewer detections than this.
        merge_overlap: cleanup merges pairs whose point overlap exceeds this...
        merge_visual: ...and whose embedding cosine exceeds this.
        merge_stack_gap_m: cleanup also merges *stacked fragments*: two objects of one majority
            label, with embedding cosine above ``merge_visual``, where the x–y footprint of the
            smaller box lies at least ``merge_footprint`` inside the larger's and the vertical
            gap between the boxes is at most this. Departure from 3D-Mem, which has no such rule:
            a floor lamp's pole, a plant's stem or a table's legs are a few pixels wide, depth
            samples them sparsely, and the largest-cluster rule keeps the shade in one view
            and the base in another, so one lamp became two nodes half a metre apart. 0 turns
            the rule off.
        merge_footprint: see ``merge_stack_gap_m``.
        crop_padding_px: the best crop is the detection box grown by this many pixels (clipped
            to the image).
    """

    voxel_size_m: float = 0.01
    dbscan_eps_m: float = 0.1
    dbscan_min_points: int = 10
    dbscan_cell_m: float = 0.05
    max_points_per_detection: int = 5000
    min_points: int = 16
    min_depth_m: float = 0.0
    max_depth_m: float = 10.0
    overlap_radius_m: float = 0.025
    sim_threshold: float = 1.2
    box_expand_m: float = 0.02
    max_detection_distance_m: float = 3.5
    cleanup_every_frames: int = 12
    filter_far_distance_m: float = 3.5
    filter_far_min_detections: int = 2
    merge_overlap: float = 0.7
    merge_visual: float = 0.7
    merge_radius_m: float = 0.06
    merge_stack_gap_m: float = 0.6
    merge_footprint: float = 0.8
    crop_padding_px: int = 20

    def __post_init__(self) -> None:
        check_real("ObjectLayerConfig", "voxel_size_m", self.voxel_size_m, low=MIN_VOXEL_SIZE_M, high=MAX_VOXEL_SIZE_M)
        for name in ("dbscan_eps_m", "overlap_radius_m", "merge_radius_m", "max_depth_m"):
            check_real("ObjectLayerConfig", name, getattr(self, name), low=0, low_open=True, finite=False)
        for name in (
            "dbscan_cell_m",
            "min_depth_m",
            "box_expand_m",
            "max_detection_distance_m",
            "merge_stack_gap_m",
            "filter_far_distance_m",
        ):
            check_real("ObjectLayerConfig", name, getattr(self, name), low=0, finite=False)
        for name in ("cleanup_every_frames", "filter_far_min_detections", "crop_padding_px"):
            check_int("ObjectLayerConfig", name, getattr(self, name), at_least=0)
        for name in ("dbscan_min_points", "max_points_per_detection", "min_points"):
            check_int("ObjectLayerConfig", name, getattr(self, name), at_least=1)
        check_fraction("ObjectLayerConfig", "merge_footprint", self.merge_footprint, low_open=True)
        if self.max_depth_m <= self.min_depth_m:
            raise ConfigError(f"max_depth_m ({self.max_depth_m}) must exceed min_depth_m ({self.min_depth_m})")


@dataclass(frozen=True, slots=True, eq=False)
class ObjectSighting:
    """The detection through which a frame saw an object.

    When several detections of one frame end up in one object, the one with the largest
    ``mask_area_px × confidence`` is kept.

    Attributes:
        frame_index: the frame.
        object_index: the object it is fused into.
        detection_index: position of the detection in that frame's detection list.
        box_xyxy: detection box in pixels.
        mask_area_px: mask pixels.
        confidence: detector score.
        label: detector label.
        embedding: the detection's L2-normalised crop embedding (read-only), or None.
    """

    frame_index: int
    object_index: int
    detection_index: int
    box_xyxy: tuple[int, int, int, int]
    mask_area_px: int
    confidence: float
    label: str
    embedding: NDArray[np.float32] | None

    @property
    def score(self) -> float:
        """``mask_area_px × confidence``."""
        return self.mask_area_px * self.confidence


@dataclass(frozen=True, slots=True, eq=False)
class FusedObject:
    """A read-only snapshot of one fused object (arrays are shared and not writeable).

    Attributes:
        index: stable object index; the node id is ``O<index>``.
        label: majority label (ties: higher summed confidence, then alphabetical).
        class_votes: the votes, best first.
        instance_votes: ground-truth instance ids of the detections, most frequent first
            (empty unless the detector was an oracle).
        confidence: the highest detection confidence.
        embedding: ``(D,)`` float32 unit fused embedding, None if no detection had one.
        points: ``(N, 3)`` float32 world points (metres), voxel-downsampled.
        bbox_min: ``(3,)`` float64 world axis-aligned box corner.
        bbox_max: ``(3,)`` float64 world axis-aligned box corner.
        n_detections: detections fused into the object.
        frame_indices: frames that saw it, ascending.
        best_crop: its best image evidence.
    """

    index: int
    label: str
    class_votes: tuple[ClassVote, ...]
    instance_votes: tuple[InstanceVote, ...]
    confidence: float
    embedding: NDArray[np.float32] | None
    points: NDArray[np.float32]
    bbox_min: NDArray[np.float64]
    bbox_max: NDArray[np.float64]
    n_detections: int
    frame_indices: tuple[int, ...]
    best_crop: ObjectCrop

    @property
    def node_id(self) -> NodeId:
        """``O<index>``."""
        return object_id(self.index)

    @property
    def center(self) -> NDArray[np.float64]:
        """``(3,)`` centre of the world box (metres)."""
        return (self.bbox_min + self.bbox_max) / 2.0

    @property
    def instance_id(self) -> int | None:
        """The most frequent ground-truth instance id, None without oracle input."""
        return self.instance_votes[0].instance_id if self.instance_votes else None


@dataclass(frozen=True, slots=True)
class ObjectMerge:
    """Object ``from_index`` was merged into ``into_index`` (and no longer exists)."""

    from_index: int
    into_index: int


@dataclass(frozen=True, slots=True)
class CleanupResult:
    """What one :meth:`ObjectLayer.cleanup` changed.

    Attributes:
        denoised: objects whose clouds DBSCAN shrank.
        removed: objects deleted as far and rarely detected.
        merged: duplicate pairs merged, in the order they were merged.
    """

    denoised: tuple[int, ...]
    removed: tuple[int, ...]
    merged: tuple[ObjectMerge, ...]


@dataclass(frozen=True, slots=True)
class ObjectUpdate:
    """What one :meth:`ObjectLayer.update` did.

    ``detection_object_indices``, ``matched`` and ``created`` describe the association; the
    cleanup fields describe the cleanup that ran after it (when ``cleaned_up``), which may have
    merged or removed some of those objects.

    Attributes:
        frame_index: the observation's frame index.
        frame_row: its row in the visibility matrix.
        detection_object_indices: per input detection, the object it was fused into, or None
            if it was dropped (too few points or too far).
        matched: existing objects that received detections, ascending.
        created: new objects, ascending.
        cleaned_up: whether the periodic cleanup ran.
        denoised: objects the cleanup denoised.
        removed: objects the cleanup removed.
        merged: duplicate pairs the cleanup merged.
    """

    frame_index: int
    frame_row: int
    detection_object_indices: tuple[int | None, ...]
    matched: tuple[int, ...]
    created: tuple[int, ...]
    cleaned_up: bool = False
    denoised: tuple[int, ...] = ()
    removed: tuple[int, ...] = ()
    merged: tuple[ObjectMerge, ...] = ()


#: The whole layer as plain data (:meth:`ObjectLayer.to_state`): float32 points and embeddings,
#: uint8 crop pixels and int64 counts as arrays, the rest as a JSON-ready document.
ObjectLayerState: TypeAlias = LayerState


def voxel_downsample(points: ArrayLike, voxel_size_m: float) -> NDArray[np.float32]:
    """Replace the points of each voxel by their mean.

    Args:
        points: ``(N, 3)`` points (metres).
        voxel_size_m: voxel edge; voxel ``k`` spans ``[k·s, (k+1)·s)`` on each axis.

    Returns:
        ``(M, 3)`` float32 voxel means, ``M <=`` N, ordered by voxel (x-major).

    >>> voxel_downsample([[0.001, 0, 0], [0.009, 0, 0], [0.015, 0, 0]], 0.01).astype(float).round(3).tolist()
    [[0.005, 0.0, 0.0], [0.015, 0.0, 0.0]]
    """
    pts = _as_points(points)
    if len(pts) == 0:
        return np.zeros((0, 3), np.float32)
    inverse, counts, _ = _grid_groups(pts, voxel_size_m)
    return _group_means(pts, inverse, counts).astype(np.float32)


def dbscan_labels(
    points: ArrayLike, eps_m: float, min_weight: float, sample_weight: ArrayLike | None = None
) -> NDArray[np.int64]:
    """DBSCAN cluster labels, identical to ``sklearn.cluster.DBSCAN(eps, min_samples).fit_predict``.

    A point is core when the weights of the points within ``eps_m`` (itself included) sum to at
    least ``min_weight``; clusters are the connected components of core points; a non-core point
    within ``eps_m`` of core points takes the smallest of their labels; the rest is noise (-1).
    Clusters are numbered by their first core point. Built on ``cKDTree.query_pairs`` and
    ``csgraph.connected_components``: sklearn's implementation costs several milliseconds per
    call even on a hundred points, too slow for per-frame denoising.

    Args:
        points: ``(N, 3)`` points (metres).
        eps_m: neighbourhood radius (inclusive).
        min_weight: core threshold (sklearn's ``min_samples``).
        sample_weight: ``(N,)`` non-negative weights, 1 by default.

    Returns:
        ``(N,)`` int64 labels, -1 for noise.
    """
    pts = _as_points(points)
    weights = np.ones(len(pts)) if sample_weight is None else np.asarray(sample_weight, dtype=np.float64)
    if weights.shape != (len(pts),):
        raise FormatError(f"sample_weight must have shape ({len(pts)},), got {weights.shape}")
    return _dbscan(pts, eps_m, min_weight, weights)


def _dbscan(
    coords: NDArray[np.float64], eps: float, min_weight: float, weights: NDArray[np.float64]
) -> NDArray[np.int64]:
    """:func:`dbscan_labels` on ``(N, D)`` coordinates, without input checks."""
    n = len(coords)
    labels = np.full(n, -1, np.int64)
    if n == 0:
        return labels
    pairs = cKDTree(coords).query_pairs(eps, output_type="ndarray")
    first, second = pairs[:, 0], pairs[:, 1]
    neighbour_weight = (
        weights
        + np.bincount(first, weights=weights[second], minlength=n)
        + np.bincount(second, weights=weights[first], minlength=n)
    )
    core = neighbour_weight >= min_weight
    core_index = np.flatnonzero(core)
    if core_index.size == 0:
        return labels
    both_core = core[first] & core[second]
    tails, heads = first[both_core], second[both_core]
    indptr = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(tails, minlength=n), out=indptr[1:])
    graph = sparse.csr_matrix((np.ones(tails.size), heads[np.argsort(tails)], indptr), shape=(n, n))
    _, component = connected_components(graph, directed=False)
    # Number clusters in order of their first (lowest-index) core point, as sklearn does.
    _, first_seen, compact = np.unique(component[core_index], return_index=True, return_inverse=True)
    rank = np.empty(first_seen.size, np.int64)
    rank[np.argsort(first_seen)] = np.arange(first_seen.size)
    labels[core_index] = rank[compact.ravel()]
    no_label = np.iinfo(np.int64).max
    border = np.full(n, no_label, np.int64)
    for core_end, other_end in ((first, second), (second, first)):
        reach = core[core_end] & ~core[other_end]
        np.minimum.at(border, other_end[reach], labels[core_end[reach]])
    is_border = ~core & (border != no_label)
    labels[is_border] = border[is_border]
    return labels


class _Object:
    """Mutable fusion state of one object (private to the layer)."""

    __slots__ = (
        "index",
        "points",
        "bbox_min",
        "bbox_max",
        "votes",
        "instance_votes",
        "confidence",
        "embedding",
        "n_embedded",
        "n_detections",
        "frames",
        "best_crop",
        "_tree",
    )

    def __init__(
        self,
        index: int,
        points: NDArray[np.float32],
        votes: dict[str, tuple[int, float]],
        instance_votes: dict[int, int],
        confidence: float,
        embedding: NDArray[np.float32] | None,
        n_embedded: int,
        n_detections: int,
        frames: set[int],
        best_crop: ObjectCrop,
    ) -> None:
        self.index = index
        self.votes = votes
        self.instance_votes = instance_votes
        self.confidence = confidence
        self.embedding = embedding
        self.n_embedded = n_embedded
        self.n_detections = n_detections
        self.frames = frames
        self.best_crop = best_crop
        self.set_points(points)

    def set_points(self, points: NDArray[np.float32]) -> None:
        """Replace the cloud (a new read-only array), its box, and drop the cached KD-tree."""
        points.setflags(write=False)
        self.points = points
        self.bbox_min, self.bbox_max = _bounds(points)
        self.bbox_min.setflags(write=False)
        self.bbox_max.setflags(write=False)
        self._tree: cKDTree | None = None

    @property
    def tree(self) -> cKDTree:
        """KD-tree over the points, built on first use after each change."""
        if self._tree is None:
            self._tree = cKDTree(self.points, balanced_tree=False, compact_nodes=False)
        return self._tree

    @property
    def center_xy(self) -> NDArray[np.float64]:
        """x–y of the box centre."""
        return (self.bbox_min[:2] + self.bbox_max[:2]) / 2.0

    def overlap_of(self, points: NDArray[np.float32], radius_m: float) -> float:
        """Fraction of ``points`` closer than ``radius_m`` to a point of this object."""
        distance, _ = self.tree.query(points, k=1, distance_upper_bound=radius_m)
        return float(np.isfinite(distance).mean())

    def absorb(self, other: _Object, voxel_size_m: float) -> None:
        """Merge ``other`` into this object (ConceptGraphs' ``merge_obj2_into_obj1``)."""
        self.set_points(voxel_downsample(np.concatenate([self.points, other.points]), voxel_size_m))
        if other.embedding is not None:
            if self.embedding is None:
                self.embedding = other.embedding
            else:
                mean = self.n_embedded * self.embedding.astype(np.float64) + other.n_embedded * other.embedding
                self.embedding = _read_only((mean / np.linalg.norm(mean)).astype(np.float32))
            self.n_embedded += other.n_embedded
        self.confidence = max(self.confidence, other.confidence)
        for label, (count, confidence_sum) in other.votes.items():
            old_count, old_sum = self.votes.get(label, (0, 0.0))
            self.votes[label] = (old_count + count, old_sum + confidence_sum)
        for instance, count in other.instance_votes.items():
            self.instance_votes[instance] = self.instance_votes.get(instance, 0) + count
        self.n_detections += other.n_detections
        self.frames |= other.frames
        if other.best_crop.is_better_than(self.best_crop):
            self.best_crop = other.best_crop

    def ranked_votes(self) -> list[tuple[str, tuple[int, float]]]:
        """Class votes, the majority label first (most votes, then summed confidence, then name)."""
        return sorted(self.votes.items(), key=lambda kv: (-kv[1][0], -kv[1][1], kv[0]))

    def snapshot(self) -> FusedObject:
        """The read-only record of the current state."""
        ranked = self.ranked_votes()
        class_votes = tuple(ClassVote(label, count, confidence_sum) for label, (count, confidence_sum) in ranked)
        instance_votes = tuple(
            InstanceVote(instance, count)
            for instance, count in sorted(self.instance_votes.items(), key=lambda kv: (-kv[1], kv[0]))
        )
        return FusedObject(
            index=self.index,
            label=class_votes[0].label,
            class_votes=class_votes,
            instance_votes=instance_votes,
            confidence=self.confidence,
            embedding=self.embedding,
            points=self.points,
            bbox_min=self.bbox_min,
            bbox_max=self.bbox_max,
            n_detections=self.n_detections,
            frame_indices=tuple(sorted(self.frames)),
            best_crop=self.best_crop,
        )


class ObjectLayer:
    """Fuses per-frame detections into stable 3-D objects and keeps the visibility matrix.

    >>> layer = ObjectLayer(ObjectLayerConfig())
    >>> len(layer.objects), layer.visibility().shape
    (0, (0, 0))
    """

    def __init__(self, config: ObjectLayerConfig | None = None) -> None:
        self.config = ObjectLayerConfig() if config is None else config
        if not isinstance(self.config, ObjectLayerConfig):
            raise ConfigError(f"expected an ObjectLayerConfig, got {type(self.config).__name__}")
        self._objects: dict[int, _Object] = {}
        self._views: dict[int, FusedObject] = {}
        self._next_index = 0
        self._embedding_dim: int | None = None
        self._frame_indices: list[int] = []
        self._frame_rows: dict[int, int] = {}
        self._frame_objects: dict[int, set[int]] = {}
        self._sightings: dict[tuple[int, int], ObjectSighting] = {}
        self._visibility: sparse.csr_matrix | None = None

    # ----------------------------------------------------------------------------- queries

    @property
    def objects(self) -> Mapping[int, FusedObject]:
        """Live read-only mapping object index -> :class:`FusedObject`, ascending indices."""
        return MappingProxyType(self._views)

    @property
    def n_object_slots(self) -> int:
        """Indices handed out so far (columns of :meth:`visibility`), holes included."""
        return self._next_index

    @property
    def frame_indices(self) -> tuple[int, ...]:
        """The fused frames' indices, in visibility-row order."""
        return tuple(self._frame_indices)

    def has_object(self, index: int) -> bool:
        """Whether object ``index`` exists (was created and not removed or merged away)."""
        return index in self._views

    def find_object(self, index: int) -> FusedObject | None:
        """Object ``index``, or None."""
        return self._views.get(index)

    def get_object(self, index: int) -> FusedObject:
        """Object ``index``; raises :class:`NodeNotFound` if it does not exist."""
        found = self._views.get(index)
        if found is None:
            state = "was removed or merged" if 0 <= index < self._next_index else "was never created"
            raise NodeNotFound(f"object {_object_label(index)} {state}")
        return found

    def find_frame_row(self, frame_index: int) -> int | None:
        """The visibility row of frame ``frame_index``, or None if it was never fused."""
        return self._frame_rows.get(frame_index)

    def get_frame_row(self, frame_index: int) -> int:
        """The visibility row of frame ``frame_index``; raises :class:`NodeNotFound`."""
        row = self._frame_rows.get(frame_index)
        if row is None:
            raise NodeNotFound(f"frame {frame_index} was never fused into the object layer")
        return row

    def objects_in_frame(self, frame_index: int) -> tuple[int, ...]:
        """Indices of the existing objects detected in a fused frame, ascending."""
        self.get_frame_row(frame_index)
        return tuple(sorted(self._frame_objects[frame_index]))

    def find_sighting(self, frame_index: int, object_index: int) -> ObjectSighting | None:
        """The detection through which a frame saw an object, or None."""
        return self._sightings.get((frame_index, object_index))

    def view_embedding(self, frame_index: int, object_index: int) -> NDArray[np.float32] | None:
        """``(D,)`` crop embedding of ``object_index`` as seen in ``frame_index``, or None if the
        frame did not see it or its detection had no embedding."""
        sighting = self._sightings.get((frame_index, object_index))
        return None if sighting is None else sighting.embedding

    def visibility(self) -> sparse.csr_matrix:
        """``(n_frames, n_object_slots)`` bool CSR matrix; entry ``[i, j]`` iff object ``j``
        was detected in the frame of row ``i`` (:attr:`frame_indices`). A copy."""
        if self._visibility is None:
            keys = list(self._sightings)
            rows = np.array([self._frame_rows[f] for f, _ in keys], np.int64)
            cols = np.array([o for _, o in keys], np.int64)
            self._visibility = sparse.csr_matrix(
                (np.ones(len(keys), np.bool_), (rows, cols)), shape=(len(self._frame_indices), self._next_index)
            )
        return self._visibility.copy()

    def __repr__(self) -> str:
        return f"ObjectLayer({len(self._views)} objects, {len(self._frame_indices)} frames)"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ObjectLayer):
            return NotImplemented
        mine, theirs = self.to_state(), other.to_state()
        return (
            mine.document == theirs.document
            and mine.arrays.keys() == theirs.arrays.keys()
            and all(
                mine.arrays[k].dtype == theirs.arrays[k].dtype and np.array_equal(mine.arrays[k], theirs.arrays[k])
                for k in mine.arrays
            )
        )

    __hash__ = None  # type: ignore[assignment]  # unhashable; typeshed types object.__hash__ as a method

    # ----------------------------------------------------------------------------- fusion

    def update(self, observation: Observation, detections: Sequence[Detection]) -> ObjectUpdate:
        """Fuse one frame's detections; run the periodic cleanup when it is due.

        Args:
            observation: the posed RGB-D frame; its ``frame_index`` must be new to the layer.
            detections: its detections (``frame_index`` equal to the observation's, masks of
                the image size, embeddings None or L2-normalised of one common length).

        Returns:
            What was matched, created, dropped, and what the cleanup changed.
        """
        self._check_frame(observation, detections)
        config = self.config
        frame_index = observation.frame_index
        row = len(self._frame_indices)
        self._frame_indices.append(frame_index)
        self._frame_rows[frame_index] = row
        self._frame_objects[frame_index] = set()
        self._visibility = None

        fused = self._detection_objects(observation, detections)
        targets = self._associate(fused)

        result: list[int | None] = []
        matched: set[int] = set()
        created: list[int] = []
        for k, (candidate, target) in enumerate(zip(fused, targets)):
            if candidate is None:
                result.append(None)
                continue
            if target is None:
                candidate.index = self._next_index
                self._next_index += 1
                self._objects[candidate.index] = candidate
                created.append(candidate.index)
                index = candidate.index
            else:
                self._objects[target].absorb(candidate, config.voxel_size_m)
                matched.add(target)
                index = target
            self._add_sighting(_sighting_of(frame_index, index, k, detections[k]))
            result.append(index)
        for index in sorted(matched | set(created)):
            self._views[index] = self._objects[index].snapshot()

        cleanup: CleanupResult | None = None
        if config.cleanup_every_frames and len(self._frame_indices) % config.cleanup_every_frames == 0:
            cleanup = self.cleanup(observation.world_T_cam.translation)
        return ObjectUpdate(
            frame_index=frame_index,
            frame_row=row,
            detection_object_indices=tuple(result),
            matched=tuple(sorted(matched)),
            created=tuple(created),
            cleaned_up=cleanup is not None,
            denoised=cleanup.denoised if cleanup else (),
            removed=cleanup.removed if cleanup else (),
            merged=cleanup.merged if cleanup else (),
        )

    def cleanup(self, camera_position_world: ArrayLike) -> CleanupResult:
        """Denoise every object, remove far rarely-seen ones, merge duplicates (module docstring).

        Args:
            camera_position_world: ``(3,)`` current camera position (metres); only x–y is used.
        """
        config = self.config
        position = np.asarray(camera_position_world, dtype=np.float64)
        if position.shape != (3,) or not np.isfinite(position).all():
            raise FormatError(f"camera_position_world must be a finite (3,) position, got {position!r}")
        denoised = []
        live = list(self._objects.values())
        if live:
            groups = np.repeat(np.arange(len(live)), [len(obj.points) for obj in live])
            keep = _denoise_groups(np.concatenate([obj.points for obj in live]), groups, config)
            bounds = np.cumsum([0] + [len(obj.points) for obj in live])
            for g, obj in enumerate(live):
                keep_object = keep[bounds[g] : bounds[g + 1]]
                if not keep_object.all():
                    obj.set_points(obj.points[keep_object])
                    denoised.append(obj.index)
        removed = [
            index
            for index, obj in self._objects.items()
            if obj.n_detections < config.filter_far_min_detections
            and float(np.linalg.norm(obj.center_xy - position[:2])) > config.filter_far_distance_m
        ]
        for index in removed:
            self._remove(index)
        merged = self._merge_duplicates()
        for index in denoised:
            if index in self._objects:
                self._views[index] = self._objects[index].snapshot()
        return CleanupResult(
            denoised=tuple(i for i in denoised if i in self._objects), removed=tuple(removed), merged=tuple(merged)
        )

    # ----------------------------------------------------------------------------- persistence

    def to_state(self) -> ObjectLayerState:
        """The whole layer as arrays plus a JSON-ready document; :meth:`from_state` inverts it exactly."""
        dim = self._embedding_dim or 0
        objects = [self._objects[i] for i in sorted(self._objects)]
        sightings = [self._sightings[key] for key in sorted(self._sightings)]
        crops = [obj.best_crop for obj in objects]
        points = [obj.points for obj in objects]
        arrays: dict[str, NDArray[Any]] = {
            "object_points": np.concatenate(points) if points else np.zeros((0, 3), np.float32),
            "object_point_counts": np.array([len(p) for p in points], np.int64),
            "object_embeddings": _stack_embeddings([obj.embedding for obj in objects], dim),
            "sighting_embeddings": _stack_embeddings([s.embedding for s in sightings], dim),
            "crop_pixels": (np.concatenate([c.pixels.ravel() for c in crops]) if crops else np.zeros(0, np.uint8)),
        }
        document: dict[str, Any] = {
            "version": STATE_VERSION,
            "config": config_to_dict(self.config),
            "next_object_index": self._next_index,
            "embedding_dim": self._embedding_dim,
            "frame_indices": list(self._frame_indices),
            "objects": [
                {
                    "index": obj.index,
                    "class_votes": [[label, count, total] for label, (count, total) in sorted(obj.votes.items())],
                    "instance_votes": [[instance, count] for instance, count in sorted(obj.instance_votes.items())],
                    "confidence": obj.confidence,
                    "has_embedding": obj.embedding is not None,
                    "n_embedded": obj.n_embedded,
                    "n_detections": obj.n_detections,
                    "frame_indices": sorted(obj.frames),
                    "best_crop": record_document(
                        _CropState(**obj.best_crop.header(), shape=obj.best_crop.pixels.shape)
                    ),
                }
                for obj in objects
            ],
            "sightings": [
                {
                    "frame_index": s.frame_index,
                    "object_index": s.object_index,
                    "detection_index": s.detection_index,
                    "box_xyxy": list(s.box_xyxy),
                    "mask_area_px": s.mask_area_px,
                    "confidence": s.confidence,
                    "label": s.label,
                    "has_embedding": s.embedding is not None,
                }
                for s in sightings
            ],
        }
        return ObjectLayerState(arrays=arrays, document=document)

    @classmethod
    def from_state(cls, state: ObjectLayerState) -> ObjectLayer:
        """Rebuild a layer from :meth:`to_state` output; raises :class:`FormatError` if it is malformed."""
        document = parse_state(_StateDocument, state, "an object-layer state", STATE_VERSION)
        arrays = {name: np.asarray(state.arrays[name]) for name in _ARRAY_NAMES if name in state.arrays}
        missing = sorted(set(_ARRAY_NAMES) - set(arrays))
        if missing:
            raise FormatError(f"object-layer state lacks the arrays {missing}")
        layer = cls(config_from_dict(ObjectLayerConfig, document.config))
        dim = document.embedding_dim or 0
        n_objects, n_sightings = len(document.objects), len(document.sightings)
        counts = arrays["object_point_counts"]
        expected = {
            "object_points": (int(counts.sum()) if counts.ndim == 1 else -1, 3),
            "object_point_counts": (n_objects,),
            "object_embeddings": (n_objects, dim),
            "sighting_embeddings": (n_sightings, dim),
            "crop_pixels": (sum(math.prod(o.best_crop.shape) for o in document.objects),),
        }
        for name, shape in expected.items():
            if arrays[name].shape != shape or arrays[name].dtype != _ARRAY_DTYPES[name]:
                raise FormatError(
                    f"state array {name} is {arrays[name].dtype} {arrays[name].shape}, "
                    f"expected {np.dtype(_ARRAY_DTYPES[name])} {shape}"
                )
        if np.any(counts < 1):
            raise FormatError("every object of a state needs at least one point")
        layer._next_index = document.next_object_index
        layer._embedding_dim = document.embedding_dim
        for frame_index in document.frame_indices:
            if frame_index in layer._frame_rows:
                raise FormatError(f"frame {frame_index} appears twice in the state")
            layer._frame_rows[frame_index] = len(layer._frame_indices)
            layer._frame_indices.append(frame_index)
            layer._frame_objects[frame_index] = set()
        point_ends = np.cumsum(counts)
        crop_offset = 0
        for k, entry in enumerate(document.objects):
            if not 0 <= entry.index < layer._next_index or entry.index in layer._objects:
                raise FormatError(f"bad or repeated object index {entry.index} in the state")
            crop_size = math.prod(entry.best_crop.shape)
            pixels = arrays["crop_pixels"][crop_offset : crop_offset + crop_size].reshape(entry.best_crop.shape)
            crop_offset += crop_size
            crop = ObjectCrop.of(entry.best_crop, _read_only(pixels.copy()))
            start = int(point_ends[k] - counts[k])
            layer._objects[entry.index] = _Object(
                index=entry.index,
                points=arrays["object_points"][start : int(point_ends[k])].copy(),
                votes={vote.label: (vote.count, vote.confidence_sum) for vote in entry.class_votes},
                instance_votes={vote.instance_id: vote.count for vote in entry.instance_votes},
                confidence=entry.confidence,
                embedding=_read_only(arrays["object_embeddings"][k].copy()) if entry.has_embedding else None,
                n_embedded=entry.n_embedded,
                n_detections=entry.n_detections,
                frames=set(entry.frame_indices),
                best_crop=crop,
            )
        for k, sighting in enumerate(document.sightings):
            if sighting.frame_index not in layer._frame_rows or sighting.object_index not in layer._objects:
                raise FormatError(
                    f"sighting of {_object_label(sighting.object_index)} in frame "
                    f"{sighting.frame_index} refers to an unknown frame or object"
                )
            embedding = _read_only(arrays["sighting_embeddings"][k].copy()) if sighting.has_embedding else None
            layer._add_sighting(
                ObjectSighting(
                    frame_index=sighting.frame_index,
                    object_index=sighting.object_index,
                    detection_index=sighting.detection_index,
                    box_xyxy=sighting.box_xyxy,
                    mask_area_px=sighting.mask_area_px,
                    confidence=sighting.confidence,
                    label=sighting.label,
                    embedding=embedding,
                )
            )
        layer._views = {index: obj.snapshot() for index, obj in sorted(layer._objects.items())}
        return layer

    # ----------------------------------------------------------------------------- internals

    def _check_frame(self, observation: Observation, detections: Sequence[Detection]) -> None:
        """Raise :class:`FormatError` for inputs the layer cannot fuse; fix the embedding length."""
        if not isinstance(observation, Observation):
            raise FormatError(f"expected an Observation, got {type(observation).__name__}")
        if observation.frame_index in self._frame_rows:
            raise FormatError(f"frame {observation.frame_index} was already fused")
        shape = (observation.intrinsics.height, observation.intrinsics.width)
        dim = self._embedding_dim
        for k, detection in enumerate(detections):
            if not isinstance(detection, Detection):
                raise FormatError(f"detection {k} is a {type(detection).__name__}, not a Detection")
            if detection.frame_index != observation.frame_index:
                raise FormatError(
                    f"detection {k} belongs to frame {detection.frame_index}, not {observation.frame_index}"
                )
            if detection.mask.shape != shape:
                raise FormatError(f"detection {k} has a {detection.mask.shape} mask for a {shape} image")
            embedding = detection.embedding
            if embedding is None:
                continue
            if embedding.ndim != 1 or not np.isfinite(embedding).all():
                raise FormatError(f"detection {k}: an embedding is a finite 1-D vector, got shape {embedding.shape}")
            norm = float(np.linalg.norm(embedding))
            if abs(norm - 1.0) > _UNIT_NORM_TOLERANCE:
                raise FormatError(f"detection {k}: the embedding must be L2-normalised, its norm is {norm:.4f}")
            if dim is not None and embedding.shape[0] != dim:
                raise FormatError(
                    f"detection {k}: embedding length {embedding.shape[0]} differs from the layer's {dim}"
                )
            dim = int(embedding.shape[0])
        self._embedding_dim = dim

    def _detection_objects(self, observation: Observation, detections: Sequence[Detection]) -> list[_Object | None]:
        """Each detection as a one-detection object, or None if it is dropped (module docstring, 1-3)."""
        config = self.config
        depth = observation.depth
        valid = (np.isfinite(depth) & (depth > config.min_depth_m) & (depth <= config.max_depth_m)).ravel()
        selected: list[NDArray[np.intp]] = []
        kept: list[int] = []
        for k, detection in enumerate(detections):
            pixels = np.flatnonzero(detection.mask.ravel() & valid)
            if pixels.size >= config.min_points:
                selected.append(pixels[:: math.ceil(pixels.size / config.max_points_per_detection)])
                kept.append(k)
        fused: list[_Object | None] = [None] * len(detections)
        if not kept:
            return fused
        points_cam = backproject(depth, observation.intrinsics).reshape(-1, 3)[np.concatenate(selected)]
        groups = np.repeat(np.arange(len(kept)), [len(p) for p in selected])
        points_world = observation.world_T_cam.transform(points_cam)
        voxels, voxel_groups = _voxelize_groups(points_world, groups, config.voxel_size_m)
        keep = _denoise_groups(voxels, voxel_groups, config)
        voxels, voxel_groups = voxels[keep], voxel_groups[keep]
        bounds = np.searchsorted(voxel_groups, np.arange(len(kept) + 1))
        camera_xy = observation.world_T_cam.translation[:2]
        for g, k in enumerate(kept):
            detection = detections[k]
            embedding = None if detection.embedding is None else _read_only(detection.embedding.astype(np.float32))
            candidate = _Object(
                index=-1,
                points=voxels[bounds[g] : bounds[g + 1]].copy(),
                votes={detection.label: (1, float(detection.confidence))},
                instance_votes={} if detection.instance_id is None else {detection.instance_id: 1},
                confidence=float(detection.confidence),
                embedding=embedding,
                n_embedded=int(embedding is not None),
                n_detections=1,
                frames={observation.frame_index},
                best_crop=_crop_of(detection, observation, config.crop_padding_px),
            )
            if np.linalg.norm(candidate.center_xy - camera_xy) <= config.max_detection_distance_m:
                fused[k] = candidate
        return fused

    def _associate(self, fused: list[_Object | None]) -> list[int | None]:
        """Per candidate detection, the existing object it matches, or None (module docstring)."""
        config = self.config
        existing = [self._objects[i] for i in sorted(self._objects)]
        if not existing:
            return [None] * len(fused)
        grow = config.box_expand_m
        lows = np.stack([obj.bbox_min for obj in existing]) - grow
        highs = np.stack([obj.bbox_max for obj in existing]) + grow
        embeddings = [obj.embedding for obj in existing]
        targets: list[int | None] = []
        for candidate in fused:
            if candidate is None:
                targets.append(None)
                continue
            hits = np.flatnonzero(
                np.all(candidate.bbox_min - grow <= highs, axis=1) & np.all(candidate.bbox_max + grow >= lows, axis=1)
            )
            best_index, best_similarity = None, config.sim_threshold
            for j in hits:
                cosine = _cosine(candidate.embedding, embeddings[j])
                # The overlap is at most 1, and rounding is monotone: when 1 + cosine cannot beat
                # the best so far, overlap + cosine cannot either, and the KD-tree query is skipped.
                if 1.0 + cosine <= best_similarity:
                    continue
                similarity = existing[j].overlap_of(candidate.points, config.overlap_radius_m) + cosine
                if similarity > best_similarity:
                    best_index, best_similarity = existing[j].index, similarity
            targets.append(best_index)
        return targets

    def _merge_duplicates(self) -> list[ObjectMerge]:
        config = self.config
        live = [self._objects[i] for i in sorted(self._objects)]
        if len(live) < 2:
            return []
        grow = np.array([config.box_expand_m, config.box_expand_m, max(config.box_expand_m, config.merge_stack_gap_m)])
        lows = np.stack([obj.bbox_min for obj in live]) - grow
        highs = np.stack([obj.bbox_max for obj in live]) + grow
        touching = np.all(lows[:, None, :] <= highs[None, :, :], axis=2) & np.all(
            highs[:, None, :] >= lows[None, :, :], axis=2
        )
        first, second = np.nonzero(np.triu(touching, k=1))
        entries = []
        for a, b in zip(first.tolist(), second.tolist()):
            overlapped = False
            # No point lies within merge_radius_m of the other's across a wider vertical gap.
            close = _vertical_gap(live[a], live[b]) < config.merge_radius_m
            for near, far in ((live[a], live[b]), (live[b], live[a])) if close else ():
                ratio = near.overlap_of(far.points, config.merge_radius_m)
                if ratio > config.merge_overlap:
                    entries.append((0, -ratio, near.index, far.index))
                    overlapped = True
            footprint = 0.0 if overlapped else _stacked_footprint(live[a], live[b], config)
            if footprint >= config.merge_footprint:
                entries.append((1, -footprint, live[a].index, live[b].index))
        merges = []
        for _, _, i, j in sorted(entries):
            if i not in self._objects or j not in self._objects:
                continue
            obj_i, obj_j = self._objects[i], self._objects[j]
            if _cosine(obj_i.embedding, obj_j.embedding) <= config.merge_visual:
                continue
            i_wins = (obj_i.confidence, -obj_i.index) > (obj_j.confidence, -obj_j.index)
            keep, drop = (obj_i, obj_j) if i_wins else (obj_j, obj_i)
            keep.absorb(drop, config.voxel_size_m)
            self._move_sightings(drop.index, keep.index)
            del self._objects[drop.index]
            del self._views[drop.index]
            self._views[keep.index] = keep.snapshot()
            merges.append(ObjectMerge(from_index=drop.index, into_index=keep.index))
        return merges

    def _add_sighting(self, sighting: ObjectSighting) -> None:
        key = (sighting.frame_index, sighting.object_index)
        current = self._sightings.get(key)
        if current is None or sighting.score > current.score:
            self._sightings[key] = sighting
        self._frame_objects[sighting.frame_index].add(sighting.object_index)
        self._visibility = None

    def _move_sightings(self, from_index: int, into_index: int) -> None:
        for frame_index in sorted(self._objects[from_index].frames):
            sighting = self._sightings.pop((frame_index, from_index), None)
            self._frame_objects[frame_index].discard(from_index)
            if sighting is not None:
                self._add_sighting(dataclasses.replace(sighting, object_index=into_index))
        self._visibility = None

    def _remove(self, index: int) -> None:
        for frame_index in self._objects[index].frames:
            self._sightings.pop((frame_index, index), None)
            self._frame_objects[frame_index].discard(index)
        del self._objects[index]
        del self._views[index]
        self._visibility = None


@dataclass(frozen=True, slots=True, eq=False)
class _CropState(CropHeader):
    """A best crop in the state document: its header and the shape of its pixels in ``crop_pixels``."""

    shape: tuple[pydantic.PositiveInt, pydantic.PositiveInt, pydantic.PositiveInt]


class _ObjectDocument(pydantic.BaseModel):
    model_config = pydantic.ConfigDict(extra="forbid")
    index: int
    class_votes: list[ClassVoteDocument] = pydantic.Field(min_length=1)
    instance_votes: list[InstanceVoteDocument]
    confidence: float
    has_embedding: bool
    n_embedded: pydantic.NonNegativeInt
    n_detections: pydantic.PositiveInt
    frame_indices: list[int]
    best_crop: Annotated[_CropState, RecordDocument()]


class _SightingDocument(pydantic.BaseModel):
    model_config = pydantic.ConfigDict(extra="forbid")
    frame_index: int
    object_index: int
    detection_index: pydantic.NonNegativeInt
    box_xyxy: tuple[int, int, int, int]
    mask_area_px: int
    confidence: float
    label: str
    has_embedding: bool


class _StateDocument(StateDocument):
    next_object_index: pydantic.NonNegativeInt
    embedding_dim: pydantic.PositiveInt | None
    frame_indices: list[int]
    objects: list[_ObjectDocument]
    sightings: list[_SightingDocument]


_ARRAY_DTYPES: dict[str, type[np.generic]] = {
    "object_points": np.float32,
    "object_point_counts": np.int64,
    "object_embeddings": np.float32,
    "sighting_embeddings": np.float32,
    "crop_pixels": np.uint8,
}
_ARRAY_NAMES = tuple(_ARRAY_DTYPES)


def _as_points(points: ArrayLike) -> NDArray[np.float64]:
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise FormatError(f"points must have shape (N, 3), got {pts.shape}")
    return pts


def _grid_groups(
    points: NDArray[np.float64], cell_m: float, groups: NDArray[np.int64] | None = None
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Bin points into grid cells, separately per group.

    Returns, per point, the index of its cell; per cell, its point count and its group. Cells are
    ordered by group, then x-major, so the cells of each group are contiguous. (Column-wise
    reductions: numpy's axis-0 reductions of ``(N, 3)`` arrays are an order of magnitude slower.)
    """
    columns = [np.floor(points[:, d] / cell_m).astype(np.int64) for d in range(3)]
    if groups is not None:
        columns.insert(0, groups)
    lows = [int(c.min()) for c in columns]
    dims = tuple(int(c.max()) - low + 1 for c, low in zip(columns, lows))
    linear = np.ravel_multi_index([c - low for c, low in zip(columns, lows)], dims)
    _, inverse, counts = np.unique(linear, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    cell_groups = np.zeros(len(counts), np.int64)
    if groups is not None:
        cell_groups[inverse] = groups
    return inverse, counts, cell_groups


def _bounds(points: NDArray[np.floating]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(3,)`` float64 minimum and maximum corners of ``(N, 3)`` points (column-wise)."""
    low = np.array([points[:, d].min() for d in range(3)], np.float64)
    high = np.array([points[:, d].max() for d in range(3)], np.float64)
    return low, high


def _group_means(
    points: NDArray[np.float64], inverse: NDArray[np.int64], counts: NDArray[np.int64]
) -> NDArray[np.float64]:
    """``(M, 3)`` mean of the points of each of the ``M`` cells."""
    sums = [np.bincount(inverse, weights=points[:, d], minlength=len(counts)) for d in range(3)]
    return np.stack(sums, axis=1) / counts[:, None]


def _voxelize_groups(
    points: NDArray[np.float64], groups: NDArray[np.int64], voxel_size_m: float
) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
    """Voxel means per group (float32) and the group of each voxel (ascending)."""
    inverse, counts, voxel_groups = _grid_groups(points, voxel_size_m, groups)
    return _group_means(points, inverse, counts).astype(np.float32), voxel_groups


def _denoise_groups(
    points: NDArray[np.float32], groups: NDArray[np.int64], config: ObjectLayerConfig
) -> NDArray[np.bool_]:
    """Which points belong to the largest DBSCAN cluster of their group (module docstring, step 2).

    All groups go through one DBSCAN: a fourth coordinate, ``3 · eps`` per group, keeps them apart.
    """
    pts = points.astype(np.float64)
    if config.dbscan_cell_m == 0:
        inverse, weights, cell_groups, cells = np.arange(len(pts)), np.ones(len(pts)), groups, pts
    else:
        inverse, counts, cell_groups = _grid_groups(pts, config.dbscan_cell_m, groups)
        cells, weights = _group_means(pts, inverse, counts), counts.astype(np.float64)
    coords = np.column_stack([cells, cell_groups * 3.0 * config.dbscan_eps_m])
    labels = _dbscan(coords, config.dbscan_eps_m, config.dbscan_min_points, weights)
    clustered = labels >= 0
    n_labels = int(labels.max()) + 1
    best = np.full(int(cell_groups.max()) + 1 if len(cell_groups) else 0, -1, np.int64)
    if n_labels:
        totals = np.bincount(labels[clustered], weights=weights[clustered], minlength=n_labels)
        label_groups = np.zeros(n_labels, np.int64)
        label_groups[labels[clustered]] = cell_groups[clustered]
        order = np.lexsort((np.arange(n_labels), -totals, label_groups))  # per group: heaviest, then lowest label
        heads, first = np.unique(label_groups[order], return_index=True)
        best[heads] = order[first]
    cell_best = best[cell_groups]
    kept: NDArray[np.bool_] = ((cell_best == -1) | (labels == cell_best))[inverse]
    return kept


def _vertical_gap(a: _Object, b: _Object) -> float:
    """The gap between the two boxes along z (negative when they overlap in z)."""
    return float(max(a.bbox_min[2] - b.bbox_max[2], b.bbox_min[2] - a.bbox_max[2]))


def _stacked_footprint(a: _Object, b: _Object, config: ObjectLayerConfig) -> float:
    """For two objects of one majority label whose boxes are at most ``merge_stack_gap_m``
    apart vertically, the fraction of the smaller x–y footprint inside the larger (boxes grown
    by ``box_expand_m``); 0 otherwise (``ObjectLayerConfig.merge_stack_gap_m``)."""
    if config.merge_stack_gap_m <= 0 or a.ranked_votes()[0][0] != b.ranked_votes()[0][0]:
        return 0.0
    if _vertical_gap(a, b) > config.merge_stack_gap_m:
        return 0.0
    grow = config.box_expand_m
    side = [np.maximum(o.bbox_max[:2] - o.bbox_min[:2] + 2 * grow, 1e-9) for o in (a, b)]
    small = min(range(2), key=lambda k: float(np.prod(side[k])))
    low = np.maximum(a.bbox_min[:2], b.bbox_min[:2]) - grow
    high = np.minimum(a.bbox_max[:2], b.bbox_max[:2]) + grow
    inter = float(np.prod(np.clip(high - low, 0.0, None)))
    return min(1.0, inter / float(np.prod(side[small])))


def _cosine(a: NDArray[np.float32] | None, b: NDArray[np.float32] | None) -> float:
    """Cosine of two unit embeddings; 0 when either is missing."""
    if a is None or b is None:
        return 0.0
    return float(np.dot(a.astype(np.float64), b.astype(np.float64)))


def _int_box(box: tuple[int, int, int, int]) -> tuple[int, int, int, int]:
    """``box`` with plain ints (a detector may give NumPy integers)."""
    x0, y0, x1, y1 = box
    return int(x0), int(y0), int(x1), int(y1)


def _crop_of(detection: Detection, observation: Observation, padding_px: int) -> ObjectCrop:
    x0, y0, x1, y1 = detection.box_xyxy
    height, width = observation.rgb.shape[:2]
    pad = padding_px
    crop_box = (max(0, x0 - pad), max(0, y0 - pad), min(width, x1 + pad), min(height, y1 + pad))
    pixels = observation.rgb[crop_box[1] : crop_box[3], crop_box[0] : crop_box[2]].copy()
    return ObjectCrop(
        frame_index=observation.frame_index,
        box_xyxy=_int_box(detection.box_xyxy),
        crop_box_xyxy=crop_box,
        mask_area_px=detection.area_px,
        confidence=float(detection.confidence),
        touches_border=detection.touches_border,
        pixels=_read_only(pixels),
    )


def _sighting_of(frame_index: int, object_index: int, detection_index: int, detection: Detection) -> ObjectSighting:
    embedding = None if detection.embedding is None else _read_only(detection.embedding.astype(np.float32))
    return ObjectSighting(
        frame_index=frame_index,
        object_index=object_index,
        detection_index=detection_index,
        box_xyxy=_int_box(detection.box_xyxy),
        mask_area_px=detection.area_px,
        confidence=float(detection.confidence),
        label=detection.label,
        embedding=embedding,
    )


def _stack_embeddings(embeddings: list[NDArray[np.float32] | None], dim: int) -> NDArray[np.float32]:
    out = np.zeros((len(embeddings), dim), np.float32)
    for k, embedding in enumerate(embeddings):
        if embedding is not None:
            out[k] = embedding
    return out


def _read_only(array: NDArray[Any]) -> NDArray[Any]:
    array.setflags(write=False)
    return array


def _object_label(index: int) -> str:
    return str(object_id(index)) if index >= 0 else f"O{index}"
