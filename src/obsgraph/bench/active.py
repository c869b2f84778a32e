"""What the active benchmarks share: the worlds they run in, the agent they run, how they store.

The A-EQA runner (:mod:`obsgraph.bench.aeqa`) and the GOAT runner (:mod:`obsgraph.bench.goat`)
take any :class:`~obsgraph.envs.Environment`; this module opens the two kinds of scene they run
in and composes the agent.

**Scenes.**

- *embedded* (:class:`ActiveSuiteConfig`): for house seeds ``seed .. seed + houses − 1`` the
  house is generated and an :class:`~obsgraph.envs.embedded.env.EmbeddedEnv` opened with the
  suite's rig; perception is the house's oracle
  (:func:`~obsgraph.bench.embedded_oracle.embedded_perception`), whose visual answerer is the
  offline reasoner's eyes.
- *habitat* (:class:`HabitatScenesConfig`): an HM3D scene in habitat-sim
  (:class:`~obsgraph.envs.habitat.HabitatEnv`, 3D-Mem's setup) with the same rig and budget;
  perception is the oracle detector over the scene's HM3D-Semantics annotations
  (:func:`annotated_scene_perception`: the instance ids of the semantic sensor and their
  category names, as ground-truth-segmentation baselines use them), the room layer's types from
  the detected labels (MiniLM). Nothing offline can read answers from HM3D pixels, so the
  offline reasoner has no eyes there (:class:`~obsgraph.bench.em_eqa.NoVisualAnswerer`: it answers
  from its blind prior); a VLM (``--reasoner openai``) sees the images.

**Agent.** Every method (:data:`~obsgraph.agent.loop.METHODS` and the presets of
:data:`~obsgraph.agent.loop.AGENT_PRESETS`) runs the same :class:`~obsgraph.agent.loop.Agent`
with the scene's perception and the same reasoner, composed by :func:`make_agent` (also used by
``obsgraph demo``): the preset's graph builder with colour-histogram crop embeddings and the
object layer at :data:`OBJECT_VOXEL_SIZE_M`, frontier pictures rendered by the environment's
:meth:`~obsgraph.envs.Environment.render_pose`, the occupancy map over its
:attr:`~obsgraph.envs.Environment.scene_bounds_xy`.

**Results.** One JSON file per item (question or subtask) and method in ``<run>/<method>/``
(atomic, checksummed writes: a damaged or edited record is moved aside and run again, see
:mod:`obsgraph.bench.results`), the agent's :class:`~obsgraph.agent.trace.EpisodeTrace` of it in
``<run>/<method>/traces/`` (:class:`RunStore`), the resolved config in ``<run>/config.json``; a
re-run skips what is stored. An episode that ends on its step budget is a *budget-out*
(:data:`BUDGET_STOP`), counted per method in the summaries.
"""

from __future__ import annotations

import json
import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal, Protocol

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from obsgraph.agent.loop import Agent, Method, builder_config_for, make_retriever, method_preset, methods_for
from obsgraph.agent.trace import EpisodeTrace
from obsgraph.bench.em_eqa import DEVELOPMENT_SEED, NoVisualAnswerer, suite_house_config
from obsgraph.bench.embedded_oracle import (
    EmbeddedPerceptionConfig,
    RoomClassifierKind,
    as_room_query_fn,
    check_room_classifier_kind,
)
from obsgraph.bench.parallel import Workers, run_houses
from obsgraph.bench.results import ResultStore, atomic_write_text
from obsgraph.core.checks import check_choice, check_int
from obsgraph.core.config import config_from_dict, config_to_dict
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.registry import DETECTORS, ENVIRONMENTS, ROOM_CLASSIFIERS, SEGMENTERS
from obsgraph.core.segmentation import Segmenter
from obsgraph.envs.base import Environment
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import GroundTruthObject, House, HouseConfig
from obsgraph.envs.embedded.navigation import NavGrid
from obsgraph.envs.embedded.render import RenderConfig
from obsgraph.envs.habitat import HabitatEnv
from obsgraph.graph.builder import GraphBuilder, RoomClassifierFn
from obsgraph.perception.embedders import ColorHistogramEmbedder
from obsgraph.perception.oracle import OracleDetector
from obsgraph.reasoning.llm import Accounting
from obsgraph.reasoning.reasoner import Reasoner, VisualAnswerer

__all__ = [
    "BUDGET_STOP",
    "OBJECT_VOXEL_SIZE_M",
    "ActiveRunner",
    "ActiveSuiteConfig",
    "AgentPerception",
    "EpisodeCost",
    "HabitatScenesConfig",
    "RunStore",
    "annotated_scene_perception",
    "check_methods",
    "cost_rates",
    "goal_view_points",
    "make_agent",
    "nearest_goal_distance_m",
    "object_view_points",
    "open_embedded_house",
    "open_habitat_scene",
    "resolved_config",
    "write_active_summary",
]

#: Voxel edge of the object layer for small rig frames (as ``obsgraph build``'s default).
OBJECT_VOXEL_SIZE_M = 0.025
#: The stop reason of an episode or subtask that ran out of steps (a budget-out).
BUDGET_STOP = "budget"


# --- configuration -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ActiveSuiteConfig:
    """The embedded houses, the rig and the budget shared by A-EQA and GOAT (the rig, budget and
    room classifier also apply to Habitat scenes).

    Attributes:
        houses: number of houses (embedded).
        seed: the first house seed (embedded).
        n_rooms: rooms per house (None: the generator's seeded draw; embedded).
        object_density: the generator's object density (embedded).
        rig_width: rig image width (pixels). The default, 320 × 240, keeps a step (render 3
            views, update the graph, retrieve, decide) near a second on a CPU; views are then
            given at their own size, so object crops add focus but not pixels (the EM-EQA suite,
            which builds one graph per house, uses 640 × 480 for that).
        rig_height: rig image height (pixels).
        renderer: ``"auto"``, ``"mujoco"`` or ``"numpy"`` (embedded).
        max_steps: the agent's move budget per episode (per subtask for GOAT).
        room_classifier: where the room layer's types come from: ``"minilm"`` (the detected
            labels, as a real system's; the default) or ``"oracle"`` (ground truth, an ablation;
            :mod:`~obsgraph.bench.embedded_oracle`; embedded houses only).
        house_preset: the house generator's preset, ``"default"`` or ``"hm3d"`` (the
            ``embedded-hm3d`` suite; :func:`~obsgraph.bench.em_eqa.suite_house_config`).
    """

    houses: int = 10
    seed: int = DEVELOPMENT_SEED
    n_rooms: int | None = None
    object_density: float = 1.0
    rig_width: int = 320
    rig_height: int = 240
    renderer: Literal["auto", "mujoco", "numpy"] = "auto"
    max_steps: int = 50
    room_classifier: RoomClassifierKind = "minilm"
    house_preset: str = "default"

    def __post_init__(self) -> None:
        check_room_classifier_kind(self.room_classifier, "ActiveSuiteConfig")
        for name in ("houses", "max_steps"):
            check_int("ActiveSuiteConfig", name, getattr(self, name), at_least=1)
        check_int("ActiveSuiteConfig", "seed", self.seed, at_least=0)
        check_choice("ActiveSuiteConfig", "renderer", self.renderer, ("auto", "mujoco", "numpy"))
        self.env_config
        self.house_config

    @property
    def house_config(self) -> HouseConfig:
        """The house generator's settings."""
        return suite_house_config(self.house_preset, self.n_rooms, self.object_density)

    @property
    def rig(self) -> RigConfig:
        """The camera rig (its size; the other settings are the rig's defaults)."""
        return RigConfig(width=self.rig_width, height=self.rig_height)

    @property
    def env_config(self) -> EmbeddedEnvConfig:
        """The embedded environment's settings (rig size and renderer)."""
        return EmbeddedEnvConfig(rig=self.rig, render=RenderConfig(backend=self.renderer))

    @property
    def house_seeds(self) -> tuple[int, ...]:
        """The house seeds, ascending."""
        return tuple(range(self.seed, self.seed + self.houses))

    @property
    def perception_config(self) -> EmbeddedPerceptionConfig:
        """The oracle perception's settings (the room classifier)."""
        return EmbeddedPerceptionConfig(room_classifier=self.room_classifier)


@dataclass(frozen=True, slots=True)
class HabitatScenesConfig:
    """Where a Habitat run's scenes and benchmark files are.

    Attributes:
        scenes_root: the HM3D v0.2 folder (``train/``, ``val/`` with ``NNNNN-<hash>/`` scene
            folders, and ``hm3d_annotated_basis.scene_dataset_config.json``).
        data_root: the benchmark files, laid out as the project's data folder: ``open-eqa/``
            (OpenEQA's ``open-eqa-v0.json``, and ``3d-mem/`` with 3D-Mem's
            ``aeqa_questions-184.json`` and ``gt_path_length.json``) for A-EQA,
            ``goat-bench/val_unseen/content/`` for GOAT (README, "The paper's benchmarks").
        scenes: run only these scenes (HM3D folder names ``NNNNN-<hash>`` for A-EQA, scene hashes
            or folder names for GOAT); empty: every scene of the suite.
        max_episodes: run at most this many episodes (in the file's order, after ``scenes``);
            None: all.
        gpu_device_id: habitat-sim's GPU.
    """

    scenes_root: str
    data_root: str
    scenes: tuple[str, ...] = ()
    max_episodes: int | None = None
    gpu_device_id: int = 0

    def __post_init__(self) -> None:
        if not self.scenes_root or not self.data_root:
            raise ConfigError("a Habitat run needs the HM3D scenes folder (--scenes) and the data folder (--data)")
        check_int("HabitatScenesConfig", "max_episodes", self.max_episodes, at_least=1, or_none=True)


def check_methods(methods: Sequence[str]) -> None:
    """Raise :class:`ConfigError` unless ``methods`` are distinct names of the registered methods
    that run in the agent (:func:`~obsgraph.agent.loop.methods_for`, at least one)."""
    if not methods:
        raise ConfigError("a run needs at least one method")
    active = methods_for("active")
    unknown = [m for m in methods if m not in active]
    if unknown or len(set(methods)) != len(methods):
        raise ConfigError(f"methods must be distinct names among {active}, got {tuple(methods)}")


class _ActiveConfig(Protocol):
    @property
    def methods(self) -> tuple[Method, ...]: ...

    @property
    def suite(self) -> ActiveSuiteConfig: ...


def resolved_config(config: _ActiveConfig) -> dict[str, Any]:
    """``config`` as written to ``<run>/config.json``: its fields and each method's resolved
    :class:`~obsgraph.agent.loop.AgentConfig`."""
    document = config_to_dict(config)
    document["methods"] = list(config.methods)
    document["method_configs"] = {m: config_to_dict(method_preset(m, config.suite.max_steps)) for m in config.methods}
    return document


# --- geometry of goals ---------------------------------------------------------------------------


def goal_view_points(
    nav: NavGrid,
    boxes_xy: NDArray[np.float64],
    radius_m: float,
    within: Callable[[NDArray[np.float64]], NDArray[np.bool_]] | None = None,
) -> NDArray[np.float64]:
    """The cell centres of ``nav``'s largest connected region within ``radius_m`` of any of the
    ``(M, 4)`` boxes ``(xmin, ymin, xmax, ymax)`` (world metres), ``(N, 2)``, and, when given,
    where ``within`` holds (e.g. inside the object's room, so that no view point lies behind a
    wall); when none is left, the one cell of the region nearest the first box's centre.

    Raises:
        FormatError: ``boxes_xy`` is not a non-empty ``(M, 4)`` array.
    """
    boxes = np.asarray(boxes_xy, dtype=np.float64)
    if boxes.ndim != 2 or boxes.shape[1] != 4 or len(boxes) == 0:
        raise FormatError(f"boxes_xy must be a non-empty (M, 4) array, got shape {boxes.shape}")
    centres = nav.cell_to_world(np.argwhere(nav.largest_component_mask))
    x, y = centres[:, None, 0], centres[:, None, 1]
    dx = np.maximum(np.maximum(boxes[None, :, 0] - x, x - boxes[None, :, 2]), 0.0)
    dy = np.maximum(np.maximum(boxes[None, :, 1] - y, y - boxes[None, :, 3]), 0.0)
    near = (np.hypot(dx, dy) <= radius_m).any(axis=1)
    if within is not None:
        near &= np.asarray(within(centres), dtype=bool)
    if near.any():
        return centres[near]
    centre = (boxes[0, :2] + boxes[0, 2:]) / 2.0
    return nav.snap_to_largest_component(centre)[None, :]


def object_view_points(
    nav: NavGrid, house: House, objects: Sequence[GroundTruthObject], radius_m: float
) -> NDArray[np.float64]:
    """The view points of ``objects`` (:func:`goal_view_points`): for each, the cells within
    ``radius_m`` of its box inside its own room, together, ``(N, 2)`` without repeats."""
    points = [
        goal_view_points(
            nav,
            np.array([[o.bbox_min[0], o.bbox_min[1], o.bbox_max[0], o.bbox_max[1]]]),
            radius_m,
            house.rooms[o.room_index].contains,
        )
        for o in objects
    ]
    return np.unique(np.concatenate(points, axis=0), axis=0)


def nearest_goal_distance_m(
    nav: NavGrid, from_xy: NDArray[np.float64], points_xy: NDArray[np.float64], smooth: bool = False
) -> tuple[float, NDArray[np.float64]]:
    """The geodesic distance from ``from_xy`` to the nearest of ``points_xy`` ``(N, 2)`` and that
    point: grid distances (:meth:`NavGrid.distance_field`, up to ~8 % long), or with ``smooth``
    the smoothed shortest path to the grid-nearest point. ``inf`` when none is reachable."""
    field_m = nav.distance_field(from_xy)
    cells = nav.world_to_cell(points_xy)
    distances = field_m[cells[:, 0], cells[:, 1]]
    nearest = int(np.argmin(distances))
    point = np.asarray(points_xy[nearest], dtype=np.float64)
    if not math.isfinite(float(distances[nearest])):
        return math.inf, point
    return (nav.geodesic_distance(from_xy, point) if smooth else float(distances[nearest])), point


# --- perception and composition ------------------------------------------------------------------


class AgentPerception(Protocol):
    """What :func:`make_agent` needs of a scene's perception (an
    :class:`~obsgraph.bench.embedded_oracle.EmbeddedPerception` is one)."""

    @property
    def detector(self) -> Any:
        """The detector (``detect(observation) -> detections``)."""

    @property
    def room_classifier(self) -> RoomClassifierFn:
        """The graph builder's room classifier callable."""

    @property
    def segmenter(self) -> Any:
        """The view segmenter of the agent."""

    @property
    def visual_answerer(self) -> VisualAnswerer:
        """The offline reasoner's eyes in this scene."""


@dataclass(frozen=True, slots=True, eq=False)
class _AnnotatedPerception:
    detector: OracleDetector
    room_classifier: RoomClassifierFn
    segmenter: Segmenter
    visual_answerer: VisualAnswerer


def annotated_scene_perception(
    labels: Mapping[int, str], config: EmbeddedPerceptionConfig = EmbeddedPerceptionConfig()
) -> AgentPerception:
    """Perception for a scene with instance annotations but no house ground truth (HM3D-Semantics
    in habitat-sim): the oracle detector over ``labels`` (instance id -> category name), the
    MiniLM room classifier over the detected labels, the oracle segmenter without colours, and no
    eyes for the offline reasoner (:class:`~obsgraph.bench.em_eqa.NoVisualAnswerer`).

    Raises:
        ConfigError: ``config.room_classifier`` is ``"oracle"`` (there are no ground-truth rooms).
    """
    if config.room_classifier != "minilm":
        raise ConfigError("annotated scenes have no ground-truth rooms: use the minilm room classifier")
    detector = DETECTORS.create("oracle", labels=labels, **config_to_dict(config.detector))
    classifier = as_room_query_fn(ROOM_CLASSIFIERS.create("minilm", room_types=config.room_types))
    segmenter = SEGMENTERS.create("oracle", labels=labels, **config_to_dict(config.segmenter))
    return _AnnotatedPerception(detector, classifier, segmenter, NoVisualAnswerer())


@contextmanager
def open_habitat_scene(
    scenes: HabitatScenesConfig, scene_id: str, suite: ActiveSuiteConfig
) -> Iterator[tuple[HabitatEnv, AgentPerception]]:
    """The HM3D scene ``scene_id`` (``NNNNN-<hash>``) in habitat-sim with ``suite``'s rig, and its
    :func:`annotated_scene_perception`; the simulator is closed on exit.

    Raises:
        BackendUnavailable: habitat-sim is not installed (the message says how to get it).
        FormatError: the scene's files are missing (named).
    """
    env = ENVIRONMENTS.create(
        "habitat",
        scene_dataset_root=scenes.scenes_root,
        scene_id=scene_id,
        rig=config_to_dict(suite.rig),
        gpu_device_id=scenes.gpu_device_id,
    )
    with env:
        yield env, annotated_scene_perception(env.instance_labels(), suite.perception_config)


@contextmanager
def open_embedded_house(house: House, suite: ActiveSuiteConfig) -> Iterator[EmbeddedEnv]:
    """``house`` in the embedded simulator with ``suite``'s rig and renderer (made by name:
    :data:`~obsgraph.core.registry.ENVIRONMENTS`), closed on exit."""
    with ENVIRONMENTS.create("embedded", house=house, **config_to_dict(suite.env_config)) as env:
        yield env


def make_agent(
    env: Environment,
    method: Method,
    max_steps: int,
    reasoner: Reasoner,
    perception: AgentPerception,
    accounting: Accounting | None = None,
    floor_z_m: float = 0.0,
) -> Agent:
    """An :class:`Agent` of ``method`` for ``env`` with a fresh graph builder: detector, room
    classifier and segmenter from ``perception``, colour-histogram crop embeddings, the object
    layer at :data:`OBJECT_VOXEL_SIZE_M`, frontier pictures rendered by ``env``, its occupancy map
    and frontier views at the floor height ``floor_z_m`` (world z; the embedded floor is 0, an HM3D
    scene's is where its episode starts, as 3D-Mem takes it)."""
    agent_config = method_preset(method, max_steps)
    if floor_z_m != 0.0:
        agent_config = replace(
            agent_config,
            occupancy=replace(agent_config.occupancy, floor_z_m=floor_z_m),
            frontiers=replace(agent_config.frontiers, floor_z_m=floor_z_m),
        )
    builder_config = builder_config_for(method)
    builder = GraphBuilder(
        config_from_dict(
            type(builder_config),
            {"view_selector": builder_config.view_selector, "objects": {"voxel_size_m": OBJECT_VOXEL_SIZE_M}},
        ),
        room_classifier=perception.room_classifier,
        embed_crops=ColorHistogramEmbedder().embed_crops,
    )
    return Agent(
        agent_config,
        reasoner,
        perception.detector,
        builder,
        make_retriever(agent_config, reasoner),
        perception.segmenter,
        render_view=env.render_pose,
        accounting=accounting,
    )


# --- records -------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class EpisodeCost:
    """Reasoner queries, images and ledger calls of a trace.

    Attributes:
        n_queries: reasoner queries.
        n_image_queries: queries that carried images.
        n_images: images over all queries.
        llm_calls: ledger LLM calls (0 offline).
    """

    n_queries: int
    n_image_queries: int
    n_images: int
    llm_calls: int

    @classmethod
    def of(cls, trace: EpisodeTrace) -> EpisodeCost:
        """The cost of ``trace``."""
        queries = [q for s in trace.steps for q in s.queries]
        return cls(
            len(queries), sum(q.n_images > 0 for q in queries), sum(q.n_images for q in queries), trace.ledger_calls
        )


class _Costed(Protocol):
    @property
    def steps(self) -> int: ...

    @property
    def n_queries(self) -> int: ...

    @property
    def n_image_queries(self) -> int: ...

    @property
    def n_images(self) -> int: ...

    @property
    def llm_calls(self) -> int: ...


def cost_rates(results: Sequence[_Costed]) -> tuple[float, float, float]:
    """Images per image-carrying query, reasoner queries per step and ledger calls per step of
    ``results`` (0 where there is nothing to divide by)."""
    steps = sum(r.steps for r in results)
    image_queries = sum(r.n_image_queries for r in results)
    return (
        sum(r.n_images for r in results) / image_queries if image_queries else 0.0,
        sum(r.n_queries for r in results) / steps if steps else 0.0,
        sum(r.llm_calls for r in results) / steps if steps else 0.0,
    )


class RunStore:
    """Per-item JSON records and traces of one run folder on top of :class:`ResultStore`'s
    layout, written and read through it (checksummed; a damaged or edited record runs again).

    Args:
        root: the run folder.
    """

    def __init__(self, root: str | Path) -> None:
        self.results = ResultStore(root)

    def __repr__(self) -> str:
        return f"RunStore({self.results.root})"

    def has(self, method: str, item_id: str) -> bool:
        """Whether a verified record of ``item_id`` under ``method`` is stored."""
        return self.results.has(method, item_id)

    def write(self, method: str, item_id: str, record: object) -> Path:
        """Store the dataclass ``record`` of ``item_id`` under ``method``."""
        return self.results.write_record(method, item_id, config_to_dict(record))

    def write_trace(self, method: str, item_id: str, trace: EpisodeTrace) -> Path:
        """Write an episode's trace beside its record, as ``<method>/traces/<item_id>.json``."""
        path = self.results.path_of(method, item_id).parent / "traces" / f"{item_id}.json"
        atomic_write_text(path, trace.to_json())
        return path

    def read_all(self, method: str, cls: type) -> tuple[Any, ...]:
        """Every verified record under ``method`` as ``cls`` (a record dataclass)."""

        def parse(data: dict[str, Any]) -> Any:
            try:
                return config_from_dict(cls, data)
            except ConfigError as exc:
                raise FormatError(f"malformed {cls.__name__}: {exc}") from exc

        return self.results.read_records(method, parse)


def write_active_summary(root: str | Path, summaries: Sequence[object], table: str) -> tuple[Path, Path]:
    """Write ``summary.json`` (the dataclass ``summaries``) and ``summary.md`` (the table in a
    code block) into ``root``."""
    folder = Path(root)
    json_path, md_path = folder / "summary.json", folder / "summary.md"
    atomic_write_text(json_path, json.dumps({"methods": [config_to_dict(s) for s in summaries]}, indent=1))
    atomic_write_text(md_path, f"```\n{table}\n```\n")
    return json_path, md_path


# --- the shared runner ---------------------------------------------------------------------------


class ActiveRunner(ABC):
    """What the A-EQA and GOAT runners share: the run folder, the reasoner factory and ledger,
    the scenes, and a resumable, locked run over them (scenes in parallel where ``workers``
    says, :mod:`obsgraph.bench.parallel`).

    Subclasses give the progress bar's words (:attr:`progress_desc`, :attr:`progress_unit`), the
    Habitat scenes (:meth:`_habitat_scenes`), how many items a scene has left
    (:meth:`_pending_count`, None when only running it tells), :meth:`run_house` and
    :meth:`results`.

    Args:
        config: the run (an :class:`~obsgraph.bench.aeqa.AEQAConfig` or
            :class:`~obsgraph.bench.goat.GOATConfig`).
        out: the run folder.
        make_reasoner: builds a scene's reasoner from its visual answerer.
        ledger: the LLM ledger when the reasoner calls an LLM.
    """

    progress_desc = "run"
    progress_unit = "item"

    def __init__(
        self,
        config: Any,
        out: str | Path,
        make_reasoner: Callable[[VisualAnswerer], Reasoner],
        ledger: Accounting | None = None,
    ) -> None:
        self.config = config
        self.store = RunStore(out)
        self._make_reasoner = make_reasoner
        self._ledger = ledger

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.store.results.root}, methods={list(self.config.methods)})"

    def scenes(self) -> tuple[str, ...]:
        """The run's scenes in run order: the house seeds, or the Habitat suite's HM3D scenes."""
        if self.config.habitat is None:
            return tuple(str(seed) for seed in self.config.suite.house_seeds)
        return self._habitat_scenes()

    def config_document(self) -> dict[str, Any]:
        """What ``<run>/config.json`` holds (:func:`resolved_config`)."""
        return resolved_config(self.config)

    def run(self, workers: Workers = Workers(), rebuild: Callable[[], Any] | None = None) -> int:
        """Run every item not stored yet; returns how many ran now (the folder is claimed while
        it runs: :meth:`~obsgraph.bench.results.ResultStore.lock`). Scenes run where ``workers``
        says, a parallel run on the runners ``rebuild`` makes (:mod:`obsgraph.bench.parallel`);
        scenes known to have nothing left are skipped."""
        with self.store.results.lock():
            self.store.results.write_config(self.config_document())
            left = [(scene, self._pending_count(scene)) for scene in self.scenes()]
            todo = [(scene, n) for scene, n in left if n is None or n > 0]
            total = None if any(n is None for _, n in todo) else sum(n for _, n in todo if n is not None)
            with tqdm(
                total=total, desc=self.progress_desc, unit=self.progress_unit, disable=not self.config.progress
            ) as bar:
                return run_houses([scene for scene, _ in todo], self, workers, rebuild, bar)

    @abstractmethod
    def run_house(self, house: str, bar: tqdm | None = None) -> int:
        """Run what scene ``house`` has left (the folder must be claimed by this run); returns
        how many items ran."""

    @abstractmethod
    def _habitat_scenes(self) -> tuple[str, ...]:
        """The Habitat suite's HM3D scenes, in run order."""

    def _pending_count(self, scene: str) -> int | None:
        return None
