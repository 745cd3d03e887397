"""The scenario registry: named, versioned, tagged tracking problems.

A :class:`Scenario` fixes everything about an episode except the agent and the seed: the
environment (a :class:`~annav_gym.envs.TrackingConfig`: reference, robot, perturbations,
start offset, steps, walls), the episode length, the seed policy and any agent settings
it prescribes. Suite
``v1`` is frozen: changing a scenario means adding ``v2``, so published numbers stay
comparable. Users add their own with :func:`register`::

    ice = Perturbations(offsets=ParameterOffsets(friction_scale=0.2))
    register(Scenario("my-ice-circle", "circle on ice", tags=("custom",),
                      env=TrackingConfig(trajectory="circle", perturbations=ice)))
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import Any, Literal

import gymnasium as gym

from annav_gym.envs.config import FrozenMap, TrackingConfig
from annav_gym.perturbations import (
    ParameterChange,
    ParameterOffsets,
    Perturbations,
    Push,
    SensorNoise,
)

Q0_A = (0.3, 0.0, math.radians(-5.0))
"""The paper's fig. 6a start offset ``[x m, y m, theta rad]``."""
Q0_B = (0.0, 0.1, math.radians(-10.0))
"""The paper's fig. 6b start offset."""


@dataclass(frozen=True)
class Scenario:
    """One tracking problem.

    Attributes:
        name: Unique id, used on the command line.
        description: One line for ``annav-bench list``.
        tags: Labels for selecting groups (``--tags perturbed``).
        env: The environment: reference, robot, perturbations, start offset and its
            jitter, control and physics steps, task, walls (:class:`TrackingConfig`).
        agent_overrides: Agent settings this scenario prescribes, as plain data (e.g.
            ``{"paper_gains": (k1, k2, k3)}``, the gains ``K`` of eq. 6 the paper's fig. 6a/6b
            use); each agent factory applies the ones its agent has
            (:func:`benchmarks.registry.paper_config`).
        seed_policy: ``"episode"``: the episode seed seeds ``reset`` (noise, push
            directions, offset jitter); ``"trajectory"``: it also seeds the trajectory
            (its ``seed`` parameter).
        steps: Episode length in control steps.
        suite: Suite version.
    """

    name: str
    description: str
    tags: tuple[str, ...] = ()
    env: TrackingConfig = field(default_factory=TrackingConfig)
    agent_overrides: Mapping[str, Any] = field(default_factory=dict)
    seed_policy: Literal["episode", "trajectory"] = "episode"
    steps: int = 1500
    suite: str = "v1"

    def __post_init__(self) -> None:
        if not self.name or any(c.isspace() or c == "/" for c in self.name):
            raise ValueError(
                f"Scenario.name must be non-empty without spaces or '/', got {self.name!r}"
            )
        if not isinstance(self.env, TrackingConfig):
            raise ValueError(f"Scenario.env must be a TrackingConfig, got {self.env!r}")
        if self.seed_policy not in ("episode", "trajectory"):
            raise ValueError(
                f"Scenario.seed_policy must be 'episode' or 'trajectory', got {self.seed_policy!r}"
            )
        if not (isinstance(self.steps, int) and self.steps >= 1):
            raise ValueError(f"Scenario.steps must be an int >= 1, got {self.steps!r}")
        object.__setattr__(self, "agent_overrides", FrozenMap(self.agent_overrides))

    def env_config(self, seed: int) -> TrackingConfig:
        """The environment of episode ``seed`` (its trajectory seeded, by that policy)."""
        if self.seed_policy == "episode":
            return self.env
        return replace(self.env, trajectory_kwargs={**self.env.trajectory_kwargs, "seed": seed})

    def env_kwargs(self, seed: int) -> dict[str, Any]:
        """Keyword arguments of ``gymnasium.make("annav/Tracking-v0", ...)`` for one episode."""
        return {"config": self.env_config(seed), "max_episode_steps": self.steps}

    def make_env(self, seed: int, **overrides: Any) -> gym.Env[Any, Any]:
        """The environment of this scenario for episode ``seed`` (not yet reset)."""
        import annav_gym  # noqa: F401  (registers the ids)

        kwargs = self.env_kwargs(seed)
        kwargs.update(overrides)
        return gym.make("annav/Tracking-v0", **kwargs)

    @property
    def change_times_s(self) -> tuple[float, ...]:
        """Times of the scheduled parameter changes [s]."""
        return tuple(c.time_s for c in self.env.perturbations.changes)

    def describe(self) -> dict[str, Any]:
        """Full definition as plain JSON data (for manifests and cell hashes)."""
        return _plain(asdict(self))


def _plain(obj: Any) -> Any:
    """JSON data of a (nested) definition: mappings, sequences, numbers; others by repr."""
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    return repr(obj)


_REGISTRY: dict[str, Scenario] = {}


def register(scenario: Scenario, *, replace: bool = False) -> Scenario:
    """Add a scenario (``ValueError`` if the name exists, unless ``replace``)."""
    if scenario.name in _REGISTRY and not replace:
        raise ValueError(f"scenario {scenario.name!r} exists; pass replace=True to redefine it")
    _REGISTRY[scenario.name] = scenario
    return scenario


def get(name: str) -> Scenario:
    """The scenario called ``name``; ``ValueError`` lists the valid names."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown scenario {name!r}; valid: {', '.join(_REGISTRY)}") from None


def all_scenarios(suite: str | None = "v1") -> list[Scenario]:
    """Registered scenarios (of one suite, or all with ``None``), in registration order.

    Raises:
        ValueError: No scenario belongs to ``suite`` (the message lists the suites).
    """
    if suite is None:
        return list(_REGISTRY.values())
    chosen = [s for s in _REGISTRY.values() if s.suite == suite]
    if not chosen:
        suites = sorted({s.suite for s in _REGISTRY.values()})
        raise ValueError(f"unknown suite {suite!r}; valid: {', '.join(suites)}")
    return chosen


def select(
    names: Iterable[str] = (), tags: Iterable[str] = (), suite: str = "v1"
) -> list[Scenario]:
    """Scenarios by name and/or tag (any tag matches); all of ``suite`` if both are empty."""
    names, tags = list(dict.fromkeys(names)), set(tags)  # repeated names count once
    suite_scenarios = all_scenarios(suite)  # validates the suite
    chosen = [get(n) for n in names]
    if tags:
        known = {t for s in all_scenarios(None) for t in s.tags}
        unknown = tags - known
        if unknown:
            raise ValueError(f"unknown tag(s) {sorted(unknown)}; valid: {sorted(known)}")
        chosen += [s for s in suite_scenarios if tags & set(s.tags) and s not in chosen]
    return chosen if (names or tags) else suite_scenarios


# ----------------------------------------------------------------------------- suite v1
JITTER = (0.1, 0.1, math.radians(10.0))
"""Start-offset jitter of the non-paper scenarios: each seed starts elsewhere [m, m, rad]."""


def _fig8(
    name: str, description: str, tags: tuple[str, ...], perturbations: Perturbations
) -> Scenario:
    """A perturbed figure-eight scenario."""
    env = TrackingConfig(trajectory="figure_eight", initial_offset_jitter=JITTER,
                         perturbations=perturbations)  # fmt: skip
    return Scenario(name, f"figure-eight with {description}", tags, env=env)


def _nominal(
    name: str, description: str, trajectory: str, seed_policy: Any = "episode"
) -> Scenario:
    # a seeded family gets seed 0 here; the episode seed replaces it (seed_policy)
    seeded = {"seed": 0} if seed_policy == "trajectory" else {}
    env = TrackingConfig(trajectory=trajectory, trajectory_kwargs=seeded,
                         initial_offset_jitter=JITTER)  # fmt: skip
    return Scenario(name, description, ("nominal",), env=env, seed_policy=seed_policy)


def _offsets(**kwargs: float) -> Perturbations:
    return Perturbations(offsets=ParameterOffsets(**kwargs))


_V1 = [
    _nominal("nominal-line", "straight line at 0.4 m/s", "line"),
    _nominal("nominal-circle", "circle, radius 1 m, 0.4 m/s", "circle"),
    _nominal("nominal-figure-eight", "figure-eight (Gerono, 1.5 m), mean 0.4 m/s", "figure_eight"),
    _nominal(
        "nominal-random-spline",
        "seeded random smooth curve, varying speed (new per seed)",
        "random_smooth",
        seed_policy="trajectory",
    ),
    Scenario(
        "paper-fig6a",
        "the paper's q0 = [0.3, 0, -5 deg], K = [2.3, 0.3, 3.8], circle",
        ("paper",),
        env=TrackingConfig(trajectory="circle", initial_offset=Q0_A),
        agent_overrides={"paper_gains": (2.3, 0.3, 3.8)},
    ),
    Scenario(
        "paper-fig6b",
        "the paper's q0 = [0, 0.1, -10 deg], K = [5, 5, 0.1], circle",
        ("paper",),
        env=TrackingConfig(trajectory="circle", initial_offset=Q0_B),
        agent_overrides={"paper_gains": (5.0, 5.0, 0.1)},
    ),
    _fig8(
        "payload-50",
        "+50% payload (+4.5 kg)",
        ("perturbed", "parametric"),
        _offsets(payload_kg=4.5),
    ),
    _fig8(
        "payload-x2",
        "the mass doubled (+9 kg)",
        ("perturbed", "parametric"),
        _offsets(payload_kg=9.0),
    ),
    _fig8(
        "motor-wear",
        "worn motors: R +30%, Kt -20%",
        ("perturbed", "parametric"),
        _offsets(resistance_scale=1.3, torque_constant_scale=0.8),
    ),
    _fig8(
        "low-friction",
        "a slippery floor (mu 0.8 -> 0.24)",
        ("perturbed", "parametric"),
        _offsets(friction_scale=0.3),
    ),
    _fig8(
        "sensor-noise",
        "pose (1 cm, 0.01 rad) and encoder (0.1 rad/s) noise",
        ("perturbed", "noise"),
        Perturbations(noise=SensorNoise(0.01, 0.01, 0.1)),
    ),
    _fig8(
        "push",
        "80 N shoves (0.2 s, random direction) at 8, 16, 24 s",
        ("perturbed", "disturbance"),
        Perturbations(pushes=tuple(Push(t, 0.2, 80.0) for t in (8.0, 16.0, 24.0))),
    ),
    _fig8(
        "payload-jump",
        "the payload doubling (+9 kg) at t = 15 s",
        ("perturbed", "mid-episode"),
        Perturbations(changes=(ParameterChange(15.0, ParameterOffsets(payload_kg=9.0)),)),
    ),
    Scenario(
        "payload-jump-circle",
        "circle, radius 1 m, with the payload doubling (+9 kg) at t = 15 s (constant speed: "
        "the jump shows in the feedback share, see fb_recovery_time_s)",
        ("perturbed", "mid-episode"),
        env=TrackingConfig(
            trajectory="circle",
            initial_offset_jitter=JITTER,
            perturbations=Perturbations(
                changes=(ParameterChange(15.0, ParameterOffsets(payload_kg=9.0)),)
            ),
        ),
    ),
]
for _scenario in _V1:
    register(_scenario)
