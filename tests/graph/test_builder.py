"""The graph builder: three layers wired into a SceneGraph, deltas, room queries, frame store.

The synthetic scene is :mod:`helpers.two_room_scene`'s kitchen and bedroom behind a wall.
"""

from __future__ import annotations

import math
from types import MappingProxyType

import numpy as np
import pytest
from helpers.two_room_scene import KETTLE, ROOM_TYPES, SCENE, E, OracleRooms, Prediction, TwoRoomScene, unit

from obsgraph.core import (
    ConfigError,
    Detection,
    FormatError,
    Intrinsics,
    config_from_dict,
    config_to_dict,
)
from obsgraph.core.ids import object_id, room_id, view_id
from obsgraph.graph.builder import (
    FrameStoreConfig,
    FreeSpaceMap,
    GraphBuilder,
    GraphBuilderConfig,
    GraphDelta,
    LayerDelta,
    RoomQuery,
)
from obsgraph.graph.objects import ObjectLayerConfig
from obsgraph.graph.rooms import RoomLayerConfig, RoomSegmentationConfig, ViewRoomEvidence
from obsgraph.graph.scene_graph import SceneGraph
from obsgraph.graph.snapshots import SnapshotConfig, SnapshotMemory
from obsgraph.graph.views import IncrementalViewLayer

#: The scene's rendering for these tests: patch colours, no cleanup.
SCENE_RIG = TwoRoomScene(Intrinsics.from_hfov(160, 120, 90.0))
render, config, feed = SCENE_RIG.render, SCENE_RIG.config, SCENE_RIG.feed
BATCHES = ((0, 1), (2, 3), (4,))


def ids(*texts: str) -> tuple:
    return tuple(
        object_id(int(t[1:])) if t[0] == "O" else view_id(int(t[1:])) if t[0] == "V" else room_id(int(t[1:]))
        for t in texts
    )


def assert_links_consistent(graph: SceneGraph) -> None:
    """Every edge is present at both ends (SceneGraph checks this too; asserted here explicitly)."""
    for view in graph.views.values():
        assert all(o in graph.objects for o in (*view.object_ids, *view.represented_object_ids))
        for r in view.room_ids:
            assert view.id in graph.rooms[r].view_ids
        for o in view.object_ids:
            assert view.frame_index in graph.objects[o].frame_indices
            assert view in graph.views_of_object(o)
    for room in graph.rooms.values():
        assert all(room.id in graph.views[v].room_ids for v in room.view_ids)
        assert all(graph.objects[o].room_id == room.id for o in room.object_ids)
    for obj in graph.objects.values():
        assert obj.room_id is None or obj.id in graph.rooms[obj.room_id].object_ids


def test_config_is_strict_and_round_trips() -> None:
    cfg = config(view_selector="3dmem", frames=FrameStoreConfig(keep="with_objects", codec="jpeg", max_frames=4))
    assert config_from_dict(GraphBuilderConfig, config_to_dict(cfg)) == cfg
    with pytest.raises(ConfigError, match="unknown"):
        config_from_dict(GraphBuilderConfig, {"frame_store": {}})
    with pytest.raises(ConfigError, match="unknown"):
        config_from_dict(GraphBuilderConfig, {"views": {"tau": 0.5}})
    with pytest.raises(ConfigError, match="view_selector"):
        config_from_dict(GraphBuilderConfig, {"view_selector": "clip"})
    for bad in ({"keep": "some"}, {"codec": "gif"}, {"jpeg_quality": 0}, {"max_frames": -1}):
        with pytest.raises(ConfigError):
            config_from_dict(FrameStoreConfig, bad)
    assert isinstance(GraphBuilder().view_selector, IncrementalViewLayer)
    assert isinstance(GraphBuilder(GraphBuilderConfig(view_selector="3dmem")).view_selector, SnapshotMemory)
    with pytest.raises(ConfigError, match="ViewSelector"):
        GraphBuilder(view_selector=object())  # type: ignore[arg-type]


def test_updates_wire_the_three_layers_and_report_deltas() -> None:
    classifier = OracleRooms()
    builder = GraphBuilder(config(), room_classifier=classifier)
    first = feed(builder, BATCHES[0])
    # Both kitchen frames see all three objects: the tie goes to the lower view index, V0. The
    # segmentation finds both rooms at once; the bedroom has no evidence yet.
    assert first == GraphDelta(
        frame_indices=(0, 1),
        rooms=LayerDelta(added=ids("R0", "R1")),
        views=LayerDelta(added=ids("V0")),
        objects=LayerDelta(added=ids("O0", "O1", "O2")),
        classified_views=ids("V0"),
    )
    graph = builder.graph
    assert [(r.name, r.room_type) for r in graph.rooms.values()] == [("kitchen", "kitchen"), ("room", None)]
    second = feed(builder, BATCHES[1])
    assert second == GraphDelta(
        frame_indices=(2, 3),
        rooms=LayerDelta(changed=ids("R1")),
        views=LayerDelta(added=ids("V2")),
        objects=LayerDelta(added=ids("O3", "O4", "O5")),
        classified_views=ids("V2"),
    )
    third = feed(builder, BATCHES[2])  # re-observes the kitchen: its objects gain a frame, nothing else
    assert third == GraphDelta(
        frame_indices=(4,), rooms=LayerDelta(), views=LayerDelta(), objects=LayerDelta(changed=ids("O0", "O1", "O2"))
    )
    assert graph.summary().objects == 3  # an older graph is not touched by later updates
    graph = builder.graph
    assert graph.summary().rooms == 2 and graph.summary().views == 2 and graph.n_frames_seen == 5
    assert [(r.name, r.room_type) for r in graph.rooms.values()] == [("kitchen", "kitchen"), ("bedroom", "bedroom")]
    assert graph.get_room("R0").object_ids == ids("O0", "O1", "O2") and graph.get_room("R0").view_ids == ids("V0")
    assert graph.get_room("R1").object_ids == ids("O3", "O4", "O5") and graph.get_room("R1").view_ids == ids("V2")
    assert graph.get_view("V0").object_ids == ids("O0", "O1", "O2") == graph.get_view("V0").represented_object_ids
    assert graph.get_view("V2").room_ids == ids("R1")
    labels = {str(o.id): (o.label, o.instance_id, o.frame_indices) for o in graph.objects.values()}
    assert labels == {
        "O0": ("stove", 1, (0, 1, 4)),
        "O1": ("fridge", 2, (0, 1, 4)),
        "O2": ("kettle", 3, (0, 1, 4)),
        "O3": ("bed", 4, (2, 3)),
        "O4": ("lamp", 5, (2, 3)),
        "O5": ("wardrobe", 6, (2, 3)),
    }
    # One view of evidence each, likelihoods 0.9 / 0.1 under a uniform prior: posterior 0.9 / 0.1.
    assert graph.get_object("O1").room_posterior == pytest.approx({"kitchen": 0.9, "bedroom": 0.1})
    assert graph.get_object("O5").room_posterior == pytest.approx({"kitchen": 0.1, "bedroom": 0.9})
    assert graph.classes_of_views(ids("V0")) == {"stove", "fridge", "kettle"}
    assert_links_consistent(graph)
    assert builder.graph is graph  # cached until the next update
    assert len(classifier.queries) == 2


def test_room_queries_carry_the_view_labels_image_and_instance_ids() -> None:
    classifier = OracleRooms()
    builder = GraphBuilder(config(), room_classifier=classifier)
    feed(builder, BATCHES[0])
    (query,) = classifier.queries
    assert query.frame_index == 0 and query.camera_xy == (0.5, 0.0)
    assert query.object_labels == ((0, "stove"), (1, "fridge"), (2, "kettle"))
    assert dict(query.instance_ids) == {0: 1, 1: 2, 2: 3} and isinstance(query.instance_ids, MappingProxyType)
    np.testing.assert_array_equal(query.rgb, render(0)[0].rgb)


def test_views_without_a_classifier_get_evidence_later() -> None:
    builder = GraphBuilder(config())
    feed(builder, BATCHES[0])
    feed(builder, BATCHES[1])
    graph = builder.graph
    assert [(r.name, r.room_type) for r in graph.rooms.values()] == [("room 1", None), ("room 2", None)]
    assert builder.views_without_room_evidence == ids("V0", "V2")
    assert all(view.room_ids == () for view in graph.views.values())
    evidence = ViewRoomEvidence(0, (0.5, 0.0), {"kitchen": 1.0}, {0: {"kitchen": 0.8, "bedroom": 0.2}}, (0, 1, 2))
    delta = builder.add_room_evidence([evidence])
    assert delta.frame_indices == () and delta.classified_views == ids("V0")
    assert (
        delta.rooms.changed == ids("R0", "R1")
        and delta.views.changed == ids("V0")
        and delta.objects.changed == ids("O0")
    )
    graph = builder.graph
    assert graph.get_room("R0").room_type == "kitchen" and graph.get_object("O0").room_id == room_id(0)
    assert graph.get_room("R1").name == "room"  # the only untyped room left is no longer numbered
    # V0 belongs to the kitchen directly (its camera is there and it is a kitchen view).
    assert graph.get_view("V0").room_ids == ids("R0") and graph.get_object("O1").room_id is None
    assert builder.views_without_room_evidence == ids("V2")
    with pytest.raises(FormatError, match="V1 is not a selected view"):
        builder.add_room_evidence([ViewRoomEvidence(1, (0.7, 0.4), {"kitchen": 1.0}, {})])
    with pytest.raises(FormatError, match=r"does not see: \['O0'\]"):
        builder.add_room_evidence([ViewRoomEvidence(2, (4.7, 0.0), {"bedroom": 1.0}, {0: {"kitchen": 1.0}})])
    with pytest.raises(FormatError, match="V0 already has room evidence"):
        builder.add_room_evidence([ViewRoomEvidence(2, (4.7, 0.0), {"bedroom": 1.0}, {}), evidence])
    assert builder.views_without_room_evidence == ids("V2")  # nothing was added


def test_a_classifier_must_not_name_objects_the_view_does_not_see() -> None:
    def wrong(query: RoomQuery) -> Prediction:
        return Prediction({"kitchen": 1.0}, {99: {"kitchen": 1.0}})

    with pytest.raises(FormatError, match=r"does not see: \['O99'\]"):
        feed(GraphBuilder(config(), room_classifier=wrong), BATCHES[0])


def test_3dmem_snapshots_are_a_drop_in_view_layer() -> None:
    fast = SnapshotConfig(kmeans_n_init=1)
    builder = GraphBuilder(config(), view_selector=SnapshotMemory(fast), room_classifier=OracleRooms())
    for batch in BATCHES:
        feed(builder, batch)
    graph = builder.graph
    assert graph.summary().objects == 6 and graph.summary().rooms == 2
    represented = [o for view in graph.views.values() for o in view.represented_object_ids]
    assert sorted(represented) == sorted(graph.objects)  # 3D-Mem: every object in exactly one snapshot
    assert {r.room_type for r in graph.rooms.values()} == set(ROOM_TYPES)
    assert all(view.room_ids for view in graph.views.values())
    assert_links_consistent(graph)
    by_config = GraphBuilder(config(view_selector="3dmem", snapshots=fast), room_classifier=OracleRooms())
    for batch in BATCHES:
        feed(by_config, batch)
    assert by_config.graph == graph


def test_crop_embeddings_come_from_embed_crops_only_where_missing() -> None:
    calls: list[list[str]] = []

    def embed(rgb: np.ndarray, detections: list[Detection]) -> np.ndarray:
        calls.append([d.label for d in detections])
        return np.stack([unit(tuple(E[[p.label for p in SCENE].index(d.label)])) for d in detections])

    builder = GraphBuilder(config(), embed_crops=embed)
    feed(builder, (0,), with_embeddings=False)
    assert calls == [["stove", "fridge", "kettle"]]
    np.testing.assert_allclose(builder.graph.get_object("O2").embedding, unit(KETTLE.embedding), atol=1e-6)
    feed(builder, (1,))  # these detections carry embeddings: embed_crops is not called
    assert len(calls) == 1 and builder.graph.get_object("O0").n_detections == 2
    bad = GraphBuilder(config(), embed_crops=lambda rgb, detections: np.zeros((1, 4), np.float32))
    with pytest.raises(FormatError, match="embed_crops returned shape"):
        feed(bad, (0,), with_embeddings=False)


def test_frame_store_policies() -> None:
    everything = GraphBuilder(config())
    feed(everything, (0, 5))
    graph = everything.graph
    assert graph.has_frame_image(5) and not graph.get_frame_image(5).rgb.any()
    np.testing.assert_array_equal(graph.get_frame_image(0).instance_ids, render(0)[0].instance_ids)
    kettle = graph.get_object("O0")
    x0, y0, x1, y1 = kettle.best_crop.crop_box_xyxy
    np.testing.assert_array_equal(kettle.crop_instance_ids, render(0)[0].instance_ids[y0:y1, x0:x1])
    with_objects = GraphBuilder(config(frames=FrameStoreConfig(keep="with_objects", keep_instance_ids=False)))
    feed(with_objects, (0, 5))
    graph = with_objects.graph
    assert graph.n_frames_seen == 2 and not graph.has_frame_image(5) and graph.has_frame_image(0)
    assert not graph.get_frame_image(0).has_instance_ids and graph.get_object("O0").crop_instance_ids is None
    bounded = GraphBuilder(config(frames=FrameStoreConfig(max_frames=2, codec="jpeg")))
    for batch in BATCHES:
        feed(bounded, batch)
    graph = bounded.graph
    # Frames 0..4, views V0 and V2: the bound keeps the two selected views' frames.
    assert [f for f in graph.frame_indices if graph.has_frame_image(f)] == [0, 2]
    assert graph.get_view("V0").image.rgb_codec == "jpeg"
    assert np.abs(graph.get_view("V0").image.rgb.astype(int) - render(0)[0].rgb.astype(int)).mean() < 4
    raw = GraphBuilder(config(frames=FrameStoreConfig(codec="raw")))
    feed(raw, (0,))
    np.testing.assert_array_equal(raw.graph.get_frame_image(0).rgb, render(0)[0].rgb)


def test_bad_inputs_raise_typed_errors_before_changing_anything() -> None:
    builder = GraphBuilder(config())
    observation, detections = render(0)
    with pytest.raises(FormatError, match="2 observations but 1"):
        builder.update([observation, render(1)[0]], [detections])
    with pytest.raises(FormatError, match="frame 0 appears twice"):
        builder.update([observation, observation], [detections, detections])
    assert builder.graph.n_frames_seen == 0
    builder.update([observation], [detections])
    with pytest.raises(FormatError, match="frame 0 appears twice"):
        builder.update([observation], [detections])
    with pytest.raises(FormatError, match="FreeSpaceMap"):
        builder.update([], [], free_space=(np.ones((2, 2), bool), (0, 0), 0.1))  # type: ignore[arg-type]
    with pytest.raises(FormatError, match="Observation"):
        builder.update(["frame"], [[]])  # type: ignore[list-item]
    other_frame, other_detections = render(1)
    with pytest.raises(FormatError, match="detection 0 of frame 1 belongs to frame 0"):
        builder.update([render(2)[0], other_frame], [[], detections])
    with pytest.raises(FormatError, match="not a Detection"):
        builder.update([other_frame], [["sofa"]])  # type: ignore[list-item]
    assert builder.graph.n_frames_seen == 1 and builder.object_layer.frame_indices == (0,)


def test_object_merges_and_removals_reach_the_room_layer() -> None:
    # Twisted embeddings (cosine 0.74) stay below the association threshold, so the second
    # kitchen frame creates duplicates; the cleanup after the third frame merges them back
    # (overlap 1 > 0.5, cosine 0.74 > 0.5; equal confidence: newer into older).
    cfg = config(
        objects=ObjectLayerConfig(
            voxel_size_m=0.02,
            overlap_radius_m=0.05,
            sim_threshold=1.9,
            cleanup_every_frames=3,
            merge_overlap=0.5,
            merge_visual=0.5,
        )
    )
    builder = GraphBuilder(cfg, room_classifier=OracleRooms())
    feed(builder, (0,))
    feed(builder, (1,), twist=1.0)
    assert builder.graph.summary().objects == 6 and set(builder.room_layer.object_indices) == set(range(6))
    delta = feed(builder, (2,))
    assert delta.objects.removed == ids("O3", "O4", "O5") and delta.objects.added == ids("O6", "O7", "O8")
    graph = builder.graph
    assert sorted(o.index for o in graph.objects) == [0, 1, 2, 6, 7, 8]
    assert graph.get_object("O0").frame_indices == (0, 1) and graph.get_object("O0").n_detections == 2
    assert set(builder.room_layer.object_indices) == {0, 1, 2, 6, 7, 8}
    assert graph.get_room("R0").object_ids == ids("O0", "O1", "O2")
    assert_links_consistent(graph)


@pytest.fixture(scope="module")
def embedded_graph():
    """A 4-room embedded house, 4 views from the middle of each room, oracle perception."""
    from obsgraph.envs.embedded.catalog import BackgroundKind
    from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
    from obsgraph.envs.embedded.house import HouseConfig, generate_house
    from obsgraph.envs.embedded.navigation import NavGrid, NavGridConfig
    from obsgraph.envs.embedded.render import RenderConfig
    from obsgraph.perception.embedders import ColorHistogramEmbedder
    from obsgraph.perception.oracle import OracleDetector
    from obsgraph.perception.rooms import OracleRoomClassifier

    house = generate_house(0, HouseConfig(n_rooms=4))
    env = EmbeddedEnv(
        house, EmbeddedEnvConfig(rig=RigConfig(width=96, height=72), render=RenderConfig(backend="numpy"))
    )
    # Room segmentation runs on the walls' free space (furniture would split rooms).
    walls = [p for b in house.background if b.kind in (BackgroundKind.WALL, BackgroundKind.DOOR_FRAME) for p in b.parts]
    footprints = [(*p.min_corner[:2], *p.max_corner[:2]) for p in walls if p.min_corner[2] < 1.0]
    grid = NavGrid.from_footprints(footprints, house.bounds_xy, NavGridConfig(cell_size_m=0.1, agent_radius_m=0.05))
    room_of_instance = {o.instance_id: house.rooms[o.room_index].room_type for o in house.objects}
    oracle = OracleRoomClassifier(room_of_instance)
    embedder = ColorHistogramEmbedder()
    detector = OracleDetector(house.instance_labels)

    def classify(query: RoomQuery):
        return oracle.classify(
            list(query.object_labels),
            query.rgb,
            view_index=query.frame_index,
            view_instance_ids=dict(query.instance_ids),
        )

    cfg = GraphBuilderConfig(
        objects=ObjectLayerConfig(voxel_size_m=0.03, overlap_radius_m=0.06, sim_threshold=1.0, cleanup_every_frames=0),
        rooms=RoomLayerConfig(segmentation=RoomSegmentationConfig(door_width_m=0.9)),
    )
    builder = GraphBuilder(cfg, room_classifier=classify, embed_crops=embedder.embed_crops)
    for room in house.rooms:
        xy = env.nav.snap_to_largest_component(np.asarray(room.centre_xy))
        observations = [env.render_view(xy, yaw) for yaw in np.arange(4) * math.pi / 2]
        builder.update(
            observations,
            [detector.detect(o) for o in observations],
            free_space=FreeSpaceMap(grid.free_mask, grid.origin_xy, grid.cell_size_m),
        )
    env.close()
    return house, builder.graph, room_of_instance


def test_embedded_house_gives_typed_rooms_labelled_objects_and_linked_views(embedded_graph) -> None:
    house, graph, room_of_instance = embedded_graph
    assert sorted(r.room_type for r in graph.rooms.values()) == sorted(r.room_type for r in house.rooms)
    for room in graph.rooms.values():
        truth = house.room_at(np.asarray(room.centroid_xy))
        assert truth is not None and truth.room_type == room.room_type
        assert room.view_ids and room.object_ids
    assert graph.n_frames_seen == 16 and len(graph.objects) >= 20
    assert all(obj.label == house.label_of(obj.instance_id) for obj in graph.objects.values())
    assigned = [obj for obj in graph.objects.values() if obj.room_id is not None]
    assert len(assigned) >= 0.9 * len(graph.objects)
    assert all(graph.rooms[obj.room_id].room_type == room_of_instance[obj.instance_id] for obj in assigned)
    assert all(view.room_ids for view in graph.views.values())
    assert_links_consistent(graph)
