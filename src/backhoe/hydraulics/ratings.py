"""Digging-force ratings: ISO 6015 and SAE J1179 bucket-cylinder and arm-cylinder tool forces.

ISO 6015:2006 ("Earth-moving machinery - Hydraulic excavators and backhoe loaders - Methods of
determining tool forces", secs. 3.1-3.3 and 5.2) rates the *tool force* at the bucket lip (the
cutting edge, not the tips of the teeth) with the bucket cylinder, or the arm cylinder, working
alone at its maximum relief pressure: the force is tangent to the lip's arc about the bucket
pivot, or about the arm pivot. SAE J1179 takes the same forces at the outermost cutting point
(the tooth tips) with working relief pressure on the head end. Both are calculated here from the
geometry, without the weight of the attachment (the hydraulic limit; tipping and slipping of the
whole machine are not modelled):

The working pressure is taken equal to the circuit's relief pressure (the machine file gives one
pressure per circuit), for both standards.

Two ways to pick the pose: :func:`max_digging_force` searches the whole reachable range for the
largest rating (the envelope); :func:`positioned_digging_force` follows SAE J1179 sec. 3.3.1-3.3.2:
the bucket at the angle of the bucket cylinder's largest output moment, and for the arm force the
arm at the angle of the arm cylinder's largest output moment, the boom where the rating is largest.

1. the working cylinder pushes at relief: f = count p_relief A_cap, joint torque tau = f ds/dq;
2. the tool force at the point P is F = tau / r, tangent to the arc of radius r = |P - pivot|;
3. every other cylinder must hold F: its required force is the moment of F about its joint over
   its moment arm, up to relief on the cap side (push) or the rod side (pull). If one would
   exceed it, the rating is scaled down to that cylinder's limit, which is then `limited_by`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from backhoe.batching import joint_batches
from backhoe.errors import InputError
from backhoe.hydraulics.api import _kin, joint_limits
from backhoe.kinematics.chain import frames

__all__ = [
    "DiggingForce",
    "digging_force",
    "max_digging_force",
    "positioned_digging_force",
    "STANDARDS",
    "KINDS",
]

STANDARDS = ("ISO 6015", "SAE J1179")
KINDS = ("bucket", "arm")


@dataclass(frozen=True)
class DiggingForce:
    """A tool-force rating.

    Attributes
    ----------
    force : float
        Tool force [N].
    limited_by : str
        The cylinder ("boom", "arm", "bucket") whose relief pressure sets the force.
    q : ndarray, shape (n,)
        The pose [rad].
    radius : float
        Lever of the tool point about the working pivot [m].
    hydraulic_force : float
        The tool force the working cylinder alone would give [N] (>= force).
    cylinder_forces : ndarray, shape (3,)
        Cylinder forces at the rating (> 0 push) [N]; pressure_ratios (3,): their working
        pressure over relief pressure (1 for the limiting cylinder).
    direction : ndarray, shape (2,)
        Unit direction of the tool force in the digging plane (force of the tool on the soil).
    """

    standard: str
    kind: str
    force: float
    limited_by: str
    q: np.ndarray
    radius: float
    hydraulic_force: float
    cylinder_forces: np.ndarray
    pressure_ratios: np.ndarray
    direction: np.ndarray

    def as_dict(self) -> dict:
        return {
            "standard": self.standard,
            "kind": self.kind,
            "force": float(self.force),
            "limited_by": self.limited_by,
            "q": [float(x) for x in self.q],
            "q_deg": [float(np.degrees(x)) for x in self.q],
            "radius": float(self.radius),
            "hydraulic_force": float(self.hydraulic_force),
            "cylinder_forces": [float(x) for x in self.cylinder_forces],
            "pressure_ratios": [float(x) for x in self.pressure_ratios],
            "direction": [float(x) for x in self.direction],
            "units": {"force": "N", "radius": "m", "q": "rad", "cylinder_forces": "N"},
        }


def _argmax(f, lo, hi):
    """The maximiser of a scalar function on [lo, hi] (bounded Brent search)."""
    if hi <= lo:
        return lo
    res = minimize_scalar(
        lambda x: -f(x), bounds=(lo, hi), method="bounded", options={"xatol": 1e-12}
    )
    return float(res.x)


def _check(kind, standard):
    if kind not in KINDS:
        raise InputError(f"`kind` must be one of {KINDS}; got {kind!r}")
    if standard not in STANDARDS:
        raise InputError(f"`standard` must be one of {STANDARDS}; got {standard!r}")


def _ratings(machine, q, kind, standard):
    """Vectorized ratings over poses q (N, n): (force, limiter index, hydraulic force, radius,
    cylinder forces (N, 3), ratios (N, 3), direction (N, 2))."""
    hyd = machine.require_hydraulics()
    k = machine.n - 3
    _, ds, _ = _kin(machine, q)
    T = frames(machine, q)
    plane_inv = np.linalg.inv(T[:, k])

    # planar positions of the boom, arm and bucket pivots and of the bucket link's direction
    def in_plane(p):
        return np.einsum("nij,nj->ni", plane_inv, np.concatenate([p, np.ones((p.shape[0], 1))], 1))[
            :, :2
        ]

    pivots = np.stack([in_plane(T[:, k + i, :3, 3]) for i in range(3)], 1)  # (N, 3, 2)
    tip = in_plane(T[:, -1, :3, 3])
    u = tip - pivots[:, 2]
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    reach = machine.a[-1] - (hyd.tooth_length if standard == "ISO 6015" else 0.0)
    P = pivots[:, 2] + reach * u
    w = 2 if kind == "bucket" else 1
    cyl = hyd.cylinders
    push = np.array([c.push_capacity for c in cyl])
    pull = np.array([c.pull_capacity for c in cyl])
    tau_w = push[w] * ds[:, w]
    lever = P - pivots[:, w]
    r = np.linalg.norm(lever, axis=1)
    t = np.stack([-lever[:, 1], lever[:, 0]], 1) / r[:, None]
    F = (tau_w / r)[:, None] * t  # tool force on the soil; tau_w = (P - pivot) x F
    hydraulic = np.abs(tau_w) / r
    # torques every joint needs to hold F, and the cylinder forces they take
    arms = P[:, None, :] - pivots
    tau = arms[..., 0] * F[:, None, 1] - arms[..., 1] * F[:, None, 0]
    f = tau / ds
    cap = np.where(f >= 0, push, pull)
    ratio = np.abs(f) / cap
    worst = np.argmax(ratio, axis=1)
    scale = 1.0 / np.maximum(ratio[np.arange(len(worst)), worst], 1.0)
    limiter = np.where(ratio[np.arange(len(worst)), worst] > 1.0 + 1e-12, worst, w)
    return (
        hydraulic * scale,
        limiter,
        hydraulic,
        r,
        f * scale[:, None],
        ratio * scale[:, None],
        np.sign(tau_w)[:, None] * t,
    )


def _check_reachable(machine, q) -> None:
    """A rating needs a pose the cylinders can hold: every joint inside :func:`joint_limits`."""
    lim = joint_limits(machine)
    for j, name in enumerate(machine.joint_names):
        if not lim[j, 0] - 1e-9 <= q[j] <= lim[j, 1] + 1e-9:
            raise InputError(
                f"`q` {name} angle {np.degrees(q[j]):.3f} deg is outside its stroke and joint "
                f"limits {np.degrees(lim[j]).round(3).tolist()} deg; a rating needs a pose the "
                "cylinders can reach"
            )


def digging_force(machine, q, *, kind: str = "bucket", standard: str = "ISO 6015") -> DiggingForce:
    """The tool-force rating at one pose.

    Parameters
    ----------
    machine : Machine
        A machine with hydraulics (boom, arm and bucket cylinders and relief pressures).
    q : array_like, shape (n,)
        Joint angles [rad].
    kind : {"bucket", "arm"}
        Bucket-cylinder digging force (about the bucket pivot) or arm-cylinder crowd force
        (about the arm pivot).
    standard : {"ISO 6015", "SAE J1179"}
        ISO 6015 rates at the bucket lip (tooth_length inside the tip), SAE J1179 at the tips.

    Returns
    -------
    DiggingForce
        The rating, its limiting cylinder and the cylinder forces at `q`.

    A pose outside the joint ranges the strokes allow (:func:`joint_limits`) is an InputError.
    """
    _check(kind, standard)
    b, single, N = joint_batches(machine, q=q)
    if N != 1:
        raise InputError(f"`q` must be one pose of shape ({machine.n},); got {np.shape(q)}")
    _check_reachable(machine, b["q"][0])
    out = _ratings(machine, b["q"], kind, standard)
    names = ("boom", "arm", "bucket")
    return DiggingForce(
        standard=standard,
        kind=kind,
        force=float(out[0][0]),
        limited_by=names[int(out[1][0])],
        q=b["q"][0].copy(),
        radius=float(out[3][0]),
        hydraulic_force=float(out[2][0]),
        cylinder_forces=out[4][0],
        pressure_ratios=out[5][0],
        direction=out[6][0],
    )


def max_digging_force(
    machine, *, kind: str = "bucket", standard: str = "ISO 6015", q=None, samples: int = 41
) -> DiggingForce:
    """The largest tool-force rating over the machine's joint ranges (:func:`joint_limits`).

    Parameters
    ----------
    machine : Machine
        A machine with hydraulics (boom, arm and bucket cylinders and relief pressures).
    kind : {"bucket", "arm"}
        Bucket-cylinder digging force or arm-cylinder crowd force (see :func:`digging_force`).
    standard : {"ISO 6015", "SAE J1179"}
        Tool point: the bucket lip (ISO 6015) or the tooth tips (SAE J1179).
    q : array_like, shape (n,), or None
        Joint angles [rad]. If given, only the working joint varies (bucket joint for "bucket", arm joint for
        "arm"); the other joints stay at q. Otherwise boom, arm and bucket all vary.
    samples : int
        Grid points per varying joint before a local refinement (golden-section on each).

    Returns
    -------
    DiggingForce
        The rating at the best pose found.
    """
    _check(kind, standard)
    hyd = machine.require_hydraulics()
    if not (isinstance(samples, int) and samples >= 3):
        raise InputError(f"`samples` must be an integer >= 3; got {samples!r}")
    k = machine.n - 3
    lim = hyd.stroke_limits
    w = k + (2 if kind == "bucket" else 1)
    if q is None:
        base = np.array([(lo + hi) / 2 for lo, hi in lim])
        if k == 1:
            base[0] = 0.0
        varying = [k, k + 1, k + 2]
    else:
        b, _, _ = joint_batches(machine, q=q)
        base = b["q"][0].copy()
        varying = [w]
    grids = [np.linspace(lim[j, 0], lim[j, 1], samples) for j in varying]
    mesh = np.meshgrid(*grids, indexing="ij")
    Q = np.tile(base, (mesh[0].size, 1))
    for j, g in zip(varying, mesh, strict=True):
        Q[:, j] = g.ravel()
    force = _ratings(machine, Q, kind, standard)[0]
    best = Q[int(np.nanargmax(force))].copy()
    # refine: cyclic golden-section searches along each varying joint
    for _ in range(3):
        for j in varying:
            step = (lim[j, 1] - lim[j, 0]) / (samples - 1)
            lo, hi = max(lim[j, 0], best[j] - step), min(lim[j, 1], best[j] + step)

            def value(x, j=j):
                qq = best.copy()
                qq[j] = x
                return _ratings(machine, qq[None], kind, standard)[0][0]

            cand = _argmax(value, lo, hi)
            if value(cand) >= value(best[j]):
                best[j] = cand
    return digging_force(machine, best, kind=kind, standard=standard)


def _max_moment_angle(machine, c, q):
    """The angle of joint k + c in its stroke range where |ds/dq| of cylinder c is largest."""
    k = machine.n - 3
    lo, hi = machine.hydraulics.stroke_limits[k + c]
    theta = np.linspace(lo, hi, 2001)
    Q = np.tile(q, (theta.size, 1))
    Q[:, k + c] = theta
    ds = np.abs(_kin(machine, Q)[1][:, c])
    i = int(np.argmax(ds))

    def val(x):
        qq = np.array(q, dtype=float)
        qq[k + c] = x
        return abs(_kin(machine, qq[None])[1][0, c])

    return _argmax(val, theta[max(i - 1, 0)], theta[min(i + 1, theta.size - 1)])


def positioned_digging_force(
    machine, *, kind: str = "bucket", standard: str = "ISO 6015", swing: float = 0.0
) -> DiggingForce:
    """The tool force with the bucket (and, for ``kind="arm"``, the arm) at the angle of its
    cylinder's largest output moment, as SAE J1179 secs. 3.3.1-3.3.2 position them; the boom
    (and for ``kind="bucket"`` the arm) take the angle where the rating is largest.

    Parameters
    ----------
    machine : Machine
        A machine with hydraulics (boom, arm and bucket cylinders and relief pressures).
    kind : {"bucket", "arm"}
        Bucket-cylinder digging force or arm-cylinder crowd force (see :func:`digging_force`).
    standard : {"ISO 6015", "SAE J1179"}
        Tool point: the bucket lip (ISO 6015) or the tooth tips (SAE J1179).
    swing : float
        Swing angle of a 4-joint machine [rad]; ignored by a 3-joint machine.

    Returns
    -------
    DiggingForce
        The rating at the positioned pose.
    """
    _check(kind, standard)
    hyd = machine.require_hydraulics()
    k = machine.n - 3
    q = hyd.stroke_limits.mean(axis=1)
    if k == 1:
        q[0] = swing
    q[k + 2] = _max_moment_angle(machine, 2, q)
    if kind == "arm":
        q[k + 1] = _max_moment_angle(machine, 1, q)
        free = [k]
    else:
        free = [k, k + 1]
    best = None
    for j in free:
        grid = np.linspace(*hyd.stroke_limits[j], 181)
        Q = np.tile(q, (grid.size, 1))
        Q[:, j] = grid
        force = _ratings(machine, Q, kind, standard)[0]
        q[j] = grid[int(np.argmax(force))]
        best = digging_force(machine, q, kind=kind, standard=standard)
    return best
