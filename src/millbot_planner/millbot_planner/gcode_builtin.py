"""The built-in strict interpreter for a subset of RS274/NGC → ToolPath in the jig frame (``interpreter: builtin``).

LinuxCNC's reference interpreter (``gcode_linuxcnc``) is the default front end; this one needs nothing
installed and refuses, naming the line and the word, everything outside its subset. Both build the path with
``path_builder.PathBuilder`` and run the same tests on the subset they share. Why not a Python library: of
the Python G-code packages on PyPI, ``pygcode`` (last release 2017) is unmaintained, ``gcodeparser`` only splits
lines into (command, params) for 3-D-printer files without modal state, arcs,
units or any rejection of unknown words, and ``nc-gcode-interpreter`` targets Sinumerik dialect with a
Polars dependency. None rejects what it does not understand, which is the point here; the subset below
is small enough to interpret exactly.

Understood (upper or lower case, spaces anywhere, one block per line):
* motion G0 (rapid), G1, G2/G3 (arcs with I/J/K centre offsets or R radius; helical when the third axis
  moves; full circle when IJK-end equals start), modal; G80 cancels the motion mode.
* G17/G18/G19 arc plane ((X,Y), (Z,X), (Y,Z); G2 = clockwise seen from the plane normal's + side),
  G20/G21 inch/mm (default mm), G90/G91 absolute/incremental, G90.1/G91.1 arc centres absolute/incremental
  (default incremental), G94 feed per minute (the only feed mode).
* F feed [units/min], S spindle [rpm], M3/M4/M5 spindle cw/ccw/off, G4 P dwell [s] (exact stop + dwell),
  G61 exact stop at every move end, G64 [P] blending (the time law's corner tolerance applies, P ignored),
  T/M6 tool change (exact stop; the path is the tool tip, so the path does not change), G43 H/G49 tool
  length offset and G40 (no compensation active): no effect on the programmed tool-tip path,
  M7/M8/M9 coolant: no effect on the path, G54..G59 work offsets (placements of the program zero in the
  jig frame, ``GCodeSettings.work_offsets``; default G54 = the default part's origin at the surface top),
  N line numbers, an O program number alone on a line, ``( … )`` and ``; …`` comments, ``%`` tape marks,
  program end M2/M30 (only comments may follow; required unless ``require_program_end`` is False).

Rejected with ``GCodeError`` naming the line and the word: everything else, e.g. canned cycles G81–G89,
cutter compensation G41/G42, G28/G53/G92, inverse-time/per-rev feed G93/G95, parameters and expressions
(``#``, ``[``), subroutines and O-word control flow (M98/M99, ``O100 sub``), block delete ``/``, rotary
axes A/B/C, repeated words, two words of one modal group, axis words without a motion mode, a feed move
without a feed F, arcs with inconsistent radii. A feed move with the spindle stopped is an air cut
(``path_builder``).

Start position: the machine position before the first move is unknown; rapid moves are applied axis by
axis and the path starts at the first point where X, Y and Z are all known (a feed move or incremental
move from an unknown position is an error). Zero-length moves add no point.

Output: a ToolPath with segment kind RAPID (G0) or CUT (G1–G3), the programmed feed per segment [m/s],
the signed spindle speed per segment [rpm] (+ M3, − M4, 0 off), arcs discretised with sagitta ≤
``chord_tolerance`` (interior points flagged smooth), surface normal = the work offset's z axis (tool z =
jig z on a flat program), point sources "file:line". A chain of short G1 moves that turn only a little
(a CAM tessellation of a curve: both moves ≤ ``smooth_max_segment``, turn ≤ ``smooth_max_angle``) is
flagged smooth too, so the time law interpolates it instead of blending every tiny corner; other
vertices are corners (blended within the corner tolerance).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

from .gcode_settings import GCodeSettings
from .path_builder import GCodeError, PathBuilder
from .toolpath import MIN_POINT_DISTANCE, SegmentKind, ToolPath

_INCH = 25.4e-3
_MM = 1e-3
_WORD = re.compile(r"([A-Z])([+-]?(?:\d+\.?\d*|\.\d+))")
_AXES = "XYZ"
_PLANES = {17: (0, 1, 2, "IJ"), 18: (2, 0, 1, "KI"), 19: (1, 2, 0, "JK")}  # (a, b, normal, offset letters)
_G_GROUPS = {
    "motion": {0, 1, 2, 3, 80},
    "plane": {17, 18, 19},
    "units": {20, 21},
    "distance": {90, 91},
    "arc distance": {90.1, 91.1},
    "feed mode": {94},
    "cutter compensation": {40},
    "tool length": {43, 49},
    "work offset": {54, 55, 56, 57, 58, 59},
    "path control": {61, 64},
    "dwell": {4},
}
_M_GROUPS = {"program end": {2, 30}, "spindle": {3, 4, 5}, "tool change": {6}, "coolant": {7, 8, 9}}
_UNSUPPORTED_G = {
    41: "cutter radius compensation",
    42: "cutter radius compensation",
    28: "return to home",
    30: "return to home",
    53: "machine coordinates",
    92: "coordinate system offset",
    93: "inverse-time feed",
    95: "feed per revolution",
    10: "offset table programming",
}
_UNSUPPORTED_M = {98: "subroutine call", 99: "subroutine return", 0: "program pause", 1: "optional stop"}
_ALLOWED_LETTERS = set("GMXYZIJKRFSTHPNO")


@dataclass
class _Block:
    """One parsed line: G and M codes with the word text, other words by letter."""

    g: dict[float, str]
    m: dict[int, str]
    words: dict[str, float]
    unsupported: list[str]


def _strip_comments(line: str, where: str) -> str:
    out, depth = [], False
    for char in line:
        if depth:
            if char == "(":
                raise GCodeError(f"{where}: nested '(' inside a comment")
            depth = char != ")"
        elif char == "(":
            depth = True
        elif char == ";":
            break
        else:
            out.append(char)
    if depth:
        raise GCodeError(f"{where}: comment '(' is not closed on this line")
    return "".join(out)


def _parse_line(line: str, where: str) -> _Block | None:
    text = "".join(_strip_comments(line, where).split()).upper()
    if not text or text == "%":
        return None
    if text.startswith("/"):
        raise GCodeError(f"{where}: block delete '/' is not supported")
    o_word = re.match(r"O\d+", text)
    if o_word and o_word.end() < len(text):
        raise GCodeError(
            f"{where}: word '{o_word.group(0)}' with other words: O-word subroutines and control flow are not supported"
        )
    block = _Block({}, {}, {}, [])
    position = 0
    while position < len(text):
        match = _WORD.match(text, position)
        if match is None:
            rest = text[position:]
            special = next((c for c in rest[:2] if c in "#["), None)
            if special:
                raise GCodeError(f"{where}: parameters and expressions ('{special}') are not supported: '{rest}'")
            raise GCodeError(f"{where}: cannot read a word at '{rest}'")
        letter, number = match.group(1), match.group(2)
        word = letter + number
        position = match.end()
        if letter not in _ALLOWED_LETTERS:
            block.unsupported.append(word)
            continue
        value = float(number)
        if letter == "G":
            code = round(value, 1)
            if code in block.g:
                raise GCodeError(f"{where}: word '{word}' repeated")
            block.g[code] = word
        elif letter == "M":
            if value != int(value):
                raise GCodeError(f"{where}: word '{word}': M codes are integers")
            block.m[int(value)] = word
        else:
            if letter in block.words:
                raise GCodeError(f"{where}: word '{word}': {letter} appears twice")
            block.words[letter] = value
    return block


def _check_codes(block: _Block, where: str) -> None:
    for code, word in block.g.items():
        if code in _UNSUPPORTED_G:
            raise GCodeError(f"{where}: word '{word}': {_UNSUPPORTED_G[code]} is not supported")
        if 81 <= code <= 89:
            raise GCodeError(f"{where}: word '{word}': canned cycles are not supported")
        if not any(code in group for group in _G_GROUPS.values()):
            raise GCodeError(f"{where}: word '{word}': unknown or unsupported G code")
    for code, word in block.m.items():
        if code in _UNSUPPORTED_M:
            raise GCodeError(f"{where}: word '{word}': {_UNSUPPORTED_M[code]} is not supported")
        if not any(code in group for group in _M_GROUPS.values()):
            raise GCodeError(f"{where}: word '{word}': unknown or unsupported M code")
    for name, group in _G_GROUPS.items():
        hits = [block.g[c] for c in block.g if c in group]
        if len(hits) > 1:
            raise GCodeError(f"{where}: words {' '.join(hits)} are in the same modal group ({name})")
    for name, group in _M_GROUPS.items():
        hits = [block.m[c] for c in block.m if c in group]
        if len(hits) > 1:
            raise GCodeError(f"{where}: words {' '.join(hits)} are in the same modal group ({name})")
    if block.unsupported:
        word = block.unsupported[0]
        raise GCodeError(f"{where}: word '{word}': letter {word[0]} is not supported")


@dataclass
class _State:
    """Modal state of the interpreter (program coordinates in m) and the path built so far."""

    settings: GCodeSettings
    path: PathBuilder
    units: float = _MM
    absolute: bool = True
    arc_absolute: bool = False
    plane: int = 17
    motion: int | None = None
    feed: float | None = None  # programmed F (in the units active when it is used)
    spindle_rpm: float = 0.0
    spindle_direction: int = 0
    exact_stop: bool = False
    offset: str = "G54"
    position: list = field(default_factory=lambda: [None, None, None])

    def placement(self) -> tuple[np.ndarray, np.ndarray]:
        offset = self.settings.work_offsets[self.offset]
        return np.asarray(offset.rotation, float), np.asarray(offset.origin, float)

    def jig(self, program_point: np.ndarray) -> np.ndarray:
        rotation, origin = self.placement()
        return rotation @ program_point + origin

    def add_point(self, program_point: np.ndarray, where: str, kind: SegmentKind, feed: float, linear: bool) -> None:
        rotation, _ = self.placement()
        spindle = self.spindle_direction * self.spindle_rpm
        self.path.line(self.jig(program_point), rotation[:, 2], where, kind, feed, spindle, linear=linear)


def _axis_target(state: _State, block: _Block, where: str) -> list:
    target = list(state.position)
    for axis, letter in enumerate(_AXES):
        if letter in block.words:
            value = block.words[letter] * state.units
            if state.absolute:
                target[axis] = value
            elif state.position[axis] is None:
                raise GCodeError(
                    f"{where}: word '{letter}{block.words[letter]:g}': incremental move (G91) from an "
                    f"unknown {letter} position; program an absolute position first"
                )
            else:
                target[axis] = state.position[axis] + value
    return target


def _feed_check(state: _State, where: str, word: str) -> tuple[float, SegmentKind]:
    """Feed [m/s] and kind (cut, or air cut with the spindle stopped) of a feed move."""
    if state.feed is None:
        raise GCodeError(f"{where}: word '{word}': cutting move without a feed (program F before the first G1/G2/G3)")
    kind = state.path.feed_kind(state.spindle_direction * state.spindle_rpm, where, word)
    return state.feed * state.units / 60.0, kind


def _arc(state: _State, block: _Block, target: list, where: str, word: str) -> None:
    """Discretise a G2/G3 arc (helical if the normal axis moves) into points with sagitta ≤ chord_tolerance."""
    a, b, normal, letters = _PLANES[state.plane]
    start, end = np.array(state.position, float), np.array(target, float)
    has_offsets = any(c in block.words for c in letters)
    has_radius = "R" in block.words
    stray = [c for c in "IJK" if c in block.words and c not in letters]
    if stray:
        raise GCodeError(
            f"{where}: word '{stray[0]}{block.words[stray[0]]:g}': not an arc offset in plane G{state.plane}"
        )
    if has_offsets == has_radius:
        raise GCodeError(
            f"{where}: word '{word}': an arc needs either {'/'.join(letters)} centre offsets or R (not both, not "
            "neither)"
        )
    chord = np.hypot(end[a] - start[a], end[b] - start[b])
    clockwise = state.motion == 2
    if has_radius:
        radius = block.words["R"] * state.units
        if chord < MIN_POINT_DISTANCE:
            raise GCodeError(f"{where}: word 'R{block.words['R']:g}': a full circle cannot be given by R")
        if abs(radius) < chord / 2 * (1 - 1e-9):
            raise GCodeError(
                f"{where}: word 'R{block.words['R']:g}': radius {abs(radius) * 1e3:.4f} mm is smaller than "
                f"half the chord {chord / 2 * 1e3:.4f} mm"
            )
        middle = 0.5 * np.array([start[a] + end[a], start[b] + end[b]])
        height = math.sqrt(max(radius * radius - chord * chord / 4, 0.0))
        direction = np.array([end[a] - start[a], end[b] - start[b]]) / chord
        left = np.array([-direction[1], direction[0]])
        side = 1.0 if (radius > 0) != clockwise else -1.0  # short arc: centre on the left for ccw
        centre = middle + side * height * left
    else:
        offsets = [block.words.get(c, 0.0) * state.units for c in letters]
        centre = np.array(offsets) if state.arc_absolute else np.array([start[a] + offsets[0], start[b] + offsets[1]])
    r0 = np.hypot(start[a] - centre[0], start[b] - centre[1])
    r1 = np.hypot(end[a] - centre[0], end[b] - centre[1])
    if r0 < MIN_POINT_DISTANCE:
        raise GCodeError(f"{where}: word '{word}': arc radius is zero")
    if abs(r1 - r0) > max(state.settings.radius_tolerance, state.settings.radius_tolerance_relative * r0):
        raise GCodeError(
            f"{where}: word '{word}': radius to the end {r1 * 1e3:.4f} mm differs from radius to the start "
            f"{r0 * 1e3:.4f} mm"
        )
    feed, kind = _feed_check(state, where, word)
    rotation, _ = state.placement()
    centre_point = np.array(start)
    centre_point[a], centre_point[b] = centre
    state.path.arc(
        state.jig(end),
        state.jig(centre_point),
        rotation[:, normal],
        clockwise,
        rotation[:, 2],
        where,
        kind,
        feed,
        state.spindle_direction * state.spindle_rpm,
    )
    if state.exact_stop:
        state.path.stop()


def _execute(state: _State, block: _Block, where: str) -> bool:
    """Apply one block in RS274/NGC order; returns True at program end."""
    words, g, m = block.words, block.g, block.m
    if "O" in words:
        if len(words) > 1 or g or m:
            raise GCodeError(
                f"{where}: word 'O{words['O']:g}' with other words: O-word subroutines and control "
                f"flow are not supported"
            )
        return False
    if "F" in words:
        if not words["F"] > 0:
            raise GCodeError(f"{where}: word 'F{words['F']:g}': feed must be > 0")
        state.feed = words["F"]
    if "S" in words:
        if words["S"] < 0:
            raise GCodeError(f"{where}: word 'S{words['S']:g}': spindle speed must be >= 0")
        state.spindle_rpm = words["S"]
    if 6 in m:
        state.path.stop()
    for code, direction in ((3, 1), (4, -1), (5, 0)):
        if code in m:
            state.spindle_direction = direction
    if "H" in words and 43 not in g:
        raise GCodeError(f"{where}: word 'H{words['H']:g}' without G43")
    if "P" in words and not (4 in g or 64 in g):
        raise GCodeError(f"{where}: word 'P{words['P']:g}' without G4 or G64")
    if 4 in g:
        if "P" not in words or words["P"] < 0:
            raise GCodeError(f"{where}: word '{g[4]}': dwell needs P >= 0 [s]")
        if any(c in words for c in _AXES + "IJKR"):
            raise GCodeError(f"{where}: word '{g[4]}': axis words on a dwell block")
        state.path.dwell(words["P"])
    for code in (17, 18, 19):
        if code in g:
            state.plane = code
    if 20 in g or 21 in g:
        state.units = _INCH if 20 in g else _MM
    for code in range(54, 60):
        if code in g:
            name = f"G{code}"
            if name not in state.settings.work_offsets:
                raise GCodeError(
                    f"{where}: word '{g[code]}': work offset {name} is not configured "
                    f"(configured: {sorted(state.settings.work_offsets)})"
                )
            if None not in state.position and name != state.offset:  # keep the machine position
                old_r, old_o = state.placement()
                state.offset = name
                new_r, new_o = state.placement()
                state.position = list(new_r.T @ (old_r @ np.array(state.position) + old_o - new_o))
            state.offset = name
    if 61 in g or 64 in g:
        state.exact_stop = 61 in g
    if 90 in g or 91 in g:
        state.absolute = 90 in g
    if 90.1 in g or 91.1 in g:
        state.arc_absolute = 90.1 in g
    motion_codes = [c for c in (0, 1, 2, 3, 80) if c in g]
    if motion_codes:
        state.motion = None if motion_codes[0] == 80 else int(motion_codes[0])
    has_axes = any(c in words for c in _AXES)
    if any(c in words for c in "IJKR") and state.motion not in (2, 3):
        letter = next(c for c in "IJKR" if c in words)
        raise GCodeError(f"{where}: word '{letter}{words[letter]:g}' without an arc move (G2/G3)")
    if has_axes:
        if state.motion is None:
            letter = next(c for c in _AXES if c in words)
            raise GCodeError(
                f"{where}: word '{letter}{words[letter]:g}': axis words without a motion mode (G0/G1/G2/G3)"
            )
        _move(state, block, where)
    elif state.motion in (2, 3) and any(c in words for c in "IJKR"):
        _move(state, block, where)  # full circle back to the start
    ends = [c for c in (2, 30) if c in m]
    return bool(ends)


def _move(state: _State, block: _Block, where: str) -> None:
    word = f"G{state.motion}"
    target = _axis_target(state, block, where)
    if state.motion == 0:
        state.position = target
        if None not in target:
            state.add_point(np.array(target, float), where, SegmentKind.RAPID, math.nan, linear=False)
        return
    if None in state.position or not state.path.points:
        raise GCodeError(
            f"{where}: word '{word}': feed move from an unknown position; program a G0 to X, Y and Z first"
        )
    if state.motion == 1:
        feed, kind = _feed_check(state, where, word)
        state.position = target
        state.add_point(np.array(target, float), where, kind, feed, linear=True)
        if state.exact_stop:
            state.path.stop()
        return
    _arc(state, block, target, where, word)
    state.position = target


def parse_gcode(text: str, source: str = "<string>", settings: GCodeSettings = GCodeSettings()) -> ToolPath:
    """Interpret a G-code program (module docstring) into a ToolPath in the jig frame (SI)."""
    state = _State(settings=settings, path=PathBuilder(settings))
    ended = False
    for line_number, line in enumerate(text.splitlines(), start=1):
        where = f"{source}:{line_number}"
        block = _parse_line(line, where)
        if block is None:
            continue
        if ended:
            raise GCodeError(f"{where}: code after the program end (M2/M30)")
        _check_codes(block, where)
        ended = _execute(state, block, where)
    if settings.require_program_end and not ended:
        raise GCodeError(f"{source}: program has no end (M2 or M30)")
    return state.path.toolpath(source)
