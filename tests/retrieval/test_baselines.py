"""Baseline retrieval: 3D-Mem's prefilter over snapshots, the R1/R3 presets, uniform multi-frame selection."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from obsgraph.core.config import config_from_dict, config_to_dict
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.geometry import Intrinsics, Pose
from obsgraph.core.ids import NodeId, object_id, view_id
from obsgraph.graph.objects import ClassVote, ObjectCrop
from obsgraph.graph.scene_graph import FrameImage, FrameRecord, ObjectNode, SceneGraph, ViewNode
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
from obsgraph.retrieval.baselines import (
    NO_CROPS,
    VIEW_LAYER_ONLY,
    SnapshotRetrieval,
    ThreeDMemRetrievalConfig,
    ThreeDMemRetriever,
    uniform_frames,
)
from obsgraph.retrieval.hierarchical import HierarchicalRetriever, RetrievalNote

SIZE = (4, 5)
TASK = Task("eqa", "Is the lamp next to the sofa on?")

LABELS = {0: "sofa", 1: "tv", 2: "table", 3: "bed", 4: "lamp", 5: "sofa"}
#: frame -> (objects seen, cluster). V3 sees a sofa but is no snapshot (empty cluster).
SNAPSHOTS = {0: ((0, 1, 2), (0, 1)), 1: ((2, 3), (2, 3)), 2: ((0, 4, 5), (4, 5)), 3: ((1, 0), ())}


def _ids(*names: str) -> tuple[NodeId, ...]:
    return tuple(NodeId.parse(n) for n in names)


def snapshot_graph(labels: dict[int, str], snapshots: dict[int, tuple[Sequence[int], Sequence[int]]]) -> SceneGraph:
    """A graph whose views are memory snapshots: each sees some objects and represents its cluster."""
    intrinsics = Intrinsics.from_hfov(SIZE[1], SIZE[0], 90.0)
    images = {f: FrameImage.encode(f, np.full((*SIZE, 3), 20 + f, np.uint8)) for f in snapshots}
    frames = {f: FrameRecord(f, float(f), Pose.identity(), intrinsics, images[f]) for f in snapshots}
    objects = []
    for o, label in labels.items():
        seen_in = [f for f, (seen, _) in snapshots.items() if o in seen]
        crop = ObjectCrop(seen_in[0], (0, 0, 2, 2), (0, 0, 2, 2), 4, 0.8, True, np.full((2, 2, 3), 50 + o, np.uint8))
        objects.append(
            ObjectNode(
                object_id(o),
                label,
                (ClassVote(label, 1, 0.8),),
                (),
                0.8,
                np.zeros(3),
                np.ones(3),
                np.zeros((1, 3), np.float32),
                None,
                len(seen_in),
                tuple(seen_in),
                None,
                {},
                crop,
                None,
            )
        )
    views = [
        ViewNode(
            view_id(f),
            f,
            frames[f].time_s,
            frames[f].world_T_cam,
            intrinsics,
            tuple(object_id(o) for o in sorted(seen)),
            tuple(object_id(o) for o in sorted(cluster)),
            (),
            frames[f].image,
        )
        for f, (seen, cluster) in snapshots.items()
    ]
    return SceneGraph((), views, objects, frames.values())


@dataclass
class FakePrefilter:
    """A ThreeDMemReasoner's prefilter returning scripted classes and recording its calls."""

    classes: Sequence[str] = ()
    calls: list[tuple[ClassCandidates, int]] = field(default_factory=list)

    def prefilter_classes(self, task: Task, candidates: ClassCandidates, k: int = 10) -> ClassSelection:
        self.calls.append((candidates, k))
        trace = QueryTrace("prefilter_classes", "fake", "threedmem_prefilter", "hash", 0, "scripted")
        return ClassSelection(tuple(self.classes), "scripted", trace)

    def choose_snapshot(self, *args: object, **kwargs: object) -> None:
        raise AssertionError("the choice belongs to the agent, not to retrieval")


def test_threedmem_keeps_exactly_the_snapshots_holding_prefiltered_classes() -> None:
    graph = snapshot_graph(LABELS, SNAPSHOTS)
    fake = FakePrefilter(classes=["lamp", "sofa"])
    result = ThreeDMemRetriever(fake).retrieve(TASK, graph)

    # One query over the sorted classes of the snapshot clusters, top 10.
    assert fake.calls == [(ClassCandidates(("bed", "lamp", "sofa", "table", "tv")), 10)]
    assert result.n_llm_calls == 1 and result.classes == ("lamp", "sofa")
    # V0 (sofa O0 in its cluster) and V2 (lamp O4, sofa O5); V1 holds neither; V3 sees a sofa but
    # its cluster is empty.
    assert result.views == _ids("V0", "V2")
    assert result.snapshot_objects == (_ids("O0"), _ids("O4", "O5"))
    assert result.objects == _ids("O0", "O4", "O5")
    assert [t.query for t in result.trace] == ["prefilter_classes"]


def test_threedmem_evidence_shows_each_snapshot_with_its_kept_objects() -> None:
    graph = snapshot_graph(LABELS, SNAPSHOTS)
    result = ThreeDMemRetriever(FakePrefilter(classes=["lamp", "sofa"])).retrieve(TASK, graph)
    evidence = result.evidence(graph)

    assert [(v.view_id, v.object_ids, v.object_labels) for v in evidence.views] == [
        ("V0", ("O0",), ("sofa",)),
        ("V2", ("O4", "O5"), ("lamp", "sofa")),
    ]
    assert np.array_equal(evidence.views[1].image, np.full((*SIZE, 3), 22))
    assert [o.object_id for o in evidence.objects] == ["O0", "O4", "O5"]
    assert np.array_equal(evidence.objects[1].crop, np.full((2, 2, 3), 54))
    assert all(o.crop is None for o in result.evidence(graph, include_crops=False).objects)
    assert evidence.rooms == ()


def test_threedmem_prefilter_is_bounded_and_filtered() -> None:
    graph = snapshot_graph(LABELS, SNAPSHOTS)
    fake = FakePrefilter(classes=["TV", "chair", "bed", "sofa"])
    result = ThreeDMemRetriever(fake, ThreeDMemRetrievalConfig(top_k_classes=2)).retrieve(TASK, graph)
    assert fake.calls[0][1] == 2
    assert result.classes == ("tv", "bed")  # spelled as the graph spells them; chair unknown; sofa beyond k
    assert result.views == _ids("V0", "V1") and result.snapshot_objects == (_ids("O1"), _ids("O3"))
    assert any("unknown classes: ['chair']" in note.text for note in result.trace if isinstance(note, RetrievalNote))


def test_threedmem_without_objects_asks_nothing() -> None:
    fake = FakePrefilter(classes=["sofa"])
    result = ThreeDMemRetriever(fake).retrieve(TASK, SceneGraph())
    assert fake.calls == [] and result.n_llm_calls == 0 and result.is_empty
    assert result.trace == (RetrievalNote("no objects in the snapshots: the prefilter was not asked"),)


def test_snapshot_retrieval_record_and_config_are_checked() -> None:
    with pytest.raises(FormatError):
        SnapshotRetrieval(views=_ids("V0"), snapshot_objects=())
    with pytest.raises(FormatError):
        SnapshotRetrieval(views=_ids("V0"), snapshot_objects=((),))
    with pytest.raises(FormatError):
        SnapshotRetrieval(views=_ids("O0"), snapshot_objects=(_ids("O0"),))
    assert config_from_dict(ThreeDMemRetrievalConfig, config_to_dict(ThreeDMemRetrievalConfig(4))).top_k_classes == 4
    with pytest.raises(ConfigError):
        config_from_dict(ThreeDMemRetrievalConfig, {"top_k": 10})
    with pytest.raises(ConfigError):
        ThreeDMemRetrievalConfig(top_k_classes=0)


# --- ablation presets ----------------------------------------------------------------------------


@dataclass
class CountingReasoner:
    """Selects every candidate; records which queries were asked."""

    queries: list[str] = field(default_factory=list)

    def select_rooms(self, task: Task, rooms: Sequence[RoomCandidate], k: int = 5) -> RoomSelection:
        self.queries.append("select_rooms")
        return RoomSelection(tuple(r.room_id for r in rooms)[:k])

    def select_classes(self, task: Task, candidates: ClassCandidates, k: int = 5) -> ClassSelection:
        self.queries.append("select_classes")
        return ClassSelection(candidates.classes[:k])

    def select_objects(self, task: Task, objects: Sequence[ObjectCandidate], k: int = 5) -> ObjectSelection:
        self.queries.append("select_objects")
        return ObjectSelection(tuple(o.object_id for o in objects)[:k])


def test_ablation_presets_change_only_their_flag() -> None:
    graph = snapshot_graph(LABELS, SNAPSHOTS)
    no_crops = CountingReasoner()
    result = HierarchicalRetriever(no_crops, NO_CROPS).retrieve(TASK, graph)
    assert no_crops.queries == ["select_classes"] and result.objects == () and result.views
    full = CountingReasoner()
    assert HierarchicalRetriever(full, VIEW_LAYER_ONLY).retrieve(TASK, graph).objects
    assert full.queries == ["select_classes", "select_objects"]


# --- uniform multi-frame selection ---------------------------------------------------------------


def test_uniform_frames_hand_examples() -> None:
    assert uniform_frames(10, 4) == (0, 3, 6, 9)
    assert uniform_frames(9, 3) == (0, 4, 8)
    assert uniform_frames(7, 1) == (0,)
    assert uniform_frames(3, 8) == (0, 1, 2)
    assert uniform_frames(0, 5) == ()
    assert uniform_frames(600, 50)[:3] == (0, 12, 24)  # round(linspace(0, 599, 50)): step 12.22
    for bad in ((-1, 3), (5, 0), (5, 2.0), (True, 2)):
        with pytest.raises(ConfigError):
            uniform_frames(*bad)  # type: ignore[arg-type]


@given(st.integers(1, 400), st.integers(1, 60))
def test_uniform_frames_properties(n_frames: int, k: int) -> None:
    frames = uniform_frames(n_frames, k)
    assert len(frames) == min(n_frames, k)
    assert list(frames) == sorted(set(frames)) and frames[0] == 0
    if k > 1 and n_frames > 1:
        assert frames[-1] == n_frames - 1
        gaps = np.diff(frames)
        assert gaps.max() - gaps.min() <= 1  # evenly spaced
