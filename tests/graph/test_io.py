"""Persistence and export: exact save/load round trips, resuming a builder, versions, atomic writes.

The two-room scene of :mod:`helpers.two_room_scene` (a kitchen and a bedroom behind a wall) is
fused in three batches by a builder with a ground-truth room classifier.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from helpers.two_room_scene import CAMERAS, ROOM_TYPES, OracleRooms, TwoRoomScene

from obsgraph import __version__
from obsgraph.core import FormatError, Intrinsics
from obsgraph.core.ids import view_id
from obsgraph.graph import io as graph_io
from obsgraph.graph.builder import FrameStoreConfig, GraphBuilder
from obsgraph.graph.io import GRAPH_FILE, export_json, load_builder_state, load_graph, save_graph
from obsgraph.graph.scene_graph import SceneGraph
from obsgraph.graph.snapshots import SnapshotConfig
from obsgraph.graph.views import SelectedView, ViewSelection, ViewSelectorState, visibility_matrix

#: The scene's rendering for these tests: noisy colours (an image store must keep every bit),
#: the object layer's cleanup every 4 frames.
SCENE_RIG = TwoRoomScene(Intrinsics.from_hfov(120, 90, 90.0), noisy_rgb=True, cleanup_every_frames=4)
render, config, feed = SCENE_RIG.render, SCENE_RIG.config, SCENE_RIG.feed
classify = OracleRooms(likelihood=0.8)
BATCHES = ((0, 1), (2, 3), (4, 6))


def built(batches=BATCHES, **overrides) -> GraphBuilder:
    builder = GraphBuilder(config(**overrides), room_classifier=classify)
    for batch in batches:
        feed(builder, batch)
    return builder


def test_graph_round_trip_is_exact(tmp_path: Path) -> None:
    graph = built().graph
    assert graph.summary().rooms == 2 and graph.summary().views >= 2 and graph.summary().objects == 6
    save_graph(graph, tmp_path / "graph")
    loaded = load_graph(tmp_path / "graph")
    assert loaded == graph
    assert list(loaded.views) == list(graph.views) and list(loaded.objects) == list(graph.objects)
    for frame_index in graph.frame_indices:
        np.testing.assert_array_equal(loaded.get_frame_image(frame_index).rgb, render(frame_index)[0].rgb)
        np.testing.assert_array_equal(
            loaded.get_frame_image(frame_index).instance_ids, render(frame_index)[0].instance_ids
        )
    for node in graph.objects.values():
        twin = loaded.get_object(node.id)
        np.testing.assert_array_equal(twin.best_crop.pixels, node.best_crop.pixels)
        np.testing.assert_array_equal(twin.points, node.points)
        assert twin.room_posterior == node.room_posterior and twin.embedding.dtype == np.float32
    files = sorted(p.relative_to(tmp_path / "graph").as_posix() for p in (tmp_path / "graph").rglob("*"))
    assert {
        "graph.json",
        "arrays.npz",
        "images/frame_000000.png",
        "images/frame_000000_ids.png",
        "images/crop_O0.png",
        "images/crop_O0_ids.png",
    } <= set(files)
    document = json.loads((tmp_path / "graph" / GRAPH_FILE).read_text())
    assert (document["format"], document["version"], document["created_by"]) == (
        "obsgraph",
        1,
        f"obsgraph {__version__}",
    )
    assert document["layers"] is None and document["config"] is None
    assert [v["id"] for v in document["nodes"]["views"]] == [str(v) for v in graph.views]
    assert document["nodes"]["objects"][0]["best_crop"]["image"] == "images/crop_O0.png"
    SceneGraph.save(loaded, tmp_path / "again")
    assert SceneGraph.load(tmp_path / "again") == graph
    empty = SceneGraph(room_types=ROOM_TYPES)
    save_graph(empty, tmp_path / "empty")
    assert load_graph(tmp_path / "empty") == empty


@pytest.mark.parametrize(
    "frames",
    [
        FrameStoreConfig(codec="raw"),
        FrameStoreConfig(codec="jpeg", jpeg_quality=70),
        FrameStoreConfig(keep="with_objects", keep_instance_ids=False, max_frames=3),
    ],
    ids=["raw", "jpeg", "bounded"],
)
def test_every_frame_store_policy_round_trips(tmp_path: Path, frames: FrameStoreConfig) -> None:
    graph = built(frames=frames).graph
    save_graph(graph, tmp_path / "graph")
    loaded = load_graph(tmp_path / "graph")
    assert loaded == graph
    suffix = ".jpg" if frames.codec == "jpeg" else ".png"
    stored = [f for f in graph.frame_indices if graph.has_frame_image(f)]
    assert stored and all((tmp_path / "graph" / graph_io.frame_image_file(f, suffix)).is_file() for f in stored)


def test_instance_ids_beyond_16_bits_round_trip(tmp_path: Path) -> None:
    builder = GraphBuilder(config(), room_classifier=classify)
    feed(builder, (0, 1), id_offset=70_000)
    save_graph(builder.graph, tmp_path / "graph")
    loaded = load_graph(tmp_path / "graph")
    assert loaded == builder.graph
    assert (tmp_path / "graph" / "images" / "frame_000000_ids.npz").is_file()
    assert loaded.get_frame_image(0).instance_ids.max() == 70_100


@pytest.mark.parametrize("selector", ["obsgraph", "3dmem"])
def test_a_restored_builder_continues_exactly(tmp_path: Path, selector: str) -> None:
    original = built(BATCHES[:2], view_selector=selector, snapshots=SnapshotConfig(kmeans_n_init=1))
    original.save(tmp_path / "builder")
    restored = GraphBuilder.load(tmp_path / "builder", room_classifier=classify)
    assert restored.graph == original.graph and restored.config == original.config
    assert type(restored.view_selector) is type(original.view_selector)
    assert restored.object_layer == original.object_layer and restored.room_layer == original.room_layer
    delta_original, delta_restored = feed(original, BATCHES[2]), feed(restored, BATCHES[2])
    assert delta_restored == delta_original and not delta_original.is_empty
    assert restored.graph == original.graph
    assert load_graph(tmp_path / "builder") == load_builder_state(tmp_path / "builder").graph


class FirstSightingSelector:
    """A test view selector: each object's first detecting row, with a call counter as its state."""

    def __init__(self, calls: int = 0) -> None:
        self.calls = calls

    def select_views(self, visibility, *, confidences=None, object_centers_xy=None, agent_xy=None, embeddings=None):
        self.calls += 1
        matrix = visibility_matrix(visibility).tocsc()
        first: dict[int, set[int]] = {}
        for obj in range(matrix.shape[1]):
            rows = matrix.indices[matrix.indptr[obj] : matrix.indptr[obj + 1]]
            if rows.size:
                first.setdefault(int(rows.min()), set()).add(obj)
        csr = matrix.tocsr()
        views = tuple(
            SelectedView(row, frozenset(objs), frozenset(csr.indices[csr.indptr[row] : csr.indptr[row + 1]].tolist()))
            for row, objs in sorted(first.items())
        )
        return ViewSelection(views, matrix.shape[0], matrix.shape[1], frozenset())

    def to_state(self) -> ViewSelectorState:
        return ViewSelectorState({}, {"calls": self.calls})

    @classmethod
    def from_state(cls, state) -> FirstSightingSelector:
        return cls(state.document["calls"])


def test_custom_view_selectors_are_restored_by_their_class(tmp_path: Path) -> None:
    builder = GraphBuilder(config(), view_selector=FirstSightingSelector(), room_classifier=classify)
    feed(builder, BATCHES[0])
    assert list(builder.graph.views) == [view_id(0)]
    builder.save(tmp_path / "custom")
    with pytest.raises(FormatError, match="view_selector_type"):
        GraphBuilder.load(tmp_path / "custom")
    with pytest.raises(FormatError, match="not 'builtins.dict'"):
        GraphBuilder.load(tmp_path / "custom", view_selector_type=dict)
    restored = GraphBuilder.load(
        tmp_path / "custom", room_classifier=classify, view_selector_type=FirstSightingSelector
    )
    assert restored.view_selector.calls == 1 and restored.graph == builder.graph
    assert feed(restored, BATCHES[1]) == feed(builder, BATCHES[1])

    class Forgetful(FirstSightingSelector):
        to_state = None  # type: ignore[assignment]

    forgetful = GraphBuilder(config(), view_selector=Forgetful())
    save_graph(forgetful.graph, tmp_path / "graph-only")  # a graph saves whatever its selector
    with pytest.raises(FormatError, match="no to_state"):
        forgetful.save(tmp_path / "forgetful")
    assert not (tmp_path / "forgetful").exists()


def edit_document(directory: Path, change) -> None:
    path = directory / GRAPH_FILE
    document = json.loads(path.read_text())
    change(document)
    path.write_text(json.dumps(document))


@pytest.fixture(scope="module")
def saved_builder(tmp_path_factory) -> Path:
    directory = tmp_path_factory.mktemp("saved") / "builder"
    built(BATCHES[:2]).save(directory)
    return directory


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d.update(version=2), "newer obsgraph.*version 2.*reads up to version 1"),
        (lambda d: d.update(version=0), "no valid version"),
        (lambda d: d.update(version="1"), "no valid version"),
        (lambda d: d.update(format="obsgraph-house"), "not an obsgraph graph"),
        (lambda d: d.pop("nodes"), "malformed"),
        (lambda d: d["nodes"]["views"][0].update(colour="red"), "malformed"),
        (lambda d: d["nodes"]["objects"][0]["best_crop"].update(image="../graph.json"), "images/<name>"),
        (lambda d: d["nodes"]["objects"][0]["best_crop"].update(image="images/missing.png"), "cannot read"),
        (lambda d: d["nodes"]["views"][0].update(room_ids=["R7"]), "does not list it"),
        (lambda d: d["nodes"]["rooms"][0].update(type_scores=[1.0]), "expected 2 values"),
    ],
)
def test_bad_documents_raise_format_errors(tmp_path: Path, saved_builder: Path, change, message: str) -> None:
    directory = tmp_path / "copy"
    save_graph(load_graph(saved_builder), directory)
    edit_document(directory, change)
    with pytest.raises(FormatError, match=message):
        load_graph(directory)


def test_unreadable_and_inconsistent_saves_raise_format_errors(tmp_path: Path, saved_builder: Path) -> None:
    with pytest.raises(FormatError, match="graph.json is missing"):
        load_graph(tmp_path)
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / GRAPH_FILE).write_text("{not json")
    with pytest.raises(FormatError, match="not readable JSON"):
        load_graph(tmp_path / "broken")
    save_graph(load_graph(saved_builder), tmp_path / "graph-only")
    with pytest.raises(FormatError, match="without builder state"):
        GraphBuilder.load(tmp_path / "graph-only")
    (tmp_path / "graph-only" / "arrays.npz").unlink()
    with pytest.raises(FormatError, match="arrays.npz is missing"):
        load_graph(tmp_path / "graph-only")
    # A node edited by hand no longer matches the layer states it was saved with.
    save_graph(GraphBuilder.load(saved_builder, room_classifier=classify), tmp_path / "edited")
    edit_document(tmp_path / "edited", lambda d: d["nodes"]["objects"][0].update(label="oven"))
    assert load_graph(tmp_path / "edited").get_object("O0").label == "oven"
    with pytest.raises(FormatError, match="do not reproduce the saved graph"):
        GraphBuilder.load(tmp_path / "edited")
    edit_document(tmp_path / "edited", lambda d: d["layers"]["view_selector"].update(kind="magic"))
    with pytest.raises(FormatError, match="kind 'magic'"):
        GraphBuilder.load(tmp_path / "edited")


def test_writes_are_atomic_and_never_replace_foreign_folders(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    first, second = built(BATCHES[:1]).graph, built().graph
    target = tmp_path / "graph"
    save_graph(first, target)
    save_graph(second, target)  # replaces the previous save
    assert load_graph(target) == second
    assert sorted(p.name for p in tmp_path.iterdir()) == ["graph"]  # no temporary folders left

    def fail(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(graph_io, "_write_object", fail)
    with pytest.raises(OSError, match="disk full"):
        save_graph(first, target)
    assert load_graph(target) == second and sorted(p.name for p in tmp_path.iterdir()) == ["graph"]
    monkeypatch.undo()
    foreign = tmp_path / "notes"
    foreign.mkdir()
    (foreign / "todo.txt").write_text("keep me")
    with pytest.raises(FormatError, match="not an obsgraph save"):
        save_graph(first, foreign)
    assert (foreign / "todo.txt").read_text() == "keep me"
    (tmp_path / "empty").mkdir()
    save_graph(first, tmp_path / "empty")
    assert load_graph(tmp_path / "empty") == first
    with pytest.raises(FormatError, match="SceneGraph or a GraphBuilder"):
        save_graph("graph", tmp_path / "text")  # type: ignore[arg-type]


def test_plain_json_export_lists_rooms_views_objects(tmp_path: Path) -> None:
    graph = built().graph
    plain = export_json(graph)
    assert plain == json.loads(json.dumps(plain))  # plain JSON, nothing else
    assert plain == graph.to_plain_json()
    assert plain["format"] == "obsgraph-export" and plain["summary"] == {
        "rooms": 2,
        "views": len(graph.views),
        "objects": 6,
        "frames_seen": 6,
    }
    rooms = {room["name"]: room for room in plain["rooms"]}
    assert set(rooms) == {"kitchen", "bedroom"}
    kitchen = rooms["kitchen"]
    assert kitchen["type"] == "kitchen" and kitchen["id"] == "R0"
    assert sorted({o["label"] for view in kitchen["views"] for o in view["objects"]}) == ["fridge", "kettle", "stove"]
    assert all(view["id"] == f"V{view['frame_index']}" for room in plain["rooms"] for view in room["views"])
    first_view = kitchen["views"][0]
    assert first_view["image"] == f"images/frame_{first_view['frame_index']:06d}.png"
    assert first_view["camera_position"] == pytest.approx(CAMERAS[first_view["frame_index"]][0])
    objects = {o["id"]: o for o in plain["objects"]}
    assert sorted(objects) == [str(o) for o in graph.objects]
    assert {o["room"] for o in objects.values()} == {"R0", "R1"}
    stove = next(o for o in objects.values() if o["label"] == "stove")
    assert (
        stove["center"] == pytest.approx([2.5, 0.6, 0.6], abs=0.05)
        and stove["crop"] == f"images/crop_{stove['id']}.png"
    )
    assert plain["unassigned_views"] == []
    save_graph(graph, tmp_path / "graph")
    for view in (v for room in plain["rooms"] for v in room["views"]):
        assert (tmp_path / "graph" / view["image"]).is_file()
    assert all((tmp_path / "graph" / o["crop"]).is_file() for o in plain["objects"])
    assert math.isfinite(kitchen["area_m2"]) and kitchen["area_m2"] > 10


def test_images_linked_out_of_the_graph_folder_are_refused(tmp_path: Path, saved_builder: Path) -> None:
    directory = tmp_path / "copy"
    save_graph(load_graph(saved_builder), directory)
    crop = directory / "images" / "crop_O0.png"
    outside = tmp_path / "outside.png"
    crop.rename(outside)
    crop.symlink_to(outside)  # a valid image, but outside the graph folder
    with pytest.raises(FormatError, match="entry 'images/crop_O0.png' leaves the folder"):
        load_graph(directory)
    crop.unlink()
    outside.rename(crop)
    assert load_graph(directory) == load_graph(saved_builder)
    (directory / "images").rename(tmp_path / "images-elsewhere")
    (directory / "images").symlink_to(tmp_path / "images-elsewhere")  # the whole folder
    with pytest.raises(FormatError, match="entry 'images/.*' leaves the folder"):
        load_graph(directory)


@pytest.mark.parametrize(
    ("rotation", "words"),
    [
        (1.5 * np.eye(3), "not orthonormal"),
        ([[1.0, 0.3, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], "not orthonormal"),
        (np.diag([1.0, 1.0, -1.0]), "reflection"),
    ],
    ids=["scaled", "sheared", "mirrored"],
)
def test_a_frame_pose_that_is_not_rigid_is_refused(tmp_path: Path, saved_builder: Path, rotation, words: str) -> None:
    directory = tmp_path / "copy"
    save_graph(load_graph(saved_builder), directory)

    def change(document: dict) -> None:
        pose = np.array(document["frames"][0]["world_T_cam"])
        pose[:3, :3] = rotation
        document["frames"][0]["world_T_cam"] = pose.tolist()

    edit_document(directory, change)
    with pytest.raises(FormatError, match=f"frame 0 world_T_cam: .*{words}"):
        load_graph(directory)


def test_a_truncated_arrays_file_is_a_format_error_not_a_zip_traceback(tmp_path) -> None:
    """A save cut off mid-write (a full disk) raised zipfile.BadZipFile."""
    from obsgraph.graph.io import ARRAYS_FILE

    graph_dir = tmp_path / "g"
    save_graph(built().graph, graph_dir)
    arrays = graph_dir / ARRAYS_FILE
    arrays.write_bytes(arrays.read_bytes()[: len(arrays.read_bytes()) // 2])
    with pytest.raises(FormatError, match="truncated"):
        load_graph(graph_dir)


def test_saving_over_a_graph_keeps_what_else_the_folder_holds(tmp_path) -> None:
    """build --overwrite used to delete everything in the folder, a user's notes included."""
    graph_dir = tmp_path / "g"
    save_graph(built().graph, graph_dir)
    (graph_dir / "notes.txt").write_text("mine")
    (graph_dir / "report").mkdir()
    (graph_dir / "report" / "index.html").write_text("<html>")
    save_graph(built(batches=BATCHES[:1]).graph, graph_dir)
    assert (graph_dir / "notes.txt").read_text() == "mine"
    assert (graph_dir / "report" / "index.html").is_file()
    assert load_graph(graph_dir) == built(batches=BATCHES[:1]).graph
