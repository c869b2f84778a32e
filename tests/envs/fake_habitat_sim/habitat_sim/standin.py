"""Embedded-house scenes of the fake ``habitat_sim``: one of our generated houses served as an HM3D scene.

A scene file (``<hash>.basis.glb``, ``<hash>.basis.navmesh``) holding ``{"embedded_house": {"seed": S,
"n_rooms": R or null, "object_density": D, "renderer": "numpy" | "mujoco" | "auto"}}`` stands for
:func:`~obsgraph.envs.embedded.house.generate_house` ``(S, HouseConfig(n_rooms=R, object_density=D))``:

* the simulator renders its sensors with :func:`~obsgraph.envs.embedded.render.make_renderer` over the
  house's boxes (the renderer backend ``renderer``), as :class:`~obsgraph.envs.embedded.env.EmbeddedEnv`
  does, the camera poses converted from Habitat's (y up, OpenGL cameras) by
  :func:`~obsgraph.envs.recorded.openeqa.world_T_cam_from_habitat`;
* the path finder navigates the house's :class:`~obsgraph.envs.embedded.navigation.NavGrid`, built as
  :class:`EmbeddedEnv` builds it, with the floor at Habitat ``y = 0``.

Houses and nav grids are generated once per setting (:func:`house_for`, :func:`nav_grid_for`), so a
simulator and its path finder share them. :func:`write_embedded_scene` writes such a scene in HM3D's
layout, its ``<hash>.semantic.txt`` the house's instance ids and labels.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from obsgraph.core.geometry import Intrinsics
from obsgraph.envs.embedded.env import EmbeddedEnvConfig
from obsgraph.envs.embedded.house import House, HouseConfig, generate_house
from obsgraph.envs.embedded.navigation import NavGrid
from obsgraph.envs.embedded.render import RenderConfig, RenderedFrame, Renderer, make_renderer
from obsgraph.envs.habitat import HM3D_SCENE_DATASET_CONFIG_NAME, resolve_hm3d_split
from obsgraph.envs.recorded.openeqa import world_T_cam_from_habitat

__all__ = [
    "EMBEDDED_HOUSE_KEY",
    "EmbeddedHouseSpec",
    "EmbeddedRenderer",
    "house_for",
    "nav_grid_for",
    "parse_embedded_house",
    "semantic_txt",
    "write_embedded_scene",
]

#: The key of a scene file's JSON object that makes it an embedded-house scene.
EMBEDDED_HOUSE_KEY = "embedded_house"

#: The first line of HM3D's ``<hash>.semantic.txt``.
SEMANTIC_TXT_HEADER = "HM3D Semantic Annotations"

_RENDERERS = ("numpy", "mujoco", "auto")


@dataclass(frozen=True, slots=True)
class EmbeddedHouseSpec:
    """The settings of an embedded-house scene (the value of its ``"embedded_house"`` key)."""

    seed: int
    n_rooms: int | None = None
    object_density: float = 1.0
    renderer: Literal["numpy", "mujoco", "auto"] = "numpy"

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"embedded_house.seed must be a non-negative integer, got {self.seed!r}")
        if self.n_rooms is not None and (isinstance(self.n_rooms, bool) or not isinstance(self.n_rooms, int)):
            raise ValueError(f"embedded_house.n_rooms must be an integer or null, got {self.n_rooms!r}")
        density = self.object_density
        if isinstance(density, bool) or not isinstance(density, (int, float)) or not math.isfinite(density):
            raise ValueError(f"embedded_house.object_density must be a finite number, got {density!r}")
        if self.renderer not in _RENDERERS:
            raise ValueError(f"embedded_house.renderer must be one of {_RENDERERS}, got {self.renderer!r}")

    @property
    def house_config(self) -> HouseConfig:
        return HouseConfig(n_rooms=self.n_rooms, object_density=float(self.object_density))

    def to_json_dict(self) -> dict[str, Any]:
        return {EMBEDDED_HOUSE_KEY: asdict(self)}


def parse_embedded_house(document: Any) -> EmbeddedHouseSpec | None:
    """The settings of a scene file's JSON ``document``, or None when it is not an embedded-house scene.

    Raises:
        ValueError: the ``"embedded_house"`` value is malformed (unknown keys, bad values).
    """
    if not isinstance(document, Mapping) or EMBEDDED_HOUSE_KEY not in document:
        return None
    settings = document[EMBEDDED_HOUSE_KEY]
    if not isinstance(settings, Mapping) or "seed" not in settings:
        raise ValueError(f"embedded_house must be an object with a seed, got {settings!r}")
    unknown = sorted(set(settings) - {"seed", "n_rooms", "object_density", "renderer"})
    if unknown:
        raise ValueError(f"embedded_house has unknown keys {unknown}")
    return EmbeddedHouseSpec(**settings)


@functools.lru_cache(maxsize=4)
def _house(seed: int, n_rooms: int | None, object_density: float) -> House:
    return generate_house(seed, HouseConfig(n_rooms=n_rooms, object_density=object_density))


@functools.lru_cache(maxsize=4)
def _nav_grid(seed: int, n_rooms: int | None, object_density: float) -> NavGrid:
    house = _house(seed, n_rooms, object_density)
    return NavGrid.from_footprints(house.obstacle_footprints(), house.bounds_xy, EmbeddedEnvConfig().navigation)


def house_for(spec: EmbeddedHouseSpec) -> House:
    """The house of ``spec`` (generated once per seed, room count and density)."""
    return _house(spec.seed, spec.n_rooms, float(spec.object_density))


def nav_grid_for(spec: EmbeddedHouseSpec) -> NavGrid:
    """The nav grid of ``spec``'s house, built as :class:`EmbeddedEnv` builds it (once per setting)."""
    return _nav_grid(spec.seed, spec.n_rooms, float(spec.object_density))


class EmbeddedRenderer:
    """Renders Habitat sensors in an embedded house: one renderer, frames shared by sensors that
    see from the same pose with the same intrinsics."""

    def __init__(self, spec: EmbeddedHouseSpec) -> None:
        self.spec = spec
        self.house = house_for(spec)
        self._renderer: Renderer = make_renderer(self.house.boxes(), RenderConfig(backend=spec.renderer))
        self.closed = False

    def render(
        self, sensors: Iterable[tuple[str, str, NDArray[np.float64], tuple[int, int], float]]
    ) -> dict[str, np.ndarray]:
        """Observations of ``(uuid, kind, habitat_T_glcam, (height, width), hfov_deg)`` sensors, ``kind``
        one of ``"color"`` (RGBA uint8), ``"depth"`` (z-depth float32 metres) and ``"semantic"``
        (uint32 instance ids, 0 = none)."""
        frames: dict[tuple[bytes, Intrinsics], RenderedFrame] = {}
        out: dict[str, np.ndarray] = {}
        for uuid, kind, habitat_T_glcam, (height, width), hfov_deg in sensors:
            world_T_cam = world_T_cam_from_habitat(habitat_T_glcam)
            intrinsics = Intrinsics.from_hfov(int(width), int(height), float(hfov_deg))
            key = (world_T_cam.matrix.tobytes(), intrinsics)
            if key not in frames:
                frames[key] = self._renderer.render(world_T_cam, intrinsics)
            frame = frames[key]
            if kind == "color":
                rgba = np.full(frame.rgb.shape[:2] + (4,), 255, dtype=np.uint8)
                rgba[..., :3] = frame.rgb
                out[uuid] = rgba
            elif kind == "depth":
                out[uuid] = frame.depth.astype(np.float32, copy=True)
            elif kind == "semantic":
                out[uuid] = frame.instance_ids.astype(np.uint32)
            else:
                raise ValueError(f"sensor {uuid!r}: unknown sensor kind {kind!r}")
        return out

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self._renderer.close()


def _semantic_colour(instance_id: int) -> str:
    """A distinct six-digit hex colour per id (an odd multiplier is a bijection modulo 2**24)."""
    return f"{(instance_id * 0x9E3779B1) & 0xFFFFFF:06X}"


def semantic_txt(house: House) -> str:
    """HM3D's ``<hash>.semantic.txt`` of ``house``: a header line, then ``id,hex,"category",region``
    for every instance id (objects and background; the region is the room index, -1 for none)."""
    rooms = {o.instance_id: o.room_index for o in house.objects}
    rooms.update({b.instance_id: b.room_index for b in house.background})
    lines = [SEMANTIC_TXT_HEADER]
    for instance_id, label in sorted(house.instance_labels.items()):
        room = rooms.get(instance_id)
        quoted = label.replace('"', '""')
        lines.append(f'{instance_id},{_semantic_colour(instance_id)},"{quoted}",{-1 if room is None else room}')
    return "\n".join(lines) + "\n"


def write_embedded_scene(
    root: str | Path,
    scene_id: str,
    seed: int,
    *,
    n_rooms: int | None = None,
    object_density: float = 1.0,
    renderer: Literal["numpy", "mujoco", "auto"] = "numpy",
    split: Literal["auto", "train", "val"] = "val",
) -> Path:
    """Write an embedded-house scene in HM3D's layout under ``root`` and return ``root``.

    Writes ``root/<split>/<scene_id>/<hash>.basis.glb``, ``<hash>.basis.navmesh`` and
    ``<hash>.semantic.glb`` (each the ``{"embedded_house": {...}}`` settings), ``<hash>.semantic.txt``
    (:func:`semantic_txt` of the house) and ``root/hm3d_annotated_basis.scene_dataset_config.json``.
    ``scene_id`` is an HM3D folder name ``NNNNN-<hash>``; ``split="auto"`` follows 3D-Mem's rule
    (train below scene 800).

    Raises:
        ConfigError: a bad ``scene_id``, ``split`` or house setting.
        ValueError: a bad seed, density or renderer.
    """
    spec = EmbeddedHouseSpec(seed, n_rooms, object_density, renderer)
    folder_split = resolve_hm3d_split(scene_id, split)
    house = house_for(spec)
    root = Path(root)
    folder = root / folder_split / scene_id
    folder.mkdir(parents=True, exist_ok=True)
    scene_hash = scene_id.split("-", 1)[1]
    document = json.dumps(spec.to_json_dict())
    for suffix in (".basis.glb", ".basis.navmesh", ".semantic.glb"):
        (folder / f"{scene_hash}{suffix}").write_text(document)
    (folder / f"{scene_hash}.semantic.txt").write_text(semantic_txt(house))
    dataset_config = {
        "stages": {"paths": {".glb": ["*/*/*.basis.glb"]}},
        "navmesh_instances": {"paths": {".navmesh": ["*/*/*.basis.navmesh"]}},
        "semantic_scene_descriptor_instances": {"paths": {".txt": ["*/*/*.semantic.txt"]}},
    }
    (root / HM3D_SCENE_DATASET_CONFIG_NAME).write_text(json.dumps(dataset_config, indent=2))
    return root
