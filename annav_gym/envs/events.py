"""The perturbation runtime of N robots: pushes, parameter changes, sensor noise, delay.

:class:`PerturbationRuntime` turns each robot's :class:`~annav_gym.perturbations.Perturbations`
into what happens during its episode: scheduled parameter changes and pushes (per control
step, before the physics), sensor noise on the observation (never on the physics) and
the actuation delay line between the command and the motors. :class:`TrackingCore
<annav_gym.envs.core.TrackingCore>` calls it; it owns no physics.

:func:`validate_perturbations` checks that every parameter set a scenario asks for is a
valid robot, so an impossible change fails when the environment is built (or reset),
not when it fires mid-episode.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from annav_gym.params import RobotParams
from annav_gym.perturbations import ParameterOffsets, Perturbations

MAX_DELAY_STEPS = 50
"""Longest actuation delay the delay line holds [control steps]."""

_EPS_S = 1e-9  # an event at time t is due in the step starting at t (float round-off)


def validate_perturbations(
    perturbations: object, nominal: RobotParams, name: str = "perturbations"
) -> Perturbations:
    """``perturbations`` if it is a :class:`Perturbations` whose robots are all valid.

    The start offsets and the offsets of every scheduled change are applied to
    ``nominal``; an impossible robot (e.g. a negative payload that leaves no mass) is a
    ``ValueError`` naming the offsets and the reason.
    """
    if not isinstance(perturbations, Perturbations):
        raise ValueError(f"{name} must be a Perturbations, got {perturbations!r}")
    checks: list[tuple[str, ParameterOffsets]] = [(f"{name}.offsets", perturbations.offsets)]
    checks += [(f"{name}.changes[{k}] (at {c.time_s} s)", c.offsets)
               for k, c in enumerate(perturbations.changes)]  # fmt: skip
    for where, offsets in checks:
        try:
            offsets.apply(nominal)
        except ValueError as exc:
            raise ValueError(
                f"{where} = {offsets!r} is impossible for the nominal robot {nominal.name!r}: {exc}"
            ) from None
    return perturbations


class PerturbationRuntime:
    """Per-robot perturbation state of N robots.

    Args:
        n: Number of robots.
        nominal: The nominal robot (parameter changes are offsets from it).
        control_dt: Control period [s].
    """

    def __init__(self, n: int, nominal: RobotParams, control_dt: float) -> None:
        self.n, self.nominal, self.control_dt = n, nominal, control_dt
        self.noise = np.zeros((n, 5))
        self.noise_std = np.zeros((n, 5))
        self.delay = np.zeros(n, dtype=np.int64)
        self.delay_line = np.zeros((n, MAX_DELAY_STEPS + 1, 2))
        self.changes: list[list[tuple[float, RobotParams]]] = [[] for _ in range(n)]
        self.pushes: list[list[tuple[float, float, np.ndarray]]] = [[] for _ in range(n)]
        self.rngs: list[np.random.Generator] = [np.random.default_rng(0)] * n
        self.eventful: set[int] = set()
        self.noisy: set[int] = set()
        self.delayed = False

    def reset(self, i: int, perturbations: Perturbations, rng: np.random.Generator) -> None:
        """Robot ``i``'s new episode: schedule its events, noise and delay.

        Push directions not given are drawn from ``rng`` here (one uniform per push, in
        order); the sensor noise of every later observation comes from ``rng`` too.
        """
        self.rngs[i] = rng
        self.changes[i] = [(c.time_s, c.offsets.apply(self.nominal)) for c in perturbations.changes]
        self.pushes[i] = []
        for push in perturbations.pushes:
            direction = push.direction_rad
            if direction is None:
                direction = float(rng.uniform(-math.pi, math.pi))
            force = np.array(
                [
                    push.force_n * math.cos(direction),
                    push.force_n * math.sin(direction),
                    push.torque_nm,
                ]
            )
            self.pushes[i].append((push.time_s, push.time_s + push.duration_s, force))
        (self.eventful.add if self.changes[i] or self.pushes[i] else self.eventful.discard)(i)
        noise = perturbations.noise
        self.noise_std[i] = (
            noise.position_std_m,
            noise.position_std_m,
            noise.heading_std_rad,
            noise.wheel_speed_std_radps,
            noise.wheel_speed_std_radps,
        )
        self.noise[i] = 0.0
        (self.noisy.add if noise.active else self.noisy.discard)(i)
        self.delay[i] = perturbations.actuation_delay_steps
        self.delayed = bool(self.delay.any())
        self.delay_line[i] = 0.0

    def apply_due(
        self,
        step_index: np.ndarray,
        set_robot: Callable[[int, RobotParams], None],
        push: np.ndarray,
    ) -> None:
        """Fire the changes due by each robot's step and set its push force (N, 3) in place.

        Args:
            step_index: (N,) control steps since each robot's reset.
            set_robot: Called with ``(i, params)`` when robot ``i``'s true robot changes.
            push: (N, 3) world-frame push ``[fx N, fy N, torque N m]`` for this step.
        """
        for i in self.eventful:
            t = step_index[i] * self.control_dt + _EPS_S
            changes = self.changes[i]
            while changes and changes[0][0] <= t:
                set_robot(i, changes.pop(0)[1])
            row = push[i]
            row[:] = 0.0
            for start, stop, force in self.pushes[i]:
                if start <= t < stop:
                    row += force

    def delayed_volts(self, u: np.ndarray, step_index: np.ndarray) -> np.ndarray:
        """The (N, 2) voltages reaching the motors this step when commands ``u`` are given."""
        if not self.delayed:
            return u
        k = step_index % (MAX_DELAY_STEPS + 1)
        rows = np.arange(self.n)
        self.delay_line[rows, k] = u
        return self.delay_line[rows, (k - self.delay) % (MAX_DELAY_STEPS + 1)]

    def draw_noise(self, redraw: Sequence[int] | None = None) -> np.ndarray:
        """(N, 5) sensor noise of this observation (new draws for ``redraw`` or all noisy)."""
        for i in self.noisy if redraw is None else self.noisy.intersection(redraw):
            self.noise[i] = self.rngs[i].normal(0.0, 1.0, 5) * self.noise_std[i]
        return self.noise
