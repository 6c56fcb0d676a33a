"""The machine as a kinematic tree for other tools: bodies, joint placements, inertias, pins.

Standard DH (docs/conventions.md): ``{i-1}T{i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` with
``theta_i = q_i + theta_offset_i``. Each link i becomes a body whose frame B_i sits at the origin
of frame {i-1} turned by its joint about z_{i-1}; the joint coordinate is q_i itself, so the
offset goes into the constant rest ``X_i = Rz(theta_offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``,
which is frame {i} in B_i (where joint i+1 sits; for the bucket, the tooth tip). A link's centre
of mass c_i and inertia I_i (about the centre of mass, axes of {i}) are ``X_i c_i`` and
``R_i I_i R_i^T`` in B_i.

The world frame of an export has z up: frame {0} is turned by :func:`base_rotation` so that the
machine's gravity points along -z (x forward stays forward), as URDF tools and MuJoCo assume.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from backhoe.errors import InputError
from backhoe.hydraulics.api import joint_limits
from backhoe.model.machine import Machine

__all__ = [
    "Body",
    "bodies",
    "base_rotation",
    "world_gravity",
    "link_box",
    "check_machine_argument",
    "rpy",
    "quaternion",
    "BOX_WIDTH_RATIO",
]

#: the visual and collision box of a link is as thick and as wide as this times its length
BOX_WIDTH_RATIO = 0.12


@dataclass(frozen=True)
class Body:
    """One link as a body of the tree.

    Attributes
    ----------
    name, joint : str
        The link's role (swing, boom, arm, bucket) and its joint's name (``<role>_joint``).
    R, p : ndarray, shape (3, 3) and (3,)
        Frame {i} in the body frame B_i: rotation and origin [m].
    mass : float
        [kg].
    com : ndarray, shape (3,)
        Centre of mass in B_i [m].
    inertia : ndarray, shape (3, 3)
        Inertia about the centre of mass, axes of B_i [kg m^2].
    lower, upper : float
        Joint range [rad] (``backhoe.joint_limits``: the file's limits narrowed by the strokes).
    """

    name: str
    joint: str
    R: np.ndarray
    p: np.ndarray
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    lower: float
    upper: float


def check_machine_argument(machine, what: str) -> None:
    """An InputError unless `machine` is a Machine with mass properties."""
    if not isinstance(machine, Machine):
        raise InputError(
            f"`machine` must be a backhoe.Machine (backhoe.load_machine); got {type(machine).__name__}"
        )
    machine.require_mass_properties(what)


def _rz(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rx(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def bodies(machine: Machine) -> list[Body]:
    """The links of `machine` as bodies (base first), each in its joint's frame B_i."""
    limits = joint_limits(machine)
    out = []
    for i, role in enumerate(machine.joint_names):
        off = float(machine.theta_offset[i])
        R = _rz(off) @ _rx(float(machine.alpha[i]))
        p = _rz(off) @ np.array([float(machine.a[i]), 0.0, float(machine.d[i])])
        inertia = R @ machine.inertia[i] @ R.T
        out.append(
            Body(
                name=role,
                joint=f"{role}_joint",
                R=R,
                p=p,
                mass=float(machine.mass[i]),
                com=R @ machine.com[i] + p,
                inertia=0.5 * (inertia + inertia.T),
                lower=float(limits[i, 0]),
                upper=float(limits[i, 1]),
            )
        )
    return out


def base_rotation(machine: Machine) -> np.ndarray:
    """Frame {0} in the export's world frame (z up), shape (3, 3).

    The nominal turn is the identity for a 4-DOF machine (z_0 is the swing axis) and
    Rx(90 deg) for a 3-DOF one (y_0 up becomes z up, x forward stays); a gravity vector that is
    not along -z after it (a machine on a slope) is then turned onto -z by the smallest rotation.
    """
    quarter = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # Rx(90 deg), exact
    R0 = np.eye(3) if machine.has_swing else quarter
    g = R0 @ np.asarray(machine.gravity, dtype=float)
    norm = float(np.linalg.norm(g))
    if norm == 0.0:
        return R0
    u, t = g / norm, np.array([0.0, 0.0, -1.0])
    c = float(u @ t)
    if c > 1.0 - 1e-15:
        return R0
    if c < -1.0 + 1e-15:  # gravity up: half a turn about x
        return np.diag([1.0, -1.0, -1.0]) @ R0
    v = np.cross(u, t)
    K = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return (np.eye(3) + K + K @ K / (1.0 + c)) @ R0  # Rodrigues' formula for u -> t


def world_gravity(machine: Machine) -> np.ndarray:
    """The machine's gravity in the export's world frame, shape (3,) [m/s^2]: (0, 0, -|g|)."""
    return base_rotation(machine) @ np.asarray(machine.gravity, dtype=float)


def link_box(p) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """A box from a body's origin to the point `p` (3,) [m]: (centre (3,) [m], rotation (3, 3)
    with x along p and z as near the joint axis as it can be, full sizes (3,) [m]); None when
    p is the origin."""
    p = np.asarray(p, dtype=float)
    length = float(np.linalg.norm(p))
    if length < 1e-9:
        return None
    ex = p / length
    ref = np.array([0.0, 0.0, 1.0]) if abs(ex[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    ez = ref - (ref @ ex) * ex
    ez /= np.linalg.norm(ez)
    R = np.column_stack([ex, np.cross(ez, ex), ez])
    w = BOX_WIDTH_RATIO * length
    return 0.5 * p, R, np.array([length, w, w])


def rpy(R) -> tuple[float, float, float]:
    """URDF's fixed-axis roll, pitch, yaw [rad] of a rotation matrix: R = Rz(y) Ry(p) Rx(r)."""
    R = np.asarray(R, dtype=float)
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if math.hypot(R[0, 0], R[1, 0]) < 1e-12:  # gimbal lock: put the whole turn into roll
        return math.atan2(-R[1, 2], R[1, 1]), pitch, 0.0
    return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])


def quaternion(R) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method), shape (4,)."""
    R = np.asarray(R, dtype=float)
    tr = float(np.trace(R))
    k = int(np.argmax([tr, R[0, 0], R[1, 1], R[2, 2]]))
    if k == 0:
        w = 0.5 * math.sqrt(1.0 + tr)
        q = [
            w,
            (R[2, 1] - R[1, 2]) / (4 * w),
            (R[0, 2] - R[2, 0]) / (4 * w),
            (R[1, 0] - R[0, 1]) / (4 * w),
        ]
    elif k == 1:
        x = 0.5 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [
            (R[2, 1] - R[1, 2]) / (4 * x),
            x,
            (R[0, 1] + R[1, 0]) / (4 * x),
            (R[0, 2] + R[2, 0]) / (4 * x),
        ]
    elif k == 2:
        y = 0.5 * math.sqrt(1.0 - R[0, 0] + R[1, 1] - R[2, 2])
        q = [
            (R[0, 2] - R[2, 0]) / (4 * y),
            (R[0, 1] + R[1, 0]) / (4 * y),
            y,
            (R[1, 2] + R[2, 1]) / (4 * y),
        ]
    else:
        z = 0.5 * math.sqrt(1.0 - R[0, 0] - R[1, 1] + R[2, 2])
        q = [
            (R[1, 0] - R[0, 1]) / (4 * z),
            (R[0, 2] + R[2, 0]) / (4 * z),
            (R[1, 2] + R[2, 1]) / (4 * z),
            z,
        ]
    q = np.array(q)
    return q / np.linalg.norm(q)
