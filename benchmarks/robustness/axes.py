"""The perturbation axes of ``annav-bench robustness``: magnitude -> environment.

An :class:`Axis` turns one scalar magnitude (0 = the nominal robot) into a
:class:`~annav_gym.envs.TrackingConfig` derived from the sweep's base environment, and
fixes the grid of magnitudes the search may visit (:class:`Ladder`): index 0 is the
nominal, the bracketing indices grow the magnitude geometrically (doubling), and a
bisection between two grid points stops when they are neighbours, so an axis's grid step is
its tolerance. Wide axes have a geometric grid (``per_doubling`` points per doubling: a
relative tolerance of ``2 ** (1 / per_doubling) - 1``), bounded ones a linear grid (an
absolute tolerance of one step).

The axes and the v1 scenarios they generalise (a margin can be read against them):

=============  =====================================================  =================
axis           magnitude m                                            v1 scenario at
=============  =====================================================  =================
payload        extra mass from the start [kg]                         payload-x2: 9
motor-wear     Kt x (1 - m), R x (1 + 1.5 m) [-]                      motor-wear: 0.2
friction       friction coefficient x (1 - m) [-]                     low-friction: 0.7
push           force of 0.2 s shoves at 1/4, 1/2, 3/4 of the episode  push: 80
               (random directions) [N]
sensor-noise   scale of the stds (1 cm, 0.01 rad, 0.1 rad/s) [-]      sensor-noise: 1
delay          actuation delay [control steps of 20 ms]               (none)
payload-jump   payload added at half the episode [kg]                 payload-jump: 9
=============  =====================================================  =================
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

from annav_gym.envs.config import TrackingConfig
from annav_gym.perturbations import (
    ParameterChange,
    Push,
    SensorNoise,
)

WEAR_R_PER_KT = 1.5
"""Resistance rise per unit torque-constant loss of the motor-wear axis (v1 ``motor-wear``:
Kt -20 %, R +30 %)."""
PUSH_DURATION_S = 0.2
"""Duration of each shove of the push axis [s] (v1 ``push``)."""
PUSH_FRACTIONS = (0.25, 0.5, 0.75)
"""When the shoves of the push axis come, as fractions of the episode."""
JUMP_FRACTION = 0.5
"""When the payload jump comes, as a fraction of the episode."""
NOISE_UNIT = SensorNoise(0.01, 0.01, 0.1)
"""The sensor noise of magnitude 1 (v1 ``sensor-noise``): [m, rad, rad/s]."""


@dataclass(frozen=True)
class Ladder:
    """The grid of magnitudes one search may visit.

    Attributes:
        magnitudes: Increasing magnitudes; ``magnitudes[0] == 0`` is the nominal.
        bracket: Increasing grid indices (>= 1) tried in turn until one fails; the last
            is the axis maximum ``len(magnitudes) - 1``.
    """

    magnitudes: tuple[float, ...]
    bracket: tuple[int, ...]

    def __post_init__(self) -> None:
        m, b = self.magnitudes, self.bracket
        if len(m) < 2 or m[0] != 0.0 or any(not math.isfinite(x) for x in m):
            raise ValueError(f"Ladder.magnitudes must be finite, start at 0, have >= 2, got {m}")
        if any(hi <= lo for lo, hi in zip(m, m[1:], strict=False)):
            raise ValueError(f"Ladder.magnitudes must increase strictly, got {m}")
        if (
            not b
            or b[0] < 1
            or b[-1] != len(m) - 1
            or any(hi <= lo for lo, hi in zip(b, b[1:], strict=False))
        ):
            raise ValueError(
                f"Ladder.bracket must be increasing indices in [1, {len(m) - 1}] ending at "
                f"{len(m) - 1}, got {b}"
            )

    @property
    def top(self) -> int:
        """Index of the axis maximum."""
        return len(self.magnitudes) - 1


def linear_ladder(step: float, maximum: float) -> Ladder:
    """Grid ``0, step, 2 step, ... <= maximum``; bracketing doubles the index (1, 2, 4, ...).

    Raises:
        ValueError: ``step`` or ``maximum`` not positive, or ``maximum < step``.
    """
    if not (step > 0 and maximum >= step and math.isfinite(maximum)):
        raise ValueError(f"linear_ladder needs 0 < step <= maximum, got {step!r}, {maximum!r}")
    n = int(math.floor(maximum / step + 1e-9))
    mags = tuple([0.0] + [round(i * step, 10) for i in range(1, n + 1)])
    doubling = [1 << k for k in range(n.bit_length()) if (1 << k) < n]
    return Ladder(mags, (*doubling, n))


def log_ladder(first: float, maximum: float, per_doubling: int) -> Ladder:
    """Geometric grid: 0, then ``first * 2 ** (j / per_doubling)`` up to ``maximum``.

    The magnitudes are rounded to 4 significant digits and ``maximum`` is the last point;
    bracketing doubles the magnitude (every ``per_doubling``-th point).

    Raises:
        ValueError: ``first`` not positive, ``maximum < first`` or ``per_doubling < 1``.
    """
    if not (first > 0 and maximum >= first and math.isfinite(maximum)):
        raise ValueError(f"log_ladder needs 0 < first <= maximum, got {first!r}, {maximum!r}")
    if not (isinstance(per_doubling, int) and per_doubling >= 1):
        raise ValueError(f"log_ladder per_doubling must be an int >= 1, got {per_doubling!r}")
    mags = [0.0]
    j = 0
    while (v := float(f"{first * 2.0 ** (j / per_doubling):.4g}")) < maximum * (1 - 1e-9):
        mags.append(v)
        j += 1
    mags.append(float(maximum))
    bracket = [1 + k for k in range(0, len(mags) - 2, per_doubling)]
    return Ladder(tuple(mags), (*bracket, len(mags) - 1))


Apply = Callable[[TrackingConfig, float, float], TrackingConfig]


@dataclass(frozen=True)
class Axis:
    """One perturbation axis.

    Attributes:
        name: Command-line name (``--axes``), part of the points' scenario names.
        unit: Unit of the magnitude (``"-"`` for a factor).
        label: Axis label of the plots and tables.
        ladder: The grid of magnitudes (its step is the search tolerance).
        apply: ``(base, magnitude, episode_s) -> config``: the base environment with this
            perturbation of ``magnitude`` (``episode_s``: the episode length [s], for
            perturbations placed in time).
    """

    name: str
    unit: str
    label: str
    ladder: Ladder
    apply: Apply = field(compare=False)

    def config(self, base: TrackingConfig, magnitude: float, episode_s: float) -> TrackingConfig:
        """The environment at ``magnitude`` (``base`` itself at 0).

        Raises:
            ValueError: ``magnitude`` is outside ``[0, axis maximum]``.
        """
        top = self.ladder.magnitudes[-1]
        if not (isinstance(magnitude, (int, float)) and 0.0 <= magnitude <= top):
            raise ValueError(
                f"axis {self.name!r}: magnitude must be in [0, {top}], got {magnitude!r}"
            )
        return base if magnitude == 0 else self.apply(base, float(magnitude), episode_s)


def _with(base: TrackingConfig, **fields: Any) -> TrackingConfig:
    return replace(base, perturbations=replace(base.perturbations, **fields))


def _offsets(base: TrackingConfig, **fields: float) -> TrackingConfig:
    return _with(base, offsets=replace(base.perturbations.offsets, **fields))


def _payload(base: TrackingConfig, m: float, _: float) -> TrackingConfig:
    return _offsets(base, payload_kg=base.perturbations.offsets.payload_kg + m)


def _wear(base: TrackingConfig, m: float, _: float) -> TrackingConfig:
    o = base.perturbations.offsets
    return _offsets(base, torque_constant_scale=o.torque_constant_scale * (1.0 - m),
                    resistance_scale=o.resistance_scale * (1.0 + WEAR_R_PER_KT * m))  # fmt: skip


def _friction(base: TrackingConfig, m: float, _: float) -> TrackingConfig:
    return _offsets(base, friction_scale=base.perturbations.offsets.friction_scale * (1.0 - m))


def _push(base: TrackingConfig, m: float, episode_s: float) -> TrackingConfig:
    shoves = tuple(Push(f * episode_s, PUSH_DURATION_S, m) for f in PUSH_FRACTIONS)
    return _with(base, pushes=base.perturbations.pushes + shoves)


def _noise(base: TrackingConfig, m: float, _: float) -> TrackingConfig:
    n = NOISE_UNIT
    return _with(base, noise=SensorNoise(n.position_std_m * m, n.heading_std_rad * m,
                                         n.wheel_speed_std_radps * m))  # fmt: skip


def _delay(base: TrackingConfig, m: float, _: float) -> TrackingConfig:
    if not float(m).is_integer():
        raise ValueError(f"axis 'delay': the magnitude is a number of control steps, got {m!r}")
    return _with(base, actuation_delay_steps=base.perturbations.actuation_delay_steps + int(m))


def _jump(base: TrackingConfig, m: float, episode_s: float) -> TrackingConfig:
    o = base.perturbations.offsets
    change = ParameterChange(JUMP_FRACTION * episode_s, replace(o, payload_kg=o.payload_kg + m))
    return _with(base, changes=base.perturbations.changes + (change,))


def default_axes(per_doubling: int = 4) -> dict[str, Axis]:
    """The seven axes of the sweep, by name.

    Args:
        per_doubling: Points per doubling of the geometric grids (4: a relative tolerance
            of 19 %).
    """
    k = per_doubling
    axes = (
        Axis("payload", "kg", "payload [kg]", log_ladder(4.0, 1000.0, k), _payload),
        Axis("motor-wear", "-", "motor wear (Kt x (1-m), R x (1+1.5m))",
             linear_ladder(0.05, 0.95), _wear),
        Axis("friction", "-", "friction loss (mu x (1-m))", linear_ladder(0.05, 0.95),
             _friction),
        Axis("push", "N", "push force (3 x 0.2 s) [N]", log_ladder(20.0, 2000.0, k), _push),
        Axis("sensor-noise", "-", "sensor noise (x 1 cm, 0.01 rad, 0.1 rad/s)",
             log_ladder(0.5, 100.0, k), _noise),
        Axis("delay", "steps", "actuation delay [steps of 20 ms]", linear_ladder(1.0, 50.0),
             _delay),
        Axis("payload-jump", "kg", "payload jump at T/2 [kg]", log_ladder(4.0, 1000.0, k),
             _jump),
    )  # fmt: skip
    return {a.name: a for a in axes}


def select_axes(names: list[str], per_doubling: int = 4) -> list[Axis]:
    """The named axes (all seven if ``names`` is empty), in the given order.

    Raises:
        ValueError: An unknown name (the message lists the valid ones).
    """
    axes = default_axes(per_doubling)
    unknown = [n for n in names if n not in axes]
    if unknown:
        raise ValueError(f"unknown axis {unknown[0]!r}; valid: {', '.join(axes)}")
    return [axes[n] for n in names] if names else list(axes.values())
