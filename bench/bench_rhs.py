"""Cost of the rotor right-hand side and of simulated time (run by hand, not a test).

    cd /work/main && .venv/bin/python bench/bench_rhs.py [--repeats 7] [--calls 200]

For num_blades 2..7 x num_elements 10, 20, 40, 80 (aerodynamics on, every other parameter at
its default) it prints, for the numpy reference path and for the compiled kernel,
  * the cost of one right-hand-side call (rotor.derivatives / kernel.evaluate),
  * the cost of one simulated second of RK4 at the default azimuth step (rotor.step /
    rotor.integrate: Ω/azimuth_step steps of 4 right-hand-side calls each),
with their ratios to the 4 x 20 case (the default rotor), and the real-time factor (simulated
seconds per CPU second, single thread). Each figure is the median over
`repeats` timings of a batch (time.perf_counter), divided by the batch size.
"""
from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from rotor_dynamics.core.dynamics import Motion  # noqa: E402
from rotor_dynamics.core.rotor import Rotor, RotorInputs  # noqa: E402

BLADES = range(2, 8)
ELEMENTS = (10, 20, 40, 80)


def inputs(rotor: Rotor) -> RotorInputs:
    """Return a representative flight state: 30 m/s forward, 8.6° collective, cyclic, gravity."""
    return RotorInputs(motion=Motion(velocity=np.array([30.0, 0.0, 0.0]),
                                     gravity=np.array([0.0, 0.0, 9.80665])),
                       rotor_speed=rotor.params["rotor_speed"], collective=0.15,
                       lateral_cyclic=0.01, longitudinal_cyclic=-0.03)


def state(rotor: Rotor) -> np.ndarray:
    N = rotor.N
    y = rotor.initial_state(azimuth=0.3)
    y[:N] = 0.05
    y[N:2 * N] = 0.02
    y[2 * N:3 * N] = 0.3
    return y


def timings(fn, calls: int, repeats: int) -> tuple[float, float]:
    """(median, minimum) seconds per call over `repeats` batches of `calls` calls."""
    fn()  # warm-up
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        samples.append((time.perf_counter() - t0) / calls)
    return statistics.median(samples), min(samples)


def measure(N: int, n_el: int, calls: int, repeats: int) -> tuple[float, float, float]:
    rotor = Rotor(dict(num_blades=N, num_elements=n_el))
    u = inputs(rotor)
    y = state(rotor)
    rhs, rhs_min = timings(lambda: rotor.derivatives(y, u), calls, repeats)
    Om = u.rotor_speed
    dt = rotor.time_step(Om)

    def f(t):
        return u

    step, _ = timings(lambda: rotor.step(y, 0.0, dt, f), max(1, calls // 4), repeats)
    per_sim_second = step / dt  # steps per simulated second = 1/dt
    row = rotor.input_vector(u)
    k_rhs, _ = timings(lambda: rotor.fast_evaluate(y, row, loads=False), calls * 20, repeats)
    n = int(round(1.0 / dt))  # one simulated second
    U = np.tile(row, (2 * n + 1, 1))
    k_sim, _ = timings(lambda: rotor.integrate(y, dt, n, U), 2, repeats)
    k_sim *= 1.0 / (n * dt)
    return rhs, rhs_min, per_sim_second, k_rhs, k_sim


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--calls", type=int, default=200)
    a = ap.parse_args()
    results = {(N, n): measure(N, n, a.calls, a.repeats) for N in BLADES for n in ELEMENTS}
    rhs_ref, _, sim_ref, krhs_ref, ksim_ref = results[(4, 20)]
    d = Rotor().params
    print(f"rotor.derivatives and rotor.step cost, median of {a.repeats} x {a.calls} calls "
          f"(aerodynamics on; Ω = {d['rotor_speed']} rad/s, "
          f"azimuth step {math.degrees(d['azimuth_step']):g}°, "
          f"{d['rotor_speed'] / d['azimuth_step']:.1f} RK4 steps per simulated second)")
    print("(median; 'min' is the fastest batch, less sensitive to other load on the machine)")
    print(f"{'':>15} | {'numpy reference':^44} | {'compiled kernel':^46}")
    print(f"{'blades':>6} {'elements':>8} | {'us/call':>9} {'min':>7} {'x 4x20':>7} | "
          f"{'ms/sim s':>9} {'x RT':>7} | "
          f"{'us/call':>8} {'ns/b*el':>8} {'x 4x20':>7} | {'ms/sim s':>9} {'x RT':>8}")
    print("-" * 115)
    for (N, n), (rhs, rmin, sim, krhs, ksim) in results.items():
        print(f"{N:>6} {n:>8} | {rhs * 1e6:>9.1f} {rmin * 1e6:>7.1f} {rhs / rhs_ref:>7.2f} | "
              f"{sim * 1e3:>9.1f} {1.0 / sim:>7.2f} | "
              f"{krhs * 1e6:>8.2f} {krhs * 1e9 / (N * n):>8.1f} "
              f"{krhs / krhs_ref:>7.2f} | {ksim * 1e3:>9.2f} {1.0 / ksim:>8.1f}")
    print(f"\ndefault rotor (4 blades x 20 elements): numpy {rhs_ref * 1e6:.1f} us per call, "
          f"{sim_ref * 1e3:.1f} ms per simulated second ({1.0 / sim_ref:.1f}x real time); kernel "
          f"{krhs_ref * 1e6:.2f} us per call, {ksim_ref * 1e3:.2f} ms per simulated second "
          f"({1.0 / ksim_ref:.0f}x real time); speed-up {sim_ref / ksim_ref:.0f}x")


if __name__ == "__main__":
    main()
