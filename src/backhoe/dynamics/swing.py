"""Closed forms of a machine whose first joint (the swing) is decoupled from the rest in M:
the sub-chain's forms plus the swing's own terms, on the traced scalars of
:mod:`backhoe.dynamics.tracing` (exact zeros and ones pruned, identical operations shared).

M never depends on q0 (turning the whole chain about a fixed axis leaves its kinetic energy
alone). When M's swing column is identically zero below the diagonal (M_j0 = 0 for j >= 1: a
backhoe's vertical swing axis with planar boom, arm and bucket whose off-plane centres of mass
and products of inertia vanish, which the traced column shows as literal zeros), the
Christoffel symbols of the first kind, Gamma_ijk = (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) / 2,
reduce to those of the sub-chain (links 1..n-1 on a fixed base, frame {0}) and of M00:

    M = diag(M00, M'),   C qd + G = (w grad(M00) . qd' + G0,  C' qd' + G'(g') - grad(M00) w^2 / 2)

with w = qd0, qd' = (qd1..), g' the gravity in frame {0} and grad the partial derivatives along
q1..q{n-1}. Per link p (in its frame, as point_mass.py): with u the swing axis and J_pk the
linear Jacobian's column k, M00 = sum_p m_p |J_p0|^2 + u.I_p u and dM00/dq_k = sum_{p >= k}
2 m_p J_p0.(u x J_pk) + 2 z_{k-1}.((I_p u) x u); G0 = sum_p m_p (-g).J_p0. Kept out of
tracing.py so that the compiled dynamics modules, whose cache key hashes that file, do not
depend on it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from backhoe.dynamics import newton_euler as ne
from backhoe.dynamics import tracing

__all__ = ["decoupled", "sub_chain", "swing_lines"]


def decoupled(machine) -> bool:
    """Whether M's swing column is identically zero below the diagonal (the traced column of
    a unit swing acceleration: literal zeros for every j >= 1, an identity in q)."""
    n = machine.n
    if n < 2:
        return False
    tape = tracing._Tape()
    joints = [ne._Joint(machine, i) for i in range(n)]
    q = tracing._Columns([tracing._Given(tape, j) for j in range(n)])
    unit = tracing._Columns([1.0] + [0.0] * (n - 1))
    col = ne._rnea_chunk(joints, q, None, unit, (0.0,) * 3)
    return all(ne._z(x) for x in col[1:])


def sub_chain(machine):
    """The machine of links 1..n-1 on a fixed base (frame {0}, the swing link's): its M and
    C qd + G under gravity in frame {0} are the full machine's rows and columns 1.. at qd0 = 0."""
    keep = slice(1, None)
    return dataclasses.replace(
        machine,
        **{k: np.asarray(getattr(machine, k))[keep] for k in (
            "a", "alpha", "d", "theta_offset", "mass", "com", "inertia", "q_limits")},
        joint_names=tuple(machine.joint_names[1:]),
        link_names=tuple(machine.link_names[1:]),
        friction_viscous=np.asarray(machine.friction_viscous)[1:],
        friction_coulomb=np.asarray(machine.friction_coulomb)[1:],
    )  # fmt: skip


def swing_lines(machine, name: str, sub: str) -> list[str]:
    """closed_form_lines(machine, name, "dynamics") for a decoupled machine (see module doc),
    calling ``{sub}(c1, s1, .., d1, .., gx', gy', gz')`` -> (M' row-major, C' qd' + G'(g')),
    the sub-chain's closed forms, with gravity g' [m/s^2] in frame {0}."""
    n = machine.n
    if not decoupled(machine):
        raise ValueError("swing_lines: the machine's swing column is not decoupled in M")
    tape = tracing._Tape()
    joints = [ne._Joint(machine, i) for i in range(n)]
    cs = [(tracing._Sym(tape, f"c{j}"), tracing._Sym(tape, f"s{j}")) for j in range(n)]
    mg0 = joints[0].to_local(*cs[0], tuple(tracing._Sym(tape, f"mg{k}") for k in range(3)))
    m00, grad, g0 = _swing_terms(joints, cs, mg0)
    w = tracing._Sym(tape, "d0")
    ds = [tracing._Sym(tape, f"d{j}") for j in range(n)]
    h0 = ne._add(ne._mul(w, ne._add(*(ne._mul(grad[k], ds[k]) for k in range(1, n)))), g0)
    half_w2 = ne._mul(0.5, ne._mul(w, w))
    cent = [ne._mul(grad[k], half_w2) for k in range(1, n)]
    gp = tuple(ne._neg(x) for x in mg0)  # g in frame {0}
    m = n - 1
    call = (f"o = {sub}(" + ", ".join(f"c{j}, s{j}" for j in range(1, n)) + ", "
            + ", ".join(f"d{j}" for j in range(1, n)) + ", "
            + ", ".join(tracing._name(x) for x in gp) + ")")  # fmt: skip
    outs = [tracing._name(m00)] + ["0.0"] * m
    for i in range(1, n):
        outs += ["0.0"] + [f"o[{(i - 1) * m + j - 1}]" for j in range(1, n)]
    outs.append(tracing._name(h0))
    for i in range(1, n):
        c = tracing._name(cent[i - 1])
        outs.append(f"o[{m * m + i - 1}]" + ("" if c == "0.0" else f" - {c}"))
    args = ", ".join(f"c{j}, s{j}" for j in range(n)) + ", " + ", ".join(f"d{j}" for j in range(n))
    body = ["mg0, mg1, mg2 = -gx, -gy, -gz", *tape.lines, call]
    ret = ", ".join(outs)
    return [f"def {name}({args}, gx, gy, gz):", *(f"    {x}" for x in body), f"    return ({ret},)"]


def _swing_terms(joints, cs, mg0) -> tuple:
    """(M00, [_, dM00/dq1, ..], G0) with every vector in frame {0} (the sub-chain's base):
    R_0p (rows) from the joints' rotations, the origins o_p and centres of mass r_p, the
    joints' axes z_{k-1}; mg0 = -g in frame {0}."""
    n = len(joints)
    u = joints[0].axis  # the swing axis z_{-1}
    rot = [[tuple(float(i == k) for k in range(3)) for i in range(3)]]  # R_00 = I
    for p in range(1, n):
        cols = [joints[p].to_parent(*cs[p], tuple(float(i == c) for i in range(3)))
                for c in range(3)]  # fmt: skip
        rot.append([tuple(_dot(row, cols[k]) for k in range(3))
                    for row in rot[-1]])  # fmt: skip
    origin = [tuple(ne._neg(x) for x in joints[0].pstar)]  # o_{-1}, then o_0 = 0, o_1, ..
    axes = [u]  # z_{k-1}: joint k's axis
    r = []
    for p, jt in enumerate(joints):
        o = ne._vadd(origin[-1], _apply(rot[p], jt.pstar)) if p else (ne._ZERO,) * 3
        r.append(ne._vadd(o, _apply(rot[p], jt.com)))
        origin.append(o)
        if p:
            axes.append(_apply(rot[p], jt.axis))
    m00, grad, g0 = ne._ZERO, [ne._ZERO] * n, ne._ZERO
    for p, jt in enumerate(joints):
        j0 = ne._cross(u, _vsub(r[p], origin[0]))
        up = tuple(_dot([row[k] for row in rot[p]], u) for k in range(3))  # R_0p^T u
        iu = jt.inertia_times(up)
        m00 = ne._add(m00, ne._mul(jt.mass, _dot(j0, j0)), _dot(up, iu))
        g0 = ne._add(g0, ne._mul(jt.mass, _dot(mg0, j0)))
        spin = ne._cross(iu, up)
        for k in range(1, p + 1):
            jk = ne._cross(axes[k], _vsub(r[p], origin[k]))
            zk = tuple(_dot([row[i] for row in rot[p]], axes[k]) for i in range(3))
            t = ne._add(ne._mul(jt.mass, _dot(j0, ne._cross(u, jk))), _dot(zk, spin))
            grad[k] = ne._add(grad[k], ne._mul(2.0, t))
    return m00, grad, g0


def _apply(rows, v):
    return tuple(_dot(row, v) for row in rows)


def _dot(u, v):
    return ne._add(*(ne._mul(x, y) for x, y in zip(u, v, strict=True)))


def _vsub(u, v):
    return tuple(ne._sub(x, y) for x, y in zip(u, v, strict=True))
