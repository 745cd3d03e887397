"""Planning for navigation: A*, smoothing, speed profile, and the path as a ``Trajectory``.

Pure numpy/scipy, no environment: the planner reads a
:class:`~annav_gym.planning.clearance.ClearanceMap` (from an occupancy grid or a map's
signed distances) and returns a :class:`~annav_gym.planning.path.PlannedPath`, a
:class:`~annav_gym.trajectories.Trajectory` every tracking agent can follow.
"""

from __future__ import annotations

from annav_gym.planning.astar import astar, octile, path_cost
from annav_gym.planning.clearance import ClearanceMap
from annav_gym.planning.path import PlannedPath, TurnInPlace
from annav_gym.planning.planner import (
    PlannerConfig,
    grid_path,
    plan_path,
    shortest_path_length,
)
from annav_gym.planning.smoothing import SmoothCurve, fit_spline, shortcut, smooth
from annav_gym.planning.speed import SpeedLimits, SpeedProfile, speed_profile

__all__ = [
    "ClearanceMap",
    "PlannedPath",
    "PlannerConfig",
    "SmoothCurve",
    "SpeedLimits",
    "SpeedProfile",
    "TurnInPlace",
    "astar",
    "fit_spline",
    "grid_path",
    "octile",
    "path_cost",
    "plan_path",
    "shortcut",
    "shortest_path_length",
    "smooth",
    "speed_profile",
]
