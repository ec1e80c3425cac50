"""Physical facts the rotor core must reproduce (REFERENCE-DATA.md §1.1-1.2).

Tolerances are justified next to each assertion.

Conventions (seed / DESIGN): hub-body x forward, y right, z down; β up, ζ positive lagging;
state y = [β_1..N, ζ_1..N, β̇_1..N, ζ̇_1..N, ψ, λ0, λs, λc].

With air_density = 0 and a steady hub the blades are independent, so several initial
conditions are put on the N blades of one rotor and integrated in one vectorized run.

Which hinge "e" and which mass moments govern each mode when Δe > 0 (derived for the linearized
motion about β = ζ = 0, θ = 0, where flap and lag decouple for a blade whose mass lies on its
span axis):
* A mode about a hinge is the rigid rotation about that hinge of ALL the mass outboard of it.
  Its centrifugal stiffness is Ω² e_h M_h (plus Ω² I_h for flap, the out-of-plane "1" term),
  where e_h is the distance of that hinge from the hub centre and M_h, I_h are the first and
  second moments, about that hinge, of all the mass outboard of it.
* L-F-P: lag hinge inner (at e), flap hinge outer (at e + Δe).
      flap: e_h = e + Δe, moments = outer segment about the outer hinge (props.outer).
      lag:  e_h = e, moments = Δe segment + outer segment about the inner hinge.
* F-P-L and F-L-P: flap hinge inner (at e), lag hinge outer (at e + Δe).
      flap: e_h = e, moments = Δe segment + outer segment about the inner hinge.
      lag:  e_h = e + Δe, moments = outer segment about the outer hinge.
  (For F-P-L the pitch bearing sits between the hinges; at θ = 0 the lag axis stays parallel
  to the shaft, so the result is the same as F-L-P.)
Moving the outer segment's moments to the inner hinge: with d = Δe,
  M_in_total = M_Δe + m d + M,   I_in_total = I_Δe + m d² + 2 d M + I.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from rotor_dynamics.core.blade import SegmentMass, blade_properties
from rotor_dynamics.core.dynamics import Motion
from rotor_dynamics.core.kinematics import SEQUENCES, chain, cross, dot
from rotor_dynamics.core.rotor import Rotor, RotorInputs
from rotor_dynamics.core.schema import validate

DEG = math.pi / 180.0
OMEGA = 27.0


# ----------------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------------
def vacuum_rotor(seq: str, n: int = 1, **kw) -> Rotor:
    p = dict(hinge_sequence=seq, num_blades=n, air_density=0.0, rotor_speed=OMEGA)
    p.update(kw)
    return Rotor(p)


def steady_inputs(collective: float = 0.0, g: float = 0.0) -> RotorInputs:
    """Steady hub (no aircraft motion), constant Ω, gravity zero or along the shaft z (down)."""
    return RotorInputs(motion=Motion(gravity=np.array([0.0, 0.0, g])), rotor_speed=OMEGA,
                       collective=collective)


def about_inner_hinge(props) -> SegmentMass:
    """Moments of all the mass outboard of the inner hinge, about the inner hinge."""
    i, o, d = props.inner, props.outer, props.de
    return SegmentMass(i.m + o.m, i.M + o.m * d + o.M, i.I + o.m * d * d + 2.0 * d * o.M + o.I)


def hinge_data(rotor: Rotor):
    """Return ((e_flap, flap moments), (e_lag, lag moments)).

    Per the derivation in the module docstring.
    """
    P = rotor.props
    whole = about_inner_hinge(P)
    if rotor.sequence == "LFP":
        return (P.e + P.de, P.outer), (P.e, whole)
    return (P.e, whole), (P.e + P.de, P.outer)


def blade_jacobian(rotor: Rotor, u: RotorInputs, y0: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """Return the central finite-difference Jacobian of the blade part of rotor.derivatives.

    The blade part is the first 4N entries.
    """
    n = 4 * rotor.N
    J = np.empty((n, n))
    for j in range(n):
        yp, ym = y0.copy(), y0.copy()
        yp[j] += eps
        ym[j] -= eps
        J[:, j] = (rotor.derivatives(yp, u)[:n] - rotor.derivatives(ym, u)[:n]) / (2.0 * eps)
    return J


def _segment_T(mass: SegmentMass, body) -> np.ndarray:
    """½∫|V0 + ρV1|² dm = ½(m V0·V0 + 2M V0·V1 + I V1·V1), per blade."""
    V0, V1 = body.velocity, cross(body.omega, body.span)
    return 0.5 * (mass.m * dot(V0, V0) + 2.0 * mass.M * dot(V0, V1) + mass.I * dot(V1, V1))


def jacobi_terms(rotor: Rotor, y: np.ndarray, theta, g: float, theta_d=0.0):
    """(T2, T0, V_spring, V_grav) per blade. Works for complex y (complex-step derivatives).

    The velocity is linear in (q̇, Ω): T2 comes from the kinematics with Ω = 0, T0 from the
    kinematics with q̇ = 0 (no cross term is needed for h = T2 − T0 + V). `theta` and
    `theta_d` are the pitch and its rate, a number or one per blade (a pitch link's, for
    test_pitch_link.py).
    """
    b, z, bd, zd, psi, _ = rotor.split(y)
    psik = psi + rotor.blade_offsets
    N = rotor.N
    zero = np.zeros(N)
    q = dict(beta=b, zeta=z, theta=zero + theta)
    qdd = dict(beta=zero, zeta=zero, theta=zero)
    P = rotor.props
    i2, o2 = chain(rotor.sequence, P.e, P.de, psik, 0.0, 0.0, q,
                   dict(beta=bd, zeta=zd, theta=zero + theta_d), qdd)
    i0, o0 = chain(rotor.sequence, P.e, P.de, psik, OMEGA, 0.0, q,
                   dict(beta=zero, zeta=zero, theta=zero), qdd)
    T2 = _segment_T(P.inner, i2) + _segment_T(P.outer, o2)
    T0 = _segment_T(P.inner, i0) + _segment_T(P.outer, o0)
    K = rotor.restraints
    V = 0.5 * K.K_beta * b**2 + 0.5 * K.K_zeta * z**2
    gv = np.array([0.0, 0.0, g])[None, :]
    # −∫ g·r dm with r = o + ρu: −g·(m o + M u) per segment
    G = -(P.inner.m * dot(gv, i0.origin) + P.inner.M * dot(gv, i0.span)
          + P.outer.m * dot(gv, o0.origin) + P.outer.M * dot(gv, o0.span))
    return T2, T0, V, G


def jacobi(rotor, y, theta, g):
    T2, T0, V, G = jacobi_terms(rotor, y, theta, g)
    return T2 - T0 + V + G


# A rotor for the Jacobi-integral tests: non-zero hinge offset and separation, springs, gravity
# along the shaft; F-P-L gets a constant collective (no cyclic, K1 = K2 = 0, θ̇ = 0).
JACOBI_PARAMS = dict(hinge_offset=0.6, hinge_separation=0.4, flap_spring=2.0e4, lag_spring=3.0e4)
JACOBI_G = 9.80665


def _jacobi_setup(seq: str, n: int, azimuth_step: float):
    rotor = vacuum_rotor(seq, n, azimuth_step=azimuth_step, **JACOBI_PARAMS)
    theta = 0.15 if seq == "FPL" else 0.0
    u = steady_inputs(theta, JACOBI_G)
    y = rotor.initial_state()
    # Large amplitudes: β from −29° to +29°, ζ from +23° to −23°, rates up to 0.1 Ω.
    y[:n] = np.linspace(-0.5, 0.5, n)
    y[n:2 * n] = np.linspace(0.4, -0.4, n)
    y[2 * n:3 * n] = np.linspace(-0.1, 0.1, n) * OMEGA
    y[3 * n:4 * n] = np.linspace(0.1, -0.1, n) * OMEGA
    return rotor, u, y, theta


# ----------------------------------------------------------------------------------------------
# 1. Jacobi integral
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("seq", SEQUENCES)
def test_jacobi_integral_rate_vanishes_on_the_equations_of_motion(seq):
    """Check that the Jacobi integral rate vanishes on the equations of motion.

    dh/dt = ∇h · f(y) = 0 at arbitrary large-amplitude states: the integrator-free form of the
    Jacobi integral, evaluated with a complex step (no subtraction error, so exact to rounding).

    A wrong inertia, gyroscopic, centrifugal, spring or gravity term shows up as an O(1) relative
    residual. Tolerance: each term's rate is a sum of O(10) products of O(1)-conditioned numbers
    (Cramer solve of a well-conditioned 2x2 mass matrix), so the residual is a few ulps of the
    largest rate, 1e-15·10; 1e-12 of the sum of the individual rates leaves 100x margin.
    """
    rng = np.random.default_rng(7)
    n = 12
    rotor = vacuum_rotor(seq, n, **JACOBI_PARAMS)
    theta = 0.2 if seq == "FPL" else 0.0
    u = steady_inputs(theta, JACOBI_G)
    for _ in range(5):
        y = rotor.initial_state(azimuth=rng.uniform(0, 2 * math.pi))
        y[:2 * n] = rng.uniform(-0.8, 0.8, 2 * n)
        y[2 * n:4 * n] = rng.uniform(-0.5, 0.5, 2 * n) * OMEGA
        f = rotor.derivatives(y, u)
        eps = 1e-30
        terms = [t.imag / eps for t in jacobi_terms(rotor, y + 1j * eps * f, theta, JACOBI_G)]
        T2d, T0d, Vd, Gd = terms
        hdot = T2d - T0d + Vd + Gd
        scale = np.abs(T2d) + np.abs(T0d) + np.abs(Vd) + np.abs(Gd)
        assert np.all(scale > 1.0)  # the individual rates are large: the test is not vacuous
        assert np.all(np.abs(hdot) <= 1e-12 * scale), (seq, hdot / scale)


def _jacobi_run(seq: str, azimuth_step: float, revs: float, n: int = 6):
    """Integrate with RK4; return (max over time of |h − h0|/|h0|, drift after 5 revs).

    rotor.integrate (the compiled kernel, held to rotor.step to 1e-11 by test_kernel.py) runs
    the steps in chunks of 12 between samples of h; without numba it falls back to rotor.step.
    """
    rotor, u, y, theta = _jacobi_setup(seq, n, azimuth_step)
    h0 = jacobi(rotor, y, theta, JACOBI_G)
    dt = rotor.time_step(OMEGA)
    steps = int(round(revs * 2 * math.pi / azimuth_step))
    at5 = int(round(5 * 2 * math.pi / azimuth_step))
    chunk = 12
    U = np.tile(rotor.input_vector(u), (2 * chunk + 1, 1))
    worst, drift5 = 0.0, None
    k = 0
    while k < steps:
        m = min(chunk, steps - k, at5 - k if k < at5 else chunk)
        y = rotor.integrate(y, dt, m, U[:2 * m + 1])
        k += m
        # sampled every 12 steps (72° at 6°): the drift is secular
        rel = float(np.max(np.abs(jacobi(rotor, y, theta, JACOBI_G) - h0) / np.abs(h0)))
        worst = max(worst, rel)
        if k == at5:
            drift5 = worst
    return worst, drift5


# The fine-step run the brief asks for (1e-8 over 50 revolutions) needs about 0.75° per step:
# measured, the drift over 5 revs is 6.7e-7 at 4°, 2.4e-8 at 2°, 1.4e-9 at 1° (F-P-L, these
# initial conditions), i.e. it falls as Δψ^4..5 and grows linearly with time. 24,000 steps per
# sequence: affordable with the compiled kernel (about a second), not with the numpy path.
FAST_STEP, FAST_REVS = 6.0 * DEG, 50
SLOW_STEP, SLOW_REVS = 0.75 * DEG, 50


def _jacobi_task(args):
    return _jacobi_run(*args)


def test_jacobi_integral_conserved_over_50_revolutions():
    """Check that the Jacobi integral is conserved over 50 revolutions.

    h = T2 − T0 + V_spring − ∫g·r dm is constant along rotor.step trajectories.

    Run: 6 blades with large flap/lag amplitudes, e = 0.6 m, Δe = 0.4 m, springs, gravity along
    the shaft, 50 revolutions at Δψ = 6° (3000 RK4 steps per sequence) plus 5 revs at 3°; the
    runs go to parallel processes to stay near 20 s (one RK4 step of the core costs ~2.3 ms,
    almost all of it numpy call overhead, so a finer step does not fit the time budget).

    Tolerances. RK4 does not conserve h exactly: its error is secular and scales as Δψ^4..5.
    (a) Over 50 revs at 6° the measured drift is 3.7e-5 (F-L-P) to 5.2e-5 (F-P-L) of |h|, as
        expected from the 5-rev drift at 4° (6.7e-7): (6/4)^5 · 10 · 6.7e-7 = 5e-5. The bound
        2e-4 is 4x that.
    (b) The drift must be truncation error, not physics: halving the step must cut the 5-rev
        drift by at least 12x (measured 29-32x, RK4's Δψ^5 energy error; a non-conservative
        term in the equations would give a step-independent floor and a ratio near 1).
    The strict 1e-8 over 50 revs at a fine step is test_jacobi_integral_fine_step (measured
    1.6e-9 F-P-L, 1.1e-9 F-L-P); the integrator-free test above checks dh/dt = 0 to
    1e-12 (measured <= 2.5e-14).
    """
    tasks = [(seq, FAST_STEP, FAST_REVS)
             for seq in SEQUENCES] + [(seq, 0.5 * FAST_STEP, 5) for seq in SEQUENCES]
    results = [_jacobi_task(t) for t in tasks]
    for i, seq in enumerate(SEQUENCES):
        (worst, drift5), (_, drift5_half) = results[i], results[i + len(SEQUENCES)]
        assert worst < 2e-4, (seq, worst)
        assert drift5 / drift5_half > 12.0, (seq, drift5, drift5_half)


@pytest.mark.parametrize("seq", SEQUENCES)
def test_jacobi_integral_fine_step(seq):
    """The brief's strict form: |h − h0| < 1e-8 |h0| over 50 revs at Δψ = 0.75°.

    Expected drift from the measured Δψ^4..5 scaling: 5-rev drift 1.4e-9 at 1° → ×10 for 50 revs
    → ×(0.75)^4 = 4.4e-9 (F-P-L, the worst sequence). Measured: 1.6e-9 (F-P-L), 1.1e-9 (F-L-P).
    """
    worst, _ = _jacobi_run(seq, SLOW_STEP, SLOW_REVS)
    assert worst < 1e-8, (seq, worst)


# ----------------------------------------------------------------------------------------------
# 2. RK4 fourth-order convergence
# ----------------------------------------------------------------------------------------------
def _integrate(rotor, u, y, azimuth_step, T):
    n = int(round(T * OMEGA / azimuth_step))
    dt = T / n

    def inputs(t):
        return u

    for k in range(n):
        y = rotor.step(y, k * dt, dt, inputs)
    return y


@pytest.mark.parametrize("aero", [False, True], ids=["vacuum", "aero"])
def test_rk4_fourth_order_convergence(aero):
    """Error at t = 1 rev vs a Δψ = 0.5° reference; halving Δψ from 8° → 4° → 2° divides it by 16.

    Steps in the asymptotic range: measured ratios 16.4 and 16.3 (vacuum), 17.3 and 16.1 (aero).
    16° is not yet asymptotic. The aero case keeps μ = 0.11 (no reverse flow outboard of the
    cut-out) and every element's angle of attack inside the exactly linear range of the built-in
    airfoil (|α| ≤ 12°; measured −9.7° … 8.5° over the revolution, with a 2.5 m cut-out and θ0 =
    0.25): the stall transition is only C² (quintic smoothstep over 4°), and an element crossing it
    adds a local error of order h⁴ at the crossing step, which keeps ratios pre-asymptotic at these
    steps (measured 17.3 and 11.7 with the default cut-out, θ0 = 0.12, β̇0 = 1 rad/s). The
    reference's own error is (0.5/2)^4 = 1/256 of the 2° error, which moves a ratio by < 0.5 %, so
    16 ± 20 % (the brief's band) is dominated by the next term of the error expansion, not by the
    reference.
    """
    n = 4
    if aero:  # default rotor (L-F-P, uniform inflow), forward flight, cyclic, gravity
        rotor = Rotor(dict(num_blades=n, root_cutout=2.5))
        u = RotorInputs(motion=Motion(velocity=np.array([20.0, 0.0, 0.0]),
                                      omega=np.array([0.05, -0.03, 0.0]),
                                      gravity=np.array([0.0, 0.0, 9.80665])), rotor_speed=OMEGA,
                        collective=0.25, lateral_cyclic=0.02, longitudinal_cyclic=-0.04)
        amp, rate = (0.05, 0.1), 0.3
    else:  # F-P-L in vacuum with springs, damper, Δe and collective: nonlinear, large amplitude
        rotor = vacuum_rotor("FPL", n, hinge_separation=0.3, lag_damper=3000.0, lag_spring=2e4)
        u = steady_inputs(0.15, 9.80665)
        amp, rate = (0.4, 0.3), 5.0
    y0 = rotor.initial_state()
    y0[:n] = np.linspace(-amp[0], amp[0], n)
    y0[n:2 * n] = amp[1]
    y0[2 * n:3 * n] = rate
    T = 2 * math.pi / OMEGA
    ref = _integrate(rotor, u, y0.copy(), 0.5 * DEG, T)
    errs = []
    for az in (8.0, 4.0, 2.0):
        y = _integrate(rotor, u, y0.copy(), az * DEG, T)
        errs.append(np.max(np.abs(y - ref)[:4 * n]))
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    for r in ratios:
        assert 16 * 0.8 < r < 16 * 1.2, (errs, ratios)


# ----------------------------------------------------------------------------------------------
# 3. Rotating natural frequencies
# ----------------------------------------------------------------------------------------------
def _modal_frequencies(rotor):
    """(ν_lag, ν_flap) per rev from the eigenvalues of the Jacobian at β = ζ = 0 (N = 1)."""
    ev = np.linalg.eigvals(blade_jacobian(rotor, steady_inputs(), rotor.initial_state()))
    return ev


def _expected(rotor):
    (eb, fb), (ez, fz) = hinge_data(rotor)
    K = rotor.restraints
    nb2 = 1.0 + eb * fb.M / fb.I + K.K_beta / (fb.I * OMEGA**2)
    nz2 = ez * fz.M / fz.I + K.K_zeta / (fz.I * OMEGA**2)
    return math.sqrt(nb2), math.sqrt(nz2)


@pytest.mark.parametrize("seq", SEQUENCES)
@pytest.mark.parametrize("de", [0.0, 0.5])
@pytest.mark.parametrize("springs", [False, True], ids=["no_springs", "springs"])
def test_rotating_natural_frequencies(seq, de, springs):
    """Check the rotating natural frequencies.

    ν_β² = 1 + e M_β/I_β + K_β/(I_β Ω²), ν_ζ² = e M_ζ/I_ζ + K_ζ/(I_ζ Ω²), with the hinge and
    moments chosen per sequence as derived in the module docstring.

    The formulas are exact for the linearized vacuum equations, so the only error is the central
    difference Jacobian (truncation ~ ε² f''' ~ 1e-12, rounding ~ 1e-16 f/ε ~ 1e-10 relative).
    1e-6 is 1000x tighter than the brief's 0.1 % and still 1e4x above that noise. The Δe > 0
    cases tell the sequences apart: swapping the hinge assignment changes ν_ζ by ~50 % (0.298 vs
    0.447/rev at Δe = 0.5 m), far outside the tolerance.
    """
    kw = dict(hinge_offset=0.4, hinge_separation=de)
    if springs:
        kw.update(flap_spring=3e4, lag_spring=2e4)
    rotor = vacuum_rotor(seq, 1, **kw)
    ev = _modal_frequencies(rotor)
    assert np.max(np.abs(ev.real)) < 1e-6 * OMEGA  # undamped: purely imaginary pairs
    nu = np.sort(np.abs(ev.imag))[::2] / OMEGA      # two conjugate pairs -> (ν_ζ, ν_β)
    nb, nz = _expected(rotor)
    assert nu[1] == pytest.approx(nb, rel=1e-6)
    assert nu[0] == pytest.approx(nz, rel=1e-6)


@pytest.mark.parametrize("seq", SEQUENCES)
def test_uniform_blade_frequency_closed_form(seq):
    """Check the uniform blade frequency closed form.

    Uniform blade from the hinge to the tip, Δe = 0: ν_β² − 1 = ν_ζ² = 3ē/(2(1−ē)).
    At ē = 0.05 that is 0.078947 (REFERENCE-DATA §1.1). Same 1e-6 justification as above.
    """
    R = 8.0
    ebar = 0.05
    rotor = vacuum_rotor(seq, 1, radius=R, hinge_offset=ebar * R, hinge_separation=0.0)
    ev = _modal_frequencies(rotor)
    nu = np.sort(np.abs(ev.imag))[::2] / OMEGA
    closed = 3 * ebar / (2 * (1 - ebar))
    assert closed == pytest.approx(0.078947, abs=1e-6)
    assert nu[1] ** 2 - 1 == pytest.approx(closed, rel=1e-6)
    assert nu[0] ** 2 == pytest.approx(closed, rel=1e-6)


def test_flap_frequency_time_domain():
    """Release β = 0.01 rad (F-L-P, Δe > 0, flap spring) and count zero crossings.

    Tolerance 0.1 % (the brief's). Error sources: amplitude-dependent frequency shift O(β0²) ~ 1e-4
    times an O(1) coefficient; RK4 phase error (ν Δψ)^4/120 ~ 1e-8 at Δψ = 2°; zero crossings by
    linear interpolation: the curvature vanishes at a sinusoid's zero, so the timing error is
    O(Δψ³) per crossing ~ 1e-5 rev, divided by the 4 periods measured.
    """
    rotor = vacuum_rotor("FLP", 1, hinge_offset=0.4, hinge_separation=0.5, flap_spring=3e4,
                         azimuth_step=2 * DEG)
    u = steady_inputs()
    nb, _ = _expected(rotor)
    y = rotor.initial_state()
    y[0] = 0.01
    dt = rotor.time_step(OMEGA)

    def inputs(t):
        return u

    t, prev, crossings = 0.0, y[0], []
    while len(crossings) < 9:  # 9 crossings of one sign pattern = 4 full periods
        y = rotor.step(y, t, dt, inputs)
        t += dt
        if prev * y[0] < 0.0:
            crossings.append(t - dt * y[0] / (y[0] - prev))
        prev = y[0]
    period = (crossings[-1] - crossings[0]) / 4.0
    nu_measured = 2 * math.pi / period / OMEGA
    assert nu_measured == pytest.approx(nb, rel=1e-3)


# ----------------------------------------------------------------------------------------------
# 4. Coriolis coupling
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("seq", SEQUENCES)
@pytest.mark.parametrize("de", [0.0, 0.5])
def test_coriolis_flapping_up_leads(seq, de):
    """Check that Coriolis flapping up leads.

    β > 0, β̇ > 0, ζ = ζ̇ = 0: ζ̈ < 0 (the blade accelerates in lead, ζ positive lag) and
    ζ̈ ≈ −2Ω β β̇ I_βζ / I_ζ to first order.

    I_βζ = ∫ ρ_β ρ_ζ dm over the mass that both flaps and lags (ρ_β, ρ_ζ: distances from the flap
    and lag hinges). With Δe = 0 it is I_β, so the ratio is I_β/I_ζ as in REFERENCE-DATA §1.2;
    with Δe > 0 it is I + Δe M of the outer segment for every sequence (the Coriolis force
    2Ω·(radial speed −ρ_β β̇ sin β) acts on the flapping mass with arm ρ_ζ about the lag hinge).
    At ζ = 0 the blade lies in a plane through the shaft, so centrifugal and β̇² terms give no lag
    moment, and the mass matrix is diagonal.

    Tolerance: the neglected terms are O(β²) relative: ζ̈ = −2Ω β̇ tan β (L-F-P, lag inertia
    ∝ cos²β) or −2Ω β̇ sin β (F-P-L, F-L-P, lag axis on the flapped frame), i.e. +β²/3 or
    −β²/6 at β = 0.02. Bound: β² (= 4e-4).
    """
    rotor = vacuum_rotor(seq, 1, hinge_offset=0.4, hinge_separation=de)
    o = rotor.props.outer
    _, (_, lag) = hinge_data(rotor)
    I_bz = o.I + de * o.M
    beta, beta_d = 0.02, 0.3 * OMEGA
    y = rotor.initial_state()
    y[0], y[2] = beta, beta_d
    zdd = rotor.derivatives(y, steady_inputs())[3]
    assert zdd < 0.0
    first_order = -2.0 * OMEGA * beta * beta_d * I_bz / lag.I
    assert abs(zdd / first_order - 1.0) < beta**2, (zdd, first_order)
    # the sign holds at large flap too (tan β and sin β keep their sign below 90°)
    y[0] = 0.7
    assert rotor.derivatives(y, steady_inputs())[3] < 0.0


# ----------------------------------------------------------------------------------------------
# 5. Mass properties
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("de", [0.0, 0.7])
def test_uniform_blade_mass_moments(de):
    """Check the uniform blade mass moments.

    Uniform blade of mass m from e to R, mass per length μ = m/(R−e): outboard of a hinge at
    distance L from the tip the moments about the hinge are μL, μL²/2, μL³/3 (so with Δe = 0,
    M = μ(R−e)²/2, I = μ(R−e)³/3); the Δe segment about the inner hinge has μΔe, μΔe²/2, μΔe³/3.
    Gauss-Legendre (3 points) integrates these polynomials exactly, so only rounding remains:
    1e-12 relative (the brief's).
    """
    R, e, m = 8.178, 0.381, 116.5
    p = validate(dict(radius=R, hinge_offset=e, hinge_separation=de, blade_mass=m))
    P = blade_properties(p)
    mu = m / (R - e)
    L = R - e - de
    assert P.outer.m == pytest.approx(mu * L, rel=1e-12)
    assert P.outer.M == pytest.approx(mu * L**2 / 2, rel=1e-12)
    assert P.outer.I == pytest.approx(mu * L**3 / 3, rel=1e-12)
    if de == 0.0:
        assert P.outer.M == pytest.approx(m * (R - e) / 2, rel=1e-12)  # ∫μ(r−e)dr = μ(R−e)²/2
        assert P.outer.I == pytest.approx(m * (R - e) ** 2 / 3, rel=1e-12)
        assert P.inner == SegmentMass(0.0, 0.0, 0.0)
    else:
        assert P.inner.m == pytest.approx(mu * de, rel=1e-12)
        assert P.inner.M == pytest.approx(mu * de**2 / 2, rel=1e-12)
        assert P.inner.I == pytest.approx(mu * de**3 / 3, rel=1e-12)
    assert P.total_mass == pytest.approx(m, rel=1e-12)


def test_piecewise_linear_mass_table_is_integrated_exactly():
    """Check that a piecewise-linear mass table is integrated exactly.

    A mass table that starts inboard of the inner hinge, has knots on both sides of the outer
    hinge and ends before the tip (zero beyond, per the schema), against scipy quad with the knots
    as break points (adaptive, epsrel 1e-13 on each smooth piece). The core's per-interval 3-point
    Gauss rule is exact for the piecewise-cubic integrands, so the two agree to rounding/quad
    accuracy: 1e-11 relative.
    """
    R, e, de = 8.0, 0.5, 0.6
    radii = [0.3, 0.8, 1.0, 1.05, 1.4, 3.0, 5.5, 7.2]
    mpl = [40.0, 35.0, 22.0, 30.0, 14.0, 11.0, 9.5, 16.0]
    p = validate(dict(radius=R, hinge_offset=e, hinge_separation=de, mass_radii=radii,
                      mass_per_length=mpl))
    P = blade_properties(p)

    def f(r):
        return np.interp(r, radii, mpl, left=0.0, right=0.0)

    def moments(a, b, origin):
        pts = [x for x in radii if a < x < b]
        return [integrate.quad(lambda r, k=k: f(r) * (r - origin) ** k, a, b, points=pts or None,
                               epsabs=0.0, epsrel=1e-13, limit=200)[0] for k in (0, 1, 2)]

    for seg, (a, b, o) in ((P.outer, (e + de, R, e + de)), (P.inner, (e, e + de, e))):
        ref = moments(a, b, o)
        assert [seg.m, seg.M, seg.I] == pytest.approx(ref, rel=1e-11)
    # Total mass in closed form: f is linear between the knots e, 0.8, ..., 7.2 and zero beyond
    # 7.2 m, so the trapezoid rule on those knots is exact.
    knots = np.array([e] + [x for x in radii if x > e])
    assert P.total_mass == pytest.approx(np.trapezoid(f(knots), knots), rel=1e-12)


# ----------------------------------------------------------------------------------------------
# 6. Damper
# ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("seq", SEQUENCES)
@pytest.mark.parametrize("target", [0.05, 0.3])
def test_lag_damper_damping_ratio(seq, target):
    """With a lag damper C_ζ the lag eigenvalue has damping ratio −Re s/|s| = C_ζ/(2 I_ζ ν_ζ Ω).

    About β = ζ = 0 (θ = 0) the lag equation is decoupled from flap, I_ζ ζ̈ + C_ζ ζ̇ + I_ζ ν_ζ²Ω² ζ
    = 0, so with ν_ζ the UNDAMPED frequency and the ratio defined as −Re s/|s| (|s| = ν_ζ Ω
    exactly) the formula is exact for any damping, not just small damping; the test uses 5 % and 30
    %. (Reading the frequency off Im s instead would be off by 1 − √(1−ζ²): 4.6 % at 30 %.) Only
    the finite-difference Jacobian error remains (~1e-10): tolerance 1e-6.
    """
    rotor0 = vacuum_rotor(seq, 1, hinge_offset=0.4, hinge_separation=0.5, lag_spring=2e4)
    _, nz = _expected(rotor0)
    _, (_, lag) = hinge_data(rotor0)
    C = target * 2.0 * lag.I * nz * OMEGA
    rotor = vacuum_rotor(seq, 1, hinge_offset=0.4, hinge_separation=0.5, lag_spring=2e4,
                         lag_damper=C)
    ev = _modal_frequencies(rotor)
    s = ev[np.argmin(np.abs(np.abs(ev) - nz * OMEGA))]   # the lag pair (flap is at ~1.05/rev)
    assert abs(s.imag) > 0.0
    assert -s.real / abs(s) == pytest.approx(C / (2.0 * lag.I * nz * OMEGA), rel=1e-6)
    assert abs(s) == pytest.approx(nz * OMEGA, rel=1e-6)


@pytest.mark.parametrize("seq", SEQUENCES)
def test_equilibrium_state_is_steady_in_hover(seq):
    """Check that the equilibrium state is steady in hover.

    Rotor.equilibrium_state: in axisymmetric hover the blades' equilibrium is a fixed point of
    the equations (every β̈, ζ̈ and λ̇0 vanish), with positive coning and mean lag (drag lags
    the blade) and momentum inflow λ0 = √(C_T/2)/B. Tolerances: Newton converged to round-off
    (1e-9 of Ω² for the accelerations); the inflow identity is exact at λ̇0 = 0.
    """
    rotor = Rotor({"hinge_sequence": seq, "hinge_separation": 0.2 if seq != "LFP" else 0.0,
                   "inflow_model": "uniform", "lag_spring": 2e4})
    u = RotorInputs(motion=Motion(acceleration=np.array([0.0, 0.0, -9.80665])), rotor_speed=27.0,
                    collective=0.32)
    y = rotor.equilibrium_state(u)
    N = rotor.N
    dy = rotor.derivatives(y, u)
    assert np.max(np.abs(dy[2 * N:4 * N])) < 1e-9 * 27.0**2
    assert abs(dy[4 * N + 1]) < 1e-9
    assert y[0] > 0.01 and y[N] > 0.0
    CT = rotor.evaluate(y, u).coeffs[0]
    B = rotor.params["tip_loss_factor"]
    assert abs(y[4 * N + 1] - math.sqrt(CT / 2) / B) < 1e-9
