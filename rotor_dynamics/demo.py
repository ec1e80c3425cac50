"""rotor-dynamics-demo: a UH-60A flight, recorded as a bag, evaluated offline, summarised.

    rotor-dynamics-demo [--output demo_output] [--force] [--duration-scale S] [--speed KT]
                        [--weight LB] [--set NAME=VALUE ...] [--quiet]

The flight (nominal 87 s; every phase length is multiplied by ``--duration-scale``):

    start-up hover 5 s (the blades settle from rest; not a test point) → hover 5 s → accelerate 24 s to ``--speed`` (120 kt) → cruise 5 s → pull-up 8 s (climb at up to
    15 % of the speed and level off again, at most 1.1 g) → level 25° banked turn 12 s (left;
    roll in and out over 20 % each) → decelerate 24 s → hover 4 s.

Speed, climb rate and turn rate are smooth (C¹) schedules; the world velocity and acceleration
follow analytically. The controls and the fuselage pitch and roll come from `core.trim` at the ends
and intermediate points of every manoeuvre (quasi-steady: the trim includes the instantaneous
acceleration) and are interpolated between them by monotone cubics; heading is the integral of the
turn rate. Everything else is derived from that trajectory, so the topics agree with each other:

- ``/odom`` (nav_msgs/Odometry, 50 Hz): orientation, body-frame (child frame) velocity Rᵀ v and
  angular rate from the attitude rates;
- ``/imu`` (sensor_msgs/Imu, 100 Hz, at the c.g.): specific force Rᵀ (a − g) per REP-145 (reads
  +9.8 m/s² up in hover), the same angular rate, the orientation;
- ``/accel`` (geometry_msgs/AccelStamped, 50 Hz): body acceleration Rᵀ a and angular acceleration;
- ``/controls`` (sensor_msgs/JointState, 50 Hz): collective, lateral_cyclic, longitudinal_cyclic
  (position and rate) and the ``rotor`` joint (azimuth, velocity 27 rad/s).

The input bag (sqlite3) is evaluated with ``config/uh60.yaml`` (plus ``--set`` overrides) by the
evaluator's own function, and ``demo_output/`` receives ``uh60_flight`` (input bag, sqlite3),
``uh60_rotor`` (output bag, mcap), ``uh60_rotor.csv``, ``uh60_rotor.png`` and ``summary.txt``.
Existing demo files are never overwritten without ``--force``.
"""
from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .core.trim import KNOT, POUND, FlightCondition, TrimResult, attitude_matrix, attitude_quaternion, trim

PROG = "rotor-dynamics-demo"
NS = 1_000_000_000
G = 9.80665
INPUT_NAME, OUTPUT_NAME = "uh60_flight", "uh60_rotor"
CSV_NAME, PNG_NAME, SUMMARY_NAME = "uh60_rotor.csv", "uh60_rotor.png", "summary.txt"
DEMO_FILES = (INPUT_NAME, OUTPUT_NAME, CSV_NAME, PNG_NAME, SUMMARY_NAME)
PULLUP_G = 0.10   # the built-in airfoil stalls at 12°: at 120 kt the UH-60 model has little margin
RATES = {"odom": 50.0, "imu": 100.0, "accel": 50.0, "controls": 50.0}


class DemoError(Exception):
    pass


# -- smooth schedules -------------------------------------------------------------------------
def _s(x):
    """Smoothstep 3x² − 2x³ clipped to [0, 1], its derivative and its integral from 0."""
    x = np.clip(x, 0.0, None)
    xc = np.minimum(x, 1.0)
    s = xc * xc * (3.0 - 2.0 * xc)
    ds = np.where(x < 1.0, 6.0 * xc * (1.0 - xc), 0.0)
    integ = xc**3 - 0.5 * xc**4 + np.maximum(x - 1.0, 0.0)
    return s, ds, integ


class Schedule:
    """x(t) = x0 + Σ Δx_j S((t − t_j)/T_j): value, rate and integral (all analytic)."""

    def __init__(self, x0: float = 0.0) -> None:
        self.x0 = x0
        self.ramps: list[tuple[float, float, float]] = []

    def ramp(self, t0: float, duration: float, delta: float) -> None:
        self.ramps.append((t0, duration, delta))

    def value(self, t):
        t = np.asarray(t, float)
        v, d, i = np.full_like(t, self.x0), np.zeros_like(t), self.x0 * t
        for t0, T, dx in self.ramps:
            s, ds, integ = _s((t - t0) / T)
            v = v + dx * s
            d = d + dx * ds / T
            i = i + dx * T * integ
        return v, d, i


@dataclass
class Phase:
    name: str
    start: float
    end: float


class Pchip:
    """Monotone piecewise-cubic interpolation (Fritsch-Carlson) with its derivative; held outside."""

    def __init__(self, x: np.ndarray, y: np.ndarray) -> None:
        self.x, self.y = np.asarray(x, float), np.asarray(y, float)
        h = np.diff(self.x)
        delta = np.diff(self.y) / h
        m = np.zeros_like(self.y)
        for k in range(1, len(self.x) - 1):
            if delta[k - 1] * delta[k] > 0:
                w1, w2 = 2 * h[k] + h[k - 1], h[k] + 2 * h[k - 1]
                m[k] = (w1 + w2) / (w1 / delta[k - 1] + w2 / delta[k])
        self.m = m

    def __call__(self, t):
        t = np.clip(np.asarray(t, float), self.x[0], self.x[-1])
        k = np.clip(np.searchsorted(self.x, t, side="right") - 1, 0, len(self.x) - 2)
        h = self.x[k + 1] - self.x[k]
        s = (t - self.x[k]) / h
        y0, y1, m0, m1 = self.y[k], self.y[k + 1], self.m[k], self.m[k + 1]
        h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
        val = h00 * y0 + h10 * h * m0 + h01 * y1 + h11 * h * m1
        d00, d10, d01, d11 = 6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1, -6 * s**2 + 6 * s, 3 * s**2 - 2 * s
        der = (d00 * y0 + d01 * y1) / h + d10 * m0 + d11 * m1
        return val, der


# -- the flight ----------------------------------------------------------------------------
class Flight:
    """The demo profile: schedules, trim knots, and the derived kinematics at any time."""

    def __init__(self, speed_kt: float = 120.0, scale: float = 1.0, bank_deg: float = 25.0) -> None:
        V = speed_kt * KNOT
        self.V = V
        d = {k: v * scale for k, v in dict(startup=5.0, hover=5.0, accelerate=24.0, cruise=5.0, pullup=8.0,
                                           turn=12.0, decelerate=24.0, final=4.0).items()}
        self.speed, self.climb, self.turn = Schedule(), Schedule(), Schedule()
        t = 0.0
        phases = []
        knots: list[float] = [0.0]

        def add(name, length):
            nonlocal t
            phases.append(Phase(name, t, t + length))
            t += length

        add("start-up", d["startup"])    # hover while the blades settle from rest (lag is lightly damped)
        add("hover", d["hover"])
        self.speed.ramp(t, d["accelerate"], V)
        knots += [t + f * d["accelerate"] for f in (0.0, 0.25, 0.5, 0.75, 1.0)]
        add("accelerate", d["accelerate"])
        add("cruise", d["cruise"])
        Tp = d["pullup"]
        vz = min(0.15 * V, PULLUP_G * G * 0.35 * Tp / 1.5)   # climb ≤ 15 % of V, peak ≤ 1 + PULLUP_G g
        self.climb.ramp(t, 0.35 * Tp, vz)
        self.climb.ramp(t + 0.65 * Tp, 0.35 * Tp, -vz)
        knots += [t + f * Tp for f in (0.0, 0.175, 0.35, 0.5, 0.65, 0.825, 1.0)]
        add("pull-up", Tp)
        Tt = d["turn"]
        rate = G * math.tan(math.radians(bank_deg)) / max(V, 1.0)
        self.turn.ramp(t, 0.2 * Tt, rate)
        self.turn.ramp(t + 0.8 * Tt, 0.2 * Tt, -rate)
        knots += [t + f * Tt for f in (0.0, 0.1, 0.2, 0.5, 0.8, 0.9, 1.0)]
        add("turn", Tt)
        self.speed.ramp(t, d["decelerate"], -V)
        knots += [t + f * d["decelerate"] for f in (0.0, 0.25, 0.5, 0.75, 1.0)]
        add("decelerate", d["decelerate"])
        add("hover", d["final"])
        knots.append(t)
        self.duration = t
        self.phases = phases
        self.knots = np.array(sorted(set(round(k, 9) for k in knots)))
        self.interp: dict[str, Pchip] = {}

    def condition(self, t: float, weight: float, drag_area: float) -> FlightCondition:
        V, Vd, _ = self.speed.value(t)
        Vz, Vzd, _ = self.climb.value(t)
        r, _, _ = self.turn.value(t)
        return FlightCondition(speed=float(V), climb_rate=float(Vz), weight=weight, turn_rate=float(r),
                               drag_area=drag_area, acceleration=(float(Vd), 0.0, float(Vzd)))

    def trim_knots(self, params: dict, weight: float, drag_area: float, log=None) -> list[TrimResult]:
        results: list[TrimResult] = []
        cache: dict[tuple, TrimResult] = {}
        prev = None
        for t in self.knots:
            fc = self.condition(t, weight, drag_area)
            key = tuple(round(x, 6) for x in (fc.speed, fc.climb_rate, fc.turn_rate, *fc.acceleration))
            if key not in cache:
                res = trim(params, fc, guess=prev)
                if not res.converged:
                    res2 = trim(params, fc)   # from scratch
                    res = res2 if np.linalg.norm(res2.residual) < np.linalg.norm(res.residual) else res
                cache[key] = res
                if log:
                    log(f"  trim t={t:6.2f} s  V={fc.speed / KNOT:5.1f} kt  climb={fc.climb_rate:5.2f} m/s  "
                        f"turn={math.degrees(fc.turn_rate):5.2f} deg/s  accel={fc.acceleration[0]:+5.2f},{fc.acceleration[2]:+5.2f}"
                        f" m/s²  → θ0={math.degrees(res.collective):5.2f} A1s={math.degrees(res.lateral_cyclic):+5.2f} "
                        f"B1s={math.degrees(res.longitudinal_cyclic):+5.2f} pitch={math.degrees(res.pitch):+5.2f} "
                        f"roll={math.degrees(res.roll):+6.2f} deg{'' if res.converged else '  (NOT CONVERGED)'}")
            results.append(cache[key])
            prev = cache[key] if cache[key].converged else prev
        for name, attr in (("collective", "collective"), ("lateral_cyclic", "lateral_cyclic"),
                           ("longitudinal_cyclic", "longitudinal_cyclic"), ("pitch", "pitch"), ("roll", "roll")):
            self.interp[name] = Pchip(self.knots, np.array([getattr(r, attr) for r in results]))
        return results

    # kinematics at times t (arrays)
    def kinematics(self, t: np.ndarray) -> dict[str, np.ndarray]:
        V, Vd, _ = self.speed.value(t)
        Vz, Vzd, _ = self.climb.value(t)
        r, rd, chi = self.turn.value(t)
        pitch, pitch_d = self.interp["pitch"](t)
        roll, roll_d = self.interp["roll"](t)
        c, s = np.cos(chi), np.sin(chi)
        v_w = np.stack([V * c, V * s, Vz], axis=1)
        a_w = np.stack([Vd * c - V * r * s, Vd * s + V * r * c, Vzd], axis=1)
        n = len(t)
        R = np.empty((n, 3, 3))
        w_b = np.empty((n, 3))
        wd_b = np.empty((n, 3))
        q = np.empty((n, 4))
        for i in range(n):
            R[i] = attitude_matrix(pitch[i], roll[i], chi[i])
            q[i] = attitude_quaternion(pitch[i], roll[i], chi[i])
            w_b[i] = self._body_rates(pitch[i], roll[i], pitch_d[i], roll_d[i], r[i])
        # angular acceleration by a central difference of the (smooth) body rates
        h = 1e-3
        tp, tm = t + h, t - h
        for i, (a, b) in enumerate(zip(tp, tm)):
            wa = self._rates_at(a)
            wb = self._rates_at(b)
            wd_b[i] = (wa - wb) / (2 * h)
        g_w = np.array([0.0, 0.0, -G])
        v_b = np.einsum("nji,nj->ni", R, v_w)
        a_b = np.einsum("nji,nj->ni", R, a_w)
        f_b = np.einsum("nji,nj->ni", R, a_w - g_w)
        return dict(R=R, q=q, v_w=v_w, a_w=a_w, v_b=v_b, a_b=a_b, f_b=f_b, w_b=w_b, wd_b=wd_b)

    @staticmethod
    def _body_rates(pitch, roll, pitch_d, roll_d, yaw_d) -> np.ndarray:
        # R = Rz(χ) Ry(−θ) Rx(φ):  ω_b = Rxᵀ Ryᵀ (0, 0, χ̇) + Rxᵀ (0, −θ̇, 0) + (φ̇, 0, 0)
        cy, sy = math.cos(-pitch), math.sin(-pitch)
        cx, sx = math.cos(roll), math.sin(roll)
        Ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
        Rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
        return Rx.T @ (Ry.T @ np.array([0.0, 0.0, yaw_d])) + Rx.T @ np.array([0.0, -pitch_d, 0.0]) + np.array([roll_d, 0.0, 0.0])

    def _rates_at(self, t: float) -> np.ndarray:
        p, pd = self.interp["pitch"](t)
        r_, rd_ = self.interp["roll"](t)
        yr, _, _ = self.turn.value(np.array([t]))
        return self._body_rates(float(p), float(r_), float(pd), float(rd_), float(yr[0]))

    def controls(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pos, vel = [], []
        for name in ("collective", "lateral_cyclic", "longitudinal_cyclic"):
            v, d = self.interp[name](t)
            pos.append(v)
            vel.append(d)
        return np.stack(pos, axis=1), np.stack(vel, axis=1)


# -- the input bag ----------------------------------------------------------------------------
def write_flight_bag(path: Path, flight: Flight, omega: float, storage: str = "sqlite3", t0_ns: int = 1_700_000_000 * NS) -> dict[str, int]:
    """Write the demo's input topics; returns message counts. `path` must not exist."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    V3, Quat, Point = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"], T["geometry_msgs/msg/Point"]
    Pose, PoseCov = T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/PoseWithCovariance"]
    Twist, TwistCov = T["geometry_msgs/msg/Twist"], T["geometry_msgs/msg/TwistWithCovariance"]
    Odometry, Imu = T["nav_msgs/msg/Odometry"], T["sensor_msgs/msg/Imu"]
    Accel, AccelStamped = T["geometry_msgs/msg/Accel"], T["geometry_msgs/msg/AccelStamped"]
    JointState = T["sensor_msgs/msg/JointState"]
    cov6, cov3 = np.zeros(36, dtype=np.float64), np.zeros(9, dtype=np.float64)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    counts = {}

    def header(t_ns, frame):
        sec, nsec = divmod(int(t_ns), NS)
        return Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=frame)

    def v3(v):
        return V3(x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def quat(q):
        return Quat(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))

    records = []   # (t_ns, conn key, bytes)
    for kind, rate in RATES.items():
        n = int(math.floor(flight.duration * rate + 1e-9)) + 1
        times = np.arange(n) / rate
        stamps = t0_ns + np.round(times * NS).astype(np.int64)
        counts[kind] = n
        if kind == "controls":
            pos, vel = flight.controls(times)
            for i in range(n):
                psi = (omega * times[i]) % (2.0 * math.pi)
                msg = JointState(header=header(stamps[i], ""),
                                 name=["collective", "lateral_cyclic", "longitudinal_cyclic", "rotor"],
                                 position=np.array([*pos[i], psi], dtype=np.float64),
                                 velocity=np.array([*vel[i], omega], dtype=np.float64),
                                 effort=np.zeros(0, dtype=np.float64))
                records.append((int(stamps[i]), kind, ts.serialize_cdr(msg, "sensor_msgs/msg/JointState")))
            continue
        k = flight.kinematics(times)
        if kind == "odom":
            pos_w = np.zeros((n, 3))
            pos_w[1:] = np.cumsum(0.5 * (k["v_w"][1:] + k["v_w"][:-1]) / rate, axis=0)
            pos_w[:, 2] += 100.0
            for i in range(n):
                msg = Odometry(header=header(stamps[i], "odom"), child_frame_id="base_link",
                               pose=PoseCov(pose=Pose(position=Point(x=float(pos_w[i, 0]), y=float(pos_w[i, 1]), z=float(pos_w[i, 2])),
                                                      orientation=quat(k["q"][i])), covariance=cov6),
                               twist=TwistCov(twist=Twist(linear=v3(k["v_b"][i]), angular=v3(k["w_b"][i])), covariance=cov6))
                records.append((int(stamps[i]), kind, ts.serialize_cdr(msg, "nav_msgs/msg/Odometry")))
        elif kind == "imu":
            for i in range(n):
                msg = Imu(header=header(stamps[i], "base_link"), orientation=quat(k["q"][i]), orientation_covariance=cov3,
                          angular_velocity=v3(k["w_b"][i]), angular_velocity_covariance=cov3,
                          linear_acceleration=v3(k["f_b"][i]), linear_acceleration_covariance=cov3)
                records.append((int(stamps[i]), kind, ts.serialize_cdr(msg, "sensor_msgs/msg/Imu")))
        else:
            for i in range(n):
                msg = AccelStamped(header=header(stamps[i], "base_link"),
                                   accel=Accel(linear=v3(k["a_b"][i]), angular=v3(k["wd_b"][i])))
                records.append((int(stamps[i]), kind, ts.serialize_cdr(msg, "geometry_msgs/msg/AccelStamped")))
    records.sort(key=lambda r: (r[0], r[1]))
    types = {"odom": "nav_msgs/msg/Odometry", "imu": "sensor_msgs/msg/Imu", "accel": "geometry_msgs/msg/AccelStamped",
             "controls": "sensor_msgs/msg/JointState"}
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        conns = {kind: writer.add_connection(f"/{kind}", types[kind], typestore=ts) for kind in types}
        for t_ns, kind, raw in records:
            writer.write(conns[kind], t_ns, raw)
    return counts


# -- summary -------------------------------------------------------------------------------
def phase_summary(flight: Flight, columns: Sequence[str], table: np.ndarray, num_blades: int, t0_ns: int) -> list[dict[str, Any]]:
    """Per-phase means: speed, coning, a1, b1 (shaft), flapback a1 + B1s, lag, thrust, torque, power."""
    col = {c: i for i, c in enumerate(columns)}
    t = (table[:, col["stamp_ns"]] - t0_ns) / NS
    N = num_blades
    psi1 = table[:, col["rotor_azimuth"]]
    psi = psi1[:, None] + 2.0 * math.pi * np.arange(N)[None, :] / N
    beta = np.stack([table[:, col[f"blade_{k}_flap"]] for k in range(1, N + 1)], axis=1)
    zeta = np.stack([table[:, col[f"blade_{k}_lag"]] for k in range(1, N + 1)], axis=1)
    ctl, _ = flight.controls(t)
    V, _, _ = flight.speed.value(t)
    rows = []
    for ph in flight.phases:
        m = (t >= ph.start) & (t <= ph.end)
        if not m.any():
            continue
        a1 = float(-2.0 * np.mean(beta[m] * np.cos(psi[m])))
        b1 = float(-2.0 * np.mean(beta[m] * np.sin(psi[m])))
        rows.append(dict(phase=ph.name, start=ph.start, end=ph.end, speed_kt=float(np.mean(V[m])) / KNOT,
                         coning=float(np.mean(beta[m])), a1=a1, b1=b1, flapback=a1 + float(np.mean(ctl[m, 2])),
                         lag=float(np.mean(zeta[m])), thrust=float(np.mean(table[m, col["thrust"]])),
                         torque=float(np.mean(table[m, col["torque"]])), power=float(np.mean(table[m, col["power"]])),
                         samples=int(m.sum())))
    return rows


def format_summary(rows: list[dict[str, Any]], weight: float, hub_weight: float) -> str:
    deg = 180.0 / math.pi
    head = (f"{'phase':<11}{'time s':>12}{'V kt':>7}{'coning':>8}{'a1':>7}{'b1':>7}{'a1+B1s':>8}{'lag':>7}"
            f"{'thrust kN':>11}{'T/W':>6}{'torque kN·m':>13}{'power kW':>10}")
    lines = [f"UH-60A main rotor, weight {weight / 1e3:.1f} kN ({weight / POUND:,.0f} lb); angles in deg, "
             "a1/b1 relative to the shaft, a1+B1s relative to the no-feathering plane (flapback);",
             f"thrust is the hub load along the shaft (the aircraft less its blades weighs {hub_weight / 1e3:.1f} kN)",
             head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['phase']:<11}{r['start']:>5.1f}-{r['end']:<6.1f}{r['speed_kt']:>7.1f}{r['coning'] * deg:>8.2f}"
                     f"{r['a1'] * deg:>7.2f}{r['b1'] * deg:>7.2f}{r['flapback'] * deg:>8.2f}{r['lag'] * deg:>7.2f}"
                     f"{r['thrust'] / 1e3:>11.1f}{r['thrust'] / hub_weight:>6.2f}{r['torque'] / 1e3:>13.1f}{r['power'] / 1e3:>10.0f}")
    return "\n".join(lines)


# -- main --------------------------------------------------------------------------------
def run(output: Path, *, force: bool = False, scale: float = 1.0, speed_kt: float = 120.0,
        weight_lb: float = 16_000.0, drag_area: float = 2.3, overrides: dict | None = None,
        quiet: bool = False, log=print) -> dict[str, Any]:
    from .config import load_parameters
    from .core.rotor import Rotor
    from .evaluate import Progress, evaluate_bags

    if quiet:
        log = (lambda *_a, **_k: None)
    output = Path(output)
    existing = [output / n for n in DEMO_FILES if os.path.lexists(output / n)]
    if existing and not force:
        raise DemoError(f"{output} already holds demo results ({', '.join(p.name for p in existing)}); "
                        "use --force to replace them or --output to choose another directory")
    params = load_parameters(["uh60"], overrides or {})
    weight = weight_lb * POUND
    omega = params["rotor_speed"]
    flight = Flight(speed_kt, scale)
    t_start = time.monotonic()
    log(f"{PROG}: trimming the UH-60A at {len(flight.knots)} points of a {flight.duration:.1f} s flight ...")
    flight.trim_knots(params, weight, drag_area, log=log)
    t_trim = time.monotonic() - t_start
    output.mkdir(parents=True, exist_ok=True)
    for p in existing:   # --force: replace only the demo's own files
        shutil.rmtree(p) if p.is_dir() and not p.is_symlink() else p.unlink()
    staging = Path(tempfile.mkdtemp(prefix=".demo-input-", dir=output))
    try:
        tmp_bag = staging / INPUT_NAME
        counts = write_flight_bag(tmp_bag, flight, omega, storage="sqlite3")
        os.rename(tmp_bag, output / INPUT_NAME)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    log(f"{PROG}: wrote {output / INPUT_NAME} (sqlite3; " + ", ".join(f"/{k} {v}" for k, v in counts.items()) + ")")
    log(f"{PROG}: evaluating with config/uh60.yaml ...")
    t_eval = time.monotonic()
    t0_ns = 1_700_000_000 * NS
    summary = evaluate_bags([output / INPUT_NAME], output / OUTPUT_NAME, params, storage="mcap",
                            csv=output / CSV_NAME, plot=output / PNG_NAME,
                            progress=Progress(enabled=None if not quiet else False),
                            plot_title=f"UH-60A demo flight: hover, {speed_kt:.0f} kt, pull-up, 25° turn, deceleration "
                                       f"({weight_lb:,.0f} lb, config/uh60.yaml)",
                            plot_phases=[(p.start, p.end, p.name) for p in flight.phases])
    t_eval = time.monotonic() - t_eval
    N = params["num_blades"]
    rows = phase_summary(flight, summary.columns, summary.table, N, t0_ns)
    blade_mass = N * Rotor(params).props.total_mass
    text = format_summary(rows, weight, weight - blade_mass * params["gravity"])
    (output / SUMMARY_NAME).write_text(text + "\n")
    log(summary.line(str(output / OUTPUT_NAME)))
    print(text)
    log(f"{PROG}: trim {t_trim:.1f} s, evaluation {t_eval:.1f} s for {flight.duration:.1f} s of flight; "
        f"results in {output}/ ({', '.join(DEMO_FILES)})")
    return dict(rows=rows, summary=summary, flight=flight, weight=weight, hub_weight=weight - blade_mass * params["gravity"])


def main(argv: Sequence[str] | None = None) -> int:
    from .core.schema import ParameterError
    from .evaluate import EvalError, parse_set

    ap = argparse.ArgumentParser(prog=PROG, description="Generate a UH-60A flight bag, evaluate it offline and "
                                 "summarise the rotor's response.")
    ap.add_argument("--output", default="demo_output", help="directory for the results (default demo_output)")
    ap.add_argument("--force", action="store_true", help="replace earlier demo results in the output directory")
    ap.add_argument("--duration-scale", type=float, default=1.0, metavar="S",
                    help="multiply every phase length by S (default 1: 87 s of flight); shorter phases mean "
                         "harder accelerations")
    ap.add_argument("--speed", type=float, default=120.0, metavar="KT", help="cruise speed in knots (default 120)")
    ap.add_argument("--weight", type=float, default=16_000.0, metavar="LB", help="gross weight in lb (default 16000)")
    ap.add_argument("--drag-area", type=float, default=2.3, metavar="M2",
                    help="fuselage equivalent flat-plate area in m² (default 2.3)")
    ap.add_argument("--set", action="append", default=[], dest="overrides", metavar="NAME=VALUE",
                    help="override a uh60.yaml parameter for trim and evaluation (e.g. azimuth_step=0.17)")
    ap.add_argument("--quiet", action="store_true", help="print only the summary table")
    args = ap.parse_args(argv)
    if not (0.05 <= args.duration_scale <= 10.0):
        ap.error("--duration-scale must be between 0.05 and 10")
    if not (10.0 <= args.speed <= 170.0):
        ap.error("--speed must be between 10 and 170 kt")
    try:
        run(Path(args.output), force=args.force, scale=args.duration_scale, speed_kt=args.speed,
            weight_lb=args.weight, drag_area=args.drag_area, overrides=parse_set(args.overrides), quiet=args.quiet)
    except (DemoError, EvalError) as exc:
        sys.stderr.write(f"{PROG}: error: {exc}\n")
        return 1
    except ParameterError as exc:
        sys.stderr.write(f"{PROG}: error: invalid parameter: {exc}\n")
        return 1
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
