"""The renderable content of an embedded house: a flat list of coloured axis-aligned boxes.

A house (:mod:`obsgraph.envs.embedded.house`) turns into :class:`SceneBox` records; renderers
consume only these, so they never depend on how houses are generated.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["SceneBox", "BACKGROUND_ID"]

#: Instance id of pixels that show nothing (beyond the far plane).
BACKGROUND_ID = 0


@dataclass(frozen=True, slots=True)
class SceneBox:
    """One axis-aligned box in the z-up world frame (metres).

    Attributes:
        center: box centre ``(x, y, z)``.
        half_extents: half sizes along x, y, z (all positive).
        rgb: base colour, components in ``[0, 1]``.
        instance_id: id written to the instance buffer (> 0). Several boxes may share an id
            (the parts of one object: a table top and its legs, a wall split by a doorway).
        emissive: whether the box glows (a lamp that is on, a TV screen that is on): drawn at
            full brightness regardless of lighting.
    """

    center: tuple[float, float, float]
    half_extents: tuple[float, float, float]
    rgb: tuple[float, float, float]
    instance_id: int
    emissive: bool = False

    def __post_init__(self) -> None:
        if self.instance_id <= BACKGROUND_ID:
            raise ValueError(f"instance ids must be positive, got {self.instance_id}")
        if min(self.half_extents) <= 0.0:
            raise ValueError(f"half extents must be positive, got {self.half_extents}")
        if not all(0.0 <= c <= 1.0 for c in self.rgb):
            raise ValueError(f"rgb components must be in [0, 1], got {self.rgb}")

    @property
    def min_corner(self) -> tuple[float, float, float]:
        """The corner with the smallest coordinates."""
        (x, y, z), (hx, hy, hz) = self.center, self.half_extents
        return (x - hx, y - hy, z - hz)

    @property
    def max_corner(self) -> tuple[float, float, float]:
        """The corner with the largest coordinates."""
        (x, y, z), (hx, hy, hz) = self.center, self.half_extents
        return (x + hx, y + hy, z + hz)
