"""The colcon workspace installs every node where `ros2 run` looks for it (ament index prefix + lib/<pkg>)."""

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_prefix, get_package_share_directory, get_resource

ROOT = Path(__file__).resolve().parents[1]
EXECUTABLES = {
    "millbot_dynamics": ["plant"],
    "millbot_planner": ["planner"],
    "millbot_fuzzy_ctrl": ["controller"],
    "millbot_bringup": ["recorder", "millbot"],
    "millbot_cutting": [],
    "millbot_common": [],
}


@pytest.mark.parametrize("package", sorted(EXECUTABLES))
def test_package_is_registered_and_executables_are_where_ros2_run_looks(package):
    content, prefix = get_resource("packages", package)  # what `ros2 pkg prefix` uses
    assert Path(prefix) == Path(get_package_prefix(package))
    assert Path(prefix).is_relative_to(ROOT / "ros2_ws" / "install"), (
        f"{package} resolved outside the workspace: {prefix}"
    )
    for executable in EXECUTABLES[package]:
        path = Path(prefix) / "lib" / package / executable  # `ros2 run <pkg> <exe>` looks exactly here
        assert path.is_file() and os.access(path, os.X_OK), f"{path} missing or not executable"
    share = Path(get_package_share_directory(package))
    assert (share / "package.xml").is_file()


@pytest.mark.parametrize("package", sorted(EXECUTABLES))
def test_package_xml_is_format_3_ament_python(package):
    source = ROOT / "src" / package
    root = ET.parse(source / "package.xml").getroot()
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == package
    assert root.find("export/build_type").text == "ament_python"
    assert (source / "resource" / package).is_file()
    setup_cfg = (source / "setup.cfg").read_text()
    assert f"install_scripts=$base/lib/{package}" in setup_cfg and f"script_dir=$base/lib/{package}" in setup_cfg


def test_config_files_are_installed_to_share():
    share = Path(get_package_share_directory("millbot_dynamics"))
    assert (share / "config" / "millbot.yaml").is_file()


def test_algorithmic_cores_do_not_import_rclpy():
    """Functional core, thin ROS shell: only *_node.py, ros_support.py and the bringup runner may import rclpy."""
    offenders = []
    for path in (ROOT / "src").glob("*/*/*.py"):
        if path.name.endswith("_node.py") or path.name == "ros_support.py" or path.parent.name == "millbot_bringup":
            continue
        if "import rclpy" in path.read_text() or "from rclpy" in path.read_text():
            offenders.append(str(path.relative_to(ROOT)))
    assert not offenders, f"rclpy imported in core modules: {offenders}"
