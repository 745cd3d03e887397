"""``NavigationVectorEnv``: N navigating robots in one pymunk Space, one batched step.

Each robot has its own map (its obstacles are in the shared Space, but only it touches
them), perturbations, generator and episode clock, and runs exactly the code of a single
:class:`~annav_gym.nav.env.NavigationEnv` (both drive a :class:`~annav_gym.nav.core.NavCore`),
so with ``reset(seed=s)`` robot ``i`` reproduces ``NavigationEnv.reset(seed=s + i)`` step
for step (the convention of ``SyncVectorEnv``).

Autoreset as the tracking vector env (Gymnasium 1.x): ``AutoresetMode.NEXT_STEP``
(default) resets a robot on the step after its episode ended (its action is ignored;
reward 0, not done); ``AutoresetMode.SAME_STEP`` resets in the same step and puts the last
observation and info in ``info["final_obs"]`` / ``info["final_info"]``. ``info`` holds
every entry of the single env's info as an ``(N, ...)`` array with Gymnasium's ``_key``
masks; ``info["map"]`` (an object array, valid where ``info["_map"]``) holds the new maps
of the robots reset in that call or step; all current maps are :attr:`nav_maps`.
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

from annav_gym.envs.core import validate_actions
from annav_gym.nav.config import NavigationConfig, resolve_config
from annav_gym.nav.core import NavCore, draw_episode
from annav_gym.nav.env import TRAIL_POINTS, check_path, single_spaces
from annav_gym.nav.grid import robot_radius_m
from annav_gym.nav.maps import NavMap


class NavigationVectorEnv(VectorEnv[np.ndarray, np.ndarray, np.ndarray]):
    """N robots of ``annav/Navigation-v0`` (or ``-Random-v0``) stepped together.

    Args:
        num_envs: Number of robots.
        autoreset_mode: ``AutoresetMode.NEXT_STEP`` or ``AutoresetMode.SAME_STEP``.
        config: The environment (:class:`~annav_gym.nav.config.NavigationConfig`, shared by
            all robots; maps and randomised episodes differ per robot).
        render_mode: ``None``, ``"rgb_array"`` or ``"human"``: :meth:`render` draws robot
            ``render_robot`` as a single env would.
        render_robot: Which robot :meth:`render` shows.
        **kwargs: :class:`~annav_gym.nav.config.NavigationConfig` fields overriding
            ``config``'s, as for the single env.
    """

    metadata = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": ["human", "rgb_array"],
        "render_fps": 50,
    }

    def __init__(
        self,
        num_envs: int = 1,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        config: NavigationConfig | None = None,
        *,
        render_mode: str | None = None,
        render_robot: int = 0,
        **kwargs: Any,
    ) -> None:
        if (
            isinstance(num_envs, bool)
            or not isinstance(num_envs, (int, np.integer))
            or num_envs < 1
        ):
            raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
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
        self.config = resolve_config(config, kwargs)
        self.core = NavCore(self.num_envs, self.config)
        self.nominal = self.core.nominal
        self.control_dt, self.v_max = self.core.control_dt, self.core.v_max
        self.single_observation_space, self.single_action_space = single_spaces(self.core)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.obs_index = dict(self.core.task.index)
        self.beam_angles = self.core.task.beam_angles.copy()
        self.robot_radius_m = robot_radius_m(self.nominal)
        self.render_mode, self.render_robot = render_mode, int(render_robot)
        self.trail: deque[tuple[float, float]] = deque(maxlen=TRAIL_POINTS)
        self.path_overlays: list[np.ndarray | None] = [None] * self.num_envs
        self._renderer: Any = None
        self._needs_reset = True
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._no_clip = np.zeros(self.num_envs, dtype=np.int64)

    @property
    def nav_maps(self) -> list[NavMap | None]:
        """Each robot's current map."""
        return list(self.core.scene.maps)

    def set_path_overlay(self, i: int, xy: Any) -> None:
        """Draw the path ``xy`` ((K, 2) points [m]) in robot ``i``'s frames (``None``: none)."""
        if not (isinstance(i, (int, np.integer)) and 0 <= i < self.num_envs):
            raise ValueError(f"robot index must be in [0, {self.num_envs}), got {i!r}")
        self.path_overlays[int(i)] = check_path(xy)

    def _reset_robot(self, i: int, seed: int | None, options: dict[str, Any] | None) -> None:
        if seed is not None or self._rngs[i] is None:
            self._rngs[i] = seeding.np_random(seed)[0]
        rng = self._rngs[i]
        assert rng is not None
        nav_map, perturbations = draw_episode(self.config, rng, options)
        self.core.reset_robot(i, nav_map, perturbations, rng)
        self.path_overlays[i] = None

    def _maps_info(self, info: dict[str, Any], rows: Sequence[int]) -> dict[str, Any]:
        maps = np.full(self.num_envs, None, dtype=object)
        mask = np.zeros(self.num_envs, dtype=bool)
        for i in rows:
            maps[i], mask[i] = self.core.scene.maps[i], True
        info["map"], info["_map"] = maps, mask
        return info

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
                raises ``ResetNeeded`` until a full reset succeeds.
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
        self._needs_reset = True
        for i in rows:
            self._reset_robot(int(i), seeds[i], options)
        self._needs_reset = False
        self._autoreset[rows] = False
        obs = self.core.observe(None if mask.all() else rows.tolist())
        info = self._maps_info(_with_masks(self.core.info_batch(self._no_clip)), rows.tolist())
        self._trace(bool(mask[self.render_robot]))
        return obs, info

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Apply (N, 2) voltages [V] for one control period."""
        if self._needs_reset:
            raise ResetNeeded("call reset() before step() (the last reset failed or none ran)")
        u, n_clipped, clipped = validate_actions(actions, self.num_envs, self.v_max)
        self.core.step(u, n_clipped, clipped)
        next_step = self.autoreset_mode == AutoresetMode.NEXT_STEP
        restart = np.flatnonzero(self._autoreset) if next_step else np.zeros(0, np.int64)
        for i in restart:
            self._reset_robot(int(i), None, None)
        obs = self.core.observe()
        reward = self.core.task.reward.copy()
        terminated = self.core.task.goal_reached | self.core.collided
        truncated = (self.core.step_count >= self.config.episode_steps) & ~terminated
        info = _with_masks(self.core.info_batch(clipped))
        if len(restart):
            reward[restart] = 0.0
            terminated[restart] = truncated[restart] = False
            self._maps_info(info, restart.tolist())
        done = terminated | truncated
        if self.autoreset_mode == AutoresetMode.SAME_STEP and done.any():
            rows = np.flatnonzero(done)
            info["final_obs"], info["_final_obs"] = obs.copy(), done.copy()
            info["final_info"], info["_final_info"] = info.copy(), done.copy()
            for i in rows:
                self._reset_robot(int(i), None, None)
            obs = self.core.observe(rows.tolist())
            self._maps_info(info, rows.tolist())
        else:
            self._autoreset = done
        self._trace(bool(np.isin(self.render_robot, restart)))
        return obs, reward, terminated, truncated, info

    def _trace(self, restarted: bool) -> None:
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
            from annav_gym.nav.render import NavRenderer

            self._renderer = NavRenderer(self.render_mode, int(self.metadata["render_fps"]))
        k = self.render_robot
        return self._renderer.draw(self.core, k, self.trail, self.path_overlays[k])

    def close(self, **kwargs: Any) -> None:
        """Close the render window, if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close(**kwargs)


def _with_masks(info: dict[str, Any]) -> dict[str, Any]:
    """Add Gymnasium's ``_key`` masks (which robots have ``key``: all of them, every step)."""
    every = np.ones(len(info["time_s"]), dtype=bool)
    every.flags.writeable = False  # one read-only mask, shared by the keys of this step
    for key in [k for k in info if not k.startswith("_")]:
        info[f"_{key}"] = every
    return info
