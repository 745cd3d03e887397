"""Gymnasium environments of annav-gym."""

from annav_gym.envs.core import TrackingCore
from annav_gym.envs.randomization import RandomizationConfig
from annav_gym.envs.task import REWARD_TERMS, RewardWeights, TaskConfig, TrackingTask
from annav_gym.envs.tracking import TrackingEnv

__all__ = [
    "REWARD_TERMS",
    "RandomizationConfig",
    "RewardWeights",
    "TaskConfig",
    "TrackingCore",
    "TrackingEnv",
    "TrackingTask",
]
