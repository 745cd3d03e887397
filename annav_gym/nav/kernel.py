"""The navigation kernel: range sensor, footprint clearance, observation and reward of N robots.

Every obstacle reaches the kernel as primitives (see :class:`~annav_gym.nav.scene.Scene`):
discs ``[cx, cy, r]`` and convex quadrilaterals (four vertices counter-clockwise, each with
a bounding disc for culling). A box is one quad; a wall (a capsule) is a quad and two
discs; a moving obstacle is a disc. The arena bounds are four half-planes. The union of
a map's primitives is exactly its solid, so a beam's range is the distance along the beam
to the first primitive it meets (a ray caster, exact to round-off), and the footprint's
clearance is the least distance from its rectangle to any primitive.

All numba code of the navigation env lives in this one module (numba's on-disk cache is
keyed to the file of the cached function only, see :mod:`annav_gym.physics.core`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

CONST_FIELDS = (
    "radius_nominal_m", "track_nominal_m", "v_max_v", "beam_range_m", "sensor_offset_m",
    "fp_front_m", "fp_back_m", "fp_half_width_m", "w_progress", "w_goal", "w_collision",
    "w_time", "w_proximity", "progress_scale_m", "proximity_m", "position_bound_m",
)  # fmt: skip
"""Columns of the per-robot constant row (SI units)."""
CONST = {name: k for k, name in enumerate(CONST_FIELDS)}

OUT_FIELDS = (
    "r_progress", "r_goal", "r_collision", "r_time", "r_proximity", "reward", "goal_reached",
    "clearance_m", "goal_dist_m", "x_m", "y_m", "theta_rad", "v_mps", "w_radps",
)  # fmt: skip
"""Columns of the per-robot output row (true quantities, SI units)."""
OUT = {name: k for k, name in enumerate(OUT_FIELDS)}
N_OUT = len(OUT_FIELDS)
REWARD_TERMS = ("progress", "goal", "collision", "time", "proximity")
"""Names of the reward terms, in the order of the first output columns."""
N_BASE_OBS = 13
"""Observation entries before the ranges."""


@numba.njit(cache=True, inline="always")
def _may_hit(ox: float, oy: float, dx: float, dy: float, disc: np.ndarray, best: float) -> bool:
    """Whether the ray can meet the disc ``[cx, cy, r]`` nearer than ``best`` (a cheap cull)."""
    ex, ey = disc[0] - ox, disc[1] - oy
    along = ex * dx + ey * dy
    if along + disc[2] < 0.0 or along - disc[2] > best:
        return False
    return not abs(ex * dy - ey * dx) > disc[2]


@numba.njit(cache=True, inline="always")
def ray_circle(ox: float, oy: float, dx: float, dy: float, c: np.ndarray) -> float:
    """Distance along the unit ray ``o + t d`` to disc ``c = [cx, cy, r]`` (inf: no hit).

    A ray starting inside the disc hits it at 0.
    """
    mx, my = ox - c[0], oy - c[1]
    b = mx * dx + my * dy
    cc = mx * mx + my * my - c[2] * c[2]
    if cc <= 0.0:
        return 0.0
    if b > 0.0:
        return math.inf
    disc = b * b - cc
    if disc < 0.0:
        return math.inf
    return -b - math.sqrt(disc)


@numba.njit(cache=True, inline="always")
def ray_quad(ox: float, oy: float, dx: float, dy: float, q: np.ndarray) -> float:
    """Distance along the unit ray to the convex quad ``q`` (8 numbers, CCW; inf: no hit).

    Cyrus-Beck clipping against the four edges' half-planes; inside, the distance is 0.
    """
    t_in, t_out = 0.0, math.inf
    for e in range(4):
        ax, ay = q[2 * e], q[2 * e + 1]
        f = (e + 1) % 4
        bx, by = q[2 * f], q[2 * f + 1]
        nx, ny = by - ay, ax - bx  # outward normal of a CCW edge
        num = nx * (ax - ox) + ny * (ay - oy)  # > 0: origin inside this half-plane
        den = nx * dx + ny * dy
        if den == 0.0:
            if num < 0.0:
                return math.inf
        else:
            t = num / den
            if den < 0.0:
                t_in = max(t_in, t)
            else:
                t_out = min(t_out, t)
            if t_in > t_out:
                return math.inf
    return t_in


@numba.njit(cache=True, inline="always")
def ray_bounds(ox: float, oy: float, dx: float, dy: float, b: np.ndarray) -> float:
    """Distance along the unit ray from inside the box ``b = [x0, y0, x1, y1]`` to its side."""
    t = math.inf
    if dx > 0.0:
        t = min(t, (b[2] - ox) / dx)
    elif dx < 0.0:
        t = min(t, (b[0] - ox) / dx)
    if dy > 0.0:
        t = min(t, (b[3] - oy) / dy)
    elif dy < 0.0:
        t = min(t, (b[1] - oy) / dy)
    return max(t, 0.0)


@numba.njit(cache=True, inline="always")
def _point_segment(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    ex, ey = bx - ax, by - ay
    length2 = ex * ex + ey * ey
    t = 0.0 if length2 == 0.0 else min(1.0, max(0.0, ((px - ax) * ex + (py - ay) * ey) / length2))
    qx, qy = ax + t * ex - px, ay + t * ey - py
    return math.sqrt(qx * qx + qy * qy)


@numba.njit(cache=True, inline="always")
def _separated(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether convex CCW quads ``a`` and ``b`` are disjoint (separating axis test)."""
    for pair in range(2):
        p, r = (a, b) if pair == 0 else (b, a)
        for e in range(4):
            ax, ay = p[2 * e], p[2 * e + 1]
            f = (e + 1) % 4
            nx, ny = p[2 * f + 1] - ay, ax - p[2 * f]
            outside = True
            for v in range(4):
                if nx * (r[2 * v] - ax) + ny * (r[2 * v + 1] - ay) <= 0.0:
                    outside = False
                    break
            if outside:
                return True
    return False


@numba.njit(cache=True, inline="always")
def quad_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Distance between two convex CCW quads (0 when they overlap)."""
    if not _separated(a, b):
        return 0.0
    best = math.inf
    for pair in range(2):
        p, r = (a, b) if pair == 0 else (b, a)
        for v in range(4):
            px, py = p[2 * v], p[2 * v + 1]
            for e in range(4):
                f = (e + 1) % 4
                d = _point_segment(px, py, r[2 * e], r[2 * e + 1], r[2 * f], r[2 * f + 1])
                best = min(best, d)
    return best


@numba.njit(cache=True, inline="always")
def rect_point(lx: float, ly: float, front: float, back: float, half_w: float) -> float:
    """Signed distance from a point in the robot frame to the footprint rectangle."""
    cx, hl = 0.5 * (front + back), 0.5 * (front - back)
    qx, qy = abs(lx - cx) - hl, abs(ly) - half_w
    ox, oy = max(qx, 0.0), max(qy, 0.0)
    return math.sqrt(ox * ox + oy * oy) + min(max(qx, qy), 0.0)


@numba.njit(cache=True)
def observe(
    kin: np.ndarray,
    wheel: np.ndarray,
    noise: np.ndarray,
    u_now: np.ndarray,
    u_prev: np.ndarray,
    goal: np.ndarray,
    bounds: np.ndarray,
    circles: np.ndarray,
    n_circles: np.ndarray,
    quads: np.ndarray,
    quad_disc: np.ndarray,
    n_quads: np.ndarray,
    beam_dirs: np.ndarray,
    const: np.ndarray,
    range_noise: np.ndarray,
    collided: np.ndarray,
    dist_prev: np.ndarray,
    obs: np.ndarray,
    out: np.ndarray,
    ranges_true: np.ndarray,
) -> None:
    """Observations, true ranges, clearance, reward terms and flags of N robots.

    Args:
        kin: (N, 6) true axle kinematics [x, y, theta, v, v_lat, w].
        wheel: (N, 4) wheel speeds [rad/s] and currents [A].
        noise: (N, 5) additive sensor noise [dx, dy, dtheta, domega_l, domega_r].
        u_now: (N, 2) command applied this step [V].
        u_prev: (N, 2) the command before [V].
        goal: (N, 3) goal [x m, y m, radius m].
        bounds: (N, 4) arena ``[x0, y0, x1, y1]`` [m].
        circles: (N, KC, 3) discs ``[cx, cy, r]`` [m]; the first ``n_circles[i]`` are used.
        n_circles: (N,) number of discs.
        quads: (N, KQ, 8) convex quads, CCW vertices [m].
        quad_disc: (N, KQ, 3) bounding disc of each quad [m].
        n_quads: (N,) number of quads.
        beam_dirs: (B, 2) cosine and sine of the beam directions relative to the heading.
        const: (N, len(CONST_FIELDS)) constants.
        range_noise: (N, B) additive range noise [m]; NaN marks a dropped beam.
        collided: (N,) bool, the robot touched an obstacle this episode.
        dist_prev: (N,) true goal distance before the step [m] (the progress term's
            reference; the caller keeps it, so observing twice gives the same numbers).
        obs: (N, N_BASE_OBS + B) float32 output.
        out: (N, N_OUT) output (:data:`OUT_FIELDS`).
        ranges_true: (N, B) output, noise-free ranges [m].
    """
    n_beams = beam_dirs.shape[0]
    fp = np.empty(8)
    for i in range(kin.shape[0]):
        k = const[i]
        x, y, th = kin[i, 0], kin[i, 1], kin[i, 2]
        c, s = math.cos(th), math.sin(th)
        r_max = k[3]
        # ---- range sensor (true pose): cull primitives out of reach, then cast every beam
        ox, oy = x + c * k[4], y + s * k[4]
        for b in range(n_beams):
            cb, sb = beam_dirs[b, 0], beam_dirs[b, 1]
            dx, dy = c * cb - s * sb, s * cb + c * sb
            best = min(r_max, ray_bounds(ox, oy, dx, dy, bounds[i]))
            for j in range(n_circles[i]):
                q = circles[i, j]
                if _may_hit(ox, oy, dx, dy, q, best):
                    best = min(best, ray_circle(ox, oy, dx, dy, q))
            for j in range(n_quads[i]):
                if _may_hit(ox, oy, dx, dy, quad_disc[i, j], best):
                    best = min(best, ray_quad(ox, oy, dx, dy, quads[i, j]))
            ranges_true[i, b] = best
        # ---- clearance of the footprint rectangle (true pose)
        front, back, half_w = k[5], k[6], k[7]
        for v in range(4):
            lx = front if v == 0 or v == 1 else back
            ly = -half_w if v == 0 or v == 3 else half_w
            fp[2 * v], fp[2 * v + 1] = x + c * lx - s * ly, y + s * lx + c * ly
        clear = math.inf
        bd = bounds[i]
        for v in range(4):
            px, py = fp[2 * v], fp[2 * v + 1]
            clear = min(clear, px - bd[0], bd[2] - px, py - bd[1], bd[3] - py)
        for j in range(n_circles[i]):
            q = circles[i, j]
            ex, ey = q[0] - x, q[1] - y
            clear = min(clear, rect_point(c * ex + s * ey, -s * ex + c * ey, front, back,
                                          half_w) - q[2])  # fmt: skip
        for j in range(n_quads[i]):
            q = quad_disc[i, j]
            ex, ey = q[0] - x, q[1] - y
            if rect_point(c * ex + s * ey, -s * ex + c * ey, front, back, half_w) - q[2] < clear:
                clear = min(clear, quad_distance(fp, quads[i, j]))
        clear = max(clear, 0.0)
        # ---- observation (measured pose and encoders)
        xm, ym, thm = x + noise[i, 0], y + noise[i, 1], th + noise[i, 2]
        cm, sm = math.cos(thm), math.sin(thm)
        gx, gy = goal[i, 0] - xm, goal[i, 1] - ym
        row = obs[i]
        bound = k[15]
        row[0] = min(bound, max(-bound, cm * gx + sm * gy))
        row[1] = min(bound, max(-bound, -sm * gx + cm * gy))
        row[2] = min(bound, math.sqrt(gx * gx + gy * gy))
        row[3], row[4] = min(bound, max(-bound, xm)), min(bound, max(-bound, ym))
        row[5], row[6] = sm, cm
        om_l, om_r = wheel[i, 0] + noise[i, 3], wheel[i, 1] + noise[i, 4]
        r, track = k[0], k[1]
        row[7] = min(5.0, max(-5.0, 0.5 * r * (om_l + om_r)))
        row[8] = min(20.0, max(-20.0, r * (om_r - om_l) / track))
        row[9], row[10] = min(100.0, max(-100.0, om_l)), min(100.0, max(-100.0, om_r))
        row[11], row[12] = u_now[i, 0], u_now[i, 1]
        for b in range(n_beams):
            z = range_noise[i, b]
            z = r_max if math.isnan(z) else ranges_true[i, b] + z
            row[N_BASE_OBS + b] = min(r_max, max(0.0, z))
        # ---- reward terms (true state), bounded
        tx, ty = goal[i, 0] - x, goal[i, 1] - y
        dist = math.sqrt(tx * tx + ty * ty)
        reached = dist < goal[i, 2]
        o = out[i]
        o[0] = min(1.0, max(-1.0, (dist_prev[i] - dist) / k[13]))
        o[1] = 1.0 if reached else 0.0
        o[2] = -1.0 if collided[i] else 0.0
        o[3] = -1.0
        o[4] = -min(1.0, max(0.0, 1.0 - clear / k[14]))
        o[5] = k[8] * o[0] + k[9] * o[1] + k[10] * o[2] + k[11] * o[3] + k[12] * o[4]
        o[6] = 1.0 if reached else 0.0
        o[7], o[8] = clear, dist
        o[9], o[10], o[11], o[12], o[13] = x, y, th, kin[i, 3], kin[i, 5]
