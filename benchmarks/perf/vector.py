"""Vector-env performance: robot-steps/s against the physics floor and SyncVectorEnv.

For each N the same run measures:

* ``TrackingVectorEnv`` (N robots in one pymunk Space, batched kernels);
* the *physics floor*: a raw :mod:`pymunk.batch` loop over N free bodies doing only what
  any simulator of this kind must do per control step (2 substeps of bulk state read,
  bulk force write, ``space.step``), through pymunk's public batch API;
* ``SyncVectorEnv`` of N single envs (Gymnasium's default way to vectorise).

Plus the paper agent batched over N robots and SB3 PPO training through the SB3 adapter.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from benchmarks.perf.timing import Measurement, rate


def _stepper(env: Any, actions: np.ndarray) -> Callable[[], None]:
    def step() -> None:
        env.step(actions)

    return step


def _raw_floor(n: int, substeps: int, dt: float) -> Callable[[], None]:
    import pymunk
    import pymunk.batch as pb

    space = pymunk.Space()
    for i in range(n):
        body = pymunk.Body(9.0, 0.25)
        body.position = (2.0 * i, 0.0)
        space.add(body)
    get = (
        pb.BodyFields.ANGLE
        | pb.BodyFields.POSITION
        | pb.BodyFields.VELOCITY
        | pb.BodyFields.ANGULAR_VELOCITY
    )
    put = pb.BodyFields.FORCE | pb.BodyFields.TORQUE
    state, forces = pb.Buffer(), pb.Buffer()
    force_mem = np.full((n + 1) * 3, 0.1)
    forces.set_float_buf(force_mem)

    def step() -> None:
        for _ in range(substeps):
            state.clear()
            pb.get_space_bodies(space, get, state)
            np.frombuffer(state.float_buf())
            pb.set_space_bodies(space, put, forces)
            space.step(dt)

    return step


def measure_vector(
    sizes: Sequence[int] = (1, 16, 256, 1024),
    target_s: float = 0.5,
    repeats: int = 3,
    sync_max: int = 1024,
) -> list[Measurement]:
    """Robot-steps/s of the vector env, the physics floor and SyncVectorEnv for each N."""
    import gymnasium as gym

    import annav_gym  # noqa: F401
    from annav_gym.vector import TrackingVectorEnv

    rows: list[Measurement] = []
    for n in sizes:
        venv = TrackingVectorEnv(num_envs=n)
        venv.reset(seed=0)
        actions = np.random.default_rng(0).uniform(0.0, 8.0, (n, 2))
        ours, ours_spread = rate(_stepper(venv, actions), n, target_s, repeats)
        floor, floor_spread = rate(
            _raw_floor(n, venv.core.n_substeps, venv.core.world.physics_dt), n, target_s, repeats
        )
        rows.append(
            Measurement(
                f"TrackingVectorEnv N={n} (robot-steps)",
                ours,
                ours_spread,
                f"{ours / floor:.2f}x the physics floor",
            )
        )
        rows.append(Measurement(f"raw pymunk.batch floor N={n}", floor, floor_spread, "peer"))
        if n <= sync_max:
            sync = gym.make_vec("annav/Tracking-v0", num_envs=n, vectorization_mode="sync")
            sync.reset(seed=0)
            sync_rate, sync_spread = rate(_stepper(sync, actions), n, target_s, repeats)
            rows.append(
                Measurement(
                    f"SyncVectorEnv N={n}",
                    sync_rate,
                    sync_spread,
                    f"vector env is {ours / sync_rate:.1f}x faster",
                )
            )
            sync.close()
    return rows


def measure_agent_batched(
    sizes: Sequence[int] = (1, 1024), target_s: float = 0.5, repeats: int = 3
) -> list[Measurement]:
    """Robot-steps/s of the paper agent (online learning included) batched over N robots."""
    from agents.base import AgentContext
    from agents.paper import KanayamaPIDNeuralAgent
    from annav_gym.vector import TrackingVectorEnv

    rows = []
    for n in sizes:
        venv = TrackingVectorEnv(num_envs=n, randomize=True)
        obs, _ = venv.reset(seed=0)
        agent = KanayamaPIDNeuralAgent(AgentContext.from_env(venv))

        def act(agent: Any = agent, obs: np.ndarray = obs) -> None:
            agent.predict(obs)

        steps_per_s, spread = rate(act, n, target_s, repeats)
        rows.append(
            Measurement(
                f"KanayamaPIDNeuralAgent batched N={n}", steps_per_s, spread, "robot-steps/s"
            )
        )
    return rows


def measure_ppo(n_envs: int = 16, steps: int = 32768) -> list[Measurement]:
    """SB3 PPO training throughput (env steps/s, updates included) through the adapter."""
    from stable_baselines3 import PPO

    from annav_gym.vector.sb3 import SB3TrackingVecEnv

    venv = SB3TrackingVecEnv(num_envs=n_envs, randomize=True)
    venv.seed(0)
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=1024,
        batch_size=1024,
        n_epochs=4,
        seed=0,
        device="cpu",
        verbose=0,
    )
    t0 = time.perf_counter()
    model.learn(steps)
    speed = steps / (time.perf_counter() - t0)
    return [
        Measurement(
            f"SB3 PPO learn via SB3TrackingVecEnv, {n_envs} robots",
            speed,
            (speed, speed),
            "env steps/s incl. gradient updates",
        )
    ]
