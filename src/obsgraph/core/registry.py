"""Backends by name: the one place that makes detectors, embedders, reasoners and environments.

A :class:`Registry` holds the named backends of one kind. An entry is a name, a factory, a one-line
description and the pip extra the backend needs. The factory is either a callable or, usually, a
``"module:attribute"`` string. A string is imported only when the entry is used (:meth:`create`,
:meth:`get_factory`, :meth:`takes`), so this module imports nothing above ``core``, and a heavy
extra is imported only when its backend is built. Factories live beside their backends: small
functions or classmethods that take keyword settings, the plain data of the backend's config.

The registries, populated below with one line per backend:

=================== ====================================================================
registry            what :meth:`Registry.create` returns
=================== ====================================================================
:data:`DETECTORS`        a :class:`~obsgraph.perception.base.Detector`
:data:`CROP_EMBEDDERS`   an :class:`~obsgraph.perception.base.Embedder` of detection crops
:data:`TEXT_EMBEDDERS`   a callable of ``N`` texts to ``(N, D)`` vectors (the offline
                         reasoner's text similarity)
:data:`ROOM_CLASSIFIERS` a :class:`~obsgraph.perception.rooms.RoomClassifier`
:data:`SEGMENTERS`       a :class:`~obsgraph.core.segmentation.Segmenter`
:data:`REASONERS`        a :class:`~obsgraph.reasoning.reasoner.Reasoner`
:data:`ENVIRONMENTS`     an :class:`~obsgraph.envs.base.Environment`
=================== ====================================================================

Adding a backend is one new module holding it and its factory, and one ``register`` line here
(or, outside the package, one ``register`` call before the command line is parsed: the CLI's
``choices`` and help come from :meth:`Registry.names` and :meth:`Registry.describe`).

Settings. :meth:`Registry.create` passes its keyword settings to the factory, checked against
the factory's signature: an unknown setting (for a factory without ``**settings``) or a missing
required one is a :class:`~obsgraph.core.errors.ConfigError`. Composition roots offer context a
backend may need (the oracle detector's label table, a reasoner's visual answerer) only to the
factories that name it, which :meth:`Registry.takes` tells.

>>> SEGMENTERS.names()
('oracle', 'sam')
>>> SEGMENTERS.create("oracle", labels={3: "lamp"}).config.min_mask_area_px
10
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

import numpy as np
from numpy.typing import NDArray

from obsgraph.core.errors import BackendUnavailable, ConfigError
from obsgraph.core.segmentation import Segmenter

__all__ = [
    "CROP_EMBEDDERS",
    "DETECTORS",
    "ENVIRONMENTS",
    "REASONERS",
    "ROOM_CLASSIFIERS",
    "SEGMENTERS",
    "TEXT_EMBEDDERS",
    "Registry",
    "RegistryEntry",
    "TextEmbedFn",
]

T = TypeVar("T")

#: What a :data:`TEXT_EMBEDDERS` backend is: ``N`` texts to ``(N, D)`` vectors.
TextEmbedFn = Callable[[Sequence[str]], NDArray[np.floating[Any]]]

#: The parameter kinds a setting can be passed to by keyword.
_KEYWORD_KINDS = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)


@dataclass(frozen=True, slots=True)
class RegistryEntry:
    """One named backend of a :class:`Registry`.

    Attributes:
        name: the backend's name (what ``--detector NAME`` and friends take).
        factory: ``"module:attribute"`` (imported when the entry is used) or a callable taking
            keyword settings and returning the backend.
        description: one line for ``--help``.
        extra: the pip extra the backend needs (``"perception"``), None when the core install has
            everything.
        install: install instructions for a backend no pip extra provides (Habitat); None:
            ``pip install 'obsgraph[extra]'``.
    """

    name: str
    factory: str | Callable[..., Any]
    description: str
    extra: str | None = None
    install: str | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or self.name != self.name.strip() or " " in self.name:
            raise ConfigError(f"a backend name must be a non-empty word without spaces, got {self.name!r}")
        if isinstance(self.factory, str):
            module, _, attribute = self.factory.partition(":")
            if not module or not attribute or ":" in attribute:
                raise ConfigError(f"the factory of {self.name!r} must be 'module:attribute', got {self.factory!r}")
        elif not callable(self.factory):
            raise ConfigError(
                f"the factory of {self.name!r} must be 'module:attribute' or a callable, "
                f"got {type(self.factory).__name__}"
            )
        if not isinstance(self.description, str) or not self.description.strip() or "\n" in self.description:
            raise ConfigError(f"the description of {self.name!r} must be one non-empty line")
        for label, value in (("extra", self.extra), ("install", self.install)):
            if value is not None and (not isinstance(value, str) or not value):
                raise ConfigError(f"the {label} of {self.name!r} must be None or a non-empty string, got {value!r}")

    @property
    def module(self) -> str | None:
        """The module a string factory lives in (None for a callable factory)."""
        return self.factory.partition(":")[0] if isinstance(self.factory, str) else None

    @property
    def install_hint(self) -> str | None:
        """How to install what the backend needs, or None when the core install has it."""
        if self.install is not None:
            return self.install
        return None if self.extra is None else f"pip install 'obsgraph[{self.extra}]'"


class Registry(Generic[T]):
    """The named backends of one kind (module docstring), in registration order.

    Args:
        kind: what the backends are, for messages (``"detector"``).

    >>> colours = Registry[str]("colour")
    >>> colours.register("red", lambda shade="dark": f"{shade} red", "a red")
    >>> colours.create("red", shade="light"), colours.names()
    ('light red', ('red',))
    >>> colours.create("blue")
    Traceback (most recent call last):
    ...
    obsgraph.core.errors.ConfigError: unknown colour 'blue'; known: red
    """

    def __init__(self, kind: str) -> None:
        if not isinstance(kind, str) or not kind:
            raise ConfigError(f"a registry kind must be a non-empty string, got {kind!r}")
        self.kind = kind
        self._entries: dict[str, RegistryEntry] = {}

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, names={list(self._entries)})"

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def register(
        self,
        name: str,
        factory: str | Callable[..., T],
        description: str,
        *,
        extra: str | None = None,
        install: str | None = None,
    ) -> None:
        """Add a backend (:class:`RegistryEntry` has the meaning of each argument). Nothing is
        imported.

        Raises:
            ConfigError: the name is taken, or an argument is malformed.
        """
        entry = RegistryEntry(name, factory, description, extra, install)
        if name in self._entries:
            raise ConfigError(
                f"a {self.kind} named {name!r} is already registered "
                f"({self._entries[name].factory!r}); unregister it first"
            )
        self._entries[name] = entry

    def unregister(self, name: str) -> RegistryEntry:
        """Remove the backend ``name`` and return its entry.

        Raises:
            ConfigError: no such backend.
        """
        entry = self.get_entry(name)
        del self._entries[name]
        return entry

    @contextmanager
    def registered(
        self,
        name: str,
        factory: str | Callable[..., T],
        description: str,
        *,
        extra: str | None = None,
        install: str | None = None,
    ) -> Iterator[RegistryEntry]:
        """Register a backend for the duration of a ``with`` block (tests, plug-ins), then
        unregister it; yields its entry.

        Raises:
            ConfigError: as :meth:`register`.
        """
        self.register(name, factory, description, extra=extra, install=install)
        try:
            yield self._entries[name]
        finally:
            self._entries.pop(name, None)

    def names(self) -> tuple[str, ...]:
        """The registered names, in registration order (the first is usually the default)."""
        return tuple(self._entries)

    def get_entry(self, name: str) -> RegistryEntry:
        """The entry of ``name``.

        Raises:
            ConfigError: unknown name (the message lists the known ones).
        """
        entry = self._entries.get(name)
        if entry is None:
            raise ConfigError(f"unknown {self.kind} {name!r}; known: {', '.join(self._entries) or '(none)'}")
        return entry

    def describe(self, default: str | None = None) -> str:
        """One line for ``--help``: each ``name: description``, the extra it needs and whether it is
        ``default``, separated by semicolons (nothing is imported).

        >>> SEGMENTERS.describe(default="oracle").split("; ")[0]
        'oracle: ground-truth instance ids, for embedded houses and simulators (default)'
        """
        parts = []
        for entry in self._entries.values():
            text = f"{entry.name}: {entry.description}"
            if entry.extra is not None:
                text += f" [{entry.extra}]"
            if entry.name == default:
                text += " (default)"
            parts.append(text)
        return "; ".join(parts)

    def get_factory(self, name: str) -> Callable[..., T]:
        """The factory of ``name``, its module imported now if it is a string.

        Raises:
            ConfigError: unknown name; the entry's module or attribute does not exist.
            BackendUnavailable: importing the module failed on a missing package (the message
                names the extra to install).
        """
        entry = self.get_entry(name)
        if not isinstance(entry.factory, str):
            return entry.factory
        module_name, _, attribute = entry.factory.partition(":")
        try:
            module = importlib.import_module(module_name)
        except BackendUnavailable:
            raise
        except ImportError as exc:
            missing = exc.name or ""
            if missing and (module_name == missing or module_name.startswith(missing + ".")):
                raise ConfigError(
                    f"{self.kind} {name!r}: its module {module_name!r} cannot be imported: {exc}"
                ) from exc
            if entry.install_hint is None:
                raise
            raise BackendUnavailable(
                f"the {self.kind} {name!r}", entry.extra or "", str(exc), install=entry.install
            ) from exc
        try:
            factory: Callable[..., T] = getattr(module, attribute)
        except AttributeError as exc:
            raise ConfigError(f"{self.kind} {name!r}: {module_name} has no {attribute!r}") from exc
        if not callable(factory):
            raise ConfigError(f"{self.kind} {name!r}: {entry.factory} is not callable")
        return factory

    def takes(self, name: str, setting: str) -> bool:
        """Whether the factory of ``name`` names the keyword ``setting`` (one caught by
        ``**settings`` does not count): what a composition root asks before offering context.

        Raises:
            ConfigError, BackendUnavailable: as :meth:`get_factory`.
        """
        parameter = _signature(self.get_factory(name)).parameters.get(setting)
        return parameter is not None and parameter.kind in _KEYWORD_KINDS

    def create(self, name: str, /, **settings: Any) -> T:
        """Build the backend ``name`` with keyword ``settings``.

        Raises:
            ConfigError: unknown name (the message lists the known ones), a setting the factory
                does not take, a required one missing, or the factory's own refusal.
            BackendUnavailable: the backend's extra is not installed.
        """
        factory = self.get_factory(name)
        _check_settings(self.kind, name, _signature(factory), settings)
        return factory(**settings)

    def create_given(self, name: str, /, context: Mapping[str, Any], **settings: Any) -> T:
        """Build the backend ``name`` with ``settings`` and those entries of ``context`` its factory
        names (:meth:`takes`): what a caller can offer every backend of a kind (the label table,
        the room types) without knowing which ones read it.

        Raises:
            ConfigError: as :meth:`create` (e.g. a required setting is in neither).
            BackendUnavailable: the backend's extra is not installed.
        """
        offered = {key: value for key, value in self.named_in(name, context).items() if key not in settings}
        return self.create(name, **offered, **settings)

    def named_in(self, name: str, context: Mapping[str, Any]) -> dict[str, Any]:
        """The entries of ``context`` whose keys the factory of ``name`` names (:meth:`takes`).

        Raises:
            ConfigError, BackendUnavailable: as :meth:`get_factory`.
        """
        return {key: value for key, value in context.items() if self.takes(name, key)}


def _signature(factory: Callable[..., Any]) -> inspect.Signature:
    try:
        return inspect.signature(factory)
    except (TypeError, ValueError):  # some builtins have none: anything goes
        return inspect.Signature([inspect.Parameter("settings", inspect.Parameter.VAR_KEYWORD)])


def _check_settings(kind: str, name: str, signature: inspect.Signature, settings: dict[str, Any]) -> None:
    """Raise :class:`ConfigError` unless ``settings`` bind to ``signature`` by keyword."""
    parameters = signature.parameters.values()
    named = [p for p in parameters if p.kind in _KEYWORD_KINDS]
    positional = [p.name for p in parameters if p.kind is inspect.Parameter.POSITIONAL_ONLY and p.default is p.empty]
    if positional:
        raise ConfigError(
            f"{kind} {name!r}: its factory needs positional arguments {positional}; a factory takes keyword settings"
        )
    if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters):
        unknown = sorted(set(settings) - {p.name for p in named})
        if unknown:
            known = ", ".join(p.name for p in named) or "none"
            raise ConfigError(f"{kind} {name!r} has no setting(s) {unknown}; its settings: {known}")
    missing = [p.name for p in named if p.default is p.empty and p.name not in settings]
    if missing:
        raise ConfigError(f"{kind} {name!r} needs the setting(s) {missing}")


# ------------------------------------------------------------------------------ the registries

#: Detectors: an observation to its detections.
DETECTORS: Registry[Any] = Registry("detector")
DETECTORS.register(
    "oracle",
    "obsgraph.perception.oracle:make_oracle_detector",
    "ground-truth instance ids and their label table, for embedded tours and simulators",
)
DETECTORS.register(
    "yolo-world",
    "obsgraph.perception.yolo:make_yolo_world_detector",
    "the learned open-vocabulary detector: YOLO-World boxes, SAM or depth-band masks, for frames without instance ids",
    extra="perception",
)

#: Crop embedders: detection crops to vectors (the object layer's visual similarity).
CROP_EMBEDDERS: Registry[Any] = Registry("crop embedder")
CROP_EMBEDDERS.register(
    "histogram",
    "obsgraph.perception.embedders:make_histogram_embedder",
    "colour histograms over a grid plus the detector's label, no weights",
)
CROP_EMBEDDERS.register(
    "clip",
    "obsgraph.perception.clip:make_clip_embedder",
    "open_clip image embeddings from local weights",
    extra="perception",
)

#: Text embedders: the offline reasoner's text similarity.
TEXT_EMBEDDERS: Registry[TextEmbedFn] = Registry("text embedder")
TEXT_EMBEDDERS.register(
    "minilm",
    "obsgraph.perception.text:make_minilm_text_embedder",
    "all-MiniLM-L6-v2 sentence embeddings, bundled weights",
    extra="embedded",
)
TEXT_EMBEDDERS.register("words", "obsgraph.perception.text:HashedWordEmbedder", "bags of hashed words, needs no model")

#: Room classifiers: a view's room types and its objects' room likelihoods.
ROOM_CLASSIFIERS: Registry[Any] = Registry("room classifier")
ROOM_CLASSIFIERS.register(
    "oracle", "obsgraph.perception.rooms:make_oracle_room_classifier", "each instance's ground-truth room type"
)
ROOM_CLASSIFIERS.register(
    "minilm",
    "obsgraph.perception.rooms:make_minilm_room_classifier",
    "MiniLM similarity of the object labels to room descriptions",
    extra="embedded",
)

#: Segmenters: the mask of the object a description names (view refinement).
SEGMENTERS: Registry[Segmenter] = Registry("segmenter")
SEGMENTERS.register(
    "oracle",
    "obsgraph.perception.segmentation:make_oracle_segmenter",
    "ground-truth instance ids, for embedded houses and simulators",
)
SEGMENTERS.register(
    "sam",
    "obsgraph.perception.segmentation:make_sam_segmenter",
    "SAM grounded by YOLO-World boxes, from local weights",
    extra="perception",
)

#: Reasoners: the queries of retrieval, exploration and answering.
REASONERS: Registry[Any] = Registry("reasoner")
REASONERS.register(
    "offline",
    "obsgraph.reasoning.offline:make_offline_reasoner",
    "text similarity and rules, no network; eyes from a visual answerer",
)
REASONERS.register(
    "openai",
    "obsgraph.reasoning.openai_client:make_openai_reasoner",
    "a VLM on an OpenAI-compatible server, key from OPENAI_API_KEY",
    extra="openai",
)

#: Environments: where an agent moves and observes.
ENVIRONMENTS: Registry[Any] = Registry("environment")
ENVIRONMENTS.register(
    "embedded", "obsgraph.envs.embedded.env:make_embedded_env", "a generated house, rendered by MuJoCo or numpy"
)
ENVIRONMENTS.register(
    "habitat",
    "obsgraph.envs.habitat:make_habitat_env",
    "an HM3D scene rendered by habitat-sim",
    extra="habitat",
    install="install habitat-sim with conda or from source (it is not on PyPI): "
    "conda install habitat-sim headless -c conda-forge -c aihabitat",
)
