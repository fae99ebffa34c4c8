"""Planner parameters (PLANNER_SCHEMA) and the tool path they name, shared by node, CLI and sim (``planning`` plans).

Units at this edge follow the seeds (mm, mm/s, rpm); everything passed on is SI.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from millbot_common.config_lookup import resolve_config
from millbot_common.parameters import Parameter, at_least, non_negative, one_of, positive
from millbot_common.units import MM

from .gcode import GCodeSettings, WorkOffset, read_gcode
from .gcode_settings import DIALECTS, INTERPRETERS
from .generators import arc_path, default_part, line_path, named_surface, pocket_path, raster_path, with_approach
from .spin import ToolSpin
from .timelaw import MAX_SAMPLES
from .tool_table import read_tool_table
from .toolpath import ToolPath, read_csv

WRIST_JOINTS = (3, 4, 5)  # joint_4..joint_6: the joints a turn of the tool about its axis winds up
PREFIX_MARGIN, PREFIX_EXTRA = 1.5, 0.02  # planned prefix: 1.5 × the reachable length + 20 mm (stop well after the end)
# IK convergence (m, rad) of the planned waypoints: consumers interpolate q between waypoints with their q̇, so an IK
# error δ in q becomes ≈ 1.9 δ / h in q̇ between waypoints (h = 1 ms: 1e-9 gave 1.9e-6 rad/s, 1e-12 gives 3.6e-8)
IK_TOLERANCE = 1e-12
MIN_PLAN_LEAD = 1.0  # s: a paced chunk must leave the plant's 0.25 s progress reports time to ask for it
SOURCES = ("default", "csv", "gcode", "line", "arc", "pocket", "raster")


def _plan_lead(value: float) -> str | None:
    """Check of plan_lead_s: 0 or at least MIN_PLAN_LEAD."""
    if value == 0 or (math.isfinite(value) and value >= MIN_PLAN_LEAD):
        return None
    return f"must be 0 (every chunk at once) or >= {MIN_PLAN_LEAD:g} s (four of the plant's 0.25 s progress reports)"


PLANNER_SCHEMA = (
    Parameter("robot", "robot8", "robot description: robot6, robot8 or a YAML path"),
    Parameter("control_rate", 1000.0, "control rate (Hz): consumers sample the plan at this rate", positive),
    Parameter(
        "plan_rate",
        1000.0,
        "waypoint rate of the plan (Hz, at most control_rate, a whole number of ns per "
        "waypoint); consumers interpolate between waypoints (quintic Hermite)",
        positive,
    ),
    Parameter(
        "chunk_waypoints",
        5000,
        "waypoints per /millbot/trajectory and /millbot/tool_path message (chunks share their boundary waypoint)",
        at_least(2),
    ),
    Parameter("duration", 0.0, "plan only the first seconds of the path (0: all of it)", non_negative),
    Parameter(
        "plan_lead_s",
        10.0,
        "the planner node publishes each plan chunk once the plant's time (/millbot/plant_status t) is within this "
        "many sim seconds of the chunk's first waypoint, the rest at the plant's end (0: every chunk at once)",
        _plan_lead,
    ),
    Parameter(
        "max_waypoints",
        MAX_SAMPLES,
        "refuse a plan of more waypoints than this (a whole plan, millbot plan's, takes about 1 KB a waypoint)",
        at_least(2),
    ),
    Parameter(
        "spindle_rpm",
        498.155,
        "spindle speed n (rpm; default seed 000 Table 4: v_c = 31.3 m/min, D = 20 mm); G-code S words override it",
        positive,
    ),
    Parameter("flutes", 4, "number of teeth Z of the cutter (seed 000 Table 4)", at_least(1)),
    Parameter("feed_per_tooth_mm", 0.1, "feed per tooth S_z (mm): feed v_f = n·Z·S_z", positive),
    Parameter(
        "toolpath.source",
        "default",
        f"one of {list(SOURCES)}; default = raster over the default part",
        one_of(*SOURCES),
    ),
    Parameter(
        "toolpath.file", "", "CSV or G-code file (source csv / gcode); relative names are looked up in config/toolpaths"
    ),
    Parameter(
        "toolpath.surface",
        "default_part",
        "surface the generators drape on: default_part or plane",
        one_of("default_part", "plane"),
    ),
    Parameter(
        "toolpath.centre_mm", [0.0, 0.0], "generator centre (x, y) in the jig frame (mm); default: the part's", length=2
    ),
    Parameter("toolpath.width_mm", 130.0, "pocket/raster width or line length (mm)", positive),
    Parameter("toolpath.height_mm", 130.0, "pocket/raster height (mm)", positive),
    Parameter("toolpath.stepover_mm", 15.0, "pocket/raster stepover (mm)", positive),
    Parameter("toolpath.radius_mm", 40.0, "arc radius (mm)", positive),
    Parameter("toolpath.sweep_deg", 360.0, "arc sweep (deg)", positive),
    Parameter(
        "toolpath.approach_mm",
        10.0,
        "generators: approach from this height above the surface (0: start in the cut)",
        non_negative,
    ),
    Parameter(
        "toolpath.work_offset_mm", [0.0], "G54 program zero in the jig frame (mm); [0]: the default part's origin"
    ),
    Parameter(
        "toolpath.interpreter",
        "linuxcnc",
        "G-code interpreter: linuxcnc (LinuxCNC's reference RS274/NGC interpreter) or builtin (strict subset)",
        one_of(*INTERPRETERS),
    ),
    Parameter(
        "toolpath.dialect",
        "rs274ngc",
        "G-code dialect: rs274ngc, or fanuc (bridges Fanuc behaviour, e.g. G80 keeps the motion mode; linuxcnc)",
        one_of(*DIALECTS),
    ),
    Parameter(
        "toolpath.machine_home_mm",
        [0.0],
        "machine home = machine zero of G53/G28 in the jig frame (mm); [0]: 50 mm above the default part's origin",
    ),
    Parameter(
        "toolpath.tool_table",
        "",
        "LinuxCNC tool table (T<n> Z<length> D<diameter> per line, mm) for G43 H and G41/G42 (linuxcnc)",
    ),
    Parameter("toolpath.strict", False, "refuse G-code feed moves with the spindle stopped (default: air cuts)"),
    Parameter("limits.max_acceleration", 1.0, "tool path acceleration bound (m/s²)", positive),
    Parameter("limits.max_jerk", 10.0, "tool path jerk bound (m/s³)", positive),
    Parameter("limits.rapid_speed_mm_s", 50.0, "speed of G0 rapid moves and approaches (mm/s)", positive),
    Parameter(
        "redundancy.platform_share",
        [0.5, 0.5],
        "8-DOF: share λ of the path carried by the platform (y_b, x_d)",
        length=2,
    ),
    Parameter(
        "redundancy.tool_spin",
        "auto",
        "turn of the tool about its axis: tangent (x_E on the path tangent, seed 002 §III-a), fixed (x_E keeps its "
        "first heading; no wrist wind-up on closed contours) or auto (fixed for G-code: a 3-axis program sets no "
        "heading; tangent otherwise)",
        one_of("auto", *(mode.value for mode in ToolSpin)),
    ),
    Parameter(
        "ik.max_condition", 1000.0, "refuse configurations whose Jacobian condition number exceeds this", positive
    ),
    Parameter("ik.max_joint_step", 0.05, "refuse a branch jump larger than this per sample (rad, m)", positive),
)


def _file(name: str) -> Path:
    path = Path(name)
    return path if path.is_file() else resolve_config("millbot_planner", name)


def _point_mm(values: Mapping[str, Any], name: str) -> tuple[float, float, float] | None:
    """A jig-frame point given in mm ([] or [0]: not given) → m."""
    point = values[name]
    if point in ([], [0.0]):
        return None
    if len(point) != 3:
        raise ValueError(f"parameter '{name}' must have 3 entries (x, y, z in mm) or be [0], got {point}")
    return (point[0] * MM, point[1] * MM, point[2] * MM)


def gcode_settings(values: Mapping[str, Any]) -> GCodeSettings:
    """G-code front-end settings from the toolpath.* parameters."""
    options: dict[str, Any] = {
        "interpreter": values["toolpath.interpreter"],
        "dialect": values["toolpath.dialect"],
        "strict": values["toolpath.strict"],
    }
    offset, home = _point_mm(values, "toolpath.work_offset_mm"), _point_mm(values, "toolpath.machine_home_mm")
    if offset is not None:
        options["work_offsets"] = {"G54": WorkOffset(offset)}
    if home is not None:
        options["machine_home"] = home
    if values["toolpath.tool_table"]:
        options["tools"] = read_tool_table(_file(values["toolpath.tool_table"]))
    return GCodeSettings(**options)


def load_toolpath(values: Mapping[str, Any]) -> ToolPath:
    """The tool path named by the toolpath.* parameters."""
    source = values["toolpath.source"]
    if source in ("csv", "gcode"):
        if not values["toolpath.file"]:
            raise ValueError(f"parameter 'toolpath.file' is required for toolpath.source = {source}")
        if source == "csv":
            return read_csv(_file(values["toolpath.file"]))
        return read_gcode(_file(values["toolpath.file"]), gcode_settings(values))
    part = default_part()
    surface = named_surface(values["toolpath.surface"])
    centre = tuple(v * MM for v in values["toolpath.centre_mm"])
    if source == "default":
        # The default path: a raster over the default part. The pocket (seed 000 Fig. 8, source "pocket") turns the
        # tool 90° about its axis at every corner (x_E stays on the tangent, seed 002 §III-a); the wrist winds up one
        # turn per ring and leaves joint 4's range in the first ring, so the whole pocket cannot be planned. The
        # raster's turns alternate left and right, and the whole raster plans on both robots.
        source, surface, centre = "raster", part.surface, tuple(part.surface.centre)
    width, height = values["toolpath.width_mm"] * MM, values["toolpath.height_mm"] * MM
    if source == "line":
        path = line_path((centre[0] - width / 2, centre[1]), (centre[0] + width / 2, centre[1]), surface)
    elif source == "arc":
        path = arc_path(
            centre, values["toolpath.radius_mm"] * MM, 0.0, np.radians(values["toolpath.sweep_deg"]), surface
        )
    elif source == "pocket":
        path = pocket_path(centre, width, height, values["toolpath.stepover_mm"] * MM, surface)
    else:
        path = raster_path(centre, width, height, values["toolpath.stepover_mm"] * MM, surface)
    return (
        with_approach(path, clearance=values["toolpath.approach_mm"] * MM)
        if values["toolpath.approach_mm"] > 0
        else path
    )


def tool_spin(values: Mapping[str, Any]) -> ToolSpin:
    """The tool spin of redundancy.tool_spin; auto: fixed for a G-code program, tangent for the other sources."""
    mode = values["redundancy.tool_spin"]
    if mode == "auto":
        return ToolSpin.FIXED if values["toolpath.source"] == "gcode" else ToolSpin.TANGENT
    return ToolSpin(mode)


def check_plan_rate(plan_rate: float, control_rate: float) -> None:
    """Refuse a plan rate that is not finite and positive, exceeds the control rate or has no whole-ns period."""
    if not (math.isfinite(plan_rate) and plan_rate > 0):
        raise ValueError(f"parameter 'plan_rate' must be > 0, got {plan_rate}")
    if plan_rate > control_rate:
        raise ValueError(f"parameter 'plan_rate' ({plan_rate:g} Hz) must not exceed control_rate ({control_rate:g} Hz)")
    period_ns = 1e9 / plan_rate
    if abs(period_ns - round(period_ns)) > 1e-3:
        raise ValueError(
            f"parameter 'plan_rate' ({plan_rate:g} Hz) must give a whole number of nanoseconds per "
            f"waypoint, got {period_ns:.4f} ns (e.g. 1000, 2000, 4000, 5000, 8000 Hz)"
        )
