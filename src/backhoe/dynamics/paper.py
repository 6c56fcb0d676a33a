"""The seed paper's closed forms of section VIII-F, typed in as printed.

Only for the paper's machine: 3-DOF planar boom-arm-bucket (alpha = d = 0), gravity along -y.
Symbols follow the paper: joints 2, 3, 4; c34 = cos(theta_3 + theta_4), s234 = ..., etc.
These functions exist so that the paper's algebra itself is tested against the derivations in
:mod:`backhoe.dynamics.lagrange` and :mod:`backhoe.dynamics.newton_euler`.

Reading needed (docs/paper.md): the printed M uses Izz about the origin of frame {i}
(it lacks the m(x^2 + y^2) terms); the printed G is eq. (13) evaluated with the number g.
"""

from __future__ import annotations

import numpy as np

from backhoe.errors import InputError

__all__ = [
    "PaperParameters",
    "paper_parameters",
    "printed_M",
    "printed_H",
    "printed_G",
    "printed_load",
]


class PaperParameters(dict):
    """The printed symbols: Izz2..4 (about the frame origins), m2..4, x2..4, y2..4, a2..4 [SI]."""


def paper_parameters(machine) -> PaperParameters:
    """The printed symbols of a 3-DOF planar machine, with Izz taken about the frame origins."""
    if machine.n != 3 or np.any(np.abs(np.sin(machine.alpha)) > 1e-12) or np.any(machine.d != 0):
        raise InputError(
            "method 'paper' is the seed paper's 3-DOF closed form: it needs 3 planar links with "
            f"alpha = 0 and d = 0; got machine '{machine.name}' with {machine.n} links"
        )
    if np.any(machine.theta_offset != 0):
        raise InputError(
            "method 'paper' needs theta_offset = 0 on every link (the paper's DH angles)"
        )
    if machine.gravity[0] != 0 or machine.gravity[2] != 0:
        raise InputError(
            f"method 'paper' needs gravity along y of the base frame; got {machine.gravity.tolist()}"
        )
    izz_origin = machine.inertia_about_origin()[:, 2, 2]
    p = PaperParameters()
    for k, j in enumerate((2, 3, 4)):
        p[f"I{j}"] = float(izz_origin[k])
        p[f"m{j}"] = float(machine.mass[k])
        p[f"x{j}"] = float(machine.com[k, 0])
        p[f"y{j}"] = float(machine.com[k, 1])
        p[f"a{j}"] = float(machine.a[k])
    return p


def _trig(theta):
    t2, t3, t4 = theta[:, 0], theta[:, 1], theta[:, 2]
    return {
        "c2": np.cos(t2), "s2": np.sin(t2),
        "c3": np.cos(t3), "s3": np.sin(t3),
        "c4": np.cos(t4), "s4": np.sin(t4),
        "c34": np.cos(t3 + t4), "s34": np.sin(t3 + t4),
        "c23": np.cos(t2 + t3), "s23": np.sin(t2 + t3),
        "c234": np.cos(t2 + t3 + t4), "s234": np.sin(t2 + t3 + t4),
    }  # fmt: skip


def printed_M(p: PaperParameters, theta) -> np.ndarray:
    """Section VIII-F inertia matrix, shape (N, 3, 3) [kg m^2], from theta (N, 3) [rad]."""
    t = _trig(theta)
    I2, I3, I4, m2, m3, m4 = p["I2"], p["I3"], p["I4"], p["m2"], p["m3"], p["m4"]
    x2, x3, x4, y3, y4 = p["x2"], p["x3"], p["x4"], p["y3"], p["y4"]
    a2, a3, a4 = p["a2"], p["a3"], p["a4"]
    c3, s3, c4, s4, c34, s34 = t["c3"], t["s3"], t["c4"], t["s4"], t["c34"], t["s34"]
    M22 = (
        I2
        + I3
        + I4
        + m2 * ((2 * x2 * a2) + a2**2)
        + m3 * (x3 * (2 * a3 + 2 * a2 * c3) - y3 * (2 * a2 * s3) + a2**2 + a3**2 + 2 * a2 * a3 * c3)
        + m4
        * (
            x4 * (2 * a4 + 2 * a2 * c34 + 2 * a3 * c4)
            - y4 * (2 * a2 * s34 + 2 * a3 * s4)
            + a2**2
            + a3**2
            + a4**2
            + 2 * a2 * a3 * c3
            + 2 * a3 * a4 * c4
            + 2 * a2 * a4 * c34
        )
    )
    M23 = (
        I3
        + I4
        + m3 * (x3 * (2 * a3 + a2 * c3) - y3 * (a2 * s3) + a3**2 + a2 * a3 * c3)
        + m4
        * (
            x4 * (2 * a4 + a2 * c34 + 2 * a3 * c4)
            - y4 * (a2 * s34 + 2 * a3 * s4)
            + a3**2
            + a4**2
            + a2 * a3 * c3
            + 2 * a3 * a4 * c4
            + a2 * a4 * c34
        )
    )
    M24 = I4 + m4 * (
        x4 * (2 * a4 + a2 * c34 + a3 * c4)
        - y4 * (a2 * s34 + a3 * s4)
        + a4**2
        + a3 * a4 * c4
        + a2 * a4 * c34
    )
    M33 = (
        I3
        + I4
        + m3 * (x3 * (2 * a3) + a3**2)
        + m4 * (x4 * (2 * a4 + 2 * a3 * c4) - y4 * (2 * a3 * s4) + a3**2 + a4**2 + 2 * a3 * a4 * c4)
    )
    M34 = I4 + m4 * (x4 * (2 * a4 + a3 * c4) - y4 * (a3 * s4) + a4**2 + a3 * a4 * c4)
    M44 = I4 + m4 * (x4 * (2 * a4) + a4**2) + 0 * c3
    return np.stack(
        [np.stack([M22, M23, M24], -1), np.stack([M23, M33, M34], -1), np.stack([M24, M34, M44], -1)],
        -2,
    )  # fmt: skip


def printed_H(p: PaperParameters, theta, thetad) -> np.ndarray:
    """Section VIII-F velocity-induced torque matrix H, shape (N, 3, 3) [N m s], so that
    H @ thetad is the Coriolis and centripetal torque."""
    t = _trig(theta)
    m3, m4, x3, x4, y3, y4 = p["m3"], p["m4"], p["x3"], p["x4"], p["y3"], p["y4"]
    a2, a3, a4 = p["a2"], p["a3"], p["a4"]
    c3, s3, c4, s4, c34, s34 = t["c3"], t["s3"], t["c4"], t["s4"], t["c34"], t["s34"]
    d2, d3, d4 = thetad[:, 0], thetad[:, 1], thetad[:, 2]
    # the three brackets that recur in the printed elements
    A = (
        m3 * x3 * (a2 * s3)
        + m3 * y3 * (a2 * c3)
        + m3 * (a2 * a3 * s3)
        + m4 * x4 * (a2 * s34)
        + m4 * y4 * (a2 * c34)
        + m4 * (a2 * a3 * s3 + a2 * a4 * s34)
    )
    B = (
        m4 * x4 * (a2 * s34 + a3 * s4)
        + m4 * y4 * (a2 * c34 + a3 * c4)
        + m4 * (a3 * a4 * s4 + a2 * a4 * s34)
    )
    C = m4 * x4 * (a3 * s4) + m4 * y4 * (a3 * c4) + m4 * (a3 * a4 * s4)
    z = 0 * d2
    H22 = z * d2 - A * d3 - B * d4
    H23 = -A * d2 - A * d3 - B * d4
    H24 = -B * d2 - B * d3 - B * d4
    H32 = A * d2 + z * d3 - C * d4
    H33 = z * d2 + z * d3 - C * d4
    H34 = -C * d2 - C * d3 - C * d4
    H42 = B * d2 + C * d3 + z * d4
    H43 = C * d2 + C * d3 + z * d4
    H44 = z * d2 + z * d3 + z * d4
    return np.stack(
        [np.stack([H22, H23, H24], -1), np.stack([H32, H33, H34], -1), np.stack([H42, H43, H44], -1)],
        -2,
    )  # fmt: skip


def printed_G(p: PaperParameters, theta, g: float) -> np.ndarray:
    """Section VIII-F gravity torque vector, shape (N, 3) [N m], for the number `g` [m/s^2].

    With g = +9.81 (the paper's numbers) this is eq. (13) as printed; with g = -9.81 (the
    signed y component of the paper's gravity vector) it is the physical gravity torque.
    """
    t = _trig(theta)
    m2, m3, m4, x2, x3, x4 = p["m2"], p["m3"], p["m4"], p["x2"], p["x3"], p["x4"]
    y2, y3, y4, a2, a3, a4 = p["y2"], p["y3"], p["y4"], p["a2"], p["a3"], p["a4"]
    c2, s2, c23, s23, c234, s234 = t["c2"], t["s2"], t["c23"], t["s23"], t["c234"], t["s234"]
    G2 = -(
        m2 * g * (c2 * x2 - s2 * y2 + a2 * c2)
        + m3 * g * (c23 * x3 - s23 * y3 + a2 * c2 + a3 * c23)
        + m4 * g * (c234 * x4 - s234 * y4 + a2 * c2 + a3 * c23 + a4 * c234)
    )
    G3 = -(
        m3 * g * (c23 * x3 - s23 * y3 + a3 * c23)
        + m4 * g * (c234 * x4 - s234 * y4 + a3 * c23 + a4 * c234)
    )
    G4 = -(m4 * g * (c234 * x4 - s234 * y4 + a4 * c234))
    return np.stack([G2, G3, G4], -1)  # fmt: skip


def printed_load(p: PaperParameters, theta, ft, fn, rho) -> np.ndarray:
    """Eq. (14) load vector, shape (N, 3) [N m]: F_t, F_n [N], rho [rad] the digging angle.

    lambda = theta_234 - 3 pi - rho, as Table I defines it.
    """
    t2, t23 = theta[:, 0], theta[:, 0] + theta[:, 1]
    lam = theta.sum(axis=1) - 3 * np.pi - rho
    a2, a3, a4 = p["a2"], p["a3"], p["a4"]
    F2 = a2 * (ft * np.sin(t2 - rho) - fn * np.cos(t2 - rho))
    F3 = a3 * (ft * np.sin(t23 - rho) - fn * np.cos(t23 - rho))
    F4 = a4 * (-ft * np.sin(lam) + fn * np.cos(lam))
    return np.stack([F2, F3, F4], -1)
