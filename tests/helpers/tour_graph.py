"""A small saved scene graph from the embedded world, shared by the export tests
(tests/graph/test_export.py, tests/cli/test_export_cli.py): a two-room house (seed 7) toured by a
64 × 48 rig with the numpy renderer and built with the oracle detector and room classifier, as
the golden graph of tests/graph/test_golden.py is at 96 × 72. About a second."""

from __future__ import annotations

from pathlib import Path

from obsgraph.bench.graph_build import BuildConfig, build_scene_graph
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import HouseConfig, generate_house
from obsgraph.envs.embedded.render import RenderConfig
from obsgraph.envs.embedded.tour import TourConfig, record_tour
from obsgraph.envs.recorded import open_episode

__all__ = ["saved_tour_graph"]


def saved_tour_graph(work: Path) -> Path:
    """Record the tour in ``work / "tour"``, build its graph and save it (a builder save, with
    its images) to ``work / "graph"``, which is returned."""
    house = generate_house(7, HouseConfig(n_rooms=2, object_density=0.5))
    config = EmbeddedEnvConfig(rig=RigConfig(width=64, height=48), render=RenderConfig(backend="numpy"))
    with EmbeddedEnv(house, config) as env:
        record_tour(env, work / "tour", TourConfig(look_around_views=2, max_steps_per_room=4, progress=False))
    builder, _ = build_scene_graph(open_episode(work / "tour"), BuildConfig(room_classifier="oracle"), progress=False)
    builder.save(work / "graph")
    return work / "graph"
