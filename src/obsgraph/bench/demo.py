"""The demo's episode: a small generated house and a question that has to be explored for.

``obsgraph demo`` runs one active episode in a house of :data:`DEMO_ROOMS` rooms, on the question
:func:`pick_question` chooses: one whose target the agent cannot see from where it starts, so
that answering needs exploring. ``benchmarks/agent_step.py`` times the agent on questions picked
the same way, and ``obsgraph sim``'s help says which house a demo seed is.

Why here: the pick reads generated embedded questions and the start views' instance ids (envs,
core), and it is a choice of task for the active agent, as the A-EQA suite's are
(:mod:`obsgraph.bench.aeqa`); the bench tier holds the benchmarks' task choices (DESIGN §2).
"""

from __future__ import annotations

from collections.abc import Sequence

from obsgraph.core.errors import ConfigError
from obsgraph.core.observation import Observation
from obsgraph.envs.embedded.questions import EmbeddedQuestion

__all__ = ["DEMO_ROOMS", "EXPLORATION_KINDS_FIRST", "pick_question"]

#: Rooms of the demo's house (``obsgraph demo --rooms``' default).
DEMO_ROOMS = 5

#: Question kinds the demo prefers: a colour or state needs a close look at one object.
EXPLORATION_KINDS_FIRST: tuple[str, ...] = ("colour", "state")

#: Pixels of an instance in a start view above which it counts as visible from the start (the
#: visual oracle's presence threshold at 360 px).
_VISIBLE_PX = 150


def _visible_from(observations: Sequence[Observation], instance_id: int | None) -> bool:
    if instance_id is None:
        return False
    return any(
        o.instance_ids is not None and int((o.instance_ids == instance_id).sum()) >= _VISIBLE_PX for o in observations
    )


def pick_question(questions: Sequence[EmbeddedQuestion], start_views: Sequence[Observation]) -> EmbeddedQuestion:
    """The first question of a preferred kind (:data:`EXPLORATION_KINDS_FIRST`, in that order)
    whose target is not visible from the start views, else the first question of any kind whose
    target is not, else the first question.

    Raises:
        ConfigError: no questions.
    """
    if not questions:
        raise ConfigError("the house has no questions")
    hidden = [
        q
        for q in questions
        if q.target_instance_id is not None and not _visible_from(start_views, q.target_instance_id)
    ]
    for kind in EXPLORATION_KINDS_FIRST:
        preferred = next((q for q in hidden if q.kind == kind), None)
        if preferred is not None:
            return preferred
    return hidden[0] if hidden else questions[0]
