"""``TrackingEnv``: a differential-drive robot with two DC motors tracks a reference."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from annav_gym.envs.randomization import RandomizationConfig, sample_episode
from annav_gym.envs.task import OUT_SLICES, TaskConfig, TrackingTask
from annav_gym.params import RobotParams, make_robot
from annav_gym.perturbations import Perturbations
from annav_gym.physics import DiffDriveWorld, Wall, validate_substeps
from annav_gym.trajectories import Trajectory, make_trajectory

_INFO_VECTORS = tuple(
    (name, span)
    for name, span in OUT_SLICES.items()
    if name not in ("reward_terms", "reward", "lost")
)


class TrackingEnv(gym.Env[np.ndarray, np.ndarray]):
    """Trajectory tracking with a voltage-driven differential-drive robot.

    ## Description

    The robot of Dragoicea, Dumitrache and Constantin, *Adaptive neural control for
    mobile robots autonomous navigation*: a differential drive with two DC motors and a
    caster, simulated with pymunk (rigid chassis, motor electrical and mechanical
    dynamics with back-EMF and voltage saturation, friction-limited tyre traction,
    collisions). The agent commands the two motor voltages and must make the axle
    midpoint follow a reference trajectory ``q_r(t) = [x_r, y_r, theta_r]`` whose
    velocities ``eta_r = [v_r, w_r]`` it sees.

    ## Action Space

    ``Box(-V_max, V_max, (2,), float32)``: ``[U_l, U_r]`` motor voltages [V]
    (``V_max = 12`` V for the default robot). Values outside the box are clipped (the
    supply saturates) and counted in ``info["clipped_actions"]``; NaN/inf or a wrong
    shape raises ``ValueError``.

    ## Observation Space

    ``Box(-bound, bound, (13 + 2 P,), float32)``, clipped to the bounds, with ``P`` preview
    points (default 5). Names and indices are in ``env.unwrapped.obs_index``.

    | Index  | Observation                                               | Unit        | Bound |
    |--------|-----------------------------------------------------------|-------------|-------|
    | 0      | ``e_x``: error along the robot heading (eq. 2)            | m           | 10    |
    | 1      | ``e_y``: error to the robot's left (eq. 2)                | m           | 10    |
    | 2      | ``e_theta = theta_r - theta`` wrapped to [-pi, pi)        | rad         | pi    |
    | 3      | reference speed ``v_r``                                   | m/s         | 5     |
    | 4      | reference yaw rate ``w_r``                                | rad/s       | 10    |
    | 5      | ``dv_r``, time derivative of ``v_r``                      | m/s^2       | 20    |
    | 6      | ``dw_r``, time derivative of ``w_r``                      | rad/s^2     | 50    |
    | 7      | measured ``v`` (encoders, nominal wheel geometry)         | m/s         | 5     |
    | 8      | measured ``w`` (encoders, nominal wheel geometry)         | rad/s       | 20    |
    | 9, 10  | encoder wheel speeds ``omega_l``, ``omega_r``             | rad/s       | 100   |
    | 11, 12 | previous command ``U_l``, ``U_r`` (after clipping)        | V           | V_max |
    | 13+2k  | preview k: reference at ``t + (k+1) preview_dt``, robot x | m           | 20    |
    | 14+2k  | preview k: same point, robot-frame y                      | m           | 20    |

    Pose-derived entries use the measured pose (true pose plus sensor noise when a
    scenario asks for it); the noise never touches the physics.

    ## Rewards

    ``r = w_p r_pos + w_h r_head + w_u r_effort + w_s r_smooth`` with bounded terms
    ``r_pos = exp(-|e_pos|^2 / sigma^2)`` in [0, 1], ``r_head = r_pos (1 + cos e_theta)/2``
    in [0, 1], ``r_effort = -mean((U/V_max)^2)`` in [-1, 0] and
    ``r_smooth = -mean(((U - U_prev)/(2 V_max))^2)`` in [-1, 0]. Defaults
    ``(1, 0.3, 0.05, 0.05)``, ``sigma = 0.1`` m (:class:`RewardWeights`). Standing still or
    spinning earns nothing unless it keeps the robot on the reference. Unweighted terms
    are in ``info["reward_terms"]``.

    ## Starting State

    The robot stands still at the reference start plus an offset ``q0 = [dx, dy, dtheta]``
    in the reference's start frame (``initial_offset`` argument or
    ``reset(options={"initial_offset": q0})``; the paper's ``[0.3, 0, -5 deg]`` and
    ``[0, 0.1, -10 deg]`` are expressible). ``randomize=True`` draws a new reference,
    offset and perturbations at every reset from ``np_random``.

    ## Episode End

    Terminated when the true position error exceeds ``lost_distance_m`` (default 1 m,
    ``info["lost"]``) or the chassis touches a wall (``info["collided"]``). Truncated by
    the ``TimeLimit`` of the registered ids.

    ## Arguments

    ``gymnasium.make("annav/Tracking-v0", trajectory="figure_eight",
    trajectory_kwargs=None, robot="pioneer_like", perturbations=None,
    initial_offset=(0.0, 0.0, 0.0), control_dt=0.02, physics_dt=0.01, task=None,
    walls=(), randomize=False, randomization=None, render_mode=None)``. ``trajectory`` is
    a name from :data:`annav_gym.trajectories.TRAJECTORIES` or any object with
    ``sample(t) -> ReferenceSample``; ``robot`` a preset name or :class:`RobotParams`
    (the nominal robot: what the encoders and controllers assume);
    ``perturbations`` a :class:`Perturbations`; ``control_dt`` must be an integer multiple
    of ``physics_dt``.

    ## Version History

    * v0: Initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(
        self,
        trajectory: str | Trajectory = "figure_eight",
        trajectory_kwargs: dict[str, Any] | None = None,
        robot: str | RobotParams = "pioneer_like",
        perturbations: Perturbations | None = None,
        initial_offset: Sequence[float] = (0.0, 0.0, 0.0),
        control_dt: float = 0.02,
        physics_dt: float = 0.01,
        task: TaskConfig | None = None,
        walls: Sequence[Wall] = (),
        randomize: bool = False,
        randomization: RandomizationConfig | None = None,
        render_mode: str | None = None,
    ) -> None:
        self.n_substeps = validate_substeps(control_dt, physics_dt)
        self.control_dt, self.physics_dt = float(control_dt), float(physics_dt)
        self.nominal = make_robot(robot) if isinstance(robot, str) else robot
        if not isinstance(self.nominal, RobotParams):
            raise ValueError(f"robot must be a preset name or RobotParams, got {robot!r}")
        self.trajectory = self._make_trajectory(trajectory, trajectory_kwargs)
        self.perturbations = perturbations or Perturbations()
        self.initial_offset = self._offset(initial_offset)
        self.randomize = bool(randomize)
        self.randomization = randomization or RandomizationConfig()
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} "
                f"or None, got {render_mode!r}"
            )
        self.render_mode = render_mode
        v_max = self.nominal.motor.voltage_max_v
        self.task = TrackingTask(
            self.trajectory,
            task or TaskConfig(),
            self.control_dt,
            self.nominal.wheel.radius_m,
            self.nominal.wheel.track_m,
            v_max,
        )
        self.world = DiffDriveWorld(self.nominal, physics_dt=self.physics_dt, walls=walls)
        self.v_max = float(v_max)
        self.action_space = spaces.Box(-v_max, v_max, (2,), np.float32)
        bound = self.task.bound.astype(np.float32)
        self.observation_space = spaces.Box(-bound, bound, dtype=np.float32)
        self.obs_index = dict(self.task.index)
        self._renderer: Any = None
        self._episode_perturbations = self.perturbations
        self._reset_state()

    # ----------------------------------------------------------------- helpers
    @staticmethod
    def _make_trajectory(trajectory: str | Trajectory, kwargs: dict[str, Any] | None) -> Trajectory:
        if isinstance(trajectory, str):
            return make_trajectory(trajectory, **(kwargs or {}))
        if not hasattr(trajectory, "sample"):
            raise ValueError(
                f"trajectory must be a name or an object with sample(t), got {trajectory!r}"
            )
        return trajectory

    @staticmethod
    def _offset(offset: Sequence[float]) -> np.ndarray:
        q0 = np.asarray(offset, dtype=np.float64)
        if q0.shape != (3,) or not np.all(np.isfinite(q0)):
            raise ValueError(
                f"initial_offset must be 3 finite numbers [dx m, dy m, dtheta rad], got {offset!r}"
            )
        return q0

    def _reset_state(self) -> None:
        self.step_count = 0
        self.u_prev = np.zeros((1, 2))
        self.u_applied = np.zeros((1, 2))
        self.noise = np.zeros((1, 5))
        self.clipped_total = 0
        self._delay: deque[np.ndarray] = deque()
        self._changes: list[Any] = []
        self._pushes: list[tuple[float, float, np.ndarray]] = []
        self.trail: list[tuple[float, float]] = []

    @property
    def time_s(self) -> float:
        """Episode time [s]."""
        return self.step_count * self.control_dt

    # ----------------------------------------------------------------- API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode (see the class docstring, *Starting State*)."""
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"initial_offset", "trajectory", "perturbations"}
        if unknown:
            raise ValueError(
                f"unknown reset options {sorted(unknown)}; allowed: "
                "['initial_offset', 'perturbations', 'trajectory']"
            )
        trajectory, offset, perturbations = self.trajectory, self.initial_offset, self.perturbations
        if self.randomize:
            trajectory, offset, perturbations = sample_episode(self.np_random, self.randomization)
        if "trajectory" in options:
            trajectory = self._make_trajectory(options["trajectory"], None)
        if "initial_offset" in options:
            offset = self._offset(options["initial_offset"])
        if "perturbations" in options:
            perturbations = options["perturbations"]
        self._reset_state()
        self.task.set_trajectory(trajectory)
        self._episode_perturbations = perturbations
        self._set_true_robot(perturbations.offsets.apply(self.nominal))
        self.world.reset(0, self.task.start_pose(offset))
        self._changes = list(perturbations.changes)
        for push in perturbations.pushes:
            direction = push.direction_rad
            if direction is None:
                direction = float(self.np_random.uniform(-math.pi, math.pi))
            force = push.force_n * np.array(
                [math.cos(direction), math.sin(direction), 0.0]
            ) + np.array([0.0, 0.0, push.torque_nm])
            self._pushes.append((push.time_s, push.time_s + push.duration_s, force))
        self._delay = deque(np.zeros((1, 2)) for _ in range(perturbations.actuation_delay_steps))
        obs = self._observe()
        if self.render_mode == "human":
            self.render()
        return obs, self._info()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply ``[U_l, U_r]`` [V] for one control period."""
        try:
            u = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"action must be 2 voltages [U_l, U_r] in V, got {action!r}") from None
        if u.shape != (2,):
            raise ValueError(f"action must be 2 voltages [U_l, U_r] in V, got {action!r}")
        u_l, u_r = float(u[0]), float(u[1])
        if not (math.isfinite(u_l) and math.isfinite(u_r)):
            raise ValueError(f"action must be finite voltages [U_l, U_r] in V, got {action!r}")
        v_max = self.v_max
        clipped = int(abs(u_l) > v_max) + int(abs(u_r) > v_max)
        if clipped:
            u_l, u_r = min(v_max, max(-v_max, u_l)), min(v_max, max(-v_max, u_r))
            self.clipped_total += clipped
        self._apply_schedule()
        self.u_prev = self.u_applied
        self.u_applied = np.array([[u_l, u_r]])
        self._delay.append(self.u_applied)
        self.world.step(self._delay.popleft(), self.n_substeps)
        self.step_count += 1
        obs = self._observe()
        lost, collided = self.task.lost(), bool(self.world.collided[0])
        info = self._info(clipped)
        if self.render_mode == "human":
            self.render()
        return obs, self.task.reward(), lost or collided, False, info

    def _apply_schedule(self) -> None:
        t = self.time_s + 1e-9
        while self._changes and self._changes[0].time_s <= t:
            change = self._changes.pop(0)
            self._set_true_robot(change.offsets.apply(self.nominal))
        push = self.world.push[0]
        push[:] = 0.0
        for start, stop, force in self._pushes:
            if start <= t < stop:
                push += force

    def _set_true_robot(self, params: RobotParams) -> None:
        self.world.set_params(0, params)
        self.task.set_true_geometry(params.wheel.radius_m, params.wheel.track_m)

    def _observe(self) -> np.ndarray:
        noise = self._episode_perturbations.noise
        if noise.active:
            std = np.array(
                [
                    noise.position_std_m,
                    noise.position_std_m,
                    noise.heading_std_rad,
                    noise.wheel_speed_std_radps,
                    noise.wheel_speed_std_radps,
                ]
            )
            self.noise[0] = self.np_random.normal(0.0, 1.0, 5) * std
        self.kin = self.world.kinematics()
        return self.task.observe(
            self.step_count, self.kin, self.world.wheel, self.noise, self.u_applied, self.u_prev
        )

    def _info(self, clipped: int = 0) -> dict[str, Any]:
        # one fresh copy of the task's output row, handed out as views
        v = self.task.out[0].copy()
        terms = v[3:7]
        self.trail.append((v[9], v[10]))
        info = {name: v[a:b] for name, (a, b) in _INFO_VECTORS}
        info.update(
            {
                "time_s": self.time_s,
                "reward_terms": {
                    "position": terms[0],
                    "heading": terms[1],
                    "effort": terms[2],
                    "smoothness": terms[3],
                },
                "electrical_energy_j": self.world.diag[0, 0],
                "traction_saturated": bool(self.world.diag[0, 6] > 0),
                "clipped_actions": clipped,
                "clipped_actions_total": self.clipped_total,
                "lost": bool(v[8] > 0),
                "collided": bool(self.world.collided[0]),
            }
        )
        return info

    def render(self) -> np.ndarray | None:
        """Draw the robot, reference path, trail and current reference point."""
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without render_mode; pass render_mode='rgb_array'"
                " or 'human' to gymnasium.make"
            )
            return None
        if self._renderer is None:
            from annav_gym.envs.render import Renderer

            self._renderer = Renderer(self.render_mode, self.metadata["render_fps"])
        return self._renderer.draw(self)

    def __getstate__(self) -> dict[str, Any]:
        """Everything but the pygame renderer (re-created on the next render)."""
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    def close(self) -> None:
        """Close the window, if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
