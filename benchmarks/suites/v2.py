"""Suite ``v2`` (frozen): a ``tune`` split and a ``test`` split.

``tune`` (tag ``tune``) stays inside what ``annav/TrackingRandom-v0`` trains on
(:class:`annav_gym.envs.RandomizationConfig`: the six training families, 0.2-0.6 m/s,
payload 0-9 kg, R x0.9-1.3, Kt x0.75-1.05, friction x0.5-1.2, pushes of 10-40 N, the
training noise level). RL model selection and every gain tuning use these, and only these.

``test`` (tag ``test``) is what no agent sees while it is built: the held-out families of
:mod:`annav_gym.trajectories.held_out` (Lissajous, lane change), speeds up to 1 m/s (the
training speeds end at 0.6), and perturbations beyond the training ranges (payload x2.5
with worn motors, a floor at 0.35 of the friction, 60 N shoves, a payload jump, a two-step
actuation delay). The headline tables use this split.
"""

from __future__ import annotations

import math

from annav_gym.envs.config import TrackingConfig
from annav_gym.perturbations import (
    ParameterChange,
    ParameterOffsets,
    Perturbations,
    Push,
    SensorNoise,
)
from benchmarks.scenario import Q0_A, Scenario

JITTER = (0.1, 0.1, math.radians(10.0))
"""Start-offset jitter of every v2 scenario: each seed starts elsewhere [m, m, rad]."""


def _s(name: str, description: str, split: str, trajectory: str, kwargs: dict[str, float],
       tags: tuple[str, ...] = (), **env: object) -> Scenario:  # fmt: skip
    seeded = trajectory == "random_smooth"
    cfg = TrackingConfig(trajectory=trajectory, initial_offset_jitter=JITTER,
                         trajectory_kwargs={**kwargs, **({"seed": 0} if seeded else {})},
                         **env)  # type: ignore[arg-type]  # fmt: skip
    return Scenario(name, description, (split, *tags), env=cfg,
                    seed_policy="trajectory" if seeded else "episode")  # fmt: skip


def _p(**offsets: float) -> Perturbations:
    return Perturbations(offsets=ParameterOffsets(**offsets))


SCENARIOS: list[Scenario] = [
    # ---------------------------------------------------------------- tune
    _s("tune-figure-eight", "figure-eight 2 m, mean 0.45 m/s", "tune", "figure_eight",
       {"size": 2.0, "speed": 0.45}, ("nominal",)),
    _s("tune-circle", "circle, radius 1.5 m, 0.5 m/s", "tune", "circle",
       {"radius": 1.5, "speed": 0.5}, ("nominal",)),
    _s("tune-sinusoid", "sinusoid, amplitude 0.5 m, wavelength 5 m, 0.4 m/s", "tune",
       "sinusoid", {"amplitude": 0.5, "wavelength": 5.0, "speed": 0.4}, ("nominal",)),
    _s("tune-rounded-square", "rounded square, side 2.5 m, corners 0.45 m, 0.35 m/s", "tune",
       "rounded_square", {"side": 2.5, "corner_radius": 0.45, "speed": 0.35}, ("nominal",)),
    _s("tune-random-spline", "seeded random smooth curve at 0.4 m/s (new per seed)", "tune",
       "random_smooth", {"speed": 0.4}, ("nominal",)),
    _s("tune-payload-wear", "figure-eight with +6 kg, R x1.15, Kt x0.9", "tune",
       "figure_eight", {"size": 2.0, "speed": 0.45}, ("perturbed", "parametric"),
       perturbations=_p(payload_kg=6.0, resistance_scale=1.15, torque_constant_scale=0.9)),
    _s("tune-low-friction", "circle on a floor at 0.6 of the friction", "tune", "circle",
       {"radius": 1.5, "speed": 0.5}, ("perturbed", "parametric"),
       perturbations=_p(friction_scale=0.6)),
    _s("tune-push-noise", "figure-eight, sensor noise and a 30 N shove at 10 s", "tune",
       "figure_eight", {"size": 2.0, "speed": 0.45}, ("perturbed", "noise", "disturbance"),
       perturbations=Perturbations(noise=SensorNoise(0.01, 0.01, 0.1),
                                   pushes=(Push(10.0, 0.2, 30.0),))),
    # ---------------------------------------------------------------- test
    _s("test-lissajous", "held-out family: 3:2 Lissajous 4 x 3 m, mean 0.5 m/s", "test",
       "lissajous", {"half_width": 2.0, "half_height": 1.5, "speed": 0.5}, ("nominal",)),
    _s("test-lane-change", "held-out family: 0.5 m lane changes at 0.8 m/s", "test",
       "lane_change", {"width": 0.5, "change_length": 3.0, "hold_length": 2.0, "speed": 0.8},
       ("nominal",)),
    _s("test-lissajous-fast", "Lissajous 5 x 4 m at mean 0.7 m/s (peaks 1.05 m/s)", "test",
       "lissajous", {"half_width": 2.5, "half_height": 2.0, "speed": 0.7}, ("fast",)),
    _s("test-lane-change-fast", "0.6 m lane changes at 1.0 m/s", "test", "lane_change",
       {"width": 0.6, "change_length": 4.0, "hold_length": 2.0, "speed": 1.0}, ("fast",)),
    _s("test-figure-eight-fast", "figure-eight 2.5 m at mean 0.75 m/s (peaks 1.09 m/s)", "test",
       "figure_eight", {"size": 2.5, "speed": 0.75}, ("fast",)),
    _s("test-circle-fast", "circle, radius 2.5 m, 1.0 m/s", "test", "circle",
       {"radius": 2.5, "speed": 1.0}, ("fast",)),
    _s("test-heavy-worn", "figure-eight with +13.5 kg (x2.5), R x1.45, Kt x0.65", "test",
       "figure_eight", {"size": 2.0, "speed": 0.45}, ("perturbed", "parametric"),
       perturbations=_p(payload_kg=13.5, resistance_scale=1.45, torque_constant_scale=0.65)),
    _s("test-ice-noise", "lane changes at 0.6 m/s on 0.35 of the friction, 1.5 cm noise",
       "test", "lane_change", {"width": 0.5, "change_length": 3.0, "speed": 0.6},
       ("perturbed", "parametric", "noise"),
       perturbations=Perturbations(offsets=ParameterOffsets(friction_scale=0.35),
                                   noise=SensorNoise(0.015, 0.015, 0.15))),
    _s("test-shove-jump", "Lissajous, 60 N shove at 8 s, payload +9 kg at 18 s", "test",
       "lissajous", {"half_width": 2.0, "half_height": 1.5, "speed": 0.5},
       ("perturbed", "disturbance", "mid-episode"),
       perturbations=Perturbations(
           pushes=(Push(8.0, 0.2, 60.0),),
           changes=(ParameterChange(18.0, ParameterOffsets(payload_kg=9.0)),))),
    _s("test-delay", "figure-eight with a 2-step (40 ms) actuation delay", "test",
       "figure_eight", {"size": 2.0, "speed": 0.45}, ("perturbed", "delay"),
       perturbations=Perturbations(actuation_delay_steps=2)),
]  # fmt: skip
"""The scenarios of suite v2, in order (tune first, then test)."""

# the paper's fig. 6a start on a held-out curve, with the paper's gains for its agent
SCENARIOS.append(
    Scenario(
        "test-fig6a-lissajous",
        "the paper's fig. 6a start and gains K = [2.3, 0.3, 3.8] on the Lissajous curve",
        ("test", "paper"),
        env=TrackingConfig(
            trajectory="lissajous",
            initial_offset=Q0_A,
            trajectory_kwargs={"half_width": 2.0, "half_height": 1.5, "speed": 0.5},
        ),  # fmt: skip
        agent_overrides={"paper_gains": (2.3, 0.3, 3.8)},
    )
)
