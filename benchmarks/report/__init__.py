"""Turn a run directory of ``annav-bench run`` into paper-ready statistics, tables and plots.

Input: a run directory (:mod:`benchmarks.results`). Output of :func:`report` (default
``<run_dir>/report``): ``summary.csv`` (long format, every metric), ``summary.md`` and
``summary.tex`` (one table per main metric, best per scenario in bold), ``summary.txt``
(the terminal tables) and the plots of :mod:`benchmarks.report.plots`.
"""

from __future__ import annotations

from pathlib import Path

from benchmarks.report.tables import (
    MAIN_METRICS,
    Aggregate,
    aggregate,
    check_metric,
    format_table,
    tex_escape,
    write_tables,
)
from benchmarks.results import EpisodeRecord, load_results

__all__ = ["MAIN_METRICS", "Aggregate", "aggregate", "format_table", "make_plots", "report",
           "tex_escape", "write_tables"]  # fmt: skip


def make_plots(
    run_dir: Path, out_dir: Path, records: list[EpisodeRecord] | None = None
) -> list[Path]:
    """Trajectory, error-over-time and bar plots (PNG + PDF); see :mod:`benchmarks.report.plots`."""
    from benchmarks.report import plots

    return plots.make_plots(run_dir, out_dir, records)


def report(run_dir: Path, out_dir: Path | None = None, plots: bool = True,
           metric: str = "rms_pos_err_m") -> str:  # fmt: skip
    """Load, aggregate, write the tables (and plots) into ``out_dir``; return the terminal text.

    Args:
        run_dir: Results directory of ``annav-bench run``.
        out_dir: Output directory (default ``run_dir / "report"``).
        plots: Also write the plots.
        metric: Metric of the first terminal table (a success-rate table follows).

    Raises:
        ValueError: No results in ``run_dir``, an unknown ``metric``, or ``out_dir`` is a file.
    """
    run_dir = Path(run_dir)
    records = load_results(run_dir)
    aggs = aggregate(records)
    check_metric(aggs, metric)
    out = Path(out_dir) if out_dir is not None else run_dir / "report"
    if out.exists() and not out.is_dir():
        raise ValueError(f"report directory {out} exists and is not a directory")
    write_tables(aggs, out)
    if plots:
        make_plots(run_dir, out, records)
    parts = [format_table(aggs, metric)]
    if metric != "success" and any(g.metric == "success" for g in aggs):
        parts.append(format_table(aggs, "success"))
    text = "\n\n".join(parts)
    (out / "summary.txt").write_text(text + "\n", encoding="utf-8")
    return text
