"""Typed errors of ObsGraph.

Every error the library raises on purpose derives from :class:`ObsGraphError`, so a caller can
catch the library's failures without catching programming errors.
"""

from __future__ import annotations

__all__ = [
    "ObsGraphError",
    "FormatError",
    "ConfigError",
    "BackendUnavailable",
    "NodeNotFound",
    "NavigationError",
    "TargetNotNavigable",
    "TargetUnreachable",
    "RenderError",
    "LLMError",
    "LLMReplyError",
    "LLMUnavailable",
]


class ObsGraphError(Exception):
    """Base class of every error raised by ObsGraph."""


class FormatError(ObsGraphError):
    """Input data (a file, a folder, a document) does not follow the expected format."""


class ConfigError(ObsGraphError, ValueError):
    """A configuration has an unknown key, a wrong type or an out-of-range value."""


class BackendUnavailable(ObsGraphError, ImportError):
    """An optional backend is not installed.

    The message names the exact install command, e.g. ``pip install 'obsgraph[openai]'``; a backend
    that no pip extra provides (Habitat) passes its own ``install`` instructions instead.
    """

    def __init__(self, backend: str, extra: str, detail: str = "", install: str | None = None) -> None:
        self.backend = backend
        self.extra = extra
        how = install or f"install it with pip install 'obsgraph[{extra}]'"
        message = f"{backend} is not available: {how}"
        if detail:
            message += f" ({detail})"
        super().__init__(message)


class NodeNotFound(ObsGraphError, KeyError):
    """A scene-graph node id does not exist in the graph."""

    def __str__(self) -> str:  # KeyError quotes its argument; keep the message readable
        return str(self.args[0]) if self.args else "node not found"


class NavigationError(ObsGraphError):
    """An action cannot be carried out by the environment."""


class TargetNotNavigable(NavigationError):
    """The requested target lies outside the navigable space (and could not be snapped)."""


class TargetUnreachable(NavigationError):
    """The requested target is navigable but not connected to the agent's position."""


class RenderError(ObsGraphError):
    """A renderer could not produce a frame."""


class LLMError(ObsGraphError):
    """A language-model call failed."""


class LLMUnavailable(LLMError):
    """The language-model service could not be reached or kept failing after all retries."""


class LLMReplyError(LLMError):
    """The model's reply could not be parsed or validated after all retries."""
