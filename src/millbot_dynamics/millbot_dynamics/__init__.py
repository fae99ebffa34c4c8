"""millbot_dynamics: robot model (kinematics + dynamics on Pinocchio) and the plant simulator."""

from .description import DescriptionError, RobotDescription, load_description
from .model import RobotModel, SingularConfigurationError, load_robot

__all__ = [
    "DescriptionError",
    "RobotDescription",
    "RobotModel",
    "SingularConfigurationError",
    "load_description",
    "load_robot",
]
