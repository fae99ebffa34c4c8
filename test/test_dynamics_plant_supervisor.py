"""Plant supervision rules without DDS (plant_supervisor.py), driven by fake wall-clock times (s).

Command checks and their warnings, the lockstep duplicate answer that is not counted, realtime deadlines (a late
tick is one miss, then the deadline resyncs), stale commands, the command timeout's safe reaction
τ = G(q) − D_j q̇ with D_j = min(D, M_jj/(2·dt)), which watchdog timeout applies, the republish period of
step 0 and the re-report of changed counters.
"""

from __future__ import annotations

import numpy as np
import pytest

from millbot_common.parameters import validate
from millbot_dynamics import load_robot
from millbot_dynamics.plant import PlantState
from millbot_dynamics.plant_config import PLANT_SCHEMA
from millbot_dynamics.plant_supervisor import (
    REPUBLISH_PERIOD,
    STATUS_PERIOD,
    Counters,
    PlantSupervisor,
    StatusEvent,
    SupervisorSettings,
    Verdict,
)

ROBOT = load_robot("robot8")
N = ROBOT.n_joints
START = 1000.0  # s: the fake monotonic time at which the node starts
MS = 1_000_000  # ns


def supervisor(**values: object) -> PlantSupervisor:
    """A supervisor from validated plant parameters (defaults but for ``values``), started at START."""
    return PlantSupervisor(ROBOT, SupervisorSettings.from_values(validate(PLANT_SCHEMA, values, "test")), START)


def realtime(**values: object) -> PlantSupervisor:
    """Realtime at 200 Hz (dt = 5 ms), command_timeout 20 ms, D = 200 N·m·s/rad."""
    return supervisor(mode="realtime", control_rate=200.0, command_timeout=0.02, **values)


def state(step: int, period_ns: int = 5 * MS, qd: float = 0.0) -> PlantState:
    """The state of step k at the robot's home with q̇ = qd on every joint."""
    zeros = np.zeros(N)
    return PlantState(step, step * period_ns / 1e9, ROBOT.home, np.full(N, qd), zeros, zeros, np.zeros(6))


def torque(value: float = 1.0, n: int = N) -> np.ndarray:
    return np.full(n, value)


def test_settings_come_from_the_plant_parameters() -> None:
    settings = SupervisorSettings.from_values(validate(PLANT_SCHEMA, {}, "test"))
    assert settings == SupervisorSettings("lockstep", 1000.0, 0.005, 5.0, 60.0, 200.0)


# --- commands ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_bad_commands_are_rejected_counted_and_named(mode: str) -> None:
    gate = supervisor(mode=mode)
    bad = [
        (torque(n=N - 1), 0, "7 efforts, expected 8"),
        (np.r_[torque(n=N - 1), np.nan], 0, "non-finite effort"),
        (np.r_[np.inf, torque(n=N - 1)], 0, "non-finite effort"),
        (torque(), 5 * MS, "stamp 0.005000 s does not answer the state at 0.000000 s"),
    ]
    for number, (effort, stamp_ns, problem) in enumerate(bad, start=1):
        assert gate.receive(effort, stamp_ns, 0) == Verdict(False, f"rejected command ({number} so far): {problem}")
    assert gate.counters == Counters(rejected_commands=4) and gate.command is None and gate.answered == 0
    assert gate.receive(torque(2.0), 0, 0) == Verdict(True)
    assert gate.command.stamp_ns == 0 and np.array_equal(gate.command.torque, torque(2.0))


def test_lockstep_needs_the_stamp_of_the_current_state() -> None:
    gate = supervisor()
    assert gate.receive(torque(), 3 * MS, 2 * MS).warning == (
        "rejected command (1 so far): stamp 0.003000 s does not answer the state at 0.002000 s"
    )
    assert gate.receive(torque(), 2 * MS, 2 * MS) == Verdict(True)


def test_lockstep_duplicate_answer_to_an_old_state_is_ignored_without_counting() -> None:
    gate = supervisor()
    assert gate.receive(torque(2.0), 1 * MS, 2 * MS) == Verdict(False)  # older than the state, none in use yet
    assert gate.receive(torque(2.0), 2 * MS, 2 * MS).accepted
    assert gate.receive(torque(3.0), 1 * MS, 3 * MS) == Verdict(False)  # an answer to the republished state 1
    assert gate.receive(np.r_[np.nan, torque(n=N - 1)], 1 * MS, 3 * MS) == Verdict(False)  # length right: not counted
    assert gate.counters.rejected_commands == 0 and gate.command.stamp_ns == 2 * MS and gate.answered == 1
    # the exception needs the right number of efforts: a short old command is counted
    assert gate.receive(torque(n=3), 1 * MS, 3 * MS) == Verdict(
        False, "rejected command (1 so far): 3 efforts, expected 8"
    )


def test_realtime_accepts_older_stamps_but_not_newer_nor_out_of_order() -> None:
    gate = realtime()
    assert gate.receive(torque(2.0), 10 * MS, 25 * MS) == Verdict(True)  # late, but the newest so far
    assert gate.receive(torque(3.0), 20 * MS, 25 * MS) == Verdict(True)
    assert gate.receive(torque(4.0), 10 * MS, 25 * MS) == Verdict(
        False, "rejected command (1 so far): stamp 0.010000 s is older than the command in use (0.020000 s)"
    )
    assert gate.receive(torque(5.0), 30 * MS, 25 * MS) == Verdict(
        False, "rejected command (2 so far): stamp 0.030000 s does not answer the state at 0.025000 s"
    )
    assert gate.counters.rejected_commands == 2 and gate.command.stamp_ns == 20 * MS
    assert np.array_equal(gate.command.torque, torque(3.0))
    assert gate.receive(torque(6.0), 20 * MS, 25 * MS) == Verdict(True)  # the same stamp again is not older
    assert gate.answered == 2  # distinct accepted stamps: the states answered


# --- realtime ticks ---------------------------------------------------------------------------------------
def started(gate: PlantSupervisor, now: float = START) -> PlantSupervisor:
    """The realtime clock started at ``now`` by the command for t = 0."""
    assert gate.receive(torque(2.0), 0, 0).accepted and not gate.clock_started
    gate.start_clock(now)
    assert gate.clock_started and gate.next_deadline == pytest.approx(now + 0.005, abs=1e-12)
    return gate


def test_a_late_tick_is_one_missed_deadline_then_the_deadline_resyncs() -> None:
    gate = started(realtime())  # dt = 5 ms, first deadline START + 5 ms
    gate.tick(START + 0.005, state(0), 0)  # on time
    gate.tick(START + 0.0149, state(0), 0)  # 4.9 ms after its deadline (10 ms): less than a period late
    assert gate.counters.missed_deadlines == 0 and gate.next_deadline == pytest.approx(START + 0.015, abs=1e-12)
    gate.tick(START + 0.5, state(0), 0)  # ~97 periods late: one miss, the next deadline is one period from now
    assert gate.counters.missed_deadlines == 1 and gate.next_deadline == pytest.approx(START + 0.505, abs=1e-12)
    gate.tick(START + 0.505, state(0), 0)
    assert gate.counters.missed_deadlines == 1
    gate.tick(START + 0.5151, state(0), 0)  # 5.1 ms after its deadline (510 ms): more than a period late
    assert gate.counters.missed_deadlines == 2 and gate.next_deadline == pytest.approx(START + 0.5201, abs=1e-12)
    assert gate.counters == Counters(missed_deadlines=2)  # the command for t = 0 answers the state: not stale


def test_a_command_not_for_the_current_state_is_stale_and_still_applied() -> None:
    gate = started(realtime())
    tick = gate.tick(START + 0.005, state(0), 0)
    assert gate.counters.stale_commands == 0 and np.array_equal(tick.torque, torque(2.0))
    for step in (1, 2, 3, 4):  # age 5 .. 20 ms <= command_timeout = 20 ms
        tick = gate.tick(START + 0.005 * (step + 1), state(step), step * 5 * MS)
        assert np.array_equal(tick.torque, torque(2.0)) and not tick.feed_hold and tick.event is None
    assert gate.counters == Counters(stale_commands=4)


def test_command_timeout_starts_the_safe_reaction_with_capped_damping_and_commands_resume() -> None:
    gate = started(realtime())
    for step in range(1, 5):
        gate.tick(START + 0.005 * (step + 1), state(step), step * 5 * MS)
    tick = gate.tick(START + 0.03, state(5, qd=1.0), 25 * MS)  # the command for t = 0 is 25 ms > 20 ms old
    assert tick.feed_hold and gate.safe_reaction
    assert tick.event == StatusEvent(
        "command timeout at t = 0.025000 s (last command received: t = 0.000000 s): "
        "safe reaction (feed hold, gravity hold with damping)",
        Counters(stale_commands=4),  # as reported when it happened: this tick's timeout not yet counted
    )
    assert gate.counters == Counters(timeouts=1, stale_commands=4)
    # τ = G(q) − D_j q̇ at q̇ = 1: D_j = min(200, M_jj/(2·5 ms)); the wrist (M_66 ≈ 0.49 kg m²) is capped to ≈ 49
    damping = ROBOT.gravity(ROBOT.home) - tick.torque
    masses = np.diag(ROBOT.mass_matrix(ROBOT.home))
    np.testing.assert_allclose(damping, np.minimum(200.0, masses / (2 * 0.005)), rtol=1e-12)
    assert damping[5] == pytest.approx(48.7, abs=0.1) and np.all(np.delete(damping, 5) == 200.0)
    # later ticks without a command: counted each, reported once
    tick = gate.tick(START + 0.035, state(6), 30 * MS)
    assert tick.feed_hold and tick.event is None and gate.counters.timeouts == 2
    np.testing.assert_array_equal(tick.torque, ROBOT.gravity(ROBOT.home))  # q̇ = 0: the gravity hold alone
    assert gate.receive(torque(7.0), 30 * MS, 35 * MS).accepted
    tick = gate.tick(START + 0.04, state(7), 35 * MS)
    assert not tick.feed_hold and not gate.safe_reaction and np.array_equal(tick.torque, torque(7.0))
    assert tick.event == StatusEvent("commands resumed at t = 0.035000 s", Counters(timeouts=2, stale_commands=5))
    assert gate.tick(START + 0.045, state(8), 40 * MS).event is None


def test_without_any_command_the_safe_torque_applies_and_counts_after_step_0() -> None:
    gate = realtime()
    gate.start_clock(START)
    tick = gate.tick(START + 0.005, state(0, qd=1.0), 0)
    assert not tick.feed_hold and tick.event is None and gate.counters == Counters()
    np.testing.assert_array_equal(tick.torque, gate.safe_torque(ROBOT.home, np.ones(N)))
    tick = gate.tick(START + 0.01, state(1), 5 * MS)
    assert tick.feed_hold and gate.counters.timeouts == 1
    assert tick.event.message == (
        "command timeout at t = 0.005000 s (last command received: none): "
        "safe reaction (feed hold, gravity hold with damping)"
    )


# --- watchdog ---------------------------------------------------------------------------------------------
def test_no_plan_within_startup_timeout_is_a_fault() -> None:
    gate = supervisor(startup_timeout=2.0)
    assert gate.plan_fault(START + 2.0) is None
    assert gate.plan_fault(START + 2.01) == "no plan within startup_timeout = 2.0 s"


def test_lockstep_step_0_waits_startup_timeout_and_is_republished() -> None:
    gate = supervisor(startup_timeout=2.0, lockstep_timeout=0.5)
    gate.published(START + 1.0)
    assert gate.watch(START + 1.0 + REPUBLISH_PERIOD - 0.01, state(0)).republish is False
    watch = gate.watch(START + 1.0 + REPUBLISH_PERIOD + 0.01, state(0))
    assert watch.republish and watch.fault is None
    watch = gate.watch(START + 2.9, state(0))  # lockstep_timeout has passed, startup_timeout not yet
    assert watch.fault is None and watch.republish and gate.counters.timeouts == 0
    watch = gate.watch(START + 3.01, state(0))
    assert watch.fault == "no command for the state at t = 0.000000 s within 2.0 s (lockstep)" and not watch.republish
    assert gate.counters == Counters(timeouts=1)


def test_lockstep_later_steps_wait_lockstep_timeout_and_are_not_republished() -> None:
    gate = supervisor(startup_timeout=2.0, lockstep_timeout=0.5)
    gate.published(START + 10.0)
    watch = gate.watch(START + 10.49, state(3, 1 * MS))
    assert watch.fault is None and not watch.republish
    watch = gate.watch(START + 10.51, state(3, 1 * MS))
    assert watch.fault == "no command for the state at t = 0.003000 s within 0.5 s (lockstep)"
    assert gate.counters == Counters(timeouts=1)


def test_realtime_watchdog_covers_step_0_until_the_clock_starts() -> None:
    gate = realtime(startup_timeout=2.0, lockstep_timeout=0.5)
    assert gate.watch(START + 1.0, state(0)).republish
    assert gate.watch(START + 2.01, state(0)).fault == (
        "no command for the state at t = 0.000000 s within 2.0 s (realtime)"
    )
    gate = started(realtime(startup_timeout=2.0, lockstep_timeout=0.5))
    for step in (0, 1):  # the clock runs: its ticks handle late commands
        watch = gate.watch(START + 100.0, state(step))
        assert watch.fault is None and not watch.republish
    assert gate.counters.timeouts == 0


# --- status -----------------------------------------------------------------------------------------------
def test_changed_counters_are_re_reported_at_most_every_status_period() -> None:
    gate = supervisor()
    gate.reported("running", "100 steps at 1000.0 Hz, mode lockstep", gate.counters, START + 1.0)
    assert gate.report_due(START + 5.0) is None  # nothing changed
    gate.receive(torque(n=2), 0, 0)
    assert gate.report_due(START + 1.0 + STATUS_PERIOD - 0.01) is None
    report = gate.report_due(START + 1.0 + STATUS_PERIOD)
    assert (report.state, report.message, report.counters) == (
        "running",
        "100 steps at 1000.0 Hz, mode lockstep",
        Counters(),  # the counters sent then, not the live ones
    )
    gate.reported(report.state, report.message, gate.counters, START + 2.0)
    assert gate.report_due(START + 3.0) is None
    assert gate.last_report.counters == Counters(rejected_commands=1)
