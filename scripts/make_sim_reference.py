"""Store short `millbot sim` runs as the reference of test_sim_reference.py (issue 13: a faster simulator must give
today's numbers within 1e-12). Made once, before the speed work, at the commit the test's docstring names.

Usage: python scripts/make_sim_reference.py   (writes test/data/sim_reference.npz)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from millbot_bringup.scenario import load_scenario
from millbot_bringup.simulation import simulate

# (scenario, control rate Hz, duration s, relative tolerance of the test): fuzzy, fuzzy with seeded force noise,
# ID+PD with the cutting prediction, 6 DOF. The fuzzy law's gain is about u half-width / e half-width (~1e6 N m/rad
# on Table 6's domains), so one ulp of q (4e-16 rad at 3 rad) moves its torque by ~5e-12 of its size: 1e-10 there.
# The fuzzy runs are at 4 kHz: at 1 kHz the closed loop amplifies a change of one ulp about 1e10-fold in 0.3 s (a
# reordered sum in the cutting kernel moved q by 5e-6 of its size), at 4 and 16 kHz q stays within 1e-15.
CASES = (
    ("default", 4000.0, 0.15, 1e-10),
    ("seed000_fuzzy_noise", 4000.0, 0.15, 1e-10),
    ("seed000_pd1", 1000.0, 0.3, 1e-12),
    ("seed004_id_pd", 1000.0, 0.3, 1e-12),
)
FIELDS = ("q", "qd", "applied_torque", "command", "controller_state", "tool_wrench", "generalized_force")


def main() -> None:
    arrays = {}
    for name, rate, duration, _ in CASES:
        result = simulate(load_scenario(name, {"duration": duration, "control_rate": rate}))
        for field in FIELDS:
            arrays[f"{name}/{field}"] = getattr(result, field)
    out = Path(__file__).resolve().parents[1] / "test" / "data" / "sim_reference.npz"
    np.savez_compressed(out, **arrays)
    print(f"{out}: {len(arrays)} arrays, {out.stat().st_size} bytes")


if __name__ == "__main__":
    main()
