"""Stable-Baselines3 ``VecEnv`` over :class:`~annav_gym.nav.vector.NavigationVectorEnv`.

The tracking adapter (:class:`~annav_gym.vector.sb3.SB3TrackingVecEnv`: same-step resets,
``terminal_observation``, actions in ``[-1, 1]`` scaled to volts) around the navigation
robots::

    from stable_baselines3 import PPO
    venv = SB3NavigationVecEnv(num_envs=8, randomize=True)
    PPO("MlpPolicy", venv).learn(10_000)
"""

from __future__ import annotations

from typing import Any

from annav_gym.nav.vector import NavigationVectorEnv
from annav_gym.vector.sb3 import SB3TrackingVecEnv


class SB3NavigationVecEnv(SB3TrackingVecEnv):
    """N navigation robots as one SB3 ``VecEnv``.

    Args:
        num_envs: Number of robots.
        normalize_actions: Actions in ``[-1, 1]`` (scaled by ``V_max``) instead of volts.
        **env_kwargs: Arguments of :class:`~annav_gym.nav.vector.NavigationVectorEnv`
            (``randomize=True`` for the training distribution of
            ``annav/NavigationRandom-v0``).
    """

    vector_env_class: Any = NavigationVectorEnv
