"""What the agent needs of a retriever and of its result, whatever the method (DESIGN §5).

ObsGraph's hierarchical retrieval (:class:`~obsgraph.retrieval.hierarchical.HierarchicalRetriever`)
and 3D-Mem's prefilter (:class:`~obsgraph.retrieval.baselines.ThreeDMemRetriever`) both satisfy
:class:`Retriever`; their results both satisfy :class:`RetrievalResult`. The agent loop, the
option set and the traces read a result only through this protocol, so a new retrieval method is
a class with a ``retrieve`` method and one line in the agent's registry
(:data:`obsgraph.agent.loop.RETRIEVERS`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

from obsgraph.core.ids import NodeId
from obsgraph.graph.scene_graph import SceneGraph
from obsgraph.reasoning.reasoner import Evidence, Task

__all__ = ["RetrievalResult", "Retriever"]


@runtime_checkable
class RetrievalResult(Protocol):
    """What one retrieval kept for a task.

    Attributes:
        rooms: the kept rooms, most relevant first (empty for a memory without rooms).
        classes: the kept object classes, most relevant first.
        views: the kept views (or snapshots).
        objects: the kept objects.
        trace: the queries asked (:class:`~obsgraph.reasoning.reasoner.QueryTrace`) and notes
            (entries with a ``text``), in order.
    """

    @property
    def rooms(self) -> tuple[NodeId, ...]: ...

    @property
    def classes(self) -> tuple[str, ...]: ...

    @property
    def views(self) -> tuple[NodeId, ...]: ...

    @property
    def objects(self) -> tuple[NodeId, ...]: ...

    @property
    def trace(self) -> Sequence[Any]: ...

    @property
    def is_empty(self) -> bool:
        """Whether nothing was kept (the agent then explores without evidence)."""
        ...

    def evidence(self, graph: SceneGraph, include_crops: bool = True) -> Evidence:
        """What the reasoner is shown: the kept views' images and objects, and their crops
        unless ``include_crops`` is False."""
        ...


@runtime_checkable
class Retriever(Protocol):
    """Selects, for a task, what the scene graph holds that the reasoner should see."""

    def retrieve(self, task: Task, graph: SceneGraph) -> RetrievalResult:
        """The retrieval of ``task`` over ``graph``."""
        ...
