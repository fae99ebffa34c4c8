"""Bad tool paths through `millbot plan` and through the planner node.

Each bad file is a copy of a good one (config/toolpaths/table1_example.csv, arc.ngc) with one defect (G-code
through LinuxCNC's interpreter, and through the built-in one for the ``gcode_builtin_`` cases);
`millbot plan` must exit 2 with one message naming the file, the line (and column or word) or the path
position, and write no trajectory file. The planner node given the unreachable path must exit 2 and
publish nothing: a listener on its three latched topics (transient local, so it would get even a plan
published before it subscribed) hears only the plan of a good planner started afterwards.
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import pytest

from millbot_bringup.cli import main as millbot
from millbot_bringup.runner import node_command, write_params_file
from rosproc import RosGraph

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
CSV = (ROOT / "config" / "toolpaths" / "table1_example.csv").read_text().splitlines()[:12]  # comment, header, 10 points
GCODE = (ROOT / "config" / "toolpaths" / "arc.ngc").read_text()


def csv_with(
    point: int,
    column: str | None = None,
    value: str | None = None,
    drop: str | None = None,
    copy_previous: bool = False,
) -> str:
    """The 10-point CSV with one defect at data row ``point`` (1-based, file line point + 2)."""
    header = CSV[1].split(",")
    rows = [line.split(",") for line in CSV[2:]]
    if column is not None:
        rows[point - 1][header.index(column)] = value
    if copy_previous:
        rows[point - 1][1:] = rows[point - 2][1:]
    keep = [i for i, name in enumerate(header) if name != drop]
    return "\n".join([CSV[0]] + [",".join(row[i] for i in keep) for row in [header] + rows]) + "\n"


CASES = {  # name: (file name, content, expected message pattern)
    "csv_missing_column": ("path.csv", csv_with(1, drop="y_mm"), r"path\.csv:2: missing column 'y_mm'"),
    "csv_text_in_number": (
        "path.csv",
        csv_with(3, "z_mm", "deep"),
        r"path\.csv:5, column 4 'z_mm': not a number: 'deep'",
    ),
    "csv_nan": (
        "path.csv",
        csv_with(4, "x_mm", "nan"),
        r"path\.csv:6, column 2 'x_mm': value must be finite, got 'nan'",
    ),
    "csv_duplicate_point": (
        "path.csv",
        csv_with(5, copy_previous=True),
        r"path\.csv:7: point 5 duplicates the previous point \(.*path\.csv:6\)",
    ),
    "csv_unreachable_point": (
        "path.csv",
        csv_with(1, "x_mm", "1500.0"),
        r"unreachable path sample \d+ \(t = [\d.]+ s, position \[1500\.0, -30\.0, [\d.]+\] mm in the jig frame\)",
    ),
    "gcode_unused_word": (
        "path.ngc",
        GCODE.replace("G0 Z2\n", "G0 Z2 Q3\n"),
        r"path\.ngc:9: Q word with no G5, G10, G64, .* that uses it",
    ),
    "gcode_no_first_feed": (
        "path.ngc",
        GCODE.replace("G1 Z-0.2 F800\n", "G1 Z-0.2\n"),
        r"path\.ngc:5: Cannot do g1 with zero feed rate",
    ),
    "gcode_builtin_unsupported_word": (
        "path.ngc",
        GCODE.replace("G0 Z2\n", "G0 Z2 Q3\n"),
        r"path\.ngc:9: word 'Q3': letter Q is not supported",
    ),
    "gcode_builtin_no_first_feed": (
        "path.ngc",
        GCODE.replace("G1 Z-0.2 F800\n", "G1 Z-0.2\n"),
        r"path\.ngc:5: word 'G1': cutting move without a feed",
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_millbot_plan_refuses_a_bad_tool_path_naming_where(tmp_path: Path, capsys, case: str) -> None:
    name, content, pattern = CASES[case]
    path = tmp_path / name
    path.write_text(content)
    out = tmp_path / "trajectory.npz"
    interpreter = ["--interpreter", "builtin"] if "_builtin_" in case else []
    assert millbot(["plan", str(path), "--robot", "robot8", "-o", str(out), *interpreter]) == 2
    error = capsys.readouterr().err
    assert re.search(pattern, error), error
    assert error.count("\n") == 1 and not out.exists()  # one message, no half-written result


def test_the_good_base_files_plan(tmp_path: Path) -> None:
    """The defects above are the only problem: the unmodified copies plan."""
    (tmp_path / "path.csv").write_text(csv_with(1))
    (tmp_path / "path.ngc").write_text(GCODE)
    for name in ("path.csv", "path.ngc"):
        assert millbot(["plan", str(tmp_path / name), "--robot", "robot8", "-o", str(tmp_path / f"{name}.npz")]) == 0


def test_planner_node_exits_2_and_publishes_nothing_for_an_unreachable_point(
    ros_graph: RosGraph, tmp_path: Path
) -> None:
    listener = ros_graph.python(
        "listener",
        str(HERE / "ros_probe.py"),
        "listen",
        "/millbot/trajectory",
        "/millbot/tool_path",
        "/millbot/plan_info",
    )
    listener.wait_for(r'"listening": true')
    for name, content in (("far.csv", csv_with(1, "x_mm", "1500.0")), ("good.csv", csv_with(1))):
        (tmp_path / name).write_text(content)
        write_params_file(
            tmp_path / f"{name}.yaml",
            "planner",
            {"robot": "robot8", "toolpath.source": "csv", "toolpath.file": str(tmp_path / name)},
        )
    bad = ros_graph.start("planner_far", node_command("planner", tmp_path / "far.csv.yaml"))
    assert bad.wait(timeout=60) == 2
    assert re.search(r"\[ERROR\] unreachable path sample \d+ .*position \[1500\.0,", bad.output()), bad.output()
    good = ros_graph.start("planner_good", node_command("planner", tmp_path / "good.csv.yaml"))
    chunks = int(good.wait_for(r"planned \d+ waypoints at 1000 Hz in (\d+) chunks", timeout=60).group(1))
    deadline = time.monotonic() + 20
    while listener.output().count('"topic"') < 1 + 2 * chunks and time.monotonic() < deadline:
        time.sleep(0.1)
    heard = [json.loads(line) for line in listener.output().splitlines() if '"topic"' in line]
    assert sorted(m["topic"] for m in heard) == (
        ["/millbot/plan_info"] + ["/millbot/tool_path"] * chunks + ["/millbot/trajectory"] * chunks
    ), heard
    (info,) = [m["text"] for m in heard if m["topic"] == "/millbot/plan_info"]
    assert "good.csv" in info and "far.csv" not in info and f"trajectory_chunks: {chunks}" in info


def test_a_subscriber_that_joins_after_the_planner_published_gets_every_chunk(
    ros_graph: RosGraph, tmp_path: Path
) -> None:
    """Transient local with PLAN_DEPTH: a late joiner (a recorder started after planning) receives all plan chunks."""
    (tmp_path / "good.csv").write_text(csv_with(1))
    write_params_file(
        tmp_path / "planner.yaml",
        "planner",
        {
            "robot": "robot8",
            "toolpath.source": "csv",
            "chunk_waypoints": 500,
            "toolpath.file": str(tmp_path / "good.csv"),
        },
    )
    planner = ros_graph.start("planner", node_command("planner", tmp_path / "planner.yaml"))
    chunks = int(planner.wait_for(r"planned \d+ waypoints at 1000 Hz in (\d+) chunks", timeout=60).group(1))
    assert chunks == 11  # 5376 waypoints, 500 a chunk, one shared at each boundary
    late = ros_graph.python(
        "late_listener", str(HERE / "ros_probe.py"), "listen", "/millbot/trajectory", "/millbot/tool_path"
    )
    deadline = time.monotonic() + 30
    while late.output().count('"topic"') < 2 * chunks and time.monotonic() < deadline:
        time.sleep(0.1)
    heard = [json.loads(line)["topic"] for line in late.output().splitlines() if '"topic"' in line]
    assert heard.count("/millbot/trajectory") == heard.count("/millbot/tool_path") == chunks, heard
