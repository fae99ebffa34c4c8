"""Mechanistic milling force model of seed 000 Eqs. 21-26 (seed 004 Eqs. 24-26), one compiled kernel (numba).

Frames and signs
----------------
* Model frame == the feed frame, which is the tool frame E of seed 000: x_E along the feed (tangent to the tool
  path), z_E along the tool axis pointing out of the part (tip -> shank), y_E = z_E x x_E.  Heights z are
  measured from the tip.  (When the planner holds the tool at a fixed heading, millbot_dynamics.cutting_load
  maps this frame to the tool frame.)
* The cutter turns clockwise seen from the shank (spindle M03, right-hand cutter): angular velocity
  -Omega z_E.  The spindle angle theta(t) = Omega t (seed 000 Eq. 24) therefore grows in the cutter's turning
  sense; at theta = 0 the tip of flute 1 points along +y_E.
* Flute i (1..Z), disk at height z: immersion theta_i(z) = theta + theta_pi - psi(z), theta_pi = (1 - i) 2 pi / Z
  (Eq. 24), chip a = S_z sin(theta_i) sin(kappa) (Eq. 26), chip width db = dz / sin(kappa), so a db = S_z sin(theta_i)
  dz;
  dF_u = K_uc a db + K_ue dS (Eq. 25) with dS the unwound edge length (dz on a flat flute, R dkappa on the ball).
* Returned wrench: force and moment the WORKPIECE EXERTS ON THE TOOL (F_c, M_c of seed 000 Eq. 13), in E,
  moments about the tool axis through O_E (the tool tip).  On the 8-DOF system the opposite wrench
  F_r = -F_c, M_r = -M_c acts on the platform/workpiece (Eq. 13).  Mz = sum r(z) dF_t > 0 resists the
  cutter's (negative) rotation; radial and axial forces meet the axis and give no Mz.
* Eq. 23 rotation (element -> E): dFx = -cos(t) dFt - sin(t) (sin(k) dFr + cos(k) dFa),
  dFy = sin(t) dFt - cos(t) (sin(k) dFr + cos(k) dFa), dFz = cos(k) dFr - sin(k) dFa.
  Seed 000 prints the third row as (0, -cos k, -sin k); with that row the matrix is not orthogonal (the
  r and a columns have dot product 2 sin k cos k).  The row used here is the orthogonal one of the
  ball-end model the seed cites (Lee & Altintas; Engin & Altintas): the edge normal force dF_r pushes the
  tool away from the part (+z on the ball), the axial force of a right-hand helix pulls it into the part
  (-z).  For the flat end mill (kappa = pi/2) both rows agree: dFz = -dFa.

Implementation: every element force is affine in s = sin(theta_i) and c = cos(theta_i), so the wrench is
a fixed linear map of the per-element basis [s c, c, s^2, s, 1] (masked by engagement); the map
(``weights``) is built once per (tool, coefficients, cut).  ``CuttingModel`` is immutable; ``_element_forces``
evaluates it at any number of angles in one compiled loop over the engaged elements (numba: 2.4 us per angle on the
seed-000 tool where the numpy version with reused buffers took 47 us; the sums are taken in another order than
numpy's matrix product, so results move by a few ulps).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numba
import numpy as np

from .coefficients import Coefficients
from .cut import Cut
from .tools import Tool

DEFAULT_DISKS = 40  # disks per axial region (flat flute, or ball + cylinder)
_BASIS = 5  # s*c, c, s^2, s, engaged
_TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, nogil=True)
def _element_forces(angles, offsets, entry, exit_, weights, out):  # pragma: no cover - compiled
    """out[m] = Fx, Fy, Fz, Mz at spindle angle angles[m]: the engaged elements' basis times ``weights``."""
    elements = offsets.size
    for m in range(angles.size):
        fx = fy = fz = mz = 0.0
        for i in range(elements):
            phi = (angles[m] + offsets[i]) % _TWO_PI  # theta_i(z), Eq. 24
            if phi < entry[i] or phi > exit_[i]:
                continue
            s, c = math.sin(phi), math.cos(phi)
            basis = (s * c, c, s * s, s, 1.0)
            for b in range(_BASIS):
                row = b * elements + i
                fx += basis[b] * weights[row, 0]
                fy += basis[b] * weights[row, 1]
                fz += basis[b] * weights[row, 2]
                mz += basis[b] * weights[row, 3]
        out[m, 0], out[m, 1], out[m, 2], out[m, 3] = fx, fy, fz, mz


@dataclass(frozen=True, eq=False)
class CuttingModel:
    """Precomputed element data of seed 000 Eqs. 21-26 for one tool, coefficient set and cut."""

    flutes: int
    offsets: np.ndarray  # (Z*K,) theta_pi - psi(z_k), flute-major
    entry: np.ndarray  # (Z*K,) immersion where each element enters the cut (inf: never)
    exit: np.ndarray  # (Z*K,) immersion where it leaves
    weights: np.ndarray  # (5*Z*K, 4) basis -> (Fx, Fy, Fz, Mz)

    @classmethod
    def build(cls, tool: Tool, coefficients: Coefficients, cut: Cut, disks: int = DEFAULT_DISKS) -> CuttingModel:
        """Element geometry, engagement and the basis->wrench map for tool, coefficients and cut."""
        d = tool.disks(cut.axial_depth, disks)
        entry, exit_ = cut.immersion_limits(tool.radius, d.radius)
        sin_k, cos_k = np.sin(d.axial_immersion), np.cos(d.axial_immersion)
        k = coefficients
        chip = cut.feed_per_tooth * d.thickness  # a db / sin(theta_i)
        cut_t, edge_t = k.tangential_cutting * chip, k.tangential_edge * d.edge_length
        # horizontal push towards the axis (sin k dFr + cos k dFa) and axial component (cos k dFr - sin k dFa)
        cut_u = chip * (k.radial_cutting * sin_k + k.axial_cutting * cos_k)
        edge_u = d.edge_length * (k.radial_edge * sin_k + k.axial_edge * cos_k)
        cut_z = chip * (k.radial_cutting * cos_k - k.axial_cutting * sin_k)
        edge_z = d.edge_length * (k.radial_edge * cos_k - k.axial_edge * sin_k)
        zero = np.zeros_like(chip)
        per_disk = np.array(
            [  # [basis, output, disk]
                [-cut_t, -cut_u, zero, zero],  # s c
                [-edge_t, -edge_u, zero, zero],  # c
                [-cut_u, cut_t, zero, zero],  # s^2
                [-edge_u, edge_t, cut_z, d.radius * cut_t],  # s
                [zero, zero, edge_z, d.radius * edge_t],  # engaged
            ]
        )
        z = tool.flutes
        weights = np.tile(per_disk.transpose(0, 2, 1), (1, z, 1)).reshape(_BASIS * z * d.height.size, 4)
        pitch = (1.0 - np.arange(1, z + 1)) * _TWO_PI / z  # theta_pi of Eq. 24
        model = cls(
            flutes=z,
            offsets=(pitch[:, None] - d.lag[None, :]).ravel(),
            entry=np.tile(entry, z),
            exit=np.tile(exit_, z),
            weights=weights,
        )
        model.force_at(0.0)  # numba loads (or compiles) the kernel now, not at a node's first step
        return model

    @property
    def tooth_period(self) -> float:
        """Spindle angle between two flutes, 2 pi / Z (rad)."""
        return _TWO_PI / self.flutes

    def forces(self, spindle_angles: np.ndarray) -> np.ndarray:
        """(N, 4) array of Fx, Fy, Fz, Mz (N, N m) in E at spindle angles theta (rad), Eqs. 21-23."""
        angles = np.atleast_1d(np.asarray(spindle_angles, dtype=float))
        if angles.ndim != 1:
            raise ValueError(f"CuttingModel.forces: spindle_angles must be a scalar or 1-D, got shape {angles.shape}")
        out = np.empty((angles.size, 4))
        _element_forces(angles, self.offsets, self.entry, self.exit, self.weights, out)
        return out

    def force_at(self, spindle_angle: float) -> np.ndarray:
        """(4,) Fx, Fy, Fz, Mz at one spindle angle, Eqs. 21-23."""
        out = np.empty((1, 4))
        _element_forces(np.array([spindle_angle], dtype=float), self.offsets, self.entry, self.exit, self.weights, out)
        return out[0]

    def wrench_at(self, spindle_angle: float) -> np.ndarray:
        """(6,) [Fx, Fy, Fz, 0, 0, Mz] in E at one spindle angle (the plant's path, seed 000 Eq. 13; Mx = My = 0)."""
        fx, fy, fz, mz = self.force_at(spindle_angle)
        return np.array([fx, fy, fz, 0.0, 0.0, mz])


@functools.lru_cache(maxsize=64)
def cutting_model(tool: Tool, coefficients: Coefficients, cut: Cut) -> CuttingModel:
    """Cached model for equal (tool, coefficients, cut) triples (immutable: safe to share)."""
    return CuttingModel.build(tool, coefficients, cut)


def tool_forces(tool: Tool, coefficients: Coefficients, cut: Cut, spindle_angles: np.ndarray) -> np.ndarray:
    """(N, 4) Fx, Fy, Fz, Mz on the tool in frame E at spindle angles theta (rad): seed 000 Eqs. 21-26."""
    return cutting_model(tool, coefficients, cut).forces(spindle_angles)


def tool_forces_at(tool: Tool, coefficients: Coefficients, cut: Cut, spindle_angle: float) -> np.ndarray:
    """(4,) Fx, Fy, Fz, Mz at a single spindle angle: the fast path of ``tool_forces`` (seed 000 Eqs. 21-26)."""
    return cutting_model(tool, coefficients, cut).force_at(spindle_angle)


def cutting_wrench(tool: Tool, coefficients: Coefficients, cut: Cut, spindle_angle: float, engaged: bool) -> np.ndarray:
    """[Fx, Fy, Fz, Mx, My, Mz] the workpiece exerts on the tool in E (seed 000 Eq. 13); zero when not engaged.

    Mx = My = 0: seed 000 §6 and seed 004 §V ignore the small tilting moments of the cutting forces.
    """
    return cutting_model(tool, coefficients, cut).wrench_at(spindle_angle) if engaged else np.zeros(6)
