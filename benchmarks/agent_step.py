"""Cost of one ObsGraph agent step, stage by stage, on embedded houses of about 100, 300 and 1000 objects.

Usage: ``python benchmarks/agent_step.py [--quick] [--steps N] [--renderer auto|mujoco|numpy]
[--text-embedder minilm|words] [--seed S] [--json] [--clock wall|cpu]``

**What runs.** For each house of ``benchmarks/graph_update.py``'s :data:`HOUSES`
(``generate_house(seed, config)``; ``--quick`` keeps the smallest and :data:`QUICK_STEPS` steps)
one A-EQA-style episode of the ``"obsgraph"`` method, composed as the A-EQA runner composes it
(:func:`~obsgraph.bench.active.make_agent` with the house's oracle perception,
:func:`~obsgraph.bench.embedded_oracle.embedded_perception`, MiniLM room classifier; the offline
reasoner made by the bench's reasoner factory, MiniLM text similarity by default,
``--text-embedder words`` for :class:`~obsgraph.perception.text.HashedWordEmbedder`) in the
embedded simulator at the 320x240 rig (:class:`~obsgraph.bench.active.ActiveSuiteConfig`'s),
from the house's default start (``env.reset()``), on a question generated for the house
(:func:`~obsgraph.envs.embedded.questions.generate_questions`, picked as ``obsgraph demo``
picks one: :func:`~obsgraph.bench.demo.pick_question`, a target not visible from the start). The
episode runs through :func:`~obsgraph.bench.episode.continue_episode` with a budget of ``N − 1``
moves, i.e. ``N`` agent steps (``--steps``, default 20), the last one the budget's answer. When the
agent answers earlier, the next question of the house (same order) is given with
:meth:`~obsgraph.agent.loop.Agent.next_task` (memory kept, no new frames at its first step)
until ``N`` steps are done, so that every house is timed over ``N`` steps of a growing graph.

**How it is measured.** Nothing in the package is edited: the objects the agent already holds are
wrapped in timing proxies (instance attributes that call the original bound methods):

- *render*: the environment's ``reset`` / ``step`` that produced the step's frames (3 per step,
  7 at the first);
- *fusion*: the object layer's ``update`` (one call per frame; also reported per frame);
- *view layer*: the builder's ``_select_views`` (visibility, confidence matrix, view selector);
- *room layer*: the room layer's ``set_object_centers``, ``update_segmentation``,
  ``merge_objects`` and ``remove_object`` and the builder's ``_classify_new_views`` (the MiniLM
  room classifier of newly selected views);
- *graph other*: the rest of :meth:`~obsgraph.graph.builder.GraphBuilder.update` (crop
  embeddings, frame store encoding, the graph rebuild and its delta);
- *occupancy + detection*: the agent's ``_observe`` less the builder's update (the occupancy
  grid's integration and the detector's ``detect``, shown on its own line too);
- *retrieval*: the retriever's ``retrieve`` less the reasoner time inside it;
- *termination*: from the end of retrieval to the start of option generation (or the end of the
  step when it stops there) less reasoner time: the evidence (crops, decoded views), the
  ``check_termination`` query's bookkeeping;
- *options*: the agent's ``_option_set`` (frontiers, their pictures, room exploration targets,
  the option set); three parts of it are shown on their own lines too: the frontier tracker's
  ``update``, the *frontier renders* (the environment's ``render_pose`` for frontier pictures)
  and the agent's ``_agent_room`` (the agent's room mask, its exploration targets and views);
- *choice*: from the end of option generation to the end of the step less reasoner time
  (``choose_exploration``'s bookkeeping, resolving the target, the step's trace);
- *reasoner*: every top-level call of a public method of the reasoner (the agent and the
  retriever hold the same proxy), with the number of calls per step; calls nested inside another
  reasoner call are not counted twice;
- *own work*: the wall time of ``Agent.step`` less the reasoner time (everything the agent does
  besides asking the reasoner; rendering the step's frames is the environment's and not in it);
  *rest* is own work less the stages above it (progress checks, accounting, the step's trace);
- *step total*: render + ``Agent.step``.

Stage times are wall-clock (``time.perf_counter``; ``--clock cpu``: the process's CPU time,
``time.process_time``, for a loaded machine) with the BLAS/OpenMP pools limited to one
thread (``threadpoolctl``) and torch's intra-op pool set to one thread, so on a quiet machine
they are one-core figures; on a loaded machine they are inflated. The table gives, per stage and
house, the median and 90th percentile milliseconds per step over the steps the stage ran in; below
it, per house: fusion per frame, the reasoner's median milliseconds per call after the first step
(warm-up), the graph at the end, the peak RSS of the process so far (``resource.getrusage``
``ru_maxrss``: a high-water mark, so houses run smallest first) and the size on disk of the
builder's save (:meth:`~obsgraph.graph.builder.GraphBuilder.save` into a temporary folder; the
sum of its files' sizes, as ``du -sb``).

**Targets** (issue "Speed", on a quiet 2-core machine, at ~1000 objects; this benchmark measures
them, it does not claim they are met): the step's own work ≤ 200 ms median; fusion p90 < 50 ms per
320x240 frame; the offline reasoner ≤ 50 ms median per query after warm-up.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from obsgraph.bench.active import ActiveSuiteConfig, make_agent, open_embedded_house
from obsgraph.bench.demo import pick_question
from obsgraph.bench.embedded_oracle import embedded_perception
from obsgraph.bench.episode import continue_episode
from obsgraph.bench.reasoners import make_reasoner_factory
from obsgraph.envs.embedded.house import HouseConfig, generate_house
from obsgraph.envs.embedded.questions import generate_questions
from obsgraph.reasoning.reasoner import Task

# The same ~100 / ~300 / ~1000-object houses as the graph-update benchmark.
sys.path.insert(0, str(Path(__file__).resolve().parent))
from graph_update import HOUSES

#: The stage clocks of ``--clock``: wall time, or the process's CPU time (all its threads), which
#: a loaded machine inflates less.
CLOCKS: dict[str, Callable[[], float]] = {"wall": time.perf_counter, "cpu": time.process_time}
#: The clock every stage is timed with (set from ``--clock``; setup, episode and save times are
#: always wall time).
stage_clock: Callable[[], float] = time.perf_counter
#: Agent steps of the ``--quick`` run (smallest house only).
QUICK_STEPS = 5
#: A progress line every this many steps (and at the last).
PRINT_EVERY = 5
#: The reasoner's public methods that count as reasoner time.
REASONER_METHODS = (
    "classify_room",
    "select_rooms",
    "select_classes",
    "prefilter_classes",
    "select_objects",
    "check_termination",
    "answer",
    "choose_exploration",
    "choose_snapshot",
    "judge",
)
#: The table's rows: (key, label), in order.
STAGES: tuple[tuple[str, str], ...] = (
    ("render", "render (env frames)"),
    ("fusion", "fusion (object layer)"),
    ("view", "view layer"),
    ("room", "room layer"),
    ("graph_other", "graph other"),
    ("observe", "occupancy + detection"),
    ("detection", "  of which detection"),
    ("retrieval", "retrieval (excl. reasoner)"),
    ("termination", "termination (excl. reasoner)"),
    ("options", "option generation"),
    ("frontiers", "  of which frontier update"),
    ("frontier_render", "  of which frontier renders"),
    ("room_targets", "  of which agent's room"),
    ("choice", "choice (excl. reasoner)"),
    ("rest", "rest"),
    ("own", "step's own work"),
    ("reasoner", "reasoner"),
    ("reasoner_calls", "reasoner calls / step"),
    ("total", "step total (render + agent)"),
)


# ----------------------------------------------------------------------------------- clock


class StepClock:
    """Accumulates stage seconds for the step in progress and the reasoner's time.

    ``reasoner_s`` grows with every top-level reasoner call; a stage wrapper subtracts what it grew
    by during the stage (:meth:`timed`)."""

    def __init__(self) -> None:
        self.stages: dict[str, float] = {}
        self.reasoner_s = 0.0
        self.reasoner_calls = 0
        self.call_ms: list[tuple[int, str, float]] = []  # (step, method, ms) of every reasoner call
        self.frame_fusion_ms: list[float] = []
        self.step = 0
        self._reasoner_depth = 0
        self.pending_render_s = 0.0

    def add(self, stage: str, seconds: float) -> None:
        self.stages[stage] = self.stages.get(stage, 0.0) + seconds

    def timed(self, stage: str, fn: Callable[..., Any], *, per_frame: bool = False) -> Callable[..., Any]:
        """``fn`` timed into ``stage``, less the reasoner time spent inside it."""

        def wrapper(*args: Any, **kwargs: Any) -> Any:
            r0, t0 = self.reasoner_s, stage_clock()
            try:
                return fn(*args, **kwargs)
            finally:
                seconds = stage_clock() - t0 - (self.reasoner_s - r0)
                self.add(stage, seconds)
                if per_frame:
                    self.frame_fusion_ms.append(1e3 * seconds)

        return wrapper

    def reasoner_call(self, name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        """``fn`` counted as reasoner time (top-level calls only)."""

        def wrapper(*args: Any, **kwargs: Any) -> Any:
            if self._reasoner_depth:
                return fn(*args, **kwargs)
            self._reasoner_depth += 1
            t0 = stage_clock()
            try:
                return fn(*args, **kwargs)
            finally:
                seconds = stage_clock() - t0
                self._reasoner_depth -= 1
                self.reasoner_s += seconds
                self.reasoner_calls += 1
                self.call_ms.append((self.step, name, 1e3 * seconds))

        return wrapper


class TimedReasoner:
    """A proxy of the reasoner whose public query methods are timed (:meth:`StepClock.reasoner_call`);
    everything else is the reasoner's own."""

    def __init__(self, reasoner: Any, clock: StepClock) -> None:
        self._inner = reasoner
        for name in REASONER_METHODS:
            method = getattr(reasoner, name, None)
            if callable(method):
                setattr(self, name, clock.reasoner_call(name, method))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    def __repr__(self) -> str:
        return f"TimedReasoner({self._inner!r})"


class TimedDetector:
    """A proxy of the agent's detector whose ``detect`` is timed into ``"detection"``."""

    def __init__(self, detector: Any, clock: StepClock) -> None:
        self._inner = detector
        self.detect = clock.timed("detection", detector.detect)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


def instrument_tracker(agent: Any, clock: StepClock) -> None:
    """Time the frontier tracker's ``update`` (the agent makes a new tracker at ``reset``: call after it)."""
    tracker = agent._tracker
    tracker.update = clock.timed("frontiers", tracker.update)


def instrument_env(env: Any, clock: StepClock) -> None:
    """Time the environment's frames (reset, step: attributed to the next agent step) and its
    frontier pictures (``render_pose``, inside option generation)."""
    for name in ("reset", "step"):
        original = getattr(env, name)

        def frames(*args: Any, _original: Callable[..., Any] = original, **kwargs: Any) -> Any:
            t0 = stage_clock()
            try:
                return _original(*args, **kwargs)
            finally:
                clock.pending_render_s += stage_clock() - t0

        setattr(env, name, frames)
    env.render_pose = clock.timed("frontier_render", env.render_pose)


def instrument_agent(agent: Any, clock: StepClock, on_step: Callable[[dict[str, float]], None]) -> None:
    """Wrap the agent's builder layers, retriever, observation, option generation and step."""
    builder = agent.builder
    builder.object_layer.update = clock.timed("fusion", builder.object_layer.update, per_frame=True)
    builder._select_views = clock.timed("view", builder._select_views)
    rooms = builder.room_layer
    for name in ("set_object_centers", "update_segmentation", "merge_objects", "remove_object"):
        setattr(rooms, name, clock.timed("room", getattr(rooms, name)))
    builder._classify_new_views = clock.timed("room", builder._classify_new_views)
    builder.update = clock.timed("graph_update", builder.update)
    agent._observe = clock.timed("observe_all", agent._observe)
    agent._detector = TimedDetector(agent._detector, clock)
    agent._agent_room = clock.timed("room_targets", agent._agent_room)

    marks: dict[str, tuple[float, float]] = {}  # event -> (perf_counter, reasoner_s)
    retrieve = agent._retriever.retrieve

    def timed_retrieve(*args: Any, **kwargs: Any) -> Any:
        r0, t0 = clock.reasoner_s, stage_clock()
        try:
            return retrieve(*args, **kwargs)
        finally:
            t1 = stage_clock()
            clock.add("retrieval", t1 - t0 - (clock.reasoner_s - r0))
            marks["retrieved"] = (t1, clock.reasoner_s)

    agent._retriever.retrieve = timed_retrieve
    option_set = agent._option_set

    def timed_option_set(*args: Any, **kwargs: Any) -> Any:
        r0, t0 = clock.reasoner_s, stage_clock()
        if "retrieved" in marks:
            t, r = marks.pop("retrieved")
            clock.add("termination", t0 - t - (r0 - r))
        try:
            return option_set(*args, **kwargs)
        finally:
            t1 = stage_clock()
            clock.add("options", t1 - t0 - (clock.reasoner_s - r0))
            marks["options_done"] = (t1, clock.reasoner_s)

    agent._option_set = timed_option_set
    step = agent.step

    def timed_step(*args: Any, **kwargs: Any) -> Any:
        clock.stages = {"render": clock.pending_render_s}
        clock.pending_render_s = 0.0
        calls0, r0, t0 = clock.reasoner_calls, clock.reasoner_s, stage_clock()
        try:
            return step(*args, **kwargs)
        finally:
            t1 = stage_clock()
            reasoner_s = clock.reasoner_s - r0
            for mark, stage in (("retrieved", "termination"), ("options_done", "choice")):
                if mark in marks:
                    t, r = marks.pop(mark)
                    clock.add(stage, t1 - t - (clock.reasoner_s - r))
            s = clock.stages
            own = t1 - t0 - reasoner_s
            graph = s.pop("graph_update", 0.0)
            if graph:
                s["graph_other"] = graph - s.get("fusion", 0.0) - s.get("view", 0.0) - s.get("room", 0.0)
            observe = s.pop("observe_all", 0.0)
            if observe:
                s["observe"] = observe - graph
            listed = sum(s.get(k, 0.0) for k in ("observe", "retrieval", "termination", "options", "choice"))
            s.update(rest=own - listed - graph, own=own, reasoner=reasoner_s, total=s["render"] + t1 - t0)
            row = {k: 1e3 * v for k, v in s.items()}
            row["reasoner_calls"] = float(clock.reasoner_calls - calls0)
            on_step(row)
            clock.step += 1

    agent.step = timed_step


# ----------------------------------------------------------------------------------- houses


@dataclass(frozen=True, slots=True)
class HouseResult:
    """One house's episode: per-step stage milliseconds and what the run left.

    Attributes:
        house: the house's name.
        rooms: rooms of the house.
        house_objects: objects of the house.
        steps: agent steps timed.
        questions: the questions asked, in order (more than one when the agent answered early).
        stopped_by: why each task ended.
        frames: frames fused.
        graph_objects: objects of the graph at the end.
        graph_views: views of the graph at the end.
        graph_rooms: rooms of the graph at the end.
        setup_s: seconds to generate the house, open the environment and compose the agent.
        episode_s: wall seconds of the episode(s).
        per_step: per stage (:data:`STAGES` keys), milliseconds per step (None: the stage did not run).
        fusion_frame_ms: fusion milliseconds of every frame.
        reasoner_call_ms: ``(step, method, ms)`` of every reasoner call.
        peak_rss_mb: the process's peak resident set so far, MiB.
        saved_graph_mb: size of the builder's save on disk, MiB.
        save_s: seconds the save took.
    """

    house: str
    rooms: int
    house_objects: int
    steps: int
    questions: tuple[str, ...]
    stopped_by: tuple[str | None, ...]
    frames: int
    graph_objects: int
    graph_views: int
    graph_rooms: int
    setup_s: float
    episode_s: float
    per_step: dict[str, list[float | None]]
    fusion_frame_ms: list[float]
    reasoner_call_ms: list[tuple[int, str, float]]
    peak_rss_mb: float
    saved_graph_mb: float
    save_s: float
    summary: dict[str, dict[str, float]] = field(default_factory=dict)


def stats(values: Sequence[float | None]) -> tuple[float, float, int]:
    """Median, 90th percentile and count of the values that are not None."""
    present = [v for v in values if v is not None]
    if not present:
        return float("nan"), float("nan"), 0
    return statistics.median(present), float(np.percentile(present, 90)), len(present)


def directory_bytes(path: Path) -> int:
    """Sum of the sizes of the files under ``path`` (``du -sb``)."""
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def run_house(
    name: str, config: HouseConfig, seed: int, steps: int, renderer: str, text_embedder: str, out: Any
) -> HouseResult:
    """One house's episode (module docstring)."""
    started = time.perf_counter()
    house = generate_house(seed, config)
    suite = ActiveSuiteConfig(renderer=renderer)  # type: ignore[arg-type]
    questions = generate_questions(house, seed=seed)
    factory, _, _ = make_reasoner_factory("offline", text_embedder=text_embedder)
    clock = StepClock()
    rows: list[dict[str, float]] = []
    asked: list[str] = []
    stops: list[str | None] = []
    with open_embedded_house(house, suite) as env:
        perception = embedded_perception(house, questions, suite.perception_config)
        reasoner = TimedReasoner(factory(perception.visual_answerer), clock)
        instrument_env(env, clock)
        frames = env.reset()
        first = pick_question(questions, frames)
        order = [first, *(q for q in questions if q is not first)]
        agent = make_agent(
            env,
            "obsgraph",
            steps - 1,
            reasoner,
            perception,  # type: ignore[arg-type]
            floor_z_m=float(env.agent_pose.translation[2]),
        )
        setup_s = time.perf_counter() - started
        print(
            f"{name}: {len(house.rooms)} rooms, {len(house.objects)} objects; setup {setup_s:.1f} s; "
            f"question: {first.text}",
            file=out,
            flush=True,
        )
        episode_start = time.perf_counter()

        def on_step(row: dict[str, float]) -> None:
            rows.append(row)
            k = len(rows)
            if k % PRINT_EVERY == 0 or k == 1 or k == steps:
                g = agent.graph.summary()
                print(
                    f"  {name} step {k:>3}/{steps}: {g.objects} objects, {g.views} views, {g.rooms} rooms; "
                    f"own {row['own']:.0f} ms (fusion {row.get('fusion', 0):.0f}, view {row.get('view', 0):.0f}, "
                    f"room {row.get('room', 0):.0f}, options {row.get('options', 0):.0f}), "
                    f"reasoner {row['reasoner']:.0f} ms / {row['reasoner_calls']:.0f} calls, "
                    f"render {row['render']:.0f} ms; {time.perf_counter() - episode_start:.0f} s",
                    file=out,
                    flush=True,
                )

        instrument_agent(agent, clock, on_step)
        agent.reset(Task("eqa", first.text), env.scene_bounds_xy, steps - 1)
        instrument_tracker(agent, clock)
        asked.append(first.text)
        result = continue_episode(env, agent, frames, steps - 1)
        stops.append(result.stopped_by)
        for question in order[1:]:
            left = steps - len(rows)
            if left <= 0:
                break
            print(
                f"  {name}: the agent stopped ({result.stopped_by}) after {len(rows)} steps; next question: "
                f"{question.text}",
                file=out,
                flush=True,
            )
            agent.next_task(Task("eqa", question.text), left - 1)
            asked.append(question.text)
            result = continue_episode(env, agent, (), left - 1)
            stops.append(result.stopped_by)
        episode_s = time.perf_counter() - episode_start
        graph = agent.graph.summary()
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            agent.builder.save(Path(tmp) / "graph")
            save_s = time.perf_counter() - t0
            saved = directory_bytes(Path(tmp) / "graph")
    keys = [k for k, _ in STAGES]
    per_step = {k: [row.get(k) for row in rows] for k in keys}
    summary = {}
    for k in keys:
        median, p90, n = stats(per_step[k])
        summary[k] = {"median_ms": median, "p90_ms": p90, "steps": n}
    frame_median, frame_p90, n_frames = stats(clock.frame_fusion_ms)
    summary["fusion_per_frame"] = {"median_ms": frame_median, "p90_ms": frame_p90, "frames": n_frames}
    warm = [ms for step, _, ms in clock.call_ms if step > 0]
    summary["reasoner_per_call"] = {
        "median_ms": statistics.median(warm) if warm else float("nan"),
        "p90_ms": float(np.percentile(warm, 90)) if warm else float("nan"),
        "calls": len(warm),
    }
    return HouseResult(
        house=name,
        rooms=len(house.rooms),
        house_objects=len(house.objects),
        steps=len(rows),
        questions=tuple(asked),
        stopped_by=tuple(stops),
        frames=graph.frames_seen,
        graph_objects=graph.objects,
        graph_views=graph.views,
        graph_rooms=graph.rooms,
        setup_s=setup_s,
        episode_s=episode_s,
        per_step=per_step,
        fusion_frame_ms=clock.frame_fusion_ms,
        reasoner_call_ms=clock.call_ms,
        peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        saved_graph_mb=saved / 2**20,
        save_s=save_s,
        summary=summary,
    )


def format_table(results: Sequence[HouseResult]) -> str:
    """Per stage (rows) and house (columns): median and p90 ms per step, and the steps it ran in."""
    head = f"{'stage (ms per step)':<30}" + "".join(f" | {r.house:^22}" for r in results)
    sub = f"{'':<30}" + "".join(f" | {'median':>7} {'p90':>7} {'n':>5}" for _ in results)
    lines = [head, sub, "-" * len(sub)]
    for key, label in STAGES:
        cells = []
        for r in results:
            s = r.summary[key]
            if s["steps"] == 0:
                cells.append(f" | {'-':>7} {'-':>7} {0:>5}")
            else:
                fmt = ".1f" if key != "reasoner_calls" else ".0f"
                cells.append(f" | {s['median_ms']:>7{fmt}} {s['p90_ms']:>7{fmt}} {s['steps']:>5}")
        lines.append(f"{label:<30}" + "".join(cells))
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and print the table (or JSON)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"only the ~100-object house, {QUICK_STEPS} steps")
    parser.add_argument(
        "--steps", type=int, default=None, help=f"agent steps per house (default 20; --quick: {QUICK_STEPS})"
    )
    parser.add_argument("--renderer", choices=["auto", "mujoco", "numpy"], default="auto")
    parser.add_argument(
        "--text-embedder",
        choices=["minilm", "words"],
        default="minilm",
        help="the offline reasoner's text similarity (default minilm)",
    )
    parser.add_argument("--seed", type=int, default=0, help="house and question seed (default 0)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON instead of a table")
    parser.add_argument(
        "--clock",
        choices=sorted(CLOCKS),
        default="wall",
        help="stage clock: wall time, or the process's CPU time for a loaded machine (default wall)",
    )
    args = parser.parse_args(argv)
    global stage_clock
    stage_clock = CLOCKS[args.clock]
    steps = args.steps if args.steps is not None else (QUICK_STEPS if args.quick else 20)
    if steps < 1:
        parser.error("--steps must be >= 1")
    out = sys.stderr if args.json else sys.stdout
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass
    houses = HOUSES[:1] if args.quick else HOUSES
    started = time.perf_counter()
    results = []
    with threadpool_limits(limits=1):
        for name, config in houses:
            results.append(run_house(name, config, args.seed, steps, args.renderer, args.text_embedder, out))
    wall_s = time.perf_counter() - started
    if args.json:
        print(
            json.dumps(
                {
                    "wall_s": wall_s,
                    "steps": steps,
                    "renderer": args.renderer,
                    "text_embedder": args.text_embedder,
                    "seed": args.seed,
                    "houses": [asdict(r) for r in results],
                },
                indent=1,
            )
        )
        return 0
    print(
        f"\nhouses: generate_house({args.seed}, ...); method obsgraph; offline reasoner, {args.text_embedder} text "
        f"embeddings; 320x240 rig; renderer {args.renderer}; {steps} agent steps; wall clock, one thread; "
        f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}"
    )
    print(format_table(results))
    for r in results:
        f, c = r.summary["fusion_per_frame"], r.summary["reasoner_per_call"]
        print(
            f"{r.house}: {r.rooms} rooms, {r.house_objects} objects; graph {r.graph_objects} objects, "
            f"{r.graph_views} views, {r.graph_rooms} rooms from {r.frames} frames; fusion per frame median "
            f"{f['median_ms']:.1f} ms, p90 {f['p90_ms']:.1f} ms; reasoner per call after step 0 median "
            f"{c['median_ms']:.1f} ms, p90 {c['p90_ms']:.1f} ms ({c['calls']} calls); peak RSS "
            f"{r.peak_rss_mb:.0f} MiB; saved graph {r.saved_graph_mb:.1f} MiB (save {r.save_s:.1f} s); "
            f"setup {r.setup_s:.0f} s, episode {r.episode_s:.0f} s; stopped by {', '.join(map(str, r.stopped_by))}"
        )
    print(f"wall time {wall_s:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
