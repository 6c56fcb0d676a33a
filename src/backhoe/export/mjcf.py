"""MJCF of a machine (MuJoCo, https://mujoco.readthedocs.io/en/stable/XMLreference.html).

The chain of :mod:`backhoe.export.urdf` (same bodies, frames, inertias and joint ranges), and,
for a machine with hydraulics:

* each cylinder as a spatial tendon between two sites at its pins, so the tendon's length is the
  pin-to-pin length and its moment arms are backhoe's ds/dq, driven by a ``general`` actuator
  whose control is the circuit force [N] (> 0 pushes the pins apart), limited to the pull and
  push capacities at the working relief;
* the bucket four-bar: the side link (hinge at A on the arm) and the connecting link (hinge at K
  on the side link), whose far end C is tied to the bucket's C by a ``connect`` equality between
  two sites; their masses are tiny (:data:`FOUR_BAR_MASS_RATIO` of the bucket's), since backhoe
  lumps the linkage into the arm and bucket;
* a keyframe ``assembled`` at the middle of every joint range with the four-bar closed.

A swing joint gets a ``motor`` actuator (torque [N m], unbounded: backhoe has no swing drive).
"""

from __future__ import annotations

import math

import numpy as np

from backhoe.export.chain import (
    Body,
    base_rotation,
    bodies,
    check_machine_argument,
    link_box,
    quaternion,
    world_gravity,
)
from backhoe.export.xml import element, serialise
from backhoe.hydraulics.geometry import four_bar_joint
from backhoe.model.machine import Machine

__all__ = ["to_mjcf", "FOUR_BAR_MASS_RATIO", "KEYFRAME", "FOUR_BAR_BODIES"]

#: the side and connecting links each weigh this fraction of the bucket's mass
FOUR_BAR_MASS_RATIO = 1e-6
KEYFRAME = "assembled"
FOUR_BAR_BODIES = ("side_link", "connecting_link")
_NO_CONTACT = {"contype": "0", "conaffinity": "0"}
# the stiffest stable soft constraint: time constant 2 steps, impedance 0.9999 (MuJoCo's
# defaults let the loop open by 1e-2 rad when the front falls freely; these by ~1e-5 rad)
TIMESTEP = 0.001
_STIFF = {"solref": f"{2 * TIMESTEP!r} 1", "solimp": "0.9999 0.9999 0.001"}


def _inertial(body_el, mass, com, inertia) -> None:
    J = inertia
    full = [J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2]]
    element(body_el, "inertial", pos=com, mass=mass, fullinertia=full)


def _chain_body(parent, body: Body, R, p):
    el = element(parent, "body", name=body.name, pos=p, quat=quaternion(R))
    element(
        el, "joint", name=body.joint, type="hinge", axis="0 0 1",
        limited="true", range=[body.lower, body.upper],
    )  # fmt: skip
    _inertial(el, body.mass, body.com, body.inertia)
    box = link_box(body.p)
    if box is not None:
        centre, Rb, size = box
        element(el, "geom", name=f"{body.name}_box", type="box", pos=centre,
                quat=quaternion(Rb), size=0.5 * size)  # fmt: skip
    return el


def _rod(mass, length):
    """(mass, COM (3,), inertia (3, 3)) of a thin rod along x from 0 to `length`."""
    r = 0.05 * length
    transverse = mass * (3 * r * r + length * length) / 12
    return (
        mass,
        np.array([0.5 * length, 0.0, 0.0]),
        np.diag([mass * r * r / 2, transverse, transverse]),
    )


def _in_body(machine, chain, role: str, point) -> tuple[str, np.ndarray]:
    """(MJCF body, position (3,) [m] in it) of a pin given (2,) in the DH frame of `role`.

    The point is put in the plane z = 0 of the plane frame {k}, where backhoe's planar pin
    geometry lives (planar links have alpha = 0, so only their offsets d move it)."""
    k = machine.n - 3
    j = ("base", "boom", "arm", "bucket").index(role)
    z = -float(np.sum(machine.d[k : k + j]))
    local = np.array([point[0], point[1], z], dtype=float)
    if k + j == 0:  # frame {0}: the base itself
        return "base_link", local
    body = chain[k + j - 1]
    return body.name, body.R @ local + body.p


def _four_bar_angles(machine, q):
    """(side link angle to the arm's x, connecting link angle to the side link) [rad] at q."""
    fb = machine.hydraulics.linkage
    K, _, _, C = four_bar_joint(machine, np.array([q[-1] + machine.theta_offset[-1]]))
    side = math.atan2(K[0, 1] - fb.side_pivot[1], K[0, 0] - fb.side_pivot[0])
    conn = math.atan2(C[0, 1] - K[0, 1], C[0, 0] - K[0, 0]) - side
    return side, conn


def _add_four_bar(machine, chain, els) -> None:
    fb = machine.hydraulics.linkage
    arm_name, A = _in_body(machine, chain, "arm", fb.side_pivot)
    bucket_name, C = _in_body(machine, chain, "bucket", fb.bucket_pin)
    element(els[bucket_name], "site", name="bucket_link_pin", pos=C)
    m = FOUR_BAR_MASS_RATIO * chain[-1].mass
    arm = chain[-2]
    side = element(els[arm_name], "body", name="side_link", pos=A, quat=quaternion(arm.R))
    element(side, "joint", name="side_link_joint", type="hinge", axis="0 0 1")
    _inertial(side, *_rod(m, fb.side_length))
    ends = f"0 0 0 {fb.side_length!r} 0 0"
    element(side, "geom", name="side_link_geom", type="capsule", fromto=ends,
            size=0.05 * fb.side_length, **_NO_CONTACT)  # fmt: skip
    element(side, "site", name="four_bar_joint", pos=[fb.side_length, 0, 0])
    conn = element(side, "body", name="connecting_link", pos=[fb.side_length, 0, 0])
    element(conn, "joint", name="connecting_link_joint", type="hinge", axis="0 0 1")
    _inertial(conn, *_rod(m, fb.connecting_length))
    ends = f"0 0 0 {fb.connecting_length!r} 0 0"
    element(conn, "geom", name="connecting_link_geom", type="capsule", fromto=ends,
            size=0.05 * fb.connecting_length, **_NO_CONTACT)  # fmt: skip
    element(conn, "site", name="connecting_link_pin", pos=[fb.connecting_length, 0, 0])


def _add_cylinders(machine, chain, els, root) -> None:
    tendons, actuators = element(root, "tendon"), element(root, "actuator")
    for cyl in machine.hydraulics.cylinders:
        name = f"{cyl.name}_cylinder"
        sites = []
        for end in ("cap", "rod"):
            body, point = getattr(cyl, f"{end}_body"), getattr(cyl, f"{end}_point")
            if body == "linkage":  # the four-bar joint K
                sites.append("four_bar_joint")
                continue
            where, pos = _in_body(machine, chain, body, point)
            element(els[where], "site", name=f"{name}_{end}", pos=pos)
            sites.append(f"{name}_{end}")
        spatial = element(tendons, "spatial", name=name, width=0.25 * cyl.bore)
        for s in sites:
            element(spatial, "site", site=s)
        element(
            actuators, "general", name=name, tendon=name, ctrllimited="true",
            ctrlrange=[-cyl.pull_capacity, cyl.push_capacity],
        )  # fmt: skip
    if machine.has_swing:
        element(actuators, "motor", name="swing_motor", joint=chain[0].joint)


def to_mjcf(machine: Machine) -> str:
    """The machine as MJCF text (module docstring).

    Parameters
    ----------
    machine : Machine
        A machine with mass properties (BackhoeError otherwise); 3-DOF or 4-DOF, with or without
        hydraulics (without: the chain alone).

    Returns
    -------
    str
        An MJCF document: a fixed body ``base_link`` (frame {0} in the world, z up, gravity
        along -z) and one body per link named by its role, hinge ``<role>_joint`` with
        coordinate q [rad] (qpos order: the chain's joints, then ``side_link_joint`` and
        ``connecting_link_joint``), site ``bucket_tip`` at the tooth tip.
    """
    check_machine_argument(machine, "MJCF export")
    root = element(None, "mujoco", model=machine.name)
    element(root, "compiler", angle="radian", inertiafromgeom="false", balanceinertia="false")
    element(root, "option", gravity=world_gravity(machine), timestep=TIMESTEP,
            integrator="implicitfast")  # fmt: skip
    world = element(root, "worldbody")
    base = element(world, "body", name="base_link", quat=quaternion(base_rotation(machine)))
    chain = bodies(machine)
    els, parent, R, p = {"base_link": base}, base, np.eye(3), np.zeros(3)
    for body in chain:
        parent = els[body.name] = _chain_body(parent, body, R, p)
        R, p = body.R, body.p
    element(parent, "site", name="bucket_tip", pos=p, quat=quaternion(R))
    q_mid = np.array([0.5 * (b.lower + b.upper) for b in chain])
    qpos = list(q_mid)
    if machine.hydraulics is not None:
        _add_four_bar(machine, chain, els)
        _add_cylinders(machine, chain, els, root)
        element(element(root, "equality"), "connect", name="four_bar",
                site1="connecting_link_pin", site2="bucket_link_pin", **_STIFF)  # fmt: skip
        qpos += list(_four_bar_angles(machine, q_mid))
    element(element(root, "keyframe"), "key", name=KEYFRAME, qpos=qpos)
    g = world_gravity(machine)
    comment = (
        f"MJCF of backhoe machine '{machine.name}', written by backhoe's export command (format mjcf).\n"
        "Units SI (m, kg, kg m^2, N, rad). World: z up, x forward; gravity "
        f"{np.round(g, 12).tolist()} m/s^2.\n"
        "Hinge coordinates are backhoe's q; ranges are backhoe.joint_limits. Cylinders: spatial "
        "tendons between their pins,\nactuated by force [N] (> 0 pushes). The side and connecting "
        f"links weigh {FOUR_BAR_MASS_RATIO:g} of the bucket's mass."
    )
    return serialise(root, comment)
