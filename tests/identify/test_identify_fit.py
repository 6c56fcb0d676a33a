"""The base-parameter fits (identify/fit.py) and the consistent SDP (identify/consistent.py).

Torques come from backhoe.inverse_dynamics (recursive Newton-Euler), the regressor and base
parameters from backhoe.identify (the symbolic model): two algorithms, so an exact fit is also
a check that the two agree.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import sum_of_sines

import backhoe
from backhoe.identify import consistent as cs
from backhoe.identify.base import base_parameters
from backhoe.identify.fit import IdentificationWarning, fit_base
from backhoe.identify.parameters import LINK_PARAMETERS as PARS
from backhoe.identify.parameters import parameter_names, standard_parameters
from backhoe.identify.regressor import regressor


def _pi_of(m):
    return standard_parameters(m)


def _names(m):
    return parameter_names(m)


def _Y(m, q, qd, qdd):
    return regressor(m, q, qd, qdd)


def _tau(m, q, qd, qdd):
    return backhoe.inverse_dynamics(m, q, qd, qdd)


def _trajectory(m, N=800, T=20.0, hold=None, seed=0):
    """A hand-made multi-sine within the joint limits: q (N, n), qd, qdd exactly."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, T, N)
    lo, hi = m.q_limits[:, 0], m.q_limits[:, 1]
    mid, amp = 0.5 * (lo + hi), 0.3 * (hi - lo)
    a, ph = np.zeros((m.n, 3)), np.zeros((m.n, 3))
    for j in range(m.n):  # the draws in the order amplitude, phase per sine
        for k in range(3):
            a[j, k], ph[j, k] = amp[j] / 3 * rng.uniform(0.5, 1.0), rng.uniform(0, 2 * np.pi)
    w = [[w * (1 + 0.13 * j) for w in (0.31, 0.73, 1.17)] for j in range(m.n)]
    return sum_of_sines(t, mid, a, w, ph, hold)


@pytest.fixture(scope="module")
def setup():
    m = backhoe.load_machine("mini-backhoe")
    q, qd, qdd = _trajectory(m)
    Y = _Y(m, q, qd, qdd)
    bp = base_parameters(m)
    return m, (q, qd, qdd), Y, bp.columns, bp.matrix


def _perturbed(m, seed=1):
    rng = np.random.default_rng(seed)
    mass = m.mass * (1 + rng.uniform(-0.3, 0.3, m.n))
    com = m.com + rng.uniform(-0.05, 0.05, m.com.shape) * [1, 1, 0]
    inertia = m.inertia * (1 + rng.uniform(-0.3, 0.3, m.n))[:, None, None]
    return m.replace(mass=mass, com=com, inertia=inertia)


def test_exact_data_recover_base_parameters_to_1e8(setup):
    # noise-free torques of a perturbed machine: the fit must return K pi_true (issue 16 sec. 3)
    m, traj, Y, idx, K = setup
    true = _perturbed(m)
    tau = _tau(true, *traj)
    names = tuple(f"b{k}" for k in range(len(idx)))
    ols, wls = fit_base(Y[:, :, idx], tau, names=names, expressions=names, prior=K @ _pi_of(m))
    beta_true = K @ _pi_of(true)
    for fit in (ols, wls):
        assert fit.rank == len(idx)
        np.testing.assert_allclose(
            fit.beta, beta_true, rtol=1e-8, atol=1e-8 * np.abs(beta_true).max()
        )


def test_noise_std_covers_error_and_weights_follow_joint_noise(setup):
    # white torque noise of known std per joint: the weights recover it (Gautier 1997) and the
    # errors are within 3 sigma of the reported covariance
    m, traj, Y, idx, K = setup
    true = _perturbed(m, seed=2)
    noise = np.array([200.0, 50.0, 10.0])  # N m per joint
    rng = np.random.default_rng(3)
    tau = _tau(true, *traj) + rng.normal(size=(len(traj[0]), 3)) * noise
    names = tuple(f"b{k}" for k in range(len(idx)))
    ols, wls = fit_base(Y[:, :, idx], tau, names=names, expressions=names, prior=K @ _pi_of(m))
    np.testing.assert_allclose(ols.joint_sigma, noise, rtol=0.1)
    err = wls.beta - K @ _pi_of(true)
    assert np.all(np.abs(err) < 3 * wls.std)
    # its covariance is the Gauss-Markov one of the true noise, (Y^T Sigma^-1 Y)^-1, and no
    # larger than the ordinary fit's true (sandwich) covariance
    A = (Y[:, :, idx] / noise[None, :, None]).reshape(-1, len(idx))
    gm = np.sqrt(np.diag(np.linalg.inv(A.T @ A)))
    np.testing.assert_allclose(wls.std, gm, rtol=0.1)
    B = Y[:, :, idx].reshape(-1, len(idx))
    Binv = np.linalg.pinv(B)
    sandwich = Binv @ (np.tile(noise**2, len(traj[0]))[:, None] * Binv.T)
    assert np.all(gm <= np.sqrt(np.diag(sandwich)) * (1 + 1e-9))


def test_held_joint_warns_naming_combinations_and_holds_prior(setup):
    m, _, _, idx, K = setup
    traj = _trajectory(m, hold=0)  # the boom: its own inertia and one gravity moment never act
    Yh = _Y(m, *traj)
    true = _perturbed(m)
    tau = _tau(true, *traj)
    names = tuple(f"b{k}" for k in range(len(idx)))
    expr = tuple(f"expr{k}" for k in range(len(idx)))
    prior = K @ _pi_of(m)
    with pytest.warns(IdentificationWarning) as rec:
        _, wls = fit_base(Yh[:, :, idx], tau, names=names, expressions=expr, prior=prior)
    assert wls.rank < len(idx)
    missing = wls.unidentifiable
    assert missing and all(e in str(rec[0].message) for e in missing)
    held = ~wls.fitted
    np.testing.assert_array_equal(wls.beta[held], prior[held])
    # the fitted ones still reproduce the torques exactly (the held ones do not matter here)
    np.testing.assert_allclose(wls.predict(Yh[:, :, idx]), tau, atol=1e-6 * np.abs(tau).max())


def test_consistent_fit_is_physical_and_matches_base(setup):
    m, traj, Y, idx, K = setup
    true = _perturbed(m, seed=4)
    rng = np.random.default_rng(5)
    noise = np.array([100.0, 30.0, 5.0])
    tau = _tau(true, *traj) + rng.normal(size=(len(traj[0]), 3)) * noise
    names = _names(m)
    prior = _pi_of(m)
    bn = tuple(f"b{k}" for k in range(len(idx)))
    _, wls = fit_base(Y[:, :, idx], tau, names=bn, expressions=bn, prior=K @ prior)
    s = cs.parameter_scales(m, names, Y, tau)
    fit = cs.consistent_fit(Y, tau, names=names, prior=prior, sigma=wls.joint_sigma, scales=s)
    assert fit.solved
    assert cs.physical_violations(names, fit.pi) == []
    # beta = K pi of the consistent parameters agrees with the base fit within 3 sigma
    assert np.all(np.abs(K @ fit.pi - wls.beta) < 3 * wls.std + 1e-9)


def test_physical_violations_names_the_link():
    m = backhoe.load_machine("mini-backhoe")
    names, pi = _names(m), _pi_of(m)
    assert cs.physical_violations(names, pi) == []
    bad = pi.copy()
    bad[10 + 9] = 0.1 * bad[10 + 9]  # arm Izz about the origin below m |c|^2
    out = cs.physical_violations(names, bad)
    assert len(out) == 1 and out[0].startswith("arm:")
    bad = pi.copy()
    bad[20] = -1.0
    assert "bucket: mass" in cs.physical_violations(names, bad)[0]


def test_pseudo_inertia_psd_iff_com_inertia_valid():
    # Wensing et al. 2017, Thm 1: J >= 0 <=> realisable; check on the preset and a point mass
    m = backhoe.load_machine("mini-backhoe")
    pi = _pi_of(m).reshape(m.n, 10)
    for row in pi:
        J = cs.pseudo_inertia(dict(zip(PARS, row, strict=True)))
        assert np.linalg.eigvalsh(J).min() > 0
    point = dict(zip(PARS, [2.0, 2.0, 0, 0, 0, 0, 0, 2.0, 0, 2.0], strict=True))  # 2 kg at x=1
    ev = np.linalg.eigvalsh(cs.pseudo_inertia(point))
    assert abs(ev[:3]).min() < 1e-12 and ev.min() > -1e-12


def test_standard_from_base_reproduces_beta(setup):
    m, _, _, idx, K = setup
    prior = _pi_of(m)
    beta = K @ _pi_of(_perturbed(m))
    s = np.abs(prior) + 1.0
    for names in (None, _names(m)):
        pi = cs.standard_from_base(K, beta, prior, s, names)
        np.testing.assert_allclose(K @ pi, beta, rtol=1e-9, atol=1e-9 * np.abs(beta).max())
    # in second moments, a planar link keeps its extent out of the plane: Szz = (Ixx + Iyy - Izz) / 2
    v, v0 = pi.reshape(m.n, 10), prior.reshape(m.n, 10)
    szz = lambda a: 0.5 * (a[:, 4] + a[:, 7] - a[:, 9])  # noqa: E731
    np.testing.assert_allclose(szz(v), szz(v0), rtol=1e-9)
    assert np.all(np.abs(v[:, 9] - v0[:, 9]) > 1e-3)  # while Izz moved
