"""Figures of a cycle analysis (matplotlib, Agg backend, selected when a figure is drawn).

:func:`write_figures` writes ``joints.png``, ``torques.png``, ``cylinders.png`` (machines with
hydraulics), ``power.png``, ``pump-flow.png`` (machines with a circuit: the pump flow and shaft
power needed against what the pump gives), ``soil.png``, ``poses.png`` and optionally ``cycle.gif``. The machine
is drawn in its digging plane (the base frame of a 3-DOF machine, the frame after the swing of a
4-DOF one, :func:`backhoe.kinematics.digging_plane`): x forward, y up, in metres.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from backhoe.hydraulics.geometry import four_bar_joint
from backhoe.kinematics import digging_plane, frame_transforms
from backhoe.report.common import (
    CYL_COLORS,
    CYLINDER_NAMES,
    DPI,
    finish,
    plot_joints,
    plot_soil_force,
    pyplot,
    save_figures,
)
from backhoe.report.cycle import pump_of

__all__ = ["write_figures", "machine_points"]

_TERM_STYLE = {
    "inertia": dict(color="tab:blue"),
    "coriolis": dict(color="tab:orange"),
    "gravity": dict(color="tab:green"),
    "load": dict(color="tab:red"),
}


# --- geometry -----------------------------------------------------------------------------


def _in_plane(Tp_inv, T, p=(0.0, 0.0)):
    """Points p (2,) of frames T (N, 4, 4) -> digging-plane (x, y), (N, 2)."""
    h = np.array([p[0], p[1], 0.0, 1.0])
    return np.einsum("nij,nj->ni", Tp_inv, T @ h)[:, :2]


def machine_points(machine, q) -> dict:
    """Points to draw the machine in its digging plane, each (N, 2) [m], for poses q (N, n).

    Keys: ``joints`` (N, 4, 2) boom foot, arm pin, bucket pivot, tip; ``swing_base`` (the base
    origin, 4-DOF only); with hydraulics ``cyl_<name>`` (N, 2, 2) cap and rod ends, ``A``, ``K``,
    ``C`` (the bucket four-bar), ``brackets`` (N, b, 2, 2) joining off-axis pins to their link and
    ``shell`` (N, m, 2), a schematic bucket outline.
    """

    q = np.atleast_2d(np.asarray(q, dtype=float))
    k = machine.n - 3
    T = frame_transforms(machine, q)  # (N, n+1, 4, 4)
    Tp_inv = np.linalg.inv(T[:, k])
    bodies = {"base": T[:, k], "boom": T[:, k + 1], "arm": T[:, k + 2], "bucket": T[:, k + 3]}
    out = {"joints": np.stack([_in_plane(Tp_inv, bodies[b]) for b in bodies], axis=1)}
    if k:
        out["swing_base"] = _in_plane(Tp_inv, T[:, 0])
    hyd = machine.hydraulics
    if hyd is None:
        return out

    theta4 = q[:, k + 2] + machine.theta_offset[k + 2]
    K, _, _, C = four_bar_joint(machine, theta4)
    arm_T = bodies["arm"]

    def arm_pts(P):
        h = np.column_stack([P, np.zeros(len(P)), np.ones(len(P))])
        return np.einsum("nij,nj->ni", Tp_inv, np.einsum("nij,nj->ni", arm_T, h))[:, :2]

    out["K"], out["C"] = arm_pts(K), arm_pts(C)
    out["A"] = _in_plane(Tp_inv, arm_T, hyd.linkage.side_pivot)
    boom, arm, bkt = hyd.cylinders
    for c in (boom, arm):
        cap = _in_plane(Tp_inv, bodies[c.cap_body], c.cap_point)
        rod = _in_plane(Tp_inv, bodies[c.rod_body], c.rod_point)
        out[f"cyl_{c.name}"] = np.stack([cap, rod], axis=1)
    if bkt.cap_body == "arm":
        out["cyl_bucket"] = np.stack([_in_plane(Tp_inv, arm_T, bkt.cap_point), out["K"]], 1)
    else:
        out["cyl_bucket"] = np.stack([out["K"], _in_plane(Tp_inv, arm_T, bkt.rod_point)], 1)
    # brackets: each off-axis pin joined to the nearer end of the body that carries it
    ends = {"base": (0,), "boom": (0, 1), "arm": (1, 2), "bucket": (2, 3)}
    pins = [("arm", out["A"])]
    for c in (boom, arm, bkt):
        for body, pt in ((c.cap_body, c.cap_point), (c.rod_body, c.rod_point)):
            if body != "linkage":
                pins.append((body, _in_plane(Tp_inv, bodies[body], pt)))
    brackets = []
    for body, pin in pins:
        cand = out["joints"][:, list(ends[body])]  # (N, m, 2)
        near = np.argmin(np.linalg.norm(cand - pin[:, None], axis=-1), axis=1)
        brackets.append(np.stack([cand[np.arange(len(pin)), near], pin], axis=1))
    out["brackets"] = np.stack(brackets, axis=1)  # (N, b, 2, 2)
    # schematic bucket shell in the bucket frame (origin at the tooth tip, pivot at (-a4, 0)),
    # bulging to +y through the bucket pin, scaled to the bucket link
    a4 = machine.a[-1]
    c4 = np.asarray(hyd.linkage.bucket_pin, dtype=float)
    shell = [
        (-a4, 0.0),
        (c4[0], c4[1] - 0.05 * a4),
        (c4[0] - 0.03 * a4, c4[1] + 0.05 * a4),
        (-0.86 * a4, 0.37 * a4),
        (-0.6 * a4, 0.49 * a4),
        (-0.33 * a4, 0.46 * a4),
        (-0.13 * a4, 0.27 * a4),
        (-0.03 * a4, 0.09 * a4),
        (0.0, 0.0),
        (-hyd.tooth_length, -0.02 * a4),
        (-0.46 * a4, -0.11 * a4),
        (-0.95 * a4, -0.05 * a4),
    ]
    out["shell"] = np.stack([_in_plane(Tp_inv, bodies["bucket"], p) for p in shell], axis=1)
    return out


def _draw_machine(ax, machine, P, i, alpha=1.0, lw=9.0):
    """Draw pose i of machine_points P; returns nothing."""
    j = P["joints"][i]
    z = 2 if alpha >= 1 else 1
    if "swing_base" in P:
        b = P["swing_base"][i]
        ax.plot(
            [b[0], b[0], j[0, 0]],
            [b[1], j[0, 1], j[0, 1]],
            color="0.45",
            lw=lw * 0.6,
            alpha=alpha,
            solid_capstyle="round",
            zorder=z,
        )
    if "shell" in P:
        ax.fill(*P["shell"][i].T, fc="0.75", ec="0.35", lw=0.8, alpha=0.6 * alpha, zorder=z)
    # boom and arm as thick links, the bucket link (pivot to tip) thinner
    ax.plot(
        j[:3, 0],
        j[:3, 1],
        color="0.3",
        lw=lw,
        alpha=0.75 * alpha,
        solid_capstyle="round",
        zorder=z,
    )
    ax.plot(j[2:, 0], j[2:, 1], color="0.3", lw=lw * 0.45, alpha=0.75 * alpha, zorder=z)
    if machine.hydraulics is not None:
        for a, b in P["brackets"][i]:
            ax.plot(*np.c_[a, b], color="0.4", lw=lw * 0.3, alpha=0.8 * alpha, zorder=z)
        for c in machine.hydraulics.cylinders:
            cap, rod = P[f"cyl_{c.name}"][i]
            e = (rod - cap) / np.linalg.norm(rod - cap)
            end = cap + (c.length_min - 0.03) * e
            ax.plot(
                *np.c_[cap, end],
                color=CYL_COLORS[c.name],
                lw=lw * 0.7,
                solid_capstyle="butt",
                alpha=0.9 * alpha,
                zorder=z + 1,
            )
            ax.plot(*np.c_[cap, rod], color="0.1", lw=lw * 0.22, alpha=alpha, zorder=z + 2)
        for a, b, col in (("A", "K", "tab:purple"), ("K", "C", "tab:orange")):
            ax.plot(
                *np.c_[P[a][i], P[b][i]],
                color=col,
                lw=lw * 0.3,
                alpha=alpha,
                zorder=z + 3,
            )
    ax.plot(
        j[:3, 0],
        j[:3, 1],
        "o",
        ms=lw * 0.45,
        mfc="white",
        mec="k",
        alpha=alpha,
        zorder=z + 4,
    )
    ax.plot(*j[3], "kx", ms=lw * 0.6, alpha=alpha, zorder=z + 4)


def _machine_limits(P, tip, pad=0.15):
    pts = [P["joints"].reshape(-1, 2), tip]
    for key in ("swing_base", "shell", "cyl_boom", "cyl_arm", "cyl_bucket"):
        if key in P:
            pts.append(P[key].reshape(-1, 2))
    allp = np.concatenate(pts)
    allp = allp[np.all(np.isfinite(allp), axis=1)]
    lo, hi = allp.min(0) - pad, allp.max(0) + pad
    return (lo[0], hi[0]), (lo[1], hi[1])


def _plane_tip(machine, result):

    Tp = digging_plane(machine, result.trajectory.q)
    h = np.column_stack([result.tip, np.ones(len(result.tip))])
    return np.einsum("nij,nj->ni", np.linalg.inv(Tp), h)[:, :2]


def _plane_labels(ax, machine):
    what = "base frame {0}" if machine.n == 3 else "digging plane, frame {1} after the swing"
    ax.set_xlabel(f"x [m] (forward; {what})")
    ax.set_ylabel("y [m] (up)")


# --- time plots ---------------------------------------------------------------------------


def _segments(ax, result, names=False):
    """Vertical lines at segment boundaries; segment names just above the axis."""
    t = result.trajectory.t
    seg = result.trajectory.segment
    change = np.flatnonzero(np.diff(seg)) + 1
    edges = [0, *change.tolist(), len(t) - 1]
    for i in change:
        ax.axvline(t[i - 1], color="0.5", lw=0.8, ls="--", zorder=0)
    if not names:
        return
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        name = result.trajectory.segment_names[int(seg[a])]
        ax.text(
            0.5 * (t[a] + t[b]),
            1.01,
            name,
            transform=ax.get_xaxis_transform(),
            ha="center",
            va="bottom",
            fontsize=8,
            color="0.3",
            style="italic",
        )


def _title(fig, result, machine, what):
    name = result.trajectory.name or "cycle"
    fig.suptitle(f"{what}: cycle '{name}' on '{machine.name}'", fontsize=11)


def _fig_joints(plt, result, machine):
    traj = result.trajectory
    t = traj.t
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True, constrained_layout=True)
    data = (
        (np.degrees(traj.q), "angle q [deg]"),
        (np.degrees(traj.qd), "rate qd [deg/s]"),
        (np.degrees(traj.qdd), "acceleration qdd [deg/s$^2$]"),
    )
    plot_joints(axes, t, data, machine, after=lambda ax: _segments(ax, result, names=ax is axes[0]))
    _title(fig, result, machine, "joint motion")
    return fig


def _fig_torques(plt, result, machine):
    t = result.t
    n = machine.n
    fig, axes = plt.subplots(n, 1, figsize=(10, 2.4 * n + 1), sharex=True, constrained_layout=True)
    for i, (ax, j) in enumerate(zip(axes, machine.joint_names, strict=True)):
        for term, style in _TERM_STYLE.items():
            ax.plot(t, getattr(result.terms, term)[:, i] / 1e3, lw=1.2, label=term, **style)
        if result.terms.payload is not None:
            ax.plot(t, result.terms.payload[:, i] / 1e3, lw=1.2, color="tab:brown", label="payload")
        ax.plot(t, result.terms.tau[:, i] / 1e3, color="k", lw=2.2, label="total tau")
        ax.axhline(0, color="0.6", lw=0.6)
        _segments(ax, result, names=i == 0)
        finish(ax, f"{j} torque [kN m]", legend=i == 0)
    axes[-1].set_xlabel("time t [s]")
    _title(fig, result, machine, "joint torque and its terms")
    return fig


def _fig_cylinders(plt, result, machine):

    t = result.t
    cyl = result.cylinders
    hyd = machine.hydraulics
    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True, constrained_layout=True)
    panels = (
        (cyl.force / 1e3, "force [kN]\n(> 0 pushes)", "force"),
        (cyl.cap_pressure / 1e6, "cap pressure [MPa]", "cap"),
        (cyl.rod_pressure / 1e6, "rod pressure [MPa]", "rod"),
        (cyl.flow * 6e4, "supply flow [L/min]", "flow"),
    )
    for ax, (y, label, kind) in zip(axes, panels, strict=True):
        for i, c in enumerate(CYLINDER_NAMES):
            ax.plot(t, y[:, i], color=CYL_COLORS[c], label=f"{c} cylinder")
        if kind in ("cap", "rod"):
            reliefs = [cc.relief_pressure / 1e6 for cc in hyd.cylinders]
            for i, c in enumerate(CYLINDER_NAMES):
                same = all(abs(r - reliefs[0]) < 1e-9 for r in reliefs)
                if same and i > 0:
                    continue
                ax.axhline(
                    reliefs[i],
                    color="0.2" if same else CYL_COLORS[c],
                    ls="--",
                    lw=1.0,
                    label=f"relief {reliefs[i]:.1f} MPa" + ("" if same else f" ({c})"),
                )
            ax.set_ylim(bottom=0)
        else:
            ax.axhline(0, color="0.6", lw=0.6)
        _segments(ax, result, names=kind == "force")
        finish(ax, label, legend=kind == "cap")
    axes[-1].set_xlabel("time t [s]")
    _title(fig, result, machine, "hydraulic cylinders")
    return fig


def _fig_power(plt, result, machine):
    t = result.t
    fig, axes = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True, constrained_layout=True)
    ax = axes[0]
    if result.hydraulic_power is not None:
        ax.plot(
            t,
            result.hydraulic_power / 1e3,
            color="tab:orange",
            lw=2.4,
            label="hydraulic power (sum p Q)",
        )
    ax.plot(t, result.joint_power / 1e3, color="k", lw=1.2, label="joint power (sum tau qd)")
    if result.cylinders is not None:
        for i, c in enumerate(CYLINDER_NAMES):
            ax.plot(
                t,
                result.cylinders.power[:, i] / 1e3,
                color=CYL_COLORS[c],
                lw=0.9,
                ls=":",
                label=f"{c} cylinder f v",
            )
    ax.axhline(0, color="0.6", lw=0.6)
    _segments(ax, result, names=True)
    finish(ax, "power [kW]")
    ax = axes[1]
    labels = {
        "actuator_work": "actuator work",
        "potential": "potential energy",
        "kinetic": "kinetic energy",
        "soil_work": "work against the soil",
    }
    colors = {
        "actuator_work": "k",
        "potential": "tab:green",
        "kinetic": "tab:blue",
        "soil_work": "tab:red",
    }
    for key, e in result.energy.items():
        ax.plot(t, e / 1e3, color=colors.get(key), label=labels.get(key, key))
    _segments(ax, result, names=False)
    finish(ax, "cumulative energy [kJ]\n(from t = 0)")
    ax.set_xlabel("time t [s]")
    _title(fig, result, machine, "power and energy")
    return fig


def _fig_pump(plt, result, machine):
    pump = pump_of(result, machine)
    t = pump.t
    limited = pump.power_available is not None
    fig, axes = plt.subplots(
        2 if limited else 1, 1, figsize=(10, 6.5 if limited else 3.8), sharex=True,
        constrained_layout=True, squeeze=False,
    )  # fmt: skip
    axes = axes[:, 0]
    ax = axes[0]
    ax.plot(t, pump.flow_needed * 6e4, color="k", lw=2.0, label="flow needed")
    ax.axhline(pump.flow_available * 6e4, color="tab:red", ls="--", lw=1.2,
               label=f"available {pump.flow_available * 6e4:.1f} L/min")  # fmt: skip
    ax.set_ylim(bottom=0)
    _segments(ax, result, names=True)
    finish(ax, "pump flow [L/min]")
    if limited:
        ax = axes[1]
        ax.plot(t, pump.power_needed / 1e3, color="tab:orange", lw=2.0, label="shaft power needed")
        ax.axhline(pump.power_available / 1e3, color="tab:red", ls="--", lw=1.2,
                   label=f"limit {pump.power_available / 1e3:.1f} kW")  # fmt: skip
        ax.set_ylim(bottom=0)
        _segments(ax, result)
        finish(ax, "pump shaft power [kW]")
    axes[-1].set_xlabel("time t [s]")
    verdict = "deliverable" if pump.deliverable else "NOT deliverable"
    _title(fig, result, machine, f"pump demand ({verdict}; shortest cycle "
           f"{pump.shortest_cycle_time:.2f} s, limited by {pump.limited_by})")  # fmt: skip
    return fig


def _fig_soil(plt, result, machine):
    t = result.t
    if result.soil is not None:
        fig, (ax, axd, axp) = plt.subplots(
            3, 1, figsize=(10, 8), sharex=True, constrained_layout=True
        )
        axd.plot(t, result.soil.depth, color="tab:brown", lw=1.6, label="depth below the surface")
        _segments(axd, result, names=False)
        finish(axd, "tip depth [m]")
        axp.plot(
            t, result.soil.payload_mass, color="tab:olive", lw=1.6, label="payload in the bucket"
        )
        _segments(axp, result, names=False)
        finish(axp, "payload [kg]")
        axp.set_xlabel("time t [s]")
    else:
        fig, ax = plt.subplots(figsize=(10, 4), constrained_layout=True)
    plot_soil_force(ax, t, result.soil_force, after=lambda a: _segments(a, result, names=True))
    if result.soil is None:
        ax.set_xlabel("time t [s]")
    _title(
        fig,
        result,
        machine,
        "soil force" + (f" ({result.soil_model})" if result.soil_model else ""),
    )
    return fig


def _swing_note(machine, q):
    return f", swing {np.degrees(q[0]):.1f} deg" if machine.n == 4 else ""


def _pose_indices(N, count):
    return np.unique(np.linspace(0, N - 1, min(count, N)).round().astype(int))


def _fig_poses(plt, result, machine, count=8):
    traj = result.trajectory
    P = machine_points(machine, traj.q)
    tip = _plane_tip(machine, result)
    xlim, ylim = _machine_limits(P, tip)
    idx = _pose_indices(traj.t.size, count)
    ncol = 4
    nrow = int(np.ceil(len(idx) / ncol))
    span = (xlim[1] - xlim[0], ylim[1] - ylim[0])
    w = 3.3
    fig, axes = plt.subplots(
        nrow,
        ncol,
        figsize=(ncol * w, nrow * w * span[1] / span[0] + 1.2),
        sharex=True,
        sharey=True,
        squeeze=False,
        layout="constrained",
    )
    for ax in axes.flat[len(idx) :]:
        ax.set_visible(False)
    for ax, i in zip(axes.flat, idx, strict=False):
        ax.plot(*tip.T, color="tab:red", lw=1.0, ls=":", zorder=0)
        ax.plot(*tip[: i + 1].T, color="tab:red", lw=1.4, zorder=0)
        _draw_machine(ax, machine, P, i, lw=6.0)
        seg = traj.segment_names[int(traj.segment[i])]
        ax.set_title(f"t = {traj.t[i]:.2f} s ({seg}{_swing_note(machine, traj.q[i])})", fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.grid(alpha=0.25)
    for ax in axes[-1]:
        ax.set_xlabel("x [m]")
    for ax in axes[:, 0]:
        ax.set_ylabel("y [m] (up)")
    what = "base frame" if machine.n == 3 else "digging plane (frame after the swing)"
    _title(
        fig,
        result,
        machine,
        f"poses in the {what}; tip path dotted, travelled part solid",
    )
    return fig


def _write_gif(plt, result, machine, path, frames=60, dpi=80):
    from matplotlib.animation import FuncAnimation, PillowWriter

    traj = result.trajectory
    P = machine_points(machine, traj.q)
    tip = _plane_tip(machine, result)
    xlim, ylim = _machine_limits(P, tip)
    idx = _pose_indices(traj.t.size, frames)
    span = (xlim[1] - xlim[0], ylim[1] - ylim[0])
    fig, ax = plt.subplots(figsize=(6.4, 6.4 * span[1] / span[0] + 0.6), layout="constrained")
    duration = traj.t[-1] - traj.t[0]

    def draw(f):
        i = idx[f]
        ax.cla()
        ax.plot(*tip.T, color="tab:red", lw=1.0, ls=":")
        ax.plot(*tip[: i + 1].T, color="tab:red", lw=1.5)
        _draw_machine(ax, machine, P, i, lw=8.0)
        seg = traj.segment_names[int(traj.segment[i])]
        ax.set_title(
            f"{traj.name or 'cycle'} on {machine.name}: t = {traj.t[i]:5.2f} s "
            f"({seg}{_swing_note(machine, traj.q[i])})",
            fontsize=10,
        )
        ax.set_aspect("equal")
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.grid(alpha=0.25)
        _plane_labels(ax, machine)
        return []

    anim = FuncAnimation(fig, draw, frames=len(idx), blit=False)
    fps = max(1.0, min(20.0, len(idx) / max(duration, 1e-9)))
    anim.save(str(path), writer=PillowWriter(fps=fps), dpi=dpi)
    plt.close(fig)


def write_figures(
    result, machine, out_dir, gif=False, progress=None, *, gif_frames=60, dpi=DPI
) -> list[Path]:
    """Write the cycle's figures into out_dir; returns the paths written, in order.

    ``progress``, if given, is called as ``progress(label)`` after each file. ``gif_frames``
    sets the number of frames of ``cycle.gif`` (written only when ``gif`` is true).
    """
    plt = pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    makers = [
        ("joints.png", _fig_joints),
        ("torques.png", _fig_torques),
        ("cylinders.png", _fig_cylinders if result.cylinders is not None else None),
        ("power.png", _fig_power),
        ("pump-flow.png", _fig_pump if pump_of(result, machine) is not None else None),
        ("soil.png", _fig_soil),
        ("poses.png", _fig_poses),
    ]
    written = save_figures(plt, makers, out, dpi, progress, result, machine)
    if gif:
        path = out / "cycle.gif"
        _write_gif(plt, result, machine, path, frames=gif_frames)
        written.append(path)
        if progress is not None:
            progress(path.name)
    return written
