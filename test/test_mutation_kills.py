"""Tests written to kill mutants that survived `make mutation`.

See docs/validation.md, "Mutation testing". Each docstring names the mutants it kills (mutmut
3.10.0 names) and the truth.

The frames layer (rotor_dynamics/frames.py) was covered only through the ROS node tests, which
mutmut's in-process selection does not run, and through symmetry checks; these check it against
hand computations and against the laws every frame change must keep (a rotation keeps lengths,
a moment is r × F in any right-handed frame, rigid-body kinematics).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rotor_dynamics.frames import (FLU_TO_FRD, HubFrame, gravity_components, quat_to_matrix,
                                   shaft_transform, specific_force_at_cg)

RNG = np.random.default_rng(20261215)
EXACT = 1e-14       # sums of a few products of O(1) numbers: round-off only


def test_shaft_transform_tilts_the_shaft_top_forward_and_right():
    """Check that shaft_transform tilts the shaft top forward and right.

    T_ji of eq. 4a written out by hand: T_j T_i =
    [[ci, 0, si], [−sj si, cj, sj ci], [−cj si, −sj, cj ci]]. Its third row is the hub z axis
    (down the shaft) in body FRD components, so the shaft top −z_hub points (cj si, sj, −cj ci):
    forward for i > 0 and right for j > 0, as the seed and the docstring say.
    Kills x_shaft_transform__mutmut_* (sign, argument and element mutants).
    """
    i, j = 0.13, -0.07
    ci, si, cj, sj = math.cos(i), math.sin(i), math.cos(j), math.sin(j)
    want = np.array([[ci, 0, si], [-sj * si, cj, sj * ci], [-cj * si, -sj, cj * ci]])
    assert np.allclose(shaft_transform(i, j), want, rtol=0, atol=EXACT)
    top = -shaft_transform(0.1, 0.0)[2]
    assert top[0] > 0 and abs(top[1]) < EXACT and top[2] < 0     # forward, still up
    top = -shaft_transform(0.0, 0.1)[2]
    assert abs(top[0]) < EXACT and top[1] > 0 and top[2] < 0     # right (FRD y), still up


def test_gravity_components_of_a_pitched_and_rolled_body():
    """Check the gravity components of a pitched and rolled body.

    Eqs. 41-42, i = 0: nose up by θ puts gravity aft (x = −g sin θ); right wing down by φ
    puts it to the right (y = +g sin φ cos θ); the length stays g for any θ, φ, i (a rotation).
    With i > 0 and a level body, the shaft-top-forward hub frame sees gravity ahead
    (x = +g sin i). Kills x_gravity_components__mutmut_* (sign and function mutants).
    """
    g = 9.80665
    s, c = math.sin, math.cos
    gc = gravity_components
    assert np.allclose(gc(0.2, 0.0, g, 0.0), [-g * s(0.2), 0, g * c(0.2)], atol=1e-12)
    assert np.allclose(gc(0.0, 0.3, g, 0.0), [0, g * s(0.3), g * c(0.3)], atol=1e-12)
    assert np.allclose(gc(0.0, 0.0, g, 0.1), [g * s(0.1), 0, g * c(0.1)], atol=1e-12)
    for th, ph, i in RNG.uniform(-1.2, 1.2, (20, 3)):
        assert abs(np.linalg.norm(gravity_components(th, ph, g, i)) - g) < 1e-12


def _rodrigues(axis, angle):
    """Rotation matrix of `angle` about the unit `axis` (Rodrigues), independent of quaternions."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def test_quat_to_matrix_equals_rodrigues_also_unnormalized():
    """Check that quat_to_matrix equals Rodrigues, also unnormalized.

    q = (k sin(a/2), cos(a/2)) is the rotation by a about k; the matrix must equal
    Rodrigues' formula for it, and the same quaternion scaled by 3 or 0.2 (a message that is
    not exactly unit) must give the same matrix, since it is normalized first.
    Kills x_quat_to_matrix__mutmut_12..15 (the norm n = sqrt(x² + y² + z² + w²) mutated).
    """
    for _ in range(10):
        k = RNG.normal(size=3)
        k /= np.linalg.norm(k)
        a = RNG.uniform(-3.0, 3.0)
        q = np.r_[k * math.sin(a / 2), math.cos(a / 2)]
        for scale in (1.0, 3.0, 0.2):
            assert np.allclose(quat_to_matrix(scale * q), _rodrigues(k, a), rtol=0, atol=1e-13)


def _frames():
    return ([HubFrame(0.1, -0.05, cw) for cw in (False, True)]
            + [HubFrame(0.0, 0.0, cw) for cw in (False, True)])


@pytest.mark.parametrize("frame", _frames(), ids=["ccw", "cw", "ccw-untilted", "cw-untilted"])
def test_axial_vectors_transform_so_that_cross_products_are_kept(frame):
    """Check that axial vectors transform so that cross products are kept.

    Velocity of a point of a rotating body is ω × r in every frame; in the mirrored (cw)
    computational frame the rate must therefore be the axial image −Mω, so that
    axial(ω) × polar(r) == polar(ω × r) for ccw and cw alike (an improper M flips cross
    products). Same for the (K, 3) row forms. Kills xǁHubFrameǁaxial__mutmut_3, 5-8 and
    xǁHubFrameǁaxial_rows__mutmut_2-4.
    """
    w, r = RNG.normal(size=(2, 3))
    assert np.allclose(np.cross(frame.axial(w), frame.polar(r)), frame.polar(np.cross(w, r)),
                       atol=EXACT * 10)
    W, R = RNG.normal(size=(2, 5, 3))
    assert np.allclose(np.cross(frame.axial_rows(W), frame.polar_rows(R)),
                       frame.polar_rows(np.cross(W, R)), atol=EXACT * 10)
    assert np.allclose(frame.axial_rows(W), np.array([frame.axial(x) for x in W]), atol=EXACT)


@pytest.mark.parametrize("frame", _frames(), ids=["ccw", "cw", "ccw-untilted", "cw-untilted"])
def test_published_moment_is_r_cross_f_of_published_vectors(frame):
    """Check that the published moment is r × F of the published vectors.

    A moment is r × F in any right-handed frame: for a force F at a point r, both in
    computational hub-body axes, moment_out(r × F) == force_out(r) × force_out(F) (the published
    hub frame is right-handed: x forward, y left, z up). Kills xǁHubFrameǁmoment_out__mutmut_2-4,
    6, 8 and xǁHubFrameǁforce_out__mutmut_2, 4 (a sign or mirror lost in either).
    """
    r, f = RNG.normal(size=(2, 3))
    assert np.allclose(frame.moment_out(np.cross(r, f)),
                       np.cross(frame.force_out(r), frame.force_out(f)), atol=EXACT * 10)


def test_published_frame_is_the_base_frame_at_zero_tilt():
    """Check that the published frame is the base frame at zero tilt.

    Hand values: with no shaft tilt the published hub frame (x fwd, y left, z up) is the base
    frame FLU itself, so a force or moment given in FLU and taken through the computational
    frame comes back unchanged, for either sense of rotation; and the ccw computational frame
    is FRD: force_out((1, 2, 3)) = (1, −2, −3). Kills the force_out/moment_out mirror mutants
    and the HubFrame.__init__ mutants that drop FLU_TO_FRD or the mirror.
    """
    v = np.array([1.0, 2.0, 3.0])
    for cw in (False, True):
        fr = HubFrame(0.0, 0.0, cw)
        assert np.allclose(fr.force_out(fr.polar(v)), v, atol=EXACT)
        assert np.allclose(fr.moment_out(fr.axial(v)), v, atol=EXACT)
    ccw, cw = HubFrame(0.0, 0.0, False), HubFrame(0.0, 0.0, True)
    assert np.allclose(ccw.force_out(v), [1, -2, -3], atol=0)
    assert np.allclose(ccw.polar(v), FLU_TO_FRD @ v, atol=0)
    assert np.allclose(cw.polar(v), [1.0, 2.0, -3.0], atol=0)        # FRD, then y -> -y
    assert np.allclose(cw.axial(v), [-1.0, -2.0, 3.0], atol=0)       # -(M FRD v)


def test_lateral_cyclic_changes_sign_only_for_the_mirrored_rotor():
    """Check that the lateral cyclic changes sign only for the mirrored rotor.

    In the mirror y -> −y the azimuth runs the other way, so the cos ψ coefficient A1s of
    a disc tilt that is the same in the aircraft changes sign (docs/equations.md, frames
    docstring): a cw rotor computes with −A1s, a ccw rotor with A1s. Kills
    xǁHubFrameǁlateral_cyclic__mutmut_1, 3.
    """
    assert HubFrame(0.1, 0.0, False).lateral_cyclic(0.03) == 0.03
    assert HubFrame(0.1, 0.0, True).lateral_cyclic(0.03) == -0.03


def test_specific_force_moved_to_the_cg_by_rigid_body_kinematics():
    """Check that the specific force is moved to the c.g. by rigid-body kinematics.

    Hand computation: an IMU 1 m ahead of the c.g. of a body yawing at ω = 2 rad/s with
    ω̇ = 3 rad/s² feels, besides the c.g.'s specific force, the centripetal ω² r = 4 m/s² toward
    the axis (−x) and the tangential ω̇ r = 3 m/s² along +y; moving it to the c.g. removes them:
    f_cg = f_imu − (−4, 3, 0). Off-axis r and a general ω checked against a = ω̇×r + ω×(ω×r)
    written out per component; rows (K, 3) the same; r = 0 returns f exactly.
    Kills x_specific_force_at_cg__mutmut_3, 5-15.
    """
    f = np.array([0.5, -0.2, -9.8])
    got = specific_force_at_cg(f, np.array([0, 0, 2.0]), np.array([0, 0, 3.0]),
                               np.array([1.0, 0, 0]))
    assert np.allclose(got, f - np.array([-4.0, 3.0, 0.0]), atol=1e-14)
    w, wd, r = np.array([0.3, -0.5, 0.7]), np.array([1.1, 0.4, -0.9]), np.array([0.8, -0.3, 0.25])
    def cross(a, b):   # written out, not np.cross (which the product uses)
        return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                         a[0] * b[1] - a[1] * b[0]])

    cen, tan = cross(w, cross(w, r)), cross(wd, r)
    assert np.allclose(specific_force_at_cg(f, w, wd, r), f - tan - cen, atol=1e-14)
    F = np.tile(f, (4, 1))
    W, WD = np.tile(w, (4, 1)), np.tile(wd, (4, 1))
    assert np.allclose(specific_force_at_cg(F, W, WD, r), np.tile(f - tan - cen, (4, 1)),
                       atol=1e-14)
    assert np.array_equal(specific_force_at_cg(f, w, wd, np.zeros(3)), f)


# ---------------------------------------------------------------------------------------------
# the parameter path: rotor_dynamics/config.py
# ---------------------------------------------------------------------------------------------
def test_config_dir_is_the_ament_share_directory_when_indexed(tmp_path, monkeypatch):
    """Check that config_dir is the ament share directory when indexed.

    In a ROS install the shipped configs are found through the ament resource index: a prefix
    with share/ament_index/resource_index/packages/rotor_dynamics and share/rotor_dynamics/config
    (the layout colcon installs, see test_colcon.py) on AMENT_PREFIX_PATH must be where
    config_dir() points, and a shipped name resolves there. Without the index it is the source
    tree's config/. Kills x_config_dir__mutmut_1-5 (the share path mutated; in a venv without the
    index every one of them fell through to the source tree unnoticed).
    """
    from rotor_dynamics.config import config_dir, resolve_config

    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    source = config_dir()
    assert source == Path(__file__).resolve().parent.parent / "config"
    (tmp_path / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (tmp_path / "share" / "ament_index" / "resource_index" / "packages" / "rotor_dynamics").touch()
    share = tmp_path / "share" / "rotor_dynamics" / "config"
    share.mkdir(parents=True)
    (share / "only_here.yaml").write_text("/**:\n  ros__parameters:\n    num_blades: 3\n")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    assert config_dir() == share
    assert resolve_config("only_here") == share / "only_here.yaml"
    assert resolve_config("only_here.yaml") == share / "only_here.yaml"
    monkeypatch.delenv("AMENT_PREFIX_PATH")
    assert config_dir() == source


def test_parameter_file_sections_apply_by_node_name(tmp_path):
    """Check that parameter file sections apply by node name.

    ROS 2 parameter-file rules as rcl applies them (DESIGN §6a; test_config.py holds the full
    key table against rclpy itself): in the root namespace `/**` applies, a section of another
    node or of another namespace (`/ns/rotor_dynamics`) does not; later sections override
    earlier ones; in namespace `ns` its own section applies too; a file with no applying
    section, a section without ros__parameters, or a non-mapping file is refused with the file
    named. Kills the key-matching and error-path mutants of read_parameter_file.
    """
    from rotor_dynamics.config import read_parameter_file
    from rotor_dynamics.core.schema import ParameterError

    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    radius: 5.0\n    chord: 0.3\n"
                 "other_node:\n  ros__parameters:\n    chord: 9.0\n"
                 "/ns/rotor_dynamics:\n  ros__parameters:\n    chord: 0.4\n")
    assert read_parameter_file(f) == {"radius": 5.0, "chord": 0.3}
    assert read_parameter_file(f, namespace="ns") == {"radius": 5.0, "chord": 0.4}
    assert read_parameter_file(f, "other_node") == {"radius": 5.0, "chord": 9.0}
    for key in ("rotor_dynamics", "/rotor_dynamics", "/**/rotor_dynamics", "/*", "/**"):
        f.write_text(f"{key}:\n  ros__parameters:\n    radius: 6.0\n")
        assert read_parameter_file(f) == {"radius": 6.0}, key
    f.write_text("/a/b/rotor_dynamics:\n  ros__parameters:\n    radius: 6.0\n")
    assert read_parameter_file(f, namespace="/a/b") == {"radius": 6.0}
    bad = {"elsewhere:\n  ros__parameters:\n    radius: 6.0\n":
           "no section applies to node /rotor_dynamics",
           "/a/**:\n  ros__parameters:\n    radius: 6.0\n":
           "no section applies to node /rotor_dynamics",
           "/**:\n  radius: 6.0\n": "'/**' has no ros__parameters",
           "- 1\n- 2\n": "expected a mapping of node names",
           "a: [1,\n": "is not valid YAML"}
    for text, fragment in bad.items():
        f.write_text(text)
        with pytest.raises(ParameterError) as exc:
            read_parameter_file(f)
        assert fragment in str(exc.value) and str(f) in str(exc.value), (text, str(exc.value))
    with pytest.raises(ParameterError, match="cannot read parameter file"):
        read_parameter_file(tmp_path / "absent.yaml")


def test_load_parameters_layers_defaults_files_and_overrides(tmp_path):
    """Check that load_parameters layers defaults, files and overrides.

    Defaults, then each file in order, then the overrides (the node's and the evaluator's
    documented precedence): a value set in two files takes the later one, an override beats
    both, an unset parameter keeps its schema default, and the result is validated.
    """
    from rotor_dynamics.config import load_parameters
    from rotor_dynamics.core.schema import BY_NAME, ParameterError

    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    a.write_text("/**:\n  ros__parameters:\n    radius: 5.0\n    chord: 0.3\n")
    b.write_text("/**:\n  ros__parameters:\n    chord: 0.35\n")
    p = load_parameters([a, b], {"num_blades": 3})
    assert (p["radius"], p["chord"], p["num_blades"]) == (5.0, 0.35, 3)
    assert p["lag_damper"] == BY_NAME["lag_damper"].default
    assert load_parameters([b, a])["chord"] == 0.3
    assert load_parameters([a], {"chord": 0.5})["chord"] == 0.5
    with pytest.raises(ParameterError):
        load_parameters([a], {"radius": -1.0})


# ---------------------------------------------------------------------------------------------
# the parameter path: rotor_dynamics/core/schema.py (the rules the README's table states)
# ---------------------------------------------------------------------------------------------
def _refused(values, *fragments):
    from rotor_dynamics.core.schema import ParameterError, validate

    with pytest.raises(ParameterError) as exc:
        validate(values)
    for fragment in fragments:
        assert fragment in str(exc.value), (values, str(exc.value))


def test_schema_range_bounds_open_and_closed():
    """Check the schema range bounds, open and closed.

    The README's `allowed` column: radius > 0 (open), hinge_offset >= 0 (closed),
    tip_loss_factor in (0, 1], num_blades in [1, 12], publish_rate in (0, 1000]. Each bound
    itself and one ulp beyond it, accepted or refused as written; a refusal names the parameter
    and the range. Kills Param.check's comparison and open/closed mutants.
    """
    from rotor_dynamics.core.schema import validate

    up, down = (lambda x: math.nextafter(x, math.inf)), (lambda x: math.nextafter(x, -math.inf))
    assert validate({"hinge_offset": 0.0})["hinge_offset"] == 0.0
    assert validate({"tip_loss_factor": 1.0})["tip_loss_factor"] == 1.0
    assert validate({"tip_loss_factor": up(0.0), "root_cutout": 0.0})["tip_loss_factor"] > 0.0
    assert validate({"num_blades": 1})["num_blades"] == 1
    assert validate({"num_blades": 12})["num_blades"] == 12
    assert validate({"publish_rate": 1000.0})["publish_rate"] == 1000.0
    assert validate({"radius": 20.0, "root_cutout": 0.0})["root_cutout"] == 0.0
    _refused({"radius": 0.0}, "radius", "outside the allowed range > 0 m")
    _refused({"hinge_offset": down(0.0)}, "hinge_offset", ">= 0")
    _refused({"tip_loss_factor": 0.0}, "tip_loss_factor", "(0, 1]")
    _refused({"tip_loss_factor": up(1.0)}, "tip_loss_factor", "(0, 1]")
    _refused({"num_blades": 0}, "num_blades", "[1, 12]")
    _refused({"num_blades": 13}, "num_blades", "[1, 12]")
    _refused({"publish_rate": up(1000.0)}, "publish_rate", "(0, 1000]")
    _refused({"radius": math.inf}, "radius", "not finite")
    _refused({"chord": math.nan}, "chord", "not finite")


def test_schema_types_are_coerced_or_refused():
    """Check that schema types are coerced or refused.

    ROS parameter types: a double takes an int (as float) but not a bool or a string; an
    integer takes an integral float but not 4.5 or a bool; a bool only true/false; a string
    only a str; a double array any iterable of numbers but not a string or a bool element; a
    fixed length is enforced; choices are enforced. Kills _coerce's and Param.check's mutants.
    """
    from rotor_dynamics.core.schema import validate

    p = validate({"radius": 9, "num_blades": 5.0, "drag_coefficients": (0, 0.0, 1),
                  "imu_includes_gravity": False, "rotation_direction": "cw"})
    assert p["radius"] == 9.0 and type(p["radius"]) is float
    assert p["num_blades"] == 5 and type(p["num_blades"]) is int
    assert p["drag_coefficients"] == [0.0, 0.0, 1.0]
    assert all(type(x) is float for x in p["drag_coefficients"])
    assert p["imu_includes_gravity"] is False and p["rotation_direction"] == "cw"
    _refused({"radius": True}, "radius", "expected a number")
    _refused({"radius": "8"}, "radius", "expected a number")
    _refused({"num_blades": 4.5}, "num_blades", "expected an integer")
    _refused({"num_blades": True}, "num_blades", "expected an integer")
    _refused({"imu_includes_gravity": 1}, "imu_includes_gravity", "expected true or false")
    _refused({"hinge_sequence": 3}, "hinge_sequence", "expected a string")
    _refused({"hinge_sequence": "PLF"}, "hinge_sequence", "one of LFP, FPL, FLP")
    _refused({"drag_coefficients": "0.1"}, "drag_coefficients", "expected a list of numbers")
    _refused({"drag_coefficients": [0.1, True, 0.0]}, "drag_coefficients", "element True")
    _refused({"drag_coefficients": [0.1, 0.2]}, "drag_coefficients", "expected 3 values, got 2")
    _refused({"hub_position": [0.0, 0.0, math.nan]}, "hub_position", "not finite")
    _refused({"no_such_parameter": 1.0}, "unknown parameter 'no_such_parameter'")


def test_schema_rules_between_parameters():
    """Check the schema rules between parameters.

    check_consistency: the hinges lie inside the blade (e + Δe < R), the lifting surface
    begins inside the tip-loss radius (r_c < B R), a table has equal lengths, at least two
    points and strictly increasing radii, a mass table is >= 0 and overlaps [e, R]. The limit
    cases themselves are refused (strict inequalities) and just inside is accepted.
    """
    from rotor_dynamics.core.schema import validate

    base = {"radius": 8.0, "hinge_offset": 0.3, "hinge_separation": 0.2, "root_cutout": 1.0,
            "tip_loss_factor": 0.97}
    assert validate(dict(base, hinge_offset=7.7, hinge_separation=0.29))["hinge_offset"] == 7.7
    _refused(dict(base, hinge_offset=7.8, hinge_separation=0.2), "hinge_offset + hinge_separation",
             "must be less than radius (8 m)")
    _refused(dict(base, root_cutout=8.0 * 0.97), "root_cutout", "tip_loss_factor*radius")
    assert validate(dict(base, root_cutout=7.7))["root_cutout"] == 7.7
    _refused(dict(base, twist_radii=[0.0, 8.0], twist_angles=[0.0]), "same length (2 != 1)")
    _refused(dict(base, twist_radii=[1.0], twist_angles=[0.0]), "at least two points")
    _refused(dict(base, twist_radii=[1.0, 1.0], twist_angles=[0.0, 0.1]), "strictly increasing")
    twist = validate(dict(base, twist_radii=[1.0, 2.0], twist_angles=[0.0, 0.1]))
    assert twist["twist_radii"] == [1.0, 2.0]
    table = dict(base, mass_radii=[0.3, 8.0], mass_per_length=[10.0, 10.0])
    assert validate(table)["mass_per_length"] == [10.0, 10.0]
    _refused(dict(table, mass_per_length=[10.0, -0.1]), "mass_per_length", ">= 0")
    _refused(dict(table, mass_radii=[0.1, 0.3]), "mass_radii", "overlap the blade span")
    _refused(dict(table, mass_radii=[8.0, 9.0]), "mass_radii", "overlap the blade span")


def test_schema_validate_updates_a_base_without_touching_it():
    """Check that validate updates a base without touching it.

    validate(values, base): the base (a running node's parameters) updated by the changed
    values only, the base itself unchanged, and defaults() returns fresh lists each call (a
    caller appending to one must not change the schema's default). Kills defaults__mutmut_1.
    """
    from rotor_dynamics.core.schema import BY_NAME, defaults, validate

    base = validate({"radius": 7.0})
    before = dict(base)
    out = validate({"chord": 0.4}, base)
    assert out["radius"] == 7.0 and out["chord"] == 0.4 and base == before
    d = defaults()
    d["drag_coefficients"].append(1.0)
    assert len(BY_NAME["drag_coefficients"].default) == 3       # the schema's own list untouched
    assert len(defaults()["drag_coefficients"]) == 3
    assert defaults()["drag_coefficients"] is not defaults()["drag_coefficients"]


def test_schema_messages_name_the_rule_exactly():
    """Check that the schema messages name the rule exactly.

    The refusal texts the node returns over the parameter service and the evaluator prints:
    checked whole, so the numbers in them are the ones the rule compares (e + Δe = 8 m,
    B R = 7.76 m), there is no stray blank where a unit is empty, and a string given for an
    array is reported as such, not by its first character. Kills Param.check__mutmut_33, 41
    (rstrip -> lstrip), check_consistency__mutmut_11, 25, 56, _coerce__mutmut_31.
    """
    from rotor_dynamics.core.schema import ParameterError, validate

    def message(values):
        with pytest.raises(ParameterError) as exc:
            validate(values)
        return str(exc.value)

    assert message({"tip_loss_factor": 0.0}) == (
        "tip_loss_factor: 0.0 is outside the allowed range (0, 1]")
    assert message({"tip_loss_factor": 1.5}) == (
        "tip_loss_factor: 1.5 is outside the allowed range (0, 1]")
    assert message({"radius": 8.0, "hinge_offset": 7.8, "hinge_separation": 0.2}) == (
        "hinge_offset + hinge_separation (8 m) must be less than radius (8 m)")
    assert message({"radius": 8.0, "tip_loss_factor": 0.97, "root_cutout": 7.9}) == (
        "root_cutout (7.9 m) must be less than tip_loss_factor*radius (7.76 m)")
    assert message({"radius": 8.0, "hinge_offset": 0.3, "mass_radii": [0.3, 8.0],
                    "mass_per_length": [1.0, -1.0]}) == "mass_per_length: values must be >= 0 kg/m"
    assert message({"drag_coefficients": "0.1"}) == (
        "drag_coefficients: expected a list of numbers, got '0.1'")
    assert message({"drag_coefficients": 5.0}) == (
        "drag_coefficients: expected a list of numbers, got 5.0")


def test_schema_mass_table_limits():
    """Check the schema mass table limits.

    A mass per length of exactly 0 or below 1 kg/m is allowed (">= 0": a bare spar or a
    gap), and a table may start inboard of the hinge as long as its last point is outboard
    (three points, the second still inboard). Kills check_consistency__mutmut_51, 52, 64.
    """
    from rotor_dynamics.core.schema import validate

    base = {"radius": 8.0, "hinge_offset": 0.3}
    assert validate(dict(base, mass_radii=[0.3, 8.0], mass_per_length=[0.0, 0.5]))
    assert validate(dict(base, mass_radii=[0.1, 0.2, 8.0], mass_per_length=[5.0, 5.0, 5.0]))


def test_param_rules_for_bounds_the_shipped_table_does_not_use():
    """Check the Param rules for bounds the shipped table does not use.

    Param's documented contract (min_open/max_open: the bound itself is refused) and its
    range text, for the forms SCHEMA has no parameter of today: an open maximum, a lone
    maximum (open or closed), and a lone open minimum. Kills range_text__mutmut_15, 17, 27, 30,
    32, 43-47 and check__mutmut_39, which no shipped parameter can reach.
    """
    from rotor_dynamics.core.schema import Param, ParameterError

    both = Param("x", "double", 0.5, "m", "", min=0.0, max=1.0, max_open=True)
    assert both.range_text() == "[0, 1)"
    assert both.check(0.999) == 0.999 and both.check(0.0) == 0.0
    with pytest.raises(ParameterError, match=r"x: 1.0 is outside the allowed range \[0, 1\) m$"):
        both.check(1.0)
    assert Param("y", "double", 0.5, "", "", max=2.0).range_text() == "<= 2"
    assert Param("y", "double", 0.5, "", "", max=2.0, max_open=True).range_text() == "< 2"
    assert Param("y", "double", 0.5, "", "", min=-1.0, min_open=True).range_text() == "> -1"
    lone = Param("y", "integer", 1, "", "", max=2, max_open=True)
    assert lone.check(1) == 1
    with pytest.raises(ParameterError, match="< 2"):
        lone.check(2)


# ---------------------------------------------------------------------------------------------
# the numpy reference path: rotor_dynamics/core/inflow.py
# ---------------------------------------------------------------------------------------------
def test_inflow_steady_states_are_glauert_and_the_pitt_peters_gradient():
    """Check that the steady inflow states are Glauert's and the Pitt-Peters gradient.

    Momentum theory: in hover λ0 = √(C_T/2); in forward flight Glauert's
    λ0 = C_T/(2√(μ² + λ²)) and the Pitt-Peters gradient λc = (15π/32) tan(χ/2) λ0, λs = 0, with
    χ = atan(μ/λ). At those states the Pitt-Peters and uniform rates vanish (round-off: 1e-13 of
    Ω C_T/M), and steady_uniform returns that λ0 to 1e-15. Kills the gain_matrix, flow_parameters,
    inflow_rates and steady_uniform mutants that change any steady value.
    """
    from rotor_dynamics.core.inflow import inflow_rates, steady_uniform

    omega, ct = 27.0, 0.0065
    lam0 = math.sqrt(ct / 2)
    assert abs(steady_uniform(ct, 0.0, 0.0) - lam0) < 1e-15
    for model in ("uniform", "pitt_peters"):
        rates = inflow_rates(model, np.array([lam0, 0.0, 0.0]), np.array([ct, 0.0, 0.0]), 0.0, 0.0,
                             omega)
        assert np.all(np.abs(rates) < 1e-13 * omega * ct), (model, rates)
    for mu, lam_f in ((0.1, 0.0), (0.25, 0.01), (0.35, -0.005)):
        lam0 = steady_uniform(ct, mu, lam_f)
        lam = lam0 + lam_f
        assert abs(2 * lam0 * math.hypot(mu, lam) - ct) < 1e-15
        lam_c = 15 * math.pi / 32 * math.tan(0.5 * math.atan2(mu, lam)) * lam0
        rates = inflow_rates("pitt_peters", np.array([lam0, 0.0, lam_c]), np.array([ct, 0, 0]), mu,
                             lam_f, omega)
        assert np.all(np.abs(rates) < 1e-12 * omega * ct), (mu, rates)
        uni = inflow_rates("uniform", np.array([lam0, 0.3, -0.2]), np.array([ct, 1.0, 1.0]), mu,
                           lam_f, omega)
        assert abs(uni[0]) < 1e-12 * omega * ct and uni[1] == 0.0 and uni[2] == 0.0
    assert steady_uniform(0.0, 0.2, 0.01) == 0.0
    assert np.array_equal(inflow_rates("prescribed", np.ones(3), np.ones(3), 0.2, 0.0, omega),
                          np.zeros(3))


def test_inflow_time_constants_are_the_apparent_masses_of_a_disc():
    """Check that the inflow time constants are the apparent masses of a disc.

    The apparent mass of an impermeable disc is (8/3) ρ R³ and its apparent moment of inertia
    (16/45) ρ R⁵ (Tuckerman; Pitt & Peters 1981), i.e. 8/(3π) and 16/(45π) in the units of
    ρπR³ and ρπR⁵. Linearized about hover (λ0 = √(C_T/2), mass-flow parameter V = 2λ0 for λ0,
    V_m = 2λ0 for the harmonics) the decay rates are ∂λ̇0/∂λ0 = −Ω 4 λ0/(8/(3π)) (L11 = 1/2)
    and ∂λ̇s/∂λs = ∂λ̇c/∂λc = −Ω 2λ0 (1/2)/(16/(45π)) (L22 = L33 = 2), by central differences
    (step 1e-7: truncation O(h²) ~ 1e-14, well inside 1e-6 relative). The uniform model has
    the same λ0 rate. Kills the APPARENT_MASS and gain mutants (the issue's 1.5× apparent
    mass included) and the V_T/V_m mutants of flow_parameters.
    """
    from rotor_dynamics.core.inflow import inflow_rates

    omega, ct = 27.0, 0.0065
    lam0 = math.sqrt(ct / 2)
    want = [-omega * 4 * lam0 / (8 / (3 * math.pi)), -omega * lam0 / (16 / (45 * math.pi)),
            -omega * lam0 / (16 / (45 * math.pi))]
    h = 1e-7
    for model, rows in (("pitt_peters", range(3)), ("uniform", range(1))):
        for k in rows:
            lo, hi = np.array([lam0, 0.0, 0.0]), np.array([lam0, 0.0, 0.0])
            lo[k] -= h
            hi[k] += h
            c = np.array([ct, 0.0, 0.0])
            d = (inflow_rates(model, hi, c, 0.0, 0.0, omega)[k]
                 - inflow_rates(model, lo, c, 0.0, 0.0, omega)[k]) / (2 * h)
            assert abs(d - want[k]) < 1e-6 * abs(want[k]), (model, k, d, want[k])


def test_flow_parameters_by_hand():
    """Check the flow parameters by hand.

    V_T = √(μ² + λ²), V_m = (μ² + λ(λ + λ0))/V_T, χ = atan(μ/λ) with λ = λ0 + λ_f, by hand
    at μ = 0.3, λ0 = 0.04, λ_f = 0.0 (λ = 0.04: V_T = √0.0916); χ = atan(μ/|λ|) for a flow
    up through the disc too, and the floor MIN_FLOW = 1e-4 for V_T and V_m at rest. Kills
    flow_parameters' mutants.
    """
    from rotor_dynamics.core.inflow import MIN_FLOW, flow_parameters

    vt, vm, chi = flow_parameters(np.array([0.04, 0, 0]), 0.3, 0.0)
    assert abs(vt - math.sqrt(0.0916)) < 1e-15
    assert abs(vm - (0.09 + 0.04 * 0.08) / math.sqrt(0.0916)) < 1e-15
    assert abs(chi - math.atan(0.3 / 0.04)) < 1e-15
    vt, vm, chi = flow_parameters(np.array([0.02, 0, 0]), 0.1, 0.03)
    assert abs(vm - (0.01 + 0.05 * 0.07) / math.hypot(0.1, 0.05)) < 1e-15
    # a flow up through the disc (λ < 0): the wake's own skew atan(μ/|λ|), not 90° (descent
    # inflow, docs/equations.md); at rest the floor MIN_FLOW and an axial wake
    assert flow_parameters(np.array([0.01, 0, 0]), 0.2, -0.02)[2] == math.atan(0.2 / 0.01)
    assert flow_parameters(np.array([0.0, 0, 0]), 0.0, 0.0) == (MIN_FLOW, MIN_FLOW, 0.0)


def test_config_dir_of_a_plain_pip_install(tmp_path, monkeypatch):
    """Check config_dir of a plain pip install.

    Without an ament index and without a source tree next to the package (a wheel installed
    by pip), the configs are where setup.py's data_files put them: <prefix>/share/rotor_dynamics/
    config. Kills x_config_dir__mutmut_14-23 (that path mutated).
    """
    import sys

    import rotor_dynamics.config as cfg

    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    monkeypatch.setattr(cfg, "__file__", str(tmp_path / "site" / "rotor_dynamics" / "config.py"))
    assert cfg.config_dir() == Path(sys.prefix) / "share" / "rotor_dynamics" / "config"


def test_parameter_file_errors_quote_the_yaml_reason_and_node_names_pass_through(tmp_path):
    """Check that parameter file errors quote the YAML reason and node names pass through.

    A YAML syntax error is reported with the parser's own first line (what yaml.safe_load
    raises for the same text), and load_parameters reads each file's section for the node name
    it is given. Kills read_parameter_file__mutmut_7, 8 and load_parameters__mutmut_6.
    """
    import yaml

    from rotor_dynamics.config import load_parameters, read_parameter_file
    from rotor_dynamics.core.schema import ParameterError

    f = tmp_path / "bad.yaml"
    f.write_text("a: [1,\n")
    with pytest.raises(yaml.YAMLError) as want:
        yaml.safe_load(f.read_text())
    with pytest.raises(ParameterError) as got:
        read_parameter_file(f)
    assert str(got.value) == (f"parameter file {f} is not valid YAML: "
                              f"{str(want.value).splitlines()[0]}")
    g = tmp_path / "other.yaml"
    g.write_text("other_node:\n  ros__parameters:\n    chord: 0.45\n")
    assert load_parameters([g], node_name="other_node")["chord"] == 0.45


def test_steady_uniform_is_a_newton_iteration_from_the_hover_value():
    """Check that steady uniform inflow is a Newton iteration from the hover value.

    Newton's method converges quadratically near a simple root: the relative error e_k after
    k steps obeys e_{k+1} <= K e_k² (here K < 2, from |f''/2f'| λ0 of f = 2λ0√(μ² + λ²) − C_T),
    so from the hover momentum start √(C_T/2) (4.3 times the answer at μ = 0.3, within 10 %
    elsewhere here) 5 steps reach round-off (2e-15). Zero thrust is zero induced flow from the
    first step. A wrong derivative converges only linearly and a wrong start needs more steps.
    Kills steady_uniform__mutmut_6, 8, 9, 25, 26, 29 (start and derivative mutants, which still
    converge to the same root in 100 steps).
    """
    from rotor_dynamics.core.inflow import steady_uniform

    ct = 0.0065
    for mu, lam_f in ((0.0, 0.01), (0.3, 0.02), (0.1, 0.0), (0.0, -0.02)):
        root = steady_uniform(ct, mu, lam_f)
        err = [abs(steady_uniform(ct, mu, lam_f, iterations=k) - root) / root
               for k in range(6)]
        assert err[5] <= 2e-15, (mu, lam_f, err)
        for a, b in zip(err, err[1:]):
            if a > 1e-7:
                assert b <= 2 * a * a, (mu, lam_f, err)
    assert steady_uniform(0.0, 0.2, 0.01, iterations=1) == 0.0


# ---------------------------------------------------------------------------------------------
# the numpy reference path: rotor_dynamics/core/airfoil.py
# ---------------------------------------------------------------------------------------------
def test_builtin_airfoil_regimes_by_hand():
    """Check the built-in airfoil regimes by hand.

    The documented model, by hand (a = 5.73, d = (0.008, 0.01, 0.4)): attached flow
    |α| <= 12°: c_l = a α, c_d = d0 + d1 α + d2 α²; reverse flow within 8° of ±180° with
    ᾱ = α ∓ π: c_l = (a/2) ᾱ, c_d = d0 − d1 ᾱ + d2 ᾱ²; flat plate beyond both blends
    (here 45° and 90°): c_l = sin 2α, c_d = d0 + 2 sin²α; half way through a blend (14°,
    t = 1/2, S(1/2) = 1/2) the mean of the two. Angles are wrapped: α + 2π is α. Kills the
    BuiltinAirfoil.coefficients, _attached_weight and wrap mutants that change a regime.
    """
    from rotor_dynamics.core.airfoil import BuiltinAirfoil, wrap

    a, d0, d1, d2 = 5.73, 0.008, 0.01, 0.4
    af = BuiltinAirfoil(a, (d0, d1, d2))
    r = math.radians
    for al in (0.0, r(5.0), -r(11.9), r(12.0)):
        cl, cd = af.coefficients(np.array([al, al + 2 * math.pi]))
        assert np.allclose(cl, a * al, atol=1e-12), al
        assert np.allclose(cd, d0 + d1 * al + d2 * al * al, atol=1e-12), al
    for bar in (r(3.0), -r(7.9), r(8.0)):
        al = bar + math.pi if bar < 0 else bar - math.pi
        cl, cd = af.coefficients(np.array([al]))
        assert abs(cl[0] - 0.5 * a * bar) < 1e-12
        assert abs(cd[0] - (d0 - d1 * bar + d2 * bar * bar)) < 1e-12
    for al in (r(45.0), r(90.0), -r(120.0)):
        cl, cd = af.coefficients(np.array([al]))
        assert abs(cl[0] - math.sin(2 * al)) < 1e-12
        assert abs(cd[0] - (d0 + 2 * math.sin(al) ** 2)) < 1e-12
    al = r(14.0)
    cl, cd = af.coefficients(np.array([al]))
    assert abs(cl[0] - 0.5 * (a * al + math.sin(2 * al))) < 1e-12
    assert abs(cd[0] - 0.5 * (d0 + d1 * al + d2 * al * al + d0 + 2 * math.sin(al) ** 2)) < 1e-12
    assert np.allclose(wrap(np.array([math.pi, -math.pi, 3 * math.pi / 2, 0.1])),
                       [-math.pi, -math.pi, -math.pi / 2, 0.1], atol=1e-15)


def _table(tmp_path, text, name="t.csv"):
    f = tmp_path / name
    f.write_text(text)
    return f


def test_table_airfoil_interpolates_bilinearly_and_clamps_mach(tmp_path):
    """Check that TableAirfoil interpolates bilinearly and clamps Mach.

    A table with c_l = α_deg/100 + M, c_d = 0.01 + α_deg²/1e4 at M = 0.2 and 0.6 on a 10°
    grid over ±180°: bilinear interpolation is exact for c_l (linear in both) and, for c_d, is
    the chord between the grid points (at 5°: 0.01 + (0 + 100)/2/1e4). Mach outside the table
    is clamped to its ends; without Mach the first Mach is used; a header may say `m` and carry
    extra columns; comment lines, indented or not, are skipped. Kills the TableAirfoil mutants
    of parsing (__init____mutmut_10: an indented comment), sorting and interpolation.
    """
    from rotor_dynamics.core.airfoil import TableAirfoil

    rows = ["# comment", "  # an indented comment", "Alpha_deg, M, CL, CD, cm"]
    for m in (0.6, 0.2):                                  # deliberately not sorted
        for ad in range(180, -190, -10):
            rows.append(f"{ad},{m},{ad / 100 + m},{0.01 + ad * ad / 1e4},0")
    af = TableAirfoil(_table(tmp_path, "\n".join(rows) + "\n"))
    al = np.radians([5.0, -37.0, 170.0, 12.0])
    for mach, m_eff in ((0.4, 0.4), (0.2, 0.2), (1.5, 0.6), (0.0, 0.2)):
        cl, cd = af.coefficients(al, np.full(4, mach))
        assert np.allclose(cl, np.degrees(al) / 100 + m_eff, atol=1e-12), mach
        assert abs(cd[0] - (0.01 + 100 / 2 / 1e4)) < 1e-12
    cl, _ = af.coefficients(al)
    assert np.allclose(cl, np.degrees(al) / 100 + 0.2, atol=1e-12)
    cl, _ = af.coefficients(np.radians([185.0]), np.array([0.2]))   # periodic: 185° is −175°
    assert abs(cl[0] - (-1.75 + 0.2)) < 1e-12


@pytest.mark.parametrize("text, fragment", [
    ("alpha_deg,cl,cd\n", "has no data rows"),
    ("alpha,lift,cd\n-180,0,0\n180,0,0\n", "needs columns alpha_deg, cl, cd"),
    ("cl,cd\n0,0\n1,1\n", "needs columns alpha_deg, cl, cd"),
    ("alpha_deg,cl,cd\n-180,0,x\n180,0,0\n", "non-numeric or short row"),
    ("alpha_deg,cl,cd\n-180,0\n180,0,0\n", "non-numeric or short row"),
    ("alpha_deg,cl,cd\n-180,0,nan\n180,0,0\n", "non-finite values"),
    ("alpha_deg,cl,cd\n-90,0,0\n180,0,0\n", "alpha must cover -180..180 deg (got -90..180)"),
    ("alpha_deg,cl,cd\n-180,0,0\n0,0,0\n90,0,0\n", "must cover -180..180 deg (got -180..90)"),
    ("alpha_deg,cl,cd\n-150,0,0\n0,0,0\n180,0,0\n", "(got -150..180)"),
    ("alpha_deg,cl,cd\n-180,0,0\n0,0,0\n150,0,0\n", "(got -180..150)"),
    ("alpha,lift,cd\n-180,0,0\n180,0,0\n", "got ['alpha', 'lift', 'cd']"),
    ("alpha_deg,mach,cl,cd\n-180,0.1,0,0\n-180,0.1,0,0\n180,0.1,0,0\n-180,0.5,0,0\n0,0.5,0,0\n"
     "180,0.5,0,0\n", "every Mach number needs the same alpha grid"),
    ("alpha_deg,mach,cl,cd\n-180,0.1,0,0\n180,0.1,0,0\n-180,0.5,0,0\n0,0.5,0,0\n180,0.5,0,0\n",
     "every Mach number needs the same alpha grid"),
])
def test_table_airfoil_refuses_bad_tables_with_the_reason(tmp_path, text, fragment):
    """Check that TableAirfoil refuses bad tables with the reason.

    Every refusal of a bad table names the file and the reason (the node and the evaluator
    show it as is): the header it got, the α range it got (a grid must reach ±180° to within
    1e-9 rad, so −150° or 150° is refused), and a repeated α row at one Mach number. Kills the
    TableAirfoil.__init__ error-path mutants (36, 82, 106, 111, 114 among them).
    """
    from rotor_dynamics.core.airfoil import TableAirfoil

    f = _table(tmp_path, text)
    with pytest.raises(ValueError) as exc:
        TableAirfoil(f)
    assert str(exc.value).startswith("airfoil_table: ") and fragment in str(exc.value)
    assert str(f) in str(exc.value)


def test_airfoil_table_paths(tmp_path):
    """Check the airfoil table paths.

    A table given by a path is read from it; a bare name is the shipped table under
    rotor_dynamics/data; an unreadable file is refused with the OS reason. Kills
    resolve_data_path's and make_airfoil's mutants.
    """
    from rotor_dynamics.core.airfoil import BuiltinAirfoil, TableAirfoil, make_airfoil, \
        resolve_data_path

    data = Path(__file__).resolve().parent.parent / "rotor_dynamics" / "data"
    shipped = data / "naca0012_tn3361.csv"
    assert resolve_data_path("naca0012_tn3361.csv") == shipped
    assert resolve_data_path(str(shipped)) == shipped
    assert resolve_data_path("absent.csv") == Path("absent.csv")
    from rotor_dynamics.core.schema import defaults

    assert isinstance(make_airfoil({**defaults(), "airfoil_table": "naca0012_tn3361.csv"}),
                      TableAirfoil)
    b = make_airfoil({**defaults(), "airfoil_table": "", "lift_curve_slope": 6.0,
                      "drag_coefficients": [0.01, 0, 0]})
    assert isinstance(b, BuiltinAirfoil) and b.a == 6.0 and (b.d0, b.d1, b.d2) == (0.01, 0.0, 0.0)
    with pytest.raises(ValueError, match="airfoil_table: cannot read .*absent.csv: No such file"):
        TableAirfoil(tmp_path / "absent.csv")


def test_table_airfoil_with_three_mach_numbers(tmp_path):
    """Check TableAirfoil with three Mach numbers.

    With three Mach numbers (0.2, 0.5, 0.8, header `Mach`) and c_l = α_deg/100 + M² (not
    linear in M, so the Mach interval matters), bilinear interpolation gives the chord of M²
    between the two Mach numbers around M (by hand: 0.04 + (0.1/0.3) 0.21 = 0.11 at M = 0.3,
    0.25 + 0.5 · 0.39 = 0.445 at 0.65) and is exact in α (linear); 0.1 and 0.95 are clamped to
    0.2 and 0.8. With two Mach numbers the interval index can only be 0, so these mutants need
    three. Kills TableAirfoil.coefficients__mutmut_54, 59, 60, 62, 64 and
    __init____mutmut_43, 44 (the `mach` header).
    """
    from rotor_dynamics.core.airfoil import TableAirfoil

    rows = ["alpha_deg,Mach,cl,cd"]
    for m in (0.2, 0.5, 0.8):
        for ad in range(-180, 190, 30):
            rows.append(f"{ad},{m},{ad / 100 + m * m},0.01")
    af = TableAirfoil(_table(tmp_path, "\n".join(rows) + "\n"))
    al = np.radians([15.0, -100.0, 45.0, 170.0])
    cl, cd = af.coefficients(al, np.array([0.3, 0.65, 0.1, 0.95]))
    assert np.allclose(cl, np.degrees(al) / 100 + np.array([0.11, 0.445, 0.04, 0.64]), atol=1e-12)
    assert np.allclose(cd, 0.01, atol=1e-15)
