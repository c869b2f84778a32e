"""Shared settings of the active-benchmark tests (tests/bench/test_active.py, test_aeqa.py,
test_goat.py): a tiny embedded suite, its command-line flags and the offline reasoner factory."""

from __future__ import annotations

from obsgraph.bench.active import ActiveSuiteConfig
from obsgraph.perception.text import HashedWordEmbedder
from obsgraph.reasoning.offline import OfflineReasoner
from obsgraph.reasoning.reasoner import Reasoner, VisualAnswerer

#: One 4-room house, 64 × 48 frames, three moves: an episode in about a second.
SUITE = ActiveSuiteConfig(houses=1, seed=0, n_rooms=4, rig_width=64, rig_height=48, renderer="numpy", max_steps=3)
#: The same suite as ``bench a-eqa|goat`` flags (two moves).
TINY_CLI = [
    "--suite",
    "embedded",
    "--houses",
    "1",
    "--seed",
    "0",
    "--rooms",
    "4",
    "--width",
    "64",
    "--height",
    "48",
    "--renderer",
    "numpy",
    "--max-steps",
    "2",
    "--text-embedder",
    "words",
    "--no-progress",
]
_EMBED = HashedWordEmbedder()


def offline(answerer: VisualAnswerer) -> Reasoner:
    """The offline reasoner on hashed word embeddings with ``answerer`` as its eyes (a ReasonerFactory)."""
    return OfflineReasoner(_EMBED, visual_answerer=answerer)
