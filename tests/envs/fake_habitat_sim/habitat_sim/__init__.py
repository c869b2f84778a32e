"""A small fake of ``habitat_sim``: the tests' stand-in for habitat-sim, and CI's (tests only).

It offers the API surface :class:`obsgraph.envs.habitat.HabitatEnv` uses, in Habitat's conventions
(y-up world, agents look along -z, OpenGL cameras), over tiny JSON stand-ins for HM3D's scene
files. A scene is one of two kinds, told apart by its files' JSON.

**Floor scenes** (hand-written in ``tests/envs/test_habitat.py``):

* ``<hash>.basis.glb``: ``{"floor_y": h, "patches": [[x0, z0, x1, z1, semantic_id], ...]}``; the
  scene is an infinite floor plane ``y = h``; a floor point inside a patch has its semantic id.
  Sensors render the floor: colour RGBA uint8 (a 1 m checkerboard), z-depth float32 metres (0 where
  a ray misses the floor), semantic uint32.
* ``<hash>.basis.navmesh``: ``{"floor_y": h, "rectangles": [[x0, z0, x1, z1], ...]}``; the
  navigable space is the union of the rectangles at height ``h``. Paths are straight inside one
  rectangle and go through the centre of the overlap between two overlapping rectangles;
  rectangles that do not overlap are separate islands.

**Embedded-house scenes** (written by :func:`habitat_sim.standin.write_embedded_scene`): the
``.basis.glb`` and ``.basis.navmesh`` hold ``{"embedded_house": {"seed": S, "n_rooms": R or null,
"object_density": D, "renderer": "numpy" | "mujoco" | "auto"}}``, our generated house
``generate_house(S, HouseConfig(n_rooms=R, object_density=D))`` with its floor at Habitat ``y = 0``.

* Sensors render it through :func:`obsgraph.envs.embedded.render.make_renderer` (backend
  ``renderer``, one renderer per simulator): each sensor's Habitat pose becomes our ``world_T_cam``
  (:func:`~obsgraph.envs.recorded.openeqa.world_T_cam_from_habitat`), its intrinsics
  ``Intrinsics.from_hfov(width, height, hfov)``; colour RGBA uint8 (alpha 255), z-depth float32
  metres (0 = nothing), semantic uint32 house instance ids (0 = nothing).
* The path finder navigates the house's :class:`~obsgraph.envs.embedded.navigation.NavGrid`, built
  as :class:`~obsgraph.envs.embedded.env.EmbeddedEnv` builds it: ``snap_point`` and random points
  keep to its largest connected region; ``find_path`` snaps each end to the nearest navigable
  point of any region (within :data:`SNAP_SEARCH_M`) and fails between regions.

Both kinds: ``<hash>.semantic.txt`` is HM3D's table, ``id,hex colour,"category",region`` after a
header line, read into ``semantic_scene.objects`` when the simulator loads semantics;
``PathFinder.get_bounds()`` is the navigable extent ``(lower, upper)`` in Habitat coordinates; an
agent's sensors can be placed explicitly (``set_state(..., infer_sensor_states=False)``, see
:mod:`habitat_sim.agent`).
"""

from __future__ import annotations

import csv
import enum
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from habitat_sim import agent
from habitat_sim.agent import Agent, AgentConfiguration, AgentState, SixDOFPose

__all__ = [
    "Agent",
    "AgentConfiguration",
    "AgentState",
    "CameraSensorSpec",
    "Configuration",
    "PathFinder",
    "SensorSubType",
    "SensorType",
    "ShortestPath",
    "Simulator",
    "SimulatorConfiguration",
    "SixDOFPose",
    "agent",
]

#: Snapping searches this far (metres, horizontally) around a point, like Recast's search box.
SNAP_SEARCH_M = 2.0


class SensorType(enum.Enum):
    COLOR = 1
    DEPTH = 2
    SEMANTIC = 4


class SensorSubType(enum.Enum):
    PINHOLE = 1
    ORTHOGRAPHIC = 2


@dataclass
class CameraSensorSpec:
    uuid: str = ""
    sensor_type: SensorType = SensorType.COLOR
    sensor_subtype: SensorSubType = SensorSubType.PINHOLE
    resolution: list[int] = field(default_factory=lambda: [128, 128])
    position: list[float] = field(default_factory=lambda: [0.0, 1.5, 0.0])
    orientation: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    hfov: float = 90.0


@dataclass
class SimulatorConfiguration:
    scene_id: str = ""
    scene_dataset_config_file: str = "default"
    gpu_device_id: int = 0
    enable_physics: bool = False
    load_semantic_mesh: bool = False


@dataclass
class Configuration:
    sim_cfg: SimulatorConfiguration
    agents: list[AgentConfiguration]


@dataclass
class ShortestPath:
    requested_start: np.ndarray = field(default_factory=lambda: np.zeros(3, np.float32))
    requested_end: np.ndarray = field(default_factory=lambda: np.zeros(3, np.float32))
    points: list[np.ndarray] = field(default_factory=list)
    geodesic_distance: float = math.inf


def _habitat_point(xy: Any, floor_y: float = 0.0) -> np.ndarray:
    """Our world ``(x, y)`` on the floor as a Habitat point ``(x, floor_y, -y)`` (float32)."""
    return np.array([xy[0], floor_y, -xy[1]], np.float32)


class PathFinder:
    """Navigation over a union of axis-aligned rectangles in the x-z plane, or over the nav grid of
    an embedded house (see the module docstring)."""

    def __init__(self) -> None:
        self._rectangles = np.zeros((0, 4))
        self._floor_y = 0.0
        self._nav: Any = None  # an embedded house's NavGrid
        self._free_tree: Any = None  # a KD-tree of its free cell centres
        self._rng = np.random.default_rng(0)
        self.is_loaded = False

    def load_nav_mesh(self, path: str) -> bool:
        try:
            data = json.loads(Path(path).read_text())
        except (OSError, ValueError):
            return False
        if isinstance(data, dict) and "embedded_house" in data:
            from habitat_sim import standin

            try:
                spec = standin.parse_embedded_house(data)
            except (TypeError, ValueError):
                return False
            self._nav = standin.nav_grid_for(spec)
            self._free_tree = cKDTree(self._nav.cell_to_world(np.argwhere(self._nav.free_mask)))
            self._rectangles = np.zeros((0, 4))
            self._floor_y = 0.0
        else:
            self._nav = self._free_tree = None
            self._rectangles = np.asarray(data["rectangles"], dtype=np.float64).reshape(-1, 4)
            self._floor_y = float(data["floor_y"])
        self.is_loaded = True
        return True

    @property
    def nav_grid(self) -> Any:
        """The embedded house's NavGrid it navigates (None for a rectangles navmesh; not habitat-sim API)."""
        return self._nav

    def seed(self, new_seed: int) -> None:
        self._rng = np.random.default_rng(new_seed)

    def get_random_navigable_point(self) -> np.ndarray:
        if self._nav is not None:
            return _habitat_point(self._nav.random_navigable_point(self._rng, largest_component_only=True))
        x0, z0, x1, z1 = self._rectangles[self._rng.integers(len(self._rectangles))]
        return np.array([self._rng.uniform(x0, x1), self._floor_y, self._rng.uniform(z0, z1)], np.float32)

    def get_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The navigable extent as Habitat points ``(lower, upper)`` (float32) at the floor height."""
        if self._nav is not None:
            (x0, y0), (rows, cols), cell = self._nav.origin_xy, self._nav.shape, self._nav.cell_size_m
            return (
                np.array([x0, 0.0, -(y0 + rows * cell)], np.float32),
                np.array([x0 + cols * cell, 0.0, -y0], np.float32),
            )
        if len(self._rectangles) == 0:
            return np.zeros(3, np.float32), np.zeros(3, np.float32)
        r = self._rectangles
        return (
            np.array([r[:, 0].min(), self._floor_y, r[:, 1].min()], np.float32),
            np.array([r[:, 2].max(), self._floor_y, r[:, 3].max()], np.float32),
        )

    def _containing(self, point: np.ndarray) -> np.ndarray:
        r = self._rectangles
        eps = 1e-5
        return np.flatnonzero(
            (r[:, 0] - eps <= point[0])
            & (point[0] <= r[:, 2] + eps)
            & (r[:, 1] - eps <= point[2])
            & (point[2] <= r[:, 3] + eps)
        )

    def is_navigable(self, pt: Any, max_y_delta: float = 0.5) -> bool:
        point = np.asarray(pt, dtype=np.float64)
        if not np.isfinite(point).all() or abs(point[1] - self._floor_y) > max_y_delta:
            return False
        if self._nav is not None:
            return bool(self._nav.is_navigable(np.array([point[0], -point[2]])))
        return len(self._containing(point)) > 0

    def snap_point(self, pt: Any) -> np.ndarray:
        point = np.asarray(pt, dtype=np.float64)
        if self._nav is not None:
            return self._snap_embedded(point, largest_region=True)
        r = self._rectangles
        nearest = np.stack([np.clip(point[0], r[:, 0], r[:, 2]), np.clip(point[2], r[:, 1], r[:, 3])], axis=1)
        horizontal = np.linalg.norm(nearest - point[[0, 2]], axis=1)
        best = int(np.argmin(horizontal))
        if horizontal[best] > SNAP_SEARCH_M:
            return np.full(3, np.nan, np.float32)
        return np.array([nearest[best, 0], self._floor_y, nearest[best, 1]], np.float32)

    def _snap_embedded(self, point: np.ndarray, largest_region: bool) -> np.ndarray:
        """The nearest navigable point of the nav grid (of its largest region, or of any), or NaNs
        when it is farther than SNAP_SEARCH_M (horizontally)."""
        xy = np.array([point[0], -point[2]])
        if not np.isfinite(xy).all():
            return np.full(3, np.nan, np.float32)
        if largest_region:
            snapped = self._nav.snap_to_largest_component(xy)
        elif self._nav.is_navigable(xy):
            snapped = xy
        else:
            snapped = self._free_tree.data[self._free_tree.query(xy)[1]]
        if np.linalg.norm(snapped - xy) > SNAP_SEARCH_M:
            return np.full(3, np.nan, np.float32)
        return _habitat_point(snapped)

    def _find_path_embedded(self, path: ShortestPath) -> bool:
        from obsgraph.core.errors import NavigationError

        ends = [
            self._snap_embedded(np.asarray(p, np.float64), largest_region=False)
            for p in (path.requested_start, path.requested_end)
        ]
        if not all(np.isfinite(end).all() for end in ends):
            return False
        try:
            route = self._nav.shortest_path(*(np.array([end[0], -end[2]], np.float64) for end in ends))
        except NavigationError:  # the ends lie in different regions
            return False
        path.points = [_habitat_point(xy) for xy in route.points]
        path.geodesic_distance = float(route.length_m)
        return True

    def find_path(self, path: ShortestPath) -> bool:
        path.points, path.geodesic_distance = [], math.inf
        if self._nav is not None:
            return self._find_path_embedded(path)
        start = self.snap_point(path.requested_start).astype(np.float64)
        end = self.snap_point(path.requested_end).astype(np.float64)
        if not (np.isfinite(start).all() and np.isfinite(end).all()):
            return False
        in_start, in_end = self._containing(start), self._containing(end)
        if np.intersect1d(in_start, in_end).size:
            points = [start, end]
        else:
            points = None
            for a in in_start:
                for b in in_end:
                    lo = np.maximum(self._rectangles[a, :2], self._rectangles[b, :2])
                    hi = np.minimum(self._rectangles[a, 2:], self._rectangles[b, 2:])
                    if (lo <= hi).all():
                        centre = (lo + hi) / 2.0
                        points = [start, np.array([centre[0], self._floor_y, centre[1]]), end]
                        break
                if points is not None:
                    break
            if points is None:
                return False
        path.points = [p.astype(np.float32) for p in points]
        path.geodesic_distance = float(sum(np.linalg.norm(b - a) for a, b in zip(points, points[1:])))
        return True


class SemanticCategory:
    def __init__(self, name: str) -> None:
        self._name = name

    def name(self) -> str:
        return self._name


@dataclass
class SemanticObject:
    id: str
    semantic_id: int
    category: SemanticCategory


@dataclass
class SemanticScene:
    objects: list[SemanticObject] = field(default_factory=list)


def _read_semantic_txt(path: Path) -> SemanticScene:
    rows = list(csv.reader(path.read_text().splitlines()[1:]))
    return SemanticScene([SemanticObject(f"_{row[0]}", int(row[0]), SemanticCategory(row[2])) for row in rows if row])


class Simulator:
    """Renders the scene (the floor, or an embedded house) for the agent's sensors."""

    def __init__(self, config: Configuration) -> None:
        self.config = config
        scene_path = Path(config.sim_cfg.scene_id)
        scene = json.loads(scene_path.read_text())  # a missing scene raises, as habitat-sim does
        #: An embedded-house scene's renderer (a :class:`habitat_sim.standin.EmbeddedRenderer`), else None.
        self.embedded: Any = None
        if isinstance(scene, dict) and "embedded_house" in scene:
            from habitat_sim import standin

            self.embedded = standin.EmbeddedRenderer(standin.parse_embedded_house(scene))
            self._floor_y, self._patches = 0.0, np.zeros((0, 5))
        else:
            self._floor_y = float(scene["floor_y"])
            self._patches = np.asarray(scene.get("patches", []), dtype=np.float64).reshape(-1, 5)
        self.pathfinder = PathFinder()
        semantic_txt = scene_path.with_name(scene_path.name.replace(".basis.glb", ".semantic.txt"))
        self.semantic_scene = _read_semantic_txt(semantic_txt) if config.sim_cfg.load_semantic_mesh else SemanticScene()
        self._agents: list[Agent] = []
        self.closed = False

    def initialize_agent(self, agent_id: int, initial_state: AgentState | None = None) -> Agent:
        while len(self._agents) <= agent_id:
            self._agents.append(Agent(self.config.agents[len(self._agents)]))
        if initial_state is not None:
            self._agents[agent_id].set_state(initial_state)
        return self._agents[agent_id]

    def get_agent(self, agent_id: int) -> Agent:
        return self._agents[agent_id]

    def get_sensor_observations(self, agent_ids: int = 0) -> dict[str, np.ndarray]:
        if self.closed:
            raise RuntimeError("the simulator is closed")
        body = self._agents[agent_ids]
        specs = body.agent_config.sensor_specifications
        if self.embedded is not None:
            return self.embedded.render(
                [
                    (
                        spec.uuid,
                        spec.sensor_type.name.lower(),
                        self._habitat_T_sensor(spec, body),
                        tuple(spec.resolution),
                        spec.hfov,
                    )
                    for spec in specs
                ]
            )
        return {spec.uuid: self._render(spec, body) for spec in specs}

    @staticmethod
    def _habitat_T_sensor(spec: CameraSensorSpec, body: Agent) -> np.ndarray:
        """The sensor's pose in the Habitat world (a 4x4 matrix; OpenGL camera axes)."""
        matrix = np.eye(4)
        matrix[:3, :3] = body.sensor_rotation(spec).as_matrix()
        matrix[:3, 3] = body.sensor_position(spec)
        return matrix

    def _render(self, spec: CameraSensorSpec, body: Agent) -> np.ndarray:
        height, width = spec.resolution
        focal = (width / 2.0) / math.tan(math.radians(float(spec.hfov)) / 2.0)
        u = (np.arange(width) + 0.5 - width / 2.0) / focal
        v = (np.arange(height) + 0.5 - height / 2.0) / focal
        rays_cam = np.stack(np.broadcast_arrays(u[None, :], -v[:, None], -1.0), axis=-1)  # OpenGL: z backward
        rays_world = body.sensor_rotation(spec).apply(rays_cam.reshape(-1, 3)).reshape(height, width, 3)
        origin = body.sensor_position(spec)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (self._floor_y - origin[1]) / rays_world[..., 1]
        hit = (rays_world[..., 1] < -1e-9) & (t > 0)
        t = np.where(hit, t, 0.0)
        points = origin + rays_world * t[..., None]
        if spec.sensor_type is SensorType.DEPTH:
            return t.astype(np.float32)  # the camera-frame ray has z = -1, so t is the z-depth
        if spec.sensor_type is SensorType.SEMANTIC:
            ids = np.zeros((height, width), np.uint32)
            for x0, z0, x1, z1, semantic_id in self._patches[::-1]:  # the first listed patch wins
                x, z = points[..., 0], points[..., 2]
                inside = hit & (x0 <= x) & (x <= x1) & (z0 <= z) & (z <= z1)
                ids[inside] = int(semantic_id)
            return ids
        checker = (np.floor(points[..., 0]) + np.floor(points[..., 2])) % 2
        rgba = np.zeros((height, width, 4), np.uint8)
        rgba[..., :3] = np.where(hit, 80 + 80 * checker, 0)[..., None].astype(np.uint8)
        rgba[..., 3] = 255
        return rgba

    def close(self) -> None:
        self.closed = True
        if self.embedded is not None:
            self.embedded.close()
