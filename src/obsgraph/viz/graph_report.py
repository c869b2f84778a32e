"""Pictures and an HTML page of a :class:`~obsgraph.graph.scene_graph.SceneGraph`.

:func:`write_graph_report` writes to a folder:

- ``top_down.png`` (:func:`draw_graph_top_down`): the map seen from above, world +x to the right
  and +y up. With the floor plan of the place the graph was built in (a
  :class:`~obsgraph.core.plan.FloorPlan`), it is the map of
  :func:`~obsgraph.viz.house_map.draw_house_top_down` with the selected views' camera poses as
  arrows; without one, the graph's room regions filled by room-type colour
  (:data:`~obsgraph.viz.house_map.ROOM_TYPE_COLOURS`), the objects' footprints with their ids and
  labels, and the camera arrows. Either way the graph's room regions are outlined and named
  ``R3 kitchen`` at their centroids, each arrow is labelled with its view id (``V12``) and, on the
  floor plan, the fused objects' centres are dots.
- ``hierarchy.png`` (:func:`draw_graph_hierarchy`): rooms -> views -> objects as a contact
  sheet: per room a title, then per view its thumbnail and the crops of the objects it sees with
  their ids and labels (at most :attr:`GraphReportConfig.max_views_per_room_png` views per room,
  the ones representing the most objects; the page has them all).
- ``index.html`` (:func:`graph_report_html`, from the template ``graph_report.html.j2``): the
  map and, per room, a collapsed ``<details>`` element with the room's views, each with its
  picture and the crops of the objects it sees. Views assigned to no room and objects that no
  selected view shows get sections of their own. The page needs no script and no other site;
  the style sheet is inline and the pictures are files beside it (:mod:`obsgraph.viz.pages`).
- ``images/``: the page's pictures, one JPEG per view (``V3.jpg``,
  :attr:`GraphReportConfig.page_thumbnail_width_px` wide) and per object (``O7.jpg``, its best
  crop with the longer side :attr:`GraphReportConfig.page_crop_px`), and ``no_image.png``, the
  grey placeholder of views whose frame image the frame store did not keep.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw, ImageFont
from scipy import ndimage

from obsgraph.core.checks import check_int, check_real
from obsgraph.core.errors import FormatError
from obsgraph.core.geometry import Pose
from obsgraph.core.ids import NodeId
from obsgraph.core.plan import FloorPlan
from obsgraph.graph.scene_graph import ObjectNode, RoomNode, SceneGraph, ViewNode
from obsgraph.viz.house_map import (
    ROOM_TYPE_COLOURS,
    draw_house_top_down,
    draw_scale_bar,
    plan_labels,
    scale_bar_box,
)
from obsgraph.viz.labels import Box, LegendEntry, MapLabel, append_legend, draw_labels
from obsgraph.viz.pages import (
    IMAGES_DIR,
    PageFile,
    PageImage,
    clear_page_images,
    fit_size,
    fitted,
    render_page,
    write_page_files,
)

__all__ = [
    "GraphReport",
    "GraphReportConfig",
    "draw_graph_hierarchy",
    "draw_graph_top_down",
    "graph_map_legend",
    "graph_report_html",
    "house_room_of",
    "write_graph_report",
]

RGB255 = tuple[int, int, int]

#: File names of a report folder.
INDEX_FILE = "index.html"
TOP_DOWN_FILE = "top_down.png"
HIERARCHY_FILE = "hierarchy.png"

_UNTYPED_ROOM: RGB255 = (232, 232, 232)
_REGION_EDGE: RGB255 = (150, 60, 150)
_ROOM_TEXT: RGB255 = (120, 20, 120)
_VIEW: RGB255 = (220, 30, 30)
_OBJECT: RGB255 = (40, 40, 40)
_TEXT: RGB255 = (20, 20, 20)
_PLACEHOLDER: RGB255 = (200, 200, 200)
_WHITE: RGB255 = (255, 255, 255)
#: Blank metres around the graph's extent on a map drawn without a floor plan.
_MAP_PADDING_M = 0.5


@dataclass(frozen=True, slots=True)
class GraphReportConfig:
    """How the report draws.

    Attributes:
        pixels_per_m: map scale, pixels per metre.
        margin_px: blank border around the map.
        label_size_px: font size of the map's labels (room names are 1.4x larger).
        arrow_length_m: length of a camera arrow on the map (at least 12 pixels); the floor
            plan draws its arrows 0.5 m long, where the view ids are written as well.
        thumbnail_width_px: width of a view thumbnail in ``hierarchy.png`` (the height keeps
            the aspect ratio).
        crop_size_px: crops in ``hierarchy.png`` are scaled to fit a square of this side.
        crops_per_row: object crops per row of a view in ``hierarchy.png``.
        max_views_per_room_png: views drawn per room in ``hierarchy.png`` (0: all).
        jpeg_quality: JPEG quality of the page's thumbnails and crops, in [1, 95].
        page_thumbnail_width_px: width of a view's picture in the page.
        page_crop_px: the longer side of an object's crop in the page (small crops are upscaled:
            :func:`~obsgraph.viz.pages.fitted`).
    """

    pixels_per_m: float = 80.0
    margin_px: int = 40
    label_size_px: int = 10
    arrow_length_m: float = 0.5
    thumbnail_width_px: int = 192
    crop_size_px: int = 96
    crops_per_row: int = 8
    max_views_per_room_png: int = 4
    jpeg_quality: int = 85
    page_thumbnail_width_px: int = 240
    page_crop_px: int = 128

    def __post_init__(self) -> None:
        for name in ("pixels_per_m", "arrow_length_m"):
            check_real("GraphReportConfig", name, getattr(self, name), low=0, low_open=True)
        for name in (
            "label_size_px",
            "thumbnail_width_px",
            "crop_size_px",
            "crops_per_row",
            "page_thumbnail_width_px",
            "page_crop_px",
        ):
            check_int("GraphReportConfig", name, getattr(self, name), at_least=1)
        for name in ("margin_px", "max_views_per_room_png"):
            check_int("GraphReportConfig", name, getattr(self, name), at_least=0)
        check_int("GraphReportConfig", "jpeg_quality", self.jpeg_quality, at_least=1, at_most=95)


@dataclass(frozen=True, slots=True)
class GraphReport:
    """The files :func:`write_graph_report` wrote.

    Attributes:
        index_html: the page.
        top_down_png: the map.
        hierarchy_png: the rooms -> views -> objects contact sheet.
        images: the page's other pictures (``images/``: thumbnails, crops, the placeholder).
    """

    index_html: Path
    top_down_png: Path
    hierarchy_png: Path
    images: tuple[Path, ...] = ()


# ----------------------------------------------------------------------------------------- map


@dataclass(frozen=True, slots=True)
class _Canvas:
    """World ``(x, y)`` metres -> image pixels for a map of the world box ``bounds_xy``."""

    bounds_xy: tuple[float, float, float, float]
    pixels_per_m: float
    margin_px: int

    @property
    def size(self) -> tuple[int, int]:
        x0, y0, x1, y1 = self.bounds_xy
        return (
            math.ceil((x1 - x0) * self.pixels_per_m) + 2 * self.margin_px,
            math.ceil((y1 - y0) * self.pixels_per_m) + 2 * self.margin_px,
        )

    def px(self, x: float, y: float) -> tuple[float, float]:
        x0, _, _, y1 = self.bounds_xy
        return self.margin_px + (x - x0) * self.pixels_per_m, self.margin_px + (y1 - y) * self.pixels_per_m


def _room_colour(room: RoomNode) -> RGB255:
    return _UNTYPED_ROOM if room.room_type is None else ROOM_TYPE_COLOURS.get(room.room_type, _UNTYPED_ROOM)


def _graph_bounds(graph: SceneGraph) -> tuple[float, float, float, float]:
    """The world box holding the room regions, every object box and every camera, padded."""
    lows: list[tuple[float, ...]] = []
    highs: list[tuple[float, ...]] = []
    if graph.room_segmentation is not None:
        for region in graph.room_segmentation.regions:
            lows.append(region.bbox_min_xy)
            highs.append(region.bbox_max_xy)
    for obj in graph.objects.values():
        lows.append(tuple(obj.bbox_min[:2]))
        highs.append(tuple(obj.bbox_max[:2]))
    for view in graph.views.values():
        lows.append(tuple(view.camera_position[:2]))
        highs.append(tuple(view.camera_position[:2]))
    if not lows:
        return (-1.0, -1.0, 1.0, 1.0)
    low = np.min(np.asarray(lows, np.float64), axis=0) - _MAP_PADDING_M
    high = np.max(np.asarray(highs, np.float64), axis=0) + _MAP_PADDING_M
    return (float(low[0]), float(low[1]), float(high[0]), float(high[1]))


def _segmentation_layer(graph: SceneGraph, canvas: _Canvas, fill: bool, edge_alpha: int) -> Image.Image | None:
    """An RGBA picture of the room regions on the canvas: filled by room-type colour (``fill``)
    and outlined by 2-pixel lines of opacity ``edge_alpha``; None without a segmentation."""
    segmentation = graph.room_segmentation
    if segmentation is None:
        return None
    rows, cols = segmentation.shape
    cell_px = segmentation.cell_size_m * canvas.pixels_per_m
    size = (max(1, round(cols * cell_px)), max(1, round(rows * cell_px)))
    labels = np.asarray(
        Image.fromarray(np.ascontiguousarray(segmentation.labels[::-1], np.int32)).resize(
            size, Image.Resampling.NEAREST
        )
    ).astype(np.int64)
    colours = np.zeros((int(labels.max()) + 1, 4), np.uint8)
    if fill:
        for room in graph.rooms.values():
            colours[room.region_label] = (*_room_colour(room), 255)
    pixels = colours[labels]
    edges = (ndimage.maximum_filter(labels, size=2) != ndimage.minimum_filter(labels, size=2)) & (labels > 0)
    pixels[edges] = (*_REGION_EDGE, edge_alpha)
    layer = Image.new("RGBA", canvas.size, (0, 0, 0, 0))
    left, top = canvas.px(segmentation.origin_xy[0], segmentation.origin_xy[1] + rows * segmentation.cell_size_m)
    layer.paste(Image.fromarray(pixels), (round(left), round(top)))
    return layer


def _draw_view_arrow(draw: ImageDraw.ImageDraw, canvas: _Canvas, pose: Pose, length_m: float) -> None:
    """An arrow from the camera centre along the optical axis projected on the floor."""
    x, y = float(pose.translation[0]), float(pose.translation[1])
    yaw = pose.yaw
    tip = (x + length_m * math.cos(yaw), y + length_m * math.sin(yaw))
    start_px, tip_px = canvas.px(x, y), canvas.px(*tip)
    draw.line([start_px, tip_px], fill=_VIEW, width=2)
    for turn in (2.6, -2.6):
        wing = (tip[0] + 0.35 * length_m * math.cos(yaw + turn), tip[1] + 0.35 * length_m * math.sin(yaw + turn))
        draw.line([tip_px, canvas.px(*wing)], fill=_VIEW, width=2)
    draw.ellipse([start_px[0] - 3, start_px[1] - 3, start_px[0] + 3, start_px[1] + 3], fill=_VIEW)


def _view_label_xy(canvas: _Canvas, pose: Pose, length_m: float) -> tuple[float, float]:
    """Where a view's id is written: just beyond the tip of its arrow."""
    x, y = float(pose.translation[0]), float(pose.translation[1])
    reach = 1.35 * length_m
    return canvas.px(x + reach * math.cos(pose.yaw), y + reach * math.sin(pose.yaw))


def graph_map_legend(with_plan: bool) -> tuple[LegendEntry, ...]:
    """The marker kinds of :func:`draw_graph_top_down`'s map, as drawn in its legend band."""
    objects = (
        LegendEntry("object (centre)", _OBJECT, "dot")
        if with_plan
        else LegendEntry("object (footprint, id and label)", _WHITE, "box")
    )
    return (
        LegendEntry("view: camera and heading, id", _VIEW, "arrow"),
        objects,
        LegendEntry("graph room region (id and name)", _REGION_EDGE, "line"),
    )


def draw_graph_top_down(
    graph: SceneGraph, plan: FloorPlan | None = None, config: GraphReportConfig = GraphReportConfig()
) -> Image.Image:
    """The top-down map of ``graph`` (module docstring), as an RGB image, with a scale bar and a
    legend band of its marker kinds (:func:`graph_map_legend`) below it.

    Labels are written most important first where they overlap no other label, no camera and
    no object dot (:func:`~obsgraph.viz.labels.draw_labels`): the plan's room names, the graph's
    room names, the view ids, then the objects' or the furniture's labels; one that finds no
    free place is left out.

    Args:
        graph: the scene graph.
        plan: the floor plan of the place the graph was built in, if any: the background.
        config: scale and sizes.

    Returns:
        With a plan, an image as wide as ``draw_house_top_down(plan, config.pixels_per_m,
        margin_px=config.margin_px)`` and as high plus the legend band; without one,
        ``ceil(extent · pixels_per_m) + 2 · margin_px`` pixels a side (plus the band), where the
        extent covers the room regions, the objects' boxes and the cameras, padded by 0.5 m.
    """
    views = list(graph.views.values())
    length_m = max(config.arrow_length_m, 12.0 / config.pixels_per_m)
    size = config.label_size_px
    if plan is not None:
        canvas = _Canvas(plan.bounds_xy, config.pixels_per_m, config.margin_px)
        image = draw_house_top_down(
            plan,
            config.pixels_per_m,
            camera_poses=[v.world_T_cam for v in views],
            show_labels=False,
            margin_px=config.margin_px,
            label_size_px=size,
        )
    else:
        canvas = _Canvas(_graph_bounds(graph), config.pixels_per_m, config.margin_px)
        image = Image.new("RGB", canvas.size, _WHITE)
    regions = _segmentation_layer(graph, canvas, fill=plan is None, edge_alpha=255 if plan is None else 160)
    if regions is not None:
        image = Image.alpha_composite(image.convert("RGBA"), regions).convert("RGB")
    draw = ImageDraw.Draw(image)
    width_m = canvas.bounds_xy[2] - canvas.bounds_xy[0]
    obstacles: list[Box] = [scale_bar_box(image.height, config.margin_px, config.pixels_per_m, width_m)]
    if plan is None:
        draw_scale_bar(draw, image.height, config.margin_px, config.pixels_per_m, width_m)
        for obj in graph.objects.values():
            left, top = canvas.px(obj.bbox_min[0], obj.bbox_max[1])
            right, bottom = canvas.px(obj.bbox_max[0], obj.bbox_min[1])
            draw.rectangle([left, top, max(left, right), max(top, bottom)], outline=_OBJECT, width=1)
        for view in views:
            _draw_view_arrow(draw, canvas, view.world_T_cam, length_m)
    else:
        for obj in graph.objects.values():
            cx, cy = canvas.px(*obj.center[:2])
            draw.ellipse([cx - 2, cy - 2, cx + 2, cy + 2], fill=_OBJECT)
            obstacles.append((cx - 2, cy - 2, cx + 2, cy + 2))
    for view in views:
        cx, cy = canvas.px(*view.camera_position[:2])
        obstacles.append((cx - 3, cy - 3, cx + 3, cy + 3))
    labels: list[MapLabel] = []
    room_labels = [] if plan is None else plan_labels(plan, canvas.px, size)
    n_plan_rooms = 0 if plan is None else len(plan.rooms)
    labels += room_labels[:n_plan_rooms]
    offset_px = 1.5 * size if plan is not None else 0.0
    for room in graph.rooms.values():
        cx, cy = canvas.px(*room.centroid_xy)
        labels.append(MapLabel(f"{room.id} {room.name}", (cx, cy + offset_px), round(1.4 * size), _ROOM_TEXT, 2))
    labels += [MapLabel(str(v.id), _view_label_xy(canvas, v.world_T_cam, length_m), size, _VIEW) for v in views]
    if plan is None:
        labels += [MapLabel(f"{o.id} {o.label}", canvas.px(*o.center[:2]), size) for o in graph.objects.values()]
    labels += room_labels[n_plan_rooms:]
    draw_labels(image, labels, obstacles)
    return append_legend(image, graph_map_legend(plan is not None))


# ------------------------------------------------------------------------------- hierarchy


def _thumbnail(view: ViewNode, config: GraphReportConfig) -> Image.Image:
    """The view's image at ``thumbnail_width_px`` wide, or a grey placeholder of 4:3."""
    width = config.thumbnail_width_px
    if view.image is None:
        return Image.new("RGB", (width, max(1, width * 3 // 4)), _PLACEHOLDER)
    rgb = np.ascontiguousarray(view.image.rgb)
    height = max(1, round(rgb.shape[0] * width / rgb.shape[1]))
    return Image.fromarray(rgb).resize((width, height), Image.Resampling.BILINEAR)


def _crop_picture(obj: ObjectNode, config: GraphReportConfig) -> Image.Image:
    """The object's best crop scaled to fit a ``crop_size_px`` square."""
    pixels = np.ascontiguousarray(obj.best_crop.pixels)
    height, width = pixels.shape[:2]
    scale = config.crop_size_px / max(height, width)
    size = (max(1, round(width * scale)), max(1, round(height * scale)))
    return Image.fromarray(pixels).resize(size, Image.Resampling.BILINEAR)


def _views_for_png(views: Sequence[ViewNode], limit: int) -> list[ViewNode]:
    """The views to draw: those representing the most objects first, at most ``limit`` (0: all)."""
    ranked = sorted(views, key=lambda v: (-len(v.represented_object_ids), v.id))
    return ranked if limit == 0 else ranked[:limit]


def _hierarchy_groups(graph: SceneGraph) -> list[tuple[str, tuple[ViewNode, ...]]]:
    """``(title, views)`` per room in id order, then the views assigned to no room."""
    groups = [
        (
            (
                f"{room.id} {room.name} ({room.room_type or 'untyped'}, {room.area_m2:.1f} m2, "
                f"{len(room.object_ids)} objects, {len(room.view_ids)} views)"
            ),
            graph.views_of_room(room.id),
        )
        for room in graph.rooms.values()
    ]
    unassigned = tuple(v for v in graph.views.values() if not v.room_ids)
    if unassigned:
        groups.append((f"views in no room ({len(unassigned)})", unassigned))
    return groups


def draw_graph_hierarchy(graph: SceneGraph, config: GraphReportConfig = GraphReportConfig()) -> Image.Image:
    """The rooms -> views -> objects contact sheet of ``graph`` (module docstring), as an RGB image."""
    font = ImageFont.load_default(size=config.label_size_px + 2)
    small = ImageFont.load_default(size=config.label_size_px)
    pad, line = 8, config.label_size_px + 6
    crop_cell = config.crop_size_px + pad
    width = 2 * pad + config.thumbnail_width_px + pad + config.crops_per_row * crop_cell
    placements: list[tuple[int, Callable[[Image.Image, ImageDraw.ImageDraw, int], None]]] = []

    def title(text: str) -> None:
        placements.append(
            (line + pad, lambda image, draw, y: draw.text((pad, y + pad // 2), text, fill=_ROOM_TEXT, font=font))
        )

    def view_row(view: ViewNode) -> None:
        thumb = _thumbnail(view, config)
        objects = graph.objects_of_view(view.id)
        crop_rows = max(1, math.ceil(len(objects) / config.crops_per_row))
        height = max(thumb.height + line, crop_rows * (crop_cell + line)) + pad

        def paint(image: Image.Image, draw: ImageDraw.ImageDraw, y: int) -> None:
            image.paste(thumb, (pad, y))
            draw.text((pad, y + thumb.height + 2), f"{view.id}  sees {len(objects)}", fill=_VIEW, font=small)
            left = 2 * pad + config.thumbnail_width_px
            for k, obj in enumerate(objects):
                row, col = divmod(k, config.crops_per_row)
                x, top = left + col * crop_cell, y + row * (crop_cell + line)
                image.paste(_crop_picture(obj, config), (x, top))
                draw.text((x, top + config.crop_size_px + 2), f"{obj.id} {obj.label}"[:18], fill=_TEXT, font=small)

        placements.append((height, paint))

    for text, views in _hierarchy_groups(graph):
        title(text)
        shown = _views_for_png(views, config.max_views_per_room_png)
        for view in sorted(shown, key=lambda v: v.id):
            view_row(view)
        if len(shown) < len(views):
            title(f"  … {len(views) - len(shown)} more views of this room in index.html")
    if not placements:
        title("the graph has no rooms and no views")
    image = Image.new("RGB", (width, sum(h for h, _ in placements) + pad), _WHITE)
    draw = ImageDraw.Draw(image)
    y = pad
    for height, paint in placements:
        paint(image, draw, y)
        y += height
    return image


# ------------------------------------------------------------------------------------- page


def _page_thumbnail_size(view: ViewNode, config: GraphReportConfig) -> tuple[int, int]:
    """The size of a view's picture in the page: ``page_thumbnail_width_px`` wide, 4:3 without image."""
    width = config.page_thumbnail_width_px
    if view.image is None:
        return width, max(1, width * 3 // 4)
    return width, max(1, round(view.image.height * width / view.image.width))


def _page_thumbnail(view: ViewNode, config: GraphReportConfig) -> Image.Image:
    size = _page_thumbnail_size(view, config)
    if view.image is None:
        return Image.new("RGB", size, _PLACEHOLDER)
    return Image.fromarray(np.ascontiguousarray(view.image.rgb)).resize(size, Image.Resampling.BILINEAR)


def _page_files(
    graph: SceneGraph,
    top_down: Image.Image | tuple[int, int],
    config: GraphReportConfig,
) -> tuple[PageFile, dict[NodeId, PageFile], dict[NodeId, PageFile]]:
    """The page's map, thumbnails (by view id) and crops (by object id) as :class:`PageFile` records."""
    size = top_down.size if isinstance(top_down, Image.Image) else top_down
    drawn = top_down if isinstance(top_down, Image.Image) else None

    def draw_map() -> Image.Image:
        if drawn is None:
            raise FormatError("the map was given by its size only; write_graph_report draws it")
        return drawn

    top = PageFile(PageImage(TOP_DOWN_FILE, size[0], size[1], "top-down map"), draw_map)
    thumbnails = {}
    for view in graph.views.values():
        name = f"{view.id}.jpg" if view.image is not None else "no_image.png"
        width, height = _page_thumbnail_size(view, config)
        alt = str(view.id) if view.image is not None else f"{view.id}: no image kept"
        thumbnails[view.id] = PageFile(
            PageImage(f"{IMAGES_DIR}/{name}", width, height, alt),
            functools.partial(_page_thumbnail, view, config),
            config.jpeg_quality,
        )
    crops = {}
    for obj in graph.objects.values():
        crop_h, crop_w = obj.best_crop.pixels.shape[:2]
        width, height = fit_size(crop_w, crop_h, config.page_crop_px)
        crops[obj.id] = PageFile(
            PageImage(f"{IMAGES_DIR}/{obj.id}.jpg", width, height, f"{obj.id} {obj.label}"),
            functools.partial(fitted, obj.best_crop.pixels, config.page_crop_px),
            config.jpeg_quality,
        )
    return top, thumbnails, crops


def house_room_of(graph: SceneGraph, room: RoomNode, plan: FloorPlan) -> str | None:
    """The name of the plan's room whose polygon holds most of ``room``'s floor region (the room
    of each region cell's centre), or None when the graph has no segmentation or no cell lies in
    a room of the plan. The graph numbers same-type rooms in the order it found them, the plan
    (the house) in its own order: a page that shows both names lets a person follow either."""
    segmentation = graph.room_segmentation
    if segmentation is None:
        return None
    rows, cols = np.nonzero(segmentation.labels == room.region_label)
    if len(rows) == 0:
        return None
    centres = segmentation.cell_centers_xy(rows, cols)
    counts = [int(np.count_nonzero(spec.contains(centres))) for spec in plan.rooms]
    best = int(np.argmax(counts))
    return plan.rooms[best].name if counts[best] > 0 else None


def _view_context(
    graph: SceneGraph, view: ViewNode, thumbnails: Mapping[NodeId, PageFile], crops: Mapping[NodeId, PageFile]
) -> dict[str, Any]:
    represented = set(view.represented_object_ids)
    objects = graph.objects_of_view(view.id)
    return {
        "id": str(view.id),
        "image": thumbnails[view.id].image,
        "frame_index": view.frame_index,
        "time_s": view.time_s,
        "position": ", ".join(f"{v:.2f}" for v in view.camera_position),
        "heading_deg": math.degrees(view.world_T_cam.yaw),
        "rooms": " ".join(str(r) for r in view.room_ids) or "no room",
        "objects": [
            {"id": str(o.id), "label": o.label, "image": crops[o.id].image, "represented": o.id in represented}
            for o in objects
        ],
    }


def _room_context(
    graph: SceneGraph, room: RoomNode, views: Mapping[NodeId, dict[str, Any]], plan: FloorPlan | None
) -> dict[str, Any]:
    scores = sorted(room.type_scores.items(), key=lambda item: -item[1])[:3]
    return {
        "id": str(room.id),
        "name": room.name,
        "room_type": room.room_type or "untyped",
        "area_m2": room.area_m2,
        "n_objects": len(room.object_ids),
        "n_views": len(room.view_ids),
        "evidence": ", ".join(f"{t} {s:.2f}" for t, s in scores if s > 0) or "none",
        "objects": ", ".join(f"{o} {graph.objects[o].label}" for o in room.object_ids) or "none",
        "house_name": None if plan is None else house_room_of(graph, room, plan),
        "views": [views[v] for v in room.view_ids],
    }


def graph_report_html(
    graph: SceneGraph,
    top_down: Image.Image | tuple[int, int],
    title: str = "ObsGraph scene graph",
    config: GraphReportConfig = GraphReportConfig(),
    plan: FloorPlan | None = None,
) -> str:
    """The page of ``graph`` (module docstring), from the template ``graph_report.html.j2``.

    The page names its pictures as :func:`write_graph_report` writes them next to it: the map
    ``top_down.png`` (``top_down`` is the map or its size), ``images/V3.jpg`` per view,
    ``images/no_image.png`` for views without a kept image and ``images/O7.jpg`` per object. With
    the ``plan`` of the house the graph was built in, each room also shows the house's name for
    it (:func:`house_room_of`), marked where the two disagree.
    """
    top, thumbnails, crops = _page_files(graph, top_down, config)
    views = {v.id: _view_context(graph, v, thumbnails, crops) for v in graph.views.values()}
    summary = graph.summary()
    unshown = [o for o in graph.objects.values() if not graph.views_of_object(o.id)]
    return render_page(
        "graph_report.html.j2",
        title=title,
        crop_px=config.page_crop_px,
        summary=summary,
        map=top.image,
        hierarchy_png=HIERARCHY_FILE,
        rooms=[_room_context(graph, room, views, plan) for room in graph.rooms.values()],
        unassigned=[views[v.id] for v in graph.views.values() if not v.room_ids],
        unshown=[
            {"id": str(o.id), "label": o.label, "image": crops[o.id].image, "represented": False} for o in unshown
        ],
    )


def write_graph_report(
    graph: SceneGraph,
    out_dir: str | Path,
    plan: FloorPlan | None = None,
    title: str = "ObsGraph scene graph",
    config: GraphReportConfig = GraphReportConfig(),
) -> GraphReport:
    """Write ``index.html``, ``top_down.png``, ``hierarchy.png`` and the page's pictures in
    ``images/`` to ``out_dir`` (created; a previous report there is replaced, its pictures
    removed first).

    Raises:
        FormatError: ``out_dir`` holds files but not a previous report (it would overwrite a
            page that is not ours).
    """
    folder = Path(out_dir)
    report_files = (INDEX_FILE, TOP_DOWN_FILE, HIERARCHY_FILE)
    if folder.is_dir() and any(folder.iterdir()) and not all((folder / name).is_file() for name in report_files):
        raise FormatError(
            f"{folder} holds files but no obsgraph report ({', '.join(report_files)}); give --out a new or empty folder"
        )
    folder.mkdir(parents=True, exist_ok=True)
    clear_page_images(folder)
    top_down = draw_graph_top_down(graph, plan, config)
    top, thumbnails, crops = _page_files(graph, top_down, config)
    written = write_page_files(folder, [top, *thumbnails.values(), *crops.values()])
    draw_graph_hierarchy(graph, config).save(folder / HIERARCHY_FILE)
    page = folder / INDEX_FILE
    page.write_text(graph_report_html(graph, top_down, title, config, plan), encoding="utf-8")
    return GraphReport(
        page, folder / TOP_DOWN_FILE, folder / HIERARCHY_FILE, tuple(p for p in written if p.name != TOP_DOWN_FILE)
    )
