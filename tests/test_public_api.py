"""The public API surface: every module's ``__all__``, against tests/golden/public_api.json.

A failure means a public name was added, removed or moved. If that is intended, regenerate the
file with ``python tests/test_public_api.py`` and say so in the commit (a removed name breaks
users' code).
"""

from __future__ import annotations

import importlib
import json
import pkgutil
import sys
from pathlib import Path

import obsgraph

GOLDEN = Path(__file__).resolve().parent / "golden" / "public_api.json"


def public_api() -> dict[str, list[str]]:
    """``{module: sorted __all__}`` of every module of the package that declares one."""
    surface = {}
    for info in pkgutil.walk_packages(obsgraph.__path__, "obsgraph."):
        module = importlib.import_module(info.name)
        names = getattr(module, "__all__", None)
        if names is not None:
            surface[info.name] = sorted(names)
    return dict(sorted(surface.items()))


def test_the_public_api_is_the_golden_one() -> None:
    golden = json.loads(GOLDEN.read_text())
    current = public_api()
    added = {m: sorted(set(n) - set(golden.get(m, []))) for m, n in current.items()}
    removed = {m: sorted(set(n) - set(current.get(m, []))) for m, n in golden.items()}
    changes = [f"{m}: +{names}" for m, names in added.items() if names] + [
        f"{m}: -{names}" for m, names in removed.items() if names
    ]
    assert not changes, (
        "public API changed (regenerate with python tests/test_public_api.py if intended):\n" + "\n".join(changes)
    )


def test_every_public_name_exists() -> None:
    missing = [
        f"{m}.{n}" for m, names in public_api().items() for n in names if not hasattr(importlib.import_module(m), n)
    ]
    assert not missing


if __name__ == "__main__":
    GOLDEN.parent.mkdir(exist_ok=True)
    GOLDEN.write_text(json.dumps(public_api(), indent=1) + "\n")
    print(f"wrote {GOLDEN}", file=sys.stderr)
