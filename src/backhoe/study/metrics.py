"""The metrics a study keeps per rollout, computed from one batched :class:`SimulationResult`.

Each metric names the recorded series it needs (``simulate(record=...)``), so a study records
only those; ``success`` and its checks come from the result's outcomes, which the compiled
kernel computes as it runs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["StudyMetric", "METRICS", "record_for", "metric_columns"]

CYLINDERS = ("boom", "arm", "bucket")


@dataclass(frozen=True)
class StudyMetric:
    """A metric: its name (in a study's ``metrics``), the unit of its columns, what it is and
    the series it needs from the run."""

    name: str
    unit: str
    description: str
    needs: tuple = ()


METRICS = {
    m.name: m
    for m in (
        StudyMetric("success", "-", "every check held: integrated, tracked within the "
                    "tolerance, relief limits never acted, no end-stop hit (with integration_ok, "
                    "tracking_ok, force_limits_ok, end_stops_ok beside it)"),
        StudyMetric("tracking_error", "rad", "max over joints and time of |q_ref - q|"),
        StudyMetric("peak_torque", "N m", "max over time of |tau| (applied, after the force "
                    "limits), one column per joint: peak_torque.<joint>", ("tau",)),
        StudyMetric("peak_pressure", "Pa", "max over time of the loaded chamber's gauge pressure "
                    "f / (count A_cap) pushing, -f / (count A_rod) pulling (the other chamber "
                    "at tank), one column per cylinder: peak_pressure.<cylinder>",
                    ("cylinder_force",)),
        StudyMetric("energy", "J", "positive actuator work: trapezoid over the samples of "
                    "sum_j max(tau_j qd_j, 0)", ("tau", "qd")),
        StudyMetric("payload", "m^3", "largest soil volume in the bucket over the run (0 "
                    "without soil)", ("payload_volume",)),
        StudyMetric("cycle_time", "s", "duration of the run (the cycle's, or up to the sample "
                    "where it failed to integrate)"),
    )
}  # fmt: skip


def record_for(names) -> list[str]:
    """The series simulate must record for the metrics `names`."""
    out = []
    for name in names:
        out += [s for s in METRICS[name].needs if s not in out]
    return out


def metric_columns(names, result, machine) -> list[dict]:
    """Per rollout, the columns of the metrics `names`.

    Parameters
    ----------
    names : sequence of str
        Metric names (:data:`METRICS`).
    result : SimulationResult
        A batched run (a leading (B,) axis on every series and outcome).
    machine : Machine
        Its plant (joint names, cylinder areas).

    Returns
    -------
    list of dict
        B dicts of {column: value} (Python floats and bools; None for a check that did not
        apply).
    """
    o = result.outcomes
    B = np.shape(o.success)[0]
    cols: dict = {}
    if "success" in names:
        cols["success"] = np.asarray(o.success, bool)
        for check in ("integration_ok", "tracking_ok", "force_limits_ok", "end_stops_ok"):
            v = getattr(o, check)
            cols[check] = [None] * B if v is None else np.asarray(v, bool)
    if "tracking_error" in names:
        err = o.tracking_error_max
        cols["tracking_error"] = np.full(B, np.nan) if err is None else np.max(err, axis=1)
    if "peak_torque" in names:
        peak = np.max(np.abs(result.tau), axis=1) if result.t.size else np.zeros((B, machine.n))
        for j, joint in enumerate(machine.joint_names):
            cols[f"peak_torque.{joint}"] = peak[:, j]
    if "peak_pressure" in names and result.cylinder_force is not None:
        for name, p in zip(CYLINDERS, _pressures(result, machine), strict=True):
            cols[f"peak_pressure.{name}"] = p
    if "energy" in names:
        power = np.maximum(result.tau * result.qd, 0.0).sum(axis=2)  # (B, N) [W]
        cols["energy"] = np.trapezoid(power, result.t, axis=1)
    if "payload" in names:
        v = result.payload_volume
        cols["payload"] = np.max(v, axis=1) if v is not None and v.shape[1] else np.zeros(B)
    if "cycle_time" in names:
        cols["cycle_time"] = np.full(B, float(result.t[-1] - result.t[0]) if result.t.size else 0.0)
    return [{c: _scalar(v[j]) for c, v in cols.items()} for j in range(B)]


def _pressures(result, machine):
    """(3,) arrays (B,) of the peak loaded-chamber pressure [Pa] per cylinder."""
    f = np.asarray(result.cylinder_force)  # (B, N, 3) [N]
    out = []
    for k, c in enumerate(machine.hydraulics.cylinders):
        fk = f[:, :, k]
        p = np.where(fk >= 0, fk / (c.count * c.cap_area), -fk / (c.count * c.rod_area))
        out.append(p.max(axis=1) if fk.shape[1] else np.zeros(fk.shape[0]))
    return out


def _scalar(v):
    if v is None:
        return None
    if isinstance(v, np.bool_ | bool):
        return bool(v)
    return float(v)
