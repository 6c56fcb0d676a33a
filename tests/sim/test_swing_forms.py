"""The kernel's closed forms of a machine whose swing is decoupled in M (backhoe.dynamics.swing:
the sub-chain's forms plus M00, its gradient and G0), against the traced recursion and the
library's own dynamics (mass_matrix, inverse_dynamics at qdd = 0 on the numpy path).

References: the traced recursion (tracing.closed_form_lines) and Newton-Euler
(dynamics.newton_euler) compute the same M and C qd + G by another algorithm; the identities
used (M independent of q0, Christoffel symbols of a block-diagonal M) are exact, so the two
agree to rounding.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from reference_models import random_machine

import backhoe
from backhoe.dynamics import swing, tracing
from backhoe.sim.kernel import codegen
from backhoe.sim.plant import payload_unit


def _planar(m):
    """m with boom, arm and bucket in the plane of their joints (no d offset, centres of mass
    at z = 0, no off-plane products of inertia); the swing link keeps its own numbers."""
    com, inertia, d = m.com.copy(), m.inertia.copy(), m.d.copy()
    com[1:, 2] = 0.0
    inertia[1:, 0, 2] = inertia[1:, 2, 0] = inertia[1:, 1, 2] = inertia[1:, 2, 1] = 0.0
    d[1:] = 0.0
    return dataclasses.replace(m, com=com, inertia=inertia, d=d)


def _run(src: list[str]) -> dict:
    ns = {"_jit": lambda f: f, "cos": math.cos, "sin": math.sin, "sqrt": math.sqrt, "pi": math.pi}
    exec("\n\n".join(src), ns)  # noqa: S102 - the library's own generated source
    return ns


def _machine(which: str):
    """The 4-DOF preset or a random machine made planar beyond the swing; "unit": its unit
    payload (sim.plant.payload_unit: a 1 kg point mass at the payload's centre, massless links)."""
    if which.startswith("preset"):
        m = backhoe.load_machine("mini-backhoe-swing")
    else:
        rng = np.random.default_rng(20261219 + int(which.split()[1]))
        m = _planar(random_machine(rng, 4))
        bucket = backhoe.load_machine("mini-backhoe-swing").bucket
        com = rng.uniform(-0.5, 0.5, 2)
        m = dataclasses.replace(m, bucket=dataclasses.replace(bucket, payload_com=com))
    return payload_unit(m) if which.endswith("unit") else m


CASES = ["preset", "random 0", "random 1", "random 2", "preset unit", "random 3 unit"]


@pytest.mark.parametrize("which", CASES)
def test_decoupled_swing_forms_equal_the_traced_forms_and_the_dynamics(which):
    """codegen._closed_forms of a 4-DOF machine whose swing is decoupled (the preset and
    random machines made planar beyond the swing, with random theta offsets, swing-link
    products of inertia, d and centre of mass), and their unit payloads under the point mass's
    forms (dynamics.point_mass for the sub-chain), take dynamics.swing's forms, and those equal
    the traced recursion's and backhoe.mass_matrix / inverse_dynamics at qdd = 0 to 1e-12 of
    their largest entry at random states, gravity along the machine's and random directions;
    both leave the same exact zeros in M (the kernel's solve skips them)."""
    m = _machine(which)
    unit = which.endswith("unit")
    assert swing.decoupled(m)
    src = codegen._closed_forms(m, "dyn", None, point=unit)
    assert "def dyn_sub_cs(" in src[0]  # the sub-chain's forms, so the swing's path is taken
    traced = tracing.closed_form_lines(m, "traced", "dynamics")
    ns = _run([*src, "\n".join(traced)])
    n = m.n
    assert codegen._zeros_of(src[0], n) == codegen._zeros_of("\n".join(traced), n)
    assert codegen._zeros_of(src[0], n) >= {(0, j) for j in range(1, n)}
    rng = np.random.default_rng(20261220)
    for k in range(8):
        q, qd = rng.uniform(-np.pi, np.pi, n), rng.normal(size=n) * 2.0
        g = m.gravity if k % 2 == 0 else rng.normal(size=3) * 5.0
        th = q + m.theta_offset
        cs = [x for j in range(n) for x in (math.cos(th[j]), math.sin(th[j]))]
        got = np.array(ns["dyn"](*q, *qd, *g))
        np.testing.assert_array_equal(got, ns["dyn_cs"](*cs, *qd, *g))
        want = np.array(ns["traced"](*cs, *qd, *g))
        gm = dataclasses.replace(m, gravity=np.asarray(g, dtype=float))
        M_ref = backhoe.mass_matrix(gm, q, fast=False)
        bias_ref = backhoe.inverse_dynamics(gm, q, qd, np.zeros(n), fast=False)
        M, bias = got[: n * n].reshape(n, n), got[n * n :]
        for x, ref in ((M, want[: n * n].reshape(n, n)), (M, M_ref), (bias, want[n * n :]),
                       (bias, bias_ref)):  # fmt: skip
            np.testing.assert_allclose(x, ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_a_coupled_swing_keeps_the_traced_forms():
    """A random 4-DOF machine with off-plane centres of mass beyond the swing couples the swing
    in M: it is not decoupled, its kernel forms are the traced recursion's (no sub-chain), and
    swing_lines refuses it; 3 joints keep SymPy's forms."""
    m = random_machine(np.random.default_rng(20261221), 4)
    assert not swing.decoupled(m)
    src = codegen._closed_forms(m, "dyn", None)
    assert "_sub_cs(" not in src[0]
    assert src[0].splitlines()[1:] == tracing.closed_form_lines(m, "dyn_cs", "dynamics")
    with pytest.raises(ValueError, match="not decoupled"):
        swing.swing_lines(m, "dyn_cs", "sub")
    three = backhoe.load_machine("mini-backhoe")
    assert "_sub_cs(" not in codegen._closed_forms(three, "dyn", None)[0]
