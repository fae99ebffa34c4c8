"""Joint-space control laws with one interface: inverse dynamics + PD/PID and the Mamdani fuzzy law.

Interface (in the spirit of ros2_controllers' update loop): a law is built from an immutable
dynamics model and validated, frozen parameters; ``reset(state)`` clears its internal state
(integrators, time), ``compute(t, state, reference) -> tau`` returns the drive torques for one
control step.  ``state`` = (q, q̇), ``reference`` = (q_d, q̇_d, q̈_d), numpy arrays of length n, SI.

Plant convention (millbot_dynamics): M(q) q̈ + C(q, q̇) q̇ + G(q) = τ + Q_cut, where Q_cut = Jᵀ W_cut
is the generalized force of the wrench the workpiece exerts on the tool.  Hence the computed-torque
compensation SUBTRACTS the predicted cutting load (seed 000 Eq. 27 and seed 004 Eqs. 27–28 write
"+ Q" with Q on the other side of the equation of motion).

Error conventions:
* inverse-dynamics laws: e = q_d − q, ė = q̇_d − q̇ (seed 000 Eq. 29, seed 004 Eqs. 32–33);
* fuzzy law: the fuzzy inputs are measured − desired, q − q_d and q̇ − q̇_d (see fuzzy.py).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from millbot_fuzzy_ctrl.fuzzy import FuzzyDomains, FuzzyOutput, MamdaniController

Vector = NDArray[np.float64]
CuttingLoadPredictor = Callable[[float, Vector, Vector], Vector]
"""Predicted generalized cutting force Q̂_cut(t, q, q̇) (n,), same sign as the plant's Q_cut."""


class MeasuredState(NamedTuple):
    """Measured joint positions q and velocities q̇ (rad | m, rad/s | m/s)."""

    q: Vector
    qd: Vector


class JointReference(NamedTuple):
    """Desired q_d, q̇_d, q̈_d from the planner (seed 000 Eq. 29)."""

    q: Vector
    qd: Vector
    qdd: Vector


@runtime_checkable
class RobotDynamics(Protocol):
    """Rigid-body model M(q) q̈ + C(q, q̇) q̇ + G(q) = τ (seed 000 Eq. 8, seed 004 Eq. 18), numpy, SI."""

    @property
    def n_joints(self) -> int: ...

    def mass_matrix(self, q: Vector) -> Vector: ...

    def coriolis(self, q: Vector, qd: Vector) -> Vector:
        """The VECTOR C(q, q̇) q̇."""
        ...

    def gravity(self, q: Vector) -> Vector: ...

    def inverse_dynamics(self, q: Vector, qd: Vector, qdd: Vector) -> Vector:
        """M(q) q̈ + C(q, q̇) q̇ + G(q)."""
        ...


class ControlLaw(Protocol):
    """What every law (and the bumpless switch) offers the controller node."""

    @property
    def n_joints(self) -> int: ...

    def reset(self, state: MeasuredState) -> None: ...

    def compute(self, t: float, state: MeasuredState, reference: JointReference) -> Vector: ...


# ---------------------------------------------------------------------------------------------
# parameters


def positive_vector(name: str, value: ArrayLike, n_joints: int | None = None) -> Vector:
    """Validate a per-joint array of positive finite numbers (seed 000 Eqs. 30–31: k_i > 0); read-only copy."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected a list of numbers, got {value!r}") from exc
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"{name}: expected a non-empty 1-D list of numbers, got shape {arr.shape}")
    if n_joints is not None and arr.shape[0] != n_joints:
        raise ValueError(f"{name}: expected {n_joints} values (one per joint), got {arr.shape[0]}")
    bad = np.flatnonzero(~(np.isfinite(arr) & (arr > 0)))
    if bad.size:
        raise ValueError(
            f"{name}: every value must be positive and finite; joint index {int(bad[0])} is {float(arr[bad[0]])!r}"
        )
    arr.setflags(write=False)
    return arr


class _PerJointParameters:
    """Mixin for frozen dataclasses whose fields are per-joint positive vectors of one common length."""

    def __post_init__(self) -> None:
        n = None
        for f in fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if f.metadata.get("per_joint", True) and not isinstance(value, _PerJointParameters):
                object.__setattr__(self, f.name, positive_vector(f.name, value, n))
                n = getattr(self, f.name).shape[0]

    @property
    def n_joints(self) -> int:
        """Number of joints the parameters are for."""
        return int(getattr(self, fields(self)[0].name).shape[0])  # type: ignore[arg-type]

    def check_joints(self, n_joints: int) -> None:
        """Raise ValueError naming the first parameter whose length differs from the model's n_joints."""
        for f in fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if isinstance(value, _PerJointParameters):
                value.check_joints(n_joints)
            elif f.metadata.get("per_joint", True) and value.shape[0] != n_joints:
                raise ValueError(f"{f.name}: expected {n_joints} values (model.n_joints), got {value.shape[0]}")


@dataclass(frozen=True)
class PDGains(_PerJointParameters):
    """Diagonal gains K_P (1/s²) and K_V (1/s) of u = q̈_d + K_V ė + K_P e (seed 000 Eqs. 28, 30–31)."""

    kp: Vector
    kv: Vector


@dataclass(frozen=True)
class PIDGains(PDGains):
    """PD gains plus K_I (1/s³) and the anti-windup clamp |K_I ∫e dt| ≤ i_clamp (acceleration units)."""

    ki: Vector
    i_clamp: Vector


@dataclass(frozen=True)
class FuzzyParameters(_PerJointParameters):
    """Half-widths of the symmetric domains of e, ė, u (seed 000 Eq. 35, Table 6) and the u scale (§6.3)."""

    e_range: Vector
    de_range: Vector
    u_range: Vector
    u_scale: float = field(default=1.0, metadata={"per_joint": False})

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (isinstance(self.u_scale, (int, float)) and np.isfinite(self.u_scale) and self.u_scale > 0):
            raise ValueError(f"u_scale: must be a positive finite number, got {self.u_scale!r}")

    def domains(self) -> FuzzyDomains:
        """The symmetric domains [−r, r] with the output domain widened by u_scale."""
        return FuzzyDomains.from_ranges(self.e_range, self.de_range, self.u_range, self.n_joints, self.u_scale)


@dataclass(frozen=True)
class FuzzyPIDParameters(_PerJointParameters):
    """Fuzzy law parameters plus the PID unit's gains (seed 000 §6.3, Figs. 19–20)."""

    fuzzy: FuzzyParameters = field(metadata={"per_joint": False})
    pid: PIDGains = field(metadata={"per_joint": False})

    def __post_init__(self) -> None:
        if self.fuzzy.n_joints != self.pid.n_joints:
            raise ValueError(f"kp: expected {self.fuzzy.n_joints} values like e_range, got {self.pid.n_joints}")

    @property
    def n_joints(self) -> int:
        """Number of joints the parameters are for."""
        return self.fuzzy.n_joints


LawParameters = PDGains | PIDGains | FuzzyParameters | FuzzyPIDParameters


# ---------------------------------------------------------------------------------------------
# shared pieces


def _state(law_n: int, state: MeasuredState) -> tuple[Vector, Vector]:
    q, qd = np.asarray(state[0], dtype=float), np.asarray(state[1], dtype=float)
    if q.shape != (law_n,) or qd.shape != (law_n,):
        raise ValueError(f"state: expected q, qd of shape ({law_n},), got {q.shape} and {qd.shape}")
    return q, qd


def _reference(law_n: int, reference: JointReference) -> tuple[Vector, Vector, Vector]:
    q_d, qd_d, qdd_d = (
        np.asarray(reference[0], float),
        np.asarray(reference[1], float),
        np.asarray(reference[2], float),
    )
    if not (q_d.shape == qd_d.shape == qdd_d.shape == (law_n,)):
        raise ValueError(
            f"reference: expected q_d, qd_d, qdd_d of shape ({law_n},), got {q_d.shape}, {qd_d.shape}, {qdd_d.shape}"
        )
    return q_d, qd_d, qdd_d


class ErrorIntegrator:
    """K_I ∫ e dt with clamping anti-windup: the integral term is clipped to ±i_clamp after every update.

    Backward-Euler (the current error times the step since the previous call).  The first call after
    ``reset`` only records the time; a repeated call at the same t does not integrate again.
    """

    def __init__(self, ki: Vector, i_clamp: Vector) -> None:
        self.ki, self.i_clamp = ki, i_clamp
        self.term = np.zeros_like(ki)
        self._t_last: float | None = None

    def reset(self) -> None:
        """Zero the integral term and forget the time."""
        self.term = np.zeros_like(self.ki)
        self._t_last = None

    def update(self, t: float, e: Vector) -> Vector:
        """Advance to time t with error e and return the clamped term K_I ∫ e dt."""
        if self._t_last is not None:
            dt = t - self._t_last
            if dt < 0:
                raise ValueError(f"t: time went backwards ({t} < {self._t_last}); call reset() first")
            self.term = np.clip(self.term + self.ki * e * dt, -self.i_clamp, self.i_clamp)
        self._t_last = t
        return self.term


# ---------------------------------------------------------------------------------------------
# laws


class InverseDynamicsPD:
    """τ = M(q)(q̈_d + K_V ė + K_P e) + C(q, q̇)q̇ + G(q) − Q̂_cut (seed 000 Eqs. 27–33, seed 004 Eqs. 27–35).

    Computed as one inverse-dynamics call RNEA(q, q̇, u).  ``cutting_load`` predicts Q̂_cut with the
    controller's own coefficient set (PD1 = Table 5 case 1, PD2 = case 2); None means Q̂ = 0.
    """

    kind = "id_pd"

    def __init__(self, model: RobotDynamics, gains: PDGains, cutting_load: CuttingLoadPredictor | None = None) -> None:
        gains.check_joints(model.n_joints)
        self.model, self.gains, self.cutting_load = model, gains, cutting_load
        self.n_joints: int = model.n_joints

    def reset(self, state: MeasuredState) -> None:
        """No internal state."""
        _state(self.n_joints, state)

    def _acceleration(self, t: float, e: Vector, de: Vector, qdd_d: Vector) -> Vector:
        return qdd_d + self.gains.kv * de + self.gains.kp * e

    def compute(self, t: float, state: MeasuredState, reference: JointReference) -> Vector:
        """Drive torques for one control step (Eq. 27 with the PD signal of Eq. 28)."""
        q, qd = _state(self.n_joints, state)
        q_d, qd_d, qdd_d = _reference(self.n_joints, reference)
        tau = self.model.inverse_dynamics(q, qd, self._acceleration(t, q_d - q, qd_d - qd, qdd_d))
        if self.cutting_load is not None:
            tau = tau - self.cutting_load(t, q, qd)
        return tau


class InverseDynamicsPID(InverseDynamicsPD):
    """Inverse dynamics + PID: u = q̈_d + K_V ė + K_P e + K_I ∫e dt (seed 000 §6.3, Fig. 20), clamped integral."""

    kind = "id_pid"

    def __init__(self, model: RobotDynamics, gains: PIDGains, cutting_load: CuttingLoadPredictor | None = None) -> None:
        super().__init__(model, gains, cutting_load)
        self.integrator = ErrorIntegrator(gains.ki, gains.i_clamp)

    def reset(self, state: MeasuredState) -> None:
        """Zero the integral and forget the time."""
        super().reset(state)
        self.integrator.reset()

    def _acceleration(self, t: float, e: Vector, de: Vector, qdd_d: Vector) -> Vector:
        return super()._acceleration(t, e, de, qdd_d) + self.integrator.update(t, e)


class FuzzyLaw:
    """τ = τ_d + u, τ_d = M(q_d)q̈_d + C(q_d, q̇_d)q̇_d + G(q_d), u = fuzzy(q − q_d, q̇ − q̇_d) (seed 000 §5, Fig. 7).

    The inner loop is the inverse dynamics of the model WITHOUT any cutting force, evaluated on the
    DESIRED motion (Fig. 7 computes τ_d from the desired trajectory, so it is independent of the
    measurement noise); the outer loop is the exact Mamdani controller.  This law never sees a
    cutting coefficient.  ``last_output`` keeps u and the output-term activations of the last step.
    """

    kind = "fuzzy"

    def __init__(self, model: RobotDynamics, params: FuzzyParameters) -> None:
        params.check_joints(model.n_joints)
        self.model, self.params = model, params
        self.fuzzy = MamdaniController(params.domains())
        self.last_output: FuzzyOutput | None = None
        self.last_tau_d: Vector | None = None  # τ_d of the last step (the controller state reports it)
        self.n_joints: int = model.n_joints

    def reset(self, state: MeasuredState) -> None:
        """Forget the last output."""
        _state(self.n_joints, state)
        self.last_output, self.last_tau_d = None, None

    def _extra(self, t: float, q: Vector, qd: Vector, q_d: Vector, qd_d: Vector) -> Vector | None:
        return None

    def compute(self, t: float, state: MeasuredState, reference: JointReference) -> Vector:
        """Drive torques τ = τ_d + u for one control step (Eq. 34)."""
        q, qd = _state(self.n_joints, state)
        q_d, qd_d, qdd_d = _reference(self.n_joints, reference)
        output = self.last_output = self.fuzzy.infer(q - q_d, qd - qd_d)
        tau_d = self.last_tau_d = self.model.inverse_dynamics(q_d, qd_d, qdd_d)
        extra = self._extra(t, q, qd, q_d, qd_d)
        return tau_d + output.u if extra is None else tau_d + output.u + extra


class FuzzyPIDLaw(FuzzyLaw):
    """Fuzzy law plus a PID unit: τ = τ_d + u + M(q)(K_P e + K_V ė + K_I ∫e dt), e = q_d − q (seed 000 Figs. 19–20).

    The PID unit works in acceleration units scaled by the model's mass matrix (like the ID+PID law,
    so the gains of seed 000 Eqs. 46–47 carry over); its integral is clamped to ±i_clamp.  No cutting
    force model is used.
    """

    kind = "fuzzy_pid"

    def __init__(self, model: RobotDynamics, params: FuzzyPIDParameters) -> None:
        params.check_joints(model.n_joints)
        super().__init__(model, params.fuzzy)
        self.pid = params.pid
        self.integrator = ErrorIntegrator(params.pid.ki, params.pid.i_clamp)

    def reset(self, state: MeasuredState) -> None:
        """Zero the integral, forget the time and the last output."""
        super().reset(state)
        self.integrator.reset()

    def _extra(self, t: float, q: Vector, qd: Vector, q_d: Vector, qd_d: Vector) -> Vector:
        e = q_d - q
        acceleration = self.pid.kp * e + self.pid.kv * (qd_d - qd) + self.integrator.update(t, e)
        return self.model.mass_matrix(q) @ acceleration


LAW_CLASSES: dict[str, type] = {cls.kind: cls for cls in (InverseDynamicsPD, InverseDynamicsPID, FuzzyLaw, FuzzyPIDLaw)}
"""controller.type → law class."""

_PARAMETER_CLASSES: dict[str, type] = {
    "id_pd": PDGains,
    "id_pid": PIDGains,
    "fuzzy": FuzzyParameters,
    "fuzzy_pid": FuzzyPIDParameters,
}


def make_law(
    kind: str, model: RobotDynamics, params: LawParameters, cutting_load: CuttingLoadPredictor | None = None
) -> ControlLaw:
    """Build the law named ``kind`` (id_pd, id_pid, fuzzy, fuzzy_pid); fuzzy laws reject a cutting predictor."""
    if kind not in LAW_CLASSES:
        raise ValueError(f"controller.type: unknown law {kind!r}; expected one of {sorted(LAW_CLASSES)}")
    if type(params) is not _PARAMETER_CLASSES[kind]:
        raise ValueError(
            f"controller.type {kind!r} needs {_PARAMETER_CLASSES[kind].__name__}, got {type(params).__name__}"
        )
    if kind.startswith("fuzzy"):
        if cutting_load is not None:
            raise ValueError(f"controller.type {kind!r} uses no cutting force model; do not pass cutting_load")
        return LAW_CLASSES[kind](model, params)
    return LAW_CLASSES[kind](model, params, cutting_load)


# ---------------------------------------------------------------------------------------------
# bumpless switching


class BumplessSwitch:
    """Runs one law at a time and switches at a step boundary without a torque jump.

    At the first step after ``switch_to`` the offset Δ = τ_applied(last step) − τ_new(t_s) is
    recorded and the applied torque is τ = τ_new(t) + Δ · max(0, 1 − (t − t_s)/blend_time).
    Hence τ(t_s) equals the last applied torque exactly, and afterwards the extra change per step
    due to the blend is at most |Δ|·dt/blend_time (per joint), on top of the new law's own change:
        |τ(t_k) − τ(t_{k−1})| ≤ |τ_new(t_k) − τ_new(t_{k−1})| + |Δ| (t_k − t_{k−1}) / blend_time.
    blend_time = 0 is a hard switch.  The new law is reset from the current state at the switch.
    """

    def __init__(self, law: ControlLaw, blend_time: float) -> None:
        if not (np.isfinite(blend_time) and blend_time >= 0):
            raise ValueError(f"controller.blend_time: must be finite and >= 0, got {blend_time!r}")
        self.law, self.blend_time = law, float(blend_time)
        self.last_torque: Vector | None = None
        self.offset: Vector | None = None
        self._t_switch: float | None = None
        self._pending = False

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        return self.law.n_joints

    @property
    def blending(self) -> bool:
        """True while a switch offset is still being blended out."""
        return self._pending or self.offset is not None

    def reset(self, state: MeasuredState) -> None:
        """Reset the active law; forget the last torque and any blend."""
        self.law.reset(state)
        self.last_torque, self.offset, self._t_switch, self._pending = None, None, None, False

    def switch_to(self, law: ControlLaw, state: MeasuredState) -> None:
        """Make ``law`` active from the next compute() on (call between steps)."""
        if law.n_joints != self.law.n_joints:
            raise ValueError(f"switch_to: new law has {law.n_joints} joints, active law {self.law.n_joints}")
        law.reset(state)
        self.law, self._pending = law, True

    def compute(self, t: float, state: MeasuredState, reference: JointReference) -> Vector:
        """Torque of the active law plus the decaying switch offset."""
        tau = self.law.compute(t, state, reference)
        if self._pending:
            self._pending = False
            self.offset = None if self.last_torque is None or self.blend_time == 0 else self.last_torque - tau
            self._t_switch = t
        if self.offset is not None:
            weight = 1.0 - (t - self._t_switch) / self.blend_time
            if weight > 0:
                tau = tau + weight * self.offset
            else:
                self.offset = None
        self.last_torque = tau
        return tau
