"""A LinuxCNC tool table file (``T1 P1 Z12.5 D6 ;comment`` per line, mm) → {tool number: Tool} (SI).

The format is LinuxCNC's (``tool.tbl``), so a table from a LinuxCNC machine works as it is: T tool number, P pocket
(not used: the robot changes no tools), Z length (tool length offset, G43 H), D diameter (cutter compensation
G41/G42); the other offset words (X Y A B C U V W, lathe I J Q) must be zero or absent: a robot tool has only a
length. Every error names the file and the line.
"""

from __future__ import annotations

import re
from pathlib import Path

from millbot_common.units import MM

from .gcode_settings import Tool

_WORD = re.compile(r"\s*([A-Za-z])\s*([-+]?(?:\d+\.?\d*|\.\d+))")
_UNUSED = set("XYABCUVWIJQ")


def parse_tool_table(text: str, source: str) -> dict[int, Tool]:
    """Tools of a tool table given as text (``source`` names it in errors)."""
    tools: dict[int, Tool] = {}
    for number, raw in enumerate(text.splitlines(), start=1):
        where = f"{source}:{number}"
        line = raw.split(";", 1)[0].strip()
        if not line:
            continue
        words: dict[str, float] = {}
        position = 0
        while position < len(line):
            match = _WORD.match(line, position)
            if match is None:
                raise ValueError(f"{where}: cannot read a tool table word at '{line[position:].strip()}'")
            letter, value = match.group(1).upper(), float(match.group(2))
            if letter in words:
                raise ValueError(f"{where}: word {letter} appears twice")
            if letter not in "TPZD" and letter not in _UNUSED:
                raise ValueError(f"{where}: unknown tool table word '{match.group(0).strip()}'")
            if letter in _UNUSED and value != 0:
                raise ValueError(f"{where}: offset {letter} is not supported (a robot tool has a length Z only)")
            words[letter] = value
            position = match.end()
        if "T" not in words or words["T"] != int(words["T"]) or not 0 < words["T"] < 1000:
            raise ValueError(f"{where}: each line needs a tool number T1..T999")
        tool = int(words["T"])
        if tool in tools:
            raise ValueError(f"{where}: tool T{tool} is listed twice")
        try:
            tools[tool] = Tool(length=words.get("Z", 0.0) * MM, diameter=words.get("D", 0.0) * MM)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
    return tools


def read_tool_table(path: str | Path) -> dict[int, Tool]:
    """Tools of a tool table file."""
    path = Path(path)
    return parse_tool_table(path.read_text(), str(path))
