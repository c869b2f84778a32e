"""The scene-graph container: node records, lookups, two-way links, read-only views, equality, codecs.

The graph is built by hand: frames 3, 5 and 8; objects O0 (sofa), O1 (table), O2 (lamp) and O4
(bed; index 3 is a hole left by a merge); views V3 and V5; a kitchen R0 with O0, O1 and both
views, and a bedroom R1 with O4 and V5.
"""

from __future__ import annotations

import dataclasses
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from obsgraph.core import FormatError, Intrinsics, NodeId, NodeNotFound, camera_pose_from_yaw_pitch
from obsgraph.core.ids import object_id, room_id, view_id
from obsgraph.graph.objects import ClassVote, InstanceVote, ObjectCrop
from obsgraph.graph.scene_graph import (
    FrameImage,
    FrameRecord,
    GraphSummary,
    ObjectNode,
    RoomNode,
    SceneGraph,
    ViewNode,
    decode_instance_ids,
    decode_rgb,
    encode_instance_ids,
    encode_rgb,
)

K = Intrinsics.from_hfov(16, 12, 90.0)
ROOM_TYPES = ("kitchen", "bedroom")


def rgb_of(frame_index: int) -> np.ndarray:
    return np.random.default_rng(frame_index).integers(0, 256, (12, 16, 3), dtype=np.uint8)


def ids_of(frame_index: int) -> np.ndarray:
    ids = np.zeros((12, 16), np.int32)
    ids[2:6, 3:9] = 10 + frame_index
    return ids


def frame_record(frame_index: int, with_image: bool = True) -> FrameRecord:
    image = FrameImage.encode(frame_index, rgb_of(frame_index), ids_of(frame_index)) if with_image else None
    pose = camera_pose_from_yaw_pitch([0.1 * frame_index, 0.0, 1.2], yaw=0.2 * frame_index)
    return FrameRecord(frame_index, 0.5 * frame_index, pose, K, image)


def object_node(index: int, label: str, frames: tuple[int, ...], room: int | None, **overrides) -> ObjectNode:
    pixels = rgb_of(frames[0])[1:7, 2:10].copy()
    pixels.setflags(write=False)
    crop = ObjectCrop(frames[0], (3, 2, 9, 6), (2, 1, 10, 7), 24, 0.9, False, pixels)
    points = np.array([[2.0, 0.1 * index, 0.5], [2.1, 0.1 * index, 0.6]], np.float32)
    points.setflags(write=False)
    fields = dict(
        id=object_id(index),
        label=label,
        class_votes=(ClassVote(label, len(frames), 0.9 * len(frames)),),
        instance_votes=(InstanceVote(100 + index, len(frames)),),
        confidence=0.9,
        bbox_min=points.min(axis=0).astype(np.float64),
        bbox_max=points.max(axis=0).astype(np.float64),
        points=points,
        embedding=None,
        n_detections=len(frames),
        frame_indices=frames,
        room_id=None if room is None else room_id(room),
        room_posterior={"kitchen": 0.8, "bedroom": 0.2} if room != 1 else {"kitchen": 0.1, "bedroom": 0.9},
        best_crop=crop,
        crop_instance_ids=ids_of(frames[0])[1:7, 2:10],
    )
    fields.update(overrides)
    return ObjectNode(**fields)


def view_node(
    frame: FrameRecord, objects: tuple[int, ...], represented: tuple[int, ...], rooms: tuple[int, ...]
) -> ViewNode:
    return ViewNode(
        id=view_id(frame.frame_index),
        frame_index=frame.frame_index,
        time_s=frame.time_s,
        world_T_cam=frame.world_T_cam,
        intrinsics=frame.intrinsics,
        object_ids=tuple(object_id(o) for o in objects),
        represented_object_ids=tuple(object_id(o) for o in represented),
        room_ids=tuple(room_id(r) for r in rooms),
        image=frame.image,
    )


def room_node(index: int, room_type: str, objects: tuple[int, ...], views: tuple[int, ...]) -> RoomNode:
    x0 = 4.0 * index
    return RoomNode(
        id=room_id(index),
        name=room_type,
        room_type=room_type,
        region_label=index + 1,
        area_m2=16.0,
        centroid_xy=(x0 + 2.0, 2.0),
        bbox_min_xy=(x0, 0.0),
        bbox_max_xy=(x0 + 4.0, 4.0),
        type_scores={t: float(t == room_type) for t in ROOM_TYPES},
        object_ids=tuple(object_id(o) for o in objects),
        view_ids=tuple(view_id(v) for v in views),
    )


def make_parts() -> dict[str, list]:
    frames = [frame_record(3), frame_record(5), frame_record(8, with_image=False)]
    return {
        "rooms": [room_node(0, "kitchen", (0, 1), (3, 5)), room_node(1, "bedroom", (4,), (5,))],
        "views": [view_node(frames[0], (0, 1), (0, 1), (0,)), view_node(frames[1], (1, 2, 4), (2, 4), (0, 1))],
        "objects": [
            object_node(0, "sofa", (3,), 0),
            object_node(1, "table", (3, 5), 0),
            object_node(2, "lamp", (5, 8), None),
            object_node(4, "bed", (5,), 1),
        ],
        "frames": frames,
    }


def make_graph(**replace: list) -> SceneGraph:
    parts = make_parts()
    parts.update(replace)
    return SceneGraph(parts["rooms"], parts["views"], parts["objects"], parts["frames"], ROOM_TYPES)


def ids(nodes) -> list[str]:
    return [str(node.id) for node in nodes]


def test_lookups_by_id_and_by_text() -> None:
    graph = make_graph()
    assert graph.summary() == GraphSummary(rooms=2, views=2, frames_seen=3, objects=4)
    assert ids(graph.rooms.values()) == ["R0", "R1"] and ids(graph.views.values()) == ["V3", "V5"]
    assert ids(graph.objects.values()) == ["O0", "O1", "O2", "O4"]
    assert graph.get_node("V5") is graph.views[view_id(5)] and graph.get_node(object_id(4)).label == "bed"
    assert graph.has_node(" R1") and not graph.has_node("O3") and graph.find_node("V8") is None
    assert graph.get_room("R0").name == "kitchen" and graph.get_object("O2").room_id is None
    with pytest.raises(NodeNotFound, match="O3 is not a node"):
        graph.get_node("O3")
    with pytest.raises(NodeNotFound, match="O0 is not a room"):
        graph.get_room("O0")  # an id of another layer
    with pytest.raises(FormatError, match="not a node id"):
        graph.find_node("X9")
    assert graph.frame_indices == (3, 5, 8) and graph.n_frames_seen == 3 and graph.room_types == ROOM_TYPES


def test_relations_agree_in_both_directions() -> None:
    graph = make_graph()
    assert ids(graph.views_of_room("R0")) == ["V3", "V5"] and ids(graph.views_of_room("R1")) == ["V5"]
    assert ids(graph.objects_of_room("R0")) == ["O0", "O1"] and ids(graph.objects_of_room("R1")) == ["O4"]
    assert ids(graph.objects_of_view("V5")) == ["O1", "O2", "O4"] and ids(graph.rooms_of_view("V5")) == ["R0", "R1"]
    assert ids(graph.views_of_object("O1")) == ["V3", "V5"] and ids(graph.views_of_object("O0")) == ["V3"]
    assert graph.room_of_object("O4").id == room_id(1) and graph.room_of_object("O2") is None
    assert graph.classes_of_views(["V3"]) == frozenset({"sofa", "table"})
    assert graph.classes_of_views([view_id(3), "V5"]) == frozenset({"sofa", "table", "lamp", "bed"})
    assert graph.classes_of_views([]) == frozenset()
    for view in graph.views.values():
        for room in graph.rooms_of_view(view.id):
            assert view.id in room.view_ids
    with pytest.raises(NodeNotFound):
        graph.views_of_object("V3")


def test_the_graph_is_read_only() -> None:
    graph = make_graph()
    with pytest.raises(TypeError):
        graph.rooms[room_id(7)] = graph.rooms[room_id(0)]  # type: ignore[index]
    with pytest.raises(TypeError):
        graph.frames[9] = graph.frames[3]  # type: ignore[index]
    obj = graph.get_object("O1")
    with pytest.raises(dataclasses.FrozenInstanceError):
        obj.label = "chair"  # type: ignore[misc]
    with pytest.raises(TypeError):
        obj.room_posterior["kitchen"] = 1.0  # type: ignore[index]
    with pytest.raises(ValueError, match="read-only"):
        obj.points[0, 0] = 9.0
    with pytest.raises(ValueError, match="read-only"):
        graph.get_frame_image(3).rgb[0, 0, 0] = 1
    with pytest.raises(TypeError):
        hash(graph)


def test_frame_images_decode_to_the_frames() -> None:
    graph = make_graph()
    image = graph.get_frame_image(5)
    np.testing.assert_array_equal(image.rgb, rgb_of(5))
    np.testing.assert_array_equal(image.instance_ids, ids_of(5))
    assert image.has_instance_ids and image.instance_ids.dtype == np.int32
    assert graph.views[view_id(5)].image is image
    assert graph.has_frame_image(3) and not graph.has_frame_image(8) and graph.find_frame_image(8) is None
    with pytest.raises(NodeNotFound, match="not kept"):
        graph.get_frame_image(8)
    with pytest.raises(NodeNotFound, match="never fused"):
        graph.get_frame_image(9)
    np.testing.assert_allclose(graph.get_object("O1").center, [2.05, 0.1, 0.55], atol=1e-6)
    assert graph.get_object("O4").instance_id == 104


def test_equality_compares_every_field_and_array() -> None:
    assert make_graph() == make_graph()
    parts = make_parts()
    moved = parts["objects"][1].points.copy()
    moved[0, 2] += 1e-6
    changed = dataclasses.replace(parts["objects"][1], points=moved)
    assert make_graph(objects=[parts["objects"][0], changed, *parts["objects"][2:]]) != make_graph()
    assert changed != parts["objects"][1] and parts["objects"][0] == make_parts()["objects"][0]
    view = parts["views"][0]
    turned = dataclasses.replace(view, world_T_cam=camera_pose_from_yaw_pitch([0.3, 0.0, 1.2], yaw=0.61))
    assert turned != view
    other_image = dataclasses.replace(view, image=FrameImage.encode(3, rgb_of(4)))
    assert other_image != view
    recropped = dataclasses.replace(parts["objects"][0], crop_instance_ids=None)
    assert recropped != parts["objects"][0]
    assert make_graph() != SceneGraph()


def test_inconsistent_links_are_rejected() -> None:
    parts = make_parts()
    rooms, views, objects, frames = parts["rooms"], parts["views"], parts["objects"], parts["frames"]
    lonely_room = dataclasses.replace(rooms[1], view_ids=())
    with pytest.raises(FormatError, match="V5 is assigned to R1, which does not list it"):
        make_graph(rooms=[rooms[0], lonely_room])
    extra_view = dataclasses.replace(rooms[1], view_ids=(view_id(3), view_id(5)))
    with pytest.raises(FormatError, match="R1 lists V3"):
        make_graph(rooms=[rooms[0], extra_view])
    with pytest.raises(FormatError, match="R0 lists O2"):
        make_graph(
            rooms=[dataclasses.replace(rooms[0], object_ids=(object_id(0), object_id(1), object_id(2))), rooms[1]]
        )
    with pytest.raises(FormatError, match="O4 is assigned to R1, which does not list it"):
        make_graph(rooms=[rooms[0], dataclasses.replace(rooms[1], object_ids=())])
    with pytest.raises(FormatError, match=r"V5 sees objects \['O4'\]"):
        make_graph(objects=objects[:3], rooms=[rooms[0], dataclasses.replace(rooms[1], object_ids=())])
    with pytest.raises(FormatError, match="frame 5, which the graph has no record of"):
        make_graph(frames=[frames[0], frames[2]])
    with pytest.raises(FormatError, match="appears twice"):
        make_graph(objects=[*objects, objects[0]])
    with pytest.raises(FormatError, match="room posterior"):
        make_graph(
            objects=[dataclasses.replace(objects[0], room_posterior={"bedroom": 0.5, "kitchen": 0.5}), *objects[1:]]
        )
    with pytest.raises(FormatError, match="must show frame 5"):
        dataclasses.replace(views[1], frame_index=3)
    with pytest.raises(FormatError, match="distinct and ascending"):
        dataclasses.replace(views[1], object_ids=(object_id(2), object_id(1)))
    with pytest.raises(FormatError, match="room id"):
        dataclasses.replace(objects[0], room_id=view_id(3))
    with pytest.raises(FormatError, match="did not detect it"):
        dataclasses.replace(objects[0], frame_indices=(5,))
    with pytest.raises(FormatError, match="float32"):
        dataclasses.replace(objects[0], points=objects[0].points.astype(np.float64))
    with pytest.raises(FormatError, match="bbox_min must be float64"):
        dataclasses.replace(objects[0], bbox_min=np.zeros(2))
    with pytest.raises(FormatError, match="expected RoomNode"):
        SceneGraph(rooms=[views[0]])  # type: ignore[list-item]


def test_rgb_codecs() -> None:
    rgb = rgb_of(1)
    for codec in ("raw", "zlib"):
        payload = encode_rgb(rgb, codec)
        np.testing.assert_array_equal(decode_rgb(payload, codec, 12, 16), rgb)
    flat = np.zeros((120, 160, 3), np.uint8)
    assert len(encode_rgb(flat, "zlib")) < len(encode_rgb(flat, "raw")) / 50 == 1152
    smooth = np.broadcast_to(np.linspace(0, 255, 16).astype(np.uint8)[None, :, None], (12, 16, 3))
    lossy = decode_rgb(encode_rgb(smooth, "jpeg", 95), "jpeg", 12, 16).astype(int)
    assert np.abs(lossy - smooth).max() <= 8
    with pytest.raises(FormatError, match="864 bytes, got 576"):
        decode_rgb(encode_rgb(rgb, "zlib"), "zlib", 12, 24)
    with pytest.raises(FormatError, match="decompress"):
        decode_rgb(b"not zlib", "zlib", 12, 16)
    with pytest.raises(FormatError, match="JPEG"):
        decode_rgb(b"not a jpeg", "jpeg", 12, 16)
    with pytest.raises(FormatError, match="unknown image codec"):
        encode_rgb(rgb, "gif")  # type: ignore[arg-type]
    with pytest.raises(FormatError, match="uint8"):
        encode_rgb(rgb.astype(np.float32), "zlib")  # type: ignore[arg-type]


def test_instance_id_codecs_are_lossless() -> None:
    small = ids_of(2)
    codec, payload = encode_instance_ids(small)
    assert codec == "zlib-u16"
    np.testing.assert_array_equal(decode_instance_ids(payload, codec, 12, 16), small)
    large = small.copy()
    large[0, 0] = 70_000
    codec, payload = encode_instance_ids(large)
    assert codec == "zlib-i32"
    np.testing.assert_array_equal(decode_instance_ids(payload, codec, 12, 16), large)
    with pytest.raises(FormatError, match="need 256 bytes, got 768"):
        decode_instance_ids(payload, codec, 16, 4)
    with pytest.raises(FormatError, match="unknown instance-id codec"):
        decode_instance_ids(payload, "png16", 12, 16)  # type: ignore[arg-type]
    with pytest.raises(FormatError, match="2-D integer"):
        encode_instance_ids(np.zeros((2, 2, 2), np.int32))
    with pytest.raises(FormatError, match="given together"):
        FrameImage(0, 12, 16, "zlib", b"", "zlib-u16", None)


def test_frame_images_compare_by_content() -> None:
    image = FrameImage.encode(3, rgb_of(3), ids_of(3))
    recompressed = FrameImage(
        3, 12, 16, "zlib", zlib.compress(rgb_of(3).tobytes(), 9), image.instance_ids_codec, image.instance_ids_payload
    )
    assert recompressed == image and recompressed.rgb_payload != image.rgb_payload
    assert FrameImage.encode(3, rgb_of(3)) != image  # without instance ids
    assert FrameImage.encode(3, rgb_of(4), ids_of(3)) != image
    assert FrameImage.encode(3, rgb_of(3), ids_of(3), codec="raw") != image  # another codec
    assert image.nbytes == len(image.rgb_payload) + len(image.instance_ids_payload)


@settings(max_examples=30, deadline=None)
@given(
    st.lists(st.integers(-(2**31), 2**31 - 1), min_size=6, max_size=6),
    st.sampled_from([(1, 6), (2, 3), (3, 2)]),
)
def test_any_instance_ids_round_trip(values: list[int], shape: tuple[int, int]) -> None:
    ids = np.asarray(values, np.int32).reshape(shape)
    codec, payload = encode_instance_ids(ids)
    assert codec == ("zlib-u16" if ids.min() >= 0 and ids.max() <= 65535 else "zlib-i32")
    decoded = decode_instance_ids(payload, codec, *shape)
    assert decoded.dtype == np.int32
    np.testing.assert_array_equal(decoded, ids)


def test_node_ids_print_as_layer_letters() -> None:
    graph = make_graph()
    assert [str(v) for v in graph.get_room("R0").view_ids] == ["V3", "V5"]
    assert repr(graph) == "SceneGraph(2 rooms, 2 views, 4 objects, 3 frames)"
    assert NodeId.parse("V5") in graph.views
