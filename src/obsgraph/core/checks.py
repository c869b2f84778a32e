"""The type tests and value checks the configs and records repeat.

**Type tests.** ``bool`` is a subclass of ``int`` in Python, so ``isinstance(True, int)`` holds; a
setting such as ``max_steps=True`` must still be refused. :func:`is_integer` and :func:`is_real`
say it once.

>>> is_integer(3), is_integer(True), is_integer(3.0)
(True, False, False)
>>> is_real(2.5), is_real(False), is_real("1")
(True, False, False)

**Config checks** (DESIGN §1.9). A config's ``__post_init__`` checks each setting with one of
:func:`check_int`, :func:`check_real`, :func:`check_fraction`, :func:`check_choice` and
:func:`check_text`. Each raises a :class:`~obsgraph.core.errors.ConfigError` worded in one way,
``"{owner}.{name} must be {what}, got {value}"``, so that every config's error names its class,
its field and the value given, and the CLI can name the flag instead of the field
(``obsgraph.cli.options.naming_flags``):

>>> check_int("TourConfig", "max_steps_per_room", 0, at_least=1)
Traceback (most recent call last):
...
obsgraph.core.errors.ConfigError: TourConfig.max_steps_per_room must be an integer >= 1, got 0

A number is never NaN, and is finite unless the check says ``finite=False`` (a limit that may be
``inf``, meaning none); a value of the wrong type (a ``bool``, a string, a float for an integer)
is refused with the same message. Checks across fields (``low <= high``) and of other shapes
stay in the configs, written out.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable
from typing import Any, NoReturn, TypeGuard

from obsgraph.core.errors import ConfigError

__all__ = ["check_choice", "check_fraction", "check_int", "check_real", "check_text", "is_integer", "is_real"]


def is_integer(value: Any) -> TypeGuard[int]:
    """Whether ``value`` is an integer (Python or NumPy) and not a ``bool``."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def is_real(value: Any) -> TypeGuard[float]:
    """Whether ``value`` is a real number (an integer or a float, Python or NumPy) and not a ``bool``."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def check_int(
    owner: str, name: str, value: Any, *, at_least: int | None = None, at_most: int | None = None, or_none: bool = False
) -> None:
    """Raise :class:`ConfigError` unless ``value`` is an integer (not a ``bool``) in
    ``[at_least, at_most]`` (either bound may be left out), or None where ``or_none``.

    Args:
        owner: the config class's name, e.g. ``"RigConfig"``.
        name: the field's name.
        value: the value given.
        at_least: the smallest value allowed, or None for no lower bound.
        at_most: the largest value allowed, or None for no upper bound.
        or_none: whether None is allowed too.

    >>> check_int("RigConfig", "views_per_step", 4, at_least=1)
    >>> check_int("HouseConfig", "n_rooms", 99, at_least=1, at_most=40, or_none=True)
    Traceback (most recent call last):
    ...
    obsgraph.core.errors.ConfigError: HouseConfig.n_rooms must be an integer in [1, 40] or None, got 99
    >>> check_int("DemoConfig", "seed", True, at_least=0)
    Traceback (most recent call last):
    ...
    obsgraph.core.errors.ConfigError: DemoConfig.seed must be an integer >= 0, got True
    """
    if value is None and or_none:
        return
    if is_integer(value) and (at_least is None or value >= at_least) and (at_most is None or value <= at_most):
        return
    _refuse(owner, name, value, "an integer" + _range(at_least, at_most, False, False), or_none)


def check_real(
    owner: str,
    name: str,
    value: Any,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    finite: bool = True,
    or_none: bool = False,
) -> None:
    """Raise :class:`ConfigError` unless ``value`` is a real number (an integer or a float, not a
    ``bool``, never NaN) between ``low`` and ``high`` (either may be left out), or None where
    ``or_none``.

    Args:
        owner: the config class's name, e.g. ``"RigConfig"``.
        name: the field's name.
        value: the value given.
        low: the lower bound, or None for none.
        high: the upper bound, or None for none.
        low_open: whether ``low`` itself is refused (``value > low``, not ``>=``).
        high_open: whether ``high`` itself is refused.
        finite: whether ``inf`` and ``-inf`` are refused; ``False`` for a limit that ``inf``
            turns off (with both bounds given, ``value`` is finite anyway).
        or_none: whether None is allowed too.

    >>> check_real("RigConfig", "hfov_deg", 90, low=10, high=170)
    >>> check_real("GraphQualityConfig", "room_iou", 2.0, low=0, high=1, low_open=True)
    Traceback (most recent call last):
    ...
    obsgraph.core.errors.ConfigError: GraphQualityConfig.room_iou must be a number in (0, 1], got 2.0
    >>> check_real("RenderConfig", "near_m", float("inf"), low=0, low_open=True)
    Traceback (most recent call last):
    ...
    obsgraph.core.errors.ConfigError: RenderConfig.near_m must be a finite number > 0, got inf
    >>> check_real("ObjectLayerConfig", "max_depth_m", float("inf"), low=0, low_open=True, finite=False)
    """
    if value is None and or_none:
        return
    if (
        is_real(value)
        and not math.isnan(value)
        and (not finite or math.isfinite(value))
        and (low is None or (value > low if low_open else value >= low))
        and (high is None or (value < high if high_open else value <= high))
    ):
        return
    bounded = low is not None and high is not None
    kind = "a finite number" if finite and not bounded else "a number"
    _refuse(owner, name, value, kind + _range(low, high, low_open, high_open), or_none)


def check_fraction(owner: str, name: str, value: Any, *, low_open: bool = False, high_open: bool = False) -> None:
    """Raise :class:`ConfigError` unless ``value`` is a number in ``[0, 1]`` (a probability, a
    share, a threshold); ``low_open`` / ``high_open`` refuse 0 / 1 themselves.

    >>> check_fraction("OracleConfig", "miss_rate", 0.1)
    >>> check_fraction("RoomLayerConfig", "likelihood_floor", 1.0, low_open=True, high_open=True)
    Traceback (most recent call last):
    ...
    obsgraph.core.errors.ConfigError: RoomLayerConfig.likelihood_floor must be a number in (0, 1), got 1.0
    """
    check_real(owner, name, value, low=0, high=1, low_open=low_open, high_open=high_open)


def check_choice(owner: str, name: str, value: Any, choices: Iterable[Any]) -> None:
    """Raise :class:`ConfigError` unless ``value`` is one of ``choices``.

    >>> check_choice("RenderConfig", "backend", "numpy", ("auto", "mujoco", "numpy"))
    >>> check_choice("RenderConfig", "backend", "opengl", ("auto", "mujoco", "numpy"))
    Traceback (most recent call last):
    ...
    obsgraph.core.errors.ConfigError: RenderConfig.backend must be one of 'auto', 'mujoco', 'numpy', got 'opengl'
    """
    options = tuple(choices)
    if value not in options:
        _refuse(owner, name, value, "one of " + ", ".join(repr(c) for c in options), False)


def check_text(owner: str, name: str, value: Any, *, or_none: bool = False) -> None:
    """Raise :class:`ConfigError` unless ``value`` is a non-empty string, or None where ``or_none``.

    >>> check_text("SamSegmenterConfig", "device", "cpu")
    >>> check_text("YoloWorldDetectorConfig", "weights_path", "", or_none=True)
    Traceback (most recent call last):
    ...
    obsgraph.core.errors.ConfigError: YoloWorldDetectorConfig.weights_path must be a non-empty string or None, got ''
    """
    if (value is None and or_none) or (isinstance(value, str) and value):
        return
    _refuse(owner, name, value, "a non-empty string", or_none)


def _range(low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    """`` in [low, high]``, `` >= low`` or `` <= high`` (the open forms with ``(``, ``)``, ``>``
    and ``<``), or nothing without bounds."""
    if low is not None and high is not None:
        return f" in {'(' if low_open else '['}{_number(low)}, {_number(high)}{')' if high_open else ']'}"
    if low is not None:
        return f" {'>' if low_open else '>='} {_number(low)}"
    if high is not None:
        return f" {'<' if high_open else '<='} {_number(high)}"
    return ""


def _number(bound: float) -> str:
    """A bound as a message writes it: ``1`` for ``1.0``, ``0.15``, ``4096``."""
    return f"{bound:g}" if isinstance(bound, float) else str(bound)


def _refuse(owner: str, name: str, value: Any, what: str, or_none: bool) -> NoReturn:
    """Raise the one message of the checks (module docstring)."""
    shown = str(value) if is_real(value) else repr(value)  # 2.0 and 0, not np.float64(2.0); 'text' quoted
    raise ConfigError(f"{owner}.{name} must be {what}{' or None' if or_none else ''}, got {shown}")
