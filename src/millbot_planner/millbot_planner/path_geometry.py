"""Curvature-continuous geometric trajectory P(s), R(s) of a tool path (seed 002 §III-a, seed 004 Eq. 5).

A ``ToolPath`` is split into *runs* between exact stops (path ends, stop/dwell vertices, spindle changes,
reversals sharper than ``cusp_angle``, between chords or between sections' end tangents: ``build_runs``).
Inside a run the points are grouped into *sections* between corner
vertices: a section of two points is a straight line, a longer one a quintic smoothing spline (C⁴) through
its n points within ``fit_tolerance`` RMS, ends held (chord-length parameter; an interpolant of degree
n − 1 below 6 points; e.g. a discretised arc, a CAM tessellation or a curve sampled on the surface). Each corner is
replaced by a degree-7 Hermite blend that matches
position, tangent, curvature vector and P''' (and the frame's first and second derivatives) of both
neighbours, so the composite curve is C³ in arc length: acceleration and jerk are continuous at finite
speed, and so is the angular acceleration. For straight neighbours meeting at a deflection θ the blend
starts and ends at distance d from the corner, with end speed λ = d(1 + cos θ/2), and passes the corner
at δ = d·sin(θ/2)(21 − 11 cos(θ/2))/32, so d is chosen from the corner tolerance δ.

Tool frame along the curve: z = unit surface normal (interpolated like the points), x = unit heading
projected ⟂ z, y = z × x. The heading is the path tangent (so x = unit tangent wherever the path lies in
the tangent plane, seed 002 §III-a) except on straight moves along the tool axis (plunge, retract) where
the tangent gives no heading: there the heading turns smoothly (quintic smoothstep, about the normal)
from the heading before to the heading after the move, and the blends next to such moves interpolate
the frame (Hermite, C²) instead of following the tangent.

Every piece returns analytic arc-length derivatives: P', P'', P''' and R, R', R''.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import BSpline, make_interp_spline, make_splprep

from .frames import dot, norm, surface_axes
from .toolpath import ToolPath, ToolPathError

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)  # the arc-length table's intervals
_GL4_X, _GL4_W = np.polynomial.legendre.leggauss(4)  # a part of one table interval (u_of_s)
_HEADING_FREE = 1e-6  # |tangent projected ⟂ normal| below this: a move along the tool axis
_Triple = tuple[np.ndarray, np.ndarray, np.ndarray]

_HERMITE_DEGREE = 7
_DERIVATIVES = 4  # value and three derivatives at each end of a blend


def _factorial_power(k: np.ndarray, order: int) -> np.ndarray:
    """k (k−1) … (k−order+1): the coefficient of d^order/du^order u^k."""
    out = np.ones_like(k, dtype=float)
    for m in range(order):
        out = out * (k - m)
    return out


def _powers(u: np.ndarray, orders: int) -> list[np.ndarray]:
    """d^m/du^m of (u^0 … u^7) for m = 0 … orders − 1, shape (K, 8) each (the powers u^j taken once)."""
    k = np.arange(_HERMITE_DEGREE + 1)
    power = np.asarray(u, float)[:, None] ** k
    return [_factorial_power(k, m) * np.where(k >= m, power[:, np.maximum(k - m, 0)], 0.0) for m in range(orders)]


# Hermite coefficients: polynomial coefficients = _HERMITE @ [q(0), q'(0), q''(0), q'''(0), q(1), q'(1), q''(1),
# q'''(1)]
_HERMITE = np.linalg.inv(np.vstack([basis for end in (0.0, 1.0) for basis in _powers(np.array([end]), _DERIVATIVES)]))


@dataclass(frozen=True)
class GeometrySettings:
    """Corner blending (tolerance δ at the corner [m], largest blend half-length [m], share of a section a blend may
    use, reversal angle) and the RMS deviation allowed to the section splines (points [m], normals)."""

    corner_tolerance: float = 1e-4
    max_blend_distance: float = 2e-3
    blend_share: float = 0.45
    cusp_angle: float = math.radians(135.0)
    fit_tolerance: float = 1e-7
    normal_fit_tolerance: float = 1e-7

    def __post_init__(self) -> None:
        for name in ("corner_tolerance", "max_blend_distance", "fit_tolerance", "normal_fit_tolerance"):
            if not (getattr(self, name) > 0 and math.isfinite(getattr(self, name))):
                raise ValueError(f"geometry.{name} must be > 0, got {getattr(self, name)}")
        if not 0 < self.blend_share < 0.5:
            raise ValueError(f"geometry.blend_share must be in (0, 0.5), got {self.blend_share}")
        if not 0 < self.cusp_angle < math.radians(150.0):
            raise ValueError(f"geometry.cusp_angle must be in (0, 150°), got {math.degrees(self.cusp_angle)}°")


@dataclass(frozen=True)
class CurveSample:
    """Arc-length derivatives of the curve and frame at K points, component first: P, P', P'', P''' (3, K);
    R, R', R'' (3, 3, K), [i, j, k] = component i of the frame's axis j (x, y, z) at point k (``frames.matrices``)."""

    P: np.ndarray
    P1: np.ndarray
    P2: np.ndarray
    P3: np.ndarray
    R: np.ndarray
    R1: np.ndarray
    R2: np.ndarray


class _Piece:
    """A parametric curve piece u ∈ [u0, u1] with an arc-length table; subclasses give local derivatives."""

    def __init__(self, u0: float, u1: float, subdivisions: int) -> None:
        self.u0, self.u1 = float(u0), float(u1)
        self._u_nodes = np.linspace(self.u0, self.u1, subdivisions + 1)
        self._s_nodes = np.r_[0.0, np.cumsum(self._integral(self._u_nodes[:-1], self._u_nodes[1:]))]
        self._node_speeds = self._speed(self._u_nodes)
        self.length = float(self._s_nodes[-1])

    def local(self, u: np.ndarray) -> tuple[tuple[np.ndarray, ...], _Triple, _Triple]:
        """((P, P_u, P_uu, P_uuu), (h, h_u, h_uu), (n, n_u, n_uu)) at parameters u, component first (3, K)."""
        raise NotImplementedError

    def _speed(self, u: np.ndarray) -> np.ndarray:
        return norm(self.local(u)[0][1])

    def _integral(
        self, a: np.ndarray, b: np.ndarray, rule: tuple[np.ndarray, np.ndarray] = (_GL_X, _GL_W)
    ) -> np.ndarray:
        """∫_a^b |P_u| du by Gauss–Legendre (8 points unless ``rule`` says otherwise; vectorised over intervals)."""
        points, weights = rule
        half, mid = 0.5 * (b - a), 0.5 * (b + a)
        nodes = mid[:, None] + half[:, None] * points[None, :]
        return half * (self._speed(nodes.ravel()).reshape(nodes.shape) @ weights)

    def u_of_s(self, s: np.ndarray) -> np.ndarray:
        """Parameter at arc length s from the piece start: cubic Hermite guess from the table (u and du/ds =
        1/|P_u| at the nodes), then one Newton step on s(u) − s = 0, its integral over part of one table
        interval by 4-point Gauss–Legendre (measured on the default path and cam_pocket.ngc: positions within
        2e-13 m of two Newton steps with the 8-point rule; planning the default path's first 30 s: 1.37 s
        instead of 2.05 s)."""
        s = np.clip(np.asarray(s, float), 0.0, self.length)
        k = np.clip(np.searchsorted(self._s_nodes, s, side="right") - 1, 0, len(self._s_nodes) - 2)
        width = self._s_nodes[k + 1] - self._s_nodes[k]
        x = (s - self._s_nodes[k]) / width
        x2, x3 = x * x, x * x * x
        u = (
            (2 * x3 - 3 * x2 + 1) * self._u_nodes[k]
            + (x3 - 2 * x2 + x) * width / self._node_speeds[k]
            + (-2 * x3 + 3 * x2) * self._u_nodes[k + 1]
            + (x3 - x2) * width / self._node_speeds[k + 1]
        )
        residual = self._s_nodes[k] + self._integral(self._u_nodes[k], u, (_GL4_X, _GL4_W)) - s
        return np.clip(u - residual / self._speed(u), self.u0, self.u1)

    def evaluate(self, s: np.ndarray) -> CurveSample:
        """Arc-length derivatives of position and frame at local arc lengths s (chain rule through u(s))."""
        u = self.u_of_s(s)
        (P, Pu, Puu, Puuu), heading, normal = self.local(u)
        sigma = norm(Pu)
        sigma1 = dot(Pu, Puu) / sigma
        sigma2 = (dot(Puu, Puu) + dot(Pu, Puuu)) / sigma - sigma1**2 / sigma
        u1 = 1.0 / sigma
        u2 = -sigma1 / sigma**3
        u3 = -sigma2 / sigma**4 + 3.0 * sigma1**2 / sigma**5
        R, Ru, Ruu = surface_axes(heading, normal)
        return CurveSample(
            P=P,
            P1=Pu * u1,
            P2=Puu * u1**2 + Pu * u2,
            P3=Puuu * u1**3 + 3 * Puu * u1 * u2 + Pu * u3,
            R=R,
            R1=Ru * u1,
            R2=Ruu * u1**2 + Ru * u2,
        )


class _Line(_Piece):
    """Straight piece a → b, u = arc length; normal interpolated linearly; heading = tangent or a smooth turn."""

    def __init__(
        self,
        a: np.ndarray,
        b: np.ndarray,
        na: np.ndarray,
        nb: np.ndarray,
        turn: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        self.a, self.na, self.nb = np.asarray(a, float), np.asarray(na, float), np.asarray(nb, float)
        chord = np.asarray(b, float) - self.a
        self.direction = chord / np.linalg.norm(chord)
        self.turn = turn
        if turn is not None:  # heading turns from h_in to h_out about the normal (module docstring)
            axis = self.na / np.linalg.norm(self.na)
            h_in, h_out = (h - np.dot(h, axis) * axis for h in turn)
            h_in = h_in / np.linalg.norm(h_in)
            self._axis_cross = np.cross(axis, h_in)
            self._h_in = h_in
            self._angle = math.atan2(float(np.dot(axis, np.cross(h_in, h_out))), float(np.dot(h_in, h_out)))
        super().__init__(0.0, float(np.linalg.norm(chord)), 1)

    def _speed(self, u: np.ndarray) -> np.ndarray:
        return np.ones_like(np.asarray(u, float))

    def u_of_s(self, s: np.ndarray) -> np.ndarray:
        return np.clip(np.asarray(s, float), 0.0, self.length)

    def local(self, u):
        u = np.asarray(u, float)
        zero = np.zeros((3, len(u)))
        P = self.a[:, None] + u * self.direction[:, None]
        Pu = np.broadcast_to(self.direction[:, None], P.shape)
        dn = (self.nb - self.na) / self.length
        normal = (self.na[:, None] + u * dn[:, None], np.broadcast_to(dn[:, None], P.shape), zero)
        if self.turn is None:
            return (P, Pu, zero, zero), (Pu, zero, zero), normal
        tau = u / self.length
        w = tau**3 * (10 - 15 * tau + 6 * tau**2)
        w1 = 30 * tau**2 * (1 - tau) ** 2 / self.length
        w2 = 60 * tau * (1 - tau) * (1 - 2 * tau) / self.length**2
        theta, theta1, theta2 = self._angle * w, self._angle * w1, self._angle * w2
        c, s = np.cos(theta), np.sin(theta)
        h_in, axis_cross = self._h_in[:, None], self._axis_cross[:, None]
        along, across = c * h_in + s * axis_cross, -s * h_in + c * axis_cross
        heading = (along, theta1 * across, theta2 * across - theta1**2 * along)
        return (P, Pu, zero, zero), heading, normal


class _Spline(_Piece):
    """Interpolating spline through section points (chord parameter), normals splined the same way; heading =
    tangent."""

    def __init__(self, position: BSpline, normal: BSpline, u0: float, u1: float, knots: int) -> None:
        self.position, self.normal = position, normal
        super().__init__(u0, u1, 4 * knots)

    def _speed(self, u: np.ndarray) -> np.ndarray:
        return norm(self.position(u, 1).T)

    def local(self, u):
        u = np.asarray(u, float)
        P = tuple(np.ascontiguousarray(self.position(u, order).T) for order in range(4))
        n = tuple(np.ascontiguousarray(self.normal(u, order).T) for order in range(3))
        return P, (P[1], P[2], P[3]), n

    def trimmed(self, s_start: float, s_end: float) -> _Spline:
        """The same spline restricted to arc lengths [s_start, s_end] from this piece's start."""
        u0, u1 = self.u_of_s(np.array([s_start, s_end]))
        knots = int(np.count_nonzero((self.position.t > u0) & (self.position.t < u1))) + 1
        return _Spline(self.position, self.normal, float(u0), float(u1), knots)


class _Blend(_Piece):
    """Degree-7 Hermite corner blend between end data of two pieces (module docstring), u ∈ [0, 1].

    Position matches up to P'''; normal and heading up to the second derivative (third set to zero), which
    keeps R, R', R'' continuous.
    """

    def __init__(self, a: CurveSample, b: CurveSample, scale: float, interpolate_heading: bool) -> None:
        zero = np.zeros(3)

        def coefficients(end_a, end_b):
            data = [value * scale**order for end in (end_a, end_b) for order, value in enumerate(end)]
            return _HERMITE @ np.stack(data)

        self._position = coefficients(
            (a.P[:, 0], a.P1[:, 0], a.P2[:, 0], a.P3[:, 0]), (b.P[:, 0], b.P1[:, 0], b.P2[:, 0], b.P3[:, 0])
        )
        self._normal = coefficients(
            (a.R[:, 2, 0], a.R1[:, 2, 0], a.R2[:, 2, 0], zero), (b.R[:, 2, 0], b.R1[:, 2, 0], b.R2[:, 2, 0], zero)
        )
        self._heading = (
            coefficients(
                (a.R[:, 0, 0], a.R1[:, 0, 0], a.R2[:, 0, 0], zero), (b.R[:, 0, 0], b.R1[:, 0, 0], b.R2[:, 0, 0], zero)
            )
            if interpolate_heading
            else None
        )
        super().__init__(0.0, 1.0, 32)

    def local(self, u):
        bases = _powers(u, _DERIVATIVES)  # (K, 8) each

        def values(coefficients: np.ndarray, orders: int) -> tuple[np.ndarray, ...]:
            return tuple(np.ascontiguousarray((basis @ coefficients).T) for basis in bases[:orders])

        P, n = values(self._position, _DERIVATIVES), values(self._normal, 3)
        return P, (P[1], P[2], P[3]) if self._heading is None else values(self._heading, 3), n


def blend_distance(deflection: float, tolerance: float) -> float:
    """Half-length d of a line–line blend that passes the corner at ``tolerance`` (module docstring)."""
    half = 0.5 * deflection
    return 32.0 * tolerance / (math.sin(half) * (21.0 - 11.0 * math.cos(half)))


@dataclass(frozen=True)
class PieceInfo:
    """Where a piece sits in the run and which ToolPath segments it carries (before/after ``split`` s)."""

    start: float
    length: float
    segment_before: int
    segment_after: int
    split: float


class RunGeometry:
    """C² composite curve of one run: pieces, their arc-length offsets and their ToolPath segments."""

    def __init__(self, pieces: list[_Piece], info: list[PieceInfo], first_point: int, last_point: int) -> None:
        self.pieces, self.info = pieces, info
        self.first_point, self.last_point = first_point, last_point
        self.starts = np.array([i.start for i in info])
        self.length = float(info[-1].start + info[-1].length)
        self._before = np.array([i.segment_before for i in info])
        self._after = np.array([i.segment_after for i in info])
        self._split = self.starts + np.array([i.split for i in info])

    def piece_index(self, s: np.ndarray) -> np.ndarray:
        """Index of the piece holding run arc length s."""
        return np.clip(np.searchsorted(self.starts, s, side="right") - 1, 0, len(self.pieces) - 1)

    def segment_at(self, s: np.ndarray) -> np.ndarray:
        """ToolPath segment index at run arc length s (blends switch at their middle)."""
        s = np.asarray(s, float)
        k = self.piece_index(s)
        return np.where(s < self._split[k], self._before[k], self._after[k])

    def evaluate(self, s: np.ndarray) -> CurveSample:
        """CurveSample at run arc lengths s (any order)."""
        s = np.asarray(s, float)
        k = self.piece_index(s)
        if (k == k[0]).all():  # one piece (most time-law chunks)
            return self.pieces[k[0]].evaluate(s - self.starts[k[0]])
        out = {name: np.empty((3, len(s))) for name in ("P", "P1", "P2", "P3")}
        out.update({name: np.empty((3, 3, len(s))) for name in ("R", "R1", "R2")})
        order = np.argsort(k, kind="stable")
        bounds = np.r_[0, np.cumsum(np.bincount(k, minlength=len(self.pieces)))]
        for index in np.flatnonzero(np.diff(bounds)):
            chosen = order[bounds[index] : bounds[index + 1]]
            sample = self.pieces[index].evaluate(s[chosen] - self.starts[index])
            for name in out:
                out[name][..., chosen] = getattr(sample, name)
        return CurveSample(**out)


def _fit(chord: np.ndarray, values: np.ndarray, tolerance: float, where: str) -> BSpline:
    """Quintic smoothing spline with RMS deviation ``tolerance`` (ends held), or an interpolant below 6 points.

    Interpolating rounded data (CAM output with 3-4 decimals) would turn the rounding into large third
    derivatives (jerk) of the path; the smoothing fit keeps them at the level of the underlying curve.
    FITPACK's warning that its iterations stopped short of the exact smoothing target is checked here
    instead: the fit is accepted if its weighted RMS deviation is within 1.5 × ``tolerance``.
    """
    count = len(chord)
    if count < 6:
        return make_interp_spline(chord, values, k=count - 1)
    weights = np.ones(count)
    weights[[0, -1]] = 1e3
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "error. the maximal number of iterations", RuntimeWarning)
        fitted, _ = make_splprep(values.T, u=chord, w=weights, k=5, s=count * tolerance**2)
    spline = BSpline(fitted.t, fitted.c, 5)
    deviation = math.sqrt(float(np.sum((weights[:, None] * (spline(chord) - values)) ** 2)) / count)
    if deviation > 1.5 * tolerance:
        raise ToolPathError(
            f"{where}: the smoothing spline through its {count} points deviates by RMS {deviation:.3g} "
            f"(> 1.5 × fit tolerance {tolerance:.3g})"
        )
    return spline


def _section_piece(path: ToolPath, first: int, last: int, settings: GeometrySettings) -> _Piece:
    points, normals = path.points[first : last + 1], path.normals[first : last + 1]
    if last - first == 1:
        return _Line(points[0], points[1], normals[0], normals[1])
    chord = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
    where = path.point_source[first]
    return _Spline(
        _fit(chord, points, settings.fit_tolerance, where),
        _fit(chord, normals, settings.normal_fit_tolerance, where),
        0.0,
        float(chord[-1]),
        len(chord) - 1,
    )


def _heading_free(piece: _Piece) -> bool:
    if not isinstance(piece, _Line):
        return False
    ends = [piece.na, piece.nb]
    return all(
        np.linalg.norm(piece.direction - np.dot(piece.direction, n) * n / np.dot(n, n)) < _HEADING_FREE for n in ends
    )


def _trim(piece: _Piece, start: float, end: float, turn) -> _Piece:
    """The piece without ``start`` at its beginning and ``end`` at its finish (arc lengths)."""
    if isinstance(piece, _Line):
        a = piece.a + start * piece.direction
        b = piece.a + (piece.length - end) * piece.direction
        na = piece.na + (piece.nb - piece.na) * start / piece.length
        nb = piece.na + (piece.nb - piece.na) * (piece.length - end) / piece.length
        return _Line(a, b, na, nb, turn)
    return piece.trimmed(start, piece.length - end)


def _end_tangent(piece: _Piece, at_end: bool) -> np.ndarray:
    """Unit tangent at the start or the end of a piece (no frame needed)."""
    tangent = piece.local(np.array([piece.u1 if at_end else piece.u0]))[0][1][:, 0]
    return tangent / np.linalg.norm(tangent)


def _axial_turns(sections: list[_Piece], free: list[bool], tangents: list) -> list:
    """(h_in, h_out) of every move along the tool axis (None elsewhere): consecutive axial moves form a
    group that turns once, on its longest move, from the tangent heading before the group to the one after."""
    turns: list = [None] * len(sections)
    j = 0
    while j < len(sections):
        if not free[j]:
            j += 1
            continue
        end = j
        while end + 1 < len(sections) and free[end + 1]:
            end += 1
        before = tangents[j - 1][1] if j > 0 else None
        after = tangents[end + 1][0] if end + 1 < len(sections) else None
        if before is None and after is None:  # only axial moves: jig x (or y) as heading
            normal = sections[j].na
            before = (
                np.array([1.0, 0.0, 0.0])
                if abs(normal[0]) < 0.9 * np.linalg.norm(normal)
                else np.array([0.0, 1.0, 0.0])
            )
        before = before if before is not None else after
        after = after if after is not None else before
        longest = max(range(j, end + 1), key=lambda i: sections[i].length)
        for i in range(j, end + 1):
            turns[i] = (before, after) if i == longest else ((before, before) if i < longest else (after, after))
        j = end + 1
    return turns


class CuspError(ToolPathError):
    """Sections' end tangents reverse by more than the cusp angle at path points ``vertices`` (``build_runs`` stops
    there)."""

    def __init__(self, message: str, vertices: list[int]) -> None:
        super().__init__(message)
        self.vertices = vertices


def build_runs(path: ToolPath, settings: GeometrySettings) -> list[RunGeometry]:
    """The runs of a path (``run_bounds``), each split again where its sections' end tangents reverse by more than
    the cusp angle: an arc's or an interpolated section's end tangent turns more than its last chord (LinuxCNC's
    Pasta.ngc: chords 134.3°, tangents 135.8°; tort.ngc: chords 85.4°, tangents 135.8°), and such a cusp is a stop,
    as on a machine. A run's sections do not depend on its other sections, so one split at all its cusps suffices."""
    runs: list[RunGeometry] = []
    for first, last in run_bounds(path, settings.cusp_angle):
        try:
            runs.append(build_run(path, first, last, settings))
        except CuspError as cusp:
            stops = [first, *cusp.vertices, last]
            runs += [build_run(path, a, b, settings) for a, b in zip(stops[:-1], stops[1:])]
    return runs


def build_run(path: ToolPath, first: int, last: int, settings: GeometrySettings) -> RunGeometry:
    """Composite C² curve over ToolPath points first..last (no stop inside), module docstring."""
    attributes = np.column_stack((path.segment_kind, path.segment_feed, path.segment_spindle_rpm))
    cuts = [first]
    for i in range(first + 1, last):
        same = np.array_equal(attributes[i - 1], attributes[i], equal_nan=True)
        if not (path.smooth_vertex[i] and same):
            cuts.append(i)
    cuts.append(last)
    sections = [_section_piece(path, a, b, settings) for a, b in zip(cuts[:-1], cuts[1:])]
    free = [_heading_free(p) for p in sections]
    tangents = [(_end_tangent(p, False), _end_tangent(p, True)) for p in sections]
    turns = _axial_turns(sections, free, tangents)
    # corners between sections
    trim = np.zeros((len(sections), 2))
    blends: list[tuple[float, float] | None] = []
    deflections = [
        math.acos(float(np.clip(np.dot(tangents[j][1], tangents[j + 1][0]), -1.0, 1.0)))
        for j in range(len(sections) - 1)
    ]
    cusps = [j for j, deflection in enumerate(deflections) if deflection > settings.cusp_angle]
    if cusps:
        raise CuspError(
            f"{path.point_source[cuts[cusps[0] + 1]]}: the path reverses by {math.degrees(deflections[cusps[0]]):.1f}° "
            f"(> cusp angle {math.degrees(settings.cusp_angle):.0f}°) without a stop",
            [cuts[j + 1] for j in cusps],
        )
    for j, deflection in enumerate(deflections):
        straight = isinstance(sections[j], _Line) and isinstance(sections[j + 1], _Line)
        if deflection < 1e-9 and straight and not (free[j] or free[j + 1]):
            blends.append(None)
            continue
        d = min(
            settings.max_blend_distance,
            settings.blend_share * sections[j].length,
            settings.blend_share * sections[j + 1].length,
            blend_distance(deflection, settings.corner_tolerance) if deflection > 1e-9 else math.inf,
        )
        trim[j, 1] = trim[j + 1, 0] = d
        blends.append((d, deflection))
    middles = [_trim(p, trim[j, 0], trim[j, 1], turns[j]) for j, p in enumerate(sections)]
    pieces: list[_Piece] = []
    info: list[PieceInfo] = []
    start = 0.0
    for j, piece in enumerate(middles):
        segment = cuts[j]  # the first segment of the section (attributes are equal inside a section)
        pieces.append(piece)
        info.append(PieceInfo(start, piece.length, segment, segment, 0.0))
        start += piece.length
        if j < len(blends) and blends[j] is not None:
            d, deflection = blends[j]
            a = piece.evaluate(np.array([piece.length]))
            b = middles[j + 1].evaluate(np.array([0.0]))
            blend = _Blend(a, b, d * (1.0 + math.cos(0.5 * deflection)), free[j] or free[j + 1])
            pieces.append(blend)
            info.append(PieceInfo(start, blend.length, segment, cuts[j + 1], 0.5 * blend.length))
            start += blend.length
    return RunGeometry(pieces, info, first, last)


def run_bounds(path: ToolPath, cusp_angle: float) -> list[tuple[int, int]]:
    """(first, last) point of each run: split at stop vertices, spindle changes and reversals > cusp_angle."""
    chords = np.diff(path.points, axis=0)
    chords /= np.linalg.norm(chords, axis=1, keepdims=True)
    turn = np.arccos(np.clip(np.einsum("ij,ij->i", chords[:-1], chords[1:]), -1.0, 1.0))
    spindle = path.segment_spindle_rpm
    changes = ~((spindle[:-1] == spindle[1:]) | (np.isnan(spindle[:-1]) & np.isnan(spindle[1:])))
    split = path.stop_vertex[1:-1] | changes | (turn > cusp_angle)
    cuts = [0, *(np.flatnonzero(split) + 1).tolist(), path.n_points - 1]
    return list(zip(cuts[:-1], cuts[1:]))
