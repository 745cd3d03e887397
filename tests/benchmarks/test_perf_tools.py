"""The perf tools: the stage timer times every stage and undoes itself; the A/B runs."""

import math
from pathlib import Path

import pytest

from annav_gym.envs.core import TrackingCore
from benchmarks.perf import ab, stages


def test_stages_are_timed_and_the_wrappers_removed(capsys):
    step = TrackingCore.step
    rate, resets, spent = stages.measure(32, randomize=True, steps=40)
    assert TrackingCore.step is step  # (undone)
    assert rate > 0 and resets > 0  # random volts lose robots steadily
    assert set(spent) == {label for *_, label in stages.STAGES}
    assert spent["reset_robots"] >= spent["  true robot parameters"] > 0
    assert all(math.isfinite(s) and s >= 0 for s in spent.values())
    stages.main(["--robots", "16", "--steps", "20"])
    out = capsys.readouterr().out
    assert "N = 16, fixed references" in out and "  sensor noise" in out


def test_ab_runs_each_checkout_in_its_own_process(capsys):
    root = Path(__file__).resolve().parents[2]
    ab.main(["--checkout", str(root), "--checkout", str(root), "--sizes", "4"])
    out = capsys.readouterr().out
    table = [line for line in out.splitlines() if line.startswith("| 4 |")]
    assert len(table) == 1 and len(table[0].split("|")) == 7  # N, 2 fixed, 2 random
    with pytest.raises(SystemExit, match="missing"):
        ab.main(["--checkout", str(root / "docs"), "--sizes", "4"])
