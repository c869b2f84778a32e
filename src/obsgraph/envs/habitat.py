"""The Habitat :class:`~obsgraph.envs.Environment`: HM3D scenes in habitat-sim, in DESIGN §3 conventions.

:class:`HabitatEnv` sets habitat-sim up the way 3D-Mem does (``../shared/reference/3dmem.md``
§1.2, §1.5) and behaves like the embedded environment (:class:`~obsgraph.envs.embedded.env.EmbeddedEnv`):

Scene
    ``<scene_dataset_root>/<split>/<scene_id>/<hash>.basis.glb`` with its ``.basis.navmesh``
    (``scene_id`` is the HM3D folder name ``NNNNN-<hash>``; the split is ``train`` for scene
    numbers below 800, else ``val``). A semantic sensor is added when ``<hash>.semantic.glb`` and
    ``<hash>.semantic.txt`` exist. The scene dataset config (HM3D's
    ``hm3d_annotated_basis.scene_dataset_config.json``) gives flat shading and the semantic naming.

Rig
    One colour, one depth (and one semantic) pinhole sensor per agent, ``height_m`` above the
    agent's base and tilted by ``tilt_deg`` about the camera's x axis; each step turns the agent in
    place for the rig's views (:meth:`RigConfig.view_yaw_offsets
    <obsgraph.envs.embedded.env.RigConfig.view_yaw_offsets>`: 7 views 40° apart at the first step,
    then 3 views at −60°/0°/+60°, the forward view last).

Moves
    Kinematic, as in 3D-Mem: a :class:`~obsgraph.core.MoveTo` target is snapped onto the navmesh
    (``pathfinder.snap_point``, at most ``snap_radius_m`` away), the shortest path is found
    (``pathfinder.find_path``) and the agent is teleported at most ``step_length_m`` along it.

Conventions (converted here, at the boundary)
    Habitat's world is y-up and its cameras have OpenGL axes (x right, y up, z backward). World
    points map to ours by :data:`~obsgraph.envs.recorded.openeqa.WORLD_R_HABITAT`,
    ``(x, y, z)_habitat -> (x, -z, y)``, so our floor height ``z`` is the agent's Habitat ``y``; camera
    poses go through :func:`~obsgraph.envs.recorded.openeqa.world_T_cam_from_habitat`. An agent
    turned by θ about Habitat's +y looks along ``(−sin θ, 0, −cos θ)``, which is our heading
    ``θ + π/2``. A target ``(x, y)`` of ours is looked up at Habitat ``(x, h, −y)`` with ``h`` the
    agent's current floor height. Depth is z-depth in metres; semantic ids become instance ids
    (0 where the id is not an annotated object), labelled by :meth:`HabitatEnv.instance_labels`.

habitat-sim is imported when a :class:`HabitatEnv` is built. It is not on PyPI and no pip extra
installs it: without it the constructor raises :class:`~obsgraph.core.errors.BackendUnavailable`
naming the conda command (``conda install habitat-sim headless -c conda-forge -c aihabitat``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from obsgraph.core.actions import Action, MoveTo
from obsgraph.core.checks import check_choice, check_int, check_real, check_text
from obsgraph.core.config import config_from_dict
from obsgraph.core.errors import (
    BackendUnavailable,
    ConfigError,
    FormatError,
    NavigationError,
    RenderError,
    TargetNotNavigable,
    TargetUnreachable,
)
from obsgraph.core.geometry import Intrinsics, Pose, heading_of, is_base_pose
from obsgraph.core.observation import Observation
from obsgraph.envs.base import StepResult, parse_action
from obsgraph.envs.embedded.env import RigConfig
from obsgraph.envs.recorded.openeqa import (
    CV_R_GL,
    WORLD_R_HABITAT,
    world_T_cam_from_habitat,
)

__all__ = [
    "HM3D_SCENE_DATASET_CONFIG_NAME",
    "HABITAT_INSTALL_HINT",
    "HabitatConfig",
    "HM3DScenePaths",
    "HabitatEnv",
    "get_hm3d_scene_paths",
    "resolve_hm3d_split",
    "habitat_from_world",
    "world_from_habitat",
    "habitat_rotation_from_yaw",
    "yaw_from_habitat_rotation",
    "base_pose_from_habitat",
    "make_habitat_env",
]

#: The scene dataset config HM3D v0.2 ships at its root (3D-Mem passes a copy from its ``data/``).
HM3D_SCENE_DATASET_CONFIG_NAME = "hm3d_annotated_basis.scene_dataset_config.json"

#: How to get habitat-sim: the detail of the :class:`BackendUnavailable` raised when it is missing.
HABITAT_INSTALL_HINT = (
    "habitat-sim is not on PyPI and no pip extra installs it; install it with conda, headless: "
    "`conda install habitat-sim headless -c conda-forge -c aihabitat` (its builds target older Pythons, "
    "so a source build from https://github.com/facebookresearch/habitat-sim may be needed for this "
    "one), then download the HM3D v0.2 scenes (glb, navmesh, semantics) and pass their folder: "
    "--scenes HM3D_DIR on the command line, HabitatConfig.scene_dataset_root in code"
)

#: HM3D scene folder names: a five-digit scene number, a dash, the scene hash.
_SCENE_ID_PATTERN = re.compile(r"^(\d{5})-([A-Za-z0-9]+)$")

#: Scene numbers below this are in HM3D's train split (3D-Mem's rule), the rest in val.
_FIRST_VAL_SCENE_NUMBER = 800

#: Sensor names (habitat-sim uuids), as 3D-Mem names them.
_COLOR_SENSOR = "color_sensor"
_DEPTH_SENSOR = "depth_sensor"
_SEMANTIC_SENSOR = "semantic_sensor"

#: A camera pose whose third axis is this close to +z is read as a z-up base pose.


@dataclass(frozen=True, slots=True)
class HabitatConfig:
    """Configuration of :class:`HabitatEnv`.

    Attributes:
        scene_dataset_root: the HM3D root folder, holding ``train/`` and ``val/``.
        scene_id: the HM3D scene folder name, e.g. ``"00800-TEEsavR23oF"``.
        split: ``"train"`` or ``"val"``, or ``"auto"``: train when the scene number is below 800
            (3D-Mem's rule).
        scene_dataset_config: path of the scene dataset config JSON; empty means
            ``<scene_dataset_root>/hm3d_annotated_basis.scene_dataset_config.json``.
        rig: the camera rig; 3D-Mem's by default (1280², hfov 120°, 1.5 m, tilt −30°, 7 then 3
            views per step). Any resolution works.
        step_length_m: the longest move of one :class:`~obsgraph.core.MoveTo`, metres along the path.
        snap_radius_m: targets (and starts) at most this far (metres) from the navmesh are snapped
            onto it; farther ones raise :class:`~obsgraph.core.TargetNotNavigable`.
        semantic: add the semantic sensor (instance ids and :meth:`HabitatEnv.instance_labels`);
            ``"auto"`` adds it when the scene's ``.semantic.glb`` and ``.semantic.txt`` exist.
        gpu_device_id: the CUDA device habitat-sim renders on. ``-1`` is the unofficial workaround
            for Mesa/EGL machines without an NVIDIA GPU (habitat-sim issue #2554; untested).
        seed: seeds ``pathfinder`` and so the default start (a random navigable point).
        step_duration_s: nominal seconds per action, giving each frame's ``time_s``.
    """

    scene_dataset_root: str
    scene_id: str
    split: Literal["auto", "train", "val"] = "auto"
    scene_dataset_config: str = ""
    rig: RigConfig = field(default_factory=RigConfig.threedmem)
    step_length_m: float = 1.0
    snap_radius_m: float = 0.5
    semantic: bool | Literal["auto"] = "auto"
    gpu_device_id: int = 0
    seed: int = 0
    step_duration_s: float = 1.0

    def __post_init__(self) -> None:
        check_text("HabitatConfig", "scene_dataset_root", self.scene_dataset_root)
        if _SCENE_ID_PATTERN.match(self.scene_id) is None:
            raise ConfigError(f"scene_id must be an HM3D folder name like '00800-TEEsavR23oF', got {self.scene_id!r}")
        check_choice("HabitatConfig", "split", self.split, ("auto", "train", "val"))
        check_choice("HabitatConfig", "semantic", self.semantic, (True, False, "auto"))
        check_real("HabitatConfig", "step_length_m", self.step_length_m, low=0, low_open=True)
        for name in ("snap_radius_m", "step_duration_s"):
            check_real("HabitatConfig", name, getattr(self, name), low=0)
        check_int("HabitatConfig", "gpu_device_id", self.gpu_device_id, at_least=-1)  # -1: EGL without NVIDIA
        check_int("HabitatConfig", "seed", self.seed, at_least=0)

    @property
    def scene_dataset_config_path(self) -> Path:
        """The scene dataset config file (the default one in the HM3D root when none is named)."""
        if self.scene_dataset_config:
            return Path(self.scene_dataset_config)
        return Path(self.scene_dataset_root) / HM3D_SCENE_DATASET_CONFIG_NAME


@dataclass(frozen=True, slots=True)
class HM3DScenePaths:
    """The files of one HM3D scene (the glb and navmesh exist; the semantic files may not).

    Attributes:
        scene_glb: ``<hash>.basis.glb``, the textured mesh habitat-sim loads as the scene.
        navmesh: ``<hash>.basis.navmesh``, the navigation mesh of ``pathfinder``.
        semantic_glb: ``<hash>.semantic.glb``, the mesh the semantic sensor renders.
        semantic_txt: ``<hash>.semantic.txt``, the semantic id -> category table.
    """

    scene_glb: Path
    navmesh: Path
    semantic_glb: Path
    semantic_txt: Path

    @property
    def has_semantics(self) -> bool:
        """Whether both semantic files exist (3D-Mem's test for adding the semantic sensor)."""
        return self.semantic_glb.is_file() and self.semantic_txt.is_file()


def resolve_hm3d_split(scene_id: str, split: Literal["auto", "train", "val"] = "auto") -> Literal["train", "val"]:
    """The HM3D split folder of ``scene_id``: ``split`` itself, or for ``"auto"`` train below scene 800."""
    match = _SCENE_ID_PATTERN.match(scene_id)
    if match is None:
        raise ConfigError(f"scene_id must be an HM3D folder name like '00800-TEEsavR23oF', got {scene_id!r}")
    if split == "auto":
        return "train" if int(match.group(1)) < _FIRST_VAL_SCENE_NUMBER else "val"
    if split not in ("train", "val"):
        raise ConfigError(f"split must be 'auto', 'train' or 'val', got {split!r}")
    return split


def get_hm3d_scene_paths(
    scene_dataset_root: str | Path, scene_id: str, split: Literal["auto", "train", "val"] = "auto"
) -> HM3DScenePaths:
    """The files of HM3D scene ``scene_id`` under ``scene_dataset_root``.

    Raises:
        ConfigError: ``scene_id`` is not an HM3D folder name or ``split`` is unknown.
        FormatError: the scene's ``.basis.glb`` or ``.basis.navmesh`` is missing (named).
    """
    folder = Path(scene_dataset_root) / resolve_hm3d_split(scene_id, split) / scene_id
    scene_hash = scene_id.split("-", 1)[1]
    paths = HM3DScenePaths(
        scene_glb=folder / f"{scene_hash}.basis.glb",
        navmesh=folder / f"{scene_hash}.basis.navmesh",
        semantic_glb=folder / f"{scene_hash}.semantic.glb",
        semantic_txt=folder / f"{scene_hash}.semantic.txt",
    )
    missing = [str(p) for p in (paths.scene_glb, paths.navmesh) if not p.is_file()]
    if missing:
        raise FormatError(f"HM3D scene {scene_id} is incomplete: missing {', '.join(missing)}")
    return paths


def habitat_from_world(points_world: ArrayLike) -> NDArray[np.float64]:
    """Map ``(..., 3)`` points of our z-up world to Habitat's y-up world: ``(x, y, z) -> (x, z, −y)``."""
    points = _as_points(points_world)
    return points @ WORLD_R_HABITAT  # row vectors: p_habitat = WORLD_R_HABITAT.T @ p_world


def world_from_habitat(points_habitat: ArrayLike) -> NDArray[np.float64]:
    """Map ``(..., 3)`` points of Habitat's y-up world to ours: ``(x, y, z) -> (x, −z, y)``."""
    points = _as_points(points_habitat)
    return points @ WORLD_R_HABITAT.T


def habitat_rotation_from_yaw(yaw: float) -> NDArray[np.float64]:
    """The Habitat agent rotation facing our heading ``yaw`` (radians): a turn about Habitat's +y by
    ``yaw − π/2``, as a unit quaternion ``(x, y, z, w)``."""
    if not math.isfinite(yaw):
        raise FormatError(f"yaw must be finite, got {yaw}")
    return Rotation.from_rotvec([0.0, yaw - math.pi / 2.0, 0.0]).as_quat()


def yaw_from_habitat_rotation(rotation_xyzw: ArrayLike) -> float:
    """Our heading (radians in ``(−π, π]``, counter-clockwise from +x) of a Habitat agent rotation.

    The agent looks along its ``−z`` axis; the heading is that direction's angle in our x–y plane.
    ``rotation_xyzw`` is a unit quaternion ``(x, y, z, w)`` (GOAT-Bench's order; A-EQA question files
    write ``[w, x, y, z]``, reorder those first).
    """
    q = np.asarray(rotation_xyzw, dtype=np.float64)
    if q.shape != (4,) or not np.isfinite(q).all() or np.linalg.norm(q) < 1e-9:
        raise FormatError(f"not a quaternion (x, y, z, w): {q}")
    forward = world_from_habitat(Rotation.from_quat(q).apply([0.0, 0.0, -1.0]))
    if np.hypot(forward[0], forward[1]) < 1e-9:
        raise FormatError(f"the rotation {q} looks straight up or down: it has no heading")
    return math.atan2(forward[1], forward[0])


def base_pose_from_habitat(position: ArrayLike, rotation_xyzw: ArrayLike) -> Pose:
    """Our base pose (z up, x along the heading, at the agent's floor height) of a Habitat agent state.

    ``position`` is the agent's Habitat ``(x, y, z)`` (metres, y = floor height); the result can be
    passed to :meth:`HabitatEnv.reset`.
    """
    translation = world_from_habitat(position)
    if translation.shape != (3,):
        raise FormatError(f"position must be one (x, y, z) point, got shape {translation.shape}")
    return _base_pose(translation, yaw_from_habitat_rotation(rotation_xyzw))


class HabitatEnv:
    """An agent with a camera rig in an HM3D scene rendered by habitat-sim.

    Args:
        config: the scene and rig (a :class:`HabitatConfig` or its dict form).

    Raises:
        BackendUnavailable: habitat-sim cannot be imported (the message says how to install it).
        FormatError: a scene file or the scene dataset config is missing, or the navmesh does not load.
        RenderError: habitat-sim could not create its simulator (e.g. no usable GPU / EGL device).
    """

    def __init__(self, config: HabitatConfig | dict[str, Any]) -> None:
        self.config = config if isinstance(config, HabitatConfig) else config_from_dict(HabitatConfig, config)
        cfg = self.config
        try:
            import habitat_sim
        except ImportError as exc:
            raise BackendUnavailable(
                "habitat_sim", "habitat", f"import error: {exc}", install=HABITAT_INSTALL_HINT
            ) from exc
        self._habitat_sim = habitat_sim
        self.scene_paths = get_hm3d_scene_paths(cfg.scene_dataset_root, cfg.scene_id, cfg.split)
        dataset_config = cfg.scene_dataset_config_path
        if not dataset_config.is_file():
            raise FormatError(
                f"scene dataset config {dataset_config} is missing (HM3D ships {HM3D_SCENE_DATASET_CONFIG_NAME} "
                "at its root; 3D-Mem keeps a copy in its data/ folder)"
            )
        if cfg.semantic is True and not self.scene_paths.has_semantics:
            raise FormatError(
                f"semantic=True but {self.scene_paths.semantic_glb} or {self.scene_paths.semantic_txt} is missing"
            )
        self.has_semantic_sensor = self.scene_paths.has_semantics if cfg.semantic == "auto" else bool(cfg.semantic)
        try:
            self._sim = habitat_sim.Simulator(self._simulator_configuration(dataset_config))
        except Exception as exc:  # habitat-sim raises bare RuntimeErrors from C++ (EGL, asset loading)
            raise RenderError(
                f"habitat-sim could not load {self.scene_paths.scene_glb} on GPU {cfg.gpu_device_id}: {exc} "
                "(on a machine without an NVIDIA GPU, gpu_device_id=-1 is an unofficial workaround)"
            ) from exc
        self._closed = False
        self._pathfinder = self._sim.pathfinder
        try:
            if not self._pathfinder.load_nav_mesh(str(self.scene_paths.navmesh)) or not self._pathfinder.is_loaded:
                raise FormatError(f"habitat-sim could not load the navmesh {self.scene_paths.navmesh}")
            self._labels, self._instance_of_semantic = self._read_semantic_scene()
            start = self.default_start()
            self._position_habitat = habitat_from_world(start.translation)
            self._yaw = heading_of(start)
            self._agent = self._sim.initialize_agent(0, self._agent_state(self._yaw))
        except Exception:
            self.close()
            raise
        self._path_length_m = 0.0
        self._frame_counter = 0
        self._step_counter = 0
        self._done = False
        self._started = False

    # -- Environment protocol -------------------------------------------------------------
    def reset(self, start: Pose | None = None) -> tuple[Observation, ...]:
        """Place the agent at ``start`` (our x, y, z and heading; snapped onto the navmesh) or at
        :meth:`default_start`, and take the first step's views.

        ``start`` is a base pose at floor height (z up, x along the heading, e.g. from
        :func:`base_pose_from_habitat`) or a camera pose of this rig (its optical axis gives the
        heading, and the floor is ``rig.height_m`` below it).

        Raises:
            TargetNotNavigable: ``start`` is farther than ``snap_radius_m`` from the navmesh.
            NavigationError: the environment is closed.
        """
        if self._closed:
            raise NavigationError("the environment is closed")
        start = self.default_start() if start is None else start
        floor_point = np.array(start.translation, dtype=np.float64)
        if not is_base_pose(start):
            floor_point[2] -= self.config.rig.height_m
        self._position_habitat = self._snap(habitat_from_world(floor_point), "start")
        self._yaw = heading_of(start)
        self._path_length_m = 0.0
        self._frame_counter = 0
        self._step_counter = 0
        self._done = False
        self._started = True
        return self.observe(first_step=True)

    def step(self, action: Action) -> StepResult:
        """Carry out ``action``: a :class:`MoveTo` walks at most ``step_length_m`` along the navmesh's
        shortest path to the target (looked up at the agent's floor height and snapped within
        ``snap_radius_m``, else :class:`~obsgraph.core.TargetNotNavigable`; no path raises
        :class:`~obsgraph.core.TargetUnreachable`), then faces ``action.yaw`` or the direction walked;
        a :class:`Stop` ends the episode."""
        goal_xy = parse_action(action, started=self._started, done=self._done)
        if goal_xy is None:
            self._done = True
            return StepResult((), 0.0, self.agent_pose, done=True)
        goal = self._snap(self._habitat_at_floor(goal_xy), "target")
        path_points = self._find_path(self._position_habitat, goal)
        if path_points is None:
            raise TargetUnreachable(f"no navmesh path from {self.position_xy} to {goal_xy}")
        new_position, walked_m = _advance_along(path_points, self.config.step_length_m)
        walked_xy = world_from_habitat(new_position)[:2] - self.position_xy
        if isinstance(action, MoveTo) and action.yaw is not None:  # a Stop has returned above
            self._yaw = float(action.yaw)
        elif np.linalg.norm(walked_xy) > 1e-6:
            self._yaw = math.atan2(walked_xy[1], walked_xy[0])
        self._position_habitat = new_position
        self._path_length_m += walked_m
        self._step_counter += 1
        return StepResult(self.observe(first_step=False), walked_m, self.agent_pose)

    @property
    def agent_pose(self) -> Pose:
        """The rig's base pose: at the agent's floor height (our z = Habitat y), x along the heading."""
        return _base_pose(world_from_habitat(self._position_habitat), self._yaw)

    @property
    def heading(self) -> float:
        """The rig's heading (radians, counter-clockwise from our +x)."""
        return self._yaw

    @property
    def position_xy(self) -> NDArray[np.float64]:
        """The agent's position on the floor in our world (metres)."""
        return world_from_habitat(self._position_habitat)[:2]

    @property
    def floor_height_m(self) -> float:
        """The agent's floor height: our z, Habitat's y (metres)."""
        return float(self._position_habitat[1])

    @property
    def path_length_m(self) -> float:
        """Metres walked since :meth:`reset` (along the navmesh paths, climbs included)."""
        return self._path_length_m

    @property
    def step_count(self) -> int:
        """Number of :class:`MoveTo` actions carried out since :meth:`reset`."""
        return self._step_counter

    @property
    def scene_bounds_xy(self) -> tuple[float, float, float, float]:
        """The navmesh's extent on our floor plane ``(xmin, ymin, xmax, ymax)`` (metres, every
        floor), from ``pathfinder.get_bounds()``."""
        lower, upper = (world_from_habitat(np.asarray(b, dtype=np.float64)) for b in self._pathfinder.get_bounds())
        low, high = np.minimum(lower, upper), np.maximum(lower, upper)
        return float(low[0]), float(low[1]), float(high[0]), float(high[1])

    @property
    def simulator(self) -> Any:
        """The underlying ``habitat_sim.Simulator`` (Habitat conventions: y up, OpenGL cameras)."""
        return self._sim

    def is_navigable(self, xy: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether each ``(..., 2)`` world position is on the navmesh, at the agent's floor height."""
        points = np.asarray(xy, dtype=np.float64)
        if points.ndim == 0 or points.shape[-1] != 2:
            raise FormatError(f"positions must have a trailing axis of 2, got shape {points.shape}")
        flat = points.reshape(-1, 2)
        finite: NDArray[np.bool_] = np.all(np.isfinite(flat), axis=1)
        habitat = self._habitat_at_floor(np.where(finite[:, None], flat, 0.0))
        navigable = np.array(
            [bool(ok) and bool(self._pathfinder.is_navigable(p)) for ok, p in zip(finite, habitat.astype(np.float32))],
            dtype=np.bool_,
        )
        return navigable.reshape(points.shape[:-1])

    def geodesic_distance(self, start_xy: NDArray[np.float64], goal_xy: NDArray[np.float64]) -> float:
        """Shortest navmesh path length in metres between two world positions at the agent's floor
        height (``inf`` when there is no path)."""
        start, goal = (_as_xy(p, name) for p, name in ((start_xy, "start_xy"), (goal_xy, "goal_xy")))
        path = self._habitat_sim.ShortestPath()
        path.requested_start = self._habitat_at_floor(start).astype(np.float32)
        path.requested_end = self._habitat_at_floor(goal).astype(np.float32)
        if not self._pathfinder.find_path(path):
            return math.inf
        return float(path.geodesic_distance)

    # -- semantics ------------------------------------------------------------------------
    def instance_labels(self) -> dict[int, str]:
        """Every annotated instance id of the scene and its category name (from
        ``semantic_scene.objects``), for the oracle detector; empty without a semantic sensor."""
        return dict(self._labels)

    # -- rendering ------------------------------------------------------------------------
    def observe(self, first_step: bool = False) -> tuple[Observation, ...]:
        """Take one step's views at the current position (forward view last); the agent ends facing
        its heading."""
        return tuple(
            self.render_view(self._yaw + float(offset)) for offset in self.config.rig.view_yaw_offsets(first_step)
        )

    def render_view(self, yaw: float) -> Observation:
        """Turn the agent to heading ``yaw`` (radians) at its position and take the next frame."""
        self._agent.set_state(self._agent_state(yaw))
        frames = self._sim.get_sensor_observations()
        sensor = self._agent.get_state().sensor_states[_DEPTH_SENSOR]
        habitat_T_glcam = np.eye(4)
        habitat_T_glcam[:3, :3] = Rotation.from_quat(_quaternion_xyzw(sensor.rotation)).as_matrix()
        habitat_T_glcam[:3, 3] = np.asarray(sensor.position, dtype=np.float64)
        return self._frame(frames, world_T_cam_from_habitat(habitat_T_glcam))

    def _frame(self, frames: dict[str, Any], world_T_cam: Pose) -> Observation:
        """The sensors' ``frames`` taken at ``world_T_cam`` as the next :class:`Observation`."""
        instance_ids = self._instance_ids(frames[_SEMANTIC_SENSOR]) if self.has_semantic_sensor else None
        observation = Observation(
            rgb=np.ascontiguousarray(np.asarray(frames[_COLOR_SENSOR])[..., :3], dtype=np.uint8),
            depth=np.asarray(frames[_DEPTH_SENSOR], dtype=np.float32),
            world_T_cam=world_T_cam,
            intrinsics=self.config.rig.intrinsics,
            time_s=self._step_counter * self.config.step_duration_s,
            frame_index=self._frame_counter,
            instance_ids=instance_ids,
        )
        self._frame_counter += 1
        return observation

    def render_pose(self, world_T_cam: Pose, intrinsics: Intrinsics | None = None) -> Observation:
        """Render the rig's sensors at the camera pose ``world_T_cam`` (ours, DESIGN §3) as the next
        frame, without moving the agent: the sensors are placed there explicitly
        (``set_state(..., infer_sensor_states=False)``) and return to the rig at the next view.

        Raises:
            ConfigError: ``intrinsics`` differ from the rig's (habitat-sim's sensors have one
                resolution and field of view, set when the simulator is made).
        """
        rig_k = self.config.rig.intrinsics
        if intrinsics is not None and intrinsics != rig_k:
            raise ConfigError(f"HabitatEnv renders with the rig's intrinsics {rig_k}, not {intrinsics}")
        habitat_T_world = np.eye(4)
        habitat_T_world[:3, :3] = WORLD_R_HABITAT.T
        cvcam_T_glcam = np.eye(4)
        cvcam_T_glcam[:3, :3] = CV_R_GL.T
        habitat_T_glcam = habitat_T_world @ world_T_cam.matrix @ cvcam_T_glcam
        hs = self._habitat_sim
        state = self._agent_state(self._yaw)
        rotation = Rotation.from_matrix(habitat_T_glcam[:3, :3]).as_quat().tolist()
        position = habitat_T_glcam[:3, 3].astype(np.float32)
        uuids = [_COLOR_SENSOR, _DEPTH_SENSOR] + ([_SEMANTIC_SENSOR] if self.has_semantic_sensor else [])
        state.sensor_states = {uuid: hs.agent.SixDOFPose(position=position, rotation=rotation) for uuid in uuids}
        self._agent.set_state(state, reset_sensors=False, infer_sensor_states=False)
        return self._frame(self._sim.get_sensor_observations(), world_T_cam)

    def default_start(self) -> Pose:
        """A deterministic start: the seeded pathfinder's first random navigable point, facing our +x."""
        self._pathfinder.seed(self.config.seed)
        point = np.asarray(self._pathfinder.get_random_navigable_point(), dtype=np.float64)
        if point.shape != (3,) or not np.isfinite(point).all():
            raise NavigationError(f"the navmesh of {self.config.scene_id} has no navigable point")
        return _base_pose(world_from_habitat(point), 0.0)

    def close(self) -> None:
        """Close the simulator (its GL context); calling it again does nothing."""
        if not self._closed:
            self._closed = True
            self._sim.close()

    def __enter__(self) -> HabitatEnv:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- internals ------------------------------------------------------------------------
    def _simulator_configuration(self, dataset_config: Path) -> Any:
        """The ``habitat_sim.Configuration``: scene, dataset config, GPU, one agent with the rig."""
        hs = self._habitat_sim
        rig = self.config.rig
        sim_cfg = hs.SimulatorConfiguration()
        sim_cfg.scene_id = str(self.scene_paths.scene_glb)
        sim_cfg.scene_dataset_config_file = str(dataset_config)
        sim_cfg.gpu_device_id = self.config.gpu_device_id
        sim_cfg.enable_physics = False
        sim_cfg.load_semantic_mesh = self.has_semantic_sensor
        sensors = [(_COLOR_SENSOR, hs.SensorType.COLOR), (_DEPTH_SENSOR, hs.SensorType.DEPTH)]
        if self.has_semantic_sensor:
            sensors.append((_SEMANTIC_SENSOR, hs.SensorType.SEMANTIC))
        specs = []
        for uuid, sensor_type in sensors:
            spec = hs.CameraSensorSpec()
            spec.uuid = uuid
            spec.sensor_type = sensor_type
            spec.sensor_subtype = hs.SensorSubType.PINHOLE
            spec.resolution = [rig.height, rig.width]
            spec.position = [0.0, rig.height_m, 0.0]
            spec.orientation = [math.radians(rig.tilt_deg), 0.0, 0.0]
            spec.hfov = rig.hfov_deg
            specs.append(spec)
        agent_cfg = hs.agent.AgentConfiguration()
        agent_cfg.sensor_specifications = specs
        return hs.Configuration(sim_cfg, [agent_cfg])

    def _read_semantic_scene(self) -> tuple[dict[int, str], NDArray[np.int32]]:
        """Labels of the annotated objects and a lookup table semantic id -> instance id (0 = none)."""
        if not self.has_semantic_sensor:
            return {}, np.zeros(1, dtype=np.int32)
        labels: dict[int, str] = {}
        for obj in self._sim.semantic_scene.objects:
            if obj is None or obj.category is None:
                continue
            semantic_id = int(obj.semantic_id)
            name = str(obj.category.name()).strip()
            if semantic_id > 0 and name:
                labels[semantic_id] = name
        table = np.zeros(max(labels, default=0) + 1, dtype=np.int32)
        ids = np.fromiter(labels, dtype=np.int64, count=len(labels))
        table[ids] = ids
        return labels, table

    def _instance_ids(self, semantic: ArrayLike) -> NDArray[np.int32]:
        """Semantic sensor ids ``(H, W)`` uint32 -> instance ids int32 (0 where not annotated)."""
        values = np.asarray(semantic).astype(np.int64)
        table = self._instance_of_semantic
        inside = (values >= 0) & (values < len(table))
        return np.where(inside, table[np.clip(values, 0, len(table) - 1)], 0).astype(np.int32)

    def _agent_state(self, yaw: float) -> Any:
        """A ``habitat_sim.AgentState`` at the current position facing our heading ``yaw``."""
        state = self._habitat_sim.AgentState()
        state.position = self._position_habitat.astype(np.float32)
        state.rotation = habitat_rotation_from_yaw(yaw).tolist()
        return state

    def _habitat_at_floor(self, xy: NDArray[np.float64]) -> NDArray[np.float64]:
        """Our ``(..., 2)`` positions as Habitat points ``(x, h, −y)`` at the agent's floor height ``h``."""
        xyz = np.concatenate([xy, np.full(xy.shape[:-1] + (1,), self.floor_height_m)], axis=-1)
        return habitat_from_world(xyz)

    def _snap(self, point_habitat: NDArray[np.float64], what: str) -> NDArray[np.float64]:
        """``point_habitat`` snapped onto the navmesh, or :class:`TargetNotNavigable`."""
        snapped = np.asarray(self._pathfinder.snap_point(point_habitat.astype(np.float32)), dtype=np.float64)
        distance_m = float(np.linalg.norm(snapped - point_habitat)) if np.isfinite(snapped).all() else math.inf
        if distance_m > self.config.snap_radius_m:
            where = np.round(world_from_habitat(point_habitat), 3).tolist()
            raise TargetNotNavigable(
                f"the {what} {where} is {distance_m:.2f} m from the navmesh (snap_radius_m={self.config.snap_radius_m})"
            )
        return snapped

    def _find_path(self, start: NDArray[np.float64], goal: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """The navmesh's shortest path ``(N, 3)`` in Habitat coordinates, or None when there is none."""
        path = self._habitat_sim.ShortestPath()
        path.requested_start = start.astype(np.float32)
        path.requested_end = goal.astype(np.float32)
        if not self._pathfinder.find_path(path) or len(path.points) == 0:
            return None
        return np.asarray(path.points, dtype=np.float64).reshape(-1, 3)


def _base_pose(translation: ArrayLike, yaw: float) -> Pose:
    """A z-up base pose at ``translation`` with its x axis along ``yaw``."""
    c, s = math.cos(yaw), math.sin(yaw)
    return Pose.from_rt([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], translation)


def _advance_along(points: NDArray[np.float64], max_distance_m: float) -> tuple[NDArray[np.float64], float]:
    """The point ``min(max_distance_m, length)`` along the polyline ``points`` ``(N, 3)``, and that distance."""
    keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=1) > 1e-9])
    points = points[keep]
    if len(points) == 1:
        return points[0].copy(), 0.0
    cumulative = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    travel = min(max_distance_m, float(cumulative[-1]))
    position = np.array([np.interp(travel, cumulative, points[:, k]) for k in range(3)])
    return position, travel


def _quaternion_xyzw(rotation: Any) -> NDArray[np.float64]:
    """A habitat-sim rotation (a numpy-quaternion with ``w, x, y, z`` attributes) as ``(x, y, z, w)``."""
    try:
        return np.array([rotation.x, rotation.y, rotation.z, rotation.w], dtype=np.float64)
    except AttributeError as exc:
        raise FormatError(f"habitat-sim returned a sensor rotation without w, x, y, z: {rotation!r}") from exc


def _as_points(points: ArrayLike) -> NDArray[np.float64]:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 0 or p.shape[-1] != 3:
        raise FormatError(f"points must have a trailing axis of 3, got shape {p.shape}")
    return p


def _as_xy(xy: ArrayLike, name: str) -> NDArray[np.float64]:
    p = np.asarray(xy, dtype=np.float64)
    if p.shape != (2,) or not np.isfinite(p).all():
        raise FormatError(f"{name} must be one finite (x, y) position, got {p}")
    return p


def make_habitat_env(**config: Any) -> HabitatEnv:
    """The ``"habitat"`` entry: a :class:`~obsgraph.envs.habitat.HabitatEnv`, ``config`` being
    :class:`~obsgraph.envs.habitat.HabitatConfig`'s fields as plain data (``scene_dataset_root``
    and ``scene_id`` are required).

    Raises:
        ConfigError: an unknown or bad config value.
        BackendUnavailable: habitat-sim is not installed (the message says how to install it).
    """
    return HabitatEnv(config_from_dict(HabitatConfig, config))
