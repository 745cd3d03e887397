"""``TrackingCore``: N robots' physics, task and episode state, without Gymnasium.

The single environment (:class:`~annav_gym.envs.tracking.TrackingEnv`, N = 1) and the
vector environment (:class:`~annav_gym.vector.TrackingVectorEnv`, N robots in one pymunk
Space) are both thin glue around this class, so robot ``i`` of the vector env runs the
very same code as a single env. Per control step:

1. due events per robot: scheduled parameter changes, pushes;
2. the command reaches the motors (through the actuation delay line, if any);
3. the physics substeps (:class:`~annav_gym.physics.DiffDriveWorld`);
4. observation, reward terms and termination flags (:class:`TrackingTask`).

Every random draw of robot ``i`` comes from the generator handed to :meth:`reset_robot`
(the single env passes its ``np_random``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from annav_gym.envs.task import OUT_SLICES, TaskConfig, TrackingTask
from annav_gym.params import RobotParams
from annav_gym.perturbations import Perturbations
from annav_gym.physics import DiffDriveWorld, Wall, validate_substeps
from annav_gym.trajectories import Trajectory

MAX_DELAY_STEPS = 50
INFO_VECTORS = tuple((k, v) for k, v in OUT_SLICES.items() if k not in ("reward", "lost"))


def validate_actions(actions: Any, n: int, v_max: float) -> tuple[np.ndarray, int, np.ndarray]:
    """Check an (n, 2) batch of ``[U_l, U_r]`` volts.

    Returns:
        The commands clipped to +/- ``v_max``, the number of clipped entries and the
        per-robot clip counts (n,).

    Raises:
        ValueError: Wrong shape or non-finite values (the message shows the value).
    """
    try:
        u = np.array(actions, dtype=np.float64)  # a copy: the core keeps it as u_applied
    except (TypeError, ValueError):
        raise ValueError(f"action must be voltages [U_l, U_r] in V, got {actions!r}") from None
    if u.shape != (n, 2):
        if n == 1 and u.shape == (2,):
            u = u.reshape(1, 2)
        else:
            shape = "(2,)" if n == 1 else f"({n}, 2)"
            raise ValueError(f"action must have shape {shape} [U_l, U_r] in V, got {actions!r}")
    peak = float(np.abs(u).max())  # NaN propagates: one reduction checks both
    if peak <= v_max:
        return u, 0, _NO_CLIP if n == 1 else np.zeros(n, dtype=np.int64)
    if not math.isfinite(peak):
        raise ValueError(f"action must be finite voltages [U_l, U_r] in V, got {actions!r}")
    over = (np.abs(u) > v_max).sum(axis=1)
    return np.clip(u, -v_max, v_max), int(over.sum()), over


_NO_CLIP = np.zeros(1, dtype=np.int64)
_NO_CLIP.flags.writeable = False


class TrackingCore:
    """N robots tracking their references in one pymunk Space.

    Args:
        n: Number of robots.
        nominal: The nominal robot (encoder model; true robots are perturbed copies).
        task: Task settings.
        control_dt: Control period [s].
        physics_dt: Physics step [s]; ``control_dt`` must be an integer multiple.
        walls: Static walls shared by all robots.
    """

    def __init__(
        self,
        n: int,
        nominal: RobotParams,
        task: TaskConfig,
        control_dt: float,
        physics_dt: float,
        walls: Sequence[Wall] = (),
    ) -> None:
        self.n_substeps = validate_substeps(control_dt, physics_dt)
        self.n, self.nominal, self.control_dt = n, nominal, float(control_dt)
        self.v_max = float(nominal.motor.voltage_max_v)
        self.task = TrackingTask(
            n, task, self.control_dt, nominal.wheel.radius_m, nominal.wheel.track_m, self.v_max
        )
        self.world = DiffDriveWorld(nominal, n_robots=n, physics_dt=physics_dt, walls=walls)
        self.u_prev = np.zeros((n, 2))
        self.u_applied = np.zeros((n, 2))
        self.noise = np.zeros((n, 5))
        self.noise_std = np.zeros((n, 5))
        self.clipped_total = np.zeros(n, dtype=np.int64)
        self.delay = np.zeros(n, dtype=np.int64)
        self.delay_line = np.zeros((n, MAX_DELAY_STEPS + 1, 2))
        self.rngs: list[np.random.Generator] = [np.random.default_rng(0)] * n
        self.changes: list[list[Any]] = [[] for _ in range(n)]
        self.pushes: list[list[tuple[float, float, np.ndarray]]] = [[] for _ in range(n)]
        self._eventful: set[int] = set()
        self._noisy: set[int] = set()
        self._delayed = False
        self.max_step = 0
        self.kin = self.world.kinematics()

    @property
    def step_count(self) -> np.ndarray:
        """(N,) control steps since each robot's reset."""
        return self.task.step_index

    def reset_robot(
        self,
        i: int,
        trajectory: Trajectory,
        offset: np.ndarray,
        perturbations: Perturbations,
        rng: np.random.Generator,
    ) -> None:
        """Start a new episode for robot ``i`` (standing at its reference start + offset)."""
        self.rngs[i] = rng
        self.task.set_trajectory(i, trajectory)
        self._set_true_robot(i, perturbations.offsets.apply(self.nominal))
        self.world.reset(i, self.task.start_pose(i, offset))
        self.changes[i] = list(perturbations.changes)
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
        (self._eventful.add if self.changes[i] or self.pushes[i] else self._eventful.discard)(i)
        noise = perturbations.noise
        self.noise_std[i] = (
            noise.position_std_m,
            noise.position_std_m,
            noise.heading_std_rad,
            noise.wheel_speed_std_radps,
            noise.wheel_speed_std_radps,
        )
        self.noise[i] = 0.0
        (self._noisy.add if noise.active else self._noisy.discard)(i)
        self.delay[i] = perturbations.actuation_delay_steps
        self._delayed = bool(self.delay.any())
        self.delay_line[i] = 0.0
        self.u_prev[i] = self.u_applied[i] = 0.0
        self.clipped_total[i] = 0
        self.max_step = int(self.task.step_index.max())

    def _set_true_robot(self, i: int, params: RobotParams) -> None:
        self.world.set_params(i, params)
        self.task.set_true_geometry(i, params.wheel.radius_m, params.wheel.track_m)

    def _apply_events(self) -> None:
        for i in self._eventful:
            t = self.task.step_index[i] * self.control_dt + 1e-9
            while self.changes[i] and self.changes[i][0].time_s <= t:
                self._set_true_robot(i, self.changes[i].pop(0).offsets.apply(self.nominal))
            push = self.world.push[i]
            push[:] = 0.0
            for start, stop, force in self.pushes[i]:
                if start <= t < stop:
                    push += force

    def step(self, u: np.ndarray, n_clipped: int = 0, clipped: np.ndarray | None = None) -> None:
        """Advance every robot by one control period with validated commands ``u`` (N, 2).

        ``n_clipped`` and ``clipped`` (N,) count what :func:`validate_actions` clipped.
        """
        if self._eventful:
            self._apply_events()
        if n_clipped and clipped is not None:
            self.clipped_total += clipped
        self.u_prev = self.u_applied
        self.u_applied = u
        volts = u
        if self._delayed:
            k = self.task.step_index % (MAX_DELAY_STEPS + 1)
            rows = np.arange(self.n)
            self.delay_line[rows, k] = u
            volts = self.delay_line[rows, (k - self.delay) % (MAX_DELAY_STEPS + 1)]
        self.world.step(volts, self.n_substeps)
        self.task.step_index += 1
        self.max_step += 1

    def observe(self, redraw: Sequence[int] | None = None) -> np.ndarray:
        """(N, D) float32 observations; fills the task's outputs (reward, errors, info).

        Args:
            redraw: Robots whose sensor noise is drawn anew (default: every noisy robot).
                Observing again after resetting a few robots passes just those, so the
                others' observations and generators are untouched.
        """
        for i in self._noisy if redraw is None else self._noisy.intersection(redraw):
            self.noise[i] = self.rngs[i].normal(0.0, 1.0, 5) * self.noise_std[i]
        self.kin = self.world.kinematics()
        return self.task.observe(
            self.kin, self.world.wheel, self.noise, self.u_applied, self.u_prev, self.max_step
        )

    @property
    def collided(self) -> np.ndarray:
        """(N,) bool: chassis touched a wall this episode."""
        return self.world.collided

    def info(self, i: int, clipped: int = 0) -> dict[str, Any]:
        """The ``info`` dict of robot ``i`` (fresh arrays, safe to keep; see OUT_SLICES)."""
        v = self.task.out[i].copy()
        diag = self.world.diag[i]
        return {
            "time_s": float(self.task.step_index[i] * self.control_dt),
            "e_p": v[0:3], "pose": v[9:12], "reference_pose": v[12:15], "eta": v[15:17],
            "eta_r": v[17:19], "wheel_slip_mps": v[19:22], "wheel_speeds_radps": v[22:24],
            "motor_currents_a": v[24:26], "applied_voltage_v": v[26:28],
            "reward_terms": {"position": v[3], "heading": v[4], "effort": v[5],
                             "smoothness": v[6]},
            "electrical_energy_j": diag[0], "traction_saturated": bool(diag[6] > 0),
            "clipped_actions": int(clipped), "clipped_actions_total": int(self.clipped_total[i]),
            "lost": bool(v[8] > 0), "collided": bool(self.world.collided[i]),
        }  # fmt: skip

    def info_batch(self, clipped: np.ndarray) -> dict[str, Any]:
        """The vector-env ``info``: every entry as an (N, ...) array (a fresh copy)."""
        v = self.task.out.copy()
        info: dict[str, Any] = {name: v[:, a:b] for name, (a, b) in INFO_VECTORS}
        terms = info.pop("reward_terms")
        info.update({
            "time_s": self.task.step_index * self.control_dt,
            "reward_terms": {"position": terms[:, 0], "heading": terms[:, 1],
                             "effort": terms[:, 2], "smoothness": terms[:, 3]},
            "electrical_energy_j": self.world.diag[:, 0].copy(),
            "traction_saturated": self.world.diag[:, 6] > 0,
            "clipped_actions": clipped, "clipped_actions_total": self.clipped_total.copy(),
            "lost": v[:, 8] > 0, "collided": self.world.collided.copy(),
        })  # fmt: skip
        return info
