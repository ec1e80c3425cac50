"""The node's compiled output step (`core.live`, `Pipeline.advance_live`) against its reference.

`Pipeline.advance` (Python input rows: `Signal.sample` and `Pipeline._assemble`; then the kernel
and `OutputBlock.from_arrays`) is the reference the compiled step replaces on the node's path.
Both do the same floating-point operations except the 3x3 frame products (numpy matmul against
explicit sums) and the order of a few additions, so the input rows agree to round-off (~1e-16)
and one output interval, which integrates those rows through ~15 RK4 steps, to well inside
1e-12 of each quantity's scale. The frame conversion is also held to rotations written out by
hand (TM-100023 eq. 4a and the ROS frames of DESIGN §3), not only to the reference.
"""
import math

import numpy as np
import pytest

import required_deps
from rotor_dynamics.core import kernel, live
from rotor_dynamics.core.schema import defaults
from rotor_dynamics.pipeline import NS, Pipeline, Signal

pytestmark = required_deps.skip_unless("numba kernel")   # only under ROTOR_DYNAMICS_ALLOW_SKIPS=1

T0 = 1_765_000_000 * NS        # a present-day epoch: float ns lose 256 ns here, as live
JOINTS = ["collective", "lateral_cyclic", "longitudinal_cyclic", "rotor"]
OUTPUTS = ("force", "moment", "positions", "velocities", "inflow", "thrust", "torque", "power",
           "coning")

# Every branch of the input assembly: IMU / accel / odometry for a - g, lever arm, gravity
# convention, cw mirror, shaft tilts, wind in the world and the body, the wind parameter, the
# ground effect, the free rotor speed with drive torque, controls with and without velocities.
CASES = {
    "ccw_imu_lever_world_wind": (
        {"shaft_tilt_forward": 0.05, "shaft_tilt_lateral": 0.02, "imu_position": [0.3, -0.1, 0.5],
         "hub_position": [0.4, 0.1, 1.7]},
        {"odom", "imu", "controls_vel", "wind_world"}),
    "cw_fpl_accel_body_wind_ground": (
        {"rotation_direction": "cw", "hinge_sequence": "FPL", "hinge_separation": 0.3,
         "shaft_tilt_forward": 0.07, "imu_includes_gravity": False, "inflow_model": "uniform",
         "ground_effect_model": "cheeseman_bennett", "ground_height": 1.0},
        {"odom", "imu", "accel", "controls_pos", "wind_body"}),
    "free_speed_odometry_only_wind_parameter": (
        {"rotor_speed_mode": "free", "drivetrain_inertia": 500.0,
         "wind_velocity": [3.0, -2.0, 0.5], "inflow_model": "pitt_peters",
         "shaft_tilt_lateral": -0.03},
        {"odom", "controls_vel", "torque"}),
    "imu_only_nan_velocities_prescribed": (
        {"inflow_model": "prescribed", "inflow_ratio": 0.04, "hinge_sequence": "FLP",
         "hinge_separation": 0.2},
        {"imu", "controls_nan"}),
}


def _feed(pipelines, rng, t_ns, topics):
    """Feed one random message per topic at t_ns, the same into every pipeline (node's `add`)."""
    msgs = []
    if "odom" in topics:
        q = np.array([0.05, -0.08, 0.3, 1.0]) + 0.02 * rng.standard_normal(4)
        msgs.append(("odom", (tuple(q), tuple(rng.uniform(-20, 20, 3)),
                              tuple(rng.uniform(-0.3, 0.3, 3)), "odom", "base_link",
                              (1.0, 2.0, 9.0 + rng.uniform(-1, 1)))))
    if "imu" in topics:
        msgs.append(("imu", (tuple(rng.uniform(-0.3, 0.3, 3)),
                             tuple(np.array([0, 0, 9.8]) + rng.uniform(-2, 2, 3)))))
    if "accel" in topics:
        msgs.append(("accel", (tuple(rng.uniform(-2, 2, 3)), tuple(rng.uniform(-0.5, 0.5, 3)))))
    pos = [0.3 + 0.02 * rng.standard_normal(), 0.03 * rng.standard_normal(),
           0.03 * rng.standard_normal(), 0.0]
    vel = list(rng.uniform(-0.2, 0.2, 3)) + [27.0 + rng.uniform(-1, 1)]
    if "controls_vel" in topics:
        eff = [0.0, 0.0, 0.0, 6e4 + 1e4 * rng.standard_normal()] if "torque" in topics else []
        msgs.append(("controls", (JOINTS, pos, vel, eff)))
    if "controls_pos" in topics:
        msgs.append(("controls", (JOINTS, pos, [], [])))
    if "controls_nan" in topics:
        vel[rng.integers(0, 3)] = math.nan
        msgs.append(("controls", (JOINTS, pos, vel, [])))
    if "wind_world" in topics:
        msgs.append(("wind", (tuple(rng.uniform(-5, 5, 3)), "odom")))
    if "wind_body" in topics:
        msgs.append(("wind", (tuple(rng.uniform(-5, 5, 3)), "base_link")))
    for kind, payload in msgs:
        for pl in pipelines:
            assert pl.add(kind, t_ns, payload)[0]


def _case(name):
    """Return (parameters, topics) of CASES[name]: the schema defaults with the case's values."""
    over, topics = CASES[name]
    p = defaults()
    p.update(over)
    return p, topics


def _fed_pipeline(name, seed, samples):
    """Return a pipeline of case `name` fed `samples` instants 5 ms apart, and its generator."""
    p, topics = _case(name)
    pl = Pipeline(p)
    rng = np.random.default_rng(seed)
    for j in range(samples):
        _feed((pl,), rng, T0 + j * NS // 200, topics)
    return pl, rng


def _scale_close(actual, reference, what, rtol=1e-12):
    """|actual - reference| <= rtol · (largest |reference| component of the quantity)."""
    actual, reference = np.atleast_1d(actual), np.atleast_1d(reference)
    scale = max(float(np.max(np.abs(reference))), 1e-300)
    err = float(np.max(np.abs(actual - reference)))
    assert err <= rtol * scale, f"{what}: {err:.3e} > {rtol:g} x {scale:.3e}"


@pytest.mark.parametrize("name", list(CASES))
def test_advance_live_equals_advance(name):
    """Truth: `Pipeline.advance` (the reference).

    Two pipelines get the same random messages at ~200 Hz with jittered stamps; at each 50 Hz
    instant the live one starts from the reference's state (so only one interval's round-off is
    compared, not a trajectory's growth). The step count must be equal, the state within 1e-12
    of its scale, every output within 1e-10 of its scale. Why not 1e-12 for the outputs: the
    input rows differ by ~1e-16 (held to 1e-13 below), but one interval's RK4 steps through the
    stiff blade equations amplify that; measured worst case, the free rotor speed driven by a
    noisy torque: lag rate off by 7e-13 rad/s, hub moment by 1.3e-7 N·m of 1.1e4 (1.2e-11). The
    compiled stages themselves are held to 1e-12/1e-13 by the next tests. A sign or index slip
    in any assembly branch, a wrong packed slot or interleaving, or a different step count
    would be off by O(1).
    """
    p, topics = _case(name)
    ref, fast = Pipeline(p), Pipeline(p)
    rng = np.random.default_rng(list(CASES).index(name))
    fallbacks = []
    python_advance = fast.advance
    fast.advance = lambda t_ns: fallbacks.append(t_ns) or python_advance(t_ns)
    t = T0
    for k in range(1, 13):
        t_out = T0 + k * NS // 50
        while t <= t_out + NS // 400:   # a message stamped after the instant is queued: not used
            _feed((ref, fast), rng, t, topics)
            t += NS // 200 + int(rng.integers(-400_000, 400_000))
        if k > 1:
            fast.y = ref.y.copy()
        a, b = ref.advance(t_out), fast.advance_live(t_out)
        assert b.packed is not None and b.stamp_ns == a.stamp_ns == t_out and b.names == a.names
        for f in OUTPUTS:
            _scale_close(getattr(b, f), getattr(a, f), f"{name} instant {k} {f}", rtol=1e-10)
        _scale_close(fast.y, ref.y, f"{name} state")
        assert fast.health.steps == ref.health.steps and fast.t_ns == ref.t_ns == t_out
        assert b.packed[live.P_FINITE] == 1.0
    assert fallbacks == [T0 + NS // 50]   # only the first instant (equilibrium start) not compiled


@pytest.mark.parametrize("name", list(CASES))
def test_input_rows_equal_input_table(name):
    """Truth: `Pipeline.input_table` (Signal.sample + _assemble).

    The compiled rows at random times inside and after the held samples, with a random causal
    limit, agree to 1e-13 of each input's scale: the same operations but for the 3x3 frame
    products (round-off ~1e-16); any misplaced column, sign, interpolation index or held slope
    would show as O(1) differences.
    """
    pl, rng = _fed_pipeline(name, 3, 30)
    acfg, maxlen, hold, _ = pl._live_config()
    ST, VA = zip(*[sg.held() for sg in pl._live_signals()])
    # the last limit is after every sample: held values, stale slopes
    for limit in (T0 + 7 * NS // 200, T0 + 29 * NS // 200 + 12345, T0 + 2 * NS):
        times = np.sort(rng.uniform(T0 - 0.01 * NS, limit + 0.9 * NS, 9)).astype(float)
        U = np.empty((times.size, kernel.NU))
        live.input_rows(ST, VA, maxlen, hold, pl._control_has_rate, acfg, times, limit, U)
        U0 = pl.input_table(times, limit)
        for name_, a, b in (("v", kernel.U_V, 3), ("a-g", kernel.U_A, 3), ("w", kernel.U_W, 3),
                            ("wdot", kernel.U_WD, 3), ("omega", kernel.U_OM, 2),
                            ("controls", kernel.U_TH0, 6), ("accs", kernel.U_ACCS, 3),
                            ("wind", kernel.U_WIND, 3), ("drive", kernel.U_QDRIVE, 2)):
            _scale_close(U[:, a:a + b], U0[:, a:a + b], f"{name} U[{name_}]", rtol=1e-13)
        assert np.all(U[:, kernel.U_G:kernel.U_G + 3] == 0.0)   # gravity travels in a - g


@pytest.mark.parametrize("name", list(CASES))
def test_pack_equals_output(name):
    """Truth: `Pipeline._output` (kernel evaluation, then `OutputBlock.from_arrays`).

    For random states and the case's input row, the packed output (frame conversion to the
    published hub frame, interleaved joints, wrapped azimuth, thrust, torque, power, inflow,
    coning) agrees to 1e-12 of each quantity's scale: the same evaluation and the same
    operations but for the 3x3 output products, so only round-off (~1e-16) separates them.
    """
    pl, rng = _fed_pipeline(name, 17, 8)
    acfg = pl._live_config()[0]
    rotor = pl.rotor
    u = pl.input_table(np.array([T0 + 6 * NS // 200]), T0 + 7 * NS // 200)[0]
    for trial in range(5):
        N = rotor.N
        y = rotor.initial_state()
        y[:2 * N] = rng.uniform(-0.15, 0.15, 2 * N)
        y[2 * N:4 * N] = rng.uniform(-2, 2, 2 * N)
        y[4 * N] = rng.uniform(-10, 20)   # unwrapped azimuth: the packing wraps it into [0, 2π)
        y[4 * N + 1:4 * N + 4] = (0.05, 0.01, -0.01)
        if rotor.free:
            y[4 * N + 4] = 26.0
        pl.y = y
        ref = pl._output(T0, u)
        P = live.pack(rotor._icfg, rotor._cfg, rotor._elem, *rotor._table, y, u, acfg)
        got = pl._unpack(T0, P, ref.names)
        for f in OUTPUTS:
            _scale_close(getattr(got, f), getattr(ref, f), f"{name} trial {trial} {f}")
        assert 0.0 <= got.positions[-1] < 2 * math.pi


@pytest.mark.parametrize("cw", [False, True])
def test_frames_against_hand_rotation(cw):
    """Truth: the rotations written out here.

    Level odometry (no IMU), body (FLU) velocity v = (vx, vy, vz) and rates (p, q, r); shaft
    tilts i forward, j lateral. Seed eq. 4a: hub-body = T_j T_i (FLU -> FRD: y, z negated); cw:
    the mirror y -> -y for polar vectors and -(mirror) for axial ones (frames.py). a - g at
    rest is +g up (FLU), so (0, 0, -g) in FRD. The hub_wrench force is the hub-body force with
    y and z negated (published z up along the shaft), mirrored for cw, and the thrust is its z.
    Exact to round-off (1e-13 relative): any sign, transposition or tilt-order slip is O(sin i)
    or more.
    """
    i, j, g = 0.06, -0.04, 9.80665
    vx, vy, vz, pr, qr, rr = 30.0, -4.0, 2.0, 0.1, -0.2, 0.05
    p = defaults()
    p.update({"shaft_tilt_forward": i, "shaft_tilt_lateral": j, "gravity": g,
              "rotation_direction": "cw" if cw else "ccw"})
    pl = Pipeline(p)
    for k in range(4):
        pl.add("odom", T0 + k * NS // 100, ((0.0, 0.0, 0.0, 1.0), (vx, vy, vz), (pr, qr, rr)))
    ci, si, cj, sj = math.cos(i), math.sin(i), math.cos(j), math.sin(j)

    def hub(x, y, z):   # FRD components -> hub-body: T_i then T_j (eq. 4a)
        x1, y1, z1 = ci * x + si * z, y, -si * x + ci * z
        return np.array([x1, cj * y1 + sj * z1, -sj * y1 + cj * z1])

    mirror = np.array([1.0, -1.0, 1.0]) if cw else np.ones(3)
    v_hub = mirror * hub(vx, -vy, -vz)
    w_hub = (-mirror if cw else mirror) * hub(pr, -qr, -rr)
    # a - g = dv/dt + w x v - g (eq. 28; dv/dt = 0 here): +g up plus w x v, in FLU
    amg_hub = mirror * hub(0.0, 0.0, -g)
    wxv = np.cross([pr, qr, rr], [vx, vy, vz])
    amg_hub = amg_hub + mirror * hub(wxv[0], -wxv[1], -wxv[2])
    acfg, maxlen, hold, _ = pl._live_config()
    ST, VA = zip(*[sg.held() for sg in pl._live_signals()])
    U = np.empty((1, kernel.NU))
    live.input_rows(ST, VA, maxlen, hold, pl._control_has_rate, acfg, np.array([T0 + 0.02 * NS]),
                    T0 + NS, U)
    for what, got, want in (("v", U[0, kernel.U_V:kernel.U_V + 3], v_hub),
                            ("w", U[0, kernel.U_W:kernel.U_W + 3], w_hub),
                            ("a-g", U[0, kernel.U_A:kernel.U_A + 3], amg_hub)):
        _scale_close(got, want, f"{what} (cw={cw})", rtol=1e-13)
    # the output side: the packed hub_wrench from a hub-body evaluation of the same state
    rotor = pl.rotor
    y = rotor.initial_state()
    y[:rotor.N] = 0.05
    _, out, _ = rotor.fast_evaluate(y, U[0])
    P = live.pack(rotor._icfg, rotor._cfg, rotor._elem, *rotor._table, y, U[0], acfg)
    f, m = out[kernel.O_F:kernel.O_F + 3], out[kernel.O_M:kernel.O_M + 3]
    f_pub = np.array([f[0], f[1], -f[2]]) if cw else np.array([f[0], -f[1], -f[2]])
    m_pub = np.array([-m[0], -m[1], m[2]]) if cw else np.array([m[0], -m[1], -m[2]])
    _scale_close(P[live.P_FORCE:live.P_FORCE + 3], f_pub, "published force", rtol=1e-13)
    _scale_close(P[live.P_MOMENT:live.P_MOMENT + 3], m_pub, "published moment", rtol=1e-13)
    assert P[live.P_THRUST] == P[live.P_FORCE + 2] and P[live.P_THRUST] > 0.0   # up the shaft


def test_reset_path_equals_advance():
    """Truth: `advance`'s reset (equilibrium at the instant, counted, reported).

    A state with a flap rate beyond MAX_RATE after the step makes the compiled step report code
    3; the live path must reset exactly as the reference (same state, resets, last_error,
    outputs).
    """
    p = defaults()
    ref, fast = Pipeline(p), Pipeline(p)
    rng = np.random.default_rng(5)
    for k in range(12):
        _feed((ref, fast), rng, T0 + k * NS // 200, {"odom", "imu", "controls_vel"})
    ref.advance(T0), fast.advance_live(T0)
    N = ref.rotor.N
    bad = ref.y.copy()
    bad[2 * N] = 2000.0   # rad/s: stays beyond MAX_RATE over 20 ms
    ref.y, fast.y = bad.copy(), bad.copy()
    a, b = ref.advance(T0 + NS // 50), fast.advance_live(T0 + NS // 50)
    assert ref.health.resets == fast.health.resets == 1
    assert fast.health.last_error == ref.health.last_error
    _scale_close(fast.y, ref.y, "reset state")
    for f in ("force", "moment", "positions", "velocities"):
        _scale_close(getattr(b, f), getattr(a, f), f"reset {f}")


def test_signal_held_matches_lists():
    """Truth: the Signal's own lists (`arrays`).

    After in-order adds past the capacity (front drops and buffer compaction), an out-of-order
    insert, a repeated stamp, `extend`, `trim` and `clear`, the views `held` returns equal the
    lists exactly: a stale buffer row would make the compiled step read a sample the reference
    does not have.
    """
    rng = np.random.default_rng(11)
    sg = Signal(maxlen=8)
    t = 0
    for step in range(300):
        t += int(rng.integers(1, 5))
        sg.add(t, rng.standard_normal(3))
        if step == 150:
            sg.add(t - 2, rng.standard_normal(3))   # out of order: inserted
        if step == 160:
            sg.add(sg.stamps[-3], rng.standard_normal(3))   # repeated stamp: replaced
        if step == 200:
            sg.extend([t + 1, t + 2], rng.standard_normal((2, 3)))
            t += 2
        if step == 220:
            sg.trim(t - 3)
        if step == 250:
            sg.clear()
        hs, hv = sg.held()
        st, va = sg.arrays()
        if len(sg.stamps):
            assert np.array_equal(hs, st) and np.array_equal(hv, va), step
        else:
            assert hs.size == 0


def test_scalar_position_rate_equals_position_rates():
    """Truth: `pipeline.position_rates`, the numpy rule the offline evaluator applies to runs.

    Its Python-float twin for the node's per-message path must give the identical numbers (==:
    the same IEEE operations in the same order) for 1, 2 and 3 samples, evenly and unevenly
    spaced (ratio beyond RATE_SPACING_RATIO: the last interval's slope), so live and offline
    control rates cannot drift apart.
    """
    from rotor_dynamics.pipeline import _position_rate, position_rates
    rng = np.random.default_rng(23)
    for trial in range(300):
        M = int(rng.integers(1, 4))
        spacings = [5_000_000, 5_000_123, 2_400_000, 11_000_000, 20_000_000]
        gaps = rng.choice(spacings, M - 1) if M > 1 else []
        stamps = [T0] + [T0 + int(g) for g in np.cumsum(gaps)]
        rows = [rng.standard_normal(6) for _ in range(M)]
        want = position_rates(np.array(stamps, np.int64), np.array([r[:3] for r in rows]))[-1]
        assert _position_rate(stamps, rows) == want.tolist(), (stamps, trial)


@pytest.mark.parametrize("name", list(CASES))
def test_prepared_steps_give_the_same_numbers(name):
    """Truth: `advance_live` without `prepare_live` (itself held to `advance` above).

    The node integrates ahead after every input message that does not complete the next
    instant; the output must be bit for bit the same (==: the same steps on the same rows,
    split in two calls), also when the work must be discarded: a late sample stamped before the
    prepared horizon, a first message on a topic not heard before, a change of the controls'
    has-rate flags, a parameter change. Checks that the prepared work is used in the ordinary
    case, so the test compares something.
    """
    p, topics = _case(name)
    plain, ahead = Pipeline(p), Pipeline(p)
    rng = np.random.default_rng(40 + list(CASES).index(name))
    used = []
    t, k = T0, 0
    ahead.advance_live(T0), plain.advance_live(T0)
    for k in range(1, 16):
        t_out = T0 + k * NS // 50
        while t <= t_out:
            _feed((plain, ahead), rng, t, topics)
            if t < t_out:
                ahead.prepare_live(t_out)
            if k == 5 and t > t_out - NS // 100:   # a late IMU sample, stamped well before now
                for pl in (plain, ahead):
                    pl.add("imu", t_out - 15 * NS // 1000, ((0.1, 0.0, 0.0), (0.0, 0.0, 9.0)))
            if k == 8 and t > t_out - NS // 100:   # a first accel message (a new topic)
                for pl in (plain, ahead):
                    pl.add("accel", t - NS // 1000, ((0.5, 0.0, 0.0), (0.0, 0.1, 0.0)))
            if k == 11 and t > t_out - NS // 100:   # velocities stop: the has-rate flags change
                for pl in (plain, ahead):
                    pl.add("controls", t, (JOINTS[:3], [0.31, 0.01, 0.0], [], []))
            t += NS // 200
        if k == 13:
            for pl in (plain, ahead):
                pl.set_parameters({"lag_damper": 1500.0})
        prepared = ahead._ahead
        had = prepared is not None and prepared[0] == t_out and ahead._ahead_valid(prepared)
        used.append(had)
        a, b = plain.advance_live(t_out), ahead.advance_live(t_out)
        assert np.array_equal(a.packed, b.packed), (name, k)
        assert np.array_equal(plain.y, ahead.y) and plain.health.steps == ahead.health.steps
    assert not used[4] and not used[12]   # the late IMU sample and the parameter change: redone
    if "controls_nan" not in topics:       # (there a random NaN velocity: the flags change often)
        assert sum(used) >= 10, used       # otherwise the prepared work was used
