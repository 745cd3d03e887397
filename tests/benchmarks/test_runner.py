"""Runner: resumable, no lost or duplicated episodes, deterministic numbers."""

import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from benchmarks import scenarios
from benchmarks.results import EPISODES_FILE, MANIFEST_FILE, RunDir
from benchmarks.run import runner
from benchmarks.scenarios import Scenario

ARGS = ["run", "--agents", "pid", "ideal", "--scenarios", "nominal-line", "nominal-circle",
        "--seeds", "0-9", "--quick", "--workers", "2", "--no-plots"]  # fmt: skip
"""40 short episodes: the kill after 3 must land while most are still to run (12 once
finished before a SIGINT took effect, when the env got faster)."""


def records(run_dir: Path) -> dict:
    out = {}
    for line in (run_dir / EPISODES_FILE).read_text().splitlines():
        try:
            r = json.loads(line)
        except json.JSONDecodeError:
            continue
        out[(r["agent"], r["scenario"], r["seed"])] = r["metrics"]
    return out


def _default_sigint() -> None:
    """In the child: SIGINT as at a terminal (a shell's background job ignores it, and
    Python keeps an inherited SIG_IGN, so the run would never see the Ctrl+C)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def bench(out: Path, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "benchmarks", *ARGS, "--out", str(out), *extra]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True, preexec_fn=_default_sigint)  # fmt: skip


def interrupt_after(proc: subprocess.Popen, n_done: int, sig: int) -> None:
    """Read the progress bar until n_done episodes finished, then signal the process group."""
    seen = b""
    while True:
        chunk = proc.stderr.read1(256) if hasattr(proc.stderr, "read1") else proc.stderr.read(1)
        if not chunk:
            break
        seen += chunk
        counts = [int(m) for m in re.findall(rb"\| (\d+)/\d+", seen)]
        if counts and max(counts) >= n_done:
            os.killpg(proc.pid, sig)
            break
    proc.communicate(timeout=120)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("full")
    proc = bench(out)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr.decode()[-2000:]
    return records(out)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL])
def test_killed_run_resumes_to_the_same_results(tmp_path, reference, sig):
    out = tmp_path / "run"
    proc = bench(out)
    interrupt_after(proc, 3, sig)
    partial = records(out)
    assert 3 <= len(partial) < len(reference)
    if sig == signal.SIGINT:
        assert proc.returncode == 130
    with open(out / EPISODES_FILE, "a") as f:
        f.write('{"agent": "pid", "scen')  # a line cut by the kill
    proc = bench(out)
    _, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr.decode()[-2000:]
    assert records(out) == reference  # nothing lost, same numbers
    lines = [ln for ln in (out / EPISODES_FILE).read_text().splitlines() if ln.endswith("}")]
    keys = [(r["agent"], r["scenario"], r["seed"]) for r in map(json.loads, lines)]
    assert len(keys) == len(set(keys)) == len(reference)  # nothing run twice


def test_same_seeds_same_numbers_in_process(tmp_path, reference):
    chosen = scenarios.select(["nominal-line"])
    runner.run_benchmark(["pid"], chosen, [1], tmp_path, workers=1, steps=500, progress=False)
    got = records(tmp_path)
    assert got[("pid", "nominal-line", 1)] == reference[("pid", "nominal-line", 1)]
    manifest = json.loads((tmp_path / MANIFEST_FILE).read_text())
    assert manifest["config"]["seeds"] == [1] and "numpy" in manifest["versions"]
    assert RunDir(tmp_path).series_path("pid", "nominal-line", 1).exists()


def test_rerun_with_another_configuration_is_refused(tmp_path):
    """More seeds extend a run (issue #13); another episode length conflicts with it."""
    chosen = scenarios.select(["nominal-line"])
    runner.run_benchmark(["pid"], chosen, [0], tmp_path, workers=1, steps=20, progress=False)
    with pytest.raises(ValueError, match="different configuration"):
        runner.run_benchmark(["pid"], chosen, [0, 1], tmp_path, workers=1, steps=21, progress=False)


def test_unknown_names_list_the_valid_ones(tmp_path):
    with pytest.raises(ValueError, match="valid: .*nominal-line"):
        scenarios.select(["nope"])
    with pytest.raises(ValueError, match="valid: .*perturbed"):
        scenarios.select(tags=["nope"])
    with pytest.raises(ValueError, match="valid: paper"):
        runner.run_benchmark(["nope"], scenarios.select(["nominal-line"]), [0], tmp_path)


def test_scenario_registry():
    v1 = scenarios.all_scenarios("v1")
    names = {s.name for s in v1}
    assert {
        "nominal-line",
        "nominal-circle",
        "nominal-figure-eight",
        "nominal-random-spline",
        "paper-fig6a",
        "paper-fig6b",
        "payload-50",
        "payload-x2",
        "motor-wear",
        "low-friction",
        "sensor-noise",
        "push",
        "payload-jump",
    } <= names
    assert all(s.description for s in v1)
    assert scenarios.get("payload-jump").change_times_s == (15.0,)
    with pytest.raises(ValueError, match="frozen suite 'v1'"):
        scenarios.register(Scenario("nominal-line", "dup"))
    mine = scenarios.register(Scenario("test-registry-mine", "mine"), replace=True)
    with pytest.raises(ValueError, match="exists"):
        scenarios.register(Scenario(mine.name, "dup"))
    with pytest.raises(ValueError, match="name"):
        Scenario("has space", "x")
    random_spline = scenarios.get("nominal-random-spline")
    assert random_spline.env_config(3).trajectory_kwargs["seed"] == 3
    assert random_spline.env_config(4) != random_spline.env_config(3)
    assert scenarios.get("push").env_config(3) == scenarios.get("push").env_config(4)


def test_same_command_and_seeds_give_identical_tables(tmp_path):
    from benchmarks import report

    chosen = scenarios.select(["nominal-circle", "sensor-noise"])
    texts = []
    for name in ("a", "b"):
        out = tmp_path / name
        runner.run_benchmark(
            ["paper", "pid"], chosen, [0, 1], out, workers=2, steps=150, progress=False
        )
        texts.append(report.report(out, plots=False))
        for table in ("summary.csv", "summary.md", "summary.tex"):
            texts.append((out / "report" / table).read_text())
    half = len(texts) // 2
    assert texts[:half] == texts[half:]
