"""The renderer's optional overlay and robot-following view."""

import gymnasium as gym
import numpy as np
import pytest

import annav_gym  # noqa: F401
from annav_gym.envs.render import Renderer, configure


def _frames(**options):
    env = gym.make("annav/Tracking-v0", render_mode="rgb_array")
    env.reset(seed=0)
    if options:
        configure(env, **options)
    frames = []
    for _ in range(40):
        env.step(np.array([6.0, 5.0]))
        frames.append(env.render())
    env.close()
    return frames


def test_overlay_draws_text_and_scale_bar_only_when_asked():
    plain, over = _frames()[-1], _frames(overlay=True)[-1]
    assert plain.shape == over.shape == (600, 600, 3)
    text = (slice(5, 70), slice(5, 300))
    bar = (slice(570, 590), slice(5, 200))
    assert not np.array_equal(plain[text], over[text])
    assert not np.array_equal(plain[bar], over[bar])
    again = _frames(overlay=True)[-1]
    np.testing.assert_array_equal(over, again)  # deterministic


def _robot_centroid(frame):
    dark = np.all(frame == (40, 40, 40), axis=-1)  # the robot's outline colour
    ys, xs = np.nonzero(dark)
    return np.array([xs.mean(), ys.mean()])


def test_follow_keeps_the_robot_in_the_middle():
    fixed, followed = _frames(), _frames(follow=True, view_m=2.0)
    for frame in followed[::10]:
        assert np.linalg.norm(_robot_centroid(frame) - 300) < 30
    moved = np.linalg.norm(_robot_centroid(fixed[-1]) - _robot_centroid(fixed[0]))
    assert moved > 5  # the fixed view sees it move; the followed one keeps it centred
    assert np.linalg.norm(_robot_centroid(followed[-1]) - _robot_centroid(followed[0])) < 10


def test_bad_view_options_are_rejected():
    with pytest.raises(ValueError, match="view_m"):
        Renderer("rgb_array", 50, follow=True, view_m=0.0)
    env = gym.make("annav/Tracking-v0")
    with pytest.raises(ValueError, match="render_mode"):
        configure(env, overlay=True)


def test_each_episode_is_drawn_with_its_own_reference_path():
    """Episodes drawn after some that were not (their references freed, their ids free for
    reuse) show the path of their own reference: the frame a new renderer draws."""
    env = gym.make("annav/TrackingRandom-v0", render_mode="rgb_array")
    base = env.unwrapped
    for seed in range(150):
        env.reset(seed=seed)
        if seed % 3 == 0:  # two episodes not drawn in between
            fresh = Renderer("rgb_array", base.metadata["render_fps"])
            np.testing.assert_array_equal(env.render(), fresh.draw(base))
            fresh.close()
    env.close()
