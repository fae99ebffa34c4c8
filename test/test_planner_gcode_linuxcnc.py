"""LinuxCNC's reference interpreter as the G-code front end: the everyday vocabulary of CAM output plans, the
machine frame (home, G28, G53), the tool table (G43 lengths, G41 diameters), the Fanuc dialect, air cuts, errors
with their line, a crash of the interpreter, and what the robot cannot do."""

from __future__ import annotations

import logging
import math
import sys

import numpy as np
import pytest

from millbot_common.units import MM
from millbot_planner import gcode_linuxcnc
from millbot_planner.gcode import GCodeError, GCodeSettings, Tool, WorkOffset, parse_gcode
from millbot_planner.gcode_linuxcnc import fanuc_to_rs274ngc
from millbot_planner.generators import default_part
from millbot_planner.tool_table import parse_tool_table
from millbot_planner.toolpath import SegmentKind

ORIGIN = default_part().origin
HOME = np.array(GCodeSettings().machine_home)
ZERO = GCodeSettings(work_offsets={"G54": WorkOffset((0.0, 0.0, 0.0))}, machine_home=(0.0, 0.0, 0.1))
HEAD = "G21 G90 G17 G94\nS4000 M3\n"


def program(body: str, head: str = HEAD) -> str:
    return head + body + "\nM30\n"


def local_mm(path) -> np.ndarray:
    """Points relative to the default G54 program zero [mm]."""
    return (path.points - ORIGIN) * 1e3


def test_the_path_starts_at_the_machine_home_and_g28_g53_retract_there():
    path = parse_gcode(program("G0 X10 Y0 Z5\nG1 Z-1 F300\nG28 G91 Z0.\nG90\nG0 X20\nG53 G0 Z0.\nG0 X30"))
    assert np.allclose(path.points[0], HOME) and path.point_source[0].endswith("machine home")
    local = local_mm(path)
    home_z = (HOME[2] - ORIGIN[2]) * 1e3  # 50 mm above the program zero
    assert np.allclose(local[1:3], [[10, 0, 5], [10, 0, -1]])
    assert np.allclose(local[3], [10, 0, home_z])  # G28 G91 Z0: Z home through the incremental 0 intermediate
    assert np.allclose(local[4], [20, 0, home_z]) and np.allclose(local[5], [30, 0, home_z])  # G53 Z0: still there
    assert path.point_source[3].endswith("<string>:5")


def test_the_fanuc_safety_line_naive_cam_tolerance_parameters_and_expressions_plan():
    body = "G0 G90 G40 G21 G17 G94 G80\nG64 P0.01 Q0.01\n#1=.5\n#<depth>=[#1*2]\nG0 X0 Y0 Z2\nG1 Z-#<depth> F100"
    local = local_mm(parse_gcode(program(body)))
    assert np.allclose(local[-1], [0, 0, -1.0])


def test_an_o_word_subroutine_runs_at_its_call_with_its_own_line_numbers():
    body = "O100 sub\nG1 X[#1] F600\nG1 Y[#2]\nO100 endsub\nG0 X0 Y0 Z0\nO100 call [5] [7]\nO100 call [9] [1]"
    path = parse_gcode(program(body), settings=ZERO)
    assert np.allclose(path.points[-4:] * 1e3, [[5, 0, 0], [5, 7, 0], [9, 7, 0], [9, 1, 0]])
    assert [source.rsplit(":", 1)[1] for source in path.point_source[-4:]] == ["4", "5", "4", "5"]


def test_a_g81_drilling_cycle_expands_into_rapids_and_feeds():
    body = "G0 X0 Y0 Z10\nG98 G81 X10 Y0 Z-3 R2 F100\nX20\nG80\nG0 Z10"
    path = parse_gcode(program(body), settings=ZERO)
    local = path.points * 1e3
    expected = [[10, 0, 10], [10, 0, 2], [10, 0, -3], [10, 0, 10], [20, 0, 10], [20, 0, 2], [20, 0, -3], [20, 0, 10]]
    assert np.allclose(local[2:10], expected)
    kinds = path.segment_kind[1:9]
    assert kinds.tolist() == [SegmentKind.RAPID, SegmentKind.RAPID, SegmentKind.CUT, SegmentKind.RAPID] * 2


FANUC_DRILLING = """%
O2001 (FANUC-STYLE DRILLING)
G90 G17 G40 G80 G21
G54 G0 X0. Y0. S1200 M3
G43 Z15. H1
G98 G81 X10. Y10. Z-5. R2. F150.
X20.
G80
Z25.
X0. Y0.
M30
%
"""


def test_a_fanuc_drilling_program_needs_the_fanuc_dialect_and_says_so():
    with pytest.raises(GCodeError, match=r"drill\.nc:9: Cannot use axis values without a g code.*dialect fanuc"):
        parse_gcode(FANUC_DRILLING, "drill.nc")
    assert fanuc_to_rs274ngc(FANUC_DRILLING).splitlines()[8] == "G0 Z25."  # the mode of before the cycle
    path = parse_gcode(FANUC_DRILLING, "drill.nc", GCodeSettings(dialect="fanuc"))
    local = local_mm(path)
    assert np.allclose(local[-3:], [[20, 10, 15], [20, 10, 25], [0, 0, 25]])
    assert path.segment_kind[-1] == SegmentKind.RAPID and path.point_source[-2].endswith("drill.nc:9")


def test_the_fanuc_bridge_changes_nothing_else():
    text = "G1 X1 F100\nG81 X1 Y1 Z-1 R1\nG80 (cancel)\nY2 ; bare\nX3\nG0 X4\nG80\nG1 X5\n"
    assert fanuc_to_rs274ngc(text) == text.replace("Y2 ; bare", "G1 Y2 ; bare")


def test_tool_length_offsets_and_cutter_compensation_from_the_tool_table():
    tools = parse_tool_table("T1 P1 Z10 D6 ;6 mm end mill\nT2 P2 Z25.5 D0\n", "tool.tbl")
    assert tools == {1: Tool(10 * MM, 6 * MM), 2: Tool(25.5 * MM, 0.0)}
    settings = GCodeSettings(work_offsets={"G54": WorkOffset((0.0, 0.0, 0.0))}, machine_home=(0, 0, 0.1), tools=tools)
    head = "G21 G90 G17 G94\nT1 M6\nS4000 M3\nG43 H1\n"  # M6 stops the spindle (LinuxCNC): S M3 after it
    # G43 H of the tool in the spindle: the programmed point is the tip; G49: the tip is the tool length lower
    path = parse_gcode(program("G0 X0 Y0 Z5\nG49\nG0 Z5", head), settings=settings)
    assert np.allclose(path.points[-2:] * 1e3, [[0, 0, 5], [0, 0, -5]])
    # G41 (left of the path; radius of the tool in the spindle, or of tool D) around a 20 mm square
    # counter-clockwise: 3 mm inside; G42 (right): 3 mm outside
    for words, inside in (("G41", True), ("G41 D1", True), ("G42", False)):
        square = f"G0 X-20 Y-10 Z0\n{words} G1 X-10 Y-10 F300\nX10\nY10\nX-10\nY-10\nG40 G1 X-20"
        xy = np.abs(parse_gcode(program(square, head), settings=settings).points[3:-2, :2] * 1e3)  # after the entry
        distance = (10 - xy).min(axis=1) if inside else np.hypot(*np.maximum(xy - 10, 0).T)  # to the square's sides
        assert np.allclose(distance, 3.0) and len(xy) >= 3, (words, xy)  # outside corners: arcs around them


@pytest.mark.parametrize(
    "text, pattern",
    [
        ("T1 P1 Z10 D6\nT1 Z2", r"tool\.tbl:2: tool T1 is listed twice"),
        ("T1 X3", r"tool\.tbl:1: offset X is not supported"),
        ("Z10 D6", r"tool\.tbl:1: each line needs a tool number"),
        ("T1 D-3", r"tool\.tbl:1: .*diameter"),
        ("T1 K5", r"tool\.tbl:1: unknown tool table word 'K5'"),
    ],
)
def test_a_bad_tool_table_names_the_line(text: str, pattern: str):
    with pytest.raises(ValueError, match=pattern):
        parse_tool_table(text, "tool.tbl")


def test_a_feed_move_with_the_spindle_stopped_is_an_air_cut_warned_once(caplog):
    text = "G21 G90\nG0 X0 Y0 Z0\nG1 X1 F100\nG1 X2\nS1000 M3\nG1 X3\nM30\n"
    with caplog.at_level(logging.WARNING, logger="millbot.gcode"):
        path = parse_gcode(text, "air.ngc", ZERO)
    assert path.segment_kind[-3:].tolist() == [SegmentKind.APPROACH, SegmentKind.APPROACH, SegmentKind.CUT]
    assert [record.getMessage() for record in caplog.records] == [
        "air.ngc:3: feed move with the spindle stopped: planned as an air cut (no cutting load)"
    ]
    with pytest.raises(GCodeError, match=r"air\.ngc:3: word 'G1': cutting move with the spindle stopped"):
        parse_gcode(text, "air.ngc", GCodeSettings(strict=True))


def test_modal_words_on_a_move_line_apply_to_that_move():
    """The interpreter reports its state one line late; the marker lines give each move its own line's state."""
    text = "G21 G90\nG0 X0 Y0 Z0\nG1 X1 F100 S2000 M3\nG1 X2 M5\nG61 G1 X3 S3000 M4\nG64 G1 X4\nM30\n"
    path = parse_gcode(text, "modal.ngc", ZERO)
    assert path.segment_spindle_rpm[-4:].tolist() == [2000.0, 0.0, -3000.0, -3000.0]
    assert path.segment_kind[-3] == SegmentKind.APPROACH
    assert path.stop_vertex[-4:].tolist() == [False, False, True, False]


def test_feed_per_revolution_and_inverse_time_reach_the_path_in_mm_per_minute():
    text = program("G0 X0 Y0 Z0\nG95 G1 X5 F0.05\nG94\nG93 G1 X15 F6\nG94 G1 X16 F100")
    feeds = parse_gcode(text, settings=ZERO).segment_feed[-3:] * 60e3
    assert np.allclose(feeds, [0.05 * 4000, 10 * 6, 100])  # F·n; length·F (10 mm in 1/6 min)


@pytest.mark.parametrize(
    "body, line, pattern",
    [
        ("G0 X0 Y0 Z0\nG1 X10", 4, "Cannot do g1 with zero feed rate"),
        ("G0 X0 Y0 Z0 X1", 3, "Multiple x words on one line"),
        ("G0 X0 Y0 Z0\nG2 X10 Y0 I4 J0 F100", 4, "Radius to end of arc differs"),
        ("G0 X0 Y0 Z0\nG1 X[1/0] F100", 4, "Attempt to divide by zero"),
        ("G0 X0 Y0 Z0\nG1 A10 F100", 4, r"rotary/extra axis A moves"),
        ("G0 X0 Y0 Z0\nG38.2 Z-5 F100", 4, r"probing \(G38\.x\)"),
        ("G0 X0 Y0 Z0\nT1000 M6", 4, "tool"),
    ],
)
def test_what_the_interpreter_refuses_names_the_line(body: str, line: int, pattern: str):
    with pytest.raises(GCodeError, match=rf"^prog\.ngc:{line}: .*{pattern}"):
        parse_gcode(program(body), "prog.ngc")


def test_a_program_without_its_end_and_a_tilted_work_offset_are_refused():
    with pytest.raises(GCodeError, match=r"prog\.ngc:5: File ended with no percent sign or program end"):
        parse_gcode(HEAD + "G0 X0 Y0 Z0\nG0 X1\n", "prog.ngc")
    c, s = math.cos(0.3), math.sin(0.3)
    tilted = GCodeSettings(work_offsets={"G54": WorkOffset((0, 0, 0), ((1, 0, 0), (0, c, -s), (0, s, c)))})
    with pytest.raises(GCodeError, match="turn about z only"):
        parse_gcode(program("G0 X0 Y0 Z0"), settings=tilted)


def test_a_crash_of_the_interpreter_is_reported_as_such(monkeypatch):
    monkeypatch.setattr(gcode_linuxcnc, "_child_command", lambda program, workdir: [sys.executable, "-c", SEGFAULT])
    with pytest.raises(GCodeError, match=r"prog\.ngc: LinuxCNC's interpreter crashed \(SIGSEGV\)"):
        parse_gcode(program("G0 X0 Y0 Z0"), "prog.ngc")


SEGFAULT = "import faulthandler; faulthandler.disable(); faulthandler._sigsegv()"


def test_without_linuxcnc_the_message_says_how_to_install_it(monkeypatch):
    monkeypatch.setattr(gcode_linuxcnc, "available", lambda: False)
    with pytest.raises(GCodeError, match=r"prog\.ngc: LinuxCNC's G-code interpreter is not installed.*builtin"):
        parse_gcode(program("G0 X0 Y0 Z0"), "prog.ngc")


def test_block_delete_lines_are_skipped_and_g10_sets_a_work_offset():
    body = "G0 X0 Y0 Z0\n/G0 X50\nG10 L2 P2 X5 Y0 Z0\nG55 G0 X1\nG54 G0 X2"
    path = parse_gcode(program(body), settings=ZERO)
    assert np.allclose(path.points[-3:] * 1e3, [[0, 0, 0], [6, 0, 0], [2, 0, 0]])
