"""Tests of the feedback-error-learning feed-forward network (numpy and torch backends)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from agents.neural_ff import NeuralFeedforward, NeuralFFConfig, initial_parameters, param_shapes

SCALE = (2.0, 1.0, 0.5, 4.0)
# the plain feedback-error step (no lead, no rate adaptation): what the torch twin implements
CFG = NeuralFFConfig(
    n_inputs=4, input_scale=SCALE, output_scale=12.0, hidden=8, lead_steps=0.0, agreement_steps=0
)


def cfg(**kw: Any) -> NeuralFFConfig:
    return dataclasses.replace(CFG, **kw)


def random_state(config: NeuralFFConfig, n: int, seed: int, std: float = 0.3) -> dict:
    rng = np.random.default_rng(seed)
    return {k: rng.normal(0.0, std, (n, *s)) for k, s in param_shapes(config).items()}


def random_x(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform(-1.0, 1.0, (n, len(SCALE))) * np.array(SCALE)


def ref_forward(state: dict, config: NeuralFFConfig, x: np.ndarray) -> np.ndarray:
    """Independent (unpacked, robot-first) implementation of the documented formula."""
    xs = x / np.array(config.input_scale)
    h = np.tanh(np.einsum("nhi,ni->nh", state["W1"], xs) + state["b1"])
    y = np.einsum("noh,nh->no", state["W2"], h) + state["b2"]
    return config.output_scale * (y + np.einsum("noi,ni->no", state["L"], xs))


def assert_state_equal(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def train_steps(
    net: Any, rng: np.random.Generator, steps: int, active: np.ndarray | None = None
) -> None:
    n = net.n_envs
    for _ in range(steps):
        net.forward(random_x(rng, n))
        net.update(rng.normal(0.0, 3.0, (n, 2)), np.ones(n, bool) if active is None else active)


# --- initialisation --------------------------------------------------------------------------


def test_starts_at_exactly_zero_with_nonzero_hidden_layer() -> None:
    net = NeuralFeedforward(CFG, 5)
    u = net.forward(random_x(np.random.default_rng(0), 5))
    assert u.shape == (5, 2) and u.flags.c_contiguous
    assert np.all(u == 0.0)
    s = net.state_dict()
    assert np.all(s["W2"] == 0) and np.all(s["b2"] == 0) and np.all(s["L"] == 0)
    assert np.std(s["W1"]) > 0.2 and np.std(s["b1"]) > 0.2  # hidden layer is random
    np.testing.assert_array_equal(s["W1"][0], s["W1"][4])  # all robots share the draw


def test_same_seed_same_weights_different_seed_differs() -> None:
    a, b = NeuralFeedforward(CFG, 2).state_dict(), NeuralFeedforward(CFG, 3).state_dict()
    np.testing.assert_array_equal(a["W1"][0], b["W1"][2])
    np.testing.assert_array_equal(a["b1"][0], b["b1"][2])
    c = NeuralFeedforward(cfg(seed=1), 2).state_dict()
    assert not np.allclose(a["W1"], c["W1"])
    np.testing.assert_array_equal(initial_parameters(CFG)["W1"], a["W1"][1])


def test_forward_matches_reference_formula() -> None:
    net = NeuralFeedforward(CFG, 4)
    state = random_state(CFG, 4, seed=3)
    net.load_state_dict(state)
    x = random_x(np.random.default_rng(1), 4)
    np.testing.assert_allclose(net.forward(x), ref_forward(state, CFG, x), rtol=1e-13, atol=1e-13)


# --- the update is the feedback-error-learning gradient step ---------------------------------


def test_update_equals_gradient_step_on_squared_error() -> None:
    """u_fb = V*(y_target - y) makes the update  lr * -dJ/dtheta,  J = 0.5 ||y_target - y||^2."""
    config, n, lr = cfg(learning_rate=1e-3, leakage=0.0), 3, 1e-3
    net = NeuralFeedforward(config, n)
    net.load_state_dict(random_state(config, n, seed=7))
    rng = np.random.default_rng(2)
    x, y_target = random_x(rng, n), rng.normal(0.0, 0.5, (n, 2))
    before = net.state_dict()
    y = net.forward(x) / config.output_scale
    net.update(config.output_scale * (y_target - y), np.ones(n, bool))
    after = net.state_dict()

    def loss(state: dict) -> np.ndarray:  # per robot
        return 0.5 * ((y_target - ref_forward(state, config, x) / config.output_scale) ** 2).sum(1)

    eps = 1e-6
    for key, shape in param_shapes(config).items():
        num_grad = np.zeros((n, *shape))
        for idx in np.ndindex(*shape):
            plus, minus = dict(before), dict(before)
            plus[key], minus[key] = before[key].copy(), before[key].copy()
            plus[key][(slice(None), *idx)] += eps
            minus[key][(slice(None), *idx)] -= eps
            num_grad[(slice(None), *idx)] = (loss(plus) - loss(minus)) / (2 * eps)
        step = (after[key] - before[key]) / lr
        assert np.abs(num_grad).max() > 1e-3, key  # the check is not vacuous
        np.testing.assert_allclose(step, -num_grad, rtol=1e-6, atol=1e-8, err_msg=key)


def test_online_fel_learns_linear_plants_independently() -> None:
    """u_true = A_n xs + c_n per robot; u_fb = u_true - u_ff; robot 1 never learns."""
    config, n = cfg(learning_rate=0.05, leakage=1e-5), 3
    rng = np.random.default_rng(11)
    a, c = rng.uniform(-4.0, 4.0, (n, 2, 4)), rng.uniform(-1.0, 1.0, (n, 1, 2))
    net, single = NeuralFeedforward(config, n), NeuralFeedforward(config, 1)
    active = np.array([True, False, True])
    fb = []
    for _ in range(3000):
        x = random_x(rng, n)
        u_true = np.einsum("noi,ni->no", a, x / np.array(SCALE)) + c[:, 0]
        u_fb = u_true - net.forward(x)
        net.update(u_fb, active)
        single.update(u_true[:1] - single.forward(x[:1]), np.ones(1, bool))
        fb.append(np.abs(u_fb).mean(1))
    fb_arr = np.array(fb)
    first, last = fb_arr[:100].mean(0), fb_arr[-100:].mean(0)
    assert np.all(last[[0, 2]] < 0.1 * first[[0, 2]]), (first, last)
    assert last[1] > 0.5 * first[1]  # inactive robot learnt nothing ...
    s = net.state_dict()
    init = net.initial_state
    for k in s:  # ... and its weights are exactly the initial ones
        np.testing.assert_array_equal(s[k][1], init[k][1], err_msg=k)
        # robot 0 in the batch learns exactly as a robot alone
        np.testing.assert_allclose(s[k][0], single.state_dict()[k][0], rtol=0, atol=1e-12)


def test_learning_rate_zero_and_inactive_leave_weights_exactly_unchanged() -> None:
    rng = np.random.default_rng(4)
    frozen = NeuralFeedforward(cfg(learning_rate=0.0, leakage=0.5), 3)
    frozen.load_state_dict(random_state(CFG, 3, seed=1))
    before = frozen.state_dict()
    train_steps(frozen, rng, 50)
    assert_state_equal(frozen.state_dict(), before)

    net = NeuralFeedforward(cfg(learning_rate=0.1, leakage=0.1), 3)
    net.load_state_dict(random_state(CFG, 3, seed=1))
    before = net.state_dict()
    train_steps(net, rng, 50, active=np.zeros(3, bool))
    net.forward(random_x(rng, 3))
    net.update(np.full((3, 2), np.nan), np.zeros(3, bool))  # ignored for inactive robots
    assert_state_equal(net.state_dict(), before)
    train_steps(net, rng, 1)
    assert not np.array_equal(net.state_dict()["W1"], before["W1"])  # a real update changes


def test_leakage_bounds_weights_under_constant_error() -> None:
    """Persistent error e = 1: without leakage b2 grows linearly; with it, all weights converge."""
    lr, sigma, n = 0.1, 0.5, 2
    x = random_x(np.random.default_rng(5), n)
    u_fb = np.full((n, 2), CFG.output_scale)  # e = 1 forever

    def run(leakage: float, steps: int) -> list[dict]:
        net = NeuralFeedforward(cfg(learning_rate=lr, leakage=leakage), n)
        states = []
        for _ in range(steps):
            net.forward(x)
            net.update(u_fb, np.ones(n, bool))
            states.append(net.state_dict())
        return states

    no_leak = run(0.0, 400)[-1]
    np.testing.assert_allclose(no_leak["b2"], lr * 400, rtol=1e-12)  # unbounded drift
    states = run(sigma, 1500)
    final, prev = states[-1], states[-2]
    for k in final:
        assert np.all(np.isfinite(final[k]))
        assert max(np.abs(s[k]).max() for s in states) < 50.0, k
        np.testing.assert_allclose(final[k], prev[k], rtol=0, atol=1e-9, err_msg=k)  # converged
    # fixed point of b2 = (1 - lr*sigma) (b2 + lr*e):  b2* = (1 - lr*sigma) e / sigma
    np.testing.assert_allclose(final["b2"], (1 - lr * sigma) / sigma, rtol=1e-9)


def test_non_finite_inputs_raise_and_do_not_poison_weights() -> None:
    net = NeuralFeedforward(cfg(learning_rate=0.1), 2)
    x = random_x(np.random.default_rng(0), 2)
    net.forward(x)
    before = net.state_dict()
    with pytest.raises(ValueError, match="u_fb"):
        net.update(np.array([[1.0, np.inf], [0.0, 0.0]]), np.ones(2, bool))
    assert_state_equal(net.state_dict(), before)
    x[1, 2] = np.nan
    with pytest.raises(ValueError, match="x"):
        net.forward(x)
    with pytest.raises(ValueError, match="shape"):
        net.forward(np.zeros((3, 4)))
    with pytest.raises(RuntimeError):
        NeuralFeedforward(CFG, 1).update(np.zeros((1, 2)), np.ones(1, bool))


# --- reset / state dict / files -------------------------------------------------------------


def test_reset_restores_initial_weights_of_masked_robots_only() -> None:
    net = NeuralFeedforward(cfg(learning_rate=0.1), 3)
    init = net.initial_state
    train_steps(net, np.random.default_rng(0), 20)
    learnt = net.state_dict()
    net.reset(np.array([True, False, True]))
    s = net.state_dict()
    for k in s:
        np.testing.assert_array_equal(s[k][[0, 2]], init[k][[0, 2]], err_msg=k)
        np.testing.assert_array_equal(s[k][1], learnt[k][1], err_msg=k)
    net.reset()
    assert_state_equal(net.state_dict(), init)
    loaded = random_state(CFG, 3, seed=9)  # loaded weights become the reset target
    net.load_state_dict(loaded)
    train_steps(net, np.random.default_rng(1), 5)
    net.reset()
    assert_state_equal(net.state_dict(), loaded)
    net.load_state_dict(random_state(CFG, 3, seed=10), set_initial=False)
    net.reset()
    assert_state_equal(net.state_dict(), loaded)


def test_save_load_round_trip_and_broadcast_of_single_robot_file(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    net = NeuralFeedforward(cfg(learning_rate=0.1), 3)
    train_steps(net, rng, 30)
    net.save(tmp_path / "w.npz")
    other = NeuralFeedforward(CFG, 3)
    other.load(tmp_path / "w.npz")
    assert_state_equal(other.state_dict(), net.state_dict())
    x = random_x(rng, 3)
    np.testing.assert_array_equal(other.forward(x), net.forward(x))

    one = NeuralFeedforward(cfg(learning_rate=0.1), 1)
    train_steps(one, rng, 30)
    one.save(tmp_path / "one.npz")
    many = NeuralFeedforward(CFG, 4)
    many.load(tmp_path / "one.npz")
    for k, v in many.state_dict().items():
        assert v.shape[0] == 4
        for r in range(4):
            np.testing.assert_array_equal(v[r], one.state_dict()[k][0], err_msg=k)
    assert_state_equal(many.initial_state, many.state_dict())
    with pytest.raises(ValueError, match="W1"):
        NeuralFeedforward(CFG, 2).load(tmp_path / "w.npz")  # 3 robots into 2
    with pytest.raises(ValueError, match="output_scale"):
        NeuralFeedforward(cfg(output_scale=6.0), 3).load(tmp_path / "w.npz")


def test_load_state_dict_validates_keys_and_shapes() -> None:
    net = NeuralFeedforward(CFG, 2)
    good = net.state_dict()
    with pytest.raises(ValueError, match=r"'W2'.*\(2, 2, 7\)"):
        net.load_state_dict({**good, "W2": np.zeros((2, 2, 7))})
    with pytest.raises(ValueError, match="keys"):
        net.load_state_dict({k: v for k, v in good.items() if k != "L"})
    with pytest.raises(ValueError, match="b1"):
        net.load_state_dict({**good, "b1": np.full((2, 8), np.nan)})
    net.load_state_dict({k: v[0] for k, v in good.items()})  # unbatched: broadcast
    assert_state_equal(net.state_dict(), good)


# --- torch twin ------------------------------------------------------------------------------


@pytest.mark.parametrize("normalized", [False, True])
def test_numpy_and_torch_agree_over_100_random_steps(normalized: bool) -> None:
    pytest.importorskip("torch")
    from agents.neural_ff_torch import TorchNeuralFeedforward

    config, n = cfg(learning_rate=0.05, leakage=0.01, normalized=normalized), 6
    a, b = NeuralFeedforward(config, n), TorchNeuralFeedforward(config, n)
    start = random_state(config, n, seed=21)
    a.load_state_dict(start)
    b.load_state_dict(start)
    rng = np.random.default_rng(8)
    for step in range(100):
        x, active = random_x(rng, n), rng.random(n) < 0.7
        ua, ub = a.forward(x), b.forward(x)
        np.testing.assert_allclose(ua, ub, rtol=0, atol=1e-10, err_msg=str(step))
        u_fb = rng.normal(0.0, 3.0, (n, 2))
        a.update(u_fb, active)
        b.update(u_fb, active)
        if step == 50:
            mask = rng.random(n) < 0.5
            a.reset(mask)
            b.reset(mask)
    sa, sb = a.state_dict(), b.state_dict()
    for k in sa:
        np.testing.assert_allclose(sa[k], sb[k], rtol=0, atol=1e-10, err_msg=k)
    assert not np.allclose(sa["W2"], start["W2"])  # the weights really moved


def test_normalized_step_is_the_plain_step_scaled_by_the_regressor_norm() -> None:
    """NLMS: one normalised update equals a plain one with lr / (1 + |z|^2), z = [h; xs; 1]."""
    lr = 0.2
    plain = NeuralFeedforward(cfg(learning_rate=lr, leakage=0.0), 1)
    x = np.array([[0.3, -0.2, 0.5, 0.1]])
    state = random_state(plain.config, 1, seed=4)
    plain.load_state_dict(state)
    plain.forward(x)
    z_sq = 1.0 + float(np.sum(plain._z**2))  # regressor of the output layer
    scaled = NeuralFeedforward(cfg(learning_rate=lr / z_sq, leakage=0.0), 1)
    norm = NeuralFeedforward(cfg(learning_rate=lr, leakage=0.0, normalized=True), 1)
    for net in (scaled, norm):
        net.load_state_dict(state)
        net.forward(x)
        net.update(np.array([[1.5, -0.7]]), np.array([True]))
    a, b = scaled.state_dict(), norm.state_dict()
    for k in a:
        np.testing.assert_allclose(a[k], b[k], rtol=1e-12, atol=1e-15, err_msg=k)
    assert not np.allclose(a["W2"], state["W2"])


# --- config validation -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("n_inputs", 0),
        ("n_inputs", True),
        ("n_inputs", 2.0),
        ("hidden", 0),
        ("seed", -1),
        ("output_scale", 0.0),
        ("output_scale", math.nan),
        ("output_scale", math.inf),
        ("learning_rate", -1e-3),
        ("learning_rate", math.nan),
        ("leakage", -1.0),
        ("leakage", math.inf),
        ("init_std", -0.1),
        ("lead_steps", -1.0),
        ("lead_steps", math.nan),
        ("agreement_steps", -1),
        ("agreement_steps", 2.5),
        ("agreement_threshold", 1.5),
        ("agreement_threshold", math.nan),
        ("rate_floor", 0.0),
        ("rate_floor", 1.1),
        ("rate_decrease", 1.0),
        ("rate_decrease", -0.1),
        ("rate_recovery_steps", 0),
    ],
)
def test_config_validation_names_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=rf"NeuralFFConfig\.{field}=.*allowed"):
        cfg(**{field: value})


def test_config_validation_input_scale_and_products() -> None:
    with pytest.raises(ValueError, match="input_scale"):
        cfg(input_scale=(1.0, 1.0))
    with pytest.raises(ValueError, match=r"input_scale\[2\]"):
        cfg(input_scale=(1.0, 1.0, -1.0, 1.0))
    with pytest.raises(ValueError, match=r"input_scale\[0\]"):
        cfg(input_scale=(math.nan, 1.0, 1.0, 1.0))
    with pytest.raises(ValueError, match="leakage"):
        cfg(learning_rate=10.0, leakage=0.5)
    with pytest.raises(ValueError, match="n_envs"):
        NeuralFeedforward(CFG, 0)
    assert cfg(input_scale=[1, 2, 3, 4]).input_scale == (1.0, 2.0, 3.0, 4.0)
