"""The catalogue of the embedded world, as data: colours, object categories and room types.

Every object of a procedural house (:mod:`obsgraph.envs.embedded.house`) is an instance of a
:class:`CategorySpec`: where it appears (room types with weights), how it is placed (floor,
against a wall, on a support, on a wall, in a doorway, in an exterior wall), its size ranges, its
colour palette, its optional :class:`StateSpec` and the categories a detector may confuse it
with. Its geometry is a composition of axis-aligned boxes built by :func:`build_parts` in the
object's local frame:

- origin at the centre of the bottom face of the object's nominal body (``depth × width ×
  height``), z up;
- local +x is the object's *front* (the side facing the room for things against a wall), so the
  nominal body spans ``x ∈ [-depth/2, depth/2]``, ``y ∈ [-width/2, width/2]``, ``z ∈ [0, height]``;
  parts may stick out of it (an open fridge door, a faucet, the flame of a candle).

States change what a renderer shows: ``open`` swings a door panel 90° out of the front (or slides
a drawer out, or folds a dishwasher door down) and uncovers a differently coloured interior;
``on`` draws a part emissive in a bright shade (lamp shade, TV screen, stove burners, flame);
toilet seat ``up`` stands the seat box vertical; a laptop ``closed`` lies its lid flat.

Background kinds (:class:`BackgroundKind`: wall, floor, ceiling, door frame) are not categories
but get instance ids too, so that renderers' instance buffers cover every pixel.

Dense houses (:meth:`~obsgraph.envs.embedded.house.HouseConfig.hm3d`) read more of the catalogue:
the long tail of categories that have only :attr:`CategorySpec.dense_room_weights` (shelving
units, a kitchen island, picture frames, phones, jars, toothbrushes …), the ``dense_supports`` and
``dense_max_per_room`` of the others, the furniture of :data:`DENSE_ANCHORS`, and the surfaces
things stand on, :func:`support_surfaces` (tops, a sink's strips, a bed, a sofa seat, the levels of
open shelving and the free end of each bookshelf level). The default generator reads none of it.
Some long-tail things show their state or their named colour only up close: a phone's screen, a
desk lamp's bulb, a router's or a coffee maker's LEDs, a toothbrush's handle, a jar's lid.

>>> get_category("fridge").state.values
('closed', 'open')
>>> "nightstand" in get_category("cabinet").similar
True
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from enum import Enum
from types import MappingProxyType

from obsgraph.core.errors import ConfigError

__all__ = [
    "RGB",
    "COLOURS",
    "get_colour_rgb",
    "BackgroundKind",
    "Placement",
    "Relation",
    "Shape",
    "StateEffect",
    "StateSpec",
    "SizeRange",
    "CategorySpec",
    "AnchorSpec",
    "RoomTypeSpec",
    "PartBox",
    "CATEGORIES",
    "ROOM_TYPES",
    "CONFUSION_GROUPS",
    "has_category",
    "get_category",
    "has_room_type",
    "get_room_type",
    "build_parts",
    "SupportSurface",
    "MAX_SURFACE_Z_M",
    "support_surfaces",
    "open_shelf_levels",
    "build_ajar_door",
    "DENSE_ANCHORS",
    "dense_anchors",
]

#: An RGB colour, components in ``[0, 1]``.
RGB = tuple[float, float, float]

#: The named colours objects are painted with (the ``colour`` attribute of an object).
COLOURS: Mapping[str, RGB] = MappingProxyType(
    {
        "red": (0.80, 0.12, 0.12),
        "orange": (0.95, 0.50, 0.10),
        "yellow": (0.95, 0.85, 0.15),
        "green": (0.15, 0.58, 0.20),
        "blue": (0.15, 0.30, 0.80),
        "purple": (0.50, 0.20, 0.65),
        "pink": (0.95, 0.55, 0.72),
        "brown": (0.50, 0.30, 0.15),
        "beige": (0.87, 0.80, 0.64),
        "white": (0.95, 0.95, 0.95),
        "grey": (0.50, 0.50, 0.52),
        "black": (0.10, 0.10, 0.10),
    }
)


def get_colour_rgb(name: str) -> RGB:
    """The RGB of a named colour; raises :class:`ConfigError` for an unknown name."""
    try:
        return COLOURS[name]
    except KeyError:
        raise ConfigError(f"unknown colour {name!r}; known: {sorted(COLOURS)}") from None


class BackgroundKind(str, Enum):
    """Structural parts of a house that get instance ids but are not objects."""

    WALL = "wall"
    FLOOR = "floor"
    CEILING = "ceiling"
    DOOR_FRAME = "door frame"


class Placement(str, Enum):
    """How instances of a category are placed in a room."""

    FLOOR_WALL = "floor_wall"
    """On the floor with its back against a wall, facing into the room."""
    FLOOR_FREE = "floor_free"
    """On the floor anywhere in the room, yaw any multiple of 90°."""
    SUPPORT = "support"
    """On the top surface of a support object (see :attr:`CategorySpec.supports`)."""
    WALL = "wall"
    """Hung on a wall, bottom at a height in :attr:`CategorySpec.mount_z_m`."""
    EXTERIOR_WALL = "exterior_wall"
    """Set into an exterior wall (windows); the wall gets an opening."""
    DOORWAY = "doorway"
    """In a doorway (doors)."""


class Relation(str, Enum):
    """How an anchor object of a room is placed relative to an earlier one (its reference)."""

    PLACE = "place"
    """Independently, by the category's own :class:`Placement`."""
    BESIDE = "beside"
    """Next to the reference, same yaw, backs aligned (a nightstand beside a bed)."""
    IN_FRONT_OF = "in_front_of"
    """In front of the reference, facing it (an office chair at a desk)."""
    AROUND = "around"
    """Along the sides of the reference, facing it (chairs around a dining table)."""
    ON = "on"
    """On the reference's top surface (a TV on a TV stand)."""
    OPPOSITE = "opposite"
    """Against the wall opposite the reference, facing it (a TV stand facing a sofa)."""
    ABOVE = "above"
    """On the wall behind the reference, above it (a mirror above a sink)."""


class StateEffect(str, Enum):
    """How the non-default value of a state shows in the picture."""

    SWING = "swing"
    """``open``: door panel(s) rotated 90° out of the front about the hinge, interior uncovered."""
    SLIDE = "slide"
    """``open``: the top drawer translated out of the front."""
    FOLD_DOWN = "fold_down"
    """``open``: the front door folded down to horizontal, interior and racks uncovered."""
    GLOW = "glow"
    """``on``: a part (shade, screen, burners, flame) drawn emissive in a bright shade."""
    FLIP = "flip"
    """Seat ``up``: the seat box stands vertical; laptop ``open``: the lid stands up, screen lit."""


@dataclass(frozen=True, slots=True)
class StateSpec:
    """The states a category can be in.

    Attributes:
        values: the state names, the first being the default (e.g. ``("closed", "open")``).
        weights: sampling weights of the values (same length, positive sum).
        effect: how the non-default value changes geometry or colour.
    """

    values: tuple[str, ...]
    weights: tuple[float, ...]
    effect: StateEffect

    def __post_init__(self) -> None:
        if len(self.values) < 2 or len(self.values) != len(self.weights) or sum(self.weights) <= 0:
            raise ConfigError(f"a state needs >= 2 values with one weight each: {self.values} {self.weights}")


@dataclass(frozen=True, slots=True)
class SizeRange:
    """Uniform size ranges in metres of an object's nominal body (local frame, see module doc).

    Attributes:
        depth_m: ``(low, high)`` extent along local x (front-back).
        width_m: ``(low, high)`` extent along local y (left-right).
        height_m: ``(low, high)`` extent along z.
    """

    depth_m: tuple[float, float]
    width_m: tuple[float, float]
    height_m: tuple[float, float]

    def __post_init__(self) -> None:
        for name in ("depth_m", "width_m", "height_m"):
            lo, hi = getattr(self, name)
            if not 0.0 < lo <= hi:
                raise ConfigError(f"size range {name} must satisfy 0 < low <= high, got {(lo, hi)}")


class Shape(str, Enum):
    """The box composition an object is built from (see :func:`build_parts`)."""

    TABLE = "table"
    DESK = "desk"
    WORKBENCH = "workbench"
    BENCH = "bench"
    CHAIR = "chair"
    STOOL = "stool"
    OFFICE_CHAIR = "office_chair"
    BED = "bed"
    SOFA = "sofa"
    CABINET = "cabinet"
    CONSOLE = "console"
    DRAWERS = "drawers"
    BOOKSHELF = "bookshelf"
    SHOE_RACK = "shoe_rack"
    FRIDGE = "fridge"
    STOVE = "stove"
    COUNTER = "counter"
    SINK = "sink"
    DISHWASHER = "dishwasher"
    TOILET = "toilet"
    BATHTUB = "bathtub"
    SHOWER = "shower"
    WASHER = "washer"
    DRYER = "dryer"
    MICROWAVE = "microwave"
    LAMP = "lamp"
    PLANT = "plant"
    SCREEN = "screen"
    LAPTOP = "laptop"
    PICTURE = "picture"
    CLOCK = "clock"
    MIRROR = "mirror"
    WHITEBOARD = "whiteboard"
    WINDOW = "window"
    DOOR = "door"
    SHELF = "shelf"
    RADIATOR = "radiator"
    TOWEL = "towel"
    PIANO = "piano"
    CAR = "car"
    BICYCLE = "bicycle"
    COAT_RACK = "coat_rack"
    TRASH_CAN = "trash_can"
    BASKET = "basket"
    IRONING_BOARD = "ironing_board"
    SPEAKER = "speaker"
    CARTON = "carton"
    TOOLBOX = "toolbox"
    RUG = "rug"
    MUG = "mug"
    CUP = "cup"
    BOWL = "bowl"
    SLAB = "slab"
    VASE = "vase"
    BOTTLE = "bottle"
    DISPENSER = "dispenser"
    JUG = "jug"
    BOOK = "book"
    REMOTE = "remote"
    KEYBOARD = "keyboard"
    TOWER = "tower"
    PRINTER = "printer"
    KETTLE = "kettle"
    TOASTER = "toaster"
    POT = "pot"
    CANDLE = "candle"
    OPEN_SHELVES = "open_shelves"
    ISLAND = "island"
    OTTOMAN = "ottoman"
    FRAME = "frame"
    TISSUE_BOX = "tissue_box"
    PHONE = "phone"
    DESK_LAMP = "desk_lamp"
    COFFEE_MAKER = "coffee_maker"
    ROUTER = "router"
    TOOTHBRUSH = "toothbrush"
    JAR = "jar"
    ROLL = "roll"
    HEADPHONES = "headphones"
    PEN_HOLDER = "pen_holder"
    CLOTHES = "clothes"
    TOY = "toy"
    FIGURINE = "figurine"
    KNIFE_BLOCK = "knife_block"
    DISH_RACK = "dish_rack"
    BLENDER = "blender"
    CAN = "can"
    HAIRBRUSH = "hairbrush"


@dataclass(frozen=True, slots=True)
class CategorySpec:
    """One object category.

    Attributes:
        name: lower-case category name, the label perception reports (e.g. ``"table lamp"``).
        shape: the box composition of its instances.
        placement: how instances are placed.
        size: ranges of the nominal body size (metres).
        palette: named colours (keys of :data:`COLOURS`) an instance may have.
        room_weights: ``(room type, weight)`` pairs: the room types it appears in as a random
            extra, and how likely it is drawn there relative to other categories.
        supports: for ``SUPPORT`` placement, the categories it may stand on.
        mount_z_m: for ``WALL`` / ``EXTERIOR_WALL`` placement, the ``(low, high)`` height of its
            bottom above the floor (metres).
        state: the states it can be in, or None.
        max_per_room: at most this many instances in one room.
        blocks_walking: False for flat things the agent walks over (rugs).
        similar: categories a detector may confuse it with (filled from
            :data:`CONFUSION_GROUPS`).
        dense_room_weights: ``(room type, weight)`` pairs added to ``room_weights`` in dense
            houses only (:attr:`~obsgraph.envs.embedded.house.HouseConfig.long_tail`). The
            long-tail categories have *only* these, so the default generator (and every question
            template that reads :meth:`weight_in` without ``dense``) never sees them.
        dense_supports: for ``SUPPORT`` placement, categories it may also stand on (or in) in dense
            houses, beyond ``supports``.
        dense_max_per_room: at most this many instances in one room of a dense house; None keeps
            ``max_per_room``.
    """

    name: str
    shape: Shape
    placement: Placement
    size: SizeRange
    palette: tuple[str, ...]
    room_weights: tuple[tuple[str, float], ...]
    supports: tuple[str, ...] = ()
    mount_z_m: tuple[float, float] = (0.0, 0.0)
    state: StateSpec | None = None
    max_per_room: int = 3
    blocks_walking: bool = True
    similar: tuple[str, ...] = ()
    dense_room_weights: tuple[tuple[str, float], ...] = ()
    dense_supports: tuple[str, ...] = ()
    dense_max_per_room: int | None = None

    def __post_init__(self) -> None:
        unknown = [c for c in self.palette if c not in COLOURS]
        if not self.palette or unknown:
            raise ConfigError(f"{self.name}: palette must name known colours, unknown: {unknown}")
        if (self.placement is Placement.SUPPORT) != bool(self.supports):
            raise ConfigError(f"{self.name}: exactly the SUPPORT placement lists supports")
        if self.dense_supports and self.placement is not Placement.SUPPORT:
            raise ConfigError(f"{self.name}: only the SUPPORT placement lists dense_supports")
        if self.dense_max_per_room is not None and self.dense_max_per_room < 1:
            raise ConfigError(f"{self.name}: dense_max_per_room must be >= 1 or None")

    def weight_in(self, room_type: str, dense: bool = False) -> float:
        """The weight of this category among the extras of ``room_type`` (0 when absent).

        Args:
            room_type: a room type name.
            dense: also count :attr:`dense_room_weights` (the weight in a dense house).
        """
        weight = sum(w for t, w in self.room_weights if t == room_type)
        if dense:
            weight += sum(w for t, w in self.dense_room_weights if t == room_type)
        return weight

    def supports_in(self, dense: bool = False) -> tuple[str, ...]:
        """The categories it may stand on: :attr:`supports`, plus :attr:`dense_supports` when ``dense``."""
        return self.supports + self.dense_supports if dense else self.supports

    def max_in_room(self, dense: bool = False) -> int:
        """The most instances one room holds: :attr:`max_per_room`, or :attr:`dense_max_per_room`
        in a dense house when it is set."""
        if dense and self.dense_max_per_room is not None:
            return self.dense_max_per_room
        return self.max_per_room

    @property
    def is_long_tail(self) -> bool:
        """Whether only dense houses hold it (it has :attr:`dense_room_weights` and no ``room_weights``)."""
        return not self.room_weights and bool(self.dense_room_weights)


@dataclass(frozen=True, slots=True)
class AnchorSpec:
    """One entry of a room type's anchor furniture, placed before the random extras.

    Attributes:
        categories: alternatives; one is drawn uniformly (``("bathtub", "shower")``).
        relation: how it is placed relative to ``reference``.
        reference: the category of an earlier anchor of the room it relates to (its first
            instance), or None for :attr:`Relation.PLACE`.
        count: ``(low, high)`` number of instances, inclusive.
        probability: chance that the entry is used at all.
        gap_m: ``(low, high)`` distance to the reference (metres) for BESIDE, IN_FRONT_OF,
            AROUND and ABOVE.
    """

    categories: tuple[str, ...]
    relation: Relation = Relation.PLACE
    reference: str | None = None
    count: tuple[int, int] = (1, 1)
    probability: float = 1.0
    gap_m: tuple[float, float] = (0.05, 0.15)

    def __post_init__(self) -> None:
        if (self.relation is Relation.PLACE) != (self.reference is None):
            raise ConfigError(f"{self.categories}: exactly the relations other than PLACE need a reference")
        if not 0 <= self.count[0] <= self.count[1] or not 0.0 <= self.probability <= 1.0:
            raise ConfigError(f"{self.categories}: bad count {self.count} or probability {self.probability}")


@dataclass(frozen=True, slots=True)
class RoomTypeSpec:
    """One room type.

    Attributes:
        name: lower-case room type (``"living room"``).
        area_m2: ``(low, high)`` floor area range (metres²) the layout aims at.
        aspect: ``(low, high)`` range of long side / short side (hallways are narrow).
        min_side_m: the shortest acceptable side (metres).
        max_side_m: the longest acceptable short side (metres); keeps hallways narrow.
        floor_rgb: floor colour (wood, tiles, carpet, concrete).
        anchors: the furniture every room of this type gets first, in order.
        extras_per_m2: expected random extra objects per m² at object density 1.
        house_weight: how often the type is drawn for rooms beyond the required ones.
        max_per_house: at most this many rooms of the type while other types are available.
        has_windows: whether its exterior walls get windows.
    """

    name: str
    area_m2: tuple[float, float]
    aspect: tuple[float, float]
    min_side_m: float
    max_side_m: float
    floor_rgb: RGB
    anchors: tuple[AnchorSpec, ...]
    extras_per_m2: float
    house_weight: float
    max_per_house: int
    has_windows: bool = True


@dataclass(frozen=True, slots=True)
class PartBox:
    """One box of an object in its local frame (module doc), corners in metres.

    Attributes:
        min_xyz: smallest corner ``(x, y, z)``.
        max_xyz: largest corner ``(x, y, z)``.
        rgb: colour, components in ``[0, 1]``.
        emissive: drawn at full brightness (lit lamp shade, screen that is on).
    """

    min_xyz: tuple[float, float, float]
    max_xyz: tuple[float, float, float]
    rgb: RGB
    emissive: bool = False


# --------------------------------------------------------------------------------------------
# Materials and the box builders of each shape.

_WOOD: RGB = (0.45, 0.30, 0.18)
_METAL: RGB = (0.65, 0.66, 0.69)
_DARK: RGB = (0.07, 0.07, 0.08)
_PORCELAIN: RGB = (0.96, 0.96, 0.95)
_GLASS: RGB = (0.62, 0.76, 0.84)
_SKY: RGB = (0.72, 0.86, 1.00)
_MIRROR_GLASS: RGB = (0.80, 0.86, 0.90)
_SCREEN_OFF: RGB = (0.04, 0.04, 0.05)
_SCREEN_ON: RGB = (0.55, 0.80, 1.00)
_FRIDGE_LIGHT: RGB = (0.90, 0.95, 1.00)
_OVEN_LIGHT: RGB = (0.95, 0.85, 0.60)
_BURNER_ON: RGB = (1.00, 0.35, 0.08)
_BURNER_OFF: RGB = (0.28, 0.28, 0.30)
_FLAME: RGB = (1.00, 0.78, 0.22)
_CAVITY: RGB = (0.16, 0.14, 0.13)
_FOLIAGE: RGB = (0.18, 0.48, 0.16)
_FOLIAGE_LIGHT: RGB = (0.30, 0.62, 0.22)
_STONE_LIGHT: RGB = (0.82, 0.81, 0.78)
_STONE_DARK: RGB = (0.25, 0.25, 0.27)
_LINEN: RGB = (0.97, 0.97, 0.95)
_BOOK_COLOURS: tuple[RGB, ...] = (
    (0.70, 0.15, 0.12),
    (0.15, 0.28, 0.60),
    (0.20, 0.45, 0.25),
    (0.85, 0.75, 0.55),
    (0.12, 0.12, 0.14),
    (0.90, 0.55, 0.15),
    (0.45, 0.20, 0.50),
)


def _shade(c: RGB, f: float) -> RGB:
    """Darker (f < 1) version of ``c``."""
    return (c[0] * f, c[1] * f, c[2] * f)


def _tint(c: RGB, f: float) -> RGB:
    """``c`` mixed with white by fraction ``f``."""
    return (c[0] + (1 - c[0]) * f, c[1] + (1 - c[1]) * f, c[2] + (1 - c[2]) * f)


def _contrast(c: RGB) -> RGB:
    """A dark colour on bright ``c``, a light one on dark ``c``."""
    return _DARK if sum(c) > 1.6 else _LINEN


class _Parts:
    """Collects boxes given in back-origin coordinates (x from 0 at the back to depth at the front)."""

    def __init__(self, depth: float) -> None:
        self.boxes: list[PartBox] = []
        self._x_shift = depth / 2.0

    def add(
        self, x0: float, x1: float, y0: float, y1: float, z0: float, z1: float, rgb: RGB, emissive: bool = False
    ) -> None:
        s = self._x_shift
        rgb = (min(1.0, max(0.0, rgb[0])), min(1.0, max(0.0, rgb[1])), min(1.0, max(0.0, rgb[2])))
        self.boxes.append(PartBox((x0 - s, y0, z0), (x1 - s, y1, z1), rgb, emissive))


_Builder = Callable[[_Parts, float, float, float, RGB, "str | None"], None]


def _legs(p: _Parts, d: float, w: float, z1: float, rgb: RGB, leg: float, inset: float) -> None:
    for x0 in (inset, d - inset - leg):
        for y0 in (-w / 2 + inset, w / 2 - inset - leg):
            p.add(x0, x0 + leg, y0, y0 + leg, 0.0, z1, rgb)


def _table(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    top = min(0.04, 0.15 * h)
    p.add(0, d, -w / 2, w / 2, h - top, h, c)
    _legs(p, d, w, h - top, _shade(c, 0.75), min(0.05, 0.15 * min(d, w)), 0.03)


def _desk(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    top = 0.035
    p.add(0, d, -w / 2, w / 2, h - top, h, c)
    for y0 in (-w / 2 + 0.02, w / 2 - 0.05):
        p.add(0.02, d - 0.02, y0, y0 + 0.03, 0, h - top, _shade(c, 0.8))
    p.add(0.03, 0.05, -w / 2 + 0.05, w / 2 - 0.05, 0.35 * h, h - top, _shade(c, 0.8))
    p.add(0.05, d - 0.05, w / 2 - 0.45, w / 2 - 0.05, h - top - 0.15, h - top, _shade(c, 0.9))
    p.add(d - 0.05, d - 0.03, w / 2 - 0.3, w / 2 - 0.2, h - top - 0.09, h - top - 0.06, _METAL)


def _workbench(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, h - 0.05, h, c)
    _legs(p, d, w, h - 0.05, _METAL, 0.06, 0.02)
    p.add(0.06, d - 0.06, -w / 2 + 0.08, w / 2 - 0.08, 0.15, 0.18, _shade(c, 0.8))
    p.add(d - 0.02, d, -0.25 * w, 0.25 * w, h - 0.2, h - 0.05, _shade(c, 0.7))


def _bench(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, h - 0.05, h, c)
    for y0 in (-w / 2 + 0.05, w / 2 - 0.1):
        p.add(0.03, d - 0.03, y0, y0 + 0.05, 0, h - 0.05, _shade(c, 0.75))


def _chair(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    seat_z = 0.5 * h
    _legs(p, d, w, seat_z - 0.05, _shade(c, 0.7), 0.04, 0.02)
    p.add(0, d, -w / 2, w / 2, seat_z - 0.05, seat_z, c)
    p.add(0, 0.05, -w / 2, w / 2, seat_z, h, c)


def _stool(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    _legs(p, d, w, h - 0.04, _shade(c, 0.7), 0.035, 0.02)
    p.add(0, d, -w / 2, w / 2, h - 0.04, h, c)
    p.add(0.05, d - 0.05, -w / 2 + 0.05, w / 2 - 0.05, 0.25 * h, 0.25 * h + 0.02, _shade(c, 0.7))


def _office_chair(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    seat_z = 0.48 * h
    p.add(0.05 * d, 0.95 * d, -0.04, 0.04, 0, 0.05, _DARK)
    p.add(d / 2 - 0.04, d / 2 + 0.04, -0.45 * w, 0.45 * w, 0, 0.05, _DARK)
    p.add(d / 2 - 0.03, d / 2 + 0.03, -0.03, 0.03, 0.05, seat_z - 0.07, _METAL)
    p.add(0.05 * d, d, -w / 2, w / 2, seat_z - 0.07, seat_z, c)
    p.add(0, 0.07, -0.03, 0.03, seat_z - 0.07, seat_z + 0.08, _DARK)
    p.add(0, 0.07, -0.45 * w, 0.45 * w, seat_z + 0.08, h, c)


def _bed(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, 0.3, c)
    p.add(0, 0.06, -w / 2, w / 2, 0.3, h, c)
    p.add(0.06, d - 0.02, -w / 2 + 0.02, w / 2 - 0.02, 0.3, 0.5, _LINEN)
    p.add(0.42 * d, d - 0.01, -w / 2 + 0.01, w / 2 - 0.01, 0.5, 0.53, _tint(c, 0.25))
    n_pillows = 2 if w > 1.2 else 1
    span = (w - 0.1) / n_pillows
    for i in range(n_pillows):
        y0 = -w / 2 + 0.05 + i * span
        p.add(0.1, 0.42, y0 + 0.03, y0 + span - 0.03, 0.5, 0.62, _LINEN)


def _sofa(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    arm = min(0.18, 0.15 * w)
    p.add(0, d, -w / 2, w / 2, 0.05, 0.40, c)
    p.add(0, 0.22, -w / 2, w / 2, 0.40, h, c)
    for y0 in (-w / 2, w / 2 - arm):
        p.add(0, d, y0, y0 + arm, 0.40, 0.62, c)
    p.add(0.22, d - 0.02, -w / 2 + arm, w / 2 - arm, 0.40, 0.47, _tint(c, 0.12))
    _legs(p, d, w, 0.05, _DARK, 0.04, 0.03)


def _front_doors(
    p: _Parts, d: float, w: float, z0: float, z1: float, c: RGB, n: int, is_open: bool, t: float = 0.02
) -> None:
    """Door panels covering the front ``x ∈ [d - t, d]``; open: swung 90° out about the outer edges."""
    edges = [-w / 2 + i * w / n for i in range(n + 1)]
    if is_open:
        p.add(d - t, d - t + 0.005, -w / 2 + 0.02, w / 2 - 0.02, z0 + 0.02, z1 - 0.02, _CAVITY)
        p.add(
            d - t, d - t + 0.008, -w / 2 + 0.02, w / 2 - 0.02, (z0 + z1) / 2 - 0.01, (z0 + z1) / 2 + 0.01, _tint(c, 0.3)
        )
    for i in range(n):
        y0, y1 = edges[i] + 0.003, edges[i + 1] - 0.003
        hinge_left = i == 0
        if not is_open:
            p.add(d - t, d, y0, y1, z0, z1, _tint(c, 0.06))
            hy = y1 - 0.05 if hinge_left else y0 + 0.03
            p.add(d, d + 0.02, hy, hy + 0.02, (z0 + z1) / 2 - 0.06, (z0 + z1) / 2 + 0.06, _METAL)
        else:
            width = y1 - y0
            py = (y0, y0 + t) if hinge_left else (y1 - t, y1)
            p.add(d, d + width, py[0], py[1], z0, z1, _tint(c, 0.06))


def _cabinet(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d - 0.02, -w / 2, w / 2, 0, h, c)
    _front_doors(p, d, w, 0.03, h - 0.02, c, 2 if w > 0.7 else 1, state == "open")


def _console(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0.06, h, c)
    _legs(p, d, w, 0.06, _DARK, 0.04, 0.02)
    n = 3 if w > 1.4 else 2
    span = (w - 0.04) / n
    for i in range(n):
        y0 = -w / 2 + 0.02 + i * span
        p.add(d, d + 0.004, y0 + 0.02, y0 + span - 0.02, 0.1, h - 0.06, _CAVITY if i != 1 else _tint(c, 0.1))


def _drawers(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    n = 2 if h < 0.7 else 3 if h < 0.95 else 4
    p.add(0, d - 0.02, -w / 2, w / 2, 0, h, c)
    band = (h - 0.07) / n
    for i in range(n):
        z0 = 0.05 + i * band
        z1 = z0 + band - 0.01
        out = 0.6 * d if state == "open" and i == n - 1 else 0.0
        if out:
            p.add(d - 0.02, d - 0.02 + out, -w / 2 + 0.03, w / 2 - 0.03, z0 + 0.02, z1 - 0.03, _shade(c, 0.55))
        p.add(d - 0.02 + out, d + out, -w / 2 + 0.01, w / 2 - 0.01, z0, z1, _tint(c, 0.08))
        p.add(d + out, d + out + 0.02, -0.08, 0.08, (z0 + z1) / 2 - 0.01, (z0 + z1) / 2 + 0.01, _METAL)


def _bookshelf(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    t = 0.02
    p.add(0, 0.01, -w / 2, w / 2, 0, h, _shade(c, 0.8))
    p.add(0, d, -w / 2, -w / 2 + t, 0, h, c)
    p.add(0, d, w / 2 - t, w / 2, 0, h, c)
    p.add(0, d, -w / 2 + t, w / 2 - t, h - t, h, c)
    p.add(0, d, -w / 2 + t, w / 2 - t, 0, 0.05, c)
    n = max(2, int(h / 0.38))
    pitch = (h - 0.05 - t) / n
    inner = w - 2 * t
    for k in range(n):
        z0 = 0.05 + k * pitch
        if k > 0:
            p.add(0.01, d, -w / 2 + t, w / 2 - t, z0 - t, z0, c)
        y = -w / 2 + t + 0.02 * (k % 2)
        for j in range(3):
            block = inner * (0.18 + 0.06 * ((j + k) % 3))
            if y + block > w / 2 - t - 0.01:
                break
            top = z0 + (pitch - t) * (0.65 + 0.1 * ((2 * j + k) % 3))
            p.add(0.03, 0.85 * d, y, y + block, z0, top, _BOOK_COLOURS[(3 * k + j) % len(_BOOK_COLOURS)])
            y += block + 0.01


def _shoe_rack(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    t = 0.02
    p.add(0, d, -w / 2, -w / 2 + t, 0, h, c)
    p.add(0, d, w / 2 - t, w / 2, 0, h, c)
    n = 3 if h > 0.6 else 2
    pitch = (h - t) / n
    for k in range(n):
        z0 = 0.03 + k * pitch
        p.add(0, d, -w / 2 + t, w / 2 - t, z0, z0 + t, c)
        for j, y0 in enumerate((-w / 2 + 0.06, 0.03)):
            shoe = _DARK if (j + k) % 2 else (0.45, 0.28, 0.18)
            p.add(0.03, d - 0.02, y0, y0 + 0.09, z0 + t, z0 + t + 0.09, shoe)
            p.add(0.03, d - 0.02, y0 + 0.11, y0 + 0.2, z0 + t, z0 + t + 0.09, shoe)
    p.add(0, d, -w / 2, w / 2, h - t, h, c)


def _fridge(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    t = 0.04
    freezer = 0.3 * h
    p.add(0, d - t, -w / 2, w / 2, 0, h, c)
    p.add(d - t, d, -w / 2 + 0.005, w / 2 - 0.005, 0.02, freezer, _tint(c, 0.05))
    p.add(d, d + 0.03, w / 2 - 0.08, w / 2 - 0.05, freezer - 0.25, freezer - 0.05, _METAL)
    if state == "open":
        p.add(d - t, d - t + 0.01, -w / 2 + 0.03, w / 2 - 0.03, freezer + 0.03, h - 0.03, _FRIDGE_LIGHT, True)
        for z in (freezer + 0.35 * (h - freezer), freezer + 0.65 * (h - freezer)):
            p.add(d - t, d - t + 0.015, -w / 2 + 0.03, w / 2 - 0.03, z, z + 0.015, _METAL)
        p.add(d, d + w, -w / 2, -w / 2 + t, freezer + 0.01, h - 0.01, _tint(c, 0.05))
        p.add(d + w - 0.08, d + w - 0.05, -w / 2 + t, -w / 2 + t + 0.03, freezer + 0.1, freezer + 0.5, _METAL)
    else:
        p.add(d - t, d, -w / 2 + 0.005, w / 2 - 0.005, freezer + 0.01, h - 0.01, _tint(c, 0.05))
        p.add(d, d + 0.03, w / 2 - 0.08, w / 2 - 0.05, freezer + 0.1, freezer + 0.5, _METAL)


def _stove(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    on = state == "on"
    p.add(0, d, -w / 2, w / 2, 0, h - 0.03, c)
    p.add(0, d, -w / 2, w / 2, h - 0.03, h, _DARK)
    burner = _BURNER_ON if on else _BURNER_OFF
    size = min(0.18, 0.35 * min(d, w))
    for xc in (0.3 * d, 0.7 * d):
        for yc in (-0.25 * w, 0.25 * w):
            p.add(xc - size / 2, xc + size / 2, yc - size / 2, yc + size / 2, h, h + 0.008, burner, on)
    p.add(d, d + 0.005, -0.35 * w, 0.35 * w, 0.2 * h, 0.6 * h, _OVEN_LIGHT if on else (0.12, 0.12, 0.14), on)
    p.add(d, d + 0.03, -0.4 * w, 0.4 * w, 0.66 * h, 0.69 * h, _METAL)


def _counter_body(p: _Parts, d: float, w: float, h: float, c: RGB) -> None:
    p.add(0.0, d - 0.03, -w / 2, w / 2, 0, h - 0.04, c)
    p.add(0.0, d - 0.05, -w / 2, w / 2, 0, 0.1, _shade(c, 0.5))
    n = max(1, round(w / 0.5))
    span = w / n
    for i in range(n):
        y0 = -w / 2 + i * span
        p.add(d - 0.03, d - 0.01, y0 + 0.005, y0 + span - 0.005, 0.11, h - 0.06, _tint(c, 0.08))
        p.add(d - 0.01, d, y0 + span / 2 - 0.06, y0 + span / 2 + 0.06, h - 0.12, h - 0.1, _METAL)
    p.add(0, d, -w / 2, w / 2, h - 0.04, h, _STONE_DARK if sum(c) > 1.8 else _STONE_LIGHT)


def _counter(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    _counter_body(p, d, w, h, c)


def _sink(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    _counter_body(p, d, w, h, c)
    p.add(0.18 * d, 0.85 * d, -0.34 * w, 0.34 * w, h, h + 0.004, _METAL)
    p.add(0.24 * d, 0.79 * d, -0.28 * w, 0.28 * w, h + 0.004, h + 0.006, (0.40, 0.42, 0.45))
    p.add(0.04, 0.08, -0.02, 0.02, h, h + 0.26, _METAL)
    p.add(0.04, 0.3 * d, -0.015, 0.015, h + 0.22, h + 0.26, _METAL)


def _dishwasher(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d - 0.03, -w / 2, w / 2, 0, h, c)
    p.add(d - 0.03, d, -w / 2, w / 2, h - 0.1, h, _DARK)
    p.add(d - 0.05, d - 0.03, -w / 2, w / 2, 0, 0.1, _shade(c, 0.5))
    if state == "open":
        p.add(d - 0.03, d - 0.025, -w / 2 + 0.03, w / 2 - 0.03, 0.12, h - 0.12, _METAL)
        for z in (0.35 * h, 0.65 * h):
            p.add(d - 0.03, d - 0.015, -w / 2 + 0.04, w / 2 - 0.04, z, z + 0.02, (0.30, 0.30, 0.33))
        p.add(d, d + h - 0.2, -w / 2 + 0.005, w / 2 - 0.005, 0.07, 0.1, _tint(c, 0.05))
    else:
        p.add(d - 0.03, d, -w / 2 + 0.005, w / 2 - 0.005, 0.1, h - 0.1, _tint(c, 0.05))
        p.add(d, d + 0.02, -0.3 * w, 0.3 * w, h - 0.16, h - 0.13, _METAL)


def _toilet(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0.18, d - 0.15, -0.12, 0.12, 0, 0.3, c)
    p.add(0.12, d, -w / 2, w / 2, 0.3, 0.4, c)
    p.add(0, 0.2, -w / 2 - 0.02, w / 2 + 0.02, 0.3, h, c)
    seat = _shade(c, 0.88)
    if state == "up":
        p.add(0.2, 0.24, -w / 2 + 0.01, w / 2 - 0.01, 0.4, 0.4 + (d - 0.2), seat)
    else:
        p.add(0.2, d, -w / 2 + 0.01, w / 2 - 0.01, 0.4, 0.43, seat)
    p.add(0.05, 0.12, w / 2 - 0.1, w / 2 - 0.04, h, h + 0.015, _METAL)


def _bathtub(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    rim = 0.07
    p.add(0, rim, -w / 2, w / 2, 0, h, c)
    p.add(d - rim, d, -w / 2, w / 2, 0, h, c)
    p.add(rim, d - rim, -w / 2, -w / 2 + rim, 0, h, c)
    p.add(rim, d - rim, w / 2 - rim, w / 2, 0, h, c)
    p.add(rim, d - rim, -w / 2 + rim, w / 2 - rim, 0, 0.12, _tint(c, 0.6))
    p.add(0.02, 0.06, -w / 2 + 0.13, -w / 2 + 0.17, h, h + 0.14, _METAL)
    p.add(0.02, 0.16, -w / 2 + 0.13, -w / 2 + 0.17, h + 0.1, h + 0.14, _METAL)


def _shower(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, 0.08, c)
    p.add(d - 0.015, d, 0.0, w / 2, 0.08, h, _GLASS)
    p.add(0, d - 0.015, w / 2 - 0.015, w / 2, 0.08, h, _GLASS)
    p.add(d - 0.03, d, -0.02, 0.0, 0.08, h, _METAL)
    p.add(0.02, 0.05, -0.015, 0.015, 0.08, h - 0.1, _METAL)
    p.add(0.02, 0.26, -0.08, 0.08, h - 0.13, h - 0.1, _METAL)


def _washer_front(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None, glass: RGB, panel: RGB) -> None:
    p.add(0, d - 0.02, -w / 2, w / 2, 0, h, c)
    p.add(d - 0.02, d, -w / 2, w / 2, h - 0.12, h, panel)
    p.add(d, d + 0.004, w / 2 - 0.2, w / 2 - 0.06, h - 0.09, h - 0.04, _DARK)
    s = min(0.45, 0.75 * w)
    zc = 0.42 * h
    if state == "open":
        p.add(d - 0.02, d - 0.015, -0.38 * s, 0.38 * s, zc - 0.38 * s, zc + 0.38 * s, _CAVITY)
        p.add(d, d + s, -s / 2 - 0.04, -s / 2, zc - s / 2, zc + s / 2, _METAL)
        p.add(d + 0.12 * s, d + 0.88 * s, -s / 2, -s / 2 + 0.005, zc - 0.38 * s, zc + 0.38 * s, glass)
    else:
        p.add(d - 0.02, d + 0.03, -s / 2, s / 2, zc - s / 2, zc + s / 2, _METAL)
        p.add(d + 0.03, d + 0.035, -0.38 * s, 0.38 * s, zc - 0.38 * s, zc + 0.38 * s, glass)


def _washer(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    _washer_front(p, d, w, h, c, state, (0.16, 0.24, 0.38), _shade(c, 0.85))


def _dryer(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    _washer_front(p, d, w, h, c, state, (0.34, 0.34, 0.36), (0.25, 0.25, 0.28))


def _microwave(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    door_w = 0.72 * w
    p.add(0, d - 0.02, -w / 2, w / 2, 0, h, c)
    p.add(d - 0.02, d, -w / 2 + door_w, w / 2, 0.01, h - 0.01, (0.20, 0.20, 0.22))
    if state == "open":
        p.add(d - 0.02, d - 0.015, -w / 2 + 0.02, -w / 2 + door_w - 0.02, 0.02, h - 0.02, _OVEN_LIGHT, True)
        p.add(d, d + door_w, -w / 2, -w / 2 + 0.02, 0.01, h - 0.01, _shade(c, 0.9))
    else:
        p.add(d - 0.02, d, -w / 2 + 0.005, -w / 2 + door_w, 0.01, h - 0.01, _shade(c, 0.9))
        p.add(d, d + 0.004, -w / 2 + 0.04, -w / 2 + door_w - 0.06, 0.04, h - 0.04, _DARK)


def _lamp(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    shade_h = min(0.4, 0.3 * h)
    p.add(0.2 * d, 0.8 * d, -0.3 * w, 0.3 * w, 0, 0.04, c)
    p.add(d / 2 - 0.015, d / 2 + 0.015, -0.015, 0.015, 0.04, h - shade_h, _shade(c, 0.6))
    on = state == "on"
    p.add(0, d, -w / 2, w / 2, h - shade_h, h, _tint(c, 0.7) if on else c, on)


def _plant(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0.2 * d, 0.8 * d, -0.3 * w, 0.3 * w, 0, 0.3 * h, c)
    p.add(0.22 * d, 0.78 * d, -0.28 * w, 0.28 * w, 0.3 * h, 0.31 * h, (0.25, 0.17, 0.10))
    p.add(0.45 * d, 0.55 * d, -0.05 * w, 0.05 * w, 0.31 * h, 0.42 * h, (0.30, 0.40, 0.15))
    p.add(0, d, -w / 2, w / 2, 0.42 * h, 0.82 * h, _FOLIAGE)
    p.add(0.2 * d, 0.8 * d, -0.3 * w, 0.3 * w, 0.82 * h, h, _FOLIAGE_LIGHT)


def _screen(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    stand = 0.12 * h
    p.add(0.1 * d, 0.9 * d, -0.2 * w, 0.2 * w, 0, 0.02, _shade(c, 0.8))
    p.add(0.4 * d, 0.6 * d, -0.04, 0.04, 0.02, stand, _shade(c, 0.8))
    p.add(0.35 * d, 0.65 * d, -w / 2, w / 2, stand, h, c)
    on = state == "on"
    p.add(
        0.65 * d,
        0.65 * d + 0.005,
        -w / 2 + 0.02,
        w / 2 - 0.02,
        stand + 0.02,
        h - 0.02,
        _SCREEN_ON if on else _SCREEN_OFF,
        on,
    )


def _laptop(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, h, c)
    if state == "open":
        p.add(0.08 * d, 0.92 * d, -0.45 * w, 0.45 * w, h, h + 0.002, _shade(c, 0.45))
        p.add(0, 0.012, -w / 2, w / 2, h, h + 0.95 * d, c)
        p.add(0.012, 0.016, -w / 2 + 0.015, w / 2 - 0.015, h + 0.02, h + 0.93 * d, _SCREEN_ON, True)
    else:
        p.add(0, d, -w / 2, w / 2, h, h + 0.012, _tint(c, 0.1))


def _picture(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, h, _WOOD)
    p.add(d, d + 0.004, -w / 2 + 0.04, w / 2 - 0.04, 0.04, h - 0.04, c)
    p.add(d + 0.004, d + 0.006, -0.25 * w, 0.1 * w, 0.3 * h, 0.75 * h, _contrast(c))
    p.add(d + 0.004, d + 0.006, 0.15 * w, 0.35 * w, 0.15 * h, 0.4 * h, _tint(c, 0.5))


def _clock(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, h, c)
    m = 0.12 * min(w, h)
    p.add(d, d + 0.003, -w / 2 + m, w / 2 - m, m, h - m, _LINEN)
    p.add(d + 0.003, d + 0.006, -0.01, 0.01, h / 2, h - 1.5 * m, _DARK)
    p.add(d + 0.003, d + 0.006, 0.0, w / 2 - 2 * m, h / 2 - 0.008, h / 2 + 0.008, _DARK)


def _mirror(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, h, c)
    p.add(d, d + 0.004, -w / 2 + 0.03, w / 2 - 0.03, 0.03, h - 0.03, _MIRROR_GLASS)


def _whiteboard(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, h, c)
    p.add(d, d + 0.003, -w / 2 + 0.03, w / 2 - 0.03, 0.03, h - 0.03, _LINEN)
    p.add(d + 0.003, d + 0.005, -0.35 * w, 0.1 * w, 0.7 * h, 0.7 * h + 0.015, (0.10, 0.20, 0.60))
    p.add(d + 0.003, d + 0.005, -0.35 * w, 0.25 * w, 0.55 * h, 0.55 * h + 0.015, (0.10, 0.20, 0.60))
    p.add(d, d + 0.06, -0.4 * w, 0.4 * w, 0.0, 0.02, _METAL)


def _window(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    f = 0.06
    p.add(0, d, -w / 2, -w / 2 + f, 0, h, c)
    p.add(0, d, w / 2 - f, w / 2, 0, h, c)
    p.add(0, d, -w / 2 + f, w / 2 - f, 0, f, c)
    p.add(0, d, -w / 2 + f, w / 2 - f, h - f, h, c)
    p.add(d / 2 - 0.005, d / 2 + 0.005, -w / 2 + f, w / 2 - f, f, h - f, _SKY, True)
    p.add(d / 2 - 0.02, d / 2 + 0.02, -0.02, 0.02, f, h - f, c)
    p.add(d / 2 - 0.02, d / 2 + 0.02, -w / 2 + f, w / 2 - f, 0.55 * h, 0.55 * h + 0.04, c)
    p.add(d, d + 0.08, -w / 2 - 0.03, w / 2 + 0.03, 0, 0.03, c)


def _door(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    if state == "open":
        p.add(d, d + w, -w / 2, -w / 2 + d, 0.01, h, c)
        for y0 in (-w / 2 - 0.02, -w / 2 + d):
            p.add(d + w - 0.1, d + w - 0.06, y0, y0 + 0.02, 0.98, 1.02, _METAL)
    else:
        p.add(0, d, -w / 2, w / 2, 0.01, h, c)
        for x0 in (-0.02, d):
            p.add(x0, x0 + 0.02, w / 2 - 0.1, w / 2 - 0.06, 0.98, 1.02, _METAL)


def _shelf(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, h - 0.03, h, c)
    for y0 in (-0.35 * w, 0.35 * w - 0.02):
        p.add(0, 0.02, y0, y0 + 0.02, 0, h - 0.03, _METAL)
        p.add(0, 0.6 * d, y0, y0 + 0.02, h - 0.05, h - 0.03, _METAL)


def _radiator(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, 0.02, -w / 2, w / 2, 0.05, h - 0.05, _shade(c, 0.85))
    n = max(3, int(w / 0.08))
    pitch = w / n
    for i in range(n):
        y0 = -w / 2 + i * pitch
        p.add(0.02, d, y0 + 0.01, y0 + pitch - 0.01, 0, h, c)


def _towel(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, 0.05, -w / 2, w / 2, h - 0.03, h, _METAL)
    p.add(0.02, d, -0.45 * w, 0.45 * w, 0, h - 0.03, c)
    p.add(d, d + 0.002, -0.45 * w, 0.45 * w, 0.1 * h, 0.14 * h, _tint(c, 0.5))


def _piano(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, 0.55 * d, -w / 2, w / 2, 0, h, c)
    p.add(0.55 * d, d, -w / 2, w / 2, 0.62, 0.72, c)
    p.add(0.6 * d, d, -w / 2 + 0.06, w / 2 - 0.06, 0.72, 0.74, _LINEN)
    p.add(0.6 * d, 0.72 * d, -w / 2 + 0.06, w / 2 - 0.06, 0.74, 0.755, _DARK)
    for y0 in (-w / 2, w / 2 - 0.06):
        p.add(0.55 * d, d, y0, y0 + 0.06, 0, 0.62, c)
    p.add(0.5 * d, 0.56 * d, -0.2 * w, 0.2 * w, 0.85, 1.0, _shade(c, 0.8))


def _car(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2 + 0.02, w / 2 - 0.02, 0.25, 0.78, c)
    p.add(0.25 * d, 0.72 * d, -0.44 * w, 0.44 * w, 0.78, h, c)
    p.add(0.72 * d, 0.72 * d + 0.01, -0.4 * w, 0.4 * w, 0.82, h - 0.06, _DARK)
    p.add(0.25 * d - 0.01, 0.25 * d, -0.4 * w, 0.4 * w, 0.82, h - 0.06, _DARK)
    for y0 in (-0.44 * w - 0.005, 0.44 * w):
        p.add(0.28 * d, 0.69 * d, y0, y0 + 0.005, 0.84, h - 0.06, _DARK)
    for x0 in (0.12 * d, 0.72 * d):
        for y0 in (-w / 2, w / 2 - 0.22):
            p.add(x0, x0 + 0.16 * d, y0, y0 + 0.22, 0, 0.6, _DARK)
    for y0 in (-0.4 * w, 0.3 * w):
        p.add(d, d + 0.01, y0, y0 + 0.1 * w, 0.55, 0.68, _LINEN, True)
        p.add(-0.01, 0.0, y0, y0 + 0.1 * w, 0.55, 0.68, (0.9, 0.1, 0.1))


def _bicycle(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    r = min(0.34, 0.2 * w)
    xc = d / 2
    for yc in (-w / 2 + r, w / 2 - r):
        p.add(xc - 0.015, xc + 0.015, yc - r, yc + r, 0, 2 * r, _DARK)
        p.add(xc - 0.02, xc + 0.02, yc - 0.03, yc + 0.03, r - 0.03, r + 0.03, _METAL)
    p.add(xc - 0.02, xc + 0.02, -w / 2 + r, w / 2 - r, 2 * r - 0.05, 2 * r - 0.01, c)
    p.add(xc - 0.02, xc + 0.02, -0.12, -0.08, r, 2 * r + 0.2, c)
    p.add(xc - 0.06, xc + 0.06, -0.18, -0.02, 2 * r + 0.2, 2 * r + 0.24, _DARK)
    p.add(xc - 0.02, xc + 0.02, w / 2 - r - 0.02, w / 2 - r + 0.02, r, h - 0.04, c)
    p.add(0, d, w / 2 - r - 0.02, w / 2 - r + 0.02, h - 0.04, h, _DARK)


def _coat_rack(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0.1 * d, 0.9 * d, -0.4 * w, 0.4 * w, 0, 0.04, c)
    p.add(d / 2 - 0.025, d / 2 + 0.025, -0.025, 0.025, 0.04, h, c)
    p.add(0, d, -0.015, 0.015, h - 0.15, h - 0.12, c)
    p.add(d / 2 - 0.015, d / 2 + 0.015, -w / 2, w / 2, h - 0.2, h - 0.17, c)
    p.add(d / 2 + 0.03, d / 2 + 0.1, -0.2 * w, 0.2 * w, h - 0.9, h - 0.17, (0.18, 0.22, 0.35))


def _trash_can(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0.05 * d, 0.95 * d, -0.45 * w, 0.45 * w, 0, 0.9 * h, c)
    p.add(0, d, -w / 2, w / 2, 0.9 * h, h, _shade(c, 0.7))
    p.add(0.95 * d, d + 0.03, -0.1 * w, 0.1 * w, 0, 0.03, _DARK)


def _basket(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    t = 0.02
    p.add(0, d, -w / 2, w / 2, 0, 0.02, c)
    p.add(0, t, -w / 2, w / 2, 0, h, c)
    p.add(d - t, d, -w / 2, w / 2, 0, h, c)
    p.add(t, d - t, -w / 2, -w / 2 + t, 0, h, c)
    p.add(t, d - t, w / 2 - t, w / 2, 0, h, c)
    p.add(t, d - t, -w / 2 + t, w / 2 - t, 0.02, 0.75 * h, (0.80, 0.82, 0.90))


def _ironing_board(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, 0.4 * w, h - 0.03, h, c)
    p.add(0.15 * d, 0.85 * d, 0.4 * w, w / 2, h - 0.03, h, c)
    for y0 in (-0.3 * w, 0.25 * w):
        p.add(0.1 * d, 0.9 * d, y0, y0 + 0.03, 0, 0.02, _METAL)
        p.add(0.47 * d, 0.53 * d, y0, y0 + 0.03, 0.02, h - 0.03, _METAL)


def _speaker(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, h, c)
    for zc, r in ((0.3 * h, 0.38 * w), (0.72 * h, 0.22 * w)):
        p.add(d, d + 0.01, -r, r, zc - r, zc + r, _DARK)


def _carton(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, h, c)
    p.add(0, d, -0.03, 0.03, h, h + 0.002, _tint(c, 0.45))
    p.add(d, d + 0.002, -0.2 * w, 0.2 * w, 0.7 * h, 0.85 * h, _LINEN)


def _toolbox(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, 0.75 * h, c)
    p.add(0, d, -w / 2, w / 2, 0.75 * h, 0.85 * h, _shade(c, 0.7))
    p.add(d / 2 - 0.02, d / 2 + 0.02, -0.3 * w, 0.3 * w, 0.85 * h, h, _DARK)
    p.add(d, d + 0.01, -0.05, 0.05, 0.62 * h, 0.78 * h, _METAL)


def _rug(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, h, c)
    p.add(0.12 * d, 0.88 * d, -0.38 * w, 0.38 * w, h, h + 0.002, _tint(c, 0.35))


def _mug(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, 0.72 * d, -w / 2, w / 2, 0, h, c)
    p.add(0.72 * d, d, -0.012, 0.012, 0.25 * h, 0.75 * h, c)
    p.add(0.1 * d, 0.62 * d, -0.35 * w, 0.35 * w, h, h + 0.001, (0.30, 0.18, 0.10))


def _cup(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0.15 * d, 0.85 * d, -0.35 * w, 0.35 * w, 0, 0.4 * h, c)
    p.add(0, d, -w / 2, w / 2, 0.4 * h, h, c)
    p.add(0.15 * d, 0.85 * d, -0.35 * w, 0.35 * w, h, h + 0.001, _tint(c, 0.5))


def _bowl(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0.3 * d, 0.7 * d, -0.2 * w, 0.2 * w, 0, 0.2 * h, c)
    p.add(0, d, -w / 2, w / 2, 0.2 * h, h, c)
    p.add(0.1 * d, 0.9 * d, -0.4 * w, 0.4 * w, h, h + 0.001, _tint(c, 0.35))


def _slab(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, h, c)
    p.add(0.2 * d, 0.8 * d, -0.3 * w, 0.3 * w, h, h + 0.001, _tint(c, 0.3))


def _vase(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, 0.65 * h, c)
    p.add(0.3 * d, 0.7 * d, -0.2 * w, 0.2 * w, 0.65 * h, 0.9 * h, c)
    p.add(0.2 * d, 0.8 * d, -0.3 * w, 0.3 * w, 0.9 * h, h, c)


def _bottle(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, 0.6 * h, c)
    p.add(0.2 * d, 0.8 * d, -0.3 * w, 0.3 * w, 0.6 * h, 0.7 * h, c)
    p.add(0.35 * d, 0.65 * d, -0.15 * w, 0.15 * w, 0.7 * h, 0.93 * h, c)
    p.add(0.34 * d, 0.66 * d, -0.16 * w, 0.16 * w, 0.93 * h, h, _contrast(c))


def _dispenser(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, 0.75 * h, c)
    p.add(0.4 * d, 0.6 * d, -0.1 * w, 0.1 * w, 0.75 * h, 0.92 * h, _LINEN)
    p.add(0.4 * d, d + 0.02, -0.1 * w, 0.1 * w, 0.92 * h, h, _LINEN)


def _jug(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, 0.85 * h, c)
    p.add(0.55 * d, 0.85 * d, 0.1 * w, 0.4 * w, 0.85 * h, h, _contrast(c))
    p.add(0.1 * d, 0.4 * d, -0.4 * w, 0.1 * w, 0.85 * h, 0.95 * h, c)


def _book(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    cover = min(0.004, 0.15 * h)
    p.add(0, d, -w / 2, w / 2, 0, cover, c)
    p.add(0, 0.012, -w / 2, w / 2, cover, h - cover, c)
    p.add(0.012, d - 0.004, -w / 2 + 0.004, w / 2 - 0.004, cover, h - cover, _LINEN)
    p.add(0, d, -w / 2, w / 2, h - cover, h, c)


def _remote(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, h, c)
    p.add(0.5 * d, 0.9 * d, -0.3 * w, 0.3 * w, h, h + 0.002, _contrast(c))
    p.add(0.8 * d, 0.88 * d, -0.15 * w, 0.15 * w, h + 0.002, h + 0.003, (0.85, 0.10, 0.10))


def _keyboard(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, h, c)
    p.add(0.12 * d, 0.88 * d, -0.46 * w, 0.46 * w, h, h + 0.006, _contrast(c))


def _tower(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, h, c)
    p.add(d, d + 0.004, -0.4 * w, 0.4 * w, 0.05 * h, 0.95 * h, _shade(c, 0.6))
    p.add(d + 0.004, d + 0.006, -0.05 * w, 0.05 * w, 0.85 * h, 0.88 * h, (0.2, 0.5, 1.0), True)


def _printer(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, h, c)
    p.add(0, 0.2 * d, -0.35 * w, 0.35 * w, h, h + 0.12, _LINEN)
    p.add(d, d + 0.004, -0.35 * w, 0.35 * w, 0.35 * h, 0.5 * h, _DARK)
    p.add(0.5 * d, 0.9 * d, 0.3 * w, 0.45 * w, h, h + 0.004, _shade(c, 0.5))


def _kettle(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, 0.06 * h, _DARK)
    p.add(0.18 * d, 0.82 * d, -0.45 * w, 0.45 * w, 0.06 * h, 0.8 * h, c)
    p.add(0.3 * d, 0.7 * d, -0.3 * w, 0.3 * w, 0.8 * h, 0.86 * h, _shade(c, 0.8))
    p.add(0.82 * d, d, -0.06 * w, 0.06 * w, 0.45 * h, 0.6 * h, c)
    p.add(0.02 * d, 0.18 * d, -0.06 * w, 0.06 * w, 0.25 * h, h, c)


def _toaster(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, h, c)
    for y0 in (-0.3 * w, 0.08 * w):
        p.add(0.2 * d, 0.8 * d, y0, y0 + 0.22 * w, h, h + 0.002, _DARK)
    p.add(d, d + 0.02, 0.3 * w, 0.4 * w, 0.5 * h, 0.6 * h, _DARK)


def _pot(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    body_w = 0.75 * w
    p.add(0, d, -body_w / 2, body_w / 2, 0, 0.85 * h, c)
    p.add(0.02 * d, 0.98 * d, -body_w / 2 + 0.01, body_w / 2 - 0.01, 0.85 * h, 0.9 * h, _METAL)
    p.add(0.42 * d, 0.58 * d, -0.08 * w, 0.08 * w, 0.9 * h, h, _DARK)
    for y0 in (-w / 2, body_w / 2):
        p.add(0.4 * d, 0.6 * d, y0, y0 + (w - body_w) / 2, 0.65 * h, 0.75 * h, _DARK)


def _candle(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    body_h = 0.8 * h
    p.add(0, d, -w / 2, w / 2, 0, body_h, c)
    if state == "on":
        p.add(0.3 * d, 0.7 * d, -0.2 * w, 0.2 * w, body_h, h, _FLAME, True)
    else:
        p.add(0.45 * d, 0.55 * d, -0.05 * w, 0.05 * w, body_h, body_h + 0.25 * (h - body_h), _DARK)


# Builders of the dense houses' shapes (HouseConfig.long_tail).

#: Board thickness of open shelving.
_SHELF_BOARD_M = 0.02
#: Height of the plinth (bottom board) of shelving.
_SHELF_PLINTH_M = 0.05
_PHOTO: RGB = (0.78, 0.70, 0.58)
_BULB_ON: RGB = (1.00, 0.93, 0.70)
_BULB_OFF: RGB = (0.85, 0.85, 0.82)
_LED_RED: RGB = (1.00, 0.20, 0.10)
_LED_GREEN: RGB = (0.20, 1.00, 0.30)
_LED_OFF: RGB = (0.14, 0.15, 0.14)
_HOLDER: RGB = (0.93, 0.93, 0.92)


def open_shelf_levels(height_m: float) -> tuple[int, float]:
    """``(levels, pitch)`` of an open shelving unit ``height_m`` tall (:class:`Shape` ``OPEN_SHELVES``).

    Level ``k`` (0 at the bottom) is the top of a board at ``0.05 + k * pitch`` metres; the free
    height above a level is ``pitch - 0.02`` (the board above).
    """
    n = max(3, int((height_m - 0.07) / 0.34))
    return n, (height_m - _SHELF_PLINTH_M - _SHELF_BOARD_M) / n


def _open_shelves(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    t = _SHELF_BOARD_M
    p.add(0, 0.01, -w / 2 + t, w / 2 - t, _SHELF_PLINTH_M, h - t, _shade(c, 0.8))
    p.add(0, d, -w / 2, -w / 2 + t, 0, h, c)
    p.add(0, d, w / 2 - t, w / 2, 0, h, c)
    p.add(0, d, -w / 2 + t, w / 2 - t, h - t, h, c)
    p.add(0, d, -w / 2 + t, w / 2 - t, 0, _SHELF_PLINTH_M, c)
    n, pitch = open_shelf_levels(h)
    for k in range(1, n):
        z0 = _SHELF_PLINTH_M + k * pitch
        p.add(0.01, d, -w / 2 + t, w / 2 - t, z0 - t, z0, c)


def _island(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    overhang = min(0.3, 0.3 * d)
    p.add(0.02, d - overhang, -w / 2 + 0.02, w / 2 - 0.02, 0, h - 0.04, c)
    p.add(0.04, d - overhang, -w / 2 + 0.04, w / 2 - 0.04, 0, 0.1, _shade(c, 0.5))
    n = max(1, round(w / 0.5))
    span = (w - 0.04) / n
    for i in range(n):
        y0 = -w / 2 + 0.02 + i * span
        p.add(0.0, 0.02, y0 + 0.005, y0 + span - 0.005, 0.11, h - 0.06, _tint(c, 0.08))
    p.add(0, d, -w / 2, w / 2, h - 0.04, h, _STONE_DARK if sum(c) > 1.8 else _STONE_LIGHT)


def _ottoman(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0.05, h - 0.05, c)
    p.add(0.02, d - 0.02, -w / 2 + 0.02, w / 2 - 0.02, h - 0.05, h, _tint(c, 0.15))
    _legs(p, d, w, 0.05, _DARK, 0.04, 0.03)


def _frame(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    plate = min(0.02, 0.4 * d)
    p.add(d - plate, d, -w / 2, w / 2, 0, h, c)
    p.add(d, d + 0.003, -w / 2 + 0.015, w / 2 - 0.015, 0.015, h - 0.015, _PHOTO)
    p.add(d + 0.003, d + 0.005, -0.2 * w, 0.15 * w, 0.2 * h, 0.7 * h, _shade(_PHOTO, 0.55))
    p.add(0, d - plate, -0.02, 0.02, 0, 0.3 * h, _shade(c, 0.8))


def _tissue_box(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, h, c)
    p.add(0.35 * d, 0.65 * d, -0.2 * w, 0.2 * w, h, h + 0.03, _LINEN)


def _phone(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    on = state == "on"
    p.add(0, d, -w / 2, w / 2, 0, h, c)
    p.add(0.06 * d, 0.94 * d, -0.45 * w, 0.45 * w, h, h + 0.001, _SCREEN_ON if on else _SCREEN_OFF, on)


def _desk_lamp(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    on = state == "on"
    p.add(0, 0.55 * d, -w / 2, w / 2, 0, 0.03, c)
    p.add(0.2 * d, 0.2 * d + 0.02, -0.01, 0.01, 0.03, h - 0.05, _METAL)
    p.add(0.2 * d, d, -0.35 * w, 0.35 * w, h - 0.05, h, c)
    p.add(0.55 * d, 0.9 * d, -0.25 * w, 0.25 * w, h - 0.075, h - 0.05, _BULB_ON if on else _BULB_OFF, on)


def _coffee_maker(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    on = state == "on"
    p.add(0, 0.45 * d, -w / 2, w / 2, 0, h, c)
    p.add(0.45 * d, d, -w / 2, w / 2, 0, 0.04, c)
    p.add(0.45 * d, d, -w / 2, w / 2, 0.78 * h, h, c)
    p.add(0.5 * d, 0.92 * d, -0.32 * w, 0.32 * w, 0.04, 0.5 * h, _GLASS)
    p.add(d, d + 0.003, 0.2 * w, 0.32 * w, 0.84 * h, 0.9 * h, _LED_RED if on else _LED_OFF, on)


def _router(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    on = state == "on"
    p.add(0, d, -w / 2, w / 2, 0, h, c)
    for y0 in (-0.42 * w, 0.36 * w):
        p.add(0, 0.015, y0, y0 + 0.015, h, h + 0.1, _shade(c, 0.8))
    for i in range(4):
        y0 = -0.3 * w + i * 0.16 * w
        p.add(d, d + 0.002, y0, y0 + 0.05 * w, 0.35 * h, 0.65 * h, _LED_GREEN if on else _LED_OFF, on)


def _toothbrush(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, 0.55 * h, _HOLDER)
    p.add(0.4 * d, 0.55 * d, -0.08 * w, 0.08 * w, 0.55 * h, h, c)
    p.add(0.55 * d, 0.7 * d, -0.08 * w, 0.08 * w, 0.82 * h, 0.97 * h, _LINEN)


def _jar(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0.05 * d, 0.95 * d, -0.45 * w, 0.45 * w, 0, 0.82 * h, _GLASS)
    p.add(0, d, -w / 2, w / 2, 0.82 * h, h, c)


def _roll(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, h, c)
    p.add(0.35 * d, 0.65 * d, -0.15 * w, 0.15 * w, h, h + 0.002, _CAVITY)


def _headphones(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    cup = min(0.045, 0.3 * w)
    for y0 in (-w / 2, w / 2 - cup):
        p.add(0.1 * d, 0.9 * d, y0, y0 + cup, 0, 0.45 * h, c)
    band = _shade(c, 0.6)
    for y0 in (-w / 2 + 0.01, w / 2 - 0.03):
        p.add(0.4 * d, 0.6 * d, y0, y0 + 0.02, 0.45 * h, h - 0.02, band)
    p.add(0.4 * d, 0.6 * d, -w / 2 + 0.01, w / 2 - 0.01, h - 0.02, h, band)


def _pen_holder(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, 0.7 * h, _DARK)
    for i, (x, y) in enumerate(((0.25, -0.2), (0.55, 0.05), (0.35, 0.22))):
        p.add(x * d, x * d + 0.01, y * w, y * w + 0.01, 0.7 * h, h - 0.01 * i, c if i != 1 else _METAL)


def _clothes(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    n = max(2, int(h / 0.03))
    layer = h / n
    for i in range(n):
        inset = 0.01 * (i % 2)
        p.add(
            inset,
            d - inset,
            -w / 2 + inset,
            w / 2 - inset,
            i * layer,
            (i + 1) * layer,
            c if i % 2 == 0 else _tint(c, 0.25),
        )


def _toy(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0.15 * d, 0.85 * d, -0.35 * w, 0.35 * w, 0, 0.55 * h, c)
    p.add(0.3 * d, 0.7 * d, -w / 2, -0.35 * w, 0.25 * h, 0.5 * h, c)
    p.add(0.3 * d, 0.7 * d, 0.35 * w, w / 2, 0.25 * h, 0.5 * h, c)
    p.add(0.2 * d, 0.8 * d, -0.28 * w, 0.28 * w, 0.55 * h, 0.92 * h, c)
    p.add(0.8 * d, d, -0.1 * w, 0.1 * w, 0.62 * h, 0.76 * h, _tint(c, 0.45))
    for y0 in (-0.3 * w, 0.15 * w):
        p.add(0.4 * d, 0.6 * d, y0, y0 + 0.15 * w, 0.92 * h, h, c)


def _figurine(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, 0.12 * h, _shade(c, 0.7))
    p.add(0.25 * d, 0.75 * d, -0.25 * w, 0.25 * w, 0.12 * h, 0.75 * h, c)
    p.add(0.3 * d, 0.7 * d, -0.2 * w, 0.2 * w, 0.75 * h, h, c)


def _knife_block(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, 0.75 * h, c)
    for i in range(3):
        y0 = -0.3 * w + 0.25 * w * i
        p.add(0.15 * d, 0.5 * d, y0, y0 + 0.1 * w, 0.75 * h, h, _DARK)


def _dish_rack(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, 0.02, c)
    for x0 in (0.0, d - 0.01):
        p.add(x0, x0 + 0.01, -w / 2, w / 2, 0.02, h, c)
    for i in range(3):
        y0 = -0.3 * w + 0.2 * w * i
        p.add(0.1 * d, 0.9 * d, y0, y0 + 0.01, 0.02, 0.9 * h, _PORCELAIN)


def _blender(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, 0.3 * h, c)
    p.add(0.15 * d, 0.85 * d, -0.35 * w, 0.35 * w, 0.3 * h, 0.92 * h, _GLASS)
    p.add(0.12 * d, 0.88 * d, -0.38 * w, 0.38 * w, 0.92 * h, h, _DARK)
    p.add(d, d + 0.004, -0.1 * w, 0.1 * w, 0.12 * h, 0.2 * h, _METAL)


def _can(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, d, -w / 2, w / 2, 0, h, _METAL)
    p.add(d, d + 0.002, -0.4 * w, 0.4 * w, 0.2 * h, 0.8 * h, c)
    p.add(0.3 * d, 0.6 * d, -0.2 * w, 0.1 * w, h, h + 0.002, c)


def _hairbrush(p: _Parts, d: float, w: float, h: float, c: RGB, state: str | None) -> None:
    p.add(0, 0.55 * d, -0.25 * w, 0.25 * w, 0, 0.7 * h, c)
    p.add(0.55 * d, d, -w / 2, w / 2, 0, h, c)
    p.add(0.6 * d, 0.95 * d, -0.4 * w, 0.4 * w, h, h + 0.01, _DARK)


_BUILDERS: Mapping[Shape, _Builder] = MappingProxyType(
    {
        Shape.TABLE: _table,
        Shape.DESK: _desk,
        Shape.WORKBENCH: _workbench,
        Shape.BENCH: _bench,
        Shape.CHAIR: _chair,
        Shape.STOOL: _stool,
        Shape.OFFICE_CHAIR: _office_chair,
        Shape.BED: _bed,
        Shape.SOFA: _sofa,
        Shape.CABINET: _cabinet,
        Shape.CONSOLE: _console,
        Shape.DRAWERS: _drawers,
        Shape.BOOKSHELF: _bookshelf,
        Shape.SHOE_RACK: _shoe_rack,
        Shape.FRIDGE: _fridge,
        Shape.STOVE: _stove,
        Shape.COUNTER: _counter,
        Shape.SINK: _sink,
        Shape.DISHWASHER: _dishwasher,
        Shape.TOILET: _toilet,
        Shape.BATHTUB: _bathtub,
        Shape.SHOWER: _shower,
        Shape.WASHER: _washer,
        Shape.DRYER: _dryer,
        Shape.MICROWAVE: _microwave,
        Shape.LAMP: _lamp,
        Shape.PLANT: _plant,
        Shape.SCREEN: _screen,
        Shape.LAPTOP: _laptop,
        Shape.PICTURE: _picture,
        Shape.CLOCK: _clock,
        Shape.MIRROR: _mirror,
        Shape.WHITEBOARD: _whiteboard,
        Shape.WINDOW: _window,
        Shape.DOOR: _door,
        Shape.SHELF: _shelf,
        Shape.RADIATOR: _radiator,
        Shape.TOWEL: _towel,
        Shape.PIANO: _piano,
        Shape.CAR: _car,
        Shape.BICYCLE: _bicycle,
        Shape.COAT_RACK: _coat_rack,
        Shape.TRASH_CAN: _trash_can,
        Shape.BASKET: _basket,
        Shape.IRONING_BOARD: _ironing_board,
        Shape.SPEAKER: _speaker,
        Shape.CARTON: _carton,
        Shape.TOOLBOX: _toolbox,
        Shape.RUG: _rug,
        Shape.MUG: _mug,
        Shape.CUP: _cup,
        Shape.BOWL: _bowl,
        Shape.SLAB: _slab,
        Shape.VASE: _vase,
        Shape.BOTTLE: _bottle,
        Shape.DISPENSER: _dispenser,
        Shape.JUG: _jug,
        Shape.BOOK: _book,
        Shape.REMOTE: _remote,
        Shape.KEYBOARD: _keyboard,
        Shape.TOWER: _tower,
        Shape.PRINTER: _printer,
        Shape.KETTLE: _kettle,
        Shape.TOASTER: _toaster,
        Shape.POT: _pot,
        Shape.CANDLE: _candle,
        Shape.OPEN_SHELVES: _open_shelves,
        Shape.ISLAND: _island,
        Shape.OTTOMAN: _ottoman,
        Shape.FRAME: _frame,
        Shape.TISSUE_BOX: _tissue_box,
        Shape.PHONE: _phone,
        Shape.DESK_LAMP: _desk_lamp,
        Shape.COFFEE_MAKER: _coffee_maker,
        Shape.ROUTER: _router,
        Shape.TOOTHBRUSH: _toothbrush,
        Shape.JAR: _jar,
        Shape.ROLL: _roll,
        Shape.HEADPHONES: _headphones,
        Shape.PEN_HOLDER: _pen_holder,
        Shape.CLOTHES: _clothes,
        Shape.TOY: _toy,
        Shape.FIGURINE: _figurine,
        Shape.KNIFE_BLOCK: _knife_block,
        Shape.DISH_RACK: _dish_rack,
        Shape.BLENDER: _blender,
        Shape.CAN: _can,
        Shape.HAIRBRUSH: _hairbrush,
    }
)


def build_parts(
    category: CategorySpec, size_m: tuple[float, float, float], colour: str, state: str | None
) -> tuple[PartBox, ...]:
    """The boxes of one instance in its local frame (module doc).

    Args:
        category: what to build.
        size_m: nominal body ``(depth, width, height)`` in metres.
        colour: a name from the category's palette (any key of :data:`COLOURS` is accepted).
        state: one of ``category.state.values``, or None for a category without states.

    Raises:
        ConfigError: unknown colour, a state the category does not have, or a missing state.
    """
    if category.state is None:
        if state is not None:
            raise ConfigError(f"{category.name} has no states, got {state!r}")
    elif state not in category.state.values:
        raise ConfigError(f"{category.name} state must be one of {category.state.values}, got {state!r}")
    depth, width, height = size_m
    if min(size_m) <= 0:
        raise ConfigError(f"{category.name}: sizes must be positive, got {size_m}")
    parts = _Parts(depth)
    _BUILDERS[category.shape](parts, depth, width, height, get_colour_rgb(colour), state)
    return tuple(parts.boxes)


@dataclass(frozen=True, slots=True)
class SupportSurface:
    """A horizontal surface of an object that small things stand on, in its local frame (module doc).

    Attributes:
        min_xy: smallest corner ``(x, y)`` of the surface (metres, local frame).
        max_xy: largest corner ``(x, y)``.
        z: height of the surface above the object's bottom (metres).
        clear_m: free height above it (to the board of the next shelf level), or None when it is
            open above (a top: the ceiling bounds it).
        is_level: True for a shelf level inside the object (things stand *in* it), False for a
            top, a seat or a counter strip (things stand *on* it).
    """

    min_xy: tuple[float, float]
    max_xy: tuple[float, float]
    z: float
    clear_m: float | None = None
    is_level: bool = False

    @property
    def area_m2(self) -> float:
        """Area of the surface (metres²)."""
        return (self.max_xy[0] - self.min_xy[0]) * (self.max_xy[1] - self.min_xy[1])


#: Tops higher than this (metres) hold nothing (the top of a wardrobe).
MAX_SURFACE_Z_M = 1.6


def _bookshelf_free_spans(d: float, w: float, h: float) -> list[tuple[float, float, float, float]]:
    """``(z, y_lo, y_hi, clear)`` of the free end of each bookshelf level, as :func:`_bookshelf` fills it."""
    t = 0.02
    n = max(2, int(h / 0.38))
    pitch = (h - 0.05 - t) / n
    inner = w - 2 * t
    out = []
    for k in range(n):
        z0 = 0.05 + k * pitch
        y = -w / 2 + t + 0.02 * (k % 2)
        for j in range(3):
            block = inner * (0.18 + 0.06 * ((j + k) % 3))
            if y + block > w / 2 - t - 0.01:
                break
            y += block + 0.01
        out.append((z0, y, w / 2 - t, pitch - t))
    return out


def support_surfaces(category: CategorySpec, size_m: tuple[float, float, float]) -> tuple[SupportSurface, ...]:
    """The surfaces an instance of ``category`` of nominal size ``size_m`` offers to small things.

    Tops (tables, counters, cabinets up to :data:`MAX_SURFACE_Z_M`), the free strips beside a
    sink's basin, a bed's blanket, a sofa's seat, the levels of open shelving and the free end of
    each bookshelf level (:func:`build_parts` fills the rest with books). Every surface is the top
    face of one of the instance's parts, inside that part's footprint. Empty for categories that
    hold nothing.

    Args:
        category: the support's category.
        size_m: its nominal ``(depth, width, height)`` in metres.

    Returns:
        Surfaces in the local frame (x from ``-depth/2`` at the back to ``depth/2`` at the front),
        tops first, then shelf levels from the bottom.
    """
    d, w, h = size_m
    shift = d / 2.0
    shape = category.shape

    def surface(
        x0: float, x1: float, y0: float, y1: float, z: float, clear: float | None = None, level: bool = False
    ) -> SupportSurface:
        return SupportSurface((x0 - shift, y0), (x1 - shift, y1), z, clear, level)

    out: list[SupportSurface] = []
    top_ok = h <= MAX_SURFACE_Z_M
    if shape in (
        Shape.TABLE,
        Shape.DESK,
        Shape.WORKBENCH,
        Shape.COUNTER,
        Shape.ISLAND,
        Shape.CONSOLE,
        Shape.SHELF,
        Shape.SHOE_RACK,
        Shape.WASHER,
        Shape.DRYER,
    ):
        if top_ok:
            out.append(surface(0.0, d, -w / 2, w / 2, h))
    elif shape in (Shape.DRAWERS, Shape.CABINET):
        if top_ok:
            out.append(surface(0.0, d - 0.02, -w / 2, w / 2, h))
    elif shape is Shape.OTTOMAN:
        out.append(surface(0.02, d - 0.02, -w / 2 + 0.02, w / 2 - 0.02, h))
    elif shape is Shape.STOVE:
        out.append(surface(0.0, d, -w / 2, w / 2, h + 0.008))
    elif shape is Shape.SINK:
        edge = 0.34 * w + 0.01
        if w / 2 - edge >= 0.06:
            out.append(surface(0.0, d, edge, w / 2, h))
            out.append(surface(0.0, d, -w / 2, -edge, h))
    elif shape is Shape.BED:
        out.append(surface(0.42 * d, d - 0.01, -w / 2 + 0.01, w / 2 - 0.01, 0.53))
    elif shape is Shape.SOFA:
        arm = min(0.18, 0.15 * w)
        out.append(surface(0.22, d - 0.02, -w / 2 + arm, w / 2 - arm, 0.47))
    elif shape is Shape.BOOKSHELF:
        if top_ok:
            out.append(surface(0.0, d, -w / 2, w / 2, h))
        for z0, y_lo, y_hi, clear in _bookshelf_free_spans(d, w, h):
            if y_hi - y_lo >= 0.06:
                out.append(surface(0.01, d, y_lo, y_hi, z0, clear, True))  # in front of the back panel
    elif shape is Shape.OPEN_SHELVES:
        if top_ok:
            out.append(surface(0.0, d, -w / 2, w / 2, h))
        n, pitch = open_shelf_levels(h)
        t = _SHELF_BOARD_M
        for k in range(n):
            out.append(surface(0.01, d, -w / 2 + t, w / 2 - t, _SHELF_PLINTH_M + k * pitch, pitch - t, True))
    return tuple(out)


def build_ajar_door(
    size_m: tuple[float, float, float], colour: str, opening_deg: float = 45.0, steps: int = 8
) -> tuple[PartBox, ...]:
    """The boxes of a door standing ajar: its panel turned ``opening_deg`` out of the wall plane.

    A panel at an angle is not an axis-aligned box, so it is a staircase of ``steps`` boxes along
    the diagonal, from the hinge (local ``y = -width/2`` at the front face, as for ``"open"``)
    towards the room (+x); 90° would be the fully open door of :func:`build_parts`.

    Args:
        size_m: the door's nominal ``(depth, width, height)`` (metres).
        colour: a key of :data:`COLOURS`.
        opening_deg: angle between the panel and the closed position, in ``(0, 90)``.
        steps: boxes of the staircase.

    Raises:
        ConfigError: an unknown colour, an angle outside ``(0, 90)`` or fewer than 2 steps.
    """
    if not 0.0 < opening_deg < 90.0 or steps < 2:
        raise ConfigError(f"an ajar door needs 0 < opening_deg < 90 and steps >= 2, got {opening_deg}, {steps}")
    d, w, h = size_m
    c = get_colour_rgb(colour)
    p = _Parts(d)
    sx, sy = math.sin(math.radians(opening_deg)) * w / steps, math.cos(math.radians(opening_deg)) * w / steps
    for i in range(steps):
        x0, y0 = d + i * sx, -w / 2 + i * sy
        p.add(x0, x0 + sx, y0, y0 + sy + d, 0.01, h, c)
    x_end, y_end = d + (steps - 1) * sx, -w / 2 + (steps - 1) * sy
    p.add(x_end, x_end + sx, y_end + sy + d, y_end + sy + d + 0.02, 0.98, 1.02, _METAL)
    return tuple(p.boxes)


# --------------------------------------------------------------------------------------------
# The categories.

_OPEN_CLOSED_SWING = StateSpec(("closed", "open"), (0.65, 0.35), StateEffect.SWING)
_OPEN_CLOSED_SLIDE = StateSpec(("closed", "open"), (0.7, 0.3), StateEffect.SLIDE)
_OPEN_CLOSED_FOLD = StateSpec(("closed", "open"), (0.7, 0.3), StateEffect.FOLD_DOWN)
_ON_OFF = StateSpec(("off", "on"), (0.5, 0.5), StateEffect.GLOW)
_SEAT = StateSpec(("down", "up"), (0.6, 0.4), StateEffect.FLIP)
_LID = StateSpec(("closed", "open"), (0.4, 0.6), StateEffect.FLIP)

_ALL_ROOMS = (
    "kitchen",
    "living room",
    "bedroom",
    "bathroom",
    "dining room",
    "office",
    "hallway",
    "laundry room",
    "garage",
    "closet",
)
_WOODS = ("brown", "beige", "white", "black", "grey")
_FABRICS = ("red", "blue", "green", "grey", "beige", "brown", "yellow", "purple", "pink", "orange", "black", "white")
_APPLIANCES = ("white", "grey", "black")
_BRIGHT = ("red", "orange", "yellow", "green", "blue", "purple", "pink", "white", "black", "grey")

#: Categories a detector may confuse with each other (label noise); each category's
#: :attr:`CategorySpec.similar` is the union of the other members of its groups.
CONFUSION_GROUPS: tuple[tuple[str, ...], ...] = (
    ("cabinet", "nightstand", "dresser", "filing cabinet"),
    ("cabinet", "wardrobe", "counter", "tv stand"),
    ("sofa", "armchair", "bench"),
    ("chair", "office chair", "stool"),
    ("cup", "mug", "bowl"),
    ("lamp", "table lamp"),
    ("tv", "monitor"),
    ("dining table", "coffee table", "desk", "side table", "workbench"),
    ("washing machine", "dryer", "dishwasher"),
    ("picture", "mirror", "whiteboard", "window"),
    ("clock", "alarm clock"),
    ("shelf", "bookshelf", "shoe rack"),
    ("plate", "cutting board"),
    ("bottle", "vase", "soap dispenser", "detergent"),
    ("bathtub", "shower"),
    ("laptop", "keyboard", "book"),
    ("computer", "printer", "speaker"),
    ("kettle", "cooking pot", "toaster"),
    ("laundry basket", "trash can", "storage box"),
    ("remote", "book"),
    ("microwave", "toaster"),
    ("stove", "counter", "dishwasher"),
    ("sink", "counter"),
    ("candle", "bottle"),
    ("toolbox", "storage box"),
    ("coat rack", "lamp"),
    ("door", "wardrobe"),
    ("plant", "vase"),
    # Among the long tail only, so that no default category's ``similar`` changes.
    ("toilet paper", "paper towel"),
    ("shampoo", "spray bottle"),
    ("shoe box", "storage basket", "tissue box"),
    ("notebook", "magazine"),
    ("coffee maker", "blender"),
    ("pen holder", "toothbrush"),
    ("stuffed toy", "figurine"),
    ("jar", "salt shaker"),
)


def _c(
    name: str,
    shape: Shape,
    placement: Placement,
    size: tuple[tuple[float, float], ...],
    palette: tuple[str, ...],
    rooms: tuple[tuple[str, float], ...],
    **kwargs: object,
) -> CategorySpec:
    return CategorySpec(name, shape, placement, SizeRange(*size), palette, rooms, **kwargs)  # type: ignore[arg-type]  # keyword fields of CategorySpec, checked by its __post_init__


_FW, _FF, _SU, _WA = Placement.FLOOR_WALL, Placement.FLOOR_FREE, Placement.SUPPORT, Placement.WALL

_TABLE_TOPS = ("dining table", "coffee table", "side table", "desk")
_SMALL_SUPPORTS = _TABLE_TOPS + ("counter", "shelf", "nightstand")

_RAW_CATEGORIES: tuple[CategorySpec, ...] = (
    # Bedroom.
    _c("bed", Shape.BED, _FW, ((1.95, 2.15), (0.9, 1.8), (0.85, 1.15)), _FABRICS, (("bedroom", 0.05),), max_per_room=2),
    _c(
        "nightstand",
        Shape.DRAWERS,
        _FW,
        ((0.35, 0.45), (0.4, 0.55), (0.5, 0.65)),
        _WOODS,
        (("bedroom", 0.3),),
        max_per_room=2,
    ),
    _c(
        "dresser",
        Shape.DRAWERS,
        _FW,
        ((0.45, 0.55), (0.9, 1.4), (0.75, 1.05)),
        _WOODS,
        (("bedroom", 0.5), ("hallway", 0.2)),
        max_per_room=1,
    ),
    _c(
        "wardrobe",
        Shape.CABINET,
        _FW,
        ((0.55, 0.65), (0.9, 1.6), (1.9, 2.2)),
        _WOODS,
        (("bedroom", 0.5), ("hallway", 0.2), ("closet", 0.6)),
        state=_OPEN_CLOSED_SWING,
        max_per_room=2,
    ),
    # Living room.
    _c(
        "sofa",
        Shape.SOFA,
        _FW,
        ((0.85, 1.0), (1.7, 2.4), (0.8, 0.95)),
        _FABRICS,
        (("living room", 0.1),),
        max_per_room=2,
    ),
    _c(
        "armchair",
        Shape.SOFA,
        _FW,
        ((0.8, 0.95), (0.8, 0.95), (0.8, 0.95)),
        _FABRICS,
        (("living room", 1.0), ("bedroom", 0.3), ("office", 0.3)),
        max_per_room=2,
    ),
    _c(
        "coffee table",
        Shape.TABLE,
        _FF,
        ((0.5, 0.7), (0.9, 1.3), (0.38, 0.48)),
        _WOODS,
        (("living room", 0.1),),
        max_per_room=1,
    ),
    _c(
        "side table",
        Shape.TABLE,
        _FW,
        ((0.4, 0.55), (0.4, 0.55), (0.5, 0.65)),
        _WOODS,
        (("living room", 0.8), ("bedroom", 0.3), ("hallway", 0.3)),
    ),
    _c(
        "tv stand",
        Shape.CONSOLE,
        _FW,
        ((0.4, 0.5), (1.3, 1.8), (0.45, 0.6)),
        _WOODS,
        (("living room", 0.05), ("bedroom", 0.2)),
        max_per_room=1,
    ),
    _c(
        "tv",
        Shape.SCREEN,
        _SU,
        ((0.2, 0.25), (0.8, 1.2), (0.5, 0.75)),
        ("black", "grey", "white"),
        (("living room", 0.2), ("bedroom", 0.4)),
        supports=("tv stand", "dresser"),
        state=_ON_OFF,
        max_per_room=1,
    ),
    _c(
        "bookshelf",
        Shape.BOOKSHELF,
        _FW,
        ((0.3, 0.4), (0.7, 1.2), (1.5, 2.0)),
        _WOODS,
        (("living room", 0.6), ("office", 1.0), ("bedroom", 0.3)),
    ),
    _c(
        "piano",
        Shape.PIANO,
        _FW,
        ((0.55, 0.65), (1.4, 1.55), (1.1, 1.3)),
        ("black", "brown", "white"),
        (("living room", 0.25),),
        max_per_room=1,
    ),
    _c(
        "speaker",
        Shape.SPEAKER,
        _FW,
        ((0.25, 0.35), (0.2, 0.3), (0.6, 1.0)),
        ("black", "brown", "white", "grey"),
        (("living room", 0.5), ("office", 0.2)),
        max_per_room=2,
    ),
    _c(
        "lamp",
        Shape.LAMP,
        _FW,
        ((0.3, 0.45), (0.3, 0.45), (1.4, 1.8)),
        _BRIGHT,
        (("living room", 0.8), ("bedroom", 0.4), ("office", 0.5)),
        state=_ON_OFF,
        max_per_room=2,
    ),
    _c(
        "plant",
        Shape.PLANT,
        _FW,
        ((0.35, 0.6), (0.35, 0.6), (0.6, 1.5)),
        ("white", "grey", "brown", "orange", "black", "blue", "red"),
        (
            ("living room", 1.0),
            ("office", 0.6),
            ("hallway", 0.5),
            ("bedroom", 0.4),
            ("dining room", 0.5),
            ("kitchen", 0.3),
            ("bathroom", 0.2),
        ),
    ),
    _c(
        "rug",
        Shape.RUG,
        _FF,
        ((1.2, 2.0), (1.6, 2.6), (0.01, 0.015)),
        _FABRICS,
        (("living room", 0.6), ("bedroom", 0.5), ("dining room", 0.3), ("office", 0.2)),
        max_per_room=1,
        blocks_walking=False,
    ),
    # Dining room, office.
    _c(
        "dining table",
        Shape.TABLE,
        _FF,
        ((0.8, 1.0), (1.2, 2.0), (0.72, 0.78)),
        _WOODS,
        (("dining room", 0.05), ("kitchen", 0.05)),
        max_per_room=1,
    ),
    _c(
        "chair",
        Shape.CHAIR,
        _FW,
        ((0.45, 0.55), (0.42, 0.5), (0.85, 1.0)),
        _BRIGHT + ("brown", "beige"),
        (("dining room", 0.6), ("kitchen", 0.4), ("bedroom", 0.3), ("office", 0.3), ("living room", 0.2)),
        max_per_room=8,
    ),
    _c(
        "bench",
        Shape.BENCH,
        _FW,
        ((0.35, 0.45), (1.0, 1.5), (0.42, 0.48)),
        _WOODS,
        (("hallway", 0.8), ("dining room", 0.3), ("garage", 0.2)),
        max_per_room=1,
    ),
    _c(
        "stool",
        Shape.STOOL,
        _FF,
        ((0.35, 0.4), (0.35, 0.4), (0.6, 0.75)),
        _BRIGHT + ("brown",),
        (("kitchen", 0.6), ("garage", 0.3), ("laundry room", 0.2)),
    ),
    _c(
        "desk",
        Shape.DESK,
        _FW,
        ((0.6, 0.8), (1.1, 1.6), (0.72, 0.78)),
        _WOODS,
        (("office", 0.3), ("bedroom", 0.4)),
        max_per_room=2,
    ),
    _c(
        "office chair",
        Shape.OFFICE_CHAIR,
        _FF,
        ((0.55, 0.65), (0.55, 0.65), (0.9, 1.15)),
        ("black", "grey", "blue", "red", "green"),
        (("office", 0.1),),
        max_per_room=2,
    ),
    _c(
        "filing cabinet",
        Shape.DRAWERS,
        _FW,
        ((0.5, 0.6), (0.4, 0.5), (0.7, 1.3)),
        ("grey", "black", "white", "beige"),
        (("office", 0.7),),
        state=_OPEN_CLOSED_SLIDE,
        max_per_room=2,
    ),
    # Kitchen.
    _c(
        "fridge",
        Shape.FRIDGE,
        _FW,
        ((0.65, 0.75), (0.6, 0.9), (1.7, 2.0)),
        _APPLIANCES + ("red", "blue"),
        (("kitchen", 0.02), ("garage", 0.2)),
        state=_OPEN_CLOSED_SWING,
        max_per_room=1,
    ),
    _c(
        "stove",
        Shape.STOVE,
        _FW,
        ((0.6, 0.65), (0.6, 0.9), (0.85, 0.92)),
        _APPLIANCES,
        (("kitchen", 0.02),),
        state=_ON_OFF,
        max_per_room=1,
    ),
    _c(
        "counter",
        Shape.COUNTER,
        _FW,
        ((0.6, 0.65), (0.8, 1.6), (0.88, 0.92)),
        ("white", "grey", "brown", "beige", "blue", "green", "black"),
        (("kitchen", 1.0),),
        max_per_room=4,
    ),
    _c(
        "sink",
        Shape.SINK,
        _FW,
        ((0.45, 0.6), (0.55, 0.9), (0.82, 0.9)),
        ("white", "grey", "brown", "beige"),
        (("kitchen", 0.1), ("bathroom", 0.1), ("laundry room", 0.3)),
        max_per_room=1,
    ),
    _c(
        "dishwasher",
        Shape.DISHWASHER,
        _FW,
        ((0.6, 0.62), (0.58, 0.6), (0.82, 0.86)),
        _APPLIANCES,
        (("kitchen", 0.3),),
        state=_OPEN_CLOSED_FOLD,
        max_per_room=1,
    ),
    _c(
        "trash can",
        Shape.TRASH_CAN,
        _FW,
        ((0.25, 0.4), (0.25, 0.4), (0.35, 0.7)),
        ("grey", "black", "white", "blue", "green", "red"),
        (("kitchen", 0.7), ("office", 0.5), ("bathroom", 0.4), ("garage", 0.4), ("laundry room", 0.2)),
        max_per_room=2,
    ),
    _c(
        "cabinet",
        Shape.CABINET,
        _FW,
        ((0.4, 0.6), (0.5, 1.2), (0.8, 1.2)),
        _WOODS + ("blue", "green"),
        (
            ("kitchen", 0.6),
            ("bathroom", 0.6),
            ("laundry room", 0.6),
            ("office", 0.4),
            ("garage", 0.4),
            ("living room", 0.4),
            ("dining room", 0.6),
            ("hallway", 0.3),
        ),
        state=_OPEN_CLOSED_SWING,
    ),
    # Bathroom, laundry.
    _c(
        "toilet",
        Shape.TOILET,
        _FW,
        ((0.65, 0.75), (0.38, 0.45), (0.75, 0.85)),
        ("white", "beige", "black", "grey"),
        (("bathroom", 0.02),),
        state=_SEAT,
        max_per_room=1,
    ),
    _c(
        "bathtub",
        Shape.BATHTUB,
        _FW,
        ((0.7, 0.8), (1.5, 1.8), (0.5, 0.6)),
        ("white", "beige", "grey"),
        (("bathroom", 0.02),),
        max_per_room=1,
    ),
    _c(
        "shower",
        Shape.SHOWER,
        _FW,
        ((0.8, 1.0), (0.8, 1.0), (2.0, 2.1)),
        ("white", "grey", "beige"),
        (("bathroom", 0.02),),
        max_per_room=1,
    ),
    _c(
        "washing machine",
        Shape.WASHER,
        _FW,
        ((0.55, 0.62), (0.6, 0.62), (0.82, 0.88)),
        _APPLIANCES,
        (("laundry room", 0.2), ("bathroom", 0.1), ("garage", 0.1)),
        state=_OPEN_CLOSED_SWING,
        max_per_room=2,
    ),
    _c(
        "dryer",
        Shape.DRYER,
        _FW,
        ((0.55, 0.62), (0.6, 0.62), (0.82, 0.88)),
        _APPLIANCES,
        (("laundry room", 0.2),),
        state=_OPEN_CLOSED_SWING,
        max_per_room=1,
    ),
    _c(
        "laundry basket",
        Shape.BASKET,
        _FW,
        ((0.35, 0.45), (0.45, 0.6), (0.4, 0.6)),
        ("white", "blue", "grey", "brown", "beige", "pink", "green"),
        (("laundry room", 1.0), ("bathroom", 0.4), ("bedroom", 0.3), ("closet", 0.5)),
        max_per_room=2,
    ),
    _c(
        "ironing board",
        Shape.IRONING_BOARD,
        _FW,
        ((0.35, 0.4), (1.1, 1.3), (0.8, 0.9)),
        ("blue", "grey", "white", "red", "green"),
        (("laundry room", 0.6),),
        max_per_room=1,
    ),
    # Hallway, garage, closet.
    _c(
        "shoe rack",
        Shape.SHOE_RACK,
        _FW,
        ((0.3, 0.35), (0.6, 1.0), (0.45, 0.8)),
        _WOODS,
        (("hallway", 1.0), ("closet", 0.4), ("bedroom", 0.1)),
        max_per_room=2,
    ),
    _c(
        "coat rack",
        Shape.COAT_RACK,
        _FW,
        ((0.4, 0.5), (0.4, 0.5), (1.7, 1.9)),
        ("brown", "black", "white", "grey"),
        (("hallway", 0.8), ("bedroom", 0.1)),
        max_per_room=1,
    ),
    _c(
        "car",
        Shape.CAR,
        _FF,
        ((3.7, 4.3), (1.65, 1.8), (1.4, 1.55)),
        ("red", "blue", "black", "white", "grey", "green", "yellow"),
        (("garage", 0.02),),
        max_per_room=1,
    ),
    _c(
        "workbench",
        Shape.WORKBENCH,
        _FW,
        ((0.6, 0.75), (1.2, 2.0), (0.85, 0.95)),
        _WOODS,
        (("garage", 0.3),),
        max_per_room=2,
    ),
    _c(
        "bicycle",
        Shape.BICYCLE,
        _FW,
        ((0.5, 0.6), (1.6, 1.8), (0.95, 1.05)),
        ("red", "blue", "green", "black", "yellow", "orange", "white"),
        (("garage", 0.7), ("hallway", 0.1)),
        max_per_room=2,
    ),
    _c(
        "storage box",
        Shape.CARTON,
        _FW,
        ((0.35, 0.6), (0.4, 0.7), (0.3, 0.5)),
        ("brown", "beige", "white", "grey", "blue"),
        (("garage", 1.0), ("closet", 1.0), ("laundry room", 0.3), ("office", 0.2), ("bedroom", 0.1)),
        max_per_room=4,
    ),
    # On walls.
    _c(
        "picture",
        Shape.PICTURE,
        _WA,
        ((0.03, 0.04), (0.4, 1.2), (0.3, 0.9)),
        _FABRICS,
        (
            ("living room", 1.0),
            ("bedroom", 0.8),
            ("dining room", 0.8),
            ("hallway", 0.8),
            ("office", 0.5),
            ("kitchen", 0.2),
            ("bathroom", 0.1),
        ),
        mount_z_m=(1.2, 1.6),
    ),
    _c(
        "clock",
        Shape.CLOCK,
        _WA,
        ((0.04, 0.06), (0.25, 0.4), (0.25, 0.4)),
        ("black", "white", "brown", "red", "blue", "grey"),
        (("kitchen", 0.6), ("living room", 0.5), ("office", 0.5), ("dining room", 0.3), ("hallway", 0.2)),
        mount_z_m=(1.7, 1.95),
        max_per_room=1,
    ),
    _c(
        "mirror",
        Shape.MIRROR,
        _WA,
        ((0.02, 0.03), (0.4, 0.9), (0.5, 1.0)),
        ("black", "white", "brown", "grey"),
        (("bathroom", 0.1), ("bedroom", 0.3), ("hallway", 0.6)),
        mount_z_m=(1.1, 1.4),
        max_per_room=2,
    ),
    _c(
        "shelf",
        Shape.SHELF,
        _WA,
        ((0.22, 0.3), (0.6, 1.2), (0.15, 0.2)),
        _WOODS,
        (
            ("living room", 0.5),
            ("office", 0.6),
            ("kitchen", 0.4),
            ("bathroom", 0.4),
            ("garage", 0.6),
            ("laundry room", 0.5),
            ("closet", 1.0),
            ("bedroom", 0.3),
        ),
        mount_z_m=(1.0, 1.5),
        max_per_room=4,
    ),
    _c(
        "radiator",
        Shape.RADIATOR,
        _WA,
        ((0.08, 0.12), (0.6, 1.2), (0.5, 0.65)),
        ("white", "grey"),
        (
            ("living room", 0.3),
            ("bedroom", 0.3),
            ("bathroom", 0.3),
            ("office", 0.3),
            ("hallway", 0.3),
            ("dining room", 0.2),
            ("kitchen", 0.2),
        ),
        mount_z_m=(0.1, 0.2),
        max_per_room=2,
    ),
    _c(
        "towel",
        Shape.TOWEL,
        _WA,
        ((0.08, 0.1), (0.4, 0.7), (0.5, 0.7)),
        ("white", "blue", "pink", "green", "yellow", "grey", "beige"),
        (("bathroom", 0.6), ("kitchen", 0.2)),
        mount_z_m=(0.8, 1.1),
        max_per_room=2,
    ),
    _c(
        "whiteboard",
        Shape.WHITEBOARD,
        _WA,
        ((0.02, 0.03), (0.9, 1.8), (0.6, 1.0)),
        ("grey", "black", "white", "blue", "red"),
        (("office", 0.5),),
        mount_z_m=(0.9, 1.2),
        max_per_room=1,
    ),
    _c(
        "window",
        Shape.WINDOW,
        Placement.EXTERIOR_WALL,
        ((0.16, 0.2), (0.8, 1.6), (1.0, 1.3)),
        ("white", "brown", "black", "grey"),
        tuple((room, 1.0) for room in _ALL_ROOMS if room != "closet"),
        mount_z_m=(0.85, 1.0),
        max_per_room=4,
    ),
    _c(
        "door",
        Shape.DOOR,
        Placement.DOORWAY,
        ((0.04, 0.04), (0.8, 1.0), (1.95, 2.1)),
        ("white", "brown", "grey", "black", "beige"),
        tuple((room, 1.0) for room in _ALL_ROOMS),
        state=_OPEN_CLOSED_SWING,
        max_per_room=6,
    ),
    # On supports.
    _c(
        "table lamp",
        Shape.LAMP,
        _SU,
        ((0.2, 0.35), (0.2, 0.35), (0.35, 0.6)),
        _BRIGHT,
        (("bedroom", 1.0), ("living room", 0.5), ("office", 0.5)),
        supports=("nightstand", "desk", "side table", "dresser"),
        state=_ON_OFF,
        max_per_room=2,
        dense_supports=("console table", "shelving unit"),
    ),
    _c(
        "cup",
        Shape.CUP,
        _SU,
        ((0.07, 0.09), (0.07, 0.09), (0.08, 0.11)),
        _BRIGHT,
        (("kitchen", 1.0), ("dining room", 0.8), ("living room", 0.5), ("office", 0.4), ("bedroom", 0.2)),
        supports=_SMALL_SUPPORTS,
        max_per_room=6,
        dense_supports=("shelving unit", "kitchen island", "console table", "tv stand", "dresser", "sink"),
        dense_max_per_room=10,
    ),
    _c(
        "mug",
        Shape.MUG,
        _SU,
        ((0.1, 0.12), (0.08, 0.09), (0.09, 0.11)),
        _BRIGHT,
        (("kitchen", 1.0), ("dining room", 0.5), ("living room", 0.4), ("office", 0.6), ("bedroom", 0.2)),
        supports=_SMALL_SUPPORTS,
        max_per_room=6,
        dense_supports=("shelving unit", "kitchen island", "tv stand", "dresser"),
        dense_max_per_room=10,
    ),
    _c(
        "bowl",
        Shape.BOWL,
        _SU,
        ((0.14, 0.22), (0.14, 0.22), (0.06, 0.1)),
        _BRIGHT,
        (("kitchen", 1.0), ("dining room", 0.8), ("living room", 0.2)),
        supports=("dining table", "coffee table", "counter", "shelf", "side table"),
        max_per_room=4,
        dense_supports=("kitchen island", "shelving unit", "console table", "cabinet"),
        dense_max_per_room=8,
    ),
    _c(
        "plate",
        Shape.SLAB,
        _SU,
        ((0.2, 0.27), (0.2, 0.27), (0.015, 0.025)),
        ("white", "blue", "beige", "grey", "green", "red", "black"),
        (("dining room", 1.0), ("kitchen", 0.8)),
        supports=("dining table", "counter", "coffee table"),
        max_per_room=8,
        dense_supports=("kitchen island", "shelving unit", "cabinet"),
        dense_max_per_room=12,
    ),
    _c(
        "vase",
        Shape.VASE,
        _SU,
        ((0.1, 0.18), (0.1, 0.18), (0.2, 0.4)),
        _BRIGHT,
        (("living room", 1.0), ("dining room", 0.6), ("bedroom", 0.3), ("hallway", 0.3)),
        supports=("dining table", "coffee table", "side table", "shelf", "dresser", "cabinet", "bookshelf", "tv stand"),
        max_per_room=3,
        dense_supports=("shelving unit", "console table", "kitchen island", "nightstand", "desk"),
        dense_max_per_room=5,
    ),
    _c(
        "book",
        Shape.BOOK,
        _SU,
        ((0.15, 0.2), (0.2, 0.28), (0.02, 0.05)),
        _BRIGHT,
        (("living room", 0.8), ("bedroom", 0.8), ("office", 1.0)),
        supports=("desk", "nightstand", "coffee table", "shelf", "bookshelf", "side table", "dining table"),
        max_per_room=6,
        dense_supports=("shelving unit", "dresser", "console table", "tv stand", "cabinet", "bed", "sofa", "ottoman"),
        dense_max_per_room=20,
        dense_room_weights=(("hallway", 0.2), ("dining room", 0.2), ("kitchen", 0.1)),
    ),
    _c(
        "laptop",
        Shape.LAPTOP,
        _SU,
        ((0.22, 0.26), (0.3, 0.36), (0.018, 0.025)),
        ("grey", "black", "white", "blue", "pink"),
        (("office", 1.0), ("living room", 0.4), ("bedroom", 0.3)),
        supports=("desk", "coffee table", "dining table"),
        state=_LID,
        max_per_room=2,
        dense_supports=("side table", "kitchen island", "bed", "sofa"),
    ),
    _c(
        "remote",
        Shape.REMOTE,
        _SU,
        ((0.16, 0.2), (0.04, 0.06), (0.015, 0.025)),
        ("black", "grey", "white"),
        (("living room", 1.0), ("bedroom", 0.3)),
        supports=("coffee table", "side table", "tv stand", "nightstand"),
        max_per_room=2,
        dense_supports=("sofa", "ottoman", "console table", "shelving unit"),
        dense_max_per_room=3,
    ),
    _c(
        "monitor",
        Shape.SCREEN,
        _SU,
        ((0.18, 0.22), (0.5, 0.7), (0.4, 0.55)),
        ("black", "grey", "white"),
        (("office", 0.6), ("bedroom", 0.1)),
        supports=("desk",),
        state=_ON_OFF,
        max_per_room=3,
    ),
    _c(
        "keyboard",
        Shape.KEYBOARD,
        _SU,
        ((0.13, 0.16), (0.4, 0.46), (0.02, 0.03)),
        ("black", "grey", "white"),
        (("office", 0.5),),
        supports=("desk",),
        max_per_room=2,
    ),
    _c(
        "computer",
        Shape.TOWER,
        _SU,
        ((0.4, 0.48), (0.18, 0.22), (0.38, 0.46)),
        ("black", "grey", "white"),
        (("office", 0.5),),
        supports=("desk",),
        max_per_room=2,
    ),
    _c(
        "printer",
        Shape.PRINTER,
        _SU,
        ((0.35, 0.42), (0.4, 0.5), (0.15, 0.25)),
        ("white", "black", "grey"),
        (("office", 0.6),),
        supports=("desk", "cabinet", "filing cabinet"),
        max_per_room=1,
    ),
    _c(
        "microwave",
        Shape.MICROWAVE,
        _SU,
        ((0.35, 0.4), (0.45, 0.55), (0.26, 0.32)),
        _APPLIANCES + ("red",),
        (("kitchen", 0.5),),
        supports=("counter", "cabinet"),
        state=_OPEN_CLOSED_SWING,
        max_per_room=1,
        dense_supports=("kitchen island",),
    ),
    _c(
        "kettle",
        Shape.KETTLE,
        _SU,
        ((0.18, 0.24), (0.14, 0.18), (0.2, 0.26)),
        _APPLIANCES + ("red", "blue", "green"),
        (("kitchen", 0.8),),
        supports=("counter", "stove", "dining table"),
        max_per_room=1,
        dense_supports=("kitchen island",),
    ),
    _c(
        "toaster",
        Shape.TOASTER,
        _SU,
        ((0.18, 0.22), (0.25, 0.3), (0.18, 0.22)),
        _APPLIANCES + ("red",),
        (("kitchen", 0.8),),
        supports=("counter",),
        max_per_room=1,
        dense_supports=("kitchen island",),
    ),
    _c(
        "bottle",
        Shape.BOTTLE,
        _SU,
        ((0.06, 0.09), (0.06, 0.09), (0.2, 0.32)),
        ("green", "brown", "white", "blue", "red", "yellow", "grey"),
        (("kitchen", 0.8), ("dining room", 0.5), ("living room", 0.3), ("office", 0.1)),
        supports=_SMALL_SUPPORTS,
        max_per_room=4,
        dense_supports=("shelving unit", "kitchen island", "tv stand", "cabinet", "console table"),
        dense_max_per_room=10,
    ),
    _c(
        "cooking pot",
        Shape.POT,
        _SU,
        ((0.22, 0.3), (0.3, 0.4), (0.15, 0.22)),
        ("grey", "black", "red", "blue"),
        (("kitchen", 0.7),),
        supports=("stove", "counter"),
        max_per_room=2,
        dense_supports=("kitchen island", "shelving unit"),
    ),
    _c(
        "cutting board",
        Shape.SLAB,
        _SU,
        ((0.25, 0.3), (0.35, 0.45), (0.015, 0.025)),
        ("brown", "beige", "white", "green"),
        (("kitchen", 0.5),),
        supports=("counter",),
        max_per_room=1,
        dense_supports=("kitchen island",),
    ),
    _c(
        "candle",
        Shape.CANDLE,
        _SU,
        ((0.06, 0.09), (0.06, 0.09), (0.12, 0.25)),
        ("white", "red", "beige", "yellow", "purple", "pink"),
        (("living room", 0.5), ("dining room", 0.5), ("bedroom", 0.3), ("bathroom", 0.2)),
        supports=(
            "dining table",
            "coffee table",
            "side table",
            "shelf",
            "dresser",
            "nightstand",
            "bookshelf",
            "cabinet",
        ),
        state=_ON_OFF,
        max_per_room=3,
        dense_supports=("shelving unit", "console table", "tv stand", "sink"),
        dense_max_per_room=5,
        dense_room_weights=(("hallway", 0.2),),
    ),
    _c(
        "alarm clock",
        Shape.CLOCK,
        _SU,
        ((0.06, 0.08), (0.1, 0.14), (0.08, 0.12)),
        ("black", "white", "red", "blue"),
        (("bedroom", 1.0), ("office", 0.1)),
        supports=("nightstand", "desk", "dresser", "shelf"),
        max_per_room=1,
        dense_supports=("shelving unit",),
    ),
    _c(
        "toolbox",
        Shape.TOOLBOX,
        _SU,
        ((0.2, 0.25), (0.4, 0.5), (0.2, 0.26)),
        ("red", "blue", "black", "yellow", "orange"),
        (("garage", 1.0),),
        supports=("workbench", "shelf"),
        max_per_room=2,
        dense_supports=("shelving unit",),
    ),
    _c(
        "soap dispenser",
        Shape.DISPENSER,
        _SU,
        ((0.07, 0.09), (0.07, 0.09), (0.15, 0.2)),
        ("white", "pink", "blue", "green", "yellow", "purple"),
        (("bathroom", 1.0), ("kitchen", 0.3), ("laundry room", 0.2)),
        supports=("cabinet", "shelf", "counter"),
        max_per_room=2,
        dense_supports=("sink", "shelving unit", "kitchen island"),
    ),
    _c(
        "detergent",
        Shape.JUG,
        _SU,
        ((0.12, 0.16), (0.18, 0.25), (0.25, 0.32)),
        ("orange", "blue", "white", "green", "red"),
        (("laundry room", 1.0),),
        supports=("washing machine", "dryer", "shelf", "cabinet"),
        max_per_room=2,
        dense_supports=("shelving unit",),
    ),
    # The long tail of dense houses (HouseConfig.long_tail): no room_weights, so the default
    # generator never draws them. Furniture first.
    _c(
        "shelving unit",
        Shape.OPEN_SHELVES,
        _FW,
        ((0.3, 0.42), (0.7, 1.4), (1.2, 1.9)),
        _WOODS + ("blue", "green"),
        (),
        max_per_room=2,
        dense_room_weights=(
            ("living room", 0.8),
            ("office", 0.8),
            ("garage", 0.8),
            ("closet", 0.8),
            ("laundry room", 0.6),
            ("bedroom", 0.4),
            ("dining room", 0.4),
            ("kitchen", 0.3),
            ("hallway", 0.2),
            ("bathroom", 0.2),
        ),
    ),
    _c(
        "kitchen island",
        Shape.ISLAND,
        _FF,
        ((0.8, 1.0), (1.2, 2.0), (0.88, 0.92)),
        ("white", "grey", "brown", "beige", "blue", "green", "black"),
        (),
        max_per_room=1,
        dense_room_weights=(("kitchen", 0.05),),
    ),
    _c(
        "console table",
        Shape.TABLE,
        _FW,
        ((0.3, 0.4), (0.8, 1.4), (0.72, 0.85)),
        _WOODS,
        (),
        max_per_room=1,
        dense_room_weights=(("hallway", 1.0), ("living room", 0.4), ("dining room", 0.3), ("bedroom", 0.1)),
    ),
    _c(
        "ottoman",
        Shape.OTTOMAN,
        _FF,
        ((0.4, 0.6), (0.4, 0.8), (0.38, 0.45)),
        _FABRICS,
        (),
        max_per_room=1,
        dense_room_weights=(("living room", 0.4), ("bedroom", 0.2)),
    ),
    # Small things on and in furniture.
    _c(
        "picture frame",
        Shape.FRAME,
        _SU,
        ((0.06, 0.1), (0.12, 0.25), (0.15, 0.3)),
        _WOODS + ("red", "blue", "green"),
        (),
        supports=(
            "dresser",
            "nightstand",
            "desk",
            "shelf",
            "bookshelf",
            "shelving unit",
            "tv stand",
            "console table",
            "side table",
            "cabinet",
        ),
        max_per_room=4,
        dense_room_weights=(
            ("living room", 1.0),
            ("bedroom", 1.0),
            ("hallway", 0.6),
            ("office", 0.5),
            ("dining room", 0.3),
        ),
    ),
    _c(
        "potted plant",
        Shape.PLANT,
        _SU,
        ((0.12, 0.25), (0.12, 0.25), (0.2, 0.45)),
        ("white", "grey", "brown", "orange", "black", "blue", "red"),
        (),
        supports=(
            "dining table",
            "coffee table",
            "side table",
            "console table",
            "desk",
            "counter",
            "shelf",
            "shelving unit",
            "bookshelf",
            "dresser",
            "cabinet",
            "kitchen island",
            "tv stand",
            "nightstand",
        ),
        max_per_room=4,
        dense_room_weights=(
            ("living room", 0.8),
            ("kitchen", 0.5),
            ("office", 0.5),
            ("bedroom", 0.4),
            ("bathroom", 0.4),
            ("dining room", 0.4),
            ("hallway", 0.4),
        ),
    ),
    _c(
        "tissue box",
        Shape.TISSUE_BOX,
        _SU,
        ((0.12, 0.14), (0.22, 0.26), (0.08, 0.12)),
        ("white", "blue", "pink", "green", "yellow", "beige"),
        (),
        supports=(
            "nightstand",
            "side table",
            "coffee table",
            "cabinet",
            "shelf",
            "desk",
            "dresser",
            "sink",
            "shelving unit",
        ),
        max_per_room=2,
        dense_room_weights=(("bathroom", 0.6), ("bedroom", 0.5), ("living room", 0.4), ("office", 0.3)),
    ),
    _c(
        "phone",
        Shape.PHONE,
        _SU,
        ((0.07, 0.08), (0.14, 0.16), (0.008, 0.01)),
        ("black", "white", "grey", "blue", "pink", "red"),
        (),
        supports=(
            "nightstand",
            "side table",
            "coffee table",
            "desk",
            "dining table",
            "counter",
            "kitchen island",
            "sofa",
            "bed",
            "dresser",
            "console table",
        ),
        state=_ON_OFF,
        max_per_room=2,
        dense_room_weights=(
            ("bedroom", 0.8),
            ("living room", 0.6),
            ("office", 0.6),
            ("kitchen", 0.3),
            ("dining room", 0.2),
        ),
    ),
    _c(
        "desk lamp",
        Shape.DESK_LAMP,
        _SU,
        ((0.15, 0.22), (0.12, 0.18), (0.3, 0.45)),
        _BRIGHT,
        (),
        supports=("desk", "nightstand", "side table", "dresser", "shelving unit", "console table"),
        state=_ON_OFF,
        max_per_room=2,
        dense_room_weights=(("office", 1.0), ("bedroom", 0.6), ("living room", 0.2)),
    ),
    _c(
        "coffee maker",
        Shape.COFFEE_MAKER,
        _SU,
        ((0.2, 0.26), (0.16, 0.22), (0.3, 0.38)),
        _APPLIANCES + ("red",),
        (),
        supports=("counter", "kitchen island"),
        state=_ON_OFF,
        max_per_room=1,
        dense_room_weights=(("kitchen", 0.7),),
    ),
    _c(
        "router",
        Shape.ROUTER,
        _SU,
        ((0.12, 0.16), (0.18, 0.24), (0.03, 0.045)),
        ("black", "white", "grey"),
        (),
        supports=("tv stand", "shelf", "desk", "shelving unit", "console table", "side table", "cabinet", "bookshelf"),
        state=_ON_OFF,
        max_per_room=1,
        dense_room_weights=(("living room", 0.4), ("office", 0.6), ("hallway", 0.2)),
    ),
    _c(
        "toothbrush",
        Shape.TOOTHBRUSH,
        _SU,
        ((0.06, 0.08), (0.06, 0.08), (0.16, 0.2)),
        ("red", "blue", "green", "yellow", "pink", "purple", "orange"),
        (),
        supports=("sink", "shelf", "cabinet", "shelving unit"),
        max_per_room=2,
        dense_room_weights=(("bathroom", 1.0),),
    ),
    _c(
        "jar",
        Shape.JAR,
        _SU,
        ((0.08, 0.12), (0.08, 0.12), (0.1, 0.2)),
        ("red", "white", "black", "green", "blue", "yellow", "grey"),
        (),
        supports=("counter", "shelf", "kitchen island", "shelving unit", "dining table", "cabinet"),
        max_per_room=6,
        dense_room_weights=(("kitchen", 1.0), ("dining room", 0.2), ("laundry room", 0.1)),
    ),
    _c(
        "shampoo",
        Shape.BOTTLE,
        _SU,
        ((0.05, 0.07), (0.07, 0.1), (0.18, 0.25)),
        ("white", "blue", "green", "yellow", "pink", "purple", "orange"),
        (),
        supports=("shelf", "cabinet", "sink", "shelving unit"),
        max_per_room=3,
        dense_room_weights=(("bathroom", 0.9),),
    ),
    _c(
        "toilet paper",
        Shape.ROLL,
        _SU,
        ((0.1, 0.12), (0.1, 0.12), (0.1, 0.11)),
        ("white", "beige", "pink"),
        (),
        supports=("shelf", "cabinet", "shelving unit", "sink"),
        max_per_room=4,
        dense_room_weights=(("bathroom", 0.6), ("closet", 0.1)),
    ),
    _c(
        "paper towel",
        Shape.ROLL,
        _SU,
        ((0.12, 0.14), (0.12, 0.14), (0.26, 0.3)),
        ("white", "beige"),
        (),
        supports=("counter", "kitchen island"),
        max_per_room=1,
        dense_room_weights=(("kitchen", 0.6),),
    ),
    _c(
        "headphones",
        Shape.HEADPHONES,
        _SU,
        ((0.08, 0.1), (0.16, 0.2), (0.16, 0.2)),
        ("black", "white", "grey", "red", "blue"),
        (),
        supports=("desk", "nightstand", "side table", "shelving unit", "dresser", "coffee table"),
        max_per_room=1,
        dense_room_weights=(("office", 0.5), ("bedroom", 0.4), ("living room", 0.2)),
    ),
    _c(
        "notebook",
        Shape.SLAB,
        _SU,
        ((0.18, 0.22), (0.14, 0.17), (0.008, 0.015)),
        _BRIGHT,
        (),
        supports=(
            "desk",
            "nightstand",
            "coffee table",
            "side table",
            "dining table",
            "shelving unit",
            "bed",
            "kitchen island",
        ),
        max_per_room=4,
        dense_room_weights=(("office", 0.8), ("bedroom", 0.4), ("living room", 0.2), ("kitchen", 0.1)),
    ),
    _c(
        "magazine",
        Shape.SLAB,
        _SU,
        ((0.2, 0.23), (0.27, 0.3), (0.004, 0.008)),
        _BRIGHT,
        (),
        supports=(
            "coffee table",
            "side table",
            "ottoman",
            "sofa",
            "console table",
            "nightstand",
            "bed",
            "shelving unit",
        ),
        max_per_room=4,
        dense_room_weights=(("living room", 0.6), ("bedroom", 0.2), ("hallway", 0.1)),
    ),
    _c(
        "pen holder",
        Shape.PEN_HOLDER,
        _SU,
        ((0.07, 0.09), (0.07, 0.09), (0.1, 0.16)),
        ("red", "blue", "green", "black", "yellow", "orange", "purple"),
        (),
        supports=("desk", "shelving unit", "shelf"),
        max_per_room=2,
        dense_room_weights=(("office", 0.8), ("bedroom", 0.2)),
    ),
    _c(
        "storage basket",
        Shape.BASKET,
        _SU,
        ((0.25, 0.35), (0.3, 0.4), (0.15, 0.25)),
        ("white", "brown", "beige", "grey", "blue", "green"),
        (),
        supports=("shelving unit", "shelf", "bookshelf", "cabinet", "dresser", "washing machine", "dryer"),
        max_per_room=4,
        dense_room_weights=(
            ("closet", 1.0),
            ("laundry room", 0.6),
            ("bathroom", 0.4),
            ("bedroom", 0.4),
            ("living room", 0.3),
            ("garage", 0.2),
        ),
    ),
    _c(
        "shoe box",
        Shape.CARTON,
        _SU,
        ((0.18, 0.22), (0.3, 0.36), (0.11, 0.14)),
        ("white", "brown", "black", "orange", "blue", "red"),
        (),
        supports=("shelving unit", "shelf", "shoe rack", "dresser"),
        max_per_room=6,
        dense_room_weights=(("closet", 1.0), ("bedroom", 0.3), ("hallway", 0.2)),
    ),
    _c(
        "folded clothes",
        Shape.CLOTHES,
        _SU,
        ((0.25, 0.32), (0.28, 0.36), (0.06, 0.15)),
        _FABRICS,
        (),
        supports=("shelving unit", "shelf", "bed", "dresser", "washing machine", "dryer"),
        max_per_room=6,
        dense_room_weights=(("closet", 1.0), ("laundry room", 0.8), ("bedroom", 0.6)),
    ),
    _c(
        "stuffed toy",
        Shape.TOY,
        _SU,
        ((0.15, 0.25), (0.15, 0.25), (0.2, 0.35)),
        ("brown", "beige", "white", "pink", "blue", "yellow", "grey"),
        (),
        supports=("bed", "shelving unit", "shelf", "dresser", "nightstand", "sofa", "bookshelf"),
        max_per_room=3,
        dense_room_weights=(("bedroom", 0.5), ("living room", 0.2)),
    ),
    _c(
        "figurine",
        Shape.FIGURINE,
        _SU,
        ((0.06, 0.12), (0.06, 0.12), (0.1, 0.25)),
        _BRIGHT + ("brown", "beige"),
        (),
        supports=(
            "shelving unit",
            "shelf",
            "bookshelf",
            "tv stand",
            "console table",
            "dresser",
            "side table",
            "cabinet",
            "desk",
        ),
        max_per_room=4,
        dense_room_weights=(
            ("living room", 0.6),
            ("bedroom", 0.3),
            ("hallway", 0.3),
            ("dining room", 0.3),
            ("office", 0.2),
        ),
    ),
    _c(
        "knife block",
        Shape.KNIFE_BLOCK,
        _SU,
        ((0.1, 0.14), (0.12, 0.16), (0.2, 0.26)),
        ("brown", "black", "beige", "white"),
        (),
        supports=("counter", "kitchen island"),
        max_per_room=1,
        dense_room_weights=(("kitchen", 0.6),),
    ),
    _c(
        "dish rack",
        Shape.DISH_RACK,
        _SU,
        ((0.3, 0.36), (0.4, 0.48), (0.12, 0.18)),
        ("grey", "white", "black", "blue", "green"),
        (),
        supports=("counter", "kitchen island"),
        max_per_room=1,
        dense_room_weights=(("kitchen", 0.5),),
    ),
    _c(
        "blender",
        Shape.BLENDER,
        _SU,
        ((0.15, 0.2), (0.15, 0.2), (0.35, 0.42)),
        _APPLIANCES + ("red",),
        (),
        supports=("counter", "kitchen island"),
        max_per_room=1,
        dense_room_weights=(("kitchen", 0.4),),
    ),
    _c(
        "salt shaker",
        Shape.BOTTLE,
        _SU,
        ((0.04, 0.05), (0.04, 0.05), (0.08, 0.1)),
        ("white", "grey", "black"),
        (),
        supports=("dining table", "counter", "kitchen island", "shelf", "shelving unit"),
        max_per_room=2,
        dense_room_weights=(("dining room", 0.8), ("kitchen", 0.5)),
    ),
    _c(
        "paint can",
        Shape.CAN,
        _SU,
        ((0.16, 0.2), (0.16, 0.2), (0.18, 0.22)),
        _BRIGHT,
        (),
        supports=("workbench", "shelf", "shelving unit"),
        max_per_room=6,
        dense_room_weights=(("garage", 1.0),),
    ),
    _c(
        "spray bottle",
        Shape.DISPENSER,
        _SU,
        ((0.06, 0.08), (0.09, 0.11), (0.24, 0.3)),
        ("blue", "green", "yellow", "white", "orange", "red"),
        (),
        supports=("shelf", "shelving unit", "workbench", "counter", "washing machine", "dryer", "cabinet"),
        max_per_room=3,
        dense_room_weights=(("garage", 0.6), ("laundry room", 0.6), ("kitchen", 0.2), ("bathroom", 0.2)),
    ),
    _c(
        "hairbrush",
        Shape.HAIRBRUSH,
        _SU,
        ((0.22, 0.25), (0.06, 0.08), (0.03, 0.04)),
        ("black", "pink", "brown", "purple", "blue", "white"),
        (),
        supports=("sink", "shelf", "cabinet", "dresser", "nightstand"),
        max_per_room=1,
        dense_room_weights=(("bathroom", 0.4), ("bedroom", 0.4)),
    ),
)


def _with_similar(categories: tuple[CategorySpec, ...]) -> tuple[CategorySpec, ...]:
    names = {c.name for c in categories}
    out = []
    for category in categories:
        similar = sorted({n for g in CONFUSION_GROUPS if category.name in g for n in g if n != category.name} & names)
        out.append(replace(category, similar=tuple(similar)))
    return tuple(out)


#: Every object category, in a fixed order.
CATEGORIES: tuple[CategorySpec, ...] = _with_similar(_RAW_CATEGORIES)
_BY_NAME: Mapping[str, CategorySpec] = MappingProxyType({c.name: c for c in CATEGORIES})


def has_category(name: str) -> bool:
    """Whether ``name`` is an object category of the catalogue."""
    return name in _BY_NAME


def get_category(name: str) -> CategorySpec:
    """The category named ``name``; raises :class:`ConfigError` when unknown."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise ConfigError(f"unknown object category {name!r}") from None


# --------------------------------------------------------------------------------------------
# Room types.

_A = AnchorSpec
_R = Relation

#: Every room type, in a fixed order.
ROOM_TYPES: tuple[RoomTypeSpec, ...] = (
    RoomTypeSpec(
        "living room",
        (15.0, 28.0),
        (1.0, 1.8),
        3.2,
        9.0,
        (0.60, 0.43, 0.28),
        (
            _A(("sofa",)),
            _A(("coffee table",), _R.IN_FRONT_OF, "sofa", gap_m=(0.35, 0.5)),
            _A(("tv stand",), _R.OPPOSITE, "sofa"),
            _A(("tv",), _R.ON, "tv stand"),
            _A(("armchair",), probability=0.7),
            _A(("lamp",), probability=0.7),
            _A(("picture",), _R.ABOVE, "sofa", probability=0.5, gap_m=(0.25, 0.4)),
            _A(("remote",), _R.ON, "coffee table", probability=0.6),
        ),
        0.45,
        0.0,
        2,
    ),
    RoomTypeSpec(
        "kitchen",
        (9.0, 16.0),
        (1.0, 2.0),
        2.5,
        6.0,
        (0.80, 0.78, 0.74),
        (
            _A(("fridge",)),
            _A(("stove",)),
            _A(("counter",), _R.BESIDE, "stove", count=(1, 2)),
            _A(("sink",), _R.BESIDE, "counter", probability=0.9),
            _A(("dishwasher",), _R.BESIDE, "sink", probability=0.4),
            _A(("microwave",), _R.ON, "counter", probability=0.6),
            _A(("kettle",), _R.ON, "counter", probability=0.5),
        ),
        0.7,
        0.0,
        2,
    ),
    RoomTypeSpec(
        "bedroom",
        (9.0, 16.0),
        (1.0, 1.7),
        2.7,
        6.0,
        (0.74, 0.60, 0.44),
        (
            _A(("bed",)),
            _A(("nightstand",), _R.BESIDE, "bed", count=(1, 2)),
            _A(("table lamp",), _R.ON, "nightstand", probability=0.8),
            _A(("wardrobe",), probability=0.9),
            _A(("dresser",), probability=0.4),
            _A(("picture",), _R.ABOVE, "bed", probability=0.4, gap_m=(0.2, 0.35)),
            _A(("alarm clock",), _R.ON, "nightstand", probability=0.4),
        ),
        0.45,
        2.0,
        4,
    ),
    RoomTypeSpec(
        "bathroom",
        (5.0, 9.0),
        (1.0, 1.8),
        2.1,
        3.2,
        (0.90, 0.91, 0.93),
        (
            _A(("bathtub", "shower")),
            _A(("toilet",)),
            _A(("sink",)),
            _A(("mirror",), _R.ABOVE, "sink", gap_m=(0.3, 0.4)),
            _A(("towel",), probability=0.8),
        ),
        0.5,
        1.5,
        3,
    ),
    RoomTypeSpec(
        "dining room",
        (10.0, 18.0),
        (1.0, 1.6),
        3.0,
        6.0,
        (0.52, 0.36, 0.24),
        (
            _A(("dining table",)),
            _A(("chair",), _R.AROUND, "dining table", count=(4, 6), gap_m=(0.06, 0.12)),
            _A(("cabinet",), probability=0.6),
            _A(("plate",), _R.ON, "dining table", count=(2, 4), probability=0.6),
        ),
        0.45,
        1.5,
        1,
    ),
    RoomTypeSpec(
        "office",
        (7.0, 12.0),
        (1.0, 1.8),
        2.4,
        5.0,
        (0.48, 0.49, 0.52),
        (
            _A(("desk",)),
            _A(("office chair",), _R.IN_FRONT_OF, "desk", gap_m=(0.0, 0.1)),
            _A(("monitor",), _R.ON, "desk"),
            _A(("keyboard",), _R.ON, "desk", probability=0.8),
            _A(("computer",), _R.ON, "desk", probability=0.5),
            _A(("bookshelf",), probability=0.7),
            _A(("filing cabinet",), probability=0.5),
        ),
        0.6,
        1.5,
        2,
    ),
    RoomTypeSpec(
        "hallway",
        (4.0, 9.0),
        (2.5, 6.0),
        1.3,
        1.9,
        (0.64, 0.50, 0.36),
        (
            _A(("coat rack",), probability=0.6),
            _A(("shoe rack",), probability=0.6),
            _A(("mirror",), probability=0.4),
            _A(("picture",), probability=0.4),
        ),
        0.3,
        0.0,
        2,
    ),
    RoomTypeSpec(
        "laundry room",
        (4.0, 8.0),
        (1.0, 2.0),
        1.9,
        4.0,
        (0.82, 0.82, 0.80),
        (
            _A(("washing machine",)),
            _A(("dryer",), _R.BESIDE, "washing machine", probability=0.9),
            _A(("laundry basket",), probability=0.9),
            _A(("detergent",), _R.ON, "washing machine", probability=0.5),
            _A(("ironing board",), probability=0.4),
        ),
        0.5,
        1.0,
        1,
    ),
    RoomTypeSpec(
        "garage",
        (26.0, 38.0),
        (1.1, 1.6),
        4.6,
        7.0,
        (0.55, 0.55, 0.55),
        (
            _A(("car",)),
            _A(("workbench",)),
            _A(("toolbox",), _R.ON, "workbench", probability=0.8),
            _A(("shelf",), probability=0.7),
            _A(("bicycle",), probability=0.5),
            _A(("storage box",), count=(1, 3)),
        ),
        0.25,
        0.6,
        1,
    ),
    RoomTypeSpec(
        "closet",
        (2.2, 5.0),
        (1.0, 2.2),
        1.4,
        2.5,
        (0.70, 0.62, 0.52),
        (_A(("shelf",), count=(1, 2)), _A(("storage box",), count=(1, 2)), _A(("laundry basket",), probability=0.4)),
        0.6,
        0.8,
        2,
        has_windows=False,
    ),
)
_ROOMS_BY_NAME: Mapping[str, RoomTypeSpec] = MappingProxyType({r.name: r for r in ROOM_TYPES})

#: Furniture dense houses (:attr:`~obsgraph.envs.embedded.house.HouseConfig.long_tail`) add to a
#: room after its type's :attr:`RoomTypeSpec.anchors`: the shelving, side and console tables that
#: real homes fill with small things.
DENSE_ANCHORS: Mapping[str, tuple[AnchorSpec, ...]] = MappingProxyType(
    {
        "living room": (
            _A(("shelving unit",), probability=0.8),
            _A(("side table",), _R.BESIDE, "sofa", probability=0.7, gap_m=(0.03, 0.1)),
            _A(("bookshelf",), probability=0.5),
            _A(("console table",), probability=0.4),
            _A(("plant",), probability=0.6),
            _A(("ottoman",), probability=0.3),
        ),
        "kitchen": (
            _A(("counter",), count=(1, 2), probability=0.7),
            _A(("shelving unit",), probability=0.4),
            _A(("shelf",), probability=0.6),
        ),
        "bedroom": (
            _A(("desk",), probability=0.4),
            _A(("chair",), _R.IN_FRONT_OF, "desk", probability=0.8, gap_m=(0.0, 0.1)),
            _A(("shelving unit", "bookshelf"), probability=0.6),
            _A(("dresser",), probability=0.5),
            _A(("shelf",), probability=0.4),
        ),
        "bathroom": (
            _A(("cabinet",), probability=0.8),
            _A(("shelf",), count=(1, 3)),
            _A(("shelving unit",), probability=0.4),
            _A(("towel",), probability=0.6),
            _A(("laundry basket",), probability=0.3),
        ),
        "dining room": (
            _A(("cabinet",), probability=0.6),
            _A(("shelving unit",), probability=0.5),
            _A(("console table",), probability=0.3),
        ),
        "office": (
            _A(("shelving unit",), probability=0.7),
            _A(("side table",), probability=0.4),
            _A(("shelf",), probability=0.6),
        ),
        "hallway": (
            _A(("console table",), probability=0.8),
            _A(("shelving unit",), probability=0.4),
            _A(("bench",), probability=0.4),
            _A(("shoe rack",), probability=0.5),
            _A(("shelf",), count=(0, 2)),
            _A(("picture",), count=(1, 2)),
        ),
        "laundry room": (
            _A(("shelving unit",), probability=0.8),
            _A(("shelf",), count=(1, 2)),
            _A(("cabinet",), probability=0.6),
        ),
        "garage": (_A(("shelving unit",), count=(1, 2)), _A(("cabinet",), probability=0.5)),
        "closet": (_A(("shelving unit",), count=(1, 2)), _A(("shelf",), count=(1, 2))),
    }
)


def dense_anchors(room_type: str) -> tuple[AnchorSpec, ...]:
    """The extra anchors of ``room_type`` in a dense house (:data:`DENSE_ANCHORS`; empty when none)."""
    return DENSE_ANCHORS.get(room_type, ())


def has_room_type(name: str) -> bool:
    """Whether ``name`` is a room type of the catalogue."""
    return name in _ROOMS_BY_NAME


def get_room_type(name: str) -> RoomTypeSpec:
    """The room type named ``name``; raises :class:`ConfigError` when unknown."""
    try:
        return _ROOMS_BY_NAME[name]
    except KeyError:
        raise ConfigError(f"unknown room type {name!r}") from None
