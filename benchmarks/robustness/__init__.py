"""Robustness analyses (``annav-bench robustness``): breaking points per agent and axis.

Per agent and perturbation axis, the largest magnitude survived, found per seed by
bracketing and bisection.

:mod:`~benchmarks.robustness.axes` (magnitude -> environment),
:mod:`~benchmarks.robustness.search` (the per-seed search),
:mod:`~benchmarks.robustness.sweep` (the resumable parallel sweep on the run directory),
:mod:`~benchmarks.robustness.report` (margin table and curves).
"""
