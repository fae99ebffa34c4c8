"""Find a millbot data file: the source tree's config/ when present, else the package's ament share dir."""

from __future__ import annotations

import os
from pathlib import Path

# config/<kind> folder of the source tree for each package (the same folders are installed to share/<pkg>/config).
CONFIG_KIND = {
    "millbot_dynamics": "robots",
    "millbot_planner": "toolpaths",
    "millbot_cutting": "cutting",
    "millbot_fuzzy_ctrl": "controllers",
    "millbot_bringup": "scenarios",
}


class ConfigNotFoundError(ValueError, FileNotFoundError):
    """A named data file exists neither in the source tree's config/<kind> nor in the package's share dir."""


def config_root() -> Path | None:
    """The repository's config/ folder (MILLBOT_ROOT or relative to this source file), if it exists."""
    candidates = [Path(os.environ["MILLBOT_ROOT"]) / "config"] if "MILLBOT_ROOT" in os.environ else []
    candidates.append(Path(__file__).resolve().parents[3] / "config")
    return next((c for c in candidates if c.is_dir()), None)


def resolve_config(package: str, name: str) -> Path:
    """Path of data file ``name`` of ``package`` (e.g. 'millbot_dynamics', 'millbot.yaml')."""
    root = config_root()
    folder = root / CONFIG_KIND[package] if root is not None else None
    if folder is not None and (folder / name).is_file():
        return folder / name
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError as exc:  # pragma: no cover - ament_index is part of the ROS wheels
        raise ConfigNotFoundError(f"{name}: not found (no source tree, no ament index)") from exc
    try:
        share = Path(get_package_share_directory(package))
    except PackageNotFoundError as exc:
        raise ConfigNotFoundError(f"{name}: not found in {folder} and {package} is not in the ament index") from exc
    path = share / "config" / name
    if not path.is_file():
        raise ConfigNotFoundError(f"{name}: not found in {folder} nor in {share / 'config'}")
    return path
