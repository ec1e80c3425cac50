"""Independent symbolic Lagrange oracle for the flap-lag equations of NASA TM-100023.

Independent symbolic Lagrange oracle for the flap-lag equations of NASA TM-100023
(R.T.N. Chen 1987), derived only from the seed document's kinematics:

* position vectors of a blade element in the hub-body frame (x fwd, y right, z down)
    - L-F-P outboard segment: eq. (2)  (r_beta from the flap hinge, flap hinge Delta e
      outboard of the lag hinge at e_zeta)
    - L-F-P inboard segment : eq. (2) with beta = 0, r_beta = 0, Delta e -> running
      coordinate r_zeta from the lag hinge (appendix A, eq. A1)
    - F-P-L outboard segment: eq. (14)  (r_zeta from the lag hinge, pitch theta between
      the flap and lag hinges)
    - F-L-P outboard segment: eq. (19)
    - F-P-L / F-L-P inboard segment: eq. (44)
* inertial velocity, eq. (5)/(7):  V = dr/dt|_hub-body + v_o + w x (r_H + r)
* kinetic energy, eq. (21), reduced exactly to mass moments because r is affine in the
  span coordinate rho:  r = h + rho*u  =>  V = V0 + rho*V1  and
      T = 1/2 (m V0.V0 + 2 M V0.V1 + I V1.V1)       (per segment)
* Lagrange's equations (25a-b), with the body-velocity derivatives eliminated by eq. (28):
      d/dt xo_d = ax + r yo_d - q zo_d,  d/dt yo_d = ay - r xo_d + p zo_d,
      d/dt zo_d = az - p yo_d + q xo_d,
  d psi/dt = Omega, d Omega/dt = Omega_d, d(p,q,r)/dt = (p_d,q_d,r_d).
* generalized gravity forces by virtual work, eq. (39):  Q_q = int g . dr/dq dm,
  springs / dampers eq. (56), plus s["Q_extra"].
* F-P-L pitch link: theta = theta_c(t) - K1*beta - K2*zeta is a workless holonomic
  constraint (docs/equations.md, "Pitch link").  Lagrange's equations of the constrained
  system are E_beta - K1*E_theta = Q_beta - K1*Q_theta and E_zeta - K2*E_theta =
  Q_zeta - K2*Q_theta (chain rule d theta/d beta = -K1, d theta/d zeta = -K2), with
  theta_dd = theta_dd_c - K1*beta_dd - K2*zeta_dd.  E_theta and Q_theta are derived here
  from the same T and the same virtual work.  s["theta_driven"] = True gives instead the
  seed's printed form (virtual displacements at fixed theta, the theta rows dropped), which
  test_printed_equations.py compares the printed equations with.

The symbolic derivation uses plain sympy Symbols together with an explicit total
time-derivative operator (chain rule over the state/input symbols), which is exact and
avoids Derivative substitution.  Everything is derived once per sequence (lru_cache) and
lambdified (math module, cse) so numeric calls are cheap.

Interface: see INTERFACE.md.
"""
from __future__ import annotations

import functools
import time

import numpy as np
import sympy as sp

SEQUENCES = ("LFP", "FPL", "FLP")

# ----------------------------------------------------------------------------------
# symbols
# ----------------------------------------------------------------------------------
b, z, bd, zd, bdd, zdd = sp.symbols("beta zeta beta_d zeta_d beta_dd zeta_dd", real=True)
psi, Om, Omd = sp.symbols("psi Omega Omega_d", real=True)
th, thd, thdd = sp.symbols("theta theta_d theta_dd", real=True)
vx, vy, vz = sp.symbols("xo_d yo_d zo_d", real=True)
ax, ay, az = sp.symbols("a_x a_y a_z", real=True)
P, Q, R = sp.symbols("p q r", real=True)
Pd, Qd, Rd = sp.symbols("p_d q_d r_d", real=True)
lx, ly, lz = sp.symbols("l_x l_y l_z", real=True)
gx, gy, gz = sp.symbols("g_x g_y g_z", real=True)
e, de = sp.symbols("e Delta_e", real=True)
m, M, I = sp.symbols("m M I", real=True)  # noqa: E741 (the seed's I)
m_de, M_de, I_de = sp.symbols("m_de M_de I_de", real=True)
rho = sp.symbols("rho", real=True)

# time rates of every time-dependent symbol (exact chain rule); eq. (28) for v_o
RATES = {
    b: bd, z: zd, bd: bdd, zd: zdd,
    psi: Om, Om: Omd,
    th: thd, thd: thdd,
    vx: ax + R * vy - Q * vz,
    vy: ay - R * vx + P * vz,
    vz: az - P * vy + Q * vx,
    P: Pd, Q: Qd, R: Rd,
}


def Dt(expr):
    """Total time derivative of a scalar sympy expression (chain rule over RATES)."""
    out = 0
    fs = expr.free_symbols
    for s_, rate in RATES.items():
        if s_ in fs:
            out += sp.diff(expr, s_) * rate
    return out


def Dt_vec(v):
    return sp.Matrix([Dt(c) for c in v])


# ----------------------------------------------------------------------------------
# kinematics from the seed
# ----------------------------------------------------------------------------------
def position_outer(seq):
    """Position of an element of the outboard segment, rho measured from the outer hinge."""
    sb, cb, sz, cz, sps, cps = sp.sin(b), sp.cos(b), sp.sin(z), sp.cos(z), sp.sin(psi), sp.cos(psi)
    if seq == "LFP":  # eq. (2), e = e_zeta, rho = r_beta
        D = de + rho * cb
        return sp.Matrix([
            -D * sz * sps - (e + D * cz) * cps,
            -D * sz * cps + (e + D * cz) * sps,
            -rho * sb,
        ])
    if seq == "FPL":  # eq. (14), e = e_beta, rho = r_zeta
        st, ct = sp.sin(th), sp.cos(th)
        S = e + de * cb + rho * cb * cz + rho * sb * sz * st
        return sp.Matrix([
            -S * cps - rho * ct * sz * sps,
            S * sps - rho * ct * sz * cps,
            -de * sb - rho * (cz * sb - cb * sz * st),
        ])
    if seq == "FLP":  # eq. (19)
        S = e + de * cb + rho * cb * cz
        return sp.Matrix([
            -S * cps - rho * sz * sps,
            S * sps - rho * sz * cps,
            -(de + rho * cz) * sb,
        ])
    raise ValueError(seq)


def position_inner(seq):
    """Position of an element between the hinges, rho measured from the inner hinge."""
    sb, cb, sz, cz, sps, cps = sp.sin(b), sp.cos(b), sp.sin(z), sp.cos(z), sp.sin(psi), sp.cos(psi)
    if seq == "LFP":  # eq. (2) with beta=0, r_beta=0, Delta e -> rho (appendix A, A1)
        return sp.Matrix([
            -rho * sz * sps - (e + rho * cz) * cps,
            -rho * sz * cps + (e + rho * cz) * sps,
            0,
        ])
    if seq in ("FPL", "FLP"):  # eq. (44), rho = r_beta
        return sp.Matrix([
            -(e + rho * cb) * cps,
            (e + rho * cb) * sps,
            -rho * sb,
        ])
    raise ValueError(seq)


def _affine_split(r):
    """Split r = h + rho*u exactly (checked)."""
    h = r.subs(rho, 0)
    u = sp.Matrix([sp.diff(c, rho) for c in r])
    assert all(sp.simplify(sp.expand(c)) == 0 for c in (r - h - rho * u)), "r not affine in rho"
    return h, u


W = sp.Matrix([P, Q, R])
RH = sp.Matrix([lx, ly, lz])
VO = sp.Matrix([vx, vy, vz])
G = sp.Matrix([gx, gy, gz])


def _segment_velocity(h, u):
    """V = V0 + rho*V1, eq. (5)/(7): dr/dt + v_o + w x (r_H + r)."""
    V0 = Dt_vec(h) + VO + W.cross(RH + h)
    V1 = Dt_vec(u) + W.cross(u)
    return V0, V1


# argument lists of the lambdified functions
_ARGS_STATE = (b, z, bd, zd, psi, Om, Omd, th, thd, thdd,
               vx, vy, vz, ax, ay, az, P, Q, R, Pd, Qd, Rd, lx, ly, lz, gx, gy, gz,
               e, de, m, M, I, m_de, M_de, I_de)


def _num_args(p, s, theta_dd=0.0):
    v = tuple(s.get("v", (0.0, 0.0, 0.0)))
    a = tuple(s.get("a", (0.0, 0.0, 0.0)))
    w = tuple(s.get("w", (0.0, 0.0, 0.0)))
    wd = tuple(s.get("w_d", (0.0, 0.0, 0.0)))
    hub_offset = tuple(s.get("l", (0.0, 0.0, 0.0)))
    g = tuple(s.get("g", (0.0, 0.0, 0.0)))
    return (float(s["beta"]), float(s["zeta"]), float(s.get("beta_d", 0.0)),
            float(s.get("zeta_d", 0.0)), float(s.get("psi", 0.0)), float(s["Omega"]),
            float(s.get("Omega_d", 0.0)), float(s.get("theta", 0.0)), float(s.get("theta_d", 0.0)),
            float(theta_dd), *map(float, v), *map(float, a), *map(float, w), *map(float, wd),
            *map(float, hub_offset), *map(float, g), float(p["e"]), float(p.get("de", 0.0)),
            float(p["m"]), float(p["M"]), float(p["I"]), float(p.get("m_de", 0.0)),
            float(p.get("M_de", 0.0)), float(p.get("I_de", 0.0)))


DERIVATION_TIMES: dict[str, float] = {}


@functools.lru_cache(maxsize=None)
def _derive(seq):
    """Symbolic derivation for one sequence; returns dict of lambdified functions."""
    if seq not in SEQUENCES:
        raise ValueError(f"unknown sequence {seq!r}")
    t0 = time.perf_counter()
    segs = [(position_outer(seq), (m, M, I)), (position_inner(seq), (m_de, M_de, I_de))]
    T = 0
    QG = [0, 0, 0]  # (beta, zeta, theta)
    hu = []
    VV = []
    for r, (m0, m1, m2) in segs:
        h, u = _affine_split(r)
        hu.append((h, u))
        V0, V1 = _segment_velocity(h, u)
        VV.append((V0, V1))
        T += sp.Rational(1, 2) * (m0 * V0.dot(V0) + 2 * m1 * V0.dot(V1) + m2 * V1.dot(V1))
        for k, qq in enumerate((b, z, th)):
            dh = sp.Matrix([sp.diff(c, qq) for c in h])
            du = sp.Matrix([sp.diff(c, qq) for c in u])
            QG[k] += m0 * G.dot(dh) + m1 * G.dot(du)

    # Lagrange (25a-b): E_q = d/dt(dT/dqd) - dT/dq   (inertial part only)
    E = []
    for qq, qqd in ((b, bd), (z, zd), (th, thd)):  # theta row: the pitch link's moment
        E.append(Dt(sp.diff(T, qqd)) - sp.diff(T, qq))
    # E is linear in (bdd, zdd, thdd); coefficient matrix and remainder
    A = [[sp.diff(Ei, x_) for x_ in (bdd, zdd, thdd)] for Ei in E]
    E0 = [Ei.subs({bdd: 0, zdd: 0, thdd: 0}) for Ei in E]
    # sanity: linearity
    for Ei, Ai, E0i in zip(E, A, E0):
        for row in Ai:
            assert not ({bdd, zdd, thdd} & row.free_symbols)

    f_A = sp.lambdify(_ARGS_STATE, A, modules="math", cse=True)
    f_E0 = sp.lambdify(_ARGS_STATE, E0, modules="math", cse=True)
    f_QG = sp.lambdify(_ARGS_STATE, QG, modules="math", cse=True)
    f_T = sp.lambdify(_ARGS_STATE, T, modules="math", cse=True)
    f_pos = [sp.lambdify(_ARGS_STATE + (rho,), list(r), modules="math") for r, _ in segs]
    f_vel = [sp.lambdify(_ARGS_STATE + (rho,), list(V0 + rho * V1), modules="math", cse=True)
             for V0, V1 in VV]
    DERIVATION_TIMES[seq] = time.perf_counter() - t0
    return dict(A=f_A, E0=f_E0, QG=f_QG, T=f_T, pos=f_pos, vel=f_vel,
                sym=dict(T=T, E=E, QG=QG, hu=hu, V=VV))


def derive_all():
    """Force derivation of all three sequences; returns {seq: seconds}."""
    for sq in SEQUENCES:
        _derive(sq)
    return dict(DERIVATION_TIMES)


# ----------------------------------------------------------------------------------
# numeric API
# ----------------------------------------------------------------------------------
def _seq(sequence):
    sq = sequence.upper().replace("-", "")
    if sq not in SEQUENCES:
        raise ValueError(f"unknown sequence {sequence!r}")
    return sq


def generalized_gravity(sequence, p, s):
    """(Q_beta_G, Q_zeta_G) = int g . dr/dq dm  (eq. 39), both segments."""
    d = _derive(_seq(sequence))
    qb, qz, _ = d["QG"](*_num_args(p, s))
    return float(qb), float(qz)


def _springs(p, s):
    Qb = (-float(p.get("K_beta", 0.0)) * s["beta"]
          - float(p.get("C_beta", 0.0)) * s.get("beta_d", 0.0))
    Qz = (-float(p.get("K_zeta", 0.0)) * s["zeta"]
          - float(p.get("C_zeta", 0.0)) * s.get("zeta_d", 0.0))
    qe = s.get("Q_extra", (0.0, 0.0))
    return Qb + float(qe[0]), Qz + float(qe[1])


def mass_matrix_and_rhs(sequence, p, s):
    """Return (A, rhs) with A @ (beta_dd, zeta_dd) = rhs, rows (beta eq., zeta eq.).

    For FPL, theta_dd = theta_dd_c - K1*beta_dd - K2*zeta_dd has been substituted, and the
    rows are those of the constrained system (theta row times d theta/d q added), unless
    s["theta_driven"] (the seed's printed form).  rhs contains gravity, springs, dampers and
    Q_extra.  Q_extra is the generalized force conjugate to (beta, zeta) of the constrained
    system, i.e. already projected on the total d r/d q (test/oracles/aero.py does so).
    """
    sq = _seq(sequence)
    d = _derive(sq)
    args = _num_args(p, s)
    A3 = d["A"](*args)  # 3x3 coefficients of (bdd, zdd, thdd), rows (beta, zeta, theta)
    E0 = d["E0"](*args)
    QG = d["QG"](*args)
    QS = _springs(p, s)
    if sq == "FPL":
        K1 = float(s.get("K1", 0.0))
        K2 = float(s.get("K2", 0.0))
        thddc = float(s.get("theta_dd_c", 0.0))
    else:
        K1 = K2 = thddc = 0.0
    link = 0.0 if (sq != "FPL" or s.get("theta_driven", False)) else 1.0
    A = np.empty((3, 2))
    rhs = np.empty(3)
    for i in range(3):
        A[i, 0] = A3[i][0] - K1 * A3[i][2]
        A[i, 1] = A3[i][1] - K2 * A3[i][2]
        rhs[i] = -E0[i] - A3[i][2] * thddc + QG[i] + (QS[i] if i < 2 else 0.0)
    dth = (-K1 * link, -K2 * link)  # d theta / d (beta, zeta) on the pitch link
    A2 = np.array([A[i] + dth[i] * A[2] for i in range(2)])
    rhs2 = np.array([rhs[i] + dth[i] * rhs[2] for i in range(2)])
    return A2, rhs2


def accelerations(sequence, p, s):
    """(beta_dd, zeta_dd) from Lagrange's equations (see module docstring)."""
    A, rhs = mass_matrix_and_rhs(sequence, p, s)
    det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    bdd_ = (rhs[0] * A[1, 1] - A[0, 1] * rhs[1]) / det
    zdd_ = (A[0, 0] * rhs[1] - A[1, 0] * rhs[0]) / det
    return float(bdd_), float(zdd_)


def kinetic_energy(sequence, p, s):
    """Numeric T (both segments).  Uses s['theta_d'] for FPL."""
    d = _derive(_seq(sequence))
    return float(d["T"](*_num_args(p, s)))


def positions(sequence, p, s, rho_value, segment="outer"):
    """Hub-body position of the element at span coordinate rho_value.

    segment 'outer': rho from the outer hinge; 'inner': rho from the inner hinge.
    """
    d = _derive(_seq(sequence))
    k = {"outer": 0, "inner": 1}[segment]
    return np.array(d["pos"][k](*_num_args(p, s), float(rho_value)), dtype=float)


def velocity(sequence, p, s, rho_value, segment="outer"):
    """Inertial velocity (hub-body components) of the element at rho_value, eq. (5)."""
    d = _derive(_seq(sequence))
    k = {"outer": 0, "inner": 1}[segment]
    return np.array(d["vel"][k](*_num_args(p, s), float(rho_value)), dtype=float)


if __name__ == "__main__":  # pragma: no cover
    for sq in SEQUENCES:
        t0 = time.perf_counter()
        _derive(sq)
        print(sq, f"{time.perf_counter() - t0:.2f} s")
