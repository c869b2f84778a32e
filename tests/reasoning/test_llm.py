"""LLM records, request digests, accounting, structured replies and prompt-image encoding."""

from __future__ import annotations

import io
from dataclasses import dataclass, field

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image
from pydantic import BaseModel, Field

from obsgraph.core.errors import ConfigError, FormatError, LLMError, LLMReplyError, LLMUnavailable
from obsgraph.reasoning.images import check_rgb_image, encode_jpeg, image_digest
from obsgraph.reasoning.llm import (
    Accounting,
    CallRecord,
    ChatTurn,
    ImageInput,
    LLMClient,
    LLMReply,
    LLMRequest,
    LLMUsage,
    ask_structured,
    parse_structured_reply,
    request_digest,
)


class RoomChoice(BaseModel):
    rooms: list[str]
    reason: str = Field(min_length=1)


@dataclass
class ScriptedClient:
    """An LLMClient answering with scripted texts (or raising scripted errors), recording requests."""

    texts: list[str | Exception]
    model: str = "scripted"
    requests: list[LLMRequest] = field(default_factory=list)

    def complete(self, request: LLMRequest) -> LLMReply:
        self.requests.append(request)
        item = self.texts.pop(0)
        if isinstance(item, Exception):
            raise item
        return LLMReply(text=item, usage=LLMUsage(100, 10), model=self.model, latency_s=0.5)


def _request(**changes: object) -> LLMRequest:
    values: dict[str, object] = {"prompt_name": "select_rooms", "prompt_hash": "abc123", "text": "Which rooms?"}
    values.update(changes)
    return LLMRequest(**values)  # type: ignore[arg-type]


def _image(value: int = 0, shape: tuple[int, int] = (4, 6)) -> np.ndarray:
    return np.full((*shape, 3), value, np.uint8)


# --- records -------------------------------------------------------------------------------------


def test_records_reject_bad_input() -> None:
    with pytest.raises(FormatError, match="uint8"):
        ImageInput(np.zeros((4, 4, 3), np.float32))
    with pytest.raises(FormatError, match=r"\(H, W, 3\)"):
        ImageInput(np.zeros((4, 4), np.uint8))
    with pytest.raises(FormatError, match="prompt_name"):
        _request(prompt_name="")
    with pytest.raises(FormatError, match="temperature"):
        _request(temperature=2.5)
    with pytest.raises(FormatError, match="max_output_tokens"):
        _request(max_output_tokens=0)
    with pytest.raises(FormatError, match="ImageInput"):
        _request(images=[ImageInput(_image())])
    with pytest.raises(FormatError, match="json_schema"):
        _request(json_schema="{}")
    with pytest.raises(FormatError, match="role"):
        ChatTurn("system", "hi")  # type: ignore[arg-type]


def test_scripted_client_satisfies_the_protocol() -> None:
    assert isinstance(ScriptedClient([]), LLMClient)
    assert not isinstance(object(), LLMClient)


# --- request digests -----------------------------------------------------------------------------


def test_request_digest_covers_content_but_not_prompt_identity() -> None:
    base = _request(images=(ImageInput(_image(), "View V1"),), json_schema=RoomChoice.model_json_schema())
    digest = request_digest(base, "gpt-4o")
    assert len(digest) == 64 and digest == request_digest(
        _request(images=(ImageInput(_image(), "View V1"),), json_schema=RoomChoice.model_json_schema()), "gpt-4o"
    )
    changed = [
        request_digest(base, "other-model"),
        request_digest(_request(text="Which room?", images=base.images, json_schema=base.json_schema), "gpt-4o"),
        request_digest(
            _request(system="You are an agent.", images=base.images, json_schema=base.json_schema), "gpt-4o"
        ),
        request_digest(_request(images=(ImageInput(_image(1), "View V1"),), json_schema=base.json_schema), "gpt-4o"),
        request_digest(_request(images=(ImageInput(_image(), "View V2"),), json_schema=base.json_schema), "gpt-4o"),
        request_digest(_request(images=base.images), "gpt-4o"),
        request_digest(_request(images=base.images, json_schema=base.json_schema, temperature=0.7), "gpt-4o"),
        request_digest(_request(images=base.images, json_schema=base.json_schema, seed=1234), "gpt-4o"),
        request_digest(_request(images=base.images, json_schema=base.json_schema, max_output_tokens=32), "gpt-4o"),
        request_digest(
            _request(images=base.images, json_schema=base.json_schema, follow_up_turns=(ChatTurn("user", "more"),)),
            "gpt-4o",
        ),
    ]
    assert digest not in changed and len(set(changed)) == len(changed)
    renamed = _request(prompt_name="other", prompt_hash="fff", images=base.images, json_schema=base.json_schema)
    assert request_digest(renamed, "gpt-4o") == digest


def test_request_digest_rejects_non_json_schema() -> None:
    with pytest.raises(FormatError, match="select_rooms"):
        request_digest(_request(json_schema={"bad": {1, 2}}), "m")


@settings(max_examples=50, deadline=None)
@given(text_a=st.text(max_size=40), text_b=st.text(max_size=40), temperature=st.floats(0, 2))
def test_request_digest_is_a_function_of_content(text_a: str, text_b: str, temperature: float) -> None:
    a = request_digest(_request(text=text_a, temperature=temperature), "m")
    assert a == request_digest(_request(text=text_a, temperature=temperature, prompt_hash="x"), "m")
    assert (a == request_digest(_request(text=text_b, temperature=temperature), "m")) == (text_a == text_b)


# --- accounting ----------------------------------------------------------------------------------


def test_accounting_totals_hand_computed() -> None:
    ledger = Accounting()
    two_images = _request(images=(ImageInput(_image()), ImageInput(_image(1))))
    ledger.add(CallRecord.from_reply(two_images, LLMReply("a", LLMUsage(120, 8), "m", 1.5, attempts=2)))
    ledger.add(
        CallRecord.from_reply(
            _request(prompt_name="answer"), LLMReply("b", LLMUsage(30, 4), "m", 0.0, cached=True, attempts=0)
        )
    )
    ledger.add(CallRecord.from_failure(_request(), "m", 6, 2.25, LLMUnavailable("down")))
    total = ledger.summary()
    assert (total.calls, total.failed_calls, total.cached_calls, total.images) == (3, 1, 1, 2)
    assert (total.input_tokens, total.output_tokens, total.total_tokens, total.attempts) == (150, 12, 162, 8)
    assert total.latency_s == pytest.approx(3.75)
    rooms = ledger.summary("select_rooms")
    assert (rooms.calls, rooms.images, rooms.input_tokens, rooms.failed_calls) == (2, 2, 120, 1)
    assert len(ledger) == 3 and ledger.records[2].error == "LLMUnavailable: down"
    assert ledger.records[0].n_images == 2 and ledger.records[0].prompt_hash == "abc123"


# --- structured replies --------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text",
    [
        '{"rooms": ["R1"], "reason": "kitchen"}',
        'Here you go:\n```json\n{"rooms": ["R1"], "reason": "kitchen"}\n```',
        'I think {this} is it: {"rooms": ["R1"], "reason": "kitchen"} -- done',
        '```\n{"rooms": ["R1"], "reason": "kitchen"}\n```\nAnd also {"rooms": []}',
        'For example {"x": 1}, so:\n```json\n{"rooms": ["R1"], "reason": "kitchen"}\n```',
    ],
)
def test_parse_structured_reply_tolerates_fences_and_prose(text: str) -> None:
    assert parse_structured_reply(text, RoomChoice) == RoomChoice(rooms=["R1"], reason="kitchen")


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("no json here", "no JSON object"),
        ('{"rooms": "R1", "reason": "x"}', "rooms"),
        ('{"rooms": [], "reason": ""}', "reason"),
    ],
)
def test_parse_structured_reply_raises_with_reason(text: str, reason: str) -> None:
    with pytest.raises(LLMReplyError, match=reason):
        parse_structured_reply(text, RoomChoice)


def test_ask_structured_shows_the_error_back_and_succeeds() -> None:
    client = ScriptedClient(["not json {", '{"rooms": ["R2", "R4"], "reason": "beds"}'])
    ledger = Accounting()
    parsed, reply = ask_structured(client, _request(), RoomChoice, max_attempts=3, ledger=ledger)
    assert parsed == RoomChoice(rooms=["R2", "R4"], reason="beds") and reply.text.startswith("{")
    first, second = client.requests
    assert first.json_schema == RoomChoice.model_json_schema() and first.follow_up_turns == ()
    assert second.follow_up_turns[0] == ChatTurn("assistant", "not json {")
    assert second.follow_up_turns[1].role == "user" and "no JSON object" in second.follow_up_turns[1].text
    assert request_digest(first, "m") != request_digest(second, "m")
    assert [r.ok for r in ledger.records] == [False, True]
    assert ledger.records[0].error is not None and "no JSON object" in ledger.records[0].error
    assert ledger.summary().input_tokens == 200


def test_ask_structured_raises_after_max_attempts_with_last_reply() -> None:
    bad = '{"rooms": "R1", "reason": "' + "x" * 2000 + '"}'
    client = ScriptedClient(["nope", "still nope", bad, "unused"])
    with pytest.raises(LLMReplyError) as caught:
        ask_structured(client, _request(), RoomChoice, max_attempts=3)
    message = str(caught.value)
    assert "select_rooms" in message and "3 attempt(s)" in message and "rooms" in message
    assert '{"rooms": "R1"' in message and len(message) < 2000 + 1000 and "x" * 600 not in message
    assert len(client.requests) == 3 and len(client.requests[2].follow_up_turns) == 4


def test_ask_structured_passes_transport_errors_through() -> None:
    ledger = Accounting()
    with pytest.raises(LLMUnavailable):
        ask_structured(ScriptedClient([LLMUnavailable("down")]), _request(), RoomChoice, ledger=ledger)
    assert [(r.ok, r.error) for r in ledger.records] == [(False, "LLMUnavailable: down")]
    with pytest.raises(ConfigError):
        ask_structured(ScriptedClient([]), _request(), RoomChoice, max_attempts=0)
    with pytest.raises(ConfigError):
        ask_structured(ScriptedClient([]), _request(), dict)  # type: ignore[type-var]
    assert issubclass(LLMReplyError, LLMError)


# --- prompt images -------------------------------------------------------------------------------


def test_encode_jpeg_shrinks_to_max_side_keeping_aspect() -> None:
    rgb = np.zeros((600, 1200, 3), np.uint8)
    rgb[:, 600:] = (255, 0, 0)
    encoded = encode_jpeg(rgb, max_side_px=512, quality=90)
    decoded = np.asarray(Image.open(io.BytesIO(encoded.jpeg)))
    assert (encoded.width_px, encoded.height_px) == (512, 256) and decoded.shape == (256, 512, 3)
    assert decoded[128, 400, 0] > 200 and decoded[128, 100, 0] < 50
    assert encode_jpeg(rgb, max_side_px=512, quality=90).jpeg == encoded.jpeg
    small = encode_jpeg(np.zeros((30, 20, 3), np.uint8), max_side_px=512)
    assert (small.width_px, small.height_px) == (20, 30)
    full = encode_jpeg(rgb, max_side_px=None)
    assert (full.width_px, full.height_px) == (1200, 600)
    assert len(encode_jpeg(rgb, 512, quality=10).jpeg) < len(
        encode_jpeg(np.random.default_rng(0).integers(0, 255, rgb.shape, np.uint8), 512, 95).jpeg
    )


def test_encode_jpeg_rejects_bad_settings_and_arrays() -> None:
    with pytest.raises(ConfigError):
        encode_jpeg(_image(), quality=0)
    with pytest.raises(ConfigError):
        encode_jpeg(_image(), max_side_px=0)
    with pytest.raises(FormatError):
        check_rgb_image(np.zeros((0, 4, 3), np.uint8))
    with pytest.raises(FormatError, match="numpy"):
        check_rgb_image([[0, 0, 0]])


def test_image_digest_depends_on_pixels_and_shape() -> None:
    a = _image(0, (4, 6))
    b = a.copy()
    b[3, 5, 2] = 1
    assert image_digest(a) == image_digest(a.copy()) == ImageInput(a).digest
    assert image_digest(a) != image_digest(b)
    assert image_digest(a) != image_digest(_image(0, (6, 4)))
    assert image_digest(np.asfortranarray(a)) == image_digest(a)
