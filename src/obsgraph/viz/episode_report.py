"""The HTML report of one episode: a read-only view of an :class:`~obsgraph.agent.trace.EpisodeTrace`.

The page (from the template ``episode_report.html.j2``; its pictures are files beside it,
:mod:`obsgraph.viz.pages`) shows:

- the task, the answer, the reference answer and whether it matched, the path length and why the
  episode ended;
- the **top-down map** (:func:`draw_episode_map`): the floor plan's map of
  :func:`~obsgraph.viz.house_map.draw_house_top_down` with the trajectory as a polyline (a dot
  per step position, numbered), every option target offered at any step as a small ring in its
  kind's colour, and each step's chosen target as a filled dot joined to where the agent stood;
- the **steps table**: one collapsed ``<details>`` per step whose summary line says where the
  agent stood, how far it had walked, what it chose (or answered) and the termination decision;
  opened, it shows only what the step has: what was retrieved, the termination's reason, the
  options offered (each option's text once: an option offered again with the same text points
  to the step that showed it), the choice's reason and target, the reasoner queries, the
  ledger's calls and tokens (when a real model was called) and the notes;
- the **final evidence**: the views and object crops (:data:`EVIDENCE_CROP_PX` on their longer
  side) retrieved at the last retrieval;
- the **graph summary**: layer sizes and, per room, its type, objects and views.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from PIL import Image, ImageDraw

from obsgraph.agent.trace import EpisodeTrace, StepTrace
from obsgraph.core.errors import ConfigError, NodeNotFound
from obsgraph.core.plan import FloorPlan
from obsgraph.graph.scene_graph import SceneGraph
from obsgraph.viz.house_map import draw_house_top_down, plan_labels, scale_bar_box
from obsgraph.viz.labels import Box, LegendEntry, MapLabel, append_legend, draw_labels
from obsgraph.viz.pages import (
    IMAGES_DIR,
    PageFile,
    PageImage,
    clear_page_images,
    fit_size,
    fitted,
    render_page,
    write_page_files,
)

__all__ = [
    "EPISODE_MAP_FILE",
    "EPISODE_MAP_LEGEND",
    "EVIDENCE_CROP_PX",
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
#: The longer side of an object crop among the retrieved pictures (small crops are upscaled).
EVIDENCE_CROP_PX = 128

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


def draw_episode_map(
    plan: FloorPlan, trace: EpisodeTrace, pixels_per_m: float = 60.0, margin_px: int = 40, label_size_px: int = 10
) -> Image.Image:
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
    image = draw_house_top_down(
        plan, pixels_per_m=pixels_per_m, margin_px=margin_px, show_labels=False, label_size_px=label_size_px
    )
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
    steps = [
        MapLabel(str(step.step), xy, label_size_px + 1, (0, 0, 0), 2, centred=False)
        for step, xy in zip(trace.steps, points)
    ]
    n_rooms = len(plan.rooms)
    draw_labels(image, [*labels[:n_rooms], *steps, *labels[n_rooms:]], obstacles)
    return append_legend(image, EPISODE_MAP_LEGEND)


def _option_rows(trace: EpisodeTrace) -> list[list[dict[str, Any]]]:
    """Per step its options, each with its text the first time that text is offered under that
    id and, when the same id offers the same text again, the step where it was shown instead."""
    shown: dict[str, tuple[str, int]] = {}
    rows = []
    for step in trace.steps:
        options = []
        for option in step.options:
            earlier = shown.get(option.option_id)
            same = earlier is not None and earlier[0] == option.description
            if not same:
                shown[option.option_id] = (option.description, step.step)
            options.append(
                {
                    "id": option.option_id,
                    "kind": option.kind.replace("_", " "),
                    "text": None if same else option.description,
                    "same_as": earlier[1] if same and earlier is not None else None,
                    "n_images": option.n_images,
                }
            )
        rows.append(options)
    return rows


def _step_context(step: StepTrace, options: list[dict[str, Any]]) -> dict[str, Any]:
    """What the steps table shows of one step: a summary line, then only the parts it has."""
    found = step.retrieval
    retrieved = None if found is None else " ".join((*found.rooms, *found.views, *found.objects)) or "nothing"
    queries: dict[str, int] = {}
    for query in step.queries:
        queries[query.query] = queries.get(query.query, 0) + 1
    return {
        "step": step.step,
        "where": f"({step.agent_xy[0]:.2f}, {step.agent_xy[1]:.2f})",
        "path_m": step.path_length_m,
        "choice": step.choice,
        "choice_kind": None if step.choice is None else step.choice.kind.replace("_", " "),
        "answer": step.action.answer,
        "stop_reason": step.stop_reason,
        "termination": step.termination,
        "retrieved": retrieved,
        "classes": ", ".join(found.classes) if found is not None else "",
        "retrieval_notes": list(found.notes) if found is not None else [],
        "options": options,
        "queries": [f"{name} ×{n}" if n > 1 else name for name, n in queries.items()],
        "n_queries": step.n_queries,
        "n_query_images": step.n_query_images,
        "violations": sorted({v for q in step.queries for v in q.violations}),
        "ledger": step.ledger if step.ledger.calls else None,
        "notes": list(step.notes),
    }


def _evidence_files(graph: SceneGraph, step: StepTrace | None) -> list[tuple[PageFile, str, str]]:
    """The pictures retrieved at ``step``: ``(file, id, caption)`` per view with a kept image and
    per object (its best crop, :data:`EVIDENCE_CROP_PX` on its longer side)."""
    if step is None or step.retrieval is None:
        return []
    files = []
    for view_text in step.retrieval.views:
        try:
            view = graph.get_view(view_text)
        except NodeNotFound:
            continue
        if view.image is not None:
            labels = ", ".join(graph.get_object(o).label for o in view.object_ids)
            image = PageImage(f"{IMAGES_DIR}/{view.id}.jpg", view.image.width, view.image.height, str(view.id))
            rgb = view.image.rgb
            files.append((PageFile(image, functools.partial(Image.fromarray, rgb)), str(view.id), labels))
    for object_text in step.retrieval.objects:
        try:
            obj = graph.get_object(object_text)
        except NodeNotFound:
            continue
        crop_h, crop_w = obj.best_crop.pixels.shape[:2]
        width, height = fit_size(crop_w, crop_h, EVIDENCE_CROP_PX)
        image = PageImage(f"{IMAGES_DIR}/{obj.id}.jpg", width, height, f"{obj.id} {obj.label}")
        files.append(
            (PageFile(image, functools.partial(fitted, obj.best_crop.pixels, EVIDENCE_CROP_PX)), str(obj.id), obj.label)
        )
    return files


def _map_file(picture: Image.Image) -> PageFile:
    return PageFile(
        PageImage(EPISODE_MAP_FILE, picture.width, picture.height, "top-down map of the episode"), lambda: picture
    )


def _page(
    trace: EpisodeTrace,
    graph: SceneGraph,
    map_file: PageFile | None,
    evidence: list[tuple[PageFile, str, str]],
    outcome: EpisodeOutcome,
    title: str,
) -> str:
    summary = graph.summary()
    rooms = [
        {
            "id": str(room.id),
            "name": room.name,
            "room_type": room.room_type or "unknown",
            "area_m2": room.area_m2,
            "objects": ", ".join(graph.get_object(o).label for o in room.object_ids),
            "views": " ".join(str(v) for v in room.view_ids),
        }
        for room in graph.rooms.values()
    ]
    return render_page(
        "episode_report.html.j2",
        title=title,
        crop_px=EVIDENCE_CROP_PX,
        trace=trace,
        outcome=outcome,
        map=None if map_file is None else map_file.image,
        steps=[_step_context(step, options) for step, options in zip(trace.steps, _option_rows(trace))],
        evidence=[{"image": f.image, "id": node, "caption": caption} for f, node, caption in evidence],
        retrieved_any=any(s.retrieval is not None for s in trace.steps),
        summary=summary,
        rooms=rooms,
        room_columns={"objects": any(r["objects"] for r in rooms), "views": any(r["views"] for r in rooms)},
    )


def _last_retrieval(trace: EpisodeTrace) -> StepTrace | None:
    retrieving = [s for s in trace.steps if s.retrieval is not None]
    return retrieving[-1] if retrieving else None


def episode_report_html(
    trace: EpisodeTrace,
    graph: SceneGraph,
    plan: FloorPlan | None = None,
    outcome: EpisodeOutcome = EpisodeOutcome(),
    title: str = "ObsGraph episode",
) -> str:
    """The report page of an episode (module docstring), from the template
    ``episode_report.html.j2``; it names its pictures as :func:`write_episode_report` writes them
    next to it. Without a floor plan there is no map."""
    map_file = None if plan is None else _map_file(draw_episode_map(plan, trace))
    return _page(trace, graph, map_file, _evidence_files(graph, _last_retrieval(trace)), outcome, title)


def write_episode_report(
    out_dir: str | Path,
    trace: EpisodeTrace,
    graph: SceneGraph,
    plan: FloorPlan | None = None,
    outcome: EpisodeOutcome = EpisodeOutcome(),
    title: str = "ObsGraph episode",
) -> Path:
    """Write ``report.html``, ``episode_map.png`` (with a floor plan) and the retrieved pictures
    (``images/``; those of an earlier report there are removed first) to ``out_dir``; returns
    the page's path."""
    folder = Path(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    clear_page_images(folder)
    map_file = None if plan is None else _map_file(draw_episode_map(plan, trace))
    evidence = _evidence_files(graph, _last_retrieval(trace))
    write_page_files(folder, [f for f, _, _ in evidence] + ([] if map_file is None else [map_file]))
    page = folder / REPORT_FILE
    page.write_text(_page(trace, graph, map_file, evidence, outcome, title), encoding="utf-8")
    return page
