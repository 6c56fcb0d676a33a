"""Helpers shared by the cycle and the simulation reports: text tables, pose labels, CSV
columns, and the figure plumbing (matplotlib with the Agg backend, colours, axis finishing,
saving, and the panels both reports draw)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

__all__ = [
    "CYLINDER_NAMES",
    "JOINT_COLORS",
    "CYL_COLORS",
    "DPI",
    "table",
    "pose_label",
    "write_columns",
    "pyplot",
    "finish",
    "joint_color",
    "plot_joints",
    "plot_soil_force",
    "save_figures",
]

CYLINDER_NAMES = ("boom", "arm", "bucket")
JOINT_COLORS = ("tab:purple", "tab:red", "tab:blue", "tab:green")  # (swing,) boom, arm, bucket
CYL_COLORS = {"boom": "tab:red", "arm": "tab:blue", "bucket": "tab:green"}
DPI = 110


# --- text ---------------------------------------------------------------------------------


def table(header, rows) -> list[str]:
    """Lines of a plain-text table: first column left-aligned, the others right-aligned."""
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]

    def fmt(r):
        return "  ".join(
            str(c).ljust(w) if i == 0 else str(c).rjust(w)
            for i, (c, w) in enumerate(zip(r, widths, strict=True))
        ).rstrip()

    return [fmt(header), fmt(["-" * w for w in widths]), *(fmt(r) for r in rows)]


def pose_label(machine, q) -> str:
    """'(boom, arm, bucket) = (a, b, c) deg' for joint angles q (n,) [rad]."""
    vals = ", ".join(f"{math.degrees(float(x)):.1f}" for x in q)
    return f"({', '.join(machine.joint_names)}) = ({vals}) deg"


def write_columns(path, cols) -> Path:
    """Write [(header, (N,) array)] as a CSV, one row per sample; integer columns stay integers,
    floats are written exactly (repr). Returns the path."""
    path = Path(path)
    arrays = [np.asarray(v) for _, v in cols]
    as_int = [a.dtype.kind in "iub" for a in arrays]
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow([h for h, _ in cols])
        for row in zip(*arrays, strict=True):
            w.writerow([int(x) if i else repr(float(x)) for x, i in zip(row, as_int, strict=True)])
    return path


# --- figures ------------------------------------------------------------------------------


def pyplot():
    """matplotlib.pyplot with the Agg backend (imported only when a figure is drawn)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def finish(ax, ylabel, legend=True, ncol=1):
    """Label the y axis, add a light grid and (optionally) a legend right of the axes."""
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), ncol=ncol)


def joint_color(machine, i: int) -> str:
    """The colour of joint i: the same joint has the same colour on 3- and 4-DOF machines."""
    return JOINT_COLORS[i - machine.n + 4]


def plot_joints(axes, t, panels, machine, after=None):
    """One joint-space quantity per axis: panels is [(values (N, n) in display units, ylabel)];
    each joint a line in its colour; ``after(ax)`` (e.g. segment marks) before finishing."""
    for ax, (y, label) in zip(axes, panels, strict=True):
        for i, j in enumerate(machine.joint_names):
            ax.plot(t, y[:, i], color=joint_color(machine, i), label=j)
        if after is not None:
            after(ax)
        finish(ax, label, legend=ax is axes[0])
    axes[-1].set_xlabel("time t [s]")


def plot_soil_force(ax, t, force, after=None):
    """|F| and its base-frame components (force (N, 3) [N], drawn in kN); a z component that is
    zero throughout (a planar machine) is left out."""
    F = np.asarray(force) / 1e3
    ax.plot(t, np.linalg.norm(F, axis=1), color="k", lw=2.2, label="|F|")
    for i, (a, col) in enumerate(zip("xyz", ("tab:blue", "tab:orange", "tab:green"), strict=True)):
        if i < 2 or np.any(F[:, i] != 0):
            ax.plot(t, F[:, i], color=col, lw=1.2, label=f"F{a} (base frame)")
    ax.axhline(0, color="0.6", lw=0.6)
    if after is not None:
        after(ax)
    finish(ax, "soil force on the tip [kN]")


def save_figures(plt, makers, out, dpi, progress, *args) -> list[Path]:
    """Draw ``make(plt, *args)`` for each (file name, make) in `makers` (None skips), save it in
    `out`, close it, and call ``progress(name)``; returns the paths written."""
    written = []
    for name, make in makers:
        if make is None:
            continue
        fig = make(plt, *args)
        path = Path(out) / name
        try:
            fig.savefig(path, dpi=dpi)
        finally:
            plt.close(fig)
        written.append(path)
        if progress is not None:
            progress(name)
    return written
