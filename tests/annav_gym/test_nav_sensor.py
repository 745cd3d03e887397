"""The range sensor and the footprint clearance against closed forms and sphere tracing."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import annav_gym  # noqa: F401  (registers the ids)
from annav_gym.nav.maps import DIFFICULTIES, NavMap, random_map
from annav_gym.nav.sensor import RangeSensor
from annav_gym.nav.shapes import Box, Circle, Segment
from annav_gym.presets import make_robot

ROBOT = make_robot("pioneer_like").chassis
FRONT = ROBOT.footprint_offset_m + ROBOT.length_m / 2  # footprint front edge ahead of the axle


def ranges_on(nav_map: NavMap, **kwargs):
    """(true ranges, observed ranges, info) at the start of ``nav_map``."""
    env = gym.make("annav/Navigation-v0", map=nav_map, **kwargs)
    obs, info = env.reset(seed=0)
    first = env.unwrapped.obs_index["range_0"]
    return info["ranges_m"], obs[first:], info, env


def arena(*obstacles, start=(1.0, 3.0, 0.0)):
    return NavMap((0.0, 0.0, 10.0, 6.0), tuple(obstacles), start, (9.0, 5.0))


AHEAD = 16  # with 32 beams over a full turn, beam 16 points along the heading


def test_beam_to_a_wall_segment_is_the_analytic_distance():
    wall = Segment(3.0, 0.5, 3.0, 5.5, radius_m=0.05)
    ranges, obs, _, _ = ranges_on(arena(wall))
    assert ranges[AHEAD] == pytest.approx(3.0 - 0.05 - 1.0, abs=1e-12)
    # a beam at angle phi meets the wall's face x = 2.95 at (2.95 - 1) / cos(phi)
    angles = gym.make("annav/Navigation-v0").unwrapped.beam_angles
    for k in (14, 15, 17, 18):
        assert ranges[k] == pytest.approx(1.95 / math.cos(angles[k]), abs=1e-12)
    assert obs[AHEAD] == pytest.approx(1.95, abs=1e-6)  # noise off: the observation is exact


def test_beam_to_a_circle_is_the_analytic_distance():
    circle = Circle(4.0, 3.3, 0.5)
    ranges, _, _, env = ranges_on(arena(circle))
    angles = env.unwrapped.beam_angles
    for k in range(32):  # every beam: b - sqrt(r^2 - p^2) where it hits
        d = np.array([math.cos(angles[k]), math.sin(angles[k])])
        rel = np.array([3.0, 0.3])
        along, perp = rel @ d, abs(rel[0] * d[1] - rel[1] * d[0])
        if perp < 0.5 and along > 0:
            assert ranges[k] == pytest.approx(along - math.sqrt(0.25 - perp**2), abs=1e-12)
    assert ranges[AHEAD] == pytest.approx(3.0 - math.sqrt(0.25 - 0.09), abs=1e-12)


def test_beam_to_a_box_corner_is_the_analytic_distance():
    box = Box(4.0, 3.0, 0.5, 0.5, angle_rad=math.pi / 4)  # a corner points at the robot
    ranges, _, _, _ = ranges_on(arena(box))
    assert ranges[AHEAD] == pytest.approx(3.0 - 0.5 * math.sqrt(2.0), abs=1e-12)
    box = Box(4.0, 3.0, 0.5, 1.0)  # a face
    ranges, _, _, _ = ranges_on(arena(box))
    assert ranges[AHEAD] == pytest.approx(2.5, abs=1e-12)


def test_beams_to_the_arena_walls_and_the_range_limit():
    ranges, _, _, env = ranges_on(arena(), beam_range_m=20.0)
    angles = env.unwrapped.beam_angles
    assert ranges[AHEAD] == pytest.approx(9.0)  # to x = 10
    assert ranges[0] == pytest.approx(1.0)  # behind: to x = 0
    assert ranges[24] == pytest.approx(3.0)  # to the left (pi / 2): y = 6
    assert angles[24] == pytest.approx(math.pi / 2)
    short, _, _, _ = ranges_on(arena(), beam_range_m=2.0)
    assert short[AHEAD] == 2.0 and short[0] == pytest.approx(1.0)


def sphere_trace(nav_map: NavMap, o: np.ndarray, d: np.ndarray, r_max: float) -> float:
    """Distance to the first surface along the ray by sphere tracing the exact SDF."""
    t = 0.0
    for _ in range(10_000):
        s = nav_map.clearance(*(o + t * d))
        if s < 1e-10:
            return t
        t += s
        if t >= r_max:
            return r_max
    raise AssertionError("sphere tracing did not converge")


@pytest.mark.parametrize("difficulty", DIFFICULTIES)
def test_every_beam_matches_sphere_tracing_on_random_maps(difficulty):
    for seed in range(4):
        m = random_map(np.random.default_rng(seed), difficulty)
        ranges, _, _, env = ranges_on(m)
        x, y, th = m.start
        for k, a in enumerate(env.unwrapped.beam_angles):
            d = np.array([math.cos(th + a), math.sin(th + a)])
            assert ranges[k] == pytest.approx(sphere_trace(m, np.array([x, y]), d, 4.0), abs=1e-7)


def test_clearance_is_the_footprint_distance():
    circle = Circle(5.0, 3.0, 0.5)
    _, _, info, _ = ranges_on(NavMap((0, 0, 10, 6), (circle,), (3.0, 3.0, 0.0), (9.0, 5.0)))
    assert info["clearance_m"] == pytest.approx(5.0 - 0.5 - (3.0 + FRONT), abs=1e-12)
    wall = Segment(2.0, 4.0, 4.0, 4.0, radius_m=0.05)  # parallel to the robot's left side
    _, _, info, _ = ranges_on(NavMap((0, 0, 10, 6), (wall,), (3.0, 3.0, 0.0), (9.0, 5.0)))
    assert info["clearance_m"] == pytest.approx(1.0 - 0.05 - ROBOT.width_m / 2, abs=1e-12)
    box = Box(3.0, 1.0, 1.0, 0.25)  # below the robot
    _, _, info, _ = ranges_on(NavMap((0, 0, 10, 6), (box,), (3.0, 3.0, 0.0), (9.0, 5.0)))
    assert info["clearance_m"] == pytest.approx(2.0 - 0.25 - ROBOT.width_m / 2, abs=1e-12)


def test_noise_off_and_on_statistics():
    m = NavMap((0.0, 0.0, 6.0, 6.0), (), (3.0, 3.0, 0.3), (5.0, 5.0))
    std, n_steps = 0.05, 200

    def readings(**kwargs):
        env = gym.make("annav/Navigation-v0", map=m, beam_range_m=10.0, **kwargs)
        env.reset(seed=1)
        first = env.unwrapped.obs_index["range_0"]
        diffs, dropped = [], []
        for _ in range(n_steps):  # standing still: the true ranges stay the same
            obs, *_, info = env.step(np.zeros(2))
            diffs.append(obs[first:] - info["ranges_m"])
            dropped.append(obs[first:] == 10.0)
        return np.array(diffs), np.array(dropped)

    diffs, dropped = readings()
    assert np.abs(diffs).max() < 1e-6 and not dropped.any()
    diffs, _ = readings(range_noise_std_m=std)
    n = diffs.size
    assert abs(diffs.mean()) < 4 * std / math.sqrt(n)
    assert diffs.std() == pytest.approx(std, rel=0.05)
    _, dropped = readings(range_dropout=0.2)
    assert dropped.mean() == pytest.approx(0.2, abs=4 * math.sqrt(0.16 / dropped.size))


def test_beam_layout():
    full = RangeSensor(n_beams=8).angles()
    assert np.allclose(np.diff(full), math.pi / 4) and full[0] == pytest.approx(-math.pi)
    fan = RangeSensor(n_beams=5, fov_rad=math.pi).angles()
    assert np.allclose(fan, np.linspace(-math.pi / 2, math.pi / 2, 5))
    assert RangeSensor(n_beams=1, fov_rad=1.0).angles().tolist() == [0.0]


@pytest.mark.parametrize(
    "kwargs",
    [{"n_beams": 0}, {"n_beams": 2.5}, {"range_m": 0.0}, {"fov_rad": 7.0}, {"noise_std_m": -1},
     {"dropout": 1.5}, {"range_m": math.nan}],
)  # fmt: skip
def test_bad_sensor_values_raise(kwargs):
    with pytest.raises(ValueError):
        RangeSensor(**kwargs)


@pytest.mark.parametrize("difficulty", DIFFICULTIES)
def test_beams_match_pymunk_segment_queries_along_a_drive(difficulty):
    import pymunk

    env = gym.make("annav/Navigation-v0", difficulty=difficulty, n_moving=2).unwrapped
    _, info = env.reset(seed=11)
    space, reach = env.core.world.space, env.config.beam_range_m
    disagreements = 0
    for _ in range(60):
        _, _, terminated, _, info = env.step(np.array([4.0, 5.0]))
        x, y, th = info["pose"]
        for k, a in enumerate(env.beam_angles):
            end = (x + reach * math.cos(th + a), y + reach * math.sin(th + a))
            hit = space.segment_query_first((x, y), end, 0.0, pymunk.ShapeFilter(group=1))
            expected = reach if hit is None else hit.alpha * reach
            if abs(info["ranges_m"][k] - expected) > 1e-9:
                # pymunk takes a wall's flat face for the first hit of a beam that grazes
                # its end cap first: there the exact answer is the sphere-traced one
                assert isinstance(hit.shape, pymunk.Segment)
                d = np.array([math.cos(th + a), math.sin(th + a)])
                traced = sphere_trace(env.nav_map, np.array([x, y]), d, reach)
                assert info["ranges_m"][k] == pytest.approx(traced, abs=1e-7)
                assert traced < expected
                disagreements += 1
        if terminated:
            break
    assert disagreements <= 0.01 * 60 * len(env.beam_angles)  # rare grazing beams only
