"""Robot parameters (defaults in docs/model.md), named by the paper's symbols, SI units."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from typing import Any, ClassVar

from . import _core
from ._toml import load_table

_D = _core.DEFAULT_PARAMS


@dataclasses.dataclass(frozen=True)
class RobotParams:
    """Physical parameters of the robot, eqs (1)–(8).

    The defaults are a physically plausible 2 kg robot on a 10 V supply, chosen so that the
    paper's trajectory is trackable with ``0 <= u <= 1`` (the paper's own values are not
    published). Override any of them by keyword: ``RobotParams(m=3.0)``. Values are checked
    by the Rust core on construction.
    """

    QUANTITIES: ClassVar[tuple[str, ...]] = tuple(_core.PARAM_FIELDS)
    """The numeric parameters' names (every field but ``com_coupling``)."""

    R: float = _D["R"]
    """Armature resistance [Ω]."""
    Rz: float = _D["Rz"]
    """Shared resistance [Ω]."""
    L: float = _D["L"]
    """Armature inductance [H]."""
    K: float = _D["K"]
    """Back-EMF = torque constant [V·s/rad]."""
    J: float = _D["J"]
    """Motor + wheel inertia, motor side [kg·m²]."""
    kr: float = _D["kr"]
    """Motor rotational resistance [N·m·s/rad]."""
    U0: float = _D["U0"]
    """Supply voltage [V]."""
    r: float = _D["r"]
    """Wheel radius [m]."""
    pG: float = _D["pG"]
    """Gearbox ratio [-]."""
    lL: float = _D["lL"]
    """Left wheel distance from B [m]."""
    lR: float = _D["lR"]
    """Right wheel distance from B [m]."""
    lT: float = _D["lT"]
    """Distance of the centre of gravity T from B [m]."""
    m: float = _D["m"]
    """Mass [kg]."""
    JT: float = _D["JT"]
    """Chassis inertia about T [kg·m²]."""
    kv: float = _D["kv"]
    """Translational resistance [N·s/m]."""
    kw: float = _D["kw"]
    """Rotational resistance [N·m·s/rad]."""
    com_coupling: bool = False
    """Beyond the paper: the chassis terms of the centre of mass ``lT`` ahead of the axle, a
    forward force ``m lT ω_B²`` and a yaw moment ``-m lT v_B ω_B``, in the plant and in the
    controller's models (``docs/model.md`` §11). ``False`` is the paper's model."""

    def __post_init__(self) -> None:
        # checked once, here; controllers and simulations take the native copy as it is
        object.__setattr__(self, "_native", _core.RobotParams(self.to_dict()))

    @property
    def native(self) -> _core.RobotParams:
        """The validated native copy the Rust core reads."""
        native: _core.RobotParams = self.__dict__["_native"]
        return native

    def __reduce__(self) -> tuple[Any, ...]:
        # the native copy does not pickle; it is rebuilt from the fields
        return (_rebuild, (self.to_dict(),))

    def to_dict(self) -> dict[str, Any]:
        """``{symbol: value}`` for every parameter, and ``com_coupling``."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def replace(self, **changes: Any) -> RobotParams:
        """A copy with some parameters changed."""
        return dataclasses.replace(self, **changes)

    @property
    def r_G(self) -> float:
        """Wheel radius over gear ratio, ``r / pG`` [m]."""
        return self.r / self.pG

    @property
    def J_B(self) -> float:
        """Chassis inertia about B, ``JT + m lT²`` [kg·m²]."""
        return self.JT + self.m * self.lT**2

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], *, source: str = "mapping") -> RobotParams:
        """Parameters from ``{symbol: value}`` (and ``com_coupling``: a bool); unknown symbols
        are an error."""
        known = (*cls.QUANTITIES, "com_coupling")
        for name, value in values.items():
            if name not in known:
                raise _core.InvalidValueError(
                    f"invalid `RobotParams field` = {name!r} in {source}: unknown parameter "
                    f"name (known: {', '.join(known)})"
                )
            if name == "com_coupling":
                if not isinstance(value, bool):
                    raise _core.InvalidValueError(
                        f"invalid `{name}` = {value!r} in {source}: expected a bool"
                    )
            elif isinstance(value, bool) or not isinstance(value, int | float):
                raise _core.InvalidValueError(
                    f"invalid `{name}` = {value!r} in {source}: expected a number"
                )
        kwargs: dict[str, Any] = {
            k: v if k == "com_coupling" else float(v) for k, v in values.items()
        }
        return cls(**kwargs)

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> RobotParams:
        """Parameters from a TOML file: symbols as top-level keys or in a ``[robot]`` table
        (other tables, such as ``[mpc]``, are left to their readers).

        Symbols not in the file keep their defaults. A file with both top-level keys and a
        ``[robot]`` table, or that is not TOML, raises ``InvalidValueError`` naming it.
        """
        return cls.from_mapping(load_table(path, "robot"), source=str(path))


def _rebuild(values: dict[str, Any]) -> RobotParams:
    return RobotParams(**values)
