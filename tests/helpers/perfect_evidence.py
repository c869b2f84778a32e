"""Perfect evidence for the visual oracle: synthetic id buffers that show exactly what a question
needs (its evidence objects and what names its room), as in test_visual_oracle's perfect-evidence
tests."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from obsgraph.envs.embedded.house import House
from obsgraph.envs.embedded.questions import (
    EmbeddedQuestion,
    QuestionSpec,
    names_category,
)
from obsgraph.envs.embedded.visual_oracle import OracleImage

#: Side of an object's square in a synthetic view: 1,600 px, above every threshold.
BLOCK = 40


def perfect_views(house: House, question: EmbeddedQuestion, specs: Iterable[QuestionSpec] = ()) -> list[OracleImage]:
    """One synthetic 240 × 320 view per room involved: the room's floor everywhere but for a square
    per evidence object of ``question`` in that room and, in the room ``question`` names, the
    object a ``("with", category)`` description names, of ``question``'s spec and of each of
    ``specs`` (another reading of the same question, e.g. a parse of a paraphrase): what a VLM that
    looked at exactly the right things would be given. A description naming nothing in that room
    adds nothing."""
    floors = {b.room_index: b.instance_id for b in house.background if b.kind == "floor"}
    shown: dict[int, list[int]] = {}
    for i in question.evidence:
        shown.setdefault(house.get_object(i).room_index, []).append(i)
    if question.room_index is not None:
        named = shown.setdefault(question.room_index, [])
        for spec in (question.spec, *specs):
            described = spec.room_described_by
            if described is not None and described[0] == "with":
                named += [
                    o.instance_id
                    for o in house.objects
                    if o.room_index == question.room_index and names_category(described[1], o.category)
                ][:1]
    views = []
    for room_index, instances in sorted(shown.items()):
        ids = np.full((240, 320), floors[room_index], np.int32)
        for k, instance in enumerate(dict.fromkeys(instances)):
            row, col = divmod(k, 320 // BLOCK)
            ids[row * BLOCK : (row + 1) * BLOCK, col * BLOCK : (col + 1) * BLOCK] = instance
        views.append(OracleImage(np.zeros((240, 320, 3), np.uint8), ids, "view"))
    return views
