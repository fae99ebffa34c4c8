"""`millbot sim` gives the numbers it gave before the simulator speed work (issue 13): 1e-12 (ID+PD), 1e-10 (fuzzy).

The reference (test/data/sim_reference.npz) was made by scripts/make_sim_reference.py with the cores of commit
5234040 (2026-12-18, before any speed change); its CASES say which runs (fuzzy at 4 kHz, where its loop does not
amplify rounding, and why). Every series of the
run is compared: joint states, applied and commanded torques, the controller-state block, wrench and Q_cut.
Tolerance relative to each series' largest magnitude (reordered floating-point sums in compiled kernels move
results by a few ulps, which the fuzzy law's gain turns into ~5e-12 of its torque: CASES; a modelling change moves
them by orders of magnitude more).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from millbot_bringup.scenario import load_scenario
from millbot_bringup.simulation import simulate

sys.path.insert(0, str(Path(__file__).parents[1] / "scripts"))
from make_sim_reference import CASES, FIELDS  # noqa: E402  (one list of what the reference holds)

REFERENCE = Path(__file__).parent / "data" / "sim_reference.npz"


@pytest.mark.parametrize(("name", "rate", "duration", "tolerance"), CASES)
def test_a_short_run_equals_the_stored_reference(name, rate, duration, tolerance):
    reference = np.load(REFERENCE)
    result = simulate(load_scenario(name, {"duration": duration, "control_rate": rate}))
    for field in FIELDS:
        want, got = reference[f"{name}/{field}"], getattr(result, field)
        assert got.shape == want.shape, (name, field)
        scale = max(float(np.max(np.abs(want))), 1e-300)
        worst = float(np.max(np.abs(got - want))) / scale
        assert worst <= tolerance, f"{name}: {field} differs by {worst:.3g} of its largest magnitude"
