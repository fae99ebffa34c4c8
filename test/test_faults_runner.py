"""`millbot run` interrupted with Ctrl-C: every child exits, no orphan remains, the bag is closed.

The runner is started as its own process group (as a shell starts a foreground job) and Ctrl-C is sent
the way a terminal sends it: SIGINT to that process group. The runner's children run in their own
sessions, so only the runner gets it and must stop them itself. Checked by pid: the four node pids seen
while it ran are gone, and no live process is left in the runner's or the children's process groups.
Two moments: while the nodes are still starting (importing: a SIGINT there can be swallowed by Python, so
the runner repeats it every second) and in the middle of the run.
"""
from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest
from millbot_bringup import bagio
from millbot_graph import write_scenario
from rosproc import RosGraph, alive, child_pids, group_members, ros_graph  # noqa: F401  (fixture)


def wait_for_children(pid: int, count: int, timeout: float = 20.0) -> list[int]:
    """The runner's child pids once it has started ``count`` of them."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        children = child_pids(pid)
        if len(children) >= count:
            return children
        time.sleep(0.02)
    pytest.fail(f"the runner started only {child_pids(pid)} within {timeout} s")


def recorded_steps(bag: Path) -> set[float]:
    """Stamps of /joint_states in a bag that is still being written."""
    try:
        return set(bagio.recover(bag).t.tolist())
    except bagio.BagError:  # not even the header yet
        return set()


@pytest.mark.parametrize("moment", ["starting", "running"])
def test_ctrl_c_stops_every_node_and_closes_the_bag(ros_graph: RosGraph, tmp_path: Path, moment: str) -> None:
    scenario = write_scenario(tmp_path / "interrupted.yaml", duration=5.0)
    out = tmp_path / "run"
    runner = ros_graph.start("millbot_run", ["millbot", "run", str(scenario), "-o", str(out), "--quiet"], new_session=True)
    children = wait_for_children(runner.pid, 4)
    if moment == "running":  # until the live bag (flushed every 0.5 s) holds 100 steps
        deadline = time.monotonic() + 40
        while not (out / "bag").exists() or len(recorded_steps(out / "bag")) < 100:
            assert time.monotonic() < deadline and runner.popen.poll() is None, runner.output()
            time.sleep(0.2)
    else:
        time.sleep(0.3)
    groups = {os.getpgid(runner.pid), *children}  # each child leads its own session/process group
    interrupted = time.monotonic()
    os.killpg(runner.pid, signal.SIGINT)  # Ctrl-C
    assert runner.wait(timeout=30) == 1
    stopped_in = time.monotonic() - interrupted
    assert stopped_in < 6.0, runner.output()  # SIGINT repeated each second: no wait for the 10 s SIGKILL grace
    assert "run failed: interrupted (Ctrl-C): every node stopped" in runner.output()
    assert not [pid for pid in children if alive(pid)], "orphaned node processes"
    assert not [pid for group in groups for pid in group_members(group)], "processes left in the run's process groups"
    if moment == "running":
        run = bagio.read_run(out / "bag")  # closed: summary, footer, metadata.yaml
        assert not run.complete and run.metadata[bagio.STOP_REASON_KEY] == "stopped" and len(run.t) >= 100
        assert f"the bag {out / 'bag'} is closed and marked incomplete" in runner.output()
    else:  # nodes still importing/planning: either no bag yet or a closed one, never a half-written one
        assert not (out / "bag").exists() or bagio.bag_problems(out / "bag") == ()
    print(f"Ctrl-C while {moment}: runner and its {len(children)} nodes gone after {stopped_in:.2f} s")
