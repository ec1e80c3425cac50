"""The N-blade rotor: state vector, pure right-hand side, fixed-azimuth-step RK4, hub loads.

State vector y (length 4N + 4), all in the rotor's own (counter-clockwise) frame:

    y = [β_1..β_N, ζ_1..ζ_N, β̇_1..β̇_N, ζ̇_1..ζ̇_N, ψ, λ0, λs, λc]

Blade k sits at ψ_k = ψ + 2π(k−1)/N. Inputs (`RotorInputs`) are in the seed's hub-body frame
(x forward, y right, z down); `rotor_dynamics.frames` converts from ROS frames and mirrors a
clockwise rotor into this one.

Blade pitch (seed θ, eq. 55 and C16-C17):
    θ_k   = θ0 − A1s cos ψ_k − B1s sin ψ_k − K1 β_k − K2 ζ_k        (root pitch, published)
    θ̇_k   = θ̇0 − (Ȧ1s + B1s Ω) cos ψ_k − (Ḃ1s − A1s Ω) sin ψ_k − K1 β̇_k − K2 ζ̇_k      (C17)
F-P-L carries θ_k − θ_vpo on its pitch bearing, inboard of the lag hinge (C16), and the element
angle of attack adds θ_vpo + θ_t,r (C18); L-F-P and F-L-P add θ_k + θ_t,r (eq. 55).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Mapping

import numpy as np

from . import inflow as inflow_mod
from . import kernel as K
from .airfoil import (BLEND_WIDTH, MACH_ONSET, MACH_ONSET_WIDTH, REVERSE_STALL_ANGLE, STALL_ANGLE,
                      TableAirfoil, compressibility, make_airfoil)
from .blade import BladeProperties, blade_properties, elements
from .dynamics import FlapLagSystem, HingeRestraints, Motion, assemble, generalized_force, solve2
from .kinematics import cross, dot
from .schema import validate


@dataclass
class RotorInputs:
    """Everything outside the rotor, at one instant, in hub-body axes of a ccw rotor."""

    motion: Motion = field(default_factory=Motion)   # hub_offset is filled in by the rotor
    rotor_speed: float = 27.0                         # Ω, rad/s
    rotor_accel: float = 0.0                          # Ω̇, rad/s²
    collective: float = 0.0                           # θ0
    lateral_cyclic: float = 0.0                       # A1s
    longitudinal_cyclic: float = 0.0                  # B1s
    control_rates: np.ndarray = field(default_factory=lambda: np.zeros(3))   # (θ̇0, Ȧ1s, Ḃ1s)
    control_accels: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (θ̈0, Ä1s, B̈1s)
    wind: np.ndarray = field(default_factory=lambda: np.zeros(3))            # air velocity
    drive_torque: float = 0.0                         # Q_drive, N·m (free rotor speed only)
    ground_effect: float = 0.0   # (R/4z)², z the hub height (inflow.ground_effect_strength); 0 off


@dataclass
class HubLoads:
    """Loads the blades put on the hub, about the hub centre, seed hub-body axes (z down)."""

    force: np.ndarray
    moment: np.ndarray
    aero_force: np.ndarray
    aero_moment: np.ndarray
    thrust: float   # aerodynamic + inertial, along the shaft, positive up (−F_z)
    torque: float   # about the shaft, positive when the rotor absorbs power (+M_z for ccw)
    power: float    # torque · Ω


@dataclass
class Evaluation:
    """One right-hand-side evaluation, kept for loads and diagnostics."""

    system: FlapLagSystem
    accel: np.ndarray          # (N, 2) β̈, ζ̈
    pitch: np.ndarray          # (N,) θ_k root pitch
    pitch_rate: np.ndarray
    azimuths: np.ndarray
    element_force: np.ndarray  # (N, n, 3) aerodynamic force per element
    element_pos: np.ndarray    # (N, n, 3)
    alpha: np.ndarray          # (N, n) angle of attack
    mach: np.ndarray
    q_aero: np.ndarray         # (N, 2)
    coeffs: np.ndarray         # (C_T, C_s, C_c) aerodynamic
    lam_dot: np.ndarray
    mu: float
    lam_free: float


class Rotor:
    """One articulated rotor built from a validated parameter dict (see `schema`)."""

    def __init__(self, params: Mapping[str, Any] | None = None) -> None:
        p = validate(params or {})
        self.params = p
        self.sequence: str = p["hinge_sequence"]
        self.N: int = p["num_blades"]
        self.props: BladeProperties = blade_properties(p)
        self.elem = elements(p, self.props)
        self.airfoil = make_airfoil(p)
        self.restraints = HingeRestraints.from_params(p)
        self.blade_offsets = 2.0 * math.pi * np.arange(self.N) / self.N
        self.R = p["radius"]
        self.free = p["rotor_speed_mode"] == "free"
        self.drivetrain_inertia = p["drivetrain_inertia"]
        self.area = math.pi * self.R**2
        self.hub_offset = np.zeros(3)  # l = (l_x, l_y, l_z), set by the frames layer
        self.use_kernel = K.AVAILABLE
        self._kernel_arrays()

    @property
    def hub_offset(self) -> np.ndarray:
        return self._hub_offset

    @hub_offset.setter
    def hub_offset(self, value) -> None:
        self._hub_offset = np.asarray(value, float).copy()
        if hasattr(self, "_cfg"):
            self._cfg[K.C_LX:K.C_LZ + 1] = self._hub_offset

    def _kernel_arrays(self) -> None:
        """Flat arrays for the compiled kernel (same parameters as the numpy path)."""
        p, b = self.params, self.props
        r = self.restraints
        cfg = np.zeros(K.NC + 2 * len(r.damper_rates))
        cfg[K.C_E], cfg[K.C_DE] = b.e, b.de
        cfg[K.C_MO], cfg[K.C_SO], cfg[K.C_IO] = b.outer.m, b.outer.M, b.outer.I
        cfg[K.C_MI], cfg[K.C_SI], cfg[K.C_II] = b.inner.m, b.inner.M, b.inner.I
        cfg[K.C_KB], cfg[K.C_KZ], cfg[K.C_CB], cfg[K.C_CZ] = r.K_beta, r.K_zeta, r.C_beta, r.C_zeta
        cfg[K.C_IDRIVE] = p["drivetrain_inertia"]
        cfg[K.C_BREF], cfg[K.C_ZREF], cfg[K.C_KSTOP] = r.beta_ref, r.zeta_ref, r.stop_stiffness
        cfg[K.C_BMIN], cfg[K.C_BMAX], cfg[K.C_ZMIN], cfg[K.C_ZMAX] = (r.beta_min, r.beta_max,
                                                                      r.zeta_min, r.zeta_max)
        nd = len(r.damper_rates)
        cfg[K.C_NDAMP] = nd
        cfg[K.NC:K.NC + nd], cfg[K.NC + nd:] = r.damper_rates, r.damper_moments
        cfg[K.C_K1], cfg[K.C_K2], cfg[K.C_VPO] = (p["pitch_flap_coupling"],
                                                  p["pitch_lag_coupling"],
                                                  p["lag_hinge_pitch_offset"])
        cfg[K.C_R], cfg[K.C_CHORD], cfg[K.C_RHO], cfg[K.C_SOUND] = (self.R, p["chord"],
                                                                    p["air_density"],
                                                                    p["speed_of_sound"])
        cfg[K.C_LIFT] = p["lift_curve_slope"]
        cfg[K.C_D0], cfg[K.C_D1], cfg[K.C_D2] = p["drag_coefficients"]
        cfg[K.C_LX:K.C_LZ + 1] = self._hub_offset
        cfg[K.C_STALL], cfg[K.C_RSTALL], cfg[K.C_BLEND] = (STALL_ANGLE, REVERSE_STALL_ANGLE,
                                                           BLEND_WIDTH)
        cfg[K.C_TIPB2] = p["tip_loss_factor"] ** 2
        comp = compressibility(p)   # built-in airfoil's Mach factors; inf thresholds: exactly off
        cfg[K.C_MACH_ON], cfg[K.C_MACH_INV_WIDTH] = ((MACH_ONSET, 1.0 / MACH_ONSET_WIDTH) if comp
                                                     else (math.inf, 1.0))
        cfg[K.C_MACH_LIMIT], cfg[K.C_MACH_CRIT] = comp if comp else (0.0, math.inf)
        table = isinstance(self.airfoil, TableAirfoil)
        self._cfg = cfg
        el = self.elem
        n = el.r.size
        self._icfg = np.array([K.SEQ_CODES[self.sequence], self.N, 1 if table else 0,
                               K.INFLOW_CODES[p["inflow_model"]], n,
                                1 if self.free else 0], dtype=np.int64)
        # Columns padded to a multiple of K.PAD with copies of the tip element of zero weight: the
        # vectorized element pass then has no scalar remainder; the other passes stop at n.
        rows = np.empty((K.NE, -(-n // K.PAD) * K.PAD))  # layout kernel.E_*
        rows[K.E_R, :n], rows[K.E_RHO, :n], rows[K.E_WIDTH, :n] = el.r, el.rho, el.width
        rows[K.E_LIFTING, :n], rows[K.E_TWIST, :n] = el.lifting, el.twist
        rows[K.E_SIN_TWIST, :n], rows[K.E_COS_TWIST, :n] = np.sin(el.twist), np.cos(el.twist)
        rows[K.E_XR, :n] = el.r / self.R
        rows[K.E_QW, :n] = (0.5 * p["air_density"] * p["chord"]) * el.width
        rows[:, n:] = rows[:, n - 1:n]
        rows[K.E_WIDTH, n:] = rows[K.E_LIFTING, n:] = rows[K.E_QW, n:] = 0.0
        self._elem = rows
        if table:
            af = self.airfoil
            self._table = (af.alpha.copy(), af.mach.copy(), np.ascontiguousarray(af.cl),
                           np.ascontiguousarray(af.cd))
            # uniform grids: the kernel finds the cell by division (TableAirfoil._uniform_grids)
            cfg[K.C_TAB_A0], cfg[K.C_TAB_M0] = af.alpha[0], af.mach[0]
            cfg[K.C_TAB_INV_DA] = 1.0 / af.alpha_step if af.alpha_step > 0.0 else 0.0
            cfg[K.C_TAB_INV_DM] = 1.0 / af.mach_step if af.mach_step > 0.0 else 0.0
        else:
            self._table = (np.zeros(2), np.zeros(1), np.zeros((1, 2)), np.zeros((1, 2)))

    @staticmethod
    def input_vector(u: "RotorInputs") -> np.ndarray:
        """RotorInputs as the kernel's flat input row (layout `kernel.U_*`)."""
        m = u.motion
        out = np.empty(K.NU)
        out[K.U_V:K.U_V + 3] = m.velocity
        out[K.U_A:K.U_A + 3] = m.acceleration
        out[K.U_W:K.U_W + 3] = m.omega
        out[K.U_WD:K.U_WD + 3] = m.omega_dot
        out[K.U_G:K.U_G + 3] = m.gravity
        out[K.U_OM], out[K.U_OMD] = u.rotor_speed, u.rotor_accel
        out[K.U_TH0], out[K.U_A1S], out[K.U_B1S] = (u.collective, u.lateral_cyclic,
                                                    u.longitudinal_cyclic)
        out[K.U_RATES:K.U_RATES + 3] = u.control_rates
        out[K.U_ACCS:K.U_ACCS + 3] = u.control_accels
        out[K.U_WIND:K.U_WIND + 3] = u.wind
        out[K.U_QDRIVE] = u.drive_torque
        out[K.U_GE] = u.ground_effect
        return out

    @staticmethod
    def inputs_from_vector(row: np.ndarray) -> "RotorInputs":
        motion = Motion(velocity=row[K.U_V:K.U_V + 3].copy(),
                        acceleration=row[K.U_A:K.U_A + 3].copy(),
                        omega=row[K.U_W:K.U_W + 3].copy(), omega_dot=row[K.U_WD:K.U_WD + 3].copy(),
                        gravity=row[K.U_G:K.U_G + 3].copy())
        return RotorInputs(motion=motion, rotor_speed=float(row[K.U_OM]),
                           rotor_accel=float(row[K.U_OMD]),
                           collective=float(row[K.U_TH0]), lateral_cyclic=float(row[K.U_A1S]),
                           longitudinal_cyclic=float(row[K.U_B1S]),
                           control_rates=row[K.U_RATES:K.U_RATES + 3].copy(),
                           control_accels=row[K.U_ACCS:K.U_ACCS + 3].copy(),
                           wind=row[K.U_WIND:K.U_WIND + 3].copy(),
                           drive_torque=float(row[K.U_QDRIVE]), ground_effect=float(row[K.U_GE]))

    def fast_evaluate(self, y: np.ndarray, u_row: np.ndarray, loads: bool = True):
        """(dy, outputs, pitch) from the compiled kernel; outputs laid out as `kernel.O_*`."""
        dy = np.empty(self.size)
        out = np.zeros(K.NO)
        pitch = np.empty((2, self.N))
        K.evaluate(self._icfg, self._cfg, self._elem, *self._table, np.ascontiguousarray(y, float),
                   np.ascontiguousarray(u_row, float), dy, out, pitch, loads,
                   np.empty((K.NW, self._elem.shape[1])))
        return dy, out, pitch

    def integrate(self, y: np.ndarray, dt: float, n: int, U: np.ndarray) -> np.ndarray:
        """Take n RK4 steps of dt with input rows U.

        U has 2n + 1 rows, at t0, t0 + dt/2, ..., t0 + n dt.
        """
        if self.use_kernel:
            return K.integrate(self._icfg, self._cfg, self._elem, *self._table,
                               np.ascontiguousarray(y, float),
                               float(dt), int(n), np.ascontiguousarray(U, float))
        rows = [self.inputs_from_vector(r) for r in U]
        for k in range(n):
            y = self.step(y, 0.0, dt, lambda tt, k=k: rows[2 * k + int(round(2 * tt / dt))])
        return y

    # -- state --------------------------------------------------------------------------
    @property
    def size(self) -> int:
        """4N + 4, and one more (Ω, last) with the free rotor speed."""
        return 4 * self.N + 4 + (1 if self.free else 0)

    def split(self, y: np.ndarray):
        N = self.N
        return y[:N], y[N:2 * N], y[2 * N:3 * N], y[3 * N:4 * N], y[4 * N], y[4 * N + 1:4 * N + 4]

    def initial_state(self, azimuth: float = 0.0) -> np.ndarray:
        y = np.zeros(self.size)
        y[4 * self.N] = azimuth
        y[4 * self.N + 1] = self.params["inflow_ratio"]
        if self.free:
            y[4 * self.N + 4] = self.params["rotor_speed"]
        return y

    def equilibrium_state(self, u: "RotorInputs", azimuth: float = 0.0, settle_revs: float = 3.0,
                          iterations: int = 30) -> np.ndarray:
        """Return the blades' steady (rotor-fixed) equilibrium for inputs u, all blades alike.

        Newton on (β, ζ, λ0) with β̇ = ζ̇ = 0 so that the blade-averaged β̈, ζ̈ and λ̇0 vanish. In
        hover with the shaft vertical this is the exact periodic solution (coning, mean lag,
        momentum inflow); otherwise it removes the mean part of the start-up transient, which the
        lightly damped lag mode would otherwise ring out over many seconds. The start point is a
        few revolutions of integration from rest (flap and inflow settle within them), so Newton
        polishes the physical root rather than wandering to a stalled one; steps are limited and
        backtracked on the scaled residual. Falls back to `initial_state` if it does not converge.
        """
        if self.free:   # the blades' equilibrium at Ω = u.rotor_speed held (Ω̇ = 0), Ω appended
            twin = Rotor({**self.params, "rotor_speed_mode": "prescribed"})
            twin.hub_offset = self.hub_offset
            twin.use_kernel = self.use_kernel
            return np.append(twin.equilibrium_state(u, azimuth, settle_revs, iterations),
                             u.rotor_speed)
        N = self.N
        y0 = self.initial_state(azimuth)
        Om = abs(u.rotor_speed)
        model = self.params["inflow_model"] if self.params["air_density"] > 0.0 else "prescribed"
        free = [0, 1, 2] if model != "prescribed" else [0, 1]
        scale = np.array([1.0 / max(Om, 1.0) ** 2, 1.0 / max(Om, 1.0) ** 2,
                          1.0 / max(Om, 1.0)])[free]

        def residual(x):
            y = y0.copy()
            y[:N], y[N:2 * N] = x[0], x[1]
            y[4 * N + 1] = x[2]
            dy = self.derivatives(y, u)
            return scale * np.array([dy[2 * N:3 * N].mean(), dy[3 * N:4 * N].mean(),
                                     dy[4 * N + 1]])[free]

        y = y0
        if Om > 0.0 and settle_revs > 0.0:
            dt = self.time_step(Om)
            n = max(1, int(round(settle_revs * 2.0 * math.pi / (Om * dt))))
            y = self.integrate(y0, dt, n, np.tile(self.input_vector(u), (2 * n + 1, 1)))
            if not np.all(np.isfinite(y)):
                return y0
        x = np.array([y[:N].mean(), y[N:2 * N].mean(), y[4 * N + 1]])
        r = residual(x)
        for _ in range(iterations):
            J = np.empty((len(free), len(free)))
            for j, k in enumerate(free):
                xp = x.copy()
                xp[k] += 1e-7
                J[:, j] = (residual(xp) - r) / 1e-7
            try:
                dx = np.linalg.solve(J, -r)
            except np.linalg.LinAlgError:
                return y0
            dx *= min(1.0, 0.05 / max(np.max(np.abs(dx)), 1e-300))   # at most 0.05 rad per step
            step = 1.0
            while step > 1e-3:
                xt = x.copy()
                xt[free] += step * dx
                rt = residual(xt)
                if np.linalg.norm(rt) < np.linalg.norm(r):
                    break
                step *= 0.5
            x, r = xt, rt
            if np.max(np.abs(step * dx)) < 1e-13:
                break
        if not (np.all(np.isfinite(x)) and np.max(np.abs(r)) < 1e-9):
            return y0
        y = y0.copy()
        y[:N], y[N:2 * N] = x[0], x[1]
        y[4 * N + 1] = x[2]
        return y

    # -- pitch (eq. 55, C16-C17) ----------------------------------------------------------
    def pitch(self, psi_k, beta, zeta, beta_d, zeta_d, u: RotorInputs):
        K1, K2 = self.params["pitch_flap_coupling"], self.params["pitch_lag_coupling"]
        Om, Omd = u.rotor_speed, u.rotor_accel
        A, B = u.lateral_cyclic, u.longitudinal_cyclic
        dt0, dA, dB = u.control_rates
        ddt0, ddA, ddB = u.control_accels
        c, s = np.cos(psi_k), np.sin(psi_k)
        theta = u.collective - A * c - B * s - K1 * beta - K2 * zeta
        theta_d = dt0 - (dA + B * Om) * c - (dB - A * Om) * s - K1 * beta_d - K2 * zeta_d
        theta_dd_c = (ddt0 - (ddA + 2 * dB * Om + B * Omd - A * Om**2) * c
                      - (ddB - 2 * dA * Om - A * Omd - B * Om**2) * s)
        return theta, theta_d, theta_dd_c

    # -- right-hand side ------------------------------------------------------------------
    def evaluate(self, y: np.ndarray, u: RotorInputs) -> Evaluation:
        p = self.params
        beta, zeta, beta_d, zeta_d, psi, lam = self.split(y)
        psi_k = psi + self.blade_offsets
        theta, theta_d, theta_dd_c = self.pitch(psi_k, beta, zeta, beta_d, zeta_d, u)
        fpl = self.sequence == "FPL"
        vpo = p["lag_hinge_pitch_offset"]
        motion = replace(u.motion, hub_offset=self.hub_offset)
        sysm = assemble(self.sequence, self.props, self.restraints, motion, psi_k,
                        u.rotor_speed, u.rotor_accel,
                        beta, zeta, beta_d, zeta_d,
                        theta - vpo if fpl else None, theta_d if fpl else None,
                        theta_dd_c if fpl else None,
                        p["pitch_flap_coupling"], p["pitch_lag_coupling"])
        ob = sysm.outboard
        Om = u.rotor_speed
        OmR = max(abs(Om) * self.R, 1e-6)
        # Free stream at the hub centre, relative to the air (hub-body axes).
        v_hub = motion.velocity + cross(motion.omega, self.hub_offset) - u.wind
        mu = math.hypot(v_hub[0], v_hub[1]) / OmR
        lam_free = -v_hub[2] / OmR

        el = self.elem
        rho_e = el.rho
        pos = ob.origin[:, None, :] + rho_e[None, :, None] * ob.span[:, None, :]
        rho_air = p["air_density"]
        if rho_air > 0.0 and Om != 0.0:
            vel = ob.point_velocity(np.broadcast_to(rho_e, (self.N, rho_e.size))) \
                + motion.velocity + cross(motion.omega, self.hub_offset + pos)
            xr = el.r / self.R
            lam_i = lam[0] + xr[None, :] * (lam[1] * np.sin(psi_k)[:, None]
                                            + lam[2] * np.cos(psi_k)[:, None])
            air = u.wind[None, None, :] + (OmR * lam_i)[..., None] * np.array([0.0, 0.0, 1.0])
            rel = vel - air                                   # blade relative to the air
            tx, nz = ob.axes[0][:, None, :], ob.axes[2][:, None, :]
            uT, uP = dot(rel, tx), dot(rel, nz)               # eqs. 54, C11
            U2 = uT * uT + uP * uP
            U = np.sqrt(U2)
            phi = np.arctan2(uP, uT)                          # eq. 49d, all four quadrants
            pitch_out = (np.full(self.N, vpo) if fpl else theta)[:, None]
            alpha = phi + pitch_out + el.twist[None, :]       # eqs. 55, C18
            mach = U / p["speed_of_sound"]
            cl, cd = self.airfoil.coefficients(alpha, mach)
            qdyn = 0.5 * rho_air * p["chord"] * el.width[None, :] * U        # ½ρU²c dr / U
            dL = qdyn * cl * el.lifting[None, :]
            dD = qdyn * cd
            # F = −dD1 t − dL1 n with dD1 = dD cos φ − dL sin φ, dL1 = dL cos φ + dD sin φ (48, 50,
            # C7), written with U cos φ = u_T, U sin φ = u_P so that U = 0 is harmless.
            D1 = dD * uT - dL * uP
            L1 = dL * uT + dD * uP
            force = -D1[..., None] * tx - L1[..., None] * nz
        else:
            force = np.zeros_like(pos)
            alpha = np.zeros(pos.shape[:2])
            mach = np.zeros(pos.shape[:2])
        # eqs. 39b-c → 52-53, C9-C10, C14-C15
        q_aero = generalized_force(ob, force, rho_e, sysm.coupled_out)
        acc = solve2(sysm.mass_matrix, sysm.rhs + q_aero)

        # Inflow forcing from the aerodynamic thrust (−z) and its first harmonics.
        norm = rho_air * self.area * OmR**2 if rho_air > 0.0 else 1.0
        dT = -force[..., 2]
        xr = el.r / self.R
        CT = dT.sum() / norm
        Cs = (dT * xr[None, :] * np.sin(psi_k)[:, None]).sum() / norm
        Cc = (dT * xr[None, :] * np.cos(psi_k)[:, None]).sum() / norm
        coeffs = np.array([CT, Cs, Cc])
        model = p["inflow_model"] if rho_air > 0.0 else "prescribed"
        # Momentum through the effective disc πB²R² (tip loss, REFERENCE-DATA §1.5):
        # hover λ0 = √(C_T/2)/B.
        forcing = coeffs * np.array([1.0 / p["tip_loss_factor"] ** 2, 1.0, 1.0])
        lam_dot = inflow_mod.inflow_rates(model, lam, forcing, mu, lam_free, abs(Om),
                                          math.sqrt(p["tip_loss_factor"] ** 2), u.ground_effect)
        return Evaluation(sysm, acc, theta, theta_d, psi_k, force, pos, alpha, mach, q_aero,
                          coeffs, lam_dot, mu, lam_free)

    def derivatives(self, y: np.ndarray, u: RotorInputs) -> np.ndarray:
        """dy/dt: the pure right-hand side (no state is kept between calls)."""
        u = self.resolve(y, u)
        return self._pack(y, self.evaluate(y, u), u)

    def resolve(self, y: np.ndarray, u: RotorInputs) -> RotorInputs:
        """Return u with the free rotor speed's Ω (the state) and Ω̇; u itself if Ω is prescribed.

        Shaft balance I_d Ω̇ = Q_drive − Q_blades, Q_blades = +M_z of the Newton-Euler hub loads
        (`hub_loads`), solved together with the blade equations: given the state, the blade
        accelerations and so Q_blades are affine in Ω̇ (the aerodynamics do not depend on it), so
        Q_blades = Q0 + Q1 Ω̇ from the blade system at Ω̇ = 0 and 1, which is the augmented
        [blades + Ω] mass matrix solved by elimination (docs/equations.md, "Rotor speed").
        """
        if not self.free:
            return u
        u0 = replace(u, rotor_speed=float(y[4 * self.N + 4]), rotor_accel=0.0)
        u1 = replace(u0, rotor_accel=1.0)
        q0 = self._shaft_load(y, u0, self.evaluate(y, u0))
        q1 = self._shaft_load(y, u1, self.evaluate(y, u1)) - q0
        return replace(u0, rotor_accel=(u.drive_torque - q0) / (self.drivetrain_inertia + q1))

    def _shaft_load(self, y: np.ndarray, u: RotorInputs, ev: Evaluation) -> float:
        """Return Q_blades of the shaft balance, the torque the blades take from the shaft.

        The hub moment M_z and, for F-P-L with cyclic, the pitch links' work on the swashplate,
        Σ_k (∂θ_k/∂ψ)(E_θ − Q_θ) with ∂θ_k/∂ψ = A1s sin ψ_k − B1s cos ψ_k (C16): the rotating
        ring turns with the shaft, so the link's load E_θ − Q_θ = ∫ ∂r/∂θ · (a − g) dm − Q_θ,A
        does work on δψ (docs/equations.md, "Rotor speed"). L-F-P and F-L-P have no pitch joint
        in the chain: their pitch moves no mass and carries no air load.
        """
        torque = self._hub_loads(y, u, ev).torque
        s = ev.system
        if "theta" not in s.outboard.jac:
            return torque
        X0, X1 = s.bias_out[0].copy(), s.bias_out[1].copy()   # a − g = bias + Σ Ĵ q̈
        for k, name in enumerate(("beta", "zeta")):
            J0, J1 = s.coupled_out[name]
            X0 += J0 * ev.accel[:, k, None]
            X1 += J1 * ev.accel[:, k, None]
        Jt0, Jt1 = s.outboard.jac["theta"]
        mass = self.props.outer
        link = (mass.m * dot(Jt0, X0) + mass.M * (dot(Jt0, X1) + dot(Jt1, X0))
                + mass.I * dot(Jt1, X1)
                - np.einsum("bnk,bk->b", ev.element_force, Jt0)
                - np.einsum("bnk,bk,n->b", ev.element_force, Jt1, self.elem.rho))
        psi_k = ev.azimuths
        dtheta_dpsi = u.lateral_cyclic * np.sin(psi_k) - u.longitudinal_cyclic * np.cos(psi_k)
        return torque + float(np.sum(dtheta_dpsi * link))

    def _pack(self, y, ev: Evaluation, u: RotorInputs) -> np.ndarray:
        N = self.N
        dy = np.empty_like(y)
        dy[:2 * N] = y[2 * N:4 * N]
        dy[2 * N:3 * N] = ev.accel[:, 0]
        dy[3 * N:4 * N] = ev.accel[:, 1]
        dy[4 * N] = u.rotor_speed
        dy[4 * N + 1:4 * N + 4] = ev.lam_dot
        if self.free:
            dy[4 * N + 4] = u.rotor_accel
        return dy

    # -- integrator -----------------------------------------------------------------------
    def time_step(self, rotor_speed: float) -> float:
        """Return dt for one azimuth step (a 5 ms cap keeps a stopped rotor integrable)."""
        step = self.params["azimuth_step"]
        return step / abs(rotor_speed) if abs(rotor_speed) > step / 0.005 else 0.005

    def step(self, y: np.ndarray, t: float, dt: float,
             inputs: Callable[[float], RotorInputs]) -> np.ndarray:
        """One classical RK4 step from t to t + dt, inputs sampled at t, t + dt/2, t + dt."""
        u0, um, u1 = inputs(t), inputs(t + 0.5 * dt), inputs(t + dt)
        k1 = self.derivatives(y, u0)
        k2 = self.derivatives(y + 0.5 * dt * k1, um)
        k3 = self.derivatives(y + 0.5 * dt * k2, um)
        k4 = self.derivatives(y + dt * k3, u1)
        y_new = y + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        y_new[4 * self.N] %= 2.0 * math.pi
        return y_new

    # -- hub loads ------------------------------------------------------------------------
    def hub_loads(self, y: np.ndarray, u: RotorInputs, ev: Evaluation | None = None) -> HubLoads:
        """Newton-Euler per blade: F = Σ(dF_aero + dm g − dm a), M = Σ r×(…) about the hub centre.

        With the free rotor speed, u is resolved first (`resolve`); a given ev must come from it.
        """
        u = self.resolve(y, u)
        ev = self.evaluate(y, u) if ev is None else ev
        return self._hub_loads(y, u, ev)

    def _hub_loads(self, y: np.ndarray, u: RotorInputs, ev: Evaluation) -> HubLoads:
        s = ev.system
        qdd = {"beta": ev.accel[:, 0], "zeta": ev.accel[:, 1]}
        force = ev.element_force.sum(axis=(0, 1))
        moment = cross(ev.element_pos, ev.element_force).sum(axis=(0, 1))
        aero_f, aero_m = force.copy(), moment.copy()
        for body, (B0, B1), jac, mass in ((s.outboard, s.bias_out, s.coupled_out,
                                           self.props.outer),
                                          (s.inboard, s.bias_in, s.inboard.jac, self.props.inner)):
            X0, X1 = B0.copy(), B1.copy()  # a − g = bias + Σ Ĵ q̈
            for name, (J0, J1) in jac.items():
                if name in qdd:
                    X0 += J0 * qdd[name][:, None]
                    X1 += J1 * qdd[name][:, None]
            o, uu = body.origin, body.span
            force = force - (mass.m * X0 + mass.M * X1).sum(0)
            moment = moment - (mass.m * cross(o, X0) + mass.M * (cross(o, X1) + cross(uu, X0))
                               + mass.I * cross(uu, X1)).sum(0)
        torque = float(moment[2])
        return HubLoads(force, moment, aero_f, aero_m, float(-force[2]), torque,
                        torque * u.rotor_speed)
