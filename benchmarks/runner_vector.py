"""Vectorised execution of the benchmark: all seeds of one (agent, scenario) in one env.

``annav-bench run --vectorized`` plans the missing episodes as :class:`Group` s: the seeds
of one (agent, scenario) become the robots of one
:class:`~annav_gym.vector.TrackingVectorEnv`. Robot ``i`` is reset with seed ``seeds[i]``
and reproduces the single env of that seed bitwise. The agents of
:data:`BATCH_EXACT_AGENTS` drive all robots as one batched agent (per-robot state, and
numerics that do not depend on the batch size); any other agent runs as one instance per
robot on that robot's observation row, exactly as in the per-episode path. So every
episode's record and series are exactly those of :func:`benchmarks.runner.run_episode`;
only ``wall_time_s`` differs (the group's wall time divided by its number of robots).

The vector env has one set of env arguments for all robots, so a scenario whose
:meth:`~benchmarks.scenarios.Scenario.env_kwargs` differ between the seeds (seed policy
``"trajectory"``: one reference per seed) falls back to one :class:`~benchmarks.runner.Task`
per episode.

Episodes end at different steps (a robot may be lost early). A robot is recorded up to its
first termination or truncation only; the vector env then resets it (``NEXT_STEP``
autoreset) and it keeps stepping, unrecorded (per-robot agents are no longer called for
it), until every robot has finished. Agent state is per robot, so what happens to a
finished robot cannot change the other robots' actions.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.base import AgentContext
from annav_gym.metrics import EpisodeRecorder
from benchmarks.agents import make_agent
from benchmarks.runner import Task, _write_series, series_path
from benchmarks.scenarios import Scenario

BATCH_EXACT_AGENTS: frozenset[str] = frozenset({"pid", "ideal"})
"""Agents whose batched ``predict`` is bitwise the single-robot one (elementwise numerics).

Any other agent is driven as one instance per robot on ``(obs_dim,)`` rows, exactly as
:func:`benchmarks.runner.run_episode` drives it. ``paper`` is not batch-exact: its
network's ``np.einsum`` contractions sum in another order for one robot (a contiguous,
vectorised inner loop) than for several, which moves results by about one ulp.
"""


_TRACE_KEYS = ("eta_c", "u_fb", "u")
"""What :meth:`EpisodeRecorder.add_agent` reads from an agent's trace."""


@dataclass(frozen=True)
class Group:
    """The episodes of one (agent, scenario), run as the robots of one vector env."""

    agent: str
    scenario: Scenario
    seeds: tuple[int, ...]
    steps: int

    @property
    def keys(self) -> list[tuple[str, str, int]]:
        """(agent, scenario name, seed) of every episode, in robot order."""
        return [(self.agent, self.scenario.name, s) for s in self.seeds]


def shares_env(scenario: Scenario, seeds: Sequence[int]) -> bool:
    """Whether every seed of ``scenario`` has the same env arguments (one vector env fits)."""
    first = scenario.env_kwargs(seeds[0])
    return all(scenario.env_kwargs(s) == first for s in seeds[1:])


def plan(tasks: Sequence[Task]) -> list[Task | Group]:
    """Gather ``tasks`` into one :class:`Group` per (agent, scenario, steps) where possible.

    Groups keep the order of their first task; a scenario whose env arguments differ
    between the seeds keeps its tasks (run one episode each).
    """
    by_key: dict[tuple[str, str, int], list[Task]] = {}
    for task in tasks:
        by_key.setdefault((task.agent, task.scenario.name, task.steps), []).append(task)
    jobs: list[Task | Group] = []
    for (agent, _, steps), members in by_key.items():
        scenario, seeds = members[0].scenario, [t.seed for t in members]
        if shares_env(scenario, seeds):
            jobs.append(Group(agent, scenario, tuple(seeds), steps))
        else:
            jobs.extend(members)
    return jobs


def _row(info: dict[str, Any], i: int) -> dict[str, Any]:
    """Robot ``i``'s view of a vector-env ``info`` (nested dicts too)."""
    return {k: _row(v, i) if isinstance(v, dict) else v[i] for k, v in info.items()}


class _Controller:
    """The agent(s) of a group: one batched agent, or one agent per robot.

    Args:
        name: Agent name.
        ctx: Context of the vector env.
        scenario: The group's scenario.
        n: Number of robots.
    """

    def __init__(self, name: str, ctx: AgentContext, scenario: Scenario, n: int) -> None:
        self.batched = name in BATCH_EXACT_AGENTS
        self.agents: list[Any] = [make_agent(name, ctx, scenario)
                                  for _ in range(1 if self.batched else n)]  # fmt: skip
        self.tracing = hasattr(self.agents[0], "record_trace")
        for agent in self.agents if self.tracing else ():
            agent.record_trace = True
        self.n = n

    def act(
        self, obs: np.ndarray, start: np.ndarray, active: np.ndarray
    ) -> tuple[np.ndarray, list[dict[str, Any]]]:
        """(N, 2) actions and, per robot in ``active``, the agent's trace row (if tracing).

        Robots not in ``active`` get zero volts from per-robot agents (their agents are
        not called); a batched agent computes them along with the others.
        """
        rows: list[dict[str, Any]] = []
        if self.batched:
            agent = self.agents[0]
            actions, _ = agent.predict(obs, episode_start=start, deterministic=True)
            if self.tracing:
                t = agent.trace.pop()
                keys = [k for k in _TRACE_KEYS if k in t]
                rows = [{k: t[k][i] for k in keys} for i in np.flatnonzero(active)]
            return actions, rows
        actions = np.zeros((self.n, 2))
        for i in np.flatnonzero(active):
            agent = self.agents[i]
            actions[i], _ = agent.predict(
                obs[i], episode_start=start[i : i + 1], deterministic=True
            )
            if self.tracing:
                t = agent.trace.pop()  # (1, ...) arrays
                rows.append({k: t[k][0] for k in _TRACE_KEYS if k in t})
        return actions, rows


def run_group(group: Group, run_dir: Path | None = None) -> list[dict[str, Any]]:
    """Run a group's episodes together; write their series (if ``run_dir``).

    Args:
        group: The episodes (one robot per seed).
        run_dir: Run directory for the series files (none written if ``None``).

    Returns:
        One JSON record per seed, in seed order, as :func:`benchmarks.runner.run_episode`
        returns them.
    """
    from annav_gym.vector import TrackingVectorEnv

    t0 = time.perf_counter()
    n, scenario = len(group.seeds), group.scenario
    kwargs = scenario.env_kwargs(group.seeds[0])
    kwargs.pop("max_episode_steps")
    env = TrackingVectorEnv(num_envs=n, max_episode_steps=group.steps, **kwargs)
    control = _Controller(group.agent, AgentContext.from_env(env), scenario, n)
    recs = [EpisodeRecorder(env.control_dt, env.v_max, scenario.change_times_s) for _ in range(n)]
    obs, info = env.reset(seed=list(group.seeds))
    for i, rec in enumerate(recs):
        rec.add(_row(info, i))
    active = np.ones(n, dtype=bool)  # still in its first episode
    start = np.ones(n, dtype=bool)  # the first observation starts every episode
    ended = np.zeros(n, dtype=bool)  # ended at the last step: reset (NEXT_STEP) by the next
    for _ in range(group.steps):
        action, trace = control.act(obs, start, active)
        rows = np.flatnonzero(active).tolist()
        if control.tracing:  # agents without a trace (the RL policies) report nothing
            for i, t in zip(rows, trace, strict=True):
                recs[i].add_agent(eta_c=t["eta_c"], u_fb=t.get("u_fb"), u=t["u"])
        obs, _, terminated, truncated, info = env.step(action)
        for i in rows:
            recs[i].add(_row(info, i), terminated=bool(terminated[i]))
        done = terminated | truncated
        active &= ~done
        if not active.any():
            break
        start, ended = ended, done  # the robots this step reset start a new episode
    wall = (time.perf_counter() - t0) / n
    records = []
    for (agent_name, name, seed), rec in zip(group.keys, recs, strict=True):
        metrics = rec.metrics()
        if run_dir is not None:
            _write_series(series_path(run_dir, agent_name, name, seed), rec, env.control_dt)
        records.append({"agent": agent_name, "scenario": name, "seed": seed,
                        "metrics": metrics, "wall_time_s": wall,
                        "steps": len(rec.rows["pose"]) - 1})  # fmt: skip
    env.close()
    return records
