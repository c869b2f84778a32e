"""Top-down maps of floor plans (:func:`draw_house_top_down`).

The picture is drawn from a :class:`~obsgraph.core.plan.FloorPlan` (an embedded house's comes
from :func:`obsgraph.envs.embedded.plan.floor_plan`), as an orthographic view from above, world +x
to the right and +y up: room floors filled by room type, every furniture part drawn in its own
colour in order of its top height (so things on tables cover the tables), walls dark, doorways as
gaps with their doors, windows light blue, room names near room centres and category labels
(placed so that no two overlap: :func:`~obsgraph.viz.labels.draw_labels`, a label with no free
place is left out), a scale bar and optional camera arrows.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from types import MappingProxyType

from PIL import Image, ImageDraw, ImageFont

from obsgraph.core.errors import ConfigError
from obsgraph.core.geometry import Pose
from obsgraph.core.plan import FloorPlan, PlanBox
from obsgraph.viz.labels import Box, MapLabel, draw_labels

__all__ = ["ROOM_TYPE_COLOURS", "draw_house_top_down", "draw_scale_bar", "plan_labels", "scale_bar_box"]

RGB255 = tuple[int, int, int]

#: Fill colour of each room type on the plan (pastel, so that objects stand out).
ROOM_TYPE_COLOURS: Mapping[str, RGB255] = MappingProxyType(
    {
        "living room": (250, 226, 190),
        "kitchen": (214, 236, 250),
        "bedroom": (226, 214, 246),
        "bathroom": (200, 242, 238),
        "dining room": (252, 214, 206),
        "office": (222, 242, 204),
        "hallway": (236, 236, 228),
        "laundry room": (206, 222, 246),
        "garage": (216, 216, 216),
        "closet": (244, 232, 214),
    }
)
_UNKNOWN_ROOM: RGB255 = (238, 238, 238)
_WALL: RGB255 = (45, 45, 50)
_WINDOW: RGB255 = (120, 190, 250)
_CAMERA: RGB255 = (220, 30, 30)
_TEXT: RGB255 = (20, 20, 20)
_ROOM_NAME: RGB255 = (0, 0, 120)
_SCALE_TEXT_PX = 11


def _rgb255(rgb: tuple[float, float, float], factor: float = 1.0) -> RGB255:
    r, g, b = (int(round(255 * min(1.0, max(0.0, c * factor)))) for c in rgb)
    return r, g, b


def draw_house_top_down(
    plan: FloorPlan,
    pixels_per_m: float = 40.0,
    camera_poses: Sequence[Pose] = (),
    show_labels: bool = True,
    margin_px: int = 40,
    label_size_px: int = 9,
) -> Image.Image:
    """A top-down RGB map of ``plan``.

    Args:
        plan: the floor plan to draw.
        pixels_per_m: scale (pixels per metre).
        camera_poses: ``world_T_cam`` poses drawn as red arrows along their optical axis.
        show_labels: write the room names and the labels of the furniture (:func:`plan_labels`),
            each where it overlaps no other label and not the scale bar (or not at all).
        margin_px: blank border around the plan; the scale bar sits in the bottom margin.
        label_size_px: font size of the object labels (room names are 1.5× larger).

    Returns:
        An RGB image of ``ceil(width_m · pixels_per_m) + 2 · margin_px`` by
        ``ceil(depth_m · pixels_per_m) + 2 · margin_px`` pixels, where width and depth are those
        of :attr:`FloorPlan.bounds_xy`.
    """
    if not pixels_per_m > 0 or margin_px < 0 or label_size_px < 1:
        raise ConfigError(
            f"need pixels_per_m > 0, margin_px >= 0, label_size_px >= 1, got "
            f"{pixels_per_m}, {margin_px}, {label_size_px}"
        )
    x0, y0, x1, y1 = plan.bounds_xy
    width = math.ceil((x1 - x0) * pixels_per_m) + 2 * margin_px
    height = math.ceil((y1 - y0) * pixels_per_m) + 2 * margin_px
    image = Image.new("RGB", (width, height), (255, 255, 255))
    draw = ImageDraw.Draw(image)

    def px(x: float, y: float) -> tuple[float, float]:
        return margin_px + (x - x0) * pixels_per_m, margin_px + (y1 - y) * pixels_per_m

    def fill_box(box: PlanBox, fill: RGB255, outline: RGB255 | None = None) -> None:
        (bx0, by0), (bx1, by1) = box.min_xy, box.max_xy
        left, top = px(bx0, by1)
        right, bottom = px(bx1, by0)
        draw.rectangle(
            [left, top, max(left, right - 1), max(top, bottom - 1)],
            fill=fill,
            outline=outline if right - left >= 4 and bottom - top >= 4 else None,
        )

    for room in plan.rooms:
        colour = ROOM_TYPE_COLOURS.get(room.room_type, _UNKNOWN_ROOM)
        if room.is_rectangle:
            (rx0, ry0), (rx1, ry1) = room.min_xy, room.max_xy
            left, top = px(rx0, ry1)
            right, bottom = px(rx1, ry0)
            draw.rectangle([left, top, right, bottom], fill=colour)
        else:
            draw.polygon([px(x, y) for x, y in room.polygon_xy], fill=colour)

    parts = [p for item in plan.furniture for p in item.parts] + list(plan.door_frames)
    for part in sorted(parts, key=lambda p: p.top_z):
        fill_box(part, _rgb255(part.rgb), _rgb255(part.rgb, 0.6))
    for part in plan.walls:
        fill_box(part, _WALL)
    for part in plan.windows:
        fill_box(part, _WINDOW)

    draw_scale_bar(draw, height, margin_px, pixels_per_m, x1 - x0)
    if show_labels:
        draw_labels(
            image,
            plan_labels(plan, px, label_size_px),
            obstacles=[scale_bar_box(height, margin_px, pixels_per_m, x1 - x0)],
        )
    for pose in camera_poses:
        _draw_camera(draw, px, pose, pixels_per_m)
    return image


def plan_labels(
    plan: FloorPlan,
    to_px: Callable[[float, float], tuple[float, float]],
    label_size_px: int = 9,
) -> list[MapLabel]:
    """The labels of a map of ``plan``, most important first: the room names (1.5× larger, a
    little above the room's centre), then the furniture's labels (those marked ``labelled``) at
    their centres; ``to_px`` maps world ``(x, y)`` to pixels."""
    labels = []
    for room in plan.rooms:
        cx, cy = to_px(*room.centre_xy)
        labels.append(MapLabel(room.name, (cx, cy - 1.5 * label_size_px), round(1.5 * label_size_px), _ROOM_NAME, 2))
    labels += [MapLabel(item.label, to_px(*item.centre_xy), label_size_px) for item in plan.furniture if item.labelled]
    return labels


def _scale_bar(
    height: int, margin_px: int, pixels_per_m: float, plan_width_m: float
) -> tuple[float, float, float, float]:
    """``(left, base, length_px, length_m)`` of the scale bar: 1, 2, 5 or 10 m (the largest not
    longer than a fifth of the plan) in the bottom margin."""
    length_m = max([1.0] + [v for v in (2.0, 5.0, 10.0) if v <= plan_width_m / 5.0])
    return max(4, margin_px), height - max(6, margin_px // 3), length_m * pixels_per_m, length_m


def scale_bar_box(height: int, margin_px: int, pixels_per_m: float, plan_width_m: float) -> Box:
    """The box (pixels, text included) that :func:`draw_scale_bar` covers with these arguments:
    labels drawn on the map later keep out of it."""
    left, base, length_px, length_m = _scale_bar(height, margin_px, pixels_per_m, plan_width_m)
    text = ImageFont.load_default(size=_SCALE_TEXT_PX).getlength(f"{length_m:g} m")
    return (left - 1, base - 7, left + length_px + 8 + text, base + 7)


def draw_scale_bar(
    draw: ImageDraw.ImageDraw, height: int, margin_px: int, pixels_per_m: float, plan_width_m: float
) -> None:
    """Draw a scale bar in the bottom margin of a map ``height`` pixels high that shows
    ``plan_width_m`` metres across: 1, 2, 5 or 10 m (the largest not longer than a fifth of the
    width), its ends ticked and its length written after it."""
    left, base, length_px, length_m = _scale_bar(height, margin_px, pixels_per_m, plan_width_m)
    draw.line([(left, base), (left + length_px, base)], fill=_TEXT, width=3)
    for x in (left, left + length_px):
        draw.line([(x, base - 6), (x, base + 2)], fill=_TEXT, width=2)
    font = ImageFont.load_default(size=_SCALE_TEXT_PX)
    draw.text((left + length_px + 6, base), f"{length_m:g} m", fill=_TEXT, font=font, anchor="lm")


def _draw_camera(
    draw: ImageDraw.ImageDraw, to_px: Callable[[float, float], tuple[float, float]], pose: Pose, pixels_per_m: float
) -> None:
    """An arrow from the camera centre along the optical axis projected on the floor."""
    x, y = float(pose.translation[0]), float(pose.translation[1])
    yaw = pose.yaw
    length = max(0.5, 12.0 / pixels_per_m)
    tip = (x + length * math.cos(yaw), y + length * math.sin(yaw))
    start_px, tip_px = to_px(x, y), to_px(*tip)
    draw.line([start_px, tip_px], fill=_CAMERA, width=2)
    head = 0.35 * length
    for turn in (2.6, -2.6):
        wing = (tip[0] + head * math.cos(yaw + turn), tip[1] + head * math.sin(yaw + turn))
        draw.line([tip_px, to_px(*wing)], fill=_CAMERA, width=2)
    r = 3
    draw.ellipse([start_px[0] - r, start_px[1] - r, start_px[0] + r, start_px[1] + r], fill=_CAMERA)
