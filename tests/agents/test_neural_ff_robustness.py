"""Issue #12: the paper agent's learning loop on robots slower than the nominal one.

Criterion of the issue, per 5 s window after the first 5 s of a 30 s episode: RMS of the
velocity error ``eta_c[k] - eta[k+1]`` of the paper agent <= max(1.5 x PID-only's, 0.005 m/s).
Both agents drive the same robots in one :class:`TrackingVectorEnv` (robot ``i`` is exactly
``TrackingEnv`` ``i``), each robot with its own reference, parameter changes and start.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import pytest

from agents.base import AgentContext
from agents.paper import KanayamaPIDAgent, KanayamaPIDNeuralAgent, NeuralSettings, PaperAgentConfig
from annav_gym.perturbations import ParameterOffsets, Perturbations
from annav_gym.vector import TrackingVectorEnv

STEPS, WINDOW = 1500, 250  # 30 s and 5 s at the 0.02 s control period
FIG6A = (0.3, 0.0, math.radians(-5))  # the paper's fig. 6a start
ZERO = (0.0, 0.0, 0.0)
HARD = (9.0, 1.3, 0.75, 1.0)  # payload kg, R scale, Kt scale, friction scale


def window_rms(
    agent_cls: Any, cells: list[tuple[str, tuple[float, ...], tuple[float, ...]]]
) -> np.ndarray:
    """RMS velocity error per 5 s window, shape ``(6, len(cells))``."""
    n = len(cells)
    env = TrackingVectorEnv(n, max_episode_steps=None)
    env.reset(seed=0)
    for i, (trajectory, (payload, r, kt, friction), q0) in enumerate(cells):
        offsets = ParameterOffsets(
            payload_kg=payload,
            resistance_scale=r,
            torque_constant_scale=kt,
            friction_scale=friction,
        )
        options: dict[str, Any] = {
            "reset_mask": np.arange(n) == i,
            "trajectory": trajectory,
            "initial_offset": q0,
            "perturbations": Perturbations(offsets=offsets),
        }
        env.reset(seed=0, options=options)
    obs = env.core.observe()
    agent = agent_cls(AgentContext.from_env(env), record_trace=True)
    err = np.zeros((STEPS, n))
    for k in range(STEPS):
        action, _ = agent.predict(obs, episode_start=np.full(n, k == 0))
        obs, _, terminated, _, info = env.step(action)
        assert not terminated.any()
        err[k] = np.linalg.norm(agent.last_trace.eta_c - info["eta"], axis=1)
    return np.sqrt(np.mean(err.reshape(STEPS // WINDOW, WINDOW, n) ** 2, axis=1))


def criterion_margin(
    cells: list, paper: Any = KanayamaPIDNeuralAgent
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Worst ``nn / max(1.5 pid, 0.005)`` over the windows after 5 s, and both RMS arrays."""
    pid, nn = window_rms(KanayamaPIDAgent, cells), window_rms(paper, cells)
    return (nn[1:] / np.maximum(1.5 * pid[1:], 0.005)).max(axis=0), pid, nn


def test_hard_circle_no_longer_oscillates() -> None:
    """Circle, payload +9 kg, R x1.3, Kt x0.75: was 0.111 m/s vs 0.0001 over 5-15 s."""
    margin, _, nn = criterion_margin([("circle", HARD, FIG6A), ("circle", HARD, ZERO)])
    assert np.all(margin <= 1.0), margin
    assert np.all(nn[1:] < 0.005)  # the PID alone is at ~1e-4 m/s here


def test_plain_feedback_error_step_oscillates_on_the_hard_circle() -> None:
    """The diagnosis: without lead and rate adaptation the same cell fails the criterion."""
    plain = PaperAgentConfig(neural=NeuralSettings(lead_steps=0.0, agreement_steps=0))

    def paper(ctx: AgentContext, record_trace: bool = False) -> Any:
        return KanayamaPIDNeuralAgent(ctx, plain, record_trace)

    margin, _, _ = criterion_margin([("circle", HARD, FIG6A)], paper)
    assert margin[0] > 3.0


GRID_CORNERS = list(itertools.product((0.0, 9.0), (1.0, 1.5), (0.6, 1.0), (0.3, 1.0)))
SUBSET = [*GRID_CORNERS, (4.5, 1.25, 0.8, 0.65), HARD]


@pytest.mark.slow
@pytest.mark.parametrize("q0", [ZERO, FIG6A], ids=["zero", "fig6a"])
def test_grid_subset_meets_the_issue_criterion(q0: tuple[float, float, float]) -> None:
    """Corners and centre of payload 0..+9 kg, R x1..1.5, Kt x0.6..1, friction x0.3..1."""
    refs = ("line", "circle", "figure_eight")
    cells = [(ref, c, q0) for ref in refs for c in SUBSET]
    margin, pid, nn = criterion_margin(cells)
    assert np.all(margin <= 1.0), [cells[i] for i in np.flatnonzero(margin > 1.0)]
    eight = [i for i, c in enumerate(cells) if c[0] == "figure_eight"]
    second_half = np.sqrt(
        np.mean(nn[3:, eight] ** 2, axis=0) / np.mean(pid[3:, eight] ** 2, axis=0)
    )
    assert np.median(second_half) <= 0.5  # the network's benefit on the figure-eight stays
