"""Controllers: callables ``tau = controller(t, q, qd, ref)`` for :func:`backhoe.simulate`.

``ref`` is ``(q_ref, qd_ref, qdd_ref)``, each (B, n) for B rollouts; q, qd are (B, n) [rad,
rad/s] as measured; the result is (B, n) [N m]. Each controller holds its own *model* of the
machine, which may differ from the simulated plant (model mismatch).

Gains are per joint (one row per rollout when given as a (B, n) array): ``kp`` [1/s^2] and ``kd`` [1/s] for the computed-torque law (they set the
error dynamics e'' + kd e' + kp e = 0 directly); ``kp`` [N m/rad] and ``kd`` [N m s/rad] for PD
with gravity compensation (Koivo's example); ``kp`` [N/m], ``ki`` [N/(m s)], ``kd`` [N s/m] in
cylinder space for the cylinder PID.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from backhoe.dynamics import api as dyn
from backhoe.errors import InputError
from backhoe.hydraulics import api as hyd
from backhoe.hydraulics.api import joint_limits

__all__ = [
    "ComputedTorque",
    "PDGravity",
    "CylinderPID",
    "make_controller",
    "gain_batch",
    "CONTROLLERS",
    "CT_OMEGA",
    "computed_torque_bandwidth",
]

CONTROLLERS = ("computed-torque", "pd-gravity", "cylinder-pid")


def _gains(name, value, n):
    """(n,) gains, or (B, n) for one set per rollout (a Monte Carlo over gains)."""
    if type(value) in (float, int) and 0 <= value < 1e300:  # one plain number: 10x quicker
        return np.full(n, float(value))
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 2 and arr.shape[1] == n and arr.shape[0] > 0:
        arr = arr.copy()
    elif arr.ndim <= 1 and arr.size in (1, n):
        arr = np.broadcast_to(arr, (n,)).copy()
    else:
        raise InputError(
            f"gain `{name}` must be one value, {n} values or a (B, {n}) array of one row per "
            f"rollout; got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise InputError(f"gain `{name}` must be finite and >= 0 for each joint; got {value}")
    return arr


def gain_batch(controller) -> int | None:
    """The number of rollouts B a controller's gains are given for, or None (shared gains)."""
    sizes = {
        g.shape[0] for g in vars(controller).values() if isinstance(g, np.ndarray) and g.ndim == 2
    }
    if len(sizes) > 1:
        raise InputError(f"per-rollout gains disagree on the number of rollouts: {sorted(sizes)}")
    return sizes.pop() if sizes else None


@dataclass
class ComputedTorque:
    """tau = M(q) (qdd_ref + kd e' + kp e) + C(q, qd) qd + G(q), from the controller's model."""

    model: object
    kp: np.ndarray
    kd: np.ndarray

    def __call__(self, t, q, qd, ref):
        q_ref, qd_ref, qdd_ref = ref
        a = qdd_ref + self.kd * (qd_ref - qd) + self.kp * (q_ref - q)
        return dyn.inverse_dynamics(self.model, q, qd, a, method="lagrange-euler")


@dataclass
class PDGravity:
    """tau = kp e + kd e' + G(q) (Koivo et al. 1996's PD example with gravity compensation)."""

    model: object
    kp: np.ndarray
    kd: np.ndarray

    def __call__(self, t, q, qd, ref):
        q_ref, qd_ref, _ = ref
        return (
            self.kp * (q_ref - q)
            + self.kd * (qd_ref - qd)
            + dyn.gravity_torque(self.model, q, method="lagrange-euler")
        )


@dataclass
class CylinderPID:
    """Cylinder forces f = kp e_s + ki int(e_s) + kd e_s' in cylinder space (e_s = s_ref - s),
    plus the model's gravity mapped to the cylinders; tau = (ds/dq)^T f. The swing, if any, is
    driven by PD with gravity compensation with gains ``swing_kp`` [N m/rad], ``swing_kd``."""

    model: object
    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    swing_kp: float = 0.0
    swing_kd: float = 0.0
    _integral: np.ndarray | None = field(default=None, repr=False)
    _last_t: float | None = field(default=None, repr=False)

    #: size of the controller's own state (the integral of the stroke error) for simulators
    #: that integrate it with the plant: see `error` and `law`
    state_size = 3

    def error(self, q, ref):
        """The stroke error e_s = s_ref - s (B, 3) [m]: the time derivative of the integral."""

        return hyd.cylinder_lengths(self.model, ref[0]) - hyd.cylinder_lengths(self.model, q)

    def law(self, t, q, qd, ref, integral):
        """tau (B, n) [N m] for the integral of e_s given as `integral` (B, 3) [m s]."""

        q_ref, qd_ref, _ = ref
        k = self.model.n - 3
        J = hyd.cylinder_jacobian(self.model, q)  # (B, 3, n)
        e = self.error(q, ref)
        sd = np.einsum("bcn,bn->bc", J, qd)
        sd_ref = np.einsum("bcn,bn->bc", hyd.cylinder_jacobian(self.model, q_ref), qd_ref)
        G = dyn.gravity_torque(self.model, q, method="lagrange-euler")
        f = (
            self.kp * e
            + self.ki * integral
            + self.kd * (sd_ref - sd)
            + G[:, k:] / J[:, np.arange(3), k + np.arange(3)]
        )
        tau = np.einsum("bcn,bc->bn", J, f)
        if k == 1:
            tau[:, 0] = (
                self.swing_kp * (q_ref[:, 0] - q[:, 0])
                + self.swing_kd * (qd_ref[:, 0] - qd[:, 0])
                + G[:, 0]
            )
        return tau

    def __call__(self, t, q, qd, ref):
        """The digital form, called once per control step in time order: the integral is the
        running sum of e_s times the time since the previous call (backward rectangles)."""
        e = self.error(q, ref)
        if self._integral is None:
            self._integral = np.zeros_like(e)
        if self._last_t is not None and t > self._last_t:
            self._integral = self._integral + e * (t - self._last_t)
        self._last_t = t
        return self.law(t, q, qd, ref, self._integral)


def mid_range_inertia(machine) -> np.ndarray:
    """(n,) [kg m^2]: the diagonal of M at the middle of the stroke-limited joint ranges (the
    scale of the PD defaults and of the simulator's end-stops); computed once per machine."""
    return _mid_range_inertia(machine.parameter_key(), machine).copy()


@functools.lru_cache(maxsize=32)
def _mid_range_inertia(key, machine):

    mid = joint_limits(machine).mean(axis=1)
    return np.diag(dyn.mass_matrix(machine, mid, method="lagrange-euler"))


# Default gains (docs/simulation.md). Computed torque: the normalised error dynamics
# e'' + kd e' + kp e = M^-1 d (d: what the model leaves out, e.g. a tip load) with kp = wn^2,
# kd = 2 wn (critical damping) at CT_OMEGA = 50 rad/s, so that a steady disturbance leaves
# e = M^-1 d / wn^2: 1/25 of what the former 10 rad/s left. A digital loop at 1/dt holds it
# only for wn dt well below 1 (held-torque PD on a double integrator is unstable at wn dt = 1),
# so wn is lowered to DIGITAL_OMEGA_DT / dt for steps above 10 ms. PD-gravity keeps 10 rad/s on
# the mid-range inertia (its loop frequency varies with the pose's inertia).
CT_OMEGA = 50.0  # rad/s
DIGITAL_OMEGA_DT = 0.5  # largest wn dt of the default computed-torque gains
_OMEGA = 10.0  # rad/s: the PD-gravity defaults


def computed_torque_bandwidth(dt: float | None = None) -> float:
    """The default computed-torque natural frequency [rad/s]: CT_OMEGA, lowered to
    DIGITAL_OMEGA_DT / dt for a digital controller at a step dt [s] above 10 ms."""
    return CT_OMEGA if dt is None else min(CT_OMEGA, DIGITAL_OMEGA_DT / dt)


def make_controller(name: str, model, gains: dict | None = None, dt: float | None = None):
    """A controller by name with gains from `gains` (keys kp, kd, ki; scalars or per joint) or the
    documented defaults: computed torque kp = wn^2 1/s^2, kd = 2 wn 1/s with wn =
    computed_torque_bandwidth(dt) (50 rad/s; `dt` [s] is the step of a digital controller, None
    for a continuous one); PD-gravity kp = 100 diag(M) at the model's mid-range pose,
    kd = 20 diag(M); cylinder PID kp = 2e6 N/m, ki = 0, kd = 2e5 N s/m."""
    if name not in CONTROLLERS:
        raise InputError(
            f"`controller` must be one of {CONTROLLERS} or None (passive); got {name!r}"
        )
    gains = dict(gains or {})
    unknown = set(gains) - {"kp", "kd", "ki", "swing_kp", "swing_kd"}
    if unknown:
        raise InputError(
            f"unknown gain(s) {sorted(unknown)}; expected kp, kd, ki, swing_kp, swing_kd"
        )
    unused = sorted(set(gains) & {"ki", "swing_kp", "swing_kd"}) if name != "cylinder-pid" else []
    if unused:  # a gain the law has no term for would be silently dropped
        raise InputError(
            f"gain(s) {unused} apply to the cylinder-pid controller only; controller {name!r} "
            "takes kp and kd"
        )
    n = model.n
    if name == "computed-torque":
        wn = computed_torque_bandwidth(dt)
        return ComputedTorque(
            model,
            _gains("kp", gains.get("kp", wn**2), n),
            _gains("kd", gains.get("kd", 2 * wn), n),
        )
    if name == "pd-gravity":
        diag = mid_range_inertia(model)
        return PDGravity(
            model,
            _gains("kp", gains.get("kp", _OMEGA**2 * diag), n),
            _gains("kd", gains.get("kd", 2 * _OMEGA * diag), n),
        )
    model.require_hydraulics()
    if "ki" not in gains and "kp" not in gains:
        gains = {"kp": 2e6, "kd": 2e5, "ki": 0.0, **gains}
    return CylinderPID(
        model,
        _gains("kp", gains.get("kp", 2e6), 3),
        _gains("ki", gains.get("ki", 0.0), 3),
        _gains("kd", gains.get("kd", 2e5), 3),
        float(gains.get("swing_kp", 0.0)),
        float(gains.get("swing_kd", 0.0)),
    )
