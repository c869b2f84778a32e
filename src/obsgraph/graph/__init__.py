"""Tier 1: the observation-centric scene graph (object, view and room layers)."""
