"""The plant's supervision rules (no rclpy): command gate, realtime deadlines, safe reaction, watchdog, counters.

The plant node calls it with wall-clock times (time.monotonic(), s) and the stamps of the run (integer ns); every
decision takes the time as an argument, so the rules can be driven with fake times. Modes (docs/ARCHITECTURE.md,
Timing):
- commands: a command with the wrong number of efforts, a non-finite effort, a stamp newer than the current state
  (in lockstep: any other stamp than the current state's) or, in realtime, older than the command in use (arrived
  out of order) is rejected and counted in ``rejected_commands``; a lockstep command stamped for an earlier step
  (a duplicate answer to a republished state) is ignored without counting;
- lockstep: no command within lockstep_timeout (startup_timeout for the first) of the last state published is a
  fault, counted in ``timeouts``; the state of step 0 is republished every REPUBLISH_PERIOD meanwhile;
- realtime: like lockstep until the command for step 0 starts the clock; then every tick steps with the latest
  command. A tick more than one period after its deadline is a missed deadline (the deadline resyncs to it: the
  timer skips missed periods, so one late tick is one miss); a command in use that is not for the current state
  is stale; a command older than command_timeout (sim time) triggers the safe reaction, counted per tick in
  ``timeouts``: a feed hold (the feed stops, so does the chip: no cutting load) and τ = G(q) − D_j q̇ (hold
  against gravity with damping), reported when it starts and when commands resume. D_j = min(D, M_jj(q)/(2·dt)):
  damping held over a period diverges for D·dt/M_jj > 2 (the wrist, M_66 ≈ 0.49 kg m², at 200 Hz with D = 200),
  so it is capped per joint.
Changed counters are re-reported (with the last status) at most every STATUS_PERIOD.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Mapping

import numpy as np

from .model import RobotModel
from .plant import PlantState

REPUBLISH_PERIOD = 0.2  # s: re-send the waiting state so late-discovered controllers get it
STATUS_PERIOD = 0.5  # s: changed counters are re-reported on /millbot/plant_status at most this often


@dataclass
class Counters:
    """The counters of every /millbot/plant_status message."""

    rejected_commands: int = 0
    timeouts: int = 0
    missed_deadlines: int = 0
    stale_commands: int = 0


@dataclass(frozen=True)
class SupervisorSettings:
    """Mode, control rate (Hz), timeouts (s) and the safe reaction's damping D (N·m·s/rad)."""

    mode: str
    control_rate: float
    command_timeout: float
    lockstep_timeout: float
    startup_timeout: float
    safe_damping: float

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> SupervisorSettings:
        """From the validated plant parameters (plant_config.PLANT_SCHEMA)."""
        return cls(**{name: values[name] for name in cls.__dataclass_fields__})


@dataclass(frozen=True)
class Command:
    """An accepted command: its stamp (ns) and τ (N·m, N)."""

    stamp_ns: int
    torque: np.ndarray


@dataclass(frozen=True)
class Verdict:
    """The answer to a command: accepted, and the warning of a counted rejection."""

    accepted: bool
    warning: str | None = None


@dataclass(frozen=True)
class Report:
    """A status reported on /millbot/plant_status: state, message, the counters sent with it, wall time (s)."""

    state: str
    message: str
    counters: Counters
    time: float


@dataclass(frozen=True)
class StatusEvent:
    """A "running" status to report, with the counters as they were when it happened."""

    message: str
    counters: Counters


@dataclass(frozen=True)
class Tick:
    """A realtime step: τ to hold over the period, the feed hold, a status event to report first."""

    torque: np.ndarray
    feed_hold: bool
    event: StatusEvent | None = None


@dataclass(frozen=True)
class Watchdog:
    """The watchdog's decision: the fault of an expired timeout (counted), or republish the state of step 0."""

    fault: str | None = None
    republish: bool = False


class PlantSupervisor:
    """Command gate, realtime deadline accounting, safe reaction and watchdog of one plant (see module docstring)."""

    def __init__(self, robot: RobotModel, settings: SupervisorSettings, now: float) -> None:
        self.robot, self.settings = robot, settings
        self.counters = Counters()
        self.command: Command | None = None  # the command in use
        self.answered = 0  # distinct stamps accepted: one command per answered state
        self.safe_reaction = False  # realtime: commands timed out, the safe torque is applied
        self.next_deadline: float | None = None  # realtime: wall time (s) of the next tick, once the clock runs
        self.started = self.last_publish = now
        self.last_report: Report | None = None

    @property
    def lockstep(self) -> bool:
        """True in lockstep mode."""
        return self.settings.mode == "lockstep"

    @property
    def clock_started(self) -> bool:
        """True once the command for step 0 started the realtime clock."""
        return self.next_deadline is not None

    # --- commands ---------------------------------------------------------------------------------------
    def receive(self, torque: np.ndarray, stamp_ns: int, expected_ns: int) -> Verdict:
        """Accept τ stamped stamp_ns as the command in use for the state stamped expected_ns, or reject it."""
        n = self.robot.n_joints
        if torque.shape != (n,):
            problem = f"{torque.size} efforts, expected {n}"
        elif not np.all(np.isfinite(torque)):
            problem = "non-finite effort"
        elif stamp_ns > expected_ns or (self.lockstep and stamp_ns != expected_ns):
            problem = f"stamp {stamp_ns / 1e9:.6f} s does not answer the state at {expected_ns / 1e9:.6f} s"
        elif self.command is not None and stamp_ns < self.command.stamp_ns:  # realtime: arrived out of order
            problem = (
                f"stamp {stamp_ns / 1e9:.6f} s is older than the command in use ({self.command.stamp_ns / 1e9:.6f} s)"
            )
        else:
            if self.command is None or stamp_ns != self.command.stamp_ns:
                self.answered += 1
            self.command = Command(stamp_ns, torque)
            return Verdict(True)
        if self.lockstep and stamp_ns < expected_ns and torque.size == n:
            return Verdict(False)  # a duplicate answer to a republished old state is not an error
        self.counters.rejected_commands += 1
        return Verdict(False, f"rejected command ({self.counters.rejected_commands} so far): {problem}")

    # --- realtime ---------------------------------------------------------------------------------------
    def start_clock(self, now: float) -> None:
        """Start the realtime clock at wall time now (s): the first tick is due one period later."""
        self.next_deadline = now + 1.0 / self.settings.control_rate

    def tick(self, now: float, state: PlantState, expected_ns: int) -> Tick:
        """The realtime step at wall time now (s) from the state stamped expected_ns (ns)."""
        period = 1.0 / self.settings.control_rate
        if now - self.next_deadline > period:
            self.counters.missed_deadlines += 1
            self.next_deadline = now  # resync: the timer skips missed periods, so one late tick is one miss
        self.next_deadline += period
        command, event = self.command, None
        if command is not None and expected_ns - command.stamp_ns <= self.settings.command_timeout * 1e9:
            if command.stamp_ns != expected_ns:
                self.counters.stale_commands += 1
            if self.safe_reaction:
                self.safe_reaction = False
                event = StatusEvent(f"commands resumed at t = {state.t:.6f} s", replace(self.counters))
            return Tick(command.torque, self.safe_reaction, event)
        if command is not None or state.step > 0:
            if not self.safe_reaction:
                last = "none" if command is None else f"t = {command.stamp_ns / 1e9:.6f} s"
                event = StatusEvent(
                    f"command timeout at t = {state.t:.6f} s (last command received: {last}): "
                    "safe reaction (feed hold, gravity hold with damping)",
                    replace(self.counters),
                )
            self.safe_reaction = True
            self.counters.timeouts += 1
        return Tick(self.safe_torque(state.q, state.qd), self.safe_reaction, event)

    def safe_torque(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """τ = G(q) − D_j q̇ with D_j = min(safe_damping, M_jj(q)/(2·dt)) (see module docstring)."""
        damping = np.minimum(
            self.settings.safe_damping, 0.5 * self.settings.control_rate * np.diag(self.robot.mass_matrix(q))
        )
        return self.robot.gravity(q) - damping * qd

    # --- watchdog ---------------------------------------------------------------------------------------
    def published(self, now: float) -> None:
        """A state was published at wall time now (s): the command timeouts count from here."""
        self.last_publish = now

    def plan_fault(self, now: float) -> str | None:
        """The fault at wall time now (s) when no plan arrived within startup_timeout of the start."""
        if now - self.started > self.settings.startup_timeout:
            return f"no plan within startup_timeout = {self.settings.startup_timeout} s"
        return None

    def watch(self, now: float, state: PlantState) -> Watchdog:
        """Wait for the command of the current state: startup_timeout for step 0, then lockstep_timeout."""
        first = state.step == 0
        if not self.lockstep and not (first and not self.clock_started):
            return Watchdog()
        timeout = self.settings.startup_timeout if first else self.settings.lockstep_timeout
        if now - self.last_publish > timeout:
            self.counters.timeouts += 1
            return Watchdog(
                fault=f"no command for the state at t = {state.t:.6f} s within {timeout} s ({self.settings.mode})"
            )
        return Watchdog(republish=first and now - self.last_publish > REPUBLISH_PERIOD)

    # --- status -----------------------------------------------------------------------------------------
    def reported(self, state: str, message: str, counters: Counters, now: float) -> None:
        """A status with these counters was published at wall time now (s)."""
        self.last_report = Report(state, message, replace(counters), now)

    def report_due(self, now: float) -> Report | None:
        """The last status to publish again at wall time now (s): counters changed, STATUS_PERIOD passed."""
        report = self.last_report
        if report is not None and report.counters != self.counters and now - report.time >= STATUS_PERIOD:
            return report
        return None
