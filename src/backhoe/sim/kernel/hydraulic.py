"""The machine driven by its hydraulic circuit (issue 12): the coupled rigid-body and circuit
model, its stiff fixed-step integrator and the valve servo, on small arrays for one rollout.

State of one rollout, ``y`` (NY,): joint angles q (3) [rad], rates qd (3) [rad/s], cap and rod
chamber pressures (3 + 3) [Pa, gauge], spool positions x (3) [-], payload [m^3] and the soil's
mobilisation [-]. The equations (docs/hydraulics.md, "The coupled model"):

* cylinder force f = p_cap A_cap - p_rod A_rod - f_friction(sdot) (Stribeck), joint torque f ds/dq
  through the exact moment arms (the bucket's through its four-bar);
* continuity dp/dt = beta / V (q_in -+ A sdot), V = dead + line + the stroke's share;
* a load-sensing pump with post-compensated (flow-sharing) sections: every open metering orifice
  sees the pump pressure minus the highest load pressure, Delta; the pump holds Delta at its LS
  margin while it has flow (it destrokes to the demand), and when the demand exceeds what it
  delivers (compensator, power limit) Delta falls until demand and supply meet, so every section
  slows in the same proportion;
* port reliefs and make-up checks on every chamber, the main relief at the pump, and pressures
  bounded below by the vapour pressure (a chamber cannot pull below absolute zero);
* first-order spools, dx/dt = (x_cmd - x) / tau.

The integrator is the two-stage Rosenbrock-W method ROS2 (Verwer, Spee, Blom and Hundsdorfer
1999, SIAM J. Sci. Comput. 20(4)), second order for any Jacobian approximation and L-stable with
the exact one; here the Jacobian's columns for the rates and pressures (the stiff part: orifices,
reliefs, checks, friction and the oil spring) are finite differences, the others are left out.

The functions are numba ``register_jitable``: the generated kernel module compiles them with the
machine's closed forms (``rigid``); without numba they run as plain Python, giving the same
numbers slowly.
"""

from __future__ import annotations

import math
from pathlib import Path

from backhoe.sim.kernel.arms import cylinder_state
from backhoe.sim.kernel.soil import jitable, soil_on_tip, tip_force_torques

__all__ = [
    "BODY_MARKER", "body_source", "constant_names", "NY", "NAUX", "POWER_NAMES", "GLOBAL", "CYL", "hydraulic_rhs", "jacobian", "ros2_step",
    "hydraulic_loop", "evaluate", "servo_law", "spool_opening", "opening_inverse", "FRICTION_EPS",
    "ORIFICE_DP_LIN", "VAPOUR_PRESSURE", "GAMMA", "SERVO_DEADBAND_VELOCITY", "RELIEF_BAND", "CHECK_BAND", "ramp", "OPENING_ROUND",
]  # fmt: skip

NY = 17  # q 3, qd 3, p_cap 3, p_rod 3, x 3, payload, mobilisation
NS = 9  # the stiff block: qd and the six pressures
IQ, IV, IPC, IPR, IX, IPAY, IMOB = 0, 3, 6, 9, 12, 15, 16
GAMMA = 1.0 + 1.0 / math.sqrt(2.0)  # ROS2's gamma (Verwer et al. 1999)

FRICTION_EPS = 1e-3  # m/s: the cylinders' Coulomb and breakaway friction smoothed as tanh(v / eps)
ORIFICE_DP_LIN = 1e5  # Pa: below this drop the orifice law is the cubic blend (circuit laws)
JACOBIAN_REUSE = 16  # steps: the most a W is kept (ros2_step)
OPENING_ROUND = 0.01  # spool stroke: the opening table's knots rounded over +-1 % of it
RELIEF_BAND = 1e5  # Pa: reliefs open over their first 0.1 MPa (ramp), the law exact beyond
CHECK_BAND = 1e4  # Pa: the make-up checks' first 0.01 MPa
SERVO_DEADBAND_VELOCITY = 2e-3  # m/s: below it the valve servo opens the overlap in proportion
VAPOUR_PRESSURE = -1.0e5  # Pa gauge: about absolute zero (1.0 bar below atmospheric)

# GLOBAL[...]: the circuit's scalars (see backhoe.sim.hydraulic.pack)
GLOBAL = dict(
    beta=0, rho=1, dp_lin=2, p_tank=3, p_vap=4, margin=5, q_max=6, variable=7, p_max=8, band=9,
    p_limit=10, eta_v=11, eta_m=12, main=13, override=14, crack=15, check_grad=16, f_eps=17,
    size=18,
)  # fmt: skip
(G_BETA, G_RHO, G_DPLIN, G_PT, G_PVAP, G_MARGIN, G_QMAX, G_VAR, G_PMAX, G_BAND, G_PLIM,
 G_ETAV, G_ETAM, G_MAIN, G_OVR, G_CRACK, G_CGRAD, G_FEPS, G_SIZE) = range(19)  # fmt: skip
# CYL[c, ...]: cylinder function c's numbers (all `count` cylinders together)
CYL = dict(
    a_cap=0, a_rod=1, s_min=2, s_max=3, v0_cap=4, v0_rod=5, port_cap=6, port_rod=7,
    f_break=8, f_coul=9, c_visc=10, v_strib=11, k_int=12, k_ext=13, a_pa=14, a_bt=15, a_pb=16,
    a_at=17, cd=18, tau=19, compensated=20, kp=21, kv=22, lead=23, kx=24, size=25,
)  # fmt: skip
(C_AC, C_AR, C_SMIN, C_SMAX, C_V0C, C_V0R, C_PORTC, C_PORTR, C_FS, C_FC, C_CV, C_VS, C_KI,
 C_KE, C_APA, C_ABT, C_APB, C_AAT, C_CD, C_TAU, C_COMP, C_KP, C_KV, C_LEAD, C_KX,
 C_SIZE) = range(26)  # fmt: skip

# the power flows recorded at every sample [W] (backhoe.sim.hydraulic's energy audit)
POWER_NAMES = (
    "pump_shaft", "pump_hydraulic", "throttling", "relief", "make_up", "leakage",
    "compression", "actuator", "cylinder_friction", "joint_friction", "end_stops", "soil",
)  # fmt: skip
(P_SHAFT, P_HYD, P_THROTTLE, P_RELIEF, P_MAKEUP, P_LEAK, P_COMPRESS, P_ACT, P_CFRIC, P_JFRIC,
 P_STOPS, P_SOIL) = range(12)  # fmt: skip
# AUX[...]: what one evaluation reports besides the rates
(A_PP, A_QP, A_F, A_TAU, A_SFX, A_SFY, A_POW, A_RELIEF, A_MAIN, A_BETA) = (
    0,
    1,
    2,
    5,
    8,
    9,
    10,
    22,
    25,
    26,
)
NAUX = 27
# ST[...]: the outcome statistics (backhoe.sim.recording.stats_layout(3))
S_ERR, S_STOPS, S_FORCES, S_FIRST, S_NONFIN, S_SIZE = 0, 3, 6, 9, 10, 11


def rigid_plant(q, v, g, M, b):  # pragma: no cover - replaced where the body is compiled
    """M (3, 3) and b = C qd + G (3,) of the plant at (q, qd) under gravity g; defined by the
    generated module (the machine's closed forms) or by backhoe.sim.hydraulic without numba."""
    raise NotImplementedError


rigid_unit = rigid_plant


#: the functions below this line are the kernel's body: codegen compiles their source with the
#: machine's rigid_plant and rigid_unit, the numpy fallback executes it with its own
BODY_MARKER = "# ---- the kernel body ----"
# ---- the kernel body ----


@jitable
def spool_opening(s, TP, TF, TN, c):
    """Opening fraction [-] of spool c's active paths at |x| = s from its table
    (TP[c], TF[c])[:TN[c]],
    linear between the knots with every interior knot rounded over +-OPENING_ROUND (a quadratic
    blend of the two slopes, C1), so that the flow has no kink where the spool leaves its
    overlap; exact outside those bands."""
    pos, frac, k = TP[c], TF[c], TN[c]
    j = 1
    while j < k - 1 and s > pos[j]:
        j += 1
    w0 = (s - pos[j - 1]) / (pos[j] - pos[j - 1])
    f = frac[j - 1] + min(max(w0, 0.0), 1.0) * (frac[j] - frac[j - 1])
    for i in range(1, k - 1):  # the interior knot i, if s lies within its band
        r = min(OPENING_ROUND, 0.5 * (pos[i] - pos[i - 1]), 0.5 * (pos[i + 1] - pos[i]))
        if abs(s - pos[i]) < r:
            m0 = (frac[i] - frac[i - 1]) / (pos[i] - pos[i - 1])
            m1 = (frac[i + 1] - frac[i]) / (pos[i + 1] - pos[i])
            u = s - pos[i] + r
            return frac[i] - m0 * r + m0 * u + (m1 - m0) * u * u / (4.0 * r)
    return f


@jitable
def opening_inverse(f, TP, TF, TN, c):
    """The smallest |x| [-] at which spool c's table opens the fraction f in (0, 1] (the table
    without the rounding of spool_opening)."""
    pos, frac, k = TP[c], TF[c], TN[c]
    for j in range(1, k):
        if f <= frac[j] and frac[j] > frac[j - 1]:
            w = (f - frac[j - 1]) / (frac[j] - frac[j - 1])
            return pos[j - 1] + max(w, 0.0) * (pos[j] - pos[j - 1])
    return pos[k - 1]


@jitable
def ramp(x, band):
    """max(x, 0) with its corner rounded over [0, band] (C1): x^2 / (2 band) there, x - band / 2
    above; the relief and check laws use it so the stiff integrator sees no kink."""
    if x <= 0.0:
        return 0.0
    if x < band:
        return 0.5 * x * x / band
    return x - 0.5 * band


@jitable
def root_flow(dp, dp_lin):
    """The orifice law per unit cd A sqrt(2 / rho): sqrt(dp) signed, the odd cubic blend below
    dp_lin (backhoe.hydraulics.circuit.orifice_flow), and its slope d/d(dp)."""
    a = abs(dp)
    if a >= dp_lin:
        r = math.sqrt(a)
        return (r if dp >= 0 else -r), 0.5 / r
    x = dp / dp_lin
    r = math.sqrt(dp_lin)
    return r * x * (5.0 - x * x) / 4.0, r * (5.0 - 3.0 * x * x) / (4.0 * dp_lin)


@jitable
def pump_supply(p, G):
    """(flow the pump can deliver at outlet pressure p [m^3/s], its slope d/dp), as
    backhoe.hydraulics.circuit.pump_flow."""
    q, dq = G[G_QMAX], 0.0
    if G[G_VAR] > 0:
        r = (G[G_PMAX] - p) / G[G_BAND]
        if r <= 0.0:
            return 0.0, 0.0
        if r < 1.0:
            q, dq = G[G_QMAX] * r, -G[G_QMAX] / G[G_BAND]
        if p > 0 and math.isfinite(G[G_PLIM]):
            lim = G[G_PLIM] * G[G_ETAV] * G[G_ETAM] / p
            if lim < q:
                q, dq = lim, -lim / p
    return q, dq


@jitable
def load_sensing(k_in, p_fed, comp, p_ls, G):
    """Delta = p_pump - p_LS [Pa] where the sections' demand meets the pump's supply.

    k_in (3,): cd A_in sqrt(2 / rho) of each open inlet [m^3/(s Pa^0.5)] (0 when closed);
    p_fed (3,): the pressure of the chamber each inlet feeds [Pa]; comp (3,): 1 for a compensated
    section. Demand D(Delta) rises with Delta, supply S = pump - main relief falls: Delta is the
    LS margin while S(margin) >= D(margin), else the root of D = S in [0, margin] (safeguarded
    Newton), or 0 when even D(0) > S(0)."""
    margin, dp_lin = G[G_MARGIN], G[G_DPLIN]
    lo, hi = 0.0, margin
    d = margin
    for it in range(60):
        dem, ddem = 0.0, 0.0
        for c in range(3):
            if k_in[c] > 0.0:
                drop = p_ls + d - p_fed[c]  # no flow into a chamber above the pump
                if comp[c] > 0:
                    drop = min(drop, d)
                if drop > 0.0:
                    r, dr = root_flow(drop, dp_lin)
                    dem += k_in[c] * r
                    ddem += k_in[c] * dr
        p = p_ls + d
        sup, dsup = pump_supply(p, G)
        x = p - G[G_MAIN]
        if x > 0.0:
            sup -= ramp(x, RELIEF_BAND) / G[G_OVR]
            dsup -= min(x / RELIEF_BAND, 1.0) / G[G_OVR]
        g = dem - sup
        if it == 0:
            if g <= 0.0:
                return margin  # the pump has the flow: it holds the margin and destrokes
            d = 0.0
            continue
        if it == 1 and g >= 0.0:
            return 0.0
        if g > 0.0:
            hi = d
        else:
            lo = d
        slope = ddem - dsup
        nd = d - g / slope if slope > 0.0 else 0.5 * (lo + hi)
        if not lo < nd < hi:
            nd = 0.5 * (lo + hi)
        if abs(nd - d) < 1e-7 or hi - lo < 1e-7:  # Pa: far below any pressure that matters
            return nd
        d = nd
    return d


@jitable
def hydraulic_rhs(y, xc, dy, aux, a, ws):
    """rhs_at y with the cylinder states computed here."""
    off = a.off
    st = cylinder_state(y[IQ] + off[0], y[IQ + 1] + off[1], y[IQ + 2] + off[2], a.geo)
    rhs_at(y, st, xc, dy, aux, a, ws)


@jitable
def rhs_at(y, st, xc, dy, aux, a, ws):
    """st: cylinder_state at y's joint angles (lengths [m], arms [m/rad]), shared with the valve
    servo's command at the same state. dy (NY,) = the rates of the state y (NY,) under spool commands xc (3,) [-]; aux (NAUX,)
    gets the pump's pressure and flow, cylinder forces [N] and torques [N m], the soil force,
    the power flows [W] (POWER_NAMES), the relief flows and the soil's failure angle. `a` holds
    the machine's numbers (backhoe.sim.hydraulic.HydArgs); rigid_plant(q, qd, g, M, b) fills
    M (3, 3) and b = C qd + G (3,) of the plant, rigid_unit(...) those of a unit payload mass
    (both defined where this body is compiled: see BODY_MARKER); ws is scratch space."""
    # every record field once into a local: each access of a field takes a reference count
    G, C, TP, TF, TN = a.G, a.C, a.TP, a.TF, a.TN
    off, gv, la = a.off, a.g, a.la
    soil, loads, stops, eps = a.soil, a.loads, a.stops, a.eps
    visc, coul, lo, hi, stop_k, stop_c = a.visc, a.coul, a.lo, a.hi, a.sk, a.sc
    M, b, Mu, bu, e, keep = ws.M, ws.b, ws.Mu, ws.bu, ws.e, ws.keep
    Msave, bsave, reuse, warm, fl = ws.Msave, ws.bsave, ws.reuse, ws.warm, ws.fl
    q, v = y[IQ : IQ + 3], y[IV : IV + 3]
    sa, sb, sc, da, db, dc = st
    s = (sa, sb, sc)
    arm = (da, db, dc)
    beta, dp_lin, pt, pv = G[G_BETA], G[G_DPLIN], G[G_PT], G[G_PVAP]
    for j in range(aux.shape[0]):
        aux[j] = 0.0
    k_in, p_fed, comp, sd, fo = ws.k_in, ws.p_fed, ws.comp, ws.sd, ws.fo
    kroot = math.sqrt(2.0 / G[G_RHO])
    p_ls = 0.0
    any_open = False
    regime = 0.0  # which corners of the laws the state is at (see ros2_step)
    for c in range(3):
        sd[c] = arm[c] * v[c]
        pc, pr = max(y[IPC + c], pv), max(y[IPR + c], pv)
        x = min(max(y[IX + c], -1.0), 1.0)
        f = spool_opening(abs(x), TP, TF, TN, c)
        fo[c] = f
        area = f * (C[c, C_APA] if x > 0 else C[c, C_APB])
        k_in[c] = C[c, C_CD] * area * kroot if x != 0.0 else 0.0
        p_fed[c] = pc if x > 0 else pr
        comp[c] = C[c, C_COMP]
        if k_in[c] > 0.0:
            any_open = True
            p_ls = max(p_ls, p_fed[c])
    # the LS signal is limited to the cut-off (compensator, else main relief) less the margin,
    # as the LS pressure limiter of a flow-sharing valve block does: a chamber pushed above it
    # (a stalled or overrun function) closes its own section's load check but leaves the other
    # sections their margin; a stalled function still reaches the cut-off (its flow stops when
    # its pressure meets the pump's)
    p_ls = min(p_ls, min(G[G_PMAX], G[G_MAIN]) - G[G_MARGIN])
    delta = load_sensing(k_in, p_fed, comp, p_ls, G) if any_open else G[G_MARGIN]
    pp = p_ls + delta
    q_main = ramp(pp - G[G_MAIN], RELIEF_BAND) / G[G_OVR]
    q_sec = 0.0
    weight = 1.0
    for c in range(3):
        pc, pr = max(y[IPC + c], pv), max(y[IPR + c], pv)
        x = min(max(y[IX + c], -1.0), 1.0)
        f = fo[c]
        q_in = 0.0
        if k_in[c] > 0.0:
            drop = pp - p_fed[c]
            if comp[c] > 0:
                drop = min(drop, delta)
            if drop > 0.0:
                q_in = k_in[c] * root_flow(drop, dp_lin)[0]
        q_sec += q_in
        # the return path to tank: B->T when extending, A->T when retracting
        if x > 0:
            q_ret = C[c, C_CD] * f * C[c, C_ABT] * kroot * root_flow(pr - pt, dp_lin)[0]
            qc, qr = q_in, -q_ret
            p_ret = pr
        else:
            q_ret = C[c, C_CD] * f * C[c, C_AAT] * kroot * root_flow(pc - pt, dp_lin)[0]
            qc, qr = -q_ret, q_in
            p_ret = pc
        rel_c = ramp(pc - C[c, C_PORTC], RELIEF_BAND) / G[G_OVR]
        rel_r = ramp(pr - C[c, C_PORTR], RELIEF_BAND) / G[G_OVR]
        chk_c = ramp(pt - G[G_CRACK] - pc, CHECK_BAND) / G[G_CGRAD]
        chk_r = ramp(pt - G[G_CRACK] - pr, CHECK_BAND) / G[G_CGRAD]
        q_int = C[c, C_KI] * (pc - pr)
        qc += chk_c - rel_c - q_int - C[c, C_KE] * pc
        qr += chk_r - rel_r + q_int - C[c, C_KE] * pr
        ac, ar = C[c, C_AC], C[c, C_AR]
        vc = C[c, C_V0C] + ac * max(s[c] - C[c, C_SMIN], 0.0)
        vr = C[c, C_V0R] + ar * max(C[c, C_SMAX] - s[c], 0.0)
        dpc = beta / vc * (qc - ac * sd[c])
        dpr = beta / vr * (qr + ar * sd[c])
        cav = 0.0  # the flow a chamber at vapour pressure cannot draw: it fills with vapour
        if y[IPC + c] <= pv and dpc < 0.0:
            cav += -dpc * vc / beta * (pt - pv)
            dpc = 0.0
        if y[IPR + c] <= pv and dpr < 0.0:
            cav += -dpr * vr / beta * (pt - pv)
            dpr = 0.0
        dy[IPC + c], dy[IPR + c] = dpc, dpr
        bits = (1.0 if q_in > 0.0 else 0.0) + (2.0 if x < 0 else 0.0)
        bits += (4.0 if chk_c > 0.0 else 0.0) + (8.0 if chk_r > 0.0 else 0.0)
        bits += (16.0 if rel_c > 0.0 else 0.0) + (32.0 if rel_r > 0.0 else 0.0)
        bits += 64.0 if abs(sd[c]) < 5.0 * G[G_FEPS] else 0.0
        bits += 128.0 if cav > 0.0 or abs(p_ret - pt) < dp_lin else 0.0
        regime += bits * weight
        weight *= 256.0
        dy[IX + c] = (xc[c] - y[IX + c]) / C[c, C_TAU]
        u = sd[c]
        fr = C[c, C_FC] + (C[c, C_FS] - C[c, C_FC]) * math.exp(-(u / C[c, C_VS]) * (u / C[c, C_VS]))
        fr = fr * math.tanh(u / G[G_FEPS]) + C[c, C_CV] * u
        fp = pc * ac - pr * ar
        aux[A_F + c] = fp - fr
        aux[A_TAU + c] = (fp - fr) * arm[c]
        aux[A_RELIEF + c] = rel_c + rel_r
        if q_in > 0.0:
            aux[A_POW + P_THROTTLE] += (pp - p_fed[c]) * q_in
        aux[A_POW + P_THROTTLE] += (p_ret - pt) * q_ret
        aux[A_POW + P_RELIEF] += (pc - pt) * rel_c + (pr - pt) * rel_r
        aux[A_POW + P_MAKEUP] += (pt - pc) * chk_c + (pt - pr) * chk_r + cav
        aux[A_POW + P_LEAK] += (pc - pr) * q_int + C[c, C_KE] * (pc * pc + pr * pr)
        aux[A_POW + P_COMPRESS] += pc * vc / beta * dpc + pr * vr / beta * dpr
        aux[A_POW + P_ACT] += fp * u
        aux[A_POW + P_CFRIC] += fr * u
    q_pump = q_sec + q_main
    aux[A_PP], aux[A_QP], aux[A_MAIN] = pp, q_pump, q_main
    regime += 16777216.0 * ((1.0 if delta < G[G_MARGIN] else 0.0)
                         + (2.0 if pp > G[G_PMAX] - G[G_BAND] else 0.0)
                         + (4.0 if q_main > 0.0 else 0.0))  # fmt: skip
    ws.regime[0] = regime
    aux[A_POW + P_HYD] = pp * q_pump
    aux[A_POW + P_SHAFT] = pp * q_pump / (G[G_ETAV] * G[G_ETAM])
    aux[A_POW + P_RELIEF] += pp * q_main
    # the rigid machine, its friction and end-stops, the soil: none depends on the pressures,
    # so the Jacobian's pressure columns reuse them (reuse)
    if reuse[0] > 0.0:
        for r in range(3):
            b[r] = bsave[r]
            for k in range(3):
                M[r, k] = Msave[r, k]
        tg0, tg1, tg2, sfx, sfy, rate, m_rate, bt = (
            keep[0], keep[1], keep[2], keep[3], keep[4], keep[5], keep[6], keep[7]
        )  # fmt: skip
    else:
        rigid_plant(q, v, gv, M, b)
        tg0 = tg1 = tg2 = sfx = sfy = 0.0
        rate = m_rate = 0.0
        bt = math.nan
        if soil:
            tg0, tg1, tg2, sfx, sfy, rate, m_rate, bt = soil_on_tip(
                q[0] + off[0], q[1] + off[1], q[2] + off[2], v[0], v[1], v[2], y[IPAY],
                y[IMOB], la[0], la[1], la[2], a.P, a.px, a.py, warm[0],
            )  # fmt: skip
            if math.isfinite(bt):
                warm[0] = bt
            if y[IPAY] >= a.capacity:
                rate = 0.0
            mass = a.density * y[IPAY]
            if mass > 0.0:
                rigid_unit(q, v, gv, Mu, bu)
                for r in range(3):
                    b[r] += mass * bu[r]
                    for k in range(3):
                        M[r, k] += mass * Mu[r, k]
        elif loads:  # the cycle segment's constant tip load (fx, fy) in the digging plane [N]
            tg0, tg1, tg2 = tip_force_torques(
                q[0] + off[0], q[1] + off[1], q[2] + off[2], la[0], la[1], la[2],
                fl[0], fl[1],
            )  # fmt: skip
            sfx, sfy = fl[0], fl[1]
        for r in range(3):
            bsave[r] = b[r]
            for k in range(3):
                Msave[r, k] = M[r, k]
        keep[0], keep[1], keep[2], keep[3], keep[4] = tg0, tg1, tg2, sfx, sfy
        keep[5], keep[6], keep[7] = rate, m_rate, bt
    aux[A_SFX], aux[A_SFY], aux[A_BETA] = sfx, sfy, bt
    tg = (tg0, tg1, tg2)
    for j in range(3):
        fric = visc[j] * v[j] + coul[j] * math.tanh(v[j] / eps)
        stop = 0.0
        if stops:
            if q[j] > hi[j]:
                stop = -stop_k[j] * (q[j] - hi[j]) - stop_c[j] * v[j]
            elif q[j] < lo[j]:
                stop = stop_k[j] * (lo[j] - q[j]) - stop_c[j] * v[j]
        e[j] = aux[A_TAU + j] - fric + stop + tg[j] - b[j]
        aux[A_POW + P_JFRIC] += fric * v[j]
        aux[A_POW + P_STOPS] -= stop * v[j]
        aux[A_POW + P_SOIL] -= tg[j] * v[j]
    # qdd = M^-1 e (M symmetric positive definite: Gaussian elimination without pivoting)
    for r in range(3):
        for j in range(r + 1, 3):
            fac = M[j, r] / M[r, r]
            for k in range(r + 1, 3):
                M[j, k] -= fac * M[r, k]
            e[j] -= fac * e[r]
    for r in range(2, -1, -1):
        acc = e[r]
        for k in range(r + 1, 3):
            acc -= M[r, k] * dy[IV + k]
        dy[IV + r] = acc / M[r, r]
    for j in range(3):
        dy[IQ + j] = v[j]
    dy[IPAY] = rate
    dy[IMOB] = m_rate


@jitable
def jacobian(y, xc, f0, Jm, cols, a, ws):
    """Jm (NY, NY): the finite-difference Jacobian of hydraulic_rhs at y in the columns with
    cols[j] > 0 (zero elsewhere); f0 = hydraulic_rhs(y), whose rigid part (saved by that call)
    the pressure columns reuse, so they are taken first."""
    yp, fp, aux = ws.yp, ws.fp, ws.aux2
    for j in range(NY):
        yp[j] = y[j]
        for i in range(NY):
            Jm[i, j] = 0.0
    warm = ws.warm[0]
    for sweep in range(2):  # the pressures (rigid part reused), then every other column
        for j in range(NY):
            pressure = IPC <= j < IX
            if cols[j] <= 0 or pressure != (sweep == 0):
                continue
            scale = 1e6 if pressure else 1.0  # pressures [Pa] against rates [rad/s]
            h = 1e-7 * (abs(y[j]) + scale)
            yp[j] = y[j] + h
            ws.warm[0] = warm
            ws.reuse[0] = 1.0 if pressure else 0.0
            hydraulic_rhs(yp, xc, fp, aux, a, ws)
            ws.reuse[0] = 0.0
            for i in range(NY):
                Jm[i, j] = (fp[i] - f0[i]) / h
            yp[j] = y[j]
    ws.warm[0] = warm


@jitable
def lu_factor(W, piv):
    """LU with partial pivoting of W (n, n) in place; piv (n,) the row order."""
    n = W.shape[0]
    for i in range(n):
        piv[i] = i
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(W[i, k]) > abs(W[p, k]):
                p = i
        if p != k:
            for j in range(n):
                W[k, j], W[p, j] = W[p, j], W[k, j]
            piv[k], piv[p] = piv[p], piv[k]
        for i in range(k + 1, n):
            W[i, k] /= W[k, k]
            f = W[i, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    W[i, j] -= f * W[k, j]


@jitable
def lu_solve(W, piv, r, out):
    """out = W^-1 r for W factored by lu_factor."""
    n = W.shape[0]
    for i in range(n):
        out[i] = r[piv[i]]
    for i in range(n):
        for j in range(i):
            out[i] -= W[i, j] * out[j]
    for i in range(n - 1, -1, -1):
        for j in range(i + 1, n):
            out[i] -= W[i, j] * out[j]
        out[i] /= W[i, i]


@jitable
def ros2_step(y, xc, i_next, h, f0, a, ws):
    """y advanced by one ROS2 step of h [s] in place, from f0 = hydraulic_rhs(y, xc); the second
    stage (at the end of the step) runs under xc held (a.hold) or under the command of sample
    i_next at the stage's state (a continuous controller).

    The Jacobian has columns only for the stiff block S = (qd, p) (a.cols), so W = I - gamma h J
    is solved by blocks: k_S from the 9 x 9 system, the other components explicitly."""
    Jm, W, piv, k1, k2, y1, f1, r = ws.J, ws.W, ws.piv, ws.k1, ws.k2, ws.y1, ws.f1, ws.r
    xc2 = ws.xc2
    g = GAMMA * h
    # W (and its LU) is kept while the state stays at the same corners of the laws (checks,
    # reliefs, spool edges, the friction's stiff band, saturation: ws.regime at y), for at most
    # JACOBIAN_REUSE steps of about the same h: a W-method is second order for any W, and the stiff
    # rates change little within one regime
    jr = ws.jrec
    base = ws.regime[0]  # set by the evaluation of f0 at y
    if not (base == jr[0] and jr[1] < JACOBIAN_REUSE and abs(h - jr[2]) <= 1e-3 * h):
        jacobian(y, xc, f0, Jm, a.cols, a, ws)
        for i in range(NS):
            for j in range(NS):
                W[i, j] = -g * Jm[IV + i, IV + j]
            W[i, i] += 1.0
        lu_factor(W, piv)
        jr[0], jr[1], jr[2] = base, 0.0, h
    jr[1] += 1.0
    g = (
        GAMMA * jr[2]
    )  # the W in use: I - gamma h' J with h' within 0.1 % of h (any W keeps order 2)
    block_solve(W, piv, Jm, g, f0, k1, ws.kS)
    for i in range(NY):
        y1[i] = y[i] + h * k1[i]
    off = a.off
    st = cylinder_state(y1[IQ] + off[0], y1[IQ + 1] + off[1], y1[IQ + 2] + off[2], a.geo)
    if a.hold:
        for c in range(3):
            xc2[c] = xc[c]
    else:
        command(i_next, y1, st, xc2, a)
    if a.loads:  # the load at the step's end
        ws.fl[0], ws.fl[1] = a.FL[i_next - 1, 2, 0], a.FL[i_next - 1, 2, 1]
    rhs_at(y1, st, xc2, f1, ws.aux2, a, ws)
    for i in range(NY):
        r[i] = f1[i] - 2.0 * k1[i]
    block_solve(W, piv, Jm, g, r, k2, ws.kS)
    for i in range(NY):
        y[i] += h * (1.5 * k1[i] + 0.5 * k2[i])
    pv = a.G[G_PVAP]
    for c in range(3):  # the bounds the rates keep, against the step's overshoot
        y[IPC + c] = max(y[IPC + c], pv)
        y[IPR + c] = max(y[IPR + c], pv)
        y[IX + c] = min(max(y[IX + c], -1.0), 1.0)


@jitable
def block_solve(W, piv, Jm, g, rhs, out, kS):
    """out = (I - g J)^-1 rhs for J nonzero only in the columns of S = [IV, IV + NS), with W the
    factored I - g J_SS."""
    lu_solve(W, piv, rhs[IV : IV + NS], kS)
    for i in range(NY):
        if IV <= i < IV + NS:  # S itself: kS below
            continue
        acc = 0.0
        for j in range(NS):
            acc += Jm[i, IV + j] * kS[j]
        out[i] = rhs[i] + g * acc
    for j in range(NS):
        out[IV + j] = kS[j]


@jitable
def servo_law(y, qr, qdr, ql, qdl, out, a):
    """The valve servo's spool commands out (3,) [-1, 1] at the state y for the reference
    (qr, qdr) now and (ql, qdl) one spool time constant ahead (rows of 3 [rad, rad/s]).

    Per cylinder: the velocity command v = sdot_ref(t + tau) + kp (s_ref - s) [m/s] (position
    loop, with the spool's lag led by tau); the flow it needs, A v (the cap area extending, the
    rod area retracting), as a share of what the fully open inlet passes at the LS margin gives
    the spool opening x_d (the overlap compensated through the opening table); plus kv (v -
    sdot) (velocity loop); the command is x_d + kx (x_d - x) on the measured spool x, which
    shortens the spool's lag to tau / (1 + kx) and crosses the overlap faster."""
    off, geo = a.off, a.geo
    s = cylinder_state(y[0] + off[0], y[1] + off[1], y[2] + off[2], geo)
    sr = cylinder_state(qr[0] + off[0], qr[1] + off[1], qr[2] + off[2], geo)
    sl = cylinder_state(ql[0] + off[0], ql[1] + off[1], ql[2] + off[2], geo)
    servo_states(y, s, (sr[0], sr[1], sr[2]), (sl[3], sl[4], sl[5]), qdl, out, a)


@jitable
def servo_states(y, s, sr, arm_l, qdl, out, a):
    """servo_law from the cylinder states: s (6,) at y (lengths [m], arms [m/rad]), sr (3,) the
    reference's lengths now [m], arm_l (3,) its arms one spool time constant ahead [m/rad]."""
    G, C, TP, TF, TN = a.G, a.C, a.TP, a.TF, a.TN
    full = math.sqrt(2.0 * G[G_MARGIN] / G[G_RHO])
    for c in range(3):
        vff = arm_l[c] * qdl[c]
        vcmd = vff + C[c, C_KP] * (sr[c] - s[c])
        sd = s[3 + c] * y[IV + c]
        x = 0.0
        # the overlap is stepped over in full only beyond SERVO_DEADBAND_VELOCITY, so that the
        # command stays continuous through v = 0 (a jump there made the spool chatter)
        ramp = min(abs(vcmd) / SERVO_DEADBAND_VELOCITY, 1.0)
        if vcmd > 0.0:
            share = C[c, C_AC] * vcmd / (C[c, C_CD] * C[c, C_APA] * full)
            x = ramp * opening_inverse(min(share, 1.0), TP, TF, TN, c)
        elif vcmd < 0.0:
            share = -C[c, C_AR] * vcmd / (C[c, C_CD] * C[c, C_APB] * full)
            x = -ramp * opening_inverse(min(share, 1.0), TP, TF, TN, c)
        x += C[c, C_KV] * (vcmd - sd)
        x += C[c, C_KX] * (x - y[IX + c])  # on the measured spool: its lag shortened
        out[c] = min(max(x, -1.0), 1.0)


@jitable
def command(i, y, st, out, a):
    """The spool commands at sample i for the state y (st: its cylinder_state): zero (a.mode 0), the valve servo (1) or
    the log sampled on the grid (2)."""
    N = a.T.shape[0]
    if a.mode == 1:  # the reference's cylinder states from a.SR (reference_states)
        ii = min(i, N - 1)
        SR = a.SR
        for c in range(3):  # one spool time constant ahead, per cylinder
            il = min(ii + int(a.C[c, C_LEAD]), N - 1)
            a.ql[c] = SR[il, 3 + c]  # the arm there
            a.qdl[c] = a.qdref[il, c]
        arm_l = (a.ql[0], a.ql[1], a.ql[2])
        servo_states(y, st, (SR[ii, 0], SR[ii, 1], SR[ii, 2]), arm_l, a.qdl, out, a)
    elif a.mode == 2:
        ii = min(i, N - 1)
        for c in range(3):
            out[c] = a.U[ii, c]
    else:
        for c in range(3):
            out[c] = 0.0


@jitable
def count(i, y, f0, aux, a, st):
    """Sample i's part of the outcome statistics st (backhoe.sim.recording.stats_layout(3)), as
    backhoe.sim.result.outcomes_of computes them from the recorded arrays
    (backhoe.sim.hydraulic.hydraulic_result): a non-finite output, the tracking error (with
    a.track), the joints past their stroke ranges, and where a relief acted
    (backhoe.sim.hydraulic.relief_acted: a port relief passed flow, or the pump was at its
    cut-off or main relief while the cylinder's fed chamber carried the highest load)."""
    fin = math.isfinite(aux[A_SFX]) and math.isfinite(aux[A_SFY])
    for j in range(3):  # q, qd and the pressures are finite (sample checks them)
        fin = fin and math.isfinite(f0[IV + j]) and math.isfinite(aux[A_TAU + j])
        fin = fin and math.isfinite(aux[A_F + j])
    if not fin:
        st[S_NONFIN] += 1.0
    bad = False
    for j in range(3):
        if a.track:
            e = abs(a.qref[i, j] - y[IQ + j])
            if e > st[S_ERR + j] or st[S_ERR + j] != st[S_ERR + j]:  # np.fmax
                st[S_ERR + j] = e
            if not (e <= a.tol):
                bad = True
        if y[IQ + j] > a.hi[j] or y[IQ + j] < a.lo[j]:
            st[S_STOPS + j] += 1.0
    if bad and st[S_FIRST] < 0.0:
        st[S_FIRST] = i
    G = a.G
    pump = aux[A_PP] > G[G_PMAX] - G[G_BAND] or aux[A_MAIN] > 1e-9
    top, nan = -math.inf, False  # the highest fed chamber pressure (np.max: NaN propagates)
    fed = (-math.inf, -math.inf, -math.inf)
    if pump:
        fed = (fed_pressure(y, 0), fed_pressure(y, 1), fed_pressure(y, 2))
        for c in range(3):
            nan = nan or fed[c] != fed[c]
            top = max(top, fed[c])
    for c in range(3):
        acted = aux[A_RELIEF + c] > 1e-9
        if pump and not nan and y[IX + c] != 0.0 and fed[c] >= top - 1.0:
            acted = True
        if acted:
            st[S_FORCES + c] += 1.0


@jitable
def fed_pressure(y, c):
    """The pressure [Pa] of the chamber spool c feeds at y (cap when x > 0, else rod), -inf
    when the spool is closed."""
    x = y[IX + c]
    if x == 0.0:
        return -math.inf
    return y[IPC + c] if x > 0 else y[IPR + c]


@jitable
def sample(i, a, out, ws):
    """Record sample i of the rollout (into row i of each output in `out`, or its one row when
    it has one: an output left out of the recording) and its outcome statistics (out.ST), and
    step to i + 1; False when the state is not finite."""
    y, f0, aux, xc = ws.y, ws.f0, ws.aux, ws.xc
    for j in range(IX):
        if not math.isfinite(y[j]):
            return False
    off = a.off
    st = cylinder_state(y[IQ] + off[0], y[IQ + 1] + off[1], y[IQ + 2] + off[2], a.geo)
    if a.mode != 3:  # mode 3: the caller wrote xc (a Python controller)
        command(i, y, st, xc, a)
    if a.loads:  # the load at the step's start (RK4's stage 1 in the torque kernel)
        ws.fl[0], ws.fl[1] = a.FL[i, 0, 0], a.FL[i, 0, 1]
    rhs_at(y, st, xc, f0, aux, a, ws)
    r = min(i, out.Y.shape[0] - 1)
    for j in range(NY):
        out.Y[r, j] = y[j]
    r = min(i, out.QDD.shape[0] - 1)
    for j in range(3):
        out.QDD[r, j] = f0[IV + j]
    r = min(i, out.XC.shape[0] - 1)
    for j in range(3):
        out.XC[r, j] = xc[j]
    r = min(i, out.AUX.shape[0] - 1)
    for j in range(NAUX):
        out.AUX[r, j] = aux[j]
    count(i, y, f0, aux, a, out.ST)
    N = a.T.shape[0]
    if i == N - 1:
        return True
    h = a.T[i + 1] - a.T[i]
    pay0 = y[IPAY]
    ros2_step(y, xc, i + 1, h, f0, a, ws)
    if a.soil:
        new = min(y[IPAY], a.capacity)
        if math.isfinite(a.DF[i + 1]):  # a dump segment empties the bucket linearly
            if not math.isfinite(a.DF[i]):
                ws.dumped[0] = pay0  # the payload as the segment starts
            new = ws.dumped[0] * a.DF[i + 1]
        y[IPAY] = new
    return True


@jitable
def reference_states(a):
    """a.SR (N, 6): the cylinder states (lengths [m], arms [m/rad]) along the reference a.qref,
    which the valve servo reads at every stage (each cylinder's from its own joint only)."""
    off = a.off
    for i in range(a.SR.shape[0]):
        r = cylinder_state(a.qref[i, 0] + off[0], a.qref[i, 1] + off[1], a.qref[i, 2] + off[2],
                           a.geo)  # fmt: skip
        for k in range(6):
            a.SR[i, k] = r[k]


@jitable
def hydraulic_loop(a, out, ws, i0, i1):
    """Run samples i0 to i1 - 1 of one rollout over the grid a.T from ws.y; fills `out`
    (backhoe.sim.hydraulic.HydOut) and returns the sample it stopped before (i1, or the first
    one whose state is not finite)."""
    if a.mode == 1 and i0 == 0:
        reference_states(a)
    for i in range(i0, i1):
        if not sample(i, a, out, ws):
            return i
    return i1


@jitable
def evaluate(y, xc, dy, aux, Jm, cols, jac, a, ws):
    """hydraulic_rhs at y into dy and aux, and with `jac` its Jacobian in the columns `cols`
    into Jm (the implicit integrator's calls)."""
    hydraulic_rhs(y, xc, dy, aux, a, ws)
    if jac:
        jacobian(y, xc, dy, Jm, cols, a, ws)


# ---- end of the kernel body ----


def body_source() -> str:
    """The source of the kernel body (between BODY_MARKER and its end in this file)."""
    text = Path(__file__).read_text()
    return text[text.index(BODY_MARKER + "\n") : text.index("# ---- end of the kernel body")]


def constant_names() -> list[str]:
    """The module's upper-case constants the body reads (its index and parameter names)."""
    return sorted(n for n, v in globals().items() if n.isupper() and isinstance(v, int | float))
