"""What each episode is: reference, start offset and perturbations, from env arguments.

Shared by the single and the vector environment, so that both interpret their arguments
and ``reset`` options identically and draw from the robot's generator in the same order.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from annav_gym.envs.randomization import RandomizationConfig, sample_episode
from annav_gym.perturbations import Perturbations
from annav_gym.trajectories import Trajectory, make_trajectory

RESET_OPTIONS = ("initial_offset", "perturbations", "trajectory")


def as_trajectory(trajectory: str | Trajectory, kwargs: dict[str, Any] | None = None) -> Trajectory:
    """A trajectory object from a family name (+ kwargs) or any object with ``sample``."""
    if isinstance(trajectory, str):
        return make_trajectory(trajectory, **(kwargs or {}))
    if not hasattr(trajectory, "sample"):
        raise ValueError(
            f"trajectory must be a name or an object with sample(t), got {trajectory!r}"
        )
    return trajectory


def as_offset(
    offset: Sequence[float] | np.ndarray, name: str = "initial_offset", nonnegative: bool = False
) -> np.ndarray:
    """``[dx m, dy m, dtheta rad]`` as a float array (``ValueError`` names the bad value)."""
    q0 = np.asarray(offset, dtype=np.float64)
    if q0.shape != (3,) or not np.all(np.isfinite(q0)) or (nonnegative and np.any(q0 < 0)):
        kind = "non-negative" if nonnegative else "finite"
        raise ValueError(
            f"{name} must be 3 {kind} numbers [dx m, dy m, dtheta rad], got {offset!r}"
        )
    return q0


class EpisodeSource:
    """Draws one robot's episode from the env arguments, ``reset`` options and its rng.

    Args:
        trajectory: Family name or trajectory object.
        trajectory_kwargs: Family parameters.
        perturbations: Perturbations of every episode (unless randomised).
        initial_offset: Start offset in the reference's start frame.
        initial_offset_jitter: Half-widths of a uniform random addition to the offset.
        randomize: Draw a new reference, offset and perturbations every episode.
        randomization: Ranges for ``randomize``.
    """

    def __init__(
        self,
        trajectory: str | Trajectory = "figure_eight",
        trajectory_kwargs: dict[str, Any] | None = None,
        perturbations: Perturbations | None = None,
        initial_offset: Sequence[float] = (0.0, 0.0, 0.0),
        initial_offset_jitter: Sequence[float] = (0.0, 0.0, 0.0),
        randomize: bool = False,
        randomization: RandomizationConfig | None = None,
    ) -> None:
        self.trajectory = as_trajectory(trajectory, trajectory_kwargs)
        if perturbations is not None and not isinstance(perturbations, Perturbations):
            raise ValueError(f"perturbations must be a Perturbations, got {perturbations!r}")
        self.perturbations = perturbations or Perturbations()
        self.initial_offset = as_offset(initial_offset)
        self.jitter = as_offset(initial_offset_jitter, "initial_offset_jitter", True)
        self.randomize = bool(randomize)
        self.randomization = randomization or RandomizationConfig()

    def draw(
        self, rng: np.random.Generator, options: dict[str, Any] | None
    ) -> tuple[Trajectory, np.ndarray, Perturbations]:
        """(trajectory, offset, perturbations) of the next episode."""
        options = dict(options or {})
        unknown = set(options) - set(RESET_OPTIONS)
        if unknown:
            raise ValueError(
                f"unknown reset options {sorted(unknown)}; allowed: {list(RESET_OPTIONS)}"
            )
        trajectory, offset, perturbations = self.trajectory, self.initial_offset, self.perturbations
        if self.randomize:
            trajectory, offset, perturbations = sample_episode(rng, self.randomization)
        elif self.jitter.any():
            offset = offset + rng.uniform(-self.jitter, self.jitter)
        if "trajectory" in options:
            trajectory = as_trajectory(options["trajectory"])
        if "initial_offset" in options:
            offset = as_offset(options["initial_offset"])
        if "perturbations" in options:
            perturbations = options["perturbations"]
            if not isinstance(perturbations, Perturbations):
                raise ValueError(f"perturbations must be a Perturbations, got {perturbations!r}")
        return trajectory, offset, perturbations
