"""The one parameter-schema system (millbot_common.parameters): declarations, per-joint arrays, messages."""

import pytest

from millbot_common.parameters import (
    Parameter,
    ParameterError,
    Schema,
    Source,
    at_least,
    greater_than,
    one_of,
    positive,
    read_parameters_file,
    validate,
)

JOINTS = ("joint_1", "joint_2", "platform_x_d")
SCHEMA = (
    Parameter("rate", 1000.0, "Hz", positive),
    Parameter("count", 1, "how many", at_least(1)),
    Parameter("mode", "a", "a or b", one_of("a", "b")),
    Parameter("limit", None, "per-joint limit", greater_than(0.0), type="double_array", per_joint=True),
    Parameter("offsets", [0.0], "any array"),
)


def test_declarations_give_ros_types_and_defaults():
    assert [spec.ros_type for spec in SCHEMA] == ["double", "integer", "string", "double_array", "double_array"]
    assert validate(SCHEMA, {}, "test") == {"rate": 1000.0, "count": 1, "mode": "a", "limit": None, "offsets": [0.0]}
    assert validate(SCHEMA, {"rate": 5, "offsets": [1, 2]}, "test")["rate"] == 5.0


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"colour": 1, "rate": 1.0}, r"^node 'x': unknown parameter\(s\) \['colour'\]; known: \["),
        ({"rate": "fast"}, r"^node 'x': parameter 'rate' must be a finite number, got 'fast'$"),
        ({"rate": 0.0}, r"^node 'x': parameter 'rate' must be positive and finite, got 0.0$"),
        ({"count": 0}, r"^node 'x': parameter 'count' must be >= 1, got 0$"),
        ({"count": 1.5}, r"^node 'x': parameter 'count' must be an integer, got 1.5$"),
        ({"mode": "c"}, r"^node 'x': parameter 'mode' must be one of \['a', 'b'\], got 'c'$"),
        ({"offsets": [1.0, "x"]}, r"^node 'x': parameter 'offsets' must be a list of numbers"),
    ],
)
def test_node_schema_messages(values, message):
    with pytest.raises(ParameterError, match=message):
        validate(SCHEMA, values, "node 'x'", joints=JOINTS)


def test_lengths_fix_array_lengths_by_name():
    with pytest.raises(ParameterError, match=r"parameter 'offsets' must have 3 entries, got 2"):
        validate(SCHEMA, {"offsets": [1.0, 2.0]}, "test", lengths={"offsets": 3})


def test_a_per_joint_array_by_name_equals_the_list_in_joint_order():
    by_list = validate(SCHEMA, {"limit": [1.0, 2, 3.0]}, "test", joints=JOINTS)
    by_name = validate(SCHEMA, {"limit.platform_x_d": 3.0, "limit.joint_1": 1.0, "limit.joint_2": 2}, "t", None, JOINTS)
    assert by_list == by_name and by_name["limit"] == [1.0, 2.0, 3.0]


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"limit.joint_1": 1.0, "limit.joint_2": 1.0}, r"^f.yaml:3: parameter 'limit' missing joint 'platform_x_d'"),
        (
            {"limit.joint_1": 1.0, "limit.joint_2": 1.0, "limit.platform_x_d": 1.0, "limit.joint_9": 1.0},
            r"^f.yaml:6: parameter 'limit' unknown joint 'joint_9' \(limit.joint_9\)",
        ),
        ({"limit": [1.0, 1.0]}, r"^f.yaml:3: parameter 'limit' expected 3 values \(one per joint\), got 2$"),
        (
            {"limit": [1.0, 0.0, 1.0]},
            r"^f.yaml:3: parameter 'limit' every value must be > 0.0; joint index 1 \(joint_2\) is 0.0$",
        ),
        ({"limit": [1.0] * 3, "limit.joint_1": 1.0}, r"^f.yaml:3: parameter 'limit' give it as a list or by joint"),
        ({"limit.joint_1.x": 1.0}, r"^f.yaml:3: unknown parameter\(s\) \['limit.joint_1.x'\]"),
    ],
)
def test_per_joint_errors_name_parameter_joint_file_and_line(values, message):
    source = Source("f.yaml", {key: line for line, key in enumerate(values, start=3)})  # one key per line
    with pytest.raises(ParameterError, match=message):
        validate(SCHEMA, values, source, joints=JOINTS)


def test_without_joint_names_the_first_list_fixes_the_count():
    assert validate(SCHEMA, {"limit": [1.0, 2.0]}, "test")["limit"] == [1.0, 2.0]
    with pytest.raises(ParameterError, match=r"parameter 'limit' expected 2 values"):
        validate(SCHEMA, {"limit": [1.0]}, "test", joints=2)
    with pytest.raises(ParameterError, match=r"parameter 'limit' by joint name needs the robot's joint names"):
        validate(SCHEMA, {"limit.joint_1": 1.0}, "test", joints=2)


def test_a_selector_picks_the_used_parameters():
    schema = Schema(
        (
            Parameter("kind", None, "which", type="string", required=True),
            Parameter("gain", None, "the gain", positive, type="double_array", required=True, per_joint=True),
            Parameter("scale", 1.0, "the scale", greater_than(0.0)),
        ),
        selector="kind",
        uses={"p": ("gain",), "s": ("scale",)},
    )
    assert schema.used_by("p") == {"kind", "gain"} and schema.joint_entries(("j1", "j2")) == ["gain.j1", "gain.j2"]
    assert schema.validate({"kind": "p", "gain.j1": 2.0}, Source(), joints=("j1",))["gain"] == [2.0]
    for values, message in [
        ({}, r"^parameter 'kind' missing; expected one of \['p', 's'\]$"),
        ({"kind": "q"}, r"^parameter 'kind' unknown value 'q'; expected one of \['p', 's'\]$"),
        ({"kind": "p"}, r"^parameter 'gain' missing; required by kind 'p' \(the gain\)$"),
        ({"kind": "s", "gain.j1": 1.0}, r"^parameter 'gain.j1' not used by kind 's'; remove it$"),
        ({"kind": "s", "other": 1.0}, r"^unknown parameter\(s\) \['other'\]; known: \["),
        ({"kind": "s", "scale": 0.0}, r"^parameter 'scale' must be > 0.0, got 0.0$"),
    ]:
        with pytest.raises(ParameterError, match=message):
            schema.validate(values, Source(), joints=("j1",))


def test_params_files_flatten_nested_joint_maps_like_ros(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text(
        "/**:\n  ros__parameters:\n    rate: 5.0\nnode:\n  ros__parameters:\n    limit:\n      joint_1: 1.0\n"
        "    limit.joint_2: 2.0\n    x: {limit: {platform_x_d: 3.0}}\n"
    )
    values, lines = read_parameters_file(path, "node")
    assert values == {"rate": 5.0, "limit.joint_1": 1.0, "limit.joint_2": 2.0, "x.limit.platform_x_d": 3.0}
    assert lines == {"rate": 3, "limit.joint_1": 7, "limit.joint_2": 8, "x.limit.platform_x_d": 9}


OPTIONAL = (
    Parameter("limit", [0.0], "per-joint, [0] or []: none", positive, per_joint=True, unset=([0.0], [])),
    Parameter("gain", None, "per-joint", positive, type="double_array", per_joint=True),
    Parameter("offset", [0.0], "xyz, [0] or []: none", length=3, unset=([0.0], [])),
)


@pytest.mark.parametrize("unset", [[0.0], [0], []])
def test_unset_values_are_kept_as_given_unchecked_and_do_not_fix_the_joint_count(unset):
    values = validate(OPTIONAL, {"limit": unset, "gain": [1.0, 2.0], "offset": unset}, "test")
    assert values == {"limit": [float(v) for v in unset], "gain": [1.0, 2.0], "offset": [float(v) for v in unset]}


def test_a_mapping_value_is_by_joint_name():
    by_map = validate(OPTIONAL, {"limit": {"platform_x_d": 3.0, "joint_1": 1.0, "joint_2": 2}}, "test", joints=JOINTS)
    assert by_map["limit"] == [1.0, 2.0, 3.0]
    for values, message in [
        ({"limit": [0.0], "limit.joint_1": 1.0}, r"^t: parameter 'limit' give it as a list or by joint name, not both"),
        ({"limit": {"joint_9": 1.0}}, r"^t: parameter 'limit' unknown joint 'joint_9' \(limit.joint_9\)"),
        ({"limit": {"joint_1": 1.0}}, r"^t: parameter 'limit' missing joint 'joint_2'"),
        ({"limit": [0.0, 0.0, 1.0]}, r"^t: parameter 'limit' every value must be positive and finite; joint index 0"),
        ({"offset": [1.0]}, r"^t: parameter 'offset' must have 3 entries, got 1$"),
    ]:
        with pytest.raises(ParameterError, match=message):
            validate(OPTIONAL, values, "t", joints=JOINTS)
