"""Suite ``v1`` (frozen): the first wave's 14 scenarios.

Changing a scenario here would change published numbers: add a new suite instead.
"""

from __future__ import annotations

import math
from typing import Any

from annav_gym.envs.config import TrackingConfig
from annav_gym.perturbations import (
    ParameterChange,
    ParameterOffsets,
    Perturbations,
    Push,
    SensorNoise,
)
from benchmarks.scenario import Q0_A, Q0_B, Scenario

JITTER = (0.1, 0.1, math.radians(10.0))
"""Start-offset jitter of the non-paper scenarios: each seed starts elsewhere [m, m, rad]."""


def _fig8(
    name: str, description: str, tags: tuple[str, ...], perturbations: Perturbations
) -> Scenario:
    """A perturbed figure-eight scenario."""
    env = TrackingConfig(trajectory="figure_eight", initial_offset_jitter=JITTER,
                         perturbations=perturbations)  # fmt: skip
    return Scenario(name, f"figure-eight with {description}", tags, env=env)


def _nominal(
    name: str, description: str, trajectory: str, seed_policy: Any = "episode"
) -> Scenario:
    # a seeded family gets seed 0 here; the episode seed replaces it (seed_policy)
    seeded = {"seed": 0} if seed_policy == "trajectory" else {}
    env = TrackingConfig(trajectory=trajectory, trajectory_kwargs=seeded,
                         initial_offset_jitter=JITTER)  # fmt: skip
    return Scenario(name, description, ("nominal",), env=env, seed_policy=seed_policy)


def _offsets(**kwargs: float) -> Perturbations:
    return Perturbations(offsets=ParameterOffsets(**kwargs))


SCENARIOS: list[Scenario] = [
    _nominal("nominal-line", "straight line at 0.4 m/s", "line"),
    _nominal("nominal-circle", "circle, radius 1 m, 0.4 m/s", "circle"),
    _nominal("nominal-figure-eight", "figure-eight (Gerono, 1.5 m), mean 0.4 m/s", "figure_eight"),
    _nominal(
        "nominal-random-spline",
        "seeded random smooth curve, varying speed (new per seed)",
        "random_smooth",
        seed_policy="trajectory",
    ),
    Scenario(
        "paper-fig6a",
        "the paper's q0 = [0.3, 0, -5 deg], K = [2.3, 0.3, 3.8], circle",
        ("paper",),
        env=TrackingConfig(trajectory="circle", initial_offset=Q0_A),
        agent_overrides={"paper_gains": (2.3, 0.3, 3.8)},
    ),
    Scenario(
        "paper-fig6b",
        "the paper's q0 = [0, 0.1, -10 deg], K = [5, 5, 0.1], circle",
        ("paper",),
        env=TrackingConfig(trajectory="circle", initial_offset=Q0_B),
        agent_overrides={"paper_gains": (5.0, 5.0, 0.1)},
    ),
    _fig8(
        "payload-50",
        "+50% payload (+4.5 kg)",
        ("perturbed", "parametric"),
        _offsets(payload_kg=4.5),
    ),
    _fig8(
        "payload-x2",
        "the mass doubled (+9 kg)",
        ("perturbed", "parametric"),
        _offsets(payload_kg=9.0),
    ),
    _fig8(
        "motor-wear",
        "worn motors: R +30%, Kt -20%",
        ("perturbed", "parametric"),
        _offsets(resistance_scale=1.3, torque_constant_scale=0.8),
    ),
    _fig8(
        "low-friction",
        "a slippery floor (mu 0.8 -> 0.24)",
        ("perturbed", "parametric"),
        _offsets(friction_scale=0.3),
    ),
    _fig8(
        "sensor-noise",
        "pose (1 cm, 0.01 rad) and encoder (0.1 rad/s) noise",
        ("perturbed", "noise"),
        Perturbations(noise=SensorNoise(0.01, 0.01, 0.1)),
    ),
    _fig8(
        "push",
        "80 N shoves (0.2 s, random direction) at 8, 16, 24 s",
        ("perturbed", "disturbance"),
        Perturbations(pushes=tuple(Push(t, 0.2, 80.0) for t in (8.0, 16.0, 24.0))),
    ),
    _fig8(
        "payload-jump",
        "the payload doubling (+9 kg) at t = 15 s",
        ("perturbed", "mid-episode"),
        Perturbations(changes=(ParameterChange(15.0, ParameterOffsets(payload_kg=9.0)),)),
    ),
    Scenario(
        "payload-jump-circle",
        "circle, radius 1 m, with the payload doubling (+9 kg) at t = 15 s (constant speed: "
        "the jump shows in the feedback share, see fb_recovery_time_s)",
        ("perturbed", "mid-episode"),
        env=TrackingConfig(
            trajectory="circle",
            initial_offset_jitter=JITTER,
            perturbations=Perturbations(
                changes=(ParameterChange(15.0, ParameterOffsets(payload_kg=9.0)),)
            ),
        ),
    ),
]
"""The scenarios of suite v1, in order."""
