"""``SB3Agent``: a trained Stable-Baselines3 policy behind the :class:`~agents.base.Agent` API.

A saved policy is two files next to each other: ``<name>.zip`` (the SB3 model) and
``<name>.norm.npz`` (the observation normalisation of training: running mean and
variance, clip, epsilon: what SB3's ``VecNormalize`` applied). The policy acts in
``[-1, 1]``; the agent scales to volts. A *residual* policy also sees the paper agent's
voltages and adds to them (:mod:`agents.rl.residual`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.base import AgentContext, as_batch

ALGOS = ("ppo", "sac", "td3")


@dataclass(frozen=True)
class ObsNormalizer:
    """Observation normalisation ``clip((obs - mean) / sqrt(var + eps), -clip, clip)``.

    Attributes:
        mean: Running mean of the training observations.
        var: Running variance.
        clip: Clip bound.
        epsilon: Variance floor.
    """

    mean: np.ndarray
    var: np.ndarray
    clip: float = 10.0
    epsilon: float = 1e-8

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Normalise a batch (float32, as the policy was trained)."""
        out = np.clip((obs - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip, self.clip)
        return out.astype(np.float32)

    def save(self, path: Path) -> None:
        """Write ``path`` (.npz)."""
        np.savez(path, mean=self.mean, var=self.var, clip=self.clip, epsilon=self.epsilon)

    @classmethod
    def load(cls, path: Path) -> ObsNormalizer:
        """Read a file written by :meth:`save`."""
        with np.load(path) as d:
            return cls(d["mean"], d["var"], float(d["clip"]), float(d["epsilon"]))

    @classmethod
    def from_vec_normalize(cls, venv: Any) -> ObsNormalizer:
        """Freeze the statistics of an SB3 ``VecNormalize``."""
        rms = venv.obs_rms
        return cls(rms.mean.copy(), rms.var.copy(), float(venv.clip_obs), float(venv.epsilon))


def load_model(path: Path, algo: str | None = None) -> Any:
    """Load an SB3 model zip (algorithm from ``algo`` or the file name prefix)."""
    import stable_baselines3 as sb3

    algo = algo or next((a for a in ALGOS if Path(path).name.startswith(a)), None)
    if algo not in ALGOS:
        raise ValueError(f"cannot tell the algorithm of {path}; pass algo, one of {ALGOS}")
    cls: Any = {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]
    return cls.load(str(path), device="cpu")


def _single_thread_inference() -> None:
    """Use one torch thread: fastest for tiny MLPs, never oversubscribes shared cores."""
    import torch

    if torch.get_num_threads() != 1:
        torch.set_num_threads(1)


class SB3Agent:
    """An SB3 policy as an :class:`~agents.base.Agent` (volts out, raw observations in).

    Creating one sets torch to one intra-op thread in this process (see
    ``_single_thread_inference``).

    Args:
        context: Env metadata.
        model: The SB3 model (or a path to its zip).
        normalizer: Observation normalisation of training (default: read
            ``<zip stem>.norm.npz`` next to the model file).
        algo: Algorithm name when ``model`` is a path whose name does not tell it.
    """

    def __init__(
        self,
        context: AgentContext,
        model: Any,
        normalizer: ObsNormalizer | None = None,
        algo: str | None = None,
    ) -> None:
        if isinstance(model, (str, Path)):
            path = Path(model)
            if not path.exists():
                raise ValueError(f"no model file {path}")
            model = load_model(path, algo)
            if normalizer is None:
                norm_path = path.with_suffix("").with_suffix(".norm.npz")
                if norm_path.exists():
                    normalizer = ObsNormalizer.load(norm_path)
        self.ctx, self.model, self.normalizer = context, model, normalizer
        self.obs_dim = len(context.obs_index)
        expected = getattr(getattr(model, "observation_space", None), "shape", None)
        if expected is not None and tuple(expected) != (self.obs_dim,):
            raise ValueError(
                f"the policy expects observations of shape {tuple(expected)}, the env gives "
                f"({self.obs_dim},): build the env with the observation layout it was trained "
                "on (default TaskConfig)"
            )
        _single_thread_inference()

    def policy_input(self, obs: np.ndarray) -> np.ndarray:
        """What the network sees for a batch of env observations."""
        return self.normalizer(obs) if self.normalizer is not None else obs.astype(np.float32)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """SB3-style predict (see :class:`agents.base.Agent`)."""
        obs, single = as_batch(observation, self.obs_dim)
        action, _ = self.model.predict(self.policy_input(obs), deterministic=deterministic)
        u = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0) * self.ctx.v_max
        return (u[0] if single else u), None

    def reset(self) -> None:
        """Stateless policy: nothing to reset."""
