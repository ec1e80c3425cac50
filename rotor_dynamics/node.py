"""The rclpy node: odometry, IMU and controls in; hub wrench and blade states out (DESIGN §4).

A thin adapter around `rotor_dynamics.pipeline.Pipeline`, the input-to-step pipeline shared with
the offline evaluator:

- Subscription callbacks (raw subscriptions: the fields are read from the CDR bytes by
  `bagio.live_payload`, rclpy deserializes only what that refuses) convert a message to plain
  numbers (header stamp in integer ns) and queue it; when no step is running they also feed
  the queue into the pipeline (inputs only, in arrival order, as a step would), so the step
  that completes an instant adds one message,
  and integrate toward the next instant as far as the inputs held fix it
  (`Pipeline.prepare_live`: the same steps and numbers), so that step has only its last RK4
  steps left. They never publish and never raise. A header stamp far (> MAX_STAMP_JUMP_NS, 2 s)
  from its topic's previous stamps and from the node's clock is refused before it is queued
  (`pipeline.StampScreen`: a sensor glitch such as sec = 2**31 - 1), counted on /diagnostics.
- A timer at `publish_rate`, in ROS time (so `use_sim_time` with `/clock` works), drains the
  queue into the pipeline and then processes every output instant of the absolute grid
  t_k = k / publish_rate (integer ns, `pipeline.grid_time`) that is <= now and after the last
  processed one: `pipeline.advance_live(t_k)` (input rows, RK4, state check and the packed output
  in one compiled call, `core.live`; the numbers of `pipeline.advance`), then `hub_wrench` and
  `blade_states` stamped t_k, filled from the packed vector into CDR templates and published as
  bytes (`bagio.output_templates`). A
  backlog of more than `MAX_PENDING` instants (a clock jump, or a machine too slow for real time)
  is skipped to the latest instant and counted. The offline evaluator uses the same grid, so a
  bag replayed with `/clock` gives the same numbers live and offline.
- Input trigger (low latency): the input callback that *completes* an instant processes it at
  once instead of leaving it to the next timer tick. Instant t_k is complete when it is <= now
  and every input topic heard from within `input_timeout` has delivered a message stamped >= t_k
  (topics arrive in stamp order, so nothing stamped <= t_k can still come). It does the same
  work as the timer (`step_to`), only earlier, and only for a backlog of at most `MAX_PENDING`
  instants; the timer stays the fallback (a topic that stopped, a clock jump). docs/node.md.
- Parameters are declared from the one schema (`rotor_dynamics.core.schema.SCHEMA`); a change set
  is validated as a whole by the schema and refused with the schema's reason, and applied at the
  next step.
- `/diagnostics` at about 1 Hz (wall clock, so it keeps reporting when `/clock` stops): input
  freshness, integration health, real-time factor.
"""
from __future__ import annotations

import array
import collections
import signal
import struct
import threading
import time
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import AccelStamped, Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.qos_overriding_options import QoSOverridingOptions, QoSPolicyKind
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import String

from .core.schema import BY_NAME, SCHEMA, ParameterError, validate
from .core.live import P_FINITE, P_FORCE, P_JOINTS, P_MOMENT
from .bagio import CdrRefused, live_payload, message_payload, output_templates
from .pipeline import MAX_STAMP_JUMP_NS, NS, Pipeline, StampScreen, grid_index, grid_time
from .urdf import build_urdf

STOP_POLL = 0.1           # s, longest wait before a requested stop is seen
MAX_PENDING = 5            # more output instants than this pending at a tick: skip to the latest
DIAGNOSTICS_PERIOD = 1.0   # s, wall clock
ERROR_HOLD = 5.0           # s, an integration error stays ERROR on /diagnostics this long
WARN_THROTTLE = 5.0        # s, throttle for repeated input warnings
INBOX_MAX = 10000          # queued input messages (a stalled timer must not grow memory forever)
# controls: best effort (receives from reliable and best-effort publishers), a deeper queue than
# the sensors' 5 since commands may come in bursts.
CONTROLS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
# robot_description: latched, as robot_state_publisher publishes it (late joiners get it)
DESCRIPTION_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
# qos_overrides.<topic>.<endpoint>.<policy>: rclpy's default set (history, depth, reliability)
# plus durability, so a late-joining recorder can be given transient-local outputs.
QOS_OVERRIDABLE = (QoSPolicyKind.HISTORY, QoSPolicyKind.DEPTH, QoSPolicyKind.RELIABILITY,
                   QoSPolicyKind.DURABILITY)
# Inputs without which the rotor runs on defaults (WARN when missing); the others are optional.
REQUIRED_INPUTS = ("odom", "controls")
# Inputs that do not hold back the input trigger: a wind estimate comes slowly (often ~1 Hz) and
# changes slowly; waiting for it would delay hub_wrench by up to an output period (docs/node.md).
UNGATED_INPUTS = ("wind",)
FLOAT_MAX = 1.7976931348623157e308
_STAMP = struct.Struct("<iI")   # builtin_interfaces/Time after the CDR encapsulation header

_PARAM_TYPES = {
    "double": Parameter.Type.DOUBLE,
    "integer": Parameter.Type.INTEGER,
    "string": Parameter.Type.STRING,
    "bool": Parameter.Type.BOOL,
    "double_array": Parameter.Type.DOUBLE_ARRAY,
}


def descriptor_for(p) -> ParameterDescriptor:
    """ParameterDescriptor of one schema entry: description with unit, range, constraints text.

    Doubles and double arrays use dynamic typing so that integers (`radius: 8` in YAML, or
    `ros2 param set ... radius 8`) are accepted; the on-set callback coerces and checks them
    through the schema, which also refuses any non-numeric type.
    """
    unit = f" [{p.unit}]" if p.unit else ""
    d = ParameterDescriptor(name=p.name, description=p.description + unit)
    constraints = f"allowed: {p.range_text()}"
    if p.unit and not p.choices:
        constraints += f" {p.unit}"
    if p.length is not None and p.min is None and p.max is None:
        constraints = f"exactly {p.length} values"
    if p.restart:
        constraints += "; changing it restarts the blade states"
    d.additional_constraints = constraints
    if p.type in ("double", "double_array"):
        d.dynamic_typing = True
    else:
        d.type = _PARAM_TYPES[p.type].value
    if p.type == "double" and (p.min is not None or p.max is not None):
        lo = p.min if p.min is not None else -FLOAT_MAX
        hi = p.max if p.max is not None else FLOAT_MAX
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi),
                                                     step=0.0)]
    elif p.type == "integer" and (p.min is not None or p.max is not None):
        lo = int(p.min) if p.min is not None else -(2 ** 63)
        hi = int(p.max) if p.max is not None else 2 ** 63 - 1
        d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
    return d


def plain_value(value: Any) -> Any:
    """Convert an rclpy parameter value to plain Python (arrays -> list) for the schema."""
    if isinstance(value, (array.array, tuple)):
        return list(value)
    if isinstance(value, list) and value and isinstance(value[0], bytes):  # [] declared as bytes
        return []
    return value


# the input message types (for the messages `bagio.live_payload` refuses)
INPUT_MESSAGES = {"odom": Odometry, "imu": Imu, "controls": JointState, "accel": AccelStamped,
                  "wind": Vector3Stamped}


class RotorDynamicsNode(Node):
    """Articulated-rotor flap/lag node (see the module docstring and docs/node.md)."""

    def __init__(self, node_name: str = "rotor_dynamics", **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        self._lock = threading.Lock()          # pending parameter changes, shared counters
        self._inbox: collections.deque = collections.deque(maxlen=INBOX_MAX)
        self._received = collections.Counter()
        self._inbox_overflow = 0
        self._callback_errors = 0
        self._warned_joints: set[str] = set()
        self._warned_unstamped: set[str] = set()
        self._screen = StampScreen()           # refuses outlying header stamps (see _queue)
        # step_to runs from the timer or from an input callback
        self._step_lock = threading.Lock()
        self._newest: dict[str, int] = {}       # newest stamp per input topic (ns)
        self._heard: dict[str, int] = {}        # ROS time of the last message per input topic (ns)
        self._t_last: int | None = None
        self._next_key: tuple | None = None     # (_t_last, rate) of the cached _next_t
        self._next_t = 0
        self.triggered = 0                      # output instants processed by the input trigger
        self.typed_reads = 0                    # input messages the direct CDR read refused

        for p in SCHEMA:
            default = list(p.default) if isinstance(p.default, list) else p.default
            self.declare_parameter(p.name, default, descriptor_for(p))
        values = {p.name: plain_value(self.get_parameter(p.name).value) for p in SCHEMA}
        self.pipeline = Pipeline(values)        # raises ParameterError for a bad parameter file
        self._warm_up(values)
        self._pending: dict[str, Any] = {}
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._queue_parameters)

        # state of the output grid and statistics
        self._t_last = None                     # last processed output instant (ns)
        self.skipped_instants = 0
        self.clock_jumps = 0
        self.published = 0
        self._sim_advanced = 0.0                # s, since the last diagnostics message
        self._compute = 0.0                     # s of wall time spent in advance()
        self._rtf: float | None = None
        self._last_resets = 0
        self._error_until = 0.0
        self._error_shown = True
        self._last_error = ""
        self._last_output = None

        sensors = MutuallyExclusiveCallbackGroup()   # inputs may run while the timer computes
        # (with a multi-threaded executor; a callback that finds a step running only queues)
        # Every endpoint takes qos_overrides.<topic>.<subscription|publisher>.<policy> from a
        # parameter file. Inputs default to best effort, which matches reliable and best-effort
        # publishers alike (PX4 / micro-ROS bridges publish controls best effort).
        overrides = QoSOverridingOptions(QOS_OVERRIDABLE)
        for kind, msg_type, callback, qos in (
                ("odom", Odometry, self._on_odom, qos_profile_sensor_data),
                ("imu", Imu, self._on_imu, qos_profile_sensor_data),
                ("controls", JointState, self._on_controls, CONTROLS_QOS),
                ("accel", AccelStamped, self._on_accel, qos_profile_sensor_data),
                ("wind", Vector3Stamped, self._on_wind, CONTROLS_QOS)):
            self.create_subscription(msg_type, kind, callback, qos, callback_group=sensors,
                                     qos_overriding_options=overrides, raw=True)
        self._wind_refused_seen = 0
        self.wrench_pub = self.create_publisher(WrenchStamped, "hub_wrench", 10,
                                                qos_overriding_options=overrides)
        self.states_pub = self.create_publisher(JointState, "blade_states", 10,
                                                qos_overriding_options=overrides)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.description_pub = None
        self._description = None
        self._publish_description()
        # the CDR templates of the two outputs, for this (hub_frame_id, joint names): see _publish
        self._out_key: tuple | None = None
        self._wrench_buf = self._states_buf = bytearray()
        self._out_at = (0, 0, 0)

        self._rate = self.pipeline.params["publish_rate"]
        self.timer = self.create_timer(1.0 / self._rate, self._on_timer)
        self.diag_timer = self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._diag_wall = time.monotonic()
        p = self.pipeline.params
        self.get_logger().info(
            f"{p['hinge_sequence']} rotor, {p['num_blades']} blades, R = {p['radius']:g} m, "
            f"{p['rotation_direction']}, inflow {p['inflow_model']}, "
            f"publishing at {self._rate:g} Hz")

    @staticmethod
    def _warm_up(values: dict) -> None:
        """Compile the kernel before the timer starts, by two steps on a scratch pipeline.

        Run two steps on a scratch pipeline, so that compiling the kernel (seconds on a fresh
        install, then cached) happens before the timer starts rather than at the first output.
        """
        scratch = Pipeline(values)
        # one sample of the inputs, so that `advance` (the first instant) loads the compiled
        # interpolation too: loading it from the cache took ~10-40 ms at the first real output
        scratch.add("imu", 0, ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
        scratch.add("controls", 0, ([], [], [], []))
        scratch.advance_live(0)
        scratch.advance_live(NS // 100)   # the compiled live step (core.live)

    # -- parameters ------------------------------------------------------------------------
    def _validate_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Check the whole change set against the schema; refuse it with the schema's reason."""
        try:
            changes = {q.name: plain_value(q.value) for q in parameters if q.name in BY_NAME}
            if not changes:
                return SetParametersResult(successful=True)
            with self._lock:
                current = dict(self.pipeline.params)
                current.update(self._pending)
            validate(changes, current)
            return SetParametersResult(successful=True)
        except ParameterError as exc:
            self._restore_descriptor_types(parameters)
            return SetParametersResult(successful=False, reason=str(exc))
        except Exception as exc:  # noqa: BLE001 - a refusal, never a crash of the service
            self._restore_descriptor_types(parameters)
            return SetParametersResult(successful=False, reason=f"{type(exc).__name__}: {exc}")

    def _restore_descriptor_types(self, parameters: list[Parameter]) -> None:
        """Put back the descriptor type of each parameter whose new value was refused.

        rclpy writes the type of a refused value into a dynamically typed descriptor; put the
        type of the value actually kept back, so `ros2 param describe` tells the truth.
        """
        for q in parameters:
            if q.name in BY_NAME and self.has_parameter(q.name):
                d = self.describe_parameter(q.name)
                if d.dynamic_typing:
                    d.type = self.get_parameter(q.name).type_.value

    def _queue_parameters(self, parameters: list[Parameter]) -> None:
        """Queue accepted changes: they take effect at the next step (see `_apply_pending`)."""
        with self._lock:
            for q in parameters:
                if q.name in BY_NAME:
                    self._pending[q.name] = plain_value(q.value)

    def _apply_pending(self) -> None:
        with self._lock:
            changes, self._pending = self._pending, {}
        if not changes:
            return
        try:
            self.pipeline.set_parameters(changes)
        except ParameterError as exc:   # validated already; only a race could get here
            self.get_logger().error(f"parameter change not applied: {exc}")
            return
        self.get_logger().info("parameters applied: "
                               + ", ".join(f"{k}={v!r}" for k, v in changes.items()))
        rate = self.pipeline.params["publish_rate"]
        if rate != self._rate:
            self._rate = rate
            self.timer.timer_period_ns = int(round(NS / rate))
        self._publish_description()

    def _publish_description(self) -> None:
        """Publish the URDF on `robot_description` (DESIGN §10), or withdraw the publisher.

        The URDF on `robot_description` (DESIGN §10) while `publish_robot_description` is
        true, again whenever a parameter change alters it; its rotating links carry the node's
        namespace as prefix (`rotor_dynamics.urdf`), so tandem rotors share one TF tree.
        """
        if not self.pipeline.params["publish_robot_description"]:
            if self.description_pub is not None:
                self.destroy_publisher(self.description_pub)
                self.description_pub, self._description = None, None
            return
        try:
            text = build_urdf(self.pipeline.params, namespace=self.get_namespace().strip("/"))
        except Exception as exc:  # noqa: BLE001 - report, keep the node alive
            self._callback_failed("robot description", exc)
            return
        if self.description_pub is None:
            self.description_pub = self.create_publisher(String, "robot_description",
                                                         DESCRIPTION_QOS)
        if text != self._description:
            self._description = text
            self.description_pub.publish(String(data=text))

    # -- inputs: convert and queue, never raise ---------------------------------------------
    def _stamp(self, kind: str, t: int) -> int:
        if t == 0:   # an unstamped message: use the receive time rather than the epoch
            if kind not in self._warned_unstamped:
                self._warned_unstamped.add(kind)
                self.get_logger().warning(f"{kind}: header.stamp is zero; "
                                          "using the receive time instead")
            t = self.get_clock().now().nanoseconds
        return t

    def _on_input(self, kind: str, msg) -> None:
        """Queue one input message and process what it completes (never raises)."""
        if not self.context.ok():
            return   # shutting down (Ctrl-C): nothing may be published any more
        now = self._now()
        self._accept(kind, msg, now)
        try:
            self._trigger(now)
        except Exception as exc:  # noqa: BLE001 - report, keep the node alive
            self._callback_failed("input trigger", exc)

    def _now(self) -> int:
        """Return the node's ROS time (ns); without /clock that is the system time itself."""
        clock = self.get_clock()
        return clock.now().nanoseconds if clock.ros_time_is_active else time.time_ns()

    def _accept(self, kind: str, raw: bytes, now: int) -> None:
        """Read one serialized input message, screen its stamp and queue it; never raise.

        The fields are read straight from the CDR bytes (`bagio.live_payload`, the evaluator's
        reads; a fraction of the cost of rclpy's deserialization into Python objects on every
        message); anything those reads do not take (big-endian data, odd strings) is
        deserialized by rclpy and read from the message.
        """
        self._received[kind] += 1
        try:
            try:
                t_ns, payload = live_payload(kind, raw)
            except CdrRefused:
                self.typed_reads += 1
                t_ns, payload = message_payload(kind,
                                                deserialize_message(raw, INPUT_MESSAGES[kind]))
            t_ns = self._stamp(kind, t_ns)
        except Exception as exc:  # noqa: BLE001
            self._callback_failed(kind, exc)
            return
        if not self._screen.admit(kind, t_ns, now):
            self.get_logger().warning(
                f"{kind}: message dropped, header stamp {t_ns / NS:.3f} s is more than "
                f"{MAX_STAMP_JUMP_NS / NS:g} s from the topic's previous stamps "
                f"and from the clock ({now / NS:.3f} s); "
                f"{self._screen.refused[kind]} dropped so far",
                throttle_duration_sec=WARN_THROTTLE)
            return
        if len(self._inbox) == self._inbox.maxlen:
            self._inbox_overflow += 1
        self._inbox.append((kind, t_ns, payload))
        if kind not in UNGATED_INPUTS:
            if t_ns > self._newest.get(kind, -1):
                self._newest[kind] = t_ns
            self._heard[kind] = now

    def _trigger(self, now: int) -> None:
        """Process the output instants the queued messages complete (see the module docstring)."""
        if not self._step_lock.acquire(blocking=False):
            return   # the timer is stepping; it drains the inbox and publishes these instants
        try:
            if self._t_last is not None:
                target = min(now, self._complete_until(now))
                if self._next_instant() <= target:
                    rate = self._rate
                    if grid_index(target, rate) - grid_index(self._t_last, rate) <= MAX_PENDING:
                        self.triggered += len(self.step_to(now, until_ns=target))
                        return
            # Feed the pipeline now (same messages, same order as a drain in step_to), so that the
            # step of the completing message only adds that one, and integrate toward the next
            # instant as far as these inputs fix it (Pipeline.prepare_live: the same numbers), so
            # that step has only its last RK4 steps left.
            self._drain_inbox()
            if self._t_last is not None and self._t_last == self.pipeline.t_ns:
                t0 = time.perf_counter()
                self.pipeline.prepare_live(self._next_instant())
                self._compute += time.perf_counter() - t0   # part of the step (real-time factor)
        finally:
            self._step_lock.release()

    def _next_instant(self) -> int:
        """Return the first grid instant after the last processed one (ns).

        Cached: grid_index and grid_time use Fractions, too slow for every input message.
        """
        key = (self._t_last, self._rate)
        if key != self._next_key:
            self._next_key = key
            self._next_t = grid_time(grid_index(self._t_last, self._rate) + 1, self._rate)
        return self._next_t

    def _complete_until(self, now: int) -> int:
        """Return the instant (ns) up to which the inputs are complete.

        Every input topic heard from within input_timeout has delivered a message stamped at or
        after this instant (ns): no message stamped at or before it can still arrive.
        """
        timeout = self.pipeline.params["input_timeout"] * NS
        active = [self._newest[k] for k, h in self._heard.items() if now - h <= timeout]
        return min(active) if active else now

    # the subscriptions are raw (serialized CDR bytes; see `_accept`)
    def _on_odom(self, raw: bytes) -> None:
        self._on_input("odom", raw)

    def _on_imu(self, raw: bytes) -> None:
        self._on_input("imu", raw)

    def _on_controls(self, raw: bytes) -> None:
        self._on_input("controls", raw)

    def _on_accel(self, raw: bytes) -> None:
        self._on_input("accel", raw)

    def _on_wind(self, raw: bytes) -> None:
        self._on_input("wind", raw)

    def _callback_failed(self, kind: str, exc: Exception) -> None:
        self._callback_errors += 1
        self.get_logger().error(f"{kind}: message ignored ({type(exc).__name__}: {exc})",
                                throttle_duration_sec=WARN_THROTTLE)

    def _drain_inbox(self) -> None:
        pl = self.pipeline
        while self._inbox:
            kind, t_ns, payload = self._inbox.popleft()
            try:
                ok, unknown = pl.add(kind, t_ns, payload)
                for name in unknown:
                    if name not in self._warned_joints:
                        self._warned_joints.add(name)
                        self.get_logger().warning(f"controls: unknown joint '{name}' ignored "
                                                  "(known: collective, lateral_cyclic, "
                                                  "longitudinal_cyclic, rotor)")
                if pl.health.wind_refused_frame != self._wind_refused_seen:
                    self._wind_refused_seen = pl.health.wind_refused_frame
                    frames = pl.odom_frames or ("", "")
                    self.get_logger().warning(
                        f"wind: message refused, frame '{pl.health.wind_last_refused}' is "
                        f"neither the odometry frame '{frames[0]}' (world) "
                        f"nor its child frame '{frames[1]}' "
                        f"(body); {pl.health.wind_refused_frame} refused so far",
                        throttle_duration_sec=WARN_THROTTLE)
                elif not ok:
                    self.get_logger().warning(
                        f"{kind}: message dropped (NaN/Inf or inconsistent fields); "
                        f"{pl.health.dropped[kind]} dropped so far",
                        throttle_duration_sec=WARN_THROTTLE)
            except Exception as exc:  # noqa: BLE001
                self._callback_failed(kind, exc)

    # -- output grid -----------------------------------------------------------------------
    def _on_timer(self) -> None:
        if not self.context.ok():
            return   # shutting down (Ctrl-C)
        try:
            clock = self.get_clock()
            now = clock.now().nanoseconds
            until = None
            if self._t_last is not None and not clock.ros_time_is_active:
                # wall time: an instant whose inputs are not complete yet is left to the input
                # trigger for up to one output period (then processed anyway: a late or stopped
                # topic)
                until = max(self._complete_until(now), now - int(NS / self._rate))
            with self._step_lock:
                self.step_to(now, until_ns=until)
        except Exception as exc:  # noqa: BLE001 - report, keep the node alive
            self._callback_failed("timer", exc)

    def step_to(self, now_ns: int, until_ns: int | None = None) -> list:
        """Process the output instants up to now_ns and return them.

        Process the output instants up to now_ns (or until_ns, if earlier; see the module
        docstring); returns them.
        """
        self._apply_pending()
        self._drain_inbox()
        rate = self._rate
        k_now = grid_index(now_ns if until_ns is None else min(now_ns, until_ns), rate)
        if k_now < 0:
            return []
        if self._t_last is None or now_ns < self._t_last:
            if self._t_last is not None:
                self.clock_jumps += 1
                self.get_logger().warning("time jumped backwards by "
                                          f"{(self._t_last - now_ns) / NS:.3f} s; "
                                          "restarting the time base")
            ks = [grid_index(now_ns, rate)]
        else:
            k_first = grid_index(self._t_last, rate) + 1
            if k_first > k_now:
                return []
            if k_now - k_first + 1 > MAX_PENDING:
                self.skipped_instants += k_now - k_first
                self.clock_jumps += 1
                self.get_logger().warning(
                    f"{k_now - k_first + 1} output instants pending (clock jump or computation "
                    "slower than real time); skipping to the latest",
                    throttle_duration_sec=WARN_THROTTLE)
                ks = [k_now]
            else:
                ks = list(range(k_first, k_now + 1))
        outputs = []
        for k in ks:
            t_k = grid_time(k, rate)
            t_prev = self.pipeline.t_ns
            t0 = time.perf_counter()
            out = self.pipeline.advance_live(t_k)   # one compiled call (core.live)
            self._compute += time.perf_counter() - t0
            if t_prev is not None and t_k > t_prev:
                self._sim_advanced += (t_k - t_prev) / NS
            self._t_last = t_k
            self._publish(out)
            outputs.append(out)
        return outputs

    def _publish(self, out) -> None:
        resets = self.pipeline.health.resets
        if resets != self._last_resets:
            self._last_resets = resets
            self._last_error = self.pipeline.health.last_error
            self._error_until = time.monotonic() + ERROR_HOLD
            self._error_shown = False
            self.get_logger().error(f"integration: {self._last_error}")
        # Pipeline.advance_live: force, moment, positions, velocities in one vector
        P = out.packed
        if not P[P_FINITE]:
            self._last_error = "non-finite output not published"
            self._error_until = time.monotonic() + ERROR_HOLD
            self._error_shown = False
            self.get_logger().error("integration: non-finite output not published",
                                    throttle_duration_sec=WARN_THROTTLE)
            return
        # hub_wrench first (the latency-critical output), blade_states after, both published as
        # CDR bytes filled into templates (`bagio.output_templates`, the evaluator's, rebuilt when
        # the frame id or the joint names change): rclpy's conversion of a message object costs
        # ~0.03 ms more per message on this path. Subscribers get ordinary typed messages.
        names = out.names
        frame_id = self.pipeline.params["hub_frame_id"]
        if (frame_id, names) != self._out_key:
            self._out_key = (frame_id, names)
            (wb, wdt), (jb, jdt) = output_templates(frame_id, names, len(names))
            self._wrench_buf, self._states_buf = bytearray(wb), bytearray(jb)
            self._out_at = (wdt.fields["w"][1], jdt.fields["p"][1], jdt.fields["v"][1])
        sec, nanosec = divmod(out.stamp_ns, NS)
        at_w, at_p, at_v = self._out_at
        j = len(names)
        w = self._wrench_buf
        _STAMP.pack_into(w, 4, sec, nanosec)
        w[at_w:at_w + 48] = P[P_FORCE:P_MOMENT + 3].astype("<f8", copy=False).tobytes()
        self.wrench_pub.publish(bytes(w))
        js = self._states_buf
        _STAMP.pack_into(js, 4, sec, nanosec)
        js[at_p:at_p + 8 * j] = P[P_JOINTS:P_JOINTS + j].astype("<f8", copy=False).tobytes()
        js[at_v:at_v + 8 * j] = P[P_JOINTS + j:P_JOINTS + 2 * j].astype("<f8",
                                                                        copy=False).tobytes()
        self.states_pub.publish(bytes(js))
        self.published += 1
        self._last_output = out

    # -- diagnostics -----------------------------------------------------------------------
    def _publish_diagnostics(self) -> None:
        if not self.context.ok():
            return
        try:
            self.diag_pub.publish(self.diagnostics())
        except Exception as exc:  # noqa: BLE001
            self._callback_failed("diagnostics", exc)

    def diagnostics(self) -> DiagnosticArray:
        now = self.get_clock().now()
        now_ns = now.nanoseconds
        wall = time.monotonic()
        p = self.pipeline.params
        h = self.pipeline.health
        prefix = self.get_fully_qualified_name().lstrip("/") + ": "
        arr = DiagnosticArray()
        arr.header.stamp = now.to_msg()
        timeout = p["input_timeout"]
        ref = max(now_ns, self._t_last or 0)
        ages = self.pipeline.input_ages(ref)
        for name in ("odom", "imu", "controls", "accel", "wind"):
            age = ages[name]
            st = DiagnosticStatus(name=prefix + "input " + name, hardware_id=self.get_name())
            if age is None:
                if self._received[name] and h.dropped[name] == self._received[name]:
                    st.level, st.message = DiagnosticStatus.WARN, "every message dropped (NaN/Inf)"
                elif name == "wind" and self._received[name]:
                    st.level, st.message = (DiagnosticStatus.WARN,
                                            "no message usable (frame refused or not resolved "
                                            "yet); using wind_velocity")
                elif name in REQUIRED_INPUTS:
                    st.level, st.message = (DiagnosticStatus.WARN,
                                            "no message received; running on defaults")
                elif name == "wind":
                    st.level, st.message = (DiagnosticStatus.OK,
                                            "not published (optional); using wind_velocity")
            elif age > timeout:
                st.level, st.message = (DiagnosticStatus.WARN,
                                        f"stale: {age:.3f} s old > input_timeout {timeout:g} s; "
                                        "holding the last value")
            else:
                st.level, st.message = DiagnosticStatus.OK, "fresh"
            st.values = [KeyValue(key="age", value="none" if age is None else f"{age:.6f}"),
                         KeyValue(key="input_timeout", value=f"{timeout:g}"),
                         KeyValue(key="received", value=str(self._received[name])),
                         KeyValue(key="dropped_nonfinite", value=str(h.dropped[name])),
                         KeyValue(key="dropped_bad_stamp",
                                  value=str(self._screen.refused.get(name, 0)))]
            if name == "wind":
                frame, vel = self.pipeline.wind_last or ("world (wind_velocity)",
                                                         p["wind_velocity"])
                st.values += [KeyValue(key="refused_frame", value=str(h.wind_refused_frame)),
                              KeyValue(key="last_refused_frame", value=h.wind_last_refused),
                              KeyValue(key="pending_frame",
                                       value=str(len(self.pipeline._wind_pending))),
                              KeyValue(key="frame", value=frame),
                              KeyValue(key="velocity", value=",".join(f"{x:.6g}" for x in vel))]
            arr.status.append(st)

        st = DiagnosticStatus(name=prefix + "integration", hardware_id=self.get_name())
        # at least once, then for ERROR_HOLD
        if wall < self._error_until or not self._error_shown:
            st.level, st.message = DiagnosticStatus.ERROR, self._last_error or "state reset"
            self._error_shown = True
        else:
            st.level, st.message = DiagnosticStatus.OK, "ok"
        st.values = [KeyValue(key=k, value=str(v)) for k, v in (
            ("hinge_sequence", p["hinge_sequence"]),
            ("num_blades", p["num_blades"]),
            ("resets", h.resets),
            ("last_error", h.last_error),
            ("dropped_odom", h.dropped["odom"]),
            ("dropped_imu", h.dropped["imu"]),
            ("dropped_controls", h.dropped["controls"]),
            ("dropped_accel", h.dropped["accel"]),
            ("dropped_wind", h.dropped["wind"]),
            ("dropped_bad_stamps", sum(self._screen.refused.values())),
            ("unknown_joints", ",".join(sorted(h.unknown_joints))),
            ("time_jumps", h.time_jumps + self.clock_jumps),
            ("skipped_instants", self.skipped_instants),
            ("steps", h.steps),
            ("published", self.published),
            ("callback_errors", self._callback_errors),
            ("inbox_overflow", self._inbox_overflow),
        )]
        if self._last_output is not None:
            o = self._last_output
            st.values += [KeyValue(key="thrust", value=f"{o.thrust:.6g}"),
                          KeyValue(key="torque", value=f"{o.torque:.6g}"),
                          KeyValue(key="power", value=f"{o.power:.6g}"),
                          KeyValue(key="coning", value=f"{o.coning:.6g}")]
        arr.status.append(st)

        st = DiagnosticStatus(name=prefix + "real-time factor", hardware_id=self.get_name())
        if self._compute > 0.0:
            self._rtf = self._sim_advanced / self._compute
        window = wall - self._diag_wall
        self._diag_wall, self._sim_advanced, self._compute = wall, 0.0, 0.0
        if self._rtf is None:
            st.level, st.message = DiagnosticStatus.OK, "no step yet"
        elif self._rtf < 1.0:
            st.level, st.message = (DiagnosticStatus.WARN,
                                    f"{self._rtf:.2f}: computation slower than real time")
        else:
            st.level, st.message = DiagnosticStatus.OK, f"{self._rtf:.2f}"
        st.values = [KeyValue(key="real_time_factor",
                              value="none" if self._rtf is None else f"{self._rtf:.4f}"),
                     KeyValue(key="window", value=f"{window:.3f}"),
                     KeyValue(key="publish_rate", value=f"{self._rate:g}")]
        arr.status.append(st)
        return arr


def main(args=None) -> int:
    """Run the node until Ctrl-C (exit 0), a bad parameter file (exit 2) or an external shutdown.

    Ctrl-C is clean however often and whenever it comes: SIGINT (and SIGTERM) set a flag that
    the spin loop reads every STOP_POLL seconds (rclpy's own handler is not installed, so no
    KeyboardInterrupt lands inside a compilation or an rcl call); then SIGINT is ignored while
    the node is taken down, and the clean-up is idempotent.
    """
    state: dict[str, Any] = {"node": None, "executor": None}
    code = 0
    try:
        code = _run(args, state)
    except KeyboardInterrupt:
        pass
    finally:
        while True:   # at most twice: a KeyboardInterrupt can only come before SIGINT is ignored
            try:
                signal.signal(signal.SIGINT, signal.SIG_IGN)
                _clean_up(state)
                break
            except KeyboardInterrupt:
                continue
    return code


def _run(args, state: dict) -> int:
    # SIGINT and SIGTERM only raise a flag, read between executor iterations: rclpy's own handler
    # raised KeyboardInterrupt wherever Python happened to be (inside a numba compilation or an
    # rcl call), and one of those stops ended in a segmentation fault in CI.
    stop = {"requested": False}

    def on_signal(signum, frame):
        stop["requested"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        state["node"] = node = RotorDynamicsNode()
        # Single-threaded on purpose: rclpy's MultiThreadedExecutor costs more than it saves here
        # (bench/bench_latency.py: 4x lower real-time factor, 20 Hz instead of 50 Hz output).
        state["executor"] = executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop["requested"] and rclpy.ok():
            executor.spin_once(timeout_sec=STOP_POLL)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ParameterError as exc:
        rclpy.logging.get_logger("rotor_dynamics").fatal(f"bad parameters: {exc}")
        return 2
    except Exception as exc:  # noqa: BLE001 - e.g. a parameter refused by its descriptor
        if not rclpy.ok():
            pass   # Ctrl-C shut the context down (under the constructor, or under a take)
        elif type(exc).__name__ in ("InvalidParameterValueException",
                                    "InvalidParameterTypeException"):
            rclpy.logging.get_logger("rotor_dynamics").fatal(f"bad parameters: {exc}")
            return 2
        else:
            raise
    return 0


def _clean_up(state: dict) -> None:
    """Executor, node, context, each taken down once (safe to call again after an interruption)."""
    executor = state.pop("executor", None)
    if executor is not None:
        executor.shutdown(timeout_sec=5.0)   # let a running callback finish before destroy_node
    node = state.pop("node", None)
    if node is not None:
        node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    import sys

    sys.exit(main())
