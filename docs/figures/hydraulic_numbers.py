"""The hydraulic-simulation numbers quoted in docs/simulation.md ("Hydraulic actuation") and
docs/hydraulics.md ("The coupled model"), recomputed with the engine. tests/test_docs.py checks
that every line `statements()` returns appears in the pages, so the pages follow the model.

Run: python docs/figures/hydraulic_numbers.py   (prints the statements and the step table)
"""

from __future__ import annotations

import numpy as np

import backhoe

STEPS = (0.5e-3, 1e-3, 2e-3, 5e-3, 10e-3)  # ROS2 steps of the step table [s]
AUDIT_KJ = ("pump_shaft", "pump_loss", "throttling", "relief", "make_up", "compression",
            "cylinder_friction", "soil", "mechanical", "residual")  # fmt: skip


def work_cycle(dt: float = 1e-3, **ground):
    """`work-cycle` on the valve servo (ROS2 at dt [s]); ground: soil=, terrain= (else the
    cycle's own constant tip loads)."""
    m = backhoe.load_machine("mini-backhoe")
    return backhoe.simulate(
        m, "work-cycle", actuation="hydraulic", controller="valve-servo", dt=dt, **ground
    )


def passive_hold(duration: float = 5.0):
    """Every spool at zero from work-cycle's start pose, chambers at the holding pressures."""
    m = backhoe.load_machine("mini-backhoe")
    q0 = backhoe.load_cycle("work-cycle").start  # [rad]
    return q0, backhoe.simulate(m, None, actuation="hydraulic", controller=None, q0=q0,
                                duration=duration, dt=1e-3)  # fmt: skip


def summary(r) -> dict:
    """The quoted quantities of one run: tracking error per joint [deg], peak cap and rod
    pressure per cylinder [MPa], peak pump pressure [MPa] and flow [L/min], the audit [kJ]."""
    a = r.energy_audit
    return {
        "success": bool(r.success),
        "error_deg": np.degrees(np.abs(r.q - r.q_ref).max(axis=0)),
        "p_peak": r.pressure.max(axis=0) / 1e6,  # (3, 2) [MPa]
        "pump_p": float(r.pump_pressure.max() / 1e6),
        "pump_q": float(r.pump_flow.max() * 60e3),
        "audit": {k: a[k] / 1e3 for k in AUDIT_KJ},
        "closure": abs(a["residual"]) / a["pump_shaft"],
        "actuator_kj": a["actuator_work"] / 1e3,
    }


def row(name: str, s: dict) -> str:
    """One row of the work-cycle table in docs/simulation.md."""
    e, p = s["error_deg"], s["p_peak"]
    return (f"| {name} | {'yes' if s['success'] else 'no'} | {e[0]:.2f} / {e[1]:.2f} / {e[2]:.2f} "
            f"| {p[0, 0]:.1f} / {p[1, 0]:.1f} / {p[2, 0]:.1f} | {p[0, 1]:.1f} / {p[1, 1]:.1f} / "
            f"{p[2, 1]:.1f} | {s['pump_p']:.1f} | {s['pump_q']:.1f} |")  # fmt: skip


def audit_row(name: str, s: dict) -> str:
    """One row of the energy table [kJ]."""
    a = s["audit"]
    return f"| {name} | " + " | ".join(f"{a[k]:.3f}" for k in AUDIT_KJ) + " |"


def step_rows(steps=STEPS) -> list[str]:
    """The step table: per ROS2 step, success, the bucket's tracking error [deg], the largest
    departure from the finest run's q (interpolated) per joint [deg], the peak chamber
    pressure [MPa] and the audit's closure [% of the pump shaft energy]."""
    runs = {dt: work_cycle(dt) for dt in steps}
    fine = runs[min(steps)]
    out = []
    for dt, r in runs.items():
        s = summary(r)
        qi = np.stack([np.interp(r.t, fine.t, fine.q[:, j]) for j in range(3)], axis=1)
        d = np.degrees(np.abs(r.q - qi).max(axis=0))
        out.append(f"| {dt * 1e3:g} | {'yes' if s['success'] else 'no'} | "
                   f"{s['error_deg'][2]:.2f} | {d[0]:.2f} / {d[1]:.2f} / {d[2]:.2f} | "
                   f"{s['p_peak'].max():.1f} | {s['closure'] * 100:.2f} |")  # fmt: skip
    return out


def statements(runs: dict) -> list[str]:
    """Every text the pages quote, from runs = {"loads": summary, "loam": summary, "hold":
    (q0, result)}."""
    out = [row("cycle loads (2 / 3 kN)", runs["loads"]), row("loam, flat:-0.8", runs["loam"])]
    out += [audit_row("cycle loads", runs["loads"]), audit_row("loam, flat:-0.8", runs["loam"])]
    worst = max(runs["loads"]["closure"], runs["loam"]["closure"])
    out.append(f"closes to {worst * 100:.2f} % of the pump shaft energy")
    loam = runs["loam"]["audit"]
    out.append(f"in loam {loam['soil'] / loam['pump_shaft'] * 100:.0f} % of it reaches the soil")
    q = runs["loads"]
    out.append(f"never needs more than {max(q['pump_q'], runs['loam']['pump_q']):.1f} of its")
    q0, hold = runs["hold"]
    sag = np.abs(hold.q - q0).max()
    out.append(f"the joints stay within {sag:.1e} rad of q0 over 5 s")
    return out


def main() -> None:
    runs = {"loads": summary(work_cycle()),
            "loam": summary(work_cycle(soil="loam", terrain="flat:-0.8")),
            "hold": passive_hold()}  # fmt: skip
    for s in statements(runs):
        print(s)
    for line in step_rows():
        print(line)


if __name__ == "__main__":
    main()
