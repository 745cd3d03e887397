"""The MRAC velocity loop: nominal start, adaptation helps under payload x2, beats PID there."""

import math

import numpy as np
import pytest

from agents.base import AgentContext
from agents.mrac import MRACAgent, MRACConfig
from benchmarks.episode import rollout
from benchmarks.registry import make_agent
from benchmarks.scenarios import get


def _velocity_error(agent_factory, steps=1500):
    """RMS of ||eta_c - eta|| over the second half (after the start transient), the agent."""
    scenario = get("payload-x2")  # the mass doubled, figure-eight
    env = scenario.make_env(0)
    agent = agent_factory(AgentContext.from_env(env))
    result = rollout(agent, env, 0, steps, keep_traces=True)
    eta_c = np.array([t.eta_c[0] for t in result.traces])
    eta = result.recorder.arrays()["eta"][1 : len(eta_c) + 1]
    half = len(eta_c) // 2
    return float(np.sqrt(np.mean(np.sum((eta_c - eta)[half:] ** 2, axis=1)))), agent


def test_mrac_reduces_the_velocity_error_under_payload_x2_versus_pid():
    scenario = get("payload-x2")
    pid, _ = _velocity_error(lambda ctx: make_agent("pid", ctx, scenario))
    mrac, _ = _velocity_error(lambda ctx: MRACAgent(ctx))
    assert mrac < 0.5 * pid


def test_the_adaptation_does_the_work():
    fixed = MRACConfig(gamma=0.0, sigma=0.0)
    frozen, agent0 = _velocity_error(lambda ctx: MRACAgent(ctx, fixed))
    np.testing.assert_array_equal(agent0.loop.theta[0], agent0.loop.theta0)
    adaptive, agent = _velocity_error(lambda ctx: MRACAgent(ctx))
    assert adaptive < 0.5 * frozen
    assert not np.array_equal(agent.loop.theta[0], agent.loop.theta0)


def test_episode_start_restores_the_nominal_parameters():
    _, agent = _velocity_error(lambda ctx: MRACAgent(ctx), steps=200)
    agent.reset()
    np.testing.assert_array_equal(agent.loop.theta[0], agent.loop.theta0)


@pytest.mark.parametrize(
    ("field", "value"), [("closed_loop_scale", 0.0), ("gamma", -1.0), ("sigma", math.nan)]
)
def test_bad_settings_are_refused(field, value):
    with pytest.raises(ValueError, match=field):
        MRACConfig(**{field: value})
