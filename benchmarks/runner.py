"""The benchmark runner: agents x scenarios x seeds, in parallel, resumable.

Each episode runs in a worker process and returns its metrics; the main process appends
one JSON line per finished episode to ``<run_dir>/episodes.jsonl`` (flushed and fsynced)
right away, after the worker has written the episode's time series to
``<run_dir>/series/<agent>/<scenario>/seed<k>.npz``. A killed run loses at most the
episodes in flight: rerunning the same command reads ``episodes.jsonl``, skips what is
done and appends the rest (a line cut by the kill is ignored; readers keep one record
per key). ``manifest.json`` records the configuration, versions and commit; a rerun with
a different configuration into the same directory is refused.

With ``vectorized=True`` (``annav-bench run --vectorized``) the missing seeds of each
(agent, scenario) run together as the robots of one vector env
(:mod:`benchmarks.runner_vector`), with the same records and series; the mode is not part
of the configuration, so either mode resumes a run of the other.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import platform
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from agents.base import AgentContext
from annav_gym.metrics import EpisodeRecorder
from benchmarks.agents import make_agent
from benchmarks.results import EPISODES_FILE, MANIFEST_FILE
from benchmarks.scenarios import Scenario

if TYPE_CHECKING:
    from benchmarks.runner_vector import Group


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


def series_path(run_dir: Path, agent: str, scenario: str, seed: int) -> Path:
    """Where the time series of one episode lives."""
    return run_dir / "series" / agent / scenario / f"seed{seed}.npz"


def run_episode(task: Task, run_dir: Path | None = None) -> dict[str, Any]:
    """Run one episode; write its series (if ``run_dir``); return its JSON record."""
    t0 = time.perf_counter()
    env = task.scenario.make_env(task.seed, max_episode_steps=task.steps)
    base: Any = env.unwrapped
    agent = make_agent(task.agent, AgentContext.from_env(env), task.scenario)
    tracing = hasattr(agent, "record_trace")
    if tracing:
        agent.record_trace = True  # type: ignore[attr-defined]
    rec = EpisodeRecorder(base.control_dt, base.v_max, task.scenario.change_times_s)
    obs, info = env.reset(seed=task.seed)
    rec.add(info)
    start = np.array([True])
    for _ in range(task.steps):
        action, _ = agent.predict(obs, episode_start=start, deterministic=True)
        start[0] = False
        if tracing:
            t = agent.trace[-1]  # type: ignore[attr-defined]
            rec.add_agent(eta_c=t["eta_c"][0], u_fb=t.get("u_fb", [None])[0], u=t["u"][0])
        obs, _, terminated, truncated, info = env.step(action)
        rec.add(info, terminated=terminated)
        if terminated or truncated:
            break
    metrics = rec.metrics()
    if run_dir is not None:
        _write_series(series_path(run_dir, *task.key), rec, base.control_dt)
    env.close()
    return {"agent": task.agent, "scenario": task.scenario.name, "seed": task.seed,
            "metrics": metrics, "wall_time_s": time.perf_counter() - t0,
            "steps": len(rec.rows["pose"]) - 1}  # fmt: skip


def _write_series(path: Path, rec: EpisodeRecorder, dt: float) -> None:
    a = rec.arrays()
    e = a["e_p"]
    series = {
        "t_s": np.arange(len(e)) * dt,
        "pose": a["pose"], "reference_pose": a["reference_pose"],
        "pos_err_m": np.hypot(e[:, 0], e[:, 1]), "heading_err_rad": e[:, 2],
        "applied_voltage_v": a["applied_voltage_v"], "eta": a["eta"], "eta_r": a["eta_r"],
    }  # fmt: skip
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    arrays: dict[str, Any] = {k: np.asarray(v, dtype=np.float32) for k, v in series.items()}
    np.savez_compressed(tmp, **arrays)
    os.replace(tmp, path)


def _worker(job: Task | Group, run_dir: Path) -> list[dict[str, Any]]:
    """Run one job (an episode or a group of them); return its records."""
    if isinstance(job, Task):
        return [run_episode(job, run_dir)]
    from benchmarks.runner_vector import run_group

    return run_group(job, run_dir)


def read_done(run_dir: Path) -> set[tuple[str, str, int]]:
    """Keys of the episodes already recorded (lines that do not parse are ignored)."""
    path = run_dir / EPISODES_FILE
    done: set[tuple[str, str, int]] = set()
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                r = json.loads(line)
                done.add((r["agent"], r["scenario"], int(r["seed"])))
            except (json.JSONDecodeError, KeyError, TypeError, ValueError):
                continue
    return done


def _git_commit() -> str | None:
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain"],
            capture_output=True,
            text=True,
            timeout=5,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return out + ("-dirty" if dirty else "")


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for lib in ("annav-gym", "numpy", "gymnasium", "pymunk", "numba", "torch",
                "stable-baselines3"):  # fmt: skip
        try:
            out[lib] = metadata.version(lib)
        except metadata.PackageNotFoundError:
            out[lib] = "not installed"
    return out


def _config(
    agents: Sequence[str], scenarios: Sequence[Scenario], seeds: Sequence[int], steps: int | None
) -> dict[str, Any]:
    return {
        "agents": list(agents),
        "scenarios": [s.name for s in scenarios],
        "seeds": [int(s) for s in seeds],
        "steps_override": steps,
        "scenario_definitions": {s.name: _jsonable(s.describe()) for s in scenarios},
    }


def _jsonable(obj: Any) -> Any:
    return json.loads(json.dumps(obj, default=repr))


def prepare_run_dir(run_dir: Path, config: dict[str, Any]) -> None:
    """Create ``run_dir`` with its manifest, or check that it holds the same configuration."""
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / MANIFEST_FILE
    if path.exists():
        old = json.loads(path.read_text())
        if old.get("config") != config:
            raise ValueError(
                f"{run_dir} holds a run with a different configuration; choose another "
                "--out directory or pass --fresh to start over"
            )
        return
    manifest = {"created": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "git_commit": _git_commit(),
                "versions": _versions(), "platform": platform.platform(),
                "cpu_count": os.cpu_count(), "config": config}  # fmt: skip
    path.write_text(json.dumps(manifest, indent=2, sort_keys=True))


def _end_cut_line(path: Path) -> None:
    """Terminate a line cut by a kill, so the next record starts on a line of its own."""
    if path.exists() and path.stat().st_size:
        with open(path, "rb+") as f:
            f.seek(-1, os.SEEK_END)
            if f.read(1) != b"\n":
                f.write(b"\n")


def _append(run_dir: Path, record: dict[str, Any]) -> None:
    with open(run_dir / EPISODES_FILE, "a") as f:
        f.write(json.dumps(record, sort_keys=True) + "\n")
        f.flush()
        os.fsync(f.fileno())


def run_benchmark(
    agents: Sequence[str],
    scenarios: Sequence[Scenario],
    seeds: Sequence[int],
    run_dir: Path,
    workers: int | None = None,
    steps: int | None = None,
    progress: bool = True,
    vectorized: bool = False,
) -> int:
    """Run every (agent, scenario, seed) not yet in ``run_dir``; return how many ran.

    Args:
        agents: Agent names (:data:`benchmarks.agents.AGENTS`).
        scenarios: Scenarios.
        seeds: Episode seeds.
        run_dir: Output directory (created; resumed if it exists).
        workers: Worker processes (default: all cores; 1 runs in this process).
        steps: Override every scenario's episode length (``--quick``).
        progress: Show a progress bar on stderr.
        vectorized: Run the seeds of each (agent, scenario) as the robots of one vector
            env (:mod:`benchmarks.runner_vector`); same records. Workers then take whole
            groups, and a kill loses the groups in flight.
    """
    from benchmarks.agents import AGENTS

    agents = list(dict.fromkeys(agents))  # a repeated name runs once
    scenarios = list({s.name: s for s in scenarios}.values())
    seeds = list(dict.fromkeys(int(k) for k in seeds))
    if workers is not None and workers < 1:
        raise ValueError(f"workers must be >= 1 (or None for all cores), got {workers!r}")
    unknown = [a for a in agents if a not in AGENTS]
    if unknown:
        raise ValueError(f"unknown agent(s) {unknown}; valid: {', '.join(AGENTS)}")
    if not seeds:
        raise ValueError("seeds must not be empty")
    prepare_run_dir(run_dir, _config(agents, scenarios, seeds, steps))
    _end_cut_line(run_dir / EPISODES_FILE)
    done = read_done(run_dir)
    tasks = [Task(a, s, int(k), steps or s.steps) for s in scenarios for a in agents
             for k in seeds if (a, s.name, int(k)) not in done]  # fmt: skip
    total = len(tasks) + len(done)
    jobs: list[Task | Group] = list(tasks)
    if vectorized:
        from benchmarks.runner_vector import plan

        jobs = plan(tasks)
    workers = max(1, workers or os.cpu_count() or 1)
    from tqdm import tqdm

    bar = tqdm(
        total=total,
        initial=total - len(tasks),
        unit="ep",
        disable=not progress,
        file=sys.stderr,
        desc="episodes",
    )
    ran = 0
    try:
        for records in _execute(jobs, run_dir, workers):
            for record in records:
                _append(run_dir, record)
                ran += 1
                bar.update(1)
    finally:
        bar.close()
    return ran


def _execute(
    jobs: list[Task | Group], run_dir: Path, workers: int
) -> Iterator[list[dict[str, Any]]]:
    """Yield the records of each job as it completes."""
    if workers == 1 or len(jobs) <= 1:
        for job in jobs:
            yield _worker(job, run_dir)
        return
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        pending: set[Future[list[dict[str, Any]]]] = set()
        queue = list(reversed(jobs))
        try:
            while queue or pending:
                while queue and len(pending) < 2 * workers:  # keep the pool busy, bounded
                    pending.add(pool.submit(_worker, queue.pop(), run_dir))
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    yield future.result()
        except BaseException:
            for future in pending:
                future.cancel()
            pool.shutdown(wait=False, cancel_futures=True)
            raise
