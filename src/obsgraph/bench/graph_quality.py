"""Graph quality: how well a built scene graph matches the embedded house it was built in.

``obsgraph bench graph --suite embedded`` scores the graphs themselves, not the answers read from
them. For house seeds ``seed .. seed + houses − 1`` the house is generated
(:func:`~obsgraph.envs.embedded.house.generate_house`), its scripted tour recorded exactly as the
EM-EQA suite records it (same rig, renderer and look-around views; cached under
``<run>/houses/<seed>/tour``), and one scene graph built per memory kind (``obsgraph``: the
co-visibility view layer; ``3dmem``: 3D-Mem's snapshots) by the injected
:data:`~obsgraph.bench.em_eqa.GraphFactory` (cached under ``<run>/houses/<seed>/graph-<memory>``).
Each graph is then compared with the house's ground truth.

**Ground truth is used for scoring only.** The frames' instance ids are counted here to know what
the tour showed; the graph is built by the factory from the recorded episode, as anywhere else
(the oracle detector reads instance ids as its perception, and records the instance ids of its
detections as :attr:`~obsgraph.graph.scene_graph.ObjectNode.instance_votes`, which are what this
module reads to match nodes with objects; they never feed back into the graph).

Definitions (P = ``min_pixels``, default 150, the visual oracle's presence threshold; pixels
are counted at the tour's full resolution, whereas the visual oracle counts them after shrinking
a view to 360 px, so P is a looser bar here):

*Objects.*

- A *real object* is an object of the house (:attr:`House.objects`; walls, floors, ceilings and
  door frames are background, not objects). It is *seen* when some tour frame shows it with at
  least P pixels (its id in the frame's ``instance_ids``); its *best frame count* is its largest
  pixel count over the tour's frames.
- A node *matches* the real object of its majority instance vote (the first of
  ``instance_votes``: most votes, ties in the builder's order). A node whose majority vote is not
  a real object (a background id, or no vote) matches nothing.
- ``n_nodes``: object nodes of the graph. ``n_real_objects``: objects of the house.
  ``n_real_seen``: seen real objects.
- ``precision``: matched nodes / ``n_nodes`` (None without nodes).
- ``recall``: seen real objects matched by at least one node / ``n_real_seen`` (None when
  nothing was seen). Nodes of objects seen with fewer than P pixels count for precision but not
  for recall.
- ``duplicates``: (matched nodes − matched objects) / matched objects, where matched objects are
  the distinct real objects any node matches (seen or not): the extra nodes per object found; 0
  means one node per object (None when nothing matched).
- ``label_accuracy``: matched nodes whose ``label`` equals their object's category / matched
  nodes (None when nothing matched).
- ``centre_error_m``: mean over matched nodes of the 3-D (xyz) Euclidean distance between the
  node's box centre and the centre of its object's ground-truth box, in metres (None when
  nothing matched).
- ``mixed_nodes``: nodes whose instance votes name two or more real objects (fusion merged
  them), as a count.
- *By size* (:data:`SIZE_CLASSES`): a real object's size is the largest side of its ground-truth
  box: ``small`` < 0.3 m ≤ ``medium`` < 1.0 m ≤ ``large``. A matched node takes its object's size
  class, a node that matches nothing the class of its own box's largest side. Precision, recall
  and duplicates are then computed as above within each class (:class:`SizeClassScores`).
- Diagnostics: ``duplicates_by_category`` (the extra nodes, by the category of their object) and
  ``missed_by_category`` (seen real objects without a node, by category), largest first.

*Rooms* (on the grid of the graph's :attr:`~obsgraph.graph.scene_graph.SceneGraph.room_segmentation`).

- *Real floor*: the free cells of the house's walls-only free space
  (:func:`~obsgraph.bench.embedded_oracle.house_free_space`, the map the builder segments; sampled at the
  segmentation's cell centres) whose centre lies inside a real room's rectangle (on a shared wall
  line the room of lower index wins, as :meth:`House.room_at`). A real room's *floor region* is
  its part of the real floor; a graph room's floor region is the cells of its ``region_label``.
- *IoU* of a graph room and a real room: the number of cells in both floor regions over the
  number in either. Rooms are matched one-to-one, greedily by decreasing IoU (ties: lower graph
  region label, then lower real room index), keeping only pairs with IoU ≥ ``room_iou``
  (:func:`match_regions`).
- ``room_precision``: matched pairs / graph rooms (None without graph rooms); ``room_recall``:
  matched pairs / real rooms; ``room_f1``: their harmonic mean (:func:`f1_score`; 0 when both
  are 0, None when precision is None).
- ``room_type_accuracy``: matched pairs whose graph ``room_type`` equals the real room's type /
  matched pairs (None without pairs).
- ``floor_coverage``: real-floor cells that lie in the graph room matched to their own real room
  / real-floor cells (a real room without a match contributes 0).
- Diagnostics: ``split_rooms``, real rooms of which at least two graph rooms each hold
  ≥ :data:`FRAGMENT_SHARE` (20 %) of the floor region; ``merged_rooms``, graph rooms of which at
  least two real rooms each make up ≥ 20 % of the floor region; ``room_pairs``, the matched pairs.
- *Objects in rooms*: ``object_room_share``, the object nodes whose majority instance is a real
  object that have a room (the room layer leaves an object unassigned when its room posterior
  disagrees with the type of the region it stands in, :mod:`obsgraph.graph.rooms`; retrieval's
  room step lists only assigned objects) / such nodes; ``object_room_accuracy``, the assigned ones
  whose room is the graph room matched to their object's real room / assigned ones (an object in
  an unmatched real room counts as wrong).

*Views.*

- ``n_views``: view nodes kept; ``n_frames``: frames fused into the graph.
- ``view_room_accuracy``: among views whose camera stands inside a real room (its (x, y) in the
  room's rectangle, first room on a shared line), the fraction whose assigned room — the first of
  the view's ``room_ids``, the room the graph places its camera in when it places it — is the graph room
  matched to that real room. A view without rooms, or in a real room without a match, is wrong.
  None when no view stands in a real room. ``view_room_contains`` is the looser variant: the
  matched graph room is any of the view's ``room_ids``.
- ``size_kept``: for each seen real object, whether some kept view's frame shows it with at
  least half of its best frame count; the fraction of seen real objects for which that holds
  (None when nothing was seen). It measures whether the view layer kept a good look at each
  object, whatever the object layer made of it.

**Records** (:class:`GraphQualityRecord`): one JSON file per house and memory,
``<run>/<memory>/<seed>.json`` (atomic, checksummed writes through :class:`ResultStore`: a
damaged or edited record is moved aside and scored again), the resolved config in ``<run>/config.json`` (a
folder holding another run's settings is refused). A re-run skips stored records; a house whose
records are all stored is not opened again. :func:`summarise_graph_quality` averages the records
over houses per memory (every house counts once; metrics that are None for a house are left out of
its mean) and :func:`format_graph_quality_table` prints one row per memory.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from tqdm import tqdm

from obsgraph.bench.em_eqa import DEVELOPMENT_SEED, EmbeddedSuiteConfig, GraphFactory, cached_graph, tour_opener
from obsgraph.bench.embedded_oracle import RoomClassifierKind, check_room_classifier_kind
from obsgraph.bench.parallel import Workers, run_houses
from obsgraph.bench.results import ResultStore, aligned_table
from obsgraph.core.checks import check_fraction, check_int
from obsgraph.core.config import config_from_dict, config_to_dict
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.envs.embedded.house import House, generate_house
from obsgraph.envs.embedded.visual_oracle import VisualOracleConfig
from obsgraph.envs.recorded import RecordedEpisode
from obsgraph.graph.nodes import RoomSegmentation
from obsgraph.graph.scene_graph import ObjectNode, SceneGraph

__all__ = [
    "FRAGMENT_SHARE",
    "MEMORIES",
    "SIZE_CLASSES",
    "SizeName",
    "CategoryCount",
    "GraphQualityConfig",
    "GraphQualityRecord",
    "GraphQualityRunner",
    "GraphQualitySummary",
    "ObjectMatchScores",
    "ObjectQuality",
    "RegionMatch",
    "RoomPair",
    "RoomQuality",
    "SizeClassScores",
    "ViewQuality",
    "f1_score",
    "format_graph_quality_table",
    "match_regions",
    "score_graph",
    "score_object_matches",
    "size_class",
    "summarise_graph_quality",
    "tour_pixel_counts",
]

#: The memory kinds a graph can be built with (the graph factory's view layers).
MEMORIES: tuple[str, ...] = ("obsgraph", "3dmem")

#: Size classes by the largest side of a box: ``(name, upper bound in metres)``, ascending; the
#: last class is unbounded.
SIZE_CLASSES: tuple[tuple[SizeName, float], ...] = (("small", 0.3), ("medium", 1.0), ("large", math.inf))

#: Share of a floor region a piece must hold to count as a fragment (split and merged rooms).
FRAGMENT_SHARE = 0.2

#: The name of a size class (:data:`SIZE_CLASSES`).
SizeName = Literal["small", "medium", "large"]

_SUITE_DEFAULTS = EmbeddedSuiteConfig()


# --- configuration -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class GraphQualityConfig:
    """A graph-quality run (written resolved to ``<run>/config.json``).

    Attributes:
        houses: number of houses.
        seed: the first house seed (default: the development houses).
        rig_width: tour image width in pixels (the EM-EQA suite's default, 640).
        rig_height: tour image height in pixels.
        renderer: ``"auto"``, ``"mujoco"`` or ``"numpy"``.
        look_around_views: views taken turning in place at each room's centre.
        n_rooms: rooms per house (None: the generator's seeded draw).
        object_density: scales the preset's object density.
        house_preset: the house generator's preset, ``"default"`` or ``"hm3d"``.
        min_pixels: P, least pixels in a tour frame for a real object to count as seen (default
            :attr:`VisualOracleConfig.presence_px`).
        room_iou: least floor IoU for a graph room to match a real room, in (0, 1].
        memories: the memory kinds to build and score, in table order (:data:`MEMORIES`).
        room_classifier: where the graph factory's room types come from (``"minilm"``: the
            detected labels; ``"oracle"``: ground truth), recorded with the run.
        progress: show a progress bar.
    """

    houses: int = 10
    seed: int = DEVELOPMENT_SEED
    rig_width: int = _SUITE_DEFAULTS.rig_width
    rig_height: int = _SUITE_DEFAULTS.rig_height
    renderer: Literal["auto", "mujoco", "numpy"] = _SUITE_DEFAULTS.renderer
    look_around_views: int = _SUITE_DEFAULTS.look_around_views
    n_rooms: int | None = None
    object_density: float = _SUITE_DEFAULTS.object_density
    min_pixels: int = VisualOracleConfig().presence_px
    room_iou: float = 0.5
    memories: tuple[str, ...] = MEMORIES
    room_classifier: RoomClassifierKind = "minilm"
    progress: bool = True
    house_preset: str = "default"

    def __post_init__(self) -> None:
        check_int("GraphQualityConfig", "min_pixels", self.min_pixels, at_least=1)
        check_fraction("GraphQualityConfig", "room_iou", self.room_iou, low_open=True)
        if not self.memories:
            raise ConfigError(f"a graph-quality run needs at least one memory kind ({', '.join(MEMORIES)})")
        unknown = [m for m in self.memories if m not in MEMORIES]
        if unknown or len(set(self.memories)) != len(self.memories):
            raise ConfigError(f"memories must be distinct names among {', '.join(MEMORIES)}, got {list(self.memories)}")
        check_room_classifier_kind(self.room_classifier, "GraphQualityConfig")
        self.suite  # validates houses, seed, rig, renderer, views and the house settings

    @property
    def suite(self) -> EmbeddedSuiteConfig:
        """The embedded suite whose houses and tours this run scores (questions unused)."""
        return EmbeddedSuiteConfig(
            houses=self.houses,
            seed=self.seed,
            rig_width=self.rig_width,
            rig_height=self.rig_height,
            renderer=self.renderer,
            look_around_views=self.look_around_views,
            n_rooms=self.n_rooms,
            object_density=self.object_density,
            house_preset=self.house_preset,
        )

    @property
    def house_seeds(self) -> tuple[int, ...]:
        """The house seeds of the run, ascending."""
        return self.suite.house_seeds


# --- records -------------------------------------------------------------------------------------


def _check_fraction(owner: str, name: str, value: float | None) -> None:
    if value is not None and not (math.isfinite(value) and 0.0 <= value <= 1.0):
        raise FormatError(f"{owner}: {name} must be in [0, 1] or None, got {value}")


def _check_counts(owner: str, record: Any, names: Iterable[str]) -> None:
    for name in names:
        if getattr(record, name) < 0:
            raise FormatError(f"{owner}: {name} must be non-negative, got {getattr(record, name)}")


@dataclass(frozen=True, slots=True)
class CategoryCount:
    """A count for one object category (diagnostics)."""

    category: str
    count: int


@dataclass(frozen=True, slots=True)
class ObjectMatchScores:
    """Precision, recall and duplicates of a set of nodes against a set of real objects.

    Attributes:
        n_nodes: nodes scored.
        n_matched_nodes: nodes whose majority instance is a real object.
        n_matched_objects: distinct real objects matched by some node.
        n_seen: seen real objects.
        n_seen_found: seen real objects matched by some node.
        precision: ``n_matched_nodes / n_nodes`` (None without nodes).
        recall: ``n_seen_found / n_seen`` (None when nothing was seen).
        duplicates: ``(n_matched_nodes − n_matched_objects) / n_matched_objects`` (None when
            nothing matched).
    """

    n_nodes: int
    n_matched_nodes: int
    n_matched_objects: int
    n_seen: int
    n_seen_found: int
    precision: float | None
    recall: float | None
    duplicates: float | None


def score_object_matches(
    node_instances: Sequence[int | None], real_objects: Collection[int], seen_objects: Collection[int]
) -> ObjectMatchScores:
    """Score nodes by their majority instance ids against the real objects (module doc).

    Args:
        node_instances: each node's majority instance id (None: no vote).
        real_objects: the instance ids of the real objects.
        seen_objects: the seen ones (a subset of ``real_objects``).

    Raises:
        ConfigError: a seen object that is not a real object.

    >>> s = score_object_matches([1, 1, 2, 99, None], real_objects={1, 2, 3}, seen_objects={1, 3})
    >>> s.precision, s.recall, s.duplicates
    (0.6, 0.5, 0.5)
    """
    real = set(real_objects)
    seen = set(seen_objects)
    if not seen <= real:
        raise ConfigError(f"seen objects {sorted(seen - real)} are not among the real objects")
    matched = [i for i in node_instances if i is not None and i in real]
    objects = set(matched)
    n_nodes = len(node_instances)
    found = len(seen & objects)
    return ObjectMatchScores(
        n_nodes=n_nodes,
        n_matched_nodes=len(matched),
        n_matched_objects=len(objects),
        n_seen=len(seen),
        n_seen_found=found,
        precision=len(matched) / n_nodes if n_nodes else None,
        recall=found / len(seen) if seen else None,
        duplicates=(len(matched) - len(objects)) / len(objects) if objects else None,
    )


def size_class(largest_side_m: float) -> SizeName:
    """The :data:`SIZE_CLASSES` name of a box whose largest side is ``largest_side_m``.

    >>> size_class(0.1), size_class(0.3), size_class(2.0)
    ('small', 'medium', 'large')
    """
    if not math.isfinite(largest_side_m) or largest_side_m < 0.0:
        raise ConfigError(f"a box side must be a non-negative length, got {largest_side_m}")
    return next(name for name, bound in SIZE_CLASSES if largest_side_m < bound)


@dataclass(frozen=True, slots=True)
class SizeClassScores:
    """Object precision, recall and duplicates within one size class (module doc).

    Attributes:
        size: ``"small"``, ``"medium"`` or ``"large"``.
        n_nodes: nodes in the class.
        n_real_seen: seen real objects in the class.
        precision: as :attr:`ObjectQuality.precision`, within the class.
        recall: as :attr:`ObjectQuality.recall`, within the class.
        duplicates: as :attr:`ObjectQuality.duplicates`, within the class.
    """

    size: SizeName
    n_nodes: int
    n_real_seen: int
    precision: float | None
    recall: float | None
    duplicates: float | None

    def __post_init__(self) -> None:
        if self.size not in tuple(name for name, _ in SIZE_CLASSES):
            raise FormatError(f"unknown size class {self.size!r}")
        _check_counts(f"size {self.size}", self, ("n_nodes", "n_real_seen"))
        for name in ("precision", "recall"):
            _check_fraction(f"size {self.size}", name, getattr(self, name))
        if self.duplicates is not None and not (math.isfinite(self.duplicates) and self.duplicates >= 0.0):
            raise FormatError(f"size {self.size}: duplicates must be non-negative, got {self.duplicates}")


@dataclass(frozen=True, slots=True)
class ObjectQuality:
    """The object layer against the house's objects (module doc, *Objects*).

    Attributes:
        n_nodes: object nodes.
        n_real_objects: objects of the house.
        n_real_seen: real objects seen with at least P pixels in a tour frame.
        n_matched_nodes: nodes whose majority instance is a real object.
        n_matched_objects: distinct real objects matched.
        precision: matched nodes / nodes.
        recall: seen real objects with a node / seen real objects.
        duplicates: extra nodes per matched real object.
        label_accuracy: matched nodes labelled with their object's category / matched nodes.
        centre_error_m: mean xyz distance of matched nodes' box centres to their objects' box
            centres (metres).
        mixed_nodes: nodes whose votes name two or more real objects.
        by_size: precision, recall and duplicates per size class, in :data:`SIZE_CLASSES` order.
        duplicates_by_category: extra nodes by their object's category, largest first.
        missed_by_category: seen real objects without a node, by category, largest first.
    """

    n_nodes: int
    n_real_objects: int
    n_real_seen: int
    n_matched_nodes: int
    n_matched_objects: int
    precision: float | None
    recall: float | None
    duplicates: float | None
    label_accuracy: float | None
    centre_error_m: float | None
    mixed_nodes: int
    by_size: tuple[SizeClassScores, ...]
    duplicates_by_category: tuple[CategoryCount, ...] = ()
    missed_by_category: tuple[CategoryCount, ...] = ()

    def __post_init__(self) -> None:
        _check_counts(
            "objects",
            self,
            ("n_nodes", "n_real_objects", "n_real_seen", "n_matched_nodes", "n_matched_objects", "mixed_nodes"),
        )
        for name in ("precision", "recall", "label_accuracy"):
            _check_fraction("objects", name, getattr(self, name))
        for name in ("duplicates", "centre_error_m"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value >= 0.0):
                raise FormatError(f"objects: {name} must be non-negative or None, got {value}")

    def find_size(self, size: str) -> SizeClassScores | None:
        """The scores of size class ``size``, or None."""
        return next((s for s in self.by_size if s.size == size), None)


@dataclass(frozen=True, slots=True)
class RegionMatch:
    """One matched pair of :func:`match_regions`: predicted label, true label, their IoU."""

    predicted: int
    true: int
    iou: float


def match_regions(predicted: NDArray[np.integer], true: NDArray[np.integer], min_iou: float) -> tuple[RegionMatch, ...]:
    """Match the regions of two label grids one-to-one, greedily by decreasing IoU.

    Args:
        predicted: ``(H, W)`` labels, 0 = no region.
        true: ``(H, W)`` labels on the same grid, 0 = no region.
        min_iou: least IoU of a kept pair, in (0, 1].

    Returns:
        The pairs with IoU ≥ ``min_iou``, best first (ties: lower predicted, then lower true label).

    Raises:
        ConfigError: ``min_iou`` outside (0, 1].
        FormatError: grids of different shapes, non-integer or negative labels.

    >>> a = np.array([[1, 1, 2, 2]]); b = np.array([[1, 1, 1, 2]])
    >>> match_regions(a, b, 0.5)
    (RegionMatch(predicted=1, true=1, iou=0.6666666666666666), RegionMatch(predicted=2, true=2, iou=0.5))
    """
    if not (math.isfinite(min_iou) and 0.0 < min_iou <= 1.0):
        raise ConfigError(f"min_iou must be in (0, 1], got {min_iou}")
    p, t = np.asarray(predicted), np.asarray(true)
    if p.shape != t.shape or p.ndim != 2:
        raise FormatError(f"label grids must be 2-D and of one shape, got {p.shape} and {t.shape}")
    for grid in (p, t):
        if not np.issubdtype(grid.dtype, np.integer) or (grid.size and int(grid.min()) < 0):
            raise FormatError("region labels must be non-negative integers")
    inter, p_area, t_area = _contingency(p, t)
    pairs = []
    for i, j in zip(*np.nonzero(inter)):
        if i == 0 or j == 0:
            continue
        iou = inter[i, j] / (p_area[i] + t_area[j] - inter[i, j])
        if iou >= min_iou:
            pairs.append((-float(iou), int(i), int(j)))
    used_p: set[int] = set()
    used_t: set[int] = set()
    out = []
    for negative_iou, i, j in sorted(pairs):
        if i in used_p or j in used_t:
            continue
        used_p.add(i)
        used_t.add(j)
        out.append(RegionMatch(i, j, -negative_iou))
    return tuple(out)


def _contingency(
    p: NDArray[np.integer], t: NDArray[np.integer]
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Cell counts ``inter[i, j]`` of predicted label i and true label j, and each label's area."""
    n_p = int(p.max()) + 1 if p.size else 1
    n_t = int(t.max()) + 1 if t.size else 1
    inter = np.bincount((p.astype(np.int64) * n_t + t).ravel(), minlength=n_p * n_t).reshape(n_p, n_t)
    return inter, inter.sum(axis=1), inter.sum(axis=0)


def f1_score(precision: float | None, recall: float | None) -> float | None:
    """The harmonic mean of ``precision`` and ``recall``; 0 when both are 0, None when either is None.

    >>> f1_score(0.5, 1.0), f1_score(0.0, 0.0), f1_score(None, 1.0)
    (0.6666666666666666, 0.0, None)
    """
    if precision is None or recall is None:
        return None
    return 0.0 if precision + recall == 0.0 else 2.0 * precision * recall / (precision + recall)


@dataclass(frozen=True, slots=True)
class RoomPair:
    """A matched graph room and real room with the IoU of their floor regions."""

    graph_room: str
    real_room: int
    real_name: str
    iou: float


@dataclass(frozen=True, slots=True)
class RoomQuality:
    """The room layer against the house's rooms (module doc, *Rooms*).

    Attributes:
        n_graph_rooms: room nodes.
        n_real_rooms: rooms of the house.
        n_matched: matched pairs.
        room_precision: matched pairs / graph rooms.
        room_recall: matched pairs / real rooms.
        room_f1: harmonic mean of the two.
        room_type_accuracy: matched pairs whose types agree / matched pairs.
        floor_coverage: real floor lying in the graph room matched to its real room / real floor.
        split_rooms: real rooms that at least two graph rooms each hold ≥ 20 % of.
        merged_rooms: graph rooms that at least two real rooms each make ≥ 20 % of.
        pairs: the matched pairs, best IoU first.
        object_room_share: object nodes of a real object that the room layer assigned to a room /
            object nodes of a real object (the rest are hidden from the room step of retrieval).
        object_room_accuracy: of those assigned, the ones whose room is the graph room matched to
            their object's real room.
    """

    n_graph_rooms: int
    n_real_rooms: int
    n_matched: int
    room_precision: float | None
    room_recall: float | None
    room_f1: float | None
    room_type_accuracy: float | None
    floor_coverage: float | None
    split_rooms: int
    merged_rooms: int
    pairs: tuple[RoomPair, ...] = ()
    object_room_share: float | None = None
    object_room_accuracy: float | None = None

    def __post_init__(self) -> None:
        _check_counts("rooms", self, ("n_graph_rooms", "n_real_rooms", "n_matched", "split_rooms", "merged_rooms"))
        for name in (
            "room_precision",
            "room_recall",
            "room_f1",
            "room_type_accuracy",
            "floor_coverage",
            "object_room_share",
            "object_room_accuracy",
        ):
            _check_fraction("rooms", name, getattr(self, name))


@dataclass(frozen=True, slots=True)
class ViewQuality:
    """The view layer (module doc, *Views*).

    Attributes:
        n_views: view nodes kept.
        n_frames: frames fused into the graph.
        n_views_in_rooms: views whose camera stands inside a real room.
        view_room_accuracy: of those, the fraction whose first room is the matched graph room.
        view_room_contains: of those, the fraction whose rooms include the matched graph room.
        size_kept: seen real objects shown by a kept view with ≥ half their best frame count /
            seen real objects.
    """

    n_views: int
    n_frames: int
    n_views_in_rooms: int
    view_room_accuracy: float | None
    view_room_contains: float | None
    size_kept: float | None

    def __post_init__(self) -> None:
        _check_counts("views", self, ("n_views", "n_frames", "n_views_in_rooms"))
        for name in ("view_room_accuracy", "view_room_contains", "size_kept"):
            _check_fraction("views", name, getattr(self, name))


@dataclass(frozen=True, slots=True)
class GraphQualityRecord:
    """The scores of one house's graph under one memory kind (one JSON file).

    Attributes:
        house_seed: the house.
        memory: the memory kind the graph was built with.
        room_classifier: the room classifier of the build.
        objects: object-layer scores.
        rooms: room-layer scores.
        views: view-layer scores.
        build_s: seconds the graph took to build (0 when it was read from the run's cache).
        score_s: seconds the scoring took.
    """

    house_seed: int
    memory: str
    room_classifier: str
    objects: ObjectQuality
    rooms: RoomQuality
    views: ViewQuality
    build_s: float = 0.0
    score_s: float = 0.0

    def __post_init__(self) -> None:
        if self.memory not in MEMORIES:
            raise FormatError(f"house {self.house_seed}: unknown memory {self.memory!r}; known: {', '.join(MEMORIES)}")

    def to_json_dict(self) -> dict[str, Any]:
        """The record as plain JSON data."""
        return config_to_dict(self)

    @classmethod
    def from_json_dict(cls, data: Mapping[str, Any]) -> GraphQualityRecord:
        """Parse :meth:`to_json_dict` output; raises :class:`FormatError` on a malformed record."""
        try:
            return config_from_dict(cls, dict(data))
        except ConfigError as exc:
            raise FormatError(f"malformed graph-quality record: {exc}") from exc


# --- scoring -------------------------------------------------------------------------------------


def tour_pixel_counts(episode: RecordedEpisode, object_ids: Collection[int]) -> dict[int, dict[int, int]]:
    """Pixels of each of ``object_ids`` in each frame of ``episode``: frame index -> {instance id: pixels}
    (objects absent from a frame are left out).

    Raises:
        ConfigError: the episode has no instance ids.
    """
    if not episode.has_instance_ids:
        raise ConfigError("the graph-quality benchmark needs an episode with instance ids (an embedded tour)")
    wanted = np.array(sorted(set(object_ids)), dtype=np.int64)
    counts: dict[int, dict[int, int]] = {}
    for observation in episode:
        ids = observation.instance_ids
        if ids is None:
            raise ConfigError(f"frame {observation.frame_index} of the episode has no instance ids")
        values, n = np.unique(ids, return_counts=True)
        keep = np.isin(values, wanted)
        counts[observation.frame_index] = {int(v): int(c) for v, c in zip(values[keep], n[keep])}
    return counts


def _largest_side(bbox_min: Any, bbox_max: Any) -> float:
    return float(np.max(np.asarray(bbox_max, np.float64) - np.asarray(bbox_min, np.float64)))


def _counted(counter: Counter[str]) -> tuple[CategoryCount, ...]:
    return tuple(CategoryCount(c, n) for c, n in sorted(counter.items(), key=lambda item: (-item[1], item[0])) if n)


def _object_quality(graph: SceneGraph, house: House, best_px: Mapping[int, int], min_pixels: int) -> ObjectQuality:
    objects = {o.instance_id: o for o in house.objects}
    seen = {i for i, px in best_px.items() if px >= min_pixels and i in objects}
    nodes: list[ObjectNode] = list(graph.objects.values())
    majority = [n.instance_id if n.instance_id in objects else None for n in nodes]
    overall = score_object_matches(majority, objects, seen)
    matched = [(n, objects[i]) for n, i in zip(nodes, majority) if i is not None]
    labels = sum(n.label == o.category for n, o in matched)
    errors = [
        float(np.linalg.norm(n.center - (np.asarray(o.bbox_min) + np.asarray(o.bbox_max)) / 2.0)) for n, o in matched
    ]
    mixed = sum(len({v.instance_id for v in n.instance_votes if v.instance_id in objects}) >= 2 for n in nodes)
    object_size = {i: size_class(_largest_side(o.bbox_min, o.bbox_max)) for i, o in objects.items()}
    node_size = [
        object_size[i] if i is not None else size_class(_largest_side(n.bbox_min, n.bbox_max))
        for n, i in zip(nodes, majority)
    ]
    by_size = []
    for name, _ in SIZE_CLASSES:
        in_class = {i for i, s in object_size.items() if s == name}
        scores = score_object_matches([i for i, s in zip(majority, node_size) if s == name], in_class, seen & in_class)
        by_size.append(
            SizeClassScores(name, scores.n_nodes, scores.n_seen, scores.precision, scores.recall, scores.duplicates)
        )
    per_object = Counter(i for i in majority if i is not None)
    duplicates = Counter({objects[i].category: 0 for i in per_object})
    for i, k in per_object.items():
        duplicates[objects[i].category] += k - 1
    missed = Counter(objects[i].category for i in seen if i not in per_object)
    return ObjectQuality(
        n_nodes=overall.n_nodes,
        n_real_objects=len(objects),
        n_real_seen=len(seen),
        n_matched_nodes=overall.n_matched_nodes,
        n_matched_objects=overall.n_matched_objects,
        precision=overall.precision,
        recall=overall.recall,
        duplicates=overall.duplicates,
        label_accuracy=labels / len(matched) if matched else None,
        centre_error_m=float(np.mean(errors)) if errors else None,
        mixed_nodes=int(mixed),
        by_size=tuple(by_size),
        duplicates_by_category=_counted(duplicates),
        missed_by_category=_counted(missed),
    )


def _room_grid(graph: SceneGraph, house: House) -> tuple[RoomSegmentation, NDArray[np.bool_]]:
    """The segmentation (an empty one on the house's free-space grid when the graph has none) and
    the house's walls-only free space sampled at its cell centres."""
    from obsgraph.bench.embedded_oracle import FREE_SPACE_CELL_M, house_free_space

    segmentation = graph.room_segmentation
    cell = FREE_SPACE_CELL_M if segmentation is None else segmentation.cell_size_m
    free_map = house_free_space(house, cell)
    free_mask = np.asarray(free_map.free_mask, bool)
    if segmentation is None:
        return RoomSegmentation(np.zeros(free_mask.shape, np.int32), cell, free_map.origin_xy), free_mask
    same = (
        free_mask.shape == segmentation.shape
        and float(free_map.cell_size_m) == segmentation.cell_size_m
        and np.allclose(free_map.origin_xy, segmentation.origin_xy)
    )
    if same:
        return segmentation, free_mask
    rows, cols = np.indices(segmentation.shape)
    centres = segmentation.cell_centers_xy(rows.ravel(), cols.ravel())
    c = np.floor((centres[:, 0] - free_map.origin_xy[0]) / free_map.cell_size_m).astype(np.intp)
    r = np.floor((centres[:, 1] - free_map.origin_xy[1]) / free_map.cell_size_m).astype(np.intp)
    inside = (r >= 0) & (r < free_mask.shape[0]) & (c >= 0) & (c < free_mask.shape[1])
    sampled = np.zeros(len(centres), bool)
    sampled[inside] = free_mask[r[inside], c[inside]]
    return segmentation, sampled.reshape(segmentation.shape)


def _real_room_labels(house: House, xy: NDArray[np.float64]) -> NDArray[np.int32]:
    """Real room index + 1 of each ``(..., 2)`` point (first room on a shared line), 0 outside every room."""
    labels = np.zeros(xy.shape[:-1], np.int32)
    for room in reversed(house.rooms):
        labels[room.contains(xy)] = room.index + 1
    return labels


def _room_quality(graph: SceneGraph, house: House, room_iou: float) -> tuple[RoomQuality, dict[int, str]]:
    segmentation, free = _room_grid(graph, house)
    rows, cols = np.indices(segmentation.shape)
    centres = segmentation.cell_centers_xy(rows, cols)
    real = np.where(free, _real_room_labels(house, centres), 0)
    predicted = np.where(segmentation.labels > 0, segmentation.labels, 0)
    room_of_label = {room.region_label: room for room in graph.rooms.values()}
    # Regions with no room node never match: blank them.
    predicted = np.where(np.isin(predicted, list(room_of_label)), predicted, 0)
    matches = match_regions(predicted, real, room_iou)
    pairs = tuple(
        RoomPair(str(room_of_label[m.predicted].id), m.true - 1, house.rooms[m.true - 1].name, m.iou) for m in matches
    )
    inter, p_area, t_area = _contingency(predicted, real)
    real_floor = int(t_area[1:].sum())
    covered = sum(int(inter[m.predicted, m.true]) for m in matches)
    split = sum(
        int(np.count_nonzero(inter[1:, j] >= FRAGMENT_SHARE * t_area[j])) >= 2
        for j in range(1, inter.shape[1])
        if t_area[j]
    )
    merged = sum(
        int(np.count_nonzero(inter[i, 1:] >= FRAGMENT_SHARE * p_area[i])) >= 2
        for i in range(1, inter.shape[0])
        if p_area[i]
    )
    n_graph, n_real = len(graph.rooms), len(house.rooms)
    precision = len(matches) / n_graph if n_graph else None
    recall = len(matches) / n_real if n_real else None
    types = sum(room_of_label[m.predicted].room_type == house.rooms[m.true - 1].room_type for m in matches)
    graph_room_of_real = {p.real_room: p.graph_room for p in pairs}
    real_objects = {o.instance_id: o for o in house.objects}
    of_real = [(n, real_objects[n.instance_id]) for n in graph.objects.values() if n.instance_id in real_objects]
    assigned = [(n, o) for n, o in of_real if n.room_id is not None]
    in_true_room = sum(str(n.room_id) == graph_room_of_real.get(o.room_index) for n, o in assigned)
    quality = RoomQuality(
        n_graph_rooms=n_graph,
        n_real_rooms=n_real,
        n_matched=len(matches),
        room_precision=precision,
        room_recall=recall,
        room_f1=f1_score(precision, recall),
        room_type_accuracy=types / len(matches) if matches else None,
        floor_coverage=covered / real_floor if real_floor else None,
        split_rooms=int(split),
        merged_rooms=int(merged),
        pairs=pairs,
        object_room_share=len(assigned) / len(of_real) if of_real else None,
        object_room_accuracy=in_true_room / len(assigned) if assigned else None,
    )
    return quality, graph_room_of_real


def _view_quality(
    graph: SceneGraph,
    house: House,
    graph_room_of_real: Mapping[int, str],
    pixels: Mapping[int, Mapping[int, int]],
    best_px: Mapping[int, int],
    seen: Collection[int],
) -> ViewQuality:
    in_rooms = first = anywhere = 0
    for view in graph.views.values():
        label = int(_real_room_labels(house, np.asarray(view.camera_position[:2], np.float64)))
        if label == 0:
            continue
        in_rooms += 1
        target = graph_room_of_real.get(label - 1)
        rooms = [str(r) for r in view.room_ids]
        first += target is not None and bool(rooms) and rooms[0] == target
        anywhere += target is not None and target in rooms
    kept = [pixels.get(view.frame_index, {}) for view in graph.views.values()]
    kept_well = sum(any(frame.get(i, 0) >= 0.5 * best_px[i] for frame in kept) for i in seen)
    return ViewQuality(
        n_views=len(graph.views),
        n_frames=graph.n_frames_seen,
        n_views_in_rooms=in_rooms,
        view_room_accuracy=first / in_rooms if in_rooms else None,
        view_room_contains=anywhere / in_rooms if in_rooms else None,
        size_kept=kept_well / len(seen) if seen else None,
    )


def score_graph(
    graph: SceneGraph,
    house: House,
    pixels: Mapping[int, Mapping[int, int]],
    memory: str,
    config: GraphQualityConfig = GraphQualityConfig(),
    build_s: float = 0.0,
) -> GraphQualityRecord:
    """Score ``graph`` against ``house`` (module doc).

    Args:
        graph: the scene graph built from the house's tour.
        house: the house.
        pixels: the tour's pixel counts (:func:`tour_pixel_counts` over the house's objects).
        memory: the memory kind the graph was built with.
        config: P, the room IoU and the room classifier recorded.
        build_s: seconds the build took, recorded.

    Raises:
        ConfigError: the graph has object nodes but none carries instance votes (it was not built
            with the oracle detector, so its nodes cannot be matched with objects).
    """
    started = time.perf_counter()
    if graph.objects and not any(n.instance_votes for n in graph.objects.values()):
        raise ConfigError(
            "the graph's object nodes carry no instance votes, so they cannot be matched with the "
            "house's objects; build the graph with the oracle detector (--detector oracle)"
        )
    objects = {o.instance_id for o in house.objects}
    best_px: dict[int, int] = {}
    for frame in pixels.values():
        for i, n in frame.items():
            if i in objects:
                best_px[i] = max(best_px.get(i, 0), int(n))
    seen = {i for i, n in best_px.items() if n >= config.min_pixels}
    object_quality = _object_quality(graph, house, best_px, config.min_pixels)
    room_quality, graph_room_of_real = _room_quality(graph, house, config.room_iou)
    view_quality = _view_quality(graph, house, graph_room_of_real, pixels, best_px, seen)
    return GraphQualityRecord(
        house.seed,
        memory,
        config.room_classifier,
        object_quality,
        room_quality,
        view_quality,
        build_s=float(build_s),
        score_s=time.perf_counter() - started,
    )


# --- the runner ----------------------------------------------------------------------------------


class GraphQualityRunner:
    """Runs a :class:`GraphQualityConfig` into a run folder, resumably (module doc).

    Args:
        config: the run.
        out: the run folder.
        graph_factory: builds a scene graph from an episode and a memory kind (once per house and
            memory; the graph is cached in the run folder).
    """

    def __init__(self, config: GraphQualityConfig, out: str | Path, graph_factory: GraphFactory) -> None:
        self.config = config
        self.store = ResultStore(out)
        self._graph_factory = graph_factory
        #: Whether a house's tour shows its own bar below the run's (a sequential run with progress).
        self._phase_bars = False

    def __repr__(self) -> str:
        return f"GraphQualityRunner({self.store.root}, memories={list(self.config.memories)})"

    def run(self, workers: Workers = Workers(), rebuild: Callable[[], GraphQualityRunner] | None = None) -> int:
        """Score every (house, memory) not stored yet; returns how many records were made now
        (the folder is claimed while it runs: :meth:`ResultStore.lock`). Houses run where
        ``workers`` says, a parallel run on the runners ``rebuild`` makes (:mod:`obsgraph.bench.parallel`)."""
        with self.store.lock():
            self._phase_bars = self.config.progress and workers.sequential
            document = config_to_dict(self.config)
            document["methods"] = list(document.pop("memories"))
            self.store.write_config(document)
            todo = [(str(seed), n) for seed in self.config.suite.house_seeds if (n := len(self._pending(seed)))]
            with tqdm(
                total=sum(n for _, n in todo), desc="graph quality", unit="graph", disable=not self.config.progress
            ) as bar:
                return run_houses([house for house, _ in todo], self, workers, rebuild, bar)

    def run_house(self, house: str, bar: tqdm | None = None) -> int:
        """Score the house's graphs not stored yet (the seed as a string; the folder must be
        claimed by this run); returns how many records were made."""
        seed, suite = int(house), self.config.suite
        pending = self._pending(seed)
        if not pending:
            return 0
        spec = generate_house(seed, suite.house_config)
        folder = self.store.root / "houses" / house
        if bar is not None:
            bar.set_postfix_str(f"house {house}: tour")
        episode = tour_opener(spec, folder / "tour", suite, progress=self._phase_bars)()
        pixels = tour_pixel_counts(episode, [o.instance_id for o in spec.objects])
        for memory in pending:
            if bar is not None:
                bar.set_postfix_str(f"house {house}: {memory} graph")
            graph, build_s = self._graph(folder / f"graph-{memory}", episode, memory)
            record = score_graph(graph, spec, pixels, memory, self.config, build_s)
            self.store.write_record(memory, house, record.to_json_dict())
            if bar is not None:
                bar.update(1)
        return len(pending)

    def _pending(self, seed: int) -> list[str]:
        return [m for m in self.config.memories if not self.store.has(m, str(seed))]

    def results(self) -> dict[str, tuple[GraphQualityRecord, ...]]:
        """The intact stored records of the config's memories and houses, by memory in table order,
        by seed (checksummed: a damaged or edited record is moved aside and scored again on
        resume, :meth:`ResultStore.read_records`)."""
        seeds = set(self.config.house_seeds)
        out: dict[str, tuple[GraphQualityRecord, ...]] = {}
        for memory in self.config.memories:
            records = self.store.read_records(memory, GraphQualityRecord.from_json_dict)
            out[memory] = tuple(sorted((r for r in records if r.house_seed in seeds), key=lambda r: r.house_seed))
        return out

    def _graph(self, folder: Path, episode: RecordedEpisode, memory: str) -> tuple[SceneGraph, float]:
        build_s = 0.0

        def build() -> SceneGraph:
            nonlocal build_s
            started = time.perf_counter()
            graph = self._graph_factory(episode, memory)  # type: ignore[arg-type]  # one of MEMORIES (config)
            build_s = time.perf_counter() - started
            return graph

        return cached_graph(folder, build), build_s


# --- summary -------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class GraphQualitySummary:
    """One memory's records averaged over houses (each house once; None values left out of a mean,
    a mean over no value is None). Fields are the means of the record fields of the same name
    (:class:`ObjectQuality`, :class:`RoomQuality`, :class:`ViewQuality`); ``by_size`` averages
    each size class's scores; the category diagnostics are summed over houses."""

    memory: str
    n_houses: int
    n_nodes: float
    n_real_seen: float
    precision: float | None
    recall: float | None
    duplicates: float | None
    label_accuracy: float | None
    centre_error_m: float | None
    mixed_nodes: float
    by_size: tuple[SizeClassScores, ...]
    n_graph_rooms: float
    n_real_rooms: float
    room_precision: float | None
    room_recall: float | None
    room_f1: float | None
    room_type_accuracy: float | None
    floor_coverage: float | None
    split_rooms: float
    merged_rooms: float
    object_room_share: float | None
    object_room_accuracy: float | None
    n_views: float
    n_frames: float
    view_room_accuracy: float | None
    view_room_contains: float | None
    size_kept: float | None
    build_s: float
    duplicates_by_category: tuple[CategoryCount, ...] = ()
    missed_by_category: tuple[CategoryCount, ...] = ()


def _mean(values: Iterable[float | None]) -> float | None:
    kept = [float(v) for v in values if v is not None]
    return float(np.mean(kept)) if kept else None


def summarise_graph_quality(
    records_by_memory: Mapping[str, Sequence[GraphQualityRecord]],
) -> tuple[GraphQualitySummary, ...]:
    """One :class:`GraphQualitySummary` per memory with records, in the mapping's order.

    Raises:
        FormatError: a house appears twice among one memory's records, or a record of another
            memory is filed under it.
    """
    summaries = []
    for memory, records in records_by_memory.items():
        if not records:
            continue
        seeds = [r.house_seed for r in records]
        if len(set(seeds)) != len(seeds):
            raise FormatError(f"a house appears twice among the {memory} records")
        if any(r.memory != memory for r in records):
            raise FormatError(f"a record of another memory is filed under {memory}")
        objects = [r.objects for r in records]
        rooms = [r.rooms for r in records]
        views = [r.views for r in records]

        def mean_of(items: Sequence[Any], name: str) -> float | None:
            return _mean(getattr(item, name) for item in items)

        def count_of(items: Sequence[Any], name: str) -> float:
            return float(np.mean([getattr(item, name) for item in items]))

        by_size = []
        for name, _ in SIZE_CLASSES:
            classes = [s for o in objects for s in o.by_size if s.size == name]
            if classes:
                by_size.append(
                    SizeClassScores(
                        name,
                        round(count_of(classes, "n_nodes")),
                        round(count_of(classes, "n_real_seen")),
                        mean_of(classes, "precision"),
                        mean_of(classes, "recall"),
                        mean_of(classes, "duplicates"),
                    )
                )
        duplicates: Counter[str] = Counter()
        missed: Counter[str] = Counter()
        for o in objects:
            duplicates.update({c.category: c.count for c in o.duplicates_by_category})
            missed.update({c.category: c.count for c in o.missed_by_category})
        summaries.append(
            GraphQualitySummary(
                memory=memory,
                n_houses=len(records),
                n_nodes=count_of(objects, "n_nodes"),
                n_real_seen=count_of(objects, "n_real_seen"),
                precision=mean_of(objects, "precision"),
                recall=mean_of(objects, "recall"),
                duplicates=mean_of(objects, "duplicates"),
                label_accuracy=mean_of(objects, "label_accuracy"),
                centre_error_m=mean_of(objects, "centre_error_m"),
                mixed_nodes=count_of(objects, "mixed_nodes"),
                by_size=tuple(by_size),
                n_graph_rooms=count_of(rooms, "n_graph_rooms"),
                n_real_rooms=count_of(rooms, "n_real_rooms"),
                room_precision=mean_of(rooms, "room_precision"),
                room_recall=mean_of(rooms, "room_recall"),
                room_f1=mean_of(rooms, "room_f1"),
                room_type_accuracy=mean_of(rooms, "room_type_accuracy"),
                floor_coverage=mean_of(rooms, "floor_coverage"),
                split_rooms=count_of(rooms, "split_rooms"),
                merged_rooms=count_of(rooms, "merged_rooms"),
                object_room_share=mean_of(rooms, "object_room_share"),
                object_room_accuracy=mean_of(rooms, "object_room_accuracy"),
                n_views=count_of(views, "n_views"),
                n_frames=count_of(views, "n_frames"),
                view_room_accuracy=mean_of(views, "view_room_accuracy"),
                view_room_contains=mean_of(views, "view_room_contains"),
                size_kept=mean_of(views, "size_kept"),
                build_s=count_of(records, "build_s"),
                duplicates_by_category=_counted(duplicates),
                missed_by_category=_counted(missed),
            )
        )
    return tuple(summaries)


def _cell(value: float | None, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def format_graph_quality_table(summaries: Sequence[GraphQualitySummary], top_categories: int = 3) -> str:
    """The summaries as an aligned plain-text table, one row per memory (fractions in [0, 1]),
    with a legend and, per memory, the categories with the most duplicates and misses.

    Columns: houses; object nodes and seen real objects per house; object precision, recall,
    duplicates (``dup``), label accuracy, centre error (m, xyz); precision/recall/duplicates per
    size class (``S``/``M``/``L`` ``P/R/D``); graph and real rooms per house; room precision,
    recall, F1, type accuracy, floor coverage, split and merged rooms per house; the share of object
    nodes with a room (``obj room``) and, in brackets, the share of those in their true room; views
    and frames per house; view-room accuracy (first room; any room in brackets); size kept.
    """
    if not summaries:
        return "no results"
    sizes = [name for name, _ in SIZE_CLASSES]
    header = [
        "memory",
        "houses",
        "nodes",
        "seen",
        "obj P",
        "obj R",
        "dup",
        "label",
        "ctr m",
        *[f"{name[0].upper()} P/R/D" for name in sizes],
        "rooms g/r",
        "room P",
        "room R",
        "room F1",
        "type",
        "floor",
        "split/merged",
        "obj room",
        "views",
        "frames",
        "view room",
        "size kept",
    ]
    rows = []
    for s in summaries:
        per_size = []
        for name in sizes:
            found = next((c for c in s.by_size if c.size == name), None)
            per_size.append(
                "-" if found is None else f"{_cell(found.precision)}/{_cell(found.recall)}/{_cell(found.duplicates)}"
            )
        rows.append(
            [
                s.memory,
                str(s.n_houses),
                f"{s.n_nodes:.1f}",
                f"{s.n_real_seen:.1f}",
                _cell(s.precision),
                _cell(s.recall),
                _cell(s.duplicates),
                _cell(s.label_accuracy),
                _cell(s.centre_error_m),
                *per_size,
                f"{s.n_graph_rooms:.1f}/{s.n_real_rooms:.1f}",
                _cell(s.room_precision),
                _cell(s.room_recall),
                _cell(s.room_f1),
                _cell(s.room_type_accuracy),
                _cell(s.floor_coverage),
                f"{s.split_rooms:.1f}/{s.merged_rooms:.1f}",
                f"{_cell(s.object_room_share)} [{_cell(s.object_room_accuracy)}]",
                f"{s.n_views:.1f}",
                f"{s.n_frames:.1f}",
                f"{_cell(s.view_room_accuracy)} [{_cell(s.view_room_contains)}]",
                _cell(s.size_kept),
            ]
        )
    lines = [
        aligned_table(header, rows),
        "S/M/L: objects < 0.3 m, < 1.0 m, >= 1.0 m across; counts are per house; ctr m: xyz centre error",
    ]
    for s in summaries:
        dup = ", ".join(f"{c.category} {c.count}" for c in s.duplicates_by_category[:top_categories]) or "none"
        missed = ", ".join(f"{c.category} {c.count}" for c in s.missed_by_category[:top_categories]) or "none"
        lines.append(f"{s.memory}: most duplicated {dup}; most missed {missed} (totals over houses)")
    return "\n".join(lines)
