"""The inertial regressor Y(q, qd, qdd), tau = Y pi, from the symbolic Lagrange-Euler model.

pi holds ten standard parameters per link, in its DH frame {i} (Atkeson, An and Hollerbach
1986): mass m [kg], first moment m c [kg m], the inertia tensor's entries about the frame origin
(Ixx, Ixy = I_o[0, 1], Ixz, Iyy, Iyz, Izz) [kg m^2]; column 10 i + k of Y is parameter k of link
i (:data:`PARAMETER_KEYS`). The derivation (:mod:`backhoe.dynamics.symbolic_regressor`) depends
only on the structure (n, the DH twists, which a and d are zero); its code is generated once,
common subexpressions eliminated, and cached on disk (:mod:`backhoe.dynamics.cache`, keyed by
the structure, this file, the generator and the SymPy version): a numpy module, and with numba
a compiled one (``cache=True``) looping over the states. Both run the same expressions.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from backhoe.batching import HAS_NUMBA, PerMachine
from backhoe.dynamics import cache

__all__ = ["PARAMETER_KEYS", "structure", "inertial_regressor", "inertial_parameters"]

#: the ten standard parameters of a link, the order of Y's columns within the link
PARAMETER_KEYS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Ixz", "Iyy", "Iyz", "Izz")

_HERE = Path(__file__).parent
_DEPENDS = (
    cache.file_hash(__file__, _HERE / "symbolic_regressor.py", _HERE / "symbolic.py"),
    cache.versions("backhoe", "sympy", "numba"),
)


def structure(machine) -> tuple:
    """What the generated code depends on: n, the twists [rad], (a == 0, d == 0) per link."""
    zero = tuple(
        (bool(a == 0.0), bool(d == 0.0)) for a, d in zip(machine.a, machine.d, strict=True)
    )
    return (machine.n, tuple(float(x) for x in machine.alpha), zero)


@functools.lru_cache(maxsize=8)
def _code(struct: tuple) -> dict:
    """The generated code's body (derived, Horner form, CSE: 3-30 s per structure)."""
    cache.notice(f"deriving the inertial regressor of this {struct[0]}-DOF structure "
                 "(first run; cached afterwards)")  # fmt: skip
    from backhoe.dynamics import symbolic_regressor  # SymPy: only on a cache miss

    return symbolic_regressor.regressor_code(symbolic_regressor.derive_regressor(struct))


def _source(struct: tuple, jit: bool, _on_disk: bool) -> str:
    from backhoe.dynamics import symbolic_regressor

    return symbolic_regressor.regressor_source(_code(struct), jit and _on_disk)


@functools.lru_cache(maxsize=16)
def _module(struct: tuple, jit: bool):
    kind = "jit" if jit else "numpy"
    name = f"regressor_{kind}_{cache.key('regressor', kind, struct, *_DEPENDS)}"
    names = ("fill", "batch") if jit else ("fill",)
    mod, _ = cache.load_module("regressor", name, functools.partial(_source, struct, jit), names)
    if jit and not hasattr(mod, "batch"):  # the cache folder is not writable: numpy in memory
        return None
    return mod


def _geometry(machine, struct) -> tuple[np.ndarray, np.ndarray]:
    zero = struct[2]
    a = np.array([x for x, z in zip(machine.a, zero, strict=True) if not z[0]], dtype=float)
    d = np.array([x for x, z in zip(machine.d, zero, strict=True) if not z[1]], dtype=float)
    return a, d


@dataclass(frozen=True)
class _Setup:
    """What a machine's calls read: its structure and the generated code's numbers."""

    struct: tuple
    offset: np.ndarray  # (n,) theta_offset [rad]
    g: np.ndarray  # (3,) gravity [m/s^2]
    a: np.ndarray  # nonzero a [m]
    d: np.ndarray  # nonzero d [m]


def _make_setup(machine) -> _Setup:
    struct = structure(machine)
    a, d = _geometry(machine, struct)
    g = np.array(machine.gravity, dtype=float)
    return _Setup(struct, np.array(machine.theta_offset, dtype=float), g, a, d)


_setup = PerMachine(_make_setup)


def inertial_regressor(machine, q, qd, qdd, *, fast: bool = False) -> np.ndarray:
    """Y of validated batches q, qd, qdd (N, n) [rad, rad/s, rad/s^2], shape (N, n, 10 n).

    Y @ inertial_parameters(machine) is the inverse dynamics (physical conventions, the
    machine's gravity). `fast` runs the numba module (numba must be installed)."""
    st = _setup(machine)
    struct, g, a, d = st.struct, st.g, st.a, st.d
    n, N = machine.n, q.shape[0]
    theta = q + st.offset
    mod = _module(struct, True) if fast and HAS_NUMBA else None
    if mod is not None:
        out = np.zeros((N, n, 10 * n))
        c = np.ascontiguousarray
        mod.batch(c(theta), c(qd, dtype=float), c(qdd, dtype=float), g, a, d, out)
        return out
    fill = _module(struct, False).fill
    if N == 1:  # on Python floats: about 10x faster than on one-element arrays
        Y = np.zeros((n, 10 * n))
        th = theta[0].tolist()
        cols = [math.cos(x) for x in th] + [math.sin(x) for x in th]
        fill(Y, *cols, *qd[0].tolist(), *qdd[0].tolist(), *g.tolist(), *a.tolist(), *d.tolist())
        return Y[None]
    Y = np.zeros((n, 10 * n, N))
    cols = [np.cos(theta[:, i]) for i in range(n)] + [np.sin(theta[:, i]) for i in range(n)]
    cols += [qd[:, i] for i in range(n)] + [qdd[:, i] for i in range(n)]
    fill(Y, *cols, *g.tolist(), *a.tolist(), *d.tolist())
    return np.moveaxis(Y, -1, 0)


def inertial_parameters(machine) -> np.ndarray:
    """The machine's standard inertial parameters, shape (10 n,), in Y's column order: per link
    m [kg], m c [kg m], then I_o's xx, xy, xz, yy, yz, zz [kg m^2] about the frame origin."""
    Io = machine.inertia_about_origin()
    rows = []
    for i in range(machine.n):
        h = machine.mass[i] * np.asarray(machine.com[i], dtype=float)
        Ii = Io[i]
        rows.append(
            [machine.mass[i], *h, Ii[0, 0], Ii[0, 1], Ii[0, 2], Ii[1, 1], Ii[1, 2], Ii[2, 2]]
        )
    return np.array(rows, dtype=float).reshape(-1)
