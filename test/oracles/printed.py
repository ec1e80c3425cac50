"""Test oracle: the flap-lag equations of NASA TM-100023 (R.T.N. Chen, 1987) AS PRINTED.

Interface: see INTERFACE.md in this directory::

    accelerations(sequence, p, s) -> (beta_ddot, zeta_ddot)

Transcription rules
-------------------
* Every term group carries the equation number and (a compact form of) the printed line.
* ``# OCR:``      the printed text is OCR / layout damage (DESIGN.md section 7, or an obvious
                  garble, e.g. a dimensionally impossible term); the intended term is coded.
* ``# SUSPECT:``  looks like a genuine sign/factor error; coded AS PRINTED.  The fix is applied
                  only with ``corrected=True`` and is documented in docs/errata.md.
* ``corrected=True`` applies exactly the errata of docs/errata.md (rows E1..En, referenced in
  the code as ``_fix('En', printed, corrected)``).

Symbols: sb = sin(beta), cb = cos(beta), sz/cz for zeta, sp/cp for psi, st/ct for theta,
s_ = sin(psi - zeta), c_ = cos(psi - zeta) (L-F-P).  Rates p, q, r; pd, qd, rd their
derivatives; W = Omega, Wd = Omega_dot.  Inertias: for L-F-P  m, M, I = m_beta, M_beta, I_beta
and e = e_zeta; for F-P-L / F-L-P m, M, I = m_zeta, M_zeta, I_zeta and e = e_beta.
"""
from __future__ import annotations

from math import cos, sin, tan

import numpy as np

__all__ = [
    "accelerations",
    "lfp_colocated_33_34",
    "flp_no_aircraft_35_36",
    "flap_only_37",
    "beta_ddot_lag_locked",
    "ERRATA",
]

# Errata applied with corrected=True (keys referenced in docs/errata.md).
ERRATA: dict[str, str] = {
    # eq. 32 (F-L-P flap)
    "E1": "eq. 32: cos b (M cos z - De m) a_z  ->  cos b (M cos z + De m) a_z",
    "E2": "eq. 32: 1st p_dot/q_dot line, -(p^2+q^2) cos b  ->  +(p^2+q^2) cos b",
    "E3": "eq. 32: 1st r_dot line, -(p_dot+qr) cos b  ->  +(p_dot+qr) cos b",
    "E4": "eq. 32: 1st (q^2+r^2) line, +(q_dot-pr) cos b  ->  -(q_dot-pr) cos b",
    "E5": "eq. 32: 2 Omega{}: [-M De cos b + I cos z cos b]  ->  [+M De cos b + I cos z cos b]",
    "E6": ("eq. 32: 2 Omega{}: -(p cps cb - q sps cb - r sb)[m De(..)+..]  ->  "
           "+(p cps cb - q sps cb + r sb)[..]"),
    "E7": "eq. 32: -2 zeta_dot{}: (M De - I cos z)  ->  -(M De + I cos z)",
    "E8": "eq. 32: -2 zeta_dot{}: M De (1 - 2 cos^2 b)  ->  M De",
    "E9": "eq. 32: +2 beta_dot (q cps + p sps)(M cos z + m De) De sin 2b  ->  (deleted)",
    # eq. 30 (F-P-L flap)
    "E10": "eq. 30: a_z[-m De cos b + ..]  ->  a_z[+m De cos b + ..]",
    "E11": "eq. 30: 1st p_dot/q_dot line, -(p^2+q^2) cos b  ->  +(p^2+q^2) cos b",
    "E12": "eq. 30: 1st r_dot line, -(p_dot+qr) cos b  ->  +(p_dot+qr) cos b",
    "E13": "eq. 30: 1st (q^2+r^2) line, +(q_dot-pr) cos b  ->  -(q_dot-pr) cos b",
    "E14": ("eq. 30: -2 Omega{}: +(p cps cb - q sps cb - r sb)[m De(..)+..]  ->  "
            "-(p cps cb - q sps cb + r sb)[..]"),
    "E15": ("eq. 30: -2 Omega{}: cos th sin z (p sps + q cps)[-M De cos b + ..]  ->  "
            "[+M De cos b + ..]"),
    "E16": ("eq. 30: -2 zeta_dot{}: (q sps cb - p cps cb) cos th cos z (M De - I cos z)  ->  "
            "(..)(-M De - I cos z)"),
    "E17": "eq. 30: -2 zeta_dot{}: M De sin z (1 - 2 cos^2 b)  ->  M De sin z",
    "E18": ("eq. 30: -2 beta_dot (q cps + p sps)"
            "[2 M De sin th sin z cos^2 b - 2 De sb cb (M cos z + m De)]  ->  (deleted)"),
    "E19": ("eq. 30: -2 theta_dot{}: (q sps cb - p cps cb) sin th sin z (-M De + I cos z)  ->  "
            "(+M De + I cos z)"),
    "E20": ("eq. 30: -2 theta_dot{}: (q cps + p sps) sin z cos th (2 M De sb cb - I sin z sin th)"
            "  ->  (- I sin z sin th)"),
    "E21": ("eq. 30: -2 Omega{}: -sin th sin z cb M De(-p cps sb + q sps sb - r cb)  ->  "
            "+sin th sin z cb M De(-p cps sb + q sps sb + r cb)"),
    "E22": "eq. 30: -2 zeta_dot{}: + 2 M De sin b cos b cos z sin th  ->  (deleted)",
}


class _V:
    """Plain scalar namespace of all inputs."""


def _unpack(p: dict, s: dict) -> _V:
    v = _V()
    v.e = float(p["e"])
    v.de = float(p["de"])
    v.m = float(p["m"])
    v.M = float(p["M"])
    v.I = float(p["I"])
    v.m_de = float(p.get("m_de", 0.0))
    v.M_de = float(p.get("M_de", 0.0))
    v.I_de = float(p.get("I_de", 0.0))
    v.Kb = float(p.get("K_beta", 0.0))
    v.Kz = float(p.get("K_zeta", 0.0))
    v.Cb = float(p.get("C_beta", 0.0))
    v.Cz = float(p.get("C_zeta", 0.0))
    v.b = float(s["beta"])
    v.z = float(s["zeta"])
    v.bd = float(s["beta_d"])
    v.zd = float(s["zeta_d"])
    v.psi = float(s["psi"])
    v.W = float(s["Omega"])
    v.Wd = float(s["Omega_d"])
    v.th = float(s.get("theta", 0.0))
    v.thd = float(s.get("theta_d", 0.0))
    v.thdd_c = float(s.get("theta_dd_c", 0.0))
    v.K1 = float(s.get("K1", 0.0))
    v.K2 = float(s.get("K2", 0.0))
    v.ax, v.ay, v.az = (float(x) for x in s["a"])
    v.p, v.q, v.r = (float(x) for x in s["w"])
    v.pd, v.qd, v.rd = (float(x) for x in s["w_d"])
    v.lx, v.ly, v.lz = (float(x) for x in s["l"])
    v.gx, v.gy, v.gz = (float(x) for x in s["g"])  # = g*A1, g*A2, g*A3 (eqs. 41-42)
    qe = s.get("Q_extra", (0.0, 0.0))
    v.Qb_x, v.Qz_x = float(qe[0]), float(qe[1])
    v.sb, v.cb = sin(v.b), cos(v.b)
    v.sz, v.cz = sin(v.z), cos(v.z)
    v.sp, v.cp = sin(v.psi), cos(v.psi)
    v.st, v.ct = sin(v.th), cos(v.th)
    v.s_, v.c_ = sin(v.psi - v.z), cos(v.psi - v.z)
    return v


def _fix(key: str, printed, corrected_value, corrected):
    """Return the corrected value of erratum `key` when corrected=True, else the printed one.

    Also corrected when `corrected` is a collection of erratum keys containing `key` (a diagnostic
    use).
    """
    if corrected is True:
        return corrected_value
    if corrected is False or corrected is None:
        return printed
    return corrected_value if key in corrected else printed


def _springs(v: _V):
    # eq. 56a-d: Q_zeta,S = -K_zeta zeta, Q_beta,S = -K_beta beta, Q_zeta,D = -C_zeta zeta_dot,
    #            Q_beta,D = -C_beta beta_dot
    Qb = -v.Kb * v.b - v.Cb * v.bd
    Qz = -v.Kz * v.z - v.Cz * v.zd
    return Qb, Qz


# ---------------------------------------------------------------------------------------------
# L-F-P
# ---------------------------------------------------------------------------------------------
def _lfp_Q(v: _V, corrected: bool):
    """Generalized forces for L-F-P: gravity (C3) + springs/dampers (56) + Q_extra."""
    s_, c_, sb, cb = v.s_, v.c_, v.sb, v.cb
    # eq. C3: Q_beta,G = g M_beta {[A1 cos(psi-zeta) - A2 sin(psi-zeta)] sin(beta) - A3 cos(beta)}
    QbG = v.M * ((v.gx * c_ - v.gy * s_) * sb - v.gz * cb)
    # eq. C3: Q_tau,G = -g (De m_beta + M_beta cos(beta) + M_De)
    #           [A1 sin(psi-zeta) + A2 cos(psi-zeta)]
    # OCR: Q_tau,G is Q_zeta,G
    QzG = -(v.de * v.m + v.M * cb + v.M_de) * (v.gx * s_ + v.gy * c_)
    Qbs, Qzs = _springs(v)
    return QbG + Qbs + v.Qb_x, QzG + Qzs + v.Qz_x


def _lfp_offset_brace(v: _V):
    """Return the brace multiplying (De m_beta + M_beta cos beta) in eq. 26.

    Without the De[...] line, i.e. also the brace multiplying M_De in eq. A2 (same printed lines).
    """
    p, q, r, pd, qd, rd = v.p, v.q, v.r, v.pd, v.qd, v.rd
    s_, c_, sp, cp, sz, cz = v.s_, v.c_, v.sp, v.cp, v.sz, v.cz
    # eq. 26 / A2:  a_x sin(psi-zeta) + a_y cos(psi-zeta)
    t = v.ax * s_ + v.ay * c_
    # eq. 26 / A2:  + e[(Omega_dot - r_dot) cos(zeta) - (Omega - r)^2 sin(zeta)
    #                 - pq cos(2psi - zeta)
    #               - p^2 sin(psi) cos(psi-zeta) + q^2 cos(psi) sin(psi-zeta)]
    # OCR: bare e is e_zeta
    t += v.e * ((v.Wd - rd) * cz - (v.W - r) ** 2 * sz - p * q * cos(2 * v.psi - v.z)
                - p ** 2 * sp * c_ + q ** 2 * cp * s_)
    # eq. 26 / A2:  + L_x[(r_dot + pq) cos(psi-zeta) - (q^2 + r^2) sin(psi-zeta)]
    # OCR: \mathfrak{L}_x / \mathcal{L}_x is l_x
    t += v.lx * ((rd + p * q) * c_ - (q ** 2 + r ** 2) * s_)
    # eq. 26 / A2:  + L_y[(pq - r_dot) sin(psi-zeta) - (p^2 + r^2) cos(psi-zeta)]
    # OCR: \mathfrak{L}_y is l_y
    t += v.ly * ((p * q - rd) * s_ - (p ** 2 + r ** 2) * c_)
    # eq. 26 / A2:  - L_z[(p_dot - qr) cos(psi-zeta) - (q_dot + pr) sin(psi-zeta)]
    # OCR: \mathfrak{L}_z is l_z
    t -= v.lz * ((pd - q * r) * c_ - (qd + p * r) * s_)
    return t


def _lfp_lag_rhs(v: _V, corrected: bool, with_A2: bool = True):
    """Right-hand side of eq. 26 (+ A2 without its -I_De zeta_ddot), excluding Q."""
    p, q, r, pd, qd, rd = v.p, v.q, v.r, v.pd, v.qd, v.rd
    s_, c_, sb, cb = v.s_, v.c_, v.sb, v.cb
    de, m, M, I = v.de, v.m, v.M, v.I
    s2, c2 = sin(2 * (v.psi - v.z)), cos(2 * (v.psi - v.z))
    Izz = de ** 2 * m + 2 * de * M * cb + I * cb ** 2
    # eq. 26: = Omega_dot (De^2 m_beta + 2 De M_beta cos(beta) + I_beta cos^2(beta))
    rhs = v.Wd * Izz
    # eq. 26: + (De m_beta + M_beta cos beta){ a_x sin(psi-zeta) + a_y cos(psi-zeta) + e[...]
    #           - De[r_dot + pq cos 2(psi-zeta) + 1/2 (p^2 - q^2) sin 2(psi-zeta)]
    #           + L_x[...] + L_y[...] - L_z[...] }
    brace = _lfp_offset_brace(v)
    brace -= de * (rd + p * q * c2 + 0.5 * (p ** 2 - q ** 2) * s2)
    rhs += (de * m + M * cb) * brace
    # eq. 26: + (De M_beta + I_beta cos beta){ sin(beta)[2 beta_dot (r - Omega + zeta_dot)
    #           + (p_dot - qr) cos(psi-zeta) - (q_dot + pr) sin(psi-zeta)]
    #           - cos(beta)[r_dot + pq cos 2(psi-zeta) + 1/2 (p^2 - q^2) sin 2(psi-zeta)
    #           - 2 beta_dot [p cos(psi-zeta) - q sin(psi-zeta)]] }
    br2 = sb * (2 * v.bd * (r - v.W + v.zd) + (pd - q * r) * c_ - (qd + p * r) * s_)
    br2 -= cb * (rd + p * q * c2 + 0.5 * (p ** 2 - q ** 2) * s2
                 - 2 * v.bd * (p * c_ - q * s_))
    rhs += (de * M + I * cb) * br2
    if with_A2:
        # eq. A2: + I_De[(Omega_dot - r_dot) - 1/2 (p^2 - q^2) sin 2(psi-zeta)
        #           - pq cos 2(psi-zeta)]
        rhs += v.I_de * ((v.Wd - rd) - 0.5 * (p ** 2 - q ** 2) * s2 - p * q * c2)
        # eq. A2: + M_De{ a_x sin(psi-zeta) + a_y cos(psi-zeta) + e_zeta[...] + L_x[...] + L_y[...]
        #           - L_z[...] }     (OCR: \mathcal{L} is l)
        rhs += v.M_de * _lfp_offset_brace(v)
    return rhs, Izz


def _lfp_flap(v: _V, corrected: bool, Qb: float):
    """Eq. 27 (beta_ddot), including Q_beta1 / I_beta."""
    p, q, r, pd, qd, rd = v.p, v.q, v.r, v.pd, v.qd, v.rd
    s_, c_, sb, cb, sp, cp, sz, cz = v.s_, v.c_, v.sb, v.cb, v.sp, v.cp, v.sz, v.cz
    e, de, W, Wd, zd = v.e, v.de, v.W, v.Wd, v.zd
    Lx = v.lx - e * cp - de * c_   # [L_x - e_zeta cos psi - De cos(psi-zeta)]   (OCR: L is l)
    Ly = v.ly + e * sp + de * s_   # [L_y + e_zeta sin psi + De sin(psi-zeta)]
    # eq. 27: M_beta/I_beta { sin(beta){ a_y sin(psi-zeta) - a_x cos(psi-zeta)
    #           - e[Omega_dot sin(zeta) + (Omega^2 - 2 r Omega) cos(zeta)]      (OCR: e is e_zeta)
    #           - De[(Omega - zeta_dot)^2 - 2 r (Omega - zeta_dot)]
    #           + [L_x - e_zeta cos psi - De cos(psi-zeta)][(r_dot + pq) sin(psi-zeta)
    #             + (q^2 + r^2) cos(psi-zeta)]
    #           + [L_y + e_zeta sin psi + De sin(psi-zeta)][(r_dot - pq) cos(psi-zeta)
    #             - (p^2 + r^2) sin(psi-zeta)]
    #           - L_z[(p_dot - qr) sin(psi-zeta) + (q_dot + pr) cos(psi-zeta)] }
    A = (v.ay * s_ - v.ax * c_
         - e * (Wd * sz + (W ** 2 - 2 * r * W) * cz)
         - de * ((W - zd) ** 2 - 2 * r * (W - zd))
         + Lx * ((rd + p * q) * s_ + (q ** 2 + r ** 2) * c_)
         + Ly * ((rd - p * q) * c_ - (p ** 2 + r ** 2) * s_)
         - v.lz * ((pd - q * r) * s_ + (qd + p * r) * c_))
    # eq. 27:   + cos(beta){ a_z + 2p[Omega e_zeta cos psi + De (Omega - zeta_dot) cos(psi-zeta)]
    #           - 2q[Omega e_zeta sin psi + De (Omega - zeta_dot) sin(psi-zeta)]
    #           - (q_dot - pr)[L_x - ...] + (p_dot + qr)[L_y + ...] - (p^2 + q^2) L_z } }
    B = (v.az + 2 * p * (W * e * cp + de * (W - zd) * c_)
         - 2 * q * (W * e * sp + de * (W - zd) * s_)
         - (qd - p * r) * Lx + (pd + q * r) * Ly - (p ** 2 + q ** 2) * v.lz)
    bdd = v.M / v.I * (sb * A + cb * B)
    # eq. 27: + sin(beta){ [(p_dot - qr) sin(psi-zeta) + (q_dot + pr) cos(psi-zeta)] sin(beta)
    #           - {[p sin(psi-zeta) + q cos(psi-zeta)]^2 + [r - (Omega - zeta_dot)]^2} cos(beta) }
    bdd += sb * (((pd - q * r) * s_ + (qd + p * r) * c_) * sb
                 - ((p * s_ + q * c_) ** 2 + (r - (W - zd)) ** 2) * cb)
    # eq. 27: + cos(beta){ (p^2 + q^2) sin(beta)
    #             + { 2(Omega - zeta_dot)[p cos(psi-zeta) - q sin(psi-zeta)]
    #           + (p_dot + qr) sin(psi-zeta) + (q_dot - pr) cos(psi-zeta) } cos(beta) }
    #             + Q_beta1/I_beta
    bdd += cb * ((p ** 2 + q ** 2) * sb
                 + (2 * (W - zd) * (p * c_ - q * s_) + (pd + q * r) * s_ + (qd - p * r) * c_) * cb)
    bdd += Qb / v.I
    return bdd


def _lfp(v: _V, corrected: bool):
    Qb, Qz = _lfp_Q(v, corrected)
    rhs, Izz = _lfp_lag_rhs(v, corrected, with_A2=True)
    # eq. 26 LHS: zeta_ddot (De^2 m_beta + 2 De M_beta cos beta + I_beta cos^2 beta);
    # eq. A2: -I_De zeta_ddot moved to the left-hand side; + Q_zeta1
    zdd = (rhs + Qz) / (Izz + v.I_de)
    bdd = _lfp_flap(v, corrected, Qb)
    return bdd, zdd


# ---------------------------------------------------------------------------------------------
# F-P-L
# ---------------------------------------------------------------------------------------------
def _fpl_Q(v: _V, corrected: bool):
    sb, cb, sz, cz, sp, cp, st, ct = v.sb, v.cb, v.sz, v.cz, v.sp, v.cp, v.st, v.ct
    Mo = v.de * v.m + v.M * cz + v.M_de
    # eq. C12: Q_beta,G = g[(De m_zeta + M_zeta cos zeta + M_De) sin beta
    #                      - M_zeta sin zeta cos beta sin theta]
    #                    x (A1 cos psi - A2 sin psi)
    #                    - g[(De m_zeta + M_zeta cos zeta + M_De) cos beta
    #                      + M_zeta sin zeta sin beta sin theta] A3
    QbG = (Mo * sb - v.M * sz * cb * st) * (v.gx * cp - v.gy * sp) \
        - (Mo * cb + v.M * sz * sb * st) * v.gz
    # eq. C13: Q_zeta,G = g M_zeta{(cos beta sin zeta
    #                      - sin beta cos zeta sin theta)(A1 cos psi - A2 sin psi)
    #                    - cos theta cos zeta (A1 sin psi + A2 cos psi)
    #                      + (sin beta sin zeta + cos beta cos zeta sin theta) A3}
    QzG = v.M * ((cb * sz - sb * cz * st) * (v.gx * cp - v.gy * sp)
                 - ct * cz * (v.gx * sp + v.gy * cp) + (sb * sz + cb * cz * st) * v.gz)
    Qbs, Qzs = _springs(v)
    return QbG + Qbs + v.Qb_x, QzG + Qzs + v.Qz_x


def _fpl_lag_rhs(v: _V, corrected: bool):
    """Eq. 29 right-hand side without the beta_ddot term and without Q_zeta2.

    Returns (rhs, coefficient of beta_ddot).
    """
    p, q, r, pd, qd, rd = v.p, v.q, v.r, v.pd, v.qd, v.rd
    sb, cb, sz, cz, sp, cp, st, ct = v.sb, v.cb, v.sz, v.cz, v.sp, v.cp, v.st, v.ct
    e, de, M, I, W, Wd, bd, thd = v.e, v.de, v.M, v.I, v.W, v.Wd, v.bd, v.thd
    # eq. 29: I_zeta zeta_ddot = \dot{beta} sin(theta)(I_zeta + De M_zeta cos zeta) + ...
    # OCR: \dot{\beta} in the first term is beta_ddot (dimension: the term must be
    #      inertia x accel.)
    c_bdd = st * (I + de * M * cz)
    # eq. 29: + \dot{alpha} cos(theta)[I_zeta cos beta + M_zeta cos zeta (e_beta + De cos beta)]
    # OCR: \dot{\alpha} is Omega_dot
    rhs = Wd * ct * (I * cb + M * cz * (e + de * cb))
    # eq. 29: + 2 beta_dot theta_dot I_zeta cos(theta) sin^2(zeta)
    rhs += 2 * bd * thd * I * ct * sz ** 2
    # eq. 29: - 2 Omega beta_dot cos(theta) cos(zeta)[I_zeta (sin beta cos zeta
    #             - cos beta sin zeta sin theta)
    #           + De M_zeta sin beta]
    rhs -= 2 * W * bd * ct * cz * (I * (sb * cz - cb * sz * st) + de * M * sb)
    # eq. 29: + 2 Omega theta_dot sin(zeta) I_zeta (sin beta cos zeta
    #           - cos beta sin zeta sin theta)
    #         + theta_dot^2 I_zeta sin zeta cos zeta
    rhs += 2 * W * thd * sz * I * (sb * cz - cb * sz * st) + thd ** 2 * I * sz * cz
    # eq. 29: - beta_dot^2 sin(zeta)(I_zeta cos zeta cos^2 theta + De M_zeta)
    rhs -= bd ** 2 * sz * (I * cz * ct ** 2 + de * M)
    # eq. 29: + Omega^2 { I_zeta [1/2 sin 2zeta (sin^2 beta - cos^2 beta sin^2 theta)
    #             + cos 2zeta sin beta cos beta sin theta]
    #           + (e_beta M_zeta + De M_zeta cos beta)(sin beta cos zeta sin theta
    #             - cos beta sin zeta) }
    rhs += W ** 2 * (I * (0.5 * sin(2 * v.z) * (sb ** 2 - cb ** 2 * st ** 2)
                          + cos(2 * v.z) * sb * cb * st)
                     + (e * M + de * M * cb) * (sb * cz * st - cb * sz))
    # eq. 29: + M_zeta[ a_x (cos zeta sin psi cos theta + cos zeta cos psi sin theta sin beta
    #             - sin zeta cos psi cos beta)
    #           + a_y (cos zeta cos psi cos theta - cos zeta sin psi sin theta sin beta
    #             + sin zeta sin psi cos beta)
    #           - a_z (cos zeta sin theta cos beta + sin zeta sin beta) ]
    rhs += M * (v.ax * (cz * sp * ct + cz * cp * st * sb - sz * cp * cb)
                + v.ay * (cz * cp * ct - cz * sp * st * sb + sz * sp * cb)
                - v.az * (cz * st * cb + sz * sb))
    # recurring rate combinations:
    #   P1 = (q sin psi cos beta - p cos psi cos beta - r sin beta)
    #   P2 = (q sin psi sin beta - p cos psi sin beta + r cos beta)
    #   P3 = (q cos psi + p sin psi)
    P1 = q * sp * cb - p * cp * cb - r * sb
    P2 = q * sp * sb - p * cp * sb + r * cb
    P3 = q * cp + p * sp
    # eq. 29: + 2 theta_dot I_zeta { sin zeta cos zeta (q sin psi cos beta - p cos psi cos beta
    #             - r sin beta)
    #           + sin^2 zeta [ sin theta (q sin psi sin beta - p cos psi sin beta + r cos beta)
    #           - cos theta (q cos psi + p sin psi) ] }
    rhs += 2 * thd * I * (sz * cz * P1 + sz ** 2 * (st * P2 - ct * P3))
    # eq. 29: + 2 beta_dot
    #             [ (I_zeta cos zeta cos^2 theta + De M_zeta) sin zeta (q cos psi + p sin psi)
    #           - (I_zeta cos zeta + De M_zeta) cos zeta cos theta (q sin psi cos beta
    #             - p cos psi cos beta - r sin beta)
    #           - I_zeta cos theta sin theta cos zeta sin zeta (q sin psi sin beta
    #             - p cos psi sin beta + r cos beta) ]
    rhs += 2 * bd * ((I * cz * ct ** 2 + de * M) * sz * P3
                     - (I * cz + de * M) * cz * ct * P1
                     - I * ct * st * cz * sz * P2)
    # eq. 29: + 2 Omega { [(e_beta M_zeta + De M_zeta cos beta)
    #             + I_zeta (cos beta cos zeta + sin beta sin zeta sin theta)]
    #           x [ sin theta cos zeta (q sin psi cos beta - ...)
    #             + sin zeta (q sin psi sin beta - ...) ]
    #           - I_zeta cos theta sin zeta [ (sin theta cos zeta cos beta
    #             + sin zeta sin beta)(q cos psi + p sin psi)
    #           + r cos zeta cos theta ] }
    rhs += 2 * W * (((e * M + de * M * cb) + I * (cb * cz + sb * sz * st))
                    * (st * cz * P1 + sz * P2)
                    - I * ct * sz * ((st * cz * cb + sz * sb) * P3 + r * cz * ct))
    Rb = e + de * cb
    # eq. 29: + { M_zeta [-\dot{alpha}_x + (e_beta + De cos beta) cos psi]
    #           + I_zeta [sin psi cos theta sin zeta
    #             + cos psi (cos beta cos zeta + sin beta sin zeta sin theta)] }
    #         x { sin theta cos zeta [(q^2 + r^2) cos psi sin beta + (pq + r_dot) sin psi sin beta
    #           - (q_dot - pr) cos beta]
    #           - sin zeta [(q^2 + r^2) cos psi cos beta + (pq + r_dot) sin psi cos beta
    #             + (q_dot - pr) sin beta]
    #           + cos zeta cos theta [(q^2 + r^2) sin psi - (pq + r_dot) cos psi] }
    # OCR: -\dot{\alpha}_x is -l_x
    X1 = q ** 2 + r ** 2
    X2 = p * q + rd
    X3 = qd - p * r
    rhs += ((M * (-v.lx + Rb * cp) + I * (sp * ct * sz + cp * (cb * cz + sb * sz * st)))
            * (st * cz * (X1 * cp * sb + X2 * sp * sb - X3 * cb)
               - sz * (X1 * cp * cb + X2 * sp * cb + X3 * sb)
               + cz * ct * (X1 * sp - X2 * cp)))
    # eq. 29: + { M_zeta [l_y + (e_beta + De cos beta) sin psi]
    #           + I_zeta [-cos theta sin zeta cos psi
    #             + sin psi (cos beta cos zeta + sin beta sin zeta sin theta)] }
    #         x { sin theta cos zeta [(pq - r_dot) cos psi sin beta + (p^2 + r^2) sin psi sin beta
    #           - (p_dot + qr) cos beta]
    #           - sin zeta [(pq - r_dot) cos psi cos beta + (p^2 + r^2) sin psi cos beta
    #             + (p_dot + qr) sin beta]
    #           + cos theta cos zeta [(pq - r_dot) sin psi - (p^2 + r^2) cos psi] }
    Y1 = p * q - rd
    Y2 = p ** 2 + r ** 2
    Y3 = pd + q * r
    rhs += ((M * (v.ly + Rb * sp) + I * (-ct * sz * cp + sp * (cb * cz + sb * sz * st)))
            * (st * cz * (Y1 * cp * sb + Y2 * sp * sb - Y3 * cb)
               - sz * (Y1 * cp * cb + Y2 * sp * cb + Y3 * sb)
               + ct * cz * (Y1 * sp - Y2 * cp)))
    # eq. 29: + { M_zeta (-l_z + De sin beta)
    #           + I_zeta (sin beta cos zeta - cos beta sin zeta sin theta) }
    #         x { sin theta cos zeta [-(q_dot + pr) cos psi sin beta
    #           - (p_dot - qr) sin psi sin beta - (p^2 + q^2) cos beta]
    #           - sin zeta [-(q_dot + pr) cos psi cos beta - (p_dot - qr) sin psi cos beta
    #             + (p^2 + q^2) sin beta]
    #           + cos theta cos zeta [-(q_dot + pr) sin psi + (p_dot - qr) cos psi] }   + Q_zeta2
    Z1 = qd + p * r
    Z2 = pd - q * r
    Z3 = p ** 2 + q ** 2
    rhs += ((M * (-v.lz + de * sb) + I * (sb * cz - cb * sz * st))
            * (st * cz * (-Z1 * cp * sb - Z2 * sp * sb - Z3 * cb)
               - sz * (-Z1 * cp * cb - Z2 * sp * cb + Z3 * sb)
               + ct * cz * (-Z1 * sp + Z2 * cp)))
    return rhs, c_bdd


def _A4(v: _V, corrected: bool):
    """Eq. A4 without its -I_De beta_ddot (moved to the left-hand side by the caller)."""
    p, q, r, pd, qd, rd = v.p, v.q, v.r, v.pd, v.qd, v.rd
    sb, cb, sp, cp = v.sb, v.cb, v.sp, v.cp
    Md, Id, e, W = v.M_de, v.I_de, v.e, v.W
    # eq. A4: -Omega^2 (e_beta M_De sin beta + 1/2 I_De sin 2beta)
    t = -W ** 2 * (e * Md * sb + 0.5 * Id * sin(2 * v.b))
    # eq. A4: - [(a_x cos psi - a_y sin psi) sin beta - a_z cos beta] M_De
    t -= ((v.ax * cp - v.ay * sp) * sb - v.az * cb) * Md
    # eq. A4: + 2 Omega (p cos psi cos beta - q sin psi cos beta
    #           + r sin beta)(e_beta M_De + I_De cos beta)
    t += 2 * W * (p * cp * cb - q * sp * cb + r * sb) * (e * Md + Id * cb)
    # eq. A4: + [(q_dot + pr) cos psi sin beta + (p_dot - qr) sin psi sin beta
    #           + (p^2 + q^2) cos beta](-M_De l_z + I_De sin beta)
    t += ((qd + p * r) * cp * sb + (pd - q * r) * sp * sb
          + (p ** 2 + q ** 2) * cb) * (-Md * v.lz + Id * sb)
    # eq. A4: + [(r_dot - pq) cos psi sin beta - (p^2 + r^2) sin psi sin beta
    #           + (p_dot + qr) cos beta]
    #         x [M_De (l_y + e_beta sin psi) + I_De sin psi cos beta]
    t += ((rd - p * q) * cp * sb - (p ** 2 + r ** 2) * sp * sb + (pd + q * r) * cb) \
        * (Md * (v.ly + e * sp) + Id * sp * cb)
    # eq. A4: + [(q^2 + r^2) cos psi sin beta + (pq + r_dot) sin psi sin beta
    #           - (q_dot - pr) cos beta]
    #         x [M_De (l_x - e_beta cos psi) - I_De cos psi cos beta]
    t += ((q ** 2 + r ** 2) * cp * sb + (p * q + rd) * sp * sb - (qd - p * r) * cb) \
        * (Md * (v.lx - e * cp) - Id * cp * cb)
    return t


def _fpl_flap_rhs(v: _V, corrected: bool):
    """Eq. 30 right-hand side without zeta_ddot and theta_ddot terms and without Q_beta2.

    Returns (rhs, coeff of zeta_ddot, coeff of theta_ddot, coeff of beta_ddot on the left).
    """
    p, q, r, pd, qd, rd = v.p, v.q, v.r, v.pd, v.qd, v.rd
    sb, cb, sz, cz, sp, cp, st, ct = v.sb, v.cb, v.sz, v.cz, v.sp, v.cp, v.st, v.ct
    e, de, m, M, I, W, Wd, bd, zd, thd = v.e, v.de, v.m, v.M, v.I, v.W, v.Wd, v.bd, v.zd, v.thd
    # eq. 30 LHS: beta_ddot [De^2 m_zeta + 2 De M_zeta cos zeta
    #               + I_zeta (cos^2 zeta + sin^2 zeta sin^2 theta)]
    lhs = de ** 2 * m + 2 * de * M * cz + I * (cz ** 2 + sz ** 2 * st ** 2)
    # eq. 30: = zeta_ddot sin theta (I_zeta + De M_zeta cos zeta)
    c_zdd = st * (I + de * M * cz)
    # eq. 30: + (theta_ddot cos theta sin zeta + 2 zeta_dot theta_dot cos theta cos zeta
    #           - theta_dot^2 sin theta sin zeta)(I_zeta cos zeta + De M_zeta)
    c_thdd = ct * sz * (I * cz + de * M)
    rhs = (2 * zd * thd * ct * cz - thd ** 2 * st * sz) * (I * cz + de * M)
    # eq. 30: + (2 Omega theta_dot sin theta sin zeta - 2 Omega zeta_dot cos theta cos zeta
    #           - Omega_dot cos theta sin zeta)
    #         x [I_zeta (sin theta cos beta sin zeta - sin beta cos zeta) - De M_zeta sin beta]
    rhs += (2 * W * thd * st * sz - 2 * W * zd * ct * cz - Wd * ct * sz) \
        * (I * (st * cb * sz - sb * cz) - de * M * sb)
    # eq. 30: + 2 beta_dot zeta_dot sin zeta (I_zeta cos zeta cos^2 theta + De M_zeta)
    rhs += 2 * bd * zd * sz * (I * cz * ct ** 2 + de * M)
    # eq. 30: - 2 beta_dot theta_dot I_zeta sin theta cos theta sin^2 zeta
    #           - zeta_dot^2 De M_zeta sin theta sin zeta
    rhs -= 2 * bd * thd * I * st * ct * sz ** 2 + zd ** 2 * de * M * st * sz
    # eq. 30: + Omega^2 { -1/2 sin 2beta [De^2 m_zeta + 2 De M_zeta cos zeta
    #             + I_zeta (cos^2 zeta - sin^2 theta sin^2 zeta)]
    #           + 1/2 I_zeta sin 2zeta cos 2beta sin theta + De M_zeta sin theta sin zeta cos 2beta
    #           + e_beta M_zeta (cos beta sin zeta sin theta - sin beta cos zeta)
    #             - De e_beta m_zeta sin beta }
    rhs += W ** 2 * (-0.5 * sin(2 * v.b)
                     * (de ** 2 * m + 2 * de * M * cz + I * (cz ** 2 - st ** 2 * sz ** 2))
                     + 0.5 * I * sin(2 * v.z) * cos(2 * v.b) * st + de * M * st * sz * cos(2 * v.b)
                     + e * M * (cb * sz * st - sb * cz) - de * e * m * sb)
    # eq. 30: - a_x cos psi [m_zeta De sin beta
    #           - M_zeta (sin theta cos beta sin zeta - sin beta cos zeta)]
    rhs -= v.ax * cp * (m * de * sb - M * (st * cb * sz - sb * cz))
    # eq. 30: - a_y sin psi [-m_zeta De sin beta
    #           + M_zeta (sin theta cos beta sin zeta - sin beta cos zeta)]
    rhs -= v.ay * sp * (-m * de * sb + M * (st * cb * sz - sb * cz))
    # eq. 30: + a_z [-m_zeta De cos beta
    #           + M_zeta (sin theta sin beta sin zeta + cos beta cos zeta)]
    # SUSPECT: -m_zeta De cos beta (erratum E10: +m_zeta De cos beta, cf. E1)
    rhs += v.az * (_fix('E10', -1.0, +1.0, corrected) * m * de * cb + M * (st * sb * sz + cb * cz))
    # P1 = (q sin psi cos beta - p cos psi cos beta)
    # P2 = (q sin psi sin beta - p cos psi sin beta + r cos beta)
    # P3 = (q cos psi + p sin psi)
    P1 = q * sp * cb - p * cp * cb
    P2 = q * sp * sb - p * cp * sb + r * cb
    P3 = q * cp + p * sp
    # eq. 30: - 2 zeta_dot { -(q sin psi sin beta - p cos psi sin beta
    #             + r cos beta) I_zeta sin theta cos theta sin zeta cos zeta
    #           + (q sin psi cos beta - p cos psi cos beta) cos theta cos zeta
    #             (M_zeta De - I_zeta cos zeta)
    #           + r sin beta cos theta cos zeta (M_zeta De + I_zeta cos zeta)
    #             + (q cos psi + p sin psi)
    #           x [M_zeta De sin zeta (1 - 2 cos^2 beta)
    #             + 2 M_zeta De sin beta cos beta cos zeta sin theta
    #           + I_zeta sin zeta cos zeta cos^2 theta]
    #             (closing brace of the group not printed)
    # SUSPECT: (M_zeta De - I_zeta cos zeta) in the 2nd product
    #          (erratum E16: -(M_zeta De + I_zeta cos zeta))
    # SUSPECT: the factor (1 - 2 cos^2 beta) (erratum E17: 1) and the term
    #          + 2 M_zeta De sin beta cos beta cos zeta sin theta (erratum E22: deleted)
    rhs -= 2 * zd * (-P2 * I * st * ct * sz * cz
                     + P1 * ct * cz * _fix('E16', M * de - I * cz, -(M * de + I * cz), corrected)
                     + r * sb * ct * cz * (M * de + I * cz)
                     + P3 * (M * de * sz * _fix('E17', 1 - 2 * cb ** 2, 1.0, corrected)
                             + _fix('E22', 1.0, 0.0, corrected) * 2 * M * de * sb * cb * cz * st
                             + I * sz * cz * ct ** 2))
    # eq. 30: - 2 theta_dot { (q sin psi sin beta - p cos psi sin beta
    #             + r cos beta) I_zeta sin^2 theta sin^2 zeta
    #           + (q sin psi cos beta - p cos psi cos beta) sin theta sin zeta
    #             (-M_zeta De + I_zeta cos zeta)
    #           - r sin theta sin zeta sin beta (M_zeta De + I_zeta cos zeta)
    #           + (q cos psi + p sin psi) sin zeta cos theta (2 M_zeta De sin beta cos beta
    #             - I_zeta sin zeta sin theta) }
    # SUSPECT: (-M_zeta De + I_zeta cos zeta) (erratum E19: +M_zeta De + I_zeta cos zeta)
    # SUSPECT: 2 M_zeta De sin beta cos beta in the last product (erratum E20: deleted)
    rhs -= 2 * thd * (P2 * I * st ** 2 * sz ** 2
                      + P1 * st * sz * (_fix('E19', -1.0, +1.0, corrected) * M * de + I * cz)
                      - r * st * sz * sb * (M * de + I * cz)
                      + P3 * sz * ct * (_fix('E20', 1.0, 0.0, corrected) * 2 * M * de * sb * cb
                                        - I * sz * st))
    # eq. 30: - 2 beta_dot (q cos psi + p sin psi)[2 M_zeta De sin theta sin zeta cos^2 beta
    #           - 2 De sin beta cos beta (M_zeta cos zeta + m_zeta De)]
    # SUSPECT: the whole term (erratum E18: deleted; (w x dr/dbeta) . dr/dbeta = 0, cf. E9)
    rhs -= (_fix('E18', 1.0, 0.0, corrected) * 2 * bd * P3
            * (2 * M * de * st * sz * cb ** 2 - 2 * de * sb * cb * (M * cz + m * de)))
    # eq. 30: - 2 Omega { sin theta sin zeta (-p cos psi sin beta + q sin psi sin beta
    #             + r cos beta)
    #           x [M_zeta e_beta + I_zeta (sin beta sin zeta sin theta + cos beta cos zeta)]
    #           - sin theta sin zeta cos beta M_zeta De (-p cos psi sin beta + q sin psi sin beta
    #             - r cos beta)
    #           - (p cos psi cos beta - q sin psi cos beta
    #             + r sin beta) [M_zeta cos zeta (e_beta + De cos beta)
    #           + M_zeta De sin beta sin theta sin zeta
    #             + I_zeta cos zeta (cos beta cos zeta + sin beta sin zeta sin theta)]
    #           + (p cos psi cos beta - q sin psi cos beta
    #             - r sin beta) [m_zeta De (e_beta + De cos beta)
    #           + M_zeta De cos beta cos zeta] - cos theta sin zeta (p sin psi + q cos psi)
    #           x [-M_zeta De cos beta
    #             + I_zeta (sin theta sin zeta sin beta + cos zeta cos beta)] }
    # SUSPECT: - sin th sin z cos b M De (-p cps sb + q sps sb - r cb)
    #          (erratum E21: + sin th sin z cos b M De (-p cps sb + q sps sb + r cb))
    # SUSPECT: + (p cps cb - q sps cb - r sb)[m De (..) + M De cb cz]
    #          (erratum E14: - (p cps cb - q sps cb + r sb)[..], cf. E6)
    # SUSPECT: [-M_zeta De cos beta + ...] in the last product (erratum E15: +M_zeta De cos beta,
    #          cf. E5)
    Rb = e + de * cb
    rhs -= 2 * W * (st * sz * (-p * cp * sb + q * sp * sb + r * cb)
                    * (M * e + I * (sb * sz * st + cb * cz))
                    + _fix('E21', -(-p * cp * sb + q * sp * sb - r * cb),
                           +(-p * cp * sb + q * sp * sb + r * cb), corrected)
                    * st * sz * cb * M * de
                    - (p * cp * cb - q * sp * cb + r * sb) * (M * cz * Rb + M * de * sb * st * sz
                                                              + I * cz * (cb * cz + sb * sz * st))
                    + _fix('E14', (p * cp * cb - q * sp * cb - r * sb),
                           -(p * cp * cb - q * sp * cb + r * sb), corrected)
                    * (m * de * Rb + M * de * cb * cz)
                    - ct * sz * (p * sp + q * cp) * (_fix('E15', -1.0, +1.0, corrected)
                                                     * M * de * cb
                                                     + I * (st * sz * sb + cz * cb)))
    # OCR: \dot{\lambda}_z is l_z, \dot{L}_y is l_y, \dot{L}_x is l_x (DESIGN.md section 7)
    Lz = -v.lz + de * sb                       # (-l_z + De sin beta)
    Ly = v.ly + Rb * sp                        # [l_y + (e_beta + De cos beta) sin psi]
    Lx = v.lx - Rb * cp                        # [l_x - (e_beta + De cos beta) cos psi]
    Z1 = qd + p * r
    Z2 = pd - q * r
    Z3 = p ** 2 + q ** 2
    # eq. 30: + [(q_dot + pr) cos psi sin beta + (p_dot - qr) sin psi sin beta
    #           - (p^2 + q^2) cos beta]
    #         x { m_zeta De (-l_z + De sin beta)
    #           - M_zeta De (cos beta sin zeta sin theta - cos zeta sin beta) }
    # SUSPECT: -(p^2 + q^2) cos beta (erratum E11: +, cf. E2)
    rhs += (Z1 * cp * sb + Z2 * sp * sb + _fix('E11', -1.0, +1.0, corrected) * Z3 * cb) \
        * (m * de * Lz - M * de * (cb * sz * st - cz * sb))
    # eq. 30: + [(q_dot + pr) cos psi sin beta + (p_dot - qr) sin psi sin beta
    #           + (p^2 + q^2) cos beta]
    #         x { M_zeta cos zeta (-l_z + De sin beta)
    #           + I_zeta cos zeta (cos zeta sin beta - sin zeta sin theta cos beta) }
    rhs += ((Z1 * cp * sb + Z2 * sp * sb + Z3 * cb)
            * (M * cz * Lz + I * cz * (cz * sb - sz * st * cb)))
    # eq. 30: - [(q_dot + pr) cos psi cos beta + (p_dot - qr) sin psi cos beta
    #           - (p^2 + q^2) sin beta]
    #         x { M_zeta sin theta sin zeta (-l_z + De sin beta)
    #           + I_zeta sin zeta sin theta (sin beta cos zeta - cos beta sin zeta sin theta) }
    rhs -= ((Z1 * cp * cb + Z2 * sp * cb - Z3 * sb)
            * (M * st * sz * Lz + I * sz * st * (sb * cz - cb * sz * st)))
    Y1 = rd - q * p
    Y2 = p ** 2 + r ** 2
    Y3 = pd + q * r
    # [cos psi cos theta sin zeta - sin psi (cos beta cos zeta + sin beta sin theta sin zeta)]
    Cb = cp * ct * sz - sp * (cb * cz + sb * st * sz)
    # eq. 30: - [(r_dot - qp) cos psi sin beta - (p^2 + r^2) sin psi sin beta
    #           - (p_dot + qr) cos beta]
    #         x { M_zeta De [cos psi cos theta sin zeta - sin psi (...)]
    #           - m_zeta De (e_beta + De cos beta) sin psi }
    # SUSPECT: -(p_dot + qr) cos beta (erratum E12: +, as in the next line, eq. 37 and A4; cf. E3)
    rhs -= (Y1 * cp * sb - Y2 * sp * sb + _fix('E12', -1.0, +1.0, corrected) * Y3 * cb) \
        * (M * de * Cb - m * de * Rb * sp)
    # eq. 30: - [(r_dot - pq) cos psi sin beta - (p^2 + r^2) sin psi sin beta
    #           + (p_dot + qr) cos beta]
    #         x { -L_y m_zeta De - M_zeta cos zeta [L_y + (e_beta + De cos beta) sin psi]
    #           + I_zeta cos zeta [...] }
    rhs -= (Y1 * cp * sb - Y2 * sp * sb + Y3 * cb) * (-v.ly * m * de - M * cz * Ly + I * cz * Cb)
    # eq. 30: - [(r_dot - pq) cos psi cos beta - (p^2 + r^2) sin psi cos beta
    #           - (p_dot + qr) sin beta]
    #         x { M_zeta sin theta sin zeta [L_y + (e_beta + De cos beta) sin psi]
    #           - I_zeta sin zeta sin theta [...] }
    rhs -= (Y1 * cp * cb - Y2 * sp * cb - Y3 * sb) * (M * st * sz * Ly - I * sz * st * Cb)
    X1 = q ** 2 + r ** 2
    X2 = p * q + rd
    X3 = qd - p * r
    # [sin psi cos theta sin zeta + cos psi (cos beta cos zeta + sin beta sin theta sin zeta)]
    Cx = sp * ct * sz + cp * (cb * cz + sb * st * sz)
    # eq. 30: + [(q^2 + r^2) cos psi sin beta + (pq + r_dot) sin psi sin beta
    #           + (q_dot - pr) cos beta]
    #         x { m_zeta De [L_x - (e_beta + De cos beta) cos psi] - M_zeta De [...] }
    # SUSPECT: +(q_dot - pr) cos beta (erratum E13: -, cf. E4)
    rhs += (X1 * cp * sb + X2 * sp * sb + _fix('E13', +1.0, -1.0, corrected) * X3 * cb) \
        * (m * de * Lx - M * de * Cx)
    # eq. 30: + [(q^2 + r^2) cos psi sin beta + (pq + r_dot) sin psi sin beta
    #           - (q_dot - pr) cos beta]
    #         x { M_zeta cos zeta [L_x - (e_beta + De cos beta) cos psi] - I_zeta cos zeta [...] }
    rhs += (X1 * cp * sb + X2 * sp * sb - X3 * cb) * (M * cz * Lx - I * cz * Cx)
    # eq. 30: + [(q^2 + r^2) cos psi cos beta + (pq + r_dot) sin psi cos beta
    #           + (q_dot - pr) sin beta]
    #         x { -M_zeta sin theta sin zeta [L_x - (...) cos psi]
    #           + I_zeta sin theta sin zeta [...] }   + Q_beta2
    rhs += (X1 * cp * cb + X2 * sp * cb + X3 * sb) * (-M * st * sz * Lx + I * st * sz * Cx)
    return rhs, c_zdd, c_thdd, lhs


def _fpl(v: _V, corrected: bool):
    Qb, Qz = _fpl_Q(v, corrected)
    R29, c_bdd = _fpl_lag_rhs(v, corrected)
    R30, c_zdd, c_thdd, lhs30 = _fpl_flap_rhs(v, corrected)
    R30 += _A4(v, corrected)
    # eq. 29:  I_zeta zdd - c_bdd bdd = R29 + Q_zeta2
    # eq. 30 + A4: (lhs30 + I_De) bdd - c_zdd zdd - c_thdd thdd = R30 + Q_beta2,
    #   with thdd = thdd_c - K1 bdd - K2 zdd (INTERFACE.md)
    A = np.array([[-c_bdd, v.I],
                  [lhs30 + v.I_de + c_thdd * v.K1, -c_zdd + c_thdd * v.K2]])
    rhs = np.array([R29 + Qz, R30 + Qb + c_thdd * v.thdd_c])
    bdd, zdd = np.linalg.solve(A, rhs)
    return float(bdd), float(zdd)


# ---------------------------------------------------------------------------------------------
# F-L-P
# ---------------------------------------------------------------------------------------------
def _flp_Q(v: _V, corrected: bool):
    sb, cb, sz, cz, sp, cp = v.sb, v.cb, v.sz, v.cz, v.sp, v.cp
    # eq. 46: Q_zeta,G = -g M_zeta [(A1 sin psi + A2 cos psi) cos zeta
    #                      + (A2 sin psi - A1 cos psi) cos beta sin zeta
    #                    - A3 sin beta sin zeta]
    QzG = -v.M * ((v.gx * sp + v.gy * cp) * cz + (v.gy * sp - v.gx * cp) * cb * sz
                  - v.gz * sb * sz)
    # eq. 47: Q_beta,G = g (De m_zeta + M_zeta cos zeta + M_De)[(A1 cos psi - A2 sin psi) sin beta
    #           - A3 cos beta]
    QbG = (v.de * v.m + v.M * cz + v.M_de) * ((v.gx * cp - v.gy * sp) * sb - v.gz * cb)
    Qbs, Qzs = _springs(v)
    return QbG + Qbs + v.Qb_x, QzG + Qzs + v.Qz_x


def _flp_lag_rhs(v: _V, corrected: bool):
    """Eq. 31 right-hand side without Q_zeta3."""
    p, q, r, pd, qd, rd = v.p, v.q, v.r, v.pd, v.qd, v.rd
    sb, cb, sz, cz, sp, cp = v.sb, v.cb, v.sz, v.cz, v.sp, v.cp
    e, de, M, I, W, Wd, bd = v.e, v.de, v.M, v.I, v.W, v.Wd, v.bd
    Rb = e + de * cb
    # eq. 31: I_zeta zeta_ddot
    #           = Omega_dot [I_zeta cos beta + M_zeta cos zeta (e_beta + De cos beta)]
    #         - 2 Omega beta_dot cos zeta sin beta (I_zeta cos zeta + De M_zeta)
    #         - beta_dot^2 sin zeta (I_zeta cos zeta + De M_zeta)
    rhs = Wd * (I * cb + M * cz * Rb) - 2 * W * bd * cz * sb * (I * cz + de * M) \
        - bd ** 2 * sz * (I * cz + de * M)
    # eq. 31: + Omega^2 [1/2 I_zeta sin^2 beta sin 2zeta
    #           - M_zeta (e_beta + De cos beta) cos beta sin zeta]
    rhs += W ** 2 * (0.5 * I * sb ** 2 * sin(2 * v.z) - M * Rb * cb * sz)
    # eq. 31: + M_zeta [a_x (cos zeta sin psi - sin zeta cos psi cos beta)
    #         + a_y (cos zeta cos psi + sin zeta sin psi cos beta) - a_z sin zeta sin beta]
    rhs += M * (v.ax * (cz * sp - sz * cp * cb) + v.ay * (cz * cp + sz * sp * cb) - v.az * sz * sb)
    P1 = q * sp * cb - p * cp * cb - r * sb
    P2 = q * sp * sb - p * cp * sb + r * cb
    P3 = q * cp + p * sp
    # eq. 31: + 2 beta_dot (I_zeta cos zeta + De M_zeta)[sin zeta (q cos psi + p sin psi)
    #         - cos zeta (q sin psi cos beta - p cos psi cos beta - r sin beta)]
    rhs += 2 * bd * (I * cz + de * M) * (sz * P3 - cz * P1)
    # eq. 31: + 2 Omega { [M_zeta (e_beta + De cos beta) + I_zeta cos beta cos zeta] sin zeta
    #         x (q sin psi sin beta - p cos psi sin beta + r cos beta)
    #         - I_zeta sin zeta [(q cos psi + p sin psi) sin zeta sin beta + r cos zeta] }
    rhs += 2 * W * ((M * Rb + I * cb * cz) * sz * P2 - I * sz * (P3 * sz * sb + r * cz))
    X1 = q ** 2 + r ** 2
    X2 = p * q + rd
    X3 = qd - p * r
    # eq. 31: + { M_zeta [-l_x + (e_beta + De cos beta) cos psi]
    #           + I_zeta [sin psi sin zeta + cos psi cos beta cos zeta] }
    #         x { -sin zeta [(q^2 + r^2) cos psi cos beta + (pq + r_dot) sin psi cos beta
    #           + (q_dot - pr) sin beta]
    #         + cos zeta [(q^2 + r^2) sin psi - (pq + r_dot) cos psi] }
    rhs += (M * (-v.lx + Rb * cp) + I * (sp * sz + cp * cb * cz)) \
        * (-sz * (X1 * cp * cb + X2 * sp * cb + X3 * sb) + cz * (X1 * sp - X2 * cp))
    Y1 = p * q - rd
    Y2 = p ** 2 + r ** 2
    Y3 = pd + q * r
    # eq. 31: + { M_zeta [l_y + (e_beta + De cos beta) sin psi]
    #           - I_zeta [cos psi sin zeta - sin psi cos beta cos zeta] }
    #         x { -sin zeta [(pq - r_dot) cos psi cos beta + (p^2 + r^2) sin psi cos beta
    #           + (p_dot + qr) sin beta]
    #         + cos zeta [(pq - r_dot) sin psi - (p^2 + r^2) cos psi] }
    rhs += (M * (v.ly + Rb * sp) - I * (cp * sz - sp * cb * cz)) \
        * (-sz * (Y1 * cp * cb + Y2 * sp * cb + Y3 * sb) + cz * (Y1 * sp - Y2 * cp))
    Z1 = qd + p * r
    Z2 = pd - q * r
    Z3 = p ** 2 + q ** 2
    # eq. 31: + { M_zeta (-l_z + De sin beta) + I_zeta sin beta cos zeta }
    #         x { -sin zeta [-(q_dot + pr) cos psi cos beta - (p_dot - qr) sin psi cos beta
    #           + (p^2 + q^2) sin beta]
    #         + cos zeta [-(q_dot + pr) sin psi + (p_dot - qr) cos psi] }   + Q_zeta3
    rhs += (M * (-v.lz + de * sb) + I * sb * cz) \
        * (-sz * (-Z1 * cp * cb - Z2 * sp * cb + Z3 * sb) + cz * (-Z1 * sp + Z2 * cp))
    return rhs


def _flp_flap_rhs(v: _V, corrected: bool):
    """Eq. 32 right-hand side without Q_beta3.  Returns (rhs, lhs coefficient)."""
    p, q, r, pd, qd, rd = v.p, v.q, v.r, v.pd, v.qd, v.rd
    sb, cb, sz, cz, sp, cp = v.sb, v.cb, v.sz, v.cz, v.sp, v.cp
    e, de, m, M, I, W, Wd, bd, zd = v.e, v.de, v.m, v.M, v.I, v.W, v.Wd, v.bd, v.zd
    Rb = e + de * cb
    # eq. 32 LHS: beta_ddot [De^2 m_zeta + 2 De M_zeta cos zeta + I_zeta cos^2 zeta]
    lhs = de ** 2 * m + 2 * de * M * cz + I * cz ** 2
    # eq. 32: = (2 Omega zeta_dot cos zeta
    #           + Omega_dot sin zeta)(I_zeta cos zeta + De M_zeta) sin beta
    #         + 2 beta_dot zeta_dot sin zeta (I_zeta cos zeta + De M_zeta)
    rhs = ((2 * W * zd * cz + Wd * sz) * (I * cz + de * M) * sb
           + 2 * bd * zd * sz * (I * cz + de * M))
    # eq. 32: + Omega^2 { -1/2 (De^2 m_zeta + 2 De M_zeta cos zeta + I_zeta cos^2 zeta) sin 2beta
    #         - e_beta sin beta (M_zeta cos zeta + De m_zeta) }
    rhs += W ** 2 * (-0.5 * lhs * sin(2 * v.b) - e * sb * (M * cz + de * m))
    # eq. 32: - sin beta (M_zeta cos zeta + De m_zeta)(a_x cos psi - a_y sin psi)
    rhs -= sb * (M * cz + de * m) * (v.ax * cp - v.ay * sp)
    # eq. 32: + cos beta (M_zeta cos zeta - De m_zeta) a_z
    # SUSPECT: sign of De m_zeta (erratum E1: + De m_zeta, as in the a_x, a_y term and eq. 47)
    rhs += cb * (M * cz + _fix('E1', -1.0, +1.0, corrected) * de * m) * v.az
    # eq. 32: - 2 zeta_dot { cos zeta [cos beta (q sin psi - p cos psi)]
    #           x (M_zeta De - I_zeta cos zeta)
    #         + r sin beta (M_zeta De + I_zeta cos zeta) }
    #           + sin zeta (q cos psi + p sin psi)[M_zeta De (1 - 2cos^2 beta) + I_zeta cos zeta]
    # OCR: layout garble of the bracket structure.  The last product has the dimension of
    #      inertia x rate and can only belong inside -2 zeta_dot{...}; the cos(zeta) factor spans
    #      both products of the first line (as in eq. 30 at theta = 0, from which eq. 32 is
    #      obtained):
    #      -2 zeta_dot { cos zeta [cos beta (q sin psi - p cos psi)(M De - I cos zeta)
    #        + r sin beta (M De + I cos zeta)]
    #                    + sin zeta (q cos psi + p sin psi)[M De (1 - 2cos^2 beta) + I cos zeta] }
    P3 = q * cp + p * sp
    # SUSPECT: (M_zeta De - I_zeta cos zeta) in the first product
    #          (erratum E7: -(M_zeta De + I_zeta cos zeta))
    # SUSPECT: M_zeta De (1 - 2cos^2 beta) in the last product (erratum E8: M_zeta De)
    rhs -= 2 * zd * (cz * (cb * (q * sp - p * cp)
                           * (_fix('E7', M * de - I * cz, -(M * de + I * cz), corrected))
                           + r * sb * (M * de + I * cz))
                     + sz * P3 * (_fix('E8', M * de * (1 - 2 * cb ** 2), M * de, corrected)
                                  + I * cz))
    # eq. 32: + 2 beta_dot (q cos psi + p sin psi)(M_zeta cos zeta + m_zeta De) De sin 2beta
    # SUSPECT: the whole term (erratum E9: no beta_dot x body-rate term exists in the flap
    #          equation,
    #          since (w x dr/dbeta) . dr/dbeta = 0; the term must be deleted)
    rhs += _fix('E9', 1.0, 0.0, corrected) * 2 * bd * P3 * (M * cz + m * de) * de * sin(2 * v.b)
    # eq. 32: + 2 Omega { cos zeta (p cos psi cos beta - q sin psi cos beta + r sin beta)
    #         x [M_zeta (e_beta + De cos beta) + I_zeta cos beta cos zeta]
    #           + sin zeta (p sin psi + q cos psi)
    #         x [-M_zeta De cos beta + I_zeta cos zeta cos beta]
    #         - (p cos psi cos beta - q sin psi cos beta - r sin beta)
    #           x [m_zeta De (e_beta + De cos beta) + M_zeta De cos beta cos zeta] }
    # SUSPECT: [-M_zeta De cos beta + ...] (erratum E5: +M_zeta De cos beta)
    # SUSPECT: -(p cos psi cos beta - q sin psi cos beta - r sin beta)[m De (...) + ...]
    #          (erratum E6: +(p cos psi cos beta - q sin psi cos beta + r sin beta), i.e. the same
    #           rate combination as the first product; the r-part is unchanged)
    last = _fix('E6', -(p * cp * cb - q * sp * cb - r * sb), +(p * cp * cb - q * sp * cb + r * sb),
                corrected) \
        * (m * de * Rb + M * de * cb * cz)
    rhs += 2 * W * (cz * (p * cp * cb - q * sp * cb + r * sb) * (M * Rb + I * cb * cz)
                    + sz * (p * sp + q * cp) * (_fix('E5', -1.0, +1.0, corrected) * M * de * cb
                                                + I * cz * cb)
                    + last)
    Z1 = qd + p * r
    Z2 = pd - q * r
    Z3 = p ** 2 + q ** 2
    # eq. 32: + [(q_dot + pr) cos psi sin beta + (p_dot - qr) sin psi sin beta
    #           - (p^2 + q^2) cos beta] De
    #         x [m_zeta (-l_z + De sin beta) + M_zeta cos zeta sin beta]
    # SUSPECT: -(p^2 + q^2) cos beta (erratum E2: +, as in the next line, eq. 37 and A4)
    rhs += (Z1 * cp * sb + Z2 * sp * sb + _fix('E2', -1.0, +1.0, corrected) * Z3 * cb) \
        * de * (m * (-v.lz + de * sb) + M * cz * sb)
    # eq. 32: + [(q_dot + pr) cos psi sin beta + (p_dot - qr) sin psi sin beta
    #           + (p^2 + q^2) cos beta] cos zeta
    #         x [M_zeta (-l_z + De sin beta) + I_zeta cos zeta sin beta]
    rhs += (Z1 * cp * sb + Z2 * sp * sb + Z3 * cb) * cz * (M * (-v.lz + de * sb) + I * cz * sb)
    Y1 = rd - q * p
    Y2 = p ** 2 + r ** 2
    Y3 = pd + q * r
    # eq. 32: - [(r_dot - qp) cos psi sin beta - (p^2 + r^2) sin psi sin beta
    #           - (p_dot + qr) cos beta] De
    #         x [M_zeta (cos psi sin zeta - sin psi cos beta cos zeta)
    #           - m_zeta (e_beta + De cos beta) sin psi]
    # SUSPECT: -(p_dot + qr) cos beta (erratum E3: +, as in the next line, eq. 37 and A4)
    rhs -= (Y1 * cp * sb - Y2 * sp * sb + _fix('E3', -1.0, +1.0, corrected) * Y3 * cb) \
        * de * (M * (cp * sz - sp * cb * cz) - m * Rb * sp)
    # eq. 32: - [(r_dot - qp) cos psi sin beta - (p^2 + r^2) sin psi sin beta
    #           + (p_dot + qr) cos beta]
    #         x { -l_y m_zeta De - M_zeta cos zeta [l_y + (e_beta + De cos beta) sin psi]
    #         + I_zeta cos zeta [cos psi sin zeta - sin psi cos beta cos zeta] }
    rhs -= (Y1 * cp * sb - Y2 * sp * sb + Y3 * cb) \
        * (-v.ly * m * de - M * cz * (v.ly + Rb * sp) + I * cz * (cp * sz - sp * cb * cz))
    X1 = q ** 2 + r ** 2
    X2 = p * q + rd
    X3 = qd - p * r
    # eq. 32: + [(q^2 + r^2) cos psi sin beta + (pq + r_dot) sin psi sin beta
    #           + (q_dot - pr) cos beta] De
    #         x { m_zeta [l_x - (e_beta + De cos beta) cos psi]
    #           - M_zeta [sin psi sin zeta + cos psi cos beta cos zeta] }
    # SUSPECT: +(q_dot - pr) cos beta (erratum E4: -, as in the next line, eq. 37 and A4)
    rhs += (X1 * cp * sb + X2 * sp * sb + _fix('E4', +1.0, -1.0, corrected) * X3 * cb) \
        * de * (m * (v.lx - Rb * cp) - M * (sp * sz + cp * cb * cz))
    # eq. 32: + [(q^2 + r^2) cos psi sin beta + (pq + r_dot) sin psi sin beta
    #           - (q_dot - pr) cos beta] cos zeta
    #         x { M_zeta [l_x - (e_beta + De cos beta) cos psi]
    #           - I_zeta [sin psi sin zeta + cos psi cos beta cos zeta] }
    #         + Q_beta3
    rhs += (X1 * cp * sb + X2 * sp * sb - X3
            * cb) * cz * (M * (v.lx - Rb * cp) - I * (sp * sz + cp * cb * cz))
    return rhs, lhs


def _flp(v: _V, corrected: bool):
    Qb, Qz = _flp_Q(v, corrected)
    zdd = (_flp_lag_rhs(v, corrected) + Qz) / v.I
    R32, lhs = _flp_flap_rhs(v, corrected)
    # eq. 32 + A4 (its -I_De beta_ddot moved to the left-hand side)
    bdd = (R32 + _A4(v, corrected) + Qb) / (lhs + v.I_de)
    return bdd, zdd


# ---------------------------------------------------------------------------------------------
# public interface
# ---------------------------------------------------------------------------------------------
def accelerations(sequence: str, p: dict, s: dict, corrected: bool = False) -> tuple[float, float]:
    """(beta_ddot, zeta_ddot) from the printed equations of TM-100023 (see module docstring)."""
    v = _unpack(p, s)
    seq = sequence.upper().replace("-", "")
    if seq == "LFP":
        return _lfp(v, corrected)
    if seq == "FPL":
        return _fpl(v, corrected)
    if seq == "FLP":
        return _flp(v, corrected)
    raise ValueError(f"unknown hinge sequence {sequence!r}")


def lfp_colocated_33_34(sequence: str, p: dict, s: dict,
                        corrected: bool = False) -> tuple[float, float]:
    """Eqs. 33-34: L-F-P with co-located hinges (De = 0; no inboard segment).

    `sequence` is accepted for interface compatibility and must be 'LFP'; p['de'] and the *_de
    moments are ignored (they are zero by the equations' premise).
    """
    if sequence.upper().replace("-", "") != "LFP":
        raise ValueError("eqs. 33-34 are for the L-F-P sequence")
    v = _unpack(p, s)
    v.de = 0.0
    v.m_de = v.M_de = v.I_de = 0.0
    p_, q, r, pd, qd, rd = v.p, v.q, v.r, v.pd, v.qd, v.rd
    s_, c_, sb, cb, sp, cp, sz, cz = v.s_, v.c_, v.sb, v.cb, v.sp, v.cp, v.sz, v.cz
    e, W, Wd, zd, bd, M, I = v.e, v.W, v.Wd, v.zd, v.bd, v.M, v.I
    s2, c2 = sin(2 * (v.psi - v.z)), cos(2 * (v.psi - v.z))
    Qb, Qz = _lfp_Q(v, corrected)
    # eq. 33: zeta_ddot = M_beta/(I_beta cos beta) {a_x sin(psi-zeta) + a_y cos(psi-zeta)}
    #   + e_zeta[(Omega_dot - r_dot) cos zeta - (Omega - r)^2 sin zeta - pq cos(2psi - zeta)
    #   - p^2 sin psi cos(psi-zeta) + q^2 cos psi sin(psi-zeta)]
    #   + l_x[(r_dot + qp) cos(psi-zeta) - (q^2 + r^2) sin(psi-zeta)] / I_zeta
    #   + l_y[(pq - r_dot) sin(psi-zeta) - (p^2 + r^2) cos(psi-zeta)] / I_zeta
    #   - l_z[(p_dot - qr) cos(psi-zeta) - (q_dot + pr) sin(psi-zeta)]
    # OCR: layout garble.  The brace after a_y cos(psi-zeta) is misplaced and the "/I_zeta"
    #      denominators are dimensionally impossible (there is no I_zeta in L-F-P); the factor
    #      M_beta/(I_beta cos beta) multiplies everything from a_x up to the l_z line
    #      (eq. 26, De = 0).
    brace = (v.ax * s_ + v.ay * c_
             + e * ((Wd - rd) * cz - (W - r) ** 2 * sz - p_ * q * cos(2 * v.psi - v.z)
                    - p_ ** 2 * sp * c_ + q ** 2 * cp * s_)
             + v.lx * ((rd + q * p_) * c_ - (q ** 2 + r ** 2) * s_)
             + v.ly * ((p_ * q - rd) * s_ - (p_ ** 2 + r ** 2) * c_)
             - v.lz * ((pd - q * r) * c_ - (qd + p_ * r) * s_))
    zdd = M / (I * cb) * brace
    # eq. 33: + tan beta [2 beta_dot (r - Omega + zeta_dot) + (p_dot - qr) cos(psi-zeta)
    #           - (q_dot + pr) sin(psi-zeta)]
    zdd += tan(v.b) * (2 * bd * (r - W + zd) + (pd - q * r) * c_ - (qd + p_ * r) * s_)
    # eq. 33: + (Omega_dot - r_dot) + 2 beta_dot [p cos(psi-zeta) - q sin(psi-zeta)]
    #           - pq cos 2(psi-zeta)
    #         - 1/2 (p^2 - q^2) sin 2(psi-zeta) + Q_zeta1/(I_beta cos^2 beta)
    zdd += (Wd - rd) + 2 * bd * (p_ * c_ - q * s_) - p_ * q * c2 - 0.5 * (p_ ** 2 - q ** 2) * s2
    zdd += Qz / (I * cb ** 2)
    # eq. 34: beta_ddot = M/I_beta { sin beta { -a_x cos(psi-zeta) + a_y sin(psi-zeta)
    #   - e_zeta[Omega_dot sin zeta + (Omega^2 - 2 r Omega) cos zeta]
    #   + (l_x - e_zeta cos psi)[(r_dot + pq) sin(psi-zeta) + (q^2 + r^2) cos(psi-zeta)]
    #   + (l_y + e_zeta sin psi)[(r_dot - pq) cos(psi-zeta) - (p^2 + r^2) sin(psi-zeta)]
    #   - l_z[(p_dot - qr) sin(psi-zeta) + (q_dot + pr) cos(psi-zeta)] }
    #   + cos beta { a_z + 2 Omega e_zeta (p cos psi - q sin psi)
    #     - (q_dot - pr)(l_x - e_zeta cos psi)
    #   + (p_dot + qr)(l_y + e_zeta sin psi) - (p^2 + q^2) l_z } }
    # OCR: M/I_beta is M_beta/I_beta
    A = (-v.ax * c_ + v.ay * s_ - e * (Wd * sz + (W ** 2 - 2 * r * W) * cz)
         + (v.lx - e * cp) * ((rd + p_ * q) * s_ + (q ** 2 + r ** 2) * c_)
         + (v.ly + e * sp) * ((rd - p_ * q) * c_ - (p_ ** 2 + r ** 2) * s_)
         - v.lz * ((pd - q * r) * s_ + (qd + p_ * r) * c_))
    B = (v.az + 2 * W * e * (p_ * cp - q * sp) - (qd - p_ * r) * (v.lx - e * cp)
         + (pd + q * r) * (v.ly + e * sp) - (p_ ** 2 + q ** 2) * v.lz)
    bdd = M / I * (sb * A + cb * B)
    # eq. 34: + sin beta { [(p_dot - qr) sin(psi-zeta) + (q_dot + pr) cos(psi-zeta)] sin beta
    #   - {[p sin(psi-zeta) + q cos(psi-zeta)]^2 + [r - (Omega - zeta_dot)]^2} cos beta }
    bdd += sb * (((pd - q * r) * s_ + (qd + p_ * r) * c_) * sb
                 - ((p_ * s_ + q * c_) ** 2 + (r - (W - zd)) ** 2) * cb)
    # eq. 34: + cos beta { (p^2 + q^2) sin beta
    #           + { 2(Omega - zeta_dot)[p cos(psi-zeta) - q sin(psi-zeta)]
    #   + (p_dot + qr) sin(psi-zeta) + (q_dot - pr) cos(psi-zeta) } cos beta } + Q_beta1/I_beta
    bdd += cb * ((p_ ** 2 + q ** 2) * sb
                 + (2 * (W - zd) * (p_ * c_ - q * s_) + (pd + q * r) * s_ + (qd - p_ * r) * c_)
                 * cb)
    bdd += Qb / I
    return float(bdd), float(zdd)


def flp_no_aircraft_35_36(sequence: str, p: dict, s: dict,
                          corrected: bool = False) -> tuple[float, float]:
    """Eqs. 35-36: F-L-P without aircraft motion.

    v, a, w, w_d, l are ignored: they do not appear in the printed equations. Q = gravity (46-47) +
    springs/dampers (56) + Q_extra.
    """
    if sequence.upper().replace("-", "") != "FLP":
        raise ValueError("eqs. 35-36 are for the F-L-P sequence")
    v = _unpack(p, s)
    sb, cb, sz, cz = v.sb, v.cb, v.sz, v.cz
    e, de, m, M, I, W, Wd, bd, zd = v.e, v.de, v.m, v.M, v.I, v.W, v.Wd, v.bd, v.zd
    Qb, Qz = _flp_Q(v, corrected)
    # eq. 35 (printed as a garbled fraction):
    #   I_zeta zeta_ddot
    #     = \frac{Omega_dot [I_zeta cos beta + M_zeta (e_beta + De cos beta) cos zeta]}
    #            {-beta_dot^2 sin zeta (I_zeta cos zeta + De M_zeta) + Omega^2}
    #       - 2 Omega beta_dot sin beta cos zeta (I_zeta cos zeta + De M_zeta)
    #       x [1/2 I_zeta sin^2 beta sin 2zeta - M_zeta (e_beta + De cos beta) cos beta sin zeta]
    #       + Q_zeta3
    # OCR: layout garble (DESIGN.md section 7).  Intended (eq. 31 without aircraft motion):
    #   I zdd = Omega_dot[I cos beta + M (e + De cos beta) cos zeta]
    #           - 2 Omega beta_dot sin beta cos zeta (I cos zeta + De M)
    #           - beta_dot^2 sin zeta (I cos zeta + De M)
    #           + Omega^2 [1/2 I sin^2 beta sin 2zeta - M (e + De cos beta) cos beta sin zeta]
    #           + Q
    zdd = (Wd * (I * cb + M * (e + de * cb) * cz) - 2 * W * bd * sb * cz * (I * cz + de * M)
           - bd ** 2 * sz * (I * cz + de * M)
           + W ** 2 * (0.5 * I * sb ** 2 * sin(2 * v.z) - M * (e + de * cb) * cb * sz) + Qz) / I
    # eq. 36: [De^2 m_zeta + 2 De M_zeta cos zeta + I_zeta cos^2 zeta + I_De] beta_ddot
    #   = (2 Omega zeta_dot cos zeta + Omega_dot sin zeta)(I_zeta cos zeta + De M_zeta) sin beta
    #   + 2 beta_dot zeta_dot sin zeta (I_zeta cos zeta + De M_zeta)
    #   - Omega^2 [1/2 (De^2 m_zeta + 2 De M_zeta cos zeta + I_zeta cos^2 zeta) sin 2beta
    #   + e_beta sin beta (M_zeta cos zeta + De m_zeta) + (I_De cos beta + e_beta M_De) sin beta]
    #     + Q_beta3
    J = de ** 2 * m + 2 * de * M * cz + I * cz ** 2
    rhs = ((2 * W * zd * cz + Wd * sz) * (I * cz + de * M) * sb
           + 2 * bd * zd * sz * (I * cz + de * M)
           - W ** 2 * (0.5 * J * sin(2 * v.b) + e * sb * (M * cz + de * m)
                       + (v.I_de * cb + e * v.M_de) * sb))
    bdd = (rhs + Qb) / (J + v.I_de)
    return float(bdd), float(zdd)


def flap_only_37(sequence: str, p: dict, s: dict, corrected: bool = False) -> tuple[float, float]:
    """Eq. 37: flapping without the lead-lag degree of freedom.

    Identical for all three sequences. Uses p['e'] as the flap hinge offset and p['M'], p['I'] as
    the mass moments about the flap hinge; zeta, zeta_dot are ignored. Q_beta = gravity +
    spring/damper + extra. Returns (beta_ddot, 0.0).
    """
    v = _unpack(p, s)
    p_, q, r, pd, qd, rd = v.p, v.q, v.r, v.pd, v.qd, v.rd
    sb, cb, sp, cp = v.sb, v.cb, v.sp, v.cp
    e, M, I, W = v.e, v.M, v.I, v.W
    # Q_beta: gravity with zeta = 0 (eqs. 47 / C3 / C12 all reduce to this),
    # springs/dampers (56b, d), extra
    Qb = M * ((v.gx * cp - v.gy * sp) * sb - v.gz * cb) - v.Kb * v.b - v.Cb * v.bd + v.Qb_x
    # eq. 37: I_beta beta_ddot = -Omega^2 (e M_beta sin beta + 1/2 I_beta sin 2beta)
    # OCR: bare e is the flap-hinge offset e_beta
    t = -W ** 2 * (e * M * sb + 0.5 * I * sin(2 * v.b))
    # eq. 37: - [(a_x cos psi - a_y sin psi) sin beta - a_z cos beta] M_beta
    t -= ((v.ax * cp - v.ay * sp) * sb - v.az * cb) * M
    # eq. 37: + 2 Omega (p cos psi cos beta - q sin psi cos beta
    #           + r sin beta)(M_beta e_beta + I_beta cos beta)
    t += 2 * W * (p_ * cp * cb - q * sp * cb + r * sb) * (M * e + I * cb)
    # eq. 37: + [(q_dot + pr) cos psi sin beta + (p_dot - qr) sin psi sin beta
    #           + (p^2 + q^2) cos beta]
    #         x (-M_beta l_z + I_beta sin beta)
    t += ((qd + p_ * r) * cp * sb + (pd - q * r) * sp * sb
          + (p_ ** 2 + q ** 2) * cb) * (-M * v.lz + I * sb)
    # eq. 37: + [(r_dot - pq) cos psi sin beta - (p^2 + r^2) sin psi sin beta
    #           + (p_dot + qr) cos beta]
    #         x [M_beta (l_y + e_beta sin psi) + I_beta sin psi cos beta]
    t += ((rd - p_ * q) * cp * sb - (p_ ** 2 + r ** 2) * sp * sb
          + (pd + q * r) * cb) * (M * (v.ly + e * sp) + I * sp * cb)
    # eq. 37: + [(q^2 + r^2) cos psi sin beta + (pq + r_dot) sin psi sin beta
    #           - (q_dot - pr) cos beta]
    #         x [M_beta (l_x - e_beta cos psi) - I_beta cos psi cos beta] + Q_beta
    t += ((q ** 2 + r ** 2) * cp * sb + (p_ * q + rd) * sp * sb
          - (qd - p_ * r) * cb) * (M * (v.lx - e * cp) - I * cp * cb)
    return float((t + Qb) / I), 0.0


def beta_ddot_lag_locked(sequence: str, p: dict, s: dict, corrected: bool = False) -> float:
    """Flapping acceleration from the full flap equation of `sequence` without lead-lag.

    The full flap equation is 27, 30 + A4 or 32 + A4, with the lead-lag degree of freedom removed:
    zeta = zeta_dot = zeta_ddot = 0 (for F-P-L, theta_ddot = theta_dd_c - K1 beta_ddot). Used to
    check eq. 37.
    """
    s0 = dict(s, zeta=0.0, zeta_d=0.0)
    v = _unpack(p, s0)
    seq = sequence.upper().replace("-", "")
    if seq == "LFP":
        Qb, _ = _lfp_Q(v, corrected)
        return float(_lfp_flap(v, corrected, Qb))
    if seq == "FPL":
        Qb, _ = _fpl_Q(v, corrected)
        R30, c_zdd, c_thdd, lhs30 = _fpl_flap_rhs(v, corrected)
        R30 += _A4(v, corrected)
        return float((R30 + Qb + c_thdd * v.thdd_c) / (lhs30 + v.I_de + c_thdd * v.K1))
    if seq == "FLP":
        Qb, _ = _flp_Q(v, corrected)
        R32, lhs = _flp_flap_rhs(v, corrected)
        return float((R32 + _A4(v, corrected) + Qb) / (lhs + v.I_de))
    raise ValueError(f"unknown hinge sequence {sequence!r}")
