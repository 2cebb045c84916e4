"""Controller settings: the paper's MPC (eqs 21–26) and the limits added around it."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any, Literal

from . import _core

_INF3 = (math.inf, math.inf, math.inf)
_NEG_INF3 = (-math.inf, -math.inf, -math.inf)


def _floats(name: str, value: Any, n: int) -> tuple[float, ...]:
    try:
        items = tuple(value)
    except TypeError:
        raise _core.InvalidValueError(
            f"invalid `{name}` = {value!r}: expected {n} numbers"
        ) from None
    if len(items) != n:
        raise _core.InvalidValueError(f"`{name}` has shape ({len(items)},), expected ({n},)")
    out = []
    for i, v in enumerate(items):
        if isinstance(v, bool) or not isinstance(v, int | float):
            try:
                v = float(v)  # numpy scalars
            except (TypeError, ValueError):
                raise _core.InvalidValueError(
                    f"invalid `{name}[{i}]` = {v!r}: expected a number"
                ) from None
        out.append(float(v))
    return tuple(out)


@dataclasses.dataclass(frozen=True)
class MpcConfig:
    """MPC settings. The defaults are the paper scenario.

    ``Qy`` weights the output errors ``[x̄, ȳ, ᾱ]`` and ``Rdu`` the input increments ``Δu``
    (the paper's simulation section swaps the names). Inputs are fractions of the supply
    voltage ``U0``. The current and wheel-speed limits are soft (penalised slack) bounds on
    the predicted states; ``u_min``, ``u_max`` and ``max_du`` are hard.
    """

    T: float = 0.1
    """Sample time [s]."""
    N: int = 5
    """Prediction and control horizon [samples]."""
    Qy: Sequence[float] = (1.0, 10.0, 10.0)
    """Weights of the output errors ``[x̄, ȳ, ᾱ]``."""
    Rdu: Sequence[float] = (10.0, 10.0)
    """Weights of the input increments ``Δu``."""
    u_min: float = 0.0
    """Lower bound of both inputs (fraction of ``U0``)."""
    u_max: float = 1.0
    """Upper bound of both inputs (fraction of ``U0``)."""
    max_current: float | None = None
    """Soft bound on ``|i_L|, |i_R|`` [A] at the predicted samples."""
    max_wheel_speed: float | None = None
    """Soft bound on ``|ω_L|, |ω_R|`` [rad/s] (motor shaft speeds)."""
    max_du: float | None = None
    """Hard bound on ``|Δu|`` per step."""
    current_limit_between_samples: bool = False
    """Also bound the current at instants inside each sample (needs ``max_current``)."""
    model: Literal["paper", "exact"] = "paper"
    """Prediction model: the paper's eqs (19)–(20), or the exactly discretised error model."""
    intra_sample_points: int = 8
    """Instants per sample used by ``current_limit_between_samples``."""
    output_min: Sequence[float] = _NEG_INF3
    """Soft lower bounds on the predicted ``[x, y, α]`` (eq 26)."""
    output_max: Sequence[float] = _INF3
    """Soft upper bounds on the predicted ``[x, y, α]`` (eq 26)."""
    soft_constraint_weight: float = 1e4
    """Linear penalty weight of each soft-constraint slack."""
    max_iterations: int = 100
    """Iteration limit of the interior-point solver."""

    def __post_init__(self) -> None:
        for name, n in (("Qy", 3), ("Rdu", 2), ("output_min", 3), ("output_max", 3)):
            object.__setattr__(self, name, _floats(name, getattr(self, name), n))
        _core.validate_config(self.to_dict())

    def to_dict(self) -> dict[str, Any]:
        """The settings under the names the Rust core reads."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def replace(self, **changes: Any) -> MpcConfig:
        """A copy with some settings changed."""
        return dataclasses.replace(self, **changes)
