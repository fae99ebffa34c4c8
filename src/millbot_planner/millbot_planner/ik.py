"""Inverse kinematics of a planned tool motion: {}^dA_E(q) = {}^dA_E(p) point by point (seed 002 Eqs. 9–16).

Positions by warm-started Newton iterations on the 6 kinematic equations (seed 004 Eq. 16); velocities
q̇ = J⁻¹ ṗ and accelerations q̈ = J⁻¹ (p̈ − J̇ q̇) from the analytic derivatives of the time law (seed 002
Eqs. 12–16), never by differencing samples.

Redundancy of the 8-DOF robot + platform (seed 000 §2): the platform motion is *prescribed* as a share λ
of the planned tool motion, carried by the workpiece in the opposite direction,

    y_b(t) = −λ_y (p_y(t) − p_y(0)),   x_d(t) = −λ_x (p_x(t) − p_x(0))   (p in the jig frame),

so the arm moves the tool by only (1 − λ) of the path in the base frame; the six arm joints then solve
a square 6 × 6 problem with the platform's contribution moved to the right-hand side. This resolution
is exact at position, velocity and acceleration level (q̇ and q̈ are the true derivatives of q), and
λ = 0 keeps the platform still. λ is configurable per axis (``RedundancySettings``).

Speed (the result is the point-by-point solver's): only every ``coarse_step``-th sample is solved one by
one (Pinocchio, warm start q + q̇Δt + ½q̈Δt² from the previous solved sample); q between them is
interpolated (quintic Hermite from q, q̇, q̈) and refined by Newton iterations on all samples at once
(millbot_dynamics.batch_kinematics), then q̇, q̈ and the condition numbers are computed batched. A batched
sample is accepted only if it converged to the tolerances, its condition number is within bounds, and it
lies within ``WARM_START_AGREEMENT`` of the warm start the point-by-point solver would start from (the
previous sample's q + q̇h + ½q̈h²), i.e. on the root that solver's Newton iterations reach. From the first
sample that is not accepted, one coarse step is solved one by one again (from the last accepted sample),
so every failure is raised by the point-by-point solver at the same first failing sample, with the same
message.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from millbot_dynamics import RobotModel
from millbot_dynamics.batch_kinematics import RelativeKinematics, relative_kinematics, robot_geometry
from millbot_dynamics.trajectory import JointWaypoints

from .frames import vee
from .timelaw import Plan, describe_sample

ARM_JOINTS = 6
CHUNK_SEGMENTS = 64  # coarse steps per batch at most (bounds the work redone after a rejected sample)
REFINE_ITERATIONS = 3  # batched Newton steps from the interpolated guess before a sample is handed back
EIGENVALUE_CONDITION_LIMIT = 1e4  # above it the condition number comes from an SVD (JᵀJ squares it: ~ε·cond² error)
WARM_START_AGREEMENT = 1e-4  # rad (m for the platform): |q_k − warm start_k|∞ of an accepted batched sample
# Basis of the bound: the point-by-point warm start misses the root by O(h³ d³q/dt³) (measured ≤ 2e-9 on the default
# path at 1 kHz), while IK branches lie ≥ ~0.1 rad apart and, at condition numbers ≤ max_condition (samples above are
# re-solved one by one), Newton's basin around a root (~σ_min / |∂²f/∂q²|) is estimated at ≥ ~1e-3.


class PlanningError(ValueError):
    """Planning failed at a path point; the message names the sample, its time and its position."""


class JointLimitError(PlanningError):
    """A planned joint (index ``joint``) leaves its range."""

    def __init__(self, message: str, joint: int) -> None:
        super().__init__(message)
        self.joint = joint


@dataclass(frozen=True)
class RedundancySettings:
    """Prescribed platform share λ = (λ_y for y_b, λ_x for x_d) of the tool path (8-DOF only)."""

    platform_share: tuple[float, float] = (0.5, 0.5)

    def __post_init__(self) -> None:
        if len(self.platform_share) != 2 or not all(0.0 <= s <= 1.0 for s in self.platform_share):
            raise ValueError(f"redundancy.platform_share must be two numbers in [0, 1], got {self.platform_share}")


@dataclass(frozen=True)
class IKSettings:
    """Tolerances and failure bounds of the point-by-point solver; ``coarse_step`` = 1 solves every point one by one."""

    position_tolerance: float = 1e-9
    orientation_tolerance: float = 1e-9
    max_iterations: int = 30
    first_point_iterations: int = 200
    max_condition: float = 1e3
    max_joint_step: float = 0.05
    redundancy: RedundancySettings = field(default_factory=RedundancySettings)
    coarse_step: int = 64

    def __post_init__(self) -> None:
        for name in ("position_tolerance", "orientation_tolerance", "max_condition", "max_joint_step"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"ik.{name} must be positive and finite, got {value}")
        if self.max_iterations < 1 or self.first_point_iterations < 1:
            raise ValueError(
                f"ik.max_iterations and first_point_iterations must be >= 1, got {self.max_iterations}, "
                f"{self.first_point_iterations}"
            )
        if self.coarse_step < 1:
            raise ValueError(f"ik.coarse_step must be >= 1, got {self.coarse_step}")


@dataclass
class _Workspace:
    """The joint trajectory being filled and the plan's right-hand sides, for one solve (the solver's Data)."""

    robot: RobotModel
    plan: Plan
    settings: IKSettings
    t: np.ndarray
    platform: np.ndarray  # (count, n − 6) prescribed platform positions
    q: np.ndarray  # (count, n)
    qd: np.ndarray
    qdd: np.ndarray
    condition: np.ndarray  # (count,) condition numbers of the arm columns of the relative Jacobian

    @classmethod
    def create(cls, robot: RobotModel, plan: Plan, settings: IKSettings) -> _Workspace:
        """Arrays for the plan's samples, the platform's prescribed motion filled in (seed 000 §2)."""
        n, count = robot.n_joints, len(plan.t)
        work = cls(
            robot,
            plan,
            settings,
            np.asarray(plan.t, float),
            np.zeros((count, n - ARM_JOINTS)),
            np.zeros((count, n)),
            np.zeros((count, n)),
            np.zeros((count, n)),
            np.zeros(count),
        )
        platform = _platform_motion(robot, plan, settings.redundancy)
        if platform is not None:  # the prescribed platform motion, then its contribution moves to the right-hand side
            work.platform, work.qd[:, ARM_JOINTS:], work.qdd[:, ARM_JOINTS:] = platform
        return work

    def twist(self, samples: np.ndarray | slice | int) -> np.ndarray:
        """[ṗ; ω] of the plan at ``samples``."""
        return np.concatenate((self.plan.velocity[samples], self.plan.angular_velocity[samples]), axis=-1)

    def accel(self, samples: np.ndarray | slice | int) -> np.ndarray:
        """[p̈; ω̇] of the plan at ``samples``."""
        return np.concatenate((self.plan.acceleration[samples], self.plan.angular_acceleration[samples]), axis=-1)

    def warm_start(self, samples: np.ndarray | int, previous: np.ndarray | int) -> np.ndarray:
        """q + q̇Δt + ½q̈Δt² of the samples ``previous`` at the times of ``samples`` (the Newton start of seed 004 Eq.
        16)."""
        step = self.t[samples] - self.t[previous]
        step = step[:, None] if np.ndim(step) else float(step)
        return self.q[previous] + self.qd[previous] * step + 0.5 * self.qdd[previous] * (step * step)


def solve_joint_trajectory(
    robot: RobotModel, plan: Plan, settings: IKSettings = IKSettings()
) -> tuple[JointWaypoints, np.ndarray]:
    """(q(t), q̇(t), q̈(t), Jacobian condition numbers) for a planned tool motion (Plan, jig frame, SI)."""
    work = _Workspace.create(robot, plan, settings)
    last, stride = len(plan.t) - 1, settings.coarse_step
    _solve_segment(work, range(0, 1), None)
    done, segments = 0, CHUNK_SEGMENTS
    while done < last:
        stop = min(done + segments * stride, last)
        accepted = _solve_batched(work, done, stop)
        if accepted == stop:
            segments = min(2 * segments, CHUNK_SEGMENTS)
        else:  # from the first rejected sample: one coarse step one by one (raises at a real failure), then small
            # batches
            stop, segments = min(accepted + stride, last), 1
            _solve_segment(work, range(accepted + 1, stop + 1), accepted)
        done = stop
    above = np.flatnonzero(work.condition > settings.max_condition)
    if above.size:  # checked before the motion: a near-singular spike would otherwise look like a branch jump
        raise PlanningError(
            f"near-singular configuration at {describe_sample(plan, int(above[0]))}: Jacobian condition number "
            f"{work.condition[above[0]]:.3g} > {settings.max_condition:.3g}"
        )
    _check_motion(robot, plan, work.q, settings)
    return JointWaypoints(robot.joint_names, work.t, work.q, work.qd, work.qdd), work.condition


def _solve_segment(work: _Workspace, samples: range, previous: int | None) -> None:
    """Consecutive samples one by one, then their condition numbers."""
    work.condition[samples.start : samples.stop] = _condition_numbers(_solve_one_by_one(work, samples, previous))


def _pose_error(
    rotation: np.ndarray, position: np.ndarray, target_rotation: np.ndarray, target_position: np.ndarray
) -> np.ndarray:
    """[Δp; Δφ] in the jig frame, Δφ = R log(Rᵀ R_target) (the f_1..f_6 of seed 004 Eq. 16 in twist form)."""
    return np.concatenate((target_position - position, rotation @ pin.log3(rotation.T @ target_rotation)))


def _solve_one_by_one(work: _Workspace, samples: range | tuple[int, ...], previous: int | None) -> np.ndarray:
    """The point-by-point solver: warm-started Newton (seed 004 Eq. 16), q̇ = J⁻¹ṗ, q̈ = J⁻¹(p̈ − J̇q̇) (seed 002 Eqs.
    12–16).

    Each sample starts from the previous solved one (``previous``, then each sample in turn; the home
    configuration for sample 0); raises PlanningError at the first sample that fails. Returns the arm
    columns of the samples' Jacobians (K, 6, 6).
    """
    robot, plan, settings = work.robot, work.plan, work.settings
    tolerance = (settings.position_tolerance**2, settings.orientation_tolerance**2)
    jacobians = []
    for k in samples:
        q = robot.home if previous is None else work.warm_start(k, previous)
        q[ARM_JOINTS:] = work.platform[k]
        limit = settings.max_iterations if k > 0 else settings.first_point_iterations
        for iteration in range(limit + 1):  # the last pass only checks the last step
            rotation, position, jacobian = robot.relative_pose_and_jacobian(q)
            error = _pose_error(rotation, position, plan.rotation[k], plan.position[k])
            if np.dot(error[:3], error[:3]) < tolerance[0] and np.dot(error[3:], error[3:]) < tolerance[1]:
                break
            if iteration == limit:
                raise PlanningError(
                    f"unreachable {describe_sample(plan, k)}: inverse kinematics did not converge in {limit} "
                    f"iterations (residual {np.linalg.norm(error[:3]) * 1e3:.3g} mm, {np.linalg.norm(error[3:]):.3g} "
                    "rad)"
                )
            step = np.linalg.lstsq(jacobian[:, :ARM_JOINTS], error, rcond=None)[0]
            if k == 0:  # the first point starts far from the solution: damp the Newton step
                step *= min(1.0, 0.2 / max(np.abs(step).max(), 1e-300))
            q[:ARM_JOINTS] += step
        try:
            inverse = np.linalg.inv(jacobian[:, :ARM_JOINTS])
        except np.linalg.LinAlgError:
            raise PlanningError(
                f"singular configuration at {describe_sample(plan, k)}: the arm Jacobian is not invertible"
            ) from None
        qd, qdd = work.qd[k], work.qdd[k]
        platform_part = jacobian[:, ARM_JOINTS:]
        qd[:ARM_JOINTS] = inverse @ (work.twist(k) - platform_part @ qd[ARM_JOINTS:])
        qdd[:ARM_JOINTS] = inverse @ (
            work.accel(k) - robot.relative_bias_acceleration(q, qd) - platform_part @ qdd[ARM_JOINTS:]
        )
        work.q[k] = q
        jacobians.append(jacobian[:, :ARM_JOINTS])
        previous = k
    return np.array(jacobians)


def _solve_batched(work: _Workspace, start: int, stop: int) -> int:
    """Samples start+1..stop (start solved): every coarse_step-th one by one, all of them interpolated and refined at
    once.

    Returns the last sample of the accepted run start..k (every sample converged, within the condition
    bound and agreeing with the point-by-point warm start; see the module docstring).
    """
    nodes = [start]
    for k in (*range(start + work.settings.coarse_step, stop, work.settings.coarse_step), stop):
        try:
            _solve_one_by_one(work, (k,), nodes[-1])
        except PlanningError:  # handed back: the point-by-point solver names the first failing sample
            break
        nodes.append(k)
    if len(nodes) == 1:
        return start
    samples = np.arange(start + 1, nodes[-1] + 1)
    right = np.searchsorted(nodes, samples)  # at a node: the node itself (the interpolation reproduces it)
    try:
        accepted = _refine(work, samples, _interpolate(work, np.take(nodes, right - 1), np.take(nodes, right), samples))
    except np.linalg.LinAlgError:  # an exactly singular Jacobian: handed back
        return start
    accepted &= np.abs(work.q[samples] - work.warm_start(samples, samples - 1)).max(axis=1) <= WARM_START_AGREEMENT
    samples = samples[: np.argmin(accepted)] if not accepted.all() else samples
    above = np.flatnonzero(work.condition[samples] > work.settings.max_condition)
    return int(samples[above[0]] - 1 if above.size else samples[-1] if samples.size else start)


def _interpolate(work: _Workspace, left: np.ndarray, right: np.ndarray, samples: np.ndarray) -> np.ndarray:
    """Newton start at the samples: quintic Hermite interpolation of q between solved samples from their q, q̇, q̈."""
    span = (work.t[right] - work.t[left])[:, None]
    s = (work.t[samples] - work.t[left])[:, None] / span
    s3 = s**3
    guess = (
        (1 - s3 * (10 - 15 * s + 6 * s**2)) * work.q[left]
        + s3 * (10 - 15 * s + 6 * s**2) * work.q[right]
        + span * ((s - s3 * (6 - 8 * s + 3 * s**2)) * work.qd[left] + s3 * (-4 + 7 * s - 3 * s**2) * work.qd[right])
        + 0.5 * span**2 * (s**2 * (1 - s) ** 3 * work.qdd[left] + s3 * (1 - s) ** 2 * work.qdd[right])
    )
    guess[:, ARM_JOINTS:] = work.platform[samples]
    return guess


def _pose_errors(
    kinematics: RelativeKinematics, target_rotation: np.ndarray, target_position: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Batched ``_pose_error`` [Δp; Δφ], Δφ = log(R_target Rᵀ) = R log(Rᵀ R_target); valid where the angle is < π/2."""
    relative = target_rotation @ kinematics.rotation.transpose(0, 2, 1)
    sine_axis = vee(relative)
    sine, cosine = np.linalg.norm(sine_axis, axis=1), 0.5 * (np.trace(relative, axis1=1, axis2=2) - 1.0)
    scale = np.divide(np.arctan2(sine, cosine), sine, out=np.ones_like(sine), where=sine > 0)
    return np.hstack((target_position - kinematics.position, scale[:, None] * sine_axis)), cosine > 0


def _solve(matrices: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """x with A x = b for stacks of square A (N, m, m) and b (N, m)."""
    return np.linalg.solve(matrices, vectors[..., None])[..., 0]


def _refine(work: _Workspace, samples: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Newton iterations on consecutive samples at once from guesses q (seed 004 Eq. 16); stores q, q̇, q̈ and the
    condition numbers; converged mask.

    All samples are evaluated once; only those not yet within the tolerances take Newton steps, together. The
    samples converged at the first pass are stored then, the others when they finish.
    """
    plan, settings, geometry = work.plan, work.settings, robot_geometry(work.robot)
    converged, index, targets = (
        np.zeros(len(samples), bool),
        np.arange(len(samples)),
        slice(samples[0], samples[-1] + 1),
    )
    for iteration in range(REFINE_ITERATIONS + 1):
        kinematics = relative_kinematics(geometry, q)
        error, valid = _pose_errors(kinematics, plan.rotation[targets], plan.position[targets])
        converged[index] = (
            valid
            & (np.einsum("ni,ni->n", error[:, :3], error[:, :3]) < settings.position_tolerance**2)
            & (np.einsum("ni,ni->n", error[:, 3:], error[:, 3:]) < settings.orientation_tolerance**2)
        )
        if converged[index].all() or iteration == REFINE_ITERATIONS:
            work.q[targets] = q
            _store_rates(work, targets, kinematics)
            return converged
        jacobian = kinematics.jacobian[:, :, :ARM_JOINTS]
        if iteration == 0:
            if converged.any():
                work.q[samples[converged]] = q[converged]
                _store_rates(work, samples[converged], kinematics.subset(converged))
            off = ~converged
            index, q, error, jacobian = index[off], q[off], error[off], jacobian[off]
            targets = samples[index]
        q[:, :ARM_JOINTS] += _solve(jacobian, error)  # samples converged in the meantime too: a ~0 step
    return converged


def _store_rates(work: _Workspace, samples: slice | np.ndarray, kinematics: RelativeKinematics) -> None:
    """Batched q̇ = J⁻¹(ṗ − J_p q̇_p), q̈ = J⁻¹(p̈ − J̇q̇ − J_p q̈_p) at solved samples (seed 002 Eqs. 12–16) and the
    condition numbers of their J."""
    arm, platform_part = kinematics.jacobian[:, :, :ARM_JOINTS], kinematics.jacobian[:, :, ARM_JOINTS:]
    qd, qdd = work.qd[samples], work.qdd[samples]
    qd[:, :ARM_JOINTS] = _solve(arm, work.twist(samples) - np.einsum("nij,nj->ni", platform_part, qd[:, ARM_JOINTS:]))
    qdd[:, :ARM_JOINTS] = _solve(
        arm,
        work.accel(samples)
        - kinematics.bias_acceleration(qd)
        - np.einsum("nij,nj->ni", platform_part, qdd[:, ARM_JOINTS:]),
    )
    work.qd[samples], work.qdd[samples] = qd, qdd
    work.condition[samples] = _condition_numbers(np.ascontiguousarray(arm))


def _condition_numbers(jacobians: np.ndarray) -> np.ndarray:
    """2-norm condition numbers σ_max/σ_min of (N, 6, 6) Jacobians: from the eigenvalues of JᵀJ, by SVD where that loses
    digits."""
    eigenvalues = np.linalg.eigvalsh(jacobians.transpose(0, 2, 1) @ jacobians)
    condition = np.sqrt(eigenvalues[:, -1] / np.maximum(eigenvalues[:, 0], 1e-300))
    imprecise = ~(condition < EIGENVALUE_CONDITION_LIMIT)
    if imprecise.any():
        singular_values = np.linalg.svd(jacobians[imprecise], compute_uv=False)
        condition[imprecise] = singular_values[:, 0] / np.maximum(singular_values[:, -1], 1e-300)
    return condition


def _check_motion(robot: RobotModel, plan: Plan, q: np.ndarray, settings: IKSettings) -> None:
    """Branch jumps (a joint moving more than max_joint_step between samples) and joint limits, first offender."""
    jumps = np.abs(np.diff(q, axis=0)) > settings.max_joint_step
    if jumps.any():
        k, joint = np.argwhere(jumps)[0]
        raise PlanningError(
            f"branch jump at {describe_sample(plan, k + 1)}: {robot.joint_names[joint]} moved "
            f"{q[k + 1, joint] - q[k, joint]:.4g} in one sample (limit {settings.max_joint_step})"
        )
    outside = (q < robot.lower_limits) | (q > robot.upper_limits)
    if outside.any():
        k, joint = np.argwhere(outside)[0]
        raise JointLimitError(
            f"joint limit violated at {describe_sample(plan, k)}: {robot.joint_names[joint]} = {q[k, joint]:.4f} "
            f"outside [{robot.lower_limits[joint]:.4f}, {robot.upper_limits[joint]:.4f}]",
            int(joint),
        )


def _platform_motion(
    robot: RobotModel, plan: Plan, redundancy: RedundancySettings
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Prescribed platform (y_b, x_d) position, velocity, acceleration of the redundancy resolution, or None."""
    if robot.n_joints == ARM_JOINTS:
        return None
    share_y, share_x = redundancy.platform_share
    start = plan.position[0]
    shares = np.array([share_y, share_x])
    position = -shares * (plan.position[:, [1, 0]] - start[[1, 0]])
    return position, -shares * plan.velocity[:, [1, 0]], -shares * plan.acceleration[:, [1, 0]]
