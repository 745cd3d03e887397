"""Navigation env speed: ``annav/Navigation-v0`` (32 beams) against Pendulum-v1, same run."""

from __future__ import annotations

import statistics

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
    return [
        Measurement(
            f"{env_id} env.step ({beams} beams)",
            o,
            (min(ours_rates), max(ours_rates)),
            f"{statistics.median(ratios):.2f}x Pendulum-v1 (goal >= 0.3x)",
        ),
        Measurement("Pendulum-v1 env.step", p, (min(peer_rates), max(peer_rates)), "peer"),
    ]
