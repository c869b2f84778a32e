"""Top-down plans of embedded houses (:func:`draw_house_top_down`).

The picture is an orthographic view from above, world +x to the right and +y up: room floors
filled by room type, every object part drawn in its own colour in order of its top height (so
things on tables cover the tables), walls dark, doorways as gaps with their doors, windows light
blue, category labels, room names at room centres, a scale bar and optional camera arrows.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from types import MappingProxyType

from PIL import Image, ImageDraw, ImageFont

from obsgraph.core.errors import ConfigError
from obsgraph.core.geometry import Pose
from obsgraph.envs.embedded.catalog import BackgroundKind
from obsgraph.envs.embedded.house import House
from obsgraph.envs.embedded.scene import SceneBox

__all__ = ["ROOM_TYPE_COLOURS", "draw_house_top_down"]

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
#: Parts whose bottom is above this height are left out (lintels would hide the doorways).
_MAX_BOTTOM_Z_M = 2.0


def _rgb255(rgb: tuple[float, float, float], factor: float = 1.0) -> RGB255:
    r, g, b = (int(round(255 * min(1.0, max(0.0, c * factor)))) for c in rgb)
    return r, g, b


def draw_house_top_down(
    house: House,
    pixels_per_m: float = 40.0,
    camera_poses: Sequence[Pose] = (),
    show_labels: bool = True,
    margin_px: int = 40,
    label_size_px: int = 9,
) -> Image.Image:
    """A top-down RGB plan of ``house``.

    Args:
        house: the house to draw.
        pixels_per_m: scale (pixels per metre).
        camera_poses: ``world_T_cam`` poses drawn as red arrows along their optical axis.
        show_labels: write category names on objects (windows and doors excepted) and room names.
        margin_px: blank border around the house; the scale bar sits in the bottom margin.
        label_size_px: font size of the object labels (room names are 1.5× larger).

    Returns:
        An RGB image of ``ceil(width_m · pixels_per_m) + 2 · margin_px`` by
        ``ceil(depth_m · pixels_per_m) + 2 · margin_px`` pixels, where width and depth are those
        of :attr:`House.bounds_xy`.
    """
    if not pixels_per_m > 0 or margin_px < 0 or label_size_px < 1:
        raise ConfigError(f"need pixels_per_m > 0, margin_px >= 0, label_size_px >= 1, got "
                          f"{pixels_per_m}, {margin_px}, {label_size_px}")
    x0, y0, x1, y1 = house.bounds_xy
    width = math.ceil((x1 - x0) * pixels_per_m) + 2 * margin_px
    height = math.ceil((y1 - y0) * pixels_per_m) + 2 * margin_px
    image = Image.new("RGB", (width, height), (255, 255, 255))
    draw = ImageDraw.Draw(image)

    def px(x: float, y: float) -> tuple[float, float]:
        return margin_px + (x - x0) * pixels_per_m, margin_px + (y1 - y) * pixels_per_m

    def fill_box(box: SceneBox, fill: RGB255, outline: RGB255 | None = None) -> None:
        (bx0, by0, _), (bx1, by1, _) = box.min_corner, box.max_corner
        left, top = px(bx0, by1)
        right, bottom = px(bx1, by0)
        draw.rectangle([left, top, max(left, right - 1), max(top, bottom - 1)], fill=fill,
                       outline=outline if right - left >= 4 and bottom - top >= 4 else None)

    for room in house.rooms:
        (rx0, ry0), (rx1, ry1) = room.min_xy, room.max_xy
        left, top = px(rx0, ry1)
        right, bottom = px(rx1, ry0)
        draw.rectangle([left, top, right, bottom], fill=ROOM_TYPE_COLOURS.get(room.room_type, _UNKNOWN_ROOM))

    windows = {o.instance_id for o in house.objects if o.category == "window"}
    parts = [p for o in house.objects if o.instance_id not in windows for p in o.parts]
    parts += [p for b in house.background if b.kind is BackgroundKind.DOOR_FRAME for p in b.parts]
    for part in sorted((p for p in parts if p.min_corner[2] < _MAX_BOTTOM_Z_M), key=lambda p: p.max_corner[2]):
        fill_box(part, _rgb255(part.rgb), _rgb255(part.rgb, 0.6))
    for wall in house.walls:
        for part in wall.parts:
            fill_box(part, _WALL)
    for o in house.objects:
        if o.instance_id in windows:
            for part in o.parts:
                fill_box(part, _WINDOW)

    if show_labels:
        font = ImageFont.load_default(size=label_size_px)
        for o in house.objects:
            if o.category in ("window", "door"):
                continue
            cx, cy = px((o.bbox_min[0] + o.bbox_max[0]) / 2.0, (o.bbox_min[1] + o.bbox_max[1]) / 2.0)
            draw.text((cx, cy), o.category, fill=_TEXT, font=font, anchor="mm", stroke_width=1,
                      stroke_fill=(255, 255, 255))
        room_font = ImageFont.load_default(size=round(1.5 * label_size_px))
        for room in house.rooms:
            cx, cy = px(*room.centre_xy)
            draw.text((cx, cy - 1.5 * label_size_px), room.name, fill=(0, 0, 120), font=room_font, anchor="mm",
                      stroke_width=2, stroke_fill=(255, 255, 255))

    _draw_scale_bar(draw, width, height, margin_px, pixels_per_m, x1 - x0)
    for pose in camera_poses:
        _draw_camera(draw, px, pose, pixels_per_m)
    return image


def _draw_scale_bar(draw: ImageDraw.ImageDraw, width: int, height: int, margin_px: int, pixels_per_m: float,
                    house_width_m: float) -> None:
    """A bar of 1, 2, 5 or 10 m (the largest not longer than a fifth of the house) in the bottom margin."""
    length_m = max([1.0] + [v for v in (2.0, 5.0, 10.0) if v <= house_width_m / 5.0])
    length_px = length_m * pixels_per_m
    left = max(4, margin_px)
    base = height - max(6, margin_px // 3)
    draw.line([(left, base), (left + length_px, base)], fill=_TEXT, width=3)
    for x in (left, left + length_px):
        draw.line([(x, base - 6), (x, base + 2)], fill=_TEXT, width=2)
    font = ImageFont.load_default(size=11)
    draw.text((left + length_px + 6, base), f"{length_m:g} m", fill=_TEXT, font=font, anchor="lm")


def _draw_camera(draw: ImageDraw.ImageDraw, to_px: Callable[[float, float], tuple[float, float]], pose: Pose,
                 pixels_per_m: float) -> None:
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
