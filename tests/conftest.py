import math

import pytest

import ddmpc_rs as dd


@pytest.fixture(scope="session")
def params() -> dd.RobotParams:
    return dd.RobotParams()


@pytest.fixture(scope="session")
def paper_run(params: dd.RobotParams) -> dd.SimulationResult:
    return dd.simulate(params, dd.MpcConfig(), dd.trajectory.paper_s_curve(), t_end=math.pi)
