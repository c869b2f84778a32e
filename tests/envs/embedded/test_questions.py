"""The embedded question generator: categories, answers against the ground truth, room naming,
ambiguity rejection, determinism, the exact-answer judge."""

from __future__ import annotations

import dataclasses
import re
from functools import cache

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from obsgraph.core import ConfigError, FormatError, config_from_dict
from obsgraph.envs.embedded.house import House, generate_house
from obsgraph.envs.embedded.questions import (
    CATEGORY_OF_KIND,
    FUNCTION_PHRASES,
    KNOWLEDGE_FACTS,
    OPENEQA_CATEGORIES,
    QUESTION_KINDS,
    EmbeddedQuestion,
    QuestionConfig,
    QuestionSpec,
    exact_match,
    generate_questions,
    hangs_above,
    names_category,
    normalise_answer,
    number_word,
    plural_of,
    question_mix_report,
    xy_gap_m,
)

SEEDS = (0, 1, 2, 3)
ALL = QuestionConfig(max_per_kind=1000)


@cache
def house(seed: int) -> House:
    return generate_house(seed)


@cache
def every_question(seed: int) -> tuple[EmbeddedQuestion, ...]:
    return tuple(generate_questions(house(seed), seed=0, config=ALL))


def _named(h: House, name: str, room_index: int | None = None) -> list[int]:
    return [o.instance_id for o in h.objects if o.category != "door" and names_category(name, o.category)
            and (room_index is None or o.room_index == room_index)]


def test_categories_match_openeqa_and_every_kind_has_one() -> None:
    assert OPENEQA_CATEGORIES == ("object recognition", "attribute recognition", "object state recognition",
                                  "object localization", "spatial understanding", "functional reasoning",
                                  "world knowledge")
    assert set(CATEGORY_OF_KIND) == set(QUESTION_KINDS)
    assert set(CATEGORY_OF_KIND.values()) == set(OPENEQA_CATEGORIES)
    # The default round robin covers the seven categories with its first seven kinds.
    assert {CATEGORY_OF_KIND[k] for k in QUESTION_KINDS[:7]} == set(OPENEQA_CATEGORIES)


@pytest.mark.parametrize("seed", SEEDS)
def test_default_questions_cover_all_seven_categories(seed: int) -> None:
    questions = generate_questions(house(seed), seed=seed)
    mix = question_mix_report(questions)
    assert all(mix.by_category[c] > 0 for c in OPENEQA_CATEGORIES), mix.format()
    assert max(mix.by_kind.values()) <= QuestionConfig().max_per_kind
    assert mix.total == len(questions) == sum(mix.by_category.values())
    seven = generate_questions(house(seed), n=7, seed=seed)
    assert {q.category for q in seven} == set(OPENEQA_CATEGORIES)


@pytest.mark.parametrize("seed", SEEDS)
def test_answers_agree_with_the_ground_truth(seed: int) -> None:
    h = house(seed)
    config = QuestionConfig()
    for q in every_question(seed):
        target = h.find_object(q.target_instance_id) if q.target_instance_id is not None else None
        assert all(h.find_object(i) is not None for i in q.evidence), q
        assert q.answer == q.answer.lower() and q.question_id.startswith(f"{seed}-")
        if q.kind == "colour":
            assert q.answer == target.attributes.colour
        elif q.kind == "state":
            assert q.answer == target.attributes.state and "crop" in q.needs
            assert q.answer in ("open", "closed", "on", "off", "up", "down")
        elif q.kind == "room_of":
            assert q.answer == h.rooms[target.room_index].room_type
            assert _named(h, q.spec.category) == [target.instance_id]
        elif q.kind == "what_on":
            support = h.get_object(q.evidence[1])
            assert target.support_id == support.instance_id and q.answer == target.category
            assert support.category == q.spec.reference
        elif q.kind == "on_which":
            item = h.get_object(q.evidence[0])
            assert item.support_id == target.instance_id == q.evidence[1] and q.answer == target.category
        elif q.kind == "next_to":
            reference = h.get_object(q.evidence[-1])
            rows = h.ground_truth()
            gap = xy_gap_m(rows.find_object(target.instance_id), rows.find_object(reference.instance_id))
            assert q.answer == target.category and gap <= config.next_to_radius_m
            assert "covisibility" in q.needs
        elif q.kind == "above":
            rows = h.ground_truth()
            assert hangs_above(rows.find_object(q.evidence[0]), rows.find_object(q.evidence[1]),
                               config.above_margin_m, config.above_max_gap_m)
            assert q.answer == target.category
        elif q.kind == "count":
            counted = _named(h, q.spec.category, q.room_index)
            assert q.answer == number_word(len(counted)) and set(q.evidence) == set(counted)
        elif q.kind == "presence":
            assert q.answer == ("yes" if _named(h, q.spec.category, q.room_index) else "no")
        elif q.kind == "function_object":
            assert q.answer in FUNCTION_PHRASES[q.spec.phrase] and target.room_index == q.room_index
        elif q.kind == "function_room":
            rooms = {h.rooms[h.get_object(i).room_index].room_type for i in q.evidence}
            assert rooms == {q.answer}
            assert {h.get_object(i).category for i in q.evidence} <= set(FUNCTION_PHRASES[q.spec.phrase])
        elif q.kind == "knowledge":
            assert KNOWLEDGE_FACTS[q.answer][1] == q.spec.phrase and q.spec.phrase in q.text
            assert target.category == q.answer and target.room_index == q.room_index


@pytest.mark.parametrize("seed", SEEDS)
def test_rooms_are_named_only_when_needed_and_then_unambiguous(seed: int) -> None:
    h = house(seed)
    named_kinds = {"colour", "state", "what_on", "next_to", "on_which", "above"}
    for q in every_question(seed):
        if q.kind not in named_kinds:
            continue
        subject = q.spec.category if q.spec.category is not None else q.spec.reference
        in_house = _named(h, subject)
        if q.spec.room is None:
            assert len(in_house) == 1 and q.room_index is None, q
            assert "room_context" not in q.needs
        else:
            assert h.rooms[q.room_index].name == q.spec.room and q.spec.room in q.text
            assert len(_named(h, subject, q.room_index)) == 1, q
            assert ("room_context" in q.needs) == (len(in_house) > 1), q


def test_a_second_lamp_in_the_room_makes_the_lamp_questions_ambiguous() -> None:
    h = house(7)
    lamp = next(o for o in h.objects if o.category == "lamp" and h.rooms[o.room_index].name == "living room")
    before = [q for q in every_question(7) if q.spec.category == "lamp" and q.spec.room == "living room"]
    assert {q.kind for q in before} >= {"colour", "state"}
    # Bedroom 1 holds a lamp and a table lamp: "the lamp in bedroom 1" is never asked.
    assert not [q for q in every_question(7) if q.spec.category == "lamp" and q.spec.room == "bedroom 1"]
    new_id = max(max(o.instance_id for o in h.objects), max(b.instance_id for b in h.background)) + 1
    twin = dataclasses.replace(lamp, instance_id=new_id,
                               parts=tuple(dataclasses.replace(p, instance_id=new_id) for p in lamp.parts))
    doubled = House(h.seed, h.config, h.rooms, h.doorways, h.objects + (twin,), h.background)
    after = generate_questions(doubled, seed=0, config=ALL)
    assert not [q for q in after if q.spec.category == "lamp" and q.spec.room == "living room"
                and q.kind in ("colour", "state")]
    assert [q for q in after if q.kind == "count" and q.spec.category == "lamp" and q.answer == "two"]


def test_generation_is_deterministic_and_prefix_stable() -> None:
    h = house(2)
    first = generate_questions(h, seed=5)
    assert first == generate_questions(h, seed=5)
    assert [q.text for q in generate_questions(h, seed=6)] != [q.text for q in first]
    assert generate_questions(h, n=10, seed=5) == first[:10]
    assert [q.question_id for q in first] == [f"2-{i:03d}" for i in range(len(first))]
    assert len({q.text for q in first}) == len(first)
    assert generate_questions(h, n=0) == []


def test_questions_are_phrased_in_plain_english() -> None:
    for q in every_question(0):
        assert q.text.endswith("?") and q.text[0].isupper(), q.text
        assert "  " not in q.text and "{" not in q.text
        assert not re.search(r"\bthe bedroom \d|\bthe bathroom \d", q.text), q.text


def test_config_is_strict() -> None:
    with pytest.raises(ConfigError):
        config_from_dict(QuestionConfig, {"max_per_knd": 3})
    with pytest.raises(ConfigError):
        QuestionConfig(kinds=("colour", "colour"))
    with pytest.raises(ConfigError):
        QuestionConfig(kinds=("weather",))
    with pytest.raises(ConfigError):
        QuestionConfig(min_count=5, max_count=3)
    with pytest.raises(ConfigError):
        QuestionConfig(excluded_categories=("unicorn",))
    assert config_from_dict(QuestionConfig, {"kinds": ["state"], "max_per_kind": 2}).kinds == ("state",)
    only_state = generate_questions(house(0), config=QuestionConfig(kinds=("state",), max_per_kind=2))
    assert [q.kind for q in only_state] == ["state", "state"]
    with pytest.raises(ConfigError):
        generate_questions(house(0), n=-1)


def test_records_reject_inconsistent_fields() -> None:
    with pytest.raises(FormatError):
        QuestionSpec("weather")
    with pytest.raises(FormatError):
        QuestionSpec("function_room", phrase="fly to the moon")
    spec = QuestionSpec("colour", "sofa")
    with pytest.raises(FormatError):
        EmbeddedQuestion("0-000", 0, "What colour is the sofa?", "red", "world knowledge", "colour", spec, (1,), 1,
                         None)
    with pytest.raises(FormatError):
        EmbeddedQuestion("0-000", 0, "What colour is the sofa?", "Red", "attribute recognition", "colour", spec, (1,),
                         1, None)


def test_helpers() -> None:
    assert names_category("lamp", "table lamp") and names_category("chair", "office chair")
    assert not names_category("chair", "armchair") and not names_category("table", "tablet")
    assert [plural_of(w) for w in ("chair", "shelf", "bench", "storage box", "glass")] == [
        "chairs", "shelves", "benches", "storage boxes", "glasses"]
    assert number_word(4) == "four"
    with pytest.raises(FormatError):
        number_word(21)
    assert normalise_answer("In the Kitchen.") == "kitchen"
    assert normalise_answer("Two") == "2"
    mix = question_mix_report([])
    assert mix.total == 0 and list(mix.by_category) == list(OPENEQA_CATEGORIES)


def _question(answer: str, extra: tuple[str, ...] = ()) -> EmbeddedQuestion:
    return EmbeddedQuestion("0-000", 0, "What colour is the sofa?", answer, "attribute recognition", "colour",
                            QuestionSpec("colour", "sofa"), (1,), 1, None, (), extra)


def test_exact_match_normalises_case_articles_synonyms_and_numbers() -> None:
    grey = _question("grey", ("gray",))
    assert exact_match("Grey.", grey) and exact_match("gray", grey) and exact_match("The grey", grey)
    assert not exact_match("green", grey) and not exact_match(None, grey) and not exact_match("", grey)
    assert exact_match("2", _question("two")) and exact_match("Two.", _question("two"))
    assert exact_match("chairs", _question("chair")) and exact_match("a chair", _question("chair"))
    assert exact_match("In bedroom 2", _question("bedroom", ("bedroom 2",)))
    assert not exact_match("bedroom 1", _question("bedroom", ("bedroom 2",)))
    tv = next(q for s in SEEDS for q in every_question(s) if q.answer == "tv")
    assert exact_match("television", tv) and exact_match("TV", tv)


@settings(max_examples=60, deadline=None)
@given(
    index=st.integers(0, 10_000),
    article=st.sampled_from(["", "the ", "a ", "The "]),
    upper=st.booleans(),
    trailing=st.sampled_from(["", ".", "!", " ."]),
)
def test_exact_match_accepts_surface_variants_of_every_answer(index: int, article: str, upper: bool,
                                                              trailing: str) -> None:
    questions = every_question(0)
    q = questions[index % len(questions)]
    text = article + (q.answer.upper() if upper else q.answer) + trailing
    assert exact_match(text, q)
    other = next(o for o in questions if normalise_answer(o.answer) not in
                 {normalise_answer(a) for a in (q.answer, *q.extra_answers)} | {normalise_answer(plural_of(q.answer))})
    assert not exact_match(other.answer, q)
