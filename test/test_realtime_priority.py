"""MILLBOT_REALTIME_PRIORITY: every node process can ask for SCHED_FIFO before rclpy starts its DDS threads."""

import os
import subprocess
import sys

import pytest

from millbot_common.ros_support import REALTIME_PRIORITY_ENV, request_realtime_priority

PROBE = (
    "import os, threading; from millbot_common.ros_support import request_realtime_priority; "
    "request_realtime_priority(); seen = [];"
    "t = threading.Thread(target=lambda: seen.append(os.sched_getscheduler(0))); t.start(); t.join();"
    "print(os.sched_getscheduler(0) == os.SCHED_FIFO, seen[0] == os.SCHED_FIFO, os.sched_getparam(0).sched_priority)"
)


def test_the_process_and_its_later_threads_run_at_the_requested_fifo_priority():
    done = subprocess.run(
        [sys.executable, "-c", PROBE],
        env={**os.environ, REALTIME_PRIORITY_ENV: "7"},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    if "no permission for SCHED_FIFO" in done.stderr:  # without CAP_SYS_NICE: the warning, and normal scheduling
        assert done.stdout.split() == ["False", "False", "0"]
    else:  # CI runs as root: the process and a thread started later are at SCHED_FIFO 7
        assert done.stdout.split() == ["True", "True", "7"], done.stderr


@pytest.mark.parametrize("value", ["0", "100", "high", "-5"])
def test_a_bad_priority_is_refused(monkeypatch, value):
    monkeypatch.setenv(REALTIME_PRIORITY_ENV, value)
    with pytest.raises(ValueError, match=f"{REALTIME_PRIORITY_ENV}='{value}': expected a SCHED_FIFO priority 1-99"):
        request_realtime_priority()
