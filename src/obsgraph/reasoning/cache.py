"""Deterministic LLM runs: a content-addressed disk cache, transcript recording and replay.

All three key a request by :func:`~obsgraph.reasoning.llm.request_digest` (model, messages,
image digests, sampling settings, JSON schema), never by a credential. The key does not cover the
inner client's transport settings (image size and detail, response-format mode), so use one cache
folder or transcript per client configuration.

- :class:`CachedClient` answers a request seen before from ``cache_dir/<2 hex>/<digest>.json``
  (written atomically) and asks its inner client otherwise.
- :class:`RecordingClient` passes requests to its inner client and appends each answered call
  to a JSON-lines transcript.
- :class:`ReplayClient` answers from such a transcript without any network.

The cache is hand-written on purpose: its entries are plain JSON files a person can read and
diff, one per request digest, parsed by a strict model on the way back (a damaged file is an
error, never an unpickled object), and safe for parallel writers through atomic renames.
``joblib.Memory`` pickles results keyed by a function's arguments and ``diskcache`` keeps one
SQLite file; neither gives readable, strictly validated entries.
"""

from __future__ import annotations

import os
import tempfile
import threading
from collections import defaultdict
from pathlib import Path
from typing import Literal

import pydantic

from obsgraph.core.errors import ConfigError, FormatError, LLMError
from obsgraph.reasoning.llm import Accounting, CallRecord, LLMClient, LLMReply, LLMRequest, LLMUsage, request_digest

__all__ = ["CachedClient", "RecordingClient", "ReplayClient", "TranscriptEntry", "read_transcript"]

#: The ``format`` field of a cache file.
CACHE_FORMAT: Literal["obsgraph-llm-cache"] = "obsgraph-llm-cache"
#: The ``format`` field of a transcript line.
TRANSCRIPT_FORMAT: Literal["obsgraph-llm-transcript"] = "obsgraph-llm-transcript"


class _CacheEntry(pydantic.BaseModel):
    """One cache file."""

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True)

    format: Literal["obsgraph-llm-cache"]
    version: Literal[1]
    digest: str
    model: str
    text: str
    input_tokens: int
    output_tokens: int
    usage_reported: bool


class TranscriptEntry(pydantic.BaseModel):
    """One line of a transcript: a request's digest and prompt, and the reply it got.

    Attributes:
        format: always ``"obsgraph-llm-transcript"``.
        version: the line format's version (1).
        digest: :func:`~obsgraph.reasoning.llm.request_digest` of the request.
        prompt_name: the request's prompt name.
        prompt_hash: the request's prompt content hash.
        client_model: the model the client asked (part of the digest).
        model: the model that answered, as the server named it.
        text: the reply text.
        input_tokens: prompt tokens of the recorded call.
        output_tokens: reply tokens of the recorded call.
        usage_reported: whether the server reported the token counts.
        latency_s: the recorded call's latency in seconds.
    """

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True)

    format: Literal["obsgraph-llm-transcript"] = TRANSCRIPT_FORMAT
    version: Literal[1] = 1
    digest: str
    prompt_name: str
    prompt_hash: str
    client_model: str
    model: str
    text: str
    input_tokens: int
    output_tokens: int
    usage_reported: bool
    latency_s: float

    def to_reply(self) -> LLMReply:
        """The recorded reply, marked as cached (latency 0, no HTTP attempt)."""
        return LLMReply(
            text=self.text,
            usage=LLMUsage(self.input_tokens, self.output_tokens, self.usage_reported),
            model=self.model,
            latency_s=0.0,
            cached=True,
            attempts=0,
        )


def _write_atomically(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(
        "w", encoding="utf-8", dir=path.parent, prefix=path.name, suffix=".tmp", delete=False
    ) as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(handle.name, path)


class CachedClient:
    """An :class:`~obsgraph.reasoning.llm.LLMClient` that answers repeated requests from disk.

    Args:
        inner: the client asked on a cache miss (it accounts for those calls itself).
        cache_dir: the cache folder (created when needed).
        ledger: when given, one cached :class:`~obsgraph.reasoning.llm.CallRecord` per hit.

    A hit returns the stored reply with ``cached=True``, ``latency_s=0`` and ``attempts=0``.
    Failed calls are not cached.
    """

    def __init__(self, inner: LLMClient, cache_dir: str | Path, ledger: Accounting | None = None) -> None:
        self._inner = inner
        self._cache_dir = Path(cache_dir)
        self._ledger = ledger

    @property
    def model(self) -> str:
        """The inner client's model."""
        return self._inner.model

    @property
    def cache_dir(self) -> Path:
        """The cache folder."""
        return self._cache_dir

    def __repr__(self) -> str:
        return f"CachedClient({self._inner!r}, cache_dir={str(self._cache_dir)!r})"

    def get_cache_path(self, request: LLMRequest) -> Path:
        """The file that holds (or would hold) the reply to ``request``."""
        digest = request_digest(request, self.model)
        return self._cache_dir / digest[:2] / f"{digest}.json"

    def has_cached(self, request: LLMRequest) -> bool:
        """Whether the reply to ``request`` is in the cache."""
        return self.get_cache_path(request).is_file()

    def complete(self, request: LLMRequest) -> LLMReply:
        """The cached reply to ``request``, or the inner client's (then stored)."""
        path = self.get_cache_path(request)
        if path.is_file():
            reply = self._read(path)
            if self._ledger is not None:
                self._ledger.add(CallRecord.from_reply(request, reply))
            return reply
        reply = self._inner.complete(request)
        entry = _CacheEntry(
            format=CACHE_FORMAT,
            version=1,
            digest=path.stem,
            model=reply.model,
            text=reply.text,
            input_tokens=reply.usage.input_tokens,
            output_tokens=reply.usage.output_tokens,
            usage_reported=reply.usage.reported,
        )
        _write_atomically(path, entry.model_dump_json(indent=1))
        return reply

    @staticmethod
    def _read(path: Path) -> LLMReply:
        try:
            entry = _CacheEntry.model_validate_json(path.read_bytes())
        except pydantic.ValidationError as exc:
            raise FormatError(
                f"{path}: not an LLM cache entry ({exc.error_count()} error(s): {exc.errors()[0]['msg']})"
            ) from exc
        if entry.digest != path.stem:
            raise FormatError(f"{path}: holds the entry of digest {entry.digest}, not {path.stem}")
        return LLMReply(
            text=entry.text,
            usage=LLMUsage(entry.input_tokens, entry.output_tokens, entry.usage_reported),
            model=entry.model,
            latency_s=0.0,
            cached=True,
            attempts=0,
        )


class RecordingClient:
    """An :class:`~obsgraph.reasoning.llm.LLMClient` that appends every answered call to a transcript.

    Args:
        inner: the client that answers (it accounts for its calls itself).
        transcript_path: the JSON-lines file appended to (created with its folder when needed).

    Failed calls raise as usual and are not recorded.
    """

    def __init__(self, inner: LLMClient, transcript_path: str | Path) -> None:
        self._inner = inner
        self._path = Path(transcript_path)
        self._lock = threading.Lock()

    @property
    def model(self) -> str:
        """The inner client's model."""
        return self._inner.model

    @property
    def transcript_path(self) -> Path:
        """The transcript file."""
        return self._path

    def __repr__(self) -> str:
        return f"RecordingClient({self._inner!r}, transcript_path={str(self._path)!r})"

    def complete(self, request: LLMRequest) -> LLMReply:
        """The inner client's reply to ``request``, after appending it to the transcript."""
        reply = self._inner.complete(request)
        entry = TranscriptEntry(
            digest=request_digest(request, self.model),
            prompt_name=request.prompt_name,
            prompt_hash=request.prompt_hash,
            client_model=self.model,
            model=reply.model,
            text=reply.text,
            input_tokens=reply.usage.input_tokens,
            output_tokens=reply.usage.output_tokens,
            usage_reported=reply.usage.reported,
            latency_s=reply.latency_s,
        )
        with self._lock:
            self._path.parent.mkdir(parents=True, exist_ok=True)
            with self._path.open("a", encoding="utf-8") as handle:
                handle.write(entry.model_dump_json() + "\n")
        return reply


def read_transcript(transcript_path: str | Path) -> list[TranscriptEntry]:
    """The entries of a JSON-lines transcript, in recorded order; raises :class:`FormatError`."""
    path = Path(transcript_path)
    if not path.is_file():
        raise FormatError(f"no LLM transcript at {path}")
    entries = []
    for line_number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if not line.strip():
            continue
        try:
            entries.append(TranscriptEntry.model_validate_json(line))
        except pydantic.ValidationError as exc:
            raise FormatError(f"{path}:{line_number}: not a transcript entry ({exc.errors()[0]['msg']})") from exc
    return entries


class ReplayClient:
    """An :class:`~obsgraph.reasoning.llm.LLMClient` that answers from a recorded transcript.

    Args:
        transcript_path: a transcript written by :class:`RecordingClient`.
        strict: True answers only requests whose digest was recorded. False also answers a
            request whose digest is unknown with the next unused recorded reply of the same prompt
            name (in recorded order), for runs whose prompts changed in details.
        model: the model to replay; None takes the transcript's only model.
        ledger: when given, one cached :class:`~obsgraph.reasoning.llm.CallRecord` per reply.

    A digest recorded several times (a request repeated in the recorded run) is answered with
    its recorded replies in order, then with the last one. Replies have ``cached=True``.

    Raises:
        FormatError: the transcript is missing or malformed.
        ConfigError: ``model`` is None and the transcript has no single model.
    """

    def __init__(
        self,
        transcript_path: str | Path,
        strict: bool = True,
        model: str | None = None,
        ledger: Accounting | None = None,
    ) -> None:
        self._path = Path(transcript_path)
        entries = read_transcript(self._path)
        if model is None:
            models = sorted({entry.client_model for entry in entries})
            if len(models) != 1:
                raise ConfigError(f"{self._path}: pass model=...; the transcript holds the models {models}")
            model = models[0]
        self._model = model
        self._strict = strict
        self._ledger = ledger
        self._entries = [entry for entry in entries if entry.client_model == model]
        self._by_digest: dict[str, list[int]] = defaultdict(list)
        self._by_prompt: dict[str, list[int]] = defaultdict(list)
        for index, entry in enumerate(self._entries):
            self._by_digest[entry.digest].append(index)
            self._by_prompt[entry.prompt_name].append(index)
        self._used: set[int] = set()
        self._lock = threading.Lock()

    @property
    def model(self) -> str:
        """The replayed model."""
        return self._model

    def __repr__(self) -> str:
        return f"ReplayClient({str(self._path)!r}, strict={self._strict}, model={self._model!r})"

    def has_reply(self, request: LLMRequest) -> bool:
        """Whether the transcript holds a reply to exactly ``request``."""
        return request_digest(request, self._model) in self._by_digest

    def complete(self, request: LLMRequest) -> LLMReply:
        """The recorded reply to ``request``; raises :class:`LLMError` naming the prompt when there is none."""
        digest = request_digest(request, self._model)
        with self._lock:
            index = self._find_index(digest, request.prompt_name)
            if index is None:
                mode = "strict" if self._strict else "non-strict"
                raise LLMError(
                    f"{self._path}: no recorded reply for prompt {request.prompt_name!r} "
                    f"(request digest {digest[:12]}, {mode} replay of model {self._model!r})"
                )
            self._used.add(index)
        reply = self._entries[index].to_reply()
        if self._ledger is not None:
            self._ledger.add(CallRecord.from_reply(request, reply))
        return reply

    def _find_index(self, digest: str, prompt_name: str) -> int | None:
        recorded = self._by_digest.get(digest)
        if recorded:
            return next((i for i in recorded if i not in self._used), recorded[-1])
        if self._strict:
            return None
        return next((i for i in self._by_prompt.get(prompt_name, ()) if i not in self._used), None)
