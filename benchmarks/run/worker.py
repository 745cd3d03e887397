"""What a worker does with a job: build the env and the agent, roll out, write the series.

The same function runs in this process (``--workers 1``) and in worker processes; it only
reads its arguments and writes the job's series files, and returns the records for the
driver to append (the driver alone writes ``episodes.jsonl``).
"""

from __future__ import annotations

import time
from pathlib import Path

from agents.base import AgentContext
from benchmarks.episode import BatchDriver, EpisodeResult, rollout, rollout_batch
from benchmarks.registry import get_spec
from benchmarks.results import EpisodeRecord, RunDir, code_version
from benchmarks.run.plan import Group, Job, Task, cell_definition


def _record(
    key: tuple[str, str, int], result: EpisodeResult, wall_s: float, cell: str, code: str | None
) -> EpisodeRecord:
    agent, scenario, seed = key
    return EpisodeRecord(agent, scenario, seed, result.metrics(), wall_s, result.steps, cell,
                         code or code_version())  # fmt: skip


def run_task(task: Task, run_dir: Path | None = None, code: str | None = None) -> EpisodeRecord:
    """Run one episode; write its series (if ``run_dir``); return its record.

    ``code`` is the driver's :func:`~benchmarks.provenance.code_version` (default: this
    process's), so all records of a run name the code the driver checked.
    """
    t0 = time.perf_counter()
    spec = get_spec(task.agent)
    env = task.scenario.make_env(task.seed, max_episode_steps=task.steps)
    agent = spec.factory(AgentContext.from_env(env), task.scenario)
    result = rollout(agent, env, task.seed, task.steps, traced=spec.traced,
                     change_times_s=task.scenario.change_times_s)  # fmt: skip
    env.close()
    if run_dir is not None:
        RunDir(run_dir).write_series(task.key, result.series())
    cell = cell_definition(task.agent, task.scenario, task.steps)
    return _record(task.key, result, time.perf_counter() - t0, cell, code)


def run_group(
    group: Group, run_dir: Path | None = None, code: str | None = None
) -> list[EpisodeRecord]:
    """Run a group's episodes as the robots of one vector env; write their series.

    Returns:
        One record per seed, in seed order, equal to :func:`run_task`'s (but for
        ``wall_time_s``: the group's wall time divided by its number of robots).
    """
    from annav_gym.vector import TrackingVectorEnv

    t0 = time.perf_counter()
    spec, scenario, n = get_spec(group.agent), group.scenario, len(group.seeds)
    kwargs = scenario.env_kwargs(group.seeds[0])
    kwargs.pop("max_episode_steps")
    venv = TrackingVectorEnv(num_envs=n, max_episode_steps=group.steps, **kwargs)
    ctx = AgentContext.from_env(venv)
    driver = BatchDriver(lambda: spec.factory(ctx, scenario), n, spec.batch_exact, spec.traced)
    results = rollout_batch(driver, venv, group.seeds, group.steps,
                            change_times_s=scenario.change_times_s)  # fmt: skip
    venv.close()
    wall = (time.perf_counter() - t0) / n
    cell = cell_definition(group.agent, scenario, group.steps)
    records = []
    for key, result in zip(group.keys, results, strict=True):
        if run_dir is not None:
            RunDir(run_dir).write_series(key, result.series())
        records.append(_record(key, result, wall, cell, code))
    return records


def run_job(job: Job, run_dir: Path | None = None, code: str | None = None) -> list[EpisodeRecord]:
    """Run one job (an episode or a group of them); return its records."""
    if isinstance(job, Task):
        return [run_task(job, run_dir, code)]
    return run_group(job, run_dir, code)
