"""Statistics of the embedded houses of a preset, beside the scan datasets the paper was evaluated on.

Usage: ``python benchmarks/house_stats.py [--preset default|hm3d|both] [--houses N] [--first-seed S]
[--timing-frames N] [--fusion-frames N] [--no-timing]``

For ``N`` houses of each preset (default: the 10 development houses, seeds 3000–3009, of both the
``default`` and the ``hm3d`` preset, :meth:`~obsgraph.envs.embedded.house.HouseConfig.preset`) it
prints, house by house as it goes and then as a table:

- rooms per house, objects per house and per room (mean, median), categories per house, the share
  of L-shaped rooms and of rooms in an open-plan region (rooms with an open-plan opening,
  :attr:`~obsgraph.envs.embedded.house.DoorwaySpec.is_open_plan`), and the generation time (process
  CPU seconds, the stable figure on a shared machine);
- object sizes in pixels at a typical distance: every object alone (no occlusion) in the camera of
  a 640×480, 120° hfov rig (:class:`~obsgraph.envs.embedded.env.RigConfig` intrinsics) standing
  1.5 m high (the rig's height) 2 m in front of the object's centre, horizontally along its front
  (or 0.5 m in front of its bounding box when that is farther: a car, a bed), looking at its centre;
  pixels counted by the exact numpy ray caster on the crop of the frame the object covers;
- the share of objects below the visual oracle's presence, colour and state pixel thresholds
  (:class:`~obsgraph.envs.embedded.visual_oracle.VisualOracleConfig`) at that distance. The oracle
  counts pixels at the answering model's resolution, a view shrunk to a longer side of 360 px, so
  the 640×480 areas are scaled by (360 / 640)² before the comparison; the state share is over
  the objects that have a state.

The HM3D-Semantics, ScanNet and Matterport3D figures beside them are *quoted* from the HM3DSem
paper (Table 1), not measured: HM3DSem 142,646 objects in 3,100 rooms of 216 scenes (≈14.4 rooms a
scene, ≈46 objects a room), ScanNet and Matterport3D ≈24–25 objects a room.

Timing (``--no-timing`` skips it), on the first house of each preset: one 640×480 rig frame
(tilted −30°, random navigable poses) with the numpy ray caster and with MuJoCo
(``MUJOCO_GL=egl`` unless set) when a GL context can be made: wall-clock ms, median and p90 over
``--timing-frames`` frames, and the median process CPU ms (all threads: Mesa llvmpipe renders on
several); and the object-layer fusion of one frame as
``benchmarks/graph_update.py`` times it (oracle detections, colour-histogram crop embeddings,
:meth:`~obsgraph.graph.objects.ObjectLayer.update` at voxel 0.025 m, process CPU time, BLAS pools
at one thread) over the first ``--fusion-frames`` frames of a walk through the rooms.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import statistics
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from obsgraph.core import (
    BackendUnavailable,
    Intrinsics,
    Pose,
    RenderError,
    camera_pose_from_yaw_pitch,
)
from obsgraph.core.actions import MoveTo
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import (
    HOUSE_PRESETS,
    House,
    HouseConfig,
    ObjectSpec,
    generate_house,
)
from obsgraph.envs.embedded.render import RenderConfig, make_renderer
from obsgraph.envs.embedded.render_numpy import NumpyBoxRenderer
from obsgraph.envs.embedded.tour import plan_room_order
from obsgraph.envs.embedded.visual_oracle import VisualOracleConfig
from obsgraph.graph.objects import ObjectLayer, ObjectLayerConfig
from obsgraph.perception.embedders import ColorHistogramEmbedder
from obsgraph.perception.oracle import OracleDetector

#: The development houses.
DEV_SEEDS = tuple(range(3000, 3010))
#: The camera the sizes are measured with: 640×480, 120° hfov, 1.5 m high (tilt only to aim).
RIG = RigConfig(width=640, height=480, hfov_deg=120.0, height_m=1.5, tilt_deg=-30.0)
#: Horizontal distance from the object's centre to the camera (metres).
DISTANCE_M = 2.0
#: The least gap between the camera and the object's bounding box (metres).
MIN_GAP_M = 0.5
#: Voxel edge of the object layer (the embedded setting; a 640×480, 120° pixel covers ~1.1 cm at 2 m).
VOXEL_SIZE_M = 0.025
#: Steps walked towards one room before moving on to the next.
MAX_STEPS_PER_ROOM = 40

#: Quoted (HM3DSem paper, Table 1), not measured: ``(rooms a scene, objects a room)``.
QUOTED: tuple[tuple[str, str, str], ...] = (
    ("HM3DSem", f"{3100 / 216:.1f}", f"{142646 / 3100:.0f}"),
    ("ScanNet", "-", "24-25"),
    ("MP3D", "-", "24-25"),
)


@dataclass(frozen=True, slots=True)
class HouseStats:
    """What one house holds and how large its objects look (module docstring).

    Attributes:
        seed: the house seed.
        rooms: rooms of the house.
        objects_per_room: objects of each room, by room index.
        categories: distinct object categories.
        l_shaped: rooms with more than 4 corners.
        open_plan: rooms with an open-plan opening.
        generation_s: process CPU seconds :func:`generate_house` took.
        pixels: pixels of each object at 640×480, 2 m (instance id order).
        has_state: whether each object has a state (same order).
    """

    seed: int
    rooms: int
    objects_per_room: tuple[int, ...]
    categories: int
    l_shaped: int
    open_plan: int
    generation_s: float
    pixels: tuple[int, ...]
    has_state: tuple[bool, ...]


def sizing_pose(o: ObjectSpec) -> Pose:
    """The rig camera 2 m in front of ``o`` (module docstring), looking at the centre of its box."""
    centre = (np.asarray(o.bbox_min) + np.asarray(o.bbox_max)) / 2.0
    front = np.array([math.cos(o.yaw), math.sin(o.yaw)])
    half = (np.asarray(o.bbox_max[:2]) - np.asarray(o.bbox_min[:2])) / 2.0
    reach = float(np.abs(front) @ half)  # centre to the box face along the front
    distance = max(DISTANCE_M, reach + MIN_GAP_M)
    eye = np.array([centre[0] + distance * front[0], centre[1] + distance * front[1], RIG.height_m])
    yaw = math.atan2(-front[1], -front[0])
    pitch = math.atan2(centre[2] - RIG.height_m, distance)
    return camera_pose_from_yaw_pitch(eye, yaw, pitch)


def object_pixels(o: ObjectSpec, intrinsics: Intrinsics) -> int:
    """Pixels ``o`` covers alone in the 640×480 sizing camera (only the crop it projects into is cast)."""
    pose = sizing_pose(o)
    lo, hi = np.asarray(o.bbox_min), np.asarray(o.bbox_max)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    cam = (corners - pose.translation) @ pose.rotation  # world to camera (OpenCV axes)
    k = intrinsics
    if (cam[:, 2] > 0.05).all():
        u = k.fx * cam[:, 0] / cam[:, 2] + k.cx
        v = k.fy * cam[:, 1] / cam[:, 2] + k.cy
        u0, u1 = max(0, math.floor(u.min()) - 1), min(k.width, math.ceil(u.max()) + 1)
        v0, v1 = max(0, math.floor(v.min()) - 1), min(k.height, math.ceil(v.max()) + 1)
    else:  # part of the box behind the camera plane: cast the whole frame
        u0, u1, v0, v1 = 0, k.width, 0, k.height
    if u1 <= u0 or v1 <= v0:
        return 0
    crop = Intrinsics(k.fx, k.fy, k.cx - u0, k.cy - v0, u1 - u0, v1 - v0)  # the same pixel grid, cropped
    with NumpyBoxRenderer(o.parts, RenderConfig(backend="numpy")) as renderer:
        return int(np.count_nonzero(renderer.render(pose, crop).instance_ids == o.instance_id))


def house_stats(seed: int, config: HouseConfig) -> tuple[House, HouseStats]:
    """Generate one house and measure it."""
    start = time.process_time()
    house = generate_house(seed, config)
    generation_s = time.process_time() - start
    intrinsics = RIG.intrinsics
    open_rooms = {r for d in house.doorways if d.is_open_plan for r in (d.room_a, d.room_b)}
    return house, HouseStats(
        seed=seed,
        rooms=len(house.rooms),
        objects_per_room=tuple(len(house.objects_in_room(r.index)) for r in house.rooms),
        categories=len({o.category for o in house.objects}),
        l_shaped=sum(not r.is_rectangle for r in house.rooms),
        open_plan=len(open_rooms),
        generation_s=generation_s,
        pixels=tuple(object_pixels(o, intrinsics) for o in house.objects),
        has_state=tuple(o.attributes.state is not None for o in house.objects),
    )


def _model_px(pixels: np.ndarray) -> np.ndarray:
    """640×480 pixel counts at the oracle's view resolution (longer side shrunk to 360)."""
    side = VisualOracleConfig().view_max_side_px or RIG.width
    return pixels * (min(side, RIG.width) / RIG.width) ** 2


def summary_rows(stats: Sequence[HouseStats]) -> dict[str, str]:
    """The table column of one preset: metric name to formatted value."""
    oracle = VisualOracleConfig()
    per_room = [n for s in stats for n in s.objects_per_room]
    pixels = np.array([p for s in stats for p in s.pixels], dtype=np.float64)
    stateful = np.array([h for s in stats for h in s.has_state], dtype=bool)
    model = _model_px(pixels)
    rooms = [s.rooms for s in stats]
    n_rooms = sum(rooms)
    times = [s.generation_s for s in stats]
    return {
        "houses": f"{len(stats)} ({stats[0].seed}-{stats[-1].seed})",
        "rooms/house mean (min-max)": f"{statistics.fmean(rooms):.1f} ({min(rooms)}-{max(rooms)})",
        "objects/house mean": f"{statistics.fmean(sum(s.objects_per_room) for s in stats):.0f}",
        "objects/room mean / median": f"{statistics.fmean(per_room):.1f} / {statistics.median(per_room):.0f}",
        "categories/house mean": f"{statistics.fmean(s.categories for s in stats):.0f}",
        "L-shaped rooms %": f"{100 * sum(s.l_shaped for s in stats) / n_rooms:.0f}",
        "open-plan rooms %": f"{100 * sum(s.open_plan for s in stats) / n_rooms:.0f}",
        "median px @2 m (640x480)": f"{np.median(pixels):.0f}",
        "median px @2 m (oracle 360)": f"{np.median(model):.0f}",
        f"< presence {oracle.presence_px} px %": f"{100 * np.mean(model < oracle.presence_px):.0f}",
        f"< colour {oracle.colour_px} px %": f"{100 * np.mean(model < oracle.colour_px):.0f}",
        f"< state {oracle.state_px} px % (stateful)": f"{100 * np.mean(model[stateful] < oracle.state_px):.0f}"
        if stateful.any()
        else "-",
        "generation CPU s mean / max": f"{statistics.fmean(times):.2f} / {max(times):.2f}",
    }


def format_table(columns: dict[str, dict[str, str]]) -> str:
    """The measured presets' columns beside the quoted datasets, as fixed-width text."""
    names = list(next(iter(columns.values())))
    quoted = {
        name: {"rooms/house mean (min-max)": rooms, "objects/room mean / median": objects}
        for name, rooms, objects in QUOTED
    }
    headers = [f"{p} (measured)" for p in columns] + [f"{q} (quoted)" for q in quoted]
    width = max(len(n) for n in names) + 2
    cells = [list(columns[p].values()) for p in columns] + [[quoted[q].get(n, "") for n in names] for q in quoted]
    col_w = [max(len(h), *(len(c) for c in col)) + 2 for h, col in zip(headers, cells)]
    lines = ["".ljust(width) + "".join(h.rjust(w) for h, w in zip(headers, col_w))]
    for i, name in enumerate(names):
        lines.append(name.ljust(width) + "".join(col[i].rjust(w) for col, w in zip(cells, col_w)))
    return "\n".join(lines)


def _ms(values: Sequence[float]) -> str:
    return f"{statistics.median(values):.1f} / {float(np.percentile(values, 90)):.1f}"


def render_timings(house: House, frames: int, seed: int = 0) -> dict[str, str]:
    """Wall-clock ms (median / p90) and CPU ms (median) of one 640×480 rig frame with each backend."""
    env = EmbeddedEnv(house, EmbeddedEnvConfig(rig=RIG, render=RenderConfig(backend="numpy")))
    rng = np.random.default_rng(seed)
    poses = [
        env.camera_pose(env.nav.random_navigable_point(rng), float(rng.uniform(-math.pi, math.pi)))
        for _ in range(frames)
    ]
    out = {}
    for backend in ("numpy", "mujoco"):
        try:
            renderer = make_renderer(house.boxes(), RenderConfig(backend=backend))  # type: ignore[arg-type]
        except (BackendUnavailable, RenderError) as exc:
            out[backend] = f"unavailable ({str(exc)[:40]})"
            continue
        with renderer:
            renderer.render(poses[0], RIG.intrinsics)  # warm-up
            times, cpu = [], []
            for pose in poses:
                tick, cpu_tick = time.perf_counter(), time.process_time()
                renderer.render(pose, RIG.intrinsics)
                times.append(1e3 * (time.perf_counter() - tick))
                cpu.append(1e3 * (time.process_time() - cpu_tick))
        out[backend] = f"{_ms(times)} (CPU {statistics.median(cpu):.1f})"
    env.close()
    return out


def fusion_timing(house: House, frames: int) -> str:
    """Median / p90 CPU ms of :meth:`ObjectLayer.update` per frame over a walk (graph_update.py's calls)."""
    try:
        renderer = make_renderer(house.boxes(), RenderConfig(backend="mujoco"))
    except (BackendUnavailable, RenderError):
        renderer = make_renderer(house.boxes(), RenderConfig(backend="numpy"))
    observations = []
    with EmbeddedEnv(house, EmbeddedEnvConfig(rig=RIG), renderer=renderer) as env:
        observations.extend(env.reset())
        for _, target in plan_room_order(env):
            for _ in range(MAX_STEPS_PER_ROOM):
                if len(observations) >= frames:
                    break
                observations.extend(env.step(MoveTo(float(target[0]), float(target[1]))).observations)
                if np.linalg.norm(env.position_xy - target) < 1e-3:
                    break
            if len(observations) >= frames:
                break
    detector = OracleDetector(house.instance_labels)
    embedder = ColorHistogramEmbedder()
    layer = ObjectLayer(ObjectLayerConfig(voxel_size_m=VOXEL_SIZE_M))
    times = []
    with threadpool_limits(limits=1):
        for observation in observations[:frames]:
            detections = detector.detect(observation)
            vectors = embedder.embed_crops(observation.rgb, detections)
            detections = [dataclasses.replace(d, embedding=v) for d, v in zip(detections, vectors)]
            tick = time.process_time()
            layer.update(observation, detections)
            times.append(1e3 * (time.process_time() - tick))
    return f"{_ms(times)} ({len(times)} frames, {len(layer.objects)} fused objects)"


def main(argv: Sequence[str] | None = None) -> int:
    """Measure the presets and print the progress, then the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", choices=[*HOUSE_PRESETS, "both"], default="both")
    parser.add_argument("--houses", type=int, default=len(DEV_SEEDS), help="houses per preset (default 10)")
    parser.add_argument("--first-seed", type=int, default=DEV_SEEDS[0], help="first seed (default 3000)")
    parser.add_argument("--timing-frames", type=int, default=20, help="rendered frames per backend (default 20)")
    parser.add_argument("--fusion-frames", type=int, default=40, help="fused frames (default 40)")
    parser.add_argument("--no-timing", action="store_true", help="skip the rendering and fusion timings")
    args = parser.parse_args(argv)
    if args.houses < 1 or args.timing_frames < 1 or args.fusion_frames < 1:
        parser.error("--houses, --timing-frames and --fusion-frames must be >= 1")
    presets = list(HOUSE_PRESETS) if args.preset == "both" else [args.preset]
    seeds = range(args.first_seed, args.first_seed + args.houses)
    columns: dict[str, dict[str, str]] = {}
    first_houses: dict[str, House] = {}
    for preset in presets:
        config = HouseConfig.preset(preset)
        stats = []
        for i, seed in enumerate(seeds, 1):
            house, s = house_stats(seed, config)
            first_houses.setdefault(preset, house)
            stats.append(s)
            print(
                f"[{preset} {i}/{len(seeds)}] house {seed}: {s.rooms} rooms, {sum(s.objects_per_room)} objects "
                f"({sum(s.objects_per_room) / s.rooms:.1f}/room), {s.categories} categories, generated in "
                f"{s.generation_s:.2f} s, median {np.median(s.pixels):.0f} px at 2 m",
                flush=True,
            )
        columns[preset] = summary_rows(stats)
    print()
    print(
        "Houses (measured) beside the scan datasets (quoted from the HM3DSem paper, Table 1, not measured); "
        f"sizes: each object alone, {RIG.width}x{RIG.height} {RIG.hfov_deg:.0f} deg hfov camera 1.5 m high, "
        f"{DISTANCE_M:.0f} m in front of it; oracle thresholds at its 360 px view resolution"
    )
    print(format_table(columns))
    if not args.no_timing:
        print()
        print(
            f"Timing on the first house of each preset: {RIG.width}x{RIG.height} frames, wall ms median / p90 "
            f"(CPU ms median) over {args.timing_frames} frames; fusion CPU ms median / p90 (one thread, voxel "
            f"{VOXEL_SIZE_M} m); load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
        )
        for preset, house in first_houses.items():
            print(f"[{preset}] timing house {house.seed} ({len(house.boxes())} boxes) ...", file=sys.stderr, flush=True)
            renders = render_timings(house, args.timing_frames)
            fusion = fusion_timing(house, args.fusion_frames)
            print(
                f"{preset:<8} house {house.seed}: {len(house.objects)} objects, {len(house.boxes())} boxes | "
                f"render numpy {renders['numpy']} | render mujoco {renders['mujoco']} | fusion {fusion}",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
