"""`millbot sim` gives the numbers it gave before the simulator speed work (issue 13), within 1e-12.

The reference (test/data/sim_reference.npz) was made by scripts/make_sim_reference.py at commit 5234040
(2026-12-18, before any speed change): 0.3 s of the default fuzzy run, seed000_pd1 (ID+PD with
the cutting prediction), seed000_fuzzy_noise (seeded force noise) and seed004_id_pd (6 DOF). Every series of the
run is compared: joint states, applied and commanded torques, the controller-state block, wrench and Q_cut.
Relative tolerance 1e-12 of each series' largest magnitude (reordered floating-point sums in compiled kernels move
results by a few ulps; a modelling change moves them by orders of magnitude more).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from millbot_bringup.scenario import load_scenario
from millbot_bringup.simulation import simulate

REFERENCE = Path(__file__).parent / "data" / "sim_reference.npz"
SCENARIOS = ("default", "seed000_pd1", "seed000_fuzzy_noise", "seed004_id_pd")
FIELDS = ("q", "qd", "applied_torque", "command", "controller_state", "tool_wrench", "generalized_force")


@pytest.mark.parametrize("name", SCENARIOS)
def test_a_short_run_equals_the_stored_reference_within_1e_12(name):
    reference = np.load(REFERENCE)
    result = simulate(load_scenario(name, {"duration": 0.3}))
    for field in FIELDS:
        want, got = reference[f"{name}/{field}"], getattr(result, field)
        assert got.shape == want.shape, (name, field)
        scale = max(float(np.max(np.abs(want))), 1e-300)
        worst = float(np.max(np.abs(got - want))) / scale
        assert worst <= 1e-12, f"{name}: {field} differs by {worst:.3g} of its largest magnitude"
