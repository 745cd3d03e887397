"""A* on an 8-connected occupancy grid (pure numpy + heapq, no environment).

Moves go to the 8 neighbours of a cell; a straight move costs 1 cell, a diagonal one
``sqrt(2)``, each multiplied by the cost of the cell it enters (``cell_cost >= 1``, 1 by
default). A diagonal move never cuts a corner: both cells it passes beside must be free.
The heuristic is the octile distance ``max(dr, dc) + (sqrt(2) - 1) min(dr, dc)``, the exact
cost on an empty grid, hence admissible and consistent for any ``cell_cost >= 1``: the first
time the goal is popped its cost is optimal. Ties are broken by the lower heuristic, then by
insertion order, so the same grid always gives the same path.
"""

from __future__ import annotations

import heapq
import math

import numpy as np

SQRT2 = math.sqrt(2.0)
Cell = tuple[int, int]
_MOVES = ((-1, 0, 1.0), (1, 0, 1.0), (0, -1, 1.0), (0, 1, 1.0),
          (-1, -1, SQRT2), (-1, 1, SQRT2), (1, -1, SQRT2), (1, 1, SQRT2))  # fmt: skip


def octile(a: Cell, b: Cell) -> float:
    """Octile distance between two cells [cells]: the 8-connected cost on an empty grid."""
    dr, dc = abs(a[0] - b[0]), abs(a[1] - b[1])
    return max(dr, dc) + (SQRT2 - 1.0) * min(dr, dc)


def path_cost(cells: list[Cell]) -> float:
    """Length of a cell path in cells (1 per straight step, ``sqrt(2)`` per diagonal)."""
    return float(sum(SQRT2 if (a[0] != b[0] and a[1] != b[1]) else 1.0
                     for a, b in zip(cells, cells[1:], strict=False)))  # fmt: skip


def astar(
    occupied: np.ndarray,
    start: Cell,
    goal: Cell,
    cell_cost: np.ndarray | None = None,
) -> list[Cell] | None:
    """Cheapest 8-connected path from ``start`` to ``goal`` on a bool grid.

    Args:
        occupied: (H, W) bool, True where the robot may not be.
        start: (row, col) of the first cell.
        goal: (row, col) of the last cell.
        cell_cost: Optional (H, W) float multipliers >= 1 of the cost of entering a cell
            (e.g. higher near obstacles); ``None``: 1 everywhere (shortest path).

    Returns:
        The cells from ``start`` to ``goal`` inclusive, or ``None`` if no path exists
        (including when ``start`` or ``goal`` is occupied).

    Raises:
        ValueError: ``occupied`` is not a 2-D bool array, a cell is outside it, or
            ``cell_cost`` has another shape, values below 1 or non-finite values.
    """
    grid = np.asarray(occupied)
    if grid.ndim != 2 or grid.dtype != np.bool_:
        raise ValueError(f"occupied must be a 2-D bool array, got {grid.dtype} {grid.shape}")
    h, w = grid.shape
    for name, cell in (("start", start), ("goal", goal)):
        r, c = cell
        if not (0 <= r < h and 0 <= c < w):
            raise ValueError(f"{name} {cell} is outside the {h} x {w} grid")
    cost = None
    if cell_cost is not None:
        cost = np.asarray(cell_cost, dtype=np.float64)
        if cost.shape != grid.shape or not (np.all(np.isfinite(cost)) and np.all(cost >= 1.0)):
            raise ValueError(f"cell_cost must be finite, >= 1 and of shape {grid.shape}")
    start, goal = (int(start[0]), int(start[1])), (int(goal[0]), int(goal[1]))
    if grid[start] or grid[goal]:
        return None
    free = ~grid
    g = np.full(h * w, np.inf)
    parent = np.full(h * w, -1, dtype=np.int64)
    closed = np.zeros(h * w, dtype=bool)
    s, t = start[0] * w + start[1], goal[0] * w + goal[1]
    g[s] = 0.0
    counter = 0
    heap: list[tuple[float, float, int, int]] = [(octile(start, goal), octile(start, goal), 0, s)]
    while heap:
        _, _, _, k = heapq.heappop(heap)
        if closed[k]:
            continue
        if k == t:
            return _trace(parent, t, w)
        closed[k] = True
        r, c = divmod(k, w)
        for dr, dc, step in _MOVES:
            rn, cn = r + dr, c + dc
            if not (0 <= rn < h and 0 <= cn < w) or not free[rn, cn]:
                continue
            if dr and dc and not (free[r, cn] and free[rn, c]):  # no corner cutting
                continue
            kn = rn * w + cn
            if closed[kn]:
                continue
            gn = g[k] + step * (1.0 if cost is None else cost[rn, cn])
            if gn < g[kn]:
                g[kn] = gn
                parent[kn] = k
                hn = octile((rn, cn), goal)
                counter += 1
                heapq.heappush(heap, (gn + hn, hn, counter, kn))
    return None


def _trace(parent: np.ndarray, t: int, w: int) -> list[Cell]:
    cells = []
    k = t
    while k >= 0:
        cells.append((k // w, k % w))
        k = int(parent[k])
    return cells[::-1]
