"""``TrackingVectorEnv``: N tracking robots in one world, one batched step.

The robots share one world but never collide with each other; each has its own reference,
perturbations, random generator and episode clock. Robot ``i`` runs exactly the code of a
single :class:`~annav_gym.envs.TrackingEnv` (both drive a
:class:`~annav_gym.envs.core.TrackingCore`), so with ``reset(seed=s)`` robot ``i``
reproduces ``TrackingEnv.reset(seed=s + i)`` step for step (the convention of
``SyncVectorEnv``).

Seeding, partial resets and autoreset (Gymnasium 1.x) are those of
:class:`~annav_gym.vector.robots.RobotVectorEnv`.

``info`` holds every entry of the single env's info as an ``(N, ...)`` array.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from annav_gym import EPISODE_STEPS
from annav_gym.envs.config import TrackingConfig, resolve_config
from annav_gym.envs.core import TrackingCore
from annav_gym.envs.episodes import EpisodeSource
from annav_gym.envs.robot_env import TRAIL_POINTS, render_fps
from annav_gym.envs.tracking import single_spaces
from annav_gym.vector.robots import RobotVectorEnv, episode_limit

NOISE_BLOCK = 16
"""Observations of sensor noise each robot's generator draws at once (exactly the same
numbers: see :meth:`~annav_gym.envs.events.PerturbationRuntime.draw_noise`)."""


class TrackingVectorEnv(RobotVectorEnv):
    """N robots of ``annav/Tracking-v0`` (or ``-Random-v0``) stepped together.

    Args:
        num_envs: Number of robots.
        max_episode_steps: Truncation horizon of every episode (control steps).
        autoreset_mode: ``AutoresetMode.NEXT_STEP`` or ``AutoresetMode.SAME_STEP``.
        config: The environment (:class:`~annav_gym.envs.TrackingConfig`, shared by all
            robots; randomised episodes differ per robot). Kept as :attr:`config`.
        render_mode: ``None``, ``"rgb_array"`` or ``"human"``: :meth:`render` draws robot
            ``render_robot`` (the single env's view of it, with its trail).
        render_robot: Which robot :meth:`render` shows.
        **kwargs: :class:`~annav_gym.envs.TrackingConfig` fields overriding ``config``'s,
            as for :class:`~annav_gym.envs.TrackingEnv`.
    """

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = EPISODE_STEPS,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        config: TrackingConfig | None = None,
        *,
        render_mode: str | None = None,
        render_robot: int = 0,
        **kwargs: Any,
    ) -> None:
        self._init_robots(num_envs, autoreset_mode, render_mode, render_robot, TRAIL_POINTS)
        self.max_episode_steps = episode_limit(max_episode_steps)
        self.config = cfg = resolve_config(config, kwargs)
        self.episodes = EpisodeSource(cfg)
        self.nominal = self.episodes.nominal
        self.core = TrackingCore(self.num_envs, self.nominal, cfg.task, cfg.control_dt,
                                 cfg.physics_dt, cfg.walls, noise_block=NOISE_BLOCK,
                                 curves=cfg.randomize)  # fmt: skip
        self.control_dt, self.v_max = self.core.control_dt, self.core.v_max
        self.metadata = {**self.metadata, "render_fps": render_fps(self.control_dt)}
        self.single_observation_space, self.single_action_space = single_spaces(self.core)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.obs_index = dict(self.core.task.index)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs

    def _reset_robots(
        self, rows: Sequence[int], seeds: Sequence[int | None], options: dict[str, Any] | None
    ) -> None:
        """New episodes for ``rows`` (``seeds[k]`` seeds robot ``rows[k]``), in one batch."""
        self.core.events.settle(rows)  # the generators as if noise were drawn step by step
        rngs = []
        for i, seed in zip(rows, seeds, strict=True):
            rng = self._rngs[i]
            if seed is not None or rng is None:
                rng = self._rngs[i] = seeding.np_random(seed)[0]
            rngs.append(rng)
        episodes = [self.episodes.draw(rng, options) for rng in rngs]
        self.core.reset_robots(rows, episodes, rngs)

    def _episode_end(self) -> tuple[np.ndarray, np.ndarray]:
        """Lost or collided; truncated at ``max_episode_steps`` (as ``TimeLimit``)."""
        terminated = self.core.task.lost | self.core.collided
        if self.max_episode_steps is None:
            return terminated, np.zeros(self.num_envs, dtype=bool)
        return terminated, self.core.step_count >= self.max_episode_steps

    def render(self) -> Any:
        """Draw robot ``render_robot`` (as a single env would); see ``render_mode``."""
        mode = self._draw_mode()
        if mode is None:
            return None
        if self._renderer is None:
            from annav_gym.envs.render import Renderer

            self._renderer = Renderer(mode, int(self.metadata["render_fps"]),
                                      robot=self.render_robot)  # fmt: skip
        return self._renderer.draw(self)
