"""Least-squares fits of the base parameters: ordinary, then weighted (Gautier 1997).

The model is ``tau = Y_b(q, qd, qdd) beta`` with the base regressor stacked over samples and
joints. The weighted fit follows Gautier ("Dynamic identification of robots with power model",
ICRA 1997): an ordinary fit first, each joint's residual variance from it, then every row of
joint j divided by that joint's residual standard deviation, so that joints with different
torque scales and sensor noise count alike. The covariance of the estimate is
``s^2 ((W Y)^T (W Y))^-1``, s^2 the weighted residual variance (1 when the weights are right).

Columns that the data do not excite (numerical rank of the column-equilibrated stacked regressor
below b at :data:`RANK_TOL`) are not fitted: they are held at their prior values (the machine
file's base parameters), named in an :class:`IdentificationWarning`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from backhoe.errors import InputError

__all__ = ["BaseFit", "IdentificationWarning", "RANK_TOL", "fit_base", "numerical_rank"]

# Relative tolerance on the pivots of the column-equilibrated stacked regressor (each column
# scaled to unit norm, so the units of the parameters do not matter): a pivot below RANK_TOL
# times the largest one is a combination the data cannot separate from the others.
RANK_TOL = 1e-6
# A column whose norm is below ZERO_COLUMN times the largest one is rounding, not a signal.
ZERO_COLUMN = 1e-10


class IdentificationWarning(UserWarning):
    """The data leave some base parameters unidentified (named in the message)."""


@dataclass(frozen=True, eq=False)
class BaseFit:
    """A least-squares estimate of the base parameters.

    Attributes
    ----------
    names, expressions : tuple of str, (b,)
        The base parameters and their expressions in the standard parameters.
    beta : ndarray, (b,)
        The estimate (SI units of each combination); prior values where not ``fitted``.
    std : ndarray, (b,)
        Standard deviations of the estimate (0 where not fitted).
    covariance : ndarray, (b, b)
        Covariance of the estimate (zero rows and columns where not fitted).
    fitted : ndarray of bool, (b,)
        Whether each base parameter was fitted (False: held at its prior value).
    weighted : bool
        Whether this is the weighted fit (rows of joint j divided by ``joint_sigma[j]``).
    joint_sigma : ndarray, (n,)
        Per-joint residual standard deviation of the ordinary fit [N m], the weights' inverse.
    residual_rms : ndarray, (n,)
        Per-joint RMS of ``tau - Y_b beta`` of this fit [N m].
    condition : float
        Condition number (2-norm) of the (weighted) stacked regressor's fitted columns.
    condition_scaled : float
        The same after scaling each column to unit norm (independent of parameter units).
    rank : int
        Numerical rank of the stacked base regressor at ``tolerance``.
    tolerance : float
        The relative pivot tolerance that decided the rank.
    samples : int
        Number of samples N (rows: N times n joints).
    """

    names: tuple[str, ...]
    expressions: tuple[str, ...]
    beta: np.ndarray
    std: np.ndarray
    covariance: np.ndarray
    fitted: np.ndarray
    weighted: bool
    joint_sigma: np.ndarray
    residual_rms: np.ndarray
    condition: float
    condition_scaled: float
    rank: int
    tolerance: float
    samples: int

    @property
    def relative_std(self) -> np.ndarray:
        """std / |beta|, (b,); inf where beta is 0 and fitted, 0 where not fitted."""
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.where(self.fitted, self.std / np.abs(self.beta), 0.0)
        return np.where(np.isnan(rel), np.inf, rel)

    @property
    def unidentifiable(self) -> tuple[str, ...]:
        """The expressions of the base parameters the data did not identify."""
        return tuple(e for e, f in zip(self.expressions, self.fitted, strict=True) if not f)

    def predict(self, Yb) -> np.ndarray:
        """Torques ``Y_b beta``, (N, n) [N m], for a base regressor (N, n, b)."""
        return np.asarray(Yb, dtype=float) @ self.beta


def numerical_rank(A: np.ndarray, tol: float = RANK_TOL) -> tuple[int, np.ndarray]:
    """Rank of A (rows, b) at a relative pivot tolerance, and the columns that carry it.

    Columns below ZERO_COLUMN of the largest norm count as zero; the others are scaled to unit
    norm, then a column-pivoted Gram-Schmidt on the b x b triangular
    factor picks, greedily, the column with the largest part orthogonal to those already picked
    (Businger and Golub 1965). Returns (rank, kept) with ``kept`` (rank,) sorted column indices.
    """
    norms = np.linalg.norm(A, axis=0)
    live = norms > ZERO_COLUMN * norms.max()
    if not live.any():
        return 0, np.zeros(0, dtype=int)
    R = np.linalg.qr(A[:, live] / norms[live], mode="r")
    idx = np.flatnonzero(live)
    residual = R.copy()
    picked: list[int] = []  # positions among the live columns
    first = None
    for _ in range(R.shape[1]):
        lengths = np.linalg.norm(residual, axis=0)
        lengths[picked] = -1.0
        j = int(np.argmax(lengths))
        first = lengths[j] if first is None else first
        if lengths[j] <= tol * first:
            break
        picked.append(j)
        u = residual[:, j] / lengths[j]
        residual = residual - np.outer(u, u @ residual)
    kept = idx[picked]
    return len(kept), np.array(sorted(kept), dtype=int)


def fit_base(
    Yb,
    tau,
    *,
    names,
    expressions,
    prior,
    weighted: bool = True,
    tol: float = RANK_TOL,
    warn: bool = True,
    rows=None,
) -> tuple[BaseFit, BaseFit]:
    """Ordinary and weighted least squares of the base parameters.

    Parameters
    ----------
    Yb : array_like, (N, n, b)
        Base regressor at the samples [SI: N m per unit of each base parameter].
    tau : array_like, (N, n)
        Measured joint torques [N m].
    names, expressions : sequence of str, (b,)
        Base parameter names and expressions (:class:`backhoe.identify.base.BaseParameters`).
    prior : array_like, (b,)
        The machine file's base parameters, used for the columns the data do not excite.
    weighted : bool
        Also compute the weighted fit (else the second result is the ordinary one).
    tol : float
        Relative pivot tolerance of the rank decision (:data:`RANK_TOL`).
    warn : bool
        Issue an :class:`IdentificationWarning` naming unexcited combinations.
    rows : array_like of bool, (N, n), or None
        The equations (sample, joint) the fits use; None: all. Residuals and sigmas are those
        of the rows used.

    Returns
    -------
    (BaseFit, BaseFit)
        The ordinary and the weighted fit.
    """
    Yb, tau, prior = _checked(Yb, tau, prior, names, expressions)
    N, n, b = Yb.shape
    rows = np.ones((N, n), dtype=bool) if rows is None else np.asarray(rows, dtype=bool)
    if rows.shape != (N, n):
        raise InputError(f"rows: expected shape ({N}, {n}) like tau; got {rows.shape}")
    Yb, tau = Yb * rows[..., None], np.where(rows, tau, 0.0)  # a left-out row: 0 = 0
    rank, kept = numerical_rank(Yb.reshape(N * n, b), tol)
    fitted = np.zeros(b, dtype=bool)
    fitted[kept] = True
    if rank == 0:
        raise InputError("the log excites no base parameter: every regressor column is zero")
    if rows.sum() <= rank:
        raise InputError(
            f"the log has {int(rows.sum())} equations (of {N} samples x {n} joints) for {rank} "
            "base parameters; expected more equations than parameters"
        )
    if warn and rank < b:
        held = ", ".join(e for e, f in zip(expressions, fitted, strict=True) if not f)
        warnings.warn(
            f"the log excites only {rank} of {b} base parameter combinations (pivot tolerance "
            f"{tol:g}); held at the machine file's values, not fitted: {held}",
            IdentificationWarning,
            stacklevel=2,
        )
    common = dict(names=tuple(names), expressions=tuple(expressions), tol=tol, rank=rank)
    ones = np.ones(n)
    ols = _solve(Yb, tau, prior, fitted, ones, rows, weighted=False, **common)
    if not weighted:
        return ols, ols
    sigma = ols.joint_sigma
    if np.any(sigma <= 0):
        sigma = np.where(sigma > 0, sigma, max(float(sigma.max()), 1e-300))
    wls = _solve(Yb, tau, prior, fitted, sigma, rows, weighted=True, **common)
    return ols, wls


def _solve(Yb, tau, prior, fitted, sigma, rows, *, weighted, names, expressions, tol, rank):
    N, n, b = Yb.shape
    w = 1.0 / sigma
    use = rows.reshape(N * n)
    rhs = tau - Yb[:, :, ~fitted] @ prior[~fitted]
    A = (Yb[:, :, fitted] * w[None, :, None]).reshape(N * n, rank)[use]
    y = (rhs * w).reshape(N * n)[use]
    x, *_ = np.linalg.lstsq(A, y, rcond=None)
    beta = prior.copy()
    beta[fitted] = x
    res = np.where(rows, tau - Yb @ beta, 0.0)  # (N, n), the rows used
    count = rows.sum(axis=0)  # (n,) equations per joint
    rms = np.sqrt(np.sum(res**2, axis=0) / np.maximum(count, 1))
    dof = int(use.sum()) - rank
    # per-joint residual variance with the joint's share of the parameters (Gautier 1997)
    joint_sigma = np.sqrt(np.sum(res**2, axis=0) / np.maximum(count - rank / n, 1.0))
    s2 = float(np.sum((res * w) ** 2) / dof)
    _, sv, _ = np.linalg.svd(A, full_matrices=False)
    norms = np.linalg.norm(A, axis=0)
    sv_scaled = np.linalg.svd(A / norms, compute_uv=False)
    cov = np.zeros((b, b))
    inv = np.linalg.inv(A.T @ A)
    cov[np.ix_(fitted, fitted)] = s2 * inv
    std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    return BaseFit(
        names=names,
        expressions=expressions,
        beta=beta,
        std=std,
        covariance=cov,
        fitted=fitted,
        weighted=weighted,
        joint_sigma=joint_sigma if not weighted else sigma,
        residual_rms=rms,
        condition=float(sv[0] / sv[-1]),
        condition_scaled=float(sv_scaled[0] / sv_scaled[-1]),
        rank=rank,
        tolerance=tol,
        samples=N,
    )


def _checked(Yb, tau, prior, names, expressions):
    Yb = np.asarray(Yb, dtype=float)
    tau = np.asarray(tau, dtype=float)
    prior = np.asarray(prior, dtype=float)
    if Yb.ndim != 3:
        raise InputError(f"Yb: expected shape (N, n, b); got {Yb.shape}")
    N, n, b = Yb.shape
    if tau.shape != (N, n):
        raise InputError(f"tau: expected shape ({N}, {n}) to match Yb; got {tau.shape}")
    if prior.shape != (b,):
        raise InputError(f"prior: expected shape ({b},) to match Yb; got {prior.shape}")
    if len(names) != b or len(expressions) != b:
        raise InputError(
            f"names, expressions: expected {b} each; got {len(names)}, {len(expressions)}"
        )
    for label, arr in (("Yb", Yb), ("tau", tau), ("prior", prior)):
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{label}: expected finite values; got NaN or inf")
    return Yb, tau, prior
