"""``annav-bench``: the benchmark command line.

Sub-commands import their heavy dependencies (torch, SB3, matplotlib) only when they run,
so ``annav-bench --help`` and ``annav-bench list`` start fast.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from annav_gym import __version__

if TYPE_CHECKING:
    from benchmarks.scenario import Scenario

DEFAULT_SUITE = "v2"
QUICK_SCENARIOS = ("test-lissajous", "test-lane-change", "test-heavy-worn")
QUICK_STEPS = 500
DEFAULT_SEEDS = "0-4"
DEFAULT_OUT = "results/default"
MAX_SEEDS = 100_000
ROBUST_SEEDS = "0-2"
ROBUST_STEPS = 500
ROBUST_QUICK_AGENTS = ("paper", "pid", "ideal")
ROBUST_QUICK_STEPS = 250


def parse_seeds(text: str) -> list[int]:
    """``"0-4"`` -> [0, 1, 2, 3, 4]; ``"1,5,9"`` -> [1, 5, 9]; mixed forms allowed."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            if "-" in part.strip()[1:]:
                lo, hi = (int(x) for x in part.split("-", 1))
                if hi - lo >= MAX_SEEDS or len(seeds) + hi - lo >= MAX_SEEDS:
                    raise argparse.ArgumentTypeError(
                        f"seeds {text!r} name more than {MAX_SEEDS:,} seeds; at most "
                        f"{MAX_SEEDS:,} per run"
                    )
                seeds.extend(range(lo, hi + 1))
            elif part.strip():
                seeds.append(int(part))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"seeds must look like '0-4' or '1,5,9', got {text!r}"
        ) from None
    if not seeds or len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise argparse.ArgumentTypeError(f"seeds must be distinct integers >= 0, got {text!r}")
    return seeds


def _names(values: list[str] | None, option: str) -> list[str]:
    """Names from ``a b`` or ``a,b`` forms, each once, in order (``[]`` if not given).

    Raises:
        ValueError: The option was given without a name.
    """
    if values is None:
        return []
    names = list(dict.fromkeys(n for v in values for n in v.split(",") if n.strip()))
    if not names:
        raise ValueError(f"{option} was given without a name; leave it out for the defaults")
    return names


def _out_dir(text: str | None, default: str, option: str = "--out") -> Path:
    """The path of an output directory option (``ValueError`` for '' or an existing file)."""
    if text is not None and not text.strip():
        raise ValueError(f"{option} must name a directory, got ''")
    path = Path(text or default)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{option} {path} exists and is not a directory")
    return path


def _list(args: argparse.Namespace) -> int:
    from benchmarks.registry import AGENTS, entry_point_agents
    from benchmarks.scenario import TASKS
    from benchmarks.scenarios import all_scenarios

    print(f"Scenarios (suite {args.suite}):")
    for s in all_scenarios(args.suite):
        print(f"  {s.name:24s} [{', '.join(s.tags)}] {s.description}")
    for task in TASKS:
        print(f"\nAgents ({task}):")
        for spec in (s for s in AGENTS.values() if s.task == task):
            flag = "" if spec.default else " (not run by default)"
            print(f"  {spec.name:24s} {spec.description}{flag}")
    for name, path in entry_point_agents().items():
        print(f"  {name:24s} {path} (installed package; not run by default)")
    print("\n  or any 'package.module:attr': a factory (context, scenario) -> Agent,")
    print("  or an agent class")
    return 0


SLURM_OPTIONS = ("slurm_partition", "slurm_time", "slurm_cpus_per_task",
                 "slurm_array_parallelism", "slurm_folder")  # fmt: skip


def backend_options(args: argparse.Namespace, out: Path) -> dict[str, object]:
    """The :func:`~benchmarks.run.backends.make_backend` options of ``--backend``.

    For every sub-command that runs jobs (:func:`add_backend_arguments` adds the options;
    ``--workers`` sizes the local pool or the local Ray instance; ``out`` is the output
    directory, next to which submitit's folder goes by default).

    Raises:
        ValueError: An option of another backend (``--address`` without ``--backend ray``,
            a ``--slurm-*`` option without ``--backend slurm``).
    """
    if args.address is not None and args.backend != "ray":
        raise ValueError(f"--address is an option of --backend ray, not {args.backend}")
    given = [o for o in SLURM_OPTIONS if getattr(args, o) is not None]
    if given and args.backend != "slurm":
        flags = ", ".join("--" + o.replace("_", "-") for o in given)
        raise ValueError(f"{flags}: options of --backend slurm, not {args.backend}")
    workers = getattr(args, "workers", None)
    start_method = getattr(args, "start_method", None)
    if start_method is not None and args.backend != "local":
        raise ValueError(f"--start-method is an option of --backend local, not {args.backend}")
    if args.backend == "local":
        return {"workers": workers, "start_method": start_method}
    if args.backend == "ray":
        return {"address": args.address, "num_cpus": workers}
    if workers is not None:
        raise ValueError("--workers is not an option of --backend slurm; use "
                         "--slurm-cpus-per-task and --slurm-array-parallelism")  # fmt: skip
    options: dict[str, object] = {
        "folder": Path(args.slurm_folder or f"{out}.slurm"),
        "partition": args.slurm_partition,
        "time_min": args.slurm_time,
        "cpus_per_task": args.slurm_cpus_per_task,
        "array_parallelism": args.slurm_array_parallelism,
    }
    return {k: v for k, v in options.items() if v is not None}


def choose_scenarios(args: argparse.Namespace) -> list[Scenario]:
    """The scenarios of ``annav-bench run``: files, names, tags, suite, split and ``--quick``."""
    from benchmarks import scenarios

    names, tags = _names(args.scenarios, "--scenarios"), _names(args.tags, "--tags")
    from_files = []
    for path in args.scenario_file or []:
        from benchmarks.scenario_files import load_scenario_file

        from_files += [scenarios.register(s, replace=True) for s in load_scenario_file(Path(path))]
    names = names or [s.name for s in from_files]
    split = args.split if args.split != "all" else None
    if args.split is None:  # the test split where the suite has one
        split = "test" if "test" in scenarios.splits(args.suite) else None
    if args.quick and not (names or tags):  # another suite: its first three scenarios
        names = (
            list(QUICK_SCENARIOS)
            if args.suite == DEFAULT_SUITE
            else [s.name for s in scenarios.select(suite=args.suite, split=split)[:3]]
        )
    return scenarios.select(names, tags, suite=args.suite, split=split)


def _run(args: argparse.Namespace) -> int:
    from benchmarks import report
    from benchmarks.registry import default_agents
    from benchmarks.results import RunDir
    from benchmarks.run import run_benchmark
    from benchmarks.run.backends import make_backend

    chosen = choose_scenarios(args)
    task = "navigation" if all(s.task == "navigation" for s in chosen) else "tracking"
    agents = _names(args.agents, "--agents") or default_agents(task)
    seeds = (
        args.seeds
        if args.seeds is not None
        else ([0] if args.quick else parse_seeds(DEFAULT_SEEDS))
    )
    out = _out_dir(args.out, "results/quick" if args.quick else DEFAULT_OUT)
    options = backend_options(args, out)
    if args.fresh:
        RunDir(out).remove()  # only a run directory, only what a run writes
    t0 = time.perf_counter()
    backend = make_backend(args.backend, **options)
    try:
        ran = run_benchmark(
            agents,
            chosen,
            seeds,
            out,
            workers=args.workers,
            steps=QUICK_STEPS if args.quick and task == "tracking" else None,  # nav: to the goal
            progress=not args.no_progress,
            vectorized=args.vectorized,
            argv=["annav-bench", *(args.argv or [])],
            backend=backend,
        )
    except KeyboardInterrupt:
        print(
            f"\ninterrupted: finished episodes are in {out}; rerun the same command to resume",
            file=sys.stderr,
        )
        return 130
    finally:
        backend.close()
    print(
        f"{ran} episodes run in {time.perf_counter() - t0:.1f} s; results in {out}", file=sys.stderr
    )
    text = report.report(
        out, plots=not args.no_plots, html=not args.no_html, progress=_progress(args)
    )
    print(text)
    return 0


def _progress(args: argparse.Namespace) -> Callable[[str], None] | None:
    """Prints the report's progress lines to stderr, unless ``--no-progress``."""
    if args.no_progress:
        return None
    return lambda line: print(line, file=sys.stderr, flush=True)


def _compare(args: argparse.Namespace) -> int:
    from benchmarks import compare, report

    run_dir = Path(args.run_dir)
    reference = Path(args.reference) if args.reference else compare.REFERENCE
    records = compare.compare_records(run_dir, reference)
    out = _out_dir(args.out, str(run_dir / "compare"))
    print(report.report(run_dir, out, plots=False, metric=args.metric, records=records))
    print(f"tables beside the reference ({reference}) written to {out}", file=sys.stderr)
    return 0


def _reference(args: argparse.Namespace) -> int:
    from benchmarks import compare

    dest = compare.ship_reference(Path(args.run_dir), Path(args.dest or compare.REFERENCE))
    print(f"reference records written to {dest}")
    return 0


def _report(args: argparse.Namespace) -> int:
    from benchmarks import report

    run_dir = Path(args.run_dir)
    out = _out_dir(args.out, str(run_dir / "report")) if args.out is not None else None
    text = report.report(
        run_dir,
        out,
        plots=not args.no_plots,
        metric=args.metric,
        html=args.html,
        progress=_progress(args),
    )
    print(text)
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from benchmarks.paper.reproduce import reproduce_paper

    out = _out_dir(args.out, "results/paper")
    numbers = reproduce_paper(out, seconds=args.seconds)
    print(f"figures and paper_reproduction.md written to {out}")
    for key, value in numbers.items():
        print(f"  {key:32s} {value:.4g}")
    return 0


def _train(args: argparse.Namespace) -> int:
    from agents.rl.zoo import parse_overrides
    from benchmarks.train import TrainConfig, train

    optional = {"residual_scale": args.residual_scale, "torch_threads": args.torch_threads,
                "threads": args.threads}  # fmt: skip
    given = {k: v for k, v in optional.items() if v is not None}
    config = TrainConfig(
        algo=args.algo,
        steps=args.steps,
        seed=args.seed,
        residual=args.residual,
        out_dir=_out_dir(args.out, "results/train"),
        eval_every=args.eval_every,
        progress=not args.no_progress,
        hyperparams=parse_overrides(args.hyperparams),
        **given,  # the others keep TrainConfig's defaults
    )
    summary = train(config)
    best = summary["best"]
    print(
        f"{config.stem}: {summary['steps']} steps in {summary['wall_time_s']:.0f} s; best "
        f"validation RMS position error {best['val_rms_pos_err_m']:.4f} m, success "
        f"{best['val_success']:.2f}; model {summary['model']}"
    )
    return 0


def _tune(args: argparse.Namespace) -> int:
    from benchmarks import scenarios
    from benchmarks.tune import TuneConfig, tune, write_record

    names, tags = _names(args.scenarios, "--scenarios"), _names(args.tags, "--tags")
    # the tune split only (scenarios named one by one are taken as they are)
    chosen = scenarios.select(names, tags, suite=args.suite, split=None if names else "tune")
    config = TuneConfig(
        agent=args.agent,
        scenarios=tuple(chosen),
        seeds=tuple(args.seeds),
        trials=args.trials,
        steps=args.steps,
        sampler_seed=args.seed,
    )
    out = Path(args.out) if args.out else Path("results/tune") / f"{args.agent}.json"
    if out.exists() and out.is_dir():
        raise ValueError(f"--out {out} is a directory; give the JSON file to write")

    def progress(number: int, value: float, best: float) -> None:
        if not args.no_progress:
            print(f"trial {number:4d}: {value:.5f} (best {best:.5f})", file=sys.stderr)

    record = tune(config, command=" ".join(["annav-bench", *args.argv]), progress=progress)
    write_record(record, out)
    print(f"{args.agent}: best {record.best_value:.5f} with {record.params}; written to {out}")
    return 0


def _robustness(args: argparse.Namespace) -> int:
    from benchmarks.registry import default_agents
    from benchmarks.results import RunDir
    from benchmarks.robustness.axes import select_axes
    from benchmarks.robustness.report import markdown, write_report
    from benchmarks.robustness.sweep import SweepConfig, read_sweep, run_sweep

    agents = _names(args.agents, "--agents") or (
        list(ROBUST_QUICK_AGENTS)
        if args.quick
        else [a for a in default_agents() if not a.endswith("-tuned")]  # one per structure
    )
    axes = select_axes(_names(args.axes, "--axes"))
    seeds = (
        args.seeds if args.seeds is not None else parse_seeds("0" if args.quick else ROBUST_SEEDS)
    )
    steps = (
        args.steps
        if args.steps is not None
        else (ROBUST_QUICK_STEPS if args.quick else ROBUST_STEPS)
    )
    cfg = SweepConfig(tuple(agents), tuple(axes), tuple(seeds), steps, args.fail_rms)
    out = _out_dir(args.out, "results/robustness-quick" if args.quick else "results/robustness")
    if args.report_only:
        result = read_sweep(cfg, out)
        write_report(result, out / "report", plots=not args.no_plots)
        print(markdown(result))
        return 0
    if args.fresh:
        RunDir(out).remove()  # only a run directory, only what a run writes
    t0 = time.perf_counter()
    try:
        result = run_sweep(cfg, out, workers=args.workers, progress=not args.no_progress,
                           argv=["annav-bench", *(args.argv or [])])  # fmt: skip
    except KeyboardInterrupt:
        print(f"\ninterrupted: finished episodes are in {out}; rerun the same command to "
              "resume", file=sys.stderr)  # fmt: skip
        return 130
    print(f"{result.ran} episodes run in {time.perf_counter() - t0:.1f} s "
          f"({len(result.records)} recorded); results in {out}", file=sys.stderr)  # fmt: skip
    write_report(result, out / "report", plots=not args.no_plots)
    print(markdown(result))
    return 0


def _perf(args: argparse.Namespace) -> int:
    from benchmarks.perf import suite

    return suite.main([*args.suites, "--threads", str(args.threads)])


class _Help(argparse.HelpFormatter):
    """Shows each option's default, unless its help already says it or there is none."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text or action.default in (None, False, argparse.SUPPRESS, []):
            return text
        return f"{text} (default: %(default)s)"


def add_backend_arguments(p: argparse.ArgumentParser) -> None:
    """The ``--backend``, ``--address`` and ``--slurm-*`` options (see :func:`backend_options`)."""
    p.add_argument(
        "--backend",
        choices=["local", "ray", "slurm"],
        default="local",
        help="where the episodes run: processes of this machine, Ray tasks (extra "
        "annav-gym[ray]) or SLURM job arrays via submitit (extra annav-gym[slurm]); same "
        "results, and a run resumes on any backend",
    )
    p.add_argument(
        "--address",
        help="--backend ray: the cluster to join ('auto' on a node of a running cluster, "
        "HOST:6379, ray://HOST:10001); default: start a local Ray instance with --workers CPUs",
    )
    p.add_argument("--slurm-partition", help="--backend slurm: partition (default: the cluster's)")
    p.add_argument(
        "--slurm-time", type=int, help="--backend slurm: time limit of one array task [min] (60)"
    )
    p.add_argument(
        "--slurm-cpus-per-task",
        type=int,
        help="--backend slurm: CPUs of one array task, each running one episode at a time (1)",
    )
    p.add_argument(
        "--slurm-array-parallelism",
        type=int,
        help="--backend slurm: array tasks running at once (64)",
    )
    p.add_argument(
        "--slurm-folder",
        help="--backend slurm: submitit's folder for the pickled jobs, results and logs, "
        "shared with the nodes (default OUT.slurm, next to the run directory)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``annav-bench``."""
    fmt = _Help
    parser = argparse.ArgumentParser(
        prog="annav-bench",
        description="Benchmark adaptive and learned controllers on annav-gym tracking tasks.",
        formatter_class=fmt,
    )
    parser.add_argument("--version", action="version", version=f"annav-bench {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("list", help="list scenarios and agents", formatter_class=fmt)
    p.add_argument("--suite", default=DEFAULT_SUITE)
    p.set_defaults(func=_list)

    p = sub.add_parser(
        "run", help="run agents x scenarios x seeds and print the table", formatter_class=fmt
    )
    p.add_argument("--agents", nargs="*", help="agent names (default: all default agents)")
    p.add_argument("--scenarios", nargs="*", help="scenario names (default: the suite's split)")
    p.add_argument("--tags", nargs="*", help="select scenarios by tag (e.g. perturbed)")
    p.add_argument(
        "--scenario-file",
        action="append",
        metavar="TOML",
        help="add the scenarios of a TOML file (benchmarks.scenario_files); they run unless "
        "--scenarios names others",
    )
    p.add_argument("--suite", default=DEFAULT_SUITE, help="scenario suite (v1, v2, nav-v1)")
    p.add_argument(
        "--split",
        choices=["tune", "test", "all"],
        default=None,
        help="the suite's split (default: test where the suite has one, else all)",
    )
    p.add_argument(
        "--seeds",
        type=parse_seeds,
        default=None,
        help=f"episode seeds, e.g. 0-4 or 1,5,9 (default {DEFAULT_SEEDS})",
    )
    p.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    p.add_argument(
        "--start-method",
        choices=["fork", "spawn", "forkserver"],
        default=None,
        help="how worker processes start (default: fork where available)",
    )
    p.add_argument(
        "--out",
        help="run directory (default results/default or results/quick); an existing one is resumed",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help=f"smoke run: {', '.join(QUICK_SCENARIOS)} (with another --suite: its first "
        f"three scenarios), seed 0, {QUICK_STEPS} steps (navigation: whole episodes)",
    )
    p.add_argument(
        "--fresh",
        action="store_true",
        help="delete the run in --out first (only a run directory: one with its manifest)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-plots", action="store_true", help="tables only")
    p.add_argument("--no-html", action="store_true", help="no report.html")
    p.add_argument(
        "--vectorized",
        action="store_true",
        help="run the seeds of each agent x scenario as the robots of one vector env "
        "(same results)",
    )
    add_backend_arguments(p)
    p.set_defaults(func=_run)

    p = sub.add_parser(
        "compare",
        help="your run's tables beside the shipped reference baselines (no rerun)",
        formatter_class=fmt,
    )
    p.add_argument("run_dir", nargs="?", default=DEFAULT_OUT, help="your run directory")
    p.add_argument("--reference", help="reference run (default: the shipped v2 test split)")
    p.add_argument("--out", help="output directory (default RUN_DIR/compare)")
    p.add_argument("--metric", default="rms_pos_err_m", help="metric of the printed table")
    p.set_defaults(func=_compare)

    p = sub.add_parser(
        "reference", help="ship a finished run as the reference records", formatter_class=fmt
    )
    p.add_argument("run_dir", help="a finished run of every default agent")
    p.add_argument("--dest", help="destination (default: benchmarks/reference/v2-test)")
    p.set_defaults(func=_reference)

    p = sub.add_parser(
        "report", help="re-render tables and plots from a run directory", formatter_class=fmt
    )
    p.add_argument("run_dir", nargs="?", default=DEFAULT_OUT, help="run directory")
    p.add_argument("--out", help="report directory (default RUN_DIR/report)")
    p.add_argument("--metric", default="rms_pos_err_m", help="metric of the printed table")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--html", action="store_true", help="also write report.html")
    p.add_argument("--no-progress", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=_report)

    p = sub.add_parser(
        "reproduce-paper", help="write the paper's figures 2-8 from our runs", formatter_class=fmt
    )
    p.add_argument("--out", default="results/paper", help="output directory")
    p.add_argument("--seconds", type=float, default=30.0, help="episode length [s]")
    p.set_defaults(func=_reproduce)

    p = sub.add_parser(
        "train", help="train an SB3 policy on annav/TrackingRandom-v0", formatter_class=fmt
    )
    p.add_argument("--algo", choices=["ppo", "sac", "td3"], default="ppo")
    p.add_argument("--steps", type=int, default=None, help="env steps (default: the YAML's)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--residual", action="store_true", help="learn a correction on top of the paper agent"
    )
    p.add_argument(
        "--residual-scale",
        type=float,
        default=None,
        help="residual authority as a fraction of V_max (default: TrainConfig's, full authority)",
    )
    p.add_argument("--out", default="results/train", help="output directory")
    p.add_argument(
        "--eval-every",
        type=int,
        default=200_000,
        help="env steps between validations (best model kept)",
    )
    p.add_argument(
        "--hyperparams",
        nargs="*",
        default=[],
        metavar="KEY:VALUE",
        help="override YAML entries, rl-zoo3 style (e.g. learning_rate:1e-4)",
    )
    p.add_argument(
        "--torch-threads",
        type=int,
        default=None,
        help="torch threads while learning (default: TrainConfig's, 1)",
    )
    p.add_argument(
        "--threads",
        type=int,
        default=None,
        help="threads of every other pool: torch inter-op, OpenMP/BLAS, numba (default: 1)",
    )
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=_train)

    p = sub.add_parser(
        "robustness",
        help="per agent and perturbation axis: the largest magnitude survived (bisection)",
        formatter_class=fmt,
    )
    p.add_argument("--agents", nargs="*", help="agent names (default: all default agents)")
    p.add_argument(
        "--axes",
        nargs="*",
        help="payload, motor-wear, friction, push, sensor-noise, delay, payload-jump (default all)",
    )
    p.add_argument(
        "--seeds", type=parse_seeds, default=None, help=f"seeds (default {ROBUST_SEEDS})"
    )
    p.add_argument(
        "--steps", type=int, default=None, help=f"episode length (default {ROBUST_STEPS})"
    )
    p.add_argument(
        "--fail-rms",
        type=float,
        default=0.2,
        help="RMS position error [m] above which an episode fails (also: lost, collided)",
    )
    p.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    p.add_argument(
        "--out",
        help="run directory (default results/robustness or results/robustness-quick); "
        "an existing one is resumed",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help=f"smoke run: {', '.join(ROBUST_QUICK_AGENTS)}, seed 0, {ROBUST_QUICK_STEPS} steps",
    )
    p.add_argument("--fresh", action="store_true", help="delete the run in --out first")
    p.add_argument(
        "--report-only",
        action="store_true",
        help="re-render the report of the finished sweep in --out (the same options); run nothing",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-plots", action="store_true", help="tables only")
    p.set_defaults(func=_robustness)

    p = sub.add_parser(
        "tune",
        help="tune a baseline with Optuna (seeded TPE) on the tune split, equal budgets",
        formatter_class=fmt,
    )
    p.add_argument("--agent", required=True, choices=["paper", "pure-pursuit", "mpc"])
    p.add_argument("--trials", type=int, default=30, help="parameter sets tried")
    p.add_argument("--suite", default="v2", help="scenario suite")
    p.add_argument("--tags", nargs="*", help="scenario tags, within the tune split")
    p.add_argument("--scenarios", nargs="*", help="scenario names (instead of tags)")
    p.add_argument("--seeds", type=parse_seeds, default=[0], help="episode seeds, e.g. 0-1")
    p.add_argument("--steps", type=int, default=None, help="episode length cap (control steps)")
    p.add_argument("--seed", type=int, default=0, help="sampler seed")
    p.add_argument("--out", help="JSON file to write (default results/tune/AGENT.json)")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=_tune)

    p = sub.add_parser(
        "perf", help="measure env/agent steps per second against peers", formatter_class=fmt
    )
    p.add_argument(
        "suites",
        nargs="*",
        default=["all"],
        help="env, agent, agent-batched, neural, vector, training or all",
    )
    p.add_argument("--threads", type=int, default=1, help="threads of every pool (in-process)")
    p.set_defaults(func=_perf)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``annav-bench`` console script."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    args.argv = argv
    if not hasattr(args, "func"):
        parser.print_help()
        return 0
    try:
        return int(args.func(args))
    except ValueError as exc:  # bad names, mismatching run directory, ...
        parser.exit(2, f"annav-bench: error: {exc}\n")
    except OSError as exc:  # read-only or full disk, a path that is a file, ...
        where = f" ({exc.filename})" if exc.filename else ""
        parser.exit(2, f"annav-bench: error: {exc.strerror or exc}{where}\n")


if __name__ == "__main__":
    raise SystemExit(main())
