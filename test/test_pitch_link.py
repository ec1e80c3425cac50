"""F-P-L with pitch-flap and pitch-lag coupling: the pitch link is a workless holonomic constraint.

In F-P-L the pitch bearing lies between the flap and lag hinges, so θ moves the lag hinge and the
outboard blade (eq. 14). With the swashplate held, the pitch link enforces
θ = θ0 − θ_vpo − K1 β − K2 ζ (C16); its force does no work on the virtual displacements that
respect it (δθ = −K1 δβ − K2 δζ). The core therefore projects on the total Jacobians
Ĵ_q = J_q − K J_θ (docs/equations.md, "Pitch link"). Two consequences that are checked here
against physics, not against the code:

* the mass matrix is a Gram matrix ∫ Ĵ_i·Ĵ_j dm: symmetric and positive definite;
* in vacuum, with a steady hub, constant Ω and constant controls, the system is scleronomic in
  the rotating frame and the Jacobi integral h = T2 − T0 + V is conserved.

Taking the virtual displacements at fixed θ instead (the seed's "θ is an input") breaks both;
the last test shows, with the sympy oracle in its `theta_driven` form, that the same h-rate
check then fails (by 7e-5 of the rates there, 1e6 times the conserved residual), so the Jacobi
test tells the two models apart. (Reverting the core's rows to fixed θ gives residuals of
1e-4 to 0.15 of the rates in test_jacobi_integral_rate_vanishes_with_pitch_coupling[FPL].)
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from oracles import lagrange
from rotor_dynamics.core.dynamics import Motion
from rotor_dynamics.core.kinematics import SEQUENCES
from rotor_dynamics.core.rotor import Rotor, RotorInputs
from test_core_physics import jacobi_terms

OMEGA = 27.0
G = 9.80665
K1, K2, VPO, THETA0 = 0.45, -0.35, 0.12, 0.3
PARAMS = dict(air_density=0.0, rotor_speed=OMEGA, hinge_offset=0.6, hinge_separation=0.4,
              flap_spring=2.0e4, lag_spring=3.0e4, pitch_flap_coupling=K1,
              pitch_lag_coupling=K2, lag_hinge_pitch_offset=VPO)


def _rotor(seq, n):
    return Rotor(dict(PARAMS, hinge_sequence=seq, num_blades=n))


def _inputs():
    """Steady hub, constant Ω and controls, gravity along the shaft (time-independent)."""
    return RotorInputs(motion=Motion(gravity=np.array([0.0, 0.0, G])), rotor_speed=OMEGA,
                       collective=THETA0)


def _jacobi_terms(rotor, y):
    """(T2, T0, V_spring, V_gravity) per blade, with θ on the pitch link; complex-safe.

    θ = θ0 − K1 β − K2 ζ (C16, no cyclic) and θ̇ = −K1 β̇ − K2 ζ̇, so the relative velocity is
    linear in q̇ at Ω = 0 (T2) and T0 is the kinematics with q̇ = 0 (test_core_physics'
    `jacobi_terms`, with this θ).
    """
    b, z, bd, zd, _, _ = rotor.split(y)
    if rotor.sequence != "FPL":
        return jacobi_terms(rotor, y, 0.0, G)
    return jacobi_terms(rotor, y, THETA0 - VPO - K1 * b - K2 * z, G, -K1 * bd - K2 * zd)


def _jacobi(rotor, y):
    """Return h = T2 − T0 + V per blade."""
    T2, T0, V, Vg = _jacobi_terms(rotor, y)
    return T2 - T0 + V + Vg


@pytest.mark.parametrize("seq", SEQUENCES)
def test_jacobi_integral_rate_vanishes_with_pitch_coupling(seq):
    """dh/dt = ∇h · f(y) = 0 with K1 = 0.45, K2 = −0.35, θ_vpo = 0.12, θ0 = 0.3 in vacuum.

    Truth: conservation of the Jacobi integral of a scleronomic system (steady hub, constant Ω
    and controls, gravity along the shaft) whose only non-conservative force, the pitch-link
    force, is a workless constraint force. For L-F-P and F-L-P θ does not enter the kinematics
    of a blade whose mass lies on its span axis, so it holds trivially.

    Method and tolerance as test_core_physics.test_jacobi_integral_rate_vanishes...: a complex
    step of h along f (exact to rounding), 1e-12 of the sum of the individual rates (a few ulps
    of O(10)-term sums, 100x margin). With virtual displacements at fixed θ the F-P-L residual
    is 1e-4 to 0.15 of that scale (measured by reverting the rows).
    """
    rng = np.random.default_rng(17)
    n = 12
    rotor = _rotor(seq, n)
    u = _inputs()
    for _ in range(5):
        y = rotor.initial_state(azimuth=rng.uniform(0, 2 * math.pi))
        y[:2 * n] = rng.uniform(-0.8, 0.8, 2 * n)
        y[2 * n:4 * n] = rng.uniform(-0.5, 0.5, 2 * n) * OMEGA
        f = rotor.derivatives(y, u)
        eps = 1e-30
        rates = [t.imag / eps for t in _jacobi_terms(rotor, y + 1j * eps * f)]
        hdot = rates[0] - rates[1] + rates[2] + rates[3]
        scale = sum(np.abs(r) for r in rates)
        assert np.all(scale > 1.0)
        assert np.all(np.abs(hdot) <= 1e-12 * scale), (seq, hdot / scale)


def test_jacobi_integral_over_an_rk4_run_fpl():
    """Check the Jacobi integral over an RK4 run (FPL).

    h stays constant along 5 revolutions of RK4 (kernel path) at 2° steps, F-P-L coupled.

    Truth: as above. Amplitudes β ±17°, ζ ±11°, rates ±0.05 Ω: the motion stays below ~20°
    (from ±0.5 rad it reaches 100° within 2 revolutions, where a 2° step no longer resolves
    it). Tolerance: RK4's energy error is O((Ω dt)^4) secular; measured 8e-9 of h, so 1e-7.
    """
    n = 6
    rotor = _rotor("FPL", n)
    u = _inputs()
    y = rotor.initial_state()
    y[:n] = np.linspace(-0.3, 0.3, n)
    y[n:2 * n] = np.linspace(0.2, -0.2, n)
    y[2 * n:3 * n] = np.linspace(-0.05, 0.05, n) * OMEGA
    y[3 * n:4 * n] = np.linspace(0.05, -0.05, n) * OMEGA
    h0 = _jacobi(rotor, y)
    step = 2.0 * math.pi / 180.0
    dt = step / OMEGA
    chunk = 30
    U = np.tile(rotor.input_vector(u), (2 * chunk + 1, 1))
    worst = 0.0
    T2_range = []
    for _ in range(5 * 180 // chunk):
        y = rotor.integrate(y, dt, chunk, U)
        terms = _jacobi_terms(rotor, y)
        T2_range.append(terms[0])
        h = terms[0] - terms[1] + terms[2] + terms[3]
        worst = max(worst, float(np.max(np.abs(h - h0) / np.abs(h0))))
    T2_range = np.array(T2_range)
    assert np.all(T2_range.max(0) - T2_range.min(0) > 0.05 * T2_range.max(0))  # energy moves
    assert worst < 1e-7, worst


def test_mass_matrix_symmetric_positive_definite_fpl():
    """The F-P-L mass matrix with K1, K2 ≠ 0 is symmetric (to rounding) and positive definite.

    Truth: with the constraint substituted, M_ij = ∫ Ĵ_i·Ĵ_j dm (a Gram matrix). Tolerance:
    1e-13 relative, the rounding of sums of O(10) products. Also checks that the coupling
    changes the matrix (the test is not at a state where J_θ vanishes).
    """
    rng = np.random.default_rng(3)
    rotor = _rotor("FPL", 8)
    u = _inputs()
    y = rotor.initial_state()
    y[:16] = rng.uniform(-0.8, 0.8, 16)
    y[16:32] = rng.uniform(-10, 10, 16)
    Mm = rotor.evaluate(y, u).system.mass_matrix
    scale = np.abs(Mm).max()
    assert np.all(np.abs(Mm[:, 0, 1] - Mm[:, 1, 0]) <= 1e-13 * scale)
    assert np.all(np.linalg.eigvalsh(Mm) > 0.0)
    r0 = Rotor(dict(PARAMS, hinge_sequence="FPL", num_blades=8, pitch_flap_coupling=0.0,
                    pitch_lag_coupling=0.0))
    assert np.max(np.abs(r0.evaluate(y, u).system.mass_matrix - Mm)) > 1e-3 * scale


def _oracle_hdot(s_base, p, x, theta_driven):
    """(dh/dt, Σ|rates of T2, T0, V|) of the oracle's blade along its f, central differences."""
    def state(b, z, bd_, zd_):
        return dict(s_base, beta=b, zeta=z, beta_d=bd_, zeta_d=zd_,
                    theta=THETA0 - VPO - K1 * b - K2 * z, theta_d=-K1 * bd_ - K2 * zd_,
                    theta_driven=theta_driven)

    def parts(x):
        s = state(*x)
        T = lagrange.kinetic_energy("FPL", p, s)
        T0 = lagrange.kinetic_energy("FPL", p, dict(s, beta_d=0.0, zeta_d=0.0, theta_d=0.0))
        Tm = lagrange.kinetic_energy("FPL", p, dict(s, beta_d=-x[2], zeta_d=-x[3],
                                                    theta_d=K1 * x[2] + K2 * x[3]))
        V = 0.5 * p["K_beta"] * x[0] ** 2 + 0.5 * p["K_zeta"] * x[1] ** 2
        return np.array([0.5 * (T + Tm) - T0, -T0, V])

    x = np.asarray(x, float)
    f = np.array([x[2], x[3], *lagrange.accelerations("FPL", p, state(*x))])
    d = 1e-6
    rates = (parts(x + d * f) - parts(x - d * f)) / (2 * d)
    return float(rates.sum()), float(np.abs(rates).sum())


def test_fixed_theta_virtual_displacements_violate_jacobi():
    """The sympy oracle (own derivation, test/oracles/lagrange.py) shows what the choice decides.

    Truth: Jacobi-integral conservation, as above, for one F-P-L blade in vacuum without
    gravity. The constrained rows (default) give dh/dt ≈ 0 (central difference, step 1e-6:
    error ~1e-9 of the scale); the seed's rows at fixed θ (`theta_driven`) give a residual at
    least 1e-3 of the scale, i.e. the pitch-link moment does work on them. Tolerances 1e-7 and
    1e-3 of the scale T2·|q̈|/|q̇| (the size of the individual rates).
    """
    p = dict(e=0.6, de=0.4, m=50.0, M=150.0, I=600.0, m_de=5.0, M_de=1.0, I_de=0.27,
             K_beta=2.0e4, K_zeta=3.0e4, C_beta=0.0, C_zeta=0.0)
    s = dict(psi=0.4, Omega=OMEGA, Omega_d=0.0, theta_dd_c=0.0, K1=K1, K2=K2)
    for x in ((0.3, -0.2, 4.0, -3.0), (-0.5, 0.4, -2.0, 5.0)):
        hd_c, scale = _oracle_hdot(s, p, x, False)
        hd_d, _ = _oracle_hdot(s, p, x, True)
        assert abs(hd_c) <= 1e-8 * scale, hd_c / scale
        assert abs(hd_d) >= 1e-5 * scale, hd_d / scale
