"""The node fed bogus header stamps, and stopped with Ctrl-C (issue 16).

A live in-process node on sim time (the robustness rig of test_node_robustness.py) gets one IMU
message stamped sec = 2**31 - 1 and one odometry message stamped 1 s after the epoch in the
middle of a hover; the node process is stopped with SIGINT at random moments.
"""

from __future__ import annotations

import os
import random
import signal
import time

import pytest

from node_support import (
    Collector,
    NodeProcess,
    Ros,
    all_finite,
    imu_msg,
    odom_msg,
    status_values,
    unique_ns,
    wrench_vector,
)
from rotor_dynamics.pipeline import NS, StampScreen, grid_time
from test_node_robustness import RATE, Rig, stamp_of

DOMAIN = 66  # of its own: this test publishes /clock
T0 = 1000 * NS


@pytest.fixture
def rig():
    ros = Ros(domain_id=DOMAIN)
    r = Rig(ros, num_elements=8)
    yield r
    ros.close()


def test_one_bogus_stamp_is_refused_live(rig):
    """Check that one bogus stamp is refused live.

    Truth: an output at every grid instant (the node keeps publishing, no hang, no gap), all
    finite, the hover thrust unchanged to 1 % across the bogus messages (continuous), both
    bogus messages counted on /diagnostics (dropped_bad_stamp of imu and odom, the total on
    integration), and no time jump: without the screen the epoch stamp would rewind the time
    base (restart_time, inputs forgotten, time_jumps + 1).
    """
    before = rig.fly(T0, 0.6)
    jumps = rig.node.pipeline.health.time_jumps
    t = T0 + 600_000_000
    bad_imu = imu_msg(t)
    bad_imu.header.stamp.sec = 2**31 - 1
    bad_odom = odom_msg(t)
    bad_odom.header.stamp.sec, bad_odom.header.stamp.nanosec = 1, 0
    rig.send("imu", bad_imu)
    rig.send("odom", bad_odom)
    after = rig.fly(t, 0.6)
    ws = before + after
    assert [stamp_of(m) for m in ws] == [T0 + grid_time(i, RATE) for i in range(len(ws))]
    assert all(all_finite(wrench_vector(m)) for m in ws)
    fz = [m.wrench.force.z for m in after]
    assert (
        min(fz) > 0.99 * before[-1].wrench.force.z and max(fz) < 1.01 * before[-1].wrench.force.z
    )
    assert rig.node.pipeline.health.time_jumps == jumps
    assert int(status_values(rig.status("input imu"))["dropped_bad_stamp"]) == 1
    assert int(status_values(rig.status("input odom"))["dropped_bad_stamp"]) == 1
    assert int(status_values(rig.status("integration"))["dropped_bad_stamps"]) == 2


def test_stamp_screen_rule():
    """Check the stamp screen rule.

    The rule itself, by hand: refused only when far (> 2 s) from the topic's last accepted stamp
    and from the clock; a new time base is taken by the clock at once, or by the third of three
    agreeing messages; the first message of a topic is accepted.
    """
    s = StampScreen()
    assert s.admit("imu", 10 * NS, 0)  # first: nothing to compare with
    assert s.admit("imu", 11 * NS, 0)  # near the previous stamp
    assert not s.admit("imu", 500 * NS, 11 * NS)  # far from both
    assert s.admit("imu", 12 * NS, 12 * NS)  # back to normal
    assert s.admit("imu", 900 * NS, 899 * NS)  # far from the stamps, but the clock agrees
    assert s.admit("odom", 50 * NS, 901 * NS)  # each topic on its own
    assert [s.admit("imu", (5000 + i) * NS, 901 * NS) for i in range(4)] == [
        False,
        False,
        True,
        True,
    ]
    assert s.refused["imu"] == 3


def test_ctrl_c_always_exits_cleanly(tmp_path):
    """Check that Ctrl-C always exits cleanly.

    Eight starts of the node process (as a user runs it), each stopped with one to three
    SIGINTs at a random moment (seeded) after it published: exit code 0 and no traceback every
    time (the issue saw a take_message RuntimeError once in eight; a second SIGINT during the
    clean-up used to raise KeyboardInterrupt out of destroy_node).
    """
    rng = random.Random(6)
    ros = Ros(domain_id=int(os.environ.get("ROS_DOMAIN_ID", "0")))
    try:
        watcher = ros.node("sigint_watcher")
        for run in range(8):
            ns = unique_ns(f"sigint{run}")
            col = Collector(watcher, ns)
            node = NodeProcess(
                ns=ns,
                overrides={"num_elements": 4, "publish_rate": 100.0},
                log_path=tmp_path / f"node{run}.log",
            )
            try:
                assert ros.spin_until(lambda: len(col.wrenches) >= 3 or not node.alive(), 60.0), (
                    node.output()
                )
                assert node.alive(), node.output()
                time.sleep(rng.uniform(0.0, 0.5))
                for _ in range(rng.randint(1, 3)):
                    node.proc.send_signal(signal.SIGINT)
                    time.sleep(rng.uniform(0.0, 0.02))
                code = node.stop(timeout=15.0)
            finally:
                if node.alive():
                    node.proc.kill()
            log = node.output()
            assert code == 0, (run, code, log)
            assert "Traceback" not in log and "[ERROR]" not in log and "Exception" not in log, (
                run,
                log,
            )
    finally:
        ros.close()
