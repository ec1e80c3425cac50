"""Every frame conversion between ROS (REP-103/REP-145) and the seed's hub-body frame.

ROS side: base frame x forward, y left, z up (FLU); world ENU; IMU linear_acceleration is the
specific force f = a − g (reads +g up at rest). Seed side (NASA TM-100023 fig. 5): body axes
x forward, y right, z down (FRD), and the hub-body frame is the body frame turned by the shaft
tilt, v_hub = T_ji v_body with T_ji = T_j T_i (eq. 4a):

    T_i = [[cos i, 0, sin i], [0, 1, 0], [−sin i, 0, cos i]]   (i > 0: shaft top tilted forward)
    T_j = [[1, 0, 0], [0, cos j, sin j], [0, −sin j, cos j]]   (j > 0: shaft top tilted right)

The published hub frame (`hub_frame_id`) is the hub-body frame with y and z reversed: x forward,
y left, z up along the shaft.

A clockwise rotor is computed as the mirror image (y → −y) of a counter-clockwise one: polar
vectors (positions, velocities, accelerations, forces) v → M v and axial vectors (rates,
moments) ω → −M ω, with M = diag(1, −1, 1) in hub-body axes. Lateral cyclic changes sign in the
mirror so that the same `lateral_cyclic` tilts either rotor's disc the same way in the aircraft.
"""
from __future__ import annotations

import math

import numpy as np

FLU_TO_FRD = np.diag([1.0, -1.0, -1.0])   # also hub-body (z down) <-> published hub frame (z up)
MIRROR = np.diag([1.0, -1.0, 1.0])


def shaft_transform(tilt_forward: float, tilt_lateral: float) -> np.ndarray:
    """T_ji = T_j T_i: body FRD components -> hub-body components (eq. 4a)."""
    ci, si = math.cos(tilt_forward), math.sin(tilt_forward)
    cj, sj = math.cos(tilt_lateral), math.sin(tilt_lateral)
    Ti = np.array([[ci, 0.0, si], [0.0, 1.0, 0.0], [-si, 0.0, ci]])
    Tj = np.array([[1.0, 0.0, 0.0], [0.0, cj, sj], [0.0, -sj, cj]])
    return Tj @ Ti


def gravity_components(theta_a: float, phi_a: float, g: float, tilt_forward: float) -> np.ndarray:
    """Return g (A1, A2, A3) of eqs. 41-42 from the pitch θ_a and roll φ_a (lateral tilt zero)."""
    i = tilt_forward
    return g * np.array([
        math.sin(i) * math.cos(phi_a) * math.cos(theta_a) - math.cos(i) * math.sin(theta_a),
        math.sin(phi_a) * math.cos(theta_a),
        math.cos(i) * math.cos(phi_a) * math.cos(theta_a) + math.sin(i) * math.sin(theta_a),
    ])


def quat_to_matrix(q) -> np.ndarray:
    """Rotation matrix of a unit quaternion (x, y, z, w): body (FLU) components -> world (ENU)."""
    x, y, z, w = q
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


class HubFrame:
    """Convert ROS base-frame (FLU) vectors to the rotor's hub-body frame and back.

    The hub-body frame is the rotor's computational frame.
    """

    def __init__(self, tilt_forward: float, tilt_lateral: float, clockwise: bool) -> None:
        self.T = shaft_transform(tilt_forward, tilt_lateral) @ FLU_TO_FRD   # FLU -> hub-body
        self.clockwise = clockwise
        self.M = MIRROR if clockwise else np.eye(3)

    # ROS base (FLU) -> computational hub-body (mirrored for cw)
    def polar(self, v_flu) -> np.ndarray:
        return self.M @ (self.T @ np.asarray(v_flu, float))

    def axial(self, w_flu) -> np.ndarray:
        w = self.T @ np.asarray(w_flu, float)
        return -(self.M @ w) if self.clockwise else w

    def polar_rows(self, v: np.ndarray) -> np.ndarray:
        """`polar` for (K, 3) rows."""
        return v @ (self.M @ self.T).T

    def axial_rows(self, w: np.ndarray) -> np.ndarray:
        A = -(self.M @ self.T) if self.clockwise else self.T
        return w @ A.T

    def lateral_cyclic(self, a1s: float) -> float:
        return -a1s if self.clockwise else a1s

    # computational hub-body -> published hub frame (x fwd, y left, z up along the shaft)
    def force_out(self, f_hub) -> np.ndarray:
        return FLU_TO_FRD @ (self.M @ np.asarray(f_hub, float))

    def moment_out(self, m_hub) -> np.ndarray:
        m = -(self.M @ m_hub) if self.clockwise else np.asarray(m_hub, float)
        return FLU_TO_FRD @ m


def specific_force_at_cg(f_imu, omega, omega_dot, r_imu) -> np.ndarray:
    """Move a specific force measured at r_imu (rigid body) to the c.g.: f − ω̇×r − ω×(ω×r).

    Works row-wise on (K, 3) arrays as well as on single vectors.
    """
    f = np.asarray(f_imu, float)
    if not np.any(r_imu):   # IMU at the c.g.: nothing to move (and exactly f)
        return f
    r = np.broadcast_to(np.asarray(r_imu, float), np.shape(f_imu))
    return f - np.cross(omega_dot, r) - np.cross(omega, np.cross(omega, r))


def world_to_body_rows(q: np.ndarray, v_world: np.ndarray) -> np.ndarray:
    """Rotate world (ENU) vectors into the body (FLU), row-wise: R(q)ᵀ v.

    q are unit quaternions (x, y, z, w) in (K, 4) rows, R the body -> world matrix of
    `quat_to_matrix`.
    """
    x, y, z, w = np.asarray(q, float).T
    vx, vy, vz = np.asarray(v_world, float).T
    # the columns of R are the rows of Rᵀ
    bx = (1 - 2 * (y * y + z * z)) * vx + 2 * (x * y + z * w) * vy + 2 * (x * z - y * w) * vz
    by = 2 * (x * y - z * w) * vx + (1 - 2 * (x * x + z * z)) * vy + 2 * (y * z + x * w) * vz
    bz = 2 * (x * z + y * w) * vx + 2 * (y * z - x * w) * vy + (1 - 2 * (x * x + y * y)) * vz
    return np.stack((bx, by, bz), -1)
