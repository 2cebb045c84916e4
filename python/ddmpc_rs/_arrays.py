"""Conversion of user arrays at the boundary, with errors that name the argument."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core


def float_array(name: str, v: ArrayLike) -> NDArray[np.float64]:
    """``v`` as a float64 array, or an ``InvalidValueError`` naming ``name`` (never numpy's own
    ``ValueError`` or ``TypeError`` about a string or a ragged list)."""
    try:
        return np.asarray(v, dtype=np.float64)
    except (TypeError, ValueError) as e:
        shown = repr(v)
        if len(shown) > 60:
            shown = shown[:57] + "..."
        raise _core.InvalidValueError(
            f"invalid `{name}` = {shown}: expected an array of numbers ({e})"
        ) from None


class InvalidTypeError(_core.InvalidValueError, TypeError):
    """An argument of the wrong type. Both a ``TypeError`` and an ``InvalidValueError``, so
    ``except ValueError`` around a call still sees every bad argument."""


def expect_type(name: str, value: object, cls: type | tuple[type, ...], expected: str) -> None:
    """Raises an :class:`InvalidTypeError` naming ``name`` and ``expected`` unless ``value`` is
    an instance of ``cls``."""
    if isinstance(value, cls):
        return
    shown = repr(value)
    if len(shown) > 60:
        shown = shown[:57] + "..."
    raise InvalidTypeError(
        f"invalid `{name}` = {shown}: expected {expected}, got {type(value).__name__}"
    )


def number(name: str, value: object) -> float:
    """``value`` as a float, or an :class:`InvalidTypeError` naming ``name`` (a bool, a string
    or None is not a number)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        expect_type(name, value, (), "a number")
    try:
        return float(value)  # type: ignore[arg-type]
    except OverflowError:  # an int past the float range
        raise _core.InvalidValueError(
            f"invalid `{name}` = {value}: too large for a float"
        ) from None


def numbers(name: str, value: object, n: int) -> tuple[float, ...]:
    """``value`` as ``n`` floats: a wrong length is an ``InvalidValueError``, a value that is
    not a sequence of numbers an :class:`InvalidTypeError`, both naming ``name``."""
    if isinstance(value, str | bytes) or not hasattr(value, "__len__"):
        expect_type(name, value, (), f"a sequence of {n} numbers")
    items = list(value)  # type: ignore[call-overload]
    if len(items) != n:
        raise _core.InvalidValueError(
            f"invalid `{name}` = {tuple(items)!r}: expected {n} values, got {len(items)}"
        )
    return tuple(number(f"{name}[{i}]", v) for i, v in enumerate(items))
