#!/usr/bin/env python3
"""Input-to-output latency of the rotor_dynamics node at 200 Hz input (run by hand).

    .venv/bin/python bench/bench_latency.py [--rate 200] [--controls-rate HZ] [--duration 10]
                                            [--params-file config/uh60.yaml]
                                            [--set publish_rate=50 ...]
                                            [--floor | --compare ROUNDS [--both-floors]]
                                            [--raw-floor]

Starts the node as a separate process exactly as a user would (the venv's `rotor_dynamics_node`
with `--ros-args --params-file ...`), publishes `odom` and `imu` at --rate Hz (sensor-data QoS)
and `controls` at --controls-rate (default the same rate), all stamped with the current system
time, and subscribes to `hub_wrench`. Every clock is the same system clock, so stamps and wall
times are comparable.

Definitions (all times in the test process, system clock):

- **input-to-output latency** (the figure the p99 <= 2 ms target is about) of output k, stamped
  t_k: r_k - c_k, where r_k is the arrival time of `hub_wrench` k and c_k is the publish time of
  the input message that *completed* instant t_k, i.e. the moment from which every input topic had
  published a message stamped >= t_k (the later of: the first odom, the first IMU and the first
  controls message stamped >= t_k). Before c_k no implementation that obeys "outputs use only
  samples stamped <= t_k, and all of them" can publish t_k, so this is the node's own delay:
  trigger, computation, both transports.
- **sample age at output** of input sample i (an odom+IMU pair stamped t_i, published at p_i):
  r_k - p_i for the first output with s_k >= t_i (the previous bench's "input-to-output"): adds
  the wait for the next grid instant k/publish_rate and for the slowest topic to pass it.
- **output delay** of output k: r_k - s_k, the time from the output instant to its arrival.

--compare ROUNDS measures the node and the floor node (below) alternately in one run, ROUNDS
measurements of --duration s each, and prints what the node adds to the floor (p50 and p99
differences and ratios): the figure to judge the node by on a shared machine, where the absolute
latency moves with the load from run to run. --floor measures bench/latency_floor_node.py
instead: the same topics, QoS, completion rule and executor with no physics, i.e. the latency
Python rclpy and DDS alone give on this machine. ROTOR_DYNAMICS_NODE=/path/to/executable
benchmarks another build of the node (e.g. the one in a colcon install/ tree). The first --warmup
seconds are discarded. Prints count, p50, p99 and max of both, the achieved output rate and the
node's real-time factor from /diagnostics.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rate", type=float, default=200.0, help="odom and IMU rate, Hz")
    ap.add_argument("--duration", type=float, default=10.0, help="measured seconds")
    ap.add_argument("--warmup", type=float, default=2.0, help="discarded seconds at the start")
    ap.add_argument("--params-file", default=str(ROOT / "config" / "uh60.yaml"))
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="-p override for the node")
    ap.add_argument("--collective", type=float, default=0.32)
    ap.add_argument("--controls-rate", type=float, default=None,
                    help="controls rate, Hz (default: --rate; a slower topic completes instants "
                         "later)")
    ap.add_argument("--dump", metavar="FILE.npy",
                    help="save (stamp ns, completing publish s, arrival s) per output")
    ap.add_argument("--floor", action="store_true",
                    help="measure bench/latency_floor_node.py (same trigger rule, no physics) "
                         "instead of the node")
    ap.add_argument("--raw-floor", action="store_true",
                    help="the floor node with raw subscriptions, as the node's, reading only the "
                         "stamps (the floor of a node that does not deserialize its inputs)")
    ap.add_argument("--both-floors", action="store_true",
                    help="with --compare: measure the typed and the raw floor in every round")
    ap.add_argument("--compare", type=int, default=0, metavar="ROUNDS",
                    help="measure the node and the floor node side by side, alternating, ROUNDS "
                         "times each (--duration s per measurement), and print what the node adds "
                         "to the floor")
    args = ap.parse_args(argv)

    os.environ.setdefault("ROS_DOMAIN_ID", "65")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if args.compare > 0:
        return compare(args)
    m = measure(args, args.floor, args.raw_floor)
    if m is None:
        return 1
    report(args, m)
    return 0


def stats(x) -> str:
    return (f"n={len(x)}  p50={np.percentile(x, 50):7.2f} ms  "
            f"p99={np.percentile(x, 99):7.2f} ms  max={np.max(x):7.2f} ms")


def report(args, m: dict) -> None:
    """Print the figures of one measurement."""
    print(f"input {args.rate:g} Hz odom+imu, {m['ctl_rate']:g} Hz controls for {m['span']:.1f} s; "
          f"node: {m['cmd']}")
    print(f"input-to-output latency: {stats(m['comp'])}   "
          f"(completing input published -> output arrived)")
    print(f"sample age at output   : {stats(m['lat'])}   "
          f"(any sample published -> first output covering it)")
    print(f"output delay           : {stats(m['delay'])}")
    print(f"output rate            : {m['rate']:.1f} Hz")
    print(f"real-time factor       : {m['rtf']}")


def compare(args) -> int:
    """Measure node and floor node alternately and print what the node adds.

    The node goes first in odd rounds, the floor in even ones, so a load that drifts during the
    run weighs on both alike. Prints the input-to-output latencies of each pooled over its
    rounds, and the node's excess over the floor: p50 and p99 differences and ratios of the
    pooled figures, and the median over rounds of the per-round differences. --both-floors
    measures the typed and the raw floor in every round (the order rotating), and prints the
    node's excess over each.
    """
    if args.both_floors:
        kinds = [("node ", False, False), ("floor", True, False), ("raw floor", True, True)]
    else:
        kinds = [("node ", False, False), ("floor", True, args.raw_floor)]
    pooled: dict[str, list] = {k[0]: [] for k in kinds}
    per_round: dict[str, list] = {k[0]: [] for k in kinds}
    for r in range(args.compare):
        for name, floor, raw in kinds[r % len(kinds):] + kinds[:r % len(kinds)]:
            m = measure(args, floor, raw)
            if m is None:
                return 1
            print(f"round {r + 1} {name}: input-to-output {stats(m['comp'])}   "
                  f"output {m['rate']:.1f} Hz, "
                  f"load {os.getloadavg()[0]:.2f}", flush=True)
            pooled[name].append(m["comp"])
            per_round[name].append((np.percentile(m["comp"], 50), np.percentile(m["comp"], 99)))
    node = np.concatenate(pooled["node "])
    print(f"node  (pooled): {stats(node)}")
    n50, n99 = np.percentile(node, 50), np.percentile(node, 99)
    for name, _, _ in kinds[1:]:
        floor = np.concatenate(pooled[name])
        print(f"{name:5s} (pooled): {stats(floor)}")
        f50, f99 = np.percentile(floor, 50), np.percentile(floor, 99)
        d = np.array(per_round["node "]) - np.array(per_round[name])
        print(f"node - {name}: p50 {n50 - f50:+.2f} ms (x{n50 / f50:.2f}), "
              f"p99 {n99 - f99:+.2f} ms (x{n99 / f99:.2f}); median of the {args.compare} "
              f"per-round differences: p50 {np.median(d[:, 0]):+.2f} ms, "
              f"p99 {np.median(d[:, 1]):+.2f} ms")
    return 0


def measure(args, floor: bool, raw: bool = False) -> dict | None:
    """Start the node (or the floor node), feed it for --warmup + --duration s, stop it.

    Returns the latencies (ms) and rates of the measured span, or None if it never published.
    """
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu, JointState

    if floor:   # the same trigger rule without the physics: what rclpy and DDS cost here
        cmd = [sys.executable, str(Path(__file__).with_name("latency_floor_node.py"))]
    else:
        cmd = [str(Path(os.environ.get("ROTOR_DYNAMICS_NODE",
                                       Path(sys.executable).parent / "rotor_dynamics_node")))]
    cmd += ["--ros-args", "--params-file", args.params_file]
    for s in args.set:
        cmd += ["-p", s.replace("=", ":=", 1)]
    launched = time.monotonic()
    env = dict(os.environ, LATENCY_FLOOR_RAW="1" if raw else "0")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env)

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("latency_bench", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    odom_pub = node.create_publisher(Odometry, "odom", qos_profile_sensor_data)
    imu_pub = node.create_publisher(Imu, "imu", qos_profile_sensor_data)
    ctl_pub = node.create_publisher(JointState, "controls", 10)
    inputs: list[tuple[int, float]] = []        # (stamp ns, publish wall time s)
    ctl_inputs: list[tuple[int, float]] = []    # controls (stamp ns, publish wall time s)
    outputs: list[tuple[int, float]] = []       # (stamp ns, arrival wall time s)
    rtf: list[str] = []
    measuring = [False]

    def wall_ns() -> int:
        return time.time_ns()

    def on_wrench(m: WrenchStamped) -> None:
        outputs.append((m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec, time.time()))

    def on_diag(m: DiagnosticArray) -> None:
        for s in m.status:
            if s.name.endswith("real-time factor"):
                rtf.append(s.message)

    node.create_subscription(WrenchStamped, "hub_wrench", on_wrench, 100)
    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    n_tick = [0]

    def publish() -> None:
        t = wall_ns()
        o = Odometry()
        o.header.stamp.sec, o.header.stamp.nanosec = divmod(t, 1_000_000_000)
        o.pose.pose.orientation.w = 1.0
        i = Imu()
        i.header.stamp = o.header.stamp
        i.linear_acceleration.z = 9.80665
        send_ctl = n_tick[0] % max(1, int(round(args.rate / ctl_rate))) == 0
        if send_ctl:
            c = JointState()
            c.header.stamp = o.header.stamp
            c.name = ["collective", "lateral_cyclic", "longitudinal_cyclic", "rotor"]
            c.position = [args.collective, 0.0, 0.0, 0.0]
            c.velocity = [0.0, 0.0, 0.0, 27.0]
            ctl_pub.publish(c)
            if measuring[0]:
                ctl_inputs.append((t, time.time()))
        odom_pub.publish(o)
        imu_pub.publish(i)
        n_tick[0] += 1
        if measuring[0]:
            inputs.append((t, time.time()))   # after the last publish of the tick

    ctl_rate = args.controls_rate or args.rate
    node.create_timer(1.0 / args.rate, publish)
    try:
        deadline = time.monotonic() + 120.0
        while not outputs and time.monotonic() < deadline and proc.poll() is None:
            ex.spin_once(timeout_sec=0.05)
        # start-up as `ros2 run` sees it: launch to the first hub_wrench
        if outputs and not args.compare:
            print(f"start-up               : first output "
                  f"{time.monotonic() - launched:.2f} s after launch")
        if not outputs:
            print("no output from the node:", proc.poll(), file=sys.stderr)
            return None
        end_warm = time.monotonic() + args.warmup
        while time.monotonic() < end_warm:
            ex.spin_once(timeout_sec=0.01)
        outputs.clear()
        measuring[0] = True
        t_start = time.monotonic()
        end = t_start + args.duration
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
        measuring[0] = False
        span = time.monotonic() - t_start
        tail = time.monotonic() + 0.5          # outputs for the last inputs
        while time.monotonic() < tail:
            ex.spin_once(timeout_sec=0.01)
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)

    out = np.array(outputs, dtype=object)
    o_stamp = np.array([s for s, _ in outputs], dtype=np.int64)
    o_arr = np.array([r for _, r in outputs])
    order = np.argsort(o_stamp, kind="stable")
    o_stamp, o_arr = o_stamp[order], o_arr[order]
    lat = []
    for t_i, p_i in inputs:
        k = np.searchsorted(o_stamp, t_i, side="left")
        if k < len(o_stamp):
            lat.append(o_arr[k] - p_i)
    lat = np.array(lat) * 1e3
    # completion latency: r_k - c_k, c_k = the later of the first odom/IMU and the first controls
    # published with a stamp >= t_k (odom and IMU go out together, after the controls of a tick)
    i_st = np.array([s for s, _ in inputs], dtype=np.int64)
    i_pub = np.array([p for _, p in inputs])
    c_st = np.array([s for s, _ in ctl_inputs], dtype=np.int64)
    c_pub = np.array([p for _, p in ctl_inputs])
    comp, rows = [], []
    for s_k, r_k in zip(o_stamp, o_arr):
        a = np.searchsorted(i_st, s_k, side="left")
        b = np.searchsorted(c_st, s_k, side="left")
        if a < len(i_st) and b < len(c_st) and a > 0:   # an output inside the measured window
            comp.append(r_k - max(i_pub[a], c_pub[b]))
            rows.append((s_k, max(i_pub[a], c_pub[b]), r_k))
    comp = np.array(comp) * 1e3
    if args.dump:
        np.save(args.dump, np.array(rows, dtype=float))
    delay = (o_arr - o_stamp / 1e9) * 1e3
    n_out = int(np.sum(o_stamp / 1e9 <= o_stamp[0] / 1e9 + span)) if len(out) else 0

    return {"cmd": " ".join(cmd[1:]), "ctl_rate": ctl_rate, "span": span, "comp": comp,
            "lat": lat, "delay": delay, "rate": n_out / span, "rtf": rtf[-1] if rtf else "n/a"}


if __name__ == "__main__":
    sys.exit(main())
