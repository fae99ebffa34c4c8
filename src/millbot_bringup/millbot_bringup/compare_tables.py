"""Tables of run metrics (no rclpy): summary.md (rounded, units in the cells) and summary.csv (SI, full precision)."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from millbot_common.units import MM_PER_M

from .compare_metrics import RunMetrics


def _number(value: float, digits: int = 4) -> str:
    return "—" if not math.isfinite(value) else f"{value:.{digits}g}"


def _run_rows(summary: Sequence[RunMetrics]) -> list[dict[str, str]]:
    rows = []
    for m in summary:
        row = {
            "run": m.label,
            "law": m.law,
            "complete": "yes" if m.complete else "no",
            "duration [s]": _number(m.duration_s),
            "samples": str(m.samples),
            "tool position RMS [mm]": _number(m.tool_position_error_rms_m * MM_PER_M),
            "tool position max [mm]": _number(m.tool_position_error_max_m * MM_PER_M),
            "tool orientation RMS [rad]": _number(m.tool_orientation_error_rms_rad),
            "tool orientation max [rad]": _number(m.tool_orientation_error_max_rad),
            "settling time [s]": _number(m.settling_time_s),
        }
        rows.append(row)
    return rows


def _joint_rows(summary: Sequence[RunMetrics]) -> list[dict[str, str]]:
    rows = []
    for m in summary:
        for j, (name, unit) in enumerate(zip(m.joint_names, m.joint_units)):
            torque_unit = "N" if unit == "m" else "N·m"
            rows.append(
                {
                    "run": m.label,
                    "joint": name,
                    "e RMS": f"{_number(m.position_error_rms[j])} {unit}",
                    "e max": f"{_number(m.position_error_max[j])} {unit}",
                    "τ peak": f"{_number(m.torque_peak[j])} {torque_unit}",
                    "τ RMS": f"{_number(m.torque_rms[j])} {torque_unit}",
                }
            )
    return rows


def _markdown_table(rows: list[dict[str, str]]) -> str:
    header = list(rows[0])
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row[key] for key in header) + " |" for row in rows]
    return "\n".join(lines)


def write_markdown(summary: Sequence[RunMetrics], path: Path, settling_threshold_m: float) -> Path:
    """summary.md: one table per run, one per run and joint."""
    text = (
        f"# millbot run comparison\n\nTool-path errors in the jig frame; settling time = first time after which "
        f"the tool position error stays below {settling_threshold_m * 1e6:g} µm (— = never).\n\n"
        f"{_markdown_table(_run_rows(summary))}\n\n## Joints\n\nJoint position error e = q − q_d; applied "
        f"joint torque τ.\n\n{_markdown_table(_joint_rows(summary))}\n"
    )
    path.write_text(text)
    return path


def write_csv(summary: Sequence[RunMetrics], path: Path) -> Path:
    """summary.csv: one row per run, SI numbers in full precision, units in the column names."""
    rows = []
    for m in summary:
        row: dict[str, object] = {
            "run": m.label,
            "bag": str(m.bag),
            "law": m.law,
            "complete": m.complete,
            "duration_s": m.duration_s,
            "samples": m.samples,
            "tool_position_error_rms_mm": m.tool_position_error_rms_m * MM_PER_M,
            "tool_position_error_max_mm": m.tool_position_error_max_m * MM_PER_M,
            "tool_orientation_error_rms_rad": m.tool_orientation_error_rms_rad,
            "tool_orientation_error_max_rad": m.tool_orientation_error_max_rad,
            "settling_time_s": m.settling_time_s,
        }
        for j, (name, unit) in enumerate(zip(m.joint_names, m.joint_units)):
            torque_unit = "N" if unit == "m" else "Nm"
            row[f"e_rms_{name}_{unit}"] = m.position_error_rms[j]
            row[f"e_max_{name}_{unit}"] = m.position_error_max[j]
            row[f"tau_peak_{name}_{torque_unit}"] = m.torque_peak[j]
            row[f"tau_rms_{name}_{torque_unit}"] = m.torque_rms[j]
        rows.append(row)
    columns = list(dict.fromkeys(key for row in rows for key in row))
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, restval="")
        writer.writeheader()
        writer.writerows(
            {k: (repr(float(v)) if isinstance(v, (float, np.floating)) else v) for k, v in row.items()} for row in rows
        )
    return path
