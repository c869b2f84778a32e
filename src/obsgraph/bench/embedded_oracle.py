"""Oracle perception and eyes for embedded houses: the same for every method (DESIGN §8).

:func:`embedded_perception` wires, for one :class:`~obsgraph.envs.embedded.house.House`:

- the **detector**: :class:`~obsgraph.perception.oracle.OracleDetector` over the house's
  instance labels, with the catalog's confusion groups (used only when the detector's
  ``confusion_rate`` is positive);
- the **room classifier** the graph builder calls for each new view, adapted to the builder's
  ``RoomQuery`` callable: by default (``room_classifier="minilm"``) rooms come from the pixels,
  as a real system's would: :class:`~obsgraph.perception.rooms.MiniLMRoomClassifier` on the
  labels the detector found in the view. ``"oracle"``
  (:class:`~obsgraph.perception.rooms.OracleRoomClassifier`) reads each detected instance's
  ground-truth room type, more than the pixels show (an object seen through a doorway still gets
  its true room): kept for ablation, reported beside the default;
- the **segmenter** of view refinement: :class:`~obsgraph.perception.segmentation.OracleSegmenter`
  over the instance labels, with each object's colour as an attribute phrase;
- the **free space** of the room segmentation when a graph is built from an embedded tour
  (:func:`house_free_space`): the floor the walls leave free, read from the house;
- the **visual answerer** of the offline reasoner: :class:`OracleVisualAnswerer`, the
  :class:`~obsgraph.envs.embedded.visual_oracle.VisualOracle` behind the reasoning layer's
  :class:`~obsgraph.reasoning.reasoner.VisualAnswerer` protocol.

:class:`OracleVisualAnswerer` knows the questions it may be asked (the oracle reads a question's
:class:`~obsgraph.envs.embedded.questions.QuestionSpec`, not its text) and finds the one whose
text is the task's. Each evidence view with instance ids becomes an oracle ``"view"`` image, each
object crop with instance ids a ``"crop"`` image (images without instance ids are not shown: the
oracle cannot see them). The oracle's answer, confidence, reason and limitation pass through (its
limitation vocabulary is the reasoning layer's: ``"too_small"`` when it saw the target with too
few pixels, ``"needs_context"`` when it saw it out of context); the view id is that of the first
view the answer was read from. Search tasks are not answered by this oracle (it reads questions):
it says it cannot tell.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
from numpy.typing import NDArray

from obsgraph.core.checks import check_choice
from obsgraph.core.config import config_to_dict
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.registry import DETECTORS, ROOM_CLASSIFIERS, SEGMENTERS
from obsgraph.core.segmentation import Segmenter
from obsgraph.core.vocabulary import DEFAULT_ROOM_TYPES
from obsgraph.envs.embedded.catalog import CATEGORIES, BackgroundKind
from obsgraph.envs.embedded.house import GroundTruthTable, House
from obsgraph.envs.embedded.navigation import NavGrid, NavGridConfig
from obsgraph.envs.embedded.questions import EmbeddedQuestion, QuestionSpec
from obsgraph.envs.embedded.visual_oracle import OracleImage, VisualOracle, VisualOracleConfig
from obsgraph.graph.builder import FreeSpaceMap, RoomClassifierFn, RoomQuery
from obsgraph.perception.oracle import OracleConfig, OracleDetector
from obsgraph.perception.rooms import (
    OracleRoomClassifierConfig,
    RoomClassifier,
    RoomPrediction,
)
from obsgraph.perception.segmentation import OracleSegmenterConfig
from obsgraph.reasoning.reasoner import Evidence, Task, VisualAnswer

__all__ = [
    "FREE_SPACE_CELL_M",
    "ROOM_CLASSIFIER_KINDS",
    "RoomClassifierKind",
    "EmbeddedPerception",
    "EmbeddedPerceptionConfig",
    "OracleVisualAnswerer",
    "as_room_query_fn",
    "check_room_classifier_kind",
    "embedded_perception",
    "ground_truth_room_types",
    "house_free_space",
]

#: Where the room layer's types come from: ``"minilm"`` (the detected labels, as a real system's)
#: or ``"oracle"`` (each instance's ground-truth room type, an ablation).
RoomClassifierKind = Literal["minilm", "oracle"]
#: The accepted :data:`RoomClassifierKind` values.
ROOM_CLASSIFIER_KINDS: tuple[str, ...] = get_args(RoomClassifierKind)

#: Cell of the walls-only free space of an embedded house (the navigation grid's default).
FREE_SPACE_CELL_M = 0.05
#: Box parts whose bottom is above this height do not block the floor (lintels, window frames).
_WALL_MAX_BOTTOM_Z_M = 1.5


class OracleVisualAnswerer:
    """The visual oracle as the offline reasoner's eyes (module docstring).

    It knows what each question asks by its exact text: the spec of a generated question, or one
    given directly (a question a person wrote, as :mod:`~obsgraph.envs.embedded.question_parser`
    read it). The oracle reads only the spec and the images, never an answer.

    Args:
        oracle: the house's visual oracle.
        questions: the generated questions tasks may ask.
        specs: further questions by text, with what each asks.

    Raises:
        FormatError: two questions share a text.
    """

    def __init__(
        self,
        oracle: VisualOracle,
        questions: Sequence[EmbeddedQuestion] = (),
        specs: Mapping[str, QuestionSpec] | None = None,
    ) -> None:
        self._oracle = oracle
        self._specs: dict[str, QuestionSpec] = {}
        for text, spec in [*((q.text, q.spec) for q in questions), *(specs or {}).items()]:
            if text in self._specs:
                raise FormatError(f"two questions share the text {text!r}")
            self._specs[text] = spec

    def __repr__(self) -> str:
        return f"OracleVisualAnswerer({self._oracle!r}, {len(self._specs)} questions)"

    def spec_of(self, task: Task) -> QuestionSpec:
        """What the question whose text is ``task``'s asks; raises :class:`ConfigError` for an
        unknown one."""
        spec = self._specs.get(task.text)
        if spec is None:
            raise ConfigError(f"the oracle visual answerer was not given the question {task.text!r}")
        return spec

    def describe_goal(self, task: Task) -> str | None:
        """None: this answerer reads questions, which have no goal image."""
        return None

    def describe_image(self, image: NDArray[np.uint8], instance_ids: NDArray[np.int32] | None) -> tuple[str, ...]:
        """The categories the oracle recognises in ``image`` (:meth:`VisualOracle.objects_shown`),
        largest first; empty for an image without instance ids (the oracle cannot see it)."""
        if instance_ids is None:
            return ()
        return self._oracle.objects_shown(OracleImage(image, instance_ids, "view"))

    def answer(self, task: Task, evidence: Evidence) -> VisualAnswer:
        """What the oracle reads from ``evidence``'s images about ``task`` (module docstring)."""
        if task.is_search:
            return VisualAnswer(None, 0.0, "the embedded visual oracle answers questions, not searches")
        spec = self.spec_of(task)
        images: list[OracleImage] = []
        sources: list[str | None] = []
        for view in evidence.views:
            if view.image is not None and view.instance_ids is not None:
                images.append(OracleImage(view.image, view.instance_ids, "view"))
                sources.append(view.view_id)
        for obj in evidence.objects:
            if obj.crop is not None and obj.crop_instance_ids is not None:
                images.append(OracleImage(obj.crop, obj.crop_instance_ids, "crop"))
                sources.append(None)
        if not images:
            return VisualAnswer(None, 0.0, "no image with instance ids in the evidence")
        reply = self._oracle.answer(spec, images)
        view_id = next((sources[i] for i in reply.image_indices if sources[i] is not None), None)
        return VisualAnswer(
            reply.answer, reply.confidence if reply.answer is not None else 0.0, reply.reason, reply.limitation, view_id
        )


@dataclass(frozen=True, slots=True)
class EmbeddedPerceptionConfig:
    """Settings of the oracle components of :func:`embedded_perception`.

    Attributes:
        detector: the oracle detector's filters and noise.
        room_classifier: ``"minilm"`` (rooms from the detected labels, the default) or
            ``"oracle"`` (ground-truth room types).
        oracle_rooms: the oracle room classifier's noise (``room_classifier="oracle"``).
        segmenter: the oracle segmenter's settings.
        visual_oracle: the visual oracle's pixel thresholds.
        room_types: the room types of the room layer (the builder's ``rooms.room_types``).
    """

    detector: OracleConfig = OracleConfig()
    room_classifier: RoomClassifierKind = "minilm"
    oracle_rooms: OracleRoomClassifierConfig = OracleRoomClassifierConfig()
    segmenter: OracleSegmenterConfig = OracleSegmenterConfig()
    visual_oracle: VisualOracleConfig = VisualOracleConfig()
    room_types: tuple[str, ...] = DEFAULT_ROOM_TYPES

    def __post_init__(self) -> None:
        check_room_classifier_kind(self.room_classifier, "EmbeddedPerceptionConfig")


@dataclass(frozen=True, slots=True, eq=False)
class EmbeddedPerception:
    """The oracle components for one house (module docstring).

    Attributes:
        detector: the oracle detector.
        room_classifier: the builder's room classifier callable (``RoomQuery -> RoomPrediction``).
        segmenter: the oracle segmenter.
        visual_answerer: the offline reasoner's eyes.
    """

    detector: OracleDetector
    room_classifier: RoomClassifierFn
    segmenter: Segmenter
    visual_answerer: OracleVisualAnswerer


def embedded_perception(
    house: House, questions: Sequence[EmbeddedQuestion], config: EmbeddedPerceptionConfig | None = None
) -> EmbeddedPerception:
    """The oracle detector, room classifier, segmenter and visual answerer of ``house``."""
    config = EmbeddedPerceptionConfig() if config is None else config
    table = house.ground_truth()
    confusions = {c.name: c.similar for c in CATEGORIES if c.similar}
    detector = DETECTORS.create(
        "oracle", labels=house.instance_labels, confusions=confusions, **config_to_dict(config.detector)
    )
    context = {"room_types": config.room_types, "room_type_of_instance": ground_truth_room_types(table)}
    settings = config_to_dict(config.oracle_rooms) if config.room_classifier == "oracle" else {}
    classifier: RoomClassifier = ROOM_CLASSIFIERS.create_given(config.room_classifier, context, **settings)
    segmenter = SEGMENTERS.create(
        "oracle",
        labels=house.instance_labels,
        attributes={o.instance_id: (o.colour,) for o in table.objects},
        **config_to_dict(config.segmenter),
    )
    answerer = OracleVisualAnswerer(VisualOracle(table, config.visual_oracle), questions)
    return EmbeddedPerception(detector, as_room_query_fn(classifier), segmenter, answerer)


def check_room_classifier_kind(kind: object, owner: str) -> None:
    """Raise :class:`ConfigError` unless ``kind`` is a :data:`RoomClassifierKind` (``owner``
    names the config in the message)."""
    check_choice(owner, "room_classifier", kind, ROOM_CLASSIFIER_KINDS)


def ground_truth_room_types(table: GroundTruthTable) -> dict[int, str]:
    """The room type of each object instance of ``table`` (the ``room_type_of_instance`` of the
    oracle room classifier)."""
    type_of_room = {room.index: room.room_type for room in table.rooms}
    return {o.instance_id: type_of_room[o.room_index] for o in table.objects}


def as_room_query_fn(classifier: RoomClassifier) -> RoomClassifierFn:
    """``classifier`` as the graph builder's room query callable (``RoomQuery -> RoomPrediction``)."""

    def classify(query: RoomQuery) -> RoomPrediction:
        return classifier.classify(
            query.object_labels, query.rgb, view_index=query.frame_index, view_instance_ids=query.instance_ids
        )

    return classify


def house_free_space(house: House, cell_size_m: float = FREE_SPACE_CELL_M) -> FreeSpaceMap:
    """The floor of ``house`` that its walls and door frames leave free, on a ``cell_size_m`` grid
    over :attr:`House.bounds_xy` (rows along y): the walls-only free space the room segmentation
    wants (furniture narrows passages and would split rooms). Cells whose centre lies outside the
    walls' extent are not floor: the house's bounds reach past its outer walls (window frames
    stand out of them), and that strip would otherwise become a room of its own, or join the
    hallway through an open front door."""
    structure = (BackgroundKind.WALL, BackgroundKind.DOOR_FRAME)
    footprints = [
        (p.min_corner[0], p.min_corner[1], p.max_corner[0], p.max_corner[1])
        for b in house.background
        if b.kind in structure
        for p in b.parts
        if p.min_corner[2] < _WALL_MAX_BOTTOM_Z_M
    ]
    grid = NavGrid.from_footprints(
        footprints, house.bounds_xy, NavGridConfig(cell_size_m=cell_size_m, agent_radius_m=0.0)
    )
    free = np.array(grid.free_mask)
    if footprints:
        corners = np.array(footprints, dtype=np.float64)
        rows, cols = np.indices(free.shape)
        centres = grid.cell_to_world(np.stack([rows, cols], axis=-1))
        inside = (
            (centres[..., 0] >= corners[:, 0].min())
            & (centres[..., 0] <= corners[:, 2].max())
            & (centres[..., 1] >= corners[:, 1].min())
            & (centres[..., 1] <= corners[:, 3].max())
        )
        free &= inside
    return FreeSpaceMap(free, grid.origin_xy, grid.cell_size_m)
