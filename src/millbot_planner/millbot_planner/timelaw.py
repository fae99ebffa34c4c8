"""Time law of the tool along its path: jerk-limited feed motion sampled at the control rate (seed 002 §III-b, Eqs.
22-23).

Pipeline: ToolPath → runs of C² geometry P(s), R(s) (``path_geometry``) → per-interval speed limits →
rest-to-rest S-curve s(t) per run (``profile``) → samples. Between runs the tool stands still: it dwells
(G4) and, if the frame changes at the stop (a corner taken with an exact stop), it turns in place with
its own S-curve in angle. All outputs are in the jig frame d, SI.

Feed (seed 000 Table 4, seed 004 Table 5): v_f = n·Z·S_z (``CuttingData.feed_speed``): seed 004 gives
n = 4000 rpm, Z = 2, S_z = 0.1 mm → 13.33 mm/s (default); seed 000 gives v_c = 31.3 m/min, D = 20 mm →
n = 498 rpm, Z = 4 → 3.32 mm/s (= its v_r = 3.3 mm/s). A programmed feed (G-code F) replaces it; rapid
moves use ``MotionLimits.rapid_speed``.

Limits (all bounds hold by construction, see ``profile``): with a_t = s̈, v = ṡ, κ = |P''|,
  |p̈|² = a_t² + (κv²)²                          ≤ a_max²   (a_t ≤ A_t, κv² ≤ A_n, A_t² + A_n² = a_max²)
  |p⃛|  ≤ |s⃛| + 3κv|a_t| + |P'''|v³           ≤ j_max    (|s⃛| ≤ J_t, the rest by a speed limit)
  |ω|  = |ω_s| v                                 ≤ ω_max
  |ω̇|  ≤ |ω_s'| v² + |ω_s| |a_t|                ≤ α_max    (half each: speed limit and a per-interval A_i)
where ω_s = vee(R'Rᵀ), ω_s' = vee(R''Rᵀ) are the frame's rates per unit arc length.
Derivatives are analytic through s(t): ṗ = P'ṡ, p̈ = P''ṡ² + P's̈, ω = ω_s ṡ, ω̇ = ω_s' ṡ² + ω_s s̈.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from .frames import axis_angle_rotation, matrices, norm, rotation_log, vee
from .path_geometry import CurveSample, GeometrySettings, RunGeometry, _Piece, build_runs
from .profile import JerkProfile, build_profile
from .toolpath import SegmentKind, ToolPath, ToolPathError

_LEVEL_RATIO = 0.95  # speed limits below the feed are rounded down to feed·0.95^k (fewer transitions)
_LIMIT_MARGIN = 1.05  # geometric rates are inflated by this between limit samples
SAMPLE_CHUNK = 8192  # samples evaluated at once (bounds the temporaries of the geometry)


@dataclass(frozen=True)
class CuttingData:
    """Spindle speed n [rpm], number of teeth Z, feed per tooth S_z [m]; defaults: seed 004 Table 5 (the seeds'
    examples are millbot_cutting.PRESETS)."""

    spindle_speed_rpm: float = 4000.0
    teeth: int = 2
    feed_per_tooth: float = 0.1e-3

    def __post_init__(self) -> None:
        if not (self.spindle_speed_rpm > 0 and self.teeth >= 1 and self.feed_per_tooth > 0):
            raise ValueError(
                f"cutting data must be positive: n = {self.spindle_speed_rpm} rpm, Z = {self.teeth}, "
                f"S_z = {self.feed_per_tooth} m"
            )

    @property
    def feed_speed(self) -> float:
        """v_f = n·Z·S_z / 60 [m/s]."""
        return self.spindle_speed_rpm * self.teeth * self.feed_per_tooth / 60.0


@dataclass(frozen=True)
class MotionLimits:
    """Bounds of the tool motion in the jig frame (SI) and their split between speed changes and path curvature."""

    max_acceleration: float = 1.0
    max_jerk: float = 10.0
    max_angular_velocity: float = 2.0
    max_angular_acceleration: float = 10.0
    max_angular_jerk: float = 100.0
    rapid_speed: float = 0.05
    tangential_share: float = 0.6
    tangential_jerk_share: float = 0.5

    def __post_init__(self) -> None:
        for name in (
            "max_acceleration",
            "max_jerk",
            "max_angular_velocity",
            "max_angular_acceleration",
            "max_angular_jerk",
            "rapid_speed",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"limits.{name} must be > 0 and finite, got {value}")
        for name in ("tangential_share", "tangential_jerk_share"):
            if not 0 < getattr(self, name) < 1:
                raise ValueError(f"limits.{name} must be in (0, 1), got {getattr(self, name)}")

    @property
    def tangential_acceleration(self) -> float:
        """A_t [m/s²]."""
        return self.tangential_share * self.max_acceleration

    @property
    def normal_acceleration(self) -> float:
        """A_n = √(a_max² − A_t²) [m/s²]."""
        return math.sqrt(1.0 - self.tangential_share**2) * self.max_acceleration

    @property
    def tangential_jerk(self) -> float:
        """J_t [m/s³]."""
        return self.tangential_jerk_share * self.max_jerk


MAX_SAMPLES = 10_000_000  # waypoints of one plan at most (2.8 h at 1 kHz): millbot plan holds a plan whole
SAMPLE_BYTES = (
    1024  # memory of planning one waypoint whole, about (bench_planner: 448 MB peak for the 447,711-waypoint pocket)
)


@dataclass(frozen=True)
class TimeLawConfig:
    """Cutting data (default feed and spindle), motion limits, corner blending, control rate [Hz]."""

    cutting: CuttingData = CuttingData()
    limits: MotionLimits = field(default_factory=MotionLimits)
    geometry: GeometrySettings = field(default_factory=GeometrySettings)
    control_rate: float = 1000.0
    limit_step: float = 0.5e-3
    limit_chunk: float = 5e-3
    max_samples: int = MAX_SAMPLES

    def __post_init__(self) -> None:
        if self.max_samples < 2:
            raise ValueError(f"time_law.max_samples must be >= 2, got {self.max_samples}")
        for name in ("control_rate", "limit_step", "limit_chunk"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"time_law.{name} must be > 0, got {getattr(self, name)}")


def describe_sample(plan: Plan, k: int) -> str:
    """Sample k of a plan (or of a part of it) for error messages: index in the whole plan, time and position in mm
    in the jig frame."""
    position = np.round(plan.position[k] * 1e3, 3).tolist()
    return f"path sample {plan.first + k} (t = {plan.t[k]:.4f} s, position {position} mm in the jig frame)"


@dataclass(frozen=True)
class Plan:
    """Planned tool motion sampled at t_k = k/rate in the jig frame, SI (seed 002 Eqs. 11-13, 22-23)."""

    t: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    acceleration: np.ndarray
    angular_acceleration: np.ndarray
    arc_length: np.ndarray
    feed_speed: np.ndarray
    programmed_feed: np.ndarray
    spindle_angle: np.ndarray
    spindle_speed_rpm: np.ndarray
    cutting: np.ndarray
    feed_heading: np.ndarray  # ψ(t): angle about z_E from x_E to the feed direction (``spin``); 0 on the tangent
    metadata: dict
    first: int = 0  # the index of sample 0 in the whole plan (a part of it: TimeLaw.sample)

    def spindle_law(self) -> list[list[float]]:
        """PlanLaws.spindle of this plan."""
        return PlanLaws.of(self).spindle

    def feed_law(self) -> list[list[float]]:
        """PlanLaws.feed of this plan."""
        return PlanLaws.of(self).feed

    def cutting_intervals(self) -> list[tuple[float, float]]:
        """PlanLaws.intervals of this plan."""
        return PlanLaws.of(self).intervals


@dataclass
class PlanLaws:
    """The piecewise laws /millbot/plan_info carries, gathered from a plan's parts in order (``add``; a part after the
    first starts with the sample the one before ends with, as TimeLaw.sample's chunks do), then ``finish``:

    - ``spindle``: [[t_k, θ_k, n_k], …] at the first sample and wherever the spindle speed n [rpm] changes; between
      two entries θ(t) = θ_k + 2π n_k (t − t_k)/60 (seed 000 Eq. 24), exact at every sample time;
    - ``feed``: [[t_k, v_f,k], …] the programmed feed v_f [m/s] (the cutting data's or a G-code F word) from the
      first cutting sample and wherever it changes while cutting, held in between (S_z = v_f/(nZ), seed 000 Eq. 26);
    - ``intervals``: [(t_start, t_end)) of the maximal sample runs that cut; t_end is the first sample that does not
      cut (one period after the last one at the end of the plan), so [t_start, t_end) holds every cutting sample.
    """

    spindle: list[list[float]] = field(default_factory=list)
    feed: list[list[float]] = field(default_factory=list)
    intervals: list[tuple[float, float]] = field(default_factory=list)
    _last: tuple[float, float, bool] | None = None  # (t, n, cutting) of the last sample added
    _feed: float | None = None  # v_f of the last cutting sample added
    _cut_from: float | None = None  # start of the cutting run still open
    _period: float = 0.0

    @classmethod
    def of(cls, plan: Plan) -> PlanLaws:
        """The laws of a whole plan."""
        laws = cls()
        laws.add(plan)
        laws.finish()
        return laws

    def add(self, plan: Plan) -> None:
        """Take the next part of the plan."""
        new = 0 if self._last is None else 1  # the rows this part adds
        t, rpm, angle, cutting = plan.t, plan.spindle_speed_rpm, plan.spindle_angle, plan.cutting
        if self._last is None and len(t) > 1:
            self._period = float(t[1] - t[0])
        changes = np.flatnonzero(np.diff(rpm)) + 1
        for k in ([0] if new == 0 else []) + changes.tolist():
            self.spindle.append([float(t[k]), float(angle[k]), float(rpm[k])])
        cut = np.flatnonzero(cutting[new:]) + new
        if cut.size:
            feeds = plan.programmed_feed[cut]
            before = np.r_[np.nan if self._feed is None else self._feed, feeds[:-1]]
            self.feed += [[float(t[k]), float(plan.programmed_feed[k])] for k in cut[feeds != before].tolist()]
            self._feed = float(feeds[-1])
        flags = np.r_[self._last is not None and self._last[2], cutting[new:]].astype(np.int8)
        for edge in np.flatnonzero(np.diff(flags)).tolist():
            k = edge + new  # the row of the first sample after the edge
            if flags[edge + 1]:
                self._cut_from = float(t[k])
            else:
                self.intervals.append((self._cut_from, float(t[k])))
                self._cut_from = None
        self._last = (float(t[-1]), float(rpm[-1]), bool(cutting[-1]))

    def finish(self) -> None:
        """Close the cutting run still open at the plan's end, one period after its last sample."""
        if self._cut_from is not None:
            self.intervals.append((self._cut_from, self._last[0] + self._period))
            self._cut_from = None


@dataclass(frozen=True)
class _Block:
    """A timeline block: a motion run, or the tool at rest (dwell, turn in place)."""

    t0: float
    duration: float
    spindle_rpm: float
    run: RunGeometry | None = None
    profile: JerkProfile | None = None
    s_offset: float = 0.0
    rest_position: np.ndarray | None = None
    rest_rotation: np.ndarray | None = None
    turn_axis: np.ndarray | None = None


def _segment_values(path: ToolPath, config: TimeLawConfig) -> tuple[np.ndarray, np.ndarray]:
    """Resolved feed [m/s] (rapid speed on G0) and spindle [rpm] of every ToolPath segment."""
    feed = np.where(np.isnan(path.segment_feed), config.cutting.feed_speed, path.segment_feed)
    feed = np.where(path.segment_kind == SegmentKind.RAPID, config.limits.rapid_speed, feed)
    spindle = np.where(np.isnan(path.segment_spindle_rpm), config.cutting.spindle_speed_rpm, path.segment_spindle_rpm)
    return feed, spindle


def _jerk_speed(kappa: np.ndarray, third: np.ndarray, accel: np.ndarray | float, budget: float) -> np.ndarray:
    """Largest v with 3κ·A·v + |P‴|·v³ ≤ budget (Newton from above on the convex increasing cubic)."""
    p, q = 3.0 * kappa * accel, third
    with np.errstate(divide="ignore"):
        v = np.minimum(np.where(p > 0, budget / p, np.inf), np.where(q > 0, np.cbrt(budget / q), np.inf))
    finite = np.isfinite(v)
    x, p, q = v[finite], p[finite], q[finite]
    for _ in range(40):
        x = x - (p * x + q * x**3 - budget) / (p + 3.0 * q * x * x)
    v[finite] = x * (1.0 - 1e-9)
    return v


def _level(v: float, v_feed: float) -> float:
    """A speed limit below the feed rounded down to v_feed·0.95^k (fewer speed transitions)."""
    return v_feed * _LEVEL_RATIO ** math.ceil(math.log(v / v_feed) / math.log(_LEVEL_RATIO) - 1e-12)


def _frame_rates(sample: CurveSample) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(R (K, 3, 3), ω_s = vee(R'Rᵀ), ω_s' = vee(R''Rᵀ) (K, 3)): the frame and its rates per unit arc length
    (module docstring)."""
    rotation = matrices(sample.R)
    transpose = np.swapaxes(rotation, 1, 2)
    return rotation, vee(matrices(sample.R1) @ transpose), vee(matrices(sample.R2) @ transpose)


def _chunk_limits(piece: _Piece, v_feed: float, config: TimeLawConfig) -> tuple[int, np.ndarray, np.ndarray]:
    """(number of chunks, speed limit, tangential acceleration limit of each chunk) of one piece (module docstring)."""
    limits = config.limits
    alpha_half = 0.5 * limits.max_angular_acceleration
    chunks = max(1, math.ceil(piece.length / config.limit_chunk))
    per_chunk = max(8, math.ceil(piece.length / chunks / config.limit_step))
    sample = piece.evaluate(np.linspace(0.0, piece.length, chunks * per_chunk + 1))
    _, omega_s, omega_s1 = _frame_rates(sample)
    windows = per_chunk * np.arange(chunks)[:, None] + np.arange(per_chunk + 1)  # chunk c: samples c·m … (c+1)·m
    kappa = _LIMIT_MARGIN * norm(sample.P2)[windows]
    third = _LIMIT_MARGIN * norm(sample.P3)[windows]
    rate = np.maximum((_LIMIT_MARGIN * np.linalg.norm(omega_s, axis=1))[windows].max(axis=1), 1e-300)
    rate1 = np.maximum((_LIMIT_MARGIN * np.linalg.norm(omega_s1, axis=1))[windows].max(axis=1), 1e-300)
    accel = np.minimum(limits.tangential_acceleration, alpha_half / rate)
    jerk_budget = limits.max_jerk - limits.tangential_jerk
    speed = np.minimum.reduce(
        [
            np.full(chunks, v_feed),
            np.sqrt(limits.normal_acceleration / np.maximum(kappa, 1e-300)).min(axis=1),
            limits.max_angular_velocity / rate,
            np.sqrt(alpha_half / rate1),
            _jerk_speed(kappa, third, accel[:, None], jerk_budget).min(axis=1),
        ]
    )
    return chunks, speed, accel


def _intervals(run: RunGeometry, feed: np.ndarray, config: TimeLawConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lengths, speed limits, tangential acceleration limits) of the run's limit intervals: the chunks of its pieces,
    equal neighbours merged."""
    lengths, speeds, accels = [], [], []
    for piece, info in zip(run.pieces, run.info):
        v_feed = min(feed[info.segment_before], feed[info.segment_after])
        chunks, chunk_speeds, chunk_accels = _chunk_limits(piece, v_feed, config)
        for v, accel in zip(chunk_speeds.tolist(), chunk_accels.tolist()):
            v = _level(v, v_feed) if v < v_feed else v
            if speeds and speeds[-1] == v and accels[-1] == accel:
                lengths[-1] += piece.length / chunks
            else:
                lengths.append(piece.length / chunks)
                speeds.append(v)
                accels.append(accel)
    return np.array(lengths), np.array(speeds), np.array(accels)


def _frame_at(run: RunGeometry, at_end: bool) -> tuple[np.ndarray, np.ndarray]:
    sample = run.evaluate(np.array([run.length if at_end else 0.0]))
    return sample.P[:, 0], matrices(sample.R)[0]


def _timeline(path: ToolPath, config: TimeLawConfig) -> tuple[list[_Block], list[RunGeometry]]:
    """Motion runs and rest blocks (dwell, turn in place) in time order."""
    feed, spindle = _segment_values(path, config)
    limits = config.limits
    runs = build_runs(path, config.geometry)
    blocks: list[_Block] = []
    t, s_offset = 0.0, 0.0
    position, rotation = _frame_at(runs[0], False)
    if path.dwell[0] > 0:
        blocks.append(
            _Block(t, float(path.dwell[0]), float(spindle[0]), rest_position=position, rest_rotation=rotation)
        )
        t += float(path.dwell[0])
    for index, run in enumerate(runs):
        run_spindle = float(spindle[run.first_point])
        start_position, start_rotation = _frame_at(run, False)
        axis, angle = rotation_log(rotation.T @ start_rotation)
        if angle > 1e-9:  # turn in place to the frame the run starts with
            turn = build_profile(
                np.array([angle]),
                np.array([limits.max_angular_velocity]),
                np.array([limits.max_angular_acceleration]),
                limits.max_angular_jerk,
            )
            blocks.append(
                _Block(
                    t,
                    turn.duration,
                    run_spindle,
                    profile=turn,
                    s_offset=s_offset,
                    rest_position=start_position,
                    rest_rotation=rotation,
                    turn_axis=axis,
                )
            )
            t += turn.duration
        lengths, speeds, accels = _intervals(run, feed, config)
        profile = build_profile(lengths, speeds, accels, limits.tangential_jerk)
        blocks.append(_Block(t, profile.duration, run_spindle, run=run, profile=profile, s_offset=s_offset))
        t += profile.duration
        s_offset += run.length
        position, rotation = _frame_at(run, True)
        dwell = float(path.dwell[run.last_point])
        if dwell > 0:
            next_spindle = float(spindle[runs[index + 1].first_point]) if index + 1 < len(runs) else run_spindle
            blocks.append(
                _Block(t, dwell, next_spindle, s_offset=s_offset, rest_position=position, rest_rotation=rotation)
            )
            t += dwell
    return blocks, runs


def _sample_rest(block: _Block, local: np.ndarray, out: dict[str, np.ndarray], window: slice) -> None:
    """Samples of a rest block: the tool stands (dwell) or turns in place, R = R_a exp(θ k×): ω = R_a k θ̇,
    ω̇ = R_a k θ̈."""
    out["position"][window] = block.rest_position
    out["arc_length"][window] = block.s_offset
    if block.turn_axis is None:
        out["rotation"][window] = block.rest_rotation
        return
    angle, rate, accel = block.profile.evaluate(local)
    out["rotation"][window] = block.rest_rotation @ axis_angle_rotation(block.turn_axis, angle)
    world_axis = block.rest_rotation @ block.turn_axis
    out["angular_velocity"][window] = rate[:, None] * world_axis
    out["angular_acceleration"][window] = accel[:, None] * world_axis


def _sample_motion(
    block: _Block, local: np.ndarray, out: dict[str, np.ndarray], window: slice, path: ToolPath, feed: np.ndarray
) -> None:
    """Samples of a motion run through s(t): ṗ = P'ṡ, p̈ = P''ṡ² + P's̈, ω = ω_s ṡ, ω̇ = ω_s' ṡ² + ω_s s̈
    (module docstring)."""
    s, sd, sdd = block.profile.evaluate(local)
    curve = block.run.evaluate(s)
    rotation, omega_s, omega_s1 = _frame_rates(curve)
    out["position"][window] = curve.P.T
    out["rotation"][window] = rotation
    out["velocity"][window] = (curve.P1 * sd).T
    out["acceleration"][window] = (curve.P2 * sd**2 + curve.P1 * sdd).T
    out["angular_velocity"][window] = omega_s * sd[:, None]
    out["angular_acceleration"][window] = omega_s1 * (sd**2)[:, None] + omega_s * sdd[:, None]
    out["arc_length"][window] = block.s_offset + s
    out["feed_speed"][window] = sd
    segment = block.run.segment_at(s)
    out["programmed_feed"][window] = feed[segment]
    out["cutting"][window] = path.segment_kind[segment] == SegmentKind.CUT


_VECTORS = ("position", "velocity", "angular_velocity", "acceleration", "angular_acceleration")
_SCALARS = ("arc_length", "feed_speed", "programmed_feed", "spindle_angle", "spindle_speed_rpm", "feed_heading")


@dataclass(frozen=True)
class TimeLaw:
    """The jerk-limited motion along a path (its timeline blocks) and its samples t_k = k/rate, k < ``count``
    (module docstring); ``sample`` evaluates any range of them, so a plan can be made a part at a time."""

    path: ToolPath
    config: TimeLawConfig
    blocks: tuple[_Block, ...]
    runs: tuple[RunGeometry, ...]
    feed: np.ndarray
    count: int
    phases: np.ndarray  # spindle angle at each block's start
    bounds: np.ndarray  # block i owns the samples bounds[i]..bounds[i+1] − 1

    @classmethod
    def of(cls, path: ToolPath, config: TimeLawConfig = TimeLawConfig(), until: float = 0.0) -> TimeLaw:
        """The motion along ``path``, sampled at ``config.control_rate``: all of it or only the samples t_k ≤
        ``until`` (> 0; the motion is still planned over the whole path); refuses more than config.max_samples."""
        blocks, runs = _timeline(path, config)
        feed, _ = _segment_values(path, config)
        duration = blocks[-1].t0 + blocks[-1].duration
        dt = 1.0 / config.control_rate
        count = int(math.ceil(duration / dt - 1e-9)) + 1
        if 0 < until < (count - 1) * dt:
            count = _first_sample_after(until + 1e-9, dt, count, inclusive=True)
        if count > config.max_samples:
            raise ToolPathError(
                f"{path.source}: the plan has {count:,} waypoints ({(count - 1) * dt:.0f} s of motion at "
                f"{config.control_rate:g} Hz), more than max_waypoints = {config.max_samples:,} (about "
                f"{SAMPLE_BYTES * count / 2**30:.0f} GiB to plan whole): plan its first seconds (duration), at a "
                "lower plan_rate, or raise max_waypoints"
            )
        # block i owns the samples from the first one at or after the end of block i − 1 (the last block: the rest)
        starts = [_first_sample_after(b.t0 + b.duration, dt, count, inclusive=False) for b in blocks[:-1]]
        bounds = np.array([0, *starts, count], np.int64)
        phases, phase = np.zeros(len(blocks)), 0.0
        for index, block in enumerate(blocks):
            phases[index] = phase
            phase += 2.0 * math.pi * block.spindle_rpm / 60.0 * block.duration
        return cls(path, config, tuple(blocks), tuple(runs), feed, count, phases, bounds)

    @property
    def metadata(self) -> dict:
        """Plan.metadata: source, duration and length of the motion, runs, rate, cutting data, limits, geometry."""
        config = self.config
        return {
            "source": self.path.source,
            "duration": self.blocks[-1].t0 + self.blocks[-1].duration,
            "length": float(sum(r.length for r in self.runs)),
            "runs": len(self.runs),
            "control_rate": config.control_rate,
            "feed_speed": config.cutting.feed_speed,
            "spindle_speed_rpm": config.cutting.spindle_speed_rpm,
            "limits": asdict(config.limits),
            "geometry": asdict(config.geometry),
        }

    def sample(self, first: int = 0, stop: int | None = None) -> Plan:
        """Samples first..stop − 1 (default: all) as a Plan (its ``first`` = ``first``); each block is evaluated
        SAMPLE_CHUNK samples at a time counted from its start, whatever the range, so a sample has the same value in
        every range that holds it."""
        stop = self.count if stop is None else stop
        if not 0 <= first < stop <= self.count:
            raise ValueError(f"TimeLaw.sample({first}, {stop}): the samples are 0..{self.count - 1}")
        t = np.arange(first, stop) * (1.0 / self.config.control_rate)
        count = stop - first
        out = {name: np.zeros((count, 3)) for name in _VECTORS}
        out["rotation"] = np.zeros((count, 3, 3))
        out.update({name: np.zeros(count) for name in _SCALARS})
        out["cutting"] = np.zeros(count, bool)
        for index, block in enumerate(self.blocks):
            begin, end = int(self.bounds[index]), int(self.bounds[index + 1])
            if end <= first or begin >= stop:
                continue
            for start in range(begin, end, SAMPLE_CHUNK):
                a, b = max(start, first), min(start + SAMPLE_CHUNK, end, stop)
                if a >= b:
                    continue
                window = slice(a - first, b - first)
                local = t[window] - block.t0
                out["spindle_speed_rpm"][window] = block.spindle_rpm
                out["spindle_angle"][window] = self.phases[index] + 2.0 * math.pi * block.spindle_rpm / 60.0 * local
                if block.run is None:
                    _sample_rest(block, local, out, window)
                else:
                    _sample_motion(block, local, out, window, self.path, self.feed)
        for value in (t, *out.values()):
            value.setflags(write=False)
        return Plan(metadata=self.metadata, t=t, first=first, **out)


def _first_sample_after(time: float, dt: float, count: int, inclusive: bool) -> int:
    """The index of the first sample t_k = k·dt (k < count, else count) with t_k > ``time`` (``inclusive``) or t_k ≥
    ``time``: the searchsorted of ``time`` in the samples (side right or left), computed without them."""
    k = min(max(int(math.floor(time / dt)) - 1, 0), count)
    while k < count and (k * dt <= time if inclusive else k * dt < time):
        k += 1
    return k


def plan_time_law(path: ToolPath, config: TimeLawConfig = TimeLawConfig(), until: float = 0.0) -> Plan:
    """Sample the jerk-limited motion along ``path`` at ``config.control_rate`` (module docstring), all of it or only
    the samples t_k ≤ ``until`` (> 0; the motion is still planned over the whole path)."""
    return TimeLaw.of(path, config, until).sample()
