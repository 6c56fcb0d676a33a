"""The symbolic side of the inertial regressor (SymPy): tau = Y(theta, thetad, thetadd) pi.

The trace form of :mod:`backhoe.dynamics.symbolic` (the seed paper's eqs. (11)-(13)) is linear
in each link's pseudo-inertia J_p, and J_p is linear in the link's ten standard parameters
(mass m, first moment m c, inertia tensor I_o about the frame origin; Atkeson, An and Hollerbach,
"Estimation of inertial parameters of manipulator loads and links", IJRR 5(3), 1986)::

    J_p = [[tr(I_o)/2 E - I_o, m c], [(m c)^T, m]]

so the derivation is the one of M, C, G with these ten symbols per link, and Y is the Jacobian
of tau with respect to them (exact: tau is linear). The geometry (a, d) stays symbolic where it
is nonzero and the twists are exact, so one derivation serves every machine of a structure.
Imported only when the disk cache misses (SymPy costs about 0.5 s to import).
"""

from __future__ import annotations

import sympy as sp

from backhoe.dynamics.symbolic import _PRINTER, _Q, _dh, _exact_angle, _Trig

__all__ = ["PARAMETER_KEYS", "derive_regressor", "regressor_source"]

#: per link, the order of backhoe.identify.parameters.LINK_PARAMETERS
PARAMETER_KEYS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Ixz", "Iyy", "Iyz", "Izz")


def _link_parameters(j: int) -> dict:
    return {k: sp.Symbol(f"{k}_{j}", real=True) for k in PARAMETER_KEYS}


def _pseudo_inertia(s: dict) -> sp.Matrix:
    """J about the frame origin from (m, m c, I_o): the second moment is tr(I_o)/2 E - I_o."""
    Io = sp.Matrix(
        [
            [s["Ixx"], s["Ixy"], s["Ixz"]],
            [s["Ixy"], s["Iyy"], s["Iyz"]],
            [s["Ixz"], s["Iyz"], s["Izz"]],
        ]
    )
    h = sp.Matrix([s["mx"], s["my"], s["mz"]])
    J = sp.zeros(4, 4)
    J[:3, :3] = (Io.trace() / 2) * sp.eye(3) - Io
    J[:3, 3] = h
    J[3, :3] = h.T
    J[3, 3] = s["m"]
    return J


def derive_regressor(structure: tuple) -> dict:
    """Y (n, 10 n) of the structure (n, DH twists [rad], (a zero?, d zero?) per link).

    Returns a dict: "Y" (sympy Matrix, polynomials in c_i, s_i), "trig" (the c_i, s_i symbols),
    "qd", "qdd", "gravity", "a", "d" (symbols, a and d of zero links as 0 and left out)."""
    n, alphas, zero_geometry = structure
    first = 5 - n  # the paper's joint numbers: swing 1, boom 2, arm 3, bucket 4
    trig = _Trig(n)
    qd = sp.symbols(f"qd_0:{n}", real=True)
    qdd = sp.symbols(f"qdd_0:{n}", real=True)
    gvec = sp.symbols("g_x g_y g_z", real=True)
    geo = {"a": [], "d": []}
    links, local = [], []
    for i in range(n):
        j = i + first
        ad = {}
        for key, zero in zip(("a", "d"), zero_geometry[i], strict=True):
            ad[key] = sp.Integer(0) if zero else sp.Symbol(f"{key}_{j}", real=True)
            if not zero:
                geo[key].append(ad[key])
        local.append(_dh(trig.c[i], trig.s[i], ad["d"], ad["a"], _exact_angle(alphas[i])))
        links.append(_link_parameters(j))
    T0 = [sp.eye(4)]
    for i in range(n):
        T0.append((T0[-1] * local[i]).applyfunc(trig.reduce))
    dT = [[None] * n for _ in range(n)]  # dT[p][j] = d({0}T{p+1}) / d theta_j
    for p in range(n):
        tail = sp.eye(4)
        for j in range(p, -1, -1):
            tail = (local[j] * tail).applyfunc(trig.reduce)
            dT[p][j] = (T0[j] * _Q * tail).applyfunc(trig.reduce)
    J = [_pseudo_inertia(s) for s in links]
    M = sp.zeros(n, n)
    for i in range(n):
        for j in range(i, n):
            e = sum(
                ((dT[p][j] * J[p] * dT[p][i].T).trace() for p in range(max(i, j), n)),
                sp.Integer(0),
            )
            M[i, j] = M[j, i] = trig.reduce(e)
    dM = [M.applyfunc(lambda e, k=k: trig.diff(e, k)) for k in range(n)]
    g4 = sp.Matrix([*gvec, 0])
    tau = []
    for i in range(n):
        e = sum((M[i, j] * qdd[j] for j in range(n)), sp.Integer(0))
        # C qd with the Christoffel symbols: sum_jk (dM_ij/dq_k - dM_jk/dq_i / 2) qd_j qd_k
        e += sum(
            (dM[k][i, j] - dM[i][j, k] / 2) * qd[j] * qd[k] for j in range(n) for k in range(n)
        )
        for p in range(i, n):
            h = sp.Matrix([links[p]["mx"], links[p]["my"], links[p]["mz"], links[p]["m"]])
            e += -(g4.T * dT[p][i] * h)[0, 0]
        tau.append(sp.expand(e))
    params = [s[k] for s in links for k in PARAMETER_KEYS]
    Y = sp.zeros(n, len(params))
    for i in range(n):
        poly = sp.Poly(tau[i], *params)
        for monom, coeff in poly.terms():
            Y[i, monom.index(1)] = coeff
    return {
        "Y": Y, "trig": tuple(trig.c) + tuple(trig.s), "qd": qd, "qdd": qdd, "gravity": gvec,
        "a": tuple(geo["a"]), "d": tuple(geo["d"]),
    }  # fmt: skip


def regressor_source(derived: dict, jit: bool) -> str:
    """A module with ``fill(Y, <trig>, <qd>, <qdd>, g_x, g_y, g_z, <a>, <d>)`` writing the nonzero
    entries of Y (n, p) of one state (scalars; or arrays of N states with Y of shape (n, p, N));
    with `jit`, ``fill`` is numba-compiled and ``batch(TH, QD, QDD, g, a, d, out)`` loops over
    the states (TH (N, n) DH angles, out (N, n, p) zeroed by the caller)."""
    Y = derived["Y"]
    entries = [(i, j) for i in range(Y.rows) for j in range(Y.cols) if Y[i, j] != 0]
    reps, reduced = sp.cse([Y[i, j] for i, j in entries])
    args = [*derived["trig"], *derived["qd"], *derived["qdd"], *derived["gravity"]]
    args += [*derived["a"], *derived["d"]]
    body = [f"{a} = {_PRINTER.doprint(b)}" for a, b in reps]
    body += [
        f"Y[{i}, {j}] = {_PRINTER.doprint(e)}" for (i, j), e in zip(entries, reduced, strict=True)
    ]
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
    fill = f"{deco}def fill(Y, {', '.join(str(a) for a in args)}):\n"
    fill += "\n".join(f"    {line}" for line in body) + "\n"
    parts = ["\n".join(head), fill]
    if jit:
        n = Y.rows
        call = [f"np.cos(TH[k, {i}])" for i in range(n)] + [f"np.sin(TH[k, {i}])" for i in range(n)]
        call += [f"QD[k, {i}]" for i in range(n)] + [f"QDD[k, {i}]" for i in range(n)]
        call += ["g[0]", "g[1]", "g[2]"]
        call += [f"a[{i}]" for i in range(len(derived["a"]))]
        call += [f"d[{i}]" for i in range(len(derived["d"]))]
        parts.append(
            "@_jit\ndef batch(TH, QD, QDD, g, a, d, out):\n"
            "    for k in range(TH.shape[0]):\n"
            f"        fill(out[k], {', '.join(call)})\n"
        )
    return "\n\n".join(parts)
