"""Benchmark metrics with hand-computed values: LLM-Match, LLM-SPL, GOAT success / SPL, bootstrap."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from obsgraph.bench.datasets import load_aeqa, load_llm_match_marks
from obsgraph.bench.metrics import (
    AEQAOutcome,
    GOATMetricsConfig,
    PairedComparison,
    SubtaskOutcome,
    aggregate_aeqa,
    aggregate_goat,
    aggregate_llm_match,
    bootstrap_ci,
    goat_spl,
    goat_success,
    llm_match_score,
    llm_spl_weight,
    paired_comparison,
)
from obsgraph.core import ConfigError, FormatError, config_from_dict

SHARED_DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data"


# -- LLM-Match ------------------------------------------------------------------------------


def test_llm_match_score_maps_marks_to_points() -> None:
    assert [llm_match_score(s) for s in (1, 2, 3, 4, 5)] == [0.0, 25.0, 50.0, 75.0, 100.0]
    assert llm_match_score(np.int64(4)) == 75.0


@pytest.mark.parametrize("bad", [0, 6, 2.5, True, "3", None])
def test_llm_match_score_rejects_marks_outside_1_to_5(bad: object) -> None:
    with pytest.raises(FormatError, match="integer in 1..5"):
        llm_match_score(bad)  # type: ignore[arg-type]


def test_aggregate_llm_match_overall_and_per_category() -> None:
    summary = aggregate_llm_match(
        [5, 1, 3, 4], ["world knowledge", "object recognition", "object recognition", "world knowledge"]
    )
    # (100 + 0 + 50 + 75) / 4; world knowledge (100 + 75) / 2; object recognition (0 + 50) / 2.
    assert summary.overall == 56.25 and summary.count == 4
    assert [(g.name, g.mean, g.count) for g in summary.per_category] == [
        ("object recognition", 25.0, 2),
        ("world knowledge", 87.5, 2),
    ]
    assert summary.find_category("world knowledge").mean == 87.5
    assert summary.find_category("spatial understanding") is None


def test_aggregate_llm_match_errors() -> None:
    with pytest.raises(FormatError, match="2 marks but 1 categories"):
        aggregate_llm_match([1, 2], ["a"])
    with pytest.raises(FormatError, match="at least one"):
        aggregate_llm_match([], [])
    with pytest.raises(FormatError, match="1..5"):
        aggregate_llm_match([7], ["a"])


# -- LLM-SPL --------------------------------------------------------------------------------


def test_llm_spl_weight() -> None:
    assert llm_spl_weight(10.0, 5.0) == 1.0  # shorter than the human path: no bonus
    assert llm_spl_weight(10.0, 20.0) == 0.5
    assert llm_spl_weight(10.0, math.inf) == 0.0  # unanswered
    for reference, agent in ((0.0, 1.0), (math.inf, 1.0), (1.0, -1.0), (1.0, math.nan)):
        with pytest.raises(FormatError, match="path length"):
            llm_spl_weight(reference, agent)


def test_aggregate_aeqa_by_hand() -> None:
    outcomes = [
        AEQAOutcome("q1", "A", raw_score=5, reference_path_length_m=10.0, agent_path_length_m=20.0),  # 100 · 0.5
        AEQAOutcome("q2", "A", raw_score=3, reference_path_length_m=8.0, agent_path_length_m=4.0),  # 50 · 1
        AEQAOutcome("q3", "B", raw_score=4, reference_path_length_m=5.0),  # blind mark, weight 0
    ]
    summary = aggregate_aeqa(outcomes)
    assert summary.llm_match == 75.0  # (100 + 50 + 75) / 3
    assert summary.llm_spl == pytest.approx(100.0 / 3.0)  # (50 + 50 + 0) / 3
    assert (summary.count, summary.answered_count) == (3, 2)
    assert [(g.name, g.llm_match, g.llm_spl, g.count) for g in summary.per_category] == [
        ("A", 75.0, 50.0, 2),
        ("B", 75.0, 0.0, 1),
    ]
    assert summary.find_category("B").llm_spl == 0.0 and summary.find_category("C") is None
    assert [o.answered for o in outcomes] == [True, True, False]


def test_aeqa_outcome_validation() -> None:
    with pytest.raises(FormatError, match="question q1: an LLM-Match mark"):
        AEQAOutcome("q1", "A", raw_score=0, reference_path_length_m=1.0)
    with pytest.raises(FormatError, match="reference path length"):
        AEQAOutcome("q1", "A", raw_score=1, reference_path_length_m=0.0)
    with pytest.raises(FormatError, match="appears twice"):
        aggregate_aeqa([AEQAOutcome("q1", "A", 1, 1.0), AEQAOutcome("q1", "A", 2, 1.0)])
    with pytest.raises(FormatError, match="at least one"):
        aggregate_aeqa([])


# -- GOAT-Bench -----------------------------------------------------------------------------


def _outcome(episode: int, index: int, kind: str, final: float, shortest: float, walked: float) -> SubtaskOutcome:
    return SubtaskOutcome("00877-4ok3usBNeis", episode, index, kind, final, shortest, walked)  # type: ignore[arg-type]


OUTCOMES = [
    _outcome(0, 0, "object", final=0.5, shortest=4.0, walked=8.0),  # success, SPL 4/8
    _outcome(0, 1, "description", final=1.5, shortest=3.0, walked=3.0),  # failure
    _outcome(1, 0, "image", final=0.2, shortest=2.0, walked=1.0),  # success, SPL 2/max(2, 1) = 1
    _outcome(1, 1, "object", final=1.0, shortest=1.0, walked=1.0),  # exactly 1 m: failure (strictly below)
]


def test_goat_success_and_spl_per_subtask() -> None:
    assert [goat_success(o) for o in OUTCOMES] == [True, False, True, False]
    assert [goat_spl(o) for o in OUTCOMES] == [0.5, 0.0, 1.0, 0.0]
    official = GOATMetricsConfig(success_distance_m=0.25)
    assert [goat_success(o, official) for o in OUTCOMES] == [False, False, True, False]
    lenient = GOATMetricsConfig(success_distance_m=2.0)
    assert [goat_spl(o, lenient) for o in OUTCOMES] == [0.5, 1.0, 1.0, 1.0]
    # Already at the goal: l = p = 0 counts as a perfect path.
    assert goat_spl(_outcome(0, 5, "image", final=0.1, shortest=0.0, walked=0.0)) == 1.0


def test_aggregate_goat_by_hand() -> None:
    summary = aggregate_goat(OUTCOMES)
    assert (summary.success_rate_pct, summary.spl_pct, summary.count) == (50.0, 37.5, 4)
    assert summary.success_distance_m == 1.0
    assert [(g.name, g.success_rate_pct, g.spl_pct, g.count) for g in summary.per_kind] == [
        ("object", 50.0, 25.0, 2),
        ("description", 0.0, 0.0, 1),
        ("image", 100.0, 100.0, 1),
    ]
    assert summary.find_kind("image").spl_pct == 100.0
    assert [(e.episode_id, e.success_rate_pct, e.spl_pct, e.count) for e in summary.per_episode] == [
        (0, 50.0, 25.0, 2),
        (1, 50.0, 50.0, 2),
    ]
    official = aggregate_goat(OUTCOMES, GOATMetricsConfig(success_distance_m=0.25))
    assert (official.success_rate_pct, official.spl_pct) == (25.0, 25.0)
    assert aggregate_goat(OUTCOMES[:1]).find_kind("image") is None


def test_goat_validation() -> None:
    with pytest.raises(FormatError, match="kind must be one of"):
        _outcome(0, 0, "point", 0.0, 1.0, 1.0)
    with pytest.raises(FormatError, match="shortest_path_length_m must be finite"):
        _outcome(0, 0, "object", 0.0, math.inf, 1.0)
    with pytest.raises(FormatError, match="agent_path_length_m"):
        _outcome(0, 0, "object", 0.0, 1.0, -1.0)
    with pytest.raises(FormatError, match="final_distance_m"):
        _outcome(0, 0, "object", math.nan, 1.0, 1.0)
    assert not goat_success(_outcome(0, 0, "object", math.inf, 1.0, 1.0))  # unreachable goal: a failure
    with pytest.raises(FormatError, match="appears twice"):
        aggregate_goat([OUTCOMES[0], OUTCOMES[0]])
    with pytest.raises(FormatError, match="at least one"):
        aggregate_goat([])
    with pytest.raises(ConfigError, match="success_distance_m"):
        GOATMetricsConfig(success_distance_m=0.0)
    assert config_from_dict(GOATMetricsConfig, {"success_distance_m": 0.25}).success_distance_m == 0.25
    with pytest.raises(ConfigError, match="unknown key"):
        config_from_dict(GOATMetricsConfig, {"success_radius_m": 0.25})


@settings(max_examples=50, deadline=None)
@given(
    final=st.floats(0.0, 5.0),
    shortest=st.floats(0.0, 50.0),
    walked=st.floats(0.0, 50.0),
    radius=st.floats(0.05, 3.0),
)
def test_goat_spl_is_bounded_by_success(final: float, shortest: float, walked: float, radius: float) -> None:
    outcome = _outcome(0, 0, "object", final, shortest, walked)
    config = GOATMetricsConfig(success_distance_m=radius)
    spl = goat_spl(outcome, config)
    assert 0.0 <= spl <= float(goat_success(outcome, config))


# -- bootstrap ------------------------------------------------------------------------------


def test_bootstrap_ci_by_hand() -> None:
    assert bootstrap_ci([2.0, 2.0, 2.0]) == (2.0, 2.0)
    # Resample means of {0, 1} are 0, 0.5, 1 with probabilities 1/4, 1/2, 1/4: the 2.5 % and 97.5 % quantiles are 0 and 1.
    assert bootstrap_ci([0.0, 1.0], n=4000) == (0.0, 1.0)
    # A normal sample of 400: the 95 % interval is about mean ± 1.96 σ/√n = ± 0.098.
    sample = np.random.default_rng(3).normal(0.0, 1.0, 400)
    low, high = bootstrap_ci(sample, n=2000)
    assert low < sample.mean() < high and 0.16 < high - low < 0.24


def test_bootstrap_ci_is_seeded() -> None:
    values = np.arange(30, dtype=float) ** 2
    assert bootstrap_ci(values, seed=5) == bootstrap_ci(values, seed=5)
    assert bootstrap_ci(values, seed=5) != bootstrap_ci(values, seed=6)
    assert bootstrap_ci([True, False, True, True]) == bootstrap_ci([1.0, 0.0, 1.0, 1.0])


@settings(max_examples=40, deadline=None)
@given(values=st.lists(st.floats(-100.0, 100.0), min_size=1, max_size=40), seed=st.integers(0, 2**32 - 1))
def test_bootstrap_ci_properties(values: list[float], seed: int) -> None:
    low, high = bootstrap_ci(values, n=200, seed=seed)
    tolerance = 1e-9 * (1.0 + max(abs(v) for v in values))
    assert min(values) - tolerance <= low <= high <= max(values) + tolerance
    narrow_low, narrow_high = bootstrap_ci(values, n=200, seed=seed, alpha=0.5)  # same resamples, inner quantiles
    assert low <= narrow_low <= narrow_high <= high


def test_bootstrap_ci_errors() -> None:
    with pytest.raises(FormatError, match="non-empty 1-D"):
        bootstrap_ci([])
    with pytest.raises(FormatError, match="non-empty 1-D"):
        bootstrap_ci([[1.0, 2.0]])
    with pytest.raises(FormatError, match="finite"):
        bootstrap_ci([1.0, math.nan])
    with pytest.raises(ConfigError, match="positive integer"):
        bootstrap_ci([1.0], n=0)
    with pytest.raises(ConfigError, match="alpha"):
        bootstrap_ci([1.0], alpha=1.0)


# -- paired comparison ----------------------------------------------------------------------

_METHOD = {"a": 100.0, "b": 50.0, "c": 0.0, "d": 75.0, "only-method": 100.0}
_REFERENCE = {"d": 0.0, "c": 25.0, "b": 50.0, "a": 50.0, "only-reference": 0.0}


def test_paired_comparison_by_hand() -> None:
    c = paired_comparison(_METHOD, _REFERENCE, n=2000, seed=4)
    # Shared a, b, c, d: differences +50, 0, −25, +75 -> 2 wins (a, d), 1 loss (c), 1 tie (b), mean 100/4.
    assert (c.n_pairs, c.wins, c.losses, c.ties) == (4, 2, 1, 1)
    assert c.mean_difference == pytest.approx(25.0)
    assert c.ci_low < c.mean_difference < c.ci_high and -25.0 <= c.ci_low and c.ci_high <= 75.0
    # The interval is the bootstrap of the pairs' differences in sorted id order, with the same draws.
    assert (c.ci_low, c.ci_high) == bootstrap_ci([50.0, 0.0, -25.0, 75.0], n=2000, seed=4)
    assert c.format_short() == f"2/1 +25.0 [{c.ci_low:.1f}, {c.ci_high:.1f}]"
    # The reverse: wins and losses swap, the difference changes sign.
    back = paired_comparison(_REFERENCE, _METHOD, n=2000, seed=4)
    assert (back.wins, back.losses, back.ties) == (1, 2, 1) and back.mean_difference == pytest.approx(-25.0)


def test_paired_comparison_pairs_only_shared_ids_in_a_fixed_order() -> None:
    c = paired_comparison(_METHOD, _REFERENCE)
    others = paired_comparison({**_METHOD, "only-method": 0.0, "x": 5.0}, {**_REFERENCE, "only-reference": 100.0})
    assert others == c  # unshared ids change nothing
    assert paired_comparison(dict(reversed(_METHOD.items())), _REFERENCE) == c  # the mappings' order neither
    assert paired_comparison({"a": 100.0, "z": 0.0}, {"a": 0.0, "y": 100.0}).n_pairs == 1


def test_paired_comparison_interval_is_the_point_when_differences_are_equal() -> None:
    c = paired_comparison({"a": 30.0, "b": 80.0, "c": 100.0}, {"a": 20.0, "b": 70.0, "c": 90.0})
    assert c == PairedComparison(3, 3, 0, 0, 10.0, 10.0, 10.0)
    one = paired_comparison({"q": 0.0}, {"q": 100.0})
    assert one == PairedComparison(1, 0, 1, 0, -100.0, -100.0, -100.0)
    assert one.format_short() == "0/1 -100.0 [-100.0, -100.0]"
    same = paired_comparison({"q": 50, "r": 0}, {"q": 50, "r": 0})
    assert (same.ties, same.mean_difference, same.ci_low, same.ci_high) == (2, 0.0, 0.0, 0.0)


def test_paired_comparison_is_seeded() -> None:
    method = {str(i): float(i % 7) * 10 for i in range(40)}
    reference = {str(i): float(i % 5) * 10 for i in range(40)}
    assert paired_comparison(method, reference, seed=3) == paired_comparison(method, reference, seed=3)
    assert paired_comparison(method, reference, seed=3) != paired_comparison(method, reference, seed=4)
    narrow = paired_comparison(method, reference, seed=3, alpha=0.5)
    wide = paired_comparison(method, reference, seed=3)
    assert wide.ci_low <= narrow.ci_low <= narrow.mean_difference <= narrow.ci_high <= wide.ci_high


@settings(max_examples=40, deadline=None)
@given(
    pairs=st.dictionaries(
        st.text(min_size=1, max_size=4), st.tuples(st.integers(0, 4), st.integers(0, 4)), min_size=1, max_size=30
    ),
    seed=st.integers(0, 2**32 - 1),
)
def test_paired_comparison_properties(pairs: dict[str, tuple[int, int]], seed: int) -> None:
    method = {k: 25.0 * m for k, (m, _) in pairs.items()}
    reference = {k: 25.0 * r for k, (_, r) in pairs.items()}
    c = paired_comparison(method, reference, n=200, seed=seed)
    differences = [method[k] - reference[k] for k in pairs]
    assert c.n_pairs == len(pairs) == c.wins + c.losses + c.ties
    assert c.wins == sum(d > 0 for d in differences) and c.losses == sum(d < 0 for d in differences)
    assert c.mean_difference == pytest.approx(float(np.mean(differences)))
    assert min(differences) - 1e-9 <= c.ci_low <= c.ci_high <= max(differences) + 1e-9


def test_paired_comparison_errors() -> None:
    with pytest.raises(ConfigError, match="no item id is scored under both"):
        paired_comparison({"a": 1.0}, {"b": 1.0})
    with pytest.raises(ConfigError, match="no item id"):
        paired_comparison({}, {})
    with pytest.raises(ConfigError, match="positive integer"):
        paired_comparison({"a": 1.0}, {"a": 1.0}, n=0)
    with pytest.raises(ConfigError, match="alpha"):
        paired_comparison({"a": 1.0}, {"a": 1.0}, alpha=0.0)
    with pytest.raises(ConfigError, match=r"method_scores\['a'\].*finite"):
        paired_comparison({"a": math.nan}, {"a": 1.0})
    with pytest.raises(ConfigError, match=r"reference_scores\['a'\].*real number"):
        paired_comparison({"a": 1.0}, {"a": "high"})  # type: ignore[dict-item]
    with pytest.raises(ConfigError, match="real number"):
        paired_comparison({"a": True}, {"a": 1.0})
    with pytest.raises(ConfigError, match="must map item ids"):
        paired_comparison([1.0], {"a": 1.0})  # type: ignore[arg-type]


# -- real data (skipped without ../shared/data) ---------------------------------------------------


@pytest.fixture(scope="module")
def shared_data() -> Path:
    if not (SHARED_DATA / "open-eqa" / "3d-mem").is_dir():
        pytest.skip(f"shared benchmark data not found at {SHARED_DATA}")
    return SHARED_DATA


def test_real_blind_gpt4o_fallback_scores_36_5(shared_data: Path) -> None:
    """3D-Mem's protocol with nothing answered: every question gets the blind GPT-4o mark (mean 36.5) and SPL 0."""
    blind = load_llm_match_marks(shared_data / "open-eqa" / "3d-mem" / "open-eqa-184-gpt-4o-1234-metrics.json")
    outcomes = [
        AEQAOutcome(
            e.question.question_id, e.question.category, blind[e.question.question_id], e.reference_path_length_m
        )
        for e in load_aeqa(shared_data)
    ]
    summary = aggregate_aeqa(outcomes)
    assert round(summary.llm_match, 1) == 36.5 and summary.llm_spl == 0.0
    assert summary.count == 184 and summary.answered_count == 0 and len(summary.per_category) == 7
