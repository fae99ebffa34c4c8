"""Closed loop of every shipped controller file on the Pinocchio robot8 model (seed 000 §6, Figs. 15b–16)."""

from pathlib import Path

import numpy as np
import pytest

from millbot_fuzzy_ctrl.laws import JointReference, MeasuredState
from millbot_fuzzy_ctrl.parameters import load_parameters_file

millbot_dynamics = pytest.importorskip("millbot_dynamics")

CONFIG = Path(__file__).resolve().parents[1] / "config" / "controllers"
RATE = 2000.0  # control rate (Hz); see test_fuzzy_table6_limit_cycles_at_1khz
SUBSTEPS = 2  # RK4 substeps per zero-order-hold control period
INITIAL_DEVIATION = np.array([2e-3, -2e-3, 3e-3, -5e-3, 4e-3, -4e-3, 5e-4, -5e-4])  # rad ×6, m ×2
LOAD = np.array([40.0, 250.0, 150.0, 20.0, 10.0, 4.0, 80.0, 60.0])  # constant generalized cutting load


@pytest.fixture(scope="module")
def robot():
    return millbot_dynamics.load_robot("robot8")


def reference(robot, t):
    """Slow sinusoids about the home posture (amplitudes 0.02 rad / 5 mm)."""
    w = np.linspace(1.0, 2.0, robot.n_joints)
    amplitude = np.array([0.02] * 6 + [0.005] * 2)
    return JointReference(
        robot.home + amplitude * np.sin(w * t), amplitude * w * np.cos(w * t), -amplitude * w**2 * np.sin(w * t)
    )


def closed_loop(robot, law, t_end, rate=RATE, load=np.zeros(8)):
    """Explicit RK4 of M q̈ + C q̇ + G = τ + Q under zero-order-hold τ; returns |q_d − q| per step."""
    dt = 1.0 / rate
    q, qd = reference(robot, 0.0).q + INITIAL_DEVIATION, np.zeros(robot.n_joints)
    law.reset(MeasuredState(q, qd))
    errors = []
    for k in range(int(round(t_end * rate))):
        tau = law.compute(k * dt, MeasuredState(q, qd), reference(robot, k * dt)) + load
        h = dt / SUBSTEPS
        for _ in range(SUBSTEPS):

            def f(x, v):
                return v, robot.forward_dynamics(x, v, tau)

            k1 = f(q, qd)
            k2 = f(q + h / 2 * k1[0], qd + h / 2 * k1[1])
            k3 = f(q + h / 2 * k2[0], qd + h / 2 * k2[1])
            k4 = f(q + h * k3[0], qd + h * k3[1])
            q = q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            qd = qd + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        errors.append(np.abs(reference(robot, (k + 1) * dt).q - q))
    return np.array(errors)


def build(robot, name, predicted_load=None):
    config = load_parameters_file(CONFIG / f"{name}.yaml", n_joints=robot.n_joints)
    return config.build(robot, None if config.cutting_coefficients is None else lambda t, q, qd: predicted_load)


@pytest.mark.parametrize("name", ["pd1", "id_pid", "fuzzy", "fuzzy_pid"])
def test_every_controller_file_converges_on_robot8(robot, name):
    errors = closed_loop(robot, build(robot, name, np.zeros(8)), 0.8)
    assert errors[0].max() > 1e-3
    assert errors[-int(0.1 * RATE) :].max() < 2e-5, f"{name}: {errors[-int(0.1 * RATE) :].max(0)}"


def test_integral_and_fuzzy_units_cope_with_a_mispredicted_load(robot):
    """Plant load LOAD, prediction 0.8·LOAD (like PD2): ID+PD keeps an offset, the PID laws remove it."""
    tail = slice(-int(0.1 * RATE), None)
    pd = closed_loop(robot, build(robot, "pd2", 0.8 * LOAD), 0.6, load=LOAD)[tail].max()
    pd_exact = closed_loop(robot, build(robot, "pd1", LOAD), 0.6, load=LOAD)[tail].max()
    pid = closed_loop(robot, build(robot, "id_pid", 0.8 * LOAD), 0.6, load=LOAD)[tail].max()
    fuzzy = closed_loop(robot, build(robot, "fuzzy"), 0.6, load=LOAD)[tail].max()
    fuzzy_pid = closed_loop(robot, build(robot, "fuzzy_pid"), 0.6, load=LOAD)[tail].max()
    assert pd_exact < 1e-6 < pd
    assert pid < 0.1 * pd
    assert fuzzy_pid < fuzzy


def test_fuzzy_table6_limit_cycles_at_1khz(robot):
    """With Table 6 domains the fuzzy law's local gains (ω_n up to ~1.4e3 rad/s on joint 6) are too stiff for
    a 1 kHz zero-order hold: the error settles into a bounded limit cycle instead of converging."""
    law = build(robot, "fuzzy")
    slow = closed_loop(robot, law, 0.8, rate=1000.0)[-100:].max()
    fast = closed_loop(robot, law, 0.8, rate=RATE)[-int(0.1 * RATE) :].max()
    assert fast < 2e-5 and 1e-5 < slow < 2e-3
