"""The physics against closed-form results, without Gymnasium."""

from dataclasses import replace

import numpy as np
import pytest

from annav_gym.params import ChassisParams
from annav_gym.physics import DiffDriveWorld, Wall, validate_substeps
from annav_gym.physics.core import D
from annav_gym.presets import pioneer_like

DT = 0.01  # the env's default physics step


def drive(world, volts, seconds, record=False):
    n = round(seconds / world.physics_dt)
    out = []
    for _ in range(n):
        world.step(np.asarray(volts, dtype=float).reshape(world.n, 2), 1)
        if record:
            out.append(world.kinematics()[0].copy())
    return np.array(out)


def test_straight_line_at_analytic_speed_and_time_constant():
    p = pioneer_like()
    w = DiffDriveWorld(p, physics_dt=DT)
    w.reset(0, (0.0, 0.0, 0.0))
    u = 2.0  # small enough that the wheels do not slip on the step
    kin = drive(w, [u, u], 2.0, record=True)
    v_ss = p.steady_state_speed(u)
    assert kin[-1, 3] == pytest.approx(v_ss, rel=0.02)
    assert np.max(np.abs(kin[:, 1])) < 1e-9 and np.max(np.abs(kin[:, 2])) < 1e-9
    t = np.arange(1, len(kin) + 1) * DT
    t63 = np.interp(0.632 * v_ss, kin[:, 3], t)
    assert t63 == pytest.approx(p.mechanical_time_constant_s, rel=0.05)


def test_opposite_voltages_spin_in_place():
    # symmetric robot (centre of mass on the axle): no centripetal load, no drift at all
    sym = replace(pioneer_like(), chassis=ChassisParams(com_offset_m=0.0))
    w = DiffDriveWorld(sym, physics_dt=DT)
    w.reset(0, (1.0, 2.0, 0.3))
    kin = drive(w, [-12.0, 12.0], 3.0, record=True)
    assert np.max(np.hypot(kin[:, 0] - 1.0, kin[:, 1] - 2.0)) < 1e-3
    assert abs(kin[-1, 5]) > 5.0
    # the preset's centre of mass is 4 cm behind the axle: the centripetal force on it
    # makes the axle circle a little, but it stays within a centimetre at moderate speed
    w = DiffDriveWorld(pioneer_like(), physics_dt=DT)
    w.reset(0, (0.0, 0.0, 0.0))
    kin = drive(w, [-3.0, 3.0], 5.0, record=True)
    assert np.max(np.hypot(kin[:, 0], kin[:, 1])) < 0.01
    assert abs(kin[-1, 5]) > 1.5


def test_doubling_mass_keeps_top_speed_and_slows_the_transient():
    p = pioneer_like()
    heavy = p.with_changes(payload_kg=p.chassis.mass_kg)
    results = []
    for prm in (p, heavy):
        w = DiffDriveWorld(prm, physics_dt=DT)
        w.reset(0, (0.0, 0.0, 0.0))
        kin = drive(w, [2.0, 2.0], 3.0, record=True)
        v_ss = prm.steady_state_speed(2.0)
        t63 = np.interp(0.632 * v_ss, kin[:, 3], np.arange(1, len(kin) + 1) * DT)
        assert t63 == pytest.approx(prm.mechanical_time_constant_s, rel=0.05)
        drive(w, [12.0, 12.0], 3.0)  # top speed (the wheels slip at first, then grip)
        top = w.kinematics()[0, 3]
        assert top == pytest.approx(prm.top_speed_mps, rel=0.02)
        results.append((top, t63))
    (v1, t1), (v2, t2) = results
    assert v2 == pytest.approx(v1, rel=0.02)  # only rolling resistance grows with load
    assert t2 > 1.4 * t1


def test_no_lateral_slip_when_turning_and_real_slip_on_ice():
    w = DiffDriveWorld(pioneer_like(), physics_dt=DT)
    w.reset(0, (0.0, 0.0, 0.0))
    kin = drive(w, [4.0, 8.0], 3.0, record=True)
    assert kin[-1, 5] > 0.5  # turning left
    assert np.max(np.abs(kin[50:, 4]) / kin[50:, 3]) < 0.01
    # mu = 0.05: full voltage from standstill asks for far more than friction gives
    ice = pioneer_like().with_changes(friction_scale=0.05 / 0.8)
    w = DiffDriveWorld(ice, physics_dt=DT)
    w.reset(0, (0.0, 0.0, 0.0))
    drive(w, [12.0, 12.0], 0.3)
    v_contact = w.kinematics()[0, 3]
    rim = ice.wheel.radius_m * w.wheel[0, :2]
    assert np.all(rim - v_contact > 0.5)  # wheels spin far faster than the robot moves
    assert w.diag[0, 6] == 1.0  # traction saturated


def test_energy_balance():
    p = pioneer_like()
    w = DiffDriveWorld(p, physics_dt=DT)
    w.reset(0, (0.0, 0.0, 0.0))
    e_in = e_loss = 0.0
    for k in range(300):
        u = 3.0 + 2.0 * np.sin(0.05 * k)
        w.step(np.array([[u, u + 1.0]]), 1)
        e_in += w.diag[0, D["energy_in_j"]]
        e_loss += sum(w.diag[0, D[f"energy_{n}_j"]] for n in ("copper", "friction", "gear"))
        e_loss += w.diag[0, D["energy_numerical_j"]]
    stored = float(w.kinetic_energy()[0] + w.magnetic_energy()[0])
    assert e_in > 10.0
    assert e_in == pytest.approx(e_loss + stored, rel=1e-9)
    # steady state, per wheel: U i = R i^2 + Ke G omega i, and the wheel torque balances
    drive(w, [5.0, 5.0], 3.0)
    m = p.motor
    omega, i = w.wheel[0, :2], w.wheel[0, 2:]
    np.testing.assert_allclose(
        5.0 * i,
        m.resistance_ohm * i**2 + m.back_emf_v_s_per_rad * m.gear_ratio * omega * i,
        rtol=1e-6,
    )
    shaft = m.gear_efficiency * m.gear_ratio * m.torque_constant_nm_per_a * i * omega
    np.testing.assert_allclose(
        shaft, (m.viscous_friction_nms * omega + p.resisting_torque_nm) * omega, rtol=1e-3
    )


def test_control_step_must_be_a_multiple_of_the_physics_step():
    assert validate_substeps(0.02, 0.005) == 4
    with pytest.raises(ValueError, match=r"control_dt=0.02.*physics_dt=0.003"):
        validate_substeps(0.02, 0.003)
    with pytest.raises(ValueError, match="physics_dt"):
        validate_substeps(0.02, -1.0)


def test_wall_collision_is_flagged_and_stops_the_robot():
    w = DiffDriveWorld(pioneer_like(), physics_dt=DT, walls=[Wall((1.0, -2.0), (1.0, 2.0))])
    w.reset(0, (0.0, 0.0, 0.0))
    drive(w, [8.0, 8.0], 3.0)
    assert w.collided[0]
    assert w.kinematics()[0, 0] < 1.0


def test_batched_robots_are_independent_and_match_single():
    p = pioneer_like()
    many = DiffDriveWorld(p, n_robots=3, physics_dt=DT)
    volts = np.array([[3.0, 5.0], [6.0, 6.0], [-2.0, 4.0]])
    for k in range(3):
        many.reset(k, (k * 10.0, 0.0, 0.0))
    one = DiffDriveWorld(p, physics_dt=DT)
    one.reset(0, (20.0, 0.0, 0.0))
    for _ in range(100):
        many.step(volts, 1)
        one.step(volts[2:3], 1)
    np.testing.assert_array_equal(many.kinematics()[2], one.kinematics()[0])
    np.testing.assert_array_equal(many.wheel[2], one.wheel[0])


def test_finer_physics_step_converges():
    finals = []
    for dt in (0.01, 0.002):
        w = DiffDriveWorld(pioneer_like(), physics_dt=dt)
        w.reset(0, (0.0, 0.0, 0.0))
        drive(w, [4.0, 7.0], 4.0)
        finals.append(w.kinematics()[0, :2])
    assert np.linalg.norm(finals[0] - finals[1]) < 0.01  # 1 cm after ~4 m of driving


def test_pickle_round_trip():
    import pickle

    w = DiffDriveWorld(pioneer_like(), physics_dt=DT)
    w.reset(0, (0.5, 0.2, 0.1))
    drive(w, [3.0, 4.0], 0.5)
    w2 = pickle.loads(pickle.dumps(w))
    drive(w, [3.0, 4.0], 0.5)
    drive(w2, [3.0, 4.0], 0.5)
    np.testing.assert_array_equal(w.kinematics(), w2.kinematics())


def test_fast_and_public_batch_paths_agree_bitwise():
    worlds = [DiffDriveWorld(pioneer_like(), n_robots=3, physics_dt=DT, collision_shapes=True)
              for _ in range(2)]  # fmt: skip
    assert worlds[0].io._fast is not None  # this pymunk exposes the internals
    worlds[1].io._fast = None  # force pymunk.batch's public functions
    volts = np.array([[3.0, 5.0], [6.0, -6.0], [12.0, 11.0]])
    for w in worlds:
        for k in range(3):
            w.reset(k, (k * 5.0, 1.0, 0.2 * k))
        for _ in range(50):
            w.step(volts, 2)
    np.testing.assert_array_equal(worlds[0].kinematics(), worlds[1].kinematics())
    np.testing.assert_array_equal(worlds[0].wheel, worlds[1].wheel)
