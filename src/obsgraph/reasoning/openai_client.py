"""An :class:`~obsgraph.reasoning.llm.LLMClient` for OpenAI-compatible chat-completions servers
(extra ``openai``): OpenAI itself, vLLM, Ollama (``http://localhost:11434/v1``), ...

Requests become one ``POST {base_url}/chat/completions``: an optional system message, a user
message whose content is the text followed by each image (its caption as a text part, then an
``image_url`` part holding a JPEG data URL with the configured ``detail``), then the request's
follow-up turns. A request without images sends its user content as a plain string, which
text-only servers accept too.

Structured replies (``request.json_schema`` set) follow :attr:`OpenAIConfig.response_format`:
``"json_schema"`` sends ``response_format={"type": "json_schema", ...}``; ``"json_object"`` sends
``{"type": "json_object"}`` and ``"none"`` sends nothing — in both of these the schema is appended
to the user text as an instruction, since the server does not see it otherwise.

Failures: the SDK's own retries are off; HTTP 408, 429 and 5xx, timeouts and connection errors
are retried up to :attr:`OpenAIConfig.max_retries` times with exponential back-off and seeded
jitter (``Retry-After``/``retry-after-ms`` headers replace the computed delay, capped at
``backoff_max_s``), then :class:`~obsgraph.core.errors.LLMUnavailable` names the last status and
the attempts. Other 4xx statuses are not retried and raise :class:`~obsgraph.core.errors.LLMError`
with the server's message.

Deadline: :attr:`OpenAIConfig.timeout_s` bounds each read of one attempt, which a server that
drips its answer defeats; :attr:`OpenAIConfig.deadline_s` bounds the whole call — every attempt,
every back-off sleep. Each attempt runs in a worker thread that the caller waits for at most the
time left (its HTTP timeouts are cut to that time too, and it reads the body chunk by chunk,
stopping once the time is spent); a back-off that would end past the deadline is not slept. When
the time is spent, :class:`LLMDeadlineExceeded` (an ``LLMUnavailable``) is raised.

Sizes: the body is read in chunks and abandoned past :attr:`OpenAIConfig.max_response_bytes`;
a message text longer than :attr:`OpenAIConfig.max_reply_chars` is refused. Both raise
:class:`~obsgraph.core.errors.LLMReplyError`, and are not retried. A body that is not a chat
completion (not JSON, wrong types) raises :class:`~obsgraph.core.errors.LLMError`.

Usage comes from the response's ``usage`` (``prompt_tokens``, ``completion_tokens``); a server
that sends none gets ``LLMUsage(0, 0, reported=False)`` — counts are never estimated.

The API key is read once, when the client is built, from the environment variable named by
:attr:`OpenAIConfig.api_key_env` (or passed explicitly). It is sent only as the ``Authorization``
header: it is not part of the config, the ``repr``, any record, error message or cache key.
"""

from __future__ import annotations

import email.utils
import json
import math
import os
import random
import threading
import time
import urllib.parse
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any, Literal, NoReturn, get_args

from obsgraph.core.checks import check_choice, check_fraction, check_int, check_real, check_text, is_integer
from obsgraph.core.config import config_from_dict
from obsgraph.core.errors import BackendUnavailable, ConfigError, LLMError, LLMReplyError, LLMUnavailable
from obsgraph.reasoning.images import IMAGE_DETAILS, ImageDetail, encode_jpeg
from obsgraph.reasoning.llm import Accounting, CallRecord, LLMReply, LLMRequest, LLMUsage
from obsgraph.reasoning.reasoner import LLMReasoner

__all__ = [
    "OPENAI_BASE_URL",
    "LLMDeadlineExceeded",
    "MaxTokensField",
    "OpenAICompatibleClient",
    "OpenAIConfig",
    "redacted_url",
    "ResponseFormatMode",
    "backoff_delays_s",
    "make_openai_reasoner",
]

#: The base URL used when :attr:`OpenAIConfig.base_url` is None.
OPENAI_BASE_URL = "https://api.openai.com/v1"

#: The key sent to custom servers (vLLM, Ollama) when no key is configured; they ignore it.
PLACEHOLDER_API_KEY = "EMPTY"

#: How a wanted JSON schema is sent (see :attr:`OpenAIConfig.response_format`).
ResponseFormatMode = Literal["json_schema", "json_object", "none"]

#: The request field that carries the token limit (see :attr:`OpenAIConfig.max_tokens_field`).
MaxTokensField = Literal["max_tokens", "max_completion_tokens"]

_RETRIED_STATUSES = frozenset({408, 429})
_MESSAGE_CHARS = 500

#: Bytes of HTTP body allowed per reply character (JSON escapes such as ``\\uXXXX`` take 6),
#: plus room for the rest of the completion; see :attr:`OpenAIConfig.max_response_bytes`.
_BYTES_PER_REPLY_CHAR = 6
_BODY_OVERHEAD_BYTES = 65_536


def redacted_url(url: str) -> str:
    """``url`` without credentials, for messages and records: the ``user:password@`` part and the
    query (where servers take keys, ``?api-key=...``) are replaced by ``***``.

    >>> redacted_url("https://me:secret@llm.example/v1?key=abc")
    'https://***@llm.example/v1?***'
    """
    parts = urllib.parse.urlsplit(url)
    host = parts.netloc
    if "@" in host:
        host = "***@" + host.rsplit("@", 1)[1]
    return urllib.parse.urlunsplit((parts.scheme, host, parts.path, "***" if parts.query else "", ""))


class LLMDeadlineExceeded(LLMUnavailable):
    """A call to the server passed its :attr:`OpenAIConfig.deadline_s`, retries included."""


class _DeadlineHit(Exception):
    """Internal: an attempt ran out of the call's time (becomes :class:`LLMDeadlineExceeded`)."""


class _BodyTooLarge(Exception):
    """Internal: the response body passed :attr:`OpenAIConfig.max_response_bytes`."""


@dataclass(frozen=True, slots=True)
class OpenAIConfig:
    """Settings of :class:`OpenAICompatibleClient`.

    Attributes:
        model: model name as the server knows it (``"gpt-4o"``, ``"Qwen/Qwen2.5-VL-7B-Instruct"``).
        base_url: the server's API root (e.g. ``"http://localhost:8000/v1"``); None = OpenAI's.
        api_key_env: environment variable holding the API key, read when the client is built.
            Required for OpenAI's server; a custom server without a key gets ``"EMPTY"``.
        timeout_s: seconds one HTTP step (connect, each read or write) may wait before the attempt
            counts as a timeout; it does not bound a server that keeps sending slowly (see ``deadline_s``).
        max_retries: retries after the first attempt (so at most ``max_retries + 1`` requests).
        backoff_initial_s: delay before the first retry; retry k waits
            ``min(backoff_max_s, backoff_initial_s * 2**k)`` reduced by jitter.
        backoff_max_s: the longest delay between two attempts.
        backoff_jitter: fraction in ``[0, 1]`` by which a delay is randomly shortened (seeded).
        seed: seed of the jitter, so that runs are repeatable.
        image_max_side_px: images are shrunk so that their longer side is at most this.
        image_detail: the ``detail`` of image parts: ``"low"``, ``"high"`` or ``"auto"``.
        jpeg_quality: JPEG quality of the images, 1 to 95.
        response_format: how a wanted JSON schema is sent: ``"json_schema"`` (OpenAI, vLLM,
            recent Ollama), ``"json_object"`` (JSON mode) or ``"none"`` (prompt only).
        max_tokens_field: the request field of the token limit: ``"max_tokens"`` (most servers)
            or ``"max_completion_tokens"`` (OpenAI reasoning models).
        deadline_s: seconds the whole call may take — all attempts and back-off sleeps — before
            it fails with :class:`LLMDeadlineExceeded`; positive and finite. Each attempt's HTTP
            timeouts are cut to the time left.
        max_reply_chars: the longest reply text accepted (characters, at least 1); a longer one
            raises :class:`~obsgraph.core.errors.LLMReplyError`. It also sets
            :attr:`max_response_bytes`, the most HTTP body bytes read.
    """

    model: str = "gpt-4o"
    base_url: str | None = None
    api_key_env: str = "OPENAI_API_KEY"
    timeout_s: float = 60.0
    max_retries: int = 5
    backoff_initial_s: float = 1.0
    backoff_max_s: float = 30.0
    backoff_jitter: float = 0.1
    seed: int = 0
    image_max_side_px: int = 512
    image_detail: ImageDetail = "auto"
    jpeg_quality: int = 85
    response_format: ResponseFormatMode = "json_schema"
    max_tokens_field: MaxTokensField = "max_tokens"
    deadline_s: float = 120.0
    max_reply_chars: int = 100_000

    def __post_init__(self) -> None:
        check_text("OpenAIConfig", "model", self.model)
        if self.base_url is not None and not self.base_url.startswith(("http://", "https://")):
            raise ConfigError(
                f"OpenAIConfig.base_url must start with http:// or https://, got {redacted_url(self.base_url)!r}"
            )
        check_text("OpenAIConfig", "api_key_env", self.api_key_env)
        check_real("OpenAIConfig", "timeout_s", self.timeout_s, low=0, low_open=True, finite=False)
        check_real("OpenAIConfig", "deadline_s", self.deadline_s, low=0, low_open=True)
        check_int("OpenAIConfig", "max_reply_chars", self.max_reply_chars, at_least=1)
        check_int("OpenAIConfig", "max_retries", self.max_retries, at_least=0)
        if not 0 <= self.backoff_initial_s <= self.backoff_max_s:
            raise ConfigError(
                "OpenAIConfig needs 0 <= backoff_initial_s <= backoff_max_s, "
                f"got {self.backoff_initial_s} and {self.backoff_max_s}"
            )
        check_fraction("OpenAIConfig", "backoff_jitter", self.backoff_jitter)
        check_int("OpenAIConfig", "image_max_side_px", self.image_max_side_px, at_least=1)
        check_choice("OpenAIConfig", "image_detail", self.image_detail, IMAGE_DETAILS)
        check_int("OpenAIConfig", "jpeg_quality", self.jpeg_quality, at_least=1, at_most=95)
        check_choice("OpenAIConfig", "response_format", self.response_format, get_args(ResponseFormatMode))
        check_choice("OpenAIConfig", "max_tokens_field", self.max_tokens_field, get_args(MaxTokensField))

    @property
    def max_response_bytes(self) -> int:
        """The most HTTP body bytes read for one reply: ``6 * max_reply_chars + 65536``."""
        return _BYTES_PER_REPLY_CHAR * self.max_reply_chars + _BODY_OVERHEAD_BYTES

    @property
    def resolved_base_url(self) -> str:
        """:attr:`base_url`, or OpenAI's when it is None."""
        return self.base_url if self.base_url is not None else OPENAI_BASE_URL

    @property
    def display_base_url(self) -> str:
        """:attr:`resolved_base_url` without credentials (:func:`redacted_url`), for messages and
        the records of a run."""
        return redacted_url(self.resolved_base_url)

    @property
    def is_openai_server(self) -> bool:
        """Whether the client talks to OpenAI's own server (which needs a real API key)."""
        return self.resolved_base_url.rstrip("/") == OPENAI_BASE_URL


def backoff_delays_s(config: OpenAIConfig, rng: random.Random) -> list[float]:
    """The delays (seconds) before retries 1..``max_retries``, jittered with ``rng``.

    Retry k (0-based) waits ``min(backoff_max_s, backoff_initial_s * 2**k) * (1 - backoff_jitter * u)``
    with ``u`` uniform in ``[0, 1)``.
    """
    return [
        min(config.backoff_max_s, config.backoff_initial_s * 2.0**k) * (1.0 - config.backoff_jitter * rng.random())
        for k in range(config.max_retries)
    ]


def _retry_after_s(headers: Any) -> float | None:
    """Seconds asked for by ``retry-after-ms`` or ``retry-after`` (seconds or an HTTP date)."""
    if headers is None:
        return None
    milliseconds = headers.get("retry-after-ms")
    if milliseconds is not None:
        try:
            value = float(milliseconds) / 1000.0
        except ValueError:
            value = math.nan
        if math.isfinite(value) and value >= 0:
            return value
    header = headers.get("retry-after")
    if header is None:
        return None
    try:
        value = float(header)
    except ValueError:
        try:
            when = email.utils.parsedate_to_datetime(header)
        except (TypeError, ValueError):
            return None
        value = (when - datetime.now(UTC)).total_seconds()
        return max(0.0, value)
    return value if math.isfinite(value) and value >= 0 else None


class OpenAICompatibleClient:
    """An :class:`~obsgraph.reasoning.llm.LLMClient` on the ``openai`` SDK for any OpenAI-compatible server.

    Args:
        config: the server, model, retry and image settings.
        api_key: the API key; None reads it from ``os.environ[config.api_key_env]`` now.
        ledger: when given, one :class:`~obsgraph.reasoning.llm.CallRecord` per call (failed ones too).
        sleep: the function that waits between attempts (injectable so tests need not wait).

    Raises:
        BackendUnavailable: the ``openai`` package is not installed.
        ConfigError: no API key for OpenAI's own server.
    """

    def __init__(
        self,
        config: OpenAIConfig,
        api_key: str | None = None,
        ledger: Accounting | None = None,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        try:
            import openai
        except ImportError as exc:
            raise BackendUnavailable("openai", "openai", str(exc)) from exc
        key = api_key if api_key is not None else os.environ.get(config.api_key_env)
        if not key:
            if config.is_openai_server:
                raise ConfigError(
                    f"no API key for {OPENAI_BASE_URL}: set the environment variable {config.api_key_env} "
                    "or pass api_key=...; for another server set OpenAIConfig.base_url"
                )
            key = PLACEHOLDER_API_KEY
        self._config = config
        self._openai = openai
        self._api_key = key
        self._sdk = openai.OpenAI(
            api_key=key, base_url=config.resolved_base_url, timeout=config.timeout_s, max_retries=0
        )
        self._ledger = ledger
        self._sleep = sleep
        self._rng = random.Random(config.seed)
        self._rng_lock = threading.Lock()

    @property
    def model(self) -> str:
        """The model asked (:attr:`OpenAIConfig.model`)."""
        return self._config.model

    @property
    def config(self) -> OpenAIConfig:
        """The client's settings (they hold no credential)."""
        return self._config

    def __repr__(self) -> str:
        return f"OpenAICompatibleClient(model={self._config.model!r}, base_url={self._config.display_base_url!r})"

    def complete(self, request: LLMRequest) -> LLMReply:
        """Send ``request``, retrying transient failures within the deadline; see the module docstring.

        Raises:
            LLMDeadlineExceeded: :attr:`OpenAIConfig.deadline_s` passed (attempts and back-off
                included); it is an ``LLMUnavailable``.
            LLMUnavailable: still failing (408/429/5xx, timeout, connection) after all retries.
            LLMReplyError: the body or the reply text is larger than the configured caps.
            LLMError: refused by the server (other 4xx) or answered with something that is not a
                chat completion with a message.
        """
        config = self._config
        kwargs = self._create_kwargs(request)
        with self._rng_lock:
            delays_s = backoff_delays_s(config, self._rng)
        started = time.perf_counter()
        deadline = started + config.deadline_s
        attempts = 0
        reason = "no attempt finished"
        while True:
            remaining_s = deadline - time.perf_counter()
            if remaining_s <= 0:
                self._raise_deadline(request, attempts, started, reason)
            attempts += 1
            attempt_timeout_s = min(config.timeout_s, remaining_s)
            try:
                body = self._attempt(kwargs, attempt_timeout_s, deadline)
            except _DeadlineHit:
                self._raise_deadline(request, attempts, started, "the attempt was still running")
            except _BodyTooLarge as exc:
                error: LLMError = LLMReplyError(
                    f"{self._where()}: the response to prompt {request.prompt_name!r} is too large: {exc}"
                )
                self._fail(request, attempts, started, error)
                raise error from None
            except self._openai.APIStatusError as exc:
                status = exc.status_code
                if status not in _RETRIED_STATUSES and status < 500:
                    error = LLMError(
                        f"{self._where()}: HTTP {status} for prompt {request.prompt_name!r}: "
                        f"{self._server_message(exc)}"
                    )
                    self._fail(request, attempts, started, error)
                    raise error from None
                reason = f"HTTP {status}: {self._server_message(exc)}"
                retry_after_s = _retry_after_s(exc.response.headers)
            except self._openai.APITimeoutError:
                reason, retry_after_s = f"timed out after {attempt_timeout_s:g} s", None
            except self._openai.APIConnectionError as exc:
                cause = f" ({exc.__cause__})" if exc.__cause__ is not None else ""
                reason, retry_after_s = f"connection failed: {self._scrub(f'{exc}{cause}')}", None
            except (self._openai.APIResponseValidationError, ValueError) as exc:
                error = LLMError(
                    f"{self._where()}: the response to prompt {request.prompt_name!r} is not a chat completion: "
                    f"{self._scrub(str(exc))[:_MESSAGE_CHARS]}"
                )
                self._fail(request, attempts, started, error)
                raise error from None
            else:
                try:
                    reply = self._reply(request, body, attempts, time.perf_counter() - started)
                except LLMError as exc:
                    self._fail(request, attempts, started, exc)
                    raise
                if self._ledger is not None:
                    self._ledger.add(CallRecord.from_reply(request, reply))
                return reply
            if attempts > config.max_retries:
                unavailable = LLMUnavailable(
                    f"{self._where()}: prompt {request.prompt_name!r} failed after {attempts} attempt(s); "
                    f"last: {reason}"
                )
                self._fail(request, attempts, started, unavailable)
                raise unavailable from None
            delay_s = delays_s[attempts - 1]
            if retry_after_s is not None:
                delay_s = min(retry_after_s, config.backoff_max_s)
            if delay_s >= deadline - time.perf_counter():
                self._raise_deadline(request, attempts, started, f"{reason}; the next retry would start too late")
            self._sleep(delay_s)

    def _attempt(self, kwargs: dict[str, Any], timeout_s: float, deadline: float) -> Any:
        """One HTTP request, in a worker thread waited for until ``deadline``; the decoded JSON body.

        The worker's HTTP timeouts are ``timeout_s`` (connect, read, write, pool), it reads the body
        in chunks and stops once ``deadline`` passes or the caller has given up on it; the caller
        waits for it no longer than ``deadline`` whatever the server does. SDK errors raised in
        the worker are raised here.

        Raises:
            _DeadlineHit: ``deadline`` passed before the attempt finished.
            _BodyTooLarge: the body passed :attr:`OpenAIConfig.max_response_bytes`.
            ValueError: the body is not JSON (``json.JSONDecodeError``) or not UTF-8.
        """
        abandoned = threading.Event()
        outcome: dict[str, Any] = {}
        timeout = self._openai.Timeout(timeout_s, connect=timeout_s, read=timeout_s, write=timeout_s, pool=timeout_s)

        def work() -> None:
            try:
                outcome["body"] = self._fetch(kwargs, timeout, deadline, abandoned)
            except BaseException as exc:  # handed to the caller's thread
                outcome["error"] = exc

        worker = threading.Thread(target=work, name="openai-attempt", daemon=True)
        worker.start()
        worker.join(max(0.0, deadline - time.perf_counter()))
        if worker.is_alive():
            abandoned.set()  # the worker stops at its next chunk or timeout; nobody waits for it
            raise _DeadlineHit()
        if "error" in outcome:
            raise outcome["error"]
        return outcome["body"]

    def _fetch(self, kwargs: dict[str, Any], timeout: Any, deadline: float, abandoned: threading.Event) -> Any:
        """The worker of :meth:`_attempt`: send, read the body within the caps, decode it."""
        limit = self._config.max_response_bytes
        chunks: list[bytes] = []
        size = 0
        with self._sdk.chat.completions.with_streaming_response.create(**kwargs, timeout=timeout) as response:
            declared = response.headers.get("content-length")
            if declared is not None and declared.strip().isdigit() and int(declared) > limit:
                raise _BodyTooLarge(f"the server announces {int(declared)} bytes, more than the limit of {limit}")
            for chunk in response.iter_bytes():
                if abandoned.is_set() or time.perf_counter() >= deadline:
                    raise _DeadlineHit()
                size += len(chunk)
                if size > limit:
                    raise _BodyTooLarge(f"more than {limit} bytes (max_reply_chars={self._config.max_reply_chars})")
                chunks.append(chunk)
        return json.loads(b"".join(chunks))

    def _raise_deadline(self, request: LLMRequest, attempts: int, started: float, reason: str) -> NoReturn:
        error = LLMDeadlineExceeded(
            f"{self._where()}: prompt {request.prompt_name!r} passed its deadline of "
            f"{self._config.deadline_s:g} s after {attempts} attempt(s); last: {reason}"
        )
        self._fail(request, attempts, started, error)
        raise error from None

    def _where(self) -> str:
        return f"{self._config.model} at {self._config.display_base_url}"

    def _scrub(self, text: str) -> str:
        """``text`` with the API key masked (servers sometimes echo it)."""
        return text if self._api_key == PLACEHOLDER_API_KEY else text.replace(self._api_key, "***")

    def _server_message(self, exc: Any) -> str:
        body = exc.body
        message = None
        if isinstance(body, dict):
            detail = body.get("error", body)
            message = detail.get("message") if isinstance(detail, dict) else detail
        if not isinstance(message, str) or not message:
            message = exc.message
        return self._scrub(str(message))[:_MESSAGE_CHARS]

    def _fail(self, request: LLMRequest, attempts: int, started: float, error: LLMError) -> None:
        if self._ledger is not None:
            self._ledger.add(
                CallRecord.from_failure(request, self.model, attempts, time.perf_counter() - started, error)
            )

    def _create_kwargs(self, request: LLMRequest) -> dict[str, Any]:
        """The keyword arguments of ``chat.completions.create`` for ``request``."""
        config = self._config
        text = request.text
        response_format: dict[str, Any] | None = None
        if request.json_schema is not None:
            if config.response_format == "json_schema":
                response_format = {
                    "type": "json_schema",
                    "json_schema": {
                        "name": _schema_name(request.json_schema),
                        "schema": request.json_schema,
                        "strict": False,
                    },
                }
            else:
                text += "\n\nReply with one JSON object that follows this JSON schema:\n" + json.dumps(
                    request.json_schema
                )
                if config.response_format == "json_object":
                    response_format = {"type": "json_object"}
        messages: list[dict[str, Any]] = []
        if request.system is not None:
            messages.append({"role": "system", "content": request.system})
        if request.images:
            content: list[dict[str, Any]] = [{"type": "text", "text": text}]
            for image in request.images:
                if image.caption:
                    content.append({"type": "text", "text": image.caption})
                encoded = encode_jpeg(image.rgb, config.image_max_side_px, config.jpeg_quality)
                content.append(
                    {"type": "image_url", "image_url": {"url": encoded.data_url, "detail": config.image_detail}}
                )
            messages.append({"role": "user", "content": content})
        else:
            messages.append({"role": "user", "content": text})
        messages.extend({"role": turn.role, "content": turn.text} for turn in request.follow_up_turns)
        kwargs: dict[str, Any] = {
            "model": config.model,
            "messages": messages,
            "temperature": request.temperature,
            config.max_tokens_field: request.max_output_tokens,
        }
        if request.seed is not None:
            kwargs["seed"] = request.seed
        if response_format is not None:
            kwargs["response_format"] = response_format
        return kwargs

    def _reply(self, request: LLMRequest, body: Any, attempts: int, latency_s: float) -> LLMReply:
        """An :class:`LLMReply` from a decoded chat-completion body, checking each field's type."""
        where = f"{self._where()}: reply to prompt {request.prompt_name!r}"
        if not isinstance(body, dict):
            raise LLMError(f"{where} is not a chat completion: the body is a JSON {type(body).__name__}, not an object")
        choices = body.get("choices")
        if not choices:
            raise LLMError(f"{where} has no choices")
        if not isinstance(choices, list) or not isinstance(choices[0], dict):
            raise LLMError(f"{where} is not a chat completion: 'choices' is not a list of objects")
        choice = choices[0]
        message = choice.get("message")
        if not isinstance(message, dict):
            raise LLMError(f"{where} is not a chat completion: choices[0] has no 'message' object")
        content = message.get("content")
        finish_reason = choice.get("finish_reason")
        if content is None:
            refusal = message.get("refusal")
            raise LLMError(f"{where} has no text (finish_reason={_short(finish_reason)}, refusal={_short(refusal)})")
        if not isinstance(content, str):
            raise LLMError(f"{where} is not a chat completion: the message content is a {type(content).__name__}")
        if len(content) > self._config.max_reply_chars:
            raise LLMReplyError(
                f"{where} is too large: {len(content)} characters, more than max_reply_chars="
                f"{self._config.max_reply_chars}"
            )
        usage = body.get("usage")
        if usage is None:
            llm_usage = LLMUsage(0, 0, reported=False)
        else:
            llm_usage = LLMUsage(
                _token_count(usage, "prompt_tokens", where), _token_count(usage, "completion_tokens", where)
            )
        model = body.get("model")
        return LLMReply(
            text=content,
            usage=llm_usage,
            model=model[:_MESSAGE_CHARS] if isinstance(model, str) and model else self.model,
            latency_s=latency_s,
            attempts=attempts,
        )


def _short(value: Any) -> str:
    """``repr(value)`` cut to :data:`_MESSAGE_CHARS` characters (for error messages)."""
    return repr(value)[:_MESSAGE_CHARS]


def _token_count(usage: Any, key: str, where: str) -> int:
    """``usage[key]`` as a non-negative int (missing or null: 0); raises LLMError for other values."""
    if not isinstance(usage, dict):
        raise LLMError(f"{where} is not a chat completion: 'usage' is not an object")
    value = usage.get(key)
    if value is None:
        return 0
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if not is_integer(value) or value < 0:
        raise LLMError(f"{where} is not a chat completion: usage.{key} is {_short(value)}")
    return value


def _schema_name(json_schema: dict[str, Any]) -> str:
    """A ``response_format`` schema name (``[A-Za-z0-9_-]{1,64}``) from the schema's title."""
    title = str(json_schema.get("title") or "reply")
    name = "".join(c if c.isalnum() or c in "_-" else "_" for c in title if c.isascii())[:64]
    return name or "reply"


def make_openai_reasoner(
    *,
    model: str = "gpt-4o",
    base_url: str | None = None,
    deadline_s: float | None = None,
    ledger: Accounting | None = None,
    api_key: str | None = None,
    **config: Any,
) -> LLMReasoner:
    """The ``"openai"`` entry of :data:`~obsgraph.core.registry.REASONERS`: an
    :class:`~obsgraph.reasoning.reasoner.LLMReasoner` on an :class:`OpenAICompatibleClient`
    recording its calls in ``ledger``. ``model``, ``base_url``, ``deadline_s`` (None: the config's
    default) and ``config`` are :class:`OpenAIConfig`'s fields as plain data; ``api_key`` None
    reads the key from the environment.

    Raises:
        ConfigError: a bad config value, or no API key for OpenAI's own server.
        BackendUnavailable: the ``openai`` package is not installed.
    """
    settings: dict[str, Any] = {"model": model, "base_url": base_url, **config}
    if deadline_s is not None:
        settings["deadline_s"] = deadline_s
    client = OpenAICompatibleClient(config_from_dict(OpenAIConfig, settings), api_key=api_key, ledger=ledger)
    return LLMReasoner(client)
