"""Inverse and forward dynamics behind one API, with three formulations.

``method`` selects the formulation: ``"newton-euler"`` (recursive, the default),
``"lagrange-euler"`` (the trace form derived with SymPy) or ``"paper"`` (the seed paper's
printed closed forms; its 3-DOF machine only). ``conventions`` selects how the equations are
read: ``"physical"`` (default) or ``"paper"`` (see :mod:`backhoe.dynamics.conventions`).

Every function takes single states, shape (n,), or batches, shape (N, n), and returns the
same leading shape. With numba installed, inverse and forward dynamics, the mass matrix and the
gravity torque of "newton-euler" and the Coriolis matrix of "lagrange-euler" run compiled
(:mod:`backhoe.dynamics.compiled`; ``fast=``). Angles are DH joint variables q [rad] (DH theta = q + theta_offset).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from backhoe.batching import (
    batch_rows,
    check_machine,
    compiled_loaded,
    documents_fast,
    joint_batches,
    lean_rows,
    use_fast,
)
from backhoe.dynamics import lagrange, paper
from backhoe.dynamics.conventions import Conventions, get_conventions
from backhoe.dynamics.newton_euler import rnea
from backhoe.errors import InputError, short_repr
from backhoe.kinematics.chain import frames, jacobian_from_frames, planar_start
from backhoe.kinematics.forward import com_positions
from backhoe.model.base import MAX_FORCE
from backhoe.model.loads import ResistiveForce
from backhoe.model.machine import Machine

__all__ = [
    "METHODS",
    "TorqueTerms",
    "inverse_dynamics",
    "torque_terms",
    "mass_matrix",
    "coriolis_matrix",
    "gravity_torque",
    "load_torque",
    "forward_dynamics",
    "potential_energy",
    "kinetic_energy",
]

METHODS = ("newton-euler", "lagrange-euler", "paper")
_CHUNK = 8192
_kernels = None  # backhoe.dynamics.compiled once imported (it imports numba: 0.8 s)
_packed: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # machine -> its numbers
_FLOAT = np.dtype(float)
_CALL_S, _STATE_S = 3e-4, 5e-7  # s per call and per state on the numpy path (for use_fast)
_NE = "newton-euler"  # the default method, the only one compiled
_STRUCTURED_MIN = 100_000  # compiled.STRUCTURED_MIN, without importing numba to read it


def _compiled():
    global _kernels
    if _kernels is None:
        from backhoe.dynamics import compiled  # imports numba: only when the fast path runs

        _kernels = compiled
        compiled_loaded()
    return _kernels


def _why(method: str) -> str:
    """Why `method` has no compiled kernel (the switch :func:`backhoe.batching.use_fast` then
    takes the numpy path for fast=None and raises this for fast=True)."""
    return f'`fast=True` computes method "newton-euler"; got method {method!r}'


@dataclass(frozen=True)
class _Packed:
    """A machine's numbers as the kernels read them (P: compiled.pack) and its gravity."""

    P: np.ndarray
    g: np.ndarray
    n: int

    def gravity(self, conv: Conventions | None) -> np.ndarray:
        return self.g if conv is None or conv.gravity_sign == 1.0 else conv.gravity_sign * self.g


_last: tuple = (None, None)  # (machine, _Packed) of the last call: a caller's loop skips the lookup


def _params(machine: Machine, what: str) -> _Packed:
    """The machine's packed numbers, cached per machine (machines are immutable); the checks
    that it is a Machine with mass properties (for `what`) on the first call."""
    global _last
    last, rec = _last
    if machine is last:
        return rec
    rec = _packed.get(machine) if type(machine) is Machine else None
    if rec is None:
        check_machine(machine)
        machine.require_mass_properties(what)
        rec = _Packed(_compiled().pack(machine), np.array(machine.gravity), machine.n)
        _packed[machine] = rec
    _last = (machine, rec)
    return rec


def _fast_call(machine, names, arrays, run):
    """run(*arrays, check) shaped as the public result: on the lean path with the kernel's own
    check, else after full validation (which raises on bad input) on (N, n) batches."""
    if lean_rows(machine.n, arrays):
        out = run(*arrays, True)
        if out is not None:
            return out
    b, single, N = joint_batches(machine, **dict(zip(names, arrays, strict=True)))
    out = run(*(b[k] for k in names), False)
    return out[0] if single else out


def _fast_load(load, conv: Conventions, N: int | None):
    """(F, plane) for the kernels; None when the numpy path must map the load (paper form, a
    tip force that is not a float array or that fails its checks: it raises there)."""
    if load is None:
        return None, False
    if isinstance(load, ResistiveForce):
        if (load.form or conv.load_form) == "paper":
            return None
        f = load.soil_force_in_plane(conv.normal_sign)
        return np.array([[f[0], f[1], 0.0]]), True
    if type(load) is not np.ndarray or load.dtype != _FLOAT or load.shape[-1:] != (3,):
        return None
    F = load.reshape(1, 3) if load.ndim == 1 else load
    if F.ndim != 2 or F.shape[0] not in (1, N or 1):
        return None
    if not (np.all(np.isfinite(F)) and np.all(np.abs(F) <= MAX_FORCE)):
        return None
    return np.ascontiguousarray(F), False


def _fast_dynamics(op, machine, what, q, qd, x, load, conv):
    """Compiled inverse (op "inverse", x = qdd) or forward (op "forward", x = tau) dynamics,
    shape (n,) or (N, n) as the inputs."""
    K = _kernels or _compiled()
    rec = _params(machine, what)
    P = rec.P
    g = rec.g if conv.gravity_sign == 1.0 else rec.gravity(conv)
    if load is None and type(q) is np.ndarray and q.ndim == 1:  # a caller's own loop
        out = np.empty(rec.n)
        try:
            if (K.inverse_one if op == "inverse" else K.forward_one)(P, q, qd, x, g, out):
                return out
        except Exception:  # noqa: BLE001 - numba's typeof of odd input: validated below
            pass
    kernel = K.inverse if op == "inverse" else K.forward
    extra = None

    def run(q_, qd_, x_, check):
        nonlocal extra
        fl = _fast_load(load, conv, q_.shape[0] if q_.ndim == 2 else None)
        if fl is None:  # the numpy path maps (and validates) this load
            extra = load_torque_batch(machine, q_.reshape(-1, machine.n), load, conv)
            extra = extra.reshape(q_.shape)
            fl = (None, False)
            if op == "forward":
                x_ = x_ - extra
        return kernel(P, q_, qd_, x_, g, fl[0], fl[1], machine.n - 3, check=check)

    names = ("q", "qd", "qdd" if op == "inverse" else "tau")
    out = _fast_call(machine, names, (q, qd, x), run)
    if extra is not None and op == "inverse":
        out = out + extra.reshape(out.shape)
    return out


def _check_method(method: str, allowed=METHODS) -> None:
    if method not in allowed:
        raise InputError(f"`method` must be one of {allowed}; got {method!r}")


def _theta(machine, q):
    return q + machine.theta_offset


def _chunked(fn, N, *arrays):
    if N <= _CHUNK:
        return fn(*arrays)
    parts = [fn(*(a[s : s + _CHUNK] for a in arrays)) for s in range(0, N, _CHUNK)]
    return np.concatenate(parts, axis=0)


def _gravity(machine, conv: Conventions) -> np.ndarray:
    return conv.gravity_sign * machine.gravity


def _rigid(machine, q, qd, qdd, gravity, method):
    """M qdd + C qd + G(gravity) for validated batches (qd, qdd may be None) -> (N, n)."""
    N = q.shape[0]
    if method == "newton-euler":
        return rnea(machine, q, qd, qdd, gravity)
    zero = np.zeros_like(q)
    qd_ = zero if qd is None else qd
    qdd_ = zero if qdd is None else qdd
    th = _theta(machine, q)
    if method == "lagrange-euler":
        cm = lagrange.compiled_model(machine)
        return _chunked(lambda a, b, c: cm.tau(a, b, c, gravity), N, th, qd_, qdd_)
    p = paper.paper_parameters(machine)
    if gravity[0] != 0 or gravity[2] != 0:
        raise InputError("method 'paper' needs gravity along y of the base frame")
    tau = np.einsum("nij,nj->ni", paper.printed_M(p, th), qdd_)
    tau += np.einsum("nij,nj->ni", paper.printed_H(p, th, qd_), qd_)
    tau += paper.printed_G(p, th, float(gravity[1]))
    return tau


def load_torque(
    machine: Machine, q, load, *, conventions: str | Conventions = "physical"
) -> np.ndarray:
    """Joint torques [N m] the actuators supply to hold a tip load, shape (n,) or (N, n).

    Parameters
    ----------
    machine : Machine
        The machine (:func:`backhoe.load_machine`).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad] (DH theta = q + theta_offset).
    load : ResistiveForce, array_like of shape (3,) or (N, 3), or None
        Tip load: a :class:`~backhoe.ResistiveForce`, or the force of the soil on the bucket
        tip in the base frame [N] (mapped by ``-J^T F``); None for no load.
    conventions : {"physical", "paper"} or Conventions
        How the equations are read (:mod:`backhoe.dynamics.conventions`).

    Returns
    -------
    ndarray, shape (n,) or (N, n)
        Joint torques [N m]; zero for ``load=None``.
    """
    qs, single, N = joint_batches(machine, q=q)
    tau = load_torque_batch(machine, qs["q"], load, get_conventions(conventions))
    return tau[0] if single else tau


def load_torque_batch(machine, q, load, conv: Conventions) -> np.ndarray:
    N, n = q.shape
    if load is None:
        return np.zeros((N, n))
    if isinstance(load, ResistiveForce):
        form = load.form or conv.load_form
        k = planar_start(machine)
        if form == "paper":
            th = _theta(machine, q)
            theta_cum = np.cumsum(th[:, k:], axis=1)
            ft, fn = load.components(conv.normal_sign)
            rho = load.digging_angle
            lam = theta_cum[:, 2] - 3 * np.pi - rho  # Table I: lambda = theta_234 - 3 pi - rho
            tau = np.zeros((N, n))
            a = machine.a[k:]
            for r in range(2):
                ang = theta_cum[:, r] - rho
                tau[:, k + r] = a[r] * (ft * np.sin(ang) - fn * np.cos(ang))
            tau[:, k + 2] = a[2] * (-ft * np.sin(lam) + fn * np.cos(lam))
            return tau
        T = frames(machine, q)
        plane = T[:, k, :3, :2]  # x and y axes of the digging plane in the base frame
        force = plane @ load.soil_force_in_plane(conv.normal_sign)
        J = jacobian_from_frames(T)[:, :3, :]
        return -np.einsum("nki,nk->ni", J, force)
    try:
        if isinstance(load, (bool, str, bytes)):
            raise TypeError
        arr = np.asarray(load, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InputError(
            "`load` must be a ResistiveForce or a tip force of shape (3,) or (N, 3) [N]; got "
            f"{short_repr(load)}"
        ) from None
    if arr.shape == (3,):
        arr = np.broadcast_to(arr, (N, 3))
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] not in (1, N):
        raise InputError(f"`load` as a tip force must have shape (3,) or ({N}, 3); got {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.any(np.abs(arr) > MAX_FORCE):
        raise InputError(f"`load` as a tip force must be finite and within +-{MAX_FORCE:g} N")
    arr = np.broadcast_to(arr, (N, 3))
    J = jacobian_from_frames(frames(machine, q))[:, :3, :]
    return -np.einsum("nki,nk->ni", J, arr)


@dataclass(frozen=True)
class TorqueTerms:
    """Joint torque and its terms, each shape (n,) or (N, n) [N m]; they sum to `tau`.

    inertia = M(q) qdd; coriolis = C(q, qd) qd; gravity = G(q); load = the tip load's torque;
    payload = the torque that soil carried in the bucket needs (work cycles with a soil model;
    None elsewhere).
    """

    inertia: np.ndarray
    coriolis: np.ndarray
    gravity: np.ndarray
    load: np.ndarray
    tau: np.ndarray
    payload: np.ndarray | None = None

    def as_dict(self) -> dict:
        keys = ("tau", "inertia", "coriolis", "gravity", "load")
        out = {k: getattr(self, k) for k in keys}
        if self.payload is not None:
            out["payload"] = self.payload
        return out


def torque_terms(
    machine: Machine,
    q,
    qd,
    qdd,
    *,
    load=None,
    method: str = "newton-euler",
    conventions: str | Conventions = "physical",
) -> TorqueTerms:
    """Inverse dynamics split into inertia, Coriolis/centripetal, gravity and load terms.

    Parameters
    ----------
    machine : Machine
        The machine (:func:`backhoe.load_machine`).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad] (DH theta = q + theta_offset).
    qd : array_like, shape (n,) or (N, n)
        Joint rates [rad/s]; a single row broadcasts against a batch.
    qdd : array_like, shape (n,) or (N, n)
        Joint accelerations [rad/s^2]; a single row broadcasts against a batch.
    load : ResistiveForce, array_like of shape (3,) or (N, 3), or None
        Tip load: a :class:`~backhoe.ResistiveForce`, or the force of the soil on the bucket
        tip in the base frame [N] (mapped by ``-J^T F``); None for no load.
    method : {"newton-euler", "lagrange-euler", "paper"}
        Formulation (module docstring); "paper" only for the seed paper's 3-DOF machine.
    conventions : {"physical", "paper"} or Conventions
        How the equations are read (:mod:`backhoe.dynamics.conventions`).

    Returns
    -------
    TorqueTerms
        Each term shape (n,) or (N, n) [N m]; they sum to ``tau``.
    """
    _check_method(method)
    conv = get_conventions(conventions)
    b, single, N = joint_batches(machine, q=q, qd=qd, qdd=qdd)
    machine.require_mass_properties("torque terms")
    q_, qd_, qdd_ = b["q"], b["qd"], b["qdd"]
    zero_g = np.zeros(3)
    inertia = _rigid(machine, q_, None, qdd_, zero_g, method)
    coriolis = _rigid(machine, q_, qd_, None, zero_g, method)
    gravity = _rigid(machine, q_, None, None, _gravity(machine, conv), method)
    load_t = load_torque_batch(machine, q_, load, conv)
    tau = inertia + coriolis + gravity + load_t
    pick = (lambda x: x[0]) if single else (lambda x: x)
    return TorqueTerms(*(pick(x) for x in (inertia, coriolis, gravity, load_t, tau)))


@documents_fast
def inverse_dynamics(
    machine: Machine,
    q,
    qd,
    qdd,
    *,
    load=None,
    method: str = "newton-euler",
    conventions: str | Conventions = "physical",
    fast: bool | None = None,
) -> np.ndarray:
    """Joint torques ``tau = M(q) qdd + C(q, qd) qd + G(q) + tau_load``.

    Parameters
    ----------
    machine : Machine
        The machine (:func:`backhoe.load_machine`).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad] (DH theta = q + theta_offset).
    qd : array_like, shape (n,) or (N, n)
        Joint rates [rad/s]; a single row broadcasts against a batch.
    qdd : array_like, shape (n,) or (N, n)
        Joint accelerations [rad/s^2]; a single row broadcasts against a batch.
    load : ResistiveForce, array_like of shape (3,) or (N, 3), or None
        Tip load: a :class:`~backhoe.ResistiveForce`, or the force of the soil on the bucket
        tip in the base frame [N] (mapped by ``-J^T F``); None for no load.
    method : {"newton-euler", "lagrange-euler", "paper"}
        Formulation (module docstring); "paper" only for the seed paper's 3-DOF machine.
    conventions : {"physical", "paper"} or Conventions
        How the equations are read (:mod:`backhoe.dynamics.conventions`).
    {fast}

    Returns
    -------
    ndarray, shape (n,) or (N, n)
        Joint torques [N m] the actuators apply, positive about z_{i-1}.

    Examples
    --------
    >>> import backhoe
    >>> m = backhoe.load_machine("mini-backhoe")
    >>> st = m.state("paper-breakout")
    >>> tau = backhoe.inverse_dynamics(m, st.q, st.qd, st.qdd, load=st.load, conventions="paper")
    >>> [round(float(t)) for t in tau]
    [-10519, -5347, -3790]
    """
    if method != "newton-euler":  # the default: a loop's hot path skips the check
        _check_method(method)
    conv = get_conventions(conventions)
    if use_fast(fast, q, _CALL_S, _STATE_S, None if method == _NE else _why(method)):
        return _fast_dynamics("inverse", machine, "inverse dynamics", q, qd, qdd, load, conv)
    b, single, N = joint_batches(machine, q=q, qd=qd, qdd=qdd)
    machine.require_mass_properties("inverse dynamics")
    tau = _rigid(machine, b["q"], b["qd"], b["qdd"], _gravity(machine, conv), method)
    if load is not None:
        tau = tau + load_torque_batch(machine, b["q"], load, conv)
    return tau[0] if single else tau


@documents_fast
def mass_matrix(
    machine: Machine, q, *, method: str = "newton-euler", fast: bool | None = None
) -> np.ndarray:
    """Joint-space inertia matrix M(q), shape (n, n) or (N, n, n) [kg m^2].

    With ``method="newton-euler"`` column j is the RNEA torque for a unit acceleration of
    joint j at rest without gravity.

    Parameters
    ----------
    machine : Machine
        The machine (:func:`backhoe.load_machine`).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad] (DH theta = q + theta_offset).
    method : {"newton-euler", "lagrange-euler", "paper"}
        Formulation (module docstring); "paper" only for the seed paper's 3-DOF machine.
    {fast}

    Returns
    -------
    ndarray, shape (n, n) or (N, n, n)
        M(q) [kg m^2] (rotational joints), symmetric positive definite.
    """
    if method != "newton-euler":  # the default: a loop's hot path skips the check
        _check_method(method)
    if use_fast(fast, q, _CALL_S, _STATE_S, None if method == _NE else _why(method)):
        rec, K = _params(machine, "mass matrix"), _kernels or _compiled()
        P = rec.P
        if type(q) is np.ndarray and q.ndim == 1:
            M = np.empty((rec.n, rec.n))
            try:
                if K.mass_one(P, q, M):
                    return M
            except Exception:  # noqa: BLE001 - numba's typeof of odd input: validated below
                pass
        return _fast_call(machine, ("q",), (q,), lambda q_, c: K.mass(P, q_, rec.g, check=c))
    b, single, N = joint_batches(machine, q=q)
    machine.require_mass_properties("mass matrix")
    q_ = b["q"]
    n = machine.n
    if method == "newton-euler":
        M = np.empty((N, n, n))
        for j in range(n):
            e = np.zeros((N, n))
            e[:, j] = 1.0
            M[:, :, j] = rnea(machine, q_, None, e, None)
        M = 0.5 * (M + M.transpose(0, 2, 1))
    elif method == "lagrange-euler":
        M = _chunked(lagrange.compiled_model(machine).mass, N, _theta(machine, q_))
    else:
        M = paper.printed_M(paper.paper_parameters(machine), _theta(machine, q_))
    return M[0] if single else M


def coriolis_matrix(
    machine: Machine, q, qd, *, method: str = "lagrange-euler", fast: bool | None = None
) -> np.ndarray:
    """Coriolis/centripetal matrix C(q, qd) (the paper's H) from the Christoffel symbols of M,
    shape (n, n) or (N, n, n) [kg m^2 / s]; C qd is the velocity torque and dM/dt - 2C is
    skew-symmetric.

    Parameters
    ----------
    machine : Machine
        The machine (:func:`backhoe.load_machine`).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad] (DH theta = q + theta_offset).
    qd : array_like, shape (n,) or (N, n)
        Joint rates [rad/s]; a single row broadcasts against a batch.
    method : {"lagrange-euler", "paper"}
        Newton-Euler yields C qd, not the matrix, so it is not offered here.
    fast : bool or None
        Compiled kernel (numba): the same Christoffel symbols, from the derivatives of M's
        traced Newton-Euler columns, compiled once per machine structure (same numbers as
        "lagrange-euler" to ~1e-12, without SymPy). None uses it as ``inverse_dynamics`` does
        and only for batches of ``compiled.STRUCTURED_MIN`` states or more; True requires it.

    Returns
    -------
    ndarray, shape (n, n) or (N, n, n)
        C(q, qd) [kg m^2/s].
    """
    _check_method(method, ("lagrange-euler", "paper"))
    if _use_fast_coriolis(fast, method, q):
        rec, K = _params(machine, "coriolis matrix"), _compiled()
        P = rec.P
        return _fast_call(
            machine, ("q", "qd"), (q, qd), lambda q_, qd_, c: K.coriolis(P, q_, qd_, rec.g, check=c)
        )
    b, single, N = joint_batches(machine, q=q, qd=qd)
    machine.require_mass_properties("coriolis matrix")
    th = _theta(machine, b["q"])
    if method == "lagrange-euler":
        C = _chunked(lagrange.compiled_model(machine).coriolis, N, th, b["qd"])
    else:
        C = paper.printed_H(paper.paper_parameters(machine), th, b["qd"])
    return C[0] if single else C


def _use_fast_coriolis(fast, method: str, q) -> bool:
    """_use_fast for the Christoffel kernel (method "lagrange-euler"); fast=None only for
    batches of STRUCTURED_MIN states or more, where its compile per structure pays."""
    least = _STRUCTURED_MIN if _kernels is None else _kernels.STRUCTURED_MIN
    if fast is None and batch_rows(q) < least:
        return False
    why = f'`fast=True` computes method "lagrange-euler"; got method {method!r}'
    return use_fast(fast, q, _CALL_S, _STATE_S, None if method == "lagrange-euler" else why)


@documents_fast
def gravity_torque(
    machine: Machine,
    q,
    *,
    method: str = "newton-euler",
    conventions: str | Conventions = "physical",
    fast: bool | None = None,
) -> np.ndarray:
    """Gravity torque G(q), shape (n,) or (N, n) [N m]; G = dV/dq under "physical".

    Parameters
    ----------
    machine : Machine
        The machine (:func:`backhoe.load_machine`).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad] (DH theta = q + theta_offset).
    method : {"newton-euler", "lagrange-euler", "paper"}
        Formulation (module docstring); "paper" only for the seed paper's 3-DOF machine.
    conventions : {"physical", "paper"} or Conventions
        How the equations are read (:mod:`backhoe.dynamics.conventions`).
    {fast}

    Returns
    -------
    ndarray, shape (n,) or (N, n)
        G(q) [N m].
    """
    if method != "newton-euler":  # the default: a loop's hot path skips the check
        _check_method(method)
    conv = get_conventions(conventions)
    if use_fast(fast, q, _CALL_S, _STATE_S, None if method == _NE else _why(method)):
        rec, K = _params(machine, "gravity torque"), _kernels or _compiled()
        P = rec.P
        g = rec.g if conv.gravity_sign == 1.0 else rec.gravity(conv)
        if type(q) is np.ndarray and q.ndim == 1:
            G = np.empty(rec.n)
            try:
                if K.gravity_one(P, q, g, G):
                    return G
            except Exception:  # noqa: BLE001 - numba's typeof of odd input: validated below
                pass
        return _fast_call(
            machine, ("q",), (q,), lambda q_, c: K.inverse(P, q_, None, None, g, check=c)
        )
    b, single, N = joint_batches(machine, q=q)
    machine.require_mass_properties("gravity torque")
    G = _rigid(machine, b["q"], None, None, _gravity(machine, conv), method)
    return G[0] if single else G


@documents_fast
def forward_dynamics(
    machine: Machine,
    q,
    qd,
    tau,
    *,
    load=None,
    method: str = "newton-euler",
    conventions: str | Conventions = "physical",
    fast: bool | None = None,
) -> np.ndarray:
    """Joint accelerations ``qdd = M^-1 (tau - C qd - G - tau_load)``.

    Parameters
    ----------
    machine : Machine
        The machine (:func:`backhoe.load_machine`).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad] (DH theta = q + theta_offset).
    qd : array_like, shape (n,) or (N, n)
        Joint rates [rad/s]; a single row broadcasts against a batch.
    tau : array_like, shape (n,) or (N, n)
        Joint torques [N m] the actuators apply, positive about z_{i-1}.
    load : ResistiveForce, array_like of shape (3,) or (N, 3), or None
        Tip load: a :class:`~backhoe.ResistiveForce`, or the force of the soil on the bucket
        tip in the base frame [N] (mapped by ``-J^T F``); None for no load.
    method : {"newton-euler", "lagrange-euler", "paper"}
        Formulation (module docstring); "paper" only for the seed paper's 3-DOF machine.
    conventions : {"physical", "paper"} or Conventions
        How the equations are read (:mod:`backhoe.dynamics.conventions`).
    {fast}

    Returns
    -------
    ndarray, shape (n,) or (N, n)
        Joint accelerations [rad/s^2].
    """
    if method != "newton-euler":  # the default: a loop's hot path skips the check
        _check_method(method)
    conv = get_conventions(conventions)
    if use_fast(fast, q, _CALL_S, _STATE_S, None if method == _NE else _why(method)):
        return _fast_dynamics("forward", machine, "forward dynamics", q, qd, tau, load, conv)
    b, single, N = joint_batches(machine, q=q, qd=qd, tau=tau)
    machine.require_mass_properties("forward dynamics")
    q_, qd_, tau_ = b["q"], b["qd"], b["tau"]
    bias = _rigid(machine, q_, qd_, None, _gravity(machine, conv), method)
    if load is not None:
        bias = bias + load_torque_batch(machine, q_, load, conv)
    M = mass_matrix(machine, q_, method=method, fast=False)
    qdd = np.linalg.solve(M, (tau_ - bias)[..., None])[..., 0]
    return qdd[0] if single else qdd


def potential_energy(machine: Machine, q) -> np.ndarray:
    """Gravitational potential energy ``V = -sum_i m_i g . p_i`` [J], shape () or (N,);
    zero with every centre of mass at the base origin's height.

    Parameters
    ----------
    machine : Machine
        The machine (:func:`backhoe.load_machine`).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad] (DH theta = q + theta_offset).

    Returns
    -------
    ndarray, shape () or (N,)
        V [J].
    """
    check_machine(machine)
    machine.require_mass_properties("potential energy")
    p = com_positions(machine, q)
    return -np.einsum("i,...ik,k->...", machine.mass, p, machine.gravity)


def kinetic_energy(machine: Machine, q, qd, *, method: str = "newton-euler") -> np.ndarray:
    """Kinetic energy ``T = qd^T M(q) qd / 2`` [J], shape () or (N,).

    Parameters
    ----------
    machine : Machine
        The machine (:func:`backhoe.load_machine`).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad] (DH theta = q + theta_offset).
    qd : array_like, shape (n,) or (N, n)
        Joint rates [rad/s]; a single row broadcasts against a batch.
    method : {"newton-euler", "lagrange-euler", "paper"}
        Formulation (module docstring); "paper" only for the seed paper's 3-DOF machine.

    Returns
    -------
    ndarray, shape () or (N,)
        T [J].
    """
    b, single, N = joint_batches(machine, q=q, qd=qd)
    machine.require_mass_properties("kinetic energy")
    M = mass_matrix(machine, b["q"], method=method)
    T = 0.5 * np.einsum("ni,nij,nj->n", b["qd"], M, b["qd"])
    return T[0] if single else T
