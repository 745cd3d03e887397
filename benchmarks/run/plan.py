"""What a benchmark run has to do: episodes (:class:`Task`) and vectorised groups of them.

``annav-bench run`` plans the missing (agent, scenario, seed) cells of its grid as
:class:`Task` s. With ``--vectorized`` the seeds of one (agent, scenario) become one
:class:`Group`: the robots of one :class:`~annav_gym.vector.TrackingVectorEnv`, robot ``i``
reset with seed ``seeds[i]`` (:func:`benchmarks.episode.rollout_batch`), with the records
of the per-episode path. The vector env has one set of env arguments for all robots, so a
scenario whose :meth:`~benchmarks.scenarios.Scenario.env_kwargs` differ between the seeds
(seed policy ``"trajectory"``: one reference per seed) keeps one :class:`Task` per episode.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from benchmarks.registry import get_spec
from benchmarks.results import cell_hash
from benchmarks.scenarios import Scenario

MAX_EPISODES = 1_000_000
"""Largest grid one run plans (agents x scenarios x seeds)."""


@dataclass(frozen=True)
class Task:
    """One episode to run."""

    agent: str
    scenario: Scenario
    seed: int
    steps: int

    @property
    def key(self) -> tuple[str, str, int]:
        """(agent, scenario name, seed)."""
        return self.agent, self.scenario.name, self.seed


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


Job = Task | Group


def cell_definition(agent: str, scenario: Scenario, steps: int) -> str:
    """The :func:`~benchmarks.results.cell_hash` of an (agent, scenario, steps) cell."""
    return cell_hash(
        {"agent": get_spec(agent).identity(), "scenario": scenario.describe(), "steps": steps}
    )


def check_grid(agents: Sequence[str], scenarios: Sequence[Scenario], seeds: Sequence[int]) -> None:
    """Refuse an empty or absurdly large grid, or unknown agents (``ValueError``)."""
    for what, items in (("agents", agents), ("scenarios", scenarios), ("seeds", seeds)):
        if not items:
            raise ValueError(f"{what} must not be empty")
    for name in agents:
        spec = get_spec(name)
        wrong = [s for s in scenarios if s.task != spec.task]
        if wrong:
            raise ValueError(
                f"agent {name!r} solves {spec.task} problems; scenarios "
                f"{[s.name for s in wrong]} are {wrong[0].task} scenarios (choose agents of "
                "their task: annav-bench list)"
            )
    size = len(agents) * len(scenarios) * len(seeds)
    if size > MAX_EPISODES:
        raise ValueError(
            f"the grid has {len(agents)} agents x {len(scenarios)} scenarios x {len(seeds)} "
            f"seeds = {size:,} episodes; at most {MAX_EPISODES:,} per run"
        )


def shares_env(scenario: Scenario, seeds: Sequence[int]) -> bool:
    """Whether every seed of ``scenario`` has the same env arguments (one vector env fits)."""
    first = scenario.env_kwargs(seeds[0])
    return all(scenario.env_kwargs(s) == first for s in seeds[1:])


def plan(tasks: Sequence[Task]) -> list[Job]:
    """Gather ``tasks`` into one :class:`Group` per (agent, scenario, steps) where possible.

    Groups keep the order of their first task; a scenario whose env arguments differ
    between the seeds keeps its tasks (run one episode each).
    """
    by_key: dict[tuple[str, str, int], list[Task]] = {}
    for task in tasks:
        by_key.setdefault((task.agent, task.scenario.name, task.steps), []).append(task)
    jobs: list[Job] = []
    for (agent, _, steps), members in by_key.items():
        scenario, seeds = members[0].scenario, [t.seed for t in members]
        if scenario.task == "tracking" and shares_env(scenario, seeds):  # nav: one by one
            jobs.append(Group(agent, scenario, tuple(seeds), steps))
        else:
            jobs.extend(members)
    return jobs
