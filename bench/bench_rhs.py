"""Cost of the rotor right-hand side and of simulated time (run by hand, not a test).

    cd /work/main && .venv/bin/python bench/bench_rhs.py [--repeats 7] [--calls 200]

For num_blades 2..7 x num_elements 10, 20, 40 (aerodynamics on, every other parameter at its
default) it prints
  * the cost of one rotor.derivatives call,
  * the cost of one simulated second with rotor.step (RK4 at the default azimuth step, so
    Ω/azimuth_step steps of 4 right-hand-side calls each),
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
ELEMENTS = (10, 20, 40)


def inputs(rotor: Rotor) -> RotorInputs:
    """A representative flight state: 30 m/s forward, 8.6° collective, some cyclic, gravity."""
    return RotorInputs(motion=Motion(velocity=np.array([30.0, 0.0, 0.0]), gravity=np.array([0.0, 0.0, 9.80665])),
                       rotor_speed=rotor.params["rotor_speed"], collective=0.15, lateral_cyclic=0.01,
                       longitudinal_cyclic=-0.03)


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
    f = lambda t: u
    step, _ = timings(lambda: rotor.step(y, 0.0, dt, f), max(1, calls // 4), repeats)
    per_sim_second = step / dt  # steps per simulated second = 1/dt
    return rhs, rhs_min, per_sim_second


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--calls", type=int, default=200)
    a = ap.parse_args()
    results = {(N, n): measure(N, n, a.calls, a.repeats) for N in BLADES for n in ELEMENTS}
    rhs_ref, _, sim_ref = results[(4, 20)]
    d = Rotor().params
    print(f"rotor.derivatives and rotor.step cost, median of {a.repeats} x {a.calls} calls "
          f"(aerodynamics on; Ω = {d['rotor_speed']} rad/s, azimuth step {math.degrees(d['azimuth_step']):g}°, "
          f"{d['rotor_speed'] / d['azimuth_step']:.1f} RK4 steps per simulated second)")
    print("(median; 'min' is the fastest batch, less sensitive to other load on the machine)")
    print(f"{'blades':>6} {'elements':>8} | {'us/call':>9} {'min':>7} {'x 4x20':>7} | {'ms/sim s':>9} {'x 4x20':>7} {'realtime x':>10}")
    print("-" * 77)
    for (N, n), (rhs, rmin, sim) in results.items():
        print(f"{N:>6} {n:>8} | {rhs * 1e6:>9.1f} {rmin * 1e6:>7.1f} {rhs / rhs_ref:>7.2f} | "
              f"{sim * 1e3:>9.1f} {sim / sim_ref:>7.2f} {1.0 / sim:>10.2f}")
    print(f"\ndefault rotor (4 blades x 20 elements): {rhs_ref * 1e6:.1f} us per derivatives call, "
          f"{sim_ref * 1e3:.1f} ms of CPU per simulated second ({1.0 / sim_ref:.1f}x real time)")


if __name__ == "__main__":
    main()
