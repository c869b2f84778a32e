"""The :class:`Reasoner`: one method per query of the loop, and :class:`LLMReasoner`, which answers
each query with a prompt file and an :class:`~obsgraph.reasoning.llm.LLMClient` (DESIGN §5–§7).

The reasoning layer sees the scene graph only as plain records (it must not import ``graph``):

- inputs: :class:`Task` (the question or goal), :class:`RoomCandidate`, :class:`ClassCandidates`,
  :class:`ObjectCandidate`, :class:`ViewEvidence`, :class:`Evidence` (what retrieval found) and
  :class:`ExplorationOption`;
- replies: :class:`RoomClassification`, :class:`RoomSelection`, :class:`ClassSelection`,
  :class:`ObjectSelection`, :class:`TerminationDecision`, :class:`ExplorationChoice` (with a
  :class:`RefinementRequest` for a view refinement), :class:`Answer`, :class:`JudgeScore` and, for
  the 3D-Mem baseline, :class:`SnapshotChoice`. Each reply carries a :class:`QueryTrace`: the
  prompt's name and hash, the raw reply and the ways the reply broke the rules.

Ids are the scene graph's printed ids: rooms ``R3``, views ``V12``, objects ``O7``; exploration
options ``F2`` (frontier), ``E1`` (room exploration) or the refined view's id (``V12``). Every
selection returns at most ``k`` ids, only ids of the candidates, without repeats: unknown ids are
dropped, and when a model returns more than ``k`` the first ``k`` are kept; both are recorded in
:attr:`QueryTrace.violations`.

The offline implementation is :class:`~obsgraph.reasoning.offline.OfflineReasoner`; it delegates
seeing to a :class:`VisualAnswerer` (e.g. the embedded simulator's visual oracle).
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from types import MappingProxyType
from typing import Annotated, Any, ClassVar, Literal, Protocol, TypeVar, get_args, runtime_checkable

import numpy as np
import pydantic
from numpy.typing import NDArray

from obsgraph.core.checks import check_fraction, check_int, check_real, is_integer
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.ids import NodeId
from obsgraph.core.vocabulary import EXPLORATION_KINDS, REFINEMENT_STRATEGIES, ExplorationKind, RefinementStrategy
from obsgraph.reasoning.images import check_rgb_image
from obsgraph.reasoning.llm import Accounting, ImageInput, LLMClient, LLMReply, LLMRequest, ask_structured
from obsgraph.reasoning.prompts import Prompt, load_prompt

__all__ = [
    "EXPLORATION_KINDS",
    "REFINEMENT_STRATEGIES",
    "TASK_KINDS",
    "VISUAL_LIMITATIONS",
    "LLM_REASONER_PROMPTS",
    "Answer",
    "ClassCandidates",
    "ClassSelection",
    "Evidence",
    "ExplorationChoice",
    "ExplorationKind",
    "ExplorationOption",
    "JudgeScore",
    "LLMReasoner",
    "LLMReasonerConfig",
    "ObjectCandidate",
    "ObjectSelection",
    "QueryTrace",
    "Reasoner",
    "RefinementRequest",
    "RefinementStrategy",
    "RoomCandidate",
    "RoomClassification",
    "RoomSelection",
    "SnapshotChoice",
    "Task",
    "TaskKind",
    "TerminationDecision",
    "ThreeDMemReasoner",
    "ViewEvidence",
    "VisualAnswer",
    "VisualAnswerer",
    "VisualLimitation",
    "check_exploration_options",
    "check_selection_size",
    "evidence_images",
    "exploration_images",
    "filter_selection",
    "normalise_id",
    "normalise_label",
    "normalised_llm_match",
    "snapshot_images",
]

#: What a task asks: answer a question, or find an object given by category, description or image.
TaskKind = Literal["eqa", "goat_object", "goat_description", "goat_image"]
#: The accepted :data:`TaskKind` values.
TASK_KINDS: tuple[str, ...] = get_args(TaskKind)


#: Why a :class:`VisualAnswerer` could not tell from what it saw (``"none"``: no such reason).
VisualLimitation = Literal["none", "too_small", "occluded", "needs_context"]
#: The accepted :data:`VisualLimitation` values.
VISUAL_LIMITATIONS: tuple[str, ...] = get_args(VisualLimitation)

#: The letter each option kind's id starts with.
_OPTION_LETTER: dict[str, str] = {"frontier": "F", "room_exploration": "E", "view_refinement": "V"}
_ID = {letter: re.compile(rf"^{letter}\d+$") for letter in "RVOFE"}


def normalise_id(text: str) -> str:
    """An id as a model may write it (``" r3 "``) in canonical form (``"R3"``)."""
    return text.strip().upper()


def normalise_label(text: str) -> str:
    """A class label or room type in canonical form: lower case, single spaces, trimmed."""
    return " ".join(text.lower().split())


def _check_id(value: str, letter: str, what: str) -> None:
    if not isinstance(value, str) or not _ID[letter].match(value):
        raise FormatError(f"{what} must be an id like {letter}3, got {value!r}")


def _check_labels(values: tuple[str, ...], what: str) -> None:
    if not isinstance(values, tuple) or not all(isinstance(v, str) and v.strip() for v in values):
        raise FormatError(f"{what} must be a tuple of non-empty strings, got {values!r}")


def _check_unique(ids: Sequence[str], what: str) -> None:
    repeated = sorted(item for item, count in Counter(ids).items() if count > 1)
    if repeated:
        raise FormatError(f"{what} must be unique; repeated: {repeated}")


def _check_optional_image(image: NDArray[np.uint8] | None, what: str) -> None:
    if image is not None:
        check_rgb_image(image, what)


def _check_instance_ids(instance_ids: NDArray[np.int32] | None, image: NDArray[np.uint8] | None, what: str) -> None:
    if instance_ids is None:
        return
    if image is None:
        raise FormatError(f"{what}: instance ids need the image they label")
    if instance_ids.shape != image.shape[:2] or not np.issubdtype(instance_ids.dtype, np.integer):
        raise FormatError(
            f"{what}: instance ids must be an integer array of the image's shape {image.shape[:2]}, "
            f"got {instance_ids.dtype} {instance_ids.shape}"
        )


# --- inputs --------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, eq=False)
class Task:
    """What the agent works on.

    Attributes:
        kind: ``"eqa"`` (a question to answer), ``"goat_object"`` (find any object of a category),
            ``"goat_description"`` (find the object matching a description) or ``"goat_image"``
            (find the object at the centre of the goal image).
        text: the question, the category, the description, or for an image goal a sentence
            saying what to find; non-empty.
        goal_image: ``(H, W, 3)`` uint8 RGB goal image; required for ``"goat_image"``, absent
            otherwise.
    """

    kind: TaskKind
    text: str
    goal_image: NDArray[np.uint8] | None = None

    def __post_init__(self) -> None:
        if self.kind not in TASK_KINDS:
            raise FormatError(f"task kind must be one of {TASK_KINDS}, got {self.kind!r}")
        if not isinstance(self.text, str) or not self.text.strip():
            raise FormatError("task text must be a non-empty string")
        if (self.goal_image is None) == (self.kind == "goat_image"):
            raise FormatError(f"a goal image is required for goat_image tasks only (task kind {self.kind!r})")
        _check_optional_image(self.goal_image, "Task.goal_image")

    @property
    def is_search(self) -> bool:
        """Whether the task is to find an object (a GOAT kind) rather than to answer a question."""
        return self.kind != "eqa"


@dataclass(frozen=True, slots=True)
class RoomCandidate:
    """A room of the scene graph as the room-selection query sees it.

    Attributes:
        room_id: the room's id (``"R3"``).
        room_type: its type label (``"kitchen"``).
        object_classes: the classes of the objects assigned to it (may be empty).
    """

    room_id: str
    room_type: str
    object_classes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        _check_id(self.room_id, "R", "RoomCandidate.room_id")
        _check_labels((self.room_type,), "RoomCandidate.room_type")
        _check_labels(self.object_classes, "RoomCandidate.object_classes")


@dataclass(frozen=True, slots=True)
class ClassCandidates:
    """The object classes connected to the candidate views (the class-selection query's input).

    Attributes:
        classes: distinct non-empty class labels, in display order.
    """

    classes: tuple[str, ...]

    def __post_init__(self) -> None:
        _check_labels(self.classes, "ClassCandidates.classes")
        _check_unique([normalise_label(c) for c in self.classes], "ClassCandidates.classes")


@dataclass(frozen=True, slots=True, eq=False)
class ObjectCandidate:
    """An object of the scene graph with its best crop.

    Attributes:
        object_id: the object's id (``"O7"``).
        label: its class label (``"stove"``).
        caption: free text about it (attributes, a caption), or ``""``.
        crop: its best crop, ``(h, w, 3)`` uint8 RGB, or None when there is none.
        crop_instance_ids: ``(h, w)`` integer ground-truth instance ids of the crop's pixels, for
            oracle answerers only (never sent to a model); None when unknown.
    """

    object_id: str
    label: str
    caption: str = ""
    crop: NDArray[np.uint8] | None = None
    crop_instance_ids: NDArray[np.int32] | None = None

    def __post_init__(self) -> None:
        _check_id(self.object_id, "O", "ObjectCandidate.object_id")
        _check_labels((self.label,), "ObjectCandidate.label")
        _check_optional_image(self.crop, f"crop of {self.object_id}")
        _check_instance_ids(self.crop_instance_ids, self.crop, f"crop of {self.object_id}")


@dataclass(frozen=True, slots=True, eq=False)
class ViewEvidence:
    """A view of the scene graph: its image and the objects it shows.

    Attributes:
        view_id: the view's id (``"V12"``).
        image: ``(H, W, 3)`` uint8 RGB image, or None.
        object_labels: the labels of the objects it shows, in a fixed order.
        object_ids: the ids of those objects, in the same order, or ``()`` when unknown.
        instance_ids: ``(H, W)`` integer ground-truth instance ids of the image's pixels, for
            oracle answerers only (never sent to a model); None when unknown.
    """

    view_id: str
    image: NDArray[np.uint8] | None
    object_labels: tuple[str, ...] = ()
    object_ids: tuple[str, ...] = ()
    instance_ids: NDArray[np.int32] | None = None

    def __post_init__(self) -> None:
        _check_id(self.view_id, "V", "ViewEvidence.view_id")
        _check_labels(self.object_labels, f"object labels of {self.view_id}")
        if self.object_ids:
            if len(self.object_ids) != len(self.object_labels):
                raise FormatError(
                    f"{self.view_id}: {len(self.object_ids)} object ids for {len(self.object_labels)} labels"
                )
            for object_id in self.object_ids:
                _check_id(object_id, "O", f"object id of {self.view_id}")
            _check_unique(self.object_ids, f"object ids of {self.view_id}")
        _check_optional_image(self.image, f"image of {self.view_id}")
        _check_instance_ids(self.instance_ids, self.image, f"image of {self.view_id}")

    @property
    def object_keys(self) -> tuple[str, ...]:
        """How prompts name the view's objects: their ids, or ``"1"``, ``"2"``, ... without ids."""
        return self.object_ids or tuple(str(i + 1) for i in range(len(self.object_labels)))


@dataclass(frozen=True, slots=True, eq=False)
class Evidence:
    """What retrieval found for a task: the input of termination and answering.

    Attributes:
        views: the retrieved views (with images).
        objects: the retrieved objects (with crops).
        rooms: the retrieved rooms.
        notes: further facts in plain text (e.g. ``"The agent is in R2."``).
    """

    views: tuple[ViewEvidence, ...] = ()
    objects: tuple[ObjectCandidate, ...] = ()
    rooms: tuple[RoomCandidate, ...] = ()
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name, items, kind in (
            ("views", self.views, ViewEvidence),
            ("objects", self.objects, ObjectCandidate),
            ("rooms", self.rooms, RoomCandidate),
            ("notes", self.notes, str),
        ):
            if not isinstance(items, tuple) or not all(isinstance(item, kind) for item in items):
                raise FormatError(f"Evidence.{name} must be a tuple of {kind.__name__}")
        _check_unique([v.view_id for v in self.views], "Evidence view ids")
        _check_unique([o.object_id for o in self.objects], "Evidence object ids")
        _check_unique([r.room_id for r in self.rooms], "Evidence room ids")

    @property
    def ids(self) -> frozenset[str]:
        """The ids of every view, object and room in the evidence."""
        return frozenset(
            [v.view_id for v in self.views] + [o.object_id for o in self.objects] + [r.room_id for r in self.rooms]
        )


@dataclass(frozen=True, slots=True, eq=False)
class ExplorationOption:
    """One place the agent could explore next (paper §3.3); the model never sees coordinates.

    Attributes:
        option_id: ``"F2"`` for a frontier, ``"E1"`` for a room exploration, the refined view's
            id (``"V12"``) for a view refinement.
        kind: ``"frontier"``, ``"room_exploration"`` or ``"view_refinement"``.
        description: what is known about it in words (e.g. the room type, objects seen nearby).
        image: ``(H, W, 3)`` uint8 RGB picture of it (a frontier's view, the room's views with
            the targets marked, the view to refine), or None.
        labels: object labels associated with it (seen near the frontier, in the room, in the
            view).
        instance_ids: ``(H, W)`` int32 ground-truth instance ids of ``image`` (embedded data
            only, for an oracle's eyes), or None.
    """

    option_id: str
    kind: ExplorationKind
    description: str
    image: NDArray[np.uint8] | None = None
    labels: tuple[str, ...] = ()
    instance_ids: NDArray[np.int32] | None = None

    def __post_init__(self) -> None:
        if self.kind not in EXPLORATION_KINDS:
            raise FormatError(f"exploration option kind must be one of {EXPLORATION_KINDS}, got {self.kind!r}")
        _check_id(self.option_id, _OPTION_LETTER[self.kind], f"id of a {self.kind} option")
        _check_labels(self.labels, f"labels of option {self.option_id}")
        _check_optional_image(self.image, f"image of option {self.option_id}")
        _check_instance_ids(self.instance_ids, self.image, f"image of option {self.option_id}")


# --- replies -------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class QueryTrace:
    """How one query was answered (the retrieval and episode traces keep these).

    Attributes:
        query: the :class:`Reasoner` method (``"select_rooms"``).
        model: the model that answered, or ``"offline"``.
        prompt_name: the prompt file used, or None (offline reasoner, or no call was needed).
        prompt_hash: that prompt file's SHA-256, or None.
        n_images: images sent with the query.
        reply_text: the model's last reply, or the offline reasoner's account of its decision.
        violations: how the reply broke the query's rules and what was done about it.
    """

    query: str
    model: str
    prompt_name: str | None
    prompt_hash: str | None
    n_images: int
    reply_text: str
    violations: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True, eq=False)
class RoomClassification:
    """Which room types one view shows, and per object a likelihood over room types (paper §3.1).

    Its :attr:`type_probs` and :attr:`object_likelihoods` have the shape of a room classifier's
    prediction (``obsgraph.graph.rooms.RoomPredictionLike``), so the room layer takes it as is
    (``ViewRoomEvidence.from_prediction``).

    Attributes:
        room_types: the room types the view shows (a subset of ``candidate_room_types``),
            most likely first; may be empty.
        candidate_room_types: the room types asked about: the entries of ``view_probs`` and the
            columns of ``likelihood_matrix``.
        view_probs: ``(n_room_types,)`` float64 probability of each candidate type for the view,
            positive, summing to 1.
        object_ids: the ids (``"O7"``) of the view's objects, the rows of
            ``likelihood_matrix``; ``()`` when the view came without object ids.
        likelihood_matrix: ``(n_objects, n_room_types)`` float64, one row per object of the view
            (in :attr:`ViewEvidence.object_labels` order), each row ``P(view | object in room
            type)`` normalised to sum to 1, every entry > 0 (ready for a log-space Bayes update).
        trace: how the query was answered.
    """

    room_types: tuple[str, ...]
    candidate_room_types: tuple[str, ...]
    view_probs: NDArray[np.float64]
    object_ids: tuple[str, ...]
    likelihood_matrix: NDArray[np.float64]
    trace: QueryTrace | None = None

    def __post_init__(self) -> None:
        n_types = len(self.candidate_room_types)
        view_probs = np.asarray(self.view_probs, dtype=np.float64)
        if view_probs.shape != (n_types,) or np.any(view_probs <= 0) or not np.isclose(view_probs.sum(), 1.0):
            raise FormatError(f"view_probs must be {n_types} positive probabilities summing to 1, got {view_probs}")
        likelihoods = np.asarray(self.likelihood_matrix, dtype=np.float64)
        if likelihoods.ndim != 2 or likelihoods.shape[1] != n_types:
            raise FormatError(f"likelihood_matrix must be (n_objects, {n_types}), got {likelihoods.shape}")
        if likelihoods.size and (np.any(likelihoods <= 0) or not np.allclose(likelihoods.sum(axis=1), 1.0)):
            raise FormatError("likelihood_matrix rows must be positive and sum to 1")
        if self.object_ids:
            if len(self.object_ids) != likelihoods.shape[0]:
                raise FormatError(f"{len(self.object_ids)} object ids for {likelihoods.shape[0]} likelihood rows")
            for object_id in self.object_ids:
                _check_id(object_id, "O", "RoomClassification.object_ids")
        unknown = sorted(set(self.room_types) - set(self.candidate_room_types))
        if unknown:
            raise FormatError(f"room types {unknown} are not among the candidates {self.candidate_room_types}")
        view_probs.setflags(write=False)
        likelihoods.setflags(write=False)
        object.__setattr__(self, "view_probs", view_probs)
        object.__setattr__(self, "likelihood_matrix", likelihoods)

    @property
    def type_probs(self) -> Mapping[str, float]:
        """``view_probs`` by room type."""
        return MappingProxyType(dict(zip(self.candidate_room_types, self.view_probs.tolist())))

    @property
    def object_likelihoods(self) -> Mapping[int, Mapping[str, float]]:
        """The likelihood rows by object index (``"O7"`` → 7) and room type.

        Raises:
            FormatError: the view came without object ids.
        """
        if not self.object_ids and self.likelihood_matrix.shape[0]:
            raise FormatError("this classification has no object ids: read likelihood_matrix by position")
        return MappingProxyType(
            {
                NodeId.parse(object_id).index: MappingProxyType(dict(zip(self.candidate_room_types, row.tolist())))
                for object_id, row in zip(self.object_ids, self.likelihood_matrix)
            }
        )


@dataclass(frozen=True, slots=True)
class RoomSelection:
    """The rooms retrieved for a task, most relevant first (at most k).

    Attributes:
        room_ids: ids of candidate rooms (``"R3"``), no repeats.
        reason: why, in a sentence.
        trace: how the query was answered.
    """

    room_ids: tuple[str, ...]
    reason: str = ""
    trace: QueryTrace | None = None


@dataclass(frozen=True, slots=True)
class ClassSelection:
    """The task-relevant object classes, most relevant first (at most k).

    Attributes:
        classes: candidate class labels as the candidates spell them, no repeats.
        reason: why, in a sentence.
        trace: how the query was answered.
    """

    classes: tuple[str, ...]
    reason: str = ""
    trace: QueryTrace | None = None


@dataclass(frozen=True, slots=True)
class ObjectSelection:
    """The objects whose crops matter for the task, most useful first (at most k; may be empty).

    Attributes:
        object_ids: ids of candidate objects (``"O7"``), no repeats.
        reason: why, in a sentence.
        trace: how the query was answered.
    """

    object_ids: tuple[str, ...]
    reason: str = ""
    trace: QueryTrace | None = None


@dataclass(frozen=True, slots=True)
class TerminationDecision:
    """Whether the evidence suffices to finish the task (paper §3.4).

    Attributes:
        stop: True to finish now.
        answer: when stopping, the answer (EQA) or the goal's object id (search); else None.
        confidence: how sure the reasoner is that the evidence suffices, in ``[0, 1]``.
        reason: why, in a sentence.
        trace: how the query was answered.
    """

    stop: bool
    answer: str | None
    confidence: float
    reason: str = ""
    trace: QueryTrace | None = None

    def __post_init__(self) -> None:
        if not 0.0 <= self.confidence <= 1.0:
            raise FormatError(f"confidence must be in [0, 1], got {self.confidence}")
        if self.stop and not self.answer:
            raise FormatError("a decision to stop needs an answer")


@dataclass(frozen=True, slots=True)
class RefinementRequest:
    """What a view refinement should look at better (paper §3.3).

    Attributes:
        view_id: the view to refine (``"V12"``).
        region_description: the task-relevant region of that view, in a few words (for the
            segmenter that finds its mask).
        strategy: ``"closer"``, ``"wider"`` or ``"different_angle"``.
    """

    view_id: str
    region_description: str
    strategy: RefinementStrategy

    def __post_init__(self) -> None:
        _check_id(self.view_id, "V", "RefinementRequest.view_id")
        if self.strategy not in REFINEMENT_STRATEGIES:
            raise FormatError(f"refinement strategy must be one of {REFINEMENT_STRATEGIES}, got {self.strategy!r}")
        _check_labels((self.region_description,), "RefinementRequest.region_description")


@dataclass(frozen=True, slots=True)
class ExplorationChoice:
    """The exploration option chosen (paper §3.3).

    Attributes:
        option_id: the chosen option's id.
        reason: why, in a sentence.
        refinement: for a view-refinement option, what to refine and how; else None.
        trace: how the query was answered.
    """

    option_id: str
    reason: str = ""
    refinement: RefinementRequest | None = None
    trace: QueryTrace | None = None


@dataclass(frozen=True, slots=True)
class Answer:
    """The final answer to a task.

    Attributes:
        text: the answer (EQA) or the goal object's id (search).
        reason: why, in a sentence.
        trace: how the query was answered.
    """

    text: str
    reason: str = ""
    trace: QueryTrace | None = None


def normalised_llm_match(score: int) -> float:
    """OpenEQA's LLM-Match normalisation of a 1–5 score: ``100 · (score − 1) / 4``."""
    return 100.0 * (score - 1) / 4.0


@dataclass(frozen=True, slots=True)
class JudgeScore:
    """An LLM-Match grade of a candidate answer (OpenEQA's 1–5 scale).

    Attributes:
        score: 1 (wrong) to 5 (matches).
        reason: why, when known.
        trace: how the query was answered.
    """

    score: int
    reason: str = ""
    trace: QueryTrace | None = None

    def __post_init__(self) -> None:
        if not is_integer(self.score) or not 1 <= self.score <= 5:
            raise FormatError(f"an LLM-Match score is an integer from 1 to 5, got {self.score!r}")

    @property
    def normalised(self) -> float:
        """The score on the 0–100 scale: ``100 · (score − 1) / 4``."""
        return normalised_llm_match(self.score)


@dataclass(frozen=True, slots=True)
class SnapshotChoice:
    """The 3D-Mem baseline's choice: a memory snapshot (finishing the task) or a frontier.

    Attributes:
        option_id: the chosen snapshot's view id (``"V12"``) or frontier id (``"F2"``).
        kind: ``"snapshot"`` or ``"frontier"``.
        object_id: for a search that chose a snapshot, the goal object among the snapshot's
            objects; else None.
        answer: for a question that chose a snapshot, the answer; else None.
        reason: why, in a sentence.
        trace: how the query was answered.
    """

    option_id: str
    kind: Literal["snapshot", "frontier"]
    object_id: str | None = None
    answer: str | None = None
    reason: str = ""
    trace: QueryTrace | None = None


@dataclass(frozen=True, slots=True)
class VisualAnswer:
    """What a :class:`VisualAnswerer` read from the images of some evidence.

    Attributes:
        answer: the answer (EQA) or the goal object's id (search); None when it cannot tell.
        confidence: how sure it is, in ``[0, 1]`` (0 when it cannot tell).
        reason: why, in a sentence (e.g. ``"cannot tell: too few pixels of the stove in V4"``).
        limitation: why it could not tell although the relevant thing is in the evidence:
            ``"too_small"`` (too few pixels), ``"occluded"`` (hidden or badly angled),
            ``"needs_context"`` (cut off, surroundings missing); ``"none"`` otherwise, including
            when the relevant thing is simply not in the evidence.
        view_id: the view the answer was read from, or whose evidence is limited; None when
            none.
    """

    answer: str | None
    confidence: float
    reason: str = ""
    limitation: VisualLimitation = "none"
    view_id: str | None = None

    def __post_init__(self) -> None:
        if not 0.0 <= self.confidence <= 1.0:
            raise FormatError(f"confidence must be in [0, 1], got {self.confidence}")
        if self.limitation not in VISUAL_LIMITATIONS:
            raise FormatError(f"limitation must be one of {VISUAL_LIMITATIONS}, got {self.limitation!r}")
        if self.view_id is not None:
            _check_id(self.view_id, "V", "VisualAnswer.view_id")


@runtime_checkable
class VisualAnswerer(Protocol):
    """Reads an answer from the images (and crops) of some evidence: the offline reasoner's eyes."""

    def answer(self, task: Task, evidence: Evidence) -> VisualAnswer:
        """What the images of ``evidence`` show about ``task``; ``answer=None`` when it cannot tell."""
        ...

    def describe_goal(self, task: Task) -> str | None:
        """What ``task``'s goal image shows, in a few words (its object's class), or None when
        the task has no goal image or the answerer cannot tell."""
        ...

    def describe_image(self, image: NDArray[np.uint8], instance_ids: NDArray[np.int32] | None) -> tuple[str, ...]:
        """The labels of the objects a picture shows (an exploration option's: a frontier's view),
        as a VLM shown it would name them, most prominent first; empty when it cannot tell."""
        ...


# --- protocols -----------------------------------------------------------------------------------


@runtime_checkable
class Reasoner(Protocol):
    """One method per query of the ObsGraph loop (DESIGN §7)."""

    def classify_room(self, view: ViewEvidence, room_types: Sequence[str]) -> RoomClassification:
        """The room types ``view`` shows, among ``room_types``, and per object of the view a
        likelihood over ``room_types`` (the room layer's Bayes update)."""
        ...

    def select_rooms(self, task: Task, rooms: Sequence[RoomCandidate], k: int = 5) -> RoomSelection:
        """At most ``k`` of ``rooms`` relevant to ``task``, most relevant first."""
        ...

    def select_classes(self, task: Task, candidates: ClassCandidates, k: int = 5) -> ClassSelection:
        """At most ``k`` of the candidate classes relevant to ``task``, most relevant first."""
        ...

    def select_objects(self, task: Task, objects: Sequence[ObjectCandidate], k: int = 5) -> ObjectSelection:
        """At most ``k`` of ``objects`` whose crops matter for ``task`` (possibly none)."""
        ...

    def check_termination(self, task: Task, evidence: Evidence) -> TerminationDecision:
        """Whether ``evidence`` suffices to finish ``task``, and the answer when it does."""
        ...

    def choose_exploration(
        self,
        task: Task,
        options: Sequence[ExplorationOption],
        context: str = "",
        previous_option_id: str | None = None,
        evidence: Evidence | None = None,
    ) -> ExplorationChoice:
        """One of ``options`` to explore next.

        Args:
            task: the task.
            options: the active options (at least one).
            context: what is known so far, in words.
            previous_option_id: the option that continues the previous choice (a frontier
                matched to the one chosen before), or None.
            evidence: the retrieved evidence, when there is some.
        """
        ...

    def answer(self, task: Task, evidence: Evidence) -> Answer:
        """The final answer to ``task`` from ``evidence``."""
        ...

    def judge(
        self, question: str, reference_answer: str, candidate_answer: str, extra_answers: Sequence[str] = ()
    ) -> JudgeScore:
        """The LLM-Match grade (1–5) of ``candidate_answer`` against the reference (and extras)."""
        ...


@runtime_checkable
class ThreeDMemReasoner(Protocol):
    """The two queries of the 3D-Mem baseline (``../shared/reference/3dmem.md`` §1.6)."""

    def prefilter_classes(self, task: Task, candidates: ClassCandidates, k: int = 10) -> ClassSelection:
        """At most ``k`` seen classes ranked by how much they help with ``task``."""
        ...

    def choose_snapshot(
        self,
        task: Task,
        snapshots: Sequence[ViewEvidence],
        frontiers: Sequence[ExplorationOption],
        current_view: NDArray[np.uint8] | None = None,
        objects: Sequence[ObjectCandidate] = (),
        previous_option_id: str | None = None,
    ) -> SnapshotChoice:
        """A snapshot that finishes ``task`` (with its answer or goal object) or a frontier.

        Args:
            task: the task.
            snapshots: the kept memory snapshots, with the ids of their objects for searches.
            frontiers: the frontier options (all of kind ``"frontier"``).
            current_view: the agent's current forward view, or None.
            objects: the crops of the snapshots' objects (shown for searches).
            previous_option_id: the frontier chosen at the previous step, or None.
        """
        ...


# --- what each query's call carries --------------------------------------------------------------


def _goal_image_inputs(task: Task, attach_goal_image: bool) -> list[ImageInput]:
    if task.goal_image is None or not attach_goal_image:
        return []
    return [ImageInput(task.goal_image, "Goal image")]


def evidence_images(task: Task, evidence: Evidence, attach_goal_image: bool = True) -> list[ImageInput]:
    """The images a ``check_termination`` or ``answer`` call carries: the goal image (when
    attached), every retrieved view, every object crop."""
    images = _goal_image_inputs(task, attach_goal_image)
    images += [ImageInput(v.image, f"View {v.view_id}") for v in evidence.views if v.image is not None]
    images += [ImageInput(o.crop, _object_caption(o)) for o in evidence.objects if o.crop is not None]
    return images


def exploration_images(
    task: Task, options: Sequence[ExplorationOption], attach_goal_image: bool = True
) -> list[ImageInput]:
    """The images a ``choose_exploration`` call carries: the goal image, each option's picture."""
    return _goal_image_inputs(task, attach_goal_image) + [
        ImageInput(o.image, f"Option {o.option_id} ({o.kind})") for o in options if o.image is not None
    ]


def snapshot_images(
    task: Task,
    snapshots: Sequence[ViewEvidence],
    frontiers: Sequence[ExplorationOption],
    current_view: NDArray[np.uint8] | None,
    objects: Sequence[ObjectCandidate],
    attach_goal_image: bool = True,
) -> list[ImageInput]:
    """The images a 3D-Mem ``choose_snapshot`` call carries, in order (3D-Mem's prompt): the goal
    image, the current forward view, the snapshots, for searches the crops of ``objects``, every
    frontier's picture."""
    images = _goal_image_inputs(task, attach_goal_image)
    if current_view is not None:
        images.append(ImageInput(current_view, "Current view"))
    images += [ImageInput(s.image, f"Snapshot {s.view_id}") for s in snapshots if s.image is not None]
    if task.is_search:
        images += [ImageInput(o.crop, _object_caption(o)) for o in objects if o.crop is not None]
    images += [ImageInput(f.image, f"Frontier {f.option_id}") for f in frontiers if f.image is not None]
    return images


# --- shared rules --------------------------------------------------------------------------------


def filter_selection(
    returned: Sequence[str], allowed: Sequence[str], k: int, key: Callable[[str], str], what: str
) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Keep the valid part of a model's selection: known, distinct, at most ``k``, in its order.

    Args:
        returned: what the model returned, in its order.
        allowed: the candidates, as they are spelled in the graph.
        k: the most entries to keep.
        key: the normal form two spellings are compared in (:func:`normalise_id`,
            :func:`normalise_label`).
        what: the entries' name in the violation messages (``"room ids"``).

    Returns:
        ``(kept, violations)``: the kept entries spelled as in ``allowed``, and one message per
        rule broken (unknown entries dropped, repeats dropped, more than ``k``).
    """
    canonical = {key(item): item for item in allowed}
    kept: list[str] = []
    unknown: list[str] = []
    repeated: list[str] = []
    for raw in returned:
        item = canonical.get(key(raw))
        if item is None:
            unknown.append(raw)
        elif item in kept:
            repeated.append(raw)
        else:
            kept.append(item)
    violations = []
    if unknown:
        violations.append(f"dropped {len(unknown)} unknown {what}: {unknown}")
    if repeated:
        violations.append(f"dropped {len(repeated)} repeated {what}: {repeated}")
    if len(kept) > k:
        violations.append(f"returned {len(kept)} {what}, more than k={k}: kept the first {k}")
        kept = kept[:k]
    return tuple(kept), tuple(violations)


def check_selection_size(k: int) -> None:
    """Raise :class:`ConfigError` unless ``k`` (the most entries a selection returns) is a positive int."""
    if not is_integer(k) or k < 1:
        raise ConfigError(f"k must be a positive integer, got {k!r}")


def check_exploration_options(options: Sequence[ExplorationOption]) -> None:
    """Raise :class:`ConfigError` when ``options`` is empty, :class:`FormatError` when ids repeat."""
    if not options:
        raise ConfigError("at least one exploration option is needed")
    _check_unique([o.option_id for o in options], "exploration option ids")


# --- LLM replies ---------------------------------------------------------------------------------

#: A probability in a reply.
Likelihood = Annotated[float, pydantic.Field(ge=0.0, le=1.0)]


class _Reply(pydantic.BaseModel):
    """Base of the reply schemas: extra keys a model adds are ignored."""

    model_config = pydantic.ConfigDict(extra="ignore")


class _ObjectRoomsReply(_Reply):
    object: str
    likelihoods: dict[str, Likelihood]


class _RoomClassificationReply(_Reply):
    room_types: list[str]
    objects: list[_ObjectRoomsReply] = []


class _RoomSelectionReply(_Reply):
    room_ids: list[str]
    reason: str = ""


class _ClassSelectionReply(_Reply):
    classes: list[str]
    reason: str = ""


class _ObjectSelectionReply(_Reply):
    object_ids: list[str]
    reason: str = ""


class _TerminationReply(_Reply):
    stop: bool
    answer: str | None = None
    confidence: Likelihood
    reason: str = ""


class _RefinementReply(_Reply):
    region_description: str = pydantic.Field(min_length=1)
    strategy: RefinementStrategy


class _ChoiceReply(_Reply):
    """Base of the choice schemas, whose id field is a ``Literal`` of the offered ids."""

    @pydantic.field_validator("option_id", "choice", mode="before", check_fields=False)
    @classmethod
    def _canonical_id(cls, value: Any) -> Any:
        return normalise_id(value) if isinstance(value, str) else value


class _ExplorationReplyBase(_ChoiceReply):
    refinement_option_ids: ClassVar[frozenset[str]] = frozenset()
    reason: str = ""
    refinement: _RefinementReply | None = None

    @pydantic.model_validator(mode="after")
    def _refinement_for_refinement_options(self) -> _ExplorationReplyBase:
        if getattr(self, "option_id") in self.refinement_option_ids and self.refinement is None:
            raise ValueError(
                f"option {getattr(self, 'option_id')} is a view refinement: give its refinement "
                "(region_description and strategy)"
            )
        return self


class _SnapshotReplyBase(_ChoiceReply):
    object_id: str | None = None
    answer: str | None = None
    reason: str = ""


class _AnswerReply(_Reply):
    answer: str = pydantic.Field(min_length=1)
    reason: str = ""


class _JudgeReply(_Reply):
    score: int = pydantic.Field(ge=1, le=5)


def _exploration_schema(options: Sequence[ExplorationOption]) -> type[_ExplorationReplyBase]:
    """A reply schema whose ``option_id`` must be one of ``options``' ids."""
    ids = tuple(o.option_id for o in options)
    schema = pydantic.create_model("ExplorationReply", __base__=_ExplorationReplyBase, option_id=(Literal[ids], ...))
    schema.refinement_option_ids = frozenset(o.option_id for o in options if o.kind == "view_refinement")
    return schema


def _snapshot_schema(ids: Sequence[str]) -> type[_SnapshotReplyBase]:
    """A reply schema whose ``choice`` must be one of ``ids``."""
    return pydantic.create_model("SnapshotChoiceReply", __base__=_SnapshotReplyBase, choice=(Literal[tuple(ids)], ...))


_BARE_SCORE = re.compile(r"^\s*(?:(?:your\s+)?(?:mark|score)\s*:?\s*)?([1-5])\s*\.?\s*$", re.IGNORECASE)


class _BareScoreClient:
    """Wraps a client so that a bare LLM-Match grade (``"4"``, ``"Score: 4"``) reads as ``{"score": 4}``."""

    def __init__(self, inner: LLMClient) -> None:
        self._inner = inner

    @property
    def model(self) -> str:
        return self._inner.model

    def complete(self, request: LLMRequest) -> LLMReply:
        reply = self._inner.complete(request)
        match = _BARE_SCORE.match(reply.text)
        if match is None:
            return reply
        return LLMReply(
            text=f'{{"score": {match.group(1)}}}',
            usage=reply.usage,
            model=reply.model,
            latency_s=reply.latency_s,
            cached=reply.cached,
            attempts=reply.attempts,
        )


def _noted(trace: QueryTrace, violations: Sequence[str]) -> QueryTrace:
    """``trace`` with the reply's rule violations."""
    return replace(trace, violations=tuple(violations))


# --- rendering -----------------------------------------------------------------------------------


def _bullets(lines: Sequence[str]) -> str:
    """``lines`` as a Markdown list, or ``"- (none)"``."""
    return "\n".join(f"- {line}" for line in lines) if lines else "- (none)"


def _object_line(candidate: ObjectCandidate) -> str:
    caption = f"; {candidate.caption}" if candidate.caption.strip() else ""
    return f"{candidate.object_id}: {candidate.label}{caption}"


def _object_caption(candidate: ObjectCandidate) -> str:
    return f"Object {candidate.object_id} ({candidate.label})"


def _evidence_text(evidence: Evidence) -> str:
    """The text part of the evidence: rooms, views, objects and notes, one bullet each."""
    rooms = [f"{r.room_id}: {r.room_type}; objects: {', '.join(r.object_classes) or 'none'}" for r in evidence.rooms]
    views = [
        f"{v.view_id}: shows {', '.join(v.object_labels) or 'no detected objects'}"
        + ("" if v.image is not None else " (no picture)")
        for v in evidence.views
    ]
    objects = [_object_line(o) + ("" if o.crop is not None else " (no close-up)") for o in evidence.objects]
    sections = [("Rooms", rooms), ("Views", views), ("Objects", objects), ("Notes", list(evidence.notes))]
    return "\n\n".join(f"{title}:\n{_bullets(lines)}" for title, lines in sections)


# --- the LLM reasoner ----------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class LLMReasonerConfig:
    """Settings of :class:`LLMReasoner`.

    Attributes:
        max_attempts: replies tried per query before :class:`~obsgraph.core.errors.LLMReplyError`
            (a malformed or invalid reply is shown back to the model with the error).
        temperature: sampling temperature of every query but the judge's, in ``[0, 2]``.
        seed: sampling seed sent with those queries (servers that support one), or None.
        max_output_tokens: reply token limit of those queries.
        judge_temperature: the judge's temperature (OpenEQA: 0.2).
        judge_seed: the judge's seed (OpenEQA: 1234), or None.
        judge_max_output_tokens: the judge's reply token limit (OpenEQA: 32).
        attach_goal_image: send an image-goal task's goal image (first, captioned
            ``"Goal image"``) with every task query.
        min_room_likelihood: floor added to every room probability of a view and every
            per-object room likelihood before normalising, so that one classification never
            rules a room type out, in ``(0, 1)``.
        prompts_dir: a folder of prompt files to use instead of the package's (same names).
    """

    max_attempts: int = 3
    temperature: float = 0.0
    seed: int | None = 0
    max_output_tokens: int = 512
    judge_temperature: float = 0.2
    judge_seed: int | None = 1234
    judge_max_output_tokens: int = 32
    attach_goal_image: bool = True
    min_room_likelihood: float = 0.01
    prompts_dir: str | None = None

    def __post_init__(self) -> None:
        for name in ("max_attempts", "max_output_tokens", "judge_max_output_tokens"):
            check_int("LLMReasonerConfig", name, getattr(self, name), at_least=1)
        for name in ("temperature", "judge_temperature"):
            check_real("LLMReasonerConfig", name, getattr(self, name), low=0, high=2)
        check_fraction(
            "LLMReasonerConfig", "min_room_likelihood", self.min_room_likelihood, low_open=True, high_open=True
        )


#: The prompt files :class:`LLMReasoner` uses.
LLM_REASONER_PROMPTS: tuple[str, ...] = (
    "answer",
    "check_termination",
    "choose_exploration",
    "classify_room",
    "llm_match",
    "llm_match_extra",
    "select_classes",
    "select_objects",
    "select_rooms",
    "threedmem_choose",
    "threedmem_prefilter",
)

SchemaT = TypeVar("SchemaT", bound=pydantic.BaseModel)


class LLMReasoner:
    """A :class:`Reasoner` (and :class:`ThreeDMemReasoner`) answering each query with a prompt file
    and an :class:`~obsgraph.reasoning.llm.LLMClient`.

    Each method renders its prompt (``reasoning/prompts/<name>.md``) with named values, attaches
    its images (each after a caption that names its id), sends an
    :class:`~obsgraph.reasoning.llm.LLMRequest` carrying the prompt's name and hash through
    :func:`~obsgraph.reasoning.llm.ask_structured` with a pydantic reply schema, and turns the
    validated reply into its record, enforcing the query's rules (see the module doc).

    Args:
        client: any LLM client (OpenAI-compatible, cached, replayed).
        ledger: when given, :func:`ask_structured` records every attempt in it; pass one only
            when ``client`` keeps no ledger of its own, or calls are counted twice.
        config: settings; defaults when None.

    Raises:
        ConfigError, FormatError: a prompt file is missing or malformed (checked at construction).
    """

    def __init__(
        self, client: LLMClient, ledger: Accounting | None = None, config: LLMReasonerConfig | None = None
    ) -> None:
        self._client = client
        self._ledger = ledger
        self.config = config or LLMReasonerConfig()
        prompts_dir = None if self.config.prompts_dir is None else Path(self.config.prompts_dir)
        self._prompts: dict[str, Prompt] = {name: load_prompt(name, prompts_dir) for name in LLM_REASONER_PROMPTS}

    def __repr__(self) -> str:
        return f"LLMReasoner({self._client!r})"

    @property
    def prompts(self) -> tuple[Prompt, ...]:
        """The prompts in use, by name."""
        return tuple(self._prompts[name] for name in LLM_REASONER_PROMPTS)

    # -- plumbing --

    def _ask(
        self,
        query: str,
        prompt_name: str,
        values: dict[str, Any],
        images: Sequence[ImageInput],
        schema: type[SchemaT],
        judge: bool = False,
    ) -> tuple[SchemaT, QueryTrace]:
        """Ask one query; return the validated reply and its trace (without violations)."""
        prompt = self._prompts[prompt_name]
        config = self.config
        request = LLMRequest(
            prompt_name=prompt.name,
            prompt_hash=prompt.sha256,
            text=prompt.render(**values),
            images=tuple(images),
            max_output_tokens=config.judge_max_output_tokens if judge else config.max_output_tokens,
            temperature=config.judge_temperature if judge else config.temperature,
            seed=config.judge_seed if judge else config.seed,
        )
        client: LLMClient = _BareScoreClient(self._client) if judge else self._client
        parsed, reply = ask_structured(client, request, schema, config.max_attempts, self._ledger)
        trace = QueryTrace(query, reply.model, prompt.name, prompt.sha256, len(request.images), reply.text)
        return parsed, trace

    def _no_call(self, query: str, prompt_name: str, why: str) -> QueryTrace:
        prompt = self._prompts[prompt_name]
        violation = f"{why}: the model was not asked"
        return QueryTrace(query, self._client.model, prompt.name, prompt.sha256, 0, "", (violation,))

    def _task_values(self, task: Task) -> dict[str, Any]:
        return {"task_kind": task.kind, "task_text": task.text.strip()}

    def _goal_images(self, task: Task) -> list[ImageInput]:
        return _goal_image_inputs(task, self.config.attach_goal_image)

    def _evidence_images(self, task: Task, evidence: Evidence) -> list[ImageInput]:
        return evidence_images(task, evidence, self.config.attach_goal_image)

    # -- the queries --

    def classify_room(self, view: ViewEvidence, room_types: Sequence[str]) -> RoomClassification:
        """Ask ``classify_room`` with the view's image; see :meth:`Reasoner.classify_room`.

        Reply rules: room types outside ``room_types`` are dropped; the view's probabilities are
        1 for each type shown plus ``min_room_likelihood``, normalised. Per object, likelihoods
        of unknown room types are dropped, missing ones count 0, then ``min_room_likelihood`` is
        added and the row normalised; an object the reply leaves out gets a uniform row.
        """
        candidates = tuple(room_types)
        _check_labels(candidates, "room_types")
        if not candidates:
            raise ConfigError("classify_room needs at least one room type")
        _check_unique([normalise_label(t) for t in candidates], "room_types")
        images = [] if view.image is None else [ImageInput(view.image, f"View {view.view_id}")]
        keys = view.object_keys
        values = {
            "room_types": _bullets(candidates),
            "objects": _bullets([f"{key}: {label}" for key, label in zip(keys, view.object_labels)]),
        }
        reply, trace = self._ask("classify_room", "classify_room", values, images, _RoomClassificationReply)
        shown, violations = filter_selection(
            reply.room_types, candidates, len(candidates), normalise_label, "room types"
        )
        column = {normalise_label(t): j for j, t in enumerate(candidates)}
        row_of = {normalise_id(key): i for i, key in enumerate(keys)}
        likelihoods = np.zeros((len(keys), len(candidates)))
        answered = np.zeros(len(keys), dtype=bool)
        unknown_objects, unknown_types = [], set()
        for entry in reply.objects:
            row = row_of.get(normalise_id(entry.object))
            if row is None or answered[row]:
                unknown_objects.append(entry.object)
                continue
            answered[row] = True
            for room_type, value in entry.likelihoods.items():
                j = column.get(normalise_label(room_type))
                if j is None:
                    unknown_types.add(room_type)
                else:
                    likelihoods[row, j] = value
        if unknown_objects:
            violations += (f"ignored entries of unknown or repeated objects: {unknown_objects}",)
        if unknown_types:
            violations += (f"ignored likelihoods of unknown room types: {sorted(unknown_types)}",)
        if not answered.all():
            missing = [keys[i] for i in np.flatnonzero(~answered)]
            violations += (f"no likelihoods for objects {missing}: uniform rows used",)
        likelihoods += self.config.min_room_likelihood
        likelihoods /= likelihoods.sum(axis=1, keepdims=True)
        view_probs = np.isin(candidates, shown).astype(np.float64) + self.config.min_room_likelihood
        view_probs /= view_probs.sum()
        return RoomClassification(
            shown, candidates, view_probs, view.object_ids, likelihoods, _noted(trace, violations)
        )

    def select_rooms(self, task: Task, rooms: Sequence[RoomCandidate], k: int = 5) -> RoomSelection:
        """Ask ``select_rooms``; see :meth:`Reasoner.select_rooms`."""
        check_selection_size(k)
        _check_unique([r.room_id for r in rooms], "room ids")
        if not rooms:
            trace = self._no_call("select_rooms", "select_rooms", "no candidates")
            return RoomSelection((), "no rooms in memory", trace)
        lines = [
            f"{r.room_id}: {r.room_type}; objects: {', '.join(r.object_classes) or 'none seen yet'}" for r in rooms
        ]
        values = {**self._task_values(task), "rooms": _bullets(lines), "k": k}
        reply, trace = self._ask("select_rooms", "select_rooms", values, self._goal_images(task), _RoomSelectionReply)
        ids, violations = filter_selection(reply.room_ids, [r.room_id for r in rooms], k, normalise_id, "room ids")
        return RoomSelection(ids, reply.reason, _noted(trace, violations))

    def _select_classes(self, query: str, task: Task, candidates: ClassCandidates, k: int) -> ClassSelection:
        check_selection_size(k)
        if not candidates.classes:
            return ClassSelection((), "no classes seen", self._no_call(query, query, "no candidates"))
        values = {**self._task_values(task), "classes": _bullets(candidates.classes), "k": k}
        reply, trace = self._ask(query, query, values, self._goal_images(task), _ClassSelectionReply)
        classes, violations = filter_selection(reply.classes, candidates.classes, k, normalise_label, "classes")
        return ClassSelection(classes, reply.reason, _noted(trace, violations))

    def select_classes(self, task: Task, candidates: ClassCandidates, k: int = 5) -> ClassSelection:
        """Ask ``select_classes``; see :meth:`Reasoner.select_classes`."""
        return self._select_classes("select_classes", task, candidates, k)

    def prefilter_classes(self, task: Task, candidates: ClassCandidates, k: int = 10) -> ClassSelection:
        """Ask ``threedmem_prefilter`` with the classes sorted, as 3D-Mem lists them; see
        :meth:`ThreeDMemReasoner.prefilter_classes`."""
        ordered = ClassCandidates(tuple(sorted(candidates.classes, key=normalise_label)))
        return self._select_classes("threedmem_prefilter", task, ordered, k)

    def select_objects(self, task: Task, objects: Sequence[ObjectCandidate], k: int = 5) -> ObjectSelection:
        """Ask ``select_objects`` with every candidate's crop; see :meth:`Reasoner.select_objects`."""
        check_selection_size(k)
        _check_unique([o.object_id for o in objects], "object ids")
        if not objects:
            return ObjectSelection((), "no objects", self._no_call("select_objects", "select_objects", "no candidates"))
        images = self._goal_images(task)
        images += [ImageInput(o.crop, _object_caption(o)) for o in objects if o.crop is not None]
        values = {**self._task_values(task), "objects": _bullets([_object_line(o) for o in objects]), "k": k}
        reply, trace = self._ask("select_objects", "select_objects", values, images, _ObjectSelectionReply)
        object_ids = [o.object_id for o in objects]
        ids, violations = filter_selection(reply.object_ids, object_ids, k, normalise_id, "object ids")
        return ObjectSelection(ids, reply.reason, _noted(trace, violations))

    def check_termination(self, task: Task, evidence: Evidence) -> TerminationDecision:
        """Ask ``check_termination`` with the evidence's images; see :meth:`Reasoner.check_termination`.

        Reply rules: a stop without an answer, or (for a search) with an answer that is not an id
        of the evidence, is taken as "continue"; the confidence is kept.
        """
        values = {**self._task_values(task), "evidence": _evidence_text(evidence)}
        reply, trace = self._ask(
            "check_termination", "check_termination", values, self._evidence_images(task, evidence), _TerminationReply
        )
        answer = (reply.answer or "").strip() or None
        violations = []
        if reply.stop and answer is None:
            violations.append("stop without an answer: taken as continue")
        elif reply.stop and task.is_search:
            if normalise_id(answer or "") in evidence.ids:
                answer = normalise_id(answer or "")
            else:
                violations.append(f"stop on {answer!r}, not an id of the evidence: taken as continue")
                answer = None
        stop = reply.stop and answer is not None
        decision_answer = answer if stop else None
        return TerminationDecision(stop, decision_answer, reply.confidence, reply.reason, _noted(trace, violations))

    def choose_exploration(
        self,
        task: Task,
        options: Sequence[ExplorationOption],
        context: str = "",
        previous_option_id: str | None = None,
        evidence: Evidence | None = None,
    ) -> ExplorationChoice:
        """Ask ``choose_exploration`` with every option's image; see :meth:`Reasoner.choose_exploration`.

        The evidence, when given, is described in the context (as text; its images are not
        sent). The reply's ``option_id`` must be an offered id and a view-refinement choice must
        come with its refinement (both are re-asked otherwise); a refinement given for another
        option is dropped.
        """
        check_exploration_options(options)
        by_id = {o.option_id: o for o in options}
        parts = [context.strip()] if context.strip() else []
        if evidence is not None:
            parts.append(_evidence_text(evidence))
        previous = normalise_id(previous_option_id) if previous_option_id else None
        values = {
            **self._task_values(task),
            "context": "\n\n".join(parts) or "(nothing yet)",
            "options": _bullets([f"{o.option_id} ({o.kind}): {o.description}" for o in options]),
            "previous_choice": previous if previous in by_id else "none",
        }
        images = exploration_images(task, options, self.config.attach_goal_image)
        schema = _exploration_schema(options)
        reply, trace = self._ask("choose_exploration", "choose_exploration", values, images, schema)
        chosen = by_id[getattr(reply, "option_id")]
        violations = []
        refinement = None
        if chosen.kind == "view_refinement" and reply.refinement is not None:
            refinement = RefinementRequest(
                chosen.option_id, reply.refinement.region_description, reply.refinement.strategy
            )
        elif reply.refinement is not None:
            violations.append(f"dropped the refinement given for {chosen.kind} option {chosen.option_id}")
        return ExplorationChoice(chosen.option_id, reply.reason, refinement, _noted(trace, violations))

    def answer(self, task: Task, evidence: Evidence) -> Answer:
        """Ask ``answer`` with the evidence's images; see :meth:`Reasoner.answer`."""
        values = {**self._task_values(task), "evidence": _evidence_text(evidence)}
        reply, trace = self._ask("answer", "answer", values, self._evidence_images(task, evidence), _AnswerReply)
        return Answer(reply.answer.strip(), reply.reason, trace)

    def judge(
        self, question: str, reference_answer: str, candidate_answer: str, extra_answers: Sequence[str] = ()
    ) -> JudgeScore:
        """Ask ``llm_match`` (or ``llm_match_extra`` when there are extra answers); see
        :meth:`Reasoner.judge`. A reply that is a bare grade (``"4"``, ``"Score: 4"``) is
        accepted; an empty candidate answer scores 1 without a call (as in OpenEQA)."""
        extras = [a.strip() for a in extra_answers if a.strip()]
        prompt_name = "llm_match_extra" if extras else "llm_match"
        if not candidate_answer.strip():
            return JudgeScore(1, "empty answer", self._no_call("judge", prompt_name, "empty candidate answer"))
        values = {
            "question": question.strip(),
            "reference_answer": reference_answer.strip(),
            "candidate_answer": candidate_answer.strip(),
        }
        if extras:
            values["extra_answers"] = _bullets(extras)
        reply, trace = self._ask("judge", prompt_name, values, [], _JudgeReply, judge=True)
        return JudgeScore(reply.score, "", trace)

    def choose_snapshot(
        self,
        task: Task,
        snapshots: Sequence[ViewEvidence],
        frontiers: Sequence[ExplorationOption],
        current_view: NDArray[np.uint8] | None = None,
        objects: Sequence[ObjectCandidate] = (),
        previous_option_id: str | None = None,
    ) -> SnapshotChoice:
        """Ask ``threedmem_choose``; see :meth:`ThreeDMemReasoner.choose_snapshot`.

        Images as :func:`snapshot_images` lists them. ``previous_option_id`` is not sent: 3D-Mem's
        prompt asks afresh at every step. The reply's ``choice`` must be an offered id (re-asked
        otherwise). A snapshot chosen for a question without an answer, or for a search without
        one of that snapshot's object ids, is recorded as a violation (the field stays None).
        """
        if any(f.kind != "frontier" for f in frontiers):
            raise ConfigError("choose_snapshot's frontiers must all be frontier options")
        _check_unique([s.view_id for s in snapshots], "snapshot ids")
        if not snapshots and not frontiers:
            raise ConfigError("choose_snapshot needs at least one snapshot or frontier")
        _check_unique([f.option_id for f in frontiers], "frontier ids")
        lines = []
        for snapshot in snapshots:
            line = f"{snapshot.view_id}: {', '.join(snapshot.object_labels) or 'no detected objects'}"
            if task.is_search and snapshot.object_ids:
                pairs = zip(snapshot.object_ids, snapshot.object_labels)
                line += "; objects " + ", ".join(f"{i}: {label}" for i, label in pairs)
            lines.append(line)
        images = snapshot_images(task, snapshots, frontiers, current_view, objects, self.config.attach_goal_image)
        values = {
            **self._task_values(task),
            "snapshots": _bullets(lines),
            "frontiers": _bullets(
                [f"{f.option_id}: {f.description}" if f.description.strip() else f.option_id for f in frontiers]
            ),
        }
        schema = _snapshot_schema([s.view_id for s in snapshots] + [f.option_id for f in frontiers])
        reply, trace = self._ask("choose_snapshot", "threedmem_choose", values, images, schema)
        choice = getattr(reply, "choice")
        chosen = next((s for s in snapshots if s.view_id == choice), None)
        if chosen is None:
            return SnapshotChoice(choice, "frontier", reason=reply.reason, trace=trace)
        violations = []
        object_id = answer = None
        if task.is_search:
            object_id = normalise_id(reply.object_id or "") or None
            if object_id not in chosen.object_ids:
                violations.append(f"object id {reply.object_id!r} is not an object of {choice}: dropped")
                object_id = None
        else:
            answer = (reply.answer or "").strip() or None
            if answer is None:
                violations.append(f"snapshot {choice} chosen without an answer")
        return SnapshotChoice(choice, "snapshot", object_id, answer, reply.reason, _noted(trace, violations))
