"""The robustness search and axes: known breaking points, replay, grids, perturbations."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from benchmarks.robustness.axes import (
    JUMP_FRACTION,
    NOISE_UNIT,
    PUSH_FRACTIONS,
    WEAR_R_PER_KT,
    Ladder,
    default_axes,
    linear_ladder,
    log_ladder,
    select_axes,
)
from benchmarks.robustness.search import margin, next_index, path, search
from benchmarks.robustness.sweep import BASE

LADDERS = {
    "linear": linear_ladder(1.0, 50.0),
    "linear-frac": linear_ladder(0.05, 0.95),
    "log": log_ladder(2.0, 100.0, 4),
    "log-fine": log_ladder(20.0, 2000.0, 8),
}


def _expected(ladder: Ladder, threshold: float) -> int:
    """Index of the largest grid magnitude <= threshold."""
    return max(i for i, m in enumerate(ladder.magnitudes) if m <= threshold)


@pytest.mark.parametrize("name", sorted(LADDERS))
@given(u=st.floats(0.0, 1.0))
@settings(max_examples=60, deadline=None)
def test_search_finds_the_breaking_point_of_a_threshold_agent(name: str, u: float) -> None:
    """An agent that survives exactly the magnitudes <= T: the margin is the largest grid
    point <= T, the failure is the next one, and only the magnitude above the top is
    censored."""
    ladder = LADDERS[name]
    threshold = u * ladder.magnitudes[-1] * 1.1  # some thresholds beyond the axis maximum
    result = search(ladder, lambda i: ladder.magnitudes[i] <= threshold)
    want = _expected(ladder, threshold)
    assert result.margin_index == want
    assert not result.nominal_failed
    if want == ladder.top:
        assert result.censored and result.failed_index is None
    else:
        assert result.failed_index == want + 1 and not result.censored
    assert result.evaluated[0] == 0 and len(set(result.evaluated)) == len(result.evaluated)


@pytest.mark.parametrize("name", sorted(LADDERS))
def test_search_cost_is_logarithmic(name: str) -> None:
    """Bracketing plus bisection: at most 1 + len(bracket) + log2(widest bracket) points."""
    ladder = LADDERS[name]
    gaps = [b - a for a, b in zip((0, *ladder.bracket), ladder.bracket, strict=False)]
    bound = 1 + len(ladder.bracket) + math.ceil(math.log2(max(gaps)))
    for threshold in ladder.magnitudes:
        result = search(ladder, lambda i, t=threshold: ladder.magnitudes[i] <= t)
        assert len(result.evaluated) <= bound


def test_an_agent_failing_unperturbed_has_margin_zero_after_one_point() -> None:
    ladder = LADDERS["log"]
    result = search(ladder, lambda i: False)
    assert result.nominal_failed and result.margin_index == 0 and result.evaluated == (0,)
    assert not result.censored


def test_failing_at_the_first_grid_point_gives_margin_zero() -> None:
    ladder = LADDERS["log"]
    result = search(ladder, lambda i: i == 0)
    assert (result.margin_index, result.failed_index, result.nominal_failed) == (0, 1, False)


def test_the_search_replays_from_any_prefix_of_its_outcomes() -> None:
    """A search resumed from the outcomes of its first k points goes on as if never stopped."""
    ladder = LADDERS["linear"]
    survives = {i: ladder.magnitudes[i] <= 13.0 for i in range(ladder.top + 1)}
    full = search(ladder, survives.__getitem__)
    for k in range(len(full.evaluated)):
        known = {i: survives[i] for i in full.evaluated[:k]}
        assert next_index(ladder, known) == full.evaluated[k]
        assert path(ladder, known) == full.evaluated[:k]
        with pytest.raises(ValueError, match=f"grid index {full.evaluated[k]} "):
            margin(ladder, known)
    assert next_index(ladder, {i: survives[i] for i in full.evaluated}) is None
    # outcomes off the path (e.g. a denser earlier sweep) change nothing
    assert margin(ladder, survives) == full


def test_non_monotone_agent_gives_a_survived_point_with_a_failure_above() -> None:
    ladder = LADDERS["linear"]
    survives = {i: i != 6 and i < 16 for i in range(ladder.top + 1)}  # a failure at 6 too
    result = search(ladder, survives.__getitem__)
    assert (result.margin_index, result.failed_index) == (15, 16)
    assert 6 not in result.evaluated


def test_ladders() -> None:
    lin = linear_ladder(0.05, 0.95)
    assert len(lin.magnitudes) == 20 and lin.magnitudes[-1] == 0.95
    assert lin.bracket == (1, 2, 4, 8, 16, 19)
    log = log_ladder(2.0, 100.0, 4)
    ratios = [b / a for a, b in zip(log.magnitudes[1:-1], log.magnitudes[2:-1], strict=False)]
    assert all(abs(r - 2**0.25) < 1e-3 for r in ratios)
    assert [log.magnitudes[i] for i in log.bracket[:-1]] == [2.0, 4.0, 8.0, 16.0, 32.0, 64.0]
    assert log.magnitudes[log.bracket[-1]] == 100.0
    for bad in ((0.0, 1.0), (2.0, 1.0), (1.0, math.inf)):
        with pytest.raises(ValueError, match="linear_ladder"):
            linear_ladder(*bad)
        with pytest.raises(ValueError, match="log_ladder"):
            log_ladder(*bad, 4)
    with pytest.raises(ValueError, match="per_doubling"):
        log_ladder(1.0, 8.0, 0)
    with pytest.raises(ValueError, match="increase"):
        Ladder((0.0, 2.0, 1.0), (1, 2))
    with pytest.raises(ValueError, match="bracket"):
        Ladder((0.0, 1.0, 2.0), (1,))


def test_axes_apply_their_perturbation() -> None:
    axes = default_axes()
    t_s = 20.0
    p = axes["payload"].config(BASE, 4.0, t_s).perturbations
    assert p.offsets.payload_kg == 4.0 and not p.changes
    o = axes["motor-wear"].config(BASE, 0.2, t_s).perturbations.offsets
    assert o.torque_constant_scale == pytest.approx(0.8)
    assert o.resistance_scale == pytest.approx(1 + WEAR_R_PER_KT * 0.2) == pytest.approx(1.3)
    o = axes["friction"].config(BASE, 0.7, t_s).perturbations.offsets
    assert o.friction_scale == pytest.approx(0.3)
    p = axes["push"].config(BASE, 80.0, t_s).perturbations
    assert [(x.time_s, x.force_n) for x in p.pushes] == [(f * t_s, 80.0) for f in PUSH_FRACTIONS]
    n = axes["sensor-noise"].config(BASE, 2.0, t_s).perturbations.noise
    assert n.position_std_m == 2 * NOISE_UNIT.position_std_m
    assert n.wheel_speed_std_radps == 2 * NOISE_UNIT.wheel_speed_std_radps
    assert axes["delay"].config(BASE, 7.0, t_s).perturbations.actuation_delay_steps == 7
    p = axes["payload-jump"].config(BASE, 9.0, t_s).perturbations
    assert p.offsets.payload_kg == 0.0
    assert [(c.time_s, c.offsets.payload_kg) for c in p.changes] == [(JUMP_FRACTION * t_s, 9.0)]
    for axis in axes.values():
        assert axis.config(BASE, 0.0, t_s) is BASE
        # every grid point is a valid environment
        for m in axis.ladder.magnitudes:
            axis.config(BASE, m, t_s)
        with pytest.raises(ValueError, match=axis.name):
            axis.config(BASE, axis.ladder.magnitudes[-1] * 1.5, t_s)
    with pytest.raises(ValueError, match="control steps"):
        axes["delay"].apply(BASE, 2.5, t_s)


def test_select_axes() -> None:
    assert [a.name for a in select_axes([])] == list(default_axes())
    assert [a.name for a in select_axes(["delay", "push"])] == ["delay", "push"]
    with pytest.raises(ValueError, match="unknown axis 'mass'.*payload"):
        select_axes(["mass"])
