"""Tuned configurations of the baselines, shipped as small JSON files next to this module.

Each ``<agent>.json`` (written by ``annav-bench tune``, :mod:`benchmarks.tune`) holds the
tuned parameters by name, the best objective value, the budget, the sampler seed and the
exact command that made it, so anyone can rerun it. The functions here turn a parameter
set into the agent's configuration; tuning and the ``-tuned`` registry entries both use
them, so a trial and the shipped agent are the same controller.

Parameter names: ``k1, k2, k3`` (the gains ``K`` of eq. 6), ``pid_closed_loop_scale``,
``learning_rate`` (the network's) for the paper agent; the fields of
:class:`~agents.pure_pursuit.PurePursuitConfig` and :class:`~agents.mpc.MPCConfig`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

from agents.kanayama import PaperGains
from agents.mpc import MPCConfig
from agents.paper import PaperAgentConfig
from agents.pure_pursuit import PurePursuitConfig

TUNED_DIR = Path(__file__).resolve().parent
"""Where the tuned JSON files live."""

PAPER_PARAMS = ("k1", "k2", "k3", "pid_closed_loop_scale", "learning_rate")
"""Tunable parameters of the paper agent."""


@dataclass(frozen=True)
class TunedRecord:
    """One shipped tuning result.

    Attributes:
        agent: The tuned agent's registry name (``paper``, ``pure-pursuit``, ``mpc``).
        params: Best parameters by name.
        best_value: Their objective value (mean RMS position error over the tune
            episodes with the failure penalty) [m].
        command: The command that made it.
        budget: Trials, episodes per trial, steps, scenarios and seeds.
        sampler_seed: Seed of the sampler.
    """

    agent: str
    params: Mapping[str, float]
    best_value: float
    command: str
    budget: Mapping[str, Any]
    sampler_seed: int

    def to_json(self) -> dict[str, Any]:
        """Plain JSON data."""
        return {f.name: (dict(v) if isinstance(v := getattr(self, f.name), Mapping) else v)
                for f in fields(self)}  # fmt: skip


def tuned_path(agent: str) -> Path:
    """The shipped file of ``agent``'s tuned configuration."""
    return TUNED_DIR / f"{agent}.json"


def load_tuned(agent: str, path: Path | None = None) -> TunedRecord:
    """The tuned record of ``agent`` (``ValueError`` if none is shipped or it is malformed)."""
    path = path or tuned_path(agent)
    if not path.exists():
        raise ValueError(
            f"no tuned configuration of {agent!r} ({path} missing); make it with "
            f"annav-bench tune --agent {agent} --out {path}"
        )
    data = json.loads(path.read_text())
    try:
        record = TunedRecord(**data)
    except TypeError as exc:
        raise ValueError(f"{path} is not a tuned record: {exc}") from None
    if record.agent != agent:
        raise ValueError(f"{path} tunes {record.agent!r}, not {agent!r}")
    return record


def _unknown(params: Mapping[str, float], allowed: tuple[str, ...], what: str) -> None:
    bad = sorted(set(params) - set(allowed))
    if bad:
        raise ValueError(f"{bad} are not tunable parameters of {what}; valid: {sorted(allowed)}")


def paper_from_params(base: PaperAgentConfig, params: Mapping[str, float]) -> PaperAgentConfig:
    """``base`` with the tuned gains ``K``, PID scale and learning rate (those given)."""
    _unknown(params, PAPER_PARAMS, "the paper agent")
    g = base.paper_gains
    gains = PaperGains(*(float(params.get(k, getattr(g, k))) for k in ("k1", "k2", "k3")))
    cfg = replace(base, paper_gains=gains)
    if "pid_closed_loop_scale" in params:
        cfg = replace(cfg, pid_closed_loop_scale=float(params["pid_closed_loop_scale"]))
    if "learning_rate" in params:
        cfg = replace(cfg, neural=replace(cfg.neural, learning_rate=float(params["learning_rate"])))
    return cfg


def pure_pursuit_from_params(params: Mapping[str, float]) -> PurePursuitConfig:
    """:class:`PurePursuitConfig` with the given fields."""
    allowed = tuple(f.name for f in fields(PurePursuitConfig))
    _unknown(params, allowed, "pure pursuit")
    kwargs: dict[str, Any] = {k: float(v) for k, v in params.items()}
    return PurePursuitConfig(**kwargs)


def mpc_from_params(params: Mapping[str, float]) -> MPCConfig:
    """:class:`MPCConfig` with the given (float) fields."""
    allowed = tuple(f.name for f in fields(MPCConfig) if f.type in ("float", float))
    _unknown(params, allowed, "the MPC")
    kwargs: dict[str, Any] = {k: float(v) for k, v in params.items()}
    return MPCConfig(**kwargs)
