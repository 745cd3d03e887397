"""Performance suites: steps per second of our envs and agents against peers in one run."""
