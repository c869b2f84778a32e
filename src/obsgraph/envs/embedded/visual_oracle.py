"""The visual oracle: a stand-in for a VLM's eyes on embedded data (DESIGN §8). Embedded data only.

It answers an :class:`~obsgraph.envs.embedded.questions.EmbeddedQuestion` (through its
:class:`~obsgraph.envs.embedded.questions.QuestionSpec`, what the question says) from the images
it is given and nothing else. Each :class:`OracleImage` carries the ground-truth instance ids of
its pixels; the oracle reads the house's ground-truth table (category, colour, state, support,
box, room) **only for instance ids present in those id buffers**, and only trusts an instance
when it covers enough pixels for the kind of question:

=============================================  ==================================  =======
question kinds                                 what must be seen                    pixels
=============================================  ==================================  =======
presence, count, room_of, function_*,          the object (and its partner for      150
knowledge, what_on, on_which, next_to, above   relations, in the same image)
colour                                         the object                           400
state                                          the object                           1200
=============================================  ==================================  =======

Pixels are counted at the resolution the answering model gets: a view is shrunk (nearest
neighbour on the id buffer, the size :func:`obsgraph.reasoning.images.encode_jpeg` gives the
RGB) so its longer side is at most :attr:`VisualOracleConfig.view_max_side_px` (360), a crop
keeps its own size; :attr:`OracleImage.resized_to` overrides both. The numbers are chosen so that
a 360² view from the middle of a room usually does not resolve a lamp's state (a floor or table
lamp covers a median of ~400–500 px there) while a crop cut from a 1280² frame does (~6000 px);
large appliances (a fridge, median ~4800 px) show their state in a wide view.

**Which object the question means.** Like a VLM, the oracle looks for instances of the named
category. When the question names a room, it decides which room each *view* shows from what is
visible: the room with the most pixels of floor and of (non-door) objects it owns (on random
views of houses 0–3 this is the room the camera stands in 94 % of the time; the rest look
through doorways). An object is placed in the room of the view that shows it largest (above the
presence threshold) and counts as "in the named room" when that is the named room; a crop shows
one object up close and never decides a room by itself, but the object it shows is recognised in
the views given with it. Candidates that disagree (a lamp of the next room, seen only through a
doorway) are resolved by the largest, with a lower confidence.

**Which room the question means.** A question names a room by its type (``"the kitchen"``) or,
when the house has several of that type, by its type and a description
(:attr:`~obsgraph.envs.embedded.questions.QuestionSpec.room_described_by`), which the oracle
checks as a VLM reading the words would: ``("with", "desk")`` fits a room of the type in which
the images show a desk (an object the category names, recognised in a view of that room: no view
showing the desk, no telling which bedroom is meant); ``("next to", "kitchen")`` fits one that
shares a wall with a kitchen and ``("size", "small")`` the smallest of its type, both read from
the rooms' outlines in the ground-truth table (the floor plan, never an object row). A room name
without a description (``"bedroom 2"``, a spec written by hand) still names that room.

**Relations** (``what_on``, ``on_which``, ``next_to``, ``above``) need one image in which both
objects are visible above the presence threshold (and, for ``next_to``, placed in the same
room). **Counts** are the number of distinct instances of the category placed in the room (each
above the presence threshold; an instance seen in several views is counted once, as if the VLM
recognised it); when another instance of the category shows in a view of the room below the
threshold the oracle cannot tell (``too_small``) rather than undercount. Counts and "no" answers
get a confidence that grows with the number of views of the room it was given
(:attr:`VisualOracleConfig.coverage_per_view`, up to :attr:`VisualOracleConfig.coverage_max`).

When it cannot tell, :attr:`OracleAnswer.answer` is None and :attr:`OracleAnswer.limitation`
says why when the relevant thing *is* in the images: ``"too_small"`` (too few pixels) or
``"needs_context"`` (seen, but not in a view of the named room, or not together with its partner);
the values are those of :data:`obsgraph.reasoning.reasoner.VisualLimitation`, so the bench can
wrap the oracle into the reasoning layer's ``VisualAnswerer`` (this package may not import it).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Literal, get_args

import numpy as np
from numpy.typing import NDArray
from PIL import Image

from obsgraph.core.checks import check_fraction, check_int, check_real
from obsgraph.core.errors import ConfigError, FormatError, NodeNotFound
from obsgraph.envs.embedded.house import GroundTruthObject, GroundTruthRoom, GroundTruthTable, House
from obsgraph.envs.embedded.questions import (
    ABOVE_MARGIN_M,
    ABOVE_MAX_GAP_M,
    NEXT_TO_RADIUS_M,
    NUMBER_WORDS,
    EmbeddedQuestion,
    QuestionSpec,
    RoomDescription,
    hangs_above,
    is_furniture,
    is_wall_item,
    names_category,
    number_word,
    shared_wall_m,
    xy_gap_m,
)

__all__ = [
    "IMAGE_KINDS",
    "ORACLE_LIMITATIONS",
    "ImageKind",
    "OracleLimitation",
    "OracleImage",
    "OracleAnswer",
    "VisualOracleConfig",
    "VisualOracle",
]

#: What an image is to the answering model: a whole view, or a crop around one object.
ImageKind = Literal["view", "crop"]
#: The accepted :data:`ImageKind` values.
IMAGE_KINDS: tuple[str, ...] = get_args(ImageKind)

#: Why the oracle cannot tell although the relevant thing is in the images (the values of the
#: reasoning layer's ``VisualLimitation``; this oracle never reports ``"occluded"``).
OracleLimitation = Literal["none", "too_small", "occluded", "needs_context"]
#: The accepted :data:`OracleLimitation` values.
ORACLE_LIMITATIONS: tuple[str, ...] = get_args(OracleLimitation)


@dataclass(frozen=True, slots=True, eq=False)
class OracleImage:
    """One image given to the oracle.

    Attributes:
        rgb: ``(H, W, 3)`` uint8 picture (what a model would see).
        instance_ids: ``(H, W)`` integer ground-truth instance ids of its pixels (0 = none).
        kind: ``"view"`` or ``"crop"``.
        resized_to: the longer side (pixels) the answering model gets it at, or None for the
            default of its kind (:class:`VisualOracleConfig`); images are never enlarged.
    """

    rgb: NDArray[np.uint8]
    instance_ids: NDArray[np.integer]
    kind: ImageKind = "view"
    resized_to: int | None = None

    def __post_init__(self) -> None:
        rgb, ids = self.rgb, self.instance_ids
        if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
            raise FormatError(f"OracleImage.rgb must be a uint8 (H, W, 3) array, got {getattr(rgb, 'shape', rgb)!r}")
        if not isinstance(ids, np.ndarray) or not np.issubdtype(ids.dtype, np.integer) or ids.shape != rgb.shape[:2]:
            raise FormatError(
                f"OracleImage.instance_ids must be an integer array of shape {rgb.shape[:2]}, got "
                f"{getattr(ids, 'dtype', type(ids).__name__)} {getattr(ids, 'shape', '')}"
            )
        if ids.size == 0:
            raise FormatError("OracleImage must not be empty")
        if ids.min() < 0 or ids.max() > np.iinfo(np.int32).max:
            raise FormatError("OracleImage.instance_ids must be in [0, 2**31)")
        if self.kind not in IMAGE_KINDS:
            raise FormatError(f"OracleImage.kind must be one of {IMAGE_KINDS}, got {self.kind!r}")
        if self.resized_to is not None and (isinstance(self.resized_to, bool) or self.resized_to < 1):
            raise FormatError(
                f"OracleImage.resized_to must be a positive side in pixels or None, got {self.resized_to!r}"
            )


@dataclass(frozen=True, slots=True)
class OracleAnswer:
    """What the oracle read from the images.

    Attributes:
        answer: the canonical answer (the generator's vocabulary), or None: cannot tell.
        confidence: in ``[0, 1]``; 0 when it cannot tell.
        reason: why, in a sentence.
        image_indices: the images (positions in the list given) the answer was read from, or
            where the limited evidence was seen.
        pixels: pixels of the deciding instance at model resolution (the smaller of the two for
            a relation; the smallest counted instance for a count); 0 when none.
        limitation: why it cannot tell although the relevant thing is in the images.
    """

    answer: str | None
    confidence: float
    reason: str
    image_indices: tuple[int, ...] = ()
    pixels: int = 0
    limitation: OracleLimitation = "none"

    def __post_init__(self) -> None:
        if not 0.0 <= self.confidence <= 1.0:
            raise FormatError(f"confidence must be in [0, 1], got {self.confidence}")
        if self.limitation not in ORACLE_LIMITATIONS:
            raise FormatError(f"limitation must be one of {ORACLE_LIMITATIONS}, got {self.limitation!r}")


@dataclass(frozen=True, slots=True)
class VisualOracleConfig:
    """Knobs of :class:`VisualOracle` (module doc).

    Attributes:
        view_max_side_px: longer side a view is shrunk to before counting pixels; None keeps it.
        crop_max_side_px: longer side a crop is shrunk to; None keeps its own size.
        presence_px: least pixels of an instance to recognise it (presence, identity, rooms,
            counts, relations).
        colour_px: least pixels to read its colour.
        state_px: least pixels to read its state (open/closed, on/off, seat up/down).
        confident: confidence of an answer all candidates agree on.
        conflicting: confidence of an answer read from the largest of disagreeing candidates.
        coverage_per_view: confidence per view of the named room for counts and "no" answers …
        coverage_max: … up to this.
        next_to_radius_m: neighbours of a ``next_to`` reference lie within this footprint gap.
        above_margin_m: see :func:`~obsgraph.envs.embedded.questions.hangs_above`.
        above_max_gap_m: see :func:`~obsgraph.envs.embedded.questions.hangs_above`.
    """

    view_max_side_px: int | None = 360
    crop_max_side_px: int | None = None
    presence_px: int = 150
    colour_px: int = 400
    state_px: int = 1200
    confident: float = 0.9
    conflicting: float = 0.5
    coverage_per_view: float = 0.2
    coverage_max: float = 0.8
    next_to_radius_m: float = NEXT_TO_RADIUS_M
    above_margin_m: float = ABOVE_MARGIN_M
    above_max_gap_m: float = ABOVE_MAX_GAP_M

    def __post_init__(self) -> None:
        for name in ("view_max_side_px", "crop_max_side_px"):
            check_int("VisualOracleConfig", name, getattr(self, name), at_least=8, or_none=True)
        if not 1 <= self.presence_px <= self.colour_px <= self.state_px:
            raise ConfigError(
                f"need 1 <= presence_px <= colour_px <= state_px, got {self.presence_px}, "
                f"{self.colour_px}, {self.state_px}"
            )
        for name in ("confident", "conflicting", "coverage_per_view", "coverage_max"):
            check_fraction("VisualOracleConfig", name, getattr(self, name))
        if self.conflicting > self.confident:
            raise ConfigError(f"conflicting ({self.conflicting}) must not exceed confident ({self.confident})")
        for name in ("next_to_radius_m", "above_margin_m", "above_max_gap_m"):
            check_real("VisualOracleConfig", name, getattr(self, name), low=0, high=5)


#: How reasons word each relation.
_RELATION_WORDS = {"what_on": "on", "on_which": "under", "next_to": "next to", "above": "above"}


def _category_is(category: str) -> Callable[[str], bool]:
    """A test for exactly ``category`` (a VLM told "lamp" looks for lamps)."""
    return lambda other: other == category


def _room_words(spec: QuestionSpec) -> str:
    """The named room as the question says it (``"the bedroom with the desk"``); a numbered room
    name (``"bedroom 2"``, a spec written by hand) takes no article."""
    room = spec.room or ""
    if spec.room_described_by is None and room[-1:].isdigit():
        return room
    return spec.room_words or "the room"


def _area_m2(polygon: Sequence[tuple[float, float]]) -> float:
    xs, ys = [p[0] for p in polygon], [p[1] for p in polygon]
    return (max(xs) - min(xs)) * (max(ys) - min(ys))


@dataclass(frozen=True, slots=True)
class _Tables:
    """The ground truth the oracle holds; only :class:`_Look` reads object rows, for visible ids."""

    objects: Mapping[int, GroundTruthObject]
    rooms: Mapping[int, GroundTruthRoom]
    floor_rooms: Mapping[int, int]
    background: frozenset[int]

    def knows(self, instance_id: int) -> bool:
        return instance_id in self.objects or instance_id in self.background

    def room_voted(self, pixels: Mapping[int, int]) -> int | None:
        """The room with the most pixels of its floor and of its non-door objects, or None."""
        votes: Counter[int] = Counter()
        for instance_id, count in pixels.items():
            if instance_id in self.floor_rooms:
                votes[self.floor_rooms[instance_id]] += count
            elif instance_id in self.objects and self.objects[instance_id].category != "door":
                votes[self.objects[instance_id].room_index] += count
        if not votes:
            return None
        return min(votes, key=lambda r: (-votes[r], r))

    def room_fits_plan(self, room_index: int, room: str, described_by: RoomDescription | None) -> bool:
        """Whether room ``room_index`` is of the named type (or name, without a description) and
        fits a description that the floor plan decides: ``("next to", type)`` (it shares a wall
        with a room of that type) or ``("size", …)`` (it is the smallest or largest of its type).
        A ``("with", …)`` description passes here; :meth:`_Look.fits` checks it."""
        r = self.rooms[room_index]
        if described_by is None:
            return room in (r.name, r.room_type)
        if r.room_type != room:
            return False
        relation, value = described_by
        if relation == "next to":
            return any(
                o.room_type == value and o.index != room_index and shared_wall_m(r.polygon_xy, o.polygon_xy) > 0
                for o in self.rooms.values()
            )
        if relation == "size":
            same = sorted((_area_m2(o.polygon_xy), o.index) for o in self.rooms.values() if o.room_type == room)
            return same[0][1] == room_index if value in ("small", "smallest") else same[-1][1] == room_index
        return True


class _Look:
    """What one call's images show: pixels per visible instance per image, each view's room, and
    the room each recognisable object is seen in (that of the view showing it largest).

    Object rows are reached only through :meth:`row`, for instances visible in the images.
    """

    def __init__(
        self, tables: _Tables, id_buffers: Sequence[NDArray[np.int32]], kinds: Sequence[str], presence_px: int
    ) -> None:
        self._tables = tables
        self.pixels: list[dict[int, int]] = []
        for ids in id_buffers:
            values, counts = np.unique(ids, return_counts=True)
            self.pixels.append({int(i): int(c) for i, c in zip(values, counts) if tables.knows(int(i))})
        self.rooms = [tables.room_voted(p) if kind == "view" else None for p, kind in zip(self.pixels, kinds)]
        best_px: dict[int, int] = {}
        self.instance_rooms: dict[int, int] = {}
        for pixels, room in zip(self.pixels, self.rooms):
            if room is None:
                continue
            for i, count in pixels.items():
                if count >= presence_px and i in tables.objects and count > best_px.get(i, 0):
                    best_px[i] = count
                    self.instance_rooms[i] = room

    def row(self, instance_id: int) -> GroundTruthObject:
        """The table row of a visible object; any other id raises :class:`NodeNotFound`."""
        if instance_id not in self._tables.objects or not any(instance_id in p for p in self.pixels):
            raise NodeNotFound(f"instance {instance_id} is not a visible object; the oracle may not look it up")
        return self._tables.objects[instance_id]

    def is_object(self, instance_id: int) -> bool:
        return instance_id in self._tables.objects

    def room_type(self, room_index: int) -> str:
        return self._tables.rooms[room_index].room_type

    def visible(self, matches: Callable[[str], bool]) -> list[int]:
        """Visible objects whose category satisfies ``matches``, by increasing id."""
        found = {i for p in self.pixels for i in p if self.is_object(i)}
        return sorted(i for i in found if matches(self.row(i).category))

    def best(self, instance_id: int) -> tuple[int, int]:
        """``(pixels, image index)`` of the first image showing ``instance_id`` largest."""
        px, negative_index = max(((p.get(instance_id, 0), -i) for i, p in enumerate(self.pixels)), default=(0, 0))
        return px, -negative_index

    def images_with(self, instance_id: int, least_px: int) -> tuple[int, ...]:
        """The images showing ``instance_id`` with at least ``least_px`` pixels."""
        return tuple(i for i, p in enumerate(self.pixels) if p.get(instance_id, 0) >= least_px)

    def fits(self, room_index: int, spec: QuestionSpec) -> bool:
        """Whether room ``room_index`` is the room ``spec`` names (module doc): of its type (or
        name) and fitting its description; ``("with", category)`` holds when an object the
        category names is recognised in that room in these images."""
        if spec.room is None or not self._tables.room_fits_plan(room_index, spec.room, spec.room_described_by):
            return False
        if spec.room_described_by is None or spec.room_described_by[0] != "with":
            return True
        name = spec.room_described_by[1]
        return any(
            room == room_index and names_category(name, self.row(i).category) for i, room in self.instance_rooms.items()
        )

    def room_views(self, spec: QuestionSpec) -> list[int]:
        """The views whose room is the one ``spec`` names."""
        return [i for i, r in enumerate(self.rooms) if r is not None and self.fits(r, spec)]

    def seen_in(self, instance_id: int, spec: QuestionSpec) -> bool:
        """Whether the object is seen in the room ``spec`` names (always true when it names none)."""
        if spec.room is None:
            return True
        found = self.instance_rooms.get(instance_id)
        return found is not None and self.fits(found, spec)


class VisualOracle:
    """Answers embedded questions from images' instance ids, with per-kind pixel thresholds.

    A stand-in for a VLM's eyes, for embedded data only (module doc): it never reads the
    ground-truth table for an instance that is not visible in the images it is given.

    Args:
        table: the house's ground-truth table (:meth:`House.ground_truth`).
        config: thresholds and confidences.
    """

    def __init__(self, table: GroundTruthTable, config: VisualOracleConfig | None = None) -> None:
        self.config = VisualOracleConfig() if config is None else config
        self._tables = _Tables(
            MappingProxyType({o.instance_id: o for o in table.objects}),
            MappingProxyType({r.index: r for r in table.rooms}),
            MappingProxyType(
                {
                    b.instance_id: b.room_index
                    for b in table.background
                    if b.kind == "floor" and b.room_index is not None
                }
            ),
            frozenset(b.instance_id for b in table.background),
        )

    @classmethod
    def from_house(cls, house: House, config: VisualOracleConfig | None = None) -> VisualOracle:
        """An oracle over ``house``'s ground-truth table."""
        return cls(house.ground_truth(), config)

    def __repr__(self) -> str:
        return f"VisualOracle({len(self._tables.objects)} objects, {len(self._tables.rooms)} rooms, {self.config})"

    # -- images ---------------------------------------------------------------------------------

    def model_instance_ids(self, image: OracleImage) -> NDArray[np.int32]:
        """The id buffer at the resolution the answering model gets ``image``: shrunk with nearest
        neighbours so the longer side is at most :attr:`OracleImage.resized_to` or the kind's
        default (never enlarged; same size as ``encode_jpeg`` gives the RGB)."""
        side = image.resized_to
        if side is None:
            side = self.config.view_max_side_px if image.kind == "view" else self.config.crop_max_side_px
        ids = np.ascontiguousarray(image.instance_ids, dtype=np.int32)
        if side is None or max(ids.shape) <= side:
            return ids
        picture = Image.fromarray(ids)
        picture.thumbnail((side, side), Image.Resampling.NEAREST, reducing_gap=None)
        return np.asarray(picture, dtype=np.int32)

    def find_room_shown(self, image: OracleImage) -> int | None:
        """The index of the room a view shows (module doc), or None for a crop or when no floor
        or object is visible."""
        return _Look(self._tables, [self.model_instance_ids(image)], [image.kind], self.config.presence_px).rooms[0]

    def objects_shown(self, image: OracleImage) -> tuple[str, ...]:
        """The categories of the objects ``image`` shows recognisably (at least ``presence_px``
        pixels at model resolution), largest first, each once: what a VLM would name when asked
        what a picture shows (e.g. a frontier's view)."""
        look = _Look(self._tables, [self.model_instance_ids(image)], [image.kind], self.config.presence_px)
        shown = sorted(
            (
                (-count, i)
                for i, count in look.pixels[0].items()
                if look.is_object(i) and count >= self.config.presence_px
            )
        )
        return tuple(dict.fromkeys(look.row(i).category for _, i in shown))

    # -- answering --------------------------------------------------------------------------------

    def answer(self, question: QuestionSpec | EmbeddedQuestion, images: Sequence[OracleImage]) -> OracleAnswer:
        """What ``images`` show about ``question`` (only its :class:`QuestionSpec` is read)."""
        spec = question.spec if isinstance(question, EmbeddedQuestion) else question
        if not isinstance(spec, QuestionSpec):
            raise FormatError(
                f"the oracle answers a QuestionSpec or an EmbeddedQuestion, got {type(question).__name__}"
            )
        if not all(isinstance(image, OracleImage) for image in images):
            raise FormatError("the oracle's images must be OracleImage records")
        look = _Look(
            self._tables,
            [self.model_instance_ids(image) for image in images],
            [i.kind for i in images],
            self.config.presence_px,
        )
        if spec.kind == "colour":
            return self._attribute(spec, look, self.config.colour_px, "colour", lambda row: row.colour)
        if spec.kind == "state":
            return self._attribute(spec, look, self.config.state_px, "state", lambda row: row.state)
        if spec.kind in ("room_of", "function_room"):
            return self._room_of(spec, look)
        if spec.kind in ("function_object", "knowledge"):
            return self._identify(spec, look)
        if spec.kind == "presence":
            return self._presence(spec, look)
        if spec.kind == "count":
            return self._count(spec, look)
        return self._relation(spec, look)

    def answer_arrays(
        self,
        question: QuestionSpec | EmbeddedQuestion,
        images: Sequence[tuple[NDArray[np.uint8], NDArray[np.integer], str]],
    ) -> OracleAnswer:
        """:meth:`answer` for plain ``(rgb, instance_ids, kind)`` triples (``kind``: ``"view"`` or
        ``"crop"``), for adapters (e.g. the bench's ``VisualAnswerer`` wrapper)."""
        records = [OracleImage(rgb, ids, kind) for rgb, ids, kind in images]  # type: ignore[arg-type]  # plain (rgb, ids, kind) triples: kind is "view" or "crop", checked by OracleImage
        return self.answer(question, records)

    # -- per kind ---------------------------------------------------------------------------------

    def _agreeing(self, values: Sequence[str]) -> float:
        return self.config.confident if len(set(values)) == 1 else self.config.conflicting

    def _coverage(self, n_views: int) -> float:
        return min(self.config.coverage_max, self.config.coverage_per_view * n_views)

    def _unseen(
        self, what: str, look: _Look, matches: Callable[[str], bool], spec: QuestionSpec | None
    ) -> OracleAnswer:
        """No candidate in the named room: 'needs_context' when one was seen elsewhere."""
        elsewhere = [i for i in look.visible(matches) if look.best(i)[0] >= self.config.presence_px]
        if spec is not None and spec.room is not None and elsewhere:
            seen = tuple(sorted({look.best(i)[1] for i in elsewhere}))
            return OracleAnswer(
                None,
                0.0,
                f"cannot tell: saw a {what} but in no view that shows {_room_words(spec)}",
                seen,
                max(look.best(i)[0] for i in elsewhere),
                "needs_context",
            )
        small = look.visible(matches)
        if small:
            px, image = max(look.best(i) for i in small)
            return OracleAnswer(None, 0.0, f"cannot tell: the {what} covers only {px} px", (image,), px, "too_small")
        return OracleAnswer(None, 0.0, f"cannot tell: no {what} in the images")

    def _attribute(
        self, spec: QuestionSpec, look: _Look, least_px: int, what: str, read: Callable[[GroundTruthObject], str | None]
    ) -> OracleAnswer:
        category = spec.category or ""
        matches = _category_is(category)
        candidates = [i for i in look.visible(matches) if look.seen_in(i, spec)]
        if not candidates:
            return self._unseen(category, look, matches, spec)
        sized = sorted(((look.best(i)[0], i) for i in candidates), reverse=True)
        qualified = [(px, i) for px, i in sized if px >= least_px]
        if not qualified:
            px, i = sized[0]
            return OracleAnswer(
                None,
                0.0,
                f"cannot tell the {what} of the {category}: it covers {px} px, {least_px} needed",
                (look.best(i)[1],),
                px,
                "too_small",
            )
        values = [read(look.row(i)) for _, i in qualified]
        px, chosen = qualified[0]
        value = values[0]
        if value is None:
            return OracleAnswer(None, 0.0, f"a {category} has no {what}", look.images_with(chosen, least_px), px)
        return OracleAnswer(
            value,
            self._agreeing([str(v) for v in values]),
            f"the {category} looks {value} ({px} px)",
            look.images_with(chosen, least_px),
            px,
        )

    def _room_of(self, spec: QuestionSpec, look: _Look) -> OracleAnswer:
        wanted = spec.phrase_categories if spec.kind == "function_room" else (spec.category or "",)
        what = " or ".join(wanted)
        least = self.config.presence_px
        candidates = [i for i in look.visible(lambda c: c in wanted) if look.best(i)[0] >= least]
        if not candidates:
            return self._unseen(what, look, lambda c: c in wanted, None)
        votes: Counter[str] = Counter()
        for i in candidates:
            if i in look.instance_rooms:
                votes[look.room_type(look.instance_rooms[i])] += look.best(i)[0]
        if not votes:
            return OracleAnswer(
                None,
                0.0,
                f"cannot tell: the {what} is seen only in crops, no view shows its room",
                tuple(sorted({look.best(i)[1] for i in candidates})),
                look.best(candidates[0])[0],
                "needs_context",
            )
        answer = min(votes, key=lambda t: (-votes[t], t))
        confidence = self.config.confident if len(votes) == 1 else self.config.conflicting
        shown = [i for i in candidates if i in look.instance_rooms and look.room_type(look.instance_rooms[i]) == answer]
        images = tuple(sorted({v for i in shown for v in look.images_with(i, least) if look.rooms[v] is not None}))
        px = max(look.best(i)[0] for i in shown)
        return OracleAnswer(answer, confidence, f"the {what} is seen in a view of a {answer}", images, px)

    def _identify(self, spec: QuestionSpec, look: _Look) -> OracleAnswer:
        wanted = spec.phrase_categories
        what = f"thing to {spec.phrase}" if spec.kind == "function_object" else f"thing that {spec.phrase}"
        least = self.config.presence_px
        candidates = [i for i in look.visible(lambda c: c in wanted) if look.seen_in(i, spec)]
        if not candidates:
            return self._unseen(what, look, lambda c: c in wanted, spec)
        sized = sorted(((look.best(i)[0], i) for i in candidates), reverse=True)
        px, chosen = sized[0]
        if px < least:
            return OracleAnswer(
                None, 0.0, f"cannot tell: the {what} covers only {px} px", (look.best(chosen)[1],), px, "too_small"
            )
        categories = [look.row(i).category for p, i in sized if p >= least]
        answer = categories[0]
        return OracleAnswer(
            answer, self._agreeing(categories), f"a {answer} is the {what}", look.images_with(chosen, least), px
        )

    def _presence(self, spec: QuestionSpec, look: _Look) -> OracleAnswer:
        category, room = spec.category or "", _room_words(spec)
        views = look.room_views(spec)
        if not views:
            return OracleAnswer(None, 0.0, f"cannot tell: no view shows {room}")
        named = look.visible(lambda c: names_category(category, c))
        seen = [i for i in named if look.seen_in(i, spec)]
        if seen:
            px, image = max(look.best(i) for i in seen)
            return OracleAnswer("yes", self.config.confident, f"a {category} is seen in a view of {room}", (image,), px)
        small = self._too_small_in(look, named, views)
        if small is not None:
            return small
        return OracleAnswer(
            "no", self._coverage(len(views)), f"no {category} in {len(views)} view(s) of {room}", tuple(views)
        )

    def _count(self, spec: QuestionSpec, look: _Look) -> OracleAnswer:
        category, room = spec.category or "", _room_words(spec)
        views = look.room_views(spec)
        if not views:
            return OracleAnswer(None, 0.0, f"cannot tell: no view shows {room}")
        named = look.visible(lambda c: names_category(category, c))
        counted = [i for i in named if look.seen_in(i, spec)]
        small = self._too_small_in(look, [i for i in named if i not in counted], views)
        if small is not None:
            return small
        if len(counted) >= len(NUMBER_WORDS):
            return OracleAnswer(None, 0.0, f"cannot tell: too many to count ({len(counted)})")
        px = min((look.best(i)[0] for i in counted), default=0)
        shown = tuple(v for v in views if any(look.pixels[v].get(i, 0) >= self.config.presence_px for i in counted))
        return OracleAnswer(
            number_word(len(counted)),
            self._coverage(len(views)),
            f"{len(counted)} distinct {category}(s) in {len(views)} view(s) of {room}",
            shown or tuple(views),
            px,
        )

    def _too_small_in(self, look: _Look, instances: Sequence[int], views: Sequence[int]) -> OracleAnswer | None:
        """'too_small' when one of ``instances`` shows in ``views`` below the presence threshold."""
        small = [
            (look.pixels[v][i], v, i)
            for v in views
            for i in instances
            if 0 < look.pixels[v].get(i, 0) < self.config.presence_px
        ]
        if not small:
            return None
        px, image, instance = max(small)
        return OracleAnswer(
            None,
            0.0,
            f"cannot tell: something like a {look.row(instance).category} covers only {px} px",
            (image,),
            px,
            "too_small",
        )

    def _relation(self, spec: QuestionSpec, look: _Look) -> OracleAnswer:
        """``what_on``, ``on_which``, ``next_to``, ``above``: both objects in one image."""
        least = self.config.presence_px
        anchor_category = spec.category if spec.kind == "on_which" else spec.reference
        anchor_category = anchor_category or ""
        anchors = [i for i in look.visible(_category_is(anchor_category)) if look.seen_in(i, spec)]
        if not anchors:
            return self._unseen(anchor_category, look, _category_is(anchor_category), spec)
        partners_of = self._partner_rule(spec, look)
        found: list[tuple[float, int, int, int, int]] = []  # (closeness, -pixels, image, anchor, partner)
        too_small: list[tuple[int, int]] = []  # (partner pixels, image) of partners below the threshold
        for anchor in anchors:
            for image, pixels in enumerate(look.pixels):
                if pixels.get(anchor, 0) < least:
                    continue
                for closeness, partner in partners_of(anchor, pixels):
                    if pixels[partner] >= least:
                        found.append((closeness, -min(pixels[partner], pixels[anchor]), image, anchor, partner))
                    else:
                        too_small.append((pixels[partner], image))
        if not found:
            px, image = max(look.best(i) for i in anchors)
            if px < least:
                return OracleAnswer(
                    None, 0.0, f"cannot tell: the {anchor_category} covers only {px} px", (image,), px, "too_small"
                )
            if too_small:
                px, image = max(too_small)
                return OracleAnswer(
                    None,
                    0.0,
                    f"cannot tell: what is {_RELATION_WORDS[spec.kind]} the {anchor_category} covers only {px} px",
                    (image,),
                    px,
                    "too_small",
                )
            return OracleAnswer(
                None,
                0.0,
                f"cannot tell: nothing {_RELATION_WORDS[spec.kind]} the {anchor_category} is visible together with it",
                (image,),
                px,
                "needs_context",
            )
        found.sort()
        _, neg_px, image, anchor, partner = found[0]
        answer_row = look.row(partner)
        answers = [look.row(p).category for *_, p in found]
        return OracleAnswer(
            answer_row.category,
            self._agreeing(answers),
            f"the {answer_row.category} and the {anchor_category} are seen together",
            tuple(sorted({f[2] for f in found if f[4] == partner})),
            -neg_px,
        )

    def _partner_rule(
        self, spec: QuestionSpec, look: _Look
    ) -> Callable[[int, dict[int, int]], list[tuple[float, int]]]:
        """For an anchor visible in an image, the visible objects in the asked relation to it, each
        with a sort key (smaller = better)."""
        config = self.config

        def objects(pixels: dict[int, int], anchor: int) -> list[int]:
            return [i for i in pixels if i != anchor and look.is_object(i)]

        if spec.kind == "what_on":
            return lambda anchor, pixels: [
                (0.0, i) for i in objects(pixels, anchor) if look.row(i).support_id == anchor
            ]
        if spec.kind == "on_which":
            return lambda anchor, pixels: [
                (0.0, i) for i in objects(pixels, anchor) if look.row(anchor).support_id == i
            ]
        if spec.kind == "above":
            return lambda anchor, pixels: [
                (0.0, i)
                for i in objects(pixels, anchor)
                if is_wall_item(look.row(i).category)
                and hangs_above(look.row(i), look.row(anchor), config.above_margin_m, config.above_max_gap_m)
            ]

        def neighbours(anchor: int, pixels: dict[int, int]) -> list[tuple[float, int]]:
            reference = look.row(anchor)
            out = []
            for i in objects(pixels, anchor):
                row = look.row(i)
                if (
                    row.support_id is None
                    and is_furniture(row.category)
                    and not names_category(reference.category, row.category)
                    and not names_category(row.category, reference.category)
                    and look.instance_rooms.get(i) == look.instance_rooms.get(anchor)
                ):
                    gap = xy_gap_m(row, reference)
                    if gap <= config.next_to_radius_m:
                        out.append((gap, i))
            return out

        return neighbours
