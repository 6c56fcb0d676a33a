"""The soil's force on the bucket tip at one pose, on scalars, for the compiled kernel.

The same geometry and models as :func:`backhoe.soil.interaction.soil_state` and
:func:`backhoe.soil.models.soil_force` (docs/soil.md), written for one state at a time so that
numba compiles them into the closed loop. The planar chain (boom, arm, bucket; DH d = 0 and
alpha = 0) is summed directly in the digging plane instead of through 4x4 transforms. McKyes'
failure angle is found as in soil_force (721-point grid, then parabolas) on entering the cut, and
afterwards from the previous evaluation's angle: by Newton's method on the objective's analytic
slopes in the torque kernel (2-3 steps of one sine and cosine), by parabolas bracketed around
it in the hydraulic kernel (9 evaluations); both find the same minimum as the grid.

`P` packs the soil and bucket numbers (see :func:`soil_parameters`). The scalar functions are
numba's ``register_jitable``: plain Python here, compiled into the kernel that calls them.
"""

from __future__ import annotations

import math

import numpy as np

from backhoe.model.constants import STANDARD_GRAVITY
from backhoe.soil.interaction import MOBILISATION_DISTANCE, interior_side
from backhoe.soil.models import RAKE_MAX, RAKE_MIN, BucketGeometry

try:  # optional speed-up: compiled where a jitted caller uses them
    from numba.extending import register_jitable as jitable
except ImportError:  # pragma: no cover - exercised only without numba

    def jitable(f):
        return f


# model codes
MCKYES, BALOVNEV, ZELENIN, CONSTANT = 0, 1, 2, 3
MODEL_CODES = {"mckyes": MCKYES, "balovnev": BALOVNEV, "zelenin": ZELENIN, "constant": CONSTANT}

# P[...]: indices of the packed parameters
(_MODEL, _GAMMA, _C, _CA, _PHI, _DELTA, _BLOW, _WIDTH, _PLATE, _RLIP, _MOBD, _EDGE_T, _EDGE_A,
 _SIDE_T, _SIDE_L, _ZK, _CF, _CSPLIT, _INSIDE,
 # Balovnev's numbers that depend on the soil and bucket only, computed once per rollout
 _B_SP, _B_BIG, _B_XSTAR, _B_XFAN, _B_FAN0, _B_A2, _B_A3, _B_KA, _B_K0, _B_CCOT, _B_TD, _B_TE,
 # cos and sin of the plate angle (soil_on_tip_abs)
 _PLATE_C, _PLATE_S,
 # cos and sin of the friction angles phi and delta (McKyes in the torque kernel)
 _PHI_C, _PHI_S, _DELTA_C, _DELTA_S,
 _SIZE) = range(38)  # fmt: skip


def soil_parameters(
    model: str, soil, j: int, bucket, r_lip: float, distance: float = MOBILISATION_DISTANCE
) -> np.ndarray:
    """(_SIZE,) floats for rollout j's soil: a Soil or ConstantResistance, or element j of a
    batch of them; `distance` [m] is the soil's mobilisation distance (soil.interaction)."""

    def pick(x):
        return float(np.ravel(x)[j] if np.ndim(x) else x)

    P = np.zeros(_SIZE)
    P[_MODEL] = MODEL_CODES[model]
    if model == "constant":
        P[_CF], P[_CSPLIT] = pick(soil.force), pick(soil.split_angle)
    else:
        P[_GAMMA], P[_C], P[_CA], P[_PHI], P[_DELTA] = (
            pick(soil.gamma), pick(soil.c), pick(soil.c_a), pick(soil.phi), pick(soil.delta)
        )  # fmt: skip
        P[_BLOW] = pick(soil.blow_count) if soil.blow_count is not None else np.nan
        P[_PHI_C], P[_PHI_S] = math.cos(P[_PHI]), math.sin(P[_PHI])
        P[_DELTA_C], P[_DELTA_S] = math.cos(P[_DELTA]), math.sin(P[_DELTA])
    g = BucketGeometry.of(bucket)
    P[_WIDTH], P[_PLATE], P[_RLIP], P[_MOBD] = bucket.width, bucket.plate_angle, r_lip, distance
    P[_EDGE_T], P[_EDGE_A] = g.edge_thickness, g.edge_angle
    P[_SIDE_T], P[_SIDE_L] = g.side_plate_thickness, g.side_plate_length
    P[_ZK] = g.zelenin_coefficient if g.zelenin_coefficient is not None else np.nan
    P[_INSIDE] = interior_side(bucket)
    P[_PLATE_C], P[_PLATE_S] = math.cos(P[_PLATE]), math.sin(P[_PLATE])
    if model == "balovnev":
        _balovnev_parameters(P)
    return P


def _balovnev_parameters(P) -> None:
    """P's Balovnev slots; NaN where the soil makes them undefined, as the compiled
    functions' numpy error model gives (a run with them reports a non-finite state)."""
    ph, de = float(P[_PHI]), float(P[_DELTA])
    try:
        P[_B_SP : _B_FAN0 + 1] = balovnev_constants(ph, de)
        P[_B_A2] = balovnev_coefficient(float(P[_EDGE_A]), ph, de)
        P[_B_A3] = balovnev_coefficient(math.pi / 2, ph, de)
        P[_B_KA], P[_B_K0] = (1 - math.sin(ph)) / (1 + math.sin(ph)), 1 - math.sin(ph)
        P[_B_CCOT], P[_B_TD], P[_B_TE] = P[_C] / math.tan(ph), math.tan(de), math.tan(P[_EDGE_A])
    except (ValueError, ZeroDivisionError, OverflowError):
        P[_B_SP : _B_TE + 1] = np.nan


@jitable
def terrain_height_and_slope(x, px, py):
    """h(x) and dh/dx of the polyline (px, py), flat beyond its ends (as Terrain)."""
    m = px.shape[0]
    if m == 1:
        return py[0], 0.0
    if x <= px[0]:
        return py[0], 0.0
    if x >= px[m - 1]:
        return py[m - 1], 0.0
    j = 1
    while px[j] < x:  # the first vertex at or right of x
        j += 1
    slope = (py[j] - py[j - 1]) / (px[j] - px[j - 1])
    if x == px[j]:
        return py[j], slope
    return py[j - 1] + (x - px[j - 1]) * slope, slope


@jitable
def fee_objective(beta, alpha, phi, delta, gd, c, ca, q):
    """McKyes' F / (w d) [Pa] at failure angle beta; inf where the wedge is inadmissible."""
    ta, cad, sad = fee_terms(alpha, delta)
    return fee_objective_of(beta, ta, cad, sad, phi, gd, c, ca, q)


@jitable
def fee_terms(alpha, delta):
    """What fee_objective_of needs of the rake, the same at every beta: (cot alpha,
    cos(alpha + delta), sin(alpha + delta))."""
    return math.cos(alpha) / math.sin(alpha), math.cos(alpha + delta), math.sin(alpha + delta)


@jitable
def fee_objective_of(beta, cot_a, cad, sad, phi, gd, c, ca, q):
    """fee_objective from fee_terms: the same operations on the same numbers, so the same
    result to the bit (an angle sum for beta + phi would move a stalled cut's trajectory)."""
    cot_b = math.cos(beta) / math.sin(beta)
    cot_bp = math.cos(beta + phi) / math.sin(beta + phi)
    D = cad + sad * cot_bp
    if not D > 1e-12 or beta + phi >= math.pi:
        return math.inf
    f = gd * ((cot_a + cot_b) / (2.0 * D)) + c * ((1.0 + cot_b * cot_bp) / D)
    f = f + ca * ((1.0 - cot_a * cot_bp) / D)
    f = f + q * ((cot_a + cot_b) / D)
    return f if math.isfinite(f) else math.inf


@jitable
def parabola_vertex(x, h, f_lo, f_mid, f_hi):
    curv = f_lo - 2.0 * f_mid + f_hi
    if not (math.isfinite(curv) and curv > 0):
        return x
    shift = 0.5 * h * (f_lo - f_hi) / curv
    return x + min(max(shift, -h), h)


GRID = 721
GRID_H = (math.pi / 2) / (GRID + 1)


# [rad]: a Newton step below this ends the warm search; the angle it leaves is then off by
# about |f'''/(2 f'')| step^2, ~1e-13 rad
NEWTON_TOL = 1e-7
NEWTON_STEPS = 6


@jitable
def fee_slopes(beta, cot_a, cad, sad, cph, sph, gd, c, ca, q):
    """(f, df/dbeta, d2f/dbeta2) of fee_objective_of at beta, from the cotangents' derivatives
    (cot' = -(1 + cot^2), cot'' = 2 cot (1 + cot^2)); f is NaN where the wedge is inadmissible.
    cph, sph: cos and sin of phi (beta + phi by the angle sum)."""
    return fee_slopes_cs(math.cos(beta), math.sin(beta), cot_a, cad, sad, cph, sph, gd, c, ca, q)


@jitable
def fee_slopes_cs(cb_, sb_, cot_a, cad, sad, cph, sph, gd, c, ca, q):
    """fee_slopes from (cb_, sb_), a positive multiple of (cos beta, sin beta): it enters
    through cotangents and signs only, so its length does not."""
    cbp = (cb_ * cph - sb_ * sph) / (sb_ * cph + cb_ * sph)
    cb = cb_ / sb_
    D = cad + sad * cbp
    if not D > 1e-12 or not sb_ * cph + cb_ * sph > 0.0:
        return math.nan, math.nan, math.nan
    e1, e2 = -(1.0 + cb * cb), -(1.0 + cbp * cbp)  # cot' of beta and of beta + phi
    f1, f2 = -2.0 * cb * e1, -2.0 * cbp * e2  # their cot''
    A = 0.5 * gd + q
    N = A * (cot_a + cb) + c * (1.0 + cb * cbp) + ca * (1.0 - cot_a * cbp)
    N1 = A * e1 + c * (e1 * cbp + cb * e2) - ca * cot_a * e2
    N2 = A * f1 + c * (f1 * cbp + 2.0 * e1 * e2 + cb * f2) - ca * cot_a * f2
    D1, D2 = sad * e2, sad * f2
    r = 1.0 / D
    f = N * r
    d1 = (N1 - f * D1) * r
    return f, d1, (N2 - 2.0 * d1 * D1 - f * D2) * r


@jitable
def fee_newton(warm, h, cot_a, cad, sad, cph, sph, gd, c, ca, q):
    """(failure angle, FEE objective there) by Newton's method from the previous angle `warm`,
    (NaN, NaN) unless it converges (a step below NEWTON_TOL within NEWTON_STEPS, f'' > 0) to
    within h of warm, where the grid search takes over. cph, sph: cos and sin of phi. The
    objective is the one at the angle before the last step: that is off the minimum by
    f'' step^2 / 2 (a relative 1e-14 at most), and needs no further sine and cosine."""
    beta = warm
    for _ in range(NEWTON_STEPS):
        f, d1, d2 = fee_slopes(beta, cot_a, cad, sad, cph, sph, gd, c, ca, q)
        if not (math.isfinite(f) and d2 > 0.0):
            return math.nan, math.nan
        step = d1 / d2
        if abs(step) < NEWTON_TOL:
            return beta - step, f
        beta -= step
        if not (abs(beta - warm) <= h and 0.0 < beta < math.pi / 2):
            return math.nan, math.nan
    return math.nan, math.nan


@jitable
def rotated(c, s, d):
    """(c, s) turned by the angle d (|d| < 0.0077 rad): the angle sum with the Taylor series of
    cos d and sin d, truncation below 2e-17 of sin d."""
    d2 = d * d
    sd = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0))
    cd = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0))
    return c * cd - s * sd, s * cd + c * sd


@jitable
def fee_newton_cs(warm, cw, sw, h, cot_a, cad, sad, cph, sph, gd, c, ca, q):
    """fee_newton from the previous angle `warm` and (cw, sw), a multiple of its cosine and
    sine, without sines and cosines: each step turns (cw, sw) by the step (below 2 h = 0.0044
    rad while the angle stays within h of warm). Returns (angle, objective, cos, sin), the last
    two scaled back to unit length; NaNs where fee_newton fails."""
    beta, cb, sb = warm, cw, sw
    for _ in range(NEWTON_STEPS):
        f, d1, d2 = fee_slopes_cs(cb, sb, cot_a, cad, sad, cph, sph, gd, c, ca, q)
        if not (math.isfinite(f) and d2 > 0.0):
            break
        step = d1 / d2
        if abs(step) < NEWTON_TOL:
            cb, sb = cb + sb * step, sb - cb * step  # turned by -step, times 1 / cos(step)
            k = 1.5 - 0.5 * (cb * cb + sb * sb)  # back to unit length (to first order)
            return beta - step, f, cb * k, sb * k
        beta -= step
        if not (abs(beta - warm) <= h and 0.0 < beta < math.pi / 2):
            break
        cb, sb = rotated(cb, sb, -step)
    return math.nan, math.nan, math.nan, math.nan


@jitable
def fee_beta(alpha, phi, delta, gd, c, ca, q, warm, newton=True):
    """The failure angle minimising the FEE force; `warm` the previous one or NaN. From a
    previous angle, with `newton`, Newton's method (2-3 steps of one sine and cosine each);
    else, as before, parabolas bracketed around it (9 evaluations of the objective, 4 sines and
    cosines each). On entering the cut or where the warm search fails, the grid and parabolas
    of soil_force."""
    ta, cad, sad = fee_terms(alpha, delta)
    cph, sph = math.cos(phi), math.sin(phi)
    return fee_beta_of(ta, cad, sad, phi, cph, sph, gd, c, ca, q, warm, newton)


@jitable
def fee_beta_of(ta, cad, sad, phi, cph, sph, gd, c, ca, q, warm, newton):
    """fee_beta from fee_terms(alpha, delta) = (ta, cad, sad) and cph, sph = cos, sin phi."""
    h = GRID_H
    beta = math.nan
    if math.isfinite(warm) and newton:
        beta = fee_newton(warm, h, ta, cad, sad, cph, sph, gd, c, ca, q)[0]
        if math.isfinite(beta):
            return beta
    elif math.isfinite(warm):  # bracketed around the previous angle?
        f0 = fee_objective_of(warm, ta, cad, sad, phi, gd, c, ca, q)
        fl = fee_objective_of(warm - h, ta, cad, sad, phi, gd, c, ca, q)
        fh = fee_objective_of(warm + h, ta, cad, sad, phi, gd, c, ca, q)
        if (
            warm - h > 0
            and warm + h < math.pi / 2
            and f0 <= fl
            and f0 <= fh
            and math.isfinite(fl + fh)
        ):
            beta = parabola_vertex(warm, h, fl, f0, fh)
    if not math.isfinite(beta):
        beta = fee_grid(ta, cad, sad, phi, gd, c, ca, q)
    for step in (h * 1e-2, h * 1e-4):
        fl = fee_objective_of(beta - step, ta, cad, sad, phi, gd, c, ca, q)
        f0 = fee_objective_of(beta, ta, cad, sad, phi, gd, c, ca, q)
        fh = fee_objective_of(beta + step, ta, cad, sad, phi, gd, c, ca, q)
        beta = parabola_vertex(beta, step, fl, f0, fh)
    return beta


@jitable
def fee_grid(ta, cad, sad, phi, gd, c, ca, q):
    """The failure angle at the grid's smallest objective, moved to the vertex of the parabola
    through it and its neighbours (soil_force's first stage); NaN where none is admissible."""
    h = GRID_H
    best, kbest = math.inf, -1
    for k in range(GRID):
        f = fee_objective_of((k + 1) * h, ta, cad, sad, phi, gd, c, ca, q)
        if f < best:
            best, kbest = f, k
    if kbest < 0:
        return math.nan
    fl = math.inf
    fh = math.inf
    if kbest > 0:
        fl = fee_objective_of(kbest * h, ta, cad, sad, phi, gd, c, ca, q)
    if kbest < GRID - 1:
        fh = fee_objective_of((kbest + 2) * h, ta, cad, sad, phi, gd, c, ca, q)
    return parabola_vertex((kbest + 1) * h, h, fl, best, fh)


@jitable
def balovnev_constants(phi, delta):
    """What balovnev_coefficient needs of the soil alone: (sin phi, the wall-friction angle
    asin(sin delta / sin phi), the ends x* and x_fan of the Rankine and fan zones, the fan's
    coefficient at its start)."""
    sp = math.sin(phi)
    big = math.asin(math.sin(delta) / sp)
    x_star = 0.5 * (big - delta)
    x_fan = 0.5 * (math.pi - delta - big)
    fan_0 = (
        math.cos(delta) * (math.cos(delta) + math.sqrt(sp**2 - math.sin(delta) ** 2)) / (1.0 - sp)
    )
    return sp, big, x_star, x_fan, fan_0


@jitable
def balovnev_coefficient(x, phi, delta):
    """soil.models.balovnev_A on scalars."""
    sp, big, x_star, x_fan, fan_0 = balovnev_constants(phi, delta)
    return balovnev_from(x, phi, delta, sp, big, x_star, x_fan, fan_0)


@jitable
def balovnev_from(x, phi, delta, sp, big, x_star, x_fan, fan_0):
    """balovnev_coefficient from balovnev_constants."""
    rankine = (1.0 - sp * math.cos(2.0 * min(x, x_star))) / (1.0 - sp)
    if x <= x_star:
        return rankine
    if x < x_fan:
        return rankine + (x - x_star) / (x_fan - x_star) * (fan_0 - rankine)
    return fan_0 * math.exp((2.0 * x - math.pi + delta + big) * math.tan(phi))


@jitable
def passive(coefficient, pressure, ccot):
    """A passive normal stress with Caquot's c cot(phi) shift taken back (soil.models)."""
    return coefficient * (pressure + ccot) - ccot


@jitable
def cutting_force(P, d, alpha, q, warm, newton=True):
    """(horizontal, vertical, failure angle) [N, N, rad]: the limit force on a cut of depth
    d > 0 at rake alpha >= 0 (soil.models)."""
    model = int(P[_MODEL])
    w = P[_WIDTH]
    scale = max(min(alpha / RAKE_MIN, (math.pi - alpha) / (math.pi - RAKE_MAX), 1.0), 0.0)
    if model == CONSTANT:  # the rake does not enter
        return P[_CF] * math.cos(P[_CSPLIT]), P[_CF] * math.sin(P[_CSPLIT]), math.nan
    alpha = min(max(alpha, RAKE_MIN), RAKE_MAX)  # the wedge factors are held outside the range
    g, c, ph, de = P[_GAMMA], P[_C], P[_PHI], P[_DELTA]
    ad = alpha + de
    if model == MCKYES:
        if newton:  # the angle sum for alpha + delta
            ka, za = math.cos(alpha), math.sin(alpha)
            cot_a = ka / za
            cad = ka * P[_DELTA_C] - za * P[_DELTA_S]
            sad = za * P[_DELTA_C] + ka * P[_DELTA_S]
        else:  # once for the search and the force (the same operations as before)
            cot_a, cad, sad = fee_terms(alpha, de)
        cph, sph = P[_PHI_C], P[_PHI_S]
        beta = f = math.nan
        if newton and math.isfinite(warm):  # F = w d f: the objective is F / (w d)
            beta, f = fee_newton(warm, GRID_H, cot_a, cad, sad, cph, sph, g * d, c, P[_CA], q)
        if math.isfinite(f):
            F = w * d * f
        else:
            cold = math.nan if newton else warm  # Newton failed: the grid
            beta = fee_beta_of(cot_a, cad, sad, ph, cph, sph, g * d, c, P[_CA], q, cold, newton)
            cot_b = math.cos(beta) / math.sin(beta)
            cot_bp = math.cos(beta + ph) / math.sin(beta + ph)
            D = cad + sad * cot_bp
            F = w * g * d**2 * ((cot_a + cot_b) / (2.0 * D))
            F = F + w * c * d * ((1.0 + cot_b * cot_bp) / D)
            F = F + w * P[_CA] * d * ((1.0 - cot_a * cot_bp) / D)
            F = F + w * q * d * ((cot_a + cot_b) / D)
        along = w * P[_CA] * d  # the adhesion force along the blade (soil.models)
        return scale * (F * sad + along * cot_a), scale * (-F * cad + along), beta
    cot_ad = math.cos(ad) / math.sin(ad)
    if model == BALOVNEV:
        ka, k0, ccot, td = P[_B_KA], P[_B_K0], P[_B_CCOT], P[_B_TD]  # soil_parameters
        e, s, ls = P[_EDGE_T], P[_SIDE_T], P[_SIDE_L]
        e_in = min(e, d)
        a1 = balovnev_from(alpha, ph, de, P[_B_SP], P[_B_BIG], P[_B_XSTAR], P[_B_XFAN],
                           P[_B_FAN0])  # fmt: skip
        cot_a = math.cos(alpha) / math.sin(alpha)
        t1 = w * d * (1 + cot_a * td) * passive(a1, g * d / 2 + q, ccot)
        t2 = w * e_in * (1 + td / P[_B_TE])
        t2 = t2 * passive(P[_B_A2], g * e_in / 2 + q + g * d * ka, ccot)
        t3 = 2 * s * d * passive(P[_B_A3], g * d / 2 + q, ccot)
        t3 = t3 + 4 * ls * d * (k0 * (g * d / 2 + q) * td + P[_CA])
        fh = scale * (t1 + t2 + t3)
        return fh, -fh * cot_ad, math.nan
    # zelenin: the formula gives kgf
    p_kgf = (
        P[_BLOW] * (100.0 * d) ** 1.35 * (1 + 2.6 * w) * (1 + 0.0075 * math.degrees(alpha)) * P[_ZK]
    )
    fh = scale * STANDARD_GRAVITY * p_kgf
    return fh, -fh * cot_ad, math.nan


# the rake's clamp range as cosines (cos falls over (0, pi)): RAKE_MIN <= alpha <= RAKE_MAX
RAKE_COS_MIN, RAKE_COS_MAX = math.cos(RAKE_MIN), math.cos(RAKE_MAX)


@jitable
def cutting_force_cs(P, d, ka, za, q, warm, cw, sw):
    """cutting_force (Newton's warm search) at the rake alpha given by (ka, za) = (cos alpha,
    sin alpha) (unit to rounding, za > 0), and (cw, sw) the cosine and sine of `warm`: (H, V,
    failure angle, its cosine, its sine) [N, N, rad, -, -]. Inside the rake's clamp range
    McKyes takes no sine or cosine, of the rake or of a warm failure angle, and Balovnev only
    the rake's atan2; outside it, as cutting_force, the rake from atan2 scales the force and is
    held at the range's end."""
    model = int(P[_MODEL])
    if model == CONSTANT or model == ZELENIN:  # no search
        H, V, beta = cutting_force(P, d, math.atan2(za, ka), q, warm, True)
        return H, V, beta, math.nan, math.nan
    scale, alpha = 1.0, math.nan
    if not (RAKE_COS_MAX <= ka <= RAKE_COS_MIN):  # the clamp acts (cos falls over (0, pi))
        alpha = math.atan2(za, ka)
        scale = max(min(alpha / RAKE_MIN, (math.pi - alpha) / (math.pi - RAKE_MAX), 1.0), 0.0)
        alpha = min(max(alpha, RAKE_MIN), RAKE_MAX)
        ka, za = math.cos(alpha), math.sin(alpha)
    w, g, c = P[_WIDTH], P[_GAMMA], P[_C]
    cot_a = ka / za
    cad = ka * P[_DELTA_C] - za * P[_DELTA_S]  # cos and sin of alpha + delta
    sad = za * P[_DELTA_C] + ka * P[_DELTA_S]
    if model == BALOVNEV:
        alpha = math.atan2(za, ka) if math.isnan(alpha) else alpha
        fh = scale * balovnev_force(P, d, alpha, cot_a, q)
        return fh, -fh * (cad / sad), math.nan, math.nan, math.nan
    cph, sph, ph, ca = P[_PHI_C], P[_PHI_S], P[_PHI], P[_CA]
    beta = f = cb = sb = math.nan
    if math.isfinite(warm):  # F = w d f: the objective is F / (w d)
        beta, f, cb, sb = fee_newton_cs(warm, cw, sw, GRID_H, cot_a, cad, sad, cph, sph, g * d,
                                        c, ca, q)  # fmt: skip
    if math.isfinite(f):
        F = w * d * f
    else:  # the grid
        beta = fee_beta_of(cot_a, cad, sad, ph, cph, sph, g * d, c, ca, q, math.nan, True)
        cb, sb = math.cos(beta), math.sin(beta)
        cot_b = cb / sb
        cot_bp = math.cos(beta + ph) / math.sin(beta + ph)
        D = cad + sad * cot_bp
        F = w * g * d**2 * ((cot_a + cot_b) / (2.0 * D))
        F = F + w * c * d * ((1.0 + cot_b * cot_bp) / D)
        F = F + w * ca * d * ((1.0 - cot_a * cot_bp) / D)
        F = F + w * q * d * ((cot_a + cot_b) / D)
    along = w * ca * d  # the adhesion force along the blade (soil.models)
    return scale * (F * sad + along * cot_a), scale * (-F * cad + along), beta, cb, sb


@jitable
def balovnev_force(P, d, alpha, cot_a, q):
    """Balovnev's horizontal force [N] before the clamp's scale, as cutting_force."""
    g, w, ph, de = P[_GAMMA], P[_WIDTH], P[_PHI], P[_DELTA]
    ka, k0, ccot, td = P[_B_KA], P[_B_K0], P[_B_CCOT], P[_B_TD]  # soil_parameters
    e, s, ls = P[_EDGE_T], P[_SIDE_T], P[_SIDE_L]
    e_in = min(e, d)
    a1 = balovnev_from(alpha, ph, de, P[_B_SP], P[_B_BIG], P[_B_XSTAR], P[_B_XFAN], P[_B_FAN0])
    t1 = w * d * (1 + cot_a * td) * passive(a1, g * d / 2 + q, ccot)
    t2 = w * e_in * (1 + td / P[_B_TE])
    t2 = t2 * passive(P[_B_A2], g * e_in / 2 + q + g * d * ka, ccot)
    t3 = 2 * s * d * passive(P[_B_A3], g * d / 2 + q, ccot)
    t3 = t3 + 4 * ls * d * (k0 * (g * d / 2 + q) * td + P[_CA])
    return t1 + t2 + t3


@jitable
def planar_points(qa, qb, qc, a0, a1, a2):
    """The arm pin, the bucket pivot and the tip in the digging plane [m] at DH angles
    (qa, qb, qc) (offsets added) of the boom, arm and bucket."""
    c1, c2, c3 = qa, qa + qb, qa + qb + qc
    x1, y1 = a0 * math.cos(c1), a0 * math.sin(c1)
    x2, y2 = x1 + a1 * math.cos(c2), y1 + a1 * math.sin(c2)
    return x1, y1, x2, y2, x2 + a2 * math.cos(c3), y2 + a2 * math.sin(c3)


@jitable
def absolute_trig(ca, sa, cb, sb, cc, sc):
    """cos and sin of the absolute angles qa, qa + qb, qa + qb + qc in the digging plane from
    those of the joint angles (angle sums), as (c1, s1, c2, s2, c3, s3)."""
    c2, s2 = ca * cb - sa * sb, sa * cb + ca * sb
    return ca, sa, c2, s2, c2 * cc - s2 * sc, s2 * cc + c2 * sc


@jitable
def planar_points_cs(ca, sa, cb, sb, cc, sc, a0, a1, a2):
    """planar_points from the cosines and sines of the three DH angles (offsets added)."""
    k1, z1, k2, z2, k3, z3 = absolute_trig(ca, sa, cb, sb, cc, sc)
    x1, y1 = a0 * k1, a0 * z1
    x2, y2 = x1 + a1 * k2, y1 + a1 * z2
    return x1, y1, x2, y2, x2 + a2 * k3, y2 + a2 * z3


@jitable
def generalised_force(x1, y1, x2, y2, tx, ty, fx, fy):
    """The generalised force [N m] on boom, arm and bucket of a force (fx, fy) [N] on the tip
    (tx, ty), with the arm pin at (x1, y1) and the bucket pivot at (x2, y2), all in the digging
    plane: (z x (tip - joint)) . F (it has no moment about a swing axis, which lies in that
    plane)."""
    return tx * fy - ty * fx, (tx - x1) * fy - (ty - y1) * fx, (tx - x2) * fy - (ty - y2) * fx


@jitable
def tip_force_torques(qa, qb, qc, a0, a1, a2, fx, fy):
    """generalised_force at DH angles (qa, qb, qc) (offsets added)."""
    x1, y1, x2, y2, tx, ty = planar_points(qa, qb, qc, a0, a1, a2)
    return generalised_force(x1, y1, x2, y2, tx, ty, fx, fy)


@jitable
def tip_force_torques_cs(ca, sa, cb, sb, cc, sc, a0, a1, a2, fx, fy):
    """tip_force_torques from the cosines and sines of the DH angles (offsets added)."""
    x1, y1, x2, y2, tx, ty = planar_points_cs(ca, sa, cb, sb, cc, sc, a0, a1, a2)
    return generalised_force(x1, y1, x2, y2, tx, ty, fx, fy)


@jitable
def soil_on_tip(qa, qb, qc, va, vb, vc, payload, mob, a0, a1, a2, P, px, py, warm):
    """At DH angles (qa, qb, qc) (offsets added) and rates, with the payload [m^3] and the soil's
    mobilisation mob [-]: the generalised soil force on the three planar joints [N m], the soil
    force on the tip in the digging plane (Fx, Fy) [N], the rate the bucket sweeps soil [m^3/s],
    the mobilisation's rate [1/s] and the failure angle (NaN when not cutting or not McKyes).
    The hydraulic kernel's: McKyes' warm search by bracketing parabolas, not Newton, because
    that kernel's trajectory moves by 1e-3 rad at t = 13.6 s of work-cycle in loam (flat:-0.8)
    from a 1e-18 N change of the soil force at 0.87 s, and docs/simulation.md audits it to 5
    digits."""
    c1, c2, c3 = qa, qa + qb, qa + qb + qc
    return soil_on_tip_abs(math.cos(c1), math.sin(c1), math.cos(c2), math.sin(c2), math.cos(c3),
                           math.sin(c3), va, vb, vc, payload, mob, a0, a1, a2, P, px, py, warm,
                           False)  # fmt: skip


@jitable
def soil_on_tip_cs(
    ca, sa, cb, sb, cc, sc, va, vb, vc, payload, mob, a0, a1, a2, P, px, py, warm, cw, sw
):
    """soil_on_tip from the cosines and sines of the three DH angles (offsets added), McKyes'
    warm search by Newton's method from the previous failure angle `warm` and its cosine and
    sine (cw, sw) (the torque kernel's); returns soil_on_tip's outputs and the failure angle's
    cosine and sine. Where the geometry gives them, unit vectors stand for the sines and
    cosines of soil_on_tip_abs: the bucket's direction, the ground's on a level stretch, the
    rake's (cutting_force_cs)."""
    k1, z1, k2, z2, k3, z3 = absolute_trig(ca, sa, cb, sb, cc, sc)
    w1, w2, w3 = va, va + vb, va + vb + vc
    x1, y1 = a0 * k1, a0 * z1
    x2, y2 = x1 + a1 * k2, y1 + a1 * z2  # the bucket pivot
    tx, ty = x2 + a2 * k3, y2 + a2 * z3
    vx = -(a0 * w1 * z1 + a1 * w2 * z2 + a2 * w3 * z3)
    vy = a0 * w1 * k1 + a1 * w2 * k2 + a2 * w3 * k3
    h, slope = terrain_height_and_slope(tx, px, py)
    sx, sy = 1.0, 0.0  # level: hypot(1, 0) = 1 exactly
    if slope != 0.0:
        norm = math.hypot(1.0, slope)
        sx, sy = 1.0 / norm, slope / norm
    nx, ny = -sy, sx
    depth = max((h - ty) * sx, 0.0)  # along the surface normal
    sg = -1.0 if a2 > 0 else 1.0  # the unit vector from the tip to the bucket pivot
    lx, ly = sg * k3, sg * z3
    cp, spl = P[_PLATE_C], P[_PLATE_S]  # soil_parameters
    pxh, pyh = cp * lx - spl * ly, spl * lx + cp * ly
    inward = P[_INSIDE] * (-pyh * sx + pxh * sy)  # the face's normal along the surface
    sign = 1.0 if inward >= 0 else -1.0  # m = sign(inward) s, with inward == 0 taken as +
    mx, my = sign * sx, sign * sy
    up = pxh * nx + pyh * ny  # the rake's sine; its cosine -(p . m)
    if not (depth > 0 and up > 0):  # out of the soil: the mobilisation unloads along the path
        m_rate = -math.hypot(vx, vy) * (1.0 + mob) / P[_MOBD] if mob > 0 else 0.0
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, m_rate, math.nan, math.nan, math.nan
    v_cut = vx * mx + vy * my
    back = max(-v_cut, 0.0)
    m_rate = max(v_cut, 0.0) * (1.0 - mob) / P[_MOBD]  # Dahl's loading and unloading
    if mob > 0:
        m_rate -= back * (1.0 + mob) / P[_MOBD]
    mob = max(mob, 0.0)
    q = P[_GAMMA] * payload / (P[_WIDTH] * P[_RLIP])
    H, V, beta, cbt, sbt = cutting_force_cs(P, depth, -(pxh * mx + pyh * my), up, q, warm, cw, sw)
    fx, fy = -mob * H * mx + mob * V * nx, -mob * H * my + mob * V * ny
    g0, g1, g2 = generalised_force(x1, y1, x2, y2, tx, ty, fx, fy)
    rate = P[_WIDTH] * depth * max(v_cut, 0.0)
    return g0, g1, g2, fx, fy, rate, m_rate, beta, cbt, sbt


@jitable
def soil_on_tip_abs(
    k1, z1, k2, z2, k3, z3, va, vb, vc, payload, mob, a0, a1, a2, P, px, py, warm, newton
):
    """soil_on_tip from the cosines and sines of the absolute angles qa, qa + qb, qa + qb + qc."""
    w1, w2, w3 = va, va + vb, va + vb + vc
    x1, y1 = a0 * k1, a0 * z1
    x2, y2 = x1 + a1 * k2, y1 + a1 * z2  # the bucket pivot
    tx, ty = x2 + a2 * k3, y2 + a2 * z3
    vx = -(a0 * w1 * z1 + a1 * w2 * z2 + a2 * w3 * z3)
    vy = a0 * w1 * k1 + a1 * w2 * k2 + a2 * w3 * k3
    h, slope = terrain_height_and_slope(tx, px, py)
    norm = math.hypot(1.0, slope)
    sx, sy = 1.0 / norm, slope / norm
    nx, ny = -sy, sx
    depth = max((h - ty) * sx, 0.0)  # along the surface normal
    lx, ly = x2 - tx, y2 - ty
    ln = math.sqrt(lx * lx + ly * ly)
    lx, ly = lx / ln, ly / ln
    cp, spl = P[_PLATE_C], P[_PLATE_S]  # soil_parameters
    pxh, pyh = cp * lx - spl * ly, spl * lx + cp * ly
    inward = P[_INSIDE] * (-pyh * sx + pxh * sy)  # the face's normal along the surface
    sign = 1.0 if inward >= 0 else -1.0  # m = sign(inward) s, with inward == 0 taken as +
    mx, my = sign * sx, sign * sy
    up = pxh * nx + pyh * ny
    rake = math.atan2(up, -(pxh * mx + pyh * my))
    v_cut = vx * mx + vy * my
    back = max(-v_cut, 0.0)
    if not (depth > 0 and up > 0):  # out of the soil: the mobilisation unloads along the path
        m_rate = -math.hypot(vx, vy) * (1.0 + mob) / P[_MOBD] if mob > 0 else 0.0
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, m_rate, math.nan
    m_rate = max(v_cut, 0.0) * (1.0 - mob) / P[_MOBD]  # Dahl's loading and unloading
    if mob > 0:
        m_rate -= back * (1.0 + mob) / P[_MOBD]
    mob = max(mob, 0.0)
    q = P[_GAMMA] * payload / (P[_WIDTH] * P[_RLIP])
    H, V, beta = cutting_force(P, depth, rake, q, warm, newton)
    fx, fy = -mob * H * mx + mob * V * nx, -mob * H * my + mob * V * ny
    g0, g1, g2 = generalised_force(x1, y1, x2, y2, tx, ty, fx, fy)
    rate = P[_WIDTH] * depth * max(v_cut, 0.0)
    return g0, g1, g2, fx, fy, rate, m_rate, beta
