"""Every named pin of the front (boom, arm, bucket and the bucket four-bar) at any pose.

The pins are the points a pin table lists (``[pins]`` in a machine file, docs/design.md) and the
points where :mod:`backhoe.design.reactions` reports reactions. Positions are in the digging
plane, in the plane frame {k} (frame {0} of a 3-DOF machine, frame {1} after the swing): origin
at the boom foot pin, x forward, y up when gravity is along -y (the presets).

===================== ==================================== ===========================
name                  what it is                           bodies it joins
===================== ==================================== ===========================
boom_foot             boom joint axis                      base, boom
boom_cylinder_cap     boom cylinder's cap (barrel) end     its body, boom cylinder
boom_cylinder_rod     boom cylinder's rod end              its body, boom cylinder
arm_pin               arm joint axis (boom nose)           boom, arm
arm_cylinder_cap      arm cylinder's cap end               its body, arm cylinder
arm_cylinder_rod      arm cylinder's rod end               its body, arm cylinder
bucket_cylinder_cap   bucket cylinder's cap end            arm, bucket cylinder
side_link_pivot       A, side link on the arm              arm, side link
four_bar_joint        K, bucket cylinder rod end           side link, connecting link,
                                                           bucket cylinder
bucket_link_pin       C, connecting link on the bucket     connecting link, bucket
bucket_pivot          bucket joint axis (arm nose)         arm, bucket
tooth_tip             bucket tooth tip (not a pin)         bucket
===================== ==================================== ===========================

A cylinder end's body is the machine file's (``hydraulics.<name>.cap_end.body``); a pin table
puts each cap end on the cylinder's parent body (base, boom, arm) and its rod end on the child.
"""

from __future__ import annotations

import numpy as np

from backhoe.batching import joint_batches
from backhoe.hydraulics.geometry import four_bar_joint
from backhoe.kinematics.chain import frames

__all__ = ["PIN_NAMES", "COM_NAMES", "pin_positions", "pin_bodies", "plane_to_base"]

PIN_NAMES = (
    "boom_foot",
    "boom_cylinder_cap",
    "boom_cylinder_rod",
    "arm_pin",
    "arm_cylinder_cap",
    "arm_cylinder_rod",
    "bucket_cylinder_cap",
    "side_link_pivot",
    "four_bar_joint",
    "bucket_link_pin",
    "bucket_pivot",
    "tooth_tip",
)
COM_NAMES = ("boom_com", "arm_com", "bucket_com")

_CYLINDER_ENDS = {
    "boom_cylinder_cap": (0, "cap"),
    "boom_cylinder_rod": (0, "rod"),
    "arm_cylinder_cap": (1, "cap"),
    "arm_cylinder_rod": (1, "rod"),
    "bucket_cylinder_cap": (2, "cap"),
}
_FRAME_OF_BODY = {"base": 0, "boom": 1, "arm": 2, "bucket": 3}  # plus k


def pin_bodies(machine) -> dict[str, tuple[str, ...]]:
    """The bodies each pin joins (the table in the module docstring), for this machine.

    Parameters
    ----------
    machine : Machine
        A machine with hydraulics.

    Returns
    -------
    dict of str to tuple of str
        Pin name -> the bodies ("base", "boom", "arm", "bucket", "boom_cylinder",
        "arm_cylinder", "bucket_cylinder", "side_link", "connecting_link") it joins.
    """
    cyl = machine.require_hydraulics().cylinders
    out = {"boom_foot": ("base", "boom"), "arm_pin": ("boom", "arm")}
    for name, (j, end) in _CYLINDER_ENDS.items():
        body = getattr(cyl[j], f"{end}_body")
        out[name] = (body, f"{cyl[j].name}_cylinder")
    out["side_link_pivot"] = ("arm", "side_link")
    out["four_bar_joint"] = ("side_link", "connecting_link", "bucket_cylinder")
    out["bucket_link_pin"] = ("connecting_link", "bucket")
    out["bucket_pivot"] = ("arm", "bucket")
    out["tooth_tip"] = ("bucket",)
    return {name: out[name] for name in PIN_NAMES}


def _in_plane(T, k, frame, point):
    """Points (2,) or (N, 2) given in frame {k + frame} -> the plane frame {k}, (N, 2)."""
    rel = np.linalg.inv(T[:, k]) @ T[:, k + frame] if frame else None
    p = np.broadcast_to(np.asarray(point, dtype=float), (T.shape[0], 2))
    if rel is None:
        return np.array(p)
    return np.einsum("nij,nj->ni", rel[:, :2, :2], p) + rel[:, :2, 3]


def pin_positions(machine, q, *, coms: bool = False) -> dict[str, np.ndarray]:
    """Every named pin (:data:`PIN_NAMES`) at the poses `q`, in the plane frame {k}.

    Parameters
    ----------
    machine : Machine
        A machine with hydraulics (cylinder pins and the bucket four-bar).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad].
    coms : bool
        Also give the links' centres of mass (:data:`COM_NAMES`, their in-plane x, y).

    Returns
    -------
    dict of str to ndarray, shape (2,) or (N, 2)
        Pin name -> (x, y) [m] in the plane frame {k} (origin at the boom foot); NaN where the
        four-bar cannot assemble.
    """
    hyd = machine.require_hydraulics()
    b, single, _ = joint_batches(machine, q=q)
    qq = b["q"]
    k = machine.n - 3
    T = frames(machine, qq)
    out = {
        "boom_foot": _in_plane(T, k, 0, (0.0, 0.0)),
        "arm_pin": _in_plane(T, k, 1, (0.0, 0.0)),
        "bucket_pivot": _in_plane(T, k, 2, (0.0, 0.0)),
        "tooth_tip": _in_plane(T, k, 3, (0.0, 0.0)),
    }
    K, _, _, _ = four_bar_joint(machine, qq[:, k + 2] + machine.theta_offset[k + 2])
    for name, (j, end) in _CYLINDER_ENDS.items():
        cyl = hyd.cylinders[j]
        body, point = getattr(cyl, f"{end}_body"), getattr(cyl, f"{end}_point")
        if body == "linkage":  # a bucket cylinder mounted rod-on-arm, cap on K
            out[name] = _in_plane(T, k, 2, K)
        else:
            out[name] = _in_plane(T, k, _FRAME_OF_BODY[body], point)
    out["side_link_pivot"] = _in_plane(T, k, 2, hyd.linkage.side_pivot)
    out["four_bar_joint"] = _in_plane(T, k, 2, K)
    out["bucket_link_pin"] = _in_plane(T, k, 3, hyd.linkage.bucket_pin)
    result = {name: out[name] for name in PIN_NAMES}
    if coms:
        for i, name in enumerate(COM_NAMES):
            result[name] = _in_plane(T, k, i + 1, machine.com[k + i, :2])
    return {key: v[0] if single else v for key, v in result.items()}


def plane_to_base(machine, q, xy) -> np.ndarray:
    """Points of the digging plane, in the plane frame {k}, expressed in the base frame {0}.

    Parameters
    ----------
    machine : Machine
        The machine.
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad] (only the swing matters).
    xy : array_like, shape (..., 2) or (N, ..., 2)
        Points in the plane frame {k} [m].

    Returns
    -------
    ndarray, shape (..., 3) or (N, ..., 3)
        The points in frame {0} [m]; for a 3-DOF machine (x, y, 0).
    """
    b, single, N = joint_batches(machine, q=q)
    k = machine.n - 3
    xy = np.asarray(xy, dtype=float)
    if single:
        xy = xy[None]
    T = frames(machine, b["q"])[:, k]
    pts = np.concatenate([xy, np.zeros(xy.shape[:-1] + (1,))], -1)
    extra = pts.ndim - 2
    R = T[:, :3, :3].reshape((N,) + (1,) * extra + (3, 3))
    o = T[:, :3, 3].reshape((N,) + (1,) * extra + (3,))
    out = np.einsum("...ij,...j->...i", R, pts) + o
    return out[0] if single else out
