"""Shared helpers of the node tests.

Message builders, an explicit-context ROS fixture, spin loops with deadlines, and a launcher that
starts the node process exactly as a user would.
"""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import AccelStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

ROOT = Path(__file__).resolve().parent.parent
VENV_BIN = Path(sys.executable).parent
NODE_EXE = VENV_BIN / "rotor_dynamics_node"
UH60 = ROOT / "config" / "uh60.yaml"
NS = 1_000_000_000
G = 9.80665
CONTROL_NAMES = ["collective", "lateral_cyclic", "longitudinal_cyclic", "rotor"]


def unique_ns(tag: str) -> str:
    """Return a namespace of its own for each test, so concurrent runs on one domain do not mix."""
    return f"/t_{tag}_{os.getpid()}_{uuid.uuid4().hex[:6]}"


def stamp(t_ns: int) -> Time:
    s, n = divmod(int(t_ns), NS)
    return Time(sec=s, nanosec=n)


def odom_msg(t_ns, q=(0.0, 0.0, 0.0, 1.0), v=(0.0, 0.0, 0.0), w=(0.0, 0.0, 0.0)) -> Odometry:
    m = Odometry()
    m.header.stamp = stamp(t_ns)
    m.header.frame_id = "odom"
    m.child_frame_id = "base_link"
    o = m.pose.pose.orientation
    o.x, o.y, o.z, o.w = (float(x) for x in q)
    lin, ang = m.twist.twist.linear, m.twist.twist.angular
    lin.x, lin.y, lin.z = (float(x) for x in v)
    ang.x, ang.y, ang.z = (float(x) for x in w)
    return m


def imu_msg(t_ns, w=(0.0, 0.0, 0.0), f=(0.0, 0.0, G)) -> Imu:
    m = Imu()
    m.header.stamp = stamp(t_ns)
    m.header.frame_id = "imu_link"
    m.orientation_covariance[0] = -1.0
    m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = (float(x) for x in w)
    a = m.linear_acceleration
    a.x, a.y, a.z = (float(x) for x in f)
    return m


def controls_msg(t_ns, collective=0.2, lateral=0.0, longitudinal=0.0, omega=27.0, names=None,
                 positions=None, velocities=None) -> JointState:
    m = JointState()
    m.header.stamp = stamp(t_ns)
    if names is None:
        m.name = list(CONTROL_NAMES)
        m.position = [float(collective), float(lateral), float(longitudinal), 0.0]
        m.velocity = [0.0, 0.0, 0.0, float(omega)]
    else:
        m.name = list(names)
        m.position = [float(x) for x in positions]
        m.velocity = [float(x) for x in (velocities or [])]
    return m


def accel_msg(t_ns, a=(0.0, 0.0, 0.0), wd=(0.0, 0.0, 0.0)) -> AccelStamped:
    m = AccelStamped()
    m.header.stamp = stamp(t_ns)
    m.header.frame_id = "base_link"
    m.accel.linear.x, m.accel.linear.y, m.accel.linear.z = (float(x) for x in a)
    m.accel.angular.x, m.accel.angular.y, m.accel.angular.z = (float(x) for x in wd)
    return m


def clock_msg(t_ns) -> Clock:
    return Clock(clock=stamp(t_ns))


def feed_pipeline(pl, kind: str, msg) -> None:
    """Give a Pipeline the same numbers the node takes from a message (for offline replicas)."""
    t = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
    if kind == "odom":
        q, v, w = msg.pose.pose.orientation, msg.twist.twist.linear, msg.twist.twist.angular
        pl.add_odometry(t, (q.x, q.y, q.z, q.w), (v.x, v.y, v.z), (w.x, w.y, w.z))
    elif kind == "imu":
        w, a = msg.angular_velocity, msg.linear_acceleration
        pl.add_imu(t, (w.x, w.y, w.z), (a.x, a.y, a.z))
    elif kind == "controls":
        pl.add_controls(t, list(msg.name), list(msg.position), list(msg.velocity))
    elif kind == "accel":
        a, w = msg.accel.linear, msg.accel.angular
        pl.add_accel(t, (a.x, a.y, a.z), (w.x, w.y, w.z))
    else:
        raise ValueError(kind)


class Ros:
    """rclpy with an explicit Context and executor (as rclpy's own tests do)."""

    def __init__(self, domain_id: int | None = None) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []

    def node(self, name: str, **kw):
        n = rclpy.create_node(name, context=self.context, **kw)
        self.add(n)
        return n

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def spin_until(self, predicate, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return predicate()

    def call(self, client, request, timeout: float = 10.0):
        assert client.wait_for_service(timeout_sec=timeout), \
            f"service {client.srv_name} not available"
        future = client.call_async(request)
        end = time.monotonic() + timeout
        while not future.done() and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)
        assert future.done(), f"service {client.srv_name} did not answer"
        return future.result()

    def close(self) -> None:
        for n in self.nodes:
            self.executor.remove_node(n)
            n.destroy_node()
        self.executor.shutdown()
        rclpy.shutdown(context=self.context)


class Collector:
    """Subscribes to a node's outputs and keeps them with their arrival (wall) times."""

    def __init__(self, node, ns: str) -> None:
        self.wrenches: list[tuple[float, WrenchStamped]] = []
        self.states: list[tuple[float, JointState]] = []
        self.diagnostics = []
        from diagnostic_msgs.msg import DiagnosticArray

        node.create_subscription(WrenchStamped, f"{ns}/hub_wrench",
                                 lambda m: self.wrenches.append((time.monotonic(), m)), 100)
        node.create_subscription(JointState, f"{ns}/blade_states",
                                 lambda m: self.states.append((time.monotonic(), m)), 100)
        node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 100)
        self._prefix = ns.strip("/") + "/" if ns.strip("/") else ""

    def _on_diag(self, msg) -> None:
        mine = [s for s in msg.status if s.name.startswith(self._prefix)]
        if mine:
            self.diagnostics.append((time.monotonic(), mine))

    def clear(self) -> None:
        self.wrenches.clear()
        self.states.clear()
        self.diagnostics.clear()

    def latest_status(self, suffix: str):
        for _, statuses in reversed(self.diagnostics):
            for s in statuses:
                if s.name.endswith(suffix):
                    return s
        return None


def status_values(status) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def wrench_vector(m: WrenchStamped) -> np.ndarray:
    f, t = m.wrench.force, m.wrench.torque
    return np.array([f.x, f.y, f.z, t.x, t.y, t.z])


def all_finite(values) -> bool:
    return all(math.isfinite(float(x)) for x in values)


def ros_arg(v) -> str:
    """Return v as the text of a `-p name:=value` command-line parameter."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, list):
        return "[" + ",".join(repr(float(x)) for x in v) + "]"
    return repr(v)


class NodeProcess:
    """The node started as a user would: the console script with --ros-args.

    `overrides` values are passed as given (strings) or through `ros_arg`; `clock_in_ns` remaps
    /clock into the node's namespace, so that a test's clock cannot reach another node on the
    same domain.
    """

    def __init__(self, ns: str = "", params_file=UH60, overrides: dict | None = None, exe=NODE_EXE,
                 log_path: Path | None = None, domain_id: int | None = None,
                 clock_in_ns: bool = False) -> None:
        args = [str(exe), "--ros-args"]
        if ns:
            args += ["-r", f"__ns:={ns}"]
        if clock_in_ns:
            args += ["-r", f"/clock:={ns}/clock"]
        if params_file is not None:
            args += ["--params-file", str(params_file)]
        for k, v in (overrides or {}).items():
            args += ["-p", f"{k}:={v if isinstance(v, str) else ros_arg(v)}"]
        self.args = args
        self.log_path = log_path or Path(
            f"/tmp/rotor_dynamics_node_{os.getpid()}_{uuid.uuid4().hex[:6]}.log")
        self._log = open(self.log_path, "w")
        env = dict(os.environ)
        env.setdefault("PYTHONUNBUFFERED", "1")
        if domain_id is not None:
            env["ROS_DOMAIN_ID"] = str(domain_id)
        self.proc = subprocess.Popen(args, stdout=self._log, stderr=subprocess.STDOUT, env=env,
                                     cwd=str(ROOT))

    def alive(self) -> bool:
        return self.proc.poll() is None

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text()

    def stop(self, timeout: float = 10.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()
        return self.proc.returncode
