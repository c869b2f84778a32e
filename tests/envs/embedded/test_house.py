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
    assert {
        "kitchen",
        "living room",
        "bedroom",
        "bathroom",
        "dining room",
        "office",
        "hallway",
        "laundry room",
    } <= room_types and len(room_types) >= 8
    names = [c.name for c in CATEGORIES]
    assert len(names) == len(set(names)) >= 50
    assert {"red", "blue", "white", "black", "brown", "green", "yellow", "grey", "orange", "pink", "purple"} <= set(
        COLOURS
    )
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
        assert all(has_category(s) and get_category(s).placement is not Placement.SUPPORT for s in category.supports), (
            category.name
        )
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
    script = (
        "import hashlib; from obsgraph.envs.embedded.house import generate_house; "
        "print(hashlib.sha256(generate_house(2).to_json().encode()).hexdigest())"
    )
    other = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, "PYTHONHASHSEED": "12345"},
    ).stdout.strip()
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
        assert [r.name for r in h.rooms] == list(
            room_names([r.room_type for r in h.rooms], [tuple(np.mean(r.polygon_xy, axis=0)) for r in h.rooms])
        )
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
        occupied[max(j0, 0) : j1, max(i0, 0) : i1] = True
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
            inside = (
                lo[along] < d.center_xy[along] + half - 1e-6
                and hi[along] > d.center_xy[along] - half + 1e-6
                and lo[across] < d.center_xy[across] + 1e-6
                and hi[across] > d.center_xy[across] - 1e-6
                and lo[2] < d.height_m - 1e-6
            )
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
        lines = (
            min(r.min_xy[0] for r in h.rooms),
            max(r.max_xy[0] for r in h.rooms),
            min(r.min_xy[1] for r in h.rooms),
            max(r.max_xy[1] for r in h.rooms),
        )
        for w in (o for o in h.objects if o.category == "window"):
            cx, cy = w.position[0], w.position[1]
            assert min(abs(cx - lines[0]), abs(cx - lines[1]), abs(cy - lines[2]), abs(cy - lines[3])) < 1e-6
            assert h.rooms[w.room_index].room_type != "closet"
    anchor_of = {
        "bedroom": "bed",
        "kitchen": "fridge",
        "bathroom": "toilet",
        "living room": "sofa",
        "dining room": "dining table",
        "office": "desk",
    }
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
    for bad in (
        {"n_rooms": 0},
        {"wall_thickness_m": 0.3},
        {"object_density": -1.0},
        {"n_rooms_range": (6, 5)},
        {"doorway_height_m": 2.65},
        {"door_probability": 1.5},
    ):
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


# The default generator is pinned -------------------------------------------------------------

#: sha256 of ``json.dumps(generate_house(seed).ground_truth().to_json_dict(), sort_keys=True)`` and
#: of the house document without its ``config`` entry, computed before the dense preset existed:
#: new HouseConfig fields must leave every default house byte-identical.
_PINNED_DEFAULT_HOUSES = {
    0: (
        "b60a68d3c5877bdbf46810205c3b16d31afa781ad9e6ed843b2c413723e3238d",
        "6f5eefdd49e6defc29d9cafd47b012c812923c3b46260bce528627b4474b1f0c",
    ),
    1003: (
        "e4159ac33abbf1060764037d291204183eed965520cca260544c14ef709086d4",
        "589a50027128d72d0d59cff367938580c4ae0b2a3bef56e314c952ca842686ad",
    ),
}


@pytest.mark.parametrize("seed", sorted(_PINNED_DEFAULT_HOUSES))
def test_default_houses_are_pinned(seed: int) -> None:
    h = generate_house(seed) if seed else house(0)
    truth = json.dumps(h.ground_truth().to_json_dict(), sort_keys=True)
    document = h.to_json_dict()
    document.pop("config")
    geometry = json.dumps(document, sort_keys=True)
    assert (
        hashlib.sha256(truth.encode()).hexdigest(),
        hashlib.sha256(geometry.encode()).hexdigest(),
    ) == _PINNED_DEFAULT_HOUSES[seed]


# The dense preset (HouseConfig.hm3d) ------------------------------------------------------------

DENSE_SEEDS = (3000, 3001, 3002)


@cache
def dense(seed: int) -> House:
    return generate_house(seed, HouseConfig.hm3d())


def _support_top_parts(o: ObjectSpec, support: ObjectSpec) -> list[SceneBox]:
    """The support's parts whose top lies within 1 cm of the bottom of ``o``."""
    return [p for p in support.parts if abs(p.max_corner[2] - o.bbox_min[2]) <= 0.01]


def test_the_hm3d_preset_switches_on_only_new_fields() -> None:
    default, hm3d = HouseConfig(), HouseConfig.hm3d()
    assert not default.is_dense and hm3d.is_dense
    assert HouseConfig.preset("default") == default and HouseConfig.preset("hm3d") == hm3d
    assert hm3d.n_rooms_range == (8, 20) and hm3d.open_plan and hm3d.long_tail and hm3d.clutter_per_m2 > 0
    with pytest.raises(ConfigError):
        HouseConfig.preset("palace")
    for bad in (
        {"clutter_per_m2": 5.0},
        {"l_shape_probability": 1.5},
        {"long_tail": True, "clutter_per_m2": 99.0},
        {"half_open_door_probability": -0.1},
    ):
        with pytest.raises(ConfigError):
            HouseConfig(**bad)  # type: ignore[arg-type]
    # A default house's document leaves the dense fields out (byte-identical to the first generator's).
    assert "open_plan" not in house(0).to_json_dict()["config"]
    assert dense(DENSE_SEEDS[0]).to_json_dict()["config"]["open_plan"] is True


def test_long_tail_categories_stay_out_of_default_houses_and_their_questions() -> None:
    long_tail = [c for c in CATEGORIES if c.is_long_tail]
    assert len(long_tail) >= 25
    for c in long_tail:
        assert all(c.weight_in(r.name) == 0 for r in ROOM_TYPES), c.name  # what the default generator reads
        assert any(c.weight_in(r.name, dense=True) > 0 for r in ROOM_TYPES), c.name
    names = {c.name for c in long_tail}
    for seed in SEEDS[:4]:
        assert not {o.category for o in house(seed).objects} & names
    for c in CATEGORIES:  # no default category's confusions changed
        if not c.is_long_tail:
            assert not set(c.similar) & names, c.name


def test_dense_houses_meet_the_ranges() -> None:
    per_room = []
    for seed in DENSE_SEEDS:
        h = dense(seed)
        assert 8 <= len(h.rooms) <= 20
        per_room.append(len(h.objects) / len(h.rooms))
        assert len({o.category for o in h.objects}) >= 60
    assert 25 <= float(np.mean(per_room)) <= 60, per_room


def test_dense_generation_is_deterministic_and_round_trips() -> None:
    h = dense(DENSE_SEEDS[0])
    again = generate_house(DENSE_SEEDS[0], HouseConfig.hm3d())
    assert again.to_json() == h.to_json()
    assert House.from_json(h.to_json()) == h
    assert generate_house(DENSE_SEEDS[0] + 7, HouseConfig.hm3d()).to_json() != h.to_json()


@pytest.mark.parametrize("seed", DENSE_SEEDS)
def test_small_objects_rest_on_their_support_surfaces(seed: int) -> None:
    h = dense(seed)
    on_support = [o for o in h.objects if o.support_id is not None]
    assert len(on_support) >= 10 * len(h.rooms)
    for o in on_support:
        category = get_category(o.category)
        support = h.get_object(o.support_id)
        assert category.placement is Placement.SUPPORT and support.category in category.supports_in(dense=True)
        assert support.room_index == o.room_index
        tops = _support_top_parts(o, support)
        assert tops, (o.category, support.category)  # its bottom is the top of a support part, within 1 cm
        x0, y0 = min(p.min_corner[0] for p in tops), min(p.min_corner[1] for p in tops)
        x1, y1 = max(p.max_corner[0] for p in tops), max(p.max_corner[1] for p in tops)
        assert x0 - 1e-6 <= o.bbox_min[0] and o.bbox_max[0] <= x1 + 1e-6, (o.category, support.category)
        assert y0 - 1e-6 <= o.bbox_min[1] and o.bbox_max[1] <= y1 + 1e-6, (o.category, support.category)
        assert o.position[2] == pytest.approx(o.bbox_min[2], abs=1e-9)
    assert all(get_category(o.category).placement is not Placement.SUPPORT for o in h.objects if o.support_id is None)


def test_things_on_shelf_levels_are_inside_the_shelf() -> None:
    inside = 0
    for seed in DENSE_SEEDS:
        h = dense(seed)
        for o in h.objects:
            if o.support_id is None:
                continue
            support = h.get_object(o.support_id)
            if support.category not in ("shelving unit", "bookshelf") or o.bbox_min[2] >= support.bbox_max[2] - 1e-6:
                continue  # on something else, or on the shelf's top
            inside += 1
            for axis in range(3):
                assert support.bbox_min[axis] - 1e-6 <= o.bbox_min[axis], (o.category, axis)
                assert o.bbox_max[axis] <= support.bbox_max[axis] + 1e-6, (o.category, axis)
            # below the board of the next level: no part of the shelf cuts through it
            for p in support.parts:
                overlap = [min(p.max_corner[a], o.bbox_max[a]) - max(p.min_corner[a], o.bbox_min[a]) for a in range(3)]
                assert min(overlap) <= 1e-6, (o.category, support.category)
    assert inside >= 30


@pytest.mark.parametrize("seed", DENSE_SEEDS)
def test_no_two_objects_interpenetrate(seed: int) -> None:
    h = dense(seed)
    lo = np.array([p.min_corner for o in h.objects for p in o.parts])
    hi = np.array([p.max_corner for o in h.objects for p in o.parts])
    owner = np.array([o.instance_id for o in h.objects for p in o.parts])
    tolerance = 0.01
    for i in range(len(owner)):
        depth = np.minimum(hi[i], hi[i + 1 :]) - np.maximum(lo[i], lo[i + 1 :])
        bad = (depth > tolerance).all(axis=1) & (owner[i + 1 :] != owner[i])
        assert not bad.any(), (
            h.get_object(int(owner[i])).category,
            [h.get_object(int(j)).category for j in owner[i + 1 :][bad]],
        )


def test_open_plan_rooms_share_a_boundary_without_a_wall() -> None:
    open_plan = ("kitchen", "dining room", "living room")
    for seed in DENSE_SEEDS:
        h = dense(seed)
        openings = [d for d in h.doorways if d.is_open_plan]
        assert openings, seed
        wall_boxes = [p for w in h.walls for p in w.parts]
        floors = {b.room_index: b for b in h.background if b.kind is BackgroundKind.FLOOR}
        for d in openings:
            a, b = h.rooms[d.room_a], h.rooms[d.room_b]
            assert {a.room_type, b.room_type} <= set(open_plan) and d.door_id is None
            assert d.width_m >= 1.2 and d.height_m == pytest.approx(h.config.wall_height_m)
            along = 0 if d.wall_axis == "x" else 1
            ends = []
            for k in (-1, 1):  # both rooms reach the opening's ends from their own side
                point = list(d.center_xy)
                point[along] += k * (d.width_m / 2 - 0.01)
                ends.append(point)
                for shift in (-0.05, 0.05):
                    probe = list(point)
                    probe[1 - along] += shift
                    assert bool(a.contains(probe)) or bool(b.contains(probe))
                assert bool(a.contains(point)) and bool(b.contains(point))
            for p in wall_boxes:  # no wall box anywhere in the opening, at any height
                lo_, hi_ = p.min_corner, p.max_corner
                in_span = (
                    lo_[along] < d.center_xy[along] + d.width_m / 2 - 1e-6
                    and hi_[along] > d.center_xy[along] - d.width_m / 2 + 1e-6
                )
                on_line = (
                    lo_[1 - along] < d.center_xy[1 - along] + 1e-6 and hi_[1 - along] > d.center_xy[1 - along] - 1e-6
                )
                assert not (in_span and on_line), (seed, d.index)
            # two room areas: each room has its own floor instance, covering its own polygon only
            assert floors[a.index].instance_id != floors[b.index].instance_id
            for room in (a, b):
                area = sum(2 * q.half_extents[0] * 2 * q.half_extents[1] for q in floors[room.index].parts)
                assert area == pytest.approx(room.area_m2)
                for q in floors[room.index].parts:
                    assert bool(room.contains(q.center[:2]))


def test_l_shaped_rooms_have_polygon_walls_floors_and_lookups() -> None:
    l_rooms = [(h, r) for h in map(dense, DENSE_SEEDS) for r in h.rooms if not r.is_rectangle]
    assert len(l_rooms) >= 3
    for h, r in l_rooms:
        assert len(r.polygon_xy) == 6 and r.polygon_array.shape == (6, 2)
        pieces = r.pieces_xy
        assert len(pieces) == 2 and sum((c - a) * (d - b) for a, b, c, d in pieces) == pytest.approx(r.area_m2)
        (x0, y0), (x1, y1) = r.min_xy, r.max_xy
        assert r.area_m2 < (x1 - x0) * (y1 - y0) - 1.0  # a notch of more than 1 m²
        assert h.room_at(r.centre_xy) is r and bool(r.contains(r.interior_point_xy))
        # the notch belongs to a neighbour
        xs = np.linspace(x0 + 0.05, x1 - 0.05, 25)
        ys = np.linspace(y0 + 0.05, y1 - 0.05, 25)
        grid = np.stack(np.meshgrid(xs, ys), axis=-1)
        outside = ~r.contains(grid)
        assert outside.any()
        for point in grid[outside][::7]:
            assert h.room_at(point) is not None and h.room_at(point) is not r
        for o in h.objects_in_room(r.index):  # furniture stays out of the notch
            if o.support_id is None and o.category not in ("door", "window"):
                centre = ((o.bbox_min[0] + o.bbox_max[0]) / 2, (o.bbox_min[1] + o.bbox_max[1]) / 2)
                assert bool(r.contains(centre)), o.category
    with pytest.raises(FormatError):
        h.rooms[0].__class__(0, "bedroom", "b", ((0, 0), (2, 0), (2, 2), (1, 3), (0, 2), (0, 1)))  # a slanted edge


def test_rectilinear_room_polygons() -> None:
    from obsgraph.envs.embedded.house import RoomSpec

    room = RoomSpec(0, "bedroom", "bedroom", ((0.0, 0.0), (4.0, 0.0), (4.0, 2.0), (2.0, 2.0), (2.0, 4.0), (0.0, 4.0)))
    assert not room.is_rectangle and room.area_m2 == pytest.approx(12.0)
    assert set(room.pieces_xy) == {(0.0, 0.0, 2.0, 4.0), (2.0, 0.0, 4.0, 2.0)}
    assert room.contains([[1.0, 3.0], [3.0, 1.0], [3.0, 3.0], [4.0, 2.0]]).tolist() == [True, True, False, True]
    assert bool(room.contains(room.centre_xy)) and room.min_xy == (0.0, 0.0) and room.max_xy == (4.0, 4.0)
    with pytest.raises(FormatError):
        RoomSpec(0, "bedroom", "b", ((0.0, 0.0), (4.0, 0.0), (4.0, 2.0), (2.0, 2.0), (2.0, 4.0)))
    with pytest.raises(FormatError):  # clockwise
        RoomSpec(0, "bedroom", "b", ((0.0, 4.0), (2.0, 4.0), (2.0, 2.0), (4.0, 2.0), (4.0, 0.0), (0.0, 0.0)))


def test_dense_houses_have_occluders() -> None:
    islands = sofas_free = ajar = 0
    for seed in DENSE_SEEDS + (3003, 3004):
        h = generate_house(seed, HouseConfig.hm3d()) if seed not in DENSE_SEEDS else dense(seed)
        islands += sum(o.category == "kitchen island" for o in h.objects)
        for o in h.objects:
            if o.category == "door" and o.attributes.state == "open" and len(o.parts) > 4:
                ajar += 1  # a staircase panel, neither closed nor fully open
                sx = o.bbox_max[0] - o.bbox_min[0]
                sy = o.bbox_max[1] - o.bbox_min[1]
                assert 0.3 < min(sx, sy) and max(sx, sy) < 0.85
            if o.category == "sofa":
                room = h.rooms[o.room_index]
                (x0, y0), (x1, y1) = room.min_xy, room.max_xy
                behind = (o.bbox_min[0] - x0, o.bbox_min[1] - y0, x1 - o.bbox_max[0], y1 - o.bbox_max[1])
                sofas_free += behind[o.yaw_quarter_turns] > 0.5  # its back (local -x) far from the wall there
    assert islands >= 1 and sofas_free >= 1 and ajar >= 1, (islands, sofas_free, ajar)


def test_dense_houses_hold_small_things_whose_state_or_colour_shows_only_up_close() -> None:
    seen: Counter[str] = Counter()
    for seed in DENSE_SEEDS:
        for o in dense(seed).objects:
            size = max(b - a for a, b in zip(o.bbox_min, o.bbox_max))
            if size < 0.5 and o.attributes.state is not None:
                seen[o.category] += 1
    assert len(seen) >= 4, seen
    for name in ("phone", "desk lamp", "coffee maker", "router"):  # the state shows on a small part
        category = get_category(name)
        size = tuple(float(np.mean(r)) for r in (category.size.depth_m, category.size.width_m, category.size.height_m))
        off, on = (set(build_parts(category, size, category.palette[0], v)) for v in category.state.values)
        changed = off ^ on
        assert changed and all(p.emissive for p in on - off)
        biggest = max(sorted((b - a for a, b in zip(p.min_xyz, p.max_xyz)), reverse=True)[:2] for p in changed)
        assert biggest[0] * biggest[1] <= 0.01, name  # at most 1 dm² of a face changes
    for name in ("toothbrush", "jar", "pen holder"):  # the named colour is that of a small part
        category = get_category(name)
        parts = build_parts(category, (0.08, 0.08, 0.16), "red", None)
        coloured = [p for p in parts if p.rgb == get_colour_rgb("red")]
        assert coloured and len(coloured) < len(parts)


def test_support_surfaces_are_tops_of_parts() -> None:
    from obsgraph.envs.embedded.catalog import support_surfaces

    with_surfaces = 0
    for category in CATEGORIES:
        s = category.size
        for size in ((s.depth_m[0], s.width_m[0], s.height_m[0]), (s.depth_m[1], s.width_m[1], s.height_m[1])):
            surfaces = support_surfaces(category, size)
            with_surfaces += bool(surfaces)
            parts = build_parts(
                category, size, category.palette[0], category.state.values[0] if category.state else None
            )
            for surface in surfaces:
                # the top of one part (within 1 cm below: a stove's burners stand 8 mm proud) carries it all,
                # or the tops of parts level with it together span it (a washer's body and control panel)
                under = [
                    p
                    for p in parts
                    if -1e-6 <= surface.z - p.max_xyz[2] <= 0.01
                    and p.min_xyz[0] <= surface.min_xy[0] + 1e-6
                    and surface.max_xy[0] <= p.max_xyz[0] + 1e-6
                    and p.min_xyz[1] <= surface.min_xy[1] + 1e-6
                    and surface.max_xy[1] <= p.max_xyz[1] + 1e-6
                ]
                level = [p for p in parts if abs(p.max_xyz[2] - surface.z) < 1e-6]
                spans = level and (
                    min(p.min_xyz[0] for p in level) <= surface.min_xy[0] + 1e-6
                    and max(p.max_xyz[0] for p in level) >= surface.max_xy[0] - 1e-6
                    and min(p.min_xyz[1] for p in level) <= surface.min_xy[1] + 1e-6
                    and max(p.max_xyz[1] for p in level) >= surface.max_xy[1] - 1e-6
                )
                assert under or spans, category.name
                if surface.is_level:  # nothing of the shelf in the free space above a level
                    for p in parts:
                        overlap = [
                            min(p.max_xyz[a], hi) - max(p.min_xyz[a], lo)
                            for a, lo, hi in (
                                (0, surface.min_xy[0], surface.max_xy[0]),
                                (1, surface.min_xy[1], surface.max_xy[1]),
                                (2, surface.z, surface.z + surface.clear_m),
                            )
                        ]
                        assert min(overlap) <= 1e-6, category.name
    assert with_surfaces >= 20
    for category in CATEGORIES:
        assert all(
            has_category(c) and get_category(c).placement is not Placement.SUPPORT for c in category.dense_supports
        ), category.name
        assert all(t in {r.name for r in ROOM_TYPES} for t, _ in category.dense_room_weights), category.name


def test_an_ajar_door_is_a_staircase_between_closed_and_open() -> None:
    from obsgraph.envs.embedded.catalog import build_ajar_door

    door = get_category("door")
    size = (0.04, 0.84, 2.08)
    ajar = build_ajar_door(size, "white", 60.0)
    lo, hi = _bbox(ajar)
    _, open_hi = _bbox(build_parts(door, size, "white", "open"))
    assert len(ajar) == 9 and lo[0] >= size[0] / 2 - 1e-9  # in front of the wall plane, towards the room
    assert hi[0] - size[0] / 2 == pytest.approx(size[1] * np.sin(np.radians(60.0)))
    assert hi[0] < open_hi[0]
    with pytest.raises(ConfigError):
        build_ajar_door(size, "white", 95.0)
