"""/millbot/plan_info typed: the planner's summary of its plan, with its one YAML encoder and one decoder (no rclpy).

The fields and their meanings are the /millbot/plan_info row of docs/ARCHITECTURE.md's topic table. Units are SI
(s, rad, Hz) except where the key names its unit (rpm, mm/s) and in spindle_law's speed column (rpm); consumers
convert at their edge (millbot_dynamics.cutting_load). ``to_yaml`` writes the bytes ``yaml.safe_dump`` writes for
the plain mapping (keys sorted), so the message is what the untyped planner published.
"""

from __future__ import annotations

import reprlib
import typing
from dataclasses import dataclass
from typing import Any, Mapping

import yaml

from .messages import Topic

_TOPIC = Topic.PLAN_INFO


@dataclass(frozen=True)
class PlanInfo:
    """What the planner tells the plant, the controller and the recorder about its plan (/millbot/plan_info)."""

    robot: str  # robot description the plan is for: robot6, robot8 or a YAML path
    joint_names: tuple[str, ...]  # in q order
    duration: float  # s: time of the last waypoint
    control_rate: float  # Hz: consumers sample the plan at this rate
    plan_rate: float  # Hz: waypoints per second
    spindle_rpm: float  # the largest spindle speed (informational)
    feed_speed_mm_s: float  # the cutting data's feed
    spindle_law: tuple[tuple[float, float, float], ...]  # (t_k s, θ_k rad, n_k rpm): θ = θ_k + 2πn_k(t − t_k)/60
    cutting_intervals: tuple[tuple[float, float], ...]  # [t0, t1) s; t1 = the first sample that does not cut
    feed_mm_s: tuple[tuple[float, float], ...]  # (t_k s, v_f mm/s): programmed feed while cutting, held from t_k
    tool_spin: str  # tangent or fixed
    feed_heading: tuple[tuple[float, float], ...]  # (t s, ψ rad): piecewise linear, held at the ends; () = ψ ≡ 0
    toolpath: str  # the tool path's source
    samples: int  # waypoints
    chunk_waypoints: int  # waypoints per chunk
    trajectory_chunks: int  # messages on /millbot/trajectory and on /millbot/tool_path
    max_condition_number: float

    def to_mapping(self) -> dict[str, Any]:
        """The plain mapping (keys sorted as yaml.safe_dump sorts them, tuples as lists)."""
        return {name: _plain(getattr(self, name)) for name in sorted(_FIELDS)}

    def to_yaml(self) -> str:
        """The /millbot/plan_info message text."""
        return yaml.safe_dump(self.to_mapping())

    @classmethod
    def from_mapping(cls, mapping: Any) -> PlanInfo:
        """Validated from a decoded message: every key present, no other, each of its type and shape (ValueError)."""
        if not isinstance(mapping, Mapping):
            raise ValueError(f"{_TOPIC} must be a mapping, got {type(mapping).__name__}")
        missing = [name for name in _FIELDS if name not in mapping]
        if missing:
            raise ValueError(f"{_TOPIC} has no {', '.join(map(repr, missing))}")
        unknown = [key for key in mapping if key not in _FIELDS]
        if unknown:
            raise ValueError(f"{_TOPIC} has unknown key(s) {', '.join(map(repr, unknown))}")
        return cls(**{name: _decode(mapping[name], kind, repr(name)) for name, kind in _FIELDS.items()})

    @classmethod
    def from_yaml(cls, text: str) -> PlanInfo:
        """Validated from the message text (ValueError naming the key)."""
        try:
            mapping = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ValueError(f"{_TOPIC} is not valid YAML: {exc}") from exc
        return cls.from_mapping(mapping)


_FIELDS: dict[str, Any] = typing.get_type_hints(PlanInfo)  # field name → annotation, in field order


def _plain(value: Any) -> Any:
    return [_plain(item) for item in value] if isinstance(value, tuple) else value


_SCALARS = {str: "string", int: "integer", float: "number"}


def _describe(kind: Any) -> str:
    if kind in _SCALARS:
        return _SCALARS[kind]
    args = typing.get_args(kind)
    items = [args[0], ...] if args[-1] is Ellipsis else args
    return f"[{', '.join('…' if k is Ellipsis else _describe(k) for k in items)}]"


def _expected(kind: Any) -> str:
    name = _describe(kind)
    return name if kind not in _SCALARS else f"an {name}" if kind is int else f"a {name}"


def _decode(value: Any, kind: Any, where: str) -> Any:
    """``value`` as the annotation ``kind`` (str, int, float, tuple[T, ...] or tuple[T1, T2, ...]) or a ValueError."""
    if not isinstance(value, bool):  # a YAML true/false is neither a number nor a string
        if kind is float and isinstance(value, (int, float)):
            return float(value)
        if kind in (int, str) and isinstance(value, kind):
            return value
        if kind not in _SCALARS and isinstance(value, (list, tuple)):
            args = typing.get_args(kind)
            kinds = [args[0]] * len(value) if args[-1] is Ellipsis else list(args)
            if len(kinds) == len(value):
                return tuple(_decode(item, k, f"{where}[{i}]") for i, (item, k) in enumerate(zip(value, kinds)))
    raise ValueError(f"{_TOPIC}: {where} must be {_expected(kind)}, got {reprlib.repr(value)}")
