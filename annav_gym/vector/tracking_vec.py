"""``TrackingVectorEnv``: N tracking robots in one pymunk Space, one batched step.

The robots share a Space but never collide with each other; each has its own reference,
perturbations, random generator and episode clock. Robot ``i`` runs exactly the code of a
single :class:`~annav_gym.envs.TrackingEnv` (both drive a
:class:`~annav_gym.envs.core.TrackingCore`), so with ``reset(seed=s)`` robot ``i``
reproduces ``TrackingEnv.reset(seed=s + i)`` step for step (the convention of
``SyncVectorEnv``).

Autoreset follows Gymnasium 1.x: ``AutoresetMode.NEXT_STEP`` (default): the step after an
episode ended resets that robot (its action is ignored; reward 0, not done) and returns
the first observation of the new episode. ``AutoresetMode.SAME_STEP`` resets in the same
step and puts the last observation and info in ``info["final_obs"]`` / ``info["final_info"]``
(rows valid where ``info["_final_obs"]``), as the SB3 adapter needs.

``info`` holds every entry of the single env's info as an ``(N, ...)`` array.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from annav_gym import EPISODE_STEPS
from annav_gym.envs.config import TrackingConfig, resolve_config
from annav_gym.envs.core import TrackingCore, validate_actions
from annav_gym.envs.episodes import EpisodeSource
from annav_gym.envs.tracking import single_spaces

NOISE_BLOCK = 16
"""Observations of sensor noise each robot's generator draws at once (exactly the same
numbers: see :meth:`~annav_gym.envs.events.PerturbationRuntime.draw_noise`)."""


class TrackingVectorEnv(VectorEnv[np.ndarray, np.ndarray, np.ndarray]):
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

    metadata = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": ["human", "rgb_array"],
        "render_fps": 50,
    }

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
        if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
        if max_episode_steps is not None and max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be >= 1 or None, got {max_episode_steps!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        if not (isinstance(render_robot, (int, np.integer)) and 0 <= render_robot < num_envs):
            raise ValueError(f"render_robot must be a robot index in [0, {num_envs}), "
                             f"got {render_robot!r}")  # fmt: skip
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        self.num_envs = int(num_envs)
        self.max_episode_steps = max_episode_steps
        self.config = cfg = resolve_config(config, kwargs)
        self.episodes = EpisodeSource(cfg)
        self.nominal = self.episodes.nominal
        self.core = TrackingCore(self.num_envs, self.nominal, cfg.task, cfg.control_dt,
                                 cfg.physics_dt, cfg.walls, noise_block=NOISE_BLOCK)  # fmt: skip
        self.control_dt, self.v_max = self.core.control_dt, self.core.v_max
        self.single_observation_space, self.single_action_space = single_spaces(self.core)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.obs_index = dict(self.core.task.index)
        self.render_mode, self.render_robot = render_mode, int(render_robot)
        self.trail: deque[tuple[float, float]] = deque(maxlen=3000)  # render_robot's path
        self._renderer: Any = None
        self._needs_reset = True  # until every robot was reset once
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._no_clip = np.zeros(self.num_envs, dtype=np.int64)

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

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset all robots (or those of ``options["reset_mask"]``).

        Args:
            seed: ``int`` s seeds robot ``i`` with ``s + i``; a list gives one seed per robot.
            options: As for the single env, plus ``reset_mask`` (N,) bool.

        Raises:
            ValueError: Bad seeds or options. After a reset that raised, :meth:`step`
                raises ``ResetNeeded`` until a full reset (no ``reset_mask``) succeeds.
        """
        super().reset(seed=seed if isinstance(seed, int) else None)
        n = self.num_envs
        if seed is None or isinstance(seed, (int, np.integer)):
            seeds: list[int | None] = (
                [None] * n if seed is None else [int(seed) + i for i in range(n)]
            )
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed list must have num_envs={n} entries, got {len(seeds)}")
        options = dict(options or {})
        mask = np.asarray(options.pop("reset_mask", np.ones(n, dtype=bool)))
        if mask.shape != (n,) or mask.dtype != np.bool_ or not mask.any():
            raise ValueError(
                f"options['reset_mask'] must be a ({n},) bool array with a True, got {mask!r}"
            )
        if self._needs_reset and not mask.all():
            raise ValueError("the first reset must reset every robot (no reset_mask)")
        rows = np.flatnonzero(mask)
        self._needs_reset = True  # stays so if a robot's reset raises (full reset needed)
        self._reset_robots(rows.tolist(), [seeds[i] for i in rows], options)
        self._needs_reset = False
        self._autoreset[rows] = False
        obs = self.core.observe(None if mask.all() else rows.tolist())
        info = _with_masks(self.core.info_batch(self._no_clip))
        self._trace(mask[self.render_robot])
        return obs, info

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Apply (N, 2) voltages [V] for one control period."""
        if self._needs_reset:
            raise ResetNeeded("call reset() before step() (the last reset failed or none ran)")
        u, n_clipped, clipped = validate_actions(actions, self.num_envs, self.v_max)
        self.core.step(u, n_clipped, clipped)
        restart = (
            np.flatnonzero(self._autoreset)
            if self.autoreset_mode == AutoresetMode.NEXT_STEP
            else np.zeros(0, dtype=np.int64)
        )
        if len(restart):
            self._reset_robots(restart.tolist(), [None] * len(restart), None)
        obs = self.core.observe()
        reward = self.core.task.reward.copy()
        terminated = self.core.task.lost | self.core.collided
        truncated = np.zeros(self.num_envs, dtype=bool)
        if self.max_episode_steps is not None:
            truncated = self.core.step_count >= self.max_episode_steps  # as TimeLimit
        info = _with_masks(self.core.info_batch(clipped))
        if len(restart):
            reward[restart] = 0.0
            terminated[restart] = truncated[restart] = False
        done = terminated | truncated
        if self.autoreset_mode == AutoresetMode.SAME_STEP and done.any():
            rows = np.flatnonzero(done)
            info["final_obs"], info["_final_obs"] = obs.copy(), done.copy()
            info["final_info"], info["_final_info"] = info.copy(), done.copy()
            self._reset_robots(rows.tolist(), [None] * len(rows), None)
            obs = self.core.observe(rows.tolist())
        else:
            self._autoreset = done
        if self.render_mode is not None:
            self._trace(bool(np.isin(self.render_robot, restart)))
        return obs, reward, terminated, truncated, info

    def _trace(self, restarted: bool) -> None:
        """Extend the rendered robot's trail (started anew when it was reset)."""
        if self.render_mode is None:
            return
        if restarted:
            self.trail.clear()
        x, y = self.core.kin[self.render_robot, :2]
        self.trail.append((float(x), float(y)))

    def render(self) -> Any:
        """Draw robot ``render_robot`` (as a single env would); see ``render_mode``."""
        if self.render_mode is None:
            return None
        if self._renderer is None:
            from annav_gym.envs.render import Renderer

            self._renderer = Renderer(self.render_mode, int(self.metadata["render_fps"]),
                                      robot=self.render_robot)  # fmt: skip
        return self._renderer.draw(self)

    def close(self, **kwargs: Any) -> None:
        """Close the render window, if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close(**kwargs)


def _with_masks(info: dict[str, Any]) -> dict[str, Any]:
    """Add Gymnasium's ``_key`` masks (which robots have ``key``: all of them, every step).

    One read-only all-True array serves every key of the step.
    """
    everyone = np.ones(len(info["time_s"]), dtype=bool)
    everyone.flags.writeable = False
    for key in [k for k in info if not k.startswith("_")]:
        info[f"_{key}"] = everyone
    return info
