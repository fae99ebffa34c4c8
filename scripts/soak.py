"""`make soak` (not part of `make test`): the fault and multi-host tests N times under a CPU burner, then the whole
seed-000 pocket through the node graph.

1. Repeat: ``pytest`` on the fault and multi-host test files ``--runs`` times (default 20) while a busy loop
   burns one core (its own process, pinned to the last CPU, ending by itself after ``--burn-limit`` s and
   killed by this script by pid); prints the pass count per test and the /dev/shm Fast DDS files left unused.
2. Pocket: ``millbot run`` (lockstep, LOCALHOST discovery as a user runs it, so with shared memory) of the
   seed-000 pocket (``toolpath.source: pocket``, ``redundancy.tool_spin: fixed``, the whole plan) in a private
   network namespace (test/rosproc); checks that every stream topic holds one message per plan step (0 lost
   messages; the re-sent copies of step 0 collapse) and both chunked plan topics every chunk plan_info announces, that
   ``pymcap-cli doctor`` finds no error and that the run
   left no unused Fast DDS file in /dev/shm; prints wall time, bag size and each node's peak RSS (VmHWM, read
   from /proc every 0.5 s while the node runs: the peak up to the last reading). ``--pocket-duration D``: only the
   pocket's first D s (the nodes' memory against the run's length).

Exit code 0 only if every test passed every run and the pocket run passed every check.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ElementTree
from collections import Counter
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "test"))
from millbot_bringup import bagio, shm  # noqa: E402
from rosproc import RosGraph, child_pids  # noqa: E402  (test helpers: namespace, environment, cleanup)

TESTS = (
    "test/test_faults_controller.py",
    "test/test_faults_plant.py",
    "test/test_faults_recorder.py",
    "test/test_faults_runner.py",
    "test/test_faults_determinism.py",
    "test/test_multihost.py",
)
POCKET = {
    "name": "soak_pocket",
    "robot": "robot8",
    "duration": 0.0,
    "control_rate": 1000.0,
    "mode": "lockstep",
    "toolpath": {"source": "pocket", "approach_mm": 0.0},
    "cutting": {"preset": "seed000", "coefficients": "case1"},
    "controller": "fuzzy.yaml",
    "planner": {"redundancy.tool_spin": "fixed"},
    "plant": {"startup_timeout": 900.0},
}  # planning 447.7 s of path takes minutes on a loaded machine
NODE_NAMES = ("recorder", "plant", "controller", "planner")
BURN = "import time\nend = time.monotonic() + {seconds}\nwhile time.monotonic() < end:\n    pass\n"


@contextmanager
def cpu_burner(seconds: float) -> Iterator[int]:
    """A busy loop on the last CPU for at most ``seconds`` (it ends by itself), killed by pid on exit; its pid."""
    cpu = max(os.sched_getaffinity(0))
    burner = subprocess.Popen(
        [sys.executable, "-c", BURN.format(seconds=seconds)], preexec_fn=lambda: os.sched_setaffinity(0, {cpu})
    )
    try:
        yield burner.pid
    finally:
        burner.kill()
        burner.wait()


def test_outcomes(junit: Path) -> dict[str, bool]:
    """Test id → passed, from a pytest JUnit XML report (skipped tests are left out)."""
    outcomes = {}
    for case in ElementTree.parse(junit).iter("testcase"):
        if case.find("skipped") is None:
            name = f"{case.get('classname', '').replace('.', '/')}.py::{case.get('name')}"
            outcomes[name] = case.find("failure") is None and case.find("error") is None
    return outcomes


def repeat_tests(runs: int, out: Path, burn_limit: float) -> bool:
    """Run TESTS ``runs`` times under the burner; print the pass table; True if everything passed."""
    passes, seen = Counter(), Counter()
    with cpu_burner(burn_limit):
        for run in range(1, runs + 1):
            shm_before = shm.fastdds_files()
            junit = out / f"run{run:02d}.xml"
            started = time.monotonic()
            subprocess.run(
                [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", f"--junitxml={junit}", *TESTS],
                cwd=ROOT,
                stdout=(out / f"run{run:02d}.log").open("w"),
                stderr=subprocess.STDOUT,
            )
            outcomes = test_outcomes(junit)
            seen.update(outcomes.keys())  # (a dict would add its values: False would not count)
            passes.update(name for name, ok in outcomes.items() if ok)
            left = {name for name, _ in shm.fastdds_files() - shm_before} - shm.files_in_use()
            failed = [name for name, ok in outcomes.items() if not ok]
            print(
                f"run {run}/{runs}: {len(outcomes) - len(failed)}/{len(outcomes)} passed in "
                f"{time.monotonic() - started:.0f} s, "
                f"{len(left)} unused Fast DDS files left in "
                f"/dev/shm{'; failed: ' + ', '.join(failed) if failed else ''}",
                flush=True,
            )
    print(f"\n| test | passed (of {runs}, CPU burner on one core) |\n|---|---|")
    for name in sorted(seen):
        print(f"| `{name}` | {passes[name]}/{seen[name]} |")
    return all(passes[name] == runs for name in seen) and len(seen) > 0


def peak_rss_kib(pid: int) -> int:
    """VmHWM (peak resident set, KiB) of a live process; 0 if it is gone."""
    try:
        line = next(line for line in Path(f"/proc/{pid}/status").read_text().splitlines() if line.startswith("VmHWM:"))
    except (OSError, StopIteration):
        return 0
    return int(line.split()[1])


def node_name(pid: int) -> str:
    """The millbot node a process runs (its executable's name), '' if none."""
    try:
        argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return ""
    return next((Path(arg.decode()).name for arg in argv[:2] if Path(arg.decode()).name in NODE_NAMES), "")


def doctor_errors(mcap: Path) -> list[str]:
    """Codes of the error findings of ``pymcap-cli doctor`` (non-zero exit without a finding: its output)."""
    done = subprocess.run(
        [str(Path(sys.executable).parent / "pymcap-cli"), "doctor", "--format", "jsonl", str(mcap)],
        capture_output=True,
        text=True,
        timeout=3600,
    )
    findings = [json.loads(line) for line in done.stdout.splitlines() if line.startswith("{")]
    errors = [f["code"] for f in findings if f.get("severity") == "error"]
    return errors or ([] if done.returncode == 0 else [done.stdout[-500:] + done.stderr[-500:]])


def stream_stamps(run: bagio.Run) -> dict[str, np.ndarray]:
    """The stamps [s] of every stream topic's messages (the plant re-sends step 0 until it is answered)."""
    return {
        "/joint_states": run.joint_states.t,
        "/clock": run.clock,
        "/millbot/cutting_wrench": run.cutting_wrench.t,
        "/millbot/generalized_force": run.generalized_force.t,
        "/millbot/command": run.command.t,
        "/millbot/controller_state": run.controller_state.t,
    }


def pocket_run(out: Path, duration: float = 0.0) -> bool:
    """The whole pocket (``duration`` > 0: its first ``duration`` s) through the node graph (module docstring, 2.);
    prints its figures; True if it passed."""
    scenario = out / "soak_pocket.yaml"
    scenario.write_text(yaml.safe_dump({"scenario": {**POCKET, "duration": duration}}, sort_keys=False))
    shm_before = shm.fastdds_files()
    peaks: dict[str, int] = {}
    with RosGraph(out, shared_memory=True) as graph:
        started = time.monotonic()
        runner = graph.start("millbot_run", ["millbot", "run", str(scenario), "-o", str(out / "run"), "--quiet"])
        while runner.popen.poll() is None:
            for pid in child_pids(runner.pid):
                name = node_name(pid)
                if name:
                    peaks[name] = max(peaks.get(name, 0), peak_rss_kib(pid))
            time.sleep(0.5)
        wall = time.monotonic() - started
    if runner.popen.returncode != 0:
        print(f"pocket run failed ({runner.popen.returncode}):\n{runner.output()[-3000:]}")
        return False
    run = bagio.read_run(out / "run" / "bag")
    steps = int(round(run.plan_info["duration"] * POCKET["control_rate"])) + 1
    counts = {topic: len(np.unique(t)) for topic, t in stream_stamps(run).items()}
    lost = {topic: steps - count for topic, count in counts.items() if count != steps}
    chunks = {topic: run.message_counts.get(topic, 0) for topic in ("/millbot/trajectory", "/millbot/tool_path")}
    lost.update(
        {
            topic: run.plan_info["trajectory_chunks"] - count
            for topic, count in chunks.items()
            if count != run.plan_info["trajectory_chunks"]
        }
    )
    mcap = next((out / "run" / "bag").glob("*.mcap"))
    errors = doctor_errors(mcap)
    left = {name for name, _ in shm.fastdds_files() - shm_before} - shm.files_in_use()
    print(
        f"\npocket: {steps} plan steps ({run.t[-1]:.1f} s simulated) in {wall:.0f} s wall ({run.t[-1] / wall:.2f} sim "
        "s / wall s); "
        f"bag {mcap.stat().st_size / 2**20:.0f} MiB, complete: {run.complete}"
    )
    print("messages per topic: " + ", ".join(f"{topic} {count}" for topic, count in counts.items()))
    print(
        f"plan: {len(run.trajectory.t)} waypoints in "
        + ", ".join(f"{count} {topic} chunks" for topic, count in chunks.items())
        + f" (largest message {max(run.plan_info['chunk_waypoints'], 1)} waypoints)"
    )
    print("peak RSS: " + ", ".join(f"{name} {peaks.get(name, 0) / 1024:.0f} MiB" for name in NODE_NAMES))
    print(
        f"lost messages: {lost or 0}; pymcap-cli doctor errors: {errors or 'none'}; unused Fast DDS files left: "
        f"{len(left)}"
    )
    return run.complete and not lost and not errors and not left


def main() -> int:
    """Entry point of `make soak`."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20, help="repetitions of the fault and multi-host tests")
    parser.add_argument("--burn-limit", type=float, default=7200.0, help="the burner ends by itself after this many s")
    parser.add_argument("--skip-tests", action="store_true", help="only the pocket run")
    parser.add_argument("--skip-pocket", action="store_true", help="only the repeated tests")
    parser.add_argument(
        "--pocket-duration", type=float, default=0.0, help="simulate only this many s of the pocket (0: all of it)"
    )
    parser.add_argument(
        "-o", "--out", type=Path, default=None, help="logs, JUnit reports and the pocket bag (default: a temp dir)"
    )
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="millbot_soak_"))
    out.mkdir(parents=True, exist_ok=True)
    print(f"soak output in {out}", flush=True)
    ok = args.skip_tests or repeat_tests(args.runs, out, args.burn_limit)
    ok = (args.skip_pocket or pocket_run(out, args.pocket_duration)) and ok
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
