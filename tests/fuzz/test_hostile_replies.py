"""Fuzzing the structured-reply parser with what a model or a hostile server may send: 1,000
generated replies, JSON-like and not, against a reply schema; every outcome is a validated
reply or a typed :class:`~obsgraph.core.errors.LLMReplyError`, never another exception, and a
re-ask stays bounded."""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel

from obsgraph.core.errors import LLMReplyError
from obsgraph.reasoning.llm import REPLY_CHARS_IN_REASK, LLMReply, LLMRequest, LLMUsage, ask_structured


class Choice(BaseModel):
    option_id: str
    reason: str = ""
    confidence: float = 0.5


@dataclass
class Scripted:
    """A client that answers every attempt with the same text, recording the requests."""

    text: str
    model: str = "scripted"
    requests: list[LLMRequest] = field(default_factory=list)

    def complete(self, request: LLMRequest) -> LLMReply:
        self.requests.append(request)
        return LLMReply(text=self.text, usage=LLMUsage(1, 1), model=self.model, latency_s=0.0)


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=40),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=12), children, max_size=4),
    max_leaves=10,
)
REPLIES = st.one_of(
    st.text(max_size=400),
    JSON_VALUES.map(json.dumps),
    st.fixed_dictionaries({"option_id": JSON_VALUES, "reason": JSON_VALUES}).map(json.dumps),
    st.tuples(st.text(max_size=40), JSON_VALUES.map(json.dumps), st.text(max_size=40)).map("".join),
    st.integers(1, 3000).map(lambda depth: "[" * depth + "]" * depth),
    st.integers(1, 50_000).map(lambda n: '{"option_id": "F1", "reason": "' + "x" * n + '"}'),
)


@pytest.mark.slow
@settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(REPLIES)
def test_any_reply_is_a_validated_choice_or_a_typed_error(text: str) -> None:
    client = Scripted(text)
    request = LLMRequest(prompt_name="choose", prompt_hash="abc", text="Which option?")
    try:
        parsed, _ = ask_structured(client, request, Choice, max_attempts=2)
    except LLMReplyError:
        assert len(client.requests) == 2
        assert len(client.requests[1].follow_up_turns[0].text) < REPLY_CHARS_IN_REASK + 200  # a bounded re-ask
    else:
        assert isinstance(parsed, Choice) and len(parsed.reason) <= 2_001
