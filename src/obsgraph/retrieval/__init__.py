"""Tier 2: hierarchical coarse-to-fine retrieval over the scene graph."""
