"""Batched kinematics of N configurations at once in numpy: relative tool pose, Jacobian and J̇q̇ in the jig frame.

The same quantities as ``RobotModel.relative_pose_and_jacobian`` and ``RobotModel.relative_bias_acceleration``
(Pinocchio, one configuration per call), vectorized over configurations for the planner's inverse kinematics:

- pose: {}^dA_E = ({}^0A_d)^{-1} {}^0A_1 … {}^5A_6 {}^6A_E with standard DH rows
  {}^{i-1}A_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i) (seed 004 Eqs. 6, 10–13; seed 000 Eq. 5);
- geometric Jacobian of the tool's motion relative to the jig (seed 004 Eq. 23, seed 000 Eqs. 14–17):
  arm column i = [z_i × (p − p_i); z_i], platform column j = [−a_j; 0];
- bias acceleration J̇q̇ (seed 002 Eq. 16): classical acceleration of the tool point and angular
  acceleration at q̈ = 0, J̇ column i = [ż_i × (p − p_i) + z_i × (ṗ − ṗ_i); ż_i] with ż_i = ω_{i−1} × z_i.

The platform of the 8-DOF system only translates (prismatic joints), so the jig frame keeps a constant
orientation: everything is computed directly in jig-frame coordinates, and neither the platform
Jacobian columns nor their derivatives depend on q (no transport terms).

Model/Data split: ``ChainGeometry`` is the immutable model (built once per robot, ``robot_geometry``
caches it); ``RelativeKinematics`` holds the per-batch results. Vectors are stored component-first
(shape (3, …, N)) so that every operation runs over contiguous rows of N numbers.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from .description import RobotDescription
from .model import RobotModel
from .transforms import cross

ARM_JOINTS = 6


@dataclass(frozen=True)
class ChainGeometry:
    """Constant geometry of the chain seen from the jig frame: DH rows, tool frame, arm base, platform axes."""

    d: np.ndarray  # (6,) DH offsets d_i (m)
    a: np.ndarray  # (6,) DH lengths a_i (m)
    cos_alpha: np.ndarray  # (6,) cos α_i
    sin_alpha: np.ndarray  # (6,) sin α_i
    tool_rotation: np.ndarray  # (3, 3) {}^6C_E
    tool_offset: np.ndarray  # (3,) {}^6r_E (m)
    base_rotation: np.ndarray  # (3, 3) {}^dC_0 (constant: the jig only translates)
    base_origin: np.ndarray  # (3,) {}^dr_0 at zero platform displacement (m)
    platform_axes: np.ndarray  # (3, P) platform joint axes in the jig frame (P = 0 or 2)

    @property
    def n_joints(self) -> int:
        """Number of joints n = 6 + P."""
        return ARM_JOINTS + self.platform_axes.shape[1]


def chain_geometry(description: RobotDescription) -> ChainGeometry:
    """The constant chain geometry of a description (the Pinocchio model of model.py, seed 004 Eq. 10, seed 000 Eq.
    4)."""
    if (
        description.has_platform
    ):  # {}^0A_d(q) = 0A_0' · Π_j (offset_j · Trans(axis_j q_j)): rotation constant, origin affine in q
        rotation, origin = description.platform_base[:3, :3], description.platform_base[:3, 3]
        world_axes = []
        for link in description.platform:
            origin = origin + rotation @ link.offset[:3, 3]
            rotation = rotation @ link.offset[:3, :3]
            world_axes.append(rotation @ link.axis)
        axes = np.array(world_axes).T
    else:
        rotation, origin, axes = description.jig[:3, :3], description.jig[:3, 3], np.zeros((3, 0))
    base_rotation = rotation.T
    return ChainGeometry(
        d=np.array([row.d for row in description.dh]),
        a=np.array([row.a for row in description.dh]),
        cos_alpha=np.cos([row.alpha for row in description.dh]),
        sin_alpha=np.sin([row.alpha for row in description.dh]),
        tool_rotation=description.tool[:3, :3].copy(),
        tool_offset=description.tool[:3, 3].copy(),
        base_rotation=base_rotation,
        base_origin=-base_rotation @ origin,
        platform_axes=base_rotation @ axes,
    )


_GEOMETRIES: weakref.WeakKeyDictionary[RobotModel, ChainGeometry] = weakref.WeakKeyDictionary()


def robot_geometry(robot: RobotModel) -> ChainGeometry:
    """``chain_geometry`` of a robot's description, built once per RobotModel (its description is immutable)."""
    geometry = _GEOMETRIES.get(robot)
    if geometry is None:
        geometry = _GEOMETRIES[robot] = chain_geometry(robot.description)
    return geometry


@dataclass(frozen=True)
class RelativeKinematics:
    """Tool pose and relative Jacobian of N configurations in the jig frame, with the arm columns J̇q̇ needs."""

    rotation: np.ndarray  # (N, 3, 3) {}^dC_E
    position: np.ndarray  # (N, 3) {}^dr_E (m)
    jacobian: np.ndarray  # (N, 6, n) relative geometric Jacobian [linear; angular], jig frame
    axes: np.ndarray  # (3, 6, N) arm joint axes z_i (the angular arm columns)
    levers: np.ndarray  # (3, 6, N) z_i × (p − p_i) (the linear arm columns)

    def subset(self, rows: np.ndarray) -> RelativeKinematics:
        """The kinematics of the configurations ``rows`` (an index or boolean array) only."""
        return RelativeKinematics(
            self.rotation[rows], self.position[rows], self.jacobian[rows], self.axes[..., rows], self.levers[..., rows]
        )

    def bias_acceleration(self, qd: np.ndarray) -> np.ndarray:
        """(N, 6) J̇q̇ in the jig frame: relative tool acceleration at q̈ = 0 [linear; angular] (seed 002 Eq. 16).

        With w_i = z_i q̇_i, u_i = (z_i × (p − p_i)) q̇_i and ω_{i−1} = Σ_{k<i} w_k, the derivatives of the
        columns, ż_i = ω_{i−1} × z_i and d/dt (p − p_i) = ω_{i−1} × (p − p_i) + Σ_{k≥i} u_k, give (with the
        Jacobi identity) J̇q̇ = Σ_i [ω_{i−1} × u_i + w_i × Σ_{k≥i} u_k;  ω_{i−1} × w_i].
        """
        rates = np.ascontiguousarray(np.asarray(qd, float).T[:ARM_JOINTS])
        spin, sweep = self.axes * rates, self.levers * rates  # w_i, u_i
        before, beyond = np.empty_like(spin), np.empty_like(sweep)  # ω_i = ω_{i−1} + w_i (then − w_i), Σ_{k≥i} u_k
        before[:, 0], beyond[:, -1] = spin[:, 0], sweep[:, -1]
        for i in range(1, ARM_JOINTS):  # the running sums of np.cumsum, joint by joint
            before[:, i] = before[:, i - 1] + spin[:, i]
            beyond[:, -1 - i] = beyond[:, -i] + sweep[:, -1 - i]
        before -= spin
        linear = (cross(before, sweep) + cross(spin, beyond)).sum(axis=1)
        return np.concatenate((linear, cross(before, spin).sum(axis=1))).T


def relative_kinematics(geometry: ChainGeometry, q: np.ndarray) -> RelativeKinematics:
    """Relative tool pose {}^dA_E(q) and Jacobian of N configurations q (N, n) (seed 004 Eqs. 6, 10–13, 23)."""
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[1] != geometry.n_joints:
        raise ValueError(f"q must have shape (N, {geometry.n_joints}), got {q.shape}")
    count = q.shape[0]
    base = geometry.base_origin[:, None] - geometry.platform_axes @ q[:, ARM_JOINTS:].T  # the jig moved by +Σ a_j q_j
    x, y, z = (np.repeat(geometry.base_rotation[:, c, None], count, axis=1) for c in range(3))
    position = np.broadcast_to(base, (3, count))
    axes, origins = np.empty((3, ARM_JOINTS, count)), np.empty((3, ARM_JOINTS, count))
    angles = np.ascontiguousarray(q[:, :ARM_JOINTS].T)
    cos_q, sin_q = np.cos(angles), np.sin(angles)
    for i in range(ARM_JOINTS):  # frame i = frame i−1 · Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)
        axes[:, i], origins[:, i] = z, position
        u = cos_q[i] * x + sin_q[i] * y
        v = cos_q[i] * y - sin_q[i] * x
        position = position + geometry.a[i] * u + geometry.d[i] * z
        x, y, z = (
            u,
            geometry.cos_alpha[i] * v + geometry.sin_alpha[i] * z,
            geometry.cos_alpha[i] * z - geometry.sin_alpha[i] * v,
        )
    frame = np.stack((x, y, z), axis=1)  # (3, 3, N) {}^dC_6
    tool_point = position + np.einsum("icn,c->in", frame, geometry.tool_offset)
    rotation = np.empty((count, 3, 3))
    for i, j in np.ndindex(3, 3):  # Σ_c frame[i, c] C_E[c, j], summed in order
        rotation[:, i, j] = (
            frame[i, 0] * geometry.tool_rotation[0, j]
            + frame[i, 1] * geometry.tool_rotation[1, j]
            + frame[i, 2] * geometry.tool_rotation[2, j]
        )
    levers = cross(axes, tool_point[:, None] - origins)
    jacobian = np.empty((count, 6, geometry.n_joints))
    jacobian[:, :3, :ARM_JOINTS] = levers.transpose(2, 0, 1)
    jacobian[:, 3:, :ARM_JOINTS] = axes.transpose(2, 0, 1)
    jacobian[:, :3, ARM_JOINTS:] = -geometry.platform_axes  # the jig moves under the tool: −a_j
    jacobian[:, 3:, ARM_JOINTS:] = 0.0
    return RelativeKinematics(rotation, np.ascontiguousarray(tool_point.T), jacobian, axes, levers)
