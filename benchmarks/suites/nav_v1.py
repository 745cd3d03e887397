"""Suite ``nav-v1`` (frozen): navigation among obstacles at three difficulty levels.

Each episode's map is drawn from its seed (``annav/Navigation-v0``, BARN-like levels of
:mod:`annav_gym.nav.maps`), so seed ``k`` is the same map for every agent. The paper's
parametric perturbations (payload, motor wear, low friction) act on the medium level, and
one scenario adds moving obstacles. Changing a scenario here would change published
numbers: add a new suite instead.
"""

from __future__ import annotations

from annav_gym.nav.config import NavigationConfig
from annav_gym.perturbations import ParameterOffsets, Perturbations
from benchmarks.scenario import Scenario

STEPS = 2000
"""Episode length: 40 s at the default 20 ms control period."""


def _nav(
    name: str,
    description: str,
    tags: tuple[str, ...],
    difficulty: str,
    perturbations: Perturbations | None = None,
    n_moving: int = 0,
) -> Scenario:
    env = NavigationConfig(difficulty=difficulty, episode_steps=STEPS, n_moving=n_moving,
                           perturbations=perturbations or Perturbations())  # fmt: skip
    return Scenario(name, description, ("navigation", difficulty, *tags), env=env, steps=STEPS)


def _offsets(**kwargs: float) -> Perturbations:
    return Perturbations(offsets=ParameterOffsets(**kwargs))


SCENARIOS: list[Scenario] = [
    _nav("nav-easy", "easy map (5-7 obstacles, gaps >= 1.3 m), 7 m x 7 m, 40 s", (), "easy"),
    _nav("nav-medium", "medium map (10-13 obstacles and walls, gaps >= 0.95 m)", (), "medium"),
    _nav("nav-hard", "hard map (17-21 obstacles and walls, gaps >= 0.75 m)", (), "hard"),
    _nav("nav-medium-payload", "medium map, +50% payload (+4.5 kg)",
         ("perturbed", "parametric"), "medium", _offsets(payload_kg=4.5)),
    _nav("nav-medium-motor-wear", "medium map, worn motors: R +30%, Kt -20%",
         ("perturbed", "parametric"), "medium",
         _offsets(resistance_scale=1.3, torque_constant_scale=0.8)),
    _nav("nav-medium-low-friction", "medium map, a slippery floor (mu x 0.3)",
         ("perturbed", "parametric"), "medium", _offsets(friction_scale=0.3)),
    _nav("nav-medium-moving", "medium map with 3 moving discs (0.2-0.5 m/s, unknown to "
         "the planners' map)", ("moving",), "medium", n_moving=3),
]  # fmt: skip
"""The scenarios of suite nav-v1, in order."""
