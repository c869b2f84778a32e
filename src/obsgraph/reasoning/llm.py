"""Language-model access: the :class:`LLMClient` protocol, its request/reply records, accounting
and schema-validated structured replies (DESIGN §1.7, §7).

A reasoner renders a prompt file into an :class:`LLMRequest` (recording the prompt's name and
content hash), sends it through any :class:`LLMClient` (the OpenAI-compatible client, a cache, a
replay of a recorded transcript) and gets an :class:`LLMReply`. Every call a client makes can be
written to an :class:`Accounting` ledger as a :class:`CallRecord`.

Structured replies go through :func:`ask_structured`: the request carries the pydantic model's
JSON schema, the reply's first JSON object is validated against the model, and an invalid reply is
shown back to the model with the validation error so that it can correct itself. Replies are
data, never instructions: the re-ask quotes at most :data:`REPLY_CHARS_IN_REASK` characters of an
invalid reply, and every string value of a reply's JSON object is cut to
:data:`REPLY_FIELD_CHARS` characters before validation, so that a free-text field such as
``reason`` stays bounded whatever the model sends.

>>> from pydantic import BaseModel
>>> class Choice(BaseModel):
...     room: str
>>> parse_structured_reply('Sure! ```json\\n{"room": "R3"}\\n```', Choice)
Choice(room='R3')
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
import threading
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol, TypeVar, runtime_checkable

import numpy as np
import pydantic
from numpy.typing import NDArray

from obsgraph.core.errors import ConfigError, FormatError, LLMError, LLMReplyError
from obsgraph.reasoning.images import check_rgb_image, image_digest

__all__ = [
    "Accounting",
    "AccountingSummary",
    "CallRecord",
    "ChatTurn",
    "ImageInput",
    "LLMClient",
    "LLMReply",
    "LLMRequest",
    "LLMUsage",
    "ask_structured",
    "parse_structured_reply",
    "request_digest",
]

#: How many characters of a reply an error message quotes.
REPLY_CHARS_IN_ERRORS = 500

#: How many characters of an invalid reply the corrective re-ask of :func:`ask_structured` quotes
#: (a longer reply is cut, with a note saying so).
REPLY_CHARS_IN_REASK = 2_000

#: How many characters of a validation error the corrective re-ask quotes.
ERROR_CHARS_IN_REASK = 2_000

#: The longest string value (e.g. a ``reason``) a parsed reply keeps; longer ones are cut and end
#: with :data:`CUT_MARK`.
REPLY_FIELD_CHARS = 2_000

#: The mark that ends a string cut to :data:`REPLY_FIELD_CHARS`.
CUT_MARK = "…"

SchemaT = TypeVar("SchemaT", bound=pydantic.BaseModel)


@dataclass(frozen=True, slots=True)
class ChatTurn:
    """One message after the first user message of a request (a multi-turn exchange).

    Attributes:
        role: ``"assistant"`` for an earlier model reply, ``"user"`` for a follow-up message.
        text: the message text.
    """

    role: Literal["assistant", "user"]
    text: str

    def __post_init__(self) -> None:
        if self.role not in ("assistant", "user"):
            raise FormatError(f"chat turn role must be 'assistant' or 'user', got {self.role!r}")


@dataclass(frozen=True, slots=True, eq=False)
class ImageInput:
    """One image attached to a request.

    Attributes:
        rgb: ``(H, W, 3)`` uint8 RGB image at any size (clients resize before sending).
        caption: optional text sent right before the image (e.g. ``"View V12"``), so that the prompt
            can refer to it.
        digest: SHA-256 of the image's shape and pixels (computed; its content address).
    """

    rgb: NDArray[np.uint8]
    caption: str | None = None
    digest: str = field(init=False, repr=False)

    def __post_init__(self) -> None:
        check_rgb_image(self.rgb, "ImageInput.rgb")
        object.__setattr__(self, "digest", image_digest(self.rgb))


@dataclass(frozen=True, slots=True, eq=False)
class LLMRequest:
    """One language-model call: a system message, a user message with images, optional follow-ups.

    Requests compare by content through :func:`request_digest`, not with ``==``.

    Attributes:
        prompt_name: name of the prompt file the text was rendered from (e.g. ``"select_rooms"``).
        prompt_hash: content hash of that prompt file (recorded with every result, DESIGN §1.7).
        text: the rendered user message.
        system: the system message, or None for none.
        images: images sent after ``text``, in order, each after its caption.
        follow_up_turns: messages after the first user message (e.g. an invalid reply and the
            correction asked for by :func:`ask_structured`).
        max_output_tokens: the most tokens the reply may have (> 0).
        temperature: sampling temperature in ``[0, 2]``; 0 (the default) is the most repeatable.
        seed: sampling seed sent to servers that support one, or None.
        json_schema: the JSON schema of the wanted reply (a pydantic model's
            ``model_json_schema()``) when a structured reply is wanted, else None. Not copied:
            do not change it after building the request.
    """

    prompt_name: str
    prompt_hash: str
    text: str
    system: str | None = None
    images: tuple[ImageInput, ...] = ()
    follow_up_turns: tuple[ChatTurn, ...] = ()
    max_output_tokens: int = 1024
    temperature: float = 0.0
    seed: int | None = None
    json_schema: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        if not self.prompt_name:
            raise FormatError("LLMRequest.prompt_name must not be empty")
        if not isinstance(self.images, tuple) or not all(isinstance(i, ImageInput) for i in self.images):
            raise FormatError("LLMRequest.images must be a tuple of ImageInput")
        if not isinstance(self.follow_up_turns, tuple) or not all(
            isinstance(t, ChatTurn) for t in self.follow_up_turns
        ):
            raise FormatError("LLMRequest.follow_up_turns must be a tuple of ChatTurn")
        if (
            isinstance(self.max_output_tokens, bool)
            or not isinstance(self.max_output_tokens, int)
            or self.max_output_tokens < 1
        ):
            raise FormatError(
                f"LLMRequest.max_output_tokens must be a positive integer, got {self.max_output_tokens!r}"
            )
        if not 0.0 <= self.temperature <= 2.0:
            raise FormatError(f"LLMRequest.temperature must be in [0, 2], got {self.temperature!r}")
        if self.json_schema is not None and not isinstance(self.json_schema, dict):
            raise FormatError(f"LLMRequest.json_schema must be a dict or None, got {type(self.json_schema).__name__}")


@dataclass(frozen=True, slots=True)
class LLMUsage:
    """Token counts of one reply.

    Attributes:
        input_tokens: prompt tokens (text and images) as the server counted them.
        output_tokens: tokens of the reply.
        reported: False when the server sent no usage; the counts are then 0, not an estimate.
    """

    input_tokens: int = 0
    output_tokens: int = 0
    reported: bool = True

    @property
    def total_tokens(self) -> int:
        """``input_tokens + output_tokens``."""
        return self.input_tokens + self.output_tokens


@dataclass(frozen=True, slots=True)
class LLMReply:
    """The model's answer to one :class:`LLMRequest`.

    Attributes:
        text: the reply message text.
        usage: token counts.
        model: the model that answered, as the server named it.
        latency_s: wall-clock seconds from sending to receiving, retries and back-off included;
            0 for a reply from a cache or transcript.
        cached: True when the reply came from a cache or a recorded transcript, not a server.
        attempts: HTTP requests it took (1 = the first try succeeded; 0 = no request was sent).
    """

    text: str
    usage: LLMUsage
    model: str
    latency_s: float
    cached: bool = False
    attempts: int = 1


@dataclass(frozen=True, slots=True)
class CallRecord:
    """The accounting of one call, successful or not (DESIGN §7).

    Attributes:
        prompt_name: the request's prompt name.
        prompt_hash: the request's prompt content hash.
        model: the model asked.
        n_images: images in the request.
        input_tokens: prompt tokens (0 when failed, cached-from-nothing or not reported).
        output_tokens: reply tokens.
        latency_s: wall-clock seconds the call took.
        cached: whether the reply came from a cache or transcript.
        attempts: HTTP requests made for the call.
        ok: whether the call produced a usable reply (for :func:`ask_structured`: a valid one).
        usage_reported: whether the token counts came from the server.
        error: the error's type and message for a failed call, else None.
    """

    prompt_name: str
    prompt_hash: str
    model: str
    n_images: int
    input_tokens: int
    output_tokens: int
    latency_s: float
    cached: bool
    attempts: int
    ok: bool
    usage_reported: bool = True
    error: str | None = None

    @classmethod
    def from_reply(cls, request: LLMRequest, reply: LLMReply, ok: bool = True, error: str | None = None) -> CallRecord:
        """The record of ``request`` answered by ``reply``."""
        return cls(
            prompt_name=request.prompt_name,
            prompt_hash=request.prompt_hash,
            model=reply.model,
            n_images=len(request.images),
            input_tokens=reply.usage.input_tokens,
            output_tokens=reply.usage.output_tokens,
            latency_s=reply.latency_s,
            cached=reply.cached,
            attempts=reply.attempts,
            ok=ok,
            usage_reported=reply.usage.reported,
            error=error,
        )

    @classmethod
    def from_failure(
        cls, request: LLMRequest, model: str, attempts: int, latency_s: float, error: BaseException
    ) -> CallRecord:
        """The record of ``request`` failing with ``error`` after ``attempts`` HTTP requests."""
        return cls(
            prompt_name=request.prompt_name,
            prompt_hash=request.prompt_hash,
            model=model,
            n_images=len(request.images),
            input_tokens=0,
            output_tokens=0,
            latency_s=latency_s,
            cached=False,
            attempts=attempts,
            ok=False,
            usage_reported=False,
            error=f"{type(error).__name__}: {error}",
        )


@dataclass(frozen=True, slots=True)
class AccountingSummary:
    """Totals over a set of :class:`CallRecord`.

    Attributes:
        calls: number of calls.
        failed_calls: calls with ``ok=False``.
        cached_calls: calls answered from a cache or transcript.
        images: images sent, over all calls.
        input_tokens: prompt tokens, over all calls.
        output_tokens: reply tokens, over all calls.
        latency_s: wall-clock seconds, over all calls.
        attempts: HTTP requests, over all calls.
    """

    calls: int
    failed_calls: int
    cached_calls: int
    images: int
    input_tokens: int
    output_tokens: int
    latency_s: float
    attempts: int

    @property
    def total_tokens(self) -> int:
        """``input_tokens + output_tokens``."""
        return self.input_tokens + self.output_tokens


class Accounting:
    """A thread-safe ledger of :class:`CallRecord`: every client appends one record per call.

    Give one ledger to each layer that makes calls of its own: an :class:`OpenAICompatibleClient`
    records its HTTP calls, a cache records its hits, a replay client its replays, so that wrapping
    a client in a cache and passing the same ledger to both counts each call once.

    >>> ledger = Accounting()
    >>> ledger.summary().calls
    0
    """

    def __init__(self) -> None:
        self._records: list[CallRecord] = []
        self._lock = threading.Lock()

    def add(self, record: CallRecord) -> None:
        """Append one call's record."""
        with self._lock:
            self._records.append(record)

    @property
    def records(self) -> tuple[CallRecord, ...]:
        """All records so far, in call order."""
        with self._lock:
            return tuple(self._records)

    def __len__(self) -> int:
        with self._lock:
            return len(self._records)

    def summary(self, prompt_name: str | None = None) -> AccountingSummary:
        """Totals over all records, or over those of one prompt when ``prompt_name`` is given."""
        records = [r for r in self.records if prompt_name is None or r.prompt_name == prompt_name]
        return AccountingSummary(
            calls=len(records),
            failed_calls=sum(not r.ok for r in records),
            cached_calls=sum(r.cached for r in records),
            images=sum(r.n_images for r in records),
            input_tokens=sum(r.input_tokens for r in records),
            output_tokens=sum(r.output_tokens for r in records),
            latency_s=float(sum(r.latency_s for r in records)),
            attempts=sum(r.attempts for r in records),
        )


@runtime_checkable
class LLMClient(Protocol):
    """Anything that answers an :class:`LLMRequest` with an :class:`LLMReply`.

    ``complete`` raises :class:`~obsgraph.core.errors.LLMUnavailable` when the service cannot be
    reached after its retries and :class:`~obsgraph.core.errors.LLMError` for a refused request.
    """

    @property
    def model(self) -> str:
        """The model the client asks (part of every request's content address)."""
        ...

    def complete(self, request: LLMRequest) -> LLMReply:
        """Send ``request`` and return the model's reply."""
        ...


def request_digest(request: LLMRequest, model: str) -> str:
    """SHA-256 hex content address of ``request`` sent to ``model``.

    It covers everything that shapes the reply: model, system, text, image digests and captions,
    follow-up turns, temperature, seed, token limit and JSON schema. It leaves out the prompt's
    name and hash (the rendered text already reflects them) and any credential.
    """
    canonical = {
        "version": 1,
        "model": model,
        "system": request.system,
        "text": request.text,
        "images": [[image.digest, image.caption] for image in request.images],
        "follow_up_turns": [[turn.role, turn.text] for turn in request.follow_up_turns],
        "temperature": float(request.temperature),
        "seed": request.seed,
        "max_output_tokens": request.max_output_tokens,
        "json_schema": request.json_schema,
    }
    try:
        payload = json.dumps(canonical, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise FormatError(f"request {request.prompt_name!r} has a json_schema that is not plain JSON: {exc}") from exc
    return hashlib.sha256(payload.encode("utf-8")).hexdigest()


_FENCE = re.compile(r"```[A-Za-z0-9_-]*[ \t]*\r?\n?(.*?)```", re.DOTALL)


def _first_json_object(text: str) -> dict[str, Any]:
    """The first JSON object in ``text``, looking inside ```` ``` ```` fences first; raises ValueError
    (also for JSON nested too deeply to decode)."""
    decoder = json.JSONDecoder()
    candidates = [match.group(1) for match in _FENCE.finditer(text)] + [text]
    for candidate in candidates:
        start = candidate.find("{")
        while start != -1:
            try:
                value, _ = decoder.raw_decode(candidate, start)
            except json.JSONDecodeError:
                start = candidate.find("{", start + 1)
                continue
            except RecursionError:
                raise ValueError("the reply's JSON is nested too deeply") from None
            if isinstance(value, dict):
                return value
            start = candidate.find("{", start + 1)
    raise ValueError("the reply contains no JSON object")


def _cap_strings(value: Any, max_chars: int) -> Any:
    """``value`` (decoded JSON) with every string value cut to ``max_chars`` characters.

    Object keys are kept as they are; a cut string ends with :data:`CUT_MARK`.
    """
    if isinstance(value, str):
        return value if len(value) <= max_chars else value[: max_chars - len(CUT_MARK)] + CUT_MARK
    if isinstance(value, list):
        return [_cap_strings(item, max_chars) for item in value]
    if isinstance(value, dict):
        return {key: _cap_strings(item, max_chars) for key, item in value.items()}
    return value


def _validate_reply(text: str, schema: type[SchemaT]) -> SchemaT:
    """``text``'s first JSON object, strings capped, validated as ``schema``; raises ValueError with the reason."""
    try:
        obj = _cap_strings(_first_json_object(text), REPLY_FIELD_CHARS)
    except RecursionError:
        raise ValueError("the reply's JSON is nested too deeply") from None
    try:
        return schema.model_validate(obj)
    except pydantic.ValidationError as exc:
        raise ValueError(str(exc)) from exc


def parse_structured_reply(text: str, schema: type[SchemaT]) -> SchemaT:
    """Validate the first JSON object in a reply against ``schema``.

    Leading prose and Markdown code fences (```` ```json ... ``` ````) are tolerated: the first
    JSON object inside a fence, or else in the text, is used. Its string values are cut to
    :data:`REPLY_FIELD_CHARS` characters (ending with :data:`CUT_MARK`) before validation. Raises
    :class:`~obsgraph.core.errors.LLMReplyError` with the reason and the (truncated) reply.
    """
    try:
        return _validate_reply(text, schema)
    except ValueError as exc:
        raise LLMReplyError(
            f"reply is not a valid {schema.__name__}: {exc}; reply: {text[:REPLY_CHARS_IN_ERRORS]!r}"
        ) from exc


def _reply_excerpt(text: str) -> str:
    """``text`` as quoted back by the re-ask: at most :data:`REPLY_CHARS_IN_REASK` characters,
    followed by a note when it was cut."""
    if len(text) <= REPLY_CHARS_IN_REASK:
        return text
    return (
        f"{text[:REPLY_CHARS_IN_REASK]}\n[reply cut: only the first {REPLY_CHARS_IN_REASK} of "
        f"{len(text)} characters are shown]"
    )


def _correction(error: str) -> str:
    if len(error) > ERROR_CHARS_IN_REASK:
        error = error[:ERROR_CHARS_IN_REASK] + " [error cut]"
    return (
        f"Your reply could not be used: {error}\n"
        "Reply again with only one JSON object that follows the requested JSON schema."
    )


def ask_structured(
    client: LLMClient,
    request: LLMRequest,
    schema: type[SchemaT],
    max_attempts: int = 3,
    ledger: Accounting | None = None,
) -> tuple[SchemaT, LLMReply]:
    """Ask for a reply that validates as ``schema``; re-ask with the error when it does not.

    The request is sent with ``json_schema = schema.model_json_schema()`` (the client turns it into
    the server's ``response_format``). The reply's first JSON object (see
    :func:`parse_structured_reply`) is validated with pydantic. When the reply is malformed or
    invalid, the next attempt appends the invalid reply as an assistant turn and the validation
    error as a user turn, so the model can correct itself (and so that the retry is a different
    request for caches and transcripts). The assistant turn quotes at most
    :data:`REPLY_CHARS_IN_REASK` characters of the reply (a longer one is cut, with a note), the
    user turn at most :data:`ERROR_CHARS_IN_REASK` of the error, so re-asks stay bounded.

    Args:
        client: any :class:`LLMClient`.
        request: the request; its ``json_schema`` is replaced by ``schema``'s.
        schema: the pydantic model the reply must validate as.
        max_attempts: replies to try, at least 1.
        ledger: when given, one record per attempt, ``ok`` meaning the reply validated, and a
            failed record (0 attempts, 0 s: the client knows those) when the client raises. Use it
            for clients that keep no ledger of their own; giving the same ledger to both counts
            each call twice.

    Returns:
        The validated model instance and the reply it came from.

    Raises:
        LLMReplyError: no valid reply after ``max_attempts``; the message holds the last
            validation error and the last reply (truncated).
        LLMError: what ``client.complete`` raises (transport failures are not retried here).
    """
    if not (isinstance(schema, type) and issubclass(schema, pydantic.BaseModel)):
        raise ConfigError(f"schema must be a pydantic BaseModel subclass, got {schema!r}")
    if max_attempts < 1:
        raise ConfigError(f"max_attempts must be at least 1, got {max_attempts}")
    attempt_request = dataclasses.replace(request, json_schema=schema.model_json_schema())
    last_error = ""
    last_text = ""
    for _ in range(max_attempts):
        try:
            reply = client.complete(attempt_request)
        except LLMError as exc:
            if ledger is not None:
                ledger.add(CallRecord.from_failure(attempt_request, client.model, 0, 0.0, exc))
            raise
        try:
            parsed = _validate_reply(reply.text, schema)
        except ValueError as exc:
            last_error, last_text = str(exc), reply.text
            if ledger is not None:
                ledger.add(
                    CallRecord.from_reply(attempt_request, reply, ok=False, error=f"invalid reply: {last_error}")
                )
            attempt_request = dataclasses.replace(
                attempt_request,
                follow_up_turns=(
                    *attempt_request.follow_up_turns,
                    ChatTurn("assistant", _reply_excerpt(reply.text)),
                    ChatTurn("user", _correction(last_error)),
                ),
            )
            continue
        if ledger is not None:
            ledger.add(CallRecord.from_reply(attempt_request, reply))
        return parsed, reply
    raise LLMReplyError(
        f"{request.prompt_name}: no valid {schema.__name__} reply after {max_attempts} attempt(s); "
        f"last error: {last_error}; last reply: {last_text[:REPLY_CHARS_IN_ERRORS]!r}"
    )
