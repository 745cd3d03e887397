"""The held-out reference families of the test split: closed forms against numbers."""

import math

import numpy as np
import pytest

from annav_gym.trajectories import LaneChange, Lissajous, as_array

DT = 1e-3


def fd_check(traj, t_end: float) -> None:
    """Heading, speed and yaw rate equal finite differences of the sampled path."""
    t = np.arange(0.0, t_end, DT)
    a = as_array(traj.sample(t))
    v_fd = np.hypot(np.diff(a[:, 0]), np.diff(a[:, 1])) / DT
    np.testing.assert_allclose(v_fd, 0.5 * (a[1:, 3] + a[:-1, 3]), atol=2e-4)
    th_fd = np.arctan2(np.diff(a[:, 1]), np.diff(a[:, 0]))
    mid = np.angle(np.exp(1j * a[1:, 2]) + np.exp(1j * a[:-1, 2]))  # circular mean
    np.testing.assert_allclose(np.angle(np.exp(1j * (th_fd - mid))), 0.0, atol=1e-3)
    w_fd = np.angle(np.exp(1j * np.diff(a[:, 2]))) / DT
    np.testing.assert_allclose(w_fd, 0.5 * (a[1:, 4] + a[:-1, 4]), atol=2e-3)
    dv_fd = np.diff(a[:, 3]) / DT
    np.testing.assert_allclose(dv_fd, 0.5 * (a[1:, 5] + a[:-1, 5]), atol=2e-3)
    assert np.all(a[:, 3] > 0)


def test_lissajous_derivatives_and_mean_speed():
    traj = Lissajous(half_width=2.0, half_height=1.5, speed=0.5, heading=0.7, origin=(1, -2))
    period = 2 * math.pi / traj.angular_rate
    fd_check(traj, period)
    a = as_array(traj.sample(np.linspace(0.0, period, 20001)[:-1]))
    assert a[:, 3].mean() == pytest.approx(0.5, rel=1e-3)
    np.testing.assert_allclose(a[0, :3], [1.0, -2.0, 0.7], atol=1e-12)  # placed as asked
    assert np.ptp(a[:, 0]) > 2.0 and np.ptp(a[:, 1]) > 2.0  # a 2-D curve, not a line


def test_lane_change_geometry_and_continuity():
    traj = LaneChange(width=0.5, change_length=3.0, hold_length=2.0, speed=0.8)
    fd_check(traj, 40.0)
    t = np.array([1.0, (2.0 + 3.0 + 1.0) / 0.8, (2 * 2.0 + 2 * 3.0 + 1.0) / 0.8])
    y = as_array(traj.sample(t))[:, 1]
    np.testing.assert_allclose(y, [0.0, 0.5, 0.0], atol=1e-12)  # lane 0, lane 1, lane 0
    a = as_array(traj.sample(np.arange(0.0, 40.0, DT)))
    assert np.abs(np.diff(a[:, 4])).max() < 1e-2  # w continuous (C2 path)
    assert a[:, 3].min() == pytest.approx(0.8)  # the forward speed on the straights


def test_invalid_parameters_are_named():
    with pytest.raises(ValueError, match="width"):
        LaneChange(width=-1.0)
    with pytest.raises(ValueError, match="speed"):
        Lissajous(speed=0.0)
