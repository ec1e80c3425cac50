"""rotor-dynamics-demo: two UH-60A flights, recorded as bags, evaluated offline, summarised.

    rotor-dynamics-demo [--output demo_output] [--force] [--duration-scale S] [--speed KT]
                        [--wind KT] [--weight LB] [--drag-area M2] [--set NAME=VALUE ...]
                        [--quiet]

The main flight, ``uh60_flight`` (nominal 115 s; every phase length is multiplied by
``--duration-scale``), c.g. 60 m over flat ground (z = 0) until the approach:

    start-up hover 5 s (the blades settle from rest; not a test point) → hover 5 s → accelerate
    24 s to ``--speed`` (120 kt) → cruise 5 s → wind-in 6 s (a wind from the right of the course
    rises to ``--wind``, 20 kt; the aircraft crabs into it and holds its track and airspeed) →
    crosswind 8 s → wind-out 6 s → pull-up 8 s (climb at up to 15 % of the speed and level off
    again, at most 1.1 g) → level 25° banked turn 12 s (left; roll in and out over 20 % each) →
    approach 30 s (decelerating descent to a hover with the hub at z/R = 0.7) → hover-IGE 6 s.

The engine failure, ``uh60_autorotation`` (40 s, not scaled), at 1000 m: powered cruise at
``--speed`` (start-up 4 s, cruise 2 s; drive torque = the cruise trim's torque) → failure 1 s
(drive torque 0, controls held: the pilot's delay) → entry 3 s (collective down, descent
builds) → recovery 10 s → autorotation 20 s, at the descent where the trimmed torque is zero
(`autorotation_descent`), evaluated with ``rotor_speed_mode: free``.

Airspeed, climb rate, turn rate and wind are smooth (C¹) schedules; the world velocity and
acceleration follow analytically (the ground velocity is the air-relative velocity along the
heading plus the wind). The controls and the fuselage pitch and roll come from `core.trim` (air-
relative; in ground effect at the knot's height) at the ends and intermediate points of every
manoeuvre (quasi-steady: the trim includes the instantaneous acceleration) and are interpolated
between them by monotone cubics; heading is the integral of the turn rate plus the crab.
Everything else is derived from that trajectory, so the topics agree with each other:

- ``/odom`` (nav_msgs/Odometry, 50 Hz): position (height over the ground), orientation,
  body-frame (child frame) velocity Rᵀ v and angular rate from the attitude rates;
- ``/imu`` (sensor_msgs/Imu, 100 Hz, at the c.g.): specific force Rᵀ (a − g) per REP-145 (reads
  +9.8 m/s² up in hover), the same angular rate, the orientation;
- ``/accel`` (geometry_msgs/AccelStamped, 50 Hz): body acceleration Rᵀ a and angular acceleration;
- ``/controls`` (sensor_msgs/JointState, 50 Hz): collective, lateral_cyclic, longitudinal_cyclic
  (position and rate) and the ``rotor`` joint (azimuth, velocity 27 rad/s; in the engine failure
  velocity NaN, "not known", and effort = the drive torque);
- ``/wind`` (geometry_msgs/Vector3Stamped, 50 Hz, frame ``odom``: world), main flight only.

The input bags (sqlite3) are evaluated with ``config/uh60.yaml`` (plus ``--set`` overrides; the
main flight with ``ground_effect_model: cheeseman_bennett``, ``ground_height: 0``) by the
evaluator's own function, and ``demo_output/`` receives ``uh60_flight`` and
``uh60_autorotation`` (input bags), ``uh60_rotor`` and ``uh60_autorotation_rotor`` (output
bags, mcap), their CSVs and PNGs, and ``summary.txt`` (both tables). Existing demo files are
never overwritten without ``--force``.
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

from .core.trim import (KNOT, POUND, FlightCondition, TrimResult, attitude_matrix,
                        attitude_quaternion, hover_attitude, trim)

PROG = "rotor-dynamics-demo"
NS = 1_000_000_000
G = 9.80665
INPUT_NAME, OUTPUT_NAME = "uh60_flight", "uh60_rotor"
CSV_NAME, PNG_NAME, SUMMARY_NAME = "uh60_rotor.csv", "uh60_rotor.png", "summary.txt"
AUTO_INPUT, AUTO_OUTPUT = "uh60_autorotation", "uh60_autorotation_rotor"
AUTO_CSV, AUTO_PNG = "uh60_autorotation_rotor.csv", "uh60_autorotation_rotor.png"
DEMO_FILES = (INPUT_NAME, OUTPUT_NAME, CSV_NAME, PNG_NAME, AUTO_INPUT, AUTO_OUTPUT, AUTO_CSV,
              AUTO_PNG, SUMMARY_NAME)
PULLUP_G = 0.10   # the built-in airfoil stalls at 12°: at 120 kt the UH-60 model has little margin
RATES = {"odom": 50.0, "imu": 100.0, "accel": 50.0, "controls": 50.0, "wind": 50.0}
WIND_KT = 20.0          # the crosswind leg's wind, from the right of the course
ALTITUDE = 60.0         # m, c.g. over the ground from take-off to the approach (z/R ≈ 7.5: OGE)
IGE_HUB_HEIGHT = 0.7    # z/R of the hub in the final hover (wheels ≈ 2 m above the ground)
# The main flight's evaluation: config/uh60.yaml with the ground effect on, flat ground at z = 0.
GROUND_EFFECT = {"ground_effect_model": "cheeseman_bennett", "ground_height": 0.0}
AUTO_ALTITUDE = 1000.0  # m, the engine failure's altitude (out of ground effect throughout)
PILOT_DELAY = 1.0       # s from the engine failure to the first collective input
AUTO_TORQUE_TOL = 1e-3  # |trimmed torque| of the autorotation, relative to the level flight's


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
    """Monotone piecewise-cubic interpolation (Fritsch-Carlson) with its derivative.

    Held constant outside the knots.
    """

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
        h00, h10, h01, h11 = (2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s,
                              -2 * s**3 + 3 * s**2, s**3 - s**2)
        val = h00 * y0 + h10 * h * m0 + h01 * y1 + h11 * h * m1
        d00, d10, d01, d11 = (6 * s**2 - 6 * s, 3 * s**2 - 4 * s + 1,
                              -6 * s**2 + 6 * s, 3 * s**2 - 2 * s)
        der = (d00 * y0 + d01 * y1) / h + d10 * m0 + d11 * m1
        return val, der


# -- the flight ----------------------------------------------------------------------------
class Flight:
    """A flight profile: schedules, phases, trim knots and the derived kinematics at any time.

    The airspeed V (along the heading), the climb rate, the turn rate of the ground track and the
    wind W (world +y, ENU) are smooth schedules. The heading is the track's plus the crab
    -asin(W/V) that keeps the ground track on its course while the wind blows across it (the wind
    only blows on a straight leg along world x, so the crab is the whole story): the rotor sees
    the air-relative velocity V along the heading, as in still air at V, and the ground velocity
    is V e_chi + (0, W). The c.g. height over the ground (z = 0) is `altitude` plus the integral
    of the climb rate. `drive`, when set, is (t_fail, Q): the `rotor` joint effort (drive torque,
    N m) is Q before t_fail and 0 from then on.
    """

    def __init__(self, altitude: float, speed0: float = 0.0) -> None:
        self.altitude = altitude
        self.speed, self.climb, self.turn, self.wind = (Schedule(speed0), Schedule(), Schedule(),
                                                        Schedule())
        self.phases: list[Phase] = []
        self.duration = 0.0
        self._knots: list[float] = [0.0]
        self.knots = np.zeros(1)
        self.interp: dict[str, Pchip] = {}
        self.drive: tuple[float, float] | None = None
        self.failure_time: float | None = None
        self.has_wind = False

    def add(self, name: str, length: float, knots: Sequence[float] = ()) -> float:
        """Append a phase of `length` s with trim knots at fractions `knots`; its start time."""
        t0 = self.duration
        self.phases.append(Phase(name, t0, t0 + length))
        self._knots += [t0 + f * length for f in knots]
        self.duration = t0 + length
        self.knots = np.array(sorted(set(round(k, 9) for k in self._knots + [self.duration])))
        return t0

    def height(self, t):
        """c.g. height over the ground, m."""
        return self.altitude + self.climb.value(t)[2]

    def heading(self, t):
        """Heading chi (rad, ENU, positive to the left of x) and its rate: track plus crab."""
        V, Vd, _ = self.speed.value(t)
        W, Wd, _ = self.wind.value(t)
        r, _, track = self.turn.value(t)
        Vs = np.maximum(V, 1.0)
        blows = W != 0.0
        crab = -np.arcsin(np.where(blows, W / Vs, 0.0))
        crab_d = np.where(blows, -(Wd * Vs - W * Vd) / (Vs * Vs * np.cos(crab)), 0.0)
        return track + crab, r + crab_d

    def condition(self, t: float, weight: float, drag_area: float,
                  ground: bool = True) -> FlightCondition:
        V, Vd, _ = self.speed.value(t)
        Vz, Vzd, _ = self.climb.value(t)
        _, Wd, _ = self.wind.value(t)
        chi, chi_d = self.heading(t)
        # air-relative trim (core.trim): V along the heading turning at chi_d; the wind's own
        # rate of change, world +y, in the heading frame
        acc = (float(Vd + Wd * np.sin(chi)), float(Wd * np.cos(chi)), float(Vzd))
        return FlightCondition(speed=float(V), climb_rate=float(Vz), weight=weight,
                               turn_rate=float(chi_d), drag_area=drag_area, acceleration=acc,
                               height=float(self.height(t)) if ground else None)

    def trim_knots(self, params: dict, weight: float, drag_area: float, log=None,
                   seeds: Sequence[TrimResult] = (), ground: bool = True) -> list[TrimResult]:
        """Trim at every knot; the controls and the attitude are interpolated between them.

        `seeds`: trims already known, reused when a knot asks for the same condition.
        """
        def key(fc):
            h = -1.0 if fc.height is None else fc.height
            return tuple(round(x, 6)
                         for x in (fc.speed, fc.climb_rate, fc.turn_rate, *fc.acceleration, h))

        results: list[TrimResult] = []
        cache: dict[tuple, TrimResult] = {key(r.condition): r for r in seeds}
        prev = seeds[0] if seeds else None
        for t in self.knots:
            fc = self.condition(t, weight, drag_area, ground)
            k = key(fc)
            if k not in cache:
                res = trim(params, fc, guess=prev)
                if not res.converged:
                    res2 = trim(params, fc)   # from scratch
                    res = (res2 if np.linalg.norm(res2.residual) < np.linalg.norm(res.residual)
                           else res)
                cache[k] = res
                if log:
                    h = "" if fc.height is None else f"  h={fc.height:5.1f} m"
                    log(f"  trim t={t:6.2f} s  V={fc.speed / KNOT:5.1f} kt  "
                        f"climb={fc.climb_rate:5.2f} m/s  "
                        f"turn={math.degrees(fc.turn_rate):5.2f} deg/s  "
                        f"accel={fc.acceleration[0]:+5.2f},"
                        f"{fc.acceleration[1]:+5.2f},{fc.acceleration[2]:+5.2f} m/s²{h}"
                        f"  → θ0={math.degrees(res.collective):5.2f} "
                        f"A1s={math.degrees(res.lateral_cyclic):+5.2f} "
                        f"B1s={math.degrees(res.longitudinal_cyclic):+5.2f} "
                        f"pitch={math.degrees(res.pitch):+5.2f} "
                        f"roll={math.degrees(res.roll):+6.2f} deg"
                        f"{'' if res.converged else '  (NOT CONVERGED)'}")
            results.append(cache[k])
            prev = cache[k] if cache[k].converged else prev
        for name, attr in (("collective", "collective"), ("lateral_cyclic", "lateral_cyclic"),
                           ("longitudinal_cyclic", "longitudinal_cyclic"), ("pitch", "pitch"),
                           ("roll", "roll")):
            self.interp[name] = Pchip(self.knots, np.array([getattr(r, attr) for r in results]))
        return results

    # kinematics at times t (arrays)
    def kinematics(self, t: np.ndarray) -> dict[str, np.ndarray]:
        V, Vd, _ = self.speed.value(t)
        Vz, Vzd, _ = self.climb.value(t)
        W, Wd, _ = self.wind.value(t)
        chi, chi_d = self.heading(t)
        pitch, pitch_d = self.interp["pitch"](t)
        roll, roll_d = self.interp["roll"](t)
        c, s = np.cos(chi), np.sin(chi)
        # ground velocity and acceleration: the air-relative V e_chi turning at chi_d, plus wind
        v_w = np.stack([V * c, V * s + W, Vz], axis=1)
        a_w = np.stack([Vd * c - V * chi_d * s, Vd * s + V * chi_d * c + Wd, Vzd], axis=1)
        n = len(t)
        R = np.empty((n, 3, 3))
        w_b = np.empty((n, 3))
        wd_b = np.empty((n, 3))
        q = np.empty((n, 4))
        for i in range(n):
            R[i] = attitude_matrix(pitch[i], roll[i], chi[i])
            q[i] = attitude_quaternion(pitch[i], roll[i], chi[i])
            w_b[i] = self._body_rates(pitch[i], roll[i], pitch_d[i], roll_d[i], chi_d[i])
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
        wind_w = np.stack([np.zeros_like(W), W, np.zeros_like(W)], axis=1)
        return dict(R=R, q=q, v_w=v_w, a_w=a_w, v_b=v_b, a_b=a_b, f_b=f_b, w_b=w_b, wd_b=wd_b,
                    wind_w=wind_w, height=self.height(t))

    @staticmethod
    def _body_rates(pitch, roll, pitch_d, roll_d, yaw_d) -> np.ndarray:
        # R = Rz(χ) Ry(−θ) Rx(φ):  ω_b = Rxᵀ Ryᵀ (0, 0, χ̇) + Rxᵀ (0, −θ̇, 0) + (φ̇, 0, 0)
        cy, sy = math.cos(-pitch), math.sin(-pitch)
        cx, sx = math.cos(roll), math.sin(roll)
        Ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
        Rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
        return (Rx.T @ (Ry.T @ np.array([0.0, 0.0, yaw_d]))
                + Rx.T @ np.array([0.0, -pitch_d, 0.0]) + np.array([roll_d, 0.0, 0.0]))

    def _rates_at(self, t: float) -> np.ndarray:
        p, pd = self.interp["pitch"](t)
        r_, rd_ = self.interp["roll"](t)
        _, chi_d = self.heading(np.array([t]))
        return self._body_rates(float(p), float(r_), float(pd), float(rd_), float(chi_d[0]))

    def controls(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pos, vel = [], []
        for name in ("collective", "lateral_cyclic", "longitudinal_cyclic"):
            v, d = self.interp[name](t)
            pos.append(v)
            vel.append(d)
        return np.stack(pos, axis=1), np.stack(vel, axis=1)

    def drive_torque(self, t: np.ndarray) -> np.ndarray:
        """Return the `rotor` joint effort, N m (NaN without a drive schedule)."""
        t = np.asarray(t, float)
        if self.drive is None:
            return np.full_like(t, np.nan)
        t_fail, Q = self.drive
        return np.where(t < t_fail - 1e-9, Q, 0.0)

    def hub_height(self, t: np.ndarray, hub_position: Sequence[float]) -> np.ndarray:
        """Return the hub height over the ground, m.

        The c.g. height plus the attitude's (R h)·e_z, as the pipeline takes it from the
        odometry (`pipeline.ground_effect_rows`).
        """
        th, _ = self.interp["pitch"](t)
        ph, _ = self.interp["roll"](t)
        x, y, z = (float(c) for c in hub_position)
        return (self.height(t) + x * np.sin(th) + y * np.cos(th) * np.sin(ph)
                + z * np.cos(th) * np.cos(ph))


def uh60_flight(speed_kt: float = 120.0, scale: float = 1.0, bank_deg: float = 25.0,
                wind_kt: float = WIND_KT, altitude: float = ALTITUDE,
                final_height: float = 4.0) -> Flight:
    """Build the main demo profile (nominal 115 s; every phase length times `scale`).

    Hover out of ground effect at `altitude`, accelerate, cruise, a crosswind leg (the wind
    rises to `wind_kt` from the right, blows steadily, and dies away; the aircraft crabs into it
    and holds its track), pull-up, banked turn, and an approach: a decelerating descent to a
    hover in ground effect at the c.g. height `final_height`.
    """
    V = speed_kt * KNOT
    W = wind_kt * KNOT
    if W >= 0.6 * V:
        raise DemoError(f"a {wind_kt:g} kt crosswind needs a cruise speed above "
                        f"{wind_kt / 0.6:.0f} kt (the crab angle stays below 37 deg)")
    d = {k: v * scale for k, v in dict(startup=5.0, hover=5.0, accelerate=24.0, cruise=5.0,
                                       wind_in=6.0, crosswind=8.0, wind_out=6.0, pullup=8.0,
                                       turn=12.0, approach=30.0, final=6.0).items()}
    f = Flight(altitude)
    ramp = (0.0, 0.25, 0.5, 0.75, 1.0)
    # hover while the blades settle from rest (lag: light damping)
    f.add("start-up", d["startup"])
    f.add("hover", d["hover"])
    f.speed.ramp(f.duration, d["accelerate"], V)
    f.add("accelerate", d["accelerate"], ramp)
    f.add("cruise", d["cruise"])
    if W > 0.0:
        f.has_wind = True
        f.wind.ramp(f.duration, d["wind_in"], W)
        f.add("wind-in", d["wind_in"], ramp)
        f.add("crosswind", d["crosswind"])
        f.wind.ramp(f.duration, d["wind_out"], -W)
        f.add("wind-out", d["wind_out"], ramp)
    t, Tp = f.duration, d["pullup"]
    vz = min(0.15 * V, PULLUP_G * G * 0.35 * Tp / 1.5)   # climb ≤ 15 % of V, peak ≤ 1 + PULLUP_G g
    f.climb.ramp(t, 0.35 * Tp, vz)
    f.climb.ramp(t + 0.65 * Tp, 0.35 * Tp, -vz)
    f.add("pull-up", Tp, (0.0, 0.175, 0.35, 0.5, 0.65, 0.825, 1.0))
    t, Tt = f.duration, d["turn"]
    rate = G * math.tan(math.radians(bank_deg)) / max(V, 1.0)
    f.turn.ramp(t, 0.2 * Tt, rate)
    f.turn.ramp(t + 0.8 * Tt, 0.2 * Tt, -rate)
    f.add("turn", Tt, (0.0, 0.1, 0.2, 0.5, 0.8, 0.9, 1.0))
    t, Ta = f.duration, d["approach"]
    f.speed.ramp(t, Ta, -V)
    # descent: down over 0.3 Ta, level again from 0.5 Ta to 0.85 Ta (at ~7 % of V); with
    # smoothstep ramps that loses vd Ta (0.5 + (0.35 - 0.3)/2) of height
    vd = float(f.height(t) - final_height) / (Ta * 0.525)
    f.climb.ramp(t, 0.3 * Ta, -vd)
    f.climb.ramp(t + 0.5 * Ta, 0.35 * Ta, vd)
    f.add("approach", Ta, np.linspace(0.0, 1.0, 11))
    f.add("hover-IGE", d["final"])
    return f


def autorotation_flight(cruise_kt: float, descent_rate: float,
                        altitude: float = AUTO_ALTITUDE) -> Flight:
    """Build the engine failure's profile (40 s).

    Fixed times (a pilot's delay and the rotor speed's time constant are physical times, not
    scaled): powered cruise (start-up 4 s, cruise 2 s); the failure (drive
    torque 0 from its start, controls held for the pilot's delay); the entry (3 s: the collective
    goes down with the quasi-steady trims while the descent builds up to `descent_rate`, m/s);
    the recovery of the rotor speed (10 s) and the steady autorotation (20 s), both at the
    cruise airspeed.

    The airspeed is held: a deceleration (to a slower autorotation speed) would hand the rotor the
    aircraft's kinetic energy, m V dV/dt (about 1 MW from 120 to 80 kt in 10 s, more than the
    cruise power), and with open-loop controls (no pilot or governor on Ω) it overspeeds the
    rotor (measured: 117 % of rotor_speed).
    """
    f = Flight(altitude, speed0=cruise_kt * KNOT)
    f.add("start-up", 4.0)             # powered cruise while the blades settle from rest
    f.add("cruise", 2.0)
    f.failure_time = f.add("failure", PILOT_DELAY)
    f.climb.ramp(f.duration, 3.0, -descent_rate)
    f.add("entry", 3.0, np.linspace(0.0, 1.0, 7))
    f.add("recovery", 10.0)            # Ω back from the droop (time constant 5-10 s)
    f.add("autorotation", 20.0)
    return f


def autorotation_descent(params: dict, speed: float, weight: float, drag_area: float,
                         guess: TrimResult | None = None,
                         log=None) -> tuple[TrimResult, TrimResult]:
    """Find the steady autorotation at `speed`: the descent at which the trimmed torque is 0.

    A secant root find on the climb rate, started at level flight and at the energy estimate
    -P_level / W (the descent whose loss of potential energy supplies the level-flight power).
    Returns (level trim, autorotation trim). Raises DemoError if it does not converge.
    """
    level = trim(params, FlightCondition(speed=speed, weight=weight, drag_area=drag_area),
                 guess=guess)
    c0, q0 = 0.0, level.torque
    c1 = -level.power / weight
    res = level
    for _ in range(10):
        fc = FlightCondition(speed=speed, climb_rate=c1, weight=weight, drag_area=drag_area)
        res = trim(params, fc, guess=res)
        q1 = res.torque
        if log:
            log(f"  autorotation search: climb {c1:+7.3f} m/s → torque {q1 / 1e3:+8.3f} kN·m"
                f"{'' if res.converged else '  (NOT CONVERGED)'}")
        if abs(q1) <= AUTO_TORQUE_TOL * abs(level.torque) and res.converged:
            return level, res
        c0, q0, c1 = c1, q1, c1 - q1 * (c1 - c0) / (q1 - q0)
    raise DemoError(f"no steady autorotation found at {speed / KNOT:.0f} kt "
                    f"(torque {res.torque:.0f} N·m)")


# -- the input bag ----------------------------------------------------------------------------
def write_flight_bag(path: Path, flight: Flight, omega: float, storage: str = "sqlite3",
                     t0_ns: int = 1_700_000_000 * NS) -> dict[str, int]:
    """Write the demo's input topics; returns message counts. `path` must not exist."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    V3, Quat, Point = (T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"],
                       T["geometry_msgs/msg/Point"])
    Pose, PoseCov = T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/PoseWithCovariance"]
    Twist, TwistCov = T["geometry_msgs/msg/Twist"], T["geometry_msgs/msg/TwistWithCovariance"]
    Odometry, Imu = T["nav_msgs/msg/Odometry"], T["sensor_msgs/msg/Imu"]
    Accel, AccelStamped = T["geometry_msgs/msg/Accel"], T["geometry_msgs/msg/AccelStamped"]
    JointState = T["sensor_msgs/msg/JointState"]
    Vector3Stamped = T["geometry_msgs/msg/Vector3Stamped"]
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
    kin: dict[float, dict[str, np.ndarray]] = {}   # the kinematics per sample rate
    for kind, rate in RATES.items():
        n = int(math.floor(flight.duration * rate + 1e-9)) + 1
        times = np.arange(n) / rate
        stamps = t0_ns + np.round(times * NS).astype(np.int64)
        counts[kind] = n
        if kind == "controls":
            pos, vel = flight.controls(times)
            drive = flight.drive_torque(times)
            for i in range(n):
                psi = (omega * times[i]) % (2.0 * math.pi)
                if flight.drive is None:  # prescribed rotor speed: Ω is the rotor joint's velocity
                    om, effort = omega, np.zeros(0, dtype=np.float64)
                else:                     # free rotor speed: Ω not known, the effort drives it
                    om, effort = math.nan, np.array([math.nan] * 3 + [drive[i]], dtype=np.float64)
                msg = JointState(header=header(stamps[i], ""),
                                 name=["collective", "lateral_cyclic", "longitudinal_cyclic",
                                       "rotor"],
                                 position=np.array([*pos[i], psi], dtype=np.float64),
                                 velocity=np.array([*vel[i], om], dtype=np.float64), effort=effort)
                records.append((int(stamps[i]), kind,
                                ts.serialize_cdr(msg, "sensor_msgs/msg/JointState")))
            continue
        if kind == "wind":
            W = flight.wind.value(times)[0]
            wind = np.stack([np.zeros(n), W, np.zeros(n)], axis=1) if flight.has_wind else None
            for i in range(n if wind is not None else 0):   # world frame: the odometry's
                msg = Vector3Stamped(header=header(stamps[i], "odom"), vector=v3(wind[i]))
                records.append((int(stamps[i]), kind,
                                ts.serialize_cdr(msg, "geometry_msgs/msg/Vector3Stamped")))
            counts[kind] = n if wind is not None else 0
            continue
        if rate not in kin:
            kin[rate] = flight.kinematics(times)
        k = kin[rate]
        if kind == "odom":
            pos_w = np.zeros((n, 3))
            pos_w[1:] = np.cumsum(0.5 * (k["v_w"][1:] + k["v_w"][:-1]) / rate, axis=0)
            pos_w[:, 2] = k["height"]   # over flat ground at z = 0 (ground_height)
            for i in range(n):
                msg = Odometry(header=header(stamps[i], "odom"), child_frame_id="base_link",
                               pose=PoseCov(pose=Pose(position=Point(x=float(pos_w[i, 0]),
                                                                     y=float(pos_w[i, 1]),
                                                                     z=float(pos_w[i, 2])),
                                                      orientation=quat(k["q"][i])),
                                            covariance=cov6),
                               twist=TwistCov(twist=Twist(linear=v3(k["v_b"][i]),
                                                          angular=v3(k["w_b"][i])),
                                              covariance=cov6))
                records.append((int(stamps[i]), kind,
                                ts.serialize_cdr(msg, "nav_msgs/msg/Odometry")))
        elif kind == "imu":
            for i in range(n):
                msg = Imu(header=header(stamps[i], "base_link"), orientation=quat(k["q"][i]),
                          orientation_covariance=cov3,
                          angular_velocity=v3(k["w_b"][i]), angular_velocity_covariance=cov3,
                          linear_acceleration=v3(k["f_b"][i]), linear_acceleration_covariance=cov3)
                records.append((int(stamps[i]), kind,
                                ts.serialize_cdr(msg, "sensor_msgs/msg/Imu")))
        else:
            for i in range(n):
                msg = AccelStamped(header=header(stamps[i], "base_link"),
                                   accel=Accel(linear=v3(k["a_b"][i]), angular=v3(k["wd_b"][i])))
                records.append((int(stamps[i]), kind,
                                ts.serialize_cdr(msg, "geometry_msgs/msg/AccelStamped")))
    records.sort(key=lambda r: (r[0], r[1]))
    types = {"odom": "nav_msgs/msg/Odometry", "imu": "sensor_msgs/msg/Imu",
             "accel": "geometry_msgs/msg/AccelStamped", "controls": "sensor_msgs/msg/JointState",
             "wind": "geometry_msgs/msg/Vector3Stamped"}
    if not flight.has_wind:
        del types["wind"], counts["wind"]
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        conns = {kind: writer.add_connection(f"/{kind}", types[kind], typestore=ts)
                 for kind in types}
        for t_ns, kind, raw in records:
            writer.write(conns[kind], t_ns, raw)
    return counts


# -- summary -------------------------------------------------------------------------------
def phase_summary(flight: Flight, columns: Sequence[str], table: np.ndarray, num_blades: int,
                  t0_ns: int, params: dict | None = None) -> list[dict[str, Any]]:
    """Per-phase means of the flight and of the evaluator's table.

    Airspeed, ground speed, wind, climb rate, hub height over R, Ω (% of `rotor_speed`), drive
    torque, coning, a1, b1 (shaft), flapback a1 + B1s, lag, thrust, torque, power, inflow.
    """
    p = params or {}
    col = {c: i for i, c in enumerate(columns)}
    t = (table[:, col["stamp_ns"]] - t0_ns) / NS
    N = num_blades
    psi1 = table[:, col["rotor_azimuth"]]
    psi = psi1[:, None] + 2.0 * math.pi * np.arange(N)[None, :] / N
    beta = np.stack([table[:, col[f"blade_{k}_flap"]] for k in range(1, N + 1)], axis=1)
    zeta = np.stack([table[:, col[f"blade_{k}_lag"]] for k in range(1, N + 1)], axis=1)
    ctl, _ = flight.controls(t)
    V, _, _ = flight.speed.value(t)
    Vz, _, _ = flight.climb.value(t)
    W, _, _ = flight.wind.value(t)
    chi, _ = flight.heading(t)
    ground = np.hypot(V * np.cos(chi), V * np.sin(chi) + W)
    radius = p.get("radius", 8.178)
    z_hub = flight.hub_height(t, p.get("hub_position", (0.0, 0.0, 0.0)))
    omega = table[:, col["rotor_speed"]]
    drive = flight.drive_torque(t)
    rows = []
    for ph in flight.phases:
        m = (t >= ph.start) & (t <= ph.end)
        if not m.any():
            continue
        a1 = float(-2.0 * np.mean(beta[m] * np.cos(psi[m])))
        b1 = float(-2.0 * np.mean(beta[m] * np.sin(psi[m])))
        rows.append(dict(phase=ph.name, start=ph.start, end=ph.end,
                         speed_kt=float(np.mean(V[m])) / KNOT,
                         ground_kt=float(np.mean(ground[m])) / KNOT,
                         wind_kt=float(np.mean(np.abs(W[m]))) / KNOT,
                         climb=float(np.mean(Vz[m])), z_over_r=float(np.mean(z_hub[m])) / radius,
                         omega=float(np.mean(omega[m])),
                         omega_pct=100.0 * float(np.mean(omega[m])) / p.get("rotor_speed", 27.0),
                         drive=float(np.mean(drive[m])),
                         coning=float(np.mean(beta[m])), a1=a1, b1=b1,
                         flapback=a1 + float(np.mean(ctl[m, 2])),
                         lag=float(np.mean(zeta[m])),
                         thrust=float(np.mean(table[m, col["thrust"]])),
                         torque=float(np.mean(table[m, col["torque"]])),
                         power=float(np.mean(table[m, col["power"]])),
                         lambda0=float(np.mean(table[m, col["lambda0"]])), samples=int(m.sum())))
    return rows


# (header, width, format, value of a row): the summary table's columns, in order
SUMMARY_COLUMNS = (
    ("V kt", 7, ".1f", lambda r, w: r["speed_kt"]),
    ("Vg kt", 7, ".1f", lambda r, w: r["ground_kt"]),
    ("wind kt", 8, ".1f", lambda r, w: r["wind_kt"]),
    ("vz m/s", 8, ".2f", lambda r, w: r["climb"]),
    ("z/R", 7, ".2f", lambda r, w: r["z_over_r"]),
    ("Ω %", 7, ".1f", lambda r, w: r["omega_pct"]),
    ("coning", 8, ".2f", lambda r, w: math.degrees(r["coning"])),
    ("a1", 7, ".2f", lambda r, w: math.degrees(r["a1"])),
    ("b1", 7, ".2f", lambda r, w: math.degrees(r["b1"])),
    ("a1+B1s", 8, ".2f", lambda r, w: math.degrees(r["flapback"])),
    ("lag", 7, ".2f", lambda r, w: math.degrees(r["lag"])),
    ("thrust kN", 11, ".1f", lambda r, w: r["thrust"] / 1e3),
    ("T/W", 6, ".2f", lambda r, w: r["thrust"] / w),
    ("torque kN·m", 13, ".1f", lambda r, w: r["torque"] / 1e3),
    ("power kW", 10, ".0f", lambda r, w: r["power"] / 1e3),
)
DRIVE_COLUMN = ("drive kN·m", 12, ".1f", lambda r, w: r["drive"] / 1e3)
OMEGA_COLUMN = ("Ω rad/s", 9, ".2f", lambda r, w: r["omega"])


def format_summary(rows: list[dict[str, Any]], weight: float, hub_weight: float,
                   title: str | None = None, drive: bool = False) -> str:
    """Format the per-phase table.

    V is the airspeed, Vg the ground speed, vz the climb rate, z/R the hub height over the
    ground; `drive` adds Ω in rad/s and the drive torque (the free rotor speed's flight).
    """
    cols = SUMMARY_COLUMNS
    if drive:   # the free rotor speed: Ω in rad/s before its %, the drive torque last
        k = [c[0] for c in cols].index("Ω %")
        cols = cols[:k] + (OMEGA_COLUMN,) + cols[k:] + (DRIVE_COLUMN,)
    head = f"{'phase':<13}{'time s':>12}" + "".join(f"{h:>{w}}" for h, w, _, _ in cols)
    lines = [title or (f"UH-60A main rotor, weight {weight / 1e3:.1f} kN "
                       f"({weight / POUND:,.0f} lb); angles in deg, a1/b1 relative to the shaft, "
                       "a1+B1s relative to the no-feathering plane (flapback);"),
             "V airspeed, Vg ground speed, vz climb rate, z/R hub height over the ground / R; "
             "thrust is the hub load along the shaft (the aircraft less its blades weighs "
             f"{hub_weight / 1e3:.1f} kN)",
             head, "-" * len(head)]
    for r in rows:
        lines.append(f"{r['phase']:<13}{r['start']:>5.1f}-{r['end']:<6.1f}"
                     + "".join(f"{fn(r, hub_weight):>{w}{fmt}}" for _, w, fmt, fn in cols))
    return "\n".join(lines)


def _plot(path: Path, flight: Flight, summary, params: dict, title: str) -> None:
    """Write the evaluator's overview plot plus the flight row: speeds and wind, height, Ω."""
    from .plotting import plot_table

    col = {c: i for i, c in enumerate(summary.columns)}
    t = summary.table[:, col["time"]] - summary.table[0, col["time"]]
    V, _, _ = flight.speed.value(t)
    Vz, _, _ = flight.climb.value(t)
    W, _, _ = flight.wind.value(t)
    chi, _ = flight.heading(t)
    z_hub = flight.hub_height(t, params["hub_position"])
    series = dict(airspeed=V, ground_speed=np.hypot(V * np.cos(chi), V * np.sin(chi) + W), wind=W,
                  climb=Vz, z_over_r=z_hub / params["radius"],
                  rotor_speed_nominal=params["rotor_speed"])
    if flight.drive is not None:
        series["drive_torque"] = flight.drive_torque(t)
    tmp = path.with_name(f".{path.name}.tmp")
    plot_table(tmp, summary.columns, summary.table, params["num_blades"], title=title,
               phases=[(p.start, p.end, p.name) for p in flight.phases], flight=series)
    os.replace(tmp, path)


def _write_bag(output: Path, name: str, flight: Flight, omega: float) -> dict[str, int]:
    staging = Path(tempfile.mkdtemp(prefix=".demo-input-", dir=output))
    try:
        tmp_bag = staging / name
        counts = write_flight_bag(tmp_bag, flight, omega, storage="sqlite3")
        os.rename(tmp_bag, output / name)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return counts


# -- main --------------------------------------------------------------------------------
def run(output: Path, *, force: bool = False, scale: float = 1.0, speed_kt: float = 120.0,
        weight_lb: float = 16_000.0, drag_area: float = 2.3, wind_kt: float = WIND_KT,
        overrides: dict | None = None, quiet: bool = False, log=print) -> dict[str, Any]:
    from .config import load_parameters
    from .core.rotor import Rotor
    from .evaluate import Progress, evaluate_bags

    if quiet:
        def log(*_a, **_k):
            return None
    output = Path(output)
    existing = [output / n for n in DEMO_FILES if os.path.lexists(output / n)]
    if existing and not force:
        raise DemoError(f"{output} already holds demo results "
                        f"({', '.join(p.name for p in existing)}); "
                        "use --force to replace them or --output to choose another directory")
    user = dict(overrides or {})
    params = load_parameters(["uh60"], {**GROUND_EFFECT, **user})
    # the engine failure flies high above the ground, with the rotor speed free
    params_free = load_parameters(["uh60"], {**user, "rotor_speed_mode": "free"})
    weight = weight_lb * POUND
    omega = params["rotor_speed"]
    R = params["radius"]
    pitch_h, roll_h = hover_attitude(params)
    x_h, y_h, z_h = params["hub_position"]
    hub_up = (x_h * math.sin(pitch_h) + y_h * math.cos(pitch_h) * math.sin(roll_h)
              + z_h * math.cos(pitch_h) * math.cos(roll_h))
    flight = uh60_flight(speed_kt, scale, wind_kt=wind_kt,
                         final_height=IGE_HUB_HEIGHT * R - hub_up)
    t_start = time.monotonic()
    log(f"{PROG}: trimming the UH-60A at {len(flight.knots)} points of a "
        f"{flight.duration:.1f} s flight ...")
    flight.trim_knots(params, weight, drag_area, log=log)
    cruise_trim = trim(params_free, FlightCondition(speed=speed_kt * KNOT, weight=weight,
                                                    drag_area=drag_area))
    auto_kt = speed_kt
    log(f"{PROG}: engine failure at {speed_kt:.0f} kt: the steady autorotation at "
        f"{auto_kt:.0f} kt ...")
    level, auto = autorotation_descent(params_free, auto_kt * KNOT, weight, drag_area,
                                       guess=cruise_trim, log=log)
    descent = -auto.condition.climb_rate
    log(f"{PROG}: autorotation at {auto_kt:.0f} kt: descent {descent:.2f} m/s "
        f"({descent / 0.3048 * 60:,.0f} ft/min; "
        f"energy estimate P_level/W = {level.power / weight:.2f} m/s)")
    failure = autorotation_flight(speed_kt, descent)
    failure.drive = (failure.failure_time, cruise_trim.torque)
    log(f"{PROG}: trimming the engine failure at {len(failure.knots)} points of a "
        f"{failure.duration:.1f} s flight ...")
    failure.trim_knots(params_free, weight, drag_area, log=log, seeds=[cruise_trim, auto, level],
                       ground=False)
    t_trim = time.monotonic() - t_start
    output.mkdir(parents=True, exist_ok=True)
    for p in existing:   # --force: replace only the demo's own files
        shutil.rmtree(p) if p.is_dir() and not p.is_symlink() else p.unlink()
    counts = _write_bag(output, INPUT_NAME, flight, omega)
    log(f"{PROG}: wrote {output / INPUT_NAME} (sqlite3; "
        + ", ".join(f"/{k} {v}" for k, v in counts.items()) + ")")
    counts = _write_bag(output, AUTO_INPUT, failure, omega)
    log(f"{PROG}: wrote {output / AUTO_INPUT} (sqlite3; "
        + ", ".join(f"/{k} {v}" for k, v in counts.items()) + ")")
    t_eval = time.monotonic()
    t0_ns = 1_700_000_000 * NS
    N = params["num_blades"]
    blade_mass = N * Rotor(params).props.total_mass
    hub_weight = weight - blade_mass * params["gravity"]
    progress = Progress(enabled=None if not quiet else False)
    log(f"{PROG}: evaluating {INPUT_NAME} with config/uh60.yaml, "
        "ground_effect_model: cheeseman_bennett ...")
    summary = evaluate_bags([output / INPUT_NAME], output / OUTPUT_NAME, params, storage="mcap",
                            csv=output / CSV_NAME, progress=progress)
    _plot(output / PNG_NAME, flight, summary, params,
          f"UH-60A demo flight: hover, {speed_kt:.0f} kt, {wind_kt:.0f} kt crosswind, pull-up, "
          f"25° turn, approach to a hover in ground effect ({weight_lb:,.0f} lb, "
          "config/uh60.yaml, ground effect on)")
    log(summary.line(str(output / OUTPUT_NAME)))
    log(f"{PROG}: evaluating {AUTO_INPUT} with config/uh60.yaml, rotor_speed_mode: free ...")
    summary_auto = evaluate_bags([output / AUTO_INPUT], output / AUTO_OUTPUT, params_free,
                                 storage="mcap", csv=output / AUTO_CSV, progress=progress)
    _plot(output / AUTO_PNG, failure, summary_auto, params_free,
          f"UH-60A engine failure at {speed_kt:.0f} kt and autorotation at {auto_kt:.0f} kt "
          f"({weight_lb:,.0f} lb, config/uh60.yaml, rotor_speed_mode: free)")
    log(summary_auto.line(str(output / AUTO_OUTPUT)))
    t_eval = time.monotonic() - t_eval
    rows = phase_summary(flight, summary.columns, summary.table, N, t0_ns, params)
    rows_auto = phase_summary(failure, summary_auto.columns, summary_auto.table, N, t0_ns,
                              params_free)
    text = format_summary(rows, weight, hub_weight)
    text_auto = format_summary(
        rows_auto, weight, hub_weight, drive=True,
        title=(f"Engine failure ({AUTO_INPUT}): rotor speed free (drivetrain_inertia "
               f"{params_free['drivetrain_inertia']:.0f} kg m²), drive torque "
               f"{cruise_trim.torque / 1e3:.1f} kN·m (the cruise trim's) cut to 0 at "
               f"t = {failure.failure_time:.1f} s, collective from {PILOT_DELAY:.0f} s later; "
               f"steady autorotation at {auto_kt:.0f} kt, {descent:.2f} m/s down"))
    (output / SUMMARY_NAME).write_text(text + "\n\n" + text_auto + "\n")
    print(text)
    print()
    print(text_auto)
    log(f"{PROG}: trim {t_trim:.1f} s, evaluation {t_eval:.1f} s for "
        f"{flight.duration + failure.duration:.1f} s of flight; "
        f"results in {output}/ ({', '.join(DEMO_FILES)})")
    return dict(rows=rows, rows_auto=rows_auto, summary=summary, summary_auto=summary_auto,
                flight=flight, failure=failure, weight=weight, hub_weight=hub_weight,
                cruise_trim=cruise_trim, level=level, auto=auto)


def main(argv: Sequence[str] | None = None) -> int:
    from .core.schema import ParameterError
    from .evaluate import EvalError, parse_set

    ap = argparse.ArgumentParser(
        prog=PROG,
        description="Generate two UH-60A flight bags (a flight with a crosswind leg and an "
                    "approach into ground effect; an engine failure and autorotation), evaluate "
                    "them offline and summarise the rotor's response.")
    ap.add_argument("--output", default="demo_output",
                    help="directory for the results (default demo_output)")
    ap.add_argument("--force", action="store_true",
                    help="replace earlier demo results in the output directory")
    ap.add_argument("--duration-scale", type=float, default=1.0, metavar="S",
                    help="multiply every phase length of the main flight by S (default 1: 115 s "
                         "of flight); shorter phases mean harder accelerations (the engine "
                         "failure keeps its 40 s)")
    ap.add_argument("--speed", type=float, default=120.0, metavar="KT",
                    help="cruise speed in knots (default 120)")
    ap.add_argument("--wind", type=float, default=WIND_KT, metavar="KT",
                    help=f"crosswind of the crosswind leg in knots (default {WIND_KT:g}; "
                         "0: no crosswind leg)")
    ap.add_argument("--weight", type=float, default=16_000.0, metavar="LB",
                    help="gross weight in lb (default 16000)")
    ap.add_argument("--drag-area", type=float, default=2.3, metavar="M2",
                    help="fuselage equivalent flat-plate area in m² (default 2.3)")
    ap.add_argument("--set", action="append", default=[], dest="overrides", metavar="NAME=VALUE",
                    help="override a uh60.yaml parameter for trim and evaluation "
                         "(e.g. azimuth_step=0.17)")
    ap.add_argument("--quiet", action="store_true", help="print only the summary table")
    args = ap.parse_args(argv)
    if not (0.05 <= args.duration_scale <= 10.0):
        ap.error("--duration-scale must be between 0.05 and 10")
    if not (10.0 <= args.speed <= 170.0):
        ap.error("--speed must be between 10 and 170 kt")
    if not (0.0 <= args.wind <= 40.0):
        ap.error("--wind must be between 0 and 40 kt")
    try:
        run(Path(args.output), force=args.force, scale=args.duration_scale, speed_kt=args.speed,
            weight_lb=args.weight, drag_area=args.drag_area, wind_kt=args.wind,
            overrides=parse_set(args.overrides), quiet=args.quiet)
    except (DemoError, EvalError) as exc:
        sys.stderr.write(f"{PROG}: error: {exc}\n")
        return 1
    except ParameterError as exc:
        sys.stderr.write(f"{PROG}: error: invalid parameter: {exc}\n")
        return 1
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
