import math

import numpy as np
import pytest

from annav_gym.planning import astar, octile, path_cost

SQ2 = math.sqrt(2.0)


def _valid(cells, occ):
    for (r0, c0), (r1, c1) in zip(cells, cells[1:], strict=False):
        assert max(abs(r1 - r0), abs(c1 - c0)) == 1
        assert not occ[r1, c1]
        if r1 != r0 and c1 != c0:  # no corner cutting
            assert not occ[r0, c1] and not occ[r1, c0]


def test_empty_grid_cost_is_octile_distance():
    occ = np.zeros((12, 9), bool)
    for goal in [(0, 0), (11, 8), (3, 7), (11, 0), (5, 5)]:
        cells = astar(occ, (2, 1), goal)
        assert cells[0] == (2, 1) and cells[-1] == goal
        _valid(cells, occ)
        assert path_cost(cells) == pytest.approx(octile((2, 1), goal), abs=1e-12)


def test_wall_with_gap_known_shortest_length():
    # wall in column 5, rows 0..8 blocked, gap at row 9; start (0, 0) goal (0, 10)
    occ = np.zeros((10, 11), bool)
    occ[0:9, 5] = True
    cells = astar(occ, (0, 0), (0, 10))
    _valid(cells, occ)
    # must pass (9, 5); no corner cutting around (8, 5): reach (9, 4) then (9, 5), (9, 6).
    # (0,0)->(9,4): octile 9 + 4 (sqrt2-1); (9,4)->(9,6): 2; (9,6)->(0,10): same as first leg
    leg = 9 + 4 * (SQ2 - 1)
    assert path_cost(cells) == pytest.approx(2 * leg + 2, abs=1e-12)
    assert (9, 5) in cells


def test_no_corner_cutting_between_diagonal_blocks():
    occ = np.zeros((2, 2), bool)
    occ[0, 1] = occ[1, 0] = True
    assert astar(occ, (0, 0), (1, 1)) is None


def test_no_path_returns_none():
    occ = np.zeros((6, 6), bool)
    occ[:, 3] = True
    assert astar(occ, (0, 0), (5, 5)) is None
    occ2 = np.zeros((4, 4), bool)
    occ2[2, 2] = True
    assert astar(occ2, (0, 0), (2, 2)) is None  # goal occupied
    assert astar(occ2, (2, 2), (0, 0)) is None  # start occupied


def test_start_equals_goal():
    assert astar(np.zeros((3, 3), bool), (1, 1), (1, 1)) == [(1, 1)]


def test_cell_cost_detour_and_validation():
    occ = np.zeros((3, 5), bool)
    cost = np.ones((3, 5))
    cost[1, 1:4] = 10.0  # the straight row is expensive: go around through row 0 or 2
    cells = astar(occ, (1, 0), (1, 4), cost)
    assert all(r != 1 for r, _ in cells[1:-1])
    assert path_cost(cells) == pytest.approx(2 * SQ2 + 2, abs=1e-12)
    with pytest.raises(ValueError, match="cell_cost"):
        astar(occ, (1, 0), (1, 4), np.zeros((3, 5)))
    with pytest.raises(ValueError, match="outside"):
        astar(occ, (5, 0), (1, 4))
    with pytest.raises(ValueError, match="bool"):
        astar(np.zeros((3, 3)), (0, 0), (1, 1))


def test_random_grids_match_dijkstra():
    from scipy.sparse import lil_matrix
    from scipy.sparse.csgraph import dijkstra

    rng = np.random.default_rng(0)
    for _ in range(5):
        occ = rng.random((15, 15)) < 0.25
        occ[0, 0] = occ[14, 14] = False
        n = occ.size
        g = lil_matrix((n, n))
        for r in range(15):
            for c in range(15):
                if occ[r, c]:
                    continue
                for dr in (-1, 0, 1):
                    for dc in (-1, 0, 1):
                        rn, cn = r + dr, c + dc
                        if (dr or dc) and 0 <= rn < 15 and 0 <= cn < 15 and not occ[rn, cn]:
                            if dr and dc and (occ[r, cn] or occ[rn, c]):
                                continue
                            g[r * 15 + c, rn * 15 + cn] = SQ2 if dr and dc else 1.0
        ref = dijkstra(g.tocsr(), indices=0)[n - 1]
        cells = astar(occ, (0, 0), (14, 14))
        if math.isinf(ref):
            assert cells is None
        else:
            _valid(cells, occ)
            assert path_cost(cells) == pytest.approx(ref, abs=1e-9)
