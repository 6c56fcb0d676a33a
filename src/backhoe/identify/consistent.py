"""Physically consistent standard parameters: a semidefinite program (Wensing, Kim, Slotine 2017).

A link's standard parameters (m, h = m c, I_o about the frame origin) come from a realisable
mass density exactly when its 4x4 pseudo-inertia is positive semidefinite,

    J = [[0.5 tr(I_o) 1 - I_o, h], [h^T, m]] >= 0

(Wensing, Kim and Slotine, "Linear matrix inequalities for physically consistent inertial
parameter identification", IEEE RA-L 2017, Theorem 1); J > 0 implies a positive mass, an inertia
about the centre of mass that is positive definite and the triangle inequalities. Friction
coefficients are kept >= 0.

The program, in the scaled deviation x = (pi - pi0) / s from the machine file's values pi0:

    minimise  || W (Y pi - tau) ||^2  +  weight * || x ||^2
    subject to J_i(pi) - margin * J_i(pi0) >= 0 for every link, friction >= 0

W divides the rows of joint j by its residual standard deviation (the weighted fit's weights,
floored at SIGMA_FLOOR of the joint's RMS torque so that noise-free data keep the program
well conditioned), so the data term is a sum of squared noise-normalised residuals; the regulariser is a Gaussian
prior on each parameter with standard deviation s_k / sqrt(weight) (:func:`parameter_scales`).
With thousands of rows it moves the identified combinations by far less than their standard
deviation and holds the unidentifiable ones at the machine file's values.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from backhoe.errors import BackhoeError, InputError

__all__ = [
    "ConsistentFit",
    "consistent_fit",
    "parameter_scales",
    "physical_violations",
    "pseudo_inertia",
    "standard_from_base",
    "second_moment_map",
    "REGULARISATION",
    "MARGIN",
]

INERTIAL = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Ixz", "Iyy", "Iyz", "Izz")
FRICTION = ("fv", "fc")
REGULARISATION = 1.0  # weight of the prior term: prior std = s_k (one scale) per parameter
MARGIN = 1e-3  # J_i - MARGIN J_i(prior) >= 0: strictly inside the cone, relative to the prior
SIGMA_FLOOR = 1e-4  # share of a joint's RMS torque: the finest residual the data term resolves
_MIN_LENGTH = 0.1  # m: a link's length scale is at least this (short links, offsets)


@dataclass(frozen=True, eq=False)
class ConsistentFit:
    """The physically consistent standard parameters.

    Attributes
    ----------
    pi : ndarray, (p,)
        Standard parameters in ``names`` order (SI).
    names : tuple of str, (p,)
    status : str
        The solver's status ("optimal" when solved).
    solver : str
    residual_rms : ndarray, (n,)
        Per-joint RMS of ``tau - Y pi`` [N m].
    objective : float
        Data term plus regulariser at the optimum (dimensionless).
    regularisation, margin : float
        The weight and the margin the program used.
    """

    pi: np.ndarray
    names: tuple[str, ...]
    status: str
    solver: str
    residual_rms: np.ndarray
    objective: float
    regularisation: float
    margin: float

    @property
    def solved(self) -> bool:
        return self.status == "optimal"


def links_of(names) -> dict[str, dict[str, int]]:
    """{link: {inertial parameter: index}} for the names "link.param" of the inertial ones."""
    out: dict[str, dict[str, int]] = {}
    for k, name in enumerate(names):
        link, _, par = name.rpartition(".")
        if par in INERTIAL:
            out.setdefault(link, {})[par] = k
    for link, idx in out.items():
        if set(idx) != set(INERTIAL):
            raise InputError(f"names: link '{link}' lacks {sorted(set(INERTIAL) - set(idx))}")
    return out


def friction_indices(names) -> np.ndarray:
    return np.array([k for k, n in enumerate(names) if n.rpartition(".")[2] in FRICTION], dtype=int)


def pseudo_inertia(v: dict) -> np.ndarray:
    """J (4, 4) of one link from {"m", "mx", ..., "Izz"} (I entries about the frame origin)."""
    Io = np.array(
        [
            [v["Ixx"], v["Ixy"], v["Ixz"]],
            [v["Ixy"], v["Iyy"], v["Iyz"]],
            [v["Ixz"], v["Iyz"], v["Izz"]],
        ]
    )
    h = np.array([v["mx"], v["my"], v["mz"]])
    J = np.zeros((4, 4))
    J[:3, :3] = 0.5 * np.trace(Io) * np.eye(3) - Io
    J[:3, 3] = J[3, :3] = h
    J[3, 3] = v["m"]
    return J


def physical_violations(names, pi, *, rtol: float = 1e-9) -> list[str]:
    """What is not physical in standard parameters, one sentence each (empty: all links valid).

    Per link: mass > 0; the inertia about the centre of mass symmetric with positive principal
    moments satisfying the triangle inequalities (I1 + I2 >= I3); friction coefficients >= 0.
    """
    pi = np.asarray(pi, dtype=float)
    out = []
    for link, idx in links_of(names).items():
        v = {k: float(pi[i]) for k, i in idx.items()}
        if not v["m"] > 0:
            out.append(f"{link}: mass {v['m']:.6g} kg is not positive")
            continue
        ev = com_principal_moments(v)
        tol = rtol * max(1e-12, float(np.max(np.abs(ev))))
        if ev[0] <= tol:
            out.append(
                f"{link}: principal moments about the COM {np.round(ev, 9).tolist()} kg m^2 are not all positive"
            )
        elif ev[0] + ev[1] < ev[2] - tol:
            out.append(
                f"{link}: principal moments {np.round(ev, 9).tolist()} kg m^2 violate I1 + I2 >= I3"
            )
    for k in friction_indices(names):
        if pi[k] < 0:
            out.append(f"{names[k]} = {pi[k]:.6g} is negative")
    return out


def com_principal_moments(v: dict) -> np.ndarray:
    """Sorted principal moments (3,) [kg m^2] about the COM of one link's standard parameters."""
    Io = pseudo_inertia(v)
    Sigma_o = Io[:3, :3]
    h, m = Io[:3, 3], Io[3, 3]
    Sigma_c = Sigma_o - np.outer(h, h) / m  # second moment about the COM
    Ic = np.trace(Sigma_c) * np.eye(3) - Sigma_c
    return np.linalg.eigvalsh(0.5 * (Ic + Ic.T))


def parameter_scales(machine, names, Y, tau) -> np.ndarray:
    """Scale s_k (p,) of each standard parameter: the prior's standard deviation at weight 1.

    Inertial, per link i with prior mass m_i and length L_i = max(|(a_i, d_i)|, |c_i|, 0.1 m):
    m_i for the mass, m_i L_i for first moments, m_i L_i^2 for inertias. Friction: the
    coefficient that alone would produce the joint's RMS measured torque,
    max_j rms(tau_j) / rms(Y[:, j, k]) (1 in the parameter's unit for a column the data never
    excite).
    """
    Y, tau = np.asarray(Y, dtype=float), np.asarray(tau, dtype=float)
    s = np.ones(len(names))
    link_index = {name: i for i, name in enumerate(machine.link_names)}
    for link, idx in links_of(names).items():
        i = link_index[link]
        m = float(machine.mass[i])
        L = max(
            float(np.hypot(machine.a[i], machine.d[i])),
            float(np.linalg.norm(machine.com[i])),
            _MIN_LENGTH,
        )
        for par, k in idx.items():
            s[k] = m if par == "m" else m * L if par.startswith("m") else m * L * L
    tau_rms = np.sqrt(np.mean(tau**2, axis=0))
    for k in friction_indices(names):
        col = np.sqrt(np.mean(Y[:, :, k] ** 2, axis=0))
        ratio = np.where(col > 0, tau_rms / np.where(col > 0, col, 1.0), 0.0)
        s[k] = float(ratio.max()) if ratio.max() > 0 else 1.0
    return s


def second_moment_map(names) -> np.ndarray:
    """T (p, p) with pi = T sigma: sigma holds each link's second moments of mass about its
    frame's origin, Sigma_o = 0.5 tr(I_o) 1 - I_o (entries Sxx, Sxy, Sxz, Syy, Syz, Szz in the
    places of Ixx, ..., Izz), in place of the inertia entries; every other entry is itself."""
    T = np.eye(len(names))
    row = {"Ixx": "Ixx", "Ixy": "Ixy", "Ixz": "Ixz", "Iyy": "Iyy", "Iyz": "Iyz", "Izz": "Izz"}
    # I_o = tr(Sigma) 1 - Sigma: Ixx = Syy + Szz, Iyy = Sxx + Szz, Izz = Sxx + Syy, Ixy = -Sxy
    sums = {"Ixx": ("Iyy", "Izz"), "Iyy": ("Ixx", "Izz"), "Izz": ("Ixx", "Iyy")}
    for idx in links_of(names).values():
        for k in row:
            T[idx[k], idx[k]] = 0.0
        for k, (a, b) in sums.items():
            T[idx[k], idx[a]] = T[idx[k], idx[b]] = 1.0
        for k in ("Ixy", "Ixz", "Iyz"):
            T[idx[k], idx[k]] = -1.0
    return T


def standard_from_base(matrix, beta, prior, scales, names=None) -> np.ndarray:
    """Standard parameters (p,) that reproduce beta: the prior moved by the smallest change in
    scaled units, ``pi = pi0 + S (K S)^+ (beta - K pi0)`` with K = ``matrix`` (b, p), S = diag(s).

    With `names`, the change is smallest in the links' second moments of mass (sigma of
    :func:`second_moment_map`) instead of their inertia entries: a larger identified Izz of a
    planar link then spreads over its in-plane second moments (Sxx, Syy) and leaves its extent
    out of the plane (Szz) as the machine file has it, where the inertia entries' minimum would
    raise Izz alone and soon break the triangle inequality Ixx + Iyy >= Izz (= Szz >= 0)."""
    K, beta, prior, s = (np.asarray(x, dtype=float) for x in (matrix, beta, prior, scales))
    T = np.eye(len(prior)) if names is None else second_moment_map(names)
    KT = K @ T
    sigma0 = np.linalg.solve(T, prior)
    return T @ (sigma0 + s * (np.linalg.pinv(KT * s) @ (beta - K @ prior)))


def consistent_fit(
    Y,
    tau,
    *,
    names,
    prior,
    sigma,
    scales,
    regularisation: float = REGULARISATION,
    margin: float = MARGIN,
) -> ConsistentFit:
    """The physically consistent standard parameters by SDP (module docstring; cvxpy, CLARABEL).

    Parameters
    ----------
    Y : array_like, (N, n, p)
        Standard-parameter regressor (with friction columns if fitted).
    tau : array_like, (N, n)
        Measured joint torques [N m].
    names : sequence of str, (p,)
        "link.param" names (:func:`backhoe.identify.parameters.parameter_names`).
    prior : array_like, (p,)
        The machine file's standard parameters (physical).
    sigma : array_like, (n,)
        Per-joint residual standard deviation [N m] (the weighted fit's ``joint_sigma``).
    scales : array_like, (p,)
        :func:`parameter_scales`.
    regularisation, margin : float
        Weight of the prior term, relative margin inside the pseudo-inertia cone.

    Returns
    -------
    ConsistentFit
    """
    cp = _cvxpy()
    Y, tau = np.asarray(Y, dtype=float), np.asarray(tau, dtype=float)
    prior, sigma, s = (np.asarray(x, dtype=float) for x in (prior, sigma, scales))
    N, n, p = Y.shape
    if not (regularisation > 0 and np.isfinite(regularisation)):
        raise InputError(f"regularisation: expected a positive number; got {regularisation!r}")
    if not (0 <= margin < 1):
        raise InputError(f"margin: expected 0 <= margin < 1; got {margin!r}")
    # noise-free data leave sigma ~ 0 and the program as ill-conditioned as 1 / sigma^2: the
    # data term counts residuals no finer than SIGMA_FLOOR of each joint's RMS torque
    sigma = np.maximum(sigma, SIGMA_FLOOR * np.sqrt(np.mean(tau**2, axis=0)))
    A = (Y * (1.0 / sigma)[None, :, None]).reshape(N * n, p) * s  # scaled columns
    r0 = ((tau - Y @ prior) / sigma).reshape(N * n)
    Q, R = np.linalg.qr(A)
    z = Q.T @ r0
    const = float(r0 @ r0 - z @ z)  # the part of the data no parameter can explain
    x = cp.Variable(p)
    pi = prior + cp.multiply(s, x)
    cons = []
    for _link, idx in links_of(names).items():
        J0 = pseudo_inertia({k: prior[i] for k, i in idx.items()})
        cons.append(_pseudo_inertia_expr(pi, idx) - margin * J0 >> 0)
    fr = friction_indices(names)
    if len(fr):
        cons.append(pi[fr] >= 0)
    objective = cp.sum_squares(R @ x - z) + regularisation * cp.sum_squares(x)
    problem = cp.Problem(cp.Minimize(objective), cons)
    try:
        problem.solve(solver="CLARABEL")
    except cp.error.SolverError as err:
        raise BackhoeError(f"the consistent fit's SDP failed in CLARABEL: {err}") from None
    if x.value is None:
        raise BackhoeError(f"the consistent fit's SDP ended with status '{problem.status}'")
    pi_hat = prior + s * np.asarray(x.value)
    res = tau - Y @ pi_hat
    return ConsistentFit(
        pi=pi_hat,
        names=tuple(names),
        status=str(problem.status),
        solver="CLARABEL",
        residual_rms=np.sqrt(np.mean(res**2, axis=0)),
        objective=float(problem.value) + const,
        regularisation=float(regularisation),
        margin=float(margin),
    )


def _pseudo_inertia_expr(pi, idx):
    # J is linear in the parameters: the sum of each one times J of its unit vector
    basis = {k: pseudo_inertia({j: float(j == k) for j in INERTIAL}) for k in INERTIAL}
    return sum(pi[i] * basis[k] for k, i in idx.items())


def _cvxpy():
    try:
        import cvxpy
    except ImportError:
        raise BackhoeError(
            "the physically consistent fit needs cvxpy: install the extra 'identify' "
            "(pip install 'backhoe[identify]')"
        ) from None
    return cvxpy
