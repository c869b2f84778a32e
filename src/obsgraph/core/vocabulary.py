"""Shared vocabulary of labels that several layers must agree on."""

from __future__ import annotations

__all__ = ["DEFAULT_ROOM_TYPES"]

#: The room types of the embedded world, and the default room vocabulary of the room layer and
#: the room classifiers (lower case, as they appear in prompts and questions).
DEFAULT_ROOM_TYPES: tuple[str, ...] = (
    "living room", "kitchen", "bedroom", "bathroom", "dining room", "office", "hallway", "laundry room",
    "garage", "closet",
)
