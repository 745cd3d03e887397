"""The MPC: its nominal model, the reference it rebuilds, closed loop and the fallback."""

import math

import gymnasium as gym
import numpy as np
import pytest

import annav_gym  # noqa: F401
from agents.base import AgentContext
from agents.mpc import MPCAgent, MPCConfig
from agents.mpc_model import ModeModel
from agents.pid import PIDGains
from agents.preview import reference_horizon
from annav_gym.envs.config import TrackingConfig
from annav_gym.presets import pioneer_like
from benchmarks.episode import rollout
from benchmarks.scenarios import Q0_A


def test_mode_model_is_the_pid_design_model():
    robot = pioneer_like()
    model = ModeModel.from_robot(robot)
    gains = PIDGains.from_robot(robot, 0.02)
    # IMC: Ti = tau + theta / 2 with theta = dt / 2
    assert gains.v.ti_s == pytest.approx(model.tau_v + 0.005)
    assert gains.w.ti_s == pytest.approx(model.tau_w + 0.005)
    assert model.tau_v == pytest.approx(robot.mechanical_time_constant_s)


@pytest.mark.parametrize("volts", [3.0, 6.0, 12.0])
def test_steady_voltages_invert_the_robot_steady_state(volts):
    robot = pioneer_like()
    v = robot.steady_state_speed(volts)
    u = ModeModel.from_robot(robot).steady_voltages(np.array(v), np.array(0.0))
    # tanh(omega / 1 rad/s) instead of sign(omega): < 0.1 % at these speeds
    np.testing.assert_allclose(u, [volts, volts], rtol=1e-3)


def test_reference_horizon_on_an_arc_matches_the_closed_form():
    v, w = 0.4, 0.4  # circle of radius 1 m; the reference starts at the robot, heading +x
    times = 0.05 * np.arange(1, 21)
    ref = reference_horizon(np.zeros(3), np.array([v, w]), np.zeros(2), np.zeros((0, 2)),
                            times, 0.2)  # fmt: skip
    th = w * times
    np.testing.assert_allclose(ref[:, 2], th, atol=1e-12)
    np.testing.assert_allclose(ref[:, 0], np.sin(th) / w * v, atol=1e-4)
    np.testing.assert_allclose(ref[:, 1], (1 - np.cos(th)) / w * v, atol=1e-4)
    np.testing.assert_allclose(ref[:, 3:], np.tile([v, w], (20, 1)))


def test_reference_horizon_passes_through_the_preview_points():
    times = 0.05 * np.arange(1, 21)
    preview = np.array([[0.1, 0.02], [0.2, 0.05], [0.3, 0.1], [0.4, 0.12], [0.5, 0.2]])
    ref = reference_horizon(np.array([0.0, 0.0, 0.0]), np.array([0.5, 0.0]), np.zeros(2),
                            preview, times, 0.2)  # fmt: skip
    np.testing.assert_allclose(ref[3::4, :2], preview, atol=1e-12)  # knots at 0.2, 0.4...


def _env(trajectory, steps):
    config = TrackingConfig(trajectory=trajectory, initial_offset=Q0_A)
    return gym.make("annav/Tracking-v0", config=config, max_episode_steps=steps)


@pytest.mark.parametrize("trajectory", ["line", "circle"])
def test_mpc_drives_the_fig6a_offset_below_one_centimetre(trajectory):
    env = _env(trajectory, 300)
    agent = MPCAgent(AgentContext.from_env(env))
    err = rollout(agent, env, 0, 300).series()["pos_err_m"]
    assert err[0] > 0.25
    assert err[-50:].max() < 0.01  # the last second
    assert agent.solver_failures.tolist() == [0]
    assert len(agent.solve_times_s) == 300


def test_a_failing_solver_falls_back_safely_and_is_counted():
    env = _env("circle", 60)
    agent = MPCAgent(AgentContext.from_env(env))
    obs, _ = env.reset(seed=0)
    u, _ = agent.predict(obs, episode_start=np.array([True]))
    plan = agent.plan_u[0].copy()

    class Failing:  # the solver reports no success from now on
        def __init__(self, solver):
            self.solver = solver

        def __call__(self, **kwargs):
            return self.solver(**kwargs)

        def stats(self):
            return {"success": False}

    object.__setattr__(
        agent, "nlp", type(agent.nlp)(**{**agent.nlp.__dict__, "solver": Failing(agent.nlp.solver)})
    )
    start = np.array([False])
    obs, *_ = env.step(u)
    u1, _ = agent.predict(obs, episode_start=start)
    np.testing.assert_array_equal(u1, np.clip(plan[:, 0], -12, 12))  # 0.02 s later: 1st input
    assert agent.solver_failures.tolist() == [1]
    for _ in range(60):
        obs, *_ = env.step(u1)
        u1, _ = agent.predict(obs, episode_start=start)
        assert np.isfinite(u1).all() and np.abs(u1).max() <= 12.0
    assert agent.solver_failures.tolist() == [61]  # the plan ran out: Kanayama + model
    agent.predict(obs, episode_start=np.array([True]))
    assert agent.solver_failures.tolist() == [1]  # a new episode counts afresh


@pytest.mark.parametrize(
    ("field", "value"),
    [("horizon", 1), ("step_s", 0.0), ("q_pos", -1.0), ("r_rate", math.nan),
     ("speed_margin", 0.0), ("solver", "osqp"), ("max_iter", 0)],
)  # fmt: skip
def test_bad_settings_are_refused(field, value):
    with pytest.raises(ValueError, match=field):
        MPCConfig(**{field: value})
