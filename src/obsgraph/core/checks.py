"""The type tests the configs and records repeat: a number that is not a ``bool``.

``bool`` is a subclass of ``int`` in Python, so ``isinstance(True, int)`` holds; a setting such as
``max_steps=True`` must still be refused. These predicates say it once.

>>> is_integer(3), is_integer(True), is_integer(3.0)
(True, False, False)
>>> is_real(2.5), is_real(False), is_real("1")
(True, False, False)
"""

from __future__ import annotations

import numbers
from typing import Any, TypeGuard

__all__ = ["is_integer", "is_real"]


def is_integer(value: Any) -> TypeGuard[int]:
    """Whether ``value`` is an integer (Python or NumPy) and not a ``bool``."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def is_real(value: Any) -> TypeGuard[float]:
    """Whether ``value`` is a real number (an integer or a float, Python or NumPy) and not a ``bool``."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)
