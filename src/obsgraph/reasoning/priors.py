"""A blind answerer's world knowledge: the most frequent answer to each form of question.

A blind LLM answers from priors alone: asked "Which room has the tv?" it says "living room";
asked the colour of a mirror it names a common one. OpenEQA's blind LLMs score in the 30s that
way. :class:`AnswerPrior` gives the offline reasoner the same kind of knowledge, learned from
question–answer pairs of *development* houses only (:func:`learn_answer_prior`; the shipped
table, :func:`load_answer_prior`, is made by ``python -m obsgraph.bench.answer_prior`` from
houses 3000–3099 and a test checks it is exactly that).

A question's *form* (:func:`question_form`) is its lower-case words without the room it names
("in the kitchen", "of bedroom 2", "the bedroom" …) and without numbers, so "What colour is the
lamp in bedroom 2?" and "What colour is the lamp in the office?" share the form "what colour is
the lamp". Its *opening* is the form's first two words ("what colour"). The prior answers with
the most frequent answer of the form, else of the opening, else nothing; ties go to the
alphabetically first answer.
"""

from __future__ import annotations

import json
import re
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any

from obsgraph.core.errors import FormatError
from obsgraph.core.vocabulary import DEFAULT_ROOM_TYPES

__all__ = ["AnswerPrior", "PRIOR_FORMAT", "learn_answer_prior", "load_answer_prior", "question_form"]

#: The ``format`` field of a saved prior.
PRIOR_FORMAT = "obsgraph-answer-prior"

_ROOMS = "|".join(sorted((re.escape(t) for t in DEFAULT_ROOM_TYPES), key=len, reverse=True))
#: The second words of two-word object names a room description may hold ("with the coffee table").
_SECOND_WORDS = "table|stand|chair|cabinet|can|machine|basket|board|rack|box|lamp|pot|clock|dispenser"
#: A room phrase: "in the kitchen", "of bedroom 2", "the bathroom", "bedroom 2", and the rooms a
#: person describes: "the small bedroom", "the bedroom with the desk", "the bathroom next to the
#: kitchen".
_ROOM_PHRASE = re.compile(
    rf"\b(?:(?:in|of|from|to)\s+)?(?:the\s+)?(?:(?:small|large|smallest|largest)\s+)?(?:{_ROOMS})(?:\s+\d+)?"
    rf"(?:\s+with\s+(?:the\s+|a\s+|an\s+)?[a-z]+(?:\s+(?:{_SECOND_WORDS}))?"
    rf"|\s+next\s+to\s+(?:the\s+)?(?:{_ROOMS}))?\b"
)


def question_form(text: str) -> str:
    """The question without the room it names, numbers and punctuation, lower case (module doc).

    >>> question_form("What colour is the lamp in bedroom 2?")
    'what colour is the lamp'
    >>> question_form("In the bedroom, which object warms the room when hot water runs through it?")
    'which object warms the room when hot water runs through it'
    >>> question_form("Is the seat of the toilet in the bathroom next to the kitchen up or down?")
    'is the seat of the toilet up or down'
    >>> question_form("What colour is the bed in the small bedroom with the coffee table?")
    'what colour is the bed'
    """
    lowered = _ROOM_PHRASE.sub(" ", text.lower())
    return " ".join(re.findall(r"[a-z]+", lowered))


def _opening(form: str) -> str:
    return " ".join(form.split()[:2])


def _most_frequent(counts: Counter[str]) -> str:
    return min(counts, key=lambda answer: (-counts[answer], answer))


@dataclass(frozen=True, slots=True)
class AnswerPrior:
    """The most frequent answer per question form and per opening (module doc).

    Attributes:
        by_form: form → answer.
        by_opening: opening → answer.
        source: what it was learned from (houses, questions), for people.
    """

    by_form: Mapping[str, str]
    by_opening: Mapping[str, str]
    source: str = ""

    def __post_init__(self) -> None:
        for name in ("by_form", "by_opening"):
            table = getattr(self, name)
            if not all(isinstance(k, str) and isinstance(v, str) and v for k, v in table.items()):
                raise FormatError(f"AnswerPrior.{name} maps strings to non-empty answers")
            object.__setattr__(self, name, MappingProxyType(dict(table)))

    def answer(self, question: str) -> str | None:
        """The prior's answer to ``question``, or None when it knows no such question."""
        form = question_form(question)
        return self.by_form.get(form) or self.by_opening.get(_opening(form))

    def to_json_dict(self) -> dict[str, Any]:
        """Plain JSON data; :meth:`from_json_dict` reads it back."""
        return {
            "format": PRIOR_FORMAT,
            "source": self.source,
            "by_form": dict(sorted(self.by_form.items())),
            "by_opening": dict(sorted(self.by_opening.items())),
        }

    @classmethod
    def from_json_dict(cls, data: Any) -> AnswerPrior:
        """Parse :meth:`to_json_dict` output; raises :class:`FormatError` on anything else."""
        if not isinstance(data, dict) or data.get("format") != PRIOR_FORMAT:
            raise FormatError(f"not an answer prior (format {PRIOR_FORMAT!r})")
        if not isinstance(data.get("by_form"), dict) or not isinstance(data.get("by_opening"), dict):
            raise FormatError("an answer prior needs by_form and by_opening tables")
        return cls(data["by_form"], data["by_opening"], str(data.get("source", "")))


def learn_answer_prior(pairs: Iterable[tuple[str, str]], source: str = "") -> AnswerPrior:
    """The prior of ``(question, answer)`` pairs: the most frequent answer per form and opening."""
    forms: dict[str, Counter[str]] = {}
    openings: dict[str, Counter[str]] = {}
    for question, answer in pairs:
        form = question_form(question)
        forms.setdefault(form, Counter())[answer] += 1
        openings.setdefault(_opening(form), Counter())[answer] += 1
    return AnswerPrior(
        {f: _most_frequent(c) for f, c in forms.items()}, {o: _most_frequent(c) for o, c in openings.items()}, source
    )


def load_answer_prior(path: str | Path | None = None) -> AnswerPrior:
    """A saved prior; by default the one shipped with the package (embedded development houses)."""
    if path is None:
        text = resources.files("obsgraph.reasoning").joinpath("priors/embedded.json").read_text(encoding="utf-8")
    else:
        text = Path(path).read_text(encoding="utf-8")
    try:
        return AnswerPrior.from_json_dict(json.loads(text))
    except json.JSONDecodeError as exc:
        raise FormatError(f"the answer prior is not JSON: {exc}") from exc
