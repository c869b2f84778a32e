"""The floor plan of an embedded house (:func:`floor_plan`): what the maps of :mod:`obsgraph.viz` draw.

>>> from obsgraph.envs.embedded.house import generate_house
>>> house = generate_house(3)
>>> plan = floor_plan(house)
>>> [r.name for r in plan.rooms] == [r.name for r in house.rooms] and plan.bounds_xy == house.bounds_xy
True
"""

from __future__ import annotations

from obsgraph.core.plan import FloorPlan, PlanBox, PlanItem, PlanRoom
from obsgraph.envs.embedded.catalog import BackgroundKind
from obsgraph.envs.embedded.house import House
from obsgraph.envs.embedded.scene import SceneBox

__all__ = ["MAX_BOTTOM_Z_M", "floor_plan"]

#: Parts of furniture and door frames whose bottom is above this height are left out of the
#: plan (lintels would hide the doorways, wall shelves the things below them).
MAX_BOTTOM_Z_M = 2.0

#: Categories drawn but not named on a map.
_UNLABELLED = frozenset({"door"})


def _box(part: SceneBox) -> PlanBox:
    (x0, y0, _), (x1, y1, z1) = part.min_corner, part.max_corner
    return PlanBox((x0, y0), (x1, y1), z1, part.rgb)


def floor_plan(house: House) -> FloorPlan:
    """The plan of ``house``: its rooms' rectangles, its walls' and door frames' boxes, every object
    but the windows as furniture (doors unlabelled) and the windows' boxes.

    The bounds are :attr:`House.bounds_xy`; furniture and door-frame parts whose bottom is above
    :data:`MAX_BOTTOM_Z_M` are left out; every list keeps the house's order.
    """
    rooms = tuple(PlanRoom(r.name, r.room_type, r.polygon_xy) for r in house.rooms)
    walls = tuple(_box(p) for w in house.walls for p in w.parts)
    door_frames = tuple(
        _box(p)
        for b in house.background
        if b.kind is BackgroundKind.DOOR_FRAME
        for p in b.parts
        if p.min_corner[2] < MAX_BOTTOM_Z_M
    )
    furniture = tuple(
        PlanItem(
            o.category,
            (o.bbox_min[0], o.bbox_min[1]),
            (o.bbox_max[0], o.bbox_max[1]),
            tuple(_box(p) for p in o.parts if p.min_corner[2] < MAX_BOTTOM_Z_M),
            o.category not in _UNLABELLED,
        )
        for o in house.objects
        if o.category != "window"
    )
    windows = tuple(_box(p) for o in house.objects if o.category == "window" for p in o.parts)
    return FloorPlan(house.bounds_xy, rooms, walls, door_frames, furniture, windows)
