"""The local backend: jobs in worker processes of this machine, results as they complete.

Workers die with their parent: each worker asks the kernel for SIGKILL when its parent
dies (``prctl(PR_SET_PDEATHSIG)`` on Linux; elsewhere a watchdog thread exits when the
parent is gone), so killing ``annav-bench`` (SIGKILL, SIGTERM, SIGINT) leaves no orphan.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path

from benchmarks.results import EpisodeRecord
from benchmarks.run.plan import Job
from benchmarks.run.worker import run_job


def _die_with_parent(parent: int) -> None:
    """Worker initializer: end this process when ``parent`` ends."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG = 1
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)

    def watch() -> None:
        while not threading.Event().wait(1.0):
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, daemon=True, name="annav-parent-watch").start()


START_METHODS = ("fork", "spawn", "forkserver")


def execute(
    jobs: list[Job], run_dir: Path, workers: int, code: str, start_method: str | None = None
) -> Iterator[list[EpisodeRecord]]:
    """Yield the records of each job as it completes (at most ``workers`` processes).

    One worker, or a single job, runs in this process. ``code`` is the driver's code
    version, written into every record. ``start_method`` (default ``fork`` where the
    platform has it): with ``spawn`` the workers import everything anew, so agents given by
    import path or entry point work, and so do agents a script registers at import time.
    """
    if workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            yield run_job(job, run_dir, code)
        return
    methods = multiprocessing.get_all_start_methods()
    method = start_method or ("fork" if "fork" in methods else "spawn")
    if method not in methods:
        raise ValueError(f"start method {method!r} is not available here; valid: {methods}")
    ctx = multiprocessing.get_context(method)
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx,
                             initializer=_die_with_parent,
                             initargs=(os.getpid(),)) as pool:  # fmt: skip
        pending: set[Future[list[EpisodeRecord]]] = set()
        queue = list(reversed(jobs))
        try:
            while queue or pending:
                while queue and len(pending) < 2 * workers:  # keep the pool busy, bounded
                    pending.add(pool.submit(run_job, queue.pop(), run_dir, code))
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    yield future.result()
        except BaseException:
            for future in pending:
                future.cancel()
            pool.shutdown(wait=False, cancel_futures=True)
            raise
