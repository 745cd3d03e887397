"""From a grid path to a curvature-continuous curve that keeps its clearance.

1. :func:`shortcut`: greedy line-of-sight pruning of the A* cell centres (a waypoint is
   dropped when the straight segment that skips it keeps ``radius_m + margin_m`` of
   clearance).
2. :func:`fit_spline`: a cubic spline ``p(u)`` through the waypoints, parametrised by chord
   length (C2, so its curvature is continuous wherever ``p'(u) != 0``), optionally leaving
   the start along a given heading, with zero curvature at the end.
3. :func:`smooth`: fits, samples the curve densely and checks the clearance lower bound
   (:meth:`~annav_gym.planning.clearance.ClearanceMap.at`) at every sample; where it is
   below ``radius_m`` the dropped grid point in the middle of that span is put back and
   the spline refitted, until the curve is clear (or nothing is left to put back: ``None``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline  # type: ignore[import-untyped]

from annav_gym.planning.clearance import ClearanceMap

SAMPLE_STEP_M = 0.01
"""Spacing of the dense samples used for checks, arc length and the speed profile [m]."""
MIN_PARAM_SPEED = 0.2
"""Smallest accepted ``|p'(u)|`` (a cusp below it means the curve turns back on itself)."""


def segment_clear(clearance: ClearanceMap, a: np.ndarray, b: np.ndarray, required_m: float) -> bool:
    """Whether every point of segment ``a``-``b`` has clearance >= ``required_m``."""
    n = max(2, int(math.ceil(float(np.hypot(*(b - a))) / (0.5 * clearance.resolution_m))) + 1)
    pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    return bool(np.all(clearance.at(pts) >= required_m))


def shortcut(points: np.ndarray, clearance: ClearanceMap, required_m: float) -> list[int]:
    """Indices of the waypoints kept by greedy line-of-sight pruning of ``points`` (K, 2).

    From each kept point the next kept one is the last point of the run that it sees with
    ``required_m`` of clearance (the scan stops at the first blocked one). The first and
    last points are always kept.
    """
    keep = [0]
    i, k = 0, len(points)
    while i < k - 1:
        j = i + 1
        while j + 1 < k and segment_clear(clearance, points[i], points[j + 1], required_m):
            j += 1
        keep.append(j)
        i = j
    return keep


@dataclass(frozen=True, eq=False)
class SmoothCurve:
    """A C2 cubic spline ``p(u)`` and its dense samples.

    Attributes:
        spline: ``scipy`` cubic spline of ``(x, y)`` [m] over the chord-length parameter
            ``u`` [m].
        u: Dense parameter samples (spacing ~:data:`SAMPLE_STEP_M`).
        s: Arc length [m] at ``u`` (trapezoidal integral of ``|p'(u)|``).
        kappa: Curvature [1/m] at ``u``.
        waypoints: (K, 2) points the spline interpolates [m].
    """

    spline: CubicSpline
    u: np.ndarray
    s: np.ndarray
    kappa: np.ndarray
    waypoints: np.ndarray

    @property
    def length_m(self) -> float:
        """Arc length of the curve [m]."""
        return float(self.s[-1])

    def geometry(self, u: np.ndarray) -> tuple[np.ndarray, ...]:
        """Position (n, 2), heading [rad], curvature [1/m] and dkappa/ds [1/m^2] at ``u``."""
        d0, d1 = self.spline(u), self.spline(u, 1)
        d2, d3 = self.spline(u, 2), self.spline(u, 3)
        sp2 = d1[:, 0] ** 2 + d1[:, 1] ** 2
        sp = np.sqrt(sp2)
        num = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
        den = sp2 * sp
        dnum = d1[:, 0] * d3[:, 1] - d1[:, 1] * d3[:, 0]
        dden = 3.0 * sp * (d1[:, 0] * d2[:, 0] + d1[:, 1] * d2[:, 1])
        kappa = num / den
        dkappa_ds = (dnum * den - num * dden) / (den * den) / sp
        return d0, np.arctan2(d1[:, 1], d1[:, 0]), kappa, dkappa_ds

    def u_of_s(self, s: np.ndarray) -> np.ndarray:
        """Parameter at arc lengths ``s`` (linear between the dense samples)."""
        return np.interp(s, self.s, self.u)


def fit_spline(waypoints: np.ndarray, start_heading: float | None) -> SmoothCurve | None:
    """Chord-length cubic spline through ``waypoints`` (K >= 2, distinct consecutive points).

    Args:
        waypoints: (K, 2) points [m].
        start_heading: Unit tangent at the start along this heading [rad]; ``None``:
            zero curvature there instead.

    Returns:
        The curve, or ``None`` when ``|p'(u)|`` drops below :data:`MIN_PARAM_SPEED`
        (the heading would make the curve fold back).
    """
    chords = np.hypot(*np.diff(waypoints, axis=0).T)
    u_knots = np.concatenate(([0.0], np.cumsum(chords)))
    start: tuple[int, object]
    if start_heading is None:
        start = (2, np.zeros(2))
    else:
        start = (1, np.array([math.cos(start_heading), math.sin(start_heading)]))
    spline = CubicSpline(u_knots, waypoints, axis=0, bc_type=(start, (2, np.zeros(2))))
    n = max(2, int(math.ceil(u_knots[-1] / SAMPLE_STEP_M)) + 1)
    u = np.linspace(0.0, u_knots[-1], n)
    d1 = spline(u, 1)
    speed = np.hypot(d1[:, 0], d1[:, 1])
    if np.min(speed) < MIN_PARAM_SPEED:
        return None
    s = np.concatenate(([0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(u))))
    d2 = spline(u, 2)
    kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / speed**3
    return SmoothCurve(spline, u, s, kappa, waypoints)


def smooth(
    points: np.ndarray,
    clearance: ClearanceMap,
    radius_m: float,
    margin_m: float,
    start_heading: float | None = None,
    max_refinements: int = 200,
) -> SmoothCurve | None:
    """A curvature-continuous curve along ``points`` with clearance >= ``radius_m``.

    Args:
        points: (K, 2) grid path [m], start first.
        clearance: The clearance field.
        radius_m: Clearance every point of the curve keeps (the inflation) [m].
        margin_m: Extra clearance the straight shortcuts keep, room for the spline [m].
        start_heading: Leave the start along this heading [rad] (``None``: free).
        max_refinements: Most points put back.

    Returns:
        The curve, or ``None`` when no clear curve was found.
    """
    pts = np.asarray(points, dtype=np.float64)
    keep = shortcut(pts, clearance, radius_m + margin_m)
    for _ in range(max_refinements + 1):
        curve = fit_spline(pts[keep], start_heading)
        if curve is None:
            bad_u = 0.0
        else:
            lb = clearance.at(curve.spline(curve.u))
            if np.all(lb >= radius_m):
                return curve
            bad_u = float(curve.u[int(np.argmax(lb < radius_m))])
        knots = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(pts[keep], axis=0).T))))
        span = min(int(np.searchsorted(knots, bad_u, side="right")) - 1, len(keep) - 2)
        lo, hi = keep[max(span, 0)], keep[max(span, 0) + 1]
        if hi - lo < 2:  # no grid point left between them: try the neighbouring spans
            gaps = [(keep[j + 1] - keep[j], j) for j in range(len(keep) - 1)]
            near = [j for j in (span - 1, span + 1) if 0 <= j < len(keep) - 1]
            near = [j for j in near if keep[j + 1] - keep[j] >= 2]
            if not near:
                if all(g < 2 for g, _ in gaps):
                    return None
                near = [max(gaps)[1]]
            lo, hi = keep[near[0]], keep[near[0] + 1]
        keep = sorted({*keep, (lo + hi) // 2})
    return None
