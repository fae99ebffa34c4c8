"""The robot's frames as a transform tree (/tf, /tf_static), by forward kinematics of q (seed 004 Eq. 10).

Frame names are the URDF's (urdf.py): ``base_link``, one body ``body_j`` per joint j, fixed frames ``link_i``
(the DH frames), ``tool``, ``jig`` (and ``carriage_b``, ``table_d`` on the platform). A moving transform is
parent body → ``body_j`` = the joint's placement · its motion ({}^{j-1}M_j(q_j), Pinocchio's ``liMi``), what a
robot_state_publisher computes from the URDF; a static one is body → fixed frame (the frame's placement).
Composing them from ``base_link`` gives Pinocchio's frame placements ``oMf``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .model import RobotModel

BASE_FRAME = "base_link"


def body_name(joint: int) -> str:
    """URDF link name of the body moved by Pinocchio joint ``joint`` (0: the base)."""
    return BASE_FRAME if joint == 0 else f"body_{joint}"


@dataclass(frozen=True)
class Transforms:
    """Transforms parent → child: frame names (m,), translations (m, 3) [m], quaternions x y z w (m, 4)."""

    parents: tuple[str, ...]
    children: tuple[str, ...]
    translations: np.ndarray
    quaternions: np.ndarray


def _transforms(parents: list[str], children: list[str], placements: list[pin.SE3]) -> Transforms:
    return Transforms(
        tuple(parents),
        tuple(children),
        np.array([m.translation for m in placements]).reshape(-1, 3),
        np.array([pin.Quaternion(m.rotation).coeffs() for m in placements]).reshape(-1, 4),
    )


class FrameTree:
    """The static and moving transforms of a robot; one Pinocchio Data of its own (Model/Data split)."""

    def __init__(self, robot: RobotModel) -> None:
        self.model = robot.model
        self.data = self.model.createData()
        self.tool_frame, self.jig_frame = robot.frames.tool, robot.frames.jig
        joints = range(1, self.model.njoints)
        self.moving_parents = tuple(body_name(self.model.parents[j]) for j in joints)
        self.moving_children = tuple(body_name(j) for j in joints)
        fixed = [
            frame
            for frame in self.model.frames
            if frame.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME)
            and frame.name not in self.moving_children + (BASE_FRAME,)
        ]
        self.static = _transforms(
            [body_name(frame.parentJoint) for frame in fixed],
            [frame.name for frame in fixed],
            [frame.placement for frame in fixed],
        )

    @property
    def frame_names(self) -> tuple[str, ...]:
        """Every frame of the tree: the base, the bodies, the fixed frames."""
        return (BASE_FRAME, *self.moving_children, *self.static.children)

    def tool_position_error(self, q: np.ndarray, q_desired: np.ndarray) -> np.ndarray:
        """p(q) − p(q_d): tool position error in the jig frame [m] ({}^dA_E of seed 004 Eq. 13, seed 000 Fig. 12)."""
        positions = []
        for configuration in (q, q_desired):
            pin.framesForwardKinematics(self.model, self.data, np.asarray(configuration, float))
            positions.append(self.data.oMf[self.jig_frame].actInv(self.data.oMf[self.tool_frame]).translation.copy())
        return positions[0] - positions[1]

    def moving(self, q: np.ndarray) -> Transforms:
        """Parent body → body_j for every joint at configuration q ({}^{j-1}M_j(q), seed 004 Eq. 10)."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, float))
        return _transforms(
            list(self.moving_parents),
            list(self.moving_children),
            [self.data.liMi[j] for j in range(1, len(self.data.liMi))],
        )
