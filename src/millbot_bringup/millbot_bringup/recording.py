"""What the recorder does with each message, without ROS (the node only feeds it): log times, end of run.

Log time of a message = its simulation time: header.stamp (/joint_states, /millbot/command,
/millbot/cutting_wrench), Clock.clock (/clock) or data[0] = t_k (/millbot/controller_state,
/millbot/generalized_force). Messages without a time (the latched plan, plan_info, plant_status,
robot_description) are logged at the latest simulation time seen so far on any topic (0 before the
first), so a bag's log times never come from the wall clock. /millbot/run_info is written first, at 0.

With ``stop_when_finished`` the recording ends once /millbot/plant_status has said ``finished`` or
``fault`` and no message has arrived for ``drain_s`` (the last commands and controller states are still
in flight when the plant reports). The bag is marked ``millbot.complete: "true"`` only if the plant
reported ``finished``; ``millbot.stop_reason`` says finished / fault: <message> / stopped / no data.
Then the recording also waits up to ``end_wait_s`` longer while a plan topic (trajectory, tool path,
plan_info, scene, robot_description, tf_static) has not arrived or one of the plant's streams (/clock, /joint_states,
/millbot/cutting_wrench, /millbot/generalized_force — all stamped every step) lags behind the latest
stamp: the plan is transient local and reaches a recorder whose DDS discovery of the planner was slow once
matched; samples lost in transport are repaired after the writer's next heartbeat (Fast DDS default: 3 s).
What is still missing after that wait is named in the stop reason and the bag is marked incomplete; so is a
plant stream with fewer distinct stamps than the steps the plant reported (a sample that fell out of a
STREAM_DEPTH history before the recorder took it), and so is, once the plant finished, one of the controller's
streams (/millbot/command, /millbot/controller_state: one of each per answered state) with fewer distinct stamps
than the other or than the states the plant's finished status says were ``answered`` (seen in clean-clone
`make test` runs under load: a recorder stopped for 3 s closed 0.5 s after the plant's end, before the repair came,
once with all commands but 1,750 of 4,001 controller states, once with 1,473 of each) by more than ANSWER_SLACK =
1 (a controller killed between the sends of its last answer), and so is /tf with fewer distinct stamps than the
``tf_stamps`` the plant's finished status reports.

With ``data_timeout_s`` > 0 the recording also ends when the stamped streams have started and then nothing
at all has arrived for that long while the plant has not reported its end (the plant is gone): stop
reason ``no data for <s> s (plant gone?)``, bag closed, marked incomplete. A plan topic not recorded by then is
waited for ``end_wait_s`` longer (the planner may still be there; seen once in 100 fault-test runs under load:
the plant was killed 0.1 s into the run, before the recorder's slow discovery of the planner delivered it).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import yaml

from millbot_common import cdr
from millbot_common.messages import (
    CONTROLLER_STREAMS,
    PLANT_END_STATES,
    PLANT_STREAMS,
    TOPIC_BY_NAME,
    Topic,
    decode_string,
    message_time_ns,
)
from millbot_common.plan_info import PlanInfo

from .bag_writer import BagWriter

# A bag short of one answer on a controller stream after the wait is still complete: a controller that ends (is
# killed) between its sends of one answer (command, then state; to the plant, then to the recorder) never sends the
# rest, and the plant steps on in realtime mode. Two or more short is a loss.
ANSWER_SLACK = 1
PLAN_TOPICS = (
    Topic.TRAJECTORY,
    Topic.TOOL_PATH,
    Topic.PLAN_INFO,
    Topic.SCENE,
    Topic.ROBOT_DESCRIPTION,
    Topic.TF_STATIC,
)


class Recorder:
    """Writes incoming serialized messages into one bag with simulation-time log times."""

    def __init__(
        self,
        bag_dir: str | Path,
        run_info_yaml: str = "",
        *,
        stop_when_finished: bool = False,
        drain_s: float = 0.5,
        flush_period_s: float = 0.5,
        data_timeout_s: float = 0.0,
        end_wait_s: float = 0.0,
        compression: str = "zstd",
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        try:  # checked before the bag directory is created
            yaml.safe_load(run_info_yaml)
        except yaml.YAMLError as exc:
            raise ValueError(f"recorder: parameter 'run_info' is not valid YAML: {exc}") from exc
        self.writer = BagWriter(bag_dir, flush_period_s=flush_period_s, compression=compression, clock=clock)
        self.writer.write_run_info(run_info_yaml or "{}\n", 0)
        self.stop_when_finished = stop_when_finished
        self.drain_s = drain_s
        self.data_timeout_s = data_timeout_s
        self.end_wait_s = end_wait_s
        self.latest_by_topic: dict[str, int] = {}
        self.steps_by_topic: dict[str, int] = {}  # distinct stamps (a republished state of step 0 counts once)
        self.streaming = False  # a stamped stream message (/clock, /joint_states, ...) has arrived
        self.clock = clock
        self.latest_ns = 0
        self.end_state: dict | None = None
        self.last_message = clock()
        self.rejected: dict[str, int] = {}
        self.expected_chunks = 1  # of each chunked plan topic: plan_info's trajectory_chunks once it arrived

    @property
    def path(self) -> Path:
        """The bag directory."""
        return self.writer.path

    def log_time_ns(self, topic: str, raw: bytes | memoryview) -> int:
        """Log time of a message: its simulation time, else the latest simulation time seen."""
        stamp = message_time_ns(TOPIC_BY_NAME[topic], raw)
        if stamp is None:
            return self.latest_ns
        self.latest_ns = max(self.latest_ns, stamp)
        if stamp > self.latest_by_topic.get(topic, -1):
            self.latest_by_topic[topic] = stamp
            self.steps_by_topic[topic] = self.steps_by_topic.get(topic, 0) + 1
        return stamp

    def on_message(self, topic: str, raw: bytes | memoryview) -> str | None:
        """Record one message; returns a warning for a malformed one (not recorded if its time cannot be read)."""
        self.last_message = self.clock()
        try:
            log_time = self.log_time_ns(topic, raw)
        except cdr.CdrError as exc:
            self.rejected[topic] = self.rejected.get(topic, 0) + 1
            return f"{topic}: malformed message not recorded ({exc})"
        self.writer.write(topic, log_time, raw)
        self.streaming = self.streaming or TOPIC_BY_NAME[topic].stamp != "none"
        if topic == Topic.PLAN_INFO:
            try:
                self.expected_chunks = max(PlanInfo.from_yaml(decode_string(raw)).trajectory_chunks, 1)
            except ValueError as exc:  # recorded as sent; the plan topics are then expected in one chunk each
                return str(exc)
        elif topic == Topic.PLANT_STATUS:
            try:
                value = yaml.safe_load(decode_string(raw))
            except (yaml.YAMLError, cdr.CdrError) as exc:
                return f"{topic}: not YAML ({exc})"
            if isinstance(value, dict):
                self._status(value)
        return None

    def _status(self, status: dict) -> None:
        if status.get("state") in PLANT_END_STATES and self.end_state is None:
            self.end_state = status

    @property
    def quiet_s(self) -> float:
        """Seconds since the last message arrived (since the start before the first one)."""
        return self.clock() - self.last_message

    @property
    def silent(self) -> bool:
        """The streams started, the plant has not reported its end, and nothing arrived for ``data_timeout_s``."""
        return (
            self.data_timeout_s > 0
            and self.streaming
            and self.end_state is None
            and self.quiet_s >= self.data_timeout_s
        )

    @property
    def done(self) -> bool:
        """``silent`` (and ``end_wait_s`` more while a plan topic is missing), or ``stop_when_finished`` and the plant
        has ended and the topics were quiet for ``drain_s``."""
        if self.silent:
            return not self.plan_missing() or self.quiet_s >= self.data_timeout_s + self.end_wait_s
        if not self.stop_when_finished or self.end_state is None:
            return False
        return self.quiet_s >= self.drain_s + (self.end_wait_s if self.missing_at_end() else 0.0)

    def plan_missing(self) -> list[str]:
        """Plan topics not recorded yet, and chunked ones with fewer chunks than plan_info announces."""
        missing = []
        for topic in PLAN_TOPICS:
            count = self.writer.counts.get(topic, 0)
            if not count:
                missing.append(topic)
            elif TOPIC_BY_NAME[topic].chunked and count < self.expected_chunks:
                missing.append(f"{topic} ({count} of {self.expected_chunks} chunks)")
        return missing

    def missing_at_end(self, answer_slack: int = 0) -> list[str]:
        """Plan topics not recorded yet, and plant streams that lack steps: newest stamp older than the newest seen,
        or, once the plant finished, fewer distinct stamps than its steps 0..step (a sample lost on the way); then
        /tf with fewer distinct stamps than the plant published, a controller stream with more than ``answer_slack``
        distinct stamps fewer than the other or than the states the plant says were answered (one command and one
        state per answer)."""
        finished = (self.end_state or {}).get("state") == "finished"
        steps = (self.end_state or {}).get("step")
        lacking = []
        for topic in PLANT_STREAMS:
            count = self.steps_by_topic.get(topic, 0)
            if self.latest_by_topic.get(topic, -1) < self.latest_ns:
                lacking.append(topic)
            elif finished and isinstance(steps, int) and count < steps + 1:
                lacking.append(f"{topic} ({count} of {steps + 1} steps)")
        tf_stamps, tf_count = (self.end_state or {}).get("tf_stamps"), self.steps_by_topic.get(Topic.TF, 0)
        if finished and isinstance(tf_stamps, int) and tf_count < tf_stamps:
            lacking.append(f"{Topic.TF} ({tf_count} of {tf_stamps} published)")
        answers = {topic: self.steps_by_topic.get(topic, 0) for topic in CONTROLLER_STREAMS}
        answered = (self.end_state or {}).get("answered")
        most = max(*answers.values(), answered if isinstance(answered, int) else 0)
        if finished:
            lacking += [
                f"{topic} ({count} of {most} answers)"
                for topic, count in answers.items()
                if count < most - answer_slack
            ]
        return self.plan_missing() + lacking

    def close(self) -> str:
        """Close the bag, marking it complete iff the plant reported ``finished`` (and, with ``end_wait_s`` > 0,
        nothing is missing at the end: the stop reason then names what is); returns the stop reason."""
        state = (self.end_state or {}).get("state")
        reason = {"finished": "finished", "fault": f"fault: {(self.end_state or {}).get('message', '')}"}.get(
            state, f"no data for {self.data_timeout_s:g} s (plant gone?)" if self.silent else "stopped"
        )
        missing = self.missing_at_end(ANSWER_SLACK) if self.end_wait_s > 0 and state == "finished" else []
        if missing:
            reason = f"finished, but {', '.join(missing)} did not arrive completely"
        self.writer.close(complete=state == "finished" and not missing, stop_reason=reason)
        return reason
