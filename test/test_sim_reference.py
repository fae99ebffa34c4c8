"""`millbot sim` gives the numbers it gave before the simulator speed work (issue 13): 1e-12 (ID+PD), 1e-9 (fuzzy).

The reference (test/data/sim_reference.npz) was made by scripts/make_sim_reference.py with the cores of commit
5234040 (2026-12-18, before any speed change); its CASES say which runs (fuzzy at 4 kHz, where its loop does not
amplify rounding, and why). Every series of the
run is compared: joint states, applied and commanded torques, the controller-state block, wrench and Q_cut. The runs
follow the reference's own joint waypoints (stored with it), so the test judges the simulator; today's plan is compared
with those waypoints on its own, within the IK's tolerance (make_sim_reference.PLAN_FIELDS).
Tolerance relative to each series' largest magnitude (reordered floating-point sums in compiled kernels move
results by a few ulps, which the fuzzy law's gain turns into up to 5e-10 of its torque: CASES; a modelling change
moves them by orders of magnitude more). The runs happen in a child process with the numeric libraries pinned to the
reference machine's AVX2 paths (scripts/make_sim_reference.py says why: native AVX-512 dispatch moved them by 4e-10).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPTS = Path(__file__).parents[1] / "scripts"
sys.path.insert(0, str(SCRIPTS))
from make_sim_reference import CASES, PLAN_FIELDS, PLAN_TOLERANCE  # noqa: E402  (one list of what the reference holds)


@pytest.fixture(scope="module")
def differences() -> dict[str, dict[str, float]]:
    """Each case's worst relative difference to the reference, simulated in a child process whose numeric libraries
    are pinned to the reference machine's instruction set (make_sim_reference.PINNED_ENVIRONMENT)."""
    done = subprocess.run(
        [sys.executable, str(SCRIPTS / "make_sim_reference.py"), "--compare"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.splitlines()[-1])


@pytest.mark.parametrize(("name", "rate", "duration", "tolerance"), CASES)
def test_a_short_run_equals_the_stored_reference(differences, name, rate, duration, tolerance):
    for field, worst in differences[name].items():
        if field not in PLAN_FIELDS:
            assert worst <= tolerance, f"{name}: {field} differs by {worst:.3g} of its largest magnitude"


@pytest.mark.parametrize("name", [case[0] for case in CASES])
def test_todays_plan_is_the_reference_runs_plan_within_the_ik_tolerance(differences, name):
    for field in PLAN_FIELDS:
        worst = differences[name][field]
        assert worst <= PLAN_TOLERANCE, f"{name}: the plan's {field} differs by {worst:.3g}"
