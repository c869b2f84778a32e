"""What a Rerun recording (``.rrd``) holds, read back with Rerun's own reader
(``rerun.chunk.RrdReader``), for the tests of :mod:`obsgraph.viz.rerun_log` and of the commands'
``--rerun`` option.

:func:`read_recording` gives, per entity path (without its leading ``/``), its rows in logging
order: the time on the ``step`` timeline (None for static data) and the values of its components
(``"Boxes3D:centers"`` -> the row's instances, as plain Python values). Rerun's reserved
``__properties`` entity is left out.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

__all__ = ["Row", "read_recording"]


@dataclass(frozen=True)
class Row:
    """One logged row of an entity: its step (None when static) and its components' values."""

    step: int | None
    values: dict[str, Any] = field(default_factory=dict)


def read_recording(path: str | Path, timeline: str = "step") -> dict[str, list[Row]]:
    """``{entity path: rows}`` of the recording's first recording store (module docstring).

    Skips the test when the installed Rerun SDK has no ``rerun.chunk`` reader.
    """
    chunk_module = pytest.importorskip("rerun.chunk", reason="this Rerun SDK has no rerun.chunk.RrdReader")
    entities: dict[str, list[Row]] = {}
    for chunk in chunk_module.RrdReader(str(path)).stream().to_chunks():
        entity = chunk.entity_path.lstrip("/")
        if entity.startswith("__"):
            continue
        batch = chunk.to_record_batch()
        names = [n for n in batch.schema.names if ":" in n]
        steps = batch.column(timeline).to_pylist() if timeline in batch.schema.names else [None] * batch.num_rows
        for i in range(batch.num_rows):
            values = {n: batch.column(n)[i].as_py() for n in names}
            entities.setdefault(entity, []).append(Row(None if chunk.is_static else steps[i], values))
    for rows in entities.values():
        rows.sort(key=lambda r: -1 if r.step is None else r.step)
    return entities
