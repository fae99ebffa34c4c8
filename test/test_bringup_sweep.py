"""`millbot sweep`: local pool = separate `millbot sim` runs, the same rows on a loopback Ray cluster, resume after a
stop, bad sweep files refused before anything runs, a failing point reported without stopping the others."""

from __future__ import annotations

import csv
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest
import yaml

from millbot_bringup.bag_reader import raw_messages
from millbot_bringup.cli import main as millbot
from millbot_bringup.sweep import load_sweep
from rosproc import Namespace, _die_with_parent, alive, child_pids, group_members

ROOT = Path(__file__).resolve().parents[1]
FOUR_POINTS = {
    "scenario": "seed000_pd1",
    "duration": 0.05,
    "grid": {"control_rate": [1000, 2000], "cutting.coefficients": ["case1", "case2"]},
}
METRIC_COLUMNS = (
    "tool_rms_mm",
    "tool_max_mm",
    "tool_orientation_rms_rad",
    "settling_time_s",
    "joint_error_max",
    "torque_peak_max",
)


def _write(path: Path, sweep: dict) -> Path:
    path.write_text(yaml.safe_dump({"sweep": sweep}, sort_keys=False))
    return path


def _rows(out: Path) -> dict[str, dict[str, str]]:
    with (out / "sweep.csv").open() as handle:
        return {row["point"]: row for row in csv.DictReader(handle)}


def _env() -> dict[str, str]:
    return {**os.environ, "RAY_USAGE_STATS_ENABLED": "0"}


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    """The four-point sweep on the local pool (two workers)."""
    tmp = tmp_path_factory.mktemp("sweep")
    sweep_file = _write(tmp / "four.yaml", FOUR_POINTS)
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "millbot_bringup.cli",
            "sweep",
            str(sweep_file),
            "-o",
            str(tmp / "out"),
            "--workers",
            "2",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    return sweep_file, tmp / "out"


def test_a_local_sweep_equals_the_same_millbot_sim_runs(local_sweep, tmp_path):
    sweep_file, out = local_sweep
    sweep = load_sweep(sweep_file)
    assert len(sweep.points) == 4 and set(_rows(out)) == {p.name for p in sweep.points}
    for point in sweep.points:
        reference = tmp_path / point.name
        argv = ["sim", "seed000_pd1", "--duration", "0.05", "-o", str(reference)]
        for setting in point.settings:
            argv += ["--set", setting]
        assert millbot(argv) == 0
        assert raw_messages(out / "points" / point.name / "bag") == raw_messages(reference / "bag"), point.name
    rows = _rows(out)
    assert all(row["status"] == "done" for row in rows.values())
    case2 = [float(row["tool_rms_mm"]) for row in rows.values() if row["cutting.coefficients"] == "case2"]
    case1 = [float(row["tool_rms_mm"]) for row in rows.values() if row["cutting.coefficients"] == "case1"]
    assert min(case2) > 100 * max(case1)  # PD2 (wrong coefficients) tracks far worse than PD1
    assert (out / "heatmap_tool_rms_mm.png").stat().st_size > 0


def test_the_same_sweep_on_a_loopback_ray_cluster_gives_the_same_rows(local_sweep, tmp_path):
    """Head and one worker node inside a network namespace with only loopback (Ray then picks 127.0.0.1)."""
    sweep_file, local_out = local_sweep
    namespace, started = Namespace(), []
    address = "127.0.0.1:6391"
    ray_temp = Path(tempfile.mkdtemp(prefix="mbray", dir="/tmp"))  # Ray's socket paths must stay below 108 bytes
    try:

        def start(*argv: str, log: str) -> subprocess.Popen:
            handle = open(tmp_path / log, "w")
            process = subprocess.Popen(
                namespace.command(argv),
                stdout=handle,
                stderr=subprocess.STDOUT,
                env=_env(),
                start_new_session=True,
                preexec_fn=_die_with_parent,
            )
            started.append(process)
            return process

        ray = str(Path(sys.executable).parent / "ray")
        start(
            ray,
            "start",
            "--head",
            "--node-ip-address=127.0.0.1",
            "--port=6391",
            "--include-dashboard=false",
            "--disable-usage-stats",
            "--num-cpus=1",
            f"--temp-dir={ray_temp}",
            "--block",
            log="head.log",
        )
        deadline = time.monotonic() + 120
        while "Ray runtime started" not in (tmp_path / "head.log").read_text():
            assert time.monotonic() < deadline and started[0].poll() is None, (tmp_path / "head.log").read_text()
            time.sleep(0.5)
        start(ray, "start", f"--address={address}", "--num-cpus=1", "--block", log="worker.log")
        nodes = (
            "import ray; ray.init(address='%s', logging_level='ERROR'); print(sum(n['Alive'] for n in ray.nodes()))"
            % address
        )
        while namespace.run(sys.executable, "-c", nodes).strip() != "2":
            assert time.monotonic() < deadline, (tmp_path / "worker.log").read_text()
            time.sleep(1.0)
        out = tmp_path / "ray-out"
        done = subprocess.run(
            namespace.command(
                [
                    sys.executable,
                    "-m",
                    "millbot_bringup.cli",
                    "sweep",
                    str(sweep_file),
                    "-o",
                    str(out),
                    "--ray",
                    address,
                    "--quiet",
                ]
            ),
            capture_output=True,
            text=True,
            env=_env(),
            timeout=600,
        )
        assert done.returncode == 0, done.stderr
        ray_rows, rows = _rows(out), _rows(local_out)
        assert set(ray_rows) == set(rows)
        for point, row in rows.items():
            assert ray_rows[point]["status"] == "done"
            assert [ray_rows[point][c] for c in METRIC_COLUMNS] == [row[c] for c in METRIC_COLUMNS], point
            assert raw_messages(out / "points" / point / "bag") == raw_messages(local_out / "points" / point / "bag")
    finally:  # end the cluster by the process groups this test started (never a bare `ray stop`)
        for process in started:
            for sig in (signal.SIGTERM, signal.SIGKILL):
                if group_members(process.pid):
                    os.killpg(process.pid, sig)
                    deadline = time.monotonic() + 15
                    while group_members(process.pid) and time.monotonic() < deadline:
                        time.sleep(0.2)
            process.wait(timeout=10)
        namespace.close()
        shutil.rmtree(ray_temp, ignore_errors=True)
    assert not any(group_members(p.pid) for p in started)


def _interruptible_child() -> None:
    """Ctrl-C reaches the child even if pytest runs with SIGINT ignored (a background job of a non-interactive
    shell: Python then installs no KeyboardInterrupt handler, and the sweep ran to its end, exit 0)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    _die_with_parent()


def test_an_interrupted_sweep_keeps_its_finished_points_leaves_no_process_and_resumes(tmp_path):
    # the points after the first take seconds (4800 and 9600 steps), so the Ctrl-C lands while one runs
    sweep_file = _write(
        tmp_path / "three.yaml",
        {"scenario": "seed000_pd1", "duration": 0.3, "grid": {"control_rate": [1000, 16000, 32000]}},
    )
    out = tmp_path / "out"
    command = [
        sys.executable,
        "-m",
        "millbot_bringup.cli",
        "sweep",
        str(sweep_file),
        "-o",
        str(out),
        "--workers",
        "1",
        "--quiet",
    ]
    sweep = subprocess.Popen(
        command,
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_interruptible_child,
    )
    children: set[int] = set()

    def finished() -> list[Path]:
        return [p for p in (out / "points").iterdir() if ".partial" not in p.name] if (out / "points").exists() else []

    try:
        deadline = time.monotonic() + 300
        while not finished():
            assert time.monotonic() < deadline and sweep.poll() is None, (
                sweep.stderr.read() if sweep.poll() is not None else ""
            )
            children |= set(child_pids(sweep.pid))
            time.sleep(0.1)
        children |= set(child_pids(sweep.pid))
        os.killpg(sweep.pid, signal.SIGINT)  # Ctrl-C in the sweep's terminal
        assert sweep.wait(timeout=60) == 1
    finally:
        if sweep.poll() is None:
            os.killpg(sweep.pid, signal.SIGKILL)
            sweep.wait()
    assert children and not any(alive(pid) for pid in children)
    first = {name: row["status"] for name, row in _rows(out).items()}
    assert sorted(first.values()).count("done") >= 1 and "stopped" in first.values(), first
    assert not list((out / "points").glob("*.partial*"))
    finished = {p.name: (p / "bag").stat().st_mtime_ns for p in (out / "points").iterdir()}
    done = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    again = _rows(out)
    assert {name for name, row in again.items() if row["status"] == "skipped"} == set(finished)
    assert all(row["status"] in ("done", "skipped") for row in again.values())
    assert {name: (out / "points" / name / "bag").stat().st_mtime_ns for name in finished} == finished


def test_a_ctrl_c_while_a_point_starts_leaves_no_log_and_no_process(tmp_path, monkeypatch):
    """The Ctrl-C lands inside Popen (the CI failure: the point's .partial.log was never cleaned up)."""
    from millbot_bringup import sweep as sweep_module

    real_popen, started = subprocess.Popen, []

    def interrupted_popen(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)  # pending while the spawn is deferred, raised at once otherwise
        started.append(real_popen(*args, **kwargs))
        return started[-1]

    monkeypatch.setattr(sweep_module.subprocess, "Popen", interrupted_popen)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)  # even when pytest runs with SIGINT ignored
    try:
        sweep = load_sweep(
            _write(
                tmp_path / "one.yaml", {"scenario": "seed000_pd1", "duration": 0.3, "points": [{"control_rate": 1000}]}
            )
        )
        with pytest.raises(KeyboardInterrupt):
            sweep_module.run_sweep(sweep, tmp_path / "out", workers=1, quiet=True)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert not list((tmp_path / "out" / "points").iterdir())
    assert len(started) == 1 and started[0].poll() is not None  # started, then stopped by the deferred Ctrl-C


def test_a_failing_point_is_reported_and_the_others_run(tmp_path):
    sweep_file = _write(
        tmp_path / "fails.yaml",
        {
            "scenario": "seed000_pd1",
            "duration": 0.05,
            "points": [{"control_rate": 1000}, {"toolpath.source": "gcode", "toolpath.file": "missing.ngc"}],
        },
    )
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "millbot_bringup.cli", "sweep", str(sweep_file), "-o", str(out), "--quiet"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 1
    rows = list(_rows(out).values())
    assert [row["status"] for row in rows] == ["done", "failed"]
    assert "missing.ngc" in rows[1]["error"] and "missing.ngc" in done.stderr


BAD_SWEEPS = {  # name: (sweep mapping, expected message)
    "unknown_top_key": (
        {"scenario": "seed000_pd1", "grid": {"control_rate": [1000]}, "repeat": 2},
        r"key 'sweep\.repeat': unknown key",
    ),
    "unknown_scenario_key": (
        {"scenario": "seed000_pd1", "grid": {"control_rat": [1000]}},
        r"key 'sweep\.grid' 'control_rat': unknown key",
    ),
    "section_key": ({"scenario": "seed000_pd1", "grid": {"cutting": ["case2"]}}, r"'cutting' is a section"),
    "empty_axis": (
        {"scenario": "seed000_pd1", "grid": {"control_rate": []}},
        r"key 'sweep\.grid\.control_rate': empty axis",
    ),
    "axis_not_a_list": (
        {"scenario": "seed000_pd1", "grid": {"control_rate": 1000}},
        r"'sweep\.grid\.control_rate': must be a list",
    ),
    "wrong_type": (
        {"scenario": "seed000_pd1", "grid": {"control_rate": [1000, "fast"]}},
        r"point 1 \(control_rate=fast\): .*parameter 'control_rate' must be a finite number, got 'fast'",
    ),
    "bad_point": (
        {"scenario": "seed000_pd1", "points": [{"control_rate": 1000}, {"controller_overrides.controller.kp": [-1]}]},
        r"point 1 \(controller_overrides\.controller\.kp=\[-1\]\): .*controller\.kp",
    ),
    "duration": (
        {"scenario": "seed000_pd1", "duration": "long", "grid": {"control_rate": [1000]}},
        r"key 'sweep\.duration'",
    ),
    "no_points": ({"scenario": "seed000_pd1"}, r"the sweep has no points"),
    "repeated_point": (
        {"scenario": "seed000_pd1", "grid": {"control_rate": [1000]}, "points": [{"control_rate": 1000}]},
        r"point 1 \(control_rate=1000\) repeats point 0",
    ),
    "missing_scenario": (
        {"scenario": "nonexistent", "grid": {"control_rate": [1000]}},
        r"scenario 'nonexistent' not found",
    ),
    "heatmap_key": (
        {
            "scenario": "seed000_pd1",
            "grid": {"control_rate": [1000]},
            "heatmap": {"x": "control_rate", "y": "duration"},
        },
        r"key 'sweep\.heatmap\.y': 'duration' is not a key of the sweep",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_SWEEPS))
def test_a_bad_sweep_file_exits_2_naming_the_key_and_the_point_before_anything_runs(tmp_path, capsys, case):
    sweep, pattern = BAD_SWEEPS[case]
    out = tmp_path / "out"
    assert millbot(["sweep", str(_write(tmp_path / f"{case}.yaml", sweep)), "-o", str(out)]) == 2
    error = capsys.readouterr().err
    assert error.startswith("millbot sweep: error: ") and f"{case}.yaml" in error and re.search(pattern, error), error
    assert not out.exists()


def test_the_shipped_example_sweep_validates():
    sweep = load_sweep(ROOT / "config" / "sweeps" / "fuzzy_rate_domain.yaml")
    assert len(sweep.points) == 15 and sweep.heatmap == (
        "control_rate",
        "controller_overrides.controller.u_scale",
        "tool_rms_mm",
    )
