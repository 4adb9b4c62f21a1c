"""Benchmarks: run with `python -m pytest bench -o python_files='bench_*.py'` (see README).

Ratios measured within one run are what the assertions check; absolute times on a shared
2-core machine are reported, never asserted.
"""
