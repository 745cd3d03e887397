"""Randomised episodes: each family draws its own parameters; the draws are today's."""

import math

import numpy as np
import pytest

from annav_gym.envs import RandomizationConfig, TrackingEnv
from annav_gym.envs.randomization import sample_episode, sample_trajectory
from annav_gym.trajectories import (
    RANDOM_FAMILIES,
    TRAJECTORIES,
    Circle,
    FigureEight,
    Line,
    ParametricCurve,
    RandomSmooth,
    RoundedSquare,
    Sinusoid,
    register_trajectory,
)


def _u(rng, low, high):
    return float(rng.uniform(low, high))


def legacy_sample_trajectory(rng, speed):
    """Copy of the sampler before the families drew their own parameters (v0.1.0)."""
    family = int(rng.integers(6))
    heading = float(rng.uniform(-math.pi, math.pi))
    if family == 0:
        return Line(speed=speed, heading=heading)
    if family == 1:
        return Circle(radius=_u(rng, 0.6, 3.0), speed=speed, clockwise=bool(rng.integers(2)),
                      heading=heading)  # fmt: skip
    if family == 2:
        return FigureEight(size=_u(rng, 1.0, 3.0), speed=speed, heading=heading)
    if family == 3:
        return Sinusoid(amplitude=_u(rng, 0.2, 0.8), wavelength=_u(rng, 3.0, 8.0), speed=speed,
                        heading=heading)  # fmt: skip
    if family == 4:
        return RoundedSquare(side=_u(rng, 1.5, 4.0), corner_radius=_u(rng, 0.3, 0.6),
                             speed=speed, heading=heading)  # fmt: skip
    return RandomSmooth.from_rng(rng, speed=speed, heading=heading)


def test_families_draw_what_the_legacy_sampler_drew():
    kinds = set()
    for seed in range(600):
        new, old = np.random.default_rng(seed), np.random.default_rng(seed)
        a, b = sample_trajectory(new, 0.4), legacy_sample_trajectory(old, 0.4)
        assert a == b and type(a) is type(b)
        kinds.add(type(a))
        assert new.bit_generator.state == old.bit_generator.state  # same number of draws
    assert len(kinds) == 6


def test_random_episodes_are_unchanged_bitwise():
    """The whole episode draw and the reference it makes (RandomSmooth modes included)."""
    cfg = RandomizationConfig()
    t = np.arange(0, 200) * 0.02
    for seed in range(100):
        new, old = np.random.default_rng(seed), np.random.default_rng(seed)
        traj, offset, pert = sample_episode(new, cfg)
        speed = _u(old, *cfg.speed_mps)
        ref = legacy_sample_trajectory(old, speed)
        assert traj == ref
        np.testing.assert_array_equal(traj.sample(t).x, ref.sample(t).x)
        p, h = cfg.offset_position_m, cfg.offset_heading_rad
        legacy_offset = np.array([old.uniform(-p, p), old.uniform(-p, p), old.uniform(-h, h)])
        np.testing.assert_array_equal(offset, legacy_offset)
        assert pert.offsets.payload_kg == _u(old, *cfg.payload_kg)


@pytest.fixture
def registries():
    """Restore the family registries after the test."""
    saved = dict(TRAJECTORIES), dict(RANDOM_FAMILIES)
    yield
    for registry, old in zip((TRAJECTORIES, RANDOM_FAMILIES), saved, strict=True):
        registry.clear()
        registry.update(old)


class Spiral(Line):
    """A stand-in new family (a line, to keep the test cheap)."""

    @classmethod
    def random(cls, rng, speed, heading):
        return cls(speed=speed, heading=heading)


def test_a_registered_family_takes_part_in_randomisation(registries):
    register_trajectory("spiral", Spiral, randomize=True)
    assert TRAJECTORIES["spiral"] is Spiral and list(RANDOM_FAMILIES)[-1] == "spiral"
    drawn = {type(sample_trajectory(np.random.default_rng(s), 0.4)) for s in range(200)}
    assert Spiral in drawn and len(drawn) == 7
    env = TrackingEnv(randomize=True)
    kinds = set()
    for seed in range(60):
        env.reset(seed=seed)
        kinds.add(type(env.task.references[0].trajectory))
    assert Spiral in kinds


def test_a_family_registered_without_randomize_is_not_drawn(registries):
    register_trajectory("spiral", Spiral)
    assert "spiral" not in RANDOM_FAMILIES
    assert TrackingEnv(trajectory="spiral").config.make_trajectory() == Spiral()


def test_register_trajectory_validates():
    with pytest.raises(ValueError, match="taken"):
        register_trajectory("circle", Circle)
    with pytest.raises(ValueError, match="ParametricCurve"):
        register_trajectory("thing", object)  # type: ignore[arg-type]

    class NoRandom(ParametricCurve):
        pass

    with pytest.raises(ValueError, match="random"):
        register_trajectory("no_random", NoRandom, randomize=True)


def test_uniform_is_numpys_uniform_bitwise():
    from annav_gym.trajectories.base import uniform

    ours, numpys = np.random.default_rng(11), np.random.default_rng(11)
    bounds = [(0.2, 0.6), (-math.pi, math.pi), (0.0, 9.0), (-0.3, 0.3), (1e-3, 1e3), (5.0, 5.0)]
    for k in range(30_000):
        low, high = bounds[k % len(bounds)]
        assert uniform(ours, low, high) == float(numpys.uniform(low, high))
