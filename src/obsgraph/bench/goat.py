"""GOAT: find a sequence of goals (a category, a description, an image), for every agent method.

The runner takes any :class:`~obsgraph.envs.Environment` (:mod:`obsgraph.bench.active`): the
embedded suite's generated houses, or HM3D scenes in habitat-sim for GOAT-Bench.

**Embedded suite** (``habitat`` None). One episode per house of ``subtasks_per_episode``
subtasks, kinds cycling object → description → image, each on an object of another category,
drawn with ``(goal_seed, house seed)`` from objects at least ``min_goal_size_m`` across:

- *object*: the category (``"sofa"``); any instance of it is a goal;
- *description*: ``"the red lamp in the bedroom"`` from the ground truth, only for an object that
  no other object of its category, colour and room matches; that object is the goal;
- *image*: a goal view rendered with :meth:`~obsgraph.envs.embedded.env.EmbeddedEnv.render_view`
  from a view point of the object, facing its centre, kept when the object covers at least
  :data:`MIN_GOAL_IMAGE_FRACTION` of the image (task kind ``goat_image`` with ``goal_image``).

The episode starts at the env's default start. *View points* of a goal:
:func:`~obsgraph.bench.active.object_view_points` with ``view_radius_m`` (1 m): cells that
close to the goal's box inside its room (none behind a wall); distances are grid geodesics on
the house's nav grid.

**Habitat suite** (``habitat`` set; ``obsgraph bench goat --suite goat-val-unseen --env
habitat``). The episodes are GOAT-Bench's (:func:`~obsgraph.bench.datasets.load_goat_episodes`
of ``<data>/goat-bench/val_unseen/content``; ``split_index`` 0, the default, is 3D-Mem's "1/10"
subset: each scene's first episode), from their start poses. Goals, view points and
descriptions are the dataset's; an image goal is rendered as 3D-Mem renders it, with the rig's
camera at the first view point of the goal instance facing its view heading (not with the
dataset's own goal camera). Distances are habitat-sim's navmesh geodesics, looked up at the
agent's floor (goals on another floor are out of reach of this measure).

**Both.** The memory (graph, occupancy, frontiers) is kept across subtasks
(:meth:`~obsgraph.agent.loop.Agent.next_task`), each subtask starting where the previous ended.
Success is a final geodesic distance to the nearest view point of any goal instance below
``success_distance_m`` (1 m, 3D-Mem's protocol; GOAT-Bench's official threshold is 0.25 m:
:data:`OFFICIAL_SUCCESS_DISTANCE_M`, which the command line reports beside it for Habitat runs);
SPL uses ``l`` = the geodesic from the subtask's start to the nearest view point
(:func:`~obsgraph.bench.metrics.aggregate_goat`). Offline, the reasoner's eyes for searches are
:class:`GoalOracleAnswerer`: it knows each subtask's goal instances by the task text and names the
graph object whose crop shows one (HM3D's instance ids are the suffix of GOAT's ``object_id``).
Results are stored subtask by subtask; since memory carries over, an episode missing any subtask
is run again from its start.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from obsgraph.agent.loop import METHODS, Agent, Method
from obsgraph.bench.active import (
    BUDGET_STOP,
    ActiveRunner,
    ActiveSuiteConfig,
    AgentPerception,
    EpisodeCost,
    HabitatScenesConfig,
    check_methods,
    cost_rates,
    make_agent,
    nearest_goal_distance_m,
    object_view_points,
    open_embedded_house,
    open_habitat_scene,
)
from obsgraph.bench.datasets import GOATEpisode, GOATKind, load_goat_episodes
from obsgraph.bench.em_eqa import ReasonerFactory
from obsgraph.bench.embedded_oracle import embedded_perception
from obsgraph.bench.episode import EpisodeResult, continue_episode
from obsgraph.bench.metrics import (
    GOATMetricsConfig,
    PairedComparison,
    SubtaskOutcome,
    aggregate_goat,
    goat_spl,
    goat_success,
)
from obsgraph.bench.results import aligned_table, format_vs_reference, paired_against_reference, scores_by_id
from obsgraph.core.checks import check_int, check_real
from obsgraph.core.errors import ConfigError, FormatError, NodeNotFound
from obsgraph.core.geometry import Pose, camera_pose_from_yaw_pitch
from obsgraph.envs.base import Environment
from obsgraph.envs.embedded.env import EmbeddedEnv
from obsgraph.envs.embedded.house import GroundTruthObject, House, generate_house
from obsgraph.reasoning.llm import Accounting
from obsgraph.reasoning.reasoner import Evidence, Reasoner, Task, TaskKind, VisualAnswer, VisualAnswerer, normalise_id

__all__ = [
    "GOAT_CONTENT_DIR",
    "MIN_GOAL_IMAGE_FRACTION",
    "OFFICIAL_SUCCESS_DISTANCE_M",
    "GOATConfig",
    "GOATEpisodeSpec",
    "GOATMethodSummary",
    "GOATRunner",
    "GOATSubtaskResult",
    "GOATSubtaskSpec",
    "GoalOracleAnswerer",
    "format_goat_table",
    "goat_episode",
    "habitat_goat_episode",
    "summarise_goat",
]

#: The share of a goal image the goal object must cover (embedded image goals).
MIN_GOAL_IMAGE_FRACTION = 0.05
#: GOAT-Bench's own success threshold (metres); 3D-Mem, and our default, use 1 m.
OFFICIAL_SUCCESS_DISTANCE_M = 0.25
#: Where GOAT-Bench's val_unseen episodes are under a Habitat run's data folder.
GOAT_CONTENT_DIR = "goat-bench/val_unseen/content"
#: Goal-view candidates tried per image goal.
_GOAL_VIEW_TRIES = 8
#: A crop shows a goal when the goal covers at least this share of its object pixels (those not
#: of walls, floors and other background; a best crop is padded, so around a small object the
#: wall behind it can fill most of the crop) and this many pixels.
_CROP_GOAL_FRACTION = 0.25
_CROP_GOAL_PIXELS = 12
#: HM3D category names of instances that are not objects (the goal oracle's background).
_HM3D_BACKGROUND = frozenset({"wall", "floor", "ceiling", "door frame", "window frame", "unknown"})

_GOAT_TASK_KIND: dict[str, TaskKind] = {
    "object": "goat_object",
    "description": "goat_description",
    "image": "goat_image",
}
_GOAT_CYCLE: tuple[GOATKind, ...] = ("object", "description", "image")


# --- configuration -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class GOATConfig:
    """A GOAT run (written resolved to ``<run>/config.json``).

    Attributes:
        methods: agent methods, in table order.
        suite: houses, rig and budget (``max_steps`` per subtask).
        subtasks_per_episode: subtasks of each house's episode (fewer when the house offers fewer).
        goal_seed: seed of the goal draws.
        view_radius_m: view points lie within this distance of a goal object's box.
        success_distance_m: a subtask succeeds below this distance to a view point.
        min_goal_size_m: goal objects are at least this wide or deep.
        reasoner: a description of the reasoner.
        progress: show a progress bar.
        habitat: the HM3D scenes and benchmark files of a Habitat run; None: the embedded suite.
        split_index: a Habitat run's episodes: only the episode at this position of each scene's
            list (0: 3D-Mem's "1/10" subset, 36 episodes of val_unseen, what the command line
            runs by default), or None for all 360.
    """

    methods: tuple[Method, ...] = tuple(METHODS)
    suite: ActiveSuiteConfig = field(default_factory=ActiveSuiteConfig)
    subtasks_per_episode: int = 3
    goal_seed: int = 0
    view_radius_m: float = 1.0
    success_distance_m: float = 1.0
    min_goal_size_m: float = 0.3
    reasoner: str = "offline"
    progress: bool = True
    habitat: HabitatScenesConfig | None = None
    split_index: int | None = None

    def __post_init__(self) -> None:
        check_methods(self.methods)
        check_int("GOATConfig", "split_index", self.split_index, at_least=0, or_none=True)
        check_int("GOATConfig", "subtasks_per_episode", self.subtasks_per_episode, at_least=1)
        check_int("GOATConfig", "goal_seed", self.goal_seed, at_least=0)
        for name in ("view_radius_m", "min_goal_size_m"):
            check_real("GOATConfig", name, getattr(self, name), low=0, low_open=True)
        GOATMetricsConfig(self.success_distance_m)


# --- episodes ------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, eq=False)
class GOATSubtaskSpec:
    """One GOAT subtask.

    Attributes:
        index: its position in the episode.
        kind: ``"object"``, ``"description"`` or ``"image"``.
        text: the task text (category, description, or what to find in the goal image).
        goal_instance_ids: the instances that count as found.
        view_points_xy: ``(N, 2)`` view points of those instances (world metres).
        goal_image: ``(H, W, 3)`` uint8 goal view (image subtasks), else None.
    """

    index: int
    kind: GOATKind
    text: str
    goal_instance_ids: tuple[int, ...]
    view_points_xy: NDArray[np.float64]
    goal_image: NDArray[np.uint8] | None = None

    @property
    def task(self) -> Task:
        """The agent's task."""
        return Task(_GOAT_TASK_KIND[self.kind], self.text, self.goal_image)


@dataclass(frozen=True, slots=True, eq=False)
class GOATEpisodeSpec:
    """A GOAT episode: its subtasks in order and where it starts.

    Attributes:
        scene: the house seed or the HM3D scene.
        episode_id: the house seed (embedded) or GOAT-Bench's episode id.
        subtasks: the subtasks, in order.
        start_pose: the start base pose; None: the environment's default start.
        id_prefix: the subtask ids' prefix (``"<house seed>"`` embedded, ``"<scene>-e<episode>"``).
    """

    scene: str
    episode_id: int
    subtasks: tuple[GOATSubtaskSpec, ...]
    start_pose: Pose | None = None
    id_prefix: str = ""

    def subtask_id(self, index: int) -> str:
        """The id of subtask ``index``: ``"<prefix>-s<index>"``."""
        return f"{self.id_prefix or self.scene}-s{index}"


def _goal_image(
    env: EmbeddedEnv, target: GroundTruthObject, points: NDArray[np.float64], rng: np.random.Generator
) -> NDArray[np.uint8] | None:
    centre = (np.asarray(target.bbox_min) + np.asarray(target.bbox_max)) / 2.0
    height_m = env.config.rig.height_m
    for index in rng.permutation(len(points))[:_GOAL_VIEW_TRIES]:
        xy = points[index]
        offset = centre[:2] - xy
        tilt_deg = math.degrees(math.atan2(centre[2] - height_m, max(float(np.hypot(*offset)), 1e-3)))
        view = env.render_view(xy, math.atan2(offset[1], offset[0]), float(np.clip(tilt_deg, -80.0, 80.0)))
        covered = 0.0 if view.instance_ids is None else float(np.mean(view.instance_ids == target.instance_id))
        if covered >= MIN_GOAL_IMAGE_FRACTION:
            return view.rgb
    return None


def goat_episode(house: House, env: EmbeddedEnv, config: GOATConfig) -> GOATEpisodeSpec:
    """The GOAT episode of ``house`` (module doc); goal images are rendered with ``env`` (reset
    the env afterwards). Deterministic in ``(goal_seed, house seed)``."""
    objects = house.ground_truth().objects
    rng = np.random.default_rng((config.goal_seed, house.seed))
    sizes = np.array([max(o.bbox_max[0] - o.bbox_min[0], o.bbox_max[1] - o.bbox_min[1]) for o in objects])
    eligible = [objects[i] for i in rng.permutation(len(objects)) if sizes[i] >= config.min_goal_size_m]
    used: set[str] = set()
    subtasks: list[GOATSubtaskSpec] = []
    for slot in range(config.subtasks_per_episode):
        kind = _GOAT_CYCLE[slot % len(_GOAT_CYCLE)]
        for target in eligible:
            if target.category in used:
                continue
            spec = _subtask(len(subtasks), kind, target, objects, env, config, rng)
            if spec is not None:
                subtasks.append(spec)
                used.add(target.category)
                break
    return GOATEpisodeSpec(str(house.seed), house.seed, tuple(subtasks))


def _subtask(
    index: int,
    kind: GOATKind,
    target: GroundTruthObject,
    objects: Sequence[GroundTruthObject],
    env: EmbeddedEnv,
    config: GOATConfig,
    rng: np.random.Generator,
) -> GOATSubtaskSpec | None:
    if kind == "object":
        goals = [o for o in objects if o.category == target.category]
        points = object_view_points(env.nav, env.house, goals, config.view_radius_m)
        return GOATSubtaskSpec(index, kind, target.category, tuple(o.instance_id for o in goals), points)
    points = object_view_points(env.nav, env.house, [target], config.view_radius_m)
    if kind == "description":
        twins = [
            o
            for o in objects
            if (o.category, o.colour, o.room_index) == (target.category, target.colour, target.room_index)
        ]
        if len(twins) > 1:
            return None
        text = f"the {target.colour} {target.category} in the {target.room_name}"
        return GOATSubtaskSpec(index, kind, text, (target.instance_id,), points)
    image = _goal_image(env, target, points, rng)
    if image is None:
        return None
    text = f"the object at the centre of goal image {index + 1}"
    return GOATSubtaskSpec(index, kind, text, (target.instance_id,), points, image)


def _instance_id(object_id: str) -> int:
    """The HM3D instance id of a GOAT-Bench ``object_id`` (``"<category>_<id>"``)."""
    suffix = object_id.rsplit("_", 1)[-1]
    if not suffix.isdigit():
        raise FormatError(f"GOAT object_id {object_id!r} does not end in an HM3D instance id")
    return int(suffix)


def habitat_goat_episode(episode: GOATEpisode, env: Environment, tilt_deg: float, height_m: float) -> GOATEpisodeSpec:
    """A GOAT-Bench episode as the runner's spec (module doc): object subtasks name the category,
    description subtasks give the dataset's description, image subtasks a goal image that ``env``
    renders, as 3D-Mem does, with the rig's camera (``height_m`` above the floor, ``tilt_deg``) at
    the goal instance's first view point and heading."""
    subtasks = []
    for index, subtask in enumerate(episode.subtasks):
        goals = tuple(_instance_id(g.object_id) for g in subtask.goals)
        points = np.ascontiguousarray(subtask.view_positions[:, :2])
        image = None
        if subtask.kind == "object":
            text = subtask.category
        elif subtask.kind == "description":
            text = subtask.description or subtask.category
        else:
            first = subtask.goals[0]
            where = np.asarray(first.view_positions[0], dtype=np.float64) + np.array([0.0, 0.0, height_m])
            pose = camera_pose_from_yaw_pitch(where, float(first.view_yaws[0]), math.radians(tilt_deg))
            image = env.render_pose(pose).rgb
            text = f"the object at the centre of goal image {index + 1}"
        subtasks.append(GOATSubtaskSpec(index, subtask.kind, text, goals, points, image))
    return GOATEpisodeSpec(
        episode.scene_id,
        episode.episode_id,
        tuple(subtasks),
        episode.start_pose,
        f"{episode.scene_id}-e{episode.episode_id}",
    )


# --- the goal oracle -----------------------------------------------------------------------------


class GoalOracleAnswerer:
    """The offline reasoner's eyes for GOAT: for a search task it names the first evidence
    object whose crop shows one of the task's goal instances (at least 25 % of the crop's object
    pixels, those not of ``background`` instances, and 12 pixels), with confidence 1; other tasks, and
    what a picture shows (:meth:`describe_image`), go to ``fallback`` (or cannot be told). Asked
    what an image goal shows, it gives the category of the instance at the goal image's centre
    (the goal; the oracle reads the category of an instance visible in an image it is given).

    Args:
        goals: the goal instance ids by task text.
        fallback: the scene's visual answerer (question tasks, pictures), or None.
        goal_words: for image goals, the category of the object the goal image centres on, by
            task text.
        background: the instance ids of walls, floors, ceilings and other non-objects.
    """

    def __init__(
        self,
        goals: Mapping[str, Sequence[int]],
        fallback: VisualAnswerer | None = None,
        goal_words: Mapping[str, str] | None = None,
        background: Sequence[int] = (),
    ) -> None:
        self._background = np.array(sorted(set(background)), dtype=np.int64)
        self._goals = {text: frozenset(ids) for text, ids in goals.items()}
        self._fallback = fallback
        self._goal_words = dict(goal_words or {})

    def describe_goal(self, task: Task) -> str | None:
        """The category the goal image of ``task`` centres on, or None (no goal image, unknown)."""
        return self._goal_words.get(task.text) if task.goal_image is not None else None

    def describe_image(self, image: NDArray[np.uint8], instance_ids: NDArray[np.int32] | None) -> tuple[str, ...]:
        """What ``fallback`` recognises in ``image`` (empty without a fallback)."""
        return () if self._fallback is None else self._fallback.describe_image(image, instance_ids)

    def __repr__(self) -> str:
        return f"GoalOracleAnswerer({len(self._goals)} goals)"

    def answer(self, task: Task, evidence: Evidence) -> VisualAnswer:
        """The goal object's id (search) or the fallback's answer."""
        if not task.is_search:
            if self._fallback is None:
                return VisualAnswer(None, 0.0, "this oracle answers searches only")
            return self._fallback.answer(task, evidence)
        goals = self._goals.get(task.text)
        if goals is None:
            raise ConfigError(f"the goal oracle was not given the goal {task.text!r}")
        wanted = np.array(sorted(goals))
        for obj in evidence.objects:
            if obj.crop_instance_ids is None:
                continue
            ids = obj.crop_instance_ids
            shown = int(np.isin(ids, wanted).sum())
            objects = int(np.count_nonzero(~np.isin(ids, self._background) & (ids != 0)))
            if shown >= _CROP_GOAL_PIXELS and shown >= _CROP_GOAL_FRACTION * objects:
                view = next((v.view_id for v in evidence.views if obj.object_id in v.object_ids), None)
                return VisualAnswer(obj.object_id, 1.0, f"the crop of {obj.object_id} shows the goal", view_id=view)
        return VisualAnswer(None, 0.0, "no crop in the evidence shows the goal")


# --- the runner ----------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class GOATSubtaskResult:
    """One GOAT subtask under one method.

    Attributes:
        subtask_id: ``"<house seed>-s<index>"`` or ``"<scene>-e<episode>-s<index>"``.
        method: the agent method.
        scene: the house seed or HM3D scene.
        episode_id: the episode (the house seed, or GOAT-Bench's id).
        subtask_index: its position in the episode.
        kind: ``"object"``, ``"description"`` or ``"image"``.
        goal_text: the task text.
        goal_instance_ids: the goal instances.
        answer: the object id the agent stopped on, or None.
        found_instance_id: that object's ground-truth instance, or None.
        final_xy: where the agent ended (world metres).
        final_distance_m: grid geodesic to the nearest view point (``inf``: unreachable).
        shortest_path_length_m: ``l`` (metres).
        agent_path_length_m: ``p``, metres walked in the subtask.
        success: final distance below the threshold.
        spl: ``success · l / max(l, p)``.
        steps: agent steps.
        stopped_by: why the subtask ended, or None.
        move_failures: moves the environment refused.
        agent_error: the error that ended the episode inside the agent, or None.
        n_queries: reasoner queries.
        n_image_queries: queries that carried images.
        n_images: images over all queries.
        llm_calls: ledger LLM calls.
        latency_s: wall-clock seconds of the subtask.
    """

    subtask_id: str
    method: str
    scene: str
    episode_id: int
    subtask_index: int
    kind: GOATKind
    goal_text: str
    goal_instance_ids: tuple[int, ...]
    answer: str | None
    found_instance_id: int | None
    final_xy: tuple[float, float]
    final_distance_m: float
    shortest_path_length_m: float
    agent_path_length_m: float
    success: bool
    spl: float
    steps: int
    stopped_by: str | None
    move_failures: int
    agent_error: str | None
    n_queries: int
    n_image_queries: int
    n_images: int
    llm_calls: int
    latency_s: float

    def outcome(self) -> SubtaskOutcome:
        """The metrics record."""
        return SubtaskOutcome(
            self.scene,
            self.episode_id,
            self.subtask_index,
            self.kind,
            self.final_distance_m,
            self.shortest_path_length_m,
            self.agent_path_length_m,
        )


@dataclass(frozen=True, slots=True, eq=False)
class _Scene:
    """A scene opened for a runner: its environment, perception, episodes and goal distances."""

    env: Environment
    perception: AgentPerception
    episodes: tuple[GOATEpisodeSpec, ...]
    background: tuple[int, ...]
    category: Mapping[int, str]
    #: ``(from_xy, points_xy, smooth) -> metres`` to the nearest of the points.
    distance_m: Callable[[NDArray[np.float64], NDArray[np.float64], bool], float]


class GOATRunner(ActiveRunner):
    """Runs a :class:`GOATConfig` into a run folder, resumably by episode (module doc). A
    scene's subtasks are known only once it is opened (goal images are rendered), so the
    progress bar counts without a total.

    Args:
        config: the run.
        out: the run folder.
        make_reasoner: builds a scene's reasoner from its visual answerer.
        ledger: the LLM ledger when the reasoner calls an LLM.
    """

    progress_desc = "goat"
    progress_unit = "subtask"

    def __init__(
        self, config: GOATConfig, out: str | Path, make_reasoner: ReasonerFactory, ledger: Accounting | None = None
    ) -> None:
        super().__init__(config, out, make_reasoner, ledger)
        self.config: GOATConfig = config
        self._metrics = GOATMetricsConfig(config.success_distance_m)
        self._habitat: dict[str, tuple[GOATEpisode, ...]] | None = None

    def _habitat_scenes(self) -> tuple[str, ...]:
        """The HM3D scenes, sorted by name."""
        return tuple(self._habitat_episodes())

    def run_house(self, house: str, bar: tqdm | None = None) -> int:
        """Run the episodes of scene ``house`` (a house seed or an HM3D scene) for every method
        with a subtask not stored yet (the folder must be claimed by this run); returns the
        subtasks run."""
        done = 0
        with self._open(house) as scene:
            todo = [
                (
                    episode,
                    [
                        m
                        for m in self.config.methods
                        if not all(self.store.has(m, episode.subtask_id(s.index)) for s in episode.subtasks)
                    ],
                )
                for episode in scene.episodes
                if episode.subtasks
            ]
            todo = [(episode, methods) for episode, methods in todo if methods]
            if not todo:
                return 0
            subtasks = [s for episode, _ in todo for s in episode.subtasks]
            reasoner = self._make_reasoner(
                GoalOracleAnswerer(
                    {s.text: s.goal_instance_ids for s in subtasks},
                    scene.perception.visual_answerer,
                    goal_words={
                        s.text: scene.category.get(s.goal_instance_ids[0], "object")
                        for s in subtasks
                        if s.kind == "image"
                    },
                    background=scene.background,
                )
            )
            for episode, methods in todo:
                for method in methods:
                    for result in self._episode(scene, reasoner, episode, method):
                        self.store.write(method, result.subtask_id, result)
                        done += 1
                        if bar is not None:
                            bar.update(1)
        return done

    def results(self) -> dict[str, tuple[GOATSubtaskResult, ...]]:
        """The stored results by method, in table order."""
        return {m: self.store.read_all(m, GOATSubtaskResult) for m in self.config.methods}

    def _habitat_episodes(self) -> dict[str, tuple[GOATEpisode, ...]]:
        if self._habitat is None:
            habitat = self.config.habitat
            assert habitat is not None
            wanted = {name.rsplit("-", 1)[-1] for name in habitat.scenes} or None
            episodes = load_goat_episodes(Path(habitat.data_root) / GOAT_CONTENT_DIR, wanted, self.config.split_index)
            by_scene: dict[str, list[GOATEpisode]] = {}
            for episode in episodes[: habitat.max_episodes]:
                by_scene.setdefault(episode.scene_id, []).append(episode)
            self._habitat = {scene: tuple(found) for scene, found in by_scene.items()}
        return self._habitat

    @contextmanager
    def _open(self, scene: str) -> Iterator[_Scene]:
        suite = self.config.suite
        if self.config.habitat is not None:
            with open_habitat_scene(self.config.habitat, scene, suite) as (habitat_env, perception):
                labels = habitat_env.instance_labels()
                rig = suite.rig
                episodes = tuple(
                    habitat_goat_episode(e, habitat_env, rig.tilt_deg, rig.height_m)
                    for e in self._habitat_episodes()[scene]
                )

                def geodesic(from_xy: NDArray[np.float64], points: NDArray[np.float64], smooth: bool) -> float:
                    return min((habitat_env.geodesic_distance(from_xy, p) for p in points), default=math.inf)

                yield _Scene(
                    habitat_env,
                    perception,
                    episodes,
                    tuple(i for i, name in labels.items() if name.lower() in _HM3D_BACKGROUND),
                    labels,
                    geodesic,
                )
            return
        house = generate_house(int(scene), suite.house_config)
        with open_embedded_house(house, suite) as env:
            episode = goat_episode(house, env, self.config)
            table = house.ground_truth()

            def on_grid(from_xy: NDArray[np.float64], points: NDArray[np.float64], smooth: bool) -> float:
                return nearest_goal_distance_m(env.nav, from_xy, points, smooth=smooth)[0]

            yield _Scene(
                env,
                embedded_perception(house, (), suite.perception_config),
                (episode,),
                tuple(b.instance_id for b in table.background),
                {o.instance_id: o.category for o in table.objects},
                on_grid,
            )

    def _episode(
        self, scene: _Scene, reasoner: Reasoner, episode: GOATEpisodeSpec, method: Method
    ) -> Iterator[GOATSubtaskResult]:
        budget = self.config.suite.max_steps
        env = scene.env
        frames = env.reset(episode.start_pose)
        agent = make_agent(
            env,
            method,
            budget,
            reasoner,
            scene.perception,
            self._ledger,
            floor_z_m=float(env.agent_pose.translation[2]),
        )
        for spec in episode.subtasks:
            started = time.perf_counter()
            if spec.index == 0:
                agent.reset(spec.task, env.scene_bounds_xy, budget)
            else:
                agent.next_task(spec.task, budget)
                frames = ()
            start_xy = np.asarray(env.agent_pose.translation[:2], dtype=np.float64)
            outcome = continue_episode(env, agent, frames, budget)
            self.store.write_trace(method, episode.subtask_id(spec.index), outcome.trace)
            yield self._result(scene, agent, episode, spec, method, start_xy, outcome, time.perf_counter() - started)

    def _result(
        self,
        scene: _Scene,
        agent: Agent,
        episode: GOATEpisodeSpec,
        spec: GOATSubtaskSpec,
        method: Method,
        start_xy: NDArray[np.float64],
        outcome: EpisodeResult,
        latency_s: float,
    ) -> GOATSubtaskResult:
        final_xy = np.asarray(scene.env.agent_pose.translation[:2], dtype=np.float64)
        final_m = scene.distance_m(final_xy, spec.view_points_xy, False)
        shortest_m = scene.distance_m(start_xy, spec.view_points_xy, True)
        shortest_m = shortest_m if math.isfinite(shortest_m) else 0.0
        answer = outcome.trace.answer
        found = _instance_of(agent, answer)
        metrics = SubtaskOutcome(
            episode.scene, episode.episode_id, spec.index, spec.kind, final_m, shortest_m, outcome.path_length_m
        )
        cost = EpisodeCost.of(outcome.trace)
        return GOATSubtaskResult(
            subtask_id=episode.subtask_id(spec.index),
            method=method,
            scene=episode.scene,
            episode_id=episode.episode_id,
            subtask_index=spec.index,
            kind=spec.kind,
            goal_text=spec.text,
            goal_instance_ids=spec.goal_instance_ids,
            answer=answer,
            found_instance_id=found,
            final_xy=(float(final_xy[0]), float(final_xy[1])),
            final_distance_m=final_m,
            shortest_path_length_m=shortest_m,
            agent_path_length_m=outcome.path_length_m,
            success=goat_success(metrics, self._metrics),
            spl=goat_spl(metrics, self._metrics),
            steps=outcome.steps,
            stopped_by=outcome.trace.stopped_by,
            move_failures=len(outcome.move_failures),
            agent_error=outcome.agent_error,
            n_queries=cost.n_queries,
            n_image_queries=cost.n_image_queries,
            n_images=cost.n_images,
            llm_calls=cost.llm_calls,
            latency_s=latency_s,
        )


def _instance_of(agent: Agent, answer: str | None) -> int | None:
    """The ground-truth instance of the graph object ``answer`` names, or None."""
    if not answer:
        return None
    try:
        node = agent.graph.get_object(normalise_id(answer))
    except (NodeNotFound, FormatError):
        return None
    return node.instance_votes[0].instance_id if node.instance_votes else None


# --- summaries -----------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class GOATMethodSummary:
    """A method's GOAT results (percent).

    Attributes:
        method: the method.
        n_subtasks: subtasks.
        n_episodes: episodes.
        success_pct: mean success.
        spl_pct: mean SPL.
        success_pct_by_kind: ``(kind, success)`` per subtask kind present.
        spl_pct_by_kind: ``(kind, SPL)`` per subtask kind present.
        steps_per_subtask: mean agent steps.
        path_length_m_per_subtask: mean metres walked.
        images_per_vlm_query: images over the queries that carried any.
        queries_per_step: reasoner queries per agent step.
        llm_calls_per_step: ledger LLM calls per agent step.
        budget_outs: subtasks that ended because the step budget ran out (``stopped_by == "budget"``).
        seconds_per_subtask: mean wall-clock seconds of a subtask (the whole agent loop, the
            reasoner's time included).
        vs_reference: the per-subtask paired comparison of success (100 or 0) with
            :data:`~obsgraph.bench.results.REFERENCE_METHOD` on the subtasks both ran
            (:func:`~obsgraph.bench.metrics.paired_comparison`); None for the reference itself, or
            when the reference has no results or none of the same subtasks.
    """

    method: str
    n_subtasks: int
    n_episodes: int
    success_pct: float
    spl_pct: float
    success_pct_by_kind: tuple[tuple[str, float], ...]
    spl_pct_by_kind: tuple[tuple[str, float], ...]
    steps_per_subtask: float
    path_length_m_per_subtask: float
    images_per_vlm_query: float
    queries_per_step: float
    llm_calls_per_step: float
    budget_outs: int
    seconds_per_subtask: float
    vs_reference: PairedComparison | None = None


def summarise_goat(
    results_by_method: Mapping[str, Sequence[GOATSubtaskResult]],
    config: GOATMetricsConfig | None = None,
    *,
    seed: int = 0,
) -> tuple[GOATMethodSummary, ...]:
    """One summary per method with results, in the mapping's order.

    ``seed`` seeds the bootstrap of the paired comparison with
    :data:`~obsgraph.bench.results.REFERENCE_METHOD` (``vs_reference``, paired on ``subtask_id``,
    per-subtask success 100 or 0).

    Raises:
        FormatError: a subtask twice among one method's results.
    """
    success = {
        method: scores_by_id(
            ((r.subtask_id, 100.0 if r.success else 0.0) for r in results), f"subtask id under {method}"
        )
        for method, results in results_by_method.items()
    }
    summaries = []
    for method, results in results_by_method.items():
        if not results:
            continue
        metrics = aggregate_goat([r.outcome() for r in results], config)
        images, queries, calls = cost_rates(results)
        summaries.append(
            GOATMethodSummary(
                method,
                metrics.count,
                len(metrics.per_episode),
                metrics.success_rate_pct,
                metrics.spl_pct,
                tuple((k.name, k.success_rate_pct) for k in metrics.per_kind),
                tuple((k.name, k.spl_pct) for k in metrics.per_kind),
                float(np.mean([r.steps for r in results])),
                float(np.mean([r.agent_path_length_m for r in results])),
                images,
                queries,
                calls,
                budget_outs=sum(r.stopped_by == BUDGET_STOP for r in results),
                seconds_per_subtask=float(np.mean([r.latency_s for r in results])),
                vs_reference=paired_against_reference(method, success, seed=seed),
            )
        )
    return tuple(summaries)


def format_goat_table(summaries: Sequence[GOATMethodSummary]) -> str:
    """The GOAT summaries as an aligned plain-text table (success / SPL in percent, per kind).

    ``vs ObsGraph`` is the success comparison ``W/L +Δ [lo, hi]``
    (:func:`~obsgraph.bench.results.format_vs_reference`), ``budget-outs`` the subtasks that ran
    out of steps.
    """
    if not summaries:
        return "no results"
    kinds = [k for k in _GOAT_CYCLE if any(k == name for s in summaries for name, _ in s.success_pct_by_kind)]
    header = [
        "method",
        "n",
        "success",
        "SPL",
        "vs ObsGraph",
        *[f"{k} S/SPL" for k in kinds],
        "budget-outs",
        "steps",
        "path m",
        "img/VLM q",
        "queries/step",
        "calls/step",
        "s/subtask",
    ]
    rows = []
    for s in summaries:
        success, spl = dict(s.success_pct_by_kind), dict(s.spl_pct_by_kind)
        per_kind = [f"{success[k]:.0f}/{spl[k]:.0f}" if k in success else "-" for k in kinds]
        rows.append(
            [
                s.method,
                str(s.n_subtasks),
                f"{s.success_pct:.1f}",
                f"{s.spl_pct:.1f}",
                format_vs_reference(s.vs_reference),
                *per_kind,
                str(s.budget_outs),
                f"{s.steps_per_subtask:.1f}",
                f"{s.path_length_m_per_subtask:.1f}",
                f"{s.images_per_vlm_query:.1f}",
                f"{s.queries_per_step:.2f}",
                f"{s.llm_calls_per_step:.2f}",
                f"{s.seconds_per_subtask:.1f}",
            ]
        )
    return aligned_table(header, rows)
