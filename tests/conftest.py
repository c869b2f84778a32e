"""Shared test configuration: this folder is on the import path, so test modules can share
helpers such as :mod:`rigid_cases`."""
