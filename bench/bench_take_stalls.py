#!/usr/bin/env python3
"""Why the node does not take other topics' waiting messages inside a callback (run by hand).

    .venv/bin/python bench/bench_take_stalls.py [--seconds 8] [--rounds 3]

A publisher process sends two Imu topics, A and B, at 200 Hz. A subscriber with rclpy's
SingleThreadedExecutor (as the node) receives them either plainly (one callback per message)
or with every callback also taking whatever waits on both subscriptions
(`subscription.handle.take_message`, the call the executor itself makes). Taking a burst in one
callback would save the executor cycles between its messages (~0.2 ms of rclpy's Python each,
docs/node.md), but with rmw_fastrtps_cpp here it loses executor wake-ups: the subscriber then
sleeps until a timer wakes it. The figure printed is the longest silence between received
messages and the number longer than 8 ms (the messages come every 5 ms).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time


def publish(seconds: float) -> int:
    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu
    rclpy.init()
    node = rclpy.create_node("take_stalls_pub")
    pubs = [node.create_publisher(Imu, topic, qos_profile_sensor_data) for topic in "AB"]
    msg = Imu()
    end = time.time() + seconds
    while time.time() < end:
        for pub in pubs:
            pub.publish(msg)
        time.sleep(0.005)
    return 0


def receive(take: bool, seconds: float) -> tuple[float, int]:
    import numpy as np
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("take_stalls_sub", context=context)
    arrivals: list[float] = []

    def on_message(msg) -> None:
        arrivals.append(time.time())
        while take:
            taken = [s.handle.take_message(s.msg_type, False) for s in subs]
            if all(t is None for t in taken):
                break
            arrivals.extend(time.time() for t in taken if t is not None)

    subs = [node.create_subscription(Imu, topic, on_message, qos_profile_sensor_data)
            for topic in "AB"]
    node.create_timer(0.02, lambda: None)   # the node's output timer: what ends a silence
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    pub = subprocess.Popen([sys.executable, __file__, "--publish", str(seconds)])
    end = time.time() + seconds + 1.0
    while time.time() < end:
        executor.spin_once(timeout_sec=0.1)
    pub.wait()
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)
    t = np.array(arrivals)
    gaps = np.diff(t[(t > t[0] + 1.0) & (t < t[-1] - 0.5)])   # discovery and the end left out
    return float(gaps.max()), int((gaps > 0.008).sum())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--publish", type=float, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.publish is not None:
        return publish(args.publish)
    os.environ.setdefault("ROS_DOMAIN_ID", "66")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    for r in range(args.rounds):
        for take in (False, True):
            longest, over = receive(take, args.seconds)
            print(f"round {r + 1} {'take ' if take else 'plain'}: longest silence "
                  f"{longest * 1e3:5.1f} ms, {over} longer than 8 ms", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
