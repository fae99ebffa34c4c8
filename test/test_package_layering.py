"""The package map of docs/ARCHITECTURE.md holds in the source: which millbot package may import which, and which
modules (the ROS shell) may import rclpy. Read from the import statements of every module (ast), so a new import
that breaks the layering fails here by name."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
MAY_IMPORT = {  # docs/ARCHITECTURE.md, "Packages"
    "millbot_common": set(),
    "millbot_cutting": set(),
    "millbot_dynamics": {"millbot_common", "millbot_cutting"},
    "millbot_planner": {"millbot_common", "millbot_cutting", "millbot_dynamics"},
    "millbot_fuzzy_ctrl": {"millbot_common", "millbot_cutting", "millbot_dynamics"},
    "millbot_bringup": {
        "millbot_common",
        "millbot_cutting",
        "millbot_dynamics",
        "millbot_planner",
        "millbot_fuzzy_ctrl",
    },
}
ROS_SHELL = {  # the only modules that may import rclpy
    "millbot_common": {"ros_support"},
    "millbot_dynamics": {"plant_node"},
    "millbot_planner": {"planner_node"},
    "millbot_fuzzy_ctrl": {"controller_node"},
    "millbot_bringup": {"recorder_node", "runner"},
}


def imported_packages(module: Path) -> set[str]:
    """Top-level names of every absolute import of a module."""
    names = set()
    for node in ast.walk(ast.parse(module.read_text(), str(module))):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_every_package_imports_only_what_the_package_map_allows():
    assert {p.name for p in SRC.iterdir() if (p / p.name).is_dir()} == set(MAY_IMPORT)
    problems = []
    for package, allowed in MAY_IMPORT.items():
        for module in sorted((SRC / package / package).glob("*.py")):
            imports = imported_packages(module)
            for other in sorted(imports - allowed - {package}):
                if other.startswith("millbot_"):
                    problems.append(f"{package}/{module.name} imports {other}")
            if "rclpy" in imports and module.stem not in ROS_SHELL.get(package, set()):
                problems.append(f"{package}/{module.name} imports rclpy (core modules must not)")
    assert not problems, "\n".join(problems)
