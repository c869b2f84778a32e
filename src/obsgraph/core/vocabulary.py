"""Shared vocabulary of labels that several layers must agree on."""

from __future__ import annotations

from typing import Literal, get_args

__all__ = [
    "DEFAULT_ROOM_TYPES",
    "EXPLORATION_KINDS",
    "REFINEMENT_STRATEGIES",
    "ExplorationKind",
    "RefinementStrategy",
]

#: The room types of the embedded world, and the default room vocabulary of the room layer and
#: the room classifiers (lower case, as they appear in prompts and questions).
DEFAULT_ROOM_TYPES: tuple[str, ...] = (
    "living room", "kitchen", "bedroom", "bathroom", "dining room", "office", "hallway", "laundry room",
    "garage", "closet",
)

#: The three exploration options of the paper (§3.3).
ExplorationKind = Literal["frontier", "room_exploration", "view_refinement"]
#: The accepted :data:`ExplorationKind` values, in the order options are listed.
EXPLORATION_KINDS: tuple[str, ...] = get_args(ExplorationKind)

#: How a view refinement moves: closer (more pixels), wider (more context), another angle.
RefinementStrategy = Literal["closer", "wider", "different_angle"]
#: The accepted :data:`RefinementStrategy` values.
REFINEMENT_STRATEGIES: tuple[str, ...] = get_args(RefinementStrategy)
