"""Child process of the LinuxCNC front end: runs LinuxCNC's RS274/NGC interpreter (its `gcode` module) on one
program and prints its canonical moves as JSON lines in the machine frame (mm, mm/min, s, rpm).

Run by ``millbot_planner.linuxcnc`` only, never imported by it: the `gcode` module is a C extension that
segfaults when a canon callback is missing or returns the wrong type, so it runs in its own process and a crash
is a reported error, not a dead planner. ``python -m millbot_planner.linuxcnc_child PROGRAM WORKDIR``; WORKDIR
holds ``rs274ngc.var`` (parameters: work offsets, G28/G30 positions, in mm: a millimetre machine),
``tools.json`` ({tool number: [length, diameter]} in mm) and is the HOME of this process, where LinuxCNC's
own ``rs274 -t`` writes the tool-data map (``.tool.mmap``) that the interpreter's T words read.

Records (one JSON object per line, ``l`` = the program's line number):
``{"k": "G0", "l", "p": [x, y, z], "s": signed rpm (+ M3, − M4, 0 off)}``,
``{"k": "G1", "l", "p", "f": mm/min, "s", "x": exact stop}``,
``{"k": "arc", ..., "c": centre, "n": plane normal (the + side that counter-clockwise is seen from),
"turns": signed turn count (+ ccw; |turns| − 1 extra full circles)}``, ``{"k": "dwell", "l", "t": s}``,
``{"k": "tool", "l"}`` (tool change: exact stop), ``{"k": "unsupported", "l", "what": text}`` (rotary axes,
probing, inverse-time feed: the robot cannot do them) and last ``{"k": "end", "result", "line", "error"}``.
"""

from __future__ import annotations

import ctypes
import json
import math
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
FEED_MODES = {930: "inverse-time feed (G93)", 950: "feed per revolution (G95)"}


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
        self.position = [0.0] * 9  # canon position (program coordinates) [in]

    def emit(self, kind: str, **fields) -> None:
        print(json.dumps({"k": kind, "l": self.line, **fields}), flush=False)

    # --- state ---
    def next_line(self, state) -> None:
        self.line, self.state = state.sequence_number, state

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
        self.tool_length = self.tools.get(tool, (0.0, 0.0))[0]
        self.emit("tool")

    def get_tool(self, pocket):
        length, diameter = self.tools.get(pocket, (0.0, 0.0))
        return (pocket, 0.0, 0.0, float(length), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, float(diameter), 0.0, 0.0, 0)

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

    def spindle_rpm(self) -> float:
        state = self.state
        return {3: 1.0, 4: -1.0}.get(state.spindle, 0.0) * state.speed if state is not None else 0.0

    def exact_stop(self) -> bool:
        return self.state is not None and self.state.path_mode in EXACT_STOP_MODES

    def check_move(self, axes) -> bool:
        rotary = [name for name, before, after in zip("ABCUVW", self.position[3:], axes[3:]) if after != before]
        self.position = list(axes)
        if rotary:
            self.emit("unsupported", what=f"rotary/extra axis {', '.join(rotary)} moves (the robot path is X, Y, Z)")
        mode = self.state.feed_mode if self.state is not None else 940
        return not rotary and mode not in FEED_MODES

    def straight_traverse(self, *axes) -> None:
        if self.check_move(axes):
            self.emit("G0", p=self.machine(*axes[:3]), s=self.spindle_rpm())

    def straight_feed(self, *axes) -> None:
        if not self.check_move(axes):
            mode = self.state.feed_mode if self.state is not None else 940
            if mode in FEED_MODES:
                self.emit("unsupported", what=FEED_MODES[mode])
            return
        self.emit("G1", p=self.machine(*axes[:3]), f=self.feed * INCH_MM, s=self.spindle_rpm(), x=self.exact_stop())

    def straight_probe(self, *axes) -> None:
        self.emit("unsupported", what="probing (G38.x): the robot has no probe input")

    def rigid_tap(self, x, y, z, *rest) -> None:
        start = self.machine(*self.position[:3])
        self.emit("G1", p=self.machine(x, y, z), f=self.feed * INCH_MM, s=self.spindle_rpm(), x=True)
        self.emit("G1", p=start, f=self.feed * INCH_MM, s=-self.spindle_rpm(), x=True)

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
        self.emit(
            "arc",
            p=self.machine(*end),
            c=self.machine(*centre),
            n=[axis[0] * cos - axis[1] * sin, axis[0] * sin + axis[1] * cos, axis[2]],
            turns=int(turns),
            f=self.feed * INCH_MM,
            s=self.spindle_rpm(),
            x=self.exact_stop(),
        )

    def dwell(self, seconds) -> None:
        self.emit("dwell", t=seconds)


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
    canon = Canon(work, tools)
    result, line = gcode.parse(program, canon, UNIT_CODE, INIT_CODE)
    error = gcode.strerror(result) if result > gcode.MIN_ERROR else None
    print(json.dumps({"k": "end", "result": result, "line": line, "error": error}), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(*sys.argv[1:]))
