"""The named layout of the kernel's output row: complete, and what info reports."""

import numpy as np

from annav_gym.envs import OUT_GROUPS, TrackingEnv
from annav_gym.envs.layout import N_OUT, REWARD_TERM_COLUMNS, Out
from annav_gym.envs.task import REWARD_TERMS
from annav_gym.perturbations import Perturbations, Push
from annav_gym.vector import TrackingVectorEnv


def test_groups_and_scalars_cover_every_column_once():
    columns = [c for s in OUT_GROUPS.values() for c in range(s.start, s.stop)]
    columns += [Out.REWARD, Out.LOST]
    assert sorted(columns) == list(range(N_OUT))
    assert list(REWARD_TERM_COLUMNS) == list(REWARD_TERMS)
    assert list(REWARD_TERM_COLUMNS.values()) == list(range(Out.R_POSITION, Out.R_SMOOTHNESS + 1))


def test_the_kernel_writes_every_column_and_info_reads_them_by_name():
    env = TrackingEnv(perturbations=Perturbations(pushes=(Push(0.0, 1.0, 20.0),)))
    env.reset(seed=0)
    env.task.out[:] = np.nan
    _, reward, _, _, info = env.step(np.array([5.0, -3.0]))
    row = env.task.out[0]
    assert np.all(np.isfinite(row))  # nothing left unwritten
    for name, cols in OUT_GROUPS.items():
        if name != "reward_terms":
            np.testing.assert_array_equal(info[name], row[cols])
    assert [info["reward_terms"][t] for t in REWARD_TERMS] == list(row[OUT_GROUPS["reward_terms"]])
    assert reward == row[Out.REWARD] and info["lost"] == (row[Out.LOST] > 0)
    np.testing.assert_array_equal(info["applied_voltage_v"], [5.0, -3.0])
    np.testing.assert_array_equal(info["pose"], env.kin[0, :3])
    np.testing.assert_array_equal(info["wheel_speeds_radps"], env.world.wheel[0, :2])


def test_vector_info_uses_the_same_layout():
    venv = TrackingVectorEnv(num_envs=2)
    venv.reset(seed=0)
    _, reward, _, _, info = venv.step(np.array([[5.0, 4.0], [3.0, 6.0]]))
    out = venv.core.task.out
    for name, cols in OUT_GROUPS.items():
        if name != "reward_terms":
            np.testing.assert_array_equal(info[name], out[:, cols])
    np.testing.assert_array_equal(reward, out[:, Out.REWARD])
    for term, col in REWARD_TERM_COLUMNS.items():
        np.testing.assert_array_equal(info["reward_terms"][term], out[:, col])
