"""Tier 3: the task-aware loop (observations in, action out) and its episode trace."""
