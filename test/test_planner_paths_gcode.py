"""G-code front ends: the geometry of squares and arcs, preamble words and modal state, the same from both
interpreters (LinuxCNC's and the built-in strict one); every rejection of the built-in one.

LinuxCNC's interpreter starts at the machine home (and moves axis by axis from there); the built-in one starts at
the first fully programmed position. ``programmed`` drops LinuxCNC's leading points so both compare point by point.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from millbot_planner.gcode import GCodeError, GCodeSettings, WorkOffset, parse_gcode, read_gcode
from millbot_planner.generators import default_part
from millbot_planner.timelaw import plan_time_law
from millbot_planner.toolpath import SegmentKind, ToolPath

CONFIG = Path(__file__).resolve().parents[1] / "config" / "toolpaths"
ORIGIN = default_part().origin
HEAD = "G21 G90 G17 G94\nS4000 M3\n"
BUILTIN = GCodeSettings(interpreter="builtin")


INTERPRETERS = ("builtin", "linuxcnc")
ZERO = {"G54": WorkOffset((0.0, 0.0, 0.0))}


def program(body: str, head: str = HEAD) -> str:
    return head + body + "\nM30\n"


def programmed(path: ToolPath, interpreter: str, lead: int = 1) -> ToolPath:
    """The path from its first fully programmed position: without LinuxCNC's ``lead`` points from the home."""
    if interpreter == "builtin":
        return path
    assert path.point_source[0].endswith("machine home")
    k = lead
    return ToolPath(
        points=path.points[k:],
        normals=path.normals[k:],
        segment_kind=path.segment_kind[k:],
        segment_feed=path.segment_feed[k:],
        segment_spindle_rpm=path.segment_spindle_rpm[k:],
        smooth_vertex=path.smooth_vertex[k:],
        stop_vertex=path.stop_vertex[k:],
        dwell=path.dwell[k:],
        point_source=path.point_source[k:],
        source=path.source,
    )


def read(name: str, interpreter: str, lead: int = 1) -> ToolPath:
    return programmed(read_gcode(CONFIG / name, GCodeSettings(interpreter=interpreter)), interpreter, lead)


def parse(text: str, interpreter: str, **settings) -> ToolPath:
    return programmed(parse_gcode(text, settings=GCodeSettings(interpreter=interpreter, **settings)), interpreter)


@pytest.mark.parametrize("interpreter", INTERPRETERS)
def test_square_file_has_the_programmed_geometry(interpreter: str):
    path = read("square.ngc", interpreter)
    cut = path.points[1:][path.segment_kind == SegmentKind.CUT]  # end points of the feed moves
    local = (cut - ORIGIN) * 1e3
    expected = np.array([[-20, -20, -0.2], [20, -20, -0.2], [20, 20, -0.2], [-20, 20, -0.2], [-20, -20, -0.2]])
    assert np.abs(local - expected).max() < 1e-9
    sides = np.linalg.norm(np.diff(cut[1:], axis=0), axis=1)
    assert np.allclose(sides, 0.040, atol=1e-12)
    assert np.allclose(path.normals, [0, 0, 1])
    assert np.allclose(path.segment_feed[path.segment_kind == SegmentKind.CUT], 800e-3 / 60)
    assert np.all(np.isnan(path.segment_feed[path.segment_kind == SegmentKind.RAPID]))
    assert np.all(path.segment_spindle_rpm == 4000.0)
    assert path.point_source[0].endswith("square.ngc:5") and path.point_source[2].endswith("square.ngc:7")


@pytest.mark.parametrize("interpreter", INTERPRETERS)
def test_arc_file_centre_radius_and_chord_error(interpreter: str):
    path = read("arc.ngc", interpreter)
    local = (path.points - ORIGIN)[:, :2]
    on_arcs = slice(1, len(path.points) - 1)  # from the plunge end to the retract start
    radius = np.linalg.norm(local[on_arcs] - [0.010, 0.0], axis=1)
    assert np.abs(radius - 0.015).max() < 1e-12
    chords = np.linalg.norm(np.diff(local[on_arcs], axis=0), axis=1)
    sagitta = 0.015 * (1 - np.cos(np.arcsin(chords / 2 / 0.015)))
    assert sagitta.max() <= 1e-6 * (1 + 1e-9)
    # first half circle is clockwise over the top (y > 0), the second returns below
    assert local[on_arcs][len(chords) // 8, 1] > 0
    assert np.count_nonzero(~path.smooth_vertex[on_arcs]) == 4  # start, two half-circle ends, full-circle end


@pytest.mark.parametrize("interpreter", INTERPRETERS)
def test_cam_program_preamble_dwell_tool_change_and_units(interpreter: str):
    path = read("cam_pocket.ngc", interpreter, lead=2)  # LinuxCNC: home, then G0 X Y at the home's height
    assert path.source.endswith("cam_pocket.ngc")
    first = (path.points[0] - ORIGIN) * 1e3
    assert np.allclose(first, [-30, -25, 15])  # first fully known position (G0 X Y, then G43 Z15)
    dwell_point = int(np.flatnonzero(path.dwell > 0)[0])
    assert path.dwell[dwell_point] == pytest.approx(0.5)
    assert path.stop_vertex[dwell_point]
    assert np.allclose((path.points[dwell_point] - ORIGIN) * 1e3, [-30, -25, -0.5])
    assert path.point_source[dwell_point].endswith(":20")  # N70 helix end, dwell of N75 attached to it
    helix = (path.points[: dwell_point + 1] - ORIGIN) * 1e3
    on_helix = helix[3:]
    assert np.abs(np.hypot(on_helix[:, 0] + 30, on_helix[:, 1] + 22.5) - 2.5).max() < 1e-9
    assert np.all(np.diff(on_helix[:, 2]) < 0)
    feeds = path.segment_feed * 60e3
    assert set(np.round(feeds[np.isfinite(feeds)], 9)) == {300.0, 800.0}
    assert not np.any(np.linalg.norm(np.diff(path.points, axis=0), axis=1) < 1e-9)  # zero-length N157 dropped


@pytest.mark.parametrize("interpreter", INTERPRETERS)
def test_units_incremental_arcs_by_radius_and_work_offset(interpreter: str):
    offsets = {
        "G54": WorkOffset((0.0, 0.0, 0.0)),
        "G55": WorkOffset((0.1, 0.0, 0.0), ((0, -1, 0), (1, 0, 0), (0, 0, 1))),
    }
    text = program("G20 G0 X0 Y0 Z0\nG91 G1 X1 F10\nG90 G21 G2 X50.8 Y0 R12.7\nG55 G0 X0 Y0 Z0\nG0 X10")
    path = parse(text, interpreter, work_offsets=offsets)
    assert np.allclose(path.points[1], [0.0254, 0, 0])
    assert path.segment_feed[0] == pytest.approx(10 * 0.0254 / 60)
    arc = path.points[2:-2]
    assert np.allclose(np.hypot(arc[:, 0] - 0.0381, arc[:, 1]), 0.0127)
    assert np.all(arc[:, 1] >= -1e-12)  # G2 from (25.4, 0) to (50.8, 0) with R > 0: short arc above
    assert np.allclose(path.points[-2], [0.1, 0, 0]) and np.allclose(path.points[-1], [0.1, 0.010, 0])


@pytest.mark.parametrize("interpreter", INTERPRETERS)
def test_plane_g18_arc_and_full_circle_and_m4(interpreter: str):
    text = program("G18 G0 X0 Y0 Z0\nG2 X0 Z0 I5 K0 F100", head="G21 G90 S1000 M4\n")
    path = parse(text, interpreter, work_offsets=ZERO)
    assert np.allclose(path.points[:, 1], 0)
    assert np.allclose(np.hypot(path.points[:, 0] - 0.005, path.points[:, 2]), 0.005)
    assert path.segment_spindle_rpm[0] == -1000.0
    # G2 in G18 is clockwise seen from +Y (a negative turn about +Y): from X0 around X5 it first goes to −Z
    quarter = path.points[len(path.points) // 4]
    assert quarter[2] < -0.004 and abs(quarter[0] - 0.005) < 1e-4


@pytest.mark.parametrize("interpreter", INTERPRETERS)
def test_lowercase_spaces_comments_and_line_numbers(interpreter: str):
    text = (
        "%\nO0042 (name)\nn10 g21 g90 ; comment\nn20 s 4000 m3 (spin)\nn30 g0 x1 y2 z3\nn40 g1 x4 f 600.\nn50 m30\n%\n"
    )
    path = parse(text, interpreter, work_offsets=ZERO)
    assert np.allclose(path.points * 1e3, [[1, 2, 3], [4, 2, 3]])


@pytest.mark.parametrize(
    "body, line, words",
    [
        ("G0 X0 Y0 Z0\nG41 D1 G1 X10 F100", 4, ["G41", "cutter radius compensation"]),
        ("G0 X0 Y0 Z0\nG81 X1 Y1 Z-1 R1", 4, ["G81", "canned cycle"]),
        ("G0 X0 Y0 Z0\n#1=5", 4, ["#", "parameters"]),
        ("G0 X[1+2] Y0 Z0", 3, ["[", "expressions"]),
        ("G0 X0 Y0 Z0\nM98 P100", 4, ["M98", "subroutine"]),
        ("G0 X0 Y0 Z0\nO100 sub", 4, ["O100", "subroutine"]),
        ("G0 X0 Y0 Z0 A10", 3, ["A10", "not supported"]),
        ("G0 X0 Y0 Z0\nG1 X10", 4, ["G1", "without a feed"]),
        ("G0 X0 Y0 Z0\nG80\nX5", 5, ["X5", "without a motion mode"]),
        ("G0 X0 Y0 Z0\nG2 X10 Y0 I4 J0 F100", 4, ["G2", "radius to the end"]),
        ("G0 X0 Y0 Z0 X1", 3, ["X", "twice"]),
        ("G0 G1 X1 Y0 Z0", 3, ["G0 G1", "same modal group"]),
        ("G0 X0 Y0 Z0\nG1 X1 I1 F100", 4, ["I1", "without an arc"]),
        ("G0 X0 Y0 Z0 (open", 3, ["not closed"]),
        ("G1 X1 Y1 Z1 F100", 3, ["G1", "unknown position"]),
        ("G0 X0 Y0\nG91 G0 Z1", 4, ["Z1", "unknown Z"]),
        ("G0 X0 Y0 Z0\nG2 X10 Y0 R2 F100", 4, ["R2", "smaller than half the chord"]),
        ("G0 X0 Y0 Z0\nG2 X10 Y0 R5 I5 F100", 4, ["G2", "either"]),
        ("G0 X0 Y0 Z0\nG4", 4, ["G4", "dwell needs P"]),
        ("G0 X0 Y0 Z0\nG55", 4, ["G55", "not configured"]),
        ("G0 X0 Y0 Z0\nG28", 4, ["G28", "return to home"]),
        ("G0 X0 Y0 Z0\nG93", 4, ["G93", "inverse-time"]),
        ("G0 X0 Y0 Z0\nM0", 4, ["M0", "program pause"]),
        ("G0 X0 Y0 Z0\nG43.1", 4, ["G43.1", "unknown or unsupported G code"]),
        ("G0 X0 Y0 Z0\n/G1 X1", 4, ["block delete"]),
        ("G0 X0 Y0 Z0\nF0", 4, ["F0", "feed must be > 0"]),
        ("G0 X0 Y0 Z0\nG0 H1", 4, ["H1", "without G43"]),
    ],
)
def test_errors_name_line_and_word(body, line, words):
    """The built-in interpreter's rejections (LinuxCNC's: test_planner_gcode_linuxcnc)."""
    with pytest.raises(GCodeError) as error:
        parse_gcode(program(body), source="prog.ngc", settings=BUILTIN)
    message = str(error.value)
    assert f"prog.ngc:{line}:" in message
    for word in words:
        assert word in message


def test_program_level_errors():
    with pytest.raises(GCodeError, match=r"prog.ngc:5: code after the program end"):
        parse_gcode(program("G0 X0 Y0 Z0") + "G0 X1\n", source="prog.ngc", settings=BUILTIN)
    with pytest.raises(GCodeError, match="no end"):
        parse_gcode(HEAD + "G0 X0 Y0 Z0\nG0 X1\n", source="prog.ngc", settings=BUILTIN)
    lenient = GCodeSettings(interpreter="builtin", require_program_end=False)
    assert len(parse_gcode(HEAD + "G0 X0 Y0 Z0\nG0 X1\n", settings=lenient).points) == 2
    with pytest.raises(GCodeError, match="fewer than 2"):
        parse_gcode(program("G0 X0 Y0 Z0"), settings=BUILTIN)


@pytest.mark.parametrize("interpreter", INTERPRETERS)
def test_a_feed_move_with_the_spindle_stopped_is_an_air_cut_unless_strict(interpreter: str):
    text = "G21 G90\nM5\nG0 X0 Y0 Z0\nG1 X1 F100\nM30\n"
    path = parse(text, interpreter, work_offsets=ZERO)
    assert path.segment_kind.tolist() == [SegmentKind.APPROACH] and path.segment_spindle_rpm.tolist() == [0.0]
    with pytest.raises(GCodeError, match=r"prog.ngc:4: .*G1.*spindle stopped"):
        parse_gcode(text, source="prog.ngc", settings=GCodeSettings(interpreter=interpreter, strict=True))


@pytest.mark.parametrize("interpreter", INTERPRETERS)
def test_exact_stop_mode_marks_every_feed_move_end(interpreter: str):
    text = program("G0 X0 Y0 Z0\nG61\nG1 X10 F600\nY10\nG64\nX0\nY0")
    path = parse(text, interpreter, work_offsets=ZERO)
    assert path.stop_vertex.tolist() == [False, True, True, False, False]
    assert math.isclose(path.segment_lengths.sum(), 0.04)


@pytest.mark.parametrize("interpreter", INTERPRETERS)
def test_a_chain_of_short_moves_along_the_tool_axis_is_not_smoothed(interpreter: str):
    """LinuxCNC's short_segments_0.001.ngc ends in 1,000 steps of 0.001" in Z: a spline through them would need a
    heading along the tool axis (undefined: NaN frames); they stay lines and plan."""
    steps = "".join(f"Z{0.01 * k:.2f}\n" for k in range(1, 40))
    path = parse(program(f"G0 X0 Y0 Z0\nG1 X0.01 F100\nX0.02\nX0.03\n{steps}"), interpreter, work_offsets=ZERO)
    assert path.smooth_vertex.tolist() == [False, True, True] + [False] * (len(path.points) - 3)
    plan = plan_time_law(path)
    assert np.isfinite(plan.rotation).all() and np.isfinite(plan.feed_speed).all()
