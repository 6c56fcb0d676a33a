"""The load at every pin of the front for any state and tip load: an FEA load case.

Model. The boom, arm and bucket are rigid bodies with their masses (Newton-Euler per body:
gravity, ``m a_com``, ``I alpha + omega x I omega``); the cylinders, the side link and the
connecting link are massless two-force members (axial force only). The tip load acts at the
tooth tip. Each cylinder's force follows from the machine's inverse dynamics by
``tau = (ds/dq) f`` (:func:`backhoe.hydraulics.cylinder_forces`); the pin balance of the
four-bar joint K (bucket cylinder + side link + connecting link) gives the two link forces; a
joint pin (boom foot, arm pin, bucket pivot) carries what is left of the body's balance, found
from the bucket inwards. A pin carries no moment about its own axis; for a 4-DOF machine the
joint pins also carry moments about the axes normal to the pin (zero for a planar load case).

Conventions (docs/design.md, "Pin loads"):

* a *connection* is a (pin, body) pair of :func:`backhoe.hydraulics.pins.pin_bodies` (the tooth
  tip excluded); its force is the force **the pin applies to that body** (so the two bodies of a
  pin get equal and opposite forces), its moment is about the pin centre;
* components in the base frame {0} and in the body's frame: a link's DH frame (base: the plane
  frame {k}; boom, arm, bucket: frames {k+1}, {k+2}, {k+3}); a member's frame has x along the
  member from its first pin to its second (cylinders cap -> rod, side link A -> K, connecting
  link K -> C) and z along the plane frame's z;
* member axial forces (``cylinder_force``, ``link_force``) are > 0 pushing the pins apart.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from backhoe.batching import joint_batches
from backhoe.dynamics.api import load_torque, torque_terms
from backhoe.errors import InputError, MachineFileError, short_repr
from backhoe.hydraulics.api import cylinder_forces
from backhoe.hydraulics.pins import pin_bodies, pin_positions, plane_to_base
from backhoe.kinematics.chain import frames
from backhoe.model.loads import ResistiveForce

__all__ = [
    "PinLoads",
    "BalanceResiduals",
    "PinLoadPeak",
    "CyclePinLoads",
    "pin_loads",
    "balance_residuals",
    "connections",
    "cycle_pin_loads",
    "rating_pin_loads",
]

RIGID = ("base", "boom", "arm", "bucket")
FRONT = ("boom", "arm", "bucket")
MEMBERS = ("boom_cylinder", "arm_cylinder", "bucket_cylinder", "side_link", "connecting_link")
_JOINT_PIN = {"boom": "boom_foot", "arm": "arm_pin", "bucket": "bucket_pivot"}
_MEMBER_PINS = {
    "boom_cylinder": ("boom_cylinder_cap", "boom_cylinder_rod"),
    "arm_cylinder": ("arm_cylinder_cap", "arm_cylinder_rod"),
    "bucket_cylinder": ("bucket_cylinder_cap", "four_bar_joint"),
    "side_link": ("side_link_pivot", "four_bar_joint"),
    "connecting_link": ("four_bar_joint", "bucket_link_pin"),
}
_MEMBER_OF_PIN = {
    pins[i]: m for m, pins in _MEMBER_PINS.items() for i in (0, 1) if pins[i] != "four_bar_joint"
}


def connections(machine) -> tuple[tuple[str, str], ...]:
    """The (pin, body) pairs pin loads are reported for, in :data:`PIN_NAMES` order.

    Parameters
    ----------
    machine : Machine
        A machine with hydraulics.

    Returns
    -------
    tuple of (str, str)
        (pin name, body name) for every body each pin joins, the tooth tip excluded.
    """
    bodies = pin_bodies(machine)
    if bodies["bucket_cylinder_cap"][0] != "arm":
        raise MachineFileError(
            f"machine '{machine.name}': pin loads need the bucket cylinder's cap end on the arm "
            f"(hydraulics.bucket.cap_end.body = 'arm'); got {bodies['bucket_cylinder_cap'][0]!r}"
        )
    return tuple((p, b) for p, bs in bodies.items() if p != "tooth_tip" for b in bs)


@dataclass(frozen=True)
class PinLoads:
    """Pin loads at N states (the leading N is absent for a single state).

    Attributes
    ----------
    connections : tuple of (str, str)
        The C (pin, body) pairs (:func:`connections`).
    force_base, force_body : ndarray, shape (N, C, 3)
        Force the pin applies to the body [N], in the base frame {0} / in the body's frame.
    moment_base, moment_body : ndarray, shape (N, C, 3)
        Moment the pin applies to the body about the pin centre [N m], same frames; zero about
        the pin axis, and zero altogether for a planar load case and the member pins.
    position : ndarray, shape (N, C, 3)
        Pin centre in the base frame {0} [m].
    cylinder_force : ndarray, shape (N, 3)
        Axial force of the (boom, arm, bucket) cylinder circuits [N], > 0 pushing.
    link_force : ndarray, shape (N, 2)
        Axial force of the side link and the connecting link [N], > 0 pushing (compression).
    """

    connections: tuple
    force_base: np.ndarray
    force_body: np.ndarray
    moment_base: np.ndarray
    moment_body: np.ndarray
    position: np.ndarray
    cylinder_force: np.ndarray
    link_force: np.ndarray

    @property
    def magnitude(self) -> np.ndarray:
        """|force| per connection, shape (N, C) [N]."""
        return np.linalg.norm(self.force_base, axis=-1)

    @property
    def moment_magnitude(self) -> np.ndarray:
        """|moment| per connection, shape (N, C) [N m]."""
        return np.linalg.norm(self.moment_base, axis=-1)

    def index(self, pin: str, body: str) -> int:
        """Column of the (pin, body) connection; InputError naming the known ones otherwise."""
        try:
            return self.connections.index((pin, body))
        except ValueError:
            known = ", ".join(f"{p}/{b}" for p, b in self.connections)
            raise InputError(
                f"no pin load for pin {pin!r} on body {body!r}; known: {known}"
            ) from None

    def columns(self) -> dict[str, np.ndarray]:
        """One column per connection x quantity x component, named with the unit [N] / [N m].

        Names read ``<pin>/<body>/<F|M><x|y|z>_<base|body> [unit]`` and ``.../F [N]`` for the
        magnitude; values (N,) or scalars for a single state.
        """
        out = {}
        for c, (pin, body) in enumerate(self.connections):
            stem = f"{pin}/{body}"
            out[f"{stem}/F [N]"] = self.magnitude[..., c]
            for sym, unit, arrays in (
                ("F", "N", (("base", self.force_base), ("body", self.force_body))),
                ("M", "N m", (("base", self.moment_base), ("body", self.moment_body))),
            ):
                for frame, arr in arrays:
                    for i, axis in enumerate("xyz"):
                        out[f"{stem}/{sym}{axis}_{frame} [{unit}]"] = arr[..., c, i]
        return out

    def as_rows(self) -> list[dict]:
        """One dict per state (column name -> float), for ``csv.DictWriter``."""
        cols = self.columns()
        n = np.atleast_1d(next(iter(cols.values()))).shape[0]
        arrays = {k: np.atleast_1d(v) for k, v in cols.items()}
        return [{k: float(v[i]) for k, v in arrays.items()} for i in range(n)]


@dataclass(frozen=True)
class BalanceResiduals:
    """Per body, how far its forces fail to balance, relative (see :func:`balance_residuals`).

    bodies : tuple of str; force, moment : ndarray, shape (N, B) [-].
    """

    bodies: tuple
    force: np.ndarray
    moment: np.ndarray


def _has_masses(machine) -> bool:
    return machine.has_mass_properties


def _tip_force(machine, q, load) -> np.ndarray:
    """The tip load as the force of the soil on the tooth tip, base frame (N, 3) [N]."""
    N = q.shape[0]
    if load is None:
        return np.zeros((N, 3))
    if isinstance(load, ResistiveForce):
        if load.form == "paper":
            raise InputError(
                "`load`: a ResistiveForce with form 'paper' is not a force at the tip; pin loads "
                "need form 'jacobian' or None"
            )
        plane = frames(machine, q)[:, machine.n - 3, :3, :2]
        return plane @ load.soil_force_in_plane(1.0)
    load_torque(machine, q, load)  # validates shape, finiteness and range
    return np.array(np.broadcast_to(np.asarray(load, dtype=float), (N, 3)))


def _motion(machine, T, qd, qdd):
    """omega, alpha (N, n, 3) [rad/s, rad/s^2] and the origin accelerations (N, n, 3) [m/s^2]
    of the bodies 1..n, base frame (a revolute joint's axis point moves with both bodies)."""
    N, n = qd.shape
    z, o = T[:, :-1, :3, 2], T[:, :, :3, 3]
    w, al, acc = (np.zeros((N, n, 3)) for _ in range(3))
    wi, ali, ai = (np.zeros((N, 3)) for _ in range(3))
    for i in range(n):
        ali = ali + z[:, i] * qdd[:, i, None] + np.cross(wi, z[:, i] * qd[:, i, None])
        wi = wi + z[:, i] * qd[:, i, None]
        r = o[:, i + 1] - o[:, i]
        ai = ai + np.cross(ali, r) + np.cross(wi, np.cross(wi, r))
        w[:, i], al[:, i], acc[:, i] = wi, ali, ai
    return w, al, acc


def _point_acc(acc_o, w, al, r):
    return acc_o + np.cross(al, r) + np.cross(w, np.cross(w, r))


def _body_wrenches(machine, T, qd, qdd, g, payload):
    """Per front body: (com (N, 3), m (a_com - g) (N, 3), I alpha + w x I w (N, 3)), base frame;
    a payload (N,) [kg] is a point mass at the bucket's payload centroid."""
    k = machine.n - 3
    w, al, acc = _motion(machine, T, qd, qdd)
    out = {}
    for j, name in enumerate(FRONT):
        b = k + j + 1  # body b has frame {b} and turns about joint b - 1
        R, o = T[:, b, :3, :3], T[:, b, :3, 3]
        c = o + R @ machine.com[b - 1]
        r = c - o
        a_c = _point_acc(acc[:, b - 1], w[:, b - 1], al[:, b - 1], r)
        force = machine.mass[b - 1] * (a_c - g)
        I_base = R @ machine.inertia[b - 1] @ R.transpose(0, 2, 1)
        wb, alb = w[:, b - 1], al[:, b - 1]
        Iw = np.einsum("nij,nj->ni", I_base, wb)
        couple = np.einsum("nij,nj->ni", I_base, alb) + np.cross(wb, Iw)
        if name == "bucket" and payload is not None:
            pc = o + R[:, :, :2] @ machine.require_bucket().payload_com
            a_p = _point_acc(acc[:, b - 1], wb, alb, pc - o)
            fp = payload[:, None] * (a_p - g)
            couple = couple + np.cross(pc - c, fp)  # moved to the com
            force = force + fp
        out[name] = (c, force, couple)
    return out


def _check_massless(machine, qd, qdd, gravity, payload):
    if _has_masses(machine):
        return
    moving = np.any(qd != 0) or np.any(qdd != 0)
    if gravity or moving or payload is not None:
        what = "gravity=True" if gravity else "nonzero qd/qdd" if moving else "a payload"
        raise InputError(
            f"machine '{machine.name}' has no mass properties: pin loads with {what} need the "
            "links' masses and inertias; give gravity=False and qd = qdd = 0 (statics of the "
            "tip load) or add masses to the machine file"
        )


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _four_bar(P, f_bucket):
    """Side and connecting link forces (N,), > 0 pushing, from the balance of pin K."""
    u_ak = _unit(P["four_bar_joint"] - P["side_link_pivot"])
    u_ck = _unit(P["four_bar_joint"] - P["bucket_link_pin"])
    u_dk = _unit(P["four_bar_joint"] - P["bucket_cylinder_cap"])
    A = np.stack([u_ak, u_ck], axis=-1)  # columns: directions of the link forces on K
    toggle = np.abs(np.linalg.det(A)) < 1e-9
    if np.any(toggle):
        bad = int(np.flatnonzero(toggle)[0])
        raise InputError(
            f"`q` row {bad}: the side link and the connecting link are in line (the bucket "
            "four-bar at its toggle), so pin K's balance has no unique solution there"
        )
    t = np.linalg.solve(A, -(f_bucket[:, None] * u_dk)[..., None])[..., 0]
    return t, u_ak, u_ck, u_dk


def _member_forces(machine, P, f, t, u):
    """In-plane (N, 2) force each pin applies to each body it joins: {(pin, body): force}."""
    cyl = machine.hydraulics.cylinders
    F = {}
    for j, name in enumerate(("boom", "arm")):
        cap, rod = f"{name}_cylinder_cap", f"{name}_cylinder_rod"
        e = _unit(P[rod] - P[cap])
        F[(rod, cyl[j].rod_body)] = f[:, j, None] * e  # the cylinder pushes its ends apart
        F[(cap, cyl[j].cap_body)] = -f[:, j, None] * e
    u_ak, u_ck, u_dk = u
    F[("bucket_cylinder_cap", "arm")] = -f[:, 2, None] * u_dk
    F[("side_link_pivot", "arm")] = -t[:, 0, None] * u_ak
    F[("bucket_link_pin", "bucket")] = -t[:, 1, None] * u_ck
    out = dict(F)
    for (pin, _), v in F.items():  # the pin applies the opposite force to the member
        out[(pin, _MEMBER_OF_PIN[pin])] = -v
    out[("four_bar_joint", "side_link")] = -t[:, 0, None] * u_ak
    out[("four_bar_joint", "connecting_link")] = -t[:, 1, None] * u_ck
    out[("four_bar_joint", "bucket_cylinder")] = -f[:, 2, None] * u_dk
    return out


def _joint_pins(machine, T, P3, member3, wrench, tip, F_tip):
    """Force and moment (about the pin) the joint pin applies to each front body, base frame."""
    k = machine.n - 3
    out = {}
    f_next = m_next = p_next = None
    for j in (2, 1, 0):
        name = FRONT[j]
        p = P3[_JOINT_PIN[name]]
        c, fr, couple = wrench[name]
        force, moment = fr.copy(), np.cross(c - p, fr) + couple
        for (pin, body), fm in member3.items():
            if body == name:
                force -= fm
                moment -= np.cross(P3[pin] - p, fm)
        if name == "bucket":
            force -= F_tip
            moment -= np.cross(tip - p, F_tip)
        else:
            force += f_next
            moment += m_next + np.cross(p_next - p, f_next)
        axis = T[:, k + j, :3, 2]
        moment -= axis * np.einsum("ni,ni->n", axis, moment)[:, None]  # no moment about the pin
        out[name] = (force, moment)
        f_next, m_next, p_next = force, moment, p
    return out


def _body_frames(machine, T, P, conns):
    """Rotation body frame -> base frame per connection, (N, C, 3, 3)."""
    k = machine.n - 3
    Rk = T[:, k, :3, :3]
    R = np.empty((T.shape[0], len(conns), 3, 3))
    for c, (_, body) in enumerate(conns):
        if body in RIGID:
            R[:, c] = T[:, k + RIGID.index(body), :3, :3]
            continue
        first, second = _MEMBER_PINS[body]
        x2 = _unit(P[second] - P[first])
        x = Rk[:, :, :2] @ x2[..., None]
        z = Rk[:, :, 2:3]
        R[:, c] = np.concatenate([x, np.cross(z[..., 0], x[..., 0])[..., None], z], axis=-1)
    return R


def _solve(machine, q, qd, qdd, F_tip, gravity, tau, payload, point=None):
    conns = connections(machine)
    N = q.shape[0]
    k = machine.n - 3
    T = frames(machine, q)
    P = pin_positions(machine, q)
    if not np.all(np.isfinite(P["four_bar_joint"])):
        bad = int(np.flatnonzero(~np.all(np.isfinite(P["four_bar_joint"]), axis=1))[0])
        raise InputError(
            f"`q` row {bad} = {np.degrees(q[bad]).round(4).tolist()} deg: the bucket four-bar "
            "cannot assemble there"
        )
    P3 = {name: plane_to_base(machine, q, xy) for name, xy in P.items()}
    f = cylinder_forces(machine, q, tau)
    t, *u = _four_bar(P, f[:, 2])
    lift = T[:, k, :3, :2]
    member3 = {
        key: np.einsum("nij,nj->ni", lift, v)
        for key, v in _member_forces(machine, P, f, t, u).items()
    }
    g = machine.gravity if gravity else np.zeros(3)
    if _has_masses(machine):
        wrench = _body_wrenches(machine, T, qd, qdd, g, payload)
    else:
        zero = np.zeros((N, 3))
        wrench = {name: (zero, zero, zero) for name in FRONT}
    point = T[:, -1, :3, 3] if point is None else point
    joints = _joint_pins(machine, T, P3, member3, wrench, point, F_tip)
    force = np.zeros((N, len(conns), 3))
    moment = np.zeros_like(force)
    for c, (pin, body) in enumerate(conns):
        if (pin, body) in member3:
            force[:, c] = member3[(pin, body)]
            continue
        front = next(n for n, p in _JOINT_PIN.items() if p == pin)
        sign = 1.0 if body == front else -1.0  # the pin applies the opposite to the parent
        force[:, c], moment[:, c] = sign * joints[front][0], sign * joints[front][1]
    R = _body_frames(machine, T, P, conns)
    to_body = lambda v: np.einsum("ncji,ncj->nci", R, v)  # noqa: E731
    position = np.stack([P3[pin] for pin, _ in conns], axis=1)
    return PinLoads(conns, force, to_body(force), moment, to_body(moment), position, f, t), wrench


def _tau(machine, q, qd, qdd, load, gravity):
    if not _has_masses(machine):
        return load_torque(machine, q, load)
    terms = torque_terms(machine, q, qd, qdd, load=load)
    return terms.inertia + terms.coriolis + terms.load + (terms.gravity if gravity else 0.0)


def _load_point(machine, T, load_point):
    """The tip load's point in the base frame (N, 3) [m], from (x, y) in the bucket's frame."""
    try:
        p = np.asarray(load_point, dtype=float)
    except (TypeError, ValueError):
        p = np.full(3, np.nan)
    if p.shape != (2,) or not np.all(np.isfinite(p)) or np.any(np.abs(p) > 100.0):
        raise InputError(
            "`load_point` must be (x, y) [m] in the bucket's DH frame, finite and within 100 m; "
            f"got {short_repr(load_point)}"
        )
    return T[:, -1, :3, :2] @ p + T[:, -1, :3, 3]


def _case(machine, q, qd, qdd, load, gravity, load_point):
    """Validated batches, the tip force and its point, and the pin loads with body wrenches."""
    machine.require_hydraulics()
    zero = np.zeros(machine.n)
    b, single, _ = joint_batches(
        machine, q=q, qd=zero if qd is None else qd, qdd=zero if qdd is None else qdd
    )
    q_, qd_, qdd_ = b["q"], b["qd"], b["qdd"]
    F_tip = _tip_force(machine, q_, load)
    _check_massless(machine, qd_, qdd_, gravity, None)
    tau = _tau(machine, q_, qd_, qdd_, None if load is None else F_tip, gravity)
    T = frames(machine, q_)
    point = T[:, -1, :3, 3]
    if load_point is not None:
        point = _load_point(machine, T, load_point)
        # the force moved from the tip to `point` adds a couple (point - tip) x F on the bucket,
        # which every joint's actuator balances: -z_j . couple
        couple = np.cross(point - T[:, -1, :3, 3], F_tip)
        tau = tau - np.einsum("nji,ni->nj", T[:, :-1, :3, 2], couple)
    loads, wrench = _solve(machine, q_, qd_, qdd_, F_tip, gravity, tau, None, point)
    return loads, wrench, F_tip, point, single


def pin_loads(
    machine, q, *, qd=None, qdd=None, load=None, gravity: bool = True, load_point=None
) -> PinLoads:
    """The force (and moment) every pin applies to each body it joins, at N states.

    Parameters
    ----------
    machine : Machine
        A machine with hydraulics (cylinders and the bucket four-bar).
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad].
    qd : array_like, shape (n,) or (N, n), or None
        Joint rates [rad/s]; None for zero.
    qdd : array_like, shape (n,) or (N, n), or None
        Joint accelerations [rad/s^2]; None for zero.
    load : ResistiveForce, array_like of shape (3,) or (N, 3), or None
        Tip load: a :class:`~backhoe.ResistiveForce` (physical form), or the force of the soil on
        the tooth tip in the base frame [N]; None for none.
    gravity : bool
        Include the links' weight (the machine's gravity vector); False for statics of the tip
        load alone (all a machine without mass properties allows, with qd = qdd = 0).
    load_point : array_like, shape (2,), or None
        Where the tip load acts, (x, y) [m] in the bucket's DH frame (origin at the tooth tip,
        x from the bucket pivot to the tip): ``(-tooth_length, 0)`` is the lip; None for the
        tooth tip.

    Returns
    -------
    PinLoads
        Arrays (N, C, 3) [N, N m] per (pin, body) connection, or (C, 3) for a single state.
    """
    loads, _, _, _, single = _case(machine, q, qd, qdd, load, gravity, load_point)
    return _squeeze(loads) if single else loads


def _squeeze(loads: PinLoads) -> PinLoads:
    fields = {k: getattr(loads, k) for k in loads.__dataclass_fields__}
    return PinLoads(**{k: v if k == "connections" else v[0] for k, v in fields.items()})


def _residuals(machine, loads: PinLoads, wrench, F_tip, tip):
    """Relative force and moment sums of each front body and member, (N, B) each."""
    bodies = FRONT + MEMBERS
    N = loads.force_base.shape[0]
    scale_f = np.max(loads.magnitude, axis=1)
    sum_f = {b: np.zeros((N, 3)) for b in bodies}
    sum_m = {b: np.zeros((N, 3)) for b in bodies}
    for c, (_, body) in enumerate(loads.connections):
        if body not in sum_f:
            continue
        r = loads.position[:, c]
        sum_f[body] += loads.force_base[:, c]
        sum_m[body] += np.cross(r, loads.force_base[:, c]) + loads.moment_base[:, c]
    for name in FRONT:
        c, fr, couple = wrench[name]
        sum_f[name] -= fr
        sum_m[name] -= np.cross(c, fr) + couple
        scale_f = np.maximum(scale_f, np.linalg.norm(fr, axis=1))
    sum_f["bucket"] += F_tip
    sum_m["bucket"] += np.cross(tip, F_tip)
    scale_f = np.maximum(np.maximum(scale_f, np.linalg.norm(F_tip, axis=1)), 1e-300)
    reach = np.max(np.linalg.norm(loads.position - loads.position[:, :1], axis=-1), axis=1)
    rel = lambda s, d: np.stack([np.linalg.norm(s[b], axis=1) for b in bodies], 1) / d[:, None]  # noqa: E731
    return BalanceResiduals(bodies, rel(sum_f, scale_f), rel(sum_m, scale_f * reach))


def balance_residuals(
    machine, q, *, qd=None, qdd=None, load=None, gravity: bool = True, load_point=None
) -> BalanceResiduals:
    """Each body's force and moment sums with all its pin loads, gravity, inertia and tip load.

    The force residual is |sum F| over the largest force of the state (pin, inertial-plus-weight
    or tip load); the moment residual is |sum M about the origin| over that force times the
    largest pin distance from the boom foot. Bodies: boom, arm, bucket and the five members.

    Parameters
    ----------
    machine : Machine
        A machine with hydraulics.
    q : array_like, shape (n,) or (N, n)
        Joint angles [rad].
    qd : array_like, shape (n,) or (N, n), or None
        Joint rates [rad/s]; None for zero.
    qdd : array_like, shape (n,) or (N, n), or None
        Joint accelerations [rad/s^2]; None for zero.
    load : ResistiveForce, array_like of shape (3,) or (N, 3), or None
        Tip load, as for :func:`pin_loads` (a force in the base frame [N]).
    gravity : bool
        Include the links' weight.
    load_point : array_like, shape (2,), or None
        Where the tip load acts, (x, y) [m] in the bucket's DH frame; None for the tooth tip.

    Returns
    -------
    BalanceResiduals
        ``force`` and ``moment``, each shape (N, 8) [-], columns in ``bodies`` order.
    """
    loads, wrench, F_tip, point, _ = _case(machine, q, qd, qdd, load, gravity, load_point)
    return _residuals(machine, loads, wrench, F_tip, point)


def rating_pin_loads(machine, rating) -> PinLoads:
    """Pin loads at a tool-force rating: its pose, its tool force as the load at its tool point
    (the lip for ISO 6015, the tooth tips for SAE J1179), gravity as the rating has it.

    Parameters
    ----------
    machine : Machine
        The machine the rating is for.
    rating : DiggingForce
        A rating of :func:`backhoe.digging_force`, :func:`backhoe.max_digging_force` or
        :func:`backhoe.positioned_digging_force`.

    Returns
    -------
    PinLoads
        Arrays (C, 3) [N, N m] per (pin, body) connection at the rating's pose.
    """
    hyd = machine.require_hydraulics()
    q = np.asarray(rating.q, dtype=float)
    plane = frames(machine, q[None])[0, machine.n - 3, :3, :2]
    soil_on_bucket = plane @ (-rating.force * np.asarray(rating.direction, dtype=float))
    lip = -hyd.tooth_length if rating.standard == "ISO 6015" else 0.0
    return pin_loads(
        machine, q, load=soil_on_bucket, gravity=bool(rating.gravity), load_point=(lip, 0.0)
    )


@dataclass(frozen=True)
class PinLoadPeak:
    """The largest load of one (pin, body) connection over a cycle.

    Attributes: pin, body; force [N] (magnitude); t [s]; force_base, force_body (3,) [N];
    moment [N m] (magnitude at that instant); q (n,) [rad], the pose then.
    """

    pin: str
    body: str
    force: float
    t: float
    force_base: np.ndarray
    force_body: np.ndarray
    moment: float
    q: np.ndarray

    def as_dict(self) -> dict:
        """JSON-ready: SI, the pose in degrees (``q_deg``)."""
        return {
            "pin": self.pin,
            "body": self.body,
            "force_n": self.force,
            "t_s": self.t,
            "force_base_n": self.force_base.tolist(),
            "force_body_n": self.force_body.tolist(),
            "moment_n_m": self.moment,
            "q_deg": np.degrees(self.q).tolist(),
        }


@dataclass(frozen=True)
class CyclePinLoads:
    """Pin loads along a cycle: t (N,) [s], q (N, n) [rad], loads (:class:`PinLoads`,
    time-major), peaks (one :class:`PinLoadPeak` per connection) and residuals
    (:class:`BalanceResiduals`, (N, 8))."""

    t: np.ndarray
    q: np.ndarray
    loads: PinLoads
    peaks: tuple
    residuals: BalanceResiduals

    def pin_peaks(self) -> dict[str, PinLoadPeak]:
        """Per pin, the peak of the body that sees the largest force (pin order)."""
        out: dict[str, PinLoadPeak] = {}
        for p in self.peaks:
            if p.pin not in out or p.force > out[p.pin].force:
                out[p.pin] = p
        return out


def cycle_pin_loads(machine, result) -> CyclePinLoads:
    """Every pin's load along an analysed cycle and each connection's peak.

    The tip load is the cycle's soil force on the tip, the soil carried in the bucket (a soil
    model's payload) a point mass at the bucket's payload centroid, the cylinder forces those
    of the cycle's joint torques, gravity on: as :func:`backhoe.analyze_cycle` computes them.

    Parameters
    ----------
    machine : Machine
        The machine the cycle was analysed for (with hydraulics and mass properties).
    result : CycleResult
        :func:`backhoe.analyze_cycle`'s result (physical conventions).

    Returns
    -------
    CyclePinLoads
        ``loads`` arrays (N, C, 3) [N, N m] over the cycle's N samples, and one peak per
        connection.
    """
    traj = result.trajectory
    b, _, _ = joint_batches(machine, q=traj.q, qd=traj.qd, qdd=traj.qdd)
    q, qd, qdd = b["q"], b["qd"], b["qdd"]
    F_tip = _tip_force(machine, q, result.soil_force)
    soil = getattr(result, "soil", None)
    payload = None if soil is None else np.asarray(soil.payload_mass, dtype=float)
    _check_massless(machine, qd, qdd, True, payload)
    loads, wrench = _solve(machine, q, qd, qdd, F_tip, True, result.terms.tau, payload)
    residuals = _residuals(machine, loads, wrench, F_tip, frames(machine, q)[:, -1, :3, 3])
    mag, mom = loads.magnitude, loads.moment_magnitude
    peaks = []
    for c, (pin, body) in enumerate(loads.connections):
        i = int(np.argmax(mag[:, c]))
        peaks.append(
            PinLoadPeak(
                pin,
                body,
                float(mag[i, c]),
                float(traj.t[i]),
                loads.force_base[i, c],
                loads.force_body[i, c],
                float(mom[i, c]),
                q[i],
            )
        )
    return CyclePinLoads(np.asarray(traj.t, dtype=float), q, loads, tuple(peaks), residuals)
