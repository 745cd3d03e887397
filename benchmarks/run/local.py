"""The local backend: calls in worker processes of this machine, results as they complete.

Workers die with their parent: each worker asks the kernel for SIGKILL when its parent
dies (``prctl(PR_SET_PDEATHSIG)`` on Linux; elsewhere a watchdog thread exits when the
parent is gone), so killing ``annav-bench`` (SIGKILL, SIGTERM, SIGINT) leaves no orphan.
Workers ignore SIGINT: a Ctrl+C (sent to the whole process group) is the parent's to
handle, and the parent ends the workers, abandoning the calls in flight (see
:func:`_end_workers` for why that needs more than ``terminate``).
A worker that dies mid-call (killed, out of memory, ``os._exit``) breaks the pool: the
calls in flight run again in a new pool, each at most ``max_retries`` more times.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import TypeVar

T = TypeVar("T")
R = TypeVar("R")


def _die_with_parent(parent: int) -> None:
    """Worker initializer: end this process when ``parent`` ends; leave SIGINT to it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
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


def _end_workers(pool: ProcessPoolExecutor) -> None:
    """Terminate ``pool``'s workers now (the run is being abandoned: Ctrl+C, an error).

    ``shutdown`` alone would wait for the calls in flight, an episode of minutes for a
    slow agent. A worker terminated while it sends a result leaves the message cut
    short, and the executor's manager thread would wait for the rest of it for ever
    (the parent holds the pipe's write end too, so no end of file comes), hanging the
    interpreter's exit, which joins that thread. So the parent's write end is closed:
    once the workers are dead the read ends, the pool breaks, and its thread exits.
    The processes and the queue are the executor's private ``_processes`` and
    ``_result_queue``; on an executor without them this does nothing and ``shutdown``
    waits.
    """
    for process in list((getattr(pool, "_processes", None) or {}).values()):
        if process.is_alive():
            process.terminate()
    writer = getattr(getattr(pool, "_result_queue", None), "_writer", None)
    if writer is not None:
        writer.close()


class LocalBackend:
    """Processes of this machine (``annav-bench run --backend local``, the default).

    Args:
        workers: Processes (``None``: all cores; 1, or a single item, runs in this
            process, where a dying call ends the run).
        max_retries: How many more times a call in flight in a pool whose worker died
            runs before the run fails.
        start_method: ``fork`` (default where available), ``spawn`` or ``forkserver``; with
            ``spawn`` the workers import everything anew, so agents given by import path or
            entry point work, and so do agents a script registers at import time.

    Raises:
        ValueError: ``workers < 1`` or ``max_retries < 0``.
    """

    name = "local"

    def __init__(
        self, workers: int | None = None, max_retries: int = 3, start_method: str | None = None
    ) -> None:
        if workers is not None and workers < 1:
            raise ValueError(f"workers must be >= 1 (or None for all cores), got {workers!r}")
        if max_retries < 0:
            raise ValueError(f"max_retries must be >= 0, got {max_retries!r}")
        self.workers = workers or os.cpu_count() or 1
        self.max_retries = max_retries
        methods = multiprocessing.get_all_start_methods()
        self.start_method = start_method or ("fork" if "fork" in methods else "spawn")
        if self.start_method not in methods:
            raise ValueError(
                f"start method {start_method!r} is not available here; valid: {methods}"
            )

    def map_unordered(self, fn: Callable[[T], R], items: Sequence[T]) -> Iterator[tuple[int, R]]:
        """Yield ``(i, fn(items[i]))`` for every ``i``, once each, as the calls complete.

        ``fn`` must be picklable (a module-level function or a ``functools.partial`` of
        one). An exception raised by ``fn`` ends the run (it propagates).

        Raises:
            RuntimeError: A call's worker died more than ``max_retries`` times.
        """
        if self.workers <= 1 or len(items) <= 1:
            for i, item in enumerate(items):
                yield i, fn(item)
            return
        ctx = multiprocessing.get_context(self.start_method)
        todo, deaths = deque(range(len(items))), [0] * len(items)
        while todo:
            with ProcessPoolExecutor(max_workers=min(self.workers, len(todo)), mp_context=ctx,
                                     initializer=_die_with_parent,
                                     initargs=(os.getpid(),)) as pool:  # fmt: skip
                pending: dict[Future[R], int] = {}
                lost: list[int] = []
                broken = False
                try:
                    while (todo or pending) and not broken:
                        while todo and len(pending) < 2 * self.workers:  # busy, bounded
                            i = todo.popleft()
                            try:
                                pending[pool.submit(fn, items[i])] = i
                            except BrokenProcessPool:  # it broke since the last wait
                                todo.appendleft(i)
                                broken = True
                                break
                        if broken and not pending:  # a worker died between calls
                            break
                        finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                        for future in finished:
                            i = pending.pop(future)
                            try:
                                result = future.result()
                            except BrokenProcessPool:
                                lost.append(i)
                                broken = True
                                continue
                            yield i, result
                except BaseException:
                    for future in pending:
                        future.cancel()
                    _end_workers(pool)
                    pool.shutdown(wait=False, cancel_futures=True)
                    raise
                lost += pending.values()  # queued in the broken pool: never ran, or died
            for i in sorted(lost, reverse=True):
                deaths[i] += 1
                if deaths[i] > self.max_retries:
                    raise RuntimeError(
                        f"item {i} ({items[i]!r:.80}) was in flight when a worker died "
                        f"{deaths[i]} times; giving up (max_retries={self.max_retries})"
                    )
                todo.appendleft(i)

    def close(self) -> None:
        """Nothing to release (each :meth:`map_unordered` owns its pool)."""
