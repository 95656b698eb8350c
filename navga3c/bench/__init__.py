"""Benchmarks behind ``navga3c bench``: each prints a table and can write its results as JSON."""
