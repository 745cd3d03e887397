"""Seeded statistics of the benchmark tables: interquartile mean and bootstrap CIs.

Small numpy code instead of rliable (which pulls pandas < 3 and ignores its random_state).
"""

from __future__ import annotations

import zlib
from collections.abc import Callable
from typing import Any

import numpy as np


def iqm(x: np.ndarray) -> float:
    """Interquartile mean: the mean of the middle 50% (``scipy.stats.trim_mean(x, 0.25)``).

    ``k = floor(n / 4)`` values are cut from each end of the sorted data, as trim_mean and
    rliable do; when ``n`` is not a multiple of 4 slightly more than half is kept (n = 5: the
    middle 3; n = 6, 7: the middle 4, 5) and n < 4 gives the plain mean.

    Raises:
        ValueError: ``x`` is empty.
    """
    a = np.sort(np.asarray(x, dtype=np.float64).ravel())
    if a.size == 0:
        raise ValueError("iqm of an empty array")
    k = a.size // 4
    return float(np.mean(a[k : a.size - k]))


def bootstrap_ci(x: np.ndarray, rng: np.random.Generator, n_boot: int = 2000,
                 level: float = 0.95, stat: Callable[..., Any] = np.mean,
                 ) -> tuple[float, float]:  # fmt: skip
    """Percentile-bootstrap confidence interval of ``stat(x)``.

    Args:
        x: Sample (1-D).
        rng: Generator of the resamples.
        n_boot: Bootstrap resamples.
        level: Confidence level in (0, 1).
        stat: Statistic; ``np.mean``/``np.median`` are vectorised, others called per resample.

    Returns:
        ``(low, high)``; ``(x[0], x[0])`` for a single value.
    """
    a = np.asarray(x, dtype=np.float64).ravel()
    if a.size == 0:
        raise ValueError("bootstrap_ci of an empty array")
    if not 0.0 < level < 1.0 or n_boot < 1:
        raise ValueError(f"need 0 < level < 1 and n_boot >= 1, got {level!r}, {n_boot!r}")
    if a.size == 1:
        return float(a[0]), float(a[0])
    samples = a[rng.integers(0, a.size, size=(n_boot, a.size))]
    if stat is np.mean or stat is np.median:
        stats = np.asarray(stat(samples, axis=1), dtype=np.float64)
    else:
        stats = np.array([float(stat(s)) for s in samples])
    alpha = 100.0 * (1.0 - level) / 2.0
    low, high = np.percentile(stats, [alpha, 100.0 - alpha])
    return float(low), float(high)


def cell_rng(seed: int, agent: str, scenario: str, metric: str) -> np.random.Generator:
    """The bootstrap generator of one table cell: seeded from the report seed and the names."""
    parts = [zlib.crc32(s.encode()) for s in (agent, scenario, metric)]
    return np.random.default_rng([seed, *parts])
