"""Seed 000 Table 5 coefficient sets and user YAML sets (units converted to SI, errors name file and key)."""

from dataclasses import astuple, replace
from pathlib import Path

import pytest

from millbot_cutting import Coefficients

EXAMPLE = Path(__file__).resolve().parents[1] / "config" / "cutting" / "example_coefficients.yaml"
FIELDS = ("Ktc", "Krc", "Kac", "Kte", "Kre", "Kae")


def test_table5_cases_in_si():
    one, two = Coefficients.case(1), Coefficients.case(2)
    assert astuple(one)[:6] == pytest.approx((1825e6, 770e6, 735e6, 29.7e3, 55.7e3, 1.8e3), rel=1e-12)
    assert astuple(two)[:6] == pytest.approx((1963e6, 646e6, 778e6, 29.7e3, 55.7e3, 1.8e3), rel=1e-12)
    assert Coefficients.named("case1") is one and Coefficients.named("case2") is two
    with pytest.raises(ValueError, match="cases 1 and 2"):
        Coefficients.case(3)
    with pytest.raises(ValueError, match="case7"):
        Coefficients.named("case7")


def test_example_file_is_table5_case1():
    loaded = Coefficients.from_yaml(EXAMPLE)
    assert replace(loaded, name="case1") == Coefficients.case(1)
    assert loaded.name == "ti6al4v_table5_case1"


def write(tmp_path, body):
    path = tmp_path / "set.yaml"
    path.write_text(body)
    return path


def yaml_set(cutting_unit="N/mm^2", edge_unit="N/mm", values=(1825, 770, 735, 29.7, 55.7, 1.8), extra=""):
    lines = [f"  {key}: {value}" for key, value in zip(FIELDS, values)]
    return (
        f"coefficients:\n  cutting_unit: {cutting_unit}\n  edge_unit: {edge_unit}\n" + "\n".join(lines) + "\n" + extra
    )


def test_si_and_mpa_spellings_give_the_same_set(tmp_path):
    si = Coefficients.from_yaml(
        write(tmp_path, yaml_set("N/m^2", "N/m", (1825e6, 770e6, 735e6, 29.7e3, 55.7e3, 1.8e3)))
    )
    mpa = Coefficients.from_yaml(write(tmp_path, yaml_set("MPa", "N/mm")))
    assert astuple(si)[:6] == pytest.approx(astuple(Coefficients.case(1))[:6], rel=1e-12)
    assert astuple(mpa)[:6] == pytest.approx(astuple(si)[:6], rel=1e-12)
    assert si.name == "set"  # defaults to the file stem


@pytest.mark.parametrize(
    "body, message",
    [
        (yaml_set().replace("  Kre: 55.7\n", ""), "missing key coefficients.Kre"),
        (yaml_set(cutting_unit="kgf/mm^2"), r"coefficients.cutting_unit 'kgf/mm\^2' is not one of"),
        (yaml_set().replace("  edge_unit: N/mm\n", ""), "missing key coefficients.edge_unit"),
        (yaml_set().replace("Kac: 735", "Kac: lots"), "coefficients.Kac must be a finite number"),
        (yaml_set(extra="  Ktcc: 3\n"), "unknown key.*coefficients.Ktcc"),
        (yaml_set().replace("Ktc: 1825", "Ktc: -1"), "coefficients.Ktc must be > 0"),
        ("coefficients: [1, 2]\n", "expected a mapping with key 'coefficients'"),
        ("coefficients:\n  Ktc: [\n", "invalid YAML"),
    ],
)
def test_bad_files_name_file_and_key(tmp_path, body, message):
    path = write(tmp_path, body)
    with pytest.raises(ValueError, match=message) as error:
        Coefficients.from_yaml(path)
    assert str(path) in str(error.value)


def test_missing_file_is_reported(tmp_path):
    with pytest.raises(ValueError, match="cannot read coefficient file"):
        Coefficients.from_yaml(tmp_path / "absent.yaml")
