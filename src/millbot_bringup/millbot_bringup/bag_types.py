"""Bag types (no rclpy): the layout of a millbot bag, its custom-metadata keys, the errors of reading one, and
a recorded run as numpy arrays (``Run``).

Bag layout: a directory with ``<name>.mcap`` (one unsplit file, rosbags' MCAP storage, rosbag2 version
9) and ``metadata.yaml``. Custom metadata (``custom_data`` in metadata.yaml and in the MCAP metadata
record) holds ``millbot.complete`` ("true" only if the plant reported ``finished`` before the close),
``millbot.stop_reason``, ``millbot.scenario``, ``millbot.run_info`` and ``millbot.format``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from millbot_common.messages import CONTROLLER_STATE_ROWS, TOPIC_BY_NAME

FORMAT = "1"
COMPLETE_KEY = "millbot.complete"
STOP_REASON_KEY = "millbot.stop_reason"
SCENARIO_KEY = "millbot.scenario"
RUN_INFO_KEY = "millbot.run_info"
FORMAT_KEY = "millbot.format"


class BagError(ValueError):
    """A bag cannot be written or read as a millbot run; the message names the bag and the problem."""


class NotAMillbotBagError(BagError):
    """The bag lacks the topics every millbot run has (/millbot/run_info, /joint_states)."""


class TruncatedBagError(BagError):
    """The bag was not closed (recorder killed): no metadata.yaml or no MCAP summary/footer."""


class DamagedBagError(BagError):
    """A closed bag's file is damaged: a chunk does not decompress, or its records fail the chunk's CRC."""


class WindowOrderError(BagError):
    """A bag's per-step messages are logged too far out of stamp order to be read window by window."""


@dataclass(frozen=True, eq=False)
class JointSeries:
    """A sensor_msgs/JointState stream: stamps t (N,) [s] and position/velocity/effort (N, n)."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    joint_names: tuple[str, ...]
    frame_ids: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class Series:
    """A stamped numeric stream: t (N,) [s] and values (N, m)."""

    t: np.ndarray
    values: np.ndarray


@dataclass(frozen=True, eq=False)
class ControllerState:
    """/millbot/controller_state: t (K,) and the 9 × n block per message (rows of ``CONTROLLER_STATE_ROWS``)."""

    t: np.ndarray
    block: np.ndarray

    def row(self, name: str) -> np.ndarray:
        """One row of the block over time, (K, n): e, e_dot, u, tau_d, mu_NB … mu_PB."""
        return self.block[:, CONTROLLER_STATE_ROWS.index(name), :]

    @property
    def memberships(self) -> np.ndarray:
        """Output-term activations μ_NB, μ_NS, μ_Z, μ_PS, μ_PB, (K, 5, n) (seed 000 Eqs. 36–40, Fig. 17)."""
        return self.block[:, 4:, :]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """The planned trajectory: time from start (P,) [s], q, q̇, q̈ (P, n) (seed 002 Fig. 4)."""

    joint_names: tuple[str, ...]
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


@dataclass(frozen=True, eq=False)
class ToolPathSeries:
    """Planned tool poses in the jig frame: stamps (P,) [s], positions (P, 3) [m], quaternions x y z w (P, 4)."""

    frame_id: str
    t: np.ndarray
    positions: np.ndarray
    quaternions: np.ndarray


@dataclass(frozen=True, eq=False)
class TransformSeries:
    """/tf or /tf_static: stamps t (K,) [s], transforms parent → child (m,), translations (K, m, 3) [m] and
    quaternions x y z w (K, m, 4)."""

    t: np.ndarray
    parents: tuple[str, ...]
    children: tuple[str, ...]
    translations: np.ndarray
    quaternions: np.ndarray


def control_law(command_frames: Iterable[str], run_info: Mapping[str, Any]) -> str:
    """The law of a run: its commands' frame_ids, else run_info's ``controller.law``, else ''."""
    laws = sorted(set(command_frames) - {""})
    if laws:
        return "+".join(laws)
    controller = run_info.get("controller")
    return str(controller.get("law", "")) if isinstance(controller, Mapping) else ""


@dataclass(frozen=True, eq=False)
class Run:
    """One recorded millbot run as numpy arrays (SI units, simulation time in seconds)."""

    bag: Path
    joint_states: JointSeries
    command: JointSeries
    controller_state: ControllerState
    cutting_wrench: Series
    generalized_force: Series
    clock: np.ndarray
    trajectory: Trajectory | None
    tool_path: ToolPathSeries | None
    plan_info: dict[str, Any]
    run_info: dict[str, Any]
    plant_status: tuple[dict[str, Any], ...]
    robot_description: str
    metadata: dict[str, str]
    message_counts: dict[str, int]
    missing: tuple[str, ...] = field(default=())
    scene: bytes | None = None  # /millbot/scene as published (a visualization_msgs/MarkerArray)
    tool_error: Series | None = None  # /millbot/tool_error: p − p_d in the jig frame [m] (K, 3)
    tf: TransformSeries | None = None
    tf_static: TransformSeries | None = None

    @property
    def name(self) -> str:
        """The bag directory's name."""
        return self.bag.name

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in q order."""
        return self.joint_states.joint_names

    @property
    def t(self) -> np.ndarray:
        """Stamps t_k of /joint_states [s]."""
        return self.joint_states.t

    @property
    def q(self) -> np.ndarray:
        """Measured q_k (N, n) [rad, m]."""
        return self.joint_states.position

    @property
    def qd(self) -> np.ndarray:
        """Measured q̇_k (N, n)."""
        return self.joint_states.velocity

    @property
    def applied_effort(self) -> np.ndarray:
        """τ applied over the period before t_k (N, n) [N·m, N] (zeros at k = 0)."""
        return self.joint_states.effort

    @property
    def law(self) -> str:
        """Control law: the commands' frame_id, else run_info's ``controller.law``, else ''."""
        return control_law(self.command.frame_ids, self.run_info)

    @property
    def empty_topics(self) -> tuple[str, ...]:
        """Topics of the topic table without a single message in the bag."""
        return tuple(topic for topic in TOPIC_BY_NAME if not self.message_counts.get(topic))

    @property
    def complete(self) -> bool:
        """The bag was closed and marked complete (the plant reported ``finished``)."""
        return not self.missing and self.metadata.get(COMPLETE_KEY) == "true"
