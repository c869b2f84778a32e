"""Tier 2: occupancy, frontiers, room exploration, view refinement and exploration options."""
