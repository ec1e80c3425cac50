#!/usr/bin/env python3
"""The latency floor of rclpy on this machine, for bench_latency.py --floor (run by hand).

A node named like ours, with the same input topics and QoS, the same completion rule (output
instant t_k is published once odom, imu and controls have each delivered a message stamped
>= t_k) and the same single-threaded executor, but no physics: it publishes an empty
WrenchStamped stamped t_k on `hub_wrench`. bench_latency.py measures it with the definition it
applies to the real node, so the difference between the two is what the rotor model, its input
handling and its other outputs cost; this node's own figure is what Python rclpy and DDS cost.

LATENCY_FLOOR_RAW=1 (bench_latency.py --raw-floor) subscribes raw and publishes CDR bytes, as the
node does, and reads only the stamps: the floor of a node that neither deserializes its inputs
nor converts its output from a message object.
"""
from __future__ import annotations

import os
import struct
import sys

NS = 1_000_000_000
STAMP = struct.Struct("<iI")


def main() -> int:
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu, JointState

    class FloorNode(Node):
        def __init__(self) -> None:
            super().__init__("rotor_dynamics",
                             automatically_declare_parameters_from_overrides=True)
            self.period = int(round(NS / float(self.get_parameter_or(
                "publish_rate", rclpy.Parameter("publish_rate", value=50.0)).value)))
            self.newest: dict[str, int] = {}
            self.next_t: int | None = None
            self.msg = WrenchStamped()
            self.pub = self.create_publisher(WrenchStamped, "hub_wrench", 10)
            raw = os.environ.get("LATENCY_FLOOR_RAW", "") == "1"
            self.raw = bytearray(serialize_message(self.msg)) if raw else None
            for kind, typ, qos in (("odom", Odometry, qos_profile_sensor_data),
                                   ("imu", Imu, qos_profile_sensor_data),
                                   ("controls", JointState, 10)):
                self.create_subscription(typ, kind, lambda m, k=kind: self.on_input(k, m), qos,
                                         raw=raw)

        def on_input(self, kind: str, msg) -> None:
            if isinstance(msg, bytes):   # header.stamp after the 4-byte CDR encapsulation
                sec, nanosec = STAMP.unpack_from(msg, 4)
                self.newest[kind] = sec * NS + nanosec
            else:
                self.newest[kind] = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
            if len(self.newest) < 3:
                return
            complete = min(self.newest.values())
            if self.next_t is None:
                self.next_t = (complete // self.period + 1) * self.period
            while self.next_t <= complete:
                if self.raw is not None:
                    STAMP.pack_into(self.raw, 4, *divmod(self.next_t, NS))
                    self.pub.publish(bytes(self.raw))
                else:
                    self.msg.header.stamp.sec, self.msg.header.stamp.nanosec = divmod(self.next_t,
                                                                                      NS)
                    self.pub.publish(self.msg)
                self.next_t += self.period

    rclpy.init(args=sys.argv)
    node = FloorNode()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
