"""Tier 5: the command line, the composition root that builds objects from configuration."""
