"""Renderers of the embedded world: RGB, z-depth and instance ids of a list of :class:`SceneBox`.

Two backends produce the same :class:`RenderedFrame` for the same camera:

- :class:`~obsgraph.envs.embedded.render_mujoco.MujocoBoxRenderer`: MuJoCo offscreen OpenGL
  (``MUJOCO_GL=egl`` by default, Mesa llvmpipe on a CPU), two passes per frame.
- :class:`~obsgraph.envs.embedded.render_numpy.NumpyBoxRenderer`: an exact pure-numpy ray caster
  for axis-aligned boxes, the fallback when no GL context can be made and the tests' oracle.

Instance ids and depth agree between the two (ids on >= 99.9 % of pixels, depth to well under a
millimetre); the RGB only looks alike. Both use the lighting model of :class:`RenderConfig` and
cull back faces, so a camera inside a box does not see that box.

>>> from obsgraph.core import Intrinsics, camera_pose_from_yaw_pitch
>>> from obsgraph.envs.embedded.scene import SceneBox
>>> wall = SceneBox((3.0, 0.0, 1.0), (0.1, 2.0, 1.0), (0.8, 0.8, 0.8), instance_id=5)
>>> with make_renderer([wall], RenderConfig(backend="numpy")) as renderer:
...     frame = renderer.render(camera_pose_from_yaw_pitch([0.0, 0.0, 1.0], 0.0), Intrinsics.from_hfov(64, 48, 90.0))
>>> float(frame.depth[24, 32]), int(frame.instance_ids[24, 32])
(2.9000000953674316, 5)
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from types import TracebackType
from typing import Literal, Protocol, Self, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from obsgraph.core.checks import check_choice, check_real
from obsgraph.core.errors import BackendUnavailable, ConfigError, FormatError, RenderError
from obsgraph.core.geometry import Intrinsics, Pose
from obsgraph.envs.embedded.scene import SceneBox

__all__ = [
    "BoxTable",
    "RenderConfig",
    "RenderedFrame",
    "Renderer",
    "check_camera",
    "make_renderer",
]


@dataclass(frozen=True, slots=True)
class RenderConfig:
    """How the embedded world is rendered.

    Lighting (both backends): a non-emissive face with outward normal ``n`` and base colour
    ``rgb`` is drawn as ``rgb * (ambient + headlight * max(0, -n·forward) + sun * max(0,
    -n·sun_direction) + emission)``, clipped to ``[0, 1]``, where ``forward`` is the camera's
    optical axis and ``emission`` is 1 for emissive boxes (so they read at full brightness
    whatever the lighting) and 0 otherwise. No shadows, no specular highlights.

    Attributes:
        backend: ``"mujoco"`` (OpenGL; raises when unavailable), ``"numpy"`` (ray caster), or
            ``"auto"``: MuJoCo, falling back to numpy with a :class:`RuntimeWarning`.
        ambient: ambient light intensity, ``>= 0``.
        headlight: intensity of the directional light that travels along the optical axis.
        sun: intensity of the fixed directional light.
        sun_direction: direction the sun's light travels in the world frame (need not be unit).
        near_m: near clipping distance (z-depth, metres); closer surfaces are not drawn.
        far_m: far clipping distance (z-depth, metres); pixels beyond it read as nothing.
    """

    backend: Literal["auto", "mujoco", "numpy"] = "auto"
    ambient: float = 0.35
    headlight: float = 0.3
    sun: float = 0.45
    sun_direction: tuple[float, float, float] = (0.3, 0.5, -1.0)
    near_m: float = 0.05
    far_m: float = 100.0

    def __post_init__(self) -> None:
        check_choice("RenderConfig", "backend", self.backend, ("auto", "mujoco", "numpy"))
        for name in ("ambient", "headlight", "sun"):
            check_real("RenderConfig", name, getattr(self, name), low=0)
        direction = np.asarray(self.sun_direction, dtype=np.float64)
        if direction.shape != (3,) or not np.isfinite(direction).all() or np.linalg.norm(direction) < 1e-9:
            raise ConfigError(f"sun_direction must be a non-zero (x, y, z) vector, got {self.sun_direction!r}")
        check_real("RenderConfig", "near_m", self.near_m, low=0, low_open=True)
        if not (math.isfinite(self.far_m) and self.far_m > self.near_m):
            raise ConfigError(f"far_m must be finite and > near_m = {self.near_m}, got {self.far_m!r}")

    @property
    def sun_direction_unit(self) -> NDArray[np.float64]:
        """``sun_direction`` normalised to unit length, ``(3,)``."""
        direction = np.asarray(self.sun_direction, dtype=np.float64)
        return direction / np.linalg.norm(direction)


@dataclass(frozen=True, slots=True, eq=False)
class RenderedFrame:
    """What a renderer returns for one camera.

    Attributes:
        rgb: ``(H, W, 3)`` uint8 colour image.
        depth: ``(H, W)`` float32 z-depth in metres along the optical axis; 0 where nothing is
            hit (or the surface lies beyond ``far_m``).
        instance_ids: ``(H, W)`` int32 :attr:`SceneBox.instance_id` of the visible surface;
            0 (:data:`~obsgraph.envs.embedded.scene.BACKGROUND_ID`) where nothing is hit.
    """

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float32]
    instance_ids: NDArray[np.int32]

    def __post_init__(self) -> None:
        if self.rgb.ndim != 3 or self.rgb.shape[2] != 3 or self.rgb.dtype != np.uint8:
            raise FormatError(f"rgb must be a uint8 (H, W, 3) array, got {self.rgb.dtype} {self.rgb.shape}")
        size = self.rgb.shape[:2]
        if self.depth.shape != size or self.depth.dtype != np.float32:
            raise FormatError(f"depth must be float32 {size}, got {self.depth.dtype} {self.depth.shape}")
        if self.instance_ids.shape != size or self.instance_ids.dtype != np.int32:
            raise FormatError(
                f"instance_ids must be int32 {size}, got {self.instance_ids.dtype} {self.instance_ids.shape}"
            )

    @property
    def valid_depth(self) -> NDArray[np.bool_]:
        """``(H, W)`` mask of pixels that hit a surface."""
        return self.depth > 0


@dataclass(frozen=True, slots=True, eq=False)
class BoxTable:
    """A box list as arrays (world frame, metres), the form both backends consume.

    Attributes:
        min_corners: ``(N, 3)`` float64 smallest corner of each box.
        max_corners: ``(N, 3)`` float64 largest corner of each box.
        rgb: ``(N, 3)`` float64 base colours in ``[0, 1]``.
        instance_ids: ``(N,)`` int32 instance id of each box (> 0).
        emissive: ``(N,)`` bool, whether each box glows.
    """

    min_corners: NDArray[np.float64]
    max_corners: NDArray[np.float64]
    rgb: NDArray[np.float64]
    instance_ids: NDArray[np.int32]
    emissive: NDArray[np.bool_]

    @classmethod
    def from_boxes(cls, boxes: Iterable[SceneBox] | BoxTable) -> BoxTable:
        """Validate ``boxes`` (any iterable of :class:`SceneBox`, possibly empty) and pack them.

        A :class:`BoxTable` is returned as it is.
        """
        if isinstance(boxes, BoxTable):
            return boxes
        if isinstance(boxes, (str, bytes, Mapping)) or not isinstance(boxes, Iterable):
            raise FormatError(f"boxes must be an iterable of SceneBox, got {type(boxes).__name__}")
        boxes = tuple(boxes)
        for index, box in enumerate(boxes):
            if not isinstance(box, SceneBox):
                raise FormatError(f"boxes[{index}] is a {type(box).__name__}, not a SceneBox")
        center = np.array([box.center for box in boxes], dtype=np.float64).reshape(-1, 3)
        half = np.array([box.half_extents for box in boxes], dtype=np.float64).reshape(-1, 3)
        if not (np.isfinite(center).all() and np.isfinite(half).all()):
            raise FormatError("box centres and half extents must be finite")
        return cls(
            min_corners=center - half,
            max_corners=center + half,
            rgb=np.array([box.rgb for box in boxes], dtype=np.float64).reshape(-1, 3),
            instance_ids=np.array([box.instance_id for box in boxes], dtype=np.int32),
            emissive=np.array([box.emissive for box in boxes], dtype=np.bool_),
        )

    def __len__(self) -> int:
        return int(self.instance_ids.shape[0])


def check_camera(world_T_cam: Pose, intrinsics: Intrinsics) -> None:
    """Raise :class:`FormatError` unless the camera arguments are a rigid Pose and Intrinsics."""
    if not isinstance(world_T_cam, Pose):
        raise FormatError(f"world_T_cam must be an obsgraph Pose, got {type(world_T_cam).__name__}")
    if not isinstance(intrinsics, Intrinsics):
        raise FormatError(f"intrinsics must be an obsgraph Intrinsics, got {type(intrinsics).__name__}")
    rotation = world_T_cam.rotation
    if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6) or np.linalg.det(rotation) < 0.0:
        raise FormatError("world_T_cam must be rigid: its rotation block is not a proper rotation")


@runtime_checkable
class Renderer(Protocol):
    """Renders a fixed box world from any camera; a context manager that closes itself.

    Backends subclass this protocol to inherit ``__enter__``/``__exit__``.
    """

    def render(self, world_T_cam: Pose, intrinsics: Intrinsics) -> RenderedFrame:
        """RGB, z-depth and instance ids seen by a camera (OpenCV axes, ``world_T_cam``).

        Raises :class:`FormatError` for bad arguments, :class:`RenderError` once closed.
        """

    def close(self) -> None:
        """Release the backend's resources (idempotent)."""

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()


def make_renderer(boxes: Iterable[SceneBox], config: RenderConfig | None = None) -> Renderer:
    """A renderer of ``boxes`` with the backend ``config.backend`` asks for.

    ``"auto"`` tries MuJoCo and, when it is not installed or no GL context can be made, warns
    with a :class:`RuntimeWarning` that says why and returns the numpy ray caster. ``"mujoco"``
    raises :class:`BackendUnavailable` or :class:`RenderError` instead.
    """
    config = RenderConfig() if config is None else config
    if not isinstance(config, RenderConfig):
        raise ConfigError(f"config must be a RenderConfig, got {type(config).__name__}")
    from obsgraph.envs.embedded import render_mujoco, render_numpy

    table = BoxTable.from_boxes(boxes)  # read a one-shot iterator once, for either backend
    if config.backend == "numpy":
        return render_numpy.NumpyBoxRenderer(table, config)
    if config.backend == "mujoco":
        return render_mujoco.MujocoBoxRenderer(table, config)
    try:
        return render_mujoco.MujocoBoxRenderer(table, config)
    except (BackendUnavailable, RenderError) as exc:
        warnings.warn(
            f"MuJoCo renderer unavailable, falling back to the numpy ray caster: {exc}",
            RuntimeWarning,
            stacklevel=2,
        )
    return render_numpy.NumpyBoxRenderer(table, config)
