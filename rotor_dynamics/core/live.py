"""The node's output step in one compiled call: interpolation, frame conversion, RK4, packing.

`Pipeline.advance(t)` builds the kernel's input rows in Python (`Signal.sample` per input
signal, `Pipeline._assemble`), integrates with `kernel.integrate`, checks the state and lays the
loads out as `OutputBlock.from_arrays`. That Python costs several times the integration itself
on every output instant of the node (docs/node.md, "Latency"). `step` does the same operations
on the held input buffers in one numba call and returns the packed output (layout `P_*`), so
the node's per-instant path is one dispatch plus the messages. `Pipeline.advance` stays the
reference: test_live_step.py holds the two to 1e-12 on random inputs, and the frame conversion
to a rotation computed by hand.

Nothing here knows about ROS; the signals come as (stamps int64, values float64) buffers in the
order `S_*`, the assembly constants as the float vector `acfg` (layout `A_*`, built by
`Pipeline._live_config`).
"""
from __future__ import annotations

import math

import numpy as np

from . import kernel as K

# IEEE-exact (no fast-math): the step handles absolute times in ns as float64 (~1.7e18), whose
# differences a reassociated expression would lose; the kernel calls keep their own flags.
_njit = K._exact

# input signals, in this order (Pipeline._live_signals): quaternion (x, y, z, w); v (3), ω (3)
# in the base frame; IMU f (3), ω (3); accel a (3), ω̇ (3); controls θ0, A1s, B1s and their
# rates; Ω; control rates (their slope is the control acceleration); wind world (3) + body (3);
# drive torque; base position in the world (3)
(S_POSE, S_TWIST, S_IMU, S_ACCEL, S_CONTROLS, S_OMEGA, S_CRATES, S_WIND, S_TORQUE,
 S_POSITION) = range(10)
NSIG = 10

# assembly constants (acfg)
A_G = 0              # gravity, m/s²
A_IMU = 1            # imu_position (3), base frame, m
A_IMU_GRAVITY = 4    # 1: the IMU reports a − g (REP-145); 0: it reports a
A_LAT = 5            # −1 for a cw rotor (the mirror flips lateral cyclic), else 1
A_OMEGA = 6          # rotor_speed parameter, rad/s
A_WIND = 7           # wind_velocity parameter (3), world ENU, m/s
A_GE = 10            # 1: Cheeseman-Bennett ground effect on
A_HUB = 11           # hub_position (3), base frame, m
A_GROUND = 14        # ground_height, m
A_RADIUS = 15        # R, m
A_GMIN = 16          # inflow.GROUND_MIN_HEIGHT
A_STEP = 17          # azimuth_step, rad
A_FREE = 18          # 1: free rotor speed (the step size from the nominal rotor_speed)
A_MAX_ANGLE = 19     # pipeline.MAX_ANGLE
A_MAX_RATE = 20      # pipeline.MAX_RATE
A_POLAR = 21         # (3, 3) row-major: base FLU polar vector -> hub-body (mirrored for cw)
A_AXIAL = 30         # (3, 3): base FLU axial vector -> hub-body
A_FOUT = 39          # (3, 3): hub-body force -> published hub frame (x fwd, y left, z up)
A_MOUT = 48          # (3, 3): hub-body moment -> published hub frame
NA = 57

# packed output (one float64 vector; N blades, m = 3N + 1 joints)
P_FORCE = 0          # hub_wrench force (3), N
P_MOMENT = 3         # hub_wrench torque (3), N·m
P_THRUST, P_TORQUE, P_POWER = 6, 7, 8
P_INFLOW = 9         # λ0, λs, λc
P_CONING = 12
P_FINITE = 13        # 1.0 when force, moment, positions and velocities are all finite
P_JOINTS = 14        # positions (m), then velocities (m): the blade_states arrays


def packed_size(num_blades: int) -> int:
    """Length of the packed output of a rotor with this many blades."""
    return P_JOINTS + 2 * (3 * num_blades + 1)


@_njit
def _mat(acfg, at, x0, x1, x2):
    """(3, 3) matrix stored row-major at acfg[at:at + 9] times (x0, x1, x2)."""
    return (acfg[at] * x0 + acfg[at + 1] * x1 + acfg[at + 2] * x2,
            acfg[at + 3] * x0 + acfg[at + 4] * x1 + acfg[at + 5] * x2,
            acfg[at + 6] * x0 + acfg[at + 7] * x1 + acfg[at + 8] * x2)


@_njit
def _put(a, at, x):
    """a[at:at + 3] = the 3-tuple x."""
    a[at], a[at + 1], a[at + 2] = x[0], x[1], x[2]


@_njit
def input_rows(ST, VA, maxlen, hold, has_rate, acfg, times, limit, U):
    """Fill U (times.size, NU) with the kernel input rows (layout `kernel.U_*`) at `times`.

    `times` in ns as float, from the samples stamped <= limit: `Pipeline.input_table(times,
    limit)` (interpolation `kernel.interp_rows`, the same as `Signal.sample`; assembly
    `Pipeline._assemble`, row by row).
    """
    R = times.size
    lim = np.full(R, limit)
    val = []
    sl = []
    got = np.zeros(NSIG, np.bool_)
    for s in range(NSIG):
        if ST[s].size > 0:
            v, d, c = K.interp_rows(ST[s], VA[s], times, lim, maxlen[s], 1e9, hold[s])
            got[s] = c[0] > 0
        else:
            v, d = np.zeros((R, 1)), np.zeros((R, 1))
        val.append(v)
        sl.append(d)
    g = acfg[A_G]
    lat = acfg[A_LAT]
    rx, ry, rz = acfg[A_IMU], acfg[A_IMU + 1], acfg[A_IMU + 2]
    moved = rx != 0.0 or ry != 0.0 or rz != 0.0
    for r in range(R):
        u = U[r]
        u[:] = 0.0
        # gravity in the base frame: g_base = R^T (0, 0, -g), the third row of R(q)
        qx, qy, qz, qw = 0.0, 0.0, 0.0, 1.0
        if got[S_POSE]:
            p = val[S_POSE][r]
            nq = math.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2] + p[3] * p[3])
            qx, qy, qz, qw = p[0] / nq, p[1] / nq, p[2] / nq, p[3] / nq
            gb = (-g * (2 * (qx * qz - qy * qw)), -g * (2 * (qy * qz + qx * qw)),
                  -g * (1 - 2 * (qx * qx + qy * qy)))
        else:
            gb = (0.0, 0.0, -g)
        v = (0.0, 0.0, 0.0)
        w = (0.0, 0.0, 0.0)
        wdd = (0.0, 0.0, 0.0)
        vdot = (0.0, 0.0, 0.0)
        if got[S_TWIST]:
            tv, ts = val[S_TWIST][r], sl[S_TWIST][r]
            v = (tv[0], tv[1], tv[2])
            w = (tv[3], tv[4], tv[5])
            wdd = (ts[3], ts[4], ts[5])
            vdot = (ts[0], ts[1], ts[2])
        elif got[S_IMU]:
            iv, isl = val[S_IMU][r], sl[S_IMU][r]
            w = (iv[3], iv[4], iv[5])
            wdd = (isl[3], isl[4], isl[5])
        wd = wdd
        if got[S_ACCEL]:
            av = val[S_ACCEL][r]
            wd = (av[3], av[4], av[5])
        # a − g at the c.g. in the base frame: IMU (REP-145) first, then accel, then odometry
        if got[S_IMU]:
            iv = val[S_IMU][r]
            f = (iv[0], iv[1], iv[2])
            if moved:   # f − ω̇×r − ω×(ω×r) (frames.specific_force_at_cg)
                c1 = K._cross(wd, (rx, ry, rz))
                c2 = K._cross(w, K._cross(w, (rx, ry, rz)))
                f = ((f[0] - c1[0]) - c2[0], (f[1] - c1[1]) - c2[1], (f[2] - c1[2]) - c2[2])
            amg = f if acfg[A_IMU_GRAVITY] != 0.0 else K._sub(f, gb)
        elif got[S_ACCEL]:
            av = val[S_ACCEL][r]
            amg = K._sub((av[0], av[1], av[2]), gb)
        else:   # eq. 28: a_o = ∂v/∂t + ω × v
            amg = K._sub(K._add(vdot, K._cross(w, v)), gb)
        _put(u, K.U_V, _mat(acfg, A_POLAR, v[0], v[1], v[2]))
        _put(u, K.U_A, _mat(acfg, A_POLAR, amg[0], amg[1], amg[2]))
        _put(u, K.U_W, _mat(acfg, A_AXIAL, w[0], w[1], w[2]))
        _put(u, K.U_WD, _mat(acfg, A_AXIAL, wd[0], wd[1], wd[2]))
        if got[S_OMEGA]:
            u[K.U_OM], u[K.U_OMD] = val[S_OMEGA][r, 0], sl[S_OMEGA][r, 0]
        else:
            u[K.U_OM] = acfg[A_OMEGA]
        if got[S_TORQUE]:   # positive in the sense of rotation, either direction (no mirror)
            u[K.U_QDRIVE] = val[S_TORQUE][r, 0]
        if got[S_CONTROLS]:
            cv, cs = val[S_CONTROLS][r], sl[S_CONTROLS][r]
            u[K.U_TH0], u[K.U_A1S], u[K.U_B1S] = cv[0], lat * cv[1], cv[2]
            r0 = cv[3] if has_rate[0] else cs[0]
            r1 = cv[4] if has_rate[1] else cs[1]
            r2 = cv[5] if has_rate[2] else cs[2]
            u[K.U_RATES], u[K.U_RATES + 1], u[K.U_RATES + 2] = r0, lat * r1, r2
        if got[S_CRATES]:   # θ̈0, Ä1s, B̈1s: the slope of the control rate signal
            cr = sl[S_CRATES][r]
            u[K.U_ACCS], u[K.U_ACCS + 1], u[K.U_ACCS + 2] = cr[0], lat * cr[1], cr[2]
        # the air's velocity over the ground in the body: world ENU rotated by the odometry
        # orientation (level without one), plus a body-frame wind (Pipeline._assemble)
        body = got[S_WIND]
        if body:
            wv = val[S_WIND][r]
            ww = (wv[0], wv[1], wv[2])
        else:
            ww = (acfg[A_WIND], acfg[A_WIND + 1], acfg[A_WIND + 2])
        if body or ww[0] != 0.0 or ww[1] != 0.0 or ww[2] != 0.0:
            if got[S_POSE]:   # R(q)^T w (frames.world_to_body_rows)
                x, y, z, q = qx, qy, qz, qw
                vx, vy, vz = ww
                ww = ((1 - 2 * (y * y + z * z)) * vx + 2 * (x * y + z * q) * vy
                      + 2 * (x * z - y * q) * vz,
                      2 * (x * y - z * q) * vx + (1 - 2 * (x * x + z * z)) * vy
                      + 2 * (y * z + x * q) * vz,
                      2 * (x * z + y * q) * vx + 2 * (y * z - x * q) * vy
                      + (1 - 2 * (x * x + y * y)) * vz)
            if body:
                wv = val[S_WIND][r]
                ww = (ww[0] + wv[3], ww[1] + wv[4], ww[2] + wv[5])
            _put(u, K.U_WIND, _mat(acfg, A_POLAR, ww[0], ww[1], ww[2]))
        if acfg[A_GE] != 0.0 and got[S_POSITION]:   # pipeline.ground_effect_rows
            h0, h1, h2 = acfg[A_HUB], acfg[A_HUB + 1], acfg[A_HUB + 2]
            if got[S_POSE]:
                x, y, z, q = qx, qy, qz, qw
                hz = (2 * (x * z - y * q) * h0 + 2 * (y * z + x * q) * h1
                      + (1 - 2 * (x * x + y * y)) * h2)
            else:
                hz = h2
            rad = acfg[A_RADIUS]
            height = max(val[S_POSITION][r, 2] + hz - acfg[A_GROUND], acfg[A_GMIN] * rad)
            u[K.U_GE] = (rad / (4.0 * height)) ** 2


@_njit
def step(icfg, cfg, elem, t_alpha, t_mach, t_cl, t_cd, y, t0, t1, ST, VA, maxlen, hold, has_rate,
         acfg, m0, horizon):
    """Run `Pipeline.advance` from t0 to t1 in one call, or the part the inputs already fix.

    t0, t1 integer ns, t1 >= t0, inside MAX_CATCHUP. n = ceil((t1 − t0) / dt_max) RK4 steps
    over input rows at the half steps (`input_rows`), Ω for the step size from the controls at
    t0 (the nominal one with the free rotor speed). y is the state after the first m0 of those
    steps (m0 = 0: the state at t0). With horizon < 0: the remaining steps, the state check of
    `Pipeline._checked` (code 1 non-finite, 2 angle, 3 rate: the caller resets, since the reset
    state needs `Rotor.equilibrium_state`) and the loads at t1 packed (`P_*`, as
    `OutputBlock.from_arrays`); with a code != 0 the packed output is that of the unchecked
    state (the caller replaces it). With horizon >= 0 (ns): only the steps whose input rows all
    lie before it (never the last step), no check, no output.
    Returns (y, code, n, steps done so far, input row at t1, packed); the last two are empty
    for a partial call. The steps are those of the whole call, so the parts give its numbers.
    """
    N = icfg[1]
    if t1 > t0:
        om0 = acfg[A_OMEGA]
        if acfg[A_FREE] == 0.0 and ST[S_OMEGA].size > 0:
            ov, _, oc = K.interp_rows(ST[S_OMEGA], VA[S_OMEGA], np.full(1, float(t0)),
                                      np.full(1, t1), maxlen[S_OMEGA], 1e9, hold[S_OMEGA])
            if oc[0] > 0:
                om0 = ov[0, 0]
        st = acfg[A_STEP]   # Rotor.time_step: one azimuth step, 5 ms for a (nearly) stopped rotor
        ts = st / abs(om0) if abs(om0) > st / 0.005 else 0.005
        span = (t1 - t0) / 1e9
        n = max(1, math.ceil(span / ts - 1e-9))
        dt = span / n
        half = 0.5 * dt * 1e9
        m1 = n
        if horizon >= 0:   # steps whose rows (up to row 2 (s + 1)) are all before the horizon
            m1 = m0
            while m1 < n - 1 and float(t0) + (2 * m1 + 2) * half < float(horizon):
                m1 += 1
            if m1 == m0:
                return y, 0, n, m0, np.empty(0), np.empty(0)
        # rows 2 m0 .. 2 m1 of the whole call's 2n + 1 (the same times: t0 + j·dt/2, the last t1)
        times = float(t0) + np.arange(2 * m0, 2 * m1 + 1) * half
        if m1 == n:
            times[-1] = float(t1)
        U = np.empty((times.size, K.NU))
        input_rows(ST, VA, maxlen, hold, has_rate, acfg, times, t1, U)
        y = K.integrate(icfg, cfg, elem, t_alpha, t_mach, t_cl, t_cd, y, dt, m1 - m0, U)
        if horizon >= 0:
            return y, 0, n, m1, np.empty(0), np.empty(0)
        u1 = U[times.size - 1].copy()
    else:
        n = 0
        U = np.empty((1, K.NU))
        input_rows(ST, VA, maxlen, hold, has_rate, acfg, np.full(1, float(t1)), t1, U)
        u1 = U[0].copy()
        y = y.copy()
    code = K.state_code(y, N, acfg[A_MAX_ANGLE], acfg[A_MAX_RATE])
    return y, code, n, n, u1, pack(icfg, cfg, elem, t_alpha, t_mach, t_cl, t_cd, y, u1, acfg)


@_njit
def pack(icfg, cfg, elem, t_alpha, t_mach, t_cl, t_cd, y, u, acfg):
    """Evaluate the loads at state y and input row u and pack the output (`P_*`).

    `Pipeline._output` with the kernel, laid out as `OutputBlock.from_arrays` does (published
    hub frame, interleaved joints).
    """
    N = icfg[1]
    j = 3 * N + 1
    out = np.zeros(K.NO)
    pitch = np.empty((2, N))
    dy = np.empty(y.size)
    work = np.empty((K.NW, elem.shape[1]))
    # a run-time True: a literal would compile `evaluate` once more (see kernel.integrate)
    loads = N > 0
    K.evaluate(icfg, cfg, elem, t_alpha, t_mach, t_cl, t_cd, y, u, dy, out, pitch, loads, work)
    P = np.empty(P_JOINTS + 2 * j)
    f = _mat(acfg, A_FOUT, out[K.O_F], out[K.O_F + 1], out[K.O_F + 2])
    mo = _mat(acfg, A_MOUT, out[K.O_M], out[K.O_M + 1], out[K.O_M + 2])
    _put(P, P_FORCE, f)
    _put(P, P_MOMENT, mo)
    # the integrated Ω with the free rotor speed (DESIGN §8), else the controls' Ω
    om = y[4 * N + 4] if icfg[5] != 0 else u[K.U_OM]
    P[P_THRUST] = -out[K.O_F + 2]
    P[P_TORQUE] = out[K.O_M + 2]
    P[P_POWER] = out[K.O_M + 2] * om
    P[P_INFLOW:P_INFLOW + 3] = y[4 * N + 1:4 * N + 4]
    P[P_CONING] = np.mean(y[:N])
    pos = P[P_JOINTS:P_JOINTS + j]
    vel = P[P_JOINTS + j:P_JOINTS + 2 * j]
    for k in range(N):
        pos[3 * k], pos[3 * k + 1], pos[3 * k + 2] = y[k], y[N + k], pitch[0, k]
        vel[3 * k], vel[3 * k + 1], vel[3 * k + 2] = y[2 * N + k], y[3 * N + k], pitch[1, k]
    pos[j - 1] = y[4 * N] % (2.0 * math.pi)
    vel[j - 1] = om
    finite = True
    for i in range(6):
        finite = finite and math.isfinite(P[i])
    for i in range(P_JOINTS, P.size):
        finite = finite and math.isfinite(P[i])
    P[P_FINITE] = 1.0 if finite else 0.0
    return P
