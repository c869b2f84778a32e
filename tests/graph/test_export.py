"""The networkx and Spark-DSG exports (obsgraph.graph.export): written, loaded back with networkx
and spark_dsg, and compared node by node and edge by edge with the scene graph.

The graph is helpers.tour_graph's: two rooms, 13 views, 26 objects of an embedded tour, saved
with its images. What an export should hold is derived here from the SceneGraph's records, not
from the export's own code.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers.tour_graph import saved_tour_graph

from obsgraph.core import BackendUnavailable, ConfigError, FormatError, Pose
from obsgraph.graph import export as graph_export
from obsgraph.graph.export import (
    EDGE_KINDS,
    NODE_LINK_FORMAT,
    SPARK_DSG_VIEWS_LAYER,
    node_link_data,
    to_networkx,
    to_spark_dsg,
    write_export,
)
from obsgraph.graph.scene_graph import SceneGraph


@pytest.fixture(scope="module")
def graph_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return saved_tour_graph(tmp_path_factory.mktemp("export"))


@pytest.fixture(scope="module")
def graph(graph_dir: Path) -> SceneGraph:
    return SceneGraph.load(graph_dir)


def expected_edges(graph: SceneGraph) -> dict[tuple[str, str], dict[str, Any]]:
    """``(parent, child) -> attributes`` of every hierarchy edge, from the graph's records."""
    edges: dict[tuple[str, str], dict[str, Any]] = {}
    for room in graph.rooms.values():
        for v in room.view_ids:
            edges[str(room.id), str(v)] = {"kind": "room-view"}
        for o in room.object_ids:
            edges[str(room.id), str(o)] = {"kind": "room-object"}
    for view in graph.views.values():
        for o in set(view.object_ids) | set(view.represented_object_ids):
            edges[str(view.id), str(o)] = {
                "kind": "view-object",
                "sees": o in view.object_ids,
                "represents": o in view.represented_object_ids,
            }
    return edges


def room_height_range(graph: SceneGraph, room_id: str) -> tuple[float, float]:
    """The height range a room's position is the middle of: its objects' boxes and views' cameras."""
    heights = [z for o in graph.objects_of_room(room_id) for z in (o.bbox_min[2], o.bbox_max[2])]
    heights += [v.camera_position[2] for v in graph.views_of_room(room_id)]
    return float(min(heights)), float(max(heights))


def test_the_tour_graph_has_what_the_exports_must_carry(graph: SceneGraph) -> None:
    """The fixture exercises every edge kind, both view-object flags and views in two rooms."""
    kinds = {attributes["kind"] for attributes in expected_edges(graph).values()}
    assert kinds == set(EDGE_KINDS)
    flags = {(a["sees"], a["represents"]) for a in expected_edges(graph).values() if a["kind"] == "view-object"}
    assert flags == {(True, True), (True, False), (False, True)}
    assert any(len(view.room_ids) == 2 for view in graph.views.values())
    assert all(obj.embedding is not None for obj in graph.objects.values())


# ------------------------------------------------------------------------------------- networkx


def test_node_link_json_loads_in_networkx_with_every_node_edge_and_attribute(
    graph: SceneGraph, graph_dir: Path, tmp_path: Path
) -> None:
    networkx = pytest.importorskip("networkx")
    out = write_export(graph, tmp_path / "graph.json", "networkx")
    loaded = networkx.node_link_graph(json.loads(out.read_text()), edges="edges")

    assert isinstance(loaded, networkx.DiGraph) and not loaded.is_multigraph()
    assert loaded.graph["format"] == NODE_LINK_FORMAT and loaded.graph["room_types"] == list(graph.room_types)
    layers = [data["layer"] for _, data in loaded.nodes(data=True)]
    assert (layers.count("room"), layers.count("view"), layers.count("object")) == (
        len(graph.rooms),
        len(graph.views),
        len(graph.objects),
    )
    assert set(loaded.nodes) == {str(i) for table in (graph.rooms, graph.views, graph.objects) for i in table}
    assert {(s, t): d for s, t, d in loaded.edges(data=True)} == expected_edges(graph)

    for room in graph.rooms.values():
        data = loaded.nodes[str(room.id)]
        assert (data["name"], data["type"], data["region_label"]) == (room.name, room.room_type, room.region_label)
        assert data["centroid_xy"] == list(room.centroid_xy) and data["area_m2"] == room.area_m2
        assert (data["bbox_min_xy"], data["bbox_max_xy"]) == (list(room.bbox_min_xy), list(room.bbox_max_xy))
        assert data["type_scores"] == dict(room.type_scores)
        z_min, z_max = room_height_range(graph, str(room.id))
        assert data["position"] == [*room.centroid_xy, (z_min + z_max) / 2.0]
    for view in graph.views.values():
        data = loaded.nodes[str(view.id)]
        assert data["position"] == view.camera_position.tolist() == data["camera_position"]
        assert np.array_equal(np.array(data["world_T_cam"]), view.world_T_cam.matrix)
        assert data["intrinsics"] == view.intrinsics.to_dict()
        assert (data["frame_index"], data["time_s"]) == (view.frame_index, view.time_s)
        assert (graph_dir / data["image"]).is_file()  # relative to the graph folder
    for obj in graph.objects.values():
        data = loaded.nodes[str(obj.id)]
        assert data["label"] == obj.label and data["confidence"] == obj.confidence
        assert data["position"] == obj.center.tolist() == data["center"]
        assert (data["bbox_min"], data["bbox_max"]) == (obj.bbox_min.tolist(), obj.bbox_max.tolist())
        assert data["frame_indices"] == list(obj.frame_indices) and data["n_points"] == len(obj.points)
        assert data["class_votes"][0][0] == obj.label and data["room_posterior"] == dict(obj.room_posterior)
        assert data["best_crop"]["frame_index"] == obj.best_crop.frame_index
        assert (graph_dir / data["crop"]).is_file()

    direct = to_networkx(graph)
    assert dict(direct.nodes(data=True)) == dict(loaded.nodes(data=True))
    assert list(direct.edges(data=True)) == list(loaded.edges(data=True))


def test_the_hierarchy_reads_as_parents_and_children_in_networkx(graph: SceneGraph) -> None:
    pytest.importorskip("networkx")
    loaded = to_networkx(graph)
    for view in graph.views.values():
        assert set(loaded.predecessors(str(view.id))) == {str(r) for r in view.room_ids}
    for obj in graph.objects.values():
        parents = set(loaded.predecessors(str(obj.id)))
        assert {str(v.id) for v in graph.views_of_object(obj.id)} <= parents
        assert (str(obj.room_id) in parents) == (obj.room_id is not None)


def variant(graph: SceneGraph) -> SceneGraph:
    """``graph`` with its first room untyped, its first object in no room and its first view
    without an image."""
    first_room, first_object, first_view = (next(iter(t)) for t in (graph.rooms, graph.objects, graph.views))
    owner = graph.objects[first_object].room_id
    rooms = [
        dataclasses.replace(
            room,
            room_type=None if room.id == first_room else room.room_type,
            object_ids=tuple(o for o in room.object_ids if o != first_object) if room.id == owner else room.object_ids,
        )
        for room in graph.rooms.values()
    ]
    objects = [dataclasses.replace(o, room_id=None) if o.id == first_object else o for o in graph.objects.values()]
    views = [dataclasses.replace(v, image=None) if v.id == first_view else v for v in graph.views.values()]
    return SceneGraph(rooms, views, objects, graph.frames.values(), graph.room_types, graph.room_segmentation)


def test_an_object_in_no_room_a_view_without_image_and_an_untyped_room(graph: SceneGraph) -> None:
    changed = variant(graph)
    document = node_link_data(changed)
    nodes = {node["id"]: node for node in document["nodes"]}
    first_room, first_object, first_view = (str(next(iter(t))) for t in (graph.rooms, graph.objects, graph.views))
    assert nodes[first_room]["type"] is None and nodes[first_view]["image"] is None
    assert not [e for e in document["edges"] if e["target"] == first_object and e["kind"] == "room-object"]
    assert len(document["edges"]) == len(expected_edges(graph)) - 1
    dsg = pytest.importorskip("spark_dsg")
    scene = to_spark_dsg(changed)
    room = scene.get_node(dsg.NodeSymbol("R", next(iter(graph.rooms)).index)).attributes
    assert room.semantic_label == dsg.SemanticNodeAttributes.NO_SEMANTIC_LABEL
    assert scene.num_edges() == len(expected_edges(graph)) - 1


# ------------------------------------------------------------------------------------ Spark-DSG


@pytest.mark.parametrize("suffix", [".sparkdsg", ".json"])
def test_spark_dsg_file_loads_with_layers_symbols_attributes_and_edges(
    graph: SceneGraph, tmp_path: Path, suffix: str
) -> None:
    dsg = pytest.importorskip("spark_dsg")
    out = write_export(graph, tmp_path / f"graph{suffix}", "spark-dsg")
    scene = dsg.DynamicSceneGraph.load(str(out))

    objects, rooms = scene.get_layer(dsg.DsgLayers.OBJECTS), scene.get_layer(dsg.DsgLayers.ROOMS)
    views = scene.get_layer(SPARK_DSG_VIEWS_LAYER)
    assert (rooms.num_nodes(), views.num_nodes(), objects.num_nodes()) == (
        len(graph.rooms),
        len(graph.views),
        len(graph.objects),
    )
    assert scene.num_nodes() == len(graph.rooms) + len(graph.views) + len(graph.objects)
    assert scene.get_layer(dsg.DsgLayers.PLACES).num_nodes() == 0
    assert views.key.layer > objects.key.layer and views.key.layer < rooms.key.layer  # between, as a parent
    metadata = dict(scene.metadata.get())
    assert metadata["format"] == NODE_LINK_FORMAT and metadata["room_types"] == list(graph.room_types)
    records = {node["id"]: {k: v for k, v in node.items() if k != "id"} for node in node_link_data(graph)["nodes"]}

    object_names = scene.get_labelspace(dsg.DsgLayers.OBJECTS).labels_to_names
    for obj in graph.objects.values():
        node = scene.get_node(dsg.NodeSymbol("O", obj.id.index))
        attributes = node.attributes
        assert node.id.str() == str(obj.id) and isinstance(attributes, dsg.ObjectNodeAttributes)
        assert np.allclose(attributes.position, obj.center, rtol=0, atol=1e-12)
        assert attributes.name == obj.label and object_names[attributes.semantic_label] == obj.label
        assert np.allclose(attributes.bounding_box.min, obj.bbox_min, atol=1e-5)
        assert np.allclose(attributes.bounding_box.max, obj.bbox_max, atol=1e-5)
        assert np.allclose(attributes.semantic_feature[:, 0], obj.embedding, atol=1e-7)
        last_s = max(graph.frames[f].time_s for f in obj.frame_indices)
        assert attributes.last_update_time_ns == round(last_s * 1e9)
        assert _close(dict(attributes.metadata.get()), records[str(obj.id)])
    room_types = scene.get_labelspace(dsg.DsgLayers.ROOMS).labels_to_names
    for room in graph.rooms.values():
        attributes = scene.get_node(dsg.NodeSymbol("R", room.id.index)).attributes
        assert isinstance(attributes, dsg.RoomNodeAttributes)
        assert attributes.name == room.name and room_types[attributes.semantic_label] == room.room_type
        z_min, z_max = room_height_range(graph, str(room.id))
        assert np.allclose(attributes.position, [*room.centroid_xy, (z_min + z_max) / 2.0], atol=1e-12)
        assert np.allclose(attributes.bounding_box.min, [*room.bbox_min_xy, z_min], atol=1e-5)
        assert np.allclose(attributes.bounding_box.max, [*room.bbox_max_xy, z_max], atol=1e-5)
        probabilities = attributes.semantic_class_probabilities
        assert max(probabilities, key=probabilities.get) == room.room_type
        assert math.isclose(sum(probabilities.values()), 1.0)
        assert _close(dict(attributes.metadata.get()), records[str(room.id)])
    for view in graph.views.values():
        node = scene.get_node(dsg.NodeSymbol("V", view.id.index))
        attributes = node.attributes
        assert node.layer == views.key and isinstance(attributes, dsg.AgentNodeAttributes)
        assert np.allclose(attributes.position, view.camera_position, atol=1e-12)
        q = attributes.world_R_body
        assert Pose.from_quaternion(view.camera_position, [q.x, q.y, q.z, q.w]).is_close(view.world_T_cam, atol=1e-9)
        assert math.isclose(attributes.timestamp.total_seconds(), view.time_s, abs_tol=1e-6)
        assert {dsg.NodeSymbol(p).str() for p in node.parents()} == {str(r) for r in view.room_ids}
        assert _close(dict(attributes.metadata.get()), records[str(view.id)])

    def name(node_id: int) -> str:
        return dsg.NodeSymbol(node_id).str()

    edges = {frozenset((name(e.source), name(e.target))): dict(e.info.metadata.get()) for e in scene.interlayer_edges}
    assert edges == {frozenset(pair): attributes for pair, attributes in expected_edges(graph).items()}
    assert scene.num_edges() == len(expected_edges(graph))


def _close(found: Any, expected: Any) -> bool:
    """JSON-like equality with floats within 1e-12 (relative; Spark-DSG re-prints metadata)."""
    if isinstance(expected, dict):
        return (
            isinstance(found, dict)
            and found.keys() == expected.keys()
            and all(_close(found[k], expected[k]) for k in expected)
        )
    if isinstance(expected, list):
        return (
            isinstance(found, list)
            and len(found) == len(expected)
            and all(_close(f, e) for f, e in zip(found, expected))
        )
    if isinstance(expected, float):
        return isinstance(found, (int, float)) and math.isclose(found, expected, rel_tol=1e-12, abs_tol=1e-15)
    return bool(found == expected)


def test_an_empty_graph_exports_empty_layers(tmp_path: Path) -> None:
    document = node_link_data(SceneGraph())
    assert (document["nodes"], document["edges"]) == ([], [])
    dsg = pytest.importorskip("spark_dsg")
    scene = dsg.DynamicSceneGraph.load(str(write_export(SceneGraph(), tmp_path / "empty.sparkdsg", "spark-dsg")))
    assert scene.num_nodes() == 0 and scene.has_layer(SPARK_DSG_VIEWS_LAYER)


# ------------------------------------------------------------------------------------ refusals


def test_missing_backends_name_the_install_command(
    graph: SceneGraph, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setitem(sys.modules, "networkx", None)  # an import of it raises ImportError
    monkeypatch.setitem(sys.modules, "spark_dsg", None)
    with pytest.raises(BackendUnavailable, match=r"networkx.*pip install 'obsgraph\[export\]'"):
        to_networkx(graph)
    with pytest.raises(BackendUnavailable, match=r"spark_dsg.*pip install 'obsgraph\[export\]'"):
        write_export(graph, tmp_path / "graph.sparkdsg", "spark-dsg")
    assert not (tmp_path / "graph.sparkdsg").exists()
    write_export(graph, tmp_path / "graph.json", "networkx")  # writing node-link JSON needs no networkx
    assert json.loads((tmp_path / "graph.json").read_text())["graph"]["format"] == NODE_LINK_FORMAT


def test_bad_targets_formats_and_numbers_are_refused(graph: SceneGraph, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"\.sparkdsg, \.json, \.bson.*'graph\.dsg'"):
        write_export(graph, tmp_path / "graph.dsg", "spark-dsg")
    with pytest.raises(ConfigError, match="unknown export format 'graphml'"):
        write_export(graph, tmp_path / "graph.xml", "graphml")  # type: ignore[arg-type]
    with pytest.raises(FormatError, match="is a folder"):
        write_export(graph, tmp_path, "networkx")
    with pytest.raises(FormatError, match="non-finite"):
        write_export(with_nan(graph), tmp_path / "broken.json", "networkx")
    assert not list(tmp_path.iterdir())


def with_nan(graph: SceneGraph) -> SceneGraph:
    """``graph`` with a NaN confidence on its first object."""
    first, *others = graph.objects.values()
    return SceneGraph(
        graph.rooms.values(),
        graph.views.values(),
        [dataclasses.replace(first, confidence=math.nan), *others],
        graph.frames.values(),
        graph.room_types,
        graph.room_segmentation,
    )


def test_spark_dsg_refuses_a_non_finite_number_too(graph: SceneGraph, tmp_path: Path) -> None:
    pytest.importorskip("spark_dsg")
    with pytest.raises(FormatError, match="non-finite"):
        write_export(with_nan(graph), tmp_path / "broken.sparkdsg", "spark-dsg")
    assert not list(tmp_path.iterdir())


def test_a_failed_write_keeps_the_previous_file_and_leaves_no_temporary(
    graph: SceneGraph, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "graph.json"
    out.write_text("previous")

    def fail(*args: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(graph_export.os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        write_export(graph, out, "networkx")
    assert out.read_text() == "previous" and [p.name for p in tmp_path.iterdir()] == ["graph.json"]
