"""The error signal of the neural feed-forward's learning step (issue #12, docs/neural_ff.md).

Feedback-error learning moves ``U_ff`` to cancel ``U_fb``. At a nearly constant input that
update is an integrator of ``U_fb`` in series with the PID's own integrator, and on slower
robots the loop oscillated. :func:`shape_error` gives the step a phase-advanced ``U_fb``
(a lead of ``lead_steps`` updates) and cuts its rate, per velocity mode, while ``U_fb``
keeps changing sign: still feedback-error learning with ``U_fb`` as the error signal.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def shape_error(
    e: np.ndarray, active: np.ndarray, fresh: np.ndarray, state: np.ndarray, p: np.ndarray
) -> None:  # pragma: no cover - compiled (its behaviour is tested through update())
    """Phase lead and per-mode rate adaptation of the error ``e`` (2, N), in place.

    ``state`` rows: previous ``e`` (2), running mean of the mode errors (2) and of their
    magnitudes (2), rate factors (2). ``p = [lead, blend, threshold, floor, keep, climb]``;
    ``lead = 0`` disables the lead, ``blend = 0`` the adaptation. Inactive robots keep
    ``e = 0`` and their state; their next active update has no lead (``fresh``).
    """
    lead, blend, threshold, floor, keep, climb = p[0], p[1], p[2], p[3], p[4], p[5]
    for j in range(e.shape[1]):
        if not active[j]:
            fresh[j] = True
            continue
        e0, e1 = e[0, j], e[1, j]
        if lead > 0.0:
            p0, p1 = (e0, e1) if fresh[j] else (state[0, j], state[1, j])
            fresh[j] = False
            state[0, j], state[1, j] = e0, e1
            e0, e1 = e0 + lead * (e0 - p0), e1 + lead * (e1 - p1)
        if blend > 0.0:
            v, w = 0.5 * (e0 + e1), 0.5 * (e1 - e0)  # velocity modes
            state[2, j] += blend * (v - state[2, j])  # running mean of e ...
            state[3, j] += blend * (w - state[3, j])
            state[4, j] += blend * (abs(v) - state[4, j])  # ... and of |e|
            state[5, j] += blend * (abs(w) - state[5, j])
            for m in range(2):
                if abs(state[2 + m, j]) < threshold * state[4 + m, j]:  # sign keeps changing
                    state[6 + m, j] = max(floor, state[6 + m, j] * keep)
                else:
                    state[6 + m, j] = min(1.0, state[6 + m, j] + climb)
            v, w = v * state[6, j], w * state[7, j]
            e0, e1 = v - w, v + w
        e[0, j], e[1, j] = e0, e1
