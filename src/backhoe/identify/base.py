"""The base parameters: the combinations of the standard parameters that the data can identify.

Gautier's numerical method (M. Gautier, "Numerical calculation of the base inertial parameters
of robots", J. Robotic Systems 8(4), 1991): stack the regressor at random states W (N n, p),
drop its zero columns (parameters that never act), scale the others to unit norm, and take the
QR decomposition with column pivoting (scipy.linalg.qr) for the rank r: |R_kk| > RANK_TOLERANCE
|R_00|. The r independent columns are then chosen in a fixed order of preference (links from
the base out; within a link Izz, Iyz, Iyy, Ixz, Ixy, Ixx, mz, my, mx, m; friction first), by a
QR without pivoting on that order, so that (as Khalil and Dombre's regrouping rules do) a link's
mass is lumped into the first moments and inertias of the links before it rather than the other
way round. With W = [W_1 W_2] (independent, dependent) and W_2 = W_1 K, K = R_1^-1 R_2::

    tau = W pi = W_1 beta,   beta = pi_1 + K pi_2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from backhoe.errors import InputError
from backhoe.identify.parameters import parameter_names
from backhoe.identify.regressor import regressor

__all__ = ["BaseParameters", "base_parameters", "RANK_TOLERANCE", "ZERO_COEFFICIENT", "STATES"]

#: a scaled column counts as independent when |R_kk| > RANK_TOLERANCE |R_00|
RANK_TOLERANCE = 1e-9
#: coefficients of K below this (in SI units) are dropped as rounding noise
ZERO_COEFFICIENT = 1e-10
#: random states stacked (each gives n rows)
STATES = 100

_PREFERENCE = ("Izz", "Iyz", "Iyy", "Ixz", "Ixy", "Ixx", "mz", "my", "mx", "m")


@dataclass(frozen=True)
class BaseParameters:
    """The base parameters of a machine's regressor.

    Attributes
    ----------
    names : tuple of str, (b,)
        One per base parameter, the name of its leading (independent) standard parameter.
    expressions : tuple of str, (b,)
        Each a linear combination of standard parameter names, coefficients to 6 significant
        digits in SI units.
    matrix : ndarray, shape (b, p)
        beta = matrix @ pi.
    columns : ndarray of int, shape (b,)
        Y_b = Y[..., columns]; Y @ pi == Y_b @ beta.
    unidentifiable : tuple of str
        Standard parameters that no base parameter contains.
    """

    names: tuple[str, ...]
    expressions: tuple[str, ...]
    matrix: np.ndarray
    columns: np.ndarray
    unidentifiable: tuple[str, ...]


def random_states(machine, count: int, seed: int) -> tuple[np.ndarray, ...]:
    """(q, qd, qdd), each (count, n): q uniform within the joint limits [rad], qd and qdd
    standard normal [rad/s, rad/s^2]."""
    rng = np.random.default_rng(seed)
    lo, hi = machine.q_limits[:, 0], machine.q_limits[:, 1]
    q = rng.uniform(lo, hi, size=(count, machine.n))
    return q, rng.standard_normal(q.shape), rng.standard_normal(q.shape)


def _preference(names: tuple[str, ...]) -> list[int]:
    def rank(k: int):
        owner, what = names[k].rsplit(".", 1)
        order = _PREFERENCE.index(what) if what in _PREFERENCE else -1  # friction first
        return (k // 10 if order >= 0 else -1, order, k)

    return sorted(range(len(names)), key=rank)


def _independent(W: np.ndarray, order: list[int], rank: int) -> list[int]:
    """The first `rank` columns of W, in `order`, that are independent of those before them."""
    R = scipy.linalg.qr(W[:, order], mode="r")[0]
    d = np.abs(np.diag(R))
    keep = [order[k] for k in range(len(order)) if d[k] > RANK_TOLERANCE * d.max()]
    return keep if len(keep) == rank else []


def _term(c: float, name: str) -> str:
    text = f"{c:.6g}"
    if text in ("1", "-1"):
        return name if text == "1" else f"-{name}"
    return f"{text}*{name}"


def _expression(row: np.ndarray, names: tuple[str, ...], lead: int) -> str:
    terms = [_term(1.0, names[lead])]
    for k in np.flatnonzero(row):
        if k != lead:
            terms.append(_term(float(row[k]), names[k]))
    return " + ".join(terms).replace("+ -", "- ")


def base_parameters(
    machine, *, friction=None, states: int = STATES, seed: int = 0
) -> BaseParameters:
    """The base parameters of `machine`'s regressor (module docstring), from `states` random
    states within the joint limits (seeded: `seed`)."""
    names = parameter_names(machine, friction=friction)
    need = -(-len(names) // machine.n)  # rows >= columns
    if isinstance(states, bool) or not isinstance(states, int) or states < need:
        raise InputError(f"`states` must be an integer >= {need} (n states >= p); got {states!r}")
    q, qd, qdd = random_states(machine, states, seed)
    W = regressor(machine, q, qd, qdd, friction=friction).reshape(-1, len(names))
    norms = np.linalg.norm(W, axis=0)
    acting = np.flatnonzero(norms > ZERO_COEFFICIENT * norms.max())
    Ws = W[:, acting] / norms[acting]
    _, R, _ = scipy.linalg.qr(Ws, mode="economic", pivoting=True)
    d = np.abs(np.diag(R))
    rank = int(np.sum(d > RANK_TOLERANCE * d[0]))
    pos = {int(k): i for i, k in enumerate(acting)}
    local = _independent(Ws, [pos[k] for k in _preference(names) if k in pos], rank)
    if not local:  # the preferred order does not reach the rank: the pivoted choice
        local = sorted(scipy.linalg.qr(Ws, mode="r", pivoting=True)[1][:rank].tolist())
    dep = [k for k in range(len(acting)) if k not in local]
    R = scipy.linalg.qr(Ws[:, local + dep], mode="r")[0]
    K = scipy.linalg.solve_triangular(R[:rank, :rank], R[:rank, rank:])  # W_2 = W_1 K, scaled
    K = K / norms[acting[local]][:, None] * norms[acting[dep]][None, :]
    K[np.abs(K) < ZERO_COEFFICIENT] = 0.0
    lead = acting[local]
    matrix = np.zeros((rank, len(names)))
    matrix[np.arange(rank), lead] = 1.0
    matrix[:, acting[dep]] = K
    order = np.argsort(lead)
    matrix, lead = matrix[order], lead[order]
    used = np.any(matrix != 0.0, axis=0)
    return BaseParameters(
        names=tuple(names[k] for k in lead),
        expressions=tuple(_expression(row, names, k) for row, k in zip(matrix, lead, strict=True)),
        matrix=matrix,
        columns=lead.astype(int),
        unidentifiable=tuple(nm for nm, u in zip(names, used, strict=True) if not u),
    )
