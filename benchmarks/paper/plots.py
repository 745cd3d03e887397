"""The figures of ``annav-bench reproduce-paper`` (matplotlib, PNG + PDF, no pyplot).

:func:`write_figures` draws the paper's figures 2-8 and the Lyapunov figure from the runs
of :mod:`benchmarks.paper.run`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.paper.run import PaperRun

FIGURES = tuple(
    "fig2_velocity_pid fig3_velocity_feedforward fig4_motor_voltages fig5_velocity_errors "
    "fig6_trajectory fig7_error_norm fig8_position_errors fig_lyapunov".split()
)
"""File stems written by :func:`reproduce_paper` (each as ``.png`` and ``.pdf``)."""

Line = tuple[np.ndarray, np.ndarray, str, str]  # x, y, matplotlib format, label
_VEL = ((0, "v", "m/s"), (1, r"\omega", "rad/s"))


def _save(fig: Any, out_dir: Path, stem: str) -> None:
    """Write ``stem.png`` and ``stem.pdf`` and release the figure."""
    for ext in ("png", "pdf"):
        fig.savefig(out_dir / f"{stem}.{ext}", dpi=120)
    fig.clf()


def _panels(title: str, panels: Sequence[tuple[str, Sequence[Line]]]) -> tuple[Any, Any]:
    """One column of time plots, one per ``(ylabel, lines)``; returns the figure and axes."""
    from matplotlib.figure import Figure  # pyplot-free: Agg canvas, no global state

    fig = Figure(figsize=(7.5, 0.8 + 2.4 * len(panels)), layout="constrained")
    axes = fig.subplots(len(panels), 1, squeeze=False)[:, 0]
    for ax, (ylabel, lines) in zip(axes, panels, strict=True):
        for x, y, fmt, label in lines:
            ax.plot(x, y, fmt, label=label, lw=1.1)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best", ncol=min(3, len(lines)), framealpha=0.8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    return fig, axes


def case_label(run: PaperRun, tex: bool = True) -> str:
    """``q0 = [...], K = [...]`` of a run."""
    (x, y, th), g = run.q0, run.gains
    q0 = "$q_0$" if tex else "q0"
    return (
        f"{q0} = [{x:g} m, {y:g} m, {math.degrees(th):g} deg], K = [{g.k1:g}, {g.k2:g}, {g.k3:g}]"
    )


def write_figures(runs: dict[str, PaperRun], out_dir: Path) -> None:
    """Write every figure of :data:`FIGURES`."""
    from matplotlib.figure import Figure

    pid, ff, cases = runs["pid"], runs["ff"], {c: runs[c] for c in "ab"}
    titles = (
        "Fig. 2  Velocity control: PID control",
        "Fig. 3  Velocity control: feed-forward control",
    )
    for run, title, stem in zip((pid, ff), titles, FIGURES, strict=False):
        t = run.t_s
        panels = [
            (f"${s}$ [{unit}]", [
                (t[:-1], run.eta_c[:, i], "-", f"${s}_c$ (command)"),
                (t, run.eta[:, i], "--", f"${s}$ (robot)"),
                (t, run.eta_r[:, i], ":", f"${s}_r$ (reference)"),
            ])
            for i, s, unit in _VEL
        ]  # fmt: skip
        _save(_panels(title, panels)[0], out_dir, stem)
    tc = ff.t_s[:-1]
    panels = [
        (f"$U_{w}$ [V]", [
            (tc, ff.u[:, i], "-", f"$U_{w} = U_{{fb}} + U_{{ff}}$"),
            (tc, ff.u_fb[:, i], "-", "$U_{fb}$ (PID)"),
            (tc, ff.u_ff[:, i], "-", "$U_{ff}$ (neural)"),
        ])
        for i, w in enumerate("lr")
    ]  # fmt: skip
    title = "Fig. 4  Feed-forward control: dc motor voltages (left, right wheel)"
    _save(_panels(title, panels)[0], out_dir, FIGURES[2])
    panels = [
        (f"${s}_c - {s}$ [{unit}]", [
            (tc, pid.velocity_error[:, i], "-", "PID only"),
            (tc, ff.velocity_error[:, i], "-", "PID + neural feed-forward"),
        ])
        for i, s, unit in _VEL
    ]  # fmt: skip
    _save(_panels("Fig. 5  Errors on velocities", panels)[0], out_dir, FIGURES[3])

    fig = Figure(figsize=(11.0, 5.8), layout="constrained")
    for ax, (c, run) in zip(fig.subplots(1, 2), cases.items(), strict=True):
        ax.plot(*run.reference_pose[:, :2].T, "--", color="grey", label="reference $q_r$")
        ax.plot(*run.pose[:, :2].T, lw=1.2, label="robot $q$")
        ax.plot(*run.pose[0, :2], "o", color="C3", label="robot start")
        ax.plot(*run.reference_pose[0, :2], "x", color="k", label="reference start")
        ax.set(xlabel="x [m]", ylabel="y [m]", aspect="equal")
        ax.set_title(f"{c}) {case_label(run)}", fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    fig.suptitle("Fig. 6  Trajectory tracking (PID + neural feed-forward)")
    _save(fig, out_dir, FIGURES[4])

    def norm(c: str, t0: float = 0.0) -> Line:
        run = cases[c]
        keep = run.t_s[:-1] >= t0 - 1e-9
        y = np.linalg.norm(run.velocity_error, axis=1)
        return run.t_s[:-1][keep], y[keep], "-", f"{c}) {case_label(run)}"

    panels = [
        (r"$\|\eta_c - \eta\|$", [norm(c) for c in cases]),
        (r"$\|\eta_c - \eta\|$ after 2 s", [norm(c, 2.0) for c in cases]),
    ]
    title = r"Fig. 7  Error norm $\|e_c\|$, $e_c = \eta_c - \eta$ [m/s, rad/s]"
    _save(_panels(title, panels)[0], out_dir, FIGURES[5])
    errs = [("$e_x$ [m]", 1.0), ("$e_y$ [m]", 1.0), (r"$e_\theta$ [deg]", 180.0 / math.pi)]
    panels = [
        (label, [(r.t_s, k * r.e_p[:, i], "-", f"{c})") for c, r in cases.items()])
        for i, (label, k) in enumerate(errs)
    ]
    title = "Fig. 8  Positioning errors $e_p$ (fig. 6 cases a, b)"
    _save(_panels(title, panels)[0], out_dir, FIGURES[6])

    panels = [
        ("V (eq. 7)", [(r.t_s, r.lyapunov, "-", f"{c}) V") for c, r in cases.items()]),
        ("dV/dt [m^2/s]", [(r.t_s, r.lyapunov_dot, "-", f"{c}) dV/dt") for c, r in cases.items()]),
    ]
    title = "Eq. 7 along the fig. 6 runs (eq. 8 claims dV/dt <= 0; dots: dV/dt > 0)"
    fig, axes = _panels(title, panels)
    axes[0].set_yscale("log")
    axes[1].set_yscale("symlog", linthresh=1e-5)
    for i, (c, r) in enumerate(cases.items()):
        up = r.lyapunov_dot > 0
        label = f"{c}) dV/dt > 0: {100 * up.mean():.0f}% of samples"
        axes[1].plot(r.t_s[up], r.lyapunov_dot[up], ".", ms=2.5, color=f"C{i}", label=label)
    axes[1].legend(fontsize=8, loc="lower right", ncol=2)
    _save(fig, out_dir, FIGURES[7])


# ------------------------------------------------------------------------- report
