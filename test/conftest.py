"""Shared test set-up: import the packages from the source tree when they are not installed."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for package in sorted((ROOT / "src").iterdir()):
    if package.is_dir() and str(package) not in sys.path:
        sys.path.insert(0, str(package))

from rosproc import ros_graph  # noqa: E402, F401  (the fixture of every graph test)
