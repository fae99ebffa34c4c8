"""Disturbances of a cutting wrench sample: recorded forces, scale factor, seeded multiplicative noise.

Seed 000 §6.1 models the uncertainty of the cutting forces by the choice of the coefficient case
(``Coefficients.case``); §6.3 adds "noise increasing the external load (cutting force) within 50 %".
``Disturbance.apply`` is the pipeline a plant runs on each wrench sample [Fx, Fy, Fz, Mx, My, Mz] (frame E,
workpiece on tool), in this order:

1. recorded forces (optional): ``replace`` the model wrench by, or ``add`` to it, a force time series read
   from CSV and interpolated linearly in time (zero outside the recorded time span);
2. multiply by ``scale``;
3. multiply by the noise factor 1 + noise_fraction * U(0, 1), one scalar for the whole wrench, drawn once per
   ``noise_period`` (default 1 ms) and held over it: U comes from a numpy Generator seeded with (seed, period
   index), so the same time always gives the same factor, whatever the order or number of calls (reproducible
   runs, restartable integrators), and the disturbance is the same signal at every control rate (at 1 kHz the
   period index is the control step).
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

_COLUMNS = ("t", "Fx", "Fy", "Fz", "Mz")
_TIME_UNITS = {"s": 1.0, "ms": 1e-3}
_FORCE_UNITS = {"N": 1.0, "kN": 1e3}
_MOMENT_UNITS = {
    "N*m": 1.0,
    "N.m": 1.0,
    "N·m": 1.0,
    "Nm": 1.0,
    "kN*m": 1e3,
    "kN.m": 1e3,
    "kN·m": 1e3,
    "N*mm": 1e-3,
    "N.mm": 1e-3,
    "N·mm": 1e-3,
    "Nmm": 1e-3,
}
_UNITS = {"t": _TIME_UNITS, "Fx": _FORCE_UNITS, "Fy": _FORCE_UNITS, "Fz": _FORCE_UNITS, "Mz": _MOMENT_UNITS}
_HEADER_CELL = re.compile(r"^\s*(\w+)\s*[\[(]\s*([^\])]+?)\s*[\])]\s*$")  # "Fx [N]" or "Fx (N)"
_MODES = ("replace", "add")


def noise_factor(seed: int, period_index: int, noise_fraction: float) -> float:
    """Load factor 1 + noise_fraction U(0,1) of noise period ``period_index`` (seed 000 §6.3: fraction 0.5)."""
    if isinstance(period_index, bool) or not isinstance(period_index, (int, np.integer)) or period_index < 0:
        raise ValueError(f"noise_factor: period_index must be an integer >= 0, got {period_index!r}")
    if noise_fraction == 0.0:
        return 1.0
    return 1.0 + noise_fraction * float(np.random.default_rng((seed, int(period_index))).random())


@dataclass(frozen=True, eq=False)
class RecordedWrench:
    """Recorded Fx, Fy, Fz, Mz time series (SI, frame E) with linear interpolation in time."""

    source: str  # file the series was read from (for messages)
    time: np.ndarray  # (T,) strictly increasing (s)
    forces: np.ndarray  # (T, 4) Fx, Fy, Fz (N), Mz (N m)

    @classmethod
    def from_csv(cls, path: str | Path) -> RecordedWrench:
        """Read a CSV with header cells 't [s]', 'Fx [N]', 'Fy [N]', 'Fz [N]', 'Mz [N*m]' (any order; '#' comments)."""
        path = Path(path)
        try:
            text = path.read_text()
        except OSError as exc:
            raise ValueError(f"{path}: cannot read force recording ({exc.strerror})") from exc
        rows = [
            (n, row)
            for n, row in enumerate(csv.reader(text.splitlines()), start=1)
            if row and not row[0].lstrip().startswith("#") and any(cell.strip() for cell in row)
        ]
        if not rows:
            raise ValueError(f"{path}: empty force recording (expected header {', '.join(_COLUMNS)} with units)")
        header_line, header = rows[0]
        order, factors = _parse_header(path, header_line, header)
        values = np.empty((len(rows) - 1, len(_COLUMNS)))
        for i, (line, row) in enumerate(rows[1:]):
            if len(row) != len(header):
                raise ValueError(f"{path}:{line}: expected {len(header)} values, got {len(row)}")
            for j, cell in enumerate(row):
                try:
                    values[i, order[j]] = float(cell) * factors[j]
                except ValueError:
                    raise ValueError(
                        f"{path}:{line}: column '{header[j].strip()}' value {cell!r} is not a number"
                    ) from None
                if not math.isfinite(values[i, order[j]]):
                    raise ValueError(f"{path}:{line}: column '{header[j].strip()}' value {cell!r} is not finite")
        if values.shape[0] < 2:
            raise ValueError(f"{path}: need at least 2 data rows to interpolate, got {values.shape[0]}")
        steps = np.diff(values[:, 0])
        if np.any(steps <= 0.0):
            bad = int(np.argmax(steps <= 0.0)) + 2  # index into the data rows of the offending row
            raise ValueError(f"{path}:{rows[bad][0]}: time must increase strictly (t = {values[bad - 1, 0]!r} s)")
        return cls(source=str(path), time=values[:, 0].copy(), forces=values[:, 1:].copy())

    def at(self, time: float) -> np.ndarray:
        """[Fx, Fy, Fz, 0, 0, Mz] at ``time`` (s), linear between samples, zero outside the recorded span."""
        return self.at_many(np.array([time], float))[0]

    def at_many(self, times: np.ndarray) -> np.ndarray:
        """(N, 6) ``at`` each of N times."""
        times = np.asarray(times, float)
        wrenches = np.zeros((times.size, 6))
        inside = np.flatnonzero((self.time[0] <= times) & (times <= self.time[-1]))
        at = times[inside]
        i = np.minimum(np.searchsorted(self.time, at, side="right") - 1, self.time.size - 2)
        w = ((at - self.time[i]) / (self.time[i + 1] - self.time[i]))[:, np.newaxis]
        wrenches[inside[:, np.newaxis], [0, 1, 2, 5]] = (1.0 - w) * self.forces[i] + w * self.forces[i + 1]
        return wrenches


def _parse_header(path: Path, line: int, header: list[str]) -> tuple[list[int], list[float]]:
    """Column index into (t, Fx, Fy, Fz, Mz) and SI factor of each header cell."""
    order, factors = [], []
    for cell in header:
        match = _HEADER_CELL.match(cell)
        if match is None:
            raise ValueError(f"{path}:{line}: header cell {cell.strip()!r} must look like 'Fx [N]' (name and unit)")
        name, unit = match.groups()
        if name not in _UNITS:
            raise ValueError(f"{path}:{line}: unknown column {name!r}; expected {', '.join(_COLUMNS)}")
        if unit not in _UNITS[name]:
            raise ValueError(f"{path}:{line}: column {name!r} unit {unit!r} is not one of {sorted(_UNITS[name])}")
        if _COLUMNS.index(name) in order:
            raise ValueError(f"{path}:{line}: column {name!r} appears twice")
        order.append(_COLUMNS.index(name))
        factors.append(_UNITS[name][unit])
    missing = [c for c in _COLUMNS if _COLUMNS.index(c) not in order]
    if missing:
        raise ValueError(f"{path}:{line}: missing column(s) {', '.join(missing)}")
    return order, factors


@dataclass(frozen=True)
class Disturbance:
    """Pipeline recorded forces -> scale -> seeded noise applied to a wrench sample (seed 000 §6.1, §6.3)."""

    scale: float = 1.0
    noise_fraction: float = 0.0  # 0.5 reproduces seed 000 §6.3 ("within 50 %")
    seed: int = 0
    recorded: RecordedWrench | None = None
    recorded_mode: str = "replace"  # "replace" the model wrench by the recording, or "add" it
    noise_period: float = 1e-3  # s: the noise factor is held over each period (whole nanoseconds)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.scale) and self.scale >= 0.0):
            raise ValueError(f"Disturbance: scale must be finite and >= 0, got {self.scale!r}")
        if not (math.isfinite(self.noise_fraction) and self.noise_fraction >= 0.0):
            raise ValueError(f"Disturbance: noise_fraction must be finite and >= 0, got {self.noise_fraction!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"Disturbance: seed must be an integer >= 0, got {self.seed!r}")
        if not (math.isfinite(self.noise_period) and self.noise_period > 0.0 and round(self.noise_period * 1e9) >= 1):
            raise ValueError(f"Disturbance: noise_period must be at least 1 ns, got {self.noise_period!r}")
        if self.recorded_mode not in _MODES:
            raise ValueError(f"Disturbance: recorded_mode must be one of {_MODES}, got {self.recorded_mode!r}")

    def noise_index(self, time: float) -> int:
        """Index of the noise period that holds ``time`` (s >= 0), exact in whole nanoseconds."""
        return int(self.noise_indices(np.array([time], float))[0])

    def noise_indices(self, times: np.ndarray) -> np.ndarray:
        """``noise_index`` of each of N times."""
        times = np.asarray(times, float)
        bad = np.flatnonzero(~(np.isfinite(times) & (times >= 0.0)))
        if bad.size:
            raise ValueError(f"Disturbance: time must be finite and >= 0, got {float(times[bad[0]])!r}")
        return np.round(times * 1e9).astype(np.int64) // int(round(self.noise_period * 1e9))

    def apply(self, wrench: np.ndarray, time: float) -> np.ndarray:
        """Disturbed copy of the 6-vector ``wrench`` at ``time`` (s)."""
        wrench = np.asarray(wrench, dtype=float)
        if wrench.shape != (6,):
            raise ValueError(f"Disturbance.apply: wrench must have shape (6,), got {wrench.shape}")
        return self.apply_many(wrench[np.newaxis], np.array([time], float))[0]

    def apply_many(self, wrenches: np.ndarray, times: np.ndarray) -> np.ndarray:
        """Disturbed copies of N wrenches (N, 6) at their N times: recorded forces, scale, then the noise factor."""
        times = np.asarray(times, float).reshape(-1)
        if self.recorded is not None:
            recorded = self.recorded.at_many(times)
            wrenches = recorded if self.recorded_mode == "replace" else wrenches + recorded
        indices = self.noise_indices(times)
        if self.noise_fraction == 0.0:
            factors = np.ones(times.size)
        else:
            periods, where = np.unique(indices, return_inverse=True)
            factors = np.array([noise_factor(self.seed, int(k), self.noise_fraction) for k in periods])[where]
        return wrenches * (self.scale * factors)[:, np.newaxis]
