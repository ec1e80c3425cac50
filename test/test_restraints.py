"""Hinge restraints (DESIGN 8): spring references, stops and the nonlinear lag damper.

Truths: the exact nonlinear moment balance of a uniform line-mass blade in vacuum, the closed-form
penetration of an undamped contact spring, energy conservation through a bounce, hand-computed
values of the damper table, and the numpy reference against the numba kernel.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from rotor_dynamics.core import kernel
from rotor_dynamics.core.dynamics import Motion
from rotor_dynamics.core.rotor import Rotor, RotorInputs
from rotor_dynamics.core.schema import ParameterError, validate

SEQUENCES = ("LFP", "FPL", "FLP")
OMEGA = 27.0
# uniform blade, colocated hinges: m, M, I about the hinge in closed form
BLADE = {
    "blade_mass": 116.5,
    "radius": 8.178,
    "hinge_offset": 0.381,
    "hinge_separation": 0.0,
    "air_density": 0.0,
}
L = BLADE["radius"] - BLADE["hinge_offset"]
M_HINGE = BLADE["blade_mass"] * L / 2.0  # ∫ρ dm
I_HINGE = BLADE["blade_mass"] * L**2 / 3.0  # ∫ρ² dm


def _settle(rotor, u, y, which, iters=60):
    """Newton on one blade-set coordinate (0 flap, 1 lag) so that its acceleration vanishes."""
    N = rotor.N
    x = y[which * N]
    for _ in range(iters):

        def acc(xx):
            yy = y.copy()
            yy[which * N : (which + 1) * N] = xx
            return rotor.derivatives(yy, u)[(2 + which) * N]

        f = acc(x)
        d = (acc(x + 1e-7) - acc(x - 1e-7)) / 2e-7
        dx = -f / d
        x += dx
        if abs(dx) < 1e-14:
            break
    return x


@pytest.mark.parametrize("sequence", SEQUENCES)
def test_flap_equilibrium_with_large_spring_reference(sequence):
    """A stiff flap spring relaxed at β_ref = 25° against the centrifugal moment, in vacuum.

    Truth: the exact balance of a line-mass blade flapped by β about a hinge at e (ζ = 0),
    K_β (β − β_ref) + Ω² sin β (e M + I cos β) = 0, solved with brentq. Tolerance 1e-9 rad:
    Newton on the model converges to round-off; a sign error, a missing reference or a
    small-angle shortcut (sin β ≈ β) is off by > 1e-3 rad at these angles.
    """
    K, ref = 2.0e6, 25.0 * math.pi / 180.0
    rotor = Rotor(
        {
            **BLADE,
            "hinge_sequence": sequence,
            "flap_spring": K,
            "flap_spring_reference": ref,
            "lag_spring_reference": 0.0,
        }
    )
    e = BLADE["hinge_offset"]
    truth = brentq(
        lambda b: K * (b - ref) + OMEGA**2 * math.sin(b) * (e * M_HINGE + I_HINGE * math.cos(b)),
        0.0,
        ref,
    )
    u = RotorInputs(rotor_speed=OMEGA)
    y = rotor.initial_state()
    got = _settle(rotor, u, y, 0)
    assert got == pytest.approx(truth, abs=1e-9)
    assert truth < ref - 0.05  # the centrifugal moment matters: the test is not K-dominated
    yy = y.copy()
    yy[: rotor.N] = got
    assert (
        np.max(np.abs(rotor.derivatives(yy, u)[3 * rotor.N : 4 * rotor.N])) < 1e-9
    )  # lag at rest


@pytest.mark.parametrize("sequence", SEQUENCES)
def test_lag_equilibrium_with_large_spring_reference(sequence):
    """A lag spring relaxed at ζ_ref = 20° (lagging) against the centrifugal moment, in vacuum.

    Truth: for a line-mass blade lagged by ζ about a hinge at e (β = 0) the centrifugal moment
    about the hinge is −Ω² e M sin ζ, so K_ζ (ζ − ζ_ref) + Ω² e M sin ζ = 0. Tolerance 1e-9 rad
    as for flap; the sign of ζ_ref (lag positive) is fixed by the truth.
    """
    K, ref = 1.0e5, 20.0 * math.pi / 180.0
    rotor = Rotor(
        {**BLADE, "hinge_sequence": sequence, "lag_spring": K, "lag_spring_reference": ref}
    )
    e = BLADE["hinge_offset"]
    truth = brentq(lambda z: K * (z - ref) + OMEGA**2 * e * M_HINGE * math.sin(z), 0.0, ref)
    u = RotorInputs(rotor_speed=OMEGA)
    got = _settle(rotor, u, rotor.initial_state(), 1)
    assert got == pytest.approx(truth, abs=1e-9)
    assert truth < ref - 0.05


STOPS = [
    ("droop_stop", -0.02, 0, -1.0),
    ("flap_stop", 0.03, 0, +1.0),
    ("lag_stop_lead", -0.04, 1, -1.0),
    ("lag_stop_lag", 0.05, 1, +1.0),
]


@pytest.mark.parametrize("sequence", SEQUENCES)
@pytest.mark.parametrize("name,angle,which,direction", STOPS)
def test_stop_bounce_conserves_energy(sequence, name, angle, which, direction):
    """A blade swinging into an undamped stop, rotor at rest, vacuum, no gravity.

    Truths: (1) the contact is a spring of stiffness k_s about the hinge, so the largest
    penetration is q̇0 √(I/k_s) (I = ∫ρ² dm about the hinge, closed form); (2) it is
    conservative: the rate after the bounce is −q̇0 and ½ I q̇² is back to its value before.
    Tolerances: penetration 1e-4 relative (the peak is sampled at 1e-5 s steps:
    (ω dt)²/2 ~ 1e-7), energy 1e-7 relative (RK4 over the contact's kinks at dt = 1e-5 s); a
    damped or one-way (hysteretic) contact loses far more, a stop acting on the wrong side or
    coordinate shows no bounce at all.
    """
    ks = 4.0e5
    rotor = Rotor(
        {
            **BLADE,
            "hinge_sequence": sequence,
            name: [angle],
            "stop_stiffness": ks,
            "rotor_speed": 0.0,
        }
    )
    N = rotor.N
    rate = 0.5 * direction
    y = rotor.initial_state()
    y[which * N : (which + 1) * N] = angle - 0.01 * direction  # 0.01 rad short of the stop
    y[(2 + which) * N : (3 + which) * N] = rate
    u = RotorInputs(rotor_speed=0.0)
    row = np.tile(rotor.input_vector(u), (3, 1))
    dt = 1e-5
    omega_c = math.sqrt(ks / I_HINGE)
    t_end = 0.02 / abs(rate) + math.pi / omega_c  # to the stop, through contact, back out
    peak = 0.0
    for _ in range(int(t_end / dt)):
        y = rotor.integrate(y, dt, 1, row)
        peak = max(peak, direction * (y[which * N] - angle))
    assert peak == pytest.approx(abs(rate) / omega_c, rel=1e-4)
    q_d = y[(2 + which) * N : (3 + which) * N]
    assert np.all(direction * (y[which * N : (which + 1) * N] - angle) < 0.0)  # out of contact
    assert np.allclose(q_d**2, rate**2, rtol=1e-7, atol=0.0), q_d
    assert np.all(np.sign(q_d) == -direction)
    other = 1 - which
    assert np.max(np.abs(y[(2 + other) * N : (3 + other) * N])) < 1e-12  # the other hinge stays


def test_lag_damper_table_moments():
    """The odd piecewise-linear damper against hand-computed values, rotor at rest in vacuum.

    Table (0.1, 300), (0.5, 800) with the origin implied: at ζ̇ = 0.05 the moment is 150, at
    −0.3 it is 300 + 1250·0.2 = 550, at 1.0 the last slope extends it to 800 + 1250·0.5 = 1425
    (N·m, against the rate). ζ̈ = −M sign(ζ̇)/I with I = ∫ρ² dm about the hinge; the linear
    `lag_damper` given too must be ignored. Tolerance 1e-12 relative (round-off only).
    """
    rotor = Rotor(
        {
            **BLADE,
            "lag_damper": 5000.0,
            "lag_damper_rates": [0.1, 0.5],
            "lag_damper_moments": [300.0, 800.0],
            "rotor_speed": 0.0,
        }
    )
    N = rotor.N
    rates = np.array([0.05, -0.3, 1.0, -1.0])
    want = -np.sign(rates) * np.array([150.0, 550.0, 1425.0, 1425.0]) / I_HINGE
    y = rotor.initial_state()
    y[3 * N : 4 * N] = rates
    u = RotorInputs(rotor_speed=0.0)
    got = rotor.derivatives(y, u)[3 * N : 4 * N]
    assert np.allclose(got, want, rtol=1e-12, atol=0.0)
    dy, _, _ = rotor.fast_evaluate(y, rotor.input_vector(u))
    assert np.allclose(dy[3 * N : 4 * N], want, rtol=1e-12, atol=0.0)


@pytest.mark.skipif(not kernel.AVAILABLE, reason="numba not installed")
@pytest.mark.parametrize("sequence", SEQUENCES)
def test_kernel_matches_numpy_with_restraints(sequence):
    """Numpy reference == kernel to 1e-12 with every restraint on, in and out of every stop.

    Random states spread over ±0.3 rad put blades beyond the stops (±0.05-0.1 rad) and the lag
    rates across every segment of the damper table, beyond it and both signs.
    """
    rng = np.random.default_rng(3)
    rotor = Rotor(
        {
            "hinge_sequence": sequence,
            "hinge_separation": 0.2,
            "inflow_model": "pitt_peters",
            "flap_spring": 3e4,
            "flap_spring_reference": 0.1,
            "lag_spring": 2e4,
            "lag_spring_reference": 0.12,
            "droop_stop": [-0.05],
            "flap_stop": [0.1],
            "lag_stop_lead": [-0.08],
            "lag_stop_lag": [0.09],
            "stop_stiffness": 3e5,
            "lag_damper_rates": [0.0, 0.2, 0.6, 1.5],
            "lag_damper_moments": [0.0, 900.0, 1500.0, 1800.0],
        }
    )
    rotor.hub_offset = np.array([0.4, -0.2, -1.7])
    N = rotor.N
    for _ in range(20):
        y = rotor.initial_state()
        y[: 2 * N] = rng.uniform(-0.3, 0.3, 2 * N)
        y[2 * N : 4 * N] = rng.uniform(-2.5, 2.5, 2 * N)
        y[4 * N] = rng.uniform(0, 6.28)

        def v(s):
            return rng.uniform(-s, s, 3)

        u = RotorInputs(
            motion=Motion(
                velocity=v(30), acceleration=v(5), omega=v(0.5), omega_dot=v(1), gravity=v(9.8)
            ),
            rotor_speed=27.0,
            rotor_accel=rng.uniform(-3, 3),
            collective=0.2,
            control_rates=v(0.2),
            control_accels=v(0.5),
        )
        ref = rotor.derivatives(y, u)
        dy, _, _ = rotor.fast_evaluate(y, rotor.input_vector(u))
        assert np.all(np.abs(dy - ref) <= 1e-12 * np.maximum(np.abs(ref), 1.0))


@pytest.mark.parametrize(
    "values",
    [
        {"droop_stop": [0.1, 0.2]},
        {"droop_stop": [0.1], "flap_stop": [0.05]},
        {"lag_stop_lead": [0.1], "lag_stop_lag": [0.1]},
        {"lag_damper_rates": [0.1], "lag_damper_moments": []},
        {"lag_damper_rates": [0.2, 0.1], "lag_damper_moments": [1.0, 2.0]},
        {"lag_damper_rates": [0.0, 0.1], "lag_damper_moments": [5.0, 20.0]},
        {"lag_damper_rates": [0.1], "lag_damper_moments": [-3.0]},
        {"lag_damper_rates": [0.0], "lag_damper_moments": [0.0]},
        {"stop_stiffness": -1.0},
    ],
)
def test_schema_refuses_meaningless_restraints(values):
    """Check that the schema refuses meaningless restraints.

    Two stop angles, crossed stops, mismatched or non-monotonic tables, a moment at zero rate
    (not odd), a negative (energy-producing) damper moment, a negative stiffness.
    """
    with pytest.raises(ParameterError):
        validate(values)
