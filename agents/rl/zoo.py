"""rl-zoo3 hyperparameters, read strictly: the YAML files, command-line overrides, checks.

``agents/rl/hyperparams/<algo>.yml`` holds one rl-zoo3-format entry per env id. Its keys
are the algorithm constructor's arguments plus rl-zoo3's own (:data:`ZOO_KEYS`). Overrides
come from the command line as ``KEY:VALUE`` items (rl-zoo3's ``--hyperparams``).

Everything here fails with a ``ValueError`` that names the bad item and what is allowed:
a YAML tag or an unsupported value, a non-positive step or env count, a ``normalize``
that is not a boolean, an unknown policy, a key the algorithm does not take, a value of
the wrong type.
"""

from __future__ import annotations

import ast
import inspect
import math
import types
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

HYPERPARAMS = Path(__file__).parent / "hyperparams"
"""Folder of the rl-zoo3 YAML files."""
ENV_ID = "annav/TrackingRandom-v0"
"""The entry the YAML files are read for by default."""
ZOO_KEYS = ("n_envs", "n_timesteps", "normalize", "policy")
"""rl-zoo3 entries that are not arguments of the algorithm's constructor."""
POLICIES = ("MlpPolicy",)
"""Policies that fit the flat Box observation and that :mod:`agents.rl.loading` rebuilds."""
_NOT_HYPERPARAMS = ("env", "policy", "device", "_init_setup_model", "seed", "verbose",
                    "tensorboard_log")  # fmt: skip
"""Constructor arguments that training sets itself."""
_RANGES: dict[str, tuple[float, float, bool]] = {
    "learning_rate": (0.0, math.inf, False), "gamma": (0.0, 1.0, True),
    "gae_lambda": (0.0, 1.0, True), "tau": (0.0, 1.0, True), "n_steps": (1, math.inf, True),
    "batch_size": (1, math.inf, True), "n_epochs": (1, math.inf, True),
    "buffer_size": (1, math.inf, True), "learning_starts": (0, math.inf, True),
    "clip_range": (0.0, math.inf, False), "max_grad_norm": (0.0, math.inf, False),
}  # fmt: skip
"""``(low, high, low inclusive)`` of some arguments (high is inclusive)."""
_MAX_DEPTH = 8


def load_hyperparams(algo: str, env_id: str = ENV_ID) -> dict[str, Any]:
    """The rl-zoo3-format entry of ``env_id`` in ``hyperparams/<algo>.yml``.

    Raises:
        ValueError: No file for ``algo``, no entry for ``env_id``, or invalid YAML.
    """
    import yaml

    path = HYPERPARAMS / f"{algo}.yml"
    if not path.exists():
        have = sorted(p.stem for p in HYPERPARAMS.glob("*.yml"))
        raise ValueError(f"no hyperparameter file for {algo!r}; there are {have}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ValueError(f"{path} is not valid YAML (no tags other than !!float): {exc}") from exc
    if not isinstance(data, dict) or env_id not in data or not isinstance(data[env_id], dict):
        have = sorted(data) if isinstance(data, dict) else []
        raise ValueError(f"{algo}.yml has no entry for {env_id}; it has {have}")
    entry = dict(data[env_id])
    entry.pop("env_wrapper", None)  # rl-zoo3's action rescaling; the training adapter rescales
    return entry


def parse_policy_kwargs(value: Any) -> dict[str, Any]:
    """rl-zoo3 writes ``"dict(net_arch=[64, 64], activation_fn=nn.Tanh)"``: parse it safely.

    Only literals, nested ``dict(k=v)`` calls, lists and ``nn.<Name>`` names of
    ``torch.nn`` classes; nothing is evaluated. A dict (or ``None``) passes through.

    Raises:
        ValueError: Anything else.
    """
    if isinstance(value, dict) or value is None:
        return dict(value or {})
    try:
        parsed = _literal(ast.parse(str(value), mode="eval").body)
    except (SyntaxError, ValueError, TypeError, RecursionError) as exc:
        raise ValueError(
            f"policy_kwargs must look like dict(net_arch=[64, 64], activation_fn=nn.Tanh), got "
            f"{value!r}: {exc}"
        ) from exc
    if not isinstance(parsed, dict):
        raise ValueError(f"policy_kwargs must look like dict(...), got {value!r}")
    return parsed


def _literal(node: ast.expr) -> Any:
    """Literals, nested ``dict(k=v)`` calls and ``nn.<Name>`` classes; nothing else."""
    if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "dict" and not node.args:
        if any(kw.arg is None for kw in node.keywords):
            raise ValueError("dict(**...) is not allowed")
        return {str(kw.arg): _literal(kw.value) for kw in node.keywords}
    if isinstance(node, ast.Attribute) and getattr(node.value, "id", "") == "nn":
        import torch.nn as nn

        cls = getattr(nn, node.attr, None)
        if not (isinstance(cls, type) and issubclass(cls, nn.Module)):
            raise ValueError(f"nn.{node.attr} is not a torch.nn module class")
        return cls
    if isinstance(node, ast.List):
        return [_literal(e) for e in node.elts]
    return ast.literal_eval(node)


def _plain(value: Any, item: str, depth: int = 0) -> Any:
    """``value`` if it is plain data, else a ``ValueError`` naming ``item``.

    Plain: bool, int, str, None, finite float, lists and str-keyed dicts of those.
    """
    if depth > _MAX_DEPTH:
        raise ValueError(f"--hyperparams {item!r}: nested deeper than {_MAX_DEPTH} levels")
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"--hyperparams {item!r}: {value} is not a finite number")
        return value
    if isinstance(value, list):
        return [_plain(v, item, depth + 1) for v in value]
    if isinstance(value, dict) and all(isinstance(k, str) for k in value):
        return {k: _plain(v, item, depth + 1) for k, v in value.items()}
    raise ValueError(
        f"--hyperparams {item!r}: a {type(value).__name__} is not supported; values are "
        "numbers, booleans, strings, null, lists and {key: value} maps"
    )


def _number(text: Any) -> Any:
    """PyYAML reads ``1e-4`` (no dot) as a string: read numbers as numbers."""
    if isinstance(text, str):
        try:
            return float(text) if text.strip().lower().lstrip("+-") not in (
                "inf", "infinity", "nan") else text  # fmt: skip
        except ValueError:
            return text
    return text


def _count(key: str, value: Any, item: str) -> int:
    """A positive integer (``8e6`` as written in rl-zoo3 files is fine)."""
    ok = not isinstance(value, bool) and isinstance(value, (int, float)) and value == int(value)
    if not ok or value < 1:
        raise ValueError(f"{item}: {key} must be a positive integer, got {value!r}")
    return int(value)


def check_zoo_entry(key: str, value: Any, item: str | None = None) -> Any:
    """Check (and normalise) one of :data:`ZOO_KEYS` and ``policy_kwargs``.

    Args:
        key: The key.
        value: Its value.
        item: How to name it in errors (default ``key:value``).

    Returns:
        The value, counts as ``int``.
    """
    item = item or f"{key}:{value!r}"
    if key in ("n_timesteps", "n_envs"):
        return _count(key, value, item)
    if key == "normalize" and not isinstance(value, bool):
        raise ValueError(f"{item}: normalize must be true or false, got {value!r}")
    if key == "policy" and value not in POLICIES:
        raise ValueError(f"{item}: policy must be one of {POLICIES}, got {value!r}")
    if key == "policy_kwargs":
        try:
            parse_policy_kwargs(value)
        except ValueError as exc:
            raise ValueError(f"{item}: {exc}") from exc
    return value


def parse_overrides(items: Sequence[str]) -> dict[str, Any]:
    """Parse rl-zoo3-style overrides: ``["learning_rate:1e-4"]`` -> ``{"learning_rate": 1e-4}``.

    Values are read as YAML scalars or flow collections without tags (numbers such as
    ``1e-4`` as floats); rl-zoo3's own keys (:data:`ZOO_KEYS`) and ``policy_kwargs`` are
    checked here, the others by :func:`validate_hyperparams`.

    Raises:
        ValueError: An item that is not ``KEY:VALUE``, a repeated key, a YAML error or tag,
            an unsupported value (dates, sets, non-finite numbers), or a bad rl-zoo3 entry;
            the message names the item.
    """
    import yaml

    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = str(item).partition(":")
        key = key.strip()
        if not sep or not key.isidentifier():
            raise ValueError(f"--hyperparams takes KEY:VALUE items, got {item!r}")
        if key in out:
            raise ValueError(f"--hyperparams {item!r}: {key} is given twice")
        if not text.strip():
            raise ValueError(f"--hyperparams {item!r}: no value after ':'")
        try:
            parsed = yaml.safe_load(text)
        except Exception as exc:  # safe_load runs no code: any failure is a bad value
            # (ConstructorError for tags, KeyError for `!!bool x`, ValueError, ...)
            raise ValueError(
                f"--hyperparams {item!r}: not a plain YAML value (tags are not allowed): "
                f"{type(exc).__name__}: {exc}"
            ) from exc
        value = _plain(_number(parsed), item)
        out[key] = check_zoo_entry(key, value, f"--hyperparams {item!r}")
    return out


def _type_of(annotation: Any) -> tuple[set[type], bool]:
    """Plain types a constructor annotation admits (``set()``: unknown) and whether None."""
    args = typing.get_args(annotation)
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        kinds: set[type] = set()
        nullable = False
        for arg in args:
            if arg is type(None):
                nullable = True
                continue
            sub, _ = _type_of(arg)
            if not sub:
                if typing.get_origin(arg) is not None and "Callable" in str(arg):
                    continue  # a schedule: the plain form is the number
                return set(), nullable
            kinds |= sub
        return kinds, nullable
    if annotation in (int, float, bool, str):
        return {annotation}, False
    if origin in (dict, tuple, list):
        return {origin}, False
    return set(), False


def _check_type(key: str, value: Any, annotation: Any, algo: str) -> Any:
    kinds, nullable = _type_of(annotation)
    if not kinds or (value is None and nullable):
        return value
    if key == "policy_kwargs" and isinstance(value, str):
        return value  # rl-zoo3's dict(...) string
    integral = isinstance(value, float) and value == int(value)
    if int in kinds and not isinstance(value, bool) and (isinstance(value, int) or integral):
        return int(value) if not (float in kinds and isinstance(value, float)) else value
    if float in kinds and not isinstance(value, bool) and isinstance(value, (int, float)):
        return float(value) if math.isfinite(value) else _bad_type(key, value, kinds, algo)
    if bool in kinds and isinstance(value, bool):
        return value
    if str in kinds and isinstance(value, str):
        return value
    if dict in kinds and isinstance(value, dict):
        return value
    if tuple in kinds and isinstance(value, (list, tuple)):
        return tuple(value)
    return _bad_type(key, value, kinds, algo)


def _bad_type(key: str, value: Any, kinds: set[type], algo: str) -> Any:
    names = sorted(k.__name__ for k in kinds)
    raise ValueError(f"{algo} hyperparameter {key} must be {' or '.join(names)}, got {value!r}")


def validate_hyperparams(algo: str, hp: Mapping[str, Any]) -> dict[str, Any]:
    """Check hyperparameters against ``algo``'s constructor (plus :data:`ZOO_KEYS`).

    Keys must be constructor arguments (those training does not set itself) or rl-zoo3
    keys; values must have the annotated plain type (int, float, bool, str, dict,
    tuple/list; schedules as numbers, ``None`` where optional) and lie in the known
    ranges (e.g. ``0 <= gamma <= 1``, ``learning_rate > 0``).

    Returns:
        A new dict with integral floats of int arguments as ``int`` (``8e6`` -> 8000000).

    Raises:
        ValueError: Unknown algorithm or key (listing the allowed ones), a wrong type or
            a value out of range (naming key and value).
    """
    import stable_baselines3 as sb3

    classes: dict[str, Any] = {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}
    if algo not in classes:
        raise ValueError(f"unknown algorithm {algo!r}; one of {sorted(classes)}")
    params = inspect.signature(classes[algo]).parameters
    allowed = sorted((set(params) - set(_NOT_HYPERPARAMS)) | set(ZOO_KEYS))
    unknown = sorted(set(hp) - set(allowed))
    if unknown:
        raise ValueError(f"unknown {algo} hyperparameters {unknown}; allowed: {allowed}")
    out: dict[str, Any] = {}
    for key, value in hp.items():
        if key in ZOO_KEYS or key == "policy_kwargs":
            value = check_zoo_entry(key, value, f"{algo} hyperparameter {key}={value!r}")
        if key in params:
            value = _check_type(key, value, params[key].annotation, algo)
        if key in _RANGES and isinstance(value, (int, float)) and not isinstance(value, bool):
            low, high, closed = _RANGES[key]
            if not ((value >= low if closed else value > low) and value <= high):
                side = "[" if closed else "("
                raise ValueError(
                    f"{algo} hyperparameter {key} must be in {side}{low}, {high}], got {value!r}"
                )
        out[key] = value
    return out
