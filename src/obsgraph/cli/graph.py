"""``obsgraph build`` and ``obsgraph show``: a scene graph from a recorded episode, and its report.

``obsgraph build EPISODE_DIR --out GRAPH_DIR`` is the composition root of perception and the
graph (:func:`build_scene_graph`). It opens the episode (any layout
:func:`~obsgraph.envs.recorded.open_episode` reads), builds

- the **detector**: the oracle (:class:`~obsgraph.perception.oracle.OracleDetector`) reads the
  frames' instance ids and needs a label table: the embedded house stored in the episode's
  metadata (``metadata["house"]``, written by ``obsgraph sim record``), else the house
  ground-truth table of ``ground_truth.json``. Episodes without instance ids (real data) need the
  learned open-vocabulary detector, ``--detector yolo-world``
  (:class:`~obsgraph.perception.yolo.YoloWorldDetector`, ``pip install 'obsgraph[perception]'``)
  with local weights (``--detector-weights yolov8s-worldv2.pt``, optionally ``--sam-weights
  sam2.1_b.pt`` for SAM masks) over a vocabulary: ``--detector-classes FILE`` (one class per
  line, e.g. ScanNet200's), by default the embedded catalog's categories; with the oracle
  detector such an episode is refused (status 2) with that advice;
- the **crop embedder**: colour histograms, or open_clip from local weights;
- the **room classifier**: the oracle (the ground truth's room of each instance) or MiniLM on
  the object labels; by default the oracle when the episode has a ground truth, else MiniLM;
- the **free space** of the room segmentation: for an embedded tour the house's walls and door
  frames (:func:`~obsgraph.bench.embedded_oracle.house_free_space`: no furniture, which would
  split rooms, and no inflation), given to the first update; otherwise an
  :class:`~obsgraph.exploration.occupancy.OccupancyGrid` over the camera positions integrated
  from every frame's depth, whose free cells are given to every update;

and feeds the frames to a :class:`~obsgraph.graph.builder.GraphBuilder`, ``steps_of`` frames per
update (an embedded tour step takes three views). The voxel size defaults to
:func:`default_voxel_size_m` of the frame width. GRAPH_DIR then holds the builder's save
(``graph.json`` with the resolved builder config, ``arrays.npz``, ``images/``), the plain export
``graph_plain.json``, ``build.json`` (the episode and the resolved build settings) and, for
embedded tours, ``house.json``.

**Backends by name.** The detector, the crop embedder and the room classifier are made by name
from :mod:`obsgraph.core.registry` (:data:`~obsgraph.core.registry.DETECTORS`,
:data:`~obsgraph.core.registry.CROP_EMBEDDERS`, :data:`~obsgraph.core.registry.ROOM_CLASSIFIERS`;
the options' choices are their names, ``--room-classifier`` adds ``auto``). Each factory is
given the settings it names: a detector ``labels`` (instance id -> category, from the label
table; the episode must then have instance ids), ``classes`` (the vocabulary) and
``weights_path`` / ``sam_weights_path`` (the flags); a crop embedder ``pretrained``
(``--embedder-weights``); a room classifier ``room_types`` and ``room_type_of_instance`` (the
ground truth's). A flag given to a backend whose factory does not name its setting is a usage
error.

``obsgraph show GRAPH_DIR`` writes the report of :mod:`obsgraph.viz.graph_report` to
``GRAPH_DIR/report`` (or ``--out``), drawn on the house plan when ``house.json`` is there. With
``--rerun FILE.rrd`` it also writes a Rerun recording of the graph
(:func:`~obsgraph.viz.rerun_log.write_graph_recording`; open it with ``rerun FILE.rrd``), its
floor at the ``floor_z_m`` that ``build.json`` records (0 without one).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections import Counter
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np
from tqdm import tqdm

from obsgraph import __version__
from obsgraph.bench.embedded_oracle import as_room_query_fn, ground_truth_room_types, house_free_space
from obsgraph.cli.main import add_rerun_option
from obsgraph.cli.options import add_config_option, naming_flags
from obsgraph.core.checks import check_int, check_real
from obsgraph.core.config import config_to_dict
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.observation import Detection, Observation
from obsgraph.core.registry import CROP_EMBEDDERS, DETECTORS, ROOM_CLASSIFIERS
from obsgraph.envs.embedded.catalog import CATEGORIES
from obsgraph.envs.embedded.house import GroundTruthTable, House
from obsgraph.envs.embedded.plan import floor_plan
from obsgraph.envs.recorded import SUPPORTED_LAYOUTS, RecordedEpisode, open_episode
from obsgraph.exploration.occupancy import CellState, OccupancyConfig, OccupancyGrid
from obsgraph.graph.builder import FreeSpaceMap, GraphBuilder, GraphBuilderConfig
from obsgraph.graph.io import GRAPH_FILE
from obsgraph.graph.objects import ObjectLayerConfig
from obsgraph.graph.scene_graph import SceneGraph
from obsgraph.perception.base import Detector, Embedder
from obsgraph.perception.rooms import RoomClassifier
from obsgraph.viz.graph_report import write_graph_report
from obsgraph.viz.rerun_log import RerunConfig, require_rerun, write_graph_recording

__all__ = [
    "AUTO_ROOM_CLASSIFIER",
    "BUILD_FILE",
    "BUILD_FLAGS",
    "HOUSE_FILE",
    "NO_INSTANCE_IDS_MESSAGE",
    "PLAIN_EXPORT_FILE",
    "REPORT_DIR",
    "BuildConfig",
    "add_detector_options",
    "build_scene_graph",
    "default_voxel_size_m",
    "detector_settings",
    "detector_vocabulary",
    "episode_house",
    "episode_label_table",
    "register",
    "resolved_config",
]

#: Files written next to the builder's save in GRAPH_DIR, and the report's folder.
PLAIN_EXPORT_FILE = "graph_plain.json"
BUILD_FILE = "build.json"
HOUSE_FILE = "house.json"
REPORT_DIR = "report"

#: Frames up to this wide get the coarser voxel of :func:`default_voxel_size_m`.
_COARSE_VOXEL_MAX_WIDTH_PX = 640
_COARSE_VOXEL_SIZE_M = 0.025

#: The ``--room-classifier`` choice that picks the oracle or MiniLM by the episode (:func:`resolved_config`).
AUTO_ROOM_CLASSIFIER = "auto"

#: The flags of the build settings, by the config field (or phrase of a backend's message) each
#: sets, for errors (:func:`~obsgraph.cli.options.naming_flags`).
BUILD_FLAGS: dict[str, str] = {
    "weights_path": "--detector-weights", "sam_weights_path": "--sam-weights",
    "YoloWorldDetectorConfig.classes": "--detector-classes", "OpenClipEmbedder": "--embedder clip",
    "pretrained=": "--embedder-weights ", " (with model_name='ViT-B-32')": "", "voxel_size_m": "--voxel-size-m",
    "steps_of": "--steps-of", "floor_z_m": "--floor-z-m", "stride": "--stride", "max_frames": "--max-frames",
    " or None": "",
    # a 7-Scenes sequence without its gravity file: build has no flag for the reader's settings
    "pass gravity_world=(gx, gy, gz) or align_gravity=False to keep the source world":
        "write the source world's gravity direction (three numbers) to gravity-direction.txt there",
}

#: What ``build`` says about an episode without instance ids and the oracle detector.
NO_INSTANCE_IDS_MESSAGE = (
    "this episode has no instance ids, which the oracle detector needs; for real RGB-D use the learned "
    "open-vocabulary detector: --detector yolo-world --detector-weights yolov8s-worldv2.pt "
    "[--sam-weights sam2.1_b.pt] [--detector-classes FILE] (pip install 'obsgraph[perception]')"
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
    room_classifier: str = "auto"
    view_layer: Literal["obsgraph", "3dmem"] = "obsgraph"
    voxel_size_m: float | None = None
    steps_of: int = 3
    floor_z_m: float = 0.0

    def __post_init__(self) -> None:
        DETECTORS.get_entry(self.detector)  # an unknown name lists the known ones
        CROP_EMBEDDERS.get_entry(self.embedder)
        if self.room_classifier != AUTO_ROOM_CLASSIFIER:
            ROOM_CLASSIFIERS.get_entry(self.room_classifier)
        flags = self._detector_flags()
        refused = [flag for flag, setting, value in flags
                   if value is not None and not DETECTORS.takes(self.detector, setting)]
        if refused and not any(DETECTORS.takes(self.detector, setting) for _, setting, _ in flags):
            raise ConfigError("--detector-weights, --detector-classes and --sam-weights are for the learned detector "
                              f"(--detector yolo-world), not the {self.detector}")
        if refused:
            raise ConfigError(f"{', '.join(refused)}: not a setting of --detector {self.detector}")
        if self.embedder_weights is not None and not CROP_EMBEDDERS.takes(self.embedder, "pretrained"):
            raise ConfigError(f"--embedder-weights is for --embedder clip; the {self.embedder} embedder has no weights")
        check_real("BuildConfig", "voxel_size_m", self.voxel_size_m, low=0, low_open=True, or_none=True)
        if self.voxel_size_m is not None:
            ObjectLayerConfig(voxel_size_m=self.voxel_size_m)  # its range, checked before any work
        check_int("BuildConfig", "steps_of", self.steps_of, at_least=1)
        check_real("BuildConfig", "floor_z_m", self.floor_z_m)

    def _detector_flags(self) -> tuple[tuple[str, str, str | None], ...]:
        """``(flag, the detector setting it gives, its value)`` of the learned-detector flags."""
        return (("--detector-weights", "weights_path", self.detector_weights),
                ("--detector-classes", "classes", self.detector_classes),
                ("--sam-weights", "sam_weights_path", self.sam_weights))


# ----------------------------------------------------------------------------- composition


def default_voxel_size_m(width_px: int) -> float:
    """The object layer's voxel edge for frames ``width_px`` wide: 0.025 m up to 640 px (about
    3D-Mem's pixels per voxel at these sizes), else ObjectLayerConfig's 0.01 m, which is 3D-Mem's
    for its 1280 px frames.

    >>> default_voxel_size_m(320), default_voxel_size_m(1280)
    (0.025, 0.01)
    """
    return _COARSE_VOXEL_SIZE_M if width_px <= _COARSE_VOXEL_MAX_WIDTH_PX else ObjectLayerConfig().voxel_size_m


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
        raise ConfigError(f"cannot read --detector-classes {path}: {exc}") from exc
    names = tuple(dict.fromkeys(" ".join(line.split()).lower() for line in lines if line.strip()))
    if not names:
        raise ConfigError(f"--detector-classes {path} lists no class names")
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
        if DETECTORS.takes(name, setting):  # BuildConfig refused a flag the detector does not name
            settings[setting] = value
    detector: Detector = DETECTORS.create(name, **settings)
    return detector


def _embedder(config: BuildConfig) -> Embedder:
    """The crop embedder of ``config``, with ``--embedder-weights`` as its ``pretrained``."""
    settings: dict[str, Any] = {} if config.embedder_weights is None else {"pretrained": config.embedder_weights}
    embedder: Embedder = CROP_EMBEDDERS.create(config.embedder, **settings)
    return embedder


def _room_classifier(config: BuildConfig, table: GroundTruthTable | None, room_types: tuple[str, ...]) -> RoomClassifier:
    """The room classifier of the resolved ``config`` (no longer ``"auto"``), given the settings
    its factory names: ``room_types`` and the ground truth's ``room_type_of_instance``."""
    name = config.room_classifier
    settings: dict[str, Any] = {}
    if ROOM_CLASSIFIERS.takes(name, "room_types"):
        settings["room_types"] = room_types
    if ROOM_CLASSIFIERS.takes(name, "room_type_of_instance"):
        if table is None:
            raise ConfigError(f"--room-classifier {name} needs the episode's ground truth (the embedded house or "
                              "ground_truth.json); use --room-classifier minilm")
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
    with naming_flags(BUILD_FLAGS):  # the backends' errors name the flags that set them
        detector = _detector(config, episode, table)
        config = resolved_config(config, episode, table is not None)
        embedder = _embedder(config)
        assert config.voxel_size_m is not None  # resolved_config chose one
        builder_config = GraphBuilderConfig(objects=ObjectLayerConfig(voxel_size_m=config.voxel_size_m),
                                            view_selector=config.view_layer)
        classifier = _room_classifier(config, table, builder_config.rooms.room_types)
    builder = GraphBuilder(builder_config, room_classifier=as_room_query_fn(classifier),
                           embed_crops=embedder.embed_crops)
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


def _summary_line(graph: SceneGraph) -> str:
    summary = graph.summary()
    types = Counter(room.room_type or "untyped" for room in graph.rooms.values())
    listed = ", ".join(t if n == 1 else f"{t} x{n}" for t, n in sorted(types.items()))
    rooms = f"rooms: {summary.rooms}" + (f" ({listed})" if listed else "")
    return (f"{rooms}, views: {summary.views} kept of {summary.frames_seen} frames seen, "
            f"objects: {summary.objects}")


# ----------------------------------------------------------------------------------- commands


def add_detector_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--detector``, ``--detector-weights``, ``--detector-classes`` and ``--sam-weights``
    (read back by :func:`detector_settings`)."""
    default = BuildConfig().detector
    parser.add_argument("--detector", choices=DETECTORS.names(), default=default,
                        help=DETECTORS.describe(default=default))
    parser.add_argument("--detector-weights", default=None, metavar="FILE",
                        help="yolo-world: local ultralytics YOLO-World weights (yolov8s-worldv2.pt)")
    parser.add_argument("--detector-classes", default=None, metavar="FILE",
                        help="yolo-world: vocabulary, one class per line (default: the embedded catalog's categories)")
    parser.add_argument("--sam-weights", default=None, metavar="FILE",
                        help="yolo-world: local SAM weights for masks (default: depth-band box masks)")


def detector_settings(args: argparse.Namespace) -> dict[str, Any]:
    """The :class:`BuildConfig` fields of :func:`add_detector_options`' options."""
    return {"detector": args.detector, "detector_weights": args.detector_weights,
            "detector_classes": args.detector_classes, "sam_weights": args.sam_weights}


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``obsgraph build`` and ``obsgraph show``."""
    defaults = BuildConfig()
    build = subparsers.add_parser("build", help="build the scene graph of a recorded episode")
    build.add_argument("episode", type=Path, metavar="EPISODE_DIR", help="recorded episode folder")
    build.add_argument("--out", type=Path, required=True, metavar="GRAPH_DIR",
                       help=f"output graph folder (the graph, {PLAIN_EXPORT_FILE} and {BUILD_FILE}: the episode and "
                            "the resolved settings)")
    build.add_argument("--format", choices=["auto", *(name for name, _ in SUPPORTED_LAYOUTS)], default="auto",
                       help="episode layout (default %(default)s: recognised from the folder)")
    build.add_argument("--stride", type=int, default=1, metavar="N", help="use every N-th frame (default %(default)s)")
    build.add_argument("--max-frames", type=int, default=None, metavar="N",
                       help="use at most N frames, after --stride (default: all)")
    add_detector_options(build)
    build.add_argument("--embedder", choices=CROP_EMBEDDERS.names(), default=defaults.embedder,
                       help="crop embedder (clip needs --embedder-weights): "
                            + CROP_EMBEDDERS.describe(default=defaults.embedder))
    build.add_argument("--embedder-weights", default=None, metavar="FILE",
                       help="clip: local open_clip weights, a checkpoint file or local-dir:FOLDER (nothing is "
                            "downloaded)")
    build.add_argument("--room-classifier", choices=[AUTO_ROOM_CLASSIFIER, *ROOM_CLASSIFIERS.names()],
                       default=defaults.room_classifier,
                       help=f"{AUTO_ROOM_CLASSIFIER} (default): oracle when the episode has a ground truth, else "
                            "minilm; " + ROOM_CLASSIFIERS.describe())
    build.add_argument("--view-layer", choices=["obsgraph", "3dmem"], default=defaults.view_layer,
                       help="obsgraph: co-visibility view layer; 3dmem: 3D-Mem snapshots (default %(default)s)")
    build.add_argument("--voxel-size-m", type=float, default=defaults.voxel_size_m, metavar="M",
                       help=f"object voxel edge in metres (default {default_voxel_size_m(_COARSE_VOXEL_MAX_WIDTH_PX)} "
                            f"for frames up to {_COARSE_VOXEL_MAX_WIDTH_PX} px wide, else "
                            f"{default_voxel_size_m(_COARSE_VOXEL_MAX_WIDTH_PX + 1)})")
    build.add_argument("--steps-of", type=int, default=defaults.steps_of, metavar="N",
                       help="frames per builder update (default %(default)s: an embedded tour step's views)")
    build.add_argument("--floor-z-m", type=float, default=defaults.floor_z_m, metavar="Z",
                       help="world z of the floor in metres, for the occupancy map of episodes without a house "
                            "(default %(default)s)")
    build.add_argument("--overwrite", action="store_true", help="replace an existing graph folder")
    build.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_config_option(build)
    build.set_defaults(handler=_cmd_build)

    show = subparsers.add_parser("show", help="write the HTML page and pictures of a built scene graph")
    show.add_argument("graph", type=Path, metavar="GRAPH_DIR", help="a folder written by obsgraph build")
    show.add_argument("--out", type=Path, default=None, metavar="DIR",
                      help=f"report folder (default GRAPH_DIR/{REPORT_DIR})")
    add_rerun_option(show, "the graph (rooms, views as camera frustums with their pictures, objects as points and "
                           "boxes, the hierarchy's edges)")
    show.set_defaults(handler=_cmd_show)


def _check_output(out: Path, overwrite: bool) -> None:
    if not out.exists():
        return
    if not out.is_dir():
        raise FormatError(f"{out} exists and is not a folder")
    if any(out.iterdir()):
        if not overwrite:
            raise FormatError(f"{out} already holds files; pass --overwrite to replace it")
        if not (out / GRAPH_FILE).is_file():
            raise FormatError(f"{out} is not an obsgraph graph folder (no {GRAPH_FILE}); refusing to replace it")


def _cmd_build(args: argparse.Namespace) -> int:
    _check_output(args.out, args.overwrite)
    with naming_flags(BUILD_FLAGS):
        config = BuildConfig(
            **detector_settings(args), embedder=args.embedder,
            embedder_weights=args.embedder_weights, room_classifier=args.room_classifier, view_layer=args.view_layer,
            voxel_size_m=args.voxel_size_m, steps_of=args.steps_of, floor_z_m=args.floor_z_m,
        )
        episode = open_episode(args.episode, args.format, stride=args.stride, max_frames=args.max_frames)
    print(f"episode {episode.name} ({episode.source_format}): {len(episode)} frames, "
          f"{episode.intrinsics.width}x{episode.intrinsics.height}")
    builder, resolved = build_scene_graph(episode, config, progress=not args.no_progress)
    builder.save(args.out)
    graph = builder.graph
    (args.out / PLAIN_EXPORT_FILE).write_text(json.dumps(graph.to_plain_json(), indent=1))
    house = episode_house(episode)
    if house is not None:
        house.save(args.out / HOUSE_FILE)
    build_document = {
        "format": "obsgraph-build", "version": 1, "created_by": f"obsgraph {__version__}",
        "episode": str(args.episode.resolve()), "episode_format": episode.source_format,
        "stride": args.stride, "max_frames": args.max_frames, "frames": len(episode),
        "free_space": "house walls" if house is not None else "occupancy from depth",
        "build": config_to_dict(resolved),
    }
    (args.out / BUILD_FILE).write_text(json.dumps(build_document, indent=1))
    print(_summary_line(graph))
    if not graph.objects:
        print("obsgraph: warning: the graph holds no object; check the episode's depth (0 or NaN is invalid, "
              "so all-invalid depth leaves nothing to fuse) and the detector", file=sys.stderr)
    print(f"saved to {args.out} ({GRAPH_FILE}, {PLAIN_EXPORT_FILE}, {BUILD_FILE}"
          f"{', ' + HOUSE_FILE if house is not None else ''}); see it with: obsgraph show {args.out}")
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    if args.rerun is not None:
        require_rerun()  # a missing extra fails before any work
    graph = SceneGraph.load(args.graph)
    house_file = args.graph / HOUSE_FILE
    house = House.load(house_file) if house_file.is_file() else None
    out = args.out if args.out is not None else args.graph / REPORT_DIR
    plan = floor_plan(house) if house is not None else None
    title = f"ObsGraph scene graph: {args.graph.name}"
    report = write_graph_report(graph, out, plan=plan, title=title)
    print(report.index_html)
    if args.rerun is not None:
        config = RerunConfig(floor_z_m=_recorded_floor_z_m(args.graph))
        recording = write_graph_recording(args.rerun, graph, config, name=title)
        print(f"rerun recording: {recording} (open it with: rerun {recording})")
    return 0


def _recorded_floor_z_m(graph_dir: Path) -> float:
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

