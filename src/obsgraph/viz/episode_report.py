"""The HTML report of one episode: a read-only view of an :class:`~obsgraph.agent.trace.EpisodeTrace`.

The page is self-contained (images inline as base64 data URIs) and shows:

- the task, the answer, the reference answer and whether it matched, the path length and why the
  episode ended;
- the **top-down map** (:func:`draw_episode_map`): the floor plan's map of
  :func:`~obsgraph.viz.house_map.draw_house_top_down` with the trajectory as a polyline (a dot
  per step position, numbered), every option target offered at any step as a small ring in its
  kind's colour, and each step's chosen target as a filled dot joined to where the agent stood;
- the **per-step table**: position, options offered, the choice and why, the termination
  decision, the reasoner queries and images, the ledger's calls and tokens, notes;
- the **final evidence**: the views and object crops retrieved at the last step;
- the **graph summary**: layer sizes and, per room, its type, objects and views.
"""

from __future__ import annotations

import base64
import html
import io
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from PIL import Image, ImageDraw, ImageFont

from obsgraph.agent.trace import EpisodeTrace, StepTrace
from obsgraph.core.errors import ConfigError, NodeNotFound
from obsgraph.core.plan import FloorPlan
from obsgraph.graph.scene_graph import SceneGraph
from obsgraph.viz.house_map import draw_house_top_down, plan_labels, scale_bar_box
from obsgraph.viz.labels import Box, LegendEntry, MapLabel, append_legend, draw_labels

__all__ = [
    "EPISODE_MAP_FILE",
    "EPISODE_MAP_LEGEND",
    "KIND_COLOURS",
    "REPORT_FILE",
    "EpisodeOutcome",
    "draw_episode_map",
    "episode_report_html",
    "write_episode_report",
]

#: File names written by :func:`write_episode_report`.
REPORT_FILE = "report.html"
EPISODE_MAP_FILE = "episode_map.png"

#: Colour of each option kind on the map (and of the goal walk of a search).
KIND_COLOURS: dict[str, tuple[int, int, int]] = {
    "frontier": (0, 110, 230),
    "room_exploration": (230, 120, 0),
    "view_refinement": (160, 30, 180),
    "goal": (0, 150, 60),
}
_TRAJECTORY = (220, 30, 30)
_NEUTRAL = (90, 90, 90)


@dataclass(frozen=True, slots=True)
class EpisodeOutcome:
    """How the episode's answer is judged, for the report's header.

    Attributes:
        reference_answer: the expected answer, or None when unknown.
        correct: whether the answer matched it, or None when not judged.
    """

    reference_answer: str | None = None
    correct: bool | None = None


#: The marker kinds of :func:`draw_episode_map`, as drawn in its legend band.
EPISODE_MAP_LEGEND: tuple[LegendEntry, ...] = (
    LegendEntry("trajectory (numbered steps)", _TRAJECTORY, "line"),
    LegendEntry("option offered (target)", _NEUTRAL, "ring"),
    LegendEntry("option chosen (target)", _NEUTRAL, "dot"),
    *(LegendEntry(kind.replace("_", " "), colour, "box") for kind, colour in KIND_COLOURS.items()),
    LegendEntry("heading at the end", (0, 0, 0), "line"),
)


def draw_episode_map(plan: FloorPlan, trace: EpisodeTrace, pixels_per_m: float = 60.0, margin_px: int = 40,
                     label_size_px: int = 10) -> Image.Image:
    """The map of ``plan`` with the trajectory, the offered option targets and the chosen targets
    (module docstring), with a legend band of the marker kinds (:data:`EPISODE_MAP_LEGEND`) below.

    Labels are written most important first where they overlap no other label and no marker
    (:func:`~obsgraph.viz.labels.draw_labels`): the room names, the step numbers (beside their
    dots), then the furniture's labels; one that finds no free place is left out.

    Returns:
        An RGB image as wide as ``draw_house_top_down(plan, pixels_per_m, margin_px=margin_px)``
        and as high plus the legend band.
    """
    if not pixels_per_m > 0:
        raise ConfigError(f"pixels_per_m must be positive, got {pixels_per_m}")
    image = draw_house_top_down(plan, pixels_per_m=pixels_per_m, margin_px=margin_px, show_labels=False,
                                label_size_px=label_size_px)
    draw = ImageDraw.Draw(image)
    x0, _, x1, y1 = plan.bounds_xy

    def px(x: float, y: float) -> tuple[float, float]:
        return margin_px + (x - x0) * pixels_per_m, margin_px + (y1 - y) * pixels_per_m

    obstacles: list[Box] = [scale_bar_box(image.height, margin_px, pixels_per_m, x1 - x0)]
    ring = max(2.0, 0.08 * pixels_per_m)
    for step in trace.steps:
        for option in step.options:
            if option.target_xy is not None:
                cx, cy = px(*option.target_xy)
                draw.ellipse([cx - ring, cy - ring, cx + ring, cy + ring], outline=KIND_COLOURS[option.kind])
    for step in trace.steps:
        if step.choice is not None:
            colour = KIND_COLOURS.get(step.choice.kind, _TRAJECTORY)
            start, end = px(*step.agent_xy), px(*step.choice.target_xy)
            draw.line([start, end], fill=colour, width=1)
            dot = 1.6 * ring
            draw.ellipse([end[0] - dot, end[1] - dot, end[0] + dot, end[1] + dot], fill=colour)
            obstacles.append((end[0] - dot, end[1] - dot, end[0] + dot, end[1] + dot))
    points = [px(*step.agent_xy) for step in trace.steps]
    if len(points) > 1:
        draw.line(points, fill=_TRAJECTORY, width=max(2, round(0.06 * pixels_per_m)), joint="curve")
    radius = 1.4 * ring
    for cx, cy in points:
        draw.ellipse([cx - radius, cy - radius, cx + radius, cy + radius], fill=_TRAJECTORY, outline=(255, 255, 255))
        obstacles.append((cx - radius, cy - radius, cx + radius, cy + radius))
    if points:
        last = trace.steps[-1]
        heading = (last.agent_xy[0] + 0.5 * math.cos(last.agent_yaw), last.agent_xy[1] + 0.5 * math.sin(last.agent_yaw))
        draw.line([points[-1], px(*heading)], fill=(0, 0, 0), width=2)
    labels = plan_labels(plan, px, label_size_px)
    steps = [MapLabel(str(step.step), xy, label_size_px + 1, (0, 0, 0), 2, centred=False)
             for step, xy in zip(trace.steps, points)]
    n_rooms = len(plan.rooms)
    draw_labels(image, [*labels[:n_rooms], *steps, *labels[n_rooms:]], obstacles)
    return append_legend(image, EPISODE_MAP_LEGEND)


def _data_uri(image: Image.Image) -> str:
    buffer = io.BytesIO()
    image.save(buffer, format="PNG")
    return f"data:image/png;base64,{base64.b64encode(buffer.getvalue()).decode('ascii')}"


_STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em; color: #141414; }
h1 { font-size: 1.4em; } h2 { font-size: 1.15em; margin-top: 1.5em; }
table { border-collapse: collapse; font-size: 0.85em; }
td, th { border: 1px solid #ccc; padding: 0.25em 0.5em; vertical-align: top; text-align: left; }
.map { max-width: 100%; border: 1px solid #ccc; }
.right { color: #0a7a2a; font-weight: 700; } .wrong { color: #c21a1a; font-weight: 700; }
.images { display: flex; flex-wrap: wrap; gap: 0.6em; }
figure { margin: 0; text-align: center; font-size: 0.8em; }
.muted { color: #666; }
"""


def _e(text: object) -> str:
    return html.escape(str(text))


def _step_row(step: StepTrace) -> str:
    options = "<br>".join(f"<b>{_e(o.option_id)}</b> {_e(o.description)}" for o in step.options) or "—"
    if step.choice is not None:
        c = step.choice
        choice = f"<b>{_e(c.option_id)}</b> ({_e(c.kind)}{', continued' if c.continued else ''}): {_e(c.reason)}"
        choice += f"<br><span class='muted'>{_e(c.target_reason)}</span>"
    else:
        choice = f"stop: {_e(step.action.answer)} ({_e(step.stop_reason)})"
    term = "—"
    if step.termination is not None:
        t = step.termination
        term = f"{'stop' if t.stop else 'continue'} ({t.confidence:.2f}): {_e(t.reason)}"
    queries = ", ".join(f"{_e(q.query)}[{q.n_images}]" for q in step.queries) or "—"
    ledger = f"{step.ledger.calls} calls, {step.ledger.input_tokens}+{step.ledger.output_tokens} tokens"
    found = step.retrieval
    retrieved = "—" if found is None else " ".join(found.rooms + found.views + found.objects) or "—"
    notes = "<br>".join(_e(n) for n in step.notes)
    return (f"<tr><td>{step.step}</td><td>({step.agent_xy[0]:.2f}, {step.agent_xy[1]:.2f})<br>"
            f"{step.path_length_m:.1f} m</td><td>{_e(retrieved)}</td><td>{term}</td><td>{options}</td>"
            f"<td>{choice}</td><td>{queries}<br>{ledger}</td><td>{notes}</td></tr>")


def _final_evidence(graph: SceneGraph, step: StepTrace | None) -> str:
    if step is None or step.retrieval is None:
        return "<p class='muted'>no retrieval</p>"
    figures = []
    for view_text in step.retrieval.views:
        try:
            view = graph.get_view(view_text)
        except NodeNotFound:
            continue
        if view.image is not None:
            labels = ", ".join(graph.get_object(o).label for o in view.object_ids)
            uri = _data_uri(Image.fromarray(view.image.rgb))
            figures.append(f"<figure><img src='{uri}' width='{min(view.image.width, 360)}'>"
                           f"<figcaption><b>{_e(view.id)}</b> {_e(labels)}</figcaption></figure>")
    for object_text in step.retrieval.objects:
        try:
            obj = graph.get_object(object_text)
        except NodeNotFound:
            continue
        uri = _data_uri(Image.fromarray(obj.best_crop.pixels))
        figures.append(f"<figure><img src='{uri}'><figcaption><b>{_e(obj.id)}</b> {_e(obj.label)}</figcaption></figure>")
    return f"<div class='images'>{''.join(figures)}</div>" if figures else "<p class='muted'>nothing retrieved</p>"


def _graph_summary(graph: SceneGraph) -> str:
    summary = graph.summary()
    rows = "".join(
        f"<tr><td>{_e(room.id)}</td><td>{_e(room.name)}</td><td>{_e(room.room_type or 'unknown')}</td>"
        f"<td>{room.area_m2:.1f}</td><td>{_e(', '.join(graph.get_object(o).label for o in room.object_ids))}</td>"
        f"<td>{_e(' '.join(str(v) for v in room.view_ids))}</td></tr>"
        for room in graph.rooms.values()
    )
    return (f"<p>{summary.rooms} rooms, {summary.views} views kept of {summary.frames_seen} frames, "
            f"{summary.objects} objects.</p><table><tr><th>room</th><th>name</th><th>type</th><th>m²</th>"
            f"<th>objects</th><th>views</th></tr>{rows}</table>")


def episode_report_html(
    trace: EpisodeTrace,
    graph: SceneGraph,
    plan: FloorPlan | None = None,
    outcome: EpisodeOutcome = EpisodeOutcome(),
    title: str = "ObsGraph episode",
) -> str:
    """The report page of an episode (module docstring); without a floor plan there is no map."""
    verdict = ""
    if outcome.correct is not None:
        css, word = ("right", "correct") if outcome.correct else ("wrong", "wrong")
        verdict = f" — <span class='{css}'>{word}</span>"
    reference = "" if outcome.reference_answer is None else f"<br>Reference: {_e(outcome.reference_answer)}"
    queries = trace.n_queries
    header = (f"<p><b>{_e(trace.task_kind)}</b>: {_e(trace.task_text)}<br>Answer: <b>{_e(trace.answer)}</b>{verdict}"
              f"{reference}<br>Method {_e(trace.method)}, {len(trace.steps)} steps, path {trace.path_length_m:.1f} m, "
              f"stopped by {_e(trace.stopped_by)}, {queries} reasoner queries, {trace.ledger_calls} LLM calls.</p>")
    picture = ""
    if plan is not None:
        picture = (f"<h2>Top-down map</h2><p class='muted'>red: trajectory (numbered steps); rings: option targets "
                   f"(blue frontier, orange room exploration); dots: chosen targets (purple: view refinement).</p>"
                   f"<img class='map' src='{_data_uri(draw_episode_map(plan, trace))}'>")
    rows = "".join(_step_row(step) for step in trace.steps)
    table = (f"<h2>Steps</h2><table><tr><th>step</th><th>where</th><th>retrieved</th><th>termination</th>"
             f"<th>options</th><th>choice</th><th>queries [images]</th><th>notes</th></tr>{rows}</table>")
    retrieving = [s for s in trace.steps if s.retrieval is not None]
    final = f"<h2>Retrieved at the last retrieval</h2>{_final_evidence(graph, retrieving[-1] if retrieving else None)}"
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{_e(title)}</title><style>{_STYLE}</style>"
            f"</head><body><h1>{_e(title)}</h1>{header}{picture}{table}{final}<h2>Scene graph</h2>"
            f"{_graph_summary(graph)}</body></html>")


def write_episode_report(
    out_dir: str | Path,
    trace: EpisodeTrace,
    graph: SceneGraph,
    plan: FloorPlan | None = None,
    outcome: EpisodeOutcome = EpisodeOutcome(),
    title: str = "ObsGraph episode",
) -> Path:
    """Write ``report.html`` (and, with a floor plan, ``episode_map.png``) to ``out_dir``; returns the
    page's path."""
    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    if plan is not None:
        draw_episode_map(plan, trace).save(folder / EPISODE_MAP_FILE)
    page = folder / REPORT_FILE
    page.write_text(episode_report_html(trace, graph, plan, outcome, title))
    return page
