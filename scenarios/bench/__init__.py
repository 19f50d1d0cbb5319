"""The benchmark: ratios of runs taken side by side in turns (``python -m scenarios.bench.benchmark``)."""
