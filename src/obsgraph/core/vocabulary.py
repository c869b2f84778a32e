"""Shared vocabulary of labels that several layers must agree on."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import Literal, get_args

from obsgraph.core.errors import FormatError

__all__ = [
    "DEFAULT_ROOM_TYPES",
    "ROOM_COLUMN_M",
    "room_names",
    "EXPLORATION_KINDS",
    "REFINEMENT_STRATEGIES",
    "ExplorationKind",
    "RefinementStrategy",
]

#: The room types of the embedded world, and the default room vocabulary of the room layer and
#: the room classifiers (lower case, as they appear in prompts and questions).
DEFAULT_ROOM_TYPES: tuple[str, ...] = (
    "living room",
    "kitchen",
    "bedroom",
    "bathroom",
    "dining room",
    "office",
    "hallway",
    "laundry room",
    "garage",
    "closet",
)

#: The three exploration options of the paper (§3.3).
ExplorationKind = Literal["frontier", "room_exploration", "view_refinement"]
#: The accepted :data:`ExplorationKind` values, in the order options are listed.
EXPLORATION_KINDS: tuple[str, ...] = get_args(ExplorationKind)

#: How a view refinement moves: closer (more pixels), wider (more context), another angle.
RefinementStrategy = Literal["closer", "wider", "different_angle"]
#: The accepted :data:`RefinementStrategy` values.
REFINEMENT_STRATEGIES: tuple[str, ...] = get_args(RefinementStrategy)


#: Rooms whose floor centres lie within this many metres east–west of each other form one column
#: of :func:`room_names`, numbered south to north.
ROOM_COLUMN_M = 1.0


def room_names(room_types: Sequence[str | None], centres_xy: Sequence[tuple[float, float]]) -> tuple[str, ...]:
    """The names of a house's rooms, one numbering for the house, the graph and the answers.

    A room is named by its type (``"room"`` when untyped); when several rooms share a type they
    are numbered from 1 west to east by the centre of their floor, and rooms whose centres lie
    within :data:`ROOM_COLUMN_M` east–west of the first of a column are numbered south to north.
    The rule reads only the floor plan, so a graph whose rooms match the house's names them as
    the house does, whatever order it found them in.

    >>> room_names(["bedroom", "kitchen", "bedroom", "bedroom"], [(5.0, 0.0), (0.0, 0.0), (1.0, 4.0), (1.2, 0.5)])
    ('bedroom 3', 'kitchen', 'bedroom 2', 'bedroom 1')
    """
    if len(room_types) != len(centres_xy):
        raise FormatError(f"room_names: {len(room_types)} types for {len(centres_xy)} centres")
    bases = ["room" if t is None else t for t in room_types]
    totals = Counter(bases)
    names = list(bases)
    for base in (b for b in totals if totals[b] > 1):
        members = sorted((i for i, b in enumerate(bases) if b == base), key=lambda i: (centres_xy[i][0], i))
        ordered: list[int] = []
        while members:
            column = [i for i in members if centres_xy[i][0] - centres_xy[members[0]][0] < ROOM_COLUMN_M]
            ordered += sorted(column, key=lambda i: (centres_xy[i][1], centres_xy[i][0], i))
            members = [i for i in members if i not in column]
        for number, i in enumerate(ordered, start=1):
            names[i] = f"{base} {number}"
    return tuple(names)
