"""Does a writer block after its shared-memory reader is SIGKILLed? (issue "No flaky fault test"; not a test).

Per trial, in a private network namespace with LOCALHOST discovery (so Fast DDS adds its shared-memory transport,
as for `millbot run`): a publisher process sends a 1 kB std_msgs/String on /probe as fast as it can (reliable,
depth 1000), a subscriber process takes them; the subscriber is SIGKILLed at a random moment 0.3–0.8 s after the
first message arrived. The publisher reports the longest time one ``publish()`` call took in the 3 s after the
kill, and how many calls took longer than 0.5 s. Fast DDS guards each SHM port's ring buffer with an
interprocess mutex locked with a 1 s timeout (its bundled Boost: thirdparty/boost/include/boostconfig.hpp sets
BOOST_INTERPROCESS_ENABLE_TIMEOUT_WHEN_LOCKING and BOOST_INTERPROCESS_TIMEOUT_WHEN_LOCKING_DURATION_MS 1000), and
re-opens a port under its named mutex (/dev/shm/sem.fastrtps_port*_mutex) with twice that timeout before it
removes and re-creates a mutex whose owner died (SharedMemSegment::open_or_create_and_lock_named_mutex). A reader
killed while it holds them leaves them locked: the writer's next sends wait the full 1 s, then 2 s. ``--udp`` runs
the same trials over UDPv4 on loopback only (the test graphs' profile); ``--asynchronous`` publishes in
rmw_fastrtps' asynchronous mode (a Fast DDS thread does the sending).
"""

from __future__ import annotations

import argparse
import json
import random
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
from rosproc import RosGraph  # noqa: E402

PUBLISHER = r"""
import sys, time
from pathlib import Path
import numpy as np
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
work = Path(sys.argv[1])
rclpy.init()
node = rclpy.create_node("probe_publisher")
pub = node.create_publisher(String, "/probe", QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
message = String(data="x" * 1000)
while pub.get_subscription_count() == 0:
    rclpy.spin_once(node, timeout_sec=0.01)
print("matched", flush=True)
starts, durations = [], []
while not (work / "stop").exists():
    start = time.monotonic_ns()
    pub.publish(message)
    starts.append(start)
    durations.append(time.monotonic_ns() - start)
    rclpy.spin_once(node, timeout_sec=0)
np.savez(work / "publish.npz", start=np.array(starts), duration=np.array(durations))
print("saved", flush=True)
"""

SUBSCRIBER = r"""
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("probe_subscriber")
count = [0]
def on_message(message):
    count[0] += 1
    if count[0] == 1:
        print("receiving", flush=True)
node.create_subscription(String, "/probe", on_message, QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
rclpy.spin(node)
"""


def trial(work: Path, udp: bool, rng: random.Random, publisher_env: dict[str, str]) -> dict[str, float]:
    """One publisher/subscriber pair, the subscriber SIGKILLed mid-stream; the publisher's longest call after it."""
    work.mkdir()
    before = shm.fastdds_files()
    with RosGraph(work, shared_memory=not udp) as graph:
        publisher = graph.start("publisher", [sys.executable, "-c", PUBLISHER, str(work)], env=publisher_env)
        subscriber = graph.start("subscriber", [sys.executable, "-c", SUBSCRIBER])
        subscriber.wait_for("receiving", timeout=60)
        time.sleep(rng.uniform(0.3, 0.8))
        killed = time.monotonic_ns()
        subscriber.stop(signal.SIGKILL)
        time.sleep(3.0)
        (work / "stop").touch()
        publisher.wait_for("saved", timeout=60)
    shm.remove_unused(before)
    data = np.load(work / "publish.npz")
    after = data["start"] >= killed
    durations = data["duration"][after] / 1e9
    worst = int(np.argmax(durations)) if durations.size else 0
    return {
        "longest": float(durations.max(initial=0.0)),
        "slow": int(np.sum(durations > 0.5)),
        "calls": int(durations.size),
        "at": float((data["start"][after][worst] - killed) / 1e9) if durations.size else 0.0,
        "before": float(data["duration"][~after].max(initial=0) / 1e9),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=30)
    parser.add_argument("--udp", action="store_true", help="UDPv4 on loopback only instead of shared memory")
    parser.add_argument(
        "--asynchronous",
        action="store_true",
        help="the publisher in rmw_fastrtps' asynchronous publication mode (a Fast DDS thread sends)",
    )
    args = parser.parse_args()
    rng = random.Random(12)
    results = []
    with cpu_burner(3600.0), tempfile.TemporaryDirectory(prefix="millbot-shmkill-") as tmp:
        for index in range(args.trials):
            env = {"RMW_FASTRTPS_PUBLICATION_MODE": "ASYNCHRONOUS"} if args.asynchronous else {}
            result = trial(Path(tmp) / f"t{index}", args.udp, rng, env)
            results.append(result)
            print(json.dumps({"trial": index + 1, **result}), flush=True)
    longest = np.array([r["longest"] for r in results])
    mode = ("udp" if args.udp else "shm") + (", asynchronous publication" if args.asynchronous else "")
    print(
        f"\n{mode}: {len(results)} kills; longest publish() after the kill: median "
        f"{1e3 * np.median(longest):.2f} ms, max {1e3 * longest.max():.1f} ms; trials with a call > 0.5 s: "
        f"{int(np.sum(longest > 0.5))}; longest before the kill {1e3 * max(r['before'] for r in results):.1f} ms"
    )


if __name__ == "__main__":
    main()
