"""Compressibility of the built-in airfoil (`compressibility_correction: prandtl_glauert`).

Truth: the Prandtl-Glauert factor 1/sqrt(1 - M^2) (Glauert 1928), Lock's fourth-power drag rise
20 (M - M_crit)^4 with M_crit = M_dd - (0.1/80)^(1/3) (Gur, Mason and Schetz 2010), whose slope
is 0.1 at M_dd by construction; the numpy reference for the kernel; and the Mach-free model for
speed_of_sound 1e6.
"""

import math

import numpy as np
import pytest

from rotor_dynamics.core import kernel
from rotor_dynamics.core.airfoil import (
    LOCK_OFFSET,
    MACH_ONSET,
    MACH_ONSET_WIDTH,
    BuiltinAirfoil,
    critical_mach,
)
from rotor_dynamics.core.dynamics import Motion
from rotor_dynamics.core.rotor import Rotor, RotorInputs

pytestmark = pytest.mark.skipif(not kernel.AVAILABLE, reason='numba not installed')

ON = {'compressibility_correction': 'prandtl_glauert'}
A0 = 5.73
LIMIT, MDD = 0.75, 0.8


def _airfoil():
    return BuiltinAirfoil(A0, [0.008, 0.0, 0.4], (LIMIT, critical_mach(MDD)))


def test_lift_slope_against_prandtl_glauert():
    """Check the lift slope against Prandtl-Glauert.

    c_l/alpha at alpha = 3 deg (attached: c_l is exactly linear there) against a0/sqrt(1 - M^2)
    for M 0.30-0.75 (relative 1e-13: a few roundings), held at the M 0.75 value above (the cap),
    exactly a0 at and below M 0.05, and between the two inside [1, PG] (the C2 fade-in).
    A wrong exponent, a missing cap or a fade-in over the wrong range fails by > 1e-3.
    """
    af = _airfoil()
    alpha = math.radians(3.0)
    mach = np.linspace(0.0, 1.2, 241)
    cl, _ = af.coefficients(np.full(mach.size, alpha), mach)
    slope = cl / alpha
    pg = A0 / np.sqrt(1.0 - np.minimum(mach, LIMIT) ** 2)
    full = mach >= MACH_ONSET + MACH_ONSET_WIDTH
    assert np.all(np.abs(slope[full] / pg[full] - 1.0) < 1e-13)
    cl_free, _ = BuiltinAirfoil(A0, [0.008, 0.0, 0.4]).coefficients(
        np.full(mach.size, alpha), mach
    )
    assert np.array_equal(cl[mach <= MACH_ONSET], cl_free[mach <= MACH_ONSET])
    fade = ~full & (mach > MACH_ONSET)
    assert np.all((slope[fade] > A0) & (slope[fade] <= pg[fade]))
    assert abs(slope[mach == 0.75][0] - A0 / math.sqrt(1 - 0.75**2)) < 1e-12  # 8.663/rad
    assert np.all(slope[mach > LIMIT] == slope[mach > LIMIT][0])


def test_lift_factor_has_continuous_first_and_second_derivatives():
    """Check that the lift factor has continuous first and second derivatives.

    At the ends of the fade-in (M 0.05 and 0.30) the slope factor is C2: its second divided
    differences at spacing h stay O(1) (a C1 break gives O(1/h) jumps in the first derivative's
    difference, a C0 break O(1/h^2)). Truth: the quintic smoothstep has S' = S'' = 0 at 0 and 1.
    """
    af = _airfoil()
    for m0 in (MACH_ONSET, MACH_ONSET + MACH_ONSET_WIDTH):
        for h in (1e-3, 1e-4):
            m = m0 + h * np.arange(-3, 4)
            cl, _ = af.coefficients(np.full(m.size, 0.05), m)
            d1 = np.diff(cl) / h
            d2 = np.diff(d1) / h
            assert np.max(np.abs(np.diff(d1))) < 50.0 * h, (m0, h)  # first derivative continuous
            assert np.max(np.abs(d2)) < 50.0, (m0, h)  # second derivative bounded


def test_drag_rise_lock_fourth_power_law():
    """Check the drag rise against Lock's fourth-power law.

    Delta c_d = 20 (M - M_crit)^4 above M_crit = M_dd - (0.1/80)^(1/3) = M_dd - 0.10772, zero
    below, and dc_d/dM = 0.1 at M_dd (the definition of M_dd the law is built on): central
    difference at h = 1e-5, error O(h^2) = 1e-9, tolerance 1e-7. Held above M 1.
    """
    af = _airfoil()
    mc = MDD - (0.1 / 80.0) ** (1.0 / 3.0)
    assert abs(LOCK_OFFSET - 0.1077217345) < 1e-9
    mach = np.array([0.0, 0.3, mc - 1e-9, mc + 0.05, 0.8, 0.9, 1.0, 1.3])
    _, cd = af.coefficients(np.zeros(mach.size), mach)
    _, cd0 = BuiltinAirfoil(A0, [0.008, 0.0, 0.4]).coefficients(np.zeros(mach.size), mach)
    want = 20.0 * np.maximum(np.minimum(mach, 1.0) - mc, 0.0) ** 4
    assert np.allclose(cd - cd0, want, rtol=1e-12, atol=1e-17)
    assert np.all((cd - cd0)[:3] == 0.0)
    h = 1e-5
    _, c = af.coefficients(np.zeros(2), np.array([MDD - h, MDD + h]))
    assert abs((c[1] - c[0]) / (2 * h) - 0.1) < 1e-7


def _state(rotor, rng):
    N = rotor.N
    y = rotor.initial_state(azimuth=rng.uniform(0, 2 * math.pi))
    y[:N] = rng.uniform(-0.2, 0.2, N)
    y[N : 2 * N] = rng.uniform(-0.2, 0.2, N)
    y[2 * N : 4 * N] = rng.uniform(-1.5, 1.5, 2 * N)
    y[4 * N + 1 :] = [0.04, 0.01, -0.01]
    return y


CASES = [
    # (what, extra parameters, hub velocity m/s, collective, blade-max Mach range expected)
    (
        'hover, below critical',
        {'hinge_sequence': 'LFP', 'inflow_model': 'uniform'},
        0.0,
        0.15,
        (0.55, 0.69),
    ),
    (
        '120 kt, above critical',
        {
            'hinge_sequence': 'FPL',
            'hinge_separation': 0.2,
            'inflow_model': 'pitt_peters',
            'pitch_flap_coupling': 0.2,
        },
        61.7,
        0.25,
        (0.76, 0.84),
    ),
    (
        '170 kt through stall and reverse flow',
        {
            'hinge_sequence': 'FLP',
            'hinge_separation': 0.25,
            'num_elements': 40,
            'inflow_model': 'pitt_peters',
        },
        87.0,
        0.4,
        (0.8, 0.92),
    ),
]


@pytest.mark.parametrize(
    'what,extra,speed,collective,mach_range', CASES, ids=[c[0] for c in CASES]
)
def test_kernel_matches_numpy_with_compressibility(what, extra, speed, collective, mach_range):
    """Check that the kernel matches numpy with compressibility.

    Kernel == numpy reference to 1e-12 relative with the correction on: in hover (every
    element below M_crit = 0.692, only the lift factor acts), at 120 kt (advancing tip past
    M_crit and the cap: drag rise and held factor) and at 170 kt with 20 deg-class angles (the
    kernel's stall/reverse-flow pass calls _builtin with the Mach factors). The Mach range of
    the elements is asserted so that each case exercises what it claims.
    """
    rotor = Rotor({**ON, **extra})
    rotor.hub_offset = np.array([0.4, -0.1, -1.7])
    rng = np.random.default_rng(4)
    top = 0.0
    for _ in range(6):
        y = _state(rotor, rng)
        u = RotorInputs(
            motion=Motion(
                velocity=np.array([speed, 2.0, 1.0]),
                omega=np.array([0.05, -0.05, 0.02]),
                gravity=np.array([0.3, 0.0, 9.8]),
            ),
            rotor_speed=27.0,
            collective=collective,
            lateral_cyclic=0.02,
            longitudinal_cyclic=-0.1,
            control_rates=np.array([0.01, 0.02, -0.01]),
        )
        ev = rotor.evaluate(y, u)
        top = max(top, ev.mach.max())
        ref = rotor.derivatives(y, u)
        loads = rotor.hub_loads(y, u)
        dy, out, _ = rotor.fast_evaluate(y, rotor.input_vector(u))
        scale = np.maximum(np.abs(ref) + 1e-6 * np.max(np.abs(ref)), 1.0)
        assert np.all(np.abs(dy - ref) <= 1e-12 * scale), np.max(np.abs(dy - ref) / scale)
        assert np.allclose(
            out[kernel.O_F : kernel.O_F + 3],
            loads.force,
            rtol=1e-12,
            atol=1e-12 * np.max(np.abs(loads.force)),
        )
        assert np.allclose(
            out[kernel.O_M : kernel.O_M + 3],
            loads.moment,
            rtol=1e-12,
            atol=1e-12 * np.max(np.abs(loads.moment)),
        )
    assert mach_range[0] < top < mach_range[1], top
    if 'stall' in what:
        a = np.abs(np.angle(np.exp(1j * ev.alpha)))
        assert np.any((a > math.radians(12)) & (a < math.pi / 2)) and np.any(a > math.pi / 2)


def test_correction_changes_the_loads():
    """Check that the correction changes the loads.

    Guard against a correction that never reaches the dynamics: at 120 kt the advancing side's
    higher lift slope and drag rise change the flap accelerations by more than 1 %.
    """
    rng = np.random.default_rng(1)
    off, on = Rotor({}), Rotor(ON)
    y = _state(off, rng)
    u = RotorInputs(
        motion=Motion(velocity=np.array([61.7, 0.0, 0.0])),
        rotor_speed=27.0,
        collective=0.2,
        longitudinal_cyclic=-0.08,
    )
    a, b = off.derivatives(y, u), on.derivatives(y, u)
    N = off.N
    assert np.max(np.abs(b[2 * N : 3 * N] - a[2 * N : 3 * N])) > 0.01 * np.max(
        np.abs(a[2 * N : 3 * N])
    )


def test_speed_of_sound_1e6_is_bit_identical_to_the_mach_free_model():
    """Check that speed_of_sound 1e6 is bit-identical to the Mach-free model.

    speed_of_sound 1e6 with the correction on gives exactly (==, every bit) the Mach-free
    model's kernel derivatives and loads, numpy derivatives, and 72 RK4 steps: below M 0.05 the
    factor is exactly 1 and the drag rise exactly 0 (not merely close). At 1e6 m/s the elements'
    M is below 3e-4. The Mach-free model (correction none) is itself the code before the
    correction: its kernel results were compared bit for bit against the previous commit.
    """
    base = {
        'speed_of_sound': 1e6,
        'hinge_sequence': 'FPL',
        'inflow_model': 'pitt_peters',
        'hinge_separation': 0.2,
    }
    off, on = Rotor(base), Rotor({**base, **ON})
    for r in (off, on):
        r.hub_offset = np.array([0.4, 0.0, -1.7])
    rng = np.random.default_rng(9)
    for speed in (0.0, 61.7, 87.0):
        y = _state(off, rng)
        u = RotorInputs(
            motion=Motion(velocity=np.array([speed, 1.0, 0.5]), gravity=np.array([0.0, 0.0, 9.8])),
            rotor_speed=27.0,
            collective=0.3,
            longitudinal_cyclic=-0.1,
        )
        row = off.input_vector(u)
        d_off, o_off, _ = off.fast_evaluate(y, row)
        d_on, o_on, _ = on.fast_evaluate(y, row)
        assert np.array_equal(d_off, d_on) and np.array_equal(o_off, o_on)
        assert np.array_equal(off.derivatives(y, u), on.derivatives(y, u))
        U = np.tile(row, (2 * 72 + 1, 1))
        dt = off.time_step(27.0)
        assert np.array_equal(off.integrate(y, dt, 72, U), on.integrate(y, dt, 72, U))
