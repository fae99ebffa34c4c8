"""`millbot sim`'s lockstep loop compiled (numba): CHUNK control steps of controller and plant per call.

The per-step Python path (ControllerRun.compute, then PlantRun.step) is what the nodes run. For the laws whose step
is the compiled kernels and elementwise arithmetic alone — the fuzzy law (seed 000 Eq. 34) and ID+PD with or without
its cutting prediction (seed 000 Eqs. 27–33) — this loop calls the very kernels (quintic Hermite sample, Mamdani
inference, RNEA, Q̂_cut, the plant's RK4 period) in the very order of the Python path's operations, so it gives the
same numbers bit for bit (test_bringup_compiled_loop.py) at a fraction of the cost: no Python between the kernels.
The time-only inputs are computed a chunk at a time beforehand: the plant's substep wrenches (Plant.period_wrenches)
and the controller's predicted wrenches (CuttingLoad.tool_wrenches). Other runs (laws with integral action, an ID
law with another predictor, a switch being blended, a streamed plan) keep the per-step path (``CompiledLoop.of``
returns None). A ControllerRun stepped here keeps its switch's last torque, not its law's last output.

numba stamps the cache of ``_run_chunk`` with this file only, while it compiles in kernels of other files:
``key_cache_on`` adds those files' fingerprint to the stamp (a stale cache would run the old kernels).
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

from millbot_dynamics import articulated, trajectory
from millbot_dynamics.articulated import _generalized_force, _plant_step, _rnea
from millbot_dynamics.plant import PlantState
from millbot_dynamics.plant_run import PlantRun
from millbot_dynamics.trajectory import JointWaypoints, _sample_one
from millbot_fuzzy_ctrl import fuzzy
from millbot_fuzzy_ctrl.controller_run import ControllerRun, CuttingPrediction
from millbot_fuzzy_ctrl.fuzzy import _infer
from millbot_fuzzy_ctrl.laws import FuzzyLaw, InverseDynamicsPD, MeasuredState

CHUNK = 1024  # control steps per compiled call (the time-only inputs of a chunk are computed in one batch)
_FUZZY, _ID_PD = 0, 1
_NO_TABLES = (np.zeros((2, 0)), np.zeros((2, 0), np.int64), np.zeros((2, 0)), np.zeros((2, 0)))  # ID laws: no Mamdani


@numba.njit(cache=True, nogil=True)
def _run_chunk(  # pragma: no cover - compiled
    law, times, last_step, traj_t, traj_q, traj_qd, traj_qdd, hint,
    fuzzy_inputs, fuzzy_take, fuzzy_outputs, fuzzy_weights, kp, kv, predicted,
    c_joints, c_bodies, c_gravity, c_frame_joints, c_tool_placement,
    p_joints, p_bodies, p_gravity, p_frame_joints, p_tool_placement, limit, h, plant_wrenches,
    q, qd, applied, load, wrench,
    q_out, qd_out, applied_out, force_out, wrench_out, command_out, q_d_out, qd_d_out, block_out,
):  # fmt: skip
    """Steps k = 0..len(times) − 1 of a chunk from the plant state (q, q̇, applied τ, Q_cut, W_E) at its first step:
    store the state, compute τ (ControllerRun.compute), step the plant (Plant.step) unless k is ``last_step``; returns
    the state after the chunk and −1, or, at a τ that is not finite (which Plant.step refuses), the state at that
    step and k."""
    n = q.shape[0]
    reference, e, de = np.empty((3, n)), np.empty(n), np.empty(n)
    tau_d, tau, u, acceleration, prediction = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for k in range(times.size):
        q_out[k], qd_out[k], applied_out[k], force_out[k], wrench_out[k] = q, qd, applied, load, wrench
        _sample_one(traj_t, traj_q, traj_qd, traj_qdd, times[k], hint, reference)
        q_d, qd_d, qdd_d = reference[0], reference[1], reference[2]
        for j in range(n):
            e[j], de[j] = q[j] - q_d[j], qd[j] - qd_d[j]
        _rnea(c_joints, c_bodies, c_gravity, q_d, qd_d, qdd_d, tau_d)  # τ_d of the controller state
        levels = block_out[k, 4:]
        if law == _FUZZY:  # FuzzyLaw.compute: τ = τ_d + u(q − q_d, q̇ − q̇_d)
            _infer(e, de, fuzzy_inputs, fuzzy_take, fuzzy_outputs, fuzzy_weights, u, levels)
            for j in range(n):
                tau[j] = tau_d[j] + u[j]
        else:  # InverseDynamicsPD.compute: τ = RNEA(q, q̇, q̈_d + K_V ė + K_P e) − Q̂_cut, e = q_d − q
            for j in range(n):
                acceleration[j] = (qdd_d[j] + kv[j] * (qd_d[j] - qd[j])) + kp[j] * (q_d[j] - q[j])
            _rnea(c_joints, c_bodies, c_gravity, q, qd, acceleration, tau)
            if predicted.shape[0]:
                _generalized_force(c_joints, c_bodies, c_frame_joints, c_tool_placement, q, predicted[k], prediction)
                for j in range(n):
                    tau[j] = tau[j] - prediction[j]
            levels[:] = 0.0
        for j in range(n):
            block_out[k, 0, j], block_out[k, 1, j] = e[j], de[j]
            block_out[k, 2, j], block_out[k, 3, j] = tau[j] - tau_d[j], tau_d[j]
            command_out[k, j], q_d_out[k, j], qd_d_out[k, j] = tau[j], q_d[j], qd_d[j]
        if k == last_step:
            break
        if not np.isfinite(tau).all():
            return q, qd, applied, load, wrench, k
        applied = tau.copy()
        if limit.size:  # np.clip(τ, −limit, limit)
            for j in range(n):
                applied[j] = min(max(applied[j], -limit[j]), limit[j])
        q, qd, load = _plant_step(
            p_joints, p_bodies, p_gravity, p_frame_joints, p_tool_placement, q, qd, applied, load, h, plant_wrenches[k]
        )
        wrench = plant_wrenches[k, -1]
    return q, qd, applied, load, wrench, -1


def sources_fingerprint(paths: Iterable[Path]) -> str:
    """SHA-256 of the files' bytes, in order."""
    digest = hashlib.sha256()
    for path in paths:
        digest.update(Path(path).read_bytes())
    return digest.hexdigest()


def key_cache_on(dispatcher: numba.core.registry.CPUDispatcher, paths: Iterable[Path]) -> None:
    """Make the numba cache of ``dispatcher`` valid for today's ``paths`` only, as for its own file: numba stamps a
    cache index with the source of the decorated function, and loads it whatever the kernels it calls into became."""
    index = getattr(getattr(dispatcher, "_cache", None), "_cache_file", None)  # None: NUMBA_DISABLE_JIT, no cache
    if index is not None:
        index._source_stamp = (index._source_stamp, sources_fingerprint(paths))


CALLEE_SOURCES = tuple(Path(module.__file__) for module in (articulated, trajectory, fuzzy))  # kernels it calls
key_cache_on(_run_chunk, CALLEE_SOURCES)


@dataclass
class CompiledLoop:
    """The compiled lockstep loop of one ControllerRun and PlantRun (``of``), run chunk by chunk (``run``)."""

    controller: ControllerRun
    plant: PlantRun

    @classmethod
    def of(cls, controller: ControllerRun, plant: PlantRun) -> CompiledLoop | None:
        """The loop of a run it supports (fuzzy or ID+PD law, no switch blending, a whole plan), else None."""
        law = controller.switch.law
        supported = type(law) in (FuzzyLaw, InverseDynamicsPD) and not controller.switch.blending
        supported = supported and law.model is controller.robot  # the kernel takes the controller robot's chain
        if type(law) is InverseDynamicsPD:
            prediction = law.cutting_load
            supported = supported and (
                prediction is None or (type(prediction) is CuttingPrediction and prediction.load.robot is law.model)
            )
        return cls(controller, plant) if supported and type(controller.trajectory) is JointWaypoints else None

    def run(
        self, first: int, stop: int, steps: int, times: list[float], out: dict[str, np.ndarray], offset: int = 0
    ) -> None:
        """Steps first..stop − 1 of a run of ``steps`` (k + 1 = steps: no plant step) at the times[k − offset], stored
        in rows k − offset of ``out``."""
        controller, plant_run = self.controller, self.plant
        plant, state, law = plant_run.plant, plant_run.state, controller.switch.law
        if not controller.started:  # ControllerRun.compute's first call
            controller.switch.reset(MeasuredState(state.q, state.qd))
            controller.started = True
        count = stop - first
        chunk_times = np.array(times[first - offset : stop - offset])
        fuzzy_law = type(law) is FuzzyLaw
        tables = law.fuzzy.tables if fuzzy_law else _NO_TABLES
        # writable copies of the (read-only) gains, as the dummies: one compiled signature for every law
        gains = (np.zeros(0), np.zeros(0)) if fuzzy_law else (np.array(law.gains.kp), np.array(law.gains.kv))
        predictor = None if fuzzy_law else law.cutting_load
        predicted = np.zeros((0, 6)) if predictor is None else predictor.load.tool_wrenches(chunk_times)
        c, p = controller.robot.chain, plant.chain
        limit = np.zeros(0) if plant.limit is None else plant.limit
        rows = {name: array[first - offset : stop - offset] for name, array in out.items()}
        trajectory = controller.trajectory
        q, qd, applied, load, wrench, refused = _run_chunk(
            _FUZZY if fuzzy_law else _ID_PD, chunk_times, steps - 1 - first,
            trajectory.t, trajectory.q, trajectory.qd, trajectory.qdd, trajectory.hint,
            *tables, *gains, predicted,
            c.joints, c.bodies, c.gravity, c.frame_joints, c.tool_placement,
            p.joints, p.bodies, p.gravity, p.frame_joints, p.tool_placement, limit,
            plant.settings.period / plant.settings.substeps, plant.period_wrenches(first + 1, count),
            state.q, state.qd, state.applied_torque, state.generalized_force, state.tool_wrench,
            rows["q"], rows["qd"], rows["applied"], rows["force"], rows["wrench"], rows["command"], rows["q_d"],
            rows["qd_d"], rows["block"],
        )  # fmt: skip
        step = first + refused if refused >= 0 else min(stop, steps - 1)
        time_s = step * plant.settings.period_ns / 1e9
        plant_run.state = plant.state = PlantState(step, time_s, q, qd, applied, load, wrench)
        last = rows["command"][refused if refused >= 0 else count - 1]
        controller.switch.last_torque = last.copy()
        if refused >= 0:  # Plant.step's own refusal
            raise ValueError(f"torque must be {len(q)} finite values, got {last!r}")
