"""Sweeps: value ranges, launchers, the task that runs jobs, and the aggregated tables."""
