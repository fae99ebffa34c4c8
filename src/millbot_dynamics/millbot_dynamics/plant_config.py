"""Parameter schemas of the plant (integration, modes, cutting process, disturbance) and their builders.

Units at this edge follow the seeds' tables (mm, rpm, degrees); everything built here is SI. The per-joint arrays
``torque_limit`` and ``initial_deviation_joint`` are lists in the robot's joint order or by joint name
(``torque_limit.joint_1``, or nested ``torque_limit: {joint_1: ...}``), checked against the joints of the robot
model that ``robot`` names (``plant_parameters``); ``[0.0]`` (their declared default) or ``[]`` means none.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from millbot_common.parameters import Parameter, Schema, Source, at_least, non_negative, one_of, positive
from millbot_common.sampling import TF_RATE_DESCRIPTION
from millbot_common.units import MM
from millbot_cutting import BallEndMill, Coefficients, Cut, EndMill
from millbot_cutting.disturbance import Disturbance, RecordedWrench

from .cutting_load import CuttingSchedule, CuttingSetup
from .description import load_description
from .plant import PlantSettings

UNSET = ([0.0], [])
"""What the optional arrays hold when not set: ROS declares an array parameter with a typed default, [0.0]."""

PLANT_SCHEMA = (
    Parameter("robot", "robot8", "robot description: robot6, robot8 or a YAML path"),
    Parameter(
        "mode",
        "lockstep",
        "lockstep (plant is the time master) or realtime (wall clock)",
        one_of("lockstep", "realtime"),
    ),
    Parameter("control_rate", 1000.0, "control rate in Hz", positive),
    Parameter("substeps", 1, "RK4 substeps per control period", at_least(1)),
    Parameter("tf_rate", 50.0, TF_RATE_DESCRIPTION, non_negative),
    Parameter("duration", 0.0, "simulated time in s (0: the whole plan)", non_negative),
    Parameter("command_timeout", 0.005, "realtime: command age (s) that triggers the safe reaction", positive),
    Parameter(
        "lockstep_timeout", 5.0, "lockstep: wall s to wait for the command of a step before the run faults", positive
    ),
    Parameter("startup_timeout", 60.0, "s to wait for the plan and the first command", positive),
    Parameter(
        "latency_log",
        "",
        "write per-step wall-clock times (state published, command received) to this .npz at exit ('': off)",
    ),
    Parameter("safe_damping", 200.0, "realtime fault reaction: τ = G(q) − D q̇ with this D (N·m·s/rad)", non_negative),
    Parameter(
        "torque_limit", [0.0], "|τ| limit per joint (N·m, N); [0] or []: none", positive, per_joint=True, unset=UNSET
    ),
    Parameter(
        "initial_deviation_joint",
        [0.0],
        "initial joint offset added to q_d(0) (rad, m); [0] or []: none",
        per_joint=True,
        unset=UNSET,
    ),
    Parameter(
        "initial_deviation_tool_mm",
        [0.0],
        "initial tool position offset in the jig frame (mm); [0] or []: none",
        length=3,
        unset=UNSET,
    ),
)

CUTTING_SCHEMA = (
    Parameter("cutting.enabled", True, "apply the cutting load while the plan cuts"),
    Parameter("cutting.tool", "end_mill", "end_mill or ball_end_mill", one_of("end_mill", "ball_end_mill")),
    Parameter("cutting.diameter_mm", 20.0, "tool diameter D (mm)", positive),
    Parameter("cutting.flutes", 4, "number of flutes Z", at_least(1)),
    Parameter("cutting.helix_deg", 30.0, "helix angle (deg; seed 000 gives none: 30 assumed)", non_negative),
    Parameter("cutting.radial_width_mm", 2.2, "radial width of cut B (mm)", positive),
    Parameter("cutting.axial_depth_mm", 15.0, "axial depth of cut h (mm)", positive),
    Parameter(
        "cutting.feed_per_tooth_mm",
        0.1,
        "feed per tooth S_z (mm) for plans without a feed law; otherwise S_z = v_f/(nZ) of the plan's programmed feed",
        positive,
    ),
    Parameter("cutting.down_milling", True, "down (climb) milling; false: up milling"),
    Parameter("cutting.coefficients", "case1", "case1, case2 (seed 000 Table 5) or a coefficient YAML path"),
)

DISTURBANCE_SCHEMA = (
    Parameter("disturbance.scale", 1.0, "factor on the cutting wrench", non_negative),
    Parameter(
        "disturbance.noise_fraction", 0.0, "seeded multiplicative noise 1 + f·U(0,1) (seed 000 §6.3: 0.5)", non_negative
    ),
    Parameter("disturbance.seed", 0, "noise seed", at_least(0)),
    Parameter(
        "disturbance.noise_period",
        0.001,
        "s over which one noise factor is held (the same signal at any control "
        "rate; 1 ms = one factor per step at 1 kHz)",
        lambda v: None if round(v * 1e9) >= 1 else "must be at least 1 ns",
    ),
    Parameter("disturbance.recorded_csv", "", "recorded wrench CSV (t, Fx, Fy, Fz, Mz with units)"),
    Parameter("disturbance.recorded_mode", "replace", "replace or add the recorded wrench", one_of("replace", "add")),
)


PLANT_PARAMETERS = Schema(PLANT_SCHEMA + CUTTING_SCHEMA + DISTURBANCE_SCHEMA)
"""Every parameter of the plant's core (the node adds its own)."""


def plant_parameters(
    values: Mapping[str, Any], where: str | Source, schema: Schema = PLANT_PARAMETERS
) -> dict[str, Any]:
    """Checked values of ``schema``; the per-joint arrays by the joints of the robot model that ``robot`` names."""
    source = where if isinstance(where, Source) else Source(where)
    robot = schema.validate({k: v for k, v in values.items() if k == "robot"}, source)["robot"]
    try:
        joints = load_description(robot).joint_names
    except ValueError as exc:
        raise schema.error(source, "robot", str(exc)) from exc
    return schema.validate(values, source, joints=joints)


def _optional_vector(values: Mapping[str, Any], name: str) -> np.ndarray | None:
    """The checked array, or None when it is not set (UNSET)."""
    return None if values[name] in UNSET else np.asarray(values[name], float)


def plant_settings(values: Mapping[str, Any]) -> PlantSettings:
    """PlantSettings from validated PLANT_SCHEMA values."""
    limit = _optional_vector(values, "torque_limit")
    return PlantSettings(values["control_rate"], values["substeps"], None if limit is None else tuple(limit))


def initial_deviation(values: Mapping[str, Any]) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(joint offset, tool offset in m) from validated PLANT_SCHEMA values."""
    tool = _optional_vector(values, "initial_deviation_tool_mm")
    return _optional_vector(values, "initial_deviation_joint"), None if tool is None else tool * MM


def coefficients(name: str) -> Coefficients:
    """Coefficient set by name (case1, case2) or from a YAML file."""
    return Coefficients.named(name) if name in ("case1", "case2") else Coefficients.from_yaml(name)


def cutting_setup(
    values: Mapping[str, Any], schedule: CuttingSchedule, coefficient_set: str | None = None
) -> CuttingSetup | None:
    """CuttingSetup from validated CUTTING_SCHEMA values and the plan's CuttingSchedule (None if disabled)."""
    if not values["cutting.enabled"]:
        return None
    reversed_at = schedule.reversed_cut()
    if reversed_at is not None:
        raise ValueError(
            f"the plan cuts from t = {reversed_at:g} s with the spindle reversed or stopped (n = "
            f"{schedule.spindle_speed(reversed_at) * 60 / (2 * math.pi):g} rpm, e.g. G-code M4): the cutting "
            "model is for a cutter turning clockwise (M3); set cutting.enabled: false to run without the cut"
        )
    tool_type = EndMill if values["cutting.tool"] == "end_mill" else BallEndMill
    tool = tool_type(
        values["cutting.diameter_mm"] * MM, values["cutting.flutes"], math.radians(values["cutting.helix_deg"])
    )
    cut = Cut(
        values["cutting.radial_width_mm"] * MM,
        values["cutting.axial_depth_mm"] * MM,
        values["cutting.feed_per_tooth_mm"] * MM,
        values["cutting.down_milling"],
    )
    return CuttingSetup(tool, coefficients(coefficient_set or values["cutting.coefficients"]), cut, schedule)


def disturbance(values: Mapping[str, Any]) -> Disturbance | None:
    """Disturbance from validated DISTURBANCE_SCHEMA values (None when it changes nothing)."""
    recorded = (
        RecordedWrench.from_csv(values["disturbance.recorded_csv"]) if values["disturbance.recorded_csv"] else None
    )
    if recorded is None and values["disturbance.scale"] == 1.0 and values["disturbance.noise_fraction"] == 0.0:
        return None
    return Disturbance(
        values["disturbance.scale"],
        values["disturbance.noise_fraction"],
        values["disturbance.seed"],
        recorded,
        values["disturbance.recorded_mode"],
        values["disturbance.noise_period"],
    )
