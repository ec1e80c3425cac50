"""Self-checks of the symbolic Lagrange oracle (test/oracles/lagrange.py).

Each test asserts a physical fact with an explicit tolerance; none of them uses the
numerical implementation in rotor_dynamics/.
"""
import math
import time

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from oracles import lagrange as L

SEQS = ("LFP", "FPL", "FLP")

BASE_P = dict(e=0.35, de=0.25, m=55.0, M=190.0, I=880.0, m_de=6.0, M_de=0.8, I_de=0.15,
              K_beta=0.0, K_zeta=0.0, C_beta=0.0, C_zeta=0.0)


def hover_state(**kw):
    s = dict(beta=0.0, zeta=0.0, beta_d=0.0, zeta_d=0.0, psi=0.7, Omega=27.0, Omega_d=0.0,
             theta=0.0, theta_d=0.0, theta_dd_c=0.0, K1=0.0, K2=0.0,
             v=(0.0, 0.0, 0.0), a=(0.0, 0.0, 0.0), w=(0.0, 0.0, 0.0), w_d=(0.0, 0.0, 0.0),
             l=(0.0, 0.0, 0.0), g=(0.0, 0.0, 0.0), Q_extra=(0.0, 0.0))
    s.update(kw)
    return s


def random_motion_state(rng, **kw):
    s = hover_state(
        beta=rng.uniform(-0.3, 0.3), zeta=rng.uniform(-0.2, 0.2),
        beta_d=rng.normal(), zeta_d=rng.normal(), psi=rng.uniform(0, 2 * math.pi),
        Omega=rng.uniform(20, 30), Omega_d=rng.normal(),
        theta=rng.uniform(-0.3, 0.3), theta_d=rng.normal(), theta_dd_c=rng.normal(),
        K1=rng.uniform(-0.5, 0.5), K2=rng.uniform(-0.5, 0.5),
        v=tuple(rng.normal(size=3) * 30), a=tuple(rng.normal(size=3) * 3),
        w=tuple(rng.normal(size=3) * 0.5), w_d=tuple(rng.normal(size=3)),
        l=tuple(rng.normal(size=3) * 2), g=tuple(rng.normal(size=3) * 9.81))
    s.update(kw)
    return s


def beta_dd_lag_locked(seq, p, s):
    """beta_dd from the flap row with zeta_dd = 0 (lag locked)."""
    A, rhs = L.mass_matrix_and_rhs(seq, p, s)
    return rhs[0] / A[0, 0]


def test_derivation_time():
    t0 = time.perf_counter()
    times = L.derive_all()
    total = time.perf_counter() - t0
    print("derivation times [s]:", {k: round(v, 2) for k, v in times.items()})
    assert set(times) == set(SEQS)
    assert sum(times.values()) < 60.0 and total < 60.0


# --------------------------------------------------------------------------------------
# 1. hover flap frequency  nu^2 = 1 + e M / I
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("seq", SEQS)
def test_hover_flap_frequency_coincident_hinges(seq):
    p = dict(BASE_P, de=0.0, m_de=0.0, M_de=0.0, I_de=0.0)
    Om = 27.0
    h = 1e-6

    def f(bb):
        return beta_dd_lag_locked(seq, p, hover_state(beta=bb, Omega=Om, theta=0.2))

    slope = (f(h) - f(-h)) / (2 * h)
    nu2 = 1.0 + p["e"] * p["M"] / p["I"]
    assert abs(f(0.0)) < 1e-12
    assert slope == pytest.approx(-nu2 * Om ** 2, rel=1e-6)


@pytest.mark.parametrize("seq", SEQS)
def test_hover_flap_frequency_separated_hinges(seq):
    """Check the hover flap frequency with separated hinges.

    With Delta e > 0 the flap frequency is that of the rigid body outboard of the flap
    hinge: LFP -> offset e+de with (M, I); FPL/FLP -> offset e with the composite moments
    of the outboard + inboard segments about the flap hinge.
    """
    p = dict(BASE_P)
    Om = 25.0
    h = 1e-6

    def f(bb):
        return beta_dd_lag_locked(seq, p, hover_state(beta=bb, Omega=Om, theta=-0.15))

    slope = (f(h) - f(-h)) / (2 * h)
    e, de, m, M, I = (p[k] for k in ("e", "de", "m", "M", "I"))  # noqa: E741 (the seed's I)
    if seq == "LFP":
        nu2 = 1.0 + (e + de) * M / I
    else:
        Mt = M + de * m + p["M_de"]
        It = I + 2 * de * M + de ** 2 * m + p["I_de"]
        nu2 = 1.0 + e * Mt / It
    assert slope == pytest.approx(-nu2 * Om ** 2, rel=1e-6)


# --------------------------------------------------------------------------------------
# 2. eq. (37): without lag motion all three sequences give the same flapping dynamics
# --------------------------------------------------------------------------------------
def eq37_beta_dd(e_b, Mb, Ib, s):
    """Evaluate the seed's printed eq. (37), Q_beta = gravity of eq. (47)/(C3) at zeta = 0."""
    b, psi, Om = s["beta"], s["psi"], s["Omega"]
    ax, ay, az = s["a"]
    P, Q, R = s["w"]
    Pd, Qd, Rd = s["w_d"]
    lx, ly, lz = s["l"]
    gx, gy, gz = s["g"]
    sb, cb, sps, cps = math.sin(b), math.cos(b), math.sin(psi), math.cos(psi)
    rhs = (-Om ** 2 * (e_b * Mb * sb + 0.5 * Ib * math.sin(2 * b))
           - ((ax * cps - ay * sps) * sb - az * cb) * Mb
           + 2 * Om * (P * cps * cb - Q * sps * cb + R * sb) * (Mb * e_b + Ib * cb)
           + ((Qd + P * R) * cps * sb + (Pd - Q * R) * sps * sb + (P ** 2 + Q ** 2) * cb)
           * (-Mb * lz + Ib * sb) + ((Rd - P * Q) * cps * sb - (P ** 2 + R ** 2) * sps * sb
                                     + (Pd + Q * R) * cb) * (Mb * (ly + e_b * sps) + Ib * sps * cb)
           + ((Q ** 2 + R ** 2) * cps * sb + (P * Q + Rd) * sps * sb - (Qd - P * R) * cb)
           * (Mb * (lx - e_b * cps) - Ib * cps * cb))
    QG = Mb * ((gx * cps - gy * sps) * sb - gz * cb)
    return (rhs + QG) / Ib


@pytest.mark.parametrize("k", range(5))
def test_eq37_all_sequences_agree_without_lag(k):
    rng = np.random.default_rng(100 + k)
    s = random_motion_state(rng, zeta=0.0, zeta_d=0.0)
    p = dict(BASE_P)
    e, de, m, M, I = (p[k_] for k_ in ("e", "de", "m", "M", "I"))  # noqa: E741 (the seed's I)
    # (a) LFP with hinge separation == a blade flapping about a hinge at e + de;
    #     LFP's inboard segment does not enter the flap equation (appendix A)
    b_lfp = beta_dd_lag_locked("LFP", p, s)
    p_eq = dict(p, e=e + de, de=0.0, m_de=0.0, M_de=0.0, I_de=0.0)
    b_flp0 = beta_dd_lag_locked("FLP", p_eq, s)
    b_fpl0 = beta_dd_lag_locked("FPL", p_eq, s)
    ref_a = eq37_beta_dd(e + de, M, I, s)
    for val in (b_flp0, b_fpl0, ref_a):
        assert b_lfp == pytest.approx(val, rel=1e-10, abs=1e-9)
    # (b) FLP/FPL with hinge separation and inboard segment == one rigid blade about the
    #     flap hinge with composite moments; FPL pitch (theta, theta_d, theta_dd, K1) drops out
    Mt = M + de * m + p["M_de"]
    It = I + 2 * de * M + de ** 2 * m + p["I_de"]
    b_flp = beta_dd_lag_locked("FLP", p, s)
    b_fpl = beta_dd_lag_locked("FPL", p, s)
    b_fpl_th = beta_dd_lag_locked("FPL", p,
                                  dict(s, theta=0.4, theta_d=-2.0, theta_dd_c=5.0, K1=0.9))
    b_lfp_c = beta_dd_lag_locked("LFP", dict(p, de=0.0, M=Mt, I=It), s)
    ref_b = eq37_beta_dd(e, Mt, It, s)
    for val in (b_fpl, b_fpl_th, b_lfp_c, ref_b):
        assert b_flp == pytest.approx(val, rel=1e-10, abs=1e-9)


# --------------------------------------------------------------------------------------
# 3. gravity generalized force = -dU/dq,  U = -int g.r dm
# --------------------------------------------------------------------------------------
def grav_potential(seq, p, s):
    U = 0.0
    g = np.array(s["g"])
    for seg, (m0, m1) in (("outer", (p["m"], p["M"])), ("inner", (p["m_de"], p["M_de"]))):
        h = L.positions(seq, p, s, 0.0, seg)
        u = L.positions(seq, p, s, 1.0, seg) - h
        U -= g @ (m0 * h + m1 * u)
    return U


@pytest.mark.parametrize("seq", SEQS)
@pytest.mark.parametrize("k", range(3))
def test_gravity_is_gradient_of_potential(seq, k):
    rng = np.random.default_rng(200 + k)
    s = random_motion_state(rng)
    p = dict(BASE_P)
    Qb, Qz = L.generalized_gravity(seq, p, s)
    d = 1e-5
    for name, Qnum in (("beta", Qb), ("zeta", Qz)):
        up = grav_potential(seq, p, dict(s, **{name: s[name] + d}))
        um = grav_potential(seq, p, dict(s, **{name: s[name] - d}))
        dU = (up - um) / (2 * d)
        assert Qnum == pytest.approx(-dU, rel=1e-7, abs=1e-9)


# --------------------------------------------------------------------------------------
# 4. energy: Jacobi integral T2 - T0 + V_spring is conserved (steady rotation, no body motion)
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("seq", SEQS)
def test_jacobi_integral_conserved(seq):
    p = dict(BASE_P, K_beta=4000.0, K_zeta=9000.0)
    Om = 27.0
    base = hover_state(Omega=Om, theta=0.15 if seq == "FPL" else 0.0)

    def st(t, y):
        return dict(base, beta=y[0], zeta=y[1], beta_d=y[2], zeta_d=y[3], psi=0.3 + Om * t)

    def rhs(t, y):
        bdd, zdd = L.accelerations(seq, p, st(t, y))
        return [y[2], y[3], bdd, zdd]

    def jacobi(t, y):
        s = st(t, y)
        T = L.kinetic_energy(seq, p, s)
        Tm = L.kinetic_energy(seq, p, dict(s, beta_d=-y[2], zeta_d=-y[3]))
        T0 = L.kinetic_energy(seq, p, dict(s, beta_d=0.0, zeta_d=0.0))
        T2 = 0.5 * (T + Tm) - T0
        V = 0.5 * p["K_beta"] * y[0] ** 2 + 0.5 * p["K_zeta"] * y[1] ** 2
        return T2 - T0 + V, T2

    y0 = [0.12, -0.05, 1.5, 0.8]
    sol = solve_ivp(rhs, (0.0, 0.6), y0, method="DOP853", rtol=1e-11, atol=1e-12,
                    dense_output=False, t_eval=np.linspace(0.0, 0.6, 61))
    assert sol.success
    vals = np.array([jacobi(t, sol.y[:, i]) for i, t in enumerate(sol.t)])
    h, T2 = vals[:, 0], vals[:, 1]
    # the motion exchanges energy substantially (non-trivial test) ...
    assert T2.max() - T2.min() > 0.05 * T2.max()
    # ... while the Jacobi integral stays constant
    assert np.max(np.abs(h - h[0])) <= 1e-8 * abs(h[0])
    assert np.max(np.abs(h - h[0])) <= 1e-6 * T2.max()


# --------------------------------------------------------------------------------------
# 5. appendix A statements: the inboard segment of LFP only affects the lag equation,
#    the inboard segment of FPL/FLP only affects the flap equation
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("seq", SEQS)
def test_inboard_segment_enters_one_equation_only(seq):
    rng = np.random.default_rng(7)
    s = random_motion_state(rng)
    p1 = dict(BASE_P)
    p0 = dict(BASE_P, m_de=0.0, M_de=0.0, I_de=0.0)
    A1, r1 = L.mass_matrix_and_rhs(seq, p1, s)
    A0, r0 = L.mass_matrix_and_rhs(seq, p0, s)
    row_unaffected = 0 if seq == "LFP" else 1
    row_affected = 1 - row_unaffected
    np.testing.assert_allclose(A1[row_unaffected], A0[row_unaffected], rtol=1e-12, atol=1e-9)
    assert r1[row_unaffected] == pytest.approx(r0[row_unaffected], rel=1e-12, abs=1e-9)
    assert abs(r1[row_affected] - r0[row_affected]) > 1e-3


# --------------------------------------------------------------------------------------
# 6. kinematics: inertial velocity equals the time derivative of the inertial position
#    (rigid body motion of the hub-body frame integrated by finite differences is overkill;
#    check instead the relative part: V - v_o - w x (r_H + r) = dr/dt along a perturbation)
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("seq", SEQS)
def test_relative_velocity_is_time_derivative_of_position(seq):
    rng = np.random.default_rng(11)
    s = random_motion_state(rng)
    p = dict(BASE_P)
    dt = 1e-6
    rates = dict(beta="beta_d", zeta="zeta_d", psi="Omega", theta="theta_d")

    def shifted(sign):
        return dict(s, **{k: s[k] + sign * dt * s[v] for k, v in rates.items()})

    for seg in ("outer", "inner"):
        for rr in (0.0, 0.7, 3.0):
            drdt = (L.positions(seq, p, shifted(+1), rr, seg)
                    - L.positions(seq, p, shifted(-1), rr, seg)) / (2 * dt)
            r = L.positions(seq, p, s, rr, seg)
            V = L.velocity(seq, p, s, rr, seg)
            rel = V - np.array(s["v"]) - np.cross(np.array(s["w"]), np.array(s["l"]) + r)
            np.testing.assert_allclose(rel, drdt, rtol=1e-7, atol=1e-6)


# --------------------------------------------------------------------------------------
# 7. seed statement before eq. (31): F-L-P equations are the F-P-L equations with
#    theta = theta_d = theta_dd = 0 (both rows, full 2x2 solve, all aircraft motion)
# --------------------------------------------------------------------------------------
@pytest.mark.parametrize("k", range(4))
def test_fpl_reduces_to_flp_at_zero_pitch(k):
    rng = np.random.default_rng(300 + k)
    s = random_motion_state(rng, theta=0.0, theta_d=0.0, theta_dd_c=0.0, K1=0.0, K2=0.0)
    p = dict(BASE_P, K_beta=500.0, K_zeta=800.0, C_beta=30.0, C_zeta=60.0)
    a_fpl = L.accelerations("FPL", p, s)
    a_flp = L.accelerations("FLP", p, s)
    assert a_fpl == pytest.approx(a_flp, rel=1e-10, abs=1e-9)
    # and pitch does matter when it is non-zero (the lag row differs)
    a_fpl_th = L.accelerations("FPL", p, dict(s, theta=0.3))
    assert abs(a_fpl_th[1] - a_flp[1]) > 1e-3
