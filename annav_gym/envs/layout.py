"""Named layout of the task kernel's per-robot output row and of the physics diagnostics.

The numba kernel :func:`annav_gym.envs.task.observe` writes one float64 row per robot:
true tracking error, reward terms, reward, lost flag and the true quantities that go to
``info`` (SI units). :class:`Out` names every column; :data:`OUT_GROUPS` names the
contiguous groups that become ``info`` arrays. Code outside the kernel reads the row only
through these names (the kernel itself uses the module-level ``int`` starts below, which
numba compiles in as literals).

The physics' diagnostics row (:data:`annav_gym.physics.core.DIAG_FIELDS`) is read here
through the names the physics exposes (:data:`DIAG_ENERGY_IN`, :data:`DIAG_SATURATED`).
"""

from __future__ import annotations

from enum import IntEnum

from annav_gym.physics.core import D


class Out(IntEnum):
    """Columns of the kernel's output row (true quantities, SI units)."""

    E_X = 0  # tracking error along the robot heading [m]
    E_Y = 1  # tracking error to the robot's left [m]
    E_THETA = 2  # heading error, wrapped [rad]
    R_POSITION = 3  # reward term in [0, 1]
    R_HEADING = 4  # reward term in [0, 1]
    R_EFFORT = 5  # reward term in [-1, 0]
    R_SMOOTHNESS = 6  # reward term in [-1, 0]
    REWARD = 7  # weighted sum of the four terms
    LOST = 8  # 1.0 when the position error exceeds lost_distance_m
    X = 9  # true axle pose [m, m, rad]
    Y = 10
    THETA = 11
    X_R = 12  # reference pose [m, m, rad]
    Y_R = 13
    THETA_R = 14
    V = 15  # true forward speed [m/s]
    W = 16  # true yaw rate [rad/s]
    V_R = 17  # reference speed [m/s]
    W_R = 18  # reference yaw rate [rad/s]
    SLIP_L = 19  # longitudinal slip of the left wheel [m/s]
    SLIP_R = 20  # longitudinal slip of the right wheel [m/s]
    SLIP_LAT = 21  # lateral slip velocity at the axle [m/s]
    OMEGA_L = 22  # true wheel speeds [rad/s]
    OMEGA_R = 23
    CURRENT_L = 24  # armature currents [A]
    CURRENT_R = 25
    U_L = 26  # command applied this step [V]
    U_R = 27


N_OUT = len(Out)
"""Length of the output row."""


def _cols(first: Out, last: Out) -> slice:
    return slice(int(first), int(last) + 1)


OUT_GROUPS: dict[str, slice] = {
    "e_p": _cols(Out.E_X, Out.E_THETA),
    "reward_terms": _cols(Out.R_POSITION, Out.R_SMOOTHNESS),
    "pose": _cols(Out.X, Out.THETA),
    "reference_pose": _cols(Out.X_R, Out.THETA_R),
    "eta": _cols(Out.V, Out.W),
    "eta_r": _cols(Out.V_R, Out.W_R),
    "wheel_slip_mps": _cols(Out.SLIP_L, Out.SLIP_LAT),
    "wheel_speeds_radps": _cols(Out.OMEGA_L, Out.OMEGA_R),
    "motor_currents_a": _cols(Out.CURRENT_L, Out.CURRENT_R),
    "applied_voltage_v": _cols(Out.U_L, Out.U_R),
}
"""``info`` name -> columns of the output row (each an ``info`` array)."""

OUT_SLICES: dict[str, tuple[int, int]] = {
    **{name: (int(s.start), int(s.stop)) for name, s in OUT_GROUPS.items()},
    "reward": (int(Out.REWARD), int(Out.REWARD) + 1),
    "lost": (int(Out.LOST), int(Out.LOST) + 1),
}
"""``(start, stop)`` of every group and of the scalar columns (kept for callers of v0)."""

REWARD_TERM_COLUMNS: dict[str, int] = {
    "position": int(Out.R_POSITION),
    "heading": int(Out.R_HEADING),
    "effort": int(Out.R_EFFORT),
    "smoothness": int(Out.R_SMOOTHNESS),
}
"""Reward term name -> column (the order of ``REWARD_TERMS``)."""

# Column starts as plain ints (the numba kernel's literals; fast numpy indices).
E_P = int(Out.E_X)
TERMS = int(Out.R_POSITION)
REWARD = int(Out.REWARD)
LOST = int(Out.LOST)
POSE = int(Out.X)
REF_POSE = int(Out.X_R)
ETA = int(Out.V)
ETA_R = int(Out.V_R)
SLIP = int(Out.SLIP_L)
OMEGA = int(Out.OMEGA_L)
CURRENT = int(Out.CURRENT_L)
VOLTS = int(Out.U_L)

DIAG_ENERGY_IN = D["energy_in_j"]
"""Diagnostics column: electrical energy drawn over the control step [J]."""
DIAG_SATURATED = D["saturated"]
"""Diagnostics column: > 0 when a wheel's traction saturated during the step."""
