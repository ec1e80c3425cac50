"""Live equals offline, to 1e-9.

The node on `use_sim_time` with a `/clock`, fed a recorded maneuver, gives the numbers of a
Pipeline fed the same samples and advanced on the same grid.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from node_support import (G, UH60, Collector, Ros, accel_msg, clock_msg, controls_msg,
                          feed_pipeline, imu_msg, odom_msg, wrench_vector)
from rotor_dynamics.config import load_parameters
from rotor_dynamics.node import RotorDynamicsNode
from rotor_dynamics.pipeline import NS, Pipeline, grid_index, grid_time

DOMAIN = 62          # a domain of its own: this test publishes /clock
RATE = 50.0
T0 = 100 * NS        # the recording starts at t = 100 s
DURATION = 3.0


def quat_from_euler(roll, pitch, yaw):
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def recording():
    """Return (stamp ns, kind, message) of a 3 s maneuver.

    Collective ramp, cyclic, pitch/roll rates, accelerating forward flight, a small rotor-speed
    droop; odometry/IMU/accel at 100 Hz with slightly different phases, controls at 50 Hz.
    """
    out = []
    n = int(DURATION * 100)
    for i in range(n):
        t = T0 + i * NS // 100
        s = (t - T0) / NS
        p, q, r = 0.15 * math.sin(2.1 * s), 0.2 * math.sin(1.3 * s), 0.05 * s
        roll, pitch = 0.15 / 2.1 * (1 - math.cos(2.1 * s)), 0.2 / 1.3 * (1 - math.cos(1.3 * s))
        u = 5.0 + 4.0 * s
        out.append((t, "odom", odom_msg(t, quat_from_euler(roll, pitch, 0.05 * s * s / 2),
                                        (u, 0.3 * math.sin(s), -0.5 * s), (p, q, r))))
        ti = t + 3_000_000   # the IMU samples 3 ms after the odometry
        out.append((ti, "imu", imu_msg(ti, (p, q, r),
                                       (4.0 + 0.5 * math.sin(3 * s), 0.3 * math.cos(2 * s),
                                        G + 1.5 * math.sin(1.7 * s)))))
        ta = t + 7_000_000
        out.append((ta, "accel", accel_msg(ta, (4.0, 0.0, 0.1),
                                           (0.15 * 2.1 * math.cos(2.1 * s),
                                            0.2 * 1.3 * math.cos(1.3 * s), 0.05))))
        if i % 2 == 0:
            tc = t + 1_000_000
            out.append((tc, "controls", controls_msg(
                tc, collective=0.25 + 0.08 * min(s, 1.5), lateral=0.03 * math.sin(2.0 * s),
                longitudinal=-0.02 - 0.01 * s, omega=27.0 - 0.3 * math.sin(0.8 * s))))
    out.sort(key=lambda x: x[0])
    return out


@pytest.fixture
def ros():
    r = Ros(domain_id=DOMAIN)
    yield r
    r.close()


def test_live_equals_offline(ros):
    overrides = [Parameter("use_sim_time", value=True), Parameter("publish_rate", value=RATE),
                 Parameter("imu_position", value=[1.0, 0.2, -0.3])]
    node = RotorDynamicsNode(context=ros.context,
                             cli_args=["--ros-args", "--params-file", str(UH60)],
                             parameter_overrides=overrides)
    ros.add(node)
    driver = ros.node("live_offline_driver")
    col = Collector(driver, "")
    pubs = {
        "odom": driver.create_publisher(Odometry, "odom", qos_profile_sensor_data),
        "imu": driver.create_publisher(Imu, "imu", qos_profile_sensor_data),
        "accel": driver.create_publisher(AccelStamped, "accel", qos_profile_sensor_data),
        "controls": driver.create_publisher(JointState, "controls", 10),
    }
    clock = driver.create_publisher(Clock, "/clock", 10)
    assert ros.spin_until(lambda: all(p.get_subscription_count() >= 1 for p in pubs.values())
                          and clock.get_subscription_count() >= 1, 10.0)

    params = load_parameters([UH60], {"publish_rate": RATE, "imu_position": [1.0, 0.2, -0.3]})
    assert node.pipeline.params == params
    offline = Pipeline(params)

    rec = recording()
    k_first = grid_index(T0, RATE) + 1
    k_last = grid_index(rec[-1][0], RATE)
    i = 0
    received = dict(node._received)
    live, off = {}, {}
    for k in range(k_first, k_last + 1):
        t_k = grid_time(k, RATE)
        # every input stamped <= t_k reaches the node before the clock reaches t_k
        batch = []
        while i < len(rec) and rec[i][0] <= t_k:
            batch.append(rec[i])
            i += 1
        for _, kind, msg in batch:
            pubs[kind].publish(msg)
            received[kind] = received.get(kind, 0) + 1
            feed_pipeline(offline, kind, msg)
        assert ros.spin_until(lambda: all(node._received[kd] >= n for kd, n in received.items()),
                              5.0), \
            "the node did not receive the inputs"
        clock.publish(clock_msg(t_k))
        assert ros.spin_until(lambda: any(stamp_of(m) == t_k for _, m in col.wrenches[-3:])
                              and any(stamp_of(m) == t_k for _, m in col.states[-3:]), 5.0), \
            f"no output for t = {t_k} ns"
        off[t_k] = offline.advance(t_k)

    for _, m in col.wrenches:
        live.setdefault(stamp_of(m), {})["wrench"] = wrench_vector(m)
    for _, m in col.states:
        live.setdefault(stamp_of(m), {})["states"] = (list(m.name), np.array(m.position),
                                                      np.array(m.velocity))
    stamps = sorted(live)
    assert stamps == sorted(off), \
        "the node must publish exactly the grid instants the clock passed"
    assert len(stamps) >= DURATION * RATE - 2
    worst = 0.0
    for t in stamps:
        o = off[t]
        ref = np.concatenate([o.force, o.moment])
        got = live[t]["wrench"]
        worst = max(worst, float(np.max(np.abs(got - ref) / np.maximum(1.0, np.abs(ref)))))
        np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-9)
        names, pos, vel = live[t]["states"]
        assert names == o.names
        np.testing.assert_allclose(pos, o.positions, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(vel, o.velocities, rtol=1e-9, atol=1e-9)
    # the maneuver really moved the rotor: loads vary, blades flap and lag
    fz = np.array([live[t]["wrench"][2] for t in stamps])
    assert fz.max() - fz.min() > 1000.0
    assert node.pipeline.health.dropped == {"odom": 0, "imu": 0, "controls": 0, "accel": 0,
                                            "wind": 0}
    print(f"live vs offline: {len(stamps)} outputs, worst relative difference {worst:.3g}")


def stamp_of(m) -> int:
    return m.header.stamp.sec * NS + m.header.stamp.nanosec
