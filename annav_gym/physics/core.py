"""The dynamics core: DC motors, wheels and tyre-ground contact for N robots at once.

One physics substep of length ``dt`` for every robot, compiled with numba so that the
same code serves one robot (no per-call numpy overhead on tiny arrays) and a thousand
robots in one world. It integrates wheel spin and motor current and computes the chassis
forces; pymunk integrates the chassis of a world with contacts, and
:func:`integrate_chassis` (pymunk's update, to the bit) those of a world without. The
model, its equations and its validation are in ``docs/physics.md``; per substep and robot:

1. **Drive trains**: driver current limit, armature (exact for the step), four-quadrant
   lossy gearbox (``eta_g`` motoring, ``1 / eta_g`` back-driven) and the wheel's linear
   terms (theta-method, trapezoidal unless the step is too long for the wheel) give each
   wheel a "free" end speed and a compliance ``1 / j_eff`` to impulses.
2. **Friction and contact**: set-valued Coulomb friction of wheels and caster (the robot
   stands still while friction can hold it), then the tyre impulses that cancel the
   end-of-step slip (``K P = -s`` in the frame of the predicted yaw), each projected onto
   its friction circle ``mu N_j dt`` (rolling inside, kinetic sliding outside).
3. **Mode check**: the gear quadrant and current-limit state of each wheel were
   predicted; if the solution contradicts them, the step is solved again.
4. **Chassis forces** (tyre and caster impulses ``/ dt``, external push) and the
   energy bookkeeping (:data:`DIAG_FIELDS`).

All numba code lives in this one module on purpose: numba's on-disk cache is keyed to
the file of the cached function only, so helpers or column indices in another module
could go stale in the cache without notice.
"""

from __future__ import annotations

import math

import numba
import numpy as np

PARAM_FIELDS = (
    "mass", "inertia", "radius", "half_track", "axle_x", "caster_x", "caster_arm", "v_max",
    "resistance", "inductance", "emf_gain", "torque_gain", "eta", "phi", "phi2", "decay",
    "i_max", "j_w", "theta", "b_visc", "tau_c", "caster_drag", "caster_eps_x",
    "caster_eps_y", "traction_max",
)  # fmt: skip
"""Columns of the per-robot parameter row (SI units, see :mod:`annav_gym.physics.rows`)."""
P = {name: i for i, name in enumerate(PARAM_FIELDS)}
N_PARAMS = len(PARAM_FIELDS)
_MASS, _INERTIA, _RADIUS, _HALF_TRACK = P["mass"], P["inertia"], P["radius"], P["half_track"]
_AXLE_X, _CASTER_X, _CASTER_ARM, _V_MAX = P["axle_x"], P["caster_x"], P["caster_arm"], P["v_max"]
_RES, _IND, _EMF, _TORQUE = P["resistance"], P["inductance"], P["emf_gain"], P["torque_gain"]
_ETA, _PHI, _PHI2, _DECAY = P["eta"], P["phi"], P["phi2"], P["decay"]
_I_MAX, _J_W, _B_VISC, _TAU_C = P["i_max"], P["j_w"], P["b_visc"], P["tau_c"]
_THETA = P["theta"]
_CASTER_DRAG, _TRACTION = P["caster_drag"], P["traction_max"]
_CASTER_EPS_X, _CASTER_EPS_Y = P["caster_eps_x"], P["caster_eps_y"]

WHEEL_FIELDS = ("omega_l", "omega_r", "current_l", "current_r")
"""Columns of the wheel state: wheel speeds [rad/s] and armature currents [A]."""
N_WHEEL = len(WHEEL_FIELDS)

DIAG_FIELDS = (
    "energy_in_j", "energy_copper_j", "energy_friction_j", "slip_l_mps", "slip_r_mps",
    "slip_lat_mps", "saturated", "energy_gear_j", "energy_numerical_j", "energy_push_j",
    "current_limited",
)  # fmt: skip
"""Columns of the per-step diagnostics: energies summed over the control step [J] (supply
``U_eff i``, copper, friction (wheels, caster, tyre sliding), gear, integrator
dissipation, push work; ``in + push = copper + friction + gear + numerical +
d(E_kin + E_mag)``), the last substep's residual slips [m/s], and two flags that are
1 if a tyre reached its friction circle / a driver held its current limit during the
step. See ``docs/physics.md``, "Energy"."""
D = {name: i for i, name in enumerate(DIAG_FIELDS)}
N_DIAG = len(DIAG_FIELDS)

# pymunk.batch float record layout for ANGLE | POSITION | VELOCITY | ANGULAR_VELOCITY.
B_ANGLE, B_X, B_Y, B_VX, B_VY, B_OMEGA = range(6)

STILL_RADPS = 1e-9
"""Wheel speeds below this count as standing still for the gear quadrant [rad/s]."""


@numba.njit(cache=True, inline="always")
def unlimited_current(w_th: float, i0: float, u: float, p: np.ndarray) -> tuple[float, float]:
    """Step-mean and end-of-step armature current without the driver limit [A]."""
    i_ss = (u - p[_EMF] * w_th) / p[_RES]
    return (1.0 - p[_PHI]) * i_ss + p[_PHI] * i0, i_ss + (i0 - i_ss) * p[_DECAY]


@numba.njit(cache=True, inline="always")
def mode_of(currents: tuple[float, float], w: float, p: np.ndarray) -> tuple[bool, float]:
    """(generating, limit) of a wheel: gear quadrant and limit sign (0, +1, -1).

    The driver limits the step when the unlimited current would end it beyond the limit
    (so ``|i| <= I_max`` at every step end); the quadrant follows the sign of the power
    ``i w`` (a wheel at rest, to round-off, is driven: motoring).
    """
    i_mean, i_end = currents
    i_max = p[_I_MAX]
    lim = 1.0 if i_end > i_max else (-1.0 if i_end < -i_max else 0.0)
    current = lim * i_max if lim != 0.0 else i_mean
    return current * w < 0.0 and abs(w) > STILL_RADPS, lim


@numba.njit(cache=True, inline="always")
def gear_gain(generating: bool, p: np.ndarray) -> float:
    """Wheel torque per ampere, ``G Kt eta_g`` or ``G Kt / eta_g`` [N m/A]."""
    return p[_TORQUE] / p[_ETA] if generating else p[_TORQUE] * p[_ETA]


@numba.njit(cache=True, inline="always")
def free_wheel(
    w0: float, i0: float, u: float, g: float, lim: float, p: np.ndarray, dt: float
) -> tuple[float, float, float]:
    """Wheel speed at the end of the step without friction and tyre impulses.

    ``g`` is the wheel torque per ampere (:func:`gear_gain`), ``lim`` the limit sign.

    Returns:
        (w_free, j_eff, theta): free end speed [rad/s], the inertia ``J_w + theta d dt``
        that divides any impulse on the wheel [kg m^2], and the theta of the step.
    """
    j_w = p[_J_W]
    if lim != 0.0:
        drive = g * lim * p[_I_MAX]
        damping = p[_B_VISC]
    else:
        drive = g * ((1.0 - p[_PHI]) * u / p[_RES] + p[_PHI] * i0)
        damping = g * (1.0 - p[_PHI]) * p[_EMF] / p[_RES] + p[_B_VISC]
        # (the current's dependence on w_th is the back-EMF damping above)
    h = damping * dt
    theta = p[_THETA]
    j_eff = j_w + theta * h
    return ((j_w - (1.0 - theta) * h) * w0 + dt * drive) / j_eff, j_eff, theta


@numba.njit(cache=True, inline="always")
def next_gain(
    g: float, want_gen: bool, wt: float, wt_m: float, wt_g: float, p: np.ndarray
) -> tuple[float, bool, float, float]:
    """Gear gain for the next solve of a wheel, given the quadrant the last one implied.

    Returns (gain, settled, w_th seen with the motoring gain, ... generating gain). A wheel
    whose motoring solve says "back-driven" and whose back-driven solve says "motoring"
    crosses zero speed within the step: the gear then holds it at ``w_th = 0`` with a
    gain in between (static gear friction), interpolated from the two solves.
    """
    g_m, g_g = gear_gain(False, p), gear_gain(True, p)
    if g_m == g_g:  # lossless gear (eta_g = 1): one gain in every quadrant
        return g, True, wt_m, wt_g
    if g != g_m and g != g_g:
        return g, True, wt_m, wt_g  # interpolated: the stuck gear
    if want_gen == (g == g_g):
        return g, True, wt_m, wt_g
    if g == g_m:
        wt_m = wt
    else:
        wt_g = wt
    if math.isnan(wt_m) or math.isnan(wt_g) or wt_m == wt_g:
        return (g_g if want_gen else g_m), False, wt_m, wt_g
    return g_m + (g_g - g_m) * wt_m / (wt_m - wt_g), False, wt_m, wt_g


_TOL = 1e-12
"""Relative slack of the consistency checks (round-off only)."""


@numba.njit(cache=True, inline="always")
def _fits(f: float, t: float) -> bool:
    return abs(f) <= t * (1.0 + _TOL) + 1e-300


@numba.njit(cache=True, inline="always")
def _agrees(w: float, sigma: float, scale: float) -> bool:
    """``w`` has the sign ``sigma`` (or is zero within round-off of ``scale``)."""
    return w * sigma >= -_TOL * scale


@numba.njit(cache=True, inline="always")
def wheel_friction(
    a0: float, a1: float, w00: float, w01: float, w11: float, t0: float, t1: float
) -> tuple[float, float]:
    """Friction impulses ``(F_0, F_1)`` [N m s] of two coupled wheels for one step.

    Solves ``w = a + W F`` with ``F_j`` in ``[-t_j, t_j]``, ``w_j = 0`` where ``|F_j| < t_j``
    and ``F_j = -t_j sign(w_j)`` otherwise (exact for SPD ``W``; unique solution).

    Args:
        a0: End speed of wheel 0 without friction [rad/s].
        a1: End speed of wheel 1 without friction [rad/s].
        w00: ``W[0, 0]`` [1/(kg m^2)].
        w01: ``W[0, 1]`` [1/(kg m^2)].
        w11: ``W[1, 1]`` [1/(kg m^2)].
        t0: Friction impulse bound of wheel 0, ``tau_c dt`` [N m s].
        t1: Friction impulse bound of wheel 1 [N m s].
    """
    scale = abs(a0) + abs(a1) + 1e-300
    # both sliding, in the direction they would move without friction (the usual case)
    s0 = 1.0 if a0 >= 0.0 else -1.0
    s1 = 1.0 if a1 >= 0.0 else -1.0
    f0, f1 = -t0 * s0, -t1 * s1
    if _agrees(a0 + w00 * f0 + w01 * f1, s0, scale) and _agrees(
        a1 + w01 * f0 + w11 * f1, s1, scale
    ):
        return f0, f1
    # both sticking
    det = w00 * w11 - w01 * w01
    f0 = -(w11 * a0 - w01 * a1) / det
    f1 = -(w00 * a1 - w01 * a0) / det
    if _fits(f0, t0) and _fits(f1, t1):
        return f0, f1
    # one sticking, the other sliding either way
    for sigma in (1.0, -1.0):
        f1 = -t1 * sigma
        f0 = -(a0 + w01 * f1) / w00
        if _fits(f0, t0) and _agrees(a1 + w01 * f0 + w11 * f1, sigma, scale):
            return f0, f1
        f0 = -t0 * sigma
        f1 = -(a1 + w01 * f0) / w11
        if _fits(f1, t1) and _agrees(a0 + w00 * f0 + w01 * f1, sigma, scale):
            return f0, f1
    # both sliding, any other sign pattern
    for s0 in (1.0, -1.0):
        for s1 in (1.0, -1.0):
            f0, f1 = -t0 * s0, -t1 * s1
            if _agrees(a0 + w00 * f0 + w01 * f1, s0, scale) and _agrees(
                a1 + w01 * f0 + w11 * f1, s1, scale
            ):
                return f0, f1
    # round-off left no case consistent: projected Gauss-Seidel from zero
    f0 = f1 = 0.0
    for _ in range(50):
        f0 = min(t0, max(-t0, -(a0 + w01 * f1) / w00))
        f1 = min(t1, max(-t1, -(a1 + w01 * f0) / w11))
    return f0, f1


@numba.njit(cache=True, inline="always")
def _edge(
    g_fix: float, f_fix: float, g_var: float, t_var: float, fix_col: tuple, var_col: tuple
) -> tuple[float, float]:
    """Best free impulse on one box edge and the squared caster impulse it leaves."""
    d_fix = g_fix - f_fix
    c0, c1 = fix_col
    v0, v1 = var_col
    nv = v0 * v0 + v1 * v1
    d_var = -(c0 * v0 + c1 * v1) * d_fix / nv
    f_var = min(t_var, max(-t_var, g_var - d_var))
    d_var = g_var - f_var
    e0, e1 = c0 * d_fix + v0 * d_var, c1 * d_fix + v1 * d_var
    return f_var, e0 * e0 + e1 * e1


@numba.njit(cache=True, inline="always")
def full_stop(
    g0: float,
    g1: float,
    t0: float,
    t1: float,
    a00: float,
    a01: float,
    a10: float,
    a11: float,
    c_max: float,
) -> tuple[bool, float, float, float, float]:
    """Can wheel friction plus the caster hold the robot still for this step?

    The rolling robot needs the generalised impulse ``g`` on its two wheel speeds to end
    the step at rest. It is available iff ``g = F + J_c^T C`` with ``|F_j| <= t_j`` and
    ``|C| <= c_max``, where ``C = A (g - F)``, ``A = J_c^-T`` maps a generalised impulse
    to the caster's impulse in the chassis frame. The ``F`` that needs the least caster
    impulse minimises ``|A (g - F)|`` over the box (zero inside it, else on an edge).

    Args:
        g0: Generalised impulse needed on wheel 0 [N m s].
        g1: Generalised impulse needed on wheel 1 [N m s].
        t0: Friction impulse bound of wheel 0 [N m s].
        t1: Friction impulse bound of wheel 1 [N m s].
        a00: ``A[0, 0]`` [1/m].
        a01: ``A[0, 1]`` [1/m].
        a10: ``A[1, 0]`` [1/m].
        a11: ``A[1, 1]`` [1/m].
        c_max: Static caster impulse bound, ``D dt`` [N s].

    Returns:
        (holds, F_0, F_1, C_x, C_y): whether the robot stays still, the wheel friction
        impulses [N m s] and the caster impulse in the chassis frame [N s].
    """
    if _fits(g0, t0) and _fits(g1, t1):
        return True, g0, g1, 0.0, 0.0
    col0, col1 = (a00, a10), (a01, a11)
    best = math.inf
    f0 = f1 = 0.0
    for sign in (1.0, -1.0):
        f_var, cost = _edge(g0, sign * t0, g1, t1, col0, col1)
        if cost < best:
            best, f0, f1 = cost, sign * t0, f_var
        f_var, cost = _edge(g1, sign * t1, g0, t0, col1, col0)
        if cost < best:
            best, f0, f1 = cost, f_var, sign * t1
    if best > c_max * c_max * (1.0 + _TOL):
        return False, 0.0, 0.0, 0.0, 0.0
    d0, d1 = g0 - f0, g1 - f1
    return True, f0, f1, a00 * d0 + a01 * d1, a10 * d0 + a11 * d1


CASTER_SPEED_EPS = 1e-4
"""Floor of the moving caster's drag regularisation [m/s]. Below ``eps = max(floor,
2 D dt / m_eff)`` per axis of the caster (``m_eff`` the robot's inertia along it, see
:func:`annav_gym.physics.rows.derive_row`) the explicit drag is proportional to the
speed, which the step damps without overshoot; a robot at rest is held statically."""

MAX_MODE_PASSES = 5
"""Solves of one substep while the wheels' gear/limit modes settle (then one fallback)."""


@numba.njit(cache=True, inline="always")
def _inverse3(k00, k01, k02, k11, k12, k22):  # type: ignore[no-untyped-def]
    """Inverse of a symmetric 3x3 matrix, as its six upper entries."""
    c00 = k11 * k22 - k12 * k12
    c01 = k02 * k12 - k01 * k22
    c02 = k01 * k12 - k02 * k11
    det = k00 * c00 + k01 * c01 + k02 * c02
    c11 = k00 * k22 - k02 * k02
    c12 = k01 * k02 - k00 * k12
    c22 = k00 * k11 - k01 * k01
    inv = 1.0 / det
    return c00 * inv, c01 * inv, c02 * inv, c11 * inv, c12 * inv, c22 * inv


@numba.njit(cache=True, inline="always")
def integrate_chassis(
    body: np.ndarray, force: np.ndarray, i: int, m_inv: float, i_inv: float, dt: float
) -> None:
    """One step of a free chassis, bitwise as pymunk 7 (Munk2D's ``cpSpaceStep``) does it.

    Position first, with the velocity at the step's start (``cpBodyUpdatePosition``, zero
    bias velocities), then the velocity (``cpBodyUpdateVelocity`` with no gravity and the
    Space's damping 1, ``1^dt = 1``). Every operation is the C code's, in its order,
    ``0.0 +`` included (it turns a ``-0.0`` into ``0.0`` as C does); the inverse mass and
    moment are ``1 / m`` and ``1 / I`` as ``cpBodySetMass`` / ``cpBodySetMoment`` store
    them. ``tests/annav_gym/test_chassis.py`` checks the equality against pymunk.
    """
    vx, vy, om = body[i, B_VX], body[i, B_VY], body[i, B_OMEGA]
    body[i, B_X] = body[i, B_X] + (vx + 0.0) * dt
    body[i, B_Y] = body[i, B_Y] + (vy + 0.0) * dt
    body[i, B_ANGLE] = body[i, B_ANGLE] + (om + 0.0) * dt
    body[i, B_VX] = vx * 1.0 + (0.0 + force[i, 0] * m_inv) * dt
    body[i, B_VY] = vy * 1.0 + (0.0 + force[i, 1] * m_inv) * dt
    body[i, B_OMEGA] = om * 1.0 + force[i, 2] * i_inv * dt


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
    integrate: bool = False,
) -> None:
    """Advance motors and wheels of every robot by ``dt`` and compute chassis forces.

    Args:
        body: (N_total, 6) pymunk.batch records [angle, x, y, vx, vy, omega] (world
            frame, origin at the centre of mass); only the first N rows are used.
            Advanced in place when ``integrate``.
        wheel: (N, 4) wheel state, updated in place (see :data:`WHEEL_FIELDS`).
        prm: (N, N_PARAMS) rows from :func:`derive_row`.
        volts: (N, 2) commanded motor voltages [V]; the supply clips them to +/- V_max.
        push: (N, 3) external force [N] (world x, y) and torque [N m] on the chassis.
        dt: Substep length [s].
        out_force: (N_total, 3) pymunk.batch FORCE|TORQUE records, written in place.
        diag: (N, N_DIAG) diagnostics, energies accumulated, slips overwritten.
        integrate: Also advance the chassis records by the step, as pymunk's
            ``space.step`` would (:func:`integrate_chassis`), for a world without contacts.
    """
    for i in range(wheel.shape[0]):
        p = prm[i]
        th, vx, vy, om = body[i, B_ANGLE], body[i, B_VX], body[i, B_VY], body[i, B_OMEGA]
        mass, inertia, r, b = p[_MASS], p[_INERTIA], p[_RADIUS], p[_HALF_TRACK]
        axle_x, caster_x = p[_AXLE_X], p[_CASTER_X]
        v_max, t_c = p[_V_MAX], p[_TAU_C] * dt
        u_l = min(v_max, max(-v_max, volts[i, 0]))
        u_r = min(v_max, max(-v_max, volts[i, 1]))
        w0_l, w0_r, i0_l, i0_r = wheel[i, 0], wheel[i, 1], wheel[i, 2], wheel[i, 3]

        # chassis velocity in the predicted frame, push and the moving caster's drag
        psi = th + om * dt
        c, s = math.cos(psi), math.sin(psi)
        u_b = c * vx + s * vy
        v_b = -s * vx + c * vy
        px, py, pt = c * push[i, 0] + s * push[i, 1], -s * push[i, 0] + c * push[i, 1], push[i, 2]
        # rolling: caster velocity J_c w and caster impulse C = A (generalised impulse),
        # A = J_c^-T; the caster adds at most |J_c^T C| <= (r / 2)(1 + |arm| / b) D dt
        a_x, a_y = 1.0 / r, b / (p[_CASTER_ARM] * r)
        c_max = p[_CASTER_DRAG] * dt
        reach = t_c + 0.5 * r * (1.0 + abs(p[_CASTER_ARM]) / b) * c_max
        im, ii = 1.0 / mass, 1.0 / inertia
        q1, q2, q3 = im + b * b * ii, im - b * b * ii, axle_x * b * ii

        gen, lim_l = mode_of(unlimited_current(w0_l, i0_l, u_l, p), w0_l, p)
        g_l = gear_gain(gen, p)
        gen, lim_r = mode_of(unlimited_current(w0_r, i0_r, u_r, p), w0_r, p)
        g_r = gear_gain(gen, p)
        wm_l = wg_l = wm_r = wg_r = math.nan
        for n_pass in range(MAX_MODE_PASSES + 1):
            wf_l, je_l, th_l = free_wheel(w0_l, i0_l, u_l, g_l, lim_l, p, dt)
            wf_r, je_r, th_r = free_wheel(w0_r, i0_r, u_r, g_r, lim_r, p, dt)
            ij_l, ij_r = 1.0 / je_l, 1.0 / je_r
            k00, k01, k02, k11, k12, k22 = _inverse3(
                q1 + r * r * ij_l, q2, -q3, q1 + r * r * ij_r, q3, im + axle_x * axle_x * ii
            )
            # rolling end speeds without friction (push only) and their response W to it
            u_p, v_p, om_p = u_b + dt * px * im, v_b + dt * py * im, om + dt * pt * ii
            s_l, s_r, s_y = (
                u_p - om_p * b - r * wf_l,
                u_p + om_p * b - r * wf_r,
                v_p + om_p * axle_x,
            )
            a_l = wf_l + r * (k00 * s_l + k01 * s_r + k02 * s_y) * ij_l
            a_r = wf_r + r * (k01 * s_l + k11 * s_r + k12 * s_y) * ij_r
            w00 = (1.0 - r * r * k00 * ij_l) * ij_l
            w01 = -r * r * k01 * ij_l * ij_r
            w11 = (1.0 - r * r * k11 * ij_r) * ij_r
            inv_det = 1.0 / (w00 * w11 - w01 * w01)
            g_stop_l = -(w11 * a_l - w01 * a_r) * inv_det
            g_stop_r = -(w00 * a_r - w01 * a_l) * inv_det
            held, f_l, f_r, cx, cy = False, 0.0, 0.0, 0.0, 0.0
            # (quick reject of a stop that even the full caster drag cannot give)
            if abs(g_stop_l) <= reach and abs(g_stop_r) <= reach:
                held, f_l, f_r, cx, cy = full_stop(
                    g_stop_l, g_stop_r, t_c, t_c, a_x, a_x, -a_y, a_y, c_max
                )
            if not held:  # moving: kinetic drag along the caster's predicted velocity
                vc_x, vc_y = 0.5 * r * (a_l + a_r), 0.5 * (a_r - a_l) / a_y
                speed_c = math.sqrt(vc_x * vc_x + vc_y * vc_y)
                cx = -c_max * vc_x / max(speed_c, p[_CASTER_EPS_X])
                cy = -c_max * vc_y / max(speed_c, p[_CASTER_EPS_Y])
                dom = caster_x * cy * ii
                d_l, d_r = cx * im - dom * b, cx * im + dom * b
                d_y = cy * im + dom * axle_x
                a_l += r * (k00 * d_l + k01 * d_r + k02 * d_y) * ij_l
                a_r += r * (k01 * d_l + k11 * d_r + k12 * d_y) * ij_r
                f_l, f_r = wheel_friction(a_l, a_r, w00, w01, w11, t_c, t_c)

            # tyre impulses with friction and caster, projected on the friction circles
            u_p += cx * im
            v_p += cy * im
            om_p += caster_x * cy * ii
            s_l = u_p - om_p * b - r * (wf_l + f_l * ij_l)
            s_r = u_p + om_p * b - r * (wf_r + f_r * ij_r)
            s_y = v_p + om_p * axle_x
            imp_l = -(k00 * s_l + k01 * s_r + k02 * s_y)
            imp_r = -(k01 * s_l + k11 * s_r + k12 * s_y)
            imp_y = -(k02 * s_l + k12 * s_r + k22 * s_y)
            limit = p[_TRACTION] * dt
            saturated = 0.0
            imp_yl, imp_yr = 0.5 * imp_y, 0.5 * imp_y
            norm = math.sqrt(imp_l * imp_l + imp_yl * imp_yl)
            if norm > limit:  # sliding tyre: the wheel spins on its own
                imp_l, imp_yl = imp_l * limit / norm, imp_yl * limit / norm
                f_l = min(t_c, max(-t_c, -(je_l * wf_l - r * imp_l)))
                saturated = 1.0
            norm = math.sqrt(imp_r * imp_r + imp_yr * imp_yr)
            if norm > limit:
                imp_r, imp_yr = imp_r * limit / norm, imp_yr * limit / norm
                f_r = min(t_c, max(-t_c, -(je_r * wf_r - r * imp_r)))
                saturated = 1.0
            imp_y = imp_yl + imp_yr

            w1_l = wf_l + (f_l - r * imp_l) * ij_l
            w1_r = wf_r + (f_r - r * imp_r) * ij_r
            wt_l = (1.0 - th_l) * w0_l + th_l * w1_l
            wt_r = (1.0 - th_r) * w0_r + th_r * w1_r
            iu_l = unlimited_current(wt_l, i0_l, u_l, p)
            iu_r = unlimited_current(wt_r, i0_r, u_r, p)
            if n_pass == MAX_MODE_PASSES:
                break  # the fallback solve
            want_l, new_lim_l = mode_of(iu_l, wt_l, p)
            want_r, new_lim_r = mode_of(iu_r, wt_r, p)
            g_l, ok_l, wm_l, wg_l = next_gain(g_l, want_l, wt_l, wm_l, wg_l, p)
            g_r, ok_r, wm_r, wg_r = next_gain(g_r, want_r, wt_r, wm_r, wg_r, p)
            if ok_l and ok_r and new_lim_l == lim_l and new_lim_r == lim_r:
                break
            if n_pass == MAX_MODE_PASSES - 1:
                # unsettled (near-massless wheels at the limit): solve once more without
                # the limit, whose back-EMF damping keeps the step bounded; the driver
                # then clips the end currents
                lim_l = lim_r = 0.0
            else:  # a limit seen on the other side moves to "unlimited" first
                lim_l = new_lim_l if new_lim_l * lim_l >= 0.0 else 0.0
                lim_r = new_lim_r if new_lim_r * lim_r >= 0.0 else 0.0

        # chassis force and torque (world frame) for pymunk
        f_x = (imp_l + imp_r + cx) / dt + px
        f_y = (imp_y + cy) / dt + py
        torque = (b * (imp_r - imp_l) + axle_x * imp_y + caster_x * cy) / dt + pt
        out_force[i, 0] = c * f_x - s * f_y
        out_force[i, 1] = s * f_x + c * f_y
        out_force[i, 2] = torque
        if integrate:
            integrate_chassis(body, out_force, i, im, ii, dt)

        # end and mid-step chassis velocity (psi frame), residual slips
        u_e = u_b + dt * f_x / mass
        v_e = v_b + dt * f_y / mass
        om_e = om + dt * torque / inertia
        diag[i, 3] = u_e - om_e * b - r * w1_l
        diag[i, 4] = u_e + om_e * b - r * w1_r
        diag[i, 5] = v_e + om_e * axle_x
        diag[i, 6] = max(diag[i, 6], saturated)
        u_m, v_m, om_m = 0.5 * (u_b + u_e), 0.5 * (v_b + v_e), 0.5 * (om + om_e)

        # wheel state and energy bookkeeping (docs/physics.md, "Energy")
        e_in = e_cu = e_gear = e_num = 0.0
        e_fr = -imp_l * (u_m - om_m * b - r * wt_l) - imp_r * (u_m + om_m * b - r * wt_r)
        e_fr -= imp_y * (v_m + om_m * axle_x) + cx * u_m + cy * (v_m + om_m * caster_x)
        res, ind, emf, j_w = p[_RES], p[_IND], p[_EMF], p[_J_W]
        limited = 0.0
        for j in range(2):
            left = j == 0
            u = u_l if left else u_r
            i0, w0, w1 = (i0_l, w0_l, w1_l) if left else (i0_r, w0_r, w1_r)
            wt, tht, fj = (wt_l, th_l, f_l) if left else (wt_r, th_r, f_r)
            g, lim = (g_l, lim_l) if left else (g_r, lim_r)
            if lim != 0.0:
                i_bar = i1 = lim * p[_I_MAX]
                u_eff = res * i_bar + emf * wt + ind * (i_bar - i0) / dt
                e_cu += res * i_bar * i_bar * dt + 0.5 * ind * (i_bar - i0) ** 2
                limited = 1.0
            else:
                i_ss = (u - emf * wt) / res
                i_bar = (1.0 - p[_PHI]) * i_ss + p[_PHI] * i0
                i_end = i_ss + (i0 - i_ss) * p[_DECAY]
                # beyond the limit only after an unsettled step: the driver clips it and
                # the magnetic energy it removes is lost in the driver (booked as copper)
                i1 = min(p[_I_MAX], max(-p[_I_MAX], i_end))
                u_eff = u
                di = i0 - i_ss
                e_cu += res * dt * (i_ss * i_ss + di * (2.0 * i_ss * p[_PHI] + di * p[_PHI2]))
                e_cu += 0.5 * ind * (i_end * i_end - i1 * i1)
            wheel[i, j] = w1
            wheel[i, 2 + j] = i1
            e_in += u_eff * i_bar * dt
            e_gear += (emf - g) * i_bar * wt * dt
            e_fr += p[_B_VISC] * wt * wt * dt - fj * wt
            e_num += (tht - 0.5) * j_w * (w1 - w0) ** 2
        if e_fr < 0.0:  # a wheel or the caster crossed zero speed within the step: the
            # friction's sign (of the step's end) met the mid-step speed, an artefact of
            # the scheme, booked as numerical so that no friction term creates energy
            e_num += e_fr
            e_fr = 0.0
        diag[i, 0] += e_in
        diag[i, 1] += e_cu
        diag[i, 2] += e_fr
        diag[i, 7] += e_gear
        diag[i, 8] += e_num
        diag[i, 9] += (px * u_m + py * v_m + pt * om_m) * dt
        diag[i, 10] = max(diag[i, 10], limited)


@numba.njit(cache=True)
def substeps(
    body: np.ndarray,
    wheel: np.ndarray,
    prm: np.ndarray,
    volts: np.ndarray,
    push: np.ndarray,
    dt: float,
    out_force: np.ndarray,
    diag: np.ndarray,
    n_substeps: int,
) -> None:
    """``n_substeps`` integrating :func:`substep` calls in one (a world without contacts)."""
    for _ in range(n_substeps):
        substep(body, wheel, prm, volts, push, dt, out_force, diag, True)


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
