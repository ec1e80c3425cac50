"""Run-time parameter changes on the live node (issue 10, Build 1).

Each one moves the output the way physics says, and a change that is not a restart keeps the blade
state continuous.

One node process, started as a user would (the console script, `use_sim_time` with a `/clock`
that this test drives), flies a steady hover while the parameters are changed one after the
other through the parameter service. Inputs are constant and stamped on the output grid, so every
output instant is determined; the clock is stepped one 20 ms grid period at a time and the test
waits for each output, so "just before" and "just after" a change are two consecutive outputs.

The truths are closed forms of hover rotor theory, each stated in its test. The hinge-sequence
switch is compared with a fresh pipeline started with the new sequence (a restart must give the
rotor that a fresh start gives), not merely checked for finite numbers.
"""
from __future__ import annotations

import math
import os
import time

import numpy as np
import pytest
from geometry_msgs.msg import AccelStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.qos import qos_profile_sensor_data
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from node_support import NODE_EXE, NodeProcess, Ros, accel_msg, clock_msg, odom_msg, unique_ns
from rotor_dynamics.pipeline import NS, Pipeline, grid_index, grid_time

G = 9.80665
DOMAIN = int(os.environ.get("ROS_DOMAIN_ID", "87"))
T0 = 100 * NS                     # the simulated clock starts at 100 s
TICK = NS // 50                   # the clock advances by one 50 Hz grid period per step
COLLECTIVE = 0.4                  # rad at the root; about 80 kN of thrust at the start
CONTROL_NAMES = ["collective", "lateral_cyclic", "longitudinal_cyclic"]   # no rotor joint
# The start: the schema's UH-60 blade (uniform mass outboard of the lag hinge), L-F-P with a hinge
# separation (so that the switch to F-P-L changes the rotor), prescribed inflow (thrust at a fixed
# inflow ratio), no shaft tilt, hub at the c.g., a lag damper that settles the lag in 0.3 s.
LAUNCH = {"use_sim_time": True, "publish_rate": 50.0, "inflow_model": "prescribed",
          "shaft_tilt_forward": 0.0, "hub_position": [0.0, 0.0, 0.0], "num_elements": 8,
          "lag_damper": 20000.0, "hinge_separation": 0.3}
R, CHORD, E_LAG, DELTA_E, BLADE_MASS, N = 8.178, 0.527, 0.381, 0.3, 116.5, 4   # schema defaults
E_FLAP = E_LAG + DELTA_E
# uniform blade from the lag hinge to the tip: first and second moments about the flap hinge
M_BETA = BLADE_MASS / (R - E_LAG) * (R - E_FLAP) ** 2 / 2.0
I_BETA = BLADE_MASS / (R - E_LAG) * (R - E_FLAP) ** 3 / 3.0
OMEGA_2 = 24.0
FLAP_SPRING = 0.5 * I_BETA * OMEGA_2 ** 2          # adds 0.5 to ν_β² at Ω = 24 rad/s
WEIGHT = N * BLADE_MASS * G                         # the blades' weight on the hub
YAW_ACCEL = 1.0                                     # rad/s², from the "yaw_acceleration" step on
HUB_X = 2.0                                         # m, hub_position x of the hub_position step
# (name, change set, steps of 20 ms to let it settle before the next change)
STEPS = [
    ("air_density", {"air_density": 0.6125}, 60),
    ("rotor_speed", {"rotor_speed": OMEGA_2}, 60),
    ("flap_spring", {"flap_spring": FLAP_SPRING}, 60),
    ("inflow_ratio", {"inflow_ratio": 0.07}, 60),
    ("shaft_tilt_forward", {"shaft_tilt_forward": 0.1}, 60),
    ("yaw_acceleration", None, 60),   # not a parameter: an accel topic with ṙ = YAW_ACCEL starts
    ("hub_position", {"hub_position": [HUB_X, 0.0, 0.0]}, 60),
    ("hub_frame_id", {"hub_frame_id": "h5_tilted_hub"}, 10),
    ("publish_rate", {"publish_rate": 25.0}, 30),
    ("hinge_sequence", {"hinge_sequence": "FPL"}, 60),
]
SETTLE_START = 100
WINDOW = 10        # outputs averaged for a steady value


def pvalue(v) -> ParameterValue:
    if isinstance(v, bool):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=v)
    if isinstance(v, float):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v)
    if isinstance(v, str):
        return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v)
    if isinstance(v, list):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                              double_array_value=[float(x) for x in v])
    raise TypeError(v)




class Output:
    """One published instant: wrench (F, M), frame_id, blade_states positions and velocities."""

    def __init__(self, stamp, wrench_msg, states_msg):
        """Take the numbers out of the two messages of one instant."""
        f, m = wrench_msg.wrench.force, wrench_msg.wrench.torque
        self.stamp = stamp
        self.frame_id = wrench_msg.header.frame_id
        self.force = np.array([f.x, f.y, f.z])
        self.moment = np.array([m.x, m.y, m.z])
        self.names = list(states_msg.name)
        self.positions = np.array(states_msg.position)
        self.velocities = np.array(states_msg.velocity)

    @property
    def flap(self):
        """β_k, rad."""
        return self.positions[0:3 * N:3]

    @property
    def lag(self):
        """ζ_k, rad."""
        return self.positions[1:3 * N:3]

    @property
    def coning(self):
        """Mean flap over the blades, rad."""
        return float(self.flap.mean())


class Flight:
    """The recorded run: outputs in stamp order and, per step, the index of its first output."""

    def __init__(self):
        """Nothing recorded yet."""
        self.outputs: list[Output] = []
        self.first_after: dict[str, int] = {}
        self.log = ""

    def before(self, name):
        """Return the outputs of the steady window just before the change `name`, and the last."""
        i = self.first_after[name]
        return self.outputs[i - WINDOW:i], self.outputs[i - 1]

    def after(self, name):
        """Return the first output after the change `name`, and the steady window after it."""
        i = self.first_after[name]
        names = [s[0] for s in STEPS]
        k = names.index(name)
        j = self.first_after[names[k + 1]] if k + 1 < len(names) else len(self.outputs)
        return self.outputs[i], self.outputs[j - WINDOW:j]


def _mean(outs, attr):
    return np.mean([getattr(o, attr) for o in outs], axis=0)


@pytest.fixture(scope="module")
def flight():
    """Start the node, drive the clock and the inputs, apply STEPS in order, record everything."""
    assert NODE_EXE.exists(), f"{NODE_EXE} missing: run `pip install -e .` (make venv)"
    ns = unique_ns("runtime_params")
    # The clock is remapped into the node's namespace, so that this test's /clock cannot reach
    # another node on the same domain.
    node_proc = NodeProcess(ns, params_file=None, overrides=LAUNCH, domain_id=DOMAIN,
                            clock_in_ns=True)
    ros = Ros(domain_id=DOMAIN)
    rec = Flight()
    try:
        node = ros.node("runtime_params_driver")
        wrenches: dict[int, WrenchStamped] = {}
        states: dict[int, JointState] = {}
        to_ns = lambda m: m.header.stamp.sec * NS + m.header.stamp.nanosec   # noqa: E731
        node.create_subscription(WrenchStamped, f"{ns}/hub_wrench",
                                 lambda m: wrenches.__setitem__(to_ns(m), m), 100)
        node.create_subscription(JointState, f"{ns}/blade_states",
                                 lambda m: states.__setitem__(to_ns(m), m), 100)
        odom = node.create_publisher(Odometry, f"{ns}/odom", qos_profile_sensor_data)
        controls = node.create_publisher(JointState, f"{ns}/controls", 10)
        accel = node.create_publisher(AccelStamped, f"{ns}/accel", qos_profile_sensor_data)
        clock = node.create_publisher(Clock, f"{ns}/clock", 10)
        set_cli = node.create_client(SetParameters, f"{ns}/rotor_dynamics/set_parameters")
        get_cli = node.create_client(GetParameters, f"{ns}/rotor_dynamics/get_parameters")

        yaw_accel = None

        def publish(t):
            odom.publish(odom_msg(t))
            if yaw_accel is not None:
                accel.publish(accel_msg(t, wd=(0.0, 0.0, yaw_accel)))
            m = JointState(name=list(CONTROL_NAMES), position=[COLLECTIVE, 0.0, 0.0])
            m.header.stamp = odom_msg(t).header.stamp
            controls.publish(m)
            clock.publish(clock_msg(t))

        def have(stamp):
            return stamp in wrenches and stamp in states

        # start-up: repeat the first instant until the node answers (it may still be loading)
        t = T0
        end = time.monotonic() + 60.0
        while not have(T0):
            assert time.monotonic() < end and node_proc.alive(), \
                f"no output from the node within 60 s:\n{node_proc.output()}"
            publish(t)
            ros.spin_for(0.1)
        rate = LAUNCH["publish_rate"]
        last = T0

        def step():
            """Advance one clock tick; return once the latest grid instant <= t has its output.

            At a publish period longer than the tick, the node's timer fires every other tick with
            a phase of its own, so the output of an instant on the grid may come one tick late:
            then it is waited for at the next tick.
            """
            nonlocal t, last
            t += TICK
            publish(t)
            expected = grid_time(grid_index(t, rate), rate)
            if expected > last:
                late_ok = rate < 50.0 and expected == t
                if ros.spin_until(lambda: have(expected), 0.15 if late_ok else 10.0):
                    last = expected
                else:
                    assert late_ok, f"no output for t = {expected} ns"

        for _ in range(SETTLE_START):
            step()
        for name, change, settle in STEPS:
            while last != grid_time(grid_index(t, rate), rate):   # a late output: one more tick
                step()
            rec.first_after[name] = sum(1 for s in wrenches if s in states and T0 <= s <= last)
            if change is None:    # the input step
                yaw_accel = YAW_ACCEL
                for _ in range(settle):
                    step()
                continue
            req = SetParameters.Request(parameters=[ParameterMsg(name=k, value=pvalue(v))
                                                    for k, v in change.items()])
            res = ros.call(set_cli, req).results
            assert all(r.successful for r in res), [r.reason for r in res]
            rate = change.get("publish_rate", rate)
            for _ in range(settle):
                step()
        while last != grid_time(grid_index(t, rate), rate):
            step()
        got = ros.call(get_cli, GetParameters.Request(names=["publish_rate", "hinge_sequence"]))
        assert got.values[0].double_value == 25.0 and got.values[1].string_value == "FPL"
        stamps = sorted(s for s in wrenches if s in states and T0 <= s <= last)
        rec.outputs = [Output(s, wrenches[s], states[s]) for s in stamps]
    finally:
        ros.close()
        node_proc.stop()
        rec.log = node_proc.output()
    assert "Traceback" not in rec.log, rec.log
    return rec


# -- continuity: a change that is not a restart keeps the blade state --------------------------

@pytest.mark.parametrize("name", [s[0] for s in STEPS
                                  if s[0] != "hinge_sequence" and s[1] is not None])
def test_blade_state_is_continuous_across_the_change(flight, name):
    """Check that blade state is continuous across the change.

    Truth: the blade state is the solution of an ODE whose right-hand side changes at the
    change; the state itself does not jump. Over the output period Δt from the last output before
    the change to the first after it, each blade's flap and lag move by at most Δt times their
    largest rate on the interval, bounded here by 1.5 · Δt · max(|rate before|, |rate after|)
    (the rate is monotonic over Δt ≤ 1/6 revolution up to the curvature of the 1P motion, cos of
    half the swept azimuth ≥ 0.89 at 40 ms, well inside the factor 1.5), plus 1e-9 rad.
    A restart (blades put back at an equilibrium, rates zero) breaks this bound: the bound is
    then 1.5 Δt times the rate before (about zero in hover) while the angle jumps to the new
    equilibrium. ψ must also advance by Ω Δt (checked for rotor_speed separately).
    """
    _, last = flight.before(name)
    first, _ = flight.after(name)
    dt = (first.stamp - last.stamp) / NS
    assert 0.0 < dt <= 0.040 + 1e-9
    for sl, what in ((slice(0, 3 * N, 3), "flap"), (slice(1, 3 * N, 3), "lag")):
        jump = np.abs(first.positions[sl] - last.positions[sl])
        rate = np.maximum(np.abs(last.velocities[sl]), np.abs(first.velocities[sl]))
        bound = 1.5 * dt * rate + 1e-9
        assert np.all(jump <= bound), f"{what} jumped across the {name} change: {jump} > {bound}"


# -- each parameter moves the output the way physics says --------------------------------------

def test_air_density_scales_the_aerodynamic_thrust(flight):
    """Check that air_density scales the aerodynamic thrust.

    Truth: at a fixed inflow ratio (prescribed inflow) and rotor speed every blade-element
    force is proportional to ρ, so the aerodynamic thrust T_a = F_z + N m g (the hub force plus
    the blades' weight, which it carries in steady hover) halves with ρ. Tolerance 1.5 %: the
    coning also halves (3.2° to 1.6°) and the mean lag with it, which changes the elements'
    velocity components by 1 − cos terms of those angles (≈ 0.3 %, 0.3 %) and their drag
    component (measured 0.75 % in all).
    """
    before, _ = flight.before("air_density")
    _, after = flight.after("air_density")
    ratio = (_mean(after, "force")[2] + WEIGHT) / (_mean(before, "force")[2] + WEIGHT)
    print("thrust ratio", ratio)
    assert ratio == pytest.approx(0.5, rel=0.015)
    assert _mean(after, "coning") < 0.6 * _mean(before, "coning")


def test_rotor_speed_parameter_sets_omega_and_thrust_scales_as_omega_squared(flight):
    """No `rotor` joint in the controls, so Ω is the `rotor_speed` parameter.

    Truth: the published Ω (rotor velocity) is the new value from the first output on, and ψ
    advances by Ω_new Δt over that interval (ψ̇ = Ω integrated exactly; to 1e-9 rad). At a
    fixed inflow ratio, C_T is fixed, so the aerodynamic thrust scales as Ω² (27 → 24 rad/s:
    0.790). Tolerance 1 %: coning changes only through the gravity term g M_β/(I_β Ω²) (0.15°),
    a second-order effect on the thrust (measured 0.1 %).
    """
    before, last = flight.before("rotor_speed")
    first, after = flight.after("rotor_speed")
    assert last.velocities[-1] == 27.0 and first.velocities[-1] == OMEGA_2
    dt = (first.stamp - last.stamp) / NS
    dpsi = (first.positions[-1] - last.positions[-1]) % (2.0 * math.pi)
    assert dpsi == pytest.approx(OMEGA_2 * dt % (2.0 * math.pi), abs=1e-9)
    ratio = (_mean(after, "force")[2] + WEIGHT) / (_mean(before, "force")[2] + WEIGHT)
    assert ratio == pytest.approx((OMEGA_2 / 27.0) ** 2, rel=0.01)


def test_flap_spring_lowers_the_coning_by_the_flap_frequency_ratio(flight):
    """Check that flap_spring lowers the coning by the flap frequency ratio.

    Truth (REFERENCE-DATA §1.3): β0 = (F0 − g M_β/(I_β Ω²)) / ν_β², with ν_β² = 1 + e_β M_β/I_β
    + K_β/(I_β Ω²) and F0 independent of the spring at a fixed inflow, so the coning scales by
    ν_β²(0)/ν_β²(K_β). K_β = 0.5 I_β Ω² adds 0.5: ratio 0.694 for e_β = 0.681 m (the flap hinge of
    this L-F-P hub), uniform blade M_β, I_β by hand. Tolerance 1 %: the thrust and lag change
    slightly with the coning (second order; measured 0.05 %).
    """
    before, _ = flight.before("flap_spring")
    _, after = flight.after("flap_spring")
    nu2 = 1.0 + E_FLAP * M_BETA / I_BETA
    ratio = _mean(after, "coning") / _mean(before, "coning")
    assert ratio == pytest.approx(nu2 / (nu2 + FLAP_SPRING / (I_BETA * OMEGA_2 ** 2)), rel=0.01)


def test_inflow_ratio_of_prescribed_inflow_changes_the_thrust(flight):
    """Check that inflow_ratio of prescribed inflow changes the thrust.

    Prescribed inflow holds λ0 at `inflow_ratio`; the README says a good value takes effect at
    the next step. Truth (blade-element thrust, REFERENCE-DATA §1.5, lift on [x_c, B]):
    ∂C_T/∂λ = −(σa/2) ∫ x dx = −(σa/4)(B² − x_c²), so raising λ from 0.05 to 0.07 at ρ = 0.6125,
    Ω = 24 rad/s lowers the thrust by 10.8 kN. Tolerance 10 %: the closed form neglects the
    coning (cos β0), the drag's thrust component and the lag sweep (fresh pipelines started at
    the two ratios differ from it by 1.8 %).
    """
    before, _ = flight.before("inflow_ratio")
    _, after = flight.after("inflow_ratio")
    sigma = N * CHORD / (math.pi * R)
    xc, B = 1.067 / R, 0.97
    dCT = -(sigma * 5.73 / 4.0) * (B ** 2 - xc ** 2) * 0.02
    dT = dCT * 0.6125 * math.pi * R ** 2 * (OMEGA_2 * R) ** 2
    got = _mean(after, "force")[2] - _mean(before, "force")[2]
    print("thrust change", got, "closed form", dT)
    assert got == pytest.approx(dT, rel=0.10)


def test_shaft_tilt_forward_turns_the_blade_weight_in_the_hub_frame(flight):
    """Check that shaft_tilt_forward turns the blade weight in the hub frame.

    Truth: the published wrench is in the hub frame (x fwd, y left, z up along the shaft).
    Tilting the shaft top forward by i (eq. 4a) turns world down to (sin i, 0, cos i) in
    hub-body axes, so the blades' weight adds N m g sin i = +456 N to force.x (at rest, no
    aerodynamic force along the disc). Tolerance 2 %: the in-plane gravity tilts the disc a
    little, which tilts the 50 kN thrust (measured 0.55 %).
    """
    before, _ = flight.before("shaft_tilt_forward")
    _, after = flight.after("shaft_tilt_forward")
    dfx = _mean(after, "force")[0] - _mean(before, "force")[0]
    assert dfx == pytest.approx(WEIGHT * math.sin(0.1), rel=0.02)


def test_hub_position_adds_the_blades_reaction_to_the_hub_acceleration(flight):
    """Check that hub_position adds the blades' reaction to the hub acceleration.

    The aircraft is given a steady yaw acceleration ṙ (accel topic, c.g. not accelerating,
    no rates); then the hub is moved l_x = 2 m ahead of the c.g. (`hub_position`).

    Truth (rigid-body kinematics, by hand): the hub centre now accelerates by
    ω̇ × l = (0, 0, ṙ) × (l_x, 0, 0) = (0, ṙ l_x, 0), to the left; the blades, whose c.g. stays at
    the hub centre in steady state, put −N m ṙ l_x = −932 N on it along y (the hub frame is
    tilted about y only, so y is the same axis). No velocity comes with it, so the airflow does
    not change. Tolerance 2 %: the in-plane acceleration field swings the lag 1P, which tilts the
    disc a little (fully settled fresh pipelines: 0.1 %), and the window ends 1.2 s after the
    change, when the lag transient it starts has decayed to about 1 % (e^(−ζ_d ν_ζ Ω t) with
    ζ_d ≈ 0.58, ν_ζ ≈ 0.27: e^−4.5); measured 0.5 %. A sign error of the offset gives +932 N, a
    change that is not applied 0 N.
    """
    before, _ = flight.before("hub_position")
    _, after = flight.after("hub_position")
    dfy = _mean(after, "force")[1] - _mean(before, "force")[1]
    print("hub force y change", dfy)
    assert dfy == pytest.approx(-WEIGHT / G * YAW_ACCEL * HUB_X, rel=0.02)


def test_hub_frame_id_is_the_published_frame(flight):
    """Truth: `hub_frame_id` is the frame_id of every hub_wrench from the next output on."""
    _, last = flight.before("hub_frame_id")
    first, after = flight.after("hub_frame_id")
    assert last.frame_id == "rotor_hub"
    assert first.frame_id == "h5_tilted_hub" and all(o.frame_id == "h5_tilted_hub" for o in after)


def test_publish_rate_sets_the_output_grid(flight):
    """Check that publish_rate sets the output grid.

    Truth: after `publish_rate` 25 Hz the outputs are exactly the instants k/25 s of the
    absolute grid (every 40 ms, none in between) while the clock still advances by 20 ms.
    """
    _, last = flight.before("publish_rate")
    i = flight.first_after["publish_rate"]
    stamps = [o.stamp for o in flight.outputs[i - 1:]]
    assert len(stamps) > 40
    assert all(s % (NS // 25) == 0 for s in stamps[1:]), "outputs off the 25 Hz grid"
    assert all(b - a == NS // 25 for a, b in zip(stamps[1:], stamps[2:])), "25 Hz instants missing"
    assert stamps[1] - last.stamp in (NS // 50, NS // 25)


def test_hinge_sequence_switch_gives_the_rotor_a_fresh_start_gives(flight):
    """Check that a hinge_sequence switch gives the rotor a fresh start.

    Truth: a hinge-sequence change restarts the blades cleanly, so after it the node must fly
    the rotor that a pipeline started fresh with the node's final parameters (F-P-L) flies: the
    same steady coning and mean lag (the offline core started at its equilibrium, the same
    constant inputs). Tolerance 1e-5 rad on window means: both sit at the same periodic solution
    up to the 4P ripple of the tilted shaft (measured 1e-8 rad); L-F-P differs by 5e-3 rad in
    coning and 4e-2 rad in lag, so a switch that is not applied cannot pass.
    """
    params = dict(LAUNCH)
    for _, change, _ in STEPS:
        params.update(change or {})
    params.pop("use_sim_time")
    _, after = flight.after("hinge_sequence")
    fresh = Pipeline(params)
    outs = []
    for k in range(40):
        t = grid_time(k, 25.0)
        fresh.add_odometry(t, (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        fresh.add_accel(t, (0.0, 0.0, 0.0), (0.0, 0.0, YAW_ACCEL))
        fresh.add_controls(t, CONTROL_NAMES, [COLLECTIVE, 0.0, 0.0], [])
        outs.append(fresh.advance(t))
    coning = np.mean([o.coning for o in outs[-WINDOW:]])
    lag = np.mean([o.positions[1:3 * N:3].mean() for o in outs[-WINDOW:]])
    live_coning = _mean(after, "coning")
    live_lag = np.mean([o.lag.mean() for o in after])
    print("F-P-L coning, lag: live", live_coning, live_lag, "fresh", coning, lag)
    assert live_coning == pytest.approx(coning, abs=1e-5)
    assert live_lag == pytest.approx(lag, abs=1e-5)
    before, _ = flight.before("hinge_sequence")
    assert abs(_mean(before, "coning") - coning) > 1e-3   # L-F-P really was another rotor
