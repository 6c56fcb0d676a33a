"""Reports of a cycle analysis: the JSON the CLI prints, a CSV table and a terminal summary.

Arrays stay in SI units and radians in the JSON and CSV (every CSV column names its unit);
only :func:`summary_table` converts to display units (degrees, kN, MPa, L/min, kJ, kW), and it
labels each of them.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from backhoe.cycles.pump import PumpDemand, pump_demand
from backhoe.report.common import CYLINDER_NAMES, pose_label, table, write_columns

__all__ = [
    "result_json",
    "write_csv",
    "summary_table",
    "relief_lines",
    "pump_lines",
    "pump_of",
    "CYLINDER_NAMES",
]

_TERMS = ("inertia", "coriolis", "gravity", "load")

# CylinderState field -> (CSV column prefix, unit)
_CYL_FIELDS = {
    "length": ("s", "m"),
    "velocity": ("sd", "m/s"),
    "acceleration": ("sdd", "m/s^2"),
    "moment_arm": ("ds_dq", "m/rad"),
    "force": ("f", "N"),
    "cap_pressure": ("p_cap", "Pa"),
    "rod_pressure": ("p_rod", "Pa"),
    "flow": ("flow", "m^3/s"),
    "power": ("power", "W"),
    "pressure_ratio": ("pressure_ratio", "1"),
}

_ENERGY_UNIT = "J"


def _list(a) -> list:
    """A nested list of plain Python floats (ints stay ints)."""
    arr = np.asarray(a)
    if arr.dtype.kind in "iub":
        return arr.astype(int).tolist()
    return arr.astype(float).tolist()


def result_json(result, machine) -> dict:
    """The JSON-able dict of a :class:`~backhoe.cycle.CycleResult` (``backhoe cycle --json``).

    Arrays are time-major lists (one entry per sample), in SI units and radians; ``units`` gives
    the unit of every key (a dict of units for the dict-valued keys).
    """
    traj = result.trajectory
    terms = result.terms
    cyl = result.cylinders
    out = {
        "machine": machine.name,
        "cycle": traj.name,
        "conventions": result.conventions,
        "method": result.method,
        "joint_names": list(machine.joint_names),
        "t": _list(traj.t),
        "q": _list(traj.q),
        "qd": _list(traj.qd),
        "qdd": _list(traj.qdd),
        "tau": _list(terms.tau),
        **{name: _list(getattr(terms, name)) for name in _TERMS},
        "cylinders": (None if cyl is None else {f: _list(getattr(cyl, f)) for f in _CYL_FIELDS}),
        "tip": _list(result.tip),
        "soil_force": _list(result.soil_force),
        "soil": _soil_json(result),
        "payload": None if result.terms.payload is None else _list(result.terms.payload),
        "joint_power": _list(result.joint_power),
        "hydraulic_power": (
            None if result.hydraulic_power is None else _list(result.hydraulic_power)
        ),
        "energy": {k: _list(v) for k, v in result.energy.items()},
        "segment": _list(traj.segment),
        "segment_names": list(traj.segment_names),
        "peaks": [p.as_dict() for p in result.peaks],
    }
    pump = pump_of(result, machine)
    limits = {**_limits_json(result), "pump": None if pump is None else pump.as_dict()}
    out = {**limits, **out}  # the limits lead
    out["units"] = {
        "within_relief": None,
        "pump": dict(PumpDemand.UNITS),
        "relief": {
            "relief": "Pa",
            "share_of_time": "1 (fraction of the duration)",
            "worst": {"t": "s", "pressure": "Pa", "ratio": "1 (pressure / relief)"},
        },
        "machine": None,
        "cycle": None,
        "conventions": None,
        "method": None,
        "joint_names": None,
        "t": "s",
        "q": "rad",
        "qd": "rad/s",
        "qdd": "rad/s^2",
        "tau": "N m",
        **{name: "N m" for name in _TERMS},
        "cylinders": {f: unit for f, (_, unit) in _CYL_FIELDS.items()},
        "tip": "m",
        "soil_force": "N",
        "soil": {
            "depth": "m",
            "rake": "rad",
            "horizontal": "N",
            "vertical": "N (up)",
            "tangential": "N",
            "normal": "N",
            "failure_angle": "rad",
            "swept_volume": "m^3",
            "payload_volume": "m^3",
            "payload_mass": "kg",
            "surcharge": "Pa",
            "cutting": None,
        },
        "payload": "N m",
        "joint_power": "W",
        "hydraulic_power": "W",
        "energy": {k: _ENERGY_UNIT for k in result.energy},
        "segment": "index into segment_names",
        "segment_names": None,
        "peaks": "each peak's own 'unit'; 't' in s, 'q_deg' in deg",
        "units": None,
    }
    return out


def pump_of(result, machine) -> PumpDemand | None:
    """The cycle's pump demand (:func:`backhoe.pump_demand`), or None for a machine without a
    ``[circuit]`` section."""
    if machine.circuit is None or result.cylinders is None:
        return None
    return pump_demand(machine, result)


def _limits_json(result) -> dict:
    """``within_relief`` (null without hydraulics) and ``relief``: per cylinder the share of
    time above relief pressure and the worst instant."""
    if result.relief is None:
        return {"within_relief": None, "relief": None}
    return {
        "within_relief": bool(result.within_relief),
        "relief": [r.as_dict() for r in result.relief],
    }


def _cycle_columns(result, machine):
    """[(header, (N,) array)] in column order."""
    traj = result.trajectory
    names = machine.joint_names
    cols = [("t [s]", traj.t)]
    for key, unit in (("q", "rad"), ("qd", "rad/s"), ("qdd", "rad/s^2")):
        arr = getattr(traj, key)
        cols += [(f"{key}_{j} [{unit}]", arr[:, i]) for i, j in enumerate(names)]
    cols += [(f"tau_{j} [N m]", result.terms.tau[:, i]) for i, j in enumerate(names)]
    for term in _TERMS:
        arr = getattr(result.terms, term)
        cols += [(f"tau_{term}_{j} [N m]", arr[:, i]) for i, j in enumerate(names)]
    if result.cylinders is not None:
        for field, (prefix, unit) in _CYL_FIELDS.items():
            arr = getattr(result.cylinders, field)
            cols += [(f"{prefix}_{c} [{unit}]", arr[:, i]) for i, c in enumerate(CYLINDER_NAMES)]
    cols.append(("joint_power [W]", result.joint_power))
    if result.hydraulic_power is not None:
        cols.append(("hydraulic_power [W]", result.hydraulic_power))
    pump = pump_of(result, machine)
    if pump is not None:
        cols += [("pump_flow_needed [m^3/s]", pump.flow_needed),
                 ("pump_pressure [Pa]", pump.pump_pressure),
                 ("pump_power_needed [W]", pump.power_needed)]  # fmt: skip
    cols += [(f"energy_{k} [{_ENERGY_UNIT}]", v) for k, v in result.energy.items()]
    cols += [(f"tip_{a} [m]", result.tip[:, i]) for i, a in enumerate("xyz")]
    cols += [(f"soil_f{a} [N]", result.soil_force[:, i]) for i, a in enumerate("xyz")]
    if result.soil is not None:
        sp = result.soil
        cols += [("depth [m]", sp.depth), ("rake [rad]", sp.rake), ("cutting", sp.cutting.astype(int)),
                 ("swept_volume [m^3]", sp.swept_volume), ("payload_volume [m^3]", sp.payload_volume),
                 ("payload_mass [kg]", sp.payload_mass), ("surcharge [Pa]", sp.surcharge)]  # fmt: skip
        cols += [
            (f"tau_payload_{j} [N m]", result.terms.payload[:, i])
            for i, j in enumerate(machine.joint_names)
        ]
    cols.append(("segment", traj.segment))
    return cols


def write_csv(result, machine, path) -> Path:
    """Write one row per sample, the header naming each column and its unit; returns the path.

    Columns: ``t [s]``; ``q_<joint> [rad]``, ``qd_<joint> [rad/s]``, ``qdd_<joint> [rad/s^2]``;
    ``tau_<joint> [N m]`` and its terms ``tau_<term>_<joint> [N m]``; with hydraulics, per
    cylinder ``s_`` [m], ``sd_`` [m/s], ``sdd_`` [m/s^2], ``ds_dq_`` [m/rad], ``f_`` [N],
    ``p_cap_``, ``p_rod_`` [Pa], ``flow_`` [m^3/s], ``power_`` [W] and ``pressure_ratio_`` [1];
    ``joint_power [W]``, ``hydraulic_power [W]``; with a circuit ``pump_flow_needed [m^3/s]``,
    ``pump_pressure [Pa]`` and ``pump_power_needed [W]`` (:func:`backhoe.pump_demand`); the cumulative energies [J], ``tip_x`` ...
    [m] and ``soil_fx`` ... [N] in the base frame, and the segment index.
    """
    return write_columns(path, _cycle_columns(result, machine))


def _unloaded_note(result) -> list[str]:
    """Say so when nothing loads the bucket: a soil cycle run without a soil model."""
    if result.soil is None and all(load is None for load in result.trajectory.loads):
        return ["no soil load: the cycle has no constant loads and no soil model was given"]
    return []


def relief_lines(result) -> list[str]:
    """The summary's first lines: whether the cycle stays within the relief pressures and, for
    each cylinder that does not, the share of time above relief and the worst instant."""
    if result.relief is None:
        return ["relief pressures: not checked (the machine has no [hydraulics] section)"]
    over = [r for r in result.relief if r.exceeded]
    if not over:
        worst = max(result.relief, key=lambda r: r.ratio)
        return [
            f"within relief pressures: yes (highest {worst.ratio:.2f} x relief, {worst.cylinder} "
            f"{worst.chamber} side at t = {worst.t:.2f} s)"
        ]
    lines = [
        f"within relief pressures: NO, {len(over)} of {len(result.relief)} cylinders above relief:"
    ]
    rows = [
        [r.cylinder, f"{r.share * 100:.1f}", f"{r.t:.2f}", r.chamber, f"{r.pressure / 1e6:.2f}",
         f"{r.relief / 1e6:.1f}", f"{r.ratio:.2f}"]
        for r in over
    ]  # fmt: skip
    header = ["cylinder", "time over [%]", "worst at t [s]", "side", "p [MPa]", "relief [MPa]",
              "p/relief"]  # fmt: skip
    return lines + table(header, rows)


def pump_lines(pump: PumpDemand | None, machine) -> list[str]:
    """Whether the pump delivers the cycle's flow (and power), and the shortest cycle time it
    allows; no lines without a circuit."""
    if pump is None:
        return []
    yes = "yes" if pump.deliverable else "NO"
    lines = [
        f"pump: needs up to {pump.peak_flow * 6e4:.2f} L/min at t = {pump.peak_flow_time:.2f} s "
        f"of {pump.flow_available * 6e4:.2f} L/min available (deliverable: {yes});",
        f"  shortest cycle time the pump allows: {pump.shortest_cycle_time:.2f} s "
        f"(limited by {pump.limited_by}; the cycle takes {pump.duration:.2f} s);",
    ]
    power = (
        f"  shaft power up to {pump.peak_power / 1e3:.2f} kW at t = {pump.peak_power_time:.2f} s"
    )
    if pump.power_available is None:
        lines.append(power + " (the pump has no power limit)")
    else:
        lines.append(power + f" of {pump.power_available / 1e3:.2f} kW")
    p_max = float(pump.pump_pressure.max())
    if pump.pressure_available is not None and p_max > pump.pressure_available:
        lines.append(
            f"  (pump pressure needed up to {p_max / 1e6:.2f} MPa, above its "
            f"{pump.pressure_available / 1e6:.1f} MPa cut-off: the cycle is beyond relief)"
        )
    if machine.n == 4:
        lines.append("  (boom, arm and bucket only: the swing motor's flow is not modelled)")
    return lines


def summary_table(result, machine) -> str:
    """A readable summary of a cycle for the terminal (display units, each labelled)."""
    traj = result.trajectory
    t = traj.t
    peaks = {(p.quantity, p.item): p for p in result.peaks}
    lines = [
        f"cycle '{traj.name or '?'}' on machine '{machine.name}' "
        f"({result.method}, {result.conventions} conventions)",
        *relief_lines(result),
        *pump_lines(pump_of(result, machine), machine),
        f"duration {t[-1] - t[0]:.3f} s, {t.size} samples, segments: "
        + ", ".join(traj.segment_names),
        *_unloaded_note(result),
        "",
        "joint torque, peak |tau| (signed value) and when it occurs:",
    ]
    rows = []
    for j in machine.joint_names:
        p = peaks[("joint torque", j)]
        rows.append([j, f"{p.value:+.1f}", f"{p.t:.3f}", pose_label(machine, p.q)])
    lines += table(["joint", "tau [N m]", "t [s]", "pose"], rows)

    cyl = result.cylinders
    if cyl is not None:
        hyd = machine.require_hydraulics()
        lines += ["", "cylinders, peak |value| over the cycle (ratio = pressure / relief):"]
        rows = []
        for i, c in enumerate(CYLINDER_NAMES):
            relief = hyd.cylinders[i].relief_pressure
            f = peaks[("cylinder force", c)]
            pc = peaks[("cap pressure", c)]
            pr = peaks[("rod pressure", c)]
            fl = peaks[("flow", c)]
            rows.append(
                [
                    c,
                    f"{f.value / 1e3:+.2f}",
                    f"{f.t:.2f}",
                    f"{pc.value / 1e6:.2f}",
                    f"{pc.value / relief:.2f}",
                    f"{pr.value / 1e6:.2f}",
                    f"{pr.value / relief:.2f}",
                    f"{relief / 1e6:.1f}",
                    f"{fl.value * 6e4:.2f}",
                ]
            )
        lines += table(
            [
                "cylinder",
                "force [kN]",
                "at t [s]",
                "p_cap [MPa]",
                "cap/relief",
                "p_rod [MPa]",
                "rod/relief",
                "relief [MPa]",
                "flow [L/min]",
            ],
            rows,
        )

    e = {k: float(v[-1]) for k, v in result.energy.items()}
    lines += ["", "energy over the cycle (end values) [kJ]:"]
    labels = {
        "actuator_work": "actuator work",
        "potential": "potential energy gained",
        "kinetic": "kinetic energy gained",
        "soil_work": "work against the soil",
        "payload_work": "work on the payload",
    }
    lines += table(
        ["quantity", "[kJ]"],
        [[labels.get(k, k), f"{v / 1e3:+.3f}"] for k, v in e.items()],
    )
    pw = peaks[("joint power", "total")]
    lines += ["", f"peak joint power {pw.value / 1e3:+.3f} kW at t = {pw.t:.3f} s"]
    if result.hydraulic_power is not None:
        i = int(np.nanargmax(result.hydraulic_power))
        lines.append(
            f"peak hydraulic power {result.hydraulic_power[i] / 1e3:.3f} kW at t = {t[i]:.3f} s"
        )
    if result.soil is not None:
        sp = result.soil
        F = np.linalg.norm(result.soil_force, axis=1)
        i = int(np.argmax(F))
        lines += [
            "",
            f"soil ({result.soil_model}): peak soil force {F[i] / 1e3:.3f} kN at t = {t[i]:.3f} s "
            f"(depth {sp.depth[i]:.3f} m, rake {math.degrees(sp.rake[i]):.1f} deg); "
            f"deepest cut {sp.depth.max():.3f} m; swept {sp.swept_volume[-1] * 1e3:.1f} L; "
            f"largest payload {sp.payload_mass.max():.1f} kg ({sp.payload_volume.max() * 1e3:.1f} L)",
        ]
    return "\n".join(lines)


def _soil_json(result):
    """The soil model's quantities along the cycle, or None for constant loads."""
    sp = result.soil
    if sp is None:
        return None
    keys = ("depth", "rake", "horizontal", "vertical", "tangential", "normal", "failure_angle",
            "swept_volume", "payload_volume", "payload_mass", "surcharge")  # fmt: skip
    out = {k: [None if not np.isfinite(x) else float(x) for x in getattr(sp, k)] for k in keys}
    out["cutting"] = [bool(x) for x in sp.cutting]
    out["model"] = result.soil_model
    return out
