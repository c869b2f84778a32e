"""Benchmark metrics: LLM-Match, LLM-SPL (A-EQA), GOAT-Bench success and SPL, bootstrap intervals.

Definitions (``../shared/reference/benchmarks.md`` §5, §7.2; ``../shared/reference/3dmem.md`` §4.4):

LLM-Match
    A judge gives each answer a mark ``s`` in 1–5; the question scores ``100·(s − 1)/4`` and
    LLM-Match is the mean. OpenEQA's scorer clips ``s`` to 1–5 and gives a missing answer the
    mark 1 (0 points); here marks must already be integers in 1–5.
LLM-SPL (3D-Mem-AEQA-Eval ``get-scores.py``)
    ``mean_i[100·(s_i − 1)/4 · l_i / max(l_i, p_i)]`` with ``l_i`` the human episode-history
    trajectory length and ``p_i`` the agent's path length (metres). A question the agent did
    not answer keeps the blind LLM's mark and ``p_i = ∞`` (weight 0).
GOAT-Bench success and SPL
    A subtask succeeds when the distance from the agent's final position to the nearest view
    point of any goal instance is below ``success_distance_m`` — geodesic in both the official
    benchmark (0.25 m) and 3D-Mem (1.0 m, the default here, as in 3D-Mem's reported numbers).
    ``SPL = S · l / max(l, p)`` with ``l`` the shortest path length from where the subtask
    started to the nearest view point and ``p`` the agent's path length during the subtask;
    ``l = p = 0`` counts as 1. Reported as means over subtasks (percent), overall, per subtask
    kind and per episode.

Paired comparison
    Two methods scored on the same items (questions, subtasks) are compared item by item
    (:func:`paired_comparison`): wins, losses and ties, the mean score difference and a paired
    bootstrap interval of it (the pairs' differences resampled with replacement).

Everything here is a pure function over records; distances come from the environment.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from obsgraph.bench.datasets import GOAT_KINDS, GOATKind
from obsgraph.core.checks import check_real, is_integer
from obsgraph.core.errors import ConfigError, FormatError

__all__ = [
    "GroupMean",
    "LLMMatchSummary",
    "AEQAOutcome",
    "AEQACategorySummary",
    "AEQASummary",
    "GOATMetricsConfig",
    "SubtaskOutcome",
    "GOATGroupSummary",
    "GOATEpisodeSummary",
    "GOATSummary",
    "llm_match_score",
    "aggregate_llm_match",
    "llm_spl_weight",
    "aggregate_aeqa",
    "goat_success",
    "goat_spl",
    "aggregate_goat",
    "bootstrap_ci",
    "PairedComparison",
    "paired_comparison",
]

#: Resampled values drawn at once by :func:`bootstrap_ci` (bounds its memory to ~80 MB).
_BOOTSTRAP_CHUNK_ELEMENTS = 10_000_000


def _check_raw_score(raw_score: object, where: str = "") -> int:
    if not is_integer(raw_score) or not 1 <= raw_score <= 5:
        raise FormatError(f"{where}an LLM-Match mark is an integer in 1..5, got {raw_score!r}")
    return int(raw_score)


def _group_means(
    labels: Sequence[str], values: NDArray[np.float64]
) -> tuple[list[str], NDArray[np.float64], NDArray[np.int64]]:
    """Sorted distinct labels, the mean of ``values`` (``(N,)`` or ``(N, K)``) per label, and counts."""
    names, inverse = np.unique(np.asarray(labels, dtype=object).astype(str), return_inverse=True)
    counts = np.bincount(inverse, minlength=len(names))
    columns = values.reshape(len(values), -1)
    sums = np.stack(
        [np.bincount(inverse, weights=columns[:, k], minlength=len(names)) for k in range(columns.shape[1])], axis=1
    )
    return [str(n) for n in names], sums / counts[:, None], counts


# -- LLM-Match ------------------------------------------------------------------------------


def llm_match_score(raw_score: int) -> float:
    """The LLM-Match points of one judge mark: ``100·(s − 1)/4`` (1 -> 0, 3 -> 50, 5 -> 100).

    Raises:
        FormatError: the mark is not an integer in 1..5.
    """
    return 100.0 * (_check_raw_score(raw_score) - 1) / 4.0


@dataclass(frozen=True, slots=True)
class GroupMean:
    """The mean score of one group of questions.

    Attributes:
        name: the group (a category, a source, ...).
        mean: the mean LLM-Match of its questions, 0–100.
        count: how many questions it has.
    """

    name: str
    mean: float
    count: int


@dataclass(frozen=True, slots=True)
class LLMMatchSummary:
    """LLM-Match over a question set.

    Attributes:
        overall: the mean over all questions, 0–100.
        count: the number of questions.
        per_category: the mean per category, sorted by name.
    """

    overall: float
    count: int
    per_category: tuple[GroupMean, ...]

    def find_category(self, name: str) -> GroupMean | None:
        """The group ``name``, or None when no question has it."""
        return next((g for g in self.per_category if g.name == name), None)


def aggregate_llm_match(raw_scores: Sequence[int], categories: Sequence[str]) -> LLMMatchSummary:
    """LLM-Match overall and per category from judge marks (1–5) and each question's category.

    Any labels work as categories (e.g. ``"hm3d"`` / ``"scannet"`` for a per-source breakdown).

    >>> s = aggregate_llm_match([5, 1, 3], ["a", "b", "b"])
    >>> s.overall, s.find_category("b").mean
    (50.0, 25.0)

    Raises:
        FormatError: no questions, a mark outside 1..5, or lengths that differ.
    """
    if len(raw_scores) != len(categories):
        raise FormatError(f"{len(raw_scores)} marks but {len(categories)} categories")
    if len(raw_scores) == 0:
        raise FormatError("LLM-Match needs at least one question")
    points = np.array([llm_match_score(s) for s in raw_scores], dtype=np.float64)
    names, means, counts = _group_means(categories, points)
    groups = tuple(GroupMean(n, float(m[0]), int(c)) for n, m, c in zip(names, means, counts))
    return LLMMatchSummary(overall=float(points.mean()), count=len(points), per_category=groups)


# -- LLM-SPL (A-EQA) ------------------------------------------------------------------------


def llm_spl_weight(reference_path_length_m: float, agent_path_length_m: float) -> float:
    """The efficiency weight ``l / max(l, p)`` of LLM-SPL, in [0, 1]; ``p = ∞`` (unanswered) gives 0.

    Raises:
        FormatError: ``l`` not positive and finite, or ``p`` negative or NaN.
    """
    if not (math.isfinite(reference_path_length_m) and reference_path_length_m > 0.0):
        raise FormatError(f"reference path length must be positive and finite, got {reference_path_length_m}")
    if math.isnan(agent_path_length_m) or agent_path_length_m < 0.0:
        raise FormatError(f"agent path length must be >= 0 (or inf when unanswered), got {agent_path_length_m}")
    return reference_path_length_m / max(reference_path_length_m, agent_path_length_m)


@dataclass(frozen=True, slots=True)
class AEQAOutcome:
    """The result of one A-EQA question.

    Attributes:
        question_id: the OpenEQA question id.
        category: its category.
        raw_score: the judge's mark 1–5 of the agent's answer, or of the blind LLM's answer when
            the agent gave none (3D-Mem's protocol).
        reference_path_length_m: the human trajectory length ``l`` (``gt_path_length.json``).
        agent_path_length_m: the agent's path length ``p``; ``inf`` when it gave no answer.
    """

    question_id: str
    category: str
    raw_score: int
    reference_path_length_m: float
    agent_path_length_m: float = math.inf

    def __post_init__(self) -> None:
        _check_raw_score(self.raw_score, f"question {self.question_id}: ")
        llm_spl_weight(self.reference_path_length_m, self.agent_path_length_m)

    @property
    def answered(self) -> bool:
        """Whether the agent answered (its path length is finite)."""
        return math.isfinite(self.agent_path_length_m)


@dataclass(frozen=True, slots=True)
class AEQACategorySummary:
    """LLM-Match and LLM-SPL of one group of A-EQA questions (both 0–100)."""

    name: str
    llm_match: float
    llm_spl: float
    count: int


@dataclass(frozen=True, slots=True)
class AEQASummary:
    """A-EQA results.

    Attributes:
        llm_match: mean LLM-Match, 0–100 (blind marks included for unanswered questions).
        llm_spl: mean LLM-SPL, 0–100.
        count: the number of questions.
        answered_count: how many the agent answered.
        per_category: both metrics per category, sorted by name.
    """

    llm_match: float
    llm_spl: float
    count: int
    answered_count: int
    per_category: tuple[AEQACategorySummary, ...]

    def find_category(self, name: str) -> AEQACategorySummary | None:
        """The group ``name``, or None when no question has it."""
        return next((g for g in self.per_category if g.name == name), None)


def aggregate_aeqa(outcomes: Sequence[AEQAOutcome]) -> AEQASummary:
    """LLM-Match and LLM-SPL overall and per category (3D-Mem-AEQA-Eval's ``get-scores.py``).

    Raises:
        FormatError: no outcomes, or a question id twice.
    """
    if not outcomes:
        raise FormatError("A-EQA needs at least one outcome")
    ids = [o.question_id for o in outcomes]
    if len(set(ids)) != len(ids):
        raise FormatError("an A-EQA question id appears twice among the outcomes")
    points = np.array([llm_match_score(o.raw_score) for o in outcomes])
    weights = np.array([llm_spl_weight(o.reference_path_length_m, o.agent_path_length_m) for o in outcomes])
    table = np.stack([points, points * weights], axis=1)
    names, means, counts = _group_means([o.category for o in outcomes], table)
    return AEQASummary(
        llm_match=float(table[:, 0].mean()),
        llm_spl=float(table[:, 1].mean()),
        count=len(outcomes),
        answered_count=sum(o.answered for o in outcomes),
        per_category=tuple(
            AEQACategorySummary(n, float(m[0]), float(m[1]), int(c)) for n, m, c in zip(names, means, counts)
        ),
    )


# -- GOAT-Bench -----------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class GOATMetricsConfig:
    """GOAT-Bench scoring protocol.

    Attributes:
        success_distance_m: a subtask succeeds when the final distance to the nearest goal view
            point is below this: 1.0 m in 3D-Mem (default), 0.25 m in official GOAT-Bench.
    """

    success_distance_m: float = 1.0

    def __post_init__(self) -> None:
        check_real("GOATMetricsConfig", "success_distance_m", self.success_distance_m, low=0, low_open=True)


@dataclass(frozen=True, slots=True)
class SubtaskOutcome:
    """The result of one GOAT-Bench subtask.

    Attributes:
        scene_id: the episode's scene (e.g. ``"00877-4ok3usBNeis"``).
        episode_id: the episode within the scene.
        subtask_index: the subtask's position in the episode.
        kind: ``"object"``, ``"description"`` or ``"image"``.
        final_distance_m: distance from the agent's final position to the nearest view point of
            any goal instance (geodesic where the environment has one); ``inf`` if unreachable.
        shortest_path_length_m: ``l``, the shortest path length from the subtask's start to the
            nearest view point.
        agent_path_length_m: ``p``, the path length the agent walked during the subtask.
    """

    scene_id: str
    episode_id: int
    subtask_index: int
    kind: GOATKind
    final_distance_m: float
    shortest_path_length_m: float
    agent_path_length_m: float

    def __post_init__(self) -> None:
        where = f"{self.scene_id} episode {self.episode_id} subtask {self.subtask_index}"
        if self.kind not in GOAT_KINDS:
            raise FormatError(f"{where}: kind must be one of {GOAT_KINDS}, got {self.kind!r}")
        if math.isnan(self.final_distance_m) or self.final_distance_m < 0.0:
            raise FormatError(f"{where}: final_distance_m must be >= 0, got {self.final_distance_m}")
        for name in ("shortest_path_length_m", "agent_path_length_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise FormatError(f"{where}: {name} must be finite and >= 0, got {value}")


def goat_success(outcome: SubtaskOutcome, config: GOATMetricsConfig | None = None) -> bool:
    """Whether the subtask succeeded: final distance to the nearest view point < ``success_distance_m``."""
    cfg = config or GOATMetricsConfig()
    return outcome.final_distance_m < cfg.success_distance_m


def goat_spl(outcome: SubtaskOutcome, config: GOATMetricsConfig | None = None) -> float:
    """Success weighted by path length, ``S · l / max(l, p)`` in [0, 1] (1 when ``l = p = 0`` and S)."""
    if not goat_success(outcome, config):
        return 0.0
    longest = max(outcome.shortest_path_length_m, outcome.agent_path_length_m)
    return 1.0 if longest == 0.0 else outcome.shortest_path_length_m / longest


@dataclass(frozen=True, slots=True)
class GOATGroupSummary:
    """Success rate and SPL of a group of subtasks (percent)."""

    name: str
    success_rate_pct: float
    spl_pct: float
    count: int


@dataclass(frozen=True, slots=True)
class GOATEpisodeSummary:
    """Success rate and SPL over one episode's subtasks (percent)."""

    scene_id: str
    episode_id: int
    success_rate_pct: float
    spl_pct: float
    count: int


@dataclass(frozen=True, slots=True)
class GOATSummary:
    """GOAT-Bench results: means over subtasks.

    Attributes:
        success_rate_pct: mean subtask success, percent.
        spl_pct: mean subtask SPL, percent.
        count: the number of subtasks.
        success_distance_m: the success threshold used.
        per_kind: per subtask kind, in the order object, description, image (kinds present).
        per_episode: per episode, sorted by scene and episode id.
    """

    success_rate_pct: float
    spl_pct: float
    count: int
    success_distance_m: float
    per_kind: tuple[GOATGroupSummary, ...]
    per_episode: tuple[GOATEpisodeSummary, ...]

    def find_kind(self, kind: str) -> GOATGroupSummary | None:
        """The summary of subtask kind ``kind``, or None when there is none."""
        return next((g for g in self.per_kind if g.name == kind), None)


def aggregate_goat(outcomes: Sequence[SubtaskOutcome], config: GOATMetricsConfig | None = None) -> GOATSummary:
    """Success rate and SPL overall, per subtask kind and per episode (means over subtasks).

    Raises:
        FormatError: no outcomes, or the same (scene, episode, subtask) twice.
    """
    cfg = config or GOATMetricsConfig()
    if not outcomes:
        raise FormatError("GOAT-Bench needs at least one subtask outcome")
    keys = [(o.scene_id, o.episode_id, o.subtask_index) for o in outcomes]
    if len(set(keys)) != len(keys):
        raise FormatError("a GOAT-Bench subtask appears twice among the outcomes")
    table = 100.0 * np.array([[goat_success(o, cfg), goat_spl(o, cfg)] for o in outcomes], dtype=np.float64)
    kinds, kind_means, kind_counts = _group_means([o.kind for o in outcomes], table)
    by_kind = {
        k: GOATGroupSummary(k, float(m[0]), float(m[1]), int(c)) for k, m, c in zip(kinds, kind_means, kind_counts)
    }
    episode_keys = sorted({(o.scene_id, o.episode_id) for o in outcomes})
    episode_index = {key: i for i, key in enumerate(episode_keys)}
    inverse = np.array([episode_index[(o.scene_id, o.episode_id)] for o in outcomes])
    counts = np.bincount(inverse, minlength=len(episode_keys))
    sums = np.stack([np.bincount(inverse, weights=table[:, k], minlength=len(episode_keys)) for k in range(2)], axis=1)
    per_episode = tuple(
        GOATEpisodeSummary(scene, episode, float(s[0] / c), float(s[1] / c), int(c))
        for (scene, episode), s, c in zip(episode_keys, sums, counts)
    )
    return GOATSummary(
        success_rate_pct=float(table[:, 0].mean()),
        spl_pct=float(table[:, 1].mean()),
        count=len(outcomes),
        success_distance_m=cfg.success_distance_m,
        per_kind=tuple(by_kind[k] for k in GOAT_KINDS if k in by_kind),
        per_episode=per_episode,
    )


# -- confidence intervals -------------------------------------------------------------------


def bootstrap_ci(values: ArrayLike, n: int = 1000, seed: int = 0, alpha: float = 0.05) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of the mean, by :func:`scipy.stats.bootstrap`.

    ``n`` resamples (with replacement, the sample's size) drawn with
    ``numpy.random.default_rng(seed)``; the ``alpha/2`` and ``1 − alpha/2`` quantiles of their
    means. A single value's interval is that value (every resample is it; scipy refuses samples
    of one).

    >>> bootstrap_ci([2.0, 2.0, 2.0])
    (2.0, 2.0)
    >>> bootstrap_ci([0.0, 100.0, 0.0, 100.0, 100.0, 0.0, 0.0, 100.0])
    (12.5, 87.5)

    Raises:
        FormatError: no values, a non-finite value, or not a 1-D sequence.
        ConfigError: ``n < 1`` or ``alpha`` outside (0, 1).
    """
    sample = np.asarray(values, dtype=np.float64)
    if sample.ndim != 1 or sample.size == 0:
        raise FormatError(f"bootstrap_ci needs a non-empty 1-D sequence, got shape {sample.shape}")
    if not np.isfinite(sample).all():
        raise FormatError("bootstrap_ci values must be finite")
    if not is_integer(n) or n < 1:
        raise ConfigError(f"n must be a positive integer, got {n!r}")
    if not 0.0 < alpha < 1.0:
        raise ConfigError(f"alpha must be in (0, 1), got {alpha}")
    if sample.size == 1:
        return float(sample[0]), float(sample[0])
    import scipy.stats  # imported here: about half a second, which no command needs to start

    result = scipy.stats.bootstrap(
        (sample,),
        np.mean,
        n_resamples=int(n),
        confidence_level=1.0 - alpha,
        method="percentile",
        vectorized=True,
        random_state=np.random.default_rng(seed),
        batch=max(1, _BOOTSTRAP_CHUNK_ELEMENTS // sample.size),
    )
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


# -- paired comparison ----------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class PairedComparison:
    """A method against a reference on the items both were scored on.

    Attributes:
        n_pairs: items scored under both.
        wins: items where the method scored higher than the reference.
        losses: items where it scored lower.
        ties: items where both scored the same.
        mean_difference: mean over the pairs of method score − reference score (the score's unit,
            e.g. LLM-Match points or success percent).
        ci_low: lower end of the paired bootstrap ``1 − alpha`` interval of ``mean_difference``.
        ci_high: upper end.
    """

    n_pairs: int
    wins: int
    losses: int
    ties: int
    mean_difference: float
    ci_low: float
    ci_high: float

    def format_short(self) -> str:
        """``"W/L +Δ [lo, hi]"`` with one decimal, e.g. ``"12/30 -7.5 [-12.1, -2.9]"``.

        >>> PairedComparison(3, 2, 1, 0, 25.0, -8.3, 50.0).format_short()
        '2/1 +25.0 [-8.3, 50.0]'
        """
        return f"{self.wins}/{self.losses} {self.mean_difference:+.1f} [{self.ci_low:.1f}, {self.ci_high:.1f}]"


def _check_scores(scores: object, name: str) -> dict[str, float]:
    if not isinstance(scores, Mapping):
        raise ConfigError(f"{name} must map item ids to scores, got {type(scores).__name__}")
    checked = {}
    for item, value in scores.items():
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise ConfigError(f"{name}[{item!r}]: a score is a real number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"{name}[{item!r}]: a score must be finite, got {value!r}")
        checked[item] = float(value)
    return checked


def paired_comparison(
    method_scores: Mapping[str, float],
    reference_scores: Mapping[str, float],
    n: int = 1000,
    seed: int = 0,
    alpha: float = 0.05,
) -> PairedComparison:
    """Compare a method with a reference item by item (questions, subtasks) on the ids both have.

    The scores map item ids to any per-item score (LLM-Match 0–100 per question, success 0 or 100
    per GOAT subtask, ...). Ids present in only one mapping are left out. The differences
    ``method − reference`` of the pairs, taken in sorted id order (so the result does not depend on
    the mappings' order), give the win / loss / tie counts, their mean, and a paired percentile
    bootstrap interval of the mean: ``n`` resamples of the differences with replacement drawn with
    ``numpy.random.default_rng(seed)`` (:func:`bootstrap_ci`). Equal differences (one pair, say)
    give the degenerate interval ``(d, d)``.

    >>> c = paired_comparison({"a": 100.0, "b": 50.0, "c": 0.0, "x": 75.0}, {"a": 50.0, "b": 50.0, "c": 25.0})
    >>> c.n_pairs, c.wins, c.losses, c.ties, round(c.mean_difference, 2)
    (3, 1, 1, 1, 8.33)

    Raises:
        ConfigError: a mapping that is not one, a score that is not a finite real number, no id
            shared by both, ``n < 1`` or ``alpha`` outside (0, 1).
    """
    method = _check_scores(method_scores, "method_scores")
    reference = _check_scores(reference_scores, "reference_scores")
    if not is_integer(n) or n < 1:
        raise ConfigError(f"n must be a positive integer, got {n!r}")
    if not 0.0 < alpha < 1.0:
        raise ConfigError(f"alpha must be in (0, 1), got {alpha}")
    shared = sorted(method.keys() & reference.keys(), key=str)
    if not shared:
        raise ConfigError(
            f"no item id is scored under both the method ({len(method)} ids) and the reference ({len(reference)} ids)"
        )
    differences = np.array([method[i] - reference[i] for i in shared], dtype=np.float64)
    low, high = bootstrap_ci(differences, n=n, seed=seed, alpha=alpha)
    return PairedComparison(
        n_pairs=len(shared),
        wins=int((differences > 0.0).sum()),
        losses=int((differences < 0.0).sum()),
        ties=int((differences == 0.0).sum()),
        mean_difference=float(differences.mean()),
        ci_low=low,
        ci_high=high,
    )
