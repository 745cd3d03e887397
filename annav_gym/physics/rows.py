"""The per-robot parameter row of the dynamics kernel, derived from :class:`RobotParams`.

Derived per-robot constants live in one float64 row (:data:`core.PARAM_FIELDS
<annav_gym.physics.core.PARAM_FIELDS>`) built by :func:`derive_row`, so a mid-episode
parameter change is one row update.
"""

from __future__ import annotations

import math

import numpy as np

from annav_gym.params import RobotParams
from annav_gym.physics.core import CASTER_SPEED_EPS, N_PARAMS, PARAM_FIELDS


def derive_row(params: RobotParams, dt: float) -> np.ndarray:
    """Per-robot constant row for the substep kernel (depends on ``dt``) [SI units]."""
    c, w, m = params.chassis, params.wheel, params.motor
    x = m.resistance_ohm * dt / m.inductance_h if m.inductance_h > 0 else math.inf
    finite = math.isfinite(x)
    r = w.radius_m
    caster_drag = c.caster_rolling_resistance * params.caster_load_n
    caster_x = c.caster_offset_m - c.com_offset_m
    # inertia the caster's drag acts on, rolling: forward the mass, sideways the yaw
    # inertia about the axle seen at the caster's lever arm (wheels left out: a bound)
    m_side = (c.yaw_inertia_kgm2 + c.mass_kg * c.com_offset_m**2) / c.caster_offset_m**2
    values = {
        "mass": c.mass_kg,
        "inertia": c.yaw_inertia_kgm2,
        "radius": r,
        "half_track": 0.5 * w.track_m,
        "axle_x": -c.com_offset_m,
        "caster_x": caster_x,
        "caster_arm": c.caster_offset_m,
        "v_max": m.voltage_max_v,
        "resistance": m.resistance_ohm,
        "inductance": m.inductance_h,
        "emf_gain": m.back_emf_v_s_per_rad * m.gear_ratio,
        "torque_gain": m.torque_constant_nm_per_a * m.gear_ratio,
        "eta": m.gear_efficiency,
        "phi": -math.expm1(-x) / x if finite else 0.0,
        "phi2": -math.expm1(-2.0 * x) / (2.0 * x) if finite else 0.0,
        "decay": math.exp(-x) if finite else 0.0,
        "i_max": m.current_limit_a,
        "j_w": params.wheel_inertia_total_kgm2,
        "b_visc": m.viscous_friction_nms,
        "tau_c": params.wheel_coulomb_torque_nm,
        "caster_drag": caster_drag,
        "caster_eps_x": max(CASTER_SPEED_EPS, 2.0 * caster_drag * dt / c.mass_kg),
        "caster_eps_y": max(CASTER_SPEED_EPS, 2.0 * caster_drag * dt / m_side),
        "traction_max": params.max_traction_force_n,
    }
    # theta-method weight: trapezoidal unless the step exceeds 2 J_w / d_max (d_max the
    # largest linear damping of the wheel: back-EMF through the gear back-driven)
    d_max = (m.torque_constant_nm_per_a * m.gear_ratio / m.gear_efficiency) * (
        1.0 - values["phi"]
    ) * values["emf_gain"] / m.resistance_ohm + m.viscous_friction_nms
    j_w = values["j_w"]
    values["theta"] = 0.5 if j_w >= 0.5 * d_max * dt else 1.0 - j_w / (d_max * dt)
    if len(values) != N_PARAMS:
        raise RuntimeError(f"derive_row sets {sorted(values)}, the kernel reads {PARAM_FIELDS}")
    return np.array([values[name] for name in PARAM_FIELDS])  # (one call, in kernel order)
