"""Analytic rendering of fronto-parallel patches, shared by the graph tests (test_builder.py,
test_io.py, test_objects.py): rectangles on planes ``x = const`` seen by cameras looking roughly
along +x."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from obsgraph.core import Intrinsics, Pose


@dataclass(frozen=True)
class Patch:
    """A rectangle on the plane ``x = x_m`` (world metres) with its label, instance id and, for the
    tests that need one, a detection embedding."""

    x_m: float
    y_m: tuple[float, float]
    z_m: tuple[float, float]
    label: str
    instance_id: int
    embedding: tuple[float, ...] = ()


class Rectangle(Protocol):
    """Anything with a rectangle on a plane ``x = x_m``: this module's :class:`Patch` or a test's own."""

    x_m: float
    y_m: tuple[float, float]
    z_m: tuple[float, float]


def cast(scene: Sequence[Rectangle], world_T_cam: Pose, intrinsics: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """``(depth, visible)`` seen by a camera at ``world_T_cam``: ``(H, W)`` float32 depth along the
    camera z (0 where nothing is hit) and the index into ``scene`` of the nearest rectangle each
    pixel sees (-1 for none)."""
    k = intrinsics
    u = (np.arange(k.width) + 0.5 - k.cx) / k.fx
    v = (np.arange(k.height) + 0.5 - k.cy) / k.fy
    rays = np.stack(np.broadcast_arrays(u[None, :], v[:, None], 1.0), axis=-1) @ world_T_cam.rotation.T
    origin = world_T_cam.translation
    depth = np.full(rays.shape[:2], np.inf)
    visible = np.full(rays.shape[:2], -1)
    for index, patch in enumerate(scene):
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (patch.x_m - origin[0]) / rays[..., 0]
        y, z = origin[1] + s * rays[..., 1], origin[2] + s * rays[..., 2]
        hit = (
            (s > 0)
            & (s < depth)
            & (y >= patch.y_m[0])
            & (y <= patch.y_m[1])
            & (z >= patch.z_m[0])
            & (z <= patch.z_m[1])
        )
        depth[hit], visible[hit] = s[hit], index
    depth[~np.isfinite(depth)] = 0.0
    return depth.astype(np.float32), visible
