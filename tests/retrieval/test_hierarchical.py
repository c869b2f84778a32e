"""Hierarchical retrieval: bounded queries over connected candidates, the class cover, R1/R3, evidence."""

from __future__ import annotations

import hashlib
import re
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from obsgraph.core.config import config_from_dict, config_to_dict
from obsgraph.core.errors import ConfigError, FormatError, NodeNotFound
from obsgraph.core.geometry import Intrinsics, Pose
from obsgraph.core.ids import NodeId, object_id, room_id, view_id
from obsgraph.graph.objects import ClassVote, InstanceVote, ObjectCrop
from obsgraph.graph.scene_graph import FrameImage, FrameRecord, ObjectNode, RoomNode, SceneGraph, ViewNode
from obsgraph.reasoning.offline import OfflineReasoner
from obsgraph.reasoning.reasoner import (
    ClassCandidates,
    ClassSelection,
    ObjectCandidate,
    ObjectSelection,
    QueryTrace,
    RoomCandidate,
    RoomSelection,
    Task,
)
from obsgraph.retrieval.hierarchical import (
    UNKNOWN_ROOM_TYPE,
    CoverStep,
    HierarchicalRetriever,
    Retrieval,
    RetrievalConfig,
    RetrievalNote,
    greedy_class_cover,
    visibility_score,
)

ROOM_TYPES = ("kitchen", "living room", "bedroom")
SIZE = (6, 8)  # image rows, columns
TASK = Task("eqa", "What colour is the sofa?")


# --- a hand-made graph -------------------------------------------------------------------------


def _rgb(value: int) -> np.ndarray:
    return np.full((*SIZE, 3), value, np.uint8)


def _frame(index: int) -> FrameRecord:
    image = FrameImage.encode(index, _rgb((10 + index) % 256), np.full(SIZE, 100 + index, np.int32))
    return FrameRecord(index, float(index), Pose.identity(), Intrinsics.from_hfov(SIZE[1], SIZE[0], 90.0), image)


def _object(
    index: int,
    label: str,
    frames: Sequence[int],
    room: int | None,
    room_types: Sequence[str],
    points: np.ndarray | None = None,
) -> ObjectNode:
    pixels = np.full((3, 2, 3), (200 + index) % 256, np.uint8)
    crop = ObjectCrop(frames[0], (0, 0, 2, 3), (0, 0, 2, 3), 6, 0.9, True, pixels)
    return ObjectNode(
        id=object_id(index),
        label=label,
        class_votes=(ClassVote(label, len(frames), 0.9 * len(frames)),),
        instance_votes=(InstanceVote(100 + index, len(frames)),),
        confidence=0.9,
        bbox_min=np.zeros(3),
        bbox_max=np.ones(3),
        points=np.zeros((1, 3), np.float32) if points is None else points.astype(np.float32),
        embedding=None,
        n_detections=len(frames),
        frame_indices=tuple(sorted(frames)),
        room_id=None if room is None else room_id(room),
        room_posterior={t: 1.0 / len(room_types) for t in room_types},
        best_crop=crop,
        crop_instance_ids=np.full((3, 2), 100 + index, np.int32),
    )


def build_graph(
    objects: dict[int, tuple[str, int | None]],
    views: dict[int, tuple[Sequence[int], Sequence[int]]],
    rooms: dict[int, tuple[str | None, Sequence[int]]] | None = None,
) -> SceneGraph:
    """``objects``: index -> (label, room index or None); ``views``: frame -> (object indices, room
    indices); ``rooms``: index -> (type or None, view frames). Room objects follow the objects' rooms."""
    rooms = rooms or {}
    room_types = ROOM_TYPES if rooms else ()
    frames_of = {o: [f for f, (seen, _) in views.items() if o in seen] for o in objects}
    object_nodes = [_object(o, label, frames_of[o], room, room_types) for o, (label, room) in objects.items()]
    view_nodes = []
    for frame, (seen, view_rooms) in views.items():
        record = _frame(frame)
        view_nodes.append(
            ViewNode(
                view_id(frame),
                frame,
                record.time_s,
                record.world_T_cam,
                record.intrinsics,
                tuple(object_id(o) for o in sorted(seen)),
                tuple(object_id(o) for o in sorted(seen)),
                tuple(room_id(r) for r in sorted(view_rooms)),
                record.image,
            )
        )
    room_nodes = [
        RoomNode(
            room_id(r),
            room_type or "room",
            room_type,
            r + 1,
            10.0,
            (0.0, 0.0),
            (0.0, 0.0),
            (1.0, 1.0),
            {t: float(t == room_type) for t in room_types},
            tuple(object_id(o) for o, (_, room) in sorted(objects.items()) if room == r),
            tuple(view_id(v) for v in sorted(room_views)),
        )
        for r, (room_type, room_views) in rooms.items()
    ]
    return SceneGraph(room_nodes, view_nodes, object_nodes, [_frame(f) for f in sorted(views)], room_types)


#: A kitchen, a living room and a bedroom; V3 (living room) sees the kitchen's fridge through a door.
HOUSE_OBJECTS = {
    0: ("stove", 0),
    1: ("fridge", 0),
    2: ("cup", 0),
    3: ("sofa", 1),
    4: ("tv", 1),
    5: ("table", 1),
    6: ("bed", 2),
    7: ("lamp", 2),
    8: ("table", 2),
}
HOUSE_VIEWS = {
    0: ((0, 1), (0,)),
    1: ((0, 2), (0,)),
    2: ((3, 4, 5), (1,)),
    3: ((1, 5), (1,)),
    4: ((6, 7, 8), (2,)),
}
HOUSE_ROOMS = {0: ("kitchen", (0, 1)), 1: ("living room", (2, 3)), 2: ("bedroom", (4,))}


@pytest.fixture()
def house() -> SceneGraph:
    return build_graph(HOUSE_OBJECTS, HOUSE_VIEWS, HOUSE_ROOMS)


# --- a scripted reasoner -----------------------------------------------------------------------


@dataclass
class FakeReasoner:
    """Returns scripted selections (ids or labels, possibly invalid) and records every call."""

    rooms: Sequence[str] = ()
    classes: Sequence[str] = ()
    objects: Sequence[str] = ()
    calls: list[tuple[str, object, int]] = field(default_factory=list)

    def _trace(self, query: str) -> QueryTrace:
        return QueryTrace(query, "fake", f"{query}_prompt", "hash", 0, f"reply of {query}")

    def select_rooms(self, task: Task, rooms: Sequence[RoomCandidate], k: int = 5) -> RoomSelection:
        self.calls.append(("select_rooms", tuple(rooms), k))
        return RoomSelection(tuple(self.rooms), "scripted", self._trace("select_rooms"))

    def select_classes(self, task: Task, candidates: ClassCandidates, k: int = 5) -> ClassSelection:
        self.calls.append(("select_classes", candidates, k))
        return ClassSelection(tuple(self.classes), "scripted", self._trace("select_classes"))

    def select_objects(self, task: Task, objects: Sequence[ObjectCandidate], k: int = 5) -> ObjectSelection:
        self.calls.append(("select_objects", tuple(objects), k))
        return ObjectSelection(tuple(self.objects), "scripted", self._trace("select_objects"))

    @property
    def queries(self) -> list[str]:
        return [name for name, _, _ in self.calls]

    def candidates(self, query: str) -> object:
        return next(c for name, c, _ in self.calls if name == query)


def _ids(*names: str) -> tuple[NodeId, ...]:
    return tuple(NodeId.parse(n) for n in names)


# --- the three layers --------------------------------------------------------------------------


def test_three_queries_over_connected_candidates(house: SceneGraph) -> None:
    fake = FakeReasoner(rooms=["R1"], classes=["sofa", "table"], objects=["O3"])
    result = HierarchicalRetriever(fake).retrieve(TASK, house)

    assert fake.queries == ["select_rooms", "select_classes", "select_objects"]
    assert result.n_llm_calls == 3
    rooms = fake.candidates("select_rooms")
    assert rooms == (
        RoomCandidate("R0", "kitchen", ("cup", "fridge", "stove")),
        RoomCandidate("R1", "living room", ("sofa", "table", "tv")),
        RoomCandidate("R2", "bedroom", ("bed", "lamp", "table")),
    )
    # Only the classes seen by R1's views V2 and V3 (the fridge through the door included).
    assert fake.candidates("select_classes") == ClassCandidates(("fridge", "sofa", "table", "tv"))
    # V2 alone covers {sofa, table}; its sofa and table are the object candidates, with crops.
    objects = fake.candidates("select_objects")
    assert [o.object_id for o in objects] == ["O3", "O5"]
    assert all(o.crop is not None for o in objects)
    assert result == Retrieval(
        rooms=_ids("R1"),
        classes=("sofa", "table"),
        views=_ids("V2"),
        objects=_ids("O3"),
        trace=result.trace,
        n_llm_calls=3,
    )
    assert [k for _, _, k in fake.calls] == [5, 5, 5]


def test_objects_outside_the_selected_rooms_are_not_candidates(house: SceneGraph) -> None:
    fake = FakeReasoner(rooms=["R1"], classes=["fridge", "table"], objects=["O5"])
    result = HierarchicalRetriever(fake).retrieve(TASK, house)

    # V3 sees the kitchen's fridge through the door, but the kitchen was not selected: its fridge
    # covers nothing, and V2 and V3 both cover the living room's table -> the lower id wins.
    assert result.views == _ids("V2")
    assert result.cover_steps == (CoverStep(view_id(2), ("table",), (room_id(1),), 0.0, _ids("O5")),)
    # The fridge O1 belongs to the kitchen, which was not selected.
    assert [o.object_id for o in fake.candidates("select_objects")] == ["O5"]


def test_no_views_or_object_query_when_the_relevant_objects_lie_in_other_rooms(house: SceneGraph) -> None:
    fake = FakeReasoner(rooms=["R1"], classes=["fridge"], objects=["O1"])
    result = HierarchicalRetriever(fake).retrieve(TASK, house)
    # V3 (living room) sees the kitchen's fridge through the door; the kitchen was not selected.
    assert result.views == () and result.objects == () and result.cover_steps == ()
    assert fake.queries == ["select_rooms", "select_classes"]


def test_the_cover_wants_the_classes_of_every_selected_room(house: SceneGraph) -> None:
    fake = FakeReasoner(rooms=["R1", "R2"], classes=["table"], objects=[])
    result = HierarchicalRetriever(fake).retrieve(TASK, house)
    # The living room's table (O5: V2, V3) and the bedroom's (O8: V4) are covered separately.
    assert result.cover_steps == (
        CoverStep(view_id(2), ("table",), (room_id(1),), 0.0, _ids("O5")),
        CoverStep(view_id(4), ("table",), (room_id(2),), 0.0, _ids("O8")),
    )
    assert [o.object_id for o in fake.candidates("select_objects")] == ["O5", "O8"]


def test_selections_are_bounded_by_k_and_filtered(house: SceneGraph) -> None:
    fake = FakeReasoner(
        rooms=["R9", "r1", "R1", "R0"],
        classes=["sofa", "bed", "tv", "table", "lamp"],
        objects=["O7", "O4", "O99", "O3"],
    )
    config = RetrievalConfig(k_rooms=1, k_classes=2, k_views=1, k_objects=1)
    result = HierarchicalRetriever(fake, config).retrieve(TASK, house)

    assert [k for _, _, k in fake.calls] == [1, 2, 1]
    assert result.rooms == _ids("R1")  # R9 unknown, the repeat dropped, then cut to k = 1
    assert result.classes == ("sofa", "tv")  # bed and lamp are not seen by R1's views; table is beyond k
    assert result.views == _ids("V2")
    assert [o.object_id for o in fake.candidates("select_objects")] == ["O3", "O4"]
    assert result.objects == _ids("O4")  # O7 (the bedroom lamp) and O99 are not candidates; O3 is beyond k
    notes = " | ".join(result.notes)
    assert "unknown room ids: ['R9']" in notes and "repeated room ids: ['R1']" in notes
    assert "returned 2 room ids, more than k=1" in notes
    assert "unknown classes: ['bed', 'lamp']" in notes and "returned 3 classes, more than k=2" in notes
    assert "unknown object ids: ['O7', 'O99']" in notes and "returned 2 object ids, more than k=1" in notes


def test_trace_holds_replies_cover_steps_and_notes_in_order(house: SceneGraph) -> None:
    fake = FakeReasoner(rooms=["R1"], classes=["sofa", "fridge"], objects=["O3", "O7"])
    result = HierarchicalRetriever(fake).retrieve(TASK, house)

    kinds = [type(entry).__name__ for entry in result.trace]
    assert kinds == ["QueryTrace", "QueryTrace", "CoverStep", "QueryTrace", "RetrievalNote"]
    assert [t.query for t in result.query_traces] == ["select_rooms", "select_classes", "select_objects"]
    # V2 covers the living room's sofa; the fridge V3 sees belongs to the kitchen, not selected.
    assert result.cover_steps == (CoverStep(view_id(2), ("sofa",), (room_id(1),), 0.0, _ids("O3")),)
    assert result.views == _ids("V2")
    assert result.notes == ("retriever: dropped 1 unknown object ids: ['O7']",)


# --- the class cover ---------------------------------------------------------------------------


def _cover_graph(view_labels: dict[int, Sequence[str]]) -> SceneGraph:
    objects: dict[int, tuple[str, int | None]] = {}
    views: dict[int, tuple[Sequence[int], Sequence[int]]] = {}
    for frame, labels in view_labels.items():
        seen = []
        for label in labels:
            objects[len(objects)] = (label, None)
            seen.append(len(objects) - 1)
        views[frame] = (seen, ())
    return build_graph(objects, views)


def test_cover_picks_the_single_view_covering_all_classes() -> None:
    graph = _cover_graph({0: ["a", "b"], 1: ["b"], 2: ["c"], 3: ["a", "b", "c"]})
    steps = greedy_class_cover(graph, list(graph.views), ["a", "b", "c"], k=5)
    # V3 covers the classes; then the instances V3 does not show: V0's a and b (two), V1's b.
    assert steps == (
        CoverStep(view_id(3), ("a", "b", "c"), (None, None, None), 0.0, _ids("O4", "O5", "O6")),
        CoverStep(view_id(0), (), (), 0.0, _ids("O0", "O1")),
        CoverStep(view_id(1), (), (), 0.0, _ids("O2")),
        CoverStep(view_id(2), (), (), 0.0, _ids("O3")),
    )
    assert greedy_class_cover(graph, list(graph.views), ["a", "b", "c"], k=1) == steps[:1]

    fake = FakeReasoner(classes=["a", "b", "c"])
    result = HierarchicalRetriever(fake, RetrievalConfig(use_rooms=False, k_views=1)).retrieve(TASK, graph)
    assert result.views == _ids("V3")


def test_cover_ties_prefer_lower_ids_when_nothing_is_shown_larger() -> None:
    graph = _cover_graph({0: ["a"], 1: ["a", "a"], 2: ["b", "z"], 3: ["b", "z"]})
    steps = greedy_class_cover(graph, list(graph.views), ["b", "a"], k=5)
    # Every view covers one class and shows nothing (the objects sit at the cameras): lower ids win.
    classes_phase = tuple(s for s in steps if s.covered_classes)
    assert classes_phase == (
        CoverStep(view_id(0), ("a",), (None,), 0.0, _ids("O0")),
        CoverStep(view_id(2), ("b",), (None,), 0.0, _ids("O3")),
    )
    # Then the other instances: V1's two a's before V3's one b.
    assert [s.view_id for s in steps[2:]] == [view_id(1), view_id(3)]


def _square(centre: Sequence[float], half_side: float, n: int = 11) -> np.ndarray:
    """An ``n`` × ``n`` grid of points on a square facing the identity camera (OpenCV: z forward)."""
    x, y, z = centre
    steps = np.linspace(-half_side, half_side, n)
    return np.array([[x + dx, y + dy, z] for dx in steps for dy in steps])


def _one_object_graph(points: np.ndarray, poses: dict[int, Pose]) -> SceneGraph:
    frames = {f: _frame(f) for f in poses}
    obj = _object(0, "chair", sorted(poses), None, (), points=points)
    views = [
        ViewNode(
            view_id(f), f, float(f), pose, frames[f].intrinsics, (object_id(0),), (object_id(0),), (), frames[f].image
        )
        for f, pose in sorted(poses.items())
    ]
    return SceneGraph([], views, [obj], [frames[f] for f in sorted(poses)], ())


def test_visibility_score_is_the_box_share_times_the_squared_share_inside() -> None:
    # 90° field of view, 8 × 6 px: fx = 4, cx = 4, cy = 3. A 0.5 m square 1 m ahead spans 2 × 2 px.
    graph = _one_object_graph(_square((0.0, 0.0, 1.0), 0.25), {0: Pose.identity()})
    view, obj = graph.get_view("V0"), graph.get_object("O0")
    assert visibility_score(view, obj) == pytest.approx(4.0 / 48.0)
    # Moved 1 m right, x spans [0.75, 1.25]: u = 4 + 4x is inside (<= 8) for 6 of the 11 columns,
    # which span u in [7, 8]: a 1 × 2 px box, weighted by (6/11)².
    graph = _one_object_graph(_square((1.0, 0.0, 1.0), 0.25), {0: Pose.identity()})
    assert visibility_score(graph.get_view("V0"), graph.get_object("O0")) == pytest.approx(2.0 / 48.0 * (6 / 11) ** 2)
    # Behind the camera: not shown.
    graph = _one_object_graph(_square((0.0, 0.0, -1.0), 0.25), {0: Pose.identity()})
    assert visibility_score(graph.get_view("V0"), graph.get_object("O0")) == 0.0


def test_cover_ties_go_to_the_view_showing_the_objects_best() -> None:
    # Two views of one chair, one 2 m further back than the other (so it shows the chair a third
    # as wide and high). Both cover the class; the near one wins whether its id is lower or higher.
    chair = _square((0.0, 0.0, 1.0), 0.25)
    for near, far in ((0, 1), (1, 0)):
        graph = _one_object_graph(chair, {near: Pose.identity(), far: Pose.from_translation([0.0, 0.0, -2.0])})
        steps = greedy_class_cover(graph, list(graph.views), ["chair"], k=5)
        assert [s.view_id for s in steps] == [view_id(near)]
        assert steps[0].visibility == pytest.approx(4.0 / 48.0)


def test_cover_stops_at_k_and_ignores_classes_no_view_sees() -> None:
    graph = _cover_graph({0: ["a"], 1: ["b"], 2: ["c"]})
    steps = greedy_class_cover(graph, list(graph.views), ["a", "b", "c"], k=2)
    assert [s.view_id for s in steps] == [view_id(0), view_id(1)]
    assert greedy_class_cover(graph, [view_id(2)], ["a", "q"], k=5) == ()
    assert greedy_class_cover(graph, list(graph.views), [], k=5) == ()
    with pytest.raises(ConfigError):
        greedy_class_cover(graph, list(graph.views), ["a"], k=0)
    with pytest.raises(NodeNotFound):
        greedy_class_cover(graph, [view_id(7)], ["a"], k=1)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.lists(st.sampled_from("abcde"), min_size=1, max_size=4), min_size=1, max_size=6),
    st.lists(st.sampled_from("abcdef"), min_size=1, max_size=5, unique=True),
    st.integers(1, 6),
)
def test_cover_properties(view_labels: list[list[str]], classes: list[str], k: int) -> None:
    graph = _cover_graph(dict(enumerate(view_labels)))
    all_steps = greedy_class_cover(graph, list(graph.views), classes, k)
    steps = tuple(s for s in all_steps if s.covered_classes)
    assert all_steps[: len(steps)] == steps  # the classes first, then the instances
    reachable = set(classes) & {label for labels in view_labels for label in labels}
    covered = [c for s in steps for c in s.covered_classes]
    assert len(all_steps) <= k
    assert len(covered) == len(set(covered)) and set(covered) <= reachable
    gains = [len(s.covered_classes) for s in steps]
    assert gains == sorted(gains, reverse=True)  # greedy gains never grow
    if len(steps) < k:
        assert set(covered) == reachable
    # Every relevant instance (each label of each view is its own object) is shown once, unless k ran out.
    shown = [o for s in all_steps for o in s.new_object_ids]
    relevant = sum(label in classes for labels in view_labels for label in labels)
    assert len(shown) == len(set(shown)) and (len(shown) == relevant or len(all_steps) == k)
    uncovered = set(reachable)
    for step in steps:  # each pick newly covers at least as many classes as any other view would
        assert set(step.covered_classes) == set(view_labels[step.view_id.index]) & uncovered
        assert len(step.covered_classes) == max(len(set(labels) & uncovered) for labels in view_labels)
        uncovered -= set(step.covered_classes)


# --- ablations and fallbacks -------------------------------------------------------------------


def test_r1_view_layer_only_skips_the_room_query(house: SceneGraph) -> None:
    fake = FakeReasoner(rooms=["R0"], classes=["table"], objects=["O5", "O8"])
    result = HierarchicalRetriever(fake, RetrievalConfig(use_rooms=False)).retrieve(TASK, house)

    assert fake.queries == ["select_classes", "select_objects"]
    assert result.n_llm_calls == 2 and result.rooms == ()
    assert fake.candidates("select_classes") == ClassCandidates(
        ("bed", "cup", "fridge", "lamp", "sofa", "stove", "table", "tv")
    )
    # Two tables: O5 (seen by V2 and V3) and O8 (V4). One view covers the class -> the lowest id
    # wins; the remaining budget shows the other table.
    assert result.views == _ids("V2", "V4")
    assert [o.object_id for o in fake.candidates("select_objects")] == ["O5", "O8"]
    assert result.objects == _ids("O5", "O8") and result.notes == ()


def test_r3_no_crops_skips_the_object_query_and_drops_crops(house: SceneGraph) -> None:
    fake = FakeReasoner(rooms=["R1"], classes=["sofa"], objects=["O3"])
    result = HierarchicalRetriever(fake, RetrievalConfig(include_crops=False)).retrieve(TASK, house)
    assert fake.queries == ["select_rooms", "select_classes"]
    assert result.n_llm_calls == 2 and result.objects == ()
    evidence = result.evidence(house)
    assert [v.view_id for v in evidence.views] == ["V2"] and evidence.objects == ()

    full = HierarchicalRetriever(FakeReasoner(rooms=["R1"], classes=["sofa"], objects=["O3"])).retrieve(TASK, house)
    assert full.evidence(house).objects[0].crop is not None
    stripped = full.evidence(house, include_crops=False).objects
    assert [(o.object_id, o.label, o.crop, o.crop_instance_ids) for o in stripped] == [("O3", "sofa", None, None)]


def test_no_rooms_falls_back_to_all_views_with_two_calls() -> None:
    graph = build_graph(
        {o: (label, None) for o, (label, _) in HOUSE_OBJECTS.items()},
        {f: (seen, ()) for f, (seen, _) in HOUSE_VIEWS.items()},
    )
    fake = FakeReasoner(rooms=["R0"], classes=["bed"], objects=["O6"])
    result = HierarchicalRetriever(fake).retrieve(TASK, graph)

    assert fake.queries == ["select_classes", "select_objects"]
    assert result.n_llm_calls == 2
    assert result.notes == ("no rooms in the graph: the candidate views are all 5 views",)
    assert len(fake.candidates("select_classes").classes) == 8
    assert result.views == _ids("V4") and result.objects == _ids("O6")


def test_empty_room_selection_falls_back_to_all_views(house: SceneGraph) -> None:
    fake = FakeReasoner(rooms=[], classes=["bed"], objects=["O6"])
    result = HierarchicalRetriever(fake).retrieve(TASK, house)
    assert result.n_llm_calls == 3 and result.rooms == ()
    assert result.notes == ("the room query selected no room: the candidate views are all 5 views",)
    assert result.views == _ids("V4") and result.objects == _ids("O6")


def test_rooms_without_views_fall_back_to_all_views() -> None:
    graph = build_graph(
        {0: ("sofa", 0), 1: ("bed", 1)}, {0: ((0,), (0,)), 1: ((1,), ())}, {0: ("living room", (0,)), 1: (None, ())}
    )
    fake = FakeReasoner(rooms=["R1"], classes=["bed"], objects=["O1"])
    result = HierarchicalRetriever(fake).retrieve(TASK, graph)
    assert fake.candidates("select_rooms")[1] == RoomCandidate("R1", UNKNOWN_ROOM_TYPE, ("bed",))
    assert result.rooms == _ids("R1")
    assert result.notes == ("the selected rooms R1 have no views: the candidate views are all 2 views",)
    # With the fallback the objects are not restricted to the selected room.
    assert result.views == _ids("V1") and result.objects == _ids("O1")


def test_empty_graph_asks_nothing() -> None:
    fake = FakeReasoner()
    result = HierarchicalRetriever(fake).retrieve(TASK, SceneGraph())
    assert fake.calls == [] and result.n_llm_calls == 0 and result.is_empty
    assert result.notes == (
        "no rooms in the graph: the candidate views are all 0 views",
        "the candidate views see no objects: the class query was not asked",
    )


def test_no_relevant_class_means_no_views_and_no_object_query(house: SceneGraph) -> None:
    fake = FakeReasoner(rooms=["R2"], classes=[], objects=["O6"])
    result = HierarchicalRetriever(fake).retrieve(TASK, house)
    assert fake.queries == ["select_rooms", "select_classes"]
    assert result.rooms == _ids("R2") and result.views == () and result.is_empty


# --- evidence ----------------------------------------------------------------------------------


def test_evidence_carries_images_crops_labels_and_instance_ids(house: SceneGraph) -> None:
    retrieval = Retrieval(rooms=_ids("R1"), classes=("sofa",), views=_ids("V3", "V2"), objects=_ids("O3"))
    evidence = retrieval.evidence(house)

    assert [v.view_id for v in evidence.views] == ["V3", "V2"]  # selection order is kept
    v3 = evidence.views[0]
    assert v3.object_ids == ("O1", "O5") and v3.object_labels == ("fridge", "table")
    assert np.array_equal(v3.image, _rgb(13)) and np.array_equal(v3.instance_ids, np.full(SIZE, 103))
    (sofa,) = evidence.objects
    assert (sofa.object_id, sofa.label) == ("O3", "sofa")
    assert np.array_equal(sofa.crop, np.full((3, 2, 3), 203))
    assert np.array_equal(sofa.crop_instance_ids, np.full((3, 2), 103))
    assert evidence.rooms == (RoomCandidate("R1", "living room", ("sofa", "table", "tv")),)

    with pytest.raises(NodeNotFound):
        Retrieval(views=_ids("V9")).evidence(house)


def test_retrieval_record_checks_its_ids() -> None:
    with pytest.raises(FormatError):
        Retrieval(rooms=_ids("V1"))
    with pytest.raises(FormatError):
        Retrieval(views=_ids("V1", "V1"))
    with pytest.raises(FormatError):
        Retrieval(classes=("",))
    with pytest.raises(FormatError):
        Retrieval(n_llm_calls=-1)
    assert Retrieval(trace=(RetrievalNote("x"),)).notes == ("x",)


# --- configuration -----------------------------------------------------------------------------


def test_config_is_strict_and_round_trips() -> None:
    config = config_from_dict(RetrievalConfig, {"k_views": 3, "use_rooms": False})
    assert config == RetrievalConfig(k_views=3, use_rooms=False)
    assert config_from_dict(RetrievalConfig, config_to_dict(config)) == config
    with pytest.raises(ConfigError):
        config_from_dict(RetrievalConfig, {"k": 5})
    with pytest.raises(ConfigError):
        RetrievalConfig(k_objects=0)
    with pytest.raises(ConfigError):
        RetrievalConfig(k_rooms=True)
    with pytest.raises(ConfigError):
        HierarchicalRetriever(FakeReasoner(), {"k_rooms": 5})  # type: ignore[arg-type]


# --- with the offline reasoner -----------------------------------------------------------------


class BagOfWords:
    """A deterministic text embedder: one hashed dimension per lower-case word."""

    def __call__(self, texts: Sequence[str]) -> np.ndarray:
        vectors = np.zeros((len(texts), 256))
        for row, text in enumerate(texts):
            for word in re.findall(r"[a-z0-9]+", text.lower()):
                vectors[row, int(hashlib.md5(word.encode()).hexdigest(), 16) % 256] += 1.0
        return vectors


def test_room_context_picks_the_bedroom_table_with_the_offline_reasoner(house: SceneGraph) -> None:
    """The table exists in the living room and the bedroom; the question names the bedroom."""
    task = Task("eqa", "What colour is the table in the bedroom?")
    result = HierarchicalRetriever(OfflineReasoner(BagOfWords())).retrieve(task, house)
    assert result.rooms == _ids("R2")
    assert "table" in result.classes
    assert result.views == _ids("V4")
    assert result.objects == _ids("O8")  # a colour question: the crop of the bedroom's table
    assert result.n_llm_calls == 3
