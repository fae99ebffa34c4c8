"""`millbot run` interrupted with Ctrl-C: every child exits, no orphan remains, the bag is closed.

The runner is started as its own process group (as a shell starts a foreground job) and Ctrl-C is sent
the way a terminal sends it: SIGINT to that process group. The runner's children run in their own
sessions, so only the runner gets it and must stop them itself. Checked by pid: the four node pids seen
while it ran are gone, and no live process is left in the runner's or the children's process groups.
Two moments: while the nodes are still starting (importing: a SIGINT there can be swallowed by Python, so
the runner repeats it every second) and in the middle of the run. Nodes SIGKILLed during a run with shared
memory (LOCALHOST discovery) leave no file of theirs in /dev/shm once the runner has ended.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from millbot_bringup import bagio, shm
from millbot_graph import wait_for_steps, write_scenario
from rosproc import RosGraph, alive, child_pids, group_members


def wait_for_children(pid: int, count: int, timeout: float = 60.0) -> list[int]:
    """The runner's child pids once it has started ``count`` of them."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        children = child_pids(pid)
        if len(children) >= count:
            return children
        time.sleep(0.02)
    pytest.fail(f"the runner started only {child_pids(pid)} within {timeout} s")


@pytest.mark.parametrize("moment", ["starting", "running"])
def test_ctrl_c_stops_every_node_and_closes_the_bag(ros_graph: RosGraph, tmp_path: Path, moment: str) -> None:
    scenario = write_scenario(tmp_path / "interrupted.yaml", duration=5.0)
    out = tmp_path / "run"
    runner = ros_graph.start(
        "millbot_run", ["millbot", "run", str(scenario), "-o", str(out), "--quiet"], new_session=True
    )
    children = wait_for_children(runner.pid, 4)
    if moment == "running":  # until the live bag (flushed every 0.5 s) holds 100 steps
        wait_for_steps(out / "bag", 100, runner)
    else:
        time.sleep(0.3)
    groups = {os.getpgid(runner.pid), *children}  # each child leads its own session/process group
    interrupted = time.monotonic()
    os.killpg(runner.pid, signal.SIGINT)  # Ctrl-C
    assert runner.wait(timeout=30) == 1
    stopped_in = time.monotonic() - interrupted
    # SIGINT repeated each second: no wait for the 10 s SIGKILL grace (a node planning in its constructor under load
    # takes the repeated SIGINT only after planning: seconds)
    assert stopped_in < 9.5, runner.output()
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


@pytest.fixture
def shm_graph(tmp_path: Path) -> Iterator[RosGraph]:
    """A RosGraph run as a user runs the graph: LOCALHOST discovery, so rmw_fastrtps adds shared memory."""
    with RosGraph(tmp_path, shared_memory=True) as graph:
        yield graph


def test_killed_nodes_leave_no_shared_memory_behind(shm_graph: RosGraph, tmp_path: Path) -> None:
    scenario = write_scenario(tmp_path / "killed.yaml", duration=5.0)
    out = tmp_path / "run"
    before = shm.fastdds_files()
    runner = shm_graph.start("millbot_run", ["millbot", "run", str(scenario), "-o", str(out), "--quiet"])
    children = wait_for_children(runner.pid, 4)
    wait_for_steps(out / "bag", 100, runner)
    used = set().union(*(shm.process_shm_files(pid) for pid in children))
    assert any(name.startswith("fastrtps_port") for name in used), used  # the run really used shared memory
    for pid in children:  # every node still running dies without cleaning up
        if alive(pid):
            os.kill(pid, signal.SIGKILL)
    assert runner.wait(timeout=30) == 1 and "exited with code -9" in runner.output(), runner.output()
    created = {name for name, _ in shm.fastdds_files() - before}  # (only the run's own files: see shm_domain_id)
    assert not (created & used) - shm.files_in_use(), (created & used) - shm.files_in_use()


def test_remove_unused_keeps_older_files_and_files_in_use(tmp_path: Path) -> None:
    (tmp_path / "fastrtps_port7000").write_bytes(b"old")
    before = shm.fastdds_files(tmp_path)
    for name in (
        "fastrtps_port7001",
        "fastrtps_port7001_el",
        "sem.fastrtps_port7001_mutex",
        "fastrtps_0123456789abcdef",
        "other_file",
    ):
        (tmp_path / name).write_bytes(b"new")
    with open(tmp_path / "fastrtps_0123456789abcdef", "rb"):  # held open by this live process
        removed = shm.remove_unused(before, tmp_path)
    assert removed == ["fastrtps_port7001", "fastrtps_port7001_el", "sem.fastrtps_port7001_mutex"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "fastrtps_0123456789abcdef",
        "fastrtps_port7000",
        "other_file",
    ]
