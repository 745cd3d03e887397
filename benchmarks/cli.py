"""``annav-bench``: the benchmark command line.

Sub-commands are added as their issues land; each imports its heavy dependencies (torch,
SB3) only when it runs, so ``annav-bench --help`` starts fast.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from annav_gym import __version__


def _perf(args: argparse.Namespace) -> int:
    from benchmarks import perf

    return perf.main(args.suites)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``annav-bench``."""
    parser = argparse.ArgumentParser(
        prog="annav-bench",
        description="Benchmark adaptive and learned controllers on annav-gym tracking tasks.",
    )
    parser.add_argument("--version", action="version", version=f"annav-bench {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    perf = sub.add_parser("perf", help="measure env/agent steps per second against peers")
    perf.add_argument("suites", nargs="*", default=["all"], help="env, agent, ... or all")
    perf.set_defaults(func=_perf)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``annav-bench`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help()
        return 0
    return int(args.func(args))
