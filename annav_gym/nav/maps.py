"""Navigation maps: arena, obstacles, start and goal, and seeded random maps.

A :class:`NavMap` is a rectangular arena (its bounds are walls) with static obstacles
(:class:`Circle`, :class:`Box`, :class:`Segment` walls), optional constant-velocity
:class:`MovingCircle` s, a start pose and a goal disc. Maps round-trip through plain JSON
dicts (:meth:`NavMap.to_json`, :meth:`NavMap.from_json`), so a scenario or a record can
name a fixed map.

:func:`random_map` draws a map of a difficulty level from a generator. The levels are
graded as the BARN challenge grades its maps (Perille et al. 2020): by obstacle density
and by how narrow the passages may get (:data:`LEVELS`); every map it returns is solvable:
start and goal are connected on the occupancy grid inflated by the robot's radius.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from annav_gym.nav.grid import connected
from annav_gym.nav.shapes import KINDS, Box, Circle, MovingCircle, Obstacle, Segment, check_finite

__all__ = [
    "CUSTOM", "DIFFICULTIES", "LEVELS", "Box", "Circle", "Level", "MovingCircle", "NavMap",
    "Obstacle", "Segment", "random_map",
]  # fmt: skip

DIFFICULTIES = ("easy", "medium", "hard")
"""Difficulty levels of the random maps, easiest first."""

CUSTOM = "custom"
"""The difficulty label of a hand-made map."""


def _numbers(value: Any, name: str, n: int) -> tuple[float, ...]:
    try:
        q = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        q = np.zeros(0)
    if q.shape != (n,) or not np.all(np.isfinite(q)) or isinstance(value, (str, bytes)):
        raise ValueError(f"NavMap.{name} must be {n} finite numbers, got {value!r}")
    return tuple(float(v) for v in q)


@dataclass(frozen=True)
class NavMap:
    """One navigation task: arena, obstacles, start pose and goal.

    Attributes:
        bounds_m: ``(xmin, ymin, xmax, ymax)`` of the arena [m]; its sides are walls.
        obstacles: Static obstacles.
        start: Start pose of the robot's axle midpoint ``(x m, y m, theta rad)``.
        goal: Goal position ``(x m, y m)``.
        goal_radius_m: The goal is reached within this distance of ``goal`` [m].
        difficulty: A level of :data:`DIFFICULTIES` or ``"custom"``.
        moving: Moving obstacles (discs reflected at the bounds).
    """

    bounds_m: tuple[float, float, float, float]
    obstacles: tuple[Obstacle, ...]
    start: tuple[float, float, float]
    goal: tuple[float, float]
    goal_radius_m: float = 0.3
    difficulty: str = CUSTOM
    moving: tuple[MovingCircle, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        bounds = _numbers(self.bounds_m, "bounds_m", 4)
        if not (bounds[2] > bounds[0] and bounds[3] > bounds[1]):
            raise ValueError(f"NavMap.bounds_m must have xmax > xmin and ymax > ymin, got {bounds}")
        object.__setattr__(self, "bounds_m", bounds)
        for name, kinds in (("obstacles", (Circle, Box, Segment)), ("moving", (MovingCircle,))):
            values = getattr(self, name)
            if isinstance(values, (str, bytes)) or not all(isinstance(o, kinds) for o in values):
                allowed = " | ".join(k.__name__ for k in kinds)
                raise ValueError(f"NavMap.{name} must be a sequence of {allowed}, got {values!r}")
            object.__setattr__(self, name, tuple(values))
        object.__setattr__(self, "start", _numbers(self.start, "start", 3))
        object.__setattr__(self, "goal", _numbers(self.goal, "goal", 2))
        for name, (px, py) in (("start", self.start[:2]), ("goal", self.goal)):
            if not (bounds[0] < px < bounds[2] and bounds[1] < py < bounds[3]):
                raise ValueError(f"NavMap.{name} {(px, py)} must lie inside bounds_m {bounds}")
        check_finite(self, ("goal_radius_m",), positive=("goal_radius_m",))
        if self.difficulty not in (*DIFFICULTIES, CUSTOM):
            raise ValueError(
                f"NavMap.difficulty must be one of {[*DIFFICULTIES, CUSTOM]}, "
                f"got {self.difficulty!r}"
            )

    def distances(self, x: Any, y: Any, bounds: bool = True) -> np.ndarray:
        """Signed distances [m] from points to the nearest static obstacle (and bound wall).

        Args:
            x: x coordinates [m] (broadcast with ``y``).
            y: y coordinates [m].
            bounds: Include the arena walls (distance to the nearest side, negative outside).
        """
        x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        best = np.full(np.broadcast_shapes(x.shape, y.shape), np.inf)
        for obstacle in self.obstacles:
            best = np.minimum(best, obstacle.distances(x, y))
        if bounds:
            x0, y0, x1, y1 = self.bounds_m
            sides = np.minimum(np.minimum(x - x0, x1 - x), np.minimum(y - y0, y1 - y))
            best = np.minimum(best, sides)
        return best

    def clearance(self, x: float, y: float) -> float:
        """Distance [m] from a point to the nearest static obstacle or wall (< 0 inside)."""
        return float(self.distances(x, y))

    def to_json(self) -> dict[str, Any]:
        """Plain dict (JSON-ready) that :meth:`from_json` turns back into this map."""
        return {
            "bounds_m": list(self.bounds_m),
            "obstacles": [{"type": o.kind, **asdict(o)} for o in self.obstacles],
            "start": list(self.start),
            "goal": list(self.goal),
            "goal_radius_m": self.goal_radius_m,
            "difficulty": self.difficulty,
            "moving": [asdict(m) for m in self.moving],
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> NavMap:
        """The map of a :meth:`to_json` dict (``ValueError`` on an unknown obstacle type)."""
        if not isinstance(data, dict):
            raise ValueError(f"NavMap.from_json needs a dict, got {data!r}")
        obstacles: list[Obstacle] = []
        for item in data.get("obstacles", ()):
            values = dict(item)
            kind = values.pop("type", None)
            if kind not in KINDS:
                raise ValueError(f"unknown obstacle type {kind!r}; valid: {sorted(KINDS)}")
            obstacles.append(KINDS[kind](**values))
        return cls(
            bounds_m=tuple(data["bounds_m"]),
            obstacles=tuple(obstacles),
            start=tuple(data["start"]),
            goal=tuple(data["goal"]),
            goal_radius_m=data.get("goal_radius_m", 0.3),
            difficulty=data.get("difficulty", CUSTOM),
            moving=tuple(MovingCircle(**m) for m in data.get("moving", ())),
        )


# ------------------------------------------------------------------ random maps
@dataclass(frozen=True)
class Level:
    """How a difficulty level draws its obstacles.

    Attributes:
        n_obstacles: Inclusive range of the number of obstacles tried.
        size_m: Range of an obstacle's radius / half length [m].
        wall_fraction: Share of the obstacles that are walls (segments).
        wall_length_m: Range of a wall's length [m].
        min_gap_m: Least free distance between two obstacles' surfaces [m] (the
            narrowest passage a level may have; a lower bound, see :func:`random_map`).
        on_path_fraction: Share of the obstacles centred near the straight line from
            start to goal (the others anywhere in the arena).
    """

    n_obstacles: tuple[int, int]
    size_m: tuple[float, float]
    wall_fraction: float
    wall_length_m: tuple[float, float]
    min_gap_m: float
    on_path_fraction: float = 0.5


LEVELS: dict[str, Level] = {
    "easy": Level((5, 7), (0.15, 0.40), 0.0, (1.0, 1.5), 1.3),
    "medium": Level((10, 13), (0.20, 0.50), 0.25, (1.0, 2.0), 0.95),
    "hard": Level((17, 21), (0.25, 0.55), 0.35, (1.2, 2.5), 0.75),
}
"""The difficulty levels: denser obstacles and narrower passages from easy to hard."""

_WALL_RADIUS_M = 0.05
SOLVABLE_RESOLUTION_M = 0.1
"""Grid of :func:`random_map`'s solvability check [m]; by :func:`~annav_gym.nav.grid.connected`
its maps are connected on every grid of resolution <= 0.07 m inflated by the robot radius."""


def _draw_obstacle(
    rng: np.random.Generator,
    level: Level,
    bounds: tuple[float, ...],
    start: tuple[float, ...],
    goal: tuple[float, ...],
) -> Obstacle:
    x0, y0, x1, y1 = bounds
    u = rng.random(8).tolist()  # one draw of every number the obstacle needs

    def between(k: int, lo: float, hi: float) -> float:
        return lo + (hi - lo) * u[k]

    if u[0] < level.on_path_fraction:  # near the straight line start -> goal
        t, off = between(1, 0.15, 0.85), between(2, -1.2, 1.2)
        dx, dy = goal[0] - start[0], goal[1] - start[1]
        norm = math.hypot(dx, dy)
        x = min(x1, max(x0, start[0] + t * dx - off * dy / norm))
        y = min(y1, max(y0, start[1] + t * dy + off * dx / norm))
    else:
        x, y = between(1, x0, x1), between(2, y0, y1)
    size, angle = between(4, *level.size_m), between(5, -math.pi, math.pi)
    if u[3] < level.wall_fraction:
        half = 0.5 * between(6, *level.wall_length_m)
        c, s = half * math.cos(angle), half * math.sin(angle)
        return Segment(x - c, y - s, x + c, y + s, _WALL_RADIUS_M)
    if u[3] < level.wall_fraction + 0.5 * (1.0 - level.wall_fraction):
        return Circle(x, y, size)
    return Box(x, y, size, size * between(7, 0.4, 1.0), angle)


def _clear_of(obstacle: Obstacle, point: tuple[float, ...], keep_m: float) -> bool:
    """Whether ``obstacle`` keeps more than ``keep_m`` from ``point`` (bounding disc first)."""
    cx, cy = obstacle.centre
    if math.hypot(point[0] - cx, point[1] - cy) - obstacle.bounding_radius_m > keep_m:
        return True
    return obstacle.distance(point[0], point[1]) > keep_m


def _gap_lower_bound(a: Obstacle, b: Obstacle) -> float:
    """A lower bound of the distance between two shapes' surfaces [m]."""
    (ax, ay), (bx, by) = a.centre, b.centre
    discs = math.hypot(ax - bx, ay - by) - a.bounding_radius_m - b.bounding_radius_m
    if discs >= 1.0:  # far apart: the bounding discs' gap is enough (and cheap)
        return discs
    return max(discs, a.distance(bx, by) - b.bounding_radius_m,
               b.distance(ax, ay) - a.bounding_radius_m)  # fmt: skip


def random_map(
    rng: np.random.Generator,
    difficulty: str = "medium",
    *,
    size_m: tuple[float, float] = (7.0, 7.0),
    robot_radius_m: float = 0.35,
    goal_radius_m: float = 0.3,
    n_moving: int = 0,
    moving_speed_mps: tuple[float, float] = (0.2, 0.5),
    max_tries: int = 50,
) -> NavMap:
    """A solvable random map of a difficulty level, drawn from ``rng`` only.

    The arena spans ``[0, size_m[0]] x [0, size_m[1]]``. Start and goal are at least 60 %
    of the shorter side apart, the start heading within 60 degrees of the goal's
    direction; obstacles keep ``robot_radius_m + 0.25`` m from both and
    ``level.min_gap_m`` from each other. A draw whose start and goal are not connected on
    the grid inflated by ``robot_radius_m`` (:func:`~annav_gym.nav.grid.connected` on the
    :data:`SOLVABLE_RESOLUTION_M` grid) is drawn again.

    Args:
        rng: The only source of randomness (same state, same map).
        difficulty: A level of :data:`DIFFICULTIES`.
        size_m: Arena width and height [m].
        robot_radius_m: The robot's inflated radius [m] (see
            :func:`annav_gym.nav.grid.robot_radius_m`).
        goal_radius_m: Goal tolerance of the map [m].
        n_moving: Number of moving discs (placed at least 1.5 m from the start).
        moving_speed_mps: Range of their speeds [m/s].
        max_tries: Draws before giving up.

    Raises:
        ValueError: An unknown difficulty, bad sizes, or no solvable map in ``max_tries``.
    """
    if difficulty not in LEVELS:
        raise ValueError(f"difficulty must be one of {list(DIFFICULTIES)}, got {difficulty!r}")
    w, h = (float(v) for v in _numbers(size_m, "size_m", 2))
    if min(w, h) < 8.0 * robot_radius_m or not (0.0 < robot_radius_m < 1.0):
        raise ValueError(f"size_m {size_m!r} must exceed 8 robot radii ({robot_radius_m!r} m)")
    if not (isinstance(n_moving, int) and 0 <= n_moving <= 32):
        raise ValueError(f"n_moving must be an int in [0, 32], got {n_moving!r}")
    level = LEVELS[difficulty]
    bounds = (0.0, 0.0, w, h)
    keep_m = robot_radius_m + 0.25
    for _ in range(max_tries):
        start, goal = _draw_start_goal(rng, bounds, robot_radius_m)
        obstacles: list[Obstacle] = []
        for _ in range(int(rng.integers(level.n_obstacles[0], level.n_obstacles[1] + 1))):
            for _attempt in range(40):
                obstacle = _draw_obstacle(rng, level, bounds, start, goal)
                if (_clear_of(obstacle, start, keep_m) and _clear_of(obstacle, goal, keep_m)
                        and all(_gap_lower_bound(obstacle, o) >= level.min_gap_m
                                for o in obstacles)):  # fmt: skip
                    obstacles.append(obstacle)
                    break
        moving = _draw_moving(rng, bounds, start, n_moving, moving_speed_mps)
        nav_map = NavMap(bounds, tuple(obstacles), start, goal, goal_radius_m, difficulty, moving)
        if connected(nav_map, robot_radius_m, SOLVABLE_RESOLUTION_M):
            return nav_map
    raise ValueError(f"no solvable {difficulty!r} map in {max_tries} draws for size {size_m!r}")


def _draw_start_goal(
    rng: np.random.Generator, bounds: tuple[float, ...], robot_radius_m: float
) -> tuple[tuple[float, float, float], tuple[float, float]]:
    x0, y0, x1, y1 = bounds
    margin = robot_radius_m + 0.3
    lo, hi = np.array([x0 + margin, y0 + margin]), np.array([x1 - margin, y1 - margin])
    far = 0.6 * min(x1 - x0, y1 - y0)
    while True:  # terminates: the opposite corners are sqrt(2) * (side - 2 margin) apart
        s, g = rng.uniform(lo, hi), rng.uniform(lo, hi)
        if math.hypot(*(g - s)) >= far:
            break
    heading = math.atan2(g[1] - s[1], g[0] - s[0]) + float(rng.uniform(-math.pi / 3, math.pi / 3))
    return (float(s[0]), float(s[1]), heading), (float(g[0]), float(g[1]))


def _draw_moving(
    rng: np.random.Generator,
    bounds: tuple[float, ...],
    start: tuple[float, float, float],
    n: int,
    speed_mps: tuple[float, float],
) -> tuple[MovingCircle, ...]:
    x0, y0, x1, y1 = bounds
    out: list[MovingCircle] = []
    while len(out) < n:
        r = float(rng.uniform(0.15, 0.3))
        x, y = float(rng.uniform(x0 + r, x1 - r)), float(rng.uniform(y0 + r, y1 - r))
        speed, direction = float(rng.uniform(*speed_mps)), float(rng.uniform(-math.pi, math.pi))
        if math.hypot(x - start[0], y - start[1]) - r >= 1.5:
            out.append(MovingCircle(x, y, r, speed * math.cos(direction),
                                    speed * math.sin(direction)))  # fmt: skip
    return tuple(out)
