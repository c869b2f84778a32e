"""The shared room-naming rule: one numbering for the house, the graph and the answers."""

from __future__ import annotations

import pytest

from obsgraph.core import FormatError
from obsgraph.core.vocabulary import ROOM_COLUMN_M, room_names


def test_single_rooms_take_their_type_and_untyped_rooms_are_rooms() -> None:
    assert room_names(["kitchen", None], [(0.0, 0.0), (3.0, 0.0)]) == ("kitchen", "room")


def test_same_type_rooms_are_numbered_west_to_east_whatever_their_order() -> None:
    centres = [(6.0, 0.0), (0.0, 0.0), (3.0, 0.0)]
    names = room_names(["bedroom"] * 3, centres)
    assert names == ("bedroom 3", "bedroom 1", "bedroom 2")
    reordered = room_names(["bedroom"] * 3, centres[::-1])
    assert reordered == names[::-1]


def test_a_column_is_numbered_south_to_north_despite_small_east_west_noise() -> None:
    # Two stacked bathrooms: the graph's region centroids differ from the house's by a few cm.
    house = room_names(["bathroom", "bathroom"], [(2.0, 5.0), (2.0, 1.0)])
    graph = room_names(["bathroom", "bathroom"], [(1.9, 5.1), (2.1, 0.9)])
    assert house == graph == ("bathroom 2", "bathroom 1")
    apart = room_names(["bathroom", "bathroom"], [(2.0 + ROOM_COLUMN_M, 1.0), (2.0, 5.0)])
    assert apart == ("bathroom 2", "bathroom 1")


def test_lengths_must_agree() -> None:
    with pytest.raises(FormatError, match="2 types for 1 centres"):
        room_names(["kitchen", "bedroom"], [(0.0, 0.0)])
