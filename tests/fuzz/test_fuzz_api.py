"""Fuzzing the public functions with odd arguments: None, booleans, complex numbers, strings,
empty and ragged batches, wrong shapes, NaN, infinities and extreme magnitudes.

Each call returns finite numbers or raises a one-line BackhoeError (never a TypeError,
AttributeError or a plain ValueError from numpy)."""

import numpy as np
from fuzz.fuzzkit import EXTREME_FLOATS, finite_leaves, outcome
from hypothesis import given, settings
from hypothesis import strategies as st

import backhoe
from backhoe.soil import Soil, load_soil, soil_force
from backhoe.soil.models import BucketGeometry, ConstantResistance

FUZZ = settings(max_examples=150, deadline=None)
MINI = backhoe.load_machine("mini-backhoe")
SWING = backhoe.load_machine("mini-backhoe-swing")
STATE = MINI.state("paper-breakout")
BUCKET = BucketGeometry.of(MINI.require_bucket())
LOAM = load_soil("loam")

ODD = st.one_of(
    st.sampled_from(
        [
            None,
            True,
            False,
            1j,
            "abc",
            "",
            b"x",
            [],
            [[]],
            [1.0],
            [[1.0, 2.0], [3.0]],
            object(),
            np.zeros((0, 3)),
            np.zeros((2, 0)),
            np.zeros((2, 3, 1)),
            np.array(["a", "b", "c"]),
            np.array([1, 2, 3], dtype=object),
            np.array([True, False, True]),
            np.array([1j, 0, 0]),
            [None, 0.0, 0.0],
            {"q": 1},
            10**400,
            float("nan"),
        ]
    ),  # fmt: skip
    st.lists(
        st.sampled_from(EXTREME_FLOATS + [float("nan"), float("inf")]), min_size=3, max_size=3
    ),
    st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=0, max_size=7),
)


def arg(valid):
    """Mostly the valid value, sometimes an odd one, so that calls fail one argument at a time."""
    return st.one_of(st.just(valid), st.just(valid), ODD)


def _joint_args(n):
    return [arg(STATE.q[:n] if n == 3 else np.zeros(n)) for _ in range(3)]


CALLS = {
    "tip_position": (backhoe.tip_position, 1),
    "frame_transforms": (backhoe.frame_transforms, 1),
    "tip_jacobian": (backhoe.tip_jacobian, 1),
    "bucket_angle": (backhoe.bucket_angle, 1),
    "mass_matrix": (backhoe.mass_matrix, 1),
    "gravity_torque": (backhoe.gravity_torque, 1),
    "coriolis_matrix": (backhoe.coriolis_matrix, 2),
    "inverse_dynamics": (backhoe.inverse_dynamics, 3),
    "torque_terms": (backhoe.torque_terms, 3),
    "forward_dynamics": (backhoe.forward_dynamics, 3),
    "cylinder_lengths": (backhoe.cylinder_lengths, 1),
    "cylinder_rates": (backhoe.cylinder_rates, 2),
    "cylinder_forces": (backhoe.cylinder_forces, 2),
    "cylinder_state": (backhoe.cylinder_state, 4),
}


@FUZZ
@given(data=st.data(), name=st.sampled_from(sorted(CALLS)), machine=st.sampled_from([MINI, SWING]))
def test_joint_space_functions(data, name, machine):
    fn, nargs = CALLS[name]
    if name == "coriolis_matrix":  # Lagrange-Euler: the swing's symbolic terms take minutes
        machine = MINI
    base = STATE.q if machine.n == 3 else np.r_[0.0, STATE.q]
    args = [data.draw(arg(base if i == 0 else np.full(machine.n, 0.1))) for i in range(nargs)]
    if data.draw(st.booleans()) and nargs:  # a batch of rows, which may be empty
        rows = data.draw(st.integers(0, 3))
        args[0] = np.tile(base, (rows, 1))
    finite_leaves(outcome(fn, machine, *args))


@FUZZ
@given(
    machine=arg(MINI),
    q=arg(STATE.q),
    load=st.one_of(st.just(STATE.load), st.none(), ODD),
    method=st.sampled_from(["newton-euler", "lagrange-euler", "paper", "x", None, 3]),
)
def test_dynamics_keywords(machine, q, load, method):
    finite_leaves(outcome(backhoe.inverse_dynamics, machine, q, q, q, load=load, method=method))


@FUZZ
@given(
    tip=arg([2.125, -0.618, 0.0]),
    angle=arg(-0.8645),
    branch=st.sampled_from(["elbow-up", "elbow-down", "x", None]),
)
def test_inverse_kinematics(tip, angle, branch):
    res = outcome(backhoe.inverse_kinematics, MINI, tip, angle, branch=branch)
    if res is not None and np.all(res.success):
        finite_leaves(res.q)


NUMBER = st.one_of(
    st.sampled_from(EXTREME_FLOATS), st.floats(allow_nan=True, allow_infinity=True), ODD
)


@FUZZ
@given(
    model=st.sampled_from(["mckyes", "balovnev", "zelenin", "constant", "x", None]),
    depth=st.one_of(st.just(0.2), NUMBER),
    width=st.one_of(st.just(BUCKET.width), NUMBER),
    rake=st.one_of(st.just(1.0), NUMBER),
    surcharge=st.one_of(st.just(0.0), NUMBER),
    phi=st.one_of(st.just(0.35), st.sampled_from([1e-9, 1.5, 1.5707, 1.5707963])),
    big=st.sampled_from([1.0, 1e100, 1e300]),
)
def test_soil_force(model, depth, width, rake, surcharge, phi, big):
    soil = outcome(
        Soil, gamma=15e3 * big, c=2e4, c_a=0.0, phi=phi, delta=min(phi, 0.17), blow_count=5.0
    )
    if model == "constant":
        soil = outcome(ConstantResistance, 7626.0 * big, 0.1)
    if soil is None:
        return
    res = outcome(soil_force, model, soil, depth, width, rake, surcharge=surcharge, bucket=BUCKET)
    if res is not None:
        finite_leaves([res.force, res.horizontal, res.vertical, res.terms])


@FUZZ
@given(force=NUMBER, digging=NUMBER, split=NUMBER, form=st.sampled_from([None, "paper", "x", 1]))
def test_resistive_force(force, digging, split, form):
    load = outcome(backhoe.ResistiveForce, force, digging, split, form=form)
    if load is not None:
        finite_leaves(outcome(backhoe.load_torque, MINI, STATE.q, load))


@settings(max_examples=60, deadline=None)
@given(value=ODD)
def test_loaders_and_state_names(value):
    for fn in (backhoe.load_machine, load_soil, backhoe.load_cycle, MINI.state):
        outcome(fn, value)
