"""Navigation maps and occupancy grids: shapes' distances, determinism, grading, solvability."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import ndimage

from annav_gym.nav.grid import connected, occupancy_grid, robot_radius_m
from annav_gym.nav.maps import DIFFICULTIES, NavMap, random_map
from annav_gym.nav.shapes import Box, Circle, MovingCircle, Segment
from annav_gym.presets import make_robot


def test_circle_distance_closed_form():
    c = Circle(1.0, 2.0, 0.5)
    assert c.distance(4.0, 6.0) == pytest.approx(5.0 - 0.5)
    assert c.distance(1.0, 2.0) == pytest.approx(-0.5)


def test_box_distance_closed_form():
    b = Box(0.0, 0.0, 1.0, 0.5, angle_rad=math.pi / 2)  # long side along y
    assert b.distance(0.0, 3.0) == pytest.approx(2.0)
    assert b.distance(2.5, 0.0) == pytest.approx(2.0)
    assert b.distance(0.5 + 3.0, 1.0 + 4.0) == pytest.approx(5.0)  # from the corner
    assert b.distance(0.0, 0.0) == pytest.approx(-0.5)
    corners = b.corners()
    assert np.allclose([b.distance(*p) for p in corners], 0.0, atol=1e-12)


def test_segment_distance_closed_form():
    s = Segment(0.0, 0.0, 2.0, 0.0, radius_m=0.1)
    assert s.distance(1.0, 1.0) == pytest.approx(0.9)
    assert s.distance(-3.0, 4.0) == pytest.approx(4.9)  # beyond the end: to the end point
    assert s.distance(1.0, 0.0) == pytest.approx(-0.1)


@pytest.mark.parametrize(
    "make",
    [lambda: Circle(0, 0, 0), lambda: Circle(0, math.nan, 1), lambda: Box(0, 0, -1, 1),
     lambda: Segment(0, 0, 1, 1, radius_m=0), lambda: MovingCircle(0, 0, 1, math.inf, 0),
     lambda: NavMap((0, 0, -1, 1), (), (0.5, 0.5, 0), (0.5, 0.5)),
     lambda: NavMap((0, 0, 1, 1), (), (2.0, 0.5, 0), (0.5, 0.5)),
     lambda: NavMap((0, 0, 1, 1), ("wall",), (0.5, 0.5, 0), (0.5, 0.5)),
     lambda: NavMap((0, 0, 1, 1), (), (0.5, 0.5, 0), (0.5, 0.5), difficulty="extreme"),
     lambda: NavMap((0, 0, 1, 1), (), (0.5, 0.5, 0), (0.5, 0.5), goal_radius_m=0.0)],
)  # fmt: skip
def test_bad_values_raise(make):
    with pytest.raises(ValueError):
        make()


def test_random_map_refuses_bad_arguments():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="difficulty"):
        random_map(rng, "extreme")
    with pytest.raises(ValueError, match="size_m"):
        random_map(rng, "easy", size_m=(1.0, 1.0))


@pytest.mark.parametrize("difficulty", DIFFICULTIES)
def test_same_seed_same_map_and_json_round_trip(difficulty):
    a = random_map(np.random.default_rng(7), difficulty, n_moving=2)
    b = random_map(np.random.default_rng(7), difficulty, n_moving=2)
    assert a == b
    assert a != random_map(np.random.default_rng(8), difficulty, n_moving=2)
    assert NavMap.from_json(json.loads(json.dumps(a.to_json()))) == a


@pytest.mark.parametrize("difficulty", DIFFICULTIES)
def test_maps_solvable_for_the_inflated_robot(difficulty):
    radius = robot_radius_m(make_robot("pioneer_like"))
    for seed in range(40):
        m = random_map(np.random.default_rng(seed), difficulty, robot_radius_m=radius)
        # independently: an 8-connected flood fill without corner cutting on the grid
        grid = occupancy_grid(m, 0.05, radius)
        free = ~grid.occupied
        labels, _ = ndimage.label(free, structure=np.ones((3, 3)))
        s, g = grid.cell_of(*m.start[:2]), grid.cell_of(*m.goal)
        assert free[s] and free[g] and labels[s] == labels[g], (difficulty, seed)
        # start and goal keep the robot's radius from every obstacle and wall
        assert m.clearance(*m.start[:2]) > radius and m.clearance(*m.goal) > radius
        assert math.dist(m.start[:2], m.goal) >= 0.6 * 7.0


def test_difficulty_grading_is_monotone():
    radius = robot_radius_m(make_robot("pioneer_like"))

    def stats(difficulty):
        maps = [random_map(np.random.default_rng(s), difficulty) for s in range(25)]
        density = [occupancy_grid(m, 0.05).occupied.mean() for m in maps]
        count = [len(m.obstacles) for m in maps]
        free = [(~occupancy_grid(m, 0.05, radius).occupied).mean() for m in maps]
        return np.mean(density), np.mean(count), -np.mean(free)

    levels = np.array([stats(d) for d in DIFFICULTIES])
    # obstacle density, obstacle count and the robot's lost free space grow with the level
    assert np.all(np.diff(levels, axis=0) > 0), levels


def test_disconnected_map_is_detected():
    wall = Segment(3.0, -1.0, 3.0, 8.0, radius_m=0.1)  # splits the arena in two
    m = NavMap((0, 0, 6, 6), (wall,), (1.0, 3.0, 0.0), (5.0, 3.0))
    assert not connected(m, 0.3)
    open_map = NavMap((0, 0, 6, 6), (Segment(3.0, -1.0, 3.0, 4.0, 0.1),), (1.0, 3.0, 0.0),
                      (5.0, 3.0))  # fmt: skip
    assert connected(open_map, 0.3)


def test_grid_cells_and_inflation():
    m = NavMap((0, 0, 4, 2), (Circle(2.0, 1.0, 0.3),), (0.5, 1.0, 0.0), (3.5, 1.0))
    grid = occupancy_grid(m, resolution_m=0.1)
    assert grid.shape == (20, 40)
    row, col = grid.cell_of(2.0, 1.0)
    assert grid.occupied[row, col] and grid.in_bounds(row, col)
    assert np.allclose(grid.center_of(*grid.cell_of(0.55, 1.45)), (0.55, 1.45))
    assert not grid.in_bounds(-1, 0) and not grid.in_bounds(0, 40)
    # every occupied cell's centre is within the inflation of an obstacle or a wall
    inflated = occupancy_grid(m, resolution_m=0.1, inflate_m=0.25)
    rows, cols = np.nonzero(inflated.occupied)
    xs, ys = np.array([inflated.center_of(r, c) for r, c in zip(rows, cols, strict=True)]).T
    assert np.all(m.distances(xs, ys) <= 0.25)
    rows, cols = np.nonzero(~inflated.occupied)
    xs, ys = np.array([inflated.center_of(r, c) for r, c in zip(rows, cols, strict=True)]).T
    assert np.all(m.distances(xs, ys) > 0.25)
    assert inflated.occupied.sum() > grid.occupied.sum()
    with pytest.raises(ValueError):
        occupancy_grid(m, resolution_m=0.0)
    with pytest.raises(ValueError):
        occupancy_grid(m, inflate_m=-1.0)


def test_robot_radius_holds_the_footprint():
    robot = make_robot("pioneer_like")
    c = robot.chassis
    corners = [(c.footprint_offset_m + sx * c.length_m / 2, sy * c.width_m / 2)
               for sx in (-1, 1) for sy in (-1, 1)]  # fmt: skip
    assert robot_radius_m(robot, 0.0) == pytest.approx(max(math.hypot(*p) for p in corners))
