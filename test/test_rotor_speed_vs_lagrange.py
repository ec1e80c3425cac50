"""Free rotor speed and hinge restraints against the sympy oracle test/oracles/rotor_speed.py.

The oracle makes the azimuth ψ a generalized coordinate (drive shaft of inertia I_d, drive torque
Q_drive) and derives by Lagrange, from the seed's position vectors, the coupled equations of the
shaft and the N blades, solved as one (2N + 1) system for β̈_k, ζ̈_k and Ω̇; the restraints are
its own: −∂V/∂q of the documented spring and stop potential (sympy), the damper table from its
definition. The program instead solves the blades at Ω̇ = 0 and 1 and the shaft balance
I_d Ω̇ = Q_drive − Q_blades, Q_blades = M_z plus the F-P-L pitch links' work on the swashplate
(Rotor.resolve, Rotor._shaft_load, kernel `rotor_speed`). Nothing of rotor_dynamics is used by
the oracle.

Tolerance 1e-10 of the largest compared acceleration (as in test_oracle_aero.py): both sides
evaluate the same equations exactly, so they differ by rounding of sums of O(100) terms, and
the Ω̇ of the program by the rounding of Q_drive − Q0 over I_d + Q1 (measured ≤ 1e-13). The
smallest physical term that matters here, the swashplate's work on the shaft (F-P-L with
cyclic), is 0.3 % to 16 % of Ω̇ at these states: the tolerance resolves far smaller terms.
"""

import math

import numpy as np
import pytest

from oracles import aero as OA
from oracles import rotor_speed as OR
from rotor_dynamics.core import kernel
from rotor_dynamics.core.dynamics import Motion
from rotor_dynamics.core.rotor import Rotor, RotorInputs

SEQUENCES = ("LFP", "FPL", "FLP")
REL = 1e-10
N_BLADES = 4

# Stops inside the random angle range (±0.3 rad) and a damper table whose segments the random
# lag rates (±2.5 rad/s) cross and leave (last slope extended).
RESTRAINTS = {
    "flap_spring": 3.0e4,
    "flap_spring_reference": 0.1,
    "lag_spring": 2.0e4,
    "lag_spring_reference": -0.12,
    "flap_damper": 400.0,
    "droop_stop": [-0.05],
    "flap_stop": [0.12],
    "lag_stop_lead": [-0.08],
    "lag_stop_lag": [0.09],
    "stop_stiffness": 3.0e5,
    "lag_damper_rates": [0.2, 0.6, 1.5],
    "lag_damper_moments": [900.0, 1500.0, 1800.0],
}


def _oracle_params(rotor):
    """Return the oracle's p: the rotor's mass moments and validated restraint parameters."""
    b, prm = rotor.props, rotor.params
    first = lambda name, none: prm[name][0] if prm[name] else none  # noqa: E731
    return dict(
        e=b.e, de=b.de, m=b.outer.m, M=b.outer.M, I=b.outer.I,
        m_de=b.inner.m, M_de=b.inner.M, I_de=b.inner.I, I_d=prm["drivetrain_inertia"],
        K_beta=prm["flap_spring"], K_zeta=prm["lag_spring"],
        C_beta=prm["flap_damper"], C_zeta=prm["lag_damper"],
        beta_ref=prm["flap_spring_reference"], zeta_ref=prm["lag_spring_reference"],
        beta_min=first("droop_stop", -math.inf), beta_max=first("flap_stop", math.inf),
        zeta_min=first("lag_stop_lead", -math.inf), zeta_max=first("lag_stop_lag", math.inf),
        k_s=prm["stop_stiffness"], damper_rates=list(prm["lag_damper_rates"]),
        damper_moments=list(prm["lag_damper_moments"]))


def _oracle_state(rotor, y, u):
    N = rotor.N
    m = u.motion
    return dict(
        psi=y[4 * N], Omega=y[4 * N + 4], v=m.velocity, a=m.acceleration, w=m.omega,
        w_d=m.omega_dot, l=rotor.hub_offset, g=m.gravity,
        beta=y[:N], zeta=y[N:2 * N], beta_d=y[2 * N:3 * N], zeta_d=y[3 * N:4 * N],
        controls=(u.collective, u.lateral_cyclic, u.longitudinal_cyclic),
        control_rates=u.control_rates, control_accels=u.control_accels,
        K1=rotor.params["pitch_flap_coupling"], K2=rotor.params["pitch_lag_coupling"],
        theta_vpo=rotor.params["lag_hinge_pitch_offset"], Q_drive=u.drive_torque)


def _rotor(sequence, rng, **extra):
    U = lambda a: float(rng.uniform(-a, a))  # noqa: E731
    params = dict(
        hinge_sequence=sequence, num_blades=N_BLADES, hinge_offset=0.3, hinge_separation=0.25,
        air_density=0.0, rotor_speed_mode="free", drivetrain_inertia=1500.0,
        pitch_flap_coupling=U(0.5), pitch_lag_coupling=U(0.5),
        lag_hinge_pitch_offset=0.15 if sequence == "FPL" else 0.0, **RESTRAINTS)
    params.update(extra)
    rotor = Rotor(params)
    rotor.hub_offset = np.array([U(2.0), U(2.0), U(2.0)])
    return rotor


def _state(rotor, rng, cyclic):
    """Return a random state and inputs.

    Every aircraft-motion input, gravity in a random direction, large angles (beyond every stop
    for some blades), controls with rates and accelerations, a drive torque of either sign; the
    inputs' Ω and Ω̇ are nonsense (the state's Ω must be used).
    """
    U = lambda a: float(rng.uniform(-a, a))  # noqa: E731
    vec = lambda a: np.array([U(a) for _ in range(3)])  # noqa: E731
    N = rotor.N
    y = rotor.initial_state(azimuth=rng.uniform(0.0, 2.0 * math.pi))
    y[:2 * N] = rng.uniform(-0.3, 0.3, 2 * N)
    y[2 * N:4 * N] = rng.uniform(-2.5, 2.5, 2 * N)
    y[4 * N + 4] = rng.uniform(18.0, 32.0)
    u = RotorInputs(
        motion=Motion(velocity=vec(40.0), acceleration=vec(5.0), omega=vec(0.5),
                      omega_dot=vec(1.0), gravity=vec(9.8)),
        collective=rng.uniform(0.05, 0.3), lateral_cyclic=U(0.1) if cyclic else 0.0,
        longitudinal_cyclic=U(0.1) if cyclic else 0.0, control_rates=vec(0.5),
        control_accels=vec(3.0), drive_torque=U(5.0e4), rotor_speed=-99.0, rotor_accel=55.0)
    return y, u


def _program(rotor, y, u):
    """(numpy, kernel) β̈_1..N, ζ̈_1..N, Ω̇."""
    N = rotor.N
    pick = lambda dy: np.concatenate((dy[2 * N:4 * N], [dy[4 * N + 4]]))  # noqa: E731
    ref = pick(rotor.derivatives(y, u))
    fast = pick(rotor.fast_evaluate(y, rotor.input_vector(u))[0]) if kernel.AVAILABLE else None
    return ref, fast


def _oracle(rotor, y, u, **kw):
    bdd, zdd, omd = OR.accelerations(rotor.sequence, _oracle_params(rotor),
                                     _oracle_state(rotor, y, u), **kw)
    return np.concatenate((bdd, zdd, [omd]))


def _assert_close(got, want, what):
    err = np.max(np.abs(got - want)) / np.max(np.abs(want))
    assert err <= REL, (what, err, got, want)


@pytest.mark.parametrize("sequence", SEQUENCES)
def test_free_rotor_speed_matches_lagrange_with_psi_as_coordinate(sequence):
    """The program's β̈_k, ζ̈_k and Ω̇ equal the oracle's coupled solve.

    Numpy and kernel, 8 random states per sequence, every restraint active, aircraft motion,
    gravity, hub offset, Δe, K1, K2, θ_vpo, control rates and accelerations. Cyclic for L-F-P
    and F-L-P (their pitch moves no mass, so the swashplate does no work); F-P-L at zero cyclic
    here (with cyclic: the swashplate test).

    A wrong drive-torque sign, a missing blade inertia or Coriolis term in the shaft balance, Ω̇
    missing from the blade equations (a_P, θ̈_c), the inputs' Ω used instead of the state's,
    the gravity torque about the shaft, a blade at the wrong azimuth, a spring reference of the
    wrong sign, a stop on the wrong side, a damper table misread: each moves these by far more
    than 1e-10 (the tolerance: module docstring).
    """
    rng = np.random.default_rng({"LFP": 21, "FPL": 22, "FLP": 23}[sequence])
    worst = 0.0
    omega_dots = []
    for _ in range(8):
        rotor = _rotor(sequence, rng)
        y, u = _state(rotor, rng, cyclic=sequence != "FPL")
        want = _oracle(rotor, y, u)
        omega_dots.append(abs(want[-1]))
        ref, fast = _program(rotor, y, u)
        _assert_close(ref, want, "numpy")
        assert kernel.AVAILABLE, "the kernel (numba) is a required dependency of this test"
        _assert_close(fast, want, "kernel")
        worst = max(worst, np.max(np.abs(ref - want)) / np.max(np.abs(want)))
    assert max(omega_dots) > 10.0   # Ω̇ is not trivially small at these states
    print(f"{sequence}: worst numpy-oracle {worst:.1e}")


@pytest.mark.parametrize("sequence", SEQUENCES)
def test_zero_torque_vacuum_at_rest_has_only_the_coupling_of_the_state(sequence):
    """At rest on the hinges with no load, Ω̇ = 0; with a torque, the oracle's Ω̇.

    Blades at β = ζ = 0 and at rest on their hinges, no gravity, no aircraft motion, no
    restraint moment (references 0, no stops hit), Q_drive = 0: every generalized force vanishes
    and the oracle has Ω̇ = 0 exactly; with a drive torque Q its Ω̇ is Q/(I_d + N e² (m − M²/I))
    only for coincident hinges, so here (Δe > 0) the program is held to the oracle's value.
    Guards the absolute level (a spurious torque at rest) that random states could mask.
    """
    rng = np.random.default_rng(5)
    rotor = _rotor(sequence, rng, flap_spring_reference=0.0, lag_spring_reference=0.0)
    rotor.hub_offset = np.zeros(3)
    y = rotor.initial_state()
    y[4 * rotor.N + 4] = 25.0
    for Q in (0.0, 4.0e4):
        u = RotorInputs(collective=0.2, drive_torque=Q)
        want = _oracle(rotor, y, u)
        ref, fast = _program(rotor, y, u)
        if Q == 0.0:
            assert np.max(np.abs(want)) < 1e-12
            assert np.max(np.abs(ref)) < 1e-12 and np.max(np.abs(fast)) < 1e-12
        else:
            _assert_close(ref, want, "numpy")
            _assert_close(fast, want, "kernel")


@pytest.mark.parametrize("sequence", SEQUENCES)
def test_restraint_moments_are_the_documented_generalized_forces(sequence):
    """The program's restraint moments equal the oracle's generalized forces.

    HingeRestraints.moments = the oracle's −∂V/∂q of ½K(q − q_ref)² + ½k_s(q − q_stop)²
    beyond each stop (sympy) plus −C_β β̇ and −sign(ζ̇) M(|ζ̇|) of the table (np.interp through
    (0, 0) and the points, last slope beyond), on a grid that crosses every stop and every table
    segment, both signs. Tolerance 1e-12 of the largest moment (round-off of a few products).
    The table's value beyond its last rate and at the stops' kinks are on the grid.
    """
    rotor = _rotor(sequence, np.random.default_rng(0))
    p = _oracle_params(rotor)
    beta = np.linspace(-0.3, 0.3, 41)
    zeta = np.linspace(-0.25, 0.25, 41)[::-1]
    beta_d = np.linspace(-2.0, 2.0, 41)
    zeta_d = np.linspace(-2.5, 2.5, 41)
    got = rotor.restraints.moments(beta, zeta, beta_d, zeta_d)
    want = OR.restraint_forces(p, beta, zeta, beta_d, zeta_d)
    for g, w in zip(got, want):
        assert np.allclose(g, w, rtol=0.0, atol=1e-12 * np.max(np.abs(w)))
    # the grid reaches beyond all four stops and past the table's last rate
    assert beta.min() < p["beta_min"] and beta.max() > p["beta_max"]
    assert zeta.min() < p["zeta_min"] and zeta.max() > p["zeta_max"]
    assert np.abs(zeta_d).max() > p["damper_rates"][-1]


def test_stop_moment_is_minus_the_gradient_of_its_potential():
    """The program's stop and spring moments integrate to the documented potential.

    Along a path through both stops of each hinge, ∫ Q dq (trapezoid on 4001 points of the
    program's moment) = −ΔV of the oracle's V. Truth: a conservative force field. Tolerance 1e-6 of
    V's range: the trapezoid is exact on the linear pieces and errs only in the cells of the two
    kinks per path (k_s h²/8 each, h = 1.5e-4 rad: 1e-3 N·m of 2e3 N·m).
    """
    rotor = _rotor("LFP", np.random.default_rng(0))
    p = _oracle_params(rotor)
    q = np.linspace(-0.3, 0.3, 4001)
    for which in (0, 1):
        beta = q if which == 0 else np.zeros_like(q)
        zeta = q if which == 1 else np.zeros_like(q)
        moment = rotor.restraints.moments(beta, zeta, np.zeros_like(q), np.zeros_like(q))[which]
        work = np.concatenate(([0.0], np.cumsum(0.5 * (moment[1:] + moment[:-1]) * np.diff(q))))
        V = np.array([OR.restraint_potential(p, b_, z_) for b_, z_ in zip(beta, zeta)])
        span = V.max() - V.min()
        assert span > 1e3
        assert np.max(np.abs(work + (V - V[0]))) < 1e-6 * span


def test_fpl_with_cyclic_includes_the_swashplate_work_on_the_shaft():
    """F-P-L with cyclic pitch: the shaft also drives the pitch links through the swashplate.

    Truth (the oracle): with θ_k = θ_c(ψ_k) − K1 β_k − K2 ζ_k on a swashplate whose rotating ring
    turns with the shaft, the pitch link's load E_θ − Q_θ does work on δψ, so the ψ row carries
    (∂θ_k/∂ψ)(E_θ − Q_θ) with ∂θ_k/∂ψ = A_1s sin ψ_k − B_1s cos ψ_k besides the hub moment M_z;
    only F-P-L's pitch bearing moves mass (the lag hinge is outboard of it). Without the term
    (the oracle's `swashplate_work=False`) the equations are not Lagrange's: their mass matrix is
    not symmetric and a torque-free rotor gains or loses energy (test_oracle_rotor_speed.py). At
    these random states the term is 0.3 % to 16 % of Ω̇ (70-1200 N·m; a CH-47-like rotor in
    forward flight: ~10 N·m of 3e4). Tolerance 1e-10 (module docstring); the variant without the
    term is asserted to be resolved from the full one, so the check discriminates.
    """
    rng = np.random.default_rng(24)
    gaps = []
    for _ in range(8):
        rotor = _rotor("FPL", rng)
        y, u = _state(rotor, rng, cyclic=True)
        want = _oracle(rotor, y, u)
        without = _oracle(rotor, y, u, swashplate_work=False)
        ref, fast = _program(rotor, y, u)
        _assert_close(ref, want, "numpy")
        _assert_close(fast, want, "kernel")
        gaps.append(np.max(np.abs(without - want)) / np.max(np.abs(want)))
    print(f"F-P-L cyclic: swashplate work {min(gaps):.1e} … {max(gaps):.1e} of the largest rate")
    assert min(gaps) > 1e3 * REL


@pytest.mark.parametrize("sequence", SEQUENCES)
def test_torque_free_rotor_with_cyclic_conserves_energy(sequence):
    """The program's free rotor conserves energy with cyclic pitch on the swashplate.

    Truth: vacuum, steady hub, no gravity, no dampers, no drive torque, constant controls with
    cyclic and K1, K2 ≠ 0: the constraint θ_k(ψ_k, β_k, ζ_k) has no explicit time, so the
    kinetic energy of shaft and blades (the oracle's T, from the seed's position vectors) plus
    the springs' potential is conserved while Ω and the hinges trade it (Ω changes by ~1 rad/s).
    Kernel RK4 at 0.5° over 2 revolutions: drift below 1e-8 of the energy (measured 8e-13 to
    1.2e-12; RK4's error at ν dt ≤ 0.03). A shaft balance without the swashplate's work drifts
    1.8e-5 for F-P-L (the program before this check); a drive torque of the wrong sign or a
    missing Coriolis term breaks it by orders of magnitude.
    """
    rotor = Rotor(dict(
        hinge_sequence=sequence, num_blades=3, hinge_offset=0.35, hinge_separation=0.25,
        air_density=0.0, rotor_speed_mode="free", drivetrain_inertia=900.0, rotor_speed=25.0,
        pitch_flap_coupling=0.4, pitch_lag_coupling=-0.3, flap_spring=4000.0,
        flap_spring_reference=0.05, lag_spring=9000.0, lag_spring_reference=-0.03,
        lag_hinge_pitch_offset=0.1 if sequence == "FPL" else 0.0, azimuth_step=math.pi / 360))
    N = rotor.N
    u = RotorInputs(collective=0.3, lateral_cyclic=0.08, longitudinal_cyclic=-0.1)
    y = rotor.initial_state(azimuth=0.3)
    y[:4 * N] = [0.12, -0.05, 0.02, -0.06, 0.1, 0.03, 1.5, 0.8, -1.0, 0.8, -0.5, 1.2]
    p = _oracle_params(rotor)

    def energy(yy):
        return OR.energy(sequence, p, _oracle_state(rotor, yy, u))

    E0 = energy(y)
    dt = rotor.time_step(25.0)
    row = np.tile(rotor.input_vector(u), (21, 1))
    drift, omegas = 0.0, []
    for _ in range(72):    # 2 revolutions in chunks of 10 steps
        y = rotor.integrate(y, dt, 10, row)
        drift = max(drift, abs(energy(y) - E0) / E0)
        omegas.append(y[4 * N + 4])
    print(f"{sequence}: energy drift {drift:.1e}, Ω {min(omegas):.3f} … {max(omegas):.3f}")
    assert np.ptp(omegas) > 0.1
    assert drift < 1e-8


def _element_forces(rotor, y, u):
    """Per blade (F (n, 3), ρ (n,)) from the aerodynamics oracle (test/oracles/aero.py)."""
    par, el, N = rotor.params, rotor.elem, rotor.N
    b, z, bd, zd, psi, lam = rotor.split(y)
    Om = y[4 * N + 4]
    p = _oracle_params(rotor)
    st = dict(rho=el.rho, r=el.r, width=el.width, lifting=el.lifting, twist=el.twist)
    air = dict(rho=par["air_density"], chord=par["chord"], sound=par["speed_of_sound"], R=rotor.R)
    fpl = rotor.sequence == "FPL"
    vpo, K1, K2 = (par[k] for k in ("lag_hinge_pitch_offset", "pitch_flap_coupling",
                                    "pitch_lag_coupling"))
    m = u.motion
    out = []
    for k in range(N):
        psi_k = psi + 2.0 * math.pi * k / N
        th, thd, _ = OA.pitch((u.collective, u.lateral_cyclic, u.longitudinal_cyclic),
                              u.control_rates, u.control_accels, psi_k, Om, 0.0, b[k], z[k],
                              bd[k], zd[k], K1, K2)
        s = dict(beta=b[k], zeta=z[k], beta_d=bd[k], zeta_d=zd[k], psi=psi_k, Omega=Om,
                 theta=th - vpo if fpl else 0.0, theta_d=thd if fpl else 0.0, theta_blade=th,
                 theta_vpo=vpo, K1=K1, K2=K2, v=tuple(m.velocity), a=tuple(m.acceleration),
                 w=tuple(m.omega), w_d=tuple(m.omega_dot), l=tuple(rotor.hub_offset),
                 g=tuple(m.gravity), wind=tuple(u.wind), lam=tuple(lam))
        A = OA.aero_loads(rotor.sequence, p, s, st, air, rotor.airfoil.coefficients)
        out.append((A["force"], el.rho))
    return out


@pytest.mark.parametrize("sequence", SEQUENCES)
def test_free_rotor_speed_with_air_loads_matches_lagrange(sequence):
    """With air: the shaft balance and blade rows against the oracle fed the aero oracle's forces.

    The element forces come from test/oracles/aero.py (its own element frame, u_T, u_P, α, lift
    and drag from the seed's position vectors; the airfoil function is shared), and the free-rotor
    oracle projects them itself on β, ζ, θ and ψ: the air's torque about the shaft and, for
    F-P-L with cyclic, the air's share Q_θ,A of the pitch links' load. 4 random states per
    sequence with wind, non-uniform inflow λ0, λs, λc, twist, root cut-out, tip loss, cyclic, and
    everything of the vacuum test. Tolerance 1e-10 (module docstring). A wrong sign or a missing
    Q_θ,A in the swashplate work, or an air torque left out of the balance, moves Ω̇ by more.
    """
    rng = np.random.default_rng({"LFP": 31, "FPL": 32, "FLP": 33}[sequence])
    for _ in range(4):
        rotor = _rotor(sequence, rng, air_density=1.1, inflow_model="pitt_peters",
                       num_elements=14, root_cutout=1.2, tip_loss_factor=0.97, twist=-0.3)
        y, u = _state(rotor, rng, cyclic=True)
        N = rotor.N
        y[4 * N + 1:4 * N + 4] = rng.uniform(-0.03, 0.08, 3)
        u.wind = rng.uniform(-8.0, 8.0, 3)
        s = _oracle_state(rotor, y, u)
        s["element_forces"] = _element_forces(rotor, y, u)
        bdd, zdd, omd = OR.accelerations(sequence, _oracle_params(rotor), s)
        want = np.concatenate((bdd, zdd, [omd]))
        vacuum = _oracle(rotor, y, u)   # the same state without the air's forces
        assert np.max(np.abs(vacuum - want)) > 1e-2 * np.max(np.abs(want))   # the air matters
        ref, fast = _program(rotor, y, u)
        _assert_close(ref, want, "numpy")
        _assert_close(fast, want, "kernel")
