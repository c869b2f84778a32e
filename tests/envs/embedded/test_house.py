"""The catalogue and the procedural house generator of the embedded world."""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import os
import subprocess
import sys
from collections import Counter
from collections.abc import Callable
from functools import cache, lru_cache
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from obsgraph.core import ConfigError, FormatError, NodeNotFound, config_from_dict
from obsgraph.core.vocabulary import room_names
from obsgraph.envs.embedded.catalog import (
    CATEGORIES,
    COLOURS,
    ROOM_TYPES,
    BackgroundKind,
    CategorySpec,
    PartBox,
    Placement,
    StateEffect,
    build_parts,
    get_category,
    get_colour_rgb,
    get_room_type,
    has_category,
)
from obsgraph.envs.embedded.house import (
    GroundTruthTable,
    House,
    HouseConfig,
    ObjectSpec,
    generate_house,
)
from obsgraph.envs.embedded.scene import SceneBox

SEEDS = tuple(range(8))


@cache
def house(seed: int, n_rooms: int | None = None, density: float = 1.0) -> House:
    return generate_house(seed, HouseConfig(n_rooms=n_rooms, object_density=density))


def _bbox(part_boxes: tuple[PartBox, ...]) -> tuple[np.ndarray, np.ndarray]:
    lo = np.array([p.min_xyz for p in part_boxes])
    hi = np.array([p.max_xyz for p in part_boxes])
    return lo.min(axis=0), hi.max(axis=0)


# Catalogue -----------------------------------------------------------------------------------


def test_catalogue_has_the_room_types_categories_and_colours_the_world_needs() -> None:
    room_types = {r.name for r in ROOM_TYPES}
    assert {"kitchen", "living room", "bedroom", "bathroom", "dining room", "office", "hallway",
            "laundry room"} <= room_types and len(room_types) >= 8
    names = [c.name for c in CATEGORIES]
    assert len(names) == len(set(names)) >= 50
    assert {"red", "blue", "white", "black", "brown", "green", "yellow", "grey", "orange", "pink",
            "purple"} <= set(COLOURS)
    assert {k.value for k in BackgroundKind} == {"wall", "floor", "ceiling", "door frame"}
    assert not set(names) & {k.value for k in BackgroundKind}
    for category in ("window", "door", "lamp", "chair", "picture", "plant", "shelf", "cabinet", "rug", "clock"):
        assert sum(1 for t in room_types if get_category(category).weight_in(t) > 0) >= 3, category
    with pytest.raises(ConfigError):
        get_category("unicorn")
    with pytest.raises(ConfigError):
        get_colour_rgb("mauve")


def test_catalogue_references_are_consistent() -> None:
    for category in CATEGORIES:
        assert all(t in {r.name for r in ROOM_TYPES} for t, _ in category.room_weights), category.name
        assert all(has_category(s) and get_category(s).placement is not Placement.SUPPORT
                   for s in category.supports), category.name
        for other in category.similar:
            assert category.name in get_category(other).similar, (category.name, other)
        if category.placement in (Placement.WALL, Placement.EXTERIOR_WALL):
            assert 0.0 < category.mount_z_m[0] <= category.mount_z_m[1] < 2.2, category.name
    assert set(get_category("cabinet").similar) >= {"nightstand", "dresser"}
    assert "armchair" in get_category("sofa").similar and {"mug", "bowl"} <= set(get_category("cup").similar)
    for room in ROOM_TYPES:
        for anchor in room.anchors:
            assert all(has_category(c) for c in anchor.categories)
            assert anchor.reference is None or has_category(anchor.reference)


@pytest.mark.parametrize("category", CATEGORIES, ids=lambda c: c.name)
def test_every_category_builds_valid_boxes_at_its_size_extremes(category: CategorySpec) -> None:
    states = category.state.values if category.state else (None,)
    s = category.size
    for size, state in itertools.product(itertools.product(s.depth_m, s.width_m, s.height_m), states):
        parts = build_parts(category, size, category.palette[0], state)
        assert len(parts) >= 1
        for p in parts:
            centre = tuple((a + b) / 2 for a, b in zip(p.min_xyz, p.max_xyz))
            half = tuple((b - a) / 2 for a, b in zip(p.min_xyz, p.max_xyz))
            SceneBox(centre, half, p.rgb, 1, p.emissive)  # raises on an empty box or a bad colour
        lo, hi = _bbox(parts)
        assert lo[2] >= -1e-9, "no part below the object's bottom"
        if state == states[0]:  # the nominal body is centred on the origin and spanned by the parts
            np.testing.assert_allclose(lo[:2], [-size[0] / 2, -size[1] / 2], atol=max(0.03, 0.2 * max(size[:2])))
            np.testing.assert_allclose(hi[:2], [size[0] / 2, size[1] / 2], atol=max(0.03, 0.2 * max(size[:2])))


def test_multi_part_objects_are_compositions() -> None:
    assert len(build_parts(get_category("dining table"), (0.9, 1.6, 0.75), "brown", None)) == 5  # top + 4 legs
    chair = build_parts(get_category("chair"), (0.5, 0.45, 0.9), "red", None)
    assert len(chair) == 6  # 4 legs, seat, back
    assert len(build_parts(get_category("lamp"), (0.4, 0.4, 1.6), "blue", "off")) == 3  # base, pole, shade


def test_states_change_geometry_or_colour() -> None:
    for category in (c for c in CATEGORIES if c.state is not None):
        size = tuple(float(np.mean(r)) for r in (category.size.depth_m, category.size.width_m, category.size.height_m))
        renders = {v: build_parts(category, size, category.palette[0], v) for v in category.state.values}
        assert len(set(renders.values())) == len(renders), category.name

    fridge = get_category("fridge")
    assert fridge.state is not None and fridge.state.effect is StateEffect.SWING
    size = (0.7, 0.8, 1.8)
    closed_lo, closed_hi = _bbox(build_parts(fridge, size, "white", "closed"))
    open_lo, open_hi = _bbox(build_parts(fridge, size, "white", "open"))
    assert closed_hi[0] <= size[0] / 2 + 0.05  # handles only
    assert open_hi[0] == pytest.approx(size[0] / 2 + size[1])  # the door panel stands out by its width

    lamp = get_category("lamp")
    assert not any(p.emissive for p in build_parts(lamp, (0.4, 0.4, 1.6), "red", "off"))
    lit = [p for p in build_parts(lamp, (0.4, 0.4, 1.6), "red", "on") if p.emissive]
    assert len(lit) == 1 and sum(lit[0].rgb) > sum(get_colour_rgb("red"))

    toilet = get_category("toilet")
    _, down_hi = _bbox(build_parts(toilet, (0.7, 0.4, 0.8), "white", "down"))
    up = build_parts(toilet, (0.7, 0.4, 0.8), "white", "up")
    seat = max(up, key=lambda p: p.max_xyz[2])
    assert seat.max_xyz[2] > down_hi[2] and seat.max_xyz[0] - seat.min_xyz[0] < 0.05  # a vertical seat box

    tv = get_category("tv")
    screen_on = [p for p in build_parts(tv, (0.2, 1.0, 0.6), "black", "on") if p.emissive]
    assert len(screen_on) == 1 and min(screen_on[0].rgb) > 0.5
    with pytest.raises(ConfigError):
        build_parts(tv, (0.2, 1.0, 0.6), "black", "open")
    with pytest.raises(ConfigError):
        build_parts(get_category("sofa"), (0.9, 2.0, 0.9), "black", "on")


# Generation ----------------------------------------------------------------------------------


def test_same_seed_same_document_and_different_seeds_differ() -> None:
    assert generate_house(11).to_json() == generate_house(11).to_json()
    documents = {house(s).to_json() for s in SEEDS[:4]}
    assert len(documents) == 4


def test_generation_does_not_depend_on_the_process() -> None:
    script = ("import hashlib; from obsgraph.envs.embedded.house import generate_house; "
              "print(hashlib.sha256(generate_house(2).to_json().encode()).hexdigest())")
    other = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True,
                           env={**os.environ, "PYTHONHASHSEED": "12345"}).stdout.strip()
    assert other == hashlib.sha256(house(2).to_json().encode()).hexdigest()


def test_room_counts_types_and_names() -> None:
    seen_types: set[str] = set()
    counts = Counter()
    for seed in range(12):
        h = generate_house(seed, HouseConfig(object_density=0.0))
        counts[len(h.rooms)] += 1
        assert {"living room", "kitchen", "bathroom", "bedroom"} <= {r.room_type for r in h.rooms}
        seen_types |= {r.room_type for r in h.rooms}
        for room_type, n in Counter(r.room_type for r in h.rooms).items():
            names = [r.name for r in h.rooms if r.room_type == room_type]
            assert sorted(names) == ([room_type] if n == 1 else [f"{room_type} {i}" for i in range(1, n + 1)])
        assert [r.name for r in h.rooms] == list(room_names([r.room_type for r in h.rooms],
                                                            [tuple(np.mean(r.polygon_xy, axis=0)) for r in h.rooms]))
    assert set(counts) <= set(range(4, 11)) and len(counts) >= 4
    assert len(seen_types) >= 8
    sizes = [len(generate_house(0, HouseConfig(n_rooms=n, object_density=0.0)).rooms) for n in (1, 5, 12)]
    assert sizes == [1, 5, 12]


@pytest.mark.parametrize("seed", SEEDS)
def test_rooms_tile_the_outline_with_plausible_sizes(seed: int) -> None:
    h = house(seed)
    x0, y0 = min(r.min_xy[0] for r in h.rooms), min(r.min_xy[1] for r in h.rooms)
    x1, y1 = max(r.max_xy[0] for r in h.rooms), max(r.max_xy[1] for r in h.rooms)
    assert sum(r.area_m2 for r in h.rooms) == pytest.approx((x1 - x0) * (y1 - y0))
    bx0, by0, bx1, by1 = h.bounds_xy
    t = h.config.wall_thickness_m
    assert x0 - t <= bx0 <= x0 - t / 2 and x1 + t / 2 <= bx1 <= x1 + t
    for r in h.rooms:
        (rx0, ry0), (rx1, ry1) = r.min_xy, r.max_xy
        short = min(rx1 - rx0, ry1 - ry0)
        assert short >= 1.2, r.name
        if r.room_type == "hallway":
            assert short <= 2.0
        assert r.polygon_array.shape == (4, 2) and r.height_m == 2.7 and r.floor_z == 0.0
    for a, b in itertools.combinations(h.rooms, 2):
        overlap_x = min(a.max_xy[0], b.max_xy[0]) - max(a.min_xy[0], b.min_xy[0])
        overlap_y = min(a.max_xy[1], b.max_xy[1]) - max(a.min_xy[1], b.min_xy[1])
        assert min(overlap_x, overlap_y) <= 1e-9, (a.name, b.name)


def _open_neighbours(h: House) -> dict[int, set[int]]:
    neighbours: dict[int, set[int]] = {r.index: set() for r in h.rooms}
    for d in h.doorways:
        closed = d.door_id is not None and h.get_object(d.door_id).attributes.state == "closed"
        if d.room_b is not None and not closed:
            neighbours[d.room_a].add(d.room_b)
            neighbours[d.room_b].add(d.room_a)
    return neighbours


@pytest.mark.parametrize("seed", SEEDS)
def test_every_room_is_reachable_through_open_doorways(seed: int) -> None:
    h = house(seed)
    neighbours = _open_neighbours(h)
    seen, stack = {0}, [0]
    while stack:
        for j in neighbours[stack.pop()] - seen:
            seen.add(j)
            stack.append(j)
    assert seen == set(range(len(h.rooms)))
    for d in h.doorways:
        if d.on_spanning_tree and d.door_id is not None:
            assert h.get_object(d.door_id).attributes.state == "open"
        assert d.width_m == pytest.approx(0.95) and d.height_m == pytest.approx(2.1)
    tree = [d for d in h.doorways if d.on_spanning_tree]
    assert len(tree) == len(h.rooms) - 1


@pytest.mark.parametrize("seed", SEEDS[:4])
def test_free_space_is_one_walkable_component(seed: int) -> None:
    """Rasterise the obstacles, keep cells farther than the agent radius: all rooms are one region."""
    h = house(seed)
    cell = 0.05
    x0, y0, x1, y1 = h.bounds_xy
    nx, ny = int(np.ceil((x1 - x0) / cell)), int(np.ceil((y1 - y0) / cell))
    occupied = np.zeros((ny, nx), dtype=bool)
    for bx0, by0, bx1, by1 in h.obstacle_footprints():
        i0, i1 = int(np.floor((bx0 - x0) / cell)), int(np.ceil((bx1 - x0) / cell))
        j0, j1 = int(np.floor((by0 - y0) / cell)), int(np.ceil((by1 - y0) / cell))
        occupied[max(j0, 0):j1, max(i0, 0):i1] = True
    free = ndimage.distance_transform_edt(~occupied) * cell > h.config.agent_radius_m
    labels, _ = ndimage.label(free)
    main = np.bincount(labels[labels > 0]).argmax()
    assert (labels == main).sum() >= 0.97 * free.sum()
    xs = x0 + (np.arange(nx) + 0.5) * cell
    ys = y0 + (np.arange(ny) + 0.5) * cell
    grid_xy = np.stack(np.meshgrid(xs, ys), axis=-1)
    for room in h.rooms:
        assert (room.contains(grid_xy) & (labels == main)).any(), room.name


def _floor_objects(h: House) -> list[ObjectSpec]:
    return [o for o in h.objects if get_category(o.category).placement in (Placement.FLOOR_WALL, Placement.FLOOR_FREE)]


@pytest.mark.parametrize("seed", SEEDS)
def test_floor_objects_do_not_overlap_and_stay_in_their_room(seed: int) -> None:
    h = house(seed)
    floor = _floor_objects(h)
    assert len(floor) >= 2 * len(h.rooms)
    for a, b in itertools.combinations(floor, 2):
        ax0, ay0, ax1, ay1 = a.footprint_xy
        bx0, by0, bx1, by1 = b.footprint_xy
        gap = max(bx0 - ax1, ax0 - bx1, by0 - ay1, ay0 - by1)
        assert gap >= h.config.clearance_m - 1e-9, (a.category, b.category)
    t = h.config.wall_thickness_m
    for o in h.objects:
        room = h.rooms[o.room_index]
        # inside the room's walls; windows and doors sit in the walls themselves
        inset = -t if o.category in ("window", "door") else t / 2 - 1e-9
        assert room.min_xy[0] + inset <= o.bbox_min[0] and o.bbox_max[0] <= room.max_xy[0] - inset, o.category
        assert room.min_xy[1] + inset <= o.bbox_min[1] and o.bbox_max[1] <= room.max_xy[1] - inset, o.category
        assert 0.0 <= o.bbox_min[2] and o.bbox_max[2] <= h.config.wall_height_m


@pytest.mark.parametrize("seed", SEEDS)
def test_doorways_stay_clear_and_open_in_the_walls(seed: int) -> None:
    h = house(seed)
    t = h.config.wall_thickness_m
    depth = h.config.doorway_clear_depth_m
    floor = _floor_objects(h)
    wall_boxes = [p for w in h.walls for p in w.parts]
    for d in h.doorways:
        half = d.width_m / 2
        along = 0 if d.wall_axis == "x" else 1
        across = 1 - along
        # nothing of the walls in the opening, below the door height
        for p in wall_boxes:
            lo, hi = p.min_corner, p.max_corner
            inside = (lo[along] < d.center_xy[along] + half - 1e-6 and hi[along] > d.center_xy[along] - half + 1e-6
                      and lo[across] < d.center_xy[across] + 1e-6 and hi[across] > d.center_xy[across] - 1e-6
                      and lo[2] < d.height_m - 1e-6)
            assert not inside, f"wall box in doorway {d.index}"
        # no furniture in the 1 m zone in front of the doorway, on either side
        for o in floor:
            lo, hi = o.bbox_min, o.bbox_max
            overlaps_along = lo[along] < d.center_xy[along] + half and hi[along] > d.center_xy[along] - half
            reach = t / 2 + depth
            overlaps_across = lo[across] < d.center_xy[across] + reach and hi[across] > d.center_xy[across] - reach
            assert not (overlaps_along and overlaps_across), (o.category, d.index)
        assert h.label_of(d.frame_id) == "door frame"


@pytest.mark.parametrize("seed", SEEDS)
def test_small_objects_stand_on_supports(seed: int) -> None:
    h = house(seed)
    on_support = [o for o in h.objects if get_category(o.category).placement is Placement.SUPPORT]
    assert on_support
    for o in on_support:
        assert o.support_id is not None
        support = h.get_object(o.support_id)
        assert support.category in get_category(o.category).supports
        assert support.room_index == o.room_index
        assert o.position[2] == pytest.approx(support.bbox_max[2], abs=1e-9)
        assert o.bbox_min[2] == pytest.approx(support.bbox_max[2], abs=1e-9)
        assert support.bbox_min[0] - 1e-9 <= o.position[0] <= support.bbox_max[0] + 1e-9
        assert support.bbox_min[1] - 1e-9 <= o.position[1] <= support.bbox_max[1] + 1e-9
    assert all(o.support_id is None for o in h.objects if o not in on_support)


@pytest.mark.parametrize("seed", SEEDS)
def test_objects_are_axis_aligned_compositions_with_attributes(seed: int) -> None:
    h = house(seed)
    assert [o.instance_id for o in h.objects] == list(range(1, len(h.objects) + 1))
    for o in h.objects:
        category = get_category(o.category)
        assert o.attributes.colour in category.palette
        assert (o.attributes.state is None) == (category.state is None)
        assert o.yaw_quarter_turns in (0, 1, 2, 3) and o.yaw == pytest.approx(o.yaw_quarter_turns * np.pi / 2)
        lo = np.array([p.min_corner for p in o.parts]).min(axis=0)
        hi = np.array([p.max_corner for p in o.parts]).max(axis=0)
        np.testing.assert_allclose(lo, o.bbox_min, atol=1e-9)
        np.testing.assert_allclose(hi, o.bbox_max, atol=1e-9)
        assert o.world_T_object.translation.tolist() == pytest.approx(list(o.position))
    furniture = [o for o in h.objects if o.category not in ("window", "door")]
    assert 6 <= len(furniture) / len(h.rooms) <= 25


def test_windows_sit_in_exterior_walls_and_rooms_get_their_anchors() -> None:
    for seed in SEEDS:
        h = house(seed)
        lines = (min(r.min_xy[0] for r in h.rooms), max(r.max_xy[0] for r in h.rooms),
                 min(r.min_xy[1] for r in h.rooms), max(r.max_xy[1] for r in h.rooms))
        for w in (o for o in h.objects if o.category == "window"):
            cx, cy = w.position[0], w.position[1]
            assert min(abs(cx - lines[0]), abs(cx - lines[1]), abs(cy - lines[2]), abs(cy - lines[3])) < 1e-6
            assert h.rooms[w.room_index].room_type != "closet"
    anchor_of = {"bedroom": "bed", "kitchen": "fridge", "bathroom": "toilet", "living room": "sofa",
                 "dining room": "dining table", "office": "desk"}
    with_anchor, rooms = Counter(), Counter()
    for seed in SEEDS:
        h = house(seed)
        for r in h.rooms:
            if r.room_type in anchor_of:
                rooms[r.room_type] += 1
                with_anchor[r.room_type] += anchor_of[r.room_type] in {o.category for o in h.objects_in_room(r.index)}
    for room_type, n in rooms.items():
        assert with_anchor[room_type] >= 0.8 * n, room_type


def test_categories_repeat_across_rooms() -> None:
    for seed in SEEDS[:5]:
        h = house(seed)
        rooms_of: dict[str, set[int]] = {}
        for o in h.objects:
            rooms_of.setdefault(o.category, set()).add(o.room_index)
        repeated = {c for c, r in rooms_of.items() if len(r) >= 2}
        assert "window" in repeated
        assert len(repeated - {"window", "door"}) >= 3, repeated


def test_density_scales_the_object_count() -> None:
    counts = [len(generate_house(4, HouseConfig(n_rooms=8, object_density=d)).objects) for d in (0.0, 1.0, 3.0)]
    assert counts[0] < counts[1] < counts[2]
    assert 60 <= counts[1] <= 160
    assert len(generate_house(1, HouseConfig(n_rooms=14, object_density=5.0)).objects) >= 240


@pytest.mark.slow
def test_dense_houses_reach_about_a_thousand_objects() -> None:
    assert len(generate_house(0, HouseConfig(n_rooms=40, object_density=8.0)).objects) >= 850


# Lookups, geometry exports --------------------------------------------------------------------


def test_lookups_labels_and_boxes() -> None:
    h = house(0)
    first = h.objects[0]
    assert h.get_object(first.instance_id) is first and h.find_object(first.instance_id) is first
    ceiling = next(b for b in h.background if b.kind is BackgroundKind.CEILING)
    assert h.find_object(ceiling.instance_id) is None and h.label_of(ceiling.instance_id) == "ceiling"
    with pytest.raises(NodeNotFound):
        h.get_object(ceiling.instance_id)
    with pytest.raises(NodeNotFound):
        h.label_of(10**6)
    boxes = h.boxes()
    assert len(boxes) == len(h.boxes(include_ceiling=False)) + 1
    assert ceiling.parts[0] in boxes and ceiling.parts[0] not in h.boxes(include_ceiling=False)
    assert {b.instance_id for b in boxes} == set(h.instance_labels)
    kinds = Counter(h.instance_labels[b.instance_id] for b in h.background)
    assert kinds["floor"] == len(h.rooms) and kinds["ceiling"] == 1 and kinds["door frame"] == len(h.doorways)
    assert kinds["wall"] == len(h.walls) >= 4
    for wall in h.walls:
        for p in wall.parts:
            assert min(p.half_extents[:2]) * 2 == pytest.approx(h.config.wall_thickness_m)
            assert p.max_corner[2] <= h.config.wall_height_m + 1e-9
    for r in h.rooms:
        assert h.room_at(r.centre_xy) is r
    x0, y0, _, _ = h.bounds_xy
    assert h.room_at((x0 - 1.0, y0 - 1.0)) is None


def test_obstacle_footprints_cover_walls_furniture_and_closed_doors_only() -> None:
    h = house(1)
    footprints = set(h.obstacle_footprints())
    def fp(p: SceneBox) -> tuple[float, float, float, float]:
        return (p.min_corner[0], p.min_corner[1], p.max_corner[0], p.max_corner[1])
    assert all(fp(p) in footprints for w in h.walls for p in w.parts if p.min_corner[2] < 1.5)
    for o in h.objects:
        parts = {fp(p) for p in o.parts}
        if o.category == "rug" or o.support_id is not None:
            assert not parts & footprints, o.category
        elif o.category in ("bed", "sofa", "fridge", "door"):
            assert parts <= footprints, o.category
    assert any(o.category == "door" and o.attributes.state == "closed" for o in h.objects)
    x0, y0, x1, y1 = h.bounds_xy
    assert all(x0 - 1e-9 <= a and c <= x1 + 1e-9 and y0 - 1e-9 <= b and d <= y1 + 1e-9 for a, b, c, d in footprints)
    assert h.obstacle_footprints(max_bottom_z_m=0.0) == []


def test_ground_truth_table() -> None:
    h = house(2)
    table = h.ground_truth()
    assert len(table.objects) == len(h.objects) and len(table.rooms) == len(h.rooms)
    row = table.find_object(h.objects[5].instance_id)
    o = h.objects[5]
    assert row is not None
    assert (row.category, row.colour, row.state) == (o.category, o.attributes.colour, o.attributes.state)
    assert row.room_name == h.rooms[o.room_index].name and row.bbox_max == o.bbox_max
    assert {b.kind for b in table.background} == {"wall", "floor", "ceiling", "door frame"}
    data = json.loads(json.dumps(table.to_json_dict()))
    assert GroundTruthTable.from_json_dict(data) == table
    with pytest.raises(FormatError):
        GroundTruthTable.from_json_dict({**data, "version": 2})
    with pytest.raises(FormatError):
        GroundTruthTable.from_json_dict({**data, "objects": [{"instance_id": 1}]})


# Documents ------------------------------------------------------------------------------------


def test_json_round_trip_is_exact(tmp_path: Path) -> None:
    h = house(3)
    back = House.from_json(h.to_json())
    assert back == h and back.boxes() == h.boxes() and back.objects == h.objects
    path = tmp_path / "house.json"
    h.save(path)
    loaded = House.load(path)
    assert loaded == h and loaded.to_json() == h.to_json()
    data = json.loads(path.read_text())
    assert data["format"] == "obsgraph-house" and data["version"] == 1 and data["seed"] == 3


@lru_cache(maxsize=1)
def _document_text() -> str:
    return house(0).to_json()


def _document() -> dict:
    return json.loads(_document_text())


@pytest.mark.parametrize(
    "corrupt",
    [
        lambda d: d.update(format="obsgraph"),
        lambda d: d.update(version=2),
        lambda d: d.pop("rooms"),
        lambda d: d.update(extra_field=1),
        lambda d: d["objects"][0].update(category="unicorn"),
        lambda d: d["rooms"][0].update(room_type="ballroom"),
        lambda d: d["objects"][1].update(instance_id=d["objects"][0]["instance_id"]),
        lambda d: d["objects"][0]["parts"][0].update(half_extents=[-1.0, 1.0, 1.0]),
        lambda d: d["objects"][0]["parts"][0].update(instance_id=999999),
        lambda d: d["objects"][0].update(room_index=99),
        lambda d: d["objects"][0].update(yaw_quarter_turns=5),
        lambda d: d["config"].update(bogus=1),
        lambda d: d["background"][0].update(kind="roof"),
        lambda d: d["doorways"][0].update(frame_id=1),
    ],
)
def test_bad_documents_raise_format_error(corrupt: Callable[[dict], object]) -> None:
    data = _document()
    corrupt(data)
    with pytest.raises(FormatError):
        House.from_json_dict(data)


def test_unreadable_documents_raise_format_error(tmp_path: Path) -> None:
    with pytest.raises(FormatError):
        House.from_json("{not json")
    with pytest.raises(FormatError):
        House.from_json("[1, 2]")
    with pytest.raises(FormatError):
        House.load(tmp_path / "missing.json")


def test_config_is_strict() -> None:
    assert config_from_dict(HouseConfig, {"n_rooms": 5}).n_rooms == 5
    with pytest.raises(ConfigError):
        config_from_dict(HouseConfig, {"rooms": 5})
    for bad in ({"n_rooms": 0}, {"wall_thickness_m": 0.3}, {"object_density": -1.0}, {"n_rooms_range": (6, 5)},
                {"doorway_height_m": 2.65}, {"door_probability": 1.5}):
        with pytest.raises(ConfigError):
            HouseConfig(**bad)  # type: ignore[arg-type]
    with pytest.raises(ConfigError):
        generate_house(-1)
    with pytest.raises(dataclasses.FrozenInstanceError):
        HouseConfig().n_rooms = 3  # type: ignore[misc]


def test_room_types_have_floor_colours() -> None:
    h = house(0)
    for b in (b for b in h.background if b.kind is BackgroundKind.FLOOR):
        assert b.room_index is not None
        assert b.parts[0].rgb == get_room_type(h.rooms[b.room_index].room_type).floor_rgb
        assert b.parts[0].max_corner[2] == pytest.approx(0.0)
