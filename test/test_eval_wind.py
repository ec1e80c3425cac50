"""The evaluator reads the wind (DESIGN §8, `--wind-topic`).

Hovering in a headwind through the CLI equals flying forward at the same airspeed in still air.

Truth: Galilean invariance of the aerodynamics (the air-relative velocity is all the blade
elements and the inflow see; gravity and the inertia terms do not depend on a constant
velocity), to round-off: 1e-9 of each quantity's scale. Covers the world frame (the odometry's
header.frame_id, rotated with its orientation), the body frame (its child_frame_id), an empty
frame id, a refused frame, and the wind topic given explicitly but missing.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from test_evaluate import FAST, T, T0, TS, controls_msg, imu_msg, odom_msg, run_cli, _header
from rosbags.rosbag2 import StoragePlugin, Writer

V = 20.0
YAW = 0.7   # heading of the aircraft, rad (ENU, about z): the world wind must be rotated


def _bag(path, v_body, wind=None, wind_frame="odom", seconds=1.0):
    """Level flight at heading YAW with body velocity v_body (FLU); optional wind messages."""
    q = (0.0, 0.0, math.sin(YAW / 2), math.cos(YAW / 2))
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        co = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=TS)
        ci = w.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=TS)
        cc = w.add_connection("/controls", "sensor_msgs/msg/JointState", typestore=TS)
        cw = w.add_connection("/wind", "geometry_msgs/msg/Vector3Stamped",
                              typestore=TS) if wind else None
        for i in range(int(seconds * 50) + 1):
            t = T0 + i * 20_000_000
            w.write(co, t, TS.serialize_cdr(odom_msg(t, q=q, v=v_body), co.msgtype))
            w.write(ci, t, TS.serialize_cdr(imu_msg(t), ci.msgtype))
            w.write(cc, t, TS.serialize_cdr(controls_msg(t, b1s=0.05), cc.msgtype))
            if wind is not None and i % 10 == 0:
                m = T["geometry_msgs/msg/Vector3Stamped"](
                    header=_header(t, wind_frame),
                    vector=T["geometry_msgs/msg/Vector3"](x=float(wind[0]), y=float(wind[1]),
                                                          z=float(wind[2])))
                w.write(cw, t, TS.serialize_cdr(m, cw.msgtype))
    return path


def _table(tmp_path, name, bag, *extra):
    csv = tmp_path / f"{name}.csv"
    res = run_cli([bag, "-o", tmp_path / f"{name}_out", *FAST, "--csv", csv, *extra])
    assert res.returncode == 0, res.stderr
    data = np.genfromtxt(csv, delimiter=",", names=True)
    return data, res.stderr


def _same(a, b):
    for col in a.dtype.names:
        scale = max(np.max(np.abs(a[col])), 1e-300)
        assert np.max(np.abs(a[col] - b[col])) <= 1e-9 * scale, col


def test_headwind_hover_equals_forward_flight(tmp_path):
    forward, _ = _table(tmp_path, "fwd", _bag(tmp_path / "fwd", (V, 0.0, 0.0)))
    still, _ = _table(tmp_path, "still", _bag(tmp_path / "still", (0.0, 0.0, 0.0)))
    world = (-V * math.cos(YAW), -V * math.sin(YAW), 0.0)     # from ahead, in ENU
    for name, wind, frame in (("world", world, "odom"), ("empty", world, ""),
                              ("body", (-V, 0.0, 0.0), "base_link")):
        hover, err = _table(tmp_path, name, _bag(tmp_path / name, (0.0, 0.0, 0.0), wind, frame))
        assert "wind 6" in err, err
        _same(hover, forward)
    # and the wind matters: still-air hover is far from it
    assert np.max(np.abs(still["fx"] - forward["fx"])) > 100.0


def test_wind_in_an_unknown_frame_is_refused_and_counted(tmp_path):
    still, _ = _table(tmp_path, "still", _bag(tmp_path / "still", (0.0, 0.0, 0.0)))
    hover, err = _table(tmp_path, "map",
                        _bag(tmp_path / "map", (0.0, 0.0, 0.0), (-V, 0, 0), "map"))
    # five fed (the sixth is stamped after the last output instant), all refused
    assert ("(wind 5)" in err
            and "of those, wind 5 in a frame that is not the odometry's" in err), err
    _same(hover, still)


def test_explicit_wind_topic_missing_is_an_error(tmp_path):
    bag = _bag(tmp_path / "nowind", (0.0, 0.0, 0.0))
    res = run_cli([bag, "-o", tmp_path / "out", *FAST, "--wind-topic", "/air"])
    assert res.returncode == 1 and "topic /air (wind) not found" in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def _hover_bag_at(path, z, effort=None, seconds=1.0, specific_force=(0.0, 0.0, 9.80665)):
    """Level hover with the base frame at height z (odometry position), optional rotor effort.

    The IMU reports `specific_force` (default: 1 g up, a hover under gravity).
    """
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        co = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=TS)
        ci = w.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=TS)
        cc = w.add_connection("/controls", "sensor_msgs/msg/JointState", typestore=TS)
        for i in range(int(seconds * 50) + 1):
            t = T0 + i * 20_000_000
            m = odom_msg(t)
            m.pose.pose.position.z = float(z)
            w.write(co, t, TS.serialize_cdr(m, co.msgtype))
            w.write(ci, t, TS.serialize_cdr(imu_msg(t, f=specific_force), ci.msgtype))
            c = controls_msg(t)
            if effort is not None:
                c.effort = np.array([0.0, 0.0, 0.0, float(effort)])
            w.write(cc, t, TS.serialize_cdr(c, cc.msgtype))
    return path


def test_odometry_position_reaches_the_ground_effect(tmp_path):
    """Check that the odometry position reaches the ground effect.

    Through the CLI, the hub height comes from the odometry position: with uniform inflow in
    hover the induced inflow at a given thrust is k_G times its value out of ground effect, with
    k_G = 1 − (R/4z)² (Cheeseman-Bennett at equal thrust). Each run's λ0 is normalised by its
    own momentum value √(C_T/2) from the CSV's thrust column, so the ratio of the two runs is
    k_G whatever constant the normalisation leaves (the tip loss B). The thrust column is the
    aerodynamic thrust only with no gravity AND no specific force: an IMU reporting 1 g adds
    the blades' inertial weight (4 × 116.5 kg × g = 4.57 kN, 8 % of the thrust here), which
    biased this ratio by 2-3e-3 below k_G in an earlier version of this test. In zero g it is
    k_G to 2.0e-6, 3.0e-6 and 4.8e-6 at z/R = 1, 0.8 and 0.6 (measured); the residual is the
    4/rev thrust ripple of this coarse rotor (1.3e-3 peak to peak, sampled alike in both runs),
    hence 2e-5. test_ground_effect.py holds the model itself to 1e-12. This test guards the
    wiring (position → hub height → kernel) and the factor (k_G, not √k_G: 3 % off at z = R);
    far up the ratio is 1 to 1e-9.
    """
    R = 8.178
    base = ["--set", "shaft_tilt_forward=0", "--set", "hub_position=[0,0,0]",
            "--set", "ground_height=0", "--set", "airfoil_table=", "--set",
            "speed_of_sound=1000000.0",
            "--set", "gravity=0"]   # with zero specific force: the aerodynamic thrust alone

    def normalised(name, z, model):
        bag = _hover_bag_at(tmp_path / name, z, specific_force=(0.0, 0.0, 0.0))
        data, _ = _table(tmp_path, name, bag, *base, "--set", f"ground_effect_model={model}")
        ct = data["thrust"] / (data["rotor_speed"] * R) ** 2
        return np.mean(data["lambda0"] / np.sqrt(ct))

    out = normalised("oge", 1.0 * R, "none")
    for z in (1.0 * R, 0.8 * R, 0.6 * R):
        ige = normalised(f"ige_{z:.2f}", z, "cheeseman_bennett")
        assert ige / out == pytest.approx(1.0 - (R / (4 * z)) ** 2, abs=2e-5), z
    far = normalised("far", 1e6, "cheeseman_bennett")
    assert far / out == pytest.approx(1.0, abs=1e-9)


def test_rotor_effort_drives_a_free_rotor_through_the_cli(tmp_path):
    """Check that the rotor effort drives a free rotor through the CLI.

    The `rotor` joint effort reaches the free rotor speed (DESIGN §8): in vacuum with no
    gravity a drive torque Q spins the rotor up at Q/(I_drive + Σ I_blade), which lies between
    Q/(I_drive + N m R²) (all blade mass at the tip) and Q/I_drive (massless blades); without
    the effort Ω stays put (1e-4 rad/s: the lag transient trades a little angular momentum).
    """
    over = ["--set", "rotor_speed_mode=free", "--set", "air_density=0", "--set", "gravity=0",
            "--set", "drivetrain_inertia=1400", "--set", "lag_damper=20000"]
    q, m, R, n = 20000.0, 116.5, 8.178, 4
    data, _ = _table(tmp_path, "spin", _hover_bag_at(tmp_path / "spin", 100.0, effort=q), *over)
    still, _ = _table(tmp_path, "still", _hover_bag_at(tmp_path / "still", 100.0), *over)
    assert np.ptp(still["rotor_speed"]) < 1e-4
    t = data["time"] - data["time"][0]
    slope = np.polyfit(t, data["rotor_speed"], 1)[0]
    assert q / (1400 + n * m * R ** 2) < slope < q / 1400
