import math

import numpy as np
import pytest

from annav_gym.planning import (
    ClearanceMap,
    PlannerConfig,
    SpeedLimits,
    plan_path,
    shortest_path_length,
    speed_profile,
)

RES = 0.05


def _grid():
    occ = np.zeros((80, 120), bool)  # 6 m x 4 m
    occ[0:55, 40:46] = True  # wall from below
    occ[25:80, 80:86] = True  # wall from above
    return occ


def _exact_clearance(occ, xy):
    """Distance from points to the occupied squares and the outside of the grid [m]."""
    rows, cols = np.nonzero(occ)
    lo_x, lo_y = cols * RES, rows * RES
    dx = np.maximum(np.maximum(lo_x[None] - xy[:, :1], xy[:, :1] - lo_x[None] - RES), 0.0)
    dy = np.maximum(np.maximum(lo_y[None] - xy[:, 1:], xy[:, 1:] - lo_y[None] - RES), 0.0)
    d = np.hypot(dx, dy).min(axis=1)
    h, w = occ.shape
    border = np.minimum.reduce([xy[:, 0], xy[:, 1], w * RES - xy[:, 0], h * RES - xy[:, 1]])
    return np.minimum(d, border)


def test_clearance_map_is_a_lower_bound():
    occ = _grid()
    cm = ClearanceMap.from_occupancy(occ, (0.0, 0.0), RES)
    xy = np.random.default_rng(1).uniform([0, 0], [6, 4], size=(3000, 2))
    exact = _exact_clearance(occ, xy)
    free = exact > 0
    assert np.all(cm.at(xy[free]) <= exact[free] + 1e-12)
    # and not uselessly loose: within a cell diagonal
    assert np.all(cm.at(xy[free]) >= exact[free] - 2 * RES)


@pytest.mark.parametrize("heading", [0.0, math.pi / 2, math.pi])
def test_smoothed_path_keeps_clearance_and_reaches_goal(heading):
    occ = _grid()
    cm = ClearanceMap.from_occupancy(occ, (0.0, 0.0), RES)
    cfg = PlannerConfig(radius_m=0.25)
    path = plan_path(cm, (0.6, 3.2, heading), (5.4, 0.6), cfg)
    assert path is not None
    t = np.linspace(0.0, path.duration_s + 2.0, 4000)
    ref = path.sample(t)
    xy = np.c_[ref.x, ref.y]
    assert np.all(_exact_clearance(occ, xy) >= cfg.radius_m)
    assert np.hypot(ref.x[-1] - 5.4, ref.y[-1] - 0.6) < 1e-9
    assert ref.v[-1] == 0.0 and ref.w[-1] == 0.0
    # the path winds through both gaps: longer than the straight line
    assert path.length_m > 1.15 * math.hypot(4.8, 2.6)


def test_speed_profile_respects_limits():
    occ = _grid()
    cm = ClearanceMap.from_occupancy(occ, (0.0, 0.0), RES)
    lim = SpeedLimits(v_max_mps=0.7, a_max_mps2=0.4, a_lat_mps2=0.3, v_min_mps=0.05)
    path = plan_path(cm, (0.6, 3.2, 0.0), (5.4, 0.6), PlannerConfig(radius_m=0.25, limits=lim))
    prof, curve = path.profile, path.curve
    assert np.all(prof.v <= lim.v_max_mps + 1e-12) and np.all(prof.v > 0)
    assert np.all(prof.v**2 * np.abs(curve.kappa) <= lim.a_lat_mps2 * (1 + 1e-9))
    assert np.all(np.abs(prof.a) <= lim.a_max_mps2 + 1e-12)
    # continuous time, on the curve phase: finite differences of the sampled speed
    t = np.linspace(path.turn_s, path.duration_s, 20001)[1:-1]
    ref = path.sample(t)
    assert np.all(np.abs(ref.v) <= lim.v_max_mps + 1e-12)
    assert np.all(np.abs(np.diff(ref.v) / np.diff(t)) <= lim.a_max_mps2 * (1 + 1e-6))
    assert np.all(np.abs(ref.dv) <= lim.a_max_mps2 + 1e-12)
    kappa = ref.w / ref.v
    assert np.all(ref.v**2 * np.abs(kappa) <= lim.a_lat_mps2 * 1.01)  # between nodes: 1 %


def test_speed_profile_closed_form_straight_line():
    s = np.linspace(0.0, 4.0, 401)
    lim = SpeedLimits(v_max_mps=1.0, a_max_mps2=0.5, a_lat_mps2=1.0, v_min_mps=0.1)
    prof = speed_profile(s, np.zeros_like(s), lim)
    # trapezoid: accelerate from 0.1 to 1 over (1 - 0.01) / (2 a) = 0.99 m, cruise, brake
    expected = np.minimum.reduce(
        [np.sqrt(0.01 + 2 * 0.5 * s), np.ones_like(s), np.sqrt(0.01 + 2 * 0.5 * (4.0 - s))]
    )
    np.testing.assert_allclose(prof.v, expected, rtol=1e-12, atol=1e-12)
    accel_t = (1.0 - 0.1) / 0.5
    cruise = (4.0 - 2 * 0.99) / 1.0
    assert prof.duration_s == pytest.approx(2 * accel_t + cruise, rel=1e-9)


def test_reference_is_consistent_with_its_derivatives():
    cm = ClearanceMap.from_occupancy(_grid(), (0.0, 0.0), RES)
    path = plan_path(cm, (0.6, 3.2, math.pi), (5.4, 0.6), PlannerConfig(radius_m=0.25))
    assert path.turn is not None  # faces away: turns on the spot first
    dt = 1e-4
    t = np.linspace(0.05, path.duration_s - 0.05, 997)
    a, b = path.sample(t - dt), path.sample(t + dt)
    ref = path.sample(t)
    np.testing.assert_allclose((b.x - a.x) / (2 * dt), ref.v * np.cos(ref.theta), atol=2e-3)
    np.testing.assert_allclose((b.y - a.y) / (2 * dt), ref.v * np.sin(ref.theta), atol=2e-3)
    dth = (b.theta - a.theta + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(dth / (2 * dt), ref.w, atol=2e-2)
    # the turn ends on the curve's start tangent
    end_turn = path.sample(np.array([path.turn_s - 1e-9, path.turn_s]))
    assert abs((end_turn.theta[1] - end_turn.theta[0] + np.pi) % (2 * np.pi) - np.pi) < 1e-6


def test_no_path_and_determinism():
    occ = np.zeros((40, 60), bool)
    occ[:, 30:32] = True  # a closed wall
    cm = ClearanceMap.from_occupancy(occ, (0.0, 0.0), RES)
    cfg = PlannerConfig(radius_m=0.2)
    assert plan_path(cm, (0.5, 1.0, 0.0), (2.5, 1.0), cfg) is None
    assert shortest_path_length(cm, (0.5, 1.0), (2.5, 1.0), 0.2) is None
    cm2 = ClearanceMap.from_occupancy(_grid(), (0.0, 0.0), RES)
    t = np.linspace(0, 30, 301)
    r1 = plan_path(cm2, (0.6, 3.2, 0.3), (5.4, 0.6), cfg).sample(t)
    r2 = plan_path(cm2, (0.6, 3.2, 0.3), (5.4, 0.6), cfg).sample(t)
    for name in ("x", "y", "theta", "v", "w", "dv", "dw"):
        assert np.array_equal(getattr(r1, name), getattr(r2, name))


def test_shortest_path_length_straight_and_validation():
    cm = ClearanceMap.from_occupancy(np.zeros((40, 80), bool), (0.0, 0.0), RES)
    assert shortest_path_length(cm, (0.5, 1.0), (3.5, 1.0), 0.3) == pytest.approx(3.0)
    with pytest.raises(ValueError, match="radius_m"):
        PlannerConfig(radius_m=-1.0)
    with pytest.raises(ValueError, match="v_min_mps"):
        SpeedLimits(v_max_mps=0.1, v_min_mps=0.2)
