"""Ground effect (DESIGN §8): Cheeseman & Bennett (1955, ARC R&M 3021) in the inflow models.

The independent truths are the closed forms of the model: in hover, at equal thrust, the mean
induced velocity in ground effect over that out of it is k_G = 1 − (R/4z)²; in forward flight
it is k_G = 1 − (R/4z)²/(1 + (μ/λ0)²) times Glauert's λ0 at the same thrust, μ and λ_f; the hub
height is z_base + (R(q) h)·e_z − ground_height, checked against a hand-computed rotation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from rotor_dynamics.core import inflow
from rotor_dynamics.core import kernel as K
from rotor_dynamics.core.rotor import Motion, Rotor, RotorInputs
from rotor_dynamics.pipeline import NS, Pipeline

B = 0.97   # tip-loss factor used below


def steady_lam0(model, CT, mu, lam_free, ge, tip=B):
    """Return the steady mean inflow at that thrust: the root of the model's own λ̇0.

    λs = λc = 0 rows do not enter row 0 at μ = 0, and for uniform at all; bracketed on (1e-6, 1).
    """
    def rate(lam0):
        forcing = np.array([CT / tip ** 2, 0.0, 0.0])
        return inflow.inflow_rates(model, np.array([lam0, 0.0, 0.0]), forcing, mu, lam_free, 27.0,
                                   tip, ge)[0]
    return brentq(rate, 1e-6, 1.0, xtol=1e-16, rtol=1e-15, maxiter=200)


@pytest.mark.parametrize("model", ["uniform", "pitt_peters"])
@pytest.mark.parametrize("z_over_r", [0.5, 0.75, 1.0, 2.0])
def test_hover_induced_velocity_ratio_is_one_minus_r_over_4z_squared(model, z_over_r):
    """Check that the hover induced velocity ratio is 1 − (R/4z)².

    Truth: Cheeseman-Bennett in hover, v_IGE/v_OGE = 1 − (R/4z)² at equal thrust, with the
    OGE value the momentum closed form √(C_T/2)/B. Tolerance 1e-12 relative: a bracketed root
    of a smooth scalar function; a factor applied to the wrong quantity (e.g. to C_T, which
    gives √k_G) misses by ≥ 0.3 %.
    """
    CT = 0.006
    ge = inflow.ground_effect_strength(z_over_r * 8.0, 8.0)
    assert ge == pytest.approx((1.0 / (4.0 * z_over_r)) ** 2, rel=1e-15)
    ige = steady_lam0(model, CT, 0.0, 0.0, ge)
    oge = math.sqrt(CT / 2.0) / B
    assert ige / oge == pytest.approx(1.0 - 1.0 / (4.0 * z_over_r) ** 2, rel=1e-12)


def test_forward_flight_fade_follows_the_paper():
    """Check that the forward flight fade follows the paper.

    Truth: λ0 = k_G(μ, λ0) λ0_Glauert, k_G = 1 − (R/4z)²/(1 + (μ/λ0)²), with λ0_Glauert from
    an independent Newton solution (`inflow.steady_uniform`) at the same C_T, μ, λ_f. 1e-11:
    both are converged roots. Also the fade itself: at μ = 0.15 the deficit is below 5 % of the
    hover deficit (the paper's 1/(1 + (V/v)²)).
    """
    CT, ge, lf = 0.006, 1.0 / 16.0, 0.01
    for mu in (0.0, 0.02, 0.05, 0.15):
        lam0 = steady_lam0("uniform", CT, mu, lf, ge)
        glauert = inflow.steady_uniform(CT / B ** 2, mu, lf)
        kg = 1.0 - ge / (1.0 + (mu / lam0) ** 2)
        assert lam0 == pytest.approx(kg * glauert, rel=1e-11)
        if mu == 0.15:
            assert (1.0 - lam0 / glauert) < 0.05 * ge


def test_rotor_equilibrium_in_ground_effect():
    """Check the rotor equilibrium in ground effect.

    Truth: as above, through the whole rotor (blade-element thrust, the kernel): at each
    hover equilibrium λ0 = (1 − (R/4z)²) √(C_T/2)/B with C_T the rotor's own thrust. 1e-9: the
    equilibrium's Newton tolerance. Also: more thrust at the same collective in ground effect.
    """
    r = Rotor({"shaft_tilt_forward": 0.0, "inflow_model": "pitt_peters", "num_elements": 8,
               "tip_loss_factor": B})
    N = r.N
    thrust = []
    for ge in (0.0, 1.0 / 16.0, 0.25):
        u = RotorInputs(motion=Motion(gravity=np.array([0.0, 0.0, 9.80665])), rotor_speed=27.0,
                        collective=0.3, ground_effect=ge)
        y = r.equilibrium_state(u)
        _, out, _ = r.fast_evaluate(y, r.input_vector(u))
        CT = out[K.O_CT]
        assert y[4 * N + 1] == pytest.approx((1.0 - ge) * math.sqrt(CT / 2.0) / B, rel=1e-9)
        thrust.append(CT)
    assert thrust[0] < thrust[1] < thrust[2]


def test_numpy_equals_kernel_in_ground_effect_and_descent():
    """Check that numpy equals kernel in ground effect and descent.

    Truth: the numpy reference (inflow.inflow_rates, Rotor.derivatives). The kernel must
    agree to 1e-12 relative on random states with the ground factor on, tip loss, forward flight
    and λ < 0 (the stage and the whole right-hand side).
    """
    rng = np.random.default_rng(12)
    for model, code in (("uniform", 1), ("pitt_peters", 2)):
        for _ in range(200):
            lam = rng.uniform([-0.05, -0.02, -0.02], [0.1, 0.02, 0.02])
            c = rng.uniform([0.0, -1e-3, -1e-3], [0.01, 1e-3, 1e-3])
            mu, lf = rng.uniform(0, 0.4), rng.uniform(-0.2, 0.1)
            tip, ge = rng.uniform(0.9, 1), rng.uniform(0, 0.25)
            ref = inflow.inflow_rates(model, lam, c, mu, lf, 27.0, tip, ge)
            got = np.array(K._inflow_rates(code, *lam, *c, mu, lf, 27.0, tip, ge))
            assert np.allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    r = Rotor({"inflow_model": "pitt_peters", "num_elements": 8})
    y = r.initial_state(0.3)
    y[4 * r.N + 1:] = (-0.02, 0.003, -0.004)
    motion = Motion(velocity=np.array([20.0, 1.0, 12.0]), gravity=np.array([0, 0, 9.8]))
    u = RotorInputs(motion=motion, rotor_speed=27.0, collective=0.2, ground_effect=0.1)
    ref = r.derivatives(y, u)
    got = r.fast_evaluate(y, r.input_vector(u))[0]
    assert np.allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    assert Rotor.inputs_from_vector(r.input_vector(u)).ground_effect == 0.1


PARAMS = {"num_elements": 6, "inflow_model": "pitt_peters", "publish_rate": 50.0}


def pitched(pitch):
    """Body FLU -> world ENU quaternion (x, y, z, w) of a rotation `pitch` about body y."""
    return (0.0, math.sin(pitch / 2), 0.0, math.cos(pitch / 2))


def test_hub_height_from_odometry_position_and_attitude():
    """Check the hub height from odometry position and attitude.

    Truth: a hand rotation. About y by a, h = (h_x, 0, h_z) has world z
    −h_x sin a + h_z cos a; the kernel column is (R/4z)² with z = z_base + that − ground_height,
    held at z ≥ 0.5 R.
    Exact to rounding (1e-14); also batched (add_many) equals one by one, bit for bit, and a
    position-less odometry means out of ground effect (0).
    """
    p = {**PARAMS, "ground_effect_model": "cheeseman_bennett", "ground_height": 2.0,
         "radius": 8.0, "hub_position": [0.4, 0.0, 1.7]}
    a = 0.2
    q = pitched(a)
    t = np.arange(3) * (NS // 50)
    pos = np.array([[0.0, 0.0, 9.0], [0.0, 0.0, 5.0], [0.0, 0.0, 2.0]])
    one, many = Pipeline(p), Pipeline(p)
    for i in range(3):
        one.add_odometry(int(t[i]), q, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), position=pos[i])
    many.add_many("odom", t, np.tile(q, (3, 1)), np.zeros((3, 3)), np.zeros((3, 3)), position=pos)
    U = one.input_table(t.astype(float), int(t[-1]))
    z = np.maximum(pos[:, 2] - 0.4 * math.sin(a) + 1.7 * math.cos(a) - 2.0, 4.0)
    assert np.allclose(U[:, K.U_GE], (8.0 / (4.0 * z)) ** 2, rtol=1e-14, atol=0)
    assert U[2, K.U_GE] == 0.25              # held at z = R/2: (1/2)²
    assert np.array_equal(U, many.input_table(t.astype(float), int(t[-1])))
    rows = one.input_rows(t.astype(float), t)
    assert np.array_equal(rows[:, K.U_GE], U[:, K.U_GE])
    bare = Pipeline(p)
    bare.add_odometry(0, q, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert bare.input_table(np.zeros(1), 0)[0, K.U_GE] == 0.0
    off = Pipeline({**p, "ground_effect_model": "none"})
    off.add_odometry(0, q, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), position=pos[2])
    assert off.input_table(np.zeros(1), 0)[0, K.U_GE] == 0.0


def fly(params, height, seconds=0.4):
    """Hover odometry at world height `height` with steady controls; all outputs' numbers."""
    pl = Pipeline(params)
    n = int(seconds * 50)
    res = []
    for i in range(n + 1):
        t = i * NS // 50
        pl.add_odometry(t, (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), "odom",
                        "base_link", (0.0, 0.0, height))
        pl.add_controls(t, ["collective", "lateral_cyclic", "longitudinal_cyclic", "rotor"],
                        [0.3, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 27.0])
    for i in range(n + 1):
        o = pl.advance(i * NS // 50)
        res.append(np.concatenate([np.ravel(np.asarray(v, float)) for v in vars(o).values()
                                   if isinstance(v, (np.ndarray, float))]))
    return np.array(res)


def test_far_from_the_ground_is_bit_identical_to_none_and_near_it_differs():
    """Check bit-identity with none far from the ground, and a difference near it.

    Truth: (R/4z)² < 2⁻⁵³ makes k_G round to exactly 1, so 1e9 m up must reproduce `none` bit
    for bit (through the pipeline and kernel); at 1.2 R the outputs must differ (a model that
    is never switched on would pass the first check alone).
    """
    ge = {**PARAMS, "ground_effect_model": "cheeseman_bennett"}
    ref = fly(PARAMS, 5.0)
    assert np.array_equal(fly(ge, 1e9), ref)
    near = fly(ge, 1.2 * 8.178 - 1.697)
    assert not np.allclose(near, ref, rtol=1e-6, atol=0)
