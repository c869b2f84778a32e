"""Observers: a :class:`Sink` receives typed event records and never changes the run."""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

__all__ = ["Sink", "NullSink", "ListSink"]


@runtime_checkable
class Sink(Protocol):
    """Receives event records (frozen dataclasses defined by the module that emits them)."""

    def emit(self, event: Any) -> None:
        """Receive one event. Must not raise for event kinds it does not know."""


class NullSink:
    """A sink that drops every event."""

    def emit(self, event: Any) -> None:
        """Drop ``event``."""


class ListSink:
    """A sink that keeps every event in :attr:`events` (for tests and reports)."""

    def __init__(self) -> None:
        self.events: list[Any] = []

    def emit(self, event: Any) -> None:
        """Append ``event`` to :attr:`events`."""
        self.events.append(event)
