"""The planar range sensor: beam layout and noise (the ray caster is in :mod:`.kernel`).

``n_beams`` beams fan out from a point ``offset_m`` ahead of the axle midpoint, spread
evenly over ``fov_rad`` about the heading (a full turn: ``n_beams`` directions ``2 pi / n``
apart starting behind the robot; less: from ``-fov / 2`` to ``+fov / 2`` inclusive). Each
beam reads the distance to the first obstacle or wall along it, at most ``range_m``.
Noise (off by default): additive Gaussian ``N(0, noise_std_m^2)`` per beam, and each beam
dropped (reads ``range_m``, as a return-less lidar beam) with probability ``dropout``;
the reading is clipped to ``[0, range_m]``. Noise draws come from the robot's generator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MAX_BEAMS = 1024
"""Most beams a sensor may have."""


@dataclass(frozen=True)
class RangeSensor:
    """Beam layout and noise of the range sensor.

    Attributes:
        n_beams: Number of beams (1 to :data:`MAX_BEAMS`).
        range_m: Longest reading [m].
        fov_rad: Angular field of view (0, 2 pi] [rad].
        offset_m: Sensor position ahead of the axle midpoint along the heading [m].
        noise_std_m: Standard deviation of the additive range noise [m] (>= 0).
        dropout: Probability that a beam returns nothing (reads ``range_m``), in [0, 1].
    """

    n_beams: int = 32
    range_m: float = 4.0
    fov_rad: float = 2.0 * math.pi
    offset_m: float = 0.0
    noise_std_m: float = 0.0
    dropout: float = 0.0

    def __post_init__(self) -> None:
        n = self.n_beams
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= MAX_BEAMS:
            raise ValueError(f"RangeSensor.n_beams must be an int in [1, {MAX_BEAMS}], got {n!r}")
        object.__setattr__(self, "n_beams", int(n))
        checks = (
            ("range_m", lambda v: v > 0, "> 0 m"),
            ("fov_rad", lambda v: 0 < v <= 2 * math.pi + 1e-12, "in (0, 2 pi] rad"),
            ("offset_m", lambda v: abs(v) <= 10.0, "within +/- 10 m"),
            ("noise_std_m", lambda v: v >= 0, ">= 0 m"),
            ("dropout", lambda v: 0 <= v <= 1, "in [0, 1]"),
        )
        for name, ok, allowed in checks:
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, (int, float, np.floating))
                    or not math.isfinite(value) or not ok(value)):  # fmt: skip
                raise ValueError(f"RangeSensor.{name} must be {allowed}, got {value!r}")
            object.__setattr__(self, name, float(value))

    @property
    def noisy(self) -> bool:
        """Whether readings carry noise or dropouts."""
        return self.noise_std_m > 0 or self.dropout > 0

    def angles(self) -> np.ndarray:
        """(n_beams,) beam directions relative to the heading [rad], counter-clockwise."""
        n, fov = self.n_beams, self.fov_rad
        if fov >= 2 * math.pi - 1e-12:
            return -math.pi + 2 * math.pi * np.arange(n) / n
        if n == 1:
            return np.zeros(1)
        return -0.5 * fov + fov * np.arange(n) / (n - 1)

    def draw_noise(self, rng: np.random.Generator, out: np.ndarray) -> None:
        """Fill ``out`` (n_beams,) with additive noise [m]; NaN marks a dropped beam.

        Draws ``n_beams`` normals (if ``noise_std_m > 0``), then ``n_beams`` uniforms (if
        ``dropout > 0``), in that order.
        """
        if self.noise_std_m > 0:
            out[:] = rng.normal(0.0, self.noise_std_m, self.n_beams)
        else:
            out[:] = 0.0
        if self.dropout > 0:
            out[rng.random(self.n_beams) < self.dropout] = np.nan
