"""The node's raw CDR input and output against rclpy's own typesupport.

Inputs (`bagio.live_payload`, the node's raw subscriptions):
Truth: rclpy's C typesupport (`rclpy.serialization.deserialize_message`, what the executor
uses for a typed subscription), followed by plain attribute reads of the message
(`bagio.message_payload`, the node's fallback).
The bytes are the wire's: each message is published by an rclpy publisher and taken raw from a
subscription, as the node takes it. For messages with random contents (NaN, ±Inf and subnormal
numbers, zero, negative and extreme stamps, empty, long and non-ASCII frame ids, 0-6 joints with
empty or full position/velocity/effort arrays), `live_payload` returns the same stamp and, bit
for bit, the same fields, or refuses with `CdrRefused` (the node then deserializes with rclpy).
It may refuse only what it documents: a nanosec >= 2**31. Big-endian data is refused, and so is
a truncated message.

Outputs (`bagio.output_templates`, the bytes the node publishes): they deserialize with rclpy as
the messages with the same stamp, frame id, joint names and doubles, bit for bit.

(`rclpy.serialization.serialize_message` is not used to make the input bytes: it leaves 8 bytes of
uninitialised memory after a message that ends in an empty sequence, e.g. the usual JointState
with no efforts, which the wire does not carry and rosbags' deserializer refuses too.)
"""

from __future__ import annotations

import itertools
import math
import struct
import time

import numpy as np
import pytest

from hypothesis import HealthCheck, given, settings, strategies as st  # requirements-dev.txt
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from node_support import unique_ns

from rotor_dynamics.bagio import CdrRefused, live_payload, message_payload
from rotor_dynamics.node import INPUT_MESSAGES

SETTINGS = settings(derandomize=True, deadline=None, max_examples=150,
                    suppress_health_check=[HealthCheck.too_slow])

floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                   st.sampled_from([0.0, -0.0, 5e-324, -2.2e-308, 1.7976931348623157e308]))
frames = st.one_of(st.sampled_from(["", "odom", "base_link", "map"]),
                   st.text(min_size=0, max_size=40))
stamps = st.tuples(st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1))


def _bits(x) -> object:
    """Return a comparable form of nested fields: NaNs equal, -0.0 != 0.0."""
    if isinstance(x, float):
        return struct.pack("<d", x)
    if isinstance(x, (list, tuple)):
        return tuple(_bits(v) for v in x)
    return x


def _message(kind: str, stamp, frame: str, child: str, values: list[float], joints: int,
             lengths: tuple[int, int, int]):
    msg = INPUT_MESSAGES[kind]()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame
    v = itertools.cycle(values)
    if kind == "odom":
        msg.child_frame_id = child
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        p.x, p.y, p.z, q.x, q.y, q.z, q.w = (next(v) for _ in range(7))
        msg.pose.covariance = [next(v) for _ in range(36)]
        t = msg.twist.twist
        t.linear.x, t.linear.y, t.linear.z = next(v), next(v), next(v)
        t.angular.x, t.angular.y, t.angular.z = next(v), next(v), next(v)
    elif kind == "imu":
        msg.orientation.x = next(v)
        msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = (
            next(v), next(v), next(v))
        a = msg.linear_acceleration
        a.x, a.y, a.z = next(v), next(v), next(v)
        msg.linear_acceleration_covariance[4] = next(v)
    elif kind == "accel":
        a, w = msg.accel.linear, msg.accel.angular
        a.x, a.y, a.z, w.x, w.y, w.z = (next(v) for _ in range(6))
    elif kind == "wind":
        msg.vector.x, msg.vector.y, msg.vector.z = next(v), next(v), next(v)
    else:
        msg.name = [f"joint_{k}" if k % 2 else child or "collective" for k in range(joints)]
        for field, n in zip(("position", "velocity", "effort"), lengths):
            setattr(msg, field, [next(v) for _ in range(joints if n else 0)])
    return msg


class Wire:
    """An rclpy publisher and a raw subscription per input kind, in a context of their own."""

    def __init__(self) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("live_payload_wire", context=self.context)
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        ns = unique_ns("live_payload")
        self.pubs, self.subs = {}, {}
        for kind, typ in INPUT_MESSAGES.items():
            self.pubs[kind] = self.node.create_publisher(typ, f"{ns}/{kind}", qos)
            self.subs[kind] = self.node.create_subscription(typ, f"{ns}/{kind}", lambda m: None,
                                                            qos, raw=True)
        deadline = time.monotonic() + 10.0
        while any(p.get_subscription_count() == 0 for p in self.pubs.values()):
            assert time.monotonic() < deadline, "publishers and subscriptions did not match"
            time.sleep(0.01)

    def send(self, kind: str, msg) -> bytes:
        """Publish msg and return the bytes the subscription takes."""
        self.pubs[kind].publish(msg)
        sub = self.subs[kind]
        deadline = time.monotonic() + 5.0
        while (taken := sub.handle.take_message(sub.msg_type, True)) is None:
            assert time.monotonic() < deadline, "message not delivered"
            time.sleep(0.0005)
        return taken[0]

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture(scope="module")
def wire():
    w = Wire()
    yield w
    w.close()


@pytest.mark.parametrize("kind", ["odom", "imu", "controls", "accel", "wind"])
@SETTINGS
@given(stamp=stamps, frame=frames, child=frames, values=st.lists(floats, min_size=1, max_size=12),
       joints=st.integers(0, 6), lengths=st.tuples(*[st.integers(0, 1)] * 3))
def test_live_payload_equals_rclpy(wire, kind, stamp, frame, child, values, joints, lengths):
    msg = _message(kind, stamp, frame, child, values, joints, lengths)
    raw = wire.send(kind, msg)
    want = message_payload(kind, deserialize_message(raw, INPUT_MESSAGES[kind]))
    try:
        got = live_payload(kind, raw)
    except CdrRefused:
        assert stamp[1] >= 2**31, (kind, stamp)   # documented: rclpy's typed path reads it
        return
    assert got[0] == want[0]
    assert _bits(got[1]) == _bits(want[1])


@pytest.mark.parametrize("kind", ["odom", "imu", "controls", "accel", "wind"])
def test_refuses_big_endian_and_truncated(wire, kind):
    msg = _message(kind, (12, 34), "odom", "base_link", [1.5, -2.0, math.nan], 4, (1, 1, 0))
    raw = wire.send(kind, msg)
    assert live_payload(kind, raw)[0] == 12 * 10**9 + 34
    with pytest.raises(CdrRefused):
        live_payload(kind, b"\x00\x00" + raw[2:])          # big-endian representation id
    with pytest.raises(CdrRefused):
        live_payload(kind, raw[:len(raw) // 2])            # cut in the middle
    assert np.isfinite(live_payload(kind, raw)[0])


@SETTINGS
@given(frame=frames, names=st.lists(st.text(min_size=0, max_size=12), min_size=0, max_size=13),
       values=st.lists(floats, min_size=1, max_size=12), stamp=st.tuples(
           st.integers(0, 2**31 - 1), st.integers(0, 999_999_999)))
def test_output_templates_deserialize_as_rclpy_reads_them(frame, names, values, stamp):
    """Truth: rclpy's typesupport reading the node's published bytes (`bagio.output_templates`).

    The hub_wrench and blade_states bytes the node publishes, for any frame id and joint names
    (lengths that shift every later field's alignment) and any doubles, deserialize as the
    WrenchStamped and JointState with that stamp, frame id, names and the same doubles bit for
    bit (blade_states has an empty frame id and no efforts).
    """
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState

    from rotor_dynamics.bagio import output_templates
    m = len(names)
    v = list(itertools.islice(itertools.cycle(values), 6 + 2 * m))
    (wb, wdt), (jb, jdt) = output_templates(frame, names, m)
    W = np.frombuffer(bytearray(wb), dtype=wdt)
    W["sec"], W["nsec"], W["w"][0] = stamp[0], stamp[1], v[:6]
    J = np.frombuffer(bytearray(jb), dtype=jdt)
    J["sec"], J["nsec"] = stamp
    J["p"][0], J["v"][0] = v[6:6 + m], v[6 + m:]
    w = deserialize_message(W.tobytes(), WrenchStamped)
    js = deserialize_message(J.tobytes(), JointState)
    f, t = w.wrench.force, w.wrench.torque
    assert (w.header.stamp.sec, w.header.stamp.nanosec, w.header.frame_id) == (*stamp, frame)
    assert _bits([f.x, f.y, f.z, t.x, t.y, t.z]) == _bits(v[:6])
    assert (js.header.stamp.sec, js.header.stamp.nanosec, js.header.frame_id) == (*stamp, "")
    assert list(js.name) == names and len(js.effort) == 0
    assert _bits(list(js.position)) == _bits(v[6:6 + m])
    assert _bits(list(js.velocity)) == _bits(v[6 + m:])
