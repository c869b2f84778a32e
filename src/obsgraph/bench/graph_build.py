"""The scene graph of a recorded episode, built with perception backends chosen by name.

:func:`build_scene_graph` is the composition root of perception and the graph. It takes an
episode (any layout :func:`~obsgraph.envs.recorded.open_episode` reads) and builds

- the **detector**: the oracle (:class:`~obsgraph.perception.oracle.OracleDetector`) reads the
  frames' instance ids and needs a label table: the embedded house stored in the episode's
  metadata (``metadata["house"]``, written by ``obsgraph sim record``), else the house
  ground-truth table of ``ground_truth.json``. Episodes without instance ids (real data) need the
  learned open-vocabulary detector, ``detector="yolo-world"``
  (:class:`~obsgraph.perception.yolo.YoloWorldDetector`, ``pip install 'obsgraph[perception]'``)
  with local weights (``detector_weights``, optionally ``sam_weights`` for SAM masks) over a
  vocabulary: ``detector_classes``, a file with one class per line (e.g. ScanNet200's), by
  default the embedded catalog's categories; with the oracle detector such an episode is refused
  (:data:`NO_INSTANCE_IDS_MESSAGE`);
- the **crop embedder**: colour histograms, or open_clip from local weights;
- the **room classifier**: the oracle (the ground truth's room of each instance) or MiniLM on
  the object labels; by default (:data:`AUTO_ROOM_CLASSIFIER`) the oracle when the episode has a
  ground truth, else MiniLM;
- the **free space** of the room segmentation: for an embedded tour the house's walls and door
  frames (:func:`~obsgraph.bench.embedded_oracle.house_free_space`: no furniture, which would
  split rooms, and no inflation), given to the first update; otherwise an
  :class:`~obsgraph.exploration.occupancy.OccupancyGrid` over the camera positions integrated
  from every frame's depth, whose free cells are given to every update;

and feeds the frames to a :class:`~obsgraph.graph.builder.GraphBuilder`, ``steps_of`` frames per
update (an embedded tour step takes three views). The voxel size defaults to
:func:`default_voxel_size_m` of the frame width. :func:`save_build` writes the result as a graph
folder: the builder's save (``graph.json`` with the resolved builder config, ``arrays.npz``,
``images/``), the plain export :data:`PLAIN_EXPORT_FILE`, :data:`BUILD_FILE` (the episode and
the resolved build settings) and, for embedded tours, :data:`HOUSE_FILE`.
:func:`make_graph_factory` is the benchmarks' graph factory on top of it.

**Backends by name.** The detector, the crop embedder and the room classifier are made by name
from :mod:`obsgraph.core.registry` (:data:`~obsgraph.core.registry.DETECTORS`,
:data:`~obsgraph.core.registry.CROP_EMBEDDERS`, :data:`~obsgraph.core.registry.ROOM_CLASSIFIERS`).
Each factory is given the settings it names: a detector ``labels`` (instance id -> category,
from the label table; the episode must then have instance ids), ``classes`` (the vocabulary) and
``weights_path`` / ``sam_weights_path`` (:class:`BuildConfig`'s ``detector_weights`` and
``sam_weights``); a crop embedder ``pretrained`` (``embedder_weights``); a room classifier
``room_types`` and ``room_type_of_instance`` (the ground truth's). A setting given to a backend
whose factory does not name it is a :class:`~obsgraph.core.errors.ConfigError`.

Why here: building needs the recorded episodes and the embedded house (envs), the detectors and
embedders (perception), the occupancy grid (exploration) and the graph, and the embedded oracle's
free space and room queries (:mod:`obsgraph.bench.embedded_oracle`); only the bench tier may
import all of them (DESIGN §2). ``obsgraph build``, the EM-EQA and graph-quality benchmarks'
graph factories and the tests build graphs with it; the command line only reads its flags into a
:class:`BuildConfig` and prints.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
from tqdm import tqdm

from obsgraph import __version__
from obsgraph.bench.em_eqa import GraphFactory
from obsgraph.bench.embedded_oracle import as_room_query_fn, ground_truth_room_types, house_free_space
from obsgraph.bench.methods import MemoryKind
from obsgraph.core.checks import check_int, check_real
from obsgraph.core.config import config_to_dict
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.observation import Detection, Observation
from obsgraph.core.registry import CROP_EMBEDDERS, DETECTORS, ROOM_CLASSIFIERS
from obsgraph.envs.embedded.catalog import CATEGORIES
from obsgraph.envs.embedded.house import GroundTruthTable, House
from obsgraph.envs.recorded import RecordedEpisode
from obsgraph.exploration.occupancy import CellState, OccupancyConfig, OccupancyGrid
from obsgraph.graph.builder import FreeSpaceMap, GraphBuilder, GraphBuilderConfig
from obsgraph.graph.objects import ObjectLayerConfig
from obsgraph.graph.scene_graph import SceneGraph
from obsgraph.perception.base import Detector, Embedder
from obsgraph.perception.rooms import RoomClassifier

__all__ = [
    "AUTO_ROOM_CLASSIFIER",
    "BUILD_FILE",
    "COARSE_VOXEL_MAX_WIDTH_PX",
    "HOUSE_FILE",
    "LEARNED_DETECTOR_SETTINGS",
    "NO_INSTANCE_IDS_MESSAGE",
    "PLAIN_EXPORT_FILE",
    "BuildConfig",
    "build_scene_graph",
    "default_voxel_size_m",
    "detector_vocabulary",
    "episode_house",
    "episode_label_table",
    "make_graph_factory",
    "recorded_floor_z_m",
    "resolved_config",
    "save_build",
]

#: Files written next to the builder's save in a graph folder (:func:`save_build`).
PLAIN_EXPORT_FILE = "graph_plain.json"
BUILD_FILE = "build.json"
HOUSE_FILE = "house.json"

#: Frames up to this wide get the coarser voxel of :func:`default_voxel_size_m`.
COARSE_VOXEL_MAX_WIDTH_PX = 640
_COARSE_VOXEL_SIZE_M = 0.025

#: The room classifier choice that picks the oracle or MiniLM by the episode (:func:`resolved_config`).
AUTO_ROOM_CLASSIFIER = "auto"

#: The settings of the learned detector, as :data:`NO_INSTANCE_IDS_MESSAGE` advises them.
LEARNED_DETECTOR_SETTINGS = (
    "BuildConfig(detector='yolo-world', detector_weights='yolov8s-worldv2.pt'"
    "[, sam_weights='sam2.1_b.pt'][, detector_classes=FILE])"
)

#: Why the oracle detector refuses an episode without instance ids, and what to use instead.
NO_INSTANCE_IDS_MESSAGE = (
    "this episode has no instance ids, which the oracle detector needs; for real RGB-D use the learned "
    f"open-vocabulary detector: {LEARNED_DETECTOR_SETTINGS} (pip install 'obsgraph[perception]')"
)


@dataclass(frozen=True, slots=True)
class BuildConfig:
    """What :func:`build_scene_graph` builds with (the ``obsgraph build`` options).

    Attributes:
        detector: a :data:`~obsgraph.core.registry.DETECTORS` name: ``"oracle"`` (instance ids
            and a label table) or ``"yolo-world"``.
        detector_weights: weights file of the learned detector (YOLO-World).
        detector_classes: a text file with the learned detector's vocabulary, one class per line;
            None: the embedded catalog's categories.
        sam_weights: SAM-family weights for the learned detector's masks (None: depth-band box
            masks, :func:`~obsgraph.perception.yolo.depth_band_mask`).
        embedder: a :data:`~obsgraph.core.registry.CROP_EMBEDDERS` name: ``"histogram"`` or
            ``"clip"``.
        embedder_weights: local open_clip weights (``"clip"`` only).
        room_classifier: a :data:`~obsgraph.core.registry.ROOM_CLASSIFIERS` name (``"oracle"``,
            ``"minilm"``), or ``"auto"`` (oracle when the episode has a ground truth, else MiniLM).
        view_layer: ``"obsgraph"`` (co-visibility view layer) or ``"3dmem"`` (snapshots).
        voxel_size_m: voxel edge of the object layer; None: :func:`default_voxel_size_m`.
        steps_of: frames per builder update.
        floor_z_m: world z of the floor for the occupancy grid (0 in the embedded world).
    """

    detector: str = "oracle"
    detector_weights: str | None = None
    detector_classes: str | None = None
    sam_weights: str | None = None
    embedder: str = "histogram"
    embedder_weights: str | None = None
    room_classifier: str = AUTO_ROOM_CLASSIFIER
    view_layer: Literal["obsgraph", "3dmem"] = "obsgraph"
    voxel_size_m: float | None = None
    steps_of: int = 3
    floor_z_m: float = 0.0

    def __post_init__(self) -> None:
        DETECTORS.get_entry(self.detector)  # an unknown name lists the known ones
        CROP_EMBEDDERS.get_entry(self.embedder)
        if self.room_classifier != AUTO_ROOM_CLASSIFIER:
            ROOM_CLASSIFIERS.get_entry(self.room_classifier)
        fields = self._detector_fields()
        refused = [
            name for name, setting, value in fields if value is not None and not DETECTORS.takes(self.detector, setting)
        ]
        if refused and not any(DETECTORS.takes(self.detector, setting) for _, setting, _ in fields):
            raise ConfigError(
                "BuildConfig.detector_weights, detector_classes and sam_weights are for the learned "
                f"detector (yolo-world), not the {self.detector}"
            )
        if refused:
            raise ConfigError(f"BuildConfig.{', '.join(refused)}: not a setting of the {self.detector} detector")
        if self.embedder_weights is not None and not CROP_EMBEDDERS.takes(self.embedder, "pretrained"):
            raise ConfigError(
                f"BuildConfig.embedder_weights is for the clip embedder; the {self.embedder} embedder has no weights"
            )
        check_real("BuildConfig", "voxel_size_m", self.voxel_size_m, low=0, low_open=True, or_none=True)
        if self.voxel_size_m is not None:
            ObjectLayerConfig(voxel_size_m=self.voxel_size_m)  # its range, checked before any work
        check_int("BuildConfig", "steps_of", self.steps_of, at_least=1)
        check_real("BuildConfig", "floor_z_m", self.floor_z_m)

    def _detector_fields(self) -> tuple[tuple[str, str, str | None], ...]:
        """``(field, the detector setting it gives, its value)`` of the learned detector's fields."""
        return (
            ("detector_weights", "weights_path", self.detector_weights),
            ("detector_classes", "classes", self.detector_classes),
            ("sam_weights", "sam_weights_path", self.sam_weights),
        )


def default_voxel_size_m(width_px: int) -> float:
    """The object layer's voxel edge for frames ``width_px`` wide: 0.025 m up to 640 px (about
    3D-Mem's pixels per voxel at these sizes), else ObjectLayerConfig's 0.01 m, which is 3D-Mem's
    for its 1280 px frames.

    >>> default_voxel_size_m(320), default_voxel_size_m(1280)
    (0.025, 0.01)
    """
    return _COARSE_VOXEL_SIZE_M if width_px <= COARSE_VOXEL_MAX_WIDTH_PX else ObjectLayerConfig().voxel_size_m


def episode_house(episode: RecordedEpisode) -> House | None:
    """The embedded house an episode was recorded in (``metadata["house"]``), or None.

    Raises:
        FormatError: the metadata holds a house that does not parse.
    """
    document = (episode.metadata or {}).get("house")
    return None if document is None else House.from_json_dict(document)


def episode_label_table(episode: RecordedEpisode, house: House | None) -> GroundTruthTable | None:
    """The ground-truth table of the episode's instances: the house's, else ``ground_truth.json``
    when it is a house ground-truth table, else None.

    Raises:
        FormatError: a ``ground_truth.json`` that claims the house ground-truth format but breaks it.
    """
    if house is not None:
        return house.ground_truth()
    document = episode.ground_truth
    if isinstance(document, dict) and document.get("format") == "obsgraph-house-ground-truth":
        return GroundTruthTable.from_json_dict(document)
    return None


def detector_vocabulary(path: str | None) -> tuple[str, ...]:
    """The learned detector's classes: the lines of ``path`` (lower case, spaces collapsed, blank
    lines and repeats dropped), or, without a file, the embedded catalog's categories.

    Raises:
        ConfigError: the file cannot be read or lists no class.
    """
    if path is None:
        return tuple(sorted(c.name for c in CATEGORIES))
    try:
        lines = Path(path).expanduser().read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read detector_classes {path}: {exc}") from exc
    names = tuple(dict.fromkeys(" ".join(line.split()).lower() for line in lines if line.strip()))
    if not names:
        raise ConfigError(f"detector_classes {path} lists no class names")
    return names


def _detector(config: BuildConfig, episode: RecordedEpisode, table: GroundTruthTable | None) -> Detector:
    """The detector of ``config``, given the settings its factory names (module docstring)."""
    name = config.detector
    settings: dict[str, Any] = {}
    if DETECTORS.takes(name, "labels"):
        if not episode.has_instance_ids:
            raise ConfigError(NO_INSTANCE_IDS_MESSAGE)
        if table is None:
            raise ConfigError(
                "this episode has instance ids but no label table; the oracle detector reads the labels from the "
                "embedded house in episode.json's metadata or from a house ground-truth table in ground_truth.json"
            )
        labels = {o.instance_id: o.category for o in table.objects}
        labels.update({b.instance_id: b.kind for b in table.background})
        settings["labels"] = labels
    if DETECTORS.takes(name, "classes"):
        settings["classes"] = detector_vocabulary(config.detector_classes)
    for setting, value in (("weights_path", config.detector_weights), ("sam_weights_path", config.sam_weights)):
        if DETECTORS.takes(name, setting):  # BuildConfig refused a setting the detector does not name
            settings[setting] = value
    detector: Detector = DETECTORS.create(name, **settings)
    return detector


def _embedder(config: BuildConfig) -> Embedder:
    """The crop embedder of ``config``, with ``embedder_weights`` as its ``pretrained``."""
    settings: dict[str, Any] = {} if config.embedder_weights is None else {"pretrained": config.embedder_weights}
    embedder: Embedder = CROP_EMBEDDERS.create(config.embedder, **settings)
    return embedder


def _room_classifier(
    config: BuildConfig, table: GroundTruthTable | None, room_types: tuple[str, ...]
) -> RoomClassifier:
    """The room classifier of the resolved ``config`` (no longer ``"auto"``), given the settings
    its factory names: ``room_types`` and the ground truth's ``room_type_of_instance``."""
    name = config.room_classifier
    settings: dict[str, Any] = {}
    if ROOM_CLASSIFIERS.takes(name, "room_types"):
        settings["room_types"] = room_types
    if ROOM_CLASSIFIERS.takes(name, "room_type_of_instance"):
        if table is None:
            raise ConfigError(
                f"room_classifier {name} needs the episode's ground truth (the embedded house or "
                "ground_truth.json); use room_classifier minilm"
            )
        settings["room_type_of_instance"] = ground_truth_room_types(table)
    classifier: RoomClassifier = ROOM_CLASSIFIERS.create(name, **settings)
    return classifier


def resolved_config(config: BuildConfig, episode: RecordedEpisode, has_ground_truth: bool) -> BuildConfig:
    """``config`` with the automatic choices made for ``episode``: the room classifier and the voxel size."""
    room_classifier = config.room_classifier
    if room_classifier == AUTO_ROOM_CLASSIFIER:
        room_classifier = "oracle" if has_ground_truth else "minilm"
    voxel = config.voxel_size_m if config.voxel_size_m is not None else default_voxel_size_m(episode.intrinsics.width)
    return replace(config, room_classifier=room_classifier, voxel_size_m=voxel)


def build_scene_graph(
    episode: RecordedEpisode, config: BuildConfig = BuildConfig(), progress: bool = True
) -> tuple[GraphBuilder, BuildConfig]:
    """Build the scene graph of ``episode`` (module docstring).

    Args:
        episode: the recorded episode.
        config: the build settings.
        progress: show a progress bar over the frames (stderr).

    Returns:
        The builder (its :attr:`~GraphBuilder.graph` is the result) and the resolved config.

    Raises:
        ConfigError: the detector, room classifier or embedder cannot work on this episode, or
            is not configured (the message says what to do).
        BackendUnavailable: a backend is not installed.
        FormatError: broken episode files, or an episode without frames.
    """
    if not len(episode):
        raise FormatError(f"the episode in {episode.root} has no frames: there is nothing to build a graph from")
    house = episode_house(episode)
    table = episode_label_table(episode, house)
    detector = _detector(config, episode, table)
    config = resolved_config(config, episode, table is not None)
    embedder = _embedder(config)
    assert config.voxel_size_m is not None  # resolved_config chose one
    builder_config = GraphBuilderConfig(
        objects=ObjectLayerConfig(voxel_size_m=config.voxel_size_m), view_selector=config.view_layer
    )
    classifier = _room_classifier(config, table, builder_config.rooms.room_types)
    builder = GraphBuilder(
        builder_config, room_classifier=as_room_query_fn(classifier), embed_crops=embedder.embed_crops
    )
    occupancy = None
    if house is None and len(episode):
        camera_xy = np.array([frame.world_T_cam.translation[:2] for frame in episode.frames])
        occupancy_config = OccupancyConfig(floor_z_m=config.floor_z_m)
        occupancy = OccupancyGrid.covering(camera_xy, occupancy_config.max_range_m, occupancy_config)
    house_space = None if house is None else house_free_space(house)
    # leave=None: kept on screen unless shown below another bar (a benchmark run's)
    with tqdm(total=len(episode), desc="build", unit="frame", disable=not progress, leave=None) as bar:
        for start in range(0, len(episode), config.steps_of):
            observations = [episode.frame(p) for p in range(start, min(start + config.steps_of, len(episode)))]
            detections: list[list[Detection]] = [detector.detect(o) for o in observations]
            free_space = house_space if start == 0 else None
            if occupancy is not None:
                free_space = _integrated_free_space(occupancy, observations)
            builder.update(observations, detections, free_space=free_space)
            summary = builder.graph.summary()
            bar.set_postfix(objects=summary.objects, views=summary.views, rooms=summary.rooms)
            bar.update(len(observations))
    return builder, config


def _integrated_free_space(grid: OccupancyGrid, observations: list[Observation]) -> FreeSpaceMap:
    for observation in observations:
        grid.integrate(observation, agent_xy=observation.world_T_cam.translation[:2])
    return FreeSpaceMap(grid.state == CellState.FREE, grid.origin_xy, grid.config.cell_size_m)


def make_graph_factory(progress: bool = False, perception: BuildConfig = BuildConfig()) -> GraphFactory:
    """Scene graphs built by :func:`build_scene_graph` with ``perception``'s detector, embedder and
    room classifier (default: the oracle, for embedded tours; a learned detector for episodes
    without instance ids), the memory kind as its view layer."""

    def build(episode: RecordedEpisode, memory: MemoryKind) -> SceneGraph:
        builder, _ = build_scene_graph(episode, replace(perception, view_layer=memory), progress=progress)
        return builder.graph

    return build


def save_build(
    out: Path,
    builder: GraphBuilder,
    episode: RecordedEpisode,
    resolved: BuildConfig,
    *,
    episode_dir: Path,
    stride: int,
    max_frames: int | None,
) -> House | None:
    """Write the graph folder ``out`` of a build (module docstring) and return the embedded house
    the episode was recorded in, or None.

    Args:
        out: the graph folder.
        builder: the builder :func:`build_scene_graph` returned.
        episode: the episode it was built from.
        resolved: the resolved build settings (:func:`build_scene_graph`'s second result).
        episode_dir: the episode's folder as it was opened, recorded in :data:`BUILD_FILE`
            (resolved to an absolute path).
        stride: the ``stride`` the episode was read with, recorded too.
        max_frames: the ``max_frames`` it was read with, recorded too.
    """
    builder.save(out)
    (out / PLAIN_EXPORT_FILE).write_text(json.dumps(builder.graph.to_plain_json(), indent=1))
    house = episode_house(episode)
    if house is not None:
        house.save(out / HOUSE_FILE)
    document = {
        "format": "obsgraph-build",
        "version": 1,
        "created_by": f"obsgraph {__version__}",
        "episode": str(episode_dir.resolve()),
        "episode_format": episode.source_format,
        "stride": stride,
        "max_frames": max_frames,
        "frames": len(episode),
        "free_space": "house walls" if house is not None else "occupancy from depth",
        "build": config_to_dict(resolved),
    }
    (out / BUILD_FILE).write_text(json.dumps(document, indent=1))
    return house


def recorded_floor_z_m(graph_dir: Path) -> float:
    """The ``floor_z_m`` of the build settings in ``GRAPH_DIR/build.json``, or 0 when the folder
    has no such file.

    Raises:
        FormatError: a ``build.json`` that is not JSON or whose floor is not a finite number.
    """
    path = graph_dir / BUILD_FILE
    if not path.is_file():
        return 0.0
    try:
        value = json.loads(path.read_text(encoding="utf-8")).get("build", {}).get("floor_z_m", 0.0)
    except (json.JSONDecodeError, UnicodeDecodeError, AttributeError) as exc:
        raise FormatError(f"{path}: not a build document ({exc})") from exc
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise FormatError(f"{path}: build.floor_z_m must be a finite number, got {value!r}")
    return float(value)
