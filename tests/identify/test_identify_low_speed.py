"""Equations left out at low friction speed (identify.api.fit_rows, fit_base(rows=...)).

A Stribeck excess (friction above the Coulomb level that fades over a few mm/s or mrad/s, as
the hydraulic circuit's cylinders have) is not in the regressor. Leaving out the equations of a
joint while its friction's speed is low removes that model error from the fit: checked on exact
torques of a perturbed machine whose joint friction has a Stribeck excess.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import sum_of_sines

import backhoe
from backhoe.errors import InputError
from backhoe.identify.api import fit_rows, identify_samples
from backhoe.identify.base import base_parameters
from backhoe.identify.fit import fit_base
from backhoe.identify.parameters import standard_parameters
from backhoe.model.friction import COULOMB_EPS

pytestmark = pytest.mark.filterwarnings("ignore::backhoe.identify.fit.IdentificationWarning")

FV = np.array([250.0, 120.0, 60.0])  # N m s/rad
FC = np.array([180.0, 90.0, 40.0])  # N m
FS = np.array([150.0, 80.0, 30.0])  # N m: the Stribeck excess at rest
VS = 0.02  # rad/s: its decay speed


def _motion(m, N=3000, T=60.0):
    t = np.linspace(0.0, T, N)
    lo, hi = m.q_limits[:, 0], m.q_limits[:, 1]
    mid, amp = 0.5 * (lo + hi), 0.25 * (hi - lo)
    a = [[amp[j] / 3] * 3 for j in range(3)]
    w = [[w * (1 + 0.11 * j) for w in (0.21, 0.47, 0.83)] for j in range(3)]
    ph = [[1.3 * j + 2.1 * k for k in range(3)] for j in range(3)]
    return (t, *sum_of_sines(t, mid, a, w, ph))


@pytest.fixture(scope="module")
def case():
    prior = backhoe.load_machine("mini-backhoe")
    truth = prior.replace(mass=prior.mass * [1.2, 0.8, 1.1], friction_viscous=FV,
                          friction_coulomb=FC)  # fmt: skip
    t, q, qd, qdd = _motion(prior)
    tau = backhoe.inverse_dynamics(truth, q, qd, qdd) + FV * qd + FC * np.tanh(qd / COULOMB_EPS)
    tau += FS * np.exp(-((qd / VS) ** 2)) * np.tanh(qd / COULOMB_EPS)  # not in the regressor
    b = base_parameters(prior, friction="joint")
    return prior, (t, q, qd, qdd, tau), b, b.matrix @ standard_parameters(truth, friction="joint")


def _worst(r, true):
    return float(np.max(np.abs(r.wls.beta - true) / np.abs(true)))


def test_leaving_out_low_speeds_removes_the_stribeck_bias(case):
    prior, (t, q, qd, qdd, tau), b, true = case
    every = identify_samples(prior, q, qd, qdd, tau, t=t, friction="joint")
    fast = identify_samples(prior, q, qd, qdd, tau, t=t, friction="joint", min_speed=5 * VS)
    # all equations: the excess reads as more Coulomb and less viscous friction
    assert _worst(every, true) > 0.5  # 0.96 measured, the boom's viscous friction
    # above 5 decay speeds the excess is exp(-25) of itself: the fit is exact again
    assert _worst(fast, true) < 1e-6
    used = fast.settings["equations_used"]
    assert used == int(np.sum(np.abs(qd) >= 5 * VS)) and used < q.size


def test_rows_fit_equals_a_fit_of_the_kept_equations_alone(case):
    prior, (t, q, qd, qdd, tau), b, _ = case
    rng = np.random.default_rng(0)
    Y = backhoe.regressor(prior, q, qd, qdd, friction="joint")[..., b.columns]
    noisy = tau + rng.normal(size=tau.shape) * [30.0, 10.0, 3.0]
    rows = rng.random(tau.shape) > 0.3
    ols, _ = fit_base(Y, noisy, names=b.names, expressions=b.expressions,
                      prior=np.zeros(len(b.names)), rows=rows)  # fmt: skip
    x, *_ = np.linalg.lstsq(Y[rows], noisy[rows], rcond=None)  # the kept (sample, joint) rows
    np.testing.assert_allclose(ols.beta, x, rtol=1e-9, atol=1e-9 * np.abs(x).max())
    res = np.where(rows, noisy - Y @ x, np.nan)
    np.testing.assert_allclose(ols.residual_rms, np.sqrt(np.nanmean(res**2, axis=0)), rtol=1e-9)


def test_cylinder_friction_rows_follow_the_rod_speeds_and_keep_a_swing():
    m = backhoe.load_machine("mini-backhoe-swing")
    t, q3, qd3, _ = _motion(backhoe.load_machine("mini-backhoe"), N=200)
    q = np.column_stack([np.zeros(len(t)), q3])
    qd = np.column_stack([np.zeros(len(t)), qd3])
    rows = fit_rows(m, q, qd, "cylinder", 0.01)
    np.testing.assert_array_equal(rows[:, 1:], np.abs(backhoe.cylinder_rates(m, q, qd)) >= 0.01)
    assert rows[:, 0].all()
    assert fit_rows(m, q, qd, "cylinder", None).all()


@pytest.mark.parametrize("friction, speed, words", [
    ("joint", -1.0, "`min_speed` must be a finite number >= 0"),
    ("joint", float("nan"), "`min_speed` must be a finite number >= 0"),
    (None, 0.1, "give `friction`"),
])  # fmt: skip
def test_bad_min_speed_is_one_line(case, friction, speed, words):
    prior, (t, q, qd, qdd, tau), _, _ = case
    with pytest.raises(InputError, match=words):
        fit_rows(prior, q, qd, friction, speed)
