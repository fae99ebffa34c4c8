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
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from millbot_dynamics import RobotModel
from millbot_dynamics.trajectory import JointTrajectory

from .timelaw import Plan

ARM_JOINTS = 6


class PlanningError(ValueError):
    """Planning failed at a path point; the message names the sample, its time and its position."""


@dataclass(frozen=True)
class RedundancySettings:
    """Prescribed platform share λ = (λ_y for y_b, λ_x for x_d) of the tool path (8-DOF only)."""

    platform_share: tuple[float, float] = (0.5, 0.5)

    def __post_init__(self) -> None:
        if len(self.platform_share) != 2 or not all(0.0 <= s <= 1.0 for s in self.platform_share):
            raise ValueError(f"redundancy.platform_share must be two numbers in [0, 1], got {self.platform_share}")


@dataclass(frozen=True)
class IKSettings:
    """Tolerances and failure bounds of the point-by-point solver."""

    position_tolerance: float = 1e-9
    orientation_tolerance: float = 1e-9
    max_iterations: int = 30
    first_point_iterations: int = 200
    max_condition: float = 1e3
    max_joint_step: float = 0.05
    redundancy: RedundancySettings = field(default_factory=RedundancySettings)

    def __post_init__(self) -> None:
        for name in ("position_tolerance", "orientation_tolerance", "max_condition", "max_joint_step"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"ik.{name} must be positive and finite, got {value}")
        if self.max_iterations < 1 or self.first_point_iterations < 1:
            raise ValueError(f"ik.max_iterations and first_point_iterations must be >= 1, got {self.max_iterations}, "
                             f"{self.first_point_iterations}")


def _pose_error(rotation: np.ndarray, position: np.ndarray, target_rotation: np.ndarray, target_position: np.ndarray) -> np.ndarray:
    """[Δp; Δφ] in the jig frame, Δφ = R log(Rᵀ R_target) (the f_1..f_6 of seed 004 Eq. 16 in twist form)."""
    return np.concatenate((target_position - position, rotation @ pin.log3(rotation.T @ target_rotation)))


def _describe(plan: Plan, k: int) -> str:
    return f"path sample {k} (t = {plan.t[k]:.4f} s, position {np.round(plan.position[k] * 1e3, 3).tolist()} mm in the jig frame)"


def solve_joint_trajectory(robot: RobotModel, plan: Plan, settings: IKSettings = IKSettings()) -> tuple[JointTrajectory, np.ndarray]:
    """(q(t), q̇(t), q̈(t), Jacobian condition numbers) for a planned tool motion (Plan, jig frame, SI)."""
    n, count = robot.n_joints, len(plan.t)
    platform = _platform_motion(robot, plan, settings.redundancy)
    q_all, qd_all, qdd_all = np.empty((count, n)), np.zeros((count, n)), np.zeros((count, n))
    jacobians = np.empty((count, 6, ARM_JOINTS))
    twists = np.hstack((plan.velocity, plan.angular_velocity))
    accels = np.hstack((plan.acceleration, plan.angular_acceleration))
    if platform is not None:  # the prescribed platform motion, then its contribution moves to the right-hand side
        qd_all[:, ARM_JOINTS:], qdd_all[:, ARM_JOINTS:] = platform[1], platform[2]
    steps = np.append(np.diff(np.asarray(plan.t, float)), 0.0)
    tolerance = (settings.position_tolerance ** 2, settings.orientation_tolerance ** 2)
    q = robot.home.copy()  # warm start of the first point: the description's home configuration
    for k in range(count):
        if platform is not None:
            q[ARM_JOINTS:] = platform[0][k]
        limit = settings.max_iterations if k > 0 else settings.first_point_iterations
        for iteration in range(limit + 1):  # the last pass only checks the last step
            rotation, position, jacobian = robot.relative_pose_and_jacobian(q)
            error = _pose_error(rotation, position, plan.rotation[k], plan.position[k])
            if error[:3] @ error[:3] < tolerance[0] and error[3:] @ error[3:] < tolerance[1]:
                break
            if iteration == limit:
                raise PlanningError(f"unreachable {_describe(plan, k)}: inverse kinematics did not converge in {limit} "
                                    f"iterations (residual {np.linalg.norm(error[:3]) * 1e3:.3g} mm, {np.linalg.norm(error[3:]):.3g} rad)")
            step = np.linalg.lstsq(jacobian[:, :ARM_JOINTS], error, rcond=None)[0]
            if k == 0:  # the first point starts far from the solution: damp the Newton step
                step *= min(1.0, 0.2 / max(np.abs(step).max(), 1e-300))
            q[:ARM_JOINTS] += step
        try:
            inverse = np.linalg.inv(jacobian[:, :ARM_JOINTS])
        except np.linalg.LinAlgError:
            raise PlanningError(f"singular configuration at {_describe(plan, k)}: the arm Jacobian is not invertible") from None
        qd, qdd = qd_all[k], qdd_all[k]
        platform_part = jacobian[:, ARM_JOINTS:]
        qd[:ARM_JOINTS] = inverse @ (twists[k] - platform_part @ qd[ARM_JOINTS:])
        qdd[:ARM_JOINTS] = inverse @ (accels[k] - robot.relative_bias_acceleration(q, qd) - platform_part @ qdd[ARM_JOINTS:])
        q_all[k], jacobians[k] = q, jacobian[:, :ARM_JOINTS]
        q = q + qd * steps[k] + 0.5 * qdd * steps[k] ** 2  # warm start of the next sample
    singular_values = np.linalg.svd(jacobians, compute_uv=False)
    condition = singular_values[:, 0] / np.maximum(singular_values[:, -1], 1e-300)
    above = np.flatnonzero(condition > settings.max_condition)
    if above.size:  # checked before the motion: a near-singular spike would otherwise look like a branch jump
        raise PlanningError(f"near-singular configuration at {_describe(plan, int(above[0]))}: Jacobian condition number "
                            f"{condition[above[0]]:.3g} > {settings.max_condition:.3g}")
    _check_motion(robot, plan, q_all, settings)
    return JointTrajectory(robot.joint_names, np.asarray(plan.t, float), q_all, qd_all, qdd_all), condition


def _check_motion(robot: RobotModel, plan: Plan, q: np.ndarray, settings: IKSettings) -> None:
    """Branch jumps (a joint moving more than max_joint_step between samples) and joint limits, first offender."""
    jumps = np.abs(np.diff(q, axis=0)) > settings.max_joint_step
    if jumps.any():
        k, joint = np.argwhere(jumps)[0]
        raise PlanningError(f"branch jump at {_describe(plan, k + 1)}: {robot.joint_names[joint]} moved "
                            f"{q[k + 1, joint] - q[k, joint]:.4g} in one sample (limit {settings.max_joint_step})")
    outside = (q < robot.lower_limits) | (q > robot.upper_limits)
    if outside.any():
        k, joint = np.argwhere(outside)[0]
        raise PlanningError(f"joint limit violated at {_describe(plan, k)}: {robot.joint_names[joint]} = {q[k, joint]:.4f} "
                            f"outside [{robot.lower_limits[joint]:.4f}, {robot.upper_limits[joint]:.4f}]")


def _platform_motion(robot: RobotModel, plan: Plan, redundancy: RedundancySettings) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Prescribed platform (y_b, x_d) position, velocity, acceleration of the redundancy resolution, or None."""
    if robot.n_joints == ARM_JOINTS:
        return None
    share_y, share_x = redundancy.platform_share
    start = plan.position[0]
    shares = np.array([share_y, share_x])
    position = -shares * (plan.position[:, [1, 0]] - start[[1, 0]])
    return position, -shares * plan.velocity[:, [1, 0]], -shares * plan.acceleration[:, [1, 0]]
