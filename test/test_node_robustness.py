"""Bad input never stops the node.

NaN/Inf in every input type, inputs stopping, the clock jumping backwards (a bag restarting) and
forwards by minutes, wrong joint names, an exploding state. Plus the frame conventions end to end
through the pipeline the node uses: a clockwise rotor in mirrored flight, an IMU away from the
c.g., specific force with and without gravity.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from node_support import (G, UH60, Collector, Ros, accel_msg, all_finite, clock_msg, controls_msg,
                          imu_msg, odom_msg, status_values, wrench_vector)
from rotor_dynamics.config import load_parameters
from rotor_dynamics.node import RotorDynamicsNode
from rotor_dynamics.pipeline import NS, Pipeline, grid_index, grid_time

DOMAIN = 63          # a domain of its own: these tests publish /clock
RATE = 50.0
NAN, INF = float("nan"), float("inf")


class Rig:
    """An in-process node on sim time, driven by a test node that owns the clock."""

    def __init__(self, ros: Ros, **params) -> None:
        self.ros = ros
        overrides = [Parameter("use_sim_time", value=True), Parameter("publish_rate", value=RATE)]
        overrides += [Parameter(k, value=v) for k, v in params.items()]
        self.node = RotorDynamicsNode(context=ros.context,
                                      cli_args=["--ros-args", "--params-file", str(UH60)],
                                      parameter_overrides=overrides)
        ros.add(self.node)
        d = self.driver = ros.node("robustness_driver")
        self.col = Collector(d, "")
        self.pubs = {
            "odom": d.create_publisher(Odometry, "odom", qos_profile_sensor_data),
            "imu": d.create_publisher(Imu, "imu", qos_profile_sensor_data),
            "accel": d.create_publisher(AccelStamped, "accel", qos_profile_sensor_data),
            "controls": d.create_publisher(JointState, "controls", 10),
        }
        self.clock = d.create_publisher(Clock, "/clock", 10)
        assert ros.spin_until(lambda: all(p.get_subscription_count() >= 1
                                          for p in self.pubs.values())
                              and self.clock.get_subscription_count() >= 1, 10.0)

    def send(self, kind: str, msg) -> None:
        n = self.node._received[kind] + 1
        self.pubs[kind].publish(msg)
        assert self.ros.spin_until(lambda: self.node._received[kind] >= n,
                                   5.0), f"{kind} not received"

    def hover_inputs(self, t_ns: int, **kw) -> None:
        self.send("odom", odom_msg(t_ns, w=kw.get("w", (0.0, 0.0, 0.0))))
        self.send("imu", imu_msg(t_ns, w=kw.get("w", (0.0, 0.0, 0.0))))
        self.send("controls", controls_msg(t_ns, collective=kw.get("collective", 0.3)))

    def tick(self, t_ns: int):
        """Set the clock to t_ns and wait for the output of the grid instant at or before it."""
        t_k = grid_time(grid_index(t_ns, RATE), RATE)
        self.clock.publish(clock_msg(t_ns))
        ok = self.ros.spin_until(lambda: any(stamp_of(m) == t_k
                                             for _, m in self.col.wrenches[-5:]), 5.0)
        assert ok, f"no output stamped {t_k} after the clock reached {t_ns}"
        return next(m for _, m in reversed(self.col.wrenches) if stamp_of(m) == t_k)

    def fly(self, t_start: int, seconds: float, inputs=True, **kw):
        """Hover inputs at 50 Hz and one clock tick per output instant; returns the wrenches."""
        got = []
        for i in range(int(round(seconds * RATE))):
            t = t_start + grid_time(i, RATE)
            if inputs:
                self.hover_inputs(t, **kw)
            got.append(self.tick(t))
        return got

    def status(self, suffix: str) -> DiagnosticStatus:
        for s in self.node.diagnostics().status:
            if s.name.endswith(suffix):
                return s
        raise KeyError(suffix)


def stamp_of(m) -> int:
    return m.header.stamp.sec * NS + m.header.stamp.nanosec


def finite_wrenches(ws) -> bool:
    return all(all_finite(wrench_vector(m)) for m in ws)


@pytest.fixture
def rig():
    ros = Ros(domain_id=DOMAIN)
    r = Rig(ros, num_elements=8)
    yield r
    ros.close()


T0 = 1000 * NS


def test_nan_and_inf_in_every_input_type_are_dropped(rig):
    rig.fly(T0, 0.4)
    t = T0 + 400_000_000
    bad = {
        "odom": [odom_msg(t, q=(0.0, 0.0, NAN, 1.0)), odom_msg(t, v=(INF, 0.0, 0.0)),
                 odom_msg(t, w=(0.0, NAN, 0.0)),
                 odom_msg(t, q=(0.0, 0.0, 0.0, 0.0))],
        "imu": [imu_msg(t, w=(NAN, 0.0, 0.0)), imu_msg(t, f=(0.0, -INF, G))],
        "accel": [accel_msg(t, a=(NAN, 0.0, 0.0)), accel_msg(t, wd=(0.0, 0.0, INF))],
        "controls": [controls_msg(t, collective=NAN), controls_msg(t, omega=INF),
                     controls_msg(t, names=["collective", "rotor"], positions=[0.3],
                                  velocities=[])],
    }
    before = dict(rig.node.pipeline.health.dropped)
    for kind, msgs in bad.items():
        for m in msgs:
            rig.send(kind, m)
    ws = rig.fly(t, 0.4, inputs=True)
    dropped = rig.node.pipeline.health.dropped
    for kind, msgs in bad.items():
        assert dropped[kind] - before[kind] == len(msgs), (kind, dropped)
    assert finite_wrenches(ws)
    assert ws[-1].wrench.force.z > 10_000.0          # the good inputs still drive the rotor
    vals = status_values(rig.status("integration"))
    assert int(vals["dropped_controls"]) == len(bad["controls"])
    assert rig.status("input odom").level == DiagnosticStatus.OK


def test_stale_inputs_warn_and_hold(rig):
    ws = rig.fly(T0, 0.5)
    assert rig.status("input odom").level == DiagnosticStatus.OK
    assert rig.status("input controls").level == DiagnosticStatus.OK
    assert rig.status("input accel").level == DiagnosticStatus.OK   # optional, never published
    held = rig.fly(T0 + 500_000_000, 1.5, inputs=False)  # inputs stop, the clock goes on
    for name in ("odom", "imu", "controls"):
        st = rig.status("input " + name)
        assert st.level == DiagnosticStatus.WARN, (name, st.message)
        assert "stale" in st.message
        assert float(status_values(st)["age"]) > 1.0
    assert finite_wrenches(held)
    # holding the last inputs: the rotor keeps its hover thrust
    assert held[-1].wrench.force.z == pytest.approx(ws[-1].wrench.force.z, rel=0.1)
    # inputs come back: fresh again
    rig.fly(T0 + 2 * NS, 0.2)
    assert rig.status("input odom").level == DiagnosticStatus.OK


def test_diagnostics_published(rig):
    rig.fly(T0, 0.2)
    assert rig.ros.spin_until(lambda: rig.col.latest_status("real-time factor") is not None, 3.0)
    names = {s.name.split(": ", 1)[1] for _, sts in rig.col.diagnostics for s in sts}
    assert {"input odom", "input imu", "input controls", "input accel", "integration",
            "real-time factor"} <= names
    rtf = rig.col.latest_status("real-time factor")
    assert "real_time_factor" in status_values(rtf)


def test_clock_jumps_backwards_and_forwards(rig):
    a = rig.fly(T0 + 5 * NS, 0.5)
    # a bag restarting: the clock and the stamps go back by 5 s. rcl re-arms a ROS-time timer one
    # period after a backward jump, so the first output of the new time base may be t0 + 1/rate.
    rig.hover_inputs(T0)
    rig.clock.publish(clock_msg(T0))
    rig.ros.spin_for(0.2)
    period = grid_time(1, RATE)
    b = rig.fly(T0 + period, 0.5)
    assert [stamp_of(m) for m in b] == [T0 + period + grid_time(i, RATE) for i in range(len(b))]
    assert all(stamp_of(m) < T0 + NS for _, m in rig.col.wrenches[-len(b):])
    assert finite_wrenches(a + b)
    assert b[-1].wrench.force.z > 10_000.0
    vals = status_values(rig.status("integration"))
    assert int(vals["time_jumps"]) >= 1
    # forwards by five minutes: no five-minute integration, outputs at the new time, finite
    t_far = T0 + 300 * NS
    steps = rig.node.pipeline.health.steps
    wall = time.monotonic()
    c = rig.fly(t_far, 0.5)
    assert time.monotonic() - wall < 20.0
    assert rig.node.pipeline.health.steps - steps < 1000
    assert stamp_of(c[0]) == t_far and finite_wrenches(c)
    assert c[-1].wrench.force.z > 10_000.0
    assert int(status_values(rig.status("integration"))["time_jumps"]) >= 2
    assert rig.status("integration").level == DiagnosticStatus.OK


def test_wrong_joint_names(rig):
    rig.fly(T0, 0.2)
    t = T0 + 200_000_000
    rig.send("controls", controls_msg(t, names=["Collective", "throttle"], positions=[0.3, 1.0]))
    rig.send("controls", controls_msg(t + 1, names=["throttle"], positions=[0.5]))
    ws = rig.fly(t + 20_000_000, 0.3)
    assert rig.node._warned_joints == {"Collective", "throttle"}
    assert rig.node.pipeline.health.unknown_joints == {"Collective", "throttle"}
    assert finite_wrenches(ws)
    assert "throttle" in status_values(rig.status("integration"))["unknown_joints"]


def test_exploding_state_resets_and_reports_error(rig):
    rig.fly(T0, 0.2)
    # a 30 rad/s pitch rate: no rigid blade survives
    ws = rig.fly(T0 + 200_000_000, 0.6, w=(0.0, 30.0, 0.0))
    assert rig.node.pipeline.health.resets > 0
    st = rig.status("integration")
    assert st.level == DiagnosticStatus.ERROR
    assert "reset" in st.message
    assert finite_wrenches(ws)
    ok = rig.fly(T0 + 800_000_000, 0.4)  # back to sane inputs: keeps running
    assert finite_wrenches(ok) and ok[-1].wrench.force.z > 0.0


def test_inputs_are_read_from_the_wire_bytes(rig):
    """The raw subscriptions' direct CDR read takes every message of a flight.

    The typed rclpy fallback reads none (bagio.live_payload; test_live_payload.py holds its
    numbers to rclpy's), and the rotor still flies on those inputs.
    """
    ws = rig.fly(T0, 0.3)
    node = rig.node
    assert node.typed_reads == 0
    assert sum(node._received[k] for k in ("odom", "imu", "controls")) > 30
    assert finite_wrenches(ws) and ws[-1].wrench.force.z > 0.0


def test_big_endian_input_is_read_by_rclpy(rig):
    """A message the direct CDR read refuses (big-endian) is deserialized by rclpy instead.

    Truth: the values rosbags serialized big-endian arrive in the pipeline unchanged.
    """
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    Vector3 = T["geometry_msgs/msg/Vector3"]
    msg = T["sensor_msgs/msg/Imu"](
        header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=7, nanosec=5),
                                        frame_id="imu_link"),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=np.zeros(9), angular_velocity=Vector3(x=0.1, y=-0.2, z=0.3),
        angular_velocity_covariance=np.zeros(9),
        linear_acceleration=Vector3(x=1.5, y=-2.5, z=9.75),
        linear_acceleration_covariance=np.zeros(9))
    raw = bytes(ts.serialize_cdr(msg, "sensor_msgs/msg/Imu", little_endian=False))
    node = rig.node
    node._on_imu(raw)
    assert node.typed_reads == 1 and node._callback_errors == 0
    node._drain_inbox()
    imu = node.pipeline.imu
    assert imu.stamps[-1] == 7 * NS + 5
    assert imu.values[-1].tolist() == [1.5, -2.5, 9.75, 0.1, -0.2, 0.3]   # f, then ω


def test_callbacks_never_raise(rig):
    node = rig.node
    for cb in (node._on_odom, node._on_imu, node._on_controls, node._on_accel):
        cb(None)                  # not even a message
    assert node._callback_errors == 4
    rig.fly(T0, 0.2)


def test_unknown_parameter_change_ignored_by_schema_callback(rig):
    res = rig.node.set_parameters([Parameter("use_sim_time", value=True)])
    assert res[0].successful
    res = rig.node.set_parameters([Parameter("num_blades", value=3)])
    assert res[0].successful
    ws = rig.fly(T0, 0.2)
    names = [n for _, m in rig.col.states[-1:] for n in m.name]
    assert names[-1] == "rotor" and len(names) == 3 * 3 + 1
    assert finite_wrenches(ws)


# -- frames, through the pipeline the node uses ------------------------------------------------

FAST = {"num_elements": 8}


def run(params: dict, samples, t_end: float, rate: float = 100.0):
    """Feed (t_ns, odom, imu, controls, accel) samples and advance at `rate`; return outputs."""
    pl = Pipeline(load_parameters([UH60], {**FAST, **params}))
    outs = []
    it = iter(samples)
    nxt = next(it, None)
    for k in range(int(t_end * rate) + 1):
        t = grid_time(k, rate)
        while nxt is not None and nxt[0] <= t:
            ts, od, im, ct, ac = nxt
            if od is not None:
                pl.add_odometry(ts, *od)
            if im is not None:
                pl.add_imu(ts, *im)
            if ct is not None:
                pl.add_controls(ts, *ct)
            if ac is not None:
                pl.add_accel(ts, *ac)
            nxt = next(it, None)
        outs.append(pl.advance(t))
    assert pl.health.resets == 0
    return outs


def quat(roll, pitch, yaw):
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array([sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy])


def flight(s):
    """Return a maneuvering flight at time s.

    Attitude, body velocity, rates, specific force, controls.
    """
    roll, pitch, yaw = 0.1 * math.sin(1.1 * s), 0.05 + 0.04 * math.sin(0.7 * s), 0.2 * s
    v = np.array([20.0 + 2 * s, 1.5 * math.sin(0.9 * s), -0.5])
    w = np.array([0.3 * math.cos(1.1 * s), 0.1 * math.cos(0.7 * s), 0.2 + 0.1 * math.sin(s)])
    wd = np.array([-0.33 * math.sin(1.1 * s), -0.07 * math.sin(0.7 * s), 0.1 * math.cos(s)])
    f = np.array([1.0 + 0.3 * math.sin(2 * s), 0.5 * math.sin(1.3 * s),
                  G + 1.0 * math.sin(1.6 * s)])
    ctl = (0.3 + 0.02 * math.sin(s), 0.03 * math.sin(1.4 * s), -0.04,
           27.0 + 0.2 * math.sin(0.5 * s))
    return quat(roll, pitch, yaw), v, w, wd, f, ctl


def controls_tuple(ctl):
    th0, a1s, b1s, om = ctl
    return (["collective", "lateral_cyclic", "longitudinal_cyclic", "rotor"], [th0, a1s, b1s, 0.0],
            [0.0, 0.0, 0.0, om])


def test_clockwise_rotor_in_mirrored_flight_gives_mirrored_loads():
    """Check that a clockwise rotor in mirrored flight gives mirrored loads.

    Mirror the aircraft in its x-z plane: polar vectors y -> -y, axial vectors x, z -> -x, -z,
    attitude roll, yaw -> -roll, -yaw, lateral cyclic (aircraft meaning) -> -A1s, hub and IMU
    positions y -> -y, lateral shaft tilt -> -j. A cw rotor then flies exactly like the ccw one:
    same flap, lag and pitch, hub force y and moment x, z reversed.
    """
    P = np.diag([1.0, -1.0, 1.0])
    A = -P                                  # axial vectors under the mirror
    base = {"hub_position": [0.4, 0.3, 1.7], "imu_position": [0.5, 0.2, -0.1],
            "shaft_tilt_lateral": 0.03, "inflow_model": "pitt_peters"}
    mirrored = {"hub_position": [0.4, -0.3, 1.7], "imu_position": [0.5, -0.2, -0.1],
                "shaft_tilt_lateral": -0.03, "inflow_model": "pitt_peters",
                "rotation_direction": "cw"}
    s1, s2 = [], []
    for i in range(151):
        t = i * NS // 100
        q, v, w, wd, f, ctl = flight(t / NS)
        qm = np.array([-q[0], q[1], -q[2], q[3]])
        s1.append((t, (q, v, w), (w, f), controls_tuple(ctl), (np.zeros(3), wd)))
        th0, a1s, b1s, om = ctl
        s2.append((t, (qm, P @ v, A @ w), (A @ w, P @ f), controls_tuple((th0, -a1s, b1s, om)),
                   (np.zeros(3), A @ wd)))
    o1 = run(base, s1, 1.5)
    o2 = run(mirrored, s2, 1.5)
    for a, b in zip(o1, o2):
        scale_f = max(1.0, np.max(np.abs(a.force)))
        scale_m = max(1.0, np.max(np.abs(a.moment)))
        np.testing.assert_allclose(b.force, P @ a.force, rtol=0, atol=1e-8 * scale_f)
        np.testing.assert_allclose(b.moment, A @ a.moment, rtol=0, atol=1e-8 * scale_m)
        np.testing.assert_allclose(b.positions, a.positions, rtol=0, atol=1e-9)
        np.testing.assert_allclose(b.velocities, a.velocities, rtol=0, atol=1e-7)
    # and it is not trivially symmetric: the lateral force and the roll moment are not zero
    assert max(abs(o.force[1]) for o in o1) > 100.0
    assert max(abs(o.moment[0]) for o in o1) > 100.0


def test_imu_away_from_cg_is_moved_to_the_cg():
    """Check that an IMU away from the c.g. is moved to the c.g.

    An IMU at r reads f + ω̇×r + ω×(ω×r); with imu_position = r the blades move as with an IMU
    at the c.g. (to interpolation accuracy), and clearly not so without the correction.
    """
    r = np.array([2.0, -0.8, 1.2])
    s_cg, s_off = [], []
    for i in range(301):
        t = i * NS // 200
        q, v, w, wd, f, ctl = flight(t / NS)
        w, wd = 4 * w, 4 * wd  # brisk rotation: a lever-arm effect worth testing
        f_imu = f + np.cross(wd, r) + np.cross(w, np.cross(w, r))
        c = controls_tuple(ctl)
        s_cg.append((t, (q, v, w), (w, f), c, (np.zeros(3), wd)))
        s_off.append((t, (q, v, w), (w, f_imu), c, (np.zeros(3), wd)))
    ref = run({}, s_cg, 1.5)
    moved = run({"imu_position": r.tolist()}, s_off, 1.5)
    wrong = run({}, s_off, 1.5)

    def err(outs):
        return max(np.max(np.abs(a.positions - b.positions)) for a, b in zip(outs, ref))

    assert err(moved) < 1e-5
    assert err(wrong) > 100 * err(moved)
    assert err(wrong) > 1e-3


def test_specific_force_with_and_without_gravity():
    """Check the specific force with and without gravity.

    REP-145: linear_acceleration is a − g (reads +g up at rest). An IMU that reports a
    (imu_includes_gravity false) gives the same rotor once the node adds g from the attitude.
    """
    s_f, s_a = [], []
    for i in range(201):
        t = i * NS // 100
        q, v, w, wd, f, ctl = flight(t / NS)
        x, y, z, qw = q / np.linalg.norm(q)
        g_base = -G * np.array([2 * (x * z - y * qw), 2 * (y * z + x * qw),
                                1 - 2 * (x * x + y * y)])
        c = controls_tuple(ctl)
        s_f.append((t, (q, v, w), (w, f), c, (np.zeros(3), wd)))
        s_a.append((t, (q, v, w), (w, f + g_base), c, (np.zeros(3), wd)))
    ref = run({}, s_f, 1.5)
    alt = run({"imu_includes_gravity": False}, s_a, 1.5)
    wrong = run({}, s_a, 1.5)
    e = max(np.max(np.abs(a.positions - b.positions)) for a, b in zip(alt, ref))
    e_wrong = max(np.max(np.abs(a.positions - b.positions)) for a, b in zip(wrong, ref))
    assert e < 1e-6
    assert e_wrong > 1e-3 and e_wrong > 1000 * e
    # at rest an IMU reads +g up, which is level hover in still air: the rotor cones upward
    rest = run({}, [(i * NS // 100, ((0, 0, 0, 1), (0, 0, 0), (0, 0, 0)), ((0, 0, 0), (0, 0, G)),
                     controls_tuple((0.3, 0.0, 0.0, 27.0)), None) for i in range(101)], 1.0)
    assert rest[-1].coning > 0.01 and rest[-1].force[2] > 10_000.0
