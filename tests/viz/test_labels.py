"""Map labels placed without overlaps, and the legend band."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from obsgraph.envs.embedded.house import generate_house
from obsgraph.envs.embedded.plan import floor_plan
from obsgraph.viz.house_map import plan_labels
from obsgraph.viz.labels import (
    LegendEntry,
    MapLabel,
    append_legend,
    boxes_overlap,
    draw_labels,
    legend_height,
    place_labels,
)


def _no_overlaps(boxes) -> bool:
    placed = [b for b in boxes if b is not None]
    return not any(boxes_overlap(a, b) for a, b in itertools.combinations(placed, 2))


def test_labels_on_one_point_go_around_it_without_overlapping() -> None:
    boxes = place_labels([(50.0, 50.0)] * 6, [(20.0, 10.0)] * 6, (0.0, 0.0, 100.0, 100.0))
    assert all(b is not None for b in boxes) and _no_overlaps(boxes)
    assert boxes[0] == (40.0, 45.0, 60.0, 55.0)  # the first one on its anchor
    beside = place_labels([(50.0, 50.0)], [(20.0, 10.0)], (0.0, 0.0, 100.0, 100.0), centred=False)[0]
    assert beside is not None and not boxes_overlap(beside, (49.0, 49.0, 51.0, 51.0))


def test_labels_keep_inside_the_picture_and_off_the_markers() -> None:
    marker = (45.0, 45.0, 55.0, 55.0)
    boxes = place_labels([(2.0, 2.0), (50.0, 50.0)], [(20.0, 10.0), (10.0, 6.0)], (0.0, 0.0, 100.0, 100.0), [marker])
    assert boxes[0] is not None and boxes[0][0] >= 0.0 and boxes[0][1] >= 0.0
    assert boxes[1] is not None and not boxes_overlap(boxes[1], marker)
    # a label that cannot fit anywhere is left out
    assert place_labels([(5.0, 5.0)], [(50.0, 50.0)], (0.0, 0.0, 10.0, 10.0)) == [None]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 200), st.floats(0, 120), st.floats(4, 60), st.floats(4, 16)), max_size=40))
def test_placed_boxes_never_overlap(labels) -> None:
    bounds = (0.0, 0.0, 200.0, 120.0)
    boxes = place_labels([(x, y) for x, y, _, _ in labels], [(w, h) for _, _, w, h in labels], bounds)
    assert _no_overlaps(boxes)
    assert all(b[0] >= 0 and b[1] >= 0 and b[2] <= 200 and b[3] <= 120 for b in boxes if b is not None)


def test_the_labels_of_a_house_map_do_not_overlap() -> None:
    plan = floor_plan(generate_house(0))
    image = Image.new("RGB", (420, 340), (255, 255, 255))
    x0, _, _, y1 = plan.bounds_xy
    labels = plan_labels(plan, lambda x, y: (40 + (x - x0) * 30, 40 + (y1 - y) * 30), 9)
    boxes = draw_labels(image, labels)
    assert _no_overlaps(boxes)
    assert all(b is not None for b in boxes[: len(plan.rooms)])  # every room is named
    assert sum(b is not None for b in boxes) > 0.6 * len(labels)
    # what is written is inside the box found for it
    ink = np.asarray(image).min(axis=-1) < 128
    inside = np.zeros_like(ink)
    for b in boxes:
        if b is not None:
            inside[max(0, int(b[1]) - 1) : int(b[3]) + 2, max(0, int(b[0]) - 1) : int(b[2]) + 2] = True
    assert ink.any() and not (ink & ~inside).any()


def test_draw_labels_writes_the_text_where_it_was_placed() -> None:
    image = Image.new("RGB", (120, 60), (255, 255, 255))
    [box] = draw_labels(image, [MapLabel("kitchen", (60.0, 30.0), 12)])
    assert box is not None
    ink = np.argwhere(np.asarray(image).min(axis=-1) < 128)
    (top, left), (bottom, right) = ink.min(axis=0), ink.max(axis=0)
    assert box[0] - 1 <= left and right <= box[2] + 1 and box[1] - 1 <= top and bottom <= box[3] + 1


def test_the_legend_band_flows_into_rows() -> None:
    entries = [
        LegendEntry(f"marker kind {k}", (200, 0, 0), marker)
        for k, marker in enumerate(("line", "dot", "ring", "arrow", "box"))
    ]
    wide, narrow = legend_height(entries, 2000), legend_height(entries, 200)
    assert 0 < wide < narrow and legend_height([], 200) == 0
    image = Image.new("RGB", (200, 50), (0, 0, 255))
    out = append_legend(image, entries)
    assert out.size == (200, 50 + narrow)
    assert (np.asarray(out)[:50] == (0, 0, 255)).all()
    assert (np.all(np.asarray(out)[50:] == (200, 0, 0), axis=-1)).sum() > 20  # the swatches
    assert append_legend(image, []) is image
