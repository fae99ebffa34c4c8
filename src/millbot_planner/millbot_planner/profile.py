"""Jerk-limited S-curve speed profile along the arc length s (the kinematic trajectory of seed 002 §III-b).

The path of a run is cut into intervals i of length L_i, each with a speed limit V_i and a tangential
acceleration limit A_i; the jerk limit J is common. The profile cruises at a plateau speed u_i ≤ V_i in
every interval and changes speed only by complete S-curves (jerk ±J, acceleration 0 at both ends, peak
acceleration ≤ A): an increase u_{i−1} → u_i is done at the start of interval i, a decrease u_i → u_{i+1}
at its end, with A_i of interval i, so the speed never exceeds the limit of the interval it is in. The
run starts and ends at rest. The plateaus are the largest that fit (iterative lowering until every
interval holds its transitions); acceleration is continuous and jerk piecewise constant (bounded).

A velocity change Δv with zero end accelerations takes T = Δv/A + A/J if Δv ≥ A²/J (trapezoidal
acceleration) else T = 2√(Δv/J) (triangular); by symmetry it covers D = (v0 + v1)·T/2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def transition_time(dv: np.ndarray, accel: np.ndarray, jerk: float) -> np.ndarray:
    """Duration of a zero-end-acceleration S-curve changing the speed by |dv| (module docstring)."""
    dv = np.abs(dv)
    full = dv >= accel * accel / jerk
    return np.where(full, dv / np.where(full, accel, 1.0) + accel / jerk, 2.0 * np.sqrt(dv / jerk))


def transition_distance(v0: np.ndarray, v1: np.ndarray, accel: np.ndarray, jerk: float) -> np.ndarray:
    """Distance D = (v0 + v1)/2 · T covered by that S-curve [m]."""
    return 0.5 * (v0 + v1) * transition_time(v1 - v0, accel, jerk)


def _need(u: np.ndarray, before: np.ndarray, after: np.ndarray, accel: np.ndarray, jerk: float) -> np.ndarray:
    """Length an interval needs for its own transitions (increase from ``before``, decrease to ``after``)."""
    up = np.where(before < u, transition_distance(np.minimum(before, u), u, accel, jerk), 0.0)
    down = np.where(after < u, transition_distance(u, np.minimum(after, u), accel, jerk), 0.0)
    return up + down


def plateau_speeds(
    lengths: np.ndarray, limits: np.ndarray, accel: np.ndarray, jerk: float, max_sweeps: int = 100000
) -> np.ndarray:
    """Largest plateau speeds u_i ≤ V_i whose S-curve transitions fit the intervals (run from and to rest)."""
    lengths, u = np.asarray(lengths, float), np.array(limits, float)
    accel = np.asarray(accel, float)
    for _ in range(max_sweeps):
        before, after = np.r_[0.0, u[:-1]], np.r_[u[1:], 0.0]
        bad = _need(u, before, after, accel, jerk) > lengths * (1.0 + 1e-12)
        if not bad.any():
            return u
        lo = np.minimum(before, after)[bad]
        hi = u[bad].copy()
        for _ in range(60):  # bisection: need(lo) = 0, need is increasing in u above lo
            mid = 0.5 * (lo + hi)
            ok = _need(mid, before[bad], after[bad], accel[bad], jerk) <= lengths[bad]
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        u[bad] = lo
    raise RuntimeError("plateau_speeds did not converge")  # pragma: no cover - monotone, always converges


@dataclass(frozen=True)
class JerkProfile:
    """Piecewise-constant-jerk motion s(t): phase start times, s, ṡ, s̈ at each start, jerk of each phase."""

    t0: np.ndarray
    s0: np.ndarray
    v0: np.ndarray
    a0: np.ndarray
    jerk: np.ndarray
    duration: float
    length: float

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(s, ṡ, s̈) at times t (clamped to [0, duration]); exact cubic in each phase."""
        t = np.clip(np.asarray(t, float), 0.0, self.duration)
        k = np.clip(np.searchsorted(self.t0, t, side="right") - 1, 0, len(self.t0) - 1)
        tau = t - self.t0[k]
        j, a, v = self.jerk[k], self.a0[k], self.v0[k]
        s = self.s0[k] + v * tau + a * tau**2 / 2 + j * tau**3 / 6
        return np.minimum(s, self.length), v + a * tau + j * tau**2 / 2, a + j * tau


def _transition_phases(v0: float, v1: float, accel: float, jerk: float) -> list[tuple[float, float]]:
    """(duration, jerk) phases of the S-curve from v0 to v1."""
    dv = abs(v1 - v0)
    if dv <= 0.0:
        return []
    sign = 1.0 if v1 > v0 else -1.0
    if dv >= accel * accel / jerk:
        ramp = accel / jerk
        return [(ramp, sign * jerk), (dv / accel - ramp, 0.0), (ramp, -sign * jerk)]
    ramp = float(np.sqrt(dv / jerk))
    return [(ramp, sign * jerk), (ramp, -sign * jerk)]


def build_profile(lengths: np.ndarray, limits: np.ndarray, accel: np.ndarray, jerk: float) -> JerkProfile:
    """Rest-to-rest S-curve profile over consecutive intervals (module docstring), as phases."""
    lengths = np.asarray(lengths, float)
    accel = np.asarray(accel, float)
    u = plateau_speeds(lengths, limits, accel, jerk)
    before, after = np.r_[0.0, u[:-1]], np.r_[u[1:], 0.0]
    phases: list[tuple[float, float]] = []  # (duration, jerk); cruise phases have jerk 0
    for i, length in enumerate(lengths):
        up = _transition_phases(before[i], u[i], accel[i], jerk) if before[i] < u[i] else []
        down = _transition_phases(u[i], after[i], accel[i], jerk) if after[i] < u[i] else []
        used = _need(u[i : i + 1], before[i : i + 1], after[i : i + 1], accel[i : i + 1], jerk)[0]
        cruise = max(length - used, 0.0)
        phases += up
        if cruise > 0.0:
            phases.append((cruise / u[i], 0.0))
        phases += down
    durations = np.array([p[0] for p in phases if p[0] > 0.0])
    jerks = np.array([p[1] for p in phases if p[0] > 0.0])
    t0 = np.r_[0.0, np.cumsum(durations)]
    a0, v0, s0 = np.zeros(len(t0)), np.zeros(len(t0)), np.zeros(len(t0))
    for k, (tau, j) in enumerate(zip(durations, jerks)):  # integrate the cubic phase by phase
        a0[k + 1] = a0[k] + j * tau
        v0[k + 1] = v0[k] + a0[k] * tau + j * tau**2 / 2
        s0[k + 1] = s0[k] + v0[k] * tau + a0[k] * tau**2 / 2 + j * tau**3 / 6
    total = float(lengths.sum())
    return JerkProfile(t0=t0[:-1], s0=s0[:-1], v0=v0[:-1], a0=a0[:-1], jerk=jerks, duration=float(t0[-1]), length=total)
