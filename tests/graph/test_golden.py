"""Golden files of the saved-graph format and of the plain JSON export (tests/golden/graph/).

A tiny embedded house (seed 7, two rooms) is toured with the numpy renderer at 96 × 72 and built
into a scene graph with the oracle detector and room classifier; its save (``graph.json``, and a
manifest of ``arrays.npz``: each array's shape, dtype, sum, minimum and maximum) and its plain
export must equal the golden files. A failure means the format changed: if that is intended,
regenerate them with ``python tests/graph/test_golden.py`` and say so in the commit.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from obsgraph.bench.graph_build import BuildConfig, build_scene_graph
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import HouseConfig, generate_house
from obsgraph.envs.embedded.render import RenderConfig
from obsgraph.envs.embedded.tour import TourConfig, record_tour
from obsgraph.envs.recorded import open_episode
from obsgraph.graph.io import ARRAYS_FILE, GRAPH_FILE, export_json

GOLDEN = Path(__file__).resolve().parents[1] / "golden" / "graph"
#: Relative tolerance of floats against the golden files (the files keep full precision).
FLOAT_RTOL = 1e-6


def _arrays_manifest(path: Path) -> dict[str, Any]:
    """Each array's shape, dtype and value summary (sum, min, max): the format and, coarsely, the content."""
    with np.load(path) as arrays:
        return {
            name: {
                "shape": list(arrays[name].shape),
                "dtype": str(arrays[name].dtype),
                **({"sum": float(a.sum()), "min": float(a.min()), "max": float(a.max())} if a.size else {}),
            }
            for name in sorted(arrays.files)
            if (a := arrays[name].astype(np.float64)) is not None
        }


def build_golden(work: Path) -> dict[str, Any]:
    """The documents the golden files hold, built in ``work``: ``graph.json``, the arrays'
    manifest and the plain export."""
    house = generate_house(7, HouseConfig(n_rooms=2, object_density=0.5))
    config = EmbeddedEnvConfig(rig=RigConfig(width=96, height=72), render=RenderConfig(backend="numpy"))
    with EmbeddedEnv(house, config) as env:
        record_tour(env, work / "tour", TourConfig(look_around_views=2, max_steps_per_room=4, progress=False))
    builder, _ = build_scene_graph(open_episode(work / "tour"), BuildConfig(room_classifier="oracle"), progress=False)
    builder.save(work / "graph")
    return {
        "graph.json": json.loads((work / "graph" / GRAPH_FILE).read_text()),
        "arrays.json": _arrays_manifest(work / "graph" / ARRAYS_FILE),
        "graph_plain.json": export_json(builder.graph),
    }


def _differences(golden: Any, built: Any, where: str = "") -> list[str]:
    """Where ``built`` differs from ``golden`` (floats within :data:`FLOAT_RTOL`)."""
    if isinstance(golden, dict) and isinstance(built, dict):
        found = [f"{where}: keys {sorted(set(golden) ^ set(built))}"] if set(golden) != set(built) else []
        return found + [d for k in golden if k in built for d in _differences(golden[k], built[k], f"{where}.{k}")]
    if isinstance(golden, list) and isinstance(built, list):
        if len(golden) != len(built):
            return [f"{where}: {len(built)} items, golden {len(golden)}"]
        return [d for i, (g, b) in enumerate(zip(golden, built)) for d in _differences(g, b, f"{where}[{i}]")]
    if isinstance(golden, float) or isinstance(built, float):
        if (
            isinstance(golden, (int, float))
            and isinstance(built, (int, float))
            and not isinstance(built, bool)
            and math.isclose(golden, built, rel_tol=FLOAT_RTOL, abs_tol=1e-9)
        ):
            return []
        return [f"{where}: {built!r}, golden {golden!r}"]
    return [] if golden == built else [f"{where}: {built!r}, golden {golden!r}"]


def test_saved_graph_and_plain_export_match_the_golden_files(tmp_path: Path) -> None:
    built = build_golden(tmp_path)
    for name, document in built.items():
        golden = json.loads((GOLDEN / name).read_text())
        differences = _differences(golden, document, name)
        assert not differences, (
            "format changed (regenerate with python tests/graph/test_golden.py if intended):\n"
            + "\n".join(differences[:20])
        )


def test_the_comparison_catches_a_changed_format() -> None:
    golden = {"nodes": [{"id": "O1", "center": [1.0, 2.0]}], "version": 1}
    assert not _differences(golden, {"nodes": [{"id": "O1", "center": [1.0, 2.0 + 1e-9]}], "version": 1})
    assert _differences(golden, {"nodes": [{"id": "O1", "center": [1.0, 2.1]}], "version": 1})
    assert _differences(golden, {"nodes": [{"id": "O1", "centre": [1.0, 2.0]}], "version": 1})
    assert _differences(golden, {"nodes": [], "version": 1})
    assert _differences(golden, {"nodes": [{"id": "O1", "center": [1.0, 2.0]}], "version": 2})


if __name__ == "__main__":
    import tempfile

    with tempfile.TemporaryDirectory() as work:
        GOLDEN.mkdir(exist_ok=True)
        for name, document in build_golden(Path(work)).items():
            (GOLDEN / name).write_text(json.dumps(document, indent=1, sort_keys=True) + "\n")
            print(f"wrote {GOLDEN / name}", file=sys.stderr)
