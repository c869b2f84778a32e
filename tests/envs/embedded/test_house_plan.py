"""The floor plan of an embedded house (envs/embedded/plan.py)."""

from __future__ import annotations

import numpy as np

from obsgraph.core.plan import FloorPlan
from obsgraph.envs.embedded.catalog import BackgroundKind
from obsgraph.envs.embedded.house import HouseConfig, generate_house
from obsgraph.envs.embedded.plan import floor_plan


def test_the_plan_holds_the_house_seen_from_above() -> None:
    house = generate_house(5, HouseConfig(n_rooms=6))
    plan = floor_plan(house)
    assert plan.bounds_xy == house.bounds_xy
    assert [(r.name, r.room_type) for r in plan.rooms] == [(r.name, r.room_type) for r in house.rooms]
    assert all(r.is_rectangle for r in plan.rooms)
    centres = np.array([r.centre_xy for r in house.rooms])
    for spec, room in zip(house.rooms, plan.rooms):
        assert room.contains(centres).tolist() == spec.contains(centres).tolist()
    assert len(plan.walls) == sum(len(w.parts) for w in house.walls)
    windows = [o for o in house.objects if o.category == "window"]
    assert windows and len(plan.windows) == sum(len(o.parts) for o in windows)
    assert [i.label for i in plan.furniture] == [o.category for o in house.objects if o.category != "window"]
    assert {i.label for i in plan.furniture if not i.labelled} == {"door"}
    frames = [p for b in house.background if b.kind is BackgroundKind.DOOR_FRAME for p in b.parts]
    assert 0 < len(plan.door_frames) < len(frames)  # the lintels are left out
    assert FloorPlan.from_json(plan.to_json()) == plan
