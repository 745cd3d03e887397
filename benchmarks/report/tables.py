"""Statistics and tables of a run's records: terminal, CSV, Markdown and LaTeX.

Statistics per (agent, scenario, metric) cell, over the seeds that have the metric: mean,
sample std (``ddof=1``), interquartile mean and a percentile-bootstrap 95% CI of the mean.
Each cell's bootstrap draws from its own generator, seeded from the report seed and the
cell's names, so a cell's CI does not change when agents or scenarios are added. Agents and
scenarios are ordered as in the manifest (names missing there follow, sorted). Only numpy is
needed.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from annav_gym.metrics import METRIC_INFO
from benchmarks.report.stats import bootstrap_ci, cell_rng, iqm
from benchmarks.results import EpisodeRecord

MAIN_METRICS: tuple[str, ...] = (
    "rms_pos_err_m", "max_pos_err_m", "final_pos_err_m", "rms_heading_err_rad",
    "settling_time_s", "rms_eta_err", "control_effort_v2s", "electrical_energy_j",
    "saturation_share", "success",
)  # fmt: skip
"""Metrics of the Markdown/LaTeX tables (the CSV holds every metric)."""

CSV_HEADER = ("agent", "scenario", "metric", "unit", "n", "mean", "std", "iqm", "ci_low",
              "ci_high")  # fmt: skip
MAX_WIDTH = 120
"""Width budget of :func:`format_table`; wider tables are split into agent column groups."""


@dataclass(frozen=True)
class Aggregate:
    """Statistics of one metric of one (agent, scenario) cell over its seeds."""

    agent: str
    scenario: str
    metric: str
    n: int
    mean: float
    std: float
    iqm: float
    ci_low: float
    ci_high: float


def _metric_order(records: Sequence[EpisodeRecord]) -> list[str]:
    present = {m for r in records for m in r.metrics}
    return [m for m in METRIC_INFO if m in present] + sorted(present - set(METRIC_INFO))


def aggregate(records: Sequence[EpisodeRecord], metrics: Sequence[str] | None = None,
              n_boot: int = 2000, seed: int = 0) -> list[Aggregate]:  # fmt: skip
    """Statistics per (agent, scenario, metric) over the seeds that have the metric.

    Non-finite values count as missing. Cells come in record order, metrics in ``metrics``
    order (default: every metric present, in :data:`METRIC_INFO` order). The CI of a cell
    uses a generator seeded from ``(seed, crc32(agent), crc32(scenario), crc32(metric))``.

    Raises:
        ValueError: A metric name is neither known nor present in the records.
    """
    names = list(metrics) if metrics is not None else _metric_order(records)
    known = set(METRIC_INFO) | {m for r in records for m in r.metrics}
    unknown = [m for m in names if m not in known]
    if unknown:
        raise ValueError(f"unknown metric(s) {unknown}; valid: {', '.join(sorted(known))}")
    cells: dict[tuple[str, str], list[EpisodeRecord]] = {}
    for r in records:
        cells.setdefault((r.agent, r.scenario), []).append(r)
    out: list[Aggregate] = []
    for (agent, scenario), recs in cells.items():
        for m in names:
            x = np.array([r.metrics[m] for r in recs if m in r.metrics], dtype=np.float64)
            x = x[np.isfinite(x)]
            if x.size == 0:
                continue
            lo, hi = bootstrap_ci(x, cell_rng(seed, agent, scenario, m), n_boot=n_boot)
            std = float(np.std(x, ddof=1)) if x.size > 1 else 0.0
            out.append(Aggregate(agent, scenario, m, int(x.size), float(np.mean(x)), std,
                                 iqm(x), lo, hi))  # fmt: skip
    return out


# ---------------------------------------------------------------- tables


def _lower_is_better(metric: str) -> bool:
    info = METRIC_INFO.get(metric)
    return True if info is None else info.lower_is_better


def _unit(metric: str) -> str:
    info = METRIC_INFO.get(metric)
    return "" if info is None else info.unit


def _decimals(values: Sequence[float]) -> int:
    """Decimals showing 3 significant digits of the largest magnitude (0 to 6)."""
    top = max((abs(v) for v in values if math.isfinite(v)), default=0.0)
    return 2 if top == 0.0 else int(min(6, max(0, 2 - math.floor(math.log10(top)))))


@dataclass(frozen=True)
class _Grid:
    """The cells of one metric's table, with the number format and the best-of rules."""

    metric: str
    agents: list[str]
    scenarios: list[str]
    cells: dict[tuple[str, str], Aggregate]
    decimals: int

    def fmt(self, v: float) -> str:
        return f"{v:.{self.decimals}f}"

    def best(self, values: dict[str, float]) -> set[str]:
        """Agents whose displayed value equals the best of ``values`` (none if < 2 values)."""
        if len(values) < 2:
            return set()
        top = self.fmt((min if _lower_is_better(self.metric) else max)(values.values()))
        return {a for a, v in values.items() if self.fmt(v) == top}

    def overall(self) -> dict[str, tuple[float, int]]:
        """Per agent: the mean over scenarios of its cell means, and its number of scenarios."""
        out: dict[str, tuple[float, int]] = {}
        for a in self.agents:
            means = [c.mean for s in self.scenarios if (c := self.cells.get((a, s)))]
            if means:
                out[a] = (float(np.mean(means)), len(means))
        return out

    def render(self, cell: Callable[[Aggregate], str], bold: Callable[[str], str],
               esc: Callable[[str], str], missing: str,
               ) -> tuple[list[list[str]], list[str]]:  # fmt: skip
        """Body rows (escaped scenario name first) and the mean-over-scenarios cells."""
        rows = []
        for s in self.scenarios:
            best = self.best({a: c.mean for a in self.agents if (c := self.cells.get((a, s)))})
            row = [esc(s)]
            for a in self.agents:
                c = self.cells.get((a, s))
                row.append(missing if c is None else bold(cell(c)) if a in best else cell(c))
            rows.append(row)
        overall, n_s, total = self.overall(), len(self.scenarios), []
        best = self.best({a: m for a, (m, k) in overall.items() if k == n_s})
        for a in self.agents:
            m = overall.get(a)
            txt = missing if m is None else self.fmt(m[0])
            txt += "" if m is None or m[1] == n_s else f" ({m[1]}/{n_s})"
            total.append(bold(txt) if a in best else txt)
        return rows, total


def _grid(aggs: Sequence[Aggregate], metric: str, agents: Sequence[str] | None = None,
          scenarios: Sequence[str] | None = None) -> _Grid:  # fmt: skip
    sel = [g for g in aggs if g.metric == metric]
    agents = list(agents) if agents is not None else list(dict.fromkeys(g.agent for g in sel))
    if scenarios is None:
        scenarios = list(dict.fromkeys(g.scenario for g in sel))
    cells = {(g.agent, g.scenario): g for g in sel if g.agent in agents and g.scenario in scenarios}
    return _Grid(
        metric, agents, list(scenarios), cells, _decimals([c.mean for c in cells.values()])
    )


def check_metric(aggs: Sequence[Aggregate], metric: str) -> None:
    """``ValueError`` listing the valid metrics unless ``metric`` is known or present."""
    valid = list(METRIC_INFO) + sorted({g.metric for g in aggs} - set(METRIC_INFO))
    if metric not in valid:
        raise ValueError(f"unknown metric {metric!r}; valid metrics: {', '.join(valid)}")


def _title(metric: str) -> tuple[str, str]:
    """``"metric [unit]"`` and ``"description (lower is better)"``."""
    info = METRIC_INFO.get(metric)
    better = "lower" if _lower_is_better(metric) else "higher"
    desc = f"{info.description} ({better} is better)" if info else f"({better} is better)"
    return f"{metric} [{_unit(metric) or '-'}]", desc


def _cut(s: str, width: int) -> str:
    return s if len(s) <= width else s[: width - 1] + "~"


def format_table(aggs: Sequence[Aggregate], metric: str = "rms_pos_err_m",
                 agents: Sequence[str] | None = None, scenarios: Sequence[str] | None = None,
                 ) -> str:  # fmt: skip
    """Terminal table of one metric: rows scenarios, columns agents, ``mean [95% CI]``.

    The best agent per scenario is starred; the last row is the mean over scenarios (with
    ``(k/N)`` when an agent lacks some scenarios, and then never starred). Tables wider than
    120 columns are split into groups of agent columns; long names are cut (``~``).

    Raises:
        ValueError: ``metric`` is unknown (the message lists the valid names).
    """
    check_metric(aggs, metric)
    g = _grid(aggs, metric, agents, scenarios)
    ns = sorted({c.n for c in g.cells.values()})
    n_txt = "-" if not ns else str(ns[0]) if len(ns) == 1 else f"{ns[0]}-{ns[-1]}"
    lines = [": ".join(_title(metric)),
             f"mean [95% bootstrap CI] over seeds (n = {n_txt} per cell); * = best"]  # fmt: skip
    if not g.agents or not g.scenarios:
        return "\n".join([*lines, "(no data)"])
    rows, total = g.render(lambda c: f"{g.fmt(c.mean)} [{g.fmt(c.ci_low)}, {g.fmt(c.ci_high)}]",
                           lambda t: t + "*", str, "-")  # fmt: skip
    last = "mean over scenarios"
    col0 = min(28, max(len(last), *(len(s) for s in g.scenarios)))
    width = {a: max(len(r[j + 1]) for r in [*rows, [""] + total]) for j, a in enumerate(g.agents)}
    groups: list[list[int]] = [[]]
    for j, a in enumerate(g.agents):
        used = col0 + sum(width[g.agents[i]] + 2 for i in groups[-1])
        if groups[-1] and used + width[a] + 2 > MAX_WIDTH:
            groups.append([])
        groups[-1].append(j)
    for group in groups:
        ws = [col0] + [width[g.agents[j]] for j in group]
        table = [["scenario"] + [g.agents[j] for j in group], ["-" * w for w in ws]]
        table += [[r[0]] + [r[j + 1] for j in group] for r in rows]
        table += [table[1], [last] + [total[j] for j in group]]
        lines.append("")
        for row in table:
            cells = (_cut(v, w).ljust(w) for v, w in zip(row, ws, strict=True))
            lines.append("  ".join(cells).rstrip())
    return "\n".join(lines)


_TEX = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#",
        "_": r"\_", "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}",
        "^": r"\textasciicircum{}", "|": r"\textbar{}", "<": r"\textless{}",
        ">": r"\textgreater{}"}  # fmt: skip


def tex_escape(s: str) -> str:
    """Escape the LaTeX special characters of plain text."""
    return "".join(_TEX.get(ch, ch) for ch in s)


def _markdown(g: _Grid) -> list[str]:
    name, desc = _title(g.metric)
    rows, total = g.render(lambda c: f"{g.fmt(c.mean)} ± {g.fmt(c.std)}", lambda t: f"**{t}**",
                           lambda s: s.replace("|", "\\|"), "–")  # fmt: skip
    lines = [f"### {name}", "", f"{desc}; mean ± std over seeds, best per row in bold.", "",
             "| scenario | " + " | ".join(a.replace("|", "\\|") for a in g.agents) + " |",
             "|---|" + "---:|" * len(g.agents)]  # fmt: skip
    lines += ["| " + " | ".join(r) + " |" for r in [*rows, ["*mean over scenarios*", *total]]]
    return [*lines, ""]


def _latex(g: _Grid) -> list[str]:
    name, desc = _title(g.metric)
    rows, total = g.render(lambda c: f"{g.fmt(c.mean)} $\\pm$ {g.fmt(c.std)}",
                           lambda t: f"\\textbf{{{t}}}", tex_escape, "--")  # fmt: skip
    caption = f"{tex_escape(name)}: {tex_escape(desc)}; mean $\\pm$ std over seeds, best in bold."
    lines = [r"\begin{table}[htbp]", r"\centering", f"\\caption{{{caption}}}",
             f"\\label{{tab:{g.metric.replace('_', '-')}}}",
             r"\begin{tabular}{l" + "r" * len(g.agents) + "}", r"\toprule",
             " & ".join(["Scenario", *map(tex_escape, g.agents)]) + r" \\",
             r"\midrule"]  # fmt: skip
    lines += [" & ".join(r) + r" \\" for r in rows]
    lines += [r"\midrule", " & ".join(["Mean over scenarios", *total]) + r" \\"]
    return [*lines, r"\bottomrule", r"\end{tabular}", r"\end{table}", ""]


def write_tables(aggs: Sequence[Aggregate], out_dir: Path,
                 metrics: Sequence[str] = MAIN_METRICS) -> list[Path]:  # fmt: skip
    r"""Write ``summary.csv`` (every aggregate), ``summary.md`` and ``summary.tex``.

    The Markdown and LaTeX files hold one table per metric of ``metrics`` that has data
    (rows scenarios, columns agents, ``mean ± std``, best per row in bold); the LaTeX tables
    need ``\usepackage{booktabs}``. CSV floats are written with ``repr`` (they parse back
    exactly).

    Returns:
        The written paths.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_HEADER)
    for g in aggs:
        w.writerow([g.agent, g.scenario, g.metric, _unit(g.metric), g.n, repr(g.mean),
                    repr(g.std), repr(g.iqm), repr(g.ci_low), repr(g.ci_high)])  # fmt: skip
    grids = [g for g in (_grid(aggs, m) for m in metrics) if g.agents and g.scenarios]
    md = ["# Benchmark summary", "", *(ln for g in grids for ln in _markdown(g))]
    tex = ["% annav-bench summary tables; requires \\usepackage{booktabs}", ""]
    tex += [ln for g in grids for ln in _latex(g)]
    paths = []
    for name, text in (("summary.csv", buf.getvalue()), ("summary.md", "\n".join(md)),
                       ("summary.tex", "\n".join(tex))):  # fmt: skip
        path = out_dir / name
        path.write_text(text, encoding="utf-8")
        paths.append(path)
    return paths
