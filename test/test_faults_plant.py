"""Plant killed (SIGKILL) mid-run: controller and recorder notice the silence, log it and exit cleanly.

The controller exits 0 after ``state_timeout`` s without a state (plant not finished); the recorder closes
the bag after ``data_timeout_s`` s without any message (stop reason ``no data …``, marked incomplete) and
exits 0. Both timeouts are set to 1 s here (defaults 5 s and 10 s). The bag holds every step up to the
kill and `millbot compare` reads it.
"""

from __future__ import annotations

import signal
import time
from pathlib import Path

import numpy as np

from millbot_bringup import bagio, shm
from millbot_bringup.cli import main as millbot
from millbot_graph import (
    DETECTION_MARGIN_S,
    KILL_LAG_S,
    log_line,
    log_time,
    params_files,
    start_nodes,
    wait_exit,
    wait_for_steps,
    write_scenario,
)
from rosproc import RosGraph

TIMEOUT = 1.0  # s: controller state_timeout and recorder data_timeout_s


def test_controller_and_recorder_exit_cleanly_when_the_plant_is_killed(
    ros_graph: RosGraph, tmp_path: Path, capsys
) -> None:
    scenario = write_scenario(tmp_path / "plant_killed.yaml", duration=3.0)
    files = params_files(
        scenario, tmp_path / "run", {"controller": {"state_timeout": TIMEOUT}, "recorder": {"data_timeout_s": TIMEOUT}}
    )
    nodes = start_nodes(ros_graph, files)
    wait_for_steps(tmp_path / "run" / "bag", 100, nodes["plant"])
    killed_at = time.time()
    assert not [name for name, node in nodes.items() if shm.process_shm_files(node.pid)]  # UDP only (rosproc)
    nodes["plant"].stop(signal.SIGKILL)
    controller_code, controller_exit = wait_exit(nodes["controller"], timeout=TIMEOUT + 10)
    recorder_code, recorder_exit = wait_exit(nodes["recorder"], timeout=TIMEOUT + 10)
    assert controller_code == 0 and recorder_code == 0
    noticed = log_time(nodes["controller"], r"no state for \d+\.\d s \(> state_timeout\): plant gone\? exiting")
    stop_line = r"stop reason: no data for 1 s \(plant gone\?\) \(last message (\d+\.\d+) s before the stop\)"
    closed, line = log_line(nodes["recorder"], stop_line)
    # The recorder is the slowest reader: after the kill it still takes the messages queued for it (none is lost),
    # so its silence starts at its last message, not at the kill. Its watchdog is checked from there, and the
    # drain (last message − kill) is reported.
    recorder_quiet = float(line[1])
    drained = closed - recorder_quiet - killed_at

    run = bagio.read_run(tmp_path / "run" / "bag")
    assert not run.complete and run.metadata[bagio.STOP_REASON_KEY] == "no data for 1 s (plant gone?)"
    distinct = np.unique(run.t)
    np.testing.assert_allclose(distinct, np.arange(len(distinct)) * 1e-3, rtol=0, atol=1e-9)
    assert 0.05 < distinct[-1] < 3.0 and run.plant_status[-1]["state"] == "running"
    # every command answers a recorded state, except possibly one for the step after the last recorded state: the
    # SIGKILL can fall between the plant's sends of that state to its two readers (controller, recorder)
    steps, answered = (set(np.rint(t * 1e3).astype(int)) for t in (distinct, run.command.t))
    assert answered <= steps | {max(steps) + 1}
    assert millbot(["compare", str(run.bag), "-o", str(tmp_path / "compare"), "--no-figures"]) == 0
    with capsys.disabled():
        print(
            f"\nplant SIGKILL → controller noticed after {noticed - killed_at:.2f} s (exit at "
            f"{controller_exit - killed_at:.2f} s), "
            f"recorder closed the bag after {closed - killed_at:.2f} s (exit at {recorder_exit - killed_at:.2f} s; it "
            f"took queued messages for {drained:.2f} s after the kill, then was quiet for {recorder_quiet:.2f} s); "
            f"timeouts {TIMEOUT} s, last step t = {distinct[-1]:.3f} s"
        )
    # counted from the last state each received, which can precede killed_at (KILL_LAG_S)
    assert TIMEOUT - KILL_LAG_S <= noticed - killed_at < TIMEOUT + DETECTION_MARGIN_S, noticed - killed_at
    assert TIMEOUT <= recorder_quiet < TIMEOUT + DETECTION_MARGIN_S, line[0]
    assert closed - killed_at >= TIMEOUT - KILL_LAG_S, line[0]
