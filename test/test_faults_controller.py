"""Controller killed (SIGKILL) mid-run, through the real node graph (runner's params files, private netns).

realtime: the plant notices the missing commands once the newest command is older than command_timeout,
switches to the safe reaction τ = G(q) − D q̇ (checked against the model, step by step) and reports it on
/millbot/plant_status; lockstep: the plant waits lockstep_timeout, then faults with a message naming the
state it waited for. Either way the recorder keeps everything up to the end, the bag opens and
`millbot compare` works on it.
"""

from __future__ import annotations

import signal
import time
from pathlib import Path

import numpy as np

from millbot_bringup import bagio
from millbot_bringup.cli import main as millbot
from millbot_dynamics.model import load_robot
from millbot_graph import (
    DETECTION_MARGIN_S,
    KILL_LAG_S,
    log_time,
    params_files,
    start_nodes,
    wait_for_steps,
    write_scenario,
)
from rosproc import RosGraph

RATE = 100.0  # realtime test rate (Hz) and command timeout (s): generous, because the 2-core
COMMAND_TIMEOUT = 0.1  # machine is shared (jitter episodes before the kill are tolerated and reported)
SAFE_DAMPING = 200.0
LOCKSTEP_TIMEOUT = 1.0  # s
# ID+PD with gains for a 100 Hz loop with a period of delay (K_V·dt = 0.4; the shipped files are tuned
# for 1 kHz lockstep: pd1's K_V = 300 1/s diverges at 200 Hz realtime, and so does fuzzy.yaml)
GENTLE_ID_PD = """controller:
  ros__parameters:
    controller.type: id_pd
    controller.robot: robot8
    controller.kp: [400.0, 400.0, 400.0, 400.0, 400.0, 400.0, 400.0, 400.0]
    controller.kv: [40.0, 40.0, 40.0, 40.0, 40.0, 40.0, 40.0, 40.0]
    controller.cutting_coefficients: case1
"""


def compare_works(bag: Path, out: Path, capsys) -> str:
    """`millbot compare` on the bag exits 0 and writes the summary; returns what it printed."""
    assert millbot(["compare", str(bag), "-o", str(out), "--no-figures"]) == 0
    assert (out / "summary.md").is_file() and (out / "summary.csv").is_file()
    return capsys.readouterr().out


def contiguous(t: np.ndarray, period: float) -> None:
    """Stamps are exactly 0, dt, 2 dt, … (nothing lost up to the end of the recording); only step 0 may repeat
    (the plant republishes it until the controller answers, and the controller answers each copy)."""
    assert np.all(t[1:][np.diff(t) == 0] == 0.0), t[:5]
    distinct = np.unique(t)
    np.testing.assert_allclose(distinct, np.arange(len(distinct)) * period, rtol=0, atol=1e-9)


def test_realtime_plant_applies_the_safe_reaction_when_the_controller_is_killed(
    ros_graph: RosGraph, tmp_path: Path, capsys
) -> None:
    controller = tmp_path / "gentle_id_pd.yaml"
    controller.write_text(GENTLE_ID_PD)
    # cutting: the safe reaction holds the feed (no cutting load from the detection on), holds against gravity and damps
    scenario = write_scenario(
        tmp_path / "rt.yaml",
        mode="realtime",
        control_rate=RATE,
        duration=2.0,
        controller=str(controller),
        plant={"command_timeout": COMMAND_TIMEOUT, "safe_damping": SAFE_DAMPING},
    )
    files = params_files(scenario, tmp_path / "run")
    nodes = start_nodes(ros_graph, files)
    nodes["plant"].wait_for(r"realtime clock started", timeout=40)
    time.sleep(0.6)
    killed_at = time.time()
    nodes["controller"].stop(signal.SIGKILL)
    detected_at = log_time(nodes["plant"], r"command timeout at t = ", timeout=10, after=killed_at)
    nodes["plant"].wait_for(r"finished: ", timeout=10)
    assert nodes["recorder"].wait(timeout=15) == 0

    run = bagio.read_run(tmp_path / "run" / "bag")
    period = 1.0 / RATE
    contiguous(run.t, period)
    assert run.t[-1] == 2.0 and run.complete  # the plant keeps stepping to the end of the plan
    last_command = run.command.t[-1]
    contiguous(run.command.t, period)  # the realtime clock starts with the command for step 0
    messages = list(dict.fromkeys(s["message"] for s in run.plant_status))  # distinct, in order
    episodes = [m for m in messages if m.startswith(("command timeout", "commands resumed"))]
    assert episodes and episodes[-1].startswith("command timeout"), messages  # the last one never ends
    t_detect = float(episodes[-1].split("t = ")[1].split(" s")[0])
    plant_last = float(episodes[-1].split("last command received: t = ")[1].split(" s")[0])
    # detected at the first step whose state is more than command_timeout newer than the last command the PLANT
    # received (its own view: under load a command can reach the recorder and not the plant in time) ...
    assert COMMAND_TIMEOUT < t_detect - plant_last <= COMMAND_TIMEOUT + period + 1e-9, (t_detect, plant_last)
    # ... and the bag holds every command up to that one, or up to the one before it if the SIGKILL fell between
    # the controller's sends to its two readers (the recorder after the plant; the other order only adds one)
    assert last_command >= plant_last - period - 1e-9, (last_command, plant_last)
    final = run.plant_status[-1]
    assert final["state"] == "finished" and final["timeouts"] >= round((2.0 - t_detect) * RATE)
    # safe reaction: from the detection on, the applied τ_k (effort of state k+1) = G(q_k) − D_j q̇_k,
    # D_j = min(D, M_jj(q_k)/(2 dt)) (plant_supervisor docstring), recomputed here from the model
    robot = load_robot("robot8")
    step = np.r_[True, np.diff(run.t) > 0]  # one row per step k (drop the republished copies of step 0)
    q, qd, effort = run.q[step], run.qd[step], run.applied_effort[step]
    k0 = int(round(t_detect * RATE))

    def safe(k: int) -> np.ndarray:
        damping = np.minimum(SAFE_DAMPING, 0.5 * RATE * np.diag(robot.mass_matrix(q[k])))
        return robot.gravity(q[k]) - damping * qd[k]

    for k in range(k0, len(q) - 1):
        np.testing.assert_allclose(effort[k + 1], safe(k), rtol=1e-12, atol=1e-9, err_msg=f"step {k}")
    wrench = run.cutting_wrench.values[np.r_[True, np.diff(run.cutting_wrench.t) > 0]]
    assert np.abs(wrench[:k0, :3]).max() > 100.0  # it cut until the controller died ...
    assert not wrench[k0 + 1 :].any()  # ... and the feed hold stopped the cut
    assert not np.allclose(effort[k0], safe(k0 - 1))  # before: the last command, held
    # the damping takes energy out once the cut has stopped: the cutting load of state k0 still acts over its period
    # (the plant holds each substep's load over the substep) with the held command gone, and at 100 Hz that one
    # period's impulse adds energy, depending on the tooth phase at the detection (a CI run: 1.2 -> 18.9 J; in process,
    # 7 of 145 kill steps added 1.3-6.7 J). From state k0 + 1 on, kinetic energy never rises above its value there
    # (+1 J) and falls to a few % of it (the heavy platform axes decay slowest: M/D = 650 kg / 200 N s/m = 3.3 s)
    energy = np.array([robot.kinetic_energy(q_k, qd_k) for q_k, qd_k in zip(q[k0 + 1 :], qd[k0 + 1 :])])
    assert np.all(np.isfinite(energy)) and energy[1:].max() <= energy[0] + 1.0, energy
    assert energy[-1] <= 0.05 * energy[0] + 1.0, (energy[0], energy[-1])
    latency = detected_at - killed_at
    with capsys.disabled():
        print(
            f"\nrealtime {RATE:.0f} Hz ({final['missed_deadlines']} missed deadlines, "
            f"{sum(m.startswith('command timeout') for m in episodes) - 1} jitter timeouts "
            f"before the kill): timeout detected {1e3 * (t_detect - last_command):.1f} ms sim after the last "
            f"command, {1e3 * latency:.1f} ms wall after SIGKILL (command_timeout {1e3 * COMMAND_TIMEOUT:.0f} ms)"
        )
    # wall latency: a safety net, the detection itself is checked exactly in plant time above
    assert latency < COMMAND_TIMEOUT + DETECTION_MARGIN_S, latency
    assert "id_pd" in compare_works(run.bag, tmp_path / "compare", capsys)


def test_lockstep_plant_faults_after_lockstep_timeout_and_the_bag_holds_everything_before(
    ros_graph: RosGraph, tmp_path: Path, capsys
) -> None:
    scenario = write_scenario(tmp_path / "ls.yaml", duration=3.0, plant={"lockstep_timeout": LOCKSTEP_TIMEOUT})
    files = params_files(scenario, tmp_path / "run")
    nodes = start_nodes(ros_graph, files)
    wait_for_steps(tmp_path / "run" / "bag", 150, nodes["plant"])
    killed_at = time.time()
    nodes["controller"].stop(signal.SIGKILL)
    faulted_at = log_time(nodes["plant"], r"fault: no command for the state at t = ", timeout=10)
    assert nodes["recorder"].wait(timeout=15) == 0  # drains after the fault and closes the bag by itself
    assert nodes["plant"].popen.poll() is None  # the plant keeps its latched status until stopped ...
    assert nodes["plant"].stop(signal.SIGINT) == 1  # ... and then exits with 1 (fault)

    run = bagio.read_run(tmp_path / "run" / "bag")
    assert not run.complete and run.metadata[bagio.STOP_REASON_KEY].startswith(
        "fault: no command for the state at t = "
    )
    contiguous(run.t, 1e-3)
    contiguous(run.command.t, 1e-3)
    # every state but the last was answered, and nothing before the controller's last send is lost. The SIGKILL can
    # fall between its sends to its two readers, in either order (DDS does not fix it): the answer to the second-last
    # state reached the plant (it stepped) but not the bag, or the answer to the last state reached the bag but not
    # the plant (it faulted waiting for it; seen once in 100 soak runs)
    assert len(np.unique(run.t)) - 2 <= len(np.unique(run.command.t)) <= len(np.unique(run.t))
    fault = run.plant_status[-1]
    assert fault["state"] == "fault" and fault["timeouts"] == 1 and f"t = {run.t[-1]:.6f} s" in fault["message"]
    assert fault["step"] == len(run.t) - 1 and 0.1 < run.t[-1] < 3.0
    latency = faulted_at - killed_at
    with capsys.disabled():
        print(f"\nlockstep: fault {1e3 * latency:.0f} ms wall after SIGKILL (lockstep_timeout {LOCKSTEP_TIMEOUT} s)")
    # counted from the plant's last published state, which the controller may not have answered when it was killed
    assert LOCKSTEP_TIMEOUT - KILL_LAG_S <= latency < LOCKSTEP_TIMEOUT + DETECTION_MARGIN_S, (
        latency,
        nodes["plant"].output(),
    )
    assert "fuzzy" in compare_works(run.bag, tmp_path / "compare", capsys)
