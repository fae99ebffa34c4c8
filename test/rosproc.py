"""Run ROS 2 node processes for a test in a private network namespace, and always clean them up.

Recipe (measured on this machine, Fast DDS from the PyPI Jazzy wheels, as root):

- ``unshare -n`` gives a process its own network namespace with only a loopback device, which is DOWN:
  ``ip link set lo up`` is needed first, or nothing is discovered at all.
- Two processes started with *separate* ``unshare -n`` never discover each other (discovery is UDP on
  each namespace's own loopback), so every process of one test must share ONE namespace: a holder
  process ``unshare -n bash -c 'ip link set lo up; echo ready; exec sleep infinity'`` owns it and each
  node is started as ``nsenter --net=/proc/<holder>/ns/net <argv>``. nsenter only calls setns() and
  execs the program, so the Popen pid *is* the node's pid and signals reach the node directly.
- Fast DDS's shared-memory transport (the /dev/shm segments are not namespaced) works between processes
  of one namespace. Because those segments are named after ports derived from the domain id, every test
  still gets its own ROS_DOMAIN_ID (``unique_domain_id``), so two tests running at once cannot mix.
- Environment: scripts/env.sh (AMENT_PREFIX_PATH, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, RMW) plus
  PYTHONPATH = the five source packages, so nodes run the working tree without a rebuild.

Fixture ``ros_graph`` yields a ``RosGraph`` (namespace + started processes); at teardown every process
still running gets SIGINT, then SIGKILL after a timeout, and the holder is killed — also when the test
failed. Processes are only ever signalled by their own pid.
"""
from __future__ import annotations

import itertools
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_DOMAIN_COUNTER = itertools.count()


def unique_domain_id() -> int:
    """A ROS_DOMAIN_ID in 110..209 (valid for Fast DDS' port mapping), different per call and process."""
    return 110 + (os.getpid() * 7 + next(_DOMAIN_COUNTER)) % 100


def ros_environment(domain_id: int) -> dict[str, str]:
    """The environment of scripts/env.sh, the source packages on PYTHONPATH and ``domain_id``."""
    dump = subprocess.run(["bash", "-c", f"source {ROOT / 'scripts' / 'env.sh'} && env -0"], check=True,
                          capture_output=True).stdout
    env = dict(item.split("=", 1) for item in dump.decode().split("\0") if "=" in item)
    sources = [str(p) for p in sorted((ROOT / "src").iterdir()) if p.is_dir()]
    env["PYTHONPATH"] = os.pathsep.join(sources + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["PYTHONUNBUFFERED"] = "1"
    env["RCUTILS_LOGGING_BUFFERED_STREAM"] = "0"
    return env


class NodeProcess:
    """One process of the graph; its stdout and stderr go to ``log_path``."""

    def __init__(self, name: str, argv: Sequence[str], env: dict[str, str], log_path: Path) -> None:
        self.name = name
        self.log_path = log_path
        self._log = log_path.open("wb")
        self.popen = subprocess.Popen(argv, env=env, stdout=self._log, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL)

    @property
    def pid(self) -> int:
        """The node's pid (nsenter execs the program)."""
        return self.popen.pid

    def output(self) -> str:
        """Everything the process printed so far."""
        return self.log_path.read_text(errors="replace")

    def wait_for(self, pattern: str, timeout: float = 20.0) -> re.Match:
        """Wait until the output matches ``pattern``; fails the test (with the output) on timeout or exit."""
        deadline = time.monotonic() + timeout
        regex = re.compile(pattern)
        while True:
            match = regex.search(self.output())
            if match:
                return match
            if self.popen.poll() is not None:
                pytest.fail(f"{self.name} exited with {self.popen.returncode} before printing {pattern!r}:\n{self.output()}")
            if time.monotonic() > deadline:
                pytest.fail(f"{self.name} did not print {pattern!r} within {timeout} s:\n{self.output()}")
            time.sleep(0.05)

    def wait(self, timeout: float = 20.0) -> int:
        """Wait for the process to exit by itself; fails the test on timeout."""
        try:
            return self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            pytest.fail(f"{self.name} still running after {timeout} s:\n{self.output()}")

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Send ``sig`` to the process (by pid); SIGKILL if it has not exited after ``timeout``; return code."""
        if self.popen.poll() is None:
            self.popen.send_signal(sig)
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
        self._log.close()
        return self.popen.returncode


class RosGraph:
    """A private network namespace and the node processes started in it (see module docstring)."""

    def __init__(self, log_dir: Path, domain_id: int | None = None) -> None:
        self.log_dir = log_dir
        self.env = ros_environment(unique_domain_id() if domain_id is None else domain_id)
        self.holder = subprocess.Popen(["unshare", "-n", "bash", "-c", "ip link set lo up && echo ready && exec sleep infinity"],
                                       stdout=subprocess.PIPE, stdin=subprocess.DEVNULL)
        if self.holder.stdout.readline().strip() != b"ready":
            self.holder.kill()
            raise RuntimeError("could not create a network namespace with loopback up (needs root: unshare -n)")
        self.processes: list[NodeProcess] = []

    def start(self, name: str, argv: Sequence[str]) -> NodeProcess:
        """Start ``argv`` inside the namespace with the graph's environment."""
        command = ["nsenter", f"--net=/proc/{self.holder.pid}/ns/net", *argv]
        process = NodeProcess(name, command, self.env, self.log_dir / f"{name}.log")
        self.processes.append(process)
        return process

    def python(self, name: str, *args: str) -> NodeProcess:
        """Start ``python <args>`` (the venv interpreter running the tests) in the namespace."""
        return self.start(name, [sys.executable, *args])

    def close(self, timeout: float = 5.0) -> None:
        """Stop every process still running (SIGINT, then SIGKILL), then the namespace holder."""
        for process in self.processes:
            process.stop(signal.SIGINT, timeout)
        self.holder.kill()
        self.holder.wait()


@pytest.fixture
def ros_graph(tmp_path: Path) -> Iterator[RosGraph]:
    """A RosGraph for one test, torn down even when the test fails."""
    graph = RosGraph(tmp_path)
    try:
        yield graph
    finally:
        graph.close()
