"""A floor plan as plain records: what a top-down map of a place is drawn from.

A :class:`FloorPlan` holds the rooms as named, typed polygons and everything seen from above as
axis-aligned boxes: the walls, the door frames, the furniture (with a label, a footprint and the
coloured boxes it is made of, each with the height of its top) and the windows. The pictures of
:mod:`obsgraph.viz` draw from it and from nothing else, so they do not need the simulator that
made the place: an embedded house turns into a plan with
:func:`obsgraph.envs.embedded.plan.floor_plan`, another source can write one of its own.

Conventions: metres, world frame, z up; ``(x, y)`` is the floor plane. Colours are RGB in
``[0, 1]``. A plan is written as a versioned JSON document (:meth:`FloorPlan.to_json`) and read
back strictly (:meth:`FloorPlan.from_json`): unknown keys, missing keys, wrong types and a wrong
``format`` or ``version`` are a :class:`~obsgraph.core.errors.FormatError`.

>>> plan = FloorPlan((0.0, 0.0, 4.0, 3.0), rooms=(PlanRoom("kitchen", "kitchen", ((0, 0), (4, 0), (4, 3), (0, 3))),))
>>> FloorPlan.from_json(plan.to_json()) == plan
True
>>> plan.room_at((1.0, 1.0)).name
'kitchen'
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pydantic
from numpy.typing import ArrayLike, NDArray

from obsgraph.core.errors import FormatError

__all__ = [
    "PLAN_FORMAT",
    "PLAN_VERSION",
    "FloorPlan",
    "PlanBox",
    "PlanItem",
    "PlanRoom",
]

#: The ``format`` field of a floor-plan document.
PLAN_FORMAT = "obsgraph-floor-plan"
#: The ``version`` field of a floor-plan document this code reads and writes.
PLAN_VERSION = 1

XY = tuple[float, float]
#: Points closer than this to a room's outline count as inside it (metres).
_EDGE_TOLERANCE_M = 1e-9


def _finite(*values: float) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values)


@dataclass(frozen=True, slots=True)
class PlanBox:
    """An axis-aligned box seen from above.

    Attributes:
        min_xy: its smallest corner ``(x, y)``.
        max_xy: its largest corner ``(x, y)``.
        top_z: the height of its top; a map draws boxes in order of their tops, so that what
            stands on a table covers the table.
        rgb: its colour, components in ``[0, 1]``.
    """

    min_xy: XY
    max_xy: XY
    top_z: float
    rgb: tuple[float, float, float]

    def __post_init__(self) -> None:
        if not (_finite(*self.min_xy, *self.max_xy, self.top_z) and len(self.min_xy) == len(self.max_xy) == 2):
            raise FormatError(
                f"a plan box needs finite corners and top, got {self.min_xy}, {self.max_xy}, {self.top_z}"
            )
        if self.min_xy[0] > self.max_xy[0] or self.min_xy[1] > self.max_xy[1]:
            raise FormatError(f"a plan box's min corner {self.min_xy} exceeds its max corner {self.max_xy}")
        if len(self.rgb) != 3 or not all(_finite(c) and 0.0 <= c <= 1.0 for c in self.rgb):
            raise FormatError(f"a plan box's rgb components must be in [0, 1], got {self.rgb}")


@dataclass(frozen=True, slots=True)
class PlanItem:
    """A piece of furniture (or a door): what it is, where it stands and what it is made of.

    Attributes:
        label: its category (``"table lamp"``).
        min_xy: the smallest corner of its footprint (the whole object, every part included).
        max_xy: the largest corner of its footprint.
        parts: its boxes, each in its own colour; parts high above the floor that would hide
            the map (a door frame's lintel, a wall shelf above head height) may be left out.
        labelled: whether a map writes its label (doors are drawn but not named).
    """

    label: str
    min_xy: XY
    max_xy: XY
    parts: tuple[PlanBox, ...] = ()
    labelled: bool = True

    def __post_init__(self) -> None:
        if not self.label:
            raise FormatError("a plan item needs a label")
        if not (_finite(*self.min_xy, *self.max_xy) and len(self.min_xy) == len(self.max_xy) == 2):
            raise FormatError(f"plan item {self.label!r}: its footprint needs finite corners")
        if self.min_xy[0] > self.max_xy[0] or self.min_xy[1] > self.max_xy[1]:
            raise FormatError(f"plan item {self.label!r}: min corner {self.min_xy} exceeds max corner {self.max_xy}")

    @property
    def centre_xy(self) -> XY:
        """The centre of its footprint, where a map writes its label."""
        return ((self.min_xy[0] + self.max_xy[0]) / 2.0, (self.min_xy[1] + self.max_xy[1]) / 2.0)


@dataclass(frozen=True, slots=True)
class PlanRoom:
    """A room of the plan.

    Attributes:
        name: its display name, unique in the plan (``"bedroom 2"``).
        room_type: its type (``"bedroom"``); maps fill the floor by type.
        polygon_xy: its outline, at least 3 corners ``(x, y)`` in order (either turning sense).
    """

    name: str
    room_type: str
    polygon_xy: tuple[XY, ...]

    def __post_init__(self) -> None:
        if len(self.polygon_xy) < 3:
            raise FormatError(f"room {self.name!r}: a room polygon has at least 3 corners, got {len(self.polygon_xy)}")
        if not all(len(p) == 2 and _finite(*p) for p in self.polygon_xy):
            raise FormatError(f"room {self.name!r}: polygon corners must be finite (x, y) pairs")

    @property
    def min_xy(self) -> XY:
        """The smallest corner of the polygon's bounding box."""
        return (min(p[0] for p in self.polygon_xy), min(p[1] for p in self.polygon_xy))

    @property
    def max_xy(self) -> XY:
        """The largest corner of the polygon's bounding box."""
        return (max(p[0] for p in self.polygon_xy), max(p[1] for p in self.polygon_xy))

    @property
    def centre_xy(self) -> XY:
        """The centre of the polygon's bounding box, where a map writes the room's name."""
        (x0, y0), (x1, y1) = self.min_xy, self.max_xy
        return ((x0 + x1) / 2.0, (y0 + y1) / 2.0)

    @property
    def is_rectangle(self) -> bool:
        """Whether the polygon is an axis-aligned rectangle (4 corners on its bounding box)."""
        (x0, y0), (x1, y1) = self.min_xy, self.max_xy
        corners = {(x0, y0), (x1, y0), (x1, y1), (x0, y1)}
        return len(self.polygon_xy) == 4 and {(float(x), float(y)) for x, y in self.polygon_xy} == corners

    def contains(self, xy: ArrayLike) -> NDArray[np.bool_]:
        """Whether each ``(..., 2)`` point lies in the polygon (its outline included)."""
        p = np.asarray(xy, dtype=np.float64)
        x, y = p[..., 0], p[..., 1]
        corners = np.asarray(self.polygon_xy, dtype=np.float64)
        inside = np.zeros(x.shape, dtype=bool)
        on_edge = np.zeros(x.shape, dtype=bool)
        for (ax, ay), (bx, by) in zip(corners, np.roll(corners, -1, axis=0)):
            crosses = (ay > y) != (by > y)
            with np.errstate(divide="ignore", invalid="ignore"):
                x_cross = ax + (y - ay) * (bx - ax) / (by - ay)
            inside ^= crosses & (x < x_cross)
            length = math.hypot(bx - ax, by - ay)
            distance = np.abs((bx - ax) * (y - ay) - (by - ay) * (x - ax)) / max(length, 1e-300)
            within = (
                (x >= min(ax, bx) - _EDGE_TOLERANCE_M)
                & (x <= max(ax, bx) + _EDGE_TOLERANCE_M)
                & (y >= min(ay, by) - _EDGE_TOLERANCE_M)
                & (y <= max(ay, by) + _EDGE_TOLERANCE_M)
            )
            on_edge |= within & (distance <= _EDGE_TOLERANCE_M)
        return inside | on_edge


class _BoxDocument(pydantic.BaseModel):
    model_config = pydantic.ConfigDict(extra="forbid", strict=True)
    min_xy: XY
    max_xy: XY
    top_z: float
    rgb: tuple[float, float, float]


class _ItemDocument(pydantic.BaseModel):
    model_config = pydantic.ConfigDict(extra="forbid", strict=True)
    label: str
    min_xy: XY
    max_xy: XY
    parts: tuple[_BoxDocument, ...]
    labelled: bool


class _RoomDocument(pydantic.BaseModel):
    model_config = pydantic.ConfigDict(extra="forbid", strict=True)
    name: str
    room_type: str
    polygon_xy: tuple[XY, ...]


class _PlanDocument(pydantic.BaseModel):
    model_config = pydantic.ConfigDict(extra="forbid", strict=True)
    format: Literal["obsgraph-floor-plan"]
    version: Literal[1]
    bounds_xy: tuple[float, float, float, float]
    rooms: tuple[_RoomDocument, ...]
    walls: tuple[_BoxDocument, ...]
    door_frames: tuple[_BoxDocument, ...]
    furniture: tuple[_ItemDocument, ...]
    windows: tuple[_BoxDocument, ...]


def _box(document: _BoxDocument) -> PlanBox:
    return PlanBox(document.min_xy, document.max_xy, document.top_z, document.rgb)


@dataclass(frozen=True, slots=True)
class FloorPlan:
    """A place seen from above (module docstring).

    Two plans compare equal iff all their records are equal (exact floats).

    Attributes:
        bounds_xy: ``(xmin, ymin, xmax, ymax)`` of the place; a map covers this box.
        rooms: the rooms, in the place's own order.
        walls: the wall boxes (openings for doorways and windows cut out).
        door_frames: the boxes of the doorways' frames.
        furniture: the furniture and the doors, in the place's own order.
        windows: the window boxes.
    """

    bounds_xy: tuple[float, float, float, float]
    rooms: tuple[PlanRoom, ...] = ()
    walls: tuple[PlanBox, ...] = ()
    door_frames: tuple[PlanBox, ...] = ()
    furniture: tuple[PlanItem, ...] = ()
    windows: tuple[PlanBox, ...] = ()

    def __post_init__(self) -> None:
        if len(self.bounds_xy) != 4 or not _finite(*self.bounds_xy):
            raise FormatError(f"a floor plan's bounds are 4 finite numbers, got {self.bounds_xy}")
        x0, y0, x1, y1 = self.bounds_xy
        if not (x0 < x1 and y0 < y1):
            raise FormatError(f"a floor plan's bounds must have xmin < xmax and ymin < ymax, got {self.bounds_xy}")
        names = [r.name for r in self.rooms]
        if len(set(names)) != len(names):
            raise FormatError(f"room names must be unique in a floor plan, got {names}")

    @property
    def size_m(self) -> XY:
        """Width and depth of :attr:`bounds_xy` (metres)."""
        x0, y0, x1, y1 = self.bounds_xy
        return (x1 - x0, y1 - y0)

    def room_at(self, xy: Sequence[float]) -> PlanRoom | None:
        """The first room whose polygon contains the point ``(x, y)``, or None."""
        point = np.asarray(xy, dtype=np.float64)
        if point.shape != (2,):
            raise FormatError(f"room_at takes one (x, y) point, got shape {point.shape}")
        return next((r for r in self.rooms if bool(r.contains(point))), None)

    def to_json_dict(self) -> dict[str, Any]:
        """The plan as a JSON-ready dict ``{"format": "obsgraph-floor-plan", "version": 1, ...}``."""
        body = asdict(self)
        return {"format": PLAN_FORMAT, "version": PLAN_VERSION, **json.loads(json.dumps(body))}

    @classmethod
    def from_json_dict(cls, data: Mapping[str, Any]) -> FloorPlan:
        """Parse :meth:`to_json_dict` output strictly (module docstring).

        Raises:
            FormatError: the data is not a floor-plan document of this version.
        """
        if not isinstance(data, Mapping):
            raise FormatError(f"a floor-plan document is a JSON object, got {type(data).__name__}")
        try:
            text = json.dumps(dict(data), allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise FormatError(f"a floor-plan document holds plain JSON values only: {exc}") from exc
        return cls.from_json(text)

    def to_json(self, indent: int | None = None) -> str:
        """The plan document as JSON text (deterministic: same plan, same text)."""
        return json.dumps(self.to_json_dict(), indent=indent)

    @classmethod
    def from_json(cls, text: str) -> FloorPlan:
        """Parse :meth:`to_json` output strictly (module docstring).

        Raises:
            FormatError: the text is not a floor-plan document of this version.
        """
        try:
            header = json.loads(text)
        except json.JSONDecodeError as exc:
            raise FormatError(f"a floor-plan document must be JSON: {exc}") from exc
        if not isinstance(header, dict):
            raise FormatError(f"a floor-plan document is a JSON object, got {type(header).__name__}")
        if header.get("format") != PLAN_FORMAT:
            raise FormatError(f"expected format {PLAN_FORMAT!r}, got {header.get('format')!r}")
        if header.get("version") != PLAN_VERSION:
            raise FormatError(
                f"unsupported {PLAN_FORMAT} version {header.get('version')!r} (this code reads version {PLAN_VERSION})"
            )
        try:
            doc = _PlanDocument.model_validate_json(text)
            return cls(
                doc.bounds_xy,
                tuple(PlanRoom(r.name, r.room_type, r.polygon_xy) for r in doc.rooms),
                tuple(_box(b) for b in doc.walls),
                tuple(_box(b) for b in doc.door_frames),
                tuple(
                    PlanItem(i.label, i.min_xy, i.max_xy, tuple(_box(b) for b in i.parts), i.labelled)
                    for i in doc.furniture
                ),
                tuple(_box(b) for b in doc.windows),
            )
        except pydantic.ValidationError as exc:
            raise FormatError(f"not a valid floor-plan document: {exc}") from exc

    def save(self, path: str | Path) -> None:
        """Write the plan document to ``path`` (JSON)."""
        Path(path).write_text(self.to_json(), encoding="utf-8")

    @classmethod
    def load(cls, path: str | Path) -> FloorPlan:
        """Read a plan document written by :meth:`save`.

        Raises:
            FormatError: the file cannot be read or is not a floor-plan document.
        """
        try:
            text = Path(path).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise FormatError(f"cannot read floor-plan document {path}: {exc}") from exc
        return cls.from_json(text)
