"""Controller settings: the paper's MPC (eqs 21–26) and the limits added around it."""

from __future__ import annotations

import dataclasses
import os
import textwrap
from collections.abc import Sequence
from typing import Any, Literal

from . import _core
from ._config_doc import attributes, fields
from ._toml import load_table

# Defaults come from the Rust core, so the two cannot drift apart.
_D = _core.DEFAULT_CONFIG
# `MeasurementNoise`'s fields in the order of `measurement_noise`
_NOISE_FIELDS = ("position", "angle", "relative_speed", "relative_current")
# the settings that are lists of numbers, with their lengths
_LISTS = tuple(
    (f.name, int(f.kind.removeprefix("floats"))) for f in fields() if f.kind.startswith("floats")
)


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
    the predicted states; ``u_min``, ``u_max`` and ``max_du`` are hard. A solve that hits
    ``max_iterations`` or ``time_limit`` falls back (``"fallback:max_iterations"``,
    ``"fallback:max_time"``); ``StepOutput.rejected`` reports the values ``innovation_gate``
    rejects. ``measurement_noise`` also takes a ``MeasurementNoise`` (its seed is ignored).
    The fields below come from the core's schema, as ``docs/config.md`` does.
    """

    T: float = _D["T"]
    N: int = _D["N"]
    Qy: Sequence[float] = tuple(_D["Qy"])
    Rdu: Sequence[float] = tuple(_D["Rdu"])
    u_min: float = _D["u_min"]
    u_max: float = _D["u_max"]
    max_du: float | None = _D["max_du"]
    max_current: float | None = _D["max_current"]
    current_limit_between_samples: bool = _D["current_limit_between_samples"]
    intra_sample_points: int = _D["intra_sample_points"]
    max_wheel_speed: float | None = _D["max_wheel_speed"]
    output_min: Sequence[float] = tuple(_D["output_min"])
    output_max: Sequence[float] = tuple(_D["output_max"])
    soft_constraint_weight: float = _D["soft_constraint_weight"]
    model: Literal["paper", "exact"] = _D["model"]
    max_iterations: int = _D["max_iterations"]
    time_limit: float | None = _D["time_limit"]
    fast_path: bool = _D["fast_path"]
    formulation: Literal["auto", "condensed", "sparse"] = _D["formulation"]
    solver: Literal["auto", "active_set", "clarabel"] = _D["solver"]
    offset_free: bool = _D["offset_free"]
    measured: Literal["full", "no_currents"] = _D["measured"]
    kf_state_noise: Sequence[float] = tuple(_D["kf_state_noise"])
    kf_disturbance_noise: Sequence[float] = tuple(_D["kf_disturbance_noise"])
    kf_measurement_noise: Sequence[float] = tuple(_D["kf_measurement_noise"])
    measurement_noise: Any = tuple(_D["measurement_noise"])
    innovation_gate: float | None = _D["innovation_gate"]

    def __post_init__(self) -> None:
        noise = self.measurement_noise
        if all(hasattr(noise, a) for a in _NOISE_FIELDS):
            object.__setattr__(
                self, "measurement_noise", tuple(getattr(noise, a) for a in _NOISE_FIELDS)
            )
        for name, n in _LISTS:
            object.__setattr__(self, name, _floats(name, getattr(self, name), n))
        # checked once, here; controllers and simulations take the native copy as it is
        object.__setattr__(self, "_native", _core.MpcConfig(self.to_dict()))

    @property
    def native(self) -> _core.MpcConfig:
        """The validated native copy the Rust core reads."""
        native: _core.MpcConfig = self.__dict__["_native"]
        return native

    def __reduce__(self) -> tuple[Any, ...]:
        # the native copy does not pickle; it is rebuilt from the fields
        return (_rebuild, (self.to_dict(),))

    def to_dict(self) -> dict[str, Any]:
        """The settings under the names the Rust core reads."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> MpcConfig:
        """Settings from a TOML file: the names of this class as keys, top level or in an
        ``[mpc]`` table (other tables, such as ``[robot]``, are left to their readers).
        Settings not in the file keep their defaults. A file with both top-level keys and an
        ``[mpc]`` table, or that is not TOML, raises ``InvalidValueError`` naming it."""
        table = load_table(path, "mpc")
        known = [name for name, *_ in _core.CONFIG_FIELDS]
        for name in table:
            if name not in known:
                raise _core.InvalidValueError(
                    f"invalid `MpcConfig field` = {name!r} in {path}: unknown name "
                    f"(known: {', '.join(known)})"
                )
        return cls(**table)

    def replace(self, **changes: Any) -> MpcConfig:
        """A copy with some settings changed."""
        return dataclasses.replace(self, **changes)


MpcConfig.__doc__ = f"{MpcConfig.__doc__ or ''}\n{textwrap.indent(attributes(), '    ')}"


def _rebuild(values: dict[str, Any]) -> MpcConfig:
    return MpcConfig(**values)
