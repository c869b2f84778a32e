"""3D-Mem's memory snapshots as an alternative view layer (the 3D-Mem baseline, ablation R2).

3D-Mem (``../shared/reference/3dmem.md`` §1.4) keeps a subset of the frames, the *snapshots*,
and assigns every object to exactly one of them. Each step:

1. the *targets* are the new objects plus every object whose centre is within
   :attr:`SnapshotConfig.target_radius_m` (3D-Mem: ``obj_include_dist + 0.5 = 4 m``) of the
   agent in the x–y plane;
2. every snapshot whose cluster holds a target is dissolved and its objects join the targets;
   untouched snapshots are kept as they are;
3. the targets are re-clustered top-down: starting from one cluster of all targets, the largest
   unassigned cluster is taken first (ties: the one created first). Its candidate frames are
   those that detected *all* of its objects; they are sorted by (−number of objects detected in
   the frame, −sum of the detection confidences of the cluster's objects, frame index), and the
   first candidate already chosen as a snapshot in this round is taken, else the top one. The
   cluster joins that frame's snapshot (a frame chosen twice, or a kept snapshot's frame, holds
   the union). If no frame detected them all, the cluster is split in two by
   ``KMeans(n_clusters=2, n_init=10, random_state=66)`` on the objects' (x, y) centres (a
   two-object cluster is split 1/1) and both halves go back to the queue.

Objects are taken in ascending index order (3D-Mem iterates a Python set). Two guards keep the
invariant — every eligible object is in exactly one snapshot and detected in its frame — where
3D-Mem would assert: eligible objects not in any snapshot join the targets, and a snapshot whose
frame no longer detects one of its objects (re-association by the object layer) is dissolved. A
cluster of three or more objects at one position, which 2-means cannot split, is halved in index
order. Objects detected fewer than :attr:`SnapshotConfig.min_detections` times are not eligible.

:class:`SnapshotMemory` implements :class:`obsgraph.graph.views.ViewSelector`, so the scene
graph can use it in place of :class:`obsgraph.graph.views.IncrementalViewLayer`.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from obsgraph.core.checks import check_int, check_real
from obsgraph.core.config import config_from_dict
from obsgraph.core.errors import FormatError
from obsgraph.graph.views import (
    CropEmbeddings,
    SelectedView,
    ViewSelection,
    ViewSelectorState,
    VisibilityInput,
    parse_state_header,
    state_header,
    visibility_from_state,
    visibility_matrix,
    visibility_to_state,
)

__all__ = ["Snapshot", "SnapshotConfig", "SnapshotDelta", "SnapshotMemory"]


@dataclass(frozen=True, slots=True)
class SnapshotConfig:
    """Knobs of 3D-Mem's snapshot memory (defaults from its configs).

    Attributes:
        target_radius_m: objects whose x–y centre is within this distance of the agent are
            re-clustered each step (3D-Mem: ``obj_include_dist`` 3.5 m + 0.5 m).
        min_detections: objects detected in fewer frames get no snapshot (3D-Mem: 1).
        kmeans_n_init: k-means restarts of each split (3D-Mem: 10).
        kmeans_seed: k-means ``random_state`` (3D-Mem: 66).
    """

    target_radius_m: float = 4.0
    min_detections: int = 1
    kmeans_n_init: int = 10
    kmeans_seed: int = 66

    def __post_init__(self) -> None:
        check_real("SnapshotConfig", "target_radius_m", self.target_radius_m, low=0)
        for name in ("min_detections", "kmeans_n_init"):
            check_int("SnapshotConfig", name, getattr(self, name), at_least=1)


@dataclass(frozen=True, slots=True)
class Snapshot:
    """One memory snapshot: a frame and the objects assigned to it.

    Attributes:
        frame: frame (view) index, a row of the visibility matrix.
        cluster: the objects it represents; each is detected in ``frame``.
    """

    frame: int
    cluster: frozenset[int]


@dataclass(frozen=True, slots=True)
class SnapshotDelta:
    """What one :meth:`SnapshotMemory.update` changed.

    Attributes:
        targets: the objects that were re-clustered.
        dissolved_frames: frames whose snapshot was dissolved, ascending.
        added_frames: frames that are snapshots now but were not before, ascending.
        removed_frames: frames that were snapshots before but are not now, ascending.
    """

    targets: frozenset[int]
    dissolved_frames: tuple[int, ...]
    added_frames: tuple[int, ...]
    removed_frames: tuple[int, ...]


_SNAPSHOTS_KIND = "3dmem-snapshots"


class SnapshotMemory:
    """3D-Mem's snapshot memory, updated step by step (module docstring)."""

    def __init__(self, config: SnapshotConfig = SnapshotConfig()) -> None:
        self._config = config
        self._matrix = sp.csr_array((0, 0), dtype=np.bool_)
        self._clusters: dict[int, frozenset[int]] = {}

    @property
    def config(self) -> SnapshotConfig:
        """The configuration."""
        return self._config

    @property
    def snapshots(self) -> tuple[Snapshot, ...]:
        """The current snapshots, ascending by frame."""
        return tuple(Snapshot(frame, cluster) for frame, cluster in sorted(self._clusters.items()))

    @property
    def selection(self) -> ViewSelection:
        """The snapshots as a :class:`ViewSelection` (snapshot frames and their clusters)."""
        indptr, indices = self._matrix.indptr, self._matrix.indices
        views = tuple(
            SelectedView(frame, cluster, frozenset(indices[indptr[frame] : indptr[frame + 1]].tolist()))
            for frame, cluster in sorted(self._clusters.items())
        )
        shown = np.zeros(self._matrix.shape[1], dtype=bool)
        shown[self._matrix[np.array(sorted(self._clusters), dtype=np.int64)].indices] = True
        return ViewSelection(
            views, self._matrix.shape[0], self._matrix.shape[1], frozenset(np.flatnonzero(~shown).tolist())
        )

    def to_state(self) -> ViewSelectorState:
        """The memory as plain data; :meth:`from_state` restores it exactly.

        Arrays: the visibility matrix (:func:`~obsgraph.graph.views.visibility_to_state`) and
        ``snapshot_of_object`` (the frame of each object's snapshot, -1 for none).
        """
        snapshot_of_object = np.full(self._matrix.shape[1], -1, dtype=np.int64)
        for frame, cluster in self._clusters.items():
            snapshot_of_object[sorted(cluster)] = frame
        arrays = {**visibility_to_state(self._matrix), "snapshot_of_object": snapshot_of_object}
        return ViewSelectorState(arrays, state_header(_SNAPSHOTS_KIND, self._config, self._matrix.shape))

    @classmethod
    def from_state(cls, state: ViewSelectorState) -> SnapshotMemory:
        """Rebuild a memory from :meth:`to_state` output (or any object with the same ``arrays``
        and ``document``); raises :class:`FormatError` if it is malformed."""
        config, shape = parse_state_header(state, _SNAPSHOTS_KIND)
        memory = cls(config_from_dict(SnapshotConfig, config))
        matrix = visibility_from_state(state.arrays, shape)
        if "snapshot_of_object" not in state.arrays:
            raise FormatError("snapshot state lacks the array 'snapshot_of_object'")
        frames = np.asarray(state.arrays["snapshot_of_object"], dtype=np.int64)
        if frames.shape != (shape[1],) or np.any((frames < -1) | (frames >= shape[0])):
            raise FormatError("snapshot state has a malformed snapshot_of_object array")
        for obj, frame in enumerate(frames.tolist()):
            if frame >= 0:
                if not matrix[frame, obj]:
                    raise FormatError(f"snapshot state: object {obj} is not detected in its frame {frame}")
                memory._clusters[frame] = memory._clusters.get(frame, frozenset()) | {obj}
        memory._matrix = matrix
        return memory

    def select_views(
        self,
        visibility: VisibilityInput,
        *,
        confidences: VisibilityInput | None = None,
        object_centers_xy: ArrayLike | None = None,
        agent_xy: ArrayLike | None = None,
        embeddings: CropEmbeddings | None = None,
    ) -> ViewSelection:
        """:class:`obsgraph.graph.views.ViewSelector` entry point: :meth:`update`, then
        :attr:`selection`. Embeddings are not used by 3D-Mem's selection.

        Raises:
            FormatError: when the object centres or the agent position are missing or bad.
        """
        if object_centers_xy is None or agent_xy is None:
            raise FormatError("SnapshotMemory needs object_centers_xy and agent_xy")
        self.update(visibility, object_centers_xy=object_centers_xy, agent_xy=agent_xy, confidences=confidences)
        return self.selection

    def update(
        self,
        visibility: VisibilityInput,
        *,
        object_centers_xy: ArrayLike,
        agent_xy: ArrayLike,
        confidences: VisibilityInput | None = None,
    ) -> SnapshotDelta:
        """Dissolve the touched snapshots and re-cluster their objects with the targets.

        Args:
            visibility: ``(n_frames, n_objects)`` detections so far (bool array or sparse);
                it may only grow (new rows = new frames, new columns = new objects).
            object_centers_xy: ``(n_objects, 2)`` object centres in the world x–y plane, metres.
            agent_xy: ``(2,)`` agent position in the world x–y plane, metres.
            confidences: detection confidences, same shape (dense or sparse); only entries of
                detected pairs are read. None counts every detection as 1.

        Raises:
            FormatError: for inputs of the wrong shape or values.
        """
        matrix = visibility_matrix(visibility)
        n_frames, n_objects = matrix.shape
        old_frames, old_objects = self._matrix.shape
        if n_frames < old_frames or n_objects < old_objects:
            raise FormatError(f"visibility shrank from {self._matrix.shape} to {matrix.shape}; it may only grow")
        centers = np.asarray(object_centers_xy, dtype=np.float64)
        agent = np.asarray(agent_xy, dtype=np.float64)
        if centers.shape != (n_objects, 2) or not np.all(np.isfinite(centers)):
            raise FormatError(f"object_centers_xy must be finite ({n_objects}, 2), got shape {centers.shape}")
        if agent.shape != (2,) or not np.all(np.isfinite(agent)):
            raise FormatError(f"agent_xy must be a finite (2,) position, got shape {agent.shape}")
        weights = self._confidences(matrix, confidences)
        csc = matrix.tocsc()

        eligible = np.diff(csc.indptr) >= self._config.min_detections
        near = np.linalg.norm(centers - agent, axis=1) <= self._config.target_radius_m
        targets = set(np.flatnonzero(eligible & near).tolist())
        targets.update(obj for obj in range(old_objects, n_objects) if eligible[obj])
        assigned = {obj for cluster in self._clusters.values() for obj in cluster}
        targets.update(obj for obj in np.flatnonzero(eligible).tolist() if obj not in assigned)

        previous = frozenset(self._clusters)
        touching = frozenset(targets)
        dissolved = []
        for frame, cluster in list(self._clusters.items()):
            row = set(matrix.indices[matrix.indptr[frame] : matrix.indptr[frame + 1]].tolist())
            if cluster & touching or not cluster <= row or not all(eligible[obj] for obj in cluster):
                dissolved.append(frame)
                targets.update(obj for obj in cluster if eligible[obj])
                del self._clusters[frame]
        for frame, cluster in self._cluster_round(sorted(targets), matrix, csc, weights, centers).items():
            self._clusters[frame] = self._clusters.get(frame, frozenset()) | cluster
        self._matrix = matrix
        now = frozenset(self._clusters)
        return SnapshotDelta(
            targets=frozenset(targets),
            dissolved_frames=tuple(sorted(dissolved)),
            added_frames=tuple(sorted(now - previous)),
            removed_frames=tuple(sorted(previous - now)),
        )

    @staticmethod
    def _confidences(matrix: sp.csr_array, confidences: VisibilityInput | None) -> sp.csr_array:
        """Confidences on the detected entries only (1 for every detection when None)."""
        pattern = matrix.astype(np.float64)
        if confidences is None:
            return pattern
        if not sp.issparse(confidences):
            values = sp.csr_array(np.asarray(confidences), dtype=np.float64)
        else:
            values = sp.csr_array(confidences, dtype=np.float64)  # type: ignore[arg-type]  # stubs: _spbase only
        if values.shape != matrix.shape:
            raise FormatError(f"confidences must have shape {matrix.shape}, got {values.shape}")
        if not np.all(np.isfinite(values.data)) or np.any(values.data < 0):
            raise FormatError("confidences must be finite and non-negative")
        return sp.csr_array(pattern.multiply(values))

    def _cluster_round(
        self,
        targets: list[int],
        matrix: sp.csr_array,
        csc: sp.csc_array,
        weights: sp.csr_array,
        centers: NDArray[np.float64],
    ) -> dict[int, frozenset[int]]:
        """One round of 3D-Mem's top-down snapshot clustering of ``targets``."""
        chosen: dict[int, frozenset[int]] = {}
        if not targets:
            return chosen
        frame_sizes = np.diff(matrix.indptr)
        weights_csc = weights.tocsc()
        created = 0
        queue = [(-len(targets), created, np.asarray(targets, dtype=np.int64))]
        while queue:
            _, _, objects = heapq.heappop(queue)
            frame = self._select_frame(objects, csc, weights_csc, frame_sizes, chosen)
            if frame is not None:
                chosen[frame] = chosen.get(frame, frozenset()) | frozenset(objects.tolist())
                continue
            for half in self._split(objects, centers):
                created += 1
                heapq.heappush(queue, (-half.size, created, half))
        return chosen

    @staticmethod
    def _select_frame(
        objects: NDArray[np.int64],
        csc: sp.csc_array,
        weights_csc: sp.csc_array,
        frame_sizes: NDArray[np.int64],
        chosen: dict[int, frozenset[int]],
    ) -> int | None:
        """3D-Mem's ``select_frame``: the frame for a cluster, or None if none saw it whole."""
        counts = np.asarray(csc[:, objects].sum(axis=1)).ravel()
        candidates = np.flatnonzero(counts == objects.size)
        if candidates.size == 0:
            return None
        confidence = np.asarray(weights_csc[:, objects].sum(axis=1)).ravel()[candidates]
        order = candidates[np.lexsort((candidates, -confidence, -frame_sizes[candidates]))]
        for frame in order.tolist():
            if frame in chosen:
                return int(frame)
        return int(order[0])

    def _split(
        self, objects: NDArray[np.int64], centers: NDArray[np.float64]
    ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Two halves of a cluster: 1/1 for two objects, else 2-means on the x–y centres."""
        if objects.size == 2:
            return objects[:1], objects[1:]
        points = centers[objects]
        if np.unique(points, axis=0).shape[0] < 2:
            middle = objects.size // 2
            return objects[:middle], objects[middle:]
        # Imported here: scikit-learn pulls in joblib and its dependencies, ``import obsgraph`` stays light.
        from sklearn.cluster import KMeans
        from threadpoolctl import threadpool_limits

        kmeans = KMeans(n_clusters=2, n_init=self._config.kmeans_n_init, random_state=self._config.kmeans_seed)
        with threadpool_limits(limits=1):  # a handful of points: threads only add overhead
            labels = kmeans.fit_predict(points)
        return objects[labels == 0], objects[labels == 1]
