"""Benchmark: the node graph (`millbot run`) of the default scenario, lockstep speed and realtime timing.

Every run is a real `millbot run` (recorder, plant, controller, planner as separate processes, DDS on
loopback) inside its own network namespace (``unshare -n``, a unique ROS_DOMAIN_ID), so nothing else on
the machine is discovered. The plant writes its timing log (plant parameter ``latency_log``, set through
the scenario's ``plant:`` section): the CLOCK_MONOTONIC time at which it published each state and
received each accepted command. No extra subscriber perturbs the graph.

Lockstep (the plant waits for the command of every step): simulated seconds per wall second from the
first answered step to the end (state 1 published → state n published; start-up and the wait for the
controller's first answer excluded), median over repeated runs. Per step, state k published → command
k received is the controller side of the round trip, command k received → state k+1 published the
plant side; their compute parts are ControllerRun.compute and PlantRun.step timed in-process in this
run (bench_sim's instrumentation), the rest is DDS delivery, (de)serialisation, message building and
rclpy executor overhead ("DDS round trip").

The lockstep step is also given in loopback round trips: a ping-pong of one serialized 8-joint JointState
between two processes (EventsExecutor, raw subscriptions, the stream QoS), median RTT.

The graph's CPU per lockstep step: every node process's CPU time (utime + stime from /proc, sampled every 0.2 s
while the graph runs) over the steps of the stepping window (state 1 published + 0.5 s to the last state − 0.5 s),
summed over the processes and divided by the cores: an estimate of the shortest step two cores allow while the
nodes need that CPU (it includes their time-driven work, timers and DDS heartbeats, small against a step; it leaves
out the `millbot run` monitor; the sampler's own scans of /proc load the machine a little).

The cost of one publish() as a function of the number of subscriber processes (a small publisher and
readers of this script, in their own network namespace) shows where the plant side's rest goes.

Realtime (plant steps on a wall-clock timer with the latest command; scenario overrides
``mode: realtime``, ``control_rate``): the plant's counters at the end (missed_deadlines,
stale_commands, timeouts of the last /millbot/plant_status in the bag) per step, and the command
latency = command k received − state k published, as percentiles (a command later than one period is
answered stale: the tick uses the previous one). With ``--realtime-priority N`` every rate runs a second time
with MILLBOT_REALTIME_PRIORITY = N (every node process at SCHED_FIFO N, threads included; needs root).
Prints tables; asserts nothing; exits 1 if a run failed.
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml
from benchlib import ROOT, machine_note, median, parser, print_table, record

from millbot_common.ros_support import REALTIME_PRIORITY_ENV

LOCKSTEP_GOAL = 2.0  # sim s / wall s (issue 7)
RTT_GOAL = 2.0  # loopback round trips per lockstep step (issue 13)
MISS_GOAL = 0.001  # deadline-miss rate at 500 Hz (issue 7)


def scenario_file(directory: Path, name: str, overrides: dict, latency_log: Path) -> Path:
    """A copy of config/scenarios/<name>.yaml with top-level overrides and the plant's latency_log set."""
    data = yaml.safe_load((ROOT / "config" / "scenarios" / f"{name}.yaml").read_text())
    data["scenario"].update(overrides)
    data["scenario"]["plant"] = {**(data["scenario"].get("plant") or {}), "latency_log": str(latency_log)}
    path = directory / f"{latency_log.stem}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def first_times(log: np.ndarray) -> dict[int, int]:
    """stamp → time of its first row in a timing-log array (rows: stamp, CLOCK_MONOTONIC ns)."""
    stamps, index = np.unique(log[:, 0], return_index=True)
    return dict(zip(stamps.tolist(), log[index, 1].tolist()))


CPU_SAMPLE_S = 0.2  # period of the /proc CPU samples of the node processes
NODE_NAMES = ("recorder", "plant", "controller", "planner")
CLOCK_TICK_S = 1.0 / os.sysconf("SC_CLK_TCK")


def process_table() -> dict[int, tuple[int, str, float]]:
    """pid → (parent pid, command name, CPU seconds: utime + stime) of every process, from /proc."""
    table = {}
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            stat = Path(entry.path, "stat").read_text()
        except OSError:  # ended meanwhile
            continue
        name_end = stat.rindex(")")
        fields = stat[name_end + 2 :].split()
        cpu = (int(fields[11]) + int(fields[12])) * CLOCK_TICK_S
        table[int(entry.name)] = (int(fields[1]), stat[stat.index("(") + 1 : name_end], cpu)
    return table


def node_cpu(root: int) -> dict[int, tuple[str, float]]:
    """pid → (node name, CPU seconds) of the node processes below ``root`` (their command names are NODE_NAMES)."""
    table = process_table()
    below, todo = set(), [root]
    while todo:
        parent = todo.pop()
        children = [pid for pid, (ppid, _, _) in table.items() if ppid == parent and pid not in below]
        below.update(children)
        todo += children
    return {pid: (table[pid][1], table[pid][2]) for pid in below if table[pid][1] in NODE_NAMES}


def run_graph(directory: Path, label: str, scenario: str, overrides: dict, domain: int, priority: int = 0) -> dict:
    """One `millbot run` in a fresh network namespace: exit code, output tail, the plant's timing log, final status,
    and the node processes' CPU samples (CLOCK_MONOTONIC ns, {pid: (name, CPU s)})."""
    from millbot_bringup.bag_reader import read_run

    timing = directory / f"{label}.npz"
    out = directory / label
    command = ["millbot", "run", str(scenario_file(directory, scenario, overrides, timing)), "-o", str(out), "--quiet"]
    script = f"ip link set lo up || exit 97\nexec {shlex.join(command)}\n"
    started = time.monotonic()
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain), **({REALTIME_PRIORITY_ENV: str(priority)} if priority else {})}
    logs = directory / f"{label}.log"
    with open(logs, "w+") as output:
        proc = subprocess.Popen(
            ["unshare", "-n", "bash", "-c", script], env=env, stdout=output, stderr=output, text=True
        )
        cpu_samples = []
        while proc.poll() is None:
            cpu_samples.append((time.monotonic_ns(), node_cpu(proc.pid)))
            time.sleep(CPU_SAMPLE_S)
        output.seek(0)
        text = output.read()
    result = {
        "label": label,
        "wall": time.monotonic() - started,
        "code": proc.returncode,
        "output": text[-2000:],
        "cpu": cpu_samples,
    }
    if timing.exists():
        with np.load(timing) as log:
            result["state"], result["command"] = first_times(log["state"]), first_times(log["command"])
    if proc.returncode == 0:
        result["status"] = read_run(out / "bag").plant_status[-1]
    return result


def failed(result: dict) -> str | None:
    """Why a run gave no figures (None if it did)."""
    if result["code"] == 0 and result.get("state") and result.get("command"):
        return None
    return f"{result['label']}: run failed (exit {result['code']}):\n{result['output']}"


def publish_main(subscribers: int, messages: int) -> None:
    """Time rclpy publish() of one 8-joint JointState once ``subscribers`` readers have matched; print JSON."""
    import json

    import rclpy
    from sensor_msgs.msg import JointState

    from millbot_common.ros_support import topic_qos

    rclpy.init()
    node = rclpy.create_node("millbot_bench_publisher")
    publisher = node.create_publisher(JointState, "/millbot_bench/joint_states", topic_qos("/joint_states"))
    values = np.linspace(0.1, 0.8, 8).tolist()
    message = JointState(name=[f"joint_{i}" for i in range(8)], position=values, velocity=values, effort=values)
    deadline = time.monotonic() + 30.0
    while publisher.get_subscription_count() < subscribers and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    seconds = []
    for _ in range(messages):
        start = time.perf_counter()
        publisher.publish(message)
        seconds.append(time.perf_counter() - start)
        time.sleep(0.0005)  # about the lockstep step period: the readers keep up
    print(
        json.dumps(
            {
                "matched": publisher.get_subscription_count(),
                "median": float(np.median(seconds) * 1e6),
                "p90": float(np.percentile(seconds, 90) * 1e6),
            }
        )
    )
    rclpy.try_shutdown()


def subscribe_main(seconds: float) -> None:
    """A reader of the publish benchmark's topic that takes every message (raw) for ``seconds``."""
    import rclpy
    from sensor_msgs.msg import JointState

    from millbot_common.ros_support import topic_qos

    rclpy.init()
    node = rclpy.create_node("millbot_bench_subscriber")
    node.create_subscription(
        JointState, "/millbot_bench/joint_states", lambda raw: None, topic_qos("/joint_states"), raw=True
    )
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    rclpy.try_shutdown()


def cpu_per_step(run: dict, margin_ns: int = 500_000_000) -> dict[str, float] | None:
    """Node name → µs of CPU per step in the stepping window of a run (module docstring), or None if it is too
    short for two CPU samples."""
    state = np.array(sorted(run["state"].values()))
    start, end = state[1] + margin_ns, state[-1] - margin_ns
    inside = [(t, cpu) for t, cpu in run["cpu"] if start <= t <= end]
    if len(inside) < 2:
        return None
    (t0, first), (t1, last) = inside[0], inside[-1]
    steps = int(np.count_nonzero((state >= t0) & (state < t1)))
    per_step: dict[str, float] = {}
    for pid, (name, seconds) in last.items():
        if pid in first:
            per_step[name] = per_step.get(name, 0.0) + (seconds - first[pid][1]) / steps * 1e6
    return per_step


def cpu_load(run: dict, period_us: float) -> str:
    """The node processes' CPU per step as a share of the cores' time in one period ("" if the run was too short)."""
    per_step = cpu_per_step(run)
    return "" if not per_step else f"{sum(per_step.values()) / (period_us * (os.cpu_count() or 1)):.0%}"


def _pingpong_node(name: str, listen: str, answer: str):
    """(node, executor, publisher on ``answer``, received times) of one side of the ping-pong, as the nodes run:
    EventsExecutor, raw subscription, the stream QoS; 8-joint JointStates published as bytes."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from sensor_msgs.msg import JointState

    from millbot_common.ros_support import topic_qos

    rclpy.init()
    node = rclpy.create_node(name)
    publisher = node.create_publisher(JointState, answer, topic_qos("/joint_states"))
    received: list[bytes] = []
    node.create_subscription(JointState, listen, received.append, topic_qos("/joint_states"), raw=True)
    executor = EventsExecutor()
    executor.add_node(node)
    return node, executor, publisher, received


def ping_main(rounds: int) -> None:
    """Round trips of one serialized 8-joint JointState to the ponger and back; print JSON (median, p90 µs)."""
    import json

    import rclpy

    from millbot_common.messages import PlantStepMessages

    node, executor, publisher, received = _pingpong_node(
        "millbot_bench_ping", "/millbot_bench/pong", "/millbot_bench/ping"
    )
    names = [f"joint_{i}" for i in range(8)]
    values = np.linspace(0.1, 0.8, 8)
    encoder = PlantStepMessages(names)
    deadline = time.monotonic() + 30.0
    while (publisher.get_subscription_count() < 1 or node.count_publishers("/millbot_bench/pong") < 1) and (
        time.monotonic() < deadline
    ):
        executor.spin_once(timeout_sec=0.05)
    time.sleep(0.5)
    seconds = []
    for k in range(rounds + 200):  # the first 200: warm-up
        raw = encoder.encode(k * 1_000_000, values, values, values, np.zeros(6), values)[0]
        count, start = len(received), time.perf_counter()
        publisher.publish(raw)
        while len(received) == count and time.perf_counter() - start < 1.0:
            executor.spin_once(timeout_sec=0.001)
        if k >= 200:
            seconds.append(time.perf_counter() - start)
    print(json.dumps({"median": float(np.median(seconds) * 1e6), "p90": float(np.percentile(seconds, 90) * 1e6)}))
    rclpy.try_shutdown()


def pong_main(seconds: float) -> None:
    """Answer every ping with the same bytes for ``seconds``."""
    import rclpy

    node, executor, publisher, received = _pingpong_node(
        "millbot_bench_pong", "/millbot_bench/ping", "/millbot_bench/pong"
    )
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
        while received:
            publisher.publish(bytes(received.pop(0)))
    rclpy.try_shutdown()


def in_namespace(helpers: list[str], measured: str, domain: int) -> dict | str:
    """Run this script's ``helpers`` (in the background) and ``measured`` in a private network namespace with only
    loopback up; the JSON line ``measured`` prints, or why it failed. The helpers are ended when it is done."""
    import json

    me = shlex.join([sys.executable, str(Path(__file__).resolve())])
    script = (
        "ip link set lo up || exit 97\n"
        + "".join(f"{me} {helper} & \n" for helper in helpers)
        + f"{me} {measured}; code=$?\nkill $(jobs -p) 2>/dev/null; wait\nexit $code\n"
    )
    proc = subprocess.run(
        ["unshare", "-n", "bash", "-c", script],
        env={**os.environ, "ROS_DOMAIN_ID": str(domain)},
        capture_output=True,
        text=True,
        check=False,
    )
    lines = [line for line in proc.stdout.splitlines() if line.startswith("{")]
    if proc.returncode or not lines:
        return proc.stderr[-300:] or f"exit {proc.returncode}"
    return json.loads(lines[-1])


def round_trip(rounds: int, domain: int) -> tuple[float, float] | str:
    """(median, p90) µs of the ping-pong between two processes in a private network namespace, or why it failed."""
    result = in_namespace(["--ponger 60"], f"--pinger {rounds}", domain)
    return result if isinstance(result, str) else (result["median"], result["p90"])


def publish_costs(counts: tuple[int, ...], messages: int, domain: int) -> list[tuple]:
    """Rows (subscribers, matched, median µs, p90 µs) of publish_main with that many subscriber processes."""
    rows = []
    for count in counts:
        result = in_namespace(["--subscriber 40"] * count, f"--publisher {count} {messages}", domain)
        if isinstance(result, str):
            rows.append((count, "failed", result, ""))
        else:
            rows.append((count, result["matched"], result["median"], result["p90"]))
    return rows


def main() -> int:
    p = parser(__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=None, help="lockstep simulated seconds (default 5, quick 1)")
    p.add_argument(
        "--realtime-duration",
        type=float,
        default=None,
        help="realtime seconds per rate (default 20, quick 2; issue 7 asks for 60)",
    )
    p.add_argument("--rates", type=float, nargs="+", default=[500.0, 1000.0], help="realtime control rates (Hz)")
    p.add_argument("--scenario", default="default")
    p.add_argument(
        "--realtime-priority",
        type=int,
        default=0,
        help=f"also run the realtime rates with {REALTIME_PRIORITY_ENV} = this SCHED_FIFO priority (needs root)",
    )
    p.add_argument(
        "--publisher", nargs=2, type=int, metavar=("SUBSCRIBERS", "MESSAGES"), help="internal: publish benchmark"
    )
    p.add_argument("--subscriber", type=float, metavar="SECONDS", help="internal: publish benchmark reader")
    p.add_argument("--pinger", type=int, metavar="ROUNDS", help="internal: ping-pong round trips")
    p.add_argument("--ponger", type=float, metavar="SECONDS", help="internal: ping-pong answerer")
    args = p.parse_args()
    if args.pinger:
        ping_main(args.pinger)
        return 0
    if args.ponger:
        pong_main(args.ponger)
        return 0
    if args.publisher:
        publish_main(*args.publisher)
        return 0
    if args.subscriber:
        subscribe_main(args.subscriber)
        return 0
    from bench_sim import instrumented

    from millbot_bringup.scenario import load_scenario

    duration = args.duration or (1.0 if args.quick else 5.0)
    rt_duration = args.realtime_duration or (2.0 if args.quick else 20.0)
    repeats = args.repeats or (1 if args.quick else 3)
    domain = 100 + os.getpid() % 100
    print(
        f"{__doc__.splitlines()[0]}\n{machine_note()}\nscenario {args.scenario}: lockstep {duration:g} s simulated "
        f"× {repeats} runs, realtime {rt_duration:g} s at {', '.join(f'{r:g}' for r in args.rates)} Hz"
    )
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        runs = [
            run_graph(tmp, f"lockstep{i + 1}", args.scenario, {"duration": duration, "mode": "lockstep"}, domain)
            for i in range(repeats)
        ]
        priorities = [0] + ([args.realtime_priority] if args.realtime_priority else [])
        realtime = {
            (rate, priority): run_graph(
                tmp,
                f"realtime{rate:g}-{priority}",
                args.scenario,
                {"duration": rt_duration, "mode": "realtime", "control_rate": rate},
                domain,
                priority,
            )
            for priority in priorities
            for rate in args.rates
        }
    scenario = load_scenario(args.scenario, {"duration": duration})
    period_ns = int(round(1e9 / float(scenario.node_parameters["plant"]["control_rate"])))
    sim_result, timers = instrumented(scenario, compiled=False)  # the nodes run the per-step path
    notes = [note for note in map(failed, runs + list(realtime.values())) if note]

    # --- lockstep speed and per-step split ---------------------------------------------------------
    rows, sides = [], []
    for run in runs:
        if failed(run):
            continue
        state, command = run["state"], run["command"]
        last = max(state)
        steps = last // period_ns - 1
        span = (state[last] - state[period_ns]) / 1e9
        rows.append((run["label"], steps, span, steps * period_ns / 1e9 / span, span / steps * 1e6, run["wall"]))
        ks = [k for k in range(period_ns, last, period_ns) if k in command]
        sides.append(
            (
                np.array([command[k] - state[k] for k in ks]) / 1e3,
                np.array([state[k + period_ns] - command[k] for k in ks]) / 1e3,
            )
        )
    if rows:
        figure = median([r[3] for r in rows])
        rows.append(
            (
                "median",
                rows[0][1],
                median([r[2] for r in rows]),
                figure,
                median([r[4] for r in rows]),
                median([r[5] for r in rows]),
            )
        )
        record(
            args.summary,
            f"node graph lockstep (`millbot run`), {args.scenario}, first answered step → end",
            figure,
            "sim s / wall s",
            f"≥ {LOCKSTEP_GOAL:g}",
            figure >= LOCKSTEP_GOAL,
        )
    print_table(
        f"Lockstep speed: state 1 published → last state published ({duration:g} s simulated per run)",
        ("run", "steps", "wall s", "sim s / wall s", "µs / step", "whole command s"),
        rows,
    )

    if sides:
        compute = {
            "controller": timers.seconds["controller"] / len(sim_result.stamps_ns) * 1e6,
            "plant": timers.seconds["plant"] / len(sim_result.stamps_ns) * 1e6,
        }
        controller_side = np.concatenate([c for c, _ in sides])
        plant_side = np.concatenate([p for _, p in sides])
        step = float(np.mean(controller_side) + np.mean(plant_side))

        def row(name: str, values: np.ndarray | float) -> tuple:
            mean = float(np.mean(values))
            return (name, float(np.median(values)), mean, f"{mean / step:.1%}")

        split = [
            row("controller side: state k published → command k received", controller_side),
            row("  compute: ControllerRun.compute (in-process)", compute["controller"]),
            row("  DDS round trip + rclpy, both ways (rest)", controller_side - compute["controller"]),
            row("plant side: command k received → state k+1 published", plant_side),
            row("  compute: PlantRun.step incl. cutting (in-process)", compute["plant"]),
            row("  messages: build + 4 publishes + rclpy (rest)", plant_side - compute["plant"]),
            ("step", float(np.median(controller_side + plant_side)), step, "100.0%"),
        ]
        print_table(
            f"Lockstep per-step split ({len(controller_side)} steps of {len(sides)} runs, plant timing log; "
            "compute timed in-process)",
            ("part", "median µs", "mean µs", "share of mean"),
            split,
        )
        record(
            args.summary,
            "node graph lockstep: DDS round trip + rclpy per step (controller side, rest)",
            float(np.mean(controller_side)) - compute["controller"],
            "µs",
        )
        record(
            args.summary,
            "node graph lockstep: compute per step (controller + plant)",
            compute["controller"] + compute["plant"],
            "µs",
        )

    cpu_rows = []
    for run in runs:
        per_step = None if failed(run) else cpu_per_step(run)
        if per_step:
            total = sum(per_step.values())
            cores = os.cpu_count() or 1
            cpu_rows.append((run["label"], *(per_step.get(name, 0.0) for name in NODE_NAMES), total, total / cores))
    if cpu_rows:
        cpu_rows.append(("median", *(median([r[i] for r in cpu_rows]) for i in range(1, len(cpu_rows[0])))))
        print_table(
            f"Lockstep CPU per step of each node process (/proc, stepping window); ÷ {os.cpu_count()} cores: the "
            "CPU bound on a step (an estimate, module docstring)",
            ("run", *(f"{name} µs" for name in NODE_NAMES), "all µs", f"÷ {os.cpu_count()} cores µs"),
            cpu_rows,
        )
        record(args.summary, "node graph lockstep: CPU per step, all node processes", cpu_rows[-1][-2], "µs")

    rtt = round_trip(300 if args.quick else 3000, domain)
    if isinstance(rtt, str):
        notes.append(f"ping-pong failed: {rtt}")
    elif rows:
        step_us = rows[-1][4]
        print_table(
            "Lockstep step in loopback round trips (ping-pong of one serialized 8-joint JointState between two "
            "processes, EventsExecutor, same QoS; issue 13)",
            ("ping-pong RTT median µs", "p90 µs", "lockstep µs / step", "RTTs per step", f"goal ≤ {RTT_GOAL:g}"),
            [(rtt[0], rtt[1], step_us, step_us / rtt[0], "yes" if step_us / rtt[0] <= RTT_GOAL else "no")],
        )
        if cpu_rows:
            floor = cpu_rows[-1][-1]
            print(
                f"(the CPU bound above, {floor:,.0f} µs a step, is {floor / rtt[0]:.2f} RTT: while the node processes "
                "need that much CPU per step, the cores cannot run a step much faster)"
            )
            record(
                args.summary, "node graph lockstep: CPU floor per step (all CPU ÷ cores) in RTTs", floor / rtt[0], "RTT"
            )
        record(
            args.summary,
            "node graph lockstep step in ping-pong RTTs",
            step_us / rtt[0],
            "RTT",
            f"≤ {RTT_GOAL:g}",
            step_us / rtt[0] <= RTT_GOAL,
        )

    costs = publish_costs((0, 1, 2, 3), 300 if args.quick else 3000, domain)
    print_table(
        "rclpy publish() of one 8-joint JointState (reliable, depth 1000) with n subscriber processes: µs per call",
        ("subscribers", "matched", "median µs", "p90 µs"),
        costs,
    )
    print(
        "(per step the plant publishes 4 stream messages: /joint_states, /clock, /millbot/cutting_wrench,\n"
        "/millbot/generalized_force; each publish costs about the row of its number of subscriber processes)"
    )
    notes += [f"publish benchmark with {row[0]} subscribers failed: {row[2]}" for row in costs if row[1] == "failed"]

    # --- realtime -----------------------------------------------------------------------------------
    rt_rows = []
    for (rate, priority), run in realtime.items():
        if failed(run):
            continue
        status, state, command = run["status"], run["state"], run["command"]
        n = int(status["step"])
        ks = sorted(set(state) & set(command))
        latency = np.array([command[k] - state[k] for k in ks]) / 1e3
        period_us = 1e6 / rate
        published = np.array([state[k] for k in sorted(state)])
        ticks = np.diff(published) / 1e3
        pace = (published[-1] - published[1]) / 1e3 / ((len(published) - 2) * period_us)  # wall ÷ simulated time
        miss = status["missed_deadlines"] / n
        p50, p90, p99, p999 = np.percentile(latency, [50, 90, 99, 99.9])
        policy = f"SCHED_FIFO {priority}" if priority else "normal"
        rt_rows.append(
            (
                f"{rate:g}",
                policy,
                n,
                pace,
                f"{miss:.3%}",
                f"{status['stale_commands'] / n:.2%}",
                status["timeouts"],
                p50,
                p90,
                p99,
                p999,
                float(latency.max()),
                f"{np.mean(latency > period_us):.2%}",
                float(np.percentile(np.abs(ticks - period_us), 99)),
                cpu_load(run, period_us),
            )
        )
        goal = f"≤ {MISS_GOAL:.1%}" if rate == 500.0 else "(≤ 0.1 % at 500 Hz)"
        where = f"{rate:g} Hz" + (f" ({policy})" if priority else "")
        record(
            args.summary,
            f"node graph realtime {where}, {rt_duration:g} s: deadline-miss rate",
            miss * 100,
            "%",
            goal,
            miss <= MISS_GOAL if rate == 500.0 else None,
        )
        record(args.summary, f"node graph realtime {where}: command latency p50 (p99 {p99:,.0f} µs)", p50, "µs")
    print_table(
        f"Realtime ({rt_duration:g} s per rate): plant counters and command latency in µs "
        "(state k published → command k received, at the plant)",
        (
            "Hz",
            "scheduling",
            "steps",
            "wall ÷ sim",
            "missed deadlines",
            "stale commands",
            "timeouts",
            "p50",
            "p90",
            "p99",
            "p99.9",
            "max",
            "> 1 period",
            "tick jitter p99",
            "node CPU ÷ cores",
        ),
        rt_rows,
    )
    print(
        "wall ÷ sim: wall time per simulated time from state 1 to the end (1 = kept pace; the timer skips missed "
        "periods);\n"
        "missed deadline: a tick ran more than one period late; stale command: the command of the current state had\n"
        "not arrived at the tick (the previous one was applied); timeouts: ticks with the safe reaction (no command\n"
        "younger than command_timeout); tick jitter: |interval between state publishes − period|; node CPU ÷ cores:\n"
        "the node processes' CPU per period over the cores' time (1 = the machine full)"
    )
    for note in notes:
        print(note)
    return 1 if notes else 0


if __name__ == "__main__":
    sys.exit(main())
