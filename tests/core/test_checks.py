"""The config checks of core/checks.py: what each accepts and refuses, and their one message form."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from obsgraph.core.checks import check_choice, check_fraction, check_int, check_real, check_text
from obsgraph.core.errors import ConfigError


@pytest.mark.parametrize("value", [1, 5, np.int64(3), np.uint8(9)])
def test_check_int_accepts_integers_in_range(value: Any) -> None:
    check_int("C", "n", value, at_least=1, at_most=9)


@pytest.mark.parametrize(
    ("value", "shown"), [(0, "0"), (10, "10"), (True, "True"), (3.0, "3.0"), ("3", "'3'"), (None, "None")]
)
def test_check_int_refuses_others_naming_the_class_the_field_and_the_value(value: Any, shown: str) -> None:
    with pytest.raises(ConfigError) as refused:
        check_int("C", "n", value, at_least=1, at_most=9)
    assert str(refused.value) == f"C.n must be an integer in [1, 9], got {shown}"


def test_check_int_bounds_and_none() -> None:
    check_int("C", "n", None, at_least=0, or_none=True)
    check_int("C", "n", -(10**30))  # no bound: any integer
    with pytest.raises(ConfigError, match=r"^C\.n must be an integer >= 0 or None, got -1$"):
        check_int("C", "n", -1, at_least=0, or_none=True)
    with pytest.raises(ConfigError, match=r"^C\.n must be an integer <= 3, got 4$"):
        check_int("C", "n", 4, at_most=3)


@pytest.mark.parametrize("value", [0.5, 1, np.float32(0.25), np.float64(1.0)])
def test_check_real_accepts_numbers_in_range(value: Any) -> None:
    check_real("C", "x", value, low=0, high=1, low_open=True)


@pytest.mark.parametrize("value", [0, 0.0, 1.5, math.nan, math.inf, True, "0.5", None])
def test_check_real_refuses_out_of_range_nan_and_non_numbers(value: Any) -> None:
    with pytest.raises(ConfigError, match=r"^C\.x must be a number in \(0, 1\], got "):
        check_real("C", "x", value, low=0, high=1, low_open=True)


def test_check_real_infinity_only_where_allowed() -> None:
    with pytest.raises(ConfigError, match=r"^C\.x must be a finite number >= 0, got inf$"):
        check_real("C", "x", math.inf, low=0)
    check_real("C", "x", math.inf, low=0, finite=False)
    with pytest.raises(ConfigError, match=r"^C\.x must be a number > 0, got nan$"):
        check_real("C", "x", math.nan, low=0, low_open=True, finite=False)  # NaN never passes
    with pytest.raises(ConfigError, match=r"^C\.x must be a finite number, got -inf$"):
        check_real("C", "x", -math.inf)
    with pytest.raises(ConfigError, match=r"^C\.x must be a finite number < 2, got 2$"):
        check_real("C", "x", 2, high=2, high_open=True)
    check_real("C", "x", None, low=0, or_none=True)


def test_check_fraction_is_the_unit_interval() -> None:
    for value in (0.0, 0.5, 1.0):
        check_fraction("C", "p", value)
    with pytest.raises(ConfigError, match=r"^C\.p must be a number in \[0, 1\), got 1\.0$"):
        check_fraction("C", "p", 1.0, high_open=True)
    with pytest.raises(ConfigError, match=r"^C\.p must be a number in \[0, 1\], got -0\.1$"):
        check_fraction("C", "p", -0.1)


def test_check_choice_and_check_text() -> None:
    check_choice("C", "mode", "b", ("a", "b"))
    with pytest.raises(ConfigError, match=r"^C\.mode must be one of 'a', 'b', got 'c'$"):
        check_choice("C", "mode", "c", ("a", "b"))
    check_text("C", "name", "x")
    check_text("C", "name", None, or_none=True)
    for value in ("", 3, None):
        with pytest.raises(ConfigError, match=r"^C\.name must be a non-empty string, got "):
            check_text("C", "name", value)
