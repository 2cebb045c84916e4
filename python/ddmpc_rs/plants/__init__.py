"""Plants beyond the project's own model: the robot in a physics engine.

:class:`MujocoPlant` needs the optional extra ``ddmpc_rs[mujoco]`` (MuJoCo); importing this
module does not.
"""

from ._mjcf import EngineSettings
from ._mujoco import MujocoPlant

__all__ = ["EngineSettings", "MujocoPlant"]
