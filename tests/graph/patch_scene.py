"""Analytic rendering of fronto-parallel patches, shared by the graph tests (test_builder.py,
test_io.py): rectangles on planes ``x = const`` seen by cameras looking roughly along +x."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from obsgraph.core import Intrinsics, Pose, camera_pose_from_yaw_pitch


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


def cast(scene: Sequence[Patch], position: Sequence[float], yaw: float,
         intrinsics: Intrinsics) -> tuple[Pose, np.ndarray, np.ndarray]:
    """``(world_T_cam, depth, visible)`` of a level camera at ``position`` with heading ``yaw``:
    ``(H, W)`` float32 depth along each ray (0 where nothing is hit) and the index into ``scene`` of
    the nearest patch each pixel sees (-1 for none)."""
    pose = camera_pose_from_yaw_pitch(position, yaw)
    k = intrinsics
    u = (np.arange(k.width) + 0.5 - k.cx) / k.fx
    v = (np.arange(k.height) + 0.5 - k.cy) / k.fy
    rays = np.stack(np.broadcast_arrays(u[None, :], v[:, None], 1.0), axis=-1) @ pose.rotation.T
    origin = pose.translation
    depth = np.full(rays.shape[:2], np.inf)
    visible = np.full(rays.shape[:2], -1)
    for index, patch in enumerate(scene):
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (patch.x_m - origin[0]) / rays[..., 0]
        y, z = origin[1] + s * rays[..., 1], origin[2] + s * rays[..., 2]
        hit = (s > 0) & (s < depth) & (y >= patch.y_m[0]) & (y <= patch.y_m[1]) & (z >= patch.z_m[0]) & (z <= patch.z_m[1])
        depth[hit], visible[hit] = s[hit], index
    depth[~np.isfinite(depth)] = 0.0
    return pose, depth.astype(np.float32), visible
