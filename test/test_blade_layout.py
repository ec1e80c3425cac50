"""Blade layout (core/blade.py) against hand computations: elements, tip loss, masses, twist.

The physics tests see the blade only through whole-rotor results, where a wrong element layout
hides in the quadrature error and a wrong tip-loss region in a slightly different thrust (the
momentum checks normalise by the rotor's own C_T). `make mutation MODULE=blade` showed it: the
tip elements could lift, the tip region could start at B/R, the twist table could be skipped,
and the mass table could have mass inboard of its first radius, all unnoticed. Each truth here is
written out by hand: polynomial moments of Gauss-Legendre quadrature, the documented count of
tip elements, integrals of a piecewise-constant mass, linear interpolation of the twist table.
"""
import numpy as np
import pytest

from rotor_dynamics.core.blade import blade_properties, elements, twist_at
from rotor_dynamics.core.schema import validate

UH60 = {"radius": 8.178, "root_cutout": 1.067, "hinge_offset": 0.381, "hinge_separation": 0.0}


def _layout(**over):
    p = validate(dict(UH60, **over))
    return p, elements(p, blade_properties(p))


def _moment(a, b, k):
    """∫_a^b r^k dr."""
    return (b ** (k + 1) - a ** (k + 1)) / (k + 1)


@pytest.mark.parametrize("n,B", [(20, 0.97), (40, 0.9), (7, 0.95), (2, 0.97)])
def test_lift_and_tip_regions_are_integrated_exactly(n, B):
    """Check that lift covers [r0, B R] and drag alone [B R, R], each with its own Gauss points.

    Truth: k Gauss-Legendre points integrate r^j exactly for j <= 2k − 1, so Σ w·lifting·r^j =
    ∫_{r0}^{BR} r^j dr and Σ w·(1 − lifting)·r^j = ∫_{BR}^{R} r^j dr for those j (seed eqs.
    52-53: lift stops at B R, drag runs to the tip), to 1e-12 relative (round-off of sums of
    20-40 terms). Also: n elements in all, increasing radius, lifting exactly 0 or 1.
    """
    p, el = _layout(num_elements=n, tip_loss_factor=B)
    R, r0 = p["radius"], p["root_cutout"]
    lift = el.lifting
    assert el.r.size == n and set(np.unique(lift)) <= {0.0, 1.0}
    assert np.all(np.diff(el.r) > 0.0) and r0 < el.r[0] and el.r[-1] < R
    k_lift, k_tip = int(lift.sum()), int(n - lift.sum())
    for j in range(2 * k_lift):
        want = _moment(r0, B * R, j)
        assert np.sum(el.width * lift * el.r ** j) == pytest.approx(want, rel=1e-12), j
    for j in range(2 * k_tip):
        want = _moment(B * R, R, j)
        assert np.sum(el.width * (1.0 - lift) * el.r ** j) == pytest.approx(want, rel=1e-12), j


@pytest.mark.parametrize("n,B,r0,k_tip", [
    (20, 0.97, 1.067, 1),   # 20 · 0.245 / 7.111 = 0.69 → 1
    (40, 0.9, 1.067, 5),    # 40 · 0.818 / 7.111 = 4.60 → 5
    (12, 0.8, 0.5, 3),      # 12 · 1.636 / 7.678 = 2.56 → 3
    (30, 0.99, 1.067, 1),   # 0.35 → 0, at least 1
    (2, 0.97, 1.067, 1),    # at least 1, at most n − 1
    (3, 0.5, 1.067, 2),     # 3 · 4.089 / 7.111 = 1.73 → 2 = n − 1
    (4, 0.3, 1.067, 3),     # 4 · 5.72 / 7.111 = 3.22 → 3 = n − 1
    (3, 0.2, 1.067, 2),     # 3 · 6.54 / 7.111 = 2.76 → 3, capped at n − 1 = 2
    (1, 0.97, 1.067, 0),    # one element: no tip region
    (20, 1.0, 1.067, 0),    # no tip loss
])
def test_tip_elements_are_shared_by_span(n, B, r0, k_tip):
    """Check the documented count of tip elements.

    Truth (hand computed, in the comments): the tip region [B R, R] gets its share of the
    elements by span, round(n (R − B R) / (R − r0)), at least 1 and at most n − 1 when B < 1; none
    when B = 1 or n = 1 (a single element spans [r0, R] and lifts: tip loss needs two). The
    lifting region keeps the rest.
    """
    p, el = _layout(num_elements=n, tip_loss_factor=B, root_cutout=r0)
    assert int(np.count_nonzero(el.lifting == 0.0)) == k_tip
    assert el.r.size == n
    if k_tip == 0:   # one region: lift and drag over the whole span [r0, R]
        assert np.sum(el.width) == pytest.approx(p["radius"] - r0, rel=1e-12)


def test_mass_outside_the_table_is_zero():
    """Check the mass moments of a table that starts outboard of the hinges.

    Truth: mass per length is piecewise linear and zero outside the table (schema). A constant
    10 kg/m on [2, 6] m with hinges at e = 0.381 and e + Δe = 0.681: outboard of the outer hinge
    m = 40 kg, M = ∫ (r − 0.681) dm = 10 (6² − 2²)/2 − 0.681·40, I = 10 ((6 − 0.681)³ −
    (2 − 0.681)³)/3; between the hinges nothing. Exact to round-off (1e-12).
    """
    p = validate(dict(UH60, hinge_separation=0.3, mass_radii=[2.0, 6.0],
                      mass_per_length=[10.0, 10.0]))
    props = blade_properties(p)
    eo = 0.381 + 0.3
    assert props.outer.m == pytest.approx(40.0, rel=1e-12)
    assert props.outer.M == pytest.approx(10.0 * (36.0 - 4.0) / 2.0 - eo * 40.0, rel=1e-12)
    assert props.outer.I == pytest.approx(10.0 * ((6.0 - eo) ** 3 - (2.0 - eo) ** 3) / 3.0,
                                          rel=1e-12)
    assert (props.inner.m, props.inner.M, props.inner.I) == (0.0, 0.0, 0.0)


def test_twist_table_is_interpolated_linearly_and_held_at_its_ends():
    """Check twist_at on a twist table.

    Truth: linear interpolation between the table's points, written out by hand, and the end
    values held beyond the table (the parameter's documentation); exact to round-off.
    """
    radii, angles = [1.0, 4.0, 8.0], [0.0, -0.1, -0.3]
    p = validate(dict(UH60, twist_radii=radii, twist_angles=angles))
    r = np.array([0.5, 1.0, 2.5, 4.0, 7.0, 8.178])
    want = [0.0, 0.0, -0.1 * 1.5 / 3.0, -0.1, -0.1 - 0.2 * 3.0 / 4.0, -0.3]
    assert twist_at(p, r) == pytest.approx(want, abs=1e-15)
    _, el = _layout(twist_radii=radii, twist_angles=angles)
    j = int(np.argmin(np.abs(el.r - 4.0)))
    x = el.r[j]
    seg = -0.1 * (x - 1.0) / 3.0 if x < 4.0 else -0.1 - 0.2 * (x - 4.0) / 4.0
    assert el.twist[j] == pytest.approx(seg, abs=1e-15)
    assert el.r[-1] > 8.0 and el.twist[-1] == -0.3   # the tip element, beyond the table
