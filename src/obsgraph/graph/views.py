"""The view layer: child-aware co-visibility clustering and representative views (DESIGN §4).

The view layer keeps a compact subset of the observed frames that preserves diverse object
co-visibility. It is built in two steps from the visibility matrix ``M`` (``(n_views,
n_objects)`` bool, ``M[v, o]`` iff object ``o`` was detected in view ``v``):

1. :func:`cluster_covisibility` — agglomerative clustering of the objects with the child-aware
   view sets of the paper's Eq. 1. With ``U(C) = {v : ∃ o ∈ C, M[v, o]}``, a leaf ``{o}`` has
   ``V({o}) = U({o})`` and a merge of ``A`` and ``B`` has ``V = U(A) ∩ U(B)``; two current
   clusters have ``Sim(A, B) = |U(A) ∩ U(B)| / |V(A) ∪ V(B)|`` (not a Jaccard index: the
   denominator uses the child-aware sets). The pair with the highest ``Sim > 0`` is merged
   first; ties go to the pair whose smaller minimum object index is lowest, then to the lowest
   other minimum object index (every current cluster has its own minimum object, so this is a
   total order that does not depend on cluster ids). Clusters that share no view stay separate
   trees. Candidate pairs come from ``MᵀM`` and live in a priority queue (lazy invalidation).
2. :func:`assign_representative_views` — clusters are visited in inverse merge order (the
   latest merge first, so the roots of the largest trees come first), then the leaves in object
   order. Cluster ``C`` takes the candidate ``v ∈ V(C)`` least similar to the views selected so
   far, or is *pruned* when even the best candidate's similarity is ``>= τ``
   (:attr:`ViewLayerConfig.similarity_threshold`). Similarities are computed on ``C``'s objects
   only: the descriptor of view ``v`` for ``C`` is the mean of the L2-normalised crop embeddings
   of ``C``'s objects detected in ``v``, renormalised, and ``sim(v, s)`` is the cosine of the
   descriptors of ``v`` and of a selected view ``s``. It is taken as 0 when ``v`` and ``s`` have
   no object of ``C`` in common: they show different parts of ``C``, so ``s`` makes ``v`` no
   less informative (this also keeps large clusters cheap). A candidate's score is its highest
   similarity to a selected view; a candidate that is itself selected scores 1, so reusing a
   view never keeps a cluster. Ties go to the candidate that sees more of ``C``'s objects, then
   to one that was selected before (incremental updates: fewer views change, and each added view
   costs a room-classification query), then to the lowest view index. Without embeddings the
   descriptor is the indicator vector of ``C``'s objects seen in the view (``sim = |A ∩ B| /
   sqrt(|A| |B|)``); a detected pair whose embedding is missing adds nothing to a descriptor.
   Pruned clusters get no view; the view-layer tree links every cluster to its nearest unpruned
   ancestor. Because leaves come last, an object that no selected view shows yet always gets a
   view of its own when ``τ > 0``; objects left unshown (never detected, or ``τ = 0``) are
   reported as :attr:`ViewLayer.uncovered_objects`.

:class:`IncrementalViewLayer` keeps the hierarchy and the assignment between steps and updates
them locally (see its docstring); :class:`ViewSelector` is the protocol it shares with 3D-Mem's
snapshot memory (:mod:`obsgraph.graph.snapshots`), so either can be the view layer of a graph.
Both persist as a :class:`ViewSelectorState` (``to_state`` / ``from_state``). Views and objects
are row and column indices of ``M`` here; the scene graph maps them to its ``V``/``O`` ids.
"""

from __future__ import annotations

import bisect
import functools
import heapq
import operator
from collections.abc import Callable, Container, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, TypeAlias, cast, runtime_checkable

import numpy as np
import pydantic
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from obsgraph.core.checks import check_fraction, check_int
from obsgraph.core.config import config_from_dict, config_to_dict
from obsgraph.core.errors import FormatError, NodeNotFound
from obsgraph.graph.nodes import LayerState

__all__ = [
    "CovisCluster",
    "CovisHierarchy",
    "CropEmbeddings",
    "IncrementalViewLayer",
    "SelectedView",
    "ViewLayer",
    "ViewLayerConfig",
    "ViewLayerDelta",
    "ViewLayerStats",
    "ViewSelection",
    "ViewSelector",
    "ViewSelectorState",
    "VisibilityInput",
    "assign_representative_views",
    "build_view_layer",
    "cluster_covisibility",
    "covisibility_coverage",
    "SELECTOR_STATE_VERSION",
    "parse_state_header",
    "state_header",
    "visibility_from_state",
    "visibility_matrix",
    "visibility_to_state",
]

#: A visibility matrix ``(n_views, n_objects)``: a dense bool (or 0/1) array or a scipy sparse
#: matrix/array whose stored non-zero entries mark detections.
VisibilityInput: TypeAlias = "NDArray[np.bool_] | sp.spmatrix | sp.sparray"

#: Per-(view, object) crop embeddings: a mapping ``{(view, object): vector}`` or a function
#: ``embedding(view, object) -> vector | None``. Only detected pairs (``M[v, o]``) are asked for;
#: vectors are 1-D, finite and non-zero, all of one length (they are L2-normalised here).
CropEmbeddings: TypeAlias = "Mapping[tuple[int, int], ArrayLike] | Callable[[int, int], ArrayLike | None]"


# ----------------------------------------------------------------------------------------------
# Inputs
# ----------------------------------------------------------------------------------------------


def visibility_matrix(visibility: VisibilityInput) -> sp.csr_array:
    """``visibility`` as a canonical ``(n_views, n_objects)`` bool CSR array (no stored zeros).

    Dense input must be bool or hold only 0 and 1; sparse input may hold any non-negative values
    (e.g. detection confidences), its stored non-zero entries are the detections. Raises
    :class:`FormatError` for anything else.
    """
    if sp.issparse(visibility):
        matrix = sp.csr_array(visibility)  # type: ignore[arg-type]  # scipy-stubs: it takes the private _spbase
        if matrix.ndim != 2:
            raise FormatError(f"visibility must be 2-D (n_views, n_objects), got shape {matrix.shape}")
        if matrix.dtype != np.bool_:
            data = np.asarray(matrix.data, dtype=np.float64)
            if not np.all(np.isfinite(data)) or np.any(data < 0):
                raise FormatError("sparse visibility entries must be finite and non-negative")
        matrix = matrix.astype(np.bool_)
        matrix.eliminate_zeros()
    else:
        dense = np.asarray(visibility)
        if dense.ndim != 2:
            raise FormatError(f"visibility must be 2-D (n_views, n_objects), got shape {dense.shape}")
        if dense.dtype != np.bool_:
            if dense.dtype.kind not in "iuf" or not np.all((dense == 0) | (dense == 1)):
                raise FormatError(f"dense visibility must be bool or 0/1, got dtype {dense.dtype}")
            dense = dense.astype(np.bool_)
        matrix = sp.csr_array(dense)
    matrix.sort_indices()
    return matrix


class _CropTable:
    """Unit crop embeddings of whole views, fetched once per view and validated."""

    def __init__(self, source: CropEmbeddings) -> None:
        self._rows: dict[int, NDArray[np.float64] | None] = {}
        self._sums: dict[int, NDArray[np.float64]] = {}
        self.dim: int | None = None
        self.rebind(source, ())

    def rebind(self, source: CropEmbeddings, stale_views: Iterable[int]) -> None:
        """Read from ``source`` from now on; forget the cached rows of ``stale_views``."""
        if isinstance(source, Mapping):
            table = source
            self._lookup: Callable[[int, int], ArrayLike | None] = lambda view, obj: table.get((view, obj))
        elif callable(source):
            self._lookup = source
        else:
            raise FormatError(f"embeddings must be a mapping or a callable, got {type(source).__name__}")
        for view in stale_views:
            self._rows.pop(view, None)
            self._sums.pop(view, None)

    def row(self, view: int, objects: Sequence[int]) -> NDArray[np.float64] | None:
        """``(len(objects), d)`` unit embeddings of the objects detected in ``view`` (in row order;
        zero rows where missing), or None when none of them has one."""
        if view in self._rows:
            return self._rows[view]
        raw = [self._lookup(view, obj) for obj in objects]
        present = [index for index, vector in enumerate(raw) if vector is not None]
        matrix = None
        if present:
            try:
                vectors = np.asarray([raw[index] for index in present], dtype=np.float64)
            except ValueError as exc:
                raise FormatError(f"embeddings of view {view} are not 1-D vectors of one length") from exc
            norms = np.linalg.norm(vectors, axis=1) if vectors.ndim == 2 and vectors.shape[1] else None
            if norms is None or not np.all(np.isfinite(norms) & (norms > 0)):
                raise FormatError(f"embeddings of view {view} must be finite non-zero 1-D vectors")
            if self.dim is None:
                self.dim = vectors.shape[1]
            elif vectors.shape[1] != self.dim:
                raise FormatError(f"embeddings of view {view} have length {vectors.shape[1]}, expected {self.dim}")
            matrix = np.zeros((len(objects), self.dim))
            matrix[present] = vectors / norms[:, None]
        self._rows[view] = matrix
        return matrix

    def row_sum(self, view: int) -> NDArray[np.float64]:
        """Sum of the unit embeddings of a view already fetched with :meth:`row` (cached)."""
        total = self._sums.get(view)
        if total is None:
            matrix = self._rows[view]
            total = np.zeros(self.dim or 1) if matrix is None else matrix.sum(axis=0)
            self._sums[view] = total
        return total


# ----------------------------------------------------------------------------------------------
# Records
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ViewLayerConfig:
    """Knobs of the view layer (DESIGN §4).

    Attributes:
        similarity_threshold: τ in ``[0, 1]``. A cluster keeps a view only if some candidate's
            score (its highest similarity to a selected view, module docstring) is below τ.
            1.0 prunes only clusters whose candidates are all selected already (or identical);
            0.0 prunes every cluster whose best score is not negative. The paper gives no
            value; 0.9 is a starting point, to be calibrated for the embedder in use.
        fixed_height: clusters of height ``>= fixed_height`` that contain no re-observed object
            are kept as atomic units by :class:`IncrementalViewLayer` (paper: 3).
    """

    similarity_threshold: float = 0.9
    fixed_height: int = 3

    def __post_init__(self) -> None:
        check_fraction("ViewLayerConfig", "similarity_threshold", self.similarity_threshold)
        check_int("ViewLayerConfig", "fixed_height", self.fixed_height, at_least=1)


@dataclass(frozen=True, slots=True)
class CovisCluster:
    """One cluster of the co-visibility hierarchy.

    Attributes:
        id: cluster id; ``0 … n_objects-1`` are the leaves ``{o}``, ``n_objects + merge_rank``
            the merges.
        objects: object indices in the cluster.
        views: the child-aware view set ``V(C)`` (view indices).
        children: two cluster ids for a merge (the one holding the smaller object first), empty
            for a leaf.
        merge_rank: ``0, 1, …`` in merge order; None for a leaf.
        height: the longest path down to a leaf (0 for a leaf).
    """

    id: int
    objects: frozenset[int]
    views: frozenset[int]
    children: tuple[int, ...]
    merge_rank: int | None
    height: int

    @property
    def is_leaf(self) -> bool:
        """Whether the cluster is a single object."""
        return not self.children


@dataclass(frozen=True, slots=True)
class CovisHierarchy:
    """The co-visibility forest of :func:`cluster_covisibility`.

    Attributes:
        n_views: rows of the visibility matrix it was built from.
        n_objects: columns of that matrix (= number of leaves).
        clusters: indexed by cluster id (leaves first, then merges in merge order).
        roots: ids of the clusters never merged, ascending.
        parents: parent id of each cluster (None for a root).
    """

    n_views: int
    n_objects: int
    clusters: tuple[CovisCluster, ...]
    roots: tuple[int, ...]
    parents: tuple[int | None, ...]

    @property
    def n_merges(self) -> int:
        """Number of merges (internal clusters)."""
        return len(self.clusters) - self.n_objects

    def get_cluster(self, cluster_id: int) -> CovisCluster:
        """The cluster with id ``cluster_id``; raises :class:`NodeNotFound`."""
        if not 0 <= cluster_id < len(self.clusters):
            raise NodeNotFound(f"cluster {cluster_id} is not in a hierarchy of {len(self.clusters)} clusters")
        return self.clusters[cluster_id]

    def find_parent(self, cluster_id: int) -> int | None:
        """The parent id of ``cluster_id``, or None for a root; raises :class:`NodeNotFound`."""
        return self.parents[self.get_cluster(cluster_id).id]


@dataclass(frozen=True, slots=True)
class SelectedView:
    """One view chosen by a view selector.

    Attributes:
        view: view (frame) index, a row of the visibility matrix.
        represented_objects: the objects whose context the view stands for (its cluster).
        seen_objects: every object detected in the view (its row of ``M``).
        cluster: the hierarchy cluster the view represents, or None for selectors without a
            hierarchy (3D-Mem snapshots).
    """

    view: int
    represented_objects: frozenset[int]
    seen_objects: frozenset[int]
    cluster: int | None = None


@dataclass(frozen=True, slots=True)
class ViewSelection:
    """What every :class:`ViewSelector` returns: the selected views and their objects.

    Attributes:
        views: selected views, ascending by view index.
        n_views: rows of the visibility matrix.
        n_objects: columns of the visibility matrix.
        uncovered_objects: objects that no selected view shows.
    """

    views: tuple[SelectedView, ...]
    n_views: int
    n_objects: int
    uncovered_objects: frozenset[int]

    @property
    def view_indices(self) -> tuple[int, ...]:
        """The selected view indices, ascending."""
        return tuple(selected.view for selected in self.views)

    def find_view(self, view: int) -> SelectedView | None:
        """The selection entry of ``view``, or None if it is not selected."""
        for selected in self.views:
            if selected.view == view:
                return selected
        return None


@dataclass(frozen=True, slots=True)
class ViewLayerStats:
    """Size and quality of a view layer.

    Attributes:
        n_views: views available (rows of ``M``).
        n_objects: objects (columns of ``M``).
        n_clusters: clusters in the hierarchy.
        n_selected_views: views kept in the layer.
        n_pruned_clusters: clusters without a view.
        n_uncovered_objects: objects no selected view shows.
        covisibility_coverage: see :func:`covisibility_coverage`.
    """

    n_views: int
    n_objects: int
    n_clusters: int
    n_selected_views: int
    n_pruned_clusters: int
    n_uncovered_objects: int
    covisibility_coverage: float


@dataclass(frozen=True, slots=True)
class ViewLayer:
    """The view layer: a hierarchy with one representative view per unpruned cluster.

    Attributes:
        hierarchy: the co-visibility hierarchy.
        view_of_cluster: per cluster id, its representative view or None when pruned.
        parent_of_cluster: per cluster id, the nearest unpruned strict ancestor (the view-layer
            tree link), or None.
        selected: the selected views, ascending; each represents exactly one cluster.
        uncovered_objects: objects that no selected view shows.
        stats: counts and co-visibility coverage.
    """

    hierarchy: CovisHierarchy
    view_of_cluster: tuple[int | None, ...]
    parent_of_cluster: tuple[int | None, ...]
    selected: tuple[SelectedView, ...]
    uncovered_objects: frozenset[int]
    stats: ViewLayerStats

    @property
    def selected_views(self) -> tuple[int, ...]:
        """The selected view indices, ascending."""
        return tuple(selected.view for selected in self.selected)

    @property
    def selection(self) -> ViewSelection:
        """The layer as a :class:`ViewSelection` (what the scene-graph builder consumes)."""
        return ViewSelection(self.selected, self.hierarchy.n_views, self.hierarchy.n_objects, self.uncovered_objects)

    def is_pruned(self, cluster_id: int) -> bool:
        """Whether cluster ``cluster_id`` has no view; raises :class:`NodeNotFound`."""
        return self.view_of_cluster[self.hierarchy.get_cluster(cluster_id).id] is None


@dataclass(frozen=True, slots=True)
class ViewLayerDelta:
    """What one :meth:`IncrementalViewLayer.update` changed.

    Attributes:
        added_views: views selected now but not before, ascending.
        removed_views: views selected before but not now, ascending.
        changed_clusters: ids (in the new hierarchy) of the clusters created or re-assigned.
        n_dissolved_clusters: internal clusters of the previous hierarchy that were dissolved.
        n_units: clusters (leaves and atomic subtrees) that were re-clustered.
    """

    added_views: tuple[int, ...]
    removed_views: tuple[int, ...]
    changed_clusters: tuple[int, ...]
    n_dissolved_clusters: int
    n_units: int


#: A view selector as plain data (``to_state`` / ``from_state``): named integer arrays and a
#: JSON-ready document (format, version, config, sizes).
ViewSelectorState: TypeAlias = LayerState


@runtime_checkable
class ViewSelector(Protocol):
    """A view layer: keeps a subset of the frames given the growing visibility matrix.

    Implemented by :class:`IncrementalViewLayer` (ObsGraph) and
    :class:`obsgraph.graph.snapshots.SnapshotMemory` (3D-Mem). New rows of ``visibility`` are new
    frames and new columns new objects; a selector uses the inputs it needs and ignores the rest.
    """

    def select_views(
        self,
        visibility: VisibilityInput,
        *,
        confidences: VisibilityInput | None = None,
        object_centers_xy: ArrayLike | None = None,
        agent_xy: ArrayLike | None = None,
        embeddings: CropEmbeddings | None = None,
    ) -> ViewSelection:
        """Update with the current inputs and return the selection.

        Args:
            visibility: ``(n_views, n_objects)`` detections so far.
            confidences: same shape, detection confidences in ``[0, 1]`` (sparse or dense).
            object_centers_xy: ``(n_objects, 2)`` object centres in the world x–y plane, metres.
            agent_xy: ``(2,)`` agent position in the world x–y plane, metres.
            embeddings: per-(view, object) crop embeddings.
        """
        ...


# ----------------------------------------------------------------------------------------------
# Bit sets over views: Python ints, bit v set iff view v is in the set
# ----------------------------------------------------------------------------------------------


def _mask(views: NDArray[np.int32]) -> int:
    mask = 0
    for view in views.tolist():
        mask |= 1 << view
    return mask


def _bits(mask: int) -> list[int]:
    if mask.bit_count() <= 16:
        bits = []
        while mask:
            low = mask & -mask
            bits.append(low.bit_length() - 1)
            mask ^= low
        return bits
    packed = np.frombuffer(mask.to_bytes((mask.bit_length() + 7) // 8, "little"), dtype=np.uint8)
    return np.flatnonzero(np.unpackbits(packed, bitorder="little")).tolist()


# ----------------------------------------------------------------------------------------------
# Child-aware agglomerative clustering
# ----------------------------------------------------------------------------------------------


class _Node:
    """A mutable cluster of the working hierarchy (never leaves this module)."""

    __slots__ = ("objects", "seen_mask", "view_mask", "views", "children", "parent", "height", "min_object", "view")

    def __init__(self, objects: frozenset[int], seen_mask: int, view_mask: int, children: tuple[_Node, ...]) -> None:
        self.objects = objects
        self.seen_mask = seen_mask  # U(C)
        self.view_mask = view_mask  # V(C)
        self.views = frozenset(_bits(view_mask))
        self.children = children
        self.parent: _Node | None = None
        self.height: int = 1 + max(child.height for child in children) if children else 0
        self.min_object = min(objects)
        self.view: int | None = None  # representative view, None when pruned

    @classmethod
    def leaf(cls, obj: int, column_views: NDArray[np.int32]) -> _Node:
        mask = _mask(column_views)
        return cls(frozenset((obj,)), mask, mask, ())


def _leaf_nodes(csc: sp.csc_array, objects: Iterable[int]) -> list[_Node]:
    return [_Node.leaf(obj, csc.indices[csc.indptr[obj] : csc.indptr[obj + 1]]) for obj in objects]


def _merge(first: _Node, second: _Node) -> _Node:
    if second.min_object < first.min_object:
        first, second = second, first
    node = _Node(
        first.objects | second.objects,
        first.seen_mask | second.seen_mask,
        first.seen_mask & second.seen_mask,
        (first, second),
    )
    first.parent = node
    second.parent = node
    return node


def _unit_pairs(csc: sp.csc_array, units: Sequence[_Node]) -> NDArray[np.int64]:
    """``(p, 2)`` index pairs ``a < b`` of units that share a view (from ``M^T M`` on units)."""
    if len(units) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    columns = np.fromiter((obj for unit in units for obj in unit.objects), dtype=np.int64)
    owners = np.repeat(np.arange(len(units)), [len(unit.objects) for unit in units])
    incidence = sp.csr_array(
        (np.ones(columns.size, np.int32), (np.arange(columns.size), owners)), shape=(columns.size, len(units))
    )
    unit_views = (csc[:, columns].astype(np.int32) @ incidence).tocsc()
    unit_views.data[:] = 1
    covisible = sp.triu(unit_views.T @ unit_views, k=1).tocoo()
    return np.stack([covisible.row, covisible.col], axis=1).astype(np.int64)


def _agglomerate(units: Sequence[_Node], pairs: NDArray[np.int64]) -> list[_Node]:
    """Merge ``units`` greedily by highest ``Sim``; the new merge nodes in merge order.

    ``pairs`` lists every pair of units that shares a view. A priority queue holds one entry per
    candidate pair; entries of merged clusters are skipped when popped (lazy invalidation), and a
    new cluster's candidates are the union of its children's.
    """
    nodes = list(units)
    alive = [True] * len(nodes)
    neighbours: list[set[int]] = [set() for _ in nodes]

    def entry(a: int, b: int) -> tuple[float, int, int, int, int]:
        node_a, node_b = nodes[a], nodes[b]
        shared = (node_a.seen_mask & node_b.seen_mask).bit_count()
        similarity = shared / (node_a.view_mask | node_b.view_mask).bit_count()
        low, high = sorted((node_a.min_object, node_b.min_object))
        return (-similarity, low, high, a, b)

    heap = []
    for a, b in pairs.tolist():
        neighbours[a].add(b)
        neighbours[b].add(a)
        heap.append(entry(a, b))
    heapq.heapify(heap)
    merges: list[_Node] = []
    while heap:
        _, _, _, a, b = heapq.heappop(heap)
        if not (alive[a] and alive[b]):
            continue
        merged = _merge(nodes[a], nodes[b])
        new = len(nodes)
        nodes.append(merged)
        alive[a] = alive[b] = False
        alive.append(True)
        around = neighbours[a] | neighbours[b]
        around.discard(a)
        around.discard(b)
        neighbours[a] = neighbours[b] = set()
        neighbours.append(around)
        for other in around:
            other_neighbours = neighbours[other]
            other_neighbours.discard(a)
            other_neighbours.discard(b)
            other_neighbours.add(new)
            heapq.heappush(heap, entry(new, other))
        merges.append(merged)
    return merges


def _hierarchy_record(n_views: int, leaves: Sequence[_Node], merges: Iterable[_Node]) -> CovisHierarchy:
    order = list(leaves) + list(merges)
    ids = {node: index for index, node in enumerate(order)}
    n_objects = len(leaves)
    clusters = tuple(
        CovisCluster(
            id=index,
            objects=node.objects,
            views=node.views,
            children=tuple(ids[child] for child in node.children),
            merge_rank=index - n_objects if node.children else None,
            height=node.height,
        )
        for index, node in enumerate(order)
    )
    parents = tuple(None if node.parent is None else ids[node.parent] for node in order)
    roots = tuple(index for index, parent in enumerate(parents) if parent is None)
    return CovisHierarchy(n_views, n_objects, clusters, roots, parents)


def cluster_covisibility(visibility: VisibilityInput) -> CovisHierarchy:
    """Child-aware agglomerative clustering of the objects (paper Eq. 1; module docstring).

    Args:
        visibility: ``(n_views, n_objects)`` bool array (or sparse matrix), ``M[v, o]`` iff
            object ``o`` was detected in view ``v``.

    Returns:
        The hierarchy: leaves ``0 … n_objects-1`` in object order, then one cluster per merge.

    >>> m = np.array([[1, 1, 0], [0, 1, 1], [1, 1, 1]], dtype=bool)
    >>> h = cluster_covisibility(m)
    >>> [sorted(c.objects) for c in h.clusters[3:]], h.roots
    ([[0, 1], [0, 1, 2]], (4,))
    """
    matrix = visibility_matrix(visibility)
    csc = matrix.tocsc()
    leaves = _leaf_nodes(csc, range(matrix.shape[1]))
    merges = _agglomerate(leaves, _unit_pairs(csc, leaves))
    return _hierarchy_record(matrix.shape[0], leaves, merges)


# ----------------------------------------------------------------------------------------------
# Representative views
# ----------------------------------------------------------------------------------------------


class _ViewAssigner:
    """Chooses representative views one cluster at a time.

    ``taken`` holds every selected view (a taken candidate has similarity 1); candidates are
    compared with the views in ``compared_mask``, the views chosen earlier in the traversal.
    """

    def __init__(
        self,
        matrix: sp.csr_array,
        object_masks: Sequence[int],
        crops: _CropTable | None,
        threshold: float,
        preferred: frozenset[int] = frozenset(),
    ) -> None:
        self._indptr = matrix.indptr
        self._indices = matrix.indices
        self._object_masks = object_masks
        self._crops = crops
        self._threshold = threshold
        self._preferred = preferred
        self._rows: dict[int, list[int]] = {}
        self._row_reach: dict[int, int] = {}
        self.taken: set[int] = set()
        self.compared_mask = 0

    def take(self, view: int) -> None:
        """Mark ``view`` selected and compare later clusters with it."""
        self.taken.add(view)
        self.compared_mask |= 1 << view

    def _row(self, view: int) -> list[int]:
        row = self._rows.get(view)
        if row is None:
            row = self._indices[self._indptr[view] : self._indptr[view + 1]].tolist()
            self._rows[view] = row
        return row

    def _members(self, view: int, objects: frozenset[int]) -> list[int]:
        """Positions, in the view's row, of the cluster's objects it detects."""
        row = self._row(view)
        if objects.issuperset(row):
            return list(range(len(row)))
        return [position for position, obj in enumerate(row) if obj in objects]

    def _reach(self, view: int, group: list[int]) -> int:
        """Views that see one of the objects at ``group`` positions of the view's row."""
        row = self._row(view)
        if len(group) == len(row):
            mask = self._row_reach.get(view)
            if mask is None:
                mask = functools.reduce(operator.or_, (self._object_masks[obj] for obj in row), 0)
                self._row_reach[view] = mask
            return mask
        return functools.reduce(operator.or_, (self._object_masks[row[position]] for position in group), 0)

    def _descriptors(self, views: Sequence[int], groups: Sequence[list[int]]) -> NDArray[np.float64]:
        """``(len(views), d)`` unit descriptors (zero rows where nothing is known)."""
        if self._crops is None:
            members = [
                [self._row(view)[position] for position in group] for view, group in zip(views, groups, strict=True)
            ]
            local = {obj: index for index, obj in enumerate(sorted({obj for group in members for obj in group}))}
            descriptors = np.zeros((len(groups), len(local)))
            rows = np.repeat(np.arange(len(groups)), [len(group) for group in groups])
            descriptors[rows, [local[obj] for group in members for obj in group]] = 1.0
        else:
            whole, whole_rows, blocks, owners, starts = [], [], [], [], []
            size = 0
            for index, (view, group) in enumerate(zip(views, groups, strict=True)):
                row = self._row(view)
                matrix = self._crops.row(view, row)
                if matrix is None or not group:
                    continue
                if len(group) == len(row):
                    whole.append(index)
                    whole_rows.append(self._crops.row_sum(view))
                else:
                    blocks.append(matrix[group])
                    owners.append(index)
                    starts.append(size)
                    size += len(group)
            descriptors = np.zeros((len(groups), self._crops.dim or 1))
            if whole:
                descriptors[whole] = whole_rows
            if blocks:
                descriptors[owners] = np.add.reduceat(np.concatenate(blocks), starts, axis=0)
        norms = np.linalg.norm(descriptors, axis=1, keepdims=True)
        unit: NDArray[np.float64] = np.divide(descriptors, norms, out=np.zeros_like(descriptors), where=norms > 0)
        return unit

    def _leaf_scores(self, fresh: list[int], obj: int) -> list[float]:
        """:meth:`_scores` of a single object: every compared view that sees it shares it."""
        relevant = _bits(self._object_masks[obj] & self.compared_mask)
        if not relevant:
            return [0.0] * len(fresh)
        if self._crops is None:
            return [1.0] * len(fresh)
        found = []
        for index, view in enumerate(fresh + relevant):
            row = self._row(view)
            matrix = self._crops.row(view, row)
            if matrix is not None:
                found.append((index, matrix[bisect.bisect_left(row, obj)]))
        vectors = np.zeros((len(fresh) + len(relevant), self._crops.dim or 1))
        for index, vector in found:
            vectors[index] = vector
        scores: list[float] = (vectors[: len(fresh)] @ vectors[len(fresh) :].T).max(axis=1).tolist()
        return scores

    def _scores(self, fresh: list[int], fresh_groups: list[list[int]], objects: frozenset[int]) -> list[float]:
        """Per candidate, the highest cosine to a compared view sharing one of its cluster objects."""
        if len(objects) == 1:
            return self._leaf_scores(fresh, next(iter(objects)))
        reach = [self._reach(view, group) & self.compared_mask for view, group in zip(fresh, fresh_groups, strict=True)]
        relevant = _bits(functools.reduce(operator.or_, reach, 0))
        if not relevant:
            return [0.0] * len(fresh)
        shared = np.array([[mask >> view & 1 for view in relevant] for mask in reach], dtype=bool)
        descriptors = self._descriptors(
            fresh + relevant, fresh_groups + [self._members(view, objects) for view in relevant]
        )
        cosines = descriptors[: len(fresh)] @ descriptors[len(fresh) :].T
        # -2 (below any cosine) marks views sharing nothing; a candidate sharing with none scores 0.
        scores = np.where(shared, cosines, -2.0).max(axis=1)
        best: list[float] = np.where(scores < -1.5, 0.0, scores).tolist()
        return best

    def choose(self, objects: frozenset[int], candidates: Iterable[int], reserved: Container[int] = ()) -> int | None:
        """Select and return the representative view of a cluster, or None to prune it.

        Args:
            objects: the cluster's objects.
            candidates: ``V(C)``.
            reserved: views that count as taken for this cluster only.
        """
        fresh = sorted(view for view in candidates if view not in self.taken and view not in reserved)
        if not fresh:
            return None
        fresh_groups = [self._members(view, objects) for view in fresh]
        scores = self._scores(fresh, fresh_groups, objects)
        best = min(
            range(len(fresh)),
            key=lambda i: (scores[i], -len(fresh_groups[i]), fresh[i] not in self._preferred, fresh[i]),
        )
        if scores[best] >= self._threshold:
            return None
        self.take(fresh[best])
        return fresh[best]


def _layer_record(hierarchy: CovisHierarchy, view_of_cluster: Sequence[int | None], matrix: sp.csr_array) -> ViewLayer:
    links: list[int | None] = [None] * len(hierarchy.clusters)
    for cluster in reversed(hierarchy.clusters):
        link = cluster.id if view_of_cluster[cluster.id] is not None else links[cluster.id]
        for child in cluster.children:
            links[child] = link
    indptr, indices = matrix.indptr, matrix.indices
    selected = tuple(
        SelectedView(
            view=view,
            represented_objects=hierarchy.clusters[cluster_id].objects,
            seen_objects=frozenset(indices[indptr[view] : indptr[view + 1]].tolist()),
            cluster=cluster_id,
        )
        for view, cluster_id in sorted((view, cid) for cid, view in enumerate(view_of_cluster) if view is not None)
    )
    shown = frozenset().union(*(entry.seen_objects for entry in selected))
    uncovered = frozenset(range(hierarchy.n_objects)) - shown
    stats = ViewLayerStats(
        n_views=hierarchy.n_views,
        n_objects=hierarchy.n_objects,
        n_clusters=len(hierarchy.clusters),
        n_selected_views=len(selected),
        n_pruned_clusters=sum(view is None for view in view_of_cluster),
        n_uncovered_objects=len(uncovered),
        covisibility_coverage=_coverage(matrix, np.array([entry.view for entry in selected], dtype=np.int64)),
    )
    return ViewLayer(hierarchy, tuple(view_of_cluster), tuple(links), selected, uncovered, stats)


def assign_representative_views(
    hierarchy: CovisHierarchy,
    visibility: VisibilityInput,
    embeddings: CropEmbeddings | None = None,
    config: ViewLayerConfig = ViewLayerConfig(),
) -> ViewLayer:
    """Give each cluster a representative view or prune it (module docstring, DESIGN §4).

    Args:
        hierarchy: from :func:`cluster_covisibility` on ``visibility``.
        visibility: ``(n_views, n_objects)`` bool array or sparse matrix.
        embeddings: per-(view, object) crop embeddings; None uses indicator descriptors.
        config: τ and the fixed height.

    Raises:
        FormatError: when ``visibility`` does not match the hierarchy or an embedding is bad.
    """
    matrix = visibility_matrix(visibility)
    if matrix.shape != (hierarchy.n_views, hierarchy.n_objects):
        raise FormatError(
            f"visibility has shape {matrix.shape}, "
            f"the hierarchy was built on {(hierarchy.n_views, hierarchy.n_objects)}"
        )
    csc = matrix.tocsc()
    object_masks = [_mask(csc.indices[csc.indptr[obj] : csc.indptr[obj + 1]]) for obj in range(hierarchy.n_objects)]
    crops = None if embeddings is None else _CropTable(embeddings)
    assigner = _ViewAssigner(matrix, object_masks, crops, config.similarity_threshold)
    view_of_cluster: list[int | None] = [None] * len(hierarchy.clusters)
    order = list(range(len(hierarchy.clusters) - 1, hierarchy.n_objects - 1, -1)) + list(range(hierarchy.n_objects))
    for cluster_id in order:
        cluster = hierarchy.clusters[cluster_id]
        view_of_cluster[cluster_id] = assigner.choose(cluster.objects, cluster.views)
    return _layer_record(hierarchy, view_of_cluster, matrix)


def build_view_layer(
    visibility: VisibilityInput,
    embeddings: CropEmbeddings | None = None,
    config: ViewLayerConfig = ViewLayerConfig(),
) -> ViewLayer:
    """The full rebuild: :func:`cluster_covisibility` then :func:`assign_representative_views`."""
    return assign_representative_views(cluster_covisibility(visibility), visibility, embeddings, config)


# ----------------------------------------------------------------------------------------------
# Co-visibility coverage
# ----------------------------------------------------------------------------------------------


def _covisible_pair_count(matrix: sp.csr_array) -> int:
    counts = matrix.astype(np.int32)
    return int(sp.triu(counts.T @ counts, k=1).nnz)


def covisibility_coverage(visibility: VisibilityInput, selected_views: Iterable[int]) -> float:
    """Fraction of co-visible object pairs that some selected view shows together.

    A pair of distinct objects is co-visible when at least one view of ``visibility`` detects
    both; it is covered when one of ``selected_views`` does. Returns 1.0 when no pair is
    co-visible (nothing to cover).

    Args:
        visibility: ``(n_views, n_objects)`` bool array or sparse matrix.
        selected_views: view indices (rows), duplicates allowed.

    Raises:
        FormatError: for a view index outside ``[0, n_views)``.

    >>> m = np.array([[1, 1, 0], [0, 1, 1], [1, 0, 1]], dtype=bool)
    >>> covisibility_coverage(m, [0])
    0.3333333333333333
    """
    matrix = visibility_matrix(visibility)
    rows = np.unique(np.fromiter(selected_views, dtype=np.int64))
    if rows.size and (rows[0] < 0 or rows[-1] >= matrix.shape[0]):
        raise FormatError(f"selected views must be in [0, {matrix.shape[0]}), got {rows.tolist()}")
    return _coverage(matrix, rows)


def _coverage(matrix: sp.csr_array, rows: NDArray[np.int64]) -> float:
    total = _covisible_pair_count(matrix)
    if total == 0:
        return 1.0
    return _covisible_pair_count(matrix[rows]) / total


# ----------------------------------------------------------------------------------------------
# Persistence helpers (shared by the view selectors' to_state / from_state)
# ----------------------------------------------------------------------------------------------


def visibility_to_state(matrix: sp.csr_array) -> dict[str, NDArray[np.int64]]:
    """A canonical visibility matrix as two arrays: ``visibility_indptr`` and ``visibility_indices``."""
    return {"visibility_indptr": matrix.indptr.astype(np.int64), "visibility_indices": matrix.indices.astype(np.int64)}


def visibility_from_state(arrays: Mapping[str, ArrayLike], shape: tuple[int, int]) -> sp.csr_array:
    """Inverse of :func:`visibility_to_state`; raises :class:`FormatError` if malformed."""
    try:
        indptr = np.asarray(arrays["visibility_indptr"], dtype=np.int64)
        indices = np.asarray(arrays["visibility_indices"], dtype=np.int64)
    except KeyError as exc:
        raise FormatError(f"view-selector state lacks the array {exc}") from exc
    n_views, n_objects = shape
    if (
        indptr.shape != (n_views + 1,)
        or indices.ndim != 1
        or indptr[0] != 0
        or indptr[-1] != indices.size
        or np.any(np.diff(indptr) < 0)
        or np.any((indices < 0) | (indices >= n_objects))
    ):
        raise FormatError(f"view-selector state has a malformed ({n_views}, {n_objects}) visibility matrix")
    matrix = sp.csr_array((np.ones(indices.size, dtype=np.bool_), indices, indptr), shape=shape)
    return visibility_matrix(matrix)


#: Version of the plain-data layout of the view selectors' ``to_state``.
SELECTOR_STATE_VERSION = 1


class _StateHeader(pydantic.BaseModel):
    model_config = pydantic.ConfigDict(extra="forbid")
    format: str
    version: int
    config: dict[str, Any]
    n_views: pydantic.NonNegativeInt
    n_objects: pydantic.NonNegativeInt


def state_header(kind: str, config: Any, shape: tuple[int, int]) -> dict[str, Any]:
    """The JSON document of a selector state: its kind, version, config and matrix shape."""
    return {
        "format": kind,
        "version": SELECTOR_STATE_VERSION,
        "config": config_to_dict(config),
        "n_views": shape[0],
        "n_objects": shape[1],
    }


def parse_state_header(state: ViewSelectorState, kind: str) -> tuple[dict[str, Any], tuple[int, int]]:
    """``(config data, (n_views, n_objects))`` of a state written by :func:`state_header`;
    raises :class:`FormatError` for another kind, another version or a malformed document."""
    try:
        header = _StateHeader.model_validate(state.document)
    except pydantic.ValidationError as exc:
        raise FormatError(f"not a view-selector state: {exc}") from exc
    if header.format != kind or header.version != SELECTOR_STATE_VERSION:
        raise FormatError(
            f"expected a {kind!r} state of version {SELECTOR_STATE_VERSION}, "
            f"got {header.format!r} version {header.version}"
        )
    return header.config, (header.n_views, header.n_objects)


# ----------------------------------------------------------------------------------------------
# Incremental update
# ----------------------------------------------------------------------------------------------


_VIEW_LAYER_KIND = "obsgraph-view-layer"


class IncrementalViewLayer:
    """The view layer kept up to date as frames and objects arrive (DESIGN §4 incremental update).

    Each :meth:`update` takes the whole grown visibility matrix (new rows = new frames, new
    columns = new objects) and:

    1. finds the *touched* objects: new objects and objects whose column changed (re-observed in
       a new frame, or re-associated by the object layer);
    2. extracts the touched sub-hierarchy — every cluster containing a touched object, i.e. the
       paths from the touched leaves to their roots — and dissolves it. Its untouched subtrees of
       height ``>= fixed_height`` stay *fixed*: atomic units whose internals, ``U``/``V`` sets
       and views are kept (none of their columns changed, so their sets are still exact).
       Smaller untouched subtrees hanging off the paths are dissolved too, so low-level clusters
       are refined while stable high-level ones are kept;
    3. re-clusters, bottom-up with the rule and tie-break of :func:`cluster_covisibility`, the
       released leaves, the fixed units and every untouched tree that now shares a view with
       them (possible only through a changed entry, so only the changed rows are searched). New
       merges rank after all surviving ones;
    4. assigns views top-down, visiting all clusters in the full build's order (every merge,
       latest first, then the leaves in object order) and comparing each cluster with the views
       of the clusters passed before it. The new merges and the released leaves are assigned;
       any other cluster keeps its view, unless a new cluster took that view (then it is
       re-assigned when reached, without taking views held further down). A surviving pruned
       cluster is re-assigned when its ``U`` contains a view that left the layer, since the view
       it was pruned against may be gone; so an object stays shown while it can be.

    The first update from empty gives exactly :func:`build_view_layer`. The hierarchy and layer
    records are built on demand (:attr:`layer`), so an update costs only the local work.
    """

    def __init__(self, config: ViewLayerConfig = ViewLayerConfig()) -> None:
        self._config = config
        self._matrix = sp.csr_array((0, 0), dtype=np.bool_)
        self._leaves: list[_Node] = []
        self._merges: dict[_Node, None] = {}  # alive merges in merge order (an ordered set)
        self._layer: ViewLayer | None = None
        self._crops: _CropTable | None = None  # crop embeddings of unchanged views, kept across updates

    @property
    def config(self) -> ViewLayerConfig:
        """The configuration."""
        return self._config

    @property
    def layer(self) -> ViewLayer:
        """The current view layer (empty before the first update)."""
        if self._layer is None:
            hierarchy = _hierarchy_record(self._matrix.shape[0], self._leaves, self._merges)
            self._layer = _layer_record(hierarchy, [node.view for node in self._nodes()], self._matrix)
        return self._layer

    @property
    def hierarchy(self) -> CovisHierarchy:
        """The current co-visibility hierarchy."""
        return self.layer.hierarchy

    @property
    def selection(self) -> ViewSelection:
        """The current selection (cheaper than ``layer.selection``; the same value)."""
        indptr, indices = self._matrix.indptr, self._matrix.indices
        selected = sorted((node.view, index, node) for index, node in enumerate(self._nodes()) if node.view is not None)
        views = tuple(
            SelectedView(view, node.objects, frozenset(indices[indptr[view] : indptr[view + 1]].tolist()), index)
            for view, index, node in selected
        )
        shown = np.zeros(self._matrix.shape[1], dtype=bool)
        shown[self._matrix[np.array([view for view, _, _ in selected], dtype=np.int64)].indices] = True
        uncovered = frozenset(np.flatnonzero(~shown).tolist())
        return ViewSelection(views, self._matrix.shape[0], self._matrix.shape[1], uncovered)

    def select_views(
        self,
        visibility: VisibilityInput,
        *,
        confidences: VisibilityInput | None = None,
        object_centers_xy: ArrayLike | None = None,
        agent_xy: ArrayLike | None = None,
        embeddings: CropEmbeddings | None = None,
    ) -> ViewSelection:
        """:class:`ViewSelector` entry point: :meth:`update`, then :attr:`selection`.

        Confidences, object centres and the agent position are not used by this view layer.
        """
        self.update(visibility, embeddings)
        return self.selection

    def to_state(self) -> ViewSelectorState:
        """The layer as plain data; :meth:`from_state` restores it exactly.

        Arrays: the visibility matrix (:func:`visibility_to_state`), ``merge_children``
        ``(n_merges, 2)`` cluster ids in merge order and ``cluster_views`` (view per cluster id,
        -1 when pruned). Every set is recomputed from these on load.
        """
        ids = {node: index for index, node in enumerate(self._nodes())}
        children = np.array([[ids[child] for child in node.children] for node in self._merges], dtype=np.int64).reshape(
            -1, 2
        )
        views = np.array([-1 if node.view is None else node.view for node in self._nodes()], dtype=np.int64)
        arrays = {**visibility_to_state(self._matrix), "merge_children": children, "cluster_views": views}
        return ViewSelectorState(arrays, state_header(_VIEW_LAYER_KIND, self._config, self._matrix.shape))

    @classmethod
    def from_state(cls, state: ViewSelectorState) -> IncrementalViewLayer:
        """Rebuild a layer from :meth:`to_state` output (or any object with the same ``arrays``
        and ``document``); raises :class:`FormatError` if it is malformed."""
        config, shape = parse_state_header(state, _VIEW_LAYER_KIND)
        layer = cls(config_from_dict(ViewLayerConfig, config))
        matrix = visibility_from_state(state.arrays, shape)
        try:
            children = np.asarray(state.arrays["merge_children"], dtype=np.int64)
            views = np.asarray(state.arrays["cluster_views"], dtype=np.int64)
        except KeyError as exc:
            raise FormatError(f"view-layer state lacks the array {exc}") from exc
        n_objects = shape[1]
        if children.ndim != 2 or children.shape[1] != 2 or views.shape != (n_objects + children.shape[0],):
            raise FormatError("view-layer state has malformed merge_children / cluster_views arrays")
        nodes = _leaf_nodes(matrix.tocsc(), range(n_objects))
        layer._leaves = list(nodes)
        for rank, (a, b) in enumerate(children.tolist()):
            if (
                not (0 <= a < n_objects + rank and 0 <= b < n_objects + rank)
                or a == b
                or nodes[a].parent is not None
                or nodes[b].parent is not None
            ):
                raise FormatError(f"view-layer state: merge {rank} has invalid children ({a}, {b})")
            merged = _merge(nodes[a], nodes[b])
            nodes.append(merged)
            layer._merges[merged] = None
        selected = [view for view in views.tolist() if view >= 0]
        if len(selected) != len(set(selected)):
            raise FormatError("view-layer state: a view represents two clusters")
        for node, view in zip(nodes, views.tolist(), strict=True):
            if view >= 0 and view not in node.views:
                raise FormatError(f"view-layer state: view {view} is not a candidate of its cluster")
            node.view = view if view >= 0 else None
        layer._matrix = matrix
        return layer

    def update(self, visibility: VisibilityInput, embeddings: CropEmbeddings | None = None) -> ViewLayerDelta:
        """Bring the layer up to date with the grown ``visibility`` (class docstring).

        Args:
            visibility: ``(n_views, n_objects)`` bool array or sparse matrix, at least as large
                as the previous one in both dimensions.
            embeddings: per-(view, object) crop embeddings; None uses indicator descriptors.
                The embeddings of a view are cached while its row of ``visibility`` does not
                change (a detection's crop is assumed fixed); changed rows are read again.

        Raises:
            FormatError: when the matrix shrank or an embedding is bad (the layer is then left
                as it was before the call).
        """
        matrix = visibility_matrix(visibility)
        if matrix.shape[0] < self._matrix.shape[0] or matrix.shape[1] < self._matrix.shape[1]:
            raise FormatError(f"visibility shrank from {self._matrix.shape} to {matrix.shape}; it may only grow")
        checkpoint = self.to_state()
        try:
            return self._update(matrix, embeddings)
        except FormatError:
            restored = IncrementalViewLayer.from_state(checkpoint)
            self._matrix, self._leaves, self._merges = restored._matrix, restored._leaves, restored._merges
            self._layer = self._crops = None
            raise

    def _update(self, matrix: sp.csr_array, embeddings: CropEmbeddings | None) -> ViewLayerDelta:
        old_views, old_objects = self._matrix.shape
        n_views, n_objects = matrix.shape
        previous = self._matrix.copy()
        previous.resize((n_views, n_objects))  # type: ignore[arg-type]  # scipy-stubs: resize(shape: Never), "unsafe"
        changed = cast(sp.csr_array, matrix != previous).tocoo()  # scipy-stubs lack the sparse __ne__
        touched = np.unique(changed.col[changed.col < old_objects]).tolist()
        csc = matrix.tocsc()
        previously_selected = frozenset(node.view for node in self._nodes() if node.view is not None)

        for obj, leaf in zip(touched, _leaf_nodes(csc, touched), strict=True):
            node = self._leaves[obj]
            node.seen_mask = node.view_mask = leaf.seen_mask
            node.views = leaf.views
        new_leaves = _leaf_nodes(csc, range(old_objects, n_objects))
        self._leaves.extend(new_leaves)

        released, fixed, dissolved = self._dissolve(touched)
        released.extend(new_leaves)
        units = sorted(released, key=lambda node: node.min_object) + fixed
        for unit in units:
            unit.parent = None
        in_units = set(units)
        for obj in np.unique(matrix[np.unique(changed.row)].indices).tolist():
            top = self._top(obj)
            if top not in in_units:
                in_units.add(top)
                units.append(top)

        merges = _agglomerate(units, _unit_pairs(csc, units))
        for node in merges:
            self._merges[node] = None
        if embeddings is None:
            self._crops = None
        elif self._crops is None:
            self._crops = _CropTable(embeddings)
        else:
            self._crops.rebind(embeddings, np.unique(changed.row).tolist())
        reassigned = self._assign(matrix, merges, units, previously_selected)

        self._matrix = matrix
        self._layer = None
        now_selected = frozenset(node.view for node in self._nodes() if node.view is not None)
        ids = {node: index for index, node in enumerate(self._nodes())}
        return ViewLayerDelta(
            added_views=tuple(sorted(now_selected - previously_selected)),
            removed_views=tuple(sorted(previously_selected - now_selected)),
            changed_clusters=tuple(sorted(ids[node] for node in reassigned)),
            n_dissolved_clusters=dissolved,
            n_units=len(units),
        )

    def _nodes(self) -> Iterable[_Node]:
        """Every cluster in id order (leaves, then merges in merge order)."""
        yield from self._leaves
        yield from self._merges

    def _top(self, obj: int) -> _Node:
        node = self._leaves[obj]
        while node.parent is not None:
            node = node.parent
        return node

    def _dissolve(self, touched: Sequence[int]) -> tuple[list[_Node], list[_Node], int]:
        """Remove the touched sub-hierarchy; return (released leaves, fixed units, #dissolved)."""
        touched_set = set(touched)
        on_path: set[_Node] = set()
        for obj in touched:
            node = self._leaves[obj].parent
            while node is not None and node not in on_path:
                on_path.add(node)
                node = node.parent
        released = [self._leaves[obj] for obj in touched]
        fixed: list[_Node] = []
        dissolved = list(on_path)
        stack = [child for node in on_path for child in node.children if child not in on_path]
        while stack:
            node = stack.pop()
            if not node.children:
                if node.min_object not in touched_set:
                    released.append(node)
            elif node.height >= self._config.fixed_height:
                fixed.append(node)
            else:
                dissolved.append(node)
                stack.extend(node.children)
        for node in dissolved:
            del self._merges[node]
        for leaf in released:
            leaf.view = None
        fixed.sort(key=lambda node: node.min_object)
        return released, fixed, len(dissolved)

    def _assign(
        self,
        matrix: sp.csr_array,
        merges: list[_Node],
        units: list[_Node],
        previously_selected: frozenset[int],
    ) -> list[_Node]:
        """Step 4 of the class docstring; returns the clusters that were (re)assigned."""
        held = {node.view: node for node in self._nodes() if node.view is not None}
        object_masks = [leaf.seen_mask for leaf in self._leaves]
        assigner = _ViewAssigner(
            matrix, object_masks, self._crops, self._config.similarity_threshold, previously_selected
        )
        removed_mask = _mask(np.fromiter(previously_selected - held.keys(), dtype=np.int64))
        fresh = set(merges)
        fresh.update(node for node in units if not node.children)
        robbed: set[_Node] = set()
        reassigned = []
        for node in [*reversed(self._merges), *self._leaves]:
            if node.view is not None and held.get(node.view) is node:
                del held[node.view]
                assigner.take(node.view)
                continue
            if node not in fresh and node not in robbed and not node.seen_mask & removed_mask:
                continue
            node.view = assigner.choose(node.objects, node.views, () if node in fresh else held)
            reassigned.append(node)
            if node.view is not None:
                holder = held.pop(node.view, None)
                if holder is not None:
                    robbed.add(holder)
                removed_mask &= ~(1 << node.view)
        return reassigned
