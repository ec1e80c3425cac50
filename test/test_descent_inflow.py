"""Inflow in descent: windmill brake state, vortex-ring region, wake skew for λ < 0, tip loss.

Truths: momentum theory's closed forms in axial flight (v_h = √(C_T/2)/B the hover induced
velocity, V the climb rate, positive up): the normal working state v/v_h = −x/2 + √(x²/4 + 1)
and, for x = V/v_h < −2, the windmill brake state v/v_h = −x/2 − √(x²/4 − 1); Pitt-Peters'
steady longitudinal gradient λc = (15π/32) tan(χ/2) λ0 with χ the wake's angle from the disc
normal on its own side, atan(μ/|λ|); and the similarity of a tip-loss rotor with a rotor of
radius B·R (the effective disc, on which the model is written).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rotor_dynamics.core import inflow
from rotor_dynamics.core import kernel as K

B = 0.97
CT = 0.006
OMEGA = 27.0
VH = math.sqrt(CT / 2.0) / B   # hover induced velocity ratio on the effective disc


def settle(model, lam, mu, lam_free, coeffs=(CT / B ** 2, 0.0, 0.0), tip=B, revs=400):
    """Integrate the model's own inflow rates from `lam` with RK4 until they vanish.

    RK4 in rotor time τ = Ωt (step 0.1 rad), until the rates vanish to 1e-15 of the state (or
    `revs` revolutions). Return the state it flies to (RK4's fixed points are the rates' roots,
    whatever the step) and the largest |λ| on the way.
    """
    lam = np.array(lam, float)
    c = np.array(coeffs, float)

    def f(x):
        return inflow.inflow_rates(model, x, c, mu, lam_free, OMEGA, tip) / OMEGA

    h = 0.1
    peak = 0.0
    for _ in range(int(revs * 2 * math.pi / h)):
        k1 = f(lam)
        if np.abs(k1).max() < 1e-15 * np.abs(lam).max():
            break
        k2 = f(lam + 0.5 * h * k1)
        k3 = f(lam + 0.5 * h * k2)
        k4 = f(lam + h * k3)
        lam = lam + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        peak = max(peak, np.abs(lam).max())
    return lam, peak


@pytest.mark.parametrize("model", ["uniform", "pitt_peters"])
@pytest.mark.parametrize("x", [-2.2, -3.0, -5.0])
def test_windmill_brake_state_matches_momentum_theory(model, x):
    """Check that the windmill brake state matches momentum theory.

    Truth: v/v_h = −x/2 − √(x²/4 − 1) for x = V/v_h < −2 (the root the model reaches from
    hover inflow, the stable one). Tolerance 1e-9 relative: 400 revolutions of RK4 settle the
    lag (time constant under 5 rad) far below that; the old χ = 90° in Pitt-Peters couples
    λ0 to λc here and would still give the same axial root (μ = 0), so the skew is tested below.
    """
    lam, peak = settle(model, [VH, 0.0, 0.0], 0.0, x * VH)
    assert lam[0] / VH == pytest.approx(-x / 2 - math.sqrt(x * x / 4 - 1), rel=1e-9)
    assert lam[0] + x * VH < 0.0            # flow up through the disc
    assert peak <= VH * 1.0 + 1e-15         # falls monotonically from hover


@pytest.mark.parametrize("x", [-0.5, -1.0, -1.5, -1.8, -1.95])
def test_vortex_ring_region_follows_the_normal_working_branch_bounded(x):
    """Check that the vortex ring region follows the normal working branch, bounded.

    Truth: what the model does for −2 < V/v_h < 0, where momentum theory has no valid
    solution: its mass flow √(μ² + λ²) gives the normal-working root −x/2 + √(x²/4 + 1)
    (continuous in x, at most 1 + √2 as x → −2); 1e-9 as above. So the total inflow stays
    positive: the model has no ideal autorotation (λ = 0) in axial descent, a limit stated in
    docs/equations.md.
    """
    for model in ("uniform", "pitt_peters"):
        lam, peak = settle(model, [VH, 0.0, 0.0], 0.0, x * VH)
        assert lam[0] / VH == pytest.approx(-x / 2 + math.sqrt(x * x / 4 + 1), rel=1e-9)
        assert peak <= (1.0 + math.sqrt(2.0)) * VH
        assert lam[0] + x * VH > 0.0


@pytest.mark.parametrize("lam_free", [-0.08, -0.15])
def test_wake_skew_in_forward_descent(lam_free):
    """Check the wake skew in forward descent.

    Truth: Pitt-Peters' steady gradient λc = (15π/32) tan(χ/2) λ0 / B (per r/R on the disc
    of radius B R) with χ = atan(μ/|λ0 + λ_f|) < 90° for a wake going up (λ < 0), and λs = 0.
    1e-8 relative: settled RK4. The old χ = 90° gives tan(45°) = 1, 1.5-4× these gradients.
    """
    mu = 0.05
    lam, peak = settle("pitt_peters", [VH, 0.0, 0.0], mu, lam_free)
    total = lam[0] + lam_free
    assert total < 0.0
    chi = math.atan(mu / abs(total))
    assert chi < 0.5 * math.pi - 0.3
    assert lam[2] == pytest.approx(15 * math.pi / 32 * math.tan(chi / 2) * lam[0] / B, rel=1e-8)
    assert abs(lam[1]) < 1e-14
    assert math.isfinite(peak) and peak < 1.0


def test_skew_angle_definition_is_symmetric_in_the_disc_plane():
    """Check that the skew angle definition is symmetric in the disc plane.

    Truth: the flow mirrored in the disc plane (λ → −λ with the induced field mirrored) is the
    same physical flow: χ(−λ) = χ(λ) = atan(μ/|λ|), and V_T, V_m unchanged.
    """
    for mu, lt in ((0.1, 0.05), (0.02, 0.3), (0.3, 0.01)):
        lam0 = 0.04
        a = inflow.flow_parameters(np.array([lam0, 0, 0]), mu, lt - lam0)
        b = inflow.flow_parameters(np.array([-lam0, 0, 0]), mu, -lt + lam0)
        assert a == pytest.approx(b, rel=1e-15)
        assert a[2] == pytest.approx(math.atan(mu / lt), rel=1e-15)


def test_tip_loss_is_the_effective_disc_in_every_row():
    """Check that tip loss is the effective disc in every row.

    Truth: similarity. With tip loss B the model is Pitt-Peters on a disc of radius R_e = B R:
    the same dimensional flow as a B = 1 rotor of radius R_e with the same loads, i.e. in that
    rotor's units C_T' = C_T/B⁴, C_s' = C_s/B⁵ (moments carry one more R), λ0' = λ0/B, μ' = μ/B,
    λ_f' = λ_f/B, and gradients per r/R_e in units of Ω R_e equal to ours per r/R in Ω R. So
    λ̇0 = B λ̇0' and λ̇s,c = λ̇s,c'. 1e-12 relative: rounding. The old moment rows (forcing C_s
    with no B, gradients on the geometric disc) fail this by ~12 % at B = 0.97. Samples where
    the flow floor MIN_FLOW acts (V_m ≤ 1e-4, not scaled with B) are redrawn, and counted.
    """
    rng = np.random.default_rng(4)
    tested = 0
    for _ in range(200):
        lam = rng.uniform([-0.05, -0.02, -0.02], [0.1, 0.02, 0.02])
        cs, cc = rng.uniform(-1e-3, 1e-3, 2)
        mu, lf = rng.uniform(0, 0.4), rng.uniform(-0.2, 0.1)
        tip = rng.uniform(0.9, 1.0)
        lt = lam[0] + lf
        if (mu * mu + lt * (lt + lam[0])) / max(math.hypot(mu, lt), 1e-4) <= 2e-4:
            continue
        tested += 1
        for model in ("uniform", "pitt_peters"):
            ours = inflow.inflow_rates(model, lam, np.array([CT / tip ** 2, cs, cc]), mu, lf,
                                       OMEGA, tip)
            big = inflow.inflow_rates(model, np.array([lam[0] / tip, lam[1], lam[2]]),
                                      np.array([CT / tip ** 4, cs / tip ** 5, cc / tip ** 5]),
                                      mu / tip, lf / tip, OMEGA, 1.0)
            assert np.allclose(ours, big * np.array([tip, 1.0, 1.0]), rtol=1e-12,
                               atol=1e-12 * np.abs(ours).max())
    assert tested > 150


def test_kernel_stage_through_descent_equals_numpy():
    """Check that a kernel stage through descent equals numpy.

    Truth: the numpy reference, 1e-12, along a sweep from climb through the vortex-ring region
    into the windmill brake state at μ = 0 and μ = 0.05 (χ crossing 90° at λ = 0).
    """
    for mu in (0.0, 0.05):
        for lf in np.linspace(-0.3, 0.1, 81):
            lam = np.array([0.05, 0.004, -0.003])
            c = np.array([CT / B ** 2, 2e-4, -1e-4])
            ref = inflow.inflow_rates("pitt_peters", lam, c, mu, lf, OMEGA, B)
            got = np.array(K._inflow_rates(2, *lam, *c, mu, lf, OMEGA, B, 0.0))
            assert np.all(np.isfinite(got))
            assert np.allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
