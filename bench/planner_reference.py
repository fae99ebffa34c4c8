#!/usr/bin/env python3
"""Planner results against saved ones: ``save DIR`` stores plan_run's arrays per case, ``compare DIR`` reports the
largest difference of every array (and of plan_info) to them (issue 14: speed-ups must not change the results).

Cases: the bench case (robot8, seed-000 pocket, fixed spin, 1 kHz) over its first 20 s and, with ``--whole``, all
of it; the default raster (planner defaults, whole path) on robot8 and robot6; every scenario in millbot_bringup's
config (their planner parameters, their durations). Saved per case: every array field of the Plan, the joint
trajectory (t, q, q̇, q̈), the condition numbers and plan_info (JSON), or the planner's error message.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any, Iterator

import numpy as np
from bench_planner import pocket_values


def cases(whole: bool) -> Iterator[tuple[str, dict[str, Any]]]:
    """(name, planner parameters) of every case."""
    from millbot_bringup.scenario import load_scenario
    from millbot_common.config_lookup import resolve_config
    from millbot_common.parameters import validate
    from millbot_planner.planner_config import PLANNER_SCHEMA

    yield "pocket_20s", pocket_values(20.0)
    if whole:
        yield "pocket_whole", pocket_values(0.0)
    for robot in ("robot8", "robot6"):
        yield f"raster_{robot}", validate(PLANNER_SCHEMA, {"robot": robot}, "planner_reference")
    for path in sorted(resolve_config("millbot_bringup", "default.yaml").parent.glob("*.yaml")):
        yield f"scenario_{path.stem}", load_scenario(str(path)).node_parameters["planner"]


def planned_arrays(values: dict[str, Any]) -> dict[str, np.ndarray]:
    """The arrays of plan_run(values) by name (plan.*, trajectory.*, condition, info), or its error message."""
    from millbot_dynamics import load_robot
    from millbot_planner.planning import plan_run

    try:
        run = plan_run(load_robot(values["robot"]), values)
    except ValueError as error:
        return {"error": np.array(f"{type(error).__name__}: {error}")}
    arrays = {
        f"plan.{f.name}": getattr(run.plan, f.name)
        for f in dataclasses.fields(run.plan)
        if isinstance(getattr(run.plan, f.name), np.ndarray)
    }
    arrays.update({f"trajectory.{name}": getattr(run.trajectory, name) for name in ("t", "q", "qd", "qdd")})
    arrays["condition"] = run.condition
    arrays["info"] = np.array(json.dumps(run.info.to_mapping(), sort_keys=True))
    arrays["metadata"] = np.array(json.dumps(run.plan.metadata, sort_keys=True, default=str))
    return arrays


def _numbers(value: Any) -> Iterator[float]:
    """The numbers of a JSON value, depth first."""
    if isinstance(value, dict):
        for key in sorted(value):
            yield from _numbers(value[key])
    elif isinstance(value, list):
        for item in value:
            yield from _numbers(item)
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        yield float(value)


def _skeleton(value: Any) -> Any:
    """The JSON value with every number replaced by 0 (what must be equal exactly)."""
    if isinstance(value, dict):
        return {key: _skeleton(item) for key, item in value.items()}
    if isinstance(value, list):
        return [_skeleton(item) for item in value]
    return 0 if isinstance(value, (int, float)) and not isinstance(value, bool) else value


def difference(old: np.ndarray, new: np.ndarray) -> str | float:
    """Largest absolute difference of two saved arrays (JSON strings: of their numbers), or what differs."""
    if old.dtype.kind == "U":
        if str(old) == str(new):
            return 0.0
        try:
            a, b = json.loads(str(old)), json.loads(str(new))
        except json.JSONDecodeError:
            return f"differs: {str(old)[:200]!r} → {str(new)[:200]!r}"
        x, y = list(_numbers(a)), list(_numbers(b))
        if _skeleton(a) != _skeleton(b) or len(x) != len(y):
            return "structure differs"
        return float(np.max(np.abs(np.subtract(x, y)), initial=0.0))
    if old.shape != new.shape:
        return f"shape {old.shape} → {new.shape}"
    if old.dtype == bool:
        return float(np.count_nonzero(old != new))
    return float(np.max(np.abs(old - new), initial=0.0))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("action", choices=("save", "compare"))
    p.add_argument("directory", type=Path)
    p.add_argument("--whole", action="store_true", help="also the whole pocket (447,711 samples)")
    p.add_argument("--only", default="", help="only the cases whose name contains this")
    args = p.parse_args()
    args.directory.mkdir(parents=True, exist_ok=True)
    worst = 0.0
    for name, values in cases(args.whole):
        if args.only not in name:
            continue
        arrays = planned_arrays(values)
        file = args.directory / f"{name}.npz"
        if args.action == "save":
            np.savez(file, **arrays)
            print(f"{name}: saved {len(arrays)} arrays" + (f" ({arrays['error']})" if "error" in arrays else ""))
            continue
        with np.load(file) as saved:
            old = {key: saved[key] for key in saved.files}
        if set(old) != set(arrays):
            print(f"{name}: arrays differ: saved {sorted(old)}, now {sorted(arrays)}")
            worst = float("inf")
            continue
        diffs = {key: difference(old[key], arrays[key]) for key in sorted(old)}
        numeric = [d for d in diffs.values() if isinstance(d, float)]
        worst = max([worst, *numeric] + [float("inf")] * (len(diffs) - len(numeric)))
        largest = max(diffs, key=lambda k: diffs[k] if isinstance(diffs[k], float) else float("inf"))
        identical = all(d == 0.0 for d in diffs.values())
        changed = ", ".join(
            f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in diffs.items() if v != 0.0
        )
        summary = "bit-identical" if identical else f"max difference {diffs[largest]} in {largest}; {changed}"
        print(f"{name}: {summary}")
    if args.action == "compare":
        print(f"largest difference over all cases: {worst:.3g}")
    return 0 if worst <= 1e-12 else 1


if __name__ == "__main__":
    sys.exit(main())
