"""Validate the blade-element aerodynamics, inflow models and hub loads.

Against the closed forms of shared/REFERENCE-DATA.md §1.3-1.5 (conventions: hub-body x fwd, y
right, z down; ψ from aft in the sense of rotation; β up; λ positive down; θ1c = −A1s, θ1s = −B1s;
p right wing down, q nose up).

The closed forms are small-angle, linear theory (exact in ē). The model is not: it uses atan2,
the full U, the built-in airfoil with stall and reverse flow, and the exact kinematics (cos β
etc.). Every tolerance below is therefore the *expected truncation* of the closed form, estimated
separately (analytically, or with an exactly solved linear reference), times a safety factor of
about 2-3, plus round-off. `python test/test_aero_validation.py` prints every compared quantity
(this is how docs/validation_aero.md was produced).

Test rotor (not a real one; chosen so that γ ≈ 8 and σ ≈ 0.08 like the UH-60): R = 8 m,
c = 0.5 m, N = 4, Ω = 27 rad/s, uniform blade of 84 kg from the hinge to the tip, a = 5.73,
no cut-out, B = 1, coincident hinges (L-F-P, Δe = 0). The lag hinge is "locked" with a spring
giving ν_ζ = 6/rev and a 50 % damper: that keeps ζ ~ 1e-4 rad (its O(ζ) effect on the flap
response is a phase shift of the blade azimuth, ≤ 1e-4 relative) while the lag mode stays well
inside RK4's stability region at the default 5° azimuth step (ν_ζ Δψ = 0.52).
"""
from __future__ import annotations

import csv
import functools
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from rotor_dynamics.core import airfoil as airfoil_mod  # noqa: E402
from rotor_dynamics.core.airfoil import BuiltinAirfoil, TableAirfoil  # noqa: E402
from rotor_dynamics.core.dynamics import Motion  # noqa: E402
from rotor_dynamics.core.inflow import gain_matrix, steady_uniform  # noqa: E402
from rotor_dynamics.core.rotor import Rotor, RotorInputs  # noqa: E402

R, CHORD, OMEGA, MASS, A_SLOPE, RHO, NB = 8.0, 0.5, 27.0, 84.0, 5.73, 1.225, 4
G = 9.80665
NU_LAG = 6.0            # lag "lock": rotating lag frequency, per rev
# (check, quantity, closed form, model, tolerance, why) for the docs table
REPORT: list[tuple] = []


# ---------------------------------------------------------------------------------------------
# closed-form helpers
# ---------------------------------------------------------------------------------------------
def mass_moments(ebar: float):
    """(M_β, I_β) of the uniform blade about a hinge at ē R (mass from the hinge to the tip)."""
    L = R * (1.0 - ebar)
    return MASS * L / 2.0, MASS * L * L / 3.0


def gamma(ebar: float) -> float:
    """Lock number ρ a c R⁴ / I_β, I_β about the flap hinge (REFERENCE §1.3 normalisation)."""
    return RHO * A_SLOPE * CHORD * R**4 / mass_moments(ebar)[1]


def sigma(N: int = NB) -> float:
    return N * CHORD / (math.pi * R)


def integ(coeffs, lo: float, hi: float) -> float:
    """∫_lo^hi Σ coeffs[k] x^k dx, exact."""
    P = np.polynomial.Polynomial(coeffs).integ()
    return float(P(hi) - P(lo))


def poly_mul(*ps):
    out = np.polynomial.Polynomial([1.0])
    for p in ps:
        out = out * np.polynomial.Polynomial(p)
    return out.coef


def nu2(ebar: float, K_beta: float = 0.0) -> float:
    Mb, Ib = mass_moments(ebar)
    return 1.0 + ebar * R * Mb / Ib + K_beta / (Ib * OMEGA**2)


def damping_C(ebar: float) -> float:
    return gamma(ebar) / 8.0 * (1 - ebar) ** 3 * (1 + ebar / 3.0)


def rate_K(ebar: float) -> float:
    return gamma(ebar) / 8.0 * (1 - ebar) ** 2 * (1 + 2 * ebar / 3.0 + ebar**2 / 3.0)


def hover_closed(ebar, theta0, twist, lam, g=0.0, K_beta=0.0):
    """§1.3 coning (with the gravity term) and the ē-exact blade-element C_T and profile C_Q."""
    Mb, Ib = mass_moments(ebar)
    F0 = gamma(ebar) / 2.0 * integ(poly_mul([-ebar, 1.0], [0.0, -lam, theta0, twist]), ebar, 1.0)
    beta0 = (F0 - g * Mb / (Ib * OMEGA**2)) / nu2(ebar, K_beta)
    CT = sigma() * A_SLOPE / 2.0 * integ([0.0, -lam, theta0, twist], ebar, 1.0)
    return beta0, CT


def rate_closed(ebar, pbar, qbar, K_beta=0.0):
    """§1.3 steady flapping response to hover body rates."""
    Mb, Ib = mass_moments(ebar)
    eps = ebar * R * Mb / Ib
    C, K = damping_C(ebar), rate_K(ebar)
    d = nu2(ebar, K_beta) - 1.0
    Ac = K * qbar + 2 * (1 + eps) * pbar
    As = K * pbar - 2 * (1 + eps) * qbar
    den = d * d + C * C
    return (d * Ac - C * As) / den, (C * Ac + d * As) / den


def forward_closed(mu, th0, thtw, th1c, th1s, lam, pb, qb):
    """§1.4 first-harmonic flapping and §1.5 thrust (ē = 0, ν = 1)."""
    gam = gamma(0.0)
    b0 = gam * (th0 * (1 + mu**2) / 8 + thtw * (0.1 + mu**2 / 12) + mu * th1s / 6 + mu * pb / 12
                - lam / 6)
    b1c = -((8 / 3) * mu * th0 + 2 * mu * thtw - 2 * mu * lam + (1 + 1.5 * mu**2) * th1s + pb
            - 16 * qb / gam) / (1 - mu**2 / 2)
    b1s = th1c - (4 / 3) * mu * b0 / (1 + mu**2 / 2) + (qb + 16 * pb / gam) / (1 + mu**2 / 2)
    CT = sigma() * A_SLOPE / 2 * (th0 * (1 / 3 + mu**2 / 2) + thtw * (1 + mu**2) / 4
                                  + mu * th1s / 2 - lam / 2 + mu * pb / 4)
    return np.array([b0, b1c, b1s, CT])


_GX, _GW = np.polynomial.legendre.leggauss(6)  # exact for the degree-≤5 x-integrands below


def linear_periodic(mu, th0, thtw, th1c, th1s, lam, pb, qb, reverse_weight=1.0):
    """Return the *exact* periodic solution of the linear flap equation behind §1.4.

    ē = 0, ν = 1:

        β'' + β = (γ/2) ∫₀¹ w x u_T (θ u_T − u_P) dx + 2(p̄ cos ψ − q̄ sin ψ)

    with u_T = x + μ sin ψ, u_P = λ + xβ' + μβ cos ψ − x(p̄ sin ψ + q̄ cos ψ), and the same
    integrand (without x) for C_T. w = 1 is the theory of §1.4/§1.5 exactly, without the 1P
    harmonic truncation. w = `reverse_weight` inside the reverse-flow circle (u_T < 0) models the
    reversed airfoil: there the built-in airfoil has slope a/2 about the reversed chord and the
    lift changes sign relative to the forward-flow formula, i.e. w = −1/2 (Johnson's u_T|u_T|
    form would be w = −1). The x-integral is split at u_T = 0 and done exactly by Gauss-Legendre;
    periodicity is imposed exactly through the monodromy matrix. Returns (β0, β1c, β1s, C_T).
    """
    gam = gamma(0.0)

    def integrands(psi, b, bd):
        s, c = math.sin(psi), math.cos(psi)
        xr = min(max(-mu * s, 0.0), 1.0)
        out = np.zeros(2)
        for lo, hi, w in ((0.0, xr, reverse_weight), (xr, 1.0, 1.0)):
            if hi <= lo:
                continue
            x = lo + (hi - lo) * (_GX + 1) / 2
            wq = w * (hi - lo) * _GW / 2
            uT = x + mu * s
            uP = lam + x * bd + mu * b * c - x * (pb * s + qb * c)
            th = th0 + thtw * x + th1c * c + th1s * s
            lift = uT * (th * uT - uP)
            out += [np.sum(wq * x * lift), np.sum(wq * lift)]
        return out

    def f(psi, z):
        b, bd = z
        return [bd, -b + gam / 2 * integrands(psi, b, bd)[0]
                + 2 * (pb * math.cos(psi) - qb * math.sin(psi))]

    T = 2 * math.pi

    def flow(z0):
        return solve_ivp(f, (0, T), z0, rtol=1e-11, atol=1e-13, method="DOP853").y[:, -1]

    zp = flow([0.0, 0.0])
    Phi = np.column_stack([flow([1.0, 0.0]) - zp, flow([0.0, 1.0]) - zp])
    z0 = np.linalg.solve(np.eye(2) - Phi, zp)
    psis = np.arange(144) * T / 144
    sol = solve_ivp(f, (0, T), z0, rtol=1e-11, atol=1e-13, method="DOP853", t_eval=psis)
    b, bd = sol.y
    ct = np.mean([integrands(p, bb, bdd)[1] for p, bb, bdd in zip(psis, b, bd)])
    return np.array([b.mean(), 2 * np.mean(b * np.cos(psis)), 2 * np.mean(b * np.sin(psis)),
                     sigma() * A_SLOPE / 2 * ct])


# ---------------------------------------------------------------------------------------------
# model helpers
# ---------------------------------------------------------------------------------------------
def params(ebar=0.0, N=NB, K_beta=0.0, **kw):
    Mb, Ib = mass_moments(ebar)
    K_lag = NU_LAG**2 * Ib * OMEGA**2  # ν_ζ² ≈ K/(I Ω²) (+ the small e M/I term)
    p = dict(hinge_sequence="LFP", num_blades=N, radius=R, chord=CHORD, root_cutout=0.0,
             tip_loss_factor=1.0, twist=0.0, hinge_offset=ebar * R, hinge_separation=0.0,
             blade_mass=MASS, air_density=RHO, lift_curve_slope=A_SLOPE,
             drag_coefficients=[0.0, 0.0, 0.0], num_elements=10, inflow_model="prescribed",
             inflow_ratio=0.0, rotor_speed=OMEGA, flap_spring=K_beta, lag_spring=K_lag,
             lag_damper=2 * 0.5 * math.sqrt(K_lag * Ib), speed_of_sound=1e9)
    p.update(kw)
    return p


def inputs(mu=0.0, lam_free=0.0, pbar=0.0, qbar=0.0, theta0=0.0, th1c=0.0, th1s=0.0, g=0.0,
           Omega=OMEGA):
    """Return hub-body inputs: velocity (μΩR, 0, −λ_f ΩR) gives λ_f = −v_z/(ΩR).

    λ_f is positive down, as in inflow.py.
    """
    OR = Omega * R
    motion = Motion(velocity=np.array([mu * OR, 0.0, -lam_free * OR]),
                    omega=np.array([pbar * Omega, qbar * Omega, 0.0]),
                    gravity=np.array([0.0, 0.0, g]))
    return RotorInputs(motion=motion, rotor_speed=Omega, collective=theta0, lateral_cyclic=-th1c,
                       longitudinal_cyclic=-th1s)


def set_flapping(rotor, y, b0, b1c, b1s):
    N = rotor.N
    psi = y[4 * N] + rotor.blade_offsets
    y[:N] = b0 + b1c * np.cos(psi) + b1s * np.sin(psi)
    y[2 * N:3 * N] = OMEGA * (-b1c * np.sin(psi) + b1s * np.cos(psi))
    return y


def march(rotor, u, y, revs):
    """Integrate RK4 at the rotor's azimuth step for `revs` revolutions.

    Return y and the number of steps per rev.
    """
    dt = rotor.time_step(u.rotor_speed)
    n = int(round(2 * math.pi / (u.rotor_speed * dt)))

    def fn(t):
        return u

    for i in range(int(round(revs * n))):
        y = rotor.step(y, i * dt, dt, fn)
    return y, n


def last_revolution(rotor, u, y, n, end_state=False):
    """Sample one more revolution: ψ, β of blade 1, the Evaluation and HubLoads at each step."""
    dt = rotor.time_step(u.rotor_speed)

    def fn(t):
        return u

    out = []
    for i in range(n):
        ev = rotor.evaluate(y, u)
        out.append((y[4 * rotor.N], y[0], y.copy(), ev, rotor.hub_loads(y, u, ev)))
        y = rotor.step(y, i * dt, dt, fn)
    return (out, y) if end_state else out


def harmonics(samples):
    psi = np.array([s[0] for s in samples])
    b = np.array([s[1] for s in samples])
    return np.array([b.mean(), 2 * np.mean(b * np.cos(psi)), 2 * np.mean(b * np.sin(psi))])


def hover_equilibrium(rotor, u, with_inflow=False):
    """Steady hover: all blades at the same (β, ζ[, λ0]) with zero rates; solved by Newton."""
    N = rotor.N

    def state(z):
        y = rotor.initial_state(0.3)
        y[:N], y[N:2 * N] = z[0], z[1]
        if with_inflow:
            y[4 * N + 1] = z[2]
        return y

    def resid(z):
        ev = rotor.evaluate(state(z), u)
        r = [ev.accel[0, 0] / OMEGA**2, ev.accel[0, 1] / OMEGA**2]
        return r + ([ev.lam_dot[0] / OMEGA] if with_inflow else [])

    z0 = [0.03, 0.0] + ([0.04] if with_inflow else [])
    z, info, ier, msg = fsolve(resid, z0, xtol=1e-13, full_output=True)
    assert ier == 1, msg
    y = state(z)
    ev = rotor.evaluate(y, u)
    assert np.max(np.abs(ev.accel)) < 1e-9 * OMEGA**2  # a true equilibrium, every blade
    return y, ev


def record(check, quantity, closed, model, tol, why):
    REPORT.append((check, quantity, closed, model, tol, why))


def check_close(check, quantity, model, closed, tol, why):
    record(check, quantity, closed, model, tol, why)
    assert abs(model - closed) <= tol, \
        f"{check} {quantity}: model {model!r} vs closed form {closed!r}, |diff| " \
        f"{abs(model - closed):.3g} > tol {tol:.3g}"


# =============================================================================================
# 1. Hover: coning, thrust, torque
# =============================================================================================
# θ0 = 0.07 rad, θtw = −0.04, λ = 0.01 keep the truncation small. Expected truncation:
# * coning: the centrifugal moment goes as sin β cos β (β(1 − 2β²/3)) and the lift moment as
#   cos²β (u_T = Ωρ cos β, u_P = λΩR cos β): relative O(β0²) (≈ −β0²/3 net, 2e-4 at β0 = 0.025);
# * thrust: T = Σ L cos β with L ∝ cos²β, so C_T ∝ cos³β ≈ 1 − 1.5 β0² (2e-3); atan and U add
#   O(φ²) with φ = λ/x < 0.2 outboard of x = 5λ; inboard of 5λ (ē = 0) the model's airfoil
#   stalls where linear theory does not; that strip carries |∫₀^{5λ}(θx² − λx)dx| ≈ 1.2e-3 of the
#   C_T integral.
# Tolerances: β0² relative (β0, 3x the estimate), 2.5 β0² + 2·(root-strip share) relative (C_T).
HOVER_CASES = [  # (ē, gravity, flap spring as ν_β² − 1 − ε)
    (0.0, 0.0, 0.0),
    (0.0, G, 0.0),
    (0.05, 0.0, 0.0),
    (0.05, G, 0.1),
]


def _root_strip_share(ebar, theta0, lam, twist=0.0):
    if ebar >= 5 * lam:
        return 0.0
    strip = integ([0.0, -lam, theta0, twist], ebar, 5 * lam)
    return abs(strip) / abs(integ([0.0, -lam, theta0, twist], ebar, 1.0))


@pytest.mark.parametrize("ebar,g,spring", HOVER_CASES)
def test_hover_coning_and_thrust(ebar, g, spring):
    theta0, twist, lam = 0.07, -0.04, 0.01
    K_beta = spring * mass_moments(ebar)[1] * OMEGA**2
    rotor = Rotor(params(ebar, K_beta=K_beta, inflow_ratio=lam, twist=twist))
    u = inputs(theta0=theta0, g=g)
    y, ev = hover_equilibrium(rotor, u)
    beta0, CT = hover_closed(ebar, theta0, twist, lam, g=g, K_beta=K_beta)
    if ebar == 0.0:  # the ē-exact integrals reduce to the textbook forms of §1.3 / §1.5
        gam, th75 = gamma(0.0), theta0 + 0.75 * twist
        assert abs(beta0 * nu2(0.0, K_beta)
                   + g * mass_moments(0.0)[0] / (mass_moments(0.0)[1] * OMEGA**2)
                   - gam * (theta0 / 8 + twist / 10 - lam / 6)) < 1e-14
        assert abs(CT - sigma() * A_SLOPE / 2 * (theta0 / 3 + twist / 4 - lam / 2)) < 1e-15
        assert abs(CT - sigma() * A_SLOPE / 6 * (th75 - 1.5 * lam)) < 1e-15
    tag = f"hover ē={ebar} g={g:.2f} Kβ'={spring}"
    check_close(tag, "β0", y[0], beta0, 1.0 * beta0**2 * abs(beta0),
                "O(β0²) from sin β cos β and cos²β (≈ β0²/3)")
    tol_ct = (2.5 * y[0] ** 2 + 2 * _root_strip_share(ebar, theta0, lam, twist)) * CT
    check_close(tag, "C_T", ev.coeffs[0], CT, tol_ct,
                "cos³β (1.5β0²) and the stalled root strip x < 5λ")
    # Hub thrust = aerodynamic thrust − the blades' weight at equilibrium (Newton-Euler, exact).
    hl = rotor.hub_loads(y, u, ev)
    norm = RHO * math.pi * R**2 * (OMEGA * R) ** 2
    assert abs(hl.thrust - (ev.coeffs[0] * norm - rotor.N * MASS * g)) < 1e-9 * norm * CT
    # Equal blades in hover: no in-plane force and no hub moment except the torque.
    assert np.max(np.abs(hl.force[:2])) < 1e-9 * norm * CT
    assert np.max(np.abs(hl.moment[:2])) < 1e-9 * norm * CT * R


def test_hover_time_march_reaches_equilibrium():
    """The RK4 march from rest lands on the Newton equilibrium (hover is a fixed point of RK4).

    Transients decay as exp(−C/2 ψ) (C = γ/8 ≈ 1): after 4 rev, e^{−12.6} ≈ 3e-6 of β0.
    """
    rotor = Rotor(params(0.05, inflow_ratio=0.01))
    u = inputs(theta0=0.05, g=G)
    y_eq, _ = hover_equilibrium(rotor, u)
    y, _ = march(rotor, u, rotor.initial_state(), 4)
    assert np.allclose(y[:rotor.N], y_eq[0], rtol=1e-4, atol=0)


@pytest.mark.parametrize("ebar", [0.0, 0.05])
def test_hover_torque_profile_plus_induced(ebar):
    """C_Q = σ c_d0 (1 − ē⁴)/8 + λ C_T (uniform λ; C_T the model's).

    Expected truncation: profile U u_T = (Ωr)²(1 + φ²/2), and the induced part
    ∫ L φ r / (ρπR²(ΩR)²R) = λ C_T to O(φ²); the coned radius adds O(β0²) to both; drag also
    changes the lift by O(c_d φ) and the (1 − ē⁴) integral ignores the coned radius (O(β0²)).
    Tolerance 2.5 β0² C_Q + 2·(root strip share)·λC_T (see the thrust test).
    """
    theta0, lam, cd0 = 0.05, 0.01, 0.008
    rotor = Rotor(params(ebar, inflow_ratio=lam, drag_coefficients=[cd0, 0.0, 0.0]))
    u = inputs(theta0=theta0)
    y, ev = hover_equilibrium(rotor, u)
    hl = rotor.hub_loads(y, u, ev)
    norm = RHO * math.pi * R**2 * (OMEGA * R) ** 2 * R
    CQ = hl.torque / norm
    CT = ev.coeffs[0]
    CQ0 = sigma() * cd0 * (1 - ebar**4) / 8
    closed = CQ0 + lam * CT
    tol = 2.5 * y[0] ** 2 * closed + 2 * _root_strip_share(ebar, theta0, lam) * lam * CT
    check_close(f"hover ē={ebar} c_d0={cd0}", "C_Q", CQ, closed, tol,
                "O(φ²), O(β0²), stalled root strip")
    # The aerodynamic part carries all of it (inertial torque vanishes at equilibrium).
    assert abs(hl.aero_moment[2] - hl.torque) < 1e-9 * abs(hl.torque)
    assert abs(hl.power - hl.torque * OMEGA) < 1e-12 * abs(hl.power)
    record(f"hover ē={ebar} c_d0={cd0}", "C_Q profile share", CQ0, CQ - lam * CT, tol, "same")


# =============================================================================================
# 2. Free-decay flap damping
# =============================================================================================
@pytest.mark.parametrize("ebar", [0.0, 0.05])
def test_flap_free_decay(ebar):
    """Check the flap free decay.

    Released flap deflection in hover (θ = λ = 0, no gravity, drag off) decays with the
    rotating-frame eigenvalue s/Ω = −C/2 ± i √(ν² − C²/4), i.e. ζ_β = C/(2ν) (γ/16 at ē = 0).

    s is identified from the sampled response by an exact 2nd-order recurrence (Prony) fitted
    over 1.5 rev: for a linear 2nd-order system b_{k+1} = c1 b_k + c2 b_{k−1} holds exactly, and
    RK4's error in e^{sΔt} is (sΔt)⁵/120 ≈ 4e-8. β(0) = 0.005 rad: the non-linear terms (u_P/u_T
    = (x−ē)β'/x, cos β) are O(β²) ≈ 3e-5 relative. Tolerance 1e-3 on |s|.
    """
    rotor = Rotor(params(ebar))
    u = inputs()
    y = rotor.initial_state()
    y[:rotor.N] = 0.005
    dt = rotor.time_step(OMEGA)
    b = []
    for i in range(108):
        b.append(y[0])
        y = rotor.step(y, i * dt, dt, lambda t: u)
    b = np.array(b)
    A = np.column_stack([b[1:-1], b[:-2]])
    c1, c2 = np.linalg.lstsq(A, b[2:], rcond=None)[0]
    z = np.roots([1.0, -c1, -c2])
    s = np.log(z.astype(complex)) / (dt * OMEGA)
    s = s[np.argmax(s.imag)]
    C, n2 = damping_C(ebar), nu2(ebar)
    s_ref = complex(-C / 2, math.sqrt(n2 - C * C / 4))
    tag = f"free decay ē={ebar}"
    check_close(tag, "Re s/Ω", s.real, s_ref.real, 1e-3 * abs(s_ref), "O(β²), RK4 (sΔt)⁵")
    check_close(tag, "Im s/Ω", s.imag, s_ref.imag, 1e-3 * abs(s_ref), "O(β²), RK4 (sΔt)⁵")
    zeta = -s.real / abs(s)
    check_close(tag, "ζ_β", zeta, C / (2 * math.sqrt(n2)), 2e-3 * C, "from s")
    if ebar == 0.0:
        assert abs(C / 2 - gamma(0.0) / 16) < 1e-12


# =============================================================================================
# 3. Momentum inflow in hover
# =============================================================================================
@pytest.mark.parametrize("model", ["uniform", "pitt_peters"])
def test_hover_momentum_inflow(model):
    """Check the hover momentum inflow.

    uniform and pitt_peters settle on λ0 = √(C_T/2) with the C_T the model computes.

    The steady state (Newton) must satisfy it to solver precision; a march from λ0 + 20 % must
    converge to it: the coupled inflow-thrust mode decays at ≈ (σa/4 + 4λ)/(8/3π) ≈ 0.3 per
    radian of azimuth, so 6 rev leave e^{−11} ≈ 2e-5 of the initial 20 % (tolerance 1e-4 λ0).
    """
    rotor = Rotor(params(0.0, inflow_model=model, inflow_ratio=0.04, num_elements=12))
    u = inputs(theta0=0.10, g=G)
    y, ev = hover_equilibrium(rotor, u, with_inflow=True)
    lam0, CT = y[4 * rotor.N + 1], ev.coeffs[0]
    check_close(f"hover {model}", "λ0 (Newton)", lam0, math.sqrt(CT / 2), 1e-10,
                "solver precision")
    assert np.allclose(y[4 * rotor.N + 2:], 0.0)
    y[4 * rotor.N + 1] *= 1.2
    y, n = march(rotor, u, y, 6)
    ev = rotor.evaluate(y, u)
    lam0m = y[4 * rotor.N + 1]
    check_close(f"hover {model}", "λ0 (RK4, 6 rev)", lam0m, math.sqrt(ev.coeffs[0] / 2),
                1e-4 * lam0, "e^{-11} of a 20 % start error")
    assert abs(lam0m - lam0) < 1e-4 * lam0
    assert np.max(np.abs(y[4 * rotor.N + 2:])) < 1e-8  # no cyclic inflow in axisymmetric hover


def test_hover_momentum_inflow_with_tip_loss():
    """REFERENCE §1.5: momentum through the effective disc πB²R² gives λ_i = √(C_T/2)/B."""
    B = 0.97
    rotor = Rotor(params(0.0, inflow_model="uniform", inflow_ratio=0.04, num_elements=12,
                         tip_loss_factor=B))
    u = inputs(theta0=0.10)
    y, ev = hover_equilibrium(rotor, u, with_inflow=True)
    lam0, CT = y[4 * rotor.N + 1], ev.coeffs[0]
    assert abs(lam0 - math.sqrt(CT / 2) / B) < 1e-6 * lam0


# =============================================================================================
# 4. Rate-induced flapping in hover
# =============================================================================================
RATE_CASES = [(0.0, 0.0), (0.05, 0.0), (0.05, 0.1)]  # (ē, flap spring as ν² − 1 − ε)


@pytest.mark.parametrize("ebar,spring", RATE_CASES)
def test_rate_induced_flapping(ebar, spring):
    """Steady p̄ = 0.01, q̄ = −0.006 in hover with θ = λ = 0 (no coning): β1c, β1s from §1.3.

    With no coning the rates leave u_T unchanged to first order, so the response is linear up to
    O(p̄²) (centrifugal ω×(ω×r), 1e-4) and O(φ²) with φ = u_P/u_T ~ p̄ (1e-4). Started on the
    closed form, the 4-rev march leaves e^{−4πC/2} ≤ 1e-5 of any start error. Tolerance 2e-3 of
    the response amplitude.
    """
    pbar, qbar = 0.01, -0.006
    K_beta = spring * mass_moments(ebar)[1] * OMEGA**2
    rotor = Rotor(params(ebar, K_beta=K_beta, num_elements=8))
    u = inputs(pbar=pbar, qbar=qbar)
    b1c, b1s = rate_closed(ebar, pbar, qbar, K_beta)
    y = set_flapping(rotor, rotor.initial_state(), 0.0, b1c, b1s)
    y, n = march(rotor, u, y, 4)
    h = harmonics(last_revolution(rotor, u, y, n))
    amp = math.hypot(b1c, b1s)
    tag = f"rates ē={ebar} Kβ'={spring}"
    check_close(tag, "β1c", h[1], b1c, 2e-3 * amp, "O(p̄²), O(φ²)")
    check_close(tag, "β1s", h[2], b1s, 2e-3 * amp, "O(p̄²), O(φ²)")
    assert abs(h[0]) < 1e-3 * amp
    if ebar == 0.0:  # the textbook forms
        gam = gamma(0.0)
        assert (abs(b1c - (16 * qbar / gam - pbar)) < 1e-12
                and abs(b1s - (qbar + 16 * pbar / gam)) < 1e-12)


# =============================================================================================
# 5. Forward flight: §1.4 flapping and §1.5 thrust
# =============================================================================================
# θ0 = 0.10, θtw = −0.06 rad/R, λ = λ_i + λ_f = 0.01 + 0.01 (λ_f from the hub velocity, which
# also checks its sign), ē = 0, prescribed inflow. Error budget of the closed forms:
#  (a) 1P harmonic balance: closed form − exact periodic solution of the same linear equation
#      (linear_periodic, w = 1). Largest for β1s: 4 % at μ = 0.3.
#  (b) reverse flow, which §1.4/§1.5 leave out: inside u_T < 0 linear theory keeps
#      θu_T² − u_P u_T > 0, the model's reversed airfoil gives −1/2 of it (half slope, opposite
#      sign). Measured as linear_periodic(w = −1/2) − linear_periodic(w = 1). It is linear in the
#      controls, so no choice of small angles removes it: for C_T it is the λμ²/8 and 2μ³θ0/9π
#      reverse-circle integrals times 1.5 — −0.5 % at μ = 0.1, −4 % at μ = 0.3 here.
#  (c) small angles: O(β²) (cos³β in C_T, sin β cos β), atan and U = u_T √(1 + φ²), and the
#      stalled strip at the root where u_P/u_T = λ/x is not small (ē = 0, no cut-out; 4.5e-4 of
#      C_T measured in hover above), and the band |u_T| ≲ 5|u_P| around the reverse-flow circle
#      where the model's section is stalled. Measured: the residual model − (linear + reverse flow)
#      falls as the square of the controls (halving θ0, θtw, λ, cyclic and rates divides it by 2-7,
#      test_forward_flight_residual_is_second_order), so it is truncation, not a linear-order
#      discrepancy; the largest, 6.4e-3 of C_T, is in the cyclic case. Allowed: 3e-3 of the
#      largest flap harmonic, 1e-2 of C_T.
# The model must sit within (c) of the reverse-flow-corrected linear solution, and within
# (a) + (b) + (c) of the closed forms.
FF_CASES = [  # (μ, θ1c, θ1s, p̄, q̄)
    (0.1, 0.0, 0.0, 0.0, 0.0),
    (0.2, 0.0, 0.0, 0.0, 0.0),
    (0.3, 0.0, 0.0, 0.0, 0.0),
    (0.2, 0.02, -0.03, 0.004, -0.003),
]
FF_TH0, FF_TW, FF_LI, FF_LF = 0.10, -0.06, 0.01, 0.01


@functools.lru_cache(maxsize=None)
def forward_flight_run(mu, th1c, th1s, pb, qb):
    args = (mu, FF_TH0, FF_TW, th1c, th1s, FF_LI + FF_LF, pb, qb)
    closed = forward_closed(*args)
    exact = linear_periodic(*args)
    reverse = linear_periodic(*args, reverse_weight=-0.5)
    rotor = Rotor(params(0.0, twist=FF_TW, inflow_ratio=FF_LI))
    u = inputs(mu=mu, lam_free=FF_LF, pbar=pb, qbar=qb, theta0=FF_TH0, th1c=th1c, th1s=th1s)
    y = set_flapping(rotor, rotor.initial_state(), *closed[:3])
    y, n = march(rotor, u, y, 4)
    samples = last_revolution(rotor, u, y, n)
    assert abs(samples[0][3].lam_free - FF_LF) < 1e-12
    model = np.concatenate([harmonics(samples), [np.mean([s[3].coeffs[0] for s in samples])]])
    return closed, exact, reverse, model


@pytest.mark.parametrize("mu,th1c,th1s,pb,qb", FF_CASES)
def test_forward_flight_flapping_and_thrust(mu, th1c, th1s, pb, qb):
    closed, exact, reverse, model = forward_flight_run(mu, th1c, th1s, pb, qb)
    scale = np.max(np.abs(exact[:3]))
    tag = f"forward μ={mu}" + (f" θ1c={th1c} θ1s={th1s} p̄={pb} q̄={qb}" if th1c or th1s or pb
                               or qb else "")
    names = ["β0", "β1c", "β1s", "C_T"]
    for k in range(4):
        trunc = abs(closed[k] - exact[k])
        rev = abs(reverse[k] - exact[k])
        small = 3e-3 * scale if k < 3 else 1e-2 * abs(exact[3])
        check_close(tag, names[k], model[k], closed[k], trunc + rev + small,
                    f"(a) 1P {trunc:.1e} + (b) reverse flow {rev:.1e} + (c) {small:.1e}")
        record(tag, names[k] + " vs linear+reverse", reverse[k], model[k], small,
               "(c) small angles")
        assert abs(model[k] - reverse[k]) <= small, (names[k], model[k], reverse[k])


def test_forward_flight_residual_is_second_order():
    """Check that the forward flight residual is second order.

    Halving every control (θ0, θtw, λ, cyclic, rates) at μ = 0.3 must shrink the residual
    model − (linear theory + reverse flow) by well over 2 (it is O(ε²) relative, so ≈ 4): the
    agreement is then exact at linear order, and (c) above is small-angle truncation.
    """
    global FF_TH0, FF_TW, FF_LI, FF_LF
    rel = []
    saved = FF_TH0, FF_TW, FF_LI, FF_LF
    try:
        for s in (1.0, 0.5):
            FF_TH0, FF_TW, FF_LI, FF_LF = (v * s for v in saved)
            forward_flight_run.cache_clear()
            closed, exact, reverse, model = forward_flight_run(0.3, 0.0, 0.0, 0.0, 0.0)
            scale = np.r_[[np.max(np.abs(reverse[:3]))] * 3, abs(reverse[3])]
            rel.append(np.abs(model - reverse) / scale)
    finally:
        FF_TH0, FF_TW, FF_LI, FF_LF = saved
        forward_flight_run.cache_clear()
    record("forward μ=0.3 ×½ controls", "max residual ratio", 4.0,
           float(np.max(rel[0]) / np.max(rel[1])), 1.5, "O(ε²) ⇒ 4; > 2.5 required")
    assert np.max(rel[0]) / np.max(rel[1]) > 2.5, rel
    assert rel[0][3] / rel[1][3] > 2.5, rel


# =============================================================================================
# 6. Pitt-Peters in forward flight
# =============================================================================================
@functools.lru_cache(maxsize=None)
def pitt_peters_run(mu):
    """ē = 0 (so the mean aerodynamic hub moments C_s, C_c vanish to O(β²)), disc 4° nose down."""
    lam_f = mu * math.tan(math.radians(4.0))
    theta0 = 0.10
    rotor = Rotor(params(0.0, twist=-0.06, inflow_model="pitt_peters", num_elements=8))
    u = inputs(mu=mu, lam_free=lam_f, theta0=theta0)
    # start near the answer: closed-form C_T and flapping, Glauert λ0, Pitt-Peters λc
    lam0 = 0.02
    for _ in range(20):
        CT = forward_closed(mu, theta0, -0.06, 0, 0, lam0 + lam_f, 0, 0)[3]
        lam0 = steady_uniform(CT, mu, lam_f)
    X = math.tan(0.5 * math.atan2(mu, lam0 + lam_f))
    y = rotor.initial_state()
    y[4 * rotor.N + 1:] = [lam0, 0.0, 15 * math.pi / 32 * X * lam0]
    y = set_flapping(rotor, y, *forward_closed(mu, theta0, -0.06, 0, 0, lam0 + lam_f, 0, 0)[:3])
    y, n = march(rotor, u, y, 4)
    prev, y = last_revolution(rotor, u, y, n, end_state=True)
    samples = last_revolution(rotor, u, y, n)

    def mean_lam(ss):
        return np.mean([s[2][4 * rotor.N + 1:] for s in ss], axis=0)

    coeffs = np.mean([s[3].coeffs for s in samples], axis=0)
    return lam_f, mean_lam(samples), coeffs, mean_lam(prev)


@pytest.mark.parametrize("mu", [0.1, 0.2, 0.3])
def test_pitt_peters_forward_flight(mu):
    """Steady λ0 = Glauert at the computed C_T; λc = (15π/32) tan(χ/2) λ0 > 0; λs ≈ 0.

    The steady Pitt-Peters relations are λ0 = C_T/(2V_T) + (15π/64)X C_c/V_m and
    λc = (15π/32)X λ0,G + 2(1 − X²) C_c/V_m, so the Glauert and gradient forms hold to the size of
    the C_c terms, which are O(β²) for ē = 0 (the 1P aerodynamic flap moment balances β'' + β = 0).
    The 4P ripple of C_T (N = 4) enters the revolution mean only at second order. Tolerance: 3×
    the measured C_c and C_s terms + 1e-4 λ0 + the convergence allowance below.
    """
    lam_f, lam, coeffs, lam_prev = pitt_peters_run(mu)
    CT, Cs, Cc = coeffs
    lam0, lams, lamc = lam
    vt = math.hypot(mu, lam0 + lam_f)
    vm = (mu * mu + (lam0 + lam_f) * (2 * lam0 + lam_f)) / vt  # inflow.flow_parameters
    X = math.tan(0.5 * math.atan2(mu, lam0 + lam_f))
    k = 15 * math.pi / 64 * X
    glauert = steady_uniform(CT, mu, lam_f)
    tag = f"Pitt-Peters μ={mu}"
    # Convergence: a coupled flap-inflow mode (mostly λs and β1c) decays by r ≈ 0.37 per rev, so
    # the remaining error of the last revolution mean is ≤ r/(1 − r)·Δ < Δ, Δ = change of the mean
    # over the last revolution; Δ is added to each tolerance.
    conv = np.abs(lam - lam_prev)
    assert np.max(conv) < 1e-3 * lam0, conv
    check_close(tag, "λ0 vs Glauert", lam0, glauert, 3 * abs(k * Cc / vm) + 1e-4 * lam0 + conv[0],
                "C_c coupling, convergence")
    assert lamc > 0.0  # more downwash over the rear of the disc (ψ = 0 is aft)
    grad = 15 * math.pi / 32 * X * lam0
    check_close(tag, "λc vs (15π/32)tan(χ/2)λ0", lamc, grad,
                3 * abs(2 * (1 - X * X) * Cc / vm) + 2e-3 * grad + conv[2],
                "C_c term, λ0 ≠ λ0,G, convergence")
    check_close(tag, "λs", lams, 0.0, 3 * abs(2 * (1 + X * X) * Cs / vm) + 1e-4 * lam0 + conv[1],
                "C_s term, convergence")
    # and the complete steady Pitt-Peters relation λ = L (C_T/V_T, C_s/V_m, C_c/V_m) of inflow.py,
    # up to the ripple covariances of the revolution means (< 1e-3 λ0) and convergence
    full = gain_matrix(math.atan2(mu, lam0 + lam_f)) @ np.array([CT / vt, Cs / vm, Cc / vm])
    for i, nm in enumerate(["λ0", "λs", "λc"]):
        check_close(tag, f"{nm} vs steady L·C/V", lam[i], full[i], 1e-3 * lam0 + conv[i],
                    "ripple, convergence")


# =============================================================================================
# 7. Statics
# =============================================================================================
def _blade_weight_moment(ev, props, g_vec):
    """Σ over blades of r_cg × m g from the bodies' geometry (m r_cg = m o + M u per segment)."""
    s = ev.system
    mom = np.zeros(3)
    for body, mass in ((s.outboard, props.outer), (s.inboard, props.inner)):
        first = mass.m * body.origin + mass.M * body.span  # (N, 3)
        mom += np.cross(first, g_vec).sum(0)
    return mom


@pytest.mark.parametrize("seq", ["LFP", "FPL", "FLP"])
def test_static_hub_loads_equal_weight(seq):
    """Check that the static hub loads equal the weight.

    Ω = 0, no air, springs holding the blades, tilted gravity: at static equilibrium the hub
    carries exactly the weight (force) and the weight moment about the hub centre (round-off).
    """
    N = 3
    rotor = Rotor(params(0.05, N=N, hinge_sequence=seq, hinge_separation=0.3, air_density=0.0,
                         flap_spring=4e5, lag_spring=6e5, rotor_speed=0.0))
    g_vec = G * np.array([0.15, -0.2, 1.0]) / np.linalg.norm([0.15, -0.2, 1.0])
    u = RotorInputs(motion=Motion(gravity=g_vec), rotor_speed=0.0)

    def state(z):
        y = rotor.initial_state(0.4)
        y[:N], y[N:2 * N] = z[:N], z[N:]
        return y

    z, info, ier, msg = fsolve(lambda z: rotor.evaluate(state(z), u).accel.T.ravel(),
                               np.zeros(2 * N), xtol=1e-14, full_output=True)
    assert ier == 1, msg
    y = state(z)
    ev = rotor.evaluate(y, u)
    assert np.max(np.abs(ev.accel)) < 1e-10
    hl = rotor.hub_loads(y, u, ev)
    W = N * MASS * g_vec
    assert np.allclose(hl.force, W, rtol=0, atol=1e-9 * np.linalg.norm(W))
    M_ref = _blade_weight_moment(ev, rotor.props, g_vec)
    assert np.allclose(hl.moment, M_ref, rtol=0, atol=1e-9 * np.linalg.norm(W) * R)
    record(f"static {seq}", "‖F − W‖/‖W‖", 0.0,
           float(np.linalg.norm(hl.force - W) / np.linalg.norm(W)), 1e-9, "round-off")


@pytest.mark.parametrize("seq", ["LFP", "FPL", "FLP"])
def test_spinning_vacuum_no_inplane_force(seq):
    """Check that a rotor spinning in vacuum has no in-plane hub force.

    Vacuum, Ω = 27, gravity along the shaft, equal blades at their (coned) equilibrium:
    the centrifugal forces cancel — no in-plane hub force or moment; the hub carries the weight.
    """
    N = 3
    rotor = Rotor(params(0.05, N=N, hinge_sequence=seq, hinge_separation=0.2, air_density=0.0,
                         flap_spring=2e4))
    u = inputs(g=G)

    def state(z):
        y = rotor.initial_state(0.7)
        y[:N], y[N:2 * N] = z[0], z[1]
        return y

    z = fsolve(lambda z: rotor.evaluate(state(z), u).accel[0], [0.0, 0.0], xtol=1e-12)
    y = state(z)
    ev = rotor.evaluate(y, u)
    assert np.max(np.abs(ev.accel)) < 1e-8
    hl = rotor.hub_loads(y, u, ev)
    cf = MASS * OMEGA**2 * R / 2  # one blade's centrifugal force scale
    assert np.max(np.abs(hl.force[:2])) < 1e-10 * cf
    assert np.max(np.abs(hl.moment)) < 1e-10 * cf * R
    assert abs(hl.force[2] - N * MASS * G) < 1e-10 * cf
    record(f"vacuum spin {seq}", "max abs(F_x, F_y)/F_cf", 0.0,
           float(np.max(np.abs(hl.force[:2])) / cf), 1e-10, "round-off")


# =============================================================================================
# 8. Hinge moment consistency and Newton-Euler hub loads (independent kinematics)
# =============================================================================================
def _rot(k, a):
    c, s = math.cos(a), math.sin(a)
    if k == 0:
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if k == 1:
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def blade_geometry(seq, e, de, psi, beta, zeta, theta_bearing):
    """Walk the seed's chains with independent rotation matrices.

    Frames as column matrices, F' = F R_k.

    Returns {"inboard": (o, F), "outboard": (o, F), "hinges": {name: (axis, origin)}}.
    """
    F = np.column_stack([[math.sin(psi), math.cos(psi), 0.0], [-math.cos(psi), math.sin(psi), 0.0],
                         [0, 0, 1.0]])
    o = e * F[:, 1]
    hinges = {}
    if seq == "LFP":
        hinges["zeta"] = (F[:, 2].copy(), o.copy())
        F = F @ _rot(2, zeta)
        inb = (o.copy(), F.copy())
        o = o + de * F[:, 1]
        hinges["beta"] = (-F[:, 0], o.copy())
        F = F @ _rot(0, -beta)
    else:
        hinges["beta"] = (-F[:, 0], o.copy())
        F = F @ _rot(0, -beta)
        inb = (o.copy(), F.copy())
        o = o + de * F[:, 1]
        if seq == "FPL":
            hinges["theta"] = (F[:, 1].copy(), o.copy())  # pitch bearing, held by the pitch link
            F = F @ _rot(1, theta_bearing)
        hinges["zeta"] = (F[:, 2].copy(), o.copy())
        F = F @ _rot(2, zeta)
    return {"inboard": inb, "outboard": (o.copy(), F), "hinges": hinges}


def _random_case(rng, seq):
    def u_(a, b):
        return float(rng.uniform(a, b))

    def vec(s):
        return rng.uniform(-s, s, 3)

    p = params(u_(0.02, 0.08), N=3, hinge_sequence=seq, hinge_separation=u_(0.1, 0.5),
               num_elements=7,
               inflow_model=["prescribed", "uniform", "pitt_peters"][int(rng.integers(3))],
               drag_coefficients=[0.008, 0.01, 0.4], twist=-0.2, flap_spring=u_(0, 5e4),
               lag_spring=u_(1e4, 5e5), flap_damper=u_(0, 3e3), lag_damper=u_(0, 3e3),
               pitch_flap_coupling=u_(-0.3, 0.3), pitch_lag_coupling=u_(-0.3, 0.3),
               lag_hinge_pitch_offset=u_(-0.1, 0.1))
    rotor = Rotor(p)
    rotor.hub_offset = vec(2.0)
    N = rotor.N
    y = rotor.initial_state(u_(0, 2 * math.pi))
    y[:N], y[N:2 * N] = rng.uniform(-0.25, 0.25, N), rng.uniform(-0.2, 0.2, N)
    y[2 * N:4 * N] = rng.uniform(-3, 3, 2 * N)
    y[4 * N + 1:] = [u_(0.02, 0.06), u_(-0.02, 0.02), u_(-0.02, 0.02)]
    motion = Motion(velocity=vec(40.0), acceleration=vec(8.0), omega=vec(0.8), omega_dot=vec(2.0),
                    gravity=vec(9.8))
    u = RotorInputs(motion=motion, rotor_speed=u_(20, 32), rotor_accel=u_(-4, 4),
                    collective=u_(0.05, 0.2), lateral_cyclic=u_(-0.1, 0.1),
                    longitudinal_cyclic=u_(-0.1, 0.1), control_rates=rng.uniform(-0.5, 0.5, 3),
                    control_accels=rng.uniform(-5, 5, 3), wind=vec(5.0))
    return rotor, y, u


@pytest.mark.parametrize("seq", ["LFP", "FPL", "FLP"])
def test_hinge_moments_and_hub_loads_newton_euler(seq):
    """Check the hinge moments and hub loads against Newton-Euler.

    At random states (random aircraft motion, hub offset, wind, controls and their rates,
    couplings, dampers, aerodynamics on), with element accelerations from an independent
    rotation-matrix kinematics differentiated numerically in time:

      Σ_outboard (r − o_h) × (dF_aero + dm g − dm a) · axis_h = K q + C q̇   for every hinge h
      (F-P-L: plus the pitch link's share −K1 M_θ, −K2 M_θ, M_θ the moment about the bearing),
      and Σ_all (dF_aero + dm g − dm a), Σ r × (…) = hub_loads force and moment.

    a = a_o + ω̇×(l + r) + ω×(ω×(l + r)) + 2ω×ṙ + r̈ with ṙ, r̈ from 4th-order central differences
    of r(t) along q(t) = q + q̇t + ½q̈t² (q̈ the model's), ψ(t), and θ(t) of the seed's pitch law
    with quadratic controls (h = 1e-3 s: truncation (Ωh)⁴ ~ 1e-6 relative). Tolerance 1e-5 of the
    largest moment term.
    """
    rng = np.random.default_rng({"LFP": 11, "FPL": 12, "FLP": 13}[seq])
    gl_x, gl_w = np.polynomial.legendre.leggauss(4)
    worst = {}
    worst_hub = 0.0
    for _ in range(4):
        rotor, y, u = _random_case(rng, seq)
        p, N, props = rotor.params, rotor.N, rotor.props
        ev = rotor.evaluate(y, u)
        hl = rotor.hub_loads(y, u, ev)
        beta, zeta, bd, zd, psi0, _ = rotor.split(y)
        bdd, zdd = ev.accel[:, 0], ev.accel[:, 1]
        e, de = props.e, props.de
        mpl = MASS / (R - e)
        K1, K2, vpo = (p["pitch_flap_coupling"], p["pitch_lag_coupling"],
                       p["lag_hinge_pitch_offset"])
        ctl = np.array([u.collective, u.lateral_cyclic, u.longitudinal_cyclic])
        Om, Omd = u.rotor_speed, u.rotor_accel
        mo = u.motion
        hub_offset = rotor.hub_offset

        def geom(k, t):
            psi = psi0 + rotor.blade_offsets[k] + Om * t + 0.5 * Omd * t * t
            b = beta[k] + bd[k] * t + 0.5 * bdd[k] * t * t
            z = zeta[k] + zd[k] * t + 0.5 * zdd[k] * t * t
            c0, cA, cB = ctl + u.control_rates * t + 0.5 * u.control_accels * t * t
            theta = c0 - cA * math.cos(psi) - cB * math.sin(psi) - K1 * b - K2 * z
            return blade_geometry(seq, e, de, psi, b, z, theta - vpo)

        def points(gm):
            """Return the mass points (position, dm) of both segments, and the outboard ones."""
            (oi, Fi), (oo, Fo) = gm["inboard"], gm["outboard"]
            pin = [(oi + s * Fi[:, 1], w * mpl)
                   for s, w in zip(de * (gl_x + 1) / 2, de * gl_w / 2)] if de > 0 else []
            L = R - e - de
            pout = [(oo + s * Fo[:, 1], w * mpl) for s, w in zip(L * (gl_x + 1) / 2, L * gl_w / 2)]
            return pin, pout

        h = 1e-3
        F_tot = np.zeros(3)
        M_tot = np.zeros(3)
        for k in range(N):
            gms = {j: geom(k, j * h) for j in (-2, -1, 0, 1, 2)}
            pts = {j: points(gms[j]) for j in gms}
            # aero element positions agree with the independent kinematics
            oo, Fo = gms[0]["outboard"]
            pos = oo[None, :] + rotor.elem.rho[:, None] * Fo[:, 1][None, :]
            assert np.allclose(pos, ev.element_pos[k], atol=1e-12 * R)

            def loads(seg):
                out = []
                for i in range(len(pts[0][seg])):
                    r = {j: pts[j][seg][i][0] for j in pts}
                    dm = pts[0][seg][i][1]
                    rd = (r[-2] - 8 * r[-1] + 8 * r[1] - r[2]) / (12 * h)
                    rdd = (-r[-2] + 16 * r[-1] - 30 * r[0] + 16 * r[1] - r[2]) / (12 * h * h)
                    arm = hub_offset + r[0]
                    acc = mo.acceleration + np.cross(mo.omega_dot, arm) \
                        + np.cross(mo.omega, np.cross(mo.omega, arm)) \
                        + 2 * np.cross(mo.omega, rd) + rdd
                    out.append((r[0], dm * (mo.gravity - acc)))
                return out

            inner = loads(0)
            outer = loads(1) + list(zip(ev.element_pos[k], ev.element_force[k]))
            scale = 0.0
            moments = {}
            for name, (axis, origin) in gms[0]["hinges"].items():
                inner_hinge = (seq == "LFP") == (name == "zeta")
                pts_h = outer + (inner if inner_hinge else [])
                terms = [float(np.dot(np.cross(r - origin, f), axis)) for r, f in pts_h]
                scale = max(scale, max(abs(t) for t in terms))
                moments[name] = sum(terms)
            # F-P-L: the pitch link holds the moment M_θ about the pitch bearing; being workless on
            # δθ = −K1 δβ − K2 δζ, it adds −K1 M_θ about the flap and −K2 M_θ about the lag hinge
            # (docs/equations.md, "Pitch link"). Elsewhere θ moves no mass and K does no work.
            M_theta = moments.pop("theta", 0.0)
            for name, M in moments.items():
                if name == "beta":
                    M -= K1 * M_theta
                    spring = p["flap_spring"] * beta[k] + p["flap_damper"] * bd[k]
                else:
                    M -= K2 * M_theta
                    spring = p["lag_spring"] * zeta[k] + p["lag_damper"] * zd[k]
                assert abs(M - spring) < 1e-5 * scale, (seq, name, M, spring, scale)
                worst[name] = max(worst.get(name, 0.0), abs(M - spring) / scale)
            for r, f in inner + outer:
                F_tot += f
                M_tot += np.cross(r, f)
        fs = MASS * OMEGA**2 * R
        assert np.allclose(hl.force, F_tot, atol=1e-5 * fs), (hl.force, F_tot)
        assert np.allclose(hl.moment, M_tot, atol=1e-5 * fs * R), (hl.moment, M_tot)
        worst_hub = max(worst_hub, np.max(np.abs(hl.force - F_tot)) / fs,
                        np.max(np.abs(hl.moment - M_tot)) / (fs * R))
    for name, w in worst.items():
        record(f"hinge {seq} (4 random states × 3 blades)",
               f"max abs(M_{name} − (Kq + Cq̇))/scale", 0.0, w, 1e-5, "FD (Ωh)⁴ ~ 1e-6")
    record(f"hub loads {seq} vs independent Newton-Euler", "max error / (mΩ²R)", 0.0, worst_hub,
           1e-5, "FD (Ωh)⁴")


# =============================================================================================
# 9. Airfoil models
# =============================================================================================
TABLE = ROOT / "rotor_dynamics" / "data" / "naca0012_tn3361.csv"


def _models():
    return [("builtin", BuiltinAirfoil(5.73, [0.008, 0.0, 0.4])), ("table", TableAirfoil(TABLE))]


@pytest.mark.parametrize("name,af", _models())
def test_airfoil_finite_bounded_periodic(name, af):
    alpha = np.linspace(-math.pi, math.pi, 7201)
    for mach in (0.0, 0.3, 0.8, 1.0, 2.0, 3.0):
        M = np.full_like(alpha, mach)
        cl, cd = af.coefficients(alpha, M)
        assert np.all(np.isfinite(cl)) and np.all(np.isfinite(cd))
        assert np.max(np.abs(cl)) < 2.0 and np.min(cd) >= 0.0 and np.max(cd) < 2.2
        for shift in (2 * math.pi, -2 * math.pi, 6 * math.pi, -10 * math.pi):
            cl2, cd2 = af.coefficients(alpha[1:-1] + shift, M[1:-1])
            assert np.allclose(cl2, cl[1:-1], atol=1e-9) and np.allclose(cd2, cd[1:-1], atol=1e-9)
    # both ends of the circle agree (continuity through ±π)
    cl, cd = af.coefficients(np.array([-math.pi, math.pi, math.pi - 1e-9]), np.zeros(3))
    assert abs(cl[0] - cl[1]) < 1e-6 and abs(cl[1] - cl[2]) < 1e-6 and abs(cd[0] - cd[1]) < 1e-6


def test_builtin_slope_equals_lift_curve_slope():
    """Below the 12° stall angle the built-in model is exactly linear: slope a to round-off."""
    af = BuiltinAirfoil(5.73, [0.008, 0.0, 0.4])
    h = 1e-4
    cl, cd = af.coefficients(np.array([-h, 0.0, h]), np.zeros(3))
    slope = (cl[2] - cl[0]) / (2 * h)
    check_close("airfoil builtin", "dc_l/dα at 0", slope, 5.73, 1e-9 * 5.73,
                "exactly linear below stall")
    assert abs(cl[1]) < 1e-12 and abs(cd[1] - 0.008) < 1e-4
    # attached flow, up to the stall angle: exactly c_l = a α and c_d = d0 + d2 α²
    al = np.radians([2.0, 4.0, -4.0, 8.0, -11.9, 12.0])
    cl, cd = af.coefficients(al, np.zeros(al.size))
    assert (np.allclose(cl, 5.73 * al, rtol=1e-12)
            and np.allclose(cd, 0.008 + 0.4 * al**2, rtol=1e-12))
    # and it stalls: past 12° + 4° only the flat plate remains, c_l = sin 2α
    al = np.radians([16.5, 40.0, -70.0])
    cl, _ = af.coefficients(al, np.zeros(al.size))
    assert np.allclose(cl, np.sin(2 * al), rtol=1e-12)


def test_table_reproduces_its_points():
    af = TableAirfoil(TABLE)
    with TABLE.open() as f:
        rows = [r for r in csv.DictReader(f)]
    a = np.radians([float(r["alpha_deg"]) for r in rows])
    cl_ref = np.array([float(r["cl"]) for r in rows])
    cd_ref = np.array([float(r["cd"]) for r in rows])
    cl, cd = af.coefficients(a, np.zeros_like(a))
    # ±180° both map to −180° (wrap); checked for equality below
    inner = np.abs(a) < math.pi - 1e-12
    assert np.allclose(cl[inner], cl_ref[inner],
                       atol=1e-12) and np.allclose(cd[inner], cd_ref[inner], atol=1e-12)
    ends = ~inner
    assert (np.allclose(cl_ref[ends], cl_ref[ends][0])
            and np.allclose(cd_ref[ends], cd_ref[ends][0]))
    assert np.allclose(cl[ends], cl_ref[ends][0], atol=1e-12)
    # midpoints: linear interpolation
    mid = 0.5 * (a[1:] + a[:-1])
    clm, cdm = af.coefficients(mid, np.zeros_like(mid))
    assert np.allclose(clm, 0.5 * (cl_ref[1:] + cl_ref[:-1]), atol=1e-12)
    # the built-in wrap helper
    assert np.allclose(airfoil_mod.wrap(np.array([math.pi, 3 * math.pi, -math.pi])), -math.pi)


# ---------------------------------------------------------------------------------------------
if __name__ == "__main__":  # print the comparison table (docs/validation_aero.md)
    import time

    t0 = time.time()
    rc = pytest.main(["-q", "-p", "no:cacheprovider", __file__])
    print(f"\n{time.time() - t0:.1f} s, exit {rc}\n")
    print("| check | quantity | closed form | model | abs diff | tolerance | why |")
    print("|---|---|---|---|---|---|---|")
    mod = sys.modules.get("test_aero_validation")
    for check, q, c, m, tol, why in (mod.REPORT if mod else REPORT):
        print(f"| {check} | {q} | {c:.6g} | {m:.6g} | {abs(m - c):.2e} | {tol:.2e} | {why} |"
              .replace("×rev", "× rev"))
