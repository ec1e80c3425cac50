"""The compiled kernel against the numpy reference path (DESIGN §1: compiled and reference agree).

Both compute the same sums in nearly the same order; 1e-12 relative leaves room only for
round-off. Checked for every sequence, both airfoil models and every inflow model, with all
aircraft-motion inputs, couplings and cyclic rates non-zero.
"""
import numpy as np
import pytest

import required_deps
from rotor_dynamics.core import kernel
from rotor_dynamics.core.dynamics import Motion
from rotor_dynamics.core.rotor import Rotor, RotorInputs

pytestmark = required_deps.skip_unless("numba kernel")   # only under ROTOR_DYNAMICS_ALLOW_SKIPS=1


def _inputs(rng):
    def v(s):
        return rng.uniform(-s, s, 3)

    return RotorInputs(motion=Motion(velocity=v(40), acceleration=v(5), omega=v(0.5),
                                     omega_dot=v(1), gravity=v(9.8)),
                       rotor_speed=27.0 + rng.uniform(-2, 2), rotor_accel=rng.uniform(-3, 3),
                       collective=0.2, lateral_cyclic=rng.uniform(-0.05, 0.05),
                       longitudinal_cyclic=rng.uniform(-0.05, 0.05), control_rates=v(0.2),
                       control_accels=v(0.5), wind=v(5))


CASES = [
    {"hinge_sequence": "LFP", "hinge_separation": 0.2, "inflow_model": "pitt_peters"},
    {"hinge_sequence": "FPL", "hinge_separation": 0.3, "inflow_model": "uniform",
     "pitch_flap_coupling": 0.3,
     "pitch_lag_coupling": -0.2, "lag_hinge_pitch_offset": 0.05, "lag_damper": 2000.0,
     "flap_spring": 1e4},
    {"hinge_sequence": "FLP", "hinge_separation": 0.25, "inflow_model": "prescribed",
     "airfoil_table": "naca0012_tn3361.csv",
     "num_blades": 5, "lag_spring": 3e4},
    {"hinge_sequence": "FPL", "num_blades": 3, "air_density": 0.0},
]


@pytest.mark.parametrize("case", CASES)
def test_kernel_matches_numpy_reference(case):
    rng = np.random.default_rng(7)
    rotor = Rotor(case)
    rotor.hub_offset = np.array([0.4, -0.2, -1.7])
    N = rotor.N
    for _ in range(10):
        y = rotor.initial_state()
        y[:N] = rng.uniform(-0.3, 0.3, N)
        y[N:2 * N] = rng.uniform(-0.3, 0.3, N)
        y[2 * N:4 * N] = rng.uniform(-2, 2, 2 * N)
        y[4 * N] = rng.uniform(0, 6.28)
        y[4 * N + 1:] = [0.05, 0.01, -0.02]
        u = _inputs(rng)
        ref = rotor.derivatives(y, u)
        loads = rotor.hub_loads(y, u)
        dy, out, pitch = rotor.fast_evaluate(y, rotor.input_vector(u))
        scale = np.abs(ref) + 1e-6 * np.max(np.abs(ref))
        assert np.all(np.abs(dy - ref) <= 1e-12
                      * np.maximum(scale, 1.0)), np.max(np.abs(dy - ref) / np.maximum(scale, 1.0))
        for got, want in ((out[kernel.O_F:kernel.O_F + 3], loads.force),
                          (out[kernel.O_M:kernel.O_M + 3], loads.moment)):
            assert np.allclose(got, want, rtol=1e-12,
                               atol=1e-12 * np.max(np.abs(want))), (got, want)


def test_kernel_integration_matches_rk4_reference():
    rotor = Rotor({"hinge_sequence": "FPL", "hinge_separation": 0.2,
                   "inflow_model": "pitt_peters"})
    u = RotorInputs(motion=Motion(velocity=np.array([30.0, 2.0, 1.0]),
                                  omega=np.array([0.1, -0.05, 0.02]),
                                  gravity=np.array([0.5, 0.0, 9.8])), rotor_speed=27.0,
                    rotor_accel=0.5, collective=0.3, longitudinal_cyclic=0.02,
                    control_rates=np.array([0.01, 0.0, 0.02]))
    y0 = rotor.initial_state()
    dt, n = rotor.time_step(u.rotor_speed), 72
    U = np.tile(rotor.input_vector(u), (2 * n + 1, 1))
    fast = rotor.integrate(y0, dt, n, U)
    ref = y0
    for k in range(n):
        ref = rotor.step(ref, k * dt, dt, lambda t: u)
    assert np.allclose(fast, ref, rtol=1e-11, atol=1e-11)


def test_atan_within_two_ulp_of_libm():
    """Check that the kernel's atan is within two ulp of libm.

    kernel._atan (the vectorizable arctan) against numpy's (libm's) on a dense grid through both
    reduction boundaries (0.66, tan 3π/8) and 600 decades: each is within an ulp of the true
    value (Cephes' approximation error is 2.6e-18 relative, the reduction rounds once or twice),
    so they differ by at most 2 ulp.
    """
    x = np.concatenate([np.linspace(-5.0, 5.0, 400_001), np.geomspace(1e-300, 1e300, 20_001),
                        -np.geomspace(1e-300, 1e300, 20_001), np.nextafter(0.66, [0.0, 1.0]),
                        np.nextafter(2.41421356237309504880, [0.0, 5.0]), [0.0, np.inf, -np.inf]])
    got = np.array([kernel._atan(v) for v in x.tolist()])
    want = np.arctan(x)
    assert np.all(np.abs(got - want) <= 2 * np.spacing(np.abs(want))), \
        np.max(np.abs(got - want) / np.spacing(np.abs(want)))
    assert np.isnan(kernel._atan(np.nan))


def test_kernel_matches_reference_through_stall_and_reverse_flow():
    """Check that the kernel matches the reference through stall and reverse flow.

    μ ≈ 0.55 and 20° collective: elements in attached flow (the kernel's fast path), in the
    stall blend, beyond it, and in reverse flow (u_T < 0, atan2 path) all occur, and the kernel
    still equals the numpy reference to round-off.
    """
    rotor = Rotor({"hinge_sequence": "LFP", "hinge_separation": 0.2, "inflow_model": "pitt_peters",
                   "num_elements": 40})
    N = rotor.N
    u = RotorInputs(motion=Motion(velocity=np.array([120.0, 5.0, -3.0]),
                                  omega=np.array([0.1, -0.1, 0.05]),
                                  gravity=np.array([0.3, -0.2, 9.8])), rotor_speed=27.0,
                    collective=0.35, lateral_cyclic=0.05, longitudinal_cyclic=-0.1)
    y = rotor.initial_state(azimuth=0.4)
    y[:N] = 0.08
    y[2 * N:3 * N] = np.linspace(-1.5, 1.5, N)
    y[4 * N + 1:] = [0.03, 0.01, -0.01]
    ev = rotor.evaluate(y, u)
    a = np.abs(np.angle(np.exp(1j * ev.alpha)))            # |α| wrapped to [0, π]
    stall, blend = np.radians(12.0), np.radians(4.0)
    assert (np.any(a < stall) and np.any((a > stall) & (a < stall + blend))
            and np.any((a > stall + blend) & (a < np.pi / 2)))
    assert np.any(a > np.pi / 2), "no reverse-flow element"
    ref = rotor.derivatives(y, u)
    dy, out, _ = rotor.fast_evaluate(y, rotor.input_vector(u))
    scale = np.maximum(np.abs(ref) + 1e-6 * np.max(np.abs(ref)), 1.0)
    assert np.all(np.abs(dy - ref) <= 1e-12 * scale), np.max(np.abs(dy - ref) / scale)
    loads = rotor.hub_loads(y, u)
    assert np.allclose(out[kernel.O_F:kernel.O_F + 3], loads.force, rtol=1e-12,
                       atol=1e-12 * np.max(np.abs(loads.force)))
