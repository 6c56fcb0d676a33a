"""The closed loop's plant: rigid machine, relief-pressure force limits, stroke end-stops,
joint friction and the tip force (the soil model with its payload, or a cycle's constant load).

Every array is batched along B rollouts: q, qd, tau (B, n) [rad, rad/s, N m].
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from backhoe.control import mid_range_inertia
from backhoe.dynamics import api as dyn
from backhoe.dynamics import lagrange
from backhoe.hydraulics.api import joint_limits
from backhoe.hydraulics.geometry import cylinder_kinematics
from backhoe.kinematics.chain import frames
from backhoe.model.constants import STANDARD_GRAVITY
from backhoe.model.friction import COULOMB_EPS  # rad/s: tanh(qd / COULOMB_EPS)
from backhoe.soil.interaction import MOBILISATION_DISTANCE, soil_state

__all__ = ["Plant", "payload_unit", "end_stop_stiffness", "STOP_OMEGA", "COULOMB_EPS"]

STOP_OMEGA = 200.0  # rad/s: natural frequency of an end-stop on its joint's own inertia


def end_stop_stiffness(machine, omega: float = STOP_OMEGA) -> tuple[np.ndarray, np.ndarray]:
    """(k, c) per joint [N m/rad, N m s/rad] of the end-stops: critically damped springs at
    `omega` [rad/s] on the diagonal of M at the middle of the joint ranges. simulate() uses
    STOP_OMEGA = 200 rad/s, lowered to 0.5 / dt for rk4 steps above 2.5 ms so that the explicit
    integrator stays stable (RK4's limit is omega dt = 2.8)."""
    inertia = mid_range_inertia(machine)
    return inertia * omega**2, 2 * inertia * omega


def payload_unit(machine):
    """The machine with only a 1 kg point mass at the payload's centre of mass in the bucket
    (massless links): its M, C qd + G and energy per kilogram of payload."""
    n = machine.n
    com = np.zeros((n, 3))
    com[-1, :2] = machine.bucket.payload_com
    return dataclasses.replace(
        machine, mass=np.r_[np.zeros(n - 1), 1.0], com=com, inertia=np.zeros((n, 3, 3))
    )


class Plant:
    """Right-hand side of the closed loop for a batch of rollouts."""

    def __init__(
        self, machine, soil, soil_model, terrain, force_limits, end_stops, stop_omega,
        mobilisation_distance=MOBILISATION_DISTANCE,
    ):  # fmt: skip
        self.m = machine
        self.k = machine.n - 3
        self.hyd = machine.hydraulics
        self.force_limits = force_limits and self.hyd is not None
        self.end_stops = end_stops
        self.soil, self.soil_model, self.terrain = soil, soil_model, terrain
        self.mobilisation_distance = mobilisation_distance  # [m], soil.interaction
        self.visc = machine.friction_viscous
        self.coul = machine.friction_coulomb
        if self.hyd is not None:
            self.push = np.array([c.push_capacity for c in self.hyd.cylinders])
            self.pull = np.array([c.pull_capacity for c in self.hyd.cylinders])
        self.g = machine.gravity
        self.conv = dyn.get_conventions("physical")
        self.lo, self.hi = joint_limits(machine).T
        self.stop_k, self.stop_c = end_stop_stiffness(machine, stop_omega)
        if soil is not None:
            self.unit = payload_unit(machine)
            self.density = soil.gamma / STANDARD_GRAVITY if hasattr(soil, "gamma") else 0.0
            self.capacity = machine.bucket.heaped_capacity

    @functools.cached_property
    def cm(self):
        """The plant's compiled M, C, G (the numpy path's; built on first use)."""
        return lagrange.compiled_model(self.m)

    @functools.cached_property
    def unit_model(self):
        """The compiled M, C, G of a unit point mass at the payload's centre of mass; built on
        first use (the compiled kernel never needs it)."""
        return lagrange.compiled_model(self.unit)

    def actuator(self, q, tau_cmd):
        """(applied torque, cylinder forces or None) after the relief-pressure force limits."""
        if self.hyd is None:
            return tau_cmd, None
        _, ds, _ = cylinder_kinematics(self.m, q)
        f = tau_cmd[:, self.k :] / ds
        if self.force_limits:
            f = np.clip(f, -self.pull, self.push)
        tau = tau_cmd.copy()
        tau[:, self.k :] = f * ds
        return tau, f

    def accel(self, q, qd, tau, payload, mobilisation, load=None):
        """qdd (B, n), soil force (B, 3) [N], sweep rate (B,) [m^3/s] and the soil's
        mobilisation rate (B,) [1/s] for applied torques tau [N m] at the payload (B,) [m^3] and
        mobilisation (B,) [-]; `load` is the cycle segment's constant ResistiveForce (used when
        no soil model is given)."""
        th = q + self.m.theta_offset
        M = self.cm.mass(th)
        bias = self.cm.tau(th, qd, np.zeros_like(q), self.g)
        ext = tau - self.visc * qd - self.coul * np.tanh(qd / COULOMB_EPS)
        if self.end_stops:
            ext = ext + self.stops(q, qd)
        F = np.zeros((q.shape[0], 3))
        rate = np.zeros(q.shape[0])
        m_rate = np.zeros(q.shape[0])
        if load is not None and self.soil is None:
            ext = ext - dyn.load_torque_batch(self.m, q, load, self.conv)
            F = frames(self.m, q)[:, self.k, :3, :2] @ load.soil_force_in_plane()
        if self.soil is not None:
            F, rate, m_rate = soil_state(self.m, q, qd, self.soil, self.soil_model, self.terrain,
                                         payload, mobilisation=mobilisation,
                                         distance=self.mobilisation_distance)  # fmt: skip
            ext = ext - dyn.load_torque_batch(self.m, q, F, self.conv)
            mass = self.density * payload
            if np.any(mass > 0):  # the payload: a point mass, M and C qd + G per kilogram
                M = M + mass[:, None, None] * self.unit_model.mass(th)
                bias = bias + mass[:, None] * self.unit_model.tau(th, qd, np.zeros_like(q), self.g)
            rate = np.where(payload >= self.capacity, 0.0, rate)
        qdd = np.linalg.solve(M, (ext - bias)[..., None])[..., 0]
        return qdd, F, rate, m_rate

    def stops(self, q, qd):
        """Spring-dampers past the ends of the joint ranges the strokes allow (the cylinder ends
        mapped to joint angles, backhoe.joint_limits), acting in joint space so that their
        stiffness does not fade where a cylinder's moment arm vanishes near its toggle."""
        over = np.clip(q - self.hi, 0, None)
        under = np.clip(self.lo - q, 0, None)
        return (
            -self.stop_k * over
            + self.stop_k * under
            - self.stop_c * qd * ((over > 0) | (under > 0))
        )
