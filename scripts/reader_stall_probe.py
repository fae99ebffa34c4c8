"""Evidence for issue 12's lost messages: a reliable KEEP_LAST reader that stalls loses what the history cannot hold.

A publisher sends N JointStates (one every 0.5 ms, as a lockstep plant does); its subscriber stops taking messages for
STALL seconds after the 3000th. Prints, per history depth, how many of the N arrived and each process's peak RSS.
Usage: python scripts/reader_stall_probe.py STALL_S DEPTH [DEPTH ...]   (0 as DEPTH: keep all)
"""

from __future__ import annotations

import multiprocessing as mp
import os
import resource
import sys
import time

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", "77")
MESSAGES = 20000
STALL_AFTER = 3000


def _qos(depth: int):
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        depth=max(depth, 1),
        reliability=ReliabilityPolicy.RELIABLE,
        history=HistoryPolicy.KEEP_ALL if depth == 0 else HistoryPolicy.KEEP_LAST,
    )


def _peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def publisher(depth: int, ready, done) -> None:
    import rclpy
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node("stall_probe_publisher")
    pub = node.create_publisher(JointState, "/stall_probe", _qos(depth))
    while pub.get_subscription_count() < 1:
        rclpy.spin_once(node, timeout_sec=0.01)
    ready.wait()
    message = JointState(name=[f"j{i}" for i in range(10)], position=[0.0] * 10, velocity=[0.0] * 10, effort=[0.0] * 10)
    started, longest = time.monotonic(), 0.0
    for k in range(MESSAGES):
        message.header.stamp.sec = k
        before = time.monotonic()
        pub.publish(message)
        longest = max(longest, time.monotonic() - before)
        time.sleep(0.0005)
    print(
        f"  depth {depth}: published {MESSAGES} in {time.monotonic() - started:.1f} s, longest publish "
        f"{longest * 1e3:.1f} ms, publisher peak RSS {_peak_rss_mib():.0f} MiB",
        flush=True,
    )
    done.wait()
    node.destroy_node()
    rclpy.shutdown()


def subscriber(depth: int, stall: float, ready, done) -> None:
    import rclpy
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node("stall_probe_subscriber")
    seen: list[int] = []
    node.create_subscription(JointState, "/stall_probe", lambda m: seen.append(m.header.stamp.sec), _qos(depth))
    ready.set()
    stalled, last = False, time.monotonic()
    while time.monotonic() - last < 3.0 and len(seen) < MESSAGES:
        count = len(seen)
        rclpy.spin_once(node, timeout_sec=0.1)
        if len(seen) > count:
            last = time.monotonic()
        if not stalled and len(seen) >= STALL_AFTER:
            stalled = True
            time.sleep(stall)
            last = time.monotonic()
    print(
        f"  depth {depth}, reader stalled {stall} s: received {len(set(seen))} of {MESSAGES}, "
        f"lost {MESSAGES - len(set(seen))}, subscriber peak RSS {_peak_rss_mib():.0f} MiB",
        flush=True,
    )
    done.set()
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    stall_s = float(sys.argv[1])
    for depth in (int(a) for a in sys.argv[2:]):
        ready, done = mp.Event(), mp.Event()
        processes = [
            mp.Process(target=publisher, args=(depth, ready, done)),
            mp.Process(target=subscriber, args=(depth, stall_s, ready, done)),
        ]
        for process in processes:
            process.start()
        for process in processes:
            process.join(120)
            if process.is_alive():
                process.kill()
