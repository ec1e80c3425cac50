"""Wind (DESIGN §8) through the pipeline: the `wind` input, its frames and the parameter.

The independent truth is Galilean invariance of the aerodynamics: the blades feel only the
velocity relative to the air, and the inertia only the motion over the ground, which is the same
(steady, unaccelerated) in both cases below. So hovering in a headwind W must give exactly what
flying forward at W through still air gives, whatever frame the wind is stated in.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotor_dynamics.frames import quat_to_matrix, world_to_body_rows
from rotor_dynamics.pipeline import NS, Pipeline

RATE = 50.0
PARAMS = {
    "num_elements": 8,
    "hinge_sequence": "FPL",
    "inflow_model": "pitt_peters",
    "publish_rate": RATE,
    "hinge_separation": 0.3,
    "lag_spring": 20000.0,
}
W = 20.0  # m/s


def quat(yaw: float, pitch: float = 0.0, roll: float = 0.0) -> tuple:
    """Body FLU -> world ENU, R = Rz(yaw) Ry(pitch) Rx(roll), as (x, y, z, w)."""
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def fly(
    q,
    v_body,
    wind=None,
    frame="odom",
    params=None,
    seconds=0.6,
    odom_frames=("odom", "base_link"),
    extra=None,
):
    """Fly a pipeline with steady odometry and collective; return the outputs of every instant.

    Steady odometry: orientation q, body velocity v_body; optionally one wind message at the start.
    """
    pl = Pipeline({**PARAMS, **(params or {})})
    n = int(seconds * RATE)
    for i in range(n + 1):
        t = i * NS // int(RATE)
        pl.add_odometry(t, q, v_body, (0.0, 0.0, 0.0), *odom_frames)
        pl.add_controls(
            t,
            ["collective", "lateral_cyclic", "longitudinal_cyclic", "rotor"],
            [0.15, 0.02, -0.04, 0.0],
            [0.0, 0.0, 0.0, 27.0],
        )
        if i == 0 and wind is not None:
            assert pl.add_wind(0, wind, frame)
        if extra is not None:
            extra(pl, i, t)
    return pl, [pl.advance(i * NS // int(RATE)) for i in range(n + 1)]


def assert_same(a, b, rtol):
    """Every output equal to rtol of its quantity's peak over the run."""
    for f in ("force", "moment", "positions", "velocities", "inflow"):
        x = np.array([getattr(o, f) for o in a])
        y = np.array([getattr(o, f) for o in b])
        assert np.max(np.abs(x - y)) <= rtol * np.max(np.abs(x)), (
            f,
            np.max(np.abs(x - y)) / np.max(np.abs(x)),
        )


def headwind_world(q) -> np.ndarray:
    """World ENU velocity of an air mass moving from the nose to the tail at W."""
    return quat_to_matrix(q) @ np.array([-W, 0.0, 0.0])


ATTITUDES = [quat(0.7), quat(2.9, pitch=-0.1, roll=0.05)]


@pytest.mark.parametrize(
    "q, direction",
    [(ATTITUDES[0], "ccw"), (ATTITUDES[1], "ccw"), (ATTITUDES[1], "cw")],
    ids=["heading 0.7", "heading 2.9 pitched rolled", "heading 2.9 cw rotor"],
)
def test_hover_in_a_headwind_equals_forward_flight_in_still_air(q, direction):
    """Check that hover in a headwind equals forward flight in still air.

    Truth: Galilean invariance (module docstring). Hover (zero ground speed) in a 20 m/s
    headwind, the wind stated (a) in the world frame (odometry header.frame_id) at two headings,
    the second with pitch and roll, (b) with an empty frame_id (world), (c) in the body frame
    (child_frame_id), (d) as the `wind_velocity` parameter, equals forward flight at 20 m/s in
    still air at the same attitude (and for a clockwise rotor, whose wind must be mirrored as a
    velocity, not as a rate): loads, blade angles and rates, inflow, to 1e-9 of each
    quantity's peak (only the rounding of the world -> body rotation, ~1e-15, differs). The
    still-air hover and the backward flight differ by far more (a wind ignored, or added with the
    wrong sign, fails).
    """
    rot = {"rotation_direction": direction}
    _, forward = fly(q, (W, 0.0, 0.0), params=rot)
    w_world = headwind_world(q)
    cases = {
        "world": fly(q, (0.0, 0.0, 0.0), w_world, "odom", params=rot)[1],
        "empty frame": fly(q, (0.0, 0.0, 0.0), w_world, "", params=rot)[1],
        "body": fly(q, (0.0, 0.0, 0.0), (-W, 0.0, 0.0), "base_link", params=rot)[1],
        "parameter": fly(q, (0.0, 0.0, 0.0), params={**rot, "wind_velocity": list(w_world)})[1],
    }
    for name, outs in cases.items():
        assert_same(forward, outs, 1e-9)
    _, still = fly(q, (0.0, 0.0, 0.0), params=rot)
    _, backward = fly(q, (-W, 0.0, 0.0), params=rot)
    for other in (still, backward):
        with pytest.raises(AssertionError):
            assert_same(forward, other, 1e-3)


def test_world_to_body_rows_is_the_transpose_of_the_attitude_matrix():
    """Check that world_to_body_rows is the transpose of the attitude matrix.

    Truth: R(q)ᵀ from `quat_to_matrix` (itself tested against the gravity formula of eq. 42),
    row by row, for random non-normalised quaternions made unit, to 1e-14.
    """
    rng = np.random.default_rng(5)
    q = rng.normal(size=(20, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    v = rng.normal(size=(20, 3)) * 10
    got = world_to_body_rows(q, v)
    for i in range(20):
        assert np.allclose(got[i], quat_to_matrix(q[i]).T @ v[i], rtol=0, atol=1e-13)


def test_nan_wind_is_dropped_and_unknown_frame_refused():
    """Check that NaN wind is dropped and an unknown frame refused.

    A NaN component drops the message (counted in dropped['wind']), a frame that is neither
    odometry frame is refused (counted in wind_refused_frame, with the frame's name); both leave
    the outputs bit-identical to a run without them (the parameter's still air holds). Truth:
    the run without the messages.
    """
    q = ATTITUDES[0]

    def bad(pl, i, t):
        if i == 3:
            assert not pl.add_wind(t, (math.nan, 0.0, 0.0), "odom")
            assert not pl.add_wind(t, (5.0, 0.0, 0.0), "map")
            assert not pl.add_wind(t, (5.0, math.inf, 0.0), "")

    pl, outs = fly(q, (10.0, 0.0, 0.0), extra=bad, seconds=0.2)
    _, ref = fly(q, (10.0, 0.0, 0.0), seconds=0.2)
    assert pl.health.dropped["wind"] == 2 and pl.health.wind_refused_frame == 1
    assert pl.health.wind_last_refused == "map" and not pl.wind.stamps
    for a, b in zip(outs, ref):
        assert np.array_equal(a.force, b.force) and np.array_equal(a.positions, b.positions)


def test_wind_before_the_odometry_waits_for_its_frame_ids():
    """Check that wind before the odometry waits for its frame ids.

    A wind message in a named frame that comes before any odometry cannot be resolved yet: it
    waits and is resolved by the first odometry's frame ids: accepted when it names the world
    frame (then the same outputs as a world wind sent after the odometry: truth), refused when it
    names a third frame.
    """
    q = ATTITUDES[1]
    w_world = headwind_world(q)
    pl = Pipeline(PARAMS)
    assert pl.add_wind(0, w_world, "odom") and pl.add_wind(1, (1.0, 2.0, 3.0), "map")
    assert not pl.wind.stamps
    pl.add_odometry(0, q, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), "odom", "base_link")
    assert pl.wind.stamps == [0] and pl.health.wind_refused_frame == 1
    ref = Pipeline(PARAMS)
    ref.add_odometry(0, q, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), "odom", "base_link")
    ref.add_wind(0, w_world, "odom")
    assert np.array_equal(pl.input_table(np.array([0.0]), 0), ref.input_table(np.array([0.0]), 0))


def test_stale_wind_is_held_and_its_age_reported():
    """Check that stale wind is held and its age reported.

    After its last message the wind is held (not faded to the parameter), however old: the
    kernel's U_WIND long after equals the message's body-frame wind (truth: the message, through
    R(q)ᵀ); input_ages reports its age.
    """
    from rotor_dynamics.core import kernel

    q = ATTITUDES[1]
    pl = Pipeline({**PARAMS, "shaft_tilt_forward": 0.0})
    pl.add_odometry(0, q, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), "odom", "base_link")
    pl.add_wind(0, (3.0, -4.0, 1.0), "odom")
    t = 10 * NS
    row = pl.input_table(np.array([float(t)]), t)[0]
    body = quat_to_matrix(q).T @ np.array([3.0, -4.0, 1.0])
    # hub-body axes with no shaft tilt: x forward, y right, z down
    assert np.allclose(
        row[kernel.U_WIND : kernel.U_WIND + 3], body * np.array([1, -1, -1]), rtol=0, atol=1e-14
    )
    assert pl.input_ages(t)["wind"] == pytest.approx(10.0)


def test_batched_wind_and_odometry_frames_equal_one_by_one():
    """Check that batched wind and odometry frames equal one by one.

    The evaluator's batched path: add_many('odom', ..., frame_id=, child_frame_id=) and
    add_many('wind', ..., frame_id=[per message]) leave the pipeline exactly as one by one:
    the same wind samples, refusals and kernel input rows.
    """
    rng = np.random.default_rng(2)
    n = 40
    t = np.arange(n, dtype=np.int64) * (NS // 50)
    q = rng.normal(size=(n, 4))
    v, w = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    wind = rng.normal(size=(n, 3)) * 5
    wind[7, 1] = math.nan
    frames = [("odom", "base_link", "", "map")[k % 4] for k in range(n)]
    a, b = Pipeline(PARAMS), Pipeline(PARAMS)
    a.hold_inputs()
    b.hold_inputs()
    refused_a = sum(not a.add_wind(int(ti), wind[j], frames[j]) for j, ti in enumerate(t))
    for j, ti in enumerate(t):
        a.add("odom", int(ti), (q[j], v[j], w[j], "odom", "base_link"))
    refused_b = b.add_many("wind", t, wind, frame_id=frames)
    b.add_many("odom", t, q, v, w, frame_id="odom", child_frame_id="base_link")
    assert (
        a.health.wind_refused_frame == b.health.wind_refused_frame == n // 4 - 1
    )  # row 7: NaN first
    assert a.health.dropped == b.health.dropped and a.health.dropped["wind"] == 1
    assert a.wind.stamps == b.wind.stamps and np.array_equal(
        np.array(a.wind.values), np.array(b.wind.values)
    )
    times = np.linspace(0, t[-1], 97)
    assert np.array_equal(
        a.input_rows(times, np.full(times.size, t[-1])),
        b.input_rows(times, np.full(times.size, t[-1])),
    )
    assert refused_a >= 1 and refused_b >= 1


def test_batched_wind_with_known_frames_equals_one_by_one(monkeypatch):
    """Check that a wind batch with known odometry frames equals `add_wind` one by one.

    The odometry frame ids are known first, as the evaluator sets them. The rule is
    `add_wind`'s: NaN dropped, empty or header frame = world, child frame = body, any other
    frame refused and named; the batch must take the numpy path (add_wind unused).
    """
    rng = np.random.default_rng(5)
    n = 60
    t = np.arange(n, dtype=np.int64) * (NS // 50) + 3 * NS
    wind = rng.normal(size=(n, 3)) * 5
    wind[[4, 33], [0, 2]] = math.nan
    frames = [("odom", "base_link", "", "map", "odom")[k % 5] for k in range(n)]
    a, b = Pipeline(PARAMS), Pipeline(PARAMS)
    for pl in (a, b):
        pl.hold_inputs()
        pl.set_odometry_frames("odom", "base_link")
    refused_a = sum(not a.add_wind(int(ti), wind[j], frames[j]) for j, ti in enumerate(t))
    monkeypatch.setattr(b, "add_wind", None)   # the batch must not fall back
    refused_b = b.add_many("wind", t, wind, frame_id=frames)
    # 12 "map" rows, one of them (33) NaN: dropped as NaN first, not counted as a refused frame
    assert refused_a == refused_b == 2 + 11
    assert a.health.wind_refused_frame == b.health.wind_refused_frame == 11
    assert a.health.wind_last_refused == b.health.wind_last_refused == "map"
    assert a.health.dropped == b.health.dropped and a.health.dropped["wind"] == 2
    assert a.wind.stamps == b.wind.stamps
    assert np.array_equal(np.array(a.wind.values), np.array(b.wind.values))
    assert a.wind_last[0] == b.wind_last[0] and np.array_equal(a.wind_last[1], b.wind_last[1])


def test_a_late_wind_message_is_inserted_without_restarting_the_time_base():
    """Check that a late wind message is inserted without restarting the time base.

    A wind estimate may arrive after outputs past its stamp (it does not hold back the node's
    input trigger): stamped 0.1 s before the last output it is inserted in its place, the other
    inputs are kept and no time jump is counted (the 1 ms rewind rule of the motion inputs would
    have forgotten every input). From the next instant on it acts: the interval's rows see the
    held wind (truth: the message, rotated by R(q)ᵀ).
    """
    from rotor_dynamics.core import kernel

    q = ATTITUDES[0]
    pl, _ = fly(q, (10.0, 0.0, 0.0), seconds=0.4)
    t_last = pl.t_ns
    n_odom = len(pl.odom_twist.stamps)
    assert pl.add_wind(t_last - NS // 10, (4.0, 0.0, 0.0), "odom")
    assert pl.health.time_jumps == 0 and len(pl.odom_twist.stamps) == n_odom
    row = pl.input_table(np.array([float(t_last)]), t_last)[0]
    body = quat_to_matrix(q).T @ np.array([4.0, 0.0, 0.0])
    want = pl.frame.polar(body)
    assert np.allclose(row[kernel.U_WIND : kernel.U_WIND + 3], want, rtol=0, atol=1e-14)
    assert pl.add_wind(t_last - 3 * NS, (1.0, 0.0, 0.0), "odom")   # 3 s back: a new time base
    assert pl.health.time_jumps == 1 and not pl.odom_twist.stamps
