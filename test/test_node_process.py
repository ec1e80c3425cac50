"""The node as a separate process, started exactly as a user would.

The console script with `--ros-args --params-file config/uh60.yaml`, talked to only over topics and
parameter services.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.qos import qos_profile_sensor_data
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu, JointState

from node_support import (NODE_EXE, UH60, Collector, NodeProcess, Ros, all_finite, controls_msg,
                          imu_msg, odom_msg, wrench_vector)
from rotor_dynamics.config import load_parameters
from rotor_dynamics.pipeline import NS, Pipeline

RATE = 50.0
# The node runs in a namespace, as one node per rotor would: the shipped files key their section
# `/**/rotor_dynamics`, which rcl applies in any namespace (test_parameters_loaded_from_file).
DOMAIN = 61
NAMESPACE = "/main_rotor"
COLLECTIVE = 0.32          # rad at the root; with the UH-60 twist table about 60 kN in hover
OMEGA = 27.0


def pvalue(v) -> ParameterValue:
    if isinstance(v, bool):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=v)
    if isinstance(v, int):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=v)
    if isinstance(v, float):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v)
    if isinstance(v, str):
        return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v)
    raise TypeError(v)


def from_pvalue(p: ParameterValue):
    return {ParameterType.PARAMETER_BOOL: lambda: p.bool_value,
            ParameterType.PARAMETER_INTEGER: lambda: p.integer_value,
            ParameterType.PARAMETER_DOUBLE: lambda: p.double_value,
            ParameterType.PARAMETER_STRING: lambda: p.string_value,
            ParameterType.PARAMETER_DOUBLE_ARRAY: lambda: list(p.double_array_value)}[p.type]()


@pytest.fixture(scope="module")
def live():
    """One node process and one test-side ROS context for the whole module."""
    assert NODE_EXE.exists(), f"{NODE_EXE} missing: run `pip install -e .` (make venv)"
    ns = NAMESPACE
    proc = NodeProcess(ns, UH60, {"publish_rate": RATE}, domain_id=DOMAIN)
    ros = Ros(domain_id=DOMAIN)
    node = ros.node("test_driver")
    col = Collector(node, ns)
    pubs = {
        "odom": node.create_publisher(Odometry, f"{ns}/odom", qos_profile_sensor_data),
        "imu": node.create_publisher(Imu, f"{ns}/imu", qos_profile_sensor_data),
        "controls": node.create_publisher(JointState, f"{ns}/controls", 10),
    }
    set_cli = node.create_client(SetParameters, f"{ns}/rotor_dynamics/set_parameters")
    get_cli = node.create_client(GetParameters, f"{ns}/rotor_dynamics/get_parameters")

    def publish_hover():
        t = node.get_clock().now().nanoseconds
        pubs["odom"].publish(odom_msg(t))
        pubs["imu"].publish(imu_msg(t))
        pubs["controls"].publish(controls_msg(t, collective=COLLECTIVE, omega=OMEGA))

    # keep hover inputs flowing at 100 Hz from a timer of the test node
    node.create_timer(0.01, publish_hover)

    def set_params(**values):
        req = SetParameters.Request(parameters=[ParameterMsg(name=k, value=pvalue(v))
                                                for k, v in values.items()])
        return ros.call(set_cli, req).results

    def get_params(*names):
        res = ros.call(get_cli, GetParameters.Request(names=list(names)))
        return [from_pvalue(v) for v in res.values]

    ok = ros.spin_until(lambda: len(col.wrenches) > 5, timeout=30.0)
    if not ok:
        out = proc.output()
        proc.stop()
        ros.close()
        pytest.fail(f"no output from the node process within 30 s:\n{out}")
    live = type("Live", (), dict(ns=ns, proc=proc, ros=ros, node=node, col=col,
                                 set_params=staticmethod(set_params),
                                 get_params=staticmethod(get_params)))
    yield live
    rc = proc.stop()
    ros.close()
    log = proc.output()
    assert "Traceback" not in log, log
    assert rc in (0, -2, 130), f"exit code {rc}:\n{log}"


def test_outputs_at_rate_finite_with_contract_names(live):
    ros, col = live.ros, live.col
    ros.spin_for(1.0)           # settle after start-up
    col.clear()
    t0 = time.monotonic()
    ros.spin_for(3.0)
    span = time.monotonic() - t0
    n = len(col.wrenches)
    period = round(NS / RATE)
    stamps = [m.header.stamp.sec * NS + m.header.stamp.nanosec for _, m in col.wrenches]
    assert all(s % period == 0 for s in stamps), "stamps must lie on the grid k / publish_rate"
    assert all(b > a for a, b in zip(stamps, stamps[1:])), "stamps must increase"
    gaps = sum((b - a) // period - 1 for a, b in zip(stamps, stamps[1:]))
    assert abs(n / span - RATE) <= 0.2 * RATE, \
        f"{n} wrenches in {span:.2f} s ({gaps} grid instants missing), expected {RATE} Hz"
    assert abs(len(col.states) / span - RATE) <= 0.2 * RATE
    for _, m in col.wrenches:
        assert m.header.frame_id == "rotor_hub"
        assert all_finite(wrench_vector(m))
    names = [f"blade_{k}_{q}" for k in range(1, 5) for q in ("flap", "lag", "pitch")] + ["rotor"]
    for _, m in col.states:
        assert list(m.name) == names
        assert all_finite(m.position) and all_finite(m.velocity)
        assert 0.0 <= m.position[-1] < 2 * math.pi
        assert m.velocity[-1] == pytest.approx(OMEGA)
    wstamps = {m.header.stamp.sec * NS + m.header.stamp.nanosec for _, m in col.wrenches}
    sstamps = {m.header.stamp.sec * NS + m.header.stamp.nanosec for _, m in col.states}
    assert len(wstamps & sstamps) >= len(wstamps) - 2


def test_parameters_loaded_from_file(live):
    # lag_spring and the twist table come from uh60.yaml (the schema defaults differ)
    lag_spring, twist_radii, rate = live.get_params("lag_spring", "twist_radii", "publish_rate")
    assert lag_spring == pytest.approx(20419.0)
    assert len(twist_radii) == 21
    assert rate == RATE


def test_hover_thrust_matches_offline_pipeline(live):
    ros, col = live.ros, live.col
    ros.spin_for(2.0)           # hover inputs have been flowing since start-up: let it settle
    col.clear()
    ros.spin_for(1.0)
    fz_live = np.mean([m.wrench.force.z for _, m in col.wrenches])

    params = load_parameters([UH60], {"publish_rate": RATE})
    pl = Pipeline(params)
    fz = []
    for k in range(0, 301):
        t = k * NS // 100
        pl.add_odometry(t, (0, 0, 0, 1), (0, 0, 0), (0, 0, 0))
        pl.add_imu(t, (0, 0, 0), (0, 0, 9.80665))
        pl.add_controls(t, ["collective", "lateral_cyclic", "longitudinal_cyclic", "rotor"],
                        [COLLECTIVE, 0, 0, 0], [0, 0, 0, OMEGA])
        if k % 2 == 0:
            out = pl.advance(t)
            if k >= 200:
                fz.append(out.force[2])
    fz_off = float(np.mean(fz))
    assert fz_off > 10_000.0
    assert fz_live > 0.0
    assert fz_live == pytest.approx(fz_off, rel=0.05), (fz_live, fz_off)


def test_hinge_sequence_switch_at_run_time(live):
    ros, col = live.ros, live.col
    for seq in ("FPL", "FLP", "LFP"):
        res = live.set_params(hinge_sequence=seq)
        assert res[0].successful, res[0].reason
        assert live.get_params("hinge_sequence") == [seq]
        ros.spin_for(0.3)
        col.clear()
        ros.spin_for(0.7)
        assert len(col.wrenches) >= 0.7 * RATE * 0.8, f"outputs stopped after switching to {seq}"
        assert all(all_finite(wrench_vector(m)) for _, m in col.wrenches)
        assert all(all_finite(m.position) for _, m in col.states)
        assert col.wrenches[-1][1].wrench.force.z > 0.0


@pytest.mark.parametrize("name, value, words", [
    ("radius", -1.0, ["radius", "0"]),
    ("hinge_sequence", "XYZ", ["hinge_sequence", "LFP", "FPL", "FLP"]),
    ("tip_loss_factor", 1.5, ["tip_loss_factor", "1"]),
    ("num_blades", 0, ["num_blades", "1", "12"]),
    ("radius", "large", ["radius"]),
    ("tip_loss_factor", 0.0, ["tip_loss_factor", "(0, 1]"]),
    ("hinge_offset", 9.0, ["hinge_offset", "radius"]),
])
def test_invalid_values_refused_with_reason(live, name, value, words):
    before = live.get_params(name)
    res = live.set_params(**{name: value})
    assert not res[0].successful
    for w in words:
        assert w in res[0].reason, res[0].reason
    assert live.get_params(name) == before


def test_integer_accepted_for_double(live):
    res = live.set_params(radius=8)
    assert res[0].successful, res[0].reason
    assert live.get_params("radius") == [8]
    res = live.set_params(radius=8.178)
    assert res[0].successful, res[0].reason
    live.ros.spin_for(0.3)
    assert live.proc.alive()
