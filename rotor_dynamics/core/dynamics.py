"""Inertia dynamics and the non-aerodynamic generalized forces of the flap-lag equations.

Lagrange's equations (25a-b) for a rigid blade are evaluated in their equivalent
d'Alembert form: for each generalized coordinate q_i (β, ζ)

    ∫ (∂r/∂q_i) · (a_P − g) dm = Q_i,A + Q_i,S + Q_i,D                          (25a-b, 39)

where a_P is the inertial acceleration of the element at r (eq. 5 differentiated once more,
with a_o of eq. 28), g the gravity vector (eq. 41: g·(A1, A2, A3)), and the right-hand side the
aerodynamic (52-53, C9-C10, C14-C15), spring (56a-b) and damper (56c-d) generalized forces. The
gravity term on the left is the seed's Q_G (46-47, C3, C12-C13) moved across. For F-P-L the
pitch link θ = θ_c(t) − K1 β − K2 ζ is a workless constraint, so ∂r/∂q_i is the total derivative
(∂r/∂β − K1 ∂r/∂θ, ∂r/∂ζ − K2 ∂r/∂θ) in both the virtual displacements and the accelerations
(docs/equations.md, "Pitch link"); with K1 = K2 = 0 these are the seed's equations. With
r = o + ρu the integrals are exact in the mass moments m, M, I of each segment, so this is the
same set of equations as the seed's (26-27 + A2, 29-30 + A4, 31-32 + A4) without expanding them.

Symbols (seed -> code): β flap, ζ lag, θ pitch, ψ azimuth, Ω Omega, Ω̇ Omega_dot,
v_o = (ẋ_o, ẏ_o, ż_o) `velocity`, a_o = (a_x, a_y, a_z) `acceleration`, ω = (p, q, r) `omega`,
ω̇ `omega_dot`, r_H = (l_x, l_y, l_z) `hub_offset`, K_β, K_ζ springs, C_β, C_ζ dampers,
K_1, K_2 pitch-flap and pitch-lag couplings.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .blade import BladeProperties, SegmentMass
from .kinematics import Body, chain, cross, dot


@dataclass
class Motion:
    """Aircraft motion at the c.g., in hub-body components (x fwd, y right, z down)."""

    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))       # v_o
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))   # a_o, eq. 28
    omega: np.ndarray = field(default_factory=lambda: np.zeros(3))          # (p, q, r)
    omega_dot: np.ndarray = field(default_factory=lambda: np.zeros(3))      # (ṗ, q̇, ṙ)
    gravity: np.ndarray = field(default_factory=lambda: np.zeros(3))        # g (A1, A2, A3)
    hub_offset: np.ndarray = field(default_factory=lambda: np.zeros(3))     # (l_x, l_y, l_z)


@dataclass(frozen=True)
class HingeRestraints:
    """Hinge springs, dampers and stops (eq. 56a-d, DESIGN 8 "Hinge restraints").

    Spring moment −K (q − q_ref); a stop is a one-sided undamped contact spring −k_s (q − q_stop)
    beyond the stop angle (±inf: no stop), so a bounce conserves energy; a non-empty damper table
    (rates ≥ 0 from 0, moments) replaces the lag damper −C_ζ ζ̇ by the odd piecewise-linear
    −sign(ζ̇) M(|ζ̇|), extended past the last rate with the last slope.
    """

    K_beta: float = 0.0
    K_zeta: float = 0.0
    C_beta: float = 0.0
    C_zeta: float = 0.0
    beta_ref: float = 0.0
    zeta_ref: float = 0.0
    beta_min: float = -np.inf
    beta_max: float = np.inf
    zeta_min: float = -np.inf
    zeta_max: float = np.inf
    stop_stiffness: float = 0.0
    damper_rates: tuple = ()     # with the origin: (0, r_1, ...)
    damper_moments: tuple = ()   # (0, M_1, ...)

    @classmethod
    def from_params(cls, p) -> "HingeRestraints":
        """From a validated parameter dict (schema): empty stop arrays are no stop (±inf)."""
        rates, moments = list(p["lag_damper_rates"]), list(p["lag_damper_moments"])
        if rates and rates[0] > 0.0:
            rates, moments = [0.0] + rates, [0.0] + moments

        def stop(name, none):
            return p[name][0] if p[name] else none

        return cls(p["flap_spring"], p["lag_spring"], p["flap_damper"], p["lag_damper"],
                   p["flap_spring_reference"], p["lag_spring_reference"],
                   stop("droop_stop", -np.inf), stop("flap_stop", np.inf),
                   stop("lag_stop_lead", -np.inf), stop("lag_stop_lag", np.inf),
                   p["stop_stiffness"], tuple(rates), tuple(moments))

    @property
    def has_stops(self) -> bool:
        stops = [self.beta_min, self.beta_max, self.zeta_min, self.zeta_max]
        return bool(np.isfinite(stops).any())

    def moments(self, beta, zeta, beta_d, zeta_d):
        """(Q_β, Q_ζ) of springs (56a-b), dampers (56c-d) and stops, arrays (N,)."""
        q_beta = -(self.K_beta * (beta - self.beta_ref) + self.C_beta * beta_d)
        if self.damper_rates:
            damping = lag_damper_moment(self.damper_rates, self.damper_moments, zeta_d)
        else:
            damping = self.C_zeta * zeta_d
        q_zeta = -(self.K_zeta * (zeta - self.zeta_ref) + damping)
        if self.has_stops:
            ks = self.stop_stiffness
            q_beta = q_beta - ks * (np.minimum(beta - self.beta_min, 0.0)
                                    + np.maximum(beta - self.beta_max, 0.0))
            q_zeta = q_zeta - ks * (np.minimum(zeta - self.zeta_min, 0.0)
                                    + np.maximum(zeta - self.zeta_max, 0.0))
        return q_beta, q_zeta


def lag_damper_moment(rates, moments, zeta_d):
    """Return the damper table's moment sign(ζ̇) M(|ζ̇|).

    M is piecewise linear through (rates, moments), which start at (0, 0), extended past the last
    rate with the last segment's slope.
    """
    x, m = np.asarray(rates, float), np.asarray(moments, float)
    a = np.abs(zeta_d)
    k = np.clip(np.searchsorted(x, a, side="right") - 1, 0, x.size - 2)
    slope = (m[k + 1] - m[k]) / (x[k + 1] - x[k])
    return np.sign(zeta_d) * (m[k] + slope * (a - x[k]))


def _seg(mass: SegmentMass, X0, X1, Y0, Y1):
    """∫ (X0 + ρX1)·(Y0 + ρY1) dm over a segment."""
    return mass.m * dot(X0, Y0) + mass.M * (dot(X0, Y1) + dot(X1, Y0)) + mass.I * dot(X1, Y1)


def inertial_acceleration(body: Body, motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """Bias (q̈ = 0) inertial acceleration of the body's points, a = B0 + ρ B1, minus gravity.

    a_P = a_o + ω̇ × (r_H + r) + ω × (ω × (r_H + r)) + 2 ω × ∂r/∂t + ∂²r/∂t²
    (eq. 5 differentiated)
    """
    w, wd = motion.omega, motion.omega_dot
    arm = motion.hub_offset[None, :] + body.origin
    u = body.span
    wu = cross(body.omega, u)
    B0 = (motion.acceleration - motion.gravity)[None, :] + cross(wd[None, :], arm) \
        + cross(w[None, :], cross(w[None, :], arm)) + 2.0 * cross(w[None, :], body.velocity) \
        + body.acceleration
    B1 = cross(wd[None, :], u) + cross(w[None, :], cross(w[None, :], u)) \
        + 2.0 * cross(w[None, :], wu) + cross(body.omega_dot, u) + cross(body.omega, wu)
    return B0, B1


@dataclass
class FlapLagSystem:
    """Everything needed for one blade-set evaluation: bodies, bias accelerations, equations."""

    inboard: Body
    outboard: Body
    bias_in: tuple[np.ndarray, np.ndarray]
    bias_out: tuple[np.ndarray, np.ndarray]
    coupled_out: dict[str, tuple[np.ndarray, np.ndarray]]  # Ĵ_j: acceleration per unit q̈_j
    mass_matrix: np.ndarray   # (N, 2, 2), rows/cols (β, ζ)
    rhs: np.ndarray           # (N, 2) without aerodynamic forces


def assemble(sequence: str, props: BladeProperties, restraints: HingeRestraints, motion: Motion,
             psi, Omega, Omega_dot, beta, zeta, beta_d, zeta_d,
             theta=None, theta_d=None, theta_dd_c=None, K1: float = 0.0,
             K2: float = 0.0) -> FlapLagSystem:
    """Mass matrix and right-hand side of the flap-lag equations for N blades (arrays (N,))."""
    n = psi.shape[0]
    zeros = np.zeros(n)
    theta = zeros if theta is None else theta
    theta_d = zeros if theta_d is None else theta_d
    theta_dd_c = zeros if theta_dd_c is None else theta_dd_c
    q = {"beta": beta, "zeta": zeta, "theta": theta}
    qd = {"beta": beta_d, "zeta": zeta_d, "theta": theta_d}
    qdd = {"beta": zeros, "zeta": zeros, "theta": theta_dd_c}
    inb, outb = chain(sequence, props.e, props.de, psi, Omega, Omega_dot, q, qd, qdd)
    b_in, b_out = inertial_acceleration(inb, motion), inertial_acceleration(outb, motion)

    # F-P-L: the pitch link to the swashplate holds θ = θ_c(t) − K1 β − K2 ζ (C16), a workless
    # holonomic constraint. With it substituted, r = r(β, ζ, θ(β, ζ, t)) and both the virtual
    # displacements (rows) and the accelerations (columns, via θ̈ = θ̈_c − K1 β̈ − K2 ζ̈) use the
    # total Jacobians Ĵ_q = J_q + (∂θ/∂q) J_θ = J_q − K J_θ; the mass matrix is then symmetric and
    # the Jacobi integral is conserved in vacuum (docs/equations.md, "Pitch link").
    coupled = dict(outb.jac)
    if "theta" in outb.jac:
        Jt0, Jt1 = outb.jac["theta"]
        for name, k in (("beta", K1), ("zeta", K2)):
            J0, J1 = outb.jac[name]
            coupled[name] = (J0 - k * Jt0, J1 - k * Jt1)

    names = ("beta", "zeta")
    Mm = np.zeros((n, 2, 2))
    rhs = np.zeros((n, 2))
    for i, qi in enumerate(names):
        Ji = coupled[qi]
        rhs[:, i] = -_seg(props.outer, Ji[0], Ji[1], b_out[0], b_out[1])
        for j, qj in enumerate(names):
            Mm[:, i, j] = _seg(props.outer, Ji[0], Ji[1], *coupled[qj])
        if qi in inb.jac:  # the Δe segment moves with the inner hinge only (appendix A)
            Ki = inb.jac[qi]
            rhs[:, i] -= _seg(props.inner, Ki[0], Ki[1], b_in[0], b_in[1])
            Mm[:, i, i] += _seg(props.inner, Ki[0], Ki[1], Ki[0], Ki[1])
    q_beta, q_zeta = restraints.moments(beta, zeta, beta_d, zeta_d)   # 56a-d, stops, damper table
    rhs[:, 0] += q_beta
    rhs[:, 1] += q_zeta
    return FlapLagSystem(inb, outb, b_in, b_out, coupled, Mm, rhs)


def solve2(Mm: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve N 2x2 systems in closed form (Cramer), (N, 2)."""
    a, b, c, d = Mm[:, 0, 0], Mm[:, 0, 1], Mm[:, 1, 0], Mm[:, 1, 1]
    det = a * d - b * c
    return np.stack(((d * rhs[:, 0] - b * rhs[:, 1]) / det,
                     (a * rhs[:, 1] - c * rhs[:, 0]) / det), -1)


def generalized_force(body: Body, force: np.ndarray, rho: np.ndarray, jac=None) -> np.ndarray:
    """Virtual work of element forces (N, n, 3) at stations rho (n,): (Q_β, Q_ζ), eq. 39b-c.

    `jac` (default body.jac) gives ∂r/∂q; pass FlapLagSystem.coupled_out for the outboard body
    so that F-P-L's virtual displacements include the pitch link's ∂θ/∂q (see `assemble`).
    """
    jac = body.jac if jac is None else jac
    out = np.empty(force.shape[:1] + (2,))
    for i, qi in enumerate(("beta", "zeta")):
        J0, J1 = jac[qi]
        out[:, i] = np.einsum("bnk,bk->b", force, J0) + np.einsum("bnk,bk,n->b", force, J1, rho)
    return out
