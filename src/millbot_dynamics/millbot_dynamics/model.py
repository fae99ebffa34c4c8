"""Rigid-body model of the milling robot on Pinocchio (seed 004 Eqs. 6–23, seed 000 Eqs. 3–20).

Sign convention (one for the whole project): the equations of motion are

    M(q) q̈ + C(q, q̇) q̇ + G(q) = τ + Q_cut,   Q_cut = generalized_force(q, W_cut),

where W_cut = [F_c; M_c] is the wrench the workpiece exerts on the tool (seed 000 Eq. 13). The seeds
write the same equation with Q = −Q_cut on the left (seed 004 Eq. 18, seed 000 Eq. 8).

``RobotModel`` follows Pinocchio's Model/Data split: the pin.Model is immutable after construction and
one pin.Data is reused as workspace by every call (a RobotModel is therefore not thread-safe).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from . import articulated
from .description import RobotDescription, load_description
from .transforms import dh_transform


class SingularConfigurationError(ValueError):
    """The tool Jacobian is (near) singular at this configuration."""


@dataclass(frozen=True)
class FrameIds:
    """Pinocchio frame indices of the frames the API uses."""

    tool: int
    jig: int
    links: tuple[int, ...]


def _se3(pose: np.ndarray) -> pin.SE3:
    return pin.SE3(np.ascontiguousarray(pose[:3, :3]), np.ascontiguousarray(pose[:3, 3]))


def _inertia(mass: float, com: np.ndarray, tensor: np.ndarray, frame_in_joint: np.ndarray) -> pin.Inertia:
    """Link inertia given in a frame attached to the joint frame by ``frame_in_joint`` (4×4)."""
    rotation, origin = frame_in_joint[:3, :3], frame_in_joint[:3, 3]
    return pin.Inertia(mass, origin + rotation @ com, rotation @ tensor @ rotation.T)


def build_pinocchio_model(description: RobotDescription) -> tuple[pin.Model, FrameIds]:
    """Pinocchio model of the DH chain (seed 004 Eq. 10) and, for 8 DOF, the platform chain (seed 000 Eq. 4)."""
    model = pin.Model()
    model.name = f"millbot_{description.configuration}"
    model.gravity.linear = description.gravity
    parent, placement = 0, np.eye(4)
    link_frames = []
    for i, (row, link) in enumerate(zip(description.dh, description.links), start=1):
        joint = model.addJoint(parent, pin.JointModelRZ(), _se3(placement), description.joint_names[i - 1])
        dh_link = dh_transform(0.0, row.d, row.a, row.alpha)  # frame i in the frame of joint i
        model.appendBodyToJoint(joint, _inertia(link.mass, link.com, link.inertia, dh_link), pin.SE3.Identity())
        link_frames.append(model.addFrame(pin.Frame(f"link_{i}", joint, 0, _se3(dh_link), pin.FrameType.BODY)))
        parent, placement = joint, dh_link
    tool = model.addFrame(
        pin.Frame("tool", parent, link_frames[-1], _se3(placement @ description.tool), pin.FrameType.OP_FRAME)
    )

    if description.has_platform:
        parent, placement = 0, description.platform_base
        joint_models = {0: pin.JointModelPX, 1: pin.JointModelPY, 2: pin.JointModelPZ}
        for k, link in enumerate(description.platform):
            placement = placement @ link.offset
            axis_index = int(np.argmax(link.axis))
            joint = model.addJoint(parent, joint_models[axis_index](), _se3(placement), description.joint_names[6 + k])
            model.appendBodyToJoint(
                joint,
                _inertia(link.inertia.mass, link.inertia.com, link.inertia.inertia, np.eye(4)),
                pin.SE3.Identity(),
            )
            link_frames.append(model.addFrame(pin.Frame(link.name, joint, 0, pin.SE3.Identity(), pin.FrameType.BODY)))
            parent, placement = joint, np.eye(4)
        jig = model.addFrame(pin.Frame("jig", parent, link_frames[-1], pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    else:
        jig = model.addFrame(pin.Frame("jig", 0, 0, _se3(description.jig), pin.FrameType.OP_FRAME))

    lower = [row.lower for row in description.dh] + [link.lower for link in description.platform]
    upper = [row.upper for row in description.dh] + [link.upper for link in description.platform]
    model.lowerPositionLimit = np.array(lower)
    model.upperPositionLimit = np.array(upper)
    return model, FrameIds(tool=tool, jig=jig, links=tuple(link_frames))


class RobotModel:
    """Kinematics and dynamics of the 6-DOF robot or the 8-DOF robot + platform, numpy in SI units."""

    def __init__(self, description: RobotDescription) -> None:
        self.description = description
        self.model, self.frames = build_pinocchio_model(description)
        self.data = self.model.createData()
        self.chain = articulated.ChainArrays.from_model(
            self.model, self.frames.tool, self.frames.jig
        )  # for the kernels

    @property
    def n_joints(self) -> int:
        """Number of joints n (6 or 8)."""
        return self.model.nv

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in q order ([θ1..θ6] or [θ1..θ6, y_b, x_d], seed 000 Eq. 1)."""
        return self.description.joint_names

    @property
    def home(self) -> np.ndarray:
        """Home configuration of the description (IK warm start at the default part)."""
        return self.description.home.copy()

    @property
    def lower_limits(self) -> np.ndarray:
        """Lower joint position limits (rad or m)."""
        return self.model.lowerPositionLimit.copy()

    @property
    def upper_limits(self) -> np.ndarray:
        """Upper joint position limits (rad or m)."""
        return self.model.upperPositionLimit.copy()

    def _q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n_joints,):
            raise ValueError(f"q must have shape ({self.n_joints},), got {q.shape}")
        return q

    def _placements(self, q: np.ndarray) -> None:
        pin.forwardKinematics(self.model, self.data, self._q(q))
        pin.updateFramePlacements(self.model, self.data)

    def tool_pose(self, q: np.ndarray) -> np.ndarray:
        """{}^0A_E(q) = {}^0A_1 … {}^5A_6 {}^6A_E, tool pose in the base frame (seed 004 Eq. 10)."""
        self._placements(q)
        return self.data.oMf[self.frames.tool].homogeneous.copy()

    def jig_pose(self, q: np.ndarray) -> np.ndarray:
        """{}^0A_d, jig (platform) frame in the base frame (seed 004 Eq. 11, seed 000 Table 1)."""
        self._placements(q)
        return self.data.oMf[self.frames.jig].homogeneous.copy()

    def tool_pose_in_jig(self, q: np.ndarray) -> np.ndarray:
        """{}^dA_E(q) = ({}^0A_d)^{-1} {}^0A_E, tool pose in the jig frame (seed 004 Eq. 13, seed 000 Eq. 5)."""
        self._placements(q)
        return (self.data.oMf[self.frames.jig].actInv(self.data.oMf[self.frames.tool])).homogeneous

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """6×n geometric Jacobian [J_TE; J_RE] of the tool point in the base frame (seed 004 Eq. 23)."""
        q = self._q(q)
        return pin.computeFrameJacobian(self.model, self.data, q, self.frames.tool, pin.LOCAL_WORLD_ALIGNED).copy()

    def relative_jacobian(self, q: np.ndarray, in_jig: bool = True) -> np.ndarray:
        """6×n Jacobian of the tool's motion relative to the workpiece (seed 000 Eqs. 14–17).

        Rows: linear velocity of the tool point relative to the coincident point of the jig body, then
        relative angular velocity; expressed in the jig frame (default) or in the base frame.
        """
        q = self._q(q)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        jig, tool = self.data.oMf[self.frames.jig], self.data.oMf[self.frames.tool]
        relative = self._relative_jacobian_from_data(tool.translation - jig.translation)
        return (jig.rotation.T @ relative.reshape(2, 3, -1)).reshape(6, -1) if in_jig else relative

    def relative_pose_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """({}^dC_E, {}^dr_E, relative Jacobian in the jig frame) in one pass (the IK kernels' test truth)."""
        q = self._q(q)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        jig, tool = self.data.oMf[self.frames.jig], self.data.oMf[self.frames.tool]
        rotation_t, lever = jig.rotation.T, tool.translation - jig.translation
        relative = self._relative_jacobian_from_data(lever)
        return rotation_t @ tool.rotation, rotation_t @ lever, (rotation_t @ relative.reshape(2, 3, -1)).reshape(6, -1)

    def _relative_jacobian_from_data(self, lever: np.ndarray) -> np.ndarray:
        """Relative Jacobian in the base frame from the computed joint Jacobians; lever = tool point − jig origin."""
        relative = pin.getFrameJacobian(self.model, self.data, self.frames.tool, pin.LOCAL_WORLD_ALIGNED)
        if self.description.has_platform:  # the jig moves: subtract the motion of its point under the tool
            jig_j = pin.getFrameJacobian(self.model, self.data, self.frames.jig, pin.LOCAL_WORLD_ALIGNED)
            relative = relative - jig_j
            relative[:3] += pin.skew(lever) @ jig_j[3:]
        return relative

    def relative_bias_acceleration(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """J̇_rel q̇ in the jig frame: relative tool acceleration at q̈ = 0 (q̈ = J⁺(p̈ − J̇q̇), seed 002 Eq. 16; test truth).

        Valid because the jig only translates (prismatic platform, ω_d ≡ 0), so no transport terms arise.
        """
        q = self._q(q)
        pin.forwardKinematics(self.model, self.data, q, np.asarray(qd, float), np.zeros(self.n_joints))
        pin.updateFramePlacements(self.model, self.data)
        frame = pin.LOCAL_WORLD_ALIGNED
        tool = pin.getFrameClassicalAcceleration(self.model, self.data, self.frames.tool, frame)
        jig = pin.getFrameClassicalAcceleration(self.model, self.data, self.frames.jig, frame)
        rotation_t = self.data.oMf[self.frames.jig].rotation.T
        return np.concatenate((rotation_t @ (tool.linear - jig.linear), rotation_t @ tool.angular))

    def condition_number(self, q: np.ndarray) -> float:
        """2-norm condition number of the relative Jacobian (linear rows in m, angular in rad); inf if singular."""
        singular_values = np.linalg.svd(self.relative_jacobian(q), compute_uv=False)
        return float(singular_values[0] / singular_values[-1]) if singular_values[-1] > 0 else float("inf")

    def manipulability(self, q: np.ndarray) -> float:
        """Yoshikawa manipulability sqrt(det(J Jᵀ)) of the relative Jacobian (0 at a singularity)."""
        jac = self.relative_jacobian(q)
        return float(np.sqrt(max(np.linalg.det(jac @ jac.T), 0.0)))

    def check_singularity(self, q: np.ndarray, max_condition: float) -> float:
        """Return the condition number, or raise SingularConfigurationError above ``max_condition``."""
        condition = self.condition_number(q)
        if condition > max_condition:
            raise SingularConfigurationError(
                f"near-singular configuration: condition number {condition:.3g} > {max_condition:.3g} at q = "
                f"{np.round(q, 6).tolist()}"
            )
        return condition

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) = Σ J_Tiᵀ m_i J_Ti + J_Riᵀ Θ_ci J_Ri (seed 004 Eq. 19), by Pinocchio's CRBA."""
        upper = pin.crba(self.model, self.data, self._q(q))
        return np.triu(upper) + np.triu(upper, 1).T

    def coriolis(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The vector C(q, q̇)q̇ of Coriolis and centrifugal forces (seed 004 Eq. 20, seed 000 Eq. 10)."""
        q = self._q(q)
        return pin.rnea(self.model, self.data, q, np.asarray(qd, float), np.zeros(self.n_joints)) - self.gravity(q)

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Christoffel-based C(q, q̇) such that Ṁ − 2C is skew-symmetric (seed 000 Eq. 10)."""
        return pin.computeCoriolisMatrix(self.model, self.data, self._q(q), np.asarray(qd, float)).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G(q) = ∂Π/∂q (seed 004 Eq. 21)."""
        return pin.computeGeneralizedGravity(self.model, self.data, self._q(q)).copy()

    def potential_energy(self, q: np.ndarray) -> float:
        """Π(q), gravity potential of all links (zero at base height)."""
        return float(pin.computePotentialEnergy(self.model, self.data, self._q(q)))

    def kinetic_energy(self, q: np.ndarray, qd: np.ndarray) -> float:
        """T = ½ q̇ᵀ M(q) q̇."""
        qd = np.asarray(qd, float)
        return float(0.5 * qd @ self.mass_matrix(q) @ qd)

    def generalized_force_of_tool_wrench(self, q: np.ndarray, wrench_tool: np.ndarray) -> np.ndarray:
        """Q_cut = J_relᵀ [R_E F; R_E M] of a wrench [F; M] given in the tool frame E (seed 000 Eq. 20), with the
        frame placements of this very q (one kinematics pass)."""
        jacobian = self.relative_jacobian(q, in_jig=False)  # base frame; places the frames at q
        rotation = self.data.oMf[self.frames.tool].rotation
        return jacobian.T @ np.concatenate((rotation @ wrench_tool[:3], rotation @ wrench_tool[3:]))

    def generalized_force(self, q: np.ndarray, wrench: np.ndarray) -> np.ndarray:
        """Q_cut = J_Eᵀ W_c + J_rᵀ W_r with W_r = −W_c (seed 000 Eqs. 13–20; seed 004 Eq. 23).

        ``wrench`` = [F; M] in the base frame, force acting at the tool point, moment about it, exerted by the
        workpiece on the tool. On the 8-DOF system the opposite wrench acts on the platform at the same point.
        """
        wrench = np.asarray(wrench, dtype=float)
        if wrench.shape != (6,):
            raise ValueError(f"wrench must have shape (6,), got {wrench.shape}")
        return self.relative_jacobian(q, in_jig=False).T @ wrench

    def inverse_dynamics(
        self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, wrench: np.ndarray | None = None
    ) -> np.ndarray:
        """τ = M q̈ + C q̇ + G − Q_cut (seed 004 Eq. 18 solved for U), by the compiled RNEA (articulated; Pinocchio's
        ``rnea`` is its test truth)."""
        q = self._q(q)
        tau = articulated.inverse_dynamics(self.chain, q, np.asarray(qd, float), np.asarray(qdd, float))
        return tau if wrench is None else tau - self.generalized_force(q, wrench)

    def forward_dynamics(
        self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, wrench: np.ndarray | None = None
    ) -> np.ndarray:
        """q̈ = M⁻¹(τ + Q_cut − C q̇ − G) (seed 004 Eq. 18), by Pinocchio's ABA."""
        q = self._q(q)
        load = np.asarray(tau, float) if wrench is None else np.asarray(tau, float) + self.generalized_force(q, wrench)
        return pin.aba(self.model, self.data, q, np.asarray(qd, float), load).copy()


def load_robot(path_or_name: str = "robot6") -> RobotModel:
    """Load ``robot6``, ``robot8``, a description YAML, or ``file.yaml:configuration`` as a RobotModel."""
    return RobotModel(load_description(path_or_name))
