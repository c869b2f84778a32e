"""Map labels that do not overlap, and the legend band under a map.

:func:`draw_labels` writes a list of :class:`MapLabel` on a picture in order of priority: each
label goes to the first place near its anchor (:func:`candidate_offsets`) where its box stays
inside the picture and meets no box already placed and no marker (``obstacles``), else it is
left out. :func:`place_labels` is that greedy placement on its own, on boxes.

:func:`append_legend` adds a band under a map with one swatch and text per marker kind
(:class:`LegendEntry`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Literal

from PIL import Image, ImageDraw, ImageFont

__all__ = [
    "Box",
    "LegendEntry",
    "MapLabel",
    "append_legend",
    "boxes_overlap",
    "candidate_offsets",
    "draw_labels",
    "legend_height",
    "place_labels",
]

RGB255 = tuple[int, int, int]
#: A box in picture pixels: ``(left, top, right, bottom)``.
Box = tuple[float, float, float, float]
_WHITE: RGB255 = (255, 255, 255)
_TEXT: RGB255 = (20, 20, 20)


def boxes_overlap(a: Box, b: Box, gap_px: float = 0.0) -> bool:
    """Whether two boxes come closer than ``gap_px`` (touching boxes overlap only with a gap)."""
    return a[0] < b[2] + gap_px and b[0] < a[2] + gap_px and a[1] < b[3] + gap_px and b[1] < a[3] + gap_px


def candidate_offsets(
    width: float, height: float, centred: bool = True, distances_px: Sequence[float] = (2.0, 6.0, 12.0, 20.0)
) -> list[tuple[float, float]]:
    """Where a ``width`` x ``height`` box may go, as offsets of its centre from its anchor, best
    first: on the anchor (when ``centred``), then beside it to the right, left, above, below
    and on the diagonals, each time ``distances_px`` further from the anchor."""
    offsets = [(0.0, 0.0)] if centred else []
    for d in distances_px:
        dx, dy = width / 2.0 + d, height / 2.0 + d
        offsets += [(dx, 0.0), (-dx, 0.0), (0.0, -dy), (0.0, dy), (dx, -dy), (-dx, -dy), (dx, dy), (-dx, dy)]
    return offsets


def place_labels(
    anchors: Sequence[tuple[float, float]],
    sizes: Sequence[tuple[float, float]],
    bounds: Box,
    obstacles: Iterable[Box] = (),
    centred: bool | Sequence[bool] = True,
    gap_px: float = 1.0,
) -> list[Box | None]:
    """Greedy placement of label boxes, in the given order (first = most important).

    Args:
        anchors: the point each label belongs to (pixels).
        sizes: each label's ``(width, height)``.
        bounds: the box every label must stay in (the picture).
        obstacles: boxes no label may cover (markers).
        centred: whether a label may sit on its anchor (one value for all, or one per label);
            otherwise it goes beside it.
        gap_px: the least distance between two labels, and between a label and an obstacle.

    Returns:
        Per label its box, or None when no candidate place (:func:`candidate_offsets`) was free;
        no two returned boxes overlap and none leaves ``bounds``.
    """
    if len(anchors) != len(sizes):
        raise ValueError(f"{len(anchors)} anchors but {len(sizes)} sizes")
    flags = [centred] * len(anchors) if isinstance(centred, bool) else list(centred)
    taken: list[Box] = list(obstacles)
    placed: list[Box | None] = []
    for (ax, ay), (w, h), flag in zip(anchors, sizes, flags):
        chosen: Box | None = None
        for dx, dy in candidate_offsets(w, h, flag):
            cx, cy = ax + dx, ay + dy
            box = (cx - w / 2.0, cy - h / 2.0, cx + w / 2.0, cy + h / 2.0)
            inside = box[0] >= bounds[0] and box[1] >= bounds[1] and box[2] <= bounds[2] and box[3] <= bounds[3]
            if inside and not any(boxes_overlap(box, other, gap_px) for other in taken):
                chosen = box
                break
        placed.append(chosen)
        if chosen is not None:
            taken.append(chosen)
    return placed


@dataclass(frozen=True, slots=True)
class MapLabel:
    """A text to write on a map near a point.

    Attributes:
        text: the text.
        anchor_xy: the point it belongs to (pixels).
        size_px: font size.
        fill: text colour.
        stroke_px: width of the white halo around the letters.
        centred: whether it may sit on its anchor (room names, furniture) or goes beside it
            (step numbers, view ids next to their markers).
    """

    text: str
    anchor_xy: tuple[float, float]
    size_px: int
    fill: RGB255 = _TEXT
    stroke_px: int = 1
    centred: bool = True


def draw_labels(image: Image.Image, labels: Sequence[MapLabel], obstacles: Iterable[Box] = ()) -> list[Box | None]:
    """Write ``labels`` on ``image`` where they fit (module docstring), the first ones first.

    Returns:
        Per label the box it was written in, or None when it was left out.
    """
    draw = ImageDraw.Draw(image)
    fonts: dict[int, ImageFont.FreeTypeFont | ImageFont.ImageFont] = {}
    extents = []
    for label in labels:
        font = fonts.setdefault(label.size_px, ImageFont.load_default(size=label.size_px))
        extents.append(draw.textbbox((0.0, 0.0), label.text, font=font, anchor="mm", stroke_width=label.stroke_px))
    sizes = [(r - left, b - t) for left, t, r, b in extents]
    boxes = place_labels(
        [lab.anchor_xy for lab in labels],
        sizes,
        (0.0, 0.0, float(image.width), float(image.height)),
        obstacles,
        [lab.centred for lab in labels],
    )
    for label, extent, box in zip(labels, extents, boxes):
        if box is None:
            continue
        # the text's own box, centred on the place found: its draw point is offset by the extent's centre
        x = (box[0] + box[2]) / 2.0 - (extent[0] + extent[2]) / 2.0
        y = (box[1] + box[3]) / 2.0 - (extent[1] + extent[3]) / 2.0
        draw.text(
            (x, y),
            label.text,
            fill=label.fill,
            font=fonts[label.size_px],
            anchor="mm",
            stroke_width=label.stroke_px,
            stroke_fill=_WHITE,
        )
    return boxes


@dataclass(frozen=True, slots=True)
class LegendEntry:
    """One marker kind of a map's legend.

    Attributes:
        text: what the marker means.
        colour: the marker's colour.
        marker: how it is drawn: a line, a filled dot, a ring, an arrow, or a filled box.
    """

    text: str
    colour: RGB255
    marker: Literal["line", "dot", "ring", "arrow", "box"] = "dot"


_SWATCH_PX = 18
_LEGEND_PAD_PX = 6


def _legend_rows(
    entries: Sequence[LegendEntry],
    width: int,
    font: ImageFont.FreeTypeFont | ImageFont.ImageFont,
) -> list[list[tuple[LegendEntry, float]]]:
    """The entries flowed into rows of at most ``width`` pixels, each with its x."""
    rows: list[list[tuple[LegendEntry, float]]] = [[]]
    x = float(_LEGEND_PAD_PX)
    for entry in entries:
        item = _SWATCH_PX + 4 + font.getlength(entry.text) + 14
        if rows[-1] and x + item > width:
            rows.append([])
            x = float(_LEGEND_PAD_PX)
        rows[-1].append((entry, x))
        x += item
    return rows


def legend_height(entries: Sequence[LegendEntry], width: int, size_px: int = 12) -> int:
    """The height of the band :func:`append_legend` adds under a picture ``width`` pixels wide."""
    if not entries:
        return 0
    rows = _legend_rows(entries, width, ImageFont.load_default(size=size_px))
    return len(rows) * (_SWATCH_PX + 4) + 2 * _LEGEND_PAD_PX


def append_legend(image: Image.Image, entries: Sequence[LegendEntry], size_px: int = 12) -> Image.Image:
    """``image`` with a white band below it holding one swatch and text per entry, flowed into
    as many rows as the width needs (:func:`legend_height` high); ``image`` itself without entries."""
    if not entries:
        return image
    font = ImageFont.load_default(size=size_px)
    band = legend_height(entries, image.width, size_px)
    out = Image.new("RGB", (image.width, image.height + band), _WHITE)
    out.paste(image, (0, 0))
    draw = ImageDraw.Draw(out)
    draw.line([(0, image.height), (image.width, image.height)], fill=(200, 200, 200), width=1)
    for r, row in enumerate(_legend_rows(entries, image.width, font)):
        top = image.height + _LEGEND_PAD_PX + r * (_SWATCH_PX + 4)
        for entry, x in row:
            cx, cy, s = x + _SWATCH_PX / 2.0, top + _SWATCH_PX / 2.0, _SWATCH_PX / 2.0
            if entry.marker == "line":
                draw.line([(x, cy), (x + _SWATCH_PX, cy)], fill=entry.colour, width=3)
            elif entry.marker == "dot":
                draw.ellipse([cx - s / 2, cy - s / 2, cx + s / 2, cy + s / 2], fill=entry.colour)
            elif entry.marker == "ring":
                draw.ellipse([cx - s / 2, cy - s / 2, cx + s / 2, cy + s / 2], outline=entry.colour, width=2)
            elif entry.marker == "arrow":
                draw.line([(x, cy), (x + _SWATCH_PX, cy)], fill=entry.colour, width=2)
                draw.line(
                    [(x + _SWATCH_PX - 5, cy - 4), (x + _SWATCH_PX, cy), (x + _SWATCH_PX - 5, cy + 4)],
                    fill=entry.colour,
                    width=2,
                )
            else:
                draw.rectangle([x + 2, cy - s + 2, x + _SWATCH_PX - 2, cy + s - 2], fill=entry.colour, outline=_TEXT)
            draw.text((x + _SWATCH_PX + 4, cy), entry.text, fill=_TEXT, font=font, anchor="lm")
    return out
