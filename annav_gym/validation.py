"""Field rules of the frozen parameter dataclasses, and :func:`evolve`, their checked copy.

Each params class (:mod:`annav_gym.params`) lists its number fields' ranges in a
``_RULES`` table of :data:`Rule` and its cross-field checks in ``_cross_check``; it checks
both at construction (:func:`validate_fields`), and :func:`evolve` checks only what a copy
changes.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import numbers
from collections.abc import Iterable
from typing import Any, ClassVar, Protocol, TypeVar

import numpy as np

Rule = tuple[float, float, bool]
"""``(low, high, low_open)``: a finite number in ``(low, high]`` (``[low, high]`` if not open)."""
POSITIVE: Rule = (0.0, math.inf, True)
NON_NEGATIVE: Rule = (0.0, math.inf, False)

MAX_OFFSET = 1e3
"""Largest start offset or jitter half-width per axis [m, m, rad] (a bound of the draws)."""


def finite_array(value: Any, shape: tuple[int, ...]) -> np.ndarray | None:
    """``value`` as a finite float64 array of ``shape``, or ``None`` (a string never is)."""
    if isinstance(value, (str, bytes)):
        return None
    try:
        q = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    return q if q.shape == shape and bool(np.all(np.isfinite(q))) else None


def as_offset(value: Any, name: str = "initial_offset", nonnegative: bool = False) -> np.ndarray:
    """``[dx m, dy m, dtheta rad]`` as a float array, each of magnitude <= :data:`MAX_OFFSET`.

    Raises:
        ValueError: Not 3 finite numbers in the bound (or a negative one where
            ``nonnegative``); the message names ``name`` and the value.
    """
    q = finite_array(value, (3,))
    if q is None or not np.all(np.abs(q) <= MAX_OFFSET) or (nonnegative and np.any(q < 0)):
        kind = "non-negative" if nonnegative else "finite"
        raise ValueError(
            f"{name} must be 3 {kind} numbers [dx m, dy m, dtheta rad] of magnitude <= "
            f"{MAX_OFFSET:g}, got {value!r}"
        )
    return q


class Validated(Protocol):
    """A frozen dataclass with a ``_RULES`` table and cross-field checks."""

    _RULES: ClassVar[dict[str, Rule]]
    __dataclass_fields__: ClassVar[dict[str, Any]]

    def _cross_check(self) -> None: ...


def is_number(value: object) -> bool:
    """A float or an integer (numpy's too), not a bool and not a lower-precision float.

    A ``np.float32`` is refused rather than taken: arithmetic with it stays in float32.
    """
    return isinstance(value, (float, numbers.Integral)) and not isinstance(value, bool)


def is_int(value: object) -> bool:
    """An integer (numpy's too), not a bool."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def check_range(
    owner: object, name: str, low: float, high: float = math.inf, *, low_open: bool = True
) -> None:
    """Raise ``ValueError`` unless ``owner.name`` is a finite number inside the range.

    The message says which: not a number (with its type), or outside the range.
    """
    value = getattr(owner, name)
    number = is_number(value)
    if number and math.isfinite(value) and (value > low if low_open else value >= low) \
            and value <= high:  # fmt: skip
        return  # (the message below is built for a bad value only: resets check thousands)
    bracket = "(" if low_open else "["
    where = f"{type(owner).__name__}.{name} must be a finite number in {bracket}{low}, {high}]"
    if not number:
        raise ValueError(f"{where} (a Python float or int), got {value!r} of type "
                         f"{type(value).__name__}")  # fmt: skip
    raise ValueError(f"{where}, got {value!r}")


_Params = TypeVar("_Params", bound=Validated)


def validate_fields(
    owner: object, rules: dict[str, Rule], names: Iterable[str] | None = None
) -> None:
    """Check fields ``names`` (default: every field with a rule) of ``owner`` by ``rules``."""
    for name in rules if names is None else names:
        rule = rules.get(name)
        if rule is not None:
            check_range(owner, name, rule[0], rule[1], low_open=rule[2])


def evolve(params: _Params, **changes: object) -> _Params:
    """A copy of a validated params value with ``changes``, checking only what changed.

    :func:`dataclasses.replace` would rebuild and re-validate every field (about 4 us per
    object, 25 us for a perturbed robot); the fields that did not change were validated
    when ``params`` was built. The changed fields are checked by the class's own rules,
    then its cross-field checks run.

    Raises:
        ValueError: A changed field outside its range, or an unknown field.
    """
    kind = type(params)
    names = _field_names(kind)
    unknown = [key for key in changes if key not in names]
    if unknown:
        raise ValueError(f"{kind.__name__} has no field(s) {sorted(unknown)}")
    new = object.__new__(kind)
    put = object.__setattr__
    for name in names:  # (attribute by attribute: Python then keeps them compactly)
        put(new, name, changes[name] if name in changes else getattr(params, name))
    validate_fields(new, kind._RULES, changes)
    new._cross_check()
    return new


@functools.cache
def _field_names(kind: type) -> tuple[str, ...]:
    """The dataclass fields of ``kind`` (not its class variables such as ``_RULES``)."""
    return tuple(f.name for f in dataclasses.fields(kind))
