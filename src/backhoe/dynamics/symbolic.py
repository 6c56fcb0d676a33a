"""The symbolic side of the Lagrange-Euler model (SymPy): the trace-form derivation of M, C, G,
their LaTeX, and the printer that turns closed forms into Python source.

Importing SymPy costs about 0.4-0.7 s, so :mod:`backhoe.dynamics.lagrange` imports this module
only when its disk cache misses (a first run) or LaTeX is asked for.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

__all__ = ["SymbolicModel", "derive", "latex_of", "function_source", "numeric_source"]


_Q = sp.Matrix([[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]])


def _exact_angle(alpha: float):
    """alpha [rad] as an exact multiple of pi/12 when it is one (90 deg -> pi/2), else a Float."""
    k = alpha / (np.pi / 12)
    if abs(k - round(k)) < 1e-12:
        return sp.pi * sp.Rational(int(round(k)), 12)
    return sp.Float(alpha)


@dataclass(frozen=True)
class SymbolicModel:
    """M(theta), C(theta, thetad), G(theta) as SymPy matrices in DH angles theta."""

    theta: tuple
    thetad: tuple
    gravity: tuple
    params: tuple  # parameter symbols in the order of `values`
    M: sp.Matrix  # polynomials in trig.c, trig.s (cos and sin of theta)
    C: sp.Matrix
    G: sp.Matrix
    trig: object


def _link_symbols(i: int, n: int):
    j = i + 5 - n  # the paper's numbering: swing 1, boom 2, arm 3, bucket 4
    return {
        "a": sp.Symbol(f"a_{j}", real=True),
        "d": sp.Symbol(f"d_{j}", real=True),
        "m": sp.Symbol(f"m_{j}", positive=True),
        "cx": sp.Symbol(rf"\bar{{x}}_{j}", real=True),
        "cy": sp.Symbol(rf"\bar{{y}}_{j}", real=True),
        "cz": sp.Symbol(rf"\bar{{z}}_{j}", real=True),
        "Ixx": sp.Symbol(f"I_{{xx{j}}}", real=True),
        "Iyy": sp.Symbol(f"I_{{yy{j}}}", real=True),
        "Izz": sp.Symbol(f"I_{{zz{j}}}", real=True),
        "Ixy": sp.Symbol(f"I_{{xy{j}}}", real=True),
        "Ixz": sp.Symbol(f"I_{{xz{j}}}", real=True),
        "Iyz": sp.Symbol(f"I_{{yz{j}}}", real=True),
    }


def _dh(c, s, d, a, alpha):
    ca, sa = sp.cos(alpha), sp.sin(alpha)
    return sp.Matrix(
        [[c, -s * ca, s * sa, a * c], [s, c * ca, -c * sa, a * s], [0, sa, ca, d], [0, 0, 0, 1]]
    )


def _pseudo_inertia(s: dict) -> sp.Matrix:
    """J = integral of r r^T dm about the frame origin (homogeneous r), from COM inertia."""
    m, c = s["m"], sp.Matrix([s["cx"], s["cy"], s["cz"]])
    Icom = sp.Matrix(
        [
            [s["Ixx"], -s["Ixy"], -s["Ixz"]],
            [-s["Ixy"], s["Iyy"], -s["Iyz"]],
            [-s["Ixz"], -s["Iyz"], s["Izz"]],
        ]
    )
    second = (Icom.trace() / 2) * sp.eye(3) - Icom + m * c * c.T  # integral of p p^T dm
    J = sp.zeros(4, 4)
    J[:3, :3] = second
    J[:3, 3] = m * c
    J[3, :3] = (m * c).T
    J[3, 3] = m
    return J


class _Trig:
    """Polynomials in c_i = cos(theta_i), s_i = sin(theta_i), kept reduced by s_i^2 = 1 - c_i^2.

    Working with polynomials instead of trig functions keeps the derivation fast and the
    result canonical (no trigsimp needed for the numbers)."""

    def __init__(self, n):
        first = 5 - n
        self.c = sp.symbols(f"c_{first}:5", real=True)
        self.s = sp.symbols(f"s_{first}:5", real=True)
        self.gens = tuple(self.c) + tuple(self.s)
        self.n = n

    def reduce(self, e):
        e = sp.expand(e)
        if e == 0:
            return sp.Integer(0)
        poly = sp.Poly(e, *self.gens)
        n = self.n
        out = {}
        for monom, coeff in poly.terms():
            # expand s^k = s^(k mod 2) (1 - c^2)^(k // 2) for every joint
            term = {monom[:n] + (0,) * n: coeff}
            for i in range(n):
                k = monom[n + i]
                new = {}
                base = (
                    [(0, 1)]
                    if k < 2
                    else [(2 * r, sp.binomial(k // 2, r) * (-1) ** r) for r in range(k // 2 + 1)]
                )
                for mon, cf in term.items():
                    for dc, bc in base:
                        mm = list(mon)
                        mm[i] += dc
                        mm[n + i] = k % 2
                        key = tuple(mm)
                        new[key] = new.get(key, 0) + cf * bc
                term = new
            for key, cf in term.items():
                out[key] = out.get(key, 0) + cf
        return sp.Add(
            *(
                sp.expand(cf) * sp.Mul(*(g**p for g, p in zip(self.gens, key, strict=True)))
                for key, cf in out.items()
                if sp.expand(cf) != 0
            )
        )

    def diff(self, e, k):
        """d e / d theta_k."""
        return self.reduce(-self.s[k] * sp.diff(e, self.c[k]) + self.c[k] * sp.diff(e, self.s[k]))

    def to_trig(self, e, theta):
        sub = {self.c[i]: sp.cos(theta[i]) for i in range(self.n)}
        sub.update({self.s[i]: sp.sin(theta[i]) for i in range(self.n)})
        return e.xreplace(sub)


def derive(structure: tuple) -> SymbolicModel:
    """M, C, G of the structure (n, DH twists, zero parameters) as polynomials in cos/sin."""
    n, alphas, zeros = structure
    first = 5 - n  # the paper's joint numbers
    theta = sp.symbols(f"theta_{first}:5", real=True)
    thetad = sp.symbols(rf"\dot{{\theta}}_{first}:5", real=True)
    gvec = sp.symbols("g_x g_y g_z", real=True)
    trig = _Trig(n)
    links = []
    params = []
    for i in range(n):
        s = _link_symbols(i, n)
        for key in list(s):
            if key in zeros[i]:
                s[key] = sp.Integer(0)
            else:
                params.append((i, key, s[key]))
        links.append(s)
    local = [
        _dh(trig.c[i], trig.s[i], links[i]["d"], links[i]["a"], _exact_angle(alphas[i]))
        for i in range(n)
    ]
    T0 = [sp.eye(4)]  # {0}T{i}
    for i in range(n):
        T0.append((T0[-1] * local[i]).applyfunc(trig.reduce))
    # d[p][j] = d({0}T{p+1}) / d theta_j, with links and joints numbered from 0
    d = [[None] * n for _ in range(n)]
    for p in range(n):
        tail = sp.eye(4)
        for j in range(p, -1, -1):
            tail = (local[j] * tail).applyfunc(trig.reduce)  # {j-1}T{p}, built from the tip down
            d[p][j] = (T0[j] * _Q * tail).applyfunc(trig.reduce)
    J = [_pseudo_inertia(links[p]) for p in range(n)]
    M = sp.zeros(n, n)
    for i in range(n):
        for j in range(i, n):
            e = sum(
                ((d[p][j] * J[p] * d[p][i].T).trace() for p in range(max(i, j), n)), sp.Integer(0)
            )
            M[i, j] = M[j, i] = trig.reduce(e)
    dM = [M.applyfunc(lambda e, k=k: trig.diff(e, k)) for k in range(n)]
    C = sp.zeros(n, n)
    for i in range(n):
        for j in range(n):
            C[i, j] = sp.expand(
                sum((dM[k][i, j] + dM[j][i, k] - dM[i][j, k]) * thetad[k] / 2 for k in range(n))
            )
    g4 = sp.Matrix([*gvec, 0])
    G = sp.zeros(n, 1)
    for i in range(n):
        e = 0
        for p in range(i, n):
            r = sp.Matrix([links[p]["cx"], links[p]["cy"], links[p]["cz"], 1])
            e += -links[p]["m"] * (g4.T * d[p][i] * r)[0, 0]
        G[i] = trig.reduce(e)
    return SymbolicModel(
        theta=theta, thetad=thetad, gravity=gvec, params=tuple(params), M=M, C=C, G=G, trig=trig
    )


_PRINTER = PythonCodePrinter({"fully_qualified_modules": False})


def function_source(signature: str, exprs, head=()) -> str:
    """Python source of the function `signature` (a ``def`` line) returning the tuple of
    `exprs`, common subexpressions eliminated; `head` lines (no indent) run first. Math
    functions print bare (``cos``), for a module that imports them from math or numpy."""
    reps, reduced = sp.cse(list(exprs))
    body = [f"{a} = {_PRINTER.doprint(b)}" for a, b in reps]
    ret = "return (" + ", ".join(_PRINTER.doprint(e) for e in reduced) + ",)"
    return "\n".join([signature, *(f"    {line}" for line in (*head, *body, ret))])


def latex_of(sm: SymbolicModel) -> tuple:
    """(name, LaTeX) of M, H (= C), G in DH angles, trig-simplified."""

    def tex(mat):
        return sp.latex(mat.applyfunc(lambda e: sp.trigsimp(sm.trig.to_trig(e, sm.theta))))

    return (("M", tex(sm.M)), ("H", tex(sm.C)), ("G", tex(sm.G)))


def numeric_source(sm: SymbolicModel, n: int, values: tuple) -> str:
    """A module of mass, coriolis, gravity, tau on the columns c_i, s_i (cos, sin of theta),
    qd_i, qdd_i, g_x.. for the machine's numbers (the parameters substituted)."""
    subs = {sym: sp.Float(v, 17) for (_, _, sym), v in zip(sm.params, values, strict=True)}
    qd = sp.symbols(f"qd_0:{n}", real=True)
    qdd = sp.symbols(f"qdd_0:{n}", real=True)
    subs.update(zip(sm.thetad, qd, strict=True))
    M, C, G = (x.xreplace(subs) for x in (sm.M, sm.C, sm.G))
    tau = M * sp.Matrix(qdd) + C * sp.Matrix(qd) + G
    th = [*sm.trig.c, *sm.trig.s]

    def sig(name, *groups):
        return f"def {name}({', '.join(str(x) for g in groups for x in g)}):"

    return "\n\n\n".join([
        '"""Generated by backhoe.dynamics.lagrange for one machine; do not edit."""\n\n'
        "from numpy import cos, pi, sin, sqrt  # constants of twisted links print as sqrt(3), pi",
        function_source(sig("mass", th), M),
        function_source(sig("coriolis", th, qd), C),
        function_source(sig("gravity", th, sm.gravity), G),
        function_source(sig("tau", th, qd, qdd, sm.gravity), tau),
    ]) + "\n"  # fmt: skip
