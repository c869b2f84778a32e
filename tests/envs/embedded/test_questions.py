"""The embedded question generator: categories and OpenEQA's mix, answers against the ground
truth, room naming (no hidden numbers; descriptions checked here independently of the
generator), ambiguity rejection, determinism, the exact-answer judge."""

from __future__ import annotations

import dataclasses
import math
import re
from collections import Counter
from functools import cache

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from obsgraph.core import ConfigError, FormatError, config_from_dict
from obsgraph.core.vocabulary import DEFAULT_ROOM_TYPES
from obsgraph.envs.embedded.house import House, generate_house
from obsgraph.envs.embedded.questions import (
    CATEGORY_OF_KIND,
    FUNCTION_PHRASES,
    KNOWLEDGE_FACTS,
    OPENEQA_CATEGORIES,
    OPENEQA_CATEGORY_COUNTS,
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
    room_phrase,
    xy_gap_m,
)

SEEDS = (0, 1, 2, 3)
ALL = QuestionConfig(max_per_kind=1000)
#: Houses whose 20 first questions the naming and mix tests read (development seeds).
MANY = range(3000, 3030)
#: A room type followed by a number: the generator's numbering, which no question may show.
HIDDEN_NUMBER = re.compile(r"\b(?:" + "|".join(DEFAULT_ROOM_TYPES) + r")\s*\d", re.IGNORECASE)


@cache
def house(seed: int) -> House:
    return generate_house(seed)


@cache
def every_question(seed: int) -> tuple[EmbeddedQuestion, ...]:
    return tuple(generate_questions(house(seed), seed=0, config=ALL))


@cache
def twenty(seed: int) -> tuple[EmbeddedQuestion, ...]:
    return tuple(generate_questions(house(seed), n=20, seed=0))


def _named(h: House, name: str, room_index: int | None = None) -> list[int]:
    return [
        o.instance_id
        for o in h.objects
        if o.category != "door"
        and names_category(name, o.category)
        and (room_index is None or o.room_index == room_index)
    ]


def test_categories_match_openeqa_and_every_kind_has_one() -> None:
    assert OPENEQA_CATEGORIES == (
        "object recognition",
        "attribute recognition",
        "object state recognition",
        "object localization",
        "spatial understanding",
        "functional reasoning",
        "world knowledge",
    )
    assert set(CATEGORY_OF_KIND) == set(QUESTION_KINDS)
    assert set(CATEGORY_OF_KIND.values()) == set(OPENEQA_CATEGORIES)
    assert {CATEGORY_OF_KIND[k] for k in QUESTION_KINDS[:7]} == set(OPENEQA_CATEGORIES)
    # open-eqa-v0.json, all 1,636 questions (shared/reference/benchmarks.md §2).
    assert dict(OPENEQA_CATEGORY_COUNTS) == {
        "object localization": 263,
        "object state recognition": 252,
        "attribute recognition": 240,
        "object recognition": 231,
        "spatial understanding": 220,
        "functional reasoning": 217,
        "world knowledge": 213,
    }
    assert tuple(OPENEQA_CATEGORY_COUNTS) == OPENEQA_CATEGORIES


@pytest.mark.parametrize("seed", SEEDS)
def test_default_questions_cover_all_seven_categories(seed: int) -> None:
    questions = generate_questions(house(seed), seed=seed)
    mix = question_mix_report(questions)
    assert all(mix.by_category[c] > 0 for c in OPENEQA_CATEGORIES), mix.format()
    assert max(mix.by_kind.values()) <= QuestionConfig().max_per_kind
    assert mix.total == len(questions) == sum(mix.by_category.values())
    first = generate_questions(house(seed), n=20, seed=seed)
    assert {q.category for q in first} == set(OPENEQA_CATEGORIES)


def test_the_mix_is_openeqas() -> None:
    """Over 30 development houses × 20 questions each category's share is within 1.5 points of
    its share of OpenEQA's 1,636 questions, and every house's 20 are close to it too."""
    questions = [q for seed in MANY for q in twenty(seed)]
    mix = question_mix_report(questions)
    assert mix.total == 20 * len(MANY)
    openeqa = {c: n / 1636 for c, n in OPENEQA_CATEGORY_COUNTS.items()}
    assert mix.openeqa_shares == pytest.approx(openeqa)
    assert all(abs(mix.shares[c] - openeqa[c]) < 0.015 for c in OPENEQA_CATEGORIES), mix.format()
    assert mix.largest_deviation_points < 1.5
    for seed in MANY:
        per_house = question_mix_report(twenty(seed))
        assert all(abs(n - 20 * openeqa[c]) <= 2.5 for c, n in per_house.by_category.items()), (
            seed,
            per_house.format(),
        )
    table = mix.format()
    assert "object localization" in table and "16.1%" in table and "1636" in table


def test_a_category_without_templates_or_questions_is_skipped() -> None:
    only_colour_and_state = QuestionConfig(kinds=("state", "colour"), max_per_kind=3)
    questions = generate_questions(house(0), seed=0, config=only_colour_and_state)
    assert {q.kind for q in questions} == {"state", "colour"} and len(questions) == 6
    # Once the two categories' questions are drawn no other category is asked.
    assert generate_questions(house(0), n=50, seed=0, config=only_colour_and_state) == questions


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
            assert hangs_above(
                rows.find_object(q.evidence[0]),
                rows.find_object(q.evidence[1]),
                config.above_margin_m,
                config.above_max_gap_m,
            )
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
            assert h.rooms[q.room_index].room_type == q.spec.room and q.spec.room_words in q.text
            assert _rooms_described(h, q.spec.room, q.spec.room_described_by) == [q.room_index], q.text
            assert len(_named(h, subject, q.room_index)) == 1, q
            assert ("room_context" in q.needs) == (len(in_house) > 1), q


# -- room naming, checked without the generator's code -------------------------------------------------


def _rect(h: House, index: int) -> tuple[float, float, float, float]:
    xs = [p[0] for p in h.rooms[index].polygon_xy]
    ys = [p[1] for p in h.rooms[index].polygon_xy]
    return min(xs), min(ys), max(xs), max(ys)


def _wall_between(h: House, a: int, b: int) -> float:
    """Metres of wall rooms ``a`` and ``b`` share (their rectangles touch along a side)."""
    ax0, ay0, ax1, ay1 = _rect(h, a)
    bx0, by0, bx1, by1 = _rect(h, b)
    along_y = (
        min(ay1, by1) - max(ay0, by0)
        if math.isclose(ax1, bx0, abs_tol=1e-3) or math.isclose(bx1, ax0, abs_tol=1e-3)
        else 0.0
    )
    along_x = (
        min(ax1, bx1) - max(ax0, bx0)
        if math.isclose(ay1, by0, abs_tol=1e-3) or math.isclose(by1, ay0, abs_tol=1e-3)
        else 0.0
    )
    return max(along_x, along_y, 0.0)


def _holds(h: House, index: int, name: str) -> int:
    """How many objects of room ``index`` a person would call ``name`` (the category or its head noun)."""
    return sum(
        1
        for o in h.objects
        if o.room_index == index and o.category != "door" and (o.category == name or o.category.endswith(" " + name))
    )


def _rooms_described(h: House, room_type: str, described_by: tuple[str, str] | None) -> list[int]:
    """The rooms of ``h`` a listener takes "the <room_type> <description>" for: every room the
    words fit (a size only fits when it is clearly, 1.5 times, different from the next room)."""
    same = [r.index for r in h.rooms if r.room_type == room_type]
    if described_by is None:
        return same
    relation, value = described_by
    if relation == "with":
        return [i for i in same if _holds(h, i, value) > 0]
    if relation == "next to":
        return [i for i in same if any(_wall_between(h, i, o.index) > 0.01 for o in h.rooms if o.room_type == value)]
    assert relation == "size" and (len(same) == 2) == (value in ("small", "large")) and len(same) >= 2
    by_area = sorted(same, key=lambda i: h.rooms[i].area_m2)
    if value in ("large", "largest"):
        by_area.reverse()
    one, next_one = h.rooms[by_area[0]].area_m2, h.rooms[by_area[1]].area_m2
    return [by_area[0]] if max(one, next_one) >= 1.5 * min(one, next_one) else same


_ROOM_ANSWER = re.compile(
    r"the (?:(small|large|smallest|largest) )?(" + "|".join(DEFAULT_ROOM_TYPES) + r")(?: (with|next to) the (.+))?"
)


def _many() -> list[EmbeddedQuestion]:
    return [q for seed in MANY for q in twenty(seed)] + [q for seed in SEEDS for q in every_question(seed)]


def test_no_question_or_answer_shows_the_generators_room_numbers() -> None:
    for q in _many():
        for text in (q.text, q.answer, *q.extra_answers):
            assert not HIDDEN_NUMBER.search(text), (q.question_id, text)


def test_every_room_a_question_names_is_the_only_one_its_words_fit() -> None:
    described = Counter()
    for q in _many():
        if q.spec.room is None:
            continue
        h = house(q.house_seed)
        room = h.rooms[q.room_index]
        assert room.room_type == q.spec.room and room_phrase(q.spec.room, q.spec.room_described_by) in q.text
        assert _rooms_described(h, q.spec.room, q.spec.room_described_by) == [q.room_index], (q.house_seed, q.text)
        alone = sum(r.room_type == room.room_type for r in h.rooms) == 1
        assert (q.spec.room_described_by is None) == alone, q.text
        if q.spec.room_described_by is None:
            continue
        relation, value = q.spec.room_described_by
        described[relation] += 1
        if relation == "with":
            # "the bedroom with the desk": one desk there, and it is none of the question's own things.
            assert _holds(h, q.room_index, value) == 1, q.text
            own = {
                q.spec.category,
                q.spec.reference,
                q.answer,
                *q.spec.phrase_categories,
                *(h.get_object(i).category for i in q.evidence),
            } - {None}
            assert not any(names_category(value, c) or names_category(c, value) for c in own), q.text
        elif relation == "next to":
            # "the bathroom next to the kitchen": the only kitchen, a real shared wall.
            assert [r.room_type for r in h.rooms].count(value) == 1, q.text
            other = next(r.index for r in h.rooms if r.room_type == value)
            assert _wall_between(h, q.room_index, other) >= 1.0, q.text
    assert described["with"] and described["next to"] and described["size"], described


def test_room_answers_are_the_type_and_descriptions_that_fit_only_the_room() -> None:
    seen = 0
    for q in _many():
        if q.kind not in ("room_of", "function_room"):
            continue
        h = house(q.house_seed)
        rooms = {h.get_object(i).room_index for i in q.evidence}
        assert {h.rooms[r].room_type for r in rooms} == {q.answer}
        for extra in q.extra_answers:
            match = _ROOM_ANSWER.fullmatch(extra)
            if match is None:
                continue
            seen += 1
            size, room_type, relation, value = match.groups()
            described_by = ("size", size) if size else (relation, value)
            assert room_type == q.answer and exact_match(extra, q)
            found = _rooms_described(h, room_type, described_by)
            assert len(found) == 1 and found[0] in rooms, (q.text, extra)
    assert seen


def test_a_second_lamp_in_the_room_makes_the_lamp_questions_ambiguous() -> None:
    h = house(7)
    lamp = next(o for o in h.objects if o.category == "lamp" and h.rooms[o.room_index].name == "living room")
    before = [q for q in every_question(7) if q.spec.category == "lamp" and q.spec.room == "living room"]
    assert {q.kind for q in before} >= {"colour", "state"}
    # Bedroom 1 holds a lamp and a table lamp: "the lamp in the bedroom next to the garage" is never asked.
    bedroom_1 = next(r.index for r in h.rooms if r.name == "bedroom 1")
    assert not [q for q in every_question(7) if q.spec.category == "lamp" and q.room_index == bedroom_1]
    new_id = max(max(o.instance_id for o in h.objects), max(b.instance_id for b in h.background)) + 1
    twin = dataclasses.replace(
        lamp, instance_id=new_id, parts=tuple(dataclasses.replace(p, instance_id=new_id) for p in lamp.parts)
    )
    doubled = House(h.seed, h.config, h.rooms, h.doorways, h.objects + (twin,), h.background)
    after = generate_questions(doubled, seed=0, config=ALL)
    assert not [
        q for q in after if q.spec.category == "lamp" and q.spec.room == "living room" and q.kind in ("colour", "state")
    ]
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
        EmbeddedQuestion(
            "0-000", 0, "What colour is the sofa?", "red", "world knowledge", "colour", spec, (1,), 1, None
        )
    with pytest.raises(FormatError):
        EmbeddedQuestion(
            "0-000", 0, "What colour is the sofa?", "Red", "attribute recognition", "colour", spec, (1,), 1, None
        )


def test_helpers() -> None:
    assert names_category("lamp", "table lamp") and names_category("chair", "office chair")
    assert not names_category("chair", "armchair") and not names_category("table", "tablet")
    assert [plural_of(w) for w in ("chair", "shelf", "bench", "storage box", "glass")] == [
        "chairs",
        "shelves",
        "benches",
        "storage boxes",
        "glasses",
    ]
    assert number_word(4) == "four"
    with pytest.raises(FormatError):
        number_word(21)
    assert normalise_answer("In the Kitchen.") == "kitchen"
    assert normalise_answer("Two") == "2"
    mix = question_mix_report([])
    assert mix.total == 0 and list(mix.by_category) == list(OPENEQA_CATEGORIES)


def _question(answer: str, extra: tuple[str, ...] = ()) -> EmbeddedQuestion:
    return EmbeddedQuestion(
        "0-000",
        0,
        "What colour is the sofa?",
        answer,
        "attribute recognition",
        "colour",
        QuestionSpec("colour", "sofa"),
        (1,),
        1,
        None,
        (),
        extra,
    )


def test_exact_match_normalises_case_articles_synonyms_and_numbers() -> None:
    grey = _question("grey", ("gray",))
    assert exact_match("Grey.", grey) and exact_match("gray", grey) and exact_match("The grey", grey)
    assert not exact_match("green", grey) and not exact_match(None, grey) and not exact_match("", grey)
    assert exact_match("2", _question("two")) and exact_match("Two.", _question("two"))
    assert exact_match("chairs", _question("chair")) and exact_match("a chair", _question("chair"))
    desk = _question("bedroom", ("the bedroom with the desk",))
    assert exact_match("In the bedroom with the desk.", desk) and exact_match("bedroom with a desk", desk)
    assert exact_match("Bedroom", desk) and not exact_match("the bedroom next to the kitchen", desk)
    tv = next(q for s in SEEDS for q in every_question(s) if q.answer == "tv")
    assert exact_match("television", tv) and exact_match("TV", tv)


@settings(max_examples=60, deadline=None)
@given(
    index=st.integers(0, 10_000),
    article=st.sampled_from(["", "the ", "a ", "The "]),
    upper=st.booleans(),
    trailing=st.sampled_from(["", ".", "!", " ."]),
)
def test_exact_match_accepts_surface_variants_of_every_answer(
    index: int, article: str, upper: bool, trailing: str
) -> None:
    questions = every_question(0)
    q = questions[index % len(questions)]
    text = article + (q.answer.upper() if upper else q.answer) + trailing
    assert exact_match(text, q)
    other = next(
        o
        for o in questions
        if normalise_answer(o.answer)
        not in {normalise_answer(a) for a in (q.answer, *q.extra_answers)} | {normalise_answer(plural_of(q.answer))}
    )
    assert not exact_match(other.answer, q)
