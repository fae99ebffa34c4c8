"""Settings of the G-code front ends: interpreter, dialect, work offsets, machine home, tool table, tolerances.

The robot cell's machine frame (what G53, G28 and G30 address) has the jig frame's axes and its origin at the
machine home ``machine_home`` (jig frame): ``G53 G0 Z0`` and ``G28`` retract to the home, as on a mill whose
machine zero is its home. Work offsets G54..G59 place the program zero in the jig frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .generators import default_part

INTERPRETERS = ("linuxcnc", "builtin")
DIALECTS = ("rs274ngc", "fanuc")
HOME_HEIGHT = 0.05  # m: default machine home above the default part's program zero


@dataclass(frozen=True)
class WorkOffset:
    """Placement of the program zero in the jig frame: p_jig = rotation·p_program + origin [m]."""

    origin: tuple[float, float, float]
    rotation: tuple[tuple[float, float, float], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))

    def __post_init__(self) -> None:
        rotation = np.asarray(self.rotation, float)
        if (
            rotation.shape != (3, 3)
            or np.abs(rotation.T @ rotation - np.eye(3)).max() > 1e-9
            or np.linalg.det(rotation) < 0
        ):
            raise ValueError(f"work offset rotation must be a proper 3×3 rotation, got {self.rotation}")
        if len(self.origin) != 3 or not np.isfinite(self.origin).all():
            raise ValueError(f"work offset origin must be 3 finite numbers [m], got {self.origin}")


@dataclass(frozen=True)
class Tool:
    """A tool table entry: length (tool length offset, G43 H) and diameter (cutter compensation G41/G42) [m]."""

    length: float = 0.0
    diameter: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.length) and math.isfinite(self.diameter) and self.diameter >= 0):
            raise ValueError(f"tool length must be finite and diameter finite and >= 0 [m], got {self}")


def _default_offsets() -> dict[str, WorkOffset]:
    return {"G54": WorkOffset(tuple(float(v) for v in default_part().origin))}


def _default_home() -> tuple[float, float, float]:
    origin = default_part().origin
    return (float(origin[0]), float(origin[1]), float(origin[2]) + HOME_HEIGHT)


@dataclass(frozen=True)
class GCodeSettings:
    """Interpreter and dialect, work offsets (G54..G59 → placement), machine home and G30 position (jig frame, m),
    tool table, arc chord tolerance [m], smoothing of tessellated G1 chains, radius mismatch tolerance (built-in
    interpreter), program end rule (built-in), air cuts refused (``strict``)."""

    interpreter: str = "linuxcnc"
    dialect: str = "rs274ngc"
    work_offsets: dict[str, WorkOffset] = field(default_factory=_default_offsets)
    machine_home: tuple[float, float, float] = field(default_factory=_default_home)
    second_home: tuple[float, float, float] | None = None  # G30 position; None: the machine home
    tools: dict[int, Tool] = field(default_factory=dict)
    chord_tolerance: float = 1e-6
    smooth_max_angle: float = math.radians(5.0)
    smooth_max_segment: float = 1e-3
    radius_tolerance: float = 2e-6
    radius_tolerance_relative: float = 1e-3
    require_program_end: bool = True
    strict: bool = False

    def __post_init__(self) -> None:
        if not self.chord_tolerance > 0:
            raise ValueError(f"gcode.chord_tolerance must be > 0, got {self.chord_tolerance}")
        if self.interpreter not in INTERPRETERS:
            raise ValueError(f"G-code interpreter must be one of {list(INTERPRETERS)}, got {self.interpreter!r}")
        if self.dialect not in DIALECTS:
            raise ValueError(f"G-code dialect must be one of {list(DIALECTS)}, got {self.dialect!r}")
        unknown = set(self.work_offsets) - {f"G{n}" for n in range(54, 60)}
        if unknown or "G54" not in self.work_offsets:
            raise ValueError(
                f"gcode.work_offsets must map G54 (required) .. G59 to placements, got {sorted(self.work_offsets)}"
            )
        for name, position in (("machine home", self.machine_home), ("G30 position", self.second_home)):
            if position is not None and (len(position) != 3 or not np.isfinite(position).all()):
                raise ValueError(f"{name} must be 3 finite numbers [m] in the jig frame, got {position}")
        bad_tools = [number for number in self.tools if not 0 < number < 1000]
        if bad_tools:
            raise ValueError(f"tool numbers must be 1..999, got {bad_tools}")
