"""The joint trajectory core: quintic Hermite sampling between waypoints, chunks and their re-assembly."""

import numpy as np
import pytest

from millbot_dynamics.trajectory import JointWaypoints, StreamedTrajectory, TrajectoryChunkError

RNG = np.random.default_rng(7)
NAMES = ("a", "b", "c")


def _quintic(coefficients: np.ndarray, t: np.ndarray, derivative: int = 0) -> np.ndarray:
    """Σ_k c_k d^m/dt^m t^k for a (6, n) coefficient array."""
    out = np.zeros((len(t), coefficients.shape[1]))
    for k in range(derivative, 6):
        factor = np.prod(np.arange(k - derivative + 1, k + 1)) if derivative else 1.0
        out += factor * coefficients[k] * t[:, None] ** (k - derivative)
    return out


@pytest.fixture
def polynomial():
    coefficients = RNG.normal(size=(6, 3)) * np.array([[1.0], [10], [100], [1e3], [1e4], [1e5]])
    t = np.arange(11) * 1e-3
    return coefficients, JointWaypoints(NAMES, t, *(_quintic(coefficients, t, d) for d in range(3)))


def test_hermite_reproduces_a_quintic_polynomial_between_its_waypoints(polynomial):
    """A quintic is its own quintic Hermite interpolant: value, rate and acceleration agree everywhere."""
    coefficients, trajectory = polynomial
    times = np.linspace(0.0, 10e-3, 997)
    q, qd, qdd = trajectory.sample_many(times)
    for derivative, value, tolerance in ((0, q, 1e-14), (1, qd, 1e-11), (2, qdd, 1e-7)):
        reference = _quintic(coefficients, times, derivative)
        assert np.abs(value - reference).max() <= tolerance * max(1.0, np.abs(reference).max())


def test_waypoints_are_returned_exactly_and_the_ends_are_held(polynomial):
    _, trajectory = polynomial
    for k in (0, 3, 10):
        for got, wanted in zip(
            trajectory.sample(float(trajectory.t[k])), (trajectory.q, trajectory.qd, trajectory.qdd)
        ):
            assert got is wanted[k] or np.array_equal(got, wanted[k])
    for time, k in ((-1.0, 0), (1.0, 10)):
        assert all(
            np.array_equal(g, w[k])
            for g, w in zip(trajectory.sample(time), (trajectory.q, trajectory.qd, trajectory.qdd))
        )


def test_one_time_gives_the_same_bits_alone_and_in_a_batch(polynomial):
    """The controller samples one instant per step, the studies many at once: the same numbers either way."""
    _, trajectory = polynomial
    times = np.linspace(-1e-3, 11e-3, 301)
    batch = trajectory.sample_many(times)
    for i, time in enumerate(times):
        assert all(np.array_equal(alone, together[i]) for alone, together in zip(trajectory.sample(time), batch))


def test_rate_and_acceleration_are_the_derivatives_of_the_interpolated_position():
    """Consistent derivatives (unlike independent linear interpolation): central differences of q give q̇, of q̇ give
    q̈."""
    t = np.arange(6) * 1e-3
    q, qd, qdd = RNG.normal(size=(3, 6, 3)) * np.array([1.0, 1e3, 1e6])[:, None, None]
    trajectory = JointWaypoints(NAMES, t, q, qd, qdd)
    times, step = np.linspace(0.3e-3, 4.7e-3, 57), 1e-8
    q_plus, qd_plus, _ = trajectory.sample_many(times + step)
    q_minus, qd_minus, _ = trajectory.sample_many(times - step)
    _, qd_mid, qdd_mid = trajectory.sample_many(times)
    interior = np.abs((times / 1e-3) - np.round(times / 1e-3)) > 0.01
    assert np.allclose(((q_plus - q_minus) / (2 * step))[interior], qd_mid[interior], rtol=1e-6, atol=1e-3)
    assert np.allclose(((qd_plus - qd_minus) / (2 * step))[interior], qdd_mid[interior], rtol=1e-5, atol=1.0)


def test_chunks_reassemble_into_the_same_trajectory(polynomial):
    _, trajectory = polynomial
    chunks = trajectory.chunks(4)
    assert [len(c.t) for c in chunks] == [4, 4, 4, 2] and chunks[1].t[0] == chunks[0].t[-1]
    stream = StreamedTrajectory(NAMES)
    assert not stream.covers(0.0)
    for chunk in chunks:
        stream.append(chunk)
        assert stream.covers(float(chunk.t[-1])) and not stream.covers(float(chunk.t[-1]) + 1e-6)
    for x in ("t", "q", "qd", "qdd"):
        assert np.array_equal(getattr(stream.trajectory, x), getattr(trajectory, x))
    assert all(np.array_equal(a, b) for a, b in zip(stream.sample(4.5e-3), trajectory.sample(4.5e-3)))


def test_a_streamed_trajectory_sampled_in_time_order_drops_the_waypoints_it_passed(polynomial):
    """Chunks appended while the plan is sampled: each append keeps the waypoints from the interval sampled last on,
    the samples equal the whole trajectory's bit for bit, and sampling before the waypoints kept is refused."""
    _, trajectory = polynomial
    chunks = trajectory.chunks(4)
    stream = StreamedTrajectory(NAMES)
    stream.append(chunks[0])
    times = np.linspace(0.0, float(trajectory.t[-1]), 41)
    appended = 1
    for time in times:
        while not stream.covers(time):
            stream.append(chunks[appended])
            appended += 1
            assert stream.trajectory.t[0] <= stream.sampled  # the interval sampled last is kept
        for a, b in zip(stream.sample(time), trajectory.sample(time)):
            np.testing.assert_array_equal(a, b)
    assert appended == len(chunks) and len(stream.trajectory.t) < len(trajectory.t)
    with pytest.raises(TrajectoryChunkError, match="before the waypoints kept"):
        stream.sample(0.0)


@pytest.mark.parametrize(
    "order, message",
    [
        (
            (1, 0, 2, 3),
            "plan chunk 0 starts at t = 0.003000000 s, not at 0: chunks are missing before it (out of order or lost)",
        ),
        (
            (0, 2, 1, 3),
            "plan chunk 1 starts at t = 0.006000000 s but the plan received so far ends at t = 0.003000000 s: a gap",
        ),
        (
            (0, 1, 1, 2),
            "plan chunk 2 starts at t = 0.003000000 s but the plan received so far ends at t = 0.006000000 s: "
            "out of order",
        ),
    ],
)
def test_a_chunk_out_of_order_or_after_a_gap_is_a_named_error(polynomial, order, message):
    _, trajectory = polynomial
    chunks = trajectory.chunks(4)
    stream = StreamedTrajectory(NAMES)
    with pytest.raises(TrajectoryChunkError) as error:
        for k in order:
            stream.append(chunks[k])
    assert str(error.value) == message


def test_a_chunk_of_other_joints_or_with_another_boundary_waypoint_is_refused(polynomial):
    _, trajectory = polynomial
    first, second = trajectory.chunks(6)
    stream = StreamedTrajectory(("a", "b", "x"))
    with pytest.raises(TrajectoryChunkError, match=r"joints \['a', 'b', 'c'\] differ from \['a', 'b', 'x'\]"):
        stream.append(first)
    stream = StreamedTrajectory(NAMES)
    stream.append(first)
    moved = JointWaypoints(NAMES, second.t, second.q + 1e-3, second.qd, second.qdd)
    with pytest.raises(TrajectoryChunkError, match="a different boundary waypoint"):
        stream.append(moved)
