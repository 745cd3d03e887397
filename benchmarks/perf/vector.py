"""Vector-env performance: robot-steps/s against the physics floor and SyncVectorEnv.

For each N the same run measures:

* ``TrackingVectorEnv`` (N robots in one world, batched kernels, chassis integrated in
  the kernel);
* the *physics floor*: a raw :mod:`pymunk.batch` loop over N free bodies doing only what
  any simulator of this kind must do per control step (2 substeps of bulk state read,
  bulk force write, ``space.step``), through pymunk's public batch API;
* ``SyncVectorEnv`` of N single envs (Gymnasium's default way to vectorise).

Each N twice: fixed references (``annav/Tracking-v0``, one trajectory shared by all
robots) and random ones (``annav/TrackingRandom-v0``: a new reference, start and
perturbations at every reset), both driven by random volts so that robots are lost and
reset steadily. Plus the state memory per robot, and the paper agent batched over N
robots, alone and driving the vector env. Training throughput is in
:mod:`benchmarks.perf.training`.
"""

from __future__ import annotations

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


def _random_volts(n: int, v_max: float, seed: int = 0, pool: int = 16) -> Callable[[], np.ndarray]:
    """A cycle of ``pool`` pre-drawn (n, 2) batches of uniform random volts in +/- v_max."""
    rng = np.random.default_rng(seed)
    batches = [rng.uniform(-v_max, v_max, (n, 2)) for _ in range(pool)]
    state = {"k": 0}

    def next_batch() -> np.ndarray:
        state["k"] = (state["k"] + 1) % pool
        return batches[state["k"]]

    return next_batch


def _driven(env: Any, volts: Callable[[], np.ndarray]) -> Callable[[], None]:
    def step() -> None:
        env.step(volts())

    return step


def _warmed(n: int, randomize: bool, warmup: int = 150) -> tuple[Any, Callable[[], np.ndarray]]:
    """A reset vector env stepped ``warmup`` steps with random volts (robots lost steadily)."""
    from annav_gym.vector import TrackingVectorEnv

    env = TrackingVectorEnv(num_envs=n, randomize=randomize)
    env.reset(seed=0)
    volts = _random_volts(n, env.v_max)
    for _ in range(warmup):
        env.step(volts())
    return env, volts


def memory_per_robot(randomize: bool, sizes: tuple[int, int] = (256, 2048)) -> float:
    """Bytes of Python-side state each extra robot adds (numpy arrays and objects).

    Traced with :mod:`tracemalloc` after a reset and 150 steps of random volts, as the
    difference between two sizes divided by the difference in robots (pymunk's own C
    bodies, about a hundred bytes each, are not traced).
    """
    import gc
    import tracemalloc

    _warmed(8, randomize)  # (imports and caches outside the traced difference)
    traced = []
    for n in sizes:
        gc.collect()
        tracemalloc.start()
        env, volts = _warmed(n, randomize)
        del volts  # (the measurement's actions, not the env's state)
        gc.collect()
        traced.append(tracemalloc.get_traced_memory()[0])
        tracemalloc.stop()
        env.close()
        del env
    return (traced[1] - traced[0]) / (sizes[1] - sizes[0])


def measure_vector(
    sizes: Sequence[int] = (16, 256, 1024, 4096, 16384),
    target_s: float = 0.5,
    repeats: int = 3,
    sync_max: int = 1024,
) -> list[Measurement]:
    """Robot-steps/s of the vector env with fixed and random references for each N.

    Random volts in +/- V_max (robots are lost and reset about every 100 steps), against
    the physics floor and SyncVectorEnv (N <= ``sync_max``) measured in the same run; then
    the flatness over N and the state memory per robot.
    """
    import gymnasium as gym

    import annav_gym  # noqa: F401

    rows: list[Measurement] = []
    best = {"fixed": 0.0, "random": 0.0}
    rates: dict[tuple[str, int], float] = {}
    for n in sizes:
        fixed_env, fixed_volts = _warmed(n, randomize=False)
        ours, ours_spread = rate(_driven(fixed_env, fixed_volts), n, target_s, repeats)
        random_env, random_volts = _warmed(n, randomize=True)
        rnd, rnd_spread = rate(_driven(random_env, random_volts), n, target_s, repeats)
        floor, floor_spread = rate(
            _raw_floor(n, fixed_env.core.n_substeps, fixed_env.core.world.physics_dt),
            n,
            target_s,
            repeats,
        )
        rates[("fixed", n)], rates[("random", n)] = ours, rnd
        best["fixed"], best["random"] = max(best["fixed"], ours), max(best["random"], rnd)
        note = f"robot-steps/s; {ours / floor:.2f}x the physics floor"
        rows.append(Measurement(f"TrackingVectorEnv fixed ref N={n}", ours, ours_spread, note))
        rows.append(Measurement(f"TrackingVectorEnv random ref N={n}", rnd, rnd_spread,
                                f"{rnd / ours:.2f}x fixed"))  # fmt: skip
        rows.append(Measurement(f"raw pymunk.batch floor N={n}", floor, floor_spread, "peer"))
        if n <= sync_max:
            sync = gym.make_vec("annav/Tracking-v0", num_envs=n, vectorization_mode="sync")
            sync.reset(seed=0)
            sync_rate, sync_spread = rate(_driven(sync, fixed_volts), n, target_s, repeats)
            note = f"vector env (fixed) is {ours / sync_rate:.1f}x faster"
            rows.append(Measurement(f"SyncVectorEnv N={n}", sync_rate, sync_spread, note))
            sync.close()
        fixed_env.close()
        random_env.close()
    for kind in ("fixed", "random"):
        low = min(rates[(kind, n)] for n in sizes)
        rows.append(Measurement(f"{kind} ref: slowest N / fastest N", low, (low, best[kind]),
                                f"{low / best[kind]:.2f} (flat = 1)"))  # fmt: skip
        per_robot = memory_per_robot(randomize=kind == "random")
        rows.append(Measurement(f"{kind} ref: state bytes per robot", per_robot,
                                (per_robot, per_robot), "tracemalloc, not a rate"))  # fmt: skip
    return rows


def measure_agent_batched(
    sizes: Sequence[int] = (16, 1024, 4096), target_s: float = 0.5, repeats: int = 3
) -> list[Measurement]:
    """Robot-steps/s of the paper agent batched over N robots, alone and driving the env.

    The agent alone (online learning included) on one batch of observations, and the
    closed loop ``agent.predict`` + ``env.step`` on ``annav/TrackingRandom-v0``'s vector
    env (random references and perturbations, robots rarely lost).
    """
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

        alone, spread = rate(act, n, target_s, repeats)
        rows.append(Measurement(f"KanayamaPIDNeuralAgent batched N={n}", alone, spread,
                                "robot-steps/s, agent alone"))  # fmt: skip
        state = {"obs": obs}

        def loop(agent: Any = agent, venv: Any = venv, state: dict = state) -> None:
            action, _ = agent.predict(state["obs"])
            state["obs"] = venv.step(action)[0]

        closed, spread = rate(loop, n, target_s, repeats)
        rows.append(Measurement(f"paper agent + TrackingRandom vector env N={n}", closed,
                                spread, "robot-steps/s, closed loop"))  # fmt: skip
        venv.close()
    return rows
