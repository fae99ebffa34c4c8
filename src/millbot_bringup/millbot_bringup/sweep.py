"""`millbot sweep`: one base scenario run at many points of a grid (or a list) over scenario keys, in parallel.

A sweep file::

    sweep:
      scenario: seed000_fuzzy            # base scenario: a name in config/scenarios or a file
      duration: 2.0                      # optional, for every point
      grid:                              # every combination of these values (the `--set` keys)
        control_rate: [1000, 4000, 16000]
        controller_overrides.controller.u_scale: [1, 3, 5]
      points: [{control_rate: 2000}]     # optional: more points, besides (or instead of) the grid
      heatmap: {x: control_rate, y: controller_overrides.controller.u_scale, value: tool_rms_mm}  # optional

Every point is validated like ``millbot sim --set`` before anything runs (a bad key, an empty axis, a wrong type
or a point that fails validation is a ``SweepError`` naming the key and the point). Each point is one
``millbot sim`` (one process per point on the local cores, or a task on a Ray cluster), writing
``<out>/points/<point>/bag``; its row of ``sweep.csv`` holds the `millbot compare` metrics, computed from the
bag. A point whose complete bag already holds the same settings is not run again (resume). A point that
fails is reported with its error and does not stop the others; Ctrl-C stops the running points (their
partial output is removed) and keeps the finished ones.
"""

from __future__ import annotations

import contextlib
import csv
import ctypes
import hashlib
import itertools
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402

from millbot_common.parameters import ParameterError  # noqa: E402

from .bag_reader import bag_problems, yaml_custom_data  # noqa: E402
from .bag_types import COMPLETE_KEY, RUN_INFO_KEY, BagError  # noqa: E402
from .compare import bag_metrics  # noqa: E402
from .scenario import load_scenario, parse_setting  # noqa: E402

SWEEP_KEYS = ("scenario", "duration", "grid", "points", "heatmap")
METRICS = (
    "tool_rms_mm",
    "tool_max_mm",
    "tool_orientation_rms_rad",
    "settling_time_s",
    "joint_error_max",
    "torque_peak_max",
)
GRACE_S = 10.0


class SweepError(ParameterError):
    """A sweep file is malformed or one of its points does not validate; the message names the key and point."""


@dataclass(frozen=True, eq=False)
class Point:
    """One run of the sweep: its ``--set`` settings (in key order) and its directory name."""

    values: tuple[tuple[str, Any], ...]

    @property
    def settings(self) -> tuple[str, ...]:
        """The ``--set KEY=VALUE`` strings of the point."""
        return tuple(f"{key}={_yaml_value(value)}" for key, value in self.values)

    @property
    def name(self) -> str:
        """Directory name: the last part of each key with its value, and a digest of the full settings."""
        label = "_".join(f"{key.rsplit('.', 1)[-1]}={_yaml_value(value)}" for key, value in self.values)
        digest = hashlib.sha1("\n".join(self.settings).encode()).hexdigest()[:8]
        return f"{re.sub(r'[^A-Za-z0-9_.=-]+', '-', label)[:80]}-{digest}"


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: base scenario, duration (None: the scenario's), points, keys and heat-map axes."""

    source: str
    scenario: str
    duration: float | None
    points: tuple[Point, ...]
    keys: tuple[str, ...]
    heatmap: tuple[str, str, str] | None  # (x key, y key, metric)


@dataclass
class Outcome:
    """What became of one point: 'done', 'skipped' (resumed), 'failed' (with the error) or 'stopped'."""

    point: Point
    status: str
    error: str = ""
    wall_s: float = math.nan
    row: dict[str, float] | None = None


def _yaml_value(value: Any) -> str:
    """A value as one line of YAML that ``parse_setting`` reads back equal."""
    return yaml.safe_dump(value, default_flow_style=True, width=10**6).strip().removesuffix("...").strip()


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file: every point must load as a scenario (``SweepError`` otherwise)."""
    source = str(path)
    try:
        raw = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise SweepError(f"{source}: cannot read the sweep file ({exc.strerror})") from exc
    except yaml.YAMLError as exc:
        raise SweepError(f"{source}: not valid YAML: {exc}") from exc
    if not isinstance(raw, dict) or not isinstance(raw.get("sweep"), dict):
        raise SweepError(f"{source}: the file must have a top-level 'sweep' mapping")
    data = raw["sweep"]
    unknown = sorted(set(data) - set(SWEEP_KEYS))
    if unknown:
        raise SweepError(f"{source}: key 'sweep.{unknown[0]}': unknown key (known: {list(SWEEP_KEYS)})")
    scenario = data.get("scenario")
    if not isinstance(scenario, str) or not scenario:
        raise SweepError(f"{source}: key 'sweep.scenario': the base scenario (a name or a file) is required")
    duration = data.get("duration")
    if duration is not None and (
        isinstance(duration, bool) or not isinstance(duration, (int, float)) or not duration > 0
    ):
        raise SweepError(f"{source}: key 'sweep.duration': must be a number > 0, got {duration!r}")
    points = _grid_points(source, data.get("grid") or {}) + _listed_points(source, data.get("points") or [])
    if not points:
        raise SweepError(f"{source}: the sweep has no points (give 'sweep.grid' or 'sweep.points')")
    seen: dict[tuple[str, ...], int] = {}
    for i, point in enumerate(points):
        if point.settings in seen:
            raise SweepError(f"{source}: point {i} ({' '.join(point.settings)}) repeats point {seen[point.settings]}")
        seen[point.settings] = i
    if scenario.endswith(".yaml") and not Path(scenario).is_absolute() and (Path(source).parent / scenario).is_file():
        scenario = str(Path(source).parent / scenario)  # a base file next to the sweep file
    overrides = {"duration": float(duration)} if duration is not None else None
    for i, point in enumerate(points):
        try:
            load_scenario(scenario, overrides, point.settings)
        except (ParameterError, ValueError, OSError) as exc:
            raise SweepError(f"{source}: point {i} ({' '.join(point.settings)}): {exc}") from exc
    keys = tuple(dict.fromkeys(key for point in points for key, _ in point.values))
    return Sweep(
        source,
        scenario,
        None if duration is None else float(duration),
        tuple(points),
        keys,
        _heatmap(source, data.get("heatmap"), keys, data.get("grid") or {}),
    )


def _check_key(source: str, where: str, key: Any) -> str:
    if not isinstance(key, str):
        raise SweepError(f"{source}: {where}: a key must be a string, got {key!r}")
    try:
        parse_setting(f"{key}=0")
    except ParameterError as exc:
        raise SweepError(f"{source}: {where} '{key}': {str(exc).split(': ', 1)[1]}") from exc
    return key


def _grid_points(source: str, grid: Any) -> list[Point]:
    if not isinstance(grid, dict):
        raise SweepError(f"{source}: key 'sweep.grid': must be a mapping of keys to lists of values")
    axes = []
    for key, values in grid.items():
        _check_key(source, "key 'sweep.grid'", key)
        if not isinstance(values, list):
            raise SweepError(f"{source}: key 'sweep.grid.{key}': must be a list of values, got {values!r}")
        if not values:
            raise SweepError(f"{source}: key 'sweep.grid.{key}': empty axis")
        axes.append([(key, value) for value in values])
    return [Point(tuple(combination)) for combination in itertools.product(*axes)] if axes else []


def _listed_points(source: str, listed: Any) -> list[Point]:
    if not isinstance(listed, list):
        raise SweepError(f"{source}: key 'sweep.points': must be a list of mappings")
    points = []
    for i, entry in enumerate(listed):
        if not isinstance(entry, dict) or not entry:
            raise SweepError(f"{source}: key 'sweep.points[{i}]': must be a non-empty mapping of keys to values")
        points.append(
            Point(tuple((_check_key(source, f"key 'sweep.points[{i}]'", key), value) for key, value in entry.items()))
        )
    return points


def _heatmap(source: str, spec: Any, keys: tuple[str, ...], grid: dict) -> tuple[str, str, str] | None:
    if spec is None:
        axes = [key for key in grid if len(grid[key]) > 1]
        return (axes[0], axes[1], "tool_rms_mm") if len(axes) >= 2 else None
    if not isinstance(spec, dict) or set(spec) - {"x", "y", "value"} or not {"x", "y"} <= set(spec):
        raise SweepError(f"{source}: key 'sweep.heatmap': must be {{x: KEY, y: KEY, value: METRIC}} (value optional)")
    for axis in ("x", "y"):
        if spec[axis] not in keys:
            raise SweepError(
                f"{source}: key 'sweep.heatmap.{axis}': '{spec[axis]}' is not a key of the sweep ({list(keys)})"
            )
    value = spec.get("value", "tool_rms_mm")
    if value not in METRICS:
        raise SweepError(f"{source}: key 'sweep.heatmap.value': unknown metric {value!r} (known: {list(METRICS)})")
    return spec["x"], spec["y"], value


# ------------------------------------------------------------------------------------------------ running


def point_row(bag: Path) -> dict[str, float]:
    """The `millbot compare` metrics of one point's bag (``compare.bag_metrics``: read window by window)."""
    m = bag_metrics(bag, bag.parent.name)
    return {
        "tool_rms_mm": 1e3 * m.tool_position_error_rms_m,
        "tool_max_mm": 1e3 * m.tool_position_error_max_m,
        "tool_orientation_rms_rad": m.tool_orientation_error_rms_rad,
        "settling_time_s": m.settling_time_s,
        "joint_error_max": float(np.max(m.position_error_max)),
        "torque_peak_max": float(np.max(m.torque_peak)),
    }


def _finished(bag: Path, point: Point) -> bool:
    """The point's bag is complete and holds the point's settings (then it is not run again)."""
    try:
        if bag_problems(bag):
            return False
        metadata = yaml_custom_data(bag)  # the writer marks the bag complete and stores run_info on closing it
        run_info = yaml.safe_load(metadata.get(RUN_INFO_KEY, "")) or {}
    except (BagError, OSError, yaml.YAMLError):
        return False
    return metadata.get(COMPLETE_KEY) == "true" and run_info.get("settings") == list(point.settings)


def sim_command(sweep: Sweep, point: Point, out: Path) -> list[str]:
    """The `millbot sim` command line of one point."""
    command = [sys.executable, "-m", "millbot_bringup.cli", "sim", sweep.scenario, "-o", str(out)]
    if sweep.duration is not None:
        command += ["--duration", repr(sweep.duration)]
    for setting in point.settings:
        command += ["--set", setting]
    return command


def simulate_point(scenario: str, duration: float | None, settings: tuple[str, ...]) -> tuple[dict[str, bytes], float]:
    """Run one point in this process: its bag's files (name → bytes) and the wall time; the task a Ray worker runs."""
    from .simulation import simulate_to_bag

    started = time.monotonic()
    loaded = load_scenario(scenario, None if duration is None else {"duration": duration}, settings)
    with tempfile.TemporaryDirectory(prefix="millbot-sweep-") as tmp:
        bag = simulate_to_bag(loaded, Path(tmp) / "bag").bag
        return {f.name: f.read_bytes() for f in sorted(bag.iterdir())}, time.monotonic() - started


def _die_with_parent() -> None:
    """In the child before exec: SIGTERM when the sweep process dies, even by SIGKILL (Linux prctl PR_SET_PDEATHSIG)."""
    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)


@contextlib.contextmanager
def _sigint_deferred():
    """A Ctrl-C that lands while a point is being started takes effect once the point is registered for `_stop` (one
    that landed inside Popen left the point's log and process unknown to the cleanup). Main thread only."""
    received: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, _frame: received.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if received:
            signal.raise_signal(
                signal.SIGINT
            )  # now handled as the caller's handler says (KeyboardInterrupt by default)


class _Progress:
    """One status line on stderr: points done / total, failures, elapsed."""

    def __init__(self, total: int, quiet: bool) -> None:
        self.total, self.quiet, self.started = total, quiet, time.monotonic()

    def show(self, outcomes: dict[Point, Outcome]) -> None:
        if self.quiet:
            return
        done = sum(o.status in ("done", "skipped") for o in outcomes.values())
        failed = sum(o.status == "failed" for o in outcomes.values())
        filled = int(30 * (done + failed) / self.total)
        print(
            f"\rsweep: [{'#' * filled}{' ' * (30 - filled)}] {done + failed}/{self.total} points"
            f"{f', {failed} failed' if failed else ''} ({time.monotonic() - self.started:.0f} s)",
            end="",
            file=sys.stderr,
            flush=True,
        )


def run_sweep(
    sweep: Sweep, out: Path, workers: int | None = None, ray_address: str | None = None, quiet: bool = False
) -> list[Outcome]:
    """Run every point not already finished (local processes, or Ray tasks at ``ray_address``), then write
    ``sweep.csv`` and the heat map; returns one Outcome per point, in the sweep's order."""
    points_dir = out / "points"
    points_dir.mkdir(parents=True, exist_ok=True)
    for stale in points_dir.glob("*.partial*"):  # left by a killed sweep
        shutil.rmtree(stale, ignore_errors=True)
    outcomes: dict[Point, Outcome] = {}
    todo = []
    for point in sweep.points:
        if _finished(points_dir / point.name / "bag", point):
            outcomes[point] = Outcome(point, "skipped")
        else:
            shutil.rmtree(points_dir / point.name, ignore_errors=True)
            todo.append(point)
    progress = _Progress(len(sweep.points), quiet)
    progress.show(outcomes)
    try:
        if ray_address is None:
            _run_local(sweep, todo, points_dir, workers or os.cpu_count() or 1, outcomes, progress)
        else:
            _run_ray(sweep, todo, points_dir, ray_address, outcomes, progress)
    finally:
        for point in todo:
            outcomes.setdefault(point, Outcome(point, "stopped"))
        for outcome in outcomes.values():
            if outcome.status in ("done", "skipped"):
                outcome.row = point_row(points_dir / outcome.point.name / "bag")
        ordered = [outcomes[p] for p in sweep.points]
        write_table(sweep, ordered, out / "sweep.csv")
        if not quiet:
            print(file=sys.stderr)
    if sweep.heatmap is not None:
        heatmap_figure(sweep, ordered, out / f"heatmap_{sweep.heatmap[2]}.png")
    return ordered


def _run_local(
    sweep: Sweep, todo: list[Point], points_dir: Path, workers: int, outcomes: dict[Point, Outcome], progress: _Progress
) -> None:
    """One `millbot sim` process per point, at most ``workers`` at once; Ctrl-C stops them all."""
    pending, running = list(todo), {}
    try:
        while pending or running:
            while pending and len(running) < workers:
                with _sigint_deferred():
                    point = pending.pop(0)
                    partial = points_dir / f"{point.name}.partial"
                    log = open(points_dir / f"{point.name}.partial.log", "w+")
                    child = subprocess.Popen(
                        sim_command(sweep, point, partial),
                        stdout=log,
                        stderr=subprocess.STDOUT,
                        start_new_session=True,  # its own group: Ctrl-C here stops it through us
                        preexec_fn=_die_with_parent,
                    )
                    running[point] = (child, log, time.monotonic())
            time.sleep(0.05)
            for point, (child, log, started) in list(running.items()):
                if child.poll() is None:
                    continue
                del running[point]
                log.seek(0)
                text = log.read()
                log.close()
                os.unlink(log.name)
                partial = points_dir / f"{point.name}.partial"
                if child.returncode == 0:
                    partial.rename(points_dir / point.name)
                    outcomes[point] = Outcome(point, "done", wall_s=time.monotonic() - started)
                else:
                    shutil.rmtree(partial, ignore_errors=True)
                    lines = [line for line in text.strip().splitlines() if line.strip()]
                    outcomes[point] = Outcome(
                        point, "failed", lines[-1] if lines else f"exit {child.returncode}", time.monotonic() - started
                    )
                progress.show(outcomes)
    finally:
        _stop(running, points_dir)


def _stop(running: dict, points_dir: Path) -> None:
    """SIGINT every running point's process group, SIGKILL after the grace period, remove their partial output."""
    for child, _, _ in running.values():
        with contextlib.suppress(ProcessLookupError):
            os.killpg(child.pid, signal.SIGINT)
    deadline = time.monotonic() + GRACE_S
    for point, (child, log, _) in running.items():
        try:
            child.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(child.pid, signal.SIGKILL)
            child.wait()
        log.close()
        os.unlink(log.name)
        shutil.rmtree(points_dir / f"{point.name}.partial", ignore_errors=True)


def _run_ray(
    sweep: Sweep, todo: list[Point], points_dir: Path, address: str, outcomes: dict[Point, Outcome], progress: _Progress
) -> None:
    """One Ray task per point on the cluster at ``address``; the driver writes the returned bags."""
    import ray

    ray.init(address=address, logging_level="ERROR", log_to_driver=False)
    try:
        task = ray.remote(simulate_point)
        refs = {task.remote(sweep.scenario, sweep.duration, point.settings): point for point in todo}
        try:
            while refs:
                ready, _ = ray.wait(list(refs), num_returns=1)
                point = refs.pop(ready[0])
                try:
                    files, seconds = ray.get(ready[0])
                except ray.exceptions.RayError as exc:
                    cause = str(getattr(exc, "cause", None) or exc).strip().splitlines()
                    outcomes[point] = Outcome(point, "failed", cause[-1] if cause else type(exc).__name__)
                else:
                    partial = points_dir / f"{point.name}.partial" / "bag"
                    partial.mkdir(parents=True)
                    for name, data in files.items():
                        (partial / name).write_bytes(data)
                    partial.parent.rename(points_dir / point.name)
                    outcomes[point] = Outcome(point, "done", wall_s=seconds)
                progress.show(outcomes)
        finally:
            for ref in refs:
                ray.cancel(ref, force=True)
    finally:
        ray.shutdown()


# ------------------------------------------------------------------------------------------------ outputs


def write_table(sweep: Sweep, outcomes: Sequence[Outcome], path: Path) -> Path:
    """sweep.csv: one row per point (its keys, status, error, wall time and metrics)."""
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["point", *sweep.keys, "status", "error", "wall_s", *METRICS])
        for o in outcomes:
            values = dict(o.point.values)
            writer.writerow(
                [
                    o.point.name,
                    *(_yaml_value(values[k]) if k in values else "" for k in sweep.keys),
                    o.status,
                    o.error,
                    "" if math.isnan(o.wall_s) else f"{o.wall_s:.2f}",
                    *(f"{o.row[m]:.6g}" if o.row else "" for m in METRICS),
                ]
            )
    return path


def heatmap_figure(sweep: Sweep, outcomes: Sequence[Outcome], path: Path) -> Path:
    """Heat map of one metric over two keys of the sweep (log axes and colour where the values span > 10×)."""
    assert sweep.heatmap is not None
    x_key, y_key, metric = sweep.heatmap
    cells = {}
    for o in outcomes:
        values = dict(o.point.values)
        if o.row and x_key in values and y_key in values:
            cells[(values[x_key], values[y_key])] = o.row[metric]
    xs = sorted({x for x, _ in cells}, key=_order_key)
    ys = sorted({y for _, y in cells}, key=_order_key)
    grid = np.full((len(ys), len(xs)), np.nan)
    for (x, y), value in cells.items():
        grid[ys.index(y), xs.index(x)] = value
    figure, axis = plt.subplots(figsize=(1.6 + 1.3 * max(len(xs), 2), 1.4 + 0.9 * max(len(ys), 2)))
    finite = grid[np.isfinite(grid) & (grid > 0)]
    logarithmic = finite.size and finite.max() > 10 * finite.min()
    shown = np.log10(grid) if logarithmic else grid
    image = axis.imshow(shown, origin="lower", aspect="auto", cmap="viridis")
    for (i, j), value in np.ndenumerate(grid):
        if np.isfinite(value):
            axis.text(j, i, f"{value:.3g}", ha="center", va="center", color="white", fontsize=8)
    axis.set_xticks(range(len(xs)), [_yaml_value(x) for x in xs])
    axis.set_yticks(range(len(ys)), [_yaml_value(y) for y in ys])
    axis.set(xlabel=x_key, ylabel=y_key, title=f"{metric} ({Path(sweep.scenario).stem})")
    figure.colorbar(image, ax=axis, label=f"log10 {metric}" if logarithmic else metric)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
    return path


def _order_key(value: Any) -> tuple[int, Any]:
    return (0, float(value)) if isinstance(value, (int, float)) and not isinstance(value, bool) else (1, str(value))
