"""Lagrange-Euler dynamics in the trace form of the seed paper, eqs. (5)-(13), derived with SymPy.

For a DH chain, ``d_pj = dT_p/dq_j = {0}T_{j-1} Q {j-1}T_p`` (Q: the derivative operator of a
revolute joint), and with J_p the 4x4 pseudo-inertia of link p about the origin of frame {p}::

    M_ij = sum_{p >= max(i, j)} Tr(d_pj J_p d_pi^T)                        (11)
    h_ijk = (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) / 2,  C_ij = sum_k h_ijk qd_k   (12), (33)
    G_i = -sum_{p >= i} m_p g^T d_pi r_p                                     (13), sign restored

Eq. (13) is printed without the minus sign that follows from eq. (8) (see docs/paper.md).
The derivation is symbolic in the link parameters (mass, centre of mass, inertia, a, d) with
the twists alpha exact; parameters that are zero in the machine are set to zero before the
derivation so the expressions simplify. It is cached per structure, in memory and on disk
(:mod:`backhoe.dynamics.cache`, pickled, keyed by the structure, this file and the SymPy
version), and the numeric functions are generated once per machine with common-subexpression
elimination.
"""

from __future__ import annotations

import functools
import json
import pickle
from dataclasses import dataclass

import numpy as np
import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

from backhoe.dynamics import cache

__all__ = [
    "symbolic_model", "compiled_model", "latex_terms", "SymbolicModel", "function_source",
    "parameter_values",
]  # fmt: skip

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


def link_values(machine, i: int) -> dict:
    inertia = machine.inertia[i]
    return {
        "a": machine.a[i],
        "d": machine.d[i],
        "m": machine.mass[i],
        "cx": machine.com[i][0],
        "cy": machine.com[i][1],
        "cz": machine.com[i][2],
        "Ixx": inertia[0, 0],
        "Iyy": inertia[1, 1],
        "Izz": inertia[2, 2],
        "Ixy": -inertia[0, 1],
        "Ixz": -inertia[0, 2],
        "Iyz": -inertia[1, 2],
    }


def _structure(machine) -> tuple:
    """What the symbolic form depends on: the twists and which parameters are zero."""
    zeros = tuple(
        tuple(sorted(k for k, v in link_values(machine, i).items() if v == 0.0))
        for i in range(machine.n)
    )
    return (machine.n, tuple(float(a) for a in machine.alpha), zeros)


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


# what a cached derivation depends on besides the structure
_DEPENDS = (cache.file_hash(__file__), cache.versions("backhoe", "sympy"))


def _entry(what: str, *parts) -> str:
    """The cache entry's name (without extension) for `what` made from `parts`."""
    return f"{what}_{cache.key(what, *parts, *_DEPENDS)}"


@functools.lru_cache(maxsize=16)
def _derive(structure: tuple) -> SymbolicModel:
    """The derivation, from the disk cache when there (a corrupt entry is derived again and
    rewritten)."""
    name = _entry("derivation", structure) + ".pickle"
    blob = cache.read("lagrange", name)
    if blob is not None:
        try:
            sm = pickle.loads(blob)
        except Exception:  # noqa: BLE001 - any unreadable entry is a miss
            sm = None
        if isinstance(sm, SymbolicModel):
            return sm
    cache.notice(f"deriving the Lagrange-Euler model of this {structure[0]}-DOF structure "
                 "(first run; cached afterwards)")  # fmt: skip
    sm = _derive_now(structure)
    cache.write("lagrange", name, pickle.dumps(sm, protocol=pickle.HIGHEST_PROTOCOL))
    return sm


def _derive_now(structure: tuple) -> SymbolicModel:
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


def symbolic_model(machine) -> SymbolicModel:
    """The symbolic M, C, G of a machine's structure (cached; parameters stay symbols)."""
    return _derive(_structure(machine))


def latex_terms(machine) -> dict[str, str]:
    """LaTeX of M(theta), C(theta, thetad) (the paper's H) and G(theta) for the machine's structure.

    Parameters
    ----------
    machine : Machine
        The machine (:func:`backhoe.load_machine`).
        Only its structure (n, DH twists, which parameters are zero) enters; values stay symbols.

    Returns
    -------
    dict of str to str
        Keys "M", "H", "G": LaTeX of the matrices in DH angles theta.
    """
    return dict(_latex(_structure(machine)))


@functools.lru_cache(maxsize=8)
def _latex(structure: tuple) -> tuple:
    """(name, LaTeX) of M, H, G; trigsimp is slow, so the strings are cached on disk too."""
    name = _entry("latex", structure) + ".json"
    blob = cache.read("lagrange", name)
    if blob is not None:
        try:
            return tuple(tuple(x) for x in json.loads(blob))
        except ValueError:  # corrupt: made again and rewritten
            pass
    out = _latex_now(structure)
    cache.write("lagrange", name, json.dumps(out).encode())
    return out


def _latex_now(structure: tuple) -> tuple:
    sm = _derive(structure)

    def tex(mat):
        return sp.latex(mat.applyfunc(lambda e: sp.trigsimp(sm.trig.to_trig(e, sm.theta))))

    return (("M", tex(sm.M)), ("H", tex(sm.C)), ("G", tex(sm.G)))


@dataclass(frozen=True)
class CompiledModel:
    """Numeric functions of one machine, vectorized over the leading axis.

    mass(theta) -> (N, n, n); coriolis(theta, thetad) -> (N, n, n); gravity(theta, g) -> (N, n);
    tau(theta, thetad, thetadd, g) -> (N, n). theta are DH angles [rad], g (3,) [m/s^2].
    """

    mass: object
    coriolis: object
    gravity: object
    tau: object


_PRINTER = PythonCodePrinter({"fully_qualified_modules": False})


def function_source(signature: str, exprs, head=()) -> str:
    """Python source of the function `signature` (a ``def`` line) returning the tuple of
    `exprs`, common subexpressions eliminated; `head` lines (no indent) run first. Math
    functions print bare (``cos``), for a module that imports them from math or numpy."""
    reps, reduced = sp.cse(list(exprs))
    body = [f"{a} = {_PRINTER.doprint(b)}" for a, b in reps]
    ret = "return (" + ", ".join(_PRINTER.doprint(e) for e in reduced) + ",)"
    return "\n".join([signature, *(f"    {line}" for line in (*head, *body, ret))])


def _vectorized(f, size, shape):
    """f of (N,) column arrays returning `size` values as an array of `shape` + (N,)."""

    def call(*cols):
        N = cols[0].shape[0] if cols and hasattr(cols[0], "shape") else 1
        out = np.empty((size, N))
        for k, v in enumerate(f(*cols)):
            out[k] = v
        return out.reshape(shape + (N,))

    return call


def _numeric_source(structure: tuple, values: tuple, _on_disk: bool) -> str:
    """A module of mass, coriolis, gravity, tau on the columns c_i, s_i (cos, sin of theta),
    qd_i, qdd_i, g_x.. for the machine's numbers (the parameters substituted)."""
    sm = _derive(structure)
    n = structure[0]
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
        '"""Generated by backhoe.dynamics.lagrange for one machine; do not edit."""',
        function_source(sig("mass", th), M),
        function_source(sig("coriolis", th, qd), C),
        function_source(sig("gravity", th, sm.gravity), G),
        function_source(sig("tau", th, qd, qdd, sm.gravity), tau),
    ]) + "\n"  # fmt: skip


@functools.lru_cache(maxsize=32)
def _compile(structure: tuple, values: tuple) -> CompiledModel:
    n = structure[0]
    mod, _ = cache.load_module(
        "lagrange", _entry("numeric", structure, values), functools.partial(_numeric_source, structure, values),
        ("mass", "coriolis", "gravity", "tau"),
    )  # fmt: skip
    mass_f = _vectorized(mod.mass, n * n, (n, n))
    cor_f = _vectorized(mod.coriolis, n * n, (n, n))
    grav_f = _vectorized(mod.gravity, n, (n,))
    tau_f = _vectorized(mod.tau, n, (n,))

    def cols(a):
        return [a[:, k] for k in range(a.shape[1])]

    def trig_cols(theta):
        return [np.cos(theta[:, k]) for k in range(n)] + [np.sin(theta[:, k]) for k in range(n)]

    def gcols(gv, N):
        return [np.full(N, float(x)) for x in gv]

    return CompiledModel(
        mass=lambda th_: np.moveaxis(mass_f(*trig_cols(th_)), -1, 0),
        coriolis=lambda th_, thd_: np.moveaxis(cor_f(*trig_cols(th_), *cols(thd_)), -1, 0),
        gravity=lambda th_, gv: np.moveaxis(
            grav_f(*trig_cols(th_), *gcols(gv, th_.shape[0])), -1, 0
        ),
        tau=lambda th_, thd_, thdd_, gv: np.moveaxis(
            tau_f(*trig_cols(th_), *cols(thd_), *cols(thdd_), *gcols(gv, th_.shape[0])), -1, 0
        ),
    )


def compiled_model(machine) -> CompiledModel:
    """Numeric M, C, G, tau of this machine (generated once per machine's numbers)."""
    structure = _structure(machine)
    return _compile(structure, parameter_values(machine))


def parameter_values(machine) -> tuple:
    """The machine's nonzero link parameters in the order of SymbolicModel.params (without
    deriving it: the same links, keys and zeros as _derive)."""
    zeros = _structure(machine)[2]
    return tuple(
        float(v)
        for i in range(machine.n)
        for key, v in link_values(machine, i).items()
        if key not in zeros[i]
    )
