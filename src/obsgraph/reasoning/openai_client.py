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
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any, Literal, get_args

from obsgraph.core.errors import BackendUnavailable, ConfigError, LLMError, LLMUnavailable
from obsgraph.reasoning.images import IMAGE_DETAILS, ImageDetail, encode_jpeg
from obsgraph.reasoning.llm import Accounting, CallRecord, LLMReply, LLMRequest, LLMUsage

__all__ = [
    "OPENAI_BASE_URL",
    "MaxTokensField",
    "OpenAICompatibleClient",
    "OpenAIConfig",
    "ResponseFormatMode",
    "backoff_delays_s",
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


@dataclass(frozen=True, slots=True)
class OpenAIConfig:
    """Settings of :class:`OpenAICompatibleClient`.

    Attributes:
        model: model name as the server knows it (``"gpt-4o"``, ``"Qwen/Qwen2.5-VL-7B-Instruct"``).
        base_url: the server's API root (e.g. ``"http://localhost:8000/v1"``); None = OpenAI's.
        api_key_env: environment variable holding the API key, read when the client is built.
            Required for OpenAI's server; a custom server without a key gets ``"EMPTY"``.
        timeout_s: seconds to wait for one HTTP response before it counts as a timeout.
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

    def __post_init__(self) -> None:
        if not self.model:
            raise ConfigError("OpenAIConfig.model must not be empty")
        if self.base_url is not None and not self.base_url.startswith(("http://", "https://")):
            raise ConfigError(f"OpenAIConfig.base_url must start with http:// or https://, got {self.base_url!r}")
        if not self.api_key_env:
            raise ConfigError("OpenAIConfig.api_key_env must name an environment variable")
        if not self.timeout_s > 0:
            raise ConfigError(f"OpenAIConfig.timeout_s must be positive, got {self.timeout_s}")
        if self.max_retries < 0:
            raise ConfigError(f"OpenAIConfig.max_retries must be non-negative, got {self.max_retries}")
        if not 0 <= self.backoff_initial_s <= self.backoff_max_s:
            raise ConfigError(
                "OpenAIConfig needs 0 <= backoff_initial_s <= backoff_max_s, "
                f"got {self.backoff_initial_s} and {self.backoff_max_s}"
            )
        if not 0.0 <= self.backoff_jitter <= 1.0:
            raise ConfigError(f"OpenAIConfig.backoff_jitter must be in [0, 1], got {self.backoff_jitter}")
        if self.image_max_side_px < 1:
            raise ConfigError(f"OpenAIConfig.image_max_side_px must be at least 1, got {self.image_max_side_px}")
        if self.image_detail not in IMAGE_DETAILS:
            raise ConfigError(f"OpenAIConfig.image_detail must be one of {IMAGE_DETAILS}, got {self.image_detail!r}")
        if not 1 <= self.jpeg_quality <= 95:
            raise ConfigError(f"OpenAIConfig.jpeg_quality must be in [1, 95], got {self.jpeg_quality}")
        if self.response_format not in get_args(ResponseFormatMode):
            raise ConfigError(
                f"OpenAIConfig.response_format must be one of {get_args(ResponseFormatMode)}, "
                f"got {self.response_format!r}"
            )
        if self.max_tokens_field not in get_args(MaxTokensField):
            raise ConfigError(
                f"OpenAIConfig.max_tokens_field must be one of {get_args(MaxTokensField)}, "
                f"got {self.max_tokens_field!r}"
            )

    @property
    def resolved_base_url(self) -> str:
        """:attr:`base_url`, or OpenAI's when it is None."""
        return self.base_url if self.base_url is not None else OPENAI_BASE_URL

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
        return f"OpenAICompatibleClient(model={self._config.model!r}, base_url={self._config.resolved_base_url!r})"

    def complete(self, request: LLMRequest) -> LLMReply:
        """Send ``request``, retrying transient failures; see the module docstring.

        Raises:
            LLMUnavailable: still failing (408/429/5xx, timeout, connection) after all retries.
            LLMError: refused by the server (other 4xx) or answered without a message.
        """
        kwargs = self._create_kwargs(request)
        with self._rng_lock:
            delays_s = backoff_delays_s(self._config, self._rng)
        started = time.perf_counter()
        attempts = 0
        while True:
            attempts += 1
            try:
                completion = self._sdk.chat.completions.create(**kwargs)
            except self._openai.APIStatusError as exc:
                status = exc.status_code
                if status not in _RETRIED_STATUSES and status < 500:
                    error: LLMError = LLMError(
                        f"{self._where()}: HTTP {status} for prompt {request.prompt_name!r}: "
                        f"{self._server_message(exc)}"
                    )
                    self._fail(request, attempts, started, error)
                    raise error from None
                reason = f"HTTP {status}: {self._server_message(exc)}"
                retry_after_s = _retry_after_s(exc.response.headers)
            except self._openai.APITimeoutError:
                reason, retry_after_s = f"timed out after {self._config.timeout_s:g} s", None
            except self._openai.APIConnectionError as exc:
                cause = f" ({exc.__cause__})" if exc.__cause__ is not None else ""
                reason, retry_after_s = f"connection failed: {self._scrub(f'{exc}{cause}')}", None
            except (self._openai.APIResponseValidationError, json.JSONDecodeError) as exc:
                error = LLMError(
                    f"{self._where()}: the response to prompt {request.prompt_name!r} is not a chat completion: "
                    f"{self._scrub(str(exc))[:_MESSAGE_CHARS]}"
                )
                self._fail(request, attempts, started, error)
                raise error from None
            else:
                try:
                    reply = self._reply(request, completion, attempts, time.perf_counter() - started)
                except LLMError as exc:
                    self._fail(request, attempts, started, exc)
                    raise
                if self._ledger is not None:
                    self._ledger.add(CallRecord.from_reply(request, reply))
                return reply
            if attempts > self._config.max_retries:
                unavailable = LLMUnavailable(
                    f"{self._where()}: prompt {request.prompt_name!r} failed after {attempts} attempt(s); "
                    f"last: {reason}"
                )
                self._fail(request, attempts, started, unavailable)
                raise unavailable from None
            delay_s = delays_s[attempts - 1]
            if retry_after_s is not None:
                delay_s = min(retry_after_s, self._config.backoff_max_s)
            self._sleep(delay_s)

    def _where(self) -> str:
        return f"{self._config.model} at {self._config.resolved_base_url}"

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

    def _reply(self, request: LLMRequest, completion: Any, attempts: int, latency_s: float) -> LLMReply:
        """An :class:`LLMReply` from an SDK ``ChatCompletion``."""
        choices = getattr(completion, "choices", None)
        if not choices:
            raise LLMError(f"{self._where()}: reply to prompt {request.prompt_name!r} has no choices")
        message = choices[0].message
        if message.content is None:
            refusal = getattr(message, "refusal", None)
            raise LLMError(
                f"{self._where()}: reply to prompt {request.prompt_name!r} has no text "
                f"(finish_reason={choices[0].finish_reason!r}, refusal={refusal!r})"
            )
        usage = getattr(completion, "usage", None)
        if usage is None:
            llm_usage = LLMUsage(0, 0, reported=False)
        else:
            llm_usage = LLMUsage(int(usage.prompt_tokens or 0), int(usage.completion_tokens or 0))
        return LLMReply(
            text=message.content,
            usage=llm_usage,
            model=getattr(completion, "model", None) or self.model,
            latency_s=latency_s,
            attempts=attempts,
        )


def _schema_name(json_schema: dict[str, Any]) -> str:
    """A ``response_format`` schema name (``[A-Za-z0-9_-]{1,64}``) from the schema's title."""
    title = str(json_schema.get("title") or "reply")
    name = "".join(c if c.isalnum() or c in "_-" else "_" for c in title if c.isascii())[:64]
    return name or "reply"
