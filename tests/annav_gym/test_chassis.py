"""The kernel's chassis integration is pymunk's, to the bit.

A world without walls and collision shapes integrates its chassis in the kernel
(:func:`annav_gym.physics.core.integrate_chassis`) instead of a pymunk Space. With
``collision_shapes=True`` and no walls the same robots stay in pymunk, where their shapes
never touch (one filter group): the reference for every number below.

The equality to the bit needs pymunk's C code to round as the kernel does: on x86-64 its
wheels use no fused multiply-adds. Elsewhere (aarch64 compilers fuse them by default) the
comparisons with pymunk are skipped, not loosened.
"""

import pickle
import platform
from dataclasses import replace

import numpy as np
import pytest

from annav_gym.params import ChassisParams
from annav_gym.physics import DiffDriveWorld
from annav_gym.presets import pioneer_like

DT = 0.01
AGAINST_PYMUNK = pytest.mark.skipif(
    platform.machine().lower() not in {"x86_64", "amd64"},
    reason="bitwise equality with pymunk is established on x86-64 only (FMA contraction)",
)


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


@AGAINST_PYMUNK
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kernel_chassis_equal_pymunk_bitwise(seed):
    pymunk_world, kernel_world = _pair()
    for _ in _drive([pymunk_world, kernel_world], 300, seed):
        a, b = pymunk_world.chassis(), kernel_world.chassis()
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
    list(_drive([w], 40, 3))
    clone = pickle.loads(pickle.dumps(w))
    volts = np.full((7, 2), 5.0)
    for world in (w, clone):
        for _ in range(20):
            world.step(volts, 2)
    np.testing.assert_array_equal(_bits(w.chassis()), _bits(clone.chassis()))
    np.testing.assert_array_equal(w.wheel, clone.wheel)


@AGAINST_PYMUNK
def test_asking_for_the_space_hands_the_chassis_to_pymunk_with_the_same_numbers():
    """Without contacts the first ``space`` / ``bodies`` access hands the chassis to
    pymunk: the bodies are live from then on (kept references too), and the numbers stay
    those of a world that pymunk stepped from the start, also when the access happens in
    a between-substeps hook."""
    pymunk_world, kernel_world = _pair()
    list(_drive([pymunk_world, kernel_world], 30, 4))
    assert not kernel_world.space.shapes  # (the handed-over bodies have no shapes)
    for w in (pymunk_world, kernel_world):
        body = w.bodies[2]  # kept, edited only after steps
        np.testing.assert_array_equal(
            (body.angle, *body.position, *body.velocity, body.angular_velocity),
            w.chassis()[2],
        )
        for _ in range(10):
            w.step(np.full((7, 2), 4.0), 2)
        body.position, body.velocity = (4.0, -1.0), (0.3, 0.1)
        w.bodies[5].angular_velocity = 0.7
        np.testing.assert_array_equal(w.chassis()[2, 1:5], (4.0, -1.0, 0.3, 0.1))
        for _ in range(40):
            w.step(np.full((7, 2), 4.0), 2)
    np.testing.assert_array_equal(_bits(pymunk_world.chassis()), _bits(kernel_world.chassis()))
    np.testing.assert_array_equal(_bits(pymunk_world.wheel), _bits(kernel_world.wheel))

    hooked, plain = (
        DiffDriveWorld(_robots(), physics_dt=DT),
        DiffDriveWorld(_robots(), physics_dt=DT),
    )
    for w in (hooked, plain):
        w.reset_many(range(7), [(0.0, 0.0, 0.5)] * 7)
    seen = []
    hooked.step(np.full((7, 2), 6.0), 4, lambda offset_s: seen.append(hooked.bodies[0].angle))
    plain.step(np.full((7, 2), 6.0), 4)
    assert len(seen) == 3 and hooked.contacts is False
    np.testing.assert_array_equal(_bits(hooked.chassis()), _bits(plain.chassis()))


@AGAINST_PYMUNK
def test_a_reset_position_reads_as_pymunk_reports_it():
    """pymunk reads a position back through the body's transform, never as -0.0."""
    p = pioneer_like()
    centred = replace(p, chassis=replace(p.chassis, com_offset_m=0.0))
    worlds = [DiffDriveWorld(centred, physics_dt=DT, collision_shapes=True),
              DiffDriveWorld(centred, physics_dt=DT)]  # fmt: skip
    for pose in [(-0.0, 0.0, 2.5), (0.0, -0.0, -2.0), (-0.0, -0.0, 0.0), (-0.0, 0.0, 3.14)]:
        rows = []
        for w in worlds:
            w.reset(0, pose)
            rows.append(w.chassis()[0].copy())
        np.testing.assert_array_equal(_bits(rows[0]), _bits(rows[1]))


def test_a_world_pickled_in_the_old_format_loads():
    """Worlds pickled before the kernel stepped the chassis stored one tuple per body."""
    w = DiffDriveWorld(_robots(), physics_dt=DT)
    list(_drive([w], 20, 5))
    state = w.__getstate__()
    rows = state.pop("chassis")
    state["bodies"] = [((x, y), th, (vx, vy), om) for th, x, y, vx, vy, om in rows.tolist()]
    state.pop("collision_shapes")
    old = DiffDriveWorld.__new__(DiffDriveWorld)
    old.__setstate__(state)
    np.testing.assert_array_equal(old.chassis(), w.chassis())
