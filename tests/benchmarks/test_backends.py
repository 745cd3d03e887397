"""Backends: the interface's contract, the local backend's retries, the registry, the CLI."""

import subprocess
import sys
from functools import partial

import pytest

from benchmarks import cli
from benchmarks.results import code_version
from benchmarks.run import runner
from benchmarks.run.backends import BACKENDS, execute_jobs, make_backend
from benchmarks.run.local import LocalBackend
from benchmarks.run.plan import Task
from benchmarks.run.worker import compute_job
from tests.benchmarks.backend_helpers import (
    DyingBackend,
    always_die,
    assert_same_run,
    die_first_time,
    fail,
    grid,
    square,
)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The small grid, in this process (one worker)."""
    out = tmp_path_factory.mktemp("reference")
    runner.run_benchmark(run_dir=out, workers=1, **grid())
    return out


def test_local_backend_yields_every_index_once():
    items = list(range(11))
    got = list(LocalBackend(workers=2).map_unordered(square, items))
    assert sorted(i for i, _ in got) == items
    assert all(r == items[i] ** 2 for i, r in got)


def test_local_backend_reruns_the_calls_of_a_dead_worker(tmp_path):
    marker = tmp_path / "died"
    items = list(range(9))
    got = dict(LocalBackend(workers=2).map_unordered(partial(die_first_time, square, marker),
                                                      items))  # fmt: skip
    assert marker.exists()  # a worker did die mid-call
    assert got == {i: i * i for i in items}  # none lost, none twice (a dict of 9 from 9 pairs)


def test_local_backend_gives_up_on_a_call_that_always_kills_its_worker():
    with pytest.raises(RuntimeError, match="max_retries=1"):
        list(LocalBackend(workers=2, max_retries=1).map_unordered(always_die, [1, 2]))


def test_an_exception_of_the_function_ends_the_run():
    with pytest.raises(ValueError, match="bad item"):
        list(LocalBackend(workers=2).map_unordered(fail, [1, 2, 3]))


ABANDON = """
import sys
from benchmarks.run.local import LocalBackend

def big(i):
    return b"x" * 40_000_000  # sent in many writes: a worker ended mid-send cuts it

try:
    for _ in LocalBackend(workers=2).map_unordered(big, list(range(8))):
        raise RuntimeError("the consumer fails")
except RuntimeError:
    print("abandoned", file=sys.stderr)
"""


def test_abandoning_a_run_mid_result_lets_the_process_exit():
    """Ending the workers while one sends a result must not hang the exit (the pool's
    thread waited for the rest of a cut message for ever: 5 of 5 runs before the fix)."""
    done = subprocess.run([sys.executable, "-c", ABANDON], capture_output=True, timeout=120)
    assert done.returncode == 0 and b"abandoned" in done.stderr, done.stderr.decode()[-2000:]


def test_a_run_whose_worker_dies_has_every_record_once(tmp_path, reference):
    backend = DyingBackend(LocalBackend(workers=2), tmp_path / "died")
    out = tmp_path / "run"
    ran = runner.run_benchmark(run_dir=out, backend=backend, **grid())
    assert (tmp_path / "died").exists()
    assert ran == len(grid()["agents"]) * len(grid()["scenarios"]) * len(grid()["seeds"])
    assert_same_run(out, reference)


def test_execute_jobs_writes_the_series_before_yielding_the_records(tmp_path):
    from benchmarks import scenarios
    from benchmarks.results import RunDir

    task = Task("pid", scenarios.get("nominal-line"), 3, 20)
    (records,) = list(execute_jobs(LocalBackend(1), [task], tmp_path, code_version()))
    assert [r.key for r in records] == [task.key] and records[0].code == code_version()
    assert RunDir(tmp_path).series_path(*task.key).exists()


def test_a_worker_running_other_code_refuses_the_job():
    from benchmarks import scenarios

    task = Task("pid", scenarios.get("nominal-line"), 3, 20)
    with pytest.raises(ValueError, match="install the same version of the package"):
        compute_job(task, code="0.0.0+other")


def test_unknown_backend_and_options_are_value_errors():
    with pytest.raises(ValueError, match="valid: local, ray, slurm"):
        make_backend("dask")
    with pytest.raises(ValueError, match="backend 'local'.*address"):
        make_backend("local", address="auto")
    with pytest.raises(ValueError, match="workers must be >= 1"):
        make_backend("local", workers=0)
    assert set(BACKENDS) == {"local", "ray", "slurm"}


@pytest.mark.parametrize(("backend", "module"), [("ray", "ray"), ("slurm", "submitit")])
def test_a_backend_without_its_extra_names_the_pip_extra(monkeypatch, tmp_path, backend, module):
    monkeypatch.setitem(sys.modules, module, None)  # import fails as if not installed
    options = {"folder": tmp_path, "cluster": "debug"} if backend == "slurm" else {}
    with pytest.raises(ValueError, match=rf"pip install 'annav-gym\[{backend}\]'"):
        make_backend(backend, **options)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--address", "auto"], "--address is an option of --backend ray, not local"),
        (["--slurm-partition", "cpu"], "--slurm-partition: options of --backend slurm"),
        (["--backend", "ray", "--slurm-time", "5"], "--slurm-time: options of --backend slurm"),
        (["--backend", "slurm", "--workers", "2"], "--workers is not an option of --backend"),
    ],
)
def test_cli_refuses_options_of_another_backend(tmp_path, capsys, extra, message):
    with pytest.raises(SystemExit) as exc:
        cli.main(["run", "--quick", "--out", str(tmp_path / "r"), *extra])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "r").exists()  # refused before anything is written


def test_an_unreachable_ray_cluster_is_refused_before_anything_is_written(tmp_path, capsys):
    pytest.importorskip("ray")
    import socket

    with socket.socket() as s:  # a port nobody listens on: bound, never listening
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        argv = ["run", "--agents", "pid", "--scenarios", "test-lissajous", "--seeds", "0",
                "--quick", "--backend", "ray", "--address", f"127.0.0.1:{port}",
                "--out", str(tmp_path / "r")]  # fmt: skip
        with pytest.raises(SystemExit) as exc:
            cli.main(argv)
    assert exc.value.code == 2
    assert f"no Ray cluster answers at --address 127.0.0.1:{port}" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
