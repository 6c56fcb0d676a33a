"""Filtering and differentiation of logs: the zero-phase low-pass on both sides of tau = Y pi,
five-point derivatives, the default cut-off and the edges dropped."""

from __future__ import annotations

import math

import numpy as np
import pytest

import backhoe
from backhoe.errors import InputError
from backhoe.identify import log as L
from backhoe.identify import signals as G
from backhoe.identify import synthetic as S
from backhoe.identify.base import base_parameters
from backhoe.identify.log import MachineLog
from backhoe.identify.parameters import standard_parameters

FS = 100.0  # Hz


def _log(t, q, tau=None, force=None):
    q = q.reshape(t.size, -1)
    tau = np.zeros_like(q) if tau is None else tau.reshape(t.size, -1)
    names = ("boom", "arm", "bucket")[: q.shape[1]]
    return MachineLog(t, q, tau, "torques", None, force, None, names, "test")


def _sine(f0, duration=40.0, phase=0.3):
    t = np.arange(0, duration, 1 / FS)
    w = 2 * math.pi * f0
    return t, w, np.sin(w * t + phase), w * np.cos(w * t + phase), -(w**2) * np.sin(w * t + phase)


def test_sinusoid_noise_free_within_the_stated_error():
    """A 0.5 Hz sine at 100 Hz, cut-off 2.5 Hz (f_c = 5 f_0): interior gain error about 5^-8 = 2.6e-6
    (Butterworth, order 4 each way; exactly the bilinear transform's), the kept edges within 1e-4 (module docstring); in units of
    each signal's amplitude."""
    t, w, q, qd, qdd = _sine(0.5)
    F = G.filter_log(_log(t, q), cutoff=2.5, decimate=1)
    assert F.edge == math.ceil(3 * FS / 2.5) == 120
    keep = slice(F.edge, t.size - F.edge)
    np.testing.assert_array_equal(F.t, t[keep])
    # the digital Butterworth (bilinear transform, cut-off prewarped): |H|^2 at f_0
    gain = 1 / (1 + (math.tan(math.pi * 0.5 / FS) / math.tan(math.pi * 2.5 / FS)) ** 8)
    mid = slice(t.size // 2 - 200, t.size // 2 + 200)
    assert np.max(np.abs(G.lowpass(q, FS, 2.5)[mid] - gain * q[mid])) < 1e-9
    assert np.max(np.abs(F.q[:, 0] - q[keep])) < 1e-4
    assert np.max(np.abs(F.qd[:, 0] - qd[keep])) / w < 1e-4
    assert np.max(np.abs(F.qdd[:, 0] - qdd[keep])) / w**2 < 1e-4


def test_sinusoid_with_encoder_noise():
    """1e-4 rad white noise: after the 2.5 Hz filter the qdd noise is about
    sigma (2 pi)^2 sqrt(f_c^5 / (5 fs / 2)) = 2.5e-3 rad/s^2 (the noise power times w^4 over
    the pass band); the error stays within 6 times that, far below the 9.9 rad/s^2 amplitude."""
    t, w, q, qd, qdd = _sine(0.5)
    rng = np.random.default_rng(11)
    F = G.filter_log(_log(t, q + rng.normal(0, 1e-4, t.size)), cutoff=2.5, decimate=1)
    keep = slice(F.edge, t.size - F.edge)
    sigma = 1e-4 * (2 * math.pi) ** 2 * math.sqrt(2.5**5 / (5 * FS / 2))
    err = F.qdd[:, 0] - qdd[keep]
    assert np.std(err) < 2 * sigma and np.max(np.abs(err)) < 6 * sigma


def test_five_point_stencils_are_exact_on_quartics():
    """The stencils' truncation error starts at the fifth (qd) and sixth (qdd) derivative, so a
    quartic is differentiated exactly (to rounding)."""
    h = 0.01
    t = np.arange(0, 1, h)
    p = np.polynomial.Polynomial([0.3, -1.0, 2.0, 0.5, -0.7])
    qd, qdd = G.derivatives(p(t), h)
    assert np.all(np.isnan(qd[:2])) and np.all(np.isnan(qdd[-2:]))
    np.testing.assert_allclose(qd[2:-2], p.deriv(1)(t[2:-2]), atol=1e-10)
    np.testing.assert_allclose(qdd[2:-2], p.deriv(2)(t[2:-2]), atol=1e-8)


def _spring_log():
    """A 1-joint mass-spring-damper-Coulomb 'machine' on a two-tone motion: tau = Y pi with
    Y = [qdd, qd, q, tanh(qd / eps)] exactly (analytic derivatives)."""
    t = np.arange(0, 40, 1 / FS)
    w1, w2 = 2 * math.pi * 0.3, 2 * math.pi * 0.7
    q = np.sin(w1 * t) + 0.3 * np.cos(w2 * t)
    qd = w1 * np.cos(w1 * t) - 0.3 * w2 * np.sin(w2 * t)
    qdd = -(w1**2) * np.sin(w1 * t) - 0.3 * w2**2 * np.cos(w2 * t)
    pi = np.array([40.0, 15.0, 900.0, 120.0])  # kg m^2, N m s/rad, N m/rad, N m

    def Y(q, qd, qdd):
        return np.stack([qdd, qd, q, np.tanh(qd / 1e-3)], axis=-1)

    tau = Y(q, qd, qdd) @ pi
    return _log(t, q, tau=tau[:, 0] if tau.ndim == 2 else tau), Y, pi


def test_parallel_filtering_keeps_tau_equal_y_pi():
    """Y of the filtered motion, filtered like tau, still satisfies tau = Y pi (to the filter's
    and the stencils' small errors: 4.6e-7 of the torque measured, 1e-5 asserted); Y not
    filtered leaves the Coulomb switch's error, 1000 times larger (why parallel filtering)."""
    log, Y, pi = _spring_log()
    F = G.filter_log(log, cutoff=3.0, regressor=Y, decimate=1)
    assert F.edge == 2 * math.ceil(3 * FS / 3.0)
    scale = np.max(np.abs(F.tau))
    parallel = np.max(np.abs(F.Y @ pi - F.tau))
    assert parallel < 1e-5 * scale
    unfiltered = np.max(np.abs(Y(F.q, F.qd, F.qdd) @ pi - F.tau))
    assert unfiltered > 1000 * parallel
    beta, *_ = np.linalg.lstsq(F.Y.reshape(-1, 4), F.tau.reshape(-1), rcond=None)
    np.testing.assert_allclose(beta, pi, rtol=1e-5)


def test_same_filter_on_every_torque_side_array():
    """tau, the forces and Y go through the same filter: a linear map survives it exactly."""
    log, Y, pi = _spring_log()
    force = np.column_stack([log.tau[:, 0], -2 * log.tau[:, 0], log.q[:, 0]])
    F = G.filter_log(MachineLog(log.t, log.q, log.tau, "forces", None, force, None, ("boom",), ""),
                     cutoff=3.0, regressor=Y, decimate=1)  # fmt: skip
    np.testing.assert_allclose(F.force[:, 0], F.tau[:, 0], rtol=1e-13)
    np.testing.assert_allclose(F.force[:, 1], -2 * F.tau[:, 0], rtol=1e-13)
    assert F.Y.shape == (F.t.size, 1, 4) and F.tau.shape == (F.t.size, 1)


def test_default_cutoff_from_the_bandwidth():
    """Two sines at 0.4 and 0.8 Hz: the bandwidth is 0.8 Hz within the spectrum's resolution
    1 / T = 0.025 Hz (and the Hann window's main lobe, 2 bins), the cut-off 5 times it."""
    t = np.arange(0, 40, 1 / FS)
    q = np.column_stack([np.sin(2 * math.pi * 0.4 * t), 0.5 * np.sin(2 * math.pi * 0.8 * t + 1)])
    F = G.filter_log(_log(t, q))
    assert F.bandwidth == pytest.approx(0.8, abs=0.05)
    assert F.cutoff == pytest.approx(5 * F.bandwidth)
    # a log that barely samples its motion: the cut-off is capped below Nyquist
    fast = np.sin(2 * math.pi * 20 * t)
    fc, fb = G.default_cutoff(fast[:, None], FS)
    assert fc == G.NYQUIST_SHARE * FS / 2 and fb == pytest.approx(20, abs=0.1)


def test_decimation():
    """Every k-th kept sample; by default the largest k that keeps f_c below the new Nyquist
    frequency: floor(100 Hz / (2 x 1 Hz)) = 50."""
    t, _, q, _, _ = _sine(0.2, duration=30)
    F1 = G.filter_log(_log(t, q), cutoff=1.0, decimate=1)
    F4 = G.filter_log(_log(t, q), cutoff=1.0, decimate=4)
    np.testing.assert_array_equal(F4.q, F1.q[::4])
    auto = G.filter_log(_log(t, q), cutoff=1.0)
    assert auto.decimate == 50
    np.testing.assert_array_equal(auto.t, F1.t[::50])
    with pytest.raises(InputError) as err:
        G.filter_log(_log(t, q), cutoff=20.0, decimate=4)
    assert "alias" in str(err.value)


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"cutoff": 0.0}, "`cutoff` = 0.0 Hz; expected 0 < cutoff < fs / 2"),
        ({"cutoff": 60.0}, "`cutoff` = 60.0 Hz"),
        ({"cutoff": float("nan")}, "`cutoff`"),
        ({"cutoff": 1.0, "order": 0}, "`order` must be an integer from 1 to 8"),
        ({"cutoff": 1.0, "decimate": 0}, "`decimate` must be an integer >= 1"),
        ({"cutoff": 0.05}, "samples; the filter drops"),
    ],
)
def test_bad_settings(kwargs, words):
    t, _, q, _, _ = _sine(0.5, duration=10)
    with pytest.raises(InputError) as err:
        G.filter_log(_log(t, q), **kwargs)
    msg = str(err.value)
    assert words in msg and "\n" not in msg


def test_still_angles_have_no_bandwidth():
    t = np.arange(0, 5, 1 / FS)
    with pytest.raises(InputError) as err:
        G.filter_log(_log(t, np.full(t.size, 0.3)))
    assert "do not move" in str(err.value)


def _fourier_motion(machine, seed=1, duration=40.0):
    """Three harmonics of 0.1 Hz per joint about the middle of its range, 35 % of the range."""
    rng = np.random.default_rng(seed)
    lim = backhoe.joint_limits(machine)
    mid, half = lim.mean(1), 0.35 * (lim[:, 1] - lim[:, 0])
    t = np.arange(0, duration, 1 / FS)
    q, qd, qdd = (np.zeros((t.size, machine.n)) for _ in range(3))
    for j in range(machine.n):
        for k in (1, 2, 3):
            a, ph, w = (
                half[j] / 3 * rng.uniform(0.5, 1),
                rng.uniform(0, 2 * math.pi),
                0.2 * math.pi * k,
            )
            q[:, j] += a * np.sin(w * t + ph)
            qd[:, j] += a * w * np.cos(w * t + ph)
            qdd[:, j] -= a * w**2 * np.sin(w * t + ph)
    return t, q + mid, qd, qdd


def test_log_to_fit_inputs_with_the_real_regressor(mini, tmp_path):
    """The whole input side on the perturbed mini-backhoe with cylinder friction, noise-free:
    synthetic log -> read -> filter in parallel -> OLS on the base parameters leaves a residual
    below 0.01 N m (measured 5e-4; the torques are ~1 kN m) and recovers the base parameters to
    1e-3 of the largest (measured 5e-6); with Y not filtered the residual is > 1 N m (measured
    24 N m)."""
    real = S.perturbed_machine(mini, seed=3)
    truth = S.synthetic_log(tmp_path / "log.csv", real, _fourier_motion(mini),
                            friction=S.machine_friction(real, "cylinder"))  # fmt: skip
    B = base_parameters(mini, friction="cylinder")

    def Y(q, qd, qdd):
        return backhoe.regressor(mini, q, qd, qdd, friction="cylinder")[..., B.columns]

    F = G.filter_log(L.read_log(truth.path, mini), regressor=Y, decimate=1)
    A, b = F.Y.reshape(-1, B.columns.size), F.tau.reshape(-1)
    beta, *_ = np.linalg.lstsq(A, b, rcond=None)
    assert np.sqrt(np.mean((A @ beta - b) ** 2)) < 0.01
    want = B.matrix @ standard_parameters(real, friction="cylinder")
    assert np.max(np.abs(beta - want)) < 1e-3 * np.max(np.abs(want))
    A0 = Y(F.q, F.qd, F.qdd).reshape(A.shape)
    beta0, *_ = np.linalg.lstsq(A0, b, rcond=None)
    assert np.sqrt(np.mean((A0 @ beta0 - b) ** 2)) > 1.0
