"""A small fake of ``habitat_sim`` for the tests of ``obsgraph.envs.habitat`` (tests only).

It offers the API surface the adapter uses, in Habitat's conventions (y-up world, agents look
along -z, OpenGL cameras), over tiny JSON stand-ins for the scene files:

* ``<hash>.basis.glb``: ``{"floor_y": h, "patches": [[x0, z0, x1, z1, semantic_id], ...]}``; the
  scene is an infinite floor plane ``y = h``; a floor point inside a patch has its semantic id.
* ``<hash>.basis.navmesh``: ``{"floor_y": h, "rectangles": [[x0, z0, x1, z1], ...]}``; the
  navigable space is the union of the rectangles at height ``h``. Paths are straight inside one
  rectangle and go through the centre of the overlap between two overlapping rectangles;
  rectangles that do not overlap are separate islands.
* ``<hash>.semantic.txt``: HM3D's table, ``id,hex colour,"category",region`` after a header line.

Sensors render the floor: colour RGBA uint8 (a 1 m checkerboard), z-depth float32 metres (0 where
a ray misses the floor), semantic uint32.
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


class PathFinder:
    """Navigation over a union of axis-aligned rectangles in the x-z plane."""

    def __init__(self) -> None:
        self._rectangles = np.zeros((0, 4))
        self._floor_y = 0.0
        self._rng = np.random.default_rng(0)
        self.is_loaded = False

    def load_nav_mesh(self, path: str) -> bool:
        try:
            data = json.loads(Path(path).read_text())
        except (OSError, ValueError):
            return False
        self._rectangles = np.asarray(data["rectangles"], dtype=np.float64).reshape(-1, 4)
        self._floor_y = float(data["floor_y"])
        self.is_loaded = True
        return True

    def seed(self, new_seed: int) -> None:
        self._rng = np.random.default_rng(new_seed)

    def get_random_navigable_point(self) -> np.ndarray:
        x0, z0, x1, z1 = self._rectangles[self._rng.integers(len(self._rectangles))]
        return np.array([self._rng.uniform(x0, x1), self._floor_y, self._rng.uniform(z0, z1)], np.float32)

    def _containing(self, point: np.ndarray) -> np.ndarray:
        r = self._rectangles
        eps = 1e-5
        return np.flatnonzero((r[:, 0] - eps <= point[0]) & (point[0] <= r[:, 2] + eps)
                              & (r[:, 1] - eps <= point[2]) & (point[2] <= r[:, 3] + eps))

    def is_navigable(self, pt: Any, max_y_delta: float = 0.5) -> bool:
        point = np.asarray(pt, dtype=np.float64)
        return abs(point[1] - self._floor_y) <= max_y_delta and len(self._containing(point)) > 0

    def snap_point(self, pt: Any) -> np.ndarray:
        point = np.asarray(pt, dtype=np.float64)
        r = self._rectangles
        nearest = np.stack([np.clip(point[0], r[:, 0], r[:, 2]), np.clip(point[2], r[:, 1], r[:, 3])], axis=1)
        horizontal = np.linalg.norm(nearest - point[[0, 2]], axis=1)
        best = int(np.argmin(horizontal))
        if horizontal[best] > SNAP_SEARCH_M:
            return np.full(3, np.nan, np.float32)
        return np.array([nearest[best, 0], self._floor_y, nearest[best, 1]], np.float32)

    def find_path(self, path: ShortestPath) -> bool:
        start = self.snap_point(path.requested_start).astype(np.float64)
        end = self.snap_point(path.requested_end).astype(np.float64)
        path.points, path.geodesic_distance = [], math.inf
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
    """Renders the floor of the scene for the agent's sensors."""

    def __init__(self, config: Configuration) -> None:
        self.config = config
        scene_path = Path(config.sim_cfg.scene_id)
        scene = json.loads(scene_path.read_text())  # a missing scene raises, as habitat-sim does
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
        return {spec.uuid: self._render(spec, body) for spec in body.agent_config.sensor_specifications}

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
