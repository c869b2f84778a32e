"""The blind prior (reasoning/priors.py): learned from development houses only, and what a
blind offline answer says."""

from __future__ import annotations

import json

import pytest

from obsgraph.bench.answer_prior import development_prior
from obsgraph.bench.em_eqa import NoVisualAnswerer
from obsgraph.core import FormatError
from obsgraph.perception.text import HashedWordEmbedder
from obsgraph.reasoning.offline import OfflineReasoner
from obsgraph.reasoning.priors import AnswerPrior, learn_answer_prior, load_answer_prior, question_form
from obsgraph.reasoning.reasoner import Evidence, Task


def test_the_form_of_a_question_drops_its_room_and_numbers() -> None:
    assert question_form("What colour is the lamp in bedroom 2?") == question_form(
        "what colour is the LAMP in the office"
    )
    assert question_form("Does the bedroom have a radiator?") == "does have a radiator"
    assert question_form("Which room has the tv?") == "which room has the tv"


def test_the_most_frequent_answer_per_form_then_per_opening_ties_alphabetical() -> None:
    prior = learn_answer_prior(
        [
            ("What colour is the lamp in the kitchen?", "white"),
            ("What colour is the lamp in bedroom 2?", "white"),
            ("What colour is the sofa?", "blue"),
            ("What colour is the rug?", "red"),
            ("What colour is the bed?", "red"),
        ]
    )
    assert prior.answer("What colour is the lamp in the office?") == "white"
    assert prior.answer("What colour is the chair?") == "red"  # opening "what colour": red 2, white 2, blue 1
    assert prior.answer("Where is the cat?") is None
    assert AnswerPrior.from_json_dict(json.loads(json.dumps(prior.to_json_dict()))) == prior


@pytest.mark.slow
def test_the_shipped_prior_is_the_development_houses_and_nothing_else() -> None:
    shipped = load_answer_prior()
    assert shipped == development_prior()
    assert shipped.source == "embedded houses 3000..3099, 1200 questions"


def test_a_damaged_prior_is_a_format_error(tmp_path) -> None:
    (tmp_path / "p.json").write_text('{"format": "obsgraph-answer-prior", "by_form": 3}')
    with pytest.raises(FormatError):
        load_answer_prior(tmp_path / "p.json")
    (tmp_path / "q.json").write_text("{not json")
    with pytest.raises(FormatError):
        load_answer_prior(tmp_path / "q.json")


def test_a_blind_offline_answer_uses_the_prior_and_only_blind() -> None:
    prior = learn_answer_prior([("Which room has the tv?", "living room")])
    reasoner = OfflineReasoner(HashedWordEmbedder(), NoVisualAnswerer(), answer_prior=prior)
    answer = reasoner.answer(Task("eqa", "Which room has the tv?"), Evidence())
    assert answer.text == "living room" and "blind" in answer.reason
    assert (
        OfflineReasoner(HashedWordEmbedder(), NoVisualAnswerer())
        .answer(Task("eqa", "Which room has the tv?"), Evidence())
        .text
        == "unknown"
    )
    assert reasoner.answer(Task("eqa", "Where is the cat?"), Evidence()).text == "unknown"
