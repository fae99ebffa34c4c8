"""Controller parameter schema: flat ROS-style parameters → validated, typed law parameters.

The controller node is named ``controller``; its parameters are flat dotted names under the prefix
``controller.`` (as ROS 2 parameters arrive).  A params file has the ROS 2 layout

    controller:
      ros__parameters:
        controller.type: fuzzy
        controller.e_range: [0.001, ...]

(nested mappings ``controller: {type: ...}`` are flattened to the same dotted names, and a ``/**``
section applies to every node, as in ROS 2).  Rules:

* names outside ``controller.`` (use_sim_time, …) are not ours and are ignored;
* an unknown ``controller.*`` name is an error, and so is a name that ``controller.type`` does not
  use (a fuzzy file that carries a cutting-coefficient set is rejected: that law never sees one);
* a value of None means "not set" (a ROS parameter declared without a value);
* arrays have one entry per joint, as a list in the robot's joint order or by joint name
  (``controller.kp.joint_1: 22500.0`` …, or nested ``controller.kp: {joint_1: 22500.0, …}``), every
  joint of the robot model once; gains and domain half-widths must be positive and finite.

``PARAMETER_SCHEMA`` declares each name with the common building blocks (millbot_common.parameters);
this module adds only the law-specific rules: which names each ``controller.type`` uses, the joints of
``controller.robot`` and the coefficient-file lookup. Every error is a ParameterError naming the
parameter, and the file and line when the parameters come from a file.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from millbot_common.parameters import (
    Parameter,
    ParameterError,
    Schema,
    Source,
    at_least,
    greater_than,
    one_of,
    positive,
    read_parameters_file,
)
from millbot_dynamics.description import load_description
from millbot_fuzzy_ctrl.laws import (
    ControlLaw,
    CuttingLoadPredictor,
    FuzzyParameters,
    FuzzyPIDParameters,
    LawParameters,
    PDGains,
    PIDGains,
    RobotDynamics,
    make_law,
)

PREFIX = "controller."
ROBOTS = ("robot6", "robot8")
"""The two robots (seed 004: 6-DOF arm; seed 000: arm + 2-DOF platform); their joint names are the model's."""
NAMED_COEFFICIENTS = ("case1", "case2")
"""Seed 000 Table 5 coefficient sets known to millbot_cutting.Coefficients.named."""

ID_LAWS = ("id_pd", "id_pid")
PID_NAMES = ("controller.kp", "controller.kv", "controller.ki", "controller.i_clamp")
FUZZY_NAMES = ("controller.e_range", "controller.de_range", "controller.u_range", "controller.u_scale")
LAW_PARAMETERS: dict[str, tuple[str, ...]] = {
    "id_pd": ("controller.kp", "controller.kv", "controller.cutting_coefficients"),
    "id_pid": PID_NAMES + ("controller.cutting_coefficients",),
    "fuzzy": FUZZY_NAMES,
    "fuzzy_pid": FUZZY_NAMES + PID_NAMES,
}
"""The parameters each controller.type uses besides controller.type, controller.robot and controller.blend_time."""


def _gains(name: str, description: str) -> Parameter:
    """A required per-joint array of positive finite numbers (as a list or by joint name)."""
    return Parameter(name, None, description, positive, type="double_array", required=True, per_joint=True)


PARAMETER_SCHEMA = Schema(
    (
        Parameter(
            "controller.type",
            None,
            "control law: id_pd | id_pid (seed 000 §4, seed 004 §IV) | fuzzy | fuzzy_pid (seed 000 §5)",
            type="string",
            required=True,
        ),
        Parameter(
            "controller.robot",
            None,
            "robot6 | robot8; fixes the joints the per-joint arrays are checked against",
            one_of(*ROBOTS),
            type="string",
        ),
        _gains("controller.kp", "K_P diagonal (1/s²), seed 000 Eq. 46, seed 004 Eq. 34"),
        _gains("controller.kv", "K_V diagonal (1/s), seed 000 Eq. 47, seed 004 Eq. 35"),
        _gains("controller.ki", "K_I diagonal (1/s³)"),
        _gains("controller.i_clamp", "anti-windup: |K_I ∫e dt| ≤ i_clamp (rad/s² | m/s²)"),
        _gains("controller.e_range", "position-error domain half-widths (rad | m), seed 000 Table 6"),
        _gains("controller.de_range", "velocity-error domain half-widths (rad/s | m/s), seed 000 Table 6"),
        _gains("controller.u_range", "torque-adjustment domain half-widths (N·m | N), seed 000 Table 6"),
        Parameter("controller.u_scale", 1.0, "output-domain scale factor (seed 000 §6.3: ×3, ×5)", greater_than(0.0)),
        Parameter(
            "controller.cutting_coefficients",
            "none",
            "cutting-force prediction Q̂: case1 | case2 (seed 000 Table 5) | none | path to a "
            "millbot_cutting coefficient YAML (relative to the params file)",
        ),
        Parameter("controller.blend_time", 0.05, "bumpless-switch blend window (s); 0 = hard switch", at_least(0.0)),
    ),
    selector="controller.type",
    uses=LAW_PARAMETERS,
)
"""The controller.* parameters: ROS type, default, description, check; per-joint arrays by position or name."""


@dataclass(frozen=True)
class ControllerConfig:
    """Validated controller configuration: law kind, typed parameters and the node-level settings."""

    kind: str
    parameters: LawParameters
    n_joints: int
    robot: str | None
    cutting_coefficients: str | None  # "case1" | "case2" | absolute path | None (no prediction)
    blend_time: float

    def build(self, model: RobotDynamics, cutting_load: CuttingLoadPredictor | None = None) -> ControlLaw:
        """Instantiate the law on ``model``; an ID law with a coefficient set needs its predictor."""
        if self.cutting_coefficients is not None and cutting_load is None:
            raise ParameterError(
                f"controller.cutting_coefficients: {self.cutting_coefficients!r} is set, so a "
                "cutting_load predictor built from it must be passed to build()"
            )
        return make_law(self.kind, model, self.parameters, cutting_load)


def _coefficients(source: Source, value: str, base_dir: Path | None) -> str | None:
    key = "controller.cutting_coefficients"
    if value == "none":
        return None
    if value in NAMED_COEFFICIENTS:
        return value
    path = Path(value)
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    if not path.is_file():
        raise PARAMETER_SCHEMA.error(
            source,
            key,
            f"expected one of {[*NAMED_COEFFICIENTS, 'none']} or an existing coefficient "
            f"file, got {value!r} (looked for {path})",
        )
    return str(path.resolve())


def parse_parameters(
    flat: Mapping[str, Any],
    n_joints: int | None = None,
    *,
    joint_names: Sequence[str] | None = None,
    source: str | None = None,
    lines: Mapping[str, int] | None = None,
    base_dir: str | Path | None = None,
) -> ControllerConfig:
    """Validate flat ``controller.*`` parameters and build the typed configuration.

    ``joint_names`` (the robot model's) or only ``n_joints`` fix the per-joint arrays; otherwise
    ``controller.robot`` does, otherwise the first array's length (and no by-name form). ``source``/``lines``
    only enrich error messages; relative coefficient paths are resolved against ``base_dir``.
    """
    where = Source(source, lines or {})
    ours = {k: v for k, v in flat.items() if k.startswith(PREFIX) and v is not None}
    joints: Sequence[str] | int | None = joint_names if joint_names is not None else n_joints
    robot = ours.get("controller.robot")
    if robot in ROBOTS:  # joint names from the robot model; a wrong value is the schema's error
        robot_joints = load_description(robot).joint_names
        model = n_joints if joint_names is None else len(joint_names)
        if model is not None and model != len(robot_joints):
            raise PARAMETER_SCHEMA.error(
                where, "controller.robot", f"is {robot!r} ({len(robot_joints)} joints) but the model has {model}"
            )
        joints = robot_joints if joint_names is None else joints
    values = PARAMETER_SCHEMA.validate(ours, where, joints=joints)
    kind = values["controller.type"]

    def get(name: str) -> Any:
        return values[PREFIX + name]

    def fuzzy() -> FuzzyParameters:
        return FuzzyParameters(get("e_range"), get("de_range"), get("u_range"), get("u_scale"))

    def pid() -> PIDGains:
        return PIDGains(get("kp"), get("kv"), get("ki"), get("i_clamp"))

    params: LawParameters
    if kind == "id_pd":
        params = PDGains(get("kp"), get("kv"))
    elif kind == "id_pid":
        params = pid()
    elif kind == "fuzzy":
        params = fuzzy()
    else:
        params = FuzzyPIDParameters(fuzzy(), pid())
    coefficients = None
    if kind in ID_LAWS:
        coefficients = _coefficients(where, get("cutting_coefficients"), None if base_dir is None else Path(base_dir))
    return ControllerConfig(kind, params, params.n_joints, get("robot"), coefficients, get("blend_time"))


def load_parameters_file(
    path: str | Path, n_joints: int | None = None, node_name: str = "controller"
) -> ControllerConfig:
    """Read and validate a controller params file; errors name the file, line and parameter."""
    values, lines = read_parameters_file(path, node_name)
    return parse_parameters(values, n_joints, source=str(path), lines=lines, base_dir=Path(path).parent)
