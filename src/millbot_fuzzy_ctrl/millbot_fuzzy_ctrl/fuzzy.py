"""Exact Mamdani max–min fuzzy controller with centre-of-area output (seed 000 §5, Eqs. 34–45).

Per joint i the controller maps the position error e_i and the velocity error ė_i to a torque
adjustment u_i = τ_i − τ_i^d (Eq. 34).  Sign convention of THIS module: the fuzzy inputs are
*measured − desired* (e = q − q_d, ė = q̇ − q̇_d) and u is added to τ^d; with it the rules of
Table 3 push back against the error (e PB → u NB).

Fuzzification (Eqs. 36–40, Table 2, Fig. 4): five terms NB, NS, Z, PS, PB per variable, triangles
centred at 0, 1/4, 1/2, 3/4, 1 of the domain [y_min, y_max] with half-width h = (y_max − y_min)/4;
NB and PB are shoulders (membership 1 beyond the ends).  Inputs outside their domain are clamped
to it, which is the same as evaluating the shoulders there.

Inference (Eqs. 41–44): the 25 rules of Table 3, min for AND, min for implication (each output
term is clipped at its firing level), max for aggregation.  The five clip levels λ_k (the largest
firing strength of the rules concluding term k) are the "membership of the output terms" of
seed 000 Figs. 17–18.

Defuzzification (Eq. 45): centre of area of the aggregated membership over the output domain
S' = [u_min, u_max], computed EXACTLY.  In normalised coordinates z = (u − u_min)/h ∈ [0, 4]
the aggregated curve is μ(z) = max_k min(λ_k, T_k(z)), T_k(z) = max(0, 1 − |z − k|).  On each
unit interval [k, k + 1] only T_k (falling) and T_{k+1} (rising) are non-zero, so the region
under μ is the union of the clipped terms, and only neighbours overlap.  By inclusion–exclusion
the area and first moment are sums of closed-form integrals of piecewise-linear pieces whose
breakpoints are the term centres, the clip points z = k ± (1 − λ_k) and the crossing points of
neighbouring clipped terms:

* clipped full triangle k (k = 1, 2, 3):  area λ(2 − λ), centroid k (symmetric);
* clipped shoulder NB/PB (half triangle inside S'):  area λ(2 − λ)/2, moment about its centre
  ±λ(3 − 3λ + λ²)/6 (towards the interior);
* overlap of neighbours k, k + 1:  min(λ_k, λ_{k+1}, T_k, T_{k+1}) is a tent clipped at
  m = min(λ_k, λ_{k+1}, 1/2), area m(1 − m), centroid k + 1/2.

u = u_min + h · moment / area.  The surface is odd, symmetric in the normalised inputs (Table 3
is symmetric), bounded by |u − u_mid| ≤ 5/6 of the half-width (a lone PB/NB shoulder), and
monotone along the e and ė axes; it is NOT globally monotone (max aggregation of two rules that
conclude the same term, e.g. NB from e ∈ {Z, PS}, makes small off-axis ripples).  Since the
inputs are clamped, at least one rule fires with strength ≥ 1/2, so the area is never zero.
One compiled kernel (numba, ``_infer``) evaluates all of it for every joint: 1.4 us for 8 joints where the numpy
version took 60 us (its sums run in another order than numpy's matrix product: results move by a few ulps). NaN
inputs propagate to NaN outputs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

TERMS: tuple[str, ...] = ("NB", "NS", "Z", "PS", "PB")
"""Linguistic values of every variable, in order of increasing value (seed 000 Table 2)."""

RULE_TABLE: tuple[tuple[str, ...], ...] = (
    ("PB", "PB", "PB", "PS", "Z"),  # e = NB
    ("PB", "PS", "PS", "Z", "NS"),  # e = NS
    ("PB", "PS", "Z", "NS", "NB"),  # e = Z
    ("PS", "Z", "NS", "NS", "NB"),  # e = PS
    ("Z", "NS", "NB", "NB", "NB"),  # e = PB
)
"""Seed 000 Table 3 as printed: row = position-error term, column = velocity-error term."""

RULE_OUTPUT: NDArray[np.intp] = np.array([[TERMS.index(t) for t in row] for row in RULE_TABLE])
"""Table 3 as output-term indices, RULE_OUTPUT[i_e, i_de] ∈ {0..4} (0 = NB)."""

# Rules grouped by concluded output term: every term of Table 3 concludes exactly five rules, so
# _RULE_GROUPS[member, term] lists them and the max aggregation (Eq. 43) is a max over `member`.
_RULE_GROUPS = np.argsort(RULE_OUTPUT.ravel(), kind="stable").reshape(5, 5).T
assert np.all(RULE_OUTPUT.ravel()[_RULE_GROUPS] == np.arange(5)), "Table 3: five rules per output term"


def _area_moment_weights() -> NDArray[np.float64]:
    """Weights mapping features [V, V², V³], V = [λ_0..λ_4, m_0..m_3], to (area, moment about z = 2)."""
    half_width = np.array([0.5, 1.0, 1.0, 1.0, 0.5])  # shoulders are half triangles inside S'
    offset = np.arange(5.0) - 2.0  # term centre relative to the domain midpoint
    overlap_offset = np.arange(4.0) - 1.5  # overlap centroid k + 1/2, relative
    shoulder = np.array([1.0, 0.0, 0.0, 0.0, -1.0]) / 6.0  # ±λ(3 − 3λ + λ²)/6 of NB, PB
    weights = np.zeros((2, 3, 9))  # [area|moment, power-1, feature]
    # clipped terms: area w·λ(2 − λ) = w·(2λ − λ²), moment w·(k − 2)·(2λ − λ²) + shoulder moments
    weights[0, 0, :5], weights[0, 1, :5] = 2.0 * half_width, -half_width
    moment_q = half_width * offset
    weights[1, 0, :5] = 2.0 * moment_q + 3.0 * shoulder
    weights[1, 1, :5] = -moment_q - 3.0 * shoulder
    weights[1, 2, :5] = shoulder
    # overlaps of neighbours (subtracted): area m(1 − m) = m − m², moment (k + 1/2 − 2)·(m − m²)
    weights[0, 0, 5:], weights[0, 1, 5:] = -1.0, 1.0
    weights[1, 0, 5:], weights[1, 1, 5:] = -overlap_offset, overlap_offset
    return weights.reshape(2, 27)


_AREA_MOMENT = _area_moment_weights()


@numba.njit(cache=True, nogil=True)
def _infer(e, de, inputs, take, outputs, weights, u, levels):  # pragma: no cover
    """u (n,) and clip levels (5, n) of the inputs e, ė (n,): Eqs. 36-45 (see MamdaniController); compiled.

    ``inputs`` rows: scale and offset of [e, ė] to z ∈ [0, 4]; ``take`` rows: the flat μ indices of each rule's e and
    ė terms; ``outputs`` rows: the u domain's midpoint and quarter width."""
    n = u.size
    mu = np.empty(5 * 2 * n)
    for j in range(2 * n):
        x = e[j] if j < n else de[j - n]
        z = np.minimum(np.maximum(x * inputs[0, j] + inputs[1, j], 0.0), 4.0)  # clamp: shoulders, Eqs. 36, 40
        for term in range(5):
            mu[term * 2 * n + j] = np.maximum(1.0 - abs(z - term), 0.0)  # triangles, Eqs. 36-40
    for term in range(5):
        for j in range(n):
            level = 0.0
            for member in range(5):  # AND = min, aggregation = max over the five rules concluding the term (NaN stays)
                flat = (member * 5 + term) * n + j
                level = np.maximum(level, np.minimum(mu[take[0, flat]], mu[take[1, flat]]))
            levels[term, j] = level
    features = np.empty(27)
    for j in range(n):
        for k in range(5):
            features[k] = levels[k, j]
        for k in range(4):
            features[5 + k] = np.minimum(np.minimum(levels[k, j], levels[k + 1, j]), 0.5)  # neighbour overlaps
        for k in range(9):
            v = features[k]
            features[9 + k] = v * v
            features[18 + k] = v * v * v
        area = moment = 0.0
        for k in range(27):
            area += weights[0, k] * features[k]
            moment += weights[1, k] * features[k]
        u[j] = outputs[0, j] + outputs[1, j] * (moment / area)  # exact centre of area, Eq. 45


def _domain_bounds(name: str, value: ArrayLike, n_joints: int) -> tuple[NDArray, NDArray]:
    """Parse a domain given as half-width(s) (scalar or (n,)) or (min, max) pairs ((n, 2) or (1, 2))."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim <= 1:
        half = np.atleast_1d(arr)
        lo, hi = -half, half
    elif arr.ndim == 2 and arr.shape[1] == 2:
        lo, hi = arr[:, 0], arr[:, 1]
    else:
        raise ValueError(f"{name}: expected half-widths (n,) or (min, max) pairs (n, 2), got shape {arr.shape}")
    if lo.shape[0] not in (1, n_joints):
        raise ValueError(f"{name}: expected {n_joints} joints, got {lo.shape[0]}")
    return np.broadcast_to(lo, (n_joints,)), np.broadcast_to(hi, (n_joints,))


def _n_domain_rows(value: ArrayLike) -> int:
    arr = np.asarray(value, dtype=float)
    return 1 if arr.ndim == 0 else int(arr.shape[0])


def _frozen(arr: NDArray) -> NDArray:
    arr = np.array(arr, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class FuzzyDomains:
    """Per-joint physical value domains [min, max] of e, ė and u (seed 000 Eq. 35, Table 6)."""

    e_min: NDArray[np.float64]
    e_max: NDArray[np.float64]
    de_min: NDArray[np.float64]
    de_max: NDArray[np.float64]
    u_min: NDArray[np.float64]
    u_max: NDArray[np.float64]

    @classmethod
    def from_ranges(
        cls,
        e_range: ArrayLike,
        de_range: ArrayLike,
        u_range: ArrayLike,
        n_joints: int | None = None,
        u_scale: float = 1.0,
    ) -> FuzzyDomains:
        """Build domains from half-widths or (min, max) pairs; u_scale widens the u domain (seed 000 §6.3)."""
        if n_joints is None:
            n_joints = max(_n_domain_rows(r) for r in (e_range, de_range, u_range))
        e = _domain_bounds("e_range", e_range, n_joints)
        de = _domain_bounds("de_range", de_range, n_joints)
        u = _domain_bounds("u_range", u_range, n_joints)
        return cls(*e, *de, *u).scaled(u_scale)

    def __post_init__(self) -> None:
        fields = ("e_min", "e_max", "de_min", "de_max", "u_min", "u_max")
        for name in fields:
            object.__setattr__(self, name, _frozen(np.atleast_1d(getattr(self, name))))
        n = self.e_min.shape[0]
        for name in fields:
            if getattr(self, name).shape != (n,):
                raise ValueError(f"FuzzyDomains.{name}: expected shape ({n},), got {getattr(self, name).shape}")
        for var in ("e", "de", "u"):
            lo, hi = getattr(self, f"{var}_min"), getattr(self, f"{var}_max")
            bad = np.flatnonzero(~(np.isfinite(lo) & np.isfinite(hi) & (hi > lo)))
            if bad.size:
                j = int(bad[0])
                raise ValueError(
                    f"{var}_range: domain of joint index {j} must be finite with min < max "
                    f"(half-width > 0), got [{lo[j]}, {hi[j]}]"
                )

    @property
    def n_joints(self) -> int:
        """Number of joints (length of every domain array)."""
        return int(self.e_min.shape[0])

    def scaled(self, u_scale: float) -> FuzzyDomains:
        """Widen the output domain by u_scale about its midpoint (seed 000 §6.3, Figs. 17–18: ×3, ×5)."""
        if not (np.isfinite(u_scale) and u_scale > 0):
            raise ValueError(f"u_scale: must be positive and finite, got {u_scale!r}")
        mid, half = 0.5 * (self.u_max + self.u_min), 0.5 * (self.u_max - self.u_min)
        return FuzzyDomains(
            self.e_min, self.e_max, self.de_min, self.de_max, mid - u_scale * half, mid + u_scale * half
        )


class FuzzyOutput(NamedTuple):
    """Crisp adjustment u (n,) and output-term clip levels λ (n, 5), columns NB..PB (seed 000 Figs. 17–18)."""

    u: NDArray[np.float64]
    activation: NDArray[np.float64]


class MamdaniTables(NamedTuple):
    """The arrays the compiled inference ``_infer`` reads besides e, ė (its docstring says what each row holds)."""

    inputs: NDArray[np.float64]
    take: NDArray[np.int64]
    outputs: NDArray[np.float64]
    weights: NDArray[np.float64]


class MamdaniController:
    """Exact Mamdani max–min controller over joints (seed 000 Eqs. 36–45, Table 3), built once per domain set."""

    def __init__(self, domains: FuzzyDomains) -> None:
        self.domains = domains
        n = domains.n_joints
        self.n_joints = n
        lo = np.concatenate((domains.e_min, domains.de_min))
        width = np.concatenate((domains.e_max - domains.e_min, domains.de_max - domains.de_min))
        scale = 4.0 / width  # input → normalised z ∈ [0, 4]
        joints = np.arange(n)
        # flat indices into μ of shape (5, 2n): rows = terms, columns = [e joints, ė joints]
        e_terms, de_terms = np.divmod(_RULE_GROUPS, 5)
        self.tables = MamdaniTables(
            np.stack((scale, -lo * scale)),
            np.stack(
                ((e_terms[:, :, None] * 2 * n + joints).ravel(), (de_terms[:, :, None] * 2 * n + n + joints).ravel())
            ),
            np.stack((0.5 * (domains.u_min + domains.u_max), 0.25 * (domains.u_max - domains.u_min))),
            _AREA_MOMENT,
        )
        self.infer(np.zeros(n), np.zeros(n))  # numba loads (or compiles) the kernel now, not at a node's first step

    def _check(self, name: str, value: ArrayLike) -> NDArray:
        arr = np.asarray(value, dtype=float)
        if arr.shape != (self.n_joints,):
            raise ValueError(f"{name}: expected shape ({self.n_joints},), got {arr.shape}")
        return arr

    def infer(self, e: ArrayLike, de: ArrayLike) -> FuzzyOutput:
        """Adjustment u and the output-term activation levels together (seed 000 Eqs. 43–45, Figs. 17–18)."""
        u, levels = np.empty(self.n_joints), np.empty((5, self.n_joints))
        _infer(self._check("e", e), self._check("de", de), *self.tables, u, levels)
        return FuzzyOutput(u, levels.T)

    def activation(self, e: ArrayLike, de: ArrayLike) -> NDArray[np.float64]:
        """Output-term clip levels λ_k = max over rules concluding k of min(μ_e, μ_ė) (Eqs. 43–44), shape (n, 5)."""
        return self.infer(e, de).activation

    def adjustment(self, e: ArrayLike, de: ArrayLike) -> NDArray[np.float64]:
        """Torque adjustment u = τ − τ^d (Eq. 34) for inputs e = q − q_d, ė = q̇ − q̇_d, shape (n,)."""
        return self.infer(e, de).u


def fuzzy_inference(
    e: ArrayLike, de: ArrayLike, e_range: ArrayLike, de_range: ArrayLike, u_range: ArrayLike, u_scale: float = 1.0
) -> FuzzyOutput:
    """One-shot exact Mamdani inference (seed 000 Eqs. 36–45): u and output-term activation levels."""
    n = np.atleast_1d(np.asarray(e, dtype=float)).shape[0]
    controller = MamdaniController(FuzzyDomains.from_ranges(e_range, de_range, u_range, n, u_scale))
    return controller.infer(np.atleast_1d(e), np.atleast_1d(de))


def fuzzy_adjustment(
    e: ArrayLike, de: ArrayLike, e_range: ArrayLike, de_range: ArrayLike, u_range: ArrayLike, u_scale: float = 1.0
) -> NDArray[np.float64]:
    """Torque adjustment u = τ − τ^d per joint (seed 000 Eq. 34) from e = q − q_d, ė = q̇ − q̇_d (Eqs. 36–45).

    Ranges are half-widths of symmetric domains (scalar or (n,)) or (min, max) pairs ((n, 2)).
    For repeated calls build a MamdaniController once instead.
    """
    return fuzzy_inference(e, de, e_range, de_range, u_range, u_scale).u
