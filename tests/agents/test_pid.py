import numpy as np
import pytest

from agents.pid import LoopGains, PIDGains, VelocityPID
from annav_gym.presets import pioneer_like

DT = 0.02


def test_gains_follow_the_imc_rule_from_the_nominal_model():
    robot = pioneer_like()
    g = PIDGains.from_robot(robot, DT)
    tau = robot.mechanical_time_constant_s
    assert g.v.ti_s == pytest.approx(tau + DT / 4)  # Ti = tau + theta/2, theta = dt/2
    # Kp * K = (2 tau + theta) / (2 lambda + theta) = 1 for lambda = tau
    k_v = robot.steady_state_speed(6.0) / 6.0  # linear gain, ignoring friction offset
    assert g.v.kp * k_v == pytest.approx(1.0, rel=0.05)
    assert 0 < g.v.td_s < g.v.ti_s and 0 < g.v.tf_s
    faster = PIDGains.from_robot(robot, DT, closed_loop_scale=0.5)
    assert faster.v.kp > g.v.kp and faster.w.kp > g.w.kp
    with pytest.raises(ValueError, match="closed_loop_scale"):
        PIDGains.from_robot(robot, DT, closed_loop_scale=0.0)
    with pytest.raises(ValueError, match="LoopGains.kp"):
        LoopGains(kp=-1.0, ti_s=1.0)


def make_pid(n=1):
    return VelocityPID(PIDGains.from_robot(pioneer_like(), DT), n, DT, 12.0)


def test_anti_windup_keeps_the_integrator_bounded_under_long_saturation():
    pid = make_pid()
    eta_c, eta = np.array([[5.0, 0.0]]), np.zeros((1, 2))  # unreachable: saturates forever
    for _ in range(5000):
        u_fb, u, sat = pid(eta_c, eta)
    assert sat[0] and np.all(u == 12.0)
    bound = 12.0 + pid.kp[0] * 5.0  # what back-calculation settles to, at most
    assert np.all(np.abs(pid.integral) <= bound)
    # ... and it recovers at once when the error reverses
    u_fb, u, sat = pid(np.array([[0.0, 0.0]]), np.array([[0.5, 0.0]]))
    assert u[0, 0] < 12.0


def test_integrator_winds_up_without_saturation_only():
    pid = make_pid()
    for _ in range(10):
        pid(np.array([[0.1, 0.0]]), np.zeros((1, 2)))
    assert pid.integral[0, 0] > 0 and pid.integral[0, 1] == 0


def test_derivative_acts_on_the_measurement_only():
    pid = make_pid()
    pid(np.zeros((1, 2)), np.zeros((1, 2)))
    pid(np.array([[0.5, 1.0]]), np.zeros((1, 2)))  # set-point step
    assert np.all(pid.deriv == 0.0)
    pid(np.array([[0.5, 1.0]]), np.array([[0.1, 0.0]]))  # measurement moves
    assert pid.deriv[0, 0] < 0.0


def test_mixing_and_reset():
    pid = make_pid(2)
    u_fb, _, _ = pid(np.array([[0.2, 0.0], [0.0, 0.5]]), np.zeros((2, 2)))
    assert u_fb[0, 0] == pytest.approx(u_fb[0, 1])  # pure linear error: equal wheels
    assert u_fb[1, 0] == pytest.approx(-u_fb[1, 1])  # pure angular error: opposite wheels
    pid.reset(np.array([True, False]))
    assert np.all(pid.integral[0] == 0) and np.any(pid.integral[1] != 0)
