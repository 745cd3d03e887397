"""Occupancy grids of navigation maps (for planners, and the solvability check).

:func:`occupancy_grid` rasterises a map's static obstacles: a cell is occupied when its
centre lies within ``inflate_m`` of an obstacle or of the arena walls. It evaluates the
signed distance of all cell centres at once (numpy), never a loop over cells.
:func:`connected` says whether a map's start and goal cells are joined by free cells.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from scipy import ndimage  # type: ignore[import-untyped]

from annav_gym.params import RobotParams


class _Map(Protocol):
    """What the grid needs of a :class:`~annav_gym.nav.maps.NavMap`."""

    @property
    def bounds_m(self) -> tuple[float, float, float, float]: ...

    @property
    def start(self) -> tuple[float, float, float]: ...

    @property
    def goal(self) -> tuple[float, float]: ...

    def distances(self, x: Any, y: Any, bounds: bool = True) -> np.ndarray: ...


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A boolean grid over the arena: row ``r`` is y, column ``c`` is x.

    Attributes:
        occupied: (H, W) bool, True where the (inflated) obstacles or walls are.
        origin_m: ``(x, y)`` [m] of cell (0, 0)'s lower-left corner.
        resolution_m: Cell side [m].
    """

    occupied: np.ndarray
    origin_m: tuple[float, float]
    resolution_m: float

    def __post_init__(self) -> None:
        grid = np.asarray(self.occupied)
        if grid.ndim != 2 or grid.dtype != np.bool_ or min(grid.shape) < 1:
            raise ValueError(f"OccupancyGrid.occupied must be a 2-D bool array, got {grid!r}")
        if not (math.isfinite(self.resolution_m) and self.resolution_m > 0):
            raise ValueError(f"OccupancyGrid.resolution_m must be > 0 m, got {self.resolution_m!r}")
        grid = grid.copy()
        grid.flags.writeable = False
        object.__setattr__(self, "occupied", grid)
        object.__setattr__(self, "origin_m", (float(self.origin_m[0]), float(self.origin_m[1])))

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W): rows (y) and columns (x)."""
        return (int(self.occupied.shape[0]), int(self.occupied.shape[1]))

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """``(row, col)`` of the cell holding point ``(x, y)`` [m] (may be out of bounds)."""
        res = self.resolution_m
        return (math.floor((y - self.origin_m[1]) / res), math.floor((x - self.origin_m[0]) / res))

    def center_of(self, row: int, col: int) -> tuple[float, float]:
        """``(x, y)`` [m] of the centre of cell ``(row, col)``."""
        res = self.resolution_m
        return (self.origin_m[0] + (col + 0.5) * res, self.origin_m[1] + (row + 0.5) * res)

    def in_bounds(self, row: int, col: int) -> bool:
        """Whether ``(row, col)`` is a cell of the grid."""
        return 0 <= row < self.occupied.shape[0] and 0 <= col < self.occupied.shape[1]

    def is_free(self, x: float, y: float) -> bool:
        """Whether point ``(x, y)`` [m] falls in a free cell of the grid."""
        row, col = self.cell_of(x, y)
        return self.in_bounds(row, col) and not self.occupied[row, col]


def occupancy_grid(
    nav_map: _Map, resolution_m: float = 0.05, inflate_m: float = 0.0
) -> OccupancyGrid:
    """The static obstacles of ``nav_map`` on a grid covering its bounds.

    Args:
        nav_map: The map (its moving obstacles are ignored).
        resolution_m: Cell side [m].
        inflate_m: Cells whose centre is within this distance of an obstacle or a wall are
            occupied [m] (the robot's radius gives the configuration space of its centre).

    Raises:
        ValueError: ``resolution_m`` not > 0 or ``inflate_m`` not >= 0.
    """
    if not (isinstance(resolution_m, (int, float)) and math.isfinite(resolution_m)
            and resolution_m > 0):  # fmt: skip
        raise ValueError(f"resolution_m must be a positive length in m, got {resolution_m!r}")
    if not (isinstance(inflate_m, (int, float)) and math.isfinite(inflate_m) and inflate_m >= 0):
        raise ValueError(f"inflate_m must be a length >= 0 m, got {inflate_m!r}")
    x0, y0, x1, y1 = nav_map.bounds_m
    width = max(1, math.ceil((x1 - x0) / resolution_m - 1e-9))
    height = max(1, math.ceil((y1 - y0) / resolution_m - 1e-9))
    xs = x0 + (np.arange(width) + 0.5) * resolution_m
    ys = y0 + (np.arange(height) + 0.5) * resolution_m
    distance = nav_map.distances(xs[None, :], ys[:, None], bounds=True)
    return OccupancyGrid(distance <= inflate_m, (x0, y0), float(resolution_m))


def connected(nav_map: _Map, robot_radius_m: float, resolution_m: float = 0.05) -> bool:
    """Whether a disc of ``robot_radius_m`` can move from the map's start to its goal.

    Checked with 4-connected free cells (an 8-connected path without corner cutting is
    one of these) of the grid inflated by ``robot_radius_m + resolution_m``. A path of
    free cell centres then keeps ``robot_radius_m + resolution_m / 2`` along its straight
    moves (the clearance is 1-Lipschitz), so start and goal are also connected on any grid
    of resolution ``h <= resolution_m / sqrt(2)`` inflated by ``robot_radius_m``: the cells
    of that grid the path crosses (4-connected: the moves are axis-aligned) have their
    centres within ``h / sqrt(2) <= resolution_m / 2`` of it.
    """
    grid = occupancy_grid(nav_map, resolution_m, robot_radius_m + resolution_m)
    labels, _ = ndimage.label(~grid.occupied)
    start = grid.cell_of(*nav_map.start[:2])
    goal = grid.cell_of(*nav_map.goal)
    if not (grid.in_bounds(*start) and grid.in_bounds(*goal)):
        return False
    return bool(labels[start] != 0 and labels[start] == labels[goal])


def robot_radius_m(robot: RobotParams, margin_m: float = 0.02) -> float:
    """Radius [m] of the disc about the axle midpoint that holds the footprint, plus a margin.

    The robot's pose is its axle midpoint; it turns about it, so this disc is what an
    occupancy grid is inflated by for the robot to fit at any heading.
    """
    c = robot.chassis
    front = c.footprint_offset_m + 0.5 * c.length_m
    back = c.footprint_offset_m - 0.5 * c.length_m
    return math.hypot(max(abs(front), abs(back)), 0.5 * c.width_m) + margin_m
