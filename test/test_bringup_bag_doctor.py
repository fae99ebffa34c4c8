"""An independent MCAP checker (pymcap-cli doctor) accepts our bags and flags cut-off ones.

pymcap-cli is not a project requirement (yet): the test runs when the ``pymcap-cli`` executable is
next to the test interpreter or on PATH, and is skipped otherwise.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bringup_synthetic import make_run
from millbot_bringup import bagio
from millbot_common import messages

DOCTOR = shutil.which(
    "pymcap-cli", path=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
)
pytestmark = pytest.mark.skipif(DOCTOR is None, reason="pymcap-cli is not installed")


def doctor(mcap: Path) -> tuple[int, set[str], dict]:
    """Exit code, finding codes of severity error, and the summary line of ``pymcap-cli doctor --format jsonl``."""
    result = subprocess.run(
        [DOCTOR, "doctor", "--format", "jsonl", str(mcap)], capture_output=True, text=True, timeout=60
    )
    lines = [json.loads(line) for line in result.stdout.splitlines() if line.startswith("{")]
    errors = {line["code"] for line in lines if line.get("severity") == "error"}
    summary = next(line for line in lines if line.get("type") == "summary")
    return result.returncode, errors, summary


def test_written_and_cut_off_bags_as_seen_by_pymcap_cli_doctor(tmp_path):
    bag = bagio.write_run(tmp_path / "complete", make_run("complete", duration=0.3))
    code, errors, summary = doctor(bag / "complete.mcap")
    sampled = 2 * 15  # /tf and /millbot/tool_error every 20th step
    assert code == 0 and not errors and summary["complete"] and summary["messages"] == 8 + 6 * 300 + 1 + sampled

    writer = bagio.BagWriter(tmp_path / "killed")  # a recorder killed after its last flush
    writer.write_run_info("scenario: killed\n")
    stamps = messages.seconds_to_ns(np.arange(50) * 1e-3)
    writer.write_series("/joint_states", stamps, messages.encode_joint_states(stamps, ["a"], *np.ones((3, 50, 1))))
    writer.flush()
    code, errors, _ = doctor(tmp_path / "killed" / "killed.mcap")
    assert code != 0 and {"MISSING_FOOTER", "MISSING_DATA_END"} <= errors
    assert len(bagio.recover(tmp_path / "killed").t) == 50
