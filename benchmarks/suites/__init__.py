"""The frozen scenario suites, by version.

* ``v1``: the first wave's 14 scenarios (nominal references, the paper's fig. 6 cases,
  parametric perturbations, noise, pushes, mid-episode changes).
* ``v2``: a ``tune`` split (8 scenarios inside the training distribution, for RL model
  selection and gain tuning) and a ``test`` split (11 scenarios no agent sees while it is
  built: held-out reference families, speeds up to 1 m/s, perturbations beyond the
  training ranges). Headline tables use ``v2`` ``test``.
* ``nav-v1``: navigation among obstacles (maps drawn from the seed) at three difficulty
  levels, and the paper's parametric perturbations on the medium level.

A frozen suite never changes: changing a scenario means a new suite, so published numbers
stay comparable. Users' scenarios belong to the ``user`` suite.
"""

from __future__ import annotations

from dataclasses import replace

from benchmarks.scenario import Scenario
from benchmarks.suites import nav_v1, v1, v2

SUITES: dict[str, tuple[Scenario, ...]] = {
    name: tuple(replace(s, suite=name) for s in module.SCENARIOS)
    for name, module in (("v1", v1), ("v2", v2), ("nav-v1", nav_v1))
}
"""Suite name -> its scenarios, in order."""
