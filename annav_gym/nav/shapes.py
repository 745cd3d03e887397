"""Obstacle shapes of the navigation maps (frozen, validated, SI units).

Static :class:`Circle`, :class:`Box` and :class:`Segment` (a wall: a capsule, as pymunk's
segment shape) and the constant-velocity :class:`MovingCircle`. Every static shape knows
its signed distance to points (negative inside), which the occupancy grid, the tests and
planners' clearance checks use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np


def check_finite(owner: object, names: tuple[str, ...], positive: tuple[str, ...] = ()) -> None:
    """Make ``owner``'s fields ``names`` floats; ``ValueError`` unless finite (and > 0).

    Args:
        owner: A frozen dataclass being validated.
        names: Fields that must be finite numbers.
        positive: Those of ``names`` that must also be > 0.
    """
    for name in names:
        value = getattr(owner, name)
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
            raise ValueError(f"{type(owner).__name__}.{name} must be a number, got {value!r}")
        if not math.isfinite(value) or (name in positive and value <= 0):
            kind = "a positive finite" if name in positive else "a finite"
            raise ValueError(f"{type(owner).__name__}.{name} must be {kind} number, got {value!r}")
        object.__setattr__(owner, name, float(value))


def _norm(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return np.sqrt(x * x + y * y)


@dataclass(frozen=True)
class Circle:
    """A static disc: centre ``(x_m, y_m)`` [m], ``radius_m`` > 0 [m]."""

    x_m: float
    y_m: float
    radius_m: float
    kind: ClassVar[str] = "circle"

    def __post_init__(self) -> None:
        check_finite(self, ("x_m", "y_m", "radius_m"), positive=("radius_m",))

    def distances(self, x: Any, y: Any) -> np.ndarray:
        """Signed distances [m] from points ``(x, y)`` (arrays broadcast) to the surface."""
        return _norm(np.asarray(x) - self.x_m, np.asarray(y) - self.y_m) - self.radius_m

    def distance(self, x: float, y: float) -> float:
        """Signed distance [m] from ``(x, y)`` to the surface (negative inside)."""
        return float(self.distances(x, y))

    @property
    def bounding_radius_m(self) -> float:
        """Radius of the smallest disc about the centre that holds the shape [m]."""
        return self.radius_m

    @property
    def centre(self) -> tuple[float, float]:
        """Centre [m]."""
        return (self.x_m, self.y_m)


@dataclass(frozen=True)
class Box:
    """A static rectangle: centre [m], half extents [m] along its own axes, yaw [rad]."""

    x_m: float
    y_m: float
    half_length_m: float
    half_width_m: float
    angle_rad: float = 0.0
    kind: ClassVar[str] = "box"

    def __post_init__(self) -> None:
        check_finite(self, ("x_m", "y_m", "half_length_m", "half_width_m", "angle_rad"),
                      positive=("half_length_m", "half_width_m"))  # fmt: skip

    def distances(self, x: Any, y: Any) -> np.ndarray:
        """Signed distances [m] from points ``(x, y)`` (arrays broadcast) to the surface."""
        c, s = math.cos(self.angle_rad), math.sin(self.angle_rad)
        dx, dy = np.asarray(x) - self.x_m, np.asarray(y) - self.y_m
        qx = np.abs(c * dx + s * dy) - self.half_length_m
        qy = np.abs(-s * dx + c * dy) - self.half_width_m
        outside = _norm(np.maximum(qx, 0.0), np.maximum(qy, 0.0))
        return outside + np.minimum(np.maximum(qx, qy), 0.0)

    def distance(self, x: float, y: float) -> float:
        """Signed distance [m] from ``(x, y)`` to the surface (negative inside)."""
        return float(self.distances(x, y))

    def corners(self) -> np.ndarray:
        """(4, 2) corners [m], counter-clockwise."""
        c, s = math.cos(self.angle_rad), math.sin(self.angle_rad)
        local = np.array([(1, -1), (1, 1), (-1, 1), (-1, -1)], dtype=np.float64)
        local *= (self.half_length_m, self.half_width_m)
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + (self.x_m, self.y_m)

    @property
    def bounding_radius_m(self) -> float:
        """Radius of the smallest disc about the centre that holds the shape [m]."""
        return math.hypot(self.half_length_m, self.half_width_m)

    @property
    def centre(self) -> tuple[float, float]:
        """Centre [m]."""
        return (self.x_m, self.y_m)


@dataclass(frozen=True)
class Segment:
    """A static wall from ``(ax_m, ay_m)`` to ``(bx_m, by_m)`` [m], half-thickness ``radius_m``.

    The solid is the set of points within ``radius_m`` of the segment (a capsule, as
    pymunk's segment shape).
    """

    ax_m: float
    ay_m: float
    bx_m: float
    by_m: float
    radius_m: float = 0.02
    kind: ClassVar[str] = "segment"

    def __post_init__(self) -> None:
        check_finite(self, ("ax_m", "ay_m", "bx_m", "by_m", "radius_m"), positive=("radius_m",))

    def distances(self, x: Any, y: Any) -> np.ndarray:
        """Signed distances [m] from points ``(x, y)`` (arrays broadcast) to the surface."""
        ex, ey = self.bx_m - self.ax_m, self.by_m - self.ay_m
        px, py = np.asarray(x) - self.ax_m, np.asarray(y) - self.ay_m
        length2 = ex * ex + ey * ey
        t = np.clip((px * ex + py * ey) / length2, 0.0, 1.0) if length2 > 0 else 0.0 * px
        return _norm(px - t * ex, py - t * ey) - self.radius_m

    def distance(self, x: float, y: float) -> float:
        """Signed distance [m] from ``(x, y)`` to the surface (negative inside)."""
        return float(self.distances(x, y))

    @property
    def bounding_radius_m(self) -> float:
        """Radius of the smallest disc about the centre that holds the shape [m]."""
        return 0.5 * math.hypot(self.bx_m - self.ax_m, self.by_m - self.ay_m) + self.radius_m

    @property
    def centre(self) -> tuple[float, float]:
        """Midpoint [m]."""
        return (0.5 * (self.ax_m + self.bx_m), 0.5 * (self.ay_m + self.by_m))


Obstacle = Circle | Box | Segment
"""A static obstacle."""
KINDS: dict[str, type[Circle] | type[Box] | type[Segment]] = {
    "circle": Circle, "box": Box, "segment": Segment,
}  # fmt: skip


@dataclass(frozen=True)
class MovingCircle:
    """A disc moving at constant velocity, reflected at the arena bounds.

    It passes through static obstacles: only the arena walls turn it.

    Attributes:
        x_m: Start centre x [m].
        y_m: Start centre y [m].
        radius_m: Radius [m] (> 0).
        vx_mps: Velocity x [m/s].
        vy_mps: Velocity y [m/s].
    """

    x_m: float
    y_m: float
    radius_m: float
    vx_mps: float
    vy_mps: float

    def __post_init__(self) -> None:
        check_finite(self, ("x_m", "y_m", "radius_m", "vx_mps", "vy_mps"),
                      positive=("radius_m",))  # fmt: skip
