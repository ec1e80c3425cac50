"""Self-checks of the free-rotor-speed oracle test/oracles/rotor_speed.py.

None of them uses rotor_dynamics.

Truths: conservation of energy (the shaft and blades with the pitch link on a swashplate are
scleronomic when the controls and the hub are steady and no torque acts), conservation of the
angular momentum about the shaft when nothing breaks the rotational symmetry, the symmetry of
the Lagrangian mass matrix, the pinned-blade spin-up in closed form, and hand values of the
restraints.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from oracles import rotor_speed as OR

SEQUENCES = ("LFP", "FPL", "FLP")
N = 3
P = dict(e=0.35, de=0.25, m=55.0, M=190.0, I=880.0, m_de=6.0, M_de=0.8, I_de=0.15, I_d=900.0,
         K_beta=4000.0, K_zeta=9000.0, beta_ref=0.05, zeta_ref=-0.03)


def _state(y, **kw):
    s = dict(psi=y[2 * N * 2], Omega=y[-1], beta=y[:N], zeta=y[N:2 * N], beta_d=y[2 * N:3 * N],
             zeta_d=y[3 * N:4 * N])
    s.update(kw)
    return s


def _march(seq, p, y0, t_end, swashplate_work=True, **kw):
    """DOP853 on (β, ζ, β̇, ζ̇, ψ, Ω) of the oracle's coupled equations."""
    def rhs(t, y):
        bdd, zdd, omd = OR.accelerations(seq, p, _state(y, **kw), swashplate_work)
        return np.concatenate((y[2 * N:4 * N], bdd, zdd, [y[-1], omd]))

    t = np.linspace(0.0, t_end, 41)
    sol = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-11, atol=1e-11, t_eval=t)
    assert sol.success
    return sol


def _y0():
    return np.array([0.12, -0.05, 0.02, -0.06, 0.1, 0.03, 1.5, 0.8, -1.0, 0.8, -0.5, 1.2,
                     0.3, 25.0])


@pytest.mark.parametrize("sequence", SEQUENCES)
def test_energy_conserved_with_cyclic_on_the_swashplate(sequence):
    """Energy is conserved when the pitch link rides on a swashplate turning with the shaft.

    Steady hub, no gravity, constant controls with cyclic, K1, K2 ≠ 0, springs with references, no
    dampers, no drive torque: the constraint θ_k(ψ_k, β_k, ζ_k) has no explicit time, so T + V is
    conserved. Over 0.5 s (2 revolutions; Ω and the blades trade energy) the drift stays below 1e-9
    of the energy (measured 1-3e-13; DOP853 at rtol 1e-11). For F-P-L, where the pitch link moves
    mass, the same march without the swashplate's work on the shaft (the `swashplate_work=False`
    variant) drifts by more than 1e3 times as much (6e-5): the check tells the consistent ψ row
    from the other.
    """
    kw = dict(controls=(0.3, 0.08, -0.1), K1=0.4, K2=-0.3, theta_vpo=0.1)
    sol = _march(sequence, P, _y0(), 0.5, **kw)
    E = np.array([OR.energy(sequence, P, _state(y, **kw)) for y in sol.y.T])
    assert np.ptp(sol.y[-1]) > 1e-3   # Ω does change
    drift = np.max(np.abs(E - E[0])) / E[0]
    assert drift < 1e-9
    if sequence == "FPL":
        sol = _march(sequence, P, _y0(), 0.5, swashplate_work=False, **kw)
        E = np.array([OR.energy(sequence, P, _state(y, **kw)) for y in sol.y.T])
        assert np.max(np.abs(E - E[0])) / E[0] > 1e3 * max(drift, 1e-12)


@pytest.mark.parametrize("sequence", SEQUENCES)
def test_shaft_angular_momentum_conserved_without_cyclic(sequence):
    """The angular momentum about the shaft is conserved when nothing breaks the symmetry.

    No cyclic, gravity and hub velocity along the shaft only, springs, no drive torque: the
    Lagrangian does not depend on ψ, so p_ψ = ∂T/∂Ω (θ̇ does not contain Ω) is conserved while
    flap and lag exchange it with the shaft. Drift below 1e-9 of p_ψ (DOP853, rtol 1e-11); a
    Coriolis or Ω̇ term missing from the derivation would trade it away.
    """
    kw = dict(controls=(0.3, 0.0, 0.0), K1=0.4, K2=-0.3, g=(0.0, 0.0, 9.81),
              v=(0.0, 0.0, -5.0))
    sol = _march(sequence, P, _y0(), 0.5, **kw)
    H = np.array([OR.shaft_momentum(sequence, P, _state(y, **kw)) for y in sol.y.T])
    assert np.ptp(sol.y[-1]) > 1e-3
    assert np.max(np.abs(H - H[0])) / abs(H[0]) < 1e-9


@pytest.mark.parametrize("sequence", SEQUENCES)
def test_mass_matrix_symmetric(sequence):
    """The coupled mass matrix is symmetric.

    The (2N + 1) mass matrix of a Lagrangian system is symmetric, with the pitch link and cyclic
    (its ψ row carries the swashplate's work); without that work it is not (F-P-L). Tolerance 1e-12
    of its largest entry (round-off).
    """
    s = _state(_y0(), controls=(0.3, 0.08, -0.1), K1=0.4, K2=-0.3, theta_vpo=0.1,
               v=(10.0, -3.0, 2.0), w=(0.2, -0.1, 0.3), l=(0.5, 0.2, -1.5))
    A, _ = OR.system(sequence, P, s)
    assert np.max(np.abs(A - A.T)) <= 1e-12 * np.max(np.abs(A))
    if sequence == "FPL":
        A, _ = OR.system(sequence, P, s, swashplate_work=False)
        assert np.max(np.abs(A - A.T)) > 1e-6 * np.max(np.abs(A))


@pytest.mark.parametrize("sequence", SEQUENCES)
def test_pinned_blade_spin_up(sequence):
    """A drive torque on blades at rest gives the pinned-blade Ω̇ and ζ̈.

    Coincident hinges, blades at β = ζ = 0 and at rest on them, vacuum, no spring moment:
    a drive torque Q gives Ω̇ = Q/(I_d + N e² (m − M²/I)) (each blade pinned on its hinge takes
    the tangential hinge force e Ω̇ (m − M²/I)), and each blade's moment about its free lag hinge,
    I (Ω̇ − ζ̈) + e M Ω̇ = 0 (ζ lagging, against the rotation), gives ζ̈ = (1 + e M/I) Ω̇; no flap.
    Round-off: 1e-12.
    """
    p = dict(P, de=0.0, m_de=0.0, M_de=0.0, I_de=0.0, beta_ref=0.0, zeta_ref=0.0)
    y = np.zeros(4 * N + 2)
    y[-1] = 25.0
    Q = 3.0e4
    bdd, zdd, omd = OR.accelerations(sequence, p, _state(y, Q_drive=Q))
    e, m, M, I_b = p["e"], p["m"], p["M"], p["I"]
    want = Q / (p["I_d"] + N * e**2 * (m - M**2 / I_b))
    assert omd == pytest.approx(want, rel=1e-12)
    assert np.allclose(bdd, 0.0, atol=1e-12)
    assert np.allclose(zdd, (1.0 + e * M / I_b) * want, rtol=1e-12)


def test_restraint_hand_values():
    """The restraint forces equal hand-computed values.

    Springs with references, each stop's contact spring and the damper table, against values
    computed by hand: K_β (β − β_ref) = 4000 · 0.15, stops at −0.05 … 0.12 with k_s = 1e5 hit by
    0.08; table (0.2, 900), (0.6, 1500): at ζ̇ = −0.1 the moment is 450, at 0.4 1200, at 1.0
    (beyond, last slope 1500) 2100. Round-off: 1e-12.
    """
    p = dict(K_beta=4000.0, K_zeta=9000.0, beta_ref=0.05, zeta_ref=-0.03, beta_min=-0.05,
             beta_max=0.12, zeta_min=-0.08, zeta_max=0.09, k_s=1.0e5, C_beta=10.0,
             damper_rates=[0.2, 0.6], damper_moments=[900.0, 1500.0])
    beta = np.array([0.2, -0.13, 0.0])
    zeta = np.array([0.17, -0.16, 0.0])
    qb, qz = OR.restraint_forces(p, beta, zeta, np.array([1.0, 0.0, 0.0]),
                                 np.array([-0.1, 0.4, 1.0]))
    want_b = [-4000.0 * 0.15 - 1e5 * 0.08 - 10.0, -4000.0 * (-0.18) + 1e5 * 0.08, 4000 * 0.05]
    want_z = [-9000.0 * 0.2 - 1e5 * 0.08 + 450.0, -9000.0 * (-0.13) + 1e5 * 0.08 - 1200.0,
              -9000.0 * 0.03 - 2100.0]
    assert np.allclose(qb, want_b, rtol=1e-12, atol=0.0)
    assert np.allclose(qz, want_z, rtol=1e-12, atol=0.0)
    V = OR.restraint_potential(p, 0.2, 0.17)
    assert V == pytest.approx(0.5 * 4000 * 0.15**2 + 0.5 * 9000 * 0.2**2 + 1e5 * 0.08**2,
                              rel=1e-12)
