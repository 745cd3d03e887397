"""Model-reference adaptive velocity loop (MRAC): the classical rival of the neural adaptation.

The outer level is the paper agent's (:class:`agents.paper.TwoLevelController`: tracking
law, curvature-preserving saturation). The velocity level replaces PID + network by direct
MRAC, one loop per mode (common ``v``, differential ``w``), as in Ioannou & Sun, *Robust
Adaptive Control* (1996), sec. 6.2 (scalar plant, unknown ``a`` and ``b``, known sign of
``b``):

* plant, per mode: ``x' = -a x + b (u - d(x))`` with ``a, b > 0`` unknown; their nominal
  values are the first-order model of :class:`agents.mpc_model.ModeModel`
  (``a = 1 / tau``, ``b = K / tau``), the same one the PID gains come from;
* reference model: ``x_m' = (r - x_m) / tau_m + r'`` with ``tau_m = scale tau``
  (``scale`` = ``closed_loop_scale``, as the IMC-PID's ``lambda / tau``), driven by the
  command ``r = v_c`` or ``w_c`` and its causal derivative ``r'`` (the outer level's
  low-passed ``deta_c``, the signal the paper's network gets), discretised with ``r, r'``
  held over a step: it follows ramps without lag, and decays errors with ``tau_m``;
* control: ``u = theta . phi`` with ``phi = [x, r, r', f(x), 1]`` (``x, r`` normalised by
  the speed limits, ``r'`` by the limit over ``tau``, ``f`` the smoothed friction sign of
  the mode); ``theta`` starts at the nominal model-matching values
  ``[(1 - tau / tau_m) / K, tau / (tau_m K), tau / K, u_res, 0]`` (in volts per
  normalised unit), so the nominal robot follows the reference model from the first step;
* adaptation (normalised gradient with sigma-modification towards the nominal values):
  ``theta <- theta - dt (gamma V_max e phi / (1 + |phi|^2) + sigma (theta - theta_0))``,
  ``e = (x - x_m) / s`` and ``phi`` the regressor that produced ``x``; it pauses while a
  wheel saturates (the plant then does not see ``u``).

Wheel voltages: ``U_l = U_v - U_w``, ``U_r = U_v + U_w``, clipped to ``V_max``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from agents.base import AgentContext, AgentTrace
from agents.mpc_model import FRICTION_SMOOTHING_RADPS, ModeModel
from agents.paper import PaperAgentConfig, TwoLevelController

_MIX = np.array([[1.0, 1.0], [-1.0, 1.0]])  # modes [U_v, U_w] -> wheels [U_l, U_r]


@dataclass(frozen=True)
class MRACConfig:
    """Settings of the adaptive velocity loop.

    Attributes:
        closed_loop_scale: ``tau_m / tau`` of the reference model (per mode).
        gamma: Adaptation gain [1/s] (normalised units).
        sigma: Leakage towards the nominal parameters [1/s].
        outer: The outer level's settings (law and gains; its velocity loop and
            feed-forward fields are not used).
    """

    closed_loop_scale: float = 0.7
    gamma: float = 50.0
    sigma: float = 0.01
    outer: PaperAgentConfig = field(default_factory=PaperAgentConfig)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.closed_loop_scale) and self.closed_loop_scale > 0):
            raise ValueError(
                f"MRACConfig.closed_loop_scale must be > 0, got {self.closed_loop_scale!r}"
            )
        for name in ("gamma", "sigma"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"MRACConfig.{name} must be finite and >= 0, got {value!r}")


class MRACVelocityLoop:
    """Batched two-mode MRAC: ``[v_c, w_c]`` and measured ``[v, w]`` in, wheel volts out.

    Args:
        model: Nominal first-order model of the modes.
        config: Settings.
        n_envs: Number of robots.
        control_dt: Control period [s].
        v_max: Voltage limit [V].
        speed_scale: ``[v, w]`` normalisation [m/s, rad/s] (the speed limits).
    """

    def __init__(
        self,
        model: ModeModel,
        config: MRACConfig,
        n_envs: int,
        control_dt: float,
        v_max: float,
        speed_scale: tuple[float, float],
    ) -> None:
        self.model, self.cfg, self.dt, self.v_max = model, config, control_dt, v_max
        self.scale = np.array(speed_scale, dtype=float)
        tau = np.array([model.tau_v, model.tau_w])
        gain = np.array([model.k_v, model.k_w])
        tau_m = config.closed_loop_scale * tau
        self.alpha = np.exp(-control_dt / tau_m)
        self.tau_m = tau_m
        self.accel_scale = self.scale / tau  # [m/s^2, rad/s^2]: a step in tau
        theta0 = np.stack(
            [(1.0 - tau / tau_m) / gain * self.scale, tau / (tau_m * gain) * self.scale,
             self.accel_scale * tau / gain, np.full(2, model.u_res), np.zeros(2)], axis=-1,
        )  # fmt: skip
        self.theta0 = theta0  # (2 modes, 5)
        self.theta = np.repeat(theta0[None], n_envs, axis=0)
        self.x_m = np.zeros((n_envs, 2))
        self.phi_prev = np.zeros((n_envs, 2, 5))
        self.adapt = np.zeros(n_envs, dtype=bool)  # a previous unsaturated step exists
        self.fresh = np.ones(n_envs, dtype=bool)

    def reset(self, mask: np.ndarray) -> None:
        """Restart the masked robots: nominal parameters, model state from the next sample."""
        self.theta[mask] = self.theta0
        self.adapt[mask] = False
        self.fresh[mask] = True

    def _friction(self, eta: np.ndarray) -> np.ndarray:
        r, b = self.model.radius_m, self.model.half_track_m
        s_l = np.tanh((eta[:, 0] - b * eta[:, 1]) / r / FRICTION_SMOOTHING_RADPS)
        s_r = np.tanh((eta[:, 0] + b * eta[:, 1]) / r / FRICTION_SMOOTHING_RADPS)
        return np.stack([0.5 * (s_l + s_r), 0.5 * (s_r - s_l)], axis=1)

    def __call__(
        self, eta_c: np.ndarray, deta_c: np.ndarray, eta: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One step: ``(u, saturated, x_m)``: volts (N, 2), (N,) bool, model state (N, 2).

        Args:
            eta_c: (N, 2) command ``r`` [m/s, rad/s].
            deta_c: (N, 2) its causal derivative [m/s^2, rad/s^2].
            eta: (N, 2) measured ``[v, w]``.
        """
        cfg = self.cfg
        self.x_m[self.fresh] = eta[self.fresh]
        self.fresh[:] = False
        err = (eta - self.x_m) / self.scale  # (N, 2)
        if cfg.gamma > 0 or cfg.sigma > 0:
            phi = self.phi_prev
            norm = 1.0 + np.einsum("nmk,nmk->nm", phi, phi)
            grad = cfg.gamma * self.v_max * (err / norm)[..., None] * phi
            step = self.dt * (grad + cfg.sigma * (self.theta - self.theta0))
            self.theta -= np.where(self.adapt[:, None, None], step, 0.0)
        phi = np.stack(
            [
                eta / self.scale,
                eta_c / self.scale,
                deta_c / self.accel_scale,
                self._friction(eta),
                np.ones_like(eta),
            ],
            axis=-1,
        )
        modes = np.einsum("nmk,nmk->nm", self.theta, phi)
        total = modes @ _MIX
        u = np.clip(total, -self.v_max, self.v_max)
        saturated = np.any(u != total, axis=1)
        self.phi_prev = phi
        self.adapt = ~saturated
        x_m = self.x_m.copy()
        # x_m' = (r - x_m) / tau_m + r' with r, r' held over the step
        self.x_m = self.alpha * self.x_m + (1.0 - self.alpha) * (eta_c + self.tau_m * deta_c)
        return u, saturated, x_m


class MRACAgent(TwoLevelController):
    """The paper's outer law on an MRAC velocity loop (no PID, no network).

    Args:
        context: Env metadata (:meth:`AgentContext.from_env`).
        config: Settings (default :class:`MRACConfig`).
        record_trace: Keep the last step's :class:`~agents.base.AgentTrace`.
    """

    def __init__(
        self, context: AgentContext, config: MRACConfig | None = None, record_trace: bool = False
    ) -> None:
        self.mrac_cfg = config or MRACConfig()
        outer = replace(self.mrac_cfg.outer, velocity_loop="pid", feedforward="none")
        super().__init__(context, outer, record_trace)
        self.mode_model = ModeModel.from_robot(context.robot)
        self.loop: MRACVelocityLoop | None = None

    def _allocate(self, n: int) -> None:
        super()._allocate(n)
        self.pid = None  # the MRAC loop replaces it
        self.loop = MRACVelocityLoop(self.mode_model, self.mrac_cfg, n, self.ctx.control_dt,
                                     self.ctx.v_max, (self.top, self.w_max))  # fmt: skip

    def _episode_start(self, mask: np.ndarray) -> None:
        super()._episode_start(mask)
        if self.loop is not None:
            self.loop.reset(mask)

    def inner(self, eta_c: np.ndarray, deta_c: np.ndarray, eta: np.ndarray) -> AgentTrace:
        """The velocity level: MRAC on ``eta_c - eta``."""
        if self.loop is None:  # predict allocates it before the first step
            raise RuntimeError("MRACAgent.inner called before _allocate")
        u, saturated, _ = self.loop(eta_c, deta_c, eta)
        return AgentTrace(u=u, eta_c=eta_c, deta_c=deta_c, saturated=saturated)
