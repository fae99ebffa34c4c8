"""ament_python package millbot_planner (see package.xml)."""
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "millbot_planner"
config_files = sorted(str(f) for f in Path("config").rglob("*") if f.is_file()) if Path("config").exists() else []
setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        *((f"share/{PACKAGE}/{Path(f).parent}", [f]) for f in config_files),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    entry_points={
        "console_scripts": [
            "planner = millbot_planner.planner_node:main",
        ],
    },
)
