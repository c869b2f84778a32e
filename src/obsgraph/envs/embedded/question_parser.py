"""Free-form questions about an embedded house, read as the question kinds the visual oracle answers.

The visual oracle (:mod:`obsgraph.envs.embedded.visual_oracle`) answers a
:class:`~obsgraph.envs.embedded.questions.QuestionSpec` from images; the question generator
(:mod:`obsgraph.envs.embedded.questions`) writes a spec beside each question it asks. A person
writes other words: "What color is the couch?", "Is the fridge door open?", "How many candles
are in the room with the dining table?". :func:`parse_question` reads such a text into a spec,
as a VLM reads a question, or says plainly why it cannot (:attr:`ParsedQuestion.reason`).

**What it reads.** The text is lower-cased, contractions expanded ("what's") and US spellings
made British ("color" → "colour", "gray" → "grey"). Then, left to right, longest phrase first:

- *objects*: every catalog category, its plural, the synonyms of
  :data:`~obsgraph.envs.embedded.questions.SYNONYMS` and :data:`OBJECT_SYNONYMS` ("couch",
  "garbage can", "television"), and a multi-word category's head noun when that is no category
  itself ("table", "basket"), resolved by the named room's catalog furniture ("the table in the
  dining room" is the dining table); a part word after an object ("the fridge *door*", "the
  toilet *seat*", "the window *frame*") names the object;
- *rooms*: a room type or a synonym (:data:`ROOM_SYNONYMS`: "lounge", "study"), before an object
  as an adjective ("the kitchen counter") or after a preposition, with what tells it from the
  other rooms of its type: a size ("the small bedroom", "the bigger bathroom"), what it holds
  ("the bedroom with the desk", "that has a desk") or the room next door ("the bathroom next
  to / beside / by the kitchen"); "the room with the bed" (no type) takes the room type of the
  house whose catalog furniture most likely holds a bed, "the room next to the kitchen" the one
  type sharing a wall with the kitchen. A description is dropped when the house has one room of
  the type (its type names it), as the generator does;
- *functions and facts*: the :data:`~obsgraph.envs.embedded.questions.FUNCTION_PHRASES` and
  :data:`~obsgraph.envs.embedded.questions.KNOWLEDGE_FACTS` whose content words (stemmed, through
  a small thesaurus, :data:`PHRASE_WORDS`: "movie" → "film", "cool" → "cold") the text holds, at
  least :attr:`QuestionParserConfig.min_phrase_share` of them.

**The kind.** Each kind of :data:`~obsgraph.envs.embedded.questions.QUESTION_KINDS` scores its
keyword cues (:data:`KIND_CUES`, regular expressions over the text with its objects written
``X`` and its room ``R``: ``"how many"`` for a count, ``"X ... on$"`` for what X stands on) plus
:attr:`QuestionParserConfig.similarity_weight` times the best cosine similarity of that masked
text to the kind's templates (:data:`KIND_TEMPLATES`, the generator's, masked alike), by the
text embedder given: all-MiniLM-L6-v2 (``"minilm"``, the default) or hashed words
(``"words"``, no model). Only kinds whose slots the text fills compete: an object for
``colour``, ``state``, ``room_of``, ``count``, ``presence``, ``on_which`` and, as the reference,
for ``what_on``, ``above`` and ``next_to``; a function phrase said with a person or a use ("can
*I*", "what is *used* to") for ``function_*``; a fact for ``knowledge``; a room for ``count``
and ``presence`` (the oracle counts and looks in one room). A function or fact reading counts its
phrase as one cue and gets :attr:`QuestionParserConfig.phrase_bonus` times the share of its
words held, unless the words held are only those of a named object (it is the more specific
reading: "Where could I take a bath?" asks for the use, "In which room can I find the bathtub?"
for the bathtub). A kind without any cue needs a similarity of at least
:attr:`QuestionParserConfig.min_similarity` and no word the templates and cues do not know
("What is the *meaning* of the painting?" is not a colour question).

**How well.** On hand-written paraphrases (``tests/envs/embedded/data/paraphrases.json``: kind,
object and room read right, and the oracle's answer from perfect evidence right), with either
embedder: 49/49 on the development houses 3000–3002 it was tuned on (46 paraphrases, 3
out-of-scope questions), 22/22 on house 3003, written with them and never tuned on, and 14/15
on a probe set written after it was frozen ("Where do I go to sleep?" holds one of the two
content words of "sleep for the night"). The keyword cues alone decide every kind of the first
two sets (without an embedder, 49/49 and 22/22); the similarity breaks the one tie of the probe
("... which room has something for that?": a use asked by room, not by thing). Every generated question of houses 3000–3002
and 7 reads as its own spec.

**Outside.** Questions opening with why, who, when, whose or a "how" other than "how many", and
texts no kind fits, are outside what the offline reasoner answers: :attr:`ParsedQuestion.spec`
is None and :attr:`ParsedQuestion.reason` says why. :func:`example_questions` gives generated
questions that it can answer, and :func:`questions_by_kind` all of them by kind
(``obsgraph ask GRAPH --examples``).

**What it never reads.** The parser reads the text, the catalog (categories, synonyms, which
room types hold what) and the house's floor plan (its rooms' types, names, outlines and areas);
never an object row of the ground truth, so a parse never carries an answer. The oracle still
answers from the spec and the images only.

>>> from obsgraph.envs.embedded.house import generate_house
>>> parsed = parse_question("What color is the couch?", generate_house(3002), text_embedder="words")
>>> parsed.spec.kind, parsed.spec.category, parsed.spec.room
('colour', 'sofa', None)
>>> parse_question("What is the meaning of life?", generate_house(3002), text_embedder="words").spec is None
True
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from obsgraph.core.checks import check_fraction, check_int, check_real
from obsgraph.core.errors import FormatError
from obsgraph.envs.embedded.catalog import (
    CATEGORIES,
    ROOM_TYPES,
    get_category,
    get_room_type,
    has_category,
)
from obsgraph.envs.embedded.house import House
from obsgraph.envs.embedded.questions import (
    FUNCTION_PHRASES,
    KNOWLEDGE_FACTS,
    QUESTION_KINDS,
    SYNONYMS,
    QuestionSpec,
    RoomDescription,
    generate_questions,
    plural_of,
    room_phrase,
    shared_wall_m,
)

__all__ = [
    "KIND_CUES",
    "KIND_TEMPLATES",
    "OBJECT_SYNONYMS",
    "OUTSIDE_MESSAGE",
    "PART_WORDS",
    "PHRASE_WORDS",
    "ROOM_SYNONYMS",
    "ParsedQuestion",
    "QuestionParser",
    "QuestionParserConfig",
    "example_questions",
    "parse_question",
    "questions_by_kind",
]

#: Words people use for catalog categories beyond :data:`~obsgraph.envs.embedded.questions.SYNONYMS`
#: (which the parser reads too), by category.
OBJECT_SYNONYMS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "sofa": ("settee",),
        "tv": ("telly", "tv screen"),
        "fridge": ("fridge freezer", "freezer"),
        "trash can": ("dustbin", "trash bin", "garbage bin", "rubbish bin", "waste bin", "trashcan"),
        "nightstand": ("night stand", "night table", "bedside cabinet"),
        "bookshelf": ("bookcase", "book shelf"),
        "cabinet": ("cupboard",),
        "dresser": ("chest of drawers",),
        "picture": ("photo", "photograph", "poster", "artwork", "picture frame"),
        "plant": ("houseplant", "house plant", "pot plant"),
        "bicycle": ("bike",),
        "car": ("automobile",),
        "toolbox": ("tool box", "toolkit"),
        "remote": ("remote control", "tv remote"),
        "radiator": ("heater",),
        "sink": ("basin", "washbasin", "wash basin"),
        "toilet": ("loo",),
        "coat rack": ("coat stand", "coat hooks"),
        "shoe rack": ("shoe shelf",),
        "table lamp": ("desk lamp", "bedside lamp"),
        "lamp": ("floor lamp", "standing lamp"),
        "dryer": ("tumble dryer", "clothes dryer"),
        "speaker": ("loudspeaker",),
        "laptop": ("laptop computer", "notebook computer"),
        "computer": ("desktop",),
        "mug": ("coffee mug",),
        "window": ("window frame",),
        "stove": ("oven", "hob"),
        "office chair": ("desk chair",),
    }
)

#: Words people use for room types (and the room types' plurals), by room type.
ROOM_SYNONYMS: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "living room": ("lounge", "sitting room", "family room", "front room", "living area", "livingroom"),
        "kitchen": (),
        "bedroom": ("bed room",),
        "bathroom": ("bath room", "washroom", "restroom"),
        "dining room": ("dining area", "diningroom"),
        "office": ("study", "home office", "workroom"),
        "hallway": ("hall", "corridor", "entrance hall", "entryway", "landing"),
        "laundry room": ("laundry", "utility room"),
        "garage": (),
        "closet": ("walk in closet", "storage room", "storeroom"),
    }
)

#: Words that name a part of the object before them ("the fridge door", "the toilet seat"): the
#: question is about that object.
PART_WORDS: frozenset[str] = frozenset(
    {
        "door",
        "doors",
        "seat",
        "lid",
        "screen",
        "frame",
        "drawer",
        "drawers",
        "handle",
        "top",
        "surface",
        "light",
        "lights",
        "bulb",
    }
)

#: The phrase thesaurus: a word (stemmed) and the word it counts as when a text is matched to
#: a function phrase or a knowledge fact.
PHRASE_WORDS: Mapping[str, str] = MappingProxyType(
    {
        "warm": "heat",
        "reheat": "heat",
        "hot": "heat",
        "meal": "food",
        "dinner": "food",
        "lunch": "food",
        "breakfast": "food",
        "leftover": "food",
        "soup": "food",
        "beverage": "drink",
        "beer": "drink",
        "soda": "drink",
        "juice": "drink",
        "milk": "drink",
        "cool": "cold",
        "chill": "cold",
        "chilled": "cold",
        "fresh": "cold",
        "clean": "wash",
        "rinse": "wash",
        "scrub": "wash",
        "plate": "dish",
        "crockery": "dish",
        "bathe": "bath",
        "soak": "bath",
        "tub": "bath",
        "bathtub": "bath",
        "clothing": "clothes",
        "garment": "clothes",
        "laundry": "clothes",
        "jacket": "coat",
        "boot": "shoe",
        "sneaker": "shoe",
        "trainer": "shoe",
        "appearance": "look",
        "reflection": "look",
        "hair": "look",
        "paper": "document",
        "letter": "document",
        "printout": "document",
        "trash": "rubbish",
        "garbage": "rubbish",
        "waste": "rubbish",
        "litter": "rubbish",
        "junk": "rubbish",
        "dispose": "throw",
        "discard": "throw",
        "toss": "throw",
        "movie": "film",
        "tv": "film",
        "television": "film",
        "show": "film",
        "telly": "film",
        "song": "music",
        "tune": "music",
        "tell": "read",
        "check": "check",
        "nap": "sleep",
        "rest": "sleep",
        "fix": "repair",
        "mend": "repair",
        "bike": "bicycle",
        "toasted": "toast",
    }
)

#: The generator's templates of each kind, with the object written ``X``, the room phrase ``R``,
#: the function phrase or fact ``F`` and the kind of thing of a knowledge question ``K``: what
#: the embedder compares a masked question with.
KIND_TEMPLATES: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "colour": ("what colour is X in R", "which colour is X", "what is the colour of X"),
        "state": (
            "is X in R open or closed",
            "is X currently open or shut",
            "has X been left open or is it closed",
            "is X on or off",
            "is X switched on or off",
            "is X turned on right now or off",
            "is the seat of X up or down",
            "has the seat of X been left up or is it down",
        ),
        "what_on": ("what is on X", "what is standing on X in R", "what object sits on top of X"),
        "above": ("what is hanging above X", "what is on the wall above X in R", "what hangs on the wall over X"),
        "count": ("how many X are in R", "how many X are there in R", "count X in R how many are there"),
        "presence": ("is there X in R", "does R have X", "can you see any X in R"),
        "room_of": ("which room is X in", "where is X", "in which room can i find X", "which room has X"),
        "next_to": ("what is next to X", "what stands beside X in R", "what piece of furniture is right next to X"),
        "on_which": ("what is X standing on", "what piece of furniture is X in R on", "on what is X placed"),
        "function_object": (
            "what can i use to F in R",
            "if i want to F in R what should i use",
            "what is there in R that i could use to F",
        ),
        "function_room": ("where could i F", "which room should i go to if i want to F", "where in the house can i F"),
        "knowledge": ("which K in R F", "what K in R F", "in R which K F"),
    }
)

_YES_NO = r"^(?:is|are|has|have|was|were|does|do|did)\b.*"
_STATE_END = r"(?:\s+(?:or\b.*|in R|right now|at the moment|now|currently|still|at present))*\s*$"

#: Keyword cues of each kind: regular expressions searched in the masked text (objects ``X``,
#: the named room ``R``, articles dropped); each match adds one to the kind's score.
KIND_CUES: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {
        "colour": (r"\bcolours?\b", r"\b(?:shade|hue|tint)\b", r"\bcoloured\b"),
        "state": (
            r"\b(?:open|opened|closed|shut|ajar)\b",
            r"\b(?:switched|turned|lit|running|working|plugged)\b",
            _YES_NO + r"\b(?:on|off)" + _STATE_END,
            _YES_NO + r"\b(?:up|down)" + _STATE_END,
            r"\bseat\b",
        ),
        "what_on": (
            r"\bwhat\b.*\bon (?:top of )?X",
            (
                r"\b(?:sits|sitting|stands|standing|lies|lying|placed|resting|rests|kept|put|sat) on "
                r"(?:top of )?X"
            ),
            r"\bon top of X",
        ),
        "above": (r"\b(?:above|over) X", r"\bhang(?:s|ing)?\b|\bhung\b", r"\bon (?:the )?wall\b", r"\bmounted\b"),
        "count": (r"\bhow many\b", r"\bcount\b", r"\bnumber of\b"),
        "presence": (
            r"^(?:is|are) there\b",
            r"^(?:does|do) R (?:have|has|contain|hold)\b",
            r"^(?:can|could|do|did) (?:you|i|we) (?:see|spot|find|notice)\b",
            r"^(?:is|are) (?:any |some )?X (?:in|inside) R\s*$",
            r"\bany X\b",
        ),
        "room_of": (
            r"\b(?:which|what) room\b",
            r"^where\b",
            r"\bwhere (?:is|are|can|could|would|do|does|might)\b",
            r"\bin (?:which|what) room\b",
            r"\bwhere\b.*\bfind\b",
        ),
        "next_to": (
            r"\b(?:next to|beside|besides|alongside|near|nearby|adjacent to|close to|by) X",
            r"\bright next to\b",
        ),
        "on_which": (
            (
                r"\bwhat\b.*X(?: in R)?(?: is)?(?: (?:standing|sitting|placed|resting|lying|kept|put|stands|"
                r"sits|rests|lies|sat|stand|sit|rest|lie))? on(?: top of)?(?: in R)?\s*$"
            ),
            r"^on what\b",
            r"\bwhat (?:K|furniture) is X\b",
            r"\bwhat (?:supports|holds up) X",
        ),
        "function_object": (
            r"\b(?:use|used|using)\b",
            r"\bwhat (?:should|could|can|would|do|might|must) (?:i|we|one)\b",
            r"\bwith(?: in R)?\s*$",
        ),
        "function_room": (
            r"^where\b",
            r"\bwhere (?:could|can|should|would|do|might|must) (?:i|we|one)\b",
            r"\b(?:which|what) room (?:should|could|can|would|do|must) (?:i|we)\b",
        ),
        "knowledge": (r"\b(?:which|what) (?:K|kind of K|type of K)\b",),
    }
)

#: How a question outside the offline reasoner's reach is told (the reason follows).
OUTSIDE_MESSAGE = "this question is outside what I can answer offline"

# Words every kind may hold without a cue (articles, question words, pronouns, fillers).
_FILLER = frozenset(
    [
        "a",
        "an",
        "the",
        "any",
        "some",
        "this",
        "that",
        "these",
        "those",
        "of",
        "in",
        "inside",
        "at",
        "to",
        "for",
        "from",
        "with",
        "by",
        "is",
        "are",
        "was",
        "were",
        "be",
        "been",
        "being",
        "do",
        "does",
        "did",
        "has",
        "have",
        "had",
        "can",
        "could",
        "would",
        "should",
        "will",
        "shall",
        "may",
        "might",
        "must",
        "i",
        "me",
        "my",
        "we",
        "our",
        "you",
        "your",
        "it",
        "its",
        "there",
        "here",
        "what",
        "which",
        "where",
        "how",
        "who",
        "please",
        "tell",
        "kindly",
        "know",
        "just",
        "currently",
        "right",
        "now",
        "still",
        "house",
        "home",
        "X",
        "R",
        "K",
        "F",
    ]
)
_ARTICLES = frozenset({"a", "an", "the", "any", "some", "my", "our", "your"})
_DROPPED = frozenset({"a", "an", "the"})
_OUT_OPENERS = frozenset({"why", "who", "whom", "whose", "when"})
_PRONOUNS = frozenset({"i", "we", "one", "someone", "somebody", "me"})
_KIND_NOUNS: Mapping[tuple[str, ...], str] = MappingProxyType(
    {tuple(n.split()): n for n in sorted({k for k, _ in KNOWLEDGE_FACTS.values()} | {"item", "device", "machine"})}
)
_SMALL = {"small": "small", "smaller": "small", "little": "small", "tiny": "small", "smallest": "smallest"}
_LARGE = {
    "large": "large",
    "larger": "large",
    "big": "large",
    "bigger": "large",
    "main": "large",
    "master": "large",
    "largest": "largest",
    "biggest": "largest",
}
_WITH = (
    ("with",),
    ("that", "has"),
    ("which", "has"),
    ("that", "have"),
    ("containing",),
    ("that", "contains"),
    ("which", "contains"),
    ("holding",),
    ("that", "holds"),
    ("where", "there", "is"),
    ("having",),
)
_NEXT_TO = (
    ("next", "to"),
    ("beside",),
    ("besides",),
    ("by",),
    ("near",),
    ("adjacent", "to"),
    ("alongside",),
    ("off",),
    ("close", "to"),
    ("that", "is", "next", "to"),
    ("which", "is", "next", "to"),
    ("bordering",),
    ("that", "borders"),
    ("connected", "to"),
    ("joined", "to"),
    ("that", "is", "beside"),
)
_GENERIC_ROOM = frozenset({"room", "one", "area", "space"})
_CONTRACTIONS = (
    (r"\bwhat's\b", "what is"),
    (r"\bwhere's\b", "where is"),
    (r"\bthere's\b", "there is"),
    (r"\bit's\b", "it is"),
    (r"\bthat's\b", "that is"),
    (r"\bwho's\b", "who is"),
    (r"\bhow's\b", "how is"),
    (r"\bisn't\b", "is not"),
    (r"\baren't\b", "are not"),
    (r"\bdoesn't\b", "does not"),
    (r"\bdon't\b", "do not"),
    (r"\bcan't\b", "can not"),
    (r"\bcannot\b", "can not"),
    (r"\bi'd\b", "i would"),
    (r"\bi'm\b", "i am"),
    (r"\bwhich's\b", "which is"),
    (r"'s\b", ""),
)
_SPELLING = {"color": "colour", "colors": "colours", "colored": "coloured", "gray": "grey"}


@dataclass(frozen=True, slots=True)
class QuestionParserConfig:
    """Knobs of :class:`QuestionParser` (module doc).

    Attributes:
        similarity_weight: weight of a kind's best template similarity beside its cue count.
        min_similarity: least template similarity of a kind that no cue names.
        min_phrase_share: least share of a function phrase's or fact's content words the text
            must hold.
        phrase_bonus: added to a function or knowledge reading that its phrase fills.
        n_examples: how many example questions a refusal lists.
    """

    similarity_weight: float = 0.5
    min_similarity: float = 0.85
    min_phrase_share: float = 0.6
    phrase_bonus: float = 1.0
    n_examples: int = 3

    def __post_init__(self) -> None:
        for name in ("similarity_weight", "min_similarity", "min_phrase_share"):
            check_fraction("QuestionParserConfig", name, getattr(self, name))
        check_real("QuestionParserConfig", "phrase_bonus", self.phrase_bonus, low=0, finite=False)
        check_int("QuestionParserConfig", "n_examples", self.n_examples, at_least=0)


@dataclass(frozen=True, slots=True)
class ParsedQuestion:
    """A free-form question as the parser read it.

    Attributes:
        text: the question as given.
        spec: what it asks, in the oracle's terms, or None when it is outside what the offline
            reasoner answers.
        reason: how it was read ("colour of the sofa in the living room"), or why it could not
            be ("it names no object, use or fact I know").
        kind_scores: each kind's score (cues plus weighted similarity; kinds whose slots the text
            does not fill are left out).
        notes: remarks on the reading (a room type the house has several of, named without
            telling which).
        examples: questions it can answer about the house, given with a refusal (else ``()``).
    """

    text: str
    spec: QuestionSpec | None
    reason: str
    kind_scores: Mapping[str, float] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    examples: tuple[str, ...] = ()

    @property
    def understood(self) -> bool:
        """Whether the question was read as a spec the oracle answers."""
        return self.spec is not None

    def format_refusal(self) -> str:
        """The plain refusal: :data:`OUTSIDE_MESSAGE`, the reason, and the examples, one a line."""
        lines = [f"{OUTSIDE_MESSAGE}: {self.reason}."]
        if self.examples:
            lines.append("I can answer questions like these about this house (see --examples for more):")
            lines += [f"  {example}" for example in self.examples]
        return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# Words.


def _normalise(text: str) -> list[str]:
    """Lower case, contractions expanded, British spelling, split into words."""
    text = text.lower().replace("\u2019", "'").replace("t.v.", "tv")
    for pattern, replacement in _CONTRACTIONS:
        text = re.sub(pattern, replacement, text)
    return [_SPELLING.get(w, w) for w in re.findall(r"[a-z0-9]+", text)]


def _stem(word: str) -> str:
    """A crude stem: plural and verb endings cut (``"boils"`` → ``"boil"``, ``"dishes"`` → ``"dish"``)."""
    if word in ("clothes", "glass", "glasses"):
        return word
    if word.endswith("ies") and len(word) > 4:
        word = word[:-3] + "y"
    elif word.endswith(("shes", "ches", "xes", "sses")):
        word = word[:-2]
    elif word.endswith("ves") and len(word) > 4:
        word = word[:-3] + "f"
    elif word.endswith("s") and not word.endswith(("ss", "us", "is")) and len(word) > 3:
        word = word[:-1]
    elif word.endswith("ing") and len(word) > 5:
        word = word[:-3]
    elif word.endswith("ed") and len(word) > 5:
        word = word[:-2]
    return word


_LIGHT = frozenset(
    [
        "a",
        "an",
        "the",
        "my",
        "your",
        "our",
        "some",
        "to",
        "for",
        "of",
        "in",
        "on",
        "up",
        "with",
        "while",
        "when",
        "its",
        "it",
        "i",
        "that",
        "get",
        "have",
        "take",
        "make",
        "do",
        "put",
        "be",
        "is",
        "are",
        "can",
        "should",
        "after",
        "from",
        "through",
        "or",
        "and",
        "has",
        "had",
        "does",
        "did",
        "will",
        "would",
        "could",
    ]
)


def _phrase_words(text: str) -> frozenset[str]:
    """The content words of a phrase or text, stemmed and through :data:`PHRASE_WORDS`."""
    out = set()
    for word in _normalise(text):
        if word in _LIGHT:
            continue
        stem = _stem(word)
        out.add(PHRASE_WORDS.get(stem, PHRASE_WORDS.get(word, stem)))
    return frozenset(out)


def _build_lexicon() -> tuple[dict[tuple[str, ...], str], dict[tuple[str, ...], str], dict[str, tuple[str, ...]]]:
    """``(object phrases → category, room phrases → room type, head noun → categories)``."""
    objects: dict[tuple[str, ...], str] = {}

    def add(words: str, category: str) -> None:
        for form in (words, plural_of(words)):
            objects.setdefault(tuple(_normalise(form)), category)

    names = [c.name for c in CATEGORIES]
    for name in names:
        add(name, name)
    for name in names:
        for synonym in SYNONYMS.get(name, ()) + OBJECT_SYNONYMS.get(name, ()):
            add(synonym, name)
    heads: dict[str, list[str]] = {}
    for name in names:
        head = name.rsplit(" ", 1)[-1]
        if " " in name and not has_category(head) and head not in ("can", "stand"):
            heads.setdefault(head, []).append(name)
    rooms: dict[tuple[str, ...], str] = {}
    for room_type in [r.name for r in ROOM_TYPES]:
        for form in (room_type, *ROOM_SYNONYMS.get(room_type, ())):
            rooms.setdefault(tuple(_normalise(form)), room_type)
            rooms.setdefault(tuple(_normalise(plural_of(form))), room_type)
    return objects, rooms, {h: tuple(c) for h, c in heads.items()}


_OBJECTS, _ROOMS, _HEADS = _build_lexicon()
_MAX_PHRASE = max(len(k) for k in (*_OBJECTS, *_ROOMS, *_KIND_NOUNS))


def _room_prior(room_type: str, category: str) -> float:
    """How likely a room of ``room_type`` holds ``category``, from the catalog: its anchor
    furniture's probability, plus the category's share of the type's random extras."""
    spec = get_room_type(room_type)
    anchor = max((a.probability / len(a.categories) for a in spec.anchors if category in a.categories), default=0.0)
    total = sum(c.weight_in(room_type) for c in CATEGORIES)
    return anchor + (get_category(category).weight_in(room_type) / total if total else 0.0)


# --------------------------------------------------------------------------------------------
# Reading a text.


@dataclass(slots=True)
class _Object:
    said: str  # the words as said
    categories: tuple[str, ...]  # one category, or a head noun's candidates


@dataclass(slots=True)
class _Room:
    room_type: str | None  # None: "the room with the bed" before its type is found
    size: str | None = None
    described_by: RoomDescription | None = None
    name: str | None = None  # "bedroom 2"


@dataclass(slots=True)
class _Reading:
    items: list[object]  # words (str), _Object, _Room, ("K", noun)
    room: _Room | None
    objects: list[_Object]
    notes: list[str]


def _match(words: list[str], i: int, table: Mapping[tuple[str, ...], str]) -> tuple[int, str] | None:
    """The longest phrase of ``table`` starting at ``words[i]``: ``(length, value)``."""
    for n in range(min(_MAX_PHRASE, len(words) - i), 0, -1):
        value = table.get(tuple(words[i : i + n]))
        if value is not None:
            return n, value
    return None


def _starts(words: list[str], i: int, options: Sequence[tuple[str, ...]]) -> int:
    """The length of the longest of ``options`` at ``words[i]`` (0: none)."""
    return max((len(o) for o in options if tuple(words[i : i + len(o)]) == o), default=0)


def _tokens(words: list[str]) -> list[object]:
    """Words with objects, room types and kind nouns found (longest first, objects before rooms on
    a tie: "office chair" is a chair, "laundry basket" a basket)."""
    items: list[object] = []
    i = 0
    while i < len(words):
        found_object, found_room = _match(words, i, _OBJECTS), _match(words, i, _ROOMS)
        found_kind = _match(words, i, _KIND_NOUNS)
        best = max(
            (f for f in (found_object, found_room, found_kind) if f is not None), key=lambda f: f[0], default=None
        )
        if best is not None and found_object is not None and found_object[0] == best[0]:
            items.append(_Object(" ".join(words[i : i + best[0]]), (found_object[1],)))
        elif best is not None and found_room is not None and found_room[0] == best[0]:
            items.append(_Room(found_room[1]))
        elif best is not None and found_kind is not None:
            items.append(("K", found_kind[1]))
        elif words[i] in _HEADS:
            items.append(_Object(words[i], _HEADS[words[i]]))
            best = (1, "")
        elif words[i] in _GENERIC_ROOM and i > 0 and words[i - 1] in _ARTICLES | {"what", "which"}:
            items.append(_Room(None))
            best = (1, "")
        else:
            items.append(words[i])
            best = (1, "")
        i += best[0]
    return items


def _skip_articles(items: list[object], i: int) -> int:
    while i < len(items) and isinstance(items[i], str) and items[i] in _ARTICLES:
        i += 1
    return i


def _words_at(items: list[object], i: int) -> list[str]:
    """The plain words from ``items[i]`` on, up to the next found thing."""
    out = []
    for item in items[i:]:
        if not isinstance(item, str):
            break
        out.append(item)
    return out


def _read(words: list[str]) -> _Reading:
    """Objects, the named room (with its description) and the masked items of ``words``."""
    items = _tokens(words)
    out: list[object] = []
    named: list[_Room] = []
    objects: list[_Object] = []
    notes: list[str] = []
    i = 0
    while i < len(items):
        item = items[i]
        if isinstance(item, _Object):
            nxt = items[i + 1] if i + 1 < len(items) else None
            objects.append(item)
            out.append(item)
            i += 2 if isinstance(nxt, str) and nxt in PART_WORDS else 1
            continue
        if isinstance(item, _Room):
            room = item
            # a size before it: "the small bedroom"
            if out and isinstance(out[-1], str) and (out[-1] in _SMALL or out[-1] in _LARGE):
                room.size = _SMALL.get(out[-1]) or _LARGE.get(out[-1])
                out.pop()
            j = i + 1
            nxt = items[j] if j < len(items) else None
            if isinstance(nxt, str) and nxt.isdigit() and room.room_type is not None:
                room.name = f"{room.room_type} {nxt}"
                j += 1
            # an adjective before an object or a kind noun: "the kitchen counter"
            elif room.room_type is not None and (isinstance(nxt, (_Object, tuple))):
                named.append(room)
                i += 1
                continue
            rest = _words_at(items, j)
            n_with = _starts(rest, 0, _WITH)
            n_next = _starts(rest, 0, _NEXT_TO)
            if n_with:
                k = _skip_articles(items, j + n_with)
                target = items[k] if k < len(items) else None
                if isinstance(target, _Object):
                    room.described_by = ("with", target.categories[0])
                    j = k + 1
            elif n_next:
                k = _skip_articles(items, j + n_next)
                target = items[k] if k < len(items) else None
                if isinstance(target, _Room) and target.room_type is not None:
                    room.described_by = ("next to", target.room_type)
                    j = k + 1
            if room.room_type is None and room.described_by is None and room.size is None:
                out.append("room")  # "which room", "what room": a word of the question
                i += 1
                continue
            named.append(room)
            out.append(room)
            i = j
            continue
        out.append(item)
        i += 1
    if len(named) > 1:
        notes.append("the question names more than one room; the first is read")
    return _Reading(out, named[0] if named else None, objects, notes)


def _masked(items: list[object]) -> str:
    """The items as a masked text: objects ``X``, the room ``R``, kind nouns ``K``, no articles."""
    out = []
    for item in items:
        if isinstance(item, _Object):
            out.append("X")
        elif isinstance(item, _Room):
            out.append("R")
        elif isinstance(item, tuple):
            out.append("K")
        elif item not in _DROPPED:
            out.append(str(item))
    return " ".join(out)


# --------------------------------------------------------------------------------------------
# The parser.


class QuestionParser:
    """Reads free-form questions about one house into :class:`QuestionSpec` records (module doc).

    Args:
        house: the house the questions are about (its floor plan is read, never its objects).
        text_embedder: a callable mapping ``N`` texts to ``(N, D)`` vectors, or the name of a
            :data:`~obsgraph.core.registry.TEXT_EMBEDDERS` entry (``"minilm"``, ``"words"``), or
            None for cues alone (no similarity).
        config: weights and thresholds.

    Raises:
        ConfigError: an unknown embedder name.
        BackendUnavailable: ``"minilm"`` without its packages.
    """

    def __init__(
        self,
        house: House,
        text_embedder: Callable[[Sequence[str]], Any] | str | None = "minilm",
        config: QuestionParserConfig | None = None,
    ) -> None:
        self.house = house
        self.config = QuestionParserConfig() if config is None else config
        if isinstance(text_embedder, str):
            from obsgraph.core.registry import TEXT_EMBEDDERS

            text_embedder = TEXT_EMBEDDERS.create(text_embedder)
        self._embed = text_embedder
        self._kinds_of_template = [k for k in QUESTION_KINDS for _ in KIND_TEMPLATES[k]]
        self._templates = (
            None if text_embedder is None else self._unit([t for k in QUESTION_KINDS for t in KIND_TEMPLATES[k]])
        )
        self._types = Counter(r.room_type for r in house.rooms)
        self._known_words = (
            frozenset(w for texts in KIND_TEMPLATES.values() for t in texts for w in t.split()) | _FILLER
        )
        self._examples: tuple[str, ...] | None = None

    def __repr__(self) -> str:
        return f"QuestionParser(house {self.house.seed}, {self.config})"

    def _unit(self, texts: Sequence[str]) -> np.ndarray:
        assert self._embed is not None
        rows = np.asarray(self._embed(list(texts)), dtype=np.float64)
        norms = np.linalg.norm(rows, axis=1, keepdims=True)
        return rows / np.where(norms > 0, norms, 1.0)

    def examples(self) -> tuple[str, ...]:
        """:func:`example_questions` of the house (``config.n_examples`` of them), computed once."""
        if self._examples is None:
            self._examples = tuple(example_questions(self.house, self.config.n_examples))
        return self._examples

    def _refuse(
        self, text: str, reason: str, scores: Mapping[str, float] | None = None, notes: Sequence[str] = ()
    ) -> ParsedQuestion:
        return ParsedQuestion(text, None, reason, dict(scores or {}), tuple(notes), self.examples())

    def parse(self, text: str) -> ParsedQuestion:
        """Read ``text`` (module doc): a :class:`ParsedQuestion` with a spec, or with None and why."""
        if not isinstance(text, str):
            raise FormatError(f"a question is a string, got {type(text).__name__}")
        words = _normalise(text)
        if not words:
            return self._refuse(text, "the question is empty")
        if words[0] in _OUT_OPENERS or (words[0] == "how" and words[1:2] != ["many"]):
            opener = " ".join(words[:2]) if words[0] == "how" else words[0]
            return self._refuse(
                text, f"'{opener}' questions are not among the kinds I answer (what, which, where, is there, how many)"
            )
        reading = _read(words)
        masked = _masked(reading.items)
        room, problem = self._resolve_room(reading)
        notes = reading.notes
        if problem:
            return self._refuse(text, problem, notes=notes)
        subject = reading.objects[0] if reading.objects else None
        category, problem = self._category(subject, room)
        phrase_words = _phrase_words(text)
        has_person = bool(_PRONOUNS & set(words)) or bool(re.search(r"\b(?:use|used|using)\b", masked))
        object_words = _phrase_words(" ".join(o.said for o in reading.objects))
        function = self._best_phrase(phrase_words, tuple(FUNCTION_PHRASES), text, object_words)
        fact = self._best_phrase(phrase_words, tuple(f for _, f in KNOWLEDGE_FACTS.values()), text, object_words)
        similarity = self._similarity(masked)
        scores: dict[str, float] = {}
        cue_counts: dict[str, int] = {}
        for kind in QUESTION_KINDS:
            if kind in ("function_object", "function_room"):
                fillable = function is not None and has_person
            elif kind == "knowledge":
                fillable = fact is not None
            else:
                fillable = category is not None
            if not fillable:
                continue
            cues = sum(1 for pattern in KIND_CUES[kind] if re.search(pattern, masked))
            bonus = 0.0
            if kind in ("function_object", "function_room", "knowledge"):
                held = function if kind != "knowledge" else fact
                assert held is not None
                cues += 1  # the phrase itself
                bonus = self.config.phrase_bonus * held[1] + 0.1 * held[2]
            cue_counts[kind] = cues
            scores[kind] = round(cues + bonus + self.config.similarity_weight * similarity.get(kind, 0.0), 4)
        if not scores:
            if problem:
                return self._refuse(text, problem, notes=notes)
            return self._refuse(text, "it names no object, use or fact I know", notes=notes)
        kind = min(scores, key=lambda k: (-scores[k], QUESTION_KINDS.index(k)))
        if cue_counts[kind] == 0:
            unknown = sorted({w for w in masked.split() if w not in self._known_words and not w.isdigit()})
            if similarity.get(kind, 0.0) < self.config.min_similarity or unknown:
                what = f"'{' '.join(unknown)}'" if unknown else "the question"
                return self._refuse(
                    text,
                    f"I do not know what {what} asks" + (f" about the {subject.said}" if subject is not None else ""),
                    scores,
                    notes,
                )
        return self._spec(text, kind, category, room, function, fact, scores, notes)

    # -- slots ----------------------------------------------------------------------------------

    def _resolve_room(self, reading: _Reading) -> tuple[_Room | None, str | None]:
        """The named room with its type found and its description made the generator's:
        ``(room, None)``, or ``(None, why)`` when a room is named that the house cannot tell."""
        room = reading.room
        if room is None:
            return None, None
        if room.room_type is None:
            described = room.described_by
            if described is not None and described[0] == "with":
                types = sorted(self._types, key=lambda t: (-_room_prior(t, described[1]), t))
                if not types or _room_prior(types[0], described[1]) <= 0.0:
                    return None, f"I cannot tell which room holds the {described[1]}"
                room.room_type = types[0]
            elif described is not None and described[0] == "next to":
                types = self._neighbour_types(described[1])
                candidates = reading.objects[0].categories if reading.objects else ()
                if len(types) > 1 and candidates:  # the type most likely to hold the object asked about
                    likely = min(types, key=lambda t: (-_room_prior(t, candidates[0]), t))
                    if _room_prior(likely, candidates[0]) > 0.0:
                        reading.notes.append(
                            f"the rooms next to the {described[1]} are of types {', '.join(types)}; "
                            f"read as the {likely}, the likeliest to hold a {candidates[0]}"
                        )
                        types = [likely]
                if len(types) != 1:
                    return None, (
                        f"the rooms next to the {described[1]} are of several types "
                        f"({', '.join(types)}); name the room type"
                        if types
                        else f"no room shares a wall with a {described[1]} in this house"
                    )
                room.room_type = types[0]
            else:
                return None, "the question names a room by its size alone; name its type too"
        n = self._types.get(room.room_type, 0)
        if room.name is not None:
            if room.name not in {r.name for r in self.house.rooms}:
                room.name = None
            else:
                room.described_by = None
                return room, None
        if n <= 1:
            room.described_by = None
            room.size = None
            return room, None
        if room.described_by is None and room.size is not None:
            small = room.size.startswith("small")
            if n == 2:
                room.described_by = ("size", "small" if small else "large")
            else:
                room.described_by = ("size", "smallest" if small else "largest")
        if room.described_by is None:
            reading.notes.append(
                f"the house has {n} rooms of type {room.room_type}; 'the {room.room_type}' may mean any of them"
            )
        return room, None

    def _neighbour_types(self, room_type: str) -> list[str]:
        """The room types that share a wall with a room of ``room_type`` (floor plan)."""
        rooms = self.house.rooms
        found = {
            o.room_type
            for r in rooms
            if r.room_type == room_type
            for o in rooms
            if o.room_type != room_type and shared_wall_m(r.polygon_xy, o.polygon_xy) > 0.0
        }
        return sorted(found)

    def _category(self, subject: _Object | None, room: _Room | None) -> tuple[str | None, str | None]:
        """The category an object mention names: ``(category, None)`` or ``(None, why)``; a head
        noun ("table") is resolved by the named room type's catalog furniture."""
        if subject is None:
            return None, None
        if len(subject.categories) == 1:
            return subject.categories[0], None
        if room is not None and room.room_type is not None:
            assert room.room_type is not None
            best = max(subject.categories, key=lambda c: _room_prior(room.room_type or "", c))
            if _room_prior(room.room_type, best) > 0.0:
                return best, None
        return None, (f"'{subject.said}' could be a {', a '.join(subject.categories)}: say which")

    def _best_phrase(
        self, words: frozenset[str], phrases: Sequence[str], text: str, object_words: frozenset[str]
    ) -> tuple[str, float, int] | None:
        """The phrase whose content words the text holds most (at least ``min_phrase_share``):
        ``(phrase, share, n words held)``, ties broken by more words held, then similarity. The
        share is given as 0 (no :attr:`~QuestionParserConfig.phrase_bonus`) when all the words
        held are those of the objects named ("find the bathtub" does not say "have a bath")."""
        best: tuple[float, int, float, str] | None = None
        for phrase in phrases:
            wanted = _phrase_words(phrase)
            held = len(wanted & words)
            share = held / len(wanted) if wanted else 0.0
            if share < self.config.min_phrase_share:
                continue
            key = (share, held, 0.0, phrase)
            if best is None or key[:2] > best[:2]:
                best = key
            elif key[:2] == best[:2] and self._embed is not None:
                similarities = self._unit([text, phrase, best[3]])
                if float(similarities[0] @ similarities[1]) > float(similarities[0] @ similarities[2]):
                    best = key
        if best is None:
            return None
        phrase, share, held = best[3], best[0], best[1]
        if not (_phrase_words(phrase) & words) - object_words:
            share = 0.0
        return phrase, share, held

    def _similarity(self, masked: str) -> dict[str, float]:
        """Each kind's best cosine similarity of ``masked`` to its masked templates ({} without an
        embedder)."""
        if self._templates is None:
            return {}
        cosines = self._templates @ self._unit([masked])[0]
        out: dict[str, float] = {}
        for kind, cosine in zip(self._kinds_of_template, cosines):
            out[kind] = max(out.get(kind, -1.0), float(cosine))
        return out

    def _spec(
        self,
        text: str,
        kind: str,
        category: str | None,
        room: _Room | None,
        function: tuple[str, float, int] | None,
        fact: tuple[str, float, int] | None,
        scores: Mapping[str, float],
        notes: list[str],
    ) -> ParsedQuestion:
        """The spec of ``kind`` with its slots, or a refusal when a slot the oracle needs is missing."""
        room_type = None if room is None else (room.name or room.room_type)
        described = None if room is None or room.name is not None else room.described_by
        if kind in ("count", "presence") and room_type is None:
            return self._refuse(
                text,
                f"a {'count' if kind == 'count' else 'yes/no question'} needs a room: I look "
                "in the views of one room (e.g. 'How many chairs are in the dining room?')",
                scores,
                notes,
            )
        if kind == "state" and category is not None and get_category(category).state is None:
            return self._refuse(
                text, f"a {category} has no state I can see (open or closed, on or off, up or down)", scores, notes
            )
        if kind in ("room_of", "function_room"):
            room_type, described = None, None
        subject = category if kind in ("colour", "state", "room_of", "count", "presence", "on_which") else None
        reference = category if kind in ("what_on", "above", "next_to") else None
        phrase = function[0] if kind in ("function_object", "function_room") and function else None
        if kind == "knowledge" and fact is not None:
            phrase = fact[0]
        spec = QuestionSpec(kind, subject, room_type, reference, phrase, described)  # type: ignore[arg-type]  # kind is one of QUESTION_KINDS, matched above
        what = f"'{phrase}'" if phrase is not None else f"the {subject or reference}"
        where = (
            f" in {room_phrase(room_type, described)}"
            if room_type is not None and room is not None and room.name is None
            else (f" in {room_type}" if room_type is not None else "")
        )
        return ParsedQuestion(
            text, spec, f"read as a question of kind {kind!r} about {what}{where}", dict(scores), tuple(notes)
        )


def parse_question(
    text: str,
    house: House,
    text_embedder: Callable[[Sequence[str]], Any] | str | None = "minilm",
    config: QuestionParserConfig | None = None,
) -> ParsedQuestion:
    """Read ``text`` about ``house`` into a :class:`ParsedQuestion` (module doc): a
    :class:`QuestionSpec` the visual oracle answers, or None and why. Build a
    :class:`QuestionParser` to read several questions of one house."""
    return QuestionParser(house, text_embedder, config).parse(text)


def questions_by_kind(house: House, seed: int = 0) -> dict[str, list[str]]:
    """The texts of the generated questions of ``house`` (:func:`generate_questions`, ``seed``)
    by kind, in :data:`QUESTION_KINDS` order (kinds without a question left out): questions the
    offline reasoner answers word for word."""
    out: dict[str, list[str]] = {}
    questions = generate_questions(house, seed=seed)
    for kind in QUESTION_KINDS:
        texts = [q.text for q in questions if q.kind == kind]
        if texts:
            out[kind] = texts
    return out


def example_questions(house: House, n: int = 3, seed: int = 0) -> list[str]:
    """``n`` generated questions of ``house``, each of another kind where it can (the first of the
    generator's order of each kind, taken in that order)."""
    questions = generate_questions(house, seed=seed)
    seen: set[str] = set()
    out: list[str] = []
    for q in questions:
        if len(out) < n and q.kind not in seen:
            seen.add(q.kind)
            out.append(q.text)
    for q in questions:
        if len(out) < n and q.text not in out:
            out.append(q.text)
    return out
