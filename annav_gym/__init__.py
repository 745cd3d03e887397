"""annav-gym: benchmark environments for adaptive and learned control of wheeled robots.

Importing the package registers the environments (and does nothing else)::

    import gymnasium as gym
    env = gym.make("annav_gym:annav/Tracking-v0")
"""

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

EPISODE_STEPS = 1500
"""Episode length of the registered ids: 1500 control steps of 20 ms = 30 s."""

# Tracking-v0 is TrackingConfig() itself (no kwargs), so that
# ``gymnasium.make("annav/Tracking-v0", config=cfg)`` is exactly ``cfg``.
_IDS: dict[str, dict[str, object]] = {
    "annav/Tracking-v0": {},
    "annav/TrackingRandom-v0": {"randomize": True},
}
for _env_id, _kwargs in _IDS.items():
    if _env_id not in registry:
        register(
            id=_env_id,
            entry_point="annav_gym.envs.tracking:TrackingEnv",
            vector_entry_point="annav_gym.vector.tracking_vec:TrackingVectorEnv",
            max_episode_steps=EPISODE_STEPS,
            kwargs=_kwargs,
        )

# Navigation-v0 is NavigationConfig() itself; the env truncates at config.episode_steps.
_NAV_IDS: dict[str, dict[str, object]] = {
    "annav/Navigation-v0": {},
    "annav/NavigationRandom-v0": {"randomize": True},
}
for _env_id, _kwargs in _NAV_IDS.items():
    if _env_id not in registry:
        register(
            id=_env_id,
            entry_point="annav_gym.nav.env:NavigationEnv",
            vector_entry_point="annav_gym.nav.vector:NavigationVectorEnv",
            kwargs=_kwargs,
        )

__all__ = ["EPISODE_STEPS", "__version__"]
