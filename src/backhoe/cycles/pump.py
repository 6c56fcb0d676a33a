"""Can the circuit's pump deliver a cycle? Pump flow and shaft power needed along an analysed
cycle against what the pump gives, and the shortest cycle time the pump allows (issue 12 §4).

Flow: the pump feeds the chamber that drives each cylinder (the cap side when it extends, the
rod side when it retracts); the other chamber returns to tank. Power: one load-sensing pump
serves every function at one pressure, the highest load pressure plus the LS margin, so its input
power is (max load pressure + margin) x the sum of the flows; lower-pressure functions are
throttled down to it in their compensators (Wikipedia, "Hydraulic machinery", section
"Load-sensing systems (LS)"). Shaft power of a pump delivering Q at p is p Q / (eta_v eta_m),
the law :func:`backhoe.hydraulics.circuit.pump_flow` limits by the pump's power limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from backhoe.cycles.analysis import CycleResult, analyze_cycle
from backhoe.errors import InputError

__all__ = ["PumpDemand", "pump_demand"]


@dataclass(frozen=True, eq=False)
class PumpDemand:
    """Pump flow and power needed along a cycle against what the pump can give.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s].
    flow_needed : ndarray, shape (N,)
        Flow into the driving chambers, summed over (boom, arm, bucket) [m^3/s].
    flow_available : float
        The pump's full-displacement delivery D n eta_v [m^3/s].
    pump_pressure : ndarray, shape (N,)
        Highest driving-chamber pressure of the moving cylinders plus the LS margin [Pa, gauge]
        (the margin alone when nothing moves; no margin for an open-centre pump).
    power_needed : ndarray, shape (N,)
        Pump shaft power pump_pressure x flow_needed / (eta_v eta_m) [W].
    power_available : float or None
        The pump's shaft power limit [W]; None when it has none.
    pressure_available : float or None
        The pump's compensator cut-off [Pa]; None for a fixed pump. Not part of `deliverable`:
        a cycle above it is above relief too, which the cycle analysis reports.
    peak_flow, peak_flow_time : float
        Largest flow_needed [m^3/s] and when it occurs [s].
    peak_power, peak_power_time : float
        Largest power_needed [W] and when it occurs [s].
    flow_margin_min : float
        1 - peak_flow / flow_available [1]: the smallest spare share of the pump's flow;
        negative when the cycle needs more than the pump gives.
    deliverable : bool
        flow_needed <= flow_available at every sample, and power_needed <= power_available
        where the pump has a power limit.
    duration : float
        The cycle's duration T [s].
    shortest_cycle_time : float
        T x max(peak_flow / flow_available, peak_power / power_available) [s]: the cycle played
        uniformly faster (or slower) until the binding limit is just met.
    limited_by : {"flow", "power"}
        Which limit sets shortest_cycle_time.
    """

    t: np.ndarray
    flow_needed: np.ndarray
    flow_available: float
    pump_pressure: np.ndarray
    power_needed: np.ndarray
    power_available: float | None
    pressure_available: float | None
    peak_flow: float
    peak_flow_time: float
    peak_power: float
    peak_power_time: float
    flow_margin_min: float
    deliverable: bool
    duration: float
    shortest_cycle_time: float
    limited_by: str

    # the unit of each as_dict() key
    UNITS: ClassVar[dict] = {
        "t": "s",
        "flow_needed": "m^3/s",
        "flow_available": "m^3/s",
        "pump_pressure": "Pa",
        "power_needed": "W",
        "power_available": "W",
        "pressure_available": "Pa",
        "peak_flow": "m^3/s",
        "peak_flow_time": "s",
        "peak_power": "W",
        "peak_power_time": "s",
        "flow_margin_min": "1 (1 - peak_flow / flow_available)",
        "deliverable": None,
        "duration": "s",
        "shortest_cycle_time": "s",
        "limited_by": None,
    }

    def as_dict(self) -> dict:
        """JSON-able: arrays as lists, SI units (m^3/s, Pa, W, s)."""
        out = {}
        for key in self.UNITS:
            v = getattr(self, key)
            if isinstance(v, np.ndarray):
                out[key] = v.astype(float).tolist()
            elif isinstance(v, (bool, np.bool_)):
                out[key] = bool(v)
            elif isinstance(v, str) or v is None:
                out[key] = v
            else:
                out[key] = float(v)
        return out


def _result(machine, cycle, analysis) -> CycleResult:
    if not isinstance(cycle, CycleResult):
        return analyze_cycle(machine, cycle, **analysis)
    if analysis:
        raise InputError(
            f"pump_demand: {sorted(analysis)} are analysis options; a CycleResult is already "
            "analysed, give them to analyze_cycle instead"
        )
    if cycle.machine_name != machine.name:
        raise InputError(
            f"pump_demand: the cycle result is for machine '{cycle.machine_name}', not "
            f"'{machine.name}'"
        )
    return cycle


def pump_demand(machine, cycle, **analysis) -> PumpDemand:
    """The pump flow and shaft power a cycle needs and whether the machine's pump gives them.

    Flow needed, per cylinder: count A_cap ds/dt when extending, count A_rod |ds/dt| when
    retracting (the driving chamber is fed, the other returns to tank); summed over the boom,
    arm and bucket. A swing joint's motor is not in the machine data, so a 4-DOF cycle's swing
    flow is not counted.

    Power needed: the driving chamber's pressure p_load is the cycle's cylinder force over the
    driving side's area (zero where the force helps the motion), with the other chamber at tank
    pressure (zero gauge; its back-pressure is neglected). One pump feeds all functions at the
    highest p_load of the moving cylinders plus the LS margin, so the shaft power is
    (max p_load + margin) x flow_needed / (eta_v eta_m).

    Shortest cycle time: playing the cycle uniformly faster by a factor r scales every cylinder
    rate, hence every flow, by r; with the pressures held, the power scales by r too. So
    T_min = T max(peak_flow / flow_available, peak_power / power_available). This neglects that
    inertia forces (and so pressures) grow with r^2. T_min > T means the cycle as written asks
    more than the pump gives. The pump's pressure limit is the relief check of the cycle
    analysis (``CycleResult.relief``), not part of this one.

    Parameters
    ----------
    machine : Machine
        A machine with a ``[circuit]`` section (InputError otherwise).
    cycle : CycleResult, or a cycle as :func:`backhoe.analyze_cycle` takes it
        An analysed cycle of this machine, or a cycle name, file, Cycle or Trajectory, which is
        analysed with ``analyze_cycle(machine, cycle, **analysis)``.
    **analysis : keyword arguments
        Options of :func:`backhoe.analyze_cycle` (dt, soil, terrain, ...) when `cycle` is not a
        CycleResult.

    Returns
    -------
    PumpDemand
    """
    if machine.circuit is None:
        raise InputError(
            f"the machine has no [circuit] section (machine '{machine.name}'); pump flow and "
            "power need the circuit's pump"
        )
    machine.require_hydraulics()
    result = _result(machine, cycle, analysis)
    cyl = result.cylinders
    pump = machine.circuit.pump
    t = np.asarray(result.t, dtype=float)
    flow = cyl.flow.sum(axis=1)
    p_load = np.where(cyl.velocity >= 0, cyl.cap_pressure, cyl.rod_pressure)  # (N, 3)
    margin = 0.0 if pump.ls_margin is None else pump.ls_margin
    pressure = np.where(cyl.flow > 0, p_load, 0.0).max(axis=1) + margin
    power = pressure * flow / (pump.volumetric_efficiency * pump.mechanical_efficiency)
    i, j = int(np.argmax(flow)), int(np.argmax(power))
    ratios = {"flow": flow[i] / pump.max_flow}
    if pump.power_limit is not None:
        ratios["power"] = power[j] / pump.power_limit
    limited_by = max(ratios, key=ratios.get)
    duration = float(t[-1] - t[0])
    return PumpDemand(
        t=t,
        flow_needed=flow,
        flow_available=float(pump.max_flow),
        pump_pressure=pressure,
        power_needed=power,
        power_available=pump.power_limit,
        pressure_available=pump.max_pressure,
        peak_flow=float(flow[i]),
        peak_flow_time=float(t[i]),
        peak_power=float(power[j]),
        peak_power_time=float(t[j]),
        flow_margin_min=float(1.0 - ratios["flow"]),
        deliverable=bool(max(ratios.values()) <= 1.0),
        duration=duration,
        shortest_cycle_time=float(duration * ratios[limited_by]),
        limited_by=limited_by,
    )
