"""Recursive Newton-Euler inverse dynamics, vectorized over a batch of states.

Frames and recursion follow Fu, Gonzalez & Lee, "Robotics: Control, Sensing, Vision and
Intelligence" (1987), sec. 3.3: quantities of link i are expressed in DH frame {i}, whose
origin is at the distal end of link i; gravity enters as a base acceleration -g.

Vectors are kept as three components, each an (N,) array or the float 0.0. Exact zeros are
propagated symbolically, so a planar chain (alpha = 0) or a term evaluated with qd = 0 costs
only the arithmetic it really needs; the batch is cut into cache-sized chunks.
"""

from __future__ import annotations

import numpy as np

from backhoe.batching import PerMachine

__all__ = ["rnea"]

_CHUNK = 4096
_ZERO = 0.0


def _z(x) -> bool:
    return isinstance(x, float) and x == 0.0


# _mul, _add and _neg test for an exact zero (or one) inline: on one state they are most of
# the work, and a call of _z each time would double it
def _mul(a, b):
    if isinstance(a, float):
        if a == 0.0:
            return _ZERO
        if a == 1.0:
            return _ZERO if isinstance(b, float) and b == 0.0 else b
    if isinstance(b, float):
        if b == 0.0:
            return _ZERO
        if b == 1.0:
            return a
    return a * b


def _add(*xs):
    out = _ZERO
    for x in xs:
        if isinstance(x, float) and x == 0.0:
            continue
        out = x if isinstance(out, float) and out == 0.0 else out + x
    return out


def _neg(a):
    return _ZERO if isinstance(a, float) and a == 0.0 else -a


def _sub(a, b):
    """a - b with exact zeros skipped (the value of a + (-b): IEEE subtraction is exactly that)."""
    if isinstance(b, float) and b == 0.0:
        return a
    if isinstance(a, float) and a == 0.0:
        return -b
    return a - b


def _cross(a, b):
    a0, a1, a2 = a
    b0, b1, b2 = b
    return (
        _sub(_mul(a1, b2), _mul(a2, b1)),
        _sub(_mul(a2, b0), _mul(a0, b2)),
        _sub(_mul(a0, b1), _mul(a1, b0)),
    )


def _vadd(*vs):
    return tuple(_add(*c) for c in zip(*vs, strict=True))


def _scale(s, v):
    return tuple(_mul(s, x) for x in v)


def _const(x: float):
    """A machine constant as a float, snapping rounding noise of cos/sin of 90 deg to 0."""
    x = float(x)
    return _ZERO if abs(x) < 1e-15 else x


class _Joint:
    """Per-joint constants of the recursion."""

    def __init__(self, machine, i):
        ca, sa = np.cos(machine.alpha[i]), np.sin(machine.alpha[i])
        self.ca, self.sa = _const(ca), _const(sa)
        a, d = float(machine.a[i]), float(machine.d[i])
        self.pstar = (_const(a), _const(d * sa), _const(d * ca))
        self.com = tuple(_const(x) for x in machine.com[i])
        self.mass = float(machine.mass[i])
        self.inertia = [[_const(x) for x in row] for row in machine.inertia[i]]
        self.axis = (_ZERO, self.sa, self.ca)  # z_{i-1} in frame {i}
        self.offset = float(machine.theta_offset[i])

    def to_local(self, c, s, v):
        """R_i^T v: from frame {i-1} to frame {i}; R_i = Rz(theta) Rx(alpha)."""
        x = _add(_mul(c, v[0]), _mul(s, v[1]))
        y = _add(_mul(_neg(s), v[0]), _mul(c, v[1]))
        z = v[2]
        return (
            x,
            _add(_mul(self.ca, y), _mul(self.sa, z)),
            _add(_mul(_neg(self.sa), y), _mul(self.ca, z)),
        )

    def to_parent(self, c, s, v):
        """R_i v: from frame {i} to frame {i-1}."""
        y = _sub(_mul(self.ca, v[1]), _mul(self.sa, v[2]))
        z = _add(_mul(self.sa, v[1]), _mul(self.ca, v[2]))
        return (_sub(_mul(c, v[0]), _mul(s, y)), _add(_mul(s, v[0]), _mul(c, y)), z)

    def inertia_times(self, w):
        w0, w1, w2 = w
        return tuple(_add(_mul(r[0], w0), _mul(r[1], w1), _mul(r[2], w2)) for r in self.inertia)


_joints = PerMachine(lambda m: [_Joint(m, i) for i in range(m.n)])  # machine -> its _Joints


class _Row:
    """One state (1, n) as the recursion reads it, ``q[:, i]`` -> the float q[0, i]: the same
    operations on scalars (numpy's cos and sin, IEEE products and sums), without the cost of
    numpy calls on arrays of one element."""

    def __init__(self, row: np.ndarray):
        self.items = row[0].tolist()

    def __getitem__(self, key):
        return self.items[key[1]]


def _rnea_chunk(joints, q, qd, qdd, vd0, f_tip=None):
    """tau_i of the recursion (a list of n (N,) arrays or 0.0); vd0 = -g, the base's
    acceleration; f_tip, the force the environment exerts on the last link at the origin of
    frame {n}, in frame {n} (None: none). Also run on symbols by
    :mod:`backhoe.dynamics.tracing`."""
    n = len(joints)
    cs = []
    w = (_ZERO, _ZERO, _ZERO)
    wd = (_ZERO, _ZERO, _ZERO)
    vd = vd0
    F, Nm = [], []
    ws = []
    for i, jt in enumerate(joints):
        th = q[:, i] + jt.offset if jt.offset else q[:, i]
        c, s = np.cos(th), np.sin(th)
        cs.append((c, s))
        qdi = _ZERO if qd is None else qd[:, i]
        qddi = _ZERO if qdd is None else qdd[:, i]
        zq = (_ZERO, _ZERO, qdi)
        wd = jt.to_local(c, s, _vadd(wd, (_ZERO, _ZERO, qddi), _cross(w, zq)))
        w = jt.to_local(c, s, _vadd(w, zq))
        vd = _vadd(_cross(wd, jt.pstar), _cross(w, _cross(w, jt.pstar)), jt.to_local(c, s, vd))
        ac = _vadd(_cross(wd, jt.com), _cross(w, _cross(w, jt.com)), vd)
        F.append(_scale(jt.mass, ac))
        Nm.append(_vadd(jt.inertia_times(wd), _cross(w, jt.inertia_times(w))))
        ws.append(w)
    f = (_ZERO, _ZERO, _ZERO) if f_tip is None else tuple(_neg(x) for x in f_tip)
    nm = (_ZERO, _ZERO, _ZERO)
    tau = [None] * n
    for i in range(n - 1, -1, -1):
        jt = joints[i]
        if i + 1 < n:
            c, s = cs[i + 1]
            f_par = joints[i + 1].to_parent(c, s, f)
            n_par = joints[i + 1].to_parent(c, s, nm)
        else:
            f_par, n_par = f, nm
        lever = tuple(_add(p, r) for p, r in zip(jt.pstar, jt.com, strict=True))
        nm = _vadd(n_par, _cross(jt.pstar, f_par), _cross(lever, F[i]), Nm[i])
        f = _vadd(f_par, F[i])
        tau[i] = _add(*(_mul(jt.axis[k], nm[k]) for k in range(3)))
    return tau


def rnea(machine, q, qd=None, qdd=None, gravity=None) -> np.ndarray:
    """Joint torques ``M(q) qdd + C(q, qd) qd + G(q)`` by recursive Newton-Euler.

    Parameters
    ----------
    q : ndarray, shape (N, n)
        Joint angles [rad].
    qd, qdd : ndarray, shape (N, n), or None
        Joint rates [rad/s] and accelerations [rad/s^2]; None means zero (and is cheaper).
    gravity : ndarray, shape (3,), or None
        Gravitational acceleration in the base frame [m/s^2]; None means zero.

    Returns
    -------
    ndarray, shape (N, n)
        Joint torques [N m] (forces for prismatic joints do not occur: all joints revolute).
    """
    joints = _joints(machine)
    g = (0.0, 0.0, 0.0) if gravity is None else tuple(float(x) for x in gravity)
    N, n = q.shape
    if N == 1:  # one state: the recursion on scalars
        vd0 = tuple(_const(-x) for x in g)
        rows = (None if x is None else _Row(x) for x in (q, qd, qdd))
        return np.array([_rnea_chunk(joints, *rows, vd0)], dtype=float)
    out = np.zeros((N, n))
    for start in range(0, N, _CHUNK):
        sl = slice(start, start + _CHUNK)
        tau = _rnea_chunk(
            joints,
            q[sl],
            None if qd is None else qd[sl],
            None if qdd is None else qdd[sl],
            tuple(_const(-x) for x in g),
        )
        for i, t in enumerate(tau):
            out[sl, i] = t
    return out
