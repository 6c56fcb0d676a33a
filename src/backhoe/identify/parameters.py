"""The standard parameters pi of a machine: names, values, and the way back to a Machine.

Per link, in its DH frame {i} (Atkeson, An and Hollerbach 1986), :data:`LINK_PARAMETERS`:
mass m [kg]; first moment m c (mx, my, mz) [kg m]; the inertia TENSOR's entries about the
frame's origin, I_o = I_com + m (|c|^2 E - c c^T) (Ixx, Ixy = I_o[0, 1], i.e. minus the product
of inertia, Ixz, Iyy, Iyz, Izz) [kg m^2]. Then, with ``friction``, :data:`FRICTION_PARAMETERS`
(viscous fv, Coulomb fc with the smooth sign tanh(v / eps)) per joint or per cylinder:

* ``friction="joint"``: tau_f = fv qd + fc tanh(qd / COULOMB_EPS), fv [N m s/rad], fc [N m],
  the machine file's ``friction_viscous`` / ``friction_coulomb`` (the plant's model,
  :mod:`backhoe.sim.plant`, same eps: :data:`backhoe.model.friction.COULOMB_EPS`);
* ``friction="cylinder"``: on each cylinder's rod speed sd [m/s], f = fv sd + fc tanh(sd /
  CYLINDER_COULOMB_EPS), tau_f = (ds/dq)^T f, fv [N s/m], fc [N]: the circuit's chamber
  ``friction.viscous_n_s_m`` and ``friction.coulomb_n`` (all ``count`` cylinders of the function
  together). The circuit's Stribeck excess (breakaway_n - coulomb_n, decaying over
  stribeck_velocity_m_s) is not linear in its parameters and is not part of pi: a machine with
  breakaway > coulomb has friction the regressor does not model at low rod speeds.

Names are ``"<link>.<parameter>"`` (``"boom.Izz"``), ``"<joint>.fv"`` for joint friction and
``"<cylinder>_cylinder.fc"`` for cylinder friction.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from backhoe.batching import check_machine
from backhoe.dynamics.regressor import PARAMETER_KEYS, inertial_parameters
from backhoe.errors import InputError, MachineFileError, short_repr
from backhoe.model.hydraulics import CYLINDER_NAMES

__all__ = [
    "LINK_PARAMETERS", "FRICTION_PARAMETERS", "FRICTION_MODELS", "parameter_names",
    "standard_parameters", "machine_with_parameters", "check_friction",
]  # fmt: skip

LINK_PARAMETERS = PARAMETER_KEYS
FRICTION_PARAMETERS = ("fv", "fc")
#: the values of ``friction=``
FRICTION_MODELS = (None, "joint", "cylinder")


def check_friction(machine, friction) -> None:
    """InputError unless `friction` is one of FRICTION_MODELS (and the machine has cylinders
    for "cylinder")."""
    if not (friction is None or (isinstance(friction, str) and friction in FRICTION_MODELS)):
        raise InputError(
            f"`friction` must be None, 'joint' or 'cylinder'; got {short_repr(friction)}"
        )
    if friction == "cylinder":
        machine.require_hydraulics()


def _friction_owners(machine, friction) -> tuple[str, ...]:
    if friction == "joint":
        return tuple(machine.joint_names)
    if friction == "cylinder":
        return tuple(f"{c}_cylinder" for c in CYLINDER_NAMES)
    return ()


def parameter_names(machine, *, friction=None) -> tuple[str, ...]:
    """Names of pi's entries, shape (p,): 10 per link, then 2 per joint or cylinder."""
    check_machine(machine)
    check_friction(machine, friction)
    names = [f"{link}.{k}" for link in machine.link_names for k in LINK_PARAMETERS]
    names += [f"{o}.{k}" for o in _friction_owners(machine, friction) for k in FRICTION_PARAMETERS]
    return tuple(names)


def _friction_values(machine, friction) -> list[float]:
    if friction == "joint":
        fv, fc = np.asarray(machine.friction_viscous), np.asarray(machine.friction_coulomb)
        if fv.shape != (machine.n,) or fc.shape != (machine.n,):
            raise MachineFileError(
                f"machine '{machine.name}' has no per-joint friction_viscous/friction_coulomb"
            )
        return [float(x) for pair in zip(fv, fc, strict=True) for x in pair]
    if friction == "cylinder":
        if machine.circuit is None:
            raise MachineFileError(
                f"machine '{machine.name}' has no [circuit] section, whose chambers' friction "
                "gives the cylinder friction parameters"
            )
        return [float(x) for ch in machine.circuit.chambers for x in (ch.viscous, ch.coulomb)]
    return []


def standard_parameters(machine, *, friction=None) -> np.ndarray:
    """The machine file's values of pi, shape (p,), in the order of :func:`parameter_names`
    (units: module docstring)."""
    check_machine(machine)
    check_friction(machine, friction)
    machine.require_mass_properties("the standard parameters")
    return np.concatenate([inertial_parameters(machine), _friction_values(machine, friction)])


def _link_from(name: str, p: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass, com (3,), inertia about the COM (3, 3)) of one link's ten parameters; InputError
    naming the link when they are not those of a rigid body."""
    m = float(p[0])
    if not m > 0.0:
        raise InputError(f"parameters of link '{name}': mass {m!r} kg; expected > 0")
    c = p[1:4] / m
    Io = np.array([[p[4], p[5], p[6]], [p[5], p[7], p[8]], [p[6], p[8], p[9]]])
    Ic = Io - m * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
    ev = np.linalg.eigvalsh(Ic)
    tol = 1e-12 * max(1.0, float(np.max(np.abs(ev))))
    if ev[0] <= tol or ev[0] + ev[1] < ev[2] - tol:
        raise InputError(
            f"parameters of link '{name}': principal moments about the centre of mass "
            f"{np.round(ev, 9).tolist()} kg m^2; expected positive and I1 + I2 >= I3"
        )
    return m, c, Ic


def _with_friction(machine, values: np.ndarray, friction, names) -> dict:
    """Machine.replace keywords for the friction part of pi, shape (2 k,)."""
    if friction is None:
        return {}
    bad = np.flatnonzero(values < 0.0)
    if bad.size:
        k = int(bad[0])
        raise InputError(f"parameter {names[k]} = {values[k]!r}; expected >= 0 (friction)")
    fv, fc = values[0::2], values[1::2]
    if friction == "joint":
        return {"friction_viscous": fv.copy(), "friction_coulomb": fc.copy()}
    if machine.circuit is None:
        _friction_values(machine, friction)  # raises, naming the missing [circuit]
    chambers = tuple(
        # the Stribeck excess breakaway - coulomb, which pi does not hold, is kept
        dataclasses.replace(
            ch, viscous=float(v), coulomb=float(c), breakaway=float(c) + ch.breakaway - ch.coulomb
        )
        for ch, v, c in zip(machine.circuit.chambers, fv, fc, strict=True)
    )
    return {"circuit": dataclasses.replace(machine.circuit, chambers=chambers)}


def machine_with_parameters(machine, pi, *, friction=None):
    """A copy of `machine` with the link masses, COMs, inertias (and friction) of `pi` (p,).

    InputError naming the link when its parameters are not physical (mass <= 0, an inertia
    about the COM that is not positive definite or breaks the triangle inequality) and naming
    the parameter for negative friction."""
    names = parameter_names(machine, friction=friction)
    arr = np.asarray(pi, dtype=float) if not isinstance(pi, str) else None
    if arr is None or arr.shape != (len(names),) or not np.all(np.isfinite(arr)):
        raise InputError(
            f"`pi` must be {len(names)} finite numbers (parameter_names); got {short_repr(pi)}"
        )
    n = machine.n
    mass, com, inertia = [], [], []
    for i, link in enumerate(machine.link_names):
        m, c, Ic = _link_from(link, arr[10 * i : 10 * i + 10])
        mass.append(m)
        com.append(c)
        inertia.append(Ic)
    extra = _with_friction(machine, arr[10 * n :], friction, names[10 * n :])
    return machine.replace(
        mass=np.array(mass), com=np.array(com), inertia=np.array(inertia), **extra
    )
