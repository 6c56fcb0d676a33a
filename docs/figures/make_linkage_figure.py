"""Draw the mini-backhoe's hydraulic linkage: docs/figures/mini-backhoe-linkage.png.

    .venv/bin/python docs/figures/make_linkage_figure.py [--design PATH] [--out PATH]

The machine is ``backhoe.load_machine("mini-backhoe")``. While the preset has no
``[hydraulics]`` section yet, the preset text is merged with the design file (``--design``,
default /tmp/design/hydraulics.toml) instead.

Panels: (a) the machine at Table I's pose with every pin labelled and the cylinders drawn;
(b) the bucket four-bar at the two ends of the bucket's stroke range and at Table I's pose
(boom and arm at Table I's pose); (c) the ISO 6015 bucket digging force over the bucket's
range at relief pressure (boom and arm at Table I's pose), with the other cylinders holding.
"""

from __future__ import annotations

import argparse
import tomllib
from importlib import resources
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import backhoe  # noqa: E402
from backhoe.hydraulics.geometry import cylinder_kinematics, four_bar_joint  # noqa: E402
from backhoe.kinematics import frame_transforms  # noqa: E402

HERE = Path(__file__).resolve().parent
DEFAULT_DESIGN = Path("/tmp/design/hydraulics.toml")


def load(design: Path):
    """The preset machine with hydraulics (from the preset, else merged with `design`)."""
    m = backhoe.load_machine("mini-backhoe")
    if m.hydraulics is not None:
        return m, "preset mini-backhoe"
    text = (resources.files("backhoe") / "presets" / "mini-backhoe.toml").read_text(
        encoding="utf-8"
    )
    data = tomllib.loads(text + "\n" + design.read_text(encoding="utf-8"))
    return backhoe.machine_from_dict(
        data, source=f"mini-backhoe + {design}"
    ), f"mini-backhoe + {design.name}"


def to_base(T, p):
    """Point p (2,) in the frame of transform T (4, 4) -> base-frame (x, y)."""
    return (T @ np.array([p[0], p[1], 0.0, 1.0]))[:2]


def pins(m, q):
    """Every pin and point of interest in the base frame at pose q (3,) [rad]."""
    hyd = m.hydraulics
    T = frame_transforms(m, q)  # base, then the distal frames of boom, arm, bucket
    # (the paper's frames {2}, {3}, {4}; Table I numbering)
    T = {"base": T[0], "boom": T[1], "arm": T[2], "bucket": T[3]}
    body = T
    boom, arm, bkt = hyd.cylinders
    K, _, _, C = four_bar_joint(m, np.atleast_1d(q[2] + m.theta_offset[2]))
    fixed = bkt.cap_point if bkt.cap_body == "arm" else bkt.rod_point
    a4 = m.a[2]
    P = {
        "O": T["base"][:2, 3],  # boom foot
        "B": T["boom"][:2, 3],  # arm pin (boom-arm joint)
        "E": T["arm"][:2, 3],  # bucket pivot
        "tip": T["bucket"][:2, 3],
        "lip": to_base(T["bucket"], (-hyd.tooth_length, 0.0)),
        "boom_cap": to_base(body[boom.cap_body], boom.cap_point),
        "boom_rod": to_base(body[boom.rod_body], boom.rod_point),
        "arm_cap": to_base(body[arm.cap_body], arm.cap_point),
        "arm_rod": to_base(body[arm.rod_body], arm.rod_point),
        "bkt_cap": to_base(T["arm"], fixed),
        "A": to_base(T["arm"], hyd.linkage.side_pivot),
        "K": to_base(T["arm"], K[0]),
        "C": to_base(T["arm"], C[0]),
    }
    # schematic bucket shell in frame {4} (origin at the tooth tip, pivot at (-a4, 0)); the
    # shell bulges to +y4, the mouth (tip to pivot) faces -y4, towards the machine
    c4 = hyd.linkage.bucket_pin
    shell = [
        (-a4, 0.0),
        (c4[0] + 0.02, c4[1] - 0.03),
        (c4[0] - 0.015, c4[1] + 0.025),
        (-0.47, 0.2),
        (-0.33, 0.27),
        (-0.18, 0.25),
        (-0.07, 0.15),
        (-0.015, 0.05),
        (0.0, 0.0),
        (-hyd.tooth_length, -0.012),
        (-0.25, -0.06),
        (-a4 + 0.03, -0.03),
    ]
    P["shell"] = np.array([to_base(T["bucket"], p) for p in shell])
    return P


def draw_cylinder(ax, cap, rod, length_min, length_max, color, lw=7.0, label=None):
    """Barrel from the cap end (length_min - stroke... as drawn: retracted length minus
    a small gland) and the rod to the rod end."""
    cap, rod = np.asarray(cap), np.asarray(rod)
    e = (rod - cap) / np.linalg.norm(rod - cap)
    barrel = length_min - 0.03  # the barrel ends just short of the rod-end pin when retracted
    end = cap + barrel * e
    ax.plot(
        *np.c_[cap, end],
        color=color,
        lw=lw,
        solid_capstyle="butt",
        alpha=0.85,
        zorder=3,
        label=label,
    )
    ax.plot(*np.c_[cap, rod], color="0.15", lw=lw * 0.35, solid_capstyle="round", zorder=4)


def draw_machine(ax, m, q, P, alpha=1.0, colors=None, labels=True, bucket_only=False, shell="0.8"):
    hyd = m.hydraulics
    colors = {"boom": "tab:red", "arm": "tab:blue", "bucket": "tab:green", **(colors or {})}
    link = dict(color="0.55", lw=10, solid_capstyle="round", alpha=0.45 * alpha, zorder=1)
    if not bucket_only:
        ax.plot(*np.c_[P["O"], P["B"]], **link)
        ax.plot(*np.c_[P["B"], P["E"]], **link)
        # boom and arm brackets: lines from the link axis to off-axis pins
        for a, b in (
            ("O", "boom_rod"),
            ("B", "arm_cap"),
            ("B", "arm_rod"),
            ("E", "A"),
            ("B", "bkt_cap"),
        ):
            ax.plot(*np.c_[P[a], P[b]], color="0.55", lw=2.5, alpha=0.6 * alpha, zorder=1)
        ax.plot(*np.c_[P["O"], P["boom_cap"]], color="0.3", lw=2.5, alpha=0.6 * alpha, zorder=1)
    ax.fill(*P["shell"].T, fc=shell, alpha=0.35 * alpha, zorder=1, ec="0.4", lw=1)
    ax.plot(*np.c_[P["E"], P["tip"]], color="0.35", lw=1, ls=":", zorder=2)
    for name, cap, rod in (
        ("boom", "boom_cap", "boom_rod"),
        ("arm", "arm_cap", "arm_rod"),
        ("bucket", "bkt_cap", "K"),
    ):
        if bucket_only and name != "bucket":
            continue
        c = hyd.cylinders[("boom", "arm", "bucket").index(name)]
        draw_cylinder(
            ax,
            P[cap],
            P[rod],
            c.length_min,
            c.length_max,
            colors[name],
            label=f"{name} cylinder" if labels else None,
        )
    ax.plot(
        *np.c_[P["A"], P["K"]],
        color="tab:purple",
        lw=3,
        zorder=5,
        label="side link A-K" if labels else None,
    )
    ax.plot(
        *np.c_[P["K"], P["C"]],
        color="tab:orange",
        lw=3,
        zorder=5,
        label="connecting link K-C" if labels else None,
    )
    keys = ["E", "A", "K", "C", "bkt_cap", "tip", "lip"]
    if not bucket_only:
        keys += ["O", "B", "boom_cap", "boom_rod", "arm_cap", "arm_rod"]
    for k in keys:
        mk = "x" if k in ("tip", "lip") else "o"
        ax.plot(
            *P[k],
            mk,
            ms=5,
            mfc="white" if mk == "o" else None,
            mec="k",
            color="k",
            zorder=6,
            alpha=alpha,
        )


LABELS = {
    "O": ("O  boom foot", (-20, -16)),
    "B": ("B  arm pin", (8, -12)),
    "E": ("E  bucket pivot", (-92, 2)),
    "tip": ("tooth tip", (8, -4)),
    "lip": ("lip", (-18, -12)),
    "boom_cap": ("boom cyl. cap", (8, -6)),
    "boom_rod": ("boom cyl. rod end", (8, -10)),
    "arm_cap": ("arm cyl. cap", (-40, 8)),
    "arm_rod": ("arm cyl. rod end (arm heel)", (-150, 6)),
    "bkt_cap": ("bucket cyl. cap", (8, 2)),
    "A": ("A", (-12, -10)),
    "K": ("K", (6, 4)),
    "C": ("C", (6, -2)),
}


def label(ax, P, keys, fs=8):
    for k in keys:
        text, off = LABELS[k]
        ax.annotate(text, P[k], xytext=off, textcoords="offset points", fontsize=fs, zorder=7)


def iso_bucket_curve(m, q, th):
    """ISO 6015 bucket force [N] over bucket angles th (M,), boom/arm at q; hydraulic and rated."""
    hyd = m.hydraulics
    Q = np.tile(q, (th.size, 1))
    Q[:, 2] = th
    _, ds, _ = cylinder_kinematics(m, Q)
    T = frame_transforms(m, Q)
    piv = T[:, 0:3, :2, 3]  # boom foot, arm pin, bucket pivot
    u = T[:, 3, :2, 3] - piv[:, 2]
    u /= np.linalg.norm(u, axis=1)[:, None]
    lip = piv[:, 2] + (m.a[2] - hyd.tooth_length) * u
    push = np.array([c.push_capacity for c in hyd.cylinders])
    pull = np.array([c.pull_capacity for c in hyd.cylinders])
    tau4 = push[2] * ds[:, 2]
    r = m.a[2] - hyd.tooth_length
    F = (tau4 / r)[:, None] * np.stack([-u[:, 1], u[:, 0]], 1)
    arms = lip[:, None, :] - piv
    tau = arms[..., 0] * F[:, None, 1] - arms[..., 1] * F[:, None, 0]
    f = tau / ds
    ratio = np.abs(f) / np.where(f >= 0, push, pull)
    hyd_force = np.abs(tau4) / r
    return hyd_force, hyd_force / np.maximum(ratio.max(1), 1.0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--design", type=Path, default=DEFAULT_DESIGN)
    ap.add_argument("--out", type=Path, default=HERE / "mini-backhoe-linkage.png")
    args = ap.parse_args(argv)
    m, source = load(args.design)
    hyd = m.hydraulics
    q0 = m.state("paper-breakout").q
    lim = hyd.stroke_limits

    fig = plt.figure(figsize=(15, 7.6))
    gs = fig.add_gridspec(
        2, 2, width_ratios=[1.35, 1.0], height_ratios=[1.5, 1.0], wspace=0.12, hspace=0.28
    )
    ax = fig.add_subplot(gs[:, 0])
    P = pins(m, q0)
    draw_machine(ax, m, q0, P)
    label(ax, P, LABELS)
    d = np.degrees(q0)
    ax.set_title(f"(a) Table I pose: theta = ({d[0]:.2f}, {d[1]:.2f}, {d[2]:.2f}) deg", fontsize=10)
    ax.axhline(0, color="0.85", lw=0.8, zorder=0)
    ax.axvline(0, color="0.85", lw=0.8, zorder=0)
    ax.set_aspect("equal")
    ax.set_xlabel("x0 [m] (forward)")
    ax.set_ylabel("y0 [m] (up)")
    ax.legend(loc="lower left", fontsize=8, framealpha=0.9)
    ax.grid(alpha=0.25)
    s, ds, _ = cylinder_kinematics(m, q0[None])
    txt = "\n".join(
        f"{c.name}: D{c.bore * 1e3:.0f}/d{c.rod_diameter * 1e3:.0f} mm, s = {s[0, j]:.3f} m "
        f"[{c.length_min:.3f}, {c.length_max:.3f}], ds/dtheta = {ds[0, j] * 1e3:+.1f} mm/rad"
        for j, c in enumerate(hyd.cylinders)
    )
    ax.set_ylim(-0.72, 0.62)
    ax.text(
        0.0,
        -0.15,
        txt + f"\nrelief {hyd.cylinders[0].relief_pressure / 1e6:.1f} MPa; {source}",
        transform=ax.transAxes,
        ha="left",
        va="top",
        fontsize=7.5,
        family="monospace",
        bbox=dict(fc="white", ec="0.7", alpha=0.9),
    )

    # (b) bucket four-bar at the ends of the bucket's stroke range
    bx = fig.add_subplot(gs[0, 1])
    cases = [
        (
            lim[2, 0],
            "tab:green",
            f"curled, theta4 = {np.degrees(lim[2, 0]):.2f} deg (cylinder extended)",
        ),
        (q0[2], "0.3", f"Table I, theta4 = {np.degrees(q0[2]):.2f} deg"),
        (
            lim[2, 1],
            "tab:cyan",
            f"dumped, theta4 = {np.degrees(lim[2, 1]):.2f} deg (cylinder retracted)",
        ),
    ]
    for th4, col, name in cases:
        q = q0.copy()
        q[2] = th4
        Pq = pins(m, q)
        draw_machine(
            bx, m, q, Pq, colors={"bucket": col}, labels=False, bucket_only=th4 != q0[2], shell=col
        )
        s_b = float(np.linalg.norm(Pq["K"] - Pq["bkt_cap"]))
        bx.plot([], [], color=col, lw=6, label=f"{name}, s = {s_b:.3f} m")
        for k in ("K", "C", "tip"):
            bx.annotate(
                k,
                Pq[k],
                xytext=(5, 2),
                textcoords="offset points",
                fontsize=8,
                color=col,
                weight="bold",
            )
    for k, off in (("E", (-12, -14)), ("A", (-14, 4))):
        bx.annotate(k, P[k], xytext=off, textcoords="offset points", fontsize=8, weight="bold")
    bx.set_aspect("equal")
    E = P["E"]
    bx.set_xlim(E[0] - 0.62, E[0] + 0.62)
    bx.set_ylim(E[1] - 0.62, E[1] + 0.5)
    bx.grid(alpha=0.25)
    bx.legend(loc="lower left", fontsize=7, framealpha=0.9)
    bx.set_title(
        "(b) bucket linkage at the ends of its stroke range (boom, arm at Table I)", fontsize=10
    )

    # (c) ISO 6015 bucket digging force over the bucket's range
    cx = fig.add_subplot(gs[1, 1])
    th = np.linspace(lim[2, 0], lim[2, 1], 801)
    Fh, Fr = iso_bucket_curve(m, q0, th)
    i = int(np.argmax(Fr))
    cx.plot(
        np.degrees(th), Fh / 1e3, color="tab:green", lw=1, ls="--", label="bucket cylinder alone"
    )
    cx.plot(
        np.degrees(th),
        Fr / 1e3,
        color="tab:green",
        lw=2,
        label="rated (arm, boom holding at relief)",
    )
    cx.axhline(7.626, color="k", lw=0.8, ls=":")
    cx.annotate(
        f"max {Fr[i]:.0f} N at theta4 = {np.degrees(th[i]):.1f} deg\n(target F_r = 7626 N)",
        (np.degrees(th[i]), Fr[i] / 1e3),
        xytext=(10, -32),
        textcoords="offset points",
        fontsize=8,
        arrowprops=dict(arrowstyle="->", lw=0.8),
    )
    cx.axvline(np.degrees(q0[2]), color="0.5", lw=0.8)
    cx.text(np.degrees(q0[2]), 0.3, " Table I", fontsize=7, color="0.4")
    cx.set_xlabel("bucket joint theta4 [deg] (curl <- -> dump)")
    cx.set_ylabel("ISO 6015 bucket force [kN]")
    cx.set_ylim(0, 9)
    cx.grid(alpha=0.3)
    cx.legend(fontsize=7, loc="lower center")
    cx.set_title("(c) bucket digging force at the lip, 21 MPa relief", fontsize=10)
    fig.suptitle(
        "mini-backhoe: hydraulic cylinders and bucket four-bar (points in the digging plane, m)",
        fontsize=12,
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=130, bbox_inches="tight")
    print(f"wrote {args.out} ({source})")


if __name__ == "__main__":
    main()
