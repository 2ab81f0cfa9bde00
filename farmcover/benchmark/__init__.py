"""Benchmarks behind ``farmcover benchmark``: timings reported as medians of repeats, never tests.

Subcommands: ``env`` (:mod:`farmcover.benchmark.env`), ``planners`` (:mod:`farmcover.benchmark.planners`);
more live beside them (e.g. :mod:`farmcover.benchmark.shadows`).
"""
