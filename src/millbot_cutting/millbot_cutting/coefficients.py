"""Mechanistic cutting and edge force coefficients K_uc, K_ue of seed 000 Eq. 25 / seed 004 Eq. 26, in SI.

dF_u = K_uc a db + K_ue dS, u = t, r, a: K_uc in N/m^2 (force per chip area), K_ue in N/m (force per unit
edge length; for a flat end mill dS = dz, so K_ue is per unit axial depth, the convention under which the
edge coefficients are identified from average forces).  Seed 000 Table 5 gives two sets for Ti6Al4V
("case 1", "case 2"); seed 004 cites its coefficients from a reference without values, so the same sets
are used for the ball-end mill.  User sets are read from YAML in mm-based units (``from_yaml``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import yaml

_MM = 1e-3
# Accepted unit spellings -> factor to SI.
CUTTING_UNITS = {"N/mm^2": 1.0 / _MM**2, "N/mm2": 1.0 / _MM**2, "MPa": 1e6, "N/m^2": 1.0, "N/m2": 1.0, "Pa": 1.0}
EDGE_UNITS = {"N/mm": 1.0 / _MM, "N/m": 1.0}
# YAML key -> (field name, unit key)
_KEYS = {
    "Ktc": ("tangential_cutting", "cutting_unit"),
    "Krc": ("radial_cutting", "cutting_unit"),
    "Kac": ("axial_cutting", "cutting_unit"),
    "Kte": ("tangential_edge", "edge_unit"),
    "Kre": ("radial_edge", "edge_unit"),
    "Kae": ("axial_edge", "edge_unit"),
}
_OPTIONAL_KEYS = {"name", "source"}


@dataclass(frozen=True)
class Coefficients:
    """Cutting (N/m^2) and edge (N/m) force coefficients in the t, r, a directions (seed 000 Eq. 25)."""

    tangential_cutting: float  # K_tc
    radial_cutting: float  # K_rc
    axial_cutting: float  # K_ac
    tangential_edge: float  # K_te
    radial_edge: float  # K_re
    axial_edge: float  # K_ae
    name: str = ""

    def __post_init__(self) -> None:
        for field in (
            "tangential_cutting",
            "radial_cutting",
            "axial_cutting",
            "tangential_edge",
            "radial_edge",
            "axial_edge",
        ):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"Coefficients {self.name!r}: {field} must be a finite number, got {value!r}")
        if self.tangential_cutting <= 0.0:
            raise ValueError(
                f"Coefficients {self.name!r}: tangential_cutting must be > 0, got {self.tangential_cutting!r}"
            )

    @classmethod
    def from_mm_units(
        cls, name: str, ktc: float, krc: float, kac: float, kte: float, kre: float, kae: float
    ) -> Coefficients:
        """Set given in N/mm^2 (cutting) and N/mm (edge), as printed in seed 000 Table 5."""
        c, e = CUTTING_UNITS["N/mm^2"], EDGE_UNITS["N/mm"]
        return cls(ktc * c, krc * c, kac * c, kte * e, kre * e, kae * e, name)

    @classmethod
    def case(cls, number: int) -> Coefficients:
        """Seed 000 Table 5, case 1 or 2 (Ti6Al4V, carbide end mill)."""
        if number not in TABLE5:
            raise ValueError(f"Coefficients.case: seed 000 Table 5 has cases 1 and 2, got {number!r}")
        return TABLE5[number]

    @classmethod
    def named(cls, name: str) -> Coefficients:
        """Table 5 set by name: 'case1' or 'case2'."""
        sets = {s.name: s for s in TABLE5.values()}
        if name not in sets:
            raise ValueError(f"Coefficients.named: unknown set {name!r}; known: {sorted(sets)}")
        return sets[name]

    @classmethod
    def from_yaml(cls, path: str | Path) -> Coefficients:
        """User set from YAML with explicit ``cutting_unit``/``edge_unit`` fields, converted to SI."""
        path = Path(path)
        try:
            document = yaml.safe_load(path.read_text())
        except OSError as exc:
            raise ValueError(f"{path}: cannot read coefficient file ({exc.strerror})") from exc
        except yaml.YAMLError as exc:
            raise ValueError(f"{path}: invalid YAML: {exc}") from exc
        if not isinstance(document, dict) or not isinstance(document.get("coefficients"), dict):
            raise ValueError(f"{path}: expected a mapping with key 'coefficients'")
        table = document["coefficients"]
        unknown = set(table) - set(_KEYS) - _OPTIONAL_KEYS - {"cutting_unit", "edge_unit"}
        if unknown:
            raise ValueError(f"{path}: unknown key(s) coefficients.{', coefficients.'.join(sorted(map(str, unknown)))}")
        factors = {
            "cutting_unit": _unit_factor(path, table, "cutting_unit", CUTTING_UNITS),
            "edge_unit": _unit_factor(path, table, "edge_unit", EDGE_UNITS),
        }
        values = {}
        for key, (field, unit_key) in _KEYS.items():
            if key not in table:
                raise ValueError(f"{path}: missing key coefficients.{key}")
            value = table[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"{path}: coefficients.{key} must be a finite number, got {value!r}")
            values[field] = float(value) * factors[unit_key]
        if values["tangential_cutting"] <= 0.0:
            raise ValueError(f"{path}: coefficients.Ktc must be > 0, got {table['Ktc']!r}")
        return cls(**values, name=str(table.get("name", path.stem)))


def _unit_factor(path: Path, table: dict, key: str, units: dict[str, float]) -> float:
    if key not in table:
        raise ValueError(f"{path}: missing key coefficients.{key} (one of {sorted(units)})")
    unit = table[key]
    if unit not in units:
        raise ValueError(f"{path}: coefficients.{key} {unit!r} is not one of {sorted(units)}")
    return units[unit]


# Seed 000 Table 5 (N/mm^2, N/mm); the edge coefficients are the same in both cases.
TABLE5 = {
    1: Coefficients.from_mm_units("case1", 1825.0, 770.0, 735.0, 29.7, 55.7, 1.8),
    2: Coefficients.from_mm_units("case2", 1963.0, 646.0, 778.0, 29.7, 55.7, 1.8),
}
