"""The hydraulic part of a simulated run's report (``simulate(..., actuation="hydraulic")``):
its JSON arrays, CSV columns, summary lines and figures, which :mod:`backhoe.report.simulation`
adds to those of every run.

Arrays stay SI in the JSON and CSV (pressures [Pa gauge], flows [m^3/s], energies [J]); the
summary and the figures convert to MPa, L/min and kJ and label them. The relief settings drawn
and compared against are the machine's: ``circuit.reliefs.ports`` (3, 2) [Pa] cap then rod,
``circuit.reliefs.main`` [Pa] and ``circuit.pump.max_pressure`` [Pa], and the pump's flow
``circuit.pump.max_flow`` [m^3/s] (less at high pressure: backhoe.hydraulics.circuit.pump_flow).
"""

from __future__ import annotations

import numpy as np

from backhoe.hydraulics.circuit import pump_flow
from backhoe.report.common import CYL_COLORS, CYLINDER_NAMES, finish
from backhoe.report.common import table as _table
from backhoe.sim.hydraulic import ENERGY_TERMS

__all__ = ["JSON_FIELDS", "UNITS", "is_hydraulic", "audit_json", "columns", "summary_lines",
           "FIGURES"]  # fmt: skip

#: the result's arrays the JSON adds for a hydraulic run
JSON_FIELDS = ("pressure", "spool", "spool_command", "pump_pressure", "pump_flow", "relief_flow")

UNITS = {
    "pressure": "Pa gauge (per cylinder boom, arm, bucket: cap then rod)",
    "spool": "-1..1 (boom, arm, bucket; > 0 extends)",
    "spool_command": "-1..1 (boom, arm, bucket)",
    "pump_pressure": "Pa gauge",
    "pump_flow": "m^3/s (delivered)",
    "relief_flow": "m^3/s (port reliefs per cylinder)",
    "energy_audit": "J (pump_shaft = the sum of the other terms but actuator_work)",
}

MPA, LPM, KJ = 1e6, 6e4, 1e3  # Pa per MPa, (L/min) per (m^3/s), J per kJ

# labels of the audit's terms (docstring of backhoe.sim.hydraulic.energy_audit)
_TERM_LABELS = {
    "pump_shaft": "pump shaft",
    "pump_loss": "pump losses",
    "throttling": "throttling (valves)",
    "relief": "reliefs",
    "make_up": "make-up checks",
    "leakage": "leakage",
    "compression": "oil compression (stored)",
    "cylinder_friction": "cylinder friction",
    "joint_friction": "joint friction",
    "end_stops": "end-stops",
    "soil": "soil / tip load",
    "mechanical": "mechanical (stored)",
    "residual": "residual",
    "actuator_work": "actuator work",
}


def is_hydraulic(result) -> bool:
    return getattr(result, "actuation", "torque") == "hydraulic"


def audit_json(result):
    """The energy audit as {term: J or None (non-finite)}, a list of them when batched."""

    def one(d):
        return {k: (float(d[k]) if np.isfinite(d[k]) else None) for k in ENERGY_TERMS}

    audit = result.energy_audit
    return [one(d) for d in audit] if isinstance(audit, list) else one(audit)


def columns(result) -> list:
    """CSV columns [(header with unit, (N,) array)] of one hydraulic rollout."""
    cols = []
    for i, c in enumerate(CYLINDER_NAMES):
        cols += [(f"p_cap_{c} [Pa]", result.pressure[:, i, 0]),
                 (f"p_rod_{c} [Pa]", result.pressure[:, i, 1])]  # fmt: skip
    cols += [(f"spool_{c} [-]", result.spool[:, i]) for i, c in enumerate(CYLINDER_NAMES)]
    cols += [(f"spool_command_{c} [-]", result.spool_command[:, i])
             for i, c in enumerate(CYLINDER_NAMES)]  # fmt: skip
    cols += [(f"relief_flow_{c} [m^3/s]", result.relief_flow[:, i])
             for i, c in enumerate(CYLINDER_NAMES)]  # fmt: skip
    cols += [("pump_pressure [Pa]", result.pump_pressure), ("pump_flow [m^3/s]", result.pump_flow)]
    return cols


# --- summary ------------------------------------------------------------------------------


def _peak(t, x):
    """(max of x ignoring NaN, the time of it) or (nan, nan)."""
    if not np.any(np.isfinite(x)):
        return float("nan"), float("nan")
    k = int(np.nanargmax(x))
    return float(x[k]), float(t[k])


def summary_lines(result, machine) -> list[str]:
    """The hydraulic lines of the summary of one rollout (display units, labelled)."""
    return _pressure_lines(result, machine) + _pump_lines(result, machine) + _audit_lines(result)


def _pressure_lines(result, machine) -> list[str]:
    t, p = result.t, result.pressure
    ports = np.asarray(machine.circuit.reliefs.ports)
    dt = np.diff(t, prepend=t[0])
    rows, over = [], []
    for i, c in enumerate(CYLINDER_NAMES):
        row = [c]
        for side in (0, 1):
            v, at = _peak(t, p[:, i, side])
            row += [f"{v / MPA:.2f}", f"{at:.3f}", f"{ports[i, side] / MPA:.1f}",
                    f"{v / ports[i, side]:.2f}"]  # fmt: skip
        relieved = np.nansum(result.relief_flow[:, i] * dt)
        row.append(f"{relieved * 1e3:.3g}")
        rows.append(row)
        if relieved > 0:
            over.append(c)
    lines = ["", "chamber pressure, peak against its port relief:"]
    lines += _table(["cylinder", "cap [MPa]", "at t [s]", "relief [MPa]", "ratio",
                     "rod [MPa]", "at t [s]", "relief [MPa]", "ratio", "relieved [L]"], rows)  # fmt: skip
    lines.append(
        "port reliefs passed oil on: " + (", ".join(over) if over else "none (never reached)")
    )
    return lines


def _pump_lines(result, machine) -> list[str]:
    t, pump, main = result.t, machine.circuit.pump, machine.circuit.reliefs.main
    pp, at_p = _peak(t, result.pump_pressure)
    qq, at_q = _peak(t, result.pump_flow)
    mean = float(np.nanmean(result.pump_flow)) if result.t.size else float("nan")
    cut = "" if pump.max_pressure is None else f", cut-off {pump.max_pressure / MPA:.1f} MPa"
    return [
        "",
        f"pump pressure: peak {pp / MPA:.2f} MPa at t = {at_p:.3f} s (main relief "
        f"{main / MPA:.1f} MPa{cut})",
        f"pump flow: peak {qq * LPM:.2f} L/min at t = {at_q:.3f} s, mean {mean * LPM:.2f} L/min, "
        f"of {pump.max_flow * LPM:.2f} L/min available (peak {qq / pump.max_flow * 100:.0f} %)",
    ]


def _audit_lines(result) -> list[str]:
    audit = result.energy_audit
    shaft = audit["pump_shaft"]

    def share(v):
        return f"{v / shaft * 100:.2f}" if shaft > 0 else "-"

    rows = [[_TERM_LABELS[k], f"{audit[k] / KJ:.3f}", share(audit[k])]
            for k in ENERGY_TERMS if k != "actuator_work"]  # fmt: skip
    residual = f"{audit['residual'] / shaft * 100:.3g} %" if shaft > 0 else "(no pump energy)"
    lines = ["", "energy audit (pump shaft = the terms below it):"]
    lines += _table(["term", "energy [kJ]", "% of pump shaft"], rows)
    lines.append(
        f"residual {residual} of the pump shaft energy; actuator work (piston "
        f"pressure work) {audit['actuator_work'] / KJ:.3f} kJ"
    )
    return lines


# --- figures ------------------------------------------------------------------------------


def _fig_pressures(plt, result, machine, title):
    t, p = result.t, result.pressure / MPA
    ports = np.asarray(machine.circuit.reliefs.ports) / MPA
    main = machine.circuit.reliefs.main / MPA
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True, constrained_layout=True)
    for i, (ax, c) in enumerate(zip(axes, CYLINDER_NAMES, strict=True)):
        col = CYL_COLORS[c]
        ax.plot(t, p[:, i, 0], color=col, lw=1.4, label="cap side")
        ax.plot(t, p[:, i, 1], color=col, lw=1.0, ls="--", label="rod side")
        ax.axhline(ports[i, 0], color="k", ls=":", lw=1.0,
                   label=f"port relief cap {ports[i, 0]:.1f} MPa")  # fmt: skip
        ax.axhline(ports[i, 1], color="0.4", ls="-.", lw=1.0,
                   label=f"port relief rod {ports[i, 1]:.1f} MPa")  # fmt: skip
        ax.axhline(main, color="tab:red", ls="--", lw=1.0, label=f"main relief {main:.1f} MPa")
        finish(ax, f"{c} chamber\npressure [MPa]")
    axes[-1].set_xlabel("time t [s]")
    title(fig, "chamber pressures and the relief settings")
    return fig


def _fig_spools(plt, result, machine, title):
    t = result.t
    fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True, constrained_layout=True)
    for i, (ax, c) in enumerate(zip(axes, CYLINDER_NAMES, strict=True)):
        ax.plot(t, result.spool_command[:, i], color="0.6", lw=2.4, label="command")
        ax.plot(t, result.spool[:, i], color=CYL_COLORS[c], lw=1.2, label="position")
        ax.axhline(0, color="0.6", lw=0.6)
        ax.set_ylim(-1.05, 1.05)
        finish(ax, f"{c} spool [-]\n(> 0 extends)")
    axes[-1].set_xlabel("time t [s]")
    title(fig, "spool positions and commands")
    return fig


def _fig_pump(plt, result, machine, title):
    t, pump = result.t, machine.circuit.pump
    fig, (axq, axp) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True, constrained_layout=True)
    axq.plot(t, result.pump_flow * LPM, color="tab:blue", lw=1.4, label="delivered")
    axq.plot(t, pump_flow(result.pump_pressure, pump) * LPM, color="tab:blue", ls=":", lw=1.0,
             label="available at this pressure")  # fmt: skip
    axq.axhline(pump.max_flow * LPM, color="tab:red", ls="--", lw=1.2,
                label=f"max flow {pump.max_flow * LPM:.1f} L/min")  # fmt: skip
    finish(axq, "pump flow [L/min]")
    axp.plot(t, result.pump_pressure / MPA, color="k", lw=1.4, label="pump pressure")
    main = machine.circuit.reliefs.main / MPA
    axp.axhline(main, color="tab:red", ls="--", lw=1.0, label=f"main relief {main:.1f} MPa")
    if pump.max_pressure is not None:
        axp.axhline(pump.max_pressure / MPA, color="tab:orange", ls="-.", lw=1.0,
                    label=f"pump cut-off {pump.max_pressure / MPA:.1f} MPa")  # fmt: skip
    finish(axp, "pump pressure [MPa]")
    axp.set_xlabel("time t [s]")
    title(fig, "pump flow and pressure")
    return fig


def _fig_energy_flow(plt, result, machine, title):
    """A waterfall from the pump shaft energy through each term down to zero (Sankey-like)."""
    audit = result.energy_audit
    terms = [k for k in ENERGY_TERMS if k not in ("pump_shaft", "actuator_work")]
    shaft = audit["pump_shaft"] / KJ
    fig, ax = plt.subplots(figsize=(10, 6.5), constrained_layout=True)
    labels = [_TERM_LABELS["pump_shaft"]] + [_TERM_LABELS[k] for k in terms]
    ax.barh(0, shaft, color="0.3")
    ax.text(shaft, 0, f" {shaft:.2f} kJ", va="center", fontsize=8)
    left = shaft
    for y, k in enumerate(terms, start=1):
        v = audit[k] / KJ
        left -= v
        ax.barh(y, v, left=left, color="tab:red" if k == "residual" else "tab:blue")
        pct = f" ({v / shaft * 100:.1f} %)" if shaft > 0 else ""
        ax.text(max(left, left + v), y, f" {v:.3f} kJ{pct}", va="center", fontsize=8)
    ax.set_yticks(range(len(labels)), labels)
    ax.invert_yaxis()
    ax.axvline(0, color="0.6", lw=0.6)
    ax.set_xlabel("energy [kJ] (each bar takes its term out of the pump shaft energy)")
    ax.grid(alpha=0.3, axis="x")
    title(fig, "energy flow from the pump shaft")
    return fig


#: (file name, maker) of the hydraulic figures, in order
FIGURES = (
    ("pressures.png", _fig_pressures),
    ("spools.png", _fig_spools),
    ("pump.png", _fig_pump),
    ("energy-flow.png", _fig_energy_flow),
)
