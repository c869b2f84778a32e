"""Frames per second of the embedded renderers (MuJoCo and numpy) on one house.

Usage: ``python benchmarks/render.py [--frames N] [--seed S]``

Builds one generated house (``generate_house(seed).boxes()``) and renders ``N`` frames, after 3
warm-up frames, at random free-standing camera poses (1.25 m high, pitch -14..+6 deg, horizontal
FOV 90 deg) at 320x240 and 640x480 with both backends. Prints a table: build time (including the
GL context), median wall-clock ms per frame, frames per second, and median process CPU ms per
frame (all threads; the stable figure on a shared machine).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from obsgraph.core import BackendUnavailable, Intrinsics, Pose, RenderError, camera_pose_from_yaw_pitch
from obsgraph.envs.embedded.house import House, generate_house
from obsgraph.envs.embedded.render import RenderConfig, make_renderer
from obsgraph.envs.embedded.scene import SceneBox

CAMERA_HEIGHT_M = 1.25
CLEARANCE_M = 0.3
RESOLUTIONS = ((320, 240), (640, 480))
WARMUP_FRAMES = 3


@dataclass(frozen=True, slots=True)
class Timing:
    """One benchmark row: a backend at a resolution."""

    backend: str
    width: int
    height: int
    build_s: float
    wall_ms: float
    cpu_ms: float


def free_poses(house: House, count: int, rng: np.random.Generator) -> list[Pose]:
    """Camera poses inside a room, at least ``CLEARANCE_M`` from every obstacle footprint."""
    footprints = np.array(house.obstacle_footprints(), dtype=np.float64).reshape(-1, 4)
    x0, y0, x1, y1 = house.bounds_xy
    poses: list[Pose] = []
    while len(poses) < count:
        xy = rng.uniform([x0, y0], [x1, y1])
        gap = np.maximum(np.maximum(footprints[:, :2] - xy, xy - footprints[:, 2:]), 0.0)
        if house.room_at(xy) is not None and np.all(np.hypot(gap[:, 0], gap[:, 1]) >= CLEARANCE_M):
            yaw = rng.uniform(-math.pi, math.pi)
            pitch = math.radians(rng.uniform(-14.0, 6.0))
            poses.append(camera_pose_from_yaw_pitch([xy[0], xy[1], CAMERA_HEIGHT_M], yaw, pitch))
    return poses


def time_backend(backend: str, boxes: Sequence[SceneBox], poses: Sequence[Pose], width: int, height: int) -> Timing:
    """Build one renderer and time it on ``poses`` after the warm-up frames."""
    intrinsics = Intrinsics.from_hfov(width, height, 90.0)
    start = time.perf_counter()
    renderer = make_renderer(boxes, RenderConfig(backend=backend))  # type: ignore[arg-type]  # "mujoco" or "numpy"
    build_s = time.perf_counter() - start
    with renderer:
        for pose in poses[:WARMUP_FRAMES]:
            renderer.render(pose, intrinsics)
        wall, cpu = [], []
        for pose in poses[WARMUP_FRAMES:]:
            wall_start, cpu_start = time.perf_counter(), time.process_time()
            renderer.render(pose, intrinsics)
            wall.append(time.perf_counter() - wall_start)
            cpu.append(time.process_time() - cpu_start)
    return Timing(backend, width, height, build_s, 1e3 * statistics.median(wall), 1e3 * statistics.median(cpu))


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=20, help="timed frames per backend and resolution (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="house and pose seed (default 0)")
    args = parser.parse_args(argv)
    if args.frames < 1:
        parser.error("--frames must be at least 1")
    house = generate_house(args.seed)
    boxes = house.boxes()
    poses = free_poses(house, WARMUP_FRAMES + args.frames, np.random.default_rng(args.seed))
    print(
        f"house: generate_house({args.seed}), {len(house.rooms)} rooms, {len(boxes)} boxes; "
        f"{args.frames} frames after {WARMUP_FRAMES} warm-up; "
        f"{os.cpu_count()} CPUs; MUJOCO_GL={os.environ.get('MUJOCO_GL', 'unset (the renderer sets egl)')}"
    )
    print(f"{'backend':<8} {'resolution':>10} {'build s':>8} {'wall ms/frame':>14} {'fps':>6} {'CPU ms/frame':>13}")
    for width, height in RESOLUTIONS:
        for backend in ("mujoco", "numpy"):
            try:
                row = time_backend(backend, boxes, poses, width, height)
            except (BackendUnavailable, RenderError) as exc:
                print(f"{backend:<8} {f'{width}x{height}':>10}  unavailable: {exc}")
                continue
            print(
                f"{row.backend:<8} {f'{row.width}x{row.height}':>10} {row.build_s:>8.2f} {row.wall_ms:>14.1f} "
                f"{1e3 / row.wall_ms:>6.1f} {row.cpu_ms:>13.1f}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
