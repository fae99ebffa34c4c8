"""millbot_cutting: mechanistic milling force model of seed 000 §3.2 (Eqs. 21-26) / seed 004 §III (pure numpy).

Frames, signs and units: see ``millbot_cutting.model`` (model frame == feed frame = tool frame E of seed 000, wrench of
the
workpiece on the tool, SI units).
"""

from .average import average_forces
from .coefficients import Coefficients
from .cut import Cut
from .disturbance import Disturbance, RecordedWrench, noise_factor
from .model import CuttingModel, cutting_model, cutting_wrench, tool_forces, tool_forces_at
from .presets import PRESETS, MillingSetup, seed000_setup, seed002_setup, seed004_setup
from .tools import DEFAULT_HELIX_ANGLE, AxialDisks, BallEndMill, EndMill

__all__ = [
    "PRESETS",
    "AxialDisks",
    "BallEndMill",
    "Coefficients",
    "Cut",
    "CuttingModel",
    "DEFAULT_HELIX_ANGLE",
    "Disturbance",
    "EndMill",
    "MillingSetup",
    "RecordedWrench",
    "average_forces",
    "cutting_model",
    "cutting_wrench",
    "noise_factor",
    "seed000_setup",
    "seed002_setup",
    "seed004_setup",
    "tool_forces",
    "tool_forces_at",
]
