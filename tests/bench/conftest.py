"""Fixtures of the benchmark tests."""

from __future__ import annotations

import pytest
from helpers.active_cases import SUITE

from obsgraph.envs.embedded.house import House, generate_house


@pytest.fixture(scope="module")
def house() -> House:
    """House 0 of the tiny active suite."""
    return generate_house(0, SUITE.house_config)
