"""The content-addressed disk cache, transcript recording and replay."""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from chat_server import ChatServer, Reply, Status

from obsgraph.core.errors import ConfigError, FormatError, LLMError, LLMUnavailable
from obsgraph.reasoning.cache import CachedClient, RecordingClient, ReplayClient, read_transcript
from obsgraph.reasoning.llm import Accounting, ImageInput, LLMReply, LLMRequest, LLMUsage, request_digest

API_KEY = "sk-cache-test-secret-42"


@dataclass
class CountingClient:
    """An LLMClient that answers ``"reply <n>: <text>"`` and counts its calls."""

    model: str = "counting"
    fail_with: Exception | None = None
    calls: list[LLMRequest] = field(default_factory=list)

    def complete(self, request: LLMRequest) -> LLMReply:
        self.calls.append(request)
        if self.fail_with is not None:
            raise self.fail_with
        return LLMReply(f"reply {len(self.calls)}: {request.text}", LLMUsage(40 + len(self.calls), 5), "served", 0.25)


@pytest.fixture
def server() -> Iterator[ChatServer]:
    pytest.importorskip("openai")
    with ChatServer() as chat_server:
        yield chat_server


def _request(text: str = "Is the stove on?", prompt_name: str = "answer_question", **changes: Any) -> LLMRequest:
    return LLMRequest(prompt_name=prompt_name, prompt_hash="c0ffee", text=text, **changes)


def _image(value: int) -> ImageInput:
    return ImageInput(np.full((6, 8, 3), value, np.uint8), "View V1")


def test_second_identical_call_is_a_hit_without_http(server: ChatServer, tmp_path: Path) -> None:
    from obsgraph.reasoning.openai_client import OpenAICompatibleClient, OpenAIConfig

    server.enqueue(Reply("the stove is off", prompt_tokens=250, completion_tokens=6), Reply("second"))
    ledger = Accounting()
    http = OpenAICompatibleClient(OpenAIConfig(model="vlm", base_url=server.base_url), api_key=API_KEY, ledger=ledger)
    cached = CachedClient(http, tmp_path / "cache", ledger=ledger)
    request = _request(images=(_image(10),))
    assert not cached.has_cached(request)
    first = cached.complete(request)
    second = cached.complete(_request(images=(_image(10),)))
    assert len(server.received) == 1 and cached.has_cached(request)
    assert (first.text, first.cached) == ("the stove is off", False)
    assert (second.text, second.cached, second.latency_s, second.attempts) == ("the stove is off", True, 0.0, 0)
    assert (second.usage.input_tokens, second.usage.output_tokens, second.model) == (250, 6, "served-model")
    assert [(r.cached, r.attempts, r.input_tokens, r.n_images) for r in ledger.records] == [
        (False, 1, 250, 1),
        (True, 0, 250, 1),
    ]
    assert ledger.summary().cached_calls == 1

    files = [p for p in (tmp_path / "cache").rglob("*") if p.is_file()]
    digest = request_digest(request, "vlm")
    assert files == [tmp_path / "cache" / digest[:2] / f"{digest}.json"] == [cached.get_cache_path(request)]
    stored = json.loads(files[0].read_text())
    assert (
        stored["text"] == "the stove is off" and stored["digest"] == digest and stored["format"] == "obsgraph-llm-cache"
    )
    assert API_KEY not in files[0].read_text() and API_KEY not in repr(cached)


def test_changed_requests_miss_and_failures_are_not_cached(tmp_path: Path) -> None:
    inner = CountingClient()
    cached = CachedClient(inner, tmp_path)
    cached.complete(_request(images=(_image(1),)))
    cached.complete(_request(images=(_image(2),)))
    cached.complete(_request(images=(_image(1),), temperature=0.5))
    cached.complete(_request(images=(_image(1),)))
    assert len(inner.calls) == 3
    assert CachedClient(CountingClient(model="other"), tmp_path).has_cached(_request(images=(_image(1),))) is False

    failing = CachedClient(CountingClient(fail_with=LLMUnavailable("down")), tmp_path / "failing")
    with pytest.raises(LLMUnavailable):
        failing.complete(_request())
    assert not (tmp_path / "failing").exists() or not any((tmp_path / "failing").rglob("*.json"))
    assert not list(tmp_path.rglob("*.tmp"))


def test_corrupt_cache_entry_raises_format_error(tmp_path: Path) -> None:
    cached = CachedClient(CountingClient(), tmp_path)
    request = _request()
    cached.complete(request)
    path = cached.get_cache_path(request)
    path.write_text('{"format": "obsgraph-llm-cache", "version": 1}')
    with pytest.raises(FormatError, match=str(path.name)):
        cached.complete(request)
    other = _request("other question")
    cached.complete(other)
    entry = json.loads(cached.get_cache_path(other).read_text())
    path.write_text(json.dumps(entry))
    with pytest.raises(FormatError, match="holds the entry of digest"):
        cached.complete(request)


def test_record_then_replay_without_network(server: ChatServer, tmp_path: Path) -> None:
    from obsgraph.reasoning.openai_client import OpenAICompatibleClient, OpenAIConfig

    server.enqueue(
        Reply("R2", prompt_tokens=90, completion_tokens=2), Reply("yes", prompt_tokens=300, completion_tokens=1)
    )
    transcript = tmp_path / "run" / "transcript.jsonl"
    http = OpenAICompatibleClient(OpenAIConfig(model="vlm", base_url=server.base_url), api_key=API_KEY)
    recorder = RecordingClient(http, transcript)
    select = _request("Which room?", prompt_name="select_rooms")
    answer = _request(images=(_image(3),))
    live = [recorder.complete(select).text, recorder.complete(answer).text]
    assert live == ["R2", "yes"] and len(server.received) == 2
    assert API_KEY not in transcript.read_text()
    entries = read_transcript(transcript)
    assert [(e.prompt_name, e.prompt_hash, e.client_model, e.input_tokens) for e in entries] == [
        ("select_rooms", "c0ffee", "vlm", 90),
        ("answer_question", "c0ffee", "vlm", 300),
    ]

    server.default = Status(500)
    ledger = Accounting()
    replay = ReplayClient(transcript, ledger=ledger)
    assert replay.model == "vlm" and replay.has_reply(answer)
    replies = [
        replay.complete(_request(images=(_image(3),))),
        replay.complete(_request("Which room?", prompt_name="select_rooms")),
    ]
    assert [r.text for r in replies] == ["yes", "R2"] and all(r.cached and r.attempts == 0 for r in replies)
    assert len(server.received) == 2
    assert [(r.prompt_name, r.cached, r.input_tokens, r.n_images) for r in ledger.records] == [
        ("answer_question", True, 300, 1),
        ("select_rooms", True, 90, 0),
    ]
    with pytest.raises(LLMError, match=r"'answer_question'.*strict"):
        replay.complete(_request(images=(_image(4),)))


def test_non_strict_replay_falls_back_to_prompt_order(tmp_path: Path) -> None:
    transcript = tmp_path / "t.jsonl"
    recorder = RecordingClient(CountingClient(), transcript)
    for text in ("first", "second", "first"):
        recorder.complete(_request(text))
    recorder.complete(_request("rooms?", prompt_name="select_rooms"))

    strict = ReplayClient(transcript)
    assert [strict.complete(_request("first")).text for _ in range(3)] == [
        "reply 1: first",
        "reply 3: first",
        "reply 3: first",
    ]

    loose = ReplayClient(transcript, strict=False)
    assert loose.complete(_request("second")).text == "reply 2: second"
    assert loose.complete(_request("a changed question")).text == "reply 1: first"
    assert loose.complete(_request("another change")).text == "reply 3: first"
    with pytest.raises(LLMError, match=r"'answer_question'.*non-strict"):
        loose.complete(_request("one too many"))
    assert loose.complete(_request("changed rooms?", prompt_name="select_rooms")).text == "reply 4: rooms?"
    with pytest.raises(LLMError, match="'describe'"):
        loose.complete(_request(prompt_name="describe"))


def test_replay_model_selection_and_bad_transcripts(tmp_path: Path) -> None:
    transcript = tmp_path / "t.jsonl"
    RecordingClient(CountingClient(model="a"), transcript).complete(_request())
    RecordingClient(CountingClient(model="b"), transcript).complete(_request())
    with pytest.raises(ConfigError, match="'a', 'b'"):
        ReplayClient(transcript)
    assert ReplayClient(transcript, model="b").complete(_request()).model == "served"
    with pytest.raises(LLMError):
        ReplayClient(transcript, model="c").complete(_request())

    with pytest.raises(FormatError, match="no LLM transcript"):
        ReplayClient(tmp_path / "missing.jsonl")
    broken = tmp_path / "broken.jsonl"
    broken.write_text(transcript.read_text().splitlines()[0] + '\n\n{"digest": 1}\n')
    with pytest.raises(FormatError, match=r"broken.jsonl:3"):
        read_transcript(broken)
