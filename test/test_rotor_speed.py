"""Free rotor speed (DESIGN 8): Ω as a state from the shaft torque balance.

Truths: the rigid-rotor spin-up Ω̇ = Q/(I_d + Σ∫r² dm) in closed form, conservation of the
angular momentum about the shaft (written out by hand for in-plane lag), the steady-hover
torque balance, and the numpy reference against the numba kernel.
"""

import math

import numpy as np
import pytest

from rotor_dynamics.core import kernel
from rotor_dynamics.core.dynamics import Motion
from rotor_dynamics.core.rotor import Rotor, RotorInputs

SEQUENCES = ("LFP", "FPL", "FLP")
BLADE = {
    "blade_mass": 116.5,
    "radius": 8.178,
    "hinge_offset": 0.381,
    "hinge_separation": 0.0,
    "air_density": 0.0,
    "rotor_speed_mode": "free",
    "rotor_speed": 27.0,
}
E = BLADE["hinge_offset"]
L = BLADE["radius"] - E
M0 = BLADE["blade_mass"]
M1 = M0 * L / 2.0  # ∫ρ dm about the hinge, uniform blade
M2 = M0 * L**2 / 3.0  # ∫ρ² dm
I_SHAFT = M0 * E**2 + 2.0 * E * M1 + M2  # ∫r² dm of one blade about the shaft, ζ = β = 0


def _march(rotor, y, u, revs, step):
    """RK4 for `revs` revolutions at an azimuth step `step` (rad) at the starting Ω."""
    dt = step / y[4 * rotor.N + 4]
    n = int(round(revs * 2.0 * math.pi / step))
    return rotor.integrate(y, dt, n, np.tile(rotor.input_vector(u), (2 * n + 1, 1))), n * dt


@pytest.mark.parametrize("sequence", SEQUENCES)
def test_spin_up_in_vacuum(sequence):
    """Constant drive torque on a rotor with stiff, damped lag hinges, vacuum, no gravity.

    Truth: the mean Ω̇ = Q/(I_d + N ∫r² dm) over 3 revolutions (a rigid rotor:
    ∫r² dm = m e² + 2e M + I for a uniform blade
    at β = ζ = 0). Tolerance 1e-4, tighter than the issue's 0.5 % (measured 6e-9): the hinges
    bend by Ω̇(eM + I)/K ≈ 1e-7 rad, which changes ∫r² dm by far less; a missing blade inertia (I_d
    only) is off by a factor 6, a blade-torque sign error or Ω̇ not fed back by far more.
    The instantaneous Ω̇ at rest on the hinges is the pinned-blade closed form below, 1e-9 (exact
    up to round-off: with ζ̇ = β̇ = 0 no other term acts about the shaft).
    """
    N, I_d, Q = 4, 2000.0, 5.0e4
    rotor = Rotor(
        {
            **BLADE,
            "hinge_sequence": sequence,
            "drivetrain_inertia": I_d,
            "lag_spring": 1.0e8,
            "lag_damper": 2.0e5,
            "flap_spring": 1.0e8,
            "flap_damper": 2.0e5,
        }
    )
    y = rotor.initial_state()
    y1, t = _march(rotor, y, RotorInputs(drive_torque=Q), 3.0, 2.0 * math.pi / 180.0)
    omd = (y1[4 * N + 4] - y[4 * N + 4]) / t
    want = Q / (I_d + N * I_SHAFT)
    assert omd == pytest.approx(want, rel=1e-4)
    # At the first instant the hinges give way (springs are forces, not constraints): each blade
    # pins on its hinge, tangential hinge force e Ω̇ (m − M²/I), so
    # Ω̇0 = Q/(I_d + N e² (m − M²/I)).
    omd0 = Q / (I_d + N * E**2 * (M0 - M1**2 / M2))
    assert rotor.derivatives(y, RotorInputs(drive_torque=Q))[4 * N + 4] == pytest.approx(
        omd0, rel=1e-9
    )


def _angular_momentum(rotor, y, I_d):
    """Return H about the shaft of the drivetrain and N in-plane lagging line-mass blades.

    β = 0: per blade Ω (m e² + 2 e M cos ζ + I) − ζ̇ (e M cos ζ + I), ζ lagging (against Ω).
    """
    N = rotor.N
    zeta, zeta_d, Om = y[N : 2 * N], y[3 * N : 4 * N], y[4 * N + 4]
    c = np.cos(zeta)
    return I_d * Om + np.sum(Om * (M0 * E**2 + 2.0 * E * M1 * c + M2) - zeta_d * (E * M1 * c + M2))


@pytest.mark.parametrize("sequence", SEQUENCES)
def test_angular_momentum_conserved_with_free_lag(sequence):
    """Zero drive torque, free lag (no spring, no damper), vacuum, no gravity, 20 revolutions.

    Truth: no external torque about the shaft, so H (hand-written for in-plane lag, β = 0 held
    by the symmetry of the in-plane motion) is conserved. Tolerance 1e-8 relative (the issue's):
    RK4 at 1° steps drifts ~1e-11 here; a Q_blades with the wrong sign, a missing Coriolis or a
    blade equation without the Ω̇ terms exchanges lag energy with Ω wrongly and fails by > 1e-4.
    """
    I_d = 800.0
    rotor = Rotor({**BLADE, "hinge_sequence": sequence, "drivetrain_inertia": I_d})
    N = rotor.N
    y = rotor.initial_state()
    y[N : 2 * N] = [0.1, -0.05, 0.02, 0.15]
    y[3 * N : 4 * N] = [1.5, -2.0, 0.5, 3.0]
    H0 = _angular_momentum(rotor, y, I_d)
    y1, _ = _march(rotor, y, RotorInputs(drive_torque=0.0), 20.0, 1.0 * math.pi / 180.0)
    assert np.max(np.abs(y1[:N])) < 1e-12  # flap untouched
    assert abs(y1[4 * N + 4] - y[4 * N + 4]) > 1e-3  # Ω really did change (lag exchange)
    assert _angular_momentum(rotor, y1, I_d) == pytest.approx(H0, rel=1e-8)


@pytest.mark.parametrize("sequence", SEQUENCES)
def test_hover_drive_power_equals_aerodynamic_power(sequence):
    """Steady hover: the drive torque that holds Ω makes Ω̇ = 0, and Q Ω = aerodynamic power.

    Truth: in the steady state, power in by the shaft = the work rate −Σ F·v of the air forces
    on the blade elements (v = Ω × r of the coned, lagged blade, hand-written here), and with
    that torque as drive torque the free rotor neither speeds up nor slows down. Tolerances:
    power 1e-9 relative (round-off; the equilibrium's residual is 1e-9 of Ω²); Ω̇ below 1e-6
    rad/s² (Q0 ~ 3e4 N·m over ~1e4 kg·m² gives 3 rad/s² for a sign error).
    """
    p = {
        **BLADE,
        "hinge_sequence": sequence,
        "air_density": 1.225,
        "drivetrain_inertia": 3000.0,
        "lag_spring": 2e4,
        "lag_damper": 700.0,
        "inflow_model": "uniform",
    }
    prescribed = Rotor({**p, "rotor_speed_mode": "prescribed"})
    u = RotorInputs(
        rotor_speed=27.0, collective=0.4, motion=Motion(gravity=np.array([0.0, 0.0, 9.80665]))
    )
    y = prescribed.equilibrium_state(u)
    loads = prescribed.hub_loads(y, u)
    ev = prescribed.evaluate(y, u)
    omega_vec = np.array([0.0, 0.0, -27.0])  # ccw seen from above, z down
    v = np.cross(omega_vec, ev.element_pos)
    p_aero = -np.sum(ev.element_force * v)
    assert loads.torque > 1e4 and loads.thrust > 3e4
    assert loads.torque * 27.0 == pytest.approx(p_aero, rel=1e-9)
    free = Rotor(p)
    yf = np.append(y, 27.0)
    dy = free.derivatives(
        yf,
        RotorInputs(
            collective=0.4,
            drive_torque=loads.torque,
            motion=Motion(gravity=np.array([0.0, 0.0, 9.80665])),
        ),
    )
    assert abs(dy[4 * free.N + 4]) < 1e-6
    assert np.max(np.abs(dy[2 * free.N : 4 * free.N])) < 1e-6


@pytest.mark.skipif(not kernel.AVAILABLE, reason="numba not installed")
@pytest.mark.parametrize("sequence", SEQUENCES)
def test_kernel_matches_numpy_free_rotor_speed(sequence):
    """Check that the kernel matches numpy with a free rotor speed.

    Numpy (direct solve at the resolved Ω̇) == kernel (superposition of two blade passes) to
    1e-12, with air, aircraft motion, couplings, cyclic, restraints; and the hub loads too.
    """
    rng = np.random.default_rng(11)
    rotor = Rotor(
        {
            "hinge_sequence": sequence,
            "hinge_separation": 0.2,
            "inflow_model": "pitt_peters",
            "rotor_speed_mode": "free",
            "drivetrain_inertia": 1500.0,
            "pitch_flap_coupling": 0.2,
            "lag_spring": 2e4,
            "lag_spring_reference": 0.1,
            "droop_stop": [-0.02],
        }
    )
    rotor.hub_offset = np.array([0.4, -0.2, -1.7])
    N = rotor.N
    for _ in range(10):
        y = rotor.initial_state()
        y[: 2 * N] = rng.uniform(-0.2, 0.2, 2 * N)
        y[2 * N : 4 * N] = rng.uniform(-2, 2, 2 * N)
        y[4 * N] = rng.uniform(0, 6.28)
        y[4 * N + 4] = rng.uniform(20, 30)

        def vv(s):
            return rng.uniform(-s, s, 3)

        u = RotorInputs(
            motion=Motion(
                velocity=vv(30),
                acceleration=vv(5),
                omega=vv(0.5),
                omega_dot=vv(1),
                gravity=vv(9.8),
            ),
            collective=0.2,
            lateral_cyclic=0.03,
            longitudinal_cyclic=-0.04,
            control_rates=vv(0.2),
            control_accels=vv(0.5),
            drive_torque=rng.uniform(0, 5e4),
            rotor_speed=-99.0,
            rotor_accel=55.0,
        )
        ref = rotor.derivatives(y, u)
        loads = rotor.hub_loads(y, u)
        dy, out, _ = rotor.fast_evaluate(y, rotor.input_vector(u))
        # the kernel's superposition a0 + Ω̇ (a1 − a0) rounds at the size of the blade
        # accelerations, so the block's largest entry is the scale (as in the numpy sums)
        scale = np.maximum(np.abs(ref), 1.0)
        scale[2 * N : 4 * N] = np.maximum(scale[2 * N : 4 * N], np.max(np.abs(ref[2 * N : 4 * N])))
        assert np.all(np.abs(dy - ref) <= 1e-12 * scale), np.max(np.abs(dy - ref) / scale)
        assert dy[4 * N] == y[4 * N + 4]  # the azimuth turns at the state's Ω, not the input's
        for got, want in (
            (out[kernel.O_F : kernel.O_F + 3], loads.force),
            (out[kernel.O_M : kernel.O_M + 3], loads.moment),
        ):
            assert np.allclose(got, want, rtol=1e-12, atol=1e-12 * np.max(np.abs(want)))


NS = 1_000_000_000


def _spin_pipeline(params, Q, rate=50.0, seconds=1.0, block=False):
    from rotor_dynamics.pipeline import Pipeline

    pl = Pipeline(params)
    ts = [int(k * NS / rate) for k in range(int(seconds * rate) + 1)]
    if block:
        pl.hold_inputs()
        pl.add_controls(0, ["rotor"], [0.0], [float("nan")], [Q])
        first = pl.advance(ts[0])
        for t in ts[1:]:
            pl.add_controls(t, ["rotor"], [0.0], [float("nan")], [Q])
        blk = pl.advance_many(ts[1:])
        return pl, [first] + [blk.output(j) for j in range(len(blk))]
    outs = []
    for t in ts:
        pl.add_controls(t, ["rotor"], [0.0], [float("nan")], [Q])
        outs.append(pl.advance(t))
    return pl, outs


def test_pipeline_spin_up_from_the_rotor_joint_effort():
    """Check the pipeline's spin-up from the rotor joint effort.

    Pipeline (node and evaluator path): the `rotor` joint effort of controls is the drive
    torque, Ω starts at `rotor_speed` and `blade_states` reports the integrated Ω.

    Truth: the rigid-rotor Ω(t) = Ω0 + Q t/(I_d + N ∫r² dm) (stiff hinges, vacuum, level), to
    0.5 % of the change (as the core spin-up test). advance_many equals advance one by one to
    1e-12 (the same steps: the free mode steps at the nominal Ω).
    """
    N, I_d, Q = 4, 2000.0, 5.0e4
    params = {
        **BLADE,
        "hinge_sequence": "LFP",
        "drivetrain_inertia": I_d,
        "num_elements": 8,
        "lag_spring": 1.0e8,
        "lag_damper": 2.0e5,
        "flap_spring": 1.0e8,
        "flap_damper": 2.0e5,
    }
    _, outs = _spin_pipeline(params, Q)
    om = np.array([o.velocities[-1] for o in outs])
    assert om[0] == 27.0
    gain = om[-1] - om[0]
    assert gain == pytest.approx(Q * 1.0 / (I_d + N * I_SHAFT), rel=5e-3)
    _, outs_b = _spin_pipeline(params, Q, block=True)
    for x, y in zip(outs, outs_b):
        for f in ("force", "moment", "positions", "velocities"):
            u, v = getattr(x, f), getattr(y, f)
            assert np.allclose(u, v, rtol=1e-12, atol=1e-12 * (np.max(np.abs(u)) + 1e-30)), f


def test_pipeline_mode_switch_at_run_time():
    """Check the pipeline's mode switch at run time.

    Prescribed -> free starts from the controls' current Ω; free -> prescribed returns to the
    controls' Ω; the blade states are kept (no restart). Truth: the controls' Ω (25 rad/s) and,
    with zero drive torque in vacuum and stiff hinges, Ω held to 1e-6 over 0.2 s.
    """
    from rotor_dynamics.pipeline import Pipeline

    params = {
        **BLADE,
        "rotor_speed_mode": "prescribed",
        "num_elements": 8,
        "drivetrain_inertia": 1000.0,
        "lag_spring": 1.0e8,
        "lag_damper": 2.0e5,
    }
    pl = Pipeline(params)
    for k in range(11):
        pl.add_controls(k * NS // 50, ["rotor"], [0.0], [25.0], [0.0])
        out = pl.advance(k * NS // 50)
    assert out.velocities[-1] == 25.0
    beta = pl.y[:4].copy()
    pl.set_parameters({"rotor_speed_mode": "free"})
    assert pl.y.size == 4 * 4 + 5 and pl.y[-1] == 25.0 and np.array_equal(pl.y[:4], beta)
    for k in range(11, 21):
        pl.add_controls(k * NS // 50, ["rotor"], [0.0], [30.0], [0.0])  # Ω of controls ignored
        out = pl.advance(k * NS // 50)
    assert out.velocities[-1] == pytest.approx(25.0, abs=1e-6)
    pl.set_parameters({"rotor_speed_mode": "prescribed"})
    assert pl.y.size == 4 * 4 + 4
    out = pl.advance(21 * NS // 50)
    assert out.velocities[-1] == 30.0


def test_vertical_descent_settles_to_steady_autorotation():
    """Check that vertical descent settles to steady autorotation.

    Zero drive torque, 25 m/s vertical descent (windmill-brake state, > 2 v_h: momentum
    inflow is valid), θ0 = 0.1 rad, gravity, GenHel-like lag spring and damper.

    Truth: a steady autorotation is the one rotor speed at which the air's shaft torque on the
    blades vanishes, and it attracts: from 22 and from 32 rad/s the rotor settles to the same Ω
    (0.2 %: the slow mode's time constant is ~8 s, e^(−45/8) of the 10 rad/s start gap is 0.04 %),
    where Ω̇ is below 0.01 rad/s² and the hub torque is below 1 % of the hover torque at the same
    Ω (3e4 N·m); a sign error in the drive or blade torque runs Ω away instead, and a missing
    inflow/aerodynamic coupling gives no unique speed.
    """
    p = {
        "rotor_speed_mode": "free",
        "drivetrain_inertia": 1400.0,
        "inflow_model": "uniform",
        "lag_damper": 672.0,
        "lag_spring": 20419.0,
        "num_elements": 10,
    }
    u = RotorInputs(
        collective=0.1,
        drive_torque=0.0,
        motion=Motion(velocity=np.array([0.0, 0.0, 25.0]), gravity=np.array([0.0, 0.0, 9.80665])),
    )
    finals = []
    for om0 in (22.0, 32.0):
        rotor = Rotor(p)
        y = rotor.initial_state()
        y[-1] = om0
        dt = 5.0 * math.pi / 180.0 / 27.0
        n = int(round(45.0 / dt))
        y = rotor.integrate(y, dt, n, np.tile(rotor.input_vector(u), (2 * n + 1, 1)))
        finals.append(y[-1])
        assert abs(rotor.derivatives(y, u)[-1]) < 0.01
        assert abs(rotor.hub_loads(y, u).torque) < 300.0
    assert finals[0] == pytest.approx(finals[1], rel=2e-3)
    assert 20.0 < finals[0] < 35.0
