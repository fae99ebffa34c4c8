"""Compiled dynamics of the robot's kinematic tree (numba): Featherstone's articulated-body algorithm,
q̈ = M⁻¹(τ + Q_cut − C q̇ − G) (seed 004 Eq. 18, seed 000 Eq. 8), the cutting load Q_cut = J_relᵀ W (seed 000
Eq. 20), and the plant's control period (RK4 substeps under both) as one call.

Model/Data split: ``ChainArrays`` is the immutable model, read once from the Pinocchio model; the kernels allocate
their workspace inside the compiled code (no Python objects per call).

Why not ``pin.aba``: Pinocchio stays the model (``ChainArrays.from_model`` reads its joint placements and link
inertias) and the truth the tests compare with, but one RK4 step made of four ``pin.aba`` calls and the numpy
stage arithmetic between them costs about 36-60 µs from Python on the 8-DOF model here, while this kernel does
the whole step in 12-14 µs (measured 2026-12-20; one ``pin.aba`` call 4.1 µs). It is the same algorithm
(Featherstone 2008, Table 7.1; Pinocchio's ``aba``) in another order of floating-point operations: q̈ agrees with
``pin.aba`` within 1e-14 of its largest component (test_dynamics_articulated.py).

Conventions are Pinocchio's: spatial motion [v; ω] and force [f; n] in the joint frame, linear part first;
joint i's placement in its parent is (R_i, p_i) = jointPlacements[i] · (joint motion); the base accelerates at
−g (gravity as a fictitious base acceleration). Every joint has one degree of freedom along one coordinate axis
of its frame: a revolute joint about z (the DH joints) or a prismatic joint along x, y or z (the platform).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba
import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from .model import RobotModel

_MOTION_INDEX = {"JointModelRZ": 5, "JointModelPX": 0, "JointModelPY": 1, "JointModelPZ": 2}  # S_i = e_k in [v; ω]
_REVOLUTE_Z = 5
_PLACEMENT, _INERTIA = slice(0, 12), slice(12, 48)  # a body row: R (9, row-major), p (3), spatial inertia (36)


@dataclass(frozen=True, eq=False)
class ChainArrays:
    """The pin.Model as flat arrays for the kernel: per joint (parent, motion index), per body [R, p, I_6×6], g."""

    joints: np.ndarray  # (n, 2) int64: parent joint index (−1: the base), k of S_i = e_k
    bodies: np.ndarray  # (n, 48): placement rotation (row-major), translation, spatial inertia in the joint frame
    gravity: np.ndarray  # (3,) m/s² in the base frame
    frame_joints: np.ndarray  # (2,) int64: the joints the tool and the jig frame hang on (−1: the base)
    tool_placement: np.ndarray  # (12,): the tool frame in its joint, R (row-major) and p

    @classmethod
    def from_model(cls, model: pin.Model, tool_frame: int, jig_frame: int) -> ChainArrays:
        """From a Pinocchio model of one-DOF joints (RZ, PX, PY, PZ) with q and q̇ in joint order, and the
        model's tool and jig frame indices."""
        n = model.njoints - 1
        kinds = [model.joints[i].shortname() for i in range(1, n + 1)]
        unknown = sorted(set(kinds) - set(_MOTION_INDEX))
        if unknown or model.nq != n or model.nv != n:
            raise ValueError(f"articulated: supports one-DOF joints {sorted(_MOTION_INDEX)} only, got {kinds}")
        joints = np.array([[model.parents[i] - 1, _MOTION_INDEX[kinds[i - 1]]] for i in range(1, n + 1)], np.int64)
        bodies = np.zeros((n, 48))
        for i in range(1, n + 1):
            placement = model.jointPlacements[i]
            bodies[i - 1, _PLACEMENT] = np.r_[placement.rotation.ravel(), placement.translation]
            bodies[i - 1, _INERTIA] = model.inertias[i].matrix().ravel()
        tool, jig = model.frames[tool_frame], model.frames[jig_frame]
        frame_joints = np.array([tool.parentJoint - 1, jig.parentJoint - 1], np.int64)
        tool_placement = np.r_[tool.placement.rotation.ravel(), tool.placement.translation]
        return cls(joints, bodies, np.array(model.gravity.linear, float), frame_joints, tool_placement)

    @classmethod
    def of_robot(cls, robot: RobotModel) -> ChainArrays:
        """The arrays of a RobotModel's Pinocchio model with its tool and jig frames (read once, by the RobotModel)."""
        return robot.chain


@numba.njit(cache=True, nogil=True)
def _placements(joints, bodies, q, rotation, origin):  # pragma: no cover - compiled
    """(R_i, p_i) of every joint i in its parent: the placement times Rz(q_i) (revolute) or + e_k q_i (prismatic)."""
    for i in range(q.shape[0]):
        k = joints[i, 1]
        for r in range(3):
            origin[i, r] = bodies[i, 9 + r]
        if k == _REVOLUTE_Z:
            c, s = np.cos(q[i]), np.sin(q[i])
            for r in range(3):
                x, y = bodies[i, 3 * r], bodies[i, 3 * r + 1]
                rotation[i, r, 0] = x * c + y * s
                rotation[i, r, 1] = y * c - x * s
                rotation[i, r, 2] = bodies[i, 3 * r + 2]
        else:
            for r in range(3):
                for col in range(3):
                    rotation[i, r, col] = bodies[i, 3 * r + col]
                origin[i, r] += bodies[i, 3 * r + k] * q[i]


@numba.njit(cache=True, nogil=True)
def _to_child(rotation, origin, i, v0, v1, v2, w0, w1, w2):  # pragma: no cover - compiled
    """A motion [v; ω] of joint i's parent frame in joint i's frame: [Rᵀ(v − p × ω); Rᵀ ω]."""
    p0, p1, p2 = origin[i, 0], origin[i, 1], origin[i, 2]
    d0 = v0 - (p1 * w2 - p2 * w1)
    d1 = v1 - (p2 * w0 - p0 * w2)
    d2 = v2 - (p0 * w1 - p1 * w0)
    return (
        rotation[i, 0, 0] * d0 + rotation[i, 1, 0] * d1 + rotation[i, 2, 0] * d2,
        rotation[i, 0, 1] * d0 + rotation[i, 1, 1] * d1 + rotation[i, 2, 1] * d2,
        rotation[i, 0, 2] * d0 + rotation[i, 1, 2] * d1 + rotation[i, 2, 2] * d2,
        rotation[i, 0, 0] * w0 + rotation[i, 1, 0] * w1 + rotation[i, 2, 0] * w2,
        rotation[i, 0, 1] * w0 + rotation[i, 1, 1] * w1 + rotation[i, 2, 1] * w2,
        rotation[i, 0, 2] * w0 + rotation[i, 1, 2] * w1 + rotation[i, 2, 2] * w2,
    )


@numba.njit(cache=True, nogil=True)
def _aba(  # pragma: no cover - compiled
    joints, bodies, gravity, q, qd, tau, rotation, origin, inertia, bias, velocity, coupling, qdd
):
    """qdd = ABA(q, q̇, τ); the other arrays are workspace (articulated inertias and bias forces per joint)."""
    n = q.shape[0]
    momentum = np.empty(6)
    _placements(joints, bodies, q, rotation, origin)
    for i in range(n):  # pass 1: velocities, velocity-product accelerations c_i, bias forces v ×* I v
        k, parent = joints[i, 1], joints[i, 0]
        if parent >= 0:  # v_i = X_i v_λ
            v = velocity[parent]
            moved = _to_child(rotation, origin, i, v[0], v[1], v[2], v[3], v[4], v[5])
            for r in range(6):
                velocity[i, r] = moved[r]
        else:
            velocity[i, :] = 0.0
        velocity[i, k] += qd[i]
        l0, l1, l2 = velocity[i, 0], velocity[i, 1], velocity[i, 2]
        w0, w1, w2 = velocity[i, 3], velocity[i, 4], velocity[i, 5]
        z = qd[i]
        coupling[i, :] = 0.0  # c_i = v_i × (e_k q̇_i)
        if k == _REVOLUTE_Z:
            coupling[i, 0], coupling[i, 1], coupling[i, 3], coupling[i, 4] = l1 * z, -l0 * z, w1 * z, -w0 * z
        elif k == 0:
            coupling[i, 1], coupling[i, 2] = w2 * z, -w1 * z
        elif k == 1:
            coupling[i, 0], coupling[i, 2] = -w2 * z, w0 * z
        else:
            coupling[i, 0], coupling[i, 1] = w1 * z, -w0 * z
        for r in range(6):
            total = 0.0
            for col in range(6):
                value = bodies[i, 12 + 6 * r + col]
                inertia[i, r, col] = value
                total += value * velocity[i, col]
            momentum[r] = total
        bias[i, 0] = w1 * momentum[2] - w2 * momentum[1]
        bias[i, 1] = w2 * momentum[0] - w0 * momentum[2]
        bias[i, 2] = w0 * momentum[1] - w1 * momentum[0]
        bias[i, 3] = w1 * momentum[5] - w2 * momentum[4] + l1 * momentum[2] - l2 * momentum[1]
        bias[i, 4] = w2 * momentum[3] - w0 * momentum[5] + l2 * momentum[0] - l0 * momentum[2]
        bias[i, 5] = w0 * momentum[4] - w1 * momentum[3] + l0 * momentum[1] - l1 * momentum[0]

    projected = np.empty((6, 6))
    force = np.empty(6)
    blocks = np.empty((3, 3, 3))  # R A Rᵀ, R B Rᵀ, R C Rᵀ of the projected inertia [[A, B], [Bᵀ, C]]
    half = np.empty((3, 3))
    lever = np.empty((2, 3, 3))  # p× (R A Rᵀ), p× (R B Rᵀ)
    for i in range(n - 1, -1, -1):  # pass 2: articulated inertias I^A and bias forces p^A, tip to base
        k, parent = joints[i, 1], joints[i, 0]
        stiffness = inertia[i, k, k]  # D_i = S_iᵀ I^A_i S_i
        qdd[i] = tau[i] - bias[i, k]  # u_i = τ_i − S_iᵀ p^A_i (pass 3 turns it into q̈_i)
        if parent < 0:
            continue
        for r in range(6):
            ratio = inertia[i, r, k] / stiffness
            for col in range(6):
                projected[r, col] = inertia[i, r, col] - ratio * inertia[i, k, col]  # I^a = I^A − U Uᵀ / D
        for r in range(6):
            total = bias[i, r] + inertia[i, r, k] * (qdd[i] / stiffness)
            for col in range(6):
                total += projected[r, col] * coupling[i, col]
            force[r] = total  # p^a = p^A + I^a c + U u / D
        for b in range(3):  # λ's frame: X*ᵀ I^a X with X = [[Rᵀ, −Rᵀ p×], [0, Rᵀ]], block by block
            row0, col0 = (0, 0) if b == 0 else ((0, 3) if b == 1 else (3, 3))
            for r in range(3):
                for col in range(3):
                    total = 0.0
                    for m in range(3):
                        total += projected[row0 + r, col0 + m] * rotation[i, col, m]
                    half[r, col] = total
            for r in range(3):
                for col in range(3):
                    total = 0.0
                    for m in range(3):
                        total += rotation[i, r, m] * half[m, col]
                    blocks[b, r, col] = total
        p0, p1, p2 = origin[i, 0], origin[i, 1], origin[i, 2]
        for b in range(2):
            for col in range(3):
                lever[b, 0, col] = p1 * blocks[b, 2, col] - p2 * blocks[b, 1, col]
                lever[b, 1, col] = p2 * blocks[b, 0, col] - p0 * blocks[b, 2, col]
                lever[b, 2, col] = p0 * blocks[b, 1, col] - p1 * blocks[b, 0, col]
        for r in range(3):  # [[A', B' − A' p×], [p× A' + B'ᵀ, C' + p× B' − B'ᵀ p× − p× A' p×]]
            f0, f1, f2 = lever[0, r, 0], lever[0, r, 1], lever[0, r, 2]
            lever_lever = (f1 * p2 - f2 * p1, f2 * p0 - f0 * p2, f0 * p1 - f1 * p0)
            for col in range(3):
                inertia[parent, r, col] += blocks[0, r, col]
                cross = lever[0, r, col] + blocks[1, col, r]
                inertia[parent, 3 + r, col] += cross
                inertia[parent, col, 3 + r] += cross
                inertia[parent, 3 + r, 3 + col] += (
                    blocks[2, r, col] + lever[1, r, col] + lever[1, col, r] - lever_lever[col]
                )
        f0 = rotation[i, 0, 0] * force[0] + rotation[i, 0, 1] * force[1] + rotation[i, 0, 2] * force[2]
        f1 = rotation[i, 1, 0] * force[0] + rotation[i, 1, 1] * force[1] + rotation[i, 1, 2] * force[2]
        f2 = rotation[i, 2, 0] * force[0] + rotation[i, 2, 1] * force[1] + rotation[i, 2, 2] * force[2]
        bias[parent, 0] += f0
        bias[parent, 1] += f1
        bias[parent, 2] += f2
        for r in range(3):
            bias[parent, 3 + r] += (
                rotation[i, r, 0] * force[3] + rotation[i, r, 1] * force[4] + rotation[i, r, 2] * force[5]
            )
        bias[parent, 3] += p1 * f2 - p2 * f1
        bias[parent, 4] += p2 * f0 - p0 * f2
        bias[parent, 5] += p0 * f1 - p1 * f0

    for i in range(n):  # pass 3: accelerations base to tip, a_i = X a_λ + c_i + e_k q̈_i (a_base = −g)
        k, parent = joints[i, 1], joints[i, 0]
        if parent >= 0:
            b0, b1, b2 = velocity[parent, 0], velocity[parent, 1], velocity[parent, 2]  # a_λ (pass 3 reuses it)
            w0, w1, w2 = velocity[parent, 3], velocity[parent, 4], velocity[parent, 5]
        else:
            b0, b1, b2 = -gravity[0], -gravity[1], -gravity[2]
            w0, w1, w2 = 0.0, 0.0, 0.0
        moved = _to_child(rotation, origin, i, b0, b1, b2, w0, w1, w2)
        for r in range(6):
            velocity[i, r] = moved[r] + coupling[i, r]
        total = qdd[i]
        for r in range(6):
            total -= inertia[i, r, k] * velocity[i, r]
        qdd[i] = total / inertia[i, k, k]
        velocity[i, k] += qdd[i]


@numba.njit(cache=True, nogil=True)
def _rnea(joints, bodies, gravity, q, qd, qdd, tau):  # pragma: no cover - compiled
    """tau = M(q) q̈ + C(q, q̇) q̇ + G(q) by the recursive Newton–Euler algorithm (Featherstone 2008, Table 5.1)."""
    n = q.shape[0]
    rotation, origin = np.empty((n, 3, 3)), np.empty((n, 3))
    velocity, acceleration, force = np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6))
    momentum = np.empty(6)
    _placements(joints, bodies, q, rotation, origin)
    for i in range(n):  # base to tip: v_i = X_i v_λ + e_k q̇_i, a_i = X_i a_λ + e_k q̈_i + v_i × e_k q̇_i (a_base = −g)
        k, parent = joints[i, 1], joints[i, 0]
        if parent >= 0:
            v, a = velocity[parent], acceleration[parent]
            moved = _to_child(rotation, origin, i, v[0], v[1], v[2], v[3], v[4], v[5])
            accelerated = _to_child(rotation, origin, i, a[0], a[1], a[2], a[3], a[4], a[5])
        else:
            moved = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            accelerated = _to_child(rotation, origin, i, -gravity[0], -gravity[1], -gravity[2], 0.0, 0.0, 0.0)
        for r in range(6):
            velocity[i, r], acceleration[i, r] = moved[r], accelerated[r]
        velocity[i, k] += qd[i]
        acceleration[i, k] += qdd[i]
        l0, l1, l2 = velocity[i, 0], velocity[i, 1], velocity[i, 2]
        w0, w1, w2 = velocity[i, 3], velocity[i, 4], velocity[i, 5]
        z = qd[i]
        if k == _REVOLUTE_Z:  # v_i × e_k q̇_i
            acceleration[i, 0] += l1 * z
            acceleration[i, 1] -= l0 * z
            acceleration[i, 3] += w1 * z
            acceleration[i, 4] -= w0 * z
        elif k == 0:
            acceleration[i, 1] += w2 * z
            acceleration[i, 2] -= w1 * z
        elif k == 1:
            acceleration[i, 0] -= w2 * z
            acceleration[i, 2] += w0 * z
        else:
            acceleration[i, 0] += w1 * z
            acceleration[i, 1] -= w0 * z
        for r in range(6):  # f_i = I a_i + v_i ×* I v_i
            total, inertial = 0.0, 0.0
            for col in range(6):
                value = bodies[i, 12 + 6 * r + col]
                total += value * velocity[i, col]
                inertial += value * acceleration[i, col]
            momentum[r] = total
            force[i, r] = inertial
        force[i, 0] += w1 * momentum[2] - w2 * momentum[1]
        force[i, 1] += w2 * momentum[0] - w0 * momentum[2]
        force[i, 2] += w0 * momentum[1] - w1 * momentum[0]
        force[i, 3] += w1 * momentum[5] - w2 * momentum[4] + l1 * momentum[2] - l2 * momentum[1]
        force[i, 4] += w2 * momentum[3] - w0 * momentum[5] + l2 * momentum[0] - l0 * momentum[2]
        force[i, 5] += w0 * momentum[4] - w1 * momentum[3] + l0 * momentum[1] - l1 * momentum[0]
    for i in range(n - 1, -1, -1):  # tip to base: τ_i = e_kᵀ f_i, f_λ += X_iᵀ f_i
        k, parent = joints[i, 1], joints[i, 0]
        tau[i] = force[i, k]
        if parent < 0:
            continue
        f = force[i]
        f0 = rotation[i, 0, 0] * f[0] + rotation[i, 0, 1] * f[1] + rotation[i, 0, 2] * f[2]
        f1 = rotation[i, 1, 0] * f[0] + rotation[i, 1, 1] * f[1] + rotation[i, 1, 2] * f[2]
        f2 = rotation[i, 2, 0] * f[0] + rotation[i, 2, 1] * f[1] + rotation[i, 2, 2] * f[2]
        p0, p1, p2 = origin[i, 0], origin[i, 1], origin[i, 2]
        force[parent, 0] += f0
        force[parent, 1] += f1
        force[parent, 2] += f2
        for r in range(3):
            force[parent, 3 + r] += rotation[i, r, 0] * f[3] + rotation[i, r, 1] * f[4] + rotation[i, r, 2] * f[5]
        force[parent, 3] += p1 * f2 - p2 * f1
        force[parent, 4] += p2 * f0 - p0 * f2
        force[parent, 5] += p0 * f1 - p1 * f0


@numba.njit(cache=True, nogil=True)
def _generalized_force(joints, bodies, frame_joints, tool_placement, q, wrench, out):  # pragma: no cover - compiled
    """out = Q_cut = J_relᵀ [R_E F; R_E M] of a tool-frame wrench [F; M] (seed 000 Eqs. 14–20) at q.

    Every joint above the tool adds its column of the tool Jacobian times the base-frame wrench, every joint above
    the jig subtracts its column at the tool point: revolute z_j · ((p_E − o_j) × F + M), prismatic a_j · F."""
    n = q.shape[0]
    out[:] = 0.0
    if not wrench.any():
        return
    rotation, origin, world_rotation, world_origin = (
        np.empty((n, 3, 3)),
        np.empty((n, 3)),
        np.empty((n, 3, 3)),
        np.empty((n, 3)),
    )
    _placements(joints, bodies, q, rotation, origin)
    for i in range(n):  # forward kinematics: world placements of the joint frames
        parent = joints[i, 0]
        for r in range(3):
            if parent < 0:
                world_origin[i, r] = origin[i, r]
                for col in range(3):
                    world_rotation[i, r, col] = rotation[i, r, col]
            else:
                total = world_origin[parent, r]
                for m in range(3):
                    total += world_rotation[parent, r, m] * origin[i, m]
                world_origin[i, r] = total
                for col in range(3):
                    total = 0.0
                    for m in range(3):
                        total += world_rotation[parent, r, m] * rotation[i, m, col]
                    world_rotation[i, r, col] = total
    tool = frame_joints[0]
    tool_rotation, tool_point, force, moment = np.empty((3, 3)), np.empty(3), np.empty(3), np.empty(3)
    for r in range(3):  # the tool frame E in the base frame
        total = world_origin[tool, r]
        for m in range(3):
            total += world_rotation[tool, r, m] * tool_placement[9 + m]
        tool_point[r] = total
        for col in range(3):
            total = 0.0
            for m in range(3):
                total += world_rotation[tool, r, m] * tool_placement[3 * m + col]
            tool_rotation[r, col] = total
    for r in range(3):
        force[r] = tool_rotation[r, 0] * wrench[0] + tool_rotation[r, 1] * wrench[1] + tool_rotation[r, 2] * wrench[2]
        moment[r] = tool_rotation[r, 0] * wrench[3] + tool_rotation[r, 1] * wrench[4] + tool_rotation[r, 2] * wrench[5]
    for side in range(2):  # 0: the tool's branch (+), 1: the jig's branch (−)
        j = frame_joints[side]
        while j >= 0:
            k = joints[j, 1]
            if k == _REVOLUTE_Z:
                l0 = tool_point[0] - world_origin[j, 0]
                l1 = tool_point[1] - world_origin[j, 1]
                l2 = tool_point[2] - world_origin[j, 2]
                value = (
                    world_rotation[j, 0, 2] * (l1 * force[2] - l2 * force[1] + moment[0])
                    + world_rotation[j, 1, 2] * (l2 * force[0] - l0 * force[2] + moment[1])
                    + world_rotation[j, 2, 2] * (l0 * force[1] - l1 * force[0] + moment[2])
                )
            else:
                value = (
                    world_rotation[j, 0, k] * force[0]
                    + world_rotation[j, 1, k] * force[1]
                    + (world_rotation[j, 2, k] * force[2])
                )
            out[j] += value if side == 0 else -value
            j = joints[j, 0]


@numba.njit(cache=True, nogil=True)
def _rk4(  # pragma: no cover - compiled
    joints, bodies, gravity, q, qd, drive, h, rotation, origin, inertia, bias, velocity, coupling, stages
):
    """One classical RK4 step of (q, q̇) under a constant drive, in the stage formulas Plant.step had with pin.aba:
    returns new arrays; ``stages`` (6, n) holds a1..a4 and the stage state."""
    n = q.shape[0]
    a1, a2, a3, a4, q_stage, qd_stage = stages[0], stages[1], stages[2], stages[3], stages[4], stages[5]
    half, h2_4, h2_2, h2_6, h_6 = h / 2, h * h / 4, h * h / 2, h * h / 6, h / 6
    _aba(joints, bodies, gravity, q, qd, drive, rotation, origin, inertia, bias, velocity, coupling, a1)
    for j in range(n):
        q_stage[j], qd_stage[j] = q[j] + half * qd[j], qd[j] + half * a1[j]
    _aba(joints, bodies, gravity, q_stage, qd_stage, drive, rotation, origin, inertia, bias, velocity, coupling, a2)
    for j in range(n):
        q_stage[j], qd_stage[j] = (q[j] + half * qd[j]) + h2_4 * a1[j], qd[j] + half * a2[j]
    _aba(joints, bodies, gravity, q_stage, qd_stage, drive, rotation, origin, inertia, bias, velocity, coupling, a3)
    for j in range(n):
        q_stage[j], qd_stage[j] = (q[j] + h * qd[j]) + h2_2 * a2[j], qd[j] + h * a3[j]
    _aba(joints, bodies, gravity, q_stage, qd_stage, drive, rotation, origin, inertia, bias, velocity, coupling, a4)
    q_next, qd_next = np.empty(n), np.empty(n)
    for j in range(n):
        q_next[j] = (q[j] + h * qd[j]) + h2_6 * ((a1[j] + a2[j]) + a3[j])
        qd_next[j] = qd[j] + h_6 * (((a1[j] + 2 * a2[j]) + 2 * a3[j]) + a4[j])
    return q_next, qd_next


@numba.njit(cache=True, nogil=True)
def _forward_dynamics(joints, bodies, gravity, q, qd, tau):  # pragma: no cover - compiled
    """q̈ of one state."""
    n = q.shape[0]
    qdd = np.empty(n)
    _aba(
        joints, bodies, gravity, q, qd, tau,
        np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 6, 6)), np.empty((n, 6)), np.empty((n, 6)),
        np.empty((n, 6)), qdd,
    )  # fmt: skip
    return qdd


@numba.njit(cache=True, nogil=True)
def _plant_step(  # pragma: no cover - compiled
    joints, bodies, gravity, frame_joints, tool_placement, q, qd, torque, load, h, wrenches
):
    """len(wrenches) RK4 substeps of length h under τ (ZOH): the first under ``load``, substep s > 0 under Q_cut of
    wrenches[s − 1] at its start; returns (q, q̇, Q_cut of the last wrench at the end)."""
    n = q.shape[0]
    rotation, origin = np.empty((n, 3, 3)), np.empty((n, 3))
    inertia, bias, velocity, coupling = np.empty((n, 6, 6)), np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6))
    stages = np.empty((6, n))
    drive, force = np.empty(n), load.copy()
    for sub in range(wrenches.shape[0]):
        if sub > 0:
            _generalized_force(joints, bodies, frame_joints, tool_placement, q, wrenches[sub - 1], force)
        for j in range(n):
            drive[j] = torque[j] + force[j]
        q, qd = _rk4(
            joints, bodies, gravity, q, qd, drive, h, rotation, origin, inertia, bias, velocity, coupling, stages
        )
    _generalized_force(joints, bodies, frame_joints, tool_placement, q, wrenches[-1], force)
    return q, qd, force


def forward_dynamics(chain: ChainArrays, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """q̈ = M(q)⁻¹(τ − C(q, q̇)q̇ − G(q)) (seed 004 Eq. 18) by the articulated-body algorithm."""
    return _forward_dynamics(chain.joints, chain.bodies, chain.gravity, q, qd, tau)


def inverse_dynamics(chain: ChainArrays, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """τ = M(q) q̈ + C(q, q̇) q̇ + G(q) (seed 004 Eq. 18 solved for τ) by the recursive Newton–Euler algorithm."""
    tau = np.empty(len(q))
    _rnea(chain.joints, chain.bodies, chain.gravity, q, qd, qdd, tau)
    return tau


def generalized_force_of_tool_wrench(chain: ChainArrays, q: np.ndarray, wrench_tool: np.ndarray) -> np.ndarray:
    """Q_cut = J_relᵀ [R_E F; R_E M] of a wrench [F; M] in the tool frame E (seed 000 Eq. 20); zeros for W = 0."""
    out = np.empty(len(q))
    _generalized_force(chain.joints, chain.bodies, chain.frame_joints, chain.tool_placement, q, wrench_tool, out)
    return out


def plant_step(
    chain: ChainArrays,
    q: np.ndarray,
    qd: np.ndarray,
    torque: np.ndarray,
    load: np.ndarray,
    h: float,
    wrenches: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One control period of ``len(wrenches)`` RK4 substeps of length h (seed 004 Eq. 18 with τ held): substep 0
    under ``load`` (Q_cut at the start), substep s under Q_cut of the tool-frame wrenches[s − 1] at its start;
    returns (q, q̇, Q_cut of wrenches[−1] at the end)."""
    return _plant_step(
        chain.joints,
        chain.bodies,
        chain.gravity,
        chain.frame_joints,
        chain.tool_placement,
        q,
        qd,
        torque,
        load,
        h,
        wrenches,
    )
