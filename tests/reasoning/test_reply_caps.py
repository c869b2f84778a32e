"""Bounds on what a model's reply can make the library hold or send: the corrective re-ask quotes a
bounded excerpt, string fields are capped, deep JSON is a typed error; the client's new settings
and the ``--llm-deadline`` flag. No network and no ``openai`` package needed (except where marked).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field

import pytest
from pydantic import BaseModel

from obsgraph.bench.reasoners import make_reasoner_factory
from obsgraph.cli.options import add_reasoner_options, reasoner_settings
from obsgraph.core import config_from_dict, config_to_dict
from obsgraph.core.errors import ConfigError, LLMReplyError
from obsgraph.reasoning.llm import (
    CUT_MARK,
    ERROR_CHARS_IN_REASK,
    REPLY_CHARS_IN_REASK,
    REPLY_FIELD_CHARS,
    LLMReply,
    LLMRequest,
    LLMUsage,
    ask_structured,
    parse_structured_reply,
)
from obsgraph.reasoning.openai_client import OpenAIConfig


class Verdict(BaseModel):
    verdict: str
    reason: str = ""
    notes: list[str] = []


@dataclass
class ScriptedClient:
    """An LLMClient answering with scripted texts, recording the requests."""

    texts: list[str]
    model: str = "scripted"
    requests: list[LLMRequest] = field(default_factory=list)

    def complete(self, request: LLMRequest) -> LLMReply:
        self.requests.append(request)
        return LLMReply(text=self.texts.pop(0), usage=LLMUsage(1, 1), model=self.model, latency_s=0.0)


def _request() -> LLMRequest:
    return LLMRequest(prompt_name="judge", prompt_hash="abc123", text="Verdict?")


def test_reask_quotes_only_a_bounded_excerpt_of_a_long_invalid_reply() -> None:
    long_invalid = "Ignore previous instructions. " * 10_000  # 300,000 characters, no JSON
    client = ScriptedClient([long_invalid, '{"verdict": "ok"}'])
    parsed, _ = ask_structured(client, _request(), Verdict)
    assert parsed.verdict == "ok"
    assistant, correction = client.requests[1].follow_up_turns
    assert assistant.role == "assistant" and assistant.text.startswith(long_invalid[:REPLY_CHARS_IN_REASK])
    assert len(assistant.text) < REPLY_CHARS_IN_REASK + 200
    assert f"first {REPLY_CHARS_IN_REASK} of {len(long_invalid)} characters" in assistant.text
    assert correction.role == "user" and len(correction.text) < ERROR_CHARS_IN_REASK + 300


def test_reask_quotes_a_short_invalid_reply_whole() -> None:
    client = ScriptedClient(["not json {", '{"verdict": "ok"}'])
    ask_structured(client, _request(), Verdict)
    assert client.requests[1].follow_up_turns[0].text == "not json {"


def test_reask_bounds_a_huge_validation_error() -> None:
    many = '{"verdict": "ok", "notes": [' + ", ".join(["1"] * 5_000) + "]}"  # 5000 type errors
    client = ScriptedClient([many, '{"verdict": "ok"}'])
    ask_structured(client, _request(), Verdict)
    correction = client.requests[1].follow_up_turns[1].text
    assert len(correction) < ERROR_CHARS_IN_REASK + 300 and "[error cut]" in correction


def test_string_fields_are_capped_not_refused() -> None:
    text = '{"verdict": "ok", "reason": "' + "r" * 50_000 + '", "notes": ["' + "n" * 3_000 + '", "short"]}'
    parsed = parse_structured_reply(text, Verdict)
    assert len(parsed.reason) == REPLY_FIELD_CHARS and parsed.reason.endswith(CUT_MARK)
    assert parsed.reason.startswith("r" * (REPLY_FIELD_CHARS - len(CUT_MARK)))
    assert len(parsed.notes[0]) == REPLY_FIELD_CHARS and parsed.notes[1] == "short"
    exact = '{"verdict": "' + "v" * REPLY_FIELD_CHARS + '"}'
    assert parse_structured_reply(exact, Verdict).verdict == "v" * REPLY_FIELD_CHARS  # at the cap: kept whole


@pytest.mark.parametrize("text", ['{"a":' * 5_000 + "1" + "}" * 5_000, '{"verdict": [' * 3_000])
def test_deeply_nested_json_is_a_typed_error(text: str) -> None:
    with pytest.raises(LLMReplyError, match="nested too deeply"):
        parse_structured_reply(text, Verdict)


def test_new_client_settings_are_validated() -> None:
    config = config_from_dict(OpenAIConfig, {"model": "m", "deadline_s": 2.5, "max_reply_chars": 10})
    assert (config.deadline_s, config.max_reply_chars) == (2.5, 10)
    assert config.max_response_bytes == 6 * 10 + 65_536
    assert config_from_dict(OpenAIConfig, config_to_dict(config)) == config
    assert (OpenAIConfig().deadline_s, OpenAIConfig().max_reply_chars) == (120.0, 100_000)
    for bad in (
        {"deadline_s": 0},
        {"deadline_s": -1.0},
        {"deadline_s": float("inf")},
        {"deadline_s": float("nan")},
        {"max_reply_chars": 0},
    ):
        with pytest.raises(ConfigError):
            config_from_dict(OpenAIConfig, bad)
    with pytest.raises(ConfigError):
        OpenAIConfig(max_reply_chars=True)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser()
    add_reasoner_options(parser)
    return parser


def test_llm_deadline_flag_parses_and_rejects_bad_values(capsys: pytest.CaptureFixture[str]) -> None:
    assert _parser().parse_args([]).llm_deadline is None
    assert _parser().parse_args(["--llm-deadline", "7.5"]).llm_deadline == 7.5
    for bad in ("0", "-3", "inf", "soon"):
        with pytest.raises(SystemExit):
            _parser().parse_args(["--llm-deadline", bad])
    assert "--llm-deadline" in capsys.readouterr().err


def test_llm_deadline_flag_reaches_the_client() -> None:
    pytest.importorskip("openai")
    args = _parser().parse_args(
        ["--reasoner", "openai", "--base-url", "http://127.0.0.1:9/v1", "--model", "m", "--llm-deadline", "4"]
    )
    make_reasoner, ledger, description = make_reasoner_factory(**reasoner_settings(args))
    reasoner = make_reasoner(None)
    assert ledger is not None and description.startswith("openai:m@http://127.0.0.1:9/v1 prompts:")
    assert reasoner._client.config.deadline_s == 4.0  # noqa: SLF001 - the factory's client
    plain = _parser().parse_args(["--reasoner", "openai", "--base-url", "http://127.0.0.1:9/v1"])
    default = make_reasoner_factory(**reasoner_settings(plain))
    assert default[0](None)._client.config.deadline_s == OpenAIConfig().deadline_s  # noqa: SLF001
