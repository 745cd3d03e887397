"""Navigation among obstacles: maps, occupancy grids and the navigation environments.

``annav/Navigation-v0`` and ``annav/NavigationRandom-v0`` (registered by ``annav_gym``) are
:class:`~annav_gym.nav.env.NavigationEnv`; their native vector env is
:class:`~annav_gym.nav.vector.NavigationVectorEnv`. Modules, lowest first: ``shapes``
(obstacles), ``grid`` (occupancy grids), ``maps`` (:class:`NavMap`, :func:`random_map`),
``sensor`` (beam layout and noise), ``config``, ``kernel`` (numba: ray caster, clearance,
observation, reward), ``scene`` (maps in pymunk and in the kernel's arrays), ``task``,
``core``, ``env``, ``vector``, ``render``.
"""

from annav_gym.nav.config import NavigationConfig, NavRewardWeights
from annav_gym.nav.grid import OccupancyGrid, connected, occupancy_grid, robot_radius_m
from annav_gym.nav.maps import DIFFICULTIES, LEVELS, NavMap, random_map
from annav_gym.nav.sensor import RangeSensor
from annav_gym.nav.shapes import Box, Circle, MovingCircle, Obstacle, Segment

__all__ = [
    "DIFFICULTIES", "LEVELS", "Box", "Circle", "MovingCircle", "NavMap", "NavRewardWeights",
    "NavigationConfig", "Obstacle", "OccupancyGrid", "RangeSensor", "Segment", "connected",
    "occupancy_grid", "random_map", "robot_radius_m",
]  # fmt: skip
