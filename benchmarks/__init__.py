"""Throughput, soak and learning benchmarks: `python -m benchmarks.NAME` from the repository root."""
