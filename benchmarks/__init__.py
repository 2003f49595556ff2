"""Benchmarks of exoped, run from the checkout: ``python -m benchmarks.batch`` (the batched
envs against the alternatives) and ``python -m benchmarks.strides`` (the stride interface
against the tick interface); both use ``benchmarks.harness``."""
