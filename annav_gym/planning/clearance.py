"""Clearance fields: a lower bound on the distance from any point to the obstacles.

A :class:`ClearanceMap` holds, at the centre of every cell of a regular grid, a lower bound
``d(c)`` of the distance [m] from that centre to the nearest obstacle (<= 0 inside one).
The distance to a set is 1-Lipschitz, so ``d(c) - |p - c|`` bounds the clearance of any
point ``p`` from below; :meth:`ClearanceMap.at` takes the best of the four centres around
``p``. The planner inflates obstacles by thresholding ``d`` (a cell is free for a robot
of radius ``r`` when ``d >= r``) and checks its smoothed path with :meth:`ClearanceMap.at`.

Two sources: :meth:`ClearanceMap.from_occupancy` (a bool grid of occupied cells, each an
obstacle square; the Euclidean distance transform of the centres minus half a cell
diagonal) and :meth:`ClearanceMap.from_distances` (exact signed distances at the centres,
e.g. from a navigation map's shapes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import ndimage  # type: ignore[import-untyped]


@dataclass(frozen=True, eq=False)
class ClearanceMap:
    """Lower bounds of the obstacle distance at the cell centres of a grid.

    Attributes:
        distance_m: (H, W) float64 lower bound of the distance [m] from each cell centre
            to the nearest obstacle (<= 0 at centres inside an obstacle).
        origin_m: (x, y) of the corner of cell (0, 0) [m]; rows go along y, columns along x.
        resolution_m: Cell side [m].
    """

    distance_m: np.ndarray
    origin_m: tuple[float, float]
    resolution_m: float

    def __post_init__(self) -> None:
        d = np.asarray(self.distance_m, dtype=np.float64)
        if d.ndim != 2 or min(d.shape) < 1 or not np.all(np.isfinite(d)):
            raise ValueError(f"distance_m must be a finite 2-D array, got shape {d.shape}")
        res = float(self.resolution_m)
        if not (math.isfinite(res) and res > 0):
            raise ValueError(f"resolution_m must be > 0 m, got {self.resolution_m!r}")
        ox, oy = (float(v) for v in self.origin_m)
        if not (math.isfinite(ox) and math.isfinite(oy)):
            raise ValueError(f"origin_m must be finite, got {self.origin_m!r}")
        d.setflags(write=False)
        object.__setattr__(self, "distance_m", d)
        object.__setattr__(self, "origin_m", (ox, oy))
        object.__setattr__(self, "resolution_m", res)

    @classmethod
    def from_occupancy(
        cls, occupied: np.ndarray, origin_m: tuple[float, float], resolution_m: float
    ) -> ClearanceMap:
        """Clearance of a grid whose occupied cells (and everything outside it) are obstacles.

        A centre at distance ``D`` from the nearest occupied centre is at least
        ``D - resolution_m / sqrt(2)`` from that cell's square (and from the squares beyond
        the grid's border).
        """
        occ = np.asarray(occupied, dtype=bool)
        if occ.ndim != 2:
            raise ValueError(f"occupied must be 2-D, got shape {occ.shape}")
        padded = np.pad(occ, 1, constant_values=True)  # outside the grid is an obstacle
        edt = ndimage.distance_transform_edt(~padded)[1:-1, 1:-1]
        d = (np.asarray(edt) - 1.0 / math.sqrt(2.0)) * resolution_m
        return cls(np.where(occ, -resolution_m, d), origin_m, resolution_m)

    @classmethod
    def from_distances(
        cls, distance_m: np.ndarray, origin_m: tuple[float, float], resolution_m: float
    ) -> ClearanceMap:
        """Wrap exact (or lower-bound) signed distances at the cell centres."""
        return cls(np.asarray(distance_m, dtype=np.float64), origin_m, resolution_m)

    @classmethod
    def from_map(cls, nav_map: Any, resolution_m: float = 0.05) -> ClearanceMap:
        """Exact signed distances of a navigation map's static obstacles and walls.

        Args:
            nav_map: Anything with ``bounds_m = (xmin, ymin, xmax, ymax)`` and vectorised
                ``distances(x, y, bounds=True)`` (:class:`annav_gym.nav.maps.NavMap`).
            resolution_m: Cell side [m].
        """
        if not (math.isfinite(resolution_m) and resolution_m > 0):
            raise ValueError(f"resolution_m must be > 0 m, got {resolution_m!r}")
        x0, y0, x1, y1 = (float(v) for v in nav_map.bounds_m)
        w = max(1, math.ceil((x1 - x0) / resolution_m - 1e-9))
        h = max(1, math.ceil((y1 - y0) / resolution_m - 1e-9))
        xs = x0 + (np.arange(w) + 0.5) * resolution_m
        ys = y0 + (np.arange(h) + 0.5) * resolution_m
        d = np.asarray(nav_map.distances(xs[None, :], ys[:, None], bounds=True), np.float64)
        return cls(d, (x0, y0), resolution_m)

    def with_discs(self, centres_m: np.ndarray, radius_m: float) -> ClearanceMap:
        """This field with discs of ``radius_m`` at ``centres_m`` (n, 2) added as obstacles."""
        pts = np.asarray(centres_m, dtype=np.float64).reshape(-1, 2)
        if len(pts) == 0:
            return self
        h, w = self.shape
        res = self.resolution_m
        xs = self.origin_m[0] + (np.arange(w) + 0.5) * res
        ys = self.origin_m[1] + (np.arange(h) + 0.5) * res
        d = self.distance_m.copy()
        for px, py in pts:
            d = np.minimum(d, np.hypot(xs[None, :] - px, ys[:, None] - py) - radius_m)
        return ClearanceMap(d, self.origin_m, res)

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, columns)."""
        h, w = self.distance_m.shape
        return int(h), int(w)

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """(row, col) of the cell containing ``(x, y)`` (clipped into the grid)."""
        h, w = self.shape
        col = int(math.floor((x - self.origin_m[0]) / self.resolution_m))
        row = int(math.floor((y - self.origin_m[1]) / self.resolution_m))
        return min(max(row, 0), h - 1), min(max(col, 0), w - 1)

    def center_of(self, row: int, col: int) -> tuple[float, float]:
        """(x, y) [m] of a cell's centre."""
        res = self.resolution_m
        return self.origin_m[0] + (col + 0.5) * res, self.origin_m[1] + (row + 0.5) * res

    def free(self, radius_m: float) -> np.ndarray:
        """(H, W) bool: cells whose centre is at least ``radius_m`` from every obstacle."""
        return self.distance_m >= radius_m

    def at(self, xy: np.ndarray) -> np.ndarray:
        """Lower bounds of the clearance [m] of points ``xy`` (shape (..., 2)).

        Points outside the grid get the bound from the nearest border centres (still a
        valid bound by the Lipschitz argument).
        """
        p = np.asarray(xy, dtype=np.float64)
        res = self.resolution_m
        h, w = self.shape
        fx = (p[..., 0] - self.origin_m[0]) / res - 0.5
        fy = (p[..., 1] - self.origin_m[1]) / res - 0.5
        c0 = np.clip(np.floor(fx).astype(np.int64), 0, max(w - 2, 0))
        r0 = np.clip(np.floor(fy).astype(np.int64), 0, max(h - 2, 0))
        best = np.full(p.shape[:-1], -np.inf)
        for dr in (0, 1):
            for dc in (0, 1):
                r, c = np.minimum(r0 + dr, h - 1), np.minimum(c0 + dc, w - 1)
                cx = self.origin_m[0] + (c + 0.5) * res
                cy = self.origin_m[1] + (r + 0.5) * res
                bound = self.distance_m[r, c] - np.hypot(p[..., 0] - cx, p[..., 1] - cy)
                best = np.maximum(best, bound)
        return best
