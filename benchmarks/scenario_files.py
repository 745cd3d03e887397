"""Scenarios from TOML files (``annav-bench run --scenario-file my.toml``).

A file holds one or more ``[[scenario]]`` tables; every key is checked (a typo is an error
that lists the allowed keys)::

    [[scenario]]
    name = "my-lane-change"
    description = "lane changes on a payload"
    tags = ["custom"]
    steps = 1000                          # control steps (default 1500)
    seed_policy = "episode"               # or "trajectory"
    agent_overrides = { paper_gains = [3.0, 1.0, 2.0] }

    [scenario.env]
    trajectory = "lane_change"            # a family name, or "package.module:Class"
    trajectory_kwargs = { speed = 0.6, width = 0.4 }
    robot = "pioneer_like"                # or a table: { preset = "pioneer_like", payload_kg = 2 }
    initial_offset = [0.1, 0.0, 0.0]      # [m, m, rad]
    initial_offset_jitter = [0.05, 0.05, 0.1]
    control_dt = 0.02
    physics_dt = 0.01

    [scenario.env.perturbations]
    offsets = { payload_kg = 4.0, friction_scale = 0.7 }
    noise = { position_std_m = 0.01 }
    pushes = [{ time_s = 5.0, force_n = 40.0 }]
    changes = [{ time_s = 10.0, offsets = { payload_kg = 9.0 } }]
    actuation_delay_steps = 1

Scenarios from files belong to suite ``user`` (or the file's ``suite = "..."``, never a
frozen one) and record where they came from (``source``: the file and its SHA-256), so a
run's manifest and its records' cell hashes change when the file does.
"""

from __future__ import annotations

import hashlib
import importlib
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from annav_gym.envs.config import TrackingConfig
from annav_gym.params import RobotParams
from annav_gym.perturbations import (
    ParameterChange,
    ParameterOffsets,
    Perturbations,
    Push,
    SensorNoise,
)
from annav_gym.presets import make_robot
from benchmarks.scenario import Scenario

SCENARIO_KEYS = ("name", "description", "tags", "steps", "seed_policy", "agent_overrides", "env")
ENV_KEYS = ("trajectory", "trajectory_kwargs", "robot", "perturbations", "initial_offset",
            "initial_offset_jitter", "control_dt", "physics_dt")  # fmt: skip
PERTURBATION_KEYS = ("offsets", "noise", "pushes", "changes", "actuation_delay_steps")


def _check_keys(table: Any, allowed: tuple[str, ...], where: str) -> dict[str, Any]:
    if not isinstance(table, Mapping):
        raise ValueError(f"{where} must be a table, got {table!r}")
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; allowed: {list(allowed)}")
    return dict(table)


def _build(cls: Any, kwargs: Any, where: str) -> Any:
    fields = tuple(getattr(cls, "__dataclass_fields__", {}))
    try:
        return cls(**_check_keys(kwargs, fields, where))
    except TypeError as exc:
        raise ValueError(f"{where}: {exc}") from None


def _trajectory(value: Any, kwargs: dict[str, Any], where: str) -> tuple[Any, dict[str, Any]]:
    """A family name stays a name; ``module:Class`` becomes ``Class(**kwargs)``."""
    if not isinstance(value, str) or ":" not in value:
        return value, kwargs
    module, _, attr = value.partition(":")
    try:
        cls = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"{where}.trajectory: cannot import {value!r} ({exc})") from None
    try:
        return cls(**kwargs), {}
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}.trajectory {value!r} with {kwargs}: {exc}") from None


def _robot(value: Any, where: str) -> str | RobotParams:
    if isinstance(value, str):
        return value
    table = _check_keys(value, ("preset", "payload_kg", "payload_inertia_kgm2",
                                "resistance_scale", "torque_constant_scale",
                                "friction_scale"), f"{where}.robot")  # fmt: skip
    base = make_robot(table.pop("preset", "pioneer_like"))
    return base.with_changes(**table)


def _perturbations(value: Any, where: str) -> Perturbations:
    t = _check_keys(value, PERTURBATION_KEYS, f"{where}.perturbations")
    w = f"{where}.perturbations"
    changes = tuple(
        ParameterChange(float(c.get("time_s", 0.0)),
                        _build(ParameterOffsets, c.get("offsets", {}), f"{w}.changes.offsets"))
        for c in (_check_keys(c, ("time_s", "offsets"), f"{w}.changes")
                  for c in t.get("changes", []))
    )  # fmt: skip
    return Perturbations(
        offsets=_build(ParameterOffsets, t.get("offsets", {}), f"{w}.offsets"),
        changes=changes,
        pushes=tuple(_build(Push, p, f"{w}.pushes") for p in t.get("pushes", [])),
        noise=_build(SensorNoise, t.get("noise", {}), f"{w}.noise"),
        actuation_delay_steps=t.get("actuation_delay_steps", 0),
    )


def scenario_from_table(table: Any, source: str = "", suite: str = "user") -> Scenario:
    """One :class:`Scenario` from a ``[[scenario]]`` table (``ValueError`` naming the key)."""
    t = _check_keys(table, SCENARIO_KEYS, "[[scenario]]")
    where = f"scenario {t.get('name', '?')!r}"
    env = _check_keys(t.pop("env", {}), ENV_KEYS, f"{where}.env")
    kwargs = dict(env.pop("trajectory_kwargs", {}))
    trajectory, kwargs = _trajectory(env.get("trajectory", "figure_eight"), kwargs, where)
    env["trajectory"], env["trajectory_kwargs"] = trajectory, kwargs
    if "robot" in env:
        env["robot"] = _robot(env["robot"], f"{where}.env")
    if "perturbations" in env:
        env["perturbations"] = _perturbations(env["perturbations"], f"{where}.env")
    for key in ("initial_offset", "initial_offset_jitter"):
        if key in env:
            env[key] = tuple(env[key])
    try:
        config = TrackingConfig(**env)
        return Scenario(t.pop("name", ""), t.pop("description", ""), tuple(t.pop("tags", ())),
                        env=config, suite=suite, source=source, **t)  # fmt: skip
    except TypeError as exc:
        raise ValueError(f"{where}: {exc}") from None


def load_scenario_file(path: Path) -> list[Scenario]:
    """The scenarios of a TOML file (see the module docstring).

    Raises:
        ValueError: Not readable, not TOML, no ``[[scenario]]``, or a bad table.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
        doc = tomllib.loads(data.decode("utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ValueError(f"cannot read scenario file {path}: {exc}") from None
    doc = _check_keys(doc, ("suite", "scenario"), str(path))
    tables = doc.get("scenario")
    if not isinstance(tables, list) or not tables:
        raise ValueError(f"{path} holds no [[scenario]] table")
    source = f"{path.name} sha256:{hashlib.sha256(data).hexdigest()}"
    suite = str(doc.get("suite", "user"))
    return [scenario_from_table(t, source, suite) for t in tables]
