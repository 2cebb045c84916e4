# Hand-written stub of the native module (crates/ddmpc-py); checked by mypy.stubtest.
from collections.abc import Mapping
from typing import Any, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

_F = NDArray[np.float64]

__all__ = [
    "CONFIG_FIELDS",
    "DEFAULT_CONFIG",
    "DEFAULT_PARAMS",
    "DISTURBANCE_NAMES",
    "INTERRUPT_CHECK_INTERVAL_S",
    "MAX_NOISE",
    "MAX_SAMPLES",
    "PARAM_FIELDS",
    "PARAM_RANGE",
    "STEP_STATUSES",
    "Controller",
    "DdmpcError",
    "InvalidValueError",
    "MpcConfig",
    "Plant",
    "ReferencePoint",
    "RobotParams",
    "StepOutput",
    "Trajectory",
    "__version__",
    "discretize",
    "dynamics_matrices",
    "kalman_filter",
    "simulate",
    "steady_state",
]

__version__: str
PARAM_FIELDS: tuple[str, ...]
DEFAULT_PARAMS: dict[str, float]
DISTURBANCE_NAMES: tuple[str, ...]
DEFAULT_CONFIG: dict[str, Any]
CONFIG_FIELDS: tuple[tuple[str, str, str, str], ...]
STEP_STATUSES: tuple[str, ...]
MAX_SAMPLES: int
MAX_NOISE: float
PARAM_RANGE: tuple[float, float]
INTERRUPT_CHECK_INTERVAL_S: float

class InvalidValueError(ValueError): ...
class DdmpcError(RuntimeError): ...

@final
class MpcConfig:
    def __new__(cls, values: Mapping[str, Any] | None = None) -> MpcConfig: ...
    def to_dict(self) -> dict[str, Any]: ...

@final
class RobotParams:
    def __new__(cls, values: Mapping[str, float] | None = None) -> RobotParams: ...
    def to_dict(self) -> dict[str, float]: ...

@final
class ReferencePoint:
    @property
    def x(self) -> float: ...
    @property
    def y(self) -> float: ...
    @property
    def alpha(self) -> float: ...
    @property
    def v(self) -> float: ...
    @property
    def omega(self) -> float: ...
    @property
    def dv(self) -> float: ...
    @property
    def domega(self) -> float: ...

@final
class Trajectory:
    @staticmethod
    def paper_s_curve() -> Trajectory: ...
    @staticmethod
    def circle(
        radius: float,
        angular_rate: float,
        center: tuple[float, float],
        phase: float,
        duration: float | None = None,
    ) -> Trajectory: ...
    @staticmethod
    def figure_eight(
        amplitude: float, angular_rate: float, duration: float | None = None
    ) -> Trajectory: ...
    @staticmethod
    def lemniscate(
        half_width: float, angular_rate: float, duration: float | None = None
    ) -> Trajectory: ...
    @staticmethod
    def waypoints(t: _F, x: _F, y: _F) -> Trajectory: ...
    def append(self, t: float, x: float, y: float) -> None: ...
    @property
    def copied_waypoints(self) -> int | None: ...
    @staticmethod
    def piecewise_polynomial(breaks: _F, coeffs_x: _F, coeffs_y: _F) -> Trajectory: ...
    @property
    def duration(self) -> float: ...
    @property
    def kind(self) -> str: ...
    def eval(self, t: float) -> _F: ...
    def sample(self, t: _F) -> _F: ...
    def reference_point(self, t: float) -> ReferencePoint: ...
    def reference_points(self, t: _F) -> _F: ...

@final
class StepOutput:
    @property
    def u(self) -> _F: ...
    @property
    def status(self) -> str: ...
    @property
    def solved(self) -> bool: ...
    @property
    def path(self) -> str: ...
    @property
    def error(self) -> str | None: ...
    @property
    def iterations(self) -> int: ...
    @property
    def solve_time_us(self) -> float: ...
    @property
    def step_time_us(self) -> float: ...
    @property
    def estimated_state(self) -> _F | None: ...
    @property
    def disturbance(self) -> _F | None: ...

@final
class Controller:
    def __new__(
        cls,
        params: RobotParams,
        config: MpcConfig,
        trajectory: Trajectory,
    ) -> Controller: ...
    def step(self, k: int, y: _F) -> StepOutput: ...
    def set_output_type(self, cls: type, statuses: list[Any]) -> None: ...
    def step_output(self, k: int, state: ArrayLike) -> Any: ...
    @property
    def measurement_len(self) -> int: ...
    def estimator_matrices(self, k: int, du: tuple[float, float]) -> list[_F] | None: ...
    def estimator_covariance(self) -> _F | None: ...
    def set_trajectory(self, trajectory: Trajectory, k_start: int) -> None: ...
    @property
    def n_steps(self) -> int | None: ...
    @property
    def sample_time(self) -> float: ...
    def feedforward(self, k: int) -> _F: ...
    def reset(self) -> None: ...
    def prepare(self, k: int) -> None: ...
    def reference(self, start: int | None = None, stop: int | None = None) -> dict[str, _F]: ...
    def reference_state(self, k: int) -> _F: ...

@final
class Plant:
    def __new__(
        cls,
        params: RobotParams,
        sample_time: float,
        substep: float = 0.0001,
        load_torque: tuple[float, float] = ...,
    ) -> Plant: ...
    @property
    def substeps(self) -> int: ...
    @property
    def load_torque(self) -> tuple[float, float]: ...
    def advance(self, state: _F, u: _F) -> tuple[_F, float]: ...

def dynamics_matrices(params: RobotParams) -> tuple[_F, _F, _F]: ...
def steady_state(params: RobotParams, u_l: float, u_r: float) -> _F: ...
def discretize(a: _F, b: _F, sample_time: float) -> tuple[_F, _F]: ...
def simulate(
    params: RobotParams,
    config: MpcConfig,
    trajectory: Trajectory,
    t_end: float | None = None,
    plant_params: RobotParams | None = None,
    plant_substep: float = 0.0001,
    initial_offset: tuple[float, float, float] = ...,
    noise: Mapping[str, Any] | None = None,
    load_torque: tuple[float, float] = ...,
    cancel: Any | None = None,
) -> dict[str, Any]: ...
def kalman_filter(
    f: list[_F],
    w: list[_F],
    q: _F,
    h: _F,
    r: _F,
    x0: _F,
    p0: _F,
    y: list[_F],
) -> tuple[list[_F], list[_F]]: ...
