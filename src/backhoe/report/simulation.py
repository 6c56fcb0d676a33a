"""Reports of a simulated run (:func:`backhoe.simulate`): JSON, CSV, a terminal summary, figures.

As in :mod:`backhoe.report`, arrays stay in SI units and radians in the JSON and CSV (every CSV
column names its unit); only :func:`sim_summary` and the figures convert to display units
(degrees, kN, kN m, L, kJ) and label each of them. Non-finite numbers (a run that blew up)
become ``null`` in the JSON and ``nan`` in the CSV.

The CSV and the figures describe one rollout; a batched result (q of shape (B, N, n)) is
refused with an :class:`~backhoe.errors.InputError`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from backhoe.dynamics import api as dyn
from backhoe.errors import InputError
from backhoe.hydraulics.geometry import cylinder_kinematics
from backhoe.report import hydraulic as hydreport
from backhoe.report.common import (
    CYL_COLORS,
    CYLINDER_NAMES,
    DPI,
    finish,
    joint_color,
    plot_joints,
    plot_soil_force,
    pyplot,
    save_figures,
    write_columns,
)
from backhoe.report.common import table as _table

__all__ = ["sim_json", "write_sim_csv", "sim_summary", "write_sim_figures", "figure_count"]

_FIELDS = ("t", "q", "qd", "qdd", "q_ref", "qd_ref", "tau", "tau_command", "cylinder_force",
           "soil_force", "payload_volume", "energy")  # fmt: skip

_UNITS = {
    "t": "s",
    "q": "rad",
    "qd": "rad/s",
    "qdd": "rad/s^2",
    "q_ref": "rad",
    "qd_ref": "rad/s",
    "tau": "N m (applied, after the force limits)",
    "tau_command": "N m (asked by the controller)",
    "cylinder_force": "N (> 0 pushes; boom, arm, bucket)",
    "soil_force": "N (base frame x, y, z)",
    "payload_volume": "m^3",
    "energy": "J (kinetic plus potential)",
    "end_stop_events": "t in s",
    "tracking_error_max": "rad (max |q_ref - q| per joint)",
    "outcomes": "tracking_tolerance, tracking_error_max rad; tracking_exceeded_at s; shares 0-1",
}


def _clean(a):
    """Nested lists of plain floats; non-finite values become None."""
    arr = np.asarray(a, dtype=float)
    if arr.ndim == 0:
        x = float(arr)
        return x if math.isfinite(x) else None
    if np.all(np.isfinite(arr)):
        return arr.tolist()
    return [_clean(x) for x in arr]


def _opt(a):
    return None if a is None else _clean(a)


def _tracking_error(result):
    """|q_ref - q| (N, n) or (B, N, n), or None for a passive run."""
    if result.q_ref is None:
        return None
    return np.abs(result.q_ref - result.q)


def _max_error(result):
    err = _tracking_error(result)
    if err is None:
        return None
    with np.errstate(invalid="ignore"):
        return np.nanmax(err, axis=-2) if err.shape[-2] else np.zeros(err.shape[-1])


def _single(result, what: str) -> None:
    if np.ndim(result.q) != 2:
        raise InputError(
            f"{what} describes one rollout; got a batched result with q of shape "
            f"{np.shape(result.q)} (take one rollout first)"
        )


def outcomes_json(o) -> dict | None:
    """The outcomes of a run as plain JSON values (None for NaN: never exceeded)."""
    if o is None:
        return None
    keys = ("success", "integration_ok", "tracking_ok", "force_limits_ok", "end_stops_ok")
    out = {k: None if getattr(o, k) is None else np.asarray(getattr(o, k)).tolist() for k in keys}
    for k in ("tracking_tolerance", "tracking_error_max", "tracking_exceeded_at",
              "force_limit_share", "end_stop_share"):  # fmt: skip
        out[k] = _opt(getattr(o, k))
    return out


def sim_json(result, machine, cycle_name, controller) -> dict:
    """The JSON-able dict of a :class:`~backhoe.simulate.SimulationResult`
    (``backhoe simulate --json``).

    Keys: the time series ``t``, ``q``, ``qd``, ``qdd``, ``q_ref`` and ``qd_ref`` (null when
    passive), ``tau``, ``tau_command``, ``cylinder_force`` (null without hydraulics),
    ``soil_force``, ``payload_volume``, ``energy``; ``end_stop_events`` as a list of
    ``{"t", "cylinder", "end"}``; ``success``, ``message``; first of all ``success``,
    ``verdict`` ("ok" or "FAILED: ..." naming what went wrong) and ``outcomes`` (each check of
    backhoe.sim.result: ``integration_ok``, ``tracking_ok``, ``force_limits_ok``,
    ``end_stops_ok``, null when not checked; ``tracking_tolerance`` [rad],
    ``tracking_error_max`` [rad], ``tracking_exceeded_at`` [s], ``force_limit_share`` per
    cylinder and ``end_stop_share`` per joint, shares of the samples in [0, 1]); ``tracking_error_max`` per joint
    [rad] (null when passive); ``machine``, ``joint_names``, ``cycle``, ``controller`` (null when
    passive) and ``units``. Time-major lists of plain floats (a leading rollout axis if batched).
    A hydraulic run adds ``actuation`` ("hydraulic"), ``pressure`` (N, 3, 2) [Pa] cap then rod,
    ``spool`` and ``spool_command`` (N, 3) [-1..1], ``pump_pressure`` (N,) [Pa], ``pump_flow``
    (N,) [m^3/s], ``relief_flow`` (N, 3) [m^3/s] and ``energy_audit`` {term: J}
    (backhoe.sim.hydraulic.ENERGY_TERMS; a list of them if batched).
    """
    out = {"success": bool(result.success), "verdict": result.verdict}
    out["outcomes"] = outcomes_json(result.outcomes)
    out.update({k: _opt(getattr(result, k)) for k in _FIELDS})
    out["end_stop_events"] = [
        {"t": float(t), "cylinder": str(c), "end": str(e)} for t, c, e in result.end_stop_events
    ]
    out["success"] = bool(result.success)
    out["message"] = str(result.message)
    out["tracking_error_max"] = _opt(_max_error(result))
    out["machine"] = machine.name
    out["joint_names"] = list(machine.joint_names)
    out["cycle"] = None if cycle_name is None else str(cycle_name)
    out["controller"] = None if controller is None else str(controller)
    out["units"] = dict(_UNITS)
    if hydreport.is_hydraulic(result):
        out["actuation"] = "hydraulic"
        out.update({k: _opt(getattr(result, k)) for k in hydreport.JSON_FIELDS})
        out["energy_audit"] = hydreport.audit_json(result)
        out["units"].update(hydreport.UNITS)
    return out


def _sim_columns(result, machine):
    names = machine.joint_names
    cols = [("t [s]", result.t)]

    def joint_cols(key, arr, unit):
        if arr is not None:
            cols.extend((f"{key}_{j} [{unit}]", arr[:, i]) for i, j in enumerate(names))

    joint_cols("q", result.q, "rad")
    joint_cols("q_ref", result.q_ref, "rad")
    joint_cols("qd", result.qd, "rad/s")
    joint_cols("qd_ref", result.qd_ref, "rad/s")
    joint_cols("qdd", result.qdd, "rad/s^2")
    if result.q_ref is not None:
        joint_cols("error", result.q_ref - result.q, "rad")
    joint_cols("tau", result.tau, "N m")
    joint_cols("tau_command", result.tau_command, "N m")
    if result.cylinder_force is not None:
        cols += [(f"f_{c} [N]", result.cylinder_force[:, i]) for i, c in enumerate(CYLINDER_NAMES)]
    cols += [(f"soil_f{a} [N]", result.soil_force[:, i]) for i, a in enumerate("xyz")]
    cols += [("payload_volume [m^3]", result.payload_volume), ("energy [J]", result.energy)]
    if hydreport.is_hydraulic(result):
        cols += hydreport.columns(result)
    return cols


def write_sim_csv(result, machine, path) -> Path:
    """Write one row per sample, the header naming each column and its unit; returns the path.

    Columns: ``t [s]``; per joint ``q_`` and ``q_ref_`` [rad], ``qd_`` and ``qd_ref_`` [rad/s],
    ``qdd_`` [rad/s^2], ``error_`` = q_ref - q [rad] (the reference columns only when
    controlled), ``tau_`` (applied) and ``tau_command_`` [N m]; per cylinder ``f_`` [N] (with
    hydraulics); ``soil_fx`` ... [N] (base frame), ``payload_volume [m^3]``, ``energy [J]``.
    """
    _single(result, "the CSV")
    cols = [(h, np.asarray(v, dtype=float)) for h, v in _sim_columns(result, machine)]
    return write_columns(path, cols)


def _capacities(machine):
    hyd = machine.hydraulics
    push = np.array([c.push_capacity for c in hyd.cylinders])
    pull = np.array([c.pull_capacity for c in hyd.cylinders])
    return push, pull


def sim_summary(result, machine, *, open_loop: bool = False) -> str:
    """A readable summary of one simulated run (display units, each labelled); `open_loop`:
    the run was driven by a spool log (against the cycle's reference, if any)."""
    _single(result, "the summary")
    t = result.t
    passive = result.q_ref is None
    hydraulic = hydreport.is_hydraulic(result)
    kind = "open-loop run" if open_loop else "closed-loop run"
    if passive:
        driven = hydraulic and bool(np.any(np.nan_to_num(result.spool_command) != 0))
        kind = "open-loop run" if driven else "passive run"
    lines = [
        result.verdict,
        f"{kind} of machine '{machine.name}': "
        f"{t[-1] - t[0]:.3f} s, {t.size} samples"
        + (f" (step {t[1] - t[0]:.4g} s)" if t.size > 1 else ""),
        f"success: {'yes' if result.success else 'NO'} (integrator: {result.message})",
    ]
    finite = np.all(np.isfinite(result.q), axis=1)
    if not passive:
        err = np.degrees(_max_error(result))
        rms = np.degrees(np.sqrt(np.nanmean((result.q_ref - result.q)[finite] ** 2, axis=0)))
        i_at = np.nanargmax(np.where(finite[:, None], _tracking_error(result), -1.0), axis=0)
        lines += ["", "tracking error q_ref - q:"]
        rows = [
            [j, f"{err[i]:.4g}", f"{t[i_at[i]]:.3f}", f"{rms[i]:.4g}"]
            for i, j in enumerate(machine.joint_names)
        ]
        lines += _table(["joint", "max |e| [deg]", "at t [s]", "rms [deg]"], rows)
    if hydraulic:
        lines += hydreport.summary_lines(result, machine)
    if not passive and not hydraulic:  # hydraulic: the command is the spools, not torques
        lines += ["", "joint torque, peak |value| (signed):"]
        rows = []
        for i, j in enumerate(machine.joint_names):
            ka = int(np.nanargmax(np.abs(np.where(finite, result.tau[:, i], 0.0))))
            kc = int(np.nanargmax(np.abs(np.where(finite, result.tau_command[:, i], 0.0))))
            rows.append(
                [
                    j,
                    f"{result.tau[ka, i] / 1e3:+.3f}",
                    f"{t[ka]:.3f}",
                    f"{result.tau_command[kc, i] / 1e3:+.3f}",
                    f"{t[kc]:.3f}",
                ]
            )
        lines += _table(
            ["joint", "applied [kN m]", "at t [s]", "commanded [kN m]", "at t [s]"], rows
        )
    if result.cylinder_force is not None and not passive and not hydraulic:
        f = np.where(finite[:, None], result.cylinder_force, 0.0)
        push, pull = _capacities(machine)
        lines += ["", "cylinder force (> 0 pushes) against the capacities at relief pressure:"]
        rows = []
        limited = []
        for i, c in enumerate(CYLINDER_NAMES):
            hi, lo = float(np.max(f[:, i])), float(np.min(f[:, i]))
            at = (f[:, i] >= push[i] * (1 - 1e-9)) | (f[:, i] <= -pull[i] * (1 - 1e-9))
            if at.any():
                limited.append(f"{c} {np.mean(at) * 100:.1f}% of the samples")
            rows.append(
                [
                    c,
                    f"{hi / 1e3:+.2f}",
                    f"{push[i] / 1e3:.2f}",
                    f"{max(hi, 0.0) / push[i]:.2f}",
                    f"{lo / 1e3:+.2f}",
                    f"{pull[i] / 1e3:.2f}",
                    f"{max(-lo, 0.0) / pull[i]:.2f}",
                ]
            )
        lines += _table(
            ["cylinder", "max [kN]", "push cap [kN]", "ratio", "min [kN]", "pull cap [kN]",
             "ratio"],
            rows,
        )  # fmt: skip
        lines.append(
            "at a force limit: " + (", ".join(limited) if limited else "never (limits not reached)")
        )
    F = np.linalg.norm(np.where(finite[:, None], result.soil_force, 0.0), axis=1)
    if F.size and (F.max() > 0 or np.nanmax(result.payload_volume) > 0):
        k = int(np.argmax(F))
        lines += [
            "",
            f"soil: peak force {F[k] / 1e3:.3f} kN at t = {t[k]:.3f} s; "
            f"largest payload {np.nanmax(result.payload_volume) * 1e3:.1f} L",
        ]
    if result.end_stop_events:
        ev = ", ".join(f"{c} {e} at {tt:.3f} s" for tt, c, e in result.end_stop_events[:6])
        more = len(result.end_stop_events) - 6
        lines += ["", f"stroke ends reached: {ev}" + (f" and {more} more" if more > 0 else "")]
    if passive:
        E = result.energy[finite]
        e0 = float(E[0])
        drift = E - e0
        k = int(np.argmax(np.abs(drift)))
        lines += [
            "",
            "energy (kinetic plus potential; not including the end-stop springs):",
            f"  start {e0:.3f} J, end {float(E[-1]):.3f} J, change {float(E[-1]) - e0:+.3f} J; "
            f"largest |E - E0| {abs(drift[k]):.4g} J at t = {t[finite][k]:.3f} s",
        ]
    return "\n".join(lines)


# --- figures ------------------------------------------------------------------------------


def _title(fig, machine, what, cycle_name, controller):
    run = f"cycle '{cycle_name}'" if cycle_name else "passive run" if controller is None else "run"
    ctrl = f", {controller}" if controller else ""
    fig.suptitle(f"{what}: {run} on '{machine.name}'{ctrl}", fontsize=11)


def _fig_tracking(plt, result, machine, title):

    t = result.t
    n = machine.n
    fig, axes = plt.subplots(
        n, 2, figsize=(12, 2.3 * n + 1.2), sharex=True, squeeze=False, constrained_layout=True
    )
    err = np.degrees(result.q_ref - result.q)
    for i, j in enumerate(machine.joint_names):
        col = joint_color(machine, i)
        ax = axes[i, 0]
        ax.plot(t, np.degrees(result.q_ref[:, i]), color="0.25", lw=2.6, label="reference q_ref")
        ax.plot(t, np.degrees(result.q[:, i]), color=col, lw=1.2, ls="--", label="simulated q")
        finish(ax, f"{j} angle [deg]", legend=False)
        ax.legend(fontsize=8, loc="best")
        ax = axes[i, 1]
        ax.plot(t, err[:, i], color=col, lw=1.2)
        ax.axhline(0, color="0.6", lw=0.6)
        finish(ax, f"{j} error q_ref - q [deg]", legend=False)
    axes[0, 0].set_title("joint angle: reference and simulated", fontsize=10)
    axes[0, 1].set_title("tracking error", fontsize=10)
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    title(fig, "joint tracking")
    return fig


def _fig_joints(plt, result, machine, title):

    t = result.t
    fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True, constrained_layout=True)
    panels = ((np.degrees(result.q), "angle q [deg]"), (np.degrees(result.qd), "rate qd [deg/s]"))
    plot_joints(axes, t, panels, machine)
    title(fig, "joint motion")
    return fig


def _fig_torques(plt, result, machine, title):

    t = result.t
    n = machine.n
    fig, axes = plt.subplots(
        n, 1, figsize=(10, 2.3 * n + 1), sharex=True, squeeze=False, constrained_layout=True
    )
    for i, (ax, j) in enumerate(zip(axes[:, 0], machine.joint_names, strict=True)):
        col = joint_color(machine, i)
        ax.plot(t, result.tau_command[:, i] / 1e3, color="0.55", lw=2.6, label="commanded")
        ax.plot(t, result.tau[:, i] / 1e3, color=col, lw=1.2, label="applied (after limits)")
        ax.axhline(0, color="0.6", lw=0.6)
        finish(ax, f"{j} torque [kN m]", legend=False)
        ax.legend(fontsize=8, loc="best")
    axes[-1, 0].set_xlabel("time t [s]")
    title(fig, "joint torque, commanded and applied")
    return fig


def _fig_cylinders(plt, result, machine, title):

    t = result.t
    f = result.cylinder_force / 1e3
    push, pull = _capacities(machine)
    k = machine.n - 3
    ok = np.all(np.isfinite(result.q), axis=1)
    cmd = np.full_like(f, np.nan)
    if ok.any():
        _, ds, _ = cylinder_kinematics(machine, result.q[ok])
        cmd[ok] = result.tau_command[ok, k:] / ds / 1e3
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True, constrained_layout=True)
    for i, (ax, c) in enumerate(zip(axes, CYLINDER_NAMES, strict=True)):
        col = CYL_COLORS[c]
        ax.plot(t, cmd[:, i], color="0.6", lw=2.6, label="commanded force")
        ax.plot(t, f[:, i], color=col, lw=1.2, label="applied force")
        ax.axhline(
            push[i] / 1e3, color=col, ls="--", lw=1.0, label=f"push capacity {push[i] / 1e3:.1f} kN"
        )
        ax.axhline(-pull[i] / 1e3, color=col, ls="-.", lw=1.0, label=f"pull capacity {pull[i] / 1e3:.1f} kN")  # fmt: skip
        ax.axhline(0, color="0.6", lw=0.6)
        finish(ax, f"{c} cylinder force [kN]\n(> 0 pushes)")
    axes[-1].set_xlabel("time t [s]")
    title(fig, "cylinder forces and their limits at relief pressure")
    return fig


def _fig_soil(plt, result, machine, title):

    t = result.t
    fig, (ax, axp) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True, constrained_layout=True)
    plot_soil_force(ax, t, result.soil_force)
    axp.plot(t, result.payload_volume * 1e3, color="tab:olive", lw=1.6, label="payload volume")
    if machine.bucket is not None:
        cap = machine.bucket.heaped_capacity * 1e3
        axp.axhline(cap, color="tab:olive", ls="--", lw=1.0, label=f"heaped capacity {cap:.1f} L")
    finish(axp, "payload in the bucket [L]")
    axp.set_xlabel("time t [s]")
    title(fig, "soil force and payload")
    return fig


def _fig_energy(plt, result, machine, title):

    t = result.t
    ok = np.all(np.isfinite(result.q), axis=1) & np.all(np.isfinite(result.qd), axis=1)
    K = np.full(t.shape, np.nan)
    P = np.full(t.shape, np.nan)
    if ok.any():
        K[ok] = dyn.kinetic_energy(machine, result.q[ok], result.qd[ok], method="lagrange-euler")
        P[ok] = dyn.potential_energy(machine, result.q[ok])
    E = result.energy
    fig, (ax, axd) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True, constrained_layout=True)
    ax.plot(t, E / 1e3, color="k", lw=2.2, label="total (kinetic + potential)")
    ax.plot(t, K / 1e3, color="tab:blue", lw=1.2, label="kinetic")
    ax.plot(t, P / 1e3, color="tab:green", lw=1.2, label="potential")
    finish(ax, "energy [kJ]")
    axd.plot(t, E - E[0], color="tab:red", lw=1.4, label="E(t) - E(0)")
    axd.axhline(0, color="0.6", lw=0.6)
    finish(axd, "energy change [J]\n(end stops, friction,\nintegration error)")
    axd.set_xlabel("time t [s]")
    title(fig, "mechanical energy")
    return fig


def write_sim_figures(
    result, machine, out_dir, progress=None, *, cycle_name=None, controller=None, dpi=DPI
) -> list[Path]:
    """Write the figures of one simulated run into out_dir; returns the paths written, in order.

    Closed-loop runs: ``tracking.png`` (q and q_ref per joint, and the tracking error in
    degrees), ``torques.png`` (applied against commanded torque per joint), ``cylinders.png``
    (applied and commanded cylinder forces with the push and pull capacities; machines with
    hydraulics only). Passive runs: ``joints.png`` (q and qd) and ``energy.png`` (kinetic,
    potential, total and its change). Both: ``soil.png`` (soil force and payload) when the run
    met soil (a non-zero soil force or payload). Hydraulic runs (see :mod:`.hydraulic`) draw no
    torques.png or cylinders.png (the command is the spools) but add ``pressures.png`` (chamber
    pressures against the port and main reliefs), ``spools.png`` (positions and commands),
    ``pump.png`` (flow against the available flow, pressure against the cut-off and main
    relief) and ``energy-flow.png`` (the energy audit from the pump shaft down, in kJ); a
    hydraulic run without a cycle counts as passive here. ``progress``, if given, is called as
    ``progress(name)`` after each file; ``cycle_name`` and ``controller`` go into the titles.
    """

    _single(result, "the figures")
    plt = pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    passive = result.q_ref is None
    torques = not passive and not hydreport.is_hydraulic(result)

    def title(fig, what):
        _title(fig, machine, what, cycle_name, None if passive else controller)

    makers = [
        ("tracking.png", None if passive else _fig_tracking),
        ("joints.png", _fig_joints if passive else None),
        ("torques.png", _fig_torques if torques else None),
        (
            "cylinders.png",
            _fig_cylinders if result.cylinder_force is not None and torques else None,
        ),
        ("soil.png", _fig_soil if _met_soil(result) else None),
        ("energy.png", _fig_energy if passive else None),
    ]
    if hydreport.is_hydraulic(result):
        makers += list(hydreport.FIGURES)
    return save_figures(plt, makers, out, dpi, progress, result, machine, title)


def _met_soil(result) -> bool:
    return bool(np.any(np.nan_to_num(result.soil_force) != 0)) or bool(
        np.nanmax(result.payload_volume, initial=0.0) > 0
    )


def figure_count(result) -> int:
    """How many files ``simulation.csv`` plus :func:`write_sim_figures` write for this result
    (for a progress bar)."""
    passive = result.q_ref is None
    hydraulic = hydreport.is_hydraulic(result)
    torques = not passive and not hydraulic
    count = 1 + (2 if passive else 1) + _met_soil(result)
    count += torques * (1 + (result.cylinder_force is not None))
    return count + hydraulic * len(hydreport.FIGURES)
