"""ddmpc_rs: model predictive control of differential-drive robots, with a Rust core.

The controller follows Sharma, Dušek, Honc, *Predictive control of differential drive mobile
robot considering dynamics and kinematics*: a linear time-varying MPC over the motor
currents, wheel speeds and the pose error, solved as a QP at every sample (the unconstrained
optimum, else a warm-started active set, with Clarabel behind it).

>>> import ddmpc_rs as dd
>>> res = dd.simulate(dd.RobotParams(), dd.MpcConfig(), dd.trajectory.paper_s_curve())
>>> res.rms_position_error < 0.02
True
"""

from . import plants, plotting, trajectory
from ._arrays import InvalidTypeError
from ._core import MAX_SAMPLES, DdmpcError, InvalidValueError, ReferencePoint, __version__
from .config import MpcConfig
from .controller import DISTURBANCE_NAMES, Controller, StepOutput, StepStatus
from .identification import (
    IdentificationResult,
    RunLog,
    excitation,
    identify,
    open_loop,
    read_log,
)
from .model import Plant, discretize, dynamics_matrices, steady_state
from .params import RobotParams
from .simulation import CSV_COLUMNS, MeasurementNoise, SimulationResult, simulate
from .sweep import sweep
from .trajectory import Trajectory

__all__ = [
    "CSV_COLUMNS",
    "DISTURBANCE_NAMES",
    "MAX_SAMPLES",
    "Controller",
    "DdmpcError",
    "IdentificationResult",
    "InvalidTypeError",
    "InvalidValueError",
    "MeasurementNoise",
    "MpcConfig",
    "Plant",
    "ReferencePoint",
    "RobotParams",
    "RunLog",
    "SimulationResult",
    "StepOutput",
    "StepStatus",
    "Trajectory",
    "__version__",
    "discretize",
    "dynamics_matrices",
    "excitation",
    "identify",
    "open_loop",
    "plants",
    "plotting",
    "read_log",
    "simulate",
    "steady_state",
    "sweep",
    "trajectory",
]
