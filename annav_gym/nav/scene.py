"""Each robot's map in the physics and in the kernel's arrays.

:class:`Scene` puts robot ``i``'s :class:`~annav_gym.nav.maps.NavMap` into the shared
pymunk Space of a :class:`~annav_gym.physics.DiffDriveWorld` as static shapes (circles,
boxes as polygons, walls as segments, the arena sides as four segments whose inner surface
is the bound, moving discs as circles moved every control step) and into the primitive
arrays of :mod:`annav_gym.nav.kernel`. The robots of a vector env share the Space but each
touches only its own map: robot ``k`` and its obstacles share the shape-filter category
``k mod 32`` (so pymunk skips most pairs of a robot and another robot's obstacles before
it tests them), a contact that remains between robot ``k`` and another robot's obstacle
is ignored (``arbiter.process_collision = False``), one with its own sets ``collided[k]``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pymunk

from annav_gym.nav.maps import NavMap
from annav_gym.nav.shapes import Box, Circle, Obstacle, Segment
from annav_gym.physics.world import ROBOT_COLLISION_TYPE, DiffDriveWorld

OBSTACLE_COLLISION_TYPE = 3
"""pymunk collision type of the navigation obstacles."""
BOUND_RADIUS_M = 0.05
"""Half-thickness of the arena's side walls [m] (they lie outside the bounds)."""


def primitives(obstacles: tuple[Obstacle, ...]) -> tuple[list[tuple[float, ...]], list[np.ndarray]]:
    """Discs ``(cx, cy, r)`` and convex CCW quads (4, 2) whose union is the obstacles' solid."""
    discs: list[tuple[float, ...]] = []
    quads: list[np.ndarray] = []
    for o in obstacles:
        if isinstance(o, Circle):
            discs.append((o.x_m, o.y_m, o.radius_m))
        elif isinstance(o, Box):
            quads.append(o.corners())
        else:
            discs += [(o.ax_m, o.ay_m, o.radius_m), (o.bx_m, o.by_m, o.radius_m)]
            ex, ey = o.bx_m - o.ax_m, o.by_m - o.ay_m
            length = math.hypot(ex, ey)
            if length > 0.0:
                nx, ny = -ey / length * o.radius_m, ex / length * o.radius_m
                a, b = (o.ax_m, o.ay_m), (o.bx_m, o.by_m)
                corners = [(a[0] - nx, a[1] - ny), (b[0] - nx, b[1] - ny),
                           (b[0] + nx, b[1] + ny), (a[0] + nx, a[1] + ny)]  # fmt: skip
                quads.append(np.array(corners))
    return discs, quads


def _filter(i: int, group: int = 0) -> pymunk.ShapeFilter:
    """Shape filter of robot ``i``'s shapes: its category bucket, ``i mod 32``."""
    bit = 1 << (i % 32)
    return pymunk.ShapeFilter(group=group, categories=bit, mask=bit)


def _grow(a: np.ndarray, k: int) -> np.ndarray:
    """``a`` (N, K, ...) with at least ``k`` slots along axis 1 (zero padded)."""
    if a.shape[1] >= k:
        return a
    out = np.zeros((a.shape[0], max(k, 2 * a.shape[1]), *a.shape[2:]))
    out[:, : a.shape[1]] = a
    return out


class Scene:
    """The maps of N robots: pymunk shapes and the kernel's primitive arrays.

    Args:
        world: The physics (made with ``collision_shapes=True``).
    """

    def __init__(self, world: DiffDriveWorld) -> None:
        self.world = world
        n = world.n
        self.maps: list[NavMap | None] = [None] * n
        self.goal = np.zeros((n, 3))
        self.bounds = np.zeros((n, 4))
        self.circles = np.zeros((n, 4, 3))
        self.n_circles = np.zeros(n, dtype=np.int64)
        self.n_static_circles = np.zeros(n, dtype=np.int64)
        self.quads = np.zeros((n, 4, 8))
        self.quad_disc = np.zeros((n, 4, 3))
        self.n_quads = np.zeros(n, dtype=np.int64)
        self.moving = [np.zeros((0, 5)) for _ in range(n)]  # [x, y, r, vx, vy] per disc
        self.any_moving = False
        self._moving_shapes: list[list[pymunk.Circle]] = [[] for _ in range(n)]
        self._shapes: list[list[pymunk.Shape]] = [[] for _ in range(n)]
        self._owner: dict[pymunk.Shape, int] = {}
        self._robot_of = world._shapes
        for shape, k in self._robot_of.items():
            shape.filter = _filter(k, group=shape.filter.group)
        world.space.on_collision(ROBOT_COLLISION_TYPE, OBSTACLE_COLLISION_TYPE, begin=self._on_hit)

    def __getstate__(self) -> dict[str, Any]:
        """The world, the maps and the moving discs' state (pymunk shapes are rebuilt)."""
        return {"world": self.world, "maps": self.maps, "moving": self.moving}

    def __setstate__(self, state: dict[str, Any]) -> None:
        Scene.__init__(self, state["world"])
        for i, nav_map in enumerate(state["maps"]):
            if nav_map is not None:
                self.set_map(i, nav_map)
                self.moving[i] = state["moving"][i]
                self.advance(0.0, [i])  # (places the shapes and discs where they were)

    def _on_hit(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        a, b = arbiter.shapes
        robot, obstacle = (a, b) if a in self._robot_of else (b, a)
        k = self._robot_of[robot]
        if self._owner.get(obstacle) == k:
            self.world.collided[k] = True
        else:
            arbiter.process_collision = False

    def _add(self, i: int, shape: pymunk.Shape) -> None:
        shape.collision_type = OBSTACLE_COLLISION_TYPE
        shape.filter = _filter(i)
        shape.friction = 0.5
        self.world.space.add(shape)
        self._shapes[i].append(shape)
        self._owner[shape] = i

    def set_map(self, i: int, nav_map: NavMap) -> None:
        """Robot ``i``'s map from now on (its old shapes leave the Space)."""
        space, static = self.world.space, self.world.space.static_body
        for shape in self._shapes[i]:
            space.remove(shape)
            del self._owner[shape]
        self._shapes[i], self._moving_shapes[i] = [], []
        self.maps[i] = nav_map
        x0, y0, x1, y1 = nav_map.bounds_m
        self.bounds[i] = nav_map.bounds_m
        self.goal[i] = (*nav_map.goal, nav_map.goal_radius_m)
        r = BOUND_RADIUS_M
        for a, b in (
            ((x0 - r, y0 - r), (x1 + r, y0 - r)),
            ((x1 + r, y0 - r), (x1 + r, y1 + r)),
            ((x1 + r, y1 + r), (x0 - r, y1 + r)),
            ((x0 - r, y1 + r), (x0 - r, y0 - r)),
        ):
            self._add(i, pymunk.Segment(static, a, b, r))  # fmt: skip
        for o in nav_map.obstacles:
            if isinstance(o, Circle):
                self._add(i, pymunk.Circle(static, o.radius_m, (o.x_m, o.y_m)))
            elif isinstance(o, Box):
                self._add(i, pymunk.Poly(static, [tuple(p) for p in o.corners()]))
            elif isinstance(o, Segment):
                self._add(i, pymunk.Segment(static, (o.ax_m, o.ay_m), (o.bx_m, o.by_m), o.radius_m))
        discs, quads = primitives(nav_map.obstacles)
        moving = np.array([(m.x_m, m.y_m, m.radius_m, m.vx_mps, m.vy_mps) for m in nav_map.moving])
        self.moving[i] = moving.reshape(-1, 5)
        self.any_moving = any(len(m) for m in self.moving)
        for m in nav_map.moving:
            shape = pymunk.Circle(static, m.radius_m, (m.x_m, m.y_m))
            self._add(i, shape)
            self._moving_shapes[i].append(shape)
        n_disc = len(discs) + len(nav_map.moving)
        self.circles = _grow(self.circles, n_disc)
        self.circles[i, : len(discs)] = np.array(discs).reshape(-1, 3)
        self.circles[i, len(discs) : n_disc] = self.moving[i][:, :3]
        self.n_static_circles[i], self.n_circles[i] = len(discs), n_disc
        self.quads, self.quad_disc = (
            _grow(self.quads, len(quads)),
            _grow(self.quad_disc, len(quads)),
        )
        for j, q in enumerate(quads):
            centre = q.mean(axis=0)
            self.quads[i, j] = q.ravel()
            self.quad_disc[i, j] = (*centre, float(np.max(np.hypot(*(q - centre).T))))
        self.n_quads[i] = len(quads)

    def advance(self, dt: float, rows: range | list[int] | None = None) -> None:
        """Move every robot's moving discs by ``dt`` [s] (reflected at its bounds)."""
        if not self.any_moving:
            return
        for i in range(self.world.n) if rows is None else rows:
            m = self.moving[i]
            if not len(m):
                continue
            x0, y0, x1, y1 = self.bounds[i]
            for axis, lo, hi in ((0, x0, x1), (1, y0, y1)):
                p = m[:, axis] + dt * m[:, 3 + axis]
                low, high = lo + m[:, 2], hi - m[:, 2]
                below, above = p < low, p > high
                p = np.where(below, 2 * low - p, np.where(above, 2 * high - p, p))
                m[:, 3 + axis] = np.where(below | above, -m[:, 3 + axis], m[:, 3 + axis])
                m[:, axis] = p
            first = self.n_static_circles[i]
            self.circles[i, first : first + len(m)] = m[:, :3]
            for shape, (x, y) in zip(self._moving_shapes[i], m[:, :2], strict=True):
                shape.unsafe_set_offset((float(x), float(y)))
                self.world.space.reindex_shape(shape)
