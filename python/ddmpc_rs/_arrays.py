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
