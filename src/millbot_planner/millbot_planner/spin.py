"""The tool's turn about its own axis: a free coordinate for an axisymmetric cutter (seed 002 §III-a, seed 004 Eq. 5).

Seed 002 §III-a lays the tool frame E on the surface frame of the path: z_E on the surface normal, x_E on
the path tangent. A milling cutter is symmetric about z_E, so x_E only fixes the frame in which the cutting
model is written (x along the feed, seed 000 Eqs. 21–26). Following the tangent turns the tool once about
its axis per closed contour; on this robot the tool axis is x6 (6A_E), so the wrist joints wind up
(joint 4 leaves ±2π in the first rings of a pocket). ``ToolSpin.FIXED`` removes that turn:

    x_E = unit(h − (h·z_E) z_E),  y_E = z_E × x_E,  h = the feed direction x_F at the first sample,

the same surface frame construction with a constant heading h (``frames.surface_frame``). The feed frame
F of the seed (x_F on the tangent) then turns relative to the tool by the *feed heading*

    ψ = atan2(y_E·x_F, x_E·x_F)   (x_F = cos ψ x_E + sin ψ y_E),

which the cutting model takes into account (``millbot_dynamics.cutting_load``): the spindle turns relative
to E, so a tooth at θ from y_E is at θ + ψ from y_F; the wrench is computed in F at that angle and rotated by
Rz(ψ) into E. ψ is carried in plan_info as piecewise-linear breakpoints within ``HEADING_TOLERANCE``.
``ToolSpin.TANGENT`` keeps the seed's frame (ψ ≡ 0).

The time law bounds the angular velocity and acceleration of the tangent frame F; the fixed-heading frame
shares its tool axis but drops the turn about it. Its rates are not checked again: the turn of x_E grows
like cot(angle between h and z_E), at most about 5.7× F's tilt rate at the 10° limit. On the default path
its largest |ω| is 0.019 rad/s, against 1.87 rad/s for F, which is bounded at 2.0 rad/s.
"""

from __future__ import annotations

import dataclasses
import enum

import numpy as np

from millbot_dynamics.transforms import cross

from .frames import dot_in_order, matrices, norm, surface_axes, vee
from .timelaw import SAMPLE_CHUNK, Plan, describe_sample

HEADING_TOLERANCE = (
    1e-4  # rad (0.07 N of a 700 N force): largest deviation of the piecewise-linear ψ(t) from the sampled one
)
_MIN_HEADING_SINE = np.sin(np.radians(10.0))  # the heading must stay at least 10° off the tool axis


class ToolSpin(str, enum.Enum):
    """How the planned tool frame turns about the tool axis (module docstring)."""

    TANGENT = "tangent"
    FIXED = "fixed"


WIND_UP_HINT = (
    "x_E follows the path tangent (seed 002 §III-a), so every corner turns the tool about its axis "
    "and the wrist winds up; redundancy.tool_spin: fixed (millbot plan --tool-spin fixed) keeps the tool's heading"
)


class HeadingError(ValueError):
    """The fixed heading comes within 10° of the tool axis at some sample (the frame would be undefined)."""


def _fix_window(plan: Plan, heading: np.ndarray, window: slice, out: dict[str, np.ndarray]) -> None:
    """R, ω, ω̇ with x_E on the heading h and the wrapped ψ at the samples ``window`` (``fix_tool_heading``).

    z_E is the feed frame's: ż = ω × z, z̈ = ω̇ × z + ω × ż, component first (3, K).
    """
    feed_frame = plan.rotation[window]
    z = feed_frame[:, :, 2].T
    omega, alpha = plan.angular_velocity[window].T, plan.angular_acceleration[window].T
    z1 = cross(omega, z)
    z2 = cross(alpha, z) + cross(omega, z1)
    fixed = heading[:, None]
    sine = norm(cross(np.broadcast_to(fixed, z.shape), z))
    close = np.flatnonzero(sine < _MIN_HEADING_SINE)
    if close.size:
        where = describe_sample(plan, window.start + int(close[0]))
        raise HeadingError(
            f"fixed tool heading at {where}: the tool axis comes within "
            f"{np.degrees(np.arcsin(sine[close[0]])):.1f}° of the heading (limit 10°)"
        )
    zero = np.zeros((3, 1))
    axes = surface_axes((fixed, zero, zero), (z, z1, z2), heading_dot=dot_in_order)
    rotation, rate, second = (matrices(a) for a in axes)
    transpose = np.swapaxes(rotation, 1, 2)
    x_feed = feed_frame[:, :, 0]
    out["rotation"][window] = rotation
    out["angular_velocity"][window] = vee(rate @ transpose)
    out["angular_acceleration"][window] = vee(second @ transpose)
    out["feed_heading"][window] = np.arctan2(
        np.einsum("ki,ki->k", rotation[:, :, 1], x_feed), np.einsum("ki,ki->k", rotation[:, :, 0], x_feed)
    )


def fix_tool_heading(plan: Plan) -> Plan:
    """The plan with x_E held on the fixed heading h (module docstring) and the feed heading ψ(t) filled in.

    Angular velocity and acceleration follow from the frame's time derivatives: ω = vee(Ṙ Rᵀ), ω̇ = vee(R̈ Rᵀ) (the
    symmetric part [ω]² of R̈ Rᵀ drops out). Computed SAMPLE_CHUNK samples at a time.
    """
    return fix_part_heading(plan, plan.rotation[0, :, 0], 0.0)[0]


def fix_part_heading(plan: Plan, heading: np.ndarray, correction: float) -> tuple[Plan, float]:
    """``fix_tool_heading`` of a part of a plan (TimeLaw.sample) with the whole plan's heading h (x_F at its first
    sample) and the unwrapping ``correction`` of ψ at the part's first sample (0 for the first part): (the part, the
    correction at its last sample, for the next part, which starts there). The parts give the whole plan's values."""
    count = len(plan.t)
    out = {
        "rotation": np.empty((count, 3, 3)),
        "angular_velocity": np.empty((count, 3)),
        "angular_acceleration": np.empty((count, 3)),
        "feed_heading": np.empty(count),
    }
    for first in range(0, count, SAMPLE_CHUNK):
        _fix_window(plan, heading, slice(first, min(first + SAMPLE_CHUNK, count)), out)
    out["feed_heading"], correction = _unwrap(out["feed_heading"], correction, plan.first == 0)
    for value in out.values():
        value.setflags(write=False)
    return dataclasses.replace(plan, **out), correction


def _unwrap(psi: np.ndarray, correction: float, first_part: bool) -> tuple[np.ndarray, float]:
    """``np.unwrap(ψ)`` continued from ``correction`` (the sum of the 2π corrections up to ψ[0]), numpy's formula term
    for term, its cumulative sum carried across parts in the same order: (unwrapped ψ, the correction at ψ[-1])."""
    step = np.diff(psi)
    wrapped = np.mod(step + np.pi, 2.0 * np.pi) - np.pi
    np.copyto(wrapped, np.pi, where=(wrapped == -np.pi) & (step > 0))
    jumps = wrapped - step
    np.copyto(jumps, 0.0, where=np.abs(step) < np.pi)
    total = np.cumsum(np.r_[correction, jumps])
    unwrapped = psi + total
    if first_part:
        unwrapped[0] = psi[0]  # np.unwrap leaves the first sample as it is
    return unwrapped, float(total[-1])


def heading_breakpoints(t: np.ndarray, psi: np.ndarray, tolerance: float = HEADING_TOLERANCE) -> list[list[float]]:
    """[[t, ψ], …] whose linear interpolation stays within ``tolerance`` of ψ at every sample ([] if ψ ≡ 0).

    Ramer–Douglas–Peucker on the samples (vertical distance), iterative.
    """
    if not np.any(np.abs(psi) > tolerance):
        return []
    keep = np.zeros(len(t), bool)
    keep[[0, -1]] = True
    pending = [(0, len(t) - 1)]
    while pending:
        first, last = pending.pop()
        if last - first < 2:
            continue
        inner = slice(first + 1, last)
        line = psi[first] + (psi[last] - psi[first]) * (t[inner] - t[first]) / (t[last] - t[first])
        deviation = np.abs(psi[inner] - line)
        worst = int(np.argmax(deviation))
        if deviation[worst] > tolerance:
            split = first + 1 + worst
            keep[split] = True
            pending += [(first, split), (split, last)]
    return [[float(t[k]), float(psi[k])] for k in np.flatnonzero(keep)]
