"""Hierarchical coarse-to-fine retrieval over the scene graph (paper §3.2, DESIGN §5).

:class:`HierarchicalRetriever` asks a :class:`~obsgraph.reasoning.reasoner.Reasoner` at most three
queries per retrieval, each selecting at most ``k`` entries, the candidates of each layer
restricted to the nodes connected to the previous layer's selection:

1. **Rooms.** Every room of the graph is a candidate, described by its type (``"unknown"`` while
   no evidence typed it) and the sorted classes of the objects assigned to it
   (``select_rooms``, ≤ :attr:`RetrievalConfig.k_rooms`). The candidate views are then the views
   assigned to the selected rooms (:meth:`SceneGraph.views_of_room`), ascending.
   *Fallback:* when the graph has no rooms yet, when the query selects none, or when the selected
   rooms have no views, the candidate views are all views of the view layer; a
   :class:`RetrievalNote` in the trace says which case happened. A graph without rooms costs no
   room query, so a retrieval never makes more than three calls.
2. **Views, two stages.** (a) The candidate classes are the labels of the objects the candidate
   views see, sorted alphabetically (labels that differ only in case or spacing count once); the
   reasoner picks the task-relevant ones (``select_classes``, ≤ :attr:`RetrievalConfig.k_classes`).
   (b) :func:`greedy_class_cover` picks the fewest candidate views covering those classes: each
   step takes the view that sees the most still-uncovered relevant classes (ties: the view that
   shows the newly covered objects best, :func:`visibility_score`, then the lower view id), until every relevant class is
   covered, no view adds one, or :attr:`RetrievalConfig.k_views` views are chosen. When the
   candidate views came from selected rooms, a class is covered *per selected room*: the cover
   wants the relevant classes of each selected room (an object's room is its room assignment), so
   "the bathtub in bathroom 2" gets a view of each bathroom's bathtub instead of one of either,
   and the room that the question means is among the evidence. Then, while fewer than ``k``
   views are picked, views of relevant *instances* that no picked view shows are added (the
   third of three nightstands, the one black picture among several), since the object query
   only sees objects of the picked views. Each pick is a :class:`CoverStep` of the trace.
   (DESIGN §5 asks only for the fewest views covering the classes; the room split and the
   instance phase are this module's additions, measured on EM-EQA's development houses.)
3. **Objects.** The candidates are the objects of the relevant classes that the selected views
   see, ascending; when the candidate views came from selected rooms, objects assigned to a room
   outside that selection are left out (unassigned objects stay). Each is given with its best
   crop; the reasoner keeps those whose focused crop matters (``select_objects``,
   ≤ :attr:`RetrievalConfig.k_objects`).

A query whose candidate list would be empty is not asked. Every reply is filtered again with
:func:`~obsgraph.reasoning.reasoner.filter_selection` (known candidates only, no repeats, at most
``k``), whatever the reasoner; what was dropped is noted in the trace.

Ablations are configurations (DESIGN §1.6): ``use_rooms=False`` is R1 (view layer only: no room
query, the classes of all views, the cover, the objects: two calls), ``include_crops=False`` is R3
(no instance layer: the object query is not asked and the evidence has no object crops).

The output, a :class:`Retrieval`, is the interface to termination, exploration and answering;
:meth:`Retrieval.evidence` turns it into the reasoning layer's
:class:`~obsgraph.reasoning.reasoner.Evidence`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TypeAlias

import numpy as np
from numpy.typing import NDArray

from obsgraph.core.checks import check_int, is_integer
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.geometry import project
from obsgraph.core.ids import Layer, NodeId
from obsgraph.graph.scene_graph import ObjectNode, SceneGraph, ViewNode
from obsgraph.reasoning.reasoner import (
    ClassCandidates,
    Evidence,
    ObjectCandidate,
    QueryTrace,
    Reasoner,
    RoomCandidate,
    Task,
    ViewEvidence,
    check_selection_size,
    filter_selection,
    normalise_id,
    normalise_label,
)

__all__ = [
    "UNKNOWN_ROOM_TYPE",
    "CoverStep",
    "HierarchicalRetriever",
    "Retrieval",
    "RetrievalConfig",
    "RetrievalNote",
    "TraceEntry",
    "greedy_class_cover",
    "object_evidence",
    "visibility_score",
    "room_candidate",
    "view_evidence",
]

#: How a room without a type (no evidence located in it yet) is described to the reasoner.
UNKNOWN_ROOM_TYPE = "unknown"


# --- configuration -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class RetrievalConfig:
    """Settings of :class:`HierarchicalRetriever`.

    Attributes:
        k_rooms: most rooms the room query selects.
        k_classes: most task-relevant classes the class query selects.
        k_views: most views the greedy class cover picks.
        k_objects: most objects the object query selects.
        use_rooms: ask the room query and restrict the views to the selected rooms; False is
            ablation R1 (the view layer only: classes over all views).
        include_crops: ask the object query and put object crops in the evidence; False is
            ablation R3 (no instance layer).
    """

    k_rooms: int = 5
    k_classes: int = 5
    k_views: int = 5
    k_objects: int = 5
    use_rooms: bool = True
    include_crops: bool = True

    def __post_init__(self) -> None:
        for name in ("k_rooms", "k_classes", "k_views", "k_objects"):
            check_int("RetrievalConfig", name, getattr(self, name), at_least=1)
        for name in ("use_rooms", "include_crops"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"RetrievalConfig.{name} must be true or false, got {getattr(self, name)!r}")


# --- records -------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class CoverStep:
    """One pick of :func:`greedy_class_cover`.

    Attributes:
        view_id: the view picked.
        covered_classes: the relevant classes it newly covered, in the relevant classes' order
            (a class can be covered again by a later step in another room).
        covered_room_ids: per entry of ``covered_classes``, the selected room it was covered in,
            or None (the cover was not split by rooms, or the object has no room yet).
        visibility: how well the view shows what it newly covers (the classes: each one's
            best-shown object; the instances: each one), by :func:`visibility_score`, summed:
            the tie-break.
        new_object_ids: the relevant objects that no earlier pick showed, ascending (for a
            pick of the second phase, the instances it was picked for).
    """

    view_id: NodeId
    covered_classes: tuple[str, ...]
    covered_room_ids: tuple[NodeId | None, ...]
    visibility: float
    new_object_ids: tuple[NodeId, ...] = ()

    def __post_init__(self) -> None:
        if len(self.covered_room_ids) != len(self.covered_classes):
            raise FormatError(
                f"CoverStep {self.view_id}: {len(self.covered_classes)} classes but {len(self.covered_room_ids)} rooms"
            )


@dataclass(frozen=True, slots=True)
class RetrievalNote:
    """A decision of the retriever that no query made: a fallback, or ids dropped from a reply.

    Attributes:
        text: what happened, in a sentence (``"no rooms in the graph: ..."``).
    """

    text: str


#: One entry of a retrieval's trace: a reasoner reply's trace, a cover step or a note.
TraceEntry: TypeAlias = QueryTrace | CoverStep | RetrievalNote


def _check_node_ids(ids: tuple[NodeId, ...], layer: Layer, what: str) -> None:
    if not isinstance(ids, tuple) or not all(isinstance(i, NodeId) and i.layer is layer for i in ids):
        raise FormatError(f"Retrieval.{what} must be a tuple of {layer.name.lower()} ids, got {ids!r}")
    if len(set(ids)) != len(ids):
        raise FormatError(f"Retrieval.{what} must not repeat ids, got {[str(i) for i in ids]}")


@dataclass(frozen=True, slots=True)
class Retrieval:
    """What a retrieval found for a task (DESIGN §5).

    Attributes:
        rooms: the selected rooms, most relevant first.
        classes: the task-relevant object classes, most relevant first, spelled as in the graph.
        views: the views picked by the class cover, in selection order.
        objects: the objects whose crops matter, most useful first.
        trace: the reasoner replies' traces, the cover steps and the retriever's notes, in the
            order they happened.
        n_llm_calls: reasoner queries asked (at most three for :class:`HierarchicalRetriever`).
    """

    rooms: tuple[NodeId, ...] = ()
    classes: tuple[str, ...] = ()
    views: tuple[NodeId, ...] = ()
    objects: tuple[NodeId, ...] = ()
    trace: tuple[TraceEntry, ...] = ()
    n_llm_calls: int = 0

    def __post_init__(self) -> None:
        _check_node_ids(self.rooms, Layer.ROOM, "rooms")
        _check_node_ids(self.views, Layer.VIEW, "views")
        _check_node_ids(self.objects, Layer.OBJECT, "objects")
        if not isinstance(self.classes, tuple) or not all(isinstance(c, str) and c.strip() for c in self.classes):
            raise FormatError(f"Retrieval.classes must be a tuple of non-empty strings, got {self.classes!r}")
        if not is_integer(self.n_llm_calls) or self.n_llm_calls < 0:
            raise FormatError(f"Retrieval.n_llm_calls must be a non-negative integer, got {self.n_llm_calls!r}")

    @property
    def is_empty(self) -> bool:
        """Whether nothing to look at was retrieved (no view and no object)."""
        return not self.views and not self.objects

    @property
    def query_traces(self) -> tuple[QueryTrace, ...]:
        """The traces of the reasoner's replies, in query order."""
        return tuple(entry for entry in self.trace if isinstance(entry, QueryTrace))

    @property
    def cover_steps(self) -> tuple[CoverStep, ...]:
        """The picks of the class cover, in order."""
        return tuple(entry for entry in self.trace if isinstance(entry, CoverStep))

    @property
    def notes(self) -> tuple[str, ...]:
        """The retriever's notes (fallbacks, dropped ids), in order."""
        return tuple(entry.text for entry in self.trace if isinstance(entry, RetrievalNote))

    def evidence(self, graph: SceneGraph, include_crops: bool = True) -> Evidence:
        """The retrieved rooms, views (images, every object each shows, instance ids when the
        frame store kept them) and objects (best crops unless ``include_crops`` is False, their
        instance ids) as reasoning :class:`Evidence`, in this record's order.

        Raises:
            NodeNotFound: an id is not in ``graph`` (it is not the graph this was retrieved from).
        """
        return Evidence(
            views=tuple(view_evidence(graph, v) for v in self.views),
            objects=tuple(object_evidence(graph, o, include_crops) for o in self.objects),
            rooms=tuple(room_candidate(graph, r) for r in self.rooms),
        )


# --- graph -> reasoning records ------------------------------------------------------------------


def room_candidate(graph: SceneGraph, room: NodeId | str) -> RoomCandidate:
    """The room as the room query sees it: its id, its type (:data:`UNKNOWN_ROOM_TYPE` when
    untyped) and the sorted distinct classes of the objects assigned to it.

    Raises:
        NodeNotFound: ``room`` is not a room of ``graph``.
    """
    node = graph.get_room(room)
    classes = sorted({obj.label for obj in graph.objects_of_room(node.id)})
    return RoomCandidate(str(node.id), node.room_type or UNKNOWN_ROOM_TYPE, tuple(classes))


def view_evidence(graph: SceneGraph, view: NodeId | str, object_ids: Sequence[NodeId] | None = None) -> ViewEvidence:
    """A view as evidence: its decoded ``(H, W, 3)`` uint8 image (None when the frame store did
    not keep it), ground-truth instance ids when the frame has them, and the labels and ids of
    ``object_ids`` (default: every object the view sees), in that order.

    Raises:
        NodeNotFound: ``view`` or one of ``object_ids`` is not in ``graph``.
    """
    node = graph.get_view(view)
    shown = node.object_ids if object_ids is None else tuple(object_ids)
    labels = tuple(graph.get_object(o).label for o in shown)
    image = node.image
    return ViewEvidence(
        view_id=str(node.id),
        image=None if image is None else image.rgb,
        object_labels=labels,
        object_ids=tuple(str(o) for o in shown),
        instance_ids=None if image is None else image.instance_ids,
    )


def object_evidence(graph: SceneGraph, obj: NodeId | str, include_crop: bool = True) -> ObjectCandidate:
    """An object as evidence: its id, label and, when ``include_crop``, its best crop
    (``(h, w, 3)`` uint8) with the crop's instance ids when known.

    Raises:
        NodeNotFound: ``obj`` is not an object of ``graph``.
    """
    node = graph.get_object(obj)
    if not include_crop:
        return ObjectCandidate(str(node.id), node.label)
    return ObjectCandidate(
        str(node.id), node.label, crop=node.best_crop.pixels, crop_instance_ids=node.crop_instance_ids
    )


# --- the class cover -----------------------------------------------------------------------------


def visibility_score(view: ViewNode, obj: ObjectNode, max_points: int = 256) -> float:
    """How well ``view`` shows ``obj``, in ``[0, 1]``: the share of the image spanned by the pixel
    box of the object's points that project inside it, times the squared share of its points that
    do (a view cutting the object off at the border, which also cuts off what surrounds it, scores
    less than one showing it whole). Occlusion is not modelled. At most ``max_points`` evenly
    strided points are projected.

    Why this score: with the per-room cover on the development houses (``obsgraph bench em-eqa
    --seed 3000 --houses 5 --questions-per-house 12``, 60 questions), the full method scored 85.0
    with it, 81.7 with the box share alone and 78.3 preferring views that see more objects.
    """
    points = obj.points
    if len(points) == 0:
        return 0.0
    stride = max(1, len(points) // max_points)
    camera = view.intrinsics
    uv, in_front = project(view.world_T_cam.inverse().transform(points[::stride]), camera)
    inside = in_front & (uv[:, 0] >= 0) & (uv[:, 0] <= camera.width) & (uv[:, 1] >= 0) & (uv[:, 1] <= camera.height)
    if not inside.any():
        return 0.0
    span = uv[inside].max(axis=0) - uv[inside].min(axis=0)
    return float(span[0] * span[1] / (camera.width * camera.height)) * float(inside.mean()) ** 2


def greedy_class_cover(
    graph: SceneGraph,
    view_ids: Sequence[NodeId | str],
    classes: Sequence[str],
    k: int,
    rooms: Sequence[NodeId | str] | None = None,
) -> tuple[CoverStep, ...]:
    """The fewest of ``view_ids`` (greedily) whose objects cover ``classes`` (DESIGN §5, step 2),
    then, within the budget of ``k`` views, views of the relevant instances still unseen.

    The relevant objects are those of ``classes`` that the views see, less, with ``rooms`` (the
    selected rooms), those assigned to other rooms. *Classes first:* without ``rooms`` the things
    to cover are the classes; with ``rooms`` they are the pairs (room, class) of the relevant
    objects: a class is wanted in every selected room that has it, and objects without a room
    cover their class once for all of them. Each step picks the view covering the most
    still-uncovered things; ties go to the view showing those things best (the summed
    :func:`visibility_score` of each one's best-shown object), then to the lower view id; this
    phase ends when everything is covered or no view covers more. *Then instances:* while fewer
    than ``k`` views are picked, the view showing the most relevant objects that no picked view
    shows is added (same ties), until every relevant object is shown. Labels are compared in
    :func:`~obsgraph.reasoning.reasoner.normalise_label` form.

    >>> greedy_class_cover(SceneGraph(), [], ["sofa"], k=5)
    ()

    Raises:
        ConfigError: ``k`` is not a positive integer.
        NodeNotFound: a view or room id is not in ``graph``.
    """
    check_selection_size(k)
    relevant: dict[str, str] = {}
    for label in classes:
        relevant.setdefault(normalise_label(label), label)
    allowed_rooms = None if rooms is None else {graph.get_room(r).id for r in rooms}
    views = [graph.get_view(v) for v in sorted({graph.get_view(v).id for v in view_ids})]
    class_order = {key: j for j, key in enumerate(relevant)}
    # The relevant objects (class relevant, room allowed) each view sees, and how well.
    shows: dict[tuple[int, NodeId], float] = {}
    thing_of: dict[NodeId, tuple[int, NodeId | None]] = {}
    for row, view in enumerate(views):
        for obj in graph.objects_of_view(view.id):
            key = normalise_label(obj.label)
            if key not in class_order:
                continue
            if allowed_rooms is not None and obj.room_id is not None and obj.room_id not in allowed_rooms:
                continue
            thing_of[obj.id] = (class_order[key], obj.room_id if allowed_rooms is not None else None)
            shows[(row, obj.id)] = visibility_score(view, obj)
    if not shows:
        return ()
    objects = sorted(thing_of)
    things = sorted(set(thing_of.values()), key=lambda t: (t[0], -1 if t[1] is None else t[1].index))
    object_column = {o: j for j, o in enumerate(objects)}
    thing_column = {t: j for j, t in enumerate(things)}
    sees = np.zeros((len(views), len(objects)), dtype=bool)
    score = np.zeros((len(views), len(objects)))
    for (row, obj_id), value in shows.items():
        sees[row, object_column[obj_id]] = True
        score[row, object_column[obj_id]] = value
    thing_index = np.array([thing_column[thing_of[o]] for o in objects])
    covers = np.zeros((len(views), len(things)), dtype=bool)
    best_shown = np.zeros((len(views), len(things)))
    rows, cols = np.nonzero(sees)
    covers[rows, thing_index[cols]] = True
    np.maximum.at(best_shown, (rows, thing_index[cols]), score[rows, cols])
    uncovered = np.ones(len(things), dtype=bool)
    unseen = np.ones(len(objects), dtype=bool)
    spellings = list(relevant.values())
    steps: list[CoverStep] = []

    def pick(gain: NDArray[np.int64], shown: NDArray[np.float64]) -> int | None:
        best = int(np.lexsort((np.arange(len(views)), -shown, -gain))[0])
        return None if gain[best] == 0 else best

    while len(steps) < k and uncovered.any():  # the classes (per selected room)
        new_things = covers & uncovered
        shown = np.where(new_things, best_shown, 0.0).sum(axis=1)
        best = pick(new_things.sum(axis=1), shown)
        if best is None:
            break
        covered = np.flatnonzero(new_things[best])
        uncovered[covered] = False
        steps.append(
            CoverStep(
                views[best].id,
                tuple(spellings[things[j][0]] for j in covered),
                tuple(things[j][1] for j in covered),
                float(shown[best]),
                tuple(objects[j] for j in np.flatnonzero(sees[best] & unseen)),
            )
        )
        unseen &= ~sees[best]
    while len(steps) < k and unseen.any():  # then the instances no picked view shows yet
        new_objects = sees & unseen
        shown = np.where(new_objects, score, 0.0).sum(axis=1)
        best = pick(new_objects.sum(axis=1), shown)
        if best is None:
            break
        steps.append(
            CoverStep(
                views[best].id, (), (), float(shown[best]), tuple(objects[j] for j in np.flatnonzero(new_objects[best]))
            )
        )
        unseen &= ~sees[best]
    return tuple(steps)


# --- the retriever -------------------------------------------------------------------------------


class HierarchicalRetriever:
    """ObsGraph's coarse-to-fine retrieval: rooms, then classes and a view cover, then objects
    (module docstring).

    Args:
        reasoner: answers the room, class and object queries.
        config: settings (:class:`RetrievalConfig`).

    Raises:
        ConfigError: ``config`` is not a :class:`RetrievalConfig`.
    """

    def __init__(self, reasoner: Reasoner, config: RetrievalConfig = RetrievalConfig()) -> None:
        if not isinstance(config, RetrievalConfig):
            raise ConfigError(f"config must be a RetrievalConfig, got {type(config).__name__}")
        self._reasoner = reasoner
        self._config = config

    @property
    def config(self) -> RetrievalConfig:
        """The settings."""
        return self._config

    def __repr__(self) -> str:
        return f"HierarchicalRetriever({self._reasoner!r}, {self._config!r})"

    def retrieve(self, task: Task, graph: SceneGraph) -> Retrieval:
        """Retrieve what ``graph`` holds for ``task`` with at most three reasoner queries."""
        trace: list[TraceEntry] = []
        rooms, candidate_views, from_rooms, room_calls = self._rooms(task, graph, trace)
        classes, class_calls = self._classes(task, graph, candidate_views, trace)
        steps = greedy_class_cover(graph, candidate_views, classes, self._config.k_views, rooms if from_rooms else None)
        trace.extend(steps)
        views = tuple(step.view_id for step in steps)
        objects, object_calls = self._objects(task, graph, views, classes, rooms if from_rooms else None, trace)
        return Retrieval(rooms, classes, views, objects, tuple(trace), room_calls + class_calls + object_calls)

    def _rooms(
        self, task: Task, graph: SceneGraph, trace: list[TraceEntry]
    ) -> tuple[tuple[NodeId, ...], tuple[NodeId, ...], bool, int]:
        """Step 1: ``(selected rooms, candidate views, whether the views came from the rooms, calls)``."""
        all_views = tuple(graph.views)
        if not self._config.use_rooms:
            return (), all_views, False, 0
        if not graph.rooms:
            trace.append(RetrievalNote(f"no rooms in the graph: the candidate views are all {len(all_views)} views"))
            return (), all_views, False, 0
        candidates = [room_candidate(graph, r) for r in graph.rooms]
        reply = self._reasoner.select_rooms(task, candidates, k=self._config.k_rooms)
        kept = _kept(
            reply.room_ids,
            [c.room_id for c in candidates],
            self._config.k_rooms,
            "room ids",
            normalise_id,
            reply.trace,
            trace,
        )
        rooms = tuple(NodeId.parse(r) for r in kept)
        room_views = tuple(sorted({v.id for r in rooms for v in graph.views_of_room(r)}))
        if room_views:
            return rooms, room_views, True, 1
        why = "the room query selected no room" if not rooms else f"the selected rooms {', '.join(kept)} have no views"
        trace.append(RetrievalNote(f"{why}: the candidate views are all {len(all_views)} views"))
        return rooms, all_views, False, 1

    def _classes(
        self, task: Task, graph: SceneGraph, candidate_views: tuple[NodeId, ...], trace: list[TraceEntry]
    ) -> tuple[tuple[str, ...], int]:
        """Step 2a: ``(task-relevant classes among those the candidate views see, calls)``."""
        spelling: dict[str, str] = {}
        for label in sorted(graph.classes_of_views(candidate_views)):
            spelling.setdefault(normalise_label(label), label)
        if not spelling:
            trace.append(RetrievalNote("the candidate views see no objects: the class query was not asked"))
            return (), 0
        candidates = ClassCandidates(tuple(spelling.values()))
        reply = self._reasoner.select_classes(task, candidates, k=self._config.k_classes)
        kept = _kept(
            reply.classes, candidates.classes, self._config.k_classes, "classes", normalise_label, reply.trace, trace
        )
        return kept, 1

    def _objects(
        self,
        task: Task,
        graph: SceneGraph,
        views: tuple[NodeId, ...],
        classes: tuple[str, ...],
        rooms: tuple[NodeId, ...] | None,
        trace: list[TraceEntry],
    ) -> tuple[tuple[NodeId, ...], int]:
        """Step 3: ``(objects whose crops matter, calls)``; ``rooms`` restricts the candidates
        when the views came from selected rooms (None otherwise)."""
        if not self._config.include_crops or not views:
            return (), 0
        relevant = {normalise_label(c) for c in classes}
        object_ids = sorted(
            {
                obj.id
                for v in views
                for obj in graph.objects_of_view(v)
                if normalise_label(obj.label) in relevant
                and (rooms is None or obj.room_id is None or obj.room_id in rooms)
            }
        )
        if not object_ids:
            trace.append(
                RetrievalNote(
                    "the selected views see no relevant object in the selected rooms: the object query was not asked"
                )
            )
            return (), 0
        candidates = [object_evidence(graph, o) for o in object_ids]
        reply = self._reasoner.select_objects(task, candidates, k=self._config.k_objects)
        kept = _kept(
            reply.object_ids,
            [c.object_id for c in candidates],
            self._config.k_objects,
            "object ids",
            normalise_id,
            reply.trace,
            trace,
        )
        return tuple(NodeId.parse(o) for o in kept), 1


def _kept(
    returned: Sequence[str],
    allowed: Sequence[str],
    k: int,
    what: str,
    key: Callable[[str], str],
    reply_trace: QueryTrace | None,
    trace: list[TraceEntry],
) -> tuple[str, ...]:
    """Record a reply's trace, re-filter its selection and note what was dropped."""
    if reply_trace is not None:
        trace.append(reply_trace)
    kept, violations = filter_selection(returned, allowed, k, key, what)
    trace.extend(RetrievalNote(f"retriever: {v}") for v in violations)
    return kept
