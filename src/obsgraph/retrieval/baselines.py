"""Retrieval of the baselines and ablations (paper §4, DESIGN §1.6: configurations, not copies).

- :class:`ThreeDMemRetriever`: 3D-Mem's prefilter (``../shared/reference/3dmem.md`` §1.6). The
  candidate classes are the sorted distinct labels of the objects in the memory snapshots'
  clusters (each view's :attr:`~obsgraph.graph.scene_graph.ViewNode.represented_object_ids`;
  with :class:`~obsgraph.graph.snapshots.SnapshotMemory` as the view selector every object is in
  exactly one cluster, so these are all classes in memory). One ``prefilter_classes`` query keeps
  at most :attr:`ThreeDMemRetrievalConfig.top_k_classes` (3D-Mem: 10) of them; the snapshots whose
  cluster holds an object of a kept class stay, each with the cluster objects of the kept classes
  (3D-Mem shows a snapshot with the intersection of its classes and the kept ones, and for
  GOAT-Bench the crops of those objects). Frontiers are never filtered, and the choice among
  snapshots and frontiers (``choose_snapshot``) belongs to the agent, not to retrieval.
- Ablations of ObsGraph's retrieval are :class:`~obsgraph.retrieval.hierarchical.RetrievalConfig`
  presets: :data:`VIEW_LAYER_ONLY` (R1: no hierarchy, the view layer only) and :data:`NO_CROPS`
  (R3: no instance layer).
- :func:`uniform_frames`: the multi-frame baseline's evenly spaced frames (OpenEQA's
  ``np.round(np.linspace(0, n - 1, k))``). The blind baseline needs no retrieval.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeAlias

import numpy as np

from obsgraph.core.checks import check_int, is_integer
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.ids import Layer, NodeId
from obsgraph.graph.scene_graph import SceneGraph
from obsgraph.reasoning.reasoner import (
    ClassCandidates,
    Evidence,
    QueryTrace,
    Task,
    ThreeDMemReasoner,
    filter_selection,
    normalise_label,
)
from obsgraph.retrieval.hierarchical import RetrievalConfig, RetrievalNote, object_evidence, view_evidence

__all__ = [
    "NO_CROPS",
    "VIEW_LAYER_ONLY",
    "SnapshotRetrieval",
    "SnapshotTraceEntry",
    "ThreeDMemRetrievalConfig",
    "ThreeDMemRetriever",
    "uniform_frames",
]

#: Ablation R1: remove the hierarchy and keep only the view layer (no room query).
VIEW_LAYER_ONLY = RetrievalConfig(use_rooms=False)
#: Ablation R3: remove the instance layer (no object query, no crops in the evidence).
NO_CROPS = RetrievalConfig(include_crops=False)

#: One entry of a :class:`SnapshotRetrieval` trace: the prefilter reply's trace or a note.
SnapshotTraceEntry: TypeAlias = QueryTrace | RetrievalNote


@dataclass(frozen=True, slots=True)
class ThreeDMemRetrievalConfig:
    """Settings of :class:`ThreeDMemRetriever`.

    Attributes:
        top_k_classes: most classes the prefilter keeps (3D-Mem's ``top_k_categories``: 10).
    """

    top_k_classes: int = 10

    def __post_init__(self) -> None:
        check_int("ThreeDMemRetrievalConfig", "top_k_classes", self.top_k_classes, at_least=1)


@dataclass(frozen=True, slots=True)
class SnapshotRetrieval:
    """What 3D-Mem's prefilter kept: the input of its snapshot-or-frontier choice.

    Attributes:
        classes: the kept classes, most helpful first, spelled as in the graph.
        views: the kept snapshots (view ids), ascending.
        snapshot_objects: per kept snapshot (same order), its cluster objects of the kept
            classes, ascending; never empty.
        trace: the prefilter reply's trace and the retriever's notes.
        n_llm_calls: reasoner queries asked (0 or 1).
    """

    classes: tuple[str, ...] = ()
    views: tuple[NodeId, ...] = ()
    snapshot_objects: tuple[tuple[NodeId, ...], ...] = ()
    trace: tuple[SnapshotTraceEntry, ...] = ()
    n_llm_calls: int = 0

    def __post_init__(self) -> None:
        if not all(isinstance(v, NodeId) and v.layer is Layer.VIEW for v in self.views):
            raise FormatError(f"SnapshotRetrieval.views must be view ids, got {self.views!r}")
        if len(self.snapshot_objects) != len(self.views):
            raise FormatError(f"{len(self.snapshot_objects)} object lists for {len(self.views)} snapshots")
        for view, objects in zip(self.views, self.snapshot_objects):
            if not objects or not all(isinstance(o, NodeId) and o.layer is Layer.OBJECT for o in objects):
                raise FormatError(f"snapshot {view} needs a non-empty tuple of object ids, got {objects!r}")
        if not is_integer(self.n_llm_calls) or self.n_llm_calls < 0:
            raise FormatError(f"SnapshotRetrieval.n_llm_calls must be a non-negative integer, got {self.n_llm_calls!r}")

    @property
    def rooms(self) -> tuple[NodeId, ...]:
        """No rooms: 3D-Mem's memory has none (:class:`~obsgraph.retrieval.base.RetrievalResult`)."""
        return ()

    @property
    def objects(self) -> tuple[NodeId, ...]:
        """Every kept snapshot's kept objects, snapshot by snapshot."""
        return tuple(o for objects in self.snapshot_objects for o in objects)

    @property
    def is_empty(self) -> bool:
        """Whether no snapshot was kept."""
        return not self.views

    def evidence(self, graph: SceneGraph, include_crops: bool = True) -> Evidence:
        """The kept snapshots as reasoning :class:`Evidence`: each view with its image and only its
        kept objects (labels and ids, as 3D-Mem lists them), and those objects' crops unless
        ``include_crops`` is False — the ``snapshots`` and ``objects`` of ``choose_snapshot``.

        Raises:
            NodeNotFound: an id is not in ``graph``.
        """
        return Evidence(
            views=tuple(view_evidence(graph, v, objects) for v, objects in zip(self.views, self.snapshot_objects)),
            objects=tuple(object_evidence(graph, o, include_crops) for o in self.objects),
        )


class ThreeDMemRetriever:
    """3D-Mem's prefilter-then-keep retrieval over the snapshot view layer (module docstring).

    Args:
        reasoner: answers the prefilter query.
        config: settings (:class:`ThreeDMemRetrievalConfig`).

    Raises:
        ConfigError: ``config`` is not a :class:`ThreeDMemRetrievalConfig`.
    """

    def __init__(
        self, reasoner: ThreeDMemReasoner, config: ThreeDMemRetrievalConfig = ThreeDMemRetrievalConfig()
    ) -> None:
        if not isinstance(config, ThreeDMemRetrievalConfig):
            raise ConfigError(f"config must be a ThreeDMemRetrievalConfig, got {type(config).__name__}")
        self._reasoner = reasoner
        self._config = config

    @property
    def config(self) -> ThreeDMemRetrievalConfig:
        """The settings."""
        return self._config

    def __repr__(self) -> str:
        return f"ThreeDMemRetriever({self._reasoner!r}, {self._config!r})"

    def retrieve(self, task: Task, graph: SceneGraph) -> SnapshotRetrieval:
        """Prefilter the classes of the snapshot clusters for ``task`` and keep the snapshots
        holding a kept class (one reasoner query; none when memory holds no object)."""
        spelling: dict[str, str] = {}
        for label in sorted(
            {graph.get_object(o).label for view in graph.views.values() for o in view.represented_object_ids}
        ):
            spelling.setdefault(normalise_label(label), label)
        if not spelling:
            return SnapshotRetrieval(trace=(RetrievalNote("no objects in the snapshots: the prefilter was not asked"),))
        k = self._config.top_k_classes
        candidates = ClassCandidates(tuple(spelling.values()))
        reply = self._reasoner.prefilter_classes(task, candidates, k=k)
        trace: list[SnapshotTraceEntry] = [] if reply.trace is None else [reply.trace]
        classes, violations = filter_selection(reply.classes, candidates.classes, k, normalise_label, "classes")
        trace.extend(RetrievalNote(f"retriever: {v}") for v in violations)
        kept = {normalise_label(c) for c in classes}
        views, snapshot_objects = [], []
        for view in graph.views.values():
            objects = tuple(
                o for o in view.represented_object_ids if normalise_label(graph.get_object(o).label) in kept
            )
            if objects:
                views.append(view.id)
                snapshot_objects.append(objects)
        return SnapshotRetrieval(classes, tuple(views), tuple(snapshot_objects), tuple(trace), 1)


def uniform_frames(n_frames: int, k: int) -> tuple[int, ...]:
    """Positions of ``k`` evenly spaced frames among ``n_frames`` (the multi-frame baseline).

    As OpenEQA's baselines: ``np.round(np.linspace(0, n_frames - 1, k))``, first and last frame
    included, distinct and ascending (all frames when ``k >= n_frames``; none when there are no
    frames). The positions index the episode's frame list (e.g. :attr:`SceneGraph.frame_indices`).

    >>> uniform_frames(10, 4)
    (0, 3, 6, 9)

    Raises:
        ConfigError: ``n_frames`` is negative or ``k`` is not a positive integer.
    """
    if not is_integer(n_frames) or n_frames < 0:
        raise ConfigError(f"n_frames must be a non-negative integer, got {n_frames!r}")
    if not is_integer(k) or k < 1:
        raise ConfigError(f"k must be a positive integer, got {k!r}")
    if n_frames == 0:
        return ()
    return tuple(np.unique(np.round(np.linspace(0, n_frames - 1, k)).astype(np.int64)).tolist())
