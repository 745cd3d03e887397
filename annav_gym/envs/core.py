"""``TrackingCore``: N robots' physics, task and episode state, without Gymnasium.

The single environment (:class:`~annav_gym.envs.tracking.TrackingEnv`, N = 1) and the
vector environment (:class:`~annav_gym.vector.TrackingVectorEnv`, N robots in one
world) are both thin glue around this class, so robot ``i`` of the vector env runs the
very same code as a single env. Per control step:

1. due events per robot: scheduled parameter changes, pushes;
2. the command reaches the motors (through the actuation delay line, if any);
   both from :class:`~annav_gym.envs.events.PerturbationRuntime`;
3. the physics substeps (:class:`~annav_gym.physics.DiffDriveWorld`);
4. observation, reward terms and termination flags (:class:`TrackingTask`).

Every random draw of robot ``i`` comes from the generator handed to :meth:`reset_robot`
(the single env passes its ``np_random``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from annav_gym.envs.events import MAX_DELAY_STEPS, PerturbationRuntime
from annav_gym.envs.layout import (
    DIAG_ENERGY_IN,
    DIAG_SATURATED,
    LOST,
    OUT_GROUPS,
    REWARD_TERM_COLUMNS,
)
from annav_gym.envs.task import TrackingTask
from annav_gym.envs.task_config import TaskConfig
from annav_gym.params import RobotParams
from annav_gym.perturbations import Perturbations
from annav_gym.physics import DiffDriveWorld, Wall, validate_substeps
from annav_gym.trajectories import Trajectory

__all__ = ["MAX_DELAY_STEPS", "TrackingCore", "validate_actions"]
INFO_VECTORS = tuple((k, v) for k, v in OUT_GROUPS.items() if k != "reward_terms")
# the same columns as module constants, for the per-step single-robot info
_E_P, _POSE, _REF_POSE = OUT_GROUPS["e_p"], OUT_GROUPS["pose"], OUT_GROUPS["reference_pose"]
_ETA, _ETA_R, _SLIP = OUT_GROUPS["eta"], OUT_GROUPS["eta_r"], OUT_GROUPS["wheel_slip_mps"]
_OMEGA, _CURRENT = OUT_GROUPS["wheel_speeds_radps"], OUT_GROUPS["motor_currents_a"]
_VOLTS = OUT_GROUPS["applied_voltage_v"]
_R_POSITION, _R_HEADING = REWARD_TERM_COLUMNS["position"], REWARD_TERM_COLUMNS["heading"]
_R_EFFORT, _R_SMOOTHNESS = REWARD_TERM_COLUMNS["effort"], REWARD_TERM_COLUMNS["smoothness"]


def validate_actions(actions: Any, n: int, v_max: float) -> tuple[np.ndarray, int, np.ndarray]:
    """Check an (n, 2) batch of ``[U_l, U_r]`` volts.

    The dtype must be real numeric (signed/unsigned integers or floats): strings, complex
    numbers, objects and booleans are refused rather than coerced (``"1"`` or ``True`` is
    not a voltage, and a complex voltage would silently lose its imaginary part).

    Returns:
        The commands clipped to +/- ``v_max``, the number of clipped entries and the
        per-robot clip counts (n,).

    Raises:
        ValueError: Wrong dtype, shape or non-finite values (the message shows the value).
    """
    try:
        u = np.array(actions)  # a copy: the core keeps it as u_applied
    except (TypeError, ValueError):
        raise ValueError(f"action must be voltages [U_l, U_r] in V, got {actions!r}") from None
    if u.dtype is not _F64:
        if u.dtype.kind not in "iuf":
            raise ValueError(
                f"action must be real numbers [U_l, U_r] in V (an int or float dtype), "
                f"got dtype {u.dtype} in {actions!r}"
            )
        u = u.astype(np.float64)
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


_F64 = np.dtype(np.float64)
_NO_CLIP = np.zeros(1, dtype=np.int64)
_NO_CLIP.flags.writeable = False


def actuate(
    events: PerturbationRuntime,
    world: DiffDriveWorld,
    u: np.ndarray,
    step_index: np.ndarray,
    n_substeps: int,
    set_robot: Callable[[int, RobotParams], None],
) -> None:
    """One control period of physics: fire the due events, delay ``u`` (N, 2) [V], step.

    A push is set anew before every physics substep (it acts on the substeps that start
    within its window), a parameter change at the control step it is due by.

    Shared by the tracking and navigation cores (``set_robot(i, params)`` installs robot
    ``i``'s new true parameters when a scheduled change fires).
    """
    if events.eventful:
        events.apply_due(step_index, set_robot, world.push)
    volts = events.delayed_volts(u, step_index) if events.delayed else u
    between = None
    if n_substeps > 1 and events.eventful and events.pushing:  # a push changes mid-step

        def between(offset_s: float) -> None:
            events.set_pushes(step_index, offset_s, world.push)

    world.step(volts, n_substeps, between)


class TrackingCore:
    """N robots tracking their references in one world.

    Args:
        n: Number of robots.
        nominal: The nominal robot (encoder model; true robots are perturbed copies).
        task: Task settings.
        control_dt: Control period [s].
        physics_dt: Physics step [s]; ``control_dt`` must be an integer multiple.
        walls: Static walls shared by all robots.
        noise_block: Sensor-noise draws made ahead per robot (see
            :class:`~annav_gym.envs.events.PerturbationRuntime`; above 1 only for
            generators nobody else draws from, and the owner calls ``events.settle``
            before it draws a robot's next episode).
        curves: Evaluate built-in reference families in the kernel (see
            :class:`~annav_gym.envs.window.ReferenceWindow`; the randomised envs).
    """

    def __init__(
        self,
        n: int,
        nominal: RobotParams,
        task: TaskConfig,
        control_dt: float,
        physics_dt: float,
        walls: Sequence[Wall] = (),
        *,
        noise_block: int = 1,
        curves: bool = False,
    ) -> None:
        self.n_substeps = validate_substeps(control_dt, physics_dt)
        self.n, self.nominal, self.control_dt = n, nominal, float(control_dt)
        self.v_max = float(nominal.motor.voltage_max_v)
        radius, track = nominal.wheel.radius_m, nominal.wheel.track_m
        self.task = TrackingTask(n, task, self.control_dt, radius, track, self.v_max, curves=curves)
        self.world = DiffDriveWorld(nominal, n_robots=n, physics_dt=physics_dt, walls=walls)
        self.events = PerturbationRuntime(n, nominal, self.control_dt, noise_block, physics_dt)
        self.u_prev = np.zeros((n, 2))
        self.u_applied = np.zeros((n, 2))
        self.clipped_total = np.zeros(n, dtype=np.int64)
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
        self.reset_robots([i], [(trajectory, offset, perturbations)], [rng])

    def reset_robots(
        self,
        robots: Sequence[int],
        episodes: Sequence[tuple[Trajectory, np.ndarray, Perturbations]],
        rngs: Sequence[np.random.Generator],
    ) -> None:
        """Start new episodes for robots ``robots[k]``: ``episodes[k]`` with ``rngs[k]``.

        Every robot ends as :meth:`reset_robot` leaves it, but the references, bodies and
        per-robot arrays are set in one batch. Invalid trajectories or robots raise
        ``ValueError`` before any robot changed.

        Args:
            robots: Robot indices (distinct).
            episodes: ``(trajectory, offset [dx m, dy m, dtheta rad], perturbations)``.
            rngs: Each robot's generator (push directions at reset, sensor noise later).
        """
        true = [perturbations.offsets.apply(self.nominal) for _, _, perturbations in episodes]
        self.task.set_trajectories(robots, [trajectory for trajectory, _, _ in episodes])
        for i, params in zip(robots, true, strict=True):
            self._set_true_robot(i, params)
        poses = [self.task.start_pose(i, ep[1]) for i, ep in zip(robots, episodes, strict=True)]
        self.world.reset_many(robots, poses)
        for i, (_, _, perturbations), rng in zip(robots, episodes, rngs, strict=True):
            self.events.reset(i, perturbations, rng)
        self.u_prev[robots] = self.u_applied[robots] = 0.0
        self.clipped_total[robots] = 0

    def _set_true_robot(self, i: int, params: RobotParams) -> None:
        self.world.set_params(i, params)
        self.task.set_true_geometry(i, params.wheel.radius_m, params.wheel.track_m)

    def step(self, u: np.ndarray, n_clipped: int = 0, clipped: np.ndarray | None = None) -> None:
        """Advance every robot by one control period with validated commands ``u`` (N, 2).

        ``n_clipped`` and ``clipped`` (N,) count what :func:`validate_actions` clipped.
        """
        if n_clipped and clipped is not None:
            self.clipped_total += clipped
        self.u_prev = self.u_applied
        self.u_applied = u
        actuate(self.events, self.world, u, self.task.step_index, self.n_substeps,
                self._set_true_robot)  # fmt: skip
        self.task.step_index += 1
        self.task.window.advance()

    def observe(self, redraw: Sequence[int] | None = None) -> np.ndarray:
        """(N, D) float32 observations; fills the task's outputs (reward, errors, info).

        Args:
            redraw: Robots whose sensor noise is drawn anew (default: every noisy robot).
                Observing again after resetting a few robots passes just those, so the
                others' observations and generators are untouched.
        """
        noise = self.events.draw_noise(redraw) if self.events.noisy else self.events.noise
        self.kin = self.world.kinematics()
        return self.task.observe(self.kin, self.world.wheel, noise, self.u_applied, self.u_prev)

    @property
    def collided(self) -> np.ndarray:
        """(N,) bool: chassis touched a wall this episode."""
        return self.world.collided

    def info(self, i: int, clipped: int = 0) -> dict[str, Any]:
        """The ``info`` dict of robot ``i`` (fresh arrays, safe to keep; see ``layout.Out``)."""
        v = self.task.out[i].copy()
        diag = self.world.diag[i]
        return {
            "time_s": float(self.task.step_index[i] * self.control_dt),
            "e_p": v[_E_P], "pose": v[_POSE], "reference_pose": v[_REF_POSE], "eta": v[_ETA],
            "eta_r": v[_ETA_R], "wheel_slip_mps": v[_SLIP], "wheel_speeds_radps": v[_OMEGA],
            "motor_currents_a": v[_CURRENT], "applied_voltage_v": v[_VOLTS],
            "reward_terms": {"position": v[_R_POSITION], "heading": v[_R_HEADING],
                             "effort": v[_R_EFFORT], "smoothness": v[_R_SMOOTHNESS]},
            "electrical_energy_j": diag[DIAG_ENERGY_IN],
            "traction_saturated": bool(diag[DIAG_SATURATED] > 0),
            "clipped_actions": int(clipped), "clipped_actions_total": int(self.clipped_total[i]),
            "lost": bool(v[LOST] > 0), "collided": bool(self.world.collided[i]),
        }  # fmt: skip

    def info_batch(self, clipped: np.ndarray) -> dict[str, Any]:
        """The vector-env ``info``: every entry as an (N, ...) array (a fresh copy)."""
        v = self.task.out.copy()
        info: dict[str, Any] = {name: v[:, cols] for name, cols in INFO_VECTORS}
        diag = self.world.diag
        info.update({
            "time_s": self.task.step_index * self.control_dt,
            "reward_terms": {name: v[:, c] for name, c in REWARD_TERM_COLUMNS.items()},
            "electrical_energy_j": diag[:, DIAG_ENERGY_IN].copy(),
            "traction_saturated": diag[:, DIAG_SATURATED] > 0,
            "clipped_actions": clipped, "clipped_actions_total": self.clipped_total.copy(),
            "lost": v[:, LOST] > 0, "collided": self.world.collided.copy(),
        })  # fmt: skip
        return info
