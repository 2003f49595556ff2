"""``exoped-benchmark``: the speed and memory benchmark (``benchmarks.batch``)."""

from benchmarks.batch import main

__all__ = ["main"]
