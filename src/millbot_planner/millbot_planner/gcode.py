"""The G-code front end: a CAM program → ToolPath in the jig frame, by LinuxCNC's reference interpreter (default)
or the built-in strict one (``GCodeSettings.interpreter``)."""

from __future__ import annotations

from pathlib import Path

from . import gcode_builtin, gcode_linuxcnc
from .gcode_settings import GCodeSettings, Tool, WorkOffset
from .path_builder import GCodeError
from .toolpath import ToolPath

__all__ = ["GCodeError", "GCodeSettings", "Tool", "WorkOffset", "parse_gcode", "read_gcode"]


def parse_gcode(text: str, source: str = "<string>", settings: GCodeSettings = GCodeSettings()) -> ToolPath:
    """Interpret a program given as text; ``source`` names it in messages and point sources."""
    if settings.interpreter == "builtin":
        return gcode_builtin.parse_gcode(text, source, settings)
    return gcode_linuxcnc.parse_gcode(text, source, settings)


def read_gcode(path: str | Path, settings: GCodeSettings = GCodeSettings()) -> ToolPath:
    """Read and interpret a G-code file."""
    path = Path(path)
    if settings.interpreter == "builtin":
        return gcode_builtin.parse_gcode(path.read_text(), str(path), settings)
    return gcode_linuxcnc.read_gcode(path, settings)
