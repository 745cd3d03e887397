"""The error signal of the feedback-error step: phase lead and per-mode rate adaptation."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from agents.neural_ff import NeuralFeedforward, NeuralFFConfig

PLAIN = NeuralFFConfig(
    n_inputs=2,
    input_scale=(1.0, 2.0),
    output_scale=12.0,
    hidden=4,
    learning_rate=0.1,
    leakage=0.0,
    lead_steps=0.0,
    agreement_steps=0,
)
X = np.array([[0.4, 0.3]])
ON = np.array([True])


def net(**kw: Any) -> NeuralFeedforward:
    return NeuralFeedforward(dataclasses.replace(PLAIN, **kw), 1)


def run(a: NeuralFeedforward, errors: list[np.ndarray], active: np.ndarray = ON) -> None:
    for u_fb in errors:
        a.forward(X)
        a.update(u_fb, active)


def test_lead_is_the_plain_step_on_the_phase_advanced_error() -> None:
    """``U_fb + T (U_fb - U_fb_prev)``, no kick at the first update (nor after a reset)."""
    rng = np.random.default_rng(0)
    u = [rng.normal(0.0, 2.0, (1, 2)) for _ in range(5)]
    lead, plain = net(lead_steps=3.0), net()
    advanced = [u[0]] + [u[k] + 3.0 * (u[k] - u[k - 1]) for k in range(1, 5)]
    run(lead, u)
    run(plain, advanced)
    for k, v in lead.state_dict().items():
        np.testing.assert_allclose(v, plain.state_dict()[k], rtol=1e-12, atol=1e-15, err_msg=k)
    lead.reset()
    plain.reset()
    run(lead, [u[4], u[1]])
    run(plain, [u[4], u[1] + 3.0 * (u[1] - u[4])])
    np.testing.assert_allclose(lead.state_dict()["b2"], plain.state_dict()["b2"], rtol=1e-12)


def test_oscillating_mode_is_slowed_to_the_floor_and_recovers_when_consistent() -> None:
    """An alternating differential (w) error cuts only the w rate; a steady one restores it."""
    a = net(agreement_steps=10, rate_floor=0.2, rate_decrease=0.1, rate_recovery_steps=40)
    np.testing.assert_array_equal(a.rate_factor, [[1.0, 1.0]])
    # v mode (U_l + U_r) / 2 = 1 steady, w mode (U_r - U_l) / 2 = +-1 alternating
    run(a, [np.array([[1.0 - s, 1.0 + s]]) for s in [1.0, -1.0] * 40])
    np.testing.assert_allclose(a.rate_factor, [[1.0, 0.2]])
    run(a, [np.array([[0.0, 2.0]])] * 200)  # now w = +1 steady: back to the full rate
    np.testing.assert_allclose(a.rate_factor, [[1.0, 1.0]])


def test_rate_factor_scales_the_step_of_its_mode() -> None:
    """At the floor, a pure-w error moves b2 by floor x the plain step."""
    a = net(agreement_steps=10, rate_floor=0.2, rate_decrease=0.5, rate_recovery_steps=40)
    run(a, [np.array([[-s, s]]) for s in [1.0, -1.0] * 20])
    assert a.rate_factor[0, 1] == pytest.approx(0.2)
    plain = net()
    plain.load_state_dict(a.state_dict())
    b2 = a.state_dict()["b2"].copy()
    step = np.array([[-1.0, 1.0]])
    run(plain, [step])
    run(a, [step])  # the mean flips sign: still oscillating, the factor stays at the floor
    assert a.rate_factor[0, 1] == pytest.approx(0.2)
    np.testing.assert_allclose(a.state_dict()["b2"] - b2, 0.2 * (plain.state_dict()["b2"] - b2))


def test_inactive_robots_keep_their_rate_state_and_reset_restores_it() -> None:
    a = NeuralFeedforward(dataclasses.replace(PLAIN, agreement_steps=5), 2)
    both = np.array([True, False])
    for s in [1.0, -1.0] * 20:
        a.forward(np.repeat(X, 2, axis=0))
        a.update(np.array([[-s, s], [-s, s]]), both)
    assert a.rate_factor[0, 1] < 1.0
    np.testing.assert_array_equal(a.rate_factor[1], [1.0, 1.0])  # robot 1 never learnt
    a.reset(np.array([True, False]))
    np.testing.assert_array_equal(a.rate_factor, np.ones((2, 2)))


def test_no_lead_kick_after_a_learning_pause() -> None:
    """An inactive (saturated) update pauses learning; the next one starts the lead afresh."""
    rng = np.random.default_rng(1)
    u = [rng.normal(0.0, 2.0, (1, 2)) for _ in range(4)]
    lead, plain = net(lead_steps=2.0), net()
    run(lead, u[:2])
    run(lead, [u[2]], active=np.array([False]))
    run(lead, [u[3]])
    run(plain, [u[0], u[1] + 2.0 * (u[1] - u[0]), u[3]])
    for k, v in lead.state_dict().items():
        np.testing.assert_allclose(v, plain.state_dict()[k], rtol=1e-12, atol=1e-15, err_msg=k)
