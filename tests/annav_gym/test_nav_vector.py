"""The native navigation vector env: robot i is the single env seeded i, bitwise."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import annav_gym  # noqa: F401  (registers the ids)
from annav_gym.nav.maps import NavMap
from annav_gym.nav.shapes import Circle
from annav_gym.nav.vector import NavigationVectorEnv
from annav_gym.perturbations import Perturbations, SensorNoise

KWARGS = {"n_moving": 1, "range_noise_std_m": 0.02, "range_dropout": 0.05,
          "perturbations": Perturbations(noise=SensorNoise(position_std_m=0.01))}  # fmt: skip


@pytest.mark.parametrize("env_id", ["annav/Navigation-v0", "annav/NavigationRandom-v0"])
def test_robot_i_is_the_single_env_seeded_i(env_id):
    n, seed = 4, 10
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **KWARGS)
    envs = [gym.make(env_id, **KWARGS) for _ in range(n)]
    obs, info = venv.reset(seed=seed)
    for i, env in enumerate(envs):
        single, single_info = env.reset(seed=seed + i)
        assert np.array_equal(obs[i], single) and info["map"][i] == single_info["map"]
    rng = np.random.default_rng(0)
    pending = [False] * n  # NEXT_STEP: the step after an end resets that robot
    ends = 0
    for _ in range(300):
        actions = rng.uniform(0.0, 12.0, (n, 2))
        obs, reward, terminated, truncated, info = venv.step(actions)
        for i, env in enumerate(envs):
            if pending[i]:
                single, single_info = env.reset()
                assert np.array_equal(obs[i], single) and info["_map"][i]
                assert info["map"][i] == single_info["map"] and reward[i] == 0.0
                pending[i] = False
                continue
            single, r, term, trunc, single_info = env.step(actions[i])
            assert np.array_equal(obs[i], single)
            assert (r, term, trunc) == (reward[i], terminated[i], truncated[i])
            assert info["collided"][i] == single_info["collided"]
            assert np.array_equal(info["pose"][i], single_info["pose"])
            pending[i] = term or trunc
            ends += term or trunc
    assert ends >= 2  # episodes ended and were restarted on the way


def test_robots_touch_only_their_own_obstacles():
    free = NavMap((0, 0, 6, 6), (), (1.0, 3.0, 0.0), (5.0, 5.0))
    # robot 1 stands aside; its obstacle sits on robot 0's way
    blocked = NavMap((0, 0, 6, 6), (Circle(2.5, 3.0, 0.3),), (1.0, 1.0, 0.0), (5.0, 5.0))
    venv = NavigationVectorEnv(2)
    venv.reset(seed=0)
    venv.reset(options={"map": free, "reset_mask": np.array([True, False])})
    venv.reset(options={"map": blocked, "reset_mask": np.array([False, True])})
    assert venv.nav_maps == [free, blocked]
    for _ in range(200):
        _, _, terminated, _, info = venv.step(np.array([[4.0, 4.0], [0.0, 0.0]]))
        assert not terminated.any()
    # robot 0 drove through robot 1's obstacle as if it were not there
    alone = gym.make("annav/Navigation-v0", map=free)
    alone.reset(seed=0)
    for _ in range(200):
        *_, alone_info = alone.step(np.array([4.0, 4.0]))
    assert info["pose"][0][0] + 0.17 > 2.5  # the footprint front is inside the disc
    assert np.array_equal(info["pose"][0], alone_info["pose"])
    # and the same obstacle stops robot 0 when it is on robot 0's own map
    own = NavMap((0, 0, 6, 6), (Circle(2.5, 3.0, 0.3),), (1.0, 3.0, 0.0), (5.0, 5.0))
    venv.reset(options={"map": own, "reset_mask": np.array([True, False])})
    for _ in range(200):
        _, _, terminated, _, info = venv.step(np.array([[4.0, 4.0], [0.0, 0.0]]))
        if terminated[0]:
            break
    assert info["collided"].tolist() == [True, False]


def test_same_step_autoreset_reports_the_final_observation():
    venv = NavigationVectorEnv(3, autoreset_mode=AutoresetMode.SAME_STEP, episode_steps=7)
    venv.reset(seed=0)
    for _ in range(7):
        obs, _, terminated, truncated, info = venv.step(np.zeros((3, 2)))
    assert truncated.all() and info["_final_obs"].all() and info["_map"].all()
    assert all(isinstance(m, NavMap) for m in info["map"])
    assert not np.array_equal(info["final_obs"], obs)  # new maps, new observations
    assert (venv.core.step_count == 0).all()


def test_vector_arguments_and_render():
    with pytest.raises(ValueError):
        NavigationVectorEnv(0)
    with pytest.raises(ValueError):
        NavigationVectorEnv(2, render_robot=2)
    venv = NavigationVectorEnv(2, render_mode="rgb_array", render_robot=1)
    with pytest.raises(gym.error.ResetNeeded):
        venv.step(np.zeros((2, 2)))
    venv.reset(seed=0)
    venv.set_path_overlay(1, [[0.5, 0.5], [2.0, 2.0]])
    frame = venv.render()
    assert frame.shape == (600, 600, 3)
    with pytest.raises(ValueError):
        venv.set_path_overlay(5, None)
    venv.close()


def test_sb3_adapter_runs_ppo_and_reports_terminal_observations():
    from stable_baselines3 import PPO

    from annav_gym.nav.sb3 import SB3NavigationVecEnv

    venv = SB3NavigationVecEnv(num_envs=2, episode_steps=20, n_beams=8)
    venv.seed(0)
    obs = venv.reset()
    assert obs.shape == (2, 21)
    infos = []
    for _ in range(20):
        venv.step_async(np.zeros((2, 2)))
        obs, _, dones, infos = venv.step_wait()
    assert dones.all() and all(i["TimeLimit.truncated"] for i in infos)
    assert all(i["terminal_observation"].shape == (21,) for i in infos)
    PPO("MlpPolicy", venv, n_steps=32, batch_size=32, n_epochs=1, seed=0).learn(64)
