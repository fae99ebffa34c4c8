"""Sampling a stream at a lower rate of simulation time (/tf, /millbot/tool_error), the same way in every node."""

from __future__ import annotations

import numpy as np

from millbot_common.messages import NANOSECONDS

TF_RATE_DESCRIPTION = "/tf and /millbot/tool_error rate in Hz of simulated time (0: none)"


class RateSampler:
    """Says which stamps to publish at ``rate`` Hz: the first stamp at or after each multiple of the period 1/rate
    (so any control rate works; at 1 kHz and 50 Hz: every 20th step); ``rate`` 0 publishes nothing."""

    def __init__(self, rate: float) -> None:
        self.period_ns = round(NANOSECONDS / rate) if rate > 0 else 0
        self.last_period = -1
        self.count = 0  # stamps said due so far

    def due(self, stamp_ns: int) -> bool:
        """True for the first stamp in a new period (each stamp is asked about once, in increasing order)."""
        if not self.period_ns or stamp_ns // self.period_ns <= self.last_period:
            return False
        self.last_period, self.count = stamp_ns // self.period_ns, self.count + 1
        return True

    def due_many(self, stamps_ns: np.ndarray) -> np.ndarray:
        """``due`` of each stamp of an increasing sequence in turn, at once: a bool array."""
        stamps = np.asarray(stamps_ns, np.int64)
        if not self.period_ns or not stamps.size:
            return np.zeros(stamps.size, bool)
        periods = stamps // self.period_ns
        due = periods > np.maximum.accumulate(np.r_[self.last_period, periods[:-1]])
        self.last_period, self.count = max(self.last_period, int(periods.max())), self.count + int(due.sum())
        return due
