"""The offline reasoner: every query of the loop without a network, deterministically.

:class:`OfflineReasoner` implements :class:`~obsgraph.reasoning.reasoner.Reasoner` (and the 3D-Mem
baseline's :class:`~obsgraph.reasoning.reasoner.ThreeDMemReasoner`) with text similarity and
documented rules, and delegates *seeing* to a :class:`~obsgraph.reasoning.reasoner.VisualAnswerer`
(the embedded simulator's visual oracle), so that every method of the embedded suite gets the same
eyes and brain (DESIGN §8).

**Text similarity.** Texts are embedded by an injected ``text_embedder``: any callable mapping
``N`` strings to ``(N, D)`` vectors, e.g. the ``embed_texts`` method of
``obsgraph.perception.text.MiniLMTextEmbedder`` (all-MiniLM-L6-v2, offline), handed over by the
composition root (this package may not import perception). The score of a candidate text (a
class label, a room type, an option description) for a task is

    cosine(task text, candidate) + word_match_boost · (share of the candidate's words in the task)

where words are lower case, crudely singularised (``chairs`` → ``chair``) and mapped through the
synonym groups (``couch`` → ``sofa``). Every ranking is stable: ties keep the candidates' order.

**Rules, query by query.**

- ``classify_room``: delegated to an injected ``room_classifier`` (e.g. an adapter of
  ``obsgraph.perception.rooms.MiniLMRoomClassifier``), not redone here.
- ``select_rooms``: a room scores its best class score + ``room_type_weight`` · cosine(task, room
  type). When the task names a room type present among the candidates ("the window in the
  bedroom"; a class name such as "office chair" does not name the office), only rooms of the
  named types are selected; otherwise rooms with a class named in
  the task, and rooms within ``selection_margin`` of the best score.
- ``select_classes`` / ``prefilter_classes``: classes named in the task (any word of the class),
  and classes within ``selection_margin`` of the best score.
- ``select_objects``: crops are selected only when a focused look matters: the task is a search,
  or the question asks about a **state** (``state_words``; ``on``/``off``/``up``/``down`` count
  ``made`` count only when no determiner or ``of`` follows, so "what is on the table" and "what
  is it made of" are not state questions), a
  **colour**, a **material**, **text or fine detail**, or a **count** (``count_phrases``). Then
  the objects whose class is the question's target class are selected (the classes with the most
  words named in the task; without any, those with cosine ≥ ``min_target_similarity`` within
  ``selection_margin`` of the best), ranked by cosine(task, label and caption). For a search,
  the candidate the visual answerer recognises as the goal (it looks at their crops, as a VLM
  given the goal would) comes first, whatever its class.
- An image goal is matched by its text plus what the visual answerer says the goal image shows
  (:meth:`~obsgraph.reasoning.reasoner.VisualAnswerer.describe_goal`), as a VLM would read the
  picture, in every text match above.
- ``check_termination``: stop iff the visual answerer gives an answer with confidence ≥
  ``stop_confidence``. ``answer``: the visual answer, or ``unknown_answer``. Blind (a question,
  evidence with no view and no object) it answers from its :class:`~obsgraph.reasoning.priors.AnswerPrior`
  when it has one, as a blind LLM answers from world knowledge, else ``unknown_answer``.
- ``choose_exploration`` and ``choose_snapshot`` (3D-Mem) score options by **one rule**, the same
  for every kind and every method (the embedded suite's "same brain", DESIGN §8):

  1. *What an option says and shows.* Its labels (a room's objects, a view's objects) and the
     labels the visual answerer reads in its picture
     (:meth:`~obsgraph.reasoning.reasoner.VisualAnswerer.describe_image`: what a VLM shown a
     frontier's view would name). Its score is the best of those labels' scores, 0 without any.
     Descriptions are not scored: beyond room names they carry distances and directions, no
     task signal.
  2. *Persistence.* The option chosen at the previous step gets ``frontier_switch_margin``: a
     new option wins only when clearly better (no ping-pong between two frontiers).
  3. *Named rooms.* When the task names room types ("the lamp in the bedroom"), options whose
     description places them in another room type are not candidates (unless none is left).

  ``choose_exploration`` first refines when the visual answerer, given the evidence, reports a
  limitation (too few pixels, occluded, context missing) and a view-refinement option exists:
  its reported view, else the best-scoring refinement, with the matching strategy (closer,
  different angle, wider). ``choose_snapshot`` picks the snapshot the visual answerer answers
  from with confidence ≥ ``stop_confidence``, else the best frontier. Each trace counts the
  images the real call would carry (:func:`~obsgraph.reasoning.reasoner.exploration_images`,
  :func:`~obsgraph.reasoning.reasoner.snapshot_images`,
  :func:`~obsgraph.reasoning.reasoner.evidence_images`).
- ``judge``: answers are normalised (lower case, no punctuation or articles, number words as
  digits, synonyms, filler words and words echoed from the question dropped); equal → 5, a
  yes/no mismatch → 1, token F1 ≥ ``partial_match_f1`` → 3, else 1; the best over the reference
  and the extra answers.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from obsgraph.core.checks import check_fraction, check_real
from obsgraph.core.config import config_from_dict
from obsgraph.core.errors import ConfigError, FormatError
from obsgraph.core.vocabulary import DEFAULT_ROOM_TYPES
from obsgraph.reasoning.priors import AnswerPrior
from obsgraph.reasoning.reasoner import (
    Answer,
    ClassCandidates,
    ClassSelection,
    Evidence,
    ExplorationChoice,
    ExplorationOption,
    JudgeScore,
    ObjectCandidate,
    ObjectSelection,
    QueryTrace,
    RefinementRequest,
    RefinementStrategy,
    RoomCandidate,
    RoomClassification,
    RoomSelection,
    SnapshotChoice,
    Task,
    TerminationDecision,
    ViewEvidence,
    VisualAnswer,
    VisualAnswerer,
    check_exploration_options,
    check_selection_size,
    evidence_images,
    exploration_images,
    normalise_id,
    snapshot_images,
)

__all__ = ["RoomClassifierFn", "TextEmbedder", "OfflineReasoner", "OfflineReasonerConfig", "make_offline_reasoner"]

#: Maps ``N`` texts to ``(N, D)`` float vectors (normalised by the reasoner).
TextEmbedder = Callable[[Sequence[str]], NDArray[np.floating[Any]]]

#: Classifies one view over the given room types (the offline ``classify_room``).
RoomClassifierFn = Callable[[ViewEvidence, Sequence[str]], RoomClassification]

#: The refinement strategy that answers each visual limitation.
_STRATEGY_FOR_LIMITATION: dict[str, RefinementStrategy] = {
    "too_small": "closer",
    "occluded": "different_angle",
    "needs_context": "wider",
}

#: Words after which a state particle (``on``, ``off``, ``up``, ``down``, ``made``) is a
#: preposition or part of a phrase ("on the table", "on top of", "made of"), not a state.
_NOT_A_STATE_AFTER = frozenset(
    "the a an this that these those my your his her its our their top which what some each every one of".split()
)
#: Words that carry no content for word matching.
_MATCH_STOPWORDS = frozenset("a an the of and or to in on at for with is are".split())
#: Words dropped from answers before comparing them.
_ANSWER_FILLER = frozenset(
    "a an the it its s is are was were be been there this that these those i think seems looks like appears to of "
    "and".split()
)
_NUMBER_WORDS = {
    word: str(value)
    for value, word in enumerate(
        "zero one two three four five six seven eight nine ten eleven twelve thirteen fourteen fifteen sixteen "
        "seventeen eighteen nineteen twenty".split()
    )
}
_WORD = re.compile(r"[a-z0-9]+")


def _singular(word: str) -> str:
    """A crude singular: ``shelves`` → ``shelve``, ``boxes`` → ``box``, ``chairs`` → ``chair``."""
    if len(word) > 4 and word.endswith("ies"):
        return word[:-3] + "y"
    if len(word) > 3 and word.endswith("es") and word[:-2].endswith(("s", "x", "ch", "sh")):
        return word[:-2]
    if len(word) > 3 and word.endswith("s") and not word.endswith(("ss", "us", "is")):
        return word[:-1]
    return word


def _without_phrases(tokens: Sequence[str], phrases: Sequence[Sequence[str]]) -> tuple[str, ...]:
    """``tokens`` with every occurrence of each phrase (longest phrases first) removed."""
    words = list(tokens)
    for phrase in sorted(phrases, key=len, reverse=True):
        n = len(phrase)
        i = 0
        while i <= len(words) - n:
            if n and tuple(words[i : i + n]) == tuple(phrase):
                del words[i : i + n]
            else:
                i += 1
    return tuple(words)


def _has_phrase(tokens: Sequence[str], phrase: Sequence[str]) -> bool:
    """Whether ``phrase`` occurs as consecutive tokens in ``tokens``."""
    n = len(phrase)
    return n > 0 and any(tuple(tokens[i : i + n]) == tuple(phrase) for i in range(len(tokens) - n + 1))


@dataclass(frozen=True, slots=True)
class OfflineReasonerConfig:
    """Settings of :class:`OfflineReasoner` (see the module doc for the rules they tune).

    Attributes:
        word_match_boost: score added per share of a candidate's words found in the task.
        room_type_weight: weight of cosine(task, room type) in a room's score.
        selection_margin: candidates within this score of the best are selected too.
        min_target_similarity: least cosine for a class to be an object query's target when
            the task names none.
        stop_confidence: least visual-answer confidence to stop, in ``[0, 1]``.
        frontier_switch_margin: score added to the option continuing the previous choice (a
            frontier keeps its id across steps), for every method.
        state_words: words that make a question about an object's state.
        state_particles: ``on``-like words that are states unless a determiner or ``of`` follows.
        colour_words: words that make a question about colour.
        material_words: words or phrases that make a question about material.
        detail_words: words or phrases that make a question about text or fine detail.
        count_phrases: phrases that make a question a count.
        synonyms: groups of equivalent words or phrases; the first of a group is canonical.
        partial_match_f1: least token F1 for a judge score of 3.
        unknown_answer: the answer given when the visual answerer cannot tell.
    """

    word_match_boost: float = 0.5
    room_type_weight: float = 0.5
    selection_margin: float = 0.15
    min_target_similarity: float = 0.35
    stop_confidence: float = 0.5
    frontier_switch_margin: float = 0.1
    state_words: tuple[str, ...] = (
        "open",
        "opened",
        "closed",
        "shut",
        "turned",
        "switched",
        "lit",
        "running",
        "plugged",
        "unplugged",
        "empty",
        "full",
        "broken",
        "clean",
        "dirty",
        "unmade",
        "lifted",
        "raised",
        "lowered",
        "state",
    )
    state_particles: tuple[str, ...] = ("on", "off", "up", "down", "made")
    colour_words: tuple[str, ...] = (
        "colour",
        "color",
        "coloured",
        "colored",
        "red",
        "orange",
        "yellow",
        "green",
        "blue",
        "purple",
        "pink",
        "brown",
        "beige",
        "white",
        "grey",
        "gray",
        "black",
    )
    material_words: tuple[str, ...] = (
        "material",
        "made of",
        "wooden",
        "wood",
        "metal",
        "metallic",
        "glass",
        "leather",
        "fabric",
        "plastic",
        "marble",
        "stone",
        "ceramic",
    )
    detail_words: tuple[str, ...] = (
        "written",
        "writing",
        "say",
        "text",
        "brand",
        "label",
        "title",
        "logo",
        "pattern",
        "read",
        "sign",
        "printed",
        "number on",
        "what time",
        "shape",
        "design",
    )
    count_phrases: tuple[str, ...] = ("how many", "number of", "count")
    synonyms: tuple[tuple[str, ...], ...] = (
        ("sofa", "couch", "settee"),
        ("tv", "television", "tv set"),
        ("fridge", "refrigerator"),
        ("grey", "gray"),
        ("colour", "color"),
        ("trash can", "trash bin", "garbage can", "wastebasket"),
        ("nightstand", "night stand", "bedside table"),
        ("stove", "cooker", "hob"),
        ("bathtub", "tub"),
        ("lamp", "light"),
        ("plant", "houseplant", "potted plant"),
        ("rug", "carpet"),
        ("bookshelf", "bookcase", "book shelf"),
        ("closed", "shut"),
        ("on", "switched on", "turned on"),
        ("off", "switched off", "turned off"),
        ("yes", "yeah", "yep", "correct"),
        ("no", "nope", "not"),
    )
    partial_match_f1: float = 0.5
    unknown_answer: str = "unknown"

    def __post_init__(self) -> None:
        for name in ("stop_confidence", "partial_match_f1"):
            check_fraction("OfflineReasonerConfig", name, getattr(self, name))
        for name in ("word_match_boost", "room_type_weight", "selection_margin", "frontier_switch_margin"):
            check_real("OfflineReasonerConfig", name, getattr(self, name), low=0, finite=False)
        if any(len(group) < 2 for group in self.synonyms):
            raise ConfigError("OfflineReasonerConfig.synonyms: every group needs at least two entries")


class OfflineReasoner:
    """A deterministic :class:`~obsgraph.reasoning.reasoner.Reasoner` that needs no network.

    Args:
        text_embedder: maps ``N`` texts to ``(N, D)`` vectors (rows are normalised here);
            embeddings are cached per text.
        visual_answerer: reads answers from evidence images; needed by ``check_termination``,
            ``answer``, ``choose_snapshot`` and by ``choose_exploration`` when evidence is given.
        room_classifier: ``(view, room_types) -> RoomClassification``; needed by
            ``classify_room``.
        config: the rules' settings; defaults when None.
        answer_prior: what a blind ``answer`` says (learned from development houses:
            :func:`~obsgraph.reasoning.priors.load_answer_prior`); None answers
            ``unknown_answer`` blind.

    See the module doc for the rules of each query.
    """

    def __init__(
        self,
        text_embedder: TextEmbedder,
        visual_answerer: VisualAnswerer | None = None,
        room_classifier: RoomClassifierFn | None = None,
        config: OfflineReasonerConfig | None = None,
        answer_prior: AnswerPrior | None = None,
    ) -> None:
        if not callable(text_embedder):
            raise ConfigError(f"text_embedder must be callable, got {type(text_embedder).__name__}")
        if answer_prior is not None and not isinstance(answer_prior, AnswerPrior):
            raise ConfigError(f"answer_prior must be an AnswerPrior, got {type(answer_prior).__name__}")
        self.config = config or OfflineReasonerConfig()
        self._prior = answer_prior
        self._embedder = text_embedder
        self._visual_answerer = visual_answerer
        self._room_classifier = room_classifier
        self._vectors: dict[str, NDArray[np.float64]] = {}
        self._goal_words: dict[str, str | None] = {}
        self._synonyms = [
            (tuple(self._words(group[0])), [tuple(self._words(alias)) for alias in group[1:]])
            for group in self.config.synonyms
        ]
        self._state_words = frozenset(self._words(" ".join(self.config.state_words)))
        self._particles = frozenset(self.config.state_particles)
        self._focus_phrases = {
            "colour": [tuple(self._words(w)) for w in self.config.colour_words],
            "material": [tuple(self._words(w)) for w in self.config.material_words],
            "detail": [tuple(self._words(w)) for w in self.config.detail_words],
            "count": [tuple(self._words(w)) for w in self.config.count_phrases],
        }

    def __repr__(self) -> str:
        return f"OfflineReasoner(text_embedder={self._embedder!r}, visual_answerer={self._visual_answerer!r})"

    # -- text --

    @staticmethod
    def _words(text: str) -> list[str]:
        """Lower-case singularised words of ``text`` (no synonyms)."""
        return [_singular(w) for w in _WORD.findall(text.lower())]

    def _tokens(self, text: str) -> tuple[str, ...]:
        """The words of ``text`` as the rules compare them: lower case, singularised, each
        synonym replaced by its group's first entry (``"Two couches"`` → ``("two", "sofa")``)."""
        words = self._words(text)
        for canonical, aliases in self._synonyms:
            for alias in aliases:
                n = len(alias)
                i = 0
                while i <= len(words) - n:
                    if tuple(words[i : i + n]) == alias:
                        words[i : i + n] = canonical
                        i += len(canonical)
                    else:
                        i += 1
        return tuple(words)

    def _embed(self, texts: Sequence[str]) -> NDArray[np.float64]:
        """``(N, D)`` unit rows of ``texts``, from the cache or the embedder (one batch)."""
        missing = list(dict.fromkeys(t for t in texts if t not in self._vectors))
        if missing:
            vectors = np.asarray(self._embedder(missing), dtype=np.float64)
            if vectors.ndim != 2 or vectors.shape[0] != len(missing):
                raise FormatError(
                    f"the text embedder returned shape {vectors.shape} for {len(missing)} texts, expected (N, D)"
                )
            norms = np.linalg.norm(vectors, axis=1, keepdims=True)
            vectors = vectors / np.where(norms > 0, norms, 1.0)
            self._vectors.update(zip(missing, vectors))
        return np.stack([self._vectors[t] for t in texts])

    def _cosines(self, query: str, texts: Sequence[str]) -> NDArray[np.float64]:
        """Cosine similarity of ``query`` with each of ``texts``."""
        if not texts:
            return np.zeros(0)
        vectors = self._embed([query, *texts])
        return vectors[1:] @ vectors[0]

    def _match_share(self, task_tokens: frozenset[str], text: str) -> float:
        """Share of ``text``'s content words that occur in the task."""
        words = [w for w in self._tokens(text) if w not in _MATCH_STOPWORDS]
        return sum(w in task_tokens for w in words) / len(words) if words else 0.0

    def _text_of(self, task: Task) -> str:
        """The task's text, with what its goal image shows when the visual answerer can say
        (``"the object at the centre of goal image 3 (sofa)"``), for every text match."""
        if task.goal_image is None or self._visual_answerer is None:
            return task.text
        if task.text not in self._goal_words:
            self._goal_words[task.text] = self._visual_answerer.describe_goal(task)
        description = self._goal_words[task.text]
        return task.text if not description else f"{task.text} ({description})"

    def _scores(self, task: Task, texts: Sequence[str]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(scores, match shares)`` of ``texts`` for ``task`` (see the module doc)."""
        text = self._text_of(task)
        task_tokens = frozenset(self._tokens(text))
        shares = np.array([self._match_share(task_tokens, t) for t in texts], dtype=np.float64)
        return self._cosines(text, texts) + self.config.word_match_boost * shares, shares

    def _rank(self, scores: NDArray[np.float64], keep: NDArray[np.bool_], k: int) -> list[int]:
        """Indices of the kept entries by decreasing score (stable), at most ``k``."""
        order = np.argsort(-scores, kind="stable")
        return [int(i) for i in order if keep[i]][:k]

    def _within_margin(self, scores: NDArray[np.float64]) -> NDArray[np.bool_]:
        return scores >= scores.max() - self.config.selection_margin

    @staticmethod
    def _describe(names: Sequence[str], scores: NDArray[np.float64], chosen: Sequence[int]) -> str:
        ranked = ", ".join(f"{names[i]}={scores[i]:.3f}" for i in np.argsort(-scores, kind="stable"))
        return f"selected {[names[i] for i in chosen]}; scores: {ranked}"

    @staticmethod
    def _trace(query: str, reply_text: str, n_images: int = 0) -> QueryTrace:
        return QueryTrace(query, "offline", None, None, n_images, reply_text)

    # -- focus rules --

    def focus_reasons(self, task: Task) -> tuple[str, ...]:
        """Why ``task`` needs a focused look at objects (empty when it does not): ``"search"``,
        ``"state"``, ``"colour"``, ``"material"``, ``"detail"``, ``"count"``."""
        reasons = ["search"] if task.is_search else []
        words = self._words(task.text)
        particle_states = [
            w
            for i, w in enumerate(words)
            if w in self._particles and (i + 1 == len(words) or words[i + 1] not in _NOT_A_STATE_AFTER)
        ]
        if self._state_words.intersection(words) or particle_states:
            reasons.append("state")
        for reason, phrases in self._focus_phrases.items():
            if any(_has_phrase(words, phrase) for phrase in phrases):
                reasons.append(reason)
        return tuple(reasons)

    # -- vision --

    def _see(self, task: Task, evidence: Evidence) -> VisualAnswer:
        if self._visual_answerer is None:
            raise ConfigError("this OfflineReasoner query needs a visual_answerer (none was given)")
        return self._visual_answerer.answer(task, evidence)

    # -- the queries --

    def classify_room(self, view: ViewEvidence, room_types: Sequence[str]) -> RoomClassification:
        """The injected ``room_classifier``'s classification of ``view``.

        Raises:
            ConfigError: no room classifier was given.
        """
        if self._room_classifier is None:
            raise ConfigError("OfflineReasoner.classify_room needs a room_classifier (none was given)")
        return self._room_classifier(view, room_types)

    def select_rooms(self, task: Task, rooms: Sequence[RoomCandidate], k: int = 5) -> RoomSelection:
        """Rooms by room-type mention, named classes and similarity; see the module doc."""
        check_selection_size(k)
        if not rooms:
            return RoomSelection((), "no rooms in memory", self._trace("select_rooms", "no candidates"))
        classes = list(dict.fromkeys(c for r in rooms for c in r.object_classes))
        class_scores, class_shares = self._scores(task, classes)
        by_class = {c: (s, m) for c, s, m in zip(classes, class_scores, class_shares)}
        type_cosines = self._cosines(self._text_of(task), [r.room_type for r in rooms])
        # "the office chair" names a class, not the office: class phrases are removed first
        task_tokens = _without_phrases(
            self._tokens(self._text_of(task)), [self._tokens(c) for c in classes if len(self._tokens(c)) > 1]
        )
        named = np.array([_has_phrase(task_tokens, self._tokens(r.room_type)) for r in rooms])
        best_class = np.array([max((by_class[c][0] for c in r.object_classes), default=0.0) for r in rooms])
        has_named_class = np.array([any(by_class[c][1] > 0 for c in r.object_classes) for r in rooms])
        scores = best_class + self.config.room_type_weight * type_cosines
        if named.any():
            keep, reason = named, "the task names the room type"
        else:
            keep, reason = has_named_class | self._within_margin(scores), "rooms with the task's objects or similar"
        chosen = self._rank(scores, keep, k)
        names = [f"{r.room_id}({r.room_type})" for r in rooms]
        trace = self._trace("select_rooms", self._describe(names, scores, chosen))
        return RoomSelection(tuple(rooms[i].room_id for i in chosen), reason, trace)

    def _select_classes(self, query: str, task: Task, candidates: ClassCandidates, k: int) -> ClassSelection:
        check_selection_size(k)
        classes = candidates.classes
        if not classes:
            return ClassSelection((), "no classes seen", self._trace(query, "no candidates"))
        scores, shares = self._scores(task, classes)
        chosen = self._rank(scores, (shares > 0) | self._within_margin(scores), k)
        trace = self._trace(query, self._describe(classes, scores, chosen))
        return ClassSelection(tuple(classes[i] for i in chosen), "classes named in the task or similar to it", trace)

    def select_classes(self, task: Task, candidates: ClassCandidates, k: int = 5) -> ClassSelection:
        """Classes named in the task or similar to it; see the module doc."""
        return self._select_classes("select_classes", task, candidates, k)

    def prefilter_classes(self, task: Task, candidates: ClassCandidates, k: int = 10) -> ClassSelection:
        """3D-Mem's prefilter, by the rule of :meth:`select_classes` with its ``k``."""
        return self._select_classes("prefilter_classes", task, candidates, k)

    def select_objects(self, task: Task, objects: Sequence[ObjectCandidate], k: int = 5) -> ObjectSelection:
        """Crops of the target class when a focused look matters; see the module doc."""
        check_selection_size(k)
        reasons = self.focus_reasons(task)
        if not objects:
            return ObjectSelection((), "no objects", self._trace("select_objects", "no candidates"))
        if not reasons:
            reason = "no close-up needed: the task asks about no state, colour, material, detail or count"
            return ObjectSelection((), reason, self._trace("select_objects", reason))
        labels = list(dict.fromkeys(o.label for o in objects))
        scores, shares = self._scores(task, labels)
        cosines = scores - self.config.word_match_boost * shares
        if shares.max() > 0:
            targets = shares == shares.max()
        else:
            targets = (cosines >= self.config.min_target_similarity) & self._within_margin(scores)
        target_labels = {labels[i] for i in np.flatnonzero(targets)}
        matching = [o for o in objects if o.label in target_labels]
        texts = [f"{o.label}. {o.caption}" if o.caption.strip() else o.label for o in matching]
        chosen = self._rank(self._cosines(self._text_of(task), texts), np.ones(len(matching), dtype=bool), k)
        ids = tuple(matching[i].object_id for i in chosen)
        if task.is_search and self._visual_answerer is not None:
            seen = self._visual_answerer.answer(task, Evidence(objects=tuple(objects))).answer
            goal = None if seen is None else normalise_id(seen)
            if goal in {o.object_id for o in objects}:
                ids = (goal, *(i for i in ids if i != goal))[:k]
        text = f"focus: {list(reasons)}; target classes: {sorted(target_labels)}; selected {list(ids)}"
        return ObjectSelection(ids, f"a close look matters ({', '.join(reasons)})", self._trace("select_objects", text))

    def check_termination(self, task: Task, evidence: Evidence) -> TerminationDecision:
        """Stop iff the visual answerer answers with confidence ≥ ``stop_confidence``."""
        visual = self._see(task, evidence)
        stop = visual.answer is not None and visual.confidence >= self.config.stop_confidence
        text = f"visual answer {visual.answer!r} (confidence {visual.confidence:.2f}, limitation {visual.limitation})"
        trace = self._trace("check_termination", text, len(evidence_images(task, evidence)))
        return TerminationDecision(stop, visual.answer if stop else None, visual.confidence, visual.reason, trace)

    def answer(self, task: Task, evidence: Evidence) -> Answer:
        """The visual answer, or ``unknown_answer`` when the visual answerer cannot tell; blind,
        the prior's answer when there is one (module doc)."""
        if self._prior is not None and not task.is_search and not evidence.views and not evidence.objects:
            guess = self._prior.answer(task.text)
            if guess is not None:
                return Answer(
                    guess,
                    "blind: the most frequent answer to this form of question",
                    self._trace("answer", f"blind prior {guess!r}", 0),
                )
        visual = self._see(task, evidence)
        text = visual.answer if visual.answer is not None else self.config.unknown_answer
        trace = self._trace(
            "answer",
            f"visual answer {visual.answer!r} (confidence {visual.confidence:.2f})",
            len(evidence_images(task, evidence)),
        )
        return Answer(text, visual.reason, trace)

    def _option_labels(self, option: ExplorationOption) -> tuple[str, ...]:
        """What an option says and shows: the labels it carries (in the room, in the view), then
        those the eyes read in its picture (a frontier's view), each once."""
        seen: tuple[str, ...] = ()
        if option.image is not None and self._visual_answerer is not None:
            seen = tuple(self._visual_answerer.describe_image(option.image, option.instance_ids))
        return tuple(dict.fromkeys((*option.labels, *seen)))

    def _candidate_options(self, task: Task, options: Sequence[ExplorationOption]) -> list[ExplorationOption]:
        """``options`` less those whose description places them in a room type other than the
        ones the task names (all of them when that would leave none)."""
        named = self._named_room_types(task)
        if not named:
            return list(options)
        kept = []
        for option in options:
            words = _without_phrases(self._tokens(option.description), [self._tokens(label) for label in option.labels])
            places = {t for t in DEFAULT_ROOM_TYPES if _has_phrase(words, self._tokens(t))}
            if not places or places & named:
                kept.append(option)
        return kept or list(options)

    def _option_scores(
        self, task: Task, options: Sequence[ExplorationOption], previous_option_id: str | None
    ) -> NDArray[np.float64]:
        """Each option's score, by one rule for every kind and every method: the best score of
        its labels (:meth:`_option_labels`; 0 without any), plus ``frontier_switch_margin`` for
        the option chosen at the previous step."""
        per_option = [self._option_labels(o) for o in options]
        labels = list(dict.fromkeys(label for option_labels in per_option for label in option_labels))
        label_scores = dict(zip(labels, self._scores(task, labels)[0])) if labels else {}
        previous = normalise_id(previous_option_id) if previous_option_id else None
        scores = np.array(
            [max((label_scores[label] for label in option_labels), default=0.0) for option_labels in per_option]
        )
        for i, option in enumerate(options):
            if option.option_id == previous:
                scores[i] += self.config.frontier_switch_margin
        return scores

    def _named_room_types(self, task: Task) -> frozenset[str]:
        """The room types the task names ("the lamp in the bedroom" names the bedroom)."""
        tokens = self._tokens(self._text_of(task))
        return frozenset(t for t in DEFAULT_ROOM_TYPES if _has_phrase(tokens, self._tokens(t)))

    def _region(self, task: Task, option: ExplorationOption) -> str:
        """The refined view's task-relevant region: its best-scoring label, else the task text."""
        if not option.labels:
            return task.text.strip()
        scores, _ = self._scores(task, option.labels)
        return option.labels[int(np.argmax(scores))]

    def choose_exploration(
        self,
        task: Task,
        options: Sequence[ExplorationOption],
        context: str = "",
        previous_option_id: str | None = None,
        evidence: Evidence | None = None,
    ) -> ExplorationChoice:
        """Refine when the visual answerer reports a limitation, else the best frontier or room
        exploration (``context`` is not used offline); see the module doc."""
        check_exploration_options(options)
        options = self._candidate_options(task, options)
        visual = self._see(task, evidence) if evidence is not None else None
        refinements = [o for o in options if o.kind == "view_refinement"]
        if visual is not None and visual.limitation != "none" and refinements:
            chosen = next((o for o in refinements if o.option_id == visual.view_id), None)
            if chosen is None:
                chosen = refinements[int(np.argmax(self._option_scores(task, refinements, None)))]
            strategy = _STRATEGY_FOR_LIMITATION[visual.limitation]
            request = RefinementRequest(chosen.option_id, self._region(task, chosen), strategy)
            reason = f"the evidence is limited ({visual.limitation}): {visual.reason}"
            trace = self._trace(
                "choose_exploration", f"refine {chosen.option_id} {strategy}", len(exploration_images(task, options))
            )
            return ExplorationChoice(chosen.option_id, reason, request, trace)
        movable = [o for o in options if o.kind != "view_refinement"] or refinements
        scores = self._option_scores(task, movable, previous_option_id)
        chosen = movable[int(np.argmax(scores))]
        refinement = None
        if chosen.kind == "view_refinement":
            refinement = RefinementRequest(chosen.option_id, self._region(task, chosen), "different_angle")
        trace = self._trace(
            "choose_exploration",
            self._describe([o.option_id for o in movable], scores, [movable.index(chosen)]),
            len(exploration_images(task, options)),
        )
        return ExplorationChoice(chosen.option_id, f"best-scoring {chosen.kind} option", refinement, trace)

    def choose_snapshot(
        self,
        task: Task,
        snapshots: Sequence[ViewEvidence],
        frontiers: Sequence[ExplorationOption],
        current_view: NDArray[np.uint8] | None = None,
        objects: Sequence[ObjectCandidate] = (),
        previous_option_id: str | None = None,
    ) -> SnapshotChoice:
        """3D-Mem's choice: the snapshot the visual answerer answers from (confidence ≥
        ``stop_confidence``), else the best frontier by the rule of :meth:`choose_exploration`
        (``current_view`` is not looked at offline). Without frontiers, the best snapshot is
        chosen with whatever answer there is."""
        if any(f.kind != "frontier" for f in frontiers):
            raise ConfigError("choose_snapshot's frontiers must all be frontier options")
        if not snapshots and not frontiers:
            raise ConfigError("choose_snapshot needs at least one snapshot or frontier")
        n_images = len(snapshot_images(task, snapshots, frontiers, current_view, objects))
        if snapshots:
            evidence = Evidence(views=tuple(snapshots), objects=tuple(objects))
            visual = self._see(task, evidence)
            confident = visual.answer is not None and visual.confidence >= self.config.stop_confidence
            if confident or not frontiers:
                snapshot = self._answering_snapshot(task, snapshots, visual)
                text = f"visual answer {visual.answer!r} (confidence {visual.confidence:.2f}) from {snapshot.view_id}"
                trace = self._trace("choose_snapshot", text, n_images)
                if task.is_search:
                    object_id = normalise_id(visual.answer or "")
                    found = object_id if object_id in snapshot.object_ids else None
                    return SnapshotChoice(
                        snapshot.view_id, "snapshot", object_id=found, reason=visual.reason, trace=trace
                    )
                answer = visual.answer if visual.answer is not None else self.config.unknown_answer
                return SnapshotChoice(snapshot.view_id, "snapshot", answer=answer, reason=visual.reason, trace=trace)
        scores = self._option_scores(task, frontiers, previous_option_id)
        chosen = frontiers[int(np.argmax(scores))]
        trace = self._trace(
            "choose_snapshot",
            self._describe([f.option_id for f in frontiers], scores, [frontiers.index(chosen)]),
            n_images,
        )
        return SnapshotChoice(chosen.option_id, "frontier", reason="no snapshot answers the task yet", trace=trace)

    def _answering_snapshot(self, task: Task, snapshots: Sequence[ViewEvidence], visual: VisualAnswer) -> ViewEvidence:
        """The snapshot an answer came from: the one holding the answered object (search), the
        visual answerer's view, else the one whose labels score best."""
        if task.is_search and visual.answer is not None:
            object_id = normalise_id(visual.answer)
            holder = next((s for s in snapshots if object_id in s.object_ids), None)
            if holder is not None:
                return holder
        named = next((s for s in snapshots if s.view_id == visual.view_id), None)
        if named is not None:
            return named
        scores = [max(self._scores(task, s.object_labels)[0], default=0.0) for s in snapshots]
        return snapshots[int(np.argmax(scores))]

    # -- judge --

    def _answer_tokens(self, text: str) -> frozenset[str]:
        """The content words of an answer: its tokens, number words as digits, filler dropped."""
        return frozenset({_NUMBER_WORDS.get(w, w) for w in self._tokens(text)} - _ANSWER_FILLER)

    def judge(
        self, question: str, reference_answer: str, candidate_answer: str, extra_answers: Sequence[str] = ()
    ) -> JudgeScore:
        """Normalised-match grade on the LLM-Match scale; see the module doc."""
        candidate_raw = self._answer_tokens(candidate_answer)
        best, best_reference = 1, reference_answer
        for reference in (reference_answer, *extra_answers):
            reference_raw = self._answer_tokens(reference)
            echoed = set(self._tokens(question)) - reference_raw
            score = self._grade(reference_raw, frozenset(candidate_raw - echoed))
            if score > best:
                best, best_reference = score, reference
        text = f"{best} against {best_reference!r}"
        return JudgeScore(best, "normalised token match", self._trace("judge", text))

    def _grade(self, reference: frozenset[str], candidate: frozenset[str]) -> int:
        if not reference or not candidate:
            return 1
        if reference == candidate:
            return 5
        polar = {"yes", "no"}
        if reference & polar and candidate & polar and (reference & polar) != (candidate & polar):
            return 1
        overlap = len(reference & candidate)
        f1 = 2 * overlap / (len(reference) + len(candidate))
        return 3 if overlap and f1 >= self.config.partial_match_f1 else 1


def make_offline_reasoner(
    *,
    text_embedder: TextEmbedder,
    visual_answerer: VisualAnswerer | None = None,
    room_classifier: RoomClassifierFn | None = None,
    answer_prior: AnswerPrior | None = None,
    **config: Any,
) -> OfflineReasoner:
    """The ``"offline"`` entry of :data:`~obsgraph.core.registry.REASONERS`: an
    :class:`OfflineReasoner` (its arguments by keyword), ``config`` being
    :class:`OfflineReasonerConfig`'s fields as plain data (none: the defaults).

    Raises:
        ConfigError: a bad argument or config value.
    """
    settings = config_from_dict(OfflineReasonerConfig, config) if config else None
    return OfflineReasoner(text_embedder, visual_answerer, room_classifier, settings, answer_prior)
