"""The reasoner of a benchmark run, made by name, and what the run records of it.

:func:`make_reasoner_factory` turns a :data:`~obsgraph.core.registry.REASONERS` name and its
settings into the :data:`~obsgraph.bench.em_eqa.ReasonerFactory` the runners take (a reasoner
per visual answerer), its LLM ledger and the description a run records;
:func:`backend_identity` is that description for an OpenAI-compatible server, which a resumed
run must match.

Why here: the runners of :mod:`obsgraph.bench` (EM-EQA, A-EQA, GOAT), ``obsgraph ask`` and
``benchmarks/agent_step.py`` all make their reasoner this way, and the factory's shape and the
resume rule are the benchmark's (tier 4); it needs only the registry (core), the reasoning
package and the shipped answer prior. The command line only reads the flags into its arguments.
"""

from __future__ import annotations

import hashlib
from typing import Any

from obsgraph.bench.em_eqa import ReasonerFactory
from obsgraph.core.config import config_from_dict
from obsgraph.core.registry import REASONERS, TEXT_EMBEDDERS
from obsgraph.reasoning.llm import Accounting
from obsgraph.reasoning.openai_client import OpenAIConfig
from obsgraph.reasoning.priors import load_answer_prior
from obsgraph.reasoning.reasoner import LLMReasoner, Reasoner, VisualAnswerer

__all__ = ["backend_identity", "make_reasoner_factory"]


def backend_identity(config: OpenAIConfig, reasoner: LLMReasoner) -> str:
    """What a run records as its reasoner, and a resumed run must match: the model, the server
    (credentials redacted) and a digest of the prompts' hashes, e.g.
    ``"openai:gpt-4o@https://api.openai.com/v1 prompts:3f2a9c1b0d4e"``; results of another
    server or other prompts never mix into one run folder."""
    prompts = hashlib.sha256("".join(p.sha256 for p in reasoner.prompts).encode("ascii")).hexdigest()[:12]
    return f"openai:{config.model}@{config.display_base_url} prompts:{prompts}"


def make_reasoner_factory(
    reasoner: str,
    *,
    text_embedder: str = "minilm",
    model: str | None = None,
    base_url: str | None = None,
    deadline_s: float | None = None,
) -> tuple[ReasonerFactory, Accounting | None, str]:
    """The reasoner factory of the :data:`~obsgraph.core.registry.REASONERS` entry ``reasoner``,
    its LLM ledger (None offline) and a description.

    The reasoner's factory is offered, when it names them, ``text_embedder`` (the
    :data:`~obsgraph.core.registry.TEXT_EMBEDDERS` entry ``text_embedder``, default MiniLM),
    ``answer_prior`` (the shipped development-house prior, :mod:`obsgraph.reasoning.priors`: what
    a blind offline answer says), ``ledger`` (a fresh :class:`Accounting`), and ``model``,
    ``base_url`` and ``deadline_s`` where they are given (not None). A reasoner whose factory
    names ``visual_answerer`` is made for each answerer the factory is called with (the offline
    one); any other once. The description is the reasoner's name, for ``openai``
    :func:`backend_identity`.

    Raises:
        ConfigError: an unknown name, or settings the reasoner refuses.
        BackendUnavailable: the reasoner's extra is not installed.
    """
    ledger = Accounting() if REASONERS.takes(reasoner, "ledger") else None
    offered = {"ledger": ledger, "model": model, "base_url": base_url, "deadline_s": deadline_s}
    settings = REASONERS.named_in(reasoner, {key: value for key, value in offered.items() if value is not None})
    if REASONERS.takes(reasoner, "text_embedder"):
        settings["text_embedder"] = TEXT_EMBEDDERS.create(text_embedder)
    if REASONERS.takes(reasoner, "answer_prior"):
        settings["answer_prior"] = load_answer_prior()
    if REASONERS.takes(reasoner, "visual_answerer"):

        def per_answerer(answerer: VisualAnswerer) -> Reasoner:
            made: Reasoner = REASONERS.create(reasoner, visual_answerer=answerer, **settings)
            return made

        return per_answerer, ledger, reasoner
    shared = REASONERS.create(reasoner, **settings)
    description = reasoner
    if reasoner == "openai":
        identity: dict[str, Any] = {key: settings[key] for key in ("model", "base_url") if key in settings}
        description = backend_identity(config_from_dict(OpenAIConfig, identity), shared)
    return (lambda _answerer: shared), ledger, description
