"""Trim: collective, cyclic and fuselage attitude for a requested steady flight.

    >>> from rotor_dynamics.config import load_parameters
    >>> from rotor_dynamics.core.trim import FlightCondition, trim
    >>> res = trim(load_parameters(["uh60"]),
    ...            FlightCondition(speed=61.7, weight=71_172.0, drag_area=2.3))
    >>> res.collective, res.longitudinal_cyclic, res.pitch, res.aero_thrust, res.converged

Public API (stable; used by the demo, the modes CLI and the tests)
------------------------------------------------------------------
- `trim(params, FlightCondition, ...) -> TrimResult`: any steady flight (below).
- `hover_trim(params, weight, guess=None) -> TrimResult`: hover, solved directly as the
  axisymmetric equilibrium (collective, coning, mean lag, inflow); the same target as `trim`,
  about a thousand times faster (rotor-speed sweeps, `rotor_dynamics.modes`).
- `hover_attitude(params) -> (pitch, roll)`: the attitude that puts the shaft vertical.
- `flight_state(condition, pitch, roll, g) -> FlightState`: the body kinematics of a steady
  flight, consistent with the trim (for generating odometry/IMU).
- `attitude_matrix`, `attitude_quaternion`, `quat_multiply`; constants `KNOT`, `POUND`.
A `TrimResult` carries the controls (`controls`, as on the `controls` topic), the attitude, the
mean hub loads, the flapping and the core's `state` and constant `inputs` (`RotorInputs`, seed
hub-body axes), so a caller can continue the simulation or linearize about it. Angles are in rad,
SI units, REP-103 frames.

What is balanced (the trim target, fixed by this module)
--------------------------------------------------------
The rotor is trimmed *alone*: there is no fuselage, tail rotor or stabilator model. The rest of
the aircraft contributes its mass and, optionally, an isotropic parasite drag
``½ ρ f |v| v`` (``drag_area`` f, m²). In the default *free-attitude* mode the unknowns are

    x = (θ0, A1s, B1s, pitch, roll)    (collective, lateral and longitudinal cyclic, attitude)

and the five equations are

    mean hub force (3 components, base frame)  =  (m − N m_b) (a − g) + ½ ρ f |v| v
    mean hub pitch and roll moment              =  0          (target="hub_moment", default)
      or first-harmonic flapping a1 = b1 = 0 relative to the shaft        (target="flapping")

with m the aircraft mass (``weight``/g, blades included), N m_b the blade mass (its weight and
inertia are already inside the hub force the core computes), a the c.g. acceleration of the
steady manoeuvre and g gravity. Yaw (heading) is free and irrelevant; the tail rotor's side force
is not modelled, so in straight flight the roll angle is whatever zeroes the rotor's side force.
For an articulated rotor the two targets are nearly the same thing (the hub moment is the hinge
offset times the centrifugal force times the disc tilt); with zero hinge offset only "flapping"
is well posed.

In *fixed-attitude* mode (``attitude=(pitch, roll)`` given) the unknowns are the three controls and
the equations are: mean shaft thrust (hub force along the shaft, positive up) equal to ``thrust``
(or, without it, to the shaft component of the force above), plus the two moment (or flapping)
equations.

Steady flight (all inputs in REP-103 frames)
--------------------------------------------
The aircraft flies along its heading (world x, ENU) at horizontal speed ``speed`` and vertical
speed ``climb_rate``; attitude is pitch θ (nose up positive) and roll φ (right wing down positive),
``R = Rz(0) Ry(−θ) Rx(φ)`` body (FLU) → world. Body rates are ``ω = Rᵀ (0, 0, turn_rate) +
body_rates`` (turn_rate > 0 turns left, body_rates in FLU: a nose-up pull-up has
body_rates[1] < 0), and the acceleration is that of motion steady in body axes, ``a = ω × v``, plus
``acceleration`` (heading frame) if given: a level turn has its centripetal acceleration, a pull-up
its normal load factor, a speed change its dV/dt (quasi-steady: the rotor is trimmed as if that
acceleration lasted). `flight_state` returns exactly these quantities, so a generated odometry/IMU
sequence is consistent with the trim (the demo uses it).

The trim is air-relative: ``speed`` and ``climb_rate`` are the velocity through the air, which is
what the rotor and the drag see. In a wind, ``a = ω × v`` is the acceleration of the air-relative
velocity turning with the heading; add the wind's own rate of change (heading frame) to
``acceleration`` (the demo's crosswind leg: the heading rate of the crab in ``turn_rate``, dW/dt
in ``acceleration``). ``height`` (c.g. over flat ground) puts the rotor in ground effect when the
parameters ask for it (``ground_effect_model: cheeseman_bennett``), at the hub height of the
trimmed attitude, as `pipeline.ground_effect_rows` takes it from the odometry.

Method
------
Every evaluation of the equations simulates the `Rotor` core at constant inputs to a periodic
steady state (``settle_revs`` revolutions from the previous state, with the transient of the
lightly damped lag and flap multiblade modes removed once, see `_remove_transient`), then averages
the hub loads and the multiblade flap coordinates over ``average_revs`` revolutions, with the
integration step the parameters give (``azimuth_step`` rounded so a revolution is a whole number of
steps). The nonlinear equations are solved by Newton's method with a finite-difference Jacobian
(one forward difference per unknown, all from the same starting state), updated by Broyden's rule
between evaluations and recomputed when a step fails to reduce the residual; steps are limited to
``max_step`` rad per unknown. Pass ``guess`` (a previous `TrimResult`) to start from a nearby
trim: its state, controls and Jacobian are reused, which makes a sweep along a flight profile
cheap.

Convergence: ``|force error| ≤ force_tol · W`` and ``|moment| ≤ moment_tol · W R`` (or
``|a1|, |b1| ≤ flapping_tol``). The result says whether it converged; it never raises for a
non-converged trim (inspect ``converged`` and ``residual``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from ..frames import HubFrame
from .dynamics import Motion
from .rotor import Rotor, RotorInputs
from .schema import validate
from .blade import twist_at
from .inflow import ground_effect_strength
from .kernel import O_F as K_O_F, O_FA as K_O_FA, O_M as K_O_M

__all__ = ["FlightCondition", "FlightState", "TrimResult", "trim", "hover_trim", "hover_attitude",
           "flight_state", "attitude_matrix", "attitude_quaternion", "quat_multiply", "KNOT",
           "POUND"]

_DEBUG = bool(__import__("os").environ.get("ROTOR_DYNAMICS_TRIM_DEBUG"))
KNOT = 0.514444      # m/s
POUND = 4.4482216    # N (pound-force)


@dataclass
class FlightCondition:
    """A requested steady flight (SI, REP-103). See the module docstring for the meaning."""

    speed: float = 0.0               # m/s, horizontal airspeed along the heading
    climb_rate: float = 0.0          # m/s, positive up
    weight: float | None = None      # N, aircraft gross weight (blades included)
    thrust: float | None = None      # N, shaft thrust for fixed-attitude trim (instead of weight)
    turn_rate: float = 0.0           # rad/s, heading rate, positive to the left (ENU z up)
    body_rates: Sequence[float] = (0.0, 0.0, 0.0)   # rad/s, extra body rates (FLU)
    drag_area: float = 0.0           # m², fuselage equivalent flat-plate area f
    attitude: tuple[float, float] | None = None    # (pitch, roll) rad: fixed-attitude mode
    acceleration: Sequence[float] = (0.0, 0.0, 0.0)  # m/s², extra c.g. acceleration in the heading
    #   frame (x along the heading, y left, z up), e.g. (dV/dt, 0, d(climb)/dt) in a speed change
    height: float | None = None      # m, c.g. height over flat ground: in ground effect when the
    #   parameters have ground_effect_model cheeseman_bennett (None: out of ground effect)


@dataclass
class TrimResult:
    """A trimmed (or best-effort) steady state. Angles in rad, forces N, moments N·m."""

    collective: float
    lateral_cyclic: float
    longitudinal_cyclic: float
    pitch: float
    roll: float
    converged: bool
    residual: np.ndarray            # scaled equations at the solution
    iterations: int
    evaluations: int
    state: np.ndarray               # rotor state at the end of the last averaging window
    inputs: RotorInputs             # the constant core inputs of the solution
    hub_force: np.ndarray           # mean, published hub frame (x fwd, y left, z up the shaft)
    hub_moment: np.ndarray          # mean, published hub frame, about the hub centre
    body_force: np.ndarray          # mean hub force in the base frame (FLU)
    thrust: float                   # mean hub thrust along the shaft (aerodynamic + blade inertia)
    aero_thrust: float              # mean aerodynamic thrust along the shaft
    thrust_coefficient: float       # aero_thrust / (ρ π R² (ΩR)²)
    torque: float
    power: float
    coning: float                   # a0
    a1: float                       # longitudinal flapping, positive disc tilted aft (rel. shaft)
    b1: float                       # lateral flapping, positive disc tilted to ψ = 90°, rel. shaft
    mean_lag: float
    inflow: np.ndarray              # mean (λ0, λs, λc)
    advance_ratio: float
    condition: FlightCondition
    jacobian: np.ndarray | None = field(default=None, repr=False)

    @property
    def controls(self) -> tuple[float, float, float]:
        """(collective, lateral_cyclic, longitudinal_cyclic), as on the `controls` topic."""
        return self.collective, self.lateral_cyclic, self.longitudinal_cyclic

    @property
    def flapback(self) -> float:
        """a1 relative to the no-feathering plane (a1 + B1s): the classical flapback."""
        return self.a1 + self.longitudinal_cyclic


# -- steady flight kinematics ----------------------------------------------------------------
def attitude_matrix(pitch: float, roll: float, yaw: float = 0.0) -> np.ndarray:
    """Body (FLU) → world (ENU) for pitch nose-up, roll right-wing-down, yaw to the left."""
    cz, sz = math.cos(yaw), math.sin(yaw)
    cy, sy = math.cos(-pitch), math.sin(-pitch)
    cx, sx = math.cos(roll), math.sin(roll)
    Rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    Ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    return Rz @ Ry @ Rx


def attitude_quaternion(pitch: float, roll: float, yaw: float = 0.0) -> np.ndarray:
    """Return the quaternion (x, y, z, w) of `attitude_matrix` (as in nav_msgs/Odometry)."""
    hz, hy, hx = 0.5 * yaw, -0.5 * pitch, 0.5 * roll
    qz = np.array([0.0, 0.0, math.sin(hz), math.cos(hz)])
    qy = np.array([0.0, math.sin(hy), 0.0, math.cos(hy)])
    qx = np.array([math.sin(hx), 0.0, 0.0, math.cos(hx)])
    return quat_multiply(quat_multiply(qz, qy), qx)


def quat_multiply(a, b) -> np.ndarray:
    """Hamilton product of quaternions stored (x, y, z, w)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz])


@dataclass
class FlightState:
    """Body-frame (FLU) kinematics of a steady flight at a given attitude."""

    rotation: np.ndarray          # body → world
    velocity: np.ndarray          # v, body frame, m/s
    angular_velocity: np.ndarray  # ω, body frame, rad/s
    acceleration: np.ndarray      # a = ω × v, body frame, m/s²
    specific_force: np.ndarray    # f = a − g, body frame (what a REP-145 IMU at the c.g. reads)


def flight_state(fc: FlightCondition, pitch: float, roll: float,
                 gravity: float = 9.80665) -> FlightState:
    R = attitude_matrix(pitch, roll)
    v_world = np.array([fc.speed, 0.0, fc.climb_rate])
    v = R.T @ v_world
    w = R.T @ np.array([0.0, 0.0, fc.turn_rate]) + np.asarray(fc.body_rates, float)
    a = np.cross(w, v) + R.T @ np.asarray(fc.acceleration, float)
    f = a - R.T @ np.array([0.0, 0.0, -gravity])
    return FlightState(R, v, w, a, f)


# -- the periodic steady state ---------------------------------------------------------------
class _Model:
    def __init__(self, params: Mapping[str, Any]) -> None:
        self.p = validate(params)
        self.rotor = Rotor({**self.p, "rotor_speed_mode": "prescribed"})   # trimmed at a held Ω
        self.frame = HubFrame(self.p["shaft_tilt_forward"], self.p["shaft_tilt_lateral"],
                              self.p["rotation_direction"] == "cw")
        self.rotor.hub_offset = self.frame.polar(self.p["hub_position"])
        self.Omega = float(self.p["rotor_speed"])
        if self.Omega <= 0.0:
            raise ValueError("trim needs a positive rotor_speed")
        self.steps_per_rev = max(8, int(math.ceil(2.0 * math.pi / self.p["azimuth_step"] - 1e-9)))
        self.dt = 2.0 * math.pi / (self.Omega * self.steps_per_rev)
        self.blade_mass = self.rotor.N * self.rotor.props.total_mass
        self._fast = hasattr(self.rotor, "integrate") and hasattr(self.rotor, "input_vector")

    def inputs(self, controls, fs: FlightState, height: float | None = None) -> RotorInputs:
        F = self.frame
        motion = Motion(velocity=F.polar(fs.velocity), acceleration=F.polar(fs.specific_force),
                        omega=F.axial(fs.angular_velocity), omega_dot=np.zeros(3),
                        gravity=np.zeros(3))
        th0, a1s, b1s = controls
        return RotorInputs(motion=motion, rotor_speed=self.Omega, rotor_accel=0.0,
                           collective=float(th0),
                           lateral_cyclic=F.lateral_cyclic(float(a1s)),
                           longitudinal_cyclic=float(b1s),
                           control_rates=np.zeros(3),
                           ground_effect=self.ground_effect(fs, height))

    def ground_effect(self, fs: FlightState, height: float | None) -> float:
        """(R/4z)² for a c.g. `height` over the ground, z the hub's height (0 out of it).

        z = height + (R h)·e_z with h = `hub_position` in the base frame and R the attitude, the
        hub height `pipeline.ground_effect_rows` takes from the odometry.
        """
        if height is None or self.p["ground_effect_model"] != "cheeseman_bennett":
            return 0.0
        z_hub = float(height) + float(fs.rotation[2] @ np.asarray(self.p["hub_position"], float))
        return ground_effect_strength(z_hub, self.rotor.R)

    def advance(self, y: np.ndarray, u: RotorInputs, n: int) -> np.ndarray:
        if n <= 0:
            return y
        if self._fast:
            U = np.tile(self.rotor.input_vector(u), (2 * n + 1, 1))
            return np.asarray(self.rotor.integrate(y, self.dt, n, U), float)
        for _ in range(n):
            y = self.rotor.step(y, 0.0, self.dt, lambda _t: u)
        return y

    def window(self, y: np.ndarray, u: RotorInputs, revs: int):
        """Integrate `revs` revolutions sampling every step; returns (end state, samples)."""
        n = self.steps_per_rev * revs
        N = self.rotor.N
        ys = np.empty((n, y.size))
        F, M = np.zeros(3), np.zeros(3)
        Fa = np.zeros(3)
        thrust = torque = 0.0
        fast = self._fast and self.rotor.use_kernel
        if fast:   # the kernel's hub loads (held to the numpy hub_loads at 1e-12 by test_kernel)
            row = self.rotor.input_vector(u)
            U = np.tile(row, (3, 1))
            r = self.rotor
        for k in range(n):
            if fast:
                y = np.asarray(r.integrate(y, self.dt, 1, U), float)
                ys[k] = y
                _, out, _ = r.fast_evaluate(y, row)
                F += out[K_O_F:K_O_F + 3]
                M += out[K_O_M:K_O_M + 3]
                Fa += out[K_O_FA:K_O_FA + 3]
                thrust -= out[K_O_F + 2]
                torque += out[K_O_M + 2]
                continue
            y = self.advance(y, u, 1)
            ys[k] = y
            loads = self.rotor.hub_loads(y, u)
            F += loads.force
            M += loads.moment
            Fa += loads.aero_force
            thrust += loads.thrust
            torque += loads.torque
        beta, zeta = ys[:, :N], ys[:, N:2 * N]
        psi_k = ys[:, 4 * N][:, None] + self.rotor.blade_offsets[None, :]
        stats = dict(force=F / n, moment=M / n, aero_force=Fa / n, thrust=thrust / n,
                     torque=torque / n, coning=float(beta.mean()),
                     a1=float(-2.0 * (beta * np.cos(psi_k)).mean()),
                     b1=float(-2.0 * (beta * np.sin(psi_k)).mean()),
                     mean_lag=float(zeta.mean()), inflow=ys[:, 4 * N + 1:].mean(0), samples=ys)
        return y, stats

    def remove_transient(self, y: np.ndarray, samples: np.ndarray) -> np.ndarray:
        """Replace the collective and cyclic flap and lag coordinates by their window means.

        The lag modes of an articulated rotor are lightly damped (a damping ratio of a few per
        cent) and would take tens of revolutions to settle after a change of the controls. In the
        fixed frame the periodic steady state of the collective and cyclic multiblade coordinates
        is constant plus N/rev; their mean over a whole revolution is that constant, so the
        transient is removed by setting the coordinates to their means and their fixed-frame rates
        to zero. The differential (reactionless) coordinates are left alone.
        """
        N = self.rotor.N
        y = y.copy()
        psi_now = y[4 * N] + self.rotor.blade_offsets
        psi_hist = samples[:, 4 * N][:, None] + self.rotor.blade_offsets[None, :]
        Om = self.Omega
        for off in (0, N):          # flap, lag
            q_hist = samples[:, off:off + N]
            basis_hist = [np.ones_like(psi_hist)]
            basis_now = [np.ones(N)]
            if N >= 3:
                basis_hist += [np.cos(psi_hist), np.sin(psi_hist)]
                basis_now += [np.cos(psi_now), np.sin(psi_now)]
            q, qd = y[off:off + N], y[2 * N + off:2 * N + off + N]
            new_q, new_qd = q.copy(), qd.copy()
            gains = [1.0 / N] + [2.0 / N] * (len(basis_now) - 1)
            # current coordinates and fixed-frame rates
            c_now = [g * float(np.dot(q, b)) for g, b in zip(gains, basis_now)]
            c_mean = [g * float(np.mean(np.sum(q_hist * b, axis=1)))
                      for g, b in zip(gains, basis_hist)]
            cd_now = [g * float(np.dot(qd, b)) for g, b in zip(gains, basis_now)]
            for i, b in enumerate(basis_now):
                new_q += (c_mean[i] - c_now[i]) * b
            # rates: q̇_k = ċ0 + (ċc + Ω cs) cos ψ_k + (ċs − Ω cc) sin ψ_k; set ċ = 0 at the means
            new_qd -= cd_now[0] * basis_now[0]
            if N >= 3:
                cc, cs = c_mean[1], c_mean[2]
                new_qd += ((Om * cs - cd_now[1]) * basis_now[1]
                           + (-Om * cc - cd_now[2]) * basis_now[2])
            y[off:off + N], y[2 * N + off:2 * N + off + N] = new_q, new_qd
        return y


def _required_force(model: _Model, fc: FlightCondition, fs: FlightState) -> np.ndarray:
    g = model.p["gravity"]
    mass = fc.weight / g
    rest = mass - model.blade_mass
    v = fs.velocity
    drag = 0.5 * model.p["air_density"] * fc.drag_area * float(np.linalg.norm(v)) * v
    return rest * fs.specific_force + drag


# -- the solver ----------------------------------------------------------------------------
def trim(params: Mapping[str, Any], condition: FlightCondition, *, target: str = "hub_moment",
         guess: TrimResult | None = None, settle_revs: int = 3, average_revs: int = 1,
         max_iterations: int = 15, force_tol: float = 2e-3, moment_tol: float = 1e-4,
         flapping_tol: float = 2e-4, fd_step: float = 2e-3, max_step: float = 0.15) -> TrimResult:
    """Trim the rotor for `condition`; see the module docstring for the equations and method."""
    if target not in ("hub_moment", "flapping"):
        raise ValueError("target must be 'hub_moment' or 'flapping'")
    fc = condition
    model = _Model(params)
    p = model.p
    g = p["gravity"]
    fixed = fc.attitude is not None
    if not fixed and fc.weight is None:
        raise ValueError("free-attitude trim needs the aircraft weight")
    if fixed and fc.weight is None and fc.thrust is None:
        raise ValueError("fixed-attitude trim needs a thrust or a weight")
    W = float(fc.weight if fc.weight is not None else fc.thrust)
    R = model.rotor.R
    # hub-body −z in FLU
    shaft_axis_body = model.frame.T.T @ (model.frame.M @ np.array([0.0, 0.0, -1.0]))

    def attitude_of(x):
        return (x[3], x[4]) if not fixed else fc.attitude

    def residual(x, y0):
        pitch, roll = attitude_of(x)
        fs = flight_state(fc, pitch, roll, g)
        u = model.inputs(x[:3], fs, fc.height)
        y = model.advance(y0, u, model.steps_per_rev * max(settle_revs - 1, 0))
        y, st = model.window(y, u, 1)
        y = model.remove_transient(y, st["samples"])
        y = model.advance(y, u, model.steps_per_rev)
        y, st = model.window(y, u, average_revs)
        F_body = model.frame.T.T @ (model.frame.M @ st["force"])
        M_out = model.frame.moment_out(st["moment"])
        if target == "hub_moment":
            eq_m = M_out[:2] / (W * R)
        else:
            eq_m = np.array([st["a1"], st["b1"]])
        if fixed:
            T_req = (fc.thrust if fc.thrust is not None
                     else float(_required_force(model, fc, fs) @ shaft_axis_body))
            r = np.concatenate([[(st["thrust"] - T_req) / W], eq_m])
        else:
            r = np.concatenate([(F_body - _required_force(model, fc, fs)) / W, eq_m])
        return r, y, (st, fs, u, F_body, M_out)

    def done(r):
        tol_m = moment_tol if target == "hub_moment" else flapping_tol
        nf = 1 if fixed else 3
        return bool(np.all(np.abs(r[:nf]) <= force_tol) and np.all(np.abs(r[nf:]) <= tol_m))

    # initial guess
    n_x = 3 if fixed else 5
    if guess is not None:
        x = np.array([guess.collective, guess.lateral_cyclic, guess.longitudinal_cyclic,
                      guess.pitch, guess.roll])
        # move the previous solution by the change of the simple estimate between the two
        # conditions
        gfc = guess.condition
        W_old = float(gfc.weight if gfc.weight is not None else (gfc.thrust or W))
        x = (x + _initial_guess(model, fc, W) - _initial_guess(model, gfc, W_old))[:n_x]
        y = guess.state.copy()
        J = (guess.jacobian.copy()
             if guess.jacobian is not None and guess.jacobian.shape == (n_x, n_x) else None)
        warm = 2
    else:
        x = _initial_guess(model, fc, W)[:n_x]
        y = model.rotor.initial_state()
        y[4 * model.rotor.N + 1] = (
            max(math.sqrt(max(W, 0.0) / (2.0 * max(p["air_density"], 1e-9) * model.rotor.area))
                / (model.Omega * R), 1e-3) if p["air_density"] > 0 else p["inflow_ratio"])
        J = None
        warm = 3
    # bring the starting state near its periodic steady state
    fs0 = flight_state(fc, *attitude_of(x), g)
    u0 = model.inputs(x[:3], fs0, fc.height)
    y = model.advance(y, u0, model.steps_per_rev * warm)
    y, st = model.window(y, u0, 1)
    y = model.remove_transient(y, st["samples"])

    evaluations = 0
    r, y_end, info = residual(x, y)
    evaluations += 1
    iterations = 0
    fresh_jacobian = False
    if J is not None and np.max(np.abs(r)) > 20.0 * force_tol:
        J = None   # far from the previous trim: its Jacobian is not worth Broyden's repairs
    while not done(r) and iterations < max_iterations:
        iterations += 1
        if _DEBUG:
            print(f"trim: it {iterations} x={np.round(np.degrees(x), 3)} "
                  f"|r|={np.max(np.abs(r)):.2e} r={np.round(r, 5)}")
            if J is not None:
                print(np.round(J, 3))
        if J is None:
            # a finite-difference Jacobian needs a settled base: simulate on until the residual
            # no longer changes from one evaluation to the next
            for _ in range(6):
                r2, y2, info2 = residual(x, y_end)
                evaluations += 1
                moved = float(np.max(np.abs(r2 - r)))
                y, y_end, r, info = y_end, y2, r2, info2
                if moved <= 2.0 * force_tol:
                    break
            if done(r):
                break
            J = np.empty((n_x, n_x))
            for i in range(n_x):
                xp = x.copy()
                xp[i] += fd_step
                rp, _, _ = residual(xp, y)
                evaluations += 1
                J[:, i] = (rp - r) / fd_step
            fresh_jacobian = True
        try:
            dx = -np.linalg.solve(J, r)
        except np.linalg.LinAlgError:
            dx = -np.linalg.lstsq(J, r, rcond=None)[0]
        dx /= max(1.0, float(np.max(np.abs(dx))) / max_step)
        accepted = False
        for _ in range(4):          # backtracking: halve the step until the residual decreases
            r_new, y_new, info_new = residual(x + dx, y_end)
            evaluations += 1
            if np.linalg.norm(r_new) < np.linalg.norm(r):
                accepted = True
                break
            dx *= 0.5
        if accepted:
            # Broyden's ("good") rank-one update
            J = J + np.outer((r_new - r) - J @ dx, dx) / float(dx @ dx)
            x, r, y, y_end, info = x + dx, r_new, y_end, y_new, info_new
            fresh_jacobian = False
        elif fresh_jacobian:
            break                   # no descent even along a fresh Newton direction: give up
        else:
            J = None                # Broyden's Jacobian misled us: a fresh one at (x, y)
    st, fs, u, F_body, M_out = info
    pitch, roll = attitude_of(x)
    aero_out = model.frame.force_out(st["aero_force"])
    OmR = model.Omega * R
    rho = p["air_density"]
    aero_T = float(aero_out[2])
    return TrimResult(
        collective=float(x[0]), lateral_cyclic=float(x[1]), longitudinal_cyclic=float(x[2]),
        pitch=float(pitch), roll=float(roll), converged=done(r), residual=r, iterations=iterations,
        evaluations=evaluations, state=y_end, inputs=u,
        hub_force=model.frame.force_out(st["force"]),
        hub_moment=M_out, body_force=F_body, thrust=float(st["thrust"]), aero_thrust=aero_T,
        thrust_coefficient=aero_T / (rho * model.rotor.area * OmR**2) if rho > 0 else 0.0,
        torque=float(st["torque"]), power=float(st["torque"]) * model.Omega, coning=st["coning"],
        a1=st["a1"], b1=st["b1"], mean_lag=st["mean_lag"], inflow=st["inflow"],
        advance_ratio=float(np.hypot(*model.frame.polar(fs.velocity)[:2]) / OmR),
        condition=fc, jacobian=J)


def _initial_guess(model: _Model, fc: FlightCondition, W: float) -> np.ndarray:
    """Blade-element-momentum collective, classical cyclic, attitude from the force balance."""
    p = model.p
    R, Om = model.rotor.R, model.Omega
    rho = max(p["air_density"], 1e-9)
    A = model.rotor.area
    CT = W / (rho * A * (Om * R) ** 2)
    sigma = model.rotor.N * p["chord"] / (math.pi * R)
    a = max(p["lift_curve_slope"], 1e-3)
    mu = fc.speed / (Om * R)
    lam_i = CT / (2.0 * math.sqrt(mu**2 + CT / 2.0)) if CT > 0 else 0.0
    lam = lam_i + fc.climb_rate / (Om * R)
    th75 = 6.0 * CT / (sigma * a) * (1.0 + 1.5 * mu**2) ** -1 + 1.5 * lam
    th0 = th75 - float(twist_at(p, np.array([0.75 * R]))[0])
    b1s = 2.0 * mu * (4.0 / 3.0 * th75 - lam) / (1.0 + 1.5 * mu**2)
    g = p["gravity"]
    mass = W / g
    drag = 0.5 * rho * fc.drag_area * (fc.speed**2 + fc.climb_rate**2)
    ax, _, az = (float(a) for a in fc.acceleration)
    pitch = p["shaft_tilt_forward"] - math.atan2(drag + mass * ax, W + mass * az)
    roll = -math.atan2(fc.speed * fc.turn_rate, g + az)   # a left turn (turn_rate > 0) banks left
    return np.array([th0, 0.0, b1s, pitch, roll])


# -- hover: the axisymmetric equilibrium ---------------------------------------------------
def hover_attitude(params: Mapping[str, Any]) -> tuple[float, float]:
    """(pitch, roll) that put the shaft vertical: gravity along the shaft, no disc-plane part.

    With the lateral tilt zero this is pitch = shaft_tilt_forward, roll = 0; in general the two
    angles are found by Newton's method on the disc-plane components of gravity in hub axes.
    """
    p = validate(params)
    frame = HubFrame(p["shaft_tilt_forward"], p["shaft_tilt_lateral"],
                     p["rotation_direction"] == "cw")
    x = np.array([p["shaft_tilt_forward"], 0.0])

    def disc_plane(a):
        up = attitude_matrix(a[0], a[1]).T @ np.array([0.0, 0.0, 1.0])   # world up in FLU
        return frame.polar(up)[:2]

    for _ in range(20):
        r = disc_plane(x)
        if np.max(np.abs(r)) < 1e-15:
            break
        J = np.empty((2, 2))
        for i in range(2):
            xp = x.copy()
            xp[i] += 1e-7
            J[:, i] = (disc_plane(xp) - r) / 1e-7
        x = x - np.linalg.solve(J, r)
    return float(x[0]), float(x[1])


def hover_trim(params: Mapping[str, Any], weight: float, *, guess: TrimResult | None = None,
               tol: float = 1e-11, max_iterations: int = 40) -> TrimResult:
    """Trim in hover directly on the equilibrium: collective, coning, mean lag and inflow at once.

    In hover with the shaft vertical every blade sees the same steady flow, so the periodic
    solution of `trim` is an equilibrium in the rotating frame: all blades at one (β0, ζ0) with
    zero rates, λs = λc = 0 and zero cyclic. Newton's method solves, with a finite-difference
    Jacobian of the compiled right-hand side,

        β̈ = 0,  ζ̈ = 0,  λ̇0 = 0 (unless the inflow is prescribed),
        thrust along the shaft (hub force, aerodynamic + blade inertia) = weight − N m_b g

    (the target of `trim` in hover). It agrees with `trim` (test_modes) and is about a
    thousand times faster, which is what a sweep over rotor speed needs. The attitude is
    `hover_attitude`. Raises ValueError when there is no air (nothing to trim) or when Newton's
    method does not converge.
    """
    model = _Model(params)
    p, rotor = model.p, model.rotor
    if p["air_density"] <= 0.0:
        raise ValueError("hover trim needs air: with air_density 0 there is no thrust to trim")
    N, Om, g = rotor.N, model.Omega, p["gravity"]
    W = float(weight)
    pitch, roll = hover_attitude(p)
    fc = FlightCondition(weight=W, attitude=(pitch, roll))
    fs = flight_state(fc, pitch, roll, g)
    T_req = W - model.blade_mass * g
    dynamic_inflow = p["inflow_model"] != "prescribed"

    def state_of(x):
        y = rotor.initial_state(0.0)
        y[:N], y[N:2 * N] = x[0], x[1]
        y[4 * N + 1] = x[2] if dynamic_inflow else p["inflow_ratio"]
        return y

    def evaluate(x):
        u = model.inputs((x[3], 0.0, 0.0), fs)
        y = state_of(x)
        if model._fast and rotor.use_kernel:
            dy, out, _ = rotor.fast_evaluate(y, rotor.input_vector(u))
            force, moment, aero = (out[K_O_F:K_O_F + 3], out[K_O_M:K_O_M + 3],
                                   out[K_O_FA:K_O_FA + 3])
        else:
            dy = rotor.derivatives(y, u)
            loads = rotor.hub_loads(y, u)
            force, moment, aero = loads.force, loads.moment, loads.aero_force
        r = np.array([dy[2 * N:3 * N].mean() / Om**2, dy[3 * N:4 * N].mean() / Om**2,
                      dy[4 * N + 1] / Om if dynamic_inflow else 0.0, (-force[2] - T_req) / W])
        return r, (y, u, np.array(force), np.array(moment), np.array(aero), dy)

    if guess is not None:
        N_g = guess.state.size // 4 - 1
        x = np.array([guess.coning, guess.mean_lag, float(guess.inflow[0]), guess.collective])
        x[0] = float(np.mean(guess.state[:N_g]))
    else:
        x = np.array([0.0, 0.0, 0.0, _initial_guess(model, fc, W)[0]])
        u0 = model.inputs((x[3], 0.0, 0.0), fs)
        y = state_of(x)
        y[4 * N + 1] = max(math.sqrt(max(W, 0.0) / (2.0 * p["air_density"] * rotor.area))
                           / (Om * rotor.R), 1e-3)
        y = model.advance(y, u0, 3 * model.steps_per_rev)   # flap and inflow settle within these
        x = np.array([y[:N].mean(), y[N:2 * N].mean(), y[4 * N + 1], x[3]])
    free = [0, 1, 2, 3] if dynamic_inflow else [0, 1, 3]
    r, info = evaluate(x)
    evaluations, iterations = 1, 0
    while np.max(np.abs(r)) > tol and iterations < max_iterations:
        iterations += 1
        J = np.empty((4, len(free)))
        for j, k in enumerate(free):
            xp = x.copy()
            h = 1e-7 * max(1.0, abs(x[k]))
            xp[k] += h
            J[:, j] = (evaluate(xp)[0] - r) / h
        evaluations += len(free)
        rows = [0, 1, 2, 3] if dynamic_inflow else [0, 1, 3]
        dx = np.linalg.lstsq(J[rows], -r[rows], rcond=None)[0]
        dx *= min(1.0, 0.05 / max(float(np.max(np.abs(dx))), 1e-300))   # at most 0.05 rad per step
        step = 1.0
        while True:
            xt = x.copy()
            xt[free] += step * dx
            rt, it = evaluate(xt)
            evaluations += 1
            if np.linalg.norm(rt) < np.linalg.norm(r) or step < 1e-3:
                break
            step *= 0.5
        x, r, info = xt, rt, it
    if not (np.all(np.isfinite(r)) and np.max(np.abs(r)) <= tol):
        raise ValueError(f"hover trim did not converge (residual {np.max(np.abs(r)):.2e})")
    y, u, force, moment, aero, _ = info
    F_body = model.frame.T.T @ (model.frame.M @ force)
    aero_out = model.frame.force_out(aero)
    OmR = Om * rotor.R
    torque = float(moment[2])
    return TrimResult(
        collective=float(x[3]), lateral_cyclic=0.0, longitudinal_cyclic=0.0, pitch=pitch,
        roll=roll, converged=True, residual=r, iterations=iterations, evaluations=evaluations,
        state=y, inputs=u, hub_force=model.frame.force_out(force),
        hub_moment=model.frame.moment_out(moment), body_force=F_body,
        thrust=float(-force[2]), aero_thrust=float(aero_out[2]),
        thrust_coefficient=float(aero_out[2]) / (p["air_density"] * rotor.area * OmR**2),
        torque=torque, power=torque * Om, coning=float(x[0]), a1=0.0, b1=0.0, mean_lag=float(x[1]),
        inflow=y[4 * N + 1:].copy(), advance_ratio=0.0, condition=fc, jacobian=None)
