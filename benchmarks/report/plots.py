"""Plots of a results directory (PNG + PDF): trajectories, error over time, metric bars.

Called through :func:`benchmarks.report.make_plots`. matplotlib is imported inside the
functions, and figures are built with :class:`matplotlib.figure.Figure` (no pyplot, no global
backend or figure registry: nothing to close, safe headless and inside other GUIs).
Missing or unreadable series files are skipped.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from annav_gym.metrics import METRIC_INFO
from benchmarks.report.tables import aggregate
from benchmarks.results import EpisodeRecord, RunDir, load_results, read_series

BAR_METRICS: tuple[str, ...] = (
    "rms_pos_err_m", "rms_heading_err_rad", "control_effort_v2s", "success",
)  # fmt: skip
"""Metrics with a grouped bar chart (scenarios on x, one bar per agent, 95% CI)."""


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name)


def _save(fig: Any, out_dir: Path, stem: str) -> list[Path]:
    paths = [out_dir / f"{stem}.png", out_dir / f"{stem}.pdf"]
    fig.savefig(paths[0], dpi=150, metadata={"Software": None})
    fig.savefig(paths[1], metadata={"CreationDate": None, "Creator": None, "Producer": None})
    return paths


def _seed_bands(series: list[dict[str, np.ndarray]]) -> tuple[np.ndarray, ...]:
    """Time grid of the longest episode; median, min and max of ``pos_err_m`` over seeds.

    Each seed is interpolated onto the grid and counts only up to its own end (episodes that
    terminated early).
    """
    t = max((s["t_s"] for s in series), key=len)
    stack = np.array([np.interp(t, s["t_s"], s["pos_err_m"], right=np.nan) for s in series])
    with warnings.catch_warnings():  # all-NaN columns (NaN in the data) stay NaN, silently
        warnings.simplefilter("ignore", RuntimeWarning)
        return t, np.nanmedian(stack, axis=0), np.nanmin(stack, axis=0), np.nanmax(stack, axis=0)


def make_plots(run_dir: Path, out_dir: Path,
               records: Sequence[EpisodeRecord] | None = None) -> list[Path]:  # fmt: skip
    """Write the plots of a results directory into ``out_dir``; return the written paths.

    Per scenario: ``trajectories_<scenario>`` (reference and each agent's path for its
    lowest seed with a series, equal axes) and ``error_<scenario>`` (``pos_err_m`` over time:
    median over seeds, shaded between min and max). Per metric of :data:`BAR_METRICS` with
    data: ``bars_<metric>`` (scenarios on x, one bar per agent, 95% bootstrap CI). A scenario
    whose series are all missing gets no trajectory/error plot.
    """
    from matplotlib.figure import Figure

    run_dir, out_dir = Path(run_dir), Path(out_dir)
    run = RunDir(run_dir)
    records = load_results(run_dir) if records is None else list(records)
    out_dir.mkdir(parents=True, exist_ok=True)
    agents = list(dict.fromkeys(r.agent for r in records))
    scenarios = list(dict.fromkeys(r.scenario for r in records))
    colors = {a: f"C{i % 10}" for i, a in enumerate(agents)}
    written: list[Path] = []
    for sc in scenarios:
        per_agent: dict[str, list[dict[str, np.ndarray]]] = {}
        for a in agents:
            seeds = sorted(r.seed for r in records if r.agent == a and r.scenario == sc)
            loaded = [read_series(run.series_path(a, sc, k)) for k in seeds]
            if found := [s for s in loaded if s is not None]:
                per_agent[a] = found
        if not per_agent:
            continue
        fig = Figure(figsize=(6.0, 5.0), layout="constrained")
        ax = fig.add_subplot()
        ref = next(iter(per_agent.values()))[0]["reference_pose"]
        ax.plot(ref[:, 0], ref[:, 1], "k--", lw=1.5, label="reference")
        for a, ss in per_agent.items():
            ax.plot(ss[0]["pose"][:, 0], ss[0]["pose"][:, 1], color=colors[a], lw=1.2, label=a)
        ax.set(xlabel="x [m]", ylabel="y [m]", title=f"{sc}: paths (lowest seed)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
        written += _save(fig, out_dir, f"trajectories_{_safe(sc)}")

        fig = Figure(figsize=(7.0, 4.0), layout="constrained")
        ax = fig.add_subplot()
        positive = True
        for a, ss in per_agent.items():
            t, med, lo, hi = _seed_bands(ss)
            ax.fill_between(t, lo, hi, color=colors[a], alpha=0.2, lw=0)
            ax.plot(t, med, color=colors[a], lw=1.2, label=f"{a} (n={len(ss)})")
            positive = positive and bool(np.all(lo > 0))
        if positive:
            ax.set_yscale("log")
        ax.set(xlabel="t [s]", ylabel="position error [m]",
               title=f"{sc}: median over seeds, band = min..max")  # fmt: skip
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize="small")
        written += _save(fig, out_dir, f"error_{_safe(sc)}")

    present = {m for r in records for m in r.metrics}
    aggs = aggregate(records, [m for m in BAR_METRICS if m in present])
    for metric in BAR_METRICS:
        cells = {(g.agent, g.scenario): g for g in aggs if g.metric == metric}
        if not cells:
            continue
        fig = Figure(figsize=(max(6.0, 1.2 * len(scenarios) + 2.0), 4.0), layout="constrained")
        ax = fig.add_subplot()
        width = 0.8 / max(1, len(agents))
        x = np.arange(len(scenarios), dtype=np.float64)
        for i, a in enumerate(agents):
            gs = [cells.get((a, s)) for s in scenarios]
            mean = np.array([np.nan if g is None else g.mean for g in gs])
            err = np.array([[0.0, 0.0] if g is None else [g.mean - g.ci_low, g.ci_high - g.mean]
                            for g in gs]).T  # fmt: skip
            ax.bar(x + (i - (len(agents) - 1) / 2) * width, mean, width, yerr=np.clip(err, 0, None),
                   capsize=2, color=colors[a], label=a)  # fmt: skip
        info = METRIC_INFO.get(metric)
        ax.set_xticks(x, scenarios, rotation=30, ha="right")
        ax.set_ylabel(f"{metric} [{info.unit if info else '-'}]")
        ax.set_title(f"{metric}: mean over seeds, 95% bootstrap CI")
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize="small")
        written += _save(fig, out_dir, f"bars_{metric}")
    return written
