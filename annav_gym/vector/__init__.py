"""Vector environments: many robots in one world, on the single env's core."""

from annav_gym.vector.tracking_vec import TrackingVectorEnv

__all__ = ["TrackingVectorEnv"]
