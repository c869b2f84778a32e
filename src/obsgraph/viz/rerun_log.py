"""Rerun recordings of a scene graph and of an episode, written to ``.rrd`` files.

Open one with the Rerun viewer: ``rerun FILE.rrd`` (``pip install 'obsgraph[viz]'`` brings the
SDK and the ``rerun`` command). Nothing here spawns a viewer or opens a connection: a recording
is written to a file sink (:func:`write_graph_recording`, :func:`write_episode_recording`), or
logged into a stream the caller owns (:func:`log_graph`, :func:`log_episode`). The SDK is
imported inside the functions; without it they raise
:class:`~obsgraph.core.errors.BackendUnavailable` (:func:`require_rerun`). Like the rest of
:mod:`obsgraph.viz`, this module draws from the records it is given (a
:class:`~obsgraph.graph.scene_graph.SceneGraph`, an :class:`~obsgraph.agent.trace.EpisodeTrace`)
and from nothing else.

**Frames** (DESIGN §3). The world is right-handed, z up, in metres, and so is ``world``
(``rr.ViewCoordinates.RIGHT_HAND_Z_UP``). A view's camera pose ``world_T_cam`` is its entity's
``rr.Transform3D`` (rotation and translation, parent from child, as Rerun's default relation);
its ``rr.Pinhole`` says the camera is OpenCV's (``camera_xyz = RDF``: x right, y down, z
forward) and takes the intrinsics as they are: Rerun measures pixel coordinates from the
top-left corner of the top-left pixel (pixel centres at +0.5, rerun-io/rerun#3896), as
:class:`~obsgraph.core.geometry.Intrinsics` does.
The floor sits at :attr:`RerunConfig.floor_z_m` (0 in the embedded world; a Habitat scene keeps
HM3D's height); room outlines lie on it and the episode's markers a little above it.

**Entities of the graph** (:func:`log_graph`):

=================================  =========================================================
``world``                          the view coordinates (static)
``world/rooms/R3``                 the room's floor outline as closed line strips, in its
                                   type's colour (its region of the room segmentation, else
                                   its bounding box)
``world/rooms/R3/name``            a point at the room's centroid labelled ``R3 kitchen``
``world/views/V12``                ``Transform3D`` of the camera pose and ``Pinhole`` (the
                                   view's frustum, :attr:`RerunConfig.image_plane_distance_m`
                                   deep)
``world/views/V12/image``          the view's picture (JPEG), when the graph kept it
``world/objects/O7``               the object's world box labelled ``O7 chair``
``world/objects/O7/points``        its points (at most :attr:`RerunConfig.max_points_per_object`,
                                   evenly spaced), or its box centre when it has none
``world/hierarchy/room_view``      one segment per room–view edge (room centroid on the floor
                                   to the camera)
``world/hierarchy/view_object``    one segment per view–object edge (the objects a view sees,
                                   camera to box centre)
=================================  =========================================================

**Entities of an episode** (:func:`log_episode`), on the ``step`` timeline (a sequence, the
trace's step indices):

=====================================  =====================================================
``world/episode/agent``                where the agent stood when deciding
``world/episode/agent/heading``        its heading, an arrow
``world/episode/trajectory``           the path so far, a line strip through every position
``world/episode/options/<kind>``       the options offered at the step, one entity per kind
                                       (``frontier``, ``room_exploration``,
                                       ``view_refinement``), a point per option at its target
                                       labelled with its id and kind, in the kind's colour
                                       (:data:`~obsgraph.viz.episode_report.KIND_COLOURS`); a
                                       refinement candidate has no target and stands at its
                                       view's camera when the graph still has the view
``world/episode/choice``               the chosen target, larger, labelled ``chose F2``
``world/episode/choice/line``          from the agent to that target
``episode/log``                        one text line per step: the choice or the stop, the
                                       reason, the options offered, the termination decision
``episode/graph/{rooms,views,objects}``  the graph's layer sizes after the step's update
``episode/path_length_m``              metres walked before the step
``episode/task``                       the task, method, answer and why it ended (static)
=====================================  =====================================================

A step without options of a kind, or without a choice (it stopped), logs empty batches there,
so that the viewer does not keep showing an earlier step's. The trace keeps no graph per step,
so the graph (the entities above) is logged as it stood at the end, at the last step.
"""

from __future__ import annotations

import io
import math
import os
import uuid
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from PIL import Image

from obsgraph.agent.trace import EpisodeTrace, OptionRecord, StepTrace
from obsgraph.core.checks import check_int, check_real
from obsgraph.core.errors import BackendUnavailable, FormatError, NodeNotFound
from obsgraph.core.vocabulary import EXPLORATION_KINDS
from obsgraph.graph.rooms import RoomSegmentation
from obsgraph.graph.scene_graph import ObjectNode, RoomNode, SceneGraph, ViewNode
from obsgraph.viz.episode_report import KIND_COLOURS
from obsgraph.viz.house_map import ROOM_TYPE_COLOURS

if TYPE_CHECKING:
    from rerun import RecordingStream

__all__ = [
    "APPLICATION_ID",
    "STEP_TIMELINE",
    "RerunConfig",
    "log_episode",
    "log_graph",
    "region_outlines",
    "require_rerun",
    "step_text",
    "write_episode_recording",
    "write_graph_recording",
]

#: The application id of the recordings written here.
APPLICATION_ID = "obsgraph"
#: The timeline of an episode's steps (a sequence of the trace's step indices).
STEP_TIMELINE = "step"

RGB255 = tuple[int, int, int]

_UNTYPED_ROOM: RGB255 = (150, 150, 150)
_TRAJECTORY: RGB255 = (220, 30, 30)
_HIERARCHY_ROOM_VIEW: RGB255 = (150, 60, 150)
_HIERARCHY_VIEW_OBJECT: RGB255 = (120, 120, 120)
_OTHER_KIND: RGB255 = (90, 90, 90)
#: Distinct colours for object labels (Tableau 20), picked by a hash of the label.
_PALETTE: tuple[RGB255, ...] = (
    (31, 119, 180),
    (174, 199, 232),
    (255, 127, 14),
    (255, 187, 120),
    (44, 160, 44),
    (152, 223, 138),
    (214, 39, 40),
    (255, 152, 150),
    (148, 103, 189),
    (197, 176, 213),
    (140, 86, 75),
    (196, 156, 148),
    (227, 119, 194),
    (247, 182, 210),
    (127, 127, 127),
    (199, 199, 199),
    (188, 189, 34),
    (219, 219, 141),
    (23, 190, 207),
    (158, 218, 229),
)


@dataclass(frozen=True, slots=True)
class RerunConfig:
    """How the recordings draw (module docstring).

    Attributes:
        floor_z_m: world z of the floor, where room outlines are drawn (0 in the embedded world).
        marker_height_m: height above the floor of the trajectory, the agent and the option
            markers.
        max_points_per_object: points logged per object at most, evenly spaced over its
            points (0: all of them).
        point_radius_m: radius of an object point.
        image_plane_distance_m: depth of a view's frustum, where its picture is shown.
        images: whether to log the views' pictures (when the graph kept them).
        jpeg_quality: JPEG quality of those pictures, in [1, 95].
        marker_radius_m: radius of an option marker (the agent's and the choice's are 1.5x).
    """

    floor_z_m: float = 0.0
    marker_height_m: float = 0.1
    max_points_per_object: int = 2000
    point_radius_m: float = 0.01
    image_plane_distance_m: float = 0.4
    images: bool = True
    jpeg_quality: int = 85
    marker_radius_m: float = 0.08

    def __post_init__(self) -> None:
        for name in ("floor_z_m", "marker_height_m"):
            check_real("RerunConfig", name, getattr(self, name))
        for name in ("point_radius_m", "image_plane_distance_m", "marker_radius_m"):
            check_real("RerunConfig", name, getattr(self, name), low=0, low_open=True)
        check_int("RerunConfig", "max_points_per_object", self.max_points_per_object, at_least=0)
        check_int("RerunConfig", "jpeg_quality", self.jpeg_quality, at_least=1, at_most=95)


def require_rerun() -> ModuleType:
    """The ``rerun`` module (the Rerun SDK, ``rerun-sdk`` on PyPI).

    Raises:
        BackendUnavailable: it is not installed; the message names ``pip install 'obsgraph[viz]'``.
    """
    try:
        import rerun
    except ImportError as exc:
        raise BackendUnavailable("rerun", "viz", str(exc)) from exc
    return rerun


# ------------------------------------------------------------------------------ geometry


def region_outlines(segmentation: RoomSegmentation, label: int) -> list[NDArray[np.float64]]:
    """The outline of a region of a room segmentation as closed loops of world ``(x, y)``
    corners, each ``(K + 1, 2)`` with its first corner repeated last.

    A loop follows the cell edges between the region and the rest, counter-clockwise around the
    region (a hole's loop runs clockwise); collinear corners are dropped. A label with no cell
    has no loop.

    >>> seg = RoomSegmentation(np.array([[1, 1, 0], [1, 0, 0]], np.int32), 0.5, (0.0, 0.0))
    >>> region_outlines(seg, 1)[0].tolist()
    [[0.0, 0.0], [1.0, 0.0], [1.0, 0.5], [0.5, 0.5], [0.5, 1.0], [0.0, 1.0], [0.0, 0.0]]
    """
    mask = np.pad(np.asarray(segmentation.labels) == label, 1)
    inside = mask[1:-1, 1:-1]
    rows, cols = np.nonzero(inside)
    # corners in (col, row) grid units; the cell (r, c) spans [c, c + 1] x [r, r + 1], rows along +y
    edges: dict[tuple[int, int], list[tuple[int, int]]] = {}
    sides = (
        (mask[rows, cols + 1], (0, 0), (1, 0)),  # the row below is outside: bottom edge, +x
        (mask[rows + 1, cols + 2], (1, 0), (1, 1)),  # right
        (mask[rows + 2, cols + 1], (1, 1), (0, 1)),  # top, -x
        (mask[rows + 1, cols], (0, 1), (0, 0)),  # left
    )
    for neighbour_inside, start, end in sides:
        for r, c in zip(rows[~neighbour_inside].tolist(), cols[~neighbour_inside].tolist()):
            edges.setdefault((c + start[0], r + start[1]), []).append((c + end[0], r + end[1]))
    loops: list[NDArray[np.float64]] = []
    while edges:
        first = min(edges)
        corners = [first]
        current = first
        while True:
            successors = edges[current]
            following = successors.pop()
            if not successors:
                del edges[current]
            if following == first:
                break
            corners.append(following)
            current = following
        kept = [p for i, p in enumerate(corners) if not _collinear(corners[i - 1], p, corners[(i + 1) % len(corners)])]
        grid = np.array([*kept, kept[0]], np.float64)
        loops.append(np.asarray(segmentation.origin_xy, np.float64) + grid * segmentation.cell_size_m)
    return loops


def _collinear(a: tuple[int, int], b: tuple[int, int], c: tuple[int, int]) -> bool:
    return (b[0] - a[0]) * (c[1] - b[1]) == (b[1] - a[1]) * (c[0] - b[0])


def _room_loops(graph: SceneGraph, room: RoomNode) -> list[NDArray[np.float64]]:
    """The room's region outline, else its bounding box."""
    segmentation = graph.room_segmentation
    if segmentation is not None and segmentation.has_region(room.region_label):
        loops = region_outlines(segmentation, room.region_label)
        if loops:
            return loops
    (x0, y0), (x1, y1) = room.bbox_min_xy, room.bbox_max_xy
    return [np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)], np.float64)]


def _label_colour(label: str) -> RGB255:
    return _PALETTE[zlib.crc32(label.encode("utf-8")) % len(_PALETTE)]


def _room_colour(room: RoomNode) -> RGB255:
    return _UNTYPED_ROOM if room.room_type is None else ROOM_TYPE_COLOURS.get(room.room_type, _UNTYPED_ROOM)


def _object_points(obj: ObjectNode, limit: int) -> NDArray[np.float32]:
    points = np.asarray(obj.points, np.float32)
    if len(points) == 0:
        return obj.center.astype(np.float32)[None, :]
    if limit and len(points) > limit:
        points = points[np.linspace(0, len(points) - 1, limit).round().astype(np.int64)]
    return points


def _jpeg(rgb: NDArray[np.uint8], quality: int) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgb)).save(buffer, format="JPEG", quality=quality)
    return buffer.getvalue()


def _room_anchor(room: RoomNode, config: RerunConfig) -> list[float]:
    return [room.centroid_xy[0], room.centroid_xy[1], config.floor_z_m]


# ------------------------------------------------------------------------------- logging


def log_graph(
    rec: RecordingStream, graph: SceneGraph, config: RerunConfig = RerunConfig(), *, static: bool = True
) -> None:
    """Log ``graph`` into the recording stream ``rec`` (the module docstring's entities).

    Args:
        rec: an ``rr.RecordingStream`` the caller made and gave a sink.
        graph: the graph.
        config: how to draw.
        static: log it as static data (seen at every time); False logs it at the stream's
            current time (:func:`log_episode` logs the graph at the last step).

    Raises:
        BackendUnavailable: the Rerun SDK is not installed.
    """
    rr = require_rerun()
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for room in graph.rooms.values():
        colour = _room_colour(room)
        strips = [np.column_stack([loop, np.full(len(loop), config.floor_z_m)]) for loop in _room_loops(graph, room)]
        rec.log(f"world/rooms/{room.id}", rr.LineStrips3D(strips, colors=[colour] * len(strips)), static=static)
        rec.log(
            f"world/rooms/{room.id}/name",
            rr.Points3D(
                [_room_anchor(room, config)],
                colors=[colour],
                labels=[f"{room.id} {room.name}"],
                radii=[config.marker_radius_m],
            ),
            static=static,
        )
    for view in graph.views.values():
        _log_view(rr, rec, view, config, static)
    for obj in graph.objects.values():
        colour = _label_colour(obj.label)
        rec.log(
            f"world/objects/{obj.id}",
            rr.Boxes3D(
                centers=[obj.center],
                half_sizes=[(obj.bbox_max - obj.bbox_min) / 2.0],
                colors=[colour],
                labels=[f"{obj.id} {obj.label}"],
            ),
            static=static,
        )
        rec.log(
            f"world/objects/{obj.id}/points",
            rr.Points3D(
                _object_points(obj, config.max_points_per_object), colors=[colour], radii=[config.point_radius_m]
            ),
            static=static,
        )
    room_view = [
        [_room_anchor(room, config), graph.get_view(v).camera_position.tolist()]
        for room in graph.rooms.values()
        for v in room.view_ids
    ]
    view_object = [
        [view.camera_position.tolist(), graph.get_object(o).center.tolist()]
        for view in graph.views.values()
        for o in view.object_ids
    ]
    rec.log(
        "world/hierarchy/room_view", rr.LineStrips3D(_strips(room_view), colors=[_HIERARCHY_ROOM_VIEW]), static=static
    )
    rec.log(
        "world/hierarchy/view_object",
        rr.LineStrips3D(_strips(view_object), colors=[_HIERARCHY_VIEW_OBJECT]),
        static=static,
    )


def _strips(segments: list[list[list[float]]]) -> NDArray[np.float64]:
    """Two-point strips as an ``(N, 2, 3)`` array (``(0, 2, 3)`` without any)."""
    return np.asarray(segments, np.float64).reshape(-1, 2, 3)


def _log_view(rr: ModuleType, rec: RecordingStream, view: ViewNode, config: RerunConfig, static: bool) -> None:
    k = view.intrinsics
    path = f"world/views/{view.id}"
    rec.log(
        path, rr.Transform3D(translation=view.world_T_cam.translation, mat3x3=view.world_T_cam.rotation), static=static
    )
    rec.log(
        path,
        rr.Pinhole(
            image_from_camera=[[k.fx, 0.0, k.cx], [0.0, k.fy, k.cy], [0.0, 0.0, 1.0]],
            resolution=[k.width, k.height],
            camera_xyz=rr.ViewCoordinates.RDF,
            image_plane_distance=config.image_plane_distance_m,
        ),
        static=static,
    )
    if config.images and view.image is not None:
        rec.log(
            f"{path}/image",
            rr.EncodedImage(contents=_jpeg(view.image.rgb, config.jpeg_quality), media_type="image/jpeg"),
            static=static,
        )


def _option_xyz(option: OptionRecord, graph: SceneGraph, z: float) -> list[float] | None:
    """Where an option is drawn: its target, else (a refinement candidate) its view's camera."""
    if option.target_xy is not None:
        return [option.target_xy[0], option.target_xy[1], z]
    try:
        camera = graph.get_view(option.option_id).camera_position
    except (NodeNotFound, FormatError):  # a pruned view, or an id that is not a view's
        return None
    return [float(camera[0]), float(camera[1]), z]


def step_text(step: StepTrace) -> str:
    """The ``episode/log`` line of a step: what it chose (or answered) and why, what it was
    offered, and the termination decision."""
    if step.choice is not None:
        what = f"chose {step.choice.option_id} ({step.choice.kind.replace('_', ' ')})"
        if step.choice.refinement_strategy is not None:
            what += f" {step.choice.refinement_strategy} on {step.choice.refinement_region!r}"
        what += f": {step.choice.reason}"
    else:
        what = f"stop ({step.stop_reason}), answer {step.action.answer!r}"
    parts = [f"step {step.step} at ({step.agent_xy[0]:.2f}, {step.agent_xy[1]:.2f}): {what}"]
    if step.options:
        parts.append("offered " + ", ".join(f"{o.option_id} ({o.kind.replace('_', ' ')})" for o in step.options))
    if step.termination is not None:
        verdict = "stop" if step.termination.stop else "go on"
        parts.append(f"termination: {verdict} ({step.termination.confidence:.2f}): {step.termination.reason}")
    parts.extend(step.notes)
    return "; ".join(parts)


def log_episode(
    rec: RecordingStream, trace: EpisodeTrace, graph: SceneGraph, config: RerunConfig = RerunConfig()
) -> None:
    """Log an episode into ``rec``: its steps on the :data:`STEP_TIMELINE` timeline and the
    graph as it stood at the end (``graph``, at the last step), as the module docstring lists.

    Raises:
        BackendUnavailable: the Rerun SDK is not installed.
    """
    rr = require_rerun()
    rec.log("episode/task", rr.TextDocument(_task_markdown(trace), media_type="text/markdown"), static=True)
    z = config.floor_z_m + config.marker_height_m
    empty = np.zeros((0, 3), np.float64)
    positions: list[list[float]] = []
    for step in trace.steps:
        rec.set_time(STEP_TIMELINE, sequence=step.step)
        here = [step.agent_xy[0], step.agent_xy[1], z]
        positions.append(here)
        rec.log(
            "world/episode/agent",
            rr.Points3D(
                [here], colors=[_TRAJECTORY], labels=[f"step {step.step}"], radii=[1.5 * config.marker_radius_m]
            ),
        )
        heading = [0.5 * math.cos(step.agent_yaw), 0.5 * math.sin(step.agent_yaw), 0.0]
        rec.log("world/episode/agent/heading", rr.Arrows3D(origins=[here], vectors=[heading], colors=[_TRAJECTORY]))
        rec.log("world/episode/trajectory", rr.LineStrips3D([positions], colors=[_TRAJECTORY]))
        for kind in EXPLORATION_KINDS:
            placed = [
                (o, xyz)
                for o in step.options
                if o.kind == kind
                for xyz in (_option_xyz(o, graph, z),)
                if xyz is not None
            ]
            colour = KIND_COLOURS.get(kind, _OTHER_KIND)
            rec.log(
                f"world/episode/options/{kind}",
                rr.Points3D(
                    [xyz for _, xyz in placed] or empty,
                    colors=[colour],
                    radii=[config.marker_radius_m],
                    labels=[f"{o.option_id} ({kind.replace('_', ' ')})" for o, _ in placed],
                ),
            )
        if step.choice is not None:
            target = [step.choice.target_xy[0], step.choice.target_xy[1], z]
            colour = KIND_COLOURS.get(step.choice.kind, _OTHER_KIND)
            rec.log(
                "world/episode/choice",
                rr.Points3D(
                    [target],
                    colors=[colour],
                    labels=[f"chose {step.choice.option_id}"],
                    radii=[1.5 * config.marker_radius_m],
                ),
            )
            rec.log("world/episode/choice/line", rr.LineStrips3D([[here, target]], colors=[colour]))
        else:
            rec.log("world/episode/choice", rr.Points3D(empty))
            rec.log("world/episode/choice/line", rr.LineStrips3D(np.zeros((0, 2, 3))))
        rec.log("episode/log", rr.TextLog(step_text(step), level="INFO"))
        for layer, size in (("rooms", step.graph_rooms), ("views", step.graph_views), ("objects", step.graph_objects)):
            rec.log(f"episode/graph/{layer}", rr.Scalars([float(size)]))
        rec.log("episode/path_length_m", rr.Scalars([step.path_length_m]))
    if trace.steps:
        rec.set_time(STEP_TIMELINE, sequence=trace.steps[-1].step)
        log_graph(rec, graph, config, static=False)
    else:
        log_graph(rec, graph, config, static=True)


def _task_markdown(trace: EpisodeTrace) -> str:
    return (
        f"**{trace.task_kind}**: {trace.task_text}\n\n"
        f"- method: {trace.method}\n- answer: {trace.answer}\n- stopped by: {trace.stopped_by}\n"
        f"- steps: {len(trace.steps)}, path {trace.path_length_m:.2f} m, {trace.n_queries} reasoner queries\n"
    )


# ------------------------------------------------------------------------------- files


@contextmanager
def _recording_file(path: str | Path, name: str | None) -> Iterator[RecordingStream]:
    """A recording stream writing to a temporary file beside ``path``, moved onto ``path`` once
    everything is flushed (so a failed run leaves no half-written recording); its parent folders
    are created."""
    rr = require_rerun()
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    partial = target.with_name(f".{target.name}.{os.getpid()}.partial")
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=str(uuid.uuid4()))
    try:
        try:
            rec.save(partial)
        except RuntimeError as exc:  # the SDK reports a file it cannot create this way
            raise OSError(f"cannot write the Rerun recording: {exc}") from exc
        if name is not None:
            rec.send_recording_name(name)
        yield rec
        rec.flush()
        rec.disconnect()
        os.replace(partial, target)
    finally:
        rec.disconnect()
        partial.unlink(missing_ok=True)


def write_graph_recording(
    path: str | Path, graph: SceneGraph, config: RerunConfig = RerunConfig(), name: str | None = None
) -> Path:
    """Write a Rerun recording of ``graph`` (:func:`log_graph`, static) to ``path``; returns it.

    Args:
        path: the ``.rrd`` file (replaced when it exists; parent folders are created).
        graph: the graph.
        config: how to draw.
        name: the recording's name in the viewer, or None.

    Raises:
        BackendUnavailable: the Rerun SDK is not installed.
        OSError: the file cannot be written.
    """
    with _recording_file(path, name) as rec:
        log_graph(rec, graph, config, static=True)
    return Path(path)


def write_episode_recording(
    path: str | Path,
    trace: EpisodeTrace,
    graph: SceneGraph,
    config: RerunConfig = RerunConfig(),
    name: str | None = None,
) -> Path:
    """Write a Rerun recording of an episode (:func:`log_episode`) to ``path``; returns it.

    Args:
        path: the ``.rrd`` file (replaced when it exists; parent folders are created).
        trace: the episode's trace.
        graph: the graph at the end of the episode.
        config: how to draw.
        name: the recording's name in the viewer, or None.

    Raises:
        BackendUnavailable: the Rerun SDK is not installed.
        OSError: the file cannot be written.
    """
    with _recording_file(path, name) as rec:
        log_episode(rec, trace, graph, config)
    return Path(path)
