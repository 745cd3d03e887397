"""Agents the benchmark knows by name, built per episode from the env and the scenario.

Factories import what they need when called, so listing agents or running only the
classical controllers never imports torch or Stable-Baselines3.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import agents
from agents.base import Agent, AgentContext
from benchmarks.scenarios import Scenario


@dataclass(frozen=True)
class AgentSpec:
    """A named agent.

    Attributes:
        name: Command-line name.
        description: One line for ``annav-bench list``.
        factory: ``(context, scenario) -> Agent``.
        default: Part of ``annav-bench run`` without ``--agents``.
    """

    name: str
    description: str
    factory: Callable[[AgentContext, Scenario], Agent]
    default: bool = True


def _paper_config(scenario: Scenario) -> Any:
    from agents.paper import PaperAgentConfig

    if scenario.paper_gains is None:
        return PaperAgentConfig()
    return PaperAgentConfig(paper_gains=scenario.paper_gains)


def _paper(ctx: AgentContext, scenario: Scenario) -> Agent:
    from agents.paper import KanayamaPIDNeuralAgent

    return KanayamaPIDNeuralAgent(ctx, _paper_config(scenario))


def _pid(ctx: AgentContext, scenario: Scenario) -> Agent:
    from agents.paper import KanayamaPIDAgent

    return KanayamaPIDAgent(ctx, _paper_config(scenario))


def _ideal(ctx: AgentContext, scenario: Scenario) -> Agent:
    from agents.paper import KanayamaIdealAgent

    return KanayamaIdealAgent(ctx, _paper_config(scenario))


MODELS = Path(agents.__file__).resolve().parent / "models"
"""Shipped trained policies (see agents/models/README.md)."""


def _sb3(stem: str) -> Callable[[AgentContext, Scenario], Agent]:
    def factory(ctx: AgentContext, scenario: Scenario) -> Agent:
        from agents.rl.train import load_agent

        path = MODELS / f"{stem}.zip"
        if not path.exists():
            raise ValueError(
                f"the {stem} policy is not shipped ({path} missing); train it with "
                f"annav-bench train (see agents/models/README.md)"
            )
        agent: Agent = load_agent(MODELS / stem, ctx, _paper_config(scenario))
        return agent

    return factory


AGENTS: dict[str, AgentSpec] = {
    spec.name: spec
    for spec in (
        AgentSpec("paper", "the paper: Kanayama law (eq. 6) + PID + online neural "
                  "feed-forward (feedback-error learning)", _paper),
        AgentSpec("pid", "ablation: Kanayama law + PID velocity loop, no network", _pid),
        AgentSpec("ideal", "ablation: Kanayama law + static inverse of the nominal motor "
                  "model, no velocity feedback", _ideal),
        AgentSpec("ppo", "PPO policy (voltages from observations), trained on "
                  "TrackingRandom-v0", _sb3("ppo"), (MODELS / "ppo.zip").exists()),
        AgentSpec("sac", "SAC policy, trained on TrackingRandom-v0", _sb3("sac"),
                  (MODELS / "sac.zip").exists()),
        AgentSpec("residual", "the paper agent + a PPO residual voltage correction",
                  _sb3("ppo_residual"), (MODELS / "ppo_residual.zip").exists()),
    )
}  # fmt: skip
"""Agents by name."""


def make_agent(name: str, ctx: AgentContext, scenario: Scenario) -> Agent:
    """Build agent ``name`` for one episode; ``ValueError`` lists the valid names."""
    try:
        spec = AGENTS[name]
    except KeyError:
        raise ValueError(f"unknown agent {name!r}; valid: {', '.join(AGENTS)}") from None
    return spec.factory(ctx, scenario)


def default_agents() -> list[str]:
    """Agents that ``annav-bench run`` compares by default."""
    return [name for name, spec in AGENTS.items() if spec.default]
