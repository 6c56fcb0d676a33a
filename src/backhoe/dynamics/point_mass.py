"""Straight-line source of the dynamics of a point mass on a machine's last link (the soil
runs' unit payload, backhoe.sim.plant.payload_unit) from the point's kinematics alone, on the
traced scalars of :mod:`backhoe.dynamics.tracing` (exact zeros and ones pruned, identical
operations shared). Kept out of tracing.py so that the compiled dynamics modules, whose cache
key hashes that file, do not depend on it.
"""

from __future__ import annotations

import numpy as np

from backhoe.dynamics import newton_euler as ne
from backhoe.dynamics import tracing

__all__ = ["point_mass_lines"]


def point_mass_lines(machine, name: str) -> list[str]:
    """closed_form_lines(machine, name, "dynamics") for a machine whose only mass is a point on
    its last link (no inertia anywhere: backhoe.sim.plant.payload_unit), from the point's
    kinematics alone: with J (3, n) the Jacobian of the point's position, M = m J^T J and
    C qd + G = m J^T (Jdot qd - g). Column j, z_{j-1} x (p - o_{j-1}), is formed in the last
    link's frame {n}, where a planar chain's columns have no z component and a vertical swing
    axis's column only that, so M's swing row and column stay exact zeros (0.0); Jdot qd - g is
    the recursion's forward pass with qdd = 0 (the point's acceleration less gravity)."""
    n = machine.n
    if np.any(np.asarray(machine.mass)[:-1] != 0.0) or np.any(np.asarray(machine.inertia) != 0.0):
        raise ValueError("point_mass_lines: the machine must have mass only on its last link "
                         "and no inertia (backhoe.sim.plant.payload_unit)")  # fmt: skip
    tape = tracing._Tape()
    joints = [ne._Joint(machine, i) for i in range(n)]
    cs = [(tracing._Sym(tape, f"c{j}"), tracing._Sym(tape, f"s{j}")) for j in range(n)]

    def into_last(j, v):  # a vector of frame {j+1} (joint j's own) into frame {n}
        for k in range(j + 1, n):
            v = joints[k].to_local(*cs[k], v)
        return v

    tip = joints[-1]
    r = ne._vadd(tip.pstar, tip.com)  # p - o_{j-1} in frame {n}, for j = n-1 down to 0
    cols = [None] * n
    for j in range(n - 1, -1, -1):
        if j < n - 1:
            r = ne._vadd(r, into_last(j, joints[j].pstar))
        cols[j] = ne._cross(into_last(j, joints[j].axis), r)
    mass = tip.mass

    def dot(u, v):
        return ne._mul(mass, ne._add(*(ne._mul(x, y) for x, y in zip(u, v, strict=True))))

    acc = _point_acceleration(tape, joints, cs)
    lower = [[dot(cols[i], cols[j]) for j in range(i + 1)] for i in range(n)]
    outs = [lower[max(i, j)][min(i, j)] for i in range(n) for j in range(n)]
    outs += [dot(col, acc) for col in cols]
    args = ", ".join(f"c{j}, s{j}" for j in range(n)) + ", " + ", ".join(f"d{j}" for j in range(n))
    body = ["mg0, mg1, mg2 = -gx, -gy, -gz", *tape.lines]
    ret = ", ".join(tracing._name(x) for x in outs)
    return [f"def {name}({args}, gx, gy, gz):", *(f"    {x}" for x in body), f"    return ({ret},)"]


def _point_acceleration(tape, joints, cs) -> tuple:
    """The last link's centre of mass: its acceleration less gravity at qdd = 0, in frame {n}
    (the forward pass of newton_euler._rnea_chunk, rates d{j}, base acceleration -g)."""
    w = wd = (ne._ZERO,) * 3
    vd = tuple(tracing._Sym(tape, f"mg{k}") for k in range(3))
    for j, jt in enumerate(joints):
        c, s = cs[j]
        zq = (ne._ZERO, ne._ZERO, tracing._Sym(tape, f"d{j}"))
        wd = jt.to_local(c, s, ne._vadd(wd, ne._cross(w, zq)))
        w = jt.to_local(c, s, ne._vadd(w, zq))
        vd = ne._vadd(ne._cross(wd, jt.pstar), ne._cross(w, ne._cross(w, jt.pstar)),
                      jt.to_local(c, s, vd))  # fmt: skip
    com = joints[-1].com
    return ne._vadd(ne._cross(wd, com), ne._cross(w, ne._cross(w, com)), vd)
