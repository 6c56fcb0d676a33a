"""Simulated logs for tests and the docs: a machine, a motion, friction, sensor noise -> a file.

:func:`synthetic_log` computes the actuator torques of a given motion by inverse dynamics (no
tip load) plus a friction model, the cylinder forces that carry them
(:func:`backhoe.cylinder_forces`) and a chamber-pressure split with the return chamber at a
stated back pressure (:func:`backhoe.identify.torques.chamber_pressures`), adds Gaussian noise to
the angles and pressures (the primary sensors), and writes every column of the default map
(:mod:`backhoe.identify.log`) plus lengths, forces and torques derived from the noisy sensors::

    t_s, q_<joint>_rad, s_<cyl>_m, p_<cyl>_cap_pa, p_<cyl>_rod_pa, f_<cyl>_n, tau_<joint>_nm

:func:`log_from_simulation` writes the same columns from a simulated run (duck-typed, since
identify sits below sim); :func:`perturbed_machine` makes the "real" machine whose parameters an
identification should recover.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from backhoe.dynamics.api import inverse_dynamics
from backhoe.errors import InputError, short_repr
from backhoe.hydraulics.api import cylinder_forces, cylinder_jacobian, cylinder_lengths
from backhoe.identify.parameters import machine_with_parameters, standard_parameters
from backhoe.identify.torques import chamber_pressures, cylinder_force_from_pressures, joint_torques
from backhoe.model.friction import COULOMB_EPS, CYLINDER_COULOMB_EPS
from backhoe.model.hydraulics import CYLINDER_NAMES
from backhoe.model.tables import write_table

__all__ = [
    "Friction",
    "machine_friction",
    "SyntheticLog",
    "synthetic_log",
    "log_from_simulation",
    "perturbed_machine",
    "write_columns",
    "DEFAULT_BACK_PRESSURE",
]

# return-line back pressure of a mobile valve's tank port, a few bar; 5 bar is a pick
DEFAULT_BACK_PRESSURE = 5e5  # Pa gauge


@dataclass(frozen=True)
class Friction:
    """Viscous plus smoothed Coulomb friction, per joint or per cylinder.

    kind="joint": tau_f = fv qd + fc tanh(qd / eps), viscous (n,) [N m s/rad], coulomb (n,)
    [N m], eps [rad/s]. kind="cylinder": tau_f = (ds/dq)^T (fv sd + fc tanh(sd / eps)) with
    sd = (ds/dq) qd, viscous (3,) [N s/m], coulomb (3,) [N], eps [m/s]. With the eps of
    :mod:`backhoe.model.friction` these are the plant's laws and the regressor's columns
    (:func:`machine_friction`).
    """

    kind: str
    viscous: np.ndarray
    coulomb: np.ndarray
    eps: float

    def torque(self, machine, q, qd) -> np.ndarray:
        """The friction torque the actuators overcome, (N, n) [N m] for q, qd (N, n)."""
        if self.kind == "joint":
            return self.viscous * qd + self.coulomb * np.tanh(qd / self.eps)
        if self.kind == "cylinder":
            J = cylinder_jacobian(machine, q).reshape(-1, 3, machine.n)
            sd = np.einsum("ncj,nj->nc", J, qd)
            f = self.viscous * sd + self.coulomb * np.tanh(sd / self.eps)
            return np.einsum("ncj,nc->nj", J, f)
        raise InputError(f"friction `kind` = {self.kind!r}; expected 'joint' or 'cylinder'")


def machine_friction(machine, kind: str = "cylinder") -> Friction:
    """The machine file's friction as the regressor models it: kind="joint" the links'
    friction_viscous / friction_coulomb, kind="cylinder" the circuit chambers' viscous and
    Coulomb friction (without the Stribeck excess; :mod:`backhoe.identify.parameters`)."""
    values = standard_parameters(machine, friction=kind)[10 * machine.n :]
    eps = COULOMB_EPS if kind == "joint" else CYLINDER_COULOMB_EPS
    return Friction(kind, values[0::2].copy(), values[1::2].copy(), eps)


@dataclass(frozen=True)
class SyntheticLog:
    """A written log and the truth behind it: path; t (N,) [s]; q, qd, qdd (N, n) [rad, rad/s,
    rad/s^2] before noise; tau (N, n) [N m] actuator torques before noise; force (N, 3) [N];
    pressure (N, 3, 2) [Pa gauge] cap then rod, before noise."""

    path: Path
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    force: np.ndarray
    pressure: np.ndarray


def synthetic_log(
    path,
    machine,
    trajectory,
    *,
    friction: Friction | None = None,
    angle_noise: float = 0.0,
    pressure_noise: float = 0.0,
    torque_noise: float = 0.0,
    back_pressure: float = DEFAULT_BACK_PRESSURE,
    seed: int = 0,
) -> SyntheticLog:
    """Write a simulated log of `machine` following `trajectory` (CSV or Parquet by suffix).

    Parameters
    ----------
    path : str or Path
        ``.csv`` or ``.parquet``; its folder is created.
    machine : Machine
        The "true" machine (with hydraulics and mass properties), e.g. :func:`perturbed_machine`.
    trajectory : object with t (N,), q, qd, qdd (N, n), or a tuple (t, q, qd, qdd)
        The motion [s, rad, rad/s, rad/s^2], e.g. :func:`backhoe.sample_cycle`'s.
    friction : Friction or None
        Added to the inverse dynamics; None for none.
    angle_noise : float
        Standard deviation of the Gaussian noise on each angle [rad] (an encoder: ~1e-4).
    pressure_noise : float
        Standard deviation of the noise on each chamber pressure [Pa] (a transducer: ~1e5).
    torque_noise : float
        Standard deviation of the noise on the logged swing torque [N m].
    back_pressure : float
        Return-chamber pressure [Pa gauge] (:data:`DEFAULT_BACK_PRESSURE`).
    seed : int
        Seed of numpy's default generator for the noise.

    Returns
    -------
    SyntheticLog
        The path and the noise-free truth.
    """
    machine.require_hydraulics()
    t, q, qd, qdd = _motion(trajectory, machine)
    for name, value in (("angle_noise", angle_noise), ("pressure_noise", pressure_noise),
                        ("torque_noise", torque_noise)):  # fmt: skip
        if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
            raise InputError(f"`{name}` must be a standard deviation >= 0; got {short_repr(value)}")
    tau = inverse_dynamics(machine, q, qd, qdd)
    if friction is not None:
        tau = tau + friction.torque(machine, q, qd)
    force = cylinder_forces(machine, q, tau)
    p_cap, p_rod = chamber_pressures(machine, force, back_pressure=back_pressure)
    rng = np.random.default_rng(seed)
    q_m = q + rng.normal(0.0, angle_noise, q.shape) if angle_noise else q
    p_m = np.stack([p_cap, p_rod], axis=-1)
    if pressure_noise:
        p_m = p_m + rng.normal(0.0, pressure_noise, p_m.shape)
    swing = None
    if machine.has_swing:
        swing = tau[:, 0] + (rng.normal(0.0, torque_noise, t.shape) if torque_noise else 0.0)
    write_columns(path, _columns(machine, t, q_m, p_m, swing))
    return SyntheticLog(Path(path), t, q, qd, qdd, tau, force, np.stack([p_cap, p_rod], axis=-1))


def _motion(trajectory, machine):
    if isinstance(trajectory, tuple | list):
        if len(trajectory) != 4:
            raise InputError(
                f"`trajectory` tuple has {len(trajectory)} items; expected (t, q, qd, qdd)"
            )
        t, q, qd, qdd = trajectory
    else:
        try:
            t, q, qd, qdd = trajectory.t, trajectory.q, trajectory.qd, trajectory.qdd
        except AttributeError:
            raise InputError(
                f"`trajectory` must have t, q, qd, qdd; got {type(trajectory).__name__}"
            ) from None
    t = np.asarray(t, dtype=float)
    arrays = [np.asarray(x, dtype=float) for x in (q, qd, qdd)]
    for name, x in zip(("q", "qd", "qdd"), arrays, strict=True):
        if x.shape != (t.size, machine.n):
            raise InputError(
                f"`trajectory.{name}` has shape {x.shape}; expected ({t.size}, {machine.n})"
            )
    return (t, *arrays)


def _columns(machine, t, q, pressure, swing_torque) -> dict[str, np.ndarray]:
    """The log's columns from the sensors: t, q (N, n), pressure (N, 3, 2), swing torque."""
    force = cylinder_force_from_pressures(machine, pressure[..., 0], pressure[..., 1])
    tau = joint_torques(machine, q, force, swing_torque=swing_torque)
    s = cylinder_lengths(machine, q)
    cols = {"t_s": t}
    cols |= {f"q_{j}_rad": q[:, i] for i, j in enumerate(machine.joint_names)}
    cols |= {f"s_{c}_m": s[:, i] for i, c in enumerate(CYLINDER_NAMES)}
    for i, c in enumerate(CYLINDER_NAMES):
        cols[f"p_{c}_cap_pa"], cols[f"p_{c}_rod_pa"] = pressure[:, i, 0], pressure[:, i, 1]
    cols |= {f"f_{c}_n": force[:, i] for i, c in enumerate(CYLINDER_NAMES)}
    cols |= {f"tau_{j}_nm": tau[:, i] for i, j in enumerate(machine.joint_names)}
    return cols


def write_columns(path, columns: dict[str, np.ndarray]) -> Path:
    """Write equal-length float columns as CSV (``repr`` of each float: it reads back exactly)
    or Parquet (float64; needs pyarrow, the extra 'parquet'), by the path's suffix."""
    return write_table(
        path, {c: np.asarray(v, dtype=float).tolist() for c, v in columns.items()}, field="path"
    )


def log_from_simulation(
    result, path, *, machine=None, back_pressure: float = DEFAULT_BACK_PRESSURE
) -> Path:
    """Write a simulated run's log in the default map's columns (closed-loop logs).

    Parameters
    ----------
    result : SimulationResult (duck-typed: t, q, tau, cylinder_force, pressure)
        One rollout of :func:`backhoe.simulate`. A hydraulic run's chamber pressures are written
        as they are (so the torques read back carry the cylinder friction, as a real machine's
        pressure transducers do: the run's own ``tau`` is after that friction); a torque-driven
        run's cylinder forces are split into chamber pressures with the return chamber at
        `back_pressure` (and read back as the run's ``tau``).
    path : str or Path
        ``.csv`` or ``.parquet``.
    machine : Machine
        The simulated machine (its areas and cylinder geometry).
    back_pressure : float
        Return-chamber pressure [Pa gauge] for a torque-driven run.

    Returns
    -------
    Path
        The file written.
    """
    if machine is None:
        raise InputError("`machine` is required: the log's lengths, forces and torques need it")
    machine.require_hydraulics()
    t, q, tau = (np.asarray(getattr(result, k), dtype=float) for k in ("t", "q", "tau"))
    if q.ndim != 2:
        raise InputError(f"`result.q` has shape {q.shape}; expected one rollout (N, n)")
    pressure = getattr(result, "pressure", None)
    if pressure is None:
        force = getattr(result, "cylinder_force", None)
        if force is None:
            raise InputError("`result` has neither chamber pressures nor cylinder forces")
        p_cap, p_rod = chamber_pressures(machine, np.asarray(force), back_pressure=back_pressure)
        pressure = np.stack([p_cap, p_rod], axis=-1)
    swing = tau[:, 0] if machine.has_swing else None
    return write_columns(path, _columns(machine, t, q, np.asarray(pressure, dtype=float), swing))


def perturbed_machine(
    machine,
    *,
    mass: float = 0.3,
    com: float = 0.05,
    inertia: float = 0.3,
    friction: float = 0.3,
    seed: int = 0,
):
    """A copy of `machine` with its mass properties and friction perturbed at random.

    Per link: mass times (1 + u), u uniform in [-mass, mass]; the centre of mass shifted by a
    vector uniform in a disc of radius `com` [m] in the link frame's x-y plane; the inertia
    about the centre of mass times (1 + u), u in [-inertia, inertia] (a positive factor keeps
    it positive definite and within the triangle inequality); per joint the file's viscous and
    Coulomb friction times (1 + u), u in [-friction, friction] (zero stays zero), and so the
    circuit chambers' (cylinder) viscous and Coulomb friction when the machine has a circuit.

    Parameters
    ----------
    machine : Machine
        A machine with mass properties.
    mass, inertia, friction : float
        Relative half-ranges, in [0, 1).
    com : float
        Largest COM shift [m], >= 0.
    seed : int
        Seed of numpy's default generator.

    Returns
    -------
    Machine
        Physically valid (:meth:`Machine.replace` checks the inertias).
    """
    machine.require_mass_properties("perturbed_machine")
    for name, value in (("mass", mass), ("inertia", inertia), ("friction", friction)):
        if not (isinstance(value, int | float) and 0 <= value < 1):
            raise InputError(
                f"`{name}` must be a relative half-range in [0, 1); got {short_repr(value)}"
            )
    if not (isinstance(com, int | float) and math.isfinite(com) and com >= 0):
        raise InputError(f"`com` must be a shift >= 0 m; got {short_repr(com)}")
    rng = np.random.default_rng(seed)
    n = machine.n

    def factor(half):
        return 1 + rng.uniform(-half, half, n)

    angle, radius = rng.uniform(0, 2 * np.pi, n), com * np.sqrt(rng.uniform(0, 1, n))
    shift = np.column_stack([radius * np.cos(angle), radius * np.sin(angle), np.zeros(n)])
    out = machine.replace(
        name=f"{machine.name} (perturbed, seed {seed})",
        mass=machine.mass * factor(mass),
        com=machine.com + shift,
        inertia=machine.inertia * factor(inertia)[:, None, None],
        friction_viscous=machine.friction_viscous * factor(friction),
        friction_coulomb=machine.friction_coulomb * factor(friction),
    )
    if machine.circuit is None:
        return out
    pi = standard_parameters(out, friction="cylinder")
    pi[10 * n :] *= 1 + rng.uniform(-friction, friction, 6)
    return machine_with_parameters(out, pi, friction="cylinder")
