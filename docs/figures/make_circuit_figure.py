"""Block schematic of the mini-backhoe's hydraulic circuit (docs/hydraulics.md, "The coupled
model"), in the manner of ISO 1219-1 symbols: writes docs/figures/circuit-schematic.png.

Run: python docs/figures/make_circuit_figure.py [--machine mini-backhoe] [--out PATH]

Engine -> variable load-sensing pump (its LS compensator fed by the LS line) -> supply line P;
main relief and tank. Each function (boom, arm, bucket) is drawn as the parts of its valve
section: the spool's meter-in edge (a variable orifice, one piece with the 4/3 spool: dotted
link), the post-compensator (flow sharing, LUDV), the 4/3 proportional directional part, and
its LS shuttle on the LS line; then the cylinder's cap (A) and rod (B) lines, each with a port
relief and a make-up check from tank. Every number is read from the machine's [circuit] and
[hydraulics] sections, so the drawing follows the preset.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Polygon, Rectangle  # noqa: E402

import backhoe  # noqa: E402

HERE = Path(__file__).resolve().parent
LW = 1.6  # working lines
PILOT = dict(color="0.25", lw=1.1, ls=(0, (4, 3)))  # pilot / LS lines (ISO 1219: dashed)
FS = 9.5  # label font size [pt]
Y_T, Y_P, Y_LS = 4.4, 5.2, 8.55  # tank line, supply line, LS line (schematic units)


def line(ax, *pts, **kw):
    """A polyline through pts [(x, y), ...] (a working line unless kw says otherwise)."""
    style = dict(color="k", lw=LW, solid_capstyle="butt") | kw
    ax.plot(*np.array(pts).T, **style)


def dot(ax, x, y):
    """A junction of two working lines."""
    ax.add_patch(Circle((x, y), 0.07, color="k", zorder=5))


def text(ax, x, y, s, **kw):
    ax.text(x, y, s, fontsize=kw.pop("fs", FS), **kw)


def arrow(ax, x0, y0, x1, y1, **kw):
    ax.annotate("", (x1, y1), (x0, y0), arrowprops=dict(arrowstyle="-|>", lw=1.1, color="k",
                                                        shrinkA=0, shrinkB=0, **kw))  # fmt: skip


def tank(ax, x, y, w=0.5):
    """Tank symbol (open-top box) with its line entering at (x, y + 0.3)."""
    line(ax, (x - w / 2, y + 0.3), (x - w / 2, y), (x + w / 2, y), (x + w / 2, y + 0.3), lw=1.3)
    line(ax, (x, y + 0.55), (x, y + 0.1))


def spring(ax, x0, y0, x1, y1, n=5, amp=0.12):
    """Zigzag spring from (x0, y0) to (x1, y1)."""
    t = np.linspace(0.0, 1.0, 2 * n + 1)
    d = np.array([x1 - x0, y1 - y0])
    nrm = np.array([-d[1], d[0]]) / np.hypot(*d)
    off = amp * np.where(
        np.arange(t.size) % 2 == 0, 0.0, np.where(np.arange(t.size) % 4 == 1, 1, -1)
    )
    pts = np.array([x0, y0]) + t[:, None] * d + off[:, None] * nrm
    ax.plot(*pts.T, color="k", lw=1.0)


def relief(ax, x, y, s=0.7, flip=False):
    """Pressure relief valve, inlet on top at (x, y + s), outlet below at (x, y): a normally
    closed square with an offset arrow, a spring on the right and the inlet's pilot on the left
    (mirrored with flip)."""
    d = -1 if flip else 1
    ax.add_patch(Rectangle((x - s / 2, y), s, s, fill=False, lw=1.2))
    arrow(ax, x - d * 0.1, y + 0.1, x - d * 0.1, y + s - 0.08)
    line(ax, (x, y + s), (x, y + s + 0.25))
    line(ax, (x, y), (x, y - 0.25))
    spring(ax, x + d * s / 2, y + s / 2, x + d * (s / 2 + 0.4), y + s / 2, n=3, amp=0.1)
    xl = x - d * (s / 2 + 0.18)
    line(ax, (x, y + s + 0.12), (xl, y + s + 0.12), (xl, y + s / 2), (x - d * s / 2, y + s / 2),
         **PILOT)  # fmt: skip


def check(ax, x, y, up=True):
    """Check valve at (x, y), free flow upwards (up) or downwards: a ball on a V seat."""
    sgn = 1 if up else -1
    ax.add_patch(Circle((x, y + 0.1 * sgn), 0.13, fill=False, lw=1.2))
    line(ax, (x - 0.2, y + 0.2 * sgn), (x, y - 0.08 * sgn), (x + 0.2, y + 0.2 * sgn), lw=1.2)


def orifice(ax, x, y, h=0.7):
    """Variable orifice (meter-in edge) centred at (x, y) in a vertical line."""
    for side in (-1, 1):
        t = np.linspace(-1, 1, 30)
        ax.plot(x + side * (0.22 - 0.14 * (1 - t**2)), y + t * h / 2, color="k", lw=1.2)
    arrow(ax, x - 0.35, y - 0.35, x + 0.35, y + 0.35)


def pump(ax, x, y, r=0.75):
    """Variable displacement pump (circle, outlet triangle on top, oblique arrow)."""
    ax.add_patch(Circle((x, y), r, fill=False, lw=LW))
    ax.add_patch(Polygon([(x - 0.25, y + r - 0.4), (x + 0.25, y + r - 0.4), (x, y + r)],
                         closed=True, color="k"))  # fmt: skip
    arrow(ax, x - 1.0, y - 1.0, x + 1.0, y + 1.0)


def spool(ax, x0, y0, s, name):
    """A 4/3 proportional closed-centre spool: three squares from x0, side s; ports A, B on top
    and P, T below at the centre square; springs and proportional actuators at both ends."""
    for k in range(3):
        ax.add_patch(Rectangle((x0 + k * s, y0), s, s, fill=False, lw=1.3))
    a, b = x0 + 0.3 * s, x0 + 0.7 * s  # left square (x > 0): P->A, B->T
    arrow(ax, a, y0, a, y0 + s)
    arrow(ax, b, y0 + s, b, y0)
    c = x0 + s  # centre: all four ports blocked
    for px in (c + 0.3 * s, c + 0.7 * s):
        line(ax, (px, y0 + s), (px, y0 + 0.78 * s), lw=1.1)
        line(ax, (px - 0.1, y0 + 0.78 * s), (px + 0.1, y0 + 0.78 * s), lw=1.1)
        line(ax, (px, y0), (px, y0 + 0.22 * s), lw=1.1)
        line(ax, (px - 0.1, y0 + 0.22 * s), (px + 0.1, y0 + 0.22 * s), lw=1.1)
    r = x0 + 2 * s  # right square (x < 0): P->B, A->T
    arrow(ax, r + 0.3 * s, y0, r + 0.7 * s, y0 + s)
    arrow(ax, r + 0.3 * s, y0 + s, r + 0.7 * s, y0)
    for yy in (y0 - 0.12, y0 + s + 0.12):  # proportional: lines along the body
        line(ax, (x0, yy), (x0 + 3 * s, yy), lw=0.9)
    for side, xe in ((-1, x0), (1, x0 + 3 * s)):
        spring(ax, xe, y0 + s / 2, xe + side * 0.45, y0 + s / 2, n=3, amp=0.12)
        xa = xe + side * 0.45
        w = 0.42
        box = Rectangle((xa if side > 0 else xa - w, y0 + 0.15 * s), w, 0.7 * s, fill=False,
                        lw=1.1)  # fmt: skip
        ax.add_patch(box)
        xb = xa + side * w / 2
        arrow(ax, xb - 0.15, y0 + 0.25 * s, xb + 0.15, y0 + 0.75 * s)
    return {"A": (c + 0.3 * s, y0 + s), "B": (c + 0.7 * s, y0 + s), "P": (c + 0.3 * s, y0),
            "T": (c + 0.7 * s, y0)}  # fmt: skip


def compensator(ax, x, y, w=0.8, h=0.9):
    """Post-compensator: a normally open 2/2 throttle at (x, y) bottom centre; pilots: the
    section's metered pressure below (left), the LS line's highest load pressure and a spring
    on top (right)."""
    ax.add_patch(Rectangle((x - w / 2, y), w, h, fill=False, lw=1.2))
    arrow(ax, x, y, x, y + h)
    spring(ax, x + w / 2, y + h * 0.7, x + w / 2 + 0.4, y + h * 0.7, n=3, amp=0.09)


def shuttle(ax, x, y):
    """LS shuttle (OR) valve on the LS line at (x, y): a box with a ball."""
    ax.add_patch(Rectangle((x - 0.3, y - 0.18), 0.6, 0.36, fc="white", ec="k", lw=1.1, zorder=4))
    ax.add_patch(Circle((x + 0.1, y), 0.1, fill=False, lw=1.0, zorder=5))


def cylinder(ax, x0, y0, w, h, frac):
    """Double-acting cylinder: barrel from x0 (cap end, left), piston at frac of the barrel,
    rod out to the right; returns the A (cap) and B (rod) port positions (bottom of the barrel)."""
    ax.add_patch(Rectangle((x0, y0), w, h, fill=False, lw=LW))
    xp = x0 + frac * w
    ax.add_patch(Rectangle((xp - 0.08, y0 + 0.04), 0.16, h - 0.08, color="k"))
    line(ax, (xp, y0 + h / 2), (x0 + w + 1.0, y0 + h / 2), lw=5.0, color="0.2")
    return (x0 + 0.35, y0), (x0 + w - 0.35, y0)


def section(ax, x0, cyl, valve, ports, label, first):
    """One function's valve section, chamber lines and cylinder, from x0 (its left edge)."""
    s = 1.1
    xf = x0 + 0.9  # the feed column
    # supply -> meter-in edge -> post-compensator -> spool P
    dot(ax, xf, Y_P)
    line(ax, (xf, Y_P), (xf, 5.75))
    orifice(ax, xf, 6.2)
    line(ax, (xf, 6.65), (xf, 7.05))
    compensator(ax, xf, 7.05)
    xs = x0 + 1.7
    pts = spool(ax, xs, 9.6, s, label)
    line(ax, (xf, 7.95), (xf, 9.2), (pts["P"][0], 9.2), pts["P"])
    ax.plot([xf + 0.25, xs + 0.45], [6.2, 9.45], color="0.4", lw=0.9, ls=":")  # one spool
    # compensator pilots: metered pressure below, LS (highest load) on the spring side
    line(ax, (xf, 6.85), (xf - 0.6, 6.85), (xf - 0.6, 7.35), (xf - 0.4, 7.35), **PILOT)
    line(ax, (xf + 0.8, 7.68), (xf + 0.8, Y_LS), **PILOT)
    # LS shuttle: this section's load pressure (after the compensator) against the next's
    xsh = xf + 0.4
    line(ax, (xf, 8.25), (xsh - 0.1, 8.25), (xsh - 0.1, Y_LS - 0.18), **PILOT)
    shuttle(ax, xsh, Y_LS)
    # return
    line(ax, pts["T"], (pts["T"][0], 9.2), (x0 + 5.5, 9.2), (x0 + 5.5, Y_T))
    dot(ax, x0 + 5.5, Y_T)
    # chamber lines up to the cylinder, each with a port relief and a make-up check
    w = 4.1
    A, B = cylinder(ax, x0 + 0.6, 15.5, w, 1.0, 0.55)
    yA, yB = 11.45, 11.05
    line(ax, pts["A"], (pts["A"][0], yA), (A[0], yA), A)
    line(ax, pts["B"], (pts["B"][0], yB), (B[0], yB), B)
    _guard_vertical(ax, A[0], 14.9, left=True)
    _guard_vertical(ax, B[0], 14.9, left=False)
    text(ax, A[0] + 0.1, 15.72, "A", ha="left", va="center", weight="bold")
    text(ax, B[0] - 0.1, 15.72, "B", ha="right", va="center", weight="bold")
    bore, rod = cyl.bore * 1e3, cyl.rod_diameter * 1e3
    text(ax, x0 + 0.6 + w / 2, 16.75,
         f"{label} cylinder\nD{bore:.0f}/d{rod:.0f} mm, stroke {cyl.length_max - cyl.length_min:.3f} m",
         ha="center", va="bottom", weight="bold")  # fmt: skip
    cap, rd = ports
    relief_mpa = f"{cap / 1e6:.0f} MPa" if cap == rd else f"{cap / 1e6:.0f} / {rd / 1e6:.0f} MPa"
    text(ax, x0 + 2.65, 14.0, f"port reliefs {relief_mpa}\n+ make-up checks", fs=8.5,
         ha="center", va="center")  # fmt: skip
    text(ax, x0 + 2.65, 12.4,
         f"4/3 prop. spool\nτ {valve.time_constant * 1e3:.0f} ms, overlap {valve.overlap:.2f}",
         fs=8.5, ha="center", va="center")  # fmt: skip
    text(ax, xf + 0.5, 6.2, "meter-in\nedge", fs=8.2, va="center")
    text(ax, xf + 1.0, 7.5, "post-\ncompensator", fs=8.2, va="center")
    if first:
        text(ax, xsh + 0.45, Y_LS + 0.08, "LS shuttle", fs=8.2, ha="left", va="bottom")


def _guard_vertical(ax, x, y, left):
    """Port relief (chamber -> tank) and make-up check (tank -> chamber) on the vertical chamber
    line at x, branching at height y to the left or right."""
    d = -1 if left else 1
    xr, xc = x + d * 0.55, x + d * 1.15
    dot(ax, x, y)
    line(ax, (x, y), (xc, y))
    line(ax, (xr, y), (xr, y - 0.1))
    relief(ax, xr, y - 0.85, s=0.5, flip=not left)
    tank(ax, xr, y - 1.75, w=0.36)
    check(ax, xc, y - 0.55, up=True)
    line(ax, (xc, y), (xc, y - 0.4))
    line(ax, (xc, y - 0.7), (xc, y - 1.2))
    tank(ax, xc, y - 1.75, w=0.36)


def draw(machine, out: Path) -> None:
    circ, hyd = machine.circuit, machine.hydraulics
    pump_spec, rel, fluid = circ.pump, circ.reliefs, circ.fluid
    fig, ax = plt.subplots(figsize=(17.0, 10.6))
    ax.set_xlim(-0.3, 29.3)
    ax.set_ylim(-0.9, 17.6)
    ax.set_aspect("equal")
    ax.axis("off")
    # engine -> pump
    ax.add_patch(Rectangle((0.2, 1.1), 2.3, 1.5, fill=False, lw=LW))
    text(ax, 1.35, 1.85, "M\nengine", ha="center", va="center", weight="bold")
    xp, yp = 4.3, 1.85
    line(ax, (2.5, yp), (xp - 0.75, yp), lw=3.0)
    pump(ax, xp, yp)
    line(ax, (xp, yp - 0.75), (xp, 0.65))
    tank(ax, xp, 0.1)
    line(ax, (xp, yp + 0.75), (xp, Y_P), (28.7, Y_P))
    text(ax, 28.75, Y_P, "P", va="center", weight="bold")
    line(ax, (8.8, Y_T), (28.7, Y_T))
    text(ax, 28.75, Y_T, "T", va="center", weight="bold")
    line(ax, (8.8, Y_T), (8.8, 3.3))
    tank(ax, 8.8, 2.75)
    q = pump_spec.max_flow * 60e3
    text(ax, 0.2, 0.9,
         f"variable LS pump\n{pump_spec.displacement * 2 * np.pi * 1e6:.0f} cm³/rev, "
         f"{pump_spec.speed * 60 / (2 * np.pi):.0f} rpm\nη_v {pump_spec.volumetric_efficiency:.2f}:"
         f" {q:.2f} L/min\nshaft power limit {pump_spec.power_limit / 1e3:.1f} kW",
         va="top")  # fmt: skip
    # the pump's LS compensator: pump pressure against LS pressure + margin spring
    ax.add_patch(Rectangle((0.35, 3.2), 2.3, 1.0, fill=False, lw=1.2))
    text(ax, 1.5, 3.7, "LS / pressure\ncompensator", fs=8.2, ha="center", va="center")
    line(ax, (1.5, 3.2), (1.5, 2.95), (xp - 0.3, 2.95), (xp + 0.6, 2.55), **PILOT)
    line(ax, (xp, 4.8), (3.0, 4.8), (3.0, 4.0), (2.65, 4.0), **PILOT)
    dot(ax, xp, 4.8)
    line(ax, (1.1, 4.2), (1.1, Y_LS), (24.0, Y_LS), **PILOT)
    text(ax, 1.4, 6.9,
         f"pump compensator:\np_pump = p_LS + {pump_spec.ls_margin / 1e6:.1f} MPa (LS margin)\n"
         f"cut-off {pump_spec.max_pressure / 1e6:.0f} MPa, destroking over "
         f"{pump_spec.compensator_band / 1e6:.0f} MPa",
         va="center")  # fmt: skip
    text(ax, 1.25, Y_LS + 0.12, "LS line (highest load pressure)", fs=8.2, va="bottom")
    # main relief
    xr = 6.4
    dot(ax, xr, Y_P)
    line(ax, (xr, Y_P), (xr, 3.55))
    relief(ax, xr, 2.6, s=0.7)
    line(ax, (xr, 2.35), (xr, 2.0))
    tank(ax, xr, 1.45)
    text(ax, xr + 0.35, 1.9, f"main relief\n{rel.main / 1e6:.0f} MPa", va="center")
    # the three sections
    for k, (cyl, valve) in enumerate(zip(hyd.cylinders, circ.valves, strict=True)):
        section(ax, 9.2 + 6.55 * k, cyl, valve, rel.ports[k], cyl.name, first=k == 0)
    # the oil
    text(ax, 10.0, -0.6,
         f"oil: rho {fluid.density:.0f} kg/m³, effective bulk modulus β = "
         f"{fluid.bulk_modulus / 1e6:.0f} MPa (oil + hoses + air)\n"
         f"make-up checks crack at {rel.check_cracking / 1e6:.2f} MPa; reliefs override "
         f"{rel.override / 60e3 / 1e6:.2f} MPa per L/min\n"
         "dashed: pilot and LS lines; dotted: the meter-in edge is part of its spool;\n"
         "every section compensated (flow sharing: a short pump slows all in proportion)\n"
         "spool areas P-A / B-T / P-B / A-T: " + "; ".join(
             f"{v.name} {' / '.join(f'{a * 1e6:.0f}' for a in v.max_area)} mm²"
             for v in circ.valves),
         va="bottom")  # fmt: skip
    ax.set_title(f"{machine.name}: load-sensing circuit with post-compensated (flow-sharing) "
                 "sections, block schematic after ISO 1219-1", fontsize=12)  # fmt: skip
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100, bbox_inches="tight")
    plt.close(fig)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--machine", default="mini-backhoe")
    ap.add_argument("--out", type=Path, default=HERE / "circuit-schematic.png")
    args = ap.parse_args(argv)
    draw(backhoe.load_machine(args.machine), args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
