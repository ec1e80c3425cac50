"""Independent sympy oracle for the free rotor speed and the hinge restraints.

The system is the drive shaft and the N blades of test/oracles/lagrange.py, with the azimuth ψ
as one more generalized coordinate (blade k at ψ_k = ψ + 2π(k − 1)/N, ψ̇ = Ω):

    T = ½ I_d Ω² + Σ_k T_blade(β_k, ζ_k, θ_k, ψ_k; β̇_k, ζ̇_k, θ̇_k, Ω)        (eq. 21, both segments)

Lagrange's equations (25a-b) are written for every coordinate x ∈ (β, ζ, θ, ψ) of a blade,
E_x = d/dt ∂T/∂ẋ − ∂T/∂x, from the seed's position vectors (eqs. 2, 14, 19, 44, as transcribed
in lagrange.py) by symbolic differentiation; nothing comes from rotor_dynamics.

* Pitch link (docs/equations.md, "Pitch link"), a workless holonomic constraint on every blade:
  θ_k = θ_0 − A_1s cos ψ_k − B_1s sin ψ_k − K_1 β_k − K_2 ζ_k (C16, F-P-L kinematics use
  θ_k − θ_vpo). The cyclic makes θ depend on ψ too, ∂θ_k/∂ψ = A_1s sin ψ_k − B_1s cos ψ_k: the
  swashplate's rotating ring turns with the shaft, so the link's load does work on δψ as well.
  θ̈_k = θ̈_c + (∂θ_k/∂ψ) Ω̇ − K_1 β̈_k − K_2 ζ̈_k, θ̈_c the rest (controls' rates, Ω²).
* The independent coordinates are (β_1..N, ζ_1..N, ψ). Each equation is the sum over the
  dependent coordinates, Σ_x (∂x/∂q)(E_x − Q_x) = 0 (d'Alembert-Lagrange with the constraint):
      β_k:  (E_β − Q_β) − K_1 (E_θ − Q_θ)
      ζ_k:  (E_ζ − Q_ζ) − K_2 (E_θ − Q_θ)
      ψ:    I_d Ω̇ − Q_drive + Σ_k [(E_ψ − Q_ψ) + (∂θ_k/∂ψ)(E_θ − Q_θ)]
  linear in (β̈_k, ζ̈_k, Ω̇): one (2N + 1) × (2N + 1) system, solved with numpy.
* Generalized forces: gravity by virtual work Q_x,G = ∫ g · ∂r/∂x dm (eq. 39) for all four
  coordinates; the drive torque Q_drive on ψ (positive in the sense of rotation, the sense in
  which ψ grows); the hinge restraints on β and ζ only (below); any further force per blade
  (s["Q_extra"], on β and ζ of the constrained system, as in lagrange.py); optionally element
  forces per blade (s["element_forces"][k] = (F (n, 3), ρ (n,)) on the outboard segment, e.g.
  from aero.aero_loads), whose virtual work Σ F · ∂r/∂x the oracle projects itself on all four
  coordinates with its own Jacobians of eqs. 2, 14, 19.
* Hinge restraints, from their documented definitions (DESIGN §8, docs/equations.md "Hinge
  restraints"), not from the code: springs and stops as a potential
      V = ½ K_β (β − β_ref)² + ½ K_ζ (ζ − ζ_ref)² + ½ k_s Σ_stops (q − q_stop)² beyond the stop
  (sympy Piecewise), Q = −∂V/∂q by symbolic differentiation; dampers −C_β β̇ and either −C_ζ ζ̇
  or −sign(ζ̇) M(|ζ̇|) with M the piecewise-linear table through (0, 0) and the given points,
  extended with its last slope (np.interp on [0, r_n], the last segment's line beyond).

`swashplate_work=False` drops the (∂θ_k/∂ψ)(E_θ − Q_θ) terms from the ψ row (the shaft then
reacts only the Newton-Euler moment of the blades about its axis) while keeping them in θ̈: it
is not a consistent model (its mass matrix is not symmetric, a torque-free rotor with cyclic
does not conserve energy); it is the program's shaft balance before issue 13 (Q_blades = M_z), kept
to show that the checks tell the two apart.

Interface:

    accelerations(sequence, p, s) -> (beta_dd (N,), zeta_dd (N,), Omega_d)
    restraint_forces(p, beta, zeta, beta_d, zeta_d) -> (Q_beta, Q_zeta)   arrays like beta
    restraint_potential(p, beta, zeta) -> V
    energy(sequence, p, s) -> T + V_restraints (kinetic energy of shaft and blades)
    shaft_momentum(sequence, p, s) -> ∂T/∂Ω (angular momentum about the shaft)

p: the blade constants of INTERFACE.md (e, de, m, M, I, m_de, M_de, I_de) plus I_d and the
restraints: K_beta, K_zeta, C_beta, C_zeta, beta_ref, zeta_ref, beta_min, beta_max, zeta_min,
zeta_max (±inf or absent: no stop), k_s, damper_rates, damper_moments (without the origin).
s: psi (blade 1), Omega, v, a, w, w_d, l, g as in INTERFACE.md; per blade arrays beta, zeta,
beta_d, zeta_d (N,); controls (theta_0, A_1s, B_1s), control_rates, control_accels, K1, K2,
theta_vpo; Q_drive; optional Q_extra (N, 2) and element_forces (see above).
"""
from __future__ import annotations

import functools
import math
import time

import numpy as np
import sympy as sp

from . import aero as OA
from . import lagrange as L

SEQUENCES = L.SEQUENCES
COORDS = ((L.b, L.bd), (L.z, L.zd), (L.th, L.thd), (L.psi, L.Om))
ACCELS = (L.bdd, L.zdd, L.thdd, L.Omd)
DERIVATION_TIMES: dict[str, float] = {}


@functools.lru_cache(maxsize=None)
def _derive(seq):
    """E_x linear in the accelerations, and Q_x,G, for x = (β, ζ, θ, ψ) of one blade."""
    t0 = time.perf_counter()
    T = 0
    QG = [0, 0, 0, 0]
    jac_outer = None
    for r, (m0, m1, m2) in ((L.position_outer(seq), (L.m, L.M, L.I)),
                            (L.position_inner(seq), (L.m_de, L.M_de, L.I_de))):
        h, u = L._affine_split(r)
        if jac_outer is None:   # ∂r/∂x = ∂h/∂x + ρ ∂u/∂x of the outboard segment (air loads)
            jac_outer = [[list(h.diff(q)), list(u.diff(q))] for q, _ in COORDS]
        V0, V1 = L._segment_velocity(h, u)
        T += sp.Rational(1, 2) * (m0 * V0.dot(V0) + 2 * m1 * V0.dot(V1) + m2 * V1.dot(V1))
        for k, (q, _) in enumerate(COORDS):   # eq. 39: virtual work of gravity
            QG[k] += m0 * L.G.dot(h.diff(q)) + m1 * L.G.dot(u.diff(q))
    E = [L.Dt(sp.diff(T, qd)) - sp.diff(T, q) for q, qd in COORDS]
    A = [[sp.diff(Ei, a) for a in ACCELS] for Ei in E]
    for row in A:   # E is linear in the accelerations
        for c in row:
            assert not set(ACCELS) & c.free_symbols
    E0 = [Ei.subs({a: 0 for a in ACCELS}) for Ei in E]
    args = L._ARGS_STATE
    out = dict(
        A=sp.lambdify(args, A, modules="math", cse=True),
        E0=sp.lambdify(args, E0, modules="math", cse=True),
        QG=sp.lambdify(args, QG, modules="math", cse=True),
        T=sp.lambdify(args, T, modules="math", cse=True),
        H=sp.lambdify(args, sp.diff(T, L.Om), modules="math", cse=True),
        J=sp.lambdify(args, jac_outer, modules="math", cse=True),
    )
    DERIVATION_TIMES[seq] = time.perf_counter() - t0
    return out


def derive_all():
    """Derive all three sequences and the restraint potential; returns {seq: seconds}."""
    for sq in SEQUENCES:
        _derive(sq)
    _restraints()
    return dict(DERIVATION_TIMES)


# ----------------------------------------------------------------------------------
# hinge restraints from their definitions
# ----------------------------------------------------------------------------------
_RB = sp.symbols("K_beta K_zeta beta_ref zeta_ref beta_min beta_max zeta_min zeta_max k_s",
                 real=True)


@functools.lru_cache(maxsize=None)
def _restraints():
    """V(β, ζ) of springs and stop contacts, and −∂V/∂β, −∂V/∂ζ, lambdified."""
    Kb, Kz, bref, zref, bmin, bmax, zmin, zmax, ks = _RB
    b, z = L.b, L.z

    def beyond(q, lo, hi):   # ½ (q − q_stop)² past either stop, 0 between them
        return sp.Piecewise(((q - lo) ** 2 / 2, q < lo), ((q - hi) ** 2 / 2, q > hi), (0, True))

    V = (Kb * (b - bref) ** 2 / 2 + Kz * (z - zref) ** 2 / 2
         + ks * (beyond(b, bmin, bmax) + beyond(z, zmin, zmax)))
    args = (b, z) + _RB
    return (sp.lambdify(args, V, modules="math"),
            sp.lambdify(args, [-sp.diff(V, b), -sp.diff(V, z)], modules="math"))


def _restraint_args(p):
    g = lambda k, d: float(p.get(k, d))  # noqa: E731
    return (g("K_beta", 0.0), g("K_zeta", 0.0), g("beta_ref", 0.0), g("zeta_ref", 0.0),
            g("beta_min", -math.inf), g("beta_max", math.inf), g("zeta_min", -math.inf),
            g("zeta_max", math.inf), g("k_s", 0.0))


def restraint_potential(p, beta, zeta):
    """V of the springs (with their reference angles) and the stop contacts, summed over blades."""
    V, _ = _restraints()
    ra = _restraint_args(p)
    return float(sum(V(float(b_), float(z_), *ra) for b_, z_ in zip(np.atleast_1d(beta),
                                                                    np.atleast_1d(zeta))))


def damper_table_moment(p, zeta_d):
    """sign(ζ̇) M(|ζ̇|): the table through (0, 0) and the points, last slope beyond them."""
    r = np.concatenate(([0.0], np.asarray(p["damper_rates"], float)))
    mm = np.concatenate(([0.0], np.asarray(p["damper_moments"], float)))
    if r[1] == 0.0:   # the origin given explicitly
        r, mm = r[1:], mm[1:]
    a = np.abs(np.asarray(zeta_d, float))
    inside = np.interp(a, r, mm)
    beyond = mm[-1] + (mm[-1] - mm[-2]) / (r[-1] - r[-2]) * (a - r[-1])
    return np.sign(zeta_d) * np.where(a <= r[-1], inside, beyond)


def restraint_forces(p, beta, zeta, beta_d, zeta_d):
    """(Q_β, Q_ζ) of springs, stops (−∂V/∂q) and dampers, arrays like beta."""
    _, dV = _restraints()
    ra = _restraint_args(p)
    beta, zeta = np.atleast_1d(beta).astype(float), np.atleast_1d(zeta).astype(float)
    qs = np.array([dV(b_, z_, *ra) for b_, z_ in zip(beta, zeta)], float).reshape(-1, 2)
    q_beta = qs[:, 0] - float(p.get("C_beta", 0.0)) * np.asarray(beta_d, float)
    if len(p.get("damper_rates", ())):
        lag = damper_table_moment(p, zeta_d)
    else:
        lag = float(p.get("C_zeta", 0.0)) * np.asarray(zeta_d, float)
    return q_beta, qs[:, 1] - lag


# ----------------------------------------------------------------------------------
# the coupled shaft + blades system
# ----------------------------------------------------------------------------------
def _blades(sequence, p, s):
    """Per blade: numeric args (Ω̇ = 0, θ̈ = 0), ∂θ/∂ψ, θ̈_c (Ω̇ = 0) and the link's K1, K2."""
    seq = L._seq(sequence)
    beta, zeta = np.atleast_1d(s["beta"]), np.atleast_1d(s["zeta"])
    beta_d, zeta_d = np.atleast_1d(s["beta_d"]), np.atleast_1d(s["zeta_d"])
    n = beta.size
    ctrl = tuple(s.get("controls", (0.0, 0.0, 0.0)))
    rates = tuple(s.get("control_rates", (0.0, 0.0, 0.0)))
    accs = tuple(s.get("control_accels", (0.0, 0.0, 0.0)))
    K1, K2 = float(s.get("K1", 0.0)), float(s.get("K2", 0.0))
    vpo = float(s.get("theta_vpo", 0.0)) if seq == "FPL" else 0.0
    out = []
    for k in range(n):
        psi_k = float(s["psi"]) + 2.0 * math.pi * k / n
        th, thd, thddc = OA.pitch(ctrl, rates, accs, psi_k, s["Omega"], 0.0, beta[k], zeta[k],
                                  beta_d[k], zeta_d[k], K1, K2)
        dth_dpsi = ctrl[1] * math.sin(psi_k) - ctrl[2] * math.cos(psi_k)   # ∂θ/∂ψ of C16
        sk = dict(s, beta=beta[k], zeta=zeta[k], beta_d=beta_d[k], zeta_d=zeta_d[k], psi=psi_k,
                  Omega_d=0.0, theta=th - vpo, theta_d=thd)
        out.append((L._num_args(p, sk, 0.0), dth_dpsi, thddc))
    return seq, out, K1, K2


def system(sequence, p, s, swashplate_work=True):
    """Return (A, rhs), A @ (β̈_1..N, ζ̈_1..N, Ω̇) = rhs; rows β_k, ζ_k, ψ (module docstring)."""
    seq, blades, K1, K2 = _blades(sequence, p, s)
    d = _derive(seq)
    n = len(blades)
    A = np.zeros((2 * n + 1, 2 * n + 1))
    rhs = np.zeros(2 * n + 1)
    A[2 * n, 2 * n] = float(p["I_d"])
    rhs[2 * n] = float(s.get("Q_drive", 0.0))
    q_beta, q_zeta = restraint_forces(p, s["beta"], s["zeta"], s["beta_d"], s["zeta_d"])
    q_extra = np.asarray(s.get("Q_extra", np.zeros((n, 2))), float).reshape(n, 2)
    for k, (args, dth_dpsi, thddc) in enumerate(blades):
        Ak = np.array(d["A"](*args), float)      # rows E_(β, ζ, θ, ψ); cols (β̈, ζ̈, θ̈, Ω̇)
        E0 = np.array(d["E0"](*args), float)
        Q = np.array(d["QG"](*args), float)
        if "element_forces" in s:   # virtual work of the element forces on β, ζ, θ and ψ
            force, rho_e = (np.asarray(x, float) for x in s["element_forces"][k])
            J = np.array(d["J"](*args), float)   # (x, 0/1, 3): ∂r/∂x = J0 + ρ J1
            Q += np.einsum("nk,xk->x", force, J[:, 0]) + np.einsum("nk,n,xk->x", force, rho_e,
                                                                    J[:, 1])
        Q[0] += q_beta[k] + q_extra[k, 0]
        Q[1] += q_zeta[k] + q_extra[k, 1]
        # θ̈ = θ̈_c + (∂θ/∂ψ) Ω̇ − K1 β̈ − K2 ζ̈: columns of the independent accelerations
        cols = np.stack((Ak[:, 0] - K1 * Ak[:, 2], Ak[:, 1] - K2 * Ak[:, 2],
                         Ak[:, 3] + dth_dpsi * Ak[:, 2]), axis=1)
        res = Q - E0 - Ak[:, 2] * thddc         # E_x − Q_x = cols @ x + ... → cols @ x = res
        # rows: Σ_x (∂x/∂q) (E_x − Q_x), ∂θ/∂(β, ζ, ψ) = (−K1, −K2, ∂θ/∂ψ)
        link_psi = dth_dpsi if swashplate_work else 0.0
        rows = np.array([[1.0, 0.0, -K1, 0.0], [0.0, 1.0, -K2, 0.0], [0.0, 0.0, link_psi, 1.0]])
        Ck, rk = rows @ cols, rows @ res
        idx = (k, n + k, 2 * n)
        for i in range(3):
            rhs[idx[i]] += rk[i]
            for j in range(3):
                A[idx[i], idx[j]] += Ck[i, j]
    return A, rhs


def accelerations(sequence, p, s, swashplate_work=True):
    """(β̈ (N,), ζ̈ (N,), Ω̇) of the coupled shaft and blades."""
    A, rhs = system(sequence, p, s, swashplate_work)
    x = np.linalg.solve(A, rhs)
    n = (x.size - 1) // 2
    return x[:n], x[n:2 * n], float(x[2 * n])


def energy(sequence, p, s):
    """T of shaft and blades (θ̇ of the pitch link) + V of springs and stops (no gravity)."""
    seq, blades, _, _ = _blades(sequence, p, s)
    d = _derive(seq)
    T = 0.5 * float(p["I_d"]) * float(s["Omega"]) ** 2
    T += sum(float(d["T"](*args)) for args, _, _ in blades)
    return T + restraint_potential(p, s["beta"], s["zeta"])


def shaft_momentum(sequence, p, s):
    """∂T/∂Ω at fixed θ̇ (the angular momentum about the shaft axis, −z, of shaft and blades)."""
    seq, blades, _, _ = _blades(sequence, p, s)
    d = _derive(seq)
    return float(p["I_d"]) * float(s["Omega"]) + sum(float(d["H"](*a)) for a, _, _ in blades)
