"""Straight-line source of the Newton-Euler recursion for one machine *structure*.

The recursion of :mod:`backhoe.dynamics.newton_euler` is run once on symbols instead of arrays:
every machine number that is not exactly 0 or 1 becomes a symbol read at run time from the
packed array ``P`` (:func:`backhoe.dynamics.compiled.pack`), the exact zeros and ones stay
numbers, so the same zero-propagation that makes the numpy path cheap prunes the generated code.
Each operation the recursion performs is emitted once (identical operations are shared), in the
order numpy performs it, so the compiled numbers equal the numpy path's. The result depends only
on the structure (n, which numbers are 0 or 1): every machine of that structure shares one
compile; the generated module is cached on disk by :mod:`backhoe.dynamics.compiled`.
"""

from __future__ import annotations

import numpy as np

from backhoe.dynamics import newton_euler as ne

__all__ = ["structure", "module_source", "sincos_source", "closed_form_lines"]

# columns of the packed array P (compiled.pack)
_A, _D, _CA, _SA, _OFF, _M, _COM, _IN = 0, 1, 2, 3, 4, 5, 6, 9


def structure(P: np.ndarray, g: np.ndarray) -> tuple:
    """(rows, gravity): per entry of P (n, 18) 0 or 1 when the number is exactly that, else None
    (a symbol); per component of gravity g (3,) [m/s^2] whether it is nonzero."""
    rows = tuple(tuple(x if x in (0.0, 1.0) else None for x in row) for row in P.tolist())
    return rows, tuple(bool(x != 0.0) for x in g.tolist())


class _Tape:
    """The emitted lines; identical operations return the variable already computed."""

    def __init__(self):
        self.lines: list[str] = []
        self.memo: dict[str, _Sym] = {}

    def op(self, expr: str) -> _Sym:
        if expr not in self.memo:
            name = f"t{len(self.memo)}"
            self.lines.append(f"{name} = {expr}")
            self.memo[expr] = _Sym(self, name)
        return self.memo[expr]


def _name(x) -> str:
    return x.name if isinstance(x, _Sym) else repr(float(x))


class _Sym:
    """A scalar of the generated code: arithmetic on it emits a line."""

    def __init__(self, tape: _Tape, name: str):
        self.tape, self.name = tape, name

    def _bin(self, sym: str, a, b, commutes: bool):
        if isinstance(a, _Dual) or isinstance(b, _Dual):
            return NotImplemented  # the _Dual's reflected operation
        x, y = _name(a), _name(b)
        if commutes and y < x:
            x, y = y, x  # a * b == b * a exactly in IEEE arithmetic, so share either order
        return self.tape.op(f"{x} {sym} {y}")

    def __add__(self, o):
        return self._bin("+", self, o, True)

    def __radd__(self, o):
        return self._bin("+", o, self, True)

    def __sub__(self, o):
        return self._bin("-", self, o, False)

    def __rsub__(self, o):
        return self._bin("-", o, self, False)

    def __mul__(self, o):
        return self._bin("*", self, o, True)

    def __rmul__(self, o):
        return self._bin("*", o, self, True)

    def __neg__(self):
        return self.tape.op(f"-{self.name}")

    def __bool__(self):
        return True

    def cos(self):  # np.cos on an object calls this; sin and cos share one reduction
        return self.tape.op(f"{self.tape.op(f'sincos({self.name})').name}[1]")

    def sin(self):
        return self.tape.op(f"{self.tape.op(f'sincos({self.name})').name}[0]")


def _parts(x, k: int):
    return (x.v, x.d) if isinstance(x, _Dual) else (x, (ne._ZERO,) * k)


class _Dual:
    """A value of the recursion with its derivatives along k directions (forward-mode
    differentiation of the traced code; each part a _Sym or a float)."""

    def __init__(self, v, d: tuple):
        self.v, self.d = v, d

    def __add__(self, o):
        (a, da), (b, db) = _parts(self, len(self.d)), _parts(o, len(self.d))
        return _Dual(ne._add(a, b), tuple(ne._add(x, y) for x, y in zip(da, db, strict=True)))

    __radd__ = __add__

    def __neg__(self):
        return _Dual(ne._neg(self.v), tuple(ne._neg(x) for x in self.d))

    def __sub__(self, o):
        return self + (-o if isinstance(o, _Dual) else ne._neg(o))

    def __rsub__(self, o):
        return (-self) + o

    def __mul__(self, o):
        (a, da), (b, db) = _parts(self, len(self.d)), _parts(o, len(self.d))
        d = tuple(ne._add(ne._mul(x, b), ne._mul(a, y)) for x, y in zip(da, db, strict=True))
        return _Dual(ne._mul(a, b), d)

    __rmul__ = __mul__

    def __bool__(self):
        return True

    def cos(self):
        s = self.v.sin()
        return _Dual(self.v.cos(), tuple(ne._neg(ne._mul(s, x)) for x in self.d))

    def sin(self):
        c = self.v.cos()
        return _Dual(self.v.sin(), tuple(ne._mul(c, x) for x in self.d))


class _Columns:
    """Stands for a batch q[:, i] in the recursion: q{i} (symbols) or fixed numbers."""

    def __init__(self, items):
        self.items = items

    def __getitem__(self, key):
        return self.items[key[1]]


class _SymJoint(ne._Joint):
    """A joint of the recursion whose numbers are symbols p{i}_{k} (0 and 1 stay numbers)."""

    def __init__(self, tape, pattern, i):  # noqa: D107 - no super().__init__: no machine
        def p(k):
            v = pattern[i][k]
            return v if v is not None else _Sym(tape, f"p{i}_{k}")

        self.ca, self.sa = p(_CA), p(_SA)
        self.pstar = (p(_A), ne._mul(p(_D), self.sa), ne._mul(p(_D), self.ca))
        self.com = tuple(p(_COM + k) for k in range(3))
        self.mass = p(_M)
        self.inertia = [[p(_IN + 3 * r + k) for k in range(3)] for r in range(3)]
        self.axis = (ne._ZERO, self.sa, self.ca)
        self.offset = p(_OFF)


def _trace(tape, joints, n, qd, qdd, gravity, unit=None, dual=False, load_from=None):
    """tau of the recursion with symbols q{j}, v{j} (if qd), a{j} (if qdd) or a unit
    acceleration of joint `unit` (a column of M), and gravity's nonzero components; with
    `dual`, each tau carries its derivatives along q0..q{n-1} (_Dual); with `load_from` = s, a
    tip force f0, f1, f2 (the soil's on the bucket tip, in frame {s}) acts on the last link."""
    q = [_Sym(tape, f"q{j}") for j in range(n)]
    if dual:
        q = [_Dual(x, tuple(1.0 if k == j else 0.0 for k in range(n))) for j, x in enumerate(q)]
    q = _Columns(q)
    v = _Columns([_Sym(tape, f"v{j}") for j in range(n)]) if qd else None
    if unit is not None:
        a = _Columns([1.0 if j == unit else 0.0 for j in range(n)])
    else:
        a = _Columns([_Sym(tape, f"a{j}") for j in range(n)]) if qdd else None
    vd0 = tuple(_Sym(tape, f"mg{k}") if gravity and gravity[k] else 0.0 for k in range(3))
    tip = None
    if load_from is not None:  # into frame {n}: R_j^T for j = s+1..n, as the recursion's own
        tip = tuple(_Sym(tape, f"f{k}") for k in range(3))
        for j in range(load_from, n):
            jt = joints[j]
            th = q[:, j] + jt.offset if jt.offset else q[:, j]
            tip = jt.to_local(np.cos(th), np.sin(th), tip)
    return ne._rnea_chunk(joints, q, v, a, vd0, tip)


class _Given:
    """Joint j's angle when its cosine and sine (the DH offset added) are inputs c{j}, s{j}:
    the recursion's ``q + offset`` is the same angle, and its cos / sin name those inputs."""

    def __init__(self, tape: _Tape, j: int):
        self.c, self.s = _Sym(tape, f"c{j}"), _Sym(tape, f"s{j}")

    def __add__(self, offset):
        return self

    def cos(self):
        return self.c

    def sin(self):
        return self.s


def closed_form_lines(machine, name: str, kind: str) -> list[str]:
    """Source lines of a scalar function of one state of `machine` with its numbers folded in
    as constants, by the traced recursion (straight-line code, exact zeros and ones pruned).
    kind "dynamics": ``def {name}(c0, s0, .., d0, .., gx, gy, gz)`` -> the tuple (M row-major,
    C qd + G); kind "gravity": ``def {name}(c0, s0, .., gx, gy, gz)`` -> G. c{j}, s{j}: cos
    and sin of the DH angle q{j} + theta_offset[j]; d{j}: qd [rad/s]; gx, gy, gz: gravity in
    the base frame [m/s^2]; M [kg m^2], C qd + G [N m]. M's entry (i, j), i >= j, is row i of
    the column traced with a unit acceleration of joint j (the upper triangle mirrors it);
    C qd + G is one pass with qdd = 0."""
    n = machine.n
    tape = _Tape()
    joints = [ne._Joint(machine, i) for i in range(n)]
    q = _Columns([_Given(tape, j) for j in range(n)])
    vd0 = tuple(_Sym(tape, f"mg{k}") for k in range(3))
    cs = ", ".join(f"c{j}, s{j}" for j in range(n))
    head = ["mg0, mg1, mg2 = -gx, -gy, -gz"]
    if kind == "gravity":
        outs = ne._rnea_chunk(joints, q, None, None, vd0)
        sig = f"def {name}({cs}, gx, gy, gz):"
    else:
        cols = [
            ne._rnea_chunk(joints, q, None, _Columns([float(k == j) for k in range(n)]), (0.0,) * 3)
            for j in range(n)
        ]
        v = _Columns([_Sym(tape, f"d{j}") for j in range(n)])
        bias = ne._rnea_chunk(joints, q, v, None, vd0)
        outs = [cols[min(i, j)][max(i, j)] for i in range(n) for j in range(n)] + list(bias)
        ds = ", ".join(f"d{j}" for j in range(n))
        sig = f"def {name}({cs}, {ds}, gx, gy, gz):"
    ret = ", ".join(_name(x) for x in outs)
    return [sig, *(f"    {x}" for x in head + tape.lines), f"    return ({ret},)"]


def _coriolis(tape, joints, n) -> list[str]:
    """Output lines of C(q, qd) from the Christoffel symbols of the first kind of M (the
    definition of lagrange.py, eq. (12)): C_ij = sum_k (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i)
    qd_k / 2, with M's columns traced as unit accelerations and differentiated forward."""
    cols = [_trace(tape, joints, n, False, None, None, unit=j, dual=True) for j in range(n)]
    d = [[_parts(cols[j][i], n)[1] for j in range(n)] for i in range(n)]  # d[i][j][k]: raw M
    # dM[k][i][j] = d(M_ij)/dq_k of the symmetrised M (as the kind "mass")
    dM = [[[ne._mul(0.5, ne._add(d[i][j][k], d[j][i][k])) for j in range(n)] for i in range(n)]
          for k in range(n)]  # fmt: skip
    v = [_Sym(tape, f"v{k}") for k in range(n)]
    outs = []
    for i in range(n):
        for j in range(n):
            terms = [
                ne._mul(ne._mul(0.5, ne._add(dM[k][i][j], dM[j][i][k], ne._neg(dM[i][j][k]))), v[k])
                for k in range(n)
            ]
            outs.append(f"out[r, {i}, {j}] = {_name(ne._add(*terms))}")
    return outs


def _body(structure_, kind: str) -> tuple[list[str], list[str]]:
    """(lines of one state, output assignments) for kind "inverse", "gravity", "mass" or
    "forward" (inputs q{j}, v{j}, a{j} (qdd or tau); outputs written to out[r, ...])."""
    pattern, grav = structure_
    n = len(pattern)
    tape = _Tape()
    joints = [_SymJoint(tape, pattern, i) for i in range(n)]
    outs: list[str] = []
    kind, _, frame = kind.partition("_load")
    load_from = int(frame) if frame else None
    if kind in ("inverse", "gravity"):
        full = kind == "inverse"
        tau = _trace(tape, joints, n, full, full, grav, load_from=load_from)
        outs = [f"out[r, {j}] = {_name(t)}" for j, t in enumerate(tau)]
        return tape.lines, outs
    if kind == "coriolis":
        return tape.lines, _coriolis(tape, joints, n)
    cols = [_trace(tape, joints, n, False, None, None, unit=j) for j in range(n)]
    if kind == "mass":
        M = [
            [f"(0.5 * ({_name(cols[j][i])} + {_name(cols[i][j])}))" for j in range(n)]
            for i in range(n)
        ]
        outs = [f"out[r, {i}, {j}] = {M[i][j]}" for i in range(n) for j in range(n)]
        return tape.lines, outs
    # M's lower triangle from the columns' lower parts (M_ij, i >= j, of column j: its
    # recursion need not reach links below j); the numpy path's symmetrised M differs from it by
    # rounding only. Structural zeros stay 0.0, so the solve skips them (a swing joint's row)
    M = [[cols[j][i] for j in range(i + 1)] for i in range(n)]
    bias = _trace(tape, joints, n, True, False, grav, load_from=load_from)
    b = [ne._sub(_Sym(tape, f"a{j}"), bias[j]) for j in range(n)]
    x = _ldlt_solve(tape, M, b)
    return tape.lines, [f"out[r, {j}] = {_name(x[j])}" for j in range(n)]


def _ldlt_solve(tape: _Tape, M: list, b: list) -> list:
    """x = M^-1 b by M = L D L^T (Golub & Van Loan, "Matrix Computations", 4th ed. (2013),
    alg. 4.1.2; M symmetric positive definite, lower triangle M[i][j], j <= i): no square
    roots and one division per row (1 / D_j), exact zeros of M skipped."""
    n = len(b)
    L = [[ne._ZERO] * n for _ in range(n)]
    inv_d = []
    for j in range(n):
        w = []  # w[k] = L_jk D_k
        for k in range(j):
            acc = M[j][k]
            for i in range(k):
                acc = ne._sub(acc, ne._mul(w[i], L[k][i]))
            w.append(acc)
            L[j][k] = ne._mul(acc, inv_d[k])
        d = M[j][j]
        for k in range(j):
            d = ne._sub(d, ne._mul(w[k], L[j][k]))
        inv_d.append(tape.op(f"1.0 / {_name(d)}"))
    y = []
    for j in range(n):  # L y = b
        acc = b[j]
        for k in range(j):
            acc = ne._sub(acc, ne._mul(L[j][k], y[k]))
        y.append(acc)
    x = [ne._ZERO] * n
    for j in range(n - 1, -1, -1):  # L^T x = D^-1 y
        acc = ne._mul(y[j], inv_d[j])
        for k in range(j + 1, n):
            acc = ne._sub(acc, ne._mul(L[k][j], x[k]))
        x[j] = acc
    return x


_HEAD = '''"""Generated by backhoe.dynamics.tracing: Newton-Euler for one machine structure."""
import numba
from numba import prange
from math import cos, sin, sqrt

_jit = numba.njit(cache={cache}, error_model="numpy", nogil=True)
# FMA contraction and reciprocals move results by a few ulp (tests hold them to 1e-12 of the
# numpy path); no nnan/ninf, so the folded finiteness check stays; no reassoc: after inlining it
# folds sincos's two-term pi/2 into one (errors ~1e-12 at |q| ~ 1e5)
_fjit = numba.njit(cache={cache}, error_model="numpy", nogil=True, fastmath={fast})
_pjit = numba.njit(cache={cache}, error_model="numpy", nogil=True, parallel=True)
CHUNK = {chunk}
MAX = {max_abs!r}
'''

# sin and cos of one argument from one range reduction (fdlibm, Sun Microsystems 1993:
# e_rem_pio2.c medium case, k_sin.c and k_cos.c as in FreeBSD msun), within 1 ulp of libm; about
# a third of the cost of libm's separate sin and cos here. |x| > 1e5: libm (the two-term pi/2
# is exact to ~1e-26 per multiple, so the reduction holds to 1 ulp up to |k| ~ 2^20).
_SINCOS = """
@_jit
def sincos(x):
    if not abs(x) <= 1e5:
        return sin(x), cos(x)
    k = round(x * 6.36619772367581382433e-01)
    r = (x - k * 1.57079632673412561417e00) - k * 6.07710050650619224932e-11
    z = r * r
    s = r + z * r * (-1.66666666666666324348e-01 + z * (8.33333333332248946124e-03 + z * (
        -1.98412698298579493134e-04 + z * (2.75573137070700676789e-06 + z * (
            -2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)))))
    hz = 0.5 * z
    w = 1.0 - hz
    c = w + (((1.0 - w) - hz) + z * z * (4.16666666666666019037e-02 + z * (
        -1.38888888888741095749e-03 + z * (2.48015872894767294178e-05 + z * (
            -2.75573143513906633035e-07 + z * (2.08757232129817482790e-09
                                               + z * -1.13596475577881948265e-11))))))
    i = int(k) & 3
    if i == 0:
        return s, c
    if i == 1:
        return c, -s
    if i == 2:
        return -s, -c
    return -c, s
"""


def sincos_source(decorator: str = "_jit") -> str:
    """The source of ``sincos(x) -> (sin x, cos x)`` (fdlibm, above) under ``@{decorator}``, a
    jit the generated module defines. Compile it without reassoc (see _HEAD)."""
    return _SINCOS.replace("@_jit", f"@{decorator}", 1)


#: fast-math flags of the generated row loops (numba's fastmath= set)
FASTMATH = frozenset({"contract", "nsz", "arcp"})
#: |x| above this fails the row loops' input check (backhoe.batching.MAX_MAGNITUDE)
MAX_ABS = 1e12


def _function(structure_, kind: str) -> list[str]:
    """``{kind}_rows`` (rows lo..hi; returns how many rows hold a value that is not finite or
    beyond MAX_ABS), ``{kind}_serial`` and ``{kind}_parallel`` (that count over all rows)."""
    pattern = structure_[0]
    n = len(pattern)
    lines, outs = _body(structure_, kind)
    used = " ".join(lines + outs)
    consts = [
        f"p{i}_{k} = P[{i}, {k}]"
        for i in range(n)
        for k in range(18)
        if pattern[i][k] is None and f"p{i}_{k}" in used
    ]
    base, _, frame = kind.partition("_load")
    args = {"inverse": "q, qd, x", "forward": "q, qd, x", "gravity": "q", "mass": "q",
            "coriolis": "q, qd"}[base] + (", F" if frame else "")  # fmt: skip
    names = [f"q{j}" for j in range(n)]
    loads = [f"q{j} = q[r, {j}]" for j in range(n)]
    if base in ("inverse", "forward"):
        loads += [f"v{j} = qd[r, {j}]" for j in range(n)] + [f"a{j} = x[r, {j}]" for j in range(n)]
        names += [f"v{j}" for j in range(n)] + [f"a{j}" for j in range(n)]
    if kind == "coriolis":
        loads += [f"v{j} = qd[r, {j}]" for j in range(n)]
        names += [f"v{j}" for j in range(n)]
    if frame:  # F (1 or N, 3) [N], checked by the caller
        loads += [f"f{k} = F[r if F.shape[0] > 1 else 0, {k}]" for k in range(3)]
    check = " and ".join(f"abs({x}) <= MAX" for x in names)
    grav = [f"mg{k} = -g[{k}]" for k in range(3) if f"mg{k}" in used]
    src = [
        "@_fjit",
        f"def {kind}_rows(P, {args}, g, out, lo, hi):",
        *(f"    {c}" for c in consts + grav),
        "    bad = 0",
        "    for r in range(lo, hi):",
        *(f"        {x}" for x in loads),
        f"        if not ({check}):",
        "            bad += 1",
        *(f"        {x}" for x in lines + outs),
        "    return bad",
        "",
        "",
        "@_jit",
        f"def {kind}_serial(P, {args}, g, out):",
        f"    return {kind}_rows(P, {args}, g, out, 0, q.shape[0])",
        "",
        "",
        "@_pjit",
        f"def {kind}_parallel(P, {args}, g, out):",
        "    N = q.shape[0]",
        "    bad = 0",
        "    for c in prange((N + CHUNK - 1) // CHUNK):",
        "        lo = c * CHUNK",
        f"        bad += {kind}_rows(P, {args}, g, out, lo, min(lo + CHUNK, N))",
        "    return bad",
        "",
        "",
    ]
    return src


KINDS = ("inverse", "gravity", "mass", "forward", "coriolis")


def module_source(structure_, cache: bool, chunk: int) -> str:
    """The module with ``{kind}_serial`` and ``{kind}_parallel(P, arrays.., g, out)`` for each
    kind of KINDS, for a :func:`structure` (each returns the number of rows whose inputs fail
    the finite/magnitude check), and ``inverse_load{s}`` / ``forward_load{s}`` with a tip force
    F (1 or N, 3) [N] in frame {s} as a last argument (s = 0..n-1); `cache` sets numba's
    cache=."""
    fast = "{" + ", ".join(repr(f) for f in sorted(FASTMATH)) + "}"
    head = _HEAD.format(cache=cache, chunk=chunk, fast=fast, max_abs=MAX_ABS)
    out = [head, _SINCOS, ""]
    n = len(structure_[0])
    loaded = [f"{k}_load{s}" for k in ("inverse", "forward") for s in range(n)]
    for kind in (*KINDS, *loaded):
        out += _function(structure_, kind)
    return "\n".join(out)
