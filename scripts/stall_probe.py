"""The stall after a SIGKILL, made reproducible (issue "No flaky fault test"): not part of `make test`.

Runs the realtime controller-kill scenario of test/test_faults_controller.py (robot8, gentle ID+PD, 100 Hz,
command_timeout 0.1 s, 2 s of plan) ``--runs`` times per transport while a busy loop burns one core (soak.py's
``cpu_burner``): Fast DDS over shared memory (LOCALHOST discovery, as `millbot run` runs a user's graph) and over
UDPv4 on loopback only (the test graphs' profile). The plant writes the CLOCK_MONOTONIC time of every state it
publishes (``latency_log``); the controller is SIGKILLed 0.6 s after the realtime clock started. Per run it prints
the longest gap between two successive state publications between the clock start (the first command) and the
kill, and in the 2 s after the kill, and where that gap began relative to the kill; a stall is a gap of more than
``--stall`` s (default 0.5 s, 50 periods).
Exit code 0 always (an experiment, not a check); the table is the evidence.
"""

from __future__ import annotations

import argparse
import signal
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "test"))
sys.path.insert(0, str(ROOT / "scripts"))
from soak import cpu_burner  # noqa: E402

from millbot_bringup import shm  # noqa: E402
from millbot_graph import params_files, start_nodes, write_scenario  # noqa: E402  (test helpers)
from rosproc import RosGraph  # noqa: E402

RATE, COMMAND_TIMEOUT, DURATION = 100.0, 0.1, 2.0
GENTLE_ID_PD = (ROOT / "test" / "test_faults_controller.py").read_text().split('GENTLE_ID_PD = """')[1].split('"""')[0]


def one_run(work: Path, shared_memory: bool) -> dict[str, float]:
    """One realtime run with the controller SIGKILLed; gaps between the plant's state publications (s)."""
    controller = work / "gentle_id_pd.yaml"
    controller.write_text(GENTLE_ID_PD)
    scenario = write_scenario(
        work / "rt.yaml",
        mode="realtime",
        control_rate=RATE,
        duration=DURATION,
        controller=str(controller),
        plant={"command_timeout": COMMAND_TIMEOUT},
    )
    log = work / "plant_timing.npz"
    files = params_files(scenario, work / "run", {"plant": {"latency_log": str(log)}})
    (work / "logs").mkdir()
    before = shm.fastdds_files()
    with RosGraph(work / "logs", shared_memory=shared_memory) as graph:
        nodes = start_nodes(graph, files)
        nodes["plant"].wait_for(r"realtime clock started", timeout=60)
        time.sleep(0.6)
        killed_ns = time.monotonic_ns()
        nodes["controller"].stop(signal.SIGKILL)
        nodes["plant"].wait_for(r"finished: ", timeout=30)
        nodes["plant"].stop(signal.SIGINT)  # writes latency_log at exit
    shm.remove_unused(before)  # the killed controller's segments (as `millbot run` does at its end)
    timing = np.load(log)
    published = np.unique(timing["state"][:, 1])
    clock_started = timing["command"][:, 1].min()  # step 0 is re-sent every 0.2 s until its command arrives
    gaps = np.diff(published) / 1e9
    before = (published[:-1] >= clock_started) & (published[1:] <= killed_ns)
    after = (published[:-1] >= killed_ns - 1e7) & (published[:-1] <= killed_ns + 2e9)
    worst = int(np.argmax(np.where(after, gaps, -1.0)))
    return {
        "before": float(gaps[before].max(initial=0.0)),
        "after": float(gaps[after].max(initial=0.0)),
        "at": (published[worst] - killed_ns) / 1e9,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20, help="runs per transport")
    parser.add_argument("--stall", type=float, default=0.5, help="a gap longer than this (s) is a stall")
    parser.add_argument("--transports", default="shm,udp", help="comma-separated: shm, udp")
    args = parser.parse_args()
    rows = {name: [] for name in args.transports.split(",")}
    with cpu_burner(3600.0), tempfile.TemporaryDirectory(prefix="millbot-stall-") as tmp:
        for index in range(args.runs):
            for name in rows:
                work = Path(tmp) / f"{name}{index}"
                work.mkdir()
                try:
                    result = one_run(work, shared_memory=name == "shm")
                except Exception as exc:  # an experiment: report the failed run and go on
                    print(f"{name} run {index + 1}: failed: {exc}", flush=True)
                    continue
                rows[name].append(result)
                print(
                    f"{name} run {index + 1}: longest gap before the kill {1e3 * result['before']:.1f} ms, after "
                    f"{1e3 * result['after']:.1f} ms (starting {1e3 * result['at']:+.0f} ms from the kill)",
                    flush=True,
                )
    print(
        "\n| transport | runs | longest gap before the kill, median / max (ms) | after, median / max (ms) | stalls > "
        f"{args.stall:g} s |\n|---|---|---|---|---|"
    )
    for name, results in rows.items():
        before = np.array([r["before"] for r in results]) * 1e3
        after = np.array([r["after"] for r in results]) * 1e3
        if len(results):
            print(
                f"| {name} | {len(results)} | {np.median(before):.1f} / {before.max():.1f} | {np.median(after):.1f} / "
                f"{after.max():.1f} | {int(np.sum(after > 1e3 * args.stall))} |"
            )


if __name__ == "__main__":
    main()
