"""`millbot sim`'s compiled lockstep loop (millbot_bringup.compiled_loop) gives the per-step path's numbers bit for bit.

The per-step path (ControllerRun.compute, PlantRun.step) is the nodes' own, and test_bringup_run.py checks that the
node graph records what the in-process simulation does; here every series of a compiled run is compared with the
per-step run of the same scenario: fuzzy and ID+PD laws, with and without the cutting prediction, seeded force
noise, RK4 substeps, torque limits, an initial deviation, control between the plan's waypoints (quintic Hermite) and
runs longer than one compiled chunk.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from millbot_bringup import compiled_loop
from millbot_bringup.compiled_loop import CALLEE_SOURCES, CHUNK, CompiledLoop, sources_fingerprint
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
        ("default", CHUNK / 1000.0, []),  # the last chunk is the one step not stepped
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


CALLER = """
import sys
import numba
import callee
from millbot_bringup.compiled_loop import key_cache_on

@numba.njit(cache=True)
def total():
    return callee.value()

if sys.argv[1] == "keyed":
    key_cache_on(total, [callee.__file__])
print(total())
"""


def test_the_cache_of_a_kernel_is_keyed_on_the_files_of_the_kernels_it_calls(tmp_path):
    """numba stamps a cache with the decorated function's own file: after a change in a file whose kernel it calls,
    an unkeyed cache still runs the old kernel (so the test can fail), a keyed one (key_cache_on) recompiles."""
    (tmp_path / "caller.py").write_text(CALLER)

    def run(mode: str, value: int) -> str:
        (tmp_path / "callee.py").write_text(
            f"import numba\n\n\n@numba.njit(cache=True)\ndef value():\n    return {value}\n"
        )
        done = subprocess.run(
            [sys.executable, "caller.py", mode], cwd=tmp_path, capture_output=True, text=True, timeout=120
        )
        assert done.returncode == 0, done.stderr[-2000:]
        return done.stdout.strip()

    assert (run("unkeyed", 1), run("unkeyed", 2)) == ("1", "1")  # stale: numba's own stamp misses the change
    assert (run("keyed", 3), run("keyed", 4), run("keyed", 4)) == ("3", "4", "4")


def test_the_compiled_loop_is_keyed_on_its_callees():
    index = compiled_loop._run_chunk._cache._cache_file
    assert index._source_stamp[1] == sources_fingerprint(CALLEE_SOURCES)
    assert {path.name for path in CALLEE_SOURCES} == {"articulated.py", "trajectory.py", "fuzzy.py"}


def test_a_torque_that_is_not_finite_is_refused_at_the_same_step_by_both_paths():
    """Gains of 1e308 overflow the ID+PD torque to ±inf/NaN: Plant.step refuses it, and so does the compiled loop."""
    scenario = load_scenario("seed000_pd1", {"duration": 0.05, "controller_overrides": {"controller.kp": [1e308] * 8}})
    errors = []
    for compiled in (False, True):
        with pytest.raises(ValueError, match="torque must be 8 finite values") as refused, np.errstate(all="ignore"):
            simulate(scenario, compiled=compiled)
        errors.append(str(refused.value))
    assert errors[0] == errors[1]
