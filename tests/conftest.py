"""Shared test configuration: this folder is on the import path, so test modules can share
the helpers package (:mod:`helpers`); the fake ``habitat_sim`` package (tests/envs/fake_habitat_sim/,
a stand-in that also serves embedded houses) as a fixture for the environment and benchmark tests."""

from __future__ import annotations

import importlib
import sys
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import pytest

#: What the doctest collection (``--doctest-modules``) must not import as modules of their own: the
#: conftest files (two of one name) and the fake ``habitat_sim`` package, which the fixture below
#: puts on the path when a test asks for it.
collect_ignore_glob = ["conftest.py", "*/conftest.py", "envs/fake_habitat_sim/*"]

#: The folder holding the fake ``habitat_sim`` package.
FAKE_HABITAT_ROOT = Path(__file__).resolve().parent / "envs" / "fake_habitat_sim"


def _habitat_sim_modules() -> list[str]:
    return [name for name in sys.modules if name == "habitat_sim" or name.startswith("habitat_sim.")]


@pytest.fixture
def fake_habitat_sim(monkeypatch: pytest.MonkeyPatch) -> Iterator[ModuleType]:
    """The fake package imported as ``habitat_sim`` (its submodules, ``habitat_sim.standin`` among
    them, importable too), forgotten afterwards."""
    for name in _habitat_sim_modules():
        monkeypatch.delitem(sys.modules, name, raising=False)
    monkeypatch.syspath_prepend(str(FAKE_HABITAT_ROOT))
    module = importlib.import_module("habitat_sim")
    assert Path(module.__file__).is_relative_to(FAKE_HABITAT_ROOT)
    yield module
    for name in _habitat_sim_modules():
        sys.modules.pop(name, None)


def pytest_addoption(parser: pytest.Parser) -> None:
    """``--runslow``: also run the tests marked ``slow`` (the long fuzz, parallel and whole-house
    tests; CI runs them)."""
    parser.addoption("--runslow", action="store_true", default=False, help="also run the tests marked slow")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Skip the ``slow`` tests unless ``--runslow`` is given."""
    if config.getoption("--runslow"):
        return
    skip = pytest.mark.skip(reason="slow: run with --runslow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
