"""Property-based fuzzing of the evaluator's direct CDR read (`_parse`, `_fast`, `_decode_stream`).

Truth: rosbags' own deserializer (`Typestore.deserialize_cdr`) followed by `evaluate._decode`, the
reference the fast path must reproduce. For any byte string (a valid message of a random layout,
then possibly corrupted: a length field overwritten with a huge, negative-as-uint32 or
past-the-end value, truncation, trailing bytes, bytes inserted so that every array after them is
misaligned, random byte flips), with NaN/Inf/subnormal numbers and extreme stamps:

- `_fast` either refuses with `CdrRefused` (and nothing else) or returns exactly, bit for bit,
  what rosbags returns; it never accepts a message rosbags refuses;
- while doing so it allocates no more than a small multiple of the message's own size
  (tracemalloc peak), so no length field is used before it is checked against the bytes;
- `_decode_stream` over a batch (copies of one length, so the vectorized numpy path runs) gives
  the same stamps and numbers as the per-message rosbags reference, and counts as undecodable
  exactly the messages rosbags refuses.

Reproducible in CI: `derandomize=True` (examples derived from the test itself), `deadline=None`
(a loaded 2-core machine must not fail a timing), and example counts that keep the file near
20 s.
"""

from __future__ import annotations

import math
import struct
import tracemalloc

import numpy as np
import pytest

from hypothesis import (
    HealthCheck,
    given,
    settings,
    strategies as st,
)  # requirements-dev.txt: no skip
from rosbags.typesys import Stores, get_typestore

from rotor_dynamics import evaluate as ev

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types
NS = 1_000_000_000
KINDS = ("odom", "imu", "accel", "controls")
FUZZ = settings(
    derandomize=True,
    deadline=None,
    max_examples=250,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

ODD = [math.nan, -math.nan, math.inf, -math.inf, -0.0, 0.0, 5e-324, 1.7976931348623157e308, 1e-310]
floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(ODD))
secs = st.one_of(
    st.sampled_from([0, 1, -1, 2**31 - 1, -(2**31), 1_700_000_000]),
    st.integers(-(2**31), 2**31 - 1),
)
nsecs = st.one_of(
    st.sampled_from([0, 1, 999_999_999, 10**9, 2**31 - 1, 2**31, 2**32 - 1]),
    st.integers(0, 2**32 - 1),
)
text = st.text(st.characters(codec="utf-8", exclude_characters="\x00"), max_size=12)


def _v3(v):
    return T["geometry_msgs/msg/Vector3"](x=v[0], y=v[1], z=v[2])


@st.composite
def messages(draw, kind):
    """Return a valid message of `kind`, random numbers, strings, stamp and (controls) sizes."""
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    hdr = Header(stamp=Time(sec=draw(secs), nanosec=draw(nsecs)), frame_id=draw(text))
    f = draw(st.lists(floats, min_size=10, max_size=10))
    if kind == "odom":
        cov = np.array(draw(st.lists(floats, min_size=36, max_size=36)))
        q = T["geometry_msgs/msg/Quaternion"](x=f[0], y=f[1], z=f[2], w=f[3])
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=f[4], y=0.0, z=0.0), orientation=q
        )
        tw = T["geometry_msgs/msg/Twist"](linear=_v3(f[4:7]), angular=_v3(f[7:10]))
        return T["nav_msgs/msg/Odometry"](
            header=hdr,
            child_frame_id=draw(text),
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=tw, covariance=cov[::-1].copy()
            ),
        )
    if kind == "imu":
        z9 = np.array(f[:9])
        return T["sensor_msgs/msg/Imu"](
            header=hdr,
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            orientation_covariance=z9,
            angular_velocity=_v3(f[:3]),
            angular_velocity_covariance=z9,
            linear_acceleration=_v3(f[3:6]),
            linear_acceleration_covariance=z9,
        )
    if kind == "accel":
        return T["geometry_msgs/msg/AccelStamped"](
            header=hdr, accel=T["geometry_msgs/msg/Accel"](linear=_v3(f[:3]), angular=_v3(f[3:6]))
        )
    names = draw(
        st.lists(
            st.one_of(st.sampled_from(["collective", "rotor", "lateral_cyclic"]), text), max_size=5
        )
    )
    arr = lambda: np.array(draw(st.lists(floats, max_size=6)), np.float64)  # noqa: E731
    return T["sensor_msgs/msg/JointState"](
        header=hdr, name=names, position=arr(), velocity=arr(), effort=arr()
    )


U32_EXTREMES = [0, 1, 3, 5, 8, 2**31 - 1, 2**31, 2**32 - 1, 0x7FFFFFF8, 1 << 24]


def _corrupt(draw, raw: bytearray) -> bytes:
    """Return raw after none, one or two random corruptions (length fields, cuts, shifts)."""
    for _ in range(draw(st.integers(0, 2))):
        op = draw(st.sampled_from(["u32", "truncate", "trailing", "insert", "flip", "none"]))
        if op == "u32" and len(raw) >= 8:  # a length (or count) field made huge / past the end
            pos = draw(st.integers(4, len(raw) - 4))
            pos = pos - (pos % 4) if draw(st.booleans()) else pos
            val = draw(
                st.one_of(
                    st.sampled_from(U32_EXTREMES + [len(raw), len(raw) - pos]),
                    st.integers(0, 2**32 - 1),
                )
            )
            raw[pos : pos + 4] = struct.pack("<I", val)
        elif op == "truncate":
            raw = raw[: draw(st.integers(0, len(raw)))]
        elif op == "trailing":
            raw += bytes(draw(st.lists(st.integers(0, 255), min_size=1, max_size=9)))
        elif op == "insert":  # shifts every later field: misaligned arrays
            pos = draw(st.integers(0, len(raw)))
            raw[pos:pos] = bytes(draw(st.integers(1, 7)))
        elif op == "flip" and raw:
            pos = draw(st.integers(0, len(raw) - 1))
            raw[pos] ^= draw(st.integers(1, 255))
    return bytes(raw)


@st.composite
def corrupted(draw, kind):
    """Return a message's CDR bytes, then one or two corruptions (or none)."""
    return _corrupt(draw, bytearray(TS.serialize_cdr(draw(messages(kind)),
                                                     ev.INPUT_TYPES[kind])))


def reference(kind, raw):
    """Return rosbags' answer: (stamp, payload) or None when it refuses the bytes."""
    try:
        return ev._decode(kind, TS.deserialize_cdr(raw, ev.INPUT_TYPES[kind]))
    except Exception:  # noqa: BLE001 - any refusal of rosbags counts as a refusal
        return None


def bits(payload):
    """Return a payload, every float as its 8 bytes (NaN payloads and -0.0 compared exactly)."""
    if (
        len(payload) == 4
        and isinstance(payload[0], list)
        and (not payload[0] or isinstance(payload[0][0], str))
    ):   # controls: names, positions, velocities, efforts
        return (list(payload[0]), *(np.asarray(p, np.float64).tobytes() for p in payload[1:]))
    return tuple(np.asarray(p, np.float64).tobytes() for p in payload)


@pytest.mark.parametrize("kind", KINDS)
def test_fast_path_is_rosbags_or_refuses(kind):
    seen = {"accepted": 0, "refused": 0}

    @FUZZ
    @given(raw=corrupted(kind))
    def check(raw):
        tracemalloc.start()  # only around the call: tracing slows everything else down
        try:
            got = ev._fast(kind, raw)
        except ev.CdrRefused:
            got = None
        finally:
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
        # a few Python objects per field and name: far below anything sized by a forged length
        assert peak < 20_000 + 200 * len(raw), (peak, len(raw))
        seen["refused" if got is None else "accepted"] += 1
        if got is None:
            return
        want = reference(kind, raw)
        assert want is not None, "the fast path accepted bytes rosbags refuses"
        assert got[0] == want[0]
        assert bits(got[1]) == bits(want[1])

    check()
    # not vacuous: both outcomes are exercised many times
    assert seen["accepted"] >= 30 and seen["refused"] >= 30, seen


@st.composite
def wind_bytes(draw):
    """Return the CDR bytes of a random Vector3Stamped, possibly corrupted (`_corrupt`)."""
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    f = draw(st.lists(floats, min_size=3, max_size=3))
    msg = T[ev.WIND_TYPE](header=Header(stamp=Time(sec=draw(secs), nanosec=draw(nsecs)),
                                        frame_id=draw(text)), vector=_v3(f))
    return _corrupt(draw, bytearray(TS.serialize_cdr(msg, ev.WIND_TYPE)))


def test_wind_fast_path_is_rosbags_or_refuses():
    """Check that the direct Vector3Stamped read (the wind topic) is rosbags' answer or refuses.

    Truth: rosbags' deserializer then `bagio._wind_decode`: stamp, vector (bit for bit, NaN and
    -0.0 included) and frame id equal, and nothing accepted that rosbags refuses.
    """
    from rotor_dynamics import bagio

    seen = {"accepted": 0, "refused": 0}

    @FUZZ
    @given(raw=wind_bytes())
    def check(raw):
        try:
            got = bagio._wind_fast(raw)
        except bagio.CdrRefused:
            seen["refused"] += 1
            return
        seen["accepted"] += 1
        try:
            want = bagio._wind_decode(TS.deserialize_cdr(raw, ev.WIND_TYPE))
        except Exception:  # noqa: BLE001 - any refusal of rosbags counts
            want = None
        assert want is not None, "the fast path accepted bytes rosbags refuses"
        assert got[0] == want[0] and got[2] == want[2]
        assert np.asarray(got[1]).tobytes() == np.asarray(want[1]).tobytes()

    check()
    assert seen["accepted"] >= 30 and seen["refused"] >= 30, seen


@pytest.mark.parametrize("kind", KINDS)
def test_decode_stream_equals_rosbags(kind):
    """Check that the stream decode equals rosbags.

    A batch: one corrupted message, eight copies of its length with other numbers (the numpy
    path), and a few corrupted variants; stamps 0 take the bag time as in the evaluator.
    """

    @settings(
        derandomize=True,
        deadline=None,
        max_examples=40,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
    @given(data=st.data())
    def check(data):
        first = data.draw(corrupted(kind))
        raws = [first]
        while len(raws) < 9:  # same length, other contents: a run the vectorized path reads
            other = bytearray(first)
            if len(other) > 40:
                pos = data.draw(st.integers(16, len(other) - 8))
                other[pos : pos + 8] = struct.pack("<d", data.draw(floats))
            raws.append(bytes(other))
        raws += [data.draw(corrupted(kind)) for _ in range(data.draw(st.integers(0, 4)))]
        bag_t = [1_000 + 10 * i for i in range(len(raws))]
        summary = ev.Summary()
        got = ev._decode_stream(
            kind, raws, bag_t, lambda r: TS.deserialize_cdr(r, ev.INPUT_TYPES[kind]), summary
        )
        want = []
        for seq, (raw, bt) in enumerate(zip(raws, bag_t)):
            r = reference(kind, raw)
            if r is not None:
                want.append((r[0] or bt, seq, r[1]))
        want.sort(key=lambda e: (e[0], e[1]))
        assert summary.undecodable == len(raws) - len(want)
        if not want:
            assert got is None
            return
        assert got["t"].tolist() == [w[0] for w in want]
        if kind == "controls":
            assert [bits(p) for p in got["payload"]] == [bits(w[2]) for w in want]
        else:
            for j, f in enumerate(got["fields"]):
                assert f.tobytes() == np.asarray([w[2][j] for w in want], np.float64).tobytes()

    check()
