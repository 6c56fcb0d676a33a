"""Hypothesis strategies: random machines and random states.

Random machines are built by ``Machine.replace`` (``dataclasses.replace`` plus the machine's own
validation) on the presets: the DH twists, offsets and joint count stay (3-DOF, or 4-DOF with a
swing), the link lengths, masses, centres of mass and inertias are drawn. Each inertia is that of
a solid ellipsoid with random semi-axes, turned by a random rotation, so it is a physically valid
rigid body (positive principal moments obeying the triangle inequality) by construction.

The Lagrange-Euler path compiles SymPy expressions per machine (about 0.5 s for 3 DOF, 8 s plus a
30 s derivation for a 4-DOF machine with every inertia product nonzero), so tests that use it draw
3-DOF machines, and the batched ones draw from ``le_machines()``, a pool of four random 3-DOF
machines made by the same construction.
"""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import backhoe

PRESETS = {name: backhoe.load_machine(name) for name in ("mini-backhoe", "mini-backhoe-swing")}

finite = dict(allow_nan=False, allow_infinity=False)


def _vectors(n, lo, hi):
    return st.lists(st.floats(lo, hi, **finite), min_size=n, max_size=n).map(np.array)


def _ellipsoid_inertia(mass, semi_axes, quaternion):
    """Inertia about the centre of mass [kg m^2] of a solid ellipsoid, rotated."""
    a, b, c = semi_axes
    principal = mass / 5.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    R = Rotation.from_quat(quaternion).as_matrix()
    return R @ np.diag(principal) @ R.T


def random_machine(base, a, mass, com, axes, quats):
    """`base` with link lengths a (n,) [m], masses (n,) [kg], centres of mass (n, 3) [m] in
    frames {i}, and ellipsoid inertias of semi-axes (n, 3) [m] turned by quaternions (n, 4)."""
    inertia = np.array([_ellipsoid_inertia(mass[i], axes[i], quats[i]) for i in range(base.n)])
    return base.replace(a=a, mass=mass, com=com, inertia=inertia)


@st.composite
def machines(draw, presets=tuple(PRESETS)):
    base = PRESETS[draw(st.sampled_from(presets))]
    n = base.n
    quat = _vectors(4, -1.0, 1.0).filter(lambda v: np.linalg.norm(v) > 0.1)
    return random_machine(
        base,
        draw(_vectors(n, 0.2, 2.5)),
        draw(_vectors(n, 5.0, 500.0)),
        np.stack([draw(_vectors(3, -1.0, 1.0)) for _ in range(n)]),
        np.stack([draw(_vectors(3, 0.05, 1.0)) for _ in range(n)]),
        np.stack([draw(quat) for _ in range(n)]),
    )


def _pool(seeds=(1, 2, 3, 4)):
    base = PRESETS["mini-backhoe"]
    out = []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        n = base.n
        out.append(
            random_machine(
                base,
                rng.uniform(0.2, 2.5, n),
                rng.uniform(5.0, 500.0, n),
                rng.uniform(-1.0, 1.0, (n, 3)),
                rng.uniform(0.05, 1.0, (n, 3)),
                rng.normal(size=(n, 4)),
            )
        )
    return out


LE_POOL = _pool()


def le_machines():
    return st.sampled_from(LE_POOL)


@st.composite
def states(draw, n, N=4, q_span=np.pi, rate=2.0, acc=5.0):
    """(q [rad], qd [rad/s], qdd [rad/s^2]), each (N, n), from a drawn seed."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    return (
        rng.uniform(-q_span, q_span, (N, n)),
        rng.uniform(-rate, rate, (N, n)),
        rng.uniform(-acc, acc, (N, n)),
    )


@st.composite
def poses_inside(draw, machine, N=4):
    """(N, n) joint angles inside :func:`backhoe.joint_limits` [rad] (cylinders in stroke)."""
    lim = backhoe.joint_limits(machine)
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    margin = 1e-3 * (lim[:, 1] - lim[:, 0])
    return rng.uniform(lim[:, 0] + margin, lim[:, 1] - margin, (N, machine.n))
