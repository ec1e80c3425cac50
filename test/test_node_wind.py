"""The node's `wind` topic (DESIGN §8), live on sim time: in-process node, a driver owning /clock.

Truths: the pipeline fed the same messages (its own tests hold it to Galilean invariance,
test_wind.py), and the messages' own stamps for the freshness on /diagnostics.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from node_support import (
    UH60,
    Collector,
    Ros,
    clock_msg,
    controls_msg,
    imu_msg,
    odom_msg,
    stamp,
    status_values,
    wrench_vector,
)
from rotor_dynamics.config import load_parameters
from rotor_dynamics.node import WARN_THROTTLE, RotorDynamicsNode
from rotor_dynamics.pipeline import NS, Pipeline, grid_index, grid_time

DOMAIN = int(os.environ.get("ROS_DOMAIN_ID", "68"))  # this test publishes /clock
RATE = 50.0
T0 = 200 * NS
PARAMS = {"num_elements": 8}


def wind_msg(t_ns, v, frame="odom") -> Vector3Stamped:
    m = Vector3Stamped()
    m.header.stamp = stamp(t_ns)
    m.header.frame_id = frame
    m.vector.x, m.vector.y, m.vector.z = (float(x) for x in v)
    return m


def stamp_of(m) -> int:
    return m.header.stamp.sec * NS + m.header.stamp.nanosec


class Rig:
    """The node on sim time with publishers of its inputs and the clock, and an offline replica.

    The replica is a Pipeline fed the same numbers, advanced on the same grid.
    """

    def __init__(self, ros: Ros) -> None:
        self.ros = ros
        overrides = [Parameter("use_sim_time", value=True), Parameter("publish_rate", value=RATE)]
        overrides += [Parameter(k, value=v) for k, v in PARAMS.items()]
        self.node = RotorDynamicsNode(
            context=ros.context,
            cli_args=["--ros-args", "--params-file", str(UH60)],
            parameter_overrides=overrides,
        )
        ros.add(self.node)
        d = self.driver = ros.node("wind_driver")
        self.col = Collector(d, "")
        self.pubs = {
            "odom": d.create_publisher(Odometry, "odom", qos_profile_sensor_data),
            "imu": d.create_publisher(Imu, "imu", qos_profile_sensor_data),
            "controls": d.create_publisher(JointState, "controls", 10),
            "wind": d.create_publisher(Vector3Stamped, "wind", 10),
        }
        self.clock = d.create_publisher(Clock, "/clock", 10)
        assert ros.spin_until(
            lambda: (
                all(p.get_subscription_count() >= 1 for p in self.pubs.values())
                and self.clock.get_subscription_count() >= 1
            ),
            10.0,
        )
        params = load_parameters([UH60], {"publish_rate": RATE, **PARAMS})
        assert self.node.pipeline.params == params
        self.replica = Pipeline(params)
        self.still = Pipeline(params)  # the same flight without any wind message

    def send(self, kind: str, msg) -> None:
        n = self.node._received[kind] + 1
        self.pubs[kind].publish(msg)
        assert self.ros.spin_until(lambda: self.node._received[kind] >= n, 5.0), (
            f"{kind} not received"
        )
        t = stamp_of(msg)
        for pl in (self.replica, self.still):
            if kind == "odom":
                q, v, w = (
                    msg.pose.pose.orientation,
                    msg.twist.twist.linear,
                    msg.twist.twist.angular,
                )
                pl.add_odometry(
                    t,
                    (q.x, q.y, q.z, q.w),
                    (v.x, v.y, v.z),
                    (w.x, w.y, w.z),
                    msg.header.frame_id,
                    msg.child_frame_id,
                )
            elif kind == "imu":
                w, a = msg.angular_velocity, msg.linear_acceleration
                pl.add_imu(t, (w.x, w.y, w.z), (a.x, a.y, a.z))
            elif kind == "controls":
                pl.add_controls(t, list(msg.name), list(msg.position), list(msg.velocity))
            elif pl is self.replica:
                pl.add_wind(t, (msg.vector.x, msg.vector.y, msg.vector.z), msg.header.frame_id)

    def step(self, t_ns: int, wind=None, frame="odom"):
        """Send inputs stamped t_ns (forward flight at 10 m/s, yawed), then the clock.

        Return (live, replica, still-air replica) outputs of the instant.
        """
        q = (0.0, 0.0, 0.3894183423086505, 0.9210609940028851)  # yaw 0.8 rad
        self.send("odom", odom_msg(t_ns, q=q, v=(10.0, 0.0, 0.0)))
        self.send("imu", imu_msg(t_ns))
        self.send("controls", controls_msg(t_ns, collective=0.3))
        if wind is not None:
            self.send("wind", wind_msg(t_ns, wind, frame))
        t_k = grid_time(grid_index(t_ns, RATE), RATE)
        self.clock.publish(clock_msg(t_ns))
        assert self.ros.spin_until(
            lambda: any(stamp_of(m) == t_k for _, m in self.col.wrenches[-5:]), 5.0
        )
        live = next(m for _, m in reversed(self.col.wrenches) if stamp_of(m) == t_k)
        return wrench_vector(live), self.replica.advance(t_k), self.still.advance(t_k)

    def status(self, suffix: str) -> DiagnosticStatus:
        for s in self.node.diagnostics().status:
            if s.name.endswith(suffix):
                return s
        raise KeyError(suffix)


@pytest.fixture
def rig():
    ros = Ros(domain_id=DOMAIN)
    r = Rig(ros)
    yield r
    ros.close()


def test_wind_message_changes_hub_wrench_as_the_pipeline_predicts(rig):
    """Check that a wind message changes hub_wrench as the pipeline predicts.

    A 12 m/s world-frame wind from the side, sent at 50 Hz with the inputs, then a body-frame
    one: every live hub_wrench equals the replica's (1e-9), and differs from the still-air
    replica's by newtons to kilonewtons (the wind acts). Diagnostics: `input wind` is OK
    "not published" before, OK fresh with the message's frame and velocity while it comes.
    """
    st = rig.status("input wind")
    assert st.level == DiagnosticStatus.OK and "not published" in st.message
    assert status_values(st)["frame"].startswith("world (wind_velocity)")
    diffs = []
    for i in range(40):
        t = T0 + grid_time(i, RATE)
        if i < 20:
            wind, frame = (8.0, -9.0, 0.5), "odom"
        else:
            wind, frame = (-3.0, 11.0, 0.0), "base_link"
        live, ref, still = rig.step(t, wind, frame)
        np.testing.assert_allclose(
            live, np.concatenate([ref.force, ref.moment]), rtol=1e-9, atol=1e-6
        )
        diffs.append(np.max(np.abs(np.concatenate([ref.force - still.force]))))
    assert min(diffs[5:]) > 10.0 and max(diffs) > 500.0, diffs
    st = rig.status("input wind")
    vals = status_values(st)
    assert st.level == DiagnosticStatus.OK and st.message == "fresh"
    assert vals["frame"] == "body" and vals["velocity"] == "-3,11,0" and float(vals["age"]) < 0.1


def test_stale_wind_is_held_and_reported(rig):
    """Check that stale wind is held and reported.

    After the wind stops (the other inputs go on), `input wind` turns WARN "stale" with its age
    (truth: the clock minus the last wind stamp) once that exceeds input_timeout, and the wind is
    held: the live wrench still equals the replica's, which holds the last wind.
    """
    for i in range(10):
        rig.step(T0 + grid_time(i, RATE), (0.0, 15.0, 0.0))
    last_wind = T0 + grid_time(9, RATE)
    for i in range(10, 50):
        t = T0 + grid_time(i, RATE)
        live, ref, still = rig.step(t)
        np.testing.assert_allclose(
            live, np.concatenate([ref.force, ref.moment]), rtol=1e-9, atol=1e-6
        )
    assert np.max(np.abs(ref.force - still.force)) > 10.0  # still the held wind
    st = rig.status("input wind")
    age = float(status_values(st)["age"])
    assert st.level == DiagnosticStatus.WARN and "stale" in st.message
    assert age == pytest.approx((t - last_wind) / NS, abs=1e-6) and age > 0.5


def test_wind_in_an_unknown_frame_is_refused_with_a_throttled_warning(rig, capfd):
    """Check that wind in an unknown frame is refused with a throttled warning.

    Three wind messages in frame 'map' (neither 'odom' nor 'base_link'): all refused, counted
    on /diagnostics (refused_frame 3, last_refused_frame map), the outputs equal the still-air
    replica's (the parameter's still air holds), and the warning is logged once within the
    throttle period (rcutils' throttle, WARN_THROTTLE s of sim time here).
    """
    rig.step(T0)
    capfd.readouterr()
    for i in range(1, 4):
        live, ref, still = rig.step(T0 + grid_time(i, RATE), (5.0, 5.0, 0.0), "map")
        np.testing.assert_allclose(
            live, np.concatenate([still.force, still.moment]), rtol=1e-9, atol=1e-6
        )
    assert (grid_time(3, RATE)) / NS < WARN_THROTTLE
    err = capfd.readouterr().err
    assert err.count("wind: message refused, frame 'map'") == 1, err
    vals = status_values(rig.status("input wind"))
    assert vals["refused_frame"] == "3" and vals["last_refused_frame"] == "map"
    assert rig.node.pipeline.health.wind_refused_frame == 3 and not rig.node.pipeline.wind.stamps
