"""millbot_cutting: mechanistic milling force model of seed 000 §3.2 (Eqs. 21-26) / seed 004 §III (pure numpy)."""
from .average import average_forces
from .coefficients import Coefficients
from .cut import Cut
from .model import CuttingModel, CuttingWorkspace, cutting_model, cutting_wrench, tool_forces, tool_forces_at
from .tools import DEFAULT_HELIX_ANGLE, AxialDisks, BallEndMill, EndMill

__all__ = [
    "AxialDisks", "BallEndMill", "Coefficients", "Cut", "CuttingModel", "CuttingWorkspace",
    "DEFAULT_HELIX_ANGLE", "EndMill", "average_forces", "cutting_model", "cutting_wrench",
    "tool_forces", "tool_forces_at",
]
