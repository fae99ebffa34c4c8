"""Typed, validated parameter schemas shared by the nodes and the in-process simulation (no rclpy).

A schema is a tuple of ``Parameter``; ``validate`` turns a flat mapping (ROS parameters, or a scenario
section) into checked Python values and rejects unknown names, wrong types, wrong array lengths and
out-of-range values with a message naming the parameter and where it came from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence


class ParameterError(ValueError):
    """A parameter is unknown, of the wrong type or out of range; the message names it and its source."""


@dataclass(frozen=True)
class Parameter:
    """One parameter: name, default (its type is the parameter's type), description, optional check."""

    name: str
    default: Any
    description: str
    check: Callable[[Any], str | None] | None = None
    length: int | None = None  # required array length (None: any)


def positive(value: Any) -> str | None:
    """Check: every number is finite and > 0."""
    values = value if isinstance(value, (list, tuple)) else [value]
    return None if all(math.isfinite(v) and v > 0 for v in values) else "must be positive and finite"


def non_negative(value: Any) -> str | None:
    """Check: every number is finite and >= 0."""
    values = value if isinstance(value, (list, tuple)) else [value]
    return None if all(math.isfinite(v) and v >= 0 for v in values) else "must be finite and >= 0"


def one_of(*choices: str) -> Callable[[Any], str | None]:
    """Check: the value is one of ``choices``."""
    return lambda value: None if value in choices else f"must be one of {list(choices)}"


def _coerce(spec: Parameter, value: Any, where: str) -> Any:
    default = spec.default
    fail = lambda what: ParameterError(f"{where}: parameter '{spec.name}' {what}, got {value!r}")  # noqa: E731
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise fail("must be true or false")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise fail("must be an integer")
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise fail("must be a finite number")
        return float(value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise fail("must be a string")
        return value
    if isinstance(default, (list, tuple)):
        if not isinstance(value, (list, tuple)) or any(
            isinstance(v, bool) or not isinstance(v, (int, float)) for v in value
        ):
            raise fail("must be a list of numbers")
        if any(not math.isfinite(v) for v in value):
            raise fail("must contain finite numbers only")
        return [float(v) for v in value]
    raise TypeError(f"unsupported default type for {spec.name}")


def validate(
    schema: Sequence[Parameter], values: Mapping[str, Any], where: str, lengths: Mapping[str, int] | None = None
) -> dict[str, Any]:
    """Checked values for every schema entry (defaults filled in); ``lengths`` fixes array lengths by name."""
    known = {spec.name: spec for spec in schema}
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ParameterError(f"{where}: unknown parameter(s) {unknown}; known: {sorted(known)}")
    result = {}
    for spec in schema:
        value = _coerce(spec, values[spec.name], where) if spec.name in values else spec.default
        length = (lengths or {}).get(spec.name, spec.length)
        if length is not None and isinstance(value, list) and value and len(value) != length:
            raise ParameterError(f"{where}: parameter '{spec.name}' must have {length} entries, got {len(value)}")
        if spec.check is not None and value not in ("", []):
            problem = spec.check(value)
            if problem:
                raise ParameterError(f"{where}: parameter '{spec.name}' {problem}, got {value!r}")
        result[spec.name] = value
    return result
