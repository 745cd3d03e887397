"""``RobotVectorEnv``: what the native vector envs of annav-gym share.

N robots in one world, one batched step, each robot with its own generator and
episode clock. This base owns the Gymnasium side once: seeding (``reset(seed=s)`` seeds
robot ``i`` with ``s + i``, the convention of ``SyncVectorEnv``), partial resets
(``options["reset_mask"]``), action validation, Gymnasium 1.x autoreset and the rendered
robot's trail. A subclass builds its ``core`` (a batched core with ``step``, ``observe``,
``info_batch``, ``task.reward``, ``kin`` and ``step_count``) and says how robots start an
episode (:meth:`_reset_robots`) and when one ends (:meth:`_episode_end`).

Autoreset: ``AutoresetMode.NEXT_STEP`` (default): the step after an episode ended resets
that robot (its action is ignored; reward 0, not done) and returns the first observation
of the new episode. ``AutoresetMode.SAME_STEP`` resets in the same step and puts the last
observation and info in ``info["final_obs"]`` / ``info["final_info"]`` (rows valid where
``info["_final_obs"]``), as the SB3 adapter needs.
"""

from __future__ import annotations

from abc import abstractmethod
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode, VectorEnv

from annav_gym.envs.core import validate_actions
from annav_gym.validation import is_int


class RobotVectorEnv(VectorEnv[np.ndarray, np.ndarray, np.ndarray]):
    """Reset, step and autoreset of N robots; subclasses supply the core and the episodes."""

    metadata = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": ["human", "rgb_array"],
        "render_fps": 50,
    }
    core: Any
    v_max: float

    def _init_robots(
        self,
        num_envs: int,
        autoreset_mode: AutoresetMode | str,
        render_mode: str | None,
        render_robot: int,
        trail_points: int,
    ) -> None:
        """Validate and set the shared settings (call first in a subclass's ``__init__``)."""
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
        self.render_mode, self.render_robot = render_mode, int(render_robot)
        self.trail: deque[tuple[float, float]] = deque(maxlen=trail_points)
        self._renderer: Any = None
        self._needs_reset = True  # until every robot was reset once
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._no_clip = np.zeros(self.num_envs, dtype=np.int64)

    # ------------------------------------------------------------------ hooks
    @abstractmethod
    def _reset_robots(
        self, rows: Sequence[int], seeds: Sequence[int | None], options: dict[str, Any] | None
    ) -> None:
        """New episodes for ``rows`` (``seeds[k]`` seeds robot ``rows[k]``; ``None``: go on)."""

    @abstractmethod
    def _episode_end(self) -> tuple[np.ndarray, np.ndarray]:
        """``(terminated, truncated)``, (N,) bools, after a step."""

    def _reset_info(self, info: dict[str, Any], rows: Sequence[int]) -> None:
        """Add what ``info`` says of the robots ``rows`` that just started (default nothing)."""

    # ------------------------------------------------------------------ Gymnasium API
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
            ok = isinstance(seed, Sequence) and not isinstance(seed, (str, bytes))
            seeds = list(seed) if ok else []
            if not ok or not all(s is None or is_int(s) for s in seeds):
                raise ValueError(f"seed must be an int, None or a list of {n} ints or None, "
                                 f"got {seed!r}")  # fmt: skip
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
        rows = np.flatnonzero(mask).tolist()
        self._needs_reset = True  # stays so if a robot's reset raises (full reset needed)
        self._reset_robots(rows, [seeds[i] for i in rows], options)
        self._needs_reset = False
        self._autoreset[rows] = False
        obs = self.core.observe(None if mask.all() else rows)
        info = with_masks(self.core.info_batch(self._no_clip))
        self._reset_info(info, rows)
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
        restart = (
            np.flatnonzero(self._autoreset)
            if self.autoreset_mode == AutoresetMode.NEXT_STEP
            else np.zeros(0, dtype=np.int64)
        )
        if len(restart):
            self._reset_robots(restart.tolist(), [None] * len(restart), None)
        obs = self.core.observe()
        reward = self.core.task.reward.copy()
        terminated, truncated = self._episode_end()
        if len(restart):  # their actions were ignored: nothing of them was clipped
            clipped = clipped.copy()
            clipped[restart] = 0
        info = with_masks(self.core.info_batch(clipped))
        if len(restart):
            reward[restart] = 0.0
            terminated[restart] = truncated[restart] = False
            self._reset_info(info, restart.tolist())
        done = terminated | truncated
        if self.autoreset_mode == AutoresetMode.SAME_STEP and done.any():
            rows = np.flatnonzero(done).tolist()
            final_obs, final_info = obs.copy(), info
            self._reset_robots(rows, [None] * len(rows), None)
            obs = self.core.observe(rows)
            # the robots just reset show their new episode's first info (as the reset of a
            # SyncVectorEnv's sub-env would); the finished episode's is in final_info
            info = with_masks(self.core.info_batch(np.where(done, 0, clipped)))
            info["final_obs"], info["_final_obs"] = final_obs, done.copy()
            info["final_info"], info["_final_info"] = final_info, done.copy()
            self._reset_info(info, rows)
        else:
            self._autoreset = done
        if self.render_mode is not None:
            self._trace(bool(np.isin(self.render_robot, restart)))
        return obs, reward, terminated, truncated, info

    def _draw_mode(self) -> str | None:
        """The ``render_mode`` :meth:`render` draws with (``None``: it draws nothing).

        Raises:
            ResetNeeded: Before a successful reset (as ``OrderEnforcing`` for a single env).
        """
        if self.render_mode is not None and self._needs_reset:
            raise ResetNeeded("call reset() before render()")
        return self.render_mode

    def _trace(self, restarted: bool) -> None:
        """Extend the rendered robot's trail (started anew when it was reset)."""
        if self.render_mode is None:
            return
        if restarted:
            self.trail.clear()
        x, y = self.core.kin[self.render_robot, :2]
        self.trail.append((float(x), float(y)))

    def close(self, **kwargs: Any) -> None:
        """Close the render window, if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close(**kwargs)


def episode_limit(max_episode_steps: object) -> int | None:
    """``max_episode_steps`` as an int >= 1 or ``None`` (``ValueError`` names a bad value)."""
    if max_episode_steps is None:
        return None
    if not is_int(max_episode_steps) or max_episode_steps < 1:  # type: ignore[operator]
        raise ValueError(
            f"max_episode_steps must be an int >= 1 or None, got {max_episode_steps!r}"
        )
    return int(max_episode_steps)  # type: ignore[call-overload]


def with_masks(info: dict[str, Any]) -> dict[str, Any]:
    """Add Gymnasium's ``_key`` masks (which robots have ``key``: all of them, every step).

    One read-only all-True array of each length serves every key of every step.
    """
    n = len(info["time_s"])
    everyone = _EVERYONE.get(n)
    if everyone is None:
        everyone = _EVERYONE[n] = np.ones(n, dtype=bool)
        everyone.flags.writeable = False
    info.update({_MASK_NAMES.get(key) or _mask_name(key): everyone
                 for key in list(info) if key[0] != "_"})  # fmt: skip
    return info


_EVERYONE: dict[int, np.ndarray] = {}
_MASK_NAMES: dict[str, str] = {}


def _mask_name(key: str) -> str:
    name = _MASK_NAMES[key] = f"_{key}"
    return name
