"""Homogeneous transforms used by the description: DH rows and Cardan poses (seed 004 Eqs. 6, 9, 11)."""

from __future__ import annotations

import numpy as np


def rot_x(angle: float) -> np.ndarray:
    """Rotation about x by ``angle`` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> np.ndarray:
    """Rotation about y by ``angle`` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> np.ndarray:
    """Rotation about z by ``angle`` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def cardan_rotation(angles: np.ndarray) -> np.ndarray:
    """Cardan angles (α, β, η) → R = Rx(α)·Ry(β)·Rz(η) (seed 004 Table 2 / seed 002 Eq. 4)."""
    alpha, beta, eta = angles
    return rot_x(alpha) @ rot_y(beta) @ rot_z(eta)


def cardan_pose(xyz: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """4×4 pose Trans(xyz)·Rx(α)·Ry(β)·Rz(η) (seed 004 Eqs. 9 and 11)."""
    pose = np.eye(4)
    pose[:3, :3] = cardan_rotation(angles)
    pose[:3, 3] = xyz
    return pose


def dh_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Standard DH matrix {}^{i-1}A_i = Rz(θ)·Tz(d)·Tx(a)·Rx(α) (seed 004 Eq. 6)."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """u × v over axis 0 (component-first vectors, any trailing shape), with np.cross's products and differences."""
    out = np.empty(np.broadcast_shapes(np.shape(u), np.shape(v)))
    out[0], out[1], out[2] = u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]
    return out
