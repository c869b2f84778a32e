"""The MuJoCo renderer: offscreen OpenGL (``MUJOCO_GL=egl`` unless set), two passes per frame.

The boxes become one static MJCF model, one ``box`` geom per :class:`SceneBox` named by its
index (no collisions). Each frame takes two passes through one offscreen framebuffer:

1. a lit RGB pass (headlight + one directional light, no shadows, no specular);
2. a segmentation pass (``mjRND_SEGMENT`` + ``mjRND_IDCOLOR``: each geom drawn in the flat
   colour ``segid + 1``) that reads the depth buffer at the same time.

Depth is read back reversed (``readDepthMap = mjDEPTH_ZEROFAR``: 1 at the near plane, 0 at
the far plane) and linearised as ``z = f n / (n + d (f - n))``. The projection is written
directly into the scene's OpenGL camera from the :class:`Intrinsics` (any fx, fy and principal
point), so MuJoCo's own ``fovy`` is not used.
"""

from __future__ import annotations

import os
import weakref
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from obsgraph.core.errors import BackendUnavailable, RenderError
from obsgraph.core.geometry import Intrinsics, Pose
from obsgraph.envs.embedded.render import BoxTable, RenderConfig, RenderedFrame, Renderer, check_camera
from obsgraph.envs.embedded.scene import SceneBox

__all__ = ["MujocoBoxRenderer", "box_world_mjcf"]

#: OpenCV camera axes (x right, y down, z forward) to MuJoCo/OpenGL ones (x right, y up, z back).
_CV_R_GL = np.diag([1.0, -1.0, -1.0])
#: Offscreen framebuffer size the model is built with; it grows when a larger frame is asked for.
_INITIAL_OFFSCREEN_SIZE = (640, 480)


def _numbers(values: Any) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


def box_world_mjcf(table: BoxTable, config: RenderConfig) -> str:
    """The MJCF document of a box world: geom ``i`` is box ``i``, plus lights and one camera.

    ``<statistic extent="1">`` makes ``<map znear/zfar>`` absolute metres.
    """
    root = ET.Element("mujoco", model="obsgraph_box_world")
    visual = ET.SubElement(root, "visual")
    width, height = _INITIAL_OFFSCREEN_SIZE
    ET.SubElement(visual, "global", offwidth=str(width), offheight=str(height))
    ET.SubElement(visual, "quality", shadowsize="0", numquads="1")
    ET.SubElement(visual, "map", znear=repr(config.near_m), zfar=repr(config.far_m))
    ET.SubElement(
        visual,
        "headlight",
        active="1",
        ambient=_numbers([config.ambient] * 3),
        diffuse=_numbers([config.headlight] * 3),
        specular="0 0 0",
    )
    ET.SubElement(root, "statistic", extent="1", center="0 0 0")
    asset = ET.SubElement(root, "asset")
    # Geom rgba replaces a material's only when it differs from MuJoCo's default grey, so the
    # materials carry that grey: a grey box stays grey either way.
    for name, emission in (("matte", "0"), ("glow", "1")):
        ET.SubElement(
            asset,
            "material",
            name=name,
            emission=emission,
            specular="0",
            shininess="0",
            reflectance="0",
            rgba="0.5 0.5 0.5 1",
        )
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(
        world,
        "light",
        directional="true",
        castshadow="false",
        pos="0 0 0",
        dir=_numbers(config.sun_direction_unit),
        diffuse=_numbers([config.sun] * 3),
        ambient="0 0 0",
        specular="0 0 0",
    )
    ET.SubElement(world, "camera", name="view", pos="0 0 0")
    centres = (table.min_corners + table.max_corners) / 2.0
    halves = (table.max_corners - table.min_corners) / 2.0
    for index in range(len(table)):
        ET.SubElement(
            world,
            "geom",
            name=str(index),
            type="box",
            pos=_numbers(centres[index]),
            size=_numbers(halves[index]),
            rgba=_numbers([*table.rgb[index], 1.0]),
            material="glow" if table.emissive[index] else "matte",
            contype="0",
            conaffinity="0",
        )
    return ET.tostring(root, encoding="unicode")


def _release(gl_context: Any, render_context: Any) -> None:
    """Free the MuJoCo render context inside its GL context, then the GL context."""
    gl_context.make_current()
    render_context.free()
    gl_context.free()


class MujocoBoxRenderer(Renderer):
    """Renders :class:`SceneBox` lists with MuJoCo's offscreen OpenGL renderer.

    Holds one GL context (made current before every frame, so several renderers can live in one
    process). ``close()`` frees it; a renderer that is garbage-collected or alive at interpreter
    exit frees it too. About 13 ms CPU per frame at 320x240 and 45 ms at 640x480 for a 600-box
    generated house on Mesa llvmpipe (``benchmarks/render.py``).

    Raises:
        BackendUnavailable: mujoco is not installed (it is in the ``embedded`` extra).
        RenderError: no OpenGL context could be created (e.g. no EGL), or MuJoCo rejected the model.
    """

    def __init__(self, boxes: Iterable[SceneBox] | BoxTable, config: RenderConfig | None = None) -> None:
        self._config = RenderConfig() if config is None else config
        self._table = BoxTable.from_boxes(boxes)
        # MuJoCo picks its GL platform when imported; the default (GLFW) needs a display.
        os.environ.setdefault("MUJOCO_GL", "egl")
        try:
            import mujoco
        except ImportError as exc:
            raise BackendUnavailable("mujoco", "embedded", str(exc)) from exc
        except Exception as exc:  # an invalid MUJOCO_GL value, or its GL library is missing
            platform = os.environ["MUJOCO_GL"]
            raise RenderError(f"importing mujoco with MUJOCO_GL={platform!r} failed: {exc}") from exc
        self._mujoco = mujoco
        try:
            self._model = mujoco.MjModel.from_xml_string(box_world_mjcf(self._table, self._config))
        except ValueError as exc:
            raise RenderError(f"MuJoCo rejected the box world: {exc}") from exc
        self._data = mujoco.MjData(self._model)
        self._gl_context = self._create_gl_context()
        try:
            self._render_context = mujoco.MjrContext(self._model, mujoco.mjtFontScale.mjFONTSCALE_50)
        except Exception as exc:  # mujoco.FatalError when the GL functions cannot be loaded
            self._gl_context.free()
            raise RenderError(f"MuJoCo could not set up rendering in the GL context: {exc}") from exc
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._render_context)
        self._render_context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._finalizer = weakref.finalize(self, _release, self._gl_context, self._render_context)

        self._scene = mujoco.MjvScene(self._model, maxgeom=len(self._table) + 1)
        flags = mujoco.mjtRndFlag
        for flag in (flags.mjRND_SHADOW, flags.mjRND_REFLECTION, flags.mjRND_SKYBOX, flags.mjRND_FOG, flags.mjRND_HAZE):
            self._scene.flags[flag] = 0
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = 0
        self._quaternion = np.zeros(4)

    def _create_gl_context(self) -> Any:
        """A current offscreen GL context on the platform ``MUJOCO_GL`` names."""
        width, height = _INITIAL_OFFSCREEN_SIZE
        platform = os.environ.get("MUJOCO_GL", "")
        try:
            gl_context = self._mujoco.GLContext(width, height)
            gl_context.make_current()
        except Exception as exc:  # the platforms raise ImportError, RuntimeError or OpenGL errors
            raise RenderError(f"could not create an OpenGL context with MUJOCO_GL={platform!r}: {exc}") from exc
        return gl_context

    @property
    def config(self) -> RenderConfig:
        """The configuration this renderer was built with."""
        return self._config

    def close(self) -> None:
        """Free the GL context and MuJoCo's render context (idempotent)."""
        self._finalizer()

    def render(self, world_T_cam: Pose, intrinsics: Intrinsics) -> RenderedFrame:
        """Render one frame in two passes; see :meth:`Renderer.render`."""
        if not self._finalizer.alive:
            raise RenderError("this MujocoBoxRenderer is closed")
        check_camera(world_T_cam, intrinsics)
        mujoco = self._mujoco
        context = self._render_context
        self._gl_context.make_current()
        width, height = intrinsics.width, intrinsics.height
        if width > context.offWidth or height > context.offHeight:
            try:
                mujoco.mjr_resizeOffscreen(max(width, context.offWidth), max(height, context.offHeight), context)
            except mujoco.FatalError as exc:
                raise RenderError(f"cannot grow the offscreen buffer to {width}x{height}: {exc}") from exc
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, context)
        self._update_scene(world_T_cam, intrinsics)
        viewport = mujoco.MjrRect(0, 0, width, height)

        rgb = np.empty((height, width, 3), dtype=np.uint8)
        self._set_segmentation(False)
        mujoco.mjr_render(viewport, self._scene, context)
        mujoco.mjr_readPixels(rgb, None, viewport, context)

        segment_rgb = np.empty((height, width, 3), dtype=np.uint8)
        depth_buffer = np.empty((height, width), dtype=np.float32)
        self._set_segmentation(True)
        mujoco.mjr_render(viewport, self._scene, context)
        mujoco.mjr_readPixels(segment_rgb, depth_buffer, viewport, context)

        # OpenGL rows run bottom-up; images run top-down.
        return RenderedFrame(
            rgb=np.ascontiguousarray(rgb[::-1]),
            depth=self._linear_depth(depth_buffer[::-1]),
            instance_ids=self._decode_segments(segment_rgb[::-1]),
        )

    def _update_scene(self, world_T_cam: Pose, intrinsics: Intrinsics) -> None:
        """Place the model camera at the pose and write the intrinsics into the GL frustum."""
        mujoco = self._mujoco
        self._model.cam_pos[0] = world_T_cam.translation
        mujoco.mju_mat2Quat(self._quaternion, (world_T_cam.rotation @ _CV_R_GL).ravel())
        self._model.cam_quat[0] = self._quaternion
        mujoco.mj_kinematics(self._model, self._data)
        mujoco.mj_camlight(self._model, self._data)
        mujoco.mjv_updateScene(
            self._model, self._data, self._option, None, self._camera, mujoco.mjtCatBit.mjCAT_ALL, self._scene
        )
        near, far = self._config.near_m, self._config.far_m
        k = intrinsics
        for gl_camera in self._scene.camera:  # mono rendering averages the two eyes
            gl_camera.frustum_near = near
            gl_camera.frustum_far = far
            gl_camera.frustum_center = (k.width / 2.0 - k.cx) / k.fx * near
            gl_camera.frustum_width = k.width / (2.0 * k.fx) * near  # half-width; 0 would mean "from fy"
            gl_camera.frustum_top = k.cy / k.fy * near
            gl_camera.frustum_bottom = -(k.height - k.cy) / k.fy * near

    def _set_segmentation(self, enabled: bool) -> None:
        flags = self._scene.flags
        flags[self._mujoco.mjtRndFlag.mjRND_SEGMENT] = enabled
        flags[self._mujoco.mjtRndFlag.mjRND_IDCOLOR] = enabled

    def _linear_depth(self, reversed_depth: NDArray[np.float32]) -> NDArray[np.float32]:
        """Reversed-Z depth buffer values in [0, 1] to z-depth in metres (0 = nothing)."""
        near, far = self._config.near_m, self._config.far_m
        d = reversed_depth.astype(np.float64)
        z = far * near / (near + d * (far - near))
        return np.where(d > 0.0, z, 0.0).astype(np.float32)

    def _decode_segments(self, segment_rgb: NDArray[np.uint8]) -> NDArray[np.int32]:
        """Segmentation colours (``segid + 1`` as 24-bit RGB, 0 = nothing) to instance ids."""
        scene_geoms = self._scene.geoms[: self._scene.ngeom]
        n = len(scene_geoms)
        # The enum as a plain int: comparing an int with the pybind11 enum costs a microsecond, and
        # the scene has a geom per box. segid + 1 -> box index (a later geom wins a repeated
        # segid), then one gather of the boxes' instance ids.
        geom_type = int(self._mujoco.mjtObj.mjOBJ_GEOM)
        boxes = {
            geom.segid + 1: geom.objid for geom in scene_geoms if geom.objtype == geom_type and 0 <= geom.segid < n
        }
        lookup = np.zeros(n + 1, dtype=np.int32)
        codes = np.fromiter(boxes.keys(), np.int64, len(boxes))
        lookup[codes] = self._table.instance_ids[np.fromiter(boxes.values(), np.int64, len(boxes))]
        channels = segment_rgb.astype(np.int64)
        code = channels[..., 0] | (channels[..., 1] << 8) | (channels[..., 2] << 16)
        return np.where(code < lookup.shape[0], lookup[np.minimum(code, lookup.shape[0] - 1)], 0).astype(np.int32)
