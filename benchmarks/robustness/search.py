"""The breaking point of one (agent, axis, seed): bracketing, then bisection, on a grid.

The search is a pure function of what is known: :func:`next_index` replays the
deterministic sequence of grid points from the outcomes known so far and returns the first
one not yet evaluated (``None`` when the search is over), and :func:`margin` reads the
result. So a search survives any interruption: its known points are records in the run
directory, and a rerun replays them and goes on where it stopped.

The sequence on a :class:`~benchmarks.robustness.axes.Ladder`:

1. the nominal (index 0); if it fails, the margin is 0 (the agent fails unperturbed);
2. the bracketing indices in turn, until one fails (if none fails, the margin is the axis
   maximum and is censored: the agent may survive more);
3. bisection between the last survived index ``lo`` and the first failed ``hi`` until they
   are neighbours on the grid.

The margin is ``magnitudes[lo]``: the largest magnitude survived with a failure one grid
step above it. It is the breaking point of an agent whose failure is monotone in the
magnitude (it fails at every magnitude above some threshold and at none below); for an
agent that is not, it is one such point on the search path.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from benchmarks.robustness.axes import Ladder

Known = Mapping[int, bool]
"""Grid index -> whether the agent survived that magnitude."""


def _bracket(ladder: Ladder, known: Known) -> tuple[int | None, int | None]:
    """The bracket ``(lo, hi)`` of the outcomes known.

    ``hi`` is the first failed bracketing index (``None`` if all survived), ``lo`` the
    last survived one before it; ``(None, None)`` if a needed outcome is unknown (its index
    is returned by :func:`next_index`).
    """
    lo = 0
    for i in ladder.bracket:
        if i not in known:
            return None, None
        if not known[i]:
            return lo, i
        lo = i
    return lo, None


def next_index(ladder: Ladder, known: Known) -> int | None:
    """The next grid index the search evaluates, or ``None`` if it is finished.

    Args:
        ladder: The axis grid.
        known: Outcomes known so far (other indices are ignored).
    """
    if 0 not in known:
        return 0
    if not known[0]:
        return None
    for i in ladder.bracket:
        if i not in known:
            return i
        if not known[i]:
            break
    lo, hi = _bracket(ladder, known)
    if lo is None or hi is None:
        return None
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if mid not in known:
            return mid
        lo, hi = (mid, hi) if known[mid] else (lo, mid)
    return None


@dataclass(frozen=True)
class SearchResult:
    """The outcome of one finished search.

    Attributes:
        margin_index: Grid index of the largest magnitude survived (0: fails at the first
            grid point above the nominal, or at the nominal if ``nominal_failed``).
        failed_index: Grid index of the failure just above it (``None``: censored).
        nominal_failed: The agent fails unperturbed.
        evaluated: The grid indices the search evaluated, in order.
    """

    margin_index: int
    failed_index: int | None
    nominal_failed: bool
    evaluated: tuple[int, ...]

    @property
    def censored(self) -> bool:
        """The agent survived the axis maximum (the true margin may be larger)."""
        return self.failed_index is None and not self.nominal_failed


def path(ladder: Ladder, known: Known) -> tuple[int, ...]:
    """The indices a search with outcomes ``known`` evaluates, in order, so far."""
    seen: dict[int, bool] = {}
    out: list[int] = []
    while (i := next_index(ladder, seen)) is not None and i in known:
        seen[i] = known[i]
        out.append(i)
    return tuple(out)


def margin(ladder: Ladder, known: Known) -> SearchResult:
    """The result of a finished search.

    Raises:
        ValueError: The search is not finished (names the index it still needs).
    """
    pending = next_index(ladder, known)
    if pending is not None:
        raise ValueError(f"the search is not finished: grid index {pending} is not evaluated")
    evaluated = path(ladder, known)
    if not known[0]:
        return SearchResult(0, 0, True, evaluated)
    lo, hi = _bracket(ladder, known)
    if lo is None:  # unreachable: a finished search has its bracket
        raise ValueError("the search is not finished: a bracketing index is not evaluated")
    while hi is not None and hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if known[mid] else (lo, mid)
    return SearchResult(lo, hi, False, evaluated)


def search(ladder: Ladder, outcome: Callable[[int], bool]) -> SearchResult:
    """Run a whole search in this process with ``outcome(index) -> survived`` (for tests)."""
    known: dict[int, bool] = {}
    while (i := next_index(ladder, known)) is not None:
        known[i] = bool(outcome(i))
    return margin(ladder, known)
