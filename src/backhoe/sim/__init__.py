"""Closed-loop simulation: the arguments and the run (setup), the plant, the reference, the
controller in its loop, one runner per integrator (rk4, ivp, compiled on the numba kernel in
:mod:`.kernel`), and the result with its named outcomes."""

from backhoe.sim.simulate import INTEGRATORS, Outcomes, SimulationResult, simulate

__all__ = ["SimulationResult", "Outcomes", "simulate", "INTEGRATORS"]
