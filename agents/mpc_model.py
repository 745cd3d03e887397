"""The nonlinear MPC's prediction model and its NLP, built once per setting with CasADi.

**Prediction model** (from the *nominal* :class:`~annav_gym.params.RobotParams`, as
:mod:`agents.pid` derives its gains). State ``[x, y, theta, v, w]`` in the robot frame of
the current step, input the wheel voltages ``[U_l, U_r]`` (zero-order hold over one MPC
step), modes ``U_v = (U_l + U_r) / 2``, ``U_w = (U_r - U_l) / 2``::

    x' = v cos theta,  y' = v sin theta,  theta' = w
    v' = (K_v (U_v - u_res f_v) - v) / tau_v
    w' = (K_w (U_w - u_res f_w) - w) / tau_w

with the first-order gains and time constants of the rolling robot (:class:`ModeModel`,
the same formulas as :meth:`agents.pid.PIDGains.from_robot`), the voltage ``u_res`` that
balances the constant resisting torque of a wheel and ``f_v = (s_l + s_r) / 2``,
``f_w = (s_r - s_l) / 2`` with ``s = tanh(omega / omega_s)`` a smoothed sign of each wheel
speed (``omega_s`` = :data:`FRICTION_SMOOTHING_RADPS`; smooth so the NLP stays
differentiable). The armature lag ``L / R`` (about 1 ms) is neglected. One RK4 step per MPC
step integrates it (``tau_v`` is about 1.3 MPC steps of 0.05 s: RK4 is stable and accurate
there).

**NLP** (multiple shooting): variables ``X_0..X_N`` and ``U_0..U_(N-1)``; parameters the
measured state, the reference poses and wheel voltages at the knots and the previous
command. Cost, summed over the knots ``k = 1..N`` (the last one ``terminal_scale`` times)::

    q_pos |p_k - p_r,k|^2 + q_heading (theta_k - theta_r,k)^2
    + q_speed ((v_k - v_r,k)^2 + (b (w_k - w_r,k))^2)
    + r_volt |(U_k-1 - U_r,k-1) / V_max|^2 + r_rate |(U_k-1 - U_k-2) / V_max|^2

where ``U_r`` is the steady-state (model-inverse) voltage of the reference velocities, so
the voltage weight regularises without biasing the tracking. Constraints: ``|U| <= V_max``
(bounds) and the wheel rim speeds ``|v -/+ b w| <= speed_limit`` at the knots ``1..N``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from annav_gym.params import RobotParams

FRICTION_SMOOTHING_RADPS = 1.0
"""Wheel speed scale of the smoothed friction sign ``tanh(omega / omega_s)`` [rad/s]."""

N_STATE = 5
N_INPUT = 2


@dataclass(frozen=True)
class ModeModel:
    """First-order velocity dynamics of the nominal robot (SI units).

    Attributes:
        k_v: Common-mode gain, steady forward speed per volt [m/s/V].
        tau_v: Common-mode time constant [s].
        k_w: Differential-mode gain, steady yaw rate per volt [rad/s/V].
        tau_w: Differential-mode time constant [s].
        u_res: Voltage that balances one wheel's constant resisting torque [V].
        radius_m: Wheel radius [m].
        half_track_m: Half the wheel track ``b`` [m].
    """

    k_v: float
    tau_v: float
    k_w: float
    tau_w: float
    u_res: float
    radius_m: float
    half_track_m: float

    def __post_init__(self) -> None:
        for name in ("k_v", "tau_v", "k_w", "tau_w", "radius_m", "half_track_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"ModeModel.{name} must be finite and > 0, got {value!r}")
        if not (math.isfinite(self.u_res) and self.u_res >= 0):
            raise ValueError(f"ModeModel.u_res must be finite and >= 0 V, got {self.u_res!r}")

    @classmethod
    def from_robot(cls, robot: RobotParams) -> ModeModel:
        """The model of a (nominal) robot: the formulas of :mod:`agents.pid`."""
        m, w, c = robot.motor, robot.wheel, robot.chassis
        damping = robot.back_emf_damping_nms + m.viscous_friction_nms
        torque_per_volt = m.gear_efficiency * m.gear_ratio * m.torque_constant_nm_per_a
        torque_per_volt /= m.resistance_ohm
        gain = torque_per_volt / damping  # wheel speed per volt [rad/s/V]
        r, b = w.radius_m, 0.5 * w.track_m
        j_v = robot.wheel_inertia_total_kgm2 + 0.5 * c.mass_kg * r**2
        yaw = c.yaw_inertia_kgm2 + c.mass_kg * c.com_offset_m**2
        j_w = robot.wheel_inertia_total_kgm2 + yaw * r**2 / (2 * b**2)
        return cls(
            k_v=r * gain,
            tau_v=j_v / damping,
            k_w=r / b * gain,
            tau_w=j_w / damping,
            u_res=robot.resisting_torque_nm / torque_per_volt,
            radius_m=r,
            half_track_m=b,
        )

    def steady_voltages(self, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Wheel voltages ``(..., 2)`` that hold ``[v, w]`` at steady state [V]."""
        r, b = self.radius_m, self.half_track_m
        s_l = np.tanh((v - b * w) / r / FRICTION_SMOOTHING_RADPS)
        s_r = np.tanh((v + b * w) / r / FRICTION_SMOOTHING_RADPS)
        u_v = v / self.k_v + self.u_res * 0.5 * (s_l + s_r)
        u_w = w / self.k_w + self.u_res * 0.5 * (s_r - s_l)
        return np.stack([u_v - u_w, u_v + u_w], axis=-1)

    def casadi_ode(self, x: Any, u: Any) -> Any:
        """``dx/dt`` of the state ``x`` (5) under wheel voltages ``u`` (2) (CasADi SX/MX)."""
        import casadi as ca

        r, b = self.radius_m, self.half_track_m
        v, w, th = x[3], x[4], x[2]
        s_l = ca.tanh((v - b * w) / r / FRICTION_SMOOTHING_RADPS)
        s_r = ca.tanh((v + b * w) / r / FRICTION_SMOOTHING_RADPS)
        u_v, u_w = 0.5 * (u[0] + u[1]), 0.5 * (u[1] - u[0])
        dv = (self.k_v * (u_v - self.u_res * 0.5 * (s_l + s_r)) - v) / self.tau_v
        dw = (self.k_w * (u_w - self.u_res * 0.5 * (s_r - s_l)) - w) / self.tau_w
        return ca.vertcat(v * ca.cos(th), v * ca.sin(th), w, dv, dw)


@dataclass(frozen=True)
class NLPWeights:
    """Cost weights and solver settings of the MPC (everything that shapes the NLP).

    Attributes:
        horizon: Knots ``N``.
        step_s: MPC step [s] (the horizon covers ``N step_s``).
        q_pos: Position error weight [1/m^2].
        q_heading: Heading error weight [1/rad^2].
        q_speed: Velocity error weight [s^2/m^2] (rim speeds).
        r_volt: Weight of the voltage deviation from the reference's steady voltage.
        r_rate: Weight of the voltage change between steps.
        terminal_scale: Multiplier of the last knot's tracking terms.
        speed_limit_mps: Wheel rim speed limit [m/s].
        v_max: Voltage limit [V].
        solver: ``"sqp"`` (CasADi sqpmethod with qrqp) or ``"ipopt"``.
        max_iter: Iteration limit of the solver.
    """

    horizon: int
    step_s: float
    q_pos: float
    q_heading: float
    q_speed: float
    r_volt: float
    r_rate: float
    terminal_scale: float
    speed_limit_mps: float
    v_max: float
    solver: str
    max_iter: int


def _rk4(model: ModeModel, x: Any, u: Any, h: float) -> Any:
    f = model.casadi_ode
    k1 = f(x, u)
    k2 = f(x + 0.5 * h * k1, u)
    k3 = f(x + 0.5 * h * k2, u)
    k4 = f(x + h * k3, u)
    return x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)


@dataclass(frozen=True, eq=False)
class BuiltNLP:
    """A solver and its layout.

    Attributes:
        solver: The CasADi ``nlpsol`` function.
        rollout: ``(x0 (5), U (2, N)) -> X (5, N)``: the model simulated (for warm starts).
        lbx, ubx, lbg, ubg: Bounds on the variables and constraints.
        n_var: Number of variables (``X`` first, then ``U``, column-major).
    """

    solver: Any
    rollout: Any
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    n_var: int


@lru_cache(maxsize=16)
def build_nlp(model: ModeModel, w: NLPWeights) -> BuiltNLP:
    """The MPC's NLP for one model and one setting (cached: built once per process)."""
    import casadi as ca

    n, h = w.horizon, w.step_s
    x_var = ca.SX.sym("X", N_STATE, n + 1)
    u_var = ca.SX.sym("U", N_INPUT, n)
    x0 = ca.SX.sym("x0", N_STATE)
    ref = ca.SX.sym("ref", 5, n)  # x_r, y_r, theta_r, v_r, w_r at knots 1..N
    u_ref = ca.SX.sym("u_ref", N_INPUT, n)
    u_prev = ca.SX.sym("u_prev", N_INPUT)
    b = model.half_track_m
    cost: Any = 0
    g = [x_var[:, 0] - x0]
    for k in range(n):
        g.append(x_var[:, k + 1] - _rk4(model, x_var[:, k], u_var[:, k], h))
        xk, rk = x_var[:, k + 1], ref[:, k]
        scale = w.terminal_scale if k == n - 1 else 1.0
        track = w.q_pos * ((xk[0] - rk[0]) ** 2 + (xk[1] - rk[1]) ** 2)
        track += w.q_heading * (xk[2] - rk[2]) ** 2
        track += w.q_speed * ((xk[3] - rk[3]) ** 2 + (b * (xk[4] - rk[4])) ** 2)
        du = u_var[:, k] - (u_prev if k == 0 else u_var[:, k - 1])
        cost += scale * track
        cost += w.r_volt * ca.sumsqr((u_var[:, k] - u_ref[:, k]) / w.v_max)
        cost += w.r_rate * ca.sumsqr(du / w.v_max)
    for k in range(1, n + 1):  # rim speeds
        g.append(ca.vertcat(x_var[3, k] - b * x_var[4, k], x_var[3, k] + b * x_var[4, k]))
    n_eq = N_STATE * (n + 1)
    lbg = np.concatenate([np.zeros(n_eq), np.full(2 * n, -w.speed_limit_mps)])
    ubg = np.concatenate([np.zeros(n_eq), np.full(2 * n, w.speed_limit_mps)])
    variables = ca.vertcat(ca.vec(x_var), ca.vec(u_var))
    params = ca.vertcat(x0, ca.vec(ref), ca.vec(u_ref), u_prev)
    nlp = {"x": variables, "p": params, "f": cost, "g": ca.vertcat(*g)}
    opts: Any
    if w.solver == "ipopt":
        opts = {
            "ipopt.print_level": 0, "print_time": False, "ipopt.max_iter": w.max_iter,
            "ipopt.warm_start_init_point": "yes", "ipopt.sb": "yes",
        }  # fmt: skip
        solver = ca.nlpsol("mpc", "ipopt", nlp, opts)
    elif w.solver == "sqp":
        opts = {
            "qpsol": "qrqp", "qpsol_options": {"print_iter": False, "print_header": False,
                                               "error_on_fail": False},
            "print_header": False, "print_iteration": False, "print_status": False,
            "print_time": False, "max_iter": w.max_iter, "error_on_fail": False,
            "hessian_approximation": "exact", "convexify_strategy": "regularize",
        }  # fmt: skip
        solver = ca.nlpsol("mpc", "sqpmethod", nlp, opts)
    else:
        raise ValueError(f"solver must be 'sqp' or 'ipopt', got {w.solver!r}")
    n_x = N_STATE * (n + 1)
    lbx = np.concatenate([np.full(n_x, -np.inf), np.full(N_INPUT * n, -w.v_max)])
    ubx = np.concatenate([np.full(n_x, np.inf), np.full(N_INPUT * n, w.v_max)])
    # single-shooting simulation of the model for warm starts
    xs = ca.SX.sym("xs", N_STATE)
    us = ca.SX.sym("us", N_INPUT)
    step = ca.Function("step", [xs, us], [_rk4(model, xs, us, h)])
    rollout = step.mapaccum("rollout", n)
    return BuiltNLP(solver, rollout, lbx, ubx, lbg, ubg, n_x + N_INPUT * n)
