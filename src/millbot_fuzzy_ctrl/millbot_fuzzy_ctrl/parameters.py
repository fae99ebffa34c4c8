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
* arrays have one entry per joint; gains and domain half-widths must be positive and finite.

Every error is a ParameterError (a ValueError) naming the parameter, and the file and line when the
parameters come from a file.  ``PARAMETER_SCHEMA`` lists each name with its ROS type so a node can
declare the parameters and hand their values to ``parse_parameters``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from millbot_common.parameters import ParameterError  # one error type for every schema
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
    positive_vector,
)

PREFIX = "controller."
ROBOT_JOINTS: dict[str, int] = {"robot6": 6, "robot8": 8}
"""Joint counts of the two robots (seed 004: 6-DOF arm; seed 000: arm + 2-DOF platform)."""
NAMED_COEFFICIENTS = ("case1", "case2")
"""Seed 000 Table 5 coefficient sets known to millbot_cutting.Coefficients.named."""

ID_LAWS = ("id_pd", "id_pid")
FUZZY_LAWS = ("fuzzy", "fuzzy_pid")
PID_LAWS = ("id_pid", "fuzzy_pid")
ALL_LAWS = ID_LAWS + FUZZY_LAWS


@dataclass(frozen=True)
class ParameterSpec:
    """One controller parameter: ROS type, the laws that use it, whether they require it, default."""

    name: str
    ros_type: str  # "string" | "double" | "double_array"
    laws: tuple[str, ...]
    required: bool
    description: str
    default: Any = None


PARAMETER_SCHEMA: dict[str, ParameterSpec] = {
    spec.name: spec
    for spec in (
        ParameterSpec(
            "controller.type",
            "string",
            ALL_LAWS,
            True,
            "control law: id_pd | id_pid (seed 000 §4, seed 004 §IV) | fuzzy | fuzzy_pid (seed 000 §5)",
        ),
        ParameterSpec(
            "controller.robot",
            "string",
            ALL_LAWS,
            False,
            "robot6 | robot8; fixes the joint count the arrays are checked against",
        ),
        ParameterSpec(
            "controller.kp",
            "double_array",
            ID_LAWS + ("fuzzy_pid",),
            True,
            "K_P diagonal (1/s²), seed 000 Eq. 46, seed 004 Eq. 34",
        ),
        ParameterSpec(
            "controller.kv",
            "double_array",
            ID_LAWS + ("fuzzy_pid",),
            True,
            "K_V diagonal (1/s), seed 000 Eq. 47, seed 004 Eq. 35",
        ),
        ParameterSpec("controller.ki", "double_array", PID_LAWS, True, "K_I diagonal (1/s³)"),
        ParameterSpec(
            "controller.i_clamp", "double_array", PID_LAWS, True, "anti-windup: |K_I ∫e dt| ≤ i_clamp (rad/s² | m/s²)"
        ),
        ParameterSpec(
            "controller.e_range",
            "double_array",
            FUZZY_LAWS,
            True,
            "position-error domain half-widths (rad | m), seed 000 Table 6",
        ),
        ParameterSpec(
            "controller.de_range",
            "double_array",
            FUZZY_LAWS,
            True,
            "velocity-error domain half-widths (rad/s | m/s), seed 000 Table 6",
        ),
        ParameterSpec(
            "controller.u_range",
            "double_array",
            FUZZY_LAWS,
            True,
            "torque-adjustment domain half-widths (N·m | N), seed 000 Table 6",
        ),
        ParameterSpec(
            "controller.u_scale", "double", FUZZY_LAWS, False, "output-domain scale factor (seed 000 §6.3: ×3, ×5)", 1.0
        ),
        ParameterSpec(
            "controller.cutting_coefficients",
            "string",
            ID_LAWS,
            False,
            "cutting-force prediction Q̂: case1 | case2 (seed 000 Table 5) | none | path to a "
            "millbot_cutting coefficient YAML (relative to the params file)",
            "none",
        ),
        ParameterSpec(
            "controller.blend_time",
            "double",
            ALL_LAWS,
            False,
            "bumpless-switch blend window (s); 0 = hard switch",
            0.05,
        ),
    )
}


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


class _Source:
    """Where parameters came from, for error messages: file name and per-key line numbers."""

    def __init__(self, name: str | None = None, lines: Mapping[str, int] | None = None) -> None:
        self.name, self.lines = name, dict(lines or {})

    def error(self, key: str, problem: str) -> ParameterError:
        where = (
            "" if self.name is None else (f"{self.name}:{self.lines[key]}: " if key in self.lines else f"{self.name}: ")
        )
        return ParameterError(f"{where}parameter '{key}': {problem}")


def _string(source: _Source, key: str, value: Any, choices: tuple[str, ...] | None = None) -> str:
    if not isinstance(value, str):
        raise source.error(key, f"expected a string, got {value!r}")
    if choices is not None and value not in choices:
        raise source.error(key, f"unknown value {value!r}; expected one of {list(choices)}")
    return value


def _double(
    source: _Source, key: str, value: Any, minimum_exclusive: float | None = 0.0, minimum_inclusive: float | None = None
) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise source.error(key, f"expected a finite number, got {value!r}")
    if minimum_exclusive is not None and not value > minimum_exclusive:
        raise source.error(key, f"must be > {minimum_exclusive}, got {value!r}")
    if minimum_inclusive is not None and not value >= minimum_inclusive:
        raise source.error(key, f"must be >= {minimum_inclusive}, got {value!r}")
    return float(value)


def _array(source: _Source, key: str, value: Any, n_joints: int | None):
    if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__len__"):
        raise source.error(key, f"expected a list of numbers (one per joint), got {value!r}")
    if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
        raise source.error(key, f"expected a list of numbers, got {list(value)!r}")
    try:
        return positive_vector("value", value, n_joints)
    except ValueError as exc:
        raise source.error(key, str(exc).removeprefix("value: ")) from None


def _coefficients(source: _Source, key: str, value: Any, base_dir: Path | None) -> str | None:
    name = _string(source, key, value)
    if name == "none":
        return None
    if name in NAMED_COEFFICIENTS:
        return name
    path = Path(name)
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    if not path.is_file():
        raise source.error(
            key,
            f"expected one of {[*NAMED_COEFFICIENTS, 'none']} or an existing coefficient "
            f"file, got {name!r} (looked for {path})",
        )
    return str(path.resolve())


def parse_parameters(
    flat: Mapping[str, Any],
    n_joints: int | None = None,
    *,
    source: str | None = None,
    lines: Mapping[str, int] | None = None,
    base_dir: str | Path | None = None,
) -> ControllerConfig:
    """Validate flat ``controller.*`` parameters and build the typed configuration.

    ``n_joints`` (e.g. the robot model's) fixes the array lengths; otherwise ``controller.robot`` does,
    otherwise the first array's length.  ``source``/``lines`` only enrich error messages; relative
    coefficient paths are resolved against ``base_dir``.
    """
    where = _Source(source, lines)
    ours = {k: v for k, v in flat.items() if k.startswith(PREFIX) and v is not None}
    unknown = sorted(set(ours) - set(PARAMETER_SCHEMA))
    if unknown:
        raise where.error(unknown[0], f"unknown parameter; known: {sorted(PARAMETER_SCHEMA)}")
    if "controller.type" not in ours:
        raise where.error("controller.type", f"missing; expected one of {list(ALL_LAWS)}")
    kind = _string(where, "controller.type", ours["controller.type"], ALL_LAWS)
    for key in ours:
        if kind not in PARAMETER_SCHEMA[key].laws:
            raise where.error(key, f"not used by controller.type {kind!r}; remove it")
    for spec in PARAMETER_SCHEMA.values():
        if spec.required and kind in spec.laws and spec.name not in ours:
            raise where.error(spec.name, f"missing; required by controller.type {kind!r} ({spec.description})")

    robot = None
    if "controller.robot" in ours:
        robot = _string(where, "controller.robot", ours["controller.robot"], tuple(ROBOT_JOINTS))
        if n_joints is not None and n_joints != ROBOT_JOINTS[robot]:
            raise where.error(
                "controller.robot", f"{robot!r} has {ROBOT_JOINTS[robot]} joints but the model has {n_joints}"
            )
        n_joints = ROBOT_JOINTS[robot]

    arrays = {}
    for key, spec in PARAMETER_SCHEMA.items():
        if spec.ros_type == "double_array" and key in ours:
            arrays[key.removeprefix(PREFIX)] = _array(where, key, ours[key], n_joints)
            n_joints = arrays[key.removeprefix(PREFIX)].shape[0]

    def get(name: str) -> Any:
        return ours.get(PREFIX + name, PARAMETER_SCHEMA[PREFIX + name].default)

    def fuzzy() -> FuzzyParameters:
        return FuzzyParameters(
            arrays["e_range"],
            arrays["de_range"],
            arrays["u_range"],
            _double(where, "controller.u_scale", get("u_scale")),
        )

    def pid() -> PIDGains:
        return PIDGains(arrays["kp"], arrays["kv"], arrays["ki"], arrays["i_clamp"])

    params: LawParameters
    if kind == "id_pd":
        params = PDGains(arrays["kp"], arrays["kv"])
    elif kind == "id_pid":
        params = pid()
    elif kind == "fuzzy":
        params = fuzzy()
    else:
        params = FuzzyPIDParameters(fuzzy(), pid())
    coefficients = None
    if kind in ID_LAWS:
        coefficients = _coefficients(
            where,
            "controller.cutting_coefficients",
            get("cutting_coefficients"),
            None if base_dir is None else Path(base_dir),
        )
    blend_time = _double(where, "controller.blend_time", get("blend_time"), None, 0.0)
    return ControllerConfig(kind, params, int(n_joints), robot, coefficients, blend_time)


# ---------------------------------------------------------------------------------------------
# params files


def _flatten(
    node: yaml.Node, prefix: str, constructor: yaml.SafeLoader, values: dict[str, Any], lines: dict[str, int]
) -> None:
    for key_node, value_node in node.value:
        key = prefix + str(constructor.construct_object(key_node, deep=True))
        if isinstance(value_node, yaml.MappingNode):
            _flatten(value_node, key + ".", constructor, values, lines)
        else:
            values[key] = constructor.construct_object(value_node, deep=True)
            lines[key] = key_node.start_mark.line + 1


def read_parameters_file(path: str | Path, node_name: str = "controller") -> tuple[dict[str, Any], dict[str, int]]:
    """Flat parameters of ``node_name`` (and ``/**``) from a ROS 2 params file, with 1-based line numbers."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read params file ({exc.strerror})") from exc
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise ParameterError(
            f"{path}:{'' if mark is None else str(mark.line + 1) + ':'} invalid YAML: {getattr(exc, 'problem', exc)}"
        ) from exc
    if not isinstance(root, yaml.MappingNode):
        raise ParameterError(f"{path}: expected a mapping '{node_name}: {{ros__parameters: ...}}'")
    constructor = yaml.SafeLoader("")
    values: dict[str, Any] = {}
    lines: dict[str, int] = {}
    sections = {str(constructor.construct_object(k)): (k, v) for k, v in root.value}
    found = False
    for name in ("/**", node_name, "/" + node_name):
        if name not in sections:
            continue
        key_node, section = sections[name]
        params = None
        if isinstance(section, yaml.MappingNode):
            params = next((v for k, v in section.value if constructor.construct_object(k) == "ros__parameters"), None)
        if not isinstance(params, yaml.MappingNode):
            raise ParameterError(
                f"{path}:{key_node.start_mark.line + 1}: section '{name}' needs a 'ros__parameters' mapping"
            )
        _flatten(params, "", constructor, values, lines)
        found = True
    if not found:
        raise ParameterError(
            f"{path}: no section for node '{node_name}' (expected '{node_name}:' or '/**:' with "
            f"'ros__parameters'); found {sorted(sections)}"
        )
    return values, lines


def load_parameters_file(
    path: str | Path, n_joints: int | None = None, node_name: str = "controller"
) -> ControllerConfig:
    """Read and validate a controller params file; errors name the file, line and parameter."""
    values, lines = read_parameters_file(path, node_name)
    return parse_parameters(values, n_joints, source=str(path), lines=lines, base_dir=Path(path).parent)
