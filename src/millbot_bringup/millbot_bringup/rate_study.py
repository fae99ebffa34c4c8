"""Control-rate convergence (no rclpy): how a run's figures depend on the sampling rate of the digital controller.

Seed 000 simulated a continuous-time model; millbot samples every law with a zero-order hold (ZOH). A study runs
one scenario at the start rate and at doubling rates until the tool-path error RMS changes by less than
``relative`` between two successive rates, or by less than ``absolute`` (the seed's continuous-time setting is
then the last rate), or the cap is reached (then the study says so). At least ``min_rates`` rates are run so the
observed order of convergence p = log2(|f(r) − f(2r)| / |f(2r) − f(4r)|) can be stated.

Why a law needs a rate: near e = ė = 0 the fuzzy surface acts as a PD, u ≈ −k_e e − k_ė ė, with the slopes of
the exact Mamdani law on its axes. A joint of effective inertia m (diagonal of M) under that PD and a ZOH of
period T is the discrete loop x⁺ = (A − BK) x with A = [[1, T], [0, 1]], B = [T²/2m, T/m]; its characteristic
polynomial z² − (2 − α/2 − β) z + (1 − β + α/2), α = k_e T²/m, β = k_ė T/m, has both roots inside the unit
circle (Jury) iff β < 2 and α/2 < β, i.e. T < min(2m/k_ė, 2k_ė/k_e): the critical rate is
max(k_ė/2m, k_e/2k_ė). Past it the loop flips every step (a root through z = −1), the NB↔PB chatter.
The joints are coupled through M: the velocity part of all joints together, v⁺ = (I − T M⁻¹K_ė) v, flips when
T λ_max(M⁻¹K_ė) > 2, so the coupled flip limit is λ_max(M⁻¹K_ė)/2 ≥ max_i k_ė,i/2M_ii.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Generic, TypeVar

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from millbot_fuzzy_ctrl.fuzzy import FuzzyDomains, MamdaniController  # noqa: E402

from .compare_metrics import RunAnalysis  # noqa: E402

Result = TypeVar("Result")


@dataclass(frozen=True)
class ConvergenceRule:
    """When a doubling-rate study stops: a relative or an absolute change below its tolerance, or the cap."""

    start_rate: float = 1000.0
    cap_rate: float = 64000.0
    relative: float = 0.02
    absolute: float = 1e-6  # in the quantity's unit (tool-path error RMS: m, so 1 µm)
    min_rates: int = 3

    def __post_init__(self) -> None:
        if not (
            0 < self.start_rate <= self.cap_rate and self.relative > 0 and self.absolute >= 0 and self.min_rates >= 2
        ):
            raise ValueError(
                f"ConvergenceRule: need 0 < start_rate <= cap_rate, relative > 0, absolute >= 0, "
                f"min_rates >= 2; got {self}"
            )

    def settled(self, coarse: float, fine: float) -> bool:
        """The change from ``coarse`` to ``fine`` is below the relative or the absolute tolerance."""
        change = abs(fine - coarse)
        return change < self.absolute or change < self.relative * abs(fine)


@dataclass(frozen=True)
class Convergence(Generic[Result]):
    """The rates run, the quantity at each and the full results; ``converged`` is False when the cap stopped it."""

    rates: tuple[float, ...]
    values: tuple[float, ...]
    results: tuple[Result, ...]
    converged: bool

    @property
    def rate(self) -> float:
        """The converged rate (the last one run)."""
        return self.rates[-1]

    @property
    def value(self) -> float:
        """The quantity at the converged rate."""
        return self.values[-1]

    @property
    def order(self) -> float:
        """Observed order of convergence from the last three rates (NaN if fewer, or the changes do not shrink)."""
        if len(self.values) < 3:
            return math.nan
        first, second = abs(self.values[-3] - self.values[-2]), abs(self.values[-2] - self.values[-1])
        return math.log2(first / second) if first > 0 and 0 < second < first else math.nan

    def needed_rate(self, relative: float = 0.10, absolute: float = 0.0) -> float:
        """The lowest rate whose quantity is within ``relative`` of the converged one, or within ``absolute``."""
        return next(
            rate
            for rate, value in zip(self.rates, self.values)
            if abs(value - self.value) <= max(relative * abs(self.value), absolute)
        )


def converge(
    evaluate: Callable[[float], Result], quantity: Callable[[Result], float], rule: ConvergenceRule = ConvergenceRule()
) -> Convergence[Result]:
    """Evaluate at the start rate and at doubling rates until ``rule`` settles ``quantity`` or the cap is reached."""
    rates, results = [rule.start_rate], [evaluate(rule.start_rate)]
    values = [float(quantity(results[0]))]
    while True:
        if len(rates) >= rule.min_rates and rule.settled(values[-2], values[-1]):
            return Convergence(tuple(rates), tuple(values), tuple(results), True)
        if 2 * rates[-1] > rule.cap_rate:
            return Convergence(tuple(rates), tuple(values), tuple(results), False)
        rates.append(2 * rates[-1])
        results.append(evaluate(rates[-1]))
        values.append(float(quantity(results[-1])))


def zoh_pd_limits(
    inertia: np.ndarray | float, k_e: np.ndarray | float, k_de: np.ndarray | float
) -> tuple[np.ndarray, np.ndarray]:
    """The two ZOH stability limits (Hz) of m ë = −k_e e − k_ė ė: flip (root through z = −1) k_ė/2m, and oscillatory
    (complex pair through |z| = 1) k_e/2k_ė (module docstring)."""
    inertia, k_e, k_de = (np.asarray(v, float) for v in (inertia, k_e, k_de))
    return k_de / (2.0 * inertia), k_e / (2.0 * k_de)


def coupled_flip_limit(mass_matrix: np.ndarray, k_de: np.ndarray) -> float:
    """λ_max(M⁻¹K_ė)/2 (Hz) with K_ė = diag(k_ė): the rate below which the sampled velocity loop of the coupled joints
    flips (module docstring); ``mass_matrix`` (n, n) or a stack (K, n, n), the largest over the stack."""
    stack = np.asarray(mass_matrix, float).reshape(-1, len(k_de), len(k_de))
    scale = 1.0 / np.sqrt(np.asarray(k_de, float))  # λ(M⁻¹K) = λ(K^½ M⁻¹ K^½) = 1/λ(K^-½ M K^-½), symmetric
    smallest = np.linalg.eigvalsh(stack * scale[:, None] * scale[None, :])[:, 0]
    return float(0.5 / smallest.min())


def zoh_pd_critical_rate(inertia: np.ndarray | float, k_e: np.ndarray | float, k_de: np.ndarray | float) -> np.ndarray:
    """Lowest stable sampling rate (Hz) of m ë = −k_e e − k_ė ė under a ZOH: max(k_ė/2m, k_e/2k_ė) (module
    docstring)."""
    return np.maximum(*zoh_pd_limits(inertia, k_e, k_de))


def fuzzy_slopes(domains: FuzzyDomains, relative_step: float = 1e-7) -> tuple[np.ndarray, np.ndarray]:
    """(k_e, k_ė) = (−∂u/∂e, −∂u/∂ė) of the exact Mamdani law at e = ė = 0, per joint (central differences on the
    axes)."""
    law = MamdaniController(domains)
    zero = np.zeros(domains.n_joints)
    step_e = relative_step * (domains.e_max - domains.e_min)
    step_de = relative_step * (domains.de_max - domains.de_min)
    k_e = -(law.adjustment(step_e, zero) - law.adjustment(-step_e, zero)) / (2 * step_e)
    k_de = -(law.adjustment(zero, step_de) - law.adjustment(zero, -step_de)) / (2 * step_de)
    return k_e, k_de


def chatter(u: np.ndarray, half_width: np.ndarray) -> np.ndarray:
    """Period-2 content of a command series u (K, n) per joint: RMS of (u_{k+1} − 2u_k + u_{k−1})/4 over ``half_width``.

    A loop that flips every step (the ZOH limit cycle) gives about the flip amplitude (≈ 5/6 for a Mamdani law
    swinging between NB and PB); a smooth command at rate f_s gives about (π f/f_s)² of its amplitude at f.
    """
    u = np.asarray(u, float)
    if len(u) < 3:
        return np.zeros(u.shape[1])
    flip = (u[2:] - 2.0 * u[1:-1] + u[:-2]) / 4.0
    return np.sqrt(np.mean(flip * flip, axis=0)) / np.asarray(half_width, float)


# ------------------------------------------------------------------------------------------ scenario studies


@dataclass(frozen=True, eq=False)
class RateRun:
    """The figures of one run of a scenario at one control rate (SI); ``analysis`` is kept for the converged rate."""

    rate: float
    tool_rms: float
    tool_max: float
    torque_peak: float
    chatter: np.ndarray  # per joint, see ``chatter`` (zeros for laws without a bounded output domain)
    analysis: RunAnalysis | None


@dataclass(frozen=True, eq=False)
class ScenarioStudy:
    """A scenario's control-rate study: the doubling-rate convergence of its tool-path error RMS."""

    name: str
    window: float  # s: the figures are taken over t <= window (the scenario's duration unless shortened)
    convergence: Convergence[RateRun]

    @property
    def final(self) -> RunAnalysis:
        """The run at the converged rate."""
        analysis = self.convergence.results[-1].analysis
        assert analysis is not None
        return analysis


def output_half_width(controller: dict) -> np.ndarray | None:
    """Half-width of the fuzzy output domain per joint (u_range × u_scale), None for laws without one."""
    if "controller.u_range" not in controller:
        return None
    return np.asarray(controller["controller.u_range"], float) * float(controller.get("controller.u_scale", 1.0))


def rate_run(analysis: RunAnalysis, rate: float, window: float, keep: bool) -> RateRun:
    """The figures of an analysed run over t <= ``window``; ``keep`` keeps the analysis itself."""
    inside = analysis.t <= window + 1e-12
    error = analysis.tool_position_error_norm[inside]
    run = analysis.run
    applied = run.applied_effort[(run.t > 0) & (run.t <= window + 1e-12)]
    half = output_half_width(run.run_info["parameters"]["controller"])
    u = run.controller_state.row("u")[run.controller_state.t <= window + 1e-12]
    return RateRun(
        rate,
        float(np.sqrt(np.mean(error * error))),
        float(error.max()),
        float(np.abs(applied).max()),
        chatter(u, half) if half is not None else np.zeros(len(run.joint_names)),
        analysis if keep else None,
    )


def study_scenario(
    name: str,
    at_start_rate: RunAnalysis,
    simulate_at: Callable[[float], RunAnalysis],
    window: float,
    rule: ConvergenceRule = ConvergenceRule(),
) -> ScenarioStudy:
    """Doubling-rate study of one scenario: ``at_start_rate`` is its run at the rule's start rate (the node graph's),
    ``simulate_at(rate)`` runs it at a higher rate; only the converged run keeps its analysis (memory)."""

    def evaluate(rate: float) -> RateRun:
        return rate_run(at_start_rate if rate == rule.start_rate else simulate_at(rate), rate, window, keep=True)

    convergence = converge(evaluate, lambda point: point.tool_rms, rule)
    points = [RateRun(p.rate, p.tool_rms, p.tool_max, p.torque_peak, p.chatter, None) for p in convergence.results[:-1]]
    return ScenarioStudy(
        name,
        window,
        Convergence(convergence.rates, convergence.values, (*points, convergence.results[-1]), convergence.converged),
    )


def scan_rates(low: float, high: float, per_octave: int = 4) -> tuple[float, ...]:
    """Geometric grid of control rates from ``low`` to ``high`` Hz, ``per_octave`` a factor 2, each with a whole-ns
    period."""
    count = int(round(per_octave * math.log2(high / low)))
    return tuple(1e9 / round(1e9 / (low * 2 ** (k / per_octave))) for k in range(count + 1))


@dataclass(frozen=True)
class CriticalRates:
    """Predicted (ZOH + PD of the fuzzy surface's slopes) and measured (chatter scan) critical rate per joint (Hz)."""

    name: str
    joint_names: tuple[str, ...]
    slopes: tuple[np.ndarray, np.ndarray]  # (k_e, k_ė) at e = ė = 0
    inertia: np.ndarray  # smallest diagonal entry of M along the plan, per joint
    flip: np.ndarray  # predicted flip limit k_ė/2m (what the chatter scan detects)
    oscillatory: np.ndarray  # predicted oscillatory limit k_e/2k_ė
    coupled_flip: float  # λ_max(M⁻¹K_ė)/2, the largest along the plan
    measured: np.ndarray  # lowest scan rate from which every faster one stays below the threshold
    scan: tuple[float, ...]
    chatter: np.ndarray  # (rates, joints)
    threshold: float


def critical_rates(
    name: str,
    domains: FuzzyDomains,
    mass_matrices: np.ndarray,
    joint_names: tuple[str, ...],
    chatter_at: Callable[[float], np.ndarray],
    scan: tuple[float, ...],
    threshold: float = 0.01,
) -> CriticalRates:
    """Predict each joint's critical rate from the exact law's slopes and M along the plan (``mass_matrices``
    (K, n, n)), and measure it as the lowest rate of ``scan`` from which the chatter stays below ``threshold``
    (fraction of the output half-width)."""
    k_e, k_de = fuzzy_slopes(domains)
    inertia = np.diagonal(np.asarray(mass_matrices, float), axis1=1, axis2=2).min(axis=0)
    table = np.array([chatter_at(rate) for rate in scan])
    quiet = table < threshold
    measured = np.full(len(joint_names), math.nan)
    for j in range(len(joint_names)):
        loud = np.flatnonzero(~quiet[:, j])
        first = 0 if len(loud) == 0 else loud[-1] + 1
        measured[j] = scan[first] if first < len(scan) else math.nan
    return CriticalRates(
        name,
        joint_names,
        (k_e, k_de),
        inertia,
        *zoh_pd_limits(inertia, k_e, k_de),
        coupled_flip_limit(mass_matrices, k_de),
        measured,
        scan,
        table,
        threshold,
    )


def rate_figure(studies: list[ScenarioStudy], path: Path) -> Path:
    """Tool-path error RMS against the control rate, one line per scenario (log-log), converged rate marked."""
    figure, axis = plt.subplots(figsize=(9, 5.5))
    for i, study in enumerate(studies):  # tab20: a distinct colour for up to 20 scenarios
        c, colour = study.convergence, plt.cm.tab20(i % 20)
        axis.plot(
            c.rates,
            1e3 * np.asarray(c.values),
            marker="o",
            color=colour,
            linestyle=("-", "--")[i % 2],
            label=study.name,
        )
        axis.plot(
            [c.rate],
            [1e3 * c.value],
            marker="*",
            markersize=14,
            color=colour,
            markerfacecolor="white" if not c.converged else colour,
        )
    axis.set(
        xscale="log",
        yscale="log",
        xlabel="control rate [Hz]",
        ylabel="tool-path error RMS [mm]",
        title="Tool-path error vs control rate (ZOH); ★ = converged rate (hollow: cap reached)",
    )
    axis.grid(True, which="both", alpha=0.3)
    axis.legend(fontsize=7, loc="best", ncol=2)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path
