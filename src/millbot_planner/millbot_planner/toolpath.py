"""The forming curve (tool path) in the jig frame d: one immutable type for every source (seed 002 Eqs. 17-21).

A ``ToolPath`` is an ordered list of N contact points p_i = (x_fi, y_fi, z_fi) in the jig frame [m]
(seed 002 Table 1, Eq. 19) with the unit surface normal n_i at each point (the z_f axis of the surface
frame, seed 004 §II.1; +z_d where the source gives none), plus per-segment data (segment i joins point i
and i+1): kind (rapid / approach / cut), programmed feed [m/s] and spindle speed [rpm, signed: + = M3
clockwise, − = M4, 0 = off]; NaN feed or spindle means "the time law's configured value".
Per-point flags: ``smooth_vertex`` (the curve is smooth through this point: interior samples of an arc or
of a sampled curve; False = a corner/junction to blend), ``stop_vertex`` (exact stop) and ``dwell`` [s].
``point_source[i]`` says where point i came from (file:line) for error messages.

CSV format (seed 002 Table 1), one point per line, ``#`` starts a comment line::

    point,x_mm,y_mm,z_mm,alpha_rad,beta_rad,eta_rad
    1,-65.0,-65.0,200.21,0.0123,-0.0081,0.0

* ``point`` (optional): 1, 2, ... in order.
* ``x_<u>, y_<u>, z_<u>`` (required), unit u = ``mm`` or ``m``.
* optional orientation, either Cardan angles ``alpha_<a>, beta_<a>, eta_<a>`` (a = ``rad`` or ``deg``,
  R = Rx(α)·Ry(β)·Rz(η), the project's convention) whose third column R·e_z is taken as the surface
  normal, or a normal ``nx, ny, nz`` (unitless, normalised on reading). The x axis of the frame always
  follows the path tangent (seed 002 §III-a), so only the normal of a given orientation is used.
* every segment is a cutting move at the configured feed; a point is a corner (blended by the time
  law) when the path turns there by more than ``smooth_angle`` (default 10°), otherwise the path is
  interpolated smoothly through it.
"""

from __future__ import annotations

import csv
import enum
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .frames import cardan_to_rotation, rotation_to_cardan, surface_frame

MIN_POINT_DISTANCE = 1e-9  # m: consecutive points closer than this are duplicates
DEFAULT_SMOOTH_ANGLE = math.radians(10.0)
_LENGTH_UNITS = {"mm": 1e-3, "m": 1.0}
_ANGLE_UNITS = {"rad": 1.0, "deg": math.pi / 180.0}


class ToolPathError(ValueError):
    """Invalid tool path input; the message names the source (file, line, column or point index)."""


class SegmentKind(enum.IntEnum):
    """What a segment of the path does: rapid positioning (G0), non-cutting approach/retract, cutting."""

    RAPID = 0
    APPROACH = 1
    CUT = 2


def _frozen(array: np.ndarray, dtype=float) -> np.ndarray:
    out = np.array(array, dtype=dtype)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class ToolPath:
    """Forming curve in the jig frame: points (N, 3) [m], unit normals (N, 3), segment/point data (seed 002 Eq. 20)."""

    points: np.ndarray
    normals: np.ndarray
    segment_kind: np.ndarray
    segment_feed: np.ndarray
    segment_spindle_rpm: np.ndarray
    smooth_vertex: np.ndarray
    stop_vertex: np.ndarray
    dwell: np.ndarray
    point_source: tuple[str, ...]
    source: str = "<memory>"

    def __post_init__(self) -> None:
        points = np.asarray(self.points, dtype=float)
        n = len(points) if points.ndim == 2 else -1
        if points.ndim != 2 or points.shape[1] != 3:
            raise ToolPathError(f"{self.source}: points must have shape (N, 3), got {points.shape}")
        if n < 2:
            raise ToolPathError(f"{self.source}: a tool path needs at least 2 points, got {n}")
        if len(self.point_source) != n:
            raise ToolPathError(f"{self.source}: point_source has {len(self.point_source)} entries for {n} points")
        expected = {
            "normals": (n, 3),
            "segment_kind": (n - 1,),
            "segment_feed": (n - 1,),
            "segment_spindle_rpm": (n - 1,),
            "smooth_vertex": (n,),
            "stop_vertex": (n,),
            "dwell": (n,),
        }
        for name, shape in expected.items():
            if np.shape(getattr(self, name)) != shape:
                raise ToolPathError(
                    f"{self.source}: {name} must have shape {shape}, got {np.shape(getattr(self, name))}"
                )
        normals = np.asarray(self.normals, dtype=float)
        for name, values in (("point", points), ("normal", normals)):
            bad = np.flatnonzero(~np.isfinite(values).all(axis=1))
            if bad.size:
                raise ToolPathError(f"{self.point_source[bad[0]]}: {name} {bad[0]} is not finite: {values[bad[0]]}")
        bad = np.flatnonzero(np.abs(np.linalg.norm(normals, axis=1) - 1.0) > 1e-9)
        if bad.size:
            raise ToolPathError(f"{self.point_source[bad[0]]}: normal {bad[0]} is not a unit vector: {normals[bad[0]]}")
        gaps = np.linalg.norm(np.diff(points, axis=0), axis=1)
        bad = np.flatnonzero(gaps < MIN_POINT_DISTANCE)
        if bad.size:
            i = int(bad[0])
            raise ToolPathError(
                f"{self.point_source[i + 1]}: point {i + 1} duplicates the previous point "
                f"({self.point_source[i]}) at {points[i]} m"
            )
        kinds = np.asarray(self.segment_kind)
        if not np.isin(kinds, [k.value for k in SegmentKind]).all():
            raise ToolPathError(f"{self.source}: unknown segment kind in {np.unique(kinds)}")
        feed = np.asarray(self.segment_feed, dtype=float)
        bad = np.flatnonzero(feed <= 0)
        if bad.size:
            raise ToolPathError(
                f"{self.point_source[bad[0] + 1]}: segment {bad[0]} feed must be > 0, got {feed[bad[0]]}"
            )
        dwell = np.asarray(self.dwell, dtype=float)
        if not (np.isfinite(dwell).all() and (dwell >= 0).all()):
            raise ToolPathError(f"{self.source}: dwell times must be finite and >= 0")
        smooth = np.array(self.smooth_vertex, dtype=bool)
        smooth[[0, -1]] = False
        stop = np.array(self.stop_vertex, dtype=bool) | (dwell > 0)
        object.__setattr__(self, "points", _frozen(points))
        object.__setattr__(self, "normals", _frozen(normals))
        object.__setattr__(self, "segment_kind", _frozen(kinds, np.int8))
        object.__setattr__(self, "segment_feed", _frozen(feed))
        object.__setattr__(self, "segment_spindle_rpm", _frozen(self.segment_spindle_rpm))
        object.__setattr__(self, "smooth_vertex", _frozen(smooth & ~stop, bool))
        object.__setattr__(self, "stop_vertex", _frozen(stop, bool))
        object.__setattr__(self, "dwell", _frozen(dwell))
        object.__setattr__(self, "point_source", tuple(self.point_source))

    def prefix(self, length: float) -> ToolPath:
        """The points up to the first one at arc length >= ``length`` (the whole path if it is shorter)."""
        cumulative = np.concatenate(([0.0], np.cumsum(self.segment_lengths)))
        count = int(min(np.searchsorted(cumulative, length) + 1, self.n_points))
        if count >= self.n_points:
            return self
        count = max(count, 2)
        point, segment = slice(0, count), slice(0, count - 1)
        return ToolPath(
            self.points[point],
            self.normals[point],
            self.segment_kind[segment],
            self.segment_feed[segment],
            self.segment_spindle_rpm[segment],
            self.smooth_vertex[point],
            self.stop_vertex[point],
            self.dwell[point],
            self.point_source[point],
            self.source,
        )

    @property
    def n_points(self) -> int:
        """Number of points N."""
        return len(self.points)

    @property
    def segment_lengths(self) -> np.ndarray:
        """Chord lengths |p_{i+1} − p_i| (N−1,) [m]."""
        return np.linalg.norm(np.diff(self.points, axis=0), axis=1)

    def chord_tangents(self) -> np.ndarray:
        """Unit tangent estimate at each point (N, 3): mean of the adjacent unit chord directions."""
        chords = np.diff(self.points, axis=0)
        chords /= np.linalg.norm(chords, axis=1, keepdims=True)
        tangents = np.vstack((chords[:1], chords[:-1] + chords[1:], chords[-1:]))
        small = np.linalg.norm(tangents, axis=1) < 1e-9  # a reversal: take the incoming chord
        tangents[small] = np.vstack((chords[:1], chords))[small]
        return tangents / np.linalg.norm(tangents, axis=1, keepdims=True)

    def surface_frames(self) -> np.ndarray:
        """Surface frames (N, 3, 3) at the points: z = normal, x = chord tangent projected ⟂ z (seed 004 Eq. 5)."""
        zeros = np.zeros((self.n_points, 3))
        return surface_frame((self.chord_tangents(), zeros, zeros), (self.normals, zeros, zeros))[0]


def make_toolpath(
    points: np.ndarray,
    normals: np.ndarray | None = None,
    *,
    kind: SegmentKind | np.ndarray = SegmentKind.CUT,
    feed: float | np.ndarray = math.nan,
    spindle_rpm: float | np.ndarray = math.nan,
    smooth_vertex: np.ndarray | None = None,
    source: str = "<memory>",
    point_source: tuple[str, ...] | None = None,
) -> ToolPath:
    """ToolPath with defaults: normals +z, one kind/feed/spindle for every segment, no smooth vertices, no stops."""
    points = np.asarray(points, dtype=float)
    n = len(points)
    normals = np.tile([0.0, 0.0, 1.0], (n, 1)) if normals is None else np.asarray(normals, dtype=float)
    return ToolPath(
        points=points,
        normals=normals,
        segment_kind=np.broadcast_to(np.asarray(kind, dtype=np.int8), (max(n - 1, 0),)),
        segment_feed=np.broadcast_to(np.asarray(feed, dtype=float), (max(n - 1, 0),)),
        segment_spindle_rpm=np.broadcast_to(np.asarray(spindle_rpm, dtype=float), (max(n - 1, 0),)),
        smooth_vertex=np.zeros(n, bool) if smooth_vertex is None else smooth_vertex,
        stop_vertex=np.zeros(n, bool),
        dwell=np.zeros(n),
        point_source=point_source if point_source is not None else tuple(f"{source}: point {i}" for i in range(n)),
        source=source,
    )


def concatenate(paths: list[ToolPath], source: str | None = None) -> ToolPath:
    """Join paths end to start (the first point of each later path must equal the last point of the previous one)."""
    first = paths[0]
    parts = {
        name: [np.asarray(getattr(first, name))]
        for name in ("points", "normals", "smooth_vertex", "stop_vertex", "dwell")
    }
    segments = {
        name: [np.asarray(getattr(first, name))] for name in ("segment_kind", "segment_feed", "segment_spindle_rpm")
    }
    point_source = list(first.point_source)
    for path in paths[1:]:
        previous_end = parts["points"][-1][-1]
        if np.linalg.norm(path.points[0] - previous_end) > MIN_POINT_DISTANCE:
            raise ToolPathError(
                f"{path.point_source[0]}: path does not start where the previous one ends ({previous_end} m)"
            )
        parts["stop_vertex"][-1] = parts["stop_vertex"][-1].copy()
        parts["stop_vertex"][-1][-1] |= path.stop_vertex[0]
        parts["dwell"][-1] = parts["dwell"][-1].copy()
        parts["dwell"][-1][-1] += path.dwell[0]
        for name in parts:
            parts[name].append(np.asarray(getattr(path, name))[1:])
        for name in segments:
            segments[name].append(np.asarray(getattr(path, name)))
        point_source.extend(path.point_source[1:])
    joined = {name: np.concatenate(values) for name, values in {**parts, **segments}.items()}
    return ToolPath(
        **joined, point_source=tuple(point_source), source=source or " + ".join(dict.fromkeys(p.source for p in paths))
    )


# --------------------------------------------------------------------------------------------------- CSV
def _parse_header(columns: list[str], where: str) -> tuple[dict[str, tuple[int, float]], str]:
    """Map axis/angle names to (column index, unit factor); returns (map, orientation kind)."""
    found: dict[str, tuple[int, float]] = {}
    for index, raw in enumerate(columns):
        name = raw.strip().lower()
        base, _, unit = name.rpartition("_")
        if name == "point":
            key, factor = "point", 1.0
        elif name in ("nx", "ny", "nz"):
            key, factor = name, 1.0
        elif base in ("x", "y", "z") and unit in _LENGTH_UNITS:
            key, factor = base, _LENGTH_UNITS[unit]
        elif base in ("alpha", "beta", "eta") and unit in _ANGLE_UNITS:
            key, factor = base, _ANGLE_UNITS[unit]
        else:
            raise ToolPathError(
                f"{where}, column {index + 1}: unknown column '{raw.strip()}' (expected point, "
                f"x_mm|x_m, y_*, z_*, alpha_rad|alpha_deg, beta_*, eta_*, or nx, ny, nz)"
            )
        if key in found:
            raise ToolPathError(
                f"{where}, column {index + 1}: column '{raw.strip()}' repeats '{columns[found[key][0]].strip()}'"
            )
        found[key] = (index, factor)
    for axis in ("x", "y", "z"):
        if axis not in found:
            raise ToolPathError(f"{where}: missing column '{axis}_mm' (or '{axis}_m')")
    groups = {"angles": ("alpha", "beta", "eta"), "normal": ("nx", "ny", "nz")}
    present = [kind for kind, names in groups.items() if any(k in found for k in names)]
    for kind in present:
        missing = [k for k in groups[kind] if k not in found]
        if missing:
            raise ToolPathError(f"{where}: {kind} columns incomplete, missing {missing}")
    if len(present) > 1:
        raise ToolPathError(f"{where}: give either Cardan angles or a normal, not both")
    return found, (present[0] if present else "none")


def read_csv(path: str | Path, smooth_angle: float = DEFAULT_SMOOTH_ANGLE) -> ToolPath:
    """Load a seed 002 Table 1 style CSV (format in the module docstring) into a ToolPath in SI units."""
    path = Path(path)
    rows: list[tuple[int, list[str]]] = []
    with path.open(newline="") as handle:
        for line_number, row in enumerate(csv.reader(handle), start=1):
            if not row or not "".join(row).strip() or row[0].lstrip().startswith("#"):
                continue
            rows.append((line_number, row))
    if not rows:
        raise ToolPathError(f"{path}: empty file (no header line)")
    header_line, header = rows[0]
    columns, orientation = _parse_header(header, f"{path}:{header_line}")
    values = {key: [] for key in columns}
    sources = []
    for line_number, row in rows[1:]:
        where = f"{path}:{line_number}"
        if len(row) != len(header):
            raise ToolPathError(f"{where}: {len(row)} fields, the header has {len(header)}")
        for key, (index, factor) in columns.items():
            text = row[index].strip()
            try:
                number = float(text)
            except ValueError:
                raise ToolPathError(
                    f"{where}, column {index + 1} '{header[index].strip()}': not a number: '{text}'"
                ) from None
            if not math.isfinite(number):
                raise ToolPathError(
                    f"{where}, column {index + 1} '{header[index].strip()}': value must be finite, got '{text}'"
                )
            values[key].append(number * factor)
        sources.append(where)
        if "point" in values and values["point"][-1] != len(sources):
            raise ToolPathError(
                f"{where}, column {columns['point'][0] + 1} 'point': expected {len(sources)}, "
                f"got {row[columns['point'][0]].strip()}"
            )
    if len(sources) < 2:
        raise ToolPathError(f"{path}: a tool path needs at least 2 points, found {len(sources)}")
    points = np.column_stack([values[a] for a in ("x", "y", "z")])
    if orientation == "angles":
        normals = cardan_to_rotation(np.column_stack([values[a] for a in ("alpha", "beta", "eta")]))[:, :, 2]
    elif orientation == "normal":
        normals = np.column_stack([values[a] for a in ("nx", "ny", "nz")])
        norms = np.linalg.norm(normals, axis=1)
        if (norms < 1e-9).any():
            bad = int(np.argmax(norms < 1e-9))
            raise ToolPathError(f"{sources[bad]}: normal (nx, ny, nz) is zero")
        normals = normals / norms[:, None]
    else:
        normals = None
    gaps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    if (gaps < MIN_POINT_DISTANCE).any():
        i = int(np.argmax(gaps < MIN_POINT_DISTANCE))
        raise ToolPathError(f"{sources[i + 1]}: point {i + 2} duplicates the previous point ({sources[i]})")
    chords = np.diff(points, axis=0) / gaps[:, None]
    turn = np.arccos(np.clip(np.einsum("ij,ij->i", chords[:-1], chords[1:]), -1.0, 1.0))
    smooth = np.concatenate(([False], turn < smooth_angle, [False]))
    return make_toolpath(points, normals, smooth_vertex=smooth, source=str(path), point_source=tuple(sources))


def write_csv(toolpath: ToolPath, path: str | Path, unit: str = "mm") -> None:
    """Write points and Cardan angles of the surface frames (seed 002 Table 1) in ``unit`` (mm or m)."""
    if unit not in _LENGTH_UNITS:
        raise ToolPathError(f"write_csv: unit must be 'mm' or 'm', got '{unit}'")
    factor = _LENGTH_UNITS[unit]
    angles = rotation_to_cardan(toolpath.surface_frames())
    with Path(path).open("w", newline="") as handle:
        handle.write(f"# millbot tool path in the jig frame d (seed 002 Table 1); source: {toolpath.source}\n")
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(["point", f"x_{unit}", f"y_{unit}", f"z_{unit}", "alpha_rad", "beta_rad", "eta_rad"])
        for i, (point, angle) in enumerate(zip(toolpath.points / factor, angles), start=1):
            writer.writerow([i, *(f"{v:.17g}" for v in point), *(f"{a:.17g}" for a in angle)])


__all__ = [
    "MIN_POINT_DISTANCE",
    "SegmentKind",
    "ToolPath",
    "ToolPathError",
    "concatenate",
    "make_toolpath",
    "read_csv",
    "write_csv",
]
