"""Controller parameter schema, ROS 2 params files and their error messages."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from millbot_common.parameters import read_parameters_file
from millbot_fuzzy_ctrl.laws import FuzzyLaw, InverseDynamicsPD, PDGains
from millbot_fuzzy_ctrl.parameters import (
    PARAMETER_SCHEMA,
    ParameterError,
    load_parameters_file,
    parse_parameters,
)

CONFIG = Path(__file__).resolve().parents[1] / "config" / "controllers"
# seed 000 Table 6 (half-widths) and Eqs. 46–47, typed in from the paper
TABLE_6 = {
    "e_range": [0.001, 0.001, 0.006, 0.009, 0.008, 0.008, 0.001, 0.001],
    "de_range": [0.5, 2.4, 2.5, 12.0, 7.0, 10.0, 0.2, 0.5],
    "u_range": [18000, 44000, 42000, 18000, 9800, 5200, 4700, 3100],
}
EQ_46_47 = {"kp": [22500] * 4 + [16900] * 4, "kv": [300] * 4 + [260] * 4}
BASE_FUZZY = {"controller.type": "fuzzy"} | {f"controller.{k}": v for k, v in TABLE_6.items()}


class Decoupled:
    """n unit masses without gravity: M = I, C q̇ = 0, G = 0."""

    def __init__(self, n):
        self.n_joints = n

    def mass_matrix(self, q):
        return np.eye(self.n_joints)

    def coriolis(self, q, qd):
        return np.zeros(self.n_joints)

    def gravity(self, q):
        return np.zeros(self.n_joints)

    def inverse_dynamics(self, q, qd, qdd):
        return np.asarray(qdd, float).copy()


def write(tmp_path, params, name="params.yaml"):
    path = tmp_path / name
    path.write_text(
        yaml.safe_dump({"controller": {"ros__parameters": params}}, sort_keys=False, default_flow_style=None)
    )
    return path


def test_shipped_files_hold_the_seed_values():
    configs = {p.stem: load_parameters_file(p) for p in sorted(CONFIG.glob("*.yaml"))}
    assert {"pd1", "pd2", "id_pid", "fuzzy", "fuzzy_pid"} <= set(configs)
    for name in ("pd1", "pd2", "id_pid", "fuzzy", "fuzzy_pid"):
        assert configs[name].n_joints == 8 and configs[name].robot == "robot8"
    assert (configs["pd1"].kind, configs["pd1"].cutting_coefficients) == ("id_pd", "case1")
    assert (configs["pd2"].kind, configs["pd2"].cutting_coefficients) == ("id_pd", "case2")
    for name in ("pd1", "pd2", "id_pid"):
        np.testing.assert_array_equal(configs[name].parameters.kp, EQ_46_47["kp"])
        np.testing.assert_array_equal(configs[name].parameters.kv, EQ_46_47["kv"])
    for fuzzy in (configs["fuzzy"].parameters, configs["fuzzy_pid"].parameters.fuzzy):
        for key, values in TABLE_6.items():
            np.testing.assert_array_equal(getattr(fuzzy, key), values)
    assert configs["fuzzy"].cutting_coefficients is None and configs["fuzzy_pid"].cutting_coefficients is None
    six = configs["id_pd_robot6"].parameters
    np.testing.assert_array_equal(six.kp, [6400] * 6)  # seed 004 Eq. 34
    np.testing.assert_array_equal(six.kv, [160] * 6)  # seed 004 Eq. 35
    for key, values in TABLE_6.items():
        np.testing.assert_array_equal(getattr(configs["fuzzy_robot6"].parameters, key), values[:6])


def test_shipped_files_are_ros2_params_files_with_double_arrays():
    for path in sorted(CONFIG.glob("*.yaml")):
        document = yaml.safe_load(path.read_text())
        assert list(document) == ["controller"] and list(document["controller"]) == ["ros__parameters"], path
        for key, value in document["controller"]["ros__parameters"].items():
            assert key in PARAMETER_SCHEMA, (path, key)
            if PARAMETER_SCHEMA[key].ros_type == "double_array":
                assert all(type(v) is float for v in value), f"{path.name}: {key} must be floats for ROS 2"
            elif PARAMETER_SCHEMA[key].ros_type == "double":
                assert type(value) is float, f"{path.name}: {key} must be a float for ROS 2"


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"controller.type": "pid"}, r"params.yaml:4: parameter 'controller.type' unknown value 'pid'"),
        ({"controller.e_range": [0.001] * 7}, r"params.yaml:5: parameter 'controller.e_range' expected 8 values"),
        ({"controller.robot": "robot6"}, r"parameter 'controller.e_range' expected 6 values"),
        (
            {"controller.u_range": [-1.0] + [1.0] * 7},
            r"'controller.u_range' every value must be positive.*joint index 0",
        ),
        ({"controller.de_range": [float("nan")] * 8}, r"'controller.de_range' every value must be positive"),
        ({"controller.de_range": None}, r"'controller.de_range' missing; required by controller.type 'fuzzy'"),
        ({"controller.u_sacle": 3.0}, r"params.yaml:8: unknown parameter\(s\) \['controller.u_sacle'\]"),
        ({"controller.u_scale": 0.0}, r"'controller.u_scale' must be > 0"),
        ({"controller.u_range": "big"}, r"'controller.u_range' expected a list of numbers"),
        (
            {"controller.cutting_coefficients": "case1"},
            r"'controller.cutting_coefficients' not used by controller.type 'fuzzy'",
        ),
        ({"controller.blend_time": -0.1}, r"'controller.blend_time' must be >= 0"),
    ],
)
def test_bad_parameters_name_file_line_and_key(tmp_path, change, message):
    params = {"controller.robot": "robot8"} | BASE_FUZZY | change
    params = {k: v for k, v in params.items() if v is not None}
    with pytest.raises(ParameterError, match=message):
        load_parameters_file(write(tmp_path, params))


def test_id_law_parameters_and_coefficient_files(tmp_path):
    base = {"controller.type": "id_pd", "controller.kp": [1.0, 2.0], "controller.kv": [3.0, 4.0]}
    assert parse_parameters(base).cutting_coefficients is None  # default "none"
    with pytest.raises(ParameterError, match="'controller.kv' missing"):
        parse_parameters({k: v for k, v in base.items() if k != "controller.kv"})
    with pytest.raises(ParameterError, match="'controller.ki' not used by controller.type 'id_pd'"):
        parse_parameters(base | {"controller.ki": [1.0, 1.0]})
    with pytest.raises(ParameterError, match="'controller.kp' expected 3 values"):
        parse_parameters(base, n_joints=3)
    (tmp_path / "sets").mkdir()
    coefficient_file = tmp_path / "sets" / "mine.yaml"
    coefficient_file.write_text("coefficients: {}\n")
    path = write(tmp_path, base | {"controller.cutting_coefficients": "sets/mine.yaml"})
    assert load_parameters_file(path).cutting_coefficients == str(coefficient_file.resolve())
    missing = write(tmp_path, base | {"controller.cutting_coefficients": "sets/none.yaml"}, "missing.yaml")
    with pytest.raises(ParameterError, match=r"missing.yaml:6: parameter 'controller.cutting_coefficients'"):
        load_parameters_file(missing)


def test_flat_ros_parameters_ignore_foreign_and_unset_names():
    flat = BASE_FUZZY | {"use_sim_time": True, "controller.kp": None, "controller.u_scale": 3.0}
    config = parse_parameters(flat, n_joints=8)
    assert config.kind == "fuzzy" and config.parameters.u_scale == 3.0 and config.blend_time == 0.05
    np.testing.assert_array_equal(config.parameters.domains().u_max, 3.0 * np.array(TABLE_6["u_range"]))


def test_nested_and_wildcard_sections_flatten_like_dotted_names(tmp_path):
    path = tmp_path / "nested.yaml"
    path.write_text(
        "/**:\n  ros__parameters:\n    controller:\n      blend_time: 0.2\n"
        "controller:\n  ros__parameters:\n    controller:\n      type: fuzzy\n"
        f"      e_range: {TABLE_6['e_range']}\n      de_range: {TABLE_6['de_range']}\n"
        f"      u_range: {[float(v) for v in TABLE_6['u_range']]}\n"
    )
    values, lines = read_parameters_file(path, "controller")
    assert lines["controller.type"] == 8 and lines["controller.blend_time"] == 4
    assert load_parameters_file(path).blend_time == 0.2


def test_file_level_errors(tmp_path):
    broken = tmp_path / "broken.yaml"
    broken.write_text("controller:\n  ros__parameters:\n    controller.type: [fuzzy\n")
    with pytest.raises(ParameterError, match=r"broken.yaml:\d+: invalid YAML"):
        load_parameters_file(broken)
    other = tmp_path / "other.yaml"
    other.write_text("planner:\n  ros__parameters:\n    rate: 1.0\n")
    with pytest.raises(ParameterError, match=r"other.yaml: no section for node 'controller'"):
        load_parameters_file(other)
    with pytest.raises(ParameterError, match="cannot read"):
        load_parameters_file(tmp_path / "absent.yaml")


def test_build_makes_the_law_and_requires_a_predictor_for_coefficients():
    model = Decoupled(8)
    fuzzy = load_parameters_file(CONFIG / "fuzzy.yaml").build(model)
    assert isinstance(fuzzy, FuzzyLaw)
    pd1 = load_parameters_file(CONFIG / "pd1.yaml")
    with pytest.raises(ParameterError, match="cutting_load predictor"):
        pd1.build(model)
    law = pd1.build(model, lambda t, q, qd: np.ones(8))
    assert isinstance(law, InverseDynamicsPD) and isinstance(law.gains, PDGains)
    with pytest.raises(ValueError, match="kp: expected 6 values"):
        pd1.build(Decoupled(6), lambda t, q, qd: np.ones(6))


def test_schema_is_complete_for_every_law():
    assert {spec.ros_type for spec in PARAMETER_SCHEMA.values()} <= {"string", "double", "double_array"}
    required = {
        kind: sorted(
            s.name for s in PARAMETER_SCHEMA.values() if s.required and s.name in PARAMETER_SCHEMA.used_by(kind)
        )
        for kind in ("id_pd", "id_pid", "fuzzy", "fuzzy_pid")
    }
    assert required["id_pd"] == ["controller.kp", "controller.kv", "controller.type"]
    assert set(required["fuzzy_pid"]) == set(required["fuzzy"]) | set(required["id_pid"])


ROBOT8 = ("joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6", "platform_y_b", "platform_x_d")


def by_joint_name(params: dict, nested: bool) -> dict:
    """``params`` with every per-joint list given by joint name: dotted keys, or one nested mapping per array."""
    result = {}
    for key, value in params.items():
        if key in PARAMETER_SCHEMA and PARAMETER_SCHEMA[key].per_joint:
            joints = dict(zip(ROBOT8[: len(value)], value, strict=True))
            result |= {key: joints} if nested else {f"{key}.{joint}": v for joint, v in joints.items()}
        else:
            result[key] = value
    return result


def assert_same_config(a, b) -> None:
    assert (a.kind, a.n_joints, a.robot, a.cutting_coefficients, a.blend_time) == (
        b.kind,
        b.n_joints,
        b.robot,
        b.cutting_coefficients,
        b.blend_time,
    )
    laws = [(a.parameters, b.parameters)]
    while laws:
        x, y = laws.pop()
        for name, value in vars(x).items():
            if hasattr(value, "__dataclass_fields__"):
                laws.append((value, getattr(y, name)))
            else:
                np.testing.assert_array_equal(value, getattr(y, name), err_msg=name)


@pytest.mark.parametrize("nested", [False, True], ids=["dotted", "nested"])
@pytest.mark.parametrize("name", sorted(p.stem for p in CONFIG.glob("*.yaml")))
def test_per_joint_arrays_by_joint_name_equal_the_positional_lists(tmp_path, name, nested):
    positional = yaml.safe_load((CONFIG / f"{name}.yaml").read_text())["controller"]["ros__parameters"]
    path = write(tmp_path, by_joint_name(positional, nested))
    assert "controller.kp: [" not in path.read_text()  # the file really is by name
    assert_same_config(load_parameters_file(path), load_parameters_file(CONFIG / f"{name}.yaml"))


def test_by_joint_name_takes_the_joints_from_the_model_without_controller_robot():
    positional = BASE_FUZZY | {"controller.u_scale": 3.0}
    config = parse_parameters(by_joint_name(positional, nested=False), joint_names=ROBOT8)
    assert_same_config(config, parse_parameters(positional, n_joints=8))
    with pytest.raises(ParameterError, match=r"'controller.e_range' by joint name needs the robot's joint names"):
        parse_parameters(by_joint_name(positional, nested=False), n_joints=8)


PD_BY_NAME = {"controller.type": "id_pd", "controller.robot": "robot8"} | {
    f"controller.{gain}.{joint}": value for gain, value in (("kp", 100.0), ("kv", 20.0)) for joint in ROBOT8
}  # line 3: type, 4: robot, 5-12: kp by joint, 13-20: kv by joint, 21: the change (one key per line)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            {"controller.kp.joint_7": 1.0},
            r"params.yaml:21: parameter 'controller.kp' unknown joint 'joint_7' \(controller.kp.joint_7\); "
            r"the joints: \['joint_1', .*'platform_x_d'\]",
        ),
        (
            {"controller.kv.platform_x_d": None},
            r"params.yaml:13: parameter 'controller.kv' missing joint 'platform_x_d'",
        ),
        ({"controller.robot": "robot6"}, r"params.yaml:11: parameter 'controller.kp' unknown joint 'platform_y_b'"),
        (
            {"controller.kp.joint_2": -1.0},
            r"params.yaml:6: parameter 'controller.kp' every value must be positive and finite; "
            r"joint index 1 \(joint_2\) is -1.0",
        ),
        ({"controller.kv.joint_3": "fast"}, r"params.yaml:15: parameter 'controller.kv' expected a list of numbers"),
        ({"controller.kp": [1.0] * 8}, r"params.yaml:21: parameter 'controller.kp' give it as a list or by joint"),
        (
            {"controller.ki.joint_1": 1.0},
            r"params.yaml:21: parameter 'controller.ki.joint_1' not used by controller.type 'id_pd'",
        ),
        ({"controller.kp.joint_1.p": 1.0}, r"params.yaml:21: unknown parameter\(s\) \['controller.kp.joint_1.p'\]"),
    ],
)
def test_bad_by_name_entries_name_the_parameter_joint_file_and_line(tmp_path, change, message):
    params = {k: v for k, v in (PD_BY_NAME | change).items() if v is not None}
    path = tmp_path / "params.yaml"
    path.write_text("controller:\n  ros__parameters:\n" + "".join(f"    {k}: {v}\n" for k, v in params.items()))
    with pytest.raises(ParameterError, match=message):
        load_parameters_file(path)


def test_a_nested_joint_map_is_checked_like_dotted_names(tmp_path):
    path = tmp_path / "nested.yaml"
    path.write_text(
        "controller:\n  ros__parameters:\n    controller.type: id_pd\n    controller.robot: robot6\n"
        "    controller.kv: [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]\n    controller.kp:\n"
        + "".join(f"      joint_{i}: 100.0\n" for i in (1, 2, 3, 4, 6))
    )
    with pytest.raises(ParameterError, match=r"nested.yaml:7: parameter 'controller.kp' missing joint 'joint_5'"):
        load_parameters_file(path)
    path.write_text(path.read_text() + "      joint_5: 100.0\n")
    np.testing.assert_array_equal(load_parameters_file(path).parameters.kp, [100.0] * 6)


def test_runtime_switch_keeps_the_by_name_entries_the_new_law_uses():
    flat = PD_BY_NAME | {"controller.type": "fuzzy", "controller.e_range.joint_1": 0.1, "controller.u_scale": None}
    used = PARAMETER_SCHEMA.used(flat | {"controller.other": 1.0})
    assert used == {"controller.type": "fuzzy", "controller.robot": "robot8", "controller.e_range.joint_1": 0.1}
    assert set(PARAMETER_SCHEMA.used(PD_BY_NAME)) == set(PD_BY_NAME)
