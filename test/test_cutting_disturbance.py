"""Disturbance pipeline: seeded noise held per noise period (seed 000 §6.3), scale, recorded CSV forces."""

import numpy as np
import pytest

from millbot_cutting import Disturbance, RecordedWrench, noise_factor

WRENCH = np.array([100.0, -50.0, 20.0, 0.0, 0.0, 3.0])


def test_noise_is_a_function_of_seed_and_period_only():
    steps = list(range(500))
    forward = [noise_factor(11, s, 0.5) for s in steps]
    backward = [noise_factor(11, s, 0.5) for s in reversed(steps)][::-1]
    assert forward == backward
    assert forward != [noise_factor(12, s, 0.5) for s in steps]
    assert len(set(forward)) == len(forward)


def test_noise_raises_the_load_within_50_percent_uniformly():
    factors = np.array([noise_factor(3, s, 0.5) for s in range(4000)])
    assert factors.min() >= 1.0 and factors.max() < 1.5
    assert factors.mean() == pytest.approx(1.25, abs=0.01)  # mean of 1 + 0.5 U(0,1)
    assert factors.std() == pytest.approx(0.5 / np.sqrt(12), rel=0.05)
    assert noise_factor(3, 17, 0.0) == 1.0


def test_pipeline_scales_the_whole_wrench_by_one_factor():
    disturbance = Disturbance(scale=2.0, noise_fraction=0.5, seed=5)
    out = disturbance.apply(WRENCH, time=0.042)
    np.testing.assert_allclose(out, WRENCH * 2.0 * noise_factor(5, 42, 0.5), rtol=1e-15)
    np.testing.assert_array_equal(Disturbance().apply(WRENCH, 0.0), WRENCH)
    with pytest.raises(ValueError, match="time"):
        disturbance.apply(WRENCH, time=-1e-3)
    with pytest.raises(ValueError, match="shape"):
        disturbance.apply(WRENCH[:4], time=0.0)
    with pytest.raises(ValueError, match="recorded_mode"):
        Disturbance(recorded_mode="multiply")


def test_the_noise_is_held_over_its_period_whatever_the_control_rate():
    """At 1 kHz the 1 ms period index is the control step; at 16 kHz sixteen steps share each factor."""
    disturbance = Disturbance(noise_fraction=0.5, seed=7)
    at_1k = [disturbance.apply(WRENCH, k * 1_000_000 / 1e9)[0] for k in range(20)]
    at_16k = [disturbance.apply(WRENCH, k * 62_500 / 1e9)[0] for k in range(20 * 16)]
    np.testing.assert_array_equal(np.repeat(at_1k, 16), at_16k)
    assert [disturbance.noise_index(k * 1_000_000 / 1e9) for k in range(2000)] == list(range(2000))
    held = Disturbance(noise_fraction=0.5, seed=7, noise_period=0.01)
    assert held.noise_index(0.009999999) == 0 and held.noise_index(0.01) == 1
    with pytest.raises(ValueError, match="noise_period"):
        Disturbance(noise_period=0.0)


RECORDING = """# recorded on a dynamometer, frame E
t [ms], Fx [kN], Fy [N], Fz [N], Mz [N*mm]
0, 0.1, 10, -5, 1000
10, 0.3, 30, -15, 3000
30, -0.1, 0, 5, 0
"""


def test_recording_converts_units_and_interpolates_linearly(tmp_path):
    path = tmp_path / "forces.csv"
    path.write_text(RECORDING)
    recorded = RecordedWrench.from_csv(path)
    np.testing.assert_allclose(recorded.time, [0.0, 0.01, 0.03])
    np.testing.assert_allclose(recorded.at(0.01), [300.0, 30.0, -15.0, 0.0, 0.0, 3.0])
    np.testing.assert_allclose(recorded.at(0.005), [200.0, 20.0, -10.0, 0.0, 0.0, 2.0])
    np.testing.assert_allclose(recorded.at(0.025), 0.25 * recorded.at(0.01) + 0.75 * recorded.at(0.03), atol=1e-9)
    np.testing.assert_allclose(recorded.at(0.03), [-100.0, 0.0, 5.0, 0.0, 0.0, 0.0])
    assert np.all(recorded.at(-1e-6) == 0.0) and np.all(recorded.at(0.0301) == 0.0)
    replace = Disturbance(recorded=recorded, scale=0.5).apply(WRENCH, 0.005)
    np.testing.assert_allclose(replace, 0.5 * recorded.at(0.005))
    add = Disturbance(recorded=recorded, recorded_mode="add").apply(WRENCH, 0.005)
    np.testing.assert_allclose(add, WRENCH + recorded.at(0.005))


def test_columns_may_come_in_any_order(tmp_path):
    path = tmp_path / "reordered.csv"
    path.write_text("Mz (N*m),t (s),Fz (N),Fy (N),Fx (N)\n1,0,2,3,4\n5,1,6,7,8\n")
    np.testing.assert_allclose(RecordedWrench.from_csv(path).at(0.5), [6.0, 5.0, 4.0, 0.0, 0.0, 3.0])


@pytest.mark.parametrize(
    "body, message",
    [
        (
            "t [s],Fx [N],Fy [N],Fz [N],Mz [N*m]\n0,1,2,3,4\n1,1,2,x,4\n",
            r":3: column 'Fz \[N\]' value 'x' is not a number",
        ),
        ("t [s],Fx [N],Fy [N],Fz [N],Mz [N*m]\n0,1,2,3,4\n1,1,2,3\n", ":3: expected 5 values, got 4"),
        ("t [s],Fx [N],Fy [N],Fz [N],Mz [N*m]\n0,1,2,3,4\n1,1,2,3,4\n1,1,2,3,4\n", ":4: time must increase strictly"),
        ("t [s],Fx [lbf],Fy [N],Fz [N],Mz [N*m]\n0,1,2,3,4\n1,1,2,3,4\n", ":1: column 'Fx' unit 'lbf' is not one of"),
        ("t [s],Fx,Fy [N],Fz [N],Mz [N*m]\n0,1,2,3,4\n1,1,2,3,4\n", ":1: header cell 'Fx' must look like"),
        ("t [s],Fx [N],Fy [N],Mz [N*m]\n0,1,2,4\n1,1,2,4\n", ":1: missing column.* Fz"),
        ("t [s],Fx [N],Fy [N],Fz [N],Mz [N*m]\n0,1,2,3,4\n", "need at least 2 data rows"),
        ("# nothing\n", "empty force recording"),
    ],
)
def test_bad_recordings_name_file_and_line(tmp_path, body, message):
    path = tmp_path / "bad.csv"
    path.write_text(body)
    with pytest.raises(ValueError, match=message) as error:
        RecordedWrench.from_csv(path)
    assert str(error.value).startswith(str(path))
