"""``TrackingEnv``: a differential-drive robot with two DC motors tracks a reference."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from annav_gym.envs.config import TrackingConfig, resolve_config
from annav_gym.envs.core import TrackingCore
from annav_gym.envs.episodes import EpisodeSource
from annav_gym.envs.layout import REWARD
from annav_gym.envs.robot_env import RobotEnv, render_fps

"""Trail positions kept for rendering (the last 60 s at 20 ms)."""


def single_spaces(core: TrackingCore) -> tuple[spaces.Box, spaces.Box]:
    """Observation and action space of one robot (float32 Boxes)."""
    bound = core.task.bound.astype(np.float32)
    obs = spaces.Box(-bound, bound, dtype=np.float32)
    return obs, spaces.Box(-core.v_max, core.v_max, (2,), np.float32)


class TrackingEnv(RobotEnv):
    """Trajectory tracking with a voltage-driven differential-drive robot.

    ## Description

    The robot of Dragoicea, Dumitrache and Constantin, *Adaptive neural control for
    mobile robots autonomous navigation*: a differential drive with two DC motors and a
    caster: a rigid chassis (pymunk's dynamics: stepped by pymunk when there are walls to
    hit, else by the kernel with pymunk's update, to the bit), motor electrical and
    mechanical dynamics with back-EMF and voltage saturation, friction-limited tyre
    traction, collisions. The agent commands the two motor voltages and must make the axle
    midpoint follow a reference trajectory ``q_r(t) = [x_r, y_r, theta_r]`` whose
    velocities ``eta_r = [v_r, w_r]`` it sees.

    ## Action Space

    ``Box(-V_max, V_max, (2,), float32)``: ``[U_l, U_r]`` motor voltages [V]
    (``V_max = 12`` V for the default robot). Values outside the box are clipped (the
    supply saturates) and counted in ``info["clipped_actions"]``; NaN/inf, a wrong
    shape or a dtype that is not real numeric (strings, complex, bool, objects) raises
    ``ValueError``.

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

    ``gymnasium.make("annav/Tracking-v0", config=None, render_mode=None, **kwargs)``.
    ``config`` is a :class:`~annav_gym.envs.TrackingConfig`, the one description of the
    environment (default ``TrackingConfig()``); ``kwargs`` are its field names and override
    its fields: ``trajectory="figure_eight", trajectory_kwargs={},
    robot="pioneer_like", perturbations=Perturbations(), initial_offset=(0.0, 0.0, 0.0),
    initial_offset_jitter=(0.0, 0.0, 0.0), control_dt=0.02, physics_dt=0.01,
    task=TaskConfig(), walls=(), randomize=False, randomization=RandomizationConfig()``
    (an unknown name is a ``ValueError`` listing the fields). ``trajectory`` is
    a name from :data:`annav_gym.trajectories.TRAJECTORIES` or any object with
    ``sample(t) -> ReferenceSample``; ``robot`` a preset name or :class:`RobotParams`
    (the nominal robot: what the encoders and controllers assume);
    ``perturbations`` a :class:`Perturbations` whose parameter sets must all be valid
    robots (checked here, and at ``reset`` for ``options["perturbations"]``);
    ``control_dt`` must be an integer multiple of ``physics_dt``;
    ``initial_offset_jitter`` adds a uniform random ``[-j, j]`` to the offset at every
    reset (from ``np_random``). ``annav/TrackingRandom-v0`` sets ``randomize=True`` over
    the given config. The config is kept as ``env.unwrapped.config``.

    ## Version History

    * v0: Initial version.
    * v0, later (still v0: every valid use gives bitwise the same episodes): the
      ``config`` argument (:class:`TrackingConfig`, ``env.config``); refused with an
      error instead of coerced or deferred: actions of a non-real dtype, parameter
      changes impossible for the nominal robot (now at construction or ``reset``, not
      when they fire) and ``step`` after a failed ``reset``; memory stays bounded in
      episodes of any length (the render trail is kept only when rendering).
    * v0, 2026-12-19: with ``randomize=True`` (``TrackingRandom-v0``) the built-in
      families' references are evaluated by numba closed forms
      (:mod:`annav_gym.trajectories.kernel`) instead of numpy: the same episodes for
      every seed, with reference rows equal to ``trajectory.sample`` to rounding (about
      1e-15 relative), not bitwise. ``Tracking-v0`` (and so every benchmark record) is
      unchanged, bitwise.
    * v0, 2026-12-23: without walls the kernel integrates the chassis (pymunk's update,
      the same numbers to the bit): every episode unchanged, bitwise.
    """

    def __init__(
        self,
        config: TrackingConfig | None = None,
        *,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        self.config = resolve_config(config, kwargs)
        self._init_robot_env(render_mode)
        self.episodes = EpisodeSource(self.config)
        self.nominal = self.episodes.nominal
        cfg = self.config
        self.core = TrackingCore(1, self.nominal, cfg.task, cfg.control_dt, cfg.physics_dt,
                                 cfg.walls, curves=cfg.randomize)  # fmt: skip
        self.control_dt, self.physics_dt = self.core.control_dt, cfg.physics_dt
        self.metadata = {**self.metadata, "render_fps": render_fps(self.control_dt)}
        self.v_max = self.core.v_max
        self.observation_space, self.action_space = single_spaces(self.core)
        self.obs_index = dict(self.core.task.index)

    @property
    def time_s(self) -> float:
        """Episode time [s]."""
        return self.step_count * self.control_dt

    @property
    def world(self) -> Any:
        """The physics world (:class:`~annav_gym.physics.DiffDriveWorld`)."""
        return self.core.world

    @property
    def task(self) -> Any:
        """The task (:class:`~annav_gym.envs.task.TrackingTask`)."""
        return self.core.task

    # ----------------------------------------------------------------- episodes
    def _start_episode(self, options: dict[str, Any] | None) -> dict[str, Any]:
        trajectory, offset, perturbations = self.episodes.draw(self.np_random, options)
        self.core.reset_robot(0, trajectory, offset, perturbations, self.np_random)
        return {}

    def _outcome(self, info: dict[str, Any]) -> tuple[float, bool, bool]:
        terminated = bool(info["lost"] or info["collided"])
        return float(self.core.task.out[0, REWARD]), terminated, False

    def _draw(self, render_mode: str) -> np.ndarray | None:
        """Draw the robot, reference path, trail and current reference point."""
        if self._renderer is None:
            from annav_gym.envs.render import Renderer

            self._renderer = Renderer(render_mode, self.metadata["render_fps"])
        return self._renderer.draw(self)
