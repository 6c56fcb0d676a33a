"""The working range of the tooth tip over the cylinders' strokes (ISO 7135, SAE J1193).

Over the joint box the strokes allow (:func:`backhoe.hydraulics.api.joint_limits`; each
cylinder drives one joint, so the reachable poses are exactly that box) this module gives

* the hoe dimensions of ISO 7135:2009 (hydraulic excavators, terminology and commercial
  specifications) and SAE J1193 (nomenclature and dimensions for hydraulic excavators), each
  with the pose that gives it, found on a grid and refined with ``scipy.optimize``;
* the envelope of the tooth tip: the outer boundary of the reachable set as a closed polygon.

Definitions used (our reading of ISO 7135:2009 and SAE J1193; heights from the ground
reference plane, radii from the swing axis):

======================== =========================================================================
maximum digging reach    largest horizontal distance from the swing axis to the tooth tip
reach at ground level    the same with the tooth tip on the ground reference plane
maximum digging depth    lowest tooth-tip point below the ground (SAE J1193 "AC")
vertical-wall depth      lowest tooth-tip point with the arm vertical, bucket pivot below the arm
                         pin, so the tip cuts a vertical wall (SAE J1193 "AF")
maximum cutting height   highest tooth-tip point above the ground
maximum dump height      highest tooth-tip point with the bucket dumped, its pivot-to-tip line
                         pointing straight down (as data sheets draw the dump pose)
minimum front swing      smallest, over the poses with every pin at or above the ground, of the
radius                   largest horizontal distance from the swing axis to a pin of the front
======================== =========================================================================

The front swing radius sees only the pins (the links and cylinders are drawn as straight lines
between pins, whose farthest points are pins); plates and the bucket's shell outside the pin
lines add to it. Without a ``[carrier]`` reaches are measured from the boom foot pin and heights
from its level, and the two dimensions that need the ground or the swing axis (reach at ground
level, front swing radius) are missing, saying so.

Points are (x, y) [m] in the plane frame {k} (origin at the boom foot pin, x forward, y up; the
swing at 0 for a 4-DOF machine). Why the envelope is exact: the boundary of the image of a box
under the tip map lies on the images of its edges and of the points where the map, restricted to
the box or to one of its faces, loses rank (Whitney's stratified critical set). For the planar
boom-arm-bucket chain every such set is a curve on which one joint moves and the other two are at
a stroke end or at an angle where three of (boom foot, arm pin, bucket pivot, tip) are collinear:
circular arcs. The outline is the outer face of their arrangement.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from backhoe.errors import InputError
from backhoe.hydraulics.api import joint_limits
from backhoe.hydraulics.pins import PIN_NAMES, pin_positions
from backhoe.kinematics.chain import frames

__all__ = ["DIMENSIONS", "RangeDimension", "WorkingRange", "working_range"]

STANDARD = "ISO 7135:2009 / SAE J1193"

# key -> (label, letter on the figure)
DIMENSIONS = {
    "max_digging_reach": ("maximum digging reach", "A"),
    "reach_at_ground": ("reach at ground level", "B"),
    "max_digging_depth": ("maximum digging depth", "C"),
    "max_vertical_wall_depth": ("maximum vertical-wall digging depth", "D"),
    "max_cutting_height": ("maximum cutting height", "E"),
    "max_dump_height": ("maximum dump height", "F"),
    "min_front_swing_radius": ("minimum front swing radius", "G"),
}
_NEEDS_CARRIER = ("reach_at_ground", "min_front_swing_radius")
_GRID = 41  # points per joint of the search grid
_STARTS = 6  # grid optima refined
_TOL = 1e-9  # m, constraint tolerance and node merging


@dataclass(frozen=True)
class RangeDimension:
    """One working-range dimension.

    Attributes
    ----------
    key, label, letter : str
        Key of :data:`DIMENSIONS`, its name and its letter on the figure.
    value : float or None
        The dimension [m] (depths positive below the reference); None when it needs a carrier.
    q : ndarray, shape (n,) or None
        The pose that gives it [rad].
    point : ndarray, shape (2,) or None
        The point measured, (x, y) [m] in the plane frame {k}.
    point_name : str
        Which point that is ("tooth_tip" or the pin that sets the front swing radius).
    note : str
        Why it is missing, or empty.
    """

    key: str
    label: str
    letter: str
    value: float | None
    q: np.ndarray | None
    point: np.ndarray | None
    point_name: str = "tooth_tip"
    note: str = ""

    def as_dict(self) -> dict:
        """JSON-ready: value [m], q [rad] and q_deg [deg], point [m]."""
        found = self.value is not None
        return {
            "label": self.label,
            "letter": self.letter,
            "value": float(self.value) if found else None,
            "q": [float(x) for x in self.q] if found else None,
            "q_deg": [float(np.degrees(x)) for x in self.q] if found else None,
            "point": [float(x) for x in self.point] if found else None,
            "point_name": self.point_name,
            "note": self.note,
        }


@dataclass(frozen=True)
class WorkingRange:
    """The ISO 7135 dimensions and the tooth tip's envelope of one machine.

    Attributes
    ----------
    machine : str
        Machine name.
    has_carrier : bool
        Whether reaches and heights are from the swing axis and the ground (else the boom foot).
    origin : ndarray, shape (2,)
        (swing axis x, ground y) or (0, 0) [m] in the plane frame {k}: what the dimensions are
        measured from.
    dimensions : dict of str to RangeDimension
        By the keys of :data:`DIMENSIONS`.
    outline : ndarray, shape (M, 2)
        The envelope, counter-clockwise, not closed (first vertex not repeated) [m], plane {k}.
    outline_q : ndarray, shape (M, n)
        A pose [rad] inside the strokes that puts the tooth tip at each outline vertex.
    q_limits : ndarray, shape (n, 2)
        The joint box searched (``joint_limits``) [rad].
    """

    machine: str
    has_carrier: bool
    origin: np.ndarray
    dimensions: dict
    outline: np.ndarray = field(repr=False)
    outline_q: np.ndarray = field(repr=False)
    q_limits: np.ndarray = field(repr=False)

    @property
    def measured_from(self) -> dict:
        """What reaches and heights are measured from."""
        if self.has_carrier:
            return {"reach": "swing axis", "height": "ground"}
        return {"reach": "boom foot pin (no [carrier])", "height": "boom foot pin (no [carrier])"}

    def as_dict(self, *, outline: bool = False) -> dict:
        """JSON-ready dict with units.

        Parameters
        ----------
        outline : bool
            Also give the envelope's vertices (x, y) [m] in the plane frame {k}.

        Returns
        -------
        dict
            standard, machine, measured_from, origin [m], dimensions (each
            :meth:`RangeDimension.as_dict`), q_limits_deg, units (and outline).
        """
        out = {
            "standard": STANDARD,
            "machine": self.machine,
            "has_carrier": self.has_carrier,
            "measured_from": self.measured_from,
            "origin": [float(x) for x in self.origin],
            "dimensions": {k: d.as_dict() for k, d in self.dimensions.items()},
            "q_limits_deg": np.degrees(self.q_limits).tolist(),
            "units": {"value": "m", "point": "m (plane frame {k})", "origin": "m", "q": "rad",
                      "q_deg": "deg", "outline": "m (plane frame {k})"},
        }  # fmt: skip
        if outline:
            out["outline"] = self.outline.tolist()
        return out


# --- the planar chain ----------------------------------------------------------------------


@dataclass(frozen=True)
class _Chain:
    k: int  # index of the boom joint
    n: int
    a: np.ndarray  # (3,) link lengths [m]
    off: np.ndarray  # (3,) theta offsets [rad]
    lim: np.ndarray  # (3, 2) planar joint box [rad]

    def points(self, th):
        """Arm pin, bucket pivot, tip, each (..., 2), for planar angles th (..., 3) [rad]."""
        phi = np.cumsum(th + self.off, axis=-1)
        e = np.stack([np.cos(phi), np.sin(phi)], -1) * self.a[:, None]
        p1 = e[..., 0, :]
        p2 = p1 + e[..., 1, :]
        return p1, p2, p2 + e[..., 2, :]

    def tip(self, th):
        return self.points(th)[2]

    def full(self, th):
        """Planar angles (..., 3) -> joint vectors (..., n), the swing at 0."""
        th = np.asarray(th, dtype=float)
        q = np.zeros(th.shape[:-1] + (self.n,))
        q[..., self.k :] = th
        return q

    def inside(self, j, values):
        """Angles equivalent (mod 2 pi) to `values` [rad] that lie in joint j's range."""
        lo, hi = self.lim[j]
        out = []
        for v in np.atleast_1d(values):
            first = v + 2 * np.pi * np.ceil((lo - v) / (2 * np.pi))
            out.extend(x for x in np.arange(first, hi + 1e-12, 2 * np.pi) if lo <= x <= hi)
        return sorted(set(float(x) for x in out))


def _chain(machine) -> _Chain:
    k = machine.n - 3
    _check_upright(machine, k)
    return _Chain(
        k, machine.n, np.asarray(machine.a[k:], float), np.asarray(machine.theta_offset[k:], float),
        np.asarray(joint_limits(machine)[k:], float),
    )  # fmt: skip


def _check_upright(machine, k) -> None:
    """Heights are along +y of the plane frame {k}: gravity must point along its -y."""
    g = np.asarray(machine.gravity, dtype=float)
    R = frames(machine, np.zeros((1, machine.n)))[0, k, :3, :3]
    norm = float(np.linalg.norm(g))
    up = R.T @ (-g / norm) if norm > 0 else np.zeros(3)
    if not np.allclose(up, [0.0, 1.0, 0.0], atol=1e-9):
        raise InputError(
            f"machine '{machine.name}': the working range needs gravity along -y of the digging "
            f"plane frame {{{k}}} (y up); gravity {np.round(g, 6).tolist()} m/s^2 gives up = "
            f"{np.round(up, 6).tolist()} there"
        )


def _grid(lim, count=_GRID):
    axes = [np.linspace(lo, hi, count) for lo, hi in lim]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(lim))


# --- optimisation ---------------------------------------------------------------------------


def _refine(value, grid, bounds, constraints=()):
    """Maximise value(x) (vectorised over rows) over the box `bounds`: the best grid points,
    each refined by a local solver; returns (x, value) of the best feasible result, or
    (None, None) when none is feasible."""
    from scipy.optimize import minimize  # 0.4-0.6 s import: deferred

    def feasible(x):
        return all(
            np.all(c["fun"](x) >= -_TOL)
            if c["type"] == "ineq"
            else np.all(abs(c["fun"](x)) <= _TOL)
            for c in constraints
        )

    vals = value(grid)
    ok = np.isfinite(vals)
    order = np.flatnonzero(ok)[np.argsort(-vals[ok])][:_STARTS]
    best_x, best_v = None, -np.inf
    method = "SLSQP" if constraints else "L-BFGS-B"
    options = {"maxiter": 500, "ftol": 1e-15} | ({} if constraints else {"gtol": 1e-12})
    for i in order:
        res = minimize(
            lambda x: -float(value(x[None])[0]), grid[i], method=method, bounds=bounds,
            constraints=constraints, options=options,
        )  # fmt: skip
        for x in (np.clip(res.x, bounds[:, 0], bounds[:, 1]), grid[i]):
            v = float(value(x[None])[0])
            if feasible(x) and v > best_v:
                best_x, best_v = x, v
    return (None, None) if best_x is None else (best_x, best_v)


def _dimension(key, value, q, point, point_name="tooth_tip", note=""):
    label, letter = DIMENSIONS[key]
    return RangeDimension(key, label, letter, value, q, point, point_name, note)


def _missing(key, machine):
    note = (
        f"needs a [carrier] (swing axis and ground); machine '{machine.name}' has none"
        if key in _NEEDS_CARRIER
        else "no pose inside the strokes meets the definition"
    )
    return _dimension(key, None, None, None, note=note)


def _tip_extreme(ch, key, sign_x, sign_y, origin):
    """max of sign_x (x - x0) + sign_y (y - y0) of the tip over the box."""

    def value(th):
        t = ch.tip(th)
        return sign_x * (t[:, 0] - origin[0]) + sign_y * (t[:, 1] - origin[1])

    th, v = _refine(value, _grid(ch.lim), ch.lim)
    return _dimension(key, v, ch.full(th), ch.tip(th))


def _reach_at_ground(ch, origin):
    y0 = origin[1]
    grid = _grid(ch.lim)
    tips = ch.tip(grid)
    band = 4 * np.abs(np.diff(ch.lim, axis=1)).max() / (_GRID - 1) * ch.a.sum()
    near = grid[np.abs(tips[:, 1] - y0) < band]
    on_ground = {"type": "eq", "fun": lambda x: float(ch.tip(x)[1] - y0)}
    th, v = _refine(lambda t: ch.tip(t)[:, 0] - origin[0], near, ch.lim, (on_ground,))
    if th is None:
        return None
    return _dimension("reach_at_ground", v, ch.full(th), ch.tip(th))


def _absolute(ch, key, j, phi, origin, sign):
    """Best of sign (y_tip - y0) with link j (1 arm, 2 bucket) at the absolute angle phi [rad]:
    q_j = shift - (q_0 + ... + q_{j-1}) for each whole-turn shift that meets its range."""
    c = phi - ch.off[: j + 1].sum()
    lo, hi = ch.lim[j]
    free = ch.lim[:j]
    low_sum, high_sum = free[:, 0].sum(), free[:, 1].sum()
    best = None
    for m in range(-4, 5):
        shift = c + 2 * np.pi * m
        if shift - high_sum > hi or shift - low_sum < lo:
            continue

        def planar(x, shift=shift):
            th = np.empty((x.shape[0], 3))
            th[:, :j], th[:, j] = x[:, :j], shift - x[:, :j].sum(1)
            th[:, j + 1 :] = x[:, j:]
            return th

        def value(x, planar=planar):
            return sign * (ch.tip(planar(x))[:, 1] - origin[1])

        def within(x, shift=shift):  # >= 0 inside the range of joint j
            qj = shift - x[:j].sum()
            return np.array([qj - lo, hi - qj])

        bounds = np.delete(ch.lim, j, axis=0)
        grid = _grid(bounds, 2 * _GRID)
        qj = planar(grid)[:, j]
        grid = grid[(qj >= lo) & (qj <= hi)]
        if not len(grid):
            continue
        x, v = _refine(value, grid, bounds, ({"type": "ineq", "fun": within},))
        if x is not None and (best is None or v > best[1]):
            best = (planar(x[None])[0], v)
    if best is None:
        return None
    return _dimension(key, best[1], ch.full(best[0]), ch.tip(best[0]))


def _front_swing_radius(machine, ch, origin):
    """min over poses (every pin at or above the ground) of max |x_pin - x_axis|."""
    x0, y0 = origin

    def pins(th):
        p = pin_positions(machine, ch.full(th))
        return np.stack([p[name] for name in PIN_NAMES], 1)  # (N, P, 2)

    grid = _grid(ch.lim, 25)
    P = pins(grid)
    radius = np.abs(P[..., 0] - x0).max(1)
    radius[(P[..., 1] < y0 - _TOL).any(1) | ~np.isfinite(radius)] = np.inf
    if not np.isfinite(radius.min()):
        return None
    from scipy.optimize import minimize  # 0.4-0.6 s import: deferred

    def gaps(z):  # >= 0: t above every pin's |x - x0|; every pin above the ground
        p = pins(z[None, :3])[0]
        return np.concatenate([z[3] - (p[:, 0] - x0), z[3] + (p[:, 0] - x0), p[:, 1] - y0])

    bounds = np.vstack([ch.lim, [[0.0, np.inf]]])
    best = None
    for i in np.argsort(radius)[:_STARTS]:
        z0 = np.append(grid[i], radius[i])
        res = minimize(lambda z: z[3], z0, method="SLSQP", bounds=bounds,
                       constraints=({"type": "ineq", "fun": gaps},),
                       options={"maxiter": 500, "ftol": 1e-14})  # fmt: skip
        for z in (res.x, z0):
            z = np.append(np.clip(z[:3], ch.lim[:, 0], ch.lim[:, 1]), 0.0)
            p = pins(z[None, :3])[0]
            if np.all(p[:, 1] >= y0 - _TOL):
                r = float(np.abs(p[:, 0] - x0).max())
                if best is None or r < best[1]:
                    best = (z[:3], r, PIN_NAMES[int(np.argmax(np.abs(p[:, 0] - x0)))], p)
    th, r, name, p = best
    return _dimension("min_front_swing_radius", r, ch.full(th), p[PIN_NAMES.index(name)], name)


# --- the envelope ----------------------------------------------------------------------------


def _special(ch):
    """Angles where three of (boom foot, arm pin, bucket pivot, tip) line up.

    s2, s3: arm resp. bucket aligned with the previous link; q3_star(q2): tip on the line boom
    foot -> bucket pivot; q2_star(q3): tip on the boom's line. Each mod pi, in the joint range.
    """
    a1, a2, a3 = ch.a
    o1, o2, o3 = ch.off
    s2 = ch.inside(1, [-o2, np.pi - o2])
    s3 = ch.inside(2, [-o3, np.pi - o3])

    def q3_star(q2):
        psi = np.arctan2(a2 * np.sin(q2 + o2), a1 + a2 * np.cos(q2 + o2))
        base = psi - (q2 + o2) - o3
        return ch.inside(2, [base, base + np.pi])

    def q2_star(q3):
        base = -o2 - np.arctan2(a3 * np.sin(q3 + o3), a2 + a3 * np.cos(q3 + o3))
        return ch.inside(1, [base, base + np.pi])

    return s2, s3, q3_star, q2_star


def _candidate_curves(ch, samples):
    """[(free joint j, fixed angles {joint: value}, samples of joint j)]: every arc on which the
    envelope can lie (module docstring), each sampled with the special angles it passes."""
    (lo1, hi1), (lo2, hi2), (lo3, hi3) = ch.lim
    s2, s3, q3_star, q2_star = _special(ch)
    curves = []

    def add(j, fixed, extra=()):
        lo, hi = ch.lim[j]
        t = np.unique(np.concatenate([np.linspace(lo, hi, samples), np.asarray(extra, float)]))
        curves.append((j, fixed, t[(t >= lo) & (t <= hi)]))

    for b2 in (lo2, hi2):
        for b3 in (lo3, hi3):
            add(0, {1: b2, 2: b3})
        for v3 in q3_star(b2):
            add(0, {1: b2, 2: v3})
    for b3 in (lo3, hi3):
        for v2 in q2_star(b3):
            add(0, {1: v2, 2: b3})
    for v2 in s2:
        for v3 in s3:
            add(0, {1: v2, 2: v3})
    for b1 in (lo1, hi1):
        for b3 in (lo3, hi3, *s3):
            add(1, {0: b1, 2: b3}, [*s2, *(q2_star(b3) if b3 in (lo3, hi3) else [])])
        for b2 in (lo2, hi2):
            add(2, {0: b1, 1: b2}, [*s3, *q3_star(b2)])
    return curves


def _polylines(ch, samples):
    out = []
    for j, fixed, t in _candidate_curves(ch, samples):
        th = np.empty((t.size, 3))
        th[:, j] = t
        for i, v in fixed.items():
            th[:, i] = v
        out.append((ch.tip(th), th))
    return out


def _crossings(P, Q):
    """Proper and touching intersections of the segments of polylines P (a+1, 2) and Q (b+1, 2):
    (i, s, jj, u) arrays: P's segment i at parameter s meets Q's segment jj at parameter u."""
    p, r = P[:-1, None], (P[1:] - P[:-1])[:, None]
    q, w = Q[None, :-1], (Q[1:] - Q[:-1])[None]
    den = r[..., 0] * w[..., 1] - r[..., 1] * w[..., 0]
    d = q - p
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (d[..., 0] * w[..., 1] - d[..., 1] * w[..., 0]) / den
        u = (d[..., 0] * r[..., 1] - d[..., 1] * r[..., 0]) / den
    eps = 1e-12
    hit = (np.abs(den) > 1e-18) & (s >= -eps) & (s <= 1 + eps) & (u >= -eps) & (u <= 1 + eps)
    i, jj = np.nonzero(hit)
    return i, np.clip(s[i, jj], 0, 1), jj, np.clip(u[i, jj], 0, 1)


def _merge(points, tol=_TOL):
    """Labels (N,) joining points closer than tol (union-find over an x-sorted sweep)."""
    parent = np.arange(len(points))

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    order = np.argsort(points[:, 0], kind="stable")
    xs = points[order, 0]
    for a, i in enumerate(order):
        b = a + 1
        while b < len(order) and xs[b] - xs[a] <= tol:
            j = order[b]
            if np.hypot(*(points[i] - points[j])) <= tol:
                parent[root(i)] = root(j)
            b += 1
    return np.array([root(i) for i in range(len(points))])


def _graph(lines):
    """Nodes (points (V, 2), poses (V, 3)) and undirected edges of the curves' arrangement."""
    cuts = [[] for _ in lines]  # per polyline: (segment, parameter)
    for a in range(len(lines)):
        for b in range(a + 1, len(lines)):
            P, Q = lines[a][0], lines[b][0]
            if np.any(P.min(0) > Q.max(0) + _TOL) or np.any(Q.min(0) > P.max(0) + _TOL):
                continue
            i, s, jj, u = _crossings(P, Q)
            cuts[a].extend(zip(i, s, strict=True))
            cuts[b].extend(zip(jj, u, strict=True))
    pts, poses, chains = [], [], []
    for (P, th), cut in zip(lines, cuts, strict=True):
        stops = sorted(
            {(int(i), 0.0) for i in range(len(P))} | {(int(i), float(s)) for i, s in cut}
        )
        seg = np.array([i for i, _ in stops])
        s = np.array([x for _, x in stops])[:, None]
        nxt = np.minimum(seg + 1, len(P) - 1)
        chains.append(np.arange(len(pts), len(pts) + len(seg)))
        pts.extend(P[seg] + s * (P[nxt] - P[seg]))
        poses.extend(th[seg] + s * (th[nxt] - th[seg]))
    pts, poses = np.array(pts), np.array(poses)
    label = _merge(pts)
    edges = set()
    for idx in chains:
        lab = label[idx]
        for u, v in zip(lab[:-1], lab[1:], strict=True):
            if u != v:
                edges.add((min(u, v), max(u, v)))
    return pts, poses, edges


def _outer_face(pts, edges):
    """Node sequence of the outer boundary, counter-clockwise: from the leftmost node, always
    take the rightmost turn (the unbounded face stays on the right)."""
    adj = {}
    for u, v in edges:
        adj.setdefault(u, []).append(v)
        adj.setdefault(v, []).append(u)
    nodes = np.array(sorted(adj))
    start = int(nodes[np.lexsort((pts[nodes, 1], pts[nodes, 0]))[0]])

    def step(prev, here, heading):
        best, best_turn = None, np.inf
        for w in adj[here]:
            d = pts[w] - pts[here]
            turn = np.arctan2(heading[0] * d[1] - heading[1] * d[0], heading @ d)
            if w == prev:
                turn = np.pi  # going back only from a dead end
            if turn < best_turn:
                best, best_turn = w, turn
        return best

    path, prev, here, heading = [start], None, start, np.array([0.0, -1.0])
    first = nxt = step(None, start, heading)
    for _ in range(4 * len(edges) + 4):
        heading = pts[nxt] - pts[here]
        heading = heading / np.linalg.norm(heading)
        prev, here = here, nxt
        nxt = step(prev, here, heading)
        if here == start and nxt == first:
            return path
        path.append(here)
    raise InputError("the working-range envelope could not be traced (its arcs do not close)")


def _envelope(ch, samples):
    pts, poses, edges = _graph(_polylines(ch, samples))
    path = _outer_face(pts, edges)
    return pts[path], poses[path]


# --- the API ---------------------------------------------------------------------------------


def working_range(machine, *, samples: int = 256, envelope: bool = True) -> WorkingRange:
    """The ISO 7135 working-range dimensions and the tooth tip's envelope over the strokes.

    Parameters
    ----------
    machine : Machine
        A machine with ``[hydraulics]`` (the strokes set the joint box) and gravity along -y of
        the digging plane; a ``[carrier]`` puts reaches on the swing axis and heights on the
        ground (else both on the boom foot pin, and two dimensions are missing).
    samples : int
        Points per arc of the envelope (at least 16); a chord of an arc of radius r spanning
        dq [rad] lies at most r dq^2 / 8 / samples^2 [m] inside it.
    envelope : bool
        Trace the envelope; False leaves ``outline`` (0, 2) and ``outline_q`` (0, n) empty
        (a sweep that wants the dimensions only).

    Returns
    -------
    WorkingRange
        The dimensions by :data:`DIMENSIONS` key, each with its pose and point, and the outline.
    """
    if not isinstance(samples, (int, np.integer)) or isinstance(samples, bool) or samples < 16:
        raise InputError(f"`samples` must be an integer >= 16 (points per arc); got {samples!r}")
    machine.require_hydraulics()
    ch = _chain(machine)
    car = machine.carrier
    origin = np.array([car.swing_axis_x, car.ground_y]) if car is not None else np.zeros(2)
    dims = {
        "max_digging_reach": _tip_extreme(ch, "max_digging_reach", 1, 0, origin),
        "reach_at_ground": _reach_at_ground(ch, origin) if car is not None else None,
        "max_digging_depth": _tip_extreme(ch, "max_digging_depth", 0, -1, origin),
        "max_vertical_wall_depth": _absolute(
            ch, "max_vertical_wall_depth", 1, -np.pi / 2, origin, -1
        ),
        "max_cutting_height": _tip_extreme(ch, "max_cutting_height", 0, 1, origin),
        "max_dump_height": _absolute(ch, "max_dump_height", 2, -np.pi / 2, origin, 1),
        "min_front_swing_radius": (
            _front_swing_radius(machine, ch, origin) if car is not None else None
        ),
    }
    dims = {k: d if d is not None else _missing(k, machine) for k, d in dims.items()}
    outline, th = _envelope(ch, int(samples)) if envelope else (np.zeros((0, 2)), np.zeros((0, 3)))
    return WorkingRange(
        machine=machine.name,
        has_carrier=car is not None,
        origin=origin,
        dimensions=dims,
        outline=outline,
        outline_q=ch.full(th),
        q_limits=np.array(joint_limits(machine)),
    )
