"""Node `recorder` (ros2 run millbot_bringup recorder): every millbot topic into one MCAP bag.

Thin shell around ``recording.Recorder``: one raw (serialized) subscription per topic of the topic table
(docs/ARCHITECTURE.md), transient local for the latched ones; a timer flushes the bag so a killed
recorder leaves a readable file. SIGINT/SIGTERM close the bag completely and exit 0.

Parameters: ``output`` (bag directory, must not exist), ``run_info`` (YAML: scenario + resolved
parameters; recorded as /millbot/run_info and as bag metadata), ``stop_when_finished`` (end after the
plant reports finished/fault and the topics are quiet for ``drain_s``), ``flush_period_s``, ``data_timeout_s``
(end, exit 0, when the streams stop for that long before the plant reported its end: the plant is gone),
``end_wait_s`` (at the end, wait this much longer for plan topics not yet recorded and plant streams behind
the newest stamp: late DDS discovery or repair, see recording).
"""

from __future__ import annotations

import importlib

from rclpy.node import Node

from millbot_common.messages import RECORDED_TOPICS, TopicSpec
from millbot_common.parameters import Parameter, non_negative, one_of, positive
from millbot_common.ros_support import read_parameters, run, subscription

from .bag_writer import COMPRESSIONS
from .recording import Recorder

RECORDER_SCHEMA = (
    Parameter(
        "output",
        "",
        "bag directory to create (must not exist)",
        lambda v: None if v.strip() else "must name the bag directory",
    ),
    Parameter("run_info", "", "YAML of the scenario and every node's resolved parameters"),
    Parameter("stop_when_finished", False, "stop once /millbot/plant_status is finished/fault and drained"),
    Parameter("drain_s", 0.5, "quiet time after the plant's end before closing [s]", non_negative),
    Parameter("flush_period_s", 0.5, "longest time written data waits before reaching the file [s]", positive),
    Parameter("compression", "zstd", "MCAP chunk compression: zstd or none", one_of(*COMPRESSIONS)),
    Parameter("end_wait_s", 5.0, "extra wait at the end for missing plan topics or lagging streams [s]", non_negative),
    Parameter(
        "data_timeout_s", 10.0, "close and exit when no message came for this long mid-run [s] (0: never)", non_negative
    ),
)


def message_class(msgtype: str) -> type:
    """The rclpy message class of a type name such as ``sensor_msgs/msg/JointState``."""
    package, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


class RecorderNode(Node):
    """The recorder's ROS adapter (see module docstring)."""

    def __init__(self) -> None:
        super().__init__("recorder")
        values = read_parameters(self, RECORDER_SCHEMA)
        self.exit_code = 0
        self.recorder = Recorder(
            values["output"],
            values["run_info"],
            stop_when_finished=values["stop_when_finished"],
            drain_s=values["drain_s"],
            flush_period_s=values["flush_period_s"],
            data_timeout_s=values["data_timeout_s"],
            end_wait_s=values["end_wait_s"],
            compression=values["compression"],
        )
        for spec in RECORDED_TOPICS:
            subscription(self, message_class(spec.msgtype), spec.name, self._callback(spec), raw=True)
        self.create_timer(min(0.1, values["flush_period_s"]), self.recorder.writer.flush_if_due)
        self.get_logger().info(f"recording {len(RECORDED_TOPICS)} topics to {self.recorder.path}")

    def _callback(self, spec: TopicSpec):
        def on_message(raw: bytes) -> None:
            warning = self.recorder.on_message(spec.name, raw)
            if warning:
                self.get_logger().warn(warning)

        return on_message

    def close(self) -> None:
        """Flush and close the bag (called by ``run`` on every exit path)."""
        log = self.get_logger().error if self.recorder.silent else self.get_logger().info
        quiet_s = self.recorder.quiet_s
        reason = self.recorder.close()
        log(
            f"closed {self.recorder.path}: {sum(self.recorder.writer.counts.values())} messages, stop reason: {reason}"
            f" (last message {quiet_s:.3f} s before the stop)"
        )


def main() -> None:
    """Entry point ``recorder``."""
    raise SystemExit(run(RecorderNode, until=lambda node: node.recorder.done))


if __name__ == "__main__":
    main()
