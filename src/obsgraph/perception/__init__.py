"""Tier 1: perception — detectors, embedders and room classifiers (oracle and learned backends)."""
