"""The one timing helper of the performance suites, and the measurement they report.

Every rate is the median over repetitions of a calibrated run (about ``target_s`` seconds
each, after a warm-up), and every suite reports its speeds next to a peer measured in the
same process, so the ratios transfer across machines.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import gymnasium as gym


@dataclass(frozen=True)
class Measurement:
    """One timed quantity.

    Attributes:
        name: What was measured.
        steps_per_s: Median steps per second over the repetitions.
        spread: (min, max) steps per second over the repetitions.
        note: Extra context (e.g. the ratio to a peer).
    """

    name: str
    steps_per_s: float
    spread: tuple[float, float]
    note: str = ""


def rate(
    step: Callable[[], None], units: int = 1, target_s: float = 0.5, repeats: int = 3
) -> tuple[float, tuple[float, float]]:
    """Median ``units * calls / s`` of ``step`` over ``repeats`` runs, and (min, max).

    Args:
        step: One call advances ``units`` steps (e.g. N robots of a vector env).
        units: Steps per call.
        target_s: Approximate duration of one timed run [s].
        repeats: Timed runs.
    """
    step()  # warm-up (compilation, caches)
    t0, n = time.perf_counter(), 0
    while time.perf_counter() - t0 < 0.1 * target_s or n < 2:
        step()
        n += 1
    calls = max(2, int(target_s / ((time.perf_counter() - t0) / n)))
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            step()
        rates.append(units * calls / (time.perf_counter() - t0))
    return statistics.median(rates), (min(rates), max(rates))


def env_stepper(env_id: str, seed: int, n_actions: int = 4096) -> Callable[[], None]:
    """A closure stepping ``env_id`` with pre-drawn random actions, resetting when done."""
    env = gym.make(env_id)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(n_actions)]
    state = {"k": 0}

    def step() -> None:
        k = state["k"] = (state["k"] + 1) % n_actions
        _, _, terminated, truncated, _ = env.step(actions[k])
        if terminated or truncated:
            env.reset()

    step()
    return step


def format_table(rows: Sequence[Measurement]) -> str:
    """Plain-text table of measurements."""
    width = max([42, *(len(r.name) for r in rows)])
    lines = [f"{'measurement':{width}s} {'steps/s':>12s} {'min..max':>21s}  note"]
    for r in rows:
        spread = f"{r.spread[0]:,.0f}..{r.spread[1]:,.0f}"
        lines.append(f"{r.name:{width}s} {r.steps_per_s:12,.0f} {spread:>21s}  {r.note}")
    return "\n".join(lines)
