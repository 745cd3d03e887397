"""The one agent interface of annav-gym, shaped like Stable-Baselines3's ``predict``.

Everything in ``benchmarks`` drives agents through :class:`Agent`. Its ``predict`` has the
signature of SB3's ``PolicyPredictor``, so SB3 tools such as
``stable_baselines3.common.evaluation.evaluate_policy`` accept our agents as they are, and
SB3 models can stand in for ours.

Agents read only the observation; what they need to know about the robot comes from
:class:`AgentContext`, built from the environment's public metadata (observation layout,
control period, voltage limit and the *nominal* robot the encoders assume), never from
hard-coded indices or the simulator's true state.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from annav_gym.params import RobotParams


@runtime_checkable
class Agent(Protocol):
    """A controller or policy: observation in, ``[U_l, U_r]`` volts out."""

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """Action(s) for one observation ``(obs_dim,)`` or a batch ``(n_envs, obs_dim)``.

        Args:
            observation: One observation or a batch.
            state: Recurrent state (SB3 convention); our stateful agents keep their own
                per-environment state and return ``None``.
            episode_start: ``(n_envs,)`` bools: which environments start a new episode
                with this observation (their per-episode state is reset first).
            deterministic: Ignored by deterministic controllers.

        Returns:
            ``(action, state)`` with action of shape ``(2,)`` or ``(n_envs, 2)``.
        """
        ...

    def reset(self) -> None:
        """Forget all per-episode state (all environments)."""
        ...


@dataclass(frozen=True)
class AgentContext:
    """What an agent may know about the task: public env metadata only.

    Attributes:
        obs_index: Observation name -> index.
        control_dt: Control period [s].
        v_max: Supply voltage limit [V].
        robot: The nominal robot (what the encoders and model-based designs assume).
    """

    obs_index: dict[str, int]
    control_dt: float
    v_max: float
    robot: RobotParams

    @classmethod
    def from_env(cls, env: Any) -> AgentContext:
        """Read the context of an annav-gym env (wrapped or not, single or vector)."""
        base: Any = env.unwrapped if hasattr(env, "unwrapped") else env
        try:
            return cls(
                obs_index=dict(base.obs_index),
                control_dt=float(base.control_dt),
                v_max=float(base.v_max),
                robot=base.nominal,
            )
        except AttributeError as exc:
            raise ValueError(
                f"{env!r} is not an annav-gym environment (needs obs_index, control_dt, "
                "v_max and nominal)"
            ) from exc

    def columns(self, *names: str) -> np.ndarray:
        """Indices of the named observation entries (``ValueError`` lists valid names)."""
        missing = [n for n in names if n not in self.obs_index]
        if missing:
            raise ValueError(f"observation has no {missing}; available: {sorted(self.obs_index)}")
        return np.array([self.obs_index[n] for n in names])


def as_batch(observation: np.ndarray, obs_dim: int) -> tuple[np.ndarray, bool]:
    """``(n_envs, obs_dim)`` float64 view of the observation and whether it was single.

    ``ValueError`` for a wrong shape or a non-finite value (which would travel on into
    the agent's state).
    """
    obs = np.asarray(observation, dtype=np.float64)
    single = obs.ndim == 1
    if single:
        obs = obs[None]
    if obs.ndim != 2 or obs.shape[1] != obs_dim:
        raise ValueError(
            f"observation must have shape ({obs_dim},) or (n_envs, {obs_dim}), "
            f"got {np.shape(observation)}"
        )
    if not np.isfinite(obs).all():
        bad = sorted({int(j) for j in np.argwhere(~np.isfinite(obs))[:, 1]})
        raise ValueError(f"observation must be finite; columns {bad} are not")
    return obs, single
