"""The one input-to-step pipeline shared by the rclpy node and the offline bag evaluator.

Adapters hand it plain numbers (no ROS types): `add_odometry`, `add_imu`, `add_controls`,
`add_accel`, each with the message's header stamp in integer nanoseconds, then call
`advance(t_ns)` for every output instant. Physics time is the header stamp (measurement time),
never the receive time, so a bag and a live run of the same messages give the same numbers.

Causality and determinism: `advance(t)` uses only samples stamped at or before t, interpolated
linearly between samples and held after the last one (rates held at the slope of the last
interval). Samples stamped later stay queued for the next call. The core is integrated from the
previous output time to t in n equal RK4 steps, n = ceil(Δt / (azimuth_step/Ω)), so every step
is at most one azimuth step and the last lands exactly on t.

Bad input never poisons the state: a sample with a NaN/Inf field is refused (counted, reported),
a stamp more than `MAX_REWIND` before the last output restarts the time base (a bag restarting),
a gap longer than `MAX_CATCHUP` is skipped without integrating (the state is held), and a
non-finite or unphysical state resets the blades to equilibrium and reports an error.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from .core.dynamics import Motion
from .core.rotor import HubLoads, Rotor, RotorInputs
from .core.schema import BY_NAME, validate
from .frames import HubFrame, quat_to_matrix, specific_force_at_cg

NS = 1_000_000_000
MAX_REWIND_NS = 1_000_000          # 1 ms backwards = a new time base
MAX_CATCHUP_NS = 2 * NS            # longer gaps are skipped, not integrated
MAX_ANGLE = math.radians(100.0)    # |β|, |ζ| beyond this is not a rigid articulated blade any more
MAX_RATE = 500.0                   # rad/s
CONTROL_JOINTS = ("collective", "lateral_cyclic", "longitudinal_cyclic")
ROTOR_JOINT = "rotor"


class Signal:
    """A time series of vector samples (stamp ns, value) with causal linear interpolation."""

    def __init__(self, maxlen: int = 64) -> None:
        self.samples: deque[tuple[int, np.ndarray]] = deque(maxlen=maxlen)

    def add(self, t_ns: int, value: np.ndarray) -> None:
        if self.samples and t_ns <= self.samples[-1][0]:
            # out of order or duplicate: keep the buffer sorted, replace equal stamps
            items = [s for s in self.samples if s[0] != t_ns] + [(t_ns, value)]
            items.sort(key=lambda s: s[0])
            self.samples.clear()
            self.samples.extend(items)
        else:
            self.samples.append((t_ns, value))

    def clear(self) -> None:
        self.samples.clear()

    def latest_stamp(self, limit_ns: int) -> int | None:
        best = None
        for t, _ in self.samples:
            if t <= limit_ns:
                best = t
        return best

    def sample(self, t_ns: float, limit_ns: int) -> tuple[np.ndarray, np.ndarray] | None:
        """(value, slope per second) at t from samples stamped <= limit_ns, or None if none."""
        usable = [s for s in self.samples if s[0] <= limit_ns]
        if not usable:
            return None
        if len(usable) == 1:
            return usable[0][1], np.zeros_like(usable[0][1])
        for (t0, v0), (t1, v1) in zip(usable, usable[1:]):
            if t_ns < t1:
                slope = (v1 - v0) / ((t1 - t0) / NS)
                if t_ns <= t0:
                    return v0, slope
                return v0 + slope * ((t_ns - t0) / NS), slope
        (t0, v0), (t1, v1) = usable[-2], usable[-1]
        return v1, (v1 - v0) / ((t1 - t0) / NS)


@dataclass
class Output:
    """One published sample."""

    stamp_ns: int
    force: np.ndarray          # published hub frame (x fwd, y left, z up), N
    moment: np.ndarray         # N·m, about the hub centre
    names: list[str]
    positions: np.ndarray
    velocities: np.ndarray
    thrust: float
    torque: float
    power: float
    inflow: np.ndarray         # λ0, λs, λc
    coning: float
    health: dict[str, Any] = field(default_factory=dict)


@dataclass
class Health:
    dropped: dict[str, int] = field(default_factory=lambda: {"odom": 0, "imu": 0, "controls": 0, "accel": 0})
    resets: int = 0
    time_jumps: int = 0
    last_error: str = ""
    unknown_joints: set[str] = field(default_factory=set)
    steps: int = 0


def _finite(*arrays) -> bool:
    return all(np.all(np.isfinite(np.asarray(a, float))) for a in arrays)


class Pipeline:
    """Inputs in, rotor states and hub loads out; see the module docstring."""

    def __init__(self, params: Mapping[str, Any] | None = None) -> None:
        self.params = validate(params or {})
        self.health = Health()
        self.odom_pose = Signal()      # quaternion (x, y, z, w)
        self.odom_twist = Signal()     # v (3), ω (3) in the base frame
        self.imu = Signal()            # f (3), ω (3)
        self.accel = Signal()          # a (3), ω̇ (3)
        self.controls = Signal()       # θ0, A1s, B1s, θ̇0, Ȧ1s, Ḃ1s (last known values)
        self.rotor_speed = Signal()    # Ω
        self._control_state = np.zeros(6)
        self._control_has_rate = np.zeros(3, bool)
        self._build(self.params, restart=True)
        self.t_ns: int | None = None

    # -- parameters ---------------------------------------------------------------------
    def _build(self, p: dict, restart: bool) -> None:
        old = getattr(self, "rotor", None)
        self.rotor = Rotor(p)
        self.frame = HubFrame(p["shaft_tilt_forward"], p["shaft_tilt_lateral"], p["rotation_direction"] == "cw")
        self.rotor.hub_offset = self.frame.polar(p["hub_position"])
        self.imu_position = np.asarray(p["imu_position"], float)
        if restart or old is None:
            self.y = self.rotor.initial_state()
        # otherwise the state vector keeps its meaning and shape: keep it

    def set_parameters(self, changes: Mapping[str, Any]) -> None:
        """Validate and apply; raises ParameterError (nothing changed) on a bad value."""
        new = validate(changes, self.params)
        restart = any(BY_NAME[k].restart and new[k] != self.params[k] for k in changes)
        self._build(new, restart)
        self.params = new

    # -- inputs (return False when refused) ------------------------------------------------
    def add_odometry(self, t_ns: int, orientation, linear, angular) -> bool:
        if not _finite(orientation, linear, angular) or np.linalg.norm(orientation) < 1e-9:
            self.health.dropped["odom"] += 1
            return False
        self._maybe_rewind(t_ns)
        self.odom_pose.add(t_ns, np.asarray(orientation, float))
        self.odom_twist.add(t_ns, np.concatenate([linear, angular]).astype(float))
        return True

    def add_imu(self, t_ns: int, angular, linear_acceleration) -> bool:
        if not _finite(angular, linear_acceleration):
            self.health.dropped["imu"] += 1
            return False
        self._maybe_rewind(t_ns)
        self.imu.add(t_ns, np.concatenate([linear_acceleration, angular]).astype(float))
        return True

    def add_accel(self, t_ns: int, linear, angular) -> bool:
        if not _finite(linear, angular):
            self.health.dropped["accel"] += 1
            return False
        self._maybe_rewind(t_ns)
        self.accel.add(t_ns, np.concatenate([linear, angular]).astype(float))
        return True

    def add_controls(self, t_ns: int, names: Sequence[str], positions: Sequence[float],
                     velocities: Sequence[float]) -> list[str]:
        """Returns the joint names not recognised (ignored). A non-finite value drops the message."""
        pos = list(positions)
        vel = list(velocities)
        if not _finite(pos) or not _finite(vel) or (vel and len(vel) != len(names)) or len(pos) not in (0, len(names)):
            self.health.dropped["controls"] += 1
            return []
        self._maybe_rewind(t_ns)
        unknown = []
        state = self._control_state.copy()
        has_rate = self._control_has_rate.copy()
        omega = None
        for k, name in enumerate(names):
            if name in CONTROL_JOINTS:
                i = CONTROL_JOINTS.index(name)
                if pos:
                    state[i] = pos[k]
                if vel:
                    state[3 + i] = vel[k]
                    has_rate[i] = True
            elif name == ROTOR_JOINT:
                if vel:
                    omega = vel[k]
            else:
                unknown.append(name)
        self._control_state, self._control_has_rate = state, has_rate
        self.controls.add(t_ns, state.copy())
        if omega is not None:
            self.rotor_speed.add(t_ns, np.array([float(omega)]))
        self.health.unknown_joints.update(unknown)
        return unknown

    def _maybe_rewind(self, t_ns: int) -> None:
        if self.t_ns is not None and t_ns < self.t_ns - MAX_REWIND_NS:
            self.restart_time()

    def restart_time(self) -> None:
        """A new time base (bag restarted, clock reset): forget inputs, keep the blade states."""
        for s in (self.odom_pose, self.odom_twist, self.imu, self.accel, self.controls, self.rotor_speed):
            s.clear()
        self.t_ns = None
        self.health.time_jumps += 1

    # -- input assembly at one instant ------------------------------------------------------
    def inputs_at(self, t_ns: float, limit_ns: int) -> RotorInputs:
        p = self.params
        F = self.frame
        g_world = np.array([0.0, 0.0, -p["gravity"]])
        pose = self.odom_pose.sample(t_ns, limit_ns)
        twist = self.odom_twist.sample(t_ns, limit_ns)
        imu = self.imu.sample(t_ns, limit_ns)
        acc = self.accel.sample(t_ns, limit_ns)
        R = quat_to_matrix(pose[0]) if pose is not None else np.eye(3)
        g_base = R.T @ g_world
        v = twist[0][:3] if twist is not None else np.zeros(3)
        if twist is not None:
            w, wdot_diff, vdot = twist[0][3:], twist[1][3:], twist[1][:3]
        elif imu is not None:
            w, wdot_diff, vdot = imu[0][3:], imu[1][3:], np.zeros(3)
        else:
            w, wdot_diff, vdot = np.zeros(3), np.zeros(3), np.zeros(3)
        wdot = acc[0][3:] if acc is not None else wdot_diff
        # a − g at the c.g. in the base frame: IMU (REP-145) first, then accel, then odometry.
        if imu is not None:
            f = specific_force_at_cg(imu[0][:3], w, wdot, self.imu_position)
            a_minus_g = f if p["imu_includes_gravity"] else f - g_base
        elif acc is not None:
            a_minus_g = acc[0][:3] - g_base
        else:
            a_minus_g = vdot + np.cross(w, v) - g_base   # eq. 28: a_o = ∂v/∂t + ω × v
        ctl = self.controls.sample(t_ns, limit_ns)
        cs = ctl[0] if ctl is not None else self._control_state_default()
        rates = np.where(self._control_has_rate, cs[3:], ctl[1][:3] if ctl is not None else 0.0)
        om = self.rotor_speed.sample(t_ns, limit_ns)
        Om, Omd = (float(om[0][0]), float(om[1][0])) if om is not None else (p["rotor_speed"], 0.0)
        motion = Motion(velocity=F.polar(v), acceleration=F.polar(a_minus_g), omega=F.axial(w),
                        omega_dot=F.axial(wdot), gravity=np.zeros(3))
        return RotorInputs(motion=motion, rotor_speed=Om, rotor_accel=Omd, collective=float(cs[0]),
                           lateral_cyclic=F.lateral_cyclic(float(cs[1])), longitudinal_cyclic=float(cs[2]),
                           control_rates=np.array([rates[0], F.lateral_cyclic(rates[1]), rates[2]]))

    def _control_state_default(self) -> np.ndarray:
        return self._control_state * 0.0

    def input_ages(self, t_ns: int) -> dict[str, float | None]:
        out = {}
        for name, sig in (("odom", self.odom_twist), ("imu", self.imu), ("controls", self.controls), ("accel", self.accel)):
            last = sig.latest_stamp(t_ns)
            out[name] = None if last is None else (t_ns - last) / NS
        return out

    # -- stepping --------------------------------------------------------------------------
    def advance(self, t_ns: int) -> Output:
        """Integrate to t_ns and return the output sample stamped t_ns."""
        t_ns = int(t_ns)
        if self.t_ns is None or t_ns < self.t_ns - MAX_REWIND_NS:
            if self.t_ns is not None:
                self.restart_time()
            self.t_ns = t_ns
        elif t_ns - self.t_ns > MAX_CATCHUP_NS:
            self.health.time_jumps += 1
            self.t_ns = t_ns
        rotor = self.rotor
        t0 = self.t_ns
        if t_ns > t0:
            u0 = self.inputs_at(t0, t_ns)
            dt_nom = rotor.time_step(u0.rotor_speed)
            span = (t_ns - t0) / NS
            n = max(1, math.ceil(span / dt_nom - 1e-9))
            dt = span / n
            y = self.y
            for k in range(n):
                ts = t0 / NS + k * dt
                y = rotor.step(y, ts, dt, lambda tt: self.inputs_at(tt * NS, t_ns))
            self.health.steps += n
            self.y = self._checked(y)
        self.t_ns = t_ns
        u = self.inputs_at(t_ns, t_ns)
        ev = rotor.evaluate(self.y, u)
        loads = rotor.hub_loads(self.y, u, ev)
        return self._output(t_ns, u, ev, loads)

    def _checked(self, y: np.ndarray) -> np.ndarray:
        N = self.rotor.N
        bad = None
        if not np.all(np.isfinite(y)):
            bad = "non-finite rotor state"
        elif np.max(np.abs(y[:2 * N])) > MAX_ANGLE:
            bad = f"flap or lag angle beyond {math.degrees(MAX_ANGLE):.0f} deg"
        elif np.max(np.abs(y[2 * N:4 * N])) > MAX_RATE:
            bad = f"flap or lag rate beyond {MAX_RATE:g} rad/s"
        if bad is None:
            return y
        self.health.resets += 1
        self.health.last_error = bad + ": blades reset to equilibrium"
        fresh = self.rotor.initial_state(azimuth=float(y[4 * N]) if np.isfinite(y[4 * N]) else 0.0)
        return fresh

    def _output(self, t_ns: int, u: RotorInputs, ev, loads: HubLoads) -> Output:
        rotor, F = self.rotor, self.frame
        beta, zeta, beta_d, zeta_d, psi, lam = rotor.split(self.y)
        names, pos, vel = [], [], []
        for k in range(rotor.N):
            names += [f"blade_{k + 1}_flap", f"blade_{k + 1}_lag", f"blade_{k + 1}_pitch"]
            pos += [beta[k], zeta[k], ev.pitch[k]]
            vel += [beta_d[k], zeta_d[k], ev.pitch_rate[k]]
        names.append("rotor")
        pos.append(float(psi) % (2.0 * math.pi))
        vel.append(u.rotor_speed)
        return Output(stamp_ns=t_ns, force=F.force_out(loads.force), moment=F.moment_out(loads.moment),
                      names=names, positions=np.array(pos), velocities=np.array(vel),
                      thrust=loads.thrust, torque=loads.torque, power=loads.power, inflow=lam.copy(),
                      coning=float(np.mean(beta)))
