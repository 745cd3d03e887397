"""The MPC's solve times on real episodes: median, p95 and worst case per scenario.

Every control step of :class:`agents.mpc.MPCAgent` is one NLP solve; the agent keeps
each solve's wall time. This runs one episode per scenario through
:func:`benchmarks.episode.rollout` and prints the table, with the machine's load average
(the numbers depend on what else runs: the control period is 20 ms). Run
``python -m benchmarks.perf.mpc --suite v2 --split test --steps 500``.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence

import numpy as np

from agents.base import AgentContext
from benchmarks.episode import rollout
from benchmarks.registry import make_agent
from benchmarks.scenarios import Scenario, select


def solve_times(
    scenario: Scenario, seed: int, steps: int, agent: str = "mpc"
) -> tuple[np.ndarray, int]:
    """Solve times [s] of one episode of ``agent`` and its solver failures."""
    env = scenario.make_env(seed)
    try:
        mpc = make_agent(agent, AgentContext.from_env(env), scenario)
        rollout(mpc, env, seed, min(steps, scenario.steps), change_times_s=scenario.change_times_s)
        return np.asarray(mpc.solve_times_s), int(mpc.solver_failures.sum())  # type: ignore[attr-defined]
    finally:
        env.close()


def main(argv: Sequence[str] | None = None) -> int:
    """Print the solve-time table (ms) of the MPC over the chosen scenarios."""
    p = argparse.ArgumentParser(prog="python -m benchmarks.perf.mpc", description=__doc__)
    p.add_argument("--agent", default="mpc", help="mpc or mpc-tuned")
    p.add_argument("--suite", default="v2")
    p.add_argument("--split", default="test")
    p.add_argument("--scenarios", nargs="*", default=[])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--steps", type=int, default=500)
    args = p.parse_args(argv)
    split = None if args.scenarios else args.split
    chosen = select(args.scenarios, (), suite=args.suite, split=split)
    print(f"load average before: {os.getloadavg()[0]:.1f} (2 cores)")
    print("| scenario | solves | median ms | p95 ms | max ms | failures |")
    print("|---|---|---|---|---|---|")
    every = []
    for scenario in chosen:
        times, failures = solve_times(scenario, args.seed, args.steps, args.agent)
        every.append(times)
        ms = 1e3 * times
        print(f"| {scenario.name} | {len(ms)} | {np.median(ms):.1f} | "
              f"{np.percentile(ms, 95):.1f} | {ms.max():.1f} | {failures} |")  # fmt: skip
    ms = 1e3 * np.concatenate(every)
    print(f"| **all** | {len(ms)} | {np.median(ms):.1f} | {np.percentile(ms, 95):.1f} | "
          f"{ms.max():.1f} | |")  # fmt: skip
    print(f"load average after: {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
