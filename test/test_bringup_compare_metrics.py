"""compare: metrics against closed forms (joint errors, tool-path error through joint 6 only, settling of
an exponential decay, torques), on two synthetic runs of different lengths and laws; the summary files
and figures; the desired trajectory from the plan equals the one from the commands."""

from __future__ import annotations

import csv
import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bringup_synthetic import make_run
from millbot_bringup import bagio, compare, compare_metrics, compare_tables, compare_traces
from millbot_dynamics import load_robot

DT = 1e-3
A6 = 0.256  # |a_6| of the DH table (config/robots/millbot.yaml): the tool point's distance from joint 6's axis
AMPLITUDE = 2e-3  # rad, sinusoidal error of joint 6 in run A
DECAY, TAU = 1e-3, 0.1  # rad, s: exponential error of joint 6 in run B
TORQUE = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])


def joint6(values: np.ndarray) -> np.ndarray:
    out = np.zeros((len(values), 6))
    out[:, 5] = values
    return out


def sine(t: np.ndarray) -> np.ndarray:
    return np.sin(2 * np.pi * 5.0 * t)


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("compare")
    run_a = make_run(
        "runA",
        duration=1.001,
        law="fuzzy",
        error=lambda t: joint6(AMPLITUDE * sine(t)),
        effort=lambda t: np.outer(np.cos(2 * np.pi * 5.0 * t), TORQUE),
    )
    run_b = make_run(
        "runB",
        duration=0.7,
        law="id_pid",
        error=lambda t: joint6(DECAY * np.exp(-t / TAU)),
        effort=lambda t: -np.tile(TORQUE, (len(t), 1)),
    )
    paths = [bagio.write_run(root / "runA", run_a), bagio.write_run(root / "runB", run_b)]
    return root, paths


@pytest.fixture(scope="module")
def summary(bags):
    root, paths = bags
    return compare.compare_runs(paths, root / "out")


def test_joint6_geometry_assumed_by_the_closed_forms():
    """Turning θ6 by δ moves the tool point on a circle of radius |a_6| and turns the tool by δ."""
    robot = load_robot("robot6")
    q = robot.home
    for delta in (1e-4, 0.3):
        moved = robot.tool_pose_in_jig(q + joint6(np.array([delta]))[0])
        base = robot.tool_pose_in_jig(q)
        assert np.linalg.norm(moved[:3, 3] - base[:3, 3]) == pytest.approx(2 * A6 * math.sin(delta / 2), rel=1e-9)
        assert compare_metrics.orientation_error(moved[None, :3, :3], base[None, :3, :3])[0] == pytest.approx(
            delta, rel=1e-9
        )


def test_metrics_of_a_sinusoidal_joint6_error(summary):
    a = summary.runs[0]
    n = 1001  # t_k = 0 … 1.0 s: five periods of 5 Hz plus the last sample, where sin = 0
    assert a.label == "runA (fuzzy)" and a.law == "fuzzy" and a.samples == n and a.complete
    assert a.duration_s == pytest.approx(1.0)
    assert a.position_error_rms[5] == pytest.approx(AMPLITUDE * math.sqrt(500 / n), rel=1e-9)
    assert a.position_error_max[5] == pytest.approx(AMPLITUDE, rel=1e-12)
    assert np.all(a.position_error_rms[:5] == 0) and np.all(a.position_error_max[:5] == 0)
    chord = 2 * A6 * np.abs(np.sin(AMPLITUDE * sine(np.arange(n) * DT) / 2))  # closed form per sample
    assert a.tool_position_error_max_m == pytest.approx(2 * A6 * math.sin(AMPLITUDE / 2), rel=1e-7)
    assert a.tool_position_error_rms_m == pytest.approx(np.sqrt(np.mean(chord**2)), rel=1e-7)
    assert a.tool_orientation_error_max_rad == pytest.approx(AMPLITUDE, rel=1e-7)
    assert a.tool_orientation_error_rms_rad == pytest.approx(AMPLITUDE * math.sqrt(500 / n), rel=1e-7)
    assert a.settling_time_s == pytest.approx(1.0, abs=1e-12)  # above 10 µm again and again; below only at the end
    # applied effort = τ of the previous period: samples 1..1000 carry τ(t_0..t_999), five whole periods
    assert a.torque_peak == pytest.approx(TORQUE, rel=1e-12)
    assert a.torque_rms == pytest.approx(TORQUE / math.sqrt(2), rel=1e-12)


def test_metrics_and_settling_time_of_an_exponentially_decaying_error(summary):
    b = summary.runs[1]
    n = 700
    assert b.label == "runB (id_pid)" and b.samples == n
    r = math.exp(-2 * DT / TAU)
    assert b.position_error_rms[5] == pytest.approx(DECAY * math.sqrt((1 - r**n) / (1 - r) / n), rel=1e-9)
    assert b.position_error_max[5] == pytest.approx(DECAY, rel=1e-12)
    assert b.tool_position_error_max_m == pytest.approx(2 * A6 * math.sin(DECAY / 2), rel=1e-7)
    # ‖e‖ = 2|a6| sin(δ/2) < 10 µm  ⇔  t > τ ln(D / δ*), δ* = 2 asin(10 µm / 2|a6|); first sample after that
    crossing = TAU * math.log(DECAY / (2 * math.asin(10e-6 / (2 * A6))))
    assert b.settling_time_s == pytest.approx((math.floor(crossing / DT) + 1) * DT, abs=1e-12)
    assert b.torque_peak == pytest.approx(TORQUE) and b.torque_rms == pytest.approx(TORQUE)


def test_summary_files_hold_the_same_numbers(summary, bags):
    root, _ = bags
    out = root / "out"
    with (out / "summary.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [row["run"] for row in rows] == ["runA (fuzzy)", "runB (id_pid)"]
    for row, m in zip(rows, summary.runs):
        assert float(row["tool_position_error_max_mm"]) == m.tool_position_error_max_m * 1e3
        assert float(row["e_rms_joint_6_rad"]) == m.position_error_rms[5]
        assert float(row["tau_peak_joint_3_Nm"]) == m.torque_peak[2]
        assert float(row["settling_time_s"]) == m.settling_time_s or math.isnan(m.settling_time_s)
    text = (out / "summary.md").read_text()
    assert "| runB (id_pid) | id_pid | yes | 0.699 | 700 |" in text
    assert f"| runA (fuzzy) | joint_6 | {compare_tables._number(summary.runs[0].position_error_rms[5])} rad |" in text
    assert "below 10 µm" in text


def test_every_figure_is_written_as_png(summary, bags):
    root, _ = bags
    names = {p.name for p in summary.files}
    assert names == {
        "summary.md",
        "summary.csv",
        "joint_position_errors.png",
        "tool_path_error.png",
        "tool_path.png",
        "joint_torques.png",
        "cutting_wrench.png",
        "joint_trajectories.png",
        "joint_trajectories_runB.png",
        "memberships_runA.png",
    }  # two plans (different lengths); one fuzzy run
    for path in summary.files:
        assert path.parent == root / "out" and path.is_file()
        if path.suffix == ".png":
            assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 20_000


def test_desired_from_the_commands_or_from_a_coarse_plan_gives_the_same_metrics(bags, summary):
    """Second evaluation method: q_d matched by stamp from /millbot/command; and a plan 10× coarser
    (cubic Hermite interpolation) — both must give the numbers of the full-rate plan."""
    root, paths = bags
    run = bagio.read_run(paths[1])
    no_plan = dataclasses.replace(run, trajectory=None)
    plan = run.trajectory
    coarse = dataclasses.replace(
        run, trajectory=bagio.Trajectory(plan.joint_names, plan.t[::10], plan.q[::10], plan.qd[::10], plan.qdd[::10])
    )
    reference = summary.runs[1]
    for variant in (no_plan, coarse):
        got = compare_metrics.metrics(compare_metrics.analyse_run(variant, "b"))
        mask = slice(None) if variant is no_plan else slice(0, 691)  # the coarse plan ends at t = 0.69 s
        assert got.samples == len(run.t[mask])
        assert got.position_error_max == pytest.approx(reference.position_error_max, rel=1e-9, abs=1e-13)
        assert got.tool_position_error_max_m == pytest.approx(reference.tool_position_error_max_m, rel=1e-8)
        assert got.settling_time_s == pytest.approx(reference.settling_time_s, abs=1e-12)


def test_settling_time_definition():
    t = np.arange(6) * 0.5
    assert compare_metrics.settling_time(t, np.array([5, 5, 0.5, 2, 0.5, 0.1]), 1.0) == 2.0
    assert compare_metrics.settling_time(t, np.full(6, 0.1), 1.0) == 0.0
    assert math.isnan(compare_metrics.settling_time(t, np.array([0.1, 0.1, 0.1, 0.1, 0.1, 1.0]), 1.0))
    assert compare_metrics.settling_time(t + 10.0, np.array([5, 0.1, 0.1, 0.1, 0.1, 0.1]), 1.0) == 0.5  # from t[0]


def test_orientation_error_matches_the_rotation_angle():
    rng = np.random.default_rng(3)
    a = Rotation.random(50, random_state=rng)
    angles = np.concatenate([np.geomspace(1e-9, 1e-2, 25), rng.uniform(0.1, 3.1, 25)])
    b = a * Rotation.from_rotvec(angles[:, None] * Rotation.random(50, random_state=rng).apply([1.0, 0.0, 0.0]))
    got = compare_metrics.orientation_error(b.as_matrix(), a.as_matrix())
    assert got == pytest.approx(angles, rel=1e-6)


def _batch_envelope(t: np.ndarray, y: np.ndarray, max_points: int) -> tuple[np.ndarray, np.ndarray]:
    """The envelope written for a whole series at once (the reference): buckets of ⌈n / (max_points // 2)⌉."""
    n = len(t)
    if n <= max_points:
        return t, y
    size = math.ceil(n / (max_points // 2))
    buckets = math.ceil(n / size)
    padded = np.concatenate([y, np.full(buckets * size - n, y[-1])]).reshape(buckets, size)
    first = np.arange(buckets) * size
    index = np.unique(np.concatenate([[0, n - 1], first + padded.argmin(axis=1), first + padded.argmax(axis=1)]))
    return t[index[index < n]], y[index[index < n]]


def test_envelope_keeps_every_bucket_extreme():
    t = np.arange(100_000) * 1e-3
    y = np.sin(t) + (np.arange(100_000) == 54_321) * 5.0
    curve = compare_traces.Envelope(len(t), 2000, 1)
    curve.add(t, y[:, None])
    ((te, ye),) = curve.curves()
    assert len(te) <= 2002 and ye.max() == y.max() and ye.min() == y.min() and np.all(np.diff(te) > 0)


def test_the_envelope_of_a_series_in_pieces_is_the_envelope_of_the_whole():
    """Fed in random pieces, Envelope picks the very samples of the whole-series envelope (ties and NaN included)."""
    rng = np.random.default_rng(1)
    for trial in range(120):
        n, max_points = int(rng.integers(1, 20_000)), int(rng.integers(2, 3000))
        t, y = np.cumsum(rng.random(n)), rng.standard_normal((n, 3))
        y = np.round(y, 1) if trial % 3 == 0 else y
        y[rng.random(y.shape) < (0.01 if trial % 4 == 1 else 0.0)] = np.nan  # argmin/argmax pick the first NaN
        curve = compare_traces.Envelope(n, max_points, 3)
        cuts = np.sort(rng.integers(0, n, int(rng.integers(0, 6))))
        for a, b in zip(np.r_[0, cuts], np.r_[cuts, n]):
            curve.add(t[a:b], y[a:b])
        for j, (te, ye) in enumerate(curve.curves()):
            want_t, want_y = _batch_envelope(t, y[:, j], max_points)
            assert np.array_equal(te, want_t) and np.array_equal(ye, want_y, equal_nan=True), (n, max_points, j)


def test_labels_and_bad_input(bags, tmp_path):
    root, paths = bags
    runs = [bagio.read_run(paths[0])] * 2
    renamed = [tmp_path / "x y" / "runA", paths[0]]
    assert compare.run_labels(renamed, ["fuzzy", ""]) == ["x y/runA (fuzzy)", "compare0/runA"]
    assert compare.run_file_keys(renamed) == ["x-y-runA", "compare0-runA"]
    assert compare.run_file_keys([paths[0]] * 2) == ["compare0-runA-0", "compare0-runA-1"]  # same bag twice
    with pytest.raises(ValueError, match="at least one bag"):
        compare.compare_runs([], tmp_path)
    with pytest.raises(ValueError, match="settling_threshold_m"):
        compare.compare_runs(paths, tmp_path, settling_threshold_m=0.0)
    with pytest.raises(bagio.BagError, match="plan_info has no 'robot'"):
        compare_metrics.analyse_run(dataclasses.replace(runs[0], plan_info={}), "x")
    with pytest.raises(bagio.BagError, match="robot 'robot8' has joints .*platform_x_d.*/joint_states has"):
        compare_metrics.analyse_run(dataclasses.replace(runs[0], plan_info={"robot": "robot8"}), "x")
