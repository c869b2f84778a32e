"""Tier 4: benchmark tasks, metrics, the resumable runner and reports."""
