"""`millbot sim`: the node graph's cores in one process, without DDS, in lockstep (no rclpy).

Planner (plan_run), plant (PlantRun) and controller (ControllerRun) are the very objects the nodes wrap, fed
with the very parameters and message-rounded values the nodes see (trajectory times in whole nanoseconds,
plan_info through YAML), so a lockstep `millbot run` and `millbot sim` of one scenario give the same numbers.
The result is written as a bag with the same topics as the recorder's, so `millbot compare` reads both.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from scipy.spatial.transform import Rotation

from millbot_dynamics.model import load_robot
from millbot_dynamics.parameters import ParameterError
from millbot_dynamics.plant_run import PlanSummary, PlantRun
from millbot_dynamics.urdf import to_urdf
from millbot_fuzzy_ctrl.controller_run import STATE_ROWS, ControllerRun
from millbot_fuzzy_ctrl.parameters import parse_parameters
from millbot_planner.planner_config import PlannedRun, plan_run

from . import messages
from .bagio import BagWriter
from .scenario import Scenario


@dataclass(frozen=True)
class SimResult:
    """Time series of one simulated run (k = 0..n_steps), SI units."""

    planned: PlannedRun
    stamps_ns: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    applied_torque: np.ndarray
    command: np.ndarray
    q_desired: np.ndarray
    qd_desired: np.ndarray
    controller_state: np.ndarray
    tool_wrench: np.ndarray
    generalized_force: np.ndarray
    law: str
    wall_time: float

    @property
    def simulated_time(self) -> float:
        """Simulated seconds."""
        return float(self.stamps_ns[-1]) / 1e9


def simulate(scenario: Scenario) -> SimResult:
    """Run the scenario's planner, plant and controller cores in lockstep in this process."""
    params = scenario.node_parameters
    if params["plant"]["mode"] != "lockstep":
        raise ParameterError(f"{scenario.source}: millbot sim runs lockstep only (scenario.mode is {params['plant']['mode']!r})")
    robot = load_robot(params["plant"]["robot"])
    planned = plan_run(load_robot(params["planner"]["robot"]), params["planner"])
    trajectory = planned.trajectory.as_transmitted()
    info = yaml.safe_load(yaml.safe_dump(planned.info))
    plant = PlantRun(robot, params["plant"], PlanSummary.from_info(trajectory.q[0], trajectory.qd[0], info))
    controller_values = params["controller"]
    config = parse_parameters(controller_values, robot.n_joints, source=scenario.controller_file)
    controller = ControllerRun(robot, config, trajectory, controller_values, info)
    steps, n = plant.n_steps + 1, robot.n_joints
    series = {name: np.zeros((steps, n)) for name in ("q", "qd", "applied", "command", "q_d", "qd_d", "force")}
    block, wrench = np.zeros((steps, STATE_ROWS, n)), np.zeros((steps, 6))
    stamps = np.arange(steps, dtype=np.int64) * plant.period_ns
    started = time.perf_counter()
    for k in range(steps):
        state = plant.state
        tau, q_d, qd_d, block[k] = controller.compute(int(stamps[k]) / 1e9, state.q, state.qd)
        for name, value in (("q", state.q), ("qd", state.qd), ("applied", state.applied_torque), ("command", tau),
                            ("q_d", q_d), ("qd_d", qd_d), ("force", state.generalized_force)):
            series[name][k] = value
        wrench[k] = state.tool_wrench
        if k + 1 < steps:
            plant.step(tau)
    return SimResult(planned, stamps, series["q"], series["qd"], series["applied"], series["command"], series["q_d"],
                     series["qd_d"], block, wrench, series["force"], config.kind, time.perf_counter() - started)


def write_bag(result: SimResult, scenario: Scenario, bag_dir: str | Path) -> Path:
    """Write a simulated run as a millbot bag (same topics and layouts as the recorder's)."""
    planned, stamps = result.planned, result.stamps_ns
    names = planned.trajectory.joint_names
    robot = load_robot(scenario.node_parameters["plant"]["robot"])
    t = stamps / 1e9
    with BagWriter(bag_dir, custom_data={"millbot.source": "millbot sim"}) as bag:
        bag.write_run_info(scenario.to_yaml())
        plan_ns = np.round(planned.plan.t * 1e9).astype(np.int64)
        bag.write("/millbot/trajectory", 0, messages.encode_trajectory(
            names, plan_ns / 1e9, planned.trajectory.q, planned.trajectory.qd, planned.trajectory.qdd))
        bag.write("/millbot/tool_path", 0, messages.encode_path(
            plan_ns, planned.plan.position, Rotation.from_matrix(planned.plan.rotation).as_quat()))
        bag.write("/millbot/plan_info", 0, messages.encode_string(yaml.safe_dump(planned.info)))
        bag.write("/robot_description", 0, messages.encode_string(to_urdf(robot)))
        bag.write_series("/clock", stamps, messages.encode_clock(stamps))
        bag.write_series("/joint_states", stamps, messages.encode_joint_states(
            stamps, names, result.q, result.qd, result.applied_torque))
        bag.write_series("/millbot/command", stamps, messages.encode_joint_states(
            stamps, names, result.q_desired, result.qd_desired, result.command, frame_id=result.law))
        bag.write_series("/millbot/controller_state", stamps, messages.encode_controller_state(t, result.controller_state))
        bag.write_series("/millbot/cutting_wrench", stamps, messages.encode_wrenches(stamps, result.tool_wrench))
        bag.write_series("/millbot/generalized_force", stamps, messages.encode_generalized_force(t, result.generalized_force))
        bag.write("/millbot/plant_status", int(stamps[-1]), messages.encode_string(yaml.safe_dump(
            {"state": "finished", "step": int(len(stamps) - 1), "message": "millbot sim"})))
        bag.close(complete=True, stop_reason="finished")
    return Path(bag_dir)
