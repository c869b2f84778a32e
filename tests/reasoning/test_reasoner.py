"""Reasoner records and the LLMReasoner against a scripted LLM client."""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from obsgraph.core.config import config_from_dict, config_to_dict
from obsgraph.core.errors import ConfigError, FormatError, LLMReplyError
from obsgraph.reasoning.llm import Accounting, LLMReply, LLMRequest, LLMUsage
from obsgraph.reasoning.prompts import list_prompts, load_prompt
from obsgraph.reasoning.reasoner import (
    LLM_REASONER_PROMPTS,
    ClassCandidates,
    Evidence,
    ExplorationOption,
    JudgeScore,
    LLMReasoner,
    LLMReasonerConfig,
    ObjectCandidate,
    Reasoner,
    RefinementRequest,
    RoomCandidate,
    RoomClassification,
    Task,
    TerminationDecision,
    ThreeDMemReasoner,
    ViewEvidence,
    VisualAnswer,
    filter_selection,
    normalise_id,
    normalise_label,
    normalised_llm_match,
)


@dataclass
class ScriptedClient:
    """An LLMClient answering scripted texts (dicts are sent as JSON), recording every request."""

    replies: list[str | dict]
    model: str = "scripted-model"
    requests: list[LLMRequest] = field(default_factory=list)

    def complete(self, request: LLMRequest) -> LLMReply:
        self.requests.append(request)
        reply = self.replies.pop(0)
        text = reply if isinstance(reply, str) else json.dumps(reply)
        return LLMReply(text=text, usage=LLMUsage(120, 12), model=self.model, latency_s=0.1)


def _image(value: int, shape: tuple[int, int] = (6, 8)) -> np.ndarray:
    return np.full((*shape, 3), value, np.uint8)


def _reasoner(*replies: str | dict, **config: object) -> tuple[LLMReasoner, ScriptedClient]:
    client = ScriptedClient(list(replies))
    return LLMReasoner(client, config=LLMReasonerConfig(**config)), client  # type: ignore[arg-type]


EQA = Task("eqa", "Is the stove in the kitchen on?")
ROOMS = (
    RoomCandidate("R1", "living room", ("sofa", "tv")),
    RoomCandidate("R2", "kitchen", ("stove", "fridge")),
    RoomCandidate("R3", "bedroom", ()),
)
OBJECTS = (
    ObjectCandidate("O7", "stove", "black, four burners", crop=_image(10)),
    ObjectCandidate("O8", "fridge", crop=_image(20)),
    ObjectCandidate("O9", "sofa"),
)
EVIDENCE = Evidence(
    views=(ViewEvidence("V4", _image(30), ("stove", "fridge"), ("O7", "O8")), ViewEvidence("V5", None, ("sofa",))),
    objects=OBJECTS[:2],
    rooms=ROOMS[1:2],
    notes=("The agent is in R2.",),
)


# --- records -------------------------------------------------------------------------------------


def test_records_validate_their_input() -> None:
    with pytest.raises(FormatError, match="R3"):
        RoomCandidate("V3", "kitchen")
    with pytest.raises(FormatError, match="O3"):
        ObjectCandidate("7", "stove")
    with pytest.raises(FormatError, match="2 object ids for 1 labels"):
        ViewEvidence("V1", None, ("sofa",), ("O1", "O2"))
    with pytest.raises(FormatError, match="unique"):
        ViewEvidence("V1", None, ("sofa", "sofa"), ("O1", "O1"))
    with pytest.raises(FormatError, match="instance ids"):
        ViewEvidence("V1", _image(0), ("sofa",), instance_ids=np.zeros((2, 2), np.int32))
    with pytest.raises(FormatError, match="F3"):
        ExplorationOption("E1", "frontier", "hall")
    with pytest.raises(FormatError, match="kind"):
        ExplorationOption("F1", "teleport", "hall")  # type: ignore[arg-type]
    with pytest.raises(FormatError, match="goal image"):
        Task("goat_image", "the object in the picture")
    with pytest.raises(FormatError, match="goal image"):
        Task("eqa", "What is this?", goal_image=_image(0))
    with pytest.raises(FormatError, match="task kind"):
        Task("vqa", "What?")  # type: ignore[arg-type]
    with pytest.raises(FormatError, match="non-empty"):
        Task("eqa", "  ")
    with pytest.raises(FormatError, match="unique"):
        ClassCandidates(("Sofa", "sofa "))
    with pytest.raises(FormatError, match="needs an answer"):
        TerminationDecision(True, None, 0.9)
    with pytest.raises(FormatError, match="strategy"):
        RefinementRequest("V1", "the stove", "zoom")  # type: ignore[arg-type]
    with pytest.raises(FormatError, match="limitation"):
        VisualAnswer(None, 0.0, limitation="blurry")  # type: ignore[arg-type]
    half = np.array([0.5, 0.5])
    with pytest.raises(FormatError, match=r"\(n_objects, 2\)"):
        RoomClassification(("kitchen",), ("kitchen", "bedroom"), half, ("O1",), np.ones((1, 3)) / 3)
    with pytest.raises(FormatError, match="sum to 1"):
        RoomClassification(("kitchen",), ("kitchen", "bedroom"), half, ("O1",), np.array([[0.5, 0.6]]))
    with pytest.raises(FormatError, match="view_probs"):
        RoomClassification(("kitchen",), ("kitchen", "bedroom"), np.array([1.0, 0.0]), (), np.zeros((0, 2)))
    with pytest.raises(FormatError, match="2 object ids for 1"):
        RoomClassification((), ("kitchen", "bedroom"), half, ("O1", "O2"), half[None])
    with pytest.raises(FormatError, match="not among"):
        RoomClassification(("garage",), ("kitchen",), np.ones(1), (), np.ones((1, 1)))
    with pytest.raises(FormatError, match="unique"):
        Evidence(views=(ViewEvidence("V1", None), ViewEvidence("V1", None)))
    assert ViewEvidence("V1", None, ("sofa", "tv")).object_keys == ("1", "2")
    assert EVIDENCE.ids == {"V4", "V5", "O7", "O8", "R2"}
    assert Task("goat_object", "chair").is_search and not EQA.is_search


@pytest.mark.parametrize(("score", "normalised"), [(1, 0.0), (2, 25.0), (3, 50.0), (4, 75.0), (5, 100.0)])
def test_judge_score_normalisation(score: int, normalised: float) -> None:
    assert JudgeScore(score).normalised == normalised == normalised_llm_match(score)


@pytest.mark.parametrize("score", [0, 6, True, 3.0])
def test_judge_score_range(score: object) -> None:
    with pytest.raises(FormatError, match="1 to 5"):
        JudgeScore(score)  # type: ignore[arg-type]


def test_filter_selection_rules() -> None:
    returned = [" r2", "R9", "R1", "R2", "R3"]
    kept, violations = filter_selection(returned, ["R1", "R2", "R3"], 2, normalise_id, "room ids")
    assert kept == ("R2", "R1")
    assert violations == (
        "dropped 1 unknown room ids: ['R9']",
        "dropped 1 repeated room ids: ['R2']",
        "returned 3 room ids, more than k=2: kept the first 2",
    )
    spelled = filter_selection(["Coffee  Table"], ["coffee table"], 5, normalise_label, "classes")
    assert spelled == (("coffee table",), ())


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.sampled_from(["R1", "R2", "R3", "R4", "R5", "r2", "X"]), max_size=12),
    st.integers(min_value=1, max_value=6),
)
def test_filter_selection_properties(returned: list[str], k: int) -> None:
    allowed = ["R1", "R2", "R3", "R4"]
    kept, violations = filter_selection(returned, allowed, k, normalise_id, "ids")
    assert len(kept) <= k and len(set(kept)) == len(kept) and set(kept) <= set(allowed)
    first_seen = list(dict.fromkeys(normalise_id(r) for r in returned if normalise_id(r) in allowed))
    assert list(kept) == first_seen[:k]  # the model's order, truncated
    assert bool(violations) == (len(first_seen) > k or len(returned) != len(first_seen))


# --- the LLM reasoner: requests ------------------------------------------------------------------


def test_select_rooms_request_and_reply_rules() -> None:
    reasoner, client = _reasoner({"room_ids": ["r2", "R7", "R1", "R3"], "reason": "stove"})
    selection = reasoner.select_rooms(EQA, ROOMS, k=2)
    assert selection.room_ids == ("R2", "R1") and selection.reason == "stove"
    (request,) = client.requests
    prompt = load_prompt("select_rooms")
    assert request.prompt_name == "select_rooms" and request.prompt_hash == prompt.sha256
    assert "Task (eqa): Is the stove in the kitchen on?" in request.text
    assert "- R2: kitchen; objects: stove, fridge" in request.text
    assert "- R3: bedroom; objects: none seen yet" in request.text
    assert "Select at most 2 rooms" in request.text
    assert request.images == () and request.temperature == 0.0 and request.seed == 0
    assert request.json_schema is not None and "room_ids" in request.json_schema["properties"]
    trace = selection.trace
    assert trace is not None
    assert (trace.query, trace.model, trace.prompt_name, trace.prompt_hash) == (
        "select_rooms",
        "scripted-model",
        "select_rooms",
        prompt.sha256,
    )
    assert trace.violations == (
        "dropped 1 unknown room ids: ['R7']",
        "returned 3 room ids, more than k=2: kept the first 2",
    )


def test_goal_image_is_attached_first() -> None:
    task = Task("goat_image", "the object at the centre of the goal image", goal_image=_image(99))
    reasoner, client = _reasoner({"object_ids": ["O8"]})
    assert reasoner.select_objects(task, OBJECTS).object_ids == ("O8",)
    captions = [image.caption for image in client.requests[0].images]
    assert captions == ["Goal image", "Object O7 (stove)", "Object O8 (fridge)"]  # O9 has no crop
    assert client.requests[0].images[0].rgb[0, 0, 0] == 99
    assert "- O7: stove; black, four burners" in client.requests[0].text
    assert "- O9: sofa" in client.requests[0].text
    reasoner, client = _reasoner({"object_ids": []}, attach_goal_image=False)
    reasoner.select_objects(task, OBJECTS)
    assert [image.caption for image in client.requests[0].images] == ["Object O7 (stove)", "Object O8 (fridge)"]


def test_select_classes_and_prefilter() -> None:
    reasoner, client = _reasoner({"classes": ["Stove", "oven", "fridge"]}, {"classes": ["tv", "bed"]})
    selection = reasoner.select_classes(EQA, ClassCandidates(("fridge", "stove", "sofa")), k=1)
    assert selection.classes == ("stove",)
    assert selection.trace is not None and len(selection.trace.violations) == 2
    prefilter = reasoner.prefilter_classes(EQA, ClassCandidates(("tv", "bed", "armchair")))
    assert prefilter.classes == ("tv", "bed")
    assert client.requests[1].prompt_name == "threedmem_prefilter"
    assert "- armchair\n- bed\n- tv" in client.requests[1].text  # sorted, as 3D-Mem lists them
    assert "Keep at most 10" in client.requests[1].text


def test_empty_candidates_make_no_call() -> None:
    reasoner, client = _reasoner()
    assert reasoner.select_rooms(EQA, []).room_ids == ()
    assert reasoner.select_objects(EQA, []).object_ids == ()
    selection = reasoner.select_classes(EQA, ClassCandidates(()))
    assert selection.classes == () and selection.trace is not None
    assert selection.trace.violations == ("no candidates: the model was not asked",)
    assert client.requests == []


def test_k_must_be_positive() -> None:
    reasoner, _ = _reasoner()
    with pytest.raises(ConfigError, match="k must be"):
        reasoner.select_rooms(EQA, ROOMS, k=0)


def test_classify_room_likelihood_rows() -> None:
    view = ViewEvidence("V3", _image(5), ("stove", "table", "plant"), ("O1", "O2", "O3"))
    reply = {
        "room_types": ["Kitchen", "garage"],
        "objects": [
            {"object": "o1", "likelihoods": {"kitchen": 1.0, "dining room": 0.0}},
            {"object": "O2", "likelihoods": {"kitchen": 0.5, "dining room": 0.5, "attic": 0.3}},
            {"object": "O9", "likelihoods": {"kitchen": 1.0}},
        ],
    }
    reasoner, client = _reasoner(reply, min_room_likelihood=0.1)
    result = reasoner.classify_room(view, ["kitchen", "dining room"])
    assert result.room_types == ("kitchen",) and result.candidate_room_types == ("kitchen", "dining room")
    np.testing.assert_allclose(result.view_probs, [1.1 / 1.2, 0.1 / 1.2])
    np.testing.assert_allclose(result.likelihood_matrix, [[1.1 / 1.2, 0.1 / 1.2], [0.5, 0.5], [0.5, 0.5]])
    assert result.object_ids == ("O1", "O2", "O3")
    assert dict(result.type_probs) == pytest.approx({"kitchen": 1.1 / 1.2, "dining room": 0.1 / 1.2})
    assert sorted(result.object_likelihoods) == [1, 2, 3]
    assert dict(result.object_likelihoods[2]) == pytest.approx({"kitchen": 0.5, "dining room": 0.5})
    (request,) = client.requests
    assert [image.caption for image in request.images] == ["View V3"]
    assert "- O1: stove\n- O2: table\n- O3: plant" in request.text
    assert "- kitchen\n- dining room" in request.text
    assert result.trace is not None
    violations = " | ".join(result.trace.violations)
    for expected in ("unknown room types: ['garage']", "['O9']", "['attic']", "objects ['O3']: uniform"):
        assert expected in violations


def test_room_classification_feeds_the_room_layer() -> None:
    rooms = pytest.importorskip("obsgraph.graph.rooms")
    reasoner, _ = _reasoner({"room_types": [], "objects": []})
    result = reasoner.classify_room(ViewEvidence("V3", None, ("stove", "bed"), ("O4", "O9")), ["kitchen", "bedroom"])
    np.testing.assert_allclose(result.view_probs, [0.5, 0.5])  # nothing shown: uniform
    evidence = rooms.ViewRoomEvidence.from_prediction(3, (1.0, 2.0), result)
    assert evidence.object_indices == (4, 9)
    assert dict(evidence.object_likelihoods[9]) == pytest.approx({"kitchen": 0.5, "bedroom": 0.5})
    without_ids, _ = _reasoner({"room_types": ["bedroom"], "objects": []})
    keyless = without_ids.classify_room(ViewEvidence("V3", None, ("bed",)), ["kitchen", "bedroom"])
    assert keyless.object_ids == () and keyless.likelihood_matrix.shape == (1, 2)
    with pytest.raises(FormatError, match="no object ids"):
        keyless.object_likelihoods  # noqa: B018


def test_check_termination_rules() -> None:
    reasoner, client = _reasoner(
        {"stop": True, "answer": "yes, it is on", "confidence": 0.9, "reason": "V4"},
        {"stop": True, "answer": None, "confidence": 0.9},
        {"stop": True, "answer": "O42", "confidence": 0.9},
        {"stop": True, "answer": " o7 ", "confidence": 0.8},
        {"stop": False, "answer": "maybe", "confidence": 0.2},
    )
    decision = reasoner.check_termination(EQA, EVIDENCE)
    assert (decision.stop, decision.answer, decision.confidence) == (True, "yes, it is on", 0.9)
    assert [i.caption for i in client.requests[0].images] == ["View V4", "Object O7 (stove)", "Object O8 (fridge)"]
    text = client.requests[0].text
    assert "- V5: shows sofa (no picture)" in text and "- R2: kitchen; objects: stove, fridge" in text
    assert "- The agent is in R2." in text
    assert not reasoner.check_termination(EQA, EVIDENCE).stop
    search = Task("goat_object", "stove")
    unknown = reasoner.check_termination(search, EVIDENCE)
    assert not unknown.stop and unknown.trace is not None and "O42" in unknown.trace.violations[0]
    found = reasoner.check_termination(search, EVIDENCE)
    assert found.stop and found.answer == "O7"
    keep_going = reasoner.check_termination(EQA, EVIDENCE)
    assert (keep_going.stop, keep_going.answer, keep_going.confidence) == (False, None, 0.2)
    assert keep_going.trace is not None and keep_going.trace.violations == ()


OPTIONS = (
    ExplorationOption("F1", "frontier", "a corridor", _image(1)),
    ExplorationOption("E1", "room_exploration", "unseen corner of the kitchen R2", _image(2)),
    ExplorationOption("V4", "view_refinement", "stove and fridge", _image(3), ("stove", "fridge")),
)


def test_choose_exploration_retries_invalid_choices() -> None:
    reasoner, client = _reasoner(
        {"option_id": "F9", "reason": "?"},
        {"option_id": "V4", "reason": "closer"},
        {"option_id": "v4", "refinement": {"region_description": "stove knobs", "strategy": "closer"}},
    )
    choice = reasoner.choose_exploration(EQA, OPTIONS, "Retrieved R2.", previous_option_id="f1", evidence=EVIDENCE)
    assert choice.option_id == "V4"
    assert choice.refinement == RefinementRequest("V4", "stove knobs", "closer")
    assert len(client.requests) == 3
    assert [t.role for t in client.requests[2].follow_up_turns] == ["assistant", "user", "assistant", "user"]
    assert "view refinement" in client.requests[2].follow_up_turns[3].text
    first = client.requests[0]
    assert first.json_schema is not None
    assert first.json_schema["properties"]["option_id"]["enum"] == ["F1", "E1", "V4"]
    assert [i.caption for i in first.images] == [
        "Option F1 (frontier)",
        "Option E1 (room_exploration)",
        "Option V4 (view_refinement)",
    ]
    assert "Previous choice still available: F1." in first.text
    assert "- E1 (room_exploration): unseen corner of the kitchen R2" in first.text
    assert "Retrieved R2." in first.text and "- V4: shows stove, fridge" in first.text


def test_choose_exploration_drops_a_stray_refinement() -> None:
    reasoner, client = _reasoner(
        {"option_id": "F1", "reason": "new space", "refinement": {"region_description": "x", "strategy": "wider"}}
    )
    choice = reasoner.choose_exploration(EQA, OPTIONS[:2], previous_option_id="F7")
    assert choice.option_id == "F1" and choice.refinement is None
    assert choice.trace is not None
    assert choice.trace.violations == ("dropped the refinement given for frontier option F1",)
    assert "Previous choice still available: none." in client.requests[0].text
    assert "(nothing yet)" in client.requests[0].text
    with pytest.raises(ConfigError, match="at least one"):
        reasoner.choose_exploration(EQA, [])


def test_malformed_replies_are_retried_then_raise() -> None:
    reasoner, client = _reasoner("I think R2.", '{"room_ids": "R2"}', "```json\n{oops}\n```", max_attempts=3)
    with pytest.raises(LLMReplyError, match="after 3 attempt"):
        reasoner.select_rooms(EQA, ROOMS)
    assert len(client.requests) == 3
    reasoner, client = _reasoner("no json", {"room_ids": ["R2"]}, max_attempts=2)
    assert reasoner.select_rooms(EQA, ROOMS).room_ids == ("R2",)
    assert len(client.requests) == 2


def test_answer_and_ledger() -> None:
    client = ScriptedClient([{"answer": " yes ", "reason": "V4 shows a flame"}])
    ledger = Accounting()
    reasoner = LLMReasoner(client, ledger)  # type: ignore[arg-type]
    answer = reasoner.answer(EQA, EVIDENCE)
    assert answer.text == "yes" and answer.reason == "V4 shows a flame"
    (record,) = ledger.records
    assert (record.prompt_name, record.n_images, record.ok) == ("answer", 3, True)
    assert record.prompt_hash == load_prompt("answer").sha256


@pytest.mark.parametrize("reply", ["4", " 4\n", {"score": 4}, "Score: 4", "Your mark: 4", 'Sure: {"score": 4}'])
def test_judge_parses_bare_and_json_scores(reply: str | dict) -> None:
    reasoner, client = _reasoner(reply)
    score = reasoner.judge("What colour is the sofa?", "grey", "gray")
    assert score.score == 4 and score.normalised == 75.0
    (request,) = client.requests
    assert request.prompt_name == "llm_match"
    assert (request.temperature, request.seed, request.max_output_tokens) == (0.2, 1234, 32)
    assert "Correct answer: grey\nAnswer given: gray" in request.text


def test_judge_extra_answers_and_empty_candidates() -> None:
    reasoner, client = _reasoner({"score": 5}, "7", "7", "7")
    assert reasoner.judge("Where?", "sofa", "couch", ["the couch", " "]).score == 5
    assert client.requests[0].prompt_name == "llm_match_extra"
    assert "Other acceptable answers:\n- the couch\nAnswer given: couch" in client.requests[0].text
    empty = reasoner.judge("Where?", "sofa", "  ")
    assert empty.score == 1 and len(client.requests) == 1
    with pytest.raises(LLMReplyError):
        reasoner.judge("Where?", "sofa", "chair")  # 7 is off the scale, three times


def test_choose_snapshot_rules() -> None:
    snapshots = (
        ViewEvidence("V2", _image(4), ("sofa", "tv"), ("O1", "O2")),
        ViewEvidence("V6", _image(5), ("bed",), ("O3",)),
    )
    frontiers = (ExplorationOption("F1", "frontier", "", _image(6)),)
    crops = (ObjectCandidate("O1", "sofa", crop=_image(7)), ObjectCandidate("O3", "bed", crop=_image(8)))
    reasoner, client = _reasoner(
        {"choice": "v2", "answer": "grey", "reason": "V2 shows it"},
        {"choice": "V6", "object_id": "O1"},
        {"choice": "V6", "object_id": "o3"},
        {"choice": "F1", "reason": "unseen"},
    )
    eqa = reasoner.choose_snapshot(EQA, snapshots, frontiers, current_view=_image(9), objects=crops)
    assert (eqa.option_id, eqa.kind, eqa.answer, eqa.object_id) == ("V2", "snapshot", "grey", None)
    assert [i.caption for i in client.requests[0].images] == [
        "Current view",
        "Snapshot V2",
        "Snapshot V6",
        "Frontier F1",
    ]  # no crops for questions
    search = Task("goat_object", "bed")
    wrong = reasoner.choose_snapshot(search, snapshots, frontiers, objects=crops)
    assert wrong.object_id is None and wrong.trace is not None and "not an object of V6" in wrong.trace.violations[0]
    assert "Object O1 (sofa)" in [i.caption for i in client.requests[1].images]
    assert "- V2: sofa, tv; objects O1: sofa, O2: tv" in client.requests[1].text
    assert reasoner.choose_snapshot(search, snapshots, frontiers, objects=crops).object_id == "O3"
    frontier = reasoner.choose_snapshot(EQA, snapshots, frontiers)
    assert (frontier.option_id, frontier.kind) == ("F1", "frontier")
    with pytest.raises(ConfigError, match="frontier options"):
        reasoner.choose_snapshot(EQA, snapshots, OPTIONS)


# --- every prompt is used, with every placeholder filled --------------------------------------------


def _call_every_query(reasoner: LLMReasoner) -> None:
    task = Task("goat_image", "the object at the centre of the goal image", goal_image=_image(50))
    view = ViewEvidence("V3", _image(5), ("stove",), ("O7",))
    reasoner.classify_room(view, ["kitchen", "bedroom"])
    reasoner.select_rooms(task, ROOMS)
    reasoner.select_classes(task, ClassCandidates(("stove", "sofa")))
    reasoner.select_objects(task, OBJECTS)
    reasoner.check_termination(task, EVIDENCE)
    reasoner.choose_exploration(task, OPTIONS, "context", "F1", EVIDENCE)
    reasoner.answer(task, EVIDENCE)
    reasoner.judge("Q?", "a", "b")
    reasoner.judge("Q?", "a", "b", ["c"])
    reasoner.prefilter_classes(task, ClassCandidates(("stove", "sofa")))
    reasoner.choose_snapshot(task, (view,), OPTIONS[:1], _image(1), OBJECTS)


def test_every_prompt_is_rendered_with_all_placeholders_filled() -> None:
    replies: list[str | dict] = [
        {"room_types": ["kitchen"], "objects": [{"object": "O7", "likelihoods": {"kitchen": 1.0}}]},
        {"room_ids": ["R2"]},
        {"classes": ["stove"]},
        {"object_ids": ["O7"]},
        {"stop": False, "confidence": 0.1},
        {"option_id": "F1"},
        {"answer": "O7"},
        "5",
        "5",
        {"classes": ["stove"]},
        {"choice": "F1"},
    ]
    reasoner, client = _reasoner(*replies)
    _call_every_query(reasoner)
    assert {r.prompt_name for r in client.requests} == set(list_prompts()) == set(LLM_REASONER_PROMPTS)
    for request in client.requests:
        prompt = load_prompt(request.prompt_name)
        assert request.prompt_hash == prompt.sha256
        for placeholder in prompt.placeholders:
            assert "{" + placeholder + "}" not in request.text, (request.prompt_name, placeholder)
        if request.prompt_name.startswith("llm_match") or request.prompt_name == "classify_room":
            assert all(i.caption != "Goal image" for i in request.images)
        else:
            assert request.images[0].caption == "Goal image", request.prompt_name
    assert [p.name for p in reasoner.prompts] == list(LLM_REASONER_PROMPTS)


def test_reasoner_satisfies_the_protocols_and_config_round_trips() -> None:
    reasoner, _ = _reasoner()
    assert isinstance(reasoner, Reasoner) and isinstance(reasoner, ThreeDMemReasoner)
    config = LLMReasonerConfig(max_attempts=2, seed=None, prompts_dir="/tmp")
    assert config_from_dict(LLMReasonerConfig, config_to_dict(config)) == config
    with pytest.raises(ConfigError, match="unknown key"):
        config_from_dict(LLMReasonerConfig, {"temprature": 0.1})
    with pytest.raises(ConfigError, match="max_attempts"):
        LLMReasonerConfig(max_attempts=0)
    with pytest.raises(ConfigError, match="min_room_likelihood"):
        LLMReasonerConfig(min_room_likelihood=0.0)


def test_prompts_dir_overrides_the_package_prompts(tmp_path) -> None:  # type: ignore[no-untyped-def]
    for name in LLM_REASONER_PROMPTS:
        text = load_prompt(name).template.replace("A robot", "A test robot")
        (tmp_path / f"{name}.md").write_text(f"<!-- {name}: test copy -->\n{text}", encoding="utf-8")
    reasoner, client = _reasoner({"room_ids": ["R1"]}, prompts_dir=str(tmp_path))
    reasoner.select_rooms(EQA, ROOMS)
    assert "A test robot keeps" in client.requests[0].text
    assert client.requests[0].prompt_hash == load_prompt("select_rooms", tmp_path).sha256
    assert client.requests[0].prompt_hash != load_prompt("select_rooms").sha256
    (tmp_path / "answer.md").unlink()
    with pytest.raises(ConfigError, match="no prompt 'answer'"):
        LLMReasoner(client, config=LLMReasonerConfig(prompts_dir=str(tmp_path)))  # type: ignore[arg-type]
