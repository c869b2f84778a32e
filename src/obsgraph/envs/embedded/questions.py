"""Questions about an embedded house, with answers, in OpenEQA's categories and mix (DESIGN §8).

:func:`generate_questions` reads a :class:`~obsgraph.envs.embedded.house.House`'s ground truth
and writes :class:`EmbeddedQuestion` records. Each question is built from a *template* (its
:attr:`~EmbeddedQuestion.kind`) and kept only when its answer is unambiguous in that house:

========================  ===========================  ==============================================================
kind                      OpenEQA category             example
========================  ===========================  ==============================================================
``colour``                attribute recognition        What colour is the lamp in the bedroom with the desk?
``state``                 object state recognition     Is the fridge open or closed?
``what_on``               object recognition           What is on the nightstand in the bedroom next to the kitchen?
``above``                 object recognition           What is hanging above the sofa?
``count``                 object recognition           How many chairs are in the dining room?
``presence``              object recognition           Is there a piano in the small bedroom?
``room_of``               object localization          Which room is the washing machine in?
``next_to``               spatial understanding        What is next to the bed in the largest bedroom?
``on_which``              spatial understanding        What is the kettle in the kitchen standing on?
``function_object``       functional reasoning         What can I use to heat up food in the kitchen?
``function_room``         functional reasoning         Where could I take a shower?
``knowledge``             world knowledge              Which appliance in the kitchen keeps food cold?
========================  ===========================  ==============================================================

**The mix.** The categories follow OpenEQA's proportions (:data:`OPENEQA_CATEGORY_COUNTS`, all
1,636 questions of ``open-eqa-v0.json``). Every template lists its valid questions in the house
and shuffles them (the seed's draw), keeping at most :attr:`QuestionConfig.max_per_kind`. Then
each question's category is drawn with OpenEQA's weights: the ``j``-th draw takes the category
whose slice of ``[0, 1)`` (slices as wide as the category's share, in
:data:`OPENEQA_CATEGORIES` order) holds ``(u + j·φ) mod 1``, ``u`` drawn from the seed and
``φ = (√5 − 1)/2``. Each draw on its own is a draw with OpenEQA's weights; successive draws spread
over the categories more evenly than independent ones, so a house's few questions already come
close to the mix. A draw whose category has no question left in the house is skipped (so the mix
follows OpenEQA's as long as every category has questions left); a drawn category gives its next
question from one of its templates that has some left, drawn with the seed.
:func:`question_mix_report` reports the realised mix beside OpenEQA's.

**Naming an object.** A question names its object by category and, where needed, by room
("the lamp in the kitchen"): a category found in several rooms is always qualified by the
room, and only when that room holds exactly one instance of it; a category unique in the house
is qualified with probability :attr:`QuestionConfig.optional_room_probability`. Instances count
under their *head noun* too: a table lamp is a lamp, an alarm clock is a clock, an office chair
is a chair (:func:`names_category`), so "the lamp in the kitchen" is rejected when the kitchen
holds a lamp and a table lamp.

**Naming a room** as a person would, never by the generator's numbering ("bedroom 2" is a name
only the generator knows). A room whose type is the only one in the house is named by its type
("the kitchen"). Otherwise by one description that holds for it and for no other room of its
type (:data:`RoomDescription`, drawn with the seed among those that hold):

- ``("with", category)``: "the bedroom with the desk": the room holds exactly one instance the
  category names, no other room of the type holds any; the category is a piece of furniture or
  a landmark (a tv, a mirror, a whiteboard) and is none of the question's own objects or
  answers (no "the lamp in the bedroom with the lamp", no "what is next to the bed in the
  bedroom with the desk" answered "desk");
- ``("next to", room type)``: "the bathroom next to the kitchen": the other type is the only
  one of its kind in the house, the room shares at least :data:`NEXT_TO_WALL_M` of wall with it
  (:func:`shared_wall_m`, from the rooms' outlines), and no other room of the type shares any
  wall with it;
- ``("size", "small" | "large")`` with two rooms of the type, the larger at least
  :attr:`QuestionConfig.room_size_ratio` times the smaller's floor area; ``("size", "smallest" |
  "largest")`` with three or more, by that ratio to the next one in size: "the small bedroom".

A question that needs a room no description singles out is not asked. :func:`room_phrase`
writes a description ("the bedroom next to the kitchen"); :attr:`QuestionSpec.room` holds the
room type and :attr:`QuestionSpec.room_described_by` the description's parts, while
:attr:`EmbeddedQuestion.room_index` keeps which room is meant (for the oracle's checks and tests,
never shown).

**Answers** are canonical short strings, lower case: a colour name, ``open``/``closed``,
``on``/``off``, ``up``/``down``, a category, a room type, ``yes``/``no`` or a number word.
:attr:`EmbeddedQuestion.extra_answers` lists accepted synonyms (``gray``, ``television``) and, for
a room answer, the room's descriptions as above ("the bedroom with the desk" for the room type
``bedroom``); :func:`exact_match` is the exact-answer judge.

**What a question says** is also kept machine-readable in :attr:`EmbeddedQuestion.spec`
(a :class:`QuestionSpec`: kind, named category, named room and its description, reference
object, function or fact phrase), the part of a question a VLM reads from its text. The visual
oracle (:mod:`obsgraph.envs.embedded.visual_oracle`) answers from a spec and images only; it never
sees the answer, the evidence ids, the target or the room index.

>>> from obsgraph.envs.embedded.house import generate_house
>>> questions = generate_questions(generate_house(0), n=20, seed=0)
>>> sorted({q.category for q in questions}) == sorted(OPENEQA_CATEGORIES)
True
>>> questions[0].question_id
'0-000'
"""

from __future__ import annotations

import bisect
import itertools
import math
import re
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal, get_args

import numpy as np

from obsgraph.core.checks import check_fraction, check_int, check_real, is_integer
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.envs.embedded.catalog import CATEGORIES, Placement, get_category, get_room_type
from obsgraph.envs.embedded.house import GroundTruthObject, House

__all__ = [
    "OPENEQA_CATEGORIES",
    "OPENEQA_CATEGORY_COUNTS",
    "QUESTION_KINDS",
    "CATEGORY_OF_KIND",
    "NEEDS_TAGS",
    "FUNCTION_PHRASES",
    "KNOWLEDGE_FACTS",
    "SYNONYMS",
    "NUMBER_WORDS",
    "NEXT_TO_RADIUS_M",
    "ABOVE_MARGIN_M",
    "ABOVE_MAX_GAP_M",
    "ROOM_RELATIONS",
    "ROOM_SIZES",
    "NEXT_TO_WALL_M",
    "ROOM_SIZE_RATIO",
    "LANDMARK_CATEGORIES",
    "OpenEQACategory",
    "QuestionKind",
    "NeedsTag",
    "RoomRelation",
    "RoomDescription",
    "QuestionSpec",
    "EmbeddedQuestion",
    "QuestionConfig",
    "QuestionMix",
    "generate_questions",
    "question_mix_report",
    "exact_answer_match",
    "exact_match",
    "normalise_answer",
    "names_category",
    "plural_of",
    "number_word",
    "xy_gap_m",
    "hangs_above",
    "is_furniture",
    "is_wall_item",
    "is_landmark",
    "room_phrase",
    "shared_wall_m",
]

#: The seven OpenEQA question categories, spelled as in ``open-eqa-v0.json``.
OpenEQACategory = Literal[
    "object recognition",
    "attribute recognition",
    "object state recognition",
    "object localization",
    "spatial understanding",
    "functional reasoning",
    "world knowledge",
]
#: The accepted :data:`OpenEQACategory` values, in OpenEQA's order.
OPENEQA_CATEGORIES: tuple[str, ...] = get_args(OpenEQACategory)
#: How many of the 1,636 questions of ``open-eqa-v0.json`` (HM3D and ScanNet) fall in each
#: category, in :data:`OPENEQA_CATEGORIES` order: the mix :func:`generate_questions` draws.
OPENEQA_CATEGORY_COUNTS: Mapping[str, int] = MappingProxyType(
    {
        "object recognition": 231,
        "attribute recognition": 240,
        "object state recognition": 252,
        "object localization": 263,
        "spatial understanding": 220,
        "functional reasoning": 217,
        "world knowledge": 213,
    }
)

#: The question templates (see the module table).
QuestionKind = Literal[
    "colour",
    "state",
    "what_on",
    "room_of",
    "next_to",
    "function_object",
    "knowledge",
    "count",
    "on_which",
    "function_room",
    "above",
    "presence",
]
#: The accepted :data:`QuestionKind` values; the first seven cover all seven OpenEQA categories.
QUESTION_KINDS: tuple[str, ...] = get_args(QuestionKind)

#: The OpenEQA category of each template.
CATEGORY_OF_KIND: Mapping[str, str] = MappingProxyType(
    {
        "colour": "attribute recognition",
        "state": "object state recognition",
        "what_on": "object recognition",
        "above": "object recognition",
        "count": "object recognition",
        "presence": "object recognition",
        "room_of": "object localization",
        "next_to": "spatial understanding",
        "on_which": "spatial understanding",
        "function_object": "functional reasoning",
        "function_room": "functional reasoning",
        "knowledge": "world knowledge",
    }
)

#: The mechanisms of DESIGN §8 a question can need:
#: ``room_context`` — the category exists in several rooms and the question names one;
#: ``covisibility`` — the answer needs one image showing two objects;
#: ``crop`` — a state, or an attribute or identity of a small object, needs more pixels than a
#: wide view gives; ``room_exploration`` — the whole named room must be looked at (counts, and
#: "no" answers); ``termination`` — stopping at the first look gives a wrong answer ("no").
NeedsTag = Literal["room_context", "covisibility", "crop", "room_exploration", "termination"]
#: The accepted :data:`NeedsTag` values.
NEEDS_TAGS: tuple[str, ...] = get_args(NeedsTag)

#: Functional phrases ("what can I use to …", "where could I …") and the categories that serve
#: them; the visual oracle maps a phrase back to these categories, as a VLM's common sense would.
FUNCTION_PHRASES: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "heat up food": ("microwave", "stove"),
        "boil water": ("kettle", "stove"),
        "make toast": ("toaster",),
        "keep my drinks cold": ("fridge",),
        "wash my hands": ("sink",),
        "wash the dishes": ("dishwasher", "sink"),
        "take a shower": ("shower",),
        "have a bath": ("bathtub",),
        "wash my clothes": ("washing machine",),
        "dry my laundry": ("dryer",),
        "iron a shirt": ("ironing board",),
        "sleep for the night": ("bed",),
        "hang up my coat": ("coat rack",),
        "put away my shoes": ("shoe rack",),
        "check how I look": ("mirror",),
        "print a document": ("printer",),
        "throw away rubbish": ("trash can",),
        "watch a film": ("tv",),
        "play some music": ("piano", "speaker"),
        "read the time": ("clock", "alarm clock"),
        "hang up my clothes": ("wardrobe",),
        "repair a bicycle on a sturdy table": ("workbench",),
    }
)

#: World-knowledge facts: category -> (the kind of thing it is, a fact that identifies it).
KNOWLEDGE_FACTS: Mapping[str, tuple[str, str]] = MappingProxyType(
    {
        "fridge": ("appliance", "keeps food cold"),
        "stove": ("appliance", "has burners that get hot"),
        "microwave": ("appliance", "heats food with electromagnetic waves"),
        "dishwasher": ("appliance", "cleans dirty plates with hot water"),
        "washing machine": ("appliance", "spins clothes in a drum of soapy water"),
        "dryer": ("appliance", "tumbles wet clothes in warm air"),
        "toaster": ("appliance", "browns slices of bread"),
        "kettle": ("appliance", "boils water for tea"),
        "radiator": ("object", "warms the room when hot water runs through it"),
        "piano": ("instrument", "has black and white keys"),
        "bicycle": ("vehicle", "has two wheels and pedals"),
        "car": ("vehicle", "runs on petrol or electricity"),
        "plant": ("thing", "needs sunlight and water to grow"),
        "candle": ("object", "gives light while its wick burns"),
        "bookshelf": ("piece of furniture", "is made for storing books"),
        "mirror": ("object", "shows your reflection"),
        "whiteboard": ("object", "is written on with dry-erase markers"),
        "toilet": ("fixture", "should be flushed after use"),
        "shower": ("fixture", "sprays water from overhead"),
        "bathtub": ("fixture", "can be filled with water to lie in"),
    }
)

#: Accepted alternative answers, by canonical answer.
SYNONYMS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "grey": ("gray",),
        "tv": ("television", "tv set"),
        "fridge": ("refrigerator",),
        "sofa": ("couch",),
        "washing machine": ("washer",),
        "trash can": ("bin", "garbage can", "wastebasket"),
        "nightstand": ("bedside table",),
        "laundry basket": ("hamper",),
        "monitor": ("computer screen", "screen"),
        "computer": ("pc", "desktop computer"),
        "armchair": ("arm chair",),
        "bathtub": ("bath", "tub"),
        "cooking pot": ("pot",),
        "tv stand": ("tv cabinet",),
        "microwave": ("microwave oven",),
        "stove": ("cooker",),
        "plant": ("potted plant",),
        "picture": ("painting",),
        "living room": ("lounge",),
        "on": ("switched on", "turned on"),
        "off": ("switched off", "turned off"),
        "open": ("opened",),
        "closed": ("shut",),
        "up": ("raised",),
        "down": ("lowered",),
    }
)

#: Number words by value, ``NUMBER_WORDS[3] == "three"``.
NUMBER_WORDS: tuple[str, ...] = (
    "zero",
    "one",
    "two",
    "three",
    "four",
    "five",
    "six",
    "seven",
    "eight",
    "nine",
    "ten",
    "eleven",
    "twelve",
    "thirteen",
    "fourteen",
    "fifteen",
    "sixteen",
    "seventeen",
    "eighteen",
    "nineteen",
    "twenty",
)

#: Default footprint gap (metres) within which floor furniture is "next to" a reference.
NEXT_TO_RADIUS_M = 0.5
#: Default margin (metres) around furniture within which a wall item's centre hangs "above" it.
ABOVE_MARGIN_M = 0.15
#: Default largest height (metres) of a wall item's bottom above the furniture it hangs over.
ABOVE_MAX_GAP_M = 1.0

#: How a question tells a room from the others of its type (module doc): by something it holds,
#: by the room type next door, or by its size.
RoomRelation = Literal["with", "next to", "size"]
#: The accepted :data:`RoomRelation` values.
ROOM_RELATIONS: tuple[str, ...] = get_args(RoomRelation)
#: The sizes a ``("size", …)`` description says: ``small``/``large`` of two rooms of a type,
#: ``smallest``/``largest`` of three or more.
ROOM_SIZES: tuple[str, ...] = ("small", "large", "smallest", "largest")
#: A room description's parts: ``("with", "desk")``, ``("next to", "kitchen")``,
#: ``("size", "small")`` (module doc; :func:`room_phrase` writes it out).
RoomDescription = tuple[str, str]
#: Least length (metres) of wall a room shares with the room it is described as "next to".
NEXT_TO_WALL_M = 1.0
#: Default least ratio of floor areas that makes one room of a type clearly smaller or larger.
ROOM_SIZE_RATIO = 1.5
#: Categories that are not furniture (:func:`is_furniture`) but still tell a room apart ("the
#: bedroom with the tv").
LANDMARK_CATEGORIES: tuple[str, ...] = ("tv", "mirror", "whiteboard")
#: Two rooms' outlines closer than this (metres) along a wall line share that wall.
_WALL_TOLERANCE_M = 0.01

#: Categories no template asks about by default (a door belongs to the two rooms it joins).
_DEFAULT_EXCLUDED = ("door",)
#: How colour questions name a category whose colour is that of one part (a window's frame).
_COLOUR_NOUNS = {"window": "window frame"}


# --------------------------------------------------------------------------------------------
# Records.


@dataclass(frozen=True, slots=True)
class QuestionSpec:
    """What a question says, machine-readable: all a VLM would read from its text.

    Attributes:
        kind: the template (:data:`QuestionKind`).
        category: the object category the question names as its subject (``"lamp"`` in
            "Is the lamp in the bedroom on or off?"), or None when the subject is what is asked
            (``what_on``, ``next_to``, ``above``, ``function_*``, ``knowledge``).
        room: the type of the room the question names (``"kitchen"``, ``"bedroom"``), or None.
        reference: the category of the reference object of a relation (the support of
            ``what_on``, the neighbour of ``next_to``, the furniture under ``above``), or None.
        phrase: the function phrase (a key of :data:`FUNCTION_PHRASES`) of ``function_*``, or
            the fact (a value's second item in :data:`KNOWLEDGE_FACTS`) of ``knowledge``; else
            None.
        room_described_by: how the question tells the named room from the others of its type
            (a :data:`RoomDescription`: ``("with", "desk")`` for "the bedroom with the desk"), or
            None when it names the room by its type alone ("the kitchen").
    """

    kind: QuestionKind
    category: str | None = None
    room: str | None = None
    reference: str | None = None
    phrase: str | None = None
    room_described_by: RoomDescription | None = None

    def __post_init__(self) -> None:
        if self.kind not in QUESTION_KINDS:
            raise FormatError(f"question kind must be one of {QUESTION_KINDS}, got {self.kind!r}")
        described = self.room_described_by
        if described is not None:
            if self.room is None:
                raise FormatError("a room description needs the room type it describes (room)")
            if (
                not isinstance(described, tuple)
                or len(described) != 2
                or described[0] not in ROOM_RELATIONS
                or not isinstance(described[1], str)
                or not described[1]
                or (described[0] == "size" and described[1] not in ROOM_SIZES)
            ):
                raise FormatError(
                    f"room_described_by must be (relation, value) with a relation of {ROOM_RELATIONS} "
                    f"(a size of {ROOM_SIZES} for 'size'), got {described!r}"
                )
        if self.kind in ("function_object", "function_room") and self.phrase not in FUNCTION_PHRASES:
            raise FormatError(f"a {self.kind} question needs a phrase of FUNCTION_PHRASES, got {self.phrase!r}")
        if self.kind == "knowledge" and self.phrase not in {fact for _, fact in KNOWLEDGE_FACTS.values()}:
            raise FormatError(f"a knowledge question needs a fact of KNOWLEDGE_FACTS, got {self.phrase!r}")

    @property
    def room_words(self) -> str | None:
        """The named room as the question says it ("the bedroom with the desk"), or None."""
        return None if self.room is None else room_phrase(self.room, self.room_described_by)

    @property
    def phrase_categories(self) -> tuple[str, ...]:
        """The categories the function phrase or fact refers to (``()`` for other kinds)."""
        if self.kind in ("function_object", "function_room") and self.phrase is not None:
            return FUNCTION_PHRASES[self.phrase]
        if self.kind == "knowledge":
            return tuple(c for c, (_, fact) in KNOWLEDGE_FACTS.items() if fact == self.phrase)
        return ()


@dataclass(frozen=True, slots=True)
class EmbeddedQuestion:
    """One question about an embedded house, with its answer.

    Attributes:
        question_id: stable id ``f"{house_seed}-{n:03d}"`` (``n``: position in the generated list).
        house_seed: the seed of the house it is about.
        text: the question.
        answer: the canonical short answer, lower case (module doc).
        category: its OpenEQA category (:data:`OPENEQA_CATEGORIES`).
        kind: its template (:data:`QUESTION_KINDS`).
        spec: what the question says, machine-readable (:class:`QuestionSpec`).
        evidence: the instance ids whose pixels answer it: the target, plus the reference object
            of a relation; every counted instance of a count; ``()`` for a "no".
        target_instance_id: the instance the question is about or whose category is the answer,
            or None (counts, "no" answers).
        room_index: the index of the room the question names, or None (never in the text: the
            question names the room by type and description, :attr:`QuestionSpec.room_words`).
        needs: the mechanisms it needs (:data:`NEEDS_TAGS`).
        extra_answers: other accepted answers (synonyms, a room answer's descriptions).
    """

    question_id: str
    house_seed: int
    text: str
    answer: str
    category: OpenEQACategory
    kind: QuestionKind
    spec: QuestionSpec
    evidence: tuple[int, ...]
    target_instance_id: int | None
    room_index: int | None
    needs: tuple[NeedsTag, ...] = ()
    extra_answers: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.category not in OPENEQA_CATEGORIES:
            raise FormatError(f"category must be one of {OPENEQA_CATEGORIES}, got {self.category!r}")
        if self.kind != self.spec.kind or CATEGORY_OF_KIND[self.kind] != self.category:
            raise FormatError(
                f"question {self.question_id}: kind {self.kind!r}, spec kind {self.spec.kind!r} and "
                f"category {self.category!r} disagree"
            )
        unknown = [t for t in self.needs if t not in NEEDS_TAGS]
        if unknown:
            raise FormatError(f"question {self.question_id}: unknown needs tags {unknown}; known: {NEEDS_TAGS}")
        if not self.text.strip() or not self.answer.strip() or self.answer != self.answer.lower():
            raise FormatError(f"question {self.question_id}: needs a text and a lower-case answer")


@dataclass(frozen=True, slots=True)
class QuestionConfig:
    """Knobs of :func:`generate_questions`.

    Attributes:
        kinds: the templates to use (a subset of :data:`QUESTION_KINDS`); the categories without
            a template among them are never drawn.
        max_per_kind: at most this many questions of one template per house.
        min_attribute_size_m: colour and state questions only about objects whose largest
            bounding-box side is at least this (metres).
        small_object_size_m: objects whose largest side is below this need a crop (``"crop"``)
            for their colour or identity.
        optional_room_probability: chance that an object whose category is unique in the house
            is still named with its room.
        next_to_radius_m: ``next_to`` candidates are floor-standing objects whose footprint lies
            within this distance of the reference's footprint (metres); a question is kept only
            when all candidates share one category.
        above_margin_m: a wall item hangs above a piece of furniture when its footprint centre
            lies within this distance of the furniture's footprint (metres) …
        above_max_gap_m: … and its bottom is at most this far above the furniture's top (metres).
        min_count: counts are asked only for at least this many instances …
        max_count: … and at most this many.
        absent_fraction: the share of ``presence`` questions whose answer is "no".
        excluded_categories: categories no template asks about or answers with.
        room_size_ratio: a room is described by its size ("the small bedroom") only when its
            floor area and that of the next room of its type in size differ at least this much
            (module doc).
    """

    kinds: tuple[str, ...] = QUESTION_KINDS
    max_per_kind: int = 6
    min_attribute_size_m: float = 0.15
    small_object_size_m: float = 0.35
    optional_room_probability: float = 0.5
    next_to_radius_m: float = NEXT_TO_RADIUS_M
    above_margin_m: float = ABOVE_MARGIN_M
    above_max_gap_m: float = ABOVE_MAX_GAP_M
    min_count: int = 2
    max_count: int = 8
    absent_fraction: float = 0.5
    excluded_categories: tuple[str, ...] = _DEFAULT_EXCLUDED
    room_size_ratio: float = ROOM_SIZE_RATIO

    def __post_init__(self) -> None:
        unknown = [k for k in self.kinds if k not in QUESTION_KINDS]
        if not self.kinds or unknown or len(set(self.kinds)) != len(self.kinds):
            raise ConfigError(f"kinds must be distinct kinds of {QUESTION_KINDS}, got {self.kinds}")
        check_int("QuestionConfig", "max_per_kind", self.max_per_kind, at_least=1)
        for name in (
            "min_attribute_size_m",
            "small_object_size_m",
            "next_to_radius_m",
            "above_margin_m",
            "above_max_gap_m",
        ):
            check_real("QuestionConfig", name, getattr(self, name), low=0, high=5)
        for name in ("optional_room_probability", "absent_fraction"):
            check_fraction("QuestionConfig", name, getattr(self, name))
        if not 1 <= self.min_count <= self.max_count <= len(NUMBER_WORDS) - 1:
            raise ConfigError(
                f"counts need 1 <= min_count <= max_count <= {len(NUMBER_WORDS) - 1}, got "
                f"{self.min_count}, {self.max_count}"
            )
        unknown_categories = [c for c in self.excluded_categories if c not in {s.name for s in CATEGORIES}]
        if unknown_categories:
            raise ConfigError(f"excluded_categories names unknown categories {unknown_categories}")
        check_real("QuestionConfig", "room_size_ratio", self.room_size_ratio, low=1, high=10, low_open=True)


@dataclass(frozen=True, slots=True)
class QuestionMix:
    """How many questions of each OpenEQA category and template a list holds, beside OpenEQA's mix.

    Attributes:
        by_category: count per OpenEQA category, every category listed (zeros included).
        by_kind: count per template, every template listed.
        total: the number of questions.
    """

    by_category: Mapping[str, int]
    by_kind: Mapping[str, int]
    total: int

    @property
    def shares(self) -> Mapping[str, float]:
        """Each category's share of the questions (0 to 1; all 0 for no questions)."""
        return MappingProxyType({c: n / self.total if self.total else 0.0 for c, n in self.by_category.items()})

    @property
    def openeqa_shares(self) -> Mapping[str, float]:
        """Each category's share of OpenEQA's 1,636 questions (:data:`OPENEQA_CATEGORY_COUNTS`)."""
        total = sum(OPENEQA_CATEGORY_COUNTS.values())
        return MappingProxyType({c: OPENEQA_CATEGORY_COUNTS[c] / total for c in self.by_category})

    @property
    def largest_deviation_points(self) -> float:
        """The largest difference, in percentage points, between a category's share and OpenEQA's."""
        openeqa = self.openeqa_shares
        return max(100.0 * abs(share - openeqa[c]) for c, share in self.shares.items())

    def format(self) -> str:
        """A plain-text table, one category per line (count, share, OpenEQA's count and share), then
        the templates."""
        openeqa = self.openeqa_shares
        lines = [f"{'category':26s} {'n':>5s} {'share':>6s} {'OpenEQA':>8s} {'share':>6s}"]
        lines += [
            f"{name:26s} {count:5d} {100 * self.shares[name]:5.1f}% {OPENEQA_CATEGORY_COUNTS[name]:8d} "
            f"{100 * openeqa[name]:5.1f}%"
            for name, count in self.by_category.items()
        ]
        lines.append(f"{'total':26s} {self.total:5d} {'':6s} {sum(OPENEQA_CATEGORY_COUNTS.values()):8d}")
        lines.append("kinds: " + ", ".join(f"{k}={n}" for k, n in self.by_kind.items()))
        return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# Helpers shared with the visual oracle.


def names_category(name: str, category: str) -> bool:
    """Whether the noun ``name`` names instances of ``category``: the category itself or one whose
    head noun it is (``"lamp"`` names ``"table lamp"``, ``"chair"`` names ``"office chair"``)."""
    return category == name or category.endswith(" " + name)


def plural_of(noun: str) -> str:
    """English plural of a category name (``"shelf"`` → ``"shelves"``, ``"bench"`` → ``"benches"``)."""
    head, _, last = noun.rpartition(" ")
    if last.endswith("f"):
        word = last[:-1] + "ves"
    elif last.endswith(("s", "sh", "ch", "x")):
        word = last + "es"
    else:
        word = last + "s"
    return f"{head} {word}" if head else word


def number_word(value: int) -> str:
    """The word for a count from 0 to 20 (``3`` → ``"three"``); raises :class:`FormatError` beyond."""
    if not 0 <= value < len(NUMBER_WORDS):
        raise FormatError(f"no number word for {value} (0 to {len(NUMBER_WORDS) - 1})")
    return NUMBER_WORDS[value]


def xy_gap_m(a: GroundTruthObject, b: GroundTruthObject) -> float:
    """Distance (metres) between two objects' axis-aligned footprints in the floor plane (0 when
    they overlap)."""
    dx = max(a.bbox_min[0] - b.bbox_max[0], b.bbox_min[0] - a.bbox_max[0], 0.0)
    dy = max(a.bbox_min[1] - b.bbox_max[1], b.bbox_min[1] - a.bbox_max[1], 0.0)
    return float(np.hypot(dx, dy))


def hangs_above(item: GroundTruthObject, furniture: GroundTruthObject, margin_m: float, max_gap_m: float) -> bool:
    """Whether wall item ``item`` hangs above ``furniture``: the centre of its footprint lies within
    ``margin_m`` of the furniture's footprint and its bottom is between the furniture's top (less
    5 cm) and ``max_gap_m`` above it (metres, world frame)."""
    cx = (item.bbox_min[0] + item.bbox_max[0]) / 2.0
    cy = (item.bbox_min[1] + item.bbox_max[1]) / 2.0
    inside = (
        furniture.bbox_min[0] - margin_m <= cx <= furniture.bbox_max[0] + margin_m
        and furniture.bbox_min[1] - margin_m <= cy <= furniture.bbox_max[1] + margin_m
    )
    gap = item.bbox_min[2] - furniture.bbox_max[2]
    return inside and -0.05 <= gap <= max_gap_m


def is_furniture(category: str) -> bool:
    """Whether ``category`` stands on the floor and blocks walking (a bed, not a rug or a door)."""
    spec = get_category(category)
    return spec.placement in (Placement.FLOOR_WALL, Placement.FLOOR_FREE) and spec.blocks_walking


def is_wall_item(category: str) -> bool:
    """Whether ``category`` hangs on a wall (a picture, a mirror, a shelf; not a window)."""
    return get_category(category).placement is Placement.WALL


def is_landmark(category: str) -> bool:
    """Whether ``category`` can tell a room apart ("the bedroom with the desk"): a piece of
    furniture or one of :data:`LANDMARK_CATEGORIES`."""
    return category in LANDMARK_CATEGORIES or is_furniture(category)


def room_phrase(room_type: str, described_by: RoomDescription | None = None) -> str:
    """How a question says a room: ``"the kitchen"``, ``"the bedroom with the desk"``, ``"the
    bathroom next to the kitchen"``, ``"the small bedroom"`` (module doc).

    >>> room_phrase("bedroom", ("with", "desk")), room_phrase("bedroom", ("size", "largest"))
    ('the bedroom with the desk', 'the largest bedroom')
    """
    if described_by is None:
        return f"the {room_type}"
    relation, value = described_by
    if relation == "size":
        return f"the {value} {room_type}"
    return f"the {room_type} {relation} the {value}"


def shared_wall_m(a: Sequence[tuple[float, float]], b: Sequence[tuple[float, float]]) -> float:
    """Length (metres) of wall two rectangular rooms share: how far their outlines (corners
    ``(x, y)`` on the wall centre lines, as :attr:`RoomSpec.polygon_xy
    <obsgraph.envs.embedded.house.RoomSpec.polygon_xy>`) run along one line; 0 for rooms that
    touch at a corner or not at all."""
    ax0, ax1 = min(p[0] for p in a), max(p[0] for p in a)
    ay0, ay1 = min(p[1] for p in a), max(p[1] for p in a)
    bx0, bx1 = min(p[0] for p in b), max(p[0] for p in b)
    by0, by1 = min(p[1] for p in b), max(p[1] for p in b)
    length = 0.0
    if abs(ax1 - bx0) <= _WALL_TOLERANCE_M or abs(bx1 - ax0) <= _WALL_TOLERANCE_M:
        length = max(length, min(ay1, by1) - max(ay0, by0))
    if abs(ay1 - by0) <= _WALL_TOLERANCE_M or abs(by1 - ay0) <= _WALL_TOLERANCE_M:
        length = max(length, min(ax1, bx1) - max(ax0, bx0))
    return length if length > _WALL_TOLERANCE_M else 0.0


_ARTICLES = frozenset({"a", "an", "the"})
_LEADING_PREPOSITIONS = frozenset({"in", "on", "at", "inside"})
_NUMBER_INDEX = {word: str(i) for i, word in enumerate(NUMBER_WORDS)}


def normalise_answer(text: str) -> str:
    """An answer in comparable form: lower case, punctuation and articles dropped, a leading
    preposition dropped (``"In the kitchen."`` → ``"kitchen"``), number words as digits."""
    words = re.sub(r"[^a-z0-9 ]+", " ", text.lower().replace("-", " ")).split()
    words = [w for w in words if w not in _ARTICLES]
    if len(words) > 1 and words[0] in _LEADING_PREPOSITIONS:
        words = words[1:]
    return " ".join(_NUMBER_INDEX.get(w, w) for w in words)


def exact_match(answer: str | None, question: EmbeddedQuestion) -> bool:
    """The exact-answer judge: whether ``answer`` equals the question's answer or one of its
    extra answers after :func:`normalise_answer` (a category answer may also be plural).
    ``None`` (cannot tell) never matches."""
    return exact_answer_match(answer, question.answer, question.extra_answers)


def exact_answer_match(answer: str | None, reference: str, extra_answers: Sequence[str] = ()) -> bool:
    """Whether ``answer`` equals ``reference`` or one of ``extra_answers`` after
    :func:`normalise_answer`, each also in the plural; ``None`` never matches (any question's
    exact judge, e.g. OpenEQA's with an offline reasoner).

    >>> exact_answer_match("Sofas", "sofa"), exact_answer_match(None, "sofa")
    (True, False)
    """
    if answer is None:
        return False
    given = normalise_answer(answer)
    accepted = {normalise_answer(a) for a in (reference, *extra_answers)}
    accepted |= {normalise_answer(plural_of(a)) for a in (reference, *extra_answers)}
    return given in accepted


# --------------------------------------------------------------------------------------------
# Generation.

#: The golden ratio's fractional part: the step of the category draw (module doc).
_GOLDEN_STEP = (math.sqrt(5.0) - 1.0) / 2.0


@dataclass(frozen=True, slots=True)
class _Draft:
    kind: QuestionKind
    text: str
    answer: str
    spec: QuestionSpec
    evidence: tuple[int, ...]
    target: int | None
    room_index: int | None
    needs: tuple[NeedsTag, ...]
    extra_answers: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class _RoomRef:
    """A room as a question names it: its index (never said), its type and its description."""

    index: int
    room_type: str
    described_by: RoomDescription | None

    @property
    def words(self) -> str:
        return room_phrase(self.room_type, self.described_by)


def _related(a: str, b: str) -> bool:
    """Whether one of two category names names the other (``"lamp"`` and ``"table lamp"``)."""
    return names_category(a, b) or names_category(b, a)


def _area_m2(polygon: Sequence[tuple[float, float]]) -> float:
    xs, ys = [p[0] for p in polygon], [p[1] for p in polygon]
    return (max(xs) - min(xs)) * (max(ys) - min(ys))


@dataclass(slots=True)
class _Context:
    """The house as the builders read it: rows by room, the rooms' descriptions, the rng and the
    config."""

    house: House
    config: QuestionConfig
    rng: np.random.Generator
    objects: tuple[GroundTruthObject, ...] = field(init=False)
    by_id: dict[int, GroundTruthObject] = field(init=False)
    by_room: dict[int, list[GroundTruthObject]] = field(init=False)
    rooms_of_type: dict[str, list[int]] = field(init=False)
    descriptions: dict[int, tuple[RoomDescription, ...]] = field(init=False)

    def __post_init__(self) -> None:
        excluded = set(self.config.excluded_categories)
        self.objects = tuple(o for o in self.house.ground_truth().objects if o.category not in excluded)
        self.by_id = {o.instance_id: o for o in self.objects}
        self.by_room = {r.index: [] for r in self.house.rooms}
        for o in self.objects:
            self.by_room[o.room_index].append(o)
        self.rooms_of_type = {}
        for room in self.house.rooms:
            self.rooms_of_type.setdefault(room.room_type, []).append(room.index)
        self.descriptions = {room.index: self._descriptions_of(room.index) for room in self.house.rooms}

    def _descriptions_of(self, room_index: int) -> tuple[RoomDescription, ...]:
        """Every description that tells room ``room_index`` from the other rooms of its type
        (module doc); ``()`` for a room alone of its type (its type names it)."""
        rooms = self.house.rooms
        room = rooms[room_index]
        others = [i for i in self.rooms_of_type[room.room_type] if i != room_index]
        if not others:
            return ()
        found: list[RoomDescription] = []
        for category in sorted({o.category for o in self.by_room[room_index]}):
            if (
                is_landmark(category)
                and len(self.named(category, room_index)) == 1
                and not any(self.named(category, i) for i in others)
            ):
                found.append(("with", category))
        for other_type in sorted(self.rooms_of_type):
            members = self.rooms_of_type[other_type]
            if other_type == room.room_type or len(members) != 1:
                continue
            neighbour = rooms[members[0]].polygon_xy
            if shared_wall_m(room.polygon_xy, neighbour) >= NEXT_TO_WALL_M and not any(
                shared_wall_m(rooms[i].polygon_xy, neighbour) > 0.0 for i in others
            ):
                found.append(("next to", other_type))
        by_area = sorted(self.rooms_of_type[room.room_type], key=lambda i: (_area_m2(rooms[i].polygon_xy), i))
        areas = [_area_m2(rooms[i].polygon_xy) for i in by_area]
        ratio = self.config.room_size_ratio
        small, large = ("small", "large") if len(by_area) == 2 else ("smallest", "largest")
        if by_area[0] == room_index and areas[1] >= ratio * areas[0]:
            found.append(("size", small))
        if by_area[-1] == room_index and areas[-1] >= ratio * areas[-2]:
            found.append(("size", large))
        return tuple(found)

    def pick(self, options: Sequence[str]) -> str:
        """One of ``options``, drawn with the rng."""
        return options[int(self.rng.integers(len(options)))]

    def named(self, name: str, room_index: int | None = None) -> list[GroundTruthObject]:
        """Instances ``name`` names (head nouns included), in the house or in one room."""
        rows = self.objects if room_index is None else self.by_room[room_index]
        return [o for o in rows if names_category(name, o.category)]

    def room_type(self, room_index: int) -> str:
        return self.house.rooms[room_index].room_type

    def is_alone(self, room_index: int) -> bool:
        """Whether the room is the only one of its type (its type names it)."""
        return len(self.rooms_of_type[self.room_type(room_index)]) == 1

    def usable(self, room_index: int, avoid: Sequence[str]) -> list[RoomDescription]:
        """The room's descriptions that mention none of the question's categories ``avoid``."""
        return [d for d in self.descriptions[room_index] if d[0] != "with" or not any(_related(d[1], a) for a in avoid)]

    def can_name(self, room_index: int, avoid: Sequence[str] = ()) -> bool:
        """Whether a question avoiding ``avoid`` can name the room unambiguously."""
        return self.is_alone(room_index) or bool(self.usable(room_index, avoid))

    def room_ref(self, room_index: int, avoid: Sequence[str] = ()) -> _RoomRef | None:
        """How a question about categories ``avoid`` names the room: by its type when it is
        alone of its type, else by one usable description (a relation, then one of its
        descriptions, drawn with the rng); None when none is usable."""
        room_type = self.room_type(room_index)
        if self.is_alone(room_index):
            return _RoomRef(room_index, room_type, None)
        usable = self.usable(room_index, avoid)
        if not usable:
            return None
        relations = [r for r in ROOM_RELATIONS if any(d[0] == r for d in usable)]
        relation = self.pick(relations)
        values = [d[1] for d in usable if d[0] == relation]
        return _RoomRef(room_index, room_type, (relation, self.pick(values)))

    def naming(
        self, row: GroundTruthObject, avoid: Sequence[str] = ()
    ) -> tuple[_RoomRef | None, tuple[NeedsTag, ...]] | None:
        """How a question names ``row`` by category: ``(the room named, needs)`` (the room None
        when none is named), or None when it cannot be named unambiguously (module doc). A room
        description mentions neither ``row``'s category nor ``avoid``."""
        if len(self.named(row.category, row.room_index)) != 1:
            return None
        avoid = (row.category, *avoid)
        if len(self.named(row.category)) > 1:
            ref = self.room_ref(row.room_index, avoid)
            return None if ref is None else (ref, ("room_context",))
        if self.rng.random() < self.config.optional_room_probability:
            ref = self.room_ref(row.room_index, avoid)
            if ref is not None:
                return ref, ()
        return None, ()

    def room_answers(self, rooms: set[int], answer: str) -> tuple[str, ...]:
        """Accepted answers beside the room type ``answer``: its synonyms, and every
        description of each room in ``rooms`` that has one ("the bedroom with the desk")."""
        phrases = [room_phrase(self.room_type(r), d) for r in sorted(rooms) for d in self.descriptions[r]]
        return tuple(dict.fromkeys((*SYNONYMS.get(answer, ()), *phrases)))

    def is_small(self, row: GroundTruthObject) -> bool:
        return _size_m(row) < self.config.small_object_size_m


def _size_m(row: GroundTruthObject) -> float:
    return float(max(hi - lo for lo, hi in zip(row.bbox_min, row.bbox_max)))


def _in_room(ref: _RoomRef) -> str:
    """``"in the kitchen"``, ``"in the bedroom with the desk"``."""
    return f"in {ref.words}"


def _qualified(category: str, ref: _RoomRef | None) -> str:
    """``"lamp in the bedroom with the desk"`` or ``"lamp"``."""
    return f"{category} {_in_room(ref)}" if ref is not None else category


def _spec(
    kind: QuestionKind,
    category: str | None,
    ref: _RoomRef | None,
    reference: str | None = None,
    phrase: str | None = None,
) -> QuestionSpec:
    return QuestionSpec(
        kind,
        category,
        None if ref is None else ref.room_type,
        reference,
        phrase,
        None if ref is None else ref.described_by,
    )


def _index(ref: _RoomRef | None) -> int | None:
    return None if ref is None else ref.index


def _article(noun: str) -> str:
    return ("an " if noun[0] in "aeiou" else "a ") + noun


def _colour(ctx: _Context) -> list[_Draft]:
    templates = (
        "What colour is the {x}?",
        "What color is the {x}?",
        "Which colour is the {x}?",
        "What is the colour of the {x}?",
    )
    drafts = []
    for row in ctx.objects:
        if _size_m(row) < ctx.config.min_attribute_size_m:
            continue
        naming = ctx.naming(row)
        if naming is None:
            continue
        ref, needs = naming
        text = ctx.pick(templates).format(x=_qualified(_COLOUR_NOUNS.get(row.category, row.category), ref))
        needs = needs + (("crop",) if ctx.is_small(row) else ())
        drafts.append(
            _Draft(
                "colour",
                text,
                row.colour,
                _spec("colour", row.category, ref),
                (row.instance_id,),
                row.instance_id,
                _index(ref),
                needs,
                SYNONYMS.get(row.colour, ()),
            )
        )
    return drafts


def _state(ctx: _Context) -> list[_Draft]:
    templates = {
        "closed": (
            "Is the {c}{r} open or closed?",
            "Is the {c}{r} currently open or shut?",
            "Has the {c}{r} been left open, or is it closed?",
        ),
        "off": (
            "Is the {c}{r} on or off?",
            "Is the {c}{r} switched on or off?",
            "Is the {c}{r} turned on right now, or off?",
        ),
        "down": (
            "Is the seat of the {c}{r} up or down?",
            "Is the {c} seat{r} up or down?",
            "Has the seat of the {c}{r} been left up, or is it down?",
        ),
    }
    drafts = []
    for row in ctx.objects:
        spec = get_category(row.category).state
        if spec is None or row.state is None or _size_m(row) < ctx.config.min_attribute_size_m:
            continue
        naming = ctx.naming(row)
        if naming is None:
            continue
        ref, needs = naming
        suffix = f" {_in_room(ref)}" if ref is not None else ""
        text = ctx.pick(templates[spec.values[0]]).format(c=row.category, r=suffix)
        drafts.append(
            _Draft(
                "state",
                text,
                row.state,
                _spec("state", row.category, ref),
                (row.instance_id,),
                row.instance_id,
                _index(ref),
                ("crop", *needs),
                SYNONYMS.get(row.state, ()),
            )
        )
    return drafts


def _supported_by(ctx: _Context, support: GroundTruthObject) -> list[GroundTruthObject]:
    return [o for o in ctx.objects if o.support_id == support.instance_id]


def _what_on(ctx: _Context) -> list[_Draft]:
    templates = ("What is on the {x}?", "What is standing on the {x}?", "What object sits on top of the {x}?")
    drafts = []
    for support in ctx.objects:
        items = _supported_by(ctx, support)
        if not items or len({o.category for o in items}) != 1:
            continue
        answer = items[0].category
        naming = ctx.naming(support, (answer,))
        if naming is None:
            continue
        ref, needs = naming
        text = ctx.pick(templates).format(x=_qualified(support.category, ref))
        needs = ("covisibility", *needs, *(("crop",) if all(ctx.is_small(o) for o in items) else ()))
        drafts.append(
            _Draft(
                "what_on",
                text,
                answer,
                _spec("what_on", None, ref, support.category),
                (items[0].instance_id, support.instance_id),
                items[0].instance_id,
                _index(ref),
                needs,
                SYNONYMS.get(answer, ()),
            )
        )
    return drafts


def _above(ctx: _Context) -> list[_Draft]:
    templates = (
        "What is hanging above the {x}?",
        "What is on the wall above the {x}?",
        "What hangs on the wall over the {x}?",
    )
    drafts = []
    for furniture in ctx.objects:
        if not is_furniture(furniture.category):
            continue
        items = [
            o
            for o in ctx.by_room[furniture.room_index]
            if is_wall_item(o.category)
            and hangs_above(o, furniture, ctx.config.above_margin_m, ctx.config.above_max_gap_m)
        ]
        if not items or len({o.category for o in items}) != 1:
            continue
        answer = items[0].category
        naming = ctx.naming(furniture, (answer,))
        if naming is None:
            continue
        ref, needs = naming
        text = ctx.pick(templates).format(x=_qualified(furniture.category, ref))
        drafts.append(
            _Draft(
                "above",
                text,
                answer,
                _spec("above", None, ref, furniture.category),
                (items[0].instance_id, furniture.instance_id),
                items[0].instance_id,
                _index(ref),
                ("covisibility", *needs),
                SYNONYMS.get(answer, ()),
            )
        )
    return drafts


def _count(ctx: _Context) -> list[_Draft]:
    templates = ("How many {p} are {r}?", "How many {p} are there {r}?", "Count the {p} {r}: how many are there?")
    drafts = []
    for room in ctx.house.rooms:
        counts = Counter(o.category for o in ctx.by_room[room.index])
        for category in sorted(counts):
            rows = ctx.named(category, room.index)
            if len(rows) != counts[category] or not ctx.config.min_count <= len(rows) <= ctx.config.max_count:
                continue
            ref = ctx.room_ref(room.index, (category,))
            if ref is None:
                continue
            text = ctx.pick(templates).format(p=plural_of(category), r=_in_room(ref))
            needs: tuple[NeedsTag, ...] = ("room_exploration",)
            if len(ctx.named(category)) > len(rows):
                needs = ("room_context", *needs)
            drafts.append(
                _Draft(
                    "count",
                    text,
                    number_word(len(rows)),
                    _spec("count", category, ref),
                    tuple(o.instance_id for o in rows),
                    None,
                    room.index,
                    needs,
                    (str(len(rows)),),
                )
            )
    return drafts


def _presence(ctx: _Context) -> list[_Draft]:
    templates = ("Is there {a} {r}?", "Does {n} have {a}?", "Can you see any {p} {r}?")
    present: list[tuple[int, str]] = []
    absent: list[tuple[int, str]] = []
    for room in ctx.house.rooms:
        here = {o.category for o in ctx.by_room[room.index]}
        for spec in CATEGORIES:
            if spec.name in ctx.config.excluded_categories or not ctx.can_name(room.index, (spec.name,)):
                continue
            rows = ctx.named(spec.name, room.index)
            if spec.name in here and all(o.category == spec.name for o in rows):
                present.append((room.index, spec.name))
            elif (
                not rows
                and spec.weight_in(room.room_type, dense=ctx.house.config.long_tail) > 0
                and not _is_anchor_of(spec.name, room.room_type)
            ):
                absent.append((room.index, spec.name))
    n_each = ctx.config.max_per_kind
    n_absent = round(n_each * ctx.config.absent_fraction)
    chosen = [(r, c, True) for r, c in _sample(ctx, present, n_each - n_absent)]
    chosen += [(r, c, False) for r, c in _sample(ctx, absent, n_absent)]
    drafts = []
    for room_index, category, is_there in chosen:
        ref = ctx.room_ref(room_index, (category,))
        if ref is None:  # not reached: can_name above
            continue
        words = ref.words
        text = ctx.pick(templates).format(a=_article(category), r=_in_room(ref), n=words, p=plural_of(category))
        rows = ctx.named(category, room_index)
        needs: tuple[NeedsTag, ...] = (
            ("room_exploration", "termination")
            if not is_there
            else (("room_context",) if len(ctx.named(category)) > len(rows) else ())
        )
        drafts.append(
            _Draft(
                "presence",
                text,
                "yes" if is_there else "no",
                _spec("presence", category, ref),
                tuple(o.instance_id for o in rows),
                rows[0].instance_id if rows else None,
                room_index,
                needs,
            )
        )
    return drafts


def _is_anchor_of(category: str, room_type: str) -> bool:
    """Whether every room of ``room_type`` is furnished with ``category`` (asking is pointless)."""
    return any(
        category in a.categories and len(a.categories) == 1 and a.probability >= 1.0
        for a in get_room_type(room_type).anchors
    )


def _sample(ctx: _Context, items: list[tuple[int, str]], n: int) -> list[tuple[int, str]]:
    order = ctx.rng.permutation(len(items))[:n]
    return [items[int(i)] for i in sorted(order)]


def _room_of(ctx: _Context) -> list[_Draft]:
    templates = (
        "Which room is the {x} in?",
        "Where is the {x}?",
        "In which room can I find the {x}?",
        "Which room has the {x}?",
    )
    drafts = []
    for category in sorted({o.category for o in ctx.objects}):
        rows = ctx.named(category)
        if len(rows) != 1:
            continue
        row = rows[0]
        answer = ctx.room_type(row.room_index)
        text = ctx.pick(templates).format(x=category)
        drafts.append(
            _Draft(
                "room_of",
                text,
                answer,
                QuestionSpec("room_of", category),
                (row.instance_id,),
                row.instance_id,
                None,
                (),
                ctx.room_answers({row.room_index}, answer),
            )
        )
    return drafts


def _next_to(ctx: _Context) -> list[_Draft]:
    templates = (
        "What is next to the {x}?",
        "What stands beside the {x}?",
        "What piece of furniture is right next to the {x}?",
    )
    drafts = []
    for reference in ctx.objects:
        if not is_furniture(reference.category):
            continue
        near = sorted(
            (xy_gap_m(o, reference), o.instance_id)
            for o in ctx.by_room[reference.room_index]
            if o.support_id is None
            and is_furniture(o.category)
            and not names_category(reference.category, o.category)
            and not names_category(o.category, reference.category)
            and xy_gap_m(o, reference) <= ctx.config.next_to_radius_m
        )
        categories = {ctx.by_id[i].category for _, i in near}
        if len(categories) != 1:
            continue
        nearest = ctx.by_id[near[0][1]]
        naming = ctx.naming(reference, (nearest.category,))
        if naming is None:
            continue
        ref, needs = naming
        text = ctx.pick(templates).format(x=_qualified(reference.category, ref))
        drafts.append(
            _Draft(
                "next_to",
                text,
                nearest.category,
                _spec("next_to", None, ref, reference.category),
                tuple(i for _, i in near) + (reference.instance_id,),
                nearest.instance_id,
                _index(ref),
                ("covisibility", *needs),
                SYNONYMS.get(nearest.category, ()),
            )
        )
    return drafts


def _on_which(ctx: _Context) -> list[_Draft]:
    templates = ("What is the {x} standing on?", "What piece of furniture is the {x} on?", "On what is the {x} placed?")
    drafts = []
    for row in ctx.objects:
        support = ctx.by_id.get(row.support_id) if row.support_id is not None else None
        if support is None:
            continue
        naming = ctx.naming(row, (support.category,))
        if naming is None:
            continue
        ref, needs = naming
        text = ctx.pick(templates).format(x=_qualified(row.category, ref))
        needs = ("covisibility", *needs, *(("crop",) if ctx.is_small(row) else ()))
        drafts.append(
            _Draft(
                "on_which",
                text,
                support.category,
                _spec("on_which", row.category, ref),
                (row.instance_id, support.instance_id),
                support.instance_id,
                _index(ref),
                needs,
                SYNONYMS.get(support.category, ()),
            )
        )
    return drafts


def _function_object(ctx: _Context) -> list[_Draft]:
    templates = (
        "What can I use to {f} {r}?",
        "If I want to {f} {r}, what should I use?",
        "What is there {r} that I could use to {f}?",
    )
    drafts = []
    for room in ctx.house.rooms:
        for phrase, categories in FUNCTION_PHRASES.items():
            rows = [o for c in categories for o in ctx.named(c, room.index)]
            found = {o.category for o in rows}
            if len(found) != 1 or found - set(categories) or not ctx.can_name(room.index, categories):
                continue
            answer = found.pop()
            ref = ctx.room_ref(room.index, categories)
            if ref is None:  # not reached: can_name above
                continue
            text = ctx.pick(templates).format(f=phrase, r=_in_room(ref))
            needs: tuple[NeedsTag, ...] = (
                ("room_context",) if any(o.room_index != room.index for c in categories for o in ctx.named(c)) else ()
            )
            drafts.append(
                _Draft(
                    "function_object",
                    text,
                    answer,
                    _spec("function_object", None, ref, None, phrase),
                    tuple(o.instance_id for o in rows),
                    rows[0].instance_id,
                    room.index,
                    needs,
                    SYNONYMS.get(answer, ()),
                )
            )
    return drafts


def _function_room(ctx: _Context) -> list[_Draft]:
    templates = ("Where could I {f}?", "Which room should I go to if I want to {f}?", "Where in the house can I {f}?")
    drafts = []
    for phrase, categories in FUNCTION_PHRASES.items():
        rows = [o for c in categories for o in ctx.named(c)]
        types = {ctx.room_type(o.room_index) for o in rows}
        if len(types) != 1:
            continue
        answer = types.pop()
        text = ctx.pick(templates).format(f=phrase)
        drafts.append(
            _Draft(
                "function_room",
                text,
                answer,
                QuestionSpec("function_room", None, None, None, phrase),
                tuple(o.instance_id for o in rows),
                rows[0].instance_id,
                None,
                (),
                ctx.room_answers({o.room_index for o in rows}, answer),
            )
        )
    return drafts


def _knowledge(ctx: _Context) -> list[_Draft]:
    templates = ("Which {k} {r} {f}?", "What {k} {r} {f}?", "{R}, which {k} {f}?")
    drafts = []
    for room in ctx.house.rooms:
        for category, (kind_noun, fact) in KNOWLEDGE_FACTS.items():
            rows = ctx.named(category, room.index)
            if not rows or any(o.category != category for o in rows) or not ctx.can_name(room.index, (category,)):
                continue
            ref = ctx.room_ref(room.index, (category,))
            if ref is None:  # not reached: can_name above
                continue
            in_room = _in_room(ref)
            text = ctx.pick(templates).format(k=kind_noun, r=in_room, f=fact, R=in_room[0].upper() + in_room[1:])
            needs: tuple[NeedsTag, ...] = ("room_context",) if len(ctx.named(category)) > len(rows) else ()
            drafts.append(
                _Draft(
                    "knowledge",
                    text,
                    category,
                    _spec("knowledge", None, ref, None, fact),
                    tuple(o.instance_id for o in rows),
                    rows[0].instance_id,
                    room.index,
                    needs,
                    SYNONYMS.get(category, ()),
                )
            )
    return drafts


_BUILDERS: Mapping[str, Callable[[_Context], list[_Draft]]] = MappingProxyType(
    {
        "colour": _colour,
        "state": _state,
        "what_on": _what_on,
        "room_of": _room_of,
        "next_to": _next_to,
        "function_object": _function_object,
        "knowledge": _knowledge,
        "count": _count,
        "on_which": _on_which,
        "function_room": _function_room,
        "above": _above,
        "presence": _presence,
    }
)


def generate_questions(
    house: House, n: int | None = None, seed: int = 0, config: QuestionConfig | None = None
) -> list[EmbeddedQuestion]:
    """Questions about ``house`` with unambiguous answers, in OpenEQA's mix (module doc),
    deterministic in ``seed``.

    Every template of ``config.kinds`` lists its valid questions in the house (phrasing, room
    descriptions and optional room names drawn with the seed), shuffles them and keeps
    ``config.max_per_kind`` whose texts no earlier template took. The questions are then drawn
    category by category with OpenEQA's weights (:data:`OPENEQA_CATEGORY_COUNTS`; a category
    with nothing left is skipped), each from one of the category's templates that has some left
    (drawn with the seed), and the first ``n`` kept (all when ``n`` is None; fewer when the
    house offers fewer). A shorter ``n`` gives a prefix of a longer one. Question texts are
    unique.

    Raises:
        ConfigError: ``n`` is negative, or ``seed`` is not a non-negative integer.
    """
    config = QuestionConfig() if config is None else config
    if n is not None and (isinstance(n, bool) or n < 0):
        raise ConfigError(f"n must be a non-negative integer or None, got {n!r}")
    if not is_integer(seed) or seed < 0:
        raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
    ctx = _Context(house, config, np.random.default_rng([seed, house.seed]))
    pools: dict[str, list[_Draft]] = {}
    texts: set[str] = set()
    for kind in config.kinds:
        drafts = _BUILDERS[kind](ctx)
        kept: list[_Draft] = []
        for i in ctx.rng.permutation(len(drafts)):
            draft = drafts[int(i)]
            if draft.text not in texts and len(kept) < config.max_per_kind:
                texts.add(draft.text)
                kept.append(draft)
        pools[kind] = kept[::-1]  # popped from the end
    ordered = _draw(pools, config.kinds, float(ctx.rng.random()), ctx.rng, n)
    return [
        EmbeddedQuestion(
            question_id=f"{house.seed}-{index:03d}",
            house_seed=house.seed,
            text=d.text,
            answer=d.answer,
            category=CATEGORY_OF_KIND[d.kind],  # type: ignore[arg-type]  # CATEGORY_OF_KIND maps to the category Literals
            kind=d.kind,
            spec=d.spec,
            evidence=d.evidence,
            target_instance_id=d.target,
            room_index=d.room_index,
            needs=d.needs,
            extra_answers=d.extra_answers,
        )
        for index, d in enumerate(ordered)
    ]


def _draw(
    pools: dict[str, list[_Draft]], kinds: Sequence[str], offset: float, rng: np.random.Generator, n: int | None
) -> list[_Draft]:
    """The drafts of ``pools`` (each a stack, next draft last) in the order of the category draw
    (module doc): the ``j``-th draw's category holds ``(offset + j·φ) mod 1`` in the slices of
    OpenEQA's shares; a category with nothing left is skipped; up to ``n`` drafts (all when None)."""
    total = sum(OPENEQA_CATEGORY_COUNTS.values())
    bounds = list(itertools.accumulate(OPENEQA_CATEGORY_COUNTS[c] / total for c in OPENEQA_CATEGORIES))
    templates = {c: [k for k in kinds if CATEGORY_OF_KIND[k] == c] for c in OPENEQA_CATEGORIES}
    left = sum(len(p) for p in pools.values())
    wanted = left if n is None else min(n, left)
    ordered: list[_Draft] = []
    j = 0
    while len(ordered) < wanted:
        point = (offset + j * _GOLDEN_STEP) % 1.0
        j += 1
        category = OPENEQA_CATEGORIES[min(bisect.bisect_right(bounds, point), len(bounds) - 1)]
        open_kinds = [k for k in templates[category] if pools[k]]
        if open_kinds:
            ordered.append(pools[open_kinds[int(rng.integers(len(open_kinds)))]].pop())
    return ordered


def question_mix_report(questions: Sequence[EmbeddedQuestion]) -> QuestionMix:
    """Count ``questions`` per OpenEQA category and per template (every one listed, zeros
    included); the :class:`QuestionMix` also gives the shares beside OpenEQA's."""
    by_category = Counter[str](q.category for q in questions)
    by_kind = Counter[str](q.kind for q in questions)
    return QuestionMix(
        MappingProxyType({c: by_category[c] for c in OPENEQA_CATEGORIES}),
        MappingProxyType({k: by_kind[k] for k in QUESTION_KINDS}),
        len(questions),
    )
