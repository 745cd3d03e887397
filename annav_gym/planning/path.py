"""``PlannedPath``: a planned curve and its speed profile as a tracking ``Trajectory``.

It gives the reference posture, velocities and their derivatives at any time, as the
analytic families do, so every tracking agent follows it unchanged. Three phases:

1. an optional turn on the spot from the robot's heading to the curve's start tangent
   (``v = 0``; ``w`` ramps at ``alpha_max`` up to ``w_max`` and down again);
2. the curve, at the speed profile's ``v(t)``: ``w = kappa v`` and
   ``dw = (dkappa/ds) v^2 + kappa dv``;
3. after its end, the last posture held at rest.

Unlike the closed-loop families, ``v`` is 0 in phases 1 and 3: it is a reference for the
navigation trackers (:mod:`agents.nav`), not for ``annav/Tracking-v0`` (which asks for
``v_r > 0`` throughout).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from annav_gym.planning.smoothing import SmoothCurve
from annav_gym.planning.speed import SpeedProfile
from annav_gym.trajectories.base import ReferenceSample, _check_times


@dataclass(frozen=True)
class TurnInPlace:
    """A rest-to-rest turn on the spot of ``angle_rad`` (signed) with a trapezoidal rate.

    Attributes:
        angle_rad: Signed turn [rad].
        w_max_radps: Peak rate [rad/s].
        alpha_max_radps2: Angular acceleration [rad/s^2].
    """

    angle_rad: float
    w_max_radps: float
    alpha_max_radps2: float

    @property
    def peak_radps(self) -> float:
        """Peak rate reached (the triangle's apex for short turns) [rad/s]."""
        return min(self.w_max_radps, math.sqrt(abs(self.angle_rad) * self.alpha_max_radps2))

    @property
    def duration_s(self) -> float:
        """Time of the turn [s]."""
        peak = self.peak_radps
        if peak == 0.0:
            return 0.0
        return abs(self.angle_rad) / peak + peak / self.alpha_max_radps2

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Angle turned [rad], rate [rad/s] and angular acceleration [rad/s^2] at ``t``."""
        peak, alpha, total = self.peak_radps, self.alpha_max_radps2, self.duration_s
        sign = math.copysign(1.0, self.angle_rad)
        t = np.clip(t, 0.0, total)
        ramp = peak / alpha
        up, down = t < ramp, t > total - ramp
        rate = np.where(up, alpha * t, np.where(down, alpha * (total - t), peak))
        acc = np.where(up, alpha, np.where(down, -alpha, 0.0))
        td = total - t
        angle = np.where(
            up,
            0.5 * alpha * t * t,
            np.where(
                down,
                abs(self.angle_rad) - 0.5 * alpha * td * td,
                0.5 * peak * ramp + peak * (t - ramp),
            ),
        )
        acc = np.where(t >= total, 0.0, acc)
        return sign * angle, sign * rate, sign * acc


@dataclass(frozen=True, eq=False)
class PlannedPath:
    """A planned path as a :class:`~annav_gym.trajectories.Trajectory` (time 0 = plan time).

    Attributes:
        start_pose: (x m, y m, theta rad) of the robot when it was planned.
        curve: The smoothed curve (:class:`~annav_gym.planning.smoothing.SmoothCurve`).
        profile: Its speed profile over the curve's dense nodes.
        turn: The turn on the spot before the curve (``None``: none).
    """

    start_pose: tuple[float, float, float]
    curve: SmoothCurve
    profile: SpeedProfile
    turn: TurnInPlace | None = None

    @property
    def turn_s(self) -> float:
        """Duration of the turn on the spot [s]."""
        return 0.0 if self.turn is None else self.turn.duration_s

    @property
    def duration_s(self) -> float:
        """Time to the end of the curve [s]."""
        return self.turn_s + self.profile.duration_s

    @property
    def length_m(self) -> float:
        """Arc length of the curve [m]."""
        return self.curve.length_m

    def points(self, spacing_m: float = 0.05) -> np.ndarray:
        """(n, 2) points along the curve every ~``spacing_m`` (for drawing) [m]."""
        n = max(2, int(math.ceil(self.length_m / spacing_m)) + 1)
        u = self.curve.u_of_s(np.linspace(0.0, self.length_m, n))
        return np.asarray(self.curve.spline(u), dtype=np.float64)

    def sample(self, t: npt.ArrayLike) -> ReferenceSample:
        """The reference at times ``t`` [s] since the plan (scalar or 1-D, each >= 0)."""
        times = _check_times(t)
        n = len(times)
        x, y = np.empty(n), np.empty(n)
        theta, v, w = np.empty(n), np.zeros(n), np.zeros(n)
        dv, dw = np.zeros(n), np.zeros(n)
        t_turn = self.turn_s
        turning = times < t_turn
        if self.turn is not None and np.any(turning):
            angle, rate, acc = self.turn.at(times[turning])
            x[turning], y[turning] = self.start_pose[0], self.start_pose[1]
            theta[turning] = self.start_pose[2] + angle
            w[turning], dw[turning] = rate, acc
        on = ~turning
        if np.any(on):
            tau = times[on] - t_turn
            s, speed, acc = self.profile.at(tau)
            moving = tau < self.profile.duration_s
            p, heading, kappa, dkappa = self.curve.geometry(self.curve.u_of_s(s))
            x[on], y[on], theta[on] = p[:, 0], p[:, 1], heading
            v[on] = np.where(moving, speed, 0.0)
            dv[on] = np.where(moving, acc, 0.0)
            w[on] = kappa * v[on]
            dw[on] = np.where(moving, dkappa * speed**2 + kappa * acc, 0.0)
        theta = (theta + np.pi) % (2.0 * np.pi) - np.pi
        return ReferenceSample(times, x, y, theta, v, w, dv, dw)
