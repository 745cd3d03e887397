"""Training throughput with the shipped hyperparameters, per thread configuration.

Each row is one fresh process that builds the model exactly as ``annav-bench train`` does
(:func:`benchmarks.train.build`: the YAML's ``n_envs``, ``n_steps``, batch size, epochs
and network), sets its thread pools (:mod:`benchmarks.threads`), learns one rollout to
warm up and then times ``rollouts`` more (environment steps and gradient updates). A
fresh process per row, because torch's inter-op pool can be sized only once. Each
configuration runs quiet and beside one competing busy process (``python -c "while
True: pass"``, started and stopped here), the situation of a researcher who trains
beside other work.

Run ``python -m benchmarks.perf.training`` (or ``annav-bench perf training``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

from benchmarks.perf.timing import Measurement
from benchmarks.threads import LIBRARY_DEFAULTS, SINGLE, ThreadConfig

CONFIGS: dict[str, ThreadConfig] = {
    "1 thread per pool (default)": SINGLE,
    "library defaults": LIBRARY_DEFAULTS,
    "torch 2, others 1": ThreadConfig(torch_intra=2),
    "torch 1, BLAS/OpenMP 2": ThreadConfig(native=2),
}
"""Thread configurations compared (name -> counts)."""


def _learn(algo: str, threads: ThreadConfig, rollouts: int) -> dict[str, float]:
    """Steps/s of ``rollouts`` rollouts plus updates after one warm-up rollout."""
    from benchmarks.threads import limit_threads
    from benchmarks.train import TrainConfig, build

    with tempfile.TemporaryDirectory() as tmp, limit_threads(threads) as applied:
        config = TrainConfig(algo=algo, seed=0, progress=False, out_dir=Path(tmp))
        model, venv, settings = build(config)
        per_rollout = settings["n_envs"] * int(settings["hyperparams"].get("n_steps", 1))
        model.learn(per_rollout)
        t0 = time.perf_counter()
        model.learn(rollouts * per_rollout, reset_num_timesteps=False)
        wall = time.perf_counter() - t0
        venv.close()
    return {"steps_per_s": rollouts * per_rollout / wall, "wall_s": wall, "applied": applied}


def _run_child(algo: str, threads: ThreadConfig, rollouts: int) -> dict[str, float]:
    cmd = [sys.executable, "-m", "benchmarks.perf.training", "--child", json.dumps(asdict(threads)),
           "--algo", algo, "--rollouts", str(rollouts)]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def measure_training(
    configs: dict[str, ThreadConfig] | None = None,
    rollouts: int = 2,
    competing: Sequence[bool] = (False, True),
    algo: str = "ppo",
    repeats: int = 1,
) -> list[Measurement]:
    """Env steps/s of training per thread configuration, quiet and beside a busy process.

    With ``repeats > 1`` the configurations run in rotated orders (so a change of the
    machine's load hits them alike) and each row is the median.
    """
    configs = CONFIGS if configs is None else configs
    names = list(configs)
    rows = []
    for busy in competing:
        hog = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if busy else None
        runs: dict[str, list[float]] = {name: [] for name in names}
        try:
            for r in range(repeats):
                for name in names[r % len(names) :] + names[: r % len(names)]:
                    runs[name].append(_run_child(algo, configs[name], rollouts)["steps_per_s"])
        finally:
            if hog is not None:
                hog.kill()
                hog.wait()
        rates = {name: statistics.median(values) for name, values in runs.items()}
        best = max(rates.values())
        where = "beside 1 busy process" if busy else "quiet"
        for name in names:
            rows.append(Measurement(f"{algo} train, {name}, {where}", rates[name],
                                    (min(runs[name]), max(runs[name])),
                                    f"{rates[name] / best:.2f}x the best here"))  # fmt: skip
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m benchmarks.perf.training``: the table (or one child measurement)."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks.perf.training")
    parser.add_argument("--child", help="(internal) measure one configuration, print JSON")
    parser.add_argument("--algo", default="ppo")
    parser.add_argument("--rollouts", type=int, default=2, help="timed rollouts per row")
    parser.add_argument("--repeats", type=int, default=1, help="runs per row (median)")
    args = parser.parse_args(argv)
    if args.child:
        threads = ThreadConfig(**json.loads(args.child))
        print(json.dumps(_learn(args.algo, threads, args.rollouts)))
        return 0
    from benchmarks.perf.timing import format_table

    rows = measure_training(rollouts=args.rollouts, algo=args.algo, repeats=args.repeats)
    print(format_table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
