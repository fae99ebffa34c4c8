"""millbot_fuzzy_ctrl: control laws (seed 000 §4–6, seed 004 §IV) as pure numpy cores; the node is separate."""
from millbot_fuzzy_ctrl.fuzzy import (
    RULE_TABLE,
    TERMS,
    FuzzyDomains,
    FuzzyOutput,
    MamdaniController,
    fuzzy_adjustment,
    fuzzy_inference,
)

__all__ = [
    "RULE_TABLE",
    "TERMS",
    "FuzzyDomains",
    "FuzzyOutput",
    "MamdaniController",
    "fuzzy_adjustment",
    "fuzzy_inference",
]
