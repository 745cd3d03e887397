"""The dynamics core: DC motors, wheels and tyre-ground contact for N robots at once.

One physics substep of length ``dt`` for every robot, compiled with numba so that the
same code serves one robot (no per-call numpy overhead on tiny arrays) and a thousand
robots in one pymunk Space. pymunk integrates the chassis (and resolves collisions);
this module computes the forces it needs and integrates what pymunk does not know:
wheel spin and motor current.

Per substep, for each robot and wheel ``j`` (left, right):

1. **Motor + wheel, implicit.** Armature ``L di/dt = U - R i - Ke G w`` is integrated
   exactly for the step (zero-order hold, wheel speed frozen at the step mean ``w_bar``):
   the mean current is ``i_bar = (1 - phi) (U - Ke G w_bar) / R + phi i`` with
   ``phi = (1 - exp(-x)) / x``, ``x = R dt / L``. The wheel
   ``J_w dw/dt = eta G Kt i - b w - tau_c sat(w / w_eps) - r F_x`` is integrated with the
   trapezoidal rule in the damping terms (A-stable, second order), which gives a "free"
   end-of-step wheel speed ``w_free`` and a compliance ``r / J_eff`` to the tyre impulse.
2. **Contact, implicit with Coulomb limit.** The slip velocities at the end of the step,
   expressed in the chassis frame rotated by the predicted yaw ``theta + omega dt``
   (this keeps steady turns slip-free to O(dt^2)), are: longitudinal at each wheel,
   ``s_j = v_contact_j - r w_free_j``, and lateral at the axle. The three impulses
   ``P = [P_l, P_r, P_y]`` that cancel them solve ``K P = -s`` with the constant contact
   matrix ``K`` (chassis mass and yaw inertia at the contact points plus wheel
   compliance; precomputed per robot). Each wheel's impulse ``(P_j, P_y / 2)`` is then
   projected onto its friction circle ``mu N_j dt``: within the circle the wheel rolls
   without slipping (the nonholonomic constraint holds exactly); outside it slides with
   kinetic friction ``mu N``.
3. **Forces to pymunk.** Contact impulses ``/ dt``, the caster's rolling drag and any
   external push become the chassis force and torque for ``space.step(dt)``.

Derived per-robot constants live in one float64 row (:data:`PARAM_FIELDS`) built by
:func:`derive_row`, so a mid-episode parameter change is one row update.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from annav_gym.params import RobotParams

WHEEL_SPEED_EPS = 0.1
"""Regularisation of Coulomb friction sign at the wheel [rad/s] (1 cm/s at r = 0.1 m)."""

CASTER_SPEED_EPS = 0.01
"""Regularisation of the caster drag direction [m/s]."""

PARAM_FIELDS = (
    "mass",
    "inertia",
    "radius",
    "half_track",
    "axle_x",
    "caster_x",
    "v_max",
    "resistance",
    "emf_gain",
    "drive_gain",
    "phi",
    "decay",
    "j_w",
    "j_eff",
    "d_eff",
    "b_visc",
    "tau_c",
    "caster_drag",
    "traction_max",
    "k00",
    "k01",
    "k02",
    "k10",
    "k11",
    "k12",
    "k20",
    "k21",
    "k22",
)
"""Columns of the per-robot parameter row (SI units; ``k..`` is the inverse contact matrix)."""
P = {name: i for i, name in enumerate(PARAM_FIELDS)}
N_PARAMS = len(PARAM_FIELDS)
# Column indices as module constants: numba compiles them in as literals.
_MASS, _INERTIA, _RADIUS, _HALF_TRACK = P["mass"], P["inertia"], P["radius"], P["half_track"]
_AXLE_X, _CASTER_X, _RES, _EMF = P["axle_x"], P["caster_x"], P["resistance"], P["emf_gain"]
_V_MAX = P["v_max"]
_DRIVE, _PHI, _DECAY, _J_W = P["drive_gain"], P["phi"], P["decay"], P["j_w"]
_J_EFF, _D_EFF, _B_VISC, _TAU_C = P["j_eff"], P["d_eff"], P["b_visc"], P["tau_c"]
_CASTER_DRAG, _TRACTION, _K0 = P["caster_drag"], P["traction_max"], P["k00"]

WHEEL_FIELDS = ("omega_l", "omega_r", "current_l", "current_r")
"""Columns of the wheel state: wheel speeds [rad/s] and armature currents [A]."""
N_WHEEL = len(WHEEL_FIELDS)

DIAG_FIELDS = (
    "energy_in_j",
    "energy_copper_j",
    "energy_friction_j",
    "slip_l_mps",
    "slip_r_mps",
    "slip_lat_mps",
    "saturated",
)
"""Columns of the per-step diagnostics: energies accumulated over the control step [J],
longitudinal/lateral residual slip of the last substep [m/s], traction-saturated flag."""
D = {name: i for i, name in enumerate(DIAG_FIELDS)}
N_DIAG = len(DIAG_FIELDS)

# pymunk.batch float record layout for ANGLE | POSITION | VELOCITY | ANGULAR_VELOCITY.
B_ANGLE, B_X, B_Y, B_VX, B_VY, B_OMEGA = range(6)


def derive_row(params: RobotParams, dt: float) -> np.ndarray:
    """Per-robot constant row for the substep kernel (depends on ``dt``) [SI units]."""
    c, w, m = params.chassis, params.wheel, params.motor
    x = m.resistance_ohm * dt / m.inductance_h if m.inductance_h > 0 else math.inf
    phi = (1.0 - math.exp(-x)) / x if math.isfinite(x) else 0.0
    decay = math.exp(-x) if math.isfinite(x) else 0.0
    drive_gain = m.gear_efficiency * m.gear_ratio * m.torque_constant_nm_per_a
    emf_gain = m.back_emf_v_s_per_rad * m.gear_ratio
    d_eff = drive_gain * (1.0 - phi) * emf_gain / m.resistance_ohm + m.viscous_friction_nms
    j_w = params.wheel_inertia_total_kgm2
    j_eff = j_w + 0.5 * d_eff * dt
    mass, inertia = c.mass_kg, c.yaw_inertia_kgm2
    b, r = 0.5 * w.track_m, w.radius_m
    axle_x = -c.com_offset_m
    k = np.array(
        [
            [
                1 / mass + b * b / inertia + r * r / j_eff,
                1 / mass - b * b / inertia,
                -axle_x * b / inertia,
            ],
            [
                1 / mass - b * b / inertia,
                1 / mass + b * b / inertia + r * r / j_eff,
                axle_x * b / inertia,
            ],
            [-axle_x * b / inertia, axle_x * b / inertia, 1 / mass + axle_x**2 / inertia],
        ]
    )
    k_inv = np.linalg.inv(k)
    values = {
        "mass": mass,
        "inertia": inertia,
        "radius": r,
        "half_track": b,
        "axle_x": axle_x,
        "caster_x": c.caster_offset_m - c.com_offset_m,
        "v_max": m.voltage_max_v,
        "resistance": m.resistance_ohm,
        "emf_gain": emf_gain,
        "drive_gain": drive_gain,
        "phi": phi,
        "decay": decay,
        "j_w": j_w,
        "j_eff": j_eff,
        "d_eff": d_eff,
        "b_visc": m.viscous_friction_nms,
        "tau_c": m.coulomb_friction_nm + w.rolling_resistance * params.wheel_load_n * r,
        "caster_drag": c.caster_rolling_resistance * params.caster_load_n,
        "traction_max": params.max_traction_force_n,
    }
    row = np.empty(N_PARAMS)
    for name, value in values.items():
        row[P[name]] = value
    row[P["k00"] :] = k_inv.ravel()
    return row


@numba.njit(cache=True, inline="always")
def _free_wheel_speed(
    omega: float, current: float, volts: float, p: np.ndarray, dt: float
) -> float:
    """End-of-step wheel speed without tyre force (trapezoidal damping) [rad/s]."""
    drive_torque = p[_DRIVE] * ((1.0 - p[_PHI]) * volts / p[_RES] + p[_PHI] * current)
    sat = min(1.0, max(-1.0, omega / WHEEL_SPEED_EPS))
    damped = (p[_J_W] - 0.5 * p[_D_EFF] * dt) * omega
    return (damped + dt * (drive_torque - p[_TAU_C] * sat)) / p[_J_EFF]


@numba.njit(cache=True, fastmath=False)
def substep(
    body: np.ndarray,
    wheel: np.ndarray,
    prm: np.ndarray,
    volts: np.ndarray,
    push: np.ndarray,
    dt: float,
    out_force: np.ndarray,
    diag: np.ndarray,
) -> None:
    """Advance motors and wheels of every robot by ``dt`` and compute chassis forces.

    Args:
        body: (N_total, 6) pymunk.batch records [angle, x, y, vx, vy, omega] (world
            frame, origin at the centre of mass); only the first N rows are used.
        wheel: (N, 4) wheel state, updated in place (see :data:`WHEEL_FIELDS`).
        prm: (N, N_PARAMS) rows from :func:`derive_row`.
        volts: (N, 2) commanded motor voltages [V]; the supply clips them to +/- V_max.
        push: (N, 3) external force [N] (world x, y) and torque [N m] on the chassis.
        dt: Substep length [s].
        out_force: (N_total, 3) pymunk.batch FORCE|TORQUE records, written in place.
        diag: (N, N_DIAG) diagnostics, energies accumulated, slips overwritten.
    """
    n = wheel.shape[0]
    for i in range(n):
        p = prm[i]
        th, vx, vy, om = body[i, B_ANGLE], body[i, B_VX], body[i, B_VY], body[i, B_OMEGA]
        mass, inertia, r, b = p[_MASS], p[_INERTIA], p[_RADIUS], p[_HALF_TRACK]
        axle_x, caster_x = p[_AXLE_X], p[_CASTER_X]
        res, emf, drive, phi, decay = p[_RES], p[_EMF], p[_DRIVE], p[_PHI], p[_DECAY]
        j_eff, tau_c = p[_J_EFF], p[_TAU_C]
        v_max = p[_V_MAX]
        u_l = min(v_max, max(-v_max, volts[i, 0]))
        u_r = min(v_max, max(-v_max, volts[i, 1]))

        # 1. motors and wheels without tyre force (trapezoidal in the damping terms)
        w_free_l = _free_wheel_speed(wheel[i, 0], wheel[i, 2], u_l, p, dt)
        w_free_r = _free_wheel_speed(wheel[i, 1], wheel[i, 3], u_r, p, dt)

        # caster rolling drag and external push (explicit), predicted frame theta + om dt
        psi = th + om * dt
        c, s = math.cos(psi), math.sin(psi)
        u_b = c * vx + s * vy
        v_b = -s * vx + c * vy
        vc_x, vc_y = u_b, v_b + om * caster_x
        speed_c = math.sqrt(vc_x * vc_x + vc_y * vc_y)
        scale_c = p[_CASTER_DRAG] / max(speed_c, CASTER_SPEED_EPS)
        fc_x, fc_y = -scale_c * vc_x, -scale_c * vc_y
        px_b = c * push[i, 0] + s * push[i, 1]
        py_b = -s * push[i, 0] + c * push[i, 1]
        ext_x, ext_y = fc_x + px_b, fc_y + py_b
        ext_t = caster_x * fc_y + push[i, 2]
        u_p = u_b + dt * ext_x / mass
        v_p = v_b + dt * ext_y / mass
        om_p = om + dt * ext_t / inertia

        # 2. slip at the end of the step, impulses that cancel it, friction circles
        s_l = u_p - om_p * b - r * w_free_l
        s_r = u_p + om_p * b - r * w_free_r
        s_y = v_p + om_p * axle_x
        k = p[_K0:]
        imp_l = -(k[0] * s_l + k[1] * s_r + k[2] * s_y)
        imp_r = -(k[3] * s_l + k[4] * s_r + k[5] * s_y)
        imp_y = -(k[6] * s_l + k[7] * s_r + k[8] * s_y)
        limit = p[_TRACTION] * dt
        saturated = 0.0
        imp_yl = 0.5 * imp_y
        norm = math.sqrt(imp_l * imp_l + imp_yl * imp_yl)
        if norm > limit:
            imp_l *= limit / norm
            imp_yl *= limit / norm
            saturated = 1.0
        imp_yr = 0.5 * imp_y
        norm = math.sqrt(imp_r * imp_r + imp_yr * imp_yr)
        if norm > limit:
            imp_r *= limit / norm
            imp_yr *= limit / norm
            saturated = 1.0
        imp_y = imp_yl + imp_yr

        # 3. chassis force and torque (world frame) for pymunk
        f_x = (imp_l + imp_r) / dt + ext_x
        f_y = imp_y / dt + ext_y
        out_force[i, 0] = c * f_x - s * f_y
        out_force[i, 1] = s * f_x + c * f_y
        out_force[i, 2] = (b * (imp_r - imp_l) + axle_x * imp_y) / dt + ext_t

        # wheel speeds and currents at the end of the step; energy bookkeeping
        e_in, e_cu, e_fr = 0.0, 0.0, 0.0
        for j in range(2):
            imp = imp_l if j == 0 else imp_r
            u = u_l if j == 0 else u_r
            om_old = wheel[i, j]
            om_new = (w_free_l if j == 0 else w_free_r) - r * imp / j_eff
            om_bar = 0.5 * (om_old + om_new)
            i_ss = (u - emf * om_bar) / res
            i_bar = (1.0 - phi) * i_ss + phi * wheel[i, 2 + j]
            wheel[i, j] = om_new
            wheel[i, 2 + j] = i_ss + (wheel[i, 2 + j] - i_ss) * decay
            sat = min(1.0, max(-1.0, om_old / WHEEL_SPEED_EPS))
            e_in += u * i_bar * dt
            e_cu += res * i_bar * i_bar * dt
            gear_loss = (emf * i_bar - drive * i_bar) * om_bar
            e_fr += (gear_loss + p[_B_VISC] * om_bar * om_bar + tau_c * sat * om_bar) * dt
        e_fr += scale_c * speed_c * speed_c * dt
        diag[i, 0] += e_in
        diag[i, 1] += e_cu
        diag[i, 2] += e_fr
        # residual slip the friction limit left (zero while rolling)
        du = (imp_l + imp_r) / mass
        dom = (b * (imp_r - imp_l) + axle_x * imp_y) / inertia
        diag[i, 3] = s_l + du - b * dom + r * r * imp_l / j_eff
        diag[i, 4] = s_r + du + b * dom + r * r * imp_r / j_eff
        diag[i, 5] = s_y + imp_y / mass + axle_x * dom
        diag[i, 6] = max(diag[i, 6], saturated)


@numba.njit(cache=True)
def kinematics(body: np.ndarray, prm: np.ndarray, out: np.ndarray) -> None:
    """Axle pose and body-frame velocity of every robot from pymunk records.

    Args:
        body: (N_total, 6) pymunk.batch records (see :func:`substep`).
        prm: (N, N_PARAMS) parameter rows.
        out: (N, 6) written in place: [x, y, theta, v, v_lat, w] at the axle midpoint
            (world pose [m, m, rad]; forward and lateral speed [m/s]; yaw rate [rad/s]).
    """
    for i in range(out.shape[0]):
        th = body[i, B_ANGLE]
        c, s = math.cos(th), math.sin(th)
        ax = prm[i, _AXLE_X]
        om = body[i, B_OMEGA]
        vx, vy = body[i, B_VX], body[i, B_VY]
        out[i, 0] = body[i, B_X] + c * ax
        out[i, 1] = body[i, B_Y] + s * ax
        out[i, 2] = th
        out[i, 3] = c * vx + s * vy
        out[i, 4] = -s * vx + c * vy + om * ax
        out[i, 5] = om
