"""The EM-EQA methods as configurations of one code path (DESIGN §1.6, §8).

Every method uses the same reasoner and the same visual answerer; they differ only in the memory
the evidence comes from and in how it is retrieved. The methods are not listed here: they are
the entries of the one method registry, :data:`~obsgraph.agent.loop.AGENT_PRESETS`, that run in
EM-EQA (``"em-eqa"`` in :attr:`~obsgraph.agent.loop.AgentPreset.tasks`); :meth:`MethodConfig.of`
reads a preset's knobs as EM-EQA's evidence strategy. The built-in ones:

==========  ============  ==============================  =============================================
method      memory        evidence strategy               what it stands for
==========  ============  ==============================  =============================================
obsgraph    obsgraph      hierarchical                    ObsGraph: rooms → views → object crops
3dmem       3dmem         threedmem                       3D-Mem: snapshot memory, prefilter, choose
multiframe  (tour frames) frames                          OpenEQA's multi-frame VLM: k uniform frames
blind       (none)        blind                           the question alone
R1          obsgraph      hierarchical, no rooms          ablation: view layer only (no hierarchy)
R2          3dmem         hierarchical                    ablation: 3D-Mem's view selection in ObsGraph
R3          obsgraph      hierarchical, no crops          ablation: no instance layer (no crops)
==========  ============  ==============================  =============================================

``memory`` names the view layer of the scene graph built from the tour (``"obsgraph"``:
co-visibility view layer; ``"3dmem"``: 3D-Mem's snapshots), or None when the method reads no
graph.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal, get_args

from obsgraph.agent.loop import AGENT_PRESETS, MULTIFRAME_FRAMES, AgentPreset, methods_for
from obsgraph.core.checks import is_integer
from obsgraph.core.errors import ConfigError
from obsgraph.retrieval.baselines import ThreeDMemRetrievalConfig
from obsgraph.retrieval.hierarchical import RetrievalConfig

__all__ = [
    "EvidenceStrategy",
    "MemoryKind",
    "MethodConfig",
    "em_eqa_methods",
    "get_method",
    "parse_methods",
]

#: The view layer a method's scene graph is built with.
MemoryKind = Literal["obsgraph", "3dmem"]
#: How a method turns memory into the answering model's evidence.
EvidenceStrategy = Literal["hierarchical", "threedmem", "frames", "blind"]


@dataclass(frozen=True, slots=True)
class MethodConfig:
    """One EM-EQA method.

    Attributes:
        name: the method's name (``obsgraph``, ``3dmem``, ``multiframe``, ``blind``, ``R1``...).
        strategy: how evidence is gathered (:data:`EvidenceStrategy`).
        memory: the scene graph's view layer, or None for methods that read no graph.
        retrieval: settings of the hierarchical retriever (``strategy="hierarchical"``).
        threedmem: settings of 3D-Mem's prefilter (``strategy="threedmem"``).
        n_frames: frames of the tour given to the model (``strategy="frames"``).
        description: one line for tables and the resolved config.
    """

    name: str
    strategy: EvidenceStrategy
    memory: MemoryKind | None = None
    retrieval: RetrievalConfig = field(default_factory=RetrievalConfig)
    threedmem: ThreeDMemRetrievalConfig = field(default_factory=ThreeDMemRetrievalConfig)
    n_frames: int = MULTIFRAME_FRAMES
    description: str = ""

    def __post_init__(self) -> None:
        if self.strategy not in get_args(EvidenceStrategy):
            raise ConfigError(
                f"method {self.name}: strategy must be one of {get_args(EvidenceStrategy)}, got {self.strategy!r}"
            )
        needs_memory = self.strategy in ("hierarchical", "threedmem")
        if needs_memory != (self.memory is not None):
            raise ConfigError(
                f"method {self.name}: strategy {self.strategy!r} "
                f"{'needs' if needs_memory else 'takes no'} memory, got {self.memory!r}"
            )
        if self.memory is not None and self.memory not in get_args(MemoryKind):
            raise ConfigError(f"method {self.name}: memory must be one of {get_args(MemoryKind)}, got {self.memory!r}")
        if not is_integer(self.n_frames) or self.n_frames < 1:
            raise ConfigError(f"method {self.name}: n_frames must be a positive integer, got {self.n_frames!r}")

    @classmethod
    def of(cls, name: str, preset: AgentPreset) -> MethodConfig:
        """The EM-EQA configuration of the registry entry ``name``: graph evidence is
        ``"threedmem"`` with the prefilter retrieval, else ``"hierarchical"`` (with the preset's
        retrieval settings); ``"views"`` memory is the ``obsgraph`` graph, ``"snapshots"`` the
        ``3dmem`` one.

        Raises:
            ConfigError: the preset does not run in EM-EQA.
        """
        if "em-eqa" not in preset.tasks:
            raise ConfigError(f"method {name} does not run in EM-EQA (tasks {preset.tasks})")
        strategy: EvidenceStrategy
        if preset.evidence == "graph":
            strategy = "threedmem" if preset.retrieval == "prefilter" else "hierarchical"
        else:
            strategy = preset.evidence
        memory: MemoryKind | None = {"views": "obsgraph", "snapshots": "3dmem", "none": None}[preset.memory]
        retrieval = RetrievalConfig() if preset.retrieval_config is None else preset.retrieval_config
        return cls(name, strategy, memory, retrieval=retrieval, description=preset.description)


def em_eqa_methods() -> Mapping[str, MethodConfig]:
    """The methods of the EM-EQA comparison, by name, in registry order: every entry of
    :data:`~obsgraph.agent.loop.AGENT_PRESETS` that runs in EM-EQA (registered ones included)."""
    return MappingProxyType({name: MethodConfig.of(name, AGENT_PRESETS[name]) for name in methods_for("em-eqa")})


def get_method(name: str) -> MethodConfig:
    """The EM-EQA method called ``name`` (case-insensitive); raises :class:`ConfigError` when unknown."""
    methods = em_eqa_methods()
    for key, method in methods.items():
        if key.lower() == name.strip().lower():
            return method
    raise ConfigError(f"unknown method {name!r}; known: {', '.join(methods)} (or 'all')")


def parse_methods(text: str) -> tuple[MethodConfig, ...]:
    """Methods from a comma-separated list (``"obsgraph,blind"``) or ``"all"``, without repeats,
    in the order given.

    >>> [m.name for m in parse_methods("blind, 3DMEM")]
    ['blind', '3dmem']

    Raises:
        ConfigError: an unknown name, or an empty list.
    """
    names = [n for n in (part.strip() for part in text.split(",")) if n]
    if not names:
        raise ConfigError("no method given; pass --method NAME[,NAME...] or --method all")
    if any(n.lower() == "all" for n in names):
        return tuple(em_eqa_methods().values())
    methods: list[MethodConfig] = []
    for name in names:
        method = get_method(name)
        if method not in methods:
            methods.append(method)
    return tuple(methods)
