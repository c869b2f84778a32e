"""The scene-graph report: top-down map, hierarchy contact sheet and the self-contained page.

The graph is made by hand: a 4 m x 2 m floor of 0.5 m cells split into a kitchen (x < 2 m,
region 1) and a bedroom (region 2); objects O0 stove and O1 "salt & pepper" in the kitchen, O2
bed in the bedroom, O3 lamp seen only in a frame that is not a view; views V0 (red frame, sees
O0 and O1, kitchen), V1 (green frame, sees O1 and O2, both rooms) and V2 (no image kept, sees
O2, no room). Every crop is a solid colour of its own.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from obsgraph.core import ConfigError, Intrinsics, camera_pose_from_yaw_pitch
from obsgraph.core.ids import object_id, room_id, view_id
from obsgraph.core.plan import FloorPlan, PlanRoom
from obsgraph.envs.embedded.house import HouseConfig, generate_house
from obsgraph.envs.embedded.plan import floor_plan
from obsgraph.graph.objects import ClassVote, ObjectCrop
from obsgraph.graph.rooms import DEFAULT_ROOM_TYPES, RoomSegmentation
from obsgraph.graph.scene_graph import (
    FrameImage,
    FrameRecord,
    ObjectNode,
    RoomNode,
    SceneGraph,
    ViewNode,
)
from obsgraph.viz.graph_report import (
    GraphReportConfig,
    draw_graph_hierarchy,
    draw_graph_top_down,
    graph_map_legend,
    graph_report_html,
    write_graph_report,
)
from obsgraph.viz.house_map import ROOM_TYPE_COLOURS, draw_house_top_down
from obsgraph.viz.labels import legend_height

K = Intrinsics.from_hfov(32, 24, 90.0)
RED, GREEN = (220, 20, 20), (20, 200, 20)
CROP_COLOURS = {0: (250, 120, 0), 1: (0, 90, 250), 2: (130, 0, 200), 3: (0, 170, 170)}
#: Frame index -> (camera x, y, yaw): V0 and V1 in the kitchen, V2 in the bedroom, frame 9 not a view.
CAMERAS = {0: (0.5, 0.5, math.pi / 2), 1: (1.8, 0.3, 0.0), 2: (3.5, 0.4, math.pi / 2), 9: (3.5, 1.5, math.pi)}


def _solid(colour: tuple[int, int, int], height: int, width: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(colour, np.uint8), (height, width, 3)).copy()


def _object(
    index: int, label: str, centre_xy: tuple[float, float], frames: tuple[int, ...], room: int | None
) -> ObjectNode:
    low = np.array([centre_xy[0] - 0.2, centre_xy[1] - 0.2, 0.0])
    high = np.array([centre_xy[0] + 0.2, centre_xy[1] + 0.2, 0.8])
    crop = ObjectCrop(frames[0], (4, 4, 12, 10), (0, 0, 16, 14), 40, 0.9, False, _solid(CROP_COLOURS[index], 14, 16))
    return ObjectNode(
        id=object_id(index),
        label=label,
        class_votes=(ClassVote(label, len(frames), 0.9 * len(frames)),),
        instance_votes=(),
        confidence=0.9,
        bbox_min=low,
        bbox_max=high,
        points=np.zeros((1, 3), np.float32),
        embedding=None,
        n_detections=len(frames),
        frame_indices=frames,
        room_id=None if room is None else room_id(room),
        room_posterior={t: 1.0 / len(DEFAULT_ROOM_TYPES) for t in DEFAULT_ROOM_TYPES},
        best_crop=crop,
        crop_instance_ids=None,
    )


def _view(index: int, objects: tuple[int, ...], rooms: tuple[int, ...], image: FrameImage | None) -> ViewNode:
    x, y, yaw = CAMERAS[index]
    return ViewNode(
        id=view_id(index),
        frame_index=index,
        time_s=float(index),
        world_T_cam=camera_pose_from_yaw_pitch([x, y, 1.5], yaw),
        intrinsics=K,
        object_ids=tuple(object_id(o) for o in objects),
        represented_object_ids=tuple(object_id(o) for o in objects),
        room_ids=tuple(room_id(r) for r in rooms),
        image=image,
    )


def _room(
    index: int, name: str, label: int, centre_x: float, objects: tuple[int, ...], views: tuple[int, ...]
) -> RoomNode:
    return RoomNode(
        id=room_id(index),
        name=name,
        room_type=name,
        region_label=label,
        area_m2=4.0,
        centroid_xy=(centre_x, 1.0),
        bbox_min_xy=(centre_x - 1.0, 0.0),
        bbox_max_xy=(centre_x + 1.0, 2.0),
        type_scores={t: (1.0 if t == name else 0.0) for t in DEFAULT_ROOM_TYPES},
        object_ids=tuple(object_id(o) for o in objects),
        view_ids=tuple(view_id(v) for v in views),
    )


def make_graph() -> SceneGraph:
    images = {
        0: FrameImage.encode(0, _solid(RED, 24, 32)),
        1: FrameImage.encode(1, _solid(GREEN, 24, 32)),
        2: None,
        9: FrameImage.encode(9, _solid((90, 90, 90), 24, 32)),
    }
    frames = [
        FrameRecord(
            i, float(i), camera_pose_from_yaw_pitch([CAMERAS[i][0], CAMERAS[i][1], 1.5], CAMERAS[i][2]), K, images[i]
        )
        for i in (0, 1, 2, 9)
    ]
    objects = [
        _object(0, "stove", (0.5, 1.5), (0,), 0),
        _object(1, "salt & pepper", (1.5, 1.5), (0, 1), 0),
        _object(2, "bed", (3.0, 1.2), (1, 2), 1),
        _object(3, "lamp", (3.6, 1.8), (9,), None),
    ]
    views = [_view(0, (0, 1), (0,), images[0]), _view(1, (1, 2), (0, 1), images[1]), _view(2, (2,), (), None)]
    rooms = [_room(0, "kitchen", 1, 1.0, (0, 1), (0, 1)), _room(1, "bedroom", 2, 3.0, (2,), (1,))]
    labels = np.zeros((4, 8), np.int32)
    labels[:, :4], labels[:, 4:] = 1, 2
    segmentation = RoomSegmentation(labels, 0.5, (0.0, 0.0))
    return SceneGraph(rooms, views, objects, frames, DEFAULT_ROOM_TYPES, segmentation)


@pytest.fixture(scope="module")
def graph() -> SceneGraph:
    return make_graph()


def _decode(report: Path, src: str) -> np.ndarray:
    assert not src.startswith("data:") and (src.startswith("images/") or src == "top_down.png"), src
    with Image.open(report / src) as picture:
        return np.asarray(picture.convert("RGB"), np.float64)


def _card(page: str, view: str) -> str:
    match = re.search(rf'<div class="view" id="{view}">.*?</div></div>', page, re.DOTALL)
    assert match is not None, view
    return match.group(0)


IMG = re.compile(r"<img [^>]*>")


def _attributes(tag: str) -> dict[str, str]:
    return dict(re.findall(r'(\w+)="([^"]*)"', tag))


def test_page_names_image_files_for_every_node(graph: SceneGraph) -> None:
    page = graph_report_html(graph, draw_graph_top_down(graph))
    tags = [_attributes(t) for t in IMG.findall(page)]
    # thumbnails: V0 and V1 under the kitchen, V1 under the bedroom, V2 without room; crops: 2+2+2+1
    # in those cards and O3 among the objects no view shows; one map
    assert len(tags) == 4 + 8 + 1
    assert "data:image" not in page and "base64" not in page
    assert all(t["loading"] == "lazy" and int(t["width"]) > 0 and int(t["height"]) > 0 and t["alt"] for t in tags)
    assert sorted({t["src"] for t in tags}) == [
        "images/O0.jpg",
        "images/O1.jpg",
        "images/O2.jpg",
        "images/O3.jpg",
        "images/V0.jpg",
        "images/V1.jpg",
        "images/no_image.png",
        "top_down.png",
    ]
    assert "<script" not in page and "http://" not in page and "https://" not in page and "<link" not in page
    for text in (
        "R0 kitchen",
        "R1 bedroom",
        "V0",
        "V1",
        "V2",
        "O0 stove",
        "O2 bed",
        "O3 lamp",
        "O1 salt &amp; pepper",
        "views in no room (1)",
        "objects no selected view shows (1)",
    ):
        assert text in page, text
    assert "salt & pepper" not in page
    order = [page.index(s) for s in ('id="R0"', 'id="R1"', "views in no room", "objects no selected view shows")]
    assert order == sorted(order)
    assert page.count('<details class="room"') == 4 and "<details open" not in page  # collapsed rooms


def test_thumbnails_and_crops_show_the_views_and_objects(graph: SceneGraph, tmp_path: Path) -> None:
    report = write_graph_report(graph, tmp_path / "report")
    page = report.index_html.read_text(encoding="utf-8")
    card = _card(page, "V0")
    thumbnail, *crops = re.findall(r'src="([^"]*)"', card)
    folder = report.index_html.parent
    assert np.abs(_decode(folder, thumbnail).mean(axis=(0, 1)) - RED).max() < 8
    assert [np.abs(_decode(folder, c).mean(axis=(0, 1)) - CROP_COLOURS[k]).max() < 8 for k, c in enumerate(crops)] == [
        True,
        True,
    ]
    # crops at a readable size: the stored 16 x 14 crop upscaled to 128 px on its longer side
    assert _decode(folder, crops[0]).shape[:2] == (112, 128)
    missing = _decode(folder, re.findall(r'src="([^"]*)"', _card(page, "V2"))[0])
    assert np.abs(missing.mean(axis=(0, 1)) - 200).max() < 3  # the grey placeholder: frame 2 kept no image
    assert "rooms: R0 R1" in _card(page, "V1") and "rooms: no room" in _card(page, "V2")


def test_map_without_house_fills_regions_and_draws_views(graph: SceneGraph) -> None:
    config = GraphReportConfig()
    image = draw_graph_top_down(graph, config=config)
    # extent: the segmentation [0, 4] x [0, 2] m padded by 0.5 m, at 80 px/m with a 40 px margin,
    # then the legend band
    assert image.size == (5 * 80 + 80, 3 * 80 + 80 + legend_height(graph_map_legend(False), 480))
    pixels = np.asarray(image)

    def row(y: float) -> int:
        return round(40 + (2.5 - y) * 80)

    def col(x: float) -> int:
        return round(40 + (x + 0.5) * 80)

    assert tuple(pixels[row(0.15), col(1.2)]) == ROOM_TYPE_COLOURS["kitchen"]
    assert tuple(pixels[row(0.15), col(2.8)]) == ROOM_TYPE_COLOURS["bedroom"]
    assert tuple(pixels[row(0.1), col(-0.3)]) == (255, 255, 255)  # padding outside the regions
    # V1's arrow points along +x from (1.8, 0.3): red just ahead of the camera
    assert tuple(pixels[row(0.3), col(1.95)]) == (220, 30, 30)


def test_map_on_the_house_plan_has_the_plan_size_and_the_arrows() -> None:
    house = floor_plan(generate_house(3, HouseConfig(n_rooms=2)))
    graph = make_graph()
    config = GraphReportConfig(pixels_per_m=40.0, margin_px=20)
    plain = np.asarray(draw_house_top_down(house, 40.0, margin_px=20, label_size_px=config.label_size_px))
    image = np.asarray(draw_graph_top_down(graph, house, config))
    band = legend_height(graph_map_legend(True), plain.shape[1])
    assert image.shape == (plain.shape[0] + band, *plain.shape[1:]) and band > 0
    x0, _, _, y1 = house.bounds_xy
    u, v = round(20 + (1.8 + 0.25 - x0) * 40), round(20 + (y1 - 0.3) * 40)  # on V1's arrow, 0.25 m ahead
    assert tuple(image[v, u]) == (220, 30, 30) and tuple(plain[v, u]) != (220, 30, 30)


def test_hierarchy_sheet_shows_thumbnails_crops_and_placeholder(graph: SceneGraph) -> None:
    config = GraphReportConfig(thumbnail_width_px=40, crop_size_px=20)
    sheet = np.asarray(draw_graph_hierarchy(graph, config))
    colours = {tuple(c) for c in sheet.reshape(-1, 3)}
    assert (200, 200, 200) in colours  # V2's placeholder
    red = np.all(np.abs(sheet.astype(int) - RED) <= 6, axis=-1).sum()
    assert red >= 40 * 30 * 0.9  # V0's thumbnail, 40 x 30 px
    blue = np.all(np.abs(sheet.astype(int) - CROP_COLOURS[1]) <= 6, axis=-1).sum()
    assert blue >= 2 * 20 * 17 * 0.9  # O1's crop under V0 and under V1 (kitchen), 20 x 17 px each
    all_views = draw_graph_hierarchy(
        graph, GraphReportConfig(thumbnail_width_px=40, crop_size_px=20, max_views_per_room_png=0)
    )
    one_view = draw_graph_hierarchy(
        graph, GraphReportConfig(thumbnail_width_px=40, crop_size_px=20, max_views_per_room_png=1)
    )
    assert one_view.height < all_views.height


def test_write_graph_report_writes_the_page_and_every_picture_it_names(graph: SceneGraph, tmp_path: Path) -> None:
    report = write_graph_report(graph, tmp_path / "report", title="test <graph>")
    page = report.index_html.read_text(encoding="utf-8")
    assert page.count("<title>test &lt;graph&gt;</title>") == 1
    with Image.open(report.top_down_png) as top_down, Image.open(report.hierarchy_png) as hierarchy:
        assert top_down.size == draw_graph_top_down(graph).size
        assert hierarchy.size == draw_graph_hierarchy(graph).size
    for tag in IMG.findall(page):
        attributes = _attributes(tag)
        with Image.open(report.index_html.parent / attributes["src"]) as picture:
            assert picture.size == (int(attributes["width"]), int(attributes["height"])), attributes["src"]
    assert sorted(p.name for p in report.images) == sorted(p.name for p in (tmp_path / "report" / "images").iterdir())
    assert len(page.encode()) < 20_000  # 3 views, 4 objects: the page is text only
    # a second report in the same folder replaces the pictures of the first
    (tmp_path / "report" / "images" / "V99.jpg").write_bytes(b"stale")
    (tmp_path / "report" / "images" / "mine.txt").write_text("kept")
    write_graph_report(graph, tmp_path / "report")
    names = {p.name for p in (tmp_path / "report" / "images").iterdir()}
    assert "V99.jpg" not in names and "mine.txt" in names


def test_empty_graph_and_bad_config() -> None:
    empty = SceneGraph()
    assert "0 rooms, 0 views kept of 0 frames seen, 0 objects" in graph_report_html(empty, draw_graph_top_down(empty))
    assert draw_graph_hierarchy(empty).height > 0
    with pytest.raises(ConfigError):
        GraphReportConfig(pixels_per_m=0.0)
    with pytest.raises(ConfigError):
        GraphReportConfig(jpeg_quality=100)


def test_the_page_names_each_room_as_the_house_does_and_says_where_they_disagree(graph: SceneGraph) -> None:
    from obsgraph.viz.graph_report import house_room_of

    # the graph's kitchen lies in the house's kitchen; its bedroom is the house's "bedroom 2"
    house = FloorPlan(
        (0.0, 0.0, 4.0, 2.0),
        rooms=(
            PlanRoom("kitchen", "kitchen", ((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0))),
            PlanRoom("bedroom 2", "bedroom", ((2.0, 0.0), (4.0, 0.0), (4.0, 2.0), (2.0, 2.0))),
        ),
    )
    assert house_room_of(graph, graph.get_room("R0"), house) == "kitchen"
    assert house_room_of(graph, graph.get_room("R1"), house) == "bedroom 2"
    page = graph_report_html(graph, draw_graph_top_down(graph), plan=house)
    assert "R0 kitchen (the house's kitchen too)" in page
    assert 'R1 bedroom <span class="disagree">(the house calls it bedroom 2)</span>' in page
    assert "the house" not in graph_report_html(graph, draw_graph_top_down(graph))


def test_a_folder_with_someone_elses_page_is_not_overwritten(graph: SceneGraph, tmp_path) -> None:
    """``show --out`` used to overwrite an existing index.html."""
    from obsgraph.core.errors import FormatError

    (tmp_path / "site").mkdir()
    (tmp_path / "site" / "index.html").write_text("my own page")
    with pytest.raises(FormatError, match="no obsgraph report"):
        write_graph_report(graph, tmp_path / "site")
    assert (tmp_path / "site" / "index.html").read_text() == "my own page"
    write_graph_report(graph, tmp_path / "report")
    write_graph_report(graph, tmp_path / "report")  # a previous report is replaced
