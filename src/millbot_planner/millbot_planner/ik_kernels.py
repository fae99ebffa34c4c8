"""Compiled (numba) inverse kinematics of a planned tool motion: relative kinematics of one configuration and the
warm-started Newton path solver (seed 004 Eq. 16, seed 002 Eqs. 9–16).

- pose: {}^dA_E = ({}^0A_d)^{-1} {}^0A_1 … {}^5A_6 {}^6A_E with standard DH rows
  {}^{i-1}A_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i) (seed 004 Eqs. 6, 10–13; seed 000 Eq. 5);
- geometric Jacobian of the tool's motion relative to the jig (seed 004 Eq. 23, seed 000 Eqs. 14–17):
  arm column i = [z_i × (p − p_i); z_i], platform column j = [−a_j; 0];
- bias acceleration J̇q̇ (seed 002 Eq. 16): with w_i = z_i q̇_i, u_i = (z_i × (p − p_i)) q̇_i and
  ω_{i−1} = Σ_{k<i} w_k, J̇q̇ = Σ_i [ω_{i−1} × u_i + w_i × Σ_{k≥i} u_k;  ω_{i−1} × w_i];
- the 2-norm condition number σ_max/σ_min of the arm Jacobian by one-sided (Hestenes) Jacobi, warm-started from the
  previous sample's right singular vectors: relative accuracy in every σ (no squaring of the condition number).

The platform of the 8-DOF system only translates (prismatic joints), so the jig frame keeps a constant orientation:
everything is computed in jig-frame coordinates, and the platform columns and their derivatives do not depend on q.
These kernels are the planner's only kinematics; Pinocchio (RobotModel) is their test truth. One file: numba stamps a
kernel's cache with its own file's source, so kernels that call each other live together.

Model/Data split: ``ChainGeometry`` is the immutable model (``robot_geometry`` builds it once per robot).
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numba
import numpy as np

from millbot_dynamics.description import RobotDescription
from millbot_dynamics.model import RobotModel

ARM_JOINTS = 6
CONVERGED, UNREACHABLE, SINGULAR = 0, 1, 2  # solve_path's outcomes
JACOBI_TOLERANCE = 1e-15  # a column pair counts as orthogonal when |w_i·w_j| ≤ this · |w_i| |w_j|
JACOBI_SWEEPS = 60  # at most (a cold start converges in ~6–8, a warm one in 2–3)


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

    @property
    def arrays(self) -> tuple[np.ndarray, ...]:
        """The fields in order, the first arguments of the kernels."""
        return tuple(getattr(self, name) for name in self.__dataclass_fields__)


def chain_geometry(description: RobotDescription) -> ChainGeometry:
    """The constant chain geometry of a description (the Pinocchio model of model.py, seed 004 Eq. 10, seed 000 Eq.
    4)."""
    if description.has_platform:  # {}^0A_d(q) = 0A_0' · Π_j (offset_j · Trans(axis_j q_j)): rotation constant
        rotation, origin = description.platform_base[:3, :3], description.platform_base[:3, 3]
        world_axes = []
        for link in description.platform:
            origin = origin + rotation @ link.offset[:3, 3]
            rotation = rotation @ link.offset[:3, :3]
            world_axes.append(rotation @ link.axis)
        axes = np.array(world_axes).T
    else:
        rotation, origin, axes = description.jig[:3, :3], description.jig[:3, 3], np.zeros((3, 0))
    base_rotation = np.ascontiguousarray(rotation.T)
    return ChainGeometry(
        d=np.array([row.d for row in description.dh]),
        a=np.array([row.a for row in description.dh]),
        cos_alpha=np.cos([row.alpha for row in description.dh]),
        sin_alpha=np.sin([row.alpha for row in description.dh]),
        tool_rotation=np.ascontiguousarray(description.tool[:3, :3]),
        tool_offset=np.ascontiguousarray(description.tool[:3, 3]),
        base_rotation=base_rotation,
        base_origin=-base_rotation @ origin,
        platform_axes=np.ascontiguousarray(base_rotation @ axes),
    )


_GEOMETRIES: weakref.WeakKeyDictionary[RobotModel, ChainGeometry] = weakref.WeakKeyDictionary()


def robot_geometry(robot: RobotModel) -> ChainGeometry:
    """``chain_geometry`` of a robot's description, built once per RobotModel (its description is immutable)."""
    geometry = _GEOMETRIES.get(robot)
    if geometry is None:
        geometry = _GEOMETRIES[robot] = chain_geometry(robot.description)
    return geometry


@numba.njit(cache=True, nogil=True)
def relative_kinematics(  # pragma: no cover - compiled
    d, a, cos_alpha, sin_alpha, tool_rotation, tool_offset, base_rotation, base_origin, platform_axes, q,
    rotation, position, jacobian, axes, levers,
):  # fmt: skip
    """{}^dC_E (3, 3), {}^dr_E (3,) and the relative Jacobian (6, n) of q, with the arm's axes z_i and levers
    z_i × (p − p_i) (3, 6) for J̇q̇, written into the arrays given (seed 004 Eqs. 6, 10–13, 23)."""
    b0, b1, b2 = base_origin[0], base_origin[1], base_origin[2]
    for j in range(platform_axes.shape[1]):  # the jig moved by +Σ a_j q_j: the arm base by −Σ a_j q_j
        b0 -= platform_axes[0, j] * q[ARM_JOINTS + j]
        b1 -= platform_axes[1, j] * q[ARM_JOINTS + j]
        b2 -= platform_axes[2, j] * q[ARM_JOINTS + j]
    x0, x1, x2 = base_rotation[0, 0], base_rotation[1, 0], base_rotation[2, 0]
    y0, y1, y2 = base_rotation[0, 1], base_rotation[1, 1], base_rotation[2, 1]
    z0, z1, z2 = base_rotation[0, 2], base_rotation[1, 2], base_rotation[2, 2]
    p0, p1, p2 = b0, b1, b2
    for i in range(ARM_JOINTS):  # frame i = frame i−1 · Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)
        axes[0, i], axes[1, i], axes[2, i] = z0, z1, z2
        levers[0, i], levers[1, i], levers[2, i] = p0, p1, p2  # the origin p_i for now
        c, s = math.cos(q[i]), math.sin(q[i])
        u0, u1, u2 = c * x0 + s * y0, c * x1 + s * y1, c * x2 + s * y2
        v0, v1, v2 = c * y0 - s * x0, c * y1 - s * x1, c * y2 - s * x2
        p0, p1, p2 = p0 + a[i] * u0 + d[i] * z0, p1 + a[i] * u1 + d[i] * z1, p2 + a[i] * u2 + d[i] * z2
        ca, sa = cos_alpha[i], sin_alpha[i]
        x0, x1, x2, y0, y1, y2, z0, z1, z2 = (
            u0, u1, u2, ca * v0 + sa * z0, ca * v1 + sa * z1, ca * v2 + sa * z2,
            ca * z0 - sa * v0, ca * z1 - sa * v1, ca * z2 - sa * v2,
        )  # fmt: skip
    t0, t1, t2 = tool_offset[0], tool_offset[1], tool_offset[2]
    position[0] = p0 + x0 * t0 + y0 * t1 + z0 * t2
    position[1] = p1 + x1 * t0 + y1 * t1 + z1 * t2
    position[2] = p2 + x2 * t0 + y2 * t1 + z2 * t2
    for j in range(3):
        r0, r1, r2 = tool_rotation[0, j], tool_rotation[1, j], tool_rotation[2, j]
        rotation[0, j] = x0 * r0 + y0 * r1 + z0 * r2
        rotation[1, j] = x1 * r0 + y1 * r1 + z1 * r2
        rotation[2, j] = x2 * r0 + y2 * r1 + z2 * r2
    for i in range(ARM_JOINTS):
        e0, e1, e2 = position[0] - levers[0, i], position[1] - levers[1, i], position[2] - levers[2, i]
        w0, w1, w2 = axes[0, i], axes[1, i], axes[2, i]
        levers[0, i], levers[1, i], levers[2, i] = w1 * e2 - w2 * e1, w2 * e0 - w0 * e2, w0 * e1 - w1 * e0
        for r in range(3):
            jacobian[r, i] = levers[r, i]
            jacobian[3 + r, i] = axes[r, i]
    for j in range(platform_axes.shape[1]):  # the jig moves under the tool: −a_j
        for r in range(3):
            jacobian[r, ARM_JOINTS + j] = -platform_axes[r, j]
            jacobian[3 + r, ARM_JOINTS + j] = 0.0


@numba.njit(cache=True, nogil=True)
def tool_poses(  # pragma: no cover - compiled
    d, a, cos_alpha, sin_alpha, tool_rotation, tool_offset, base_rotation, base_origin, platform_axes, q, poses,
):  # fmt: skip
    """{}^dA_E(q_k) (N, 4, 4) of every row of q (N, n), by ``relative_kinematics`` (seed 004 Eq. 13, seed 000 Eq. 5)."""
    jacobian, axes, levers = np.empty((6, q.shape[1])), np.empty((3, ARM_JOINTS)), np.empty((3, ARM_JOINTS))
    rotation, position = np.empty((3, 3)), np.empty(3)
    for k in range(q.shape[0]):
        relative_kinematics(
            d, a, cos_alpha, sin_alpha, tool_rotation, tool_offset, base_rotation, base_origin, platform_axes, q[k],
            rotation, position, jacobian, axes, levers,
        )  # fmt: skip
        poses[k, :3, :3] = rotation
        poses[k, :3, 3] = position
        poses[k, 3, :3] = 0.0
        poses[k, 3, 3] = 1.0


@numba.njit(cache=True, nogil=True)
def bias_acceleration(axes, levers, qd, out):  # pragma: no cover - compiled
    """J̇q̇ (6,) in the jig frame into ``out``: the relative tool acceleration at q̈ = 0 [linear; angular] (seed 002
    Eq. 16), from ``relative_kinematics``' axes and levers (the platform columns are constant)."""
    beyond = np.empty((3, ARM_JOINTS))  # Σ_{k≥i} u_k
    s0 = s1 = s2 = 0.0
    for i in range(ARM_JOINTS - 1, -1, -1):
        s0, s1, s2 = s0 + levers[0, i] * qd[i], s1 + levers[1, i] * qd[i], s2 + levers[2, i] * qd[i]
        beyond[0, i], beyond[1, i], beyond[2, i] = s0, s1, s2
    o0 = o1 = o2 = 0.0  # ω_{i−1}
    for r in range(6):
        out[r] = 0.0
    for i in range(ARM_JOINTS):
        w0, w1, w2 = axes[0, i] * qd[i], axes[1, i] * qd[i], axes[2, i] * qd[i]
        u0, u1, u2 = levers[0, i] * qd[i], levers[1, i] * qd[i], levers[2, i] * qd[i]
        g0, g1, g2 = beyond[0, i], beyond[1, i], beyond[2, i]
        out[0] += o1 * u2 - o2 * u1 + w1 * g2 - w2 * g1
        out[1] += o2 * u0 - o0 * u2 + w2 * g0 - w0 * g2
        out[2] += o0 * u1 - o1 * u0 + w0 * g1 - w1 * g0
        out[3] += o1 * w2 - o2 * w1
        out[4] += o2 * w0 - o0 * w2
        out[5] += o0 * w1 - o1 * w0
        o0, o1, o2 = o0 + w0, o1 + w1, o2 + w2


@numba.njit(cache=True, nogil=True)
def pose_error(rotation, position, target_rotation, target_position, out):  # pragma: no cover - compiled
    """[Δp; Δφ] (6,) into ``out``: Δp = p_target − p, Δφ = log(R_target Rᵀ) = R log(Rᵀ R_target), the f_1..f_6 of
    seed 004 Eq. 16 in twist form (any angle in [0, π])."""
    for r in range(3):
        out[r] = target_position[r] - position[r]
    m = np.empty((3, 3))  # R_target Rᵀ
    for i in range(3):
        for j in range(3):
            m[i, j] = (
                target_rotation[i, 0] * rotation[j, 0]
                + target_rotation[i, 1] * rotation[j, 1]
                + target_rotation[i, 2] * rotation[j, 2]
            )
    s0, s1, s2 = 0.5 * (m[2, 1] - m[1, 2]), 0.5 * (m[0, 2] - m[2, 0]), 0.5 * (m[1, 0] - m[0, 1])  # sin θ · axis
    sine, cosine = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2), 0.5 * (m[0, 0] + m[1, 1] + m[2, 2] - 1.0)
    angle = math.atan2(sine, cosine)
    if cosine > -0.9:  # θ < 2.69 rad: the axis from the skew part, scaled by θ / sin θ (1 at θ = 0)
        scale = angle / sine if sine > 0.0 else 1.0
        out[3], out[4], out[5] = scale * s0, scale * s1, scale * s2
        return
    # near π: a aᵀ = (sym(M) − cos θ I) / (1 − cos θ), the axis from its largest diagonal entry, signed like sin θ · a
    k = 0
    for i in range(1, 3):
        if m[i, i] > m[k, k]:
            k = i
    axis = np.empty(3)
    for i in range(3):
        axis[i] = (0.5 * (m[i, k] + m[k, i]) - (cosine if i == k else 0.0)) / (1.0 - cosine)
    norm = math.sqrt(axis[k])
    sign = -1.0 if axis[0] * s0 + axis[1] * s1 + axis[2] * s2 < 0.0 else 1.0
    for i in range(3):
        out[3 + i] = sign * angle * axis[i] / norm


@numba.njit(cache=True, nogil=True)
def lu_factor(matrix, lu, pivots):  # pragma: no cover - compiled
    """LU with partial pivoting of a square matrix into ``lu`` (row swaps in ``pivots``); False if a pivot is exactly
    zero (singular, as LAPACK's getrf reports it)."""
    m = matrix.shape[0]
    lu[:, :] = matrix
    for k in range(m):
        p = k
        for i in range(k + 1, m):
            if abs(lu[i, k]) > abs(lu[p, k]):
                p = i
        pivots[k] = p
        if lu[p, k] == 0.0:
            return False
        if p != k:
            for j in range(m):
                lu[k, j], lu[p, j] = lu[p, j], lu[k, j]
        for i in range(k + 1, m):
            lu[i, k] /= lu[k, k]
            for j in range(k + 1, m):
                lu[i, j] -= lu[i, k] * lu[k, j]
    return True


@numba.njit(cache=True, nogil=True)
def lu_solve(lu, pivots, rhs, out):  # pragma: no cover - compiled
    """x with A x = rhs from ``lu_factor``'s LU of A, into ``out``."""
    m = lu.shape[0]
    out[:] = rhs
    for k in range(m):
        p = pivots[k]
        out[k], out[p] = out[p], out[k]
    for i in range(m):
        for j in range(i):
            out[i] -= lu[i, j] * out[j]
    for i in range(m - 1, -1, -1):
        for j in range(i + 1, m):
            out[i] -= lu[i, j] * out[j]
        out[i] /= lu[i, i]


@numba.njit(cache=True, nogil=True)
def condition_number(matrix, basis, work):  # pragma: no cover - compiled
    """σ_max/σ_min of a square matrix (inf if singular) by one-sided Jacobi on W = A V from the orthonormal ``basis``
    V (the previous call's right singular vectors: a warm start), which it re-orthonormalizes and updates."""
    m = matrix.shape[0]
    for j in range(m):  # modified Gram–Schmidt: V stays orthonormal to rounding over any number of calls
        for k in range(j):
            dot = 0.0
            for r in range(m):
                dot += basis[r, k] * basis[r, j]
            for r in range(m):
                basis[r, j] -= dot * basis[r, k]
        norm = 0.0
        for r in range(m):
            norm += basis[r, j] * basis[r, j]
        norm = math.sqrt(norm)
        for r in range(m):
            basis[r, j] /= norm
    for r in range(m):
        for j in range(m):
            total = 0.0
            for k in range(m):
                total += matrix[r, k] * basis[k, j]
            work[r, j] = total
    for _ in range(JACOBI_SWEEPS):
        rotated = False
        for i in range(m - 1):
            for j in range(i + 1, m):
                alpha = beta = gamma = 0.0
                for r in range(m):
                    alpha += work[r, i] * work[r, i]
                    beta += work[r, j] * work[r, j]
                    gamma += work[r, i] * work[r, j]
                if abs(gamma) <= JACOBI_TOLERANCE * math.sqrt(alpha * beta):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = math.copysign(1.0, zeta) / (abs(zeta) + math.hypot(1.0, zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = c * t
                for r in range(m):
                    wi, wj = work[r, i], work[r, j]
                    work[r, i], work[r, j] = c * wi - s * wj, s * wi + c * wj
                    vi, vj = basis[r, i], basis[r, j]
                    basis[r, i], basis[r, j] = c * vi - s * vj, s * vi + c * vj
        if not rotated:
            break
    largest, smallest = 0.0, np.inf
    for j in range(m):
        norm = 0.0
        for r in range(m):
            norm += work[r, j] * work[r, j]
        largest, smallest = max(largest, norm), min(smallest, norm)
    return math.sqrt(largest / smallest) if smallest > 0.0 else np.inf


@numba.njit(cache=True, nogil=True)
def solve_path(  # pragma: no cover - compiled
    d, a, cos_alpha, sin_alpha, tool_rotation, tool_offset, base_rotation, base_origin, platform_axes,
    t, target_rotation, target_position, velocity, angular_velocity, acceleration, angular_acceleration, home,
    tolerances, iterations, first,
    q_out, qd_out, qdd_out, condition_out, residual, basis,
):  # fmt: skip
    """Every sample in order by Newton on the 6 kinematic equations (seed 004 Eq. 16), then q̇ = J⁻¹(ṗ − J_p q̇_p),
    q̈ = J⁻¹(p̈ − J̇q̇ − J_p q̈_p) (seed 002 Eqs. 12–16) and the condition number of the arm Jacobian J.

    Sample 0 starts from ``home`` with damped steps (|Δq|∞ ≤ 0.2) and ``iterations[1]`` iterations at most, sample k
    from the warm start q + q̇h + ½q̈h² of sample k − 1 with ``iterations[0]``; converged when |Δp| < tolerances[0]
    and |Δφ| < tolerances[1]. The platform columns of q_out, qd_out, qdd_out hold the prescribed platform motion.
    ``first`` = 1 continues a path: row 0 holds its solved sample (the last of the part before) and is kept.
    ``basis`` (6 × 6, in and out) warm-starts the condition numbers (the identity at the path's start; the part
    before's final basis to continue it), so a path solved in parts gives the values of the path solved whole.
    Returns (outcome, sample): CONVERGED, or UNREACHABLE (``residual`` = |Δp|, |Δφ| of the last iteration: indicative
    only, a diverging Newton iteration amplifies rounding) or SINGULAR (an exactly singular arm Jacobian at the
    solution) at the first sample that fails.
    """
    n = q_out.shape[1]
    rotation, position, jacobian = np.empty((3, 3)), np.empty(3), np.empty((6, n))
    axes, levers = np.empty((3, ARM_JOINTS)), np.empty((3, ARM_JOINTS))
    error, step, rhs, bias = np.empty(6), np.empty(6), np.empty(6), np.empty(6)
    lu, pivots = np.empty((ARM_JOINTS, ARM_JOINTS)), np.empty(ARM_JOINTS, np.int64)
    work, q = np.empty((ARM_JOINTS, ARM_JOINTS)), np.empty(n)
    limit_p, limit_o = tolerances[0] * tolerances[0], tolerances[1] * tolerances[1]
    for k in range(first, len(t)):
        if k == 0:
            q[:] = home
            limit = iterations[1]
        else:
            h = t[k] - t[k - 1]
            for j in range(ARM_JOINTS):
                q[j] = q_out[k - 1, j] + qd_out[k - 1, j] * h + 0.5 * qdd_out[k - 1, j] * (h * h)
            limit = iterations[0]
        q[ARM_JOINTS:] = q_out[k, ARM_JOINTS:]
        for iteration in range(limit + 1):  # the last pass only checks the last step
            relative_kinematics(
                d, a, cos_alpha, sin_alpha, tool_rotation, tool_offset, base_rotation, base_origin, platform_axes, q,
                rotation, position, jacobian, axes, levers,
            )  # fmt: skip
            pose_error(rotation, position, target_rotation[k], target_position[k], error)
            error_p = error[0] * error[0] + error[1] * error[1] + error[2] * error[2]
            error_o = error[3] * error[3] + error[4] * error[4] + error[5] * error[5]
            if error_p < limit_p and error_o < limit_o:
                break
            if iteration == limit:
                residual[0], residual[1] = math.sqrt(error_p), math.sqrt(error_o)
                return UNREACHABLE, k
            if lu_factor(jacobian[:, :ARM_JOINTS], lu, pivots):
                lu_solve(lu, pivots, error, step)
            else:  # an exactly singular J on the way: the least-squares step (a singular root is refused below)
                step[:] = np.linalg.lstsq(np.ascontiguousarray(jacobian[:, :ARM_JOINTS]), error)[0]
            scale = 1.0
            if k == 0:  # the first point starts far from the solution: damp the Newton step
                largest = 0.0
                for j in range(ARM_JOINTS):
                    largest = max(largest, abs(step[j]))
                scale = min(1.0, 0.2 / max(largest, 1e-300))
            for j in range(ARM_JOINTS):
                q[j] += scale * step[j]
        if not lu_factor(jacobian[:, :ARM_JOINTS], lu, pivots):
            return SINGULAR, k
        q_out[k, :ARM_JOINTS] = q[:ARM_JOINTS]
        qd, qdd = qd_out[k], qdd_out[k]
        for r in range(3):
            rhs[r], rhs[3 + r] = velocity[k, r], angular_velocity[k, r]
        for r in range(6):
            for j in range(ARM_JOINTS, n):
                rhs[r] -= jacobian[r, j] * qd[j]
        lu_solve(lu, pivots, rhs, step)
        qd[:ARM_JOINTS] = step
        bias_acceleration(axes, levers, qd, bias)
        for r in range(3):
            rhs[r], rhs[3 + r] = acceleration[k, r] - bias[r], angular_acceleration[k, r] - bias[3 + r]
        for r in range(6):
            for j in range(ARM_JOINTS, n):
                rhs[r] -= jacobian[r, j] * qdd[j]
        lu_solve(lu, pivots, rhs, step)
        qdd[:ARM_JOINTS] = step
        condition_out[k] = condition_number(jacobian[:, :ARM_JOINTS], basis, work)
    return CONVERGED, -1
