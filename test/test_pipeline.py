"""The shared input-to-step pipeline: block mode equals one-by-one mode, clean start, resets."""
import math

import numpy as np

import required_deps
from rotor_dynamics.core import kernel
from rotor_dynamics.pipeline import NS, Pipeline, grid_time

NAMES = ["collective", "lateral_cyclic", "longitudinal_cyclic", "rotor"]
G = 9.80665


def _feed(pl, t, k):
    """Feed a gentle manoeuvre: collective and cyclic steps, a roll rate, forward speed."""
    s = t / NS
    coll = 0.32 + 0.02 * math.sin(2 * s)
    pl.add_odometry(t, (0.0, 0.0, 0.0, 1.0), (20.0 + s, 0.0, 0.0),
                    (0.1 * math.sin(3 * s), 0.02, 0.0))
    pl.add_imu(t, (0.1 * math.sin(3 * s), 0.02, 0.0), (0.3, 0.0, G))
    if k % 4 == 0:
        pl.add_controls(t, NAMES, [coll, 0.01, 0.03 * s, 0.0], [0.0, 0.0, 0.0, 27.0])


@required_deps.skip_unless("numba kernel")   # block mode needs it; skips only under the hatch
def test_advance_many_equals_advance_one_by_one():
    """Check that advance_many equals advance one by one.

    advance_many (inputs fed ahead, one compiled call) gives what advance gives when only the
    samples stamped <= t have been fed: the same operations, so equal to round-off (1e-12).
    """
    params = {"num_elements": 8, "inflow_model": "pitt_peters"}
    rate = 50.0
    a, b = Pipeline(params), Pipeline(params)
    b.hold_inputs()
    ts = [grid_time(k, rate) for k in range(1, 101)]
    samples = [(k * NS // 200, k) for k in range(0, 401)]
    # a: causal feeding; b: first instant alone, then everything ahead and one block call
    out_a = []
    i = 0
    for t in ts:
        while i < len(samples) and samples[i][0] <= t:
            _feed(a, *samples[i])
            i += 1
        out_a.append(a.advance(t))
    for s in samples:
        if s[0] <= ts[0]:
            _feed(b, *s)
    first = b.advance(ts[0])
    for s in samples:
        if s[0] > ts[0]:
            _feed(b, *s)
    out_b = [first]
    for lo in range(1, len(ts), 33):   # several blocks: the state carries over between them
        block = b.advance_many(ts[lo:lo + 33])
        out_b += [block.output(j) for j in range(len(block))]
    assert b.health.time_jumps == 0 and b.t_ns == ts[-1]
    for x, y in zip(out_a, out_b):
        assert x.stamp_ns == y.stamp_ns
        for f in ("force", "moment", "positions", "velocities", "inflow"):
            u, v = getattr(x, f), getattr(y, f)
            assert np.allclose(u, v, rtol=1e-12, atol=1e-12 * (np.max(np.abs(u)) + 1e-30)), f


def test_fresh_pipeline_starts_at_equilibrium():
    """Check that a fresh pipeline starts at equilibrium.

    Hover with constant inputs: starting at Rotor.equilibrium_state, coning and mean lag stay
    put from the first output on (a start from β = ζ = 0 rings the lightly damped lag mode for
    seconds: several degrees). Bound: 1e-4 rad, far below that ringing, above the 1P ripple of
    the 3° shaft tilt in the default parameters' hub-body axes (gravity is not along the shaft).
    """
    pl = Pipeline({"num_elements": 8, "lag_damper": 0.0})
    outs = []
    for k in range(0, 101):   # inputs at 100 Hz, fed causally, outputs at 50 Hz
        for t in (grid_time(2 * k, 100.0), grid_time(2 * k + 1, 100.0)):
            pl.add_odometry(t, (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
            pl.add_imu(t, (0.0, 0.0, 0.0), (0.0, 0.0, G))
            pl.add_controls(t, NAMES, [0.32, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 27.0])
        outs.append(pl.advance(grid_time(k, 50.0)))
    N = pl.rotor.N
    lag = np.array([o.positions[1:3 * N:3].mean() for o in outs])
    coning = np.array([o.coning for o in outs])
    assert coning[0] > 0.01 and lag[0] > 0.0
    assert np.max(np.abs(coning - coning[0])) < 1e-4
    assert np.max(np.abs(lag - lag[0])) < 1e-4


def test_reset_goes_to_equilibrium_and_is_reported():
    """A state driven non-finite is replaced by the equilibrium at that instant, and reported."""
    pl = Pipeline({"num_elements": 8})
    for k in range(0, 24):
        t = k * NS // 100
        pl.add_odometry(t, (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        pl.add_imu(t, (0.0, 0.0, 0.0), (0.0, 0.0, G))
        pl.add_controls(t, NAMES, [0.32, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 27.0])
    good = pl.advance(grid_time(10, 50.0))
    pl.y = np.full_like(pl.y, np.nan)
    out = pl.advance(grid_time(11, 50.0))
    assert pl.health.resets == 1 and "non-finite" in pl.health.last_error
    assert np.all(np.isfinite(out.positions)) and abs(out.coning - good.coning) < 1e-3


def test_gravity_from_the_odometry_quaternion_is_the_seeds_eq_42():
    """Check that gravity from the odometry quaternion is the seed's eq. 42.

    No IMU, no accel, the aircraft at rest: the pipeline's a − g comes from the odometry
    attitude (REP-103 quaternion, FLU) and must equal −g(A1, A2, A3) of eqs. 41-42 for the same
    pitch θ_a (nose up) and roll φ_a (right wing down) with the shaft tilted i forward. Exact
    rotations on both sides, so round-off (1e-12).
    """
    from rotor_dynamics.frames import gravity_components

    i = 0.05
    pl = Pipeline({"shaft_tilt_forward": i, "num_elements": 4})
    theta_a, phi_a = 0.2, -0.3
    # body FLU -> world ENU: R = Ry(−θ_a) Rx(φ_a) (nose-up pitch is negative about y-left)
    qy = (0.0, math.sin(-theta_a / 2), 0.0, math.cos(-theta_a / 2))
    qx = (math.sin(phi_a / 2), 0.0, 0.0, math.cos(phi_a / 2))
    x1, y1, z1, w1 = qy
    x2, y2, z2, w2 = qx
    q = (w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
         w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2)
    pl.add_odometry(0, q, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    row = pl.input_table(np.array([0]), 0)[0]
    a_minus_g = row[kernel.U_A:kernel.U_A + 3] - row[kernel.U_G:kernel.U_G + 3]
    assert np.allclose(a_minus_g, -gravity_components(theta_a, phi_a, pl.params["gravity"], i),
                       atol=1e-12)


def test_add_controls_many_equals_one_by_one():
    """Check that add_controls_many equals add_controls one by one.

    The evaluator's batched controls feeding leaves the pipeline exactly as add_controls one by
    one does: the same held samples, control state, rate flags, refusals and unknown joints, with
    NaNs, wrong lengths, messages without velocities or positions, unknown and repeated joints.
    """
    rng = np.random.default_rng(3)
    other = ["collective", "rotor", "tail_rotor", "collective"]
    payloads, stamps = [], []
    for k in range(300):
        pos, vel = (list(rng.uniform(-0.3, 0.3, 4)),
                    list(rng.uniform(-1, 1, 3)) + [27.0 + rng.uniform(-1, 1)])
        kind = (k // 7) % 6
        names = other if kind == 4 else NAMES
        if kind == 1:
            vel = []
        elif kind == 2:
            pos = []
        elif kind == 3 and k % 3 == 0:
            pos[1] = math.nan
        elif kind == 5 and k % 2:
            vel = vel[:2]
        payloads.append((names, pos, vel))
        stamps.append(10 * NS + k * NS // 200)
    a, b = Pipeline({}), Pipeline({})
    a.hold_inputs()
    b.hold_inputs()
    refused_a = sum(not a.add("controls", t, p)[0] for t, p in zip(stamps, payloads))
    refused_b = b.add_controls_many(np.array(stamps), payloads)
    assert refused_a == refused_b > 0
    for sa, sb in ((a.controls, b.controls), (a._rate_flags, b._rate_flags),
                   (a.rotor_speed, b.rotor_speed)):
        assert sa.stamps == sb.stamps and len(sa.stamps) > 0
        assert np.array_equal(np.array(sa.values), np.array(sb.values))
    assert np.array_equal(a._control_state, b._control_state)
    assert np.array_equal(a._control_has_rate, b._control_has_rate)
    assert (a.health.dropped == b.health.dropped
            and a.health.unknown_joints == b.health.unknown_joints == {"tail_rotor"})


def test_signal_sample_rows_equals_sample_per_row():
    """Check that Signal.sample_rows equals sample per row.

    Signal.sample_rows (one compiled call for a block) and Signal.sample (one limit, the node's
    path) give, row by row, exactly the numbers of the rule written out in numpy: inside the
    samples, before the first, after the last (held slope for `hold_ns`, then zero), with one
    sample, and with the `maxlen` window cutting in.
    """
    from rotor_dynamics.pipeline import Signal
    rng = np.random.default_rng(11)
    sig = Signal(maxlen=5)
    sig.capacity = None
    sig.hold_ns = 0.05 * NS
    stamps = np.cumsum(rng.integers(1, 4 * NS // 100, 40)) + NS
    for t in stamps:
        sig.add(int(t), rng.normal(size=3))
    times = np.sort(rng.uniform(stamps[0] - NS // 10, stamps[-1] + NS // 10, 300))
    # window binds
    limits = np.maximum(times.astype(np.int64), stamps[0]) + rng.integers(0, 3 * NS // 10, 300)
    limits[:10] = stamps[0]                 # one sample seen
    limits = np.maximum.accumulate(limits)
    val, sl, cnt = sig.sample_rows(times, limits)
    held_t, held_v = np.array(sig.stamps), np.array(sig.values)

    def reference(time, limit):
        """Apply the documented rule in plain numpy, one row: the last maxlen samples <= limit."""
        n = np.searchsorted(held_t, limit, side="right")
        ts, vs = held_t[max(0, n - 5):n].astype(float), held_v[max(0, n - 5):n]
        if ts.size == 1:
            return vs[0], np.zeros(3)
        i = min(max(np.searchsorted(ts, time, side="right") - 1, 0), ts.size - 2)
        dv = vs[i + 1] - vs[i]
        value = vs[i] + dv / ((ts[i + 1] - ts[i])
                              / NS) * (min(max(time - ts[i], 0.0), ts[i + 1] - ts[i]) / NS)
        slope = dv / (float(held_t[max(0, n - 5):n][i + 1] - held_t[max(0, n - 5):n][i]) / NS)
        return value, (np.zeros(3) if time - ts[-1] > 0.05 * NS else slope)

    checked = 0
    for r in range(times.size):
        got = sig.sample(times[r:r + 1], int(limits[r]))
        assert cnt[r] == np.searchsorted(stamps, limits[r], side="right")
        if got is not None:
            want = reference(times[r], limits[r])
            assert np.array_equal(val[r], got[0][0]) and np.array_equal(sl[r], got[1][0]), r
            assert np.array_equal(got[0][0], want[0]) and np.array_equal(got[1][0], want[1]), r
            checked += 1
    assert checked > 250 and np.any(cnt == 1) and np.any(cnt > 5)
    assert np.any(np.all(sl == 0, 1) & (cnt > 1))   # the hold expired on some rows


def test_held_rate_stops_when_the_input_goes_stale():
    """Check that a held rate stops when the input goes stale.

    Controls sent at 0, 4 and 5 s (Ω 27, 27, 24 rad/s), then nothing: Ω̇ is the last slope,
    −3 rad/s², while the sample is fresh (within input_timeout = 0.5 s) and exactly 0 after,
    with Ω held at 24. Holding the slope for ever (the old rule) gave Ω̇ = −3 at 30 s, which
    moves the UH-60 mean lag from +1.1° to −1.8°. The kernel U_OMD column is the truth here:
    Ω̇ is the derivative of a constant once the signal is held.
    """
    from rotor_dynamics.core import kernel
    pl = Pipeline({"inflow_model": "uniform", "num_elements": 4, "input_timeout": 0.5})
    t0 = 10 * NS
    for t, om in ((0, 27.0), (4 * NS, 27.0), (5 * NS, 24.0)):
        pl.add_controls(t0 + t, ["collective", "rotor"], [0.3, 0.0], [0.0, om])
    times = t0 + np.array([5.2, 5.5, 5.51, 6.0, 30.0]) * NS
    U = pl.input_table(times, int(times[-1]))
    assert np.allclose(U[:, kernel.U_OM], 24.0)
    assert np.allclose(U[:2, kernel.U_OMD], -3.0, rtol=1e-12)
    assert np.all(U[2:, kernel.U_OMD] == 0.0)
    rows = pl.input_rows(times, times.astype(np.int64))
    assert np.array_equal(rows, U)
