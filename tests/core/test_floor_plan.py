"""Floor-plan records: validation, room polygons, and the strict JSON document."""

from __future__ import annotations

import json

import numpy as np
import pytest
from helpers.json_damage import damaged
from hypothesis import HealthCheck, given, settings

from obsgraph.core.errors import FormatError
from obsgraph.core.plan import FloorPlan, PlanBox, PlanItem, PlanRoom

L_SHAPE = ((0.0, 0.0), (4.0, 0.0), (4.0, 2.0), (2.0, 2.0), (2.0, 4.0), (0.0, 4.0))


def make_plan() -> FloorPlan:
    table = PlanItem("table", (1.0, 1.0), (1.8, 1.6), (PlanBox((1.0, 1.0), (1.8, 1.6), 0.75, (0.6, 0.4, 0.2)),))
    door = PlanItem("door", (3.9, 0.5), (4.1, 1.4), (PlanBox((3.9, 0.5), (4.1, 1.4), 2.0, (0.5, 0.5, 0.5)),), False)
    return FloorPlan(
        (-0.1, -0.1, 6.1, 4.1),
        rooms=(
            PlanRoom("living room", "living room", L_SHAPE),
            PlanRoom("kitchen", "kitchen", ((4.0, 0.0), (6.0, 0.0), (6.0, 2.0), (4.0, 2.0))),
        ),
        walls=(PlanBox((-0.06, -0.06), (6.06, 0.06), 2.7, (0.9, 0.9, 0.9)),),
        door_frames=(PlanBox((3.95, 0.45), (4.05, 0.5), 2.1, (0.95, 0.95, 0.9)),),
        furniture=(table, door),
        windows=(PlanBox((1.0, 4.0), (2.0, 4.06), 2.0, (0.7, 0.8, 0.9)),),
    )


def test_a_plan_round_trips_through_json_exactly(tmp_path) -> None:
    plan = make_plan()
    text = plan.to_json()
    assert json.loads(text)["format"] == "obsgraph-floor-plan" and json.loads(text)["version"] == 1
    assert FloorPlan.from_json(text) == plan and FloorPlan.from_json_dict(plan.to_json_dict()) == plan
    plan.save(tmp_path / "plan.json")
    assert FloorPlan.load(tmp_path / "plan.json") == plan
    assert plan.to_json() == FloorPlan.from_json(text).to_json()  # deterministic


@pytest.mark.parametrize(
    "change",
    [
        lambda d: d.update(format="obsgraph-house"),
        lambda d: d.update(version=2),
        lambda d: d.update(extra=1),
        lambda d: d.pop("walls"),
        lambda d: d["rooms"][0].update(name=3),
        lambda d: d["rooms"][0].update(polygon_xy=[[0, 0], [1, 1]]),
        lambda d: d["furniture"][0].update(labelled="yes"),
        lambda d: d["furniture"][0]["parts"][0].update(top_z="0.75"),
        lambda d: d["walls"][0].update(rgb=[2.0, 0.0, 0.0]),
        lambda d: d["walls"][0].update(min_xy=[7.0, 0.0]),
        lambda d: d.update(bounds_xy=[1.0, 0.0, 0.0, 1.0]),
        lambda d: d["rooms"][1].update(name="living room"),
    ],
)
def test_a_broken_document_is_a_format_error(change) -> None:
    document = make_plan().to_json_dict()
    change(document)
    with pytest.raises(FormatError):
        FloorPlan.from_json_dict(document)


def test_not_json_is_a_format_error(tmp_path) -> None:
    for text in ("", "[1]", "{", json.dumps({"format": "obsgraph-floor-plan", "version": 1})):
        with pytest.raises(FormatError):
            FloorPlan.from_json(text)
    with pytest.raises(FormatError):
        FloorPlan.load(tmp_path / "missing.json")
    with pytest.raises(FormatError):
        FloorPlan.from_json_dict({"format": "obsgraph-floor-plan", "bounds_xy": {1, 2}})


def test_room_polygons_contain_their_inside_and_outline() -> None:
    room = PlanRoom("living room", "living room", L_SHAPE)
    points = np.array([[1.0, 1.0], [3.0, 1.0], [1.0, 3.0], [3.0, 3.0], [0.0, 2.0], [2.0, 3.0], [4.5, 1.0], [-0.1, 0.0]])
    assert room.contains(points).tolist() == [True, True, True, False, True, True, False, False]
    assert room.contains(np.zeros((2, 3, 2))).shape == (2, 3)
    assert not room.is_rectangle and make_plan().rooms[1].is_rectangle
    assert room.centre_xy == (2.0, 2.0) and room.min_xy == (0.0, 0.0) and room.max_xy == (4.0, 4.0)
    plan = make_plan()
    assert plan.room_at((5.0, 1.0)).name == "kitchen" and plan.room_at((3.0, 3.0)) is None
    assert plan.furniture[0].centre_xy == pytest.approx((1.4, 1.3)) and plan.size_m == pytest.approx((6.2, 4.2))


@pytest.mark.parametrize(
    "build",
    [
        lambda: PlanBox((1.0, 0.0), (0.0, 1.0), 1.0, (0.0, 0.0, 0.0)),
        lambda: PlanBox((0.0, 0.0), (1.0, float("nan")), 1.0, (0.0, 0.0, 0.0)),
        lambda: PlanItem("", (0.0, 0.0), (1.0, 1.0)),
        lambda: PlanRoom("hall", "hallway", ((0.0, 0.0), (1.0, 0.0))),
        lambda: FloorPlan((0.0, 0.0, 0.0, 1.0)),
    ],
)
def test_bad_records_are_refused(build) -> None:
    with pytest.raises(FormatError):
        build()


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(damaged(make_plan().to_json()))
def test_a_damaged_plan_reads_or_is_a_format_error(text: str) -> None:
    try:
        plan = FloorPlan.from_json(text)
    except FormatError:
        return
    assert isinstance(plan, FloorPlan)
