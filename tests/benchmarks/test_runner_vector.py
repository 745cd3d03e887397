"""Vectorised runner: the same records and series as one episode per task, bitwise."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from annav_gym.envs import TrackingConfig
from annav_gym.perturbations import Perturbations, Push
from benchmarks import cli, scenarios
from benchmarks.registry import AGENTS as REGISTRY
from benchmarks.results import EPISODES_FILE, MANIFEST_FILE, RunDir
from benchmarks.run import plan as runner_vector
from benchmarks.run import runner
from benchmarks.run.plan import Group, Task
from benchmarks.run.worker import run_group, run_task
from benchmarks.scenarios import Scenario

AGENTS = ["paper", "pid", "ideal"] + [a for a in ("ppo", "residual") if REGISTRY[a].default]
SCENARIOS = ["nominal-figure-eight", "sensor-noise", "push", "payload-jump",
             "nominal-random-spline"]  # fmt: skip
SEEDS = [0, 1, 2]
STEPS = 200
LOSING = Scenario(
    "test-losing",
    "shoved hard from a far start: some seeds are lost, at different steps",
    env=TrackingConfig(
        trajectory="figure_eight",
        initial_offset=(0.6, 0.0, 0.0),
        initial_offset_jitter=(0.3, 0.3, 0.5),
        perturbations=Perturbations(pushes=(Push(0.4, 0.4, 110.0),)),
    ),
)


def records(run_dir: Path) -> dict:
    out = {}
    for line in (run_dir / EPISODES_FILE).read_text().splitlines():
        r = json.loads(line)
        out[(r["agent"], r["scenario"], r["seed"])] = (r["metrics"], r["steps"])
    return out


def series(run_dir: Path, key: tuple) -> dict:
    with np.load(RunDir(run_dir).series_path(*key)) as f:
        return {k: f[k] for k in f.files}


def run(out: Path, vectorized: bool, workers: int = 1) -> int:
    chosen = [scenarios.get(n) for n in SCENARIOS]
    return runner.run_benchmark(AGENTS, chosen, SEEDS, out, workers=workers, steps=STEPS,
                                progress=False, vectorized=vectorized)  # fmt: skip


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> tuple[Path, Path]:
    per_episode, vectorized = tmp_path_factory.mktemp("episodes"), tmp_path_factory.mktemp("vec")
    assert run(per_episode, vectorized=False) == len(AGENTS) * len(SCENARIOS) * len(SEEDS)
    assert run(vectorized, vectorized=True, workers=2) == len(records(per_episode))
    return per_episode, vectorized


def test_vectorized_records_and_series_equal_the_per_episode_ones(runs):
    per_episode, vectorized = runs
    expected, got = records(per_episode), records(vectorized)
    assert got == expected  # metrics dicts and step counts, exactly
    for key in expected:
        a, b = series(per_episode, key), series(vectorized, key)
        assert a.keys() == b.keys()
        for name in a:
            np.testing.assert_array_equal(a[name], b[name], err_msg=f"{key} {name}")


def test_a_group_with_some_seeds_done_runs_only_the_missing_ones(runs, tmp_path):
    per_episode, vectorized = runs
    out = tmp_path / "resumed"
    out.mkdir()
    manifest = MANIFEST_FILE
    (out / manifest).write_text((vectorized / manifest).read_text())
    shutil.copytree(vectorized / "series", out / "series")  # a run directory, less 4 records
    drop = {("paper", "push", 1), ("pid", "sensor-noise", 0), ("pid", "sensor-noise", 2),
            ("ideal", "nominal-random-spline", 2)}  # fmt: skip
    kept = [
        line
        for line in (vectorized / EPISODES_FILE).read_text().splitlines()
        if tuple(json.loads(line)[k] for k in ("agent", "scenario", "seed")) not in drop
    ]
    (out / EPISODES_FILE).write_text("\n".join(kept) + "\n")  # fmt: skip
    assert run(out, vectorized=True) == len(drop)
    assert records(out) == records(per_episode)
    lines = (out / EPISODES_FILE).read_text().splitlines()
    assert len(lines) == len(records(per_episode))  # nothing run twice
    for key in drop:
        assert RunDir(out).series_path(*key).exists()


def test_plan_groups_seeds_and_falls_back_where_env_arguments_differ():
    tasks = [Task(a, scenarios.get(s), k, STEPS) for s in ("push", "nominal-random-spline")
             for a in ("pid", "paper") for k in (2, 0)]  # fmt: skip
    jobs = runner_vector.plan(tasks)
    assert jobs[:2] == [Group("pid", scenarios.get("push"), (2, 0), STEPS),
                        Group("paper", scenarios.get("push"), (2, 0), STEPS)]  # fmt: skip
    assert jobs[2:] == tasks[4:]  # one trajectory per seed: one episode per task
    assert runner_vector.shares_env(scenarios.get("nominal-random-spline"), [5])


def test_robots_lost_early_stop_being_recorded():
    seeds = (5, 0, 1, 2)  # any order: robot i runs seeds[i]
    for agent in AGENTS:
        got = run_group(Group(agent, LOSING, seeds, STEPS))
        expected = [run_task(Task(agent, LOSING, k, STEPS)) for k in seeds]
        assert [r.seed for r in got] == list(seeds)
        assert [(r.metrics, r.steps) for r in got] == [(r.metrics, r.steps) for r in expected]
        lengths = [r.steps for r in got]
        assert min(lengths) < max(lengths) == STEPS and len(set(lengths)) > 2
        assert {r.metrics["success"] for r in got} == {0.0, 1.0}


def test_cli_flag(tmp_path, capsys):
    args = ["run", "--agents", "pid", "--scenarios", "nominal-line", "--seeds", "0-1",
            "--quick", "--workers", "1", "--no-plots", "--no-progress"]  # fmt: skip
    assert cli.main([*args, "--vectorized", "--out", str(tmp_path / "v")]) == 0
    assert cli.main([*args, "--out", str(tmp_path / "e")]) == 0
    assert records(tmp_path / "v") == records(tmp_path / "e")
    assert not cli.build_parser().parse_args(["run"]).vectorized
