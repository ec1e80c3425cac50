"""Independent sympy oracle for the aerodynamic generalized forces of NASA TM-100023.

Also the pitch schedule and the Newton-Euler hub loads (R.T.N. Chen 1987).

Everything geometric comes from the seed's position vectors (eqs. 2, 14, 19 and 44, as
transcribed in test/oracles/lagrange.py) by symbolic differentiation; nothing is taken from
rotor_dynamics' joint chain:

* element frame (eq. 54, B6: x_1 chordwise toward the leading edge, y_1 = span, z_1 normal):
    y_1 = u = d r / d rho (r is affine in rho),
    F-L-P, F-P-L: the lag hinge turns u about z_1, d u / d zeta = z_1 x u = -x_1, so
                  x_1 = -d u / d zeta and z_1 = x_1 x y_1;
    L-F-P:        the flap hinge turns u by -beta about x_1, d u / d beta = -x_1 x u = -z_1, so
                  z_1 = -d u / d beta and x_1 = y_1 x z_1;
* inertial velocity V = dr/dt + v_o + w x (r_H + r) (eq. 5/7, lagrange._segment_velocity), the
  air velocity w_air + Omega R lambda_i z (wind plus the induced inflow along the shaft,
  lambda_i = lambda_0 + (r/R)(lambda_s sin psi + lambda_c cos psi)), and
  u_T = (V - V_air) . x_1, u_P = (V - V_air) . z_1 (eq. 54, C11);
* phi = atan2(u_P, u_T) (eq. 49d), alpha = phi + theta + theta_t (eq. 55; F-P-L:
  phi + theta_vpo + theta_t, C18), dL, dD = 1/2 rho U^2 c c_l,d dr with U^2 = u_T^2 + u_P^2
  (eq. 49, C5), drag along the element's velocity relative to the air and lift perpendicular
  to it in the x_1-z_1 plane, lift along -z_1 at phi = 0 (eqs. 48, 50, C6-C8);
* generalized forces Q_q = sum F . d r / d q (eq. 39b-c -> 52-53, C9-C10, C14-C15), with
  d r / d q the total derivative on the pitch link for F-P-L (d theta/d beta = -K1,
  d theta/d zeta = -K2; docs/equations.md "Pitch link");
* pitch schedule C16-C17: theta(t) = theta_0 - A_1s cos psi - B_1s sin psi - K1 beta - K2 zeta
  differentiated symbolically (theta_dot, and the control part of theta_ddot);
* Newton-Euler hub loads: the inertial acceleration a = dV/dt + w x V (transport theorem in the
  hub-body frame; d v_o/dt from eq. 28), F = sum dF_aero + int (g - a) dm,
  M = sum r x dF_aero + int r x (g - a) dm about the hub centre, both segments, exact in the
  mass moments because a is affine in rho.

The airfoil coefficients c_l(alpha, M), c_d(alpha, M) are the caller's function (the airfoil
table is not what this oracle checks). Derivations are cached per sequence (lru_cache) and
lambdified with cse.
"""
from __future__ import annotations

import functools
import math
import time

import numpy as np
import sympy as sp

from . import lagrange as L

bdd, zdd = L.bdd, L.zdd
# control time histories for the pitch schedule (C16-C17)
th0, th0d, th0dd = sp.symbols("theta_0 theta_0_d theta_0_dd", real=True)
A1s, A1sd, A1sdd = sp.symbols("A_1s A_1s_d A_1s_dd", real=True)
B1s, B1sd, B1sdd = sp.symbols("B_1s B_1s_d B_1s_dd", real=True)
K1s, K2s = sp.symbols("K_1 K_2", real=True)

DERIVATION_TIMES: dict[str, float] = {}


def _dvec(v, q):
    return sp.Matrix([sp.diff(c, q) for c in v])


@functools.lru_cache(maxsize=None)
def _derive(seq):
    """Lambdified geometry, velocities, accelerations and Jacobians for one sequence."""
    t0 = time.perf_counter()
    out = {}
    segs = []
    for name, r in (("outer", L.position_outer(seq)), ("inner", L.position_inner(seq))):
        h, u = L._affine_split(r)
        V0, V1 = L._segment_velocity(h, u)
        A0 = L.Dt_vec(V0) + L.W.cross(V0)   # inertial acceleration, transport theorem
        A1 = L.Dt_vec(V1) + L.W.cross(V1)
        jac = {}
        for qn, qq in (("beta", L.b), ("zeta", L.z), ("theta", L.th)):
            jac[qn] = (_dvec(h, qq), _dvec(u, qq))
        segs.append((name, h, u, V0, V1, A0, A1, jac))
    name, h, u, V0, V1, A0, A1, jac = segs[0]
    if seq == "LFP":
        z1 = -_dvec(u, L.b)
        x1 = u.cross(z1)
    else:
        x1 = -_dvec(u, L.z)
        z1 = x1.cross(u)
    args = L._ARGS_STATE
    lam = lambda expr: sp.lambdify(args, expr, modules="math", cse=True)  # noqa: E731
    out["frame"] = lam([list(x1), list(u), list(z1)])
    out["outer_hu"] = lam([list(h), list(u)])
    out["outer_V"] = lam([list(V0), list(V1)])
    out["outer_jac"] = lam([[list(jac[q][0]), list(jac[q][1])] for q in ("beta", "zeta", "theta")])
    acc_args = args + (bdd, zdd)
    for name, h, u, V0, V1, A0, A1, jac in segs:
        out[name + "_acc"] = sp.lambdify(acc_args, [list(h), list(u), list(A0), list(A1)],
                                         modules="math", cse=True)
    DERIVATION_TIMES[seq] = time.perf_counter() - t0
    return out


@functools.lru_cache(maxsize=None)
def _pitch_schedule():
    """theta, theta_dot and theta_ddot (at beta_dd = zeta_dd = 0) of C16-C17, lambdified."""
    rates = {th0: th0d, th0d: th0dd, A1s: A1sd, A1sd: A1sdd, B1s: B1sd, B1sd: B1sdd,
             L.psi: L.Om, L.Om: L.Omd, L.b: L.bd, L.z: L.zd, L.bd: bdd, L.zd: zdd}

    def dt(e):
        return sum(sp.diff(e, k) * v for k, v in rates.items() if k in e.free_symbols)

    theta = th0 - A1s * sp.cos(L.psi) - B1s * sp.sin(L.psi) - K1s * L.b - K2s * L.z   # C16
    theta_d = dt(theta)                                                              # C17
    theta_dd_c = dt(theta_d).subs({bdd: 0, zdd: 0})
    args = (th0, th0d, th0dd, A1s, A1sd, A1sdd, B1s, B1sd, B1sdd, L.psi, L.Om, L.Omd,
            L.b, L.z, L.bd, L.zd, K1s, K2s)
    return sp.lambdify(args, [theta, theta_d, theta_dd_c], modules="math", cse=True), args


def pitch(controls, rates, accels, psi, Omega, Omega_d, beta, zeta, beta_d, zeta_d, K1, K2):
    """(theta, theta_dot, theta_ddot_c) of C16-C17 (without theta_vpo) for one blade.

    controls = (theta_0, A_1s, B_1s), rates and accels their first and second time derivatives.
    """
    f, _ = _pitch_schedule()
    return tuple(float(x) for x in f(controls[0], rates[0], accels[0], controls[1], rates[1],
                                     accels[1], controls[2], rates[2], accels[2], psi, Omega,
                                     Omega_d, beta, zeta, beta_d, zeta_d, K1, K2))


def _total_jacobians(seq, Jraw, K1, K2):
    """Return d r/d beta, d r/d zeta on the pitch link: J_q + (d theta/d q) J_theta (F-P-L)."""
    Jb, Jz, Jt = (np.array(Jraw[i]) for i in range(3))
    if seq == "FPL":
        return Jb - K1 * Jt, Jz - K2 * Jt
    return Jb, Jz


def aero_loads(sequence, p, s, st, air, coefficients):
    """Element forces and generalized forces of one blade.

    p: blade constants as in INTERFACE.md; s: state as in INTERFACE.md, with s["theta"] the
    pitch-bearing angle of eq. 14 (theta - theta_vpo, C16) for F-P-L and s["theta_blade"]
    the blade pitch added to phi for L-F-P and F-L-P (eq. 55); s["theta_vpo"] (F-P-L, C18),
    s["wind"] (air velocity, hub-body), s["lam"] = (lambda_0, lambda_s, lambda_c).
    st: stations dict(rho, r, width, lifting, twist); air: dict(rho, chord, sound, R).
    coefficients(alpha, mach) -> (c_l, c_d) arrays.

    Returns dict(force (n, 3), pos (n, 3), alpha, mach, uT, uP, phi, dL, dD (n,), Q (2,)).
    """
    seq = L._seq(sequence)
    d = _derive(seq)
    args = L._num_args(p, s, s.get("theta_dd", 0.0))
    x1, _, z1 = (np.array(v) for v in d["frame"](*args))
    h, u = (np.array(v) for v in d["outer_hu"](*args))
    V0, V1 = (np.array(v) for v in d["outer_V"](*args))
    rho = np.asarray(st["rho"], float)
    Om = float(s["Omega"])
    OmR = max(abs(Om) * air["R"], 1e-6)
    lam0, lams, lamc = s["lam"]
    psi = float(s["psi"])
    lam_i = lam0 + np.asarray(st["r"]) / air["R"] * (lams * math.sin(psi) + lamc * math.cos(psi))
    shaft = np.array([0.0, 0.0, 1.0])
    V_air = np.asarray(s["wind"], float)[None, :] + (OmR * lam_i)[:, None] * shaft
    rel = V0[None, :] + rho[:, None] * V1[None, :] - V_air
    uT, uP = rel @ x1, rel @ z1
    U = np.hypot(uT, uP)
    phi = np.arctan2(uP, uT)
    pitch_term = s["theta_vpo"] if seq == "FPL" else s["theta_blade"]
    alpha = phi + pitch_term + np.asarray(st["twist"], float)
    mach = U / air["sound"]
    cl, cd = coefficients(alpha, mach)
    q = 0.5 * air["rho"] * U * U * air["chord"] * np.asarray(st["width"], float)
    dL = q * cl * np.asarray(st["lifting"], float)
    dD = q * cd
    # unit vectors in the x_1-z_1 plane: along the velocity relative to the air, and the lift
    # direction (perpendicular, -z_1 at phi = 0)
    e_v = np.cos(phi)[:, None] * x1 + np.sin(phi)[:, None] * z1
    e_l = np.sin(phi)[:, None] * x1 - np.cos(phi)[:, None] * z1
    force = -dD[:, None] * e_v + dL[:, None] * e_l
    pos = h[None, :] + rho[:, None] * u[None, :]
    Jraw = d["outer_jac"](*args)
    (Jb0, Jb1), (Jz0, Jz1) = _total_jacobians(seq, Jraw, float(s.get("K1", 0.0)),
                                              float(s.get("K2", 0.0)))
    Qb = float(np.sum(force @ Jb0 + rho * (force @ Jb1)))
    Qz = float(np.sum(force @ Jz0 + rho * (force @ Jz1)))
    return dict(force=force, pos=pos, alpha=alpha, mach=mach, uT=uT, uP=uP, phi=phi, dL=dL,
                dD=dD, Q=np.array([Qb, Qz]))


def hub_loads(sequence, p, s, accel, aero_force, aero_pos):
    """Newton-Euler force and moment of one blade on the hub, about the hub centre.

    accel = (beta_dd, zeta_dd); for F-P-L theta_dd = theta_dd_c - K1 beta_dd - K2 zeta_dd.
    aero_force, aero_pos: element forces and positions (n, 3). Gravity s["g"] per unit mass.
    """
    seq = L._seq(sequence)
    d = _derive(seq)
    b_dd, z_dd = (float(a) for a in accel)
    th_dd = 0.0
    if seq == "FPL":
        th_dd = float(s.get("theta_dd_c", 0.0)) - float(s.get("K1", 0.0)) * b_dd \
            - float(s.get("K2", 0.0)) * z_dd
    args = L._num_args(p, s, th_dd) + (b_dd, z_dd)
    g = np.asarray(s.get("g", (0.0, 0.0, 0.0)), float)
    F = aero_force.sum(0)
    M = np.cross(aero_pos, aero_force).sum(0)
    for name, (m0, m1, m2) in (("outer", ("m", "M", "I")), ("inner", ("m_de", "M_de", "I_de"))):
        m0, m1, m2 = (float(p.get(k, 0.0)) for k in (m0, m1, m2))
        h, u, A0, A1 = (np.array(v, float) for v in d[name + "_acc"](*args))
        X0, X1 = g - A0, -A1                      # g - a = X0 + rho X1
        F = F + m0 * X0 + m1 * X1
        M = M + m0 * np.cross(h, X0) + m1 * (np.cross(h, X1) + np.cross(u, X0)) \
            + m2 * np.cross(u, X1)
    return F, M


def derive_all():
    """Derive every sequence and the pitch schedule; returns {seq: seconds}."""
    for sq in L.SEQUENCES:
        _derive(sq)
    _pitch_schedule()
    return dict(DERIVATION_TIMES)
