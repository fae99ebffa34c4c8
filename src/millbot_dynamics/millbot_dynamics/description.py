"""Robot description: the YAML data of config/robots, validated and converted to SI at load.

The file is in the seeds' units (mm, kg, kg·mm², rad) with an explicit ``units`` block; everything
returned here is SI (m, kg, kg·m², rad). See config/robots/millbot.yaml for the conventions
(standard DH, Cardan order Rx·Ry·Rz, inertia products as tensor entries).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from millbot_common.config_lookup import resolve_config

from .transforms import cardan_pose

LENGTH_SCALE = {"mm": 1e-3, "m": 1.0}
INERTIA_SCALE = {"kg*mm^2": 1e-6, "kg*m^2": 1.0}


class DescriptionError(ValueError):
    """A robot description file is malformed; the message names the file and the key."""


@dataclass(frozen=True)
class LinkInertia:
    """Mass, centre of mass (in the link frame) and inertia about the CoM (seed 004 Table 4), SI."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True)
class DHRow:
    """One standard DH row (seed 004 Table 1): {}^{i-1}A_i = Rz(θ)·Tz(d)·Tx(a)·Rx(α), SI."""

    d: float
    a: float
    alpha: float
    lower: float
    upper: float


@dataclass(frozen=True)
class PrismaticLink:
    """A platform link of seed 000 Table 1: fixed offset, then translation along ``axis``."""

    name: str
    axis: np.ndarray
    offset: np.ndarray
    lower: float
    upper: float
    inertia: LinkInertia


@dataclass(frozen=True)
class RobotDescription:
    """The whole robot system in SI: the 6-DOF arm, tool, jig and the optional 2-DOF platform."""

    source: str
    configuration: str
    gravity: np.ndarray
    joint_names: tuple[str, ...]
    dh: tuple[DHRow, ...]
    links: tuple[LinkInertia, ...]
    tool: np.ndarray
    jig: np.ndarray
    platform_base: np.ndarray | None
    platform: tuple[PrismaticLink, ...]
    home: np.ndarray

    @property
    def n_joints(self) -> int:
        """Number of generalized coordinates (6, or 8 with the platform)."""
        return len(self.joint_names)

    @property
    def has_platform(self) -> bool:
        """True for the 8-DOF robot + platform system of seed 000."""
        return bool(self.platform)


class _Reader:
    """Typed access to nested YAML keys with errors naming the file and the key path."""

    def __init__(self, source: str, length_unit: str, inertia_unit: str) -> None:
        self.source = source
        self.length = LENGTH_SCALE[length_unit]
        self.inertia_scale = INERTIA_SCALE[inertia_unit]

    def fail(self, key: str, what: str) -> DescriptionError:
        return DescriptionError(f"{self.source}: key '{key}': {what}")

    def get(self, node: Any, name: str, key: str) -> Any:
        if not isinstance(node, dict) or name not in node:
            raise self.fail(f"{key}.{name}" if key else name, "missing")
        return node[name]

    def number(self, node: Any, name: str, key: str) -> float:
        value = self.get(node, name, key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
            raise self.fail(f"{key}.{name}", f"expected a finite number, got {value!r}")
        return float(value)

    def vector(self, node: Any, name: str, key: str, size: int) -> np.ndarray:
        value = self.get(node, name, key)
        if not isinstance(value, list) or len(value) != size:
            raise self.fail(f"{key}.{name}", f"expected a list of {size} numbers, got {value!r}")
        return np.array([self.number(dict(v=v), "v", f"{key}.{name}[{i}]") for i, v in enumerate(value)])

    def pose(self, node: Any, name: str, key: str) -> np.ndarray:
        pose = self.get(node, name, key)
        xyz = self.vector(pose, "xyz", f"{key}.{name}", 3) * self.length
        return cardan_pose(xyz, self.vector(pose, "cardan", f"{key}.{name}", 3))

    def link_inertia(self, node: Any, key: str) -> LinkInertia:
        mass = self.number(node, "mass", key)
        if mass <= 0:
            raise self.fail(f"{key}.mass", f"must be positive, got {mass}")
        tensor_node = self.get(node, "inertia", key)
        c = {k: self.number(tensor_node, k, f"{key}.inertia") for k in ("xx", "yy", "zz", "xy", "yz", "zx")}
        tensor = (
            np.array([[c["xx"], c["xy"], c["zx"]], [c["xy"], c["yy"], c["yz"]], [c["zx"], c["yz"], c["zz"]]])
            * self.inertia_scale
        )
        if np.linalg.eigvalsh(tensor).min() <= 0:
            raise self.fail(f"{key}.inertia", "tensor is not positive definite")
        return LinkInertia(mass, self.vector(node, "com", key, 3) * self.length, tensor)


def load_description(path_or_name: str | Path = "robot6") -> RobotDescription:
    """Load a robot description (``robot6``, ``robot8``, a YAML path, or ``path.yaml:robot8``)."""
    text = str(path_or_name)
    configuration: str | None = None
    if text in ("robot6", "robot8"):
        path, configuration = resolve_config("millbot_dynamics", "millbot.yaml"), text
    else:
        if ":" in text and not Path(text).exists():
            text, configuration = text.rsplit(":", 1)
        path = Path(text)
        if not path.is_file():
            raise DescriptionError(f"robot description '{path_or_name}' not found (give robot6, robot8 or a file)")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise DescriptionError(f"{path}: not valid YAML: {exc}") from exc
    units = data.get("units", {}) if isinstance(data, dict) else {}
    if units.get("length") not in LENGTH_SCALE or units.get("inertia") not in INERTIA_SCALE:
        raise DescriptionError(
            f"{path}: key 'units': need length in {list(LENGTH_SCALE)} and inertia in {list(INERTIA_SCALE)}"
        )
    if units.get("angle") != "rad":
        raise DescriptionError(f"{path}: key 'units.angle': only 'rad' is supported")
    reader = _Reader(str(path), units["length"], units["inertia"])
    return _build(data, reader, configuration)


def _build(data: dict, reader: _Reader, configuration: str | None) -> RobotDescription:
    configurations = reader.get(data, "configurations", "")
    configuration = configuration or reader.get(data, "default_configuration", "")
    if configuration not in configurations:
        raise reader.fail("configurations", f"unknown configuration '{configuration}' (have {sorted(configurations)})")
    config_node, config_key = configurations[configuration], f"configurations.{configuration}"
    with_platform = bool(reader.get(config_node, "platform", config_key))

    robot = reader.get(data, "robot", "")
    dh_nodes, link_nodes = reader.get(robot, "dh", "robot"), reader.get(robot, "links", "robot")
    names = list(reader.get(robot, "joint_names", "robot"))
    if not (len(dh_nodes) == len(link_nodes) == len(names) == 6):
        raise reader.fail("robot", "need 6 dh rows, 6 links and 6 joint_names")
    dh = tuple(
        DHRow(
            d=reader.number(row, "d", f"robot.dh[{i}]") * reader.length,
            a=reader.number(row, "a", f"robot.dh[{i}]") * reader.length,
            alpha=reader.number(row, "alpha", f"robot.dh[{i}]"),
            lower=reader.number(row, "lower", f"robot.dh[{i}]"),
            upper=reader.number(row, "upper", f"robot.dh[{i}]"),
        )
        for i, row in enumerate(dh_nodes)
    )
    links = tuple(reader.link_inertia(node, f"robot.links[{i}]") for i, node in enumerate(link_nodes))

    platform: tuple[PrismaticLink, ...] = ()
    platform_base = None
    if with_platform:
        plat = reader.get(data, "platform", "")
        platform_base = reader.pose(plat, "base", "platform")
        plat_links = reader.get(plat, "links", "platform")
        platform = tuple(_prismatic(node, reader, f"platform.links[{i}]") for i, node in enumerate(plat_links))
        names += list(reader.get(plat, "joint_names", "platform"))
        if len(names) != 8 or len(platform) != 2:
            raise reader.fail("platform", "need 2 links and 2 joint_names")

    return RobotDescription(
        source=reader.source,
        configuration=configuration,
        gravity=reader.vector(data, "gravity", "", 3),
        joint_names=tuple(names),
        dh=dh,
        links=links,
        tool=reader.pose(robot, "tool", "robot"),
        jig=reader.pose(data, "jig", ""),
        platform_base=platform_base,
        platform=platform,
        home=reader.vector(config_node, "home", config_key, len(names)),
    )


def _prismatic(node: dict, reader: _Reader, key: str) -> PrismaticLink:
    axis_name = reader.get(node, "axis", key)
    if axis_name not in ("x", "y", "z"):
        raise reader.fail(f"{key}.axis", f"expected x, y or z, got {axis_name!r}")
    stroke = reader.vector(node, "stroke", key, 2) * reader.length
    return PrismaticLink(
        name=str(reader.get(node, "name", key)),
        axis=np.eye(3)["xyz".index(axis_name)],
        offset=reader.pose(node, "offset", key),
        lower=float(stroke[0]),
        upper=float(stroke[1]),
        inertia=reader.link_inertia(node, key),
    )
