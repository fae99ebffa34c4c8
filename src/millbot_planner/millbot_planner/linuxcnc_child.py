"""Child process of the LinuxCNC front end: runs LinuxCNC's RS274/NGC interpreter (its `gcode` module) on one
program and prints its canonical moves as JSON lines in the machine frame (mm, mm/min, s, rpm).

Run by ``millbot_planner.gcode_linuxcnc`` only, never imported by it: the `gcode` module is a C extension that
segfaults when a canon callback is missing or returns the wrong type, so it runs in its own process and a crash
is a reported error, not a dead planner. ``python -m millbot_planner.linuxcnc_child PROGRAM WORKDIR``; WORKDIR
holds ``rs274ngc.var`` (parameters: work offsets, G28/G30 positions, in mm: a millimetre machine),
``tools.json`` ({tool number: [length, diameter]} in mm) and is the HOME of this process, where LinuxCNC's
own ``rs274 -t`` writes the tool-data map (``.tool.mmap``) that the interpreter's T words read.

Block state: the module reports the interpreter's modal state (spindle, path mode, feed mode) only when a line
makes its first canon call, and then as it was *before* that line. So the program is interpreted with a comment
line after every line (``marked``): its canon call reports the state *after* the line before it, which is the
state that line's moves ran with (RS274/NGC executes spindle, feed and path-mode words before motion). A line's
moves are held until then. Line numbers map back: original line i is line 2i − 1 of the marked program, and the
interpreter reports an error in it as line 2i − 1 (executing) or 2i (reading): original line (L + 1) // 2.

Records (one JSON object per line, ``l`` = the program's line number):
``{"k": "G0", "l", "p": [x, y, z], "s": signed rpm (+ M3, − M4, 0 off)}``,
``{"k": "G1", "l", "p", "f": mm/min, "s", "x": exact stop}``,
``{"k": "arc", ..., "c": centre, "n": plane normal (the + side that counter-clockwise is seen from),
"turns": signed turn count (+ ccw; |turns| − 1 extra full circles)}``, ``{"k": "dwell", "l", "t": s}``,
``{"k": "tool", "l"}`` (tool change: exact stop), ``{"k": "unsupported", "l", "what": text}`` (rotary axes,
probing: the robot cannot do them) and last ``{"k": "end", "result", "line", "error"}``.
"""

from __future__ import annotations

import ctypes
import json
import math
import re
import subprocess
import sys
from pathlib import Path

INCH_MM = 25.4
GCODE_MODULE_DIR = "/usr/lib/python3/dist-packages"  # Debian's linuxcnc-uspace
# Startup code (a LinuxCNC machine's RS274NGC_STARTUP_CODE): mm, XY plane, no compensation, G54, blending,
# absolute, feed per minute. The same defaults as the built-in interpreter.
UNIT_CODE, INIT_CODE = "G21", "G17 G40 G49 G54 G64 G80 G90 G94"
PLANE_AXES = {1: (0, 1, 2), 2: (1, 2, 0), 3: (2, 0, 1)}  # canon plane XY, YZ, XZ → (first, second, normal) axis
EXACT_STOP_MODES = (610, 611)  # G61, G61.1 (active G codes × 10)
PER_REVOLUTION = 950  # G95: F is per spindle turn (G93 inverse time reaches the canon converted to units/min)
MARKER = "(millbot: end of line)"


class Canon:
    """The canon callbacks of LinuxCNC's `gcode` module (all of them: a missing one crashes the module)."""

    def __init__(self, workdir: Path, tools: dict[int, tuple[float, float]]) -> None:
        self.parameter_file = str(workdir / "rs274ngc.var")
        self.tools = tools
        self.line = 0
        self.state = None
        self.plane = 1
        self.feed = 0.0  # in/min
        self.g5x = [0.0] * 9
        self.g92 = [0.0] * 9
        self.rotation = (1.0, 0.0)  # cos, sin of the XY rotation
        self.tool_offset_z = 0.0  # active tool length offset (G43) [in]
        self.tool_length = 0.0  # length of the tool in the spindle [mm]
        self.loaded = 0  # tool number in the spindle (0: none)
        self.position = [0.0] * 9  # canon position (program coordinates) [in]
        self.held: list[dict] = []  # this line's records, until the state after the line is known

    def hold(self, kind: str, **fields) -> None:
        self.held.append({"k": kind, "l": self.line, **fields})

    def release(self, state) -> None:
        """Print the held records with the spindle, feed and path mode of ``state`` (the state after their line)."""
        rpm = {3: 1.0, 4: -1.0}.get(state.spindle, 0.0) * state.speed if state is not None else 0.0
        per_revolution = state is not None and state.feed_mode == PER_REVOLUTION
        exact = state is not None and state.path_mode in EXACT_STOP_MODES
        for record in self.held:
            record["s"] = rpm * record.pop("spindle", 1.0)
            if "f" in record:
                record["f"] *= abs(rpm) if per_revolution else 1.0
                record["x"] = record.get("x", False) or exact
            print(json.dumps(record), flush=False)
        self.held.clear()

    # --- state ---
    def next_line(self, state) -> None:
        if state.sequence_number % 2 == 0:  # a marker line: ``state`` is the state after the line before it
            self.release(state)
        else:
            self.release(self.state)
            self.line = (state.sequence_number + 1) // 2
        self.state = state

    def set_g5x_offset(self, index, *offsets) -> None:
        self.g5x = list(offsets) + [0.0] * (9 - len(offsets))

    def set_g92_offset(self, *offsets) -> None:
        self.g92 = list(offsets) + [0.0] * (9 - len(offsets))

    def set_xy_rotation(self, degrees) -> None:
        self.rotation = (math.cos(math.radians(degrees)), math.sin(math.radians(degrees)))

    def set_plane(self, plane) -> None:
        self.plane = plane

    def set_feed_rate(self, rate) -> None:
        self.feed = rate

    def set_traverse_rate(self, rate) -> None:
        pass

    def tool_offset(self, *offsets) -> None:
        self.tool_offset_z = offsets[2]

    def change_tool(self, tool) -> None:
        self.loaded = tool
        self.tool_length = self.tools.get(tool, (0.0, 0.0))[0]
        self.hold("tool")

    def get_tool(self, pocket):
        """Pocket n holds tool n; pocket 0 is the spindle: the interpreter reads it after M6 for G41/G42 and G43
        without a tool number (LinuxCNC's task would update it; the standalone module never does)."""
        tool = self.loaded if pocket == 0 else pocket
        length, diameter = self.tools.get(tool, (0.0, 0.0))
        return (tool, 0.0, 0.0, float(length), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, float(diameter), 0.0, 0.0, 0)

    def get_axis_mask(self) -> int:
        return 0x3F  # X Y Z A B C: rotary words reach the canon and are refused there by name

    def get_block_delete(self) -> bool:
        return True  # '/' lines are skipped, as on a control with the block-delete switch on

    def get_external_angular_units(self) -> float:
        return 1.0

    def get_external_length_units(self) -> float:
        return 1.0  # machine units per mm: a millimetre machine (tool table and parameters in mm)

    def comment(self, text) -> None:
        pass

    def message(self, text) -> None:
        pass

    def check_abort(self) -> bool:
        return False

    def user_defined_function(self, number, p, q) -> None:
        pass

    # --- motion ---
    def machine(self, x: float, y: float, z: float) -> list[float]:
        """Tool tip in the machine frame [mm]: G92 and work offsets, XY rotation, tool length compensation."""
        x, y, z = x + self.g92[0], y + self.g92[1], z + self.g92[2]
        cos, sin = self.rotation
        x, y = x * cos - y * sin, x * sin + y * cos
        z += self.tool_offset_z
        return [
            (x + self.g5x[0]) * INCH_MM,
            (y + self.g5x[1]) * INCH_MM,
            (z + self.g5x[2]) * INCH_MM - self.tool_length,
        ]

    def check_move(self, axes) -> bool:
        rotary = [name for name, before, after in zip("ABCUVW", self.position[3:], axes[3:]) if after != before]
        self.position = list(axes)
        if rotary:
            self.hold("unsupported", what=f"rotary/extra axis {', '.join(rotary)} moves (the robot path is X, Y, Z)")
        return not rotary

    def straight_traverse(self, *axes) -> None:
        if self.check_move(axes):
            self.hold("G0", p=self.machine(*axes[:3]))

    def straight_feed(self, *axes) -> None:
        if self.check_move(axes):
            self.hold("G1", p=self.machine(*axes[:3]), f=self.feed * INCH_MM)

    def straight_probe(self, *axes) -> None:
        self.hold("unsupported", what="probing (G38.x): the robot has no probe input")

    def rigid_tap(self, x, y, z, *rest) -> None:
        start = self.machine(*self.position[:3])
        self.hold("G1", p=self.machine(x, y, z), f=self.feed * INCH_MM, x=True)
        self.hold("G1", p=start, f=self.feed * INCH_MM, x=True, spindle=-1.0)  # out with the spindle reversed

    def arc_feed(self, first_end, second_end, first_centre, second_centre, turns, normal_end, *rest) -> None:
        first, second, normal = PLANE_AXES[self.plane]
        end, centre = [0.0] * 3, [0.0] * 3
        end[first], end[second], end[normal] = first_end, second_end, normal_end
        centre[first], centre[second], centre[normal] = first_centre, second_centre, self.position[normal]
        if not self.check_move(end + list(rest)):
            return
        axis = [0.0, 0.0, 0.0]
        axis[normal] = 1.0
        cos, sin = self.rotation
        self.hold(
            "arc",
            p=self.machine(*end),
            c=self.machine(*centre),
            n=[axis[0] * cos - axis[1] * sin, axis[0] * sin + axis[1] * cos, axis[2]],
            turns=int(turns),
            f=self.feed * INCH_MM,
        )

    def dwell(self, seconds) -> None:
        self.hold("dwell", t=seconds)


def original_line(marked_line: int) -> int:
    """Line of the program of a line number the interpreter reports for the marked program (module docstring)."""
    return (marked_line + 1) // 2


def main(program: str, workdir: str) -> int:
    """Interpret ``program`` and print its records (module docstring); returns the exit code."""
    work = Path(workdir)
    tools = {int(k): tuple(v) for k, v in json.loads((work / "tools.json").read_text()).items()}
    table = work / "tool.tbl"
    table.write_text("".join(f"T{n} P{n} Z{length:.9f} D{diameter:.9f}\n" for n, (length, diameter) in tools.items()))
    empty = work / "empty.ngc"
    empty.write_text("%\n%\n")
    # LinuxCNC's own tool-table loader writes the tool-data map (HOME/.tool.mmap) that T words are looked up in.
    subprocess.run(
        ["rs274", "-g", "-t", str(table), "-v", str(work / "scratch.var"), str(empty)],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        check=True,
        timeout=60,
    )
    sys.path.append(GCODE_MODULE_DIR)
    import gcode  # noqa: PLC0415 (LinuxCNC's module, only here)

    if ctypes.CDLL("libtooldata.so.0")._Z14tool_mmap_userv() != 0:  # tool_mmap_user(): attach to that map
        raise RuntimeError("cannot attach to LinuxCNC's tool-data map")
    marked = work / "marked.ngc"
    marked.write_text("".join(f"{line}\n{MARKER}\n" for line in Path(program).read_text().splitlines()))
    canon = Canon(work, tools)
    result, line = gcode.parse(str(marked), canon, UNIT_CODE, INIT_CODE)
    canon.release(canon.state)
    error = None
    if result > gcode.MIN_ERROR:
        error = re.sub(r"line: (\d+)", lambda m: f"line: {original_line(int(m.group(1)))}", gcode.strerror(result))
        error = error.replace(str(marked), program)
    print(json.dumps({"k": "end", "result": result, "line": original_line(line), "error": error}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(*sys.argv[1:]))
