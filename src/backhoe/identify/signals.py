"""Zero-phase low-pass filtering and differentiation of a log, both sides of tau = Y pi alike.

The angles and the torques go through the SAME filter (a Butterworth low-pass of order
:data:`ORDER` run forward and backward, :func:`scipy.signal.sosfiltfilt`: zero phase, gain
1 / (1 + (f / f_c)^(2 order))), so that noise is removed from both sides of the model equally
and the filter's small gain error at the motion's frequencies cancels in the fit (Gautier's
parallel filtering: M. Gautier, "Dynamic identification of robots with power model", ICRA 1997).

Parallel filtering: the regressor Y(q, qd, qdd) is not linear in the angles (the Coulomb
columns tanh(v / eps) switch within milliseconds at a reversal, the inertia terms are products),
so Y of the filtered angles is not the filtered Y, and fitting it against filtered torques
leaves a bias. ``filter_log(..., regressor=...)`` therefore passes Y (of the filtered angles
and their derivatives) through the same low-pass as tau, so both sides of tau = Y pi see the
same filter. Measured on a smooth 60 s Fourier motion (3 harmonics of 0.1 Hz) of the perturbed
mini-backhoe with cylinder friction, noise-free, default f_c = 1.58 Hz, every sample kept, OLS
on the base parameters: per-joint residual RMS 38, 18, 5 N m with tau only filtered (base
parameters off by 24 % median) against 0.0011, 0.0002, 0.0001 N m in parallel (3e-6 median
relative error).

Cut-off rule (the default): f_c = :data:`CUTOFF_FACTOR` x f_b, where the excitation bandwidth
f_b is the lowest frequency below which :data:`BANDWIDTH_SHARE` of the angles' power lies
(summed over the joints, after removing the line between the first and last samples and a Hann
window, so that the ends of a non-periodic log add no spurious high-frequency power), capped at
:data:`NYQUIST_SHARE` of the Nyquist frequency. At f_b the filter's gain error is
(1 / 5)^8 = 2.6e-6 (order 4).

Derivatives: five-point central differences of the filtered angles, qd = (-q[i+2] + 8 q[i+1]
- 8 q[i-1] + q[i-2]) / (12 h), qdd = (-q[i+2] + 16 q[i+1] - 30 q[i] + 16 q[i-1] - q[i-2]) /
(12 h^2), truncation error (w h)^4 / 30 and (w h)^4 / 90 relative at angular frequency w.

Edges: the filter pads each end with an odd extension :data:`EDGE_PERIODS` cut-off periods
long, and the first and last ``ceil(EDGE_PERIODS fs / f_c)`` samples (at least 2, for the
stencil) are dropped: there the filter's start-up transient remains. On a sinusoid at f_c / 5
the kept qdd is within 1e-4 of its amplitude (tests/identify/test_identify_signals.py).
With a regressor (parallel filtering) twice as many are dropped: Y's inputs carry the angle
filter's transient, which Y's own filter spreads as far again (measured: tau - Y pi on a
spring-damper-Coulomb joint is within 2e-4 of the torque at 3 periods, 5e-7 at 6).
Decimation keeps every k-th kept sample and needs f_c <= fs / (2 k); the default is the largest
such k (Gautier's parallel decimation: filtered to f_c, the residuals of the fit are correlated
over ~fs / (2 f_c) samples, and least squares that takes them as independent understates the
parameters' standard deviations by about the square root of that). Measured on the perturbed
mini-backhoe (60 s Fourier motion, 1e-4 rad and 1 bar noise, f_c = 1.58 Hz, OLS on the base
parameters): largest |error| / sigma 9-13 with every sample kept, 2.2-3.3 with k = 15,
1.7-2.3 with k = 31 (the default there), i.e. within 3 sigma.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from backhoe.errors import InputError, short_repr

__all__ = [
    "Filtered",
    "filter_log",
    "lowpass",
    "excitation_bandwidth",
    "default_cutoff",
    "derivatives",
    "ORDER",
    "CUTOFF_FACTOR",
    "BANDWIDTH_SHARE",
    "NYQUIST_SHARE",
    "EDGE_PERIODS",
]

ORDER = 4  # Butterworth order of each pass (forward and backward: 8 in gain)
CUTOFF_FACTOR = 5.0  # f_c / f_b: the gain error at f_b is 5^-8 for order 4
BANDWIDTH_SHARE = 0.9999  # share of the angles' power below f_b
NYQUIST_SHARE = 0.8  # the default cut-off's cap, as a share of fs / 2
EDGE_PERIODS = 3.0  # padding and samples dropped at each end, in cut-off periods
_SLACK = 1e-9  # relative: fs from a logged clock (t[-1] - t[0]) / (N - 1) is off by rounding


@dataclass(frozen=True)
class Filtered:
    """A log filtered, differentiated and trimmed: M samples kept of N.

    t : (M,) [s]; q, qd, qdd : (M, n) [rad, rad/s, rad/s^2]; tau : (M, n) [N m], filtered as q;
    force : (M, 3) [N] or None, filtered as q; Y : (M, n, p) or None, the regressor of the
    filtered angles filtered once more like tau (with ``regressor=``); cutoff [Hz]; bandwidth [Hz] (the estimate, NaN
    when the cut-off was given); fs [Hz] of the log; order; edge: samples dropped at each end;
    decimate: every k-th kept sample; joint_names.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    force: np.ndarray | None
    Y: np.ndarray | None
    cutoff: float
    bandwidth: float
    fs: float
    order: int
    edge: int
    decimate: int
    joint_names: tuple[str, ...]


def excitation_bandwidth(q, fs: float) -> float:
    """f_b [Hz]: the lowest frequency below which :data:`BANDWIDTH_SHARE` of the power of the
    angles q (N, n) [rad] lies (module docstring); 0 for angles that do not move."""
    q = np.asarray(q, dtype=float).reshape(len(q), -1)
    N = q.shape[0]
    ramp = np.linspace(0.0, 1.0, N)[:, None]
    x = (q - (q[:1] + (q[-1:] - q[:1]) * ramp)) * np.hanning(N)[:, None]
    power = (np.abs(np.fft.rfft(x, axis=0)) ** 2).sum(axis=1)
    total = power.sum()
    if total == 0:
        return 0.0
    share = np.cumsum(power) / total
    return float(np.fft.rfftfreq(N, 1.0 / fs)[np.argmax(share >= BANDWIDTH_SHARE)])


def default_cutoff(q, fs: float) -> tuple[float, float]:
    """(f_c, f_b) [Hz]: the default cut-off for angles q (N, n) sampled at fs [Hz] and the
    bandwidth it came from (module docstring)."""
    fb = excitation_bandwidth(q, fs)
    cap = NYQUIST_SHARE * fs / 2
    if fb <= 0:
        raise InputError("the log's angles do not move: no excitation bandwidth to set a cut-off")
    return min(CUTOFF_FACTOR * fb, cap), fb


def lowpass(x, fs: float, cutoff: float, *, order: int = ORDER) -> np.ndarray:
    """x (N, ...) filtered along axis 0 by the zero-phase Butterworth of the module docstring
    (padded by an odd extension :data:`EDGE_PERIODS` cut-off periods long, at most N - 1)."""
    from scipy.signal import butter, sosfiltfilt  # 1-2 s to import: only the filters need it

    _check_cutoff(cutoff, fs)
    x = np.asarray(x, dtype=float)
    sos = butter(order, cutoff, fs=fs, output="sos")
    pad = min(x.shape[0] - 1, math.ceil(EDGE_PERIODS * fs / cutoff))
    return sosfiltfilt(sos, x, axis=0, padlen=pad)


def derivatives(q, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(qd, qdd) of samples q (N, ...) at step h [s] by five-point central differences, each
    (N, ...); the first and last two rows are NaN (the stencil does not reach there)."""
    q = np.asarray(q, dtype=float)
    qd, qdd = np.full_like(q, np.nan), np.full_like(q, np.nan)
    m2, m1, p1, p2 = q[:-4], q[1:-3], q[3:-1], q[4:]
    qd[2:-2] = (m2 - 8 * m1 + 8 * p1 - p2) / (12 * h)
    qdd[2:-2] = (-m2 + 16 * m1 - 30 * q[2:-2] + 16 * p1 - p2) / (12 * h * h)
    return qd, qdd


def filter_log(
    log,
    *,
    cutoff: float | None = None,
    order: int = ORDER,
    decimate: int | None = None,
    regressor: Callable | None = None,
) -> Filtered:
    """Filter a :class:`~backhoe.identify.log.MachineLog`'s angles and torques alike, differentiate
    the angles and drop the edges (module docstring).

    Parameters
    ----------
    log : MachineLog
        From :func:`backhoe.identify.log.read_log` (t, q, tau, force; uniform steps).
    cutoff : float or None
        Cut-off frequency f_c [Hz], 0 < f_c < fs / 2; None for :func:`default_cutoff`.
    order : int
        Butterworth order of each pass, 1 to 8.
    decimate : int or None
        Keep every k-th sample after trimming (k >= 1); needs f_c <= fs / (2 k). None: the
        largest such k, floor(fs / (2 f_c)) (module docstring: parallel decimation).
    regressor : callable or None
        ``regressor(q, qd, qdd) -> Y`` (M, n, p) of the filtered angles and their derivatives;
        given, Y is filtered like tau (parallel filtering, module docstring) and returned.

    Returns
    -------
    Filtered
        The kept samples and the filter's settings.
    """
    h = log.dt
    fs = 1.0 / h
    bandwidth = math.nan
    if cutoff is None:
        cutoff, bandwidth = default_cutoff(log.q, fs)
    _check_cutoff(cutoff, fs)
    if decimate is None:
        decimate = max(1, math.floor(fs / (2 * cutoff) * (1 + _SLACK)))
    _check_settings(order, decimate)
    if cutoff > fs / (2 * decimate) * (1 + _SLACK):
        raise InputError(
            f"`decimate` = {decimate}: the kept rate {fs / decimate:.6g} Hz would alias the "
            f"cut-off {cutoff:.6g} Hz; expected cutoff <= fs / (2 decimate) = "
            f"{fs / (2 * decimate):.6g} Hz"
        )
    # Y's inputs carry the angle filter's start-up transient, which Y's own filter smears
    # over as long again: twice the edge with a regressor
    edge = max(2, math.ceil(EDGE_PERIODS * fs / cutoff)) * (1 if regressor is None else 2)
    N = log.t.size
    if N - 2 * edge < 1:
        raise InputError(
            f"the log has {N} samples; the filter drops {edge} at each end at cut-off "
            f"{cutoff:.6g} Hz ({EDGE_PERIODS:g} cut-off periods): log longer or raise the cut-off"
        )
    q = lowpass(log.q, fs, cutoff, order=order)
    qd, qdd = derivatives(q, h)
    inner = slice(2, N - 2)  # where the stencil reaches: both sides are filtered over these rows
    tau = lowpass(log.tau[inner], fs, cutoff, order=order)
    force = None if log.force is None else lowpass(log.force[inner], fs, cutoff, order=order)
    Y = None
    if regressor is not None:
        Y = lowpass(regressor(q[inner], qd[inner], qdd[inner]), fs, cutoff, order=order)
    keep = slice(edge, N - edge, decimate)
    kept = slice(edge - 2, N - edge - 2, decimate)  # the same samples in the inner rows

    def cut(x, rows):
        return None if x is None else x[rows]

    return Filtered(
        t=log.t[keep], q=q[keep], qd=qd[keep], qdd=qdd[keep], tau=tau[kept],
        force=cut(force, kept), Y=cut(Y, kept), cutoff=float(cutoff), bandwidth=bandwidth,
        fs=fs, order=order, edge=edge, decimate=decimate, joint_names=tuple(log.joint_names),
    )  # fmt: skip


def _check_settings(order, decimate) -> None:
    if not (isinstance(order, int) and not isinstance(order, bool) and 1 <= order <= 8):
        raise InputError(f"`order` must be an integer from 1 to 8; got {short_repr(order)}")
    if not (isinstance(decimate, int) and not isinstance(decimate, bool) and decimate >= 1):
        raise InputError(f"`decimate` must be an integer >= 1; got {short_repr(decimate)}")


def _check_cutoff(cutoff, fs: float) -> None:
    ok = isinstance(cutoff, int | float) and not isinstance(cutoff, bool)
    if not (ok and math.isfinite(cutoff) and 0 < cutoff < fs / 2):
        raise InputError(
            f"`cutoff` = {short_repr(cutoff)} Hz; expected 0 < cutoff < fs / 2 = {fs / 2:.6g} Hz"
        )
