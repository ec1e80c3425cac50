"""The node's robot description (DESIGN §10).

With `publish_robot_description` the URDF is on `robot_description`, latched for late joiners, and
follows run-time parameter changes.

Truth: the URDF's own forward kinematics (yourdfpy) at zero joint angles puts blade 1's tip at
the hub position plus the radius aft along the shaft-normal plane, for the parameters the node
runs with: a hand computation, independent of the node.
"""
from __future__ import annotations

import io
import math

import numpy as np
import pytest
import yourdfpy
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from node_support import UH60, Ros, unique_ns
from rotor_dynamics.node import RotorDynamicsNode

DOMAIN = 67
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture
def ros():
    r = Ros(domain_id=DOMAIN)
    yield r
    r.close()


def _tip(urdf_text: str, ns: str) -> np.ndarray:
    robot = yourdfpy.URDF.load(io.StringIO(urdf_text), build_scene_graph=True, load_meshes=False)
    return robot.get_transform(f"{ns.strip('/')}/blade_1_tip", "base_link")[:3, 3]


def test_description_is_latched_and_follows_parameters(ros):
    ns = unique_ns("desc")
    node = RotorDynamicsNode(context=ros.context, namespace=ns,
                             cli_args=["--ros-args", "--params-file", str(UH60)],
                             parameter_overrides=[Parameter("num_elements", value=4),
                                                  Parameter("publish_robot_description",
                                                            value=True),
                                                  Parameter("shaft_tilt_forward", value=0.0),
                                                  Parameter("hub_position",
                                                            value=[0.5, 0.0, 2.0])])
    ros.add(node)
    ros.spin_for(0.5)                           # published before anyone listens
    got = []
    listener = ros.node("desc_listener", namespace=ns)
    listener.create_subscription(String, "robot_description", lambda m: got.append(m.data),
                                 LATCHED)
    assert ros.spin_until(lambda: got, 5.0), "a late subscriber did not get the latched URDF"
    radius = node.pipeline.params["radius"]
    # ψ = 0: blade 1 aft (−x) at the radius, on the hub plane (shaft vertical, zero angles)
    assert np.allclose(_tip(got[-1], ns), [0.5 - radius, 0.0, 2.0], atol=1e-9)

    client = listener.create_client(SetParameters, f"{ns}/rotor_dynamics/set_parameters")
    assert client.wait_for_service(timeout_sec=5.0)
    req = SetParameters.Request(parameters=[Parameter("radius", value=9.0).to_parameter_msg()])
    res = ros.call(client, req)
    assert res.results[0].successful, res.results[0].reason
    n = len(got)
    # applied by the node's own timer at its next step (wall clock here), then republished
    assert ros.spin_until(lambda: len(got) > n, 5.0), "no new URDF after the radius change"
    assert np.allclose(_tip(got[-1], ns), [0.5 - 9.0, 0.0, 2.0], atol=1e-9)
    assert math.isclose(node.pipeline.params["radius"], 9.0)


def test_no_description_by_default(ros):
    ns = unique_ns("nodesc")
    node = RotorDynamicsNode(context=ros.context, namespace=ns,
                             cli_args=["--ros-args", "--params-file", str(UH60)],
                             parameter_overrides=[Parameter("num_elements", value=4)])
    ros.add(node)
    listener = ros.node("desc_listener", namespace=ns)
    assert node.description_pub is None
    assert listener.get_publishers_info_by_topic(f"{ns}/robot_description") == []
