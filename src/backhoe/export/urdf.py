"""URDF of a machine: the open chain of links with masses, centres of mass and inertias,
revolute joints with the ranges the strokes allow, boxes for visuals and collisions.

URDF (https://wiki.ros.org/urdf/XML) has no closed loops and no actuators of this kind, so the
cylinders and the bucket four-bar are not in it (the MJCF has them: :mod:`backhoe.export.mjcf`).
"""

from __future__ import annotations

import numpy as np

from backhoe.export.chain import (
    base_rotation,
    bodies,
    check_machine_argument,
    link_box,
    rpy,
    world_gravity,
)
from backhoe.export.xml import element, serialise
from backhoe.model.machine import Machine

__all__ = ["to_urdf", "BASE_LINK", "TIP_LINK"]

BASE_LINK = "base_link"
TIP_LINK = "bucket_tip"


def _origin(parent, R, p) -> None:
    element(parent, "origin", xyz=p, rpy=rpy(R))


def _geometry(link, tag: str, box) -> None:
    centre, R, size = box
    shape = element(link, tag)
    _origin(shape, R, centre)
    element(element(shape, "geometry"), "box", size=size)


def _link(robot, body, box) -> None:
    link = element(robot, "link", name=body.name)
    inertial = element(link, "inertial")
    element(inertial, "origin", xyz=body.com, rpy="0 0 0")
    element(inertial, "mass", value=body.mass)
    J = body.inertia
    element(
        inertial, "inertia",
        ixx=J[0, 0], ixy=J[0, 1], ixz=J[0, 2], iyy=J[1, 1], iyz=J[1, 2], izz=J[2, 2],
    )  # fmt: skip
    if box is not None:
        _geometry(link, "visual", box)
        _geometry(link, "collision", box)


def to_urdf(machine: Machine) -> str:
    """The machine as URDF text.

    Parameters
    ----------
    machine : Machine
        A machine with mass properties (BackhoeError otherwise); 3-DOF or 4-DOF.

    Returns
    -------
    str
        A URDF document: ``base_link`` (z up, the machine's gravity along -z: see
        :func:`backhoe.export.chain.base_rotation`), one link per joint named by its role
        (``swing``, ``boom``, ``arm``, ``bucket``) with its joint ``<role>_joint`` (revolute
        about the link frame's z, coordinate q [rad], limits ``backhoe.joint_limits``), and the
        fixed frame ``bucket_tip`` at the tooth tip. Each link's frame is its DH frame {i-1}
        turned by q_i; inertias are about the centre of mass in that frame.
    """
    check_machine_argument(machine, "URDF export")
    robot = element(None, "robot", name=machine.name)
    element(robot, "link", name=BASE_LINK)
    parent, R, p = BASE_LINK, base_rotation(machine), np.zeros(3)
    for body in bodies(machine):
        joint = element(robot, "joint", name=body.joint, type="revolute")
        element(joint, "parent", link=parent)
        element(joint, "child", link=body.name)
        _origin(joint, R, p)
        element(joint, "axis", xyz="0 0 1")
        element(joint, "limit", lower=body.lower, upper=body.upper, effort="0", velocity="0")
        _link(robot, body, link_box(body.p))
        parent, R, p = body.name, body.R, body.p
    joint = element(robot, "joint", name=f"{TIP_LINK}_joint", type="fixed")
    element(joint, "parent", link=parent)
    element(joint, "child", link=TIP_LINK)
    _origin(joint, R, p)
    element(robot, "link", name=TIP_LINK)
    g = world_gravity(machine)
    comment = (
        f"URDF of backhoe machine '{machine.name}', written by backhoe's export command (format urdf).\n"
        "Units SI (m, kg, kg m^2, rad). World = base_link: z up, x forward; the machine's gravity "
        f"is {np.round(g, 12).tolist()} m/s^2 in it.\n"
        "Joint coordinates are backhoe's q; limits are backhoe.joint_limits (the strokes' range).\n"
        "effort and velocity are 0: not given (the torque a cylinder gives depends on the pose)."
    )
    return serialise(robot, comment)
