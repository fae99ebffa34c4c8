"""Part surfaces z = f(x, y) in the jig frame and their outward normals (seed 004 §II.1, seed 000 §6 Fig. 8).

The tool path lies on the surface; the surface frame's z_f axis is the unit normal
n = (−f_x, −f_y, 1)/√(1 + f_x² + f_y²), pointing out of the part (up, +z_d side).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Plane:
    """Plane z = z0 + slope_x·x + slope_y·y (jig frame, m)."""

    z0: float = 0.0
    slope_x: float = 0.0
    slope_y: float = 0.0

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """f(x, y) [m]."""
        return self.z0 + self.slope_x * np.asarray(x, float) + self.slope_y * np.asarray(y, float)

    def gradient(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(∂f/∂x, ∂f/∂y)."""
        shape = np.broadcast(np.asarray(x), np.asarray(y)).shape
        return np.full(shape, self.slope_x), np.full(shape, self.slope_y)


@dataclass(frozen=True)
class GaussianBump:
    """Mold-like patch z = base_z + amplitude·exp(−(x−x_c)²/(2σx²) − (y−y_c)²/(2σy²)) (jig frame, m)."""

    base_z: float
    amplitude: float
    sigma_x: float
    sigma_y: float
    centre: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if self.sigma_x <= 0 or self.sigma_y <= 0:
            raise ValueError(f"GaussianBump: sigma_x and sigma_y must be > 0, got {self.sigma_x}, {self.sigma_y}")

    def _bump(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        u = (np.asarray(x, float) - self.centre[0]) / self.sigma_x
        v = (np.asarray(y, float) - self.centre[1]) / self.sigma_y
        return self.amplitude * np.exp(-0.5 * (u * u + v * v)), u, v

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """f(x, y) [m]."""
        return self.base_z + self._bump(x, y)[0]

    def gradient(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(∂f/∂x, ∂f/∂y)."""
        bump, u, v = self._bump(x, y)
        return -bump * u / self.sigma_x, -bump * v / self.sigma_y

    def max_tilt(self) -> float:
        """Largest angle between the normal and +z [rad] (slope h/σ·e^{−1/2} at one σ from the centre)."""
        return float(np.arctan(self.amplitude / min(self.sigma_x, self.sigma_y) * np.exp(-0.5)))


def drape(surface: Plane | GaussianBump, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lay plan-view points (K, 2) on the surface: contact points (K, 3) and outward unit normals (K, 3)."""
    xy = np.asarray(xy, dtype=float)
    x, y = xy[:, 0], xy[:, 1]
    fx, fy = surface.gradient(x, y)
    normals = np.column_stack((-fx, -fy, np.ones_like(x)))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return np.column_stack((x, y, surface.height(x, y))), normals
