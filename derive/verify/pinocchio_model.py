"""A Pinocchio model of a Robot, built from its DH table (Pinocchio is an oracle only).

Joint i of the Pinocchio model is the DH joint's frame: {i-1} in the standard
convention, {i} in the modified one, with the motion about or along its z axis.
Link i's inertia is placed in frame {i}. The end frame "tool" is frame {n}.
Pinocchio is imported lazily: it is a test extra.
"""

from __future__ import annotations

import numpy as np

from ..tables.robot import Robot
from .numeric import NumericRobot


def _dh(a, alpha, d, theta):
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    Rz = np.array([[ct, -st, 0], [st, ct, 0], [0, 0, 1.0]])
    Rx = np.array([[1.0, 0, 0], [0, ca, -sa], [0, sa, ca]])
    return Rz, Rx


def build(robot: Robot, params: dict[str, float] | None = None):
    """(model, data, tool frame id); the model's gravity is the table's, in the world.
    The table's base places joint 1 (Pinocchio's universe is the world), its tool is the
    frame "tool" and its payload a second body on the last joint, at the tool frame:
    Pinocchio composes them, not eomgen."""
    import dataclasses

    import pinocchio as pin

    num = NumericRobot(dataclasses.replace(robot, payload=None), params)
    model = pin.Model()
    world = robot.world_gravity if robot.world_gravity is not None else robot.gravity
    model.gravity = pin.Motion(np.r_[[num.value(x) for x in world], np.zeros(3)])
    parent, placement = 0, pin.SE3(num.base[:3, :3], num.base[:3, 3])
    for i in range(num.n):
        a, alpha, d, theta = num.geometry[i]
        Rz, Rx = _dh(a, alpha, d, theta)
        origin = num.origins[i]
        if origin is not None:
            # ^{i-1}T_i = origin * [joint motion about z_i]
            joint_placement = placement * pin.SE3(origin[:3, :3], origin[:3, 3])
            body_placement = pin.SE3.Identity()
        elif num.standard:
            # ^{i-1}T_i = [joint motion about z_{i-1}] * Rz(theta) Tz(d) Tx(a) Rx(alpha)
            fixed = pin.SE3(Rz @ Rx, Rz @ np.array([a, 0.0, d]))
            joint_placement, body_placement = placement, fixed
        else:
            # ^{i-1}T_i = Rx(alpha) Tx(a) Rz(theta) Tz(d) * [joint motion about z_i]
            fixed = pin.SE3(Rx @ Rz, Rx @ np.array([a, 0.0, 0.0]) + (Rx @ Rz) @ np.array([0, 0, d]))
            joint_placement, body_placement = placement * fixed, pin.SE3.Identity()
        joint = pin.JointModelRZ() if num.revolute[i] else pin.JointModelPZ()
        jid = model.addJoint(parent, joint, joint_placement, f"joint{i + 1}")
        inertia = pin.Inertia(num.mass[i], num.com[i], num.inertia[i])
        model.appendBodyToJoint(jid, inertia.se3Action(body_placement), pin.SE3.Identity())
        parent, placement = jid, body_placement
    at_tool = placement * pin.SE3(num.tool[:3, :3], num.tool[:3, 3])
    if robot.payload is not None:
        m, c, I = (np.array([num.value(x) for x in v], dtype=float) if isinstance(v, tuple)
                   else num.value(v) for v in robot.payload)
        xx, yy, zz, xy, yz, xz = I
        body = pin.Inertia(m, c, np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]))
        model.appendBodyToJoint(parent, body.se3Action(at_tool), pin.SE3.Identity())
    tool = model.addFrame(pin.Frame("tool", parent, at_tool, pin.FrameType.OP_FRAME))
    return model, model.createData(), tool
