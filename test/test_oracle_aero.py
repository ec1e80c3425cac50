"""The core's aerodynamic generalized forces, pitch schedule and hub loads against an oracle.

The oracle is the independent sympy one of test/oracles/aero.py (geometry from the seed's position
vectors 2, 14, 19, 44).

What is compared, per blade, at random states of a 4-blade rotor with every input non-zero
(aircraft velocity, acceleration, body rates and their derivatives, hub offset, gravity in a
tilted direction, Ω̇, wind, non-uniform inflow λ0, λs, λc, twist, root cut-out, tip loss, Δe ≠ 0,
K1, K2 ≠ 0 and, for F-P-L, θ_vpo ≠ 0, cyclic pitch with control rates and accelerations):

* θ, θ̇ (C16-C17, symbolically differentiated) against Rotor.pitch / Evaluation and the kernel;
* the element angle of attack (eqs. 49d, 54, 55, C11, C18) against Evaluation.alpha;
* Q_β,A and Q_ζ,A (eqs. 39, 50, 52-53, C9-C10, C14-C15) against Evaluation.q_aero;
* β̈, ζ̈ of the Lagrange oracle with the oracle's own Q_A against the numpy path and the kernel;
* the Newton-Euler hub force and moment from the oracle's own element accelerations (symbolic
  second derivative of the inertial position) and forces, against Rotor.hub_loads and the kernel.

Shaft tilt is upstream of the core (frames.py turns body-axis inputs into hub-body ones): the
body-axis motion is random and turned into hub-body axes with the seed's T_i (eq. 4a), gravity
is g (A1, A2, A3) of eq. 42 at the same tilt, and frames.shaft_transform and
frames.gravity_components are checked against both on the way (lateral tilt is the project's
own addition, see docs/equations.md, and is not exercised here).

Tolerance: the oracle evaluates the same quadrature points with the same airfoil function, so
the two differ only by rounding in differently ordered sums of O(10-100) terms: 1e-10 of the
largest magnitude of each compared quantity (measured: 1.5e-14 to 4.3e-14).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from oracles import aero as OA
from oracles import lagrange
from rotor_dynamics import frames
from rotor_dynamics.core import kernel as K
from rotor_dynamics.core.dynamics import Motion
from rotor_dynamics.core.rotor import Rotor, RotorInputs

SEQS = ("LFP", "FPL", "FLP")
N_BLADES = 4
REL = 1e-10


def _gravity_eq42(g, theta_a, phi_a, i):
    """Return g (A1, A2, A3) of eq. 42, written out here from the seed."""
    ci, si, cp = math.cos(i), math.sin(i), math.cos(phi_a)
    ct, st = math.cos(theta_a), math.sin(theta_a)
    return g * np.array([si * cp * ct - ci * st, math.sin(phi_a) * ct, ci * cp * ct + si * st])


def _case(seq, rng):
    U = lambda a: float(rng.uniform(-a, a))  # noqa: E731
    vec = lambda a: np.array([U(a) for _ in range(3)])  # noqa: E731
    params = dict(hinge_sequence=seq, num_blades=N_BLADES, radius=8.0, chord=0.53,
                  root_cutout=1.2, tip_loss_factor=0.97, twist=-0.3, hinge_offset=0.3,
                  hinge_separation=0.25, blade_mass=110.0, flap_spring=3e3, lag_spring=2e4,
                  flap_damper=200.0, lag_damper=3e3, pitch_flap_coupling=U(0.5),
                  pitch_lag_coupling=U(0.5), lag_hinge_pitch_offset=0.15 if seq == "FPL" else 0.0,
                  air_density=1.1, num_elements=14)
    rotor = Rotor(params)
    rotor.hub_offset = vec(2.0)
    Om = rng.uniform(22.0, 30.0)
    # forward shaft tilt i: body-axis motion to hub-body axes with the seed's T_i (eq. 4a)
    i_tilt, theta_a, phi_a = U(0.1), U(0.3), U(0.4)
    Ti = np.array([[math.cos(i_tilt), 0.0, math.sin(i_tilt)], [0.0, 1.0, 0.0],
                   [-math.sin(i_tilt), 0.0, math.cos(i_tilt)]])
    assert np.allclose(frames.shaft_transform(i_tilt, 0.0), Ti, rtol=0, atol=1e-15)
    g = _gravity_eq42(9.80665, theta_a, phi_a, i_tilt)
    assert np.allclose(frames.gravity_components(theta_a, phi_a, 9.80665, i_tilt), g,
                       rtol=0, atol=1e-14)
    u = RotorInputs(motion=Motion(velocity=Ti @ vec(40.0), acceleration=Ti @ vec(5.0),
                                  omega=Ti @ vec(0.5), omega_dot=Ti @ vec(1.0), gravity=g),
                    rotor_speed=Om, rotor_accel=U(3.0), collective=rng.uniform(0.05, 0.3),
                    lateral_cyclic=U(0.1), longitudinal_cyclic=U(0.1),
                    control_rates=vec(0.5), control_accels=vec(3.0), wind=Ti @ vec(8.0))
    y = rotor.initial_state(azimuth=rng.uniform(0, 2 * math.pi))
    n = N_BLADES
    y[:2 * n] = rng.uniform(-0.3, 0.3, 2 * n)
    y[2 * n:4 * n] = rng.uniform(-0.2, 0.2, 2 * n) * Om
    y[4 * n + 1:] = (rng.uniform(0.02, 0.08), U(0.03), U(0.03))
    return rotor, u, y


def _blade_inputs(rotor, u, y, k, theta, theta_dd_c):
    """Oracle p, s for blade k (INTERFACE.md), with the oracle's own pitch."""
    P, par = rotor.props, rotor.params
    n = rotor.N
    b, z, bd, zd, psi, lam = rotor.split(y)
    fpl = rotor.sequence == "FPL"
    vpo = par["lag_hinge_pitch_offset"]
    m = u.motion
    p = dict(e=P.e, de=P.de, m=P.outer.m, M=P.outer.M, I=P.outer.I, m_de=P.inner.m,
             M_de=P.inner.M, I_de=P.inner.I, K_beta=par["flap_spring"], K_zeta=par["lag_spring"],
             C_beta=par["flap_damper"], C_zeta=par["lag_damper"])
    s = dict(beta=b[k], zeta=z[k], beta_d=bd[k], zeta_d=zd[k],
             psi=psi + 2 * math.pi * k / n, Omega=u.rotor_speed, Omega_d=u.rotor_accel,
             theta=theta[0] - vpo if fpl else 0.0, theta_d=theta[1] if fpl else 0.0,
             theta_dd_c=theta_dd_c if fpl else 0.0, theta_blade=theta[0], theta_vpo=vpo,
             K1=par["pitch_flap_coupling"], K2=par["pitch_lag_coupling"],
             v=tuple(m.velocity), a=tuple(m.acceleration), w=tuple(m.omega),
             w_d=tuple(m.omega_dot), l=tuple(rotor.hub_offset), g=tuple(m.gravity),
             wind=tuple(u.wind), lam=tuple(lam))
    return p, s


def _oracle(rotor, u, y):
    """Per blade: pitch, aero loads, accelerations, hub loads, all from the oracles."""
    par = rotor.params
    el = rotor.elem
    st = dict(rho=el.rho, r=el.r, width=el.width, lifting=el.lifting, twist=el.twist)
    air = dict(rho=par["air_density"], chord=par["chord"], sound=par["speed_of_sound"],
               R=rotor.R)
    b, z, bd, zd, psi, _ = rotor.split(y)
    out = []
    for k in range(rotor.N):
        psik = psi + 2 * math.pi * k / rotor.N
        th, thd, thddc = OA.pitch((u.collective, u.lateral_cyclic, u.longitudinal_cyclic),
                                  u.control_rates, u.control_accels, psik, u.rotor_speed,
                                  u.rotor_accel, b[k], z[k], bd[k], zd[k],
                                  par["pitch_flap_coupling"], par["pitch_lag_coupling"])
        p, s = _blade_inputs(rotor, u, y, k, (th, thd), thddc)
        A = OA.aero_loads(rotor.sequence, p, s, st, air, rotor.airfoil.coefficients)
        acc = lagrange.accelerations(rotor.sequence, p, dict(s, Q_extra=tuple(A["Q"])))
        F, M = OA.hub_loads(rotor.sequence, p, s, acc, A["force"], A["pos"])
        out.append(dict(theta=th, theta_d=thd, aero=A, acc=np.array(acc), F=F, M=M))
    return out


def _close(got, ref, what):
    got, ref = np.asarray(got, float), np.asarray(ref, float)
    scale = float(np.max(np.abs(ref)))
    err = float(np.max(np.abs(got - ref)))
    assert scale > 0.0 and err <= REL * scale, f"{what}: {err / scale:.2e} of {scale:.3g}"
    return err / scale


@pytest.mark.parametrize("seq", SEQS)
def test_core_matches_aero_oracle(seq):
    """Pitch, α, Q_β,A, Q_ζ,A, β̈, ζ̈ (numpy and kernel) and hub loads against the oracle.

    Truth: the oracle's own derivation (module docstring). Tolerance 1e-10 of the largest
    magnitude (rounding only; see the module docstring). The test would miss an error in the
    airfoil table itself and in the element stations/weights, which both sides share.
    """
    rng = np.random.default_rng({"LFP": 41, "FPL": 42, "FLP": 43}[seq])
    worst = 0.0
    for _ in range(6):
        rotor, u, y = _case(seq, rng)
        ev = rotor.evaluate(y, u)
        orc = _oracle(rotor, u, y)
        worst = max(worst, _close(ev.pitch, [o["theta"] for o in orc], "theta"))
        worst = max(worst, _close(ev.pitch_rate, [o["theta_d"] for o in orc], "theta_dot"))
        worst = max(worst, _close(ev.alpha, [o["aero"]["alpha"] for o in orc], "alpha"))
        worst = max(worst, _close(ev.element_force, [o["aero"]["force"] for o in orc], "dF"))
        worst = max(worst, _close(ev.q_aero, [o["aero"]["Q"] for o in orc], "Q_A"))
        acc = np.array([o["acc"] for o in orc])
        worst = max(worst, _close(ev.accel, acc, "accel numpy"))
        F = sum(o["F"] for o in orc)
        M = sum(o["M"] for o in orc)
        hl = rotor.hub_loads(y, u, ev)
        worst = max(worst, _close(hl.force, F, "hub force numpy"))
        worst = max(worst, _close(hl.moment, M, "hub moment numpy"))
        assert K.AVAILABLE, "the numba kernel is not active"
        if True:
            dy, kout, kpitch = rotor.fast_evaluate(y, rotor.input_vector(u))
            n = rotor.N
            worst = max(worst, _close(np.stack((dy[2 * n:3 * n], dy[3 * n:4 * n]), -1), acc,
                                      "accel kernel"))
            worst = max(worst, _close(kout[K.O_F:K.O_F + 3], F, "hub force kernel"))
            worst = max(worst, _close(kout[K.O_M:K.O_M + 3], M, "hub moment kernel"))
            worst = max(worst, _close(kpitch[0], [o["theta"] for o in orc], "theta kernel"))
            worst = max(worst, _close(kpitch[1], [o["theta_d"] for o in orc], "theta_d kernel"))
        # the aerodynamics is not negligible in these states (the test is not vacuous)
        assert np.max(np.abs(ev.q_aero)) > 100.0
    print(seq, "worst relative difference", worst)


# ----------------------------------------------------------------------------------------------
# self-check of the oracle (counts as an oracle test): its projection against the seed's printed
# closed forms of the aerodynamic generalized forces
# ----------------------------------------------------------------------------------------------
def _printed_q_aero(seq, s, st, A, de):
    """Q_β,A, Q_ζ,A as printed: eqs. 52-53 (F-L-P), C9-C10 (L-F-P), C14-C15 (F-P-L)."""
    rho = np.asarray(st["rho"])
    cphi, sphi = np.cos(A["phi"]), np.sin(A["phi"])
    dL, dD = A["dL"], A["dD"]
    dL1 = dD * sphi + dL * cphi          # ½ρU²c (c_d sin φ + c_l cos φ) dr
    dD1 = dD * cphi - dL * sphi          # ½ρU²c (c_d cos φ − c_l sin φ) dr
    cb, cz = math.cos(s["beta"]), math.cos(s["zeta"])
    if seq == "FLP":
        return np.array([np.sum(dL1 * (de + rho * cz)), np.sum(dD1 * rho)])
    if seq == "LFP":
        return np.array([np.sum(dL1 * rho), np.sum(dD1 * (de + rho * cb))])
    ct, stt = math.cos(s["theta"]), math.sin(s["theta"])
    a1, a2 = de + rho * cz, rho + de * cz
    qb = np.sum(dL * (cphi * ct * a1 + sphi * stt * a2)) \
        - np.sum(dD * (cphi * stt * a2 - sphi * ct * a1))
    return np.array([qb, np.sum(dD1 * rho)])


@pytest.mark.parametrize("seq", SEQS)
def test_oracle_projection_matches_printed_generalized_forces(seq):
    """The oracle's F·∂r/∂q equals the printed Q_A (52-53, C9-C10, C14-C15) with K1 = K2 = 0.

    Truth: the printed closed forms, evaluated on the oracle's own per-element dL, dD, φ. With
    K1 = K2 = 0 the pitch link adds nothing, so the two must agree to rounding: 1e-12 of the
    largest |Q| (sums of 14 elements of O(1e4) N·m terms; measured ~1e-15).
    """
    rng = np.random.default_rng({"LFP": 51, "FPL": 52, "FLP": 53}[seq])
    for _ in range(4):
        rotor, u, y = _case(seq, rng)
        par, el = rotor.params, rotor.elem
        st = dict(rho=el.rho, r=el.r, width=el.width, lifting=el.lifting, twist=el.twist)
        air = dict(rho=par["air_density"], chord=par["chord"], sound=par["speed_of_sound"],
                   R=rotor.R)
        for k in range(rotor.N):
            th = (u.collective - 0.05 * k, 0.3 * k)
            p, s = _blade_inputs(rotor, u, y, k, th, 0.0)
            s.update(K1=0.0, K2=0.0)
            A = OA.aero_loads(seq, p, s, st, air, rotor.airfoil.coefficients)
            ref = _printed_q_aero(seq, s, st, A, p["de"])
            assert np.max(np.abs(ref)) > 100.0
            assert np.max(np.abs(A["Q"] - ref)) <= 1e-12 * np.max(np.abs(ref)), (seq, A["Q"], ref)
