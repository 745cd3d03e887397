"""The Ray backend on a local Ray instance (2 CPUs): same records as local, faults, resume.

One instance serves the module (it takes seconds to start); the driver-kill test runs
``annav-bench`` in a subprocess that joins it with ``--address``.
"""

import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from benchmarks.cli_options import QUICK_STEPS
from benchmarks.results import EPISODES_FILE
from benchmarks.run import runner
from benchmarks.run.ray_backend import RayBackend
from tests.benchmarks.backend_helpers import (
    AGENTS,
    SCENARIOS,
    SEEDS,
    DyingBackend,
    assert_same_run,
    fail,
    grid,
    square,
)

ray = pytest.importorskip("ray")
pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def cluster():
    """A local Ray instance whose workers import this checkout (and ``tests``)."""
    path = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)
    ray.init(num_cpus=2, include_dashboard=False, logging_level="WARNING",
             runtime_env={"env_vars": {"PYTHONPATH": path}})  # fmt: skip
    yield ray.get_runtime_context().gcs_address
    ray.shutdown()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("reference")
    runner.run_benchmark(run_dir=out, workers=1, **grid())
    return out


def test_ray_records_and_series_equal_the_local_ones(cluster, reference, tmp_path):
    backend = RayBackend()  # Ray is up: it joins, and leaves it running
    ran = runner.run_benchmark(run_dir=tmp_path, backend=backend, **grid())
    backend.close()
    assert ray.is_initialized()
    assert ran == len(AGENTS) * len(SCENARIOS) * len(SEEDS)
    assert_same_run(tmp_path, reference)


def test_vectorized_on_ray_equals_local(cluster, reference, tmp_path):
    runner.run_benchmark(run_dir=tmp_path, backend=RayBackend(), vectorized=True, **grid())
    assert_same_run(tmp_path, reference)


def test_a_killed_ray_worker_is_retried_nothing_lost_or_duplicated(cluster, reference, tmp_path):
    marker = tmp_path / "died"
    out = tmp_path / "run"
    runner.run_benchmark(run_dir=out, backend=DyingBackend(RayBackend(), marker), **grid())
    assert marker.exists()  # a Ray worker process did exit mid-episode
    assert_same_run(out, reference)  # every episode once, same numbers


def test_map_unordered_contract_on_ray(cluster):
    got = dict(RayBackend().map_unordered(square, list(range(7))))
    assert got == {i: i * i for i in range(7)}
    with pytest.raises(ValueError, match="bad item"):
        list(RayBackend().map_unordered(fail, [1]))
    with pytest.raises(ValueError, match="num_cpus=2 sizes a local Ray instance"):
        RayBackend(address="auto", num_cpus=2)


def test_a_killed_driver_resumes_to_the_same_records(cluster, tmp_path):
    from benchmarks import scenarios

    agents, names, seeds = ["pid", "ideal"], ["nominal-circle", "push"], [0, 1, 2]
    expected = tmp_path / "expected"
    runner.run_benchmark(agents, [scenarios.get(n) for n in names], seeds, expected,
                         workers=1, steps=QUICK_STEPS, progress=False)  # fmt: skip
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "benchmarks", "run", "--quick", "--agents", *agents,
           "--scenarios", *names, "--seeds", "0-2", "--out", str(out), "--no-plots",
           "--backend", "ray", "--address", cluster]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)}  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                            start_new_session=True, cwd=ROOT)  # fmt: skip
    seen = b""
    while True:  # read the progress bar until 2 episodes are in, then SIGKILL the driver
        chunk = proc.stderr.read1(256)
        if not chunk:
            break
        seen += chunk
        counts = [int(m) for m in re.findall(rb"\| (\d+)/\d+", seen)]
        if counts and max(counts) >= 2:
            os.killpg(proc.pid, signal.SIGKILL)
            break
    proc.communicate(timeout=120)
    total = len(agents) * len(names) * len(seeds)
    done = len((out / EPISODES_FILE).read_text().splitlines())
    assert 2 <= done < total, seen.decode()[-1000:]
    proc = subprocess.run(cmd, capture_output=True, env=env, cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr.decode()[-2000:]
    assert f"{total - done} episodes run" in proc.stderr.decode()  # only the missing ones
    assert_same_run(out, expected)
