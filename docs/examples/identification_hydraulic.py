"""Identification from the hydraulic circuit's own closed-loop log (docs/identification.md,
"Low speeds"): the numbers that section quotes.

1. The worked example's "true" machine (the mini-backhoe preset perturbed, seed 3; its
   cylinders keep the circuit's Stribeck friction: breakaway above Coulomb, fading over the
   file's stribeck_velocity_m_s) driven by the valve servo along the designed excitation
   (docs/examples/identification-excitation.toml), simulated with the circuit: chamber
   pressures, cylinder friction, oil compressibility, relief and pump.
2. Its log as a pressure transducer and an encoder would give it (no noise added: what is left
   is model error), identify.synthetic.log_from_simulation.
3. identify(friction="cylinder") with every equation, and with the equations of each cylinder
   left out while its rod moves slower than `min_speed`, at the default and a 10 Hz cut-off.

Run: python docs/examples/identification_hydraulic.py
"""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path

import numpy as np

import backhoe
from backhoe.identify.api import identify
from backhoe.identify.base import base_parameters
from backhoe.identify.parameters import standard_parameters
from backhoe.identify.synthetic import log_from_simulation, perturbed_machine

EXCITATION = Path(__file__).parent / "identification-excitation.toml"


def main() -> None:
    prior = backhoe.load_machine("mini-backhoe")
    truth = perturbed_machine(prior, seed=3)
    run = backhoe.simulate(truth, EXCITATION, actuation="hydraulic", controller="valve-servo",
                           cycle_loads=False)  # fmt: skip
    print(f"hydraulic run: {run.verdict}")
    base = base_parameters(prior, friction="cylinder")
    true = base.matrix @ standard_parameters(truth, friction="cylinder")
    big = np.abs(true) > 1.0  # relative errors of the combinations that are not near zero
    print(
        "| min_speed [m/s] | cut-off [Hz] | equations used | median rel. error | largest (|true| > 1) | its parameter |"
    )
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        log = log_from_simulation(run, Path(tmp) / "run.csv", machine=truth)
        for min_speed in (None, 0.005, 0.01, 0.02):
            for cutoff in (None, 10.0):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    r = identify(prior, log, friction="cylinder", cutoff_hz=cutoff,
                                 min_speed=min_speed)  # fmt: skip
                rel = np.abs(r.wls.beta - true) / np.abs(true)
                k = int(np.argmax(np.where(big, rel, -1.0)))
                used = r.settings["equations_used"]
                print(f"| {min_speed or '-'} | {r.settings['cutoff_hz']:.3g} | {used} of {r.tau.size} "
                      f"| {np.median(rel):.3f} | {rel[k]:.3f} | `{base.names[k]}` |")  # fmt: skip


if __name__ == "__main__":
    main()
