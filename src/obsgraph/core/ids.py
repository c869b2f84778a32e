"""Typed node ids of the scene graph: ``R3`` (room), ``V12`` (view), ``O7`` (object)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import Enum

from obsgraph.core.errors import FormatError

__all__ = ["Layer", "NodeId", "room_id", "view_id", "object_id"]


class Layer(str, Enum):
    """The three layers of the observation-centric scene graph, by their id letter."""

    ROOM = "R"
    VIEW = "V"
    OBJECT = "O"


_ID_PATTERN = re.compile(r"^([RVO])(\d+)$")


@dataclass(frozen=True, slots=True, order=True)
class NodeId:
    """A node id: a layer letter and a non-negative index. Prints as ``R3``, ``V12``, ``O7``."""

    layer: Layer
    index: int

    def __post_init__(self) -> None:
        if self.index < 0:
            raise ValueError(f"node index must be non-negative, got {self.index}")

    def __str__(self) -> str:
        return f"{self.layer.value}{self.index}"

    def __repr__(self) -> str:
        return f"NodeId({self})"

    @classmethod
    def parse(cls, text: str) -> NodeId:
        """Parse ``"V12"`` into ``NodeId(Layer.VIEW, 12)``; raises :class:`FormatError`."""
        match = _ID_PATTERN.match(text.strip())
        if match is None:
            raise FormatError(f"not a node id: {text!r} (expected e.g. R3, V12, O7)")
        return cls(Layer(match.group(1)), int(match.group(2)))


def room_id(index: int) -> NodeId:
    """The id of room ``index`` (``R<index>``)."""
    return NodeId(Layer.ROOM, index)


def view_id(index: int) -> NodeId:
    """The id of view ``index`` (``V<index>``)."""
    return NodeId(Layer.VIEW, index)


def object_id(index: int) -> NodeId:
    """The id of object ``index`` (``O<index>``)."""
    return NodeId(Layer.OBJECT, index)
