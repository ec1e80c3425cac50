"""Live node: `rotor_speed_mode` switched prescribed → free → prescribed while it runs (issue 13).

One node process, started as a user would (the console script, `use_sim_time`, a `/clock` this
test drives one 20 ms output period at a time), spins a rotor in vacuum with stiff, damped
hinges (a rigid rotor, whose closed form is known) while its `rotor_speed_mode` is changed
through the parameter service. The controls carry the rotor's velocity Ω_c (the prescribed
speed) and its effort Q (the drive torque) from the first message on; the published Ω is the
`rotor` velocity of `blade_states`.

Phases (outputs every 20 ms):
  1. prescribed, Ω_c = 25 rad/s, Q = 5e4 N·m (ignored): Ω = 25;
  2. free: Ω starts from 25 and spins up at Q/(I_d + N ∫r² dm); after 10 outputs the controls
     say Ω_c = 30, which the free rotor must ignore;
  3. prescribed again: Ω = 30 (the controls) from the first output on.
"""
from __future__ import annotations

import math
import os
import time

import numpy as np
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from nav_msgs.msg import Odometry
from node_support import NODE_EXE, NodeProcess, Ros, clock_msg, odom_msg, stamp, unique_ns
from rotor_dynamics.pipeline import NS

DOMAIN = int(os.environ.get("ROS_DOMAIN_ID", "87"))
T0 = 100 * NS
TICK = NS // 50
OMEGA_1, OMEGA_2 = 25.0, 30.0      # the controls' rotor speed before and after phase 2 starts
Q_DRIVE = 5.0e4                    # N·m, the rotor joint effort throughout
I_DRIVE = 2000.0                   # kg·m²
N, BLADE_MASS, R, E = 4, 116.5, 8.178, 0.381
# vacuum, coincident hinges, stiff damped hinges: the blades turn with the shaft as one body
LAUNCH = {"use_sim_time": True, "publish_rate": 50.0, "air_density": 0.0,
          "hinge_separation": 0.0, "num_elements": 8, "rotor_speed": OMEGA_1,
          "drivetrain_inertia": I_DRIVE, "flap_spring": 1.0e8, "flap_damper": 2.0e5,
          "lag_spring": 1.0e8, "lag_damper": 2.0e5, "shaft_tilt_forward": 0.0,
          "hub_position": [0.0, 0.0, 0.0]}
L_BLADE = R - E
M1 = BLADE_MASS * L_BLADE / 2.0          # ∫ρ dm about the hinge, uniform blade
M2 = BLADE_MASS * L_BLADE ** 2 / 3.0     # ∫ρ² dm
I_SHAFT = BLADE_MASS * E ** 2 + 2.0 * E * M1 + M2   # ∫r² dm of one blade about the shaft
OMEGA_DOT = Q_DRIVE / (I_DRIVE + N * I_SHAFT)       # rigid spin-up, 3.88 rad/s²
OMEGA_DOT_PINNED = Q_DRIVE / (I_DRIVE + N * E ** 2 * (BLADE_MASS - M1 ** 2 / M2))  # first instant
PRESCRIBED_1, FREE, PRESCRIBED_2 = 40, 60, 20       # outputs per phase
NEW_CONTROLS_AFTER = 10                              # outputs into the free phase


def _pvalue(v) -> ParameterValue:
    return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v)




class Run:
    """The outputs (stamp → (ψ, Ω, flap/lag positions, their rates)) and the phase starts."""

    def __init__(self):
        """Nothing recorded yet."""
        self.out: dict[int, tuple] = {}
        self.switch_free = 0      # stamp of the last output before the switch to free
        self.switch_back = 0      # stamp of the last output before the switch to prescribed
        self.new_controls = 0     # first stamp with the controls' Ω = OMEGA_2

    def omega(self, t):
        """Return the published Ω at stamp t."""
        return self.out[t][1]

    def psi(self, t):
        """Return the published ψ at stamp t."""
        return self.out[t][0]


@pytest.fixture(scope="module")
def run():
    """Start the node, drive clock and inputs through the three phases, record the outputs."""
    assert NODE_EXE.exists(), f"{NODE_EXE} missing: run `pip install -e .` (make venv)"
    ns = unique_ns("rotor_speed_switch")
    node_proc = NodeProcess(ns, params_file=None, overrides=LAUNCH, domain_id=DOMAIN,
                            clock_in_ns=True)
    ros = Ros(domain_id=DOMAIN)
    rec = Run()
    try:
        node = ros.node("rotor_speed_switch_driver")
        states: dict[int, JointState] = {}
        to_ns = lambda m: m.header.stamp.sec * NS + m.header.stamp.nanosec   # noqa: E731
        node.create_subscription(JointState, f"{ns}/blade_states",
                                 lambda m: states.__setitem__(to_ns(m), m), 100)
        odom = node.create_publisher(Odometry, f"{ns}/odom", qos_profile_sensor_data)
        controls = node.create_publisher(JointState, f"{ns}/controls", 10)
        clock = node.create_publisher(Clock, f"{ns}/clock", 10)
        set_cli = node.create_client(SetParameters, f"{ns}/rotor_dynamics/set_parameters")
        omega_c = OMEGA_1

        def publish(t):
            odom.publish(odom_msg(t))
            m = JointState(name=["collective", "lateral_cyclic", "longitudinal_cyclic", "rotor"],
                           position=[0.1, 0.0, 0.0, 0.0], velocity=[0.0, 0.0, 0.0, omega_c],
                           effort=[0.0, 0.0, 0.0, Q_DRIVE])
            m.header.stamp = stamp(t)
            controls.publish(m)
            clock.publish(clock_msg(t))

        t = T0
        end = time.monotonic() + 60.0
        while T0 not in states:
            assert time.monotonic() < end and node_proc.alive(), \
                f"no output from the node within 60 s:\n{node_proc.output()}"
            publish(t)
            ros.spin_for(0.1)

        def step():
            nonlocal t
            t += TICK
            publish(t)
            assert ros.spin_until(lambda: t in states, 10.0), f"no output for t = {t} ns"

        def switch(mode):
            req = SetParameters.Request(parameters=[
                ParameterMsg(name="rotor_speed_mode", value=_pvalue(mode))])
            res = ros.call(set_cli, req).results
            assert all(r.successful for r in res), [r.reason for r in res]

        for _ in range(PRESCRIBED_1):
            step()
        rec.switch_free = t
        switch("free")
        for k in range(FREE):
            if k == NEW_CONTROLS_AFTER:
                omega_c = OMEGA_2
                rec.new_controls = t + TICK
            step()
        rec.switch_back = t
        switch("prescribed")
        for _ in range(PRESCRIBED_2):
            step()
        for s, m in states.items():
            if T0 <= s <= t:
                pos, vel = np.array(m.position), np.array(m.velocity)
                rec.out[s] = (pos[-1], vel[-1], pos[:3 * N], vel[:3 * N])
    finally:
        ros.close()
        node_proc.stop()
    text = node_proc.output()
    assert "Traceback" not in text, text
    return rec


def test_prescribed_phase_follows_the_controls(run):
    """In the first prescribed phase Ω and ψ follow the controls.

    Truth: in prescribed mode Ω is the controls' `rotor` velocity (25 rad/s exactly; the effort of
    5e4 N·m is not a drive torque there) and ψ advances by Ω Δt per output (to 1e-9 rad: ψ̇ = Ω is
    integrated exactly at a constant Ω).
    """
    stamps = [s for s in sorted(run.out) if s <= run.switch_free]
    assert len(stamps) > PRESCRIBED_1 // 2
    assert all(run.omega(s) == OMEGA_1 for s in stamps)
    a, b = stamps[-2], stamps[-1]
    dpsi = (run.psi(b) - run.psi(a)) % (2.0 * math.pi)
    assert dpsi == pytest.approx(OMEGA_1 * (b - a) / NS, abs=1e-9)


def test_free_phase_starts_from_the_current_speed_and_spins_up_as_the_closed_form(run):
    """Prescribed → free: Ω starts at the current 25 rad/s and then follows Q/(I_d + N∫r² dm).

    Truths: (1) no jump: the first free output is within Ω̇_pinned Δt of 25 rad/s, where Ω̇_pinned
    = Q/(I_d + N e²(m − M²/I)) = 24.8 rad/s² bounds Ω̇ at every instant (it is the spin-up at the
    first instant, when the hinges have not yet given way: 0.5 rad/s over 20 ms; a restart at the
    nominal speed or at the controls' later 30 rad/s is off by 5 rad/s, and a free rotor started at
    0 by 25); (2) the rigid-rotor closed form Ω(t) = 25 + Q (t − t_s)/(I_d + N ∫r² dm), t_s the
    last prescribed output (the state the free integration starts from), at every free output from
    0.1 s on, to 1e-5 of the gain (3.88 rad/s per second; measured 4e-8): the angular momentum
    about the shaft is exactly Q (t − t_s), and the hinges (ν ≈ 206 rad/s, 21 % damping) lag by Ω̇
    (eM + I)/K ≈ 1e-4 rad (next test), whose rate term N ζ̇ (eM + I)/(I_d + N ∫r² dm) has decayed
    below 1e-6 rad/s after 0.1 s. The controls' Ω changes to 30 rad/s 10 outputs into the phase and
    must not show; a free rotor without the drive torque or with it reversed misses by the whole
    gain.
    """
    free = [s for s in sorted(run.out) if run.switch_free < s <= run.switch_back]
    assert len(free) == FREE
    first = free[0]
    dt = (first - run.switch_free) / NS
    assert 0.0 < run.omega(first) - OMEGA_1 <= OMEGA_DOT_PINNED * dt
    worst = 0.0
    for s in free:
        tau = (s - run.switch_free) / NS
        if tau < 0.1:
            continue
        gain = run.omega(s) - OMEGA_1
        assert gain == pytest.approx(OMEGA_DOT * tau, rel=1e-5), (tau, gain)
        worst = max(worst, abs(gain / (OMEGA_DOT * tau) - 1.0))
    assert any(s >= run.new_controls for s in free)
    assert run.omega(free[-1]) > OMEGA_1 + 0.9 * OMEGA_DOT * (free[-1] - run.switch_free) / NS
    print(f"free spin-up: worst relative deviation {worst:.1e}")


def test_back_to_prescribed_follows_the_controls_again(run):
    """Free → prescribed: Ω and ψ follow the controls again.

    Ω is the controls' 30 rad/s from the first output on, not the free rotor's last Ω (about 29.7
    rad/s) or the original 25; ψ advances by 30 Δt (to 1e-9 rad) from the free rotor's last
    azimuth, so the azimuth does not jump either.
    """
    after = [s for s in sorted(run.out) if s > run.switch_back]
    assert len(after) == PRESCRIBED_2
    assert abs(run.omega(run.switch_back) - OMEGA_2) > 0.1   # the free speed was not 30
    assert all(run.omega(s) == OMEGA_2 for s in after)
    dpsi = (run.psi(after[0]) - run.psi(run.switch_back)) % (2.0 * math.pi)
    assert dpsi == pytest.approx(OMEGA_2 * (after[0] - run.switch_back) / NS, abs=1e-9)


def test_lag_follows_the_shaft_acceleration(run):
    """The published lag angles carry the shaft's acceleration as the closed form says.

    Truth: each blade's moment balance about its lag hinge (in-plane, ζ positive lagging),
    quasi-static once the hinge transient has decayed (0.1 s, see above), is K_ζ ζ + e M Ω² ζ = (I
    + e M) Ω̇: with Ω̇ the rigid spin-up 3.88 rad/s², ζ = 9.8e-5 rad on every blade during the free
    phase, and ζ = 0 (below 1e-9 rad) in the prescribed phases at constant Ω (the last one from 0.3
    s on: the step from the free Ω to the controls' 30 rad/s rings the lag hinge down at e^(−42
    t)). Tolerance 1e-5 relative (measured 7e-7): the balance is exact for an in-plane line mass;
    the flap (4e-5 rad under the blades' weight) couples in at second order and the transient is
    below 1e-6 of ζ after 0.1 s. A free rotor whose blades do not feel Ω̇, or feel it with the
    wrong sign (ζ < 0: leading), fails; so does a published lag from a prescribed speed.
    """
    lag = lambda s: run.out[s][2][1::3]  # noqa: E731
    K, c = LAUNCH["lag_spring"], E * M1
    for s in sorted(run.out):
        tau = (s - run.switch_free) / NS
        om = run.omega(s)
        if s <= run.switch_free:
            assert np.max(np.abs(lag(s))) < 1e-9
        elif s <= run.switch_back and tau >= 0.1:
            want = (M2 + c) * OMEGA_DOT / (K + c * om ** 2)
            assert np.allclose(lag(s), want, rtol=1e-5, atol=0.0), (tau, lag(s), want)
        elif (s - run.switch_back) / NS >= 0.3 and s > run.switch_back:
            assert np.max(np.abs(lag(s))) < 1e-9
