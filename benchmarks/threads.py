"""Every thread pool of a training or timing process, set deliberately.

A process here has four: torch's intra-op pool, torch's inter-op pool, the OpenMP and
BLAS pools of the native libraries (numpy's and scipy's OpenBLAS, torch's libgomp; reached
through :mod:`threadpoolctl`) and numba's (idle unless a kernel is ``parallel``). Each
defaults to one thread per core, which is right on a quiet machine and wrong beside
other work: pools that spin-wait for their workers lose the cores to the competing
process. On the 2-core project machine one thread each trains as fast as two when quiet
and several times faster beside one busy process (README, "Performance"), so
:data:`SINGLE` is the default of ``annav-bench train`` and of the perf suite.

:func:`limit_threads` sets them all and restores the intra-op, BLAS/OpenMP and numba
counts on exit. Torch's inter-op count can only be set before torch's first parallel
work, so it is set once per process where possible and reported as it is.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class ThreadConfig:
    """Thread counts of a process's pools (each an int >= 1).

    Attributes:
        torch_intra: Torch intra-op threads (``torch.set_num_threads``).
        torch_inter: Torch inter-op threads (``torch.set_num_interop_threads``).
        native: BLAS threads (numpy's and scipy's OpenBLAS) and the OpenMP pools of the
            loaded native libraries (threadpoolctl); torch's own OpenMP pool follows
            ``torch_intra``.
        numba: Numba's pool (``numba.set_num_threads``).
    """

    torch_intra: int = 1
    torch_inter: int = 1
    native: int = 1
    numba: int = 1

    def __post_init__(self) -> None:
        for name in ("torch_intra", "torch_inter", "native", "numba"):
            value = getattr(self, name)
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= 1):
                raise ValueError(f"ThreadConfig.{name} must be an int >= 1, got {value!r}")

    @classmethod
    def every(cls, n: int) -> ThreadConfig:
        """``n`` threads in every pool."""
        return cls(n, n, n, n)


SINGLE = ThreadConfig()
"""One thread per pool: the default (fastest here quiet, and by far beside other work)."""
LIBRARY_DEFAULTS = ThreadConfig.every(max(1, len(os.sched_getaffinity(0))))
"""What the libraries choose by themselves on this machine: one thread per usable core."""


def applied() -> dict[str, Any]:
    """The thread counts in force now, per pool (as :func:`limit_threads` reports them)."""
    import numba
    import torch
    from threadpoolctl import threadpool_info

    native = sorted({(d["internal_api"], d["num_threads"]) for d in threadpool_info()})
    return {
        "torch_intra": torch.get_num_threads(),
        "torch_inter": torch.get_num_interop_threads(),
        "native": {f"{api}": n for api, n in native},
        "numba": numba.get_num_threads(),
    }


@contextmanager
def limit_threads(config: ThreadConfig = SINGLE) -> Iterator[dict[str, Any]]:
    """Run the block with ``config``'s thread counts; yield :func:`applied`.

    Args:
        config: The counts.
    """
    import numba
    import torch
    from threadpoolctl import threadpool_limits

    intra, nb = torch.get_num_threads(), numba.get_num_threads()
    try:  # allowed once, before torch ran inter-op work; else keep what is set
        if torch.get_num_interop_threads() != config.torch_inter:
            torch.set_num_interop_threads(config.torch_inter)
    except RuntimeError:
        pass
    numba.set_num_threads(min(config.numba, numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]
    try:
        with threadpool_limits(limits=config.native):
            # last: torch's intra-op pool is its OpenMP pool (libgomp), which the line
            # above has just limited too; torch's own count wins for torch
            torch.set_num_threads(config.torch_intra)
            yield applied()
    finally:
        torch.set_num_threads(intra)
        numba.set_num_threads(nb)
