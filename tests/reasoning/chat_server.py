"""A scripted local chat-completions server for the LLM client tests.

``ChatServer`` listens on ``127.0.0.1`` (a free port) in a background thread and answers
``POST /v1/chat/completions`` with the next scripted behaviour: a chat-completion reply, an
error status (optionally with ``Retry-After``), a stalled connection or a raw body. It records
every request it receives (headers and JSON body) for the test to inspect.
"""

from __future__ import annotations

import contextlib
import json
import threading
from collections import deque
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any


@dataclass(frozen=True, slots=True)
class Reply:
    """Answer 200 with a chat completion whose message content is ``content``."""

    content: str
    prompt_tokens: int = 11
    completion_tokens: int = 7
    include_usage: bool = True
    model: str = "served-model"


@dataclass(frozen=True, slots=True)
class Status:
    """Answer HTTP ``code`` with an OpenAI-style error body; ``retry_after`` sets that header."""

    code: int
    message: str = "scripted failure"
    retry_after: str | None = None


@dataclass(frozen=True, slots=True)
class Stall:
    """Hold the connection ``seconds`` (or until the server closes) before answering 200."""

    seconds: float


@dataclass(frozen=True, slots=True)
class RawBody:
    """Answer 200 with ``body`` as the response, as is."""

    body: bytes


Behaviour = Reply | Status | Stall | RawBody


@dataclass(frozen=True, slots=True)
class Received:
    """One request the server got."""

    method: str
    path: str
    headers: dict[str, str]
    body: dict[str, Any]


class ChatServer:
    """The server; use as a context manager. Behaviours are used in order, then ``default``."""

    def __init__(self, default: Behaviour | None = None) -> None:
        self.default = default
        self._script: deque[Behaviour] = deque()
        self._received: list[Received] = []
        self._lock = threading.Lock()
        self._closing = threading.Event()
        self._httpd = ThreadingHTTPServer(("127.0.0.1", 0), self._handler_class())
        self._thread = threading.Thread(target=self._httpd.serve_forever, args=(0.02,), name="chat-server", daemon=True)

    @property
    def base_url(self) -> str:
        """The OpenAI-style API root, ``http://127.0.0.1:<port>/v1``."""
        return f"http://127.0.0.1:{self._httpd.server_address[1]}/v1"

    @property
    def received(self) -> list[Received]:
        """Requests received so far, in arrival order."""
        with self._lock:
            return list(self._received)

    def enqueue(self, *behaviours: Behaviour) -> None:
        """Append behaviours to the script."""
        with self._lock:
            self._script.extend(behaviours)

    def __enter__(self) -> ChatServer:
        self._thread.start()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self._closing.set()
        self._httpd.shutdown()
        self._httpd.server_close()
        self._thread.join(timeout=5)

    def _next(self) -> Behaviour:
        with self._lock:
            if self._script:
                return self._script.popleft()
        if self.default is not None:
            return self.default
        return Status(418, "the test script has no behaviour left")

    def _handler_class(self) -> type[BaseHTTPRequestHandler]:
        server = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, format: str, *args: Any) -> None:
                """Keep test output clean."""

            def do_POST(self) -> None:
                length = int(self.headers.get("Content-Length", "0"))
                raw = self.rfile.read(length)
                body = json.loads(raw) if raw else {}
                with server._lock:
                    server._received.append(Received("POST", self.path, dict(self.headers.items()), body))
                if self.path != "/v1/chat/completions":
                    self._send_json(404, {"error": {"message": f"no route {self.path}", "type": "not_found"}})
                    return
                behaviour = server._next()
                if isinstance(behaviour, Stall):
                    server._closing.wait(behaviour.seconds)
                    behaviour = Reply("late")
                with contextlib.suppress(BrokenPipeError, ConnectionResetError):  # a client past its timeout
                    self._answer(behaviour, body)

            def _answer(self, behaviour: Behaviour, body: dict[str, Any]) -> None:
                if isinstance(behaviour, Reply):
                    completion: dict[str, Any] = {
                        "id": "chatcmpl-test",
                        "object": "chat.completion",
                        "created": 1700000000,
                        "model": behaviour.model,
                        "choices": [
                            {
                                "index": 0,
                                "message": {"role": "assistant", "content": behaviour.content},
                                "finish_reason": "stop",
                            }
                        ],
                    }
                    if behaviour.include_usage:
                        completion["usage"] = {
                            "prompt_tokens": behaviour.prompt_tokens,
                            "completion_tokens": behaviour.completion_tokens,
                            "total_tokens": behaviour.prompt_tokens + behaviour.completion_tokens,
                        }
                    self._send_json(200, completion)
                elif isinstance(behaviour, Status):
                    headers = {"Retry-After": behaviour.retry_after} if behaviour.retry_after is not None else {}
                    error = {"error": {"message": behaviour.message, "type": "scripted", "code": behaviour.code}}
                    self._send_json(behaviour.code, error, headers)
                elif isinstance(behaviour, RawBody):
                    self._send_bytes(200, behaviour.body, {})

            def _send_json(self, code: int, payload: dict[str, Any], headers: dict[str, str] | None = None) -> None:
                self._send_bytes(code, json.dumps(payload).encode("utf-8"), headers or {})

            def _send_bytes(self, code: int, data: bytes, headers: dict[str, str]) -> None:
                self.send_response(code)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(data)))
                for name, value in headers.items():
                    self.send_header(name, value)
                self.end_headers()
                self.wfile.write(data)

        return Handler
