"""Tier 1: reasoning — LLM clients, prompts, reply parsing, cache, replay, offline reasoner."""
