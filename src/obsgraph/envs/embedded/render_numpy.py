"""The pure-numpy renderer: an exact ray caster for axis-aligned boxes (no GL needed).

Per frame, each box's clipped screen rectangle bounds the rays that can hit it; the slab test
runs on those rays only, and a z-buffer keeps the nearest entry point. A ray through pixel
``(u, v)`` leaves the camera centre through the pixel centre ``(u + 0.5, v + 0.5)`` with a
camera-frame direction whose z component is 1, so the ray parameter of a hit *is* its z-depth.
A box whose entry point lies nearer than ``near_m`` is not drawn along that ray, as in OpenGL
with back-face culling (a camera inside a box does not see it). Where faces of two boxes coincide,
the later box in the list wins; OpenGL z-fights there, so on such pixels the backends can disagree
about the id (never about the depth): scenes should not overlap coplanar faces of different ids.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.typing import NDArray

from obsgraph.core.errors import RenderError
from obsgraph.core.geometry import Intrinsics, Pose, transform_points
from obsgraph.envs.embedded.render import BoxTable, RenderConfig, RenderedFrame, Renderer, check_camera
from obsgraph.envs.embedded.scene import SceneBox

__all__ = ["NumpyBoxRenderer", "face_shades"]

#: Which of (min, max) each of a box's 8 corners takes along x, y, z.
_CORNER_IS_MAX = np.array([[(k >> axis) & 1 for axis in range(3)] for k in range(8)], dtype=np.bool_)
#: The 12 edges of a box as pairs of corner indices (corners that differ along one axis).
_EDGES = np.array([(a, a | (1 << axis)) for a in range(8) for axis in range(3) if not a & (1 << axis)])
#: Outward normals of the six face kinds, indexed by ``2 * axis + (1 if the max face else 0)``.
_FACE_NORMALS = np.array([[-1, 0, 0], [1, 0, 0], [0, -1, 0], [0, 1, 0], [0, 0, -1], [0, 0, 1]], dtype=np.float64)


def face_shades(world_T_cam: Pose, config: RenderConfig) -> NDArray[np.float64]:
    """Brightness factor of each face kind (``-x, +x, -y, +y, -z, +z`` outward normals), ``(6,)``.

    The lighting model of :class:`RenderConfig`: ambient plus the headlight along the camera's
    optical axis plus the sun, each diffuse term ``max(0, n · towards_light)``.
    """
    forward = world_T_cam.rotation[:, 2]
    headlight = np.maximum(0.0, -(_FACE_NORMALS @ forward))
    sun = np.maximum(0.0, -(_FACE_NORMALS @ config.sun_direction_unit))
    return config.ambient + config.headlight * headlight + config.sun * sun


class NumpyBoxRenderer(Renderer):
    """Ray-casts axis-aligned :class:`SceneBox` lists with numpy; exact and deterministic.

    Cost grows with the number of boxes times the pixels their screen rectangles cover: about
    17 ms CPU per frame at 320x240 and 60 ms at 640x480 for a 600-box generated house on one
    core (``benchmarks/render.py``).
    """

    def __init__(self, boxes: Iterable[SceneBox] | BoxTable, config: RenderConfig | None = None) -> None:
        self._config = RenderConfig() if config is None else config
        self._table = BoxTable.from_boxes(boxes)
        table = self._table
        self._corners = np.where(_CORNER_IS_MAX[None], table.max_corners[:, None], table.min_corners[:, None])
        self._rgb_table = np.vstack([table.rgb, np.zeros((1, 3))])
        self._emissive_table = np.append(table.emissive, False)
        self._id_table = np.append(table.instance_ids, np.int32(0)).astype(np.int32)
        self._closed = False

    @property
    def config(self) -> RenderConfig:
        """The configuration this renderer was built with."""
        return self._config

    def close(self) -> None:
        """Mark the renderer closed (it holds no external resources)."""
        self._closed = True

    def render(self, world_T_cam: Pose, intrinsics: Intrinsics) -> RenderedFrame:
        """Ray-cast one frame; see :meth:`Renderer.render`."""
        if self._closed:
            raise RenderError("this NumpyBoxRenderer is closed")
        check_camera(world_T_cam, intrinsics)
        near, far = self._config.near_m, self._config.far_m
        rotation, origin = world_T_cam.rotation, world_T_cam.translation
        x_cam = (np.arange(intrinsics.width) + 0.5 - intrinsics.cx) / intrinsics.fx
        y_cam = (np.arange(intrinsics.height) + 0.5 - intrinsics.cy) / intrinsics.fy
        directions = [
            rotation[axis, 0] * x_cam[None, :] + rotation[axis, 1] * y_cam[:, None] + rotation[axis, 2]
            for axis in range(3)
        ]
        with np.errstate(divide="ignore", over="ignore"):  # 1 / 0 and 1 / subnormal are +-inf
            inv_x, inv_y, inv_z = (1.0 / d for d in directions)

        shape = (intrinsics.height, intrinsics.width)
        depth = np.full(shape, far)
        box_index = np.full(shape, -1, dtype=np.int64)
        entry_axis = np.zeros(shape, dtype=np.int8)
        min_rel = self._table.min_corners - origin
        max_rel = self._table.max_corners - origin
        rects = self._screen_rects(world_T_cam, intrinsics)
        with np.errstate(invalid="ignore", over="ignore"):  # 0 * inf (NaN): a ray along a face misses it
            for index in np.flatnonzero((rects[:, 0] < rects[:, 1]) & (rects[:, 2] < rects[:, 3])):
                u0, u1, v0, v1 = rects[index]
                window = (slice(v0, v1), slice(u0, u1))
                ix, iy, iz = inv_x[window], inv_y[window], inv_z[window]
                ax, bx = min_rel[index, 0] * ix, max_rel[index, 0] * ix
                ay, by = min_rel[index, 1] * iy, max_rel[index, 1] * iy
                az, bz = min_rel[index, 2] * iz, max_rel[index, 2] * iz
                near_x, near_y, near_z = np.minimum(ax, bx), np.minimum(ay, by), np.minimum(az, bz)
                t_enter = np.maximum(np.maximum(near_x, near_y), near_z)
                t_exit = np.minimum(np.minimum(np.maximum(ax, bx), np.maximum(ay, by)), np.maximum(az, bz))
                depth_window = depth[window]
                hit = (t_enter <= t_exit) & (t_enter >= near) & (t_enter <= depth_window)
                if not hit.any():
                    continue
                t_hit = t_enter[hit]
                depth_window[hit] = t_hit
                box_index[window][hit] = index
                entry_axis[window][hit] = np.where(near_x[hit] == t_hit, 0, np.where(near_y[hit] == t_hit, 1, 2))
        return self._shade(world_T_cam, depth, box_index, entry_axis, directions)

    def _screen_rects(self, world_T_cam: Pose, intrinsics: Intrinsics) -> NDArray[np.int64]:
        """Pixel rectangles ``(u0, u1, v0, v1)``, exclusive ends, that bound each box's image.

        The box is clipped to ``z >= near_m`` first (its corners in front plus the points where
        its edges cross the near plane), so boxes that straddle the camera plane get a correct
        rectangle. A one-pixel margin absorbs rounding. Empty rectangles have ``u0 >= u1``.
        """
        n_boxes = len(self._table)
        if n_boxes == 0:
            return np.zeros((0, 4), dtype=np.int64)
        near = self._config.near_m
        corners = transform_points(world_T_cam.inverse(), self._corners)
        start, end = corners[:, _EDGES[:, 0]], corners[:, _EDGES[:, 1]]
        z_start, z_end = start[..., 2], end[..., 2]
        crosses = (z_start - near) * (z_end - near) < 0.0
        fraction = np.divide(near - z_start, z_end - z_start, out=np.zeros_like(z_start), where=crosses)
        crossings = start + fraction[..., None] * (end - start)
        points = np.concatenate([corners, crossings], axis=1)
        valid = np.concatenate([corners[..., 2] >= near, crosses], axis=1)
        z = np.where(valid, points[..., 2], 1.0)
        u = intrinsics.fx * points[..., 0] / z + intrinsics.cx
        v = intrinsics.fy * points[..., 1] / z + intrinsics.cy
        visible = valid.any(axis=1) & (np.where(valid, z, np.inf).min(axis=1) <= self._config.far_m)
        bounds = np.stack(
            [
                np.where(valid, u, np.inf).min(axis=1),
                np.where(valid, u, -np.inf).max(axis=1),
                np.where(valid, v, np.inf).min(axis=1),
                np.where(valid, v, -np.inf).max(axis=1),
            ],
            axis=1,
        )
        bounds = np.where(visible[:, None], bounds, 0.0)
        limits = np.array([intrinsics.width, intrinsics.width, intrinsics.height, intrinsics.height], dtype=np.float64)
        # pixel k is inside when its centre k + 0.5 is: k from ceil(lo - 0.5) to floor(hi - 0.5)
        first = np.ceil(bounds[:, 0::2] - 0.5) - 1.0
        last = np.floor(bounds[:, 1::2] - 0.5) + 2.0
        rects = np.empty((n_boxes, 4), dtype=np.int64)
        rects[:, 0::2] = np.clip(first, 0.0, limits[0::2])
        rects[:, 1::2] = np.clip(last, 0.0, limits[1::2])
        rects[~visible] = 0
        return rects

    def _shade(
        self,
        world_T_cam: Pose,
        depth: NDArray[np.float64],
        box_index: NDArray[np.int64],
        entry_axis: NDArray[np.int8],
        directions: list[NDArray[np.float64]],
    ) -> RenderedFrame:
        """Turn the z-buffer, winning box and entry axis per pixel into a :class:`RenderedFrame`."""
        hit = box_index >= 0
        direction_along_axis = np.choose(entry_axis, directions)
        face = 2 * entry_axis.astype(np.int64) + (direction_along_axis < 0.0)
        factor = face_shades(world_T_cam, self._config)[face] + self._emissive_table[box_index]
        colour = self._rgb_table[box_index] * factor[..., None]
        rgb = np.rint(np.clip(colour, 0.0, 1.0) * 255.0).astype(np.uint8)
        return RenderedFrame(
            rgb=rgb,
            depth=np.where(hit, depth, 0.0).astype(np.float32),
            instance_ids=self._id_table[box_index],
        )
