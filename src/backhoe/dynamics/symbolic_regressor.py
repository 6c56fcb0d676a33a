"""The symbolic side of the inertial regressor (SymPy): tau = Y(theta, thetad, thetadd) pi.

The trace form of :mod:`backhoe.dynamics.symbolic` (the seed paper's eqs. (11)-(13)) is linear
in each link's pseudo-inertia J_p, and J_p is linear in the link's ten standard parameters
(mass m, first moment m c, inertia tensor I_o about the frame origin; Atkeson, An and Hollerbach,
"Estimation of inertial parameters of manipulator loads and links", IJRR 5(3), 1986)::

    J_p = [[tr(I_o)/2 E - I_o, m c], [(m c)^T, m]]

so the derivation is the one of M, C, G (eqs. (11)-(13), the DH matrices and the exact twists of
:mod:`backhoe.dynamics.symbolic`) with these ten symbols per link, and Y holds the coefficients
of tau in them (exact: tau is linear). The geometry (a, d) stays symbolic where it is nonzero,
so one derivation serves every machine of a structure. It runs on SymPy's sparse polynomial
rings rather than expression trees (4-DOF: 0.4 s against 7 s; symbolic.derive, which M, C, G
come from, is unchanged), and the code is printed in a greedy multivariate Horner form before
CSE. Imported only when the disk cache misses (SymPy costs about 0.5 s to import).
"""

from __future__ import annotations

import math

import sympy as sp

from backhoe.dynamics.regressor import PARAMETER_KEYS
from backhoe.dynamics.symbolic import _PRINTER, _exact_angle

__all__ = ["derive_regressor", "regressor_code", "regressor_source"]


def _matmul(A, B):
    return [[sum((A[i][k] * B[k][j] for k in range(4)), A[0][0] * 0) for j in range(4)]
            for i in range(4)]  # fmt: skip


class _Ring:
    """Polynomials in c_i, s_i (cos, sin of theta_i), a, d, qd, qdd, g and the parameters, as
    SymPy ring elements (sparse dicts: far faster than expression trees), with s_i^2 = 1 - c_i^2
    applied by :meth:`reduce`."""

    def __init__(self, n: int, geometry: tuple, exact: bool):
        first = 5 - n  # the paper's joint numbers: swing 1, boom 2, arm 3, bucket 4
        names = [f"c_{first + i}" for i in range(n)] + [f"s_{first + i}" for i in range(n)]
        self.a = [f"a_{first + i}" for i in range(n) if not geometry[i][0]]
        self.d = [f"d_{first + i}" for i in range(n) if not geometry[i][1]]
        names += [f"qd_{i}" for i in range(n)] + [f"qdd_{i}" for i in range(n)]
        names += ["g_x", "g_y", "g_z", *self.a, *self.d]  # the order of fill's arguments
        self.first_param = len(names)
        names += [f"{k}_{first + i}" for i in range(n) for k in PARAMETER_KEYS]
        self.R, *gens = sp.ring(names, sp.QQ if exact else sp.EX)
        self.x = dict(zip(names, gens, strict=True))
        self.names, self.n = names, n

    def reduce(self, p):
        """p with every s_i^k, k >= 2, replaced by s_i^(k mod 2) (1 - c_i^2)^(k // 2)."""
        n, out = self.n, {}
        for monom, coeff in p.items():
            terms = [(list(monom), coeff)]
            for i in range(n):
                k = monom[n + i]
                if k < 2:
                    continue
                new = []
                for mon, cf in terms:
                    for r in range(k // 2 + 1):
                        mm = mon.copy()
                        mm[i] += 2 * r
                        mm[n + i] = k % 2
                        new.append(
                            (mm, cf * self.R.domain.convert(math.comb(k // 2, r) * (-1) ** r))
                        )
                terms = new
            for mon, cf in terms:
                key = tuple(mon)
                out[key] = out.get(key, self.R.domain.zero) + cf
        return self.R.from_dict({k: v for k, v in out.items() if v})

    def dtheta(self, p, i: int):
        """d p / d theta_i = -s_i dp/dc_i + c_i dp/ds_i."""
        c, s = self.R.gens[i], self.R.gens[self.n + i]
        return self.reduce(-s * p.diff(c) + c * p.diff(s))


def _dh(ring: _Ring, i: int, alpha: float) -> list:
    x, n, first = ring.x, ring.n, 5 - ring.n
    c, s = ring.R.gens[i], ring.R.gens[n + i]
    al = _exact_angle(alpha)
    ca, sa = ring.R.domain.convert(sp.cos(al)), ring.R.domain.convert(sp.sin(al))
    a = x.get(f"a_{first + i}", ring.R.zero)
    d = x.get(f"d_{first + i}", ring.R.zero)
    one, zero = ring.R.one, ring.R.zero
    return [[c, -s * ca, s * sa, a * c], [s, c * ca, -c * sa, a * s],
            [zero, one * sa, one * ca, d], [zero, zero, zero, one]]  # fmt: skip


def _pseudo_inertia(ring: _Ring, i: int) -> list:
    """J about the frame origin from (m, m c, I_o): the second moment is tr(I_o)/2 E - I_o."""
    p = {k: ring.x[f"{k}_{5 - ring.n + i}"] for k in PARAMETER_KEYS}
    Io = [[p["Ixx"], p["Ixy"], p["Ixz"]], [p["Ixy"], p["Iyy"], p["Iyz"]],
          [p["Ixz"], p["Iyz"], p["Izz"]]]  # fmt: skip
    half = (p["Ixx"] + p["Iyy"] + p["Izz"]) * ring.R.domain.convert(sp.Rational(1, 2))
    J = [[(half if r == k else ring.R.zero) - Io[r][k] for k in range(3)] + [p[("mx", "my", "mz")[r]]]
         for r in range(3)]  # fmt: skip
    J.append([p["mx"], p["my"], p["mz"], p["m"]])
    return J


def _exact_twists(alphas) -> bool:
    return all(sp.cos(_exact_angle(a)).is_rational and sp.sin(_exact_angle(a)).is_rational
               for a in alphas)  # fmt: skip


def derive_regressor(structure: tuple) -> dict:
    """Y (n, 10 n) of the structure (n, DH twists [rad], (a zero?, d zero?) per link).

    Returns a dict: "Y" (n lists of 10 n ring elements: polynomials in c_i, s_i, a, d, qd, qdd,
    g), "ring" (the :class:`_Ring`)."""
    n, alphas, zero_geometry = structure
    ring = _Ring(n, zero_geometry, _exact_twists(alphas))
    R = ring.R
    local = [_dh(ring, i, alphas[i]) for i in range(n)]
    eye = [[R.one if r == k else R.zero for k in range(4)] for r in range(4)]
    Q = [[R.zero, -R.one, R.zero, R.zero], [R.one, R.zero, R.zero, R.zero], [R.zero] * 4,
         [R.zero] * 4]  # fmt: skip

    def red(A):
        return [[ring.reduce(e) for e in row] for row in A]

    T0 = [eye]
    for i in range(n):
        T0.append(red(_matmul(T0[-1], local[i])))
    dT = [[None] * n for _ in range(n)]  # dT[p][j] = d({0}T{p+1}) / d theta_j
    for p in range(n):
        tail = eye
        for j in range(p, -1, -1):
            tail = red(_matmul(local[j], tail))
            dT[p][j] = red(_matmul(_matmul(T0[j], Q), tail))
    J = [_pseudo_inertia(ring, p) for p in range(n)]

    def trace_form(A, Jp, B):  # Tr(A Jp B^T)
        AJ = _matmul(A, Jp)
        return sum((AJ[r][k] * B[r][k] for r in range(4) for k in range(4)), R.zero)

    M = [[None] * n for _ in range(n)]
    for i in range(n):
        for j in range(i, n):
            e = sum((trace_form(dT[p][j], J[p], dT[p][i]) for p in range(max(i, j), n)), R.zero)
            M[i][j] = M[j][i] = ring.reduce(e)
    dM = [[[ring.dtheta(M[i][j], k) for j in range(n)] for i in range(n)] for k in range(n)]
    x = ring.x
    qd = [x[f"qd_{i}"] for i in range(n)]
    qdd = [x[f"qdd_{i}"] for i in range(n)]
    g = [x["g_x"], x["g_y"], x["g_z"], R.zero]
    half = R.domain.convert(sp.Rational(1, 2))
    first = 5 - n
    Y = []
    for i in range(n):
        e = sum((M[i][j] * qdd[j] for j in range(n)), R.zero)
        # C qd with the Christoffel symbols: sum_jk (dM_ij/dq_k - dM_jk/dq_i / 2) qd_j qd_k
        e += sum(((dM[k][i][j] - dM[i][j][k] * half) * qd[j] * qd[k]
                  for j in range(n) for k in range(n)), R.zero)  # fmt: skip
        for p in range(i, n):
            h = [x[f"{k}_{first + p}"] for k in ("mx", "my", "mz", "m")]
            e -= sum((g[r] * dT[p][i][r][k] * h[k] for r in range(4) for k in range(4)), R.zero)
        Y.append(_columns(ring, e))
    return {"Y": Y, "ring": ring}


def _columns(ring: _Ring, tau) -> list:
    """The coefficients of tau (linear in the parameters) per parameter, as ring elements."""
    P = ring.first_param
    cols = [{} for _ in range(len(ring.names) - P)]
    for monom, coeff in tau.items():
        k = next(k for k in range(P, len(monom)) if monom[k])
        cols[k - P][monom[:k] + (0,) + monom[k + 1 :]] = coeff
    return [ring.R.from_dict(c) if c else ring.R.zero for c in cols]


def _nested(ring: _Ring, terms: dict):
    """A sparse polynomial as a SymPy expression in greedy multivariate Horner form (the most
    frequent variable factored out first): about half the operations of the expanded sum."""
    syms = ring.symbols
    if len(terms) == 1:
        ((monom, coeff),) = terms.items()
        return ring.R.domain.to_sympy(coeff) * sp.Mul(
            *(syms[v] ** e for v, e in enumerate(monom) if e)
        )
    counts = [0] * len(ring.names)
    for monom in terms:
        for v, e in enumerate(monom):
            if e:
                counts[v] += 1
    v = max(range(len(counts)), key=counts.__getitem__)
    if counts[v] == 0:
        return sp.Add(*(ring.R.domain.to_sympy(c) for c in terms.values()))
    inner, rest = {}, {}
    for monom, coeff in terms.items():
        if monom[v]:
            inner[monom[:v] + (monom[v] - 1,) + monom[v + 1 :]] = coeff
        else:
            rest[monom] = coeff
    out = syms[v] * _nested(ring, inner)
    return out + _nested(ring, rest) if rest else out


def regressor_code(derived: dict) -> dict:
    """The body of ``fill`` (lines, common subexpressions first) and its argument names: the
    nonzero entries of Y in Horner form (a third of the expanded form's time per state compiled,
    4-DOF), then CSE."""
    Y, ring = derived["Y"], derived["ring"]
    ring.symbols = [sp.Symbol(nm, real=True) for nm in ring.names]
    entries = [(i, j) for i in range(len(Y)) for j in range(len(Y[i])) if Y[i][j]]
    reps, reduced = sp.cse([_nested(ring, dict(Y[i][j].items())) for i, j in entries])
    args = ring.names[: ring.first_param]
    body = [f"{a} = {_PRINTER.doprint(b)}" for a, b in reps]
    body += [
        f"Y[{i}, {j}] = {_PRINTER.doprint(e)}" for (i, j), e in zip(entries, reduced, strict=True)
    ]
    return {"n": len(Y), "args": list(args), "body": body,
            "geometry": (len(ring.a), len(ring.d))}  # fmt: skip


def regressor_source(code: dict, jit: bool) -> str:
    """A module with ``fill(Y, <trig>, <qd>, <qdd>, g_x, g_y, g_z, <a>, <d>)`` writing the nonzero
    entries of Y (n, p) of one state (scalars; or arrays of N states with Y of shape (n, p, N));
    with `jit`, ``fill`` is numba-compiled and ``batch(TH, QD, QDD, g, a, d, out)`` loops over
    the states (TH (N, n) DH angles, out (N, n, p) zeroed by the caller). `code`:
    :func:`regressor_code`."""
    head = [
        '"""Generated by backhoe.dynamics.regressor for one structure; do not edit."""',
        "",
        "from math import pi, sqrt  # constants of twisted links print as sqrt(3), pi",
    ]
    deco = ""
    if jit:
        head += ["", "import numba", "import numpy as np", "",
                 '_jit = numba.njit(cache=True, error_model="numpy", nogil=True)']  # fmt: skip
        deco = "@_jit\n"
    fill = f"{deco}def fill(Y, {', '.join(code['args'])}):\n"
    fill += "\n".join(f"    {line}" for line in code["body"]) + "\n"
    parts = ["\n".join(head), fill]
    if jit:
        n, (na, nd) = code["n"], code["geometry"]
        call = [f"np.cos(TH[k, {i}])" for i in range(n)] + [f"np.sin(TH[k, {i}])" for i in range(n)]
        call += [f"QD[k, {i}]" for i in range(n)] + [f"QDD[k, {i}]" for i in range(n)]
        call += ["g[0]", "g[1]", "g[2]"]
        call += [f"a[{i}]" for i in range(na)] + [f"d[{i}]" for i in range(nd)]
        parts.append(
            "@_jit\ndef batch(TH, QD, QDD, g, a, d, out):\n"
            "    for k in range(TH.shape[0]):\n"
            f"        fill(out[k], {', '.join(call)})\n"
        )
    return "\n\n".join(parts)
