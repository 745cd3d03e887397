"""Navigation env speed: ``annav/Navigation-v0`` (32 beams) against Pendulum-v1, same run."""

from __future__ import annotations

import statistics
from typing import Any

import gymnasium as gym

from benchmarks.perf.timing import Measurement, env_stepper, rate


def measure_nav(target_s: float = 0.4, repeats: int = 5, seed: int = 0) -> list[Measurement]:
    """Env steps/s of annav/Navigation-v0 (default: 32 beams, medium maps) and Pendulum-v1.

    Both are stepped with pre-drawn random actions and reset when an episode ends (map
    generation included), interleaved so that both see the same machine load.
    """
    import annav_gym  # noqa: F401  (registers the ids)

    env_id = "annav/Navigation-v0"
    ours, peer = env_stepper(env_id, seed), env_stepper("Pendulum-v1", seed)
    ours_rates, peer_rates = [], []
    for _ in range(repeats):
        ours_rates.append(rate(ours, target_s=target_s, repeats=1)[0])
        peer_rates.append(rate(peer, target_s=target_s, repeats=1)[0])
    o, p = statistics.median(ours_rates), statistics.median(peer_rates)
    beams = gym.make(env_id).unwrapped.config.n_beams  # type: ignore[attr-defined]
    ratios = [a / b for a, b in zip(ours_rates, peer_rates, strict=True)]
    vector = measure_nav_vector()
    vec_note = f"{vector.steps_per_s / p:.2f}x Pendulum-v1 (robot-steps)"
    return [
        *measure_ray_casters(),
        Measurement(vector.name, vector.steps_per_s, vector.spread, vec_note),
        Measurement(
            f"{env_id} env.step ({beams} beams)",
            o,
            (min(ours_rates), max(ours_rates)),
            f"{statistics.median(ratios):.2f}x Pendulum-v1 (goal >= 0.3x)",
        ),
        Measurement("Pendulum-v1 env.step", p, (min(peer_rates), max(peer_rates)), "peer"),
    ]


def measure_ray_casters(
    target_s: float = 0.3, repeats: int = 3, seed: int = 1
) -> list[Measurement]:
    """The range sensor two ways on one medium map: the numba kernel and pymunk queries.

    The kernel row is the whole observation (32 beams, clearance, reward terms); the pymunk
    row casts the same 32 beams with ``Space.segment_query_first`` (the same ranges to
    1e-9 but where a beam grazes a wall's end cap: pymunk then reports the flat face).
    """
    import math

    import numpy as np
    import pymunk

    import annav_gym  # noqa: F401

    env: Any = gym.make("annav/Navigation-v0").unwrapped
    _, info = env.reset(seed=seed)
    core, (x, y, th) = env.core, info["pose"]
    reach, no_robots = env.config.beam_range_m, pymunk.ShapeFilter(group=1)

    def pymunk_beams() -> list[float]:
        out = []
        for a in env.beam_angles:
            end = (x + reach * math.cos(th + a), y + reach * math.sin(th + a))
            hit = core.world.space.segment_query_first((x, y), end, 0.0, no_robots)
            out.append(reach if hit is None else hit.alpha * reach)
        return out

    if not np.allclose(pymunk_beams(), info["ranges_m"], atol=0.02):
        raise RuntimeError("pymunk and the kernel disagree on the ranges")
    kernel, k_spread = rate(core.observe, target_s=target_s, repeats=repeats)
    queries, q_spread = rate(pymunk_beams, target_s=target_s, repeats=repeats)  # type: ignore[arg-type]
    return [
        Measurement("nav observe: numba kernel, 32 beams", kernel, k_spread,
                    f"{kernel / queries:.0f}x the pymunk queries"),
        Measurement("32 beams by pymunk segment_query_first", queries, q_spread, "peer"),
    ]  # fmt: skip


def measure_nav_vector(
    num_envs: int = 64, target_s: float = 0.4, repeats: int = 3, seed: int = 0
) -> Measurement:
    """Robot-steps/s of the native vector env (``num_envs`` robots, each on its own map)."""
    import numpy as np

    import annav_gym  # noqa: F401

    venv: Any = gym.make_vec("annav/Navigation-v0", num_envs=num_envs,
                             vectorization_mode="vector_entry_point")  # fmt: skip
    venv.reset(seed=seed)
    actions = np.random.default_rng(seed).uniform(-12.0, 12.0, (64, num_envs, 2))
    state = {"k": 0}

    def step() -> None:
        state["k"] = (state["k"] + 1) % len(actions)
        venv.step(actions[state["k"]])

    steps, spread = rate(step, units=num_envs, target_s=target_s, repeats=repeats)
    return Measurement(f"NavigationVectorEnv, {num_envs} robots", steps, spread)
