"""annav-gym: benchmark environments for adaptive and learned control of wheeled robots.

Importing the package registers the environments (and does nothing else)::

    import gymnasium as gym
    env = gym.make("annav_gym:annav/Tracking-v0")
"""

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

EPISODE_STEPS = 1500
"""Episode length of the registered ids: 1500 control steps of 20 ms = 30 s."""

# Each id: (env class, vector env class, kwargs, max_episode_steps). Tracking-v0 is
# TrackingConfig() itself (no kwargs), so that ``gymnasium.make("annav/Tracking-v0",
# config=cfg)`` is exactly ``cfg``; likewise Navigation-v0 and NavigationConfig(), whose env
# truncates at ``config.episode_steps`` itself (no TimeLimit).
_TRACKING = ("annav_gym.envs.tracking:TrackingEnv",
             "annav_gym.vector.tracking_vec:TrackingVectorEnv")  # fmt: skip
_NAVIGATION = ("annav_gym.nav.env:NavigationEnv", "annav_gym.nav.vector:NavigationVectorEnv")
_IDS: dict[str, tuple[tuple[str, str], dict[str, object], int | None]] = {
    "annav/Tracking-v0": (_TRACKING, {}, EPISODE_STEPS),
    "annav/TrackingRandom-v0": (_TRACKING, {"randomize": True}, EPISODE_STEPS),
    "annav/Navigation-v0": (_NAVIGATION, {}, None),
    "annav/NavigationRandom-v0": (_NAVIGATION, {"randomize": True}, None),
}
for _env_id, ((_entry, _vector_entry), _kwargs, _max_steps) in _IDS.items():
    if _env_id not in registry:
        register(
            id=_env_id,
            entry_point=_entry,
            vector_entry_point=_vector_entry,
            max_episode_steps=_max_steps,
            kwargs=_kwargs,
        )

__all__ = ["EPISODE_STEPS", "__version__"]
