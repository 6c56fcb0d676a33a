"""Shared test helpers."""

import numpy as np


def random_states(rng, N, n, q_span=np.pi, rate=1.0, acc=2.0):
    """(q, qd, qdd), each (N, n): angles uniform in +-q_span, rates and accelerations normal."""
    return (
        rng.uniform(-q_span, q_span, (N, n)),
        rng.normal(scale=rate, size=(N, n)),
        rng.normal(scale=acc, size=(N, n)),
    )


# A synthetic hydraulic layout on the Table I links, for the mathematics of cylinder space
# (not the preset's design): points in the DH frames of the bodies that carry them [m].
SYNTHETIC_HYDRAULICS = """
[hydraulics]
tooth_length = 0.07
[hydraulics.boom]
count = 2
cap_end = { body = "base", point = [0.25, -0.35] }
rod_end = { body = "boom", point = [-0.75, -0.12] }
bore = 0.07
rod_diameter = 0.04
length_min = 0.2
length_max = 0.98
relief_pressure_mpa = 21.0
[hydraulics.arm]
count = 1
cap_end = { body = "boom", point = [-0.9, 0.25] }
rod_end = { body = "arm", point = [-0.90, 0.10] }
bore = 0.065
rod_diameter = 0.04
length_min = 0.80
length_max = 1.125
relief_pressure_mpa = 20.0
[hydraulics.bucket]
count = 1
cap_end = { body = "arm", point = [-0.55, 0.12] }
rod_end = { body = "linkage" }
bore = 0.06
rod_diameter = 0.035
length_min = 0.1
length_max = 0.574
relief_pressure_mpa = 21.0
[hydraulics.linkage]
side_link_pivot = [-0.14, 0.05]
side_link_length = 0.16
bucket_pin = [-0.45, 0.07]
connecting_link_length = 0.17
assembly = "left"
"""


def preset_text(name="mini-backhoe"):
    from importlib import resources

    return (resources.files("backhoe.model") / "presets" / f"{name}.toml").read_text()


def preset_data(name="mini-backhoe", *, hydraulics="preset"):
    """The preset file as a dict; hydraulics "synthetic" swaps in SYNTHETIC_HYDRAULICS, None
    drops the [hydraulics] section. Either way the preset's [circuit] goes too: it belongs to
    the preset's own cylinders."""
    import tomllib

    data = tomllib.loads(preset_text(name))
    if hydraulics != "preset":
        data.pop("circuit", None)
        data.pop("hydraulics", None)
    if hydraulics == "synthetic":
        data["hydraulics"] = tomllib.loads(SYNTHETIC_HYDRAULICS)["hydraulics"]
    return data


def synthetic_hydraulic_machine(name="mini-backhoe"):
    """The preset's links with SYNTHETIC_HYDRAULICS (replacing any [hydraulics] it has)."""
    import backhoe

    data = preset_data(name, hydraulics="synthetic")
    return backhoe.machine_from_dict(data, source=f"{name} + synthetic hydraulics")


def run_cli(capsys, *argv):
    """(exit status, stdout, stderr) of one `backhoe` command run in-process; argparse's own
    exits (--help, a bad choice) count as a status."""
    from backhoe.cli.main import main

    try:
        code = main(argv=list(argv))
    except SystemExit as stop:
        code = stop.code
    out = capsys.readouterr()
    return code, out.out, out.err


def sum_of_sines(t, mid, amplitude, omega, phase, hold=None):
    """(q, qd, qdd), each (N, n): q_j = mid_j + sum_k a_jk sin(w_jk t + ph_jk) and its exact
    derivatives, for t (N,) [s], mid (n,) [rad], amplitude, omega [rad/s], phase (n, k);
    joint `hold` (an index) sits at its mid at rest."""
    amplitude, omega, phase = (np.asarray(x, dtype=float) for x in (amplitude, omega, phase))
    n = amplitude.shape[0]
    q, qd, qdd = (np.zeros((t.size, n)) for _ in range(3))
    for j in range(n):
        for a, w, ph in zip(amplitude[j], omega[j], phase[j], strict=True):
            q[:, j] += a * np.sin(w * t + ph)
            qd[:, j] += a * w * np.cos(w * t + ph)
            qdd[:, j] -= a * w * w * np.sin(w * t + ph)
        q[:, j] += mid[j]
    if hold is not None:
        q[:, hold], qd[:, hold], qdd[:, hold] = mid[hold], 0.0, 0.0
    return q, qd, qdd
