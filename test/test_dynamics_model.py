"""Robot model checks against independent truths: DH products, seed formulas by finite differences, identities."""

import numpy as np
import pinocchio as pin
import pytest

from millbot_dynamics import DescriptionError, SingularConfigurationError, load_description, load_robot
from millbot_dynamics.transforms import dh_transform
from millbot_dynamics.urdf import to_urdf

ROBOTS = {name: load_robot(name) for name in ("robot6", "robot8")}
EPS = 1e-6


def configurations(robot, count=4, seed=0):
    """q = 0 (singular), home, and random configurations (platform within its stroke)."""
    rng = np.random.default_rng(seed)
    out = [np.zeros(robot.n_joints), robot.home]
    for _ in range(count):
        q = rng.uniform(-np.pi, np.pi, robot.n_joints)
        q[2] += np.pi
        if robot.n_joints == 8:
            q[6:] = rng.uniform(-0.4, 0.4, 2)
        out.append(q)
    return out


def vee(skew_matrix):
    return np.array([skew_matrix[2, 1], skew_matrix[0, 2], skew_matrix[1, 0]])


def numeric_jacobian(pose_fn, q):
    """6×n [linear; angular] Jacobian of a pose function by central differences (ω from Ṙ Rᵀ)."""
    columns = []
    for k in range(len(q)):
        dq = np.zeros(len(q))
        dq[k] = EPS
        plus, minus = pose_fn(q + dq), pose_fn(q - dq)
        linear = (plus[:3, 3] - minus[:3, 3]) / (2 * EPS)
        angular = vee((plus[:3, :3] - minus[:3, :3]) / (2 * EPS) @ pose_fn(q)[:3, :3].T)
        columns.append(np.r_[linear, angular])
    return np.array(columns).T


@pytest.mark.parametrize("name", ROBOTS)
def test_forward_kinematics_equals_dh_product(name):
    robot = ROBOTS[name]
    d = robot.description
    for q in configurations(robot):
        arm = np.eye(4)
        for theta, row in zip(q[:6], d.dh):
            arm = arm @ dh_transform(theta, row.d, row.a, row.alpha)
        np.testing.assert_allclose(robot.tool_pose(q), arm @ d.tool, atol=1e-12)
        if d.has_platform:
            jig = d.platform_base @ d.platform[0].offset
            jig[:3, 3] += q[6] * d.platform[0].axis
            jig = jig @ d.platform[1].offset
            jig[:3, 3] += q[7] * d.platform[1].axis
        else:
            jig = d.jig
        np.testing.assert_allclose(robot.tool_pose_in_jig(q), np.linalg.inv(jig) @ arm @ d.tool, atol=1e-12)


def test_platform_zero_puts_jig_where_seed_004_has_it():
    r6, r8 = ROBOTS["robot6"], ROBOTS["robot8"]
    expected = np.eye(4)
    expected[:3, 3] = [0.0, -1.361, 0.1966]
    np.testing.assert_allclose(r6.jig_pose(r6.home), expected, atol=1e-15)
    np.testing.assert_allclose(r8.jig_pose(np.r_[r6.home, 0.0, 0.0]), expected, atol=1e-15)
    assert r8.joint_names[6:] == ("platform_y_b", "platform_x_d")


def test_link_inertials_are_table_4_in_the_dh_frames():
    """CoM (mm) and inertia (kg·mm², products as tensor entries) of seed 004 Table 4, read back from the model."""
    import yaml

    robot = ROBOTS["robot6"]
    raw = yaml.safe_load(open(robot.description.source))["robot"]["links"]
    pin.forwardKinematics(robot.model, robot.data, robot.home)
    pin.updateFramePlacements(robot.model, robot.data)
    for i, link in enumerate(raw, start=1):
        body, frame = robot.model.inertias[i], robot.data.oMf[robot.frames.links[i - 1]]
        joint = robot.data.oMi[i]
        assert body.mass == link["mass"]
        com_world = joint.rotation @ body.lever + joint.translation
        np.testing.assert_allclose(frame.actInv(com_world) * 1e3, link["com"], atol=1e-9)
        rotation = frame.rotation.T @ joint.rotation
        tensor = rotation @ body.inertia @ rotation.T * 1e6
        c = link["inertia"]
        expected = [[c["xx"], c["xy"], c["zx"]], [c["xy"], c["yy"], c["yz"]], [c["zx"], c["yz"], c["zz"]]]
        np.testing.assert_allclose(tensor, expected, rtol=1e-12, atol=1e-6)


def test_tool_frame_cardan_rotation():
    """6C_E = Rx(π)·Ry(π/2): x_E = z_6, y_E = −y_6, z_E = x_6."""
    np.testing.assert_allclose(load_description("robot6").tool[:3, :3], [[0, 0, 1], [0, -1, 0], [1, 0, 0]], atol=1e-15)


@pytest.mark.parametrize("name", ROBOTS)
def test_jacobians_match_finite_differences(name):
    robot = ROBOTS[name]
    for q in configurations(robot):
        np.testing.assert_allclose(robot.jacobian(q), numeric_jacobian(robot.tool_pose, q), atol=1e-7)
        np.testing.assert_allclose(robot.relative_jacobian(q), numeric_jacobian(robot.tool_pose_in_jig, q), atol=1e-7)


@pytest.mark.parametrize("name", ROBOTS)
def test_relative_bias_acceleration_matches_finite_differences(name):
    robot = ROBOTS[name]
    rng = np.random.default_rng(3)
    for q in configurations(robot)[1:]:
        qd = rng.normal(size=robot.n_joints)
        h = 1e-6
        jdot = (robot.relative_jacobian(q + h * qd) - robot.relative_jacobian(q - h * qd)) / (2 * h)
        # the angular part of d/dt(J q̇) in the jig frame equals J̇q̇ since the jig does not rotate
        np.testing.assert_allclose(robot.relative_bias_acceleration(q, qd), jdot @ qd, atol=1e-6)


@pytest.mark.parametrize("name", ROBOTS)
def test_mass_matrix_symmetric_positive_definite_and_equals_seed_eq19(name):
    """M from Pinocchio's CRBA equals Σ J_Tᵀ m J_T + J_Rᵀ Θ J_R built from finite-difference Jacobians."""
    robot = ROBOTS[name]
    model = robot.model
    for q in configurations(robot):
        mass_matrix = robot.mass_matrix(q)
        np.testing.assert_array_equal(mass_matrix, mass_matrix.T)
        assert np.linalg.eigvalsh(mass_matrix).min() > 0
        seed_formula = np.zeros_like(mass_matrix)
        for j in range(1, model.njoints):
            inertia = model.inertias[j]

            def com_pose(qq, j=j, inertia=inertia):
                pin.forwardKinematics(model, robot.data, qq)
                placement = robot.data.oMi[j].homogeneous
                pose = placement.copy()
                pose[:3, 3] = placement[:3, :3] @ inertia.lever + placement[:3, 3]
                return pose

            jac = numeric_jacobian(com_pose, q)
            rotation = com_pose(q)[:3, :3]
            theta_world = rotation @ inertia.inertia @ rotation.T
            seed_formula += inertia.mass * jac[:3].T @ jac[:3] + jac[3:].T @ theta_world @ jac[3:]
        np.testing.assert_allclose(mass_matrix, seed_formula, rtol=1e-6, atol=1e-6 * np.abs(mass_matrix).max())


@pytest.mark.parametrize("name", ROBOTS)
def test_coriolis_equals_christoffel_sum_and_mdot_minus_2c_is_skew(name):
    robot = ROBOTS[name]
    rng = np.random.default_rng(1)
    n = robot.n_joints
    for q in configurations(robot, count=2):
        qd = rng.normal(size=n)
        dm = np.empty((n, n, n))  # dm[:, :, k] = ∂M/∂q_k
        for k in range(n):
            dq = np.zeros(n)
            dq[k] = 1e-6
            dm[:, :, k] = (robot.mass_matrix(q + dq) - robot.mass_matrix(q - dq)) / 2e-6
        christoffel = 0.5 * (np.einsum("kjl->klj", dm) + np.einsum("ljk->klj", dm) - np.einsum("klj->klj", dm))
        expected = np.einsum("klj,k,l->j", christoffel, qd, qd)  # seed 000 Eq. 10
        scale = np.abs(expected).max()
        np.testing.assert_allclose(robot.coriolis(q, qd), expected, atol=1e-6 * scale)
        np.testing.assert_allclose(robot.coriolis_matrix(q, qd) @ qd, expected, atol=1e-6 * scale)
        mdot = dm @ qd
        skew = mdot - 2 * robot.coriolis_matrix(q, qd)
        np.testing.assert_allclose(skew, -skew.T, atol=1e-6 * np.abs(mdot).max())


@pytest.mark.parametrize("name", ROBOTS)
def test_gravity_is_gradient_of_potential_energy(name):
    robot = ROBOTS[name]
    for q in configurations(robot):
        gradient = [
            (robot.potential_energy(q + dq) - robot.potential_energy(q - dq)) / 2e-6
            for dq in 1e-6 * np.eye(robot.n_joints)
        ]
        np.testing.assert_allclose(robot.gravity(q), gradient, atol=1e-5 * np.abs(gradient).max())
    if robot.n_joints == 8:  # the platform moves horizontally: gravity does no work on it
        assert np.allclose(robot.gravity(robot.home)[6:], 0.0, atol=1e-9)


@pytest.mark.parametrize("name", ROBOTS)
def test_inverse_dynamics_inverts_forward_dynamics(name):
    robot = ROBOTS[name]
    rng = np.random.default_rng(2)
    for q in configurations(robot):
        qd, tau, wrench = (
            rng.normal(size=robot.n_joints),
            rng.normal(size=robot.n_joints) * 500,
            rng.normal(size=6) * 300,
        )
        qdd = robot.forward_dynamics(q, qd, tau, wrench)
        np.testing.assert_allclose(robot.inverse_dynamics(q, qd, qdd, wrench), tau, atol=1e-7 * 500)
        residual = (
            robot.mass_matrix(q) @ qdd
            + robot.coriolis(q, qd)
            + robot.gravity(q)
            - tau
            - robot.generalized_force(q, wrench)
        )
        assert np.abs(residual).max() < 1e-6 * 500


@pytest.mark.parametrize("name", ROBOTS)
def test_generalized_force_satisfies_power_identity(name):
    """Q·q̇ = F·v_rel + M·ω_rel, with the relative motion of tool and workpiece taken from FK differences."""
    robot = ROBOTS[name]
    rng = np.random.default_rng(4)
    for q in configurations(robot)[1:]:
        qd, wrench = rng.normal(size=robot.n_joints), rng.normal(size=6) * 100
        h = 1e-6
        plus, minus, now = (
            robot.tool_pose_in_jig(q + h * qd),
            robot.tool_pose_in_jig(q - h * qd),
            robot.tool_pose_in_jig(q),
        )
        jig_rotation = robot.jig_pose(q)[:3, :3]
        v_rel = jig_rotation @ (plus[:3, 3] - minus[:3, 3]) / (2 * h)
        w_rel = jig_rotation @ vee((plus[:3, :3] - minus[:3, :3]) / (2 * h) @ now[:3, :3].T)
        power = wrench[:3] @ v_rel + wrench[3:] @ w_rel
        assert robot.generalized_force(q, wrench) @ qd == pytest.approx(power, rel=1e-6, abs=1e-6)
    if robot.n_joints == 8:  # reaction on the platform: Q_7 = −F_y, Q_8 = −F_x (seed 000 Eq. 19)
        force = np.array([10.0, 20.0, 30.0, 0, 0, 0])
        np.testing.assert_allclose(robot.generalized_force(robot.home, force)[6:], [-20.0, -10.0], atol=1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_free_motion_conserves_energy(name):
    robot = ROBOTS[name]
    q, qd = robot.home.copy(), np.full(robot.n_joints, 0.2)

    def rhs(state):
        return np.r_[
            state[robot.n_joints :],
            robot.forward_dynamics(state[: robot.n_joints], state[robot.n_joints :], np.zeros(robot.n_joints)),
        ]

    def energy(state):
        return robot.kinetic_energy(state[: robot.n_joints], state[robot.n_joints :]) + robot.potential_energy(
            state[: robot.n_joints]
        )

    state, dt = np.r_[q, qd], 5e-4
    start = energy(state)
    for _ in range(600):  # 0.3 s of free fall with RK4
        k1 = rhs(state)
        k2 = rhs(state + dt / 2 * k1)
        k3 = rhs(state + dt / 2 * k2)
        k4 = rhs(state + dt * k3)
        state = state + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert abs(energy(state) - start) < 1e-6 * (
        abs(start) + robot.kinetic_energy(state[: robot.n_joints], state[robot.n_joints :])
    )
    assert np.linalg.norm(state[robot.n_joints :]) > 1.0  # it really moved


def test_singularity_is_reported_at_q_zero():
    robot = ROBOTS["robot6"]
    assert robot.condition_number(np.zeros(6)) > 1e12
    assert robot.manipulability(np.zeros(6)) < 1e-9
    with pytest.raises(SingularConfigurationError, match="condition number"):
        robot.check_singularity(np.zeros(6), max_condition=1e4)
    assert robot.check_singularity(robot.home, max_condition=1e4) < 20


@pytest.mark.parametrize("name", ROBOTS)
def test_urdf_export_parses_back_to_the_same_dynamics(name):
    robot = ROBOTS[name]
    parsed = pin.buildModelFromXML(to_urdf(robot))
    data = parsed.createData()
    parsed.gravity.linear = robot.description.gravity
    tool_id = parsed.getFrameId("tool")
    for q in configurations(robot, count=2):
        upper = pin.crba(parsed, data, q)
        np.testing.assert_allclose(np.triu(upper) + np.triu(upper, 1).T, robot.mass_matrix(q), rtol=1e-9, atol=1e-6)
        np.testing.assert_allclose(
            pin.computeGeneralizedGravity(parsed, data, q), robot.gravity(q), rtol=1e-9, atol=1e-6
        )
        pin.framesForwardKinematics(parsed, data, q)
        np.testing.assert_allclose(data.oMf[tool_id].homogeneous, robot.tool_pose(q), atol=1e-9)


def test_description_errors_name_file_and_key(tmp_path):
    text = load_description("robot6").source
    bad = tmp_path / "bad.yaml"
    bad.write_text(open(text).read().replace("mass: 255.520", "mass: -1.0"))
    with pytest.raises(DescriptionError, match=r"bad.yaml: key 'robot.links\[1\].mass'"):
        load_robot(str(bad))
    bad.write_text(open(text).read().replace("length: mm", "length: inch"))
    with pytest.raises(DescriptionError, match="units"):
        load_robot(str(bad))
    with pytest.raises(DescriptionError, match="unknown configuration 'robot9'"):
        load_robot(f"{text}:robot9")
    with pytest.raises(DescriptionError, match="not found"):
        load_robot("no_such_robot.yaml")
    with pytest.raises(ValueError, match=r"shape \(6,\)"):
        load_robot("robot6").tool_pose(np.zeros(8))
