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
            f"{_num(c['max_base_deviation_sigma'], '.2f')} sigma of the weighted fit"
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
    m = ident.machine
    fig, axes = plt.subplots(m.n, 1, figsize=(9, 2.4 * m.n), sharex=True, squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        ax.plot(ident.t, ident.tau[:, i] / 1e3, color="0.3", lw=1.6, label="measured")
        ax.plot(
            ident.t,
            ident.predicted[:, i] / 1e3,
            color=joint_color(m, i),
            lw=1.0,
            ls="--",
            label="identified",
        )
        ax.plot(
            ident.t,
            (ident.tau[:, i] - ident.predicted[:, i]) / 1e3,
            color="tab:red",
            lw=0.6,
            label="residual",
        )
        ax.set_title(
            f"{m.joint_names[i]}: residual RMS {ident.residual_rms[i]:.3g} N m", fontsize=9
        )
        finish(ax, "torque [kN m]", legend=i == 0)
    axes[-1, 0].set_xlabel("time t [s]")
    fig.tight_layout()
    return fig


def _parameters(plt, ident):
    w = ident.wls
    prior = ident.base.matrix @ ident.prior
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(w.fitted & (w.std > 0), (w.beta - prior) / w.std, 0.0)
    fig, ax = plt.subplots(figsize=(9, 0.28 * len(z) + 1.5))
    y = np.arange(len(z))
    ax.barh(y, z, color=np.where(w.fitted, "tab:blue", "0.7"))
    ax.set_yticks(y, ident.base.names, fontsize=7)
    ax.invert_yaxis()
    ax.axvline(0, color="k", lw=0.6)
    ax.set_xlabel("(WLS - machine file) / std  (grey: held, not fitted)")
    ax.grid(alpha=0.3, axis="x")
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
