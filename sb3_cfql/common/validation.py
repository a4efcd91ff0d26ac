"""Checks of constructor arguments: each failure names the algorithm, the argument, the value and the valid range."""

from __future__ import annotations

import math
import numbers
from typing import Any, Callable, Iterable, Optional


class HyperparameterError(ValueError):
    """An algorithm's argument is outside its valid range (a ``ValueError``)."""


def _fmt(value: Any) -> str:
    return repr(value)


def check_number(
    algo: str,
    name: str,
    value: Any,
    low: Optional[float] = None,
    high: Optional[float] = None,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
    integer: bool = False,
    allow_none: bool = False,
) -> None:
    """Raise :class:`HyperparameterError` unless ``value`` is a finite number in the range (an int if ``integer``).

    :param algo: the algorithm's name (for the message)
    :param name: the argument's name
    :param value: its value
    :param low: lower bound (``None``: unbounded)
    :param high: upper bound (``None``: unbounded)
    :param low_inclusive: whether ``low`` itself is valid
    :param high_inclusive: whether ``high`` itself is valid
    :param integer: the value must be an integer
    :param allow_none: ``None`` is valid
    """
    if value is None and allow_none:
        return
    lo = "(-inf" if low is None else ("[" if low_inclusive else "(") + f"{low:g}"
    hi = "inf)" if high is None else f"{high:g}" + ("]" if high_inclusive else ")")
    expected = ("an integer" if integer else "a number") + f" in {lo}, {hi}" + (" or None" if allow_none else "")
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if ok and integer:
        ok = isinstance(value, numbers.Integral) or float(value).is_integer()
    if ok:
        v = float(value)
        ok = math.isfinite(v)
        if ok and low is not None:
            ok = v >= low if low_inclusive else v > low
        if ok and high is not None:
            ok = v <= high if high_inclusive else v < high
    if not ok:
        raise HyperparameterError(f"{algo}: {name}={_fmt(value)} is invalid; expected {expected}")


def check_choice(algo: str, name: str, value: Any, choices: Iterable[Any]) -> None:
    """Raise :class:`HyperparameterError` unless ``value`` is one of ``choices``."""
    choices = tuple(choices)
    if value not in choices:
        raise HyperparameterError(f"{algo}: {name}={_fmt(value)} is invalid; expected one of {', '.join(map(repr, choices))}")


def check_type(algo: str, name: str, value: Any, types: Any, expected: str) -> None:
    """Raise :class:`HyperparameterError` unless ``isinstance(value, types)``."""
    if not isinstance(value, types) or (isinstance(value, bool) and bool not in _as_tuple(types)):
        raise HyperparameterError(f"{algo}: {name}={_fmt(value)} is invalid; expected {expected}")


def check_learning_rate(algo: str, value: Any) -> None:
    """A positive finite number, or a schedule (a callable of the remaining progress)."""
    if callable(value):
        return
    check_number(algo, "learning_rate", value, low=0.0, low_inclusive=False)


def check(algo: str, name: str, value: Any, ok: Callable[[Any], bool], expected: str) -> None:
    """Raise :class:`HyperparameterError` unless ``ok(value)``."""
    if not ok(value):
        raise HyperparameterError(f"{algo}: {name}={_fmt(value)} is invalid; expected {expected}")


def _as_tuple(types: Any) -> tuple:
    return types if isinstance(types, tuple) else (types,)
