"""Declarative, typed parameter schemas: the one system every node and the in-process simulation use (no rclpy).

In the spirit of ros2_controllers' generate_parameter_library, each ``Parameter`` is declared once: name, default
(its type is the parameter's ROS type; ``type`` gives it when there is no default), description, validation, and
whether it is required or per joint. ``validate`` turns a flat mapping (ROS parameters, a params file, a scenario
section) into checked Python values and rejects unknown names, wrong types, wrong array lengths and out-of-range
values with a ParameterError naming the parameter and its source (file and line when it comes from a file).

A ``per_joint`` parameter is a double array with one entry per joint of the robot, given either as a list in the
robot's joint order (``controller.kp: [100.0, ...]``) or by joint name, one flat parameter per joint
(``controller.kp.joint_1: 100.0``; ROS 2 parameters are flat scalars and arrays, and a params file's nested
``controller.kp: {joint_1: 100.0, ...}`` flattens to exactly these names; in a Python mapping such as a scenario
section the nested ``{joint: value}`` is taken as it is). An optional array whose ROS declaration needs a typed
default names the values that mean "not set" (``unset``, the plant's ``[0.0]`` and ``[]``): they are kept as given,
with no length or range check. A ``Schema`` adds the rules across
parameters: a selector parameter whose value picks the parameters that are used (the controller law).
``read_parameters_file`` reads one node's flat parameters from a ROS 2 params file with their lines.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml


class ParameterError(ValueError):
    """A parameter is unknown, of the wrong type or out of range; the message names it and its source."""


ROS_TYPES = {bool: "bool", int: "integer", float: "double", str: "string", list: "double_array"}


@dataclass(frozen=True)
class Parameter:
    """One parameter: name, default (its type is the parameter's type), description, optional check."""

    name: str
    default: Any
    description: str
    check: Callable[[Any], str | None] | None = None  # a problem ("must be > 0") or None; per joint: of each entry
    length: int | None = None  # required array length (None: any)
    type: str | None = None  # ROS type when the default (None) does not give it: string | double | double_array
    required: bool = False  # must be given (when used: see Schema.uses)
    per_joint: bool = False  # a double array with one entry per joint, as a list or by joint name (name.<joint>)
    unset: tuple[list[float], ...] = ()  # values that mean "not set" (kept as given, not checked): [0.0] for none

    @property
    def ros_type(self) -> str:
        """The ROS parameter type: ``type``, else the default's."""
        return self.type or ROS_TYPES[type(self.default)]


def positive(value: Any) -> str | None:
    """Check: every number is finite and > 0."""
    values = value if isinstance(value, (list, tuple)) else [value]
    return None if all(math.isfinite(v) and v > 0 for v in values) else "must be positive and finite"


def non_negative(value: Any) -> str | None:
    """Check: every number is finite and >= 0."""
    values = value if isinstance(value, (list, tuple)) else [value]
    return None if all(math.isfinite(v) and v >= 0 for v in values) else "must be finite and >= 0"


def greater_than(bound: float) -> Callable[[Any], str | None]:
    """Check: the number is > ``bound``."""
    return lambda value: None if value > bound else f"must be > {bound}"


def at_least(bound: float) -> Callable[[Any], str | None]:
    """Check: the number is >= ``bound``."""
    return lambda value: None if value >= bound else f"must be >= {bound}"


def one_of(*choices: str) -> Callable[[Any], str | None]:
    """Check: the value is one of ``choices``."""
    return lambda value: None if value in choices else f"must be one of {list(choices)}"


@dataclass(frozen=True)
class Source:
    """Where values came from, for error messages: a label (node, scenario section, file) and each name's line."""

    label: str | None = None
    lines: Mapping[str, int] = field(default_factory=dict)

    def at(self, name: str | None = None) -> str:
        """The message prefix: 'label:line: ', 'label: ' or ''."""
        if self.label is None:
            return ""
        return f"{self.label}:{self.lines[name]}: " if name in self.lines else f"{self.label}: "


@dataclass(frozen=True)
class Schema(Mapping[str, Parameter]):
    """Parameters by name plus the rules across them (a selector parameter picks the parameters that are used)."""

    parameters: tuple[Parameter, ...]
    selector: str | None = None  # a string parameter; a given parameter its value does not use is an error
    uses: Mapping[str, tuple[str, ...]] = field(default_factory=dict)  # selector value → names (unlisted: all use)
    names: dict[str, Parameter] = field(init=False, repr=False, compare=False)  # by name (by-name entries not)

    def __post_init__(self) -> None:
        object.__setattr__(self, "names", {spec.name: spec for spec in self.parameters})

    def __getitem__(self, name: str) -> Parameter:
        return self.names[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self.names)

    def __len__(self) -> int:
        return len(self.names)

    def used_by(self, choice: Any) -> set[str]:
        """The names the selector value ``choice`` uses (every name without a selector)."""
        listed = {name for names in self.uses.values() for name in names}
        return (set(self.names) - listed) | set(self.uses.get(choice, ()))

    def base_name(self, key: str) -> str | None:
        """The parameter ``key`` belongs to: itself, the per-joint parameter of a by-name entry, or None."""
        if key in self.names:
            return key
        head = key.rpartition(".")[0]
        return head if head in self.names and self[head].per_joint else None

    def joint_entries(self, joint_names: Sequence[str]) -> list[str]:
        """The by-name entries ``name.<joint>`` of every per-joint parameter (to declare them as ROS parameters)."""
        return [f"{spec.name}.{joint}" for spec in self.parameters if spec.per_joint for joint in joint_names]

    def used(self, values: Mapping[str, Any]) -> dict[str, Any]:
        """The set, known entries of ``values`` that the selector's value uses (for a runtime switch of it)."""
        names = self.used_by(values.get(self.selector))
        return {k: v for k, v in values.items() if v is not None and self.base_name(k) in names}

    def error(self, source: Source, name: str, problem: str, at: str | None = None) -> ParameterError:
        """ParameterError "<source>parameter '<name>' <problem>", the source of ``at`` (default: ``name``)."""
        return ParameterError(f"{source.at(at or name)}parameter '{name}' {problem}")

    def validate(
        self,
        values: Mapping[str, Any],
        source: Source,
        lengths: Mapping[str, int] | None = None,
        joints: Sequence[str] | int | None = None,
    ) -> dict[str, Any]:
        """Checked values of every parameter (defaults filled in); see ``validate``."""
        unknown = sorted(k for k in values if self.base_name(k) is None)
        if unknown:  # all of them, where the first came from
            raise ParameterError(f"{source.at(unknown[0])}unknown parameter(s) {unknown}; known: {sorted(self.names)}")
        given = {self.base_name(k) for k in values}
        used, by = set(self.names), ""
        if self.selector is not None:
            choices = list(self.uses)
            if self.selector not in values:
                raise self.error(source, self.selector, f"missing; expected one of {choices}")
            choice = _coerce(self[self.selector], values[self.selector], self, source)
            if choice not in self.uses:
                raise self.error(source, self.selector, f"unknown value {choice!r}; expected one of {choices}")
            used, by = self.used_by(choice), f" by {self.selector} {choice!r}"
            for key in values:
                if self.base_name(key) not in used:
                    raise self.error(source, key, f"not used by {self.selector} {choice!r}; remove it")
        for spec in self.parameters:
            if spec.required and spec.name in used and spec.name not in given:
                raise self.error(source, spec.name, f"missing; required{by} ({spec.description})")
        count = joints if isinstance(joints, int) else None if joints is None else len(joints)
        result = {}
        for spec in self.parameters:
            if spec.per_joint and spec.name in given:
                value = _per_joint(spec, values, joints, count, self, source)
                count = count if value in spec.unset else len(value)
            elif spec.name in values:
                value = _coerce(spec, values[spec.name], self, source)
            else:
                value = spec.default
            length = (lengths or {}).get(spec.name, spec.length)
            if length is not None and isinstance(value, list) and value not in spec.unset and len(value) != length:
                raise self.error(source, spec.name, f"must have {length} entries, got {len(value)}")
            if spec.check is not None and not spec.per_joint and value not in ("", [], None):
                problem = spec.check(value)
                if problem:
                    raise self.error(source, spec.name, f"{problem}, got {value!r}")
            result[spec.name] = value
        return result


def _coerce(spec: Parameter, value: Any, schema: Schema, source: Source) -> Any:
    fail = lambda what: schema.error(source, spec.name, f"{what}, got {value!r}")  # noqa: E731
    kind = spec.ros_type
    if kind == "bool":
        if not isinstance(value, bool):
            raise fail("must be true or false")
        return value
    if kind == "integer":
        if isinstance(value, bool) or not isinstance(value, int):
            raise fail("must be an integer")
        return value
    if kind == "double":
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise fail("must be a finite number")
        return float(value)
    if kind == "string":
        if not isinstance(value, str):
            raise fail("must be a string")
        return value
    if kind == "double_array":
        if not isinstance(value, (list, tuple)) or any(
            isinstance(v, bool) or not isinstance(v, (int, float)) for v in value
        ):
            raise fail("must be a list of numbers")
        if any(not math.isfinite(v) for v in value):
            raise fail("must contain finite numbers only")
        return [float(v) for v in value]
    raise TypeError(f"unsupported type {kind!r} of {spec.name}")


def _per_joint(
    spec: Parameter,
    values: Mapping[str, Any],
    joints: Sequence[str] | int | None,
    count: int | None,
    schema: Schema,
    source: Source,
) -> list[float]:
    """The per-joint list of ``spec``: a list (joint order), an ``unset`` value, or by joint name (dotted or nested)."""
    prefix = spec.name + "."
    dotted = {k.removeprefix(prefix): k for k in values if k.startswith(prefix)}
    names = None if joints is None or isinstance(joints, int) else list(joints)
    if dotted and spec.name in values:
        raise schema.error(source, spec.name, f"give it as a list or by joint name, not both ({sorted(dotted)})")
    value = values.get(spec.name)
    if isinstance(value, Mapping):
        by_name = {str(joint): (v, f"{prefix}{joint}") for joint, v in value.items()}
    else:
        by_name = {joint: (values[key], key) for joint, key in dotted.items()}
    if by_name:
        first = next(iter(by_name.values()))[1]
        if names is None:
            raise schema.error(source, spec.name, "by joint name needs the robot's joint names", first)
        for joint, (_, key) in by_name.items():
            if joint not in names:
                raise schema.error(source, spec.name, f"unknown joint '{joint}' ({key}); the joints: {names}", key)
        missing = [joint for joint in names if joint not in by_name]
        if missing:
            raise schema.error(
                source, spec.name, f"missing joint '{missing[0]}' (by name, every joint needs one)", first
            )
        entries = [by_name[joint] for joint in names]
    else:
        if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
            raise schema.error(source, spec.name, f"expected a list of numbers (one per joint), got {value!r}")
        entries = [(v, spec.name) for v in value]
    for v, key in entries:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise schema.error(source, spec.name, f"expected a list of numbers, got {v!r} ({key})", key)
    result = [float(v) for v, _ in entries]
    if not by_name:
        if result in spec.unset:
            return result
        if not result:
            raise schema.error(source, spec.name, "expected a non-empty list of numbers (one per joint), got []")
        if count is not None and len(result) != count:
            raise schema.error(source, spec.name, f"expected {count} values (one per joint), got {len(result)}")
    for index, v in enumerate(result):
        problem = None if spec.check is None else spec.check(v)
        if problem:
            joint = "" if names is None else f" ({names[index]})"
            raise schema.error(
                source, spec.name, f"every value {problem}; joint index {index}{joint} is {v!r}", entries[index][1]
            )
    return result


def validate(
    schema: Schema | Sequence[Parameter],
    values: Mapping[str, Any],
    where: str | Source,
    lengths: Mapping[str, int] | None = None,
    joints: Sequence[str] | int | None = None,
) -> dict[str, Any]:
    """Checked values for every schema entry (defaults filled in); ``lengths`` fixes array lengths by name and
    ``joints`` (the robot's joint names, or only their count) the per-joint ones (else the first one given does)."""
    schema = schema if isinstance(schema, Schema) else Schema(tuple(schema))
    return schema.validate(values, where if isinstance(where, Source) else Source(where), lengths, joints)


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


def read_parameters_file(path: str | Path, node_name: str) -> tuple[dict[str, Any], dict[str, int]]:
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
