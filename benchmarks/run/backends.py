"""Where the jobs of a run execute: the backend interface and the backends by name.

A :class:`Backend` runs calls of one picklable function on a list of items and yields
``(index, result)`` as each call completes, each index exactly once; a call whose worker
dies (killed, preempted, out of memory) runs again, and an exception raised by the
function itself ends the run. That is all the grid runner needs, and all a sweep or a
tuner needs: any module-level function (or ``functools.partial`` of one) of picklable
items works, e.g. ``backend.map_unordered(partial(evaluate, budget=10), candidates)``.

Backends by name (:func:`make_backend`): ``local`` (processes of this machine,
:class:`~benchmarks.run.local.LocalBackend`), ``ray`` (Ray tasks on a local instance or a
cluster, :class:`~benchmarks.run.ray_backend.RayBackend`, extra ``annav-gym[ray]``) and
``slurm`` (SLURM job arrays through submitit,
:class:`~benchmarks.run.slurm_backend.SlurmBackend`, extra ``annav-gym[slurm]``). The
extras are imported only when their backend is made.

:func:`execute_jobs` runs benchmark jobs (:mod:`benchmarks.run.plan`) through a backend.
The workers return each episode's record *and* series arrays; the driver writes the series
files and hands the records over for appending, so the driver alone writes the run
directory and no file system needs to be shared with the workers.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from functools import partial
from pathlib import Path
from typing import Any, Protocol, TypeVar

from benchmarks.results import EpisodeRecord, RunDir
from benchmarks.run.plan import Job
from benchmarks.run.worker import compute_job

T = TypeVar("T")
R = TypeVar("R")

BACKENDS: dict[str, str] = {
    "local": "processes of this machine",
    "ray": "Ray tasks: a local Ray instance, or a cluster with --address (pip install "
    "'annav-gym[ray]')",
    "slurm": "SLURM job arrays through submitit (pip install 'annav-gym[slurm]')",
}
"""Backend names and what they run on."""


class Backend(Protocol):
    """Runs calls of one function on many items, yielding results as they complete."""

    name: str

    def map_unordered(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[tuple[int, R]]:
        """Yield ``(i, fn(items[i]))`` for every ``i``, once each, in completion order.

        A call whose worker dies runs again (up to the backend's retry limit, then
        ``RuntimeError``); an exception raised by ``fn`` propagates. Closing the iterator
        early cancels the calls not yet yielded.
        """
        ...

    def close(self) -> None:
        """Release what the backend started (e.g. a local Ray instance)."""
        ...


def make_backend(name: str, **options: Any) -> Backend:
    """The backend ``name`` (:data:`BACKENDS`) made with its options.

    Options: ``local``: ``workers``, ``start_method``; ``ray``: ``address``, ``num_cpus``,
    ``max_retries``,
    ``runtime_env``; ``slurm``: ``folder``, ``partition``, ``time_min``,
    ``cpus_per_task``, ``array_parallelism``, ``cluster``, ``max_retries``.

    Raises:
        ValueError: Unknown name (lists the valid ones), an option the backend does not
            take, or the backend's extra is not installed (names the pip extra).
    """
    if name == "local":
        from benchmarks.run.local import LocalBackend

        factory: Callable[..., Backend] = LocalBackend
    elif name == "ray":
        from benchmarks.run.ray_backend import RayBackend

        factory = RayBackend
    elif name == "slurm":
        from benchmarks.run.slurm_backend import SlurmBackend

        factory = SlurmBackend
    else:
        raise ValueError(f"unknown backend {name!r}; valid: {', '.join(BACKENDS)}")
    try:
        return factory(**options)
    except TypeError as exc:  # an option this backend does not take
        raise ValueError(f"backend {name!r}: {exc}") from None


def execute_jobs(
    backend: Backend, jobs: Sequence[Job], run_dir: Path, code: str
) -> Iterator[list[EpisodeRecord]]:
    """Run ``jobs`` on ``backend``; write each job's series; yield its records to append.

    The series files are written here (in the driver) before the records are yielded, so
    a record in ``episodes.jsonl`` always has its series (and
    :meth:`~benchmarks.results.RunDir.repair` reruns an episode whose series is missing).

    Args:
        backend: Where the jobs run.
        jobs: Episodes and groups of them.
        run_dir: The run directory (only this process writes it).
        code: The driver's code version, written into every record.
    """
    run = RunDir(run_dir)
    for _, outputs in backend.map_unordered(partial(compute_job, code=code), list(jobs)):
        for record, series in outputs:
            run.write_series(record.key, series)
        yield [record for record, _ in outputs]
