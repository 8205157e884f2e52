"""Benchmarks of willans_core (and, through ``ui_cases.py``, the dashboard).

Run ``python benchmarks/bench.py --help``.
"""
