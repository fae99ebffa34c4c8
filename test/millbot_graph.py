"""The real millbot node graph for fault, bad-input and multi-host tests, started piece by piece.

Nodes are started exactly as `millbot run` starts them (``runner.write_node_params`` + ``runner.node_command``:
the installed executables with ``--ros-args --params-file <out>/params/<node>.yaml``), but by the test,
inside a ``rosproc.RosGraph`` (private network namespace, unique ROS_DOMAIN_ID, cleanup by pid), so that a
test can kill, stop or replace single nodes. ``raw_payloads`` reads a bag's serialized messages per topic
for byte-level comparisons of two runs.
"""

from __future__ import annotations

import re
import time
from pathlib import Path
from typing import Any

import yaml
from rosbags.rosbag2 import Reader

from millbot_bringup import bagio
from millbot_bringup.runner import NODES, node_command, write_node_params
from millbot_bringup.scenario import load_scenario
from millbot_common.messages import TOPICS, decode_string
from rosproc import NodeProcess, RosGraph

# Wall-clock margin of the fault tests' detection checks (timeout ≤ detection < timeout + margin): the watchdogs
# run every 0.05 s (plant) / 0.1 s (recorder), the rest is scheduling on the shared 2-core machine under the
# CPU burner of `make soak` (measured up to 0.51 s late). A safety net only: where the detection has a
# simulated time, the tests check it exactly there.
DETECTION_MARGIN_S = 1.0
# A timeout counts from the victim's last message, which can precede the test's kill time by the victim's own
# reaction time (a descheduled process): the lower bound of a measured detection latency allows this much.
KILL_LAG_S = 0.1
# The six stamped stream topics, written out (the tests' independent truth, not the topic table).
STREAMS = (
    "/clock",
    "/joint_states",
    "/millbot/command",
    "/millbot/controller_state",
    "/millbot/cutting_wrench",
    "/millbot/generalized_force",
)
NODE_NAMES = tuple(name for name, _, _ in NODES)  # start order of the runner: recorder first
STRING_TOPICS = {spec.name for spec in TOPICS if spec.msgtype == "std_msgs/msg/String"}
LOG_LINE = re.compile(r"^\[(?P<level>\w+)\] \[(?P<time>\d+\.\d+)\] \[(?P<node>[\w.]+)\]: (?P<text>.*)$", re.M)


def write_scenario(path: Path, **scenario: Any) -> Path:
    """A scenario file: the default 8-DOF fuzzy scenario's settings, replaced/extended by ``scenario``."""
    base = {
        "name": path.stem,
        "robot": "robot8",
        "duration": 0.3,
        "control_rate": 1000.0,
        "mode": "lockstep",
        "toolpath": {"source": "default", "approach_mm": 0.0},
        "cutting": {"preset": "seed000", "coefficients": "case1"},
        "controller": "fuzzy.yaml",
    }
    path.write_text(yaml.safe_dump({"scenario": {**base, **scenario}}, sort_keys=False))
    return path


def params_files(
    scenario_path: Path, out_dir: Path, overrides: dict[str, dict[str, Any]] | None = None
) -> dict[str, Path]:
    """The runner's params files for the scenario, with ``overrides`` ({node: {parameter: value}}) merged in."""
    files = write_node_params(load_scenario(str(scenario_path)), out_dir)
    for node, values in (overrides or {}).items():
        document = yaml.safe_load(files[node].read_text())
        document[node]["ros__parameters"].update(values)
        files[node].write_text(yaml.safe_dump(document, sort_keys=True))
    return files


def start_nodes(graph: RosGraph, files: dict[str, Path], names: tuple[str, ...] = NODE_NAMES) -> dict[str, NodeProcess]:
    """Start the named nodes in the runner's order; each has started when it returns (pid known)."""
    return {name: graph.start(name, node_command(name, files[name])) for name in NODE_NAMES if name in names}


def log_line(
    process: NodeProcess, pattern: str, timeout: float = 30.0, after: float = 0.0
) -> tuple[float, re.Match[str]]:
    """(wall time in s since the epoch from the ROS log line, match of ``pattern`` in its text) of the first log line
    at or after ``after`` whose text matches ``pattern``; waits up to ``timeout`` s for it."""
    deadline = time.monotonic() + timeout
    while True:
        for line in LOG_LINE.finditer(process.output()):
            found = re.search(pattern, line["text"]) if float(line["time"]) >= after else None
            if found:
                return float(line["time"]), found
        if process.popen.poll() is not None or time.monotonic() > deadline:
            raise AssertionError(f"{process.name}: no log line matching {pattern!r} after {after}:\n{process.output()}")
        time.sleep(0.05)


def log_time(process: NodeProcess, pattern: str, timeout: float = 30.0, after: float = 0.0) -> float:
    """Wall time of the first log line at or after ``after`` whose text matches ``pattern`` (see ``log_line``)."""
    return log_line(process, pattern, timeout, after)[0]


def recorded_steps(bag: Path) -> set[float]:
    """Stamps of /joint_states in a bag that is still being written (flushed every 0.5 s)."""
    try:
        return set(bagio.recover(bag).t.tolist())
    except bagio.BagError:  # not even the header yet
        return set()


def wait_for_steps(bag: Path, count: int, process: NodeProcess, timeout: float = 40.0) -> None:
    """Wait until the live bag holds ``count`` steps (simulated time, not a wall-clock guess of the throughput)."""
    deadline = time.monotonic() + timeout
    while len(recorded_steps(bag)) < count:
        assert time.monotonic() < deadline and process.popen.poll() is None, process.output()
        time.sleep(0.1)


def wait_exit(process: NodeProcess, timeout: float) -> tuple[int, float]:
    """(exit code, wall time of the exit) of a process expected to end by itself."""
    code = process.wait(timeout)
    return code, time.time()


def raw_payloads(bag: Path) -> dict[str, list[bytes]]:
    """Every serialized message of a closed bag per topic, in log-time order (rosbags' reader), with consecutive
    byte-identical copies collapsed: the plant re-sends the state of step 0 every 0.2 s until the controller
    answers, and the controller answers each copy, so how many copies a run has depends on timing."""
    payloads: dict[str, list[bytes]] = {}
    with Reader(bag) as reader:
        for connection, _, raw in reader.messages():
            messages = payloads.setdefault(connection.topic, [])
            if not messages or messages[-1] != raw:
                messages.append(bytes(raw))
    return payloads


def payload_differences(a: dict[str, list[bytes]], b: dict[str, list[bytes]]) -> list[str]:
    """Where two bags' payloads differ: per topic, the message count or the first differing message index."""
    problems = []
    for topic in sorted(set(a) | set(b)):
        left, right = a.get(topic, []), b.get(topic, [])
        if len(left) != len(right):
            texts = [[decode_string(m) for m in side] for side in (left, right)] if topic in STRING_TOPICS else ""
            problems.append(f"{topic}: {len(left)} vs {len(right)} messages {texts}")
        elif left != right:
            problems.append(
                f"{topic}: message {next(i for i, (x, y) in enumerate(zip(left, right)) if x != y)} differs"
            )
    return problems
