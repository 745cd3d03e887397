"""Helpers of the backend tests: calls whose worker dies, and what a run directory holds.

Not a test module: Ray workers and submitit jobs import it (by reference, from the repo
root on their path) to run the wrapped calls.
"""

import json
import os
from collections.abc import Callable, Iterator, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import scenarios
from benchmarks.results import EPISODES_FILE, RunDir

AGENTS = ["paper", "pid"]
SCENARIOS = ["nominal-circle", "push"]
SEEDS = [0, 1]
STEPS = 120


def grid() -> dict[str, Any]:
    """The small grid the backend tests run (``run_benchmark`` keyword arguments)."""
    chosen = [scenarios.get(n) for n in SCENARIOS]
    return {"agents": AGENTS, "scenarios": chosen, "seeds": SEEDS, "steps": STEPS,
            "progress": False}  # fmt: skip


def contents(run_dir: Path) -> tuple[list[tuple], dict[tuple, dict], dict[tuple, dict]]:
    """Keys of every line of ``episodes.jsonl`` (duplicates kept), the records without
    their wall time, and the series arrays, by key."""
    lines = (Path(run_dir) / EPISODES_FILE).read_text().splitlines()
    rows = [json.loads(ln) for ln in lines if ln.strip()]
    keys = [(r["agent"], r["scenario"], r["seed"]) for r in rows]
    records = {k: {f: v for f, v in r.items() if f != "wall_time_s"}
               for k, r in zip(keys, rows, strict=True)}  # fmt: skip
    series = {}
    for k in records:
        with np.load(RunDir(run_dir).series_path(*k)) as f:
            series[k] = {name: f[name] for name in f.files}
    return keys, records, series


def assert_same_run(got: Path, expected: Path) -> None:
    """Every record of ``expected`` once in ``got``, equal but for wall time; same series."""
    keys, records, series = contents(got)
    keys_e, records_e, series_e = contents(expected)
    assert len(keys) == len(set(keys)), "a duplicated record"
    assert records == records_e  # metrics, steps, cell hash, code: exactly
    for k, arrays in series_e.items():
        assert series[k].keys() == arrays.keys()
        for name, a in arrays.items():
            np.testing.assert_array_equal(series[k][name], a, err_msg=f"{k} {name}")


def die_first_time(fn: Callable[[Any], Any], marker: Path, item: Any) -> Any:
    """Kill this worker process the first time any worker gets here; else ``fn(item)``."""
    try:
        fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return fn(item)
    os.write(fd, f"{os.getpid()} {item!r:.200}\n".encode())
    os.close(fd)
    os._exit(3)  # no clean-up, no exception: the process is gone mid-call


def always_die(item: Any) -> Any:
    """Kill this worker process, every time."""
    os._exit(4)


def fail(item: Any) -> Any:
    """Raise, as a buggy function does (not a dead worker)."""
    raise ValueError(f"bad item {item!r}")


def square(x: int) -> int:
    """A call that works."""
    return x * x


class DyingBackend:
    """Another backend whose first call (on any worker) kills its worker process."""

    name = "dying"

    def __init__(self, inner: Any, marker: Path) -> None:
        self.inner, self.marker = inner, marker

    def map_unordered(self, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[Any]:
        return self.inner.map_unordered(partial(die_first_time, fn, self.marker), items)

    def close(self) -> None:
        self.inner.close()
