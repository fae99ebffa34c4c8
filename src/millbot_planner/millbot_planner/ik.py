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

Every sample is solved in order by warm-started Newton iterations (q + q̇Δt + ½q̈Δt² from the previous sample; the
home configuration, with damped steps, for sample 0) in one compiled kernel (``ik_kernels.solve_path``), which also
computes q̇, q̈ and the Jacobian condition numbers; the first sample that fails is named in the error.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from millbot_dynamics import RobotModel
from millbot_dynamics.trajectory import JointWaypoints

from .ik_kernels import ARM_JOINTS, SINGULAR, UNREACHABLE, robot_geometry, solve_path
from .timelaw import Plan, describe_sample

CHECK_ROWS = 65536  # samples checked at once (bounds the temporaries of the motion checks)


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
    """Tolerances and failure bounds of the solver."""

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
            raise ValueError(
                f"ik.max_iterations and first_point_iterations must be >= 1, got {self.max_iterations}, "
                f"{self.first_point_iterations}"
            )


@dataclass(frozen=True)
class PathStart:
    """Where a part of a path starts (``solve_part``): the solved sample before it (its row 0: q, q̇, q̈, condition
    number), the condition numbers' warm-start basis, the whole path's first position (the platform's reference)."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    condition: float
    basis: np.ndarray
    origin: np.ndarray


@dataclass(frozen=True)
class SolvedPart:
    """A solved path or part of one: waypoints, Jacobian condition numbers, and where the next part starts."""

    trajectory: JointWaypoints
    condition: np.ndarray
    end: PathStart


def solve_joint_trajectory(
    robot: RobotModel, plan: Plan, settings: IKSettings = IKSettings()
) -> tuple[JointWaypoints, np.ndarray]:
    """(q(t), q̇(t), q̈(t), Jacobian condition numbers) for a planned tool motion (Plan, jig frame, SI)."""
    solved = solve_part(robot, plan, settings)
    return solved.trajectory, solved.condition


def solve_part(
    robot: RobotModel, plan: Plan, settings: IKSettings = IKSettings(), start: PathStart | None = None
) -> SolvedPart:
    """``solve_joint_trajectory`` of a plan or, from ``start`` (the ``end`` of the part before), of the next part of
    one (TimeLaw.sample: it starts at the sample the part before ends with): the same values as the path solved
    whole. Errors name the first failing sample of the part (describe_sample)."""
    count = len(plan.t)
    t = np.asarray(plan.t, float)
    q, qd, qdd = (np.zeros((count, robot.n_joints)) for _ in range(3))
    origin = plan.position[0] if start is None else start.origin
    platform = _platform_motion(robot, plan, settings.redundancy, origin)
    if platform is not None:  # the prescribed platform motion; its contribution moves to the right-hand side
        q[:, ARM_JOINTS:], qd[:, ARM_JOINTS:], qdd[:, ARM_JOINTS:] = platform
    condition, residual = np.empty(count), np.zeros(2)
    basis = np.eye(ARM_JOINTS) if start is None else start.basis.copy()
    if start is not None:
        q[0], qd[0], qdd[0], condition[0] = start.q, start.qd, start.qdd, start.condition
    outcome, k = solve_path(
        *robot_geometry(robot).arrays,
        t,
        *(np.ascontiguousarray(values, float) for values in (plan.rotation, plan.position)),
        *(np.ascontiguousarray(values, float) for values in (plan.velocity, plan.angular_velocity)),
        *(np.ascontiguousarray(values, float) for values in (plan.acceleration, plan.angular_acceleration)),
        robot.home,
        np.array([settings.position_tolerance, settings.orientation_tolerance]),
        np.array([settings.max_iterations, settings.first_point_iterations], np.int64),
        0 if start is None else 1,
        q,
        qd,
        qdd,
        condition,
        residual,
        basis,
    )
    if outcome == UNREACHABLE:
        limit = settings.max_iterations if plan.first + k > 0 else settings.first_point_iterations
        raise PlanningError(
            f"unreachable {describe_sample(plan, k)}: inverse kinematics did not converge in {limit} iterations "
            f"(residual {residual[0] * 1e3:.3g} mm, {residual[1]:.3g} rad)"
        )
    if outcome == SINGULAR:
        raise PlanningError(f"singular configuration at {describe_sample(plan, k)}: the arm Jacobian is not invertible")
    above = np.flatnonzero(condition > settings.max_condition)
    if above.size:  # checked before the motion: a near-singular spike would otherwise look like a branch jump
        raise PlanningError(
            f"near-singular configuration at {describe_sample(plan, int(above[0]))}: Jacobian condition number "
            f"{condition[above[0]]:.3g} > {settings.max_condition:.3g}"
        )
    _check_motion(robot, plan, q, settings)
    end = PathStart(q[-1].copy(), qd[-1].copy(), qdd[-1].copy(), float(condition[-1]), basis, origin)
    return SolvedPart(JointWaypoints(robot.joint_names, t, q, qd, qdd), condition, end)


def _check_motion(robot: RobotModel, plan: Plan, q: np.ndarray, settings: IKSettings) -> None:
    """Branch jumps (a joint moving more than max_joint_step between samples) and joint limits, first offender."""
    jump = _first_offender(
        len(q) - 1, lambda rows: np.abs(np.diff(q[rows.start : rows.stop + 1], axis=0)) > settings.max_joint_step
    )
    if jump is not None:
        k, joint = jump
        raise PlanningError(
            f"branch jump at {describe_sample(plan, k + 1)}: {robot.joint_names[joint]} moved "
            f"{q[k + 1, joint] - q[k, joint]:.4g} in one sample (limit {settings.max_joint_step})"
        )
    outside = _first_offender(len(q), lambda rows: (q[rows] < robot.lower_limits) | (q[rows] > robot.upper_limits))
    if outside is not None:
        k, joint = outside
        raise JointLimitError(
            f"joint limit violated at {describe_sample(plan, k)}: {robot.joint_names[joint]} = {q[k, joint]:.4f} "
            f"outside [{robot.lower_limits[joint]:.4f}, {robot.upper_limits[joint]:.4f}]",
            joint,
        )


def _first_offender(count: int, offends: Callable[[slice], np.ndarray]) -> tuple[int, int] | None:
    """(sample, joint) of the first True of ``offends`` (rows, n) over samples 0..count − 1, CHECK_ROWS at a time."""
    for start in range(0, count, CHECK_ROWS):
        found = np.argwhere(offends(slice(start, min(start + CHECK_ROWS, count))))
        if found.size:
            return start + int(found[0, 0]), int(found[0, 1])
    return None


def _platform_motion(
    robot: RobotModel, plan: Plan, redundancy: RedundancySettings, start: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Prescribed platform (y_b, x_d) position, velocity, acceleration of the redundancy resolution, or None; ``start``:
    the tool's first position in the whole path."""
    if robot.n_joints == ARM_JOINTS:
        return None
    share_y, share_x = redundancy.platform_share
    shares = np.array([share_y, share_x])
    position = -shares * (plan.position[:, [1, 0]] - start[[1, 0]])
    return position, -shares * plan.velocity[:, [1, 0]], -shares * plan.acceleration[:, [1, 0]]
