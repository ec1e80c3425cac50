"""QoS of the node's endpoints.

Controls reach it from best-effort and reliable publishers by default, and
`qos_overrides.<topic>.<endpoint>.<policy>` parameters take effect (rclpy's QoSOverridingOptions).

Truth: the DDS matching rule (a RELIABLE subscription does not match a BEST_EFFORT publisher; a
BEST_EFFORT one matches both), observed through the messages the node counts as received and the
QoS the graph reports for its endpoints.
"""
from __future__ import annotations

import pytest
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from node_support import UH60, Ros, controls_msg, unique_ns
from rotor_dynamics.node import RotorDynamicsNode

DOMAIN = 69
BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture
def ros():
    r = Ros(domain_id=DOMAIN)
    yield r
    r.close()


def _node(ros, ns, overrides=(), files=()):
    args = ["--ros-args", "--params-file", str(UH60)]
    for f in files:
        args += ["--params-file", str(f)]
    node = RotorDynamicsNode(context=ros.context, namespace=ns, cli_args=args,
                             parameter_overrides=[Parameter("num_elements", value=4), *overrides])
    ros.add(node)
    return node


def _delivered(ros, node, pub, ns, count=3) -> int:
    """Publish `count` controls messages once matched; how many the node received."""
    ros.spin_until(lambda: pub.get_subscription_count() >= 1, 3.0)
    before = node._received["controls"]
    for i in range(count):
        pub.publish(controls_msg(1_000_000_000 + i * 10_000_000))
        ros.spin_for(0.1)
    ros.spin_until(lambda: node._received["controls"] - before >= count, 2.0)
    return node._received["controls"] - before


def test_controls_reach_the_node_from_best_effort_and_reliable_publishers(ros):
    ns = unique_ns("qos")
    node = _node(ros, ns)
    driver = ros.node("qos_driver", namespace=ns)
    assert _delivered(ros, node, driver.create_publisher(JointState, "controls", BEST_EFFORT),
                      ns) == 3
    assert _delivered(ros, node, driver.create_publisher(JointState, "controls", RELIABLE),
                      ns) == 3


def test_qos_override_parameters_take_effect(ros, tmp_path):
    """Check that the QoS override parameters take effect.

    With the controls subscription overridden to reliable (from a parameter file, in the
    nested form the README shows), a best-effort publisher no longer matches (nothing arrives)
    and the graph shows the reliable subscription; the hub_wrench publisher overridden to
    transient local reports that durability.
    """
    ns = unique_ns("qos_ovr")
    qos = tmp_path / "qos.yaml"
    qos.write_text(f"""/**/rotor_dynamics:
  ros__parameters:
    qos_overrides:
      {ns}/controls:
        subscription: {{reliability: reliable, depth: 50}}
      {ns}/hub_wrench:
        publisher: {{durability: transient_local}}
""")
    node = _node(ros, ns, files=[qos])
    driver = ros.node("qos_driver", namespace=ns)
    subs = driver.get_subscriptions_info_by_topic(f"{ns}/controls")
    assert ros.spin_until(lambda: driver.get_subscriptions_info_by_topic(f"{ns}/controls"), 3.0)
    subs = driver.get_subscriptions_info_by_topic(f"{ns}/controls")
    assert [s.qos_profile.reliability for s in subs] == [ReliabilityPolicy.RELIABLE]
    ours = [s for s in node.subscriptions if s.topic_name == f"{ns}/controls"]
    assert [s.qos_profile.depth for s in ours] == [50]   # depth is not in the graph's info
    pubs = driver.get_publishers_info_by_topic(f"{ns}/hub_wrench")
    assert [p.qos_profile.durability for p in pubs] == [DurabilityPolicy.TRANSIENT_LOCAL]
    best_effort = driver.create_publisher(JointState, "controls", BEST_EFFORT)
    ros.spin_for(1.0)
    assert best_effort.get_subscription_count() == 0
    assert _delivered(ros, node, best_effort, ns) == 0
    assert _delivered(ros, node, driver.create_publisher(JointState, "controls", RELIABLE),
                      ns) == 3
