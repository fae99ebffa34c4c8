"""The tool path a G-code front end builds, move by move, in the jig frame (SI); shared by both interpreters.

A front end (the built-in strict interpreter, ``gcode``; LinuxCNC's reference interpreter, ``linuxcnc``) turns
its moves into jig-frame points and calls ``line``/``arc``/``stop``/``dwell``; ``toolpath`` then flags the
vertices of CAM tessellations smooth and returns the ToolPath.

Air cuts: a feed move with the spindle stopped (test programs, dry runs) plans as a non-cutting move
(SegmentKind.APPROACH: no cutting load) and the first such line is logged once as a warning; with
``GCodeSettings.strict`` it is an error naming the line, as it was before air cuts were accepted.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from .gcode_settings import GCodeSettings
from .toolpath import MIN_POINT_DISTANCE, SegmentKind, ToolPath, ToolPathError

LOG = logging.getLogger("millbot.gcode")
# A chain of short moves within this angle of the tool axis (LinuxCNC's short_segments_0.001.ngc: 1,000 steps of
# 0.001" in Z) is not smoothed: the tool frame's heading follows the tangent, undefined along the axis.
MIN_OFF_AXIS = math.radians(10.0)


class GCodeError(ToolPathError):
    """Invalid or unsupported G-code; the message names the file, line and word."""


@dataclass
class PathBuilder:
    """Vertices and per-segment data of a tool path under construction (jig frame, SI)."""

    settings: GCodeSettings  # chord tolerance, tessellation limits, strict (air cuts refused)
    points: list = field(default_factory=list)
    normals: list = field(default_factory=list)
    sources: list = field(default_factory=list)
    kinds: list = field(default_factory=list)
    feeds: list = field(default_factory=list)
    spindles: list = field(default_factory=list)
    linear: list = field(default_factory=list)
    smooth: list = field(default_factory=list)
    stops: list = field(default_factory=list)
    dwells: list = field(default_factory=list)
    pending_dwell: float = 0.0
    first_air_cut: str | None = None

    def feed_kind(self, spindle_rpm: float, where: str, word: str) -> SegmentKind:
        """CUT with the spindle turning; else an air cut (APPROACH, warned once), or an error when ``strict``."""
        if spindle_rpm != 0:
            return SegmentKind.CUT
        if self.settings.strict:
            raise GCodeError(
                f"{where}: word '{word}': cutting move with the spindle stopped (program S and M3/M4 first)"
            )
        if self.first_air_cut is None:
            self.first_air_cut = where
            LOG.warning(f"{where}: feed move with the spindle stopped: planned as an air cut (no cutting load)")
        return SegmentKind.APPROACH

    def line(
        self,
        point: np.ndarray,
        normal: np.ndarray,
        where: str,
        kind: SegmentKind,
        feed: float,
        spindle_rpm: float,
        smooth: bool = False,
        linear: bool = False,
    ) -> None:
        """A straight move to ``point`` (a zero-length move adds no point)."""
        if self.points and np.linalg.norm(point - self.points[-1]) < MIN_POINT_DISTANCE:
            return
        if self.points:
            self.kinds.append(kind)
            self.feeds.append(feed)
            self.spindles.append(spindle_rpm)
            self.linear.append(linear)
        self.points.append(np.asarray(point, float))
        self.normals.append(np.asarray(normal, float))
        self.sources.append(where)
        self.smooth.append(smooth)
        self.stops.append(False)
        self.dwells.append(self.pending_dwell if len(self.points) == 1 else 0.0)

    def arc(
        self,
        end: np.ndarray,
        centre: np.ndarray,
        axis: np.ndarray,
        clockwise: bool,
        normal: np.ndarray,
        where: str,
        kind: SegmentKind,
        feed: float,
        spindle_rpm: float,
        extra_turns: int = 0,
    ) -> None:
        """A circular (helical when the end leaves the start's plane ⊥ ``axis``) move from the last point about
        ``centre``, seen counter-clockwise from ``axis``'s + side unless ``clockwise``, with sagitta ≤ the chord
        tolerance; the radius blends linearly from the start's to the end's. Equal start and end: a full circle."""
        start = self.points[-1]
        axis = np.asarray(axis, float) / np.linalg.norm(axis)
        radial0 = start - centre - np.dot(start - centre, axis) * axis
        r0 = float(np.linalg.norm(radial0))
        if r0 < MIN_POINT_DISTANCE:
            raise GCodeError(f"{where}: arc radius is zero")
        e1 = radial0 / r0
        e2 = np.cross(axis, e1)
        radial1 = end - centre - np.dot(end - centre, axis) * axis
        r1 = float(np.linalg.norm(radial1))
        phi1 = math.atan2(float(np.dot(radial1, e2)), float(np.dot(radial1, e1)))
        sweep = (-phi1 if clockwise else phi1) % (2 * math.pi)
        if sweep < 1e-12:
            sweep = 2 * math.pi
        sweep += 2 * math.pi * extra_turns
        h0, h1 = float(np.dot(start - centre, axis)), float(np.dot(end - centre, axis))
        step = 2.0 * math.acos(max(1.0 - self.settings.chord_tolerance / r0, -1.0))
        count = max(4, math.ceil(sweep / step))
        sign = -1.0 if clockwise else 1.0
        for k in range(1, count + 1):
            w = k / count
            phi = sign * sweep * w
            radius = r0 + (r1 - r0) * w
            point = end if k == count else centre + radius * (math.cos(phi) * e1 + math.sin(phi) * e2)
            if k < count:
                point = point + (h0 + (h1 - h0) * w) * axis
            self.line(point, normal, where, kind, feed, spindle_rpm, smooth=k < count)
        self.smooth[-1] = False

    def stop(self) -> None:
        """Exact stop at the last point (tool change, G61, dwell)."""
        if self.points:
            self.stops[-1] = True

    def dwell(self, seconds: float) -> None:
        """Exact stop and dwell at the last point (before the first point: dwell there when it comes)."""
        if self.points:
            self.stops[-1] = True
            self.dwells[-1] += seconds
        else:
            self.pending_dwell += seconds

    def toolpath(self, source: str) -> ToolPath:
        """The ToolPath built so far (at least two points), tessellated G1 chains flagged smooth."""
        if len(self.points) < 2:
            raise GCodeError(f"{source}: the program moves through fewer than 2 known positions")
        points, feeds, spindles = np.array(self.points), np.array(self.feeds), np.array(self.spindles, float)
        smooth = np.array(self.smooth) | self._tessellated(points, np.array(self.linear), feeds, spindles)
        return ToolPath(
            points=points,
            normals=np.array(self.normals),
            segment_kind=np.array(self.kinds, np.int8),
            segment_feed=feeds,
            segment_spindle_rpm=spindles,
            smooth_vertex=smooth,
            stop_vertex=np.array(self.stops),
            dwell=np.array(self.dwells),
            point_source=tuple(self.sources),
            source=source,
        )

    def _tessellated(self, points: np.ndarray, linear: np.ndarray, feed: np.ndarray, spindle: np.ndarray) -> np.ndarray:
        """Vertices between two short G1 moves (≤ smooth_max_segment, ≥ MIN_OFF_AXIS off the tool axis) turning by
        ≤ smooth_max_angle with equal feed and spindle: a CAM tessellation of a smooth curve, interpolated smoothly
        instead of blended."""
        smooth = np.zeros(len(points), bool)
        if len(points) < 3:
            return smooth
        chords = np.diff(points, axis=0)
        lengths = np.linalg.norm(chords, axis=1)
        directions = chords / lengths[:, None]
        turn = np.arccos(np.clip(np.einsum("ij,ij->i", directions[:-1], directions[1:]), -1.0, 1.0))
        short = lengths <= self.settings.smooth_max_segment
        normals = np.array(self.normals)
        off_axis = np.abs(np.einsum("ij,ij->i", directions, normals[1:])) < math.cos(MIN_OFF_AXIS)
        smooth[1:-1] = (
            linear[:-1]
            & linear[1:]
            & short[:-1]
            & short[1:]
            & off_axis[:-1]
            & off_axis[1:]
            & (turn <= self.settings.smooth_max_angle)
            & (feed[:-1] == feed[1:])
            & (spindle[:-1] == spindle[1:])
        )
        return smooth
