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
from pathlib import Path

import numpy as np

from backhoe.dynamics import cache

_SYMBOLIC = Path(__file__).with_name("symbolic.py")

__all__ = [
    "symbolic_model", "compiled_model", "latex_terms", "function_source",
    "parameter_values",
]  # fmt: skip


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


# what a cached derivation depends on besides the structure
_DEPENDS = (cache.file_hash(__file__, _SYMBOLIC), cache.versions("backhoe", "sympy"))


def _entry(what: str, *parts) -> str:
    """The cache entry's name (without extension) for `what` made from `parts`."""
    return f"{what}_{cache.key(what, *parts, *_DEPENDS)}"


@functools.lru_cache(maxsize=16)
def _derive(structure: tuple):
    """The derivation, from the disk cache when there (a corrupt entry is derived again and
    rewritten)."""
    name = _entry("derivation", structure) + ".pickle"
    blob = cache.read("lagrange", name)
    if blob is not None:
        try:
            sm = pickle.loads(blob)
        except Exception:  # noqa: BLE001 - any unreadable entry is a miss
            sm = None
        if type(sm).__name__ == "SymbolicModel":
            return sm
    cache.notice(f"deriving the Lagrange-Euler model of this {structure[0]}-DOF structure "
                 "(first run; cached afterwards)")  # fmt: skip
    from backhoe.dynamics import symbolic  # SymPy: only on a cache miss

    sm = symbolic.derive(structure)
    cache.write("lagrange", name, pickle.dumps(sm, protocol=pickle.HIGHEST_PROTOCOL))
    return sm


def symbolic_model(machine):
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
    from backhoe.dynamics import symbolic  # SymPy: LaTeX is printed by it

    return symbolic.latex_of(_derive(structure))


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


def function_source(signature: str, exprs, head=()) -> str:
    """See :func:`backhoe.dynamics.symbolic.function_source` (imported on first use: SymPy)."""
    from backhoe.dynamics import symbolic

    return symbolic.function_source(signature, exprs, head)


def _numeric_source(structure: tuple, values: tuple, _on_disk: bool) -> str:
    """A module of mass, coriolis, gravity, tau for the machine's numbers (a cache miss)."""
    from backhoe.dynamics import symbolic

    return symbolic.numeric_source(_derive(structure), structure[0], values)


def _vectorized(f, size, shape):
    """f of (N,) column arrays returning `size` values as an array of `shape` + (N,)."""

    def call(*cols):
        N = cols[0].shape[0] if cols and hasattr(cols[0], "shape") else 1
        out = np.empty((size, N))
        for k, v in enumerate(f(*cols)):
            out[k] = v
        return out.reshape(shape + (N,))

    return call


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
