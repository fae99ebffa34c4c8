#!/usr/bin/env python3
"""Benchmark: time per 8-joint control step of the exact Mamdani law (seed 000 §5) and of ID+PD (§4).

Side by side in one run: our exact closed-form controller, scikit-fuzzy and pyfuzzylite implementing
the same controller (Table 3 rules, Table 6 domains, min AND/implication, max aggregation, centroid),
their deviation from ours (fraction of the output half-width), and the ID+PD step on a small model
and on the Pinocchio robot8 model.  The reference libraries live in .venv-bench (pyfuzzylite 8 needs
numpy < 2; build it with bench/setup_bench_venv.sh) and run there in a subprocess that reads the
inputs and prints its outputs and timings as JSON (``--reference`` mode).  Prints a table; asserts
nothing.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BENCH_PYTHON = ROOT / ".venv-bench" / "bin" / "python"
GRID = 1001  # scikit-fuzzy universe samples (breakpoints h = width/4 lie on the grid)
RESOLUTION = 1000  # pyfuzzylite Centroid midpoints (its default)
STEPS = 200  # distinct 8-joint input vectors


def per_call_us(fn, inputs, batches: int = 30) -> float:
    """Median over batches of the mean wall time per call (µs), after a warm-up batch."""
    times = []
    for batch in range(batches + 1):
        start = time.perf_counter()
        for args in inputs:
            fn(*args)
        if batch:
            times.append((time.perf_counter() - start) / len(inputs) * 1e6)
    return statistics.median(times)


# ------------------------------------------------------------------------------------------------
# reference implementations (run inside .venv-bench)


def reference_main() -> None:
    """Evaluate and time scikit-fuzzy and pyfuzzylite on the JSON job from stdin; print JSON."""
    import fuzzylite as fl
    import skfuzzy
    import skfuzzy.control as ctrl

    job = json.load(sys.stdin)
    terms, rules = job["terms"], job["rules"]
    e_half, de_half, u_half = (np.array(job[k]) for k in ("e_half", "de_half", "u_half"))
    steps = [(np.array(e), np.array(de)) for e, de in zip(job["e"], job["de"])]
    n = len(e_half)

    def sk_variable(cls, half, label):
        universe = np.linspace(-half, half, GRID)
        var = cls(universe, label)
        h = half / 2
        for k, name in enumerate(terms):
            c = -half + k * h
            var[name] = skfuzzy.trimf(universe, [c - h, c, c + h])
        return var

    def sk_system(j):
        e, de = sk_variable(ctrl.Antecedent, e_half[j], "e"), sk_variable(ctrl.Antecedent, de_half[j], "de")
        u = sk_variable(ctrl.Consequent, u_half[j], "u")
        system = ctrl.ControlSystem(
            [ctrl.Rule(e[te] & de[tde], u[out]) for te, row in zip(terms, rules) for tde, out in zip(terms, row)]
        )
        return ctrl.ControlSystemSimulation(system, clip_to_bounds=True, cache=False)

    def fl_variable(cls, half, name, **kwargs):
        h = half / 2
        return cls(
            name=name,
            minimum=-half,
            maximum=half,
            lock_range=cls is fl.InputVariable,
            terms=[fl.Triangle(t, -half + k * h - h, -half + k * h, -half + k * h + h) for k, t in enumerate(terms)],
            **kwargs,
        )

    def fl_engine(e_r, de_r, u_r):
        engine = fl.Engine(
            name="joint",
            input_variables=[fl_variable(fl.InputVariable, e_r, "e"), fl_variable(fl.InputVariable, de_r, "de")],
            output_variables=[
                fl_variable(fl.OutputVariable, u_r, "u", aggregation=fl.Maximum(), defuzzifier=fl.Centroid(RESOLUTION))
            ],
        )
        engine.rule_blocks = [
            fl.RuleBlock(
                name="table3",
                conjunction=fl.Minimum(),
                implication=fl.Minimum(),
                activation=fl.General(),
                rules=[
                    fl.Rule.create(f"if e is {te} and de is {tde} then u is {out}", engine)
                    for te, row in zip(terms, rules)
                    for tde, out in zip(terms, row)
                ],
            )
        ]
        return engine

    simulations = [sk_system(j) for j in range(n)]
    engines = [fl_engine(e_half[j], de_half[j], u_half[j]) for j in range(n)]
    normalised = fl_engine(1.0, 1.0, 1.0)  # one engine, 8 inputs at once (the law is scale-equivariant)

    def skfuzzy_step(e, de):
        out = np.empty(n)
        for j, sim in enumerate(simulations):
            sim.input["e"], sim.input["de"] = e[j], de[j]
            sim.compute()
            out[j] = sim.output["u"]
        return out

    def fuzzylite_step(e, de):
        out = np.empty(n)
        for j, engine in enumerate(engines):
            engine.input_variables[0].value, engine.input_variables[1].value = e[j], de[j]
            engine.process()
            out[j] = engine.output_variables[0].value
        return out

    def fuzzylite_vector_step(e, de):
        normalised.input_variables[0].value, normalised.input_variables[1].value = e / e_half, de / de_half
        normalised.process()
        return np.asarray(normalised.output_variables[0].value) * u_half

    def evaluate(step, count):
        """Outputs for the first ``count`` steps and the median wall time of one step (µs)."""
        outputs, times = [], []
        for e, de in steps[:count]:
            start = time.perf_counter()
            outputs.append(step(e, de).tolist())
            times.append((time.perf_counter() - start) * 1e6)
        return {"u": outputs, "us_per_step": statistics.median(times[1:])}

    result = {
        "versions": {"numpy": np.__version__, "scikit-fuzzy": skfuzzy.__version__, "pyfuzzylite": fl.__version__},
        f"scikit-fuzzy {skfuzzy.__version__} (8 systems, universe {GRID} pts)": evaluate(skfuzzy_step, 50),
        f"pyfuzzylite {fl.__version__} (8 engines, centroid {RESOLUTION})": evaluate(fuzzylite_step, len(steps)),
        f"pyfuzzylite {fl.__version__} (1 engine × 8 vectorised)": evaluate(fuzzylite_vector_step, len(steps)),
    }
    json.dump(result, sys.stdout)


# ------------------------------------------------------------------------------------------------
# main run (project venv)


class Decoupled:
    """n unit masses, no gravity: the cheapest model satisfying RobotDynamics (isolates law overhead)."""

    def __init__(self, n: int) -> None:
        self.n_joints = n

    def mass_matrix(self, q):
        return np.eye(self.n_joints)

    def coriolis(self, q, qd):
        return np.zeros(self.n_joints)

    def gravity(self, q):
        return np.zeros(self.n_joints)

    def inverse_dynamics(self, q, qd, qdd):
        return np.array(qdd, dtype=float)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", action="store_true", help="internal: run the reference libraries")
    parser.add_argument("--json", action="store_true", help="also print the results as JSON")
    args = parser.parse_args()
    if args.reference:
        reference_main()
        return

    sys.path[:0] = [str(ROOT / "src" / p) for p in ("millbot_fuzzy_ctrl", "millbot_dynamics", "millbot_cutting")]
    from millbot_fuzzy_ctrl import RULE_TABLE, TERMS, MamdaniController, fuzzy_adjustment, load_parameters_file
    from millbot_fuzzy_ctrl.laws import JointReference, MeasuredState

    fuzzy_config = load_parameters_file(ROOT / "config/controllers/fuzzy.yaml")
    params = fuzzy_config.parameters
    n = params.n_joints
    rng = np.random.default_rng(2024)
    e_steps = rng.uniform(-1.3, 1.3, (STEPS, n)) * params.e_range
    de_steps = rng.uniform(-1.3, 1.3, (STEPS, n)) * params.de_range
    e_steps[0] = de_steps[0] = 0.0
    steps = list(zip(e_steps, de_steps))
    controller = MamdaniController(params.domains())
    ours = np.array([controller.adjustment(e, de) for e, de in steps])

    rows = [("ours: MamdaniController.adjustment (exact)", per_call_us(controller.adjustment, steps), 0.0)]
    rows.append(
        (
            "ours: fuzzy_adjustment one-shot (builds domains)",
            per_call_us(
                lambda e, de: fuzzy_adjustment(e, de, params.e_range, params.de_range, params.u_range), steps, 10
            ),
            0.0,
        )
    )

    reference_note = None
    if BENCH_PYTHON.exists():
        job = {
            "terms": list(TERMS),
            "rules": [list(r) for r in RULE_TABLE],
            "e_half": params.e_range.tolist(),
            "de_half": params.de_range.tolist(),
            "u_half": params.u_range.tolist(),
            "e": e_steps.tolist(),
            "de": de_steps.tolist(),
        }
        proc = subprocess.run(
            [str(BENCH_PYTHON), __file__, "--reference"],
            input=json.dumps(job),
            capture_output=True,
            text=True,
            check=False,
        )
        if proc.returncode:
            reference_note = f"reference run failed:\n{proc.stderr[-2000:]}"
        else:
            result = json.loads(proc.stdout)
            versions = result.pop("versions")
            reference_note = "reference venv: " + ", ".join(f"{k} {v}" for k, v in versions.items())
            for name, res in result.items():
                u = np.array(res["u"])
                deviation = np.max(np.abs(u - ours[: len(u)]) / params.u_range)
                rows.append((name, res["us_per_step"], float(deviation)))
    else:
        reference_note = f"{BENCH_PYTHON} missing: run bench/setup_bench_venv.sh for scikit-fuzzy / pyfuzzylite"

    def law_rows(label, model, config_name, predictor):
        config = load_parameters_file(ROOT / f"config/controllers/{config_name}.yaml")
        law = config.build(model, predictor if config.cutting_coefficients else None)
        home = getattr(model, "home", np.zeros(n))
        states = [(0.0, MeasuredState(home + e, de), JointReference(home, np.zeros(n), np.zeros(n))) for e, de in steps]
        law.reset(states[0][1])
        return (f"{config.kind} law.compute, {label}", per_call_us(law.compute, states, 10), None)

    zero_load = lambda t, q, qd: np.zeros(n)  # noqa: E731
    models = [("decoupled model", Decoupled(n))]
    try:
        from millbot_dynamics import load_robot

        models.append(("pinocchio robot8", load_robot("robot8")))
    except Exception as exc:  # the bench still reports what it can
        reference_note = (reference_note or "") + f"\nrobot8 unavailable: {exc}"
    for label, model in models:
        rows.append(law_rows(label, model, "fuzzy", zero_load))
        rows.append(law_rows(label + ", Q̂ callable", model, "pd1", zero_load))

    base = rows[0][1]
    print(f"8-joint control step, Table 6 domains, {STEPS} input vectors (e, ė within ±1.3 × domain)")
    print(f"{'implementation':60s} {'µs/step':>10s} {'× ours':>9s} {'max |Δu|/u_half':>16s}")
    for name, us, deviation in rows:
        dev = "" if deviation is None else f"{deviation:.2e}"
        print(f"{name:60s} {us:10.1f} {us / base:9.1f} {dev:>16s}")
    if reference_note:
        print(reference_note)
    if args.json:
        print(json.dumps([{"implementation": r[0], "us_per_step": r[1], "max_deviation": r[2]} for r in rows]))


if __name__ == "__main__":
    main()
