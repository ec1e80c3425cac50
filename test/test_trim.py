"""core.trim: hover and forward-flight trim of the UH-60A.

Both targets, fixed attitude, and the consistency of the trimmed state with the pipeline the node
and the evaluator use.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from rotor_dynamics.config import load_parameters
from rotor_dynamics.core.blade import twist_at
from rotor_dynamics.core.trim import (KNOT, POUND, FlightCondition, attitude_matrix,
                                      attitude_quaternion, flight_state, trim)
from rotor_dynamics.frames import quat_to_matrix
from rotor_dynamics.pipeline import Pipeline

DEG = math.pi / 180.0
W = 16_000 * POUND
COARSE = {"azimuth_step": 10 * DEG, "num_elements": 10}


@pytest.fixture(scope="module")
def uh60():
    return load_parameters(["uh60"])


@pytest.fixture(scope="module")
def hover(uh60):
    return trim(uh60, FlightCondition(weight=W))


@pytest.fixture(scope="module")
def cruise(uh60, hover):
    return trim(uh60, FlightCondition(speed=120 * KNOT, weight=W, drag_area=2.3), guess=hover)


def test_hover_trim_uh60(uh60, hover):
    r = hover
    assert r.converged, r.residual
    assert r.thrust_coefficient == pytest.approx(0.00567, rel=0.01)
    assert r.aero_thrust == pytest.approx(W, rel=0.01)             # the rotor carries the aircraft
    blades = 4 * 116.5 * uh60["gravity"]
    assert r.thrust == pytest.approx(W - blades, rel=0.01)  # the hub carries it less the blades
    th75 = r.collective + float(twist_at(uh60, np.array([0.75 * uh60["radius"]]))[0])
    assert 6 * DEG < th75 < 13 * DEG and 12 * DEG < r.collective < 24 * DEG
    assert abs(r.lateral_cyclic) < 0.2 * DEG and abs(r.longitudinal_cyclic) < 0.2 * DEG
    assert abs(r.a1) < 0.05 * DEG and abs(r.b1) < 0.05 * DEG
    assert np.abs(r.hub_moment[:2]).max() < 1e-4 * W * uh60["radius"]
    assert r.pitch == pytest.approx(uh60["shaft_tilt_forward"], abs=0.2 * DEG)   # shaft vertical
    assert abs(r.roll) < 0.2 * DEG
    assert 2 * DEG < r.coning < 4.5 * DEG
    lam_momentum = math.sqrt(r.thrust_coefficient / 2.0)
    assert r.inflow[0] == pytest.approx(lam_momentum, rel=0.05)
    assert 0.8e6 < r.power < 2.0e6 and r.torque > 0


def test_forward_flight_trim_uh60(uh60, hover, cruise):
    r = cruise
    assert r.converged, r.residual
    assert r.advance_ratio == pytest.approx(120 * KNOT
                                            * math.cos(r.pitch - uh60["shaft_tilt_forward"])
                                            / (27 * 8.178), rel=0.02)
    # forward cyclic, nose-down disc, flapback relative to the no-feathering plane
    assert r.longitudinal_cyclic > 2 * DEG
    assert r.pitch < hover.pitch - 2 * DEG
    assert r.flapback > 2 * DEG and hover.flapback == pytest.approx(0.0, abs=0.1 * DEG)
    # the force balance: weight plus drag (the force along the flight path is the drag)
    drag = 0.5 * uh60["air_density"] * 2.3 * (120 * KNOT) ** 2
    F_world = attitude_matrix(r.pitch, r.roll) @ r.body_force
    blades = 4 * 116.5 * uh60["gravity"]
    assert F_world[0] == pytest.approx(drag, rel=0.05)
    assert F_world[2] == pytest.approx(W - blades, rel=0.01)
    assert abs(F_world[1]) < 0.005 * W
    # less power than in hover at 120 kt? no: parasite power grows, but the induced part collapses
    assert r.inflow[0] < 0.5 * hover.inflow[0]
    assert r.power < hover.power


def test_flapping_target_and_fixed_attitude(uh60):
    p = load_parameters(["uh60"], COARSE)
    fc = FlightCondition(speed=80 * KNOT, weight=W, drag_area=2.3)
    r = trim(p, fc, target="flapping")
    assert r.converged
    assert abs(r.a1) < 0.02 * DEG and abs(r.b1) < 0.02 * DEG
    # fixed attitude: level fuselage, requested shaft thrust, zero hub moments
    r2 = trim(p, FlightCondition(speed=40 * KNOT, thrust=60_000.0, attitude=(0.0, 0.0)))
    assert r2.converged
    assert (r2.pitch, r2.roll) == (0.0, 0.0)
    assert r2.thrust == pytest.approx(60_000.0, rel=0.005)
    assert np.abs(r2.hub_moment[:2]).max() < 1e-4 * 60_000.0 * p["radius"]


def test_turn_banks_into_the_turn(uh60):
    p = load_parameters(["uh60"], COARSE)
    rate = 9.80665 * math.tan(20 * DEG) / (80 * KNOT)
    # left turn
    r = trim(p, FlightCondition(speed=80 * KNOT, weight=W, drag_area=2.3, turn_rate=rate))
    assert r.converged
    assert r.roll == pytest.approx(-20 * DEG, abs=1.5 * DEG)
    assert r.aero_thrust == pytest.approx(W / math.cos(20 * DEG), rel=0.02)


def test_flight_state_and_attitude_conventions():
    fs = flight_state(FlightCondition(weight=W), 0.0, 0.0)
    assert np.allclose(fs.specific_force, [0, 0, 9.80665])         # REP-145: +g up at rest
    q = attitude_quaternion(0.1, -0.2, 0.3)
    assert np.allclose(quat_to_matrix(q), attitude_matrix(0.1, -0.2, 0.3))
    R = attitude_matrix(0.1, 0.0)
    assert (R @ [1, 0, 0])[2] > 0                                     # nose up
    assert (attitude_matrix(0.0, 0.1) @ [0, 1, 0])[2] > 0  # right wing down: left wing up
    turn = flight_state(FlightCondition(speed=50.0, turn_rate=0.1), 0.0, 0.0)
    assert np.allclose(turn.acceleration, [0, 5.0, 0])                # centripetal, to the left


def test_trimmed_state_is_steady_in_the_pipeline():
    """Check that the trim's inputs, sent through the Pipeline, hold the trimmed loads.

    The inputs are sent as odometry/IMU/controls.
    """
    p = load_parameters(["uh60"], COARSE)
    fc = FlightCondition(speed=70 * KNOT, weight=W, drag_area=2.0, turn_rate=0.05)
    r = trim(p, fc)
    assert r.converged
    fs = flight_state(fc, r.pitch, r.roll)
    q = attitude_quaternion(r.pitch, r.roll)
    pl = Pipeline(p)
    pl.y = r.state.copy()
    names = ["collective", "lateral_cyclic", "longitudinal_cyclic", "rotor"]
    forces, moments = [], []
    step = 10_000_000
    t = 0
    for k in range(int(1.0 / 0.01) + 1):
        pl.add_odometry(t, q, fs.velocity, fs.angular_velocity)
        pl.add_imu(t, fs.angular_velocity, fs.specific_force)
        pl.add_controls(t, names, [*r.controls, 0.0], [0.0, 0.0, 0.0, p["rotor_speed"]])
        out = pl.advance(t)
        if k > 0:
            forces.append(out.force)
            moments.append(out.moment)
        t += step
    F = np.mean(forces, axis=0)
    M = np.mean(moments, axis=0)
    assert np.allclose(F, r.hub_force, atol=0.01 * W)
    assert np.allclose(M[:2], r.hub_moment[:2], atol=1e-3 * W * p["radius"])


def test_hover_trim_in_ground_effect():
    """Trim with `height` (the c.g. over the ground) and Cheeseman-Bennett ground effect.

    Truth: at equal thrust the hover induced velocity at the disc is 1 - (R/4z)^2 times the one
    out of ground effect (Cheeseman & Bennett 1955; in hover k_G has no forward-flight fade),
    with z the hub height, hand-computed from the c.g. height, the trimmed attitude and
    hub_position: z = h + x_h sin(pitch) + y_h cos(pitch) sin(roll) + z_h cos(pitch) cos(roll).
    The hub is put 2 m ahead of the c.g. so that the 3 deg hover pitch moves it 0.10 m up.
    Tolerance 1.5e-3 on the ratio: each trim meets the force balance to 2e-3 W and its periodic
    state carries transients of that order (measured 4e-4 off; the two thrusts are brought to
    equal thrust by momentum's lambda ~ sqrt(C_T)). It catches the c.g. height taken for the hub's
    (0.74 instead of 0.87), the attitude left out of the hub height (4.6e-3 off) and ground effect
    applied without the model switched on.
    """
    p = load_parameters(["uh60"], {**COARSE, "ground_effect_model": "cheeseman_bennett",
                                    "hub_position": [2.0, 0.0, 1.697]})
    h = 4.0
    oge = trim(p, FlightCondition(weight=W))
    ige = trim(p, FlightCondition(weight=W, height=h), guess=oge)
    assert oge.converged and ige.converged
    x_h, y_h, z_h = p["hub_position"]
    th, ph = ige.pitch, ige.roll
    z = (h + x_h * math.sin(th) + y_h * math.cos(th) * math.sin(ph)
         + z_h * math.cos(th) * math.cos(ph))
    expected = 1.0 - (p["radius"] / (4.0 * z)) ** 2
    at_equal_thrust = ((ige.inflow[0] / oge.inflow[0])
                       * math.sqrt(oge.aero_thrust / ige.aero_thrust))
    assert at_equal_thrust == pytest.approx(expected, abs=1.5e-3)
    assert ige.aero_thrust == pytest.approx(oge.aero_thrust, rel=3e-3)
    assert ige.collective < oge.collective and ige.power < oge.power   # less induced power
    # without the model, `height` changes nothing
    off = load_parameters(["uh60"], COARSE)
    a = trim(off, FlightCondition(weight=W))
    b = trim(off, FlightCondition(weight=W, height=h))
    assert b.collective == a.collective and np.array_equal(b.inflow, a.inflow)
