"""The worked example of docs/identification.md, end to end, and its figures.

1. A "true" machine: the mini-backhoe preset with masses +-30 %, COMs moved up to 5 cm,
   inertias +-30 % (identify.synthetic.perturbed_machine, seed 3) and joint friction the
   preset does not have (viscous 250, 120, 60 N m s/rad; Coulomb 180, 90, 40 N m).
2. Its simulated log on the excitation `backhoe excite` designed for the preset with joint
   friction (docs/examples/identification-excitation.toml: ``backhoe excite --machine
   mini-backhoe --friction joint --periods 6 --out ...``, 60 s), sampled at 200 Hz, with 1e-4
   rad angle noise and 1 bar chamber pressure noise: OUT/run.csv in backhoe's own column names.
3. ``backhoe identify --machine mini-backhoe --log OUT/run.csv --out OUT/fit --consistent``.
4. The identified machine against the truth on a different cycle (paper-dig).

Writes docs/figures/identification-torques.png and identification-parameters.png (copies of
the report's figures) and prints the numbers the page quotes.

Run: python docs/examples/identification.py [--out DIR]   (default: a temporary folder)
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from pathlib import Path

import numpy as np

import backhoe
from backhoe.cli.main import main
from backhoe.identify.base import base_parameters
from backhoe.identify.parameters import standard_parameters
from backhoe.identify.synthetic import machine_friction, perturbed_machine, synthetic_log

FIGURES = Path(__file__).parents[1] / "figures"
EXCITATION = Path(__file__).parent / "identification-excitation.toml"
FV = np.array([250.0, 120.0, 60.0])  # N m s/rad
FC = np.array([180.0, 90.0, 40.0])  # N m


def trajectory(machine):
    """The designed excitation sampled at 200 Hz (t, q, qd, qdd exactly, analytic)."""
    return backhoe.sample_cycle(machine, backhoe.load_cycle(str(EXCITATION)), dt=0.005)


def run(out: Path) -> dict:
    prior = backhoe.load_machine("mini-backhoe")
    truth = perturbed_machine(prior, seed=3).replace(friction_viscous=FV, friction_coulomb=FC)
    log = synthetic_log(
        out / "run.csv", truth, trajectory(prior), friction=machine_friction(truth, "joint"),
        angle_noise=1e-4, pressure_noise=1e5, seed=1,
    )  # fmt: skip
    argv = ["identify", "--machine", "mini-backhoe", "--log", str(log.path),
            "--out", str(out / "fit"), "--consistent"]  # fmt: skip
    print("$ backhoe " + " ".join(argv))
    status = main(argv=argv)
    report = json.loads((out / "fit" / "report.json").read_text())
    fitted = backhoe.load_machine(str(out / "fit" / "machine.toml"))
    pt = standard_parameters(truth, friction="joint")
    names = [r["name"] for r in report["standard_parameters"]]
    tr = backhoe.sample_cycle(prior, backhoe.load_cycle("paper-dig"), dt=0.01)

    def tau(m):
        return backhoe.inverse_dynamics(m, tr.q, tr.qd, tr.qdd) + machine_friction(
            m, "joint"
        ).torque(m, tr.q, tr.qd)

    rms = lambda x: np.sqrt(np.mean(x**2, axis=0))  # noqa: E731
    true_tau = tau(truth)
    numbers = {
        "exit status": status,
        "paper-dig torque RMS [N m]": rms(true_tau).round(1).tolist(),
        "paper-dig error, prior machine [N m]": rms(tau(prior) - true_tau).round(2).tolist(),
        "paper-dig error, identified machine [N m]": rms(tau(fitted) - true_tau).round(2).tolist(),
        "fit's residual sigma per joint [N m]": [
            round(x, 2) for x in report["wls"]["joint_sigma_nm"]
        ],
        "masses true / identified [kg]": [
            truth.mass.round(2).tolist(),
            fitted.mass.round(2).tolist(),
        ],
        "friction fc true / identified [N m]": [
            FC.tolist(),
            fitted.friction_coulomb.round(1).tolist(),
        ],
    }
    rows = {r["name"]: r for r in report["base_parameters"]}
    base = base_parameters(prior, friction="joint")
    beta = base.matrix @ pt
    z = [(rows[n]["wls"] - b) / rows[n]["wls_std"] for n, b in zip(base.names, beta, strict=True)]
    numbers["largest |WLS - true| / std"] = round(float(np.max(np.abs(z))), 2)
    numbers["standard parameters"] = len(names)
    numbers["consistent base parameters from WLS [sigma]"] = report["consistent"][
        "max_base_deviation_sigma"
    ]
    for src, dst in (("torques.png", "identification-torques.png"),
                     ("parameters.png", "identification-parameters.png")):  # fmt: skip
        shutil.copyfile(out / "fit" / src, FIGURES / dst)
    return numbers


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", help="folder for the log and the fit (default: a temporary one)")
    args = ap.parse_args()
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        result = run(out)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            result = run(Path(tmp))
    for key, value in result.items():
        print(f"{key}: {value}")
