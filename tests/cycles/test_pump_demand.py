"""Pump demand of a cycle (backhoe.pump_demand): the flow needed against an independent finite
difference of the cylinder lengths, the uniform time-scaling law of the shortest cycle time, the
shared LS pump pressure, agreement with the pump law of backhoe.hydraulics.circuit, and a
smaller pump or a lower power limit flipping `deliverable`."""

import dataclasses
import math

import numpy as np
import pytest
from helpers import preset_data

import backhoe
from backhoe.cycles.spec import cycle_from_dict
from backhoe.hydraulics.circuit import pump_flow

# The work cycle's start pose (work-cycle.toml): tip on the ground at about (1.85, -0.60) m.
START_DEG = [22.452, 278.730, 353.818]


@pytest.fixture(scope="module")
def mini():
    return backhoe.load_machine("mini-backhoe")


def _move(duration, target=(40.0, 265.0, 330.0)):
    """Rest to rest in joint space: boom up, arm and bucket in (quintic, `duration` s)."""
    seg = {"name": "move", "kind": "joint", "target_deg": list(target), "duration": duration}
    return cycle_from_dict({"name": "move", "start_deg": START_DEG, "segments": [seg]})


def _machine(**pump):
    """mini-backhoe with its [circuit.pump] entries replaced by `pump`."""
    data = preset_data()
    data["circuit"]["pump"].update(pump)
    return backhoe.machine_from_dict(data, source="mini-backhoe, pump changed")


def _areas(machine):
    """count x cap and rod (annulus) areas (3,) [m^2] from bore and rod diameter."""
    cyl = machine.hydraulics.cylinders
    n = np.array([c.count for c in cyl], dtype=float)
    bore = np.array([c.bore for c in cyl])
    rod = np.array([c.rod_diameter for c in cyl])
    return n * math.pi / 4 * bore**2, n * math.pi / 4 * (bore**2 - rod**2)


def test_flow_needed_is_the_chamber_areas_times_the_stroke_rate(mini):
    """Central differences of the cylinder lengths along a finely sampled smooth cycle, times
    the fed chamber's area: independent of the cylinder Jacobian the analysis uses."""
    traj = backhoe.sample_cycle(mini, _move(4.0), dt=1e-3)
    d = backhoe.pump_demand(mini, traj)
    s = backhoe.cylinder_lengths(mini, traj.q)  # (N, 3) [m]
    sd = np.gradient(s, traj.t, axis=0)
    cap, rod = _areas(mini)
    flow = (cap * np.maximum(sd, 0.0) + rod * np.maximum(-sd, 0.0)).sum(axis=1)
    inner = slice(1, -1)  # np.gradient is one-sided at the ends
    np.testing.assert_allclose(d.flow_needed[inner], flow[inner], rtol=0, atol=1e-6 * d.peak_flow)
    assert d.flow_available == pytest.approx(22e-6 * 2200 / 60 * 0.95, rel=1e-12)  # D n eta_v
    k = int(np.argmax(flow))
    assert d.peak_flow_time == pytest.approx(traj.t[k], abs=2e-3)


def test_playing_the_cycle_twice_as_fast_doubles_the_flow_not_the_shortest_time(mini):
    slow = backhoe.pump_demand(mini, _move(4.0), dt=0.01)
    fast = backhoe.pump_demand(mini, _move(2.0), dt=0.005)  # the same samples in scaled time
    assert fast.peak_flow == pytest.approx(2 * slow.peak_flow, rel=1e-9)
    assert fast.peak_flow_time == pytest.approx(slow.peak_flow_time / 2, rel=1e-9)
    assert slow.limited_by == fast.limited_by == "flow"
    assert fast.shortest_cycle_time == pytest.approx(slow.shortest_cycle_time, rel=1e-9)


def test_the_cycle_retimed_to_its_shortest_time_just_uses_the_whole_pump(mini):
    first = backhoe.pump_demand(mini, _move(4.0), dt=0.01)
    T = first.shortest_cycle_time
    assert first.limited_by == "flow" and T < first.duration and first.deliverable
    tight = backhoe.pump_demand(mini, _move(T), dt=0.01 * T / 4.0)
    assert tight.peak_flow == pytest.approx(tight.flow_available, rel=1e-9)
    assert tight.shortest_cycle_time == pytest.approx(tight.duration, rel=1e-9)
    assert tight.flow_margin_min == pytest.approx(0.0, abs=1e-9)


def test_one_pump_pressure_serves_every_function(mini):
    """The pump runs at the highest driving pressure + LS margin; with one function moving that
    is its own load pressure (the per-cylinder sum), with several it is at least that sum."""
    pump = mini.circuit.pump
    eta = pump.volumetric_efficiency * pump.mechanical_efficiency
    for target, alone in (((40.0, 278.730, 353.818), True), ((40.0, 265.0, 330.0), False)):
        r = backhoe.analyze_cycle(mini, _move(3.0, target), dt=0.01)
        d = backhoe.pump_demand(mini, r)
        cyl = r.cylinders
        p_load = np.where(cyl.velocity >= 0, cyl.cap_pressure, cyl.rod_pressure)
        per_cylinder = ((p_load + pump.ls_margin) * cyl.flow).sum(axis=1) / eta
        if alone:
            np.testing.assert_allclose(d.power_needed, per_cylinder, rtol=1e-12)
        else:
            assert np.all(d.power_needed >= per_cylinder * (1 - 1e-12))
            assert d.power_needed.max() > 1.05 * per_cylinder.max()
        moving = cyl.flow > 0
        expect = np.where(moving, p_load, 0.0).max(axis=1) + pump.ls_margin
        np.testing.assert_allclose(d.pump_pressure, expect, rtol=1e-12)


@pytest.mark.parametrize("power_limit_kw", [9.0, 1.0])
def test_deliverable_agrees_with_the_pump_law(power_limit_kw):
    """backhoe.hydraulics.circuit.pump_flow, the pump the simulation uses, gives at each
    sample's pump pressure at least the flow needed exactly when pump_demand says deliverable
    (work-cycle stays below the compensator's 20 MPa start, so only flow and power bind)."""
    m = _machine(power_limit_kw=power_limit_kw)
    d = backhoe.pump_demand(m, "work-cycle")
    pump = m.circuit.pump
    assert d.pump_pressure.max() < pump.max_pressure - pump.compensator_band
    gives = pump_flow(d.pump_pressure, pump)
    assert d.deliverable == bool(np.all(gives >= d.flow_needed))
    assert d.deliverable == (power_limit_kw == 9.0)


def test_a_smaller_pump_or_engine_makes_work_cycle_undeliverable(mini):
    ok = backhoe.pump_demand(mini, "work-cycle")
    assert ok.deliverable and ok.limited_by == "flow" and ok.shortest_cycle_time < ok.duration
    # 12 cm^3/rev x 2200 rpm x 0.95 = 25.1 L/min, below the flow the lift needs
    small = backhoe.pump_demand(_machine(displacement_cm3_rev=12.0), "work-cycle")
    assert small.peak_flow == pytest.approx(ok.peak_flow, rel=1e-12)
    assert not small.deliverable and small.flow_margin_min < 0 and small.limited_by == "flow"
    assert small.shortest_cycle_time == pytest.approx(
        ok.shortest_cycle_time * 22.0 / 12.0, rel=1e-12
    )
    assert small.shortest_cycle_time > small.duration
    weak = backhoe.pump_demand(_machine(power_limit_kw=1.0), "work-cycle")
    assert not weak.deliverable and weak.limited_by == "power" and weak.flow_margin_min > 0
    assert weak.shortest_cycle_time == pytest.approx(
        weak.duration * weak.peak_power / 1e3, rel=1e-12
    )


def test_without_a_circuit_it_is_an_input_error():
    data = preset_data()
    data.pop("circuit")
    plain = backhoe.machine_from_dict(data, source="mini-backhoe without [circuit]")
    with pytest.raises(backhoe.InputError, match=r"the machine has no \[circuit\] section"):
        backhoe.pump_demand(plain, "work-cycle")


def test_a_result_of_another_machine_or_with_analysis_options_is_refused(mini):
    r = backhoe.analyze_cycle(mini, "work-cycle")
    with pytest.raises(backhoe.InputError, match="analysis options"):
        backhoe.pump_demand(mini, r, dt=0.02)
    data = preset_data()
    data["name"] = "other"
    other = backhoe.machine_from_dict(data, source="renamed")
    with pytest.raises(backhoe.InputError, match="is for machine 'mini-backhoe', not 'other'"):
        backhoe.pump_demand(other, r)


def test_as_dict_is_si_and_names_every_unit(mini):
    d = backhoe.pump_demand(mini, "work-cycle")
    out = d.as_dict()
    assert set(out) == set(d.UNITS) == {f.name for f in dataclasses.fields(d)}
    assert len(out["flow_needed"]) == d.t.size and out["limited_by"] == "flow"
    assert out["power_available"] == 9000.0  # W, the preset's 9.0 kW
