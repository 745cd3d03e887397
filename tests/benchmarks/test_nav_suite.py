import gymnasium as gym
import numpy as np
import pytest

import annav_gym  # noqa: F401
from agents.base import AgentContext, BaseAgent
from benchmarks import registry, scenarios
from benchmarks.episode import rollout
from benchmarks.run.plan import Task, check_grid
from benchmarks.run.worker import run_task

NAV_AGENTS = [
    n
    for n, s in registry.AGENTS.items()
    if s.task == "navigation" and n != "nav-mpc" and (s.default or not s.needs_torch)
]


def test_suite_is_registered_and_selects_navigation_agents():
    chosen = scenarios.select(suite="nav-v1")
    assert [s.name for s in chosen][:3] == ["nav-easy", "nav-medium", "nav-hard"]
    assert all(s.task == "navigation" and s.env_id == "annav/Navigation-v0" for s in chosen)
    assert {"nav-paper", "nav-pid", "nav-dwa"} <= set(registry.default_agents("navigation"))
    assert not set(registry.default_agents()) & set(registry.default_agents("navigation"))
    with pytest.raises(ValueError, match="navigation"):
        check_grid(["paper"], chosen[:1], [0])
    with pytest.raises(ValueError, match="tracking"):
        check_grid(["nav-paper"], [scenarios.get("nominal-circle")], [0])
    with pytest.raises(ValueError, match="seed_policy"):
        scenarios.Scenario("x", "y", env=chosen[0].env, seed_policy="trajectory")


@pytest.mark.parametrize("agent", ["nav-paper", "nav-dwa"])
def test_same_seed_same_record(agent):
    scenario = scenarios.get("nav-medium")
    a = run_task(Task(agent, scenario, 3, 400))
    b = run_task(Task(agent, scenario, 3, 400))
    assert a.metrics == b.metrics and a.steps == b.steps
    assert set(a.metrics) >= {"success", "collision", "time_to_goal_s", "path_length_m", "spl",
                              "min_clearance_m", "electrical_energy_j"}  # fmt: skip
    assert all(np.isfinite(v) for v in a.metrics.values())


def test_planner_reaches_easy_goals_and_metrics_are_consistent():
    scenario = scenarios.get("nav-easy")
    for seed in (0, 1):
        rec = run_task(Task("nav-paper", scenario, seed, scenario.steps))
        m = rec.metrics
        assert m["success"] == 1.0 and m["collision"] == 0.0
        assert 0.0 < m["spl"] <= 1.0 and m["min_clearance_m"] > 0.0
        assert m["time_to_goal_s"] == pytest.approx(rec.steps * 0.02)


class _Spy(BaseAgent):
    def __init__(self, ctx):
        super().__init__(ctx)
        self.calls = []

    def on_reset(self, i, info):
        self.calls.append((i, info["map"]))

    def _act(self, obs, deterministic):
        return np.zeros((len(obs), 2))


def test_rollout_passes_the_reset_info_to_reset_aware_agents():
    env = scenarios.get("nav-easy").make_env(0)
    spy = _Spy(AgentContext.from_env(env))
    rollout(spy, env, 5, 3)
    assert len(spy.calls) == 1 and spy.calls[0][0] == 0
    assert spy.calls[0][1] == env.unwrapped.nav_map


def test_planner_with_a_map_provider_needs_no_hook_and_batches():
    from agents.nav.planner_agent import PlannerTrackerAgent
    from agents.paper import KanayamaPIDAgent

    envs = [gym.make("annav/Navigation-v0", difficulty="easy") for _ in range(2)]
    obs = np.stack([e.reset(seed=s)[0] for e, s in zip(envs, (0, 1), strict=True)])
    ctx = AgentContext.from_env(envs[0])
    agent = PlannerTrackerAgent(
        ctx, KanayamaPIDAgent, map_provider=lambda i: envs[i].unwrapped.nav_map
    )
    single = [PlannerTrackerAgent(ctx, KanayamaPIDAgent,
                                  map_provider=lambda i, e=e: e.unwrapped.nav_map)
              for e in envs]  # fmt: skip
    start = np.ones(2, dtype=bool)
    reached = np.zeros(2, dtype=bool)
    for _ in range(800):
        u, _ = agent.predict(obs, episode_start=start)
        one = np.stack(
            [a.predict(o, episode_start=start[:1])[0] for a, o in zip(single, obs, strict=True)]
        )
        np.testing.assert_allclose(u, one, atol=1e-9)
        start[:] = False
        for i, e in enumerate(envs):
            if not reached[i]:
                obs[i], _, term, _, info = e.step(u[i])
                reached[i] |= bool(info["goal_reached"])
                assert not info["collided"]
        if reached.all():
            break
    assert reached.all()


def test_planner_without_map_says_how_to_give_it():
    from agents.nav.planner_agent import PlannerTrackerAgent
    from agents.paper import KanayamaPIDAgent

    env = gym.make("annav/Navigation-v0")
    obs, _ = env.reset(seed=0)
    agent = PlannerTrackerAgent(AgentContext.from_env(env), KanayamaPIDAgent)
    with pytest.raises(ValueError, match="map_provider"):
        agent.predict(obs, episode_start=np.ones(1, dtype=bool))


@pytest.mark.parametrize("name", NAV_AGENTS)
def test_navigation_agents_build_from_a_navigation_env(name):
    spec = registry.get_spec(name)
    scenario = scenarios.get("nav-easy")
    env = scenario.make_env(0)
    agent = spec.factory(AgentContext.from_env(env), scenario)
    assert type(agent).traced is spec.traced
    obs, info = env.reset(seed=0)
    getattr(agent, "on_reset", lambda i, info: None)(0, info)
    u, _ = agent.predict(obs, episode_start=np.ones(1, dtype=bool))
    assert u.shape == (2,) and np.all(np.abs(u) <= env.unwrapped.v_max)
