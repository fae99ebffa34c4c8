"""`millbot run`: the node graph as separate processes, exactly as `ros2 run … --ros-args --params-file …`.

For a scenario it writes one ROS 2 params file per node into ``<out>/params/``, finds each executable where
`ros2 run` does (ament index prefix + lib/<pkg>/<exe>), starts recorder, plant, controller and planner,
shows progress from /millbot/plant_status, and stops everything once the plant has finished and
the recorder has drained and closed the bag. A node that dies makes the run fail with that node's log; the
bag is kept (marked incomplete by the recorder); on a plant fault the recorder first drains and closes the
bag by itself, so the bag holds everything up to the fault and says why it ended. Ctrl-C stops every child
(SIGINT, then SIGKILL after a grace period), so no orphan remains and the bag is closed. At the end the
runner removes the Fast DDS shared-memory files created during the run that no live process uses (what a
killed node leaves in /dev/shm, see ``shm``).

``write_node_params`` and ``node_command`` are the two halves of a start: the params files and the exact
command line of each node. They are public so that nodes can be started elsewhere with the very same
files, e.g. on separate machines (docs/MULTIHOST.md; ``millbot run --params-only``).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rclpy
import yaml
from ament_index_python.packages import get_package_prefix
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String

from millbot_common.messages import Topic
from millbot_common.ros_support import subscription

from . import shm
from .scenario import RunError, Scenario

NODES = (  # start order: the recorder first so that it sees everything
    ("recorder", "millbot_bringup", "recorder"),
    ("plant", "millbot_dynamics", "plant"),
    ("controller", "millbot_fuzzy_ctrl", "controller"),
    ("planner", "millbot_planner", "planner"),
)
GRACE_S = 10.0
SIGINT_REPEAT_S = 1.0  # while stopping: SIGINT again to children still running after this long
FAULT_DRAIN_S = 5.0  # after a plant fault: how long the recorder may take to drain and close by itself


def executable(package: str, name: str) -> Path:
    """Where `ros2 run <package> <name>` finds the executable: <ament prefix>/lib/<package>/<name>."""
    path = Path(get_package_prefix(package)) / "lib" / package / name
    if not os.access(path, os.X_OK):
        raise RunError(f"executable {path} missing: build the workspace (make build)")
    return path


def write_params_file(path: Path, node: str, values: dict[str, Any]) -> Path:
    """A ROS 2 params file ``{node: {ros__parameters: values}}`` (floats stay floats, lists stay lists)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump({node: {"ros__parameters": values}}, sort_keys=True))
    return path


def write_node_params(scenario: Scenario, out_dir: Path) -> dict[str, Path]:
    """Write ``<out_dir>/params/<node>.yaml`` for every node (the recorder records to ``<out_dir>/bag``)."""
    parameters = {node: dict(values) for node, values in scenario.node_parameters.items()}
    for node in ("plant", "controller"):  # step 0 waits until the recorder is subscribed (plant_node docstring)
        parameters[node]["wait_for_recorders"] = 1
    parameters["recorder"] = {
        "output": str(out_dir / "bag"),
        "run_info": scenario.to_yaml(),
        "stop_when_finished": True,
    }
    return {
        name: write_params_file(out_dir / "params" / f"{name}.yaml", name, parameters[name]) for name, _, _ in NODES
    }


def node_command(name: str, params_file: Path) -> list[str]:
    """The command line of node ``name``: what `ros2 run <package> <exe> --ros-args --params-file F` executes."""
    package, exe = next((package, exe) for node, package, exe in NODES if node == name)
    return [str(executable(package, exe)), "--ros-args", "--params-file", str(params_file)]


@dataclass
class Child:
    """One node process."""

    name: str
    process: subprocess.Popen
    log: Path

    def tail(self, lines: int = 15) -> str:
        text = self.log.read_text(errors="replace").strip().splitlines()
        return "\n".join(text[-lines:])


@dataclass
class Progress:
    """Latest /millbot/plant_status seen by the runner's monitor node (the plant reports every 0.25 s of sim
    time; the monitor does not subscribe to /clock: one more reader of every step slowed lockstep runs by ~30 %)."""

    status: dict = field(default_factory=dict)

    @property
    def sim_time(self) -> float:
        """Simulated time of the last status (s)."""
        return float(self.status.get("t", 0.0))


def _monitor(progress: Progress) -> Node:
    node = Node("millbot_run_monitor")
    subscription(node, String, Topic.PLANT_STATUS, lambda m: setattr(progress, "status", yaml.safe_load(m.data)))
    return node


def _bar(sim_time: float, total: float, width: int = 30) -> str:
    fraction = min(max(sim_time / total, 0.0), 1.0) if total > 0 else 0.0
    return f"[{'#' * int(fraction * width):<{width}}] {sim_time:7.3f} / {total:.3f} s"


def run_scenario(scenario: Scenario, out_dir: Path, quiet: bool = False, timeout_s: float = 3600.0) -> Path:
    """Run the scenario through the node graph; return the bag directory (RunError if a node failed)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    bag = out_dir / "bag"
    if bag.exists():
        raise RunError(f"{bag} exists: bags are never overwritten, choose another output directory")
    # One DDS domain per run unless the caller chose one: two runs on one machine must not take each other's
    # commands (discovery is LOCALHOST, so only processes of this machine share a domain).
    os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
    shm_before = shm.fastdds_files()
    children: list[Child] = []
    interrupted: list[int] = []
    previous = {
        s: signal.signal(s, lambda number, _f: interrupted.append(number)) for s in (signal.SIGINT, signal.SIGTERM)
    }
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    progress = Progress()
    monitor = _monitor(progress)
    total = scenario.duration
    try:
        for name, params_file in write_node_params(scenario, out_dir).items():
            log = out_dir / "logs" / f"{name}.log"
            log.parent.mkdir(parents=True, exist_ok=True)
            with open(log, "w") as sink:
                process = subprocess.Popen(
                    node_command(name, params_file), stdout=sink, stderr=subprocess.STDOUT, start_new_session=True
                )
            children.append(Child(name, process, log))
        started, last_print = time.monotonic(), 0.0
        recorder = children[0]
        while True:
            rclpy.spin_once(monitor, timeout_sec=0.05)
            if interrupted:
                raise KeyboardInterrupt
            state = progress.status.get("state")
            if recorder.process.poll() == 0 and state != "finished":  # its exit may overtake the latched status
                deadline = time.monotonic() + 2.0
                while progress.status.get("state") != "finished" and time.monotonic() < deadline:
                    rclpy.spin_once(monitor, timeout_sec=0.05)
                state = progress.status.get("state")
            if state in ("fault", "stopped"):  # stopped: the plant was interrupted from outside this run
                _wait(recorder, FAULT_DRAIN_S)  # it drains, closes the bag with the fault as stop reason, exits
                raise RunError(f"plant {state}: {progress.status.get('message')}")
            for child in children:
                code = child.process.poll()
                if code is not None and (code != 0 or child.name not in ("recorder", "planner")):
                    if child is recorder and code == 0 and state == "finished":
                        continue
                    raise RunError(f"node '{child.name}' exited with code {code}:\n{child.tail()}")
            if recorder.process.poll() == 0 and state == "finished":
                break
            if time.monotonic() - started > timeout_s:
                raise RunError(f"run did not finish within {timeout_s} s (sim time {progress.sim_time:.3f} s)")
            if not quiet and time.monotonic() - last_print > (0.5 if sys.stderr.isatty() else 10.0):
                total = total or float(progress.status.get("duration", 0.0) or 0.0)
                print(
                    f"\r{scenario.name}: {_bar(progress.sim_time, total or 1.0)}",
                    end="" if sys.stderr.isatty() else "\n",
                    file=sys.stderr,
                    flush=True,
                )
                last_print = time.monotonic()
        if not quiet:
            print(f"\r{scenario.name}: {_bar(progress.sim_time, progress.sim_time)} done", file=sys.stderr, flush=True)
        return bag
    except KeyboardInterrupt:
        _stop(children)
        written = (
            f"the bag {bag} is closed and marked incomplete"
            if (bag / "metadata.yaml").is_file()
            else f"the bag {bag} was not closed (millbot compare --recover reads it)"
            if bag.exists()
            else "no bag was written (the recorder had not started)"
        )
        raise RunError(f"interrupted (Ctrl-C): every node stopped, {written}") from None
    finally:
        _stop(children)
        monitor.destroy_node()
        rclpy.try_shutdown()
        shm.remove_unused(shm_before, ignore={os.getpid()})  # what killed nodes left in /dev/shm (shm docstring)
        for number, handler in previous.items():
            signal.signal(number, handler)


def _wait(child: Child, timeout: float) -> None:
    """Wait up to ``timeout`` s for ``child`` to exit by itself."""
    try:
        child.process.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        pass


def _stop(children: list[Child]) -> None:
    """SIGINT every running child (recorder last) once a second, SIGKILL whatever is left after the grace period.

    Repeated because a SIGINT that arrives while a node is still importing can be swallowed by Python
    ("Exception ignored in … _get_module_lock"): the node then starts normally and never sees it.
    """
    deadline = time.monotonic() + GRACE_S
    while time.monotonic() < deadline:
        running = [child for child in reversed(children) if child.process.poll() is None]
        if not running:
            return
        for child in running:
            child.process.send_signal(signal.SIGINT)
        resend = min(time.monotonic() + SIGINT_REPEAT_S, deadline)
        for child in running:
            _wait(child, max(resend - time.monotonic(), 0.0))
    for child in children:
        if child.process.poll() is None:
            child.process.kill()
            child.process.wait()
