"""`millbot sim`'s compiled lockstep loop (millbot_bringup.compiled_loop) gives the per-step path's numbers bit for bit.

The per-step path (ControllerRun.compute, PlantRun.step) is the nodes' own, and test_bringup_run.py checks that the
node graph records what the in-process simulation does; here every series of a compiled run is compared with the
per-step run of the same scenario: fuzzy and ID+PD laws, with and without the cutting prediction, seeded force
noise, RK4 substeps, torque limits, an initial deviation, control between the plan's waypoints (quintic Hermite) and
runs longer than one compiled chunk.
"""

from __future__ import annotations

import numpy as np
import pytest

from millbot_bringup.compiled_loop import CHUNK, CompiledLoop, drop_stale_cache
from millbot_bringup.scenario import load_scenario
from millbot_bringup.simulation import simulate

SERIES = (
    "q",
    "qd",
    "applied_torque",
    "command",
    "q_desired",
    "qd_desired",
    "controller_state",
    "tool_wrench",
    "generalized_force",
)
JOINTS = ("joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6", "platform_y_b", "platform_x_d")
LIMITS = [f"plant.torque_limit.{j}={limit}" for j, limit in zip(JOINTS, (1200, 9000, 4000, 700, 900, 1000, 1500, 900))]


@pytest.mark.parametrize(
    ("name", "duration", "settings"),
    [
        ("default", 0.3, []),
        ("default", (CHUNK + 100) / 1000.0, []),  # over a chunk boundary
        ("default", 0.1, ["control_rate=4000", "plant.substeps=3"]),  # Hermite between 1 kHz waypoints, substeps
        ("seed000_fuzzy_noise", 0.2, LIMITS),
        ("seed000_fuzzy_deviation", 0.2, []),
        ("seed000_pd1", 0.3, []),  # ID+PD with its cutting prediction (Table 5 case 1)
        ("seed000_pd2", 0.2, ["control_rate=2000", "plant.substeps=2"]),
        ("seed004_id_pd", 0.3, []),  # 6 DOF
    ],
)
def test_the_compiled_loop_gives_the_per_step_numbers_bit_for_bit(name, duration, settings):
    scenario = load_scenario(name, {"duration": duration}, settings)
    step_by_step, compiled = simulate(scenario, compiled=False), simulate(scenario)
    assert len(compiled.stamps_ns) == round(duration * scenario.node_parameters["plant"]["control_rate"]) + 1
    for series in SERIES:
        assert np.array_equal(getattr(compiled, series), getattr(step_by_step, series)), series
    assert compiled.transforms.keys() == step_by_step.transforms.keys() and compiled.transforms
    for k, moving in compiled.transforms.items():
        assert np.array_equal(moving.translations, step_by_step.transforms[k].translations)
    assert compiled.tool_errors.keys() == step_by_step.tool_errors.keys()
    assert all(np.array_equal(error, step_by_step.tool_errors[k]) for k, error in compiled.tool_errors.items())
    assert np.abs(compiled.command).max() > 0 and np.abs(compiled.tool_wrench).max() > 0
    if settings is LIMITS:  # the limits clip: the applied torque is the last command clipped
        limit = np.array([float(setting.split("=")[1]) for setting in LIMITS])
        assert (np.abs(compiled.command) > limit).any()
        assert np.array_equal(compiled.applied_torque[1:], np.clip(compiled.command[:-1], -limit, limit))


@pytest.mark.parametrize("name", ["seed000_fuzzy_pid", "seed000_id_pid_noise"])
def test_laws_with_integral_action_keep_the_per_step_path(name, monkeypatch):
    built, original = [], CompiledLoop.of
    monkeypatch.setattr(
        CompiledLoop, "of", lambda controller, plant: built.append(original(controller, plant)) or built[-1]
    )
    result = simulate(load_scenario(name, {"duration": 0.05}))
    assert built == [None] and np.abs(result.command).max() > 0


def test_a_cache_compiled_with_other_callee_sources_is_dropped(tmp_path):
    """numba keys _run_chunk's cache by its own file: a change in a file whose kernels it calls must drop it."""
    callee = tmp_path / "callee.py"
    callee.write_text("kernel = 1\n")
    cached = [tmp_path / "compiled_loop._run_chunk-40.py311.nbi", tmp_path / "compiled_loop._run_chunk-40.py311.1.nbc"]
    other = tmp_path / "articulated._aba-93.py311.nbi"
    for path in (*cached, other):
        path.write_text("cache")
    drop_stale_cache(tmp_path, [callee], "compiled_loop._run_chunk")  # no stamp yet: dropped
    assert not any(path.exists() for path in cached) and other.exists()
    for path in cached:
        path.write_text("cache")
    drop_stale_cache(tmp_path, [callee], "compiled_loop._run_chunk")  # same callees: kept
    assert all(path.exists() for path in cached)
    callee.write_text("kernel = 2\n")
    drop_stale_cache(tmp_path, [callee], "compiled_loop._run_chunk")  # a callee changed: dropped
    assert not any(path.exists() for path in cached) and other.exists()
