"""A scripted tour through every room of an embedded house, written as a recorded episode.

The tour is the EM-EQA-style input of the embedded suite: an agent that walks a fixed route and
records what it sees, with no task in mind. It visits the rooms in a greedy nearest-first order
(by geodesic distance), walks there in steps of at most ``step_length_m`` taking the rig's views at
every step, and looks around at each room's centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from obsgraph.core.actions import MoveTo
from obsgraph.core.checks import check_int
from obsgraph.envs.embedded.env import EmbeddedEnv
from obsgraph.envs.recorded.ours import EpisodeWriter

__all__ = ["TourConfig", "TourSummary", "plan_room_order", "record_tour"]


@dataclass(frozen=True, slots=True)
class TourConfig:
    """How the tour walks.

    Attributes:
        look_around_views: views taken while turning in place at each room's centre.
        max_steps_per_room: bound on the steps spent walking to one room.
        progress: show a progress bar.
    """

    look_around_views: int = 6
    max_steps_per_room: int = 40
    progress: bool = True

    def __post_init__(self) -> None:
        check_int("TourConfig", "look_around_views", self.look_around_views, at_least=0)
        check_int("TourConfig", "max_steps_per_room", self.max_steps_per_room, at_least=1)


@dataclass(frozen=True, slots=True)
class TourSummary:
    """What a recorded tour contains."""

    path: Path
    n_frames: int
    n_steps: int
    path_length_m: float
    rooms_visited: int


def plan_room_order(env: EmbeddedEnv) -> list[tuple[int, np.ndarray]]:
    """Rooms in greedy nearest-first geodesic order from the start room, with their targets.

    Returns ``(room index, target xy)`` pairs; rooms whose centre cannot be reached are skipped.
    """
    targets = {}
    for room in env.house.rooms:
        centre = np.asarray(room.interior_point_xy, dtype=np.float64)
        targets[room.index] = env.nav.snap_to_largest_component(centre)
    order = []
    current = env.position_xy
    remaining = dict(targets)
    while remaining:
        distances = {i: env.geodesic_distance(current, xy) for i, xy in remaining.items()}
        best = min(distances, key=lambda i: (distances[i], i))
        if not math.isfinite(distances[best]):
            break
        order.append((best, remaining.pop(best)))
        current = order[-1][1]
    return order


def record_tour(env: EmbeddedEnv, out: Path, config: TourConfig | None = None, overwrite: bool = False) -> TourSummary:
    """Walk the tour in ``env`` and write every view to the episode folder ``out``.

    The house's ground-truth table goes to ``ground_truth.json`` and the house seed, rig and
    renderer into the episode's metadata.
    """
    config = config or TourConfig()
    house = env.house
    rig = env.config.rig
    metadata = {
        "source": "obsgraph embedded tour",
        "house_seed": house.seed,
        "house": house.to_json_dict(),
        "rig": {
            "width": rig.width,
            "height": rig.height,
            "hfov_deg": rig.hfov_deg,
            "height_m": rig.height_m,
            "tilt_deg": rig.tilt_deg,
        },
    }
    writer = EpisodeWriter(
        out, rig.intrinsics, metadata=metadata, ground_truth=house.ground_truth().to_json_dict(), overwrite=overwrite
    )
    with writer:
        for obs in env.reset():
            writer.add(obs)
        order = plan_room_order(env)
        visited = 0
        # leave=None: kept on screen unless shown below another bar (a benchmark run's)
        bar = tqdm(order, desc="tour", unit="room", disable=not config.progress, leave=None)
        for _room_index, target in bar:
            for _ in range(config.max_steps_per_room):
                result = env.step(MoveTo(float(target[0]), float(target[1])))
                for obs in result.observations:
                    writer.add(obs)
                if np.linalg.norm(env.position_xy - target) < 1e-3:
                    break
            visited += 1
            heading = env.heading
            for k in range(config.look_around_views):
                yaw = heading + 2.0 * math.pi * (k + 1) / config.look_around_views
                writer.add(env.render_view(env.position_xy, yaw))
        n_frames = len(writer)
    return TourSummary(Path(out), n_frames, env.step_count, env.path_length_m, visited)
