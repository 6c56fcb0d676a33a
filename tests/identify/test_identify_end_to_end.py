"""Issue 16 section 3: identification of a perturbed machine from a simulated log.

The "true" machine is the mini-backhoe preset with masses +-30 %, COMs shifted up to 5 cm and
inertias scaled +-30 % (identify.synthetic.perturbed_machine), and joint friction the preset
does not have (viscous and Coulomb, values below). The log: the excitation `backhoe excite`
designed for the preset with joint friction (docs/examples/identification-excitation.toml,
60 s) at 200 Hz, or a hand-made multi-sine within the stroke-derived joint limits; angle noise
1e-4 rad (an encoder-class sensor) and chamber pressure noise 1 bar (0.5 % of a 200-bar
transducer), through the same chamber split and moment arms the reader inverts. The prior is
the preset itself (friction zero).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from helpers import sum_of_sines

import backhoe
from backhoe.errors import MachineFileError
from backhoe.identify.api import identify, identify_samples
from backhoe.identify.base import base_parameters
from backhoe.identify.consistent import physical_violations
from backhoe.identify.fit import IdentificationWarning
from backhoe.identify.output import updated_machine_table
from backhoe.identify.parameters import machine_with_parameters, standard_parameters
from backhoe.identify.synthetic import machine_friction, perturbed_machine, synthetic_log
from backhoe.machines import machine_from_dict
from backhoe.model.files import preset_folder, read_toml

ANGLE_NOISE = 1e-4  # rad, encoder class
PRESSURE_NOISE = 1e5  # Pa: 1 bar, 0.5 % of a 200-bar transducer's full scale
FV = np.array([250.0, 120.0, 60.0])  # N m s/rad, true joint viscous friction (chosen)
FC = np.array([180.0, 90.0, 40.0])  # N m, true joint Coulomb friction (chosen)
EXCITATION = Path(__file__).parents[2] / "docs" / "examples" / "identification-excitation.toml"


def multisine(machine, *, fs=200.0, T=40.0, seed=0, hold=None):
    """(t, q, qd, qdd): three sines per joint within 70 % of the stroke-derived joint range."""
    lim = backhoe.joint_limits(machine)
    t = np.arange(0.0, T, 1.0 / fs)
    rng = np.random.default_rng(seed)
    mid, amp = lim.mean(axis=1), 0.35 * (lim[:, 1] - lim[:, 0])
    freqs, joints = (0.21, 0.47, 0.83), range(machine.n)  # Hz
    a = [[amp[j] / 3] * 3 for j in joints]
    w = [[2 * np.pi * f * (1 + 0.17 * j) for f in freqs] for j in joints]
    ph = [[rng.uniform(0, 2 * np.pi) for _ in freqs] for _ in joints]
    return (t, *sum_of_sines(t, mid, a, w, ph, hold))


def designed(machine):
    """The designed excitation of docs/examples (t, q, qd, qdd at 200 Hz, analytic)."""
    return backhoe.sample_cycle(machine, backhoe.load_cycle(str(EXCITATION)), dt=0.005)


@pytest.fixture(scope="module")
def prior():
    return backhoe.load_machine("mini-backhoe")


@pytest.fixture(scope="module")
def truth(prior):
    m = perturbed_machine(prior, seed=3)
    return m.replace(friction_viscous=FV, friction_coulomb=FC)


@pytest.fixture(scope="module")
def run(prior, truth, tmp_path_factory):
    path = tmp_path_factory.mktemp("ident") / "run.csv"
    log = synthetic_log(
        path, truth, designed(prior), friction=machine_friction(truth, "joint"),
        angle_noise=ANGLE_NOISE, pressure_noise=PRESSURE_NOISE, seed=1,
    )  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentificationWarning)  # a good log warns of nothing
        return identify(prior, log.path, consistent=True)


def test_base_parameters_within_three_sigma(run, truth):
    beta_true = run.base.matrix @ standard_parameters(truth, friction="joint")
    assert run.full_rank
    z = (run.wls.beta - beta_true) / run.wls.std
    assert np.all(np.abs(z) < 3.0), dict(zip(run.base.names, np.round(z, 2), strict=True))
    # and the fit is informative: the uncertainty is small against the prior's error
    prior_beta = run.base.matrix @ run.prior
    moved = np.abs(prior_beta - beta_true) > 10 * run.wls.std
    # 11 of 15 here: the prior is within 10 sigma on boom.my and the three Izz
    assert moved.sum() >= 10


def test_consistent_fit_is_physical_and_agrees_with_base_fit(run, prior, truth):
    c = run.consistent
    assert c.status == "optimal" and run.success
    assert physical_violations(run.names, c.pi) == []
    m = machine_with_parameters(prior, c.pi, friction="joint")  # raises if not a rigid body
    for Ic in m.inertia:
        ev = np.linalg.eigvalsh(Ic)
        assert ev[0] > 0 and ev[0] + ev[1] >= ev[2]
    assert np.all(m.friction_viscous >= 0) and np.all(m.friction_coulomb >= 0)
    assert run.consistency_sigma() < 1.0  # K pi_c within 1 sigma of the weighted fit
    beta_true = run.base.matrix @ standard_parameters(truth, friction="joint")
    assert np.all(np.abs(run.base.matrix @ c.pi - beta_true) < 3 * run.wls.std)


def test_identified_machine_predicts_another_cycle_within_noise(run, prior, truth):
    # paper-dig is not the identification trajectory; the truth is the noise-free model
    tr = backhoe.sample_cycle(prior, backhoe.load_cycle("paper-dig"), dt=0.01)
    tau_true = backhoe.inverse_dynamics(truth, tr.q, tr.qd, tr.qdd) + machine_friction(
        truth, "joint"
    ).torque(truth, tr.q, tr.qd)
    rms = lambda x: np.sqrt(np.mean(x**2, axis=0))  # noqa: E731
    err = rms(run.predict(tr.q, tr.qd, tr.qdd) - tau_true)
    assert np.all(err < run.wls.joint_sigma)  # below the torque noise the fit saw
    prior_err = rms(backhoe.inverse_dynamics(prior, tr.q, tr.qd, tr.qdd) - tau_true)
    assert np.all(err < 0.2 * prior_err)


def _exact(prior, truth, traj):
    t, q, qd, qdd = traj
    tau = backhoe.inverse_dynamics(truth, q, qd, qdd) + machine_friction(truth, "joint").torque(
        truth, q, qd
    )
    return t, q, qd, qdd, tau


def test_exact_data_recover_base_parameters_to_1e8(prior, truth):
    t, q, qd, qdd, tau = _exact(prior, truth, multisine(prior, fs=50.0, T=30.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentificationWarning)
        r = identify_samples(prior, q, qd, qdd, tau, t=t)
    beta_true = r.base.matrix @ standard_parameters(truth, friction="joint")
    np.testing.assert_allclose(r.wls.beta, beta_true, rtol=1e-8)
    np.testing.assert_allclose(r.ols.beta, beta_true, rtol=1e-8)


def test_held_boom_warns_naming_the_combinations(prior, truth):
    # boom held still: its own inertia never accelerates and its gravity moment is one constant
    t, q, qd, qdd, tau = _exact(prior, truth, multisine(prior, fs=50.0, T=30.0, hold=0))
    with pytest.warns(IdentificationWarning) as rec:
        r = identify_samples(prior, q, qd, qdd, tau, t=t)
    assert not r.full_rank and not r.success
    held = r.wls.unidentifiable
    expected = base_parameters(prior, friction="joint")
    assert {"boom.fv", "boom.fc"} <= set(held)  # no boom motion: no boom friction
    assert any("boom.Izz" in e for e in held)
    text = " ".join(str(w.message) for w in rec)
    assert all(e in text for e in held) and set(held) <= set(expected.expressions)
    prior_beta = r.base.matrix @ r.prior
    np.testing.assert_array_equal(r.wls.beta[~r.wls.fitted], prior_beta[~r.wls.fitted])


def test_cylinder_friction_exact_and_written_to_the_circuit(prior):
    # friction on the rod speeds (the circuit's chambers): exact data recover it to 1e-8, and
    # the machine file written carries it, the Stribeck excess breakaway - coulomb kept
    truth = perturbed_machine(prior, seed=4)
    t, q, qd, qdd = multisine(prior, fs=50.0, T=30.0)
    fr = machine_friction(truth, "cylinder")
    tau = backhoe.inverse_dynamics(truth, q, qd, qdd) + fr.torque(truth, q, qd)
    r = identify_samples(prior, q, qd, qdd, tau, t=t, friction="cylinder", consistent=True)
    beta_true = r.base.matrix @ standard_parameters(truth, friction="cylinder")
    np.testing.assert_allclose(r.wls.beta, beta_true, rtol=1e-8)
    assert r.success
    data, source = read_toml("mini-backhoe", preset_folder(), kind="machine", builtin="built-in preset",
                             label="preset", error=MachineFileError)  # fmt: skip
    written = machine_from_dict(updated_machine_table(r, data, source=source), source="identified")
    for c, c0, fv, fc in zip(
        written.circuit.chambers, prior.circuit.chambers, fr.viscous, fr.coulomb, strict=True
    ):
        np.testing.assert_allclose([c.viscous, c.coulomb], [fv, fc], rtol=1e-6)
        assert c.breakaway - c.coulomb == pytest.approx(c0.breakaway - c0.coulomb, rel=1e-12)


def test_docs_quote_this_run(run, prior, truth):
    # docs/identification.md's worked example is this run (docs/examples/identification.py:
    # the same machine, trajectory, noise and seeds); its quoted numbers come from the engine
    text = " ".join((Path(__file__).parents[2] / "docs" / "identification.md").read_text().split())
    w = run.wls
    rms = ", ".join(
        f"{j} {x:.3g}" for j, x in zip(prior.joint_names, run.residual_rms, strict=True)
    )
    assert f"residual RMS [N m]: {rms}" in text
    assert (
        f"condition number {w.condition:.3g} (scaled columns {w.condition_scaled:.3g}), {w.samples} samples"
        in text
    )
    beta_true = run.base.matrix @ standard_parameters(truth, friction="joint")
    assert (
        f"within {np.max(np.abs(w.beta - beta_true) / w.std):.2f} of its standard deviations"
        in text
    )
    tr = backhoe.sample_cycle(prior, backhoe.load_cycle("paper-dig"), dt=0.01)
    tau_true = backhoe.inverse_dynamics(truth, tr.q, tr.qd, tr.qdd) + machine_friction(
        truth, "joint"
    ).torque(truth, tr.q, tr.qd)
    err = np.sqrt(np.mean((run.predict(tr.q, tr.qd, tr.qdd) - tau_true) ** 2, axis=0))
    assert "by {:.2f}, {:.2f} and {:.2f} N m RMS".format(*err) in text
    assert "noise of the fit ({:.1f}, {:.1f}, {:.1f} N m)".format(*w.joint_sigma) in text
    assert f"within {run.consistency_sigma():.2g} sigma of the weighted fit" in text


def test_swing_machine_within_three_sigma(tmp_path):
    # 4 joints: the swing's torque is a logged column (20 N m noise), the rest from pressures
    prior = backhoe.load_machine("mini-backhoe-swing")
    truth = perturbed_machine(prior, seed=3).replace(
        friction_viscous=np.array([300.0, *FV]), friction_coulomb=np.array([200.0, *FC])
    )
    log = synthetic_log(
        tmp_path / "swing.csv", truth, multisine(prior, fs=100.0, T=30.0),
        friction=machine_friction(truth, "joint"), angle_noise=ANGLE_NOISE,
        pressure_noise=PRESSURE_NOISE, torque_noise=20.0, seed=1,
    )  # fmt: skip
    r = identify(prior, log.path, consistent=True)
    assert r.success and r.full_rank and len(r.base.names) == 30
    beta_true = r.base.matrix @ standard_parameters(truth, friction="joint")
    assert np.all(np.abs(r.wls.beta - beta_true) < 3 * r.wls.std)
    assert physical_violations(r.names, r.consistent.pi) == []
