"""The one rollout: rewards sum to the return, agents' own figures reach the metrics."""

import gymnasium as gym
import numpy as np

import annav_gym  # noqa: F401
from agents.base import AgentContext, BaseAgent
from annav_gym.vector import TrackingVectorEnv
from benchmarks.episode import BatchDriver, rollout, rollout_batch


class Counting(BaseAgent):
    """5 V ahead; counts its steps per episode, as an optimiser counts failures."""

    def _allocate(self, n):
        self.count = np.zeros(n)

    def _episode_start(self, mask):
        self.count[mask] = 0

    def _act(self, obs, deterministic):
        self.count += 1
        return np.full((len(obs), 2), 5.0)

    def episode_metrics(self, i=0):
        return {"solver_failures": float(self.count[i])}


def test_rollout_sums_rewards_and_reports_the_agents_figures():
    env = gym.make("annav/Tracking-v0", max_episode_steps=40)
    agent = Counting(AgentContext.from_env(env))
    result = rollout(agent, env, 0, 100)
    m = result.metrics()
    assert result.steps == 40 and m["solver_failures"] == 40.0
    env.reset(seed=0)
    rewards = [env.step([5.0, 5.0])[1] for _ in range(40)]
    assert m["episode_return"] == sum(rewards)  # summed in step order


def test_the_batched_twin_reports_the_same_per_robot():
    venv = TrackingVectorEnv(3, max_episode_steps=30)
    ctx = AgentContext.from_env(venv)
    driver = BatchDriver(lambda: Counting(ctx), 3, batch_exact=False, traced=False)
    results = rollout_batch(driver, venv, [0, 1, 2], 30)
    env = gym.make("annav/Tracking-v0", max_episode_steps=30)
    single = rollout(Counting(AgentContext.from_env(env)), env, 1, 30).metrics()
    assert results[1].metrics() == single
    assert [r.metrics()["solver_failures"] for r in results] == [30.0] * 3
