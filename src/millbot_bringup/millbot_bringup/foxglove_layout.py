"""Foxglove / Lichtblick layouts for millbot bags (config/foxglove/*.json), generated from the topic table.

One layout per robot (the controller-state indices depend on the joint count): a 3-D panel (the URDF from
/robot_description posed by /tf and /tf_static, the workpiece from /millbot/scene, the planned tool path), plots of
the joint errors e = q − q_d, the applied torques, the tool-path error, the fuzzy output memberships of joint 1 and
the cutting force, and the plant status. Message paths are Foxglove's (``/topic.field[index]``); bags are logged at
simulation time, so receive time is simulation time.

Usage: python -m millbot_bringup.foxglove_layout   (rewrites config/foxglove/millbot.json and millbot_robot6.json)
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from millbot_common.messages import CONTROLLER_STATE_ROWS, MEMBERSHIP_TERMS, Topic
from millbot_dynamics.model import load_robot

LAYOUTS = {"millbot.json": "robot8", "millbot_robot6.json": "robot6"}
FOLDER = Path(os.environ.get("MILLBOT_ROOT", ".")) / "config" / "foxglove"  # the checkout's (scripts/env.sh)
COLOURS = ("#4e98e2", "#f5774d", "#f7df71", "#5cd6a9", "#c58cf2", "#ff6b9b", "#a2d15c", "#8cd0f2")


def controller_state_index(row: str, joint: int, joints: int) -> int:
    """Index in /millbot/controller_state.data of a block row and joint (data[0] = t_k, then rows × joints)."""
    return 1 + CONTROLLER_STATE_ROWS.index(row) * joints + joint


def plot(title: str, series: list[tuple[str, str]]) -> dict[str, Any]:
    """A Plot panel of (message path, label) series against time."""
    return {
        "title": title,
        "paths": [
            {
                "value": path,
                "label": label,
                "enabled": True,
                "timestampMethod": "receiveTime",
                "color": COLOURS[i % len(COLOURS)],
            }
            for i, (path, label) in enumerate(series)
        ],
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "showLegend": True,
        "legendDisplay": "floating",
        "showPlotValuesInLegend": False,
        "isSynced": True,
        "xAxisVal": "timestamp",
        "sidebarDimension": 240,
    }


def three_d() -> dict[str, Any]:
    """The 3-D panel: the robot from the URDF and TF, the workpiece, the planned tool path, seen from the side."""
    return {
        "cameraState": {
            "distance": 3.2,
            "perspective": True,
            "phi": 60.0,
            "thetaOffset": 60.0,
            "target": [0.0, 0.0, 0.0],
            "targetOffset": [0.0, -0.7, 0.4],  # between the robot's base and the part (y = −1.36 m)
            "targetOrientation": [0.0, 0.0, 0.0, 1.0],
            "fovy": 45.0,
            "near": 0.01,
            "far": 100.0,
        },
        "followMode": "follow-none",
        "followTf": "base_link",
        "scene": {"enableStats": False, "backgroundColor": "#1e2227", "transforms": {"showLabel": False}},
        "transforms": {},
        "topics": {
            Topic.ROBOT_DESCRIPTION: {"visible": True},
            Topic.SCENE: {"visible": True},
            Topic.TOOL_PATH: {"visible": True, "lineWidth": 0.002, "gradient": ["#00e5ffff", "#00e5ffff"]},
        },
        "layers": {
            "grid": {
                "visible": True,
                "frameLocked": True,
                "label": "Grid",
                "instanceId": "grid",
                "layerId": "foxglove.Grid",
                "frameId": "base_link",
                "size": 4,
                "divisions": 40,
                "lineWidth": 1,
                "color": "#248eff60",
                "position": [0, 0, 0],
                "rotation": [0, 0, 0],
                "order": 1,
            }
        },
        "imageMode": {},
    }


def layout(robot: str) -> dict[str, Any]:
    """The layout of a robot's bags (joint names and count from its model)."""
    names = load_robot(robot).joint_names
    n = len(names)
    errors = [
        (f"{Topic.CONTROLLER_STATE}.data[{controller_state_index('e', j, n)}]", name) for j, name in enumerate(names)
    ]
    panels = {
        "3D!millbot": three_d(),
        "Plot!joint_errors": plot("joint position error e = q − q_d [rad, m]", errors),
        "Plot!torques": plot(
            "applied torque τ [N·m, N]", [(f"{Topic.JOINT_STATES}.effort[{j}]", name) for j, name in enumerate(names)]
        ),
        "Plot!tool_error": plot(
            "tool-path error p − p_d in the jig frame [m]",
            [(f"{Topic.TOOL_ERROR}.vector.{axis}", axis) for axis in "xyz"],
        ),
        "Plot!memberships": plot(
            f"fuzzy output memberships of {names[0]}",
            [
                (f"{Topic.CONTROLLER_STATE}.data[{controller_state_index(f'mu_{term}', 0, n)}]", f"μ_{term}")
                for term in MEMBERSHIP_TERMS
            ],
        ),
        "Plot!cutting_force": plot(
            "cutting force in the tool frame [N]",
            [(f"{Topic.CUTTING_WRENCH}.wrench.force.{axis}", f"F{axis}") for axis in "xyz"],
        ),
        "RawMessages!plant_status": {
            "topicPath": Topic.PLANT_STATUS,
            "diffEnabled": False,
            "diffMethod": "custom",
            "diffTopicPath": "",
            "showFullMessageForDiff": False,
        },
    }
    column = lambda *items: _split("column", list(items))  # noqa: E731
    return {
        "configById": panels,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1.0},
        "layout": {
            "direction": "row",
            "first": column("3D!millbot", "RawMessages!plant_status"),
            "second": column(
                "Plot!joint_errors", "Plot!tool_error", "Plot!torques", "Plot!memberships", "Plot!cutting_force"
            ),
            "splitPercentage": 55,
        },
    }


def _split(direction: str, items: list[Any]) -> Any:
    """A mosaic of items in equal parts along ``direction`` (nested binary splits)."""
    if len(items) == 1:
        return items[0]
    return {
        "direction": direction,
        "first": items[0],
        "second": _split(direction, items[1:]),
        "splitPercentage": 100.0 / len(items),
    }


def text(robot: str) -> str:
    """The layout file's text (sorted keys, 2-space indent, trailing newline)."""
    return json.dumps(layout(robot), indent=2, ensure_ascii=False, sort_keys=True) + "\n"


def main() -> None:
    """Rewrite the shipped layouts."""
    FOLDER.mkdir(parents=True, exist_ok=True)
    for name, robot in LAYOUTS.items():
        (FOLDER / name).write_text(text(robot), encoding="utf-8")
        print(FOLDER / name)


if __name__ == "__main__":
    main()
