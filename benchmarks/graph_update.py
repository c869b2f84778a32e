"""Cost and quality of the scene-graph update on embedded houses of about 100, 300 and 1000 objects.

Usage: ``python benchmarks/graph_update.py [--quick] [--json] [--renderer auto|mujoco|numpy]
[--seed S] [--max-frames N] [--full-every K] [--no-progress]``

For each house (``generate_house(seed, config)``; ``--quick`` keeps the smallest, on a short walk)
the rig (320x240, the default hfov) walks through every room in the tour's greedy room order
(:func:`obsgraph.envs.embedded.tour.plan_room_order`, one ``MoveTo`` per step, three views per
step, seven at the start): 154, 211 and 889 frames for seed 0, about 4 minutes in all on a free
core, most of it rendering the largest house; ``--max-frames N`` stops that walk at the step
that reaches N frames. Each step's frames get oracle detections and colour-histogram crop
embeddings, and then:

- **fusion**: :meth:`ObjectLayer.update` per frame (voxel 0.025 m, the embedded setting);
- **incremental**: :meth:`IncrementalViewLayer.update` on the grown visibility matrix, with the
  per-(frame, object) crop embeddings the graph builder passes;
- **full**: :func:`build_view_layer` (co-visibility clustering and representative views on the
  whole visibility) on the same inputs, every ``--full-every``-th step and at the last step.

While it runs it says on stderr what it is doing: a line per house, a bar over the rooms of the
walk and one over the graph updates (``--no-progress``: the lines only); the table or the JSON
goes to stdout.

Times are process CPU time (``time.process_time``) with the BLAS/OpenMP pools limited to one
thread, so they are one-core figures. The table gives the median fusion time per frame, the mean
incremental and full times per step over the steps where both ran (and their ratio), and at the
last step the number of selected views and the co-visibility coverage
(:func:`~obsgraph.graph.views.covisibility_coverage`: the fraction of co-visible object pairs
that some selected view shows together) of the incremental layer and of the full rebuild.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits
from tqdm import tqdm

from obsgraph.core.actions import MoveTo
from obsgraph.core.observation import Observation
from obsgraph.envs.embedded.env import EmbeddedEnv, EmbeddedEnvConfig, RigConfig
from obsgraph.envs.embedded.house import HouseConfig, generate_house
from obsgraph.envs.embedded.render import RenderConfig
from obsgraph.envs.embedded.tour import plan_room_order
from obsgraph.graph.objects import ObjectLayer, ObjectLayerConfig
from obsgraph.graph.views import (
    IncrementalViewLayer,
    ViewLayerConfig,
    build_view_layer,
    covisibility_coverage,
)
from obsgraph.perception.embedders import ColorHistogramEmbedder
from obsgraph.perception.oracle import OracleDetector

#: The houses: name, generator settings (``HouseConfig`` docstring: ~100, ~300, ~900-1000 objects).
HOUSES: tuple[tuple[str, HouseConfig], ...] = (
    ("~100 objects", HouseConfig()),
    ("~300 objects", HouseConfig(n_rooms=14, object_density=5.0)),
    ("~1000 objects", HouseConfig(n_rooms=40, object_density=8.0)),
)
#: Voxel edge of the object layer for 320x240 frames (ObjectLayerConfig.voxel_size_m docstring).
VOXEL_SIZE_M = 0.025
#: Steps walked towards one room before moving on to the next.
MAX_STEPS_PER_ROOM = 40
#: Frames of the ``--quick`` walk.
QUICK_FRAMES = 40


@dataclass(frozen=True, slots=True)
class HouseResult:
    """One row of the table: one house walked and its graph updated step by step.

    Attributes:
        house: the house's name.
        rooms: rooms of the house.
        house_objects: objects of the house.
        frames: frames fused.
        steps: environment steps (graph updates).
        fused_objects: objects of the object layer at the end.
        render_s: wall-clock seconds spent rendering the walk.
        perception_ms_per_frame: median CPU ms per frame of oracle detection plus embedding.
        fusion_ms_per_frame: median CPU ms per frame of :meth:`ObjectLayer.update`.
        fusion_p90_ms_per_frame: 90th percentile of the same (cleanup frames are the slow ones).
        compared_steps: steps where both view layers were timed.
        incremental_ms_per_step: mean CPU ms of the incremental update over ``compared_steps``.
        incremental_all_ms_per_step: mean CPU ms of the incremental update over every step.
        full_ms_per_step: mean CPU ms of the full rebuild over ``compared_steps``.
        speedup: ``full_ms_per_step / incremental_ms_per_step``.
        incremental_views: views the incremental layer selects at the last step.
        full_views: views the full rebuild selects at the last step.
        incremental_coverage: co-visibility coverage of the incremental selection at the end.
        full_coverage: co-visibility coverage of the full rebuild at the end.
    """

    house: str
    rooms: int
    house_objects: int
    frames: int
    steps: int
    fused_objects: int
    render_s: float
    perception_ms_per_frame: float
    fusion_ms_per_frame: float
    fusion_p90_ms_per_frame: float
    compared_steps: int
    incremental_ms_per_step: float
    incremental_all_ms_per_step: float
    full_ms_per_step: float
    speedup: float
    incremental_views: int
    full_views: int
    incremental_coverage: float
    full_coverage: float


def walk(env: EmbeddedEnv, max_frames: int | None, progress: bool = False) -> list[tuple[Observation, ...]]:
    """The frames of a walk through every room (module docstring), grouped by step; with
    ``progress``, a bar over the rooms on stderr."""
    steps = [env.reset()]
    with tqdm(
        plan_room_order(env), desc="  walk", unit="room", file=sys.stderr, disable=not progress, leave=False
    ) as rooms:
        for _, target in rooms:
            for _ in range(MAX_STEPS_PER_ROOM):
                if max_frames is not None and sum(map(len, steps)) >= max_frames:
                    return steps
                steps.append(env.step(MoveTo(float(target[0]), float(target[1]))).observations)
                if np.linalg.norm(env.position_xy - target) < 1e-3:
                    break
    return steps


def crop_embeddings(layer: ObjectLayer) -> Callable[[int, int], NDArray[np.float32] | None]:
    """Per-(visibility row, object) crop embeddings of ``layer``, as the graph builder passes them."""
    frames = layer.frame_indices
    return lambda row, obj: layer.view_embedding(frames[row], obj)


def _cpu_ms(start: float) -> float:
    return 1e3 * (time.process_time() - start)


def _say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def run_house(
    name: str,
    config: HouseConfig,
    seed: int,
    renderer: str,
    max_frames: int | None,
    full_every: int,
    progress: bool = False,
) -> HouseResult:
    """Walk one house and time fusion, incremental update and full rebuild (module docstring);
    with ``progress``, bars over the walk's rooms and the updates on stderr."""
    house = generate_house(seed, config)
    rig = RigConfig(width=320, height=240)
    _say(
        f"{name}: {len(house.rooms)} rooms, {len(house.objects)} objects; rendering the walk"
        + (f" (up to {max_frames} frames)" if max_frames is not None else "")
    )
    start = time.perf_counter()
    with EmbeddedEnv(house, EmbeddedEnvConfig(rig=rig, render=RenderConfig(backend=renderer))) as env:  # type: ignore[arg-type]  # argparse choices
        steps = walk(env, max_frames, progress)
    render_s = time.perf_counter() - start
    _say(
        f"{name}: {sum(map(len, steps))} frames in {len(steps)} steps rendered in {render_s:.0f} s; updating the graph"
    )

    detector = OracleDetector(house.instance_labels)
    embedder = ColorHistogramEmbedder()
    layer = ObjectLayer(ObjectLayerConfig(voxel_size_m=VOXEL_SIZE_M))
    view_config = ViewLayerConfig()
    incremental = IncrementalViewLayer(view_config)
    perception_ms, fusion_ms, incremental_ms = [], [], []
    compared: list[tuple[float, float]] = []
    full_views: tuple[int, ...] = ()
    bar = tqdm(total=len(steps), desc="  update", unit="step", file=sys.stderr, disable=not progress, leave=False)
    for step, observations in enumerate(steps):
        for observation in observations:
            tick = time.process_time()
            detections = detector.detect(observation)
            vectors = embedder.embed_crops(observation.rgb, detections)
            detections = [dataclasses.replace(d, embedding=v) for d, v in zip(detections, vectors)]
            perception_ms.append(_cpu_ms(tick))
            tick = time.process_time()
            layer.update(observation, detections)
            fusion_ms.append(_cpu_ms(tick))
        visibility, embedding = layer.visibility(), crop_embeddings(layer)
        tick = time.process_time()
        incremental.update(visibility, embedding)
        incremental_ms.append(_cpu_ms(tick))
        if step % full_every == full_every - 1 or step == len(steps) - 1:
            tick = time.process_time()
            full = build_view_layer(visibility, embedding, view_config)
            compared.append((incremental_ms[-1], _cpu_ms(tick)))
            full_views = full.selected_views
        bar.update(1)  # outside the timed parts
    bar.close()
    incremental_views = incremental.selection.view_indices
    incremental_mean = statistics.fmean(i for i, _ in compared)
    full_mean = statistics.fmean(f for _, f in compared)
    return HouseResult(
        house=name,
        rooms=len(house.rooms),
        house_objects=len(house.objects),
        frames=len(layer.frame_indices),
        steps=len(steps),
        fused_objects=len(layer.objects),
        render_s=render_s,
        perception_ms_per_frame=statistics.median(perception_ms),
        fusion_ms_per_frame=statistics.median(fusion_ms),
        fusion_p90_ms_per_frame=float(np.percentile(fusion_ms, 90)),
        compared_steps=len(compared),
        incremental_ms_per_step=incremental_mean,
        incremental_all_ms_per_step=statistics.fmean(incremental_ms),
        full_ms_per_step=full_mean,
        speedup=full_mean / incremental_mean if incremental_mean > 0 else math.inf,
        incremental_views=len(incremental_views),
        full_views=len(full_views),
        incremental_coverage=covisibility_coverage(visibility, incremental_views),
        full_coverage=covisibility_coverage(visibility, full_views),
    )


def format_table(results: Sequence[HouseResult]) -> str:
    """The results as a fixed-width text table."""
    header = (
        f"{'house':<14} {'rooms':>5} {'objs':>5} {'frames':>6} {'steps':>5} {'fused':>5} "
        f"{'fuse ms/fr':>10} {'p90':>6} {'incr ms/st':>10} {'full ms/st':>10} {'x':>6} "
        f"{'views i/f':>9} {'cover i/f %':>11}"
    )
    lines = [header]
    for r in results:
        lines.append(
            f"{r.house:<14} {r.rooms:>5} {r.house_objects:>5} {r.frames:>6} {r.steps:>5} {r.fused_objects:>5} "
            f"{r.fusion_ms_per_frame:>10.1f} {r.fusion_p90_ms_per_frame:>6.1f} {r.incremental_ms_per_step:>10.1f} "
            f"{r.full_ms_per_step:>10.1f} {r.speedup:>6.1f} {f'{r.incremental_views}/{r.full_views}':>9} "
            f"{f'{100 * r.incremental_coverage:.1f}/{100 * r.full_coverage:.1f}':>11}"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and print the table (or JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--quick", action="store_true", help=f"only the ~100-object house, {QUICK_FRAMES} frames (CI size)"
    )
    parser.add_argument("--json", action="store_true", help="print the results as JSON instead of a table")
    parser.add_argument(
        "--renderer",
        choices=["auto", "mujoco", "numpy"],
        default="auto",
        help="auto: MuJoCo through EGL, else the numpy ray caster (default auto)",
    )
    parser.add_argument("--seed", type=int, default=0, help="house seed (default 0)")
    parser.add_argument(
        "--max-frames",
        type=int,
        default=0,
        help="stop the walk of the largest house after about N frames (default 0: the whole walk)",
    )
    parser.add_argument("--full-every", type=int, default=5, help="time the full rebuild every K-th step (default 5)")
    parser.add_argument(
        "--no-progress", action="store_true", help="no progress bars on stderr (the line per house stays)"
    )
    args = parser.parse_args(argv)
    if args.max_frames < 0 or args.full_every < 1:
        parser.error("--max-frames must be >= 0 and --full-every >= 1")
    houses = HOUSES[:1] if args.quick else HOUSES
    results = []
    with threadpool_limits(limits=1):
        for k, (name, config) in enumerate(houses):
            if args.quick:
                cap: int | None = QUICK_FRAMES
            else:
                cap = (args.max_frames or None) if k == len(houses) - 1 else None
            results.append(
                run_house(name, config, args.seed, args.renderer, cap, args.full_every, progress=not args.no_progress)
            )
            _say(f"{name}: done ({k + 1} of {len(houses)} houses)")
    if args.json:
        print(json.dumps([dataclasses.asdict(r) for r in results], indent=1))
    else:
        print(
            f"houses: generate_house({args.seed}, ...); 320x240 rig; voxel {VOXEL_SIZE_M} m; "
            f"histogram embeddings; oracle detections; one thread; full rebuild every {args.full_every} steps"
        )
        print(format_table(results))
        for r in results:
            print(
                f"{r.house}: render {r.render_s:.0f} s, perception {r.perception_ms_per_frame:.1f} ms/frame, "
                f"incremental over all {r.steps} steps {r.incremental_all_ms_per_step:.1f} ms/step"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
