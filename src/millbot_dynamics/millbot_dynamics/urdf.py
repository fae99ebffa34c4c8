"""URDF export of a RobotModel, for viewers (RViz, Foxglove via /robot_description) and as a cross-check.

One URDF link per Pinocchio body (``body_i``, the frame of joint i), with fixed child links for the DH frames
``link_i``, the ``tool`` frame and the ``jig`` frame. Visuals are plain cylinders between joint origins.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from .model import RobotModel

JOINT_TYPES = {
    "JointModelRZ": ("revolute", "0 0 1"),
    "JointModelPX": ("prismatic", "1 0 0"),
    "JointModelPY": ("prismatic", "0 1 0"),
    "JointModelPZ": ("prismatic", "0 0 1"),
}


def _fmt(values: np.ndarray) -> str:
    return " ".join(f"{v:.12g}" for v in values)


def _origin(parent: ET.Element, placement: pin.SE3) -> None:
    ET.SubElement(parent, "origin", xyz=_fmt(placement.translation), rpy=_fmt(pin.rpy.matrixToRpy(placement.rotation)))


def _segment_visual(link: ET.Element, start: np.ndarray, end: np.ndarray, radius: float) -> None:
    """Cylinder from ``start`` to ``end`` (in the link frame)."""
    length = float(np.linalg.norm(end - start))
    if length < 1e-6:
        return
    axis = (end - start) / length
    rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), axis).matrix()
    visual = ET.SubElement(link, "visual")
    _origin(visual, pin.SE3(rotation, (start + end) / 2))
    ET.SubElement(ET.SubElement(visual, "geometry"), "cylinder", radius=f"{radius}", length=f"{length:.6g}")


def to_urdf(robot: RobotModel) -> str:
    """URDF XML text of the robot: bodies with exact inertials, joints with limits, fixed DH/tool/jig frames."""
    model = robot.model
    root = ET.Element("robot", name=model.name)
    body_names = ["base_link"] + [f"body_{j}" for j in range(1, model.njoints)]
    links = {0: ET.SubElement(root, "link", name="base_link")}
    for j in range(1, model.njoints):
        link = links[j] = ET.SubElement(root, "link", name=body_names[j])
        inertia = model.inertias[j]
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "origin", xyz=_fmt(inertia.lever), rpy="0 0 0")
        ET.SubElement(inertial, "mass", value=f"{inertia.mass:.12g}")
        tensor = inertia.inertia
        ET.SubElement(
            inertial,
            "inertia",
            ixx=f"{tensor[0, 0]:.12g}",
            ixy=f"{tensor[0, 1]:.12g}",
            ixz=f"{tensor[0, 2]:.12g}",
            iyy=f"{tensor[1, 1]:.12g}",
            iyz=f"{tensor[1, 2]:.12g}",
            izz=f"{tensor[2, 2]:.12g}",
        )
        kind, axis = JOINT_TYPES[model.joints[j].shortname()]
        joint = ET.SubElement(root, "joint", name=model.names[j], type=kind)
        ET.SubElement(joint, "parent", link=body_names[model.parents[j]])
        ET.SubElement(joint, "child", link=body_names[j])
        _origin(joint, model.jointPlacements[j])
        ET.SubElement(joint, "axis", xyz=axis)
        index = model.joints[j].idx_q
        ET.SubElement(
            joint,
            "limit",
            lower=f"{model.lowerPositionLimit[index]:.12g}",
            upper=f"{model.upperPositionLimit[index]:.12g}",
            effort="1e5",
            velocity="10",
        )
        _segment_visual(links[model.parents[j]], np.zeros(3), model.jointPlacements[j].translation, 0.06)
    for frame in model.frames:
        if frame.type not in (pin.FrameType.BODY, pin.FrameType.OP_FRAME) or frame.name in body_names:
            continue
        ET.SubElement(root, "link", name=frame.name)
        fixed = ET.SubElement(root, "joint", name=f"{frame.name}_fixed", type="fixed")
        ET.SubElement(fixed, "parent", link=body_names[frame.parentJoint])
        ET.SubElement(fixed, "child", link=frame.name)
        _origin(fixed, frame.placement)
        if frame.name == "tool":
            _segment_visual(links[frame.parentJoint], np.zeros(3), frame.placement.translation, 0.04)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode", xml_declaration=True)
