"""Rotations of the tool path: Cardan angles and the surface frame x_f y_f z_f (seed 002 §III-a, seed 004 Eqs. 1-5).

Cardan convention of the project (same as ``millbot_dynamics.transforms.cardan_rotation`` used for 6A_E):
R(α, β, η) = Rx(α)·Ry(β)·Rz(η), angles in rad.

Surface frame (tool frame E must coincide with it, seed 004 Eq. 5): z = unit surface normal (out of the
part), x = unit path heading projected onto the tangent plane (x ⟂ z exactly), y = z × x. The functions
below also return the first and second derivatives of that frame with respect to a curve parameter u from
the derivatives of the (not necessarily unit) heading h(u) and normal n(u), vectorised over K points stored
component first ((3, K): every operation runs over rows of K numbers), ``surface_frame`` over (K, 3).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from millbot_dynamics.transforms import cross


def cardan_to_rotation(angles: np.ndarray) -> np.ndarray:
    """R = Rx(α)·Ry(β)·Rz(η) for angles (..., 3) → (..., 3, 3) (seed 002 Eq. 4, seed 004 Eq. 4)."""
    angles = np.asarray(angles, dtype=float)
    ca, cb, ce = np.cos(angles[..., 0]), np.cos(angles[..., 1]), np.cos(angles[..., 2])
    sa, sb, se = np.sin(angles[..., 0]), np.sin(angles[..., 1]), np.sin(angles[..., 2])
    rows = (
        (cb * ce, -cb * se, sb),
        (ca * se + sa * sb * ce, ca * ce - sa * sb * se, -sa * cb),
        (sa * se - ca * sb * ce, sa * ce + ca * sb * se, ca * cb),
    )
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def rotation_to_cardan(rotation: np.ndarray) -> np.ndarray:
    """Inverse of ``cardan_to_rotation``: (..., 3, 3) → (α, β, η) with β ∈ [−π/2, π/2] (η = 0 at gimbal lock)."""
    rotation = np.asarray(rotation, dtype=float)
    beta = np.arcsin(np.clip(rotation[..., 0, 2], -1.0, 1.0))
    locked = np.abs(rotation[..., 0, 2]) > 1.0 - 1e-12
    alpha = np.where(
        locked,
        np.arctan2(rotation[..., 2, 1], rotation[..., 1, 1]),
        np.arctan2(-rotation[..., 1, 2], rotation[..., 2, 2]),
    )
    eta = np.where(locked, 0.0, np.arctan2(-rotation[..., 0, 1], rotation[..., 0, 0]))
    return np.stack((alpha, beta, eta), axis=-1)


def vee(matrix: np.ndarray) -> np.ndarray:
    """Axial vector of the skew part of (..., 3, 3): vee(S) with S = [w]×."""
    return 0.5 * np.stack(
        (
            matrix[..., 2, 1] - matrix[..., 1, 2],
            matrix[..., 0, 2] - matrix[..., 2, 0],
            matrix[..., 1, 0] - matrix[..., 0, 1],
        ),
        axis=-1,
    )


def norm(v: np.ndarray) -> np.ndarray:
    """|v| of component-first vectors (3, …): √((v₀² + v₁²) + v₂²), the sums of np.linalg.norm over a (…, 3) row."""
    return np.sqrt((v[0] * v[0] + v[1] * v[1]) + v[2] * v[2])


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a·b of component-first vectors (3, …), summed (a₀b₀ + a₂b₂) + a₁b₁ as np.einsum sums two contiguous (…, 3)
    rows (the frames' former row layout: same bits)."""
    return (a[0] * b[0] + a[2] * b[2]) + a[1] * b[1]


def dot_in_order(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a·b of component-first vectors summed (a₀b₀ + a₁b₁) + a₂b₂, as np.einsum sums a strided (…, 3) row."""
    return (a[0] * b[0] + a[1] * b[1]) + a[2] * b[2]


def matrices(columns: np.ndarray) -> np.ndarray:
    """(K, 3, 3) C-contiguous matrices of component-first ones (3, 3, K)."""
    return np.ascontiguousarray(columns.transpose(2, 0, 1))


def _normalized(v: np.ndarray, v1: np.ndarray, v2: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit vector e = v/|v| and its first two derivatives from those of v (from v = r e), component first."""
    r = norm(v)
    e = v / r
    r1 = dot(e, v1)
    e1 = (v1 - r1 * e) / r
    r2 = dot(e1, v1) + dot(e, v2)
    e2 = (v2 - r2 * e - 2.0 * r1 * e1) / r
    return e, e1, e2


def surface_axes(
    heading: tuple[np.ndarray, np.ndarray, np.ndarray],
    normal: tuple[np.ndarray, np.ndarray, np.ndarray],
    heading_dot: Callable[[np.ndarray, np.ndarray], np.ndarray] = dot,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """R = [x y z] with z = n/|n|, x = unit(h − (h·z)z), y = z × x, and dR/du, d²R/du² (seed 002 §III-a).

    ``heading`` and ``normal`` are (value, first, second derivative) triples of component-first vectors (3, K)
    (broadcastable); the three results are (3, 3, K): [i, j, k] = component i of axis j at point k. The products
    h·z are summed by ``heading_dot`` (``dot_in_order`` for a heading that came as a strided row).
    """
    z, z1, z2 = _normalized(*normal)
    h, h1, h2 = heading
    hz = heading_dot(h, z)
    hz1 = heading_dot(h1, z) + heading_dot(h, z1)
    hz2 = heading_dot(h2, z) + 2.0 * heading_dot(h1, z1) + heading_dot(h, z2)
    p = h - hz * z
    p1 = h1 - hz1 * z - hz * z1
    p2 = h2 - hz2 * z - 2.0 * hz1 * z1 - hz * z2
    x, x1, x2 = _normalized(p, p1, p2)
    y = cross(z, x)
    y1 = cross(z1, x) + cross(z, x1)
    y2 = cross(z2, x) + 2.0 * cross(z1, x1) + cross(z, x2)
    return np.stack((x, y, z), axis=1), np.stack((x1, y1, z1), axis=1), np.stack((x2, y2, z2), axis=1)


def surface_frame(
    heading: tuple[np.ndarray, np.ndarray, np.ndarray], normal: tuple[np.ndarray, np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``surface_axes`` for (value, first, second derivative) triples of (K, 3) arrays: R, R', R'' (K, 3, 3)."""
    columns = [tuple(np.asarray(v, float).T for v in triple) for triple in (heading, normal)]
    return tuple(matrices(axes) for axes in surface_axes(*columns))


def axis_angle_rotation(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues rotation exp(angle·[axis]×) for a unit axis (3,) and angles (K,) → (K, 3, 3)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    angle = np.asarray(angle, dtype=float)[..., None, None]
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def rotation_log(rotation: np.ndarray) -> tuple[np.ndarray, float]:
    """(unit axis, angle ∈ [0, π]) of a rotation matrix (3, 3); axis = +z for the identity."""
    axial = vee(rotation)  # sin(angle)·axis
    angle = float(np.arctan2(np.linalg.norm(axial), (np.trace(rotation) - 1.0) / 2.0))
    if angle < 1e-12:
        return np.array([0.0, 0.0, 1.0]), 0.0
    if angle > np.pi - 1e-6:  # axis from the symmetric part R + I = 2 k kᵀ
        column = int(np.argmax(np.diag(rotation)))
        axis = rotation[:, column] + np.eye(3)[column]
        return axis / np.linalg.norm(axis), angle
    return axial / np.linalg.norm(axial), angle
