"""Tier 4: read-only observers — top-down plots, HTML reports."""
