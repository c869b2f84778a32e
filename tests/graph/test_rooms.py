"""The room layer: Bayes fusion of room likelihoods, geometric room segmentation, room typing,
room–view/object assignment, stable room indices and the state round trip.

The free-space masks are drawn by hand on a 0.1 m grid (rows along y, origin at (0, 0)), so every
room, wall and doorway is known cell by cell.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from obsgraph.core import ConfigError, FormatError, NodeNotFound, config_from_dict, config_to_dict, room_id
from obsgraph.envs.embedded.catalog import ROOM_TYPES
from obsgraph.graph.rooms import (
    DEFAULT_ROOM_TYPES,
    RoomLayer,
    RoomLayerConfig,
    RoomLayerState,
    RoomSegmentation,
    RoomSegmentationConfig,
    ViewRoomEvidence,
    segment_rooms,
)
from obsgraph.perception.rooms import DEFAULT_ROOM_TYPES as PERCEPTION_ROOM_TYPES
from obsgraph.perception.rooms import RoomPrediction

CELL_M = 0.1
TYPES = ("kitchen", "bedroom", "bathroom")


def two_rooms() -> np.ndarray:
    """Two 3.9 m × 3.8 m rooms side by side (x < 4.0 m and x > 4.1 m), joined by a 0.8 m doorway
    in the wall column 40 (rows 16–23)."""
    free = np.zeros((40, 81), bool)
    free[1:39, 1:40] = True
    free[1:39, 41:80] = True
    free[16:24, 40] = True
    return free


def rooms_over_hallway(hallway_rows: int) -> np.ndarray:
    """A hallway ``hallway_rows`` cells wide along the bottom (rows 1..), and two rooms above it
    (split by the wall column 40), each with a 0.8 m doorway down into the hallway."""
    top = 1 + hallway_rows
    free = np.zeros((top + 45, 81), bool)
    free[1:top, 1:80] = True
    free[top + 1 : top + 44, 1:40] = True
    free[top + 1 : top + 44, 41:80] = True
    free[top, 15:23] = True
    free[top, 55:63] = True
    return free


def layer_with_two_rooms(config: RoomLayerConfig | None = None) -> RoomLayer:
    layer = RoomLayer(config or RoomLayerConfig(room_types=TYPES))
    layer.update_segmentation(two_rooms(), (0.0, 0.0), CELL_M)
    return layer


def evidence(
    view: int,
    camera_xy: tuple[float, float],
    probs: dict[str, float],
    likelihoods: dict[int, dict[str, float]] | None = None,
    objects: tuple[int, ...] = (),
) -> ViewRoomEvidence:
    return ViewRoomEvidence(view, camera_xy, probs, likelihoods or {}, objects)


UNIFORM = {t: 1.0 / 3.0 for t in TYPES}


# ---------------------------------------------------------------------------------- config


def test_default_room_types_are_the_embedded_catalogue() -> None:
    assert DEFAULT_ROOM_TYPES == tuple(r.name for r in ROOM_TYPES) == PERCEPTION_ROOM_TYPES
    assert RoomLayerConfig().room_types == DEFAULT_ROOM_TYPES


def test_config_round_trips_strictly_and_rejects_bad_values() -> None:
    config = RoomLayerConfig(
        room_types=TYPES,
        prior=(0.5, 0.25, 0.25),
        segmentation=RoomSegmentationConfig(door_width_m=0.9, min_room_area_m2=2.0),
    )
    assert config_from_dict(RoomLayerConfig, config_to_dict(config)) == config
    with pytest.raises(ConfigError, match="unknown key"):
        config_from_dict(RoomLayerConfig, {"min_view_probability": 0.5})
    for bad in (
        {"room_types": ()},
        {"room_types": ("a", "a")},
        {"prior": (1.0,)},
        {"likelihood_floor": 0.0},
        {"min_view_prob": 1.5},
        {"match_iou": 0.0},
        {"locate_radius_m": -1.0},
    ):
        with pytest.raises(ConfigError):
            RoomLayerConfig(**{"room_types": TYPES, **bad})
    with pytest.raises(ConfigError):
        RoomSegmentationConfig(door_width_m=0.0)


# ------------------------------------------------------------------------------------ Bayes


def test_bayes_fusion_matches_the_hand_computed_posterior() -> None:
    layer = RoomLayer(RoomLayerConfig(room_types=("kitchen", "bedroom")))
    layer.add_view_evidence(ViewRoomEvidence(0, (0, 0), {"kitchen": 1.0}, {5: {"kitchen": 0.8, "bedroom": 0.2}}))
    layer.add_view_evidence(ViewRoomEvidence(1, (0, 0), {"kitchen": 1.0}, {5: {"kitchen": 0.6, "bedroom": 0.4}}))
    # 0.8·0.6 / (0.8·0.6 + 0.2·0.4) = 0.48 / 0.56 = 6/7
    posterior = layer.object_room_posterior(5)
    assert posterior["kitchen"] == pytest.approx(6 / 7, abs=1e-12)
    assert posterior["bedroom"] == pytest.approx(1 / 7, abs=1e-12)
    assert layer.object_room_type(5) == "kitchen"


def test_a_prior_enters_the_posterior() -> None:
    layer = RoomLayer(RoomLayerConfig(room_types=("kitchen", "bedroom"), prior=(1.0, 3.0)))
    layer.add_view_evidence(ViewRoomEvidence(0, (0, 0), {"kitchen": 1.0}, {5: {"kitchen": 0.8, "bedroom": 0.2}}))
    layer.add_view_evidence(ViewRoomEvidence(1, (0, 0), {"kitchen": 1.0}, {5: {"kitchen": 0.6, "bedroom": 0.4}}))
    # 0.25·0.48 : 0.75·0.08 = 0.12 : 0.06
    assert layer.object_room_posterior(5)["kitchen"] == pytest.approx(2 / 3, abs=1e-12)


def test_log_space_is_exact_for_tiny_likelihoods() -> None:
    layer = RoomLayer(RoomLayerConfig(room_types=("kitchen", "bedroom")))
    for view in range(10):
        layer.add_view_evidence(
            ViewRoomEvidence(view, (0, 0), {"bedroom": 1.0}, {1: {"kitchen": 1e-300, "bedroom": 2e-300}})
        )
    # ten factors of 2 in favour of the bedroom: 1024 / 1025
    assert layer.object_room_posterior(1)["bedroom"] == pytest.approx(1024 / 1025, rel=1e-12)
    assert all(math.isfinite(p) for p in layer.object_room_posterior(1).values())


def test_a_zero_likelihood_is_floored_not_a_veto() -> None:
    layer = RoomLayer(RoomLayerConfig(room_types=("kitchen", "bedroom"), likelihood_floor=1e-6))
    layer.add_view_evidence(ViewRoomEvidence(0, (0, 0), {"kitchen": 1.0}, {1: {"kitchen": 1.0}}))  # bedroom missing = 0
    assert layer.object_room_posterior(1)["bedroom"] == pytest.approx(1e-6 / (1 + 1e-6), rel=1e-9)
    for view in range(1, 4):  # three views of 1e6 each way out-vote it
        layer.add_view_evidence(ViewRoomEvidence(view, (0, 0), {"bedroom": 1.0}, {1: {"kitchen": 0.0, "bedroom": 1.0}}))
    assert layer.object_room_type(1) == "bedroom"


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(*[st.floats(0.01, 1.0)] * 3), min_size=1, max_size=6))
def test_the_posterior_is_the_normalised_product_in_any_order(likelihoods: list[tuple[float, float, float]]) -> None:
    expected = np.prod(np.array(likelihoods), axis=0)
    expected /= expected.sum()
    forward, backward = RoomLayer(RoomLayerConfig(room_types=TYPES)), RoomLayer(RoomLayerConfig(room_types=TYPES))
    for view, values in enumerate(likelihoods):
        forward.add_view_evidence(evidence(view, (0, 0), UNIFORM, {3: dict(zip(TYPES, values))}))
    for view, values in reversed(list(enumerate(likelihoods))):
        backward.add_view_evidence(evidence(view, (0, 0), UNIFORM, {3: dict(zip(TYPES, values))}))
    posterior = list(forward.object_room_posterior(3).values())
    np.testing.assert_allclose(posterior, expected, rtol=1e-9)
    assert forward.object_room_posterior(3) == backward.object_room_posterior(3)


def test_an_object_below_the_posterior_threshold_has_no_type() -> None:
    layer = RoomLayer(RoomLayerConfig(room_types=TYPES, min_object_posterior=0.5))
    layer.add_view_evidence(evidence(0, (0, 0), UNIFORM, {1: {"kitchen": 0.45, "bedroom": 0.35, "bathroom": 0.2}}))
    assert max(layer.object_room_posterior(1).values()) == pytest.approx(0.45)
    assert layer.object_room_type(1) is None


def test_bad_evidence_raises_typed_errors() -> None:
    layer = RoomLayer(RoomLayerConfig(room_types=TYPES))
    with pytest.raises(FormatError, match="unknown room type 'garage'"):
        layer.add_view_evidence(evidence(0, (0, 0), {"garage": 1.0}))
    with pytest.raises(FormatError, match="non-negative"):
        evidence(0, (0, 0), {"kitchen": -1.0})
    with pytest.raises(FormatError, match="positive"):
        evidence(0, (0, 0), UNIFORM, {1: {"kitchen": 0.0}})
    with pytest.raises(FormatError, match="camera_xy"):
        evidence(0, (0, math.nan), UNIFORM)
    layer.add_view_evidence(evidence(0, (0, 0), UNIFORM, {1: {"kitchen": 1.0}}))
    with pytest.raises(FormatError, match="already has room evidence"):
        layer.add_view_evidence(evidence(0, (0, 0), UNIFORM))
    with pytest.raises(NodeNotFound, match="O9"):
        layer.object_room_posterior(9)
    with pytest.raises(NodeNotFound, match="V4"):
        layer.rooms_of_view(4)
    with pytest.raises(NodeNotFound, match="R0"):
        layer.get_room(0)


def test_evidence_from_a_room_prediction() -> None:
    prediction = RoomPrediction(("kitchen",), {"kitchen": 0.75, "bedroom": 0.25}, {4: {"kitchen": 0.9, "bedroom": 0.1}})
    record = ViewRoomEvidence.from_prediction(3, np.array([1.0, 2.0]), prediction, object_indices=(8,))
    assert record.view_index == 3 and record.camera_xy == (1.0, 2.0)
    assert record.object_indices == (4, 8)
    assert dict(record.type_probs) == {"kitchen": 0.75, "bedroom": 0.25}


# ----------------------------------------------------------------------------- segmentation


def test_two_rooms_split_at_the_doorway() -> None:
    free = two_rooms()
    segmentation = segment_rooms(free, CELL_M, (0.0, 0.0))
    assert [r.label for r in segmentation.regions] == [1, 2]
    labels = segmentation.labels
    assert np.all(labels[free[:, :40].nonzero()] == 1)  # every cell of the left room
    right = np.zeros_like(free)
    right[:, 41:] = free[:, 41:]
    assert np.all(labels[right] == 2)
    assert set(labels[16:24, 40].tolist()) <= {1, 2}
    assert np.array_equal(labels > 0, free)  # every free cell is in a room, nothing else
    left, right_region = segmentation.regions
    assert left.area_m2 + right_region.area_m2 == pytest.approx(free.sum() * CELL_M**2)
    assert left.bbox_min_xy == pytest.approx((0.1, 0.1)) and left.bbox_max_xy[1] == pytest.approx(3.9)
    assert left.centroid_xy[1] == pytest.approx(2.0)
    assert right_region.bbox_max_xy == pytest.approx((8.0, 3.9))


def test_a_hallway_wider_than_a_door_is_a_room_of_its_own() -> None:
    free = rooms_over_hallway(hallway_rows=14)  # 1.4 m
    labels = segment_rooms(free, CELL_M, (0.0, 0.0)).labels
    assert labels.max() == 3
    hallway, room_a, room_b = labels[1:15, 1:80], labels[16:59, 1:40], labels[16:59, 41:80]
    assert len(np.unique(hallway)) == len(np.unique(room_a)) == len(np.unique(room_b)) == 1
    assert len({hallway[0, 0], room_a[0, 0], room_b[0, 0]}) == 3


def test_a_corridor_narrower_than_a_door_joins_the_rooms_it_connects() -> None:
    free = rooms_over_hallway(hallway_rows=6)  # 0.6 m: no seed of its own
    segmentation = segment_rooms(free, CELL_M, (0.0, 0.0))
    assert len(segmentation.regions) == 2
    assert np.array_equal(segmentation.labels > 0, free)
    corridor = segmentation.labels[1:7, 1:80]
    assert corridor[0, 0] == segmentation.labels[20, 20] and corridor[0, -1] == segmentation.labels[20, 60]


def test_small_regions_are_absorbed_or_dropped() -> None:
    free = np.zeros((40, 60), bool)
    free[1:39, 1:40] = True
    free[14:26, 41:53] = True  # a 1.2 m × 1.2 m alcove behind the doorway
    free[16:24, 40] = True
    assert len(segment_rooms(free, CELL_M, (0, 0), RoomSegmentationConfig(1.0, 1.0)).regions) == 2
    absorbed = segment_rooms(free, CELL_M, (0, 0), RoomSegmentationConfig(1.0, 2.0))
    assert len(absorbed.regions) == 1 and np.array_equal(absorbed.labels > 0, free)
    isolated = np.zeros((40, 60), bool)
    isolated[1:39, 1:40] = True
    isolated[5:35, 50:55] = True  # 0.5 m × 3 m strip, no seed, 1.5 m²
    isolated[5:8, 57:59] = True  # 0.06 m², no seed
    segmentation = segment_rooms(isolated, CELL_M, (0, 0), RoomSegmentationConfig(1.0, 1.0))
    assert len(segmentation.regions) == 2
    assert np.all(segmentation.labels[5:35, 50:55] == 2) and np.all(segmentation.labels[5:8, 57:59] == 0)


def test_segmentation_input_errors_and_empty_masks() -> None:
    with pytest.raises(FormatError, match="bool"):
        segment_rooms(two_rooms().astype(np.uint8), CELL_M, (0, 0))
    with pytest.raises(FormatError, match="cell_size_m"):
        segment_rooms(two_rooms(), 0.0, (0, 0))
    with pytest.raises(FormatError, match="origin_xy"):
        segment_rooms(two_rooms(), CELL_M, (0, 0, 0))
    assert segment_rooms(np.zeros((5, 5), bool), CELL_M, (0, 0)).regions == ()


def test_label_lookup_and_nearest_region() -> None:
    segmentation = segment_rooms(two_rooms(), CELL_M, (1.0, -1.0))
    assert segmentation.label_at([[2.0, 1.0], [7.0, 1.0], [5.05, 2.05], [-5.0, 0.0]]).tolist() == [1, 2, 0, 0]
    # (5.05, 2.45) is the wall cell (col 40, row 34): 0.1 m from both rooms, the nearest wins either way
    assert segmentation.locate((5.05, 2.45), 0.15) in (1, 2)
    assert segmentation.locate((5.05, 2.45), 0.05) == 0
    assert segmentation.locate((1.05, -0.95), 0.2) == 1  # a corner wall cell next to room 1
    assert segmentation.region_mask(2).sum() == segmentation.get_region(2).cell_count
    with pytest.raises(NodeNotFound):
        segmentation.get_region(3)
    assert segmentation == RoomSegmentation(segmentation.labels.copy(), CELL_M, (1.0, -1.0))


# ---------------------------------------------------------------------------- rooms & types


def test_rooms_are_typed_and_named_from_the_evidence_located_in_them() -> None:
    layer = layer_with_two_rooms()
    layer.set_object_centers({1: (1.0, 1.0, 0.5), 2: (6.5, 3.0)})
    layer.add_view_evidence(
        evidence(
            0, (2.0, 2.0), {"kitchen": 0.9, "bedroom": 0.1}, {1: {"kitchen": 0.9, "bedroom": 0.05, "bathroom": 0.05}}
        )
    )
    layer.add_view_evidence(
        evidence(
            1, (6.0, 2.0), {"kitchen": 0.2, "bedroom": 0.8}, {2: {"kitchen": 0.1, "bedroom": 0.8, "bathroom": 0.1}}
        )
    )
    kitchen, bedroom = layer.rooms
    assert (kitchen.index, kitchen.room_type, kitchen.name, kitchen.node_id) == (0, "kitchen", "kitchen", room_id(0))
    assert (bedroom.index, bedroom.room_type, bedroom.name) == (1, "bedroom", "bedroom")
    # view 0's probabilities plus object 1's posterior (0.9, 0.05, 0.05)
    assert kitchen.type_scores == pytest.approx((1.8, 0.15, 0.05))
    assert layer.room_at((3.0, 3.0)) == 0 and layer.room_at((7.0, 1.0)) == 1 and layer.room_at((20.0, 1.0)) is None
    assert layer.room_of_object(1) == 0 and layer.objects_of_room(0) == (1,)
    assert layer.views_of_room(1) == (1,)


def test_two_rooms_of_one_type_are_two_instances_and_untyped_rooms_have_no_type() -> None:
    layer = layer_with_two_rooms()
    assert [(r.room_type, r.name) for r in layer.rooms] == [(None, "room 1"), (None, "room 2")]
    layer.add_view_evidence(evidence(0, (2.0, 2.0), {"bedroom": 1.0}))
    assert [(r.room_type, r.name) for r in layer.rooms] == [("bedroom", "bedroom"), (None, "room")]
    layer.add_view_evidence(evidence(1, (6.0, 2.0), {"bedroom": 0.7, "bathroom": 0.3}))
    assert [(r.index, r.name) for r in layer.rooms] == [(0, "bedroom 1"), (1, "bedroom 2")]


def test_same_type_rooms_are_numbered_west_to_east_as_the_house_numbers_them() -> None:
    labels = np.zeros((40, 81), np.int32)
    labels[1:39, 41:80] = 1  # the east room is found first and takes index 0
    labels[1:39, 1:40] = 2
    layer = RoomLayer(RoomLayerConfig(room_types=TYPES))
    layer.set_segmentation(RoomSegmentation(labels, CELL_M, (0.0, 0.0)))
    layer.add_view_evidence(evidence(0, (2.0, 2.0), {"bedroom": 1.0}))
    layer.add_view_evidence(evidence(1, (6.0, 2.0), {"bedroom": 1.0}))
    assert [(r.index, r.centroid_xy[0] > 4.0, r.name) for r in layer.rooms] == [
        (0, True, "bedroom 2"),
        (1, False, "bedroom 1"),
    ]


def test_direct_room_predictions_assign_views_to_the_rooms_they_see() -> None:
    layer = layer_with_two_rooms()
    layer.set_object_centers({3: (7.0, 1.0)})  # in the right room, no likelihood
    layer.add_view_evidence(evidence(0, (2.0, 2.0), {"kitchen": 0.9, "bedroom": 0.1}))
    layer.add_view_evidence(evidence(1, (6.0, 2.0), {"bedroom": 1.0}))
    # camera in the kitchen, predicted "bedroom": the bedroom is seen through object 3, and the
    # view stays a view of the kitchen, where it was taken (a view through a doorway)
    layer.add_view_evidence(evidence(2, (2.0, 2.0), {"kitchen": 0.3, "bedroom": 0.7}, objects=(3,)))
    # camera in the kitchen, the bedroom seen only weakly (p = 0.3 < min_view_prob)
    layer.add_view_evidence(evidence(3, (2.0, 2.0), {"kitchen": 0.7, "bedroom": 0.3}, objects=(3,)))
    assert [r.room_type for r in layer.rooms] == ["kitchen", "bedroom"]
    assert layer.rooms_of_view(0) == (0,)
    assert layer.rooms_of_view(2) == (0, 1)
    assert layer.rooms_of_view(3) == (0,)
    # camera in the bedroom (room 1) looking into the kitchen: its own room comes first
    layer.set_object_centers({3: (7.0, 1.0), 4: (1.0, 1.0)})
    layer.add_view_evidence(evidence(4, (6.0, 2.0), {"kitchen": 0.8, "bedroom": 0.2}, objects=(4,)))
    assert [r.room_type for r in layer.rooms] == ["kitchen", "bedroom"]
    assert layer.rooms_of_view(4) == (1, 0)
    # with a lower threshold the weakly seen bedroom counts too
    loose = layer_with_two_rooms(RoomLayerConfig(room_types=TYPES, min_view_prob=0.25))
    loose.set_object_centers({3: (7.0, 1.0)})
    for view, camera, probs, objects in (
        (0, (2.0, 2.0), {"kitchen": 0.9, "bedroom": 0.1}, ()),
        (1, (6.0, 2.0), {"bedroom": 1.0}, ()),
        (3, (2.0, 2.0), {"kitchen": 0.7, "bedroom": 0.3}, (3,)),
    ):
        loose.add_view_evidence(evidence(view, camera, probs, objects=objects))
    assert loose.rooms_of_view(3) == (0, 1)


def test_object_cues_assign_views_to_the_rooms_of_their_objects() -> None:
    layer = layer_with_two_rooms()
    layer.set_object_centers({2: (6.5, 3.0), 4: (1.0, 3.0)})
    layer.add_view_evidence(evidence(0, (2.0, 2.0), {"kitchen": 1.0}))
    layer.add_view_evidence(evidence(1, (6.0, 2.0), {"bedroom": 1.0}, {2: {"kitchen": 0.1, "bedroom": 0.9}}))
    # an uninformative view standing in the kitchen that shows the bed
    layer.add_view_evidence(evidence(2, (2.0, 2.0), UNIFORM, {2: {"kitchen": 0.4, "bedroom": 0.6}}))
    assert layer.room_of_object(2) == 1
    assert layer.rooms_of_view(2) == (0, 1)  # the bed's room by the cue, the kitchen where it stands
    assert layer.views_of_room(1) == (1, 2) and layer.views_of_room(0) == (0, 2)
    # object 4 lies in the kitchen but its posterior says bedroom: it stays unassigned
    layer.add_view_evidence(evidence(3, (2.0, 2.0), {"kitchen": 1.0}, {4: {"kitchen": 0.05, "bedroom": 0.95}}))
    assert layer.object_room_type(4) == "bedroom"
    assert layer.rooms[0].room_type == "kitchen"
    assert layer.room_of_object(4) is None and layer.objects_of_room(0) == ()


def test_objects_on_furniture_are_located_in_the_nearest_room() -> None:
    free = two_rooms()
    free[10:14, 5:9] = False  # a table in the left room: its centre is not free space
    layer = RoomLayer(RoomLayerConfig(room_types=TYPES, locate_radius_m=0.5))
    layer.update_segmentation(free, (0.0, 0.0), CELL_M)
    layer.set_object_centers({1: (0.7, 1.2)})
    layer.add_view_evidence(evidence(0, (2.0, 2.0), {"kitchen": 1.0}, {1: {"kitchen": 1.0}}))
    assert layer.room_at((0.7, 1.2)) == 0 and layer.room_of_object(1) == 0


# --------------------------------------------------------------------------- re-segmentation


def test_resegmentation_keeps_room_indices_where_regions_overlap() -> None:
    layer = RoomLayer(RoomLayerConfig(room_types=TYPES))
    first = layer.update_segmentation(two_rooms(), (0.0, 0.0), CELL_M)
    assert (first.kept, first.created, first.removed) == ((), (0, 1), ())
    assert layer.room_at((6.0, 2.0)) == 1
    # the same house on a grown map with another origin (10 more cells to the left and below)
    grown = np.pad(two_rooms(), ((10, 0), (10, 5)))
    second = layer.update_segmentation(grown, (-1.0, -1.0), CELL_M)
    assert (second.kept, second.created, second.removed) == ((0, 1), (), ())
    assert layer.room_at((2.0, 2.0)) == 0 and layer.room_at((6.0, 2.0)) == 1
    # a wall with a doorway splits the right room: both halves are new rooms
    split = two_rooms()
    split[20, 41:80] = False
    split[20, 55:63] = True
    third = layer.update_segmentation(split, (0.0, 0.0), CELL_M)
    assert (third.kept, third.created, third.removed) == ((0,), (2, 3), (1,))
    # back to one right room: a new index again, never a reused one
    fourth = layer.update_segmentation(two_rooms(), (0.0, 0.0), CELL_M)
    assert (fourth.kept, fourth.created, fourth.removed) == ((0,), (4,), (2, 3))
    assert [r.index for r in layer.rooms] == [0, 4]


# ------------------------------------------------------------------------ object bookkeeping


def test_merging_and_removing_objects_and_views() -> None:
    layer = RoomLayer(RoomLayerConfig(room_types=("kitchen", "bedroom")))
    layer.add_view_evidence(ViewRoomEvidence(0, (0, 0), {"kitchen": 1.0}, {1: {"kitchen": 0.8, "bedroom": 0.2}}))
    layer.add_view_evidence(ViewRoomEvidence(1, (0, 0), {"kitchen": 1.0}, {2: {"kitchen": 0.6, "bedroom": 0.4}}))
    layer.merge_objects(1, 2)
    assert layer.object_room_posterior(1)["kitchen"] == pytest.approx(6 / 7, abs=1e-12)
    assert layer.object_indices == (1,)
    with pytest.raises(NodeNotFound):
        layer.object_room_posterior(2)
    layer.remove_view(1)
    assert layer.object_room_posterior(1)["kitchen"] == pytest.approx(0.8, abs=1e-12)
    layer.remove_object(1)
    assert layer.object_indices == ()
    with pytest.raises(NodeNotFound):
        layer.remove_view(1)


# ---------------------------------------------------------------------------------- state


def test_state_round_trip_is_exact() -> None:
    layer = layer_with_two_rooms(RoomLayerConfig(room_types=TYPES, prior=(0.5, 0.3, 0.2)))
    layer.set_object_centers({1: (1.0, 1.0), 2: (6.5, 3.0), 3: (7.0, 1.0)})
    layer.add_view_evidence(
        evidence(
            0, (2.0, 2.0), {"kitchen": 0.9, "bedroom": 0.1}, {1: {"kitchen": 0.7, "bedroom": 1e-300, "bathroom": 0.1}}
        )
    )
    layer.add_view_evidence(evidence(5, (6.0, 2.0), {"bedroom": 1.0}, {2: {"bedroom": 0.9, "bathroom": 0.3}}, (3,)))
    layer.update_segmentation(np.pad(two_rooms(), ((0, 0), (3, 0))), (-0.3, 0.0), CELL_M)
    state = layer.to_state()
    document = json.loads(json.dumps(state.document))
    restored = RoomLayer.from_state(RoomLayerState(arrays=dict(state.arrays), document=document))
    assert restored == layer
    assert restored.rooms == layer.rooms
    assert restored.object_room_posterior(1) == layer.object_room_posterior(1)
    assert restored.rooms_of_view(5) == layer.rooms_of_view(5)
    assert restored.segmentation == layer.segmentation
    empty = RoomLayer()
    assert RoomLayer.from_state(empty.to_state()) == empty


def test_malformed_states_raise_format_errors() -> None:
    state = layer_with_two_rooms().to_state()
    with pytest.raises(FormatError, match="version"):
        RoomLayer.from_state(RoomLayerState(state.arrays, {**state.document, "version": 99}))
    with pytest.raises(FormatError, match="not a room-layer state"):
        RoomLayer.from_state(RoomLayerState(state.arrays, {**state.document, "views": [{"view_index": -1}]}))
    with pytest.raises(FormatError, match="segmentation_labels"):
        RoomLayer.from_state(RoomLayerState({}, state.document))
    with pytest.raises(FormatError, match="room_of_label"):
        bad = {**state.document, "segmentation": {**state.document["segmentation"], "room_of_label": [[1, 0]]}}
        RoomLayer.from_state(RoomLayerState(state.arrays, bad))
