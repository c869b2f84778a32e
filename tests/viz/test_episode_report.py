"""The episode page and map, on a hand-made three-step trace over the graph of test_graph_report."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from PIL import Image
from test_graph_report import make_graph

from obsgraph.agent.trace import (
    ActionRecord,
    ChoiceRecord,
    EpisodeTrace,
    LedgerDelta,
    OptionRecord,
    QueryRecord,
    RetrievalSummary,
    StepTrace,
    TerminationRecord,
)
from obsgraph.core.plan import FloorPlan, PlanRoom
from obsgraph.viz.episode_report import (
    EPISODE_MAP_LEGEND,
    EpisodeOutcome,
    draw_episode_map,
    episode_report_html,
    write_episode_report,
)
from obsgraph.viz.house_map import draw_house_top_down
from obsgraph.viz.labels import legend_height

PLAN = FloorPlan(
    (0.0, 0.0, 4.0, 2.0),
    rooms=(
        PlanRoom("kitchen", "kitchen", ((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0))),
        PlanRoom("bedroom", "bedroom", ((2.0, 0.0), (4.0, 0.0), (4.0, 2.0), (2.0, 2.0))),
    ),
)
FAR = OptionRecord("F0", "frontier", "frontier F0, 2.0 m away, ahead", 1, (3.5, 1.0))
NEAR = OptionRecord("F0", "frontier", "frontier F0, 1.0 m away, ahead", 1, (3.5, 1.0))
ROOM = OptionRecord("E1", "room_exploration", "unexplored part E1 of the kitchen <small>", 2, (1.0, 1.5))


def _step(
    index: int, xy: tuple[float, float], options: tuple[OptionRecord, ...], stop: bool, notes: tuple[str, ...] = ()
) -> StepTrace:
    choice = (
        None
        if stop
        else ChoiceRecord(
            options[0].option_id,
            options[0].kind,
            "best-scoring option",
            options[0].target_xy,
            0.0,
            "the precomputed target",
        )
    )
    action = ActionRecord("stop", answer="bed") if stop else ActionRecord("move_to", *options[0].target_xy, 0.0)
    return StepTrace(
        step=index,
        agent_xy=xy,
        agent_yaw=0.0,
        frame_indices=(index,),
        graph_rooms=2,
        graph_views=3,
        graph_objects=4,
        retrieval=RetrievalSummary(rooms=("R1",), views=("V1", "V2"), objects=("O2",)),
        termination=TerminationRecord(
            stop, "bed" if stop else None, 0.9 if stop else 0.1, "saw it" if stop else "not yet"
        ),
        activated_kinds=("frontier",),
        options=options,
        choice=choice,
        action=action,
        queries=(QueryRecord("termination", "offline", None, 1), QueryRecord("choose_option", "offline", None, 2)),
        ledger=LedgerDelta(),
        path_length_m=float(index),
        notes=notes,
        stop_reason="termination" if stop else None,
    )


TRACE = EpisodeTrace(
    "eqa",
    "Where is the bed?",
    "obsgraph",
    (
        _step(0, (0.5, 0.5), (FAR, ROOM), False, ("a note",)),
        _step(1, (1.5, 1.0), (NEAR, ROOM), False),
        _step(2, (3.0, 1.0), (), True),
    ),
    "bed",
    "termination",
    2.0,
    {},
)


def test_the_steps_table_has_one_details_per_step_and_each_option_text_once() -> None:
    page = episode_report_html(TRACE, make_graph(), PLAN, EpisodeOutcome("bed", True), title="episode <1>")
    assert page.count('<details class="step"') == 3 and "<title>episode &lt;1&gt;</title>" in page
    assert page.count("frontier F0, 2.0 m away") == 1 and page.count("frontier F0, 1.0 m away") == 1  # changed: again
    assert page.count("unexplored part E1 of the kitchen &lt;small&gt;") == 1 and "(as at step 0)" in page
    assert "<small>" not in page  # autoescaped
    assert page.count("<dt>notes</dt>") == 1 and "a note" in page  # a row only where the step has one
    assert "<dt>ledger</dt>" not in page  # no real model: no ledger row
    assert "<dt>options</dt>" in page.split('id="step-2"')[0] and "<dt>options</dt>" not in page.split('id="step-2"')[1]
    assert "stop: <b>bed</b> (termination)" in page and "correct" in page


def test_the_page_names_its_pictures_and_writes_each(tmp_path: Path) -> None:
    page_path = write_episode_report(tmp_path / "out", TRACE, make_graph(), PLAN)
    page = page_path.read_text(encoding="utf-8")
    tags = re.findall(r"<img [^>]*>", page)
    sources = [re.search(r'src="([^"]*)"', t).group(1) for t in tags]
    # the map, V1's picture (V2 kept no image) and O2's crop
    assert sources == ["episode_map.png", "images/V1.jpg", "images/O2.jpg"] and "data:image" not in page
    for tag, src in zip(tags, sources):
        width, height = (int(v) for v in re.search(r'width="(\d+)" height="(\d+)"', tag).groups())
        with Image.open(page_path.parent / src) as picture:
            assert picture.size == (width, height) and 'loading="lazy"' in tag
    with Image.open(page_path.parent / "images" / "O2.jpg") as crop:
        assert max(crop.size) == 128  # the 16 x 14 crop, upscaled
    assert episode_report_html(TRACE, make_graph()).count("<img ") == 2  # no plan: no map


def test_the_map_has_the_plan_its_markers_and_a_legend() -> None:
    picture = np.asarray(draw_episode_map(PLAN, TRACE))
    plain = np.asarray(draw_house_top_down(PLAN, 60.0, show_labels=False))
    band = legend_height(EPISODE_MAP_LEGEND, plain.shape[1])
    assert picture.shape == (plain.shape[0] + band, plain.shape[1], 3)
    assert (np.all(picture == (220, 30, 30), axis=-1)).sum() > 50  # the trajectory and its dots
    assert (np.all(picture == (0, 110, 230), axis=-1)).sum() > 10  # the frontier target
