"""The results directory of ``annav-bench run``: file names and the episode reader.

Layout (written by :mod:`benchmarks.runner`)::

    <run_dir>/manifest.json      # {"config": {"agents": [...], "scenarios": [...], ...}}
    <run_dir>/episodes.jsonl     # one record per finished episode, appended as it finishes
    <run_dir>/series/<agent>/<scenario>/seed<k>.npz
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path

EPISODES_FILE = "episodes.jsonl"
MANIFEST_FILE = "manifest.json"


@dataclass(frozen=True)
class EpisodeRecord:
    """One finished episode (a line of ``episodes.jsonl``)."""

    agent: str
    scenario: str
    seed: int
    metrics: dict[str, float]
    wall_time_s: float
    steps: int


def read_manifest_order(run_dir: Path) -> tuple[list[str], list[str]]:
    """Agent and scenario names in manifest order (empty lists if there is no usable manifest)."""
    try:
        data = json.loads((run_dir / MANIFEST_FILE).read_text())
    except (OSError, ValueError):
        return [], []
    config = data.get("config", data) if isinstance(data, dict) else {}

    def names(key: str) -> list[str]:
        out: list[str] = []
        items = config.get(key, []) if isinstance(config, dict) else []
        for item in items if isinstance(items, list) else []:
            name = item.get("name") if isinstance(item, dict) else item
            if isinstance(name, str) and name not in out:
                out.append(name)
        return out

    return names("agents"), names("scenarios")


def _parse(line: str) -> EpisodeRecord | None:
    try:
        r = json.loads(line)
        agent, scenario, seed, raw = r["agent"], r["scenario"], r["seed"], r["metrics"]
        if not (isinstance(agent, str) and isinstance(scenario, str) and isinstance(raw, dict)):
            return None
        if isinstance(seed, bool) or not float(seed).is_integer():
            return None
        metrics = {str(k): float(v) for k, v in raw.items() if isinstance(v, (int, float))}
        return EpisodeRecord(agent, scenario, int(seed), metrics,
                             float(r.get("wall_time_s", 0.0)), int(r.get("steps", 0)))  # fmt: skip
    except (ValueError, TypeError, KeyError, AttributeError, OverflowError):
        return None


def load_results(run_dir: Path) -> list[EpisodeRecord]:
    """Read ``episodes.jsonl``: one record per (agent, scenario, seed), in a fixed order.

    Lines that do not parse (e.g. cut by a killed run) are skipped with a warning; when a key
    appears more than once (a resumed run) the last complete line wins. Records are sorted by
    agent and scenario in manifest order (unknown names after, sorted), then by seed.

    Raises:
        ValueError: ``run_dir`` has no ``episodes.jsonl`` or no valid record in it.
    """
    run_dir = Path(run_dir)
    path = run_dir / EPISODES_FILE
    if not path.is_file():
        raise ValueError(f"{run_dir} is not a results directory: {EPISODES_FILE} not found")
    by_key: dict[tuple[str, str, int], EpisodeRecord] = {}
    bad = 0
    for line in path.read_text(errors="replace").splitlines():
        if not line.strip():
            continue
        rec = _parse(line)
        if rec is None:
            bad += 1
        else:
            by_key[(rec.agent, rec.scenario, rec.seed)] = rec
    if bad:
        warnings.warn(f"{path}: skipped {bad} malformed line(s)", stacklevel=2)
    if not by_key:
        raise ValueError(f"{path} holds no valid episode record")
    agents, scenarios = read_manifest_order(run_dir)

    def rank(names: list[str], name: str) -> tuple[int, str]:
        return (names.index(name), "") if name in names else (len(names), name)

    return sorted(
        by_key.values(), key=lambda r: (rank(agents, r.agent), rank(scenarios, r.scenario), r.seed)
    )
