"""Tier 1: environments — the embedded simulator, recorded episodes, and adapters."""

from obsgraph.envs.base import Environment, StepResult

__all__ = ["Environment", "StepResult"]
