"""Frames and signs of the pipeline against hand-computed expectations (issue 10, Build 1).

Each test feeds `rotor_dynamics.pipeline.Pipeline` plain inputs, as the node and the evaluator do,
and compares a published output (hub-frame wrench, `blade_states` positions and velocities) with a
value worked out by hand from the conventions of the README (REP-103 base frame x fwd, y left,
z up; hub frame along the shaft; shaft tilt T_ji = T_j T_i, eq. 4a; ψ from aft in the sense of
rotation; θ = θ0 − A1s cos ψ − B1s sin ψ − K1 β − K2 ζ). None of them compares the code with
itself or with a mirror image: each sign is fixed by the hand computation in the docstring.
"""
import math

import numpy as np
import pytest

from rotor_dynamics.pipeline import NS, Pipeline, grid_time

G = 9.80665
RATE = 50.0
OMEGA = 27.0
CONTROL_NAMES = ["collective", "lateral_cyclic", "longitudinal_cyclic"]
# Hover rotor with a clean hub: the schema's UH-60 blade (uniform mass from the hinge to the tip),
# no shaft tilt, hub at the c.g., prescribed inflow (no inflow dynamics), few elements for speed.
BASE = {"inflow_model": "prescribed", "shaft_tilt_forward": 0.0, "hub_position": [0.0, 0.0, 0.0],
        "num_elements": 8, "lag_damper": 20000.0}
VACUUM = dict(BASE, air_density=0.0, flap_damper=40000.0)   # ρ = 0: the dampers settle the blades


def fly(params, seconds, collective=0.4, lateral=0.0, longitudinal=0.0, omega=OMEGA,
        w=(0.0, 0.0, 0.0), v=(0.0, 0.0, 0.0), accel=None):
    """Feed constant inputs causally at the output rate.

    Level attitude, body velocity v and rate w, base frame FLU. Return (pipeline, outputs at k /
    RATE for k = 0..seconds * RATE).
    """
    pl = Pipeline(params)
    outs = []
    for k in range(int(round(seconds * RATE)) + 1):
        t = grid_time(k, RATE)
        pl.add_odometry(t, (0.0, 0.0, 0.0, 1.0), v, w)
        if accel is not None:
            pl.add_accel(t, *accel)
        pl.add_controls(t, CONTROL_NAMES + ["rotor"], [collective, lateral, longitudinal, 0.0],
                        [0.0, 0.0, 0.0, omega])
        outs.append(pl.advance(t))
    return pl, outs


def mean_force(outs, n):
    return np.mean([o.force for o in outs[-n:]], axis=0)


def blade_mass_total(pl):
    """N m: the whole blade mass hangs on the hub (uniform blade outboard of the inner hinge)."""
    return pl.rotor.N * pl.params["blade_mass"]


# -- shaft tilt: forward and lateral, T_ji = T_j T_i --------------------------------------------

def test_shaft_tilt_signs_from_the_blade_weight_in_the_hub_frame():
    """Vacuum, aircraft level and at rest, shaft tilted i forward and j to the right.

    Truth (by hand): in steady state the blades' c.g. is fixed in the fixed frame, so the force
    the blades put on the hub is their weight N m g along world down. World down is body FRD
    (0, 0, 1); in hub-body axes T_j T_i (0, 0, 1) = (sin i, sin j cos i, cos i cos j) (eq. 4a);
    the published hub frame is x fwd, y left, z up, so force = N m g (sin i, −sin j cos i,
    −cos i cos j). A shaft whose top leans forward sees the weight pull forward (+x); one leaning
    right sees it pull right (−y). With i = j = 0.3 the other product order, T_i T_j, gives
    (sin i cos j, −sin j, ...): 60 N away on x and y.
    Tolerance 2 N (0.04 % of N m g): what remains in the window mean of the lag and flap
    transients (measured 0.14 N with these dampers) and the small disc tilt from in-plane gravity.
    Kills: a sign flip of j (or i) in `frames.shaft_transform`, and T_i T_j for T_j T_i.
    """
    i, j = 0.3, 0.3
    pl, outs = fly(dict(VACUUM, shaft_tilt_forward=i, shaft_tilt_lateral=j), 2.0)
    W = blade_mass_total(pl) * G
    expected = W * np.array([math.sin(i), -math.sin(j) * math.cos(i), -math.cos(i) * math.cos(j)])
    got = mean_force(outs, 25)
    print("hub force", got, "expected", expected)
    assert np.all(np.abs(got - expected) < 2.0), (got, expected)


def test_lateral_tilt_alone_pulls_the_weight_to_the_right():
    """Check that a lateral tilt alone pulls the weight to the right.

    The lateral tilt on its own (i = 0, j = 0.2): force = N m g (0, −sin j, −cos j), y < 0
    (the weight pulls toward the side the shaft top leans to, right). Same truth and tolerance
    as above; with the sign of j flipped the y force would be +908 N instead of −908 N.
    """
    j = 0.2
    pl, outs = fly(dict(VACUUM, shaft_tilt_lateral=j), 2.0)
    W = blade_mass_total(pl) * G
    got = mean_force(outs, 25)
    assert got[1] == pytest.approx(-W * math.sin(j), abs=2.0)
    assert got[2] == pytest.approx(-W * math.cos(j), abs=2.0)
    assert abs(got[0]) < 2.0


# -- hub offset ------------------------------------------------------------------------------

def test_hub_offset_in_plane_acceleration_from_a_yaw_acceleration():
    """Check the hub offset's in-plane acceleration from a yaw acceleration.

    Vacuum, no rates, a steady yaw acceleration ṙ (accel topic), hub at l = (l_x, 0, l_z)
    from the c.g. (base frame FLU), the c.g. itself not accelerating.

    Truth (by hand): the hub centre accelerates by ω̇ × l = (0, 0, ṙ) × (l_x, 0, l_z)
    = (0, ṙ l_x, 0), to the left for ṙ > 0 (nose swinging left) and l_x > 0 (hub ahead of the
    c.g.). The blades' c.g. stays at the hub centre in steady state, so they put −N m a_hub on
    the hub besides their weight: force = (0, −N m ṙ l_x, −N m g) in the (untilted) hub frame.
    l_z does not enter (ω̇ is along z). With ṙ = 0.8 rad/s² and l_x = 2 m, the y force is
    −745 N; a sign error on the hub offset makes it +745 N.
    Tolerance 2 N (0.3 % of the effect), as for the tilt test: transients in the window mean.
    """
    rdot, lx = 0.8, 2.0
    pl, outs = fly(dict(VACUUM, hub_position=[lx, 0.0, 1.5]), 2.0,
                   accel=((0.0, 0.0, 0.0), (0.0, 0.0, rdot)))
    m = blade_mass_total(pl)
    got = mean_force(outs, 25)
    print("hub force", got, "expected y", -m * rdot * lx)
    assert got[1] == pytest.approx(-m * rdot * lx, abs=2.0)
    assert got[2] == pytest.approx(-m * G, abs=2.0)
    assert abs(got[0]) < 2.0


def test_hub_offset_equals_moving_the_cg_motion_to_the_hub():
    """Check that a hub offset equals moving the c.g. motion to the hub.

    With air, body rates ω and angular accelerations ω̇ in all axes, and a hub at l from the
    c.g. (all components nonzero), the rotor can only feel the motion of the hub centre.

    Truth (rigid-body kinematics, by hand): the hub centre moves with v + ω × l and accelerates
    with a + ω̇ × l + ω × (ω × l). So a rotor whose hub sits at l on a c.g. with v = 0, a = 0
    must give exactly the outputs of a rotor whose hub sits at the c.g. of a body moving with
    v' = ω × l and accelerating with a' = ω̇ × l + ω × (ω × l) (accel topic), at the same ω, ω̇
    and attitude. Loads are about the hub centre in both, so they compare directly.
    Tolerance 1e-8 relative to each output's scale: the two runs differ only in where the
    transport terms are added (round-off, carried over 40 outputs of a damped system).
    Kills: a sign error on l in `Pipeline._build` (hub_position to the hub-body frame), a missing
    FLU->FRD turn of l (l_z up read as down), a sign error on ω × l in the kernel's blade
    velocities or in its hub-centre velocity (μ, λ of the inflow model), or on ω̇ × l.
    """
    w = np.array([0.3, -0.2, 0.25])
    wd = np.array([0.5, 0.4, -0.3])
    ell = np.array([0.4, -0.3, 1.7])
    # uniform (momentum) inflow: the hub-centre velocity also sets μ and the climb inflow
    params = dict(BASE, inflow_model="uniform", shaft_tilt_forward=0.05, shaft_tilt_lateral=-0.04)
    _, at_offset = fly(dict(params, hub_position=ell.tolist()), 0.8, w=w,
                       accel=((0.0, 0.0, 0.0), tuple(wd)))
    v_hub = np.cross(w, ell)
    a_hub = np.cross(wd, ell) + np.cross(w, np.cross(w, ell))
    _, at_cg = fly(dict(params, hub_position=[0.0, 0.0, 0.0]), 0.8, w=w, v=tuple(v_hub),
                   accel=(tuple(a_hub), tuple(wd)))
    for f in ("force", "moment", "positions", "velocities"):
        x = np.array([getattr(o, f) for o in at_offset])
        y = np.array([getattr(o, f) for o in at_cg])
        scale = np.max(np.abs(y), axis=0) + 1e-3
        assert np.all(np.abs(x - y) <= 1e-8 * scale), (f, np.max(np.abs(x - y) / scale))
    # the motion really mattered: the same run with the hub at the c.g. and no transport differs
    _, plain = fly(dict(params, hub_position=[0.0, 0.0, 0.0]), 0.8, w=w,
                   accel=((0.0, 0.0, 0.0), tuple(wd)))
    assert np.max(np.abs(plain[-1].force - at_offset[-1].force)) > 100.0


# -- the published moment: roll from lateral cyclic, pitch from longitudinal cyclic -------------

def _flapping(pl, outs, n):
    """Return (β0, β1c, β1s) from the published blade_states.

    β_k at ψ_k = ψ + 2π(k−1)/N of the N blades at each of the last n outputs, least squares,
    averaged.
    """
    N = pl.rotor.N
    coef = []
    for o in outs[-n:]:
        psi = o.positions[-1] + 2.0 * math.pi * np.arange(N) / N
        X = np.stack([np.ones(N), np.cos(psi), np.sin(psi)], 1)
        coef.append(np.linalg.lstsq(X, o.positions[0:3 * N:3], rcond=None)[0])
    return np.mean(coef, axis=0)


def _hover_flap_response(pl, theta1c, theta1s):
    """Return the closed-form first-harmonic flapping in hover for a cyclic pitch.

    Closed-form first-harmonic flapping in hover for a cyclic pitch θ1c cos ψ + θ1s sin ψ
    (REFERENCE-DATA §1.3 with the pitch forcing of §1.4): in ψ-time
    β'' + C β' + ν² β = Kθ (θ1c cos ψ + θ1s sin ψ), so with δ = ν² − 1 = e M_β / I_β
    δ β1c + C β1s = Kθ θ1c and δ β1s − C β1c = Kθ θ1s, where
    C = (γ/2) ∫ x (x − ē)² dx, Kθ = (γ/2) ∫ (x − ē) x² dx over the lifting span [x_c, B].
    """
    p, b = pl.params, pl.rotor.props
    R = p["radius"]
    e, xc, B = b.e / R, p["root_cutout"] / R, p["tip_loss_factor"]
    gamma = p["air_density"] * p["lift_curve_slope"] * p["chord"] * R ** 4 / b.outer.I
    xs, ws = np.polynomial.legendre.leggauss(12)
    x = 0.5 * (B - xc) * xs + 0.5 * (B + xc)
    wq = 0.5 * (B - xc) * ws
    C = 0.5 * gamma * np.sum(wq * x * (x - e) ** 2)
    Kt = 0.5 * gamma * np.sum(wq * (x - e) * x ** 2)
    delta = b.e * b.outer.M / b.outer.I
    return np.linalg.solve([[delta, C], [-C, delta]], [Kt * theta1c, Kt * theta1s])


@pytest.mark.parametrize("lateral, longitudinal", [(0.03, 0.0), (0.0, 0.03)])
def test_hub_moment_sign_and_size_from_cyclic_in_hover(lateral, longitudinal):
    """Hover, hinge offset e = 0.381 m, cyclic pitch θ = θ0 − A1s cos ψ − B1s sin ψ.

    Truth (by hand):
    - Flapping: θ1c = −A1s, θ1s = −B1s; the closed form (`_hover_flap_response`) with the 90°
      lag of a near-resonant blade gives β1s ≈ −A1s (disc down at ψ = 90°, the right side:
      tilted right) and β1c ≈ B1s (disc up at ψ = 0, aft: tilted forward). Tolerance 3 % of
      A1s on each coefficient: the closed form neglects lag coupling, drag and the cos β terms.
    - Moment: a flapped blade with offset e pulls the hub at its hinge with the vertical shear
      S ≈ Ω² M_β β (1P part, plus the 1P lift ∫L dr, a fraction ε ≈ e/(r_L − e) ≈ 0.05-0.09 of
      it for a lift centroid r_L between 0.6 R and 0.9 R; 1 + ε = 1.07 is used). At ψ = 90°
      (right, y = −e) an upward S rolls left, at ψ = 0 (aft, x = −e) it pitches nose down;
      summed over N blades, in REP-103 (x fwd, y left, z up, +M_x right wing down, +M_y nose
      down):
      M_x = −(N/2) e M_β Ω² β1s, M_y = +(N/2) e M_β Ω² β1c, times (1 + ε).
      So positive A1s gives a positive roll moment (right), positive B1s a positive pitch moment
      (nose down). Check: M from the published flapping within 12 % of |M| (ε and the
      out-of-phase part of the 1P lift), and the dominant component's sign and size from the
      closed-form flapping.
    Kills: a sign error of the published moment (`OutputBlock.from_arrays`, FLU_TO_FRD), a
    mirrored lateral cyclic, a flapping response of the wrong phase.
    """
    pl, outs = fly(dict(BASE), 1.5, lateral=lateral, longitudinal=longitudinal)
    N = pl.rotor.N
    b = pl.rotor.props
    _, b1c, b1s = _flapping(pl, outs, 12)
    c1c, c1s = _hover_flap_response(pl, -lateral, -longitudinal)
    print("flapping", b1c, b1s, "closed form", c1c, c1s)
    assert b1c == pytest.approx(c1c, abs=0.03 * 0.03)
    assert b1s == pytest.approx(c1s, abs=0.03 * 0.03)
    k = 0.5 * N * b.e * b.outer.M * OMEGA ** 2
    moment = np.mean([o.moment for o in outs[-12:]], axis=0)
    from_flapping = k * np.array([-b1s, b1c])
    print("moment", moment, "from the flapping", from_flapping)
    error = np.linalg.norm(moment[:2] - 1.07 * from_flapping)
    assert error <= 0.12 * np.linalg.norm(from_flapping)
    expected = k * np.array([-c1s, c1c])
    dominant = 0 if lateral else 1
    assert moment[dominant] > 0.0
    assert moment[dominant] == pytest.approx(1.07 * expected[dominant], rel=0.12)


# -- published pitch and pitch rate (C16-C17) --------------------------------------------------

@pytest.mark.parametrize("rates_given", [False, True])
def test_published_pitch_and_pitch_rate_follow_the_schedule(rates_given):
    """blade_states `blade_<k>_pitch` (position θ_k, velocity θ̇_k) against the hand formula.

    Truth (C16-C17, differentiated by hand): with ψ_k = ψ + 2π(k−1)/N,
        θ_k = θ0 − A1s cos ψ_k − B1s sin ψ_k − K1 β_k − K2 ζ_k
        θ̇_k = θ̇0 − Ȧ1s cos ψ_k − Ḃ1s sin ψ_k + Ω (A1s sin ψ_k − B1s cos ψ_k) − K1 β̇_k − K2 ζ̇_k
    evaluated from the published ψ (`rotor` position), Ω (`rotor` velocity), β, ζ and their
    rates, and the controls, linear ramps in time whose values and slopes are known exactly.
    The rates reach the pipeline either from the JointState velocities or (no velocities) from
    the slope of the positions; both must give the ramp slopes. Tolerance 1e-12 rad (rad/s):
    the same closed expression, so round-off only.
    Kills: a dropped or mis-signed Ω term (the ψ̇ derivative of the cyclic), a control rate
    missing from θ̇, K1/K2 terms missing from the published values, a swapped position/velocity
    row in the published JointState.
    """
    K1, K2 = 0.3, -0.2
    slopes = np.array([0.05, 0.03, -0.04])
    start = np.array([0.35, 0.02, -0.01])
    omega = 26.0 if rates_given else 27.0
    pl = Pipeline(dict(BASE, pitch_flap_coupling=K1, pitch_lag_coupling=K2))
    checked = 0
    for k in range(0, 41):
        t = grid_time(k, RATE)
        s = t / NS
        controls = start + slopes * s
        pl.add_odometry(t, (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.1, -0.05, 0.0))
        if rates_given:
            pl.add_controls(t, CONTROL_NAMES + ["rotor"], list(controls) + [0.0],
                            list(slopes) + [omega])
        else:   # Ω from the rotor_speed parameter, rates from the positions
            pl.add_controls(t, CONTROL_NAMES, list(controls), [])
        out = pl.advance(t)
        if k < 2:   # a slope needs two samples
            continue
        N = pl.rotor.N
        pos, vel = out.positions, out.velocities
        psi0, Om = pos[-1], vel[-1]
        assert Om == omega
        psi = psi0 + 2.0 * math.pi * np.arange(N) / N
        beta, zeta, theta = pos[0:3 * N:3], pos[1:3 * N:3], pos[2:3 * N:3]
        beta_d, zeta_d, theta_d = vel[0:3 * N:3], vel[1:3 * N:3], vel[2:3 * N:3]
        th0, A, B = controls
        th0_d, A_d, B_d = slopes
        c, sn = np.cos(psi), np.sin(psi)
        expected = th0 - A * c - B * sn - K1 * beta - K2 * zeta
        expected_d = th0_d - A_d * c - B_d * sn + Om * (A * sn - B * c) - K1 * beta_d - K2 * zeta_d
        np.testing.assert_allclose(theta, expected, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(theta_d, expected_d, rtol=0.0, atol=1e-12)
        checked += 1
    assert checked == 39
    # the Ω term dominates θ̇ here (Ω |A1s, B1s| ~ 0.6 rad/s), so its sign is really tested
    assert np.max(np.abs(theta_d)) > 0.3
