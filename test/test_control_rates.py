"""Control rates and accelerations (θ̇, θ̈ of collective and cyclic) from the `controls` signal.

How the pipeline builds them (`Pipeline.add_controls`): a control's rate is its JointState
velocity when the latest message gave one, else the slope of its interpolated positions; every
message also adds a sample to the control-rate signal (the velocity, else the 3-point backward
difference of the positions), whose interpolated slope is the acceleration in the kernel's
`U_ACCS`. F-P-L uses θ̈ in the pitch-bearing kinematics (eq. 30's θ̈ terms, C17).

Truths: closed-form derivatives of a sinusoidal collective, with each estimator's own truncation
derived from its stencil, and the blade response to the exact analytic pitch schedule.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotor_dynamics.core import kernel
from rotor_dynamics.pipeline import NS, Pipeline

NAMES = ["collective", "lateral_cyclic", "longitudinal_cyclic", "rotor"]
F_HZ = 1.0
OMEGA = 2 * math.pi * F_HZ
AMP = 0.03  # rad
TH0 = 0.15
H = 0.02  # s, controls at 50 Hz
T_STEP = NS // 50
PARAMS = {
    "hinge_sequence": "FPL",
    "hinge_separation": 0.3,
    "lag_spring": 20000.0,
    "lag_damper": 600.0,
    "num_elements": 8,
    "inflow_model": "uniform",
    "publish_rate": 50.0,
}


def theta(t):
    return TH0 + AMP * np.sin(OMEGA * t)


def theta_d(t):
    return AMP * OMEGA * np.cos(OMEGA * t)


def theta_dd(t):
    return -AMP * OMEGA**2 * np.sin(OMEGA * t)


def feed(pl: Pipeline, n: int, velocities: bool, nan_collective_rate: bool = False) -> np.ndarray:
    """Feed n controls messages at 50 Hz (positions; velocities too, or NaN for collective's)."""
    ts = np.arange(n) * T_STEP
    for t in ts:
        ts_s = t / NS
        vel = [theta_d(ts_s), 0.0, 0.0, 27.0] if velocities else []
        if nan_collective_rate:
            vel = [math.nan, 0.01, -0.02, 27.0]
        pl.add_controls(int(t), NAMES, [theta(ts_s), 0.0, 0.0, 0.0], vel)
    return ts


def interior_rows(ts: np.ndarray, first: int):
    """Return times strictly inside the intervals from sample `first` on, and their intervals."""
    frac = np.array([0.1, 0.37, 0.5, 0.83])
    i = np.repeat(np.arange(first, ts.size - 1), frac.size)
    times = ts[i] + np.tile(frac, ts.size - 1 - first) * T_STEP
    return times.astype(float), i


def test_acceleration_from_velocities_is_their_slope_and_matches_the_second_derivative():
    """Check that acceleration from velocities is their slope and matches the second derivative.

    Collective a sin(ωt) at 1 Hz sent with its velocity at 50 Hz. Inside interval
    [t_i, t_i + h] the acceleration is the slope of the interpolated velocity, (v_{i+1} − v_i)/h,
    which for v = aω cos ωt is exactly θ̈(t_mid) · sin(ωh/2)/(ωh/2) (the difference of two
    cosines): checked to 1e-12 of aω². That is the interpolation's own truncation, so also
    |U_ACCS − θ̈(t_mid)| <= (ωh)²/24 aω² (0.066 %), and the rate is the interpolated velocity.
    """
    pl = Pipeline(PARAMS)
    ts = feed(pl, 60, velocities=True)
    times, i = interior_rows(ts, 0)
    U = pl.input_table(times, int(ts[-1]))
    t_mid = (ts[i] / NS) + H / 2
    x = OMEGA * H / 2
    want = theta_dd(t_mid) * math.sin(x) / x
    scale = AMP * OMEGA**2
    assert np.max(np.abs(U[:, kernel.U_ACCS] - want)) <= 1e-12 * scale
    assert (
        np.max(np.abs(U[:, kernel.U_ACCS] - theta_dd(t_mid)))
        <= (OMEGA * H) ** 2 / 24 * scale * 1.01
    )
    assert np.array_equal(U[:, kernel.U_ACCS + 1 : kernel.U_ACCS + 3], np.zeros((times.size, 2)))
    frac = (times - ts[i]) / T_STEP
    rate = theta_d(ts[i] / NS) * (1 - frac) + theta_d(ts[i + 1] / NS) * frac
    assert np.max(np.abs(U[:, kernel.U_RATES] - rate)) <= 1e-12 * AMP * OMEGA


def test_acceleration_from_positions_only_is_the_3_point_stencil():
    """Check that the acceleration from positions only is the 3-point stencil.

    The same collective sent as positions only. Each message's rate sample is the 3-point
    backward difference r_i = (3θ_i − 4θ_{i−1} + θ_{i−2})/(2h); the slope between two of them,
    the acceleration inside [t_i, t_i + h], is (3θ_{i+1} − 7θ_i + 5θ_{i−1} − θ_{i−2})/(2h²)
    (checked to 1e-9 of aω², the stencil's rounding being ~1e-16/h²). Its Taylor series about
    the interval's middle is θ̈ − (7/24) h² θ⁗ + (1/4) h³ θ⁽⁵⁾ + ...: against the analytic
    θ̈(t_mid) the error is within that (the O(h²) leading term, 0.46 % at 1 Hz and 50 Hz), and
    with the leading term removed what remains is within the h³ term (so the estimator is
    centred on the interval, not lagging by h/2, which would leave an O(h) error of 6 %). The
    rate stays the slope of the interpolated positions.
    """
    pl = Pipeline(PARAMS)
    ts = feed(pl, 60, velocities=False)
    times, i = interior_rows(ts, 2)
    U = pl.input_table(times, int(ts[-1]))
    th = theta(ts / NS)
    stencil = (3 * th[i + 1] - 7 * th[i] + 5 * th[i - 1] - th[i - 2]) / (2 * H * H)
    scale = AMP * OMEGA**2
    assert np.max(np.abs(U[:, kernel.U_ACCS] - stencil)) <= 1e-9 * scale
    t_mid = ts[i] / NS + H / 2
    err = U[:, kernel.U_ACCS] - theta_dd(t_mid)
    lead = -(7.0 / 24.0) * H**2 * AMP * OMEGA**4 * np.sin(OMEGA * t_mid)
    next_term = 0.25 * H**3 * AMP * OMEGA**5
    assert np.max(np.abs(err)) <= (7.0 / 24.0) * (OMEGA * H) ** 2 * scale + next_term * 1.1
    assert np.max(np.abs(err - lead)) <= next_term * 1.1
    assert np.max(np.abs(U[:, kernel.U_RATES] - (th[i + 1] - th[i]) / H)) <= 1e-9 * AMP * OMEGA


def test_nan_velocity_of_one_joint_is_not_known_and_never_drops_the_message():
    """Check that a NaN velocity of one joint is not known and never drops the message.

    DESIGN §4: a JointState carrying `rotor` with a NaN collective velocity is accepted (nothing
    dropped); the collective's rate comes from its positions (the interval slope, truth: the
    positions sent), the cyclic rates from their velocities (0.01, −0.02 exactly, not zeros) and Ω
    from the rotor velocity. An infinite velocity is still bad input and drops the message; a NaN
    rotor velocity leaves Ω as it was.
    """
    pl = Pipeline(PARAMS)
    ts = feed(pl, 10, velocities=False, nan_collective_rate=True)
    assert pl.health.dropped["controls"] == 0 and len(pl.controls.stamps) == 10
    times, i = interior_rows(ts, 0)
    U = pl.input_table(times, int(ts[-1]))
    th = theta(ts / NS)
    assert np.max(np.abs(U[:, kernel.U_RATES] - (th[i + 1] - th[i]) / H)) <= 1e-9 * AMP * OMEGA
    assert np.all(U[:, kernel.U_RATES + 1] == 0.01) and np.all(U[:, kernel.U_RATES + 2] == -0.02)
    assert np.all(U[:, kernel.U_OM] == 27.0)
    t = int(ts[-1]) + T_STEP
    pl.add_controls(t, NAMES, [TH0, 0.0, 0.0, 0.0], [math.inf, 0.0, 0.0, 27.0])
    assert pl.health.dropped["controls"] == 1
    pl.add_controls(t, NAMES, [TH0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, math.nan])
    assert pl.health.dropped["controls"] == 1 and len(pl.rotor_speed.stamps) == 10


def test_batched_controls_with_nan_velocities_equal_one_by_one():
    """Check that batched controls with NaN velocities equal one by one.

    add_controls_many == add_controls one by one, exactly, with NaN velocities mixed in (per
    joint, in repeated joints, in `rotor`), messages without velocities, and joints missing from
    some messages: the same held samples, rate flags, control-rate samples, Ω samples, counts.
    """
    rng = np.random.default_rng(8)
    payloads, stamps = [], []
    for k in range(240):
        names = NAMES if (k // 9) % 3 else ["collective", "rotor", "collective"]
        pos = list(rng.uniform(-0.3, 0.3, len(names)))
        vel = list(rng.uniform(-1, 1, len(names)))
        for j in range(len(names)):
            if rng.random() < 0.3:
                vel[j] = math.nan
        if (k // 5) % 4 == 1:
            vel = []
        payloads.append((names, pos, vel))
        stamps.append(5 * NS + k * NS // 100 + int(rng.integers(0, NS // 300)))
    a, b = Pipeline({}), Pipeline({})
    a.hold_inputs()
    b.hold_inputs()
    refused_a = sum(not a.add("controls", t, p)[0] for t, p in zip(stamps, payloads))
    refused_b = b.add_controls_many(np.array(stamps), payloads)
    assert refused_a == refused_b == 0
    for sa, sb in (
        (a.controls, b.controls),
        (a._rate_flags, b._rate_flags),
        (a.rotor_speed, b.rotor_speed),
        (a.control_rates, b.control_rates),
    ):
        assert sa.stamps == sb.stamps and len(sa.stamps) > 0
        assert np.array_equal(np.array(sa.values), np.array(sb.values))
    assert np.array_equal(a._control_state, b._control_state)
    assert np.array_equal(a._control_has_rate, b._control_has_rate)
    assert 0 < len(a.rotor_speed.stamps) < len(stamps)


def fpl_flap_errors(velocities: bool, step_ns: int, exact_positions: bool):
    """Max |β, ζ error| against the exact-schedule run: (pipeline's U_ACCS, U_ACCS zeroed)."""
    pl = Pipeline(PARAMS)
    pl.hold_inputs()  # more samples than a live buffer holds
    ts = np.arange(int(1.52 * NS) // step_ns + 1) * step_ns
    A1, B1 = 0.02, -0.015
    for t in ts:
        s = t / NS
        vel = [
            theta_d(s),
            A1 * OMEGA * math.cos(OMEGA * s),
            B1 * OMEGA * -math.sin(OMEGA * s),
            27.0,
        ]
        pl.add_controls(
            int(t),
            NAMES,
            [theta(s), A1 * math.sin(OMEGA * s), B1 * math.cos(OMEGA * s), 0.0],
            vel if velocities else [math.nan, math.nan, math.nan, 27.0],
        )
        pl.add_odometry(int(t), (0.0, 0.0, 0.0, 1.0), (15.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    rotor = pl.rotor
    t0, t1 = 0.06, 1.46
    dt = rotor.time_step(27.0)
    n = int((t1 - t0) / dt)
    times = t0 + np.arange(2 * n + 1) * (dt / 2)
    # each row sees the samples up to the one at or after it: interpolated, as an output instant
    # at that sample sees them (the interpolation window is the last 64 samples of the limit)
    limits = ts[np.searchsorted(ts, times * NS, side="left")]
    U = pl.input_rows(times * NS, limits)
    exact = U.copy()
    cols = {
        kernel.U_TH0: theta(times),
        kernel.U_RATES: theta_d(times),
        kernel.U_ACCS: theta_dd(times),
        kernel.U_A1S: A1 * np.sin(OMEGA * times),
        kernel.U_RATES + 1: A1 * OMEGA * np.cos(OMEGA * times),
        kernel.U_ACCS + 1: -A1 * OMEGA**2 * np.sin(OMEGA * times),
        kernel.U_B1S: B1 * np.cos(OMEGA * times),
        kernel.U_RATES + 2: -B1 * OMEGA * np.sin(OMEGA * times),
        kernel.U_ACCS + 2: -B1 * OMEGA**2 * np.cos(OMEGA * times),
    }
    for j, c in cols.items():
        exact[:, j] = c
    if exact_positions:
        U[:, kernel.U_TH0 : kernel.U_B1S + 1] = exact[:, kernel.U_TH0 : kernel.U_B1S + 1]
    no_acc = U.copy()
    no_acc[:, kernel.U_ACCS : kernel.U_ACCS + 3] = 0.0
    y0 = rotor.equilibrium_state(rotor.inputs_from_vector(exact[0]))

    def history(rows):
        y, out = y0.copy(), []
        for k in range(n):
            y = rotor.integrate(y, dt, 1, rows[2 * k : 2 * k + 3])
            out.append(y[: 2 * rotor.N].copy())
        return np.array(out)

    truth = history(exact)
    return np.max(np.abs(history(U) - truth)), np.max(np.abs(history(no_acc) - truth))


@pytest.mark.parametrize("velocities", [True, False], ids=["with velocities", "positions only"])
def test_fpl_response_to_moving_controls_needs_the_pitch_acceleration(velocities):
    """Check that the FPL response to moving controls needs the pitch acceleration.

    Truth: the F-P-L blades (flap and lag) integrated with the exact analytic pitch schedule
    (θ, θ̇, θ̈ of a 1 Hz collective and cyclic at every RK stage), in 15 m/s forward flight.

    (1) With the exact positions, the pipeline's rates and accelerations from 50 Hz controls
    follow it to a small fraction of the error that zero accelerations (the pipeline before)
    leave: < 1/20 (measured 1/120 with velocities, 1/90 from positions only).
    (2) Everything from the pipeline (positions interpolated too): the error converges at second
    order with the sample rate (50 -> 200 Hz: the truncation of linear interpolation, h²; ratio
    > 8 of the ideal 16; measured 16.0), while with zero accelerations it does not converge
    (> 0.8 of itself: θ̈ missing is an O(1) error, the issue's 3.7e-4 rad at ~1 Hz of the
    multibody check).
    """
    err, err0 = fpl_flap_errors(velocities, T_STEP, exact_positions=True)
    assert err0 > 5e-5 and err < err0 / 20, (err, err0)
    e50, z50 = fpl_flap_errors(velocities, T_STEP, exact_positions=False)
    e200, z200 = fpl_flap_errors(velocities, T_STEP // 4, exact_positions=False)
    assert e50 / e200 > 8, (e50, e200)
    assert z200 > 0.8 * z50 and z200 > 10 * e200, (z50, z200, e200)


@pytest.mark.parametrize("velocities", [True, False], ids=["with velocities", "positions only"])
def test_published_pitch_rate_is_the_control_rate(velocities):
    """Check that the published pitch rate is the control rate.

    blade_states' pitch velocity of every blade, at output instants on the controls' stamps
    (collective only, K1 = K2 = 0, so θ̇_k = θ̇0): with velocities exactly the velocity sent
    (truth: aω cos ωt, 1e-12); from positions only, the slope of the last interval
    (θ_k − θ_{k−1})/h (the held slope at the newest sample, causal), which is within the
    midpoint truncation aω³h²/24 of θ̇(t_k − h/2).
    """
    pl = Pipeline(PARAMS)
    ts = np.arange(30) * T_STEP
    for t in ts:
        pl.add_controls(
            int(t),
            NAMES,
            [theta(t / NS), 0.0, 0.0, 0.0],
            [theta_d(t / NS), 0.0, 0.0, 27.0] if velocities else [],
        )
    for k in range(1, 30):
        out = pl.advance(int(ts[k]))
        pitch_rate = out.velocities[2:-1:3]
        s = ts[k] / NS
        if velocities:
            assert np.max(np.abs(pitch_rate - theta_d(s))) <= 1e-12 * AMP * OMEGA
        else:
            slope = (theta(s) - theta(s - H)) / H
            assert np.max(np.abs(pitch_rate - slope)) <= 1e-12 * AMP * OMEGA
            assert abs(slope - theta_d(s - H / 2)) <= AMP * OMEGA**3 * H * H / 24
