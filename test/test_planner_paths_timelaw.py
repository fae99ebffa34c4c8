"""Time law: S-curve profile, feed accuracy, analytic derivatives vs finite differences, limits, frames, stops."""

import math
import time
from pathlib import Path

import numpy as np
import pytest

from millbot_cutting import seed000_setup
from millbot_planner.frames import vee
from millbot_planner.gcode import GCodeSettings, WorkOffset, read_gcode
from millbot_planner.generators import default_part, default_toolpath, line_path, pocket_corners, raster_path
from millbot_planner.profile import build_profile, transition_distance, transition_time
from millbot_planner.surfaces import Plane, drape
from millbot_planner.timelaw import CuttingData, MotionLimits, TimeLaw, TimeLawConfig, plan_time_law
from millbot_planner.toolpath import read_csv

SEED000 = seed000_setup()
SEED000_TABLE4 = CuttingData(SEED000.spindle_rpm, SEED000.tool.flutes, SEED000.cut.feed_per_tooth)

CONFIG = Path(__file__).resolve().parents[1] / "config" / "toolpaths"
ORIGIN = default_part().origin
DEFAULT = TimeLawConfig()
TIGHT = TimeLawConfig(limits=MotionLimits(max_acceleration=0.02, max_jerk=0.2))


@pytest.fixture(scope="module")
def plans():
    started = time.perf_counter()
    default = plan_time_law(default_toolpath(), DEFAULT)
    elapsed = time.perf_counter() - started
    out = {"default": default, "_default_seconds": elapsed}
    for name in ("square", "arc", "cam_pocket"):
        out[name] = plan_time_law(read_gcode(CONFIG / f"{name}.ngc"), DEFAULT)
    out["square_tight"] = plan_time_law(read_gcode(CONFIG / "square.ngc"), TIGHT)
    out["csv"] = plan_time_law(read_csv(CONFIG / "table1_example.csv"), DEFAULT)
    out["raster"] = plan_time_law(raster_path((0.01, 0.0), 0.03, 0.02, 0.005, default_part().surface), DEFAULT)
    return out


PLAN_NAMES = [
    ("default", DEFAULT),
    ("square", DEFAULT),
    ("arc", DEFAULT),
    ("cam_pocket", DEFAULT),
    ("square_tight", TIGHT),
    ("csv", DEFAULT),
    ("raster", DEFAULT),
]


def test_profile_rest_to_rest_matches_the_closed_form():
    accel, jerk, speed, length = 0.5, 4.0, 0.2, 0.3
    profile = build_profile(np.array([length]), np.array([speed]), np.array([accel]), jerk)
    t = np.linspace(0, profile.duration, 200001)
    s, v, a = profile.evaluate(t)
    assert s[-1] == pytest.approx(length, abs=1e-12) and abs(v[-1]) < 1e-12 and abs(a[-1]) < 1e-12
    assert v.max() == pytest.approx(speed, rel=1e-12)
    assert np.abs(a).max() <= accel * (1 + 1e-12)
    assert np.abs(np.diff(a) / np.diff(t)).max() <= jerk * (1 + 1e-6)
    ramp = transition_time(speed, accel, jerk)
    assert ramp == pytest.approx(speed / accel + accel / jerk)  # trapezoidal acceleration (Δv > A²/J)
    assert profile.duration == pytest.approx(
        2 * ramp + (length - 2 * transition_distance(0.0, speed, accel, jerk)) / speed
    )
    assert np.trapezoid(v, t) == pytest.approx(length, rel=1e-8)


def test_profile_respects_every_interval_limit_and_short_intervals():
    lengths = np.array([0.05, 0.001, 0.02, 0.0005, 0.03])
    limits = np.array([0.1, 0.02, 0.08, 0.05, 0.1])
    accels = np.array([0.5, 0.5, 0.1, 0.5, 0.5])
    profile = build_profile(lengths, limits, accels, 2.0)
    s, v, a = profile.evaluate(np.linspace(0, profile.duration, 100001))
    index = np.minimum(np.searchsorted(np.cumsum(lengths), s, side="right"), len(lengths) - 1)
    assert np.all(v <= limits[index] * (1 + 1e-9))
    assert np.all(np.abs(a) <= accels[index] * (1 + 1e-9) + 1e-12)
    single = build_profile(np.array([1e-4]), np.array([1.0]), np.array([1.0]), 10.0)
    peak = single.evaluate(np.array([single.duration / 2]))[1][0]
    assert 2 * transition_distance(0.0, peak, 1.0, 10.0) == pytest.approx(1e-4, rel=1e-9)


def test_feed_from_cutting_data():
    assert CuttingData().feed_speed == pytest.approx(800e-3 / 60)  # seed 004 Table 5: n Z S_z = 800 mm/min
    assert SEED000_TABLE4.spindle_speed_rpm == pytest.approx(498.2, abs=0.1)
    assert SEED000_TABLE4.feed_speed == pytest.approx(3.3e-3, rel=0.01)  # seed 000 Table 4: v_r = 3.3 mm/s
    plan = plan_time_law(line_path((0.0, 0.0), (0.02, 0.0), Plane(0.2)), TimeLawConfig(cutting=SEED000_TABLE4))
    assert plan.feed_speed.max() == pytest.approx(SEED000_TABLE4.feed_speed, rel=1e-12)


@pytest.mark.parametrize("name, config", PLAN_NAMES)
def test_derivatives_match_finite_differences(plans, name, config):
    plan = plans[name]
    dt = 1.0 / config.control_rate
    jerk = config.limits.max_jerk
    p, v, a, R = plan.position, plan.velocity, plan.acceleration, plan.rotation
    w, wd = plan.angular_velocity, plan.angular_acceleration
    assert np.abs((p[2:] - p[:-2]) / (2 * dt) - v[1:-1]).max() <= jerk * dt**2 / 6 + 1e-12
    assert np.abs((v[2:] - v[:-2]) / (2 * dt) - a[1:-1]).max() <= jerk * dt / 2 + 1e-12
    angular_jerk = np.abs(np.diff(wd, axis=0)).max() / dt  # not limited by the time law: measured
    omega_fd = vee(np.einsum("kij,klj->kil", R[2:] - R[:-2], R[1:-1])) / (2 * dt)
    assert np.abs(omega_fd - w[1:-1]).max() <= 1.5 * angular_jerk * dt**2 / 6 + 1e-9
    assert np.abs((w[2:] - w[:-2]) / (2 * dt) - wd[1:-1]).max() <= 1.5 * angular_jerk * dt / 2 + 1e-9
    assert np.allclose(np.linalg.norm(v, axis=1), plan.feed_speed, atol=1e-15)


@pytest.mark.parametrize("name, config", PLAN_NAMES)
def test_motion_limits_hold(plans, name, config):
    plan, limits = plans[name], config.limits
    dt = 1.0 / config.control_rate
    acceleration = np.linalg.norm(plan.acceleration, axis=1)
    assert acceleration.max() <= limits.max_acceleration * (1 + 1e-9)
    assert (np.linalg.norm(np.diff(plan.acceleration, axis=0), axis=1) / dt).max() <= limits.max_jerk * (1 + 1e-6)
    assert np.linalg.norm(plan.angular_velocity, axis=1).max() <= limits.max_angular_velocity * (1 + 1e-9)
    assert np.linalg.norm(plan.angular_acceleration, axis=1).max() <= limits.max_angular_acceleration * (1 + 1e-9)
    assert np.all(plan.feed_speed <= np.maximum(plan.programmed_feed, 0) * (1 + 1e-12) + 1e-15)
    for k in (0, -1):  # starts and ends at rest
        assert np.abs(plan.velocity[k]).max() < 1e-12 and np.abs(plan.acceleration[k]).max() < 1e-12
    assert np.allclose(np.diff(plan.t), dt) and plan.t[0] == 0.0


def test_tight_limits_are_reached(plans):
    plan = plans["square_tight"]
    assert np.linalg.norm(plan.acceleration, axis=1).max() > 0.5 * TIGHT.limits.max_acceleration
    jerk = np.linalg.norm(np.diff(plan.acceleration, axis=0), axis=1) * TIGHT.control_rate
    assert jerk.max() > 0.4 * TIGHT.limits.max_jerk


@pytest.mark.parametrize("name, config", PLAN_NAMES)
def test_rotations_are_proper_and_x_is_perpendicular_to_z(plans, name, config):
    R = plans[name].rotation
    assert np.abs(np.einsum("kji,kjl->kil", R, R) - np.eye(3)).max() < 1e-12
    assert np.abs(np.linalg.det(R) - 1).max() < 1e-12
    assert np.abs(np.einsum("ki,ki->k", R[:, :, 0], R[:, :, 2])).max() < 1e-14


def test_speed_equals_the_commanded_feed_on_straight_sides(plans):
    plan = plans["square"]
    local = (plan.position - ORIGIN) * 1e3
    corners = np.array([[-20, -20], [20, -20], [20, 20], [-20, 20]])
    far = np.min(np.linalg.norm(local[:, None, :2] - corners[None], axis=2), axis=1) > 3.0
    on_sides = far & plan.cutting & (np.abs(local[:, 2] + 0.2) < 1e-9)
    assert on_sides.sum() > 8000
    feed = 800e-3 / 60
    assert np.abs(plan.feed_speed[on_sides] - feed).max() <= 0.01 * feed
    assert np.allclose(plan.programmed_feed[on_sides], feed)
    default = plans["default"]
    xy = default.position[:, :2]
    corners = pocket_corners((0.0, 0.0), 0.13, 0.13, 0.015)
    away = default.cutting & (np.min(np.linalg.norm(xy[:, None] - corners[None], axis=2), axis=1) > 3e-3)
    assert away.sum() > 80000
    assert np.abs(default.feed_speed[away] - DEFAULT.cutting.feed_speed).max() <= 0.01 * DEFAULT.cutting.feed_speed


def test_square_plan_geometry(plans):
    plan = plans["square"]
    local = (plan.position - ORIGIN) * 1e3
    cut = plan.cutting & (np.abs(local[:, 2] + 0.2) < 1e-9)
    on_side = np.minimum(np.abs(np.abs(local[cut, 0]) - 20), np.abs(np.abs(local[cut, 1]) - 20))
    corner_distance = np.linalg.norm(np.abs(local[cut, :2]) - 20, axis=1)
    straight = corner_distance > 1.0
    assert on_side[straight].max() < 1e-9  # exactly on the programmed sides away from the corners
    tolerance_mm = DEFAULT.geometry.corner_tolerance * 1e3
    for cx, cy in [(20, -20), (20, 20), (-20, 20)]:
        nearest = np.linalg.norm(local[cut, :2] - [cx, cy], axis=1).min()
        assert nearest == pytest.approx(tolerance_mm, abs=2e-3)  # blend passes the corner at δ


def test_arc_plan_geometry_and_turn_in_place(plans):
    plan = plans["arc"]
    local = plan.position - ORIGIN
    radius = np.linalg.norm(local[:, :2] - [0.010, 0.0], axis=1)
    on_arc = plan.cutting & (np.abs(local[:, 2] + 0.0002) < 1e-12) & (np.abs(local[:, 0] + 0.005) > 0.002)
    assert on_arc.sum() > 1000
    assert np.abs(radius[on_arc] - 0.015).max() < 1e-6
    # the clockwise circle ends heading +y, the ccw circle starts heading −y: stop and turn by π about z
    still = np.linalg.norm(plan.velocity, axis=1) < 1e-15
    turning = still & (np.linalg.norm(plan.angular_velocity, axis=1) > 1e-9)
    assert turning.sum() > 100
    assert np.ptp(plan.position[turning], axis=0).max() < 1e-15
    angle = np.sum(plan.angular_velocity[turning, 2]) / DEFAULT.control_rate
    assert abs(angle) == pytest.approx(math.pi, rel=1e-3)


def test_cam_plan_dwell_rapids_and_spindle(plans):
    plan = plans["cam_pocket"]
    dt = 1.0 / DEFAULT.control_rate
    still = (np.linalg.norm(plan.velocity, axis=1) == 0) & (np.linalg.norm(plan.angular_velocity, axis=1) == 0)
    edges = np.diff(np.r_[0, still.astype(int), 0])
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    longest = int(np.argmax(ends - starts))
    assert (ends[longest] - starts[longest]) * dt >= 0.5 - 1e-9  # G4 P0.5
    assert np.allclose((plan.position[starts[longest]] - ORIGIN) * 1e3, [-30, -25, -0.5], atol=1e-9)
    assert not plan.cutting[0] and not plan.cutting[-1]  # G0 at the start and the end
    assert np.all(plan.spindle_speed_rpm == 4000.0)
    assert np.allclose(plan.spindle_angle, 2 * math.pi * 4000 / 60 * plan.t)
    intervals = plan.cutting_intervals()
    assert len(intervals) >= 1 and intervals[0][0] > 0


def test_default_plan_is_fast_and_on_the_surface(plans):
    plan = plans["default"]
    assert plans["_default_seconds"] < 5.0
    assert 1e5 < len(plan.t) < 2e5
    assert 1.4 < plan.metadata["length"] < 1.45
    assert not plan.cutting[: int(0.5 * DEFAULT.control_rate)].any()  # the approach is not cutting
    s, length = plan.arc_length, plan.metadata["length"]
    inner = plan.cutting & (s > 0.011) & (s < length - 0.011)  # away from the approach/retract blends
    surface = default_part().surface
    points = plan.position[inner]
    _, normals = drape(surface, points[:, :2])
    assert np.abs(points[:, 2] - surface.height(points[:, 0], points[:, 1])).max() < 1e-6
    assert np.arccos(np.clip(np.einsum("ij,ij->i", plan.rotation[inner][:, :, 2], normals), -1, 1)).max() < 1e-5
    velocity = plan.velocity[inner]
    moving = np.linalg.norm(velocity, axis=1) > 1e-9
    tangent = velocity[moving] / np.linalg.norm(velocity[moving], axis=1, keepdims=True)
    assert np.abs(plan.rotation[inner][moving][:, :, 0] - tangent).max() < 1e-3
    assert np.allclose(plan.spindle_angle, 2 * math.pi * DEFAULT.cutting.spindle_speed_rpm / 60 * plan.t)


def test_flat_line_along_x_has_identity_orientation():
    plan = plan_time_law(line_path((-0.01, 0.0), (0.01, 0.0), Plane(0.2)))
    assert np.abs(plan.rotation - np.eye(3)).max() < 1e-15
    assert np.abs(plan.angular_velocity).max() == 0.0
    assert plan.position[-1] == pytest.approx([0.01, 0.0, 0.2], abs=1e-15)


BUILTIN_AT_0_2 = GCodeSettings(interpreter="builtin", work_offsets={"G54": WorkOffset((0.0, 0.0, 0.2))})


def test_consecutive_axial_moves_turn_the_heading_once_and_smoothly():
    from millbot_planner.gcode import parse_gcode

    text = "G21 G90 S4000 M3\nG0 X0 Y0 Z0\nG1 X10 F800\nG0 Z5\nG0 Z10\nG0 X10 Y10\nG1 Z5 F800\nZ0\nY20\nM30\n"
    path = parse_gcode(
        text, settings=GCodeSettings(interpreter="builtin", work_offsets={"G54": WorkOffset((0.0, 0.0, 0.2))})
    )
    plan = plan_time_law(path)
    R = plan.rotation
    step = np.arccos(np.clip((np.einsum("kij,kij->k", R[1:], R[:-1]) - 1) / 2, -1, 1))
    assert step.max() <= DEFAULT.limits.max_angular_velocity / DEFAULT.control_rate * 1.01
    assert step.sum() == pytest.approx(math.pi / 2, rel=1e-3)  # one quarter turn in total, no back and forth
    assert np.allclose(R[0][:, 0], [1, 0, 0]) and np.allclose(R[-1][:, 0], [0, 1, 0])
    assert np.abs(np.linalg.det(R) - 1).max() < 1e-12


def test_cam_tessellated_circle_runs_at_feed_and_stays_round():
    from millbot_planner.gcode import parse_gcode

    angles = np.linspace(0, 2 * np.pi, 2001)[1:]
    moves = "\n".join(f"G1 X{20 * np.cos(a):.4f} Y{20 * np.sin(a):.4f} F800" for a in angles)  # 4 decimals, like CAM
    text = f"G21 G90 S4000 M3\nG0 X20 Y0 Z0\n{moves}\nG1 X30 Y0.5\nG1 X40 Y0\nM30\n"
    path = parse_gcode(
        text, settings=GCodeSettings(interpreter="builtin", work_offsets={"G54": WorkOffset((0.0, 0.0, 0.2))})
    )
    assert path.smooth_vertex[1:2000].all()
    assert not path.smooth_vertex[2000:].any()  # long moves keep their corners, even at small turns
    plan = plan_time_law(path)
    on_circle = plan.arc_length < 2 * np.pi * 0.02 - 1e-3
    radius = np.hypot(plan.position[on_circle, 0], plan.position[on_circle, 1])
    assert np.abs(radius - 0.02).max() < 1e-6
    feed = 800e-3 / 60
    steady = (plan.arc_length > 3e-3) & (plan.arc_length < 2 * np.pi * 0.02 - 3e-3)  # away from start and corner
    assert np.abs(plan.feed_speed[steady] - feed).max() <= 0.01 * feed


def test_arc_length_inversion_against_adaptive_quadrature():
    """u_of_s (table guess + one Newton step) against scipy's adaptive quadrature of |P_u| on every kind of piece
    of the default path's first run and of a CAM pocket: ∫_{u0}^{u(s)} |P_u| du = s to 1e-13 m (the table guess alone
    is off by 1.5e-10 m here)."""
    from scipy.integrate import quad

    from millbot_planner.path_geometry import GeometrySettings, build_run, run_bounds

    kinds = set()
    for path in (default_toolpath(), read_gcode(Path(__file__).parents[1] / "config" / "toolpaths" / "cam_pocket.ngc")):
        first, last = run_bounds(path, GeometrySettings().cusp_angle)[0]
        run = build_run(path, first, last, GeometrySettings())
        for piece in run.pieces[:40]:
            s = np.linspace(0.0, piece.length, 7)[1:-1]
            u = piece.u_of_s(s)
            speed = lambda x: float(piece._speed(np.array([x]))[0])  # noqa: E731
            arc = np.array([quad(speed, piece.u0, value, epsabs=1e-14, epsrel=1e-13, limit=200)[0] for value in u])
            np.testing.assert_allclose(arc, s, rtol=0, atol=1e-13, err_msg=type(piece).__name__)
            kinds.add(type(piece).__name__)
    assert kinds == {"_Line", "_Spline", "_Blend"}, kinds


@pytest.mark.parametrize("rate", [1000.0, 250.0, 16000.0, 333.0])
@pytest.mark.parametrize("name", ["arc", "cam_pocket"])  # 3 and 8 timeline blocks
def test_the_time_law_finds_its_samples_blocks_as_a_search_of_every_sample_would(name, rate):
    """TimeLaw.of counts the samples and gives each block its first sample without the array of every sample time:
    the same as searchsorted over t_k = k·dt (the plan's own t), whole and cut short by ``until``."""
    path = read_gcode(CONFIG / f"{name}.ngc")
    config = TimeLawConfig(control_rate=rate)
    law = TimeLaw.of(path, config)
    t = np.arange(law.count) * (1.0 / rate)
    ends = np.array([b.t0 + b.duration for b in law.blocks])
    assert len(law.blocks) >= 3
    owner = np.minimum(np.searchsorted(ends, t, side="right"), len(law.blocks) - 1)
    np.testing.assert_array_equal(law.bounds, np.searchsorted(owner, np.arange(len(law.blocks) + 1)))
    for until in (t[len(t) // 3], t[len(t) // 3] + 0.4 / rate, 1e-4):
        cut = TimeLaw.of(path, config, until=until)
        assert cut.count == int(np.searchsorted(t, until + 1e-9, side="right"))
        np.testing.assert_array_equal(cut.sample().t, t[: cut.count])
