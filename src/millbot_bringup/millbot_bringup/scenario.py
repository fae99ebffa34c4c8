"""Scenario files (config/scenarios/*.yaml): one experiment, expanded to each node's ROS parameters.

A scenario names the robot, tool path, cutting data and disturbance, the controller parameter file,
the initial deviation and the duration. ``load_scenario`` validates it (unknown keys, wrong types and
bad values are errors naming the file and the key) and ``Scenario.node_parameters`` gives the flat
parameter dict of every node, exactly what the generated ``--params-file`` of each node contains.
``settings`` (the command line's ``--set KEY=VALUE``) change single keys before the same validation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import yaml

from millbot_common.config_lookup import resolve_config
from millbot_common.parameters import ParameterError, read_parameters_file, validate
from millbot_cutting import PRESETS, EndMill
from millbot_dynamics.model import load_robot
from millbot_dynamics.plant_config import plant_parameters
from millbot_fuzzy_ctrl.parameters import parse_parameters
from millbot_planner.planner_config import PLANNER_SCHEMA, check_plan_rate


def _millimetres(metres: float) -> float:
    """The schema's unit, rounded to 1e-9 mm (exact for the seeds' values)."""
    return round(metres * 1e3, 9)


def preset_parameters(name: str) -> tuple[dict[str, Any], float]:
    """(cutting.* parameters in the schema's units, spindle rpm) of a millbot_cutting preset (seed000/002/004)."""
    setup = PRESETS[name]()
    tool, cut = setup.tool, setup.cut
    cutting = {
        "cutting.tool": "end_mill" if isinstance(tool, EndMill) else "ball_end_mill",
        "cutting.diameter_mm": _millimetres(tool.diameter),
        "cutting.flutes": tool.flutes,
        "cutting.helix_deg": round(math.degrees(tool.helix_angle), 9),
        "cutting.radial_width_mm": _millimetres(cut.radial_width),
        "cutting.axial_depth_mm": _millimetres(cut.axial_depth),
        "cutting.feed_per_tooth_mm": _millimetres(cut.feed_per_tooth),
        "cutting.down_milling": cut.down_milling,
    }
    return cutting, round(setup.spindle_rpm, 9)


SECTIONS = {"toolpath", "cutting", "disturbance", "controller_overrides", "initial_deviation", "plant", "planner"}
TOP_KEYS = {
    "name",
    "description",
    "robot",
    "duration",
    "control_rate",
    "plan_rate",
    "tf_rate",
    "mode",
    "controller",
} | SECTIONS
DEFAULT_PLAN_RATE = 1000.0  # Hz: waypoints of the plan when the scenario does not say (at most the control rate)


class RunError(RuntimeError):
    """A scenario's run failed (a node died, plant fault, Ctrl-C); the message names the node and quotes its log."""


@dataclass(frozen=True)
class Scenario:
    """A validated scenario and the parameters of each node it runs."""

    name: str
    description: str
    source: str
    controller_file: str
    node_parameters: dict[str, dict[str, Any]]
    raw: dict[str, Any]
    settings: tuple[str, ...] = ()  # the --set KEY=VALUE that changed the file's scenario (raw has them applied)

    @property
    def duration(self) -> float:
        """Simulated duration requested (s; 0 = the whole plan)."""
        return float(self.node_parameters["plant"]["duration"])

    def to_yaml(self) -> str:
        """The scenario and the resolved parameters of every node (for /millbot/run_info)."""
        return yaml.safe_dump(
            {
                "scenario": self.raw,
                "source": self.source,
                "controller_file": self.controller_file,
                "settings": list(self.settings),
                "parameters": self.node_parameters,
            },
            sort_keys=True,
        )


def _fail(source: str, key: str, what: str) -> ParameterError:
    return ParameterError(f"{source}: key '{key}': {what}")


def find_scenario(name_or_path: str) -> Path:
    """A scenario path, or the name of one in config/scenarios (with or without .yaml)."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    return resolve_config("millbot_bringup", name_or_path if name_or_path.endswith(".yaml") else f"{name_or_path}.yaml")


def parse_setting(text: str) -> tuple[str, str | None, Any]:
    """(top key, section key or None, value) of one ``--set KEY=VALUE``; the value is read as YAML.

    Dotted keys reach into a section at the first dot only: ``controller_overrides.controller.u_scale=5``
    sets the key ``controller.u_scale`` of ``controller_overrides``. ``1e3``-style numbers (strings for
    YAML 1.1) are numbers here.
    """
    key, equals, value_text = text.partition("=")
    key = key.strip()
    if not equals or not key:
        raise ParameterError(f"--set {text!r}: expected KEY=VALUE (e.g. control_rate=16000)")
    top, dot, sub = key.partition(".")
    if top not in TOP_KEYS:
        raise ParameterError(f"--set {text}: unknown key '{key}' (known: {sorted(TOP_KEYS)})")
    if top in SECTIONS and not sub:
        raise ParameterError(f"--set {text}: key '{key}' is a section: set one of its keys, e.g. '{key}.<key>=VALUE'")
    if top not in SECTIONS and dot:
        raise ParameterError(f"--set {text}: key '{key}': '{top}' is a single value, not a section")
    try:
        value = yaml.safe_load(value_text)
    except yaml.YAMLError as exc:
        raise ParameterError(f"--set {text}: key '{key}': value is not valid YAML: {exc}") from exc
    if isinstance(value, str):
        try:
            value = float(value) if value.strip().lower() not in ("nan", "inf", "-inf", "infinity") else value
        except ValueError:
            pass
    return top, sub or None, value


def apply_settings(scenario: dict[str, Any], settings: Sequence[str]) -> dict[str, Any]:
    """A copy of the scenario mapping with every ``--set KEY=VALUE`` applied in order (see ``parse_setting``)."""
    data = {key: dict(value) if isinstance(value, dict) else value for key, value in scenario.items()}
    for text in settings:
        top, sub, value = parse_setting(text)
        if sub is None:
            data[top] = value
        else:
            section = data.get(top) or {}
            if not isinstance(section, dict):
                raise ParameterError(f"--set {text}: scenario.{top} is not a mapping")
            data[top] = {**section, sub: value}
    return data


def load_scenario(name_or_path: str, overrides: dict[str, Any] | None = None, settings: Sequence[str] = ()) -> Scenario:
    """Load and validate a scenario; ``overrides`` replace top-level keys (e.g. duration for short tests), then the
    ``settings`` (``--set KEY=VALUE``) change single keys; errors name the key and, for a setting, the ``--set``."""
    try:
        path = find_scenario(name_or_path)
    except FileNotFoundError as exc:
        raise ParameterError(f"scenario '{name_or_path}' not found: {exc}") from exc
    source = str(path)
    try:
        raw = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ParameterError(f"{source}: not valid YAML: {exc}") from exc
    if not isinstance(raw, dict) or not isinstance(raw.get("scenario"), dict):
        raise _fail(source, "scenario", "the file must have a top-level 'scenario' mapping")
    data = apply_settings({**raw["scenario"], **(overrides or {})}, settings)
    unknown = sorted(set(data) - TOP_KEYS)
    if unknown:
        raise _fail(source, f"scenario.{unknown[0]}", f"unknown key (known: {sorted(TOP_KEYS)})")
    label = f"{source} with --set {' '.join(settings)}" if settings else source
    return _expand(data, source, label, tuple(settings))


def _section(data: dict, key: str, source: str) -> dict:
    value = data.get(key, {}) or {}
    if not isinstance(value, dict):
        raise _fail(source, f"scenario.{key}", "must be a mapping")
    return value


def _expand(data: dict, source: str, label: str, settings: tuple[str, ...]) -> Scenario:
    robot = data.get("robot", "robot8")
    common = {"robot": robot}
    rate = data.get("control_rate", 1000.0)
    cutting_section = dict(_section(data, "cutting", label))
    preset = cutting_section.pop("preset", "seed000")
    if preset not in PRESETS:
        raise _fail(label, "scenario.cutting.preset", f"unknown preset {preset!r} (have {sorted(PRESETS)})")
    preset_cutting, spindle_rpm = preset_parameters(preset)
    cutting = {**preset_cutting, **{f"cutting.{k}": v for k, v in cutting_section.items()}}
    disturbance = {f"disturbance.{k}": v for k, v in _section(data, "disturbance", label).items()}
    recorded = disturbance.get("disturbance.recorded_csv")
    if recorded:  # relative names: next to the scenario, else in config/cutting
        near = Path(source).parent / recorded
        disturbance["disturbance.recorded_csv"] = str(
            near if near.is_file() else resolve_config("millbot_cutting", recorded)
        )
    deviation = _section(data, "initial_deviation", label)
    unknown_dev = sorted(set(deviation) - {"joint", "tool_mm"})
    if unknown_dev:
        raise _fail(label, f"scenario.initial_deviation.{unknown_dev[0]}", "unknown key (known: joint, tool_mm)")
    plant = {
        **common,
        "mode": data.get("mode", "lockstep"),
        "control_rate": rate,
        "duration": data.get("duration", 0.0),
        "tf_rate": data.get("tf_rate", 50.0),
        **_section(data, "plant", label),
        **cutting,
        **disturbance,
    }
    if "joint" in deviation:
        plant["initial_deviation_joint"] = deviation["joint"]
    if "tool_mm" in deviation:
        plant["initial_deviation_tool_mm"] = deviation["tool_mm"]
    default_plan_rate = min(DEFAULT_PLAN_RATE, rate) if isinstance(rate, (int, float)) else DEFAULT_PLAN_RATE
    planner = {
        **common,
        "control_rate": rate,
        "plan_rate": data.get("plan_rate", default_plan_rate),
        "duration": data.get("duration", 0.0),
        "spindle_rpm": spindle_rpm,
        "flutes": cutting["cutting.flutes"],
        "feed_per_tooth_mm": cutting["cutting.feed_per_tooth_mm"],
        **{f"toolpath.{k}": v for k, v in _section(data, "toolpath", label).items()},
        **_section(data, "planner", label),
    }
    controller_file = str(data.get("controller", "fuzzy.yaml"))
    controller_path = (
        Path(controller_file)
        if Path(controller_file).is_file()
        else resolve_config("millbot_fuzzy_ctrl", controller_file)
    )
    try:
        joint_names = load_robot(robot).joint_names
    except ValueError as exc:
        raise _fail(label, "scenario.robot", str(exc)) from exc
    controller_values, lines = read_parameters_file(controller_path, "controller")
    overrides = _section(data, "controller_overrides", label)
    controller = {**controller_values, **overrides}
    parse_parameters(
        controller_values,
        joint_names=joint_names,
        source=str(controller_path),
        lines=lines,
        base_dir=controller_path.parent,
    )
    if overrides:  # a bad override is the scenario's fault, not the controller file's
        parse_parameters(
            controller,
            joint_names=joint_names,
            source=f"{label}: scenario.controller_overrides on {controller_path.name}",
            base_dir=controller_path.parent,
        )
    coefficient_file = controller.get("controller.cutting_coefficients")
    if coefficient_file not in (None, "case1", "case2", "none") and not Path(coefficient_file).is_absolute():
        controller["controller.cutting_coefficients"] = str(
            controller_path.parent / coefficient_file
        )  # as the file meant it
    controller = {**controller, **common, "tf_rate": data.get("tf_rate", 50.0), **cutting}
    where = lambda node: f"{label} (node {node})"  # noqa: E731
    node_parameters = {
        "planner": validate(PLANNER_SCHEMA, planner, where("planner")),
        "plant": plant_parameters(plant, where("plant")),
        "controller": controller,
    }
    try:
        check_plan_rate(node_parameters["planner"]["plan_rate"], node_parameters["planner"]["control_rate"])
    except ValueError as exc:
        raise _fail(label, "scenario.plan_rate", str(exc)) from exc
    return Scenario(
        str(data.get("name", Path(source).stem)),
        str(data.get("description", "")),
        source,
        str(controller_path),
        node_parameters,
        data,
        settings,
    )
