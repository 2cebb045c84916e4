"""Controller settings: the paper's MPC (eqs 21–26) and the limits added around it."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from typing import Any, Literal

from . import _core
from ._toml import load_table

# Defaults come from the Rust core, so the two cannot drift apart.
_D = _core.DEFAULT_CONFIG
# `MeasurementNoise`'s fields in the order of `measurement_noise`
_NOISE_FIELDS = ("position", "angle", "relative_speed", "relative_current")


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
    max_du: float | None = _D["max_du"]
    """Hard bound on ``|Δu|`` per step."""
    max_current: float | None = _D["max_current"]
    """Soft bound on ``|i_L|, |i_R|`` [A] at the predicted samples."""
    current_limit_between_samples: bool = _D["current_limit_between_samples"]
    """Also bound the current at instants inside each sample (needs ``max_current``)."""
    intra_sample_points: int = _D["intra_sample_points"]
    """Instants per sample used by ``current_limit_between_samples``."""
    max_wheel_speed: float | None = _D["max_wheel_speed"]
    """Soft bound on ``|ω_L|, |ω_R|`` [rad/s] (motor shaft speeds)."""
    output_min: Sequence[float] = tuple(_D["output_min"])
    """Soft lower bounds on the predicted ``[x, y, α]`` (eq 26)."""
    output_max: Sequence[float] = tuple(_D["output_max"])
    """Soft upper bounds on the predicted ``[x, y, α]`` (eq 26)."""
    soft_constraint_weight: float = _D["soft_constraint_weight"]
    """Linear penalty weight of each soft-constraint slack."""
    model: Literal["paper", "exact"] = _D["model"]
    """Prediction model: the paper's eqs (19)–(20), or the exactly discretised error model."""
    max_iterations: int = _D["max_iterations"]
    """Iteration limit of each QP solve, honoured as given: active-set changes for the active
    set, interior-point iterations for Clarabel. A solve that hits it falls back
    (``"fallback:max_iterations"``)."""
    time_limit: float | None = _D["time_limit"]
    """Wall-time limit of one QP solve [s], counted from its start (the Hessian's factor
    included) and checked after the factor, during the warm start and before each iteration; a
    solve that hits it falls back to the feed-forward (``"fallback:max_time"``)."""
    fast_path: bool = _D["fast_path"]
    """Try the unconstrained optimum first; skip the QP solve when it satisfies every
    constraint (it is then the QP's optimum). With the active set up to N = 60 that optimum is
    the solver's own first iterate, beyond by a Riccati recursion (O(N))."""
    formulation: Literal["auto", "condensed", "sparse"] = _D["formulation"]
    """Condensed or sparse QP for Clarabel; ``"auto"`` picks by the horizon."""
    solver: Literal["auto", "active_set", "clarabel"] = _D["solver"]
    """QP solver of the constrained steps: the warm-started active set (Clarabel when it
    cannot certify the optimum) or Clarabel; ``"auto"`` is the active set at every horizon
    (measured the faster up to the longest, N = 500)."""
    offset_free: bool = _D["offset_free"]
    """Estimate integrating disturbances (voltages, axle torques, body-frame kinematic errors) and
    predict with them, so model errors and loads leave no standing error. Off is the paper's
    controller."""
    measured: Literal["full", "no_currents"] = _D["measured"]
    """What ``Controller.step`` is given: the full state (7 values) or ``[wL, wR, x, y, alpha]``
    (5 values; a Kalman filter estimates the currents)."""
    kf_state_noise: Sequence[float] = tuple(_D["kf_state_noise"])
    """Kalman filter process noise per sample ``[current A, wheel speed rad/s, position m,
    heading rad]``."""
    kf_disturbance_noise: Sequence[float] = tuple(_D["kf_disturbance_noise"])
    """Kalman filter random walk per sample of the disturbances ``[voltage (fraction of U0),
    axle torque N·m, speed gain and side slip (relative), yaw rate rad/s]``."""
    kf_measurement_noise: Sequence[float] = tuple(_D["kf_measurement_noise"])
    """Kalman filter measurement noise floor ``[current A, wheel speed rad/s, position m,
    heading rad]``, added (in variance) to ``measurement_noise``."""
    measurement_noise: Any = tuple(_D["measurement_noise"])
    """The sensors' noise, as a ``MeasurementNoise`` (its seed is ignored) or
    ``(position m, angle rad, relative_speed, relative_current)``; the relative ones scale
    the reference's wheel speeds and currents. The filter's measurement covariance follows
    it. All zero (the default) declares none; ``simulate`` with ``noise`` then gives the
    controller the simulated noise."""
    innovation_gate: float | None = _D["innovation_gate"]
    """The estimator rejects a measured value whose innovation exceeds this many standard
    deviations of its prediction; None takes every value. A value rejected for two samples
    in a row is gated ever more widely (doubling per sample, up to 10⁶ times), so a real jump is
    taken in and a value no state could produce never. ``StepOutput.rejected`` reports it."""

    def __post_init__(self) -> None:
        noise = self.measurement_noise
        if all(hasattr(noise, a) for a in _NOISE_FIELDS):
            object.__setattr__(
                self, "measurement_noise", tuple(getattr(noise, a) for a in _NOISE_FIELDS)
            )
        for name, n in (
            ("Qy", 3),
            ("Rdu", 2),
            ("output_min", 3),
            ("output_max", 3),
            ("kf_state_noise", 4),
            ("kf_disturbance_noise", 4),
            ("kf_measurement_noise", 4),
            ("measurement_noise", 4),
        ):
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


def _rebuild(values: dict[str, Any]) -> MpcConfig:
    return MpcConfig(**values)
