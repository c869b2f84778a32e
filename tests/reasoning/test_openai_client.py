"""The OpenAI-compatible client against a local scripted chat-completions server."""

from __future__ import annotations

import base64
import io
import json
import sys
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from chat_server import ChatServer, RawBody, Reply, Stall, Status
from PIL import Image
from pydantic import BaseModel

from obsgraph.core import config_from_dict, config_to_dict
from obsgraph.core.errors import BackendUnavailable, ConfigError, LLMError, LLMReplyError, LLMUnavailable
from obsgraph.reasoning.llm import Accounting, ImageInput, LLMRequest, ask_structured
from obsgraph.reasoning.openai_client import OpenAICompatibleClient, OpenAIConfig

API_KEY = "sk-test-0123456789-secret"


class Answer(BaseModel):
    answer: str
    confidence: float


@pytest.fixture
def server() -> Iterator[ChatServer]:
    pytest.importorskip("openai")
    with ChatServer() as chat_server:
        yield chat_server


def _client(
    server: ChatServer, ledger: Accounting | None = None, sleeps: list[float] | None = None, **config: Any
) -> OpenAICompatibleClient:
    settings: dict[str, Any] = {
        "model": "test-vlm",
        "base_url": server.base_url,
        "timeout_s": 5.0,
        "backoff_jitter": 0.0,
    }
    settings.update(config)
    sink = sleeps if sleeps is not None else []
    return OpenAICompatibleClient(OpenAIConfig(**settings), api_key=API_KEY, ledger=ledger, sleep=sink.append)


def _request(**changes: Any) -> LLMRequest:
    values: dict[str, Any] = {
        "prompt_name": "answer_question",
        "prompt_hash": "9f86d081",
        "text": "What is on the table?",
    }
    values.update(changes)
    return LLMRequest(**values)


def _decode_data_url(url: str) -> np.ndarray:
    prefix = "data:image/jpeg;base64,"
    assert url.startswith(prefix)
    image = Image.open(io.BytesIO(base64.b64decode(url[len(prefix) :])))
    assert image.format == "JPEG"
    return np.asarray(image)


def test_good_reply_sends_images_schema_and_is_accounted(server: ChatServer) -> None:
    server.enqueue(Reply('{"answer": "a mug", "confidence": 0.9}', prompt_tokens=321, completion_tokens=12))
    ledger = Accounting()
    client = _client(server, ledger, image_max_side_px=128, image_detail="high", jpeg_quality=80)
    wide = np.zeros((200, 400, 3), np.uint8)
    wide[:, :200] = 255
    request = _request(
        system="You are an agent in a house.",
        images=(ImageInput(wide, "View V3"), ImageInput(np.full((50, 60, 3), 90, np.uint8))),
        json_schema=Answer.model_json_schema(),
        max_output_tokens=64,
        seed=1234,
    )
    reply = client.complete(request)

    assert reply.text == '{"answer": "a mug", "confidence": 0.9}' and reply.model == "served-model"
    assert (reply.usage.input_tokens, reply.usage.output_tokens, reply.usage.reported) == (321, 12, True)
    assert reply.attempts == 1 and not reply.cached and reply.latency_s > 0
    (received,) = server.received
    assert received.path == "/v1/chat/completions"
    assert received.headers["authorization"] == f"Bearer {API_KEY}"
    body = received.body
    assert (
        body["model"] == "test-vlm" and body["temperature"] == 0 and body["max_tokens"] == 64 and body["seed"] == 1234
    )
    assert body["response_format"] == {
        "type": "json_schema",
        "json_schema": {"name": "Answer", "schema": Answer.model_json_schema(), "strict": False},
    }
    system, user = body["messages"]
    assert system == {"role": "system", "content": "You are an agent in a house."}
    parts = user["content"]
    assert user["role"] == "user" and [p["type"] for p in parts] == ["text", "text", "image_url", "image_url"]
    assert parts[0]["text"] == "What is on the table?" and parts[1]["text"] == "View V3"
    assert {p["image_url"]["detail"] for p in parts[2:]} == {"high"}
    first = _decode_data_url(parts[2]["image_url"]["url"])
    second = _decode_data_url(parts[3]["image_url"]["url"])
    assert first.shape == (64, 128, 3) and first[32, 10, 0] > 200 and first[32, 118, 0] < 50
    assert second.shape == (50, 60, 3)

    (record,) = ledger.records
    assert (record.prompt_name, record.prompt_hash, record.n_images) == ("answer_question", "9f86d081", 2)
    assert (record.input_tokens, record.output_tokens, record.attempts, record.ok, record.cached) == (
        321,
        12,
        1,
        True,
        False,
    )
    assert record.latency_s == reply.latency_s > 0
    assert API_KEY not in repr(client) and "test-vlm" in repr(client)
    assert API_KEY not in repr(ledger.records) and API_KEY not in repr(client.config)
    assert API_KEY not in json.dumps(config_to_dict(client.config))


def test_text_only_request_and_response_format_modes(server: ChatServer) -> None:
    schema = Answer.model_json_schema()
    server.enqueue(Reply("plain"), Reply("{}"), Reply("{}"), Reply("{}"))
    _client(server).complete(_request())
    _client(server, response_format="json_object").complete(_request(json_schema=schema))
    _client(server, response_format="none").complete(_request(json_schema=schema))
    _client(server, max_tokens_field="max_completion_tokens").complete(_request(max_output_tokens=99, temperature=0.7))
    plain, json_object, none, completion_tokens = (r.body for r in server.received)
    assert (
        plain["messages"] == [{"role": "user", "content": "What is on the table?"}] and "response_format" not in plain
    )
    assert "seed" not in plain
    assert json_object["response_format"] == {"type": "json_object"}
    for body in (json_object, none):
        text = body["messages"][0]["content"]
        assert text.startswith("What is on the table?") and json.dumps(schema) in text
    assert "response_format" not in none
    assert completion_tokens["max_completion_tokens"] == 99 and "max_tokens" not in completion_tokens
    assert completion_tokens["temperature"] == 0.7


def test_missing_usage_is_marked_not_estimated(server: ChatServer) -> None:
    server.enqueue(Reply("hello", include_usage=False))
    ledger = Accounting()
    reply = _client(server, ledger).complete(_request())
    assert (reply.usage.input_tokens, reply.usage.output_tokens, reply.usage.reported) == (0, 0, False)
    assert ledger.records[0].usage_reported is False


def test_429_honours_retry_after_then_succeeds(server: ChatServer) -> None:
    server.enqueue(Status(429, "slow down", retry_after="3"), Status(429, "slow down", retry_after="100"), Reply("ok"))
    sleeps: list[float] = []
    ledger = Accounting()
    reply = _client(server, ledger, sleeps, backoff_max_s=20.0).complete(_request())
    assert reply.text == "ok" and reply.attempts == 3 and len(server.received) == 3
    assert sleeps == [3.0, 20.0]
    assert (ledger.records[0].attempts, ledger.records[0].ok) == (3, True)


def test_500_twice_then_success_backs_off_exponentially(server: ChatServer) -> None:
    server.enqueue(Status(500), Status(503), Reply("ok"))
    sleeps: list[float] = []
    reply = _client(server, sleeps=sleeps, backoff_initial_s=0.5).complete(_request())
    assert reply.text == "ok" and reply.attempts == 3
    assert sleeps == [0.5, 1.0]


def test_500_forever_raises_unavailable_after_all_retries(server: ChatServer) -> None:
    server.default = Status(500, "overloaded")
    sleeps: list[float] = []
    ledger = Accounting()
    client = _client(server, ledger, sleeps, max_retries=4, backoff_initial_s=1.0, backoff_max_s=4.0)
    with pytest.raises(LLMUnavailable, match=r"5 attempt\(s\).*HTTP 500: overloaded") as caught:
        client.complete(_request(images=(ImageInput(np.zeros((8, 8, 3), np.uint8)),)))
    assert "answer_question" in str(caught.value) and API_KEY not in str(caught.value)
    assert len(server.received) == 5 and sleeps == [1.0, 2.0, 4.0, 4.0]
    (record,) = ledger.records
    assert (record.ok, record.attempts, record.n_images, record.input_tokens) == (False, 5, 1, 0)
    assert record.error is not None and record.error.startswith("LLMUnavailable") and record.latency_s > 0


def test_jitter_is_seeded_and_bounded(server: ChatServer) -> None:
    server.default = Status(502)
    runs = []
    for seed in (7, 7, 8):
        sleeps: list[float] = []
        client = _client(server, sleeps=sleeps, max_retries=3, backoff_jitter=0.5, seed=seed)
        with pytest.raises(LLMUnavailable):
            client.complete(_request())
        runs.append(sleeps)
    assert runs[0] == runs[1] != runs[2]
    for sleeps in runs:
        for k, delay in enumerate(sleeps):
            assert 0.5 * 2.0**k <= delay <= 2.0**k


def test_stalled_connection_times_out_and_is_retried(server: ChatServer) -> None:
    server.default = Stall(30.0)
    sleeps: list[float] = []
    ledger = Accounting()
    with pytest.raises(LLMUnavailable, match=r"2 attempt\(s\).*timed out after 0.5 s"):
        _client(server, ledger, sleeps, timeout_s=0.5, max_retries=1).complete(_request())
    assert len(server.received) == 2 and sleeps == [1.0]
    assert ledger.records[0].latency_s >= 1.0 and not ledger.records[0].ok


def test_unreachable_server_raises_unavailable() -> None:
    pytest.importorskip("openai")
    with ChatServer() as closed:
        base_url = closed.base_url
    sleeps: list[float] = []
    client = OpenAICompatibleClient(
        OpenAIConfig(model="m", base_url=base_url, max_retries=1), api_key=API_KEY, sleep=sleeps.append
    )
    with pytest.raises(LLMUnavailable, match="connection failed"):
        client.complete(_request())
    assert len(sleeps) == 1


def test_401_is_not_retried_and_names_the_server_message(server: ChatServer) -> None:
    server.enqueue(Status(401, f"Incorrect API key provided: {API_KEY}"), Reply("never"))
    sleeps: list[float] = []
    ledger = Accounting()
    with pytest.raises(LLMError, match=r"HTTP 401.*Incorrect API key provided") as caught:
        _client(server, ledger, sleeps).complete(_request())
    assert not isinstance(caught.value, LLMUnavailable) and API_KEY not in str(caught.value)
    assert len(server.received) == 1 and sleeps == []
    assert ledger.records[0].attempts == 1 and API_KEY not in (ledger.records[0].error or "")


def test_malformed_http_body_raises_llm_error(server: ChatServer) -> None:
    server.enqueue(RawBody(b"<html>proxy error</html>"), RawBody(b'{"object": "chat.completion", "choices": []}'))
    client = _client(server)
    with pytest.raises(LLMError, match="not a chat completion"):
        client.complete(_request())
    with pytest.raises(LLMError, match="no choices"):
        client.complete(_request())


def test_ask_structured_over_http_retries_malformed_json(server: ChatServer) -> None:
    server.enqueue(Reply('{"answer": "a mug", "confidence": '), Reply('Sure: {"answer": "a mug", "confidence": 0.8}'))
    parsed, reply = ask_structured(_client(server), _request(), Answer)
    assert parsed == Answer(answer="a mug", confidence=0.8) and reply.attempts == 1
    retry = server.received[1].body["messages"]
    assert [m["role"] for m in retry] == ["user", "assistant", "user"]
    assert retry[1]["content"] == '{"answer": "a mug", "confidence": ' and "JSON" in retry[2]["content"]

    server.default = Reply("I cannot answer that.")
    with pytest.raises(LLMReplyError, match="I cannot answer that"):
        ask_structured(_client(server), _request(), Answer, max_attempts=2)
    assert len(server.received) == 4


def test_api_key_from_environment_and_placeholder(server: ChatServer, monkeypatch: pytest.MonkeyPatch) -> None:
    server.default = Reply("ok")
    monkeypatch.setenv("OBSGRAPH_TEST_KEY", "sk-from-env")
    client = OpenAICompatibleClient(OpenAIConfig(model="m", base_url=server.base_url, api_key_env="OBSGRAPH_TEST_KEY"))
    monkeypatch.setenv("OBSGRAPH_TEST_KEY", "sk-changed-later")
    client.complete(_request())
    monkeypatch.delenv("OBSGRAPH_TEST_KEY")
    OpenAICompatibleClient(OpenAIConfig(model="m", base_url=server.base_url, api_key_env="OBSGRAPH_TEST_KEY")).complete(
        _request()
    )
    assert [r.headers["authorization"] for r in server.received] == ["Bearer sk-from-env", "Bearer EMPTY"]


def test_openai_server_needs_a_key(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("openai")
    monkeypatch.delenv("OBSGRAPH_TEST_KEY", raising=False)
    with pytest.raises(ConfigError, match="OBSGRAPH_TEST_KEY"):
        OpenAICompatibleClient(OpenAIConfig(api_key_env="OBSGRAPH_TEST_KEY"))
    assert OpenAICompatibleClient(OpenAIConfig(), api_key=API_KEY).model == "gpt-4o"


def test_missing_openai_package_raises_backend_unavailable(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "openai", None)
    with pytest.raises(BackendUnavailable, match=r"obsgraph\[openai\]"):
        OpenAICompatibleClient(OpenAIConfig(), api_key=API_KEY)


def test_config_is_strict() -> None:
    config = config_from_dict(
        OpenAIConfig, {"model": "qwen2.5vl", "base_url": "http://localhost:11434/v1", "image_detail": "low"}
    )
    assert config.resolved_base_url == "http://localhost:11434/v1" and not config.is_openai_server
    assert OpenAIConfig().is_openai_server and config_from_dict(OpenAIConfig, config_to_dict(config)) == config
    for bad in (
        {"api_key": "sk-x"},
        {"image_detail": "medium"},
        {"response_format": "xml"},
        {"timeout_s": 0},
        {"max_retries": -1},
        {"backoff_initial_s": 5.0, "backoff_max_s": 1.0},
        {"backoff_jitter": 1.5},
        {"jpeg_quality": 100},
        {"image_max_side_px": 0},
        {"base_url": "localhost:8000"},
        {"model": ""},
    ):
        with pytest.raises(ConfigError):
            config_from_dict(OpenAIConfig, bad)


def test_credentials_never_reach_messages_or_records() -> None:
    """A base URL with credentials was printed in errors; the recorded reasoner ignored the server."""
    from obsgraph.reasoning.openai_client import redacted_url

    assert redacted_url("https://me:secret@llm.example/v1?key=abc") == "https://***@llm.example/v1?***"
    assert redacted_url("http://localhost:8000/v1") == "http://localhost:8000/v1"
    config = OpenAIConfig(model="m", base_url="https://me:secret@llm.example/v1")
    assert "secret" not in config.display_base_url
    with pytest.raises(ConfigError) as caught:
        OpenAIConfig(model="m", base_url="ftp://me:secret@llm.example")
    assert "secret" not in str(caught.value)


def test_the_recorded_backend_names_model_server_and_prompts() -> None:
    from obsgraph.bench.reasoners import backend_identity
    from obsgraph.reasoning.reasoner import LLMReasoner

    class Client:
        model = "m"

        def complete(self, request):  # pragma: no cover - never called
            raise AssertionError

    reasoner = LLMReasoner(Client())
    here = backend_identity(OpenAIConfig(model="m", base_url="http://localhost:8000/v1"), reasoner)
    there = backend_identity(OpenAIConfig(model="m", base_url="http://other:8000/v1"), reasoner)
    assert here.startswith("openai:m@http://localhost:8000/v1 prompts:") and here != there
