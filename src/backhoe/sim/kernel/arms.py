"""The moment arms ds/dtheta of the three cylinders on scalars, for the compiled kernel.

The same geometry as :func:`backhoe.hydraulics.geometry.cylinder_kinematics` (boom and arm
cylinders between two bodies, the bucket cylinder through the four-bar linkage), differentiated
by hand for one pose at a time; tests/sim/test_kernel.py checks it against
:func:`backhoe.hydraulics.api.cylinder_jacobian`, the one source of the geometry.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from backhoe.hydraulics.api import cylinder_jacobian, joint_limits
from backhoe.hydraulics.geometry import cylinder_constants
from backhoe.sim.kernel.soil import jitable

__all__ = ["moment_arms", "moment_arms_cs", "cylinder_state", "cylinder_state_cs", "geometry",
           "arm_min", "arm_slope"]  # fmt: skip


@jitable
def cylinder_state(qa, qb, qc, geo):
    """Pin-to-pin lengths s [m] and moment arms ds/dtheta [m/rad] of (boom, arm, bucket) at the
    DH angles (qa, qb, qc) [rad] with the offsets already added, as (sa, sb, sc, da, db, dc);
    geo (5, 4) packs the cylinder and four-bar constants (see geometry)."""
    return cylinder_state_cs(math.cos(qa), math.sin(qa), math.cos(qb), math.sin(qb),
                             math.cos(qc), math.sin(qc), geo)  # fmt: skip


@jitable
def cylinder_state_cs(ca, sa_, cb, sb_, cc, sc_, geo):
    """cylinder_state from the cosines and sines of the three DH angles (offsets added)."""
    c, s = ca, sa_
    px = c * geo[0, 0] - s * geo[0, 1]
    py = s * geo[0, 0] + c * geo[0, 1]
    rx, ry = px - geo[0, 2], py - geo[0, 3]
    sa = math.sqrt(rx * rx + ry * ry)
    da = (rx * (-py) + ry * px) / sa
    c, s = cb, sb_
    px = c * geo[1, 0] - s * geo[1, 1]
    py = s * geo[1, 0] + c * geo[1, 1]
    rx, ry = px - geo[1, 2], py - geo[1, 3]
    sb = math.sqrt(rx * rx + ry * ry)
    db = (rx * (-py) + ry * px) / sb
    c, s = cc, sc_
    cx = c * geo[2, 0] - s * geo[2, 1]
    cy = s * geo[2, 0] + c * geo[2, 1]
    ax, ay, ls, lc = geo[3, 0], geo[3, 1], geo[3, 2], geo[3, 3]
    sign, dx, dy = geo[2, 2], geo[2, 3], geo[4, 0]
    ux, uy = cx - ax, cy - ay
    d = math.sqrt(ux * ux + uy * uy)
    a = (ls * ls - lc * lc + d * d) / (2 * d)
    h2 = ls * ls - a * a
    # NaN where the four-bar cannot assemble (the rule of hydraulics.geometry): the kernel counts
    # the run's non-finite outputs, so a pose past the linkage fails the run instead of going on
    # with a made-up moment arm
    h = math.sqrt(max(h2, 0.0)) if h2 >= -1e-12 * ls * ls else math.nan
    ux, uy = ux / d, uy / d
    kx = ax + a * ux - sign * h * uy
    ky = ay + a * uy + sign * h * ux
    r1x, r1y = kx - ax, ky - ay
    r2x, r2y = kx - cx, ky - cy
    det = r1x * r2y - r1y * r2x
    rhs2 = r2x * (-cy) + r2y * cx
    kdx, kdy = -r1y * rhs2 / det, r1x * rhs2 / det
    ex, ey = kx - dx, ky - dy
    sc = math.sqrt(ex * ex + ey * ey)
    dc = (ex * kdx + ey * kdy) / sc
    return sa, sb, sc, da, db, dc


@jitable
def moment_arms(qa, qb, qc, geo):
    """ds/dtheta [m/rad] of (boom, arm, bucket) at the DH angles (qa, qb, qc) [rad] with the
    offsets already added; geo (5, 4) packs the cylinder and four-bar constants (see geometry)."""
    _, _, _, da, db, dc = cylinder_state(qa, qb, qc, geo)
    return da, db, dc


@jitable
def moment_arms_cs(ca, sa, cb, sb, cc, sc, geo):
    """moment_arms from the cosines and sines of the three DH angles (offsets added)."""
    _, _, _, da, db, dc = cylinder_state_cs(ca, sa, cb, sb, cc, sc, geo)
    return da, db, dc


def geometry(machine) -> np.ndarray:
    """(5, 4) the constants of moment_arms [m; the four-bar's assembly sign]: per cylinder the
    moving end in the child's frame shifted by the child's DH a, and the fixed end
    (:func:`backhoe.hydraulics.geometry.cylinder_constants`, the one packing)."""
    return cylinder_constants(machine)


@functools.lru_cache(maxsize=16)
def _arm_bounds_for(key, machine):
    lim = joint_limits(machine)
    k = machine.n - 3
    low, slope = np.empty(3), np.empty(3)
    for c in range(3):  # cylinder c's arm depends on joint k + c alone
        Q = np.tile(lim.mean(axis=1), (4001, 1))
        Q[:, k + c] = np.linspace(lim[k + c, 0], lim[k + c, 1], 4001)
        arm = cylinder_jacobian(machine, Q)[:, c, k + c]
        low[c] = np.abs(arm).min()
        slope[c] = np.abs(np.diff(arm) / np.diff(Q[:, k + c])).max()
    # a margin for the moment arm between samples and for poses a little past the ends
    return 0.5 * low, 2.0 * slope


def arm_min(machine) -> np.ndarray:
    """(3,) [m/rad] half the smallest |ds/dtheta| of each cylinder over its joint's range: below
    capacity times this, no cylinder can saturate (the kernel skips the limits)."""
    return _arm_bounds_for(machine.parameter_key(), machine)[0]


def arm_slope(machine) -> np.ndarray:
    """(3,) [m/rad^2] twice the largest |d(ds/dtheta)/dtheta| of each cylinder over its joint's
    range (sampled as arm_min): the arm at theta + d is at least |arm(theta)| - this * |d|, which
    lets the kernel skip the limits within a step from the arm at the step's start."""
    return _arm_bounds_for(machine.parameter_key(), machine)[1]
