"""Running the benchmark grid: planning, workers, the local backend, the driver."""

from benchmarks.run.runner import run_benchmark, run_config

__all__ = ["run_benchmark", "run_config"]
