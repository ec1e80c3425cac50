"""Rotor modes: trim, linearization, multiblade coordinates, Floquet analysis, the fan plot.

    rotor-dynamics-modes [--params FILE] [--set NAME=VALUE ...] [--airspeed V ...]
        [--rotor-speeds FROM:TO:COUNT] -o OUT.json [--plot FILE.png]
        [--weight N] [--drag-area M2] [--controls TH0,A1S,B1S] [--state-space FILE.npz]

At each condition (airspeed V in m/s, rotor speed Ω in rad/s) the rotor is trimmed with
`core.trim` (`hover_trim` in hover, `trim` in forward flight; or the controls are held), its
periodic solution is found by shooting, it is linearized about that solution, and its modes are
found: in hover by a constant-coefficient eigenanalysis in multiblade coordinates, in forward
flight by Floquet analysis. The method, its choices and its validation are in docs/modes.md.

States of the linear model: flap β_k, lag ζ_k (angle and rate of every blade) and the inflow
states of the inflow model (none for `prescribed`, λ0 for `uniform`, λ0, λs, λc for
`pitt_peters`). The azimuth is the time variable, not a state.

Multiblade (Coleman) coordinates, with ψ_k = ψ + 2π(k−1)/N:

    q_k = q_0 + Σ_n (q_nc cos nψ_k + q_ns sin nψ_k) [+ q_d (−1)^(k−1) for even N]

n = 1 .. (N−1)//2; for N = 2 only the collective and the differential, for N = 1 only q_0.
"""

from __future__ import annotations

import argparse
import cmath
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .core import kernel as K
from .core.rotor import Rotor
from .core.schema import validate
from .frames import HubFrame

PROG = 'rotor-dynamics-modes'
CONTROL_NAMES = ('collective', 'lateral_cyclic', 'longitudinal_cyclic')
OUTPUT_NAMES = (
    'hub_force_x',
    'hub_force_y',
    'hub_force_z',
    'hub_moment_x',
    'hub_moment_y',
    'hub_moment_z',
)
DEFAULT_BLADE_LOADING = 0.07  # C_T/σ of the default weight (a typical design blade loading)


class ModesError(Exception):
    """Bad input for the modes analysis (reported in one line by the CLI)."""


# -- multiblade coordinates --------------------------------------------------------------------
def coordinate_names(num_blades: int) -> list[str]:
    """Names of the multiblade coordinates: collective, cos1, sin1, ..., differential."""
    names = ['collective']
    for n in range(1, (num_blades - 1) // 2 + 1):
        names += [f'cos{n}', f'sin{n}']
    if num_blades % 2 == 0 and num_blades >= 2:
        names.append('differential')
    return names


def coordinate_group(name: str) -> str:
    """Return the group: collective, cyclic (the n = 1 pair) or differential (reactionless)."""
    if name == 'collective':
        return 'collective'
    if name in ('cos1', 'sin1'):
        return 'cyclic'
    return 'differential'


def coleman_matrices(num_blades: int, psi: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """L(ψ), dL/dψ, d²L/dψ²: q_blades = L(ψ) q_multiblade (columns as `coordinate_names`)."""
    N = num_blades
    psik = psi + 2.0 * math.pi * np.arange(N) / N
    cols, d1, d2 = [np.ones(N)], [np.zeros(N)], [np.zeros(N)]
    for n in range(1, (N - 1) // 2 + 1):
        c, s = np.cos(n * psik), np.sin(n * psik)
        cols += [c, s]
        d1 += [-n * s, n * c]
        d2 += [-n * n * c, -n * n * s]
    if N % 2 == 0 and N >= 2:
        alt = (-1.0) ** np.arange(N)
        cols.append(alt)
        d1.append(np.zeros(N))
        d2.append(np.zeros(N))
    return np.stack(cols, 1), np.stack(d1, 1), np.stack(d2, 1)


def coleman_transform(num_blades: int, num_inflow: int, psi: float, omega: float):
    """(T, Ṫ): x_rotating = T(ψ) x_multiblade for x = [β, ζ, β̇, ζ̇, λ]; Ṫ = Ω dT/dψ.

    Angles q = L q_mb and rates q̇ = L q̇_mb + Ω L' q_mb, so the multiblade system is
    ẋ_mb = T⁻¹ (A T − Ṫ) x_mb + T⁻¹ B u (inflow states are fixed-frame already).
    """
    N = num_blades
    L, L1, L2 = coleman_matrices(N, psi)
    n = 4 * N + num_inflow
    T = np.zeros((n, n))
    Td = np.zeros((n, n))
    for dof in range(2):
        a, r = slice(dof * N, dof * N + N), slice(2 * N + dof * N, 3 * N + dof * N)
        T[a, a] = L
        T[r, r] = L
        T[r, a] = omega * L1
        Td[a, a] = omega * L1
        Td[r, r] = omega * L1
        Td[r, a] = omega**2 * L2
    T[4 * N :, 4 * N :] = np.eye(num_inflow)
    return T, Td


def state_names(num_blades: int, inflow_names: Sequence[str]) -> list[str]:
    """Names of the multiblade state vector (`coleman_transform` order)."""
    c = coordinate_names(num_blades)
    return (
        [f'flap_{x}' for x in c]
        + [f'lag_{x}' for x in c]
        + [f'flap_{x}_rate' for x in c]
        + [f'lag_{x}_rate' for x in c]
        + list(inflow_names)
    )


# -- the linearized right-hand side ------------------------------------------------------------
class Linearization:
    """The compiled right-hand side at a steady input row, and its derivatives.

    Derivatives are central differences with Richardson extrapolation, D = (4 D(h/2) − D(h))/3
    (error O(h⁴)); `error` keeps the largest |D(h/2) − D| relative to the largest entry of its
    Jacobian seen so far, the step study's estimate of the accuracy reached.
    """

    INFLOW_NAMES = ('inflow_lambda0', 'inflow_lambda_s', 'inflow_lambda_c')

    def __init__(
        self, rotor: Rotor, u_row: np.ndarray, frame: HubFrame, angle_step: float = 5e-4
    ) -> None:
        self.rotor = rotor
        self.u = np.ascontiguousarray(u_row, float)
        self.frame = frame
        N = self.N = rotor.N
        self.omega = float(u_row[K.U_OM])
        p = rotor.params
        model = p['inflow_model'] if p['air_density'] > 0.0 else 'prescribed'
        self.inflow_index = {'prescribed': [], 'uniform': [0], 'pitt_peters': [0, 1, 2]}[model]
        self.inflow_names = [self.INFLOW_NAMES[i] for i in self.inflow_index]
        self.sel = np.array(list(range(4 * N)) + [4 * N + 1 + i for i in self.inflow_index])
        self.n = self.sel.size
        w = max(abs(self.omega), 1.0)
        self.steps = np.array(
            [angle_step] * (2 * N)
            + [angle_step * w] * (2 * N)
            + [0.1 * angle_step] * len(self.inflow_index)
        )
        self.error = 0.0
        self.calls = 0
        self._fast = rotor.use_kernel
        self._dy = np.empty(rotor.size)
        self._out = np.zeros(K.NO)
        self._pitch = np.empty((2, N))
        self._work = np.empty((K.NW, rotor._elem.shape[1]))

    # full-state evaluations
    def rhs(self, y: np.ndarray, u: np.ndarray | None = None) -> np.ndarray:
        """dy/dt of the full state (length 4N + 4)."""
        u = self.u if u is None else u
        self.calls += 1
        if self._fast:
            r = self.rotor
            K.evaluate(
                r._icfg,
                r._cfg,
                r._elem,
                *r._table,
                np.ascontiguousarray(y, float),
                u,
                self._dy,
                self._out,
                self._pitch,
                False,
                self._work,
            )
            return self._dy.copy()
        return self.rotor.derivatives(np.asarray(y, float), Rotor.inputs_from_vector(u))

    def loads(self, y: np.ndarray, u: np.ndarray | None = None) -> np.ndarray:
        """Hub force and moment of the blades, published hub frame (x fwd, y left, z up)."""
        u = self.u if u is None else u
        if self._fast:
            _, out, _ = self.rotor.fast_evaluate(y, u)
            force, moment = out[K.O_F : K.O_F + 3], out[K.O_M : K.O_M + 3]
        else:
            hl = self.rotor.hub_loads(np.asarray(y, float), Rotor.inputs_from_vector(u))
            force, moment = hl.force, hl.moment
        return np.concatenate([self.frame.force_out(force), self.frame.moment_out(moment)])

    def _derivative(self, fun, h: float):
        d1 = (fun(h) - fun(-h)) / (2.0 * h)
        d2 = (fun(0.5 * h) - fun(-0.5 * h)) / h
        return (4.0 * d2 - d1) / 3.0, d2

    def _track(self, D: np.ndarray, D_half: np.ndarray) -> None:
        scale = float(np.max(np.abs(D)))
        if scale > 0.0:
            self.error = max(self.error, float(np.max(np.abs(D_half - D))) / scale)

    def jacobian(self, y: np.ndarray) -> np.ndarray:
        """Return A = ∂ẋ/∂x over the selected states x = y[sel], at the full state y."""
        sel = self.sel
        A = np.empty((self.n, self.n))
        A_half = np.empty_like(A)
        y = np.asarray(y, float)
        for j, (i, h) in enumerate(zip(sel, self.steps)):

            def f(d, i=i):
                yp = y.copy()
                yp[i] += d
                return self.rhs(yp)[sel]

            A[:, j], A_half[:, j] = self._derivative(f, h)
        self._track(A, A_half)
        return A

    def control_jacobian(self, y: np.ndarray, h: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
        """(B, D): ∂ẋ/∂u and ∂(hub loads)/∂u for u = (θ0, A1s, B1s) in their aircraft meaning."""
        cols = (K.U_TH0, K.U_A1S, K.U_B1S)
        sign = (1.0, -1.0 if self.frame.clockwise else 1.0, 1.0)  # frames.lateral_cyclic
        B = np.empty((self.n, 3))
        D = np.empty((6, 3))
        for j, (c, s) in enumerate(zip(cols, sign)):

            def f(d, c=c, s=s):
                u = self.u.copy()
                u[c] += s * d
                return np.concatenate([self.rhs(y, u)[self.sel], self.loads(y, u)])

            col, half = self._derivative(f, h)
            B[:, j], D[:, j] = col[: self.n], col[self.n :]
        return B, D

    def output_jacobian(self, y: np.ndarray) -> np.ndarray:
        """C = ∂(hub loads)/∂x."""
        C = np.empty((6, self.n))
        for j, (i, h) in enumerate(zip(self.sel, self.steps)):

            def f(d, i=i):
                yp = np.asarray(y, float).copy()
                yp[i] += d
                return self.loads(yp)

            C[:, j], _ = self._derivative(f, h)
        return C

    def rk4_tangent(self, y: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """One classical RK4 step of the full state and its exact derivative (the tangent map).

        The stages are those of `kernel.integrate`; differentiating them stage by stage gives
        the derivative of the discrete map itself, so shooting converges quadratically and the
        monodromy is that of the simulation the node and evaluator run.
        """
        eye = np.eye(self.n)
        k1 = self.rhs(y)
        J1 = self.jacobian(y)
        y2 = y + 0.5 * dt * k1
        k2 = self.rhs(y2)
        J2 = self.jacobian(y2) @ (eye + 0.5 * dt * J1)
        y3 = y + 0.5 * dt * k2
        k3 = self.rhs(y3)
        J3 = self.jacobian(y3) @ (eye + 0.5 * dt * J2)
        y4 = y + dt * k3
        k4 = self.rhs(y4)
        J4 = self.jacobian(y4) @ (eye + dt * J3)
        y_new = y + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return y_new, eye + (dt / 6.0) * (J1 + 2.0 * J2 + 2.0 * J3 + J4)


# -- operating point and periodic solution ------------------------------------------------------
@dataclass
class OperatingPoint:
    """A trimmed (or held-control) steady flight of the rotor."""

    params: dict
    airspeed: float
    rotor_speed: float
    controls: tuple[float, float, float]
    pitch: float
    roll: float
    u_row: np.ndarray
    state: np.ndarray  # full state near the periodic solution
    frame: HubFrame
    trim: Any = None  # the core.trim.TrimResult, when trimmed


def default_weight(
    params: Mapping[str, Any], blade_loading: float = DEFAULT_BLADE_LOADING
) -> float:
    """Weight (N) that gives C_T/σ = blade_loading at the nominal rotor speed."""
    p = validate(params)
    R, Om = p['radius'], p['rotor_speed']
    sigma = p['num_blades'] * p['chord'] / (math.pi * R)
    return blade_loading * sigma * p['air_density'] * math.pi * R**2 * (Om * R) ** 2


def operating_point(
    params: Mapping[str, Any],
    airspeed: float = 0.0,
    *,
    weight: float | None = None,
    drag_area: float = 0.0,
    controls: Sequence[float] | None = None,
    guess: OperatingPoint | None = None,
) -> OperatingPoint:
    """Trim the rotor for level flight at `airspeed` (m/s) and `weight` (N), or hold `controls`.

    Hover (airspeed 0) uses `core.trim.hover_trim` (the axisymmetric equilibrium), forward flight
    `core.trim.trim` (free attitude, hub moments zero, parasite drag ½ρ f V²). With `controls`
    (θ0, A1s, B1s) nothing is trimmed and the attitude is the hover attitude (shaft vertical).
    """
    from .core import trim as T

    p = validate(params)
    frame = HubFrame(
        p['shaft_tilt_forward'], p['shaft_tilt_lateral'], p['rotation_direction'] == 'cw'
    )
    model = T._Model(p)
    Om = float(p['rotor_speed'])
    tr = None
    if controls is None and p['air_density'] <= 0.0:
        controls = (0.0, 0.0, 0.0)  # vacuum: there is no thrust to trim, hold zero controls
    if controls is not None:
        pitch, roll = T.hover_attitude(p)
        fc = T.FlightCondition(speed=float(airspeed), attitude=(pitch, roll))
        fs = T.flight_state(fc, pitch, roll, p['gravity'])
        u = model.inputs(tuple(float(c) for c in controls), fs)
        y = model.rotor.initial_state(0.0)
        if p['air_density'] > 0.0 and airspeed == 0.0:
            y = model.rotor.equilibrium_state(u)
        ctrl = tuple(float(c) for c in controls)
    else:
        W = float(weight) if weight is not None else default_weight(p)
        prev = guess.trim if guess is not None else None
        if airspeed == 0.0:
            tr = T.hover_trim(
                p, W, guess=prev if prev is not None and prev.advance_ratio == 0.0 else None
            )
        else:
            fc = T.FlightCondition(speed=float(airspeed), weight=W, drag_area=float(drag_area))
            tr = T.trim(p, fc, guess=prev)
            if not tr.converged:
                raise ModesError(
                    f'trim did not converge at {airspeed:g} m/s, Ω {Om:g} rad/s '
                    f'(residual {np.max(np.abs(tr.residual)):.1e})'
                )
        pitch, roll, u, y = tr.pitch, tr.roll, tr.inputs, tr.state.copy()
        ctrl = tr.controls
    y = np.asarray(y, float).copy()
    y[4 * model.rotor.N] = 0.0
    return OperatingPoint(
        dict(p),
        float(airspeed),
        Om,
        ctrl,
        float(pitch),
        float(roll),
        Rotor.input_vector(u),
        y,
        frame,
        tr,
    )


@dataclass
class PeriodicSolution:
    """The periodic orbit from ψ = 0 and the tangent maps of its first 1/N revolution."""

    x0: np.ndarray  # selected states at ψ = 0
    y0: np.ndarray  # full state at ψ = 0
    G: np.ndarray  # P⁻¹ Φ(T/N): the 1/N-revolution map with blades relabelled
    phi: np.ndarray  # Φ(t_j), j = 0 .. steps/N (tangent maps from ψ = 0)
    orbit: np.ndarray  # full states y(t_j)
    dt: float
    steps_per_rev: int
    residual: float
    iterations: int


def blade_shift(num_blades: int, num_inflow: int) -> np.ndarray:
    """P with (P x)_k = x_(k+1) for every blade quantity (inflow untouched)."""
    N = num_blades
    n = 4 * N + num_inflow
    P = np.zeros((n, n))
    for blk in range(4):
        for k in range(N):
            P[blk * N + k, blk * N + (k + 1) % N] = 1.0
    P[4 * N :, 4 * N :] = np.eye(num_inflow)
    return P


def periodic_solution(
    lin: Linearization,
    y_guess: np.ndarray,
    steps_per_rev: int,
    tol: float = 1e-10,
    max_iterations: int = 12,
) -> PeriodicSolution:
    """Newton shooting on the 1/N-revolution map with blade relabelling.

    Identical blades make the system invariant under 'advance T/N and relabel blade k−1 as
    k': the periodic orbit satisfies P⁻¹ x(T/N) = x(0), and the monodromy is M = G^N with
    G = P⁻¹ Φ(T/N) (docs/modes.md). Newton: (G − I) Δx = −(P⁻¹ x(T/N) − x(0)).
    """
    N, sel = lin.N, lin.sel
    n_seg = steps_per_rev // N
    dt = 2.0 * math.pi / (abs(lin.omega) * steps_per_rev)
    Pinv = blade_shift(N, len(lin.inflow_index)).T
    scale = np.concatenate(
        [
            np.ones(2 * N),
            np.full(2 * N, 1.0 / max(abs(lin.omega), 1.0)),
            np.ones(len(lin.inflow_index)),
        ]
    )
    y0 = np.asarray(y_guess, float).copy()
    y0[4 * N] = 0.0
    it = 0
    while True:
        ys = [y0.copy()]
        phis = [np.eye(lin.n)]
        y = y0.copy()
        for _ in range(n_seg):
            y, S = lin.rk4_tangent(y, dt)
            ys.append(y.copy())
            phis.append(S @ phis[-1])
        G = Pinv @ phis[-1]
        F = Pinv @ y[sel] - y0[sel]
        res = float(np.max(np.abs(F * scale)))
        if res <= tol or it >= max_iterations or not np.all(np.isfinite(F)):
            break
        it += 1
        try:
            dx = np.linalg.solve(G - np.eye(lin.n), -F)
        except np.linalg.LinAlgError:
            dx = np.linalg.lstsq(G - np.eye(lin.n), -F, rcond=None)[0]
        y0[sel] += dx
    return PeriodicSolution(
        y0[sel].copy(), y0, G, np.array(phis), np.array(ys), dt, steps_per_rev, res, it
    )


# -- modes -----------------------------------------------------------------------------------
@dataclass
class Mode:
    """One mode (one eigenvalue of a complex pair, or one real eigenvalue)."""

    dof: str  # flap | lag | inflow
    form: str  # collective | progressive | regressive | differential
    frequency_rotating_hz: float
    frequency_fixed_hz: float
    damping_ratio: float
    eigenvalue: complex  # fixed-frame exponent (rad/s), Im >= 0
    exponent_rotating: complex  # rotating-frame exponent (rad/s), Im >= 0
    participation: dict = field(default_factory=dict)
    coordinate: str = ''  # dominant multiblade coordinate
    partner: complex | None = None  # the faster root of an overdamped pair (see `_select`)

    def as_json(self) -> dict:
        """Return the DESIGN §11 record."""
        return {
            'dof': self.dof,
            'form': self.form,
            'frequency_rotating_hz': self.frequency_rotating_hz,
            'frequency_fixed_hz': self.frequency_fixed_hz,
            'damping_ratio': self.damping_ratio,
            'eigenvalue': [float(self.eigenvalue.real), float(self.eigenvalue.imag)],
        }


@dataclass
class ModalAnalysis:
    """Modes of one operating point and the linear model behind them."""

    point: OperatingPoint
    method: str  # 'eigen' (constant coefficients) or 'floquet'
    modes: list[Mode]
    periodic: PeriodicSolution
    A_mb: np.ndarray  # multiblade A at ψ = 0 (hover: the constant matrix)
    multipliers: np.ndarray  # Floquet multipliers (eigenvalues of M = G^N); hover: e^{sT}
    periodicity: float  # max |A_mb(ψ) − A_mb(0)| / max |A_mb(0)| over the samples
    linearization_error: float
    names: list[str]
    elapsed: float = 0.0

    def as_json(self) -> dict:
        """Return the DESIGN §11 condition record."""
        return {
            'airspeed': self.point.airspeed,
            'rotor_speed': self.point.rotor_speed,
            'controls': dict(zip(CONTROL_NAMES, map(float, self.point.controls))),
            'modes': [m.as_json() for m in self.modes],
        }


def _dominant_harmonic(signal: np.ndarray) -> int:
    """Harmonic k (per revolution, signed) with the largest power, summed over the columns."""
    c = np.fft.fft(signal, axis=0)
    power = np.sum(np.abs(c) ** 2, axis=1)
    k = int(np.argmax(power))
    n = signal.shape[0]
    return k - n if k > n // 2 else k


def _identify(
    eta0: complex,
    p_rot: np.ndarray,
    p_mb: np.ndarray,
    part: np.ndarray,
    N: int,
    n_inflow: int,
    omega: float,
    names: list[str],
    real_negative: bool,
) -> Mode | None:
    """Identify a mode: dominant dof and form, frequency branch in both frames (docs/modes.md).

    With the kind of eigenvalue: 'pair' (the kept member of a complex pair), 'conjugate' (its
    partner, returned conjugated) or 'real' (a real fixed-frame exponent, or a real negative
    multiplier).
    """
    coords = coordinate_names(N)
    groups = {
        'flap': list(range(0, N)) + list(range(2 * N, 3 * N)),
        'lag': list(range(N, 2 * N)) + list(range(3 * N, 4 * N)),
        'inflow': list(range(4 * N, 4 * N + n_inflow)),
    }
    share = {d: float(part[idx].sum()) for d, idx in groups.items()}
    dof = max(share, key=share.get)
    if dof == 'inflow':
        infl = names[4 * N :]
        best = infl[int(np.argmax(part[4 * N :]))]
        group = 'collective' if best.endswith('lambda0') else 'cyclic'
        coord = best
        fixed_cols = list(range(4 * N, 4 * N + n_inflow))
        rot_cols = list(range(0, 2 * N))
    else:
        off = 0 if dof == 'flap' else N
        weights = {}
        for j, c in enumerate(coords):
            g = coordinate_group(c)
            weights[g] = weights.get(g, 0.0) + part[off + j] + part[2 * N + off + j]
        group = max(weights, key=weights.get)
        cj = [j for j, c in enumerate(coords) if coordinate_group(c) == group]
        coord = coords[max(cj, key=lambda j: part[off + j] + part[2 * N + off + j])]
        fixed_cols = [off + j for j in cj]
        rot_cols = list(range(off, off + N))
    k_rot = _dominant_harmonic(p_rot[:, rot_cols])
    k_fix = _dominant_harmonic(p_mb[:, fixed_cols])
    eta_r = eta0 + 1j * k_rot * omega
    eta_f = eta0 + 1j * k_fix * omega
    tol = 1e-6 * max(abs(omega), 1.0)
    kind = 'pair'
    if real_negative:  # Λ < 0: a real multiplier (lock-in at Ω/2 in the fixed frame)
        kind = 'real'
        eta_f = complex(eta_f.real, abs(eta_f.imag))
        eta_r = complex(eta_r.real, abs(eta_r.imag))
    elif abs(eta_f.imag) <= tol:  # a real fixed-frame eigenvalue
        kind = 'real'
        eta_f = complex(eta_f.real, 0.0)
        eta_r = complex(eta_r.real, abs(eta_r.imag))
    elif eta_f.imag < 0.0:
        kind = 'conjugate'  # the conjugate partner of a pair
        eta_f, eta_r = eta_f.conjugate(), eta_r.conjugate()
    if group == 'cyclic':
        er, ef = (eta_r, eta_f) if eta_r.imag >= 0.0 else (eta_r.conjugate(), eta_f.conjugate())
        shift = round((ef.imag - er.imag) / omega) if omega else 0
        if shift in (1, -1):
            form = 'progressive' if shift == 1 else 'regressive'
        else:
            fr, ff = abs(er.imag) / omega, abs(ef.imag) / omega
            form = (
                'progressive' if abs(ff - (fr + 1.0)) < abs(ff - abs(fr - 1.0)) else 'regressive'
            )
    else:
        form = group
    ref = eta_f if dof == 'inflow' else eta_r
    mag = abs(ref)
    zeta = -ref.real / mag if mag > 0.0 else 1.0
    eta_r = complex(eta_r.real, abs(eta_r.imag))
    mode = Mode(
        dof,
        form,
        abs(eta_r.imag) / (2.0 * math.pi),
        abs(eta_f.imag) / (2.0 * math.pi),
        float(zeta),
        eta_f,
        eta_r,
        {k: v for k, v in share.items()},
        coord,
    )
    return mode, kind


def _select(candidates: list) -> list[Mode]:
    """One mode per blade eigenvalue pair, one per inflow state (DESIGN §11).

    Blade modes: a complex pair is one mode (the member with Im η_fix > 0); two real roots of one
    blade mode (a mode overdamped in the fixed frame, e.g. the regressive flap in forward flight,
    or a lock-in pair) are one mode too, reported with its slower root (`partner` keeps the
    other). Inflow modes: every eigenvalue is listed, so a complex pair formed by two inflow
    states appears twice, as its two conjugate members.
    """
    kept, pool = [], {}
    for mode, kind in candidates:
        if mode.dof == 'inflow':
            if kind == 'conjugate':
                mode.eigenvalue = mode.eigenvalue.conjugate()
            kept.append(mode)
        elif kind == 'pair':
            kept.append(mode)
        elif kind == 'real':
            pool.setdefault((mode.dof, mode.form), []).append(mode)
    for group in pool.values():
        group.sort(key=lambda m: -m.eigenvalue.real)
        for i in range(0, len(group), 2):
            slow = group[i]
            if i + 1 < len(group):
                slow.partner = group[i + 1].eigenvalue
            kept.append(slow)
    return kept


def _participation(V: np.ndarray) -> np.ndarray:
    """Participation factors |W_ij V_ji| (W = V⁻¹), columns normalized to sum 1."""
    W = np.linalg.inv(V)
    P = np.abs(W.T * V)
    return P / P.sum(axis=0, keepdims=True)


def analyze(
    point: OperatingPoint,
    method: str = 'auto',
    steps_per_rev: int | None = None,
    periodic_tol: float = 1e-7,
) -> ModalAnalysis:
    """Modes of the rotor at an operating point.

    method 'auto': the constant-coefficient eigenanalysis when the multiblade system is constant
    (hover of an axisymmetric rotor, N ≥ 3, checked at every sample of the first 1/N revolution
    to `periodic_tol`), Floquet otherwise; 'eigen' or 'floquet' force one.
    """
    t0 = time.perf_counter()
    p = point.params
    # the blade modes at a held Ω: a free rotor speed's state is not among the modal states
    rotor = Rotor({**p, 'rotor_speed_mode': 'prescribed'})
    rotor.hub_offset = point.frame.polar(p['hub_position'])
    lin = Linearization(rotor, point.u_row, point.frame)
    N, Om = rotor.N, abs(point.rotor_speed)
    if Om <= 0.0:
        raise ModesError('the modes need a positive rotor speed')
    ni = len(lin.inflow_index)
    if steps_per_rev is None:
        per = max(8, int(math.ceil(2.0 * math.pi / p['azimuth_step'] - 1e-9)))
        steps_per_rev = N * int(math.ceil(per / N))
    ps = periodic_solution(lin, point.state, steps_per_rev)
    if not (ps.residual < 1e-6):
        raise ModesError(f'no periodic solution found (shooting residual {ps.residual:.1e})')
    names = state_names(N, lin.inflow_names)
    n = lin.n
    n_seg = steps_per_rev // N
    # multiblade A at the samples of the first segment: constant in hover for N >= 3
    A_mb = []
    for j in range(0, n_seg, max(1, n_seg // 4)):
        psi = ps.orbit[j][4 * N]
        T, Td = coleman_transform(N, ni, psi, Om)
        A = lin.jacobian(ps.orbit[j])
        A_mb.append(np.linalg.solve(T, A @ T - Td))
    A0 = A_mb[0]
    periodicity = max(float(np.max(np.abs(a - A0))) for a in A_mb) / max(
        float(np.max(np.abs(A0))), 1e-300
    )
    if method == 'auto':
        method = (
            'eigen'
            if (point.airspeed == 0.0 and N >= 3 and periodicity < periodic_tol)
            else 'floquet'
        )
    period = 2.0 * math.pi / Om
    psi_j = np.arange(steps_per_rev) * 2.0 * math.pi / steps_per_rev
    Ls = [np.linalg.inv(coleman_matrices(N, s)[0]) for s in psi_j]
    modes: list[Mode] = []
    P = blade_shift(N, ni)
    if method == 'eigen':
        s, V = np.linalg.eig(A0)
        part = _participation(V)
        multipliers = np.exp(s * period)
        for i in range(n):
            v = V[:, i]
            p_rot = np.array([coleman_transform(N, ni, sj, Om)[0] @ v for sj in psi_j])
            p_mb = np.tile(v, (steps_per_rev, 1))
            modes.append(
                _identify(complex(s[i]), p_rot, p_mb, part[:, i], N, ni, Om, names, False)
            )
    else:
        rho, V = np.linalg.eig(ps.G)
        T0 = coleman_transform(N, ni, 0.0, Om)[0]
        part = _participation(np.linalg.solve(T0, V))
        multipliers = rho**N
        for i in range(n):
            Lam = complex(multipliers[i])
            eta0 = cmath.log(Lam) / period if Lam != 0 else complex(-np.inf, 0.0)
            v = V[:, i]
            seg = ps.phi[:n_seg] @ v  # x(t_j), j < n_seg
            x = np.empty((steps_per_rev, n), complex)
            Pm = np.eye(n)
            for m_ in range(N):  # x(t + mT/N) = ρ^m P^m x(t)
                x[m_ * n_seg : (m_ + 1) * n_seg] = (rho[i] ** m_) * (seg @ Pm.T)
                Pm = P @ Pm
            t_j = psi_j / Om
            p_rot = x * np.exp(-eta0 * t_j)[:, None]
            p_mb = p_rot.copy()
            for j in range(steps_per_rev):
                p_mb[j, :N] = Ls[j] @ p_rot[j, :N]
                p_mb[j, N : 2 * N] = Ls[j] @ p_rot[j, N : 2 * N]
            real_neg = abs(Lam.imag) <= 1e-9 * abs(Lam) and Lam.real < 0.0
            modes.append(_identify(eta0, p_rot, p_mb, part[:, i], N, ni, Om, names, real_neg))
    modes = _select(modes)
    order = {'flap': 0, 'lag': 1, 'inflow': 2}
    forms = {'collective': 0, 'progressive': 1, 'regressive': 2, 'differential': 3}
    modes.sort(key=lambda m: (order[m.dof], forms[m.form], m.frequency_fixed_hz))
    return ModalAnalysis(
        point,
        method,
        modes,
        ps,
        A0,
        np.asarray(multipliers),
        periodicity,
        lin.error,
        names,
        time.perf_counter() - t0,
    )


# -- linear state-space model ------------------------------------------------------------------
def state_space(point: OperatingPoint, steps_per_rev: int | None = None) -> dict[str, Any]:
    """Return A, B, C, D in multiblade coordinates (fixed frame) about the periodic solution.

    x: `state_names` (flap, lag angles and rates in multiblade coordinates, inflow states),
    u: (collective, lateral_cyclic, longitudinal_cyclic) in rad, aircraft meaning,
    y: hub force (N) and moment (N·m) in the published hub frame, deviations from the trim.
    In hover the multiblade matrices are constant and exact; in forward flight they are the
    averages over one revolution (the constant-coefficient approximation), and the periodic
    matrices A(ψ_j) are exported too (`A_periodic`, `psi`). Load into python-control with
    `control.ss(d['A'], d['B'], d['C'], d['D'])`.
    """
    p = point.params
    # the blade modes at a held Ω: a free rotor speed's state is not among the modal states
    rotor = Rotor({**p, 'rotor_speed_mode': 'prescribed'})
    rotor.hub_offset = point.frame.polar(p['hub_position'])
    lin = Linearization(rotor, point.u_row, point.frame)
    N, Om = rotor.N, abs(point.rotor_speed)
    ni = len(lin.inflow_index)
    if steps_per_rev is None:
        per = max(8, int(math.ceil(2.0 * math.pi / p['azimuth_step'] - 1e-9)))
        steps_per_rev = N * int(math.ceil(per / N))
    ps = periodic_solution(lin, point.state, steps_per_rev)
    n_seg = steps_per_rev // N
    hover = point.airspeed == 0.0
    samples = [0] if hover else list(range(n_seg))
    As, Bs, Cs, Ds, psis, y0s = [], [], [], [], [], []
    for j in samples:
        y = ps.orbit[j]
        psi = float(y[4 * N])
        T, Td = coleman_transform(N, ni, psi, Om)
        A = lin.jacobian(y)
        B, D = lin.control_jacobian(y)
        C = lin.output_jacobian(y)
        As.append(np.linalg.solve(T, A @ T - Td))
        Bs.append(np.linalg.solve(T, B))
        Cs.append(C @ T)
        Ds.append(D)
        psis.append(psi)
        y0s.append(lin.loads(y))
    # the multiblade system repeats every 1/N revolution (blade symmetry), so the first segment
    # is a whole period of A_mb(ψ) and its average is the revolution average
    return {
        'A': np.mean(As, 0),
        'B': np.mean(Bs, 0),
        'C': np.mean(Cs, 0),
        'D': np.mean(Ds, 0),
        'states': np.array(state_names(N, lin.inflow_names)),
        'inputs': np.array(CONTROL_NAMES),
        'outputs': np.array(OUTPUT_NAMES),
        'A_periodic': np.array(As),
        'psi': np.array(psis),
        'x0': np.linalg.solve(coleman_transform(N, ni, 0.0, Om)[0], ps.x0),
        'u0': np.array(point.controls),
        'y0': np.mean(y0s, 0),
        'airspeed': point.airspeed,
        'rotor_speed': point.rotor_speed,
        'linearization_error': lin.error,
    }


# -- sweeps and the CLI ------------------------------------------------------------------------
def parse_rotor_speeds(text: str, nominal: float) -> list[float]:
    """FROM:TO:COUNT in rad/s, or in per cent of the nominal speed when written 80%:110%:7."""
    parts = text.split(':')
    if len(parts) != 3:
        raise ModesError(f'--rotor-speeds expects FROM:TO:COUNT, got {text!r}')

    def value(s):
        s = s.strip()
        try:
            return float(s[:-1]) / 100.0 * nominal if s.endswith('%') else float(s)
        except ValueError:
            raise ModesError(f'--rotor-speeds: {s!r} is not a number') from None

    lo, hi = value(parts[0]), value(parts[1])
    try:
        count = int(parts[2])
    except ValueError:
        raise ModesError(f'--rotor-speeds: COUNT {parts[2]!r} is not an integer') from None
    if count < 1 or lo <= 0.0 or hi <= 0.0:
        raise ModesError('--rotor-speeds needs positive speeds and COUNT >= 1')
    return [float(v) for v in np.linspace(lo, hi, count)]


def sweep(
    params: Mapping[str, Any],
    airspeeds: Sequence[float],
    rotor_speeds: Sequence[float] | None = None,
    *,
    weight: float | None = None,
    drag_area: float = 0.0,
    controls: Sequence[float] | None = None,
    method: str = 'auto',
    log=None,
) -> list[ModalAnalysis]:
    """Modes at every (airspeed, rotor speed); the thrust scales with Ω² (constant C_T).

    At rotor speeds other than the nominal `rotor_speed` the weight is scaled by (Ω/Ω_nom)², so
    the blade loading C_T/σ stays that of the nominal flight (a fan plot at constant weight
    would stall the rotor at low speed). Each trim starts from the previous one.
    """
    p = validate(params)
    nominal = float(p['rotor_speed'])
    speeds = list(rotor_speeds) if rotor_speeds else [nominal]
    W = (
        float(weight)
        if weight is not None
        else (default_weight(p) if p['air_density'] > 0 else 0.0)
    )
    out = []
    total = len(airspeeds) * len(speeds)
    t0 = time.perf_counter()
    last: OperatingPoint | None = None
    for V in airspeeds:
        # from the nominal speed outwards, so that every trim starts next to a converged one
        order = sorted(range(len(speeds)), key=lambda i: abs(speeds[i] - nominal))
        results: dict[int, ModalAnalysis] = {}
        for i in order:
            Om = speeds[i]
            pp = validate({**p, 'rotor_speed': Om})
            ref = last
            if results:
                ref = results[min(results, key=lambda j: abs(speeds[j] - Om))].point
            pt = operating_point(
                pp,
                V,
                weight=W * (Om / nominal) ** 2,
                drag_area=drag_area,
                controls=controls,
                guess=ref,
            )
            res = analyze(pt, method)
            results[i] = res
            if i == order[0]:
                last = pt
            if log is not None:
                log(
                    f'{PROG}: {len(out) + len(results)}/{total}: V {V:g} m/s, Ω {Om:.3f} rad/s, '
                    f'{res.method}, {len(res.modes)} modes ({time.perf_counter() - t0:.1f} s)'
                )
        out.extend(results[i] for i in range(len(speeds)))
    return out


def _branches(points: list) -> list[np.ndarray]:
    """Split (x, values...) points of one mode label into branches.

    At an x with several modes of that label (an overdamped pair), the k-th by the last value goes
    to branch k.
    """
    by_x: dict[float, list] = {}
    for pt in points:
        by_x.setdefault(pt[0], []).append(pt)
    width = max(len(v) for v in by_x.values())
    out = []
    for b in range(width):
        rows = [sorted(v, key=lambda q: q[-1])[b] for _, v in sorted(by_x.items()) if len(v) > b]
        out.append(np.array(rows))
    return out


def plot_modes(path: str | Path, results: Sequence[ModalAnalysis], nominal: float) -> None:
    """Plot the fan (rotating-frame frequency against Ω with n/rev rays, and per rev).

    Plot the damping ratio against airspeed too when several airspeeds are given.
    """
    import matplotlib

    matplotlib.use('Agg', force=True)
    import matplotlib.pyplot as plt

    airspeeds = sorted({r.point.airspeed for r in results})
    speeds = sorted({r.point.rotor_speed for r in results})
    many_v = len(airspeeds) > 1
    with_fan = len(speeds) > 1 or not many_v
    panels = (2 if with_fan else 0) + (1 if many_v else 0)
    fig, axes = plt.subplots(
        1, panels, figsize=(5.5 * panels, 5), constrained_layout=True, squeeze=False
    )
    axes = list(axes[0])
    if not with_fan:
        axes = [None, None] + axes
    V0 = airspeeds[0]
    fan = [r for r in results if r.point.airspeed == V0]
    key_styles = {}
    colors = plt.rcParams['axes.prop_cycle'].by_key()['color']
    markers = {'collective': 'o', 'progressive': '^', 'regressive': 'v', 'differential': 's'}

    def style(dof, form):
        k = (dof, form)
        if k not in key_styles:
            key_styles[k] = (colors[len(key_styles) % len(colors)], markers[form])
        return key_styles[k]

    series: dict[tuple, list] = {}
    for r in fan:
        for m in r.modes:
            if m.dof == 'inflow':
                continue
            series.setdefault((m.dof, m.form), []).append(
                (
                    r.point.rotor_speed,
                    m.frequency_rotating_hz,
                    m.frequency_fixed_hz,
                    m.damping_ratio,
                )
            )
    ax_f, ax_n = axes[0], axes[1]
    if not with_fan:
        series = {}
    om_max = max(speeds) * 1.05
    for nrev in range(1, 4 if with_fan else 1):
        x = np.array([0.0, om_max])
        ax_f.plot(x / nominal * 100, nrev * x / (2 * math.pi), color='0.7', lw=0.8, ls='--')
        ax_f.text(
            om_max / nominal * 100,
            nrev * om_max / (2 * math.pi),
            f' {nrev}/rev',
            color='0.4',
            fontsize=8,
            va='center',
        )
        ax_n.axhline(nrev, color='0.7', lw=0.8, ls='--')
    for (dof, form), points in sorted(series.items()):
        c, mk = style(dof, form)
        for b, pts in enumerate(_branches(points)):
            ax_f.plot(
                pts[:, 0] / nominal * 100,
                pts[:, 1],
                marker=mk,
                ms=4,
                color=c,
                lw=1,
                label=f'{dof} {form}' if b == 0 else None,
            )
            ax_n.plot(
                pts[:, 0] / nominal * 100,
                pts[:, 2] * 2 * math.pi / pts[:, 0],
                marker=mk,
                ms=4,
                color=c,
                lw=1,
                label=f'{dof} {form} (fixed)' if b == 0 else None,
            )
    if with_fan:
        _label_fan(ax_f, ax_n, V0, om_max / nominal * 100)
    if many_v:
        ax_d = axes[2]
        Om_ref = min(speeds, key=lambda s: abs(s - nominal))
        dser: dict[tuple, list] = {}
        for r in results:
            if r.point.rotor_speed != Om_ref:
                continue
            for m in r.modes:
                if m.dof == 'inflow':
                    continue
                dser.setdefault((m.dof, m.form), []).append((r.point.airspeed, m.damping_ratio))
        for (dof, form), points in sorted(dser.items()):
            c, mk = style(dof, form)
            for b, pts in enumerate(_branches(points)):
                ax_d.plot(
                    pts[:, 0],
                    pts[:, 1],
                    marker=mk,
                    ms=4,
                    color=c,
                    lw=1,
                    ls='-' if b == 0 else ':',
                    label=f'{dof} {form}' if b == 0 else None,
                )
        ax_d.set_yscale('log')
        ax_d.set_xlabel('airspeed [m/s]')
        ax_d.set_ylabel('damping ratio (rotating frame)')
        ax_d.set_title(f'damping against airspeed (Ω = {Om_ref:.2f} rad/s)')
        ax_d.grid(alpha=0.3, which='both')
        ax_d.legend(fontsize=7, loc='best')
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _label_fan(ax_f, ax_n, V0: float, x_max: float) -> None:
    ax_f.set_xlabel('rotor speed [% of nominal]')
    ax_f.set_ylabel('rotating-frame frequency [Hz]')
    ax_f.set_title(f'fan plot, rotating frame (V = {V0:g} m/s)')
    ax_f.set_xlim(0, x_max)
    ax_f.set_ylim(bottom=0)
    ax_n.set_xlabel('rotor speed [% of nominal]')
    ax_n.set_ylabel('fixed-frame frequency / Ω [per rev]')
    ax_n.set_title('fixed-frame frequencies per rev')
    for ax in (ax_f, ax_n):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc='best')


def write_json(path: str | Path, results: Sequence[ModalAnalysis]) -> None:
    """OUT.json per DESIGN §11, written to a temporary file and renamed (never half-written)."""
    path = Path(path)
    tmp = path.with_name(path.name + '.partial')
    tmp.write_text(json.dumps({'conditions': [r.as_json() for r in results]}, indent=1) + '\n')
    tmp.replace(path)


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point (DESIGN §11)."""
    from .config import load_parameters
    from .core.schema import ParameterError
    from .evaluate import EvalError, parse_set

    ap = argparse.ArgumentParser(
        prog=PROG,
        description='Trim the rotor, linearize it and report its '
        'flap, lag and inflow modes (hover eigenanalysis, forward-flight '
        'Floquet analysis), with an optional fan plot.',
    )
    ap.add_argument(
        '--params',
        action='append',
        default=[],
        metavar='FILE',
        help='ROS 2 parameter file, or a shipped config by name (uh60); repeatable',
    )
    ap.add_argument(
        '--set',
        action='append',
        default=[],
        dest='overrides',
        metavar='NAME=VALUE',
        help='override a parameter (e.g. air_density=0)',
    )
    ap.add_argument(
        '--airspeed',
        type=float,
        nargs='+',
        default=[0.0],
        metavar='V',
        help='airspeeds in m/s (default 0: hover)',
    )
    ap.add_argument(
        '--rotor-speeds',
        metavar='FROM:TO:COUNT',
        help='sweep the rotor speed (rad/s, or 50%%:110%%:13 in per cent of rotor_speed)',
    )
    ap.add_argument('-o', '--output', required=True, metavar='OUT.json', help='JSON result')
    ap.add_argument('--plot', metavar='FILE.png', help='fan plot (and damping against airspeed)')
    ap.add_argument(
        '--weight',
        type=float,
        metavar='N',
        help='aircraft weight at the nominal rotor speed '
        f'(default: C_T/σ = {DEFAULT_BLADE_LOADING})',
    )
    ap.add_argument(
        '--drag-area',
        type=float,
        default=0.0,
        metavar='M2',
        help='fuselage equivalent flat-plate area for forward-flight trim (default 0)',
    )
    ap.add_argument(
        '--controls', metavar='TH0,A1S,B1S', help='hold these controls (rad) instead of trimming'
    )
    ap.add_argument(
        '--method',
        choices=('auto', 'eigen', 'floquet'),
        default='auto',
        help='auto: eigenanalysis in hover (N >= 3), Floquet otherwise',
    )
    ap.add_argument(
        '--state-space',
        metavar='FILE.npz',
        help='write the linear model A, B, C, D (one condition only)',
    )
    ap.add_argument('--namespace', default='', help='namespace for the parameter-file sections')
    ap.add_argument('--quiet', action='store_true', help='no progress on stderr')
    args = ap.parse_args(argv)
    log = None if args.quiet else (lambda s: print(s, file=sys.stderr, flush=True))
    try:
        for v in args.airspeed:
            if not (math.isfinite(v) and 0.0 <= v <= 150.0):
                raise ModesError(f'--airspeed {v:g}: expected 0 to 150 m/s')
        params = load_parameters(args.params, parse_set(args.overrides), namespace=args.namespace)
        controls = None
        if args.controls is not None:
            try:
                controls = [float(c) for c in args.controls.split(',')]
            except ValueError:
                raise ModesError(f'--controls {args.controls!r}: expected three numbers') from None
            if len(controls) != 3:
                raise ModesError(f'--controls {args.controls!r}: expected TH0,A1S,B1S')
        if args.weight is not None and not args.weight > 0.0:
            raise ModesError('--weight must be positive')
        speeds = (
            parse_rotor_speeds(args.rotor_speeds, params['rotor_speed'])
            if args.rotor_speeds
            else None
        )
        out_dir = Path(args.output).resolve().parent
        if not out_dir.is_dir():
            raise ModesError(f'output directory {out_dir} does not exist')
        if args.state_space and (len(args.airspeed) > 1 or (speeds and len(speeds) > 1)):
            raise ModesError(
                '--state-space needs a single condition (one airspeed, one rotor speed)'
            )
        results = sweep(
            params,
            args.airspeed,
            speeds,
            weight=args.weight,
            drag_area=args.drag_area,
            controls=controls,
            method=args.method,
            log=log,
        )
        write_json(args.output, results)
        if args.plot:
            plot_modes(args.plot, results, params['rotor_speed'])
        if args.state_space:
            pt = results[0].point
            np.savez(args.state_space, **state_space(pt))
    except (ModesError, EvalError, ValueError) as exc:
        sys.stderr.write(f'{PROG}: error: {exc}\n')
        return 1
    except ParameterError as exc:
        sys.stderr.write(f'{PROG}: error: invalid parameter: {exc}\n')
        return 1
    if log:
        log(f'{PROG}: wrote {args.output} ({len(results)} conditions)')
    return 0


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
