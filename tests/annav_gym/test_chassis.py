"""The kernel's chassis integration is pymunk's, to the bit.

A world without walls and collision shapes integrates its chassis in the kernel
(:func:`annav_gym.physics.core.integrate_chassis`) instead of a pymunk Space. With
``collision_shapes=True`` and no walls the same robots stay in pymunk, where their shapes
never touch (one filter group): the reference for every number below.
"""

import pickle
from dataclasses import replace

import numpy as np
import pytest

from annav_gym.params import ChassisParams
from annav_gym.physics import DiffDriveWorld
from annav_gym.presets import pioneer_like

DT = 0.01


def _robots():
    p = pioneer_like()
    heavy = replace(p, chassis=replace(p.chassis, mass_kg=3.7 * p.chassis.mass_kg))
    light = replace(
        p, chassis=replace(p.chassis, mass_kg=0.4 * p.chassis.mass_kg, yaw_inertia_kgm2=0.01)
    )
    return [p, heavy, light, p, heavy, light, p]


def _bits(a):
    """The array's bytes, so that 0.0 and -0.0 differ."""
    return np.ascontiguousarray(a).view(np.int64)


def _pair():
    pymunk_world = DiffDriveWorld(_robots(), physics_dt=DT, collision_shapes=True)
    kernel_world = DiffDriveWorld(_robots(), physics_dt=DT)
    assert pymunk_world.contacts and not kernel_world.contacts
    return pymunk_world, kernel_world


def _drive(worlds, steps, seed, substeps=2):
    """Random volts (some zero, some beyond V_max), pushes that change between substeps,
    resets with velocities and a mid-run parameter change, the same in every world."""
    rng = np.random.default_rng(seed)
    n = worlds[0].n
    heavier = replace(pioneer_like(), chassis=ChassisParams(mass_kg=14.0, yaw_inertia_kgm2=0.45))
    for w in worlds:
        w.reset_many(range(n), [(0.0, 0.0, 0.0)] * n)
    for k in range(steps):
        volts = rng.uniform(-16.0, 16.0, (n, 2))
        volts[rng.random(n) < 0.2] = 0.0
        push = np.where(rng.random((n, 1)) < 0.1, rng.normal(0.0, 30.0, (n, 3)), 0.0)
        reset = np.flatnonzero(rng.random(n) < 0.03)
        poses = rng.uniform(-3.0, 3.0, (len(reset), 3))
        vels = rng.uniform(-0.5, 0.5, (len(reset), 2))
        for w in worlds:
            if len(reset):
                w.reset_many(reset, poses, vels)
            if k == steps // 2:
                w.set_params(3, heavier)
            w.push[:] = push

            def between(offset_s, w=w):
                w.push[:, 2] = -w.push[:, 2] if offset_s > 0 else w.push[:, 2]

            w.step(volts, substeps, between if k % 3 == 0 else None)
        yield k


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kernel_chassis_equal_pymunk_bitwise(seed):
    pymunk_world, kernel_world = _pair()
    for _ in _drive([pymunk_world, kernel_world], 300, seed):
        a, b = pymunk_world.chassis()[: pymunk_world.n], kernel_world.chassis()
        np.testing.assert_array_equal(_bits(a), _bits(b))
    np.testing.assert_array_equal(_bits(pymunk_world.wheel), _bits(kernel_world.wheel))
    np.testing.assert_array_equal(_bits(pymunk_world.diag), _bits(kernel_world.diag))
    np.testing.assert_array_equal(pymunk_world.kinematics(), kernel_world.kinematics())
    assert np.ptp(kernel_world.kinematics()[:, :2]) > 1.0  # (they did move)


def test_substeps_in_one_call_equal_one_call_each():
    """The kernel's own substep loop (no between-substep hook) is the Python loop's."""
    worlds = [DiffDriveWorld(_robots(), physics_dt=DT) for _ in range(2)]
    volts = np.linspace(-12.0, 12.0, 14).reshape(7, 2)
    for w, hook in zip(worlds, (None, lambda offset_s: None), strict=True):
        w.reset_many(range(7), [(0.1 * k, 0.0, 0.3 * k) for k in range(7)])
        for _ in range(50):
            w.step(volts, 4, hook)
    np.testing.assert_array_equal(_bits(worlds[0].chassis()), _bits(worlds[1].chassis()))
    np.testing.assert_array_equal(worlds[0].diag, worlds[1].diag)


def test_a_kernel_world_pickles_mid_run_and_continues_alike():
    w = DiffDriveWorld(_robots(), physics_dt=DT)
    steps = _drive([w], 40, 3)
    for _ in steps:
        pass
    clone = pickle.loads(pickle.dumps(w))
    volts = np.full((7, 2), 5.0)
    for world in (w, clone):
        for _ in range(20):
            world.step(volts, 2)
    np.testing.assert_array_equal(_bits(w.chassis()), _bits(clone.chassis()))
    np.testing.assert_array_equal(w.wheel, clone.wheel)


def test_the_mirror_space_reads_the_chassis_and_hands_edits_back():
    """Without contacts ``space`` / ``bodies`` mirror the kernel's chassis: they read the
    current state, and a pose or velocity set on a body is where the world goes on from,
    exactly as in a world whose chassis pymunk steps."""
    pymunk_world, kernel_world = _pair()
    for _ in _drive([pymunk_world, kernel_world], 30, 4):
        pass
    for w in (pymunk_world, kernel_world):
        assert len(w.space.bodies) == w.n
        body = w.bodies[2]
        np.testing.assert_array_equal(
            (body.angle, *body.position, *body.velocity, body.angular_velocity),
            w.chassis()[2],
        )
        w.bodies[2].position = (4.0, -1.0)
        w.bodies[2].velocity = (0.3, 0.1)
        w.bodies[5].angular_velocity = 0.7
        np.testing.assert_array_equal(w.chassis()[2, 1:5], (4.0, -1.0, 0.3, 0.1))
        for _ in range(40):
            w.step(np.full((7, 2), 4.0), 2)
    np.testing.assert_array_equal(
        _bits(pymunk_world.chassis()[: pymunk_world.n]), _bits(kernel_world.chassis())
    )
    assert not kernel_world.space.shapes  # (the mirror's bodies have none)
    kernel_world.reset(2, (0.0, 0.0, 0.0))  # a reset after an access wins over the mirror
    assert tuple(kernel_world.bodies[2].position) == tuple(kernel_world.chassis()[2, 1:3])
