"""``obsgraph build`` and ``obsgraph show``: a scene graph from a recorded episode, and its report.

``obsgraph build EPISODE_DIR --out GRAPH_DIR`` opens the episode (any layout
:func:`~obsgraph.envs.recorded.open_episode` reads, ``--format``, ``--stride``, ``--max-frames``),
reads the options into a :class:`~obsgraph.bench.graph_build.BuildConfig` and builds the graph
with :func:`~obsgraph.bench.graph_build.build_scene_graph`, whose module says how the detector,
the crop embedder, the room classifier and the free space are chosen. Episodes without instance
ids (real data) need the learned open-vocabulary detector, ``--detector yolo-world`` with local
weights (``--detector-weights yolov8s-worldv2.pt``, optionally ``--sam-weights sam2.1_b.pt`` for
SAM masks) over a vocabulary (``--detector-classes FILE``, one class per line, e.g.
ScanNet200's; by default the embedded catalog's categories); with the oracle detector such an
episode is refused (status 2) with that advice. GRAPH_DIR then holds what
:func:`~obsgraph.bench.graph_build.save_build` writes: the builder's save (``graph.json`` with the
resolved builder config, ``arrays.npz``, ``images/``), the plain export ``graph_plain.json``,
``build.json`` (the episode and the resolved build settings) and, for embedded tours,
``house.json``.

**Backends by name.** The detector, the crop embedder and the room classifier are made by name
from :mod:`obsgraph.core.registry`; the options' choices are their names (``--room-classifier``
adds ``auto``: the oracle when the episode has a ground truth, else MiniLM). A flag given to a
backend whose factory does not name its setting is a usage error; the build's errors name the
flags (:data:`~obsgraph.cli.options.BUILD_FLAGS`).

``obsgraph show GRAPH_DIR`` writes the report of :mod:`obsgraph.viz.graph_report` to
``GRAPH_DIR/report`` (or ``--out``), drawn on the house plan when ``house.json`` is there. With
``--rerun FILE.rrd`` it also writes a Rerun recording of the graph
(:func:`~obsgraph.viz.rerun_log.write_graph_recording`; open it with ``rerun FILE.rrd``), its
floor at the ``floor_z_m`` that ``build.json`` records (0 without one).
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path

from obsgraph.bench.graph_build import (
    AUTO_ROOM_CLASSIFIER,
    BUILD_FILE,
    COARSE_VOXEL_MAX_WIDTH_PX,
    HOUSE_FILE,
    PLAIN_EXPORT_FILE,
    BuildConfig,
    build_scene_graph,
    default_voxel_size_m,
    recorded_floor_z_m,
    save_build,
)
from obsgraph.cli.main import add_rerun_option
from obsgraph.cli.options import BUILD_FLAGS, add_config_option, add_detector_options, detector_settings, naming_flags
from obsgraph.core.errors import FormatError
from obsgraph.core.registry import CROP_EMBEDDERS, ROOM_CLASSIFIERS
from obsgraph.envs.embedded.house import House
from obsgraph.envs.embedded.plan import floor_plan
from obsgraph.envs.recorded import SUPPORTED_LAYOUTS, open_episode
from obsgraph.graph.io import GRAPH_FILE
from obsgraph.graph.scene_graph import SceneGraph
from obsgraph.viz.graph_report import write_graph_report
from obsgraph.viz.rerun_log import RerunConfig, require_rerun, write_graph_recording

__all__ = ["REPORT_DIR", "register"]

#: The report's folder inside GRAPH_DIR (``show``'s default ``--out``).
REPORT_DIR = "report"


def _summary_line(graph: SceneGraph) -> str:
    summary = graph.summary()
    types = Counter(room.room_type or "untyped" for room in graph.rooms.values())
    listed = ", ".join(t if n == 1 else f"{t} x{n}" for t, n in sorted(types.items()))
    rooms = f"rooms: {summary.rooms}" + (f" ({listed})" if listed else "")
    return f"{rooms}, views: {summary.views} kept of {summary.frames_seen} frames seen, objects: {summary.objects}"


# ----------------------------------------------------------------------------------- commands


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``obsgraph build`` and ``obsgraph show``."""
    defaults = BuildConfig()
    build = subparsers.add_parser("build", help="build the scene graph of a recorded episode")
    build.add_argument("episode", type=Path, metavar="EPISODE_DIR", help="recorded episode folder")
    build.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="GRAPH_DIR",
        help=f"output graph folder (the graph, {PLAIN_EXPORT_FILE} and {BUILD_FILE}: the episode and "
        "the resolved settings)",
    )
    build.add_argument(
        "--format",
        choices=["auto", *(name for name, _ in SUPPORTED_LAYOUTS)],
        default="auto",
        help="episode layout (default %(default)s: recognised from the folder)",
    )
    build.add_argument("--stride", type=int, default=1, metavar="N", help="use every N-th frame (default %(default)s)")
    build.add_argument(
        "--max-frames", type=int, default=None, metavar="N", help="use at most N frames, after --stride (default: all)"
    )
    add_detector_options(build)
    build.add_argument(
        "--embedder",
        choices=CROP_EMBEDDERS.names(),
        default=defaults.embedder,
        help="crop embedder (clip needs --embedder-weights): " + CROP_EMBEDDERS.describe(default=defaults.embedder),
    )
    build.add_argument(
        "--embedder-weights",
        default=None,
        metavar="FILE",
        help="clip: local open_clip weights, a checkpoint file or local-dir:FOLDER (nothing is downloaded)",
    )
    build.add_argument(
        "--room-classifier",
        choices=[AUTO_ROOM_CLASSIFIER, *ROOM_CLASSIFIERS.names()],
        default=defaults.room_classifier,
        help=f"{AUTO_ROOM_CLASSIFIER} (default): oracle when the episode has a ground truth, else "
        "minilm; " + ROOM_CLASSIFIERS.describe(),
    )
    build.add_argument(
        "--view-layer",
        choices=["obsgraph", "3dmem"],
        default=defaults.view_layer,
        help="obsgraph: co-visibility view layer; 3dmem: 3D-Mem snapshots (default %(default)s)",
    )
    build.add_argument(
        "--voxel-size-m",
        type=float,
        default=defaults.voxel_size_m,
        metavar="M",
        help=f"object voxel edge in metres (default {default_voxel_size_m(COARSE_VOXEL_MAX_WIDTH_PX)} "
        f"for frames up to {COARSE_VOXEL_MAX_WIDTH_PX} px wide, else "
        f"{default_voxel_size_m(COARSE_VOXEL_MAX_WIDTH_PX + 1)})",
    )
    build.add_argument(
        "--steps-of",
        type=int,
        default=defaults.steps_of,
        metavar="N",
        help="frames per builder update (default %(default)s: an embedded tour step's views)",
    )
    build.add_argument(
        "--floor-z-m",
        type=float,
        default=defaults.floor_z_m,
        metavar="Z",
        help="world z of the floor in metres, for the occupancy map of episodes without a house (default %(default)s)",
    )
    build.add_argument("--overwrite", action="store_true", help="replace an existing graph folder")
    build.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_config_option(build)
    build.set_defaults(handler=_cmd_build)

    show = subparsers.add_parser("show", help="write the HTML page and pictures of a built scene graph")
    show.add_argument("graph", type=Path, metavar="GRAPH_DIR", help="a folder written by obsgraph build")
    show.add_argument(
        "--out", type=Path, default=None, metavar="DIR", help=f"report folder (default GRAPH_DIR/{REPORT_DIR})"
    )
    add_rerun_option(
        show,
        "the graph (rooms, views as camera frustums with their pictures, objects as points and "
        "boxes, the hierarchy's edges)",
    )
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
            **detector_settings(args),
            embedder=args.embedder,
            embedder_weights=args.embedder_weights,
            room_classifier=args.room_classifier,
            view_layer=args.view_layer,
            voxel_size_m=args.voxel_size_m,
            steps_of=args.steps_of,
            floor_z_m=args.floor_z_m,
        )
        episode = open_episode(args.episode, args.format, stride=args.stride, max_frames=args.max_frames)
    print(
        f"episode {episode.name} ({episode.source_format}): {len(episode)} frames, "
        f"{episode.intrinsics.width}x{episode.intrinsics.height}"
    )
    with naming_flags(BUILD_FLAGS):  # the backends' errors name the flags that set them
        builder, resolved = build_scene_graph(episode, config, progress=not args.no_progress)
    house = save_build(
        args.out, builder, episode, resolved, episode_dir=args.episode, stride=args.stride, max_frames=args.max_frames
    )
    graph = builder.graph
    print(_summary_line(graph))
    if not graph.objects:
        print(
            "obsgraph: warning: the graph holds no object; check the episode's depth (0 or NaN is invalid, "
            "so all-invalid depth leaves nothing to fuse) and the detector",
            file=sys.stderr,
        )
    print(
        f"saved to {args.out} ({GRAPH_FILE}, {PLAIN_EXPORT_FILE}, {BUILD_FILE}"
        f"{', ' + HOUSE_FILE if house is not None else ''}); see it with: obsgraph show {args.out}"
    )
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
        config = RerunConfig(floor_z_m=recorded_floor_z_m(args.graph))
        recording = write_graph_recording(args.rerun, graph, config, name=title)
        print(f"rerun recording: {recording} (open it with: rerun {recording})")
    return 0
