"""Procedural multi-room houses: a seeded generator and the versioned house document.

:func:`generate_house` builds a :class:`House` from a seed:

1. **Rooms.** 4–10 rooms (:attr:`HouseConfig.n_rooms`); a living room, a kitchen, a bathroom and a
   bedroom always, a hallway from 6 rooms on, the rest drawn by the room types' weights. The
   house outline (a rectangle) is split recursively, each cut chosen to keep every room near its
   type's area and aspect range (hallways narrow); the best of several seeded orderings wins.
2. **Doorways** (about 0.95 m wide, 2.1 m high, a lintel above) join rooms that share a wall.
   They form a random spanning tree of the room adjacency (preferring the hallway and the living
   room), plus extra doorways between public rooms, plus a front door to the outside.
   **Door rule:** a doorway on the spanning tree has no door or an *open* door; only extra
   doorways and the front door may hold *closed* doors. So every room is reachable from every
   other even when closed doors are walls. An open door stands 90° into a room deep enough for it
   where its panel meets no other door and cuts no way to a doorway (else the doorway has none).
3. **Windows** are set into exterior walls (not in closets), the wall cut around them.
4. **Furniture.** Per room, the type's anchors (bed, nightstands beside it, …) and then random
   extras drawn by weight; the expected number of extras is ``object_density × area ×
   extras_per_m2``. A placement is kept only if its box (grown by :attr:`HouseConfig.clearance_m`)
   meets no other object, no doorway's clear zone (1 m deep, doorway width + 0.2 m wide, full
   height) and no wall item's view zone (0.5 m in front of a picture, window …), and — unless it
   stands on a support — only if the room's free space for an agent of
   :attr:`HouseConfig.agent_radius_m` plus one raster cell (every part below 1.5 m blocks, as in
   :meth:`House.obstacle_footprints`) stays one 4-connected region through every doorway. Small
   objects stand on a support's top (their ``position`` z equals the support's ``bbox_max`` z).

**Dense houses** (:meth:`HouseConfig.hm3d`, the ``embedded-hm3d`` suite) switch on fields whose
defaults keep the generator above unchanged (same seed, byte-identical house): 8–20 rooms, an
open-plan kitchen, dining and living room (shared walls left out: :attr:`DoorwaySpec.is_open_plan`;
each room keeps its own floor and polygon), L-shaped rooms (6-corner :attr:`RoomSpec.polygon_xy`,
made by two neighbours trading a corner block), long corridors, the catalogue's long tail with
dense anchors (shelving units, console tables …) and clutter on every support surface — tops,
sink strips, a bed, a sofa seat, shelf levels (:func:`~obsgraph.envs.embedded.catalog.support_surfaces`;
an object's ``position`` z is then that surface's height, which for a shelf level lies inside its
support) — and occluders: a kitchen island, a free-standing sofa, doors ajar. Windows' frames and
sills are hard boxes there: nothing reaches into them.

Conventions: metres, z up, floor at z = 0. An object's ``position`` is the centre of the bottom
face of its nominal body; its local frame is that of :mod:`obsgraph.envs.embedded.catalog`
(local +x is its front) turned by ``yaw_quarter_turns × 90°`` counter-clockwise about z, so every
box stays axis-aligned. Instance ids: objects ``1..N`` in generation order, then walls, door
frames, floors (one per room) and the ceiling.

>>> house = generate_house(3)
>>> 4 <= len(house.rooms) <= 10
True
>>> House.from_json(house.to_json()) == house
True
"""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, ValidationError
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree

from obsgraph.core.checks import check_fraction, check_int, check_real, is_integer
from obsgraph.core.config import config_from_dict, config_to_dict
from obsgraph.core.errors import ConfigError, FormatError, NodeNotFound
from obsgraph.core.geometry import Pose
from obsgraph.core.vocabulary import room_names
from obsgraph.envs.embedded.catalog import (
    CATEGORIES,
    ROOM_TYPES,
    AnchorSpec,
    BackgroundKind,
    CategorySpec,
    PartBox,
    Placement,
    Relation,
    RoomTypeSpec,
    Shape,
    build_ajar_door,
    build_parts,
    dense_anchors,
    get_category,
    get_room_type,
    has_category,
    has_room_type,
    support_surfaces,
)
from obsgraph.envs.embedded.scene import SceneBox

__all__ = [
    "HOUSE_FORMAT",
    "HOUSE_VERSION",
    "HOUSE_PRESETS",
    "OPEN_PLAN_MIN_WALL_M",
    "CORRIDOR_SPEC",
    "HouseConfig",
    "RoomSpec",
    "ObjectAttributes",
    "ObjectSpec",
    "DoorwaySpec",
    "BackgroundSpec",
    "GroundTruthObject",
    "GroundTruthRoom",
    "GroundTruthBackground",
    "GroundTruthTable",
    "House",
    "generate_house",
]

#: The ``format`` field of a house document.
HOUSE_FORMAT = "obsgraph-house"
#: The ``version`` field of a house document this code reads and writes.
HOUSE_VERSION = 1

Vec3 = tuple[float, float, float]
RectXY = tuple[float, float, float, float]


@dataclass(frozen=True, slots=True)
class HouseConfig:
    """Knobs of :func:`generate_house`.

    Attributes:
        n_rooms: number of rooms; None draws it uniformly from ``n_rooms_range`` with the seed.
        n_rooms_range: ``(low, high)`` inclusive range for a random room count.
        object_density: scales the expected number of random extras per room. 1.0 gives about
            10 objects per room (~100 per house); ``n_rooms=14, object_density=5`` gives ~300 and
            ``n_rooms=40, object_density=8`` ~900 (rooms fill up: the count saturates).
        room_area_scale: scales every room type's target area range.
        wall_height_m: wall (and ceiling) height.
        wall_thickness_m: wall thickness, 0.1–0.15 m.
        doorway_width_m: width of a doorway's wall gap (its frame takes 5 cm on each side).
        doorway_height_m: height of a doorway (the lintel spans from here to the ceiling).
        door_probability: chance that a doorway gets a door.
        extra_doorway_probability: chance that two adjacent public rooms not joined by the
            spanning tree get an extra doorway.
        extra_door_closed_probability: chance that a door on an extra doorway is closed.
        front_door: whether the house gets a closed front door to the outside.
        clearance_m: free space kept around floor objects.
        doorway_clear_depth_m: depth of the furniture-free zone in front of each doorway.
        agent_radius_m: radius of the agent whose free space must stay connected in each room.
        anchor_attempts: random candidates tried per anchor object before giving up on it.
        extra_attempts: random candidates tried per random extra before giving up on its category
            in that room.
        layout_attempts: seeded room orderings tried by the layout.
        open_plan: join the kitchen, the dining room and the living room into one open-plan
            region: the layout keeps them together, and where two of them share at least
            :data:`OPEN_PLAN_MIN_WALL_M` of wall that wall is left out (an opening the whole
            shared length less half a wall thickness and 3 cm at each end, no door, no frame; a
            :class:`DoorwaySpec` with ``frame_id`` None). Each keeps its own floor and polygon.
            A house of 5 or more rooms then always has a dining room.
        l_shape_probability: chance that two neighbouring rooms aligned at one end of their
            shared wall trade a corner block, so that both become L-shaped (6-corner polygons);
            never hallways, closets, bathrooms or two open-plan rooms.
        long_corridors: hallways are long corridors (:data:`CORRIDOR_SPEC`: 7–14 m², 3.5–9 times
            as long as wide) and a house of 14 or more rooms gets a second one.
        long_tail: furnish with the dense catalogue: each room type's
            :data:`~obsgraph.envs.embedded.catalog.DENSE_ANCHORS` after its anchors, and the
            categories' ``dense_room_weights``, ``dense_supports`` and ``dense_max_per_room``
            (the long-tail categories exist only there). Small things then stand on any of a
            support's :func:`~obsgraph.envs.embedded.catalog.support_surfaces` (shelf levels
            included), not only on its top.
        clutter_per_m2: after the extras, the expected number of small things put on each support
            surface per m² of it (Poisson), drawn from the categories that may stand there by their
            dense room weights; 0 puts none. Needs ``long_tail``.
        kitchen_island_probability: chance that a kitchen gets a free-standing kitchen island
            (an occluder) with stools in front of it.
        floating_sofa_probability: chance that a living room's sofa stands free in the room, its
            back to the open-plan neighbour when there is one (the sofa back occludes).
        half_open_door_probability: chance that an open door stands ajar, 60° open
            (:func:`~obsgraph.envs.embedded.catalog.build_ajar_door`) rather than fully open,
            where the room stays walkable past it.
    """

    n_rooms: int | None = None
    n_rooms_range: tuple[int, int] = (4, 10)
    object_density: float = 1.0
    room_area_scale: float = 1.0
    wall_height_m: float = 2.7
    wall_thickness_m: float = 0.12
    doorway_width_m: float = 0.95
    doorway_height_m: float = 2.1
    door_probability: float = 0.6
    extra_doorway_probability: float = 0.35
    extra_door_closed_probability: float = 0.6
    front_door: bool = True
    clearance_m: float = 0.05
    doorway_clear_depth_m: float = 1.0
    agent_radius_m: float = 0.2
    anchor_attempts: int = 30
    extra_attempts: int = 10
    layout_attempts: int = 40
    open_plan: bool = False
    l_shape_probability: float = 0.0
    long_corridors: bool = False
    long_tail: bool = False
    clutter_per_m2: float = 0.0
    kitchen_island_probability: float = 0.0
    floating_sofa_probability: float = 0.0
    half_open_door_probability: float = 0.0

    @classmethod
    def hm3d(cls) -> HouseConfig:
        """The dense preset of the ``embedded-hm3d`` suite: houses as full as the scans of HM3D-Semantics.

        8–20 rooms (HM3DSem: about 14 a scene); an open-plan kitchen, dining and living room;
        L-shaped rooms and long corridors; the long-tail catalogue with clutter on and in the
        furniture, for about 25–60 objects a room (HM3DSem: about 46; ScanNet and Matterport3D
        about 24–25); a kitchen island, free-standing sofas and doors ajar as occluders. See
        ``benchmarks/house_stats.py`` for the measured figures.
        """
        return cls(
            n_rooms_range=(8, 20),
            object_density=2.0,
            room_area_scale=1.15,
            open_plan=True,
            l_shape_probability=0.35,
            long_corridors=True,
            long_tail=True,
            clutter_per_m2=20.0,
            kitchen_island_probability=0.75,
            floating_sofa_probability=0.6,
            half_open_door_probability=0.4,
        )

    @classmethod
    def preset(cls, name: str) -> HouseConfig:
        """The configuration of a preset named in :data:`HOUSE_PRESETS` (``"default"`` or ``"hm3d"``).

        Raises:
            ConfigError: an unknown name.
        """
        if name == "default":
            return cls()
        if name == "hm3d":
            return cls.hm3d()
        raise ConfigError(f"unknown house preset {name!r}; known: {list(HOUSE_PRESETS)}")

    @property
    def is_dense(self) -> bool:
        """Whether any of the dense-house switches (open plan … doors ajar) is on."""
        return any(getattr(self, name) != default for name, default in _DENSE_DEFAULTS.items())

    def __post_init__(self) -> None:
        lo, hi = self.n_rooms_range
        if not 1 <= lo <= hi <= 40:
            raise ConfigError(f"n_rooms_range must satisfy 1 <= low <= high <= 40, got {self.n_rooms_range}")
        check_int("HouseConfig", "n_rooms", self.n_rooms, at_least=1, at_most=40, or_none=True)
        check_real("HouseConfig", "object_density", self.object_density, low=0, high=50)
        check_real("HouseConfig", "room_area_scale", self.room_area_scale, low=0.5, high=3)
        check_real("HouseConfig", "wall_thickness_m", self.wall_thickness_m, low=0.1, high=0.15)
        check_real("HouseConfig", "doorway_width_m", self.doorway_width_m, low=0.8, high=1.2)
        if not 1.9 <= self.doorway_height_m <= self.wall_height_m - 0.2:
            raise ConfigError(
                f"doorway_height_m must be in [1.9, wall_height_m - 0.2], got {self.doorway_height_m} "
                f"with wall_height_m={self.wall_height_m}"
            )
        for name in (
            "door_probability",
            "extra_doorway_probability",
            "extra_door_closed_probability",
            "l_shape_probability",
            "kitchen_island_probability",
            "floating_sofa_probability",
            "half_open_door_probability",
        ):
            check_fraction("HouseConfig", name, getattr(self, name))
        check_real("HouseConfig", "clearance_m", self.clearance_m, low=0, high=0.5)
        check_real("HouseConfig", "agent_radius_m", self.agent_radius_m, low=0.1, high=0.4)
        check_real("HouseConfig", "doorway_clear_depth_m", self.doorway_clear_depth_m, low=0.9, high=2)
        for name in ("anchor_attempts", "extra_attempts", "layout_attempts"):
            check_int("HouseConfig", name, getattr(self, name), at_least=1)
        check_real("HouseConfig", "clutter_per_m2", self.clutter_per_m2, low=0, high=40)
        if self.clutter_per_m2 > 0.0 and not self.long_tail:
            raise ConfigError("clutter_per_m2 > 0 needs long_tail=True (clutter is drawn from the dense catalogue)")


#: The preset names of :meth:`HouseConfig.preset`.
HOUSE_PRESETS: tuple[str, ...] = ("default", "hm3d")
#: The dense-house fields of :class:`HouseConfig` with the defaults that keep the first generator;
#: a house document leaves them out while they keep these values, so a default house's document
#: is byte-identical to one written before they existed.
_DENSE_DEFAULTS: Mapping[str, Any] = MappingProxyType(
    {
        "open_plan": False,
        "l_shape_probability": 0.0,
        "long_corridors": False,
        "long_tail": False,
        "clutter_per_m2": 0.0,
        "kitchen_island_probability": 0.0,
        "floating_sofa_probability": 0.0,
        "half_open_door_probability": 0.0,
    }
)


# --------------------------------------------------------------------------------------------
# Records.


@dataclass(frozen=True, slots=True)
class RoomSpec:
    """One room: a rectangle, or a rectilinear polygon (an L-shaped room of a dense house).

    Attributes:
        index: position in :attr:`House.rooms`.
        room_type: a catalogue room type (``"bedroom"``).
        name: unique display name: the type, numbered when the house has several
            (``"bedroom 2"``, west to east: :func:`obsgraph.core.vocabulary.room_names`).
        polygon_xy: the corners ``(x, y)`` counter-clockwise from the lowest (then leftmost) one,
            on the wall centre lines (metres, world frame): 4 for a rectangle (from its min
            corner), 6 or more for an L-shaped room. Every edge runs along x or y.
        floor_z: floor height (0).
        height_m: floor-to-ceiling height.
    """

    index: int
    room_type: str
    name: str
    polygon_xy: tuple[tuple[float, float], ...]
    floor_z: float = 0.0
    height_m: float = 2.7

    def __post_init__(self) -> None:
        n = len(self.polygon_xy)
        if n < 4 or n % 2:
            raise FormatError(f"room {self.name!r}: a room polygon has 4 or more corners, an even number, got {n}")
        if n > 4:
            for i in range(n):
                (ax, ay), (bx, by) = self.polygon_xy[i], self.polygon_xy[(i + 1) % n]
                if (ax == bx) == (ay == by):
                    raise FormatError(f"room {self.name!r}: polygon edges must alternate along x and y")
            if _polygon_area(self.polygon_xy) <= 0.0:
                raise FormatError(f"room {self.name!r}: the polygon must run counter-clockwise")

    @property
    def polygon_array(self) -> NDArray[np.float64]:
        """The polygon as an ``(N, 2)`` float64 array (N = 4 for a rectangle)."""
        return np.array(self.polygon_xy, dtype=np.float64)

    @property
    def is_rectangle(self) -> bool:
        """Whether the room is a rectangle (4 corners)."""
        return len(self.polygon_xy) == 4

    @property
    def pieces_xy(self) -> tuple[RectXY, ...]:
        """The room as disjoint rectangles ``(xmin, ymin, xmax, ymax)`` (one for a rectangle; an
        L-shaped room has two), in vertical slabs from west to east."""
        if self.is_rectangle:
            (x0, y0), (x1, y1) = self.min_xy, self.max_xy
            return ((x0, y0, x1, y1),)
        return _polygon_pieces(self.polygon_xy)

    @property
    def min_xy(self) -> tuple[float, float]:
        """Smallest corner ``(x, y)`` of its bounding box."""
        return (min(p[0] for p in self.polygon_xy), min(p[1] for p in self.polygon_xy))

    @property
    def max_xy(self) -> tuple[float, float]:
        """Largest corner ``(x, y)`` of its bounding box."""
        return (max(p[0] for p in self.polygon_xy), max(p[1] for p in self.polygon_xy))

    @property
    def centre_xy(self) -> tuple[float, float]:
        """Centre of the rectangle; for an L-shaped room the centre of its largest piece (a point
        inside the room)."""
        if self.is_rectangle:
            (x0, y0), (x1, y1) = self.min_xy, self.max_xy
        else:
            x0, y0, x1, y1 = max(self.pieces_xy, key=lambda r: (r[2] - r[0]) * (r[3] - r[1]))
        return ((x0 + x1) / 2.0, (y0 + y1) / 2.0)

    @property
    def interior_point_xy(self) -> tuple[float, float]:
        """A point well inside the room: the mean of a rectangle's corners (its centre, computed as
        the environment and the tour always have), else :attr:`centre_xy`."""
        if self.is_rectangle:
            mean = np.asarray(self.polygon_xy, dtype=np.float64).mean(axis=0)
            return (float(mean[0]), float(mean[1]))
        return self.centre_xy

    @property
    def area_m2(self) -> float:
        """Area between the wall centre lines (metres²)."""
        if self.is_rectangle:
            (x0, y0), (x1, y1) = self.min_xy, self.max_xy
            return (x1 - x0) * (y1 - y0)
        return _polygon_area(self.polygon_xy)

    def contains(self, xy: ArrayLike) -> NDArray[np.bool_]:
        """Whether each ``(..., 2)`` world point lies in the room (edges included)."""
        p = np.asarray(xy, dtype=np.float64)
        if self.is_rectangle:
            (x0, y0), (x1, y1) = self.min_xy, self.max_xy
            return (p[..., 0] >= x0) & (p[..., 0] <= x1) & (p[..., 1] >= y0) & (p[..., 1] <= y1)
        inside = np.zeros(p.shape[:-1], dtype=bool)
        for x0, y0, x1, y1 in self.pieces_xy:
            inside |= (p[..., 0] >= x0) & (p[..., 0] <= x1) & (p[..., 1] >= y0) & (p[..., 1] <= y1)
        return inside


def _polygon_area(polygon: tuple[tuple[float, float], ...]) -> float:
    """Signed area of a polygon (shoelace; positive counter-clockwise)."""
    total = 0.0
    for i in range(len(polygon)):
        (ax, ay), (bx, by) = polygon[i], polygon[(i + 1) % len(polygon)]
        total += ax * by - bx * ay
    return total / 2.0


def _polygon_pieces(polygon: tuple[tuple[float, float], ...]) -> tuple[RectXY, ...]:
    """A rectilinear polygon as disjoint rectangles: vertical slabs between its corners' x values,
    neighbouring slabs with the same y intervals merged."""
    xs = sorted({p[0] for p in polygon})
    n = len(polygon)
    horizontal = [(polygon[i], polygon[(i + 1) % n]) for i in range(n) if polygon[i][1] == polygon[(i + 1) % n][1]]
    slabs: list[tuple[float, float, tuple[float, ...]]] = []
    for a, b in zip(xs, xs[1:]):
        mid = (a + b) / 2.0
        ys = sorted(e[0][1] for e in horizontal if min(e[0][0], e[1][0]) < mid < max(e[0][0], e[1][0]))
        if slabs and slabs[-1][2] == tuple(ys) and slabs[-1][1] == a:
            slabs[-1] = (slabs[-1][0], b, slabs[-1][2])
        else:
            slabs.append((a, b, tuple(ys)))
    return tuple((a, ys[k], b, ys[k + 1]) for a, b, ys in slabs for k in range(0, len(ys) - 1, 2))


@dataclass(frozen=True, slots=True)
class ObjectAttributes:
    """What can be seen of an object besides its category.

    Attributes:
        colour: a named colour (:data:`~obsgraph.envs.embedded.catalog.COLOURS`) of its main parts.
        state: its state (``"open"``, ``"on"``, ``"up"`` …) or None for categories without states.
    """

    colour: str
    state: str | None = None


@dataclass(frozen=True, slots=True)
class ObjectSpec:
    """One object instance.

    Attributes:
        instance_id: id in the renderers' instance buffers (> 0, shared by all its parts).
        category: catalogue category name.
        room_index: the room it is in.
        attributes: colour and state.
        position: world ``(x, y, z)`` of the centre of the bottom face of its nominal body.
        yaw_quarter_turns: yaw in multiples of 90° counter-clockwise (0–3); 0 = front along +x.
        bbox_min: world axis-aligned box of all parts, smallest corner.
        bbox_max: world axis-aligned box of all parts, largest corner.
        parts: its boxes in the world frame.
        support_id: instance id of the object it stands on, or None.
    """

    instance_id: int
    category: str
    room_index: int
    attributes: ObjectAttributes
    position: Vec3
    yaw_quarter_turns: int
    bbox_min: Vec3
    bbox_max: Vec3
    parts: tuple[SceneBox, ...]
    support_id: int | None = None

    def __post_init__(self) -> None:
        if not self.parts or any(p.instance_id != self.instance_id for p in self.parts):
            raise FormatError(f"object {self.instance_id}: needs parts, all with its instance id")
        if self.yaw_quarter_turns not in (0, 1, 2, 3):
            raise FormatError(f"object {self.instance_id}: yaw_quarter_turns must be 0-3, got {self.yaw_quarter_turns}")

    @property
    def yaw(self) -> float:
        """Yaw in radians, counter-clockwise from +x."""
        return self.yaw_quarter_turns * math.pi / 2.0

    @property
    def world_T_object(self) -> Pose:
        """The object's pose: its local frame (origin at :attr:`position`) to the world."""
        c, s = _COS_SIN[self.yaw_quarter_turns]
        return Pose.from_rt([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], self.position)

    @property
    def footprint_xy(self) -> RectXY:
        """``(xmin, ymin, xmax, ymax)`` of its bounding box."""
        return (self.bbox_min[0], self.bbox_min[1], self.bbox_max[0], self.bbox_max[1])


@dataclass(frozen=True, slots=True)
class DoorwaySpec:
    """One opening in a wall between two rooms (or a room and the outside).

    Attributes:
        index: position in :attr:`House.doorways`.
        center_xy: world centre of the opening, on the wall centre line.
        wall_axis: the direction the wall runs, ``"x"`` or ``"y"``.
        width_m: width of the wall gap.
        height_m: height of the opening.
        room_a: one room.
        room_b: the other room, or None for the outside (front door).
        on_spanning_tree: whether it is on the spanning tree that connects all rooms (such a
            doorway never holds a closed door).
        door_id: instance id of its door object, or None when it has no door.
        frame_id: instance id of its door frame (lintel and jambs), or None for an open-plan
            opening (:attr:`HouseConfig.open_plan`: the shared wall left out, full height, no
            frame, no door).
    """

    index: int
    center_xy: tuple[float, float]
    wall_axis: Literal["x", "y"]
    width_m: float
    height_m: float
    room_a: int
    room_b: int | None
    on_spanning_tree: bool
    door_id: int | None
    frame_id: int | None

    @property
    def has_door(self) -> bool:
        """Whether a door hangs in it."""
        return self.door_id is not None

    @property
    def is_open_plan(self) -> bool:
        """Whether it is an open-plan opening (no frame: the wall between two rooms left out)."""
        return self.frame_id is None


@dataclass(frozen=True, slots=True)
class BackgroundSpec:
    """A structural part with its own instance id: a wall run, a door frame, a floor, the ceiling.

    Attributes:
        instance_id: id in the renderers' instance buffers.
        kind: wall, floor, ceiling or door frame.
        room_index: the room of a floor; None otherwise.
        parts: its boxes in the world frame.
    """

    instance_id: int
    kind: BackgroundKind
    room_index: int | None
    parts: tuple[SceneBox, ...]

    def __post_init__(self) -> None:
        if not self.parts or any(p.instance_id != self.instance_id for p in self.parts):
            raise FormatError(f"background {self.instance_id}: needs parts, all with its instance id")


@dataclass(frozen=True, slots=True)
class GroundTruthObject:
    """One row of the object table.

    Attributes:
        instance_id: the object's instance id.
        category: its category.
        colour: its colour name.
        state: its state or None.
        room_index: its room.
        room_name: its room's name.
        position: world bottom-centre ``(x, y, z)`` (see :class:`ObjectSpec`).
        yaw: yaw in radians (a multiple of π/2).
        bbox_min: world box, smallest corner.
        bbox_max: world box, largest corner.
        support_id: the object it stands on, or None.
    """

    instance_id: int
    category: str
    colour: str
    state: str | None
    room_index: int
    room_name: str
    position: Vec3
    yaw: float
    bbox_min: Vec3
    bbox_max: Vec3
    support_id: int | None


@dataclass(frozen=True, slots=True)
class GroundTruthRoom:
    """One row of the room table: index, type, name and polygon (see :class:`RoomSpec`)."""

    index: int
    room_type: str
    name: str
    polygon_xy: tuple[tuple[float, float], ...]


@dataclass(frozen=True, slots=True)
class GroundTruthBackground:
    """One background instance id with its kind (``"wall"``, ``"floor"``, ``"ceiling"``, ``"door frame"``)."""

    instance_id: int
    kind: str
    room_index: int | None


class _GroundTruthDocument(BaseModel):
    model_config = ConfigDict(extra="forbid")
    format: Literal["obsgraph-house-ground-truth"]
    version: Literal[1]
    house_seed: int
    objects: tuple[GroundTruthObject, ...]
    rooms: tuple[GroundTruthRoom, ...]
    background: tuple[GroundTruthBackground, ...]


@dataclass(frozen=True, slots=True)
class GroundTruthTable:
    """Everything a benchmark may know about a house, without geometry.

    Attributes:
        house_seed: the seed of the house.
        objects: every object.
        rooms: every room.
        background: every background instance id.
    """

    house_seed: int
    objects: tuple[GroundTruthObject, ...]
    rooms: tuple[GroundTruthRoom, ...]
    background: tuple[GroundTruthBackground, ...]

    def find_object(self, instance_id: int) -> GroundTruthObject | None:
        """The row of ``instance_id``, or None."""
        return next((o for o in self.objects if o.instance_id == instance_id), None)

    def to_json_dict(self) -> dict[str, Any]:
        """A JSON-ready dict ``{"format": "obsgraph-house-ground-truth", "version": 1, ...}``."""
        return {"format": "obsgraph-house-ground-truth", "version": 1, **_plain(asdict(self))}

    @classmethod
    def from_json_dict(cls, data: Mapping[str, Any]) -> GroundTruthTable:
        """Parse :meth:`to_json_dict` output; raises :class:`FormatError` on bad input."""
        _check_header(data, "obsgraph-house-ground-truth", 1)
        try:
            doc = _GroundTruthDocument.model_validate(dict(data))
        except ValidationError as exc:
            raise FormatError(f"not a valid house ground-truth table: {exc}") from exc
        return cls(doc.house_seed, doc.objects, doc.rooms, doc.background)


class _HouseDocument(BaseModel):
    model_config = ConfigDict(extra="forbid")
    format: Literal["obsgraph-house"]
    version: Literal[1]
    seed: int
    config: dict[str, Any]
    rooms: tuple[RoomSpec, ...]
    doorways: tuple[DoorwaySpec, ...]
    objects: tuple[ObjectSpec, ...]
    background: tuple[BackgroundSpec, ...]


@dataclass(frozen=True, slots=True)
class House:
    """A generated house: rooms, doorways, objects and background, all read-only.

    Two houses compare equal iff all their records are equal (exact floats).

    Attributes:
        seed: the generator seed.
        config: the generator configuration.
        rooms: rooms by index.
        doorways: doorways by index.
        objects: every object, by increasing instance id.
        background: walls, door frames, floors and the ceiling.
    """

    seed: int
    config: HouseConfig
    rooms: tuple[RoomSpec, ...]
    doorways: tuple[DoorwaySpec, ...]
    objects: tuple[ObjectSpec, ...]
    background: tuple[BackgroundSpec, ...]
    _objects_by_id: Mapping[int, ObjectSpec] = field(init=False, repr=False, compare=False)
    _labels: Mapping[int, str] = field(init=False, repr=False, compare=False)
    _bounds_xy: RectXY = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if [r.index for r in self.rooms] != list(range(len(self.rooms))) or not self.rooms:
            raise FormatError("rooms must be listed by index 0..n-1")
        unknown_types = sorted({r.room_type for r in self.rooms if not has_room_type(r.room_type)})
        if unknown_types:
            raise FormatError(f"unknown room types {unknown_types}")
        if [d.index for d in self.doorways] != list(range(len(self.doorways))):
            raise FormatError("doorways must be listed by index 0..n-1")
        labels: dict[int, str] = {}
        for o in self.objects:
            if not has_category(o.category):
                raise FormatError(f"object {o.instance_id}: unknown category {o.category!r}")
            if not 0 <= o.room_index < len(self.rooms):
                raise FormatError(f"object {o.instance_id}: room_index {o.room_index} out of range")
            labels[o.instance_id] = o.category
        for b in self.background:
            labels[b.instance_id] = b.kind.value
        if len(labels) != len(self.objects) + len(self.background):
            raise FormatError("instance ids must be unique across objects and background")
        by_id = {o.instance_id: o for o in self.objects}
        for o in self.objects:
            if o.support_id is not None and o.support_id not in by_id:
                raise FormatError(f"object {o.instance_id}: support {o.support_id} is not an object")
        for d in self.doorways:
            rooms_ok = 0 <= d.room_a < len(self.rooms) and (d.room_b is None or 0 <= d.room_b < len(self.rooms))
            door_ok = d.door_id is None or (d.door_id in by_id and by_id[d.door_id].category == "door")
            frame_ok = (
                labels.get(d.frame_id) == BackgroundKind.DOOR_FRAME.value
                if d.frame_id is not None
                else d.door_id is None and d.room_b is not None
            )
            if not rooms_ok or not door_ok or not frame_ok:
                raise FormatError(f"doorway {d.index}: bad rooms, door or frame id")
        object.__setattr__(self, "_objects_by_id", MappingProxyType(by_id))
        object.__setattr__(self, "_labels", MappingProxyType(labels))
        lows = [p.min_corner for b in self.background for p in b.parts] + [o.bbox_min for o in self.objects]
        highs = [p.max_corner for b in self.background for p in b.parts] + [o.bbox_max for o in self.objects]
        object.__setattr__(
            self,
            "_bounds_xy",
            (min(c[0] for c in lows), min(c[1] for c in lows), max(c[0] for c in highs), max(c[1] for c in highs)),
        )

    # Lookups ---------------------------------------------------------------------------------

    def find_object(self, instance_id: int) -> ObjectSpec | None:
        """The object with ``instance_id``, or None (also for background ids)."""
        return self._objects_by_id.get(instance_id)

    def get_object(self, instance_id: int) -> ObjectSpec:
        """The object with ``instance_id``; raises :class:`NodeNotFound` when there is none."""
        found = self._objects_by_id.get(instance_id)
        if found is None:
            raise NodeNotFound(f"no object with instance id {instance_id} in house {self.seed}")
        return found

    def objects_in_room(self, room_index: int) -> tuple[ObjectSpec, ...]:
        """The objects of room ``room_index``, by instance id."""
        return tuple(o for o in self.objects if o.room_index == room_index)

    def room_at(self, xy: ArrayLike) -> RoomSpec | None:
        """The room whose polygon contains world point ``(x, y)`` (the first on a shared wall line)."""
        p = np.asarray(xy, dtype=np.float64)
        if p.shape != (2,):
            raise FormatError(f"room_at takes one (x, y) point, got shape {p.shape}")
        return next((r for r in self.rooms if bool(r.contains(p))), None)

    def label_of(self, instance_id: int) -> str:
        """The perception label of an instance id: its category, or its background kind."""
        try:
            return self._labels[instance_id]
        except KeyError:
            raise NodeNotFound(f"no instance id {instance_id} in house {self.seed}") from None

    @property
    def instance_labels(self) -> Mapping[int, str]:
        """Read-only map of every instance id to its label (categories and background kinds)."""
        return self._labels

    @property
    def walls(self) -> tuple[BackgroundSpec, ...]:
        """The wall runs (each a straight wall with its doorway and window openings cut out)."""
        return tuple(b for b in self.background if b.kind is BackgroundKind.WALL)

    @property
    def bounds_xy(self) -> RectXY:
        """``(xmin, ymin, xmax, ymax)`` of every box of the house (walls, window frames included)."""
        return self._bounds_xy

    # Geometry --------------------------------------------------------------------------------

    def boxes(self, include_ceiling: bool = True) -> list[SceneBox]:
        """Every box of the house (objects, walls, door frames, floors, optionally the ceiling)."""
        out = [p for o in self.objects for p in o.parts]
        for b in self.background:
            if include_ceiling or b.kind is not BackgroundKind.CEILING:
                out.extend(b.parts)
        return out

    def obstacle_footprints(self, max_bottom_z_m: float = 1.5) -> list[RectXY]:
        """``(xmin, ymin, xmax, ymax)`` of every box that blocks walking.

        That is every wall and door-frame box and every part of a floor-standing object whose
        bottom is below ``max_bottom_z_m`` (door panels open or closed included, rugs excluded;
        objects on supports lie inside their support's footprint and are skipped).
        """
        boxes = [
            p for b in self.background if b.kind in (BackgroundKind.WALL, BackgroundKind.DOOR_FRAME) for p in b.parts
        ]
        boxes += [
            p for o in self.objects if o.support_id is None and get_category(o.category).blocks_walking for p in o.parts
        ]
        out = []
        for p in boxes:
            (x0, y0, z0), (x1, y1, _) = p.min_corner, p.max_corner
            if z0 < max_bottom_z_m:
                out.append((x0, y0, x1, y1))
        return out

    # Tables and documents --------------------------------------------------------------------

    def ground_truth(self) -> GroundTruthTable:
        """The ground-truth table of every object, room and background id."""
        objects = tuple(
            GroundTruthObject(
                o.instance_id,
                o.category,
                o.attributes.colour,
                o.attributes.state,
                o.room_index,
                self.rooms[o.room_index].name,
                o.position,
                o.yaw,
                o.bbox_min,
                o.bbox_max,
                o.support_id,
            )
            for o in self.objects
        )
        rooms = tuple(GroundTruthRoom(r.index, r.room_type, r.name, r.polygon_xy) for r in self.rooms)
        background = tuple(GroundTruthBackground(b.instance_id, b.kind.value, b.room_index) for b in self.background)
        return GroundTruthTable(self.seed, objects, rooms, background)

    def to_json_dict(self) -> dict[str, Any]:
        """The house as a JSON-ready dict ``{"format": "obsgraph-house", "version": 1, ...}``."""
        return {
            "format": HOUSE_FORMAT,
            "version": HOUSE_VERSION,
            "seed": self.seed,
            "config": _config_document(self.config),
            "rooms": [_plain(asdict(r)) for r in self.rooms],
            "doorways": [_plain(asdict(d)) for d in self.doorways],
            "objects": [_plain(asdict(o)) for o in self.objects],
            "background": [_plain(asdict(b)) for b in self.background],
        }

    @classmethod
    def from_json_dict(cls, data: Mapping[str, Any]) -> House:
        """Parse :meth:`to_json_dict` output; raises :class:`FormatError` on bad input."""
        _check_header(data, HOUSE_FORMAT, HOUSE_VERSION)
        try:
            doc = _HouseDocument.model_validate(dict(data))
            config = config_from_dict(HouseConfig, doc.config)
        except (ValidationError, ConfigError) as exc:
            raise FormatError(f"not a valid house document: {exc}") from exc
        return cls(doc.seed, config, doc.rooms, doc.doorways, doc.objects, doc.background)

    def to_json(self, indent: int | None = None) -> str:
        """The house document as JSON text (deterministic: same house, same text)."""
        return json.dumps(self.to_json_dict(), indent=indent)

    @classmethod
    def from_json(cls, text: str) -> House:
        """Parse :meth:`to_json` output; raises :class:`FormatError` on bad input."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise FormatError(f"a house document must be JSON: {exc}") from exc
        if not isinstance(data, dict):
            raise FormatError(f"a house document is a JSON object, got {type(data).__name__}")
        return cls.from_json_dict(data)

    def save(self, path: str | Path) -> None:
        """Write the house document to ``path`` (JSON)."""
        Path(path).write_text(self.to_json())

    @classmethod
    def load(cls, path: str | Path) -> House:
        """Read a house document written by :meth:`save`; raises :class:`FormatError`."""
        try:
            text = Path(path).read_text()
        except OSError as exc:
            raise FormatError(f"cannot read house document {path}: {exc}") from exc
        return cls.from_json(text)


def _config_document(config: HouseConfig) -> dict[str, Any]:
    """``config`` as document data, without the dense-house fields that keep their defaults."""
    data = config_to_dict(config)
    for name, default in _DENSE_DEFAULTS.items():
        if data[name] == default:
            del data[name]
    return data


def _check_header(data: Mapping[str, Any], fmt: str, version: int) -> None:
    if not isinstance(data, Mapping):
        raise FormatError(f"a {fmt} document is a JSON object, got {type(data).__name__}")
    if data.get("format") != fmt:
        raise FormatError(f"expected format {fmt!r}, got {data.get('format')!r}")
    if data.get("version") != version:
        raise FormatError(f"unsupported {fmt} version {data.get('version')!r} (this code reads version {version})")


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, BackgroundKind):
        return value.value
    return value


_COS_SIN = ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))


# --------------------------------------------------------------------------------------------
# Generation.

#: Gap between the back of a floor object and the wall face.
_WALL_GAP_M = 0.02
#: Depth of the zone in front of a wall item (picture, window …) kept free of things as tall.
_WALL_ZONE_M = 0.5
#: Things in front of a window may rise this far above its sill (a faucet, a low cabinet).
_WINDOW_SILL_ALLOWANCE_M = 0.3
#: Room left around free-standing furniture (for chairs, for walking) while attempts are young.
_FREE_STANDING_MARGIN_M = 0.6
#: Clearance between small objects on a support.
_SMALL_CLEARANCE_M = 0.02
#: Width added on both sides of a doorway's clear zone.
_DOORWAY_ZONE_MARGIN_M = 0.1
#: Width of a door-frame jamb.
_JAMB_M = 0.05
#: How far a door ajar stands open (degrees from closed).
_AJAR_DEG = 60.0
#: Width and depth of the clear zone in front of the middle of an open-plan opening.
_OPEN_PLAN_PASSAGE_M = 1.2
_OPEN_PLAN_PASSAGE_DEPTH_M = 0.6
#: Cell size of the walkability raster.
_WALK_CELL_M = 0.05
#: Height below which a part of a floor object blocks walking.
_BLOCKING_Z_M = 1.5
#: Layout cost added when some room shares no wall long enough for a doorway.
_DISCONNECTED_COST = 1000.0
#: Layout cuts snap to this grid.
_LAYOUT_GRID_M = 0.1
_PUBLIC_ROOMS = ("living room", "dining room", "kitchen", "hallway", "office")
_PRIVATE_ROOMS = ("bedroom", "bathroom", "closet", "laundry room")
_REQUIRED_ROOMS = ("living room", "kitchen", "bathroom", "bedroom")
#: The rooms an open-plan house joins without walls.
_OPEN_PLAN_ROOMS = ("kitchen", "dining room", "living room")
#: A shared wall at least this long between two open-plan rooms is left out.
OPEN_PLAN_MIN_WALL_M = 1.5
#: Wall left at each end of an open-plan opening beyond the face of the wall it meets.
_OPEN_PLAN_STUB_M = 0.03
#: Layout cost per open-plan room that does not touch the others.
_OPEN_PLAN_APART_COST = 50.0
#: Chance that a layout attempt orders the open-plan rooms side by side.
_OPEN_PLAN_BLOCK_PROBABILITY = 0.7
#: The room types that may become L-shaped.
_L_SHAPE_ROOMS = ("living room", "kitchen", "dining room", "bedroom", "office", "garage", "laundry room")
#: The shortest leg of an L-shaped room (metres).
_L_LEG_MIN_M = 1.2
#: The hallway of ``HouseConfig.long_corridors``: a long corridor.
CORRIDOR_SPEC: RoomTypeSpec = replace(
    get_room_type("hallway"), area_m2=(7.0, 14.0), aspect=(3.5, 9.0), min_side_m=1.2, max_side_m=1.8
)
_WALL_COLOURS = ((0.93, 0.92, 0.88), (0.90, 0.90, 0.92), (0.94, 0.90, 0.82), (0.88, 0.91, 0.88))
_TRIM_RGB = (0.95, 0.94, 0.91)
_CEILING_RGB = (0.97, 0.97, 0.96)
_FORWARD = ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))
_LEFT = ((0.0, 1.0), (-1.0, 0.0), (0.0, -1.0), (1.0, 0.0))


def generate_house(seed: int, config: HouseConfig = HouseConfig()) -> House:
    """Generate the house of ``seed`` (deterministic: same seed and config, same house).

    Raises:
        ConfigError: ``seed`` is not a non-negative integer, or no layout connects the rooms.
    """
    if not is_integer(seed) or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
    seed = int(seed)
    rng = np.random.default_rng(seed)
    n_rooms = (
        config.n_rooms
        if config.n_rooms is not None
        else int(rng.integers(config.n_rooms_range[0], config.n_rooms_range[1] + 1))
    )
    types = _choose_room_types(rng, n_rooms, config)
    rects = _layout(rng, types, config)
    polygons = [_rect_polygon(r) for r in rects]
    if config.l_shape_probability > 0.0:
        polygons = _trade_corners(rng, rects, types, config)
    open_pairs = _open_plan_pairs(polygons, types, config) if config.open_plan else frozenset()
    rooms = _name_rooms(types, polygons, config)
    plans = _plan_doorways(rng, polygons, types, open_pairs, config)
    builder = _HouseBuilder(rng, config, polygons, types, plans)
    return builder.build(seed, rooms)


def _uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    """A uniform draw in ``[lo, hi]``, for bounds the caller checked to be ordered up to rounding."""
    return lo + float(rng.random()) * max(0.0, hi - lo)


def _weighted_index(weights: tuple[float, ...] | list[float], u: float) -> int:
    """The index that uniform ``u`` in [0, 1) picks with probabilities proportional to ``weights``."""
    cumulative = np.cumsum(weights)
    return min(len(weights) - 1, int(np.searchsorted(cumulative, u * cumulative[-1], side="right")))


def _choose_room_types(rng: np.random.Generator, n_rooms: int, config: HouseConfig) -> list[str]:
    required = _REQUIRED_ROOMS + (("dining room",) if config.open_plan and n_rooms >= 5 else ())
    types = list(required[:n_rooms])
    if n_rooms >= 6:
        types.append("hallway")
    if config.long_corridors and n_rooms >= 14:
        types.append("hallway")
    counts = Counter(types)
    optional = [r for r in ROOM_TYPES if r.house_weight > 0]
    while len(types) < n_rooms:
        available = [r for r in optional if counts[r.name] < r.max_per_house] or optional
        weights = np.array([r.house_weight for r in available])
        pick = available[int(rng.choice(len(available), p=weights / weights.sum()))]
        types.append(pick.name)
        counts[pick.name] += 1
    return types


def _name_rooms(types: list[str], polygons: list[Polygon], config: HouseConfig) -> tuple[RoomSpec, ...]:
    shapes = [RoomSpec(i, t, t, p, 0.0, config.wall_height_m) for i, (t, p) in enumerate(zip(types, polygons))]
    names = room_names(types, [r.centre_xy for r in shapes])
    return tuple(
        RoomSpec(r.index, r.room_type, name, r.polygon_xy, 0.0, config.wall_height_m) for r, name in zip(shapes, names)
    )


# Room shapes ----------------------------------------------------------------------------------

Polygon = tuple[tuple[float, float], ...]


def _rect_polygon(rect: RectXY) -> Polygon:
    """The 4 corners of a rectangle, counter-clockwise from its min corner."""
    x0, y0, x1, y1 = rect
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def _bbox(polygon: Polygon) -> RectXY:
    xs, ys = [p[0] for p in polygon], [p[1] for p in polygon]
    return (min(xs), min(ys), max(xs), max(ys))


@dataclass(frozen=True, slots=True)
class _Edge:
    """One edge of a room polygon: ``axis`` the direction it runs, ``line`` its other coordinate,
    ``[lo, hi]`` its extent, ``side`` its outward direction (0 south, 1 east, 2 north, 3 west)."""

    axis: Literal["x", "y"]
    line: float
    lo: float
    hi: float
    side: int


def _polygon_edges(polygon: Polygon) -> list[_Edge]:
    """The edges of a counter-clockwise rectilinear polygon, edge ``i`` from corner ``i`` to ``i + 1``
    (for a rectangle: south, east, north, west)."""
    edges = []
    n = len(polygon)
    for i in range(n):
        (ax, ay), (bx, by) = polygon[i], polygon[(i + 1) % n]
        if ay == by:
            edges.append(_Edge("x", ay, min(ax, bx), max(ax, bx), 0 if bx > ax else 2))
        else:
            edges.append(_Edge("y", ax, min(ay, by), max(ay, by), 1 if by > ay else 3))
    return edges


def _cells_polygon(add: list[RectXY], remove: Sequence[RectXY] = ()) -> Polygon:
    """The outline of the union of ``add`` less ``remove`` (rectangles on a common set of
    coordinates; one region without holes), counter-clockwise from its lowest, then leftmost
    corner, collinear corners dropped."""
    xs = sorted({v for r in (*add, *remove) for v in (r[0], r[2])})
    ys = sorted({v for r in (*add, *remove) for v in (r[1], r[3])})

    def covered(rects: Sequence[RectXY], x: float, y: float) -> bool:
        return any(r[0] < x < r[2] and r[1] < y < r[3] for r in rects)

    nx, ny = len(xs) - 1, len(ys) - 1
    inside = [
        [
            covered(add, (xs[i] + xs[i + 1]) / 2, (ys[j] + ys[j + 1]) / 2)
            and not covered(remove, (xs[i] + xs[i + 1]) / 2, (ys[j] + ys[j + 1]) / 2)
            for i in range(nx)
        ]
        for j in range(ny)
    ]

    def full(i: int, j: int) -> bool:
        return 0 <= i < nx and 0 <= j < ny and inside[j][i]

    following: dict[tuple[float, float], tuple[float, float]] = {}
    for j in range(ny):
        for i in range(nx):
            if not inside[j][i]:
                continue
            (a, b), (c, d) = (xs[i], ys[j]), (xs[i + 1], ys[j + 1])
            if not full(i, j - 1):
                following[(a, b)] = (c, b)
            if not full(i + 1, j):
                following[(c, b)] = (c, d)
            if not full(i, j + 1):
                following[(c, d)] = (a, d)
            if not full(i - 1, j):
                following[(a, d)] = (a, b)
    start = min(following, key=lambda q: (q[1], q[0]))
    points = [start]
    current = following[start]
    while current != start:
        points.append(current)
        current = following[current]
    if len(points) != len(following):
        raise ConfigError("a room shape must be one region without holes")
    out = []
    for k, q in enumerate(points):
        before, after = points[k - 1], points[(k + 1) % len(points)]
        if not (before[0] == q[0] == after[0] or before[1] == q[1] == after[1]):
            out.append((float(q[0]), float(q[1])))
    return tuple(out)


def _room_spec(room_type: str, config: HouseConfig) -> RoomTypeSpec:
    """The type's spec, a hallway turned into a long corridor when ``config.long_corridors``."""
    if room_type == "hallway" and config.long_corridors:
        return CORRIDOR_SPEC
    return get_room_type(room_type)


# Layout ---------------------------------------------------------------------------------------


def _snap(value: float) -> float:
    return round(round(value / _LAYOUT_GRID_M) * _LAYOUT_GRID_M, 6)


def _room_cost(rect: RectXY, spec: RoomTypeSpec) -> float:
    w, h = rect[2] - rect[0], rect[3] - rect[1]
    short, long = min(w, h), max(w, h)
    if short <= 0:
        return 1e6
    aspect = long / short
    return (
        max(0.0, aspect - spec.aspect[1])
        + max(0.0, spec.aspect[0] - aspect)
        + 4.0 * max(0.0, spec.min_side_m - short)
        + 4.0 * max(0.0, short - spec.max_side_m)
    )


def _group_cost(rect: RectXY, members: list[int], specs: list[RoomTypeSpec]) -> float:
    if len(members) == 1:
        return _room_cost(rect, specs[members[0]])
    w, h = rect[2] - rect[0], rect[3] - rect[1]
    if min(w, h) <= 0:
        return 1e6
    return 0.5 * max(0.0, max(w, h) / min(w, h) - 2.5)


def _split(rect: RectXY, members: list[int], areas: list[float], specs: list[RoomTypeSpec], out: list[RectXY]) -> None:
    if len(members) == 1:
        out[members[0]] = rect
        return
    x0, y0, x1, y1 = rect
    total = sum(areas[m] for m in members)
    best: tuple[float, RectXY, RectXY, int] | None = None
    for k in range(1, len(members)):
        fraction = sum(areas[m] for m in members[:k]) / total
        for along_x in (True, False):
            if along_x:
                cut = _snap(x0 + fraction * (x1 - x0))
                first, second = (x0, y0, cut, y1), (cut, y0, x1, y1)
            else:
                cut = _snap(y0 + fraction * (y1 - y0))
                first, second = (x0, y0, x1, cut), (x0, cut, x1, y1)
            if min(first[2] - first[0], first[3] - first[1], second[2] - second[0], second[3] - second[1]) < 0.5:
                continue
            cost = _group_cost(first, members[:k], specs) + _group_cost(second, members[k:], specs)
            if best is None or cost < best[0]:
                best = (cost, first, second, k)
    if best is None:  # the rectangle is too small to cut on the grid: cut it exactly in halves
        k = len(members) // 2
        mid = (x0 + x1) / 2.0
        best = (0.0, (x0, y0, mid, y1), (mid, y0, x1, y1), k)
    _, first, second, k = best
    _split(first, members[:k], areas, specs, out)
    _split(second, members[k:], areas, specs, out)


def _layout(rng: np.random.Generator, types: list[str], config: HouseConfig) -> list[RectXY]:
    specs = [_room_spec(t, config) for t in types]
    n = len(types)
    min_shared = _min_shared_wall(config)
    group = [i for i, t in enumerate(types) if t in _OPEN_PLAN_ROOMS] if config.open_plan else []
    best: tuple[float, list[RectXY]] | None = None
    for attempt in range(10 * config.layout_attempts):
        if attempt >= config.layout_attempts and best is not None and best[0] < _DISCONNECTED_COST:
            break
        areas = [float(rng.uniform(*s.area_m2)) * config.room_area_scale for s in specs]
        order = [int(i) for i in rng.permutation(n)]
        if len(group) > 1 and rng.random() < _OPEN_PLAN_BLOCK_PROBABILITY:  # the open-plan rooms side by side
            others = [i for i in order if i not in group]
            position = int(rng.integers(len(others) + 1))
            order = others[:position] + [i for i in order if i in group] + others[position:]
        total = sum(areas)
        aspect = float(rng.uniform(1.0, 1.6))
        width = max(_snap(math.sqrt(total * aspect)), 1.0)
        height = max(_snap(total / width), 1.0)
        rects: list[RectXY] = [(0.0, 0.0, width, height)] * n
        _split((0.0, 0.0, width, height), order, areas, specs, rects)
        cost = sum(_room_cost(r, s) for r, s in zip(rects, specs))
        polygons = [_rect_polygon(r) for r in rects]
        if n > 1 and not _is_connected(n, list(_shared_walls(polygons, min_shared))):
            cost += _DISCONNECTED_COST
        if len(group) > 1:
            joined = [key for key in _shared_walls(polygons, OPEN_PLAN_MIN_WALL_M) if set(key) <= set(group)]
            cost += _OPEN_PLAN_APART_COST * (len(group) - 1 - _spanned_edges(group, joined))
        if best is None or cost < best[0]:
            best = (cost, rects)
        if cost < 1e-9:
            break
    if best is None or best[0] >= _DISCONNECTED_COST:
        raise ConfigError(f"no layout of {types} lets every room have a doorway; raise room_area_scale")
    return best[1]


def _spanned_edges(nodes: list[int], edges: list[tuple[int, int]]) -> int:
    """The number of edges of a spanning forest of ``edges`` on ``nodes`` (``len(nodes) - 1`` when connected)."""
    parent = {v: v for v in nodes}

    def root(v: int) -> int:
        while parent[v] != v:
            v = parent[v]
        return v

    joined = 0
    for a, b in edges:
        ra, rb = root(a), root(b)
        if ra != rb:
            parent[ra] = rb
            joined += 1
    return joined


def _trade_corners(
    rng: np.random.Generator, rects: list[RectXY], types: list[str], config: HouseConfig
) -> list[Polygon]:
    """Make L-shaped rooms: neighbours aligned at one end of their shared wall trade a corner block.

    The taker gains a block of the giver at that end (both become L-shaped); a trade is kept only
    when every room still shares a doorway-wide wall with the rest.
    """
    n = len(rects)
    polygons = [_rect_polygon(r) for r in rects]
    min_shared = _min_shared_wall(config)
    shared = _shared_walls(polygons, min_shared)
    traded = [False] * n
    for a, b in sorted(shared):
        if traded[a] or traded[b] or types[a] not in _L_SHAPE_ROOMS or types[b] not in _L_SHAPE_ROOMS:
            continue
        if config.open_plan and types[a] in _OPEN_PLAN_ROOMS and types[b] in _OPEN_PLAN_ROOMS:
            continue
        if rng.random() >= config.l_shape_probability:
            continue
        taker, giver = (a, b) if rng.random() < 0.5 else (b, a)
        block = _corner_block(rng, rects[taker], rects[giver], shared[(a, b)], _room_spec(types[giver], config), config)
        if block is None:
            continue
        trial = list(polygons)
        trial[taker] = _cells_polygon([rects[taker], block])
        trial[giver] = _cells_polygon([rects[giver]], [block])
        if _is_connected(n, list(_shared_walls(trial, min_shared))):
            polygons = trial
            traded[a] = traded[b] = True
    return polygons


def _corner_block(
    rng: np.random.Generator,
    taker: RectXY,
    giver: RectXY,
    wall: _SharedWall,
    giver_spec: RoomTypeSpec,
    config: HouseConfig,
) -> RectXY | None:
    """A block of ``giver`` at an end of ``wall`` where both rooms have a corner, or None."""
    eps = 1e-6
    along = 1 if wall.axis == "y" else 0  # index of the along-wall coordinate in (x, y)
    t_lo, t_hi = taker[along], taker[along + 2]
    g_lo, g_hi = giver[along], giver[along + 2]
    ends = [
        e
        for e, t_end, g_end in ((wall.lo, t_lo, g_lo), (wall.hi, t_hi, g_hi))
        if abs(e - t_end) < eps and abs(e - g_end) < eps
    ]
    if not ends:
        return None
    end = ends[int(rng.integers(len(ends)))]
    across = 1 - along
    g_across = giver[across + 2] - giver[across]
    leg = _L_LEG_MIN_M
    depth_hi = g_across - _L_LEG_MIN_M - 0.1
    length_hi = min(t_hi - t_lo, g_hi - g_lo) - _L_LEG_MIN_M - 0.1
    if depth_hi < leg or length_hi < leg:
        return None
    depth = _snap(_uniform(rng, leg, min(depth_hi, 0.6 * g_across)))
    length = _snap(_uniform(rng, leg, min(length_hi, 0.6 * (g_hi - g_lo))))
    if depth < leg or length < leg or depth > depth_hi + eps or length > length_hi + eps:
        return None
    area_left = (giver[2] - giver[0]) * (giver[3] - giver[1]) - depth * length
    if area_left < 0.8 * giver_spec.area_m2[0] * config.room_area_scale:
        return None
    a0, a1 = (end, end + length) if end == wall.lo else (end - length, end)
    c0, c1 = (wall.line, wall.line + depth) if abs(giver[across] - wall.line) < eps else (wall.line - depth, wall.line)
    a0, a1, c0, c1 = (round(v, 6) for v in (a0, a1, c0, c1))
    return (a0, c0, a1, c1) if along == 0 else (c0, a0, c1, a1)


def _open_plan_pairs(polygons: list[Polygon], types: list[str], config: HouseConfig) -> frozenset[tuple[int, int]]:
    """Pairs of open-plan rooms (kitchen, dining, living) that share at least ``OPEN_PLAN_MIN_WALL_M``."""
    return frozenset(
        key
        for key in _shared_walls(polygons, OPEN_PLAN_MIN_WALL_M)
        if types[key[0]] in _OPEN_PLAN_ROOMS and types[key[1]] in _OPEN_PLAN_ROOMS
    )


def _min_shared_wall(config: HouseConfig) -> float:
    return config.doorway_width_m + config.wall_thickness_m + 0.2


@dataclass(frozen=True, slots=True)
class _SharedWall:
    """Where rooms ``a < b`` touch: a wall along ``axis`` at ``line``, over ``[lo, hi]``."""

    a: int
    b: int
    axis: Literal["x", "y"]
    line: float
    lo: float
    hi: float


def _shared_walls(polygons: list[Polygon], min_length: float) -> dict[tuple[int, int], _SharedWall]:
    """The longest wall each pair of rooms shares, where it is at least ``min_length``."""
    out: dict[tuple[int, int], _SharedWall] = {}
    eps = 1e-6
    edges = [_polygon_edges(p) for p in polygons]
    for i in range(len(polygons)):
        for j in range(i + 1, len(polygons)):
            for ea in edges[i]:
                for eb in edges[j]:
                    if ea.axis != eb.axis or eb.side != (ea.side + 2) % 4 or abs(ea.line - eb.line) >= eps:
                        continue
                    lo, hi = max(ea.lo, eb.lo), min(ea.hi, eb.hi)
                    if hi - lo >= min_length and ((i, j) not in out or hi - lo > out[(i, j)].hi - out[(i, j)].lo):
                        out[(i, j)] = _SharedWall(i, j, ea.axis, ea.line, lo, hi)
    return out


def _is_connected(n: int, edges: list[tuple[int, int]]) -> bool:
    if n == 1:
        return True
    if not edges:
        return False
    rows, cols = zip(*edges)
    graph = coo_matrix(
        (np.ones(len(edges)), (np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64))), shape=(n, n)
    )
    return int(connected_components(graph, directed=False)[0]) == 1


# Doorways ---------------------------------------------------------------------------------------


@dataclass(slots=True)
class _DoorwayPlan:
    """A doorway being generated (mutable until the house is assembled); ``width`` None is the
    configured doorway width, an open-plan opening has its own."""

    room_a: int
    room_b: int | None
    axis: Literal["x", "y"]
    line: float
    centre: float
    on_tree: bool
    door_state: str | None
    swing_rooms: tuple[int, ...] = ()
    door_id: int | None = None
    frame_id: int | None = 0
    width: float | None = None
    open_plan: bool = False

    def width_m(self, config: HouseConfig) -> float:
        return config.doorway_width_m if self.width is None else self.width


def _room_depth_from(rect: RectXY, axis: str) -> float:
    return rect[2] - rect[0] if axis == "y" else rect[3] - rect[1]


def _plan_doorways(
    rng: np.random.Generator,
    polygons: list[Polygon],
    types: list[str],
    open_pairs: frozenset[tuple[int, int]],
    config: HouseConfig,
) -> list[_DoorwayPlan]:
    n = len(polygons)
    rects = [_bbox(p) for p in polygons]
    t = config.wall_thickness_m
    w = config.doorway_width_m
    shared = _shared_walls(polygons, _min_shared_wall(config))
    keys = sorted(shared)
    tree: set[tuple[int, int]] = set()
    if keys:
        weights = []
        for a, b in keys:  # random weights, lighter through the hallway and the living room
            pair = (types[a], types[b])
            bias = -0.8 if "hallway" in pair else -0.4 if "living room" in pair else 0.0
            if pair[0] in _PRIVATE_ROOMS and pair[1] in _PRIVATE_ROOMS:
                bias += 0.6
            weight = 2.0 + float(rng.uniform()) + bias  # kept positive: 0 means no edge
            weights.append(0.1 if (a, b) in open_pairs else weight)  # open-plan joins come first
        graph = coo_matrix(
            (
                np.asarray(weights, dtype=np.float64),
                (np.array([a for a, _ in keys], dtype=np.int64), np.array([b for _, b in keys], dtype=np.int64)),
            ),
            shape=(n, n),
        ).tocsr()
        spanning = minimum_spanning_tree(graph).tocoo()
        tree = {(min(int(i), int(j)), max(int(i), int(j))) for i, j in zip(spanning.row, spanning.col)}
    plans: list[_DoorwayPlan] = []

    def add(wall: _SharedWall, on_tree: bool, closed_allowed: bool) -> None:
        margin = t / 2.0 + 0.1 + w / 2.0
        centre = round(_uniform(rng, wall.lo + margin, wall.hi - margin), 3)
        state = None
        if rng.random() < config.door_probability:
            state = "closed" if closed_allowed and rng.random() < config.extra_door_closed_probability else "open"
        plan = _DoorwayPlan(wall.a, wall.b, wall.axis, wall.line, centre, on_tree, state)
        if state == "open":
            fits = [r for r in (wall.a, wall.b) if _room_depth_from(rects[r], wall.axis) >= w + 0.7]
            fits.sort(key=lambda r: (types[r] == "hallway", -_room_depth_from(rects[r], wall.axis)))
            plan.swing_rooms = tuple(fits)
            if not fits:
                plan.door_state = None
        plans.append(plan)

    def add_open(wall: _SharedWall, on_tree: bool) -> None:
        # the wall stays for half a thickness and a stub at each end, so that the opening's edge
        # is not coplanar with the face of the wall it meets (coplanar faces z-fight in GL)
        width = round(wall.hi - wall.lo - t - 2 * _OPEN_PLAN_STUB_M, 6)
        plans.append(
            _DoorwayPlan(
                wall.a,
                wall.b,
                wall.axis,
                wall.line,
                round((wall.lo + wall.hi) / 2.0, 6),
                on_tree,
                None,
                width=width,
                open_plan=True,
            )
        )

    for key in sorted(tree):
        if key in open_pairs:
            add_open(shared[key], True)
        else:
            add(shared[key], True, False)
    for key in keys:
        if key in tree:
            continue
        if key in open_pairs:
            add_open(shared[key], False)
        elif types[key[0]] in _PUBLIC_ROOMS and types[key[1]] in _PUBLIC_ROOMS:
            if rng.random() < config.extra_doorway_probability:
                add(shared[key], False, True)
    if config.front_door:
        front = _front_door(rng, polygons, types, config)
        if front is not None:
            plans.append(front)
    return plans


def _exterior_edges(polygon: Polygon, outline: RectXY) -> list[tuple[int, _Edge]]:
    """``(edge index, edge)`` of the polygon's edges on the house outline (a rectangle's south, east,
    north, west sides in that order)."""
    eps = 1e-6
    lines = (outline[1], outline[2], outline[3], outline[0])  # by outward side: south, east, north, west
    return [(i, e) for i, e in enumerate(_polygon_edges(polygon)) if abs(e.line - lines[e.side]) < eps]


def _outline(rects: list[RectXY]) -> RectXY:
    return (min(r[0] for r in rects), min(r[1] for r in rects), max(r[2] for r in rects), max(r[3] for r in rects))


def _front_door(
    rng: np.random.Generator, polygons: list[Polygon], types: list[str], config: HouseConfig
) -> _DoorwayPlan | None:
    outline = _outline([_bbox(p) for p in polygons])
    need = _min_shared_wall(config)
    for wanted in ("hallway", "living room", "kitchen"):
        for i, room_type in enumerate(types):
            if room_type != wanted:
                continue
            edges = [e for _, e in _exterior_edges(polygons[i], outline) if e.hi - e.lo >= need]
            if not edges:
                continue
            edge = edges[int(rng.integers(len(edges)))]
            margin = config.wall_thickness_m / 2.0 + 0.1 + config.doorway_width_m / 2.0
            centre = round(_uniform(rng, edge.lo + margin, edge.hi - margin), 3)
            return _DoorwayPlan(i, None, edge.axis, edge.line, centre, False, "closed")
    return None


# Placement ------------------------------------------------------------------------------------


def _world_aabbs(parts: tuple[PartBox, ...], position: Vec3, k: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """World ``(P, 3)`` min and max corners of local parts turned by ``k`` quarter turns."""
    lo = np.array([p.min_xyz for p in parts], dtype=np.float64)
    hi = np.array([p.max_xyz for p in parts], dtype=np.float64)
    x0, y0, x1, y1 = lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1]
    if k == 0:
        X0, X1, Y0, Y1 = x0, x1, y0, y1
    elif k == 1:
        X0, X1, Y0, Y1 = -y1, -y0, x0, x1
    elif k == 2:
        X0, X1, Y0, Y1 = -x1, -x0, -y1, -y0
    else:
        X0, X1, Y0, Y1 = y0, y1, -x1, -x0
    px, py, pz = position
    wlo = np.stack([X0 + px, Y0 + py, lo[:, 2] + pz], axis=1)
    whi = np.stack([X1 + px, Y1 + py, hi[:, 2] + pz], axis=1)
    return wlo, whi


def _half_xy(size: Vec3, k: int) -> tuple[float, float]:
    """World half extents of a nominal ``(depth, width, height)`` body turned by ``k``."""
    d, w, _ = size
    return (d / 2.0, w / 2.0) if k % 2 == 0 else (w / 2.0, d / 2.0)


@dataclass(slots=True)
class _Placed:
    """An object placed in a room, with what placement needs to know about it."""

    spec: ObjectSpec
    category: CategorySpec
    size: Vec3
    side: int | None

    @property
    def k(self) -> int:
        return self.spec.yaw_quarter_turns

    @property
    def nominal_xy(self) -> RectXY:
        """World footprint of the nominal body (the top surface of a support)."""
        hx, hy = _half_xy(self.size, self.k)
        cx, cy = self.spec.position[0], self.spec.position[1]
        return (cx - hx, cy - hy, cx + hx, cy + hy)


@dataclass(frozen=True, slots=True)
class _Wall:
    """An interior wall face of a room: ``side`` the direction the wall lies in (0 south, 1 east,
    2 north, 3 west; the inward normal points the other way), ``face`` its coordinate across,
    ``[lo, hi]`` its extent along."""

    side: int
    face: float
    lo: float
    hi: float

    @property
    def normal(self) -> tuple[float, float]:
        return _INWARD[self.side]


#: Inward normals of the walls by side (south, east, north, west).
_INWARD = ((0.0, 1.0), (-1.0, 0.0), (0.0, -1.0), (1.0, 0.0))


def _inset_walls(polygon: Polygon, inset: float) -> list[_Wall]:
    """The wall faces of a room: its polygon's edges moved ``inset`` inwards (edge ``i`` to wall ``i``)."""
    edges = _polygon_edges(polygon)
    moved = [e.line + inset if e.side in (0, 3) else e.line - inset for e in edges]
    n = len(edges)
    corners = []
    for i in range(n):  # corner i joins edge i - 1 and edge i; one runs along x, the other along y
        a, b = i - 1, i
        x = moved[a] if edges[a].axis == "y" else moved[b]
        y = moved[a] if edges[a].axis == "x" else moved[b]
        corners.append((x, y))
    walls = []
    for i, e in enumerate(edges):
        (ax, ay), (bx, by) = corners[i], corners[(i + 1) % n]
        lo, hi = (min(ax, bx), max(ax, bx)) if e.axis == "x" else (min(ay, by), max(ay, by))
        walls.append(_Wall(e.side, moved[i], lo, hi))
    return walls


def _notches(interior: RectXY, walls: list[_Wall]) -> list[RectXY]:
    """The parts of ``interior`` (a room's inner bounding box) outside its inner polygon."""
    ix0, iy0, ix1, iy1 = interior
    xs = sorted({ix0, ix1} | {w.face for w in walls if w.side in (1, 3)})
    ys = sorted({iy0, iy1} | {w.face for w in walls if w.side in (0, 2)})
    inner = _polygon_pieces(_walls_polygon(walls))
    out = []
    for x0, x1 in zip(xs, xs[1:]):
        for y0, y1 in zip(ys, ys[1:]):
            cx, cy = (x0 + x1) / 2.0, (y0 + y1) / 2.0
            if not any(r[0] < cx < r[2] and r[1] < cy < r[3] for r in inner):
                out.append((x0, y0, x1, y1))
    return out


def _walls_polygon(walls: list[_Wall]) -> Polygon:
    """The inner polygon of a room from its wall faces (corner ``i`` starts wall ``i``)."""
    corners = []
    for w in walls:
        if w.side == 0:
            corners.append((w.lo, w.face))
        elif w.side == 1:
            corners.append((w.face, w.lo))
        elif w.side == 2:
            corners.append((w.hi, w.face))
        else:
            corners.append((w.face, w.hi))
    return tuple(corners)


class _RoomFurnisher:
    """Places the objects of one room (collision boxes, walkability raster, relations).

    The room is its inner bounding box (:attr:`interior`) less the notches of an L shape; walls
    are indexed as the edges of its polygon (a rectangle: 0 south, 1 east, 2 north, 3 west).
    """

    def __init__(self, builder: _HouseBuilder, room_index: int) -> None:
        self.builder = builder
        self.rng = builder.rng
        self.config = builder.config
        self.dense = builder.config.long_tail
        self.room_index = room_index
        self.room_type = get_room_type(builder.types[room_index])
        t2 = self.config.wall_thickness_m / 2.0
        x0, y0, x1, y1 = builder.rects[room_index]
        self.interior: RectXY = (x0 + t2, y0 + t2, x1 - t2, y1 - t2)
        polygon = builder.polygons[room_index]
        self.is_rectangle = len(polygon) == 4
        self._walls = _inset_walls(polygon, t2)
        self._notches = [] if self.is_rectangle else _notches(self.interior, self._walls)
        self.placed: list[_Placed] = []
        # Registered boxes (objects with their zones, and reserved zones of owner 0), in arrays
        # that grow by doubling; the first _n rows are in use.
        self._n = 0
        self._los = np.empty((16, 3))
        self._his = np.empty((16, 3))
        self._owners = np.empty(16, dtype=np.int64)
        self._exhausted: set[str] = set()
        self._counts: Counter[str] = Counter()
        self._surface_cache: dict[int, list[_WorldSurface]] = {}
        self._hard: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        ix0, iy0, ix1, iy1 = self.interior
        self._nx = max(1, int(round((ix1 - ix0) / _WALK_CELL_M)))
        self._ny = max(1, int(round((iy1 - iy0) / _WALK_CELL_M)))
        self._cell = ((ix1 - ix0) / self._nx, (iy1 - iy0) / self._ny)
        self._blocked = np.zeros((self._ny, self._nx), dtype=bool)
        for a, b, c, d in self._notches:  # the cells whose centres lie in a notch
            i0, i1 = (
                int(math.ceil((a - ix0) / self._cell[0] - 0.5)),
                int(math.floor((c - ix0) / self._cell[0] - 0.5)) + 1,
            )
            j0, j1 = (
                int(math.ceil((b - iy0) / self._cell[1] - 0.5)),
                int(math.floor((d - iy0) / self._cell[1] - 0.5)) + 1,
            )
            self._blocked[max(0, j0) : j1, max(0, i0) : i1] = True
        self._approach: list[tuple[int, int]] = []
        self._openings: list[tuple[int, int]] = []
        self.open_sides: list[int] = []  # walls with an open-plan opening

    @property
    def floor_area_m2(self) -> float:
        """Floor area inside the walls (metres²)."""
        ix0, iy0, ix1, iy1 = self.interior
        return (ix1 - ix0) * (iy1 - iy0) - sum((c - a) * (d - b) for a, b, c, d in self._notches)

    # Geometry of the room's sides -------------------------------------------------------------

    def _side_geometry(self, side: int) -> tuple[float, float, float, tuple[float, float]]:
        """``(face, along_lo, along_hi, inward normal)`` of wall ``side``."""
        wall = self._walls[side]
        return wall.face, wall.lo, wall.hi, wall.normal

    def _point_on_side(self, side: int, along: float, depth: float) -> tuple[float, float]:
        face, _, _, (nx, ny) = self._side_geometry(side)
        if self._walls[side].side in (0, 2):
            return along, face + ny * depth
        return face + nx * depth, along

    def _along(self, side: int, xy: tuple[float, float]) -> float:
        return xy[0] if self._walls[side].side in (0, 2) else xy[1]

    def wall_at(self, axis: str, line: float, along: float) -> int | None:
        """The wall whose face lies half a wall thickness from the centre line ``line`` (running
        along ``axis``) at ``along``, or None."""
        t2 = self.config.wall_thickness_m / 2.0
        best: tuple[float, int] | None = None
        for i, w in enumerate(self._walls):
            if (axis == "x") != (w.side in (0, 2)):
                continue
            gap = abs(abs(w.face - line) - t2)
            if gap < 1e-6 and w.lo - t2 - 1e-6 <= along <= w.hi + t2 + 1e-6 and (best is None or gap < best[0]):
                best = (gap, i)
        return None if best is None else best[1]

    def _opposite_wall(self, side: int, xy: tuple[float, float]) -> int | None:
        """The wall facing wall ``side`` across the room at ``xy`` (the nearest in front of it)."""
        if self.is_rectangle:
            return (side + 2) % 4
        wanted = (self._walls[side].side + 2) % 4
        along = self._along(side, xy)
        across = xy[1] if self._walls[side].side in (0, 2) else xy[0]
        candidates = [
            (abs(w.face - across), i) for i, w in enumerate(self._walls) if w.side == wanted and w.lo <= along <= w.hi
        ]
        return min(candidates)[1] if candidates else None

    def _in_notch(self, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> bool:
        """Whether the footprint ``lo..hi`` reaches into a notch of an L-shaped room."""
        eps = 1e-9
        return any(
            lo[0] < c - eps and hi[0] > a + eps and lo[1] < d - eps and hi[1] > b + eps for a, b, c, d in self._notches
        )

    # Registration of fixed things -------------------------------------------------------------

    def add_zone(self, lo: Vec3, hi: Vec3) -> None:
        """Reserve a box nothing may be placed in (doorway clear zones)."""
        self._add_box(np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64), 0)

    def _add_box(self, lo: NDArray[np.float64], hi: NDArray[np.float64], owner: int) -> None:
        if self._n == len(self._owners):
            self._los = np.concatenate([self._los, np.empty_like(self._los)])
            self._his = np.concatenate([self._his, np.empty_like(self._his)])
            self._owners = np.concatenate([self._owners, np.empty_like(self._owners)])
        self._los[self._n], self._his[self._n], self._owners[self._n] = lo, hi, owner
        self._n += 1

    def add_doorway(self, plan: _DoorwayPlan) -> None:
        """Reserve a doorway's clear zone and open its gap in the walkability raster's wall border.

        The raster is padded by one cell of wall on every side; the border cells across the
        doorway's clear opening (between the jambs) are free, and the one at its centre must stay
        connected to the rest of the room. A doorway in a wall of an L shape's notch opens the
        notch cells beside it instead. An open-plan opening keeps a wider passage clear.
        """
        ix0, iy0, ix1, iy1 = self.interior
        half = self.config.doorway_width_m / 2.0 + _DOORWAY_ZONE_MARGIN_M
        width = plan.width_m(self.config)
        depth = self.config.doorway_clear_depth_m
        if plan.open_plan:  # a passage through the middle of the opening; the walkability check does the rest
            half, depth = _OPEN_PLAN_PASSAGE_M / 2.0, _OPEN_PLAN_PASSAGE_DEPTH_M
            side = self.wall_at(plan.axis, plan.line, plan.centre)
            if side is not None:
                self.open_sides.append(side)
        h = self.config.wall_height_m
        if self.is_rectangle:
            if plan.axis == "y":
                inward = 1.0 if abs(plan.line - ix0) < abs(plan.line - ix1) else -1.0
                face = ix0 if inward > 0 else ix1
                border = 0 if inward > 0 else self._nx + 1
            else:
                inward = 1.0 if abs(plan.line - iy0) < abs(plan.line - iy1) else -1.0
                face = iy0 if inward > 0 else iy1
                border = 0 if inward > 0 else self._ny + 1
        else:
            side = self.wall_at(plan.axis, plan.line, plan.centre)
            if side is None:
                raise ConfigError(f"doorway at {plan.axis}={plan.line} is in no wall of room {self.room_index}")
            wall = self._walls[side]
            inward = wall.normal[0] if plan.axis == "y" else wall.normal[1]
            face = wall.face
            origin, cell = (ix0, self._cell[0]) if plan.axis == "y" else (iy0, self._cell[1])
            # padded index of the notch cell (centre outside the face) next to the wall
            offset = (face - origin) / cell - 0.5
            border = int(math.ceil(offset)) if inward > 0 else int(math.floor(offset)) + 2
        if plan.axis == "y":
            xs = sorted((face, face + inward * depth))
            self.add_zone((xs[0], plan.centre - half, 0.0), (xs[1], plan.centre + half, h))
            centres = iy0 + (np.arange(self._ny) + 0.5) * self._cell[1]
        else:
            ys = sorted((face, face + inward * depth))
            self.add_zone((plan.centre - half, ys[0], 0.0), (plan.centre + half, ys[1], h))
            centres = ix0 + (np.arange(self._nx) + 0.5) * self._cell[0]
        clear = width / 2.0 - _JAMB_M
        inside = np.nonzero(np.abs(centres - plan.centre) < clear)[0] + 1  # +1: padded index
        if inside.size == 0:
            return
        middle = int(inside[np.argmin(np.abs(centres[inside - 1] - plan.centre))])
        # Beyond the raster's border there is nothing; a doorway in a notch wall has notch cells
        # behind it, so a strip of them as deep as the free space needs is opened too.
        limit = (self._nx if plan.axis == "y" else self._ny) + 1
        depth_cells = 1
        if 0 < border < limit:
            depth_cells = int(math.ceil((self.config.agent_radius_m + 3 * _WALK_CELL_M) / _WALK_CELL_M))
        step = -1 if inward > 0 else 1
        lines = [b for b in (border + step * i for i in range(depth_cells)) if 0 <= b <= limit]
        if plan.axis == "y":
            self._openings.extend((int(j), b) for b in lines for j in inside)
            self._approach.append((middle, border))
        else:
            self._openings.extend((b, int(i)) for b in lines for i in inside)
            self._approach.append((border, middle))

    def add_fixed(
        self, spec: ObjectSpec, category: CategorySpec, size: Vec3, side: int | None, zone_allowance_m: float = 0.0
    ) -> None:
        """Register an object placed by the house (a door swinging in, a window) for collisions.

        A wall item (``side`` given) reserves its view zone, starting ``zone_allowance_m`` above
        its bottom.
        """
        lo, hi = np.array(spec.bbox_min), np.array(spec.bbox_max)
        if side is not None:
            lo, hi = self._with_wall_zone(lo, hi, side)
            lo[2] += zone_allowance_m
        self._register(_Placed(spec, category, size, side), lo, hi)
        self._paint(self._blocked, [(p.min_corner, p.max_corner) for p in spec.parts])

    def accepts_door(self, lo_parts: NDArray[np.float64], hi_parts: NDArray[np.float64]) -> bool:
        """Whether an open door panel with these world part corners meets no other door and keeps
        the room walkable."""
        lo, hi = lo_parts.min(axis=0), hi_parts.max(axis=0)
        if self._in_notch(lo, hi):
            return False
        for other in self.placed:
            if other.category.placement is Placement.DOORWAY:
                olo, ohi = other.spec.bbox_min, other.spec.bbox_max
                if all(lo[a] < ohi[a] and hi[a] > olo[a] for a in range(3)):
                    return False
        grid = self._blocked.copy()
        self._paint(grid, list(zip(lo_parts.tolist(), hi_parts.tolist())))
        return self._walkable(grid)

    def _with_wall_zone(
        self, lo: NDArray[np.float64], hi: NDArray[np.float64], side: int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        lo, hi = lo.copy(), hi.copy()
        _, _, _, (nx, ny) = self._side_geometry(side)
        axis = 0 if nx else 1
        if nx + ny > 0:
            hi[axis] += _WALL_ZONE_M
        else:
            lo[axis] -= _WALL_ZONE_M
        return lo, hi

    def _register(self, placed: _Placed, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> None:
        self.placed.append(placed)
        self._counts[placed.spec.category] += 1
        self._add_box(lo, hi, placed.spec.instance_id)

    # Checks ------------------------------------------------------------------------------------

    def add_hard(self, boxes: list[tuple[Vec3, Vec3]]) -> None:
        """Register boxes nothing may reach into, however close it may come (a window's frame and
        sill in a dense house)."""
        los = [lo for lo, _ in boxes] + ([] if self._hard is None else self._hard[0].tolist())
        his = [hi for _, hi in boxes] + ([] if self._hard is None else self._hard[1].tolist())
        self._hard = (np.array(los, dtype=np.float64).reshape(-1, 3), np.array(his, dtype=np.float64).reshape(-1, 3))

    def _collides(
        self, lo: NDArray[np.float64], hi: NDArray[np.float64], clearance: float, exclude: int | None
    ) -> bool:
        if self._hard is not None:
            hard_lo, hard_hi = self._hard
            if ((lo < hard_hi - 1e-6) & (hi > hard_lo + 1e-6)).all(axis=1).any():
                return True
        if not self._n:
            return False
        los, his, owners = self._los[: self._n], self._his[: self._n], self._owners[: self._n]
        overlap = (
            (lo[0] - clearance < his[:, 0])
            & (hi[0] + clearance > los[:, 0])
            & (lo[1] - clearance < his[:, 1])
            & (hi[1] + clearance > los[:, 1])
            & (lo[2] < his[:, 2])
            & (hi[2] > los[:, 2])
        )
        if exclude is not None:
            overlap &= owners != exclude
        return bool(overlap.any())

    def _paint(self, grid: NDArray[np.bool_], boxes: list[tuple[Vec3, Vec3]]) -> None:
        ix0, iy0, _, _ = self.interior
        cx, cy = self._cell
        for lo, hi in boxes:
            if lo[2] >= _BLOCKING_Z_M:
                continue
            i0 = max(0, int(math.floor((lo[0] - ix0) / cx)))
            i1 = min(self._nx, int(math.ceil((hi[0] - ix0) / cx)))
            j0 = max(0, int(math.floor((lo[1] - iy0) / cy)))
            j1 = min(self._ny, int(math.ceil((hi[1] - iy0) / cy)))
            if i0 < i1 and j0 < j1:
                grid[j0:j1, i0:i1] = True

    def _walkable(self, grid: NDArray[np.bool_]) -> bool:
        """Whether the free space of ``grid`` (padded with walls, open at the doorways) is one
        4-connected region reaching every doorway."""
        padded = np.pad(grid, 1, constant_values=True)
        for j, i in self._openings:
            padded[j, i] = False
        distance = ndimage.distance_transform_edt(~padded, sampling=(self._cell[1], self._cell[0]))
        free = distance > self.config.agent_radius_m + max(self._cell)  # a cell of margin for other rasters
        labels, count = ndimage.label(free)  # 4-connected: moves never cut a corner
        return count == 1 and all(labels[j, i] > 0 for j, i in self._approach)

    # Placement ---------------------------------------------------------------------------------

    def count(self, name: str) -> int:
        """How many instances of category ``name`` the room holds."""
        return self._counts[name]

    def first(self, name: str) -> _Placed | None:
        return next((p for p in self.placed if p.spec.category == name), None)

    def _sample(self, category: CategorySpec, shrink: float = 0.0) -> tuple[Vec3, str, str | None]:
        """Size, colour and state; ``shrink`` in [0, 1) narrows the size ranges towards their minimum."""
        s = category.size
        lo = np.array((s.depth_m[0], s.width_m[0], s.height_m[0]))
        hi = np.array((s.depth_m[1], s.width_m[1], s.height_m[1]))
        u = self.rng.random(5)
        size = tuple(np.round(lo + (hi - lo) * (1.0 - shrink) * u[:3], 3).tolist())
        colour = category.palette[min(len(category.palette) - 1, int(u[3] * len(category.palette)))]
        state = None
        if category.state is not None:
            state = category.state.values[_weighted_index(category.state.weights, float(u[4]))]
        return size, colour, state

    def place(
        self,
        category: CategorySpec,
        attempts: int,
        relation: Relation = Relation.PLACE,
        ref: _Placed | None = None,
        gap_m: tuple[float, float] = (0.05, 0.15),
    ) -> _Placed | None:
        """Try to place one instance; returns it, or None after ``attempts`` candidates."""
        for attempt in range(attempts):
            size, colour, state = self._sample(category, attempt / attempts)
            if relation not in (Relation.PLACE, Relation.ON) and 2 * attempt >= attempts:
                relation = Relation.PLACE  # the spot next to the reference is taken: anywhere will do
            candidate = self._candidate(category, relation, ref, size, gap_m, attempt / attempts)
            if candidate is None:
                continue
            position, k, side, support, *surface = candidate  # a dense support names its surface
            placed = self._try(
                category, size, colour, state, position, k, side, support, surface[0] if surface else None
            )
            if placed is not None:
                return placed
        return None

    def place_around(self, category: CategorySpec, ref: _Placed, count: int, gap_m: tuple[float, float]) -> None:
        """Place up to ``count`` instances along the sides of ``ref``, facing it."""
        fx0, fy0, fx1, fy1 = ref.nominal_xy
        slots = []
        for direction, length in ((0, fy1 - fy0), (1, fx1 - fx0), (2, fy1 - fy0), (3, fx1 - fx0)):
            n = int(length / 0.6) if length >= 0.6 else int(length >= 0.45)
            for i in range(n):
                slots.append((direction, (i + 0.5) / n))
        order = [int(i) for i in self.rng.permutation(len(slots))]
        placed = 0
        for index in order:
            if placed >= count:
                break
            direction, fraction = slots[index]
            size, colour, state = self._sample(category, 0.5)
            gap = float(self.rng.uniform(*gap_m))
            d = size[0]
            ox, oy = _FORWARD[direction]
            if direction in (0, 2):
                x = (fx1 if direction == 0 else fx0) + ox * (gap + d / 2.0)
                y = fy0 + fraction * (fy1 - fy0)
            else:
                x = fx0 + fraction * (fx1 - fx0)
                y = (fy1 if direction == 1 else fy0) + oy * (gap + d / 2.0)
            k = (direction + 2) % 4
            if self._try(category, size, colour, state, (x, y, 0.0), k, None, None) is not None:
                placed += 1

    def _candidate(
        self,
        category: CategorySpec,
        relation: Relation,
        ref: _Placed | None,
        size: Vec3,
        gap_m: tuple[float, float],
        progress: float,
    ) -> tuple[Any, ...] | None:
        """A position, yaw, wall side and support to try; ``progress`` in [0, 1) is the share of
        attempts spent (free-standing things keep away from the walls in the first half)."""
        rng = self.rng
        d, w, h = size
        if relation is Relation.ON or category.placement is Placement.SUPPORT:
            return self._on_support(category, size, ref if relation is Relation.ON else None)
        if relation is Relation.BESIDE and ref is not None:
            k = ref.k
            sign = 1.0 if rng.random() < 0.5 else -1.0
            lateral = ref.size[1] / 2.0 + float(rng.uniform(*gap_m)) + w / 2.0
            forward = (d - ref.size[0]) / 2.0
            (fx, fy), (lx, ly) = _FORWARD[k], _LEFT[k]
            x = ref.spec.position[0] + lx * sign * lateral + fx * forward
            y = ref.spec.position[1] + ly * sign * lateral + fy * forward
            return (x, y, 0.0), k, ref.side, None
        if relation is Relation.IN_FRONT_OF and ref is not None:
            k_ref = ref.k
            (fx, fy), (lx, ly) = _FORWARD[k_ref], _LEFT[k_ref]
            ahead = ref.size[0] / 2.0 + float(rng.uniform(*gap_m)) + d / 2.0
            jitter = float(rng.uniform(-0.15, 0.15)) * ref.size[1]
            x = ref.spec.position[0] + fx * ahead + lx * jitter
            y = ref.spec.position[1] + fy * ahead + ly * jitter
            return (x, y, 0.0), (k_ref + 2) % 4, None, None
        if relation is Relation.OPPOSITE and ref is not None and ref.side is None and self.dense:
            side = self._facing_wall(ref)  # a free-standing reference: the wall its front faces
            if side is None:
                return None
            along = self._along(side, (ref.spec.position[0], ref.spec.position[1])) + float(rng.uniform(-0.3, 0.3))
            return self._against_wall(size, side, along)
        if relation is Relation.OPPOSITE and ref is not None and ref.side is not None:
            side = self._opposite_wall(ref.side, (ref.spec.position[0], ref.spec.position[1]))
            if side is None:
                return None
            along = self._along(side, (ref.spec.position[0], ref.spec.position[1])) + float(rng.uniform(-0.3, 0.3))
            return self._against_wall(size, side, along)
        if relation is Relation.ABOVE and ref is not None:
            if ref.side is None:
                return None
            along = self._along(ref.side, (ref.spec.position[0], ref.spec.position[1]))
            z = ref.spec.bbox_max[2] + float(rng.uniform(*gap_m))
            return self._on_wall(size, ref.side, along, z)
        if category.placement is Placement.FLOOR_WALL:
            return self._against_wall(size, int(rng.integers(len(self._walls))), None)
        if category.placement is Placement.WALL:
            return self._on_wall(
                size, int(rng.integers(len(self._walls))), None, float(rng.uniform(*category.mount_z_m))
            )
        if category.placement is Placement.FLOOR_FREE:
            ix0, iy0, ix1, iy1 = self.interior
            clearance = self.config.clearance_m
            fitting = [
                k
                for k in range(4)
                if ix1 - ix0 >= 2 * (_half_xy(size, k)[0] + clearance)
                and iy1 - iy0 >= 2 * (_half_xy(size, k)[1] + clearance)
            ]
            if not fitting:
                return None
            k = fitting[int(rng.integers(len(fitting)))]
            hx, hy = _half_xy(size, k)
            margin = clearance + (_FREE_STANDING_MARGIN_M if progress < 0.5 else 0.0)
            mx = min(margin, (ix1 - ix0) / 2.0 - hx)  # keep to the middle while there is room to
            my = min(margin, (iy1 - iy0) / 2.0 - hy)
            x = _uniform(rng, ix0 + hx + mx, ix1 - hx - mx)
            y = _uniform(rng, iy0 + hy + my, iy1 - hy - my)
            return (x, y, 0.0), k, None, None
        return None

    def _against_wall(self, size: Vec3, side: int, along: float | None) -> tuple[Vec3, int, int, None] | None:
        d, w, _ = size
        _, lo, hi, _ = self._side_geometry(side)
        if hi - lo < w:
            return None
        u = _uniform(self.rng, lo + w / 2.0, hi - w / 2.0) if along is None else along
        x, y = self._point_on_side(side, u, _WALL_GAP_M + d / 2.0)
        return (x, y, 0.0), (self._walls[side].side + 1) % 4, side, None

    def _on_wall(self, size: Vec3, side: int, along: float | None, z: float) -> tuple[Vec3, int, int, None] | None:
        d, w, h = size
        _, lo, hi, _ = self._side_geometry(side)
        if hi - lo < w or z + h > self.config.wall_height_m - 0.05:
            return None
        u = _uniform(self.rng, lo + w / 2.0, hi - w / 2.0) if along is None else along
        x, y = self._point_on_side(side, u, d / 2.0)
        return (x, y, z), (self._walls[side].side + 1) % 4, side, None

    def _facing_wall(self, ref: _Placed) -> int | None:
        """The wall a free-standing object's front faces (the nearest one ahead of it)."""
        fx, fy = _FORWARD[ref.k]
        wanted = (ref.k + 1) % 4  # the side of the wall whose inward normal points back at the front
        x, y = ref.spec.position[0], ref.spec.position[1]
        best: tuple[float, int] | None = None
        for i, w in enumerate(self._walls):
            if w.side != wanted:
                continue
            along, across = (x, y) if w.side in (0, 2) else (y, x)
            ahead = (w.face - across) * (fx + fy)
            if w.lo <= along <= w.hi and ahead > 0 and (best is None or ahead < best[0]):
                best = (ahead, i)
        return None if best is None else best[1]

    def _on_support(self, category: CategorySpec, size: Vec3, support: _Placed | None) -> tuple[Any, ...] | None:
        if self.dense:
            return self._on_surface(category, size, support)
        if support is None:
            options = [p for p in self.placed if p.spec.category in category.supports]
            if not options:
                return None
            support = options[int(self.rng.integers(len(options)))]
        k = support.k
        hx, hy = _half_xy(size, k)
        fx0, fy0, fx1, fy1 = support.nominal_xy
        if fx1 - fx0 < 2 * hx + 0.02 or fy1 - fy0 < 2 * hy + 0.02:
            return None
        x = _uniform(self.rng, fx0 + hx + 0.01, fx1 - hx - 0.01)
        y = _uniform(self.rng, fy0 + hy + 0.01, fy1 - hy - 0.01)
        return (x, y, support.spec.bbox_max[2]), k, None, support

    def _on_surface(
        self, category: CategorySpec, size: Vec3, support: _Placed | None
    ) -> tuple[Vec3, int, None, _Placed, _WorldSurface] | None:
        """A spot on one of the support surfaces of ``support`` (or of a random support) that fits."""
        if support is None:
            options = [p for p in self.placed if p.spec.category in category.supports_in(True)]
            if not options:
                return None
            support = options[int(self.rng.integers(len(options)))]
        k = support.k
        hx, hy = _half_xy(size, k)
        fitting = [s for s in self.surfaces(support) if s.fits(hx, hy, size[2])]
        if not fitting:
            return None
        surface = fitting[int(self.rng.integers(len(fitting)))]
        x0, y0, x1, y1 = surface.rect
        x = _uniform(self.rng, x0 + hx + _SURFACE_MARGIN_M, x1 - hx - _SURFACE_MARGIN_M)
        y = _uniform(self.rng, y0 + hy + _SURFACE_MARGIN_M, y1 - hy - _SURFACE_MARGIN_M)
        return (x, y, surface.z), k, None, support, surface

    def surfaces(self, support: _Placed) -> list[_WorldSurface]:
        """The support surfaces of a placed object in the world frame (cached)."""
        key = support.spec.instance_id
        if key not in self._surface_cache:
            out = []
            top_limit = self.config.wall_height_m - 0.05
            for s in support_surfaces(support.category, support.size):
                part = PartBox((s.min_xy[0], s.min_xy[1], s.z), (s.max_xy[0], s.max_xy[1], s.z), (0.0, 0.0, 0.0))
                lo, hi = _world_aabbs((part,), support.spec.position, support.k)
                z = float(lo[0, 2])
                top = min(top_limit, z + s.clear_m) if s.clear_m is not None else top_limit
                out.append(
                    _WorldSurface(
                        (float(lo[0, 0]), float(lo[0, 1]), float(hi[0, 0]), float(hi[0, 1])), z, top, s.is_level
                    )
                )
            self._surface_cache[key] = out
        return self._surface_cache[key]

    def _reserved_box(
        self,
        category: CategorySpec,
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
        side: int | None,
        support: _Placed | None,
        clearance: float,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """The box an object at ``lo..hi`` reserves (with a wall item's view zone), or None when it
        leaves the room or meets something."""
        ix0, iy0, ix1, iy1 = self.interior
        eps = 1e-9
        if support is None and (lo[0] < ix0 - eps or lo[1] < iy0 - eps or hi[0] > ix1 + eps or hi[1] > iy1 + eps):
            return None
        if support is None and self._notches and self._in_notch(lo, hi):
            return None
        if category.placement is Placement.WALL and side is not None:
            lo, hi = self._with_wall_zone(lo, hi, side)
        if self._collides(lo, hi, clearance, support.spec.instance_id if support else None):
            return None
        return lo, hi

    def _try(
        self,
        category: CategorySpec,
        size: Vec3,
        colour: str,
        state: str | None,
        position: Vec3,
        k: int,
        side: int | None,
        support: _Placed | None,
        surface: _WorldSurface | None = None,
    ) -> _Placed | None:
        """Place one instance at ``position`` if it fits (inside ``surface`` when given); None otherwise."""
        on_floor = category.placement in (Placement.FLOOR_WALL, Placement.FLOOR_FREE) and support is None
        clearance = self.config.clearance_m if on_floor else _SMALL_CLEARANCE_M
        hx, hy = _half_xy(size, k)
        px, py, pz = position
        nominal_lo, nominal_hi = np.array([px - hx, py - hy, pz]), np.array([px + hx, py + hy, pz + size[2]])
        if self._reserved_box(category, nominal_lo, nominal_hi, side, support, clearance) is None:
            return None  # cheap early rejection: the parts' box contains the nominal body
        parts = build_parts(category, size, colour, state)
        lo_parts, hi_parts = _world_aabbs(parts, position, k)
        if surface is not None and not surface.holds(lo_parts.min(axis=0), hi_parts.max(axis=0)):
            return None
        reserved = self._reserved_box(category, lo_parts.min(axis=0), hi_parts.max(axis=0), side, support, clearance)
        if reserved is None:
            return None
        zone_lo, zone_hi = reserved
        if support is None and category.blocks_walking:
            grid = self._blocked.copy()
            self._paint(grid, [(tuple(a), tuple(b)) for a, b in zip(lo_parts.tolist(), hi_parts.tolist())])
            if not self._walkable(grid):
                return None
            self._blocked = grid
        spec = self.builder.make_object(
            category,
            self.room_index,
            colour,
            state,
            position,
            k,
            parts,
            lo_parts,
            hi_parts,
            support.spec.instance_id if support else None,
        )
        placed = _Placed(spec, category, size, side)
        self._register(placed, zone_lo, zone_hi)
        return placed

    def furnish(self) -> None:
        """Place the anchors of the room type, then (dense houses) a kitchen island and the dense
        anchors, then the random extras, then the clutter on the support surfaces."""
        rng = self.rng
        for anchor in self.room_type.anchors:
            self._place_anchor(anchor)
        if (
            self.room_type.name == "kitchen"
            and self.config.kitchen_island_probability > 0.0
            and rng.random() < self.config.kitchen_island_probability
        ):
            self._place_kitchen_island()
        if self.dense:
            for anchor in dense_anchors(self.room_type.name):
                self._place_anchor(anchor)
        dense = self.dense
        room = self.room_type.name
        ix0, iy0, ix1, iy1 = self.interior
        area = (ix1 - ix0) * (iy1 - iy0) if self.is_rectangle else self.floor_area_m2
        expected = self.config.object_density * area * self.room_type.extras_per_m2
        wanted = int(rng.poisson(expected))
        pool = [
            c
            for c in CATEGORIES
            if c.weight_in(room, dense) > 0 and c.placement not in (Placement.DOORWAY, Placement.EXTERIOR_WALL)
        ]
        added = 0
        while added < wanted:
            feasible = [
                c
                for c in pool
                if c.name not in self._exhausted
                and self.count(c.name) < c.max_in_room(dense)
                and (
                    c.placement is not Placement.SUPPORT
                    or any(p.spec.category in c.supports_in(dense) for p in self.placed)
                )
            ]
            if not feasible:
                break
            pick = feasible[_weighted_index([c.weight_in(room, dense) for c in feasible], float(rng.random()))]
            if self.place(pick, self.config.extra_attempts) is None:
                self._exhausted.add(pick.name)
            else:
                added += 1
        if self.config.clutter_per_m2 > 0.0:
            self.clutter()

    def _place_anchor(self, anchor: AnchorSpec) -> None:
        """Place one anchor entry of the room (its count, relative to its reference)."""
        rng = self.rng
        if rng.random() >= anchor.probability:
            return
        count = int(rng.integers(anchor.count[0], anchor.count[1] + 1))
        alternatives = [get_category(anchor.categories[int(i)]) for i in rng.permutation(len(anchor.categories))]
        ref = self.first(anchor.reference) if anchor.reference is not None else None
        if anchor.reference is not None and ref is None:
            return
        if anchor.relation is Relation.AROUND and ref is not None:
            self.place_around(alternatives[0], ref, count, anchor.gap_m)
            return
        if (
            self.config.floating_sofa_probability > 0.0
            and self.room_type.name == "living room"
            and anchor.relation is Relation.PLACE
            and alternatives[0].name == "sofa"
            and rng.random() < self.config.floating_sofa_probability
            and self._place_free_standing(alternatives[0], self.config.anchor_attempts) is not None
        ):
            count -= 1
        for _ in range(count):
            for category in alternatives:  # the first that fits: a shower where no bathtub fits
                if self.place(category, self.config.anchor_attempts, anchor.relation, ref, anchor.gap_m):
                    break

    def _place_free_standing(self, category: CategorySpec, attempts: int) -> _Placed | None:
        """A wall-standing category (a sofa) free in the room: its back 0.8–1.6 m from a wall (an
        open-plan opening when the room has one), facing away from it."""
        rng = self.rng
        sides = self.open_sides or list(range(len(self._walls)))
        for attempt in range(attempts):
            side = sides[int(rng.integers(len(sides)))]
            size, colour, state = self._sample(category, attempt / attempts)
            d, w, _ = size
            _, lo, hi, _ = self._side_geometry(side)
            if hi - lo < w:
                continue
            along = _uniform(rng, lo + w / 2.0, hi - w / 2.0)
            x, y = self._point_on_side(side, along, float(rng.uniform(0.8, 1.6)) + d / 2.0)
            placed = self._try(category, size, colour, state, (x, y, 0.0), (self._walls[side].side + 1) % 4, None, None)
            if placed is not None:
                return placed
        return None

    def _place_kitchen_island(self) -> None:
        """A kitchen island in the middle of the kitchen and 2–3 stools in front of it."""
        island = self.place(get_category("kitchen island"), self.config.anchor_attempts)
        if island is None:
            return
        stool = get_category("stool")
        for _ in range(int(self.rng.integers(2, 4))):
            self.place(stool, self.config.extra_attempts, Relation.IN_FRONT_OF, island, (0.05, 0.15))

    def clutter(self) -> None:
        """Put small things on and in the furniture: on each support surface, Poisson
        ``clutter_per_m2 × area`` of them, each drawn by its dense weight in the room among the
        categories that may stand on that support and fit under the surface's free height."""
        rng = self.rng
        room = self.room_type.name
        small = [c for c in CATEGORIES if c.placement is Placement.SUPPORT and c.weight_in(room, True) > 0]
        for support in [p for p in self.placed if p.category.placement is not Placement.SUPPORT]:
            candidates = [c for c in small if support.spec.category in c.supports_in(True)]
            if not candidates:
                continue
            for surface in self.surfaces(support):
                wanted = int(rng.poisson(self.config.clutter_per_m2 * surface.area_m2))
                failed: set[str] = set()
                for _ in range(wanted):
                    feasible = [
                        c
                        for c in candidates
                        if c.name not in failed
                        and self.count(c.name) < c.max_in_room(True)
                        and surface.z + c.size.height_m[0] <= surface.top
                    ]
                    if not feasible:
                        break
                    pick = feasible[_weighted_index([c.weight_in(room, True) for c in feasible], float(rng.random()))]
                    if self._place_on_surface(pick, support, surface, self.config.extra_attempts) is None:
                        failed.add(pick.name)

    def _place_on_surface(
        self, category: CategorySpec, support: _Placed, surface: _WorldSurface, attempts: int
    ) -> _Placed | None:
        """One instance at a random spot of ``surface``: facing the support's front when its front
        matters (a picture frame, a laptop), else in any of the four yaws."""
        rng = self.rng
        for attempt in range(attempts):
            size, colour, state = self._sample(category, attempt / attempts)
            k = support.k if category.shape in _FACING_SHAPES else int(rng.integers(4))
            hx, hy = _half_xy(size, k)
            if not surface.fits(hx, hy, size[2]):
                continue
            x0, y0, x1, y1 = surface.rect
            x = _uniform(rng, x0 + hx + _SURFACE_MARGIN_M, x1 - hx - _SURFACE_MARGIN_M)
            y = _uniform(rng, y0 + hy + _SURFACE_MARGIN_M, y1 - hy - _SURFACE_MARGIN_M)
            placed = self._try(category, size, colour, state, (x, y, surface.z), k, None, support, surface)
            if placed is not None:
                return placed
        return None


@dataclass(frozen=True, slots=True)
class _WorldSurface:
    """A support surface in the world frame: ``rect`` its footprint, ``z`` its height, ``top`` the
    highest a thing on it may reach, ``is_level`` whether it is a shelf level inside the support."""

    rect: RectXY
    z: float
    top: float
    is_level: bool

    @property
    def area_m2(self) -> float:
        return (self.rect[2] - self.rect[0]) * (self.rect[3] - self.rect[1])

    def fits(self, hx: float, hy: float, height: float) -> bool:
        """Whether a body of half extents ``hx, hy`` and ``height`` fits on it."""
        x0, y0, x1, y1 = self.rect
        margin = 2 * _SURFACE_MARGIN_M
        return x1 - x0 >= 2 * hx + margin and y1 - y0 >= 2 * hy + margin and self.z + height <= self.top

    def holds(self, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> bool:
        """Whether a box ``lo..hi`` standing on it stays within its footprint and free height."""
        x0, y0, x1, y1 = self.rect
        eps = 1e-9
        return lo[0] >= x0 - eps and lo[1] >= y0 - eps and hi[0] <= x1 + eps and hi[1] <= y1 + eps and hi[2] <= self.top


#: Shapes placed facing the front of their support (their front is what one looks at).
_FACING_SHAPES = frozenset(
    {
        Shape.FRAME,
        Shape.SCREEN,
        Shape.LAPTOP,
        Shape.DESK_LAMP,
        Shape.ROUTER,
        Shape.COFFEE_MAKER,
        Shape.MICROWAVE,
        Shape.TOASTER,
        Shape.PRINTER,
        Shape.TOWER,
        Shape.KNIFE_BLOCK,
        Shape.CLOCK,
        Shape.KETTLE,
        Shape.BLENDER,
        Shape.CAN,
    }
)
#: Distance kept between a small thing and the edge of its surface.
_SURFACE_MARGIN_M = 0.005


class _HouseBuilder:
    """Assembles a house: doors, windows, furniture, then walls, frames, floors and ceiling."""

    def __init__(
        self,
        rng: np.random.Generator,
        config: HouseConfig,
        polygons: list[Polygon],
        types: list[str],
        plans: list[_DoorwayPlan],
    ) -> None:
        self.rng = rng
        self.config = config
        self.polygons = polygons
        self.rects = [_bbox(p) for p in polygons]
        self.types = types
        self.plans = plans
        self.objects: list[ObjectSpec] = []
        self._next_id = 1
        # Wall openings by wall line (axis, line): (along_lo, along_hi, z_lo, z_hi, doorway index or
        # None for a window); a window keeps wall below and above it, a doorway gets a door frame
        # (an open-plan opening spans the full height and gets none).
        self._openings: dict[tuple[str, float], list[tuple[float, float, float, float, int | None]]] = {}

    def _new_id(self) -> int:
        value = self._next_id
        self._next_id += 1
        return value

    def make_object(
        self,
        category: CategorySpec,
        room_index: int,
        colour: str,
        state: str | None,
        position: Vec3,
        k: int,
        parts: tuple[PartBox, ...],
        lo_parts: NDArray[np.float64],
        hi_parts: NDArray[np.float64],
        support_id: int | None,
    ) -> ObjectSpec:
        """Create an object with the next instance id from its local parts and their world corners."""
        instance_id = self._new_id()
        boxes = tuple(
            SceneBox(
                tuple((a + b) / 2.0 for a, b in zip(lo, hi)),
                tuple((b - a) / 2.0 for a, b in zip(lo, hi)),
                part.rgb,
                instance_id,
                part.emissive,
            )
            for lo, hi, part in zip(lo_parts.tolist(), hi_parts.tolist(), parts)
        )
        spec = ObjectSpec(
            instance_id,
            category.name,
            room_index,
            ObjectAttributes(colour, state),
            (float(position[0]), float(position[1]), float(position[2])),
            k,
            tuple(lo_parts.min(axis=0).tolist()),
            tuple(hi_parts.max(axis=0).tolist()),
            boxes,
            support_id,
        )
        self.objects.append(spec)
        return spec

    def build(self, seed: int, rooms: tuple[RoomSpec, ...]) -> House:
        """Run every stage and return the house."""
        furnishers = [_RoomFurnisher(self, i) for i in range(len(self.rects))]
        for index, plan in enumerate(self.plans):
            for room in (plan.room_a, plan.room_b):
                if room is not None:
                    furnishers[room].add_doorway(plan)
            width = plan.width_m(self.config)
            top = self.config.wall_height_m if plan.open_plan else self.config.doorway_height_m
            self._add_opening(
                plan.axis, plan.line, plan.centre - width / 2.0, plan.centre + width / 2.0, 0.0, top, index
            )
        for plan in self.plans:
            if plan.door_state is not None:
                self._add_door(plan, furnishers)
        for i, furnisher in enumerate(furnishers):
            if self.room_type(i).has_windows:
                self._add_windows(i, furnisher)
        for furnisher in furnishers:
            furnisher.furnish()
        background = self._background(rooms)
        doorways = tuple(
            DoorwaySpec(
                i,
                (p.centre, p.line) if p.axis == "x" else (p.line, p.centre),
                p.axis,
                p.width_m(self.config),
                self.config.wall_height_m if p.open_plan else self.config.doorway_height_m,
                p.room_a,
                p.room_b,
                p.on_tree,
                p.door_id,
                p.frame_id,
            )
            for i, p in enumerate(self.plans)
        )
        return House(seed, self.config, rooms, doorways, tuple(self.objects), tuple(background))

    def room_type(self, index: int) -> RoomTypeSpec:
        return get_room_type(self.types[index])

    def _add_opening(
        self, axis: str, line: float, lo: float, hi: float, z0: float, z1: float, doorway: int | None
    ) -> None:
        self._openings.setdefault((axis, round(line, 6)), []).append((lo, hi, z0, z1, doorway))

    def _add_door(self, plan: _DoorwayPlan, furnishers: list[_RoomFurnisher]) -> None:
        """Hang the door of ``plan``: closed in the wall plane, or open into the first room of
        ``plan.swing_rooms`` where its panel meets no other door and blocks no way to a doorway
        (else the doorway stays without a door). With ``half_open_door_probability`` an open door
        is first tried ajar (60°), then fully open."""
        category = get_category("door")
        width = round(self.config.doorway_width_m - 2 * _JAMB_M - 0.01, 6)
        size = (0.04, width, round(self.config.doorway_height_m - 0.02, 6))
        colour = category.palette[int(self.rng.integers(len(category.palette)))]
        variants = [build_parts(category, size, colour, plan.door_state)]
        if (
            plan.door_state == "open"
            and self.config.half_open_door_probability > 0.0
            and self.rng.random() < self.config.half_open_door_probability
        ):
            variants.insert(0, build_ajar_door(size, colour, _AJAR_DEG))
        rooms = plan.swing_rooms if plan.door_state == "open" else (plan.room_a,)
        for room in rooms:
            k = self._door_yaw(plan, room)
            position = (plan.line, plan.centre, 0.0) if plan.axis == "y" else (plan.centre, plan.line, 0.0)
            for parts in variants:
                lo, hi = _world_aabbs(parts, position, k)
                if plan.door_state == "open" and not furnishers[room].accepts_door(lo, hi):
                    continue
                spec = self.make_object(category, room, colour, plan.door_state, position, k, parts, lo, hi, None)
                plan.door_id = spec.instance_id
                if plan.door_state == "open":
                    furnishers[room].add_fixed(spec, category, size, None)
                return
        plan.door_state = None

    def _door_yaw(self, plan: _DoorwayPlan, room: int) -> int:
        """Quarter turns of a door in ``plan`` whose front faces into ``room``."""
        if len(self.polygons[room]) == 4:
            x0, y0, x1, y1 = self.rects[room]
            if plan.axis == "y":
                return 0 if (x0 + x1) / 2.0 > plan.line else 2
            return 1 if (y0 + y1) / 2.0 > plan.line else 3
        for edge in _polygon_edges(self.polygons[room]):
            if edge.axis == plan.axis and abs(edge.line - plan.line) < 1e-6 and edge.lo <= plan.centre <= edge.hi:
                return (edge.side + 1) % 4  # the front faces inwards, against the wall's outward side
        raise ConfigError(f"doorway at {plan.axis}={plan.line} is in no wall of room {room}")

    def _add_windows(self, room: int, furnisher: _RoomFurnisher) -> None:
        category = get_category("window")
        t = self.config.wall_thickness_m
        for side, edge in _exterior_edges(self.polygons[room], _outline(self.rects)):
            axis, line, lo, hi = edge.axis, edge.line, edge.lo, edge.hi
            length = hi - lo
            n_windows = int(length >= 1.8) + int(length >= 4.5 and self.rng.random() < 0.6)
            taken = [(o[0], o[1]) for o in self._openings.get((axis, round(line, 6)), [])]
            for _ in range(n_windows):
                for _attempt in range(10):
                    width = round(float(self.rng.uniform(*category.size.width_m)), 3)
                    height = round(float(self.rng.uniform(*category.size.height_m)), 3)
                    sill = round(float(self.rng.uniform(*category.mount_z_m)), 3)
                    margin = t / 2.0 + 0.25 + width / 2.0
                    if hi - lo < 2 * margin or sill + height > self.config.wall_height_m - 0.2:
                        continue
                    centre = round(_uniform(self.rng, lo + margin, hi - margin), 3)
                    a, b = centre - width / 2.0, centre + width / 2.0
                    if any(a < tb + 0.4 and b > ta - 0.4 for ta, tb in taken):
                        continue
                    colour = category.palette[int(self.rng.integers(len(category.palette)))]
                    size = (round(t + 0.04, 6), width, height)
                    position = (centre, line, sill) if axis == "x" else (line, centre, sill)
                    k = (edge.side + 1) % 4
                    parts = build_parts(category, size, colour, None)
                    lo_p, hi_p = _world_aabbs(parts, position, k)
                    spec = self.make_object(category, room, colour, None, position, k, parts, lo_p, hi_p, None)
                    furnisher.add_fixed(spec, category, size, side, _WINDOW_SILL_ALLOWANCE_M)
                    if self.config.long_tail:  # nothing reaches into its frame or sill (below the allowance)
                        furnisher.add_hard([(p.min_corner, p.max_corner) for p in spec.parts])
                    self._add_opening(axis, line, a, b, sill, sill + height, None)
                    taken.append((a, b))
                    break

    def _background(self, rooms: tuple[RoomSpec, ...]) -> list[BackgroundSpec]:
        config = self.config
        t, h = config.wall_thickness_m, config.wall_height_m
        wall_rgb = _WALL_COLOURS[int(self.rng.integers(len(_WALL_COLOURS)))]
        lines: dict[tuple[str, float], list[tuple[float, float]]] = {}
        for polygon in self.polygons:
            for edge in _polygon_edges(polygon):
                lines.setdefault((edge.axis, round(edge.line, 6)), []).append((edge.lo, edge.hi))
        background: list[BackgroundSpec] = []
        for key in sorted(lines):
            axis, line = key
            for run_lo, run_hi in _merge_intervals(lines[key]):
                openings = sorted(
                    o for o in self._openings.get(key, []) if o[0] >= run_lo - 1e-6 and o[1] <= run_hi + 1e-6
                )
                wall_id = self._new_id()
                boxes: list[tuple[float, float, float, float, float]] = []
                # Runs along x cover the corners; runs along y stop at the x runs' faces. Both
                # reach _CORNER_OVERLAP_M into the wall they meet, so no two walls share a face
                # plane (coplanar faces of different ids would z-fight in a GL renderer).
                end_extension = t / 2.0 - _CORNER_OVERLAP_M if axis == "x" else -(t / 2.0 - _CORNER_OVERLAP_M)
                cursor = run_lo - end_extension
                for lo, hi, z0, z1, doorway in openings:
                    if lo > cursor:
                        boxes.append((cursor, lo, 0.0, h, t))
                    if z0 > 0:
                        boxes.append((lo, hi, 0.0, z0, t))
                    if doorway is None:
                        boxes.append((lo, hi, z1, h, t))
                    cursor = hi
                boxes.append((cursor, run_hi + end_extension, 0.0, h, t))
                parts = tuple(_line_box(axis, line, a, b, z0, z1, th, wall_rgb, wall_id) for a, b, z0, z1, th in boxes)
                background.append(BackgroundSpec(wall_id, BackgroundKind.WALL, None, parts))
        for plan in self.plans:
            if plan.open_plan:
                plan.frame_id = None
                continue
            frame_id = self._new_id()
            lo = plan.centre - config.doorway_width_m / 2.0
            hi = plan.centre + config.doorway_width_m / 2.0
            th = t + 0.02
            dh = config.doorway_height_m
            parts = (
                _line_box(plan.axis, plan.line, lo, hi, dh, h, th, _TRIM_RGB, frame_id),
                _line_box(plan.axis, plan.line, lo, lo + _JAMB_M, 0.0, dh, th, _TRIM_RGB, frame_id),
                _line_box(plan.axis, plan.line, hi - _JAMB_M, hi, 0.0, dh, th, _TRIM_RGB, frame_id),
            )
            plan.frame_id = frame_id
            background.append(BackgroundSpec(frame_id, BackgroundKind.DOOR_FRAME, None, parts))
        for room in rooms:
            floor_id = self._new_id()
            boxes_of_floor = tuple(
                SceneBox(
                    ((x0 + x1) / 2.0, (y0 + y1) / 2.0, -0.025),
                    ((x1 - x0) / 2.0, (y1 - y0) / 2.0, 0.025),
                    get_room_type(room.room_type).floor_rgb,
                    floor_id,
                )
                for x0, y0, x1, y1 in room.pieces_xy  # one box, two for an L-shaped room
            )
            background.append(BackgroundSpec(floor_id, BackgroundKind.FLOOR, room.index, boxes_of_floor))
        ceiling_id = self._new_id()
        ox0, oy0, ox1, oy1 = _outline(self.rects)
        ceiling = SceneBox(
            ((ox0 + ox1) / 2.0, (oy0 + oy1) / 2.0, h + 0.025),
            ((ox1 - ox0) / 2.0 + t / 2.0, (oy1 - oy0) / 2.0 + t / 2.0, 0.025),
            _CEILING_RGB,
            ceiling_id,
        )
        background.append(BackgroundSpec(ceiling_id, BackgroundKind.CEILING, None, (ceiling,)))
        return background


#: How far a wall run reaches into the perpendicular wall it meets (see ``_background``).
_CORNER_OVERLAP_M = 1e-3


def _merge_intervals(intervals: list[tuple[float, float]]) -> list[tuple[float, float]]:
    merged: list[list[float]] = []
    for lo, hi in sorted(intervals):
        if merged and lo <= merged[-1][1] + 1e-6:
            merged[-1][1] = max(merged[-1][1], hi)
        else:
            merged.append([lo, hi])
    return [(a, b) for a, b in merged]


def _line_box(
    axis: str, line: float, a: float, b: float, z0: float, z1: float, thickness: float, rgb: Any, instance_id: int
) -> SceneBox:
    """A box spanning ``[a, b]`` along ``axis`` on the wall line, ``thickness`` across it."""
    if axis == "x":
        return SceneBox(
            ((a + b) / 2.0, line, (z0 + z1) / 2.0), ((b - a) / 2.0, thickness / 2.0, (z1 - z0) / 2.0), rgb, instance_id
        )
    return SceneBox(
        (line, (a + b) / 2.0, (z0 + z1) / 2.0), (thickness / 2.0, (b - a) / 2.0, (z1 - z0) / 2.0), rgb, instance_id
    )
