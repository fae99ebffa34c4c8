"""Test helper process: waits for sim time, then changes the controller's parameters via the parameter service.

Usage: python param_client.py <sim time s> <changes.yaml> ... — each YAML file is one atomic change
(a mapping parameter → value), tried in order after /clock passes the given time; prints one JSON line per
change: {"file": ..., "successful": bool, "reason": str}.
"""

import json
import sys
import time

import rclpy
import yaml
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rosgraph_msgs.msg import Clock

from millbot_common.ros_support import subscription


def main() -> None:
    rclpy.init()
    node = Node("param_client")
    sim_time = [0.0]
    subscription(node, Clock, "/clock", lambda m: sim_time.__setitem__(0, m.clock.sec + m.clock.nanosec * 1e-9))
    client = AsyncParameterClient(node, "controller")
    deadline = time.monotonic() + 60
    while sim_time[0] < float(sys.argv[1]) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.01)
    client.wait_for_services(timeout_sec=10)
    for path in sys.argv[2:]:
        changes = yaml.safe_load(open(path))
        future = client.set_parameters_atomically([Parameter(k, value=v) for k, v in changes.items()])
        rclpy.spin_until_future_complete(node, future, timeout_sec=10)
        result = future.result().result
        print(
            json.dumps(
                {"file": path, "successful": result.successful, "reason": result.reason, "sim_time": sim_time[0]}
            ),
            flush=True,
        )
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
