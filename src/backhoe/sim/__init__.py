"""Closed-loop simulation: the plant, the integrators, the result, and the optional compiled
kernel (:mod:`.kernel`, numba)."""

from backhoe.sim.simulate import INTEGRATORS, SimulationResult, simulate

__all__ = ["SimulationResult", "simulate", "INTEGRATORS"]
