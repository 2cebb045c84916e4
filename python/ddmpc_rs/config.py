"""Controller settings: the paper's MPC (eqs 21–26) and the limits added around it."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any, Literal

from . import _core

# Defaults come from the Rust core, so the two cannot drift apart.
_D = _core.DEFAULT_CONFIG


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


def _validate(d: dict[str, Any]) -> None:
    try:
        _core.validate_config(d)
    except _core.InvalidValueError:
        # A negative count fails the binding's integer conversion before the core checks its
        # range; ask the core with 0 instead, so the message gives the real range.
        for name in ("N", "intra_sample_points", "max_iterations"):
            v = d[name]
            if isinstance(v, int) and not isinstance(v, bool) and v < 0:
                try:
                    _core.validate_config({**d, name: 0})
                except _core.InvalidValueError as e:
                    text = str(e)
                    if f"`{name}` = 0:" in text:
                        raise _core.InvalidValueError(
                            text.replace(f"`{name}` = 0:", f"`{name}` = {v}:", 1)
                        ) from None
        raise


@dataclasses.dataclass(frozen=True)
class MpcConfig:
    """MPC settings. The defaults are the paper scenario.

    ``Qy`` weights the output errors ``[x̄, ȳ, ᾱ]`` and ``Rdu`` the input increments ``Δu``
    (the paper's simulation section swaps the names). Inputs are fractions of the supply
    voltage ``U0``. The current and wheel-speed limits are soft (penalised slack) bounds on
    the predicted states; ``u_min``, ``u_max`` and ``max_du`` are hard.
    """

    T: float = _D["T"]
    """Sample time [s]."""
    N: int = _D["N"]
    """Prediction and control horizon [samples]."""
    Qy: Sequence[float] = tuple(_D["Qy"])
    """Weights of the output errors ``[x̄, ȳ, ᾱ]``."""
    Rdu: Sequence[float] = tuple(_D["Rdu"])
    """Weights of the input increments ``Δu``."""
    u_min: float = _D["u_min"]
    """Lower bound of both inputs (fraction of ``U0``)."""
    u_max: float = _D["u_max"]
    """Upper bound of both inputs (fraction of ``U0``)."""
    max_current: float | None = _D["max_current"]
    """Soft bound on ``|i_L|, |i_R|`` [A] at the predicted samples."""
    max_wheel_speed: float | None = _D["max_wheel_speed"]
    """Soft bound on ``|ω_L|, |ω_R|`` [rad/s] (motor shaft speeds)."""
    max_du: float | None = _D["max_du"]
    """Hard bound on ``|Δu|`` per step."""
    current_limit_between_samples: bool = _D["current_limit_between_samples"]
    """Also bound the current at instants inside each sample (needs ``max_current``)."""
    model: Literal["paper", "exact"] = _D["model"]
    """Prediction model: the paper's eqs (19)–(20), or the exactly discretised error model."""
    intra_sample_points: int = _D["intra_sample_points"]
    """Instants per sample used by ``current_limit_between_samples``."""
    output_min: Sequence[float] = tuple(_D["output_min"])
    """Soft lower bounds on the predicted ``[x, y, α]`` (eq 26)."""
    output_max: Sequence[float] = tuple(_D["output_max"])
    """Soft upper bounds on the predicted ``[x, y, α]`` (eq 26)."""
    soft_constraint_weight: float = _D["soft_constraint_weight"]
    """Linear penalty weight of each soft-constraint slack."""
    max_iterations: int = _D["max_iterations"]
    """Iteration limit of the interior-point solver."""
    time_limit: float | None = _D["time_limit"]
    """Wall-time limit of one solve [s]; a solve that hits it falls back to the feed-forward."""
    fast_path: bool = _D["fast_path"]
    """Try the unconstrained optimum (Riccati recursion) first; skip the QP solve when it
    satisfies every constraint (it is then the QP's optimum)."""
    formulation: Literal["auto", "condensed", "sparse"] = _D["formulation"]
    """Condensed or sparse QP; ``"auto"`` picks by the horizon."""

    def __post_init__(self) -> None:
        for name, n in (("Qy", 3), ("Rdu", 2), ("output_min", 3), ("output_max", 3)):
            object.__setattr__(self, name, _floats(name, getattr(self, name), n))
        _validate(self.to_dict())

    def to_dict(self) -> dict[str, Any]:
        """The settings under the names the Rust core reads."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def replace(self, **changes: Any) -> MpcConfig:
        """A copy with some settings changed."""
        return dataclasses.replace(self, **changes)
