"""Reference rows at the control instants, in bounded memory.

A trajectory is sampled analytically at ``t_k = k * dt`` in aligned chunks of rows
``[c * chunk, (c + 1) * chunk)`` (:class:`ReferenceTable`, a few recent chunks kept), and
each robot's kernel reads a fixed-size window of those rows around its current step
(:class:`ReferenceWindow`, re-based when the robot nears its end). Memory therefore stays
bounded however long an episode runs, and every row is exactly the float64 that
``trajectory.sample(k * dt)`` gives within any batch of two or more times (the closed-form
samples do not depend on how the times are batched).
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from annav_gym.trajectories import REFERENCE_COLUMNS, Trajectory, as_array

N_COLUMNS = len(REFERENCE_COLUMNS)
CHUNK_ROWS = 1024
"""Rows sampled at a time (and the headroom of a window between re-basings)."""


class ReferenceTable:
    """A trajectory sampled at the control instants ``k * dt`` in aligned chunks.

    Args:
        trajectory: Any :class:`~annav_gym.trajectories.Trajectory`.
        dt: Control period [s].
        chunk: Rows per chunk (>= 2).
        keep: Chunks kept (least recently used ones are dropped and re-sampled if needed).
    """

    def __init__(
        self, trajectory: Trajectory, dt: float, chunk: int = CHUNK_ROWS, keep: int = 3
    ) -> None:
        if chunk < 2 or keep < 1:
            raise ValueError(f"ReferenceTable needs chunk >= 2 and keep >= 1, got {chunk}, {keep}")
        self.trajectory, self.dt, self.chunk, self.keep = trajectory, dt, chunk, keep
        self._chunks: OrderedDict[int, np.ndarray] = OrderedDict()

    def _get(self, c: int) -> np.ndarray:
        rows = self._chunks.get(c)
        if rows is not None:
            if c != next(reversed(self._chunks)):
                self._chunks.move_to_end(c)
            return rows
        t = np.arange(c * self.chunk, (c + 1) * self.chunk) * self.dt
        rows = as_array(self.trajectory.sample(t))
        if not np.all(np.isfinite(rows)) or np.any(rows[:, 3] <= 0):
            raise ValueError(
                f"trajectory {self.trajectory!r} returned non-finite values "
                "or a non-positive reference speed v_r (must be > 0)"
            )
        self._chunks[c] = rows
        if len(self._chunks) > self.keep:
            self._chunks.popitem(last=False)
        return rows

    def fill(self, out: np.ndarray, start: int) -> None:
        """Write rows ``start .. start + len(out) - 1`` into ``out`` (shape (L, 7))."""
        c, offset = divmod(start, self.chunk)
        n = out.shape[0]
        if offset == 0 and n == self.chunk:  # a reset's window: exactly one chunk
            out[:] = self._get(c)
            return
        done = 0
        while done < n:
            take = min(self.chunk - offset, n - done)
            out[done : done + take] = self._get(c)[offset : offset + take]
            done, c, offset = done + take, c + 1, 0

    def rows(self, start: int, stop: int) -> np.ndarray:
        """Rows ``start .. stop - 1`` as a new (stop - start, 7) array."""
        out = np.empty((stop - start, N_COLUMNS))
        self.fill(out, start)
        return out


class ReferenceWindow:
    """N robots' reference rows packed into one ``(N, W, 7)`` table for the kernel.

    Row ``r`` of robot ``i`` holds its reference at control step ``base[i] + r``; at step
    ``step[i]`` (the task's clock, shared) the kernel reads rows
    ``step[i] - base[i] .. step[i] - base[i] + span`` (current step and preview). When a
    robot would read past the window, its window is re-based at its current step.

    Args:
        step: (N,) int64 control steps since each robot's reset; the caller owns it and
            updates it in place (then calls :meth:`advance`).
        dt: Control period [s].
        span: Rows read beyond the current one (preview stride times preview points).
        chunk: Rows per sampled chunk; the window holds ``max(chunk, 2 (span + 1))`` rows
            (one chunk by default, so a reset copies one chunk).
        base: (N,) float64 array to keep ``base`` in (e.g. a column of the kernel's
            per-robot constants, so the kernel needs no extra argument); default: its own.
    """

    def __init__(
        self,
        step: np.ndarray,
        dt: float,
        span: int,
        chunk: int = CHUNK_ROWS,
        base: np.ndarray | None = None,
    ) -> None:
        n = step.shape[0]
        self.step, self.dt, self.span, self.chunk = step, dt, span, chunk
        self.references: list[ReferenceTable | None] = [None] * n
        self.table = np.zeros((n, max(chunk, 2 * (span + 1)), N_COLUMNS))
        self.base = np.zeros(n) if base is None else base  # whole steps, exact in float64
        self.base[:] = 0.0
        self.max_row = 0  # >= max(step - base), tracked without a reduction per step

    @property
    def row(self) -> np.ndarray:
        """(N,) each robot's current row in :attr:`table`."""
        return (self.step - self.base).astype(np.int64)

    def set_trajectory(self, i: int, trajectory: Trajectory) -> None:
        """Robot ``i`` follows ``trajectory`` from step 0 (robots on one object share it).

        The caller sets ``step[i] = 0`` (before or after).
        """
        ref = next((r for r in self.references if r is not None and r.trajectory is trajectory),
                   None)  # fmt: skip
        if ref is None:
            ref = ReferenceTable(trajectory, self.dt, self.chunk)
        ref.fill(self.table[i], 0)  # raises before anything changed if the trajectory is bad
        self.references[i] = ref
        self.base[i] = self.step[i] = 0  # max_row stays an upper bound: good enough

    def advance(self) -> None:
        """Note that every robot's step moved on by one."""
        self.max_row += 1

    def ensure(self) -> None:
        """Re-base the windows of the robots that would read past their end."""
        if self.max_row + self.span >= self.table.shape[1]:
            self.rebase()

    def rebase(self) -> None:
        """Re-base, at its current step, every window that ends within ``span`` rows."""
        for i in np.flatnonzero(self.row + self.span >= self.table.shape[1]):
            ref = self.references[i]
            self.base[i] = self.step[i]
            if ref is not None:  # (a robot never reset reads its zero rows)
                ref.fill(self.table[i], int(self.base[i]))
        self.max_row = int(self.row.max())

    def current(self, i: int) -> np.ndarray:
        """Robot ``i``'s reference row at its current step (a view)."""
        return self.table[i, int(self.step[i] - self.base[i])]
