"""The identification report: report.md (success first) and the figures, next to the data files.

:func:`write_identification` writes DIR/machine.toml (when physical) and DIR/report.json
(:mod:`backhoe.identify.output`), DIR/report.md and the figures ``torques.png`` (measured and
predicted torque per joint, with the residual) and ``parameters.png`` (each fitted base
parameter's change from the machine file's value in units of its standard deviation).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from backhoe.identify.output import report_data, write_files
from backhoe.report.common import DPI, finish, joint_color, pyplot, save_figures, table

__all__ = ["write_identification", "report_markdown", "write_figures", "FIGURES"]

FIGURES = ("torques.png", "parameters.png")


def _num(x, fmt=".4g") -> str:
    return "-" if x is None else format(x, fmt)


def report_markdown(data: dict) -> str:
    """report.md from :func:`backhoe.identify.output.report_data`'s dict."""
    ok = "succeeded" if data["success"] else "FAILED"
    lines = [f"# Identification of {data['machine']}: {ok}", ""]
    b = data["base_parameters_count"]
    rank = f"rank {data['rank']} of {b} base parameters"
    lines.append(f"- **{rank}**" + ("" if data["full_rank"] else " (not all identified)"))
    if data["unidentifiable"]:
        lines.append("- held at the machine file's values: " + "; ".join(data["unidentifiable"]))
    phys = "physical" if data["physical"] else "NOT physical: " + "; ".join(data["violations"])
    lines.append(f"- identified standard parameters ({data['method']}): {phys}")
    c = data["consistent"]
    if c is not None:
        lines.append(
            f"- consistent fit: solver {c['solver']} status **{c['status']}**, regularisation "
            f"{c['regularisation']:g}, margin {c['margin']:g}; its base parameters within "
            f"{_num(c['max_base_deviation_sigma'], '.2g')} sigma of the weighted fit"
        )
    res = ", ".join(
        f"{j} {_num(r, '.3g')} N m ({_num(100 * q if q is not None else None, '.2g')} %)"
        for j, r, q in zip(
            data["joints"], data["residual_rms_nm"], data["relative_residual"], strict=True
        )
    )
    lines.append(f"- residual RMS per joint (share of the torque RMS): {res}")
    w = data["wls"]
    lines.append(
        f"- condition number of the weighted regressor {_num(w['condition'], '.3g')} "
        f"(columns scaled to unit norm: {_num(w['condition_scaled'], '.3g')})"
    )
    lines.append(f"- samples {data['settings'].get('samples')}, friction model {data['friction']}")
    if data["settings"].get("min_speed"):
        lines.append(f"- equations used {data['settings']['equations_used']} (the rest below the "
                     f"friction speed {data['settings']['min_speed']:g})")  # fmt: skip
    for msg in data["messages"]:
        lines.append(f"- warning: {msg}")
    lines += ["", "## Base parameters", "", "```"]
    rows = [
        [r["name"], _num(r["prior"]), _num(r["wls"]), _num(r["wls_std"], ".2g"),
         _num(100 * r["relative_std"] if r["relative_std"] is not None else None, ".2g"),
         _num(r["ols"]), "yes" if r["fitted"] else "held"]
        for r in data["base_parameters"]
    ]  # fmt: skip
    header = ["parameter", "prior", "WLS", "std", "rel. std %", "OLS", "fitted"]
    lines += table(header, rows) + ["```", "", "Expressions (SI):", ""]
    lines += [f"- `{r['name']}` = {r['expression']}" for r in data["base_parameters"]]
    lines += ["", "## Standard parameters", "", "```"]
    rows = [
        [r["name"], _num(r["prior"]), _num(r["identified"])] for r in data["standard_parameters"]
    ]
    lines += table(["parameter", "machine file", "identified"], rows) + ["```", ""]
    lines += ["Figures: " + ", ".join(f"[{f}]({f})" for f in FIGURES), ""]
    return "\n".join(lines)


def _torques(plt, ident):
    """Left: measured and identified torque per joint [kN m]; right: their difference [N m]
    with +-1 the weighted fit's per-joint residual sigma."""
    m = ident.machine
    fig, axes = plt.subplots(m.n, 2, figsize=(11, 2.4 * m.n), sharex=True, squeeze=False,
                             gridspec_kw={"width_ratios": (3, 2)})  # fmt: skip
    res = ident.tau - ident.predicted
    for i in range(m.n):
        ax, rx = axes[i]
        ax.plot(ident.t, ident.tau[:, i] / 1e3, color="0.25", lw=1.8, label="measured")
        ax.plot(ident.t, ident.predicted[:, i] / 1e3, color=joint_color(m, i), lw=1.0, ls="--",
                label="identified")  # fmt: skip
        ax.set_title(m.joint_names[i], fontsize=9, loc="left")
        finish(ax, "torque [kN m]", legend=False)
        rx.plot(ident.t, res[:, i], color=joint_color(m, i), lw=0.7)
        s = ident.wls.joint_sigma[i]
        for y in (-s, s):
            rx.axhline(y, color="0.4", lw=0.8, ls=":")
        rx.set_title(f"measured - identified: RMS {ident.residual_rms[i]:.3g} N m (dotted: +-sigma)",
                     fontsize=9, loc="left")  # fmt: skip
        finish(rx, "[N m]", legend=False)
    axes[0, 0].legend(fontsize=8, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("time t [s]")
    fig.tight_layout()
    return fig


def _parameters(plt, ident):
    """Each base parameter over |its weighted estimate|: the estimate at +-1 with its 3-sigma
    bar, the machine file's value as a cross (grey rows: held, not fitted)."""
    w = ident.wls
    prior = ident.base.matrix @ ident.prior
    scale = np.where(np.abs(w.beta) > 0, np.abs(w.beta), 1.0)
    y = np.arange(len(w.beta))
    fig, ax = plt.subplots(figsize=(8, 0.3 * len(y) + 1.6))
    colors = np.where(w.fitted, "tab:blue", "0.6")
    for k in y:
        ax.errorbar(w.beta[k] / scale[k], k, xerr=3 * w.std[k] / scale[k], fmt="o", ms=4,
                    color=colors[k], capsize=3)  # fmt: skip
    ax.plot(prior / scale, y, "x", color="tab:red", label="machine file")
    ax.set_yticks(y, ident.base.names, fontsize=7)
    ax.invert_yaxis()
    ax.axvline(0, color="k", lw=0.6)
    ax.set_xlabel("value / |weighted estimate|  (bars: 3 sigma)")
    ax.grid(alpha=0.3, axis="x")
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    return fig


def write_figures(ident, out, *, dpi: int = DPI) -> list[Path]:
    """Write the figures (:data:`FIGURES`) into `out`; returns the paths."""
    plt = pyplot()
    makers = list(zip(FIGURES, (_torques, _parameters), strict=True))
    return save_figures(plt, makers, out, dpi, None, ident)


def write_identification(
    ident, out, data: dict | None, *, source: str = "<dict>", figures: bool = True
) -> list[str]:
    """Write an identification's folder: machine.toml (physical results), report.json,
    report.md and the figures. `data` is the prior machine's parsed file (None: no machine
    file). Returns the paths written."""
    written = write_files(ident, out, data, source=source)
    path = Path(out) / "report.md"
    path.write_text(report_markdown(report_data(ident)), encoding="utf-8")
    written.append(str(path))
    if figures:
        written += [str(p) for p in write_figures(ident, out)]
    return written
