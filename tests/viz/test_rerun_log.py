"""Rerun recordings of a graph and of an episode, read back with Rerun's own reader.

The graph is test_graph_report's (rooms R0 kitchen and R1 bedroom on a 0.5 m segmentation; views
V0 and V1 with pictures, V2 without; objects O0–O3, O3 seen by no view) and the trace
test_episode_report's three steps, with a view-refinement step added where one test needs it.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from helpers.rrd_contents import Row, read_recording
from test_episode_report import TRACE, _step
from test_graph_report import make_graph

from obsgraph.agent.trace import ActionRecord, ChoiceRecord, EpisodeTrace, OptionRecord
from obsgraph.core import BackendUnavailable, ConfigError
from obsgraph.graph.rooms import RoomSegmentation
from obsgraph.graph.scene_graph import SceneGraph
from obsgraph.viz.rerun_log import (
    STEP_TIMELINE,
    RerunConfig,
    region_outlines,
    write_episode_recording,
    write_graph_recording,
)

rr = pytest.importorskip("rerun")

#: Rerun's ViewDir codes: Up 1, Down 2, Right 3, Left 4, Forward 5, Back 6.
RIGHT_FORWARD_UP = [3, 5, 1]
RIGHT_DOWN_FORWARD = [3, 2, 5]


@pytest.fixture(scope="module")
def graph() -> SceneGraph:
    return make_graph()


@pytest.fixture(scope="module")
def graph_recording(graph: SceneGraph, tmp_path_factory: pytest.TempPathFactory) -> dict[str, list[Row]]:
    path = write_graph_recording(tmp_path_factory.mktemp("rrd") / "graph.rrd", graph, name="the test graph")
    assert path.is_file() and path.stat().st_size > 0
    assert [p.name for p in path.parent.iterdir()] == ["graph.rrd"]  # the partial file was moved onto it
    return read_recording(path)


def _values(rows: list[Row], component: str) -> list:
    """The component's values over an entity's rows that have it, row after row."""
    return [row.values[component] for row in rows if component in row.values]


def _instances(recording: dict[str, list[Row]], prefix: str, component: str) -> int:
    """How many instances of a component the entities under ``prefix`` hold (static rows)."""
    return sum(len(v) for path, rows in recording.items() if path.startswith(prefix) for v in _values(rows, component))


def test_the_graph_has_one_box_per_object_and_one_pinhole_per_view(graph: SceneGraph, graph_recording) -> None:
    boxes = {
        p: _values(rows, "Boxes3D:centers") for p, rows in graph_recording.items() if _values(rows, "Boxes3D:centers")
    }
    assert sorted(boxes) == [f"world/objects/{o}" for o in graph.objects]
    assert _instances(graph_recording, "world/objects/", "Boxes3D:centers") == len(graph.objects) == 4
    labels = [label for p in sorted(boxes) for label in _values(graph_recording[p], "Boxes3D:labels")[0]]
    assert labels == ["O0 stove", "O1 salt & pepper", "O2 bed", "O3 lamp"]
    for obj in graph.objects.values():
        rows = graph_recording[f"world/objects/{obj.id}"]
        (centre,), (half,) = _values(rows, "Boxes3D:centers")[0], _values(rows, "Boxes3D:half_sizes")[0]
        assert np.allclose(np.array(centre) - half, obj.bbox_min, atol=1e-6)
        assert np.allclose(np.array(centre) + half, obj.bbox_max, atol=1e-6)
        # each object keeps one point (the hand-made graph's), logged as it is
        assert _values(graph_recording[f"world/objects/{obj.id}/points"], "Points3D:positions") == [[[0.0, 0.0, 0.0]]]
    pinholes = sorted(p for p, rows in graph_recording.items() if _values(rows, "Pinhole:image_from_camera"))
    assert pinholes == [f"world/views/{v}" for v in graph.views] and len(pinholes) == len(graph.views) == 3
    # pictures only of the views whose frame image the graph kept (V2's was not)
    images = sorted(p for p, rows in graph_recording.items() if _values(rows, "EncodedImage:blob"))
    assert images == ["world/views/V0/image", "world/views/V1/image"]
    assert all(row.step is None for rows in graph_recording.values() for row in rows)  # a graph alone is static


def test_frames_are_converted_at_the_boundary(graph: SceneGraph, graph_recording) -> None:
    """World z-up, OpenCV cameras (RDF), camera-to-world poses and the intrinsics as they are."""
    assert _values(graph_recording["world"], "ViewCoordinates:xyz") == [[RIGHT_FORWARD_UP]]
    for view in graph.views.values():
        rows = graph_recording[f"world/views/{view.id}"]
        assert _values(rows, "Pinhole:camera_xyz") == [[RIGHT_DOWN_FORWARD]]
        (flat,) = _values(rows, "Pinhole:image_from_camera")[0]
        k = np.array(flat).reshape(3, 3).T  # Rerun stores 3x3 matrices column-major
        assert np.allclose(k, [[16.0, 0.0, 16.0], [0.0, 16.0, 12.0], [0.0, 0.0, 1.0]])
        assert _values(rows, "Pinhole:resolution") == [[[32.0, 24.0]]]
        (translation,) = _values(rows, "Transform3D:translation")[0]
        (rotation,) = _values(rows, "Transform3D:mat3x3")[0]
        world_R_cam = np.array(rotation).reshape(3, 3).T
        assert np.allclose(translation, view.camera_position)
        assert np.allclose(world_R_cam, view.world_T_cam.rotation)
        yaw = view.world_T_cam.yaw
        assert np.allclose(world_R_cam @ [0, 0, 1], [math.cos(yaw), math.sin(yaw), 0.0], atol=1e-9)  # looks ahead
        assert np.allclose(world_R_cam @ [0, 1, 0], [0.0, 0.0, -1.0], atol=1e-9)  # image down is world down


def test_rooms_are_floor_outlines_with_names_and_the_hierarchy_is_segments(graph: SceneGraph, graph_recording) -> None:
    (strips,) = _values(graph_recording["world/rooms/R0"], "LineStrips3D:strips")
    assert strips == [[[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 2.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 0.0]]]
    (strips,) = _values(graph_recording["world/rooms/R1"], "LineStrips3D:strips")
    assert strips == [[[2.0, 0.0, 0.0], [4.0, 0.0, 0.0], [4.0, 2.0, 0.0], [2.0, 2.0, 0.0], [2.0, 0.0, 0.0]]]
    assert _values(graph_recording["world/rooms/R0/name"], "Points3D:labels") == [["R0 kitchen"]]
    assert _values(graph_recording["world/rooms/R1/name"], "Points3D:labels") == [["R1 bedroom"]]
    (room_view,) = _values(graph_recording["world/hierarchy/room_view"], "LineStrips3D:strips")
    assert len(room_view) == sum(len(r.view_ids) for r in graph.rooms.values()) == 3  # R0: V0 V1; R1: V1
    assert room_view[0] == [[1.0, 1.0, 0.0], [0.5, 0.5, 1.5]]  # R0's centroid on the floor to V0's camera
    (view_object,) = _values(graph_recording["world/hierarchy/view_object"], "LineStrips3D:strips")
    assert len(view_object) == sum(len(v.object_ids) for v in graph.views.values()) == 5
    assert np.allclose(view_object[-1], [[3.5, 0.4, 1.5], [3.0, 1.2, 0.4]])  # V2 to O2's centre


def test_region_outlines_follow_cell_edges_and_holes() -> None:
    labels = np.ones((4, 4), np.int32)
    labels[1:3, 1:3] = 2  # a courtyard: region 1 has an outer loop and a hole
    segmentation = RoomSegmentation(labels, 0.5, (10.0, 20.0))

    def area(loop: np.ndarray) -> float:  # the shoelace formula: positive counter-clockwise
        return 0.5 * float(np.sum(loop[:-1, 0] * loop[1:, 1] - loop[1:, 0] * loop[:-1, 1]))

    hole, outer = sorted(region_outlines(segmentation, 1), key=area)
    assert [len(hole), len(outer)] == [5, 5] and outer[0].tolist() == outer[-1].tolist()
    assert sorted(map(tuple, outer[:-1].tolist())) == [(10.0, 20.0), (10.0, 22.0), (12.0, 20.0), (12.0, 22.0)]
    assert area(outer) == pytest.approx(4.0) and area(hole) == pytest.approx(-1.0)  # the hole runs clockwise
    (inner,) = region_outlines(segmentation, 2)
    assert sorted(map(tuple, inner[:-1].tolist())) == [(10.5, 20.5), (10.5, 21.5), (11.5, 20.5), (11.5, 21.5)]
    assert area(inner) == pytest.approx(1.0)
    # two cells touching at a corner only: two loops of four corners, every cell edge drawn once
    diagonal = RoomSegmentation(np.array([[1, 0], [0, 1]], np.int32), 1.0, (0.0, 0.0))
    loops = region_outlines(diagonal, 1)
    assert sorted(len(loop) for loop in loops) == [5, 5] and sum(area(loop) for loop in loops) == pytest.approx(2.0)
    assert region_outlines(segmentation, 7) == []


def test_object_points_are_capped_evenly_and_a_pointless_object_is_its_centre(
    graph: SceneGraph, tmp_path: Path
) -> None:
    objects = list(graph.objects.values())
    many = np.arange(5000 * 3, dtype=np.float32).reshape(5000, 3)
    objects[0] = dataclasses.replace(objects[0], points=many)
    objects[1] = dataclasses.replace(objects[1], points=np.zeros((0, 3), np.float32))
    changed = SceneGraph(
        graph.rooms.values(),
        graph.views.values(),
        objects,
        graph.frames.values(),
        graph.room_types,
        graph.room_segmentation,
    )
    recording = read_recording(
        write_graph_recording(tmp_path / "g.rrd", changed, RerunConfig(max_points_per_object=100))
    )
    (points,) = _values(recording["world/objects/O0/points"], "Points3D:positions")
    assert len(points) == 100 and points[0] == many[0].tolist() and points[-1] == many[-1].tolist()
    (points,) = _values(recording["world/objects/O1/points"], "Points3D:positions")
    assert np.allclose(points, [objects[1].center])
    recording = read_recording(
        write_graph_recording(tmp_path / "all.rrd", changed, RerunConfig(max_points_per_object=0, images=False))
    )
    assert len(_values(recording["world/objects/O0/points"], "Points3D:positions")[0]) == 5000
    assert not any(p.endswith("/image") for p in recording)


REFINE = OptionRecord("V1", "view_refinement", "view V1: the stove, closer", 1, None)
GONE = OptionRecord("V7", "view_refinement", "view V7, pruned since", 1, None)


def _episode() -> EpisodeTrace:
    """TRACE with a refinement step before its last: V1 offered (and chosen), V7 offered too."""
    steps = list(TRACE.steps)
    refine = dataclasses.replace(
        _step(2, (2.0, 1.0), (REFINE, GONE), True),
        stop_reason=None,
        activated_kinds=("view_refinement",),
        choice=ChoiceRecord(
            "V1",
            "view_refinement",
            "the stove is small",
            (1.5, 0.6),
            0.0,
            "closer to the stove",
            refinement_strategy="closer",
            refinement_region="the stove",
        ),
        action=ActionRecord("move_to", 1.5, 0.6, 0.0),
    )
    steps.insert(2, refine)
    steps[-1] = dataclasses.replace(steps[-1], step=3)
    return dataclasses.replace(TRACE, steps=tuple(steps))


@pytest.fixture(scope="module")
def episode_recording(graph: SceneGraph, tmp_path_factory: pytest.TempPathFactory) -> dict[str, list[Row]]:
    return read_recording(write_episode_recording(tmp_path_factory.mktemp("rrd") / "episode.rrd", _episode(), graph))


def test_an_episode_has_one_row_per_step_on_the_step_timeline(episode_recording) -> None:
    trace = _episode()
    steps = [s.step for s in trace.steps]
    assert steps == [0, 1, 2, 3] and STEP_TIMELINE == "step"
    for entity in (
        "world/episode/agent",
        "world/episode/agent/heading",
        "world/episode/trajectory",
        "episode/log",
        "episode/graph/objects",
        "episode/path_length_m",
        "world/episode/choice",
    ):
        assert [row.step for row in episode_recording[entity]] == steps, entity
    agent = _values(episode_recording["world/episode/agent"], "Points3D:positions")
    assert [p[0][:2] for p in agent] == [list(s.agent_xy) for s in trace.steps]
    assert all(p[0][2] == pytest.approx(0.1) for p in agent)  # marker height above the floor at z = 0
    trajectory = _values(episode_recording["world/episode/trajectory"], "LineStrips3D:strips")
    assert [len(strip[0]) for strip in trajectory] == [1, 2, 3, 4]  # the path so far
    texts = [t[0] for t in _values(episode_recording["episode/log"], "TextLog:text")]
    assert texts[0].startswith("step 0 at (0.50, 0.50): chose F0 (frontier): best-scoring option")
    assert "offered F0 (frontier), E1 (room exploration)" in texts[0] and "a note" in texts[0]
    assert texts[3].startswith("step 3 at (3.00, 1.00): stop (termination), answer 'bed'") and "saw it" in texts[3]
    assert _values(episode_recording["episode/graph/objects"], "Scalars:scalars") == [[4.0]] * 4
    (task,) = _values(episode_recording["episode/task"], "TextDocument:text")
    assert "Where is the bed?" in task[0] and episode_recording["episode/task"][0].step is None


def test_each_step_shows_its_options_by_kind_and_highlights_its_choice(graph: SceneGraph, episode_recording) -> None:
    def per_step(entity: str, component: str = "Points3D:positions") -> list[list]:
        return _values(episode_recording[entity], component)

    assert [len(p) for p in per_step("world/episode/options/frontier")] == [1, 1, 0, 0]
    assert [len(p) for p in per_step("world/episode/options/room_exploration")] == [1, 1, 0, 0]
    # the refinement candidate stands at its view's camera; V7 is no view of the graph and is not drawn
    refinements = per_step("world/episode/options/view_refinement")
    assert [len(p) for p in refinements] == [0, 0, 1, 0]
    assert np.allclose(refinements[2], [[*graph.get_view("V1").camera_position[:2], 0.1]])
    assert per_step("world/episode/options/view_refinement", "Points3D:labels")[2] == ["V1 (view refinement)"]
    assert per_step("world/episode/options/frontier", "Points3D:labels")[0] == ["F0 (frontier)"]
    choices = per_step("world/episode/choice")
    assert [len(c) for c in choices] == [1, 1, 1, 0]  # the last step stopped: no choice
    assert np.allclose(choices[0], [[3.5, 1.0, 0.1]])
    assert per_step("world/episode/choice", "Points3D:labels")[:3] == [["chose F0"], ["chose F0"], ["chose V1"]]
    radii = (
        per_step("world/episode/choice", "Points3D:radii")[0]
        + per_step("world/episode/options/frontier", "Points3D:radii")[0]
    )
    assert radii[0] > radii[1]  # the chosen one is larger than the offered ones
    lines = per_step("world/episode/choice/line", "LineStrips3D:strips")
    assert [len(strip) for strip in lines] == [1, 1, 1, 0]
    assert np.allclose(lines[0][0], [[0.5, 0.5, 0.1], [3.5, 1.0, 0.1]])


def test_the_graph_of_an_episode_is_logged_at_its_last_step(graph: SceneGraph, episode_recording) -> None:
    for obj in graph.objects:
        assert [row.step for row in episode_recording[f"world/objects/{obj}"]] == [3]
    assert _instances(episode_recording, "world/objects/", "Boxes3D:centers") == len(graph.objects)
    assert sorted(p for p, rows in episode_recording.items() if _values(rows, "Pinhole:resolution")) == [
        f"world/views/{v}" for v in graph.views
    ]
    assert [row.step for row in episode_recording["world"]] == [None]  # the view coordinates, once, static


def test_a_recording_without_the_sdk_is_refused_naming_the_extra(
    graph: SceneGraph, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(__import__("sys").modules, "rerun", None)  # import rerun raises ImportError
    with pytest.raises(BackendUnavailable, match=r"pip install 'obsgraph\[viz\]'"):
        write_graph_recording(tmp_path / "g.rrd", graph)
    assert not (tmp_path / "g.rrd").exists()


def test_bad_settings_are_config_errors() -> None:
    with pytest.raises(ConfigError, match="jpeg_quality"):
        RerunConfig(jpeg_quality=0)
    with pytest.raises(ConfigError, match="image_plane_distance_m"):
        RerunConfig(image_plane_distance_m=0.0)
    with pytest.raises(ConfigError, match="max_points_per_object"):
        RerunConfig(max_points_per_object=-1)
