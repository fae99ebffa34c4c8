"""`make reproduce`: every experiment of the seeds through the node graph (lockstep), then results/report.md.

Each experiment is a scenario of config/scenarios run by `millbot run` at 1 kHz; the figures come from
`millbot compare` on groups of bags. Then the control-rate study runs every scenario in-process (`millbot sim`,
bit-identical to the lockstep graph) at doubling rates until its tool-path error converges (rate_study.py), and
scans the fuzzy laws for their critical rate. The claims of the seeds are judged twice, with the same rules: at
the converged rates (the seed's continuous-time setting) and at 1 kHz (a digital controller). Nothing is tuned
to make a claim hold: the report says what happened and, where we can tell, why.
"""

from __future__ import annotations

import math
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from millbot_dynamics.model import load_robot
from millbot_fuzzy_ctrl import fuzzy_adjustment
from millbot_fuzzy_ctrl.fuzzy import FuzzyDomains
from millbot_planner.planning import PlannedRun, plan_run

from .animation_video import animate
from .bag_reader import read_run
from .compare import compare_runs
from .compare_metrics import Kinematics, RunAnalysis, analyse_run, metrics
from .rate_study import (
    ConvergenceRule,
    CriticalRates,
    ScenarioStudy,
    critical_rates,
    rate_figure,
    rate_run,
    scan_rates,
    study_scenario,
)
from .runner import run_scenario
from .scenario import load_scenario
from .simulation import as_run, simulate

SCENARIOS = (
    "seed002_trajectory",
    "seed004_id_pd",
    "seed000_pd1",
    "seed000_pd2",
    "seed000_fuzzy",
    "seed000_fuzzy_deviation",
    "seed000_fuzzy_pid",
    "seed000_fuzzy_noise",
    "seed000_fuzzy_pid_noise",
    "seed000_id_pid_noise",
    "seed000_fuzzy_u3",
    "seed000_fuzzy_u5",
    "seed000_fuzzy_constant_load",
)
FIGURE_GROUPS = {  # figures/<group>/: which runs are overlaid (seed figure numbers in the report)
    "seed002_fig4": ("seed002_trajectory",),
    "seed004_figs8-10": ("seed004_id_pd",),
    "seed000_figs10-15a": ("seed000_pd1", "seed000_pd2", "seed000_fuzzy"),
    "seed000_figs15b-16": ("seed000_fuzzy", "seed000_fuzzy_deviation"),
    "seed000_fig19": ("seed000_pd1", "seed000_fuzzy", "seed000_fuzzy_pid"),
    "seed000_fig20": ("seed000_fuzzy_noise", "seed000_fuzzy_pid_noise", "seed000_id_pid_noise"),
    "seed000_figs17-18": ("seed000_fuzzy", "seed000_fuzzy_u3", "seed000_fuzzy_u5"),
    "diagnostic_constant_load": ("seed000_fuzzy", "seed000_fuzzy_constant_load"),
}
ANIMATION_FPS = 10.0  # each group's animation of its last run: at most 10 s of video (animation.DEFAULT_VIDEO_S)
QUICK_DURATION = {"seed002_trajectory": 1.0}  # --quick: every run this long (default 0.6 s)
STUDY_WINDOW = {"seed002_trajectory": 5.0}  # s: the rate study of this scenario covers only its first seconds (time)
RATE_RULE = ConvergenceRule(start_rate=1000.0, cap_rate=64000.0, relative=0.02, absolute=1e-6, min_rates=3)
QUICK_RATE_RULE = ConvergenceRule(start_rate=1000.0, cap_rate=4000.0, relative=0.02, absolute=1e-6, min_rates=2)
CRITICAL_SCENARIOS = ("seed000_fuzzy", "seed000_fuzzy_u3", "seed000_fuzzy_u5")
SCAN = scan_rates(250.0, 8000.0, per_octave=4)  # the chatter scan: 0.5 s runs on a 2^(1/4) grid
SCAN_DURATION = 0.5
QUICK_SCAN, QUICK_SCAN_DURATION = scan_rates(1000.0, 4000.0, per_octave=1), 0.1


@dataclass(frozen=True)
class Claim:
    """One claim of a seed, our measurement, and the verdict."""

    source: str
    claim: str
    measured: str
    holds: bool | None
    why: str = ""


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


def _tool_rms_mm(a: RunAnalysis) -> float:
    return 1e3 * _rms(a.tool_position_error_norm)


def _joint_settling(a: RunAnalysis, level: float) -> float:
    """First time after which max_j |e_j| stays below ``level`` (NaN if never)."""
    above = np.flatnonzero(np.abs(a.position_error).max(axis=1) >= level)
    if len(above) == 0:
        return float(a.t[0])
    return float(a.t[above[-1] + 1]) if above[-1] + 1 < len(a.t) else float("nan")


def _verdict(holds: bool | None) -> str:
    return {True: "holds", False: "does not hold", None: "not checked"}[holds]


def claims(runs: dict[str, RunAnalysis]) -> list[Claim]:
    """The seeds' claims against the measured runs (definitions in each line)."""
    rms = {name: _tool_rms_mm(a) for name, a in runs.items()}
    out: list[Claim] = []
    a = runs["seed004_id_pd"]
    settle = _joint_settling(a, 1e-4)
    late = float(np.abs(a.position_error[a.t >= 0.2]).max())
    out.append(
        Claim(
            "004 §V, Fig. 10",
            "ID+PD (K_P = 6400, K_D = 160) converges from the initial deviation within 0.2 s to about 1e-4 rad",
            f"max_j abs(e_j) < 1e-4 rad from t = {settle:.3f} s on; max abs(e) after 0.2 s = {late:.2e} rad (deviation "
            "0.01 rad)",
            bool(settle <= 0.2 and late <= 2e-4),
            "the closed loop is ë + 160 ė + 6400 e = 0 (double pole at −80 /s): 0.01 rad decays to 1e-4 rad "
            "after about 0.08 s; the exact cutting-load prediction leaves only integration error",
        )
    )
    out.append(
        Claim(
            "000 §6.1, Fig. 12",
            "PD1 (exact cutting model) tracks better than PD2 (wrong coefficients)",
            f"tool-path error RMS: PD1 {rms['seed000_pd1']:.4g} mm, PD2 {rms['seed000_pd2']:.4g} mm",
            rms["seed000_pd1"] < rms["seed000_pd2"],
        )
    )
    out.append(
        Claim(
            "000 §6.2, Figs. 13-14",
            "the fuzzy controller tracks better than PD2 (and PD1)",
            f"tool-path error RMS: fuzzy {rms['seed000_fuzzy']:.4g} mm, PD2 {rms['seed000_pd2']:.4g} mm, PD1 "
            f"{rms['seed000_pd1']:.4g} mm",
            rms["seed000_fuzzy"] < rms["seed000_pd2"],
            _fuzzy_why(runs["seed000_fuzzy"], rms["seed000_fuzzy_constant_load"]),
        )
    )
    base, dev = runs["seed000_fuzzy"], runs["seed000_fuzzy_deviation"]
    level = 1.1 * float(base.tool_position_error_norm.max())
    later = np.flatnonzero(dev.tool_position_error_norm > level)
    back = (
        float(dev.t[later[-1] + 1])
        if len(later) and later[-1] + 1 < len(dev.t)
        else (float(dev.t[0]) if not len(later) else float("nan"))
    )
    out.append(
        Claim(
            "000 §6.2, Figs. 15b-16",
            "the fuzzy controller brings the tool back to the path from an initial deviation",
            f"initial tool error {1e3 * dev.tool_position_error_norm[0]:.3g} mm; within 1.1 × the no-deviation run's "
            "max "
            f"({1e3 * level:.3g} mm) from t = {back:.3f} s on",
            bool(np.isfinite(back)),
        )
    )
    ratio = rms["seed000_fuzzy_noise"] / rms["seed000_fuzzy"]
    out.append(
        Claim(
            "000 §6.3, Fig. 20",
            "with noise raising the cutting load within 50 %, the fuzzy controller stays accurate",
            f"tool-path error RMS {rms['seed000_fuzzy_noise']:.4g} mm with noise vs {rms['seed000_fuzzy']:.4g} mm "
            f"without (×{ratio:.2f})",
            ratio <= 1.5,
            "accurate is read as: the error grows by at most 1.5×",
        )
    )
    ratio = rms["seed000_fuzzy_pid"] / rms["seed000_fuzzy"]
    out.append(
        Claim(
            "000 §6.3, Fig. 19",
            "fuzzy and fuzzy+PID are almost equally accurate",
            f"tool-path error RMS fuzzy+PID {rms['seed000_fuzzy_pid']:.4g} mm vs fuzzy {rms['seed000_fuzzy']:.4g} mm "
            f"(×{ratio:.2f})",
            0.5 <= ratio <= 2.0,
            "almost equal is read as: within a factor 2",
        )
    )
    out.append(
        Claim(
            "000 §6.3, Fig. 20",
            "ID+PID adjusts more slowly than the fuzzy controllers under the noisy load",
            f"tool-path error RMS with noise: ID+PID {rms['seed000_id_pid_noise']:.4g} mm, fuzzy "
            f"{rms['seed000_fuzzy_noise']:.4g} mm, "
            f"fuzzy+PID {rms['seed000_fuzzy_pid_noise']:.4g} mm",
            rms["seed000_id_pid_noise"] > min(rms["seed000_fuzzy_noise"], rms["seed000_fuzzy_pid_noise"]),
            "slower adjustment is read as: a larger error under the same noisy load",
        )
    )
    one, three, five = runs["seed000_fuzzy"], runs["seed000_fuzzy_u3"], runs["seed000_fuzzy_u5"]
    small = [
        float(np.mean(r.run.controller_state.row("mu_NS") + r.run.controller_state.row("mu_PS"))) for r in (one, three)
    ]
    out.append(
        Claim(
            "000 §6.3, Figs. 17-18",
            "with the output domain ×3 the NS/PS memberships of u are about 3 times smaller",
            f"mean μ_NS + μ_PS over time and joints: ×1 {small[0]:.4f}, ×3 {small[1]:.4f} (ratio "
            f"{small[0] / small[1]:.2f})",
            bool(2.0 <= small[0] / small[1] <= 4.5),
        )
    )
    early = lambda r: float(np.abs(r.run.applied_effort[(r.run.t > 0) & (r.run.t <= 0.1)]).max())  # noqa: E731
    rest = lambda r: _rms(r.run.applied_effort[r.run.t > 0.1])  # noqa: E731
    out.append(
        Claim(
            "000 §6.3",
            "output domain ×5: the drive torque rises by about 35-45 % at the start, then no significant change; "
            "accuracy kept",
            f"peak abs(τ) in the first 0.1 s ×{early(five) / early(one):.2f}; torque RMS afterwards "
            f"×{rest(five) / rest(one):.2f}; "
            f"tool-path error RMS {rms['seed000_fuzzy_u5']:.4g} mm vs {rms['seed000_fuzzy']:.4g} mm",
            bool(1.2 <= early(five) / early(one) <= 1.6 and rms["seed000_fuzzy_u5"] <= 1.5 * rms["seed000_fuzzy"]),
        )
    )
    return out


def _fuzzy_why(run: RunAnalysis, constant_load_rms_mm: float) -> str:
    """Static error the Table 6 fuzzy surface needs to hold the measured cutting load, joint by joint."""
    domains = run.run.run_info["parameters"]["controller"]
    e_range, de_range, u_range = (
        np.asarray(domains[f"controller.{k}"], float) for k in ("e_range", "de_range", "u_range")
    )
    load = np.abs(run.run.generalized_force.values).max(axis=0)
    static = np.array([_static_error(load[j], e_range[j], de_range[j], u_range[j]) for j in range(len(load))])
    names, worst = run.run.joint_names, int(np.argmax(static / np.maximum(e_range, 1e-300)))
    measured = np.abs(run.position_error[run.t > 0.5]).max(axis=0)
    return (
        f"the fuzzy law sees no cutting model, so it holds the load Q_cut only through the error: with the Table 6 "
        f"domains, holding the peak load of {names[worst]} ({load[worst]:.3g}) needs a static error of "
        f"{static[worst]:.3g} on the fuzzy surface u(e, 0), measured {measured[worst]:.3g}; "
        f"with the periodic cutting wrench replaced by its constant average (diagnostic run) the tool error RMS is "
        f"{constant_load_rms_mm:.3g} mm, so the steady load, not the tooth-frequency ripple, dominates; ID+PD "
        "cancels the load with its model (PD2 only up to the coefficient mismatch)"
    )


def _static_error(load: float, e_range: float, de_range: float, u_range: float) -> float:
    """|e| at which the fuzzy adjustment u(e, ė = 0) balances ``load`` (bisection on the monotone axis)."""
    low, high = 0.0, e_range
    if (
        abs(
            fuzzy_adjustment(
                np.array([high]), np.zeros(1), np.array([e_range]), np.array([de_range]), np.array([u_range])
            )[0]
        )
        < load
    ):
        return float("inf")
    for _ in range(60):
        middle = 0.5 * (low + high)
        u = abs(
            fuzzy_adjustment(
                np.array([middle]), np.zeros(1), np.array([e_range]), np.array([de_range]), np.array([u_range])
            )[0]
        )
        low, high = (middle, high) if u < load else (low, middle)
    return high


class _Studies:
    """In-process runs of the seed scenarios at other control rates, sharing plans and tool-pose caches."""

    def __init__(self, quick: bool) -> None:
        self.quick = quick
        self.plans: dict[str, PlannedRun] = {}
        self.kinematics = Kinematics()

    def analyse(self, name: str, duration: float, rate: float) -> RunAnalysis:
        """Simulate scenario ``name`` for ``duration`` s at ``rate`` Hz (``--set control_rate=…``) and analyse it."""
        scenario = load_scenario(name, {"duration": duration}, [f"control_rate={rate!r}"])
        return analyse_run(as_run(simulate(scenario, self.plans), scenario), name, self.kinematics)

    def study(self, name: str, at_1khz: RunAnalysis) -> ScenarioStudy:
        """The doubling-rate study of one scenario, from its node-graph run at 1 kHz."""
        duration = float(at_1khz.run.run_info["parameters"]["plant"]["duration"])
        window = min(duration, STUDY_WINDOW.get(name, duration))
        rule = QUICK_RATE_RULE if self.quick else RATE_RULE
        return study_scenario(name, at_1khz, lambda rate: self.analyse(name, window, rate), window, rule)

    def critical(self, name: str) -> CriticalRates:
        """Predicted and measured critical rate per joint of a fuzzy scenario (chatter scan of short runs)."""
        scan, duration = (QUICK_SCAN, QUICK_SCAN_DURATION) if self.quick else (SCAN, SCAN_DURATION)
        scenario = load_scenario(name, {"duration": duration})
        controller = scenario.node_parameters["controller"]
        domains = FuzzyDomains.from_ranges(
            controller["controller.e_range"],
            controller["controller.de_range"],
            controller["controller.u_range"],
            None,
            controller["controller.u_scale"],
        )
        robot = load_robot(scenario.node_parameters["plant"]["robot"])

        def chatter_at(rate: float) -> np.ndarray:
            return rate_run(self.analyse(name, duration, rate), rate, duration, keep=False).chatter

        planned = plan_run(robot, scenario.node_parameters["planner"])
        mass_matrices = np.array([robot.mass_matrix(q) for q in planned.trajectory.q])
        return critical_rates(name, domains, mass_matrices, robot.joint_names, chatter_at, scan)


def reproduce(out: Path, quick: bool = False, log: Callable[[str], None] = print) -> Path:
    """Run every experiment, the rate study, write figures and report.md under ``out``; return the report path."""
    started = time.monotonic()
    bags, timings = {}, {}
    for old in [out / "runs" / name for name in SCENARIOS] + [
        out / "figures" / group for group in (*FIGURE_GROUPS, "rate_study")
    ]:
        if old.exists():  # make reproduce regenerates its own results (other runs in results/runs stay)
            shutil.rmtree(old)
    for name in SCENARIOS:
        overrides = {"duration": QUICK_DURATION.get(name, 0.6)} if quick else None
        scenario = load_scenario(name, overrides)
        t0 = time.monotonic()
        bags[name] = run_scenario(scenario, out / "runs" / name, quiet=quick)
        timings[name] = time.monotonic() - t0
        log(f"{name}: {scenario.duration:.1f} s simulated in {timings[name]:.1f} s wall -> {bags[name]}")
    analyses = {name: analyse_run(read_run(bag), name) for name, bag in bags.items()}
    figure_files = {}
    for group, members in FIGURE_GROUPS.items():
        summary = compare_runs([bags[m] for m in members], out / "figures" / group)
        video = animate(bags[members[-1]], out / "figures" / group / f"{members[-1]}.mp4", fps=ANIMATION_FPS)
        log(f"animation {group}: {video.frames} frames in {video.wall_s:.1f} s wall -> {video.path}")
        figure_files[group] = [f for f in summary.files if f.suffix == ".png"] + [video.path]
    studies, runner = {}, _Studies(quick)
    for name in SCENARIOS:
        t0 = time.monotonic()
        studies[name] = runner.study(name, analyses[name])
        c = studies[name].convergence
        log(
            f"rate study {name}: {', '.join(f'{r:g} Hz {1e3 * v:.4g} mm' for r, v in zip(c.rates, c.values))}"
            f"{'' if c.converged else ' (cap reached)'} in {time.monotonic() - t0:.1f} s wall"
        )
    critical = []
    for name in CRITICAL_SCENARIOS:
        t0 = time.monotonic()
        critical.append(runner.critical(name))
        log(f"critical rates {name}: {time.monotonic() - t0:.1f} s wall")
    study_figure = rate_figure(list(studies.values()), out / "figures" / "rate_study" / "tool_error_vs_rate.png")
    converged = {name: study.final for name, study in studies.items()}
    report = out / "report.md"
    report.write_text(
        _report(
            analyses,
            claims(converged),
            claims(analyses),
            figure_files,
            timings,
            studies,
            critical,
            study_figure,
            out,
            time.monotonic() - started,
            quick,
        )
    )
    return report


def _report(
    analyses,
    at_converged,
    at_1khz,
    figures,
    timings,
    studies,
    critical,
    study_figure,
    out: Path,
    elapsed: float,
    quick: bool,
) -> str:
    lines = [
        "# millbot: the seeds' experiments, reproduced",
        "",
        f"The 1 kHz runs went through the node graph (planner, plant, controller, recorder as separate processes, "
        f"lockstep) and were evaluated from their bags only; the runs at other control rates ran the same cores "
        f"in-process (`millbot sim`, bit-identical to the lockstep graph). Total wall time {elapsed:.0f} s"
        + (" (quick mode: short runs, numbers not meaningful)" if quick else "")
        + ".",
        "",
        "## Claims of the seeds",
        "",
        "Each claim is judged twice with the same rule: with every scenario at its converged control rate (the "
        "seed's continuous-time setting, see the rate study below) and at 1 kHz (a digital controller sampling "
        "with a zero-order hold).",
        "",
        "| seed | claim | at the converged rate: measured | verdict | at 1 kHz: measured | verdict |",
        "|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {c.source} | {c.claim} | {c.measured} | **{_verdict(c.holds)}** | {d.measured} | **{_verdict(d.holds)}** |"
        for c, d in zip(at_converged, at_1khz)
    ]
    lines += ["", "Why, where we can tell (at the converged rates; at 1 kHz where it differs):", ""]
    for c, d in zip(at_converged, at_1khz):
        if c.why:
            lines.append(f"- *{c.claim}*: {c.why}" + (f"; at 1 kHz: {d.why}" if d.why != c.why else "") + ".")
    lines += _rate_section(studies, critical, study_figure, out, QUICK_RATE_RULE if quick else RATE_RULE)
    lines += [
        "",
        "## Runs at 1 kHz (node graph)",
        "",
        "| scenario | law | simulated s | wall s | tool error RMS mm | tool error max mm | joint error max | torque "
        "peak max |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, a in analyses.items():
        m = metrics(a)
        lines.append(
            f"| {name} | {m.law} | {m.duration_s:.2f} | {timings[name]:.1f} | {1e3 * m.tool_position_error_rms_m:.4g} "
            "| "
            f"{1e3 * m.tool_position_error_max_m:.4g} | {float(np.max(m.position_error_max)):.3g} | "
            f"{float(np.max(m.torque_peak)):.4g} |"
        )
    lines += [
        "",
        "## Figures",
        "",
        "The .mp4 of each group is a 3-D animation of its last run from its bag (`millbot animate`: robot, workpiece, "
        "planned path and actual tool point, with the time and the tool-path error).",
        "",
    ]
    for group, files in figures.items():
        lines.append(f"- **{group}**: " + ", ".join(f"[{f.name}]({f.relative_to(out)})" for f in files))
    lines.append(f"- **rate_study**: [{study_figure.name}]({study_figure.relative_to(out)})")
    return "\n".join(lines) + "\n"


def _rate_section(
    studies: dict[str, ScenarioStudy], critical: list[CriticalRates], figure: Path, out: Path, rule: ConvergenceRule
) -> list[str]:
    """The control-rate study: the rate table, the converged and needed rates, the critical rates per joint."""
    lines = [
        "",
        "## Control-rate study",
        "",
        f"Every scenario ran at 1 kHz (node graph) and at doubling rates (in-process) until its tool-path error RMS "
        f"changed by less than {100 * rule.relative:g} % or by less than {1e6 * rule.absolute:g} µm between two "
        f"successive rates (at least {rule.min_rates} rates, so an observed order of convergence "
        f"p = log2(|Δ₁|/|Δ₂|) can be given; cap {rule.cap_rate:g} Hz). The plant integrates one RK4 step per control "
        "period with the drive torque held (ZOH) and the cutting load sampled at the start of the period; the noise "
        "of the noisy runs is held over 1 ms at every rate (`disturbance.noise_period`), so it is the same signal. "
        "Durations: each scenario's own"
        + "".join(
            f", {name} only its first {STUDY_WINDOW[name]:g} s (time budget)"
            for name in STUDY_WINDOW
            if name in studies
        )
        + f". Figure: [{figure.name}]({figure.relative_to(out)}).",
        "",
        "| scenario | rate Hz | tool error RMS mm | tool error max mm | torque peak max |",
        "|---|---|---|---|---|",
    ]
    for name, study in studies.items():
        for point in study.convergence.results:
            lines.append(
                f"| {name} | {point.rate:g} | {1e3 * point.tool_rms:.4g} | {1e3 * point.tool_max:.4g} | "
                f"{point.torque_peak:.4g} |"
            )
    lines += [
        "",
        "Converged rate, the observed order, and the rate this law needs (the lowest whose tool RMS is within "
        f"10 % of the converged one, or within {1e6 * rule.absolute:g} µm of it):",
        "",
        "| scenario | converged rate Hz | tool RMS at 1 kHz mm | converged tool RMS mm | observed order p | rate this "
        "law needs Hz |",
        "|---|---|---|---|---|---|",
    ]
    for name, study in studies.items():
        c = study.convergence
        lines.append(
            f"| {name} | {c.rate:g}{'' if c.converged else ' (cap reached, not converged)'} | {1e3 * c.values[0]:.4g} "
            "| "
            f"{1e3 * c.value:.4g} | {'—' if np.isnan(c.order) else f'{c.order:.2f}'} | "
            f"{c.needed_rate(0.10, rule.absolute):g} |"
        )
    if critical:
        first = critical[0]
        lines += [
            "",
            "### Why a law needs its rate: the ZOH stability limit per joint",
            "",
            "Near e = ė = 0 the fuzzy surface acts as a PD, u ≈ −k_e e − k_ė ė (slopes of the exact Mamdani law on its "
            "axes). A joint of effective inertia m (the smallest diagonal entry M_ii along the plan) under that PD and "
            "a "
            "zero-order hold of period T is stable iff T < min(2m/k_ė, 2k_ė/k_e) (Jury test of the sampled double "
            "integrator; derivation in rate_study.py): two limits, the flip limit k_ė/2m (a root leaves through "
            "z = −1: the loop flips every step, the NB↔PB chatter) and the oscillatory limit k_e/2k_ė (a complex "
            "pair leaves the unit circle: a slow oscillation that the saturating surface bounds at small amplitude, "
            "since its slope falls off the origin). Measured (the flip): "
            f"{SCAN_DURATION:g} s runs on a 2^(1/4) grid of rates from {first.scan[0]:g} to {first.scan[-1]:.0f} Hz; a "
            f"joint chatters when the period-2 content of its u, RMS of (u_(k+1) − 2u_k + u_(k−1))/4, exceeds "
            f"{100 * first.threshold:g} % of its output half-width; the measured critical rate is the lowest grid rate "
            "from which it never chatters ('< low end' when it never does on the grid, '> high end' when it still does "
            "at the top). The PD view is local: the max aggregation makes u(e, ė) piecewise (not bilinear) off the "
            "axes. The joints are coupled through M: a chattering wrist shakes the arm, so the per-joint measured "
            "limits are not independent; the coupled velocity loop flips below λ_max(M⁻¹K_ė)/2, K_ė = diag(k_ė) "
            "(second table).",
            "",
            "| scenario | joint | k_e | k_ė | m | predicted flip limit k_ė/2m Hz | measured flip limit Hz | "
            "oscillatory limit k_e/2k_ė Hz |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for table in critical:
            for j, joint in enumerate(table.joint_names):
                measured = table.measured[j]
                shown = (
                    "> high end"
                    if np.isnan(measured)
                    else f"< {table.scan[0]:.0f}"
                    if measured == table.scan[0]
                    else f"{measured:.0f}"
                )
                lines.append(
                    f"| {table.name} | {joint} | {table.slopes[0][j]:.4g} | {table.slopes[1][j]:.4g} | "
                    f"{table.inertia[j]:.4g} | {table.flip[j]:.0f} | {shown} | {table.oscillatory[j]:.0f} |"
                )
        lines += [
            "",
            "| scenario | largest decoupled flip limit max_i k_ė,i/2M_ii Hz | coupled flip limit λ_max(M⁻¹K_ė)/2 Hz | "
            "measured: lowest rate with no joint chattering Hz |",
            "|---|---|---|---|",
        ]
        for table in critical:
            worst = float(np.nanmax(table.measured)) if not np.isnan(table.measured).any() else math.nan
            lines.append(
                f"| {table.name} | {float(table.flip.max()):.0f} | {table.coupled_flip:.0f} | "
                f"{'> high end' if np.isnan(worst) else f'{worst:.0f}'} |"
            )
    return lines
