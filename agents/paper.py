"""The paper's two-level controller and its ablations, as :class:`~agents.base.Agent` s.

Dragoicea, Dumitrache & Constantin, figure 1, top to bottom, once per control step:

1. **Outer level (kinematics).** The tracking error ``e_p`` (eq. 2, read from the
   observation) and the reference velocities ``eta_r`` give the velocity command
   ``eta_c = [v_c, w_c]`` by the tracking law (eq. 6, or Kanayama's 1990 original),
   scaled down preserving curvature to what the motors can deliver.
2. **Inner level (velocity).** ``u = [U_l, U_r] = U_fb + U_ff``: ``U_fb`` from the PID on
   ``eta_c - eta`` (:mod:`agents.pid`), ``U_ff`` from the network that learns the inverse
   dynamics online by feedback-error learning (:mod:`agents.neural_ff`): its inputs are
   ``eta_c`` and its causal derivative (optionally the measured ``eta``), its error signal
   ``U_fb``; learning pauses while a wheel saturates.

:class:`KanayamaPIDNeuralAgent` is the paper; :class:`KanayamaPIDAgent` drops the network;
:class:`KanayamaIdealAgent` drops the whole velocity loop and inverts the nominal motor
model statically (the "perfect velocity tracking" assumption the paper avoids), a
kinematic reference run. All are batched over ``n_envs`` robots and keep per-robot state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from agents.base import AgentContext, as_batch
from agents.kanayama import (
    KanayamaGains,
    PaperGains,
    kanayama_law,
    lyapunov_kanayama,
    lyapunov_paper,
    paper_law,
    saturate_velocity,
)
from agents.neural_ff import NeuralFeedforward, NeuralFFConfig
from agents.pid import PIDGains, VelocityPID


@dataclass(frozen=True)
class NeuralSettings:
    """The feed-forward network of :class:`KanayamaPIDNeuralAgent`.

    Attributes:
        hidden: Hidden tanh units.
        learning_rate: Feedback-error learning rate.
        leakage: Sigma-modification weight decay.
        init_std: Std of the random hidden-layer initialisation.
        seed: Seed of that initialisation.
        use_measured_eta: Also feed the measured ``[v, w]``.
        warm: Keep learning across episodes (True) or restart from the initial weights
            at every episode start ("cold").
        accel_scale: Input scales of ``[dv_c, dw_c]`` [m/s^2, rad/s^2].
        normalized: Normalised learning step (see :class:`agents.neural_ff.NeuralFFConfig`).
    """

    hidden: int = 16
    learning_rate: float = 0.2
    leakage: float = 1e-3
    init_std: float = 0.5
    seed: int = 0
    use_measured_eta: bool = False
    warm: bool = True
    accel_scale: tuple[float, float] = (0.3, 1.0)
    normalized: bool = True


@dataclass(frozen=True)
class PaperAgentConfig:
    """Settings shared by the paper agent and its ablations.

    Attributes:
        law: ``"paper"`` (eq. 6) or ``"kanayama"`` (Kanayama et al. 1990).
        paper_gains: ``K = [k1, k2, k3]`` of eq. 6.
        kanayama_gains: ``[Kx, Ky, Kth]`` of the original law.
        speed_margin: Fraction of the nominal top speed the outer law may command.
        pid_closed_loop_scale: ``lambda / tau`` of the IMC-PID design.
        accel_filter_s: Time constant of the low-pass on the causal derivative of
            ``eta_c`` [s].
        neural: Network settings (only the neural agent uses them).
    """

    law: Literal["paper", "kanayama"] = "paper"
    paper_gains: PaperGains = field(default_factory=PaperGains)
    kanayama_gains: KanayamaGains = field(default_factory=KanayamaGains)
    speed_margin: float = 0.9
    pid_closed_loop_scale: float = 1.0
    accel_filter_s: float = 0.1
    neural: NeuralSettings = field(default_factory=NeuralSettings)

    def __post_init__(self) -> None:
        if self.law not in ("paper", "kanayama"):
            raise ValueError(
                f"PaperAgentConfig.law must be 'paper' or 'kanayama', got {self.law!r}"
            )
        if not (0 < self.speed_margin <= 1):
            raise ValueError(
                f"PaperAgentConfig.speed_margin must be in (0, 1], got {self.speed_margin!r}"
            )
        if not (math.isfinite(self.accel_filter_s) and self.accel_filter_s >= 0):
            raise ValueError(
                f"PaperAgentConfig.accel_filter_s must be >= 0 s, got {self.accel_filter_s!r}"
            )


class KanayamaIdealAgent:
    """Outer tracking law with a static inverse of the nominal motor model (no feedback).

    Args:
        context: Env metadata (:meth:`AgentContext.from_env`).
        config: Settings.
        record_trace: Keep a per-step trace of internals in :attr:`trace`.
    """

    def __init__(
        self,
        context: AgentContext,
        config: PaperAgentConfig | None = None,
        record_trace: bool = False,
    ) -> None:
        self.ctx, self.cfg = context, config or PaperAgentConfig()
        self.cols = context.columns("e_x", "e_y", "e_theta", "v_r", "w_r", "v", "w")
        rob = context.robot
        self.top = self.cfg.speed_margin * rob.top_speed_mps
        self.track = rob.wheel.track_m
        self.w_max = 2.0 * self.top / self.track
        self.record_trace = record_trace
        self.trace: list[dict[str, np.ndarray]] = []
        self.n_envs = 0

    # ---------------------------------------------------------------- state
    def _allocate(self, n: int) -> None:
        self.n_envs = n
        self.eta_c_prev = np.zeros((n, 2))
        self.deta_c = np.zeros((n, 2))
        self.started = np.zeros(n, dtype=bool)

    def _episode_start(self, mask: np.ndarray) -> None:
        self.started[mask] = False
        self.deta_c[mask] = 0.0

    def reset(self) -> None:
        """Forget all per-episode state."""
        if self.n_envs:
            self._episode_start(np.ones(self.n_envs, dtype=bool))
        self.trace.clear()

    # ---------------------------------------------------------------- levels
    def outer(self, obs: np.ndarray) -> np.ndarray:
        """``eta_c`` (N, 2): the tracking law, then curvature-preserving saturation."""
        e, eta_r = obs[:, self.cols[:3]], obs[:, self.cols[3:5]]
        if self.cfg.law == "paper":
            eta_c = paper_law(e, eta_r, self.cfg.paper_gains)
        else:
            eta_c = kanayama_law(e, eta_r, self.cfg.kanayama_gains)
        return saturate_velocity(eta_c, self.top, self.w_max, self.track, self.top)

    def lyapunov(self, obs: np.ndarray) -> np.ndarray:
        """The law's Lyapunov function (eq. 7, or Kanayama's) at the observed error (N,)."""
        e = obs[:, self.cols[:3]]
        if self.cfg.law == "paper":
            return lyapunov_paper(e, self.cfg.paper_gains)
        return lyapunov_kanayama(e, self.cfg.kanayama_gains)

    def _derivative(self, eta_c: np.ndarray) -> np.ndarray:
        """Causal, low-passed time derivative of ``eta_c``."""
        dt, tau = self.ctx.control_dt, self.cfg.accel_filter_s
        raw = (eta_c - self.eta_c_prev) / dt
        raw[~self.started] = 0.0
        self.deta_c += (dt / (tau + dt)) * (raw - self.deta_c)
        self.eta_c_prev = eta_c
        self.started[:] = True
        return self.deta_c

    def inner(
        self, eta_c: np.ndarray, deta_c: np.ndarray, eta: np.ndarray
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Wheel voltages for ``eta_c``: here the static nominal inverse."""
        rob = self.ctx.robot
        m, r, b = rob.motor, rob.wheel.radius_m, 0.5 * rob.wheel.track_m
        omega = np.stack([eta_c[:, 0] - b * eta_c[:, 1], eta_c[:, 0] + b * eta_c[:, 1]], 1) / r
        torque = (rob.back_emf_damping_nms + m.viscous_friction_nms) * omega
        torque += rob.resisting_torque_nm * np.tanh(omega / 0.1)
        u = (
            torque
            * m.resistance_ohm
            / (m.gear_efficiency * m.gear_ratio * m.torque_constant_nm_per_a)
        )
        u = np.clip(u, -self.ctx.v_max, self.ctx.v_max)
        return u, {"u_ff": u}

    # ---------------------------------------------------------------- API
    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """SB3-style predict (see :class:`agents.base.Agent`)."""
        obs, single = as_batch(observation, len(self.ctx.obs_index))
        if obs.shape[0] != self.n_envs:
            self._allocate(obs.shape[0])
        if episode_start is not None:
            mask = np.asarray(episode_start, dtype=bool).reshape(-1)
            if mask.shape != (obs.shape[0],):
                raise ValueError(
                    f"episode_start must have one entry per observation ({obs.shape[0]}), "
                    f"got shape {np.shape(episode_start)}"
                )
            if mask.any():
                self._episode_start(mask)
        eta_c = self.outer(obs)
        deta_c = self._derivative(eta_c)
        u, parts = self.inner(eta_c, deta_c, obs[:, self.cols[5:7]])
        if self.record_trace:
            self.trace.append(
                {
                    "eta_c": eta_c.copy(),
                    "deta_c": deta_c.copy(),
                    "lyapunov": self.lyapunov(obs),
                    "u": u.copy(),
                    **parts,
                }
            )
        return (u[0] if single else u), None


class KanayamaPIDAgent(KanayamaIdealAgent):
    """Outer tracking law + PID velocity loop (the paper without the network)."""

    def _allocate(self, n: int) -> None:
        super()._allocate(n)
        gains = PIDGains.from_robot(
            self.ctx.robot, self.ctx.control_dt, self.cfg.pid_closed_loop_scale
        )
        self.pid = VelocityPID(gains, n, self.ctx.control_dt, self.ctx.v_max)

    def _episode_start(self, mask: np.ndarray) -> None:
        super()._episode_start(mask)
        self.pid.reset(mask)

    def feedforward(
        self, eta_c: np.ndarray, deta_c: np.ndarray, eta: np.ndarray
    ) -> np.ndarray | None:
        """Feed-forward wheel voltages (none here)."""
        return None

    def inner(
        self, eta_c: np.ndarray, deta_c: np.ndarray, eta: np.ndarray
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """``u = sat(U_fb + U_ff)``."""
        u_ff = self.feedforward(eta_c, deta_c, eta)
        u_fb, u, saturated = self.pid(eta_c, eta, u_ff)
        self.learn(u_fb, saturated)
        parts = {"u_fb": u_fb, "saturated": saturated}
        if u_ff is not None:
            parts["u_ff"] = u_ff
        return u, parts

    def learn(self, u_fb: np.ndarray, saturated: np.ndarray) -> None:
        """Online learning step (none here)."""


class KanayamaPIDNeuralAgent(KanayamaPIDAgent):
    """The paper: outer law + PID + online neural inverse dynamics, ``u = U_fb + U_ff``."""

    def _allocate(self, n: int) -> None:
        super()._allocate(n)
        ns = self.cfg.neural
        scales = [self.top, self.w_max, *ns.accel_scale]
        if ns.use_measured_eta:
            scales += [self.top, self.w_max]
        config = NeuralFFConfig(
            n_inputs=len(scales),
            input_scale=tuple(scales),
            output_scale=self.ctx.v_max,
            hidden=ns.hidden,
            learning_rate=ns.learning_rate,
            leakage=ns.leakage,
            init_std=ns.init_std,
            seed=ns.seed,
            normalized=ns.normalized,
        )
        self.net = NeuralFeedforward(config, n)

    def _episode_start(self, mask: np.ndarray) -> None:
        super()._episode_start(mask)
        if not self.cfg.neural.warm:
            self.net.reset(mask)

    def feedforward(self, eta_c: np.ndarray, deta_c: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """``U_ff`` from the network on the desired signals."""
        parts = [eta_c, deta_c, eta] if self.cfg.neural.use_measured_eta else [eta_c, deta_c]
        return self.net.forward(np.concatenate(parts, axis=1))

    def learn(self, u_fb: np.ndarray, saturated: np.ndarray) -> None:
        """Feedback-error learning: ``U_fb`` is the error signal; pauses when saturated."""
        self.net.update(u_fb, ~saturated)
