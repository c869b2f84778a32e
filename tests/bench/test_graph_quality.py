"""Graph quality: the matching metrics on hand-made cases, and one run on a tiny house."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from obsgraph.bench.graph_build import BuildConfig, build_scene_graph
from obsgraph.bench.graph_quality import (
    GraphQualityConfig,
    GraphQualityRecord,
    GraphQualityRunner,
    RegionMatch,
    f1_score,
    format_graph_quality_table,
    match_regions,
    score_object_matches,
    size_class,
    summarise_graph_quality,
)
from obsgraph.bench.results import CHECKSUM_KEY, record_checksum
from obsgraph.cli.main import main
from obsgraph.core.errors import ConfigError, FormatError

TINY = dict(
    houses=1,
    seed=5,
    rig_width=96,
    rig_height=72,
    renderer="numpy",
    look_around_views=2,
    n_rooms=2,
    room_classifier="oracle",
)


# --- objects -------------------------------------------------------------------------------------


def test_object_precision_recall_duplicates_on_hand_made_nodes() -> None:
    # Nodes: two of object 1, one of object 2 (seen with too few pixels), one of a wall id, one without votes.
    scores = score_object_matches([1, 1, 2, 99, None], real_objects={1, 2, 3}, seen_objects={1, 3})
    assert scores.n_nodes == 5 and scores.n_matched_nodes == 3 and scores.n_matched_objects == 2
    assert scores.precision == pytest.approx(3 / 5)
    assert scores.recall == pytest.approx(1 / 2)  # object 3 was seen but has no node
    assert scores.duplicates == pytest.approx((3 - 2) / 2)


def test_object_scores_without_nodes_or_matches_are_none() -> None:
    empty = score_object_matches([], real_objects={1}, seen_objects={1})
    assert empty.precision is None and empty.recall == 0.0 and empty.duplicates is None
    nothing_seen = score_object_matches([7], real_objects={1}, seen_objects=set())
    assert nothing_seen.precision == 0.0 and nothing_seen.recall is None and nothing_seen.duplicates is None
    with pytest.raises(ConfigError, match="not among the real objects"):
        score_object_matches([1], real_objects={1}, seen_objects={2})


def test_size_classes_by_the_largest_side() -> None:
    assert [size_class(s) for s in (0.0, 0.29, 0.3, 0.99, 1.0, 5.0)] == [
        "small",
        "small",
        "medium",
        "medium",
        "large",
        "large",
    ]
    with pytest.raises(ConfigError):
        size_class(-1.0)


# --- rooms ---------------------------------------------------------------------------------------


def test_region_matching_is_one_to_one_and_greedy_by_iou() -> None:
    predicted = np.array([[1, 1, 1, 1, 2, 2, 3, 0]])
    true = np.array([[1, 1, 1, 2, 2, 2, 3, 3]])
    matches = match_regions(predicted, true, 0.5)
    # (1, 1): 3 / 4; (2, 2): 2 / 3; (3, 3): 1 / 2; (1, 2): 1 / 6 is below the threshold.
    assert matches == (RegionMatch(1, 1, 0.75), RegionMatch(2, 2, pytest.approx(2 / 3)), RegionMatch(3, 3, 0.5))
    assert match_regions(predicted, true, 0.7) == (RegionMatch(1, 1, 0.75),)


def test_a_region_spanning_two_rooms_matches_only_one() -> None:
    # One predicted region over two true rooms of equal share: IoU 0.5 with each, the tie goes to room 1.
    predicted = np.array([[1, 1, 1, 1]])
    true = np.array([[1, 1, 2, 2]])
    assert match_regions(predicted, true, 0.5) == (RegionMatch(1, 1, 0.5),)
    # A split room: two predicted regions, each half of one true room, match it once.
    assert match_regions(true, predicted, 0.5) == (RegionMatch(1, 1, 0.5),)


def test_region_matching_rejects_bad_input() -> None:
    with pytest.raises(FormatError, match="one shape"):
        match_regions(np.zeros((2, 2), int), np.zeros((2, 3), int), 0.5)
    with pytest.raises(FormatError, match="non-negative"):
        match_regions(np.full((1, 1), -1), np.zeros((1, 1), int), 0.5)
    with pytest.raises(ConfigError, match="min_iou"):
        match_regions(np.zeros((1, 1), int), np.zeros((1, 1), int), 0.0)


def test_f1() -> None:
    # 1 matched pair of 2 graph rooms and 3 real rooms.
    assert f1_score(1 / 2, 1 / 3) == pytest.approx(0.4)
    assert f1_score(0.0, 0.0) == 0.0 and f1_score(None, 0.5) is None and f1_score(1.0, 1.0) == 1.0


def test_config_rejects_bad_settings() -> None:
    with pytest.raises(ConfigError, match="room_iou"):
        GraphQualityConfig(room_iou=0.0)
    with pytest.raises(ConfigError, match="memories"):
        GraphQualityConfig(memories=("obsgraph", "telepathy"))
    with pytest.raises(ConfigError, match="min_pixels"):
        GraphQualityConfig(min_pixels=0)
    with pytest.raises(ConfigError):
        GraphQualityConfig(houses=0)


# --- a tiny run ----------------------------------------------------------------------------------


class CountingFactory:
    """The CLI's graph factory (oracle perception) with a call log; oracle room types (no MiniLM)."""

    def __init__(self) -> None:
        self.calls: list[str] = []

    def __call__(self, episode, memory):
        self.calls.append(memory)
        builder, _ = build_scene_graph(
            episode, BuildConfig(view_layer=memory, room_classifier="oracle"), progress=False
        )
        return builder.graph


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, GraphQualityRunner, CountingFactory, int]:
    out = tmp_path_factory.mktemp("graph_quality")
    factory = CountingFactory()
    runner = GraphQualityRunner(GraphQualityConfig(**TINY, progress=False), out, factory)
    return out, runner, factory, runner.run()


def _fractions(record: GraphQualityRecord) -> dict[str, float | None]:
    o, r, v = record.objects, record.rooms, record.views
    values = {name: getattr(o, name) for name in ("precision", "recall", "label_accuracy")}
    values.update(
        {
            name: getattr(r, name)
            for name in (
                "room_precision",
                "room_recall",
                "room_f1",
                "room_type_accuracy",
                "floor_coverage",
                "object_room_share",
                "object_room_accuracy",
            )
        }
    )
    values.update({name: getattr(v, name) for name in ("view_room_accuracy", "view_room_contains", "size_kept")})
    for size in o.by_size:
        values[f"{size.size} precision"], values[f"{size.size} recall"] = size.precision, size.recall
    return values


def test_a_tiny_run_writes_one_record_per_house_and_memory(run) -> None:
    out, runner, factory, made = run
    assert made == 2 and sorted(factory.calls) == ["3dmem", "obsgraph"]
    for memory in ("obsgraph", "3dmem"):
        stored = json.loads((out / memory / "5.json").read_text())
        data = {k: v for k, v in stored.items() if k != CHECKSUM_KEY}
        assert stored[CHECKSUM_KEY] == record_checksum(data)
        record = GraphQualityRecord.from_json_dict(data)
        assert record.house_seed == 5 and record.memory == memory and record.to_json_dict() == data
        for name, value in _fractions(record).items():
            assert value is None or 0.0 <= value <= 1.0, name
        o = record.objects
        assert o.n_nodes > 0 and 0 < o.n_real_seen <= o.n_real_objects and o.precision is not None
        assert o.duplicates is not None and o.duplicates >= 0.0 and math.isfinite(o.centre_error_m)
        assert [s.size for s in o.by_size] == ["small", "medium", "large"]
        assert sum(s.n_nodes for s in o.by_size) == o.n_nodes
        assert sum(s.n_real_seen for s in o.by_size) == o.n_real_seen
        assert record.rooms.n_real_rooms == 2 and record.rooms.n_matched <= 2
        # ground-truth room types: some objects get a room, and each one gets its own room's node
        assert record.rooms.object_room_share is not None and record.rooms.object_room_share > 0.0
        assert record.rooms.object_room_accuracy == 1.0
        assert 0 < record.views.n_views <= record.views.n_frames
    # Same object layer under both memories; only the views differ.
    obsgraph, threedmem = (runner.results()[m][0] for m in ("obsgraph", "3dmem"))
    assert obsgraph.objects.n_nodes == threedmem.objects.n_nodes
    assert (out / "houses" / "5" / "tour" / "episode.json").is_file()


def test_a_rerun_makes_nothing_and_other_settings_are_refused(run) -> None:
    out, runner, factory, _ = run
    before = len(factory.calls)
    assert GraphQualityRunner(GraphQualityConfig(**TINY, progress=False), out, factory).run() == 0
    assert len(factory.calls) == before
    with pytest.raises(ConfigError, match="other settings"):
        GraphQualityRunner(GraphQualityConfig(**{**TINY, "min_pixels": 10}, progress=False), out, factory).run()


def test_an_edited_record_is_moved_aside_and_scored_again(run) -> None:
    out, runner, factory, _ = run
    path = out / "obsgraph" / "5.json"
    original = json.loads(path.read_text())
    path.write_text(json.dumps({**original, "build_s": 0.0}))  # a hand edit keeps the old checksum
    with pytest.warns(UserWarning, match="does not match"):
        assert runner.results()["obsgraph"] == ()  # a summary never counts it
    assert (out / "obsgraph" / "5.json.damaged").is_file() and not path.exists()
    assert GraphQualityRunner(GraphQualityConfig(**TINY, progress=False), out, factory).run() == 1
    assert runner.results()["obsgraph"][0].house_seed == 5


def test_summary_and_table(run) -> None:
    _, runner, _, _ = run
    summaries = summarise_graph_quality(runner.results())
    assert [s.memory for s in summaries] == ["obsgraph", "3dmem"] and all(s.n_houses == 1 for s in summaries)
    record = runner.results()["obsgraph"][0]
    assert summaries[0].precision == record.objects.precision and summaries[0].room_f1 == record.rooms.room_f1
    table = format_graph_quality_table(summaries)
    lines = table.splitlines()
    assert lines[0].startswith("memory") and lines[2].startswith("obsgraph") and lines[3].startswith("3dmem")
    assert format_graph_quality_table(()) == "no results"


def test_the_cli_resumes_the_run_and_writes_the_summary(run, capsys: pytest.CaptureFixture[str]) -> None:
    out, _, _, _ = run
    code = main(
        [
            "bench",
            "graph",
            "--suite",
            "embedded",
            "--houses",
            "1",
            "--seed",
            "5",
            "--out",
            str(out),
            "--rooms",
            "2",
            "--width",
            "96",
            "--height",
            "72",
            "--renderer",
            "numpy",
            "--look-around-views",
            "2",
            "--room-classifier",
            "oracle",
            "--no-progress",
        ]
    )
    printed = capsys.readouterr().out
    assert code == 0 and "0 graphs scored now" in printed and "obsgraph" in printed
    assert [m["memory"] for m in json.loads((out / "summary.json").read_text())["methods"]] == ["obsgraph", "3dmem"]
    assert (out / "summary.md").read_text().startswith("```")


# --- faults the benchmark found, pinned ----------------------------------------------------------


def test_one_object_seen_from_many_angles_is_one_node() -> None:
    """House 5 (2 rooms) at 160 × 120: with colour histograms alone, one fridge, stove, TV and
    armchair were each kept as 2–4 nodes (duplicates 0.36). With the detector's label as the
    semantic part of the crop embedding (as CLIP crops of one object agree), those are one node
    each."""
    from obsgraph.bench.em_eqa import EmbeddedSuiteConfig, tour_opener
    from obsgraph.bench.graph_quality import score_graph, tour_pixel_counts
    from obsgraph.envs.embedded.house import HouseConfig, generate_house

    house = generate_house(5, HouseConfig(n_rooms=2))
    suite = EmbeddedSuiteConfig(houses=1, seed=5, rig_width=160, rig_height=120, look_around_views=4, n_rooms=2)
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        episode = tour_opener(house, Path(folder) / "tour", suite)()
        builder, _ = build_scene_graph(episode, BuildConfig(room_classifier="oracle"), progress=False)
        pixels = tour_pixel_counts(episode, [o.instance_id for o in house.ground_truth().objects])
    record = score_graph(builder.graph, house, pixels, "obsgraph")
    split = {c.category for c in record.objects.duplicates_by_category}
    assert not split & {"stove", "tv", "armchair"}, record.objects.duplicates_by_category
    # 0.051 before the cleanup merged a fridge's side face into its front (merge_radius_m)
    assert record.objects.duplicates <= 0.03 and record.objects.recall == 1.0


def test_the_strip_outside_the_outer_walls_is_not_floor() -> None:
    """House 3000: the bounds reach 8 cm past the outer walls; that strip was segmented as a room
    of its own (room precision 0.9 on that house)."""
    from obsgraph.bench.embedded_oracle import house_free_space
    from obsgraph.envs.embedded.house import HouseConfig, generate_house
    from obsgraph.graph.rooms import segment_rooms

    house = generate_house(3000, HouseConfig())
    free = house_free_space(house)
    segmentation = segment_rooms(free.free_mask, free.cell_size_m, free.origin_xy)
    rows, cols = np.nonzero(segmentation.labels)
    xy = np.array(free.origin_xy) + (np.stack([cols, rows], axis=1) + 0.5) * free.cell_size_m
    inside = np.zeros(len(xy), bool)
    for room in house.rooms:
        inside |= room.contains(xy)
    assert inside.mean() > 0.999  # every segmented cell lies in a room of the house
    assert len(segmentation.regions) <= len(house.rooms)


@pytest.mark.slow
def test_rooms_of_house_0_take_the_house_names() -> None:
    """The issue's house 0: the graph numbered same-type rooms in the order it found them ("R7
    bathroom 2" for the house's bathroom 1). With one numbering rule for both, every graph room
    matched to a house room carries that room's name."""
    import tempfile

    from obsgraph.bench.em_eqa import EmbeddedSuiteConfig, tour_opener
    from obsgraph.bench.graph_quality import score_graph, tour_pixel_counts
    from obsgraph.envs.embedded.house import generate_house

    house = generate_house(0)
    suite = EmbeddedSuiteConfig(houses=1, seed=0, rig_width=160, rig_height=120, look_around_views=4)
    with tempfile.TemporaryDirectory() as folder:
        episode = tour_opener(house, Path(folder) / "tour", suite)()
        builder, _ = build_scene_graph(episode, BuildConfig(room_classifier="oracle"), progress=False)
        pixels = tour_pixel_counts(episode, [o.instance_id for o in house.ground_truth().objects])
    graph = builder.graph
    record = score_graph(graph, house, pixels, "obsgraph")
    assert record.rooms.room_f1 == 1.0 and sum(r.room_type == "bathroom" for r in house.rooms) == 2
    names = {p.graph_room: p.real_name for p in record.rooms.pairs}
    assert {graph.get_room(r).name for r in names} == {r.name for r in house.rooms}
    assert all(graph.get_room(r).name == real for r, real in names.items())
