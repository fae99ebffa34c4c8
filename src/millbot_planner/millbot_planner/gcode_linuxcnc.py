"""LinuxCNC's reference RS274/NGC interpreter as the G-code front end → ToolPath in the jig frame (the default).

The interpreter (Debian's ``linuxcnc-uspace``: its ``gcode`` module and ``rs274``) understands all of
RS274/NGC: parameters and expressions, O-word subroutines and control flow, canned cycles (expanded into
moves), G28/G30 and G53 (machine frame: ``gcode_settings``), tool length offsets from the tool table
(``GCodeSettings.tools``; without one, T1..T99 of length and diameter 0), cutter compensation G41/G42 from the
tools' diameters, G92, G10 L2 work offsets.
It runs in a child process (``linuxcnc_child``): whatever it refuses exits with its message and the line, and a
crash of the C extension (a signal) is reported as such.

The path is the tool tip in the jig frame and starts at the machine home (where the interpreter starts: machine
zero). A feed move with the spindle stopped is an air cut (``path_builder``). What RS274/NGC can express but
the robot cannot do is refused by name: rotary/extra axes A/B/C/U/V/W, probing, inverse-time and
per-revolution feed. Unreachable points and tool axis changes are the planner's errors, as for every path.

Dialects: ``fanuc`` bridges, before the interpreter sees the program and without moving any line, what Fanuc-
family posts (Fusion 360's Fanuc/Haas posts, most tutorials) rely on and LinuxCNC rejects (``fanuc_to_rs274ngc``).
"""

from __future__ import annotations

import json
import math
import re
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from millbot_common.units import MM

from .gcode_settings import GCodeSettings, Tool
from .linuxcnc_child import GCODE_MODULE_DIR
from .path_builder import GCodeError, PathBuilder
from .toolpath import SegmentKind, ToolPath

INTERPRETER_TIMEOUT_S = 600.0
DEFAULT_TOOLS = 99  # without a tool table: T1..T99, length 0 (the programmed point is the tip), diameter 0
INSTALL_HINT = (
    "LinuxCNC's G-code interpreter is not installed (Debian package linuxcnc-uspace: `make deps` as root installs "
    "it), or choose the built-in interpreter (toolpath.interpreter: builtin, `millbot plan --interpreter builtin`)"
)
FANUC_HINT = (
    " (a Fanuc-style program? Fanuc keeps the G0/G1 mode of before a canned cycle after G80: use the fanuc dialect, "
    "toolpath.dialect: fanuc or `millbot plan --dialect fanuc`)"
)
_TOOL_AXIS = np.array([0.0, 0.0, 1.0])  # machine z = jig z: the tool axis of a 3-axis program


def available() -> bool:
    """LinuxCNC's interpreter is installed (its `gcode` module and the `rs274` program)."""
    return any(Path(GCODE_MODULE_DIR).glob("gcode.cpython-*.so")) and Path("/usr/bin/rs274").exists()


def _work_offset_parameters(settings: GCodeSettings) -> dict[int, float]:
    """Numbered parameters (mm, degrees) of the machine frame: G28/G30 positions, G54..G59 origins and rotations."""
    home = np.asarray(settings.machine_home, float)
    second = np.asarray(settings.second_home if settings.second_home is not None else home, float)
    parameters = {5220: 1.0}  # G54 active
    for axis in range(3):
        parameters[5161 + axis] = 0.0  # G28: the machine home is the machine zero
        parameters[5181 + axis] = (second[axis] - home[axis]) / MM
    for number in range(1, 7):
        offset = settings.work_offsets.get(f"G{53 + number}")
        if offset is None:
            continue
        rotation = np.asarray(offset.rotation, float)
        if abs(rotation[2, 2] - 1.0) > 1e-12:
            raise GCodeError(
                f"work offset G{53 + number}: LinuxCNC's work offsets turn about z only (G10 L2 R); this one tilts "
                "the program's z axis (use toolpath.interpreter: builtin for a tilted work offset)"
            )
        base = 5201 + 20 * number
        for axis in range(3):
            parameters[base + axis] = (offset.origin[axis] - home[axis]) / MM
        parameters[base + 9] = math.degrees(math.atan2(rotation[1, 0], rotation[0, 0]))
    return parameters


_CODE = re.compile(r"\([^)]*\)|;.*$")
_MOTION = re.compile(r"G0*([0-3])(?![0-9.])")
_CYCLE = re.compile(r"G(?:7[346]|8[1-9])(?![0-9.])")
_CANCEL = re.compile(r"G80(?![0-9.])")
_AXIS_WORD = re.compile(r"[XYZ]\s*[-+]?\s*[0-9.]", re.I)


def fanuc_to_rs274ngc(text: str) -> str:
    """Bridge the documented Fanuc behaviour LinuxCNC rejects, line for line (no line moves):

    * after G80 (canned cycle cancel), axis words without a motion code move in the G0/G1/G2/G3 mode that was
      active before the cycle (Fanuc keeps group 01; RS274/NGC leaves no motion mode: "Cannot use axis values
      without a g code that uses them"): that mode is written before the first such axis word.
    """
    out = []
    before_cycle: str | None = None  # motion mode of before the canned cycle, until G80
    restore: str | None = None
    for line in text.splitlines():
        code = _CODE.sub(lambda match: " " * len(match.group(0)), line).upper()
        motion = _MOTION.search(code)
        if motion:
            before_cycle, restore = f"G{motion.group(1)}", None
        if _CANCEL.search(code):
            restore = before_cycle
        axis = _AXIS_WORD.search(code)
        if restore is not None and axis and not motion and not _CYCLE.search(code):
            line = f"{line[: axis.start()]}{restore} {line[axis.start() :]}"
            restore = None
        out.append(line)
    return "\n".join(out) + "\n"


def parse_gcode(text: str, source: str, settings: GCodeSettings) -> ToolPath:
    """Interpret a program given as text (written to a temporary file for the interpreter)."""
    with tempfile.TemporaryDirectory(prefix="millbot-gcode-") as scratch:
        program = Path(scratch) / "program.ngc"
        program.write_text(text)
        return _interpret(program, source, settings, Path(scratch))


def read_gcode(path: str | Path, settings: GCodeSettings) -> ToolPath:
    """Interpret a G-code file (subroutine files are looked up next to it)."""
    path = Path(path)
    if not path.is_file():
        raise GCodeError(f"{path}: no such G-code file")
    with tempfile.TemporaryDirectory(prefix="millbot-gcode-") as scratch:
        return _interpret(path, str(path), settings, Path(scratch))


def _child_command(program: Path, workdir: Path) -> list[str]:
    """The interpreter's child process (``linuxcnc_child``) for one program."""
    return [sys.executable, "-m", "millbot_planner.linuxcnc_child", str(program), str(workdir)]


def _interpret(program: Path, source: str, settings: GCodeSettings, workdir: Path) -> ToolPath:
    if not available():
        raise GCodeError(f"{source}: {INSTALL_HINT}")
    if settings.dialect == "fanuc":
        translated = workdir / "fanuc.ngc"
        translated.write_text(fanuc_to_rs274ngc(program.read_text()))
        program = translated
    parameters = _work_offset_parameters(settings)
    (workdir / "rs274ngc.var").write_text("".join(f"{n}\t{v:.9f}\n" for n, v in sorted(parameters.items())))
    table = settings.tools or {number: Tool() for number in range(1, DEFAULT_TOOLS + 1)}
    tools = {number: [tool.length / MM, tool.diameter / MM] for number, tool in table.items()}
    (workdir / "tools.json").write_text(json.dumps(tools))
    env = {"HOME": str(workdir), "PATH": "/usr/bin:/bin", "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    try:
        done = subprocess.run(
            _child_command(program.resolve(), workdir),
            cwd=program.resolve().parent,
            env=env,
            capture_output=True,
            text=True,
            timeout=INTERPRETER_TIMEOUT_S,
        )
    except subprocess.TimeoutExpired:
        raise GCodeError(f"{source}: LinuxCNC's interpreter did not finish in {INTERPRETER_TIMEOUT_S:g} s") from None
    records = [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]
    if done.returncode != 0:
        last = f", last line reached: {records[-1]['l']}" if records else ""
        if done.returncode < 0:
            name = signal.Signals(-done.returncode).name
            raise GCodeError(f"{source}: LinuxCNC's interpreter crashed ({name}{last})")
        detail = done.stderr.strip().splitlines()[-1] if done.stderr.strip() else f"exit code {done.returncode}"
        raise GCodeError(f"{source}: LinuxCNC's interpreter failed: {detail}{last}")
    return _build(records, source, settings)


def _build(records: list[dict], source: str, settings: GCodeSettings) -> ToolPath:
    """The interpreter's canonical moves (machine frame, mm) → ToolPath (jig frame, SI)."""
    home = np.asarray(settings.machine_home, float)
    path = PathBuilder(settings)
    path.line(home, _TOOL_AXIS, f"{source}: machine home", SegmentKind.RAPID, math.nan, 0.0)
    for record in records:
        kind = record["k"]
        if kind == "end":
            error = record["error"]
            if error:
                fanuc = settings.dialect != "fanuc" and "without a g code that uses them" in error
                raise GCodeError(f"{source}:{record['line']}: {error}{FANUC_HINT if fanuc else ''}")
            return path.toolpath(source)
        where = f"{source}:{record['l']}"
        if kind == "unsupported":
            raise GCodeError(f"{where}: {record['what']}")
        if kind == "tool":
            path.stop()
        elif kind == "dwell":
            path.dwell(record["t"])
        elif kind == "G0":
            path.line(home + np.array(record["p"]) * MM, _TOOL_AXIS, where, SegmentKind.RAPID, math.nan, record["s"])
        else:
            word = "G1" if kind == "G1" else ("G2" if record["turns"] < 0 else "G3")
            cut = path.feed_kind(record["s"], where, word)
            feed = record["f"] * MM / 60.0
            end = home + np.array(record["p"]) * MM
            if kind == "G1":
                path.line(end, _TOOL_AXIS, where, cut, feed, record["s"], linear=True)
            else:
                centre = home + np.array(record["c"]) * MM
                turns = record["turns"]
                path.arc(end, centre, record["n"], turns < 0, _TOOL_AXIS, where, cut, feed, record["s"], abs(turns) - 1)
            if record["x"]:
                path.stop()
    raise GCodeError(f"{source}: LinuxCNC's interpreter stopped without its end record")
