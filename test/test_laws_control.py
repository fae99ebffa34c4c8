"""Control laws (seed 000 §4–6, seed 004 §IV) on a closed-form 2-link planar arm."""

import numpy as np
import pytest

from millbot_fuzzy_ctrl import fuzzy_adjustment
from millbot_fuzzy_ctrl.laws import (
    BumplessSwitch,
    FuzzyLaw,
    FuzzyParameters,
    FuzzyPIDLaw,
    FuzzyPIDParameters,
    InverseDynamicsPD,
    InverseDynamicsPID,
    JointReference,
    MeasuredState,
    PDGains,
    PIDGains,
    RobotDynamics,
    make_law,
)

GRAVITY = 9.81


class TwoLinkArm:
    """Vertical-plane 2R arm with point masses m1, m2 at the link ends (textbook closed form)."""

    n_joints = 2

    def __init__(self, m1=2.0, m2=1.5, l1=0.5, l2=0.4):
        self.m1, self.m2, self.l1, self.l2 = m1, m2, l1, l2

    def mass_matrix(self, q):
        a = (self.m1 + self.m2) * self.l1**2 + self.m2 * self.l2**2
        b, c = self.m2 * self.l1 * self.l2, self.m2 * self.l2**2
        c2 = np.cos(q[1])
        return np.array([[a + 2 * b * c2, c + b * c2], [c + b * c2, c]])

    def coriolis(self, q, qd):
        h = self.m2 * self.l1 * self.l2 * np.sin(q[1])
        return np.array([-h * (2 * qd[0] * qd[1] + qd[1] ** 2), h * qd[0] ** 2])

    def gravity(self, q):
        c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
        return GRAVITY * np.array(
            [(self.m1 + self.m2) * self.l1 * c1 + self.m2 * self.l2 * c12, self.m2 * self.l2 * c12]
        )

    def inverse_dynamics(self, q, qd, qdd):
        return self.mass_matrix(q) @ qdd + self.coriolis(q, qd) + self.gravity(q)

    def forward_dynamics(self, q, qd, tau):
        return np.linalg.solve(self.mass_matrix(q), tau - self.coriolis(q, qd) - self.gravity(q))


ARM = TwoLinkArm()
PD = PDGains([400.0, 900.0], [40.0, 60.0])
PID = PIDGains([400.0, 900.0], [40.0, 60.0], [2000.0, 9000.0], [100.0, 100.0])
FUZZY = FuzzyParameters([0.05, 0.05], [1.0, 1.0], [60.0, 30.0])


def sample(rng):
    state = MeasuredState(rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2))
    reference = JointReference(state.q + rng.uniform(-0.05, 0.05, 2), rng.uniform(-1, 1, 2), rng.uniform(-2, 2, 2))
    return state, reference


def test_analytic_arm_satisfies_protocol():
    assert isinstance(ARM, RobotDynamics)


def test_id_pd_gives_error_dynamics_eq32():
    """With exact model and exact Q̂, ë + K_V ė + K_P e = 0 (seed 000 Eq. 32) under M q̈ + C q̇ + G = τ + Q."""
    rng = np.random.default_rng(1)
    cutting = lambda t, q, qd: np.array([3.0 * np.sin(t) + q[0], -2.0 + qd[1]])  # noqa: E731
    law = InverseDynamicsPD(ARM, PD, cutting)
    for k in range(20):
        state, ref = sample(rng)
        tau = law.compute(0.1 * k, state, ref)
        qdd = ARM.forward_dynamics(state.q, state.qd, tau + cutting(0.1 * k, state.q, state.qd))
        e, de, dde = ref.q - state.q, ref.qd - state.qd, ref.qdd - qdd
        np.testing.assert_allclose(dde + PD.kv * de + PD.kp * e, 0.0, atol=1e-9)


def test_id_pd_subtracts_predicted_cutting_load():
    state, ref = sample(np.random.default_rng(2))
    load = np.array([12.0, -7.0])
    with_load = InverseDynamicsPD(ARM, PD, lambda t, q, qd: load).compute(0.0, state, ref)
    np.testing.assert_allclose(InverseDynamicsPD(ARM, PD).compute(0.0, state, ref) - with_load, load, atol=1e-12)


def test_id_pid_integrates_error_and_clamps_windup():
    state = MeasuredState(np.array([0.3, -0.2]), np.zeros(2))
    e0 = np.array([0.01, -0.0005])
    ref = JointReference(state.q + e0, np.zeros(2), np.zeros(2))
    gains = PIDGains(PID.kp, PID.kv, PID.ki, [30.0, 30.0])
    pid, pd = InverseDynamicsPID(ARM, gains), InverseDynamicsPD(ARM, PD)
    pid.reset(state)
    dt, mass = 1e-3, ARM.mass_matrix(state.q)
    for k in range(4000):
        term = np.linalg.solve(mass, pid.compute(k * dt, state, ref) - pd.compute(k * dt, state, ref))
        expected = np.clip(gains.ki * e0 * k * dt, -gains.i_clamp, gains.i_clamp)
        np.testing.assert_allclose(term, expected, rtol=1e-9, atol=1e-9)
    assert term[0] == pytest.approx(gains.i_clamp[0]) and abs(term[1]) < gains.i_clamp[1]
    pid.compute(4000 * dt, state, ref)  # a repeated time does not integrate again
    np.testing.assert_allclose(
        pid.compute(4000 * dt, state, ref) - pd.compute(0, state, ref), mass @ pid.integrator.term
    )
    with pytest.raises(ValueError, match="time went backwards"):
        pid.compute(1.0, state, ref)
    pid.reset(state)
    np.testing.assert_allclose(pid.compute(1.0, state, ref), pd.compute(1.0, state, ref), atol=1e-12)


def test_fuzzy_law_is_desired_inverse_dynamics_plus_fuzzy_adjustment():
    rng = np.random.default_rng(4)
    law = FuzzyLaw(ARM, FUZZY)
    for _ in range(10):
        state, ref = sample(rng)
        tau = law.compute(0.0, state, ref)
        u = fuzzy_adjustment(state.q - ref.q, state.qd - ref.qd, FUZZY.e_range, FUZZY.de_range, FUZZY.u_range)
        np.testing.assert_allclose(tau, ARM.inverse_dynamics(ref.q, ref.qd, ref.qdd) + u, atol=1e-9)
        np.testing.assert_allclose(law.last_output.u, u, atol=1e-12)
        assert law.last_output.activation.shape == (2, 5)
    on_track = MeasuredState(ref.q, ref.qd)
    np.testing.assert_allclose(
        law.compute(0.0, on_track, ref), ARM.inverse_dynamics(ref.q, ref.qd, ref.qdd), atol=1e-12
    )


def test_fuzzy_pid_adds_mass_scaled_pid_unit():
    rng = np.random.default_rng(5)
    state, ref = sample(rng)
    params = FuzzyPIDParameters(FUZZY, PID)
    fuzzy, fuzzy_pid = FuzzyLaw(ARM, FUZZY), FuzzyPIDLaw(ARM, params)
    fuzzy_pid.reset(state)
    e, de = ref.q - state.q, ref.qd - state.qd
    for k, t in enumerate((0.0, 0.002, 0.005)):
        extra = fuzzy_pid.compute(t, state, ref) - fuzzy.compute(t, state, ref)
        integral = np.clip(PID.ki * e * t, -PID.i_clamp, PID.i_clamp)
        np.testing.assert_allclose(extra, ARM.mass_matrix(state.q) @ (PID.kp * e + PID.kv * de + integral), atol=1e-9)


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: InverseDynamicsPD(ARM, PDGains([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])), "kp: expected 2 values"),
        (lambda: PDGains([1.0, -2.0], [1.0, 1.0]), "kp: every value must be positive"),
        (lambda: PIDGains([1.0, 1.0], [1.0, 1.0], [np.inf, 1.0], [1.0, 1.0]), "ki: every value"),
        (lambda: PIDGains([1.0, 1.0], [1.0, 1.0], [1.0, 1.0], [1.0]), "i_clamp: expected 2 values"),
        (lambda: FuzzyParameters([0.1, 0.1], [1.0, 0.0], [1.0, 1.0]), "de_range: every value"),
        (lambda: FuzzyParameters([0.1, 0.1], [1.0, 1.0], [1.0, 1.0], u_scale=float("nan")), "u_scale"),
        (lambda: FuzzyLaw(ARM, FuzzyParameters([0.1], [1.0], [1.0])), "e_range: expected 2 values"),
        (lambda: make_law("pd", ARM, PD), "controller.type: unknown law"),
        (lambda: make_law("id_pd", ARM, PID), "needs PDGains"),
        (lambda: make_law("fuzzy", ARM, FUZZY, lambda t, q, qd: np.zeros(2)), "no cutting force model"),
        (lambda: InverseDynamicsPD(ARM, PD).compute(0.0, (np.zeros(3), np.zeros(2)), (np.zeros(2),) * 3), "state"),
        (lambda: FuzzyLaw(ARM, FUZZY).compute(0.0, (np.zeros(2),) * 2, (np.zeros(2), np.zeros(2), 0.0)), "reference"),
    ],
)
def test_invalid_parameters_and_inputs_raise_naming_the_culprit(build, message):
    with pytest.raises(ValueError, match=message):
        build()


def simulate(law, t_end, dt=1e-3, disturbance=np.zeros(2), switch=None):
    """Semi-implicit Euler closed loop from an initial deviation, tracking a smooth reference."""

    def reference(t):
        return JointReference(
            np.array([0.4 + 0.2 * np.sin(2 * t), -0.6 + 0.1 * np.cos(3 * t)]),
            np.array([0.4 * np.cos(2 * t), -0.3 * np.sin(3 * t)]),
            np.array([-0.8 * np.sin(2 * t), -0.9 * np.cos(3 * t)]),
        )

    q, qd = reference(0.0).q + np.array([0.03, -0.04]), np.zeros(2)
    law.reset(MeasuredState(q, qd))
    errors, torques = [], []
    for k in range(int(round(t_end / dt))):
        t = k * dt
        if switch is not None and k == switch[0]:
            law.switch_to(switch[1], MeasuredState(q, qd))
        tau = law.compute(t, MeasuredState(q, qd), reference(t))
        qd = qd + dt * ARM.forward_dynamics(q, qd, tau + disturbance)
        q = q + dt * qd
        errors.append(np.abs(reference(t + dt).q - q))
        torques.append(tau)
    return np.array(errors), np.array(torques)


@pytest.mark.parametrize("kind", ["id_pd", "id_pid", "fuzzy", "fuzzy_pid"])
def test_every_law_converges_from_an_initial_deviation(kind):
    params = {"id_pd": PD, "id_pid": PID, "fuzzy": FUZZY, "fuzzy_pid": FuzzyPIDParameters(FUZZY, PID)}[kind]
    errors, _ = simulate(make_law(kind, ARM, params), t_end=2.0)
    assert errors[0].max() > 0.02
    assert errors[-200:].max() < 2e-3, f"{kind}: error after 2 s {errors[-200:].max():.2e}"


def test_integral_removes_offset_of_unmodelled_constant_load():
    load = np.array([4.0, -3.0])
    pd_err, _ = simulate(make_law("id_pd", ARM, PD), 3.0, disturbance=load)
    pid_err, _ = simulate(make_law("id_pid", ARM, PID), 3.0, disturbance=load)
    assert pd_err[-300:].max() > 5e-3  # ID+PD keeps a steady offset ~ M⁻¹ load / K_P
    assert pid_err[-300:].max() < 0.1 * pd_err[-300:].max()


class Recorded:
    """Wraps a law and keeps its raw torques, to compare with what the switch applies."""

    def __init__(self, law):
        self.law, self.raw = law, {}
        self.n_joints = law.n_joints

    def reset(self, state):
        self.law.reset(state)

    def compute(self, t, state, reference):
        self.raw[round(t, 9)] = tau = self.law.compute(t, state, reference)
        return tau


@pytest.mark.parametrize("blend_time", [0.0, 0.05])
def test_bumpless_switch_bounds_the_torque_jump(blend_time):
    dt, k_switch = 1e-3, 300
    load = np.array([6.0, -4.0])  # makes the two laws' torques differ at the switch
    new_law = Recorded(make_law("fuzzy", ARM, FUZZY))
    switch = BumplessSwitch(make_law("id_pid", ARM, PID), blend_time)
    _, tau = simulate(switch, 0.6, dt, load, switch=(k_switch, new_law))
    raw = np.array([new_law.raw[round(k * dt, 9)] for k in range(k_switch, len(tau))])
    offset = tau[k_switch - 1] - raw[0]
    assert np.abs(offset).max() > 1.0, "the laws must disagree at the switch, else the test proves nothing"
    if blend_time == 0.0:
        np.testing.assert_allclose(tau[k_switch:], raw, atol=0)  # hard switch: the jump is the offset
        return
    np.testing.assert_allclose(tau[k_switch], tau[k_switch - 1], atol=1e-12)  # no jump at the boundary
    applied_steps = np.abs(np.diff(tau[k_switch:], axis=0))
    own_steps = np.abs(np.diff(raw, axis=0))
    assert np.all(applied_steps <= own_steps + np.abs(offset) * dt / blend_time + 1e-9)
    done = int(round(blend_time / dt))
    np.testing.assert_allclose(tau[k_switch + done :], raw[done:], atol=0)  # blend over after blend_time
    assert not switch.blending
