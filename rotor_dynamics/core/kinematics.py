"""Blade kinematics per hinge sequence, as data: each sequence is a chain of joints.

All vectors are components in the seed's hub-body frame (x forward, y right, z down) and all
time derivatives are taken relative to that frame (the seed's ∂/∂t). The chain starts at the
rotating-shaft frame S(ψ) of eq. 2 / eq. 13, whose columns are x_3 = (sin ψ, cos ψ, 0),
y_3 = (−cos ψ, sin ψ, 0), z_3 = z; it turns at −Ω about z (counter-clockwise seen from above).

    L-F-P (eqs. 1-2):    S(ψ) · T(e_ζ) · R_z(+ζ) · [Δe segment] · T(Δe) · R_x(−β) · blade
    F-P-L (eqs. 8-14):   S(ψ) · T(e_β) · R_x(−β) · [Δe segment] · T(Δe) · R_y(+θ) · R_z(+ζ) · blade
    F-L-P (eq. 19):      S(ψ) · T(e_β) · R_x(−β) · [Δe segment] · T(Δe) · R_z(+ζ) · blade

T(L) moves the origin L along the current y axis; R_k(φ) rotates about the current k axis (the
matrices of eqs. 1, 9, 11). The blade span axis is the y axis of the last body, so an element at
distance ρ outboard of the outer hinge is r = o + ρ u (eqs. 2, 14, 19 with r_β or r_ζ = ρ).
The frame of that last body is the seed's x_1, y_1, z_1 with the lag rotation folded in, so its x
axis is the u_T direction and its z axis the u_P direction of eqs. 54 and C11.

Because r is affine in ρ, every velocity, acceleration and Jacobian is X0 + ρ X1, and the
inertia integrals reduce exactly to the mass moments m, M, I.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# (kind, axis or length, sign, coordinate)
CHAINS: dict[str, tuple[tuple, ...]] = {
    "LFP": (("T", "e"), ("R", 2, +1.0, "zeta"), ("INBOARD",), ("T", "de"), ("R", 0, -1.0, "beta")),
    "FPL": (("T", "e"), ("R", 0, -1.0, "beta"), ("INBOARD",), ("T", "de"), ("R", 1, +1.0, "theta"),
            ("R", 2, +1.0, "zeta")),
    "FLP": (("T", "e"), ("R", 0, -1.0, "beta"), ("INBOARD",), ("T", "de"), ("R", 2, +1.0, "zeta")),
}
SEQUENCES = tuple(CHAINS)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (..., 3) arrays (cheaper than np.cross for small arrays)."""
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx), axis=-1)


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


@dataclass
class Body:
    """A rigid body of the chain: a segment whose span is its y axis, starting at `origin`."""

    origin: np.ndarray        # (N, 3) position of the body's hinge point
    velocity: np.ndarray      # (N, 3) relative velocity of that point
    acceleration: np.ndarray  # (N, 3) relative acceleration of that point, q̈ = 0 (bias part)
    axes: list[np.ndarray]    # [x, y, z] body axes, each (N, 3)
    omega: np.ndarray         # (N, 3) angular velocity relative to the hub-body frame
    omega_dot: np.ndarray     # (N, 3) its derivative, q̈ = 0 (bias part)
    jac: dict[str, tuple[np.ndarray, np.ndarray]]  # coordinate -> (J0, J1): ∂r/∂q = J0 + ρ J1

    @property
    def span(self) -> np.ndarray:
        return self.axes[1]

    def point_velocity(self, rho: np.ndarray) -> np.ndarray:
        """Relative velocity of points at distance rho (N, n) along the span: (N, n, 3)."""
        return (self.velocity[:, None, :]
                + rho[..., None] * cross(self.omega, self.span)[:, None, :])


def chain(sequence: str, e: float, de: float, psi: np.ndarray, Omega: float, Omega_dot: float,
          q: dict[str, np.ndarray], qd: dict[str, np.ndarray],
          qdd: dict[str, np.ndarray]) -> tuple[Body, Body]:
    """Walk the joint chain of `sequence` for N blades; return (Δe segment body, outboard body).

    q, qd, qdd map 'beta', 'zeta', 'theta' to (N,) arrays; qdd holds only the accelerations that
    are not unknowns of the step (the control part of θ̈ for F-P-L, zeros otherwise).
    """
    n = psi.shape[0]
    zero = np.zeros((n, 3))
    s, c = np.sin(psi), np.cos(psi)
    axes = [np.stack((s, c, np.zeros(n)), -1), np.stack((-c, s, np.zeros(n)), -1),
            np.tile([0.0, 0.0, 1.0], (n, 1))]
    omega = np.tile([0.0, 0.0, -Omega], (n, 1))
    omega_dot = np.tile([0.0, 0.0, -Omega_dot], (n, 1))
    origin, vel, acc = zero, zero, zero
    joints: list[tuple[str, np.ndarray, np.ndarray]] = []  # (coordinate, axis·sign, joint origin)
    lengths = {"e": e, "de": de}
    inboard = None
    for step in CHAINS[sequence]:
        if step[0] == "T":
            arm = lengths[step[1]] * axes[1]
            w_x_arm = cross(omega, arm)
            origin = origin + arm
            vel = vel + w_x_arm
            acc = acc + cross(omega_dot, arm) + cross(omega, w_x_arm)
        elif step[0] == "R":
            _, k, sign, name = step
            a = sign * axes[k]
            ang = sign * q[name]
            rate = qd[name][:, None] * a  # φ̇ times the joint axis
            # the axis turns with its parent
            omega_dot = omega_dot + qdd[name][:, None] * a + cross(omega, rate)
            omega = omega + rate
            i, j = (k + 1) % 3, (k + 2) % 3
            cs, sn = np.cos(ang)[:, None], np.sin(ang)[:, None]
            axes = list(axes)
            axes[i], axes[j] = cs * axes[i] + sn * axes[j], -sn * axes[i] + cs * axes[j]
            joints.append((name, a, origin))
        else:  # INBOARD: the segment between the hinges is the current body
            inboard = _body(origin, vel, acc, axes, omega, omega_dot, joints)
    return inboard, _body(origin, vel, acc, axes, omega, omega_dot, joints)


def _body(origin, vel, acc, axes, omega, omega_dot, joints) -> Body:
    jac: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for name, a, o in joints:  # ∂r/∂q = a × (r − o_joint), a already carries the sign
        J0, J1 = cross(a, origin - o), cross(a, axes[1])
        if name in jac:
            J0, J1 = J0 + jac[name][0], J1 + jac[name][1]
        jac[name] = (J0, J1)
    return Body(origin, vel, acc, list(axes), omega, omega_dot, jac)
