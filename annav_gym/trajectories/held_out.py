"""Reference families held out of training: the test split's curves (suite ``v2``).

They are registered in :data:`annav_gym.trajectories.TRAJECTORIES` (built by name like any
family) but not in ``RANDOM_FAMILIES``, so ``annav/TrackingRandom-v0``, on which the shipped
RL policies are trained, never draws them: an agent meets them first in the test split.

* :class:`Lissajous`: ``x = A sin(3 W t + pi/2)``, ``y = B sin(2 W t)``, a closed curve
  whose curvature changes sign six times a period (no training family does that).
* :class:`LaneChange`: straight driving at constant forward speed with smooth lane
  changes of width ``width`` (quintic smoothstep, C2), each over ``change_length``, with
  ``hold_length`` of straight lane in between.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from annav_gym.trajectories.base import Derivatives, ParametricCurve, _curve
from annav_gym.trajectories.families import _check, _positive


def _lissajous_mean_speed_factor(a: float, b: float, n: int = 4096) -> float:
    """Mean of ``sqrt((3 a cos(3u + pi/2))^2 + (2 b cos 2u)^2)`` over one period of ``u``."""
    u = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return float(np.mean(np.hypot(3 * a * np.cos(3 * u + math.pi / 2), 2 * b * np.cos(2 * u))))


@dataclass(frozen=True)
class Lissajous(ParametricCurve):
    """A 3:2 Lissajous curve; ``W`` is chosen so that the mean speed is ``speed``.

    The speed never vanishes: ``cos(3u + pi/2) = -sin 3u`` and ``cos 2u`` have no common
    zero. The curve is placed so it starts at ``origin`` moving along ``heading``.

    Attributes:
        half_width: ``A`` (m), > 0.
        half_height: ``B`` (m), > 0.
        speed: Mean speed over one period (m/s), > 0.
        origin, heading: Start position (m) and direction of travel (rad) at ``t = 0``.
        angular_rate: Derived ``W`` (rad/s).
    """

    half_width: float = 2.0
    half_height: float = 1.5
    speed: float = 0.5
    origin: tuple[float, float] = (0.0, 0.0)
    heading: float = 0.0
    angular_rate: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        _check(self, "half_width", "> 0 m", _positive)
        _check(self, "half_height", "> 0 m", _positive)
        _check(self, "speed", "> 0 m/s", _positive)
        self._check_placement()
        factor = _lissajous_mean_speed_factor(self.half_width, self.half_height)
        object.__setattr__(self, "angular_rate", self.speed / factor)

    def local_derivatives(self, t: np.ndarray) -> Derivatives:
        """Return the curve's position and its first three time derivatives."""
        a, b, om = self.half_width, self.half_height, self.angular_rate
        ph = 3 * om * t + math.pi / 2
        s3, c3, s2, c2 = np.sin(ph), np.cos(ph), np.sin(2 * om * t), np.cos(2 * om * t)
        k3, k2 = 3 * om, 2 * om
        xs = [a * s3, a * k3 * c3, -a * k3**2 * s3, -a * k3**3 * c3]
        ys = [b * s2, b * k2 * c2, -b * k2**2 * s2, -b * k2**3 * c2]
        return _curve(xs, ys, t)


@dataclass(frozen=True)
class LaneChange(ParametricCurve):
    """Lane changes on a straight road at constant forward speed ``speed``.

    Along the road ``x = speed t``; across it the robot holds a lane for ``hold_length``,
    then moves ``width`` to the other lane over ``change_length`` with the quintic
    smoothstep ``s(q) = 10 q^3 - 15 q^4 + 6 q^5`` (zero slope and curvature at both ends),
    and back, periodically.

    Attributes:
        width: Lateral distance between the lanes (m), > 0.
        change_length: Road length of one lane change (m), > 0.
        hold_length: Road length in a lane between changes (m), >= 0.
        speed: Forward speed along the road (m/s), > 0.
        origin, heading: Start position (m) and road direction (rad).
    """

    width: float = 0.5
    change_length: float = 3.0
    hold_length: float = 2.0
    speed: float = 0.8
    origin: tuple[float, float] = (0.0, 0.0)
    heading: float = 0.0

    def __post_init__(self) -> None:
        _check(self, "width", "> 0 m", _positive)
        _check(self, "change_length", "> 0 m", _positive)
        _check(self, "hold_length", ">= 0 m", lambda v: math.isfinite(v) and v >= 0)
        _check(self, "speed", "> 0 m/s", _positive)
        self._check_placement()

    def local_derivatives(self, t: np.ndarray) -> Derivatives:
        """Return the road position and its derivatives (piecewise, C2 in time)."""
        v, w, c, h = self.speed, self.width, self.change_length, self.hold_length
        x = v * t
        period = 2.0 * (h + c)
        s = np.mod(x, period)
        # hold (up: lane 0), change up, hold (lane 1), change down
        q_up = np.clip((s - h) / c, 0.0, 1.0)
        q_down = np.clip((s - 2 * h - c) / c, 0.0, 1.0)
        moving_up = (s > h) & (s < h + c)
        moving_down = s > 2 * h + c
        y = w * (_step(q_up) - _step(q_down))
        dq = v / c  # dq/dt while changing
        sign = np.where(moving_up, 1.0, np.where(moving_down, -1.0, 0.0))
        q = np.where(moving_up, q_up, q_down)
        y1 = sign * w * dq * _step_d1(q)
        y2 = sign * w * dq**2 * _step_d2(q)
        y3 = sign * w * dq**3 * _step_d3(q)
        zeros = np.zeros_like(x)
        xs = [x, v + zeros, zeros, zeros]
        return _curve(xs, [y, y1, y2, y3], t)


def _step(q: np.ndarray) -> np.ndarray:
    return q**3 * (10.0 - 15.0 * q + 6.0 * q**2)


def _step_d1(q: np.ndarray) -> np.ndarray:
    return 30.0 * q**2 * (1.0 - q) ** 2


def _step_d2(q: np.ndarray) -> np.ndarray:
    return 60.0 * q * (1.0 - q) * (1.0 - 2.0 * q)


def _step_d3(q: np.ndarray) -> np.ndarray:
    return 60.0 * (1.0 - 6.0 * q + 6.0 * q**2)
