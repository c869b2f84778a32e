"""Resumable benchmark results: one JSON file per question, the resolved config, summary tables.

Run folder layout::

    <run>/config.json               the resolved configuration of the run
    <run>/<method>/<question_id>.json   one :class:`QuestionResult` per question and method
    <run>/summary.json, summary.md      the summary (:func:`summarise`, :func:`write_summary`)
    <run>/.lock                     held while a run writes (:meth:`ResultStore.lock`)

A run folder has one writer at a time: :meth:`ResultStore.lock` claims it exclusively (a second
run on the same ``--out`` is refused with the holder's process id and start time; the claim of a
process that died is taken over, with a warning), and it is only ever a run folder: a folder
that holds files but no ``config.json`` is refused rather than written into.

Result files are written atomically (a temporary file renamed into place), so an interrupted run
leaves only complete files, and :meth:`ResultStore.has` lets a re-run skip finished questions.
Each file names what the answering model was given (rooms, views, crops) and what it cost
(reasoner queries with their prompt names and hashes, LLM calls, images, tokens, latency), so a
reader can audit why an answer was right or wrong.

Nothing damaged or edited is trusted: every record carries a ``"sha256"`` field, the
:func:`record_checksum` of the rest of it, written with it and verified whenever the store reads
it (:meth:`ResultStore.has` on resume, :meth:`ResultStore.read_records` for summaries). A record
that is not a JSON object, has no checksum, or whose checksum does not match (a disk that filled
up, a hand-edited score) is moved aside to ``<question_id>.json.damaged``, with a warning naming
it, and its question runs again.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import socket
import tempfile
import time
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, TypeVar

import numpy as np

from obsgraph.bench.metrics import PairedComparison, bootstrap_ci, paired_comparison
from obsgraph.core.config import config_from_dict, config_to_dict
from obsgraph.core.errors import ConfigError, FormatError

__all__ = [
    "atomic_write_text",
    "aligned_table",
    "CHECKSUM_KEY",
    "CONFIG_FILE",
    "LOCK_FILE",
    "JudgeKind",
    "SUMMARY_JSON",
    "SUMMARY_MD",
    "CategoryScore",
    "MethodSummary",
    "REFERENCE_METHOD",
    "QueryRecord",
    "QuestionResult",
    "ResultStore",
    "format_markdown",
    "format_table",
    "format_vs_reference",
    "paired_against_reference",
    "read_json_record",
    "record_checksum",
    "scores_by_id",
    "summarise",
    "write_summary",
]

#: The record type :func:`read_json_record` returns.
T = TypeVar("T")

#: How answers are scored: ``"exact"`` answers (embedded questions), ``"llm-match"`` (the LLM
#: judge), or ``"auto"`` (resolved by each runner from what it was given).
JudgeKind = Literal["auto", "exact", "llm-match"]

CONFIG_FILE = "config.json"
#: The field of a stored record that holds its :func:`record_checksum`.
CHECKSUM_KEY = "sha256"
#: The file that claims a run folder for one writer (:meth:`ResultStore.lock`).
LOCK_FILE = ".lock"
SUMMARY_JSON = "summary.json"
SUMMARY_MD = "summary.md"
#: The method every summary compares the others with (:class:`MethodSummary.vs_reference`).
REFERENCE_METHOD = "obsgraph"
#: Config keys that may differ between runs sharing a folder (the methods of a resumed run).
_RESUMABLE_KEYS = frozenset({"methods", "method_configs", "progress"})
_SAFE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


@dataclass(frozen=True, slots=True)
class QueryRecord:
    """One reasoner query made for a question (offline or LLM, counted the same way).

    Attributes:
        query: the reasoner method (``"select_rooms"``, ``"answer"``...).
        model: the model that answered, or ``"offline"``.
        prompt_name: the prompt file, or None (offline reasoner).
        prompt_hash: its SHA-256, or None.
        n_images: images sent with the query.
    """

    query: str
    model: str
    prompt_name: str | None
    prompt_hash: str | None
    n_images: int


@dataclass(frozen=True, slots=True)
class QuestionResult:
    """The outcome of one question under one method.

    Attributes:
        question_id: the question's id.
        method: the method's name.
        scene: the house seed (``"1003"``) or the episode folder it is about.
        question: the question text.
        category: its OpenEQA category.
        kind: its template (embedded) or ``""``.
        answer: the method's answer.
        reference: the reference answer.
        extra_answers: further accepted answers.
        score: 0–100 (exact judge: 0 or 100; LLM-Match: ``100·(s−1)/4``).
        correct: whether the exact judge accepted the answer, or None under LLM-Match.
        judge: ``"exact"`` or ``"llm-match"``.
        answer_reason: why the answering model answered so.
        rooms: retrieved room ids (``R2``).
        classes: task-relevant classes retrieval picked.
        views: the view ids whose images were given (``V12``; frames for multiframe).
        objects: the object ids whose crops were given.
        retrieved_objects: every object id retrieval named (with or without a crop).
        images_given: images given to the answering model (views + crops).
        queries: the reasoner queries made, in order (retrieval, answer; not the judge).
        llm_calls: LLM calls from the ledger (judge excluded), 0 offline.
        llm_images: images sent over those calls.
        input_tokens: prompt tokens over those calls.
        output_tokens: reply tokens over those calls.
        latency_s: wall-clock seconds of retrieval and answering.
        notes: the retriever's notes (fallbacks, dropped ids).
    """

    question_id: str
    method: str
    scene: str
    question: str
    category: str
    kind: str
    answer: str
    reference: str
    extra_answers: tuple[str, ...]
    score: float
    correct: bool | None
    judge: str
    answer_reason: str
    rooms: tuple[str, ...]
    classes: tuple[str, ...]
    views: tuple[str, ...]
    objects: tuple[str, ...]
    retrieved_objects: tuple[str, ...]
    images_given: int
    queries: tuple[QueryRecord, ...]
    llm_calls: int
    llm_images: int
    input_tokens: int
    output_tokens: int
    latency_s: float
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not 0.0 <= self.score <= 100.0:
            raise FormatError(f"{self.method}/{self.question_id}: score must be in [0, 100], got {self.score}")
        for name in ("question_id", "method"):
            if not _SAFE_NAME.match(getattr(self, name)):
                raise FormatError(f"{name} {getattr(self, name)!r} cannot name a result file")

    @property
    def total_tokens(self) -> int:
        """``input_tokens + output_tokens``."""
        return self.input_tokens + self.output_tokens

    def to_json_dict(self) -> dict[str, Any]:
        """The record as plain JSON data."""
        return config_to_dict(self)

    @classmethod
    def from_json_dict(cls, data: Mapping[str, Any]) -> QuestionResult:
        """Parse :meth:`to_json_dict` output, or a stored record (its :data:`CHECKSUM_KEY` field is
        ignored here: :class:`ResultStore` verifies it); raises :class:`FormatError` on a
        malformed record."""
        fields = {key: value for key, value in data.items() if key != CHECKSUM_KEY}
        try:
            return config_from_dict(cls, fields)
        except ConfigError as exc:
            raise FormatError(f"malformed question result: {exc}") from exc


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` (creating its folder) through a temporary file renamed over it,
    so that ``path`` holds either its old content or all of ``text``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as file:
            file.write(text)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def record_checksum(document: Mapping[str, Any]) -> str:
    """The SHA-256 (hex) of a record without its :data:`CHECKSUM_KEY` field, over its canonical JSON
    (``json.dumps(sort_keys=True, separators=(",", ":"), ensure_ascii=False)``, UTF-8), so
    indentation and key order do not matter and any change of a value does.

    >>> record_checksum({"b": 1, "a": "x"}) == record_checksum({"a": "x", "b": 1, "sha256": "old"})
    True
    """
    content = {key: value for key, value in document.items() if key != CHECKSUM_KEY}
    text = json.dumps(content, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()


class ResultStore:
    """The per-question result files of one run folder (module doc).

    >>> import tempfile
    >>> store = ResultStore(tempfile.mkdtemp())
    >>> store.has("obsgraph", "1000-000")
    False
    """

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        if self.root.exists() and not self.root.is_dir():
            raise FormatError(f"{self.root} exists and is not a folder")

    def __repr__(self) -> str:
        return f"ResultStore({str(self.root)!r})"

    @contextmanager
    def lock(self) -> Iterator[None]:
        """Claim the run folder for this process while the block runs (module doc).

        Raises:
            ConfigError: another live process holds the folder, or the folder holds files but is
                not a run folder (no ``config.json``).
        """
        self.root.mkdir(parents=True, exist_ok=True)
        others = [p.name for p in self.root.iterdir() if p.name != LOCK_FILE]
        if others and not (self.root / CONFIG_FILE).is_file():
            raise ConfigError(
                f"{self.root} holds files ({', '.join(sorted(others)[:3])}...) but is not a run folder "
                f"(no {CONFIG_FILE}); give --out a new or empty folder"
            )
        path = self.root / LOCK_FILE
        for _ in range(2):
            try:
                descriptor = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                holder = _lock_holder(path)
                if holder is not None and _is_running(holder):
                    raise ConfigError(
                        f"{self.root} is in use by process {holder.get('pid')} on {holder.get('host')} since "
                        f"{holder.get('started')}; wait for it to finish or use another --out folder"
                    ) from None
                warnings.warn(f"{self.root}: taking over the claim of a process that is gone ({holder})", stacklevel=3)
                path.unlink(missing_ok=True)
                continue
            with os.fdopen(descriptor, "w", encoding="utf-8") as handle:
                json.dump(
                    {"pid": os.getpid(), "host": socket.gethostname(), "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")},
                    handle,
                )
            try:
                yield
            finally:
                path.unlink(missing_ok=True)
            return
        raise ConfigError(f"{self.root}: could not claim the run folder ({path} keeps reappearing)")

    def path_of(self, method: str, question_id: str) -> Path:
        """The result file of ``question_id`` under ``method``."""
        for name in (method, question_id):
            if not _SAFE_NAME.match(name):
                raise FormatError(f"{name!r} cannot name a result file")
        return self.root / method / f"{question_id}.json"

    def has(self, method: str, question_id: str) -> bool:
        """Whether ``method`` already answered ``question_id`` in this run. A damaged or edited
        record (module doc) does not count: it is moved aside to ``<question_id>.json.damaged``,
        with a warning, and the question is run again."""
        path = self.path_of(method, question_id)
        return path.is_file() and self._verified(path) is not None

    def write(self, result: QuestionResult) -> Path:
        """Write ``result`` atomically, with its checksum; returns its path."""
        return self.write_record(result.method, result.question_id, result.to_json_dict())

    def write_record(self, method: str, item_id: str, document: Mapping[str, Any]) -> Path:
        """Write any JSON-object record (a :class:`QuestionResult` or a runner's own record type) as
        the result file of ``item_id`` under ``method``, atomically and with its
        :func:`record_checksum`; returns its path.

        Raises:
            FormatError: ``method`` or ``item_id`` cannot name a file, or ``document`` has a
                field named :data:`CHECKSUM_KEY` of its own.
        """
        path = self.path_of(method, item_id)
        if CHECKSUM_KEY in document:
            raise FormatError(f"{path}: a record cannot have a field named {CHECKSUM_KEY!r}, the store's checksum")
        stored = {**document, CHECKSUM_KEY: record_checksum(document)}
        atomic_write_text(path, json.dumps(stored, indent=1))
        return path

    def get(self, method: str, question_id: str) -> QuestionResult:
        """The stored result; raises :class:`FormatError` when missing, damaged (then moved aside, as
        by :meth:`has`) or malformed."""
        path = self.path_of(method, question_id)
        if not path.is_file():
            raise FormatError(f"no result for {question_id} under {method} in {self.root}")
        try:
            document = _checked_record(path)
        except FormatError as exc:
            raise FormatError(f"{exc}: moved to {_moved_aside(path)}, the question runs again on resume") from exc
        return _parsed(path, document, QuestionResult.from_json_dict)

    def methods(self) -> tuple[str, ...]:
        """The methods with at least one result, sorted."""
        if not self.root.is_dir():
            return ()
        return tuple(sorted(p.name for p in self.root.iterdir() if p.is_dir() and any(p.glob("*.json"))))

    def results(self, method: str) -> tuple[QuestionResult, ...]:
        """Every intact stored result of ``method``, by question id (see :meth:`read_records`)."""
        return self.read_records(method, QuestionResult.from_json_dict)

    def read_records(self, method: str, parse: Callable[[dict[str, Any]], T]) -> tuple[T, ...]:
        """Every intact record of ``method``, by file name, made by ``parse`` from the stored JSON
        object without its checksum field. A damaged or edited record is left out and moved
        aside with a warning (as by :meth:`has`), so a summary never counts it and a resumed run
        answers its question again.

        Raises:
            FormatError: an intact record that ``parse`` refuses (the message names the file).
        """
        folder = self.root / method
        if not folder.is_dir():
            return ()
        records = []
        for path in sorted(folder.glob("*.json")):
            document = self._verified(path)
            if document is not None:
                records.append(_parsed(path, document, parse))
        return tuple(records)

    def _verified(self, path: Path) -> dict[str, Any] | None:
        """The record in ``path`` without its checksum field, or None when it is damaged
        (:func:`_checked_record`); a damaged record is moved to ``<name>.damaged`` with a warning
        that names it and says what is wrong."""
        try:
            return _checked_record(path)
        except FormatError as exc:
            warnings.warn(f"{exc}: moved to {_moved_aside(path)}, the question runs again", stacklevel=3)
            return None

    def write_config(self, config: Mapping[str, Any]) -> Path:
        """Write the run's resolved config to ``config.json``.

        A folder that already holds a config of another run (any key but the methods differs)
        is refused, so that results of different settings never mix; the methods of a resumed
        run are merged.

        Raises:
            ConfigError: the folder holds a different run.
            FormatError: its ``config.json`` is damaged (not a JSON object).
        """
        path = self.root / CONFIG_FILE
        document = dict(config)
        if path.is_file():
            previous = read_json_record(path, dict, "a run's config")
            changed = sorted(
                k
                for k in set(previous) | set(document)
                if k not in _RESUMABLE_KEYS and previous.get(k) != document.get(k)
            )
            if changed:
                differences = [d for k in changed for d in _setting_differences(k, previous.get(k), document.get(k))]
                raise ConfigError(
                    f"{self.root} holds a run with other settings: {'; '.join(differences)}; "
                    f"use another --out folder, or the same settings to resume it"
                )
            methods = list(previous.get("methods", []))
            methods += [m for m in document.get("methods", []) if m not in methods]
            document["methods"] = methods
            if "method_configs" in previous or "method_configs" in document:
                document["method_configs"] = {
                    **previous.get("method_configs", {}),
                    **document.get("method_configs", {}),
                }
        atomic_write_text(path, json.dumps(document, indent=1))
        return path


def _setting_differences(key: str, stored: Any, given: Any) -> list[str]:
    """How the setting ``key`` differs between a stored and a given config, leaf by leaf:
    ``"embedded.questions_per_house: 8 in the folder, 5 now"``.

    >>> _setting_differences("embedded", {"houses": 10, "seed": 3000}, {"houses": 5, "seed": 3000})
    ['embedded.houses: 10 in the folder, 5 now']
    """
    if isinstance(stored, dict) and isinstance(given, dict):
        return [
            d
            for k in sorted(set(stored) | set(given))
            if stored.get(k) != given.get(k)
            for d in _setting_differences(f"{key}.{k}", stored.get(k), given.get(k))
        ]
    return [f"{key}: {json.dumps(stored)} in the folder, {json.dumps(given)} now"]


def _lock_holder(path: Path) -> dict[str, Any] | None:
    """The claim recorded in a lock file, or None when it cannot be read."""
    try:
        holder = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    return holder if isinstance(holder, dict) else None


def _is_running(holder: Mapping[str, Any]) -> bool:
    """Whether the process of a claim still runs (a claim from another host is taken as running)."""
    pid = holder.get("pid")
    if holder.get("host") != socket.gethostname():
        return True
    if not isinstance(pid, int) or isinstance(pid, bool) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _checked_record(path: Path) -> dict[str, Any]:
    """The JSON object in ``path`` without its checksum field, once the checksum is verified.

    Raises:
        FormatError: the file cannot be read as JSON, is not an object, has no
            :data:`CHECKSUM_KEY` field, or its content does not match it.
    """
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
        intact = isinstance(document, dict) and document.get(CHECKSUM_KEY) == record_checksum(document)
    except (OSError, ValueError, RecursionError) as exc:  # unreadable, not UTF-8, not JSON, nested too deep
        raise FormatError(f"{path} is damaged: not a readable JSON file ({exc})") from exc
    if not isinstance(document, dict):
        raise FormatError(f"{path} is damaged: not a JSON object")
    if CHECKSUM_KEY not in document:
        raise FormatError(f"{path} is damaged: it has no {CHECKSUM_KEY} checksum, so a change to it cannot be told")
    if not intact:
        raise FormatError(
            f"{path} is damaged: its content does not match its {CHECKSUM_KEY} checksum "
            "(it was changed after it was written)"
        )
    return {key: value for key, value in document.items() if key != CHECKSUM_KEY}


def _moved_aside(path: Path) -> str:
    """Rename a damaged record to ``<name>.damaged`` (replacing an older one); returns the new name."""
    damaged = path.with_name(path.name + ".damaged")
    path.replace(damaged)
    return damaged.name


def read_json_record(path: Path, parse: Callable[[dict[str, Any]], T], what: str) -> T:
    """The record ``parse`` makes of the JSON object in ``path``; :class:`FormatError` naming the
    file when it is not JSON, not an object, or not a valid ``what``. No checksum is verified:
    records of a :class:`ResultStore` are read with :meth:`ResultStore.read_records`."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (ValueError, RecursionError) as exc:  # not UTF-8, not JSON, nested too deep
        raise FormatError(f"{path}: not JSON ({exc})") from exc
    if not isinstance(data, dict):
        raise FormatError(f"{path}: {what} is a JSON object")
    return _parsed(path, data, parse)


def _parsed(path: Path, data: dict[str, Any], parse: Callable[[dict[str, Any]], T]) -> T:
    """``parse(data)``, its :class:`FormatError` prefixed with ``path``."""
    try:
        return parse(data)
    except FormatError as exc:
        raise FormatError(f"{path}: {exc}") from exc


# --- summary -------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class CategoryScore:
    """The mean score of one category.

    Attributes:
        category: the OpenEQA category.
        n: questions in it.
        score: mean score, 0–100.
    """

    category: str
    n: int
    score: float


@dataclass(frozen=True, slots=True)
class MethodSummary:
    """A method's results over a run.

    Attributes:
        method: its name.
        n_questions: questions answered.
        n_scenes: distinct houses or episodes.
        score: mean score, 0–100.
        ci_low: lower end of the bootstrap 95 % confidence interval of the mean.
        ci_high: upper end.
        categories: per-category means, categories sorted.
        frames_per_question: mean images given to the answering model.
        queries_per_question: mean reasoner queries (retrieval + answer).
        llm_calls_per_question: mean LLM calls from the ledger (0 offline).
        tokens_per_question: mean LLM tokens (input + output).
        latency_s_per_question: mean seconds of retrieval and answering.
        vs_reference: the per-question paired comparison of ``score`` with
            :data:`REFERENCE_METHOD` on the questions both answered
            (:func:`~obsgraph.bench.metrics.paired_comparison`); None for the reference itself, or
            when the reference has no results or none of the same questions.
    """

    method: str
    n_questions: int
    n_scenes: int
    score: float
    ci_low: float
    ci_high: float
    categories: tuple[CategoryScore, ...]
    frames_per_question: float
    queries_per_question: float
    llm_calls_per_question: float
    tokens_per_question: float
    latency_s_per_question: float
    vs_reference: PairedComparison | None = None

    def find_category(self, category: str) -> CategoryScore | None:
        """The score of ``category``, or None when the method answered none of it."""
        return next((c for c in self.categories if c.category == category), None)


def summarise(
    results_by_method: Mapping[str, Sequence[QuestionResult]], n_bootstrap: int = 1000, seed: int = 0
) -> tuple[MethodSummary, ...]:
    """One :class:`MethodSummary` per method with results, in the mapping's order.

    The confidence interval is :func:`~obsgraph.bench.metrics.bootstrap_ci` of the per-question
    scores (``n_bootstrap`` resamples, ``seed``); every method but :data:`REFERENCE_METHOD` is
    compared with it question by question (``vs_reference``, same resamples and seed).

    Raises:
        FormatError: a question id twice among one method's results.
    """
    scores_by_method = {
        method: scores_by_id(((r.question_id, r.score) for r in results), f"question id under {method}")
        for method, results in results_by_method.items()
    }
    summaries = []
    for method, results in results_by_method.items():
        if not results:
            continue
        vs_reference = paired_against_reference(method, scores_by_method, n=n_bootstrap, seed=seed)
        scores = np.array([r.score for r in results], dtype=np.float64)
        low, high = bootstrap_ci(scores, n=n_bootstrap, seed=seed)
        categories = sorted({r.category for r in results})
        per_category = tuple(
            CategoryScore(
                c,
                int(sum(r.category == c for r in results)),
                float(np.mean([r.score for r in results if r.category == c])),
            )
            for c in categories
        )
        summaries.append(
            MethodSummary(
                method=method,
                n_questions=len(results),
                n_scenes=len({r.scene for r in results}),
                score=float(scores.mean()),
                ci_low=float(low),
                ci_high=float(high),
                categories=per_category,
                frames_per_question=float(np.mean([r.images_given for r in results])),
                queries_per_question=float(np.mean([len(r.queries) for r in results])),
                llm_calls_per_question=float(np.mean([r.llm_calls for r in results])),
                tokens_per_question=float(np.mean([r.total_tokens for r in results])),
                latency_s_per_question=float(np.mean([r.latency_s for r in results])),
                vs_reference=vs_reference,
            )
        )
    return tuple(summaries)


def scores_by_id(pairs: Iterable[tuple[str, float]], what: str) -> dict[str, float]:
    """``{item id: score}`` of ``(id, score)`` pairs, the input of :func:`paired_against_reference`.

    Raises:
        FormatError: an id appears twice (``what`` names the ids in the message).
    """
    scores: dict[str, float] = {}
    for item, score in pairs:
        if item in scores:
            raise FormatError(f"{what} {item!r} appears twice")
        scores[item] = float(score)
    return scores


def paired_against_reference(
    method: str, scores_by_method: Mapping[str, Mapping[str, float]], n: int = 1000, seed: int = 0
) -> PairedComparison | None:
    """``method``'s per-item scores compared with :data:`REFERENCE_METHOD`'s on the ids both have.

    Args:
        method: the method to compare.
        scores_by_method: item id -> score per method (all the summary's methods).
        n: bootstrap resamples of :func:`~obsgraph.bench.metrics.paired_comparison`.
        seed: its seed.

    Returns:
        The comparison, or None when ``method`` is the reference, or either has no scored item in
        common with the other (e.g. the reference was not run).
    """
    reference = scores_by_method.get(REFERENCE_METHOD, {})
    scores = scores_by_method.get(method, {})
    if method == REFERENCE_METHOD or not scores.keys() & reference.keys():
        return None
    return paired_comparison(scores, reference, n=n, seed=seed)


def format_vs_reference(comparison: PairedComparison | None) -> str:
    """A table cell of ``vs_reference``: ``"W/L +Δ [lo, hi]"`` (e.g. ``"12/30 -7.5 [-12.1, -2.9]"``), or
    ``"–"`` for None (the reference itself, or nothing to compare)."""
    return "–" if comparison is None else comparison.format_short()


def _short_category(category: str) -> str:
    words = category.split()
    return words[0][:6] + (f".{words[1][:3]}" if len(words) > 1 else "")


def _rows(summaries: Sequence[MethodSummary]) -> tuple[list[str], list[list[str]]]:
    categories = sorted({c.category for s in summaries for c in s.categories})
    header = [
        "method",
        "n",
        "score",
        "95% CI",
        "vs ObsGraph",
        *[_short_category(c) for c in categories],
        "frames/q",
        "queries/q",
        "calls/q",
        "tokens/q",
        "s/q",
    ]
    rows = []
    for s in summaries:
        cells = [
            s.method,
            str(s.n_questions),
            f"{s.score:.1f}",
            f"[{s.ci_low:.1f}, {s.ci_high:.1f}]",
            format_vs_reference(s.vs_reference),
        ]
        for c in categories:
            found = s.find_category(c)
            cells.append("-" if found is None else f"{found.score:.1f}")
        cells += [
            f"{s.frames_per_question:.1f}",
            f"{s.queries_per_question:.1f}",
            f"{s.llm_calls_per_question:.1f}",
            f"{s.tokens_per_question:.0f}",
            f"{s.latency_s_per_question:.2f}",
        ]
        rows.append(cells)
    return header, rows


def _legend(summaries: Sequence[MethodSummary]) -> str:
    categories = sorted({c.category for s in summaries for c in s.categories})
    return "categories: " + ", ".join(f"{_short_category(c)} = {c}" for c in categories)


def format_table(summaries: Sequence[MethodSummary]) -> str:
    """The summary as an aligned plain-text table (scores 0–100), with a category legend.

    The ``vs ObsGraph`` column is :func:`format_vs_reference` of each method's ``vs_reference``.
    """
    if not summaries:
        return "no results"
    header, rows = _rows(summaries)
    return "\n".join([aligned_table(header, rows), _legend(summaries)])


def aligned_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A plain-text table: the first column left-aligned, the others right-aligned, a rule under
    the header."""
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]

    def line(cells: Sequence[str]) -> str:
        return "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths)))

    return "\n".join([line(header), "  ".join("-" * w for w in widths), *(line(r) for r in rows)])


def format_markdown(summaries: Sequence[MethodSummary]) -> str:
    """The summary as a Markdown table (the columns of :func:`format_table`) with a category legend."""
    if not summaries:
        return "no results\n"
    header, rows = _rows(summaries)
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n\n" + _legend(summaries) + "\n"


def write_summary(store: ResultStore, summaries: Sequence[MethodSummary]) -> tuple[Path, Path]:
    """Write ``summary.json`` and ``summary.md`` into the run folder; returns both paths."""
    json_path, md_path = store.root / SUMMARY_JSON, store.root / SUMMARY_MD
    atomic_write_text(json_path, json.dumps({"methods": [config_to_dict(s) for s in summaries]}, indent=1))
    atomic_write_text(md_path, format_markdown(summaries))
    return json_path, md_path
