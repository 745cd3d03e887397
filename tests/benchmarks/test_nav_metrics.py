import math

import numpy as np
import pytest

from annav_gym.nav.maps import NavMap
from annav_gym.nav.shapes import Circle
from benchmarks.nav_metrics import NavEpisodeRecorder


def _map():
    # a disc between start and goal: the shortest path bends around it
    return NavMap((0.0, 0.0, 6.0, 4.0), (Circle(3.0, 2.0, 0.5),), (1.0, 2.0, 0.0), (5.0, 2.0))


def _infos(xs, ys, goal_at=None, collided_at=None):
    out = [{"pose": [xs[0], ys[0], 0.0], "map": _map()}]
    for k in range(1, len(xs)):
        out.append({"pose": [xs[k], ys[k], 0.0], "clearance_m": 0.2 + 0.01 * k,
                    "electrical_energy_j": 0.5, "goal_reached": goal_at == k,
                    "collided": collided_at == k})  # fmt: skip
    return out


def test_straight_drive_metrics_closed_form():
    rec = NavEpisodeRecorder(control_dt=0.1, radius_m=0.3, time_limit_s=40.0)
    xs = np.linspace(1.0, 5.0, 41)  # 0.1 m per step, 40 steps (drives through the disc)
    for info in _infos(xs, np.full(41, 2.0), goal_at=40):
        rec.add(info, reward=1.0)
    m = rec.metrics()
    assert m["success"] == 1.0 and m["collision"] == 0.0
    assert m["time_to_goal_s"] == pytest.approx(4.0)
    assert m["path_length_m"] == pytest.approx(4.0)
    # straight through the disc is shorter than any clear path: SPL = L* / L* = 1 (clipped)
    assert m["spl"] == 1.0
    assert m["min_clearance_m"] == pytest.approx(0.21)
    assert m["electrical_energy_j"] == pytest.approx(20.0)
    assert m["episode_return"] == pytest.approx(41.0)


def test_spl_of_a_long_detour_and_shortest_length_bounds():
    rec = NavEpisodeRecorder(control_dt=0.1, radius_m=0.3, time_limit_s=40.0)
    best = NavEpisodeRecorder(0.1, 0.3, 40.0)
    best.nav_map = _map()
    l_star = best.shortest_length_m() + 0.3  # the full path (the default goal radius)
    # around a disc of radius 0.8 (0.5 + 0.3) between (1,2) and (5,2): tangent-arc-tangent
    d, r = 2.0, 0.8
    exact = 2 * math.sqrt(d * d - r * r) + 2 * r * (math.pi / 2 - math.acos(r / d)) * 1
    assert exact - 1e-9 <= l_star + 0.02  # pruned grid path is near the any-angle optimum
    assert l_star <= exact * 1.08
    # a detour via y = 0.5: 1.5 + 4 + 1.5 = 7 m
    xs = np.r_[np.full(16, 1.0), np.linspace(1.0, 5.0, 41)[1:], np.full(15, 5.0)]
    ys = np.r_[np.linspace(2.0, 0.5, 16), np.full(40, 0.5), np.linspace(0.5, 2.0, 16)[1:]]
    for info in _infos(xs, ys, goal_at=len(xs) - 1):
        rec.add(info)
    m = rec.metrics()
    assert m["path_length_m"] == pytest.approx(7.0)
    assert m["spl"] == pytest.approx((l_star - 0.3) / 7.0)  # into the goal disc (0.3 m)


def test_collision_and_timeout():
    rec = NavEpisodeRecorder(control_dt=0.1, radius_m=0.3, time_limit_s=40.0)
    for info in _infos(np.linspace(1, 2, 11), np.full(11, 2.0), collided_at=10):
        rec.add(info, terminated=True)
    m = rec.metrics()
    assert (m["success"], m["collision"], m["spl"]) == (0.0, 1.0, 0.0)
    assert m["time_to_goal_s"] == 40.0
    with pytest.raises(ValueError, match="control_dt"):
        NavEpisodeRecorder(0.0, 0.3, 40.0)
