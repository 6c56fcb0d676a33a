"""The main-effects figure of a study (``backhoe study summary``): one panel per metric and
axis, the metric's mean at each level of the axis."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from backhoe.errors import InputError, short_repr
from backhoe.report.common import DPI, pyplot
from backhoe.study.summary import MainEffects

__all__ = ["main_effects_figure", "effects_rows"]

_PANEL = (2.6, 1.9)  # inches per panel


def effects_rows(effects: MainEffects) -> tuple[list, list]:
    """(header, rows) of the main-effects table: per axis and level, the rollouts and each
    metric's mean (booleans as a share)."""
    header = ["axis", "level", "rollouts", *(f"{m} [{effects.units.get(m, '-')}]"
                                             for m in effects.metrics)]  # fmt: skip
    rows = []
    for a in effects.axes:
        for i, label in enumerate(a.labels):
            rows.append([a.column, label, str(int(a.counts[i])),
                         *(f"{a.means[m][i]:.4g}" for m in effects.metrics)])  # fmt: skip
    return header, rows


def main_effects_figure(effects: MainEffects, path) -> Path:
    """Draw the main effects (rows: metrics, columns: axes) and save them to `path` (PNG/PDF/SVG
    by its suffix)."""
    plt = pyplot()
    rows, cols = len(effects.metrics), len(effects.axes)
    fig, axs = plt.subplots(rows, cols, figsize=(_PANEL[0] * cols + 1, _PANEL[1] * rows + 0.6),
                            squeeze=False, sharex="col", constrained_layout=True)  # fmt: skip
    for j, a in enumerate(effects.axes):
        x = a.centers if a.centers is not None else np.arange(len(a.labels))
        for i, m in enumerate(effects.metrics):
            ax = axs[i, j]
            ax.plot(x, a.means[m], "o-", color="tab:blue", ms=4)
            ax.grid(alpha=0.3)
            if j == 0:
                ax.set_ylabel(f"{m}\n[{effects.units.get(m, '-')}]", fontsize=8)
            if i == rows - 1:
                ax.set_xlabel(f"{a.column} [{effects.units.get(a.column, '-')}]", fontsize=8)
                if a.centers is None:
                    ax.set_xticks(x, a.labels, rotation=30, fontsize=7)
            ax.tick_params(labelsize=7)
    fig.suptitle(f"main effects: mean per level, {effects.rollouts} rollouts", fontsize=9)
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=DPI)
    except (OSError, ValueError) as err:
        raise InputError(f"`--out` {short_repr(str(path))} cannot be written ({err})") from None
    finally:
        plt.close(fig)
    return path
