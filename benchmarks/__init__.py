"""annav-bench: the benchmark runner, scenario suite, metrics reports and performance suite."""
