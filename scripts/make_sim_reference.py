"""Store short `millbot sim` runs as the reference of test_sim_reference.py (issue 13: a faster simulator must give
today's numbers within 1e-12). Made once, before the speed work, at the commit the test's docstring names.

Usage: python scripts/make_sim_reference.py   (writes test/data/sim_reference.npz)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from millbot_bringup.scenario import load_scenario
from millbot_bringup.simulation import simulate

SCENARIOS = ("default", "seed000_pd1", "seed000_fuzzy_noise", "seed004_id_pd")  # fuzzy, id_pd (+cutting), noise, 6 DOF
DURATION = 0.3
FIELDS = ("q", "qd", "applied_torque", "command", "controller_state", "tool_wrench", "generalized_force")


def main() -> None:
    arrays = {}
    for name in SCENARIOS:
        result = simulate(load_scenario(name, {"duration": DURATION}))
        for field in FIELDS:
            arrays[f"{name}/{field}"] = getattr(result, field)
    out = Path(__file__).resolve().parents[1] / "test" / "data" / "sim_reference.npz"
    np.savez_compressed(out, **arrays)
    print(f"{out}: {len(arrays)} arrays, {out.stat().st_size} bytes")


if __name__ == "__main__":
    main()
