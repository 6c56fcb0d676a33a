"""An identification's files: the updated machine file and the report's data (report.json).

:func:`report_data` is every number of the report as JSON-ready values (SI; the keys name their
units); :func:`updated_machine_table` is the machine file's table (DH form, from
:func:`backhoe.design.convert.dh_table`) with each link's mass, com and inertia (about the COM)
and the fitted friction replaced, written by :func:`write_files` with
:func:`backhoe.design.convert.to_toml`. A non-physical result has no machine file: the table is
not written and the report says why. The text report and the figures are the report layer's
(:mod:`backhoe.report.identification`).
"""

from __future__ import annotations

import copy
import json
import os
from pathlib import Path

import numpy as np

from backhoe.design.convert import dh_table, to_toml
from backhoe.errors import InputError
from backhoe.model.hydraulics import CYLINDER_NAMES

__all__ = ["report_data", "updated_machine_table", "write_files", "MACHINE_FILE", "REPORT_JSON"]

MACHINE_FILE = "machine.toml"
# relative: COM components and inertia entries below this share of the COM distance / the
# inertia's trace are the solver's rounding (1e-17 m on a planar link's z) and written as 0
SNAP = 1e-12
REPORT_JSON = "report.json"


def _f(x) -> float | None:
    x = float(x)
    return x if np.isfinite(x) else None


def _fit_data(fit) -> dict:
    return {
        "weighted": fit.weighted,
        "rank": fit.rank,
        "condition": _f(fit.condition),
        "condition_scaled": _f(fit.condition_scaled),
        "residual_rms_nm": [_f(x) for x in fit.residual_rms],
        "joint_sigma_nm": [_f(x) for x in fit.joint_sigma],
    }


def report_data(ident) -> dict:
    """The report's numbers (JSON-ready): success first, then rank, consistency, residuals,
    condition numbers, the base parameters with standard deviations, the standard ones."""
    m, base, ols, wls = ident.machine, ident.base, ident.ols, ident.wls
    prior_beta = base.matrix @ ident.prior
    rel = wls.relative_std
    tau_rms = np.sqrt(np.mean(ident.tau**2, axis=0))
    rows = [
        {
            "name": name,
            "expression": expr,
            "fitted": bool(wls.fitted[k]),
            "prior": _f(prior_beta[k]),
            "ols": _f(ols.beta[k]),
            "ols_std": _f(ols.std[k]),
            "wls": _f(wls.beta[k]),
            "wls_std": _f(wls.std[k]),
            "relative_std": _f(rel[k]),
            "identified": _f((base.matrix @ ident.pi)[k]),
        }
        for k, (name, expr) in enumerate(zip(base.names, base.expressions, strict=True))
    ]
    cfit = ident.consistent
    return {
        "success": bool(ident.success),
        "full_rank": bool(ident.full_rank),
        "rank": int(wls.rank),
        "base_parameters_count": len(base.names),
        "unidentifiable": list(wls.unidentifiable),
        "physical": not ident.violations,
        "violations": list(ident.violations),
        "machine": m.name,
        "joints": list(m.joint_names),
        "friction": ident.friction,
        "method": "consistent" if cfit is not None else "weighted least squares",
        "residual_rms_nm": [_f(x) for x in ident.residual_rms],
        "torque_rms_nm": [_f(x) for x in tau_rms],
        "relative_residual": [
            _f(r / t) if t > 0 else None for r, t in zip(ident.residual_rms, tau_rms, strict=True)
        ],
        "ols": _fit_data(ols),
        "wls": _fit_data(wls),
        "consistent": None
        if cfit is None
        else {
            "status": cfit.status,
            "solver": cfit.solver,
            "regularisation": cfit.regularisation,
            "margin": cfit.margin,
            "objective": _f(cfit.objective),
            "residual_rms_nm": [_f(x) for x in cfit.residual_rms],
            "max_base_deviation_sigma": _f(ident.consistency_sigma()),
        },
        "base_parameters": rows,
        "standard_parameters": [
            {"name": n, "prior": _f(a), "identified": _f(b)}
            for n, a, b in zip(ident.names, ident.prior, ident.pi, strict=True)
        ],
        "messages": list(ident.messages),
        "settings": {k: v for k, v in ident.settings.items()},
    }


def updated_machine_table(ident, data: dict, *, source: str = "<dict>") -> dict:
    """The machine file's table (DH form) with the identified links and friction.

    Parameters
    ----------
    ident : Identification
        With a physical result (``ident.identified`` not None).
    data : dict
        The prior machine's file as parsed (DH links or a pin table).
    """
    m = ident.identified
    if m is None:
        raise InputError(
            "the identified parameters are not physical ("
            + "; ".join(ident.violations)
            + "); no machine file can be written"
        )
    table = copy.deepcopy(dh_table(data, source=source))
    for i, link in enumerate(table["links"]):
        Ic = _snapped(m.inertia[i], SNAP * np.trace(m.inertia[i]))
        link["mass"] = float(m.mass[i])
        link["com"] = [float(x) for x in _snapped(m.com[i], SNAP * np.linalg.norm(m.com[i]))]
        # InertiaSpec: products of inertia enter the tensor with a minus sign
        link["inertia"] = {
            "about": "com",
            "Ixx": float(Ic[0, 0]), "Iyy": float(Ic[1, 1]), "Izz": float(Ic[2, 2]),
            "Ixy": float(0.0 - Ic[0, 1]), "Ixz": float(0.0 - Ic[0, 2]), "Iyz": float(0.0 - Ic[1, 2]),
        }  # fmt: skip
        if ident.friction == "joint":
            link["friction_viscous"] = float(m.friction_viscous[i])
            link["friction_coulomb"] = float(m.friction_coulomb[i])
    if ident.friction == "cylinder":
        for name, ch in zip(CYLINDER_NAMES, m.circuit.chambers, strict=True):
            fr = table["circuit"]["chambers"][name]["friction"]
            excess = fr["breakaway_n"] - fr["coulomb_n"]  # the Stribeck part pi does not hold
            fr.update(coulomb_n=float(ch.coulomb), viscous_n_s_m=float(ch.viscous))
            fr["breakaway_n"] = float(ch.coulomb) + excess
    table["description"] = f"{table.get('description', m.name)} (identified from a log)"
    return table


def _snapped(x, tol: float) -> np.ndarray:
    x = np.array(x, dtype=float)
    x[np.abs(x) < tol] = 0.0
    return x


def write_files(ident, out, data: dict | None, *, source: str = "<dict>") -> list[str]:
    """Write DIR/report.json and, when the result is physical and `data` is given,
    DIR/machine.toml. Returns the paths written."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(
            f"`--out` {os.fspath(out)!r}: cannot create the folder ({err.strerror})"
        ) from None
    written = []
    if ident.identified is not None and data is not None:
        header = (
            f"{ident.machine.name}, identified by backhoe identify from "
            f"{ident.settings.get('log', 'a log')} ({ident.friction or 'no'} friction; "
            f"{'consistent SDP' if ident.consistent is not None else 'weighted least squares'})"
        )
        text = to_toml(updated_machine_table(ident, data, source=source), header=header)
        _write(out / MACHINE_FILE, text)
        written.append(os.fspath(out / MACHINE_FILE))
    _write(out / REPORT_JSON, json.dumps(report_data(ident), indent=2) + "\n")
    written.append(os.fspath(out / REPORT_JSON))
    return written


def _write(path: Path, text: str) -> None:
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as err:
        raise InputError(f"{os.fspath(path)!r}: cannot be written ({err.strerror})") from None
