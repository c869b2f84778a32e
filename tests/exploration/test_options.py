"""The exploration option set: activation rules for every combination, ids and lookups, what each
option shows (descriptions, projected views with retrieved views first, the map), and
resolve_choice (precomputed targets for frontier and room options, computed refinement targets)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from obsgraph.core import (
    ConfigError,
    FormatError,
    Intrinsics,
    MoveTo,
    NavigationError,
    NodeNotFound,
    Observation,
    Pose,
    camera_pose_from_yaw_pitch,
    config_from_dict,
    config_to_dict,
    room_id,
    view_id,
)
from obsgraph.exploration.frontiers import Frontier, FrontierRegion
from obsgraph.exploration.occupancy import OccupancyConfig, OccupancyGrid, OccupancyGridState
from obsgraph.exploration.options import (
    ExplorationOption,
    OptionSet,
    OptionSetConfig,
    RoomContext,
    ViewData,
    build_option_set,
    resolve_choice,
)
from obsgraph.exploration.room_exploration import room_exploration_targets
from obsgraph.perception.segmentation import OracleSegmenter

AGENT_XY = (1.05, 2.05)
INTRINSICS = Intrinsics.from_hfov(160, 120, 90.0)
STOVE_ID = 21
STOVE_XY = np.array([4.5, 2.0])


@dataclass(frozen=True)
class Request:
    """What a reasoner's refinement request carries."""

    view_id: str
    region_description: str
    strategy: str


def open_room() -> OccupancyGrid:
    """8 m × 4 m walled room of 0.1 m cells; x < 3 m explored; the agent at (1.05, 2.05)."""
    occupied = np.zeros((40, 80), np.int32)
    occupied[[0, -1], :] = 2
    occupied[:, [0, -1]] = 2
    explored = np.zeros((40, 80), bool)
    explored[:, :30] = True
    state = OccupancyGridState(
        OccupancyConfig(), (0.0, 0.0, 8.0, 4.0), np.ones((40, 80), np.int32), occupied, explored, agent_xy=AGENT_XY
    )
    return OccupancyGrid.from_state(state)


def floor_view(index: int, yaw: float, labels: tuple[str, ...] = ("stove",)) -> ViewData:
    """A view 1.5 m high tilted 30° down over the bare floor; the floor disc of 0.25 m around
    STOVE_XY carries the stove's instance id."""
    pose = camera_pose_from_yaw_pitch([2.0, 2.0, 1.5], yaw, math.radians(-30.0))
    u = (np.arange(INTRINSICS.width) + 0.5 - INTRINSICS.cx) / INTRINSICS.fx
    v = (np.arange(INTRINSICS.height) + 0.5 - INTRINSICS.cy) / INTRINSICS.fy
    rays = np.stack(np.broadcast_arrays(u[None, :], v[:, None], 1.0), axis=-1) @ pose.rotation.T
    with np.errstate(divide="ignore"):
        depth = np.where(rays[..., 2] < 0, -1.5 / rays[..., 2], 0.0)
    floor_xy = pose.translation[:2] + depth[..., None] * rays[..., :2]
    ids = np.where((depth > 0) & (np.hypot(*(floor_xy - STOVE_XY).transpose(2, 0, 1)) <= 0.25), STOVE_ID, 0)
    rgb = np.full((INTRINSICS.height, INTRINSICS.width, 3), 90, np.uint8)
    observation = Observation(rgb, depth.astype(np.float32), pose, INTRINSICS, instance_ids=ids.astype(np.int32))
    return ViewData(view_id(index), observation, labels)


def frontier(identifier: int, target_xy: tuple[float, float], image: bool, previous: bool = False) -> Frontier:
    region = FrontierRegion(
        cells_rc=np.array([[20, int(target_xy[0] * 10)]]),
        centroid_xy=target_xy,
        direction_xy=(1.0, 0.0),
        target_xy=target_xy,
        target_yaw=0.25,
        area_m2=0.5,
    )
    picture = np.full((12, 16, 3), identifier, np.uint8) if image else None
    return Frontier(identifier, region, 0, Pose.identity(), picture, matched_previous_choice=previous)


@pytest.fixture(scope="module")
def grid() -> OccupancyGrid:
    return open_room()


@pytest.fixture(scope="module")
def kitchen(grid: OccupancyGrid) -> RoomContext:
    room = np.ones((40, 80), bool)
    targets = room_exploration_targets(grid, room, AGENT_XY)
    return RoomContext(room_id(2), "kitchen", room, targets, views=(floor_view(4, 0.3),), object_labels=("stove",))


FRONTIERS = (frontier(3, (6.05, 2.05), image=True), frontier(5, (0.55, 2.05), image=False, previous=True))


# ------------------------------------------------------------------------------ activation


@pytest.mark.parametrize("retrieved_rooms", [(), (2,), (7,), (7, 2)])
@pytest.mark.parametrize("in_room", [False, True])
@pytest.mark.parametrize("with_views", [False, True])
def test_activation_rules(
    grid: OccupancyGrid, kitchen: RoomContext, retrieved_rooms: tuple[int, ...], in_room: bool, with_views: bool
) -> None:
    views = (floor_view(12, 0.0),) if with_views else ()
    options = build_option_set(
        FRONTIERS, [room_id(r) for r in retrieved_rooms], kitchen if in_room else None, views, grid, AGENT_XY, 0.0
    )
    room_active = in_room and 2 in retrieved_rooms
    expected = ("frontier",) + (("room_exploration",) if room_active else ())
    expected += ("view_refinement",) if with_views else ()
    assert options.activated_kinds == expected
    assert [o.option_id for o in options.of_kind("frontier")] == ["F3", "F5"]
    assert len(options.of_kind("room_exploration")) == (len(kitchen.targets) if room_active else 0)
    assert [o.option_id for o in options.of_kind("view_refinement")] == (["V12"] if with_views else [])
    assert options.ids == tuple(o.option_id for o in options.options)


def test_frontiers_are_always_activated_even_without_frontiers(grid: OccupancyGrid) -> None:
    options = build_option_set((), (), None, (), grid, AGENT_XY, 0.0)
    assert options.activated_kinds == ("frontier",) and options.options == ()


# --------------------------------------------------------------------------- presentation


def test_ids_lookups_and_descriptions(grid: OccupancyGrid, kitchen: RoomContext) -> None:
    options = build_option_set(
        FRONTIERS, [room_id(2)], kitchen, [floor_view(12, 0.0, ("stove", "kettle"))], grid, AGENT_XY, 0.0
    )
    f3 = options.get(" f3 ")
    assert f3.kind == "frontier" and f3.target_xy == (6.05, 2.05) and f3.target_yaw == 0.25
    assert f3.description == "frontier F3, 5.0 m away, ahead, towards unexplored space"
    assert len(f3.images) == 1 and f3.images[0][0, 0, 0] == 3
    f5 = options.get("F5")
    assert "behind" in f5.description and "heading to" in f5.description and f5.images == ()
    e1 = options.get("E1")
    assert e1.kind == "room_exploration" and e1.labels == ("stove",) and e1.source_ids[0] == "R2"
    assert e1.description.startswith("unexplored part E1 of the kitchen (")
    v12 = options.get("V12")
    assert v12.description == "retrieved view V12 showing: stove, kettle" and v12.target_xy is None
    assert np.array_equal(v12.images[0], options.get_view("v12").observation.rgb)
    assert options.has("e1") and not options.has("F4") and options.find("R2") is None
    with pytest.raises(NodeNotFound, match="F3, F5"):
        options.get("F9")
    with pytest.raises(NodeNotFound):
        options.get_view("F3")
    assert options.get("F3").get_target() == (6.05, 2.05, 0.25)
    with pytest.raises(FormatError):
        options.get("V12").get_target()


def test_room_views_retrieved_first_and_only_while_needed(grid: OccupancyGrid, kitchen: RoomContext) -> None:
    # The room's view V4 (yaw 0.3) shows no cluster that the retrieved view V12 (yaw 0) misses: unused.
    options = build_option_set((), [room_id(2)], kitchen, [floor_view(12, 0.0)], grid, AGENT_XY, 0.0)
    room_options = options.of_kind("room_exploration")
    assert {s for o in room_options for s in o.source_ids[1:]} == {"V12"}
    for option in room_options:
        views = option.source_ids[1:]
        assert len(option.images) == len(views) + 1  # the projected views, then the map
        assert option.images[-1].shape == room_options[0].images[-1].shape  # the same map for all
        expected = "marked in V12 and on the map" if views else "marked on the map"
        assert option.description.endswith(expected)
    # Looking right (V12) and left (V4): V4 is added for the clusters V12 does not show, after V12.
    looking_left = RoomContext(kitchen.room_id, kitchen.name, kitchen.mask, kitchen.targets, (floor_view(4, 0.6),))
    both = build_option_set((), [room_id(2)], looking_left, [floor_view(12, -0.6)], grid, AGENT_XY, 0.0)
    marked = [o.source_ids[1:] for o in both.of_kind("room_exploration")]
    assert ("V4",) in marked and all(views in {("V12",), ("V4",), ("V12", "V4"), ()} for views in marked)
    # A retrieved view that looks away (at the explored side): the room's view is used instead.
    away = build_option_set((), [room_id(2)], kitchen, [floor_view(13, math.pi)], grid, AGENT_XY, 0.0)
    assert {s for o in away.of_kind("room_exploration") for s in o.source_ids[1:]} == {"V4"}
    # No projected view at all with max_room_views = 0: the map alone.
    mapped = build_option_set(
        (), [room_id(2)], kitchen, [floor_view(12, 0.0)], grid, AGENT_XY, 0.0, OptionSetConfig(max_room_views=0)
    )
    assert all(len(o.images) == 1 and o.source_ids == ("R2",) for o in mapped.of_kind("room_exploration"))


# -------------------------------------------------------------------------------- choices


def test_resolve_returns_precomputed_targets(grid: OccupancyGrid, kitchen: RoomContext) -> None:
    options = build_option_set(FRONTIERS, [room_id(2)], kitchen, [], grid, AGENT_XY, 0.0)
    target = resolve_choice(options, "F3", None, None, grid)
    assert (target.x, target.y, target.yaw, target.kind) == (6.05, 2.05, 0.25, "frontier")
    assert target.as_move_to() == MoveTo(6.05, 2.05, 0.25) and target.refinement is None
    e2 = kitchen.targets[1]
    room_target = resolve_choice(options, "e2", Request("V1", "ignored", "closer"), None, grid)
    assert (room_target.x, room_target.y, room_target.yaw) == (*e2.target_xy, e2.target_yaw)


def test_resolve_computes_refinement_targets(grid: OccupancyGrid) -> None:
    view = floor_view(12, 0.0)
    options = build_option_set((), [], None, [view], grid, AGENT_XY, 0.0)
    segmenter = OracleSegmenter({STOVE_ID: "stove"})
    distance_before = float(np.hypot(*(STOVE_XY - [2.0, 2.0])))
    closer = resolve_choice(options, "V12", Request("v12", "the stove top", "closer"), segmenter, grid)
    assert closer.kind == "view_refinement" and closer.refinement is not None
    assert closer.refinement.view_distance_m == pytest.approx(distance_before, abs=0.05)
    assert np.hypot(closer.x - STOVE_XY[0], closer.y - STOVE_XY[1]) == pytest.approx(distance_before / 2, abs=0.1)
    row, col = grid.world_to_cell([closer.x, closer.y])
    assert grid.navigable[row, col]
    assert closer.yaw == pytest.approx(math.atan2(STOVE_XY[1] - closer.y, STOVE_XY[0] - closer.x), abs=0.05)
    wider = resolve_choice(options, "V12", Request("V12", "stove", "wider"), segmenter, grid)
    assert np.hypot(wider.x - STOVE_XY[0], wider.y - STOVE_XY[1]) > distance_before
    config = OptionSetConfig(refinement=config_from_dict(type(OptionSetConfig().refinement), {"closer_factor": 0.8}))
    gentle = resolve_choice(options, "V12", Request("V12", "stove", "closer"), segmenter, grid, config)
    assert np.hypot(gentle.x - STOVE_XY[0], gentle.y - STOVE_XY[1]) == pytest.approx(0.8 * distance_before, abs=0.1)


def test_resolve_refinement_errors(grid: OccupancyGrid) -> None:
    options = build_option_set((), [], None, [floor_view(12, 0.0)], grid, AGENT_XY, 0.0)
    segmenter = OracleSegmenter({STOVE_ID: "stove"})
    with pytest.raises(FormatError, match="needs a request"):
        resolve_choice(options, "V12", None, segmenter, grid)
    with pytest.raises(FormatError, match="V7"):
        resolve_choice(options, "V12", Request("V7", "stove", "closer"), segmenter, grid)
    with pytest.raises(ConfigError, match="segmenter"):
        resolve_choice(options, "V12", Request("V12", "stove", "closer"), None, grid)
    with pytest.raises(NavigationError, match="sofa"):
        resolve_choice(options, "V12", Request("V12", "the sofa", "closer"), segmenter, grid)
    with pytest.raises(ConfigError):
        resolve_choice(options, "V12", Request("V12", "stove", "zoom"), segmenter, grid)
    with pytest.raises(NodeNotFound):
        resolve_choice(options, "E1", None, segmenter, grid)


# -------------------------------------------------------------------------------- records


def test_record_validation() -> None:
    image = np.zeros((4, 4, 3), np.uint8)
    ExplorationOption("E1", "room_exploration", "part E1", (image,), (), (1.0, 2.0), 0.0, ("R2",))
    for bad in (
        dict(option_id="F1"),  # the wrong letter for the kind
        dict(option_id="E"),
        dict(kind="teleport"),
        dict(target_xy=None, target_yaw=None),  # a room option needs its target
        dict(images=(np.zeros((4, 4), np.uint8),)),
        dict(description=" "),
    ):
        fields = dict(
            option_id="E1",
            kind="room_exploration",
            description="part E1",
            images=(image,),
            labels=(),
            target_xy=(1.0, 2.0),
            target_yaw=0.0,
            source_ids=("R2",),
        )
        with pytest.raises(FormatError):
            ExplorationOption(**{**fields, **bad})  # type: ignore[arg-type]
    with pytest.raises(FormatError):
        ExplorationOption("V3", "view_refinement", "view V3", (), (), (1.0, 2.0), 0.0, ("V3",))
    option = ExplorationOption("F1", "frontier", "frontier F1", (), (), (1.0, 2.0), 0.0, ("F1",))
    with pytest.raises(FormatError, match="repeated"):
        OptionSet((option, option), ("frontier",))
    with pytest.raises(FormatError, match="not activated"):
        OptionSet((option,), ("view_refinement",))
    with pytest.raises(FormatError):
        ViewData(room_id(1), floor_view(1, 0.0).observation)  # type: ignore[arg-type]
    with pytest.raises(FormatError):
        RoomContext(room_id(1), "kitchen", np.ones((2, 2), np.uint8), ())
    with pytest.raises(ConfigError):
        config_from_dict(OptionSetConfig, {"max_room_views": -1})
    config = OptionSetConfig(max_room_views=2)
    assert config_from_dict(OptionSetConfig, config_to_dict(config)) == config
